/* test_bc1.c - the BC1 codec: spec decoder on hand-made blocks, hardware variants against
 * their documented bounds over every endpoint pair, exact zeros, single-colour optimality,
 * encoder levels against the baseline and stb_dxt on matrix-like and smooth images. */
#include "bc1.h"
#include "test.h"

#include <time.h>

#ifdef RAD_HAVE_STB
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#endif
#define STB_DXT_IMPLEMENTATION
#include <stb/stb_dxt.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
#endif

static const char *const decoder_names[RAD_BC1_DECODER_COUNT] = {"exact", "truncate", "llvmpipe",
                                                                  "nvidia", "amd", "intel"};

/* ------------------------------------------------------------------ helpers */

static uint32_t rng_state = 12345u;
static uint32_t rng(void)
{
    /* xorshift32: deterministic across platforms */
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return rng_state;
}
static double rngf(void) { return (double)(rng() >> 8) / 16777216.0; }

static int ex5(int q) { return (q << 3) | (q >> 2); }
static int ex6(int q) { return (q << 2) | (q >> 4); }
static int exq(int q, int ch) { return ch == 1 ? ex6(q) : ex5(q); }

static void make_block(unsigned c0, unsigned c1, uint32_t sel, uint8_t b[8])
{
    b[0] = (uint8_t)(c0 & 255u);
    b[1] = (uint8_t)(c0 >> 8);
    b[2] = (uint8_t)(c1 & 255u);
    b[3] = (uint8_t)(c1 >> 8);
    b[4] = (uint8_t)(sel & 255u);
    b[5] = (uint8_t)((sel >> 8) & 255u);
    b[6] = (uint8_t)((sel >> 16) & 255u);
    b[7] = (uint8_t)(sel >> 24);
}

static unsigned rgb565(int r, int g, int b) { return (unsigned)((r << 11) | (g << 5) | b); }

/* checks every texel of a decoded block against the expected palette entry per selector */
static int block_matches(const uint8_t b[8], int decoder, const float pal[12])
{
    float out[48];
    uint32_t sel = (uint32_t)b[4] | ((uint32_t)b[5] << 8) | ((uint32_t)b[6] << 16) |
                   ((uint32_t)b[7] << 24);
    int t, c, ok = 1;
    rad__bc1_decode_block(b, decoder, out);
    for (t = 0; t < 16; t++) {
        int s = (int)((sel >> (2 * t)) & 3u);
        for (c = 0; c < 3; c++)
            if (fabs(out[3 * t + c] - pal[3 * s + c]) > 1e-5) ok = 0;
    }
    return ok;
}

/* zero texels of the input decode to exactly 0 under every decoder; returns the count kept */
static int zeros_kept(const uint8_t b[8], const uint8_t rgb[48], int *zeros, int decoder)
{
    float out[48];
    int t, kept = 0;
    rad__bc1_decode_block(b, decoder, out);
    for (t = 0; t < 16; t++) {
        if (rgb[3 * t] | rgb[3 * t + 1] | rgb[3 * t + 2]) continue;
        (*zeros)++;
        if (out[3 * t] == 0.0f && out[3 * t + 1] == 0.0f && out[3 * t + 2] == 0.0f) kept++;
    }
    return kept;
}

static int zeros_exact_all_decoders(const uint8_t b[8], const uint8_t rgb[48])
{
    int d, ok = 1;
    for (d = 0; d < RAD_BC1_DECODER_COUNT; d++) {
        int z = 0, k = zeros_kept(b, rgb, &z, d);
        if (k != z) ok = 0;
    }
    return ok;
}

/* ------------------------------------------------------------------ decoder, hand-made blocks */

