/* test_compress.c - the compressed S: log scaling, outlier split, reordering invariance,
 * the CPU BC1 multiply against the reference decoders, .radb round trip, and the relit
 * error of BC1 against float S on the Cornell box. */
#include "bc1.h"
#include "internal.h"
#include "rad.h"
#include "reorder.h"
#include "sceneio.h"
#include "helpers.h"
#include "test.h"
#include "threads.h"

static rad_hooks g_hooks;
static int g_threads;

static void test_log_scaling(void)
{
    float ref = 0.37f, shift = 12.0f;
    uint32_t z = 8;
    int i;
    TEST_BEGIN("compress: log scaling and its inverse");
    CHECK(rad_log_encode(0.0f, ref, shift, z) == 0.0f, "zero must stay zero");
    CHECK(rad_log_decode(0.0f, ref, shift, z) == 0.0f, "zero must decode to zero");
    CHECK_NEAR(rad_log_encode(ref, ref, shift, z), 255.0, 1e-4);
    CHECK_NEAR(rad_log_encode(ref * expf(-shift), ref, shift, z), (double)z, 1e-3);
    CHECK(rad_log_encode(ref * 1e-30f, ref, shift, z) == (float)z, "tiny non-zero clamps to the zero level");
    for (i = 0; i <= 200; ++i) {
        float m = ref * expf(-shift * i / 200.0f);
        float q = rad_log_encode(m, ref, shift, z);
        CHECK_REL(rad_log_decode(q, ref, shift, z), m, 1e-5);
    }
    /* Below the zero level the decode ramps linearly down to 0: monotone and continuous. */
    CHECK_NEAR(rad_log_decode((float)z, ref, shift, z), ref * exp(-shift), 1e-9);
    CHECK(rad_log_decode(4.0f, ref, shift, z) < rad_log_decode(8.0f, ref, shift, z), "ramp");
    CHECK(rad_log_decode(4.0f, ref, shift, z) > 0.0f, "ramp positive");
    TEST_END();
}

static rad_bake *bake(const rad_scene *s, uint32_t patches)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.target_patches = patches;
    d.keep_form_factors = 1;
    d.hooks = g_hooks;
    if (rad_bake_create(&d, &b)) return NULL;
    return b;
}

static void relight_flags(const rad_bake *b, uint32_t kind, uint32_t flags, const float *direct, float *y, int *ok)
{
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix m;
    memset(&dv, 0, sizeof dv);
    dv.backend = RAD_BACKEND_CPU;
    dv.flags = flags;
    dv.hooks = g_hooks;
    *ok = rad_device_create(&dv, &dev) == RAD_OK && rad_bake_get_matrix(b, kind, &m) == RAD_OK &&
          rad_device_upload_matrix(dev, &m) == RAD_OK && rad_device_relight(dev, direct, 3 * (size_t)m.n, y, 3 * (size_t)m.n) == RAD_OK;
    rad_device_destroy(dev);
}

static void relight(const rad_bake *b, uint32_t kind, const float *direct, float *y, int *ok)
{
    relight_flags(b, kind, 0, direct, y, ok);
}

