/* test_bake.c - the spine end to end: scene validation, bake, series vs exact, naive vs S_k,
 * direct light, the CPU device, .radb round trip and corruption, on the Cornell box. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

#include <stdint.h>

static rad_hooks g_hooks;
static int g_threads;

static rad_bake *bake_cornell(const rad_scene *s, uint32_t patches, uint32_t bounces, int vis)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    rad_result r;
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.target_patches = patches;
    d.bounces = bounces;
    d.visibility = vis;
    d.keep_form_factors = 1;
    d.hooks = g_hooks;
    r = rad_bake_create(&d, &b);
    if (r) printf("  bake failed: %s\n", rad_result_string(r));
    return b;
}

/* rho(F diag(rho_c)) of a bake that kept F, the largest over the channels, computed here in
 * double and independently of rad/transfer.c: power iteration on A + I (the shift keeps the
 * Perron root dominant even when A has the eigenvalue -rho, two facing walls), with the
 * Collatz-Wielandt bounds min_i (Ax)_i / x_i <= rho(A) <= max_i (Ax)_i / x_i of the positive
 * iterate x. *lo, *hi: the bounds of the channel with the largest radius (gap < 1e-10). */
static int spectral_radius_ref(const rad_bake *b, double *lo, double *hi)
{
    rad_matrix m;
    rad_patch *p = NULL;
    double *x = NULL, *y = NULL;
    size_t np = 0, n, i, j;
    int c, it, ok = 0;
    *lo = *hi = 0.0;
    if (rad_bake_get_matrix(b, RAD_MATRIX_FORM_FACTORS_F32, &m) || rad_bake_get_patches(b, NULL, 0, &np)) return 0;
    n = m.n;
    p = (rad_patch *)calloc(np ? np : 1, sizeof *p);
    x = (double *)malloc(sizeof(double) * (n ? n : 1));
    y = (double *)malloc(sizeof(double) * (n ? n : 1));
    if (!p || !x || !y || np != n || rad_bake_get_patches(b, p, np, &np)) goto out;
    for (c = 0; c < 3; ++c) {
        double clo = 0.0, chi = HUGE_VAL;
        for (i = 0; i < n; ++i) x[i] = 1.0;
        for (it = 0; it < 5000 && chi - clo >= 1e-10; ++it) {
            double mx = 0.0, l = HUGE_VAL, h = 0.0;
            for (i = 0; i < n; ++i) {
                double s = 0.0;
                for (j = 0; j < n; ++j) s += (double)m.f[i * n + j] * p[j].albedo[c] * x[j];
                if (s / x[i] < l) l = s / x[i];
                if (s / x[i] > h) h = s / x[i];
                y[i] = s + x[i];
                if (y[i] > mx) mx = y[i];
            }
            if (l > clo) clo = l;
            if (h < chi) chi = h;
            for (i = 0; i < n; ++i) x[i] = y[i] / mx;
        }
        if (chi > *hi) {
            *lo = clo;
            *hi = chi;
        }
    }
    ok = 1;
out:
    free(p);
    free(x);
    free(y);
    return ok;
}

/* Row sums of the F a bake kept: min and max. */
static void f_row_sums(const rad_bake *b, double *mn, double *mx)
{
    rad_matrix m;
    size_t i, j;
    *mn = HUGE_VAL;
    *mx = 0.0;
    if (rad_bake_get_matrix(b, RAD_MATRIX_FORM_FACTORS_F32, &m)) return;
    for (i = 0; i < m.n; ++i) {
        double s = 0.0;
        for (j = 0; j < m.n; ++j) s += m.f[i * m.n + j];
        if (s < *mn) *mn = s;
        if (s > *mx) *mx = s;
    }
}

