/* fuzz_bc1.c - libFuzzer harness for the BC1 codec (rad/bc1.c).
 *
 * Input: bytes 0..7 a BC1 block (missing bytes are zero); optional byte 8 = flags
 * (bits 0-1: an extra encoder level, bit 2: make texels whose first byte is < 64 whole zeros,
 * bit 3: also check that level 99 is clamped to the top level);
 * optional bytes 9..56 = 16 RGB texels for a second encode of arbitrary data.
 *
 * Invariants checked (a failure aborts, which libFuzzer reports as a crash):
 *  decoding, for every decoder (and an unknown decoder value, which must act as EXACT):
 *  - rad__bc1_palette returns the block's selector word, and rad__bc1_decode_block's texel t
 *    is exactly palette entry (word >> 2t) & 3 (palette vs decode consistency);
 *  - values are finite, in [0, 255]; endpoints (entries 0, 1) are the same in every decoder,
 *    3-colour black (entry 3 when colour0 <= colour1) is (0,0,0) in every decoder;
 *  - interpolated entries stay within the documented bound of the truncating decoder
 *    (bc1.h / tests/test_bc1.c: EXACT 1, LLVMPIPE 1, NVIDIA 6, AMD 2, INTEL 1);
 *  - zero texels agree: a texel is (0,0,0) under one decoder iff under all;
 *  - rad__bc1_block_sse agrees with the decoded values;
 *  encoding the decoded EXACT texels (rounded), and the raw texels when present:
 *  - level 0 (and the flagged level, and 1 and 2 for the raw texels): deterministic (a second
 *    encode through rad__bc1_encode_image on a 4x4 image gives the same block); every (0,0,0) input texel decodes to exactly
 *    (0,0,0) under every decoder; an all-zero input gives 8 zero bytes;
 *  - the exact-decoder error never grows with the level, and on zero-free input level 0 is
 *    no worse than the baseline encoder. */
