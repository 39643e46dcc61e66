/* perf_numerics.c - the timing side of tests/numerics/test_numerics.c (items 5 and 6), run by
 * `make bench` (scripts/bench.mk) on a quiet machine: the test checks the same runs by value
 * (no subnormal values; a refusal before any form-factor work), this program times them and
 * exits 1 on a regression of the size the test used to assert:
 *   point     direct + relight at point-light intensity 1e-20 vs 1          ratio < 3
 *   emission  direct + relight with every Ke x 1e-20 vs x 1                  ratio < 3
 *   refusal   a bake refused by max_memory vs the whole bake                 ratio < 0.1
 * plus an informational probe below the supported range (direct x 1e-34). */
#include "numerics/common.h"
#include "sceneio.h"
#include "threads.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static rad_hooks g_hooks;
static int g_threads;
static int g_failed;

static void report(const char *name, double ratio, double bound, const char *what)
{
    int ok = ratio < bound;
    printf("perf %-8s x%.3f (bound x%.2g): %s%s\n", name, ratio, bound, what, ok ? "" : "  REGRESSION");
    if (!ok) g_failed = 1;
}

/* Min over reps of the time of direct + relight, for two setups measured alternately (so a
 * burst of load on a shared machine hits both alike). */
static void time_pair(const rad_bake *ba, rad_device *da, const rad_direct_desc *dda, const rad_bake *bb,
                      rad_device *db, const rad_direct_desc *ddb, float *d, float *y, size_t len, int reps, double *ta, double *tb)
{
    int i;
    *ta = *tb = HUGE_VAL;
    for (i = 0; i < reps; ++i) {
        double t0 = rad_test_now(), dt;
        rad_bake_direct(ba, dda, d);
        rad_device_relight(da, d, len, y, len);
        dt = rad_test_now() - t0;
        if (dt < *ta) *ta = dt;
        t0 = rad_test_now();
        rad_bake_direct(bb, ddb, d);
        rad_device_relight(db, d, len, y, len);
        dt = rad_test_now() - t0;
        if (dt < *tb) *tb = dt;
    }
}

static rad_device *device_for(const rad_bake *b, const rad_hooks *hooks)
{
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix m;
    memset(&dv, 0, sizeof dv);
    dv.backend = RAD_BACKEND_CPU;
    if (hooks) dv.hooks = *hooks;
    if (rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &m) || rad_device_create(&dv, &dev) ||
        rad_device_upload_matrix(dev, &m)) {
        rad_device_destroy(dev);
        return NULL;
    }
    return dev;
}