static void test_decode_exact(void)
{
    uint8_t b[8];
    float pal[12], out[48];
    uint32_t word;
    int t, c;
    TEST_BEGIN("bc1_decode_exact_handmade");

    /* 4-colour: red > blue, selectors 0,1,2,3 repeating */
    make_block(0xF800u, 0x001Fu, 0xE4E4E4E4u, b);
    word = rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pal);
    CHECK(word == 0xE4E4E4E4u, "selector word %08x", (unsigned)word);
    {
        const float want[12] = {255, 0, 0, 0, 0, 255, 170, 0, 85, 85, 0, 170};
        for (c = 0; c < 12; c++) CHECK_NEAR(pal[c], want[c], 1e-5);
        rad__bc1_decode_block(b, RAD_BC1_DECODE_EXACT, out);
        for (t = 0; t < 16; t++)
            for (c = 0; c < 3; c++) CHECK_NEAR(out[3 * t + c], want[3 * (t & 3) + c], 1e-5);
    }
    /* 3-colour: blue < red as uint16 -> midpoint and black */
    make_block(0x001Fu, 0xF800u, 0xE4E4E4E4u, b);
    rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pal);
    {
        const float want[12] = {0, 0, 255, 255, 0, 0, 127.5f, 0, 127.5f, 0, 0, 0};
        for (c = 0; c < 12; c++) CHECK_NEAR(pal[c], want[c], 1e-5);
        CHECK(block_matches(b, RAD_BC1_DECODE_EXACT, want), "3-colour texels");
    }
    /* equal endpoints: 3-colour mode; selector 2 = the colour, selector 3 = black */
    make_block(rgb565(15, 31, 15), rgb565(15, 31, 15), 0xFFAA5500u, b);
    rad__bc1_decode_block(b, RAD_BC1_DECODE_EXACT, out);
    for (t = 0; t < 16; t++) {
        float want = t < 12 ? 1.0f : 0.0f;
        CHECK_NEAR(out[3 * t], 123 * want, 1e-5);
        CHECK_NEAR(out[3 * t + 1], 125 * want, 1e-5);
        CHECK_NEAR(out[3 * t + 2], 123 * want, 1e-5);
    }
    /* all zero bytes, and zero endpoints with any selectors */
    memset(b, 0, 8);
    rad__bc1_decode_block(b, RAD_BC1_DECODE_EXACT, out);
    for (t = 0; t < 48; t++) CHECK(out[t] == 0.0f, "zero block texel %d", t);
    make_block(0, 0, 0x1B6C93E4u, b);
    for (c = 0; c < RAD_BC1_DECODER_COUNT; c++) {
        rad__bc1_decode_block(b, c, out);
        for (t = 0; t < 48; t++) CHECK(out[t] == 0.0f, "zero endpoints, %s", decoder_names[c]);
    }
    /* max/min endpoints: 4-colour 255, 0, 170, 85 in every channel */
    make_block(0xFFFFu, 0x0000u, 0x1B1B1B1Bu, b);
    rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pal);
    for (c = 0; c < 3; c++) {
        CHECK_NEAR(pal[c], 255, 0);
        CHECK_NEAR(pal[3 + c], 0, 0);
        CHECK_NEAR(pal[6 + c], 170, 1e-5);
        CHECK_NEAR(pal[9 + c], 85, 1e-5);
    }
    /* swapped: 0x0000 < 0xFFFF -> 3-colour, midpoint 127.5 */
    make_block(0x0000u, 0xFFFFu, 0, b);
    rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pal);
    for (c = 0; c < 3; c++) CHECK_NEAR(pal[6 + c], 127.5, 1e-5);
    /* expansion is bit replication: r5 = 3 -> 24, r5 = 24 -> 198, g6 = 10 -> 40, g6 = 49 -> 199 */
    make_block(rgb565(3, 10, 24), rgb565(24, 49, 3), 0, b);
    rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pal);
    CHECK_NEAR(pal[0], 24, 0);
    CHECK_NEAR(pal[1], 40, 0);
    CHECK_NEAR(pal[2], 198, 0);
    CHECK_NEAR(pal[3], 198, 0);
    CHECK_NEAR(pal[4], 199, 0);
    CHECK_NEAR(pal[5], 24, 0);
    /* fractions: r 1 -> 8 against 0: 16/3, 8/3 (exact) vs 5, 2 (truncating) */
    make_block(rgb565(1, 0, 0), 0, 0, b);
    rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pal);
    CHECK_NEAR(pal[6], 16.0 / 3.0, 1e-5);
    CHECK_NEAR(pal[9], 8.0 / 3.0, 1e-5);
    rad__bc1_palette(b, RAD_BC1_DECODE_TRUNCATE, pal);
    CHECK_NEAR(pal[6], 5, 0);
    CHECK_NEAR(pal[9], 2, 0);
    /* unknown decoder ids decode as exact */
    make_block(0xF800u, 0x001Fu, 0, b);
    rad__bc1_palette(b, 99, pal);
    CHECK_NEAR(pal[6], 170, 1e-5);
    TEST_END();
}

/* ------------------------------------------------------------------ hardware variants */