#include "bc1.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_CHECK(cond, ...)                                                                \
    do {                                                                                     \
        if (!(cond)) {                                                                       \
            fprintf(stderr, "fuzz_bc1: %s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                                    \
            fputc('\n', stderr);                                                             \
            abort();                                                                         \
        }                                                                                    \
    } while (0)

/* max |decoder - truncating decoder| on interpolated entries, 8-bit levels */
static const int bound_vs_truncate[RAD_BC1_DECODER_COUNT] = {1, 0, 1, 6, 2, 1};

static uint32_t rd32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static int texel_zero(const float *rgb, int t)
{
    return rgb[3 * t] == 0.0f && rgb[3 * t + 1] == 0.0f && rgb[3 * t + 2] == 0.0f;
}

static void check_decode(const uint8_t block[8])
{
    float pal[RAD_BC1_DECODER_COUNT][12], rgb[RAD_BC1_DECODER_COUNT][48], tmp[48], ptmp[12];
    unsigned c0 = (unsigned)block[0] | ((unsigned)block[1] << 8);
    unsigned c1 = (unsigned)block[2] | ((unsigned)block[3] << 8);
    uint32_t word = rd32(block + 4);
    int d, t, i;
    for (d = 0; d < RAD_BC1_DECODER_COUNT; ++d) {
        uint8_t ref[48];
        double sse = 0.0, got;
        uint32_t w = rad__bc1_palette(block, d, pal[d]);
        FUZZ_CHECK(w == word, "decoder %d: palette returned selector word %08x, block has %08x", d, w, word);
        rad__bc1_decode_block(block, d, rgb[d]);
        for (i = 0; i < 12; ++i)
            FUZZ_CHECK(isfinite(pal[d][i]) && pal[d][i] >= 0.0f && pal[d][i] <= 255.0f,
                       "decoder %d: palette value %d = %g", d, i, (double)pal[d][i]);
        for (t = 0; t < 16; ++t) {
            const float *p = pal[d] + 3 * ((word >> (2 * t)) & 3u);
            FUZZ_CHECK(memcmp(p, rgb[d] + 3 * t, 3 * sizeof(float)) == 0,
                       "decoder %d: texel %d (%g %g %g) is not palette entry %u", d, t, (double)rgb[d][3 * t],
                       (double)rgb[d][3 * t + 1], (double)rgb[d][3 * t + 2], (word >> (2 * t)) & 3u);
        }
        /* block_sse against some 8-bit reference (the selector bytes as texels) */
        for (i = 0; i < 48; ++i) ref[i] = (uint8_t)(block[i % 8] + 37 * i);
        for (i = 0; i < 48; ++i) sse += ((double)rgb[d][i] - ref[i]) * ((double)rgb[d][i] - ref[i]);
        got = rad__bc1_block_sse(block, d, ref);
        FUZZ_CHECK(fabs(got - sse) <= 1e-9 * (1.0 + sse), "decoder %d: block_sse %.9g, decoded %.9g", d, got, sse);
    }
    /* unknown decoder values decode as EXACT */
    rad__bc1_decode_block(block, RAD_BC1_DECODER_COUNT, tmp);
    FUZZ_CHECK(memcmp(tmp, rgb[RAD_BC1_DECODE_EXACT], sizeof tmp) == 0, "decoder COUNT is not EXACT");
    rad__bc1_decode_block(block, -1, tmp);
    FUZZ_CHECK(memcmp(tmp, rgb[RAD_BC1_DECODE_EXACT], sizeof tmp) == 0, "decoder -1 is not EXACT");
    (void)rad__bc1_palette(block, 1000, ptmp);
    FUZZ_CHECK(memcmp(ptmp, pal[RAD_BC1_DECODE_EXACT], sizeof ptmp) == 0, "decoder 1000 is not EXACT");

    for (d = 1; d < RAD_BC1_DECODER_COUNT; ++d) {
        FUZZ_CHECK(memcmp(pal[d], pal[0], 6 * sizeof(float)) == 0, "decoder %d: endpoints differ from EXACT", d);
        if (c0 <= c1)
            FUZZ_CHECK(pal[d][9] == 0.0f && pal[d][10] == 0.0f && pal[d][11] == 0.0f,
                       "decoder %d: 3-colour entry 3 is not black", d);
    }
    for (d = 0; d < RAD_BC1_DECODER_COUNT; ++d)
        for (i = 6; i < 12; ++i) {
            double diff = fabs((double)pal[d][i] - (double)pal[RAD_BC1_DECODE_TRUNCATE][i]);
            FUZZ_CHECK(diff <= bound_vs_truncate[d], "decoder %d: entry %d ch %d = %g, truncating %g (bound %d)", d,
                       i / 3, i % 3, (double)pal[d][i], (double)pal[RAD_BC1_DECODE_TRUNCATE][i],
                       bound_vs_truncate[d]);
        }
    for (t = 0; t < 16; ++t) {
        int z0 = texel_zero(rgb[0], t);
        for (d = 1; d < RAD_BC1_DECODER_COUNT; ++d)
            FUZZ_CHECK(texel_zero(rgb[d], t) == z0,
                       "texel %d: zero under decoder %d is %d, under EXACT %d (c0 %04x c1 %04x word %08x)", t, d,
                       texel_zero(rgb[d], t), z0, c0, c1, word);
    }
}

static double sse_exact(const uint8_t block[8], const uint8_t rgb[48])
{
    return rad__bc1_block_sse(block, RAD_BC1_DECODE_EXACT, rgb);
}

/* Encodes rgb at level, checks determinism, the image path and the zero guarantee. */
static void encode_checked(const uint8_t rgb[48], int level, uint8_t out[8])
{
    uint8_t img[8];
    float dec[48];
    int t, d, all_zero = 1;
    rad_result r;
    rad__bc1_encode_block(rgb, level, out);
    /* a second encode, through the image path: deterministic and the same block */
    r = rad__bc1_encode_image(NULL, rgb, 4, 4, level, img);
    FUZZ_CHECK(r == RAD_OK, "encode_image %d", (int)r);
    FUZZ_CHECK(memcmp(out, img, 8) == 0, "level %d: encode_image (a second encode) differs from encode_block",
               level);
    for (t = 0; t < 48; ++t)
        if (rgb[t]) all_zero = 0;
    if (all_zero) {
        static const uint8_t zero[8];
        FUZZ_CHECK(memcmp(out, zero, 8) == 0, "level %d: all-zero input not 8 zero bytes", level);
    }
    for (d = 0; d < RAD_BC1_DECODER_COUNT; ++d) {
        rad__bc1_decode_block(out, d, dec);
        for (t = 0; t < 16; ++t) {
            int i;
            for (i = 0; i < 3; ++i)
                FUZZ_CHECK(isfinite(dec[3 * t + i]) && dec[3 * t + i] >= 0.0f && dec[3 * t + i] <= 255.0f,
                           "decoded value");
            if (rgb[3 * t] == 0 && rgb[3 * t + 1] == 0 && rgb[3 * t + 2] == 0)
                FUZZ_CHECK(texel_zero(dec, t), "level %d, decoder %d: zero texel %d decodes to (%g %g %g)", level,
                           d, t, (double)dec[3 * t], (double)dec[3 * t + 1], (double)dec[3 * t + 2]);
        }
    }
}

static void check_encode(const uint8_t rgb[48], int all_levels, int extra_level)
{
    uint8_t blk[3][8], base[8];
    double e[3], eb;
    int t, zero_free = 1, level;
    for (t = 0; t < 16; ++t)
        if (rgb[3 * t] == 0 && rgb[3 * t + 1] == 0 && rgb[3 * t + 2] == 0) zero_free = 0;
    encode_checked(rgb, 0, blk[0]);
    e[0] = sse_exact(blk[0], rgb);
    rad__bc1_encode_block_baseline(rgb, base);
    eb = sse_exact(base, rgb);
    if (zero_free) FUZZ_CHECK(e[0] <= eb, "level 0 error %.6g > baseline %.6g on a zero-free block", e[0], eb);
    if (all_levels) {
        for (level = 1; level <= RAD_BC1_LEVEL_MAX; ++level) {
            encode_checked(rgb, level, blk[level]);
            e[level] = sse_exact(blk[level], rgb);
            FUZZ_CHECK(e[level] <= e[level - 1], "level %d error %.6g > level %d error %.6g", level, e[level],
                       level - 1, e[level - 1]);
        }
    } else if (extra_level > 0 && extra_level <= RAD_BC1_LEVEL_MAX) {
        uint8_t x[8];
        encode_checked(rgb, extra_level, x);
        FUZZ_CHECK(sse_exact(x, rgb) <= e[0], "level %d error > level 0 error", extra_level);
    }
    /* out-of-range levels are clamped */
    {
        uint8_t lo[8], hi[8], top[8];
        rad__bc1_encode_block(rgb, -5, lo);
        FUZZ_CHECK(memcmp(lo, blk[0], 8) == 0, "level -5 is not level 0");
        if (all_levels == 2) {
            rad__bc1_encode_block(rgb, 99, hi);
            memcpy(top, blk[RAD_BC1_LEVEL_MAX], 8);
            FUZZ_CHECK(memcmp(hi, top, 8) == 0, "level 99 is not level MAX");
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t block[8] = {0, 0, 0, 0, 0, 0, 0, 0}, rgb[48];
    float dec[48];
    int flags = size > 8 ? data[8] : 0, i, t;

    memcpy(block, data, size < 8 ? size : 8);
    check_decode(block);

    /* round trip of the decoded texels */
    rad__bc1_decode_block(block, RAD_BC1_DECODE_EXACT, dec);
    for (i = 0; i < 48; ++i) rgb[i] = (uint8_t)(dec[i] + 0.5f);
    check_encode(rgb, 0, flags & 3);

    /* arbitrary texels */
    if (size >= 9 + 48) {
        memcpy(rgb, data + 9, 48);
        if (flags & 4)
            for (t = 0; t < 16; ++t)
                if (rgb[3 * t] < 64) rgb[3 * t] = rgb[3 * t + 1] = rgb[3 * t + 2] = 0;
        check_encode(rgb, flags & 8 ? 2 : 1, 0);
    }
    return 0;
}
