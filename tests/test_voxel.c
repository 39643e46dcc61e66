/* test_voxel.c - voxelization into patches (rad/voxel.c): area conservation, classes,
 * samples, target patch counts, gather (constant / linear fields, edge extrapolation, no
 * leaks through thin walls), limits, determinism, allocation failures, cancellation, index rebuild, speed.
 * Scenes are built by hand (struct rad_scene from internal.h) so only core.c and voxel.c
 * are needed. */
#include "helpers.h"
#include "internal.h"
#include "test.h"

#include <stdint.h>
#include <time.h>

/* ------------------------------------------------------------ scene building */
static const rad_material default_mats[2] = {
    {{0.5f, 0.6f, 0.7f}, {0.0f, 0.0f, 0.0f}},
    {{0.2f, 0.3f, 0.4f}, {1.0f, 2.0f, 3.0f}},
};

/* Fills a struct rad_scene the way rad_scene_create does (no BVH). */
static void scene_from_mesh(struct rad_scene *s, const rad_test_geo *M)
{
    uint32_t t;
    int k;
    memset(s, 0, sizeof *s);
    s->tri_count = M->nt;
    s->tri_verts = (float *)malloc((size_t)M->nt * 9 * sizeof(float) + 1);
    s->tri_normals = (float *)malloc((size_t)M->nt * 3 * sizeof(float) + 1);
    s->tri_areas = (float *)malloc((size_t)M->nt * sizeof(float) + 1);
    s->tri_material = (uint32_t *)malloc((size_t)M->nt * sizeof(uint32_t) + 1);
    s->materials = (rad_material *)malloc(sizeof default_mats);
    if (!s->tri_verts || !s->tri_normals || !s->tri_areas || !s->tri_material || !s->materials) exit(2);
    memcpy(s->tri_verts, M->pos, (size_t)M->nt * 9 * sizeof(float));
    memcpy(s->tri_material, M->mat, (size_t)M->nt * sizeof(uint32_t));
    memcpy(s->materials, default_mats, sizeof default_mats);
    s->material_count = 2;
    for (k = 0; k < 3; ++k) {
        s->bmin[k] = M->nt ? M->pos[k] : 0.0f;
        s->bmax[k] = M->nt ? M->pos[k] : 0.0f;
    }
    for (t = 0; t < M->nt; ++t) {
        const float *p = s->tri_verts + 9 * t;
        double e1[3], e2[3], c[3], len;
        for (k = 0; k < 3; ++k) {
            e1[k] = (double)p[3 + k] - p[k];
            e2[k] = (double)p[6 + k] - p[k];
        }
        c[0] = e1[1] * e2[2] - e1[2] * e2[1];
        c[1] = e1[2] * e2[0] - e1[0] * e2[2];
        c[2] = e1[0] * e2[1] - e1[1] * e2[0];
        len = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        for (k = 0; k < 3; ++k) s->tri_normals[3 * t + k] = (float)(c[k] / len);
        s->tri_areas[t] = (float)(0.5 * len);
        s->total_area += 0.5 * len;
        for (k = 0; k < 9; ++k) {
            if (p[k] < s->bmin[k % 3]) s->bmin[k % 3] = p[k];
            if (p[k] > s->bmax[k % 3]) s->bmax[k % 3] = p[k];
        }
    }
}

static void scene_free(struct rad_scene *s)
{
    free(s->tri_verts);
    free(s->tri_normals);
    free(s->tri_areas);
    free(s->tri_material);
    free(s->materials);
    memset(s, 0, sizeof *s);
}

static void v3(double *o, double x, double y, double z)
{
    o[0] = x;
    o[1] = y;
    o[2] = z;
}

/* Unit box [0,1]^3 with inward normals, each face n x n quads; the floor uses material 1. */
static void mesh_box(rad_test_geo *M, int n)
{
    double o[3], u[3], v[3];
    v3(o, 0, 0, 0); v3(u, 1, 0, 0); v3(v, 0, 1, 0); rad_test_geo_grid(M, o, u, v, n, n, 1); /* floor +z */
    v3(o, 0, 0, 1); v3(u, 0, 1, 0); v3(v, 1, 0, 0); rad_test_geo_grid(M, o, u, v, n, n, 0); /* ceiling -z */
    v3(o, 0, 0, 0); v3(u, 0, 1, 0); v3(v, 0, 0, 1); rad_test_geo_grid(M, o, u, v, n, n, 0); /* x=0 +x */
    v3(o, 1, 0, 0); v3(u, 0, 0, 1); v3(v, 0, 1, 0); rad_test_geo_grid(M, o, u, v, n, n, 0); /* x=1 -x */
    v3(o, 0, 0, 0); v3(u, 0, 0, 1); v3(v, 1, 0, 0); rad_test_geo_grid(M, o, u, v, n, n, 0); /* y=0 +y */
    v3(o, 0, 1, 0); v3(u, 1, 0, 0); v3(v, 0, 0, 1); rad_test_geo_grid(M, o, u, v, n, n, 0); /* y=1 -y */
}

static uint32_t rng_state = 12345u;
static double rnd(void)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return (double)(rng_state >> 8) / 16777216.0;
}

/* ------------------------------------------------------------ structural checks */
static double dmax(double a, double b) { return a > b ? a : b; }

