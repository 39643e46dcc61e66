/* helpers.c - see helpers.h. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include "helpers.h"
#include "sceneio.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

double rad_test_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double rad_test_rms_ratio(double num, double den)
{
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

double rad_test_rel_rms(const double *a, const double *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += (a[i] - b[i]) * (a[i] - b[i]);
        den += b[i] * b[i];
    }
    return rad_test_rms_ratio(num, den);
}

double rad_test_rel_rms_f(const float *a, const float *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
        den += (double)b[i] * b[i];
    }
    return rad_test_rms_ratio(num, den);
}

double rad_test_rel_rms_fd(const float *a, const double *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
        den += b[i] * b[i];
    }
    return rad_test_rms_ratio(num, den);
}

/* ------------------------------------------------------------ triangle soup */
void rad_test_geo_free(rad_test_geo *g)
{
    free(g->pos);
    free(g->idx);
    free(g->mat);
    memset(g, 0, sizeof *g);
}

int rad_test_geo_reserve(rad_test_geo *g, uint32_t dv, uint32_t dt)
{
    if (g->failed) return 0;
    if (g->nv + dv > g->cap_v) {
        uint32_t c = g->cap_v ? g->cap_v : 64;
        float *p;
        while (c < g->nv + dv) c *= 2;
        p = (float *)realloc(g->pos, (size_t)c * 3 * sizeof(float));
        if (!p) { g->failed = 1; return 0; }
        g->pos = p;
        g->cap_v = c;
    }
    if (g->nt + dt > g->cap_t) {
        uint32_t c = g->cap_t ? g->cap_t : 64;
        uint32_t *a, *b;
        while (c < g->nt + dt) c *= 2;
        a = (uint32_t *)realloc(g->idx, (size_t)c * 3 * sizeof(uint32_t));
        if (!a) { g->failed = 1; return 0; }
        g->idx = a;
        b = (uint32_t *)realloc(g->mat, (size_t)c * sizeof(uint32_t));
        if (!b) { g->failed = 1; return 0; }
        g->mat = b;
        g->cap_t = c;
    }
    return 1;
}

void rad_test_geo_tri(rad_test_geo *g, const double a[3], const double b[3], const double c[3], uint32_t mat)
{
    int k;
    if (!rad_test_geo_reserve(g, 3, 1)) return;
    for (k = 0; k < 3; ++k) {
        g->pos[3 * (g->nv + 0) + k] = (float)a[k];
        g->pos[3 * (g->nv + 1) + k] = (float)b[k];
        g->pos[3 * (g->nv + 2) + k] = (float)c[k];
    }
    g->idx[3 * g->nt] = g->nv;
    g->idx[3 * g->nt + 1] = g->nv + 1;
    g->idx[3 * g->nt + 2] = g->nv + 2;
    g->mat[g->nt] = mat;
    g->nv += 3;
    g->nt += 1;
}

void rad_test_geo_para(rad_test_geo *g, const double o[3], const double u[3], const double v[3], uint32_t mat)
{
    double p1[3], p2[3], p3[3];
    int k;
    for (k = 0; k < 3; ++k) {
        p1[k] = o[k] + u[k];
        p2[k] = o[k] + u[k] + v[k];
        p3[k] = o[k] + v[k];
    }
    rad_test_geo_tri(g, o, p1, p2, mat);
    rad_test_geo_tri(g, o, p2, p3, mat);
}

