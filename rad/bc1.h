/* bc1.h - BC1 (DXT1) codec of the rad core (internal; used by the compression module and the
 * backends). See docs and /shared/notes/bc1.md for the format facts it follows.
 *
 * Block layout (8 bytes): colour0 (uint16 LE, R5:G6:B5 from the top bit), colour1, then the
 * 32-bit LE selector word, texel t = x + 4y at bits 2t..2t+1. colour0 > colour1 (unsigned)
 * selects 4-colour mode, otherwise 3-colour mode with selector 3 = black.
 *
 * Texel data in and out is RGB interleaved, 3 values per texel, 16 texels per block in the
 * order t = x + 4y.
 *
 * Zero guarantee: every encoder level (not the baseline) returns EXACTLY (0,0,0) for every
 * texel whose input is (0,0,0), under every decoder below (zero texels use selector 3 of a
 * 3-colour block, or an endpoint that is (0,0,0); both are exact in all decoders). An all-zero
 * block encodes as 8 zero bytes. A texel with only SOME channels zero gets no such guarantee:
 * callers that need it should make zeros whole-texel (all three channels).
 *
 * Error metric: the encoder minimises the plain (uniform, unweighted) sum of squared errors
 * over the 48 channel values against RAD_BC1_DECODE_EXACT. Hardware decoders differ from it
 * by at most a few levels on interpolated texels (see the enum).
 */
#ifndef RAD_BC1_H
#define RAD_BC1_H

#include "internal.h"

/* Decoders. Unknown values decode as RAD_BC1_DECODE_EXACT. Bounds are the measured maxima
 * over all endpoint pairs (tests/test_bc1.c), in 8-bit levels, on interpolated texels only
 * (endpoints and 3-colour black are identical in every decoder). */
enum {
    RAD_BC1_DECODE_EXACT = 0, /* spec in real arithmetic: c2 = (2c0+c1)/3, c3 = (c0+2c1)/3;
                                 3-colour: (c0+c1)/2 and black. Values may be fractional. */
    RAD_BC1_DECODE_TRUNCATE,  /* the same in integers, truncated (Mesa's C path) */
    RAD_BC1_DECODE_LLVMPIPE,  /* llvmpipe/lavapipe sampling: c0 + floor(85(c1-c0)/256),
                                 c0 + floor(170(c1-c0)/256); (c0+c1+1)>>1. |. - trunc| <= 1 */
    RAD_BC1_DECODE_NVIDIA,    /* R/B from the 5-bit values: ((2q0+q1)22)/8, ((q0+q1)33)/8;
                                 G: d = c1-c0, (256c0 + d/4 + 128 + 80d)/256 (128d in 3-colour).
                                 |. - trunc| <= 6 (G) */
    RAD_BC1_DECODE_AMD,       /* (43c0 + 21c1 + 32) >> 6; (c0+c1+1)>>1.  |. - trunc| <= 2 */
    RAD_BC1_DECODE_INTEL,     /* (171c0 + 85c1 + 128) >> 8; (c0+c1+1)>>1. |. - trunc| <= 1 */
    RAD_BC1_DECODER_COUNT
};

/* Encoder levels. Every level: all-zero blocks -> 8 zero bytes; blocks whose non-zero texels
 * share one colour -> optimal single-colour tables (exact decoder, 2/3 point in 4-colour mode
 * and 1/2 point in 3-colour mode, the better of the two); blocks with zero texels -> 3-colour
 * mode only, zero texels on selector 3 (black), the rest fitted with c0, c1 and their
 * midpoint (4-colour with a black endpoint would also keep zeros: it gained 1% on the exact
 * decoder but lost 8% on NVIDIA, whose G interpolant is off by up to 5 levels at the large
 * spreads it needs, so it is not used). Each level keeps the previous level's result as a
 * candidate, so the error never grows with the level (block by block), and on zero-free
 * blocks level 0 starts from exactly the baseline, so no level loses to it there.
 *  0: principal axis (PCA) range fit, nearest 5:6:5 rounding, then 2 iterations of
 *     least-squares endpoints given the selectors (re-rounded, re-selected, kept if better).
 *  1: + optimal rounding: for the fixed selectors each channel takes the best of the 2x2
 *     5:6:5 pairs bracketing the float endpoints (exact integer error), then re-selection,
 *     iterated while the error drops; zero-free blocks also try 3-colour mode (black usable
 *     by dark texels).
 *  2: + cluster fit (libsquish style): every split of the texels sorted along the principal
 *     axis into 4 consecutive runs (3 in 3-colour mode), least-squares endpoints for each in
 *     closed form; the 64 best by that error are re-ranked by their exact error after optimal
 *     rounding, the best 8 re-selected and refined as in level 1 with a 4x4 rounding search;
 *     zero-free blocks also try a small 3-colour cluster fit; finally a hill climb moving each
 *     channel's endpoint pair by -1..+1 jointly (8 neighbours, full re-selection).
 * Measured (tests/test_bc1.c, one core of the dev machine): level 0 ~ 35, level 1 ~ 50-60,
 * level 2 ~ 800 (blocks with zeros) to 1400 (zero-free smooth data) ms per megapixel; a
 * 4096 x 4096 matrix at level 2 takes ~15-25 s on one core. */
enum { RAD_BC1_LEVEL_FAST = 0, RAD_BC1_LEVEL_DEFAULT = 1, RAD_BC1_LEVEL_MAX = 2 };

/* Decodes 16 texels into rgb[3*t + c], 8-bit units as float. */
void rad__bc1_decode_block(const uint8_t block[8], int decoder, float rgb[48]);

/* The 4-entry palette pal[3*i + c] (entry i = selector value i) under the decoder; returns the
 * 32-bit selector word (texel t uses entry (word >> 2t) & 3). Decode a block once, then index. */
uint32_t rad__bc1_palette(const uint8_t block[8], int decoder, float pal[12]);

/* Sum of squared errors (8-bit units, all 48 values) of a block against 8-bit RGB input. */
double rad__bc1_block_sse(const uint8_t block[8], int decoder, const uint8_t rgb[48]);

/* Encodes 16 texels of 8-bit RGB. level is clamped to [0, RAD_BC1_LEVEL_MAX]. Deterministic:
 * the search ranks candidates by an exact integer error, so output does not depend on the
 * compiler's floating-point choices except for which candidates are found. */
void rad__bc1_encode_block(const uint8_t rgb[48], int level, uint8_t block[8]);

/* Whole image: rgb is width*height texels, row-major, interleaved RGB (row stride 3*width
 * bytes). width and height must be multiples of 4 (0 is allowed: nothing to do). blocks
 * receives (width/4)*(height/4) blocks of 8 bytes, block (bx, by) at index by*(width/4) + bx.
 * Runs over block rows through rad__parallel_for(hooks, ...); hooks may be NULL (serial).
 * Allocates nothing. Errors: RAD_ERROR_INVALID_ARGUMENT for NULL pointers (with a non-empty
 * image), sizes that are not multiples of 4, or a level outside [0, RAD_BC1_LEVEL_MAX];
 * RAD_ERROR_LIMIT when the image size overflows size_t. */
rad_result rad__bc1_encode_image(const rad_hooks *hooks, const uint8_t *rgb, uint32_t width,
                                 uint32_t height, int level, uint8_t *blocks);

/* Plain baseline for comparisons: PCA range fit, nearest rounding, 4-colour mode only, no
 * refinement, no zero handling. */
void rad__bc1_encode_block_baseline(const uint8_t rgb[48], uint8_t block[8]);

#endif /* RAD_BC1_H */