/* Everything a consumer of rad__patches relies on. Returns the patch area sum. */
static double check_patches(const struct rad_scene *s, const rad__patches *p)
{
    uint32_t i, j, k, bad_norm = 0, bad_samp = 0, bad_piece = 0, bad_find = 0, bad_pos = 0;
    uint32_t bad_verts = 0, bad_order = 0, bad_mat = 0;
    double sum = 0.0, h = p->h, eps = 1e-4 * p->h;
    CHECK(p->n > 0, "no patches");
    CHECK(p->piece_begin[0] == 0 && p->piece_begin[p->n] == p->piece_count, "piece_begin ends");
    CHECK(p->sample_begin[0] == 0 && p->sample_begin[p->n] == p->sample_count, "sample_begin ends");
    for (i = 0; i < p->n; ++i) {
        uint32_t c = p->cell[i], ax = p->axis[i], cx, cy, cz;
        double sa = 0.0, pa = 0.0;
        const float *nn = p->nrm + 3 * i;
        int dom = 0;
        cx = c % p->dims[0];
        cy = (c / p->dims[0]) % p->dims[1];
        cz = c / (p->dims[0] * p->dims[1]);
        sum += p->area[i];
        if (i && (uint64_t)p->cell[i] * 6 + ax <= (uint64_t)p->cell[i - 1] * 6 + p->axis[i - 1]) bad_order++;
        if (fabs(nn[1]) > fabs(nn[dom])) dom = 1;
        if (fabs(nn[2]) > fabs(nn[dom])) dom = 2;
        if ((uint32_t)(2 * dom + (nn[dom] < 0)) != ax ||
            fabs(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2] - 1.0) > 1e-5)
            bad_norm++;
        if (rad__patches_find(p, cx, cy, cz, ax) != i) bad_find++;
        if (!((p->occupied[c >> 3] >> (c & 7)) & 1)) bad_find++;
        for (k = 0; k < 3; ++k) {
            uint32_t ck = k == 0 ? cx : k == 1 ? cy : cz;
            double lo = p->origin[k] + ck * h - eps, hi = p->origin[k] + (ck + 1) * h + eps;
            if (!(p->pos[3 * i + k] >= lo && p->pos[3 * i + k] <= hi)) bad_pos++;
            if (p->albedo[3 * i + k] < 0.0f || p->albedo[3 * i + k] >= 1.0f || p->emission[3 * i + k] < 0.0f)
                bad_mat++;
        }
        for (j = p->sample_begin[i]; j < p->sample_begin[i + 1]; ++j) {
            sa += p->sample_area[j];
            if (!(p->sample_area[j] > 0.0f)) {
                if (bad_samp < 3) printf("  patch %u sample %u: area %g\n", i, j, p->sample_area[j]);
                bad_samp++;
            }
            for (k = 0; k < 3; ++k) {
                uint32_t ck = k == 0 ? cx : k == 1 ? cy : cz;
                double lo = p->origin[k] + ck * h - eps, hi = p->origin[k] + (ck + 1) * h + eps;
                if (!(p->sample_pos[3 * j + k] >= lo && p->sample_pos[3 * j + k] <= hi)) {
                    if (bad_samp < 3)
                        printf("  patch %u sample %u: coordinate %d = %.9g outside [%.9g, %.9g]\n", i, j, (int)k,
                               p->sample_pos[3 * j + k], lo, hi);
                    bad_samp++;
                }
            }
        }
        if (p->sample_begin[i + 1] <= p->sample_begin[i] || fabs(sa - p->area[i]) > 1e-5 * p->area[i]) {
            if (bad_samp < 3)
                printf("  patch %u: area %.9g, samples %u with area %.9g\n", i, p->area[i],
                       p->sample_begin[i + 1] - p->sample_begin[i], sa);
            bad_samp++;
        }
        for (j = p->piece_begin[i]; j < p->piece_begin[i + 1]; ++j) {
            uint32_t v0 = p->piece_vbegin[j], nv = p->piece_vbegin[j + 1] - v0, q;
            double cr[3] = {0, 0, 0};
            const float *pv = p->piece_verts + 3 * (size_t)v0;
            if (nv < 3 || nv > 9) bad_piece++;
            if (p->piece_tri[j] >= s->tri_count) { bad_piece++; continue; }
            if (memcmp(p->piece_nrm + 3 * j, s->tri_normals + 3 * p->piece_tri[j], 12)) bad_piece++;
            for (q = 0; q < nv; ++q)
                for (k = 0; k < 3; ++k) {
                    uint32_t ck = k == 0 ? cx : k == 1 ? cy : cz;
                    double lo = p->origin[k] + ck * h - eps, hi = p->origin[k] + (ck + 1) * h + eps;
                    /* boundary cells also hold what sticks out of the grid by rounding */
                    if (ck == 0) lo = -1e30;
                    if (ck + 1 == (k == 0 ? p->dims[0] : k == 1 ? p->dims[1] : p->dims[2])) hi = 1e30;
                    if (!(pv[3 * q + k] >= lo && pv[3 * q + k] <= hi)) bad_verts++;
                }
            for (q = 1; q + 1 < nv; ++q) {
                double e1[3], e2[3];
                for (k = 0; k < 3; ++k) {
                    e1[k] = (double)pv[3 * q + k] - pv[k];
                    e2[k] = (double)pv[3 * (q + 1) + k] - pv[k];
                }
                cr[0] += e1[1] * e2[2] - e1[2] * e2[1];
                cr[1] += e1[2] * e2[0] - e1[0] * e2[2];
                cr[2] += e1[0] * e2[1] - e1[1] * e2[0];
            }
            pa += 0.5 * sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        }
        if (fabs(pa - p->area[i]) > dmax(1e-4 * p->area[i], 1e-6 * h * h)) {
            if (bad_piece < 3) printf("  patch %u: area %.9g, pieces' area %.9g\n", i, p->area[i], pa);
            bad_piece++;
        }
    }
    CHECK(bad_order == 0, "%u patches out of key order", bad_order);
    CHECK(bad_norm == 0, "%u patch normals disagree with their axis class", bad_norm);
    CHECK(bad_find == 0, "%u lookups/occupancy bits wrong", bad_find);
    CHECK(bad_pos == 0, "%u centroids outside their cell", bad_pos);
    CHECK(bad_mat == 0, "%u bad albedo/emission", bad_mat);
    CHECK(bad_samp == 0, "%u sample problems (area sums, count, positions)", bad_samp);
    CHECK(bad_piece == 0, "%u piece problems (vertex counts, normals, area sums)", bad_piece);
    CHECK(bad_verts == 0, "%u piece vertices outside their cell", bad_verts);
    return sum;
}

static rad_result vox(const struct rad_scene *s, float h, uint32_t target, uint32_t spp, rad__patches *p)
{
    rad__voxelize_desc d;
    memset(&d, 0, sizeof d);
    d.voxel_size = h;
    d.target_patches = target;
    d.samples_per_patch = spp;
    return rad__voxelize(s, &d, p);
}

/* ------------------------------------------------------------ tests */
static void test_box(void)
{
    static const float hs[] = {0.13f, 0.25f, 0.5f, 1.0f / 3.0f, 2.0f};
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p;
    size_t q;
    TEST_BEGIN("voxel_box_area_classes_samples");
    mesh_box(&M, 1);
    scene_from_mesh(&s, &M);
    CHECK(s.tri_count == 12, "box has %u triangles", s.tri_count);
    for (q = 0; q < sizeof hs / sizeof hs[0]; ++q) {
        double sum;
        uint32_t i, emissive_ok = 1;
        CHECK_RESULT(vox(&s, hs[q], 0, 16, &p), RAD_OK);
        if (!p.n) continue;
        sum = check_patches(&s, &p);
        CHECK_REL(sum, s.total_area, 1e-6);
        for (i = 0; i < p.n; ++i) {
            /* only the floor (+z, material 1) emits */
            int floor = p.axis[i] == 4;
            if (fabs(p.emission[3 * i + 2] - (floor ? 3.0 : 0.0)) > 1e-6) emissive_ok = 0;
            if (fabs(p.albedo[3 * i] - (floor ? 0.2 : 0.5)) > 1e-6) emissive_ok = 0;
        }
        CHECK(emissive_ok, "materials not carried to patches (h=%g)", hs[q]);
        CHECK(p.sample_count >= p.n, "samples %u < patches %u", p.sample_count, p.n);
        rad__patches_free(&s.hooks, &p);
    }
    /* h = 2: a single cell per axis (dims 1) holds everything */
    CHECK_RESULT(vox(&s, 2.0f, 0, 4, &p), RAD_OK);
    CHECK(p.n == 6 && p.dims[0] == 1 && p.dims[1] == 1 && p.dims[2] == 1, "n=%u dims %u %u %u", p.n,
          p.dims[0], p.dims[1], p.dims[2]);
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);

    /* an interior double-sided wall lying exactly on a grid plane (x = 0.5 for h = 1/3) must
     * not be counted twice */
    {
        double o[3], u[3], v[3];
        v3(o, 0.5, 0, 0); v3(u, 0, 1, 0); v3(v, 0, 0, 1); rad_test_geo_grid(&M, o, u, v, 3, 3, 0);
        v3(o, 0.5, 0, 0); v3(u, 0, 0, 1); v3(v, 0, 1, 0); rad_test_geo_grid(&M, o, u, v, 3, 3, 0);
    }
    scene_from_mesh(&s, &M);
    for (q = 0; q < sizeof hs / sizeof hs[0]; ++q) {
        CHECK_RESULT(vox(&s, hs[q], 0, 8, &p), RAD_OK);
        if (!p.n) continue;
        CHECK_REL(check_patches(&s, &p), s.total_area, 1e-6);
        rad__patches_free(&s.hooks, &p);
    }
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

static void rotate(double R[3][3], double ax, double ay, double az)
{
    double cx = cos(ax), sx = sin(ax), cy = cos(ay), sy = sin(ay), cz = cos(az), sz = sin(az);
    double X[3][3] = {{1, 0, 0}, {0, cx, -sx}, {0, sx, cx}};
    double Y[3][3] = {{cy, 0, sy}, {0, 1, 0}, {-sy, 0, cy}};
    double Z[3][3] = {{cz, -sz, 0}, {sz, cz, 0}, {0, 0, 1}};
    double T[3][3];
    int i, j, k;
    for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) {
            T[i][j] = 0;
            for (k = 0; k < 3; ++k) T[i][j] += Y[i][k] * X[k][j];
        }
    for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) {
            R[i][j] = 0;
            for (k = 0; k < 3; ++k) R[i][j] += Z[i][k] * T[k][j];
        }
}

