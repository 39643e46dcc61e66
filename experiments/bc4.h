/* bc4.h - BC4 (RGTC1, BC4_UNORM) single-channel codec (experiments/, not in librad.a). Used by the
 * luminance + chroma storage experiment (luma.h); GPUs decode it in hardware as
 * GL_COMPRESSED_RED_RGTC1 / VK_FORMAT_BC4_UNORM_BLOCK / DXGI_FORMAT_BC4_UNORM.
 *
 * Block layout (8 bytes, 4x4 texels): red0 (byte 0), red1 (byte 1), then a 48-bit little-endian
 * index word in bytes 2..7; texel t = x + 4y uses the 3-bit index at bits 3t..3t+2.
 * Palette (Khronos Data Format Specification, RGTC section; D3D11.3 functional spec 19.5):
 *   red0 >  red1: 0: red0, 1: red1, i = 2..7: ((8 - i) red0 + (i - 1) red1) / 7   (8 levels)
 *   red0 <= red1: 0: red0, 1: red1, i = 2..5: ((6 - i) red0 + (i - 1) red1) / 5,
 *                 6: 0, 7: 255                                                   (6 + 0 and 255)
 * The spec defines the interpolants in real arithmetic; the decoder here returns them in 8-bit
 * units as the nearest float (an integer numerator divided by 7 or 5, correctly rounded, so
 * bit-identical on every IEEE platform). Every palette value is an integer multiple of 1/35
 * level: rad__bc4_palette35 gives them exactly as integers 0..8925 (= 35 * 255), which is how
 * the CPU multiply indexes an exp table with no rounding at all.
 *
 * Zero guarantee: every encoder level (not the baseline) returns exactly 0 for every texel whose
 * input is exactly 0: such texels use index 6 of a 6-level block or an endpoint equal to 0, both
 * exact in every decoder. An all-zero block encodes as 8 zero bytes.
 *
 * Error metric and determinism: the encoder works on the input quantised to 1/35 level (that
 * grid holds every palette value, so a value on it can be reproduced exactly) and ranks
 * candidates by the exact integer sum of squared errors on that grid; endpoint candidates come
 * from integer arithmetic too. The output depends on nothing but the input. Ties keep the first
 * candidate found (fixed search order).
 */
#ifndef RAD_BC4_H
#define RAD_BC4_H

#include "internal.h"

/* Encoder levels. Every level keeps the previous level's result as a candidate, so the error
 * never grows with the level (block by block), and every level evaluates the baseline's
 * endpoints as a candidate, so it never loses to the baseline on any block.
 *  0: range fit of the non-zero texels in both modes (8 levels; 6 levels with 0 and 255, whose
 *     range also leaves out texels at 255, which index 7 holds exactly; with
 *     zeros present also both modes with the low end at 0, where 8 levels keep zeros on the
 *     endpoint red1 = 0), then least-squares endpoints for the chosen indices, both integer
 *     neighbours of each, re-indexed, iterated while it improves.
 *  1: + every endpoint pair in a neighbourhood of the range ends (low end from 2 below to 6
 *     above the smallest non-zero value, high end mirrored), both modes, then the least-squares
 *     refinement from the best pair with +-2 around the solution.
 *  2: + exhaustive: every pair lo <= hi in [min - d, max + d] (d = range/5 + 2) in both modes.
 */
enum { RAD_BC4_LEVEL_FAST = 0, RAD_BC4_LEVEL_DEFAULT = 1, RAD_BC4_LEVEL_MAX = 2 };

/* Decodes 16 texels in 8-bit units (spec palette, see above). */
void rad__bc4_decode_block(const uint8_t block[8], float out[16]);

/* The 8-entry palette in 8-bit units; returns the 48-bit index word (texel t uses entry
 * (word >> 3t) & 7). */
uint64_t rad__bc4_palette(const uint8_t block[8], float pal[8]);

/* The same palette as exact integers in units of 1/35 level (0..8925). */
uint64_t rad__bc4_palette35(const uint8_t block[8], uint16_t pal35[8]);

/* Sum of squared errors (8-bit units) of a block against float input in 8-bit units. */
double rad__bc4_block_sse(const uint8_t block[8], const float v[16]);

/* Encodes 16 texels given in 8-bit units as floats (clamped to [0, 255]; NaN and values
 * <= 0 count as exact zeros; non-zero inputs stay non-zero on the internal 1/35 grid).
 * level is clamped to [0, RAD_BC4_LEVEL_MAX]. */
void rad__bc4_encode_block(const float v[16], int level, uint8_t block[8]);
/* The same for 8-bit input. */
void rad__bc4_encode_block_u8(const uint8_t v[16], int level, uint8_t block[8]);

/* Plain baseline for comparisons: red0 = round(max), red1 = round(min) over all 16 texels,
 * nearest index, 8-level mode (6-level mode with equal endpoints when max and min round to the
 * same level); no search, no special zero handling. */
void rad__bc4_encode_block_baseline(const float v[16], uint8_t block[8]);

/* Whole image: width*height floats, row-major (stride width), 8-bit units. width and height
 * must be multiples of 4 (0 allowed). blocks receives (width/4)*(height/4) blocks of 8 bytes,
 * block (bx, by) at index by*(width/4) + bx. Runs over block rows through
 * rad__parallel_for(hooks, ...); hooks may be NULL (serial). Allocates nothing. Errors:
 * RAD_ERROR_INVALID_ARGUMENT (NULL with a non-empty image, size not a multiple of 4, level out of
 * range), RAD_ERROR_LIMIT (size overflow). */
rad_result rad__bc4_encode_image(const rad_hooks *hooks, const float *values, uint32_t width,
                                 uint32_t height, int level, uint8_t *blocks);

#endif /* RAD_BC4_H */
