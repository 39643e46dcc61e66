/* test_albedo.c - runtime albedo changes (rad_albedo) against re-bakes made with that albedo:
 * Cornell box, one wall, then two materials, float S on every backend that starts, BC1 S, a
 * material whose old albedo is 0 (the F path), and the errors (bad values, duplicates, a file
 * without patch materials). Target of issue 13: indirect light within 0.5 % relative RMS. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static rad_hooks g_hooks;

static rad_bake *bake_of(const rad_cli_scene *cs, const rad_material *mats, int bc1)
{
    return rad_test_bake_with_materials(cs, mats, &g_hooks, 400, 1, bc1, NULL);
}

/* y = S direct on a backend, with the matrix of kind; 0 when the backend does not start. */
static int relight(const rad_bake *b, int backend, uint32_t kind, const float *direct, float *y, uint32_t n)
{
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix m;
    int ok;
    memset(&dv, 0, sizeof dv);
    dv.backend = backend;
    dv.hooks = g_hooks;
    if (rad_device_create(&dv, &dev) != RAD_OK) return 0;
    ok = rad_bake_get_matrix(b, kind, &m) == RAD_OK && rad_device_upload_matrix(dev, &m) == RAD_OK &&
         rad_device_relight(dev, direct, 3 * (size_t)n, y, 3 * (size_t)n) == RAD_OK;
    rad_device_destroy(dev);
    return ok ? 1 : -1;
}

