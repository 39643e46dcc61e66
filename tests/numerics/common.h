/* common.h - shared helpers of the numerics tests (tests/numerics/test_*.c): a clock, a
 * deterministic RNG, a growable triangle soup with quads and boxes of chosen orientation,
 * scene/bake/relight wrappers and error measures. Header-only (static functions) so each
 * test binary stays one translation unit, as the Makefile builds them. */
#ifndef RAD_TESTS_NUMERICS_COMMON_H
#define RAD_TESTS_NUMERICS_COMMON_H

#include "rad.h"
#include "test.h"

#include <stdint.h>
#include <time.h>

#if defined(__GNUC__)
#define NUM_UNUSED __attribute__((unused))
#else
#define NUM_UNUSED
#endif

static NUM_UNUSED double num_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* xorshift64*: deterministic across runs and platforms. */
static uint64_t num_rng_state = 0x243F6A8885A308D3ull;
static NUM_UNUSED uint64_t num_rng_u64(void)
{
    num_rng_state ^= num_rng_state >> 12;
    num_rng_state ^= num_rng_state << 25;
    num_rng_state ^= num_rng_state >> 27;
    return num_rng_state * 0x2545F4914F6CDD1Dull;
}
static NUM_UNUSED double num_rng_unit(void) /* [0,1) */
{
    return (double)(num_rng_u64() >> 11) * (1.0 / 9007199254740992.0);
}

/* ------------------------------------------------------------ triangle soup */
typedef struct num_geo {
    float *pos;
    uint32_t *idx, *mat;
    uint32_t nv, nt, cap_v, cap_t;
    int failed;
} num_geo;

static NUM_UNUSED void num_geo_free(num_geo *g)
{
    free(g->pos);
    free(g->idx);
    free(g->mat);
    memset(g, 0, sizeof *g);
}

static NUM_UNUSED int num_geo_reserve(num_geo *g, uint32_t dv, uint32_t dt)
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

/* Triangle a, b, c (CCW seen from its front), coordinates in double, stored as float. */
static NUM_UNUSED void num_geo_tri(num_geo *g, const double a[3], const double b[3], const double c[3],
                                   uint32_t mat)
{
    int k;
    if (!num_geo_reserve(g, 3, 1)) return;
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

/* Parallelogram o, o+u, o+u+v, o+v: two triangles, front normal along u x v. */
static NUM_UNUSED void num_geo_para(num_geo *g, const double o[3], const double u[3], const double v[3],
                                    uint32_t mat)
{
    double p1[3], p2[3], p3[3];
    int k;
    for (k = 0; k < 3; ++k) {
        p1[k] = o[k] + u[k];
        p2[k] = o[k] + u[k] + v[k];
        p3[k] = o[k] + v[k];
    }
    num_geo_tri(g, o, p1, p2, mat);
    num_geo_tri(g, o, p2, p3, mat);
}

/* Axis-aligned box [lo, hi] as 6 quads, normals inward (a room) or outward (an object). */
static NUM_UNUSED void num_geo_box(num_geo *g, const double lo[3], const double hi[3], int inward,
                                   uint32_t mat)
{
    int a, s;
    for (a = 0; a < 3; ++a)
        for (s = 0; s < 2; ++s) {
            int b = (a + 1) % 3, c = (a + 2) % 3, plus = ((s == 0) == (inward != 0));
            double o[3], u[3] = {0, 0, 0}, v[3] = {0, 0, 0};
            o[0] = lo[0];
            o[1] = lo[1];
            o[2] = lo[2];
            o[a] = s ? hi[a] : lo[a];
            u[b] = hi[b] - lo[b];
            v[c] = hi[c] - lo[c];
            if (plus) num_geo_para(g, o, u, v, mat); /* e_b x e_c = +e_a */
            else num_geo_para(g, o, v, u, mat);
        }
}

static NUM_UNUSED rad_scene *num_make_scene(const num_geo *g, const rad_material *mats, uint32_t nm,
                                            const rad_hooks *hooks, rad_result *res)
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

static NUM_UNUSED rad_bake *num_bake(const rad_scene *s, float voxel, uint32_t target, uint32_t bounces,
                                     int keep_ff, const rad_hooks *hooks, rad_result *res)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    rad_result r;
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.voxel_size = voxel;
    d.target_patches = target;
    d.bounces = bounces;
    d.keep_form_factors = keep_ff;
    if (hooks) d.hooks = *hooks;
    r = rad_bake_create(&d, &b);
    if (res) *res = r;
    if (r) printf("  bake failed: %s\n", rad_result_string(r));
    return r ? NULL : b;
}

/* indirect = S direct on a fresh CPU device (float S, the backend's blocked sums). */
static NUM_UNUSED rad_result num_relight(const rad_bake *b, const rad_hooks *hooks, const float *direct,
                                         float *indirect)
{
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix m;
    rad_result r;
    memset(&dv, 0, sizeof dv);
    dv.backend = RAD_BACKEND_CPU;
    if (hooks) dv.hooks = *hooks;
    r = rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &m);
    if (!r) r = rad_device_create(&dv, &dev);
    if (!r) r = rad_device_upload_matrix(dev, &m);
    if (!r) r = rad_device_relight(dev, direct, 3 * (size_t)m.n, indirect, 3 * (size_t)m.n);
    rad_device_destroy(dev);
    return r;
}

static NUM_UNUSED int num_all_finite_f(const float *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i)
        if (!(v[i] - v[i] == 0.0f)) return 0;
    return 1;
}

/* ||a - b||_2 / ||b||_2 */
static NUM_UNUSED double num_rel_rms_fd(const float *a, const double *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
        den += b[i] * b[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}
static NUM_UNUSED double num_rel_rms_dd(const double *a, const double *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += (a[i] - b[i]) * (a[i] - b[i]);
        den += b[i] * b[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

/* max_i |a_i - s b_i| / |s b_i| over the entries with b_i != 0; *mismatch counts entries
 * where exactly one of a_i, b_i is zero. */
static NUM_UNUSED double num_max_rel_ff(const float *a, const float *b, double s, size_t n,
                                        size_t *mismatch)
{
    double worst = 0.0;
    size_t i, mm = 0;
    for (i = 0; i < n; ++i) {
        double ref = s * (double)b[i];
        if (b[i] == 0.0f || a[i] == 0.0f) {
            if ((b[i] == 0.0f) != (a[i] == 0.0f)) mm++;
            continue;
        }
        if (fabs((double)a[i] - ref) / fabs(ref) > worst) worst = fabs((double)a[i] - ref) / fabs(ref);
    }
    if (mismatch) *mismatch = mm;
    return worst;
}

#endif