static void test_decoder_bounds(void)
{
    /* documented max |hw - truncating| in 8-bit levels (notes) */
    static const int bound[RAD_BC1_DECODER_COUNT] = {1, 0, 1, 6, 2, 1};
    int d;
    TEST_BEGIN("bc1_decoder_variants_bounds");
    for (d = 1; d < RAD_BC1_DECODER_COUNT; d++) {
        double maxtr = 0.0, maxex = 0.0, maxtol = 0.0;
        long pairs = 0;
        int ch, zero_bad = 0;
        for (ch = 0; ch < 3; ch++) {
            int qm = ch == 1 ? 63 : 31, qa, qb, mode;
            for (qa = 0; qa <= qm; qa++)
                for (qb = 0; qb <= qm; qb++)
                    for (mode = 0; mode < 2; mode++) {
                        /* other channels force the mode where they can: 4-colour wants
                         * colour0 > colour1. Pairs that cannot have the mode are covered by
                         * the swapped pair (entries 2 and 3 mirror). */
                        int q0[3], q1[3], k, c;
                        unsigned c0, c1;
                        uint8_t b[8];
                        float ph[12], pe[12], pt[12];
                        for (c = 0; c < 3; c++) {
                            int m = c == 1 ? 63 : 31;
                            q0[c] = mode == 0 ? m : 0;
                            q1[c] = mode == 0 ? 0 : m;
                        }
                        q0[ch] = qa;
                        q1[ch] = qb;
                        c0 = rgb565(q0[0], q0[1], q0[2]);
                        c1 = rgb565(q1[0], q1[1], q1[2]);
                        if ((c0 > c1) != (mode == 0)) continue;
                        make_block(c0, c1, 0, b);
                        rad__bc1_palette(b, d, ph);
                        rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pe);
                        rad__bc1_palette(b, RAD_BC1_DECODE_TRUNCATE, pt);
                        pairs++;
                        for (k = 0; k < 4; k++) {
                            double h = ph[3 * k + ch], x = pe[3 * k + ch], tr = pt[3 * k + ch];
                            double tol = 1.0 + 0.03 * fabs((double)exq(qa, ch) - exq(qb, ch));
                            if (k < 2 || (mode == 1 && k == 3)) {
                                /* endpoints and black: identical everywhere */
                                CHECK(h == x, "%s: exact entry %d differs", decoder_names[d], k);
                                continue;
                            }
                            if (fabs(h - tr) > maxtr) maxtr = fabs(h - tr);
                            if (fabs(h - x) > maxex) maxex = fabs(h - x);
                            if (fabs(h - x) / tol > maxtol) maxtol = fabs(h - x) / tol;
                            CHECK(fabs(h - x) < tol, "%s ch %d q %d %d entry %d: %g vs %g",
                                  decoder_names[d], ch, qa, qb, k, h, x);
                            if ((h == 0.0) != (x == 0.0)) zero_bad++;
                        }
                    }
        }
        CHECK(maxtr <= bound[d], "%s: max |hw - truncate| = %g > %d", decoder_names[d], maxtr,
              bound[d]);
        CHECK(zero_bad == 0, "%s: %d entries zero in one decoder only", decoder_names[d],
              zero_bad);
        printf("  %-8s channel pairs %ld: max |hw-trunc| %.0f (bound %d), max |hw-exact| %.3f, "
               "of D3D tolerance %.2f, zero iff exact zero: %s\n",
               decoder_names[d], pairs, maxtr, bound[d], maxex, maxtol, zero_bad ? "NO" : "yes");
    }
    /* whole random blocks: decode == palette lookup, zero iff exact zero */
    {
        int i, bad = 0, zbad = 0;
        for (i = 0; i < 100000; i++) {
            uint8_t b[8];
            float pe[12], oute[48];
            int k;
            for (k = 0; k < 8; k++) b[k] = (uint8_t)(rng() >> 24);
            if (i % 4 == 0) { b[0] = b[2]; b[1] = b[3]; } /* equal endpoints */
            rad__bc1_palette(b, RAD_BC1_DECODE_EXACT, pe);
            rad__bc1_decode_block(b, RAD_BC1_DECODE_EXACT, oute);
            for (d = 0; d < RAD_BC1_DECODER_COUNT; d++) {
                float ph[12], outh[48];
                rad__bc1_palette(b, d, ph);
                if (!block_matches(b, d, ph)) bad++;
                rad__bc1_decode_block(b, d, outh);
                for (k = 0; k < 48; k++)
                    if ((outh[k] == 0.0f) != (oute[k] == 0.0f)) zbad++;
            }
        }
        CHECK(bad == 0, "%d blocks decode differently from their palette", bad);
        CHECK(zbad == 0, "%d texel values zero in one decoder only", zbad);
    }
    TEST_END();
}

/* ------------------------------------------------------------------ single colour */

static double best_single(int v, int ch, int half)
{
    int qm = ch == 1 ? 63 : 31, a, b;
    double best = 1e30;
    for (a = 0; a <= qm; a++)
        for (b = 0; b <= qm; b++) {
            double x = half ? (exq(a, ch) + exq(b, ch)) / 2.0 : (2.0 * exq(a, ch) + exq(b, ch)) / 3.0;
            double e = (x - v) * (x - v);
            if (e < best) best = e;
        }
    return best;
}