static void test_cornell(void)
{
    rad_cli_scene cs;
    char err[256];
    rad_bake *fb, *cb = NULL;
    rad_bake_info fi, ci;
    rad_direct_desc dd;
    rad_compress_desc cd;
    uint32_t n, i;
    float *direct, *yf, *yc;
    double *ref, *tmp, e_bc1;
    int ok;
    size_t k;

    if (rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err)) {
        TEST_BEGIN("compress: cornell loads");
        CHECK(0, "%s", err);
        TEST_END();
        return;
    }
    fb = bake(cs.scene, 1500);
    if (!fb) {
        rad_cli_scene_free(&cs);
        return;
    }
    rad_bake_get_info(fb, &fi);
    n = fi.patch_count;
    direct = calloc((size_t)n * 3, sizeof(float));
    yf = calloc((size_t)n * 3, sizeof(float));
    yc = calloc((size_t)n * 3, sizeof(float));
    ref = calloc((size_t)n * 3, sizeof(double));
    tmp = calloc((size_t)n * 3, sizeof(double));
    memset(&dd, 0, sizeof dd);
    rad_bake_direct(fb, &dd, direct);
    relight(fb, RAD_MATRIX_RGB_F32, direct, yf, &ok);
    for (i = 0; i < 3 * n; ++i) ref[i] = yf[i];

    TEST_BEGIN("compress: outlier split keeps the requested share exact");
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    cd.outlier_mode = RAD_OUTLIERS_ENTRIES;
    cd.outlier_value = 0.01f;
    cd.reorder = RAD_REORDER_CURVE;
    cd.keep_float = 1;
    CHECK_RESULT(rad_bake_compress(fb, &cd, &cb), RAD_OK);
    if (cb) {
        rad_matrix m, mf;
        double frac, tmin = 1e30, dmax = 0;
        rad_bake_get_info(cb, &ci);
        rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &m);
        rad_bake_get_matrix(cb, RAD_MATRIX_RGB_F32, &mf);
        frac = (double)m.outlier_count / ((double)n * n);
        printf("  %lu outliers = %.3f%% of entries (asked 1%%)\n", (unsigned long)m.outlier_count, 100 * frac);
        CHECK(frac >= 0.01 && frac < 0.0105, "fraction %.5f", frac);
        /* Every outlier is exact; every dense entry is at most the smallest outlier. */
        for (k = 0; k < m.outlier_count; ++k) {
            const rad_outlier *o = &m.outliers[k];
            int c;
            double mx = 0;
            for (c = 0; c < 3; ++c) {
                CHECK(o->rgb[c] == mf.rgb[c][(size_t)o->row * n + o->col], "outlier %lu channel %d not exact",
                      (unsigned long)k, c);
                if (o->rgb[c] > mx) mx = o->rgb[c];
            }
            if (mx < tmin) tmin = mx;
        }
        for (k = 0; k < (size_t)n * n; ++k) {
            double mx = mf.rgb[0][k];
            if (mf.rgb[1][k] > mx) mx = mf.rgb[1][k];
            if (mf.rgb[2][k] > mx) mx = mf.rgb[2][k];
            if (mx < tmin && mx > dmax) dmax = mx;
        }
        CHECK(dmax < tmin, "dense max %g >= smallest outlier %g", dmax, tmin);
        CHECK(ci.log_ref[0] > 0 && ci.log_ref[0] <= tmin * 1.0001, "log_ref %g vs smallest outlier %g", ci.log_ref[0], tmin);
        rad_bake_destroy(cb);
        cb = NULL;
    }
    TEST_END();

    TEST_BEGIN("compress: CPU BC1 multiply matches the reference decode");
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    cd.reorder = RAD_REORDER_DEFAULT;
    cd.quality = RAD_QUALITY_BEST;
    CHECK_RESULT(rad_bake_compress(fb, &cd, &cb), RAD_OK);
    if (cb) {
        rad_matrix m;
        double e_int, e_exact;
        rad_bake_get_info(cb, &ci);
        CHECK(ci.bytes_s == 0, "float S dropped");
        CHECK_RESULT(rad_bake_get_matrix(cb, RAD_MATRIX_RGB_F32, &m), RAD_ERROR_NO_MATRIX);
        CHECK_RESULT(rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &m), RAD_OK);
        relight(cb, RAD_MATRIX_BC1, direct, yc, &ok);
        CHECK(ok, "device relight");
        for (i = 0; i < 3 * n; ++i) tmp[i] = yc[i];
        {
            double *yi = calloc((size_t)n * 3, sizeof(double)), *ye = calloc((size_t)n * 3, sizeof(double));
            rad__bc1_multiply_reference_ex(&m, RAD_BC1_DECODE_INTEL, direct, yi);
            rad__bc1_multiply_reference_ex(&m, RAD_BC1_DECODE_EXACT, direct, ye);
            e_int = rad_test_rel_rms(tmp, yi, (size_t)3 * n);
            e_exact = rad_test_rel_rms(tmp, ye, (size_t)3 * n);
            printf("  CPU vs reference (nearest-rounding decoder) %.2e, vs spec-exact decoder %.2e\n", e_int, e_exact);
            CHECK(e_int < 1e-5, "CPU BC1 vs same-decoder reference %.3g", e_int);
            /* Rounding the interpolants to integer levels moves each by <= 0.5 level, i.e. by
             * <= shift/(2*247) relative: the relit sums move by far less. */
            CHECK(e_exact < 0.5 * ci.shift / 247.0, "CPU BC1 vs exact decoder %.3g", e_exact);
            free(yi);
            free(ye);
        }
        {
            /* The SIMD kernel (when this CPU has it) and the portable loop agree to float rounding. */
            float *yp2 = calloc((size_t)n * 3, sizeof(float));
            double *a = calloc((size_t)n * 3, sizeof(double)), e_simd;
            int ok2;
            relight_flags(cb, RAD_MATRIX_BC1, RAD_DEVICE_PORTABLE, direct, yp2, &ok2);
            for (i = 0; i < 3 * n; ++i) a[i] = yp2[i];
            e_simd = rad_test_rel_rms(tmp, a, (size_t)3 * n);
            printf("  default (SIMD when available) vs portable CPU path: rel RMS %.2e\n", e_simd);
            CHECK(ok2 && e_simd < 1e-6, "SIMD vs portable %.3g", e_simd);
            free(yp2);
            free(a);
        }
        e_bc1 = rad_test_rel_rms(tmp, ref, (size_t)3 * n);
        printf("  %u patches: bc1 %.3f bytes/element (float S 12), %lu outliers, log RMSE %.3f levels, "
               "S rel RMSE %.3e, relit rel RMS error vs float S %.3e\n",
               n, (double)ci.bytes_matrix / ((double)n * n), (unsigned long)ci.outlier_count, ci.log_rmse,
               ci.s_rel_rmse, e_bc1);
        CHECK(e_bc1 < 0.01, "relit BC1 vs float S rel RMS %.3g (target 1%%)", e_bc1);
        CHECK((double)ci.bytes_matrix / ((double)n * n) < 1.0, "bytes per element %.3f", (double)ci.bytes_matrix / ((double)n * n));
        /* .radb round trip of the compressed bake. */
        {
            size_t size;
            unsigned char *buf;
            rad_bake *back = NULL;
            rad_matrix m2;
            rad_bake_save_memory(cb, NULL, 0, &size);
            buf = malloc(size);
            CHECK_RESULT(rad_bake_save_memory(cb, buf, size, &size), RAD_OK);
            CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_OK);
            if (back) {
                rad_bake_get_matrix(back, RAD_MATRIX_BC1, &m2);
                CHECK(m2.block_bytes == m.block_bytes && memcmp(m2.blocks, m.blocks, m.block_bytes) == 0, "blocks");
                CHECK(m2.outlier_count == m.outlier_count &&
                      memcmp(m2.outliers, m.outliers, m.outlier_count * sizeof(rad_outlier)) == 0, "outliers");
                CHECK(memcmp(m2.perm, m.perm, n * sizeof(uint32_t)) == 0, "perm");
                CHECK(m2.shift == m.shift && m2.log_ref[1] == m.log_ref[1], "params");
                rad_bake_destroy(back);
                back = NULL;
            }
            /* corrupt one byte inside the blocks: CRC */
            buf[size - 1 - 20 * m.outlier_count - 3] ^= 1;
            CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_ERROR_CRC);
            free(buf);
        }
        rad_bake_destroy(cb);
        cb = NULL;
    }
    TEST_END();

    TEST_BEGIN("compress: a symmetric permutation of float S leaves the relit result unchanged");
    {
        rad_matrix mf;
        rad__reorder_input in;
        uint32_t *perm = calloc(n, sizeof(uint32_t)), *inv = calloc(n, sizeof(uint32_t));
        float *pl[3], *xp = calloc((size_t)n * 3, sizeof(float));
        double *yp = calloc((size_t)n * 3, sizeof(double)), *yo = calloc((size_t)n * 3, sizeof(double)), e;
        int c;
        rad_bake_get_matrix(fb, RAD_MATRIX_RGB_F32, &mf);
        memset(&in, 0, sizeof in);
        in.n = n;
        in.pos = fb->patches.pos;
        in.axis = fb->patches.axis;
        CHECK_RESULT(rad__reorder(&g_hooks, RAD_REORDER_CURVE, &in, perm), RAD_OK);
        CHECK(rad__perm_valid(n, perm), "valid permutation");
        rad__perm_invert(n, perm, inv);
        for (c = 0; c < 3; ++c) {
            pl[c] = calloc((size_t)n * n, sizeof(float));
            CHECK_RESULT(rad__permute_matrix(&g_hooks, n, sizeof(float), mf.rgb[c], perm, pl[c]), RAD_OK);
        }
        for (i = 0; i < n; ++i)
            for (c = 0; c < 3; ++c) xp[3 * i + c] = direct[3 * perm[i] + c];
        mf.rgb[0] = pl[0];
        mf.rgb[1] = pl[1];
        mf.rgb[2] = pl[2];
        rad_matrix_multiply_reference(&mf, xp, yp);
        for (i = 0; i < n; ++i)
            for (c = 0; c < 3; ++c) yo[3 * perm[i] + c] = yp[3 * i + c];
        e = rad_test_rel_rms(yo, ref, (size_t)3 * n);
        printf("  permuted float S vs original: rel RMS %.2e\n", e);
        CHECK(e < 1e-6, "permuted result differs by %.3g", e);
        for (c = 0; c < 3; ++c) free(pl[c]);
        free(perm);
        free(inv);
        free(xp);
        free(yp);
        free(yo);
    }
    TEST_END();

    TEST_BEGIN("compress: reordering cuts the BC1 error (none > curve > chain)");
    {
        int methods[3] = {RAD_REORDER_NONE, RAD_REORDER_CURVE, RAD_REORDER_CHAIN}, q;
        double lr[3] = {0, 0, 0}, er[3] = {0, 0, 0};
        for (q = 0; q < 3; ++q) {
            memset(&cd, 0, sizeof cd);
            cd.format = RAD_FORMAT_BC1;
            cd.reorder = (uint32_t)methods[q];
            cd.quality = RAD_QUALITY_NORMAL;
            if (rad_bake_compress(fb, &cd, &cb) != RAD_OK) {
                CHECK(0, "compress with reorder %d", methods[q]);
                continue;
            }
            rad_bake_get_info(cb, &ci);
            relight(cb, RAD_MATRIX_BC1, direct, yc, &ok);
            for (i = 0; i < 3 * n; ++i) tmp[i] = yc[i];
            lr[q] = ci.log_rmse;
            er[q] = rad_test_rel_rms(tmp, ref, (size_t)3 * n);
            printf("  reorder %d: log RMSE %.3f levels, relit error %.3e\n", methods[q], lr[q], er[q]);
            rad_bake_destroy(cb);
            cb = NULL;
        }
        CHECK(lr[2] < lr[1] && lr[1] < lr[0], "log RMSE chain %.3f, curve %.3f, none %.3f", lr[2], lr[1], lr[0]);
        CHECK(lr[0] / lr[2] > 2.0, "reordering gains only %.2fx", lr[0] / lr[2]);
        CHECK(er[2] < er[1] && er[1] < er[0], "relit error chain %.3g, curve %.3g, none %.3g", er[2], er[1], er[0]);
        CHECK(er[2] < 0.01 && er[0] < 0.05, "relit error chain %.3g, none %.3g", er[2], er[0]);
    }
    TEST_END();

    free(direct);
    free(yf);
    free(yc);
    free(ref);
    free(tmp);
    rad_bake_destroy(fb);
    rad_cli_scene_free(&cs);
}

