/* luma.h - experiment (issue 3, item 8): S stored as ONE BC4 luminance matrix plus per-column
 * chroma factors, against the paper's BC1 RGB at the same 0.5 bytes per texel.
 *
 * Model (original indices i = receiver row, j = source column, c = channel):
 *     S_c[i][j] ~= row_scale[3i + c] * L[i][j] * chroma[3j + c] * g_c(tile(i), tile(j))
 * One bounce, F_ij rho_j^c, is exactly of this form with g = 1 (chroma = rho_j / mean(rho_j),
 * L = F_ij mean(rho_j)); many bounces only approximately: the colour of the intermediate
 * bounces depends on both ends. The per-row factor is the same per-row, per-channel sum scale
 * compress.c keeps (dense true row sum / dense decoded row sum), so it costs nothing extra and
 * absorbs the receiver-side colour of the fit; the chroma factors cost 12 bytes per patch more
 * than BC1. Optional tile chroma (chroma_tile = T > 0): the PERMUTED matrix is cut into T x T
 * tiles (tile(i) = inv_perm[i] / T) and each tile stores two 8-bit log ratios
 * u = ln(g_R / g_G), v = ln(g_B / g_G) (g = (e^u, 1, e^v)), linear over the ranges in
 * tile_range: 2 bytes per tile (2/T^2 bytes per element), a low-resolution chroma image in the
 * manner of chroma subsampling; it carries the colour of the transport between two regions.
 *
 * Storage follows compress.c's conventions: entries whose largest channel exceeds the outlier
 * threshold are kept exact (rad_outlier, original indices) and are 0 in the dense part; L is
 * log-scaled with rad_log_encode(L, log_ref, shift, zero_level), log_ref = the largest dense L;
 * rows and columns are permuted together (perm[a] = original patch of permuted index a);
 * texel (a, b) of the padded n4 x n4 BC4 texture codes L[perm[a]][perm[b]]; a decoded level d
 * (spec palette, 8-bit units, fractional) maps to rad_log_decode(d, log_ref, shift,
 * zero_level). Exact zeros (outliers, and entries zero in every channel) decode to exactly 0.
 *
 * Not part of the library (experiments/, built into libradexp.a); allocation through the hooks;
 * no printing. */
#ifndef RAD_LUMA_H
#define RAD_LUMA_H

#include "bc4.h"
#include "internal.h"

/* BC4's endpoints are 8-bit, so non-zero values can start at level 1 (BC1 needs 8). */
#define RAD_LUMA_ZERO_LEVEL 1u
#define RAD_LUMA_DEFAULT_SHIFT 8.0f

/* How L and the chroma factors are fitted to the dense S (outliers removed). In every method
 * L[i][j] is the least-squares value given the factors:
 *     L = sum_c S_c a_ic k_jc / sum_c (a_ic k_jc)^2          (0 when S is 0 in every channel)
 *  MEAN    grey: k = 1, a = 1 (L = channel mean; chroma only from the row scales)
 *  COLSUM  k_jc = dense column sum of channel c / its mean over channels (exact for one
 *          bounce), a = 1
 *  ALS     COLSUM, then alternating least squares on S_c ~= a_ic L_ij k_jc (k, a, then L;
 *          chroma_iterations passes); a is not stored: the row scales take its place. */
enum { RAD_LUMA_CHROMA_MEAN = 0, RAD_LUMA_CHROMA_COLSUM = 1, RAD_LUMA_CHROMA_ALS = 2 };

typedef struct rad__luma_desc {
    uint32_t n;
    const float *S[3];          /* three n x n row-major planes, original order */
    float outlier_threshold;    /* entries with max channel > this are outliers (3.4e38f: none) */
    float shift;                /* e-folds of log range below log_ref; 0 = RAD_LUMA_DEFAULT_SHIFT */
    uint32_t zero_level;        /* smallest level of non-zero entries; 0 = RAD_LUMA_ZERO_LEVEL */
    int chroma;                 /* RAD_LUMA_CHROMA_* */
    uint32_t chroma_iterations; /* ALS passes; 0 = 4 */
    uint32_t chroma_tile;       /* 0: no tile chroma; else the tile side T, a multiple of 4 in
                                   [4, 1024] (8: +0.031 bytes per element) */
    int level;                  /* BC4 encoder level RAD_BC4_LEVEL_* */
    int encode_float;           /* non-zero: BC4 encodes the unrounded log levels (its
                                   interpolants resolve 1/7 level); 0: the 8-bit rounded ones */
    const uint32_t *perm;       /* n entries to use as is, or NULL: computed by rad__reorder */
    int reorder;                /* RAD_REORDER_* when perm == NULL (DEFAULT = CHAIN) */
    const float *pos;           /* 3n patch centroids for rad__reorder (may be NULL) */
    const uint8_t *axis;        /* n axis classes for rad__reorder (may be NULL) */
} rad__luma_desc;