static void test_single_colour(void)
{
    static double opt[2][3][256];
    int v, ch, h, i, level;
    int bad = 0;
    double worst = 0.0;
    TEST_BEGIN("bc1_single_colour_optimal");
    for (h = 0; h < 2; h++)
        for (ch = 0; ch < 3; ch++)
            for (v = 0; v < 256; v++) opt[h][ch][v] = best_single(v, ch, h);
    for (i = 0; i < 256 + 3000; i++) {
        uint8_t rgb[48], blk[8], col[3];
        int nzero = 0, t;
        double want, got, e4 = 0.0, e3 = 0.0;
        if (i < 256) {
            col[0] = col[1] = col[2] = (uint8_t)i;
        } else {
            col[0] = (uint8_t)(rng() >> 24);
            col[1] = (uint8_t)(rng() >> 24);
            col[2] = (uint8_t)(rng() >> 24);
            if ((col[0] | col[1] | col[2]) == 0) col[0] = 1;
            nzero = i % 3 == 0 ? (int)(rng() % 15) : 0; /* scattered zeros besides the colour */
        }
        for (t = 0; t < 16; t++) memcpy(rgb + 3 * t, col, 3);
        for (t = 0; t < nzero; t++) memset(rgb + 3 * (int)(rng() % 16), 0, 3);
        for (ch = 0; ch < 3; ch++) {
            e4 += opt[0][ch][col[ch]];
            e3 += opt[1][ch][col[ch]];
        }
        {
            int nz = 0;
            for (t = 0; t < 16; t++) nz += (rgb[3 * t] | rgb[3 * t + 1] | rgb[3 * t + 2]) != 0;
            want = (nz == 16 ? (e4 < e3 ? e4 : e3) : e3) * nz;
            if (nz == 0) want = 0;
        }
        for (level = 0; level <= RAD_BC1_LEVEL_MAX; level++) {
            rad__bc1_encode_block(rgb, level, blk);
            got = rad__bc1_block_sse(blk, RAD_BC1_DECODE_EXACT, rgb);
            if (fabs(got - want) > 1e-3) bad++;
            if (got - want > worst) worst = got - want;
            if (!zeros_exact_all_decoders(blk, rgb)) bad++;
        }
    }
    CHECK(bad == 0, "%d single-colour encodes off the brute-force optimum (worst excess %g)",
          bad, worst);
    TEST_END();
}

/* ------------------------------------------------------------------ encoder on blocks */

static double sse_exact(const uint8_t blk[8], const uint8_t rgb[48])
{
    return rad__bc1_block_sse(blk, RAD_BC1_DECODE_EXACT, rgb);
}

static int has_zero_texel(const uint8_t rgb[48])
{
    int t;
    for (t = 0; t < 16; t++)
        if ((rgb[3 * t] | rgb[3 * t + 1] | rgb[3 * t + 2]) == 0) return 1;
    return 0;
}

/* kind 0: uniform random, 1: smooth gradient, 2: gradient with scattered zeros,
 * 3: near-constant (endpoints collapse when rounded), 4: two colours + zeros */
static void gen_block(int kind, uint8_t rgb[48])
{
    int t, c;
    if (kind == 0) {
        for (t = 0; t < 48; t++) rgb[t] = (uint8_t)(rng() >> 24);
        return;
    }
    if (kind == 3) {
        int base[3];
        for (c = 0; c < 3; c++) base[c] = 8 + (int)(rng() % 240);
        for (t = 0; t < 16; t++)
            for (c = 0; c < 3; c++) rgb[3 * t + c] = (uint8_t)(base[c] + (int)(rng() % 3));
        return;
    }
    if (kind == 4) {
        uint8_t col[2][3];
        for (c = 0; c < 3; c++) {
            int qm = c == 1 ? 64 : 32;
            col[0][c] = (uint8_t)exq((int)(rng() % qm), c);
            col[1][c] = (uint8_t)exq((int)(rng() % qm), c);
        }
        col[0][0] = (uint8_t)exq(1 + (int)(rng() % 31), 0); /* never (0,0,0) */
        col[1][0] = (uint8_t)exq(1 + (int)(rng() % 31), 0);
        for (t = 0; t < 16; t++) {
            int k = (int)(rng() % 3);
            for (c = 0; c < 3; c++) rgb[3 * t + c] = k == 2 ? 0 : col[k][c];
        }
        return;
    }
    {
        double o[3], gx[3], gy[3];
        for (c = 0; c < 3; c++) {
            o[c] = 20 + 215 * rngf();
            gx[c] = (rngf() - 0.5) * 40;
            gy[c] = (rngf() - 0.5) * 40;
        }
        for (t = 0; t < 16; t++)
            for (c = 0; c < 3; c++) {
                double v = o[c] + gx[c] * ((t & 3) - 1.5) + gy[c] * ((t >> 2) - 1.5);
                v += (rngf() - 0.5) * 2.0;
                rgb[3 * t + c] = (uint8_t)(v < 1 ? 1 : v > 255 ? 255 : v + 0.5);
            }
        if (kind == 2) {
            int nz = (int)(rng() % 17);
            for (t = 0; t < nz; t++) memset(rgb + 3 * (int)(rng() % 16), 0, 3);
        }
    }
}

