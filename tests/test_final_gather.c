/* test_final_gather.c - rad_bake_final_gather: in a closed room whose surfaces all receive E0,
 * every point and direction gathers albedo * E0 exactly (every ray sees the same radiance);
 * on the Cornell box's surfaces it agrees with the patch interpolation of the indirect light;
 * it does not depend on the thread count; bad input is refused. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

int main(void)
{
    rad_hooks hooks;
    int threads = rad_threads_count();
    rad_scene *room;
    rad_bake_desc bd;
    rad_bake *b = NULL, *cb = NULL;
    rad_bake_info info;
    rad_final_gather_desc fg;
    rad_result r;
    rad_cli_scene cs;
    char err[256];
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&fg, 0, sizeof fg);
    memset(&cs, 0, sizeof cs);

    TEST_BEGIN("final gather: closed room, uniform E0 on every patch: albedo * E0 at any point and direction");
    room = rad_test_room_scene(0.6f, &hooks, &r);
    CHECK(room != NULL, "room: %d", (int)r);
    memset(&bd, 0, sizeof bd);
    bd.scene = room;
    bd.target_patches = 200;
    bd.hooks = hooks;
    bd.bounces = 1;
    if (room) CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    if (b) {
        static const float pos[5 * 3] = {0.5f, 0.5f, 0.5f, 0.1f, 0.2f, 0.9f, 0.9f, 0.9f, 0.1f, 0.5f, 0.0f, 0.5f, 0.3f, 0.7f, 0.999f};
        static const float nrm[5 * 3] = {0, 1, 0, 0.3f, -0.5f, 0.8f, -1, 0, 0, 0, 1, 0, 0.2f, 0.1f, -1};
        float *v, out[15];
        size_t i;
        double worst = 0.0;
        rad_bake_get_info(b, &info);
        v = (float *)malloc(3 * (size_t)info.patch_count * sizeof(float));
        for (i = 0; v && i < 3 * (size_t)info.patch_count; ++i) v[i] = 2.5f;
        fg.rays = 256;
        if (v) CHECK_RESULT(rad_bake_final_gather(b, &fg, 5, pos, nrm, v, 3 * (size_t)info.patch_count, out), RAD_OK);
        for (i = 0; v && i < 15; ++i)
            if (fabs(out[i] / (0.6 * 2.5) - 1.0) > worst) worst = fabs(out[i] / (0.6 * 2.5) - 1.0);
        printf("  worst relative error %.2e (5 points, free space and on the walls)\n", worst);
        CHECK(worst < 1e-5, "%.3g", worst);
        free(v);
    }
    TEST_END();

    TEST_BEGIN("final gather: Cornell box surfaces agree with the patch interpolation of the indirect light");
    if (rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err) == RAD_OK) {
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 1000;
        bd.hooks = hooks;
        CHECK_RESULT(rad_bake_create(&bd, &cb), RAD_OK);
    }
    CHECK(cb != NULL, "cornell bake");
    if (cb) {
        rad_patch *p;
        size_t n, i, k, m = 0;
        float *d, *y, *sum, *pos, *nrm, *fgo, *ip;
        rad_direct_desc dd;
        rad_device_desc dv;
        rad_device *dev = NULL;
        rad_matrix mx;
        rad_bake_get_info(cb, &info);
        n = info.patch_count;
        p = (rad_patch *)calloc(n, sizeof *p);
        d = (float *)calloc(3 * n, sizeof(float));
        y = (float *)calloc(3 * n, sizeof(float));
        sum = (float *)calloc(3 * n, sizeof(float));
        pos = (float *)calloc(3 * n, sizeof(float));
        nrm = (float *)calloc(3 * n, sizeof(float));
        fgo = (float *)calloc(3 * n, sizeof(float));
        ip = (float *)calloc(3 * n, sizeof(float));
        memset(&dd, 0, sizeof dd);
        memset(&dv, 0, sizeof dv);
        dv.backend = RAD_BACKEND_CPU;
        if (p && d && y && sum && pos && nrm && fgo && ip && rad_bake_get_patches(cb, p, n, &n) == RAD_OK &&
            rad_bake_direct(cb, &dd, d) == RAD_OK && rad_device_create(&dv, &dev) == RAD_OK &&
            rad_bake_get_matrix(cb, RAD_MATRIX_RGB_F32, &mx) == RAD_OK && rad_device_upload_matrix(dev, &mx) == RAD_OK &&
            rad_device_relight(dev, d, 3 * n, y, 3 * n) == RAD_OK) {
            double num = 0.0, den = 0.0, e;
            for (i = 0; i < 3 * n; ++i) sum[i] = d[i] + y[i];
            /* the patch centroids, a little above their surface */
            for (i = 0; i < n; ++i, ++m)
                for (k = 0; k < 3; ++k) {
                    nrm[3 * m + k] = p[i].normal[k];
                    pos[3 * m + k] = p[i].position[k] + 0.5f * p[i].normal[k];
                }
            fg.rays = 1024;
            CHECK_RESULT(rad_bake_final_gather(cb, &fg, m, pos, nrm, sum, 3 * n, fgo), RAD_OK);
            CHECK_RESULT(rad_bake_gather(cb, m, pos, nrm, y, ip), RAD_OK);
            for (i = 0; i < 3 * m; ++i) {
                num += ((double)fgo[i] - ip[i]) * ((double)fgo[i] - ip[i]);
                den += (double)ip[i] * ip[i];
            }
            e = sqrt(num / den);
            printf("  %zu patches: final gather vs interpolated indirect, relative RMS %.3f\n", m, e);
            CHECK(e < 0.10, "%.3g", e);
            {
                /* without the reflection the gather is far off: the comparison can fail */
                double num2 = 0.0;
                for (i = 0; i < 3 * m; ++i) num2 += ((double)fgo[i] * 0.5 - ip[i]) * ((double)fgo[i] * 0.5 - ip[i]);
                CHECK(sqrt(num2 / den) > 0.3, "halved: %.3g", sqrt(num2 / den));
            }
            {
                /* the same numbers without the thread pool */
                rad_bake *serial = NULL;
                size_t size = 0;
                void *mem = NULL;
                float *fs = (float *)calloc(3 * m, sizeof(float));
                rad_bake_save_memory(cb, NULL, 0, &size);
                mem = malloc(size);
                if (mem && fs && rad_bake_save_memory(cb, mem, size, &size) == RAD_OK &&
                    rad_bake_load_memory(mem, size, NULL, &serial) == RAD_OK) {
                    CHECK_RESULT(rad_bake_final_gather(serial, &fg, m, pos, nrm, sum, 3 * n, fs), RAD_OK);
                    CHECK(memcmp(fs, fgo, 3 * m * sizeof(float)) == 0, "differs without the parallel_for hook");
                } else {
                    CHECK(0, "reload");
                }
                rad_bake_destroy(serial);
                free(mem);
                free(fs);
            }
            /* bad input */
            {
                float bad[3] = {0, 0, 0};
                CHECK_RESULT(rad_bake_final_gather(cb, &fg, 1, pos, bad, sum, 3 * n, fgo), RAD_ERROR_INVALID_ARGUMENT);
                bad[1] = (float)NAN;
                CHECK_RESULT(rad_bake_final_gather(cb, &fg, 1, bad, nrm, sum, 3 * n, fgo), RAD_ERROR_NONFINITE);
                CHECK_RESULT(rad_bake_final_gather(cb, &fg, 1, pos, nrm, sum, 3 * n - 3, fgo), RAD_ERROR_SIZE_MISMATCH);
                fg.rays = 2000000;
                CHECK_RESULT(rad_bake_final_gather(cb, &fg, 1, pos, nrm, sum, 3 * n, fgo), RAD_ERROR_INVALID_ARGUMENT);
            }
        } else {
            CHECK(0, "setup");
        }
        rad_device_destroy(dev);
        free(p), free(d), free(y), free(sum), free(pos), free(nrm), free(fgo), free(ip);
    }
    TEST_END();
    rad_bake_destroy(cb);
    rad_bake_destroy(b);
    rad_scene_destroy(room);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
