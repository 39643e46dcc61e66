/* common.h - shared helpers of the numerics tests (tests/numerics/test_*.c) and of
 * tests/perf/perf_numerics.c: a deterministic RNG, bake/relight wrappers, error measures and
 * the intensity-range setup (the clock, rel RMS and the triangle soup with quads and boxes
 * are in tests/helpers.h). Header-only (static functions). */
#ifndef RAD_TESTS_NUMERICS_COMMON_H
#define RAD_TESTS_NUMERICS_COMMON_H

#include "helpers.h"
#include "rad.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__)
#define NUM_UNUSED __attribute__((unused))
#else
#define NUM_UNUSED
#endif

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

/* ------------------------------------------------------------ intensity range (item 5) */
/* A scene as a triangle soup (9 floats and one material per kept triangle), so that it can be
 * rebuilt with scaled emission (shared with the benchmark tests/perf/perf_numerics.c). */
typedef struct num_soup {
    float *tri;
    rad_material *mats;
    uint32_t nt;
} num_soup;

static NUM_UNUSED void num_soup_free(num_soup *c)
{
    free(c->tri);
    free(c->mats);
    memset(c, 0, sizeof *c);
}

/* 1 on success. */
static NUM_UNUSED int num_soup_from_scene(const rad_scene *s, num_soup *out)
{
    rad_scene_info si;
    uint32_t t;
    memset(out, 0, sizeof *out);
    if (rad_scene_get_info(s, &si)) return 0;
    out->nt = (uint32_t)si.triangle_count;
    out->tri = (float *)calloc((size_t)9 * out->nt, sizeof(float));
    out->mats = (rad_material *)calloc(out->nt ? out->nt : 1, sizeof(rad_material));
    if (!out->tri || !out->mats) {
        num_soup_free(out);
        return 0;
    }
    for (t = 0; t < out->nt; ++t) rad_scene_get_triangle(s, t, out->tri + 9 * (size_t)t, NULL, &out->mats[t]);
    return 1;
}

/* The soup baked (k = inf, at the voxel size given) with every Ke multiplied by e. */
static NUM_UNUSED rad_bake *num_bake_scaled_emission(const num_soup *c, double e, float voxel, const rad_hooks *hooks,
                                                     rad_result *res)
{
    rad_test_geo g;
    rad_material *mats = (rad_material *)calloc(c->nt ? c->nt : 1, sizeof *mats);
    rad_scene *sc;
    rad_bake *b = NULL;
    uint32_t t;
    memset(&g, 0, sizeof g);
    if (!mats) { *res = RAD_ERROR_OUT_OF_MEMORY; return NULL; }
    for (t = 0; t < c->nt; ++t) {
        double v[3][3];
        int k, q;
        for (q = 0; q < 3; ++q)
            for (k = 0; k < 3; ++k) v[q][k] = c->tri[9 * (size_t)t + 3 * (size_t)q + (size_t)k];
        rad_test_geo_tri(&g, v[0], v[1], v[2], t);
        mats[t] = c->mats[t];
        for (k = 0; k < 3; ++k) mats[t].emission[k] = (float)(c->mats[t].emission[k] * e);
    }
    sc = rad_test_geo_scene(&g, mats, c->nt, hooks, res);
    rad_test_geo_free(&g);
    free(mats);
    if (sc) b = num_bake(sc, voxel, 0, RAD_BOUNCES_INFINITE, 0, hooks, res);
    rad_scene_destroy(sc);
    return b;
}

/* One point light of intensity I in the Cornell box (millimetres), emitters skipped. */
static NUM_UNUSED void num_cornell_point_light(rad_light *L, rad_direct_desc *dd, float I)
{
    memset(L, 0, sizeof *L);
    L->type = RAD_LIGHT_POINT;
    L->position[0] = 278.0f;
    L->position[1] = 450.0f;
    L->position[2] = 250.0f;
    L->intensity[0] = L->intensity[1] = L->intensity[2] = I;
    memset(dd, 0, sizeof *dd);
    dd->lights = L;
    dd->light_count = 1;
    dd->skip_emitters = 1;
}

static NUM_UNUSED size_t num_count_subnormal(const float *v, size_t n)
{
    size_t i, c = 0;
    for (i = 0; i < n; ++i)
        if (v[i] != 0.0f && fabsf(v[i]) < FLT_MIN) c++;
    return c;
}

/* Products S_ij x_j that are subnormal in float (what the CPU multiply computes). */
static NUM_UNUSED size_t num_count_subnormal_products(const rad_bake *b, const float *x)
{
    rad_matrix m;
    size_t i, j, c = 0, n;
    int ch;
    if (rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &m)) return 0;
    n = m.n;
    for (ch = 0; ch < 3; ++ch)
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                float p = m.rgb[ch][i * n + j] * x[3 * j + (size_t)ch];
                if (p != 0.0f && fabsf(p) < FLT_MIN) c++;
            }
    return c;
}

#endif