static void test_encode_blocks(void)
{
    static const char *const kinds[5] = {"random", "gradient", "gradient+zeros", "near-constant",
                                         "two colours+zeros"};
    int kind, i, level;
    TEST_BEGIN("bc1_encode_blocks_round_trip");
    for (kind = 0; kind < 5; kind++) {
        double tot[RAD_BC1_LEVEL_MAX + 2] = {0};
        int mono_bad = 0, base_bad = 0, zero_bad = 0, black_bad = 0, exact_bad = 0, count = 3000;
        for (i = 0; i < count; i++) {
            uint8_t rgb[48], blk[8];
            double e[RAD_BC1_LEVEL_MAX + 1], eb;
            gen_block(kind, rgb);
            rad__bc1_encode_block_baseline(rgb, blk);
            eb = sse_exact(blk, rgb);
            tot[RAD_BC1_LEVEL_MAX + 1] += eb;
            for (level = 0; level <= RAD_BC1_LEVEL_MAX; level++) {
                float out[48];
                int t;
                rad__bc1_encode_block(rgb, level, blk);
                e[level] = sse_exact(blk, rgb);
                tot[level] += e[level];
                if (!zeros_exact_all_decoders(blk, rgb)) zero_bad++;
                if (level > 0 && e[level] > e[level - 1] + 1e-6) mono_bad++;
                if (!has_zero_texel(rgb) && e[level] > eb + 1e-6) base_bad++;
                /* no spurious black (the equal-endpoint trap): on smooth kinds, inputs >= 16
                 * everywhere never decode to a black texel (random data may prefer black) */
                rad__bc1_decode_block(blk, RAD_BC1_DECODE_EXACT, out);
                for (t = 0; t < 16 && kind != 0; t++)
                    if (rgb[3 * t] >= 16 && rgb[3 * t + 1] >= 16 && rgb[3 * t + 2] >= 16 &&
                        out[3 * t] == 0 && out[3 * t + 1] == 0 && out[3 * t + 2] == 0)
                        black_bad++;
                if (kind == 4 && e[level] != 0.0) exact_bad++;
            }
        }
        CHECK(zero_bad == 0, "%s: %d encodes lost a zero texel", kinds[kind], zero_bad);
        CHECK(mono_bad == 0, "%s: %d blocks got worse with a higher level", kinds[kind], mono_bad);
        CHECK(base_bad == 0, "%s: %d zero-free blocks worse than the baseline", kinds[kind],
              base_bad);
        CHECK(black_bad == 0, "%s: %d texels decoded to spurious black", kinds[kind], black_bad);
        CHECK(exact_bad == 0, "%s: %d representable blocks not exact", kinds[kind], exact_bad);
        printf("  %-18s RMSE exact: baseline %.3f", kinds[kind],
               sqrt(tot[RAD_BC1_LEVEL_MAX + 1] / (48.0 * count)));
        for (level = 0; level <= RAD_BC1_LEVEL_MAX; level++)
            printf("  L%d %.3f", level, sqrt(tot[level] / (48.0 * count)));
        printf("\n");
    }
    /* extremes: only 0 and 255 texels, and all 255 */
    {
        uint8_t rgb[48], blk[8];
        int t;
        for (t = 0; t < 16; t++) memset(rgb + 3 * t, (t * 7) % 3 ? 255 : 0, 3);
        for (level = 0; level <= RAD_BC1_LEVEL_MAX; level++) {
            rad__bc1_encode_block(rgb, level, blk);
            CHECK(sse_exact(blk, rgb) == 0.0, "0/255 block level %d", level);
            CHECK(zeros_exact_all_decoders(blk, rgb), "0/255 zeros level %d", level);
        }
        memset(rgb, 255, 48);
        rad__bc1_encode_block(rgb, 2, blk);
        CHECK(sse_exact(blk, rgb) == 0.0, "all 255");
        memset(rgb, 0, 48);
        rad__bc1_encode_block(rgb, 2, blk);
        for (t = 0; t < 8; t++) CHECK(blk[t] == 0, "all-zero block byte %d = %d", t, blk[t]);
        /* out-of-range levels are clamped */
        gen_block(1, rgb);
        {
            uint8_t b2[8];
            rad__bc1_encode_block(rgb, 99, blk);
            rad__bc1_encode_block(rgb, RAD_BC1_LEVEL_MAX, b2);
            CHECK(memcmp(blk, b2, 8) == 0, "level clamp high");
            rad__bc1_encode_block(rgb, -5, blk);
            rad__bc1_encode_block(rgb, 0, b2);
            CHECK(memcmp(blk, b2, 8) == 0, "level clamp low");
        }
    }
    TEST_END();
}