/* ------------------------------------------------------------ rad_bake_compress's copy */
/* A counting allocator: bytes held now and their high-water mark (a size header per block). */
typedef struct counter {
    size_t now, peak;
} counter;

static void *count_alloc(size_t size, void *user)
{
    counter *c = (counter *)user;
    size_t *p = (size_t *)malloc(size + 16);
    if (!p) return NULL;
    p[0] = size;
    c->now += size;
    if (c->now > c->peak) c->peak = c->now;
    return (char *)p + 16;
}

static void count_free(void *ptr, void *user)
{
    counter *c = (counter *)user;
    size_t *p;
    if (!ptr) return;
    p = (size_t *)((char *)ptr - 16);
    c->now -= p[0];
    free(p);
}

static int same_bc1(const rad_bake *a, const rad_bake *b)
{
    rad_matrix ma, mb;
    if (rad_bake_get_matrix(a, RAD_MATRIX_BC1, &ma) || rad_bake_get_matrix(b, RAD_MATRIX_BC1, &mb)) return 0;
    return ma.n == mb.n && ma.block_bytes == mb.block_bytes && !memcmp(ma.blocks, mb.blocks, ma.block_bytes) &&
           ma.outlier_count == mb.outlier_count &&
           !memcmp(ma.outliers, mb.outliers, ma.outlier_count * sizeof *ma.outliers) &&
           !memcmp(ma.perm, mb.perm, ma.n * sizeof *ma.perm);
}

