/* common.h - shared helpers of the numerics tests (tests/numerics/test_*.c): a
 * deterministic RNG, bake/relight wrappers and error measures (the clock, rel RMS and the
 * triangle soup with quads and boxes are in tests/helpers.h). Header-only (static
 * functions), included by each numerics test. */
#ifndef RAD_TESTS_NUMERICS_COMMON_H
#define RAD_TESTS_NUMERICS_COMMON_H

#include "helpers.h"
#include "rad.h"
#include "test.h"

#include <stdint.h>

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
    if (!r) r = rad_device_relight(dev, direct, indirect);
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

#endif