static void test_closed_box_spectral_radius(void)
{
    /* A closed room of one albedo a: A = a F, and with x = 1 the Collatz-Wielandt bounds are
     * a min_i r_i <= rho(A) <= a max_i r_i for the row sums r_i of F (1 for a closed room, up
     * to the form factors' error). The library's estimate stops when its own bounds are
     * within 1e-6 (rad/transfer.c), so it must lie in this bracket widened by 1e-6. */
    const float a = 0.5f;
    rad_scene *s;
    rad_bake_desc d;
    rad_bake *b = NULL;
    rad_bake_info info;
    double rmin, rmax, lo, hi;
    TEST_BEGIN("closed box, albedo 0.5: spectral radius = albedo x the row sums of F (1e-6)");
    s = rad_test_room_scene(a, &g_hooks, NULL);
    CHECK(s != NULL, "scene");
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.voxel_size = 0.25f;
    d.keep_form_factors = 1;
    d.hooks = g_hooks;
    if (s) CHECK_RESULT(rad_bake_create(&d, &b), RAD_OK);
    if (b) {
        rad_bake_get_info(b, &info);
        f_row_sums(b, &rmin, &rmax);
        CHECK(spectral_radius_ref(b, &lo, &hi), "power iteration");
        printf("  %u patches, row sums of F in [%.6f, %.6f]: a x row sums in [%.6f, %.6f]; power iteration "
               "[%.9f, %.9f]; library %.9f\n",
               info.patch_count, rmin, rmax, a * rmin, a * rmax, lo, hi, info.spectral_radius);
        CHECK(info.spectral_radius >= a * rmin - 1e-6 && info.spectral_radius <= a * rmax + 1e-6,
              "spectral radius %.9f outside a x row sums [%.9f, %.9f]", info.spectral_radius, a * rmin, a * rmax);
        CHECK(info.spectral_radius >= lo - 1e-6 && info.spectral_radius <= hi + 1e-6,
              "spectral radius %.9f vs power iteration [%.9f, %.9f]", info.spectral_radius, lo, hi);
        CHECK_NEAR(info.max_row_sum, rmax, 1e-9);
        rad_bake_destroy(b);
    }
    rad_scene_destroy(s);
    TEST_END();
}

static void test_scene_validation(void)
{
    float pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    uint32_t idx[6] = {0, 1, 2, 1, 3, 2};
    uint32_t degenerate_idx[6] = {0, 1, 2, 0, 0, 1};
    rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    rad_scene_desc d;
    rad_scene *s = NULL;
    rad_scene_info info;
    TEST_BEGIN("scene: bad input gets a clear error code");
    memset(&d, 0, sizeof d);
    d.positions = pos;
    d.vertex_count = 4;
    d.indices = idx;
    d.triangle_count = 2;
    d.materials = &m;
    d.material_count = 1;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_OK);
    rad_scene_destroy(s);
    s = NULL;
    pos[4] = NAN;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_NONFINITE);
    pos[4] = INFINITY;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_NONFINITE);
    pos[4] = 0;
    m.albedo[1] = 1.0f;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_BAD_MATERIAL);
    m.albedo[1] = -0.1f;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_BAD_MATERIAL);
    m.albedo[1] = 0.5f;
    m.emission[0] = -1.0f;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_BAD_MATERIAL);
    m.emission[0] = 0.0f;
    idx[5] = 7;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_BAD_INDEX);
    idx[5] = 2;
    d.triangle_count = 0;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_EMPTY_SCENE);
    d.triangle_count = 2;
    d.indices = degenerate_idx; /* one good, one zero-area */
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_OK);
    if (s) {
        rad_scene_get_info(s, &info);
        CHECK(info.triangle_count == 1 && info.degenerate_triangles == 1, "kept %lu, degenerate %lu",
              (unsigned long)info.triangle_count, (unsigned long)info.degenerate_triangles);
        rad_scene_destroy(s);
        s = NULL;
    }
    degenerate_idx[0] = 1; /* now both degenerate: 1,1,2 and 0,0,1 */
    degenerate_idx[1] = 1;
    CHECK_RESULT(rad_scene_create(&d, &s), RAD_ERROR_EMPTY_SCENE);
    CHECK_RESULT(rad_scene_create(NULL, &s), RAD_ERROR_INVALID_ARGUMENT);
    CHECK(rad_result_string(RAD_ERROR_NOT_CONVERGENT) && strlen(rad_result_string(-999)) > 0, "strings");
    TEST_END();
}