/* A tilted 1 x 0.7 plane through (0.3, 0.2, 0.1), tessellated n x n. */
static void mesh_tilted(rad_test_geo *M, int n, double R[3][3])
{
    double o[3], u[3], v[3];
    int k;
    rotate(R, 0.61, -0.37, 0.23);
    for (k = 0; k < 3; ++k) {
        o[k] = (k == 0 ? 0.3 : k == 1 ? 0.2 : 0.1);
        u[k] = R[k][0] * 1.0;
        v[k] = R[k][1] * 0.7;
    }
    rad_test_geo_grid(M, o, u, v, n, n, 0);
}

static void test_tilted(void)
{
    static const int tess[] = {1, 7, 40};
    static const float hs[] = {0.05f, 0.1237f, 0.3f};
    size_t a, b;
    TEST_BEGIN("voxel_tilted_plane_area");
    for (a = 0; a < 3; ++a) {
        rad_test_geo M = {0};
        struct rad_scene s;
        double R[3][3];
        mesh_tilted(&M, tess[a], R);
        scene_from_mesh(&s, &M);
        for (b = 0; b < 3; ++b) {
            rad__patches p;
            CHECK_RESULT(vox(&s, hs[b], 0, 16, &p), RAD_OK);
            if (!p.n) continue;
            CHECK_REL(check_patches(&s, &p), s.total_area, 1e-6);
            rad__patches_free(&s.hooks, &p);
        }
        scene_free(&s);
        rad_test_geo_free(&M);
    }
    TEST_END();
}

typedef struct prog {
    int calls, bad, cancel_at;
    double last;
} prog;

static int prog_fn(const char *stage, double f, void *user)
{
    prog *g = (prog *)user;
    g->calls++;
    if (strcmp(stage, "voxelize") != 0 || !(f >= 0.0 && f <= 1.0) || f < g->last) g->bad++;
    g->last = f;
    return g->cancel_at && g->calls >= g->cancel_at;
}

static void test_target(void)
{
    static const uint32_t targets[] = {500, 2000, 300, 5000};
    rad_test_geo M = {0};
    struct rad_scene s;
    size_t q;
    TEST_BEGIN("voxel_target_patches");
    mesh_box(&M, 4);
    scene_from_mesh(&s, &M);
    for (q = 0; q < sizeof targets / sizeof targets[0]; ++q) {
        rad__voxelize_desc d;
        rad__patches p;
        prog g = {0, 0, 0, 0.0};
        memset(&d, 0, sizeof d);
        d.target_patches = targets[q];
        d.samples_per_patch = 8;
        d.progress = prog_fn;
        d.progress_user = &g;
        CHECK_RESULT(rad__voxelize(&s, &d, &p), RAD_OK);
        CHECK(fabs((double)p.n - targets[q]) <= 0.15 * targets[q], "target %u gave %u patches (h=%g)",
              targets[q], p.n, p.h);
        printf("  target %u -> %u patches, h = %g\n", targets[q], p.n, p.h);
        CHECK(g.calls >= 2 && g.bad == 0 && g.last == 1.0, "progress: %d calls, %d bad, last %g", g.calls,
              g.bad, g.last);
        rad__patches_free(&s.hooks, &p);
    }
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

/* Values per patch from a function of the centroid. */
static float *field(const rad__patches *p, int kind)
{
    float *v = (float *)malloc((size_t)p->n * 3 * sizeof(float));
    uint32_t i;
    for (i = 0; i < p->n; ++i) {
        const float *x = p->pos + 3 * i;
        if (kind == 0) {
            v[3 * i] = 0.7f;
            v[3 * i + 1] = 0.2f;
            v[3 * i + 2] = 0.1f;
        } else {
            v[3 * i] = (float)(1.0 + 2.0 * x[0] + 3.0 * x[1] - 1.5 * x[2]);
            v[3 * i + 1] = (float)(2.0 - x[0] + 0.5 * x[2]);
            v[3 * i + 2] = (float)(0.5 + 0.5 * x[1]);
        }
    }
    return v;
}

static void lin(const double x[3], double f[3])
{
    f[0] = 1.0 + 2.0 * x[0] + 3.0 * x[1] - 1.5 * x[2];
    f[1] = 2.0 - x[0] + 0.5 * x[2];
    f[2] = 0.5 + 0.5 * x[1];
}

/* A random unit normal within 60 degrees of n. */
static void tilted_normal(const double n[3], float out[3])
{
    double t[3], len;
    int k;
    for (;;) {
        for (k = 0; k < 3; ++k) t[k] = 2.0 * rnd() - 1.0;
        len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
        if (len > 0.1 && len <= 1.0) break;
    }
    for (k = 0; k < 3; ++k) t[k] = n[k] + 0.9 * t[k] / len;
    len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (k = 0; k < 3; ++k) out[k] = (float)(t[k] / len);
}

#define NPTS 2000

static void test_gather(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p;
    float *pts = (float *)malloc(NPTS * 3 * sizeof(float)), *nrm = (float *)malloc(NPTS * 3 * sizeof(float));
    float *out = (float *)malloc(NPTS * 3 * sizeof(float)), *val;
    double o[3], u[3], v[3], err, R[3][3], up[3] = {0, 0, 1};
    int i, k;
    TEST_BEGIN("voxel_gather_constant_linear");
    /* axis-aligned plane z = 0.3 over [0,1]^2, h = 0.1: cells 1..9 are full */
    v3(o, 0, 0, 0.3); v3(u, 1, 0, 0); v3(v, 0, 1, 0); rad_test_geo_grid(&M, o, u, v, 3, 3, 0);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, 0.1f, 0, 4, &p), RAD_OK);
    val = field(&p, 0);
    for (i = 0; i < NPTS; ++i) {
        pts[3 * i] = (float)rnd();
        pts[3 * i + 1] = (float)rnd();
        pts[3 * i + 2] = 0.3f;
        tilted_normal(up, nrm + 3 * i);
    }
    rad__patches_gather(&p, NPTS, pts, nrm, val, out);
    for (i = 0, err = 0; i < NPTS; ++i)
        for (k = 0; k < 3; ++k) err = dmax(err, fabs(out[3 * i + k] - val[k]));
    CHECK(err <= 1e-6, "constant field: max error %g", err);
    free(val);
    /* linear field, interior points (stencil of full cells only): exact up to float */
    val = field(&p, 1);
    for (i = 0; i < NPTS; ++i) {
        pts[3 * i] = (float)(0.1 + 0.8 * rnd());
        pts[3 * i + 1] = (float)(0.1 + 0.8 * rnd());
        nrm[3 * i] = nrm[3 * i + 1] = 0.0f;
        nrm[3 * i + 2] = 1.0f;
    }
    rad__patches_gather(&p, NPTS, pts, nrm, val, out);
    for (i = 0, err = 0; i < NPTS; ++i) {
        double x[3] = {pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]}, f[3];
        lin(x, f);
        for (k = 0; k < 3; ++k) err = dmax(err, fabs(out[3 * i + k] - f[k]));
    }
    CHECK(err <= 1e-5, "linear field on an axis plane interior: max error %g > 1e-5", err);
    printf("  linear field, axis plane interior: max error %.3g (tolerance 1e-5)\n", err);
    free(val);
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* tilted plane: constant exact; linear within 0.1 h |grad| at least 1.5 h from the edges */
    mesh_tilted(&M, 5, R);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, 0.1f, 0, 4, &p), RAD_OK);
    {
        double nrm_t[3] = {R[0][2], R[1][2], R[2][2]}, grad = sqrt(4 + 9 + 2.25), errc = 0, errl = 0;
        float *vc = field(&p, 0), *vl = field(&p, 1), *out2 = (float *)malloc(NPTS * 3 * sizeof(float));
        for (i = 0; i < NPTS; ++i) {
            double a = 0.15 + 0.7 * rnd(), b = 0.15 + 0.4 * rnd();
            for (k = 0; k < 3; ++k) {
                pts[3 * i + k] = (float)((k == 0 ? 0.3 : k == 1 ? 0.2 : 0.1) + R[k][0] * a + R[k][1] * b);
                nrm[3 * i + k] = (float)nrm_t[k];
            }
        }
        rad__patches_gather(&p, NPTS, pts, nrm, vc, out);
        rad__patches_gather(&p, NPTS, pts, nrm, vl, out2);
        for (i = 0; i < NPTS; ++i) {
            double x[3] = {pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]}, f[3];
            lin(x, f);
            for (k = 0; k < 3; ++k) {
                errc = dmax(errc, fabs(out[3 * i + k] - vc[k]));
                errl = dmax(errl, fabs(out2[3 * i + k] - f[k]));
            }
        }
        CHECK(errc <= 1e-6, "constant field on a tilted plane: max error %g", errc);
        /* patch centroids are off the cell centres on a tilted plane: error O(h |grad|) */
        CHECK(errl <= 0.1 * 0.1 * grad, "linear field on a tilted plane: max error %g > %g", errl,
              0.1 * 0.1 * grad);
        printf("  linear field, tilted plane interior: max error %.3g = %.3f h|grad| (tolerance 0.1 h|grad|)\n",
               errl, errl / (0.1 * grad));
        free(vc);
        free(vl);
        free(out2);
    }
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* box: constant everywhere on the walls, any normal facing into the room */
    mesh_box(&M, 2);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, 0.13f, 0, 4, &p), RAD_OK);
    val = field(&p, 0);
    for (i = 0; i < NPTS; ++i) {
        int face = i % 6, ax = face / 2;
        double n[3] = {0, 0, 0};
        for (k = 0; k < 3; ++k) pts[3 * i + k] = (float)rnd();
        pts[3 * i + ax] = (face & 1) ? 1.0f : 0.0f;
        n[ax] = (face & 1) ? -1.0 : 1.0;
        tilted_normal(n, nrm + 3 * i);
    }
    rad__patches_gather(&p, NPTS, pts, nrm, val, out);
    for (i = 0, err = 0; i < NPTS; ++i)
        for (k = 0; k < 3; ++k) err = dmax(err, fabs(out[3 * i + k] - val[k]));
    CHECK(err <= 1e-6, "constant field in a box: max error %g", err);
    /* degenerate inputs: zero normal, NaN position -> 0, no crash */
    pts[0] = NAN;
    nrm[3] = nrm[4] = nrm[5] = 0.0f;
    rad__patches_gather(&p, 2, pts, nrm, val, out);
    CHECK(out[0] == 0.0f && out[3] == 0.0f && out[4] == 0.0f, "degenerate point gave %g %g", out[0], out[3]);
    free(val);
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);
    free(pts);
    free(nrm);
    free(out);
    TEST_END();
}

