/* test_bc4.c - the BC4 (RGTC1) codec and the luminance + chroma storage experiment (issue 3,
 * item 8): decoder against hand-made blocks in both modes, encoder round trips with exact
 * zeros, error against a min/max baseline, and BC1 RGB against one BC4 luminance matrix with
 * per-column chroma at the same 0.5 bytes per texel on the built-in Cornell box. */
#include "bc1.h"
#include "bc4.h"
#include "internal.h"
#include "luma.h"
#include "rad.h"
#include "reorder.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

#include <time.h>

static rad_hooks g_hooks;   /* threaded */
static rad_hooks g_serial;  /* no parallel_for */
static int g_threads;

static uint32_t g_rng = 12345u;
static uint32_t rnd(void)
{
    g_rng = g_rng * 1664525u + 1013904223u;
    return g_rng >> 8;
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static double rel_rms(const double *a, const double *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        num += (a[i] - b[i]) * (a[i] - b[i]);
        den += b[i] * b[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static void put_index(uint8_t blk[8], int t, unsigned idx)
{
    uint64_t w = 0;
    int i;
    for (i = 0; i < 6; ++i) w |= (uint64_t)blk[2 + i] << (8 * i);
    w &= ~((uint64_t)7 << (3 * t));
    w |= (uint64_t)(idx & 7u) << (3 * t);
    for (i = 0; i < 6; ++i) blk[2 + i] = (uint8_t)(w >> (8 * i));
}

/* ------------------------------------------------------------ decoder */
static void test_decoder(void)
{
    uint8_t blk[8];
    float out[16], pal[8];
    uint16_t p35[8];
    int t, r0, r1, i, bad = 0;
    const float e8[8] = {200, 60, 180, 160, 140, 120, 100, 80};
    const float e6[8] = {50, 100, 60, 70, 80, 90, 0, 255};
    TEST_BEGIN("bc4: decoder, hand-made blocks in both modes");
    /* 8-level mode: red0 = 200 > red1 = 60, texel t uses index t % 8 */
    memset(blk, 0, 8);
    blk[0] = 200;
    blk[1] = 60;
    for (t = 0; t < 16; ++t) put_index(blk, t, (unsigned)(t % 8));
    rad__bc4_decode_block(blk, out);
    for (t = 0; t < 16; ++t) CHECK(out[t] == e8[t % 8], "8-level texel %d: %g vs %g", t, out[t], e8[t % 8]);
    /* 6-level mode: red0 = 50 <= red1 = 100; indices 6 and 7 are 0 and 255 */
    blk[0] = 50;
    blk[1] = 100;
    rad__bc4_decode_block(blk, out);
    for (t = 0; t < 16; ++t) CHECK(out[t] == e6[t % 8], "6-level texel %d: %g vs %g", t, out[t], e6[t % 8]);
    /* equal endpoints are the 6-level mode */
    blk[0] = blk[1] = 77;
    rad__bc4_decode_block(blk, out);
    for (t = 0; t < 16; ++t) {
        float e = t % 8 == 6 ? 0.0f : t % 8 == 7 ? 255.0f : 77.0f;
        CHECK(out[t] == e, "equal endpoints texel %d: %g vs %g", t, out[t], e);
    }
    /* fractional interpolants: red0 = 10 > red1 = 0 gives 60/7, 50/7, ... 10/7 */
    blk[0] = 10;
    blk[1] = 0;
    rad__bc4_decode_block(blk, out);
    CHECK_NEAR(out[2], 60.0 / 7.0, 1e-6);
    CHECK_NEAR(out[7], 10.0 / 7.0, 1e-6);
    CHECK(out[1] == 0.0f, "red1 = 0 is exact");
    /* 6-level fractional: red0 = 1 <= red1 = 3: (4+3)/5 = 1.4 */
    blk[0] = 1;
    blk[1] = 3;
    rad__bc4_decode_block(blk, out);
    CHECK_NEAR(out[2], 1.4, 1e-6);
    CHECK_NEAR(out[5], 2.6, 1e-6);
    /* bit layout: texel 5 index 3 straddles bytes 3 and 4 (bits 15..17), texel 15 index 7 is
     * the top 3 bits of byte 7 */
    {
        const uint8_t b2[8] = {200, 60, 0x00, 0x80, 0x01, 0x00, 0x00, 0xE0};
        rad__bc4_decode_block(b2, out);
        for (t = 0; t < 16; ++t) {
            float e = t == 5 ? 160.0f : t == 15 ? 80.0f : 200.0f;
            CHECK(out[t] == e, "layout texel %d: %g vs %g", t, out[t], e);
        }
    }
    /* Every endpoint pair: the float palette is the 1/35 grid palette, and matches the spec
     * formula evaluated in double to float precision. */
    for (r0 = 0; r0 < 256; ++r0)
        for (r1 = 0; r1 < 256; ++r1) {
            blk[0] = (uint8_t)r0;
            blk[1] = (uint8_t)r1;
            rad__bc4_palette(blk, pal);
            rad__bc4_palette35(blk, p35);
            for (i = 0; i < 8; ++i) {
                double ex;
                if (i == 0) ex = r0;
                else if (i == 1) ex = r1;
                else if (r0 > r1) ex = ((8.0 - i) * r0 + (i - 1.0) * r1) / 7.0;
                else ex = i == 6 ? 0.0 : i == 7 ? 255.0 : ((6.0 - i) * r0 + (i - 1.0) * r1) / 5.0;
                if (pal[i] != (float)p35[i] / 35.0f || fabs(pal[i] - ex) > 1e-4 || p35[i] > 8925) bad++;
            }
        }
    CHECK(bad == 0, "%d palette entries disagree", bad);
    TEST_END();
}

/* ------------------------------------------------------------ encoder */
static double block_sse_u8(const uint8_t blk[8], const uint8_t v[16])
{
    float f[16];
    int t;
    for (t = 0; t < 16; ++t) f[t] = v[t];
    return rad__bc4_block_sse(blk, f);
}

static void test_encoder_round_trips(void)
{
    uint8_t blk[8], v8[16];
    float v[16], out[16];
    int level, t, k, bad_const = 0, bad_fit[3] = {0, 0, 0}, bad_zero = 0, zeros_total = 0, bad_mono = 0;
    TEST_BEGIN("bc4: encoder round trips, zeros exact at every level");
    for (level = 0; level <= RAD_BC4_LEVEL_MAX; ++level) {
        memset(v, 0, sizeof v);
        rad__bc4_encode_block(v, level, blk);
        for (t = 0; t < 8; ++t) CHECK(blk[t] == 0, "all-zero block byte %d = %d at level %d", t, blk[t], level);
        /* constant blocks are exact */
        for (k = 0; k < 256; ++k) {
            memset(v8, k, 16);
            rad__bc4_encode_block_u8(v8, level, blk);
            if (block_sse_u8(blk, v8) != 0.0) bad_const++;
        }
    }
    CHECK(bad_const == 0, "%d constant blocks not exact", bad_const);
    /* decoded blocks (both modes, endpoint indices 0 and 1 present) re-encode exactly */
    for (k = 0; k < 3000; ++k) {
        uint8_t src[8];
        int r0 = (int)(rnd() % 256), r1 = (int)(rnd() % 256);
        memset(src, 0, 8);
        src[0] = (uint8_t)r0;
        src[1] = (uint8_t)r1;
        for (t = 0; t < 16; ++t) put_index(src, t, t == 0 ? 0u : t == 1 ? 1u : rnd() % 8u);
        rad__bc4_decode_block(src, v);
        for (level = 0; level <= RAD_BC4_LEVEL_MAX; ++level) {
            rad__bc4_encode_block(v, level, blk);
            if (rad__bc4_block_sse(blk, v) > 1e-9) bad_fit[level]++;
        }
    }
    printf("  re-encoding 3000 decoded blocks: not exact at level 0/1/2: %d/%d/%d\n", bad_fit[0], bad_fit[1],
           bad_fit[2]);
    CHECK(bad_fit[2] == 0, "%d decoded blocks not reproduced exactly at level 2", bad_fit[2]);
    CHECK(bad_fit[1] <= bad_fit[0] && bad_fit[1] < 60, "level 1 misses %d of 3000", bad_fit[1]);
    /* random blocks with scattered exact zeros */
    for (k = 0; k < 4000; ++k) {
        int base = (int)(rnd() % 256), spread = (int)(rnd() % 64), zp = (int)(rnd() % 100);
        double e[3];
        for (t = 0; t < 16; ++t) {
            if ((int)(rnd() % 100) < zp) {
                v[t] = 0.0f;
                zeros_total++;
            } else {
                float x = (float)base + (float)((int)(rnd() % (unsigned)(2 * spread + 1)) - spread) + (float)(rnd() % 35u) / 35.0f;
                v[t] = x < 0.1f ? 0.1f : x > 255.0f ? 255.0f : x;
            }
        }
        for (level = 0; level <= RAD_BC4_LEVEL_MAX; ++level) {
            rad__bc4_encode_block(v, level, blk);
            rad__bc4_decode_block(blk, out);
            for (t = 0; t < 16; ++t)
                if (v[t] == 0.0f && out[t] != 0.0f) bad_zero++;
            e[level] = rad__bc4_block_sse(blk, v);
        }
        rad__bc4_encode_block_baseline(v, blk);
        /* inputs on the 1/35 grid: the float SSE orders like the encoder's integer one */
        if (!(e[2] <= e[1] + 1e-6 && e[1] <= e[0] + 1e-6 && e[0] <= rad__bc4_block_sse(blk, v) + 1e-6)) bad_mono++;
    }
    CHECK(bad_zero == 0, "%d of %d zero texels not decoded as exact zero", bad_zero, 3 * zeros_total);
    CHECK(bad_mono == 0, "%d blocks where a higher level (or the baseline) did better", bad_mono);
    TEST_END();
}

/* A synthetic 256x256 log-scaled, smooth-with-noise image like the BC1 notes', with 40%
 * scattered zeros or none. */
static void synth(float *img, int with_zeros)
{
    int x, y;
    for (y = 0; y < 256; ++y)
        for (x = 0; x < 256; ++x) {
            double v = 140.0 + 70.0 * sin(x / 17.0) * cos(y / 23.0) + 20.0 * sin((x + 2 * y) / 7.0) +
                       (double)(rnd() % 1000u) / 1000.0 * 6.0 - 3.0;
            if (v < 8) v = 8;
            if (v > 255) v = 255;
            img[y * 256 + x] = with_zeros && rnd() % 100u < 40u ? 0.0f : (float)v;
        }
}

static void test_encoder_vs_baseline(void)
{
    float *img = malloc(256 * 256 * sizeof(float));
    uint8_t *blk = malloc(64 * 64 * 8), *blk2 = malloc(64 * 64 * 8);
    int z, level;
    TEST_BEGIN("bc4: encoder error against the min/max baseline (synthetic 256x256)");
    for (z = 0; z < 2; ++z) {
        double rmse[4], ms[4];
        long zkept = 0, ztot = 0;
        size_t b;
        synth(img, z);
        for (level = -1; level <= RAD_BC4_LEVEL_MAX; ++level) {
            double se = 0, t0 = now_ms();
            int bx, by, t;
            if (level >= 0) rad__bc4_encode_image(&g_serial, img, 256, 256, level, blk);
            for (by = 0; by < 64; ++by)
                for (bx = 0; bx < 64; ++bx) {
                    float v[16], out[16];
                    uint8_t *bk = blk + 8 * (by * 64 + bx);
                    for (t = 0; t < 16; ++t) v[t] = img[(4 * by + t / 4) * 256 + 4 * bx + t % 4];
                    if (level < 0) rad__bc4_encode_block_baseline(v, bk);
                    rad__bc4_decode_block(bk, out);
                    for (t = 0; t < 16; ++t) {
                        se += (out[t] - (double)v[t]) * (out[t] - (double)v[t]);
                        if (level == 1 && v[t] == 0.0f) {
                            ztot++;
                            zkept += out[t] == 0.0f;
                        }
                    }
                }
            ms[level + 1] = now_ms() - t0;
            rmse[level + 1] = sqrt(se / 65536.0);
        }
        printf("  %s: RMSE (8-bit levels) baseline %.3f, level 0 %.3f, level 1 %.3f, level 2 %.3f; "
               "encode ms %.1f / %.1f / %.1f",
               z ? "40% zeros" : "no zeros", rmse[0], rmse[1], rmse[2], rmse[3], ms[1], ms[2], ms[3]);
        if (z) printf("; zeros kept %ld/%ld", zkept, ztot);
        printf("\n");
        CHECK(rmse[3] <= rmse[2] + 1e-9 && rmse[2] <= rmse[1] + 1e-9 && rmse[1] <= rmse[0] + 1e-9,
              "levels not monotone");
        CHECK(rmse[2] < 0.9 * rmse[0], "level 1 %.3f vs baseline %.3f", rmse[2], rmse[0]);
        if (z) CHECK(zkept == ztot, "zeros kept %ld of %ld", zkept, ztot);
        /* deterministic, whatever the threads do */
        rad__bc4_encode_image(&g_serial, img, 256, 256, RAD_BC4_LEVEL_DEFAULT, blk);
        rad__bc4_encode_image(&g_hooks, img, 256, 256, RAD_BC4_LEVEL_DEFAULT, blk2);
        for (b = 0; b < 64 * 64 * 8 && blk[b] == blk2[b]; ++b) {}
        CHECK(b == 64 * 64 * 8, "threaded encode differs at byte %lu", (unsigned long)b);
    }
    CHECK_RESULT(rad__bc4_encode_image(NULL, img, 6, 8, 0, blk), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc4_encode_image(NULL, img, 8, 8, 3, blk), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc4_encode_image(NULL, NULL, 8, 8, 0, blk), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc4_encode_image(NULL, NULL, 0, 0, 0, NULL), RAD_OK);
    free(img);
    free(blk);
    free(blk2);
    TEST_END();
}

/* ------------------------------------------------------------ luma on a synthetic matrix */
static void test_luma_synthetic(void)
{
    const uint32_t n = 37; /* not a multiple of 4: padded blocks */
    float *S[3], *D[3], x[3 * 37], y[3 * 37], rho[3 * 37], t;
    double yr[3 * 37], yd[3 * 37];
    rad__luma_desc ld;
    rad__luma lm;
    rad__luma_cpu *lc = NULL;
    uint32_t i, j, perm[37];
    int c, tile;
    size_t k;
    TEST_BEGIN("luma: one-bounce S = F diag(rho) is exactly separable; decode, reference and fast agree");
    for (c = 0; c < 3; ++c) {
        S[c] = calloc((size_t)n * n, sizeof(float));
        D[c] = calloc((size_t)n * n, sizeof(float));
    }
    for (j = 0; j < n; ++j)
        for (c = 0; c < 3; ++c) rho[3 * j + c] = 0.1f + 0.8f * (float)(rnd() % 1000u) / 1000.0f;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            /* F with exact zeros (i == j and a band of invisible pairs) and 3 decades of range */
            float f = (i == j || (i + 2 * j) % 7 == 0) ? 0.0f : (float)exp(-6.9 * (rnd() % 1000u) / 1000.0) * 0.05f;
            for (c = 0; c < 3; ++c) S[c][(size_t)i * n + j] = f * rho[3 * j + c];
        }
    for (k = 0; k < 3 * n; ++k) x[k] = 0.5f + (float)(rnd() % 1000u) / 1000.0f;
    CHECK_RESULT(rad__luma_outlier_threshold(NULL, n, (const float *const *)S, RAD_OUTLIERS_ENTRIES, 0.01f, &t), RAD_OK);
    for (i = 0; i < n; ++i) perm[i] = (i * 11u) % n; /* a fixed permutation (11 coprime to 37) */
    for (tile = 0; tile <= 8; tile += 8) {
        memset(&ld, 0, sizeof ld);
        ld.n = n;
        for (c = 0; c < 3; ++c) ld.S[c] = S[c];
        ld.outlier_threshold = t;
        ld.chroma = RAD_LUMA_CHROMA_COLSUM;
        ld.level = RAD_BC4_LEVEL_DEFAULT;
        ld.encode_float = 1;
        ld.chroma_tile = (uint32_t)tile;
        ld.perm = tile ? NULL : perm;
        ld.reorder = RAD_REORDER_NONE;
        CHECK_RESULT(rad__luma_build(NULL, &ld, &lm), RAD_OK);
        if (!lm.blocks) continue;
        CHECK(lm.model_rel_rmse < 1e-6, "tile %d: model error %.3g on a separable matrix", tile, lm.model_rel_rmse);
        /* random (unsmooth) entries: BC4 blocks see a wide spread, so only sanity here */
        CHECK(lm.outlier_count > 0 && lm.s_rel_rmse < 0.5, "tile %d: %lu outliers, S rel RMSE %.3g", tile,
              (unsigned long)lm.outlier_count, lm.s_rel_rmse);
        CHECK_RESULT(rad__luma_decode(&lm, D), RAD_OK);
        for (k = 0; k < (size_t)n * n; ++k) {
            int zero = S[0][k] == 0.0f && S[1][k] == 0.0f && S[2][k] == 0.0f;
            for (c = 0; c < 3; ++c)
                if (zero) CHECK(D[c][k] == 0.0f, "entry %lu: exact zero decoded as %g", (unsigned long)k, D[c][k]);
        }
        for (k = 0; k < lm.outlier_count; ++k)
            for (c = 0; c < 3; ++c)
                D[c][(size_t)lm.outliers[k].row * n + lm.outliers[k].col] += lm.outliers[k].rgb[c];
        for (i = 0; i < n; ++i)
            for (c = 0; c < 3; ++c) {
                double acc = 0;
                for (j = 0; j < n; ++j) acc += (double)D[c][(size_t)i * n + j] * x[3 * j + c];
                yd[3 * i + c] = acc;
            }
        CHECK_RESULT(rad__luma_multiply_reference(&lm, x, yr), RAD_OK);
        CHECK(rel_rms(yd, yr, 3 * n) < 1e-6, "tile %d: decode vs reference %.3g", tile, rel_rms(yd, yr, 3 * n));
        CHECK_RESULT(rad__luma_cpu_create(&g_hooks, &lm, &lc), RAD_OK);
        if (lc) {
            double yf[3 * 37];
            CHECK_RESULT(rad__luma_cpu_multiply(lc, x, y), RAD_OK);
            for (k = 0; k < 3 * n; ++k) yf[k] = y[k];
            CHECK(rel_rms(yf, yr, 3 * n) < 1e-6, "tile %d: fast vs reference %.3g", tile, rel_rms(yf, yr, 3 * n));
            rad__luma_cpu_destroy(lc);
            lc = NULL;
        }
        rad__luma_free(NULL, &lm);
    }
    /* argument errors */
    memset(&ld, 0, sizeof ld);
    ld.n = n;
    for (c = 0; c < 3; ++c) ld.S[c] = S[c];
    ld.outlier_threshold = t;
    ld.perm = perm;
    ld.chroma_tile = 6;
    CHECK_RESULT(rad__luma_build(NULL, &ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
    ld.chroma_tile = 0;
    ld.chroma = 7;
    CHECK_RESULT(rad__luma_build(NULL, &ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
    ld.chroma = 0;
    perm[0] = perm[1];
    CHECK_RESULT(rad__luma_build(NULL, &ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
    ld.perm = NULL;
    S[1][5] = -1.0f;
    CHECK_RESULT(rad__luma_build(NULL, &ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
    S[1][5] = (float)HUGE_VAL;
    CHECK_RESULT(rad__luma_build(NULL, &ld, &lm), RAD_ERROR_NONFINITE);
    CHECK(lm.blocks == NULL && lm.perm == NULL, "failed build leaves the output empty");
    for (c = 0; c < 3; ++c) {
        free(S[c]);
        free(D[c]);
    }
    TEST_END();
}

/* ------------------------------------------------------------ Cornell box: BC1 vs BC4 luma */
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

typedef struct row_result {
    const char *name;
    double bytes_el, log_rmse, rgb_log_rmse, model, s_rel, relit, relit_pt, ms, ms1;
} row_result;

/* Per-channel log error of decoded dense planes against S in one common scaling (the BC1
 * bake's log_ref, shift, zero level 8): the same yardstick for both formats. */
static double rgb_log_rmse(uint32_t n, float *const S[3], float *const D[3], const float ref[3], float shift,
                           float t)
{
    size_t e, nn = (size_t)n * n, cnt = 0;
    double se = 0;
    int c;
    for (e = 0; e < nn; ++e) {
        float mx = S[0][e];
        if (S[1][e] > mx) mx = S[1][e];
        if (S[2][e] > mx) mx = S[2][e];
        if (mx > t) continue;
        for (c = 0; c < 3; ++c) {
            double a = rad_log_encode(S[c][e], ref[c], shift, 8), b = rad_log_encode(D[c][e], ref[c], shift, 8);
            se += (a - b) * (a - b);
            cnt++;
        }
    }
    return cnt ? sqrt(se / cnt) : 0;
}

static double time_bc1(const rad_bake *b, const rad_hooks *hooks, const float *x, float *y, int reps)
{
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix m;
    double best = 1e30;
    int r;
    memset(&dv, 0, sizeof dv);
    dv.backend = RAD_BACKEND_CPU;
    dv.hooks = *hooks;
    if (rad_device_create(&dv, &dev) || rad_bake_get_matrix(b, RAD_MATRIX_BC1, &m) ||
        rad_device_upload_matrix(dev, &m)) {
        rad_device_destroy(dev);
        return -1;
    }
    for (r = 0; r < reps; ++r) {
        double t0 = now_ms();
        rad_device_relight(dev, x, 3 * (size_t)m.n, y, 3 * (size_t)m.n);
        t0 = now_ms() - t0;
        if (t0 < best) best = t0;
    }
    rad_device_destroy(dev);
    return best;
}

static double time_luma(const rad__luma *lm, const rad_hooks *hooks, const float *x, float *y, int reps)
{
    rad__luma_cpu *lc = NULL;
    double best = 1e30;
    int r;
    if (rad__luma_cpu_create(hooks, lm, &lc)) return -1;
    for (r = 0; r < reps; ++r) {
        double t0 = now_ms();
        rad__luma_cpu_multiply(lc, x, y);
        t0 = now_ms() - t0;
        if (t0 < best) best = t0;
    }
    rad__luma_cpu_destroy(lc);
    return best;
}

static void print_row(const row_result *r)
{
    printf("  | %-34s | %.4f | %6.3f | %6.3f | %.2e | %.3e | %.3e | %.3e | %6.2f | %6.2f |\n", r->name, r->bytes_el,
           r->log_rmse, r->rgb_log_rmse, r->model, r->s_rel, r->relit, r->relit_pt, r->ms, r->ms1);
}

static void test_cornell(void)
{
    rad_cli_scene cs;
    char err[256];
    rad_bake *fb = NULL, *cb = NULL;
    rad_bake_info fi, ci;
    rad_direct_desc dd;
    rad_compress_desc cd;
    rad_scene_info si;
    rad_light pl;
    rad_matrix mf, mb;
    uint32_t n, i, q;
    size_t nn, k;
    float *direct, *dpt, *yv, *planes[3], t;
    double *yref, *yref_pt, *tmp, *yl;
    row_result rows[12];
    int nrows = 0, c;
    const uint32_t *bc1_perm = NULL;
    uint32_t *perm_copy = NULL;
    size_t bc1_outliers = 0;
    float bc1_ref[3], bc1_shift = 8.0f;
    const int reps = 30;

    if (rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err)) {
        TEST_BEGIN("bc4: cornell loads");
        CHECK(0, "%s", err);
        TEST_END();
        return;
    }
    fb = bake(cs.scene, 1500);
    if (!fb) {
        TEST_BEGIN("bc4: cornell bake");
        CHECK(0, "bake failed");
        TEST_END();
        rad_cli_scene_free(&cs);
        return;
    }
    rad_bake_get_info(fb, &fi);
    n = fi.patch_count;
    nn = (size_t)n * n;
    direct = calloc((size_t)n * 3, sizeof(float));
    dpt = calloc((size_t)n * 3, sizeof(float));
    yv = calloc((size_t)n * 3, sizeof(float));
    yref = calloc((size_t)n * 3, sizeof(double));
    yref_pt = calloc((size_t)n * 3, sizeof(double));
    tmp = calloc((size_t)n * 3, sizeof(double));
    yl = calloc((size_t)n * 3, sizeof(double));
    for (c = 0; c < 3; ++c) planes[c] = calloc(nn, sizeof(float));
    /* lights: the scene's emitters; and (harder for the chroma model, not asserted) a point
     * light near the left wall with the emitters off */
    memset(&dd, 0, sizeof dd);
    rad_bake_direct(fb, &dd, direct);
    rad_scene_get_info(rad_bake_scene(fb), &si);
    memset(&pl, 0, sizeof pl);
    pl.type = RAD_LIGHT_POINT;
    for (c = 0; c < 3; ++c) {
        float f = c == 0 ? 0.12f : c == 1 ? 0.55f : 0.5f;
        pl.position[c] = si.bounds_min[c] + f * (si.bounds_max[c] - si.bounds_min[c]);
        pl.intensity[c] = 1.0f;
    }
    dd.lights = &pl;
    dd.light_count = 1;
    dd.skip_emitters = 1;
    rad_bake_direct(fb, &dd, dpt);
    rad_bake_get_matrix(fb, RAD_MATRIX_RGB_F32, &mf);
    rad_matrix_multiply_reference(&mf, direct, yref);
    rad_matrix_multiply_reference(&mf, dpt, yref_pt);

    /* ---- BC1 (default parameters, CHAIN), and at its best encoder level */
    TEST_BEGIN("bc4: cornell, BC1 reference rows");
    for (q = 0; q < 2; ++q) {
        row_result *rr = &rows[nrows];
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.reorder = RAD_REORDER_CHAIN;
        cd.quality = q ? RAD_QUALITY_BEST : RAD_QUALITY_FAST;
        cd.keep_float = 0;
        cd.target_error = -1.0f; /* the fixed 0.5 % setting the BC4 variants are compared at */
        if (rad_bake_compress(fb, &cd, &cb) != RAD_OK) {
            CHECK(0, "BC1 compress quality %u", cd.quality);
            continue;
        }
        rad_bake_get_info(cb, &ci);
        rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &mb);
        memset(rr, 0, sizeof *rr);
        rr->name = q ? "BC1 RGB, level 2 (best)" : "BC1 RGB, level 0 (fast)";
        rr->bytes_el = (double)ci.bytes_matrix / (double)nn;
        rr->log_rmse = ci.log_rmse;
        rr->s_rel = ci.s_rel_rmse;
        rad__compressed_decode(&g_hooks, n, &cb->comp, ci.log_ref, ci.shift, planes);
        for (c = 0; c < 3; ++c) bc1_ref[c] = ci.log_ref[c];
        bc1_shift = ci.shift;
        /* the BC1 bake's outliers define its threshold: dense entries are below the smallest */
        {
            float tmin = 3.4e38f;
            for (k = 0; k < mb.outlier_count; ++k) {
                float mx = mb.outliers[k].rgb[0];
                if (mb.outliers[k].rgb[1] > mx) mx = mb.outliers[k].rgb[1];
                if (mb.outliers[k].rgb[2] > mx) mx = mb.outliers[k].rgb[2];
                if (mx < tmin) tmin = mx;
            }
            rr->rgb_log_rmse = rgb_log_rmse(n, fb->S, planes, bc1_ref, bc1_shift, nextafterf(tmin, 0.0f));
        }
        rr->model = 0;
        rr->ms = time_bc1(cb, &g_hooks, direct, yv, reps);
        for (i = 0; i < 3 * n; ++i) tmp[i] = yv[i];
        rr->relit = rel_rms(tmp, yref, (size_t)3 * n);
        rr->ms1 = time_bc1(cb, &g_serial, dpt, yv, reps / 3);
        for (i = 0; i < 3 * n; ++i) tmp[i] = yv[i];
        rr->relit_pt = rel_rms(tmp, yref_pt, (size_t)3 * n);
        if (q == 0) {
            perm_copy = malloc((size_t)n * sizeof(uint32_t));
            memcpy(perm_copy, mb.perm, (size_t)n * sizeof(uint32_t));
            bc1_perm = perm_copy;
            bc1_outliers = mb.outlier_count;
        }
        nrows++;
        rad_bake_destroy(cb);
        cb = NULL;
    }
    TEST_END();
    if (!bc1_perm) goto done;

    /* ---- the same outlier rule */
    TEST_BEGIN("bc4: luma outlier threshold reproduces compress.c's");
    CHECK_RESULT(rad__luma_outlier_threshold(&g_hooks, n, (const float *const *)fb->S, RAD_OUTLIERS_DEFAULT, 0, &t),
                 RAD_OK);
    {
        size_t cnt = 0;
        for (k = 0; k < nn; ++k) {
            float mx = fb->S[0][k];
            if (fb->S[1][k] > mx) mx = fb->S[1][k];
            if (fb->S[2][k] > mx) mx = fb->S[2][k];
            cnt += mx > t;
        }
        CHECK(cnt == bc1_outliers, "%lu outliers vs BC1's %lu", (unsigned long)cnt, (unsigned long)bc1_outliers);
    }
    TEST_END();

    /* ---- luma variants */
    {
        /* relit_max, relit_pt_max: the relit errors (emitters; point light) measured on the
         * Cornell box at n = 1526 (5.79e-2, 1.39e-1; 3.18e-2, 3.18e-2; 3.07e-2, 2.66e-2;
         * 3.06e-2, 2.66e-2; 1.17e-2, 1.08e-2; 7.88e-3, 7.58e-3; 4.37e-3, 4.39e-3; 8.27e-3,
         * 8.01e-3 in table order) times 1.5: deterministic but for summation order, so a
         * model or codec change that loses accuracy fails here. */
        struct variant {
            const char *name;
            int chroma, level, efloat, own_perm;
            uint32_t z, tile;
            float outliers; /* 0: BC1's threshold; else RAD_OUTLIERS_ENTRIES fraction */
            double relit_max, relit_pt_max;
        } vars[] = {
            {"BC4 luma, grey (no chroma)", RAD_LUMA_CHROMA_MEAN, 1, 1, 0, 0, 0, 0.0f, 0.087, 0.21},
            {"BC4 luma, col-sum chroma", RAD_LUMA_CHROMA_COLSUM, 1, 1, 0, 0, 0, 0.0f, 0.048, 0.048},
            {"BC4 luma, ALS chroma", RAD_LUMA_CHROMA_ALS, 1, 1, 0, 0, 0, 0.0f, 0.046, 0.040},
            {"BC4 luma, ALS, own CHAIN on L", RAD_LUMA_CHROMA_ALS, 1, 1, 1, 0, 0, 0.0f, 0.046, 0.040},
            {"BC4 luma, ALS + 16x16 tile chroma", RAD_LUMA_CHROMA_ALS, 1, 1, 0, 0, 16, 0.0f, 0.018, 0.016},
            {"BC4 luma, ALS + 8x8 tile chroma", RAD_LUMA_CHROMA_ALS, 1, 1, 0, 0, 8, 0.0f, 0.012, 0.0114},
            {"BC4 luma, ALS + 4x4 tile chroma", RAD_LUMA_CHROMA_ALS, 1, 1, 0, 0, 4, 0.0f, 0.0066, 0.0066},
            {"BC4 luma, ALS + 8x8 tiles, 0.3% outl.", RAD_LUMA_CHROMA_ALS, 1, 1, 0, 0, 8, 0.003f, 0.0124, 0.012},
        };
        size_t v;
        for (v = 0; v < sizeof vars / sizeof vars[0]; ++v) {
            rad__luma_desc ld;
            rad__luma lm;
            row_result *rr = &rows[nrows];
            double t0 = now_ms(), e_ref, e_zero = 0;
            rad_result r;
            char name[64];
            memset(&ld, 0, sizeof ld);
            ld.n = n;
            for (c = 0; c < 3; ++c) ld.S[c] = fb->S[c];
            ld.outlier_threshold = t;
            if (vars[v].outliers > 0)
                CHECK_RESULT(rad__luma_outlier_threshold(&g_hooks, n, (const float *const *)fb->S, RAD_OUTLIERS_ENTRIES,
                                                         vars[v].outliers, &ld.outlier_threshold),
                             RAD_OK);
            ld.chroma = vars[v].chroma;
            ld.level = vars[v].level;
            ld.encode_float = vars[v].efloat;
            ld.zero_level = vars[v].z;
            ld.chroma_tile = vars[v].tile;
            ld.perm = vars[v].own_perm ? NULL : bc1_perm;
            ld.reorder = RAD_REORDER_CHAIN;
            ld.pos = fb->patches.pos;
            ld.axis = fb->patches.axis;
            snprintf(name, sizeof name, "bc4: cornell, %s", vars[v].name);
            TEST_BEGIN(name);
            r = rad__luma_build(&g_hooks, &ld, &lm);
            CHECK_RESULT(r, RAD_OK);
            if (r) {
                TEST_END();
                continue;
            }
            t0 = now_ms() - t0;
            memset(rr, 0, sizeof *rr);
            rr->name = vars[v].name;
            rr->bytes_el = (double)lm.bytes / (double)nn;
            rr->log_rmse = lm.log_rmse;
            rr->model = lm.model_rel_rmse;
            rr->s_rel = lm.s_rel_rmse;
            if (vars[v].outliers == 0)
                CHECK(lm.outlier_count == bc1_outliers, "outliers %lu vs %lu", (unsigned long)lm.outlier_count,
                      (unsigned long)bc1_outliers);
            CHECK(rad__isfinite(lm.s_rel_rmse) && rad__isfinite(lm.log_rmse) && rad__isfinite(lm.model_rel_rmse),
                  "non-finite measures");
            CHECK_RESULT(rad__luma_decode(&lm, planes), RAD_OK);
            /* planes hold the dense part only: measure over the entries dense in both storages */
            rr->rgb_log_rmse = rgb_log_rmse(n, fb->S, planes, bc1_ref, bc1_shift, ld.outlier_threshold < t ? ld.outlier_threshold : t);
            /* zeros: every outlier position (and only-zero entry) decodes to exactly 0 */
            for (k = 0; k < lm.outlier_count; ++k)
                for (c = 0; c < 3; ++c)
                    e_zero += fabs(planes[c][(size_t)lm.outliers[k].row * n + lm.outliers[k].col]);
            CHECK(e_zero == 0.0, "outlier positions decode to %g, not 0", e_zero);
            /* fast multiply vs its own reference */
            rr->ms = time_luma(&lm, &g_hooks, direct, yv, reps);
            CHECK(rr->ms >= 0, "fast multiply create");
            CHECK_RESULT(rad__luma_multiply_reference(&lm, direct, yl), RAD_OK);
            for (i = 0; i < 3 * n; ++i) tmp[i] = yv[i];
            e_ref = rel_rms(tmp, yl, (size_t)3 * n);
            CHECK(e_ref < 1e-5, "fast vs reference %.3g", e_ref);
            rr->relit = rel_rms(tmp, yref, (size_t)3 * n);
            CHECK(rad__isfinite(rr->relit) && rr->relit <= vars[v].relit_max, "relit error %.3g > %.3g", rr->relit,
                  vars[v].relit_max);
            rr->ms1 = time_luma(&lm, &g_serial, dpt, yv, reps / 3);
            for (i = 0; i < 3 * n; ++i) tmp[i] = yv[i];
            rr->relit_pt = rel_rms(tmp, yref_pt, (size_t)3 * n);
            CHECK(rad__isfinite(rr->relit_pt) && rr->relit_pt <= vars[v].relit_pt_max, "relit error (point light) %.3g > %.3g",
                  rr->relit_pt, vars[v].relit_pt_max);
            printf("  %s: build %.0f ms, log RMSE vs unrounded log L %.3f, fast vs reference multiply %.2e",
                   vars[v].name, t0, lm.log_rmse_float, e_ref);
            if (lm.tile)
                printf(", %ux%u tiles, ln(R/G) in [%.2f, %.2f], ln(B/G) in [%.2f, %.2f]", lm.tiles, lm.tiles,
                       lm.tile_range[0], lm.tile_range[1], lm.tile_range[2], lm.tile_range[3]);
            printf("\n");
            nrows++;
            rad__luma_free(&g_hooks, &lm);
            TEST_END();
        }
    }

    printf("  Cornell box, n = %u patches (%lu outliers), %d threads; errors vs float S; ms = best of %d\n", n,
           (unsigned long)bc1_outliers, g_threads, reps);
    printf("  | %-34s | B/el   | logRMSE| RGBlog | model    | S relRMSE | relit emit| relit pt  | ms mt  | ms 1t  |\n",
           "format");
    for (c = 0; c < nrows; ++c) print_row(&rows[c]);
    printf("  (logRMSE: codec error in 8-bit log levels of what the blocks hold, RGB for BC1, L for BC4;\n"
           "   RGBlog: per-channel log-level error of the decoded S vs S, BC1's scaling, z = 8, both formats;\n"
           "   model: the luma model alone with float L; relit pt: point light, emitters off; 1t = one thread)\n");

done:
    free(perm_copy);
    free(direct);
    free(dpt);
    free(yv);
    free(yref);
    free(yref_pt);
    free(tmp);
    free(yl);
    for (c = 0; c < 3; ++c) free(planes[c]);
    rad_bake_destroy(fb);
    rad_cli_scene_free(&cs);
}

int main(void)
{
    memset(&g_hooks, 0, sizeof g_hooks);
    memset(&g_serial, 0, sizeof g_serial);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    test_decoder();
    test_encoder_round_trips();
    test_encoder_vs_baseline();
    test_luma_synthetic();
    test_cornell();
    return TEST_EXIT();
}