/* ------------------------------------------------------------------ images */

#define IMG 256

/* (a) a log-scaled transfer-matrix-like image: value = max(log m + shift, 0)/shift*255 of a
 * kernel decaying away from the diagonal with smooth structure and a moderate texture,
 * per-channel albedo (so the channels differ by smooth offsets: strongly correlated), mild
 * sampling noise, and 40% of the texels exact zeros scattered at random. Tuned so that
 * stb_dxt lands near the notes' figure for such data (about 3.7 here, 4.24 there). */
static void gen_matrix_image(uint8_t *img)
{
    const double shift = log(1e4);
    int i, j, c;
    for (i = 0; i < IMG; i++)
        for (j = 0; j < IMG; j++) {
            double d = fabs((double)i - j);
            double m = 0.25 * exp(-d / 18.0) +
                       0.02 * exp(-d / 140.0) * (1.0 + 0.6 * sin(i * 0.045) * cos(j * 0.06)) +
                       0.002 * (1.0 + sin(0.013 * i + 0.021 * j));
            int zero = rngf() < 0.40;
            m *= exp(0.6 * sin(0.37 * i + 0.5 * sin(0.11 * j)) * cos(0.29 * j));
            for (c = 0; c < 3; c++) {
                double rho = 0.55 + 0.25 * sin(0.02 * j + 1.7 * c) + 0.1 * cos(0.015 * i - c);
                double v = log(m * rho) + shift;
                v = (v < 0 ? 0 : v) / shift * 255.0;
                v += (rngf() - 0.5) * 2.0;
                if (v < 1) v = 1;
                if (v > 255) v = 255;
                img[3 * (i * IMG + j) + c] = zero ? 0 : (uint8_t)(v + 0.5);
            }
        }
}

/* (b) random smooth data: a few random low-frequency waves per channel, partly shared. */
static void gen_smooth_image(uint8_t *img)
{
    double f[3][4][4];
    int i, j, c, k;
    for (c = 0; c < 3; c++)
        for (k = 0; k < 4; k++) {
            f[c][k][0] = (rngf() - 0.5) * 0.15;
            f[c][k][1] = (rngf() - 0.5) * 0.15;
            f[c][k][2] = rngf() * 6.283;
            f[c][k][3] = 20 + 40 * rngf();
        }
    for (i = 0; i < IMG; i++)
        for (j = 0; j < IMG; j++) {
            double shared = 0.0;
            for (k = 0; k < 4; k++)
                shared += f[0][k][3] * sin(f[0][k][0] * i + f[0][k][1] * j + f[0][k][2]);
            for (c = 0; c < 3; c++) {
                double v = 128 + 0.6 * shared;
                for (k = 0; k < 4; k++)
                    v += 0.5 * f[c][k][3] * sin(f[c][k][0] * i + f[c][k][1] * j + f[c][k][2]);
                v += (rngf() - 0.5) * 1.0;
                if (v < 1) v = 1;
                if (v > 255) v = 255;
                img[3 * (i * IMG + j) + c] = (uint8_t)(v + 0.5);
            }
        }
}

static void get_block(const uint8_t *img, int w, int bx, int by, uint8_t rgb[48])
{
    int y;
    for (y = 0; y < 4; y++) memcpy(rgb + 12 * y, img + 3 * ((by * 4 + y) * w + bx * 4), 12);
}

typedef struct img_stats {
    double rmse[RAD_BC1_DECODER_COUNT];
    double zero_frac;
    double ms_per_mp;
} img_stats;