static void test_leak(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p;
    const double h = 0.1;
    float *pts = (float *)malloc(NPTS * 3 * sizeof(float)), *nrm = (float *)malloc(NPTS * 3 * sizeof(float));
    float *out = (float *)malloc(NPTS * 3 * sizeof(float)), *val;
    double o[3], u[3], v[3], mx, mn, up[3] = {0, 0, 1}, down[3] = {0, 0, -1};
    uint32_t i;
    int k;
    TEST_BEGIN("voxel_gather_thin_wall_no_leak");
    /* Wall 0.1 h thick: room A below sees the face z = 0 (normal -z, lit: 1), room B above
     * sees the face z = 0.1 h (normal +z, dark: 0). */
    v3(o, 0, 0, 0); v3(u, 0, 1, 0); v3(v, 1, 0, 0); rad_test_geo_grid(&M, o, u, v, 4, 4, 0);
    v3(o, 0, 0, 0.1 * h); v3(u, 1, 0, 0); v3(v, 0, 1, 0); rad_test_geo_grid(&M, o, u, v, 4, 4, 0);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, (float)h, 0, 4, &p), RAD_OK);
    val = (float *)malloc((size_t)p.n * 3 * sizeof(float));
    for (i = 0; i < p.n; ++i)
        for (k = 0; k < 3; ++k) val[3 * i + k] = p.axis[i] == 5 ? 1.0f : 0.0f;
    for (i = 0; i < NPTS; ++i) {
        pts[3 * i] = (float)(-0.05 + 1.1 * rnd()); /* also beyond the wall's edges */
        pts[3 * i + 1] = (float)(-0.05 + 1.1 * rnd());
        pts[3 * i + 2] = (float)(0.1 * h);
        tilted_normal(up, nrm + 3 * i);
    }
    rad__patches_gather(&p, NPTS, pts, nrm, val, out);
    for (i = 0, mx = 0; i < 3 * NPTS; ++i) mx = dmax(mx, fabs(out[i]));
    CHECK(mx == 0.0, "dark side of a thin wall received %g", mx);
    for (i = 0; i < NPTS; ++i) {
        pts[3 * i + 2] = 0.0f;
        tilted_normal(down, nrm + 3 * i);
    }
    rad__patches_gather(&p, NPTS, pts, nrm, val, out);
    for (i = 0, mn = 1; i < 3 * NPTS; ++i) mn = out[i] < mn ? out[i] : mn;
    CHECK(mn == 1.0, "lit side of a thin wall got %g, expected exactly 1", mn);
    free(val);
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* Same class behind: lit floor A at z = 0 (+z, 1), dark floor B 1.2 h above it (+z, 0)
     * with a ceiling C (-z, 0) so that B lies in the lower half of its cell and the trilinear
     * stencil of points on B reaches A's cells. The behind-the-plane rule must reject A. */
    v3(o, 0, 0, 0); v3(u, 1, 0, 0); v3(v, 0, 1, 0); rad_test_geo_grid(&M, o, u, v, 2, 2, 0);
    v3(o, 0, 0, 1.2 * h); v3(u, 1, 0, 0); v3(v, 0, 1, 0); rad_test_geo_grid(&M, o, u, v, 2, 2, 0);
    v3(o, 0, 0, 3.8 * h); v3(u, 0, 1, 0); v3(v, 1, 0, 0); rad_test_geo_grid(&M, o, u, v, 2, 2, 0);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, (float)h, 0, 4, &p), RAD_OK);
    {
        double uz = (1.2 * h - p.origin[2]) / p.h - 0.5;
        uint32_t lit_layer = UINT32_MAX;
        val = (float *)malloc((size_t)p.n * 3 * sizeof(float));
        for (i = 0; i < p.n; ++i) {
            int lit = p.axis[i] == 4 && p.pos[3 * i + 2] < 0.5 * h;
            if (lit) lit_layer = p.cell[i] / (p.dims[0] * p.dims[1]);
            for (k = 0; k < 3; ++k) val[3 * i + k] = lit ? 1.0f : 0.0f;
        }
        CHECK(lit_layer != UINT32_MAX && (uint32_t)floor(uz) == lit_layer,
              "test setup: the stencil of B (layer %g) should reach A (layer %u)", floor(uz), lit_layer);
        for (i = 0; i < NPTS; ++i) {
            pts[3 * i] = (float)rnd();
            pts[3 * i + 1] = (float)rnd();
            pts[3 * i + 2] = (float)(1.2 * h);
            tilted_normal(up, nrm + 3 * i);
        }
        rad__patches_gather(&p, NPTS, pts, nrm, val, out);
        for (i = 0, mx = 0; i < 3 * NPTS; ++i) mx = dmax(mx, fabs(out[i]));
        CHECK(mx == 0.0, "surface above a lit parallel surface received %g", mx);
        free(val);
    }
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);
    free(pts);
    free(nrm);
    free(out);
    TEST_END();
}

