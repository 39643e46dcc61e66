/* test_gl_frame.c - the paper's frame on GL (backends/gl/rad_gl.h) against the CPU paths:
 *  - direct light on the patches from shadow maps vs shadow rays (rad_bake_direct), for a
 *    point light (cube map) and a narrow spot (one perspective map), relative RMS over
 *    patches: shadow maps miss or add light only on shadow boundaries, at 1024^2 texels the
 *    error is a fraction of a percent; 2048 must not be worse than 1024 (it converges);
 *  - the rasterised image vs the ray-traced one (tools/lib/render.c at 1 sample per pixel) with
 *    the same patch light: the same L = Le + albedo/pi (E_direct + E_indirect);
 *  - a non-GL device is refused.
 * SKIPPED when the gl backend is not compiled in or cannot start (FAIL when required). */
#include "rad.h"
#include "render.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"
#ifdef RAD_WITH_GL
#include "gl/rad_gl.h"
#endif

static rad_hooks g_hooks;
static int g_threads;

#ifdef RAD_WITH_GL
static double rel_rms_f(const float *a, const float *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
        den += (double)b[i] * b[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static void run(rad_device *dev, const rad_bake *bake)
{
    rad_bake_info info;
    rad_light L[2];
    rad_direct_desc dd;
    float *cpu, *gl, *gl2;
    size_t n3;
    int li;
    rad_bake_get_info(bake, &info);
    n3 = (size_t)info.patch_count * 3;
    cpu = (float *)calloc(n3, sizeof(float));
    gl = (float *)calloc(n3, sizeof(float));
    gl2 = (float *)calloc(n3, sizeof(float));
    memset(L, 0, sizeof L);
    L[0].type = RAD_LIGHT_POINT; /* below the ceiling, off-centre: hard shadows of both blocks */
    L[0].position[0] = 200.0f;
    L[0].position[1] = 450.0f;
    L[0].position[2] = 250.0f;
    L[0].intensity[0] = L[0].intensity[1] = L[0].intensity[2] = 4e4f;
    L[1] = L[0];
    L[1].type = RAD_LIGHT_SPOT;
    L[1].position[0] = 278.0f;
    L[1].position[1] = 500.0f;
    L[1].position[2] = 100.0f;
    L[1].direction[0] = 0.0f;
    L[1].direction[1] = -1.0f;
    L[1].direction[2] = 0.6f;
    L[1].inner_angle_deg = 25.0f;
    L[1].outer_angle_deg = 35.0f;
    for (li = 0; li < 2; ++li) {
        char name[160];
        double e1, e2;
        memset(&dd, 0, sizeof dd);
        dd.lights = &L[li];
        dd.light_count = 1;
        dd.skip_emitters = 1;
        snprintf(name, sizeof name, "gl frame: %s direct light from shadow maps vs shadow rays",
                 li ? "spot" : "point");
        TEST_BEGIN(name);
        CHECK_RESULT(rad_bake_direct(bake, &dd, cpu), RAD_OK);
        CHECK_RESULT(rad_gl_set_shadow_size(dev, 1024), RAD_OK);
        CHECK_RESULT(rad_gl_direct(dev, bake, &dd, gl), RAD_OK);
        CHECK_RESULT(rad_gl_set_shadow_size(dev, 2048), RAD_OK);
        CHECK_RESULT(rad_gl_direct(dev, bake, &dd, gl2), RAD_OK);
        e1 = rel_rms_f(gl, cpu, n3);
        e2 = rel_rms_f(gl2, cpu, n3);
        printf("  %s light, %u patches: rel RMS %.3g (1024^2 maps), %.3g (2048^2)\n", li ? "spot" : "point",
               info.patch_count, e1, e2);
        CHECK(e1 < 0.01, "1024^2 shadow maps: rel RMS %.3g >= 1%%", e1);
        CHECK(e2 <= e1 * 1.1 + 1e-4, "finer maps are not better: %.3g vs %.3g", e2, e1);
        TEST_END();
    }
    { /* the image: same patch light, GL raster vs CPU rays at pixel centres */
        rad_camera cam = rad_camera_cornell();
        rad_render_desc rd;
        rad_gl_render_desc gd;
        int w = 160, h = 160, mode;
        float *a = (float *)calloc((size_t)w * h * 3, sizeof(float)), *b = (float *)calloc((size_t)w * h * 3, sizeof(float));
        float *ind = (float *)calloc(n3, sizeof(float));
        size_t i;
        memset(&dd, 0, sizeof dd);
        dd.lights = L;
        dd.light_count = 1;
        dd.skip_emitters = 1;
        rad_bake_direct(bake, &dd, cpu);
        for (i = 0; i < n3; ++i) ind[i] = 0.4f * cpu[i]; /* any smooth patch field will do */
        for (mode = 0; mode < 2; ++mode) {
            double e;
            TEST_BEGIN(mode ? "gl frame: raster image (direct + indirect) vs ray-traced"
                            : "gl frame: raster image (indirect only) vs ray-traced");
            memset(&rd, 0, sizeof rd);
            rd.bake = bake;
            rd.direct = &dd;
            rd.patch_indirect = ind;
            rd.include_direct = mode;
            rd.camera = cam;
            rd.width = w;
            rd.height = h;
            rd.spp = 1;
            CHECK_RESULT(rad_render(&rd, b), RAD_OK);
            memset(&gd, 0, sizeof gd);
            gd.bake = bake;
            gd.direct = &dd;
            gd.patch_indirect = ind;
            gd.include_direct = mode;
            gd.camera = cam;
            gd.width = w;
            gd.height = h;
            CHECK_RESULT(rad_gl_render(dev, &gd, a), RAD_OK);
            e = rel_rms_f(a, b, (size_t)w * h * 3);
            printf("  image %dx%d, %s: rel RMS %.3g\n", w, h, mode ? "direct + indirect" : "indirect only", e);
            /* silhouettes (a pixel centre on either side of an edge) and shadow-map edges */
            CHECK(e < (mode ? 5e-3 : 1e-3), "rel RMS %.3g", e);
            TEST_END();
        }
        free(a);
        free(b);
        free(ind);
    }
    free(cpu);
    free(gl);
    free(gl2);
}
#endif

int main(void)
{
    rad_threads_hooks(&g_hooks, &g_threads);
#ifndef RAD_WITH_GL
    TEST_SKIP("gl frame", "the gl backend is not compiled into this build");
    return 0;
#else
    {
        rad_cli_scene cs;
        char err[256];
        rad_device_desc d;
        rad_device *dev = NULL, *cpu = NULL;
        rad_bake_desc bd;
        rad_bake *bake = NULL;
        rad_result r;
        const char *req = getenv("RAD_REQUIRE_BACKENDS");
        memset(&d, 0, sizeof d);
        d.backend = RAD_BACKEND_GL;
        d.hooks = g_hooks;
        r = rad_device_create(&d, &dev);
        if (r) {
            if (req && strstr(req, "gl")) {
                TEST_BEGIN("gl frame: device starts");
                CHECK(0, "%s", rad_result_string(r));
                TEST_END();
                return TEST_EXIT();
            }
            TEST_SKIP("gl frame", rad_result_string(r));
            return 0;
        }
        if (rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err)) {
            TEST_BEGIN("gl frame: cornell loads");
            CHECK(0, "%s", err);
            TEST_END();
            rad_device_destroy(dev);
            return TEST_EXIT();
        }
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 1000;
        bd.hooks = g_hooks;
        TEST_BEGIN("gl frame: a non-GL device is refused");
        CHECK_RESULT(rad_bake_create(&bd, &bake), RAD_OK);
        d.backend = RAD_BACKEND_CPU;
        CHECK_RESULT(rad_device_create(&d, &cpu), RAD_OK);
        if (bake && cpu) {
            rad_direct_desc dd;
            float one[3];
            memset(&dd, 0, sizeof dd);
            CHECK_RESULT(rad_gl_direct(cpu, bake, &dd, one), RAD_ERROR_INVALID_ARGUMENT);
        }
        rad_device_destroy(cpu);
        TEST_END();
        if (bake) run(dev, bake);
        rad_bake_destroy(bake);
        rad_cli_scene_free(&cs);
        rad_device_destroy(dev);
    }
    return TEST_EXIT();
#endif
}