static void measure(const uint8_t *img, const uint8_t *blocks, img_stats *s)
{
    int bx, by, d, nb = IMG / 4;
    long zeros = 0, kept = 0;
    for (d = 0; d < RAD_BC1_DECODER_COUNT; d++) {
        double sse = 0.0;
        for (by = 0; by < nb; by++)
            for (bx = 0; bx < nb; bx++) {
                uint8_t rgb[48];
                const uint8_t *b = blocks + 8 * (by * nb + bx);
                get_block(img, IMG, bx, by, rgb);
                sse += rad__bc1_block_sse(b, d, rgb);
                if (d == RAD_BC1_DECODE_EXACT) {
                    int z = 0, dd, kmin = 16;
                    for (dd = 0; dd < RAD_BC1_DECODER_COUNT; dd++) {
                        int zz = 0, k = zeros_kept(b, rgb, &zz, dd);
                        if (k < kmin) kmin = k;
                        z = zz;
                    }
                    zeros += z;
                    kept += kmin;
                }
            }
        s->rmse[d] = sqrt(sse / (3.0 * IMG * IMG));
    }
    s->zero_frac = zeros ? (double)kept / (double)zeros : 1.0;
}

/* encoder: -2 baseline, -1 stb_dxt, 0..max levels */
static int encode_with(int enc, const uint8_t *img, uint8_t *blocks, double *ms_per_mp)
{
    int nb = IMG / 4, bx, by, reps = 0;
    clock_t t0 = clock(), t1;
    do {
        if (enc >= 0) {
            if (rad__bc1_encode_image(NULL, img, IMG, IMG, enc, blocks) != RAD_OK) return 0;
        } else {
            for (by = 0; by < nb; by++)
                for (bx = 0; bx < nb; bx++) {
                    uint8_t rgb[48];
                    get_block(img, IMG, bx, by, rgb);
                    if (enc == -2) {
                        rad__bc1_encode_block_baseline(rgb, blocks + 8 * (by * nb + bx));
                    } else {
#ifdef RAD_HAVE_STB
                        uint8_t rgba[64];
                        int t;
                        for (t = 0; t < 16; t++) {
                            memcpy(rgba + 4 * t, rgb + 3 * t, 3);
                            rgba[4 * t + 3] = 255;
                        }
                        stb_compress_dxt_block(blocks + 8 * (by * nb + bx), rgba, 0,
                                               STB_DXT_HIGHQUAL);
#else
                        return 0;
#endif
                    }
                }
        }
        reps++;
        t1 = clock();
    } while ((double)(t1 - t0) < 0.2 * CLOCKS_PER_SEC && reps < 50);
    *ms_per_mp = 1000.0 * (double)(t1 - t0) / CLOCKS_PER_SEC / reps / (IMG * IMG / 1e6);
    return 1;
}

static void test_images(void)
{
    static uint8_t img[IMG * IMG * 3], blocks[(IMG / 4) * (IMG / 4) * 8];
    static const char *const names[2] = {"matrix-like, 40% zeros", "random smooth"};
    int which;
    TEST_BEGIN("bc1_encode_images_vs_baseline_and_stb");
    for (which = 0; which < 2; which++) {
        img_stats st[RAD_BC1_LEVEL_MAX + 3]; /* [0] baseline, [1] stb, [2+l] level l */
        int enc, have_stb = 1, d;
        if (which == 0) gen_matrix_image(img);
        else gen_smooth_image(img);
        printf("  image %s (%dx%d): RMSE in 8-bit levels per decoder, zeros kept (all "
               "decoders), encode ms per megapixel (one core)\n", names[which], IMG, IMG);
        printf("    %-9s", "encoder");
        for (d = 0; d < RAD_BC1_DECODER_COUNT; d++) printf(" %8s", decoder_names[d]);
        printf("  zeros    ms/MP\n");
        for (enc = -2; enc <= RAD_BC1_LEVEL_MAX; enc++) {
            img_stats *s = &st[enc + 2];
            char name[32];
            if (!encode_with(enc, img, blocks, &s->ms_per_mp)) {
                CHECK(enc == -1, "encode %d failed", enc);
                have_stb = 0;
                continue;
            }
            measure(img, blocks, s);
            if (enc == -2) strcpy(name, "baseline");
            else if (enc == -1) strcpy(name, "stb_hq");
            else sprintf(name, "level %d", enc);
            printf("    %-9s", name);
            for (d = 0; d < RAD_BC1_DECODER_COUNT; d++) printf(" %8.3f", s->rmse[d]);
            printf("  %6.2f%% %8.1f\n", 100.0 * s->zero_frac, s->ms_per_mp);
        }
        for (enc = 0; enc <= RAD_BC1_LEVEL_MAX; enc++) {
            const img_stats *s = &st[enc + 2];
            CHECK(s->rmse[0] < st[0].rmse[0], "%s: level %d RMSE %.3f not below baseline %.3f",
                  names[which], enc, s->rmse[0], st[0].rmse[0]);
            if (enc > 0)
                CHECK(s->rmse[0] <= st[enc + 1].rmse[0], "%s: level %d %.4f above level %d %.4f",
                      names[which], enc, s->rmse[0], enc - 1, st[enc + 1].rmse[0]);
            CHECK(s->zero_frac == 1.0, "%s: level %d kept only %.4f of the zeros", names[which],
                  enc, s->zero_frac);
            /* tuned for the exact decoder but not over-fitted to it: every hardware rounding
             * stays within 5% (the black-endpoint 4-colour mode, rejected, cost NVIDIA 8%) */
            for (d = 1; d < RAD_BC1_DECODER_COUNT; d++)
                CHECK(s->rmse[d] <= 1.05 * s->rmse[0], "%s: level %d %s RMSE %.3f vs exact %.3f",
                      names[which], enc, decoder_names[d], s->rmse[d], s->rmse[0]);
        }
        /* the notes' target for such data: ~1.8 (truncating decoder) at the top level */
        if (which == 0)
            CHECK(st[2 + RAD_BC1_LEVEL_MAX].rmse[1] < 1.8, "matrix-like: top level %.3f",
                  st[2 + RAD_BC1_LEVEL_MAX].rmse[1]);
        if (have_stb)
            CHECK(st[2 + RAD_BC1_LEVEL_MAX].rmse[0] < st[1].rmse[0] &&
                      st[2 + RAD_BC1_LEVEL_MAX].rmse[1] < st[1].rmse[1],
                  "%s: top level not below stb_dxt", names[which]);
        else
            printf("    (stb_dxt not available: peer comparison skipped)\n");
    }
    TEST_END();
}