/* Per-cell test field along x (cell index k), channel c: 0 a mild ramp, 1 a steep geometric
 * one (the extrapolation is clamped at both ends), 2 a falling ramp. */
static double edge_field(int c, double k)
{
    return c == 0 ? 1.0 + 0.1 * k : c == 1 ? 0.01 * pow(3.0, k) : 2.0 - 0.1 * k;
}

static double clamp_near(double t, double vn)
{
    return t < 0.5 * vn ? 0.5 * vn : t > 1.5 * vn ? 1.5 * vn : t;
}

static void test_gather_edge(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p;
    float *pts = (float *)malloc(NPTS * 3 * sizeof(float)), *nrm = (float *)malloc(NPTS * 3 * sizeof(float));
    float *out = (float *)malloc(NPTS * 3 * sizeof(float)), *val;
    double o[3], u[3], v[3], err = 0.0, flat = 0.0, h = 0.1, x0 = 0.03, x1 = 0.97;
    uint32_t i, kmin = UINT32_MAX, kmax = 0, ymin = UINT32_MAX, ymax = 0;
    int k, nband = 0, bad_range = 0;
    TEST_BEGIN("voxel_gather_edge_extrapolation");
    /* A lit wall z = 0.3 with open edges at x = 0.03 and 0.97 (mid-cell: the band between the
     * last patch centre and the edge is what the gather has to extrapolate), values set per
     * cell column k: along x the field is linear in the cell coordinate. */
    v3(o, x0, 0, 0.3); v3(u, x1 - x0, 0, 0); v3(v, 0, 1, 0); rad_test_geo_grid(&M, o, u, v, 3, 3, 0);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, (float)h, 0, 4, &p), RAD_OK);
    val = (float *)malloc((size_t)p.n * 3 * sizeof(float));
    for (i = 0; i < p.n; ++i) {
        uint32_t cx = p.cell[i] % p.dims[0], cy = (p.cell[i] / p.dims[0]) % p.dims[1];
        kmin = cx < kmin ? cx : kmin;
        kmax = cx > kmax ? cx : kmax;
        ymin = cy < ymin ? cy : ymin;
        ymax = cy > ymax ? cy : ymax;
        for (k = 0; k < 3; ++k) val[3 * i + k] = (float)edge_field(k, cx);
    }
    CHECK(kmax >= kmin + 2 && ymax >= ymin + 1, "test setup: cells x %u..%u, y %u..%u", kmin, kmax, ymin, ymax);
    /* x: a quarter of the points in each band past the first / last column centre, half over
     * the whole wall; y between the first and last row centres (no y edge) */
    for (i = 0; i < NPTS; ++i) {
        double y0 = p.origin[1] + (ymin + 0.5) * h, y1 = p.origin[1] + (ymax + 0.5) * h;
        double c0 = p.origin[0] + (kmin + 0.5) * h, c1 = p.origin[0] + (kmax + 0.5) * h;
        double a = i % 4 == 0 ? x0 : i % 4 == 1 ? c1 : x0, b = i % 4 == 0 ? c0 : x1;
        pts[3 * i] = (float)(a + (b - a) * rnd());
        pts[3 * i + 1] = (float)(y0 + (y1 - y0) * rnd());
        pts[3 * i + 2] = 0.3f;
        nrm[3 * i] = nrm[3 * i + 1] = 0.0f;
        nrm[3 * i + 2] = 1.0f;
    }
    rad__patches_gather(&p, NPTS, pts, nrm, val, out);
    for (i = 0; i < NPTS; ++i) {
        double ux = (pts[3 * i] - (double)p.origin[0]) / h - 0.5;
        int hi = ux > kmax, lo = ux < kmin;
        for (k = 0; k < 3; ++k) {
            double want, vn, fl;
            if (hi) { /* past the last centre: towards 2 v_K - v_(K-1), clamped */
                double f = ux - kmax;
                vn = edge_field(k, kmax);
                want = (1 - f) * vn + f * clamp_near(2 * vn - edge_field(k, kmax - 1), vn);
            } else if (lo) {
                double f = ux - (kmin - 1.0);
                vn = edge_field(k, kmin);
                want = (1 - f) * clamp_near(2 * vn - edge_field(k, kmin + 1), vn) + f * vn;
            } else {
                double i0 = floor(ux), f = ux - i0;
                vn = 0.0;
                want = (1 - f) * edge_field(k, i0) + f * edge_field(k, i0 + 1);
            }
            err = dmax(err, fabs(out[3 * i + k] - want) / want);
            if (k == 0) /* the mild ramp is never clamped: it follows the ramp to the edge */
                err = dmax(err, fabs(out[3 * i] - edge_field(0, ux)) / edge_field(0, ux));
            if (hi || lo) {
                fl = fabs(vn - want) / want; /* what holding the last value flat would miss by */
                flat = dmax(flat, fl);
                if (out[3 * i + k] < 0.5 * vn * (1 - 1e-6) || out[3 * i + k] > 1.5 * vn * (1 + 1e-6)) ++bad_range;
            }
        }
        nband += hi || lo;
    }
    CHECK(nband > NPTS / 3, "test setup: only %d points past the last patch centres", nband);
    CHECK(flat > 0.02, "test setup: a flat edge would be off by only %g", flat);
    CHECK(err <= 1e-5, "edge band: max relative error %g against the extrapolated ramp (flat: %g)", err, flat);
    CHECK(bad_range == 0, "%d values outside 0.5..1.5 of the nearest patch", bad_range);
    printf("  wall edge: %d of %d points past the last centres, max rel error %.2g (held flat: %.2g)\n", nband,
           NPTS, err, flat);
    free(val);
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);
    free(pts);
    free(nrm);
    free(out);
    TEST_END();
}