void rad_test_geo_room_sphere(rad_test_geo *g, uint32_t sphere_mat)
{
    /* origin, u, v and cells of the six walls */
    static const double w[6][9] = {{0, 0, 0, 10, 0, 0, 0, 8, 0}, {0, 0, 3, 0, 8, 0, 10, 0, 0}, {0, 0, 0, 0, 8, 0, 0, 0, 3},
                                   {10, 0, 0, 0, 0, 3, 0, 8, 0}, {0, 0, 0, 0, 0, 3, 10, 0, 0}, {0, 8, 0, 10, 0, 0, 0, 0, 3}};
    static const uint32_t cells[6][2] = {{200, 160}, {200, 100}, {100, 30}, {30, 100}, {30, 100}, {100, 30}};
    int i, j, k, nlat = 240, nlon = 420;
    for (i = 0; i < 6; ++i) rad_test_geo_grid(g, w[i], w[i] + 3, w[i] + 6, cells[i][0], cells[i][1], 0);
    for (i = 0; i < nlat; ++i)
        for (j = 0; j < nlon; ++j) {
            double p4[4][3];
            for (k = 0; k < 4; ++k) {
                double th = 3.14159265358979 * (i + (k >= 2)) / nlat;
                double ph = 2 * 3.14159265358979 * (j + (k == 1 || k == 2)) / nlon;
                p4[k][0] = 5 + 1.2 * sin(th) * cos(ph);
                p4[k][1] = 4 + 1.2 * sin(th) * sin(ph);
                p4[k][2] = 1.5 + 1.2 * cos(th);
            }
            /* outward facing */
            if (i > 0) rad_test_geo_tri(g, p4[0], p4[2], p4[1], sphere_mat);
            if (i + 1 < nlat) rad_test_geo_tri(g, p4[0], p4[3], p4[2], sphere_mat);
        }
}

void rad_test_geo_grid(rad_test_geo *g, const double o[3], const double u[3], const double v[3], uint32_t nu, uint32_t nv,
                       uint32_t mat)
{
    uint32_t i, j;
    int k;
    for (j = 0; j < nv; ++j)
        for (i = 0; i < nu; ++i) {
            double p[4][3];
            for (k = 0; k < 3; ++k) {
                p[0][k] = o[k] + u[k] * i / nu + v[k] * j / nv;
                p[1][k] = o[k] + u[k] * (i + 1) / nu + v[k] * j / nv;
                p[2][k] = o[k] + u[k] * (i + 1) / nu + v[k] * (j + 1) / nv;
                p[3][k] = o[k] + u[k] * i / nu + v[k] * (j + 1) / nv;
            }
            rad_test_geo_tri(g, p[0], p[1], p[2], mat);
            rad_test_geo_tri(g, p[0], p[2], p[3], mat);
        }
}

void rad_test_geo_quad(rad_test_geo *g, const float q[12], const float toward[3], uint32_t mat)
{
    uint32_t b = g->nv, *t;
    int k, flip = 0;
    if (toward) {
        float e1[3], e2[3], n[3];
        for (k = 0; k < 3; ++k) {
            e1[k] = q[3 + k] - q[k];
            e2[k] = q[6 + k] - q[k];
        }
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
        flip = n[0] * toward[0] + n[1] * toward[1] + n[2] * toward[2] < 0.0f;
    }
    if (!rad_test_geo_reserve(g, 4, 2)) return;
    for (k = 0; k < 4; ++k) memcpy(g->pos + 3 * (b + (uint32_t)k), q + 3 * (flip ? 3 - k : k), 3 * sizeof(float));
    t = g->idx + 3 * g->nt;
    t[0] = b; t[1] = b + 1; t[2] = b + 2;
    t[3] = b; t[4] = b + 2; t[5] = b + 3;
    g->mat[g->nt] = g->mat[g->nt + 1] = mat;
    g->nv += 4;
    g->nt += 2;
}

void rad_test_geo_box_faces(rad_test_geo *g, const double lo[3], const double hi[3], int inward, unsigned faces,
                            uint32_t mat)
{
    int a, s;
    for (a = 0; a < 3; ++a)
        for (s = 0; s < 2; ++s) {
            int b = (a + 1) % 3, c = (a + 2) % 3, plus = ((s == 0) == (inward != 0));
            double o[3], u[3] = {0, 0, 0}, v[3] = {0, 0, 0};
            if (!(faces >> (2 * a + s) & 1u)) continue;
            o[0] = lo[0];
            o[1] = lo[1];
            o[2] = lo[2];
            o[a] = s ? hi[a] : lo[a];
            u[b] = hi[b] - lo[b];
            v[c] = hi[c] - lo[c];
            if (plus) rad_test_geo_para(g, o, u, v, mat); /* e_b x e_c = +e_a */
            else rad_test_geo_para(g, o, v, u, mat);
        }
}

void rad_test_geo_box(rad_test_geo *g, const double lo[3], const double hi[3], int inward, uint32_t mat)
{
    rad_test_geo_box_faces(g, lo, hi, inward, RAD_TEST_BOX_ALL, mat);
}