/* ------------------------------------------------------------------ image API */

typedef struct pf_user {
    int calls;
} pf_user;

/* runs chunks of 3 rows in reverse order, to show the result does not depend on the order */
static void reverse_parallel_for(rad_task_fn fn, void *ctx, size_t count, void *user)
{
    size_t end = count;
    ((pf_user *)user)->calls++;
    while (end > 0) {
        size_t begin = end >= 3 ? end - 3 : 0;
        fn(ctx, begin, end);
        end = begin;
    }
}

static void test_image_api(void)
{
    static uint8_t img[64 * 32 * 3], a[16 * 8 * 8], b[16 * 8 * 8];
    rad_hooks hooks;
    pf_user pu = {0};
    int i, level;
    TEST_BEGIN("bc1_encode_image_api");
    for (i = 0; i < (int)sizeof img; i++) img[i] = (uint8_t)((i * 37 + (i / 192) * 11) & 255);
    for (i = 0; i < (int)sizeof img; i += 3 * 5) memset(img + i, 0, 3);
    memset(&hooks, 0, sizeof hooks);
    hooks.parallel_for = reverse_parallel_for;
    hooks.parallel_user = &pu;
    for (level = 0; level <= RAD_BC1_LEVEL_MAX; level++) {
        int bx, by;
        memset(a, 0xCD, sizeof a);
        memset(b, 0xAB, sizeof b);
        CHECK_RESULT(rad__bc1_encode_image(NULL, img, 64, 32, level, a), RAD_OK);
        CHECK_RESULT(rad__bc1_encode_image(&hooks, img, 64, 32, level, b), RAD_OK);
        CHECK(memcmp(a, b, sizeof a) == 0, "parallel hook changed the output, level %d", level);
        for (by = 0; by < 8; by++)
            for (bx = 0; bx < 16; bx++) {
                uint8_t rgb[48], blk[8];
                int y;
                for (y = 0; y < 4; y++)
                    memcpy(rgb + 12 * y, img + 3 * ((by * 4 + y) * 64 + bx * 4), 12);
                rad__bc1_encode_block(rgb, level, blk);
                CHECK(memcmp(blk, a + 8 * (by * 16 + bx), 8) == 0, "block %d,%d layout", bx, by);
                CHECK(zeros_exact_all_decoders(blk, rgb), "zeros block %d,%d", bx, by);
            }
    }
    CHECK(pu.calls == RAD_BC1_LEVEL_MAX + 1, "parallel_for hook used %d times", pu.calls);
    CHECK_RESULT(rad__bc1_encode_image(NULL, NULL, 64, 32, 0, a), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc1_encode_image(NULL, img, 64, 32, 0, NULL), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc1_encode_image(NULL, img, 62, 32, 0, a), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc1_encode_image(NULL, img, 64, 30, 0, a), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc1_encode_image(NULL, img, 64, 32, -1, a), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc1_encode_image(NULL, img, 64, 32, RAD_BC1_LEVEL_MAX + 1, a),
                 RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__bc1_encode_image(NULL, NULL, 0, 0, 0, NULL), RAD_OK);
    TEST_END();
}

int main(void)
{
    test_decode_exact();
    test_decoder_bounds();
    test_single_colour();
    test_encode_blocks();
    test_image_api();
    test_images();
    return TEST_EXIT();
}