static void test_compress_copy(const rad_scene *scene)
{
    counter cnt = {0, 0};
    rad_bake_desc d;
    rad_compress_desc cd;
    rad_bake *src = NULL, *bc = NULL, *kept = NULL, *flt = NULL, *viafile = NULL, *bc2 = NULL;
    rad_matrix ms, mk;
    size_t before, nn = 0, size = 0;
    void *mem = NULL;
    int k;
    TEST_BEGIN("compress: rad_bake_compress does not copy the float S (peak extra below two float S)");
    memset(&d, 0, sizeof d);
    d.scene = scene;
    d.target_patches = 600;
    d.keep_form_factors = 1;
    d.hooks.allocator.alloc = count_alloc;
    d.hooks.allocator.free = count_free;
    d.hooks.allocator.user = &cnt;
    CHECK_RESULT(rad_bake_create(&d, &src), RAD_OK);
    if (!src) {
        TEST_END();
        return;
    }
    CHECK_RESULT(rad_bake_get_matrix(src, RAD_MATRIX_RGB_F32, &ms), RAD_OK);
    nn = (size_t)ms.n * ms.n;
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    before = cnt.now;
    cnt.peak = cnt.now;
    CHECK_RESULT(rad_bake_compress(src, &cd, &bc), RAD_OK);
    printf("  n = %u: float S %.2f MB, held before %.2f MB, peak extra while compressing %.2f MB\n", ms.n,
           12.0 * nn / 1e6, before / 1e6, (cnt.peak - before) / 1e6);
    /* 15.8 n^2 at n = 586: the copy of F (4 n^2), the levels (3 n^2), the reorder's work on
     * them (7 n^2) and the copied scene and patches; the copy through a .radb (save, then load)
     * held S and F twice: 34 n^2 */
    CHECK(cnt.peak - before < 24 * nn, "peak extra %zu bytes >= two float S (%zu)", cnt.peak - before, 24 * nn);
    TEST_END();

    TEST_BEGIN("compress: the direct copy gives the blocks of the copy through a .radb, keep_float keeps S exactly");
    CHECK_RESULT(rad_bake_save_memory(src, NULL, 0, &size), RAD_OK);
    mem = malloc(size);
    CHECK(mem != NULL, "no memory");
    if (mem) {
        CHECK_RESULT(rad_bake_save_memory(src, mem, size, &size), RAD_OK);
        CHECK_RESULT(rad_bake_load_memory(mem, size, NULL, &viafile), RAD_OK);
    }
    if (viafile) CHECK_RESULT(rad_bake_compress(viafile, &cd, &bc2), RAD_OK);
    CHECK(bc && bc2 && same_bc1(bc, bc2), "BC1 blocks, outliers or permutation differ");
    cd.keep_float = 1;
    CHECK_RESULT(rad_bake_compress(src, &cd, &kept), RAD_OK);
    CHECK(kept && same_bc1(bc, kept), "keep_float changed the blocks");
    if (kept && rad_bake_get_matrix(kept, RAD_MATRIX_RGB_F32, &mk) == RAD_OK)
        for (k = 0; k < 3; ++k) CHECK(!memcmp(mk.rgb[k], ms.rgb[k], nn * sizeof(float)), "plane %d differs", k);
    else
        CHECK(0, "keep_float: no float S");
    CHECK(bc && rad_bake_get_matrix(bc, RAD_MATRIX_RGB_F32, &mk) == RAD_ERROR_NO_MATRIX, "float S left behind");
    cd.format = RAD_FORMAT_FLOAT;
    CHECK_RESULT(rad_bake_compress(src, &cd, &flt), RAD_OK);
    if (flt && rad_bake_get_matrix(flt, RAD_MATRIX_RGB_F32, &mk) == RAD_OK)
        for (k = 0; k < 3; ++k) CHECK(!memcmp(mk.rgb[k], ms.rgb[k], nn * sizeof(float)), "float copy plane %d", k);
    else
        CHECK(0, "float copy has no float S");
    TEST_END();
    free(mem);
    rad_bake_destroy(bc2);
    rad_bake_destroy(viafile);
    rad_bake_destroy(flt);
    rad_bake_destroy(kept);
    rad_bake_destroy(bc);
    rad_bake_destroy(src);
    TEST_BEGIN("compress: every byte the copies took was given back");
    CHECK(cnt.now == 0, "%zu bytes still held", cnt.now);
    TEST_END();
}