int main(void)
{
    rad_cli_scene cs;
    char err[256];
    int threads = rad_threads_count();
    rad_material *mats = NULL, *mats2 = NULL;
    rad_bake *b = NULL, *b2 = NULL, *b3 = NULL, *bz = NULL, *bzr = NULL;
    rad_albedo *al = NULL;
    rad_albedo_desc ad;
    rad_albedo_change ch[2];
    rad_direct_desc dd;
    rad_bake_info info;
    uint32_t left = 0, floor_m = 0, block = 0, n = 0;
    float *d = NULL, *y = NULL, *yref = NULL, *rho = NULL;
    double e;
    memset(&g_hooks, 0, sizeof g_hooks);
    rad_threads_hooks(&g_hooks, &threads);
    memset(&cs, 0, sizeof cs);
    memset(&dd, 0, sizeof dd);

    TEST_BEGIN("albedo: Cornell box bakes, the old albedo and with the left wall repainted");
    CHECK_RESULT(rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err), RAD_OK);
    if (cs.scene) {
        CHECK_RESULT(rad_scene_find_material(cs.scene, "leftWall", &left), RAD_OK);
        CHECK_RESULT(rad_scene_find_material(cs.scene, "floor", &floor_m), RAD_OK);
        CHECK_RESULT(rad_scene_find_material(cs.scene, "shortBlock", &block), RAD_OK);
        mats = (rad_material *)malloc(cs.obj.material_count * sizeof *mats);
        mats2 = (rad_material *)malloc(cs.obj.material_count * sizeof *mats2);
    }
    if (mats && mats2) {
        memcpy(mats, cs.obj.materials, cs.obj.material_count * sizeof *mats);
        memcpy(mats2, mats, cs.obj.material_count * sizeof *mats);
        b = bake_of(&cs, mats, 1);
        mats2[left].albedo[0] = 0.2f;
        mats2[left].albedo[1] = 0.5f;
        mats2[left].albedo[2] = 0.7f;
        b2 = bake_of(&cs, mats2, 1);
        mats2[floor_m].albedo[0] = 0.3f;
        mats2[floor_m].albedo[1] = 0.3f;
        mats2[floor_m].albedo[2] = 0.05f;
        b3 = bake_of(&cs, mats2, 1);
    }
    CHECK(b && b2 && b3, "bakes");
    if (b) {
        rad_bake_get_info(b, &info);
        n = info.patch_count;
        d = (float *)calloc(3 * (size_t)n, sizeof(float));
        y = (float *)calloc(3 * (size_t)n, sizeof(float));
        yref = (float *)calloc(3 * (size_t)n, sizeof(float));
        rho = (float *)calloc(3 * (size_t)n, sizeof(float));
        if (d) CHECK_RESULT(rad_bake_direct(b, &dd, d), RAD_OK);
    }
    TEST_END();
    if (!b || !b2 || !b3 || !d || !y || !yref || !rho) goto done;

    TEST_BEGIN("albedo: one wall repainted, float S, on every backend that starts: within 0.5 % of the re-bake");
    {
        int be, ran = 0;
        ch[0].material = left;
        memcpy(ch[0].albedo, mats2[left].albedo, sizeof ch[0].albedo);
        memset(&ad, 0, sizeof ad);
        ad.bake = b;
        ad.changes = ch;
        ad.change_count = 1;
        ad.matrix_kind = RAD_MATRIX_RGB_F32;
        CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
        CHECK(relight(b2, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, yref, n) == 1, "reference relight");
        if (al) {
            printf("  %u patches, %zu change (%.0f KB)\n", n, rad_albedo_patch_count(al), rad_albedo_bytes(al) / 1e3);
            CHECK(rad_albedo_patch_count(al) > 0 && rad_albedo_patch_count(al) < n / 4, "k = %zu", rad_albedo_patch_count(al));
            for (be = RAD_BACKEND_CPU; be < RAD_BACKEND_COUNT; ++be) {
                int rr = rad_backend_compiled(be) ? relight(b, be, RAD_MATRIX_RGB_F32, d, y, n) : 0;
                if (rr == 0) continue;
                CHECK(rr == 1, "%s relight", rad_backend_name(be));
                CHECK_RESULT(rad_albedo_apply(al, d, 3 * (size_t)n, y, 3 * (size_t)n), RAD_OK);
                e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
                printf("  %s: relative RMS of the indirect light against the re-bake %.2e\n", rad_backend_name(be), e);
                CHECK(e < 0.005, "%s: %.3g", rad_backend_name(be), e);
                ran++;
            }
            CHECK(ran >= 1, "no backend ran");
            /* without the correction the repaint is visible: the test can fail */
            relight(b, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, y, n);
            e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
            printf("  the old S alone: %.2e\n", e);
            CHECK(e > 0.02, "the change is too small to test (%.3g)", e);
            CHECK_RESULT(rad_albedo_get_patch_albedo(al, rho, 3 * (size_t)n), RAD_OK);
            {
                rad_matrix m2;
                int moved = 0;
                uint32_t i;
                if (rad_bake_get_matrix(b2, RAD_MATRIX_FORM_FACTORS_F32, &m2) == RAD_OK)
                    for (i = 0; i < 3 * n; ++i) moved += fabsf(rho[i] - m2.rho[i]) > 1e-6f;
                CHECK(moved == 0, "%d patch albedos differ from the re-bake's", moved);
            }
        }
        rad_albedo_destroy(al);
        al = NULL;
    }
    TEST_END();

    TEST_BEGIN("albedo: two materials (wall and floor), float S exact; BC1 S within its own error");
    {
        double e_bc1, e_own;
        ch[1].material = floor_m;
        memcpy(ch[1].albedo, mats2[floor_m].albedo, sizeof ch[1].albedo);
        ad.change_count = 2;
        ad.matrix_kind = RAD_MATRIX_RGB_F32;
        CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
        relight(b3, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, yref, n);
        if (al) {
            relight(b, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, y, n);
            CHECK_RESULT(rad_albedo_apply(al, d, 3 * (size_t)n, y, 3 * (size_t)n), RAD_OK);
            e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
            printf("  float: k = %zu, relative RMS %.2e\n", rad_albedo_patch_count(al), e);
            CHECK(e < 0.005, "%.3g", e);
        }
        rad_albedo_destroy(al);
        al = NULL;
        ad.matrix_kind = RAD_MATRIX_BC1;
        CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
        if (al) {
            relight(b, RAD_BACKEND_CPU, RAD_MATRIX_BC1, d, y, n);
            CHECK_RESULT(rad_albedo_apply(al, d, 3 * (size_t)n, y, 3 * (size_t)n), RAD_OK);
            e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
            /* what BC1 itself costs at the new albedo: the re-bake's BC1 against its float S */
            relight(b3, RAD_BACKEND_CPU, RAD_MATRIX_BC1, d, rho, n);
            e_own = rad_test_rel_rms_f(rho, yref, 3 * (size_t)n);
            e_bc1 = rad_test_rel_rms_f(y, rho, 3 * (size_t)n);
            {
                /* and BC1's error at the old albedo, where the correction starts from */
                double e_old;
                float *yf = (float *)calloc(3 * (size_t)n, sizeof(float)), *yb = (float *)calloc(3 * (size_t)n, sizeof(float));
                relight(b, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, yf, n);
                relight(b, RAD_BACKEND_CPU, RAD_MATRIX_BC1, d, yb, n);
                e_old = yf && yb ? rad_test_rel_rms_f(yb, yf, 3 * (size_t)n) : 1.0;
                free(yf);
                free(yb);
                printf("  BC1: against the float re-bake %.2e; BC1's own error: %.2e at the old albedo, %.2e at the new;"
                       " against the BC1 re-bake %.2e\n", e, e_old, e_own, e_bc1);
                /* the correction read from BC1 carries BC1's relative error on the changed light
                 * (here 31 % of it): measured 2.5 % against 1.6-1.9 % for BC1 alone at 396 patches */
                CHECK(e < 1.6 * (e_old > e_own ? e_old : e_own) + 0.005, "%.3g against the float re-bake, BC1 alone %.3g / %.3g",
                      e, e_old, e_own);
                /* BC1 multiply, correction from the kept float S: only the base multiply's error */
                rad_albedo_destroy(al);
                al = NULL;
                ad.matrix_kind = RAD_MATRIX_RGB_F32;
                CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
                relight(b, RAD_BACKEND_CPU, RAD_MATRIX_BC1, d, y, n);
                if (al) CHECK_RESULT(rad_albedo_apply(al, d, 3 * (size_t)n, y, 3 * (size_t)n), RAD_OK);
                e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
                printf("  BC1 multiply with the correction from the float S: %.2e against the float re-bake\n", e);
                CHECK(e < (e_old > e_own ? e_old : e_own) + 0.005, "%.3g, BC1 alone %.3g / %.3g", e, e_old, e_own);
                /* the BC1 correction after the BC1 multiply of every backend that starts (their
                 * hardware or software decoders differ a little from the exact one) */
                rad_albedo_destroy(al);
                al = NULL;
                ad.matrix_kind = RAD_MATRIX_BC1;
                CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
                {
                    int be;
                    for (be = RAD_BACKEND_CPU; al && be < RAD_BACKEND_COUNT; ++be) {
                        int rr = rad_backend_compiled(be) ? relight(b, be, RAD_MATRIX_BC1, d, y, n) : 0;
                        if (rr == 0) continue;
                        CHECK(rr == 1, "%s BC1 relight", rad_backend_name(be));
                        CHECK_RESULT(rad_albedo_apply(al, d, 3 * (size_t)n, y, 3 * (size_t)n), RAD_OK);
                        e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
                        printf("  BC1 on %s: %.2e against the float re-bake\n", rad_backend_name(be), e);
                        CHECK(e < 1.6 * (e_old > e_own ? e_old : e_own) + 0.005, "%s: %.3g", rad_backend_name(be), e);
                    }
                }
            }
        }
        rad_albedo_destroy(al);
        al = NULL;
    }
    TEST_END();

    /* BC1's own relit error carries into the correction (above), so the 0.5 % bound holds for a
     * BC1 S compressed to a tighter relit-error target (rad_compress_desc.target_error). At 1526
     * patches, one wall repainted: 0.92 % at the paper's setting (0.61 bytes per element), 0.61 %
     * at the default 1 % target (1.31), 0.37 % (cpu, cl) and 0.40 % (gl, vk decoders) at a 0.4 %
     * target, which keeps 16 % of the entries exact (3.71 bytes per element, float S: 12). */
    TEST_BEGIN("albedo: BC1 S to a 0.4 % target, one wall repainted: within 0.5 % of the float re-bake, every backend");
    {
        rad_material *ml = (rad_material *)malloc(cs.obj.material_count * sizeof *ml);
        rad_bake *fa = NULL, *fr = NULL, *ca = NULL;
        float *d2 = NULL, *y2 = NULL, *r2 = NULL;
        uint32_t n2 = 0;
        if (ml) {
            memcpy(ml, mats, cs.obj.material_count * sizeof *ml);
            ml[left].albedo[0] = 0.2f;
            ml[left].albedo[1] = 0.5f;
            ml[left].albedo[2] = 0.7f;
            fa = rad_test_bake_with_materials(&cs, mats, &g_hooks, 1500, 0, 0, NULL);
            fr = rad_test_bake_with_materials(&cs, ml, &g_hooks, 1500, 0, 0, NULL);
        }
        CHECK(fa && fr, "bakes");
        if (fa && fr) {
            rad_compress_desc cd;
            memset(&cd, 0, sizeof cd);
            cd.format = RAD_FORMAT_BC1;
            cd.target_error = 0.004f;
            CHECK_RESULT(rad_bake_compress(fa, &cd, &ca), RAD_OK);
            rad_bake_get_info(fa, &info);
            n2 = info.patch_count;
            d2 = (float *)calloc(3 * (size_t)n2, sizeof(float));
            y2 = (float *)calloc(3 * (size_t)n2, sizeof(float));
            r2 = (float *)calloc(3 * (size_t)n2, sizeof(float));
        }
        if (ca && d2 && y2 && r2) {
            int be, ran = 0;
            rad_bake_info ci;
            rad_bake_get_info(ca, &ci);
            CHECK_RESULT(rad_bake_direct(ca, &dd, d2), RAD_OK);
            CHECK(relight(fr, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d2, r2, n2) == 1, "reference relight");
            ch[0].material = left;
            memcpy(ch[0].albedo, ml[left].albedo, sizeof ch[0].albedo);
            memset(&ad, 0, sizeof ad);
            ad.bake = ca;
            ad.changes = ch;
            ad.change_count = 1;
            ad.matrix_kind = RAD_MATRIX_BC1;
            CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
            printf("  %u patches: BC1 shift %g, %.1f%% of entries exact, %.2f bytes per element\n", n2, ci.shift,
                   100.0 * ci.outlier_count / ((double)n2 * n2), ci.bytes_matrix / ((double)n2 * n2));
            for (be = RAD_BACKEND_CPU; al && be < RAD_BACKEND_COUNT; ++be) {
                int rr = rad_backend_compiled(be) ? relight(ca, be, RAD_MATRIX_BC1, d2, y2, n2) : 0;
                if (rr == 0) continue;
                CHECK(rr == 1, "%s BC1 relight", rad_backend_name(be));
                CHECK_RESULT(rad_albedo_apply(al, d2, 3 * (size_t)n2, y2, 3 * (size_t)n2), RAD_OK);
                e = rad_test_rel_rms_f(y2, r2, 3 * (size_t)n2);
                printf("  BC1 on %s: %.2e against the float re-bake\n", rad_backend_name(be), e);
                CHECK(e < 0.005, "%s: %.3g", rad_backend_name(be), e);
                ran++;
            }
            CHECK(ran >= 1, "no backend ran");
            rad_albedo_destroy(al);
            al = NULL;
        }
        free(d2);
        free(y2);
        free(r2);
        free(ml);
        rad_bake_destroy(ca);
        rad_bake_destroy(fa);
        rad_bake_destroy(fr);
    }
    TEST_END();

    TEST_BEGIN("albedo: a block of albedo 0 painted grey (the F path) matches the re-bake");
    {
        rad_material *mz = (rad_material *)malloc(cs.obj.material_count * sizeof *mz);
        if (mz) {
            memcpy(mz, mats, cs.obj.material_count * sizeof *mz);
            mz[block].albedo[0] = mz[block].albedo[1] = mz[block].albedo[2] = 0.0f;
            bz = bake_of(&cs, mz, 0);
            mz[block].albedo[0] = mz[block].albedo[1] = mz[block].albedo[2] = 0.6f;
            bzr = bake_of(&cs, mz, 0);
            free(mz);
        }
        CHECK(bz && bzr, "bakes");
        if (bz && bzr) {
            ch[0].material = block;
            ch[0].albedo[0] = ch[0].albedo[1] = ch[0].albedo[2] = 0.6f;
            memset(&ad, 0, sizeof ad);
            ad.bake = bz;
            ad.changes = ch;
            ad.change_count = 1;
            CHECK_RESULT(rad_albedo_create(&ad, &al), RAD_OK);
            relight(bzr, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, yref, n);
            relight(bz, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, d, y, n);
            if (al) {
                CHECK_RESULT(rad_albedo_apply(al, d, 3 * (size_t)n, y, 3 * (size_t)n), RAD_OK);
                e = rad_test_rel_rms_f(y, yref, 3 * (size_t)n);
                printf("  k = %zu, relative RMS %.2e\n", rad_albedo_patch_count(al), e);
                CHECK(e < 0.005, "%.3g", e);
            }
            rad_albedo_destroy(al);
            al = NULL;
        }
    }
    TEST_END();

    TEST_BEGIN("albedo: bad changes are refused (index, albedo 1, NaN, duplicates, no patch materials)");
    {
        rad_albedo *x = NULL;
        memset(&ad, 0, sizeof ad);
        ad.bake = b;
        ad.changes = ch;
        ad.change_count = 1;
        ch[0].material = 1000;
        CHECK_RESULT(rad_albedo_create(&ad, &x), RAD_ERROR_BAD_INDEX);
        ch[0].material = left;
        ch[0].albedo[0] = 1.0f;
        CHECK_RESULT(rad_albedo_create(&ad, &x), RAD_ERROR_BAD_MATERIAL);
        ch[0].albedo[0] = (float)NAN;
        CHECK_RESULT(rad_albedo_create(&ad, &x), RAD_ERROR_NONFINITE);
        ch[0].albedo[0] = 0.5f;
        ch[1] = ch[0];
        ad.change_count = 2;
        CHECK_RESULT(rad_albedo_create(&ad, &x), RAD_ERROR_INVALID_ARGUMENT);
        CHECK(x == NULL, "no object on failure");
        ad.change_count = 1;
        CHECK_RESULT(rad_albedo_create(&ad, &x), RAD_OK);
        CHECK_RESULT(rad_albedo_apply(x, d, 3 * (size_t)n - 3, y, 3 * (size_t)n), RAD_ERROR_SIZE_MISMATCH);
        rad_albedo_destroy(x);
        x = NULL;
        /* a file whose PATCH_MATS section is unknown to the reader: an older bake */
        {
            size_t size = 0, e_off, i;
            unsigned char *buf;
            rad_bake *old = NULL;
            rad_bake_save_memory(bz ? bz : b, NULL, 0, &size);
            buf = (unsigned char *)malloc(size);
            if (buf && rad_bake_save_memory(bz ? bz : b, buf, size, &size) == RAD_OK) {
                uint32_t count = rad_test_rd32(buf + 16);
                for (i = 0, e_off = 0; i < count; ++i)
                    if (rad_test_rd32(buf + 64 + 32 * i) == 14) e_off = 64 + 32 * i;
                CHECK(e_off != 0, "PATCH_MATS written");
                if (e_off) {
                    rad_test_wr32(buf + e_off, 60); /* a type no reader knows: skipped */
                    rad_test_wr32(buf + 36, rad_test_crc32(buf + 64, (size_t)count * 32));
                    rad_test_radb_fix_header_crc(buf);
                    CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &old), RAD_OK);
                    ad.bake = old;
                    if (old) CHECK_RESULT(rad_albedo_create(&ad, &x), RAD_ERROR_UNAVAILABLE);
                    rad_bake_destroy(old);
                }
            }
            free(buf);
        }
    }
    TEST_END();
done:
    free(d);
    free(y);
    free(yref);
    free(rho);
    free(mats);
    free(mats2);
    rad_bake_destroy(b);
    rad_bake_destroy(b2);
    rad_bake_destroy(b3);
    rad_bake_destroy(bz);
    rad_bake_destroy(bzr);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