typedef struct rad__luma {
    uint32_t n, n4;
    uint32_t zero_level;
    float shift;
    float log_ref;              /* largest dense L */
    uint32_t *perm;             /* n */
    float *chroma;              /* 3n, original order, mean over channels 1 (or all 1) */
    float *row_scale;           /* 3n, original order */
    uint32_t tile;              /* tile chroma side T, or 0 */
    uint32_t tiles;             /* tiles per side, ceil(n4 / T) (0 without tile chroma) */
    uint8_t *tile_chroma;       /* tiles^2 * 2: (u, v) codes of tile (I, J) at 2 (I tiles + J) */
    float tile_range[4];        /* u = lo_u + code/255 (hi_u - lo_u): lo_u, hi_u, lo_v, hi_v */
    uint8_t *blocks;            /* (n4/4)^2 BC4 blocks, block rows top to bottom */
    size_t block_bytes;
    rad_outlier *outliers;      /* original indices, exact RGB */
    size_t outlier_count;
    /* measured by rad__luma_build */
    uint64_t bytes;             /* blocks + outliers + perm + row scales + chroma (+ tiles) */
    double log_rmse;            /* decoded level vs the 8-bit rounded log L over the n x n
                                   texels (compress.c's log_rmse measure, one channel) */
    double log_rmse_float;      /* the same against the unrounded log L */
    double model_rel_rmse;      /* ||model with float L - S||_F / ||S||_F (dense part of the
                                   model with float-L row scales, outliers exact): the floor */
    double s_rel_rmse;          /* ||S decoded - S||_F / ||S||_F, outliers exact */
} rad__luma;

/* The outlier threshold of compress.c for these planes: entries whose largest channel is > t.
 * mode/value as rad_compress_desc's outlier_mode/outlier_value (same histogram rule). */
rad_result rad__luma_outlier_threshold(const rad_hooks *hooks, uint32_t n, const float *const S[3],
                                       uint32_t mode, float value, float *t);

/* Builds the storage. Errors: INVALID_ARGUMENT (NULL planes or out, n == 0, bad shift, zero
 * level, chroma method, level or reorder method, perm given but not a permutation), NONFINITE
 * (NaN/Inf or negative entry), LIMIT, OUT_OF_MEMORY, and rad__reorder's errors. On error *out
 * is left empty. */
rad_result rad__luma_build(const rad_hooks *hooks, const rad__luma_desc *desc, rad__luma *out);
void rad__luma_free(const rad_hooks *hooks, rad__luma *m);

/* The decoded tile chroma factors (tiles^2 * 3 floats: g of tile (I, J) at 3 (I tiles + J)),
 * all 1 without tile chroma (then tiles^2 is taken as 1). out must hold max(1, tiles^2) * 3. */
void rad__luma_tile_factors(const rad__luma *m, float *out);

/* Dense part decoded into three n x n planes, original order, row scales applied (outliers
 * not added, as rad__compressed_decode). */
rad_result rad__luma_decode(const rad__luma *m, float *const planes[3]);

/* Reference y = S' x (x, y: 3n interleaved): spec decoder, rad_log_decode per texel, double
 * sums, outliers added. */
rad_result rad__luma_multiply_reference(const rad__luma *m, const float *x, double *y);

/* Fast CPU multiply: blocks read once in order; per block the 8-entry palette is decoded once,
 * through an exp table over the exact 1/35-level grid (8926 entries: every BC4 palette value,
 * so no rounding); per texel one lookup serves all three channels (x is pre-multiplied by the
 * chroma factors). Float sums over runs of 64 blocks, then double, as the CPU BC1 path.
 * Block rows run through hooks->parallel_for. */
typedef struct rad__luma_cpu rad__luma_cpu;
rad_result rad__luma_cpu_create(const rad_hooks *hooks, const rad__luma *m, rad__luma_cpu **out);
void rad__luma_cpu_destroy(rad__luma_cpu *c);
/* y = S' x; x and y 3n interleaved, original order; may not alias. */
rad_result rad__luma_cpu_multiply(rad__luma_cpu *c, const float *x, float *y);

#endif /* RAD_LUMA_H */