static void test_cornell(void)
{
    rad_cli_scene cs;
    char err[256];
    rad_bake *exact = NULL, *bk[5] = {0};
    uint32_t ks[5] = {1, 2, 4, 8, 16};
    rad_bake_info info;
    rad_direct_desc dd;
    float *direct = NULL, *y = NULL;
    double *yex = NULL, *yk = NULL, errs[5];
    rad_matrix m;
    uint32_t n = 0, i;
    int k;

    TEST_BEGIN("cornell: built-in scene loads");
    CHECK_RESULT(rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err), RAD_OK);
    TEST_END();
    if (!cs.scene) return;

    TEST_BEGIN("cornell: exact bake (infinite bounces) converges and is physical");
    exact = bake_cornell(cs.scene, 400, 0, RAD_VISIBILITY_BVH);
    CHECK(exact != NULL, "bake");
    if (exact) {
        rad_bake_get_info(exact, &info);
        n = info.patch_count;
        printf("  %u patches, voxel %.2f, max row sum %.7f, spectral radius %.9f\n", n, info.voxel_size,
               info.max_row_sum, info.spectral_radius);
        /* the cell size search stops within 5 % of the target (RAD__SEARCH_TOL, rad/voxel.c) */
        CHECK(fabs((double)n - 400.0) <= 0.05 * 400.0, "patch count %u for target 400", n);
        /* rows are scaled to sum <= 1 in double (rad/formfactor.c); stored as float, a row sum
         * can exceed 1 only by the entries' rounding, 2^-24 relative */
        CHECK(info.max_row_sum <= 1.0 + 1e-6, "row sums %.9f", info.max_row_sum);
        {
            /* the same radius from F and the patch albedos by an independent power iteration;
             * the library's estimate is within 1e-6 of it (its own bounds' gap, transfer.c) */
            double lo = 0, hi = 0, rmin, rmax;
            CHECK(spectral_radius_ref(exact, &lo, &hi), "power iteration");
            f_row_sums(exact, &rmin, &rmax);
            printf("  power iteration on F diag(rho): spectral radius in [%.9f, %.9f]; row sums of F in [%.6f, %.6f]\n",
                   lo, hi, rmin, rmax);
            CHECK(info.spectral_radius >= lo - 1e-6 && info.spectral_radius <= hi + 1e-6,
                  "spectral radius %.9f vs power iteration [%.9f, %.9f]", info.spectral_radius, lo, hi);
            CHECK_NEAR(info.max_row_sum, rmax, 1e-9);
        }
        CHECK(info.bounces == RAD_BOUNCES_INFINITE, "bounces");
    }
    TEST_END();
    if (!exact) goto done;

    direct = calloc((size_t)n * 3, sizeof(float));
    y = calloc((size_t)n * 3, sizeof(float));
    yex = calloc((size_t)n * 3, sizeof(double));
    yk = calloc((size_t)n * 3, sizeof(double));
    memset(&dd, 0, sizeof dd);
    dd.emitter_samples = 16;

    TEST_BEGIN("cornell: direct light from the ceiling emitter");
    CHECK_RESULT(rad_bake_direct(exact, &dd, direct), RAD_OK);
    {
        size_t np;
        rad_patch *p;
        double floor_e = 0, floor_a = 0, ceil_e = 0;
        rad_bake_get_patches(exact, NULL, 0, &np);
        p = calloc(np, sizeof *p);
        rad_bake_get_patches(exact, p, np, &np);
        for (i = 0; i < n; ++i) {
            CHECK(direct[3 * i] >= 0 && isfinite(direct[3 * i]), "patch %u direct %g", i, direct[3 * i]);
            if (p[i].axis == 2 && p[i].position[1] < 1.0f) { /* floor, facing +y */
                floor_e += p[i].area * direct[3 * i];
                floor_a += p[i].area;
            }
            if (p[i].axis == 3) ceil_e += direct[3 * i]; /* ceiling faces -y: the light is coplanar */
        }
        /* Consistency with the triangle-level view factor: the floor's mean irradiance is
         * pi * L * F(floor -> light), F with the blocks' occlusion (both use exact triangles). */
        {
            rad_view_factor_desc vd;
            uint8_t *mf = calloc(cs.obj.triangle_count, 1), *ml = calloc(cs.obj.triangle_count, 1);
            int gf = rad_obj_find_group(&cs.obj, "floor"), gl = rad_obj_find_group(&cs.obj, "light");
            double Fvf = 0, expect;
            size_t q;
            for (q = 0; q < cs.obj.triangle_count; ++q) {
                mf[q] = cs.obj.tri_group[q] == (uint32_t)gf;
                ml[q] = cs.obj.tri_group[q] == (uint32_t)gl;
            }
            memset(&vd, 0, sizeof vd);
            vd.from_mask = mf;
            vd.to_mask = ml;
            CHECK_RESULT(rad_scene_view_factor(cs.scene, &vd, &Fvf), RAD_OK);
            /* Compared as flux: hidden-surface culling leaves the floor under the blocks (which
             * gets no light) out of the patches, so the patch mean is over the lit part only. */
            double Afloor = 0.0;
            for (q = 0; q < cs.obj.triangle_count; ++q) {
                const float *a = cs.obj.positions + 3 * (size_t)cs.obj.indices[3 * q];
                const float *b = cs.obj.positions + 3 * (size_t)cs.obj.indices[3 * q + 1];
                const float *c = cs.obj.positions + 3 * (size_t)cs.obj.indices[3 * q + 2];
                double e1[3], e2[3], cr[3];
                int k;
                if (!mf[q]) continue;
                for (k = 0; k < 3; ++k) {
                    e1[k] = (double)b[k] - a[k];
                    e2[k] = (double)c[k] - a[k];
                }
                cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
                cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
                cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
                Afloor += 0.5 * sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
            }
            expect = 3.14159265358979 * 20.7467 * Fvf;
            printf("  floor direct flux (R) / floor area %.5f; pi L F(floor->light) = %.5f (F = %.6f)\n",
                   floor_e / Afloor, expect, Fvf);
            CHECK_REL(floor_e / Afloor, expect, 0.02);
            free(mf);
            free(ml);
        }
        CHECK(ceil_e < 1e-3 * floor_e / floor_a * n, "ceiling lit directly by a coplanar light: %g", ceil_e);
        free(p);
    }
    TEST_END();

    TEST_BEGIN("cornell: float S on the CPU device matches the double reference");
    {
        rad_device_desc dv;
        rad_device *dev = NULL;
        double *yref = calloc((size_t)n * 3, sizeof(double)), e;
        memset(&dv, 0, sizeof dv);
        dv.backend = RAD_BACKEND_CPU;
        dv.hooks = g_hooks;
        CHECK_RESULT(rad_device_create(&dv, &dev), RAD_OK);
        CHECK_RESULT(rad_bake_get_matrix(exact, RAD_MATRIX_RGB_F32, &m), RAD_OK);
        CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_NOT_UPLOADED);
        CHECK_RESULT(rad_device_upload_matrix(dev, &m), RAD_OK);
        CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_INVALID_ARGUMENT); /* no vector yet */
        CHECK_RESULT(rad_device_relight(dev, direct, (size_t)3 * n, y, (size_t)3 * n), RAD_OK);
        rad_matrix_multiply_reference(&m, direct, yref);
        {
            double *yf = calloc((size_t)n * 3, sizeof(double));
            for (i = 0; i < 3 * n; ++i) yf[i] = y[i];
            e = rad_test_rel_rms(yf, yref, (size_t)3 * n);
            free(yf);
        }
        printf("  float multiply vs double reference: rel RMS %.3g\n", e);
        CHECK(e < 1e-6, "rel RMS %.3g", e);
        rad_device_destroy(dev);
        dv.backend = 99;
        CHECK_RESULT(rad_device_create(&dv, &dev), RAD_ERROR_INVALID_ARGUMENT);
        dv.backend = RAD_BACKEND_VK;
        if (!rad_backend_compiled(RAD_BACKEND_VK))
            CHECK_RESULT(rad_device_create(&dv, &dev), RAD_ERROR_UNAVAILABLE);
        free(yref);
    }
    TEST_END();

    TEST_BEGIN("cornell: exact solve agrees with S_inf applied to direct");
    CHECK_RESULT(rad_bake_solve_exact(exact, direct, yex), RAD_OK);
    {
        double *yf = calloc((size_t)n * 3, sizeof(double)), e, sd = 0, si = 0;
        for (i = 0; i < 3 * n; ++i) {
            yf[i] = y[i];
            sd += direct[i];
            si += yex[i];
        }
        e = rad_test_rel_rms(yf, yex, (size_t)3 * n);
        printf("  S_inf * direct vs LU solve: rel RMS %.3g; indirect/direct (sum) %.3f\n", e, si / sd);
        CHECK(e < 1e-4, "rel RMS %.3g", e);
        CHECK(si / sd > 0.2 && si / sd < 3.0, "indirect/direct %.3f", si / sd);
        free(yf);
    }
    TEST_END();

    TEST_BEGIN("cornell: S_k converges to the exact S as k grows (error ~ rho^k)");
    for (k = 0; k < 5; ++k) {
        bk[k] = bake_cornell(cs.scene, 400, ks[k], RAD_VISIBILITY_BVH);
        CHECK(bk[k] != NULL, "bake k=%u", ks[k]);
        if (!bk[k]) { errs[k] = 1; continue; }
        rad_bake_get_matrix(bk[k], RAD_MATRIX_RGB_F32, &m);
        rad_matrix_multiply_reference(&m, direct, yk);
        errs[k] = rad_test_rel_rms(yk, yex, (size_t)3 * n);
        printf("  k=%2u  rel RMS error vs exact %.3e\n", ks[k], errs[k]);
    }
    for (k = 1; k < 5; ++k) CHECK(errs[k] < errs[k - 1], "error not decreasing at k=%u", ks[k]);
    {
        /* Between k=8 and k=16 the error shrinks by about rho^8 (rho = spectral radius). */
        double ratio = errs[4] / errs[3], expect = pow(info.spectral_radius, 8.0);
        printf("  err(16)/err(8) = %.3e, spectral radius^8 = %.3e\n", ratio, expect);
        CHECK(ratio < 3.0 * expect && ratio > expect / 3.0, "ratio %.3g vs %.3g", ratio, expect);
        CHECK(errs[4] < 1e-3, "k=16 error %.3g", errs[4]);
    }
    TEST_END();

    TEST_BEGIN("cornell: naive k-bounce radiosity gives the same result as S_k");
    if (bk[3]) {
        double *yn = calloc((size_t)n * 3, sizeof(double)), e;
        rad_device_desc dv;
        rad_device *dev = NULL;
        float *yd = calloc((size_t)n * 3, sizeof(float));
        CHECK_RESULT(rad_bake_get_matrix(bk[3], RAD_MATRIX_FORM_FACTORS_F32, &m), RAD_OK);
        CHECK(m.bounces == 8, "bounces %u", m.bounces);
        rad_matrix_multiply_reference(&m, direct, yn);
        rad_bake_get_matrix(bk[3], RAD_MATRIX_RGB_F32, &m);
        rad_matrix_multiply_reference(&m, direct, yk);
        e = rad_test_rel_rms(yn, yk, (size_t)3 * n);
        printf("  naive 8 bounces vs S_8: rel RMS %.3g\n", e);
        CHECK(e < 1e-5, "rel RMS %.3g", e);
        /* and the naive variant on the CPU device */
        memset(&dv, 0, sizeof dv);
        dv.backend = RAD_BACKEND_CPU;
        rad_device_create(&dv, &dev);
        rad_bake_get_matrix(bk[3], RAD_MATRIX_FORM_FACTORS_F32, &m);
        CHECK_RESULT(rad_device_upload_matrix(dev, &m), RAD_OK);
        CHECK_RESULT(rad_device_relight(dev, direct, (size_t)3 * n, yd, (size_t)3 * n), RAD_OK);
        for (i = 0; i < 3 * n; ++i) yn[i] = yd[i];
        e = rad_test_rel_rms(yn, yk, (size_t)3 * n);
        CHECK(e < 1e-5, "device naive vs S_8 rel RMS %.3g", e);
        rad_device_destroy(dev);
        free(yn);
        free(yd);
    }
    TEST_END();

    TEST_BEGIN("cornell: .radb round trip is exact, corruption is detected");
    {
        size_t size = 0, cut;
        unsigned char *buf;
        rad_bake *back = NULL;
        rad_bake_info bi;
        CHECK_RESULT(rad_bake_save_memory(exact, NULL, 0, &size), RAD_OK);
        buf = malloc(size);
        CHECK_RESULT(rad_bake_save_memory(exact, buf, size - 1, &size), RAD_ERROR_SIZE_MISMATCH);
        CHECK_RESULT(rad_bake_save_memory(exact, buf, size, &size), RAD_OK);
        CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_OK);
        if (back) {
            rad_matrix m2;
            rad_bake_get_info(back, &bi);
            CHECK(bi.patch_count == n && bi.bounces == RAD_BOUNCES_INFINITE, "info");
            rad_bake_get_matrix(exact, RAD_MATRIX_RGB_F32, &m);
            rad_bake_get_matrix(back, RAD_MATRIX_RGB_F32, &m2);
            for (k = 0; k < 3; ++k)
                CHECK(memcmp(m.rgb[k], m2.rgb[k], (size_t)n * n * 4) == 0, "S plane %d differs", k);
            {
                float *d2 = calloc((size_t)n * 3, sizeof(float));
                rad_bake_direct(back, &dd, d2);
                CHECK(memcmp(d2, direct, (size_t)n * 3 * 4) == 0, "direct light differs after reload");
                free(d2);
            }
            rad_bake_destroy(back);
            back = NULL;
        }
        /* Truncated anywhere: an error, never a crash. */
        for (cut = 0; cut < size; cut += (cut < 2048 ? 1 : 4099)) {
            rad_result r = rad_bake_load_memory(buf, cut, &g_hooks, &back);
            if (r == RAD_OK) {
                CHECK(0, "truncated at %lu loaded", (unsigned long)cut);
                rad_bake_destroy(back);
                back = NULL;
            }
            if (cut == 32) CHECK(r == RAD_ERROR_TRUNCATED, "short header: %d", r);
        }
        CHECK_RESULT(rad_bake_load_memory(buf, size / 2, &g_hooks, &back), RAD_ERROR_TRUNCATED);
        /* A flipped byte in the matrix: CRC. */
        buf[size - 5] ^= 0x40;
        CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_ERROR_CRC);
        buf[size - 5] ^= 0x40;
        /* Bad magic; a future version; a corrupted header field (header CRC). */
        buf[0] = 'X';
        CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_ERROR_FORMAT);
        buf[0] = 'R';
        buf[8] = 2;
        CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_ERROR_VERSION);
        buf[8] = 1;
        buf[16] ^= 1; /* section count */
        CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_ERROR_CRC);
        buf[16] ^= 1;
        buf[8] = 1;
        CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_OK);
        rad_bake_destroy(back);
        CHECK_RESULT(rad_bake_load("/nonexistent/dir/x.radb", &g_hooks, &back), RAD_ERROR_IO);
        free(buf);
    }
    TEST_END();

    TEST_BEGIN("cornell: voxel-DDA visibility agrees with exact triangles");
    {
        rad_bake *bv = bake_cornell(cs.scene, 400, 0, RAD_VISIBILITY_VOXEL);
        CHECK(bv != NULL, "voxel bake");
        if (bv) {
            double *yv = calloc((size_t)n * 3, sizeof(double)), e;
            float *dv = calloc((size_t)n * 3, sizeof(float));
            rad_bake_direct(bv, &dd, dv);
            rad_bake_get_matrix(bv, RAD_MATRIX_RGB_F32, &m);
            rad_matrix_multiply_reference(&m, dv, yv);
            e = rad_test_rel_rms(yv, yex, (size_t)3 * n);
            /* Stated tolerance: the voxel grid blocks a little more near corners and blocks. */
            printf("  voxel vs exact-triangle visibility: indirect rel RMS difference %.3g\n", e);
            CHECK(e < 0.10, "difference %.3g", e);
            free(yv);
            free(dv);
            rad_bake_destroy(bv);
        }
    }
    TEST_END();

    TEST_BEGIN("cornell: albedo 0 gives S = 0");
    {
        rad_scene_desc sd;
        rad_scene *s0 = NULL;
        rad_material *mats = calloc(cs.obj.material_count, sizeof(rad_material));
        rad_bake *b0;
        size_t q;
        for (q = 0; q < cs.obj.material_count; ++q) {
            mats[q] = cs.obj.materials[q];
            mats[q].albedo[0] = mats[q].albedo[1] = mats[q].albedo[2] = 0.0f;
        }
        memset(&sd, 0, sizeof sd);
        sd.positions = cs.obj.positions;
        sd.vertex_count = cs.obj.vertex_count;
        sd.indices = cs.obj.indices;
        sd.triangle_count = cs.obj.triangle_count;
        sd.triangle_materials = cs.obj.tri_material;
        sd.materials = mats;
        sd.material_count = cs.obj.material_count;
        CHECK_RESULT(rad_scene_create(&sd, &s0), RAD_OK);
        b0 = s0 ? bake_cornell(s0, 200, 0, RAD_VISIBILITY_BVH) : NULL;
        CHECK(b0 != NULL, "bake");
        if (b0) {
            rad_bake_info i0;
            size_t e, nn;
            int nonzero = 0;
            rad_bake_get_info(b0, &i0);
            rad_bake_get_matrix(b0, RAD_MATRIX_RGB_F32, &m);
            nn = (size_t)i0.patch_count * i0.patch_count;
            for (k = 0; k < 3; ++k)
                for (e = 0; e < nn; ++e) nonzero |= m.rgb[k][e] != 0.0f;
            CHECK(!nonzero, "S has non-zero entries with albedo 0");
            rad_bake_destroy(b0);
        }
        rad_scene_destroy(s0);
        free(mats);
    }
    TEST_END();

done:
    for (k = 0; k < 5; ++k) rad_bake_destroy(bk[k]);
    rad_bake_destroy(exact);
    free(direct);
    free(y);
    free(yex);
    free(yk);
    rad_cli_scene_free(&cs);
}

int main(void)
{
    memset(&g_hooks, 0, sizeof g_hooks);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    test_scene_validation();
    test_closed_box_spectral_radius();
    test_cornell();
    return TEST_EXIT();
}
