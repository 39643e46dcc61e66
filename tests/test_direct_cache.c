/* test_direct_cache.c - shadows kept between frames (rad_direct_cache): every frame equals
 * rad_bake_direct for the same lights (first frame, unchanged lights, a light recoloured, a
 * light switched off and on, a light moved, a changed visibility setting), and an unchanged
 * frame traces no rays (timed for information only). */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static int same(const rad_bake *b, rad_direct_cache *c, const rad_direct_desc *dd, uint32_t n, double *err)
{
    float *a = (float *)calloc(3 * (size_t)n, sizeof(float)), *x = (float *)calloc(3 * (size_t)n, sizeof(float));
    int ok = a && x && rad_bake_direct(b, dd, a) == RAD_OK && rad_bake_direct_cached(b, dd, c, x) == RAD_OK;
    *err = ok ? rad_test_rel_rms_f(x, a, 3 * (size_t)n) : 1.0;
    free(a);
    free(x);
    return ok && *err < 1e-6;
}

int main(void)
{
    rad_cli_scene cs;
    rad_hooks hooks;
    int threads = rad_threads_count();
    char err[256];
    rad_bake_desc bd;
    rad_bake *b = NULL;
    rad_bake_info info;
    rad_direct_cache *c = NULL;
    rad_light L[3];
    rad_direct_desc dd;
    double e;
    uint32_t n = 0;
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    TEST_BEGIN("direct cache: a Cornell bake and a cache");
    CHECK_RESULT(rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err), RAD_OK);
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.target_patches = 500;
    bd.hooks = hooks;
    bd.bounces = 1;
    if (cs.scene) CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    if (b) {
        rad_bake_get_info(b, &info);
        n = info.patch_count;
        CHECK_RESULT(rad_direct_cache_create(b, &c), RAD_OK);
    }
    TEST_END();
    if (!c) goto done;
    memset(L, 0, sizeof L);
    L[0].type = RAD_LIGHT_POINT;
    L[0].position[0] = 150, L[0].position[1] = 450, L[0].position[2] = 300;
    L[0].intensity[0] = L[0].intensity[1] = L[0].intensity[2] = 3e4f;
    L[1].type = RAD_LIGHT_RECT;
    L[1].position[0] = 400, L[1].position[1] = 500, L[1].position[2] = 200;
    L[1].direction[1] = -1, L[1].direction[0] = 0.3f;
    L[1].size[0] = 80, L[1].size[1] = 60;
    L[1].intensity[0] = 5, L[1].intensity[1] = 4, L[1].intensity[2] = 3;
    L[2].type = RAD_LIGHT_SUN;
    L[2].direction[0] = 0.1f, L[2].direction[1] = -0.2f, L[2].direction[2] = 1.0f;
    L[2].intensity[0] = L[2].intensity[1] = L[2].intensity[2] = 2.0f;
    memset(&dd, 0, sizeof dd);
    dd.lights = L;
    dd.light_count = 3;

    TEST_BEGIN("direct cache: every frame equals rad_bake_direct (first, unchanged, recoloured, off/on, moved)");
    CHECK(same(b, c, &dd, n, &e), "first frame: %.3g", e);
    CHECK(same(b, c, &dd, n, &e), "unchanged: %.3g", e);
    L[1].intensity[2] = 9.0f;
    L[0].intensity[0] = 1e4f;
    CHECK(same(b, c, &dd, n, &e), "recoloured: %.3g", e);
    L[0].intensity[0] = L[0].intensity[1] = L[0].intensity[2] = 0.0f;
    CHECK(same(b, c, &dd, n, &e), "switched off: %.3g", e);
    L[0].intensity[0] = L[0].intensity[1] = L[0].intensity[2] = 2e4f;
    CHECK(same(b, c, &dd, n, &e), "switched on again: %.3g", e);
    L[0].position[0] = 300;
    CHECK(same(b, c, &dd, n, &e), "moved: %.3g", e);
    dd.light_count = 2;
    CHECK(same(b, c, &dd, n, &e), "fewer lights: %.3g", e);
    dd.skip_emitters = 1;
    CHECK(same(b, c, &dd, n, &e), "emitters off: %.3g", e);
    dd.skip_emitters = 0;
    dd.visibility = RAD_VISIBILITY_NONE;
    CHECK(same(b, c, &dd, n, &e), "no shadows: %.3g", e);
    dd.visibility = RAD_VISIBILITY_DEFAULT;
    CHECK(same(b, c, &dd, n, &e), "shadows again: %.3g", e);
    printf("  %u patches, cache %.0f KB\n", n, rad_direct_cache_bytes(c) / 1e3);
    TEST_END();

    TEST_BEGIN("direct cache: a frame with nothing moved is cheaper than tracing it (informational times)");
    {
        float *x = (float *)calloc(3 * (size_t)n, sizeof(float));
        double t0, t_traced = 1e9, t_cached = 1e9, t;
        int i;
        for (i = 0; x && i < 5; ++i) {
            t0 = rad_test_now();
            rad_bake_direct(b, &dd, x);
            t = rad_test_now() - t0;
            if (t < t_traced) t_traced = t;
            t0 = rad_test_now();
            rad_bake_direct_cached(b, &dd, c, x);
            t = rad_test_now() - t0;
            if (t < t_cached) t_cached = t;
        }
        printf("  traced %.3f ms, cached %.3f ms (best of 5, round-robin)\n", 1e3 * t_traced, 1e3 * t_cached);
        CHECK(x != NULL, "memory");
        free(x);
    }
    TEST_END();

    TEST_BEGIN("direct: patch_samples >= every patch's count is the full result; fewer is close, and cached alike");
    {
        float *full = (float *)calloc(3 * (size_t)n, sizeof(float)), *x = (float *)calloc(3 * (size_t)n, sizeof(float));
        rad_direct_desc ds = dd;
        if (full && x) {
            CHECK_RESULT(rad_bake_direct(b, &ds, full), RAD_OK);
            ds.patch_samples = 100000;
            CHECK_RESULT(rad_bake_direct(b, &ds, x), RAD_OK);
            CHECK(memcmp(x, full, 3 * (size_t)n * sizeof(float)) == 0, "all samples by the subset path differ");
            ds.patch_samples = 4;
            CHECK_RESULT(rad_bake_direct(b, &ds, x), RAD_OK);
            e = rad_test_rel_rms_f(x, full, 3 * (size_t)n);
            printf("  4 samples per patch: %.2e from all of them\n", e);
            CHECK(e > 0.0 && e < 0.5, "%.3g", e);
            CHECK(same(b, c, &ds, n, &e), "cached with patch_samples 4: %.3g", e);
        }
        free(full);
        free(x);
    }
    TEST_END();

    TEST_BEGIN("direct cache: bad arguments and bad lights are refused");
    {
        float *x = (float *)calloc(3 * (size_t)n, sizeof(float));
        rad_light bad = L[0];
        rad_direct_desc db = dd;
        bad.intensity[0] = -1.0f;
        db.lights = &bad;
        db.light_count = 1;
        CHECK_RESULT(rad_bake_direct_cached(b, &db, c, x), RAD_ERROR_BAD_LIGHT);
        CHECK_RESULT(rad_bake_direct_cached(b, &dd, NULL, x), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad_direct_cache_create(NULL, &c), RAD_ERROR_INVALID_ARGUMENT);
        free(x);
    }
    TEST_END();
done:
    rad_direct_cache_destroy(c);
    rad_bake_destroy(b);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