rad_scene *rad_test_geo_scene(const rad_test_geo *g, const rad_material *mats, uint32_t nm, const rad_hooks *hooks,
                              rad_result *res)
{
    rad_scene_desc d;
    rad_scene *s = NULL;
    rad_result r;
    memset(&d, 0, sizeof d);
    d.positions = g->pos;
    d.vertex_count = g->nv;
    d.indices = g->idx;
    d.triangle_count = g->nt;
    d.triangle_materials = g->mat;
    d.materials = mats;
    d.material_count = nm;
    if (hooks) d.hooks = *hooks;
    r = g->failed ? RAD_ERROR_OUT_OF_MEMORY : rad_scene_create(&d, &s);
    if (res) *res = r;
    return r ? NULL : s;
}

rad_scene *rad_test_room_scene(float albedo, const rad_hooks *hooks, rad_result *res)
{
    const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    rad_material m;
    rad_test_geo g;
    rad_scene *s;
    memset(&g, 0, sizeof g);
    memset(&m, 0, sizeof m);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = albedo;
    rad_test_geo_box(&g, lo, hi, 1, 0);
    s = rad_test_geo_scene(&g, &m, 1, hooks, res);
    rad_test_geo_free(&g);
    return s;
}

/* ------------------------------------------------------------ file bytes */
uint32_t rad_test_rd32(const unsigned char *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

uint64_t rad_test_rd64(const unsigned char *b) { return (uint64_t)rad_test_rd32(b) | ((uint64_t)rad_test_rd32(b + 4) << 32); }

void rad_test_wr32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)v;
    b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16);
    b[3] = (unsigned char)(v >> 24);
}

void rad_test_wr64(unsigned char *b, uint64_t v)
{
    rad_test_wr32(b, (uint32_t)v);
    rad_test_wr32(b + 4, (uint32_t)(v >> 32));
}

uint32_t rad_test_crc32(const unsigned char *p, size_t n)
{
    /* a nibble table: small enough to build on every call, 2 steps a byte */
    uint32_t table[16], c = 0xFFFFFFFFu, i, k;
    for (i = 0; i < 16; ++i) {
        uint32_t t = i;
        for (k = 0; k < 4; ++k) t = (t & 1u) ? 0xEDB88320u ^ (t >> 1) : t >> 1;
        table[i] = t;
    }
    while (n--) {
        c ^= *p++;
        c = table[c & 15u] ^ (c >> 4);
        c = table[c & 15u] ^ (c >> 4);
    }
    return ~c;
}

void rad_test_radb_fix_header_crc(unsigned char *d)
{
    rad_test_wr32(d + 32, 0);
    rad_test_wr32(d + 32, rad_test_crc32(d, 64));
}

rad_bake *rad_test_bake_with_materials(const struct rad_cli_scene *cs, const rad_material *mats, const rad_hooks *hooks,
                                       uint32_t patches, int keep_form_factors, int bc1, rad_scene **scene)
{
    rad_scene_desc sd;
    rad_bake_desc bd;
    rad_scene *s = NULL;
    rad_bake *b = NULL;
    if (scene) *scene = NULL;
    memset(&sd, 0, sizeof sd);
    sd.positions = cs->obj.positions;
    sd.vertex_count = cs->obj.vertex_count;
    sd.indices = cs->obj.indices;
    sd.triangle_count = cs->obj.triangle_count;
    sd.triangle_materials = cs->obj.tri_material;
    sd.materials = mats;
    sd.material_count = cs->obj.material_count;
    sd.material_names = (const char *const *)cs->obj.material_names;
    if (hooks) sd.hooks = *hooks;
    if (rad_scene_create(&sd, &s)) return NULL;
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.target_patches = patches;
    bd.keep_form_factors = keep_form_factors;
    if (hooks) bd.hooks = *hooks;
    if (bc1) {
        bd.compress.format = RAD_FORMAT_BC1;
        bd.compress.keep_float = 1;
    }
    if (rad_bake_create(&bd, &b)) b = NULL;
    if (scene) *scene = s;
    else rad_scene_destroy(s);
    return b;
}