static void perf_intensity(const rad_scene *cornell)
{
    rad_bake *b1, *be1 = NULL, *be0 = NULL;
    rad_bake_info info;
    rad_device *dev = NULL, *ds = NULL, *de1 = NULL, *de0 = NULL;
    rad_light lhi, llo;
    rad_direct_desc dhi, dlo, de;
    num_soup soup;
    rad_result r;
    float *d = NULL, *y = NULL, *d1 = NULL;
    double t_ref, t_lo, t1, t2;
    uint32_t n, k;
    int it;
    char what[160];
    memset(&soup, 0, sizeof soup);
    b1 = num_bake(cornell, 0.0f, 400, RAD_BOUNCES_INFINITE, 0, &g_hooks, &r);
    if (!b1 || !num_soup_from_scene(cornell, &soup) || !(dev = device_for(b1, &g_hooks))) {
        printf("perf point: setup failed\n");
        g_failed = 1;
        goto done;
    }
    rad_bake_get_info(b1, &info);
    n = info.patch_count;
    d = (float *)calloc((size_t)3 * n, sizeof(float));
    y = (float *)calloc((size_t)3 * n, sizeof(float));
    d1 = (float *)calloc((size_t)3 * n, sizeof(float));
    if (!d || !y || !d1) goto done;

    num_cornell_point_light(&lhi, &dhi, 1.0f);
    num_cornell_point_light(&llo, &dlo, 1e-20f);
    time_pair(b1, dev, &dhi, b1, dev, &dlo, d, y, (size_t)3 * n, 15, &t_ref, &t_lo);
    snprintf(what, sizeof what, "point light, direct+relight %.3f ms at I=1e-20 vs %.3f ms at I=1 (%u patches)",
             1e3 * t_lo, 1e3 * t_ref, n);
    report("point", t_lo / t_ref, 3.0, what);

    /* below the range (informational): direct x 1e-34 puts most S_ij x_j products in the
     * subnormal range; the relight alone on a serial device (no thread start-up) */
    if ((ds = device_for(b1, NULL)) != NULL) {
        rad_bake_direct(b1, &dhi, d1);
        for (k = 0; k < 3 * n; ++k) d[k] = d1[k] * 1e-34f;
        t1 = t2 = HUGE_VAL;
        for (it = 0; it < 41; ++it) {
            double t0 = rad_test_now(), dt;
            rad_device_relight(ds, d1, (size_t)3 * n, y, (size_t)3 * n);
            dt = rad_test_now() - t0;
            if (dt < t1) t1 = dt;
            t0 = rad_test_now();
            rad_device_relight(ds, d, (size_t)3 * n, y, (size_t)3 * n);
            dt = rad_test_now() - t0;
            if (dt < t2) t2 = dt;
        }
        printf("perf probe    x%.3f (informational): relight alone %.3f ms at direct x1e-34 vs %.3f ms at x1, "
               "%lu subnormal products, %lu subnormal outputs\n",
               t2 / t1, 1e3 * t2, 1e3 * t1, (unsigned long)num_count_subnormal_products(b1, d),
               (unsigned long)num_count_subnormal(y, (size_t)3 * n));
    }

    /* emission: re-baked with Ke x 1 and x 1e-20 at the same voxel size (same patches, S) */
    memset(&de, 0, sizeof de);
    de.emitter_samples = 16;
    be1 = num_bake_scaled_emission(&soup, 1.0, info.voxel_size, &g_hooks, &r);
    be0 = num_bake_scaled_emission(&soup, 1e-20, info.voxel_size, &g_hooks, &r);
    if (!be1 || !be0 || !(de1 = device_for(be1, &g_hooks)) || !(de0 = device_for(be0, &g_hooks))) {
        printf("perf emission: setup failed\n");
        g_failed = 1;
        goto done;
    }
    time_pair(be1, de1, &de, be0, de0, &de, d, y, (size_t)3 * n, 5, &t_ref, &t_lo);
    snprintf(what, sizeof what, "emitters, direct+relight %.2f ms at Ke x1e-20 vs %.2f ms at x1", 1e3 * t_lo,
             1e3 * t_ref);
    report("emission", t_lo / t_ref, 3.0, what);
done:
    rad_device_destroy(dev);
    rad_device_destroy(ds);
    rad_device_destroy(de1);
    rad_device_destroy(de0);
    rad_bake_destroy(b1);
    rad_bake_destroy(be1);
    rad_bake_destroy(be0);
    num_soup_free(&soup);
    free(d);
    free(y);
    free(d1);
}

static void quiet_log(int level, const char *msg, void *user)
{
    (void)level;
    (void)msg;
    (void)user;
}

static double timed_bake(const rad_scene *s, float voxel, uint64_t limit, const rad_hooks *hooks, rad_result *res)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    double t0;
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.voxel_size = voxel;
    d.bounces = RAD_BOUNCES_INFINITE;
    d.max_memory = limit;
    d.hooks = *hooks;
    t0 = rad_test_now();
    *res = rad_bake_create(&d, &b);
    t0 = rad_test_now() - t0;
    rad_bake_destroy(b);
    return t0;
}

static void perf_refusal(const rad_scene *cornell)
{
    rad_hooks hq = g_hooks;
    rad_bake *b;
    rad_bake_info info;
    rad_result r, r2;
    double t_full, t_ref;
    uint32_t n;
    char what[160];
    hq.log = quiet_log;
    b = num_bake(cornell, 0.0f, 700, RAD_BOUNCES_INFINITE, 0, &g_hooks, &r);
    if (!b) {
        printf("perf refusal: bake failed\n");
        g_failed = 1;
        return;
    }
    rad_bake_get_info(b, &info);
    n = info.patch_count;
    rad_bake_destroy(b);
    t_full = timed_bake(cornell, info.voxel_size, 0, &g_hooks, &r);
    t_ref = timed_bake(cornell, info.voxel_size, (uint64_t)n * n * 12u / 2u, &hq, &r2);
    if (r != RAD_OK || r2 != RAD_ERROR_LIMIT) {
        printf("perf refusal: unexpected results %s / %s\n", rad_result_string(r), rad_result_string(r2));
        g_failed = 1;
        return;
    }
    snprintf(what, sizeof what, "max_memory = half of S refused in %.4f s, the whole bake %.3f s (%u patches)", t_ref,
             t_full, n);
    report("refusal", t_ref / t_full, 0.1, what);
}

int main(void)
{
    rad_cli_scene cs;
    char err[256];
    memset(&g_hooks, 0, sizeof g_hooks);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    if (rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err) != RAD_OK) {
        printf("perf_numerics: cornell: %s\n", err);
        return 1;
    }
    perf_intensity(cs.scene);
    perf_refusal(cs.scene);
    rad_cli_scene_free(&cs);
    printf("perf_numerics: %s (%d threads)\n", g_failed ? "REGRESSION (or failure) above" : "all within bounds",
           g_threads);
    return g_failed;
}