static void test_bad_input(void)
{
    rad_test_geo M = {0};
    struct rad_scene s, e;
    rad__patches p;
    rad__voxelize_desc d;
    TEST_BEGIN("voxel_bad_input");
    mesh_box(&M, 1);
    scene_from_mesh(&s, &M);
    memset(&d, 0, sizeof d);
    CHECK_RESULT(vox(&s, 1e-7f, 0, 4, &p), RAD_ERROR_LIMIT);
    CHECK(p.n == 0 && p.pos == NULL, "output not zeroed on failure");
    CHECK_RESULT(vox(&s, 1e-3f, 0, 4, &p), RAD_ERROR_LIMIT); /* 1001^3 cells */
    CHECK_RESULT(vox(&s, -1.0f, 0, 4, &p), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(vox(&s, (float)(1e30 * 1e30), 0, 4, &p), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__voxelize(NULL, &d, &p), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__voxelize(&s, NULL, &p), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__voxelize(&s, &d, NULL), RAD_ERROR_INVALID_ARGUMENT);
    memset(&e, 0, sizeof e);
    CHECK_RESULT(rad__voxelize(&e, &d, &p), RAD_ERROR_EMPTY_SCENE);
    s.tri_material[3] = 7;
    CHECK_RESULT(vox(&s, 0.2f, 0, 4, &p), RAD_ERROR_BAD_INDEX);
    s.tri_material[3] = 0;
    /* a target below what the scene can give still terminates with the closest */
    CHECK_RESULT(vox(&s, 0.0f, 1, 1, &p), RAD_OK);
    CHECK(p.n == 6, "target 1 on a box gave %u patches", p.n);
    rad__patches_free(&s.hooks, &p);
    rad__patches_free(&s.hooks, &p); /* zeroed: safe twice */
    CHECK(rad__patches_find(&p, 0, 0, 0, 0) == UINT32_MAX, "find on empty");
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

static int same(const void *a, const void *b, size_t n)
{
    return (a == NULL && b == NULL) || (a && b && memcmp(a, b, n) == 0);
}

static int patches_equal(const rad__patches *a, const rad__patches *b)
{
    size_t n = a->n, pc = a->piece_count, sc = a->sample_count;
    size_t cells = (size_t)a->dims[0] * a->dims[1] * a->dims[2];
    if (a->n != b->n || a->piece_count != b->piece_count || a->sample_count != b->sample_count ||
        a->h != b->h || memcmp(a->dims, b->dims, sizeof a->dims) || memcmp(a->origin, b->origin, sizeof a->origin))
        return 0;
    if (a->piece_vbegin[pc] != b->piece_vbegin[pc]) return 0;
    return same(a->pos, b->pos, 12 * n) && same(a->nrm, b->nrm, 12 * n) && same(a->area, b->area, 4 * n) &&
           same(a->albedo, b->albedo, 12 * n) && same(a->emission, b->emission, 12 * n) &&
           same(a->cell, b->cell, 4 * n) && same(a->axis, b->axis, n) &&
           same(a->piece_begin, b->piece_begin, 4 * (n + 1)) && same(a->piece_vbegin, b->piece_vbegin, 4 * (pc + 1)) &&
           same(a->piece_verts, b->piece_verts, 12 * (size_t)a->piece_vbegin[pc]) &&
           same(a->piece_nrm, b->piece_nrm, 12 * pc) && same(a->piece_tri, b->piece_tri, 4 * pc) &&
           same(a->sample_begin, b->sample_begin, 4 * (n + 1)) && same(a->sample_pos, b->sample_pos, 12 * sc) &&
           same(a->sample_nrm, b->sample_nrm, 12 * sc) && same(a->sample_area, b->sample_area, 4 * sc) &&
           same(a->key_sorted, b->key_sorted, 8 * n) && same(a->key_patch, b->key_patch, 4 * n) &&
           same(a->occupied, b->occupied, (cells + 7) / 8);
}

static void test_determinism_index(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches a, b;
    double R[3][3];
    TEST_BEGIN("voxel_deterministic_and_index");
    mesh_box(&M, 3);
    mesh_tilted(&M, 9, R);
    scene_from_mesh(&s, &M);
    CHECK_RESULT(vox(&s, 0.0f, 700, 16, &a), RAD_OK);
    CHECK_RESULT(vox(&s, 0.0f, 700, 16, &b), RAD_OK);
    CHECK(patches_equal(&a, &b), "two voxelizations of one scene differ");
    /* rebuild the lookup from cell/axis only, as after loading a file */
    rad__free(&s.hooks, b.key_sorted);
    rad__free(&s.hooks, b.key_patch);
    rad__free(&s.hooks, b.occupied);
    b.key_sorted = NULL;
    b.key_patch = NULL;
    b.occupied = NULL;
    CHECK_RESULT(rad__patches_index(&s.hooks, &b), RAD_OK);
    CHECK(patches_equal(&a, &b), "index rebuild differs");
    /* a second rebuild replaces the arrays (no leak: checked under the sanitizer) */
    CHECK_RESULT(rad__patches_index(&s.hooks, &b), RAD_OK);
    if (b.n > 1) {
        uint32_t c = b.cell[1];
        uint8_t ax = b.axis[1];
        b.cell[1] = b.cell[0];
        b.axis[1] = b.axis[0];
        CHECK_RESULT(rad__patches_index(&s.hooks, &b), RAD_ERROR_FORMAT);
        b.cell[1] = c;
        b.axis[1] = 6;
        CHECK_RESULT(rad__patches_index(&s.hooks, &b), RAD_ERROR_FORMAT);
        b.axis[1] = ax;
        b.cell[1] = b.dims[0] * b.dims[1] * b.dims[2];
        CHECK_RESULT(rad__patches_index(&s.hooks, &b), RAD_ERROR_FORMAT);
        b.cell[1] = c;
        CHECK(patches_equal(&a, &b), "failed rebuilds changed the lookup");
    }
    rad__patches_free(&s.hooks, &a);
    rad__patches_free(&s.hooks, &b);
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

/* ------------------------------------------------------------ allocation failures, cancel */
typedef struct failing {
    long count, fail_at, live;
} failing;

static void *fail_alloc(size_t size, void *user)
{
    failing *f = (failing *)user;
    void *q;
    if (f->count++ == f->fail_at) return NULL;
    q = malloc(size);
    if (q) f->live++;
    return q;
}

static void fail_free(void *ptr, void *user)
{
    failing *f = (failing *)user;
    if (ptr) f->live--;
    free(ptr);
}

static void test_failures(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p;
    failing f;
    long k;
    int mode, bad = 0, ok = 0;
    TEST_BEGIN("voxel_alloc_failures_cancel");
    mesh_box(&M, 2);
    scene_from_mesh(&s, &M);
    s.hooks.allocator.alloc = fail_alloc;
    s.hooks.allocator.free = fail_free;
    s.hooks.allocator.user = &f;
    for (mode = 0; mode < 2; ++mode) {
        for (k = 0; k < 10000; ++k) {
            rad_result r;
            f.count = 0;
            f.fail_at = k;
            f.live = 0;
            r = vox(&s, mode ? 0.0f : 0.21f, mode ? 300u : 0u, 9, &p);
            if (r == RAD_OK) {
                rad__patches_free(&s.hooks, &p);
                if (f.live != 0) bad++;
                ok = 1;
                break;
            }
            if (r != RAD_ERROR_OUT_OF_MEMORY || f.live != 0 || p.n != 0 || p.pos != NULL) {
                printf("  fail at %ld (mode %d): result %d, %ld blocks live\n", k, mode, (int)r, f.live);
                bad++;
            }
        }
        CHECK(ok, "never succeeded (mode %d)", mode);
        printf("  mode %d: %ld allocation points tested\n", mode, k);
    }
    CHECK(bad == 0, "%d allocation-failure runs misbehaved", bad);
    /* cancellation at every progress call leaves nothing behind */
    {
        int c, cancelled = 0;
        for (c = 1; c < 40; ++c) {
            rad__voxelize_desc d;
            prog g = {0, 0, 0, 0.0};
            rad_result r;
            g.cancel_at = c;
            memset(&d, 0, sizeof d);
            d.target_patches = 300;
            d.samples_per_patch = 4;
            d.progress = prog_fn;
            d.progress_user = &g;
            f.count = 0;
            f.fail_at = -1;
            f.live = 0;
            r = rad__voxelize(&s, &d, &p);
            if (r == RAD_OK) {
                rad__patches_free(&s.hooks, &p);
                break;
            }
            cancelled++;
            CHECK(r == RAD_ERROR_CANCELLED && f.live == 0, "cancel at call %d: result %d, %ld live", c, (int)r,
                  f.live);
        }
        CHECK(cancelled >= 2, "only %d cancellation points", cancelled);
    }
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

/* ------------------------------------------------------------ speed */
static void test_speed(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p;
    rad__voxelize_desc d;
    clock_t t0, t1, t2;
    int i, k;
    TEST_BEGIN("voxel_330k_triangles_16k_patches");
    /* a 10 x 8 x 3 room (walls finely tessellated: 128k triangles) and a sphere of 201k */
    rad_test_geo_room_sphere(&M, 1);
    scene_from_mesh(&s, &M);
    memset(&d, 0, sizeof d);
    d.target_patches = 16000;
    d.samples_per_patch = 16;
    t0 = clock();
    CHECK_RESULT(rad__voxelize(&s, &d, &p), RAD_OK);
    t1 = clock();
    if (p.n) {
        float *pts = (float *)malloc(1000000 * 3 * sizeof(float)), *nrm = (float *)malloc(1000000 * 3 * sizeof(float));
        float *out = (float *)malloc(1000000 * 3 * sizeof(float)), *val = field(&p, 1);
        double dt;
        for (i = 0; i < 1000000; ++i) {
            /* random points on the floor and the sphere */
            if (i & 1) {
                pts[3 * i] = (float)(10 * rnd());
                pts[3 * i + 1] = (float)(8 * rnd());
                pts[3 * i + 2] = 0.0f;
                nrm[3 * i] = nrm[3 * i + 1] = 0.0f;
                nrm[3 * i + 2] = 1.0f;
            } else {
                double a = 2 * rnd() - 1, b = 6.2831853 * rnd(), r = sqrt(1 - a * a);
                nrm[3 * i] = (float)(r * cos(b));
                nrm[3 * i + 1] = (float)(r * sin(b));
                nrm[3 * i + 2] = (float)a;
                pts[3 * i] = (float)(5 + 1.2 * nrm[3 * i]);
                pts[3 * i + 1] = (float)(4 + 1.2 * nrm[3 * i + 1]);
                pts[3 * i + 2] = (float)(1.5 + 1.2 * nrm[3 * i + 2]);
            }
        }
        t2 = clock();
        rad__patches_gather(&p, 1000000, pts, nrm, val, out);
        dt = (double)(clock() - t2) / CLOCKS_PER_SEC;
        {
            /* the two kinds separately: flat floor (one class) and sphere (up to 3 classes) */
            float *pf = (float *)malloc(500000 * 3 * sizeof(float)), *nf = (float *)malloc(500000 * 3 * sizeof(float));
            double tf = 0.0, ts = 0.0;
            int kind;
            for (kind = 0; kind < 2; ++kind) {
                for (i = 0; i < 500000; ++i)
                    for (k = 0; k < 3; ++k) {
                        pf[3 * i + k] = pts[3 * (2 * i + (kind == 0)) + k];
                        nf[3 * i + k] = nrm[3 * (2 * i + (kind == 0)) + k];
                    }
                t2 = clock();
                rad__patches_gather(&p, 500000, pf, nf, val, out);
                if (kind == 0) tf = (double)(clock() - t2) / CLOCKS_PER_SEC;
                else ts = (double)(clock() - t2) / CLOCKS_PER_SEC;
            }
            printf("  gather per point: floor %.0f ns, sphere %.0f ns\n", tf / 5e5 * 1e9, ts / 5e5 * 1e9);
            free(pf);
            free(nf);
            rad__patches_gather(&p, 1000000, pts, nrm, val, out);
        }
        {
            int zeros = 0;
            for (i = 0; i < 1000000; ++i)
                if (out[3 * i + 1] == 0.0f) zeros++;
            CHECK(zeros == 0, "%d gather points found no patch", zeros);
        }
        printf("  %u triangles -> %u patches (h = %g, dims %u %u %u), %u pieces, %u samples: voxelize %.2f s; "
               "gather 1M points %.2f s\n",
               s.tri_count, p.n, p.h, p.dims[0], p.dims[1], p.dims[2], p.piece_count, p.sample_count,
               (double)(t1 - t0) / CLOCKS_PER_SEC, dt);
        CHECK(fabs((double)p.n - 16000) <= 0.15 * 16000, "patch count %u", p.n);
        CHECK_REL(check_patches(&s, &p), s.total_area, 1e-6);
        free(pts);
        free(nrm);
        free(out);
        free(val);
    }
    /* how long the voxelize may take: tests/perf/perf_speed.c (make bench) */
    rad__patches_free(&s.hooks, &p);
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

/* ------------------------------------------------------------ hidden-surface culling */
/* Axis-aligned box lo..hi, faces split k x k, normals outward (out = 1) or inward; the face
 * with normal -z is left out when open_bottom (a block standing on a floor, as in the
 * Cornell box data). */
static void mesh_aabb(rad_test_geo *M, const double lo[3], const double hi[3], int out, int open_bottom, int k)
{
    int a, side;
    for (a = 0; a < 3; ++a)
        for (side = 0; side < 2; ++side) {
            int b = (a + 1) % 3, c = (a + 2) % 3, q;
            double o[3], u[3] = {0, 0, 0}, v[3] = {0, 0, 0};
            int normal_plus = side == 1; /* the face at hi[a] faces +a when outward */
            if (!out) normal_plus = !normal_plus;
            if (open_bottom && a == 2 && side == 0) continue;
            for (q = 0; q < 3; ++q) o[q] = lo[q];
            o[a] = side ? hi[a] : lo[a];
            /* u x v = +e_a for (u along b, v along c); swapped for -e_a */
            if (normal_plus) {
                u[b] = hi[b] - lo[b];
                v[c] = hi[c] - lo[c];
            } else {
                u[c] = hi[c] - lo[c];
                v[b] = hi[b] - lo[b];
            }
            rad_test_geo_grid(M, o, u, v, k, k, 0);
        }
}

static void scene_bvh(struct rad_scene *s)
{
    if (rad__bvh_build(NULL, s->tri_verts, s->tri_count, &s->bvh) != RAD_OK) exit(2);
}

static void scene_bvh_free(struct rad_scene *s)
{
    rad__bvh_destroy(NULL, s->bvh);
    s->bvh = NULL;
}

static rad_result vox_cull(const struct rad_scene *s, float h, int cull, rad__patches *p)
{
    rad__voxelize_desc d;
    memset(&d, 0, sizeof d);
    d.voxel_size = h;
    d.samples_per_patch = 16;
    d.cull = cull;
    return rad__voxelize(s, &d, p);
}

static double patch_area_sum(const rad__patches *p)
{
    double a = 0.0;
    uint32_t i;
    for (i = 0; i < p->n; ++i) a += p->area[i];
    return a;
}

/* Floor 0..1 x 0..1 (normal +z) with two open-bottomed blocks on it, one axis-aligned and
 * one turned by 30 degrees (so its footprint edges cross the sub-cells at an angle). */
static void mesh_floor_blocks(rad_test_geo *M)
{
    double o[3], u[3], v[3], lo[3], hi[3], ang = 30.0 * 3.14159265358979 / 180.0, c[2] = {0.7, 0.65};
    double cx = cos(ang), sx = sin(ang), hw = 0.12, hz = 0.25, corner[4][3];
    int i, k;
    v3(o, 0, 0, 0); v3(u, 1, 0, 0); v3(v, 0, 1, 0);
    rad_test_geo_grid(M, o, u, v, 4, 4, 0);
    v3(lo, 0.15, 0.2, 0.0); v3(hi, 0.45, 0.5, 0.3); /* footprint 0.3 x 0.3 */
    mesh_aabb(M, lo, hi, 1, 1, 2);
    /* the turned block: a 0.24 x 0.24 square footprint, sides then top, normals outward */
    for (i = 0; i < 4; ++i) {
        double px = (i == 1 || i == 2) ? hw : -hw, py = (i >= 2) ? hw : -hw;
        corner[i][0] = c[0] + cx * px - sx * py;
        corner[i][1] = c[1] + sx * px + cx * py;
        corner[i][2] = 0.0;
    }
    for (i = 0; i < 4; ++i) {
        const double *a = corner[i], *b = corner[(i + 1) % 4];
        double e[3];
        for (k = 0; k < 3; ++k) e[k] = b[k] - a[k];
        v3(v, 0, 0, hz);
        rad_test_geo_grid(M, a, e, v, 2, 2, 0); /* e x z points outward for a CCW footprint */
    }
    {
        double e1[3], e2[3];
        v3(o, corner[0][0], corner[0][1], hz);
        for (k = 0; k < 3; ++k) {
            e1[k] = corner[1][k] - corner[0][k];
            e2[k] = corner[3][k] - corner[0][k];
        }
        rad_test_geo_grid(M, o, e1, e2, 2, 2, 0);
    }
}

static void test_cull(void)
{
    rad_test_geo M = {0};
    struct rad_scene s;
    rad__patches p, q;
    double foot = 0.3 * 0.3 + 0.24 * 0.24, A;
    uint32_t i, j, bad = 0;
    static const float hs[] = {0.1f, 0.0737f, 0.23f};
    int t;
    TEST_BEGIN("voxel_cull");

    /* floor under blocks: exactly the footprints go, to within the sub-cell resolution */
    mesh_floor_blocks(&M);
    scene_from_mesh(&s, &M);
    scene_bvh(&s);
    for (t = 0; t < 3; ++t) {
        CHECK_RESULT(vox_cull(&s, hs[t], 1, &p), RAD_OK);
        A = check_patches(&s, &p);
        printf("  h %.4g: culled %.6f of footprint %.6f, %u patches gone, %u trimmed\n", hs[t], p.culled_area,
               foot, p.culled_patches, p.culled_partial);
        /* the boundary is resolved to a sub-cell (h / 8): at most half of one along the
         * footprints' perimeter (4 * 0.3 + 4 * 0.24) */
        CHECK_NEAR(p.culled_area, foot, 2.16 * hs[t] / 16.0);
        CHECK_NEAR(A, s.total_area - foot, 2.16 * hs[t] / 16.0);
        CHECK_REL(A + p.culled_area, s.total_area, 1e-6);
        CHECK(p.culled_partial > 0, "no partly hidden patch at h %g", hs[t]);
        if (t == 0) CHECK(p.culled_patches > 0, "no whole patch culled at h %g", hs[t]);
        /* no floor sample inside a footprint (more than one sub-cell from its edge) */
        for (i = 0; i < p.n; ++i) {
            if (p.axis[i] != 4) continue;
            for (j = p.sample_begin[i]; j < p.sample_begin[i + 1]; ++j) {
                const float *x = p.sample_pos + 3 * j;
                double m = hs[t] / 8.0, dx = x[0] - 0.7, dy = x[1] - 0.65;
                double ux = cos(0.5236) * dx + sin(0.5236) * dy, uy = -sin(0.5236) * dx + cos(0.5236) * dy;
                if (x[2] > 1e-4) continue; /* the block tops face +z too */
                if ((x[0] > 0.15 + m && x[0] < 0.45 - m && x[1] > 0.2 + m && x[1] < 0.5 - m) ||
                    (fabs(ux) < 0.12 - m && fabs(uy) < 0.12 - m))
                    bad++;
            }
        }
        CHECK(bad == 0, "%u floor samples under a block at h %g", bad, hs[t]);
        /* off: everything stays, no counts */
        CHECK_RESULT(vox_cull(&s, hs[t], 0, &q), RAD_OK);
        CHECK_REL(patch_area_sum(&q), s.total_area, 1e-6);
        CHECK(q.culled_patches == 0 && q.culled_partial == 0 && q.culled_area == 0.0, "counts without culling");
        CHECK(q.n == p.n + p.culled_patches, "patches %u with culling + %u culled != %u without", p.n,
              p.culled_patches, q.n);
        rad__patches_free(NULL, &q);
        /* deterministic */
        CHECK_RESULT(vox_cull(&s, hs[t], 1, &q), RAD_OK);
        CHECK(q.n == p.n && q.piece_count == p.piece_count && q.sample_count == p.sample_count &&
                  memcmp(q.area, p.area, p.n * sizeof(float)) == 0 &&
                  memcmp(q.sample_pos, p.sample_pos, 3 * (size_t)p.sample_count * sizeof(float)) == 0,
              "two culled voxelizations differ");
        rad__patches_free(NULL, &q);
        rad__patches_free(NULL, &p);
    }
    scene_bvh_free(&s);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* an open plane: nothing culled, the same patches as without culling */
    {
        double o[3], u[3], v[3];
        v3(o, 0, 0, 0); v3(u, 1, 0, 0); v3(v, 0, 1, 0.2);
        rad_test_geo_grid(&M, o, u, v, 3, 3, 0);
    }
    scene_from_mesh(&s, &M);
    scene_bvh(&s);
    CHECK_RESULT(vox_cull(&s, 0.1f, 1, &p), RAD_OK);
    CHECK_RESULT(vox_cull(&s, 0.1f, 0, &q), RAD_OK);
    CHECK(p.culled_area == 0.0 && p.culled_patches == 0 && p.culled_partial == 0, "open plane culled: %g",
          p.culled_area);
    CHECK(p.n == q.n && p.sample_count == q.sample_count && memcmp(p.area, q.area, p.n * sizeof(float)) == 0,
          "open plane: patches differ with culling");
    rad__patches_free(NULL, &p);
    rad__patches_free(NULL, &q);
    scene_bvh_free(&s);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* a closed room (inward normals) with a floating cube: nothing may go (furnace scenes) */
    {
        double lo[3] = {0.4, 0.35, 0.3}, hi[3] = {0.6, 0.55, 0.5};
        mesh_box(&M, 3);
        mesh_aabb(&M, lo, hi, 1, 0, 1);
    }
    scene_from_mesh(&s, &M);
    scene_bvh(&s);
    CHECK_RESULT(vox_cull(&s, 0.09f, 1, &p), RAD_OK);
    CHECK(p.culled_area == 0.0 && p.culled_patches == 0, "closed room lost %g of its area", p.culled_area);
    CHECK_REL(check_patches(&s, &p), s.total_area, 1e-6);
    rad__patches_free(NULL, &p);
    scene_bvh_free(&s);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* a solid box (outward normals) holding a cube inside: the inner cube goes entirely, the
     * outside of the box stays */
    {
        double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, lo2[3] = {0.4, 0.35, 0.3}, hi2[3] = {0.6, 0.55, 0.5};
        mesh_aabb(&M, lo, hi, 1, 0, 2);
        mesh_aabb(&M, lo2, hi2, 1, 0, 1);
    }
    scene_from_mesh(&s, &M);
    scene_bvh(&s);
    CHECK_RESULT(vox_cull(&s, 0.09f, 1, &p), RAD_OK);
    CHECK_REL(p.culled_area, 6 * 0.04, 1e-5);
    CHECK_REL(patch_area_sum(&p), 6.0, 1e-5);
    for (i = 0, bad = 0; i < p.n; ++i) {
        const float *x = p.pos + 3 * i;
        if (x[0] > 0.3 && x[0] < 0.7 && x[1] > 0.3 && x[1] < 0.7 && x[2] > 0.2 && x[2] < 0.6) bad++;
    }
    CHECK(bad == 0, "%u patches of the enclosed cube left", bad);
    rad__patches_free(NULL, &p);
    scene_bvh_free(&s);
    scene_free(&s);
    rad_test_geo_free(&M);

    /* two solid boxes side by side: the touching faces (one each, coincident) go */
    {
        double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, lo2[3] = {1, 0, 0}, hi2[3] = {2, 1, 1};
        mesh_aabb(&M, lo, hi, 1, 0, 2);
        mesh_aabb(&M, lo2, hi2, 1, 0, 2);
    }
    scene_from_mesh(&s, &M);
    scene_bvh(&s);
    CHECK_RESULT(vox_cull(&s, 0.13f, 1, &p), RAD_OK);
    CHECK_REL(p.culled_area, 2.0, 1e-5);
    CHECK_REL(patch_area_sum(&p), 10.0, 1e-5);
    rad__patches_free(NULL, &p);
    scene_bvh_free(&s);
    scene_free(&s);
    rad_test_geo_free(&M);
    TEST_END();
}

int main(void)
{
    test_box();
    test_tilted();
    test_target();
    test_gather();
    test_gather_edge();
    test_leak();
    test_bad_input();
    test_determinism_index();
    test_failures();
    test_speed();
    test_cull();
    return TEST_EXIT();
}