/* ------------------------------------------------------------ the BC1 setting chosen to a target */
/* Relative RMS of the BC1 bake's response to direct light against the float bake's. */
static double relit_error(const rad_bake *fb, const rad_bake *cb, const float *direct, uint32_t n)
{
    float *yf = calloc((size_t)n * 3, sizeof(float)), *yc = calloc((size_t)n * 3, sizeof(float));
    double num = 0, den = 0;
    int okf = 0, okc = 0;
    size_t i;
    if (yf && yc) {
        relight(fb, RAD_MATRIX_RGB_F32, direct, yf, &okf);
        relight(cb, RAD_MATRIX_BC1, direct, yc, &okc);
    }
    for (i = 0; okf && okc && i < 3 * (size_t)n; ++i) {
        num += ((double)yc[i] - yf[i]) * ((double)yc[i] - yf[i]);
        den += (double)yf[i] * yf[i];
    }
    free(yf);
    free(yc);
    return okf && okc && den > 0 ? sqrt(num / den) : 1e30;
}

static void test_target(const rad_scene *scene)
{
    rad_bake *fb = bake(scene, 600), *cb = NULL, *loose = NULL, *strict = NULL, *off = NULL;
    rad_compress_desc cd;
    rad_bake_info fi, ci, li, si, oi;
    rad_direct_desc dd;
    rad_light L[2];
    float *direct = NULL;
    uint32_t n = 0;
    TEST_BEGIN("compress: the default BC1 target keeps the first setting within 1 % relit error");
    CHECK(fb != NULL, "float bake");
    if (fb) {
        rad_bake_get_info(fb, &fi);
        n = fi.patch_count;
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &cb), RAD_OK);
    }
    if (cb) {
        rad_bake_get_info(cb, &ci);
        printf("  %u patches: %u settings tried, outliers %.2f%% of entries, probe error %.3f%%\n", n,
               ci.target_candidates, 100.0 * ci.outlier_count / ((double)n * n), 100.0 * ci.target_probe_error);
        CHECK(fabs(ci.target_error - 0.01) < 1e-7, "default target %g", ci.target_error);
        CHECK(ci.target_candidates >= 1 && ci.target_candidates <= 8, "%u tried", ci.target_candidates);
        /* met, or the whole ladder tried and its best kept */
        CHECK(ci.target_probe_error <= 0.01 || ci.target_candidates == 8, "probe error %g", ci.target_probe_error);
        CHECK(ci.target_probe_error > 0.0, "the probe error was measured");
        /* The share kept exact is one of the search's: 0.5 % (the default), 1, 2, 4, 8 or 16 %. */
        CHECK(ci.outlier_count >= (uint64_t)(0.005 * n * n) && ci.outlier_count <= (uint64_t)(0.1605 * n * n),
              "%llu outliers", (unsigned long long)ci.outlier_count);
        /* Lights the target never saw: the box's lamp and a point light off the floor. */
        direct = calloc((size_t)n * 3, sizeof(float));
        if (direct) {
            double e_lamp, e_point;
            memset(&dd, 0, sizeof dd);
            rad_bake_direct(fb, &dd, direct);
            e_lamp = relit_error(fb, cb, direct, n);
            memset(L, 0, sizeof L);
            L[0].type = RAD_LIGHT_POINT;
            L[0].position[0] = 180.0f; L[0].position[1] = 60.0f; L[0].position[2] = 300.0f;
            L[0].intensity[0] = L[0].intensity[1] = L[0].intensity[2] = 1e5f;
            dd.lights = L;
            dd.light_count = 1;
            dd.skip_emitters = 1;
            rad_bake_direct(fb, &dd, direct);
            e_point = relit_error(fb, cb, direct, n);
            printf("  relit error: lamp %.3f%%, point light %.3f%%\n", 100 * e_lamp, 100 * e_point);
            CHECK(e_lamp <= 0.01, "lamp: %g", e_lamp);
            CHECK(e_point <= 0.015, "point light: %g", e_point);
        }
        rad_bake_destroy(cb);
        cb = NULL;
    }
    TEST_END();

    TEST_BEGIN("compress: a stricter target keeps more entries exact and meets it; explicit settings stand");
    if (fb) {
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.target_error = 0.05f;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &loose), RAD_OK);
        cd.target_error = 0.012f;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &strict), RAD_OK);
        if (loose && strict) {
            rad_bake_get_info(loose, &li);
            rad_bake_get_info(strict, &si);
            printf("  target 5%%: %u tried, %.3f%%; target 1.2%%: %u tried, %.3f%%\n", li.target_candidates,
                   100 * li.target_probe_error, si.target_candidates, 100 * si.target_probe_error);
            CHECK(li.target_candidates == 1 && li.target_probe_error <= 0.05, "loose: %u, %g", li.target_candidates,
                  li.target_probe_error);
            CHECK(si.outlier_count > li.outlier_count, "strict %llu outliers, loose %llu",
                  (unsigned long long)si.outlier_count, (unsigned long long)li.outlier_count);
            CHECK(si.target_probe_error < li.target_probe_error, "strict %g, loose %g", si.target_probe_error,
                  li.target_probe_error);
        }
        /* a shift given without a target: the caller's setting, not measured */
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.shift = 8.0f;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &off), RAD_OK);
        if (off) {
            rad_bake_get_info(off, &oi);
            CHECK(oi.target_error == 0.0 && oi.target_candidates == 0 && oi.target_probe_error == 0.0,
                  "explicit shift: target %g, %u tried", oi.target_error, oi.target_candidates);
            CHECK(oi.outlier_count <= (uint64_t)(0.0051 * n * n), "explicit shift keeps the 0.5 %% default share");
            rad_bake_destroy(off);
            off = NULL;
        }
        /* off by request */
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.target_error = -1.0f;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &off), RAD_OK);
        if (off) {
            rad_bake_get_info(off, &oi);
            CHECK(oi.target_candidates == 0 && oi.target_error == 0.0, "off: %u tried", oi.target_candidates);
        }
        /* a target of 1 or more, or not a number, is refused */
        cd.target_error = 1.0f;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &cb), RAD_ERROR_INVALID_ARGUMENT);
        cd.target_error = (float)NAN;
        CHECK_RESULT(rad_bake_compress(fb, &cd, &cb), RAD_ERROR_INVALID_ARGUMENT);
    }
    TEST_END();
    free(direct);
    rad_bake_destroy(off);
    rad_bake_destroy(loose);
    rad_bake_destroy(strict);
    rad_bake_destroy(fb);
}

int main(void)
{
    memset(&g_hooks, 0, sizeof g_hooks);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    test_log_scaling();
    test_cornell();
    {
        rad_cli_scene cs;
        char err[256];
        if (rad_cli_scene_load("cornell", NULL, &cs, err, sizeof err) == RAD_OK) {
            test_compress_copy(cs.scene);
            test_target(cs.scene);
            rad_cli_scene_free(&cs);
        }
    }
    return TEST_EXIT();
}
