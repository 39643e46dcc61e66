/* reorder.h - symmetric reordering of the 8-bit log-scaled transfer matrix (paper §2.2 step 3).
 *
 * Rows and columns of S are permuted TOGETHER (S relates pairs of patches), so that
 * neighbouring entries are similar and the BC1 blocks see smooth data. Under a symmetric
 * permutation the sum of vertical neighbour differences is the L1 length of the path through
 * the rows and the horizontal sum the same through the columns, so the objective is exactly a
 * travelling-salesman PATH on the concatenated [row i | column i] vectors (see
 * shared/notes/reorder.md). Internal header: not installed. */
#ifndef RAD_REORDER_H
#define RAD_REORDER_H

#include "internal.h"

/* Methods (RAD_REORDER_* are declared in rad.h, the public header):
 *  NONE   identity (generation order: patches are sorted by voxel key)
 *  CURVE  cheap default: axis class (0..5), then a 3D Hilbert curve on the position
 *         (2^10 per axis over the common bounding box); O(n log n)
 *  CHAIN  best: nearest-neighbour chain on exact [row | column] L1 distances of the 8-bit
 *         matrix, then 2-opt + Or-opt and an iterated local search within time_budget_s;
 *         O(n^3 channels) for the distance table; n > RAD_REORDER_EXACT_MAX_N runs SKETCH
 *  SKETCH the same chain and local search on sketches: each row and each column averaged
 *         over groups of consecutive columns in the CURVE order (RAD_REORDER_SKETCH_GROUPS
 *         groups); O(n^2 (channels + dim)) */

/* CHAIN keeps an n x n uint32 distance table and an n x n x channels transposed copy of the
 * matrix (28 MB at n = 2048, 3 channels) and costs ~n^3 channels byte operations; above this
 * n it switches to SKETCH. */
#define RAD_REORDER_EXACT_MAX_N 2048u
/* Groups per half-sketch per channel: a sketch has 2 * channels * min(n, 64) bytes (padded to
 * a multiple of 64: 384 for RGB); O(n^2 dim) for the neighbour lists. 32 cost +0.4%, 128
 * -0.2% on the synthetic room at n = 3875. */
#define RAD_REORDER_SKETCH_GROUPS 64u
#define RAD_REORDER_MAX_BLOCK 16u

typedef struct rad__reorder_input {
    uint32_t n;
    const float *pos;       /* 3n patch centroids; NULL: CURVE falls back to the identity */
    const uint8_t *axis;    /* n axis classes 0..5; NULL: one class for all */
    const uint8_t *values;  /* the 8-bit log-scaled matrix, n*n*channels, row-major, channels
                               interleaved; may be NULL for NONE and CURVE */
    uint32_t channels;      /* >= 1 (1 or 3 in practice) */
    double time_budget_s;   /* work allowed for the local search (2-opt/Or-opt, then kicks), in
                               approximate seconds of one core (counted in distance
                               evaluations, not read from a clock, so the result is
                               deterministic; ~0.3-0.9 s per budget second measured; the kicks
                               also stop after 32 n failures in a row). <= 0: 1 s. 0.05 came
                               within 0.1% (CHAIN) / 0.7% (SKETCH) of 1 at n = 1476 */
    uint32_t block;         /* CHAIN/SKETCH only. 0 or 1 (default): the path objective alone.
                               b >= 2 (4 for BC1/BC4): afterwards regroup the patches among the
                               aligned groups of b positions so that each group is alike, which
                               is all a b x b block codec sees. Synthetic room n = 1476, RMSE
                               vs block 0: rad's BC1 encoder level 1 -2.7%, level 2 -4.4%
                               (exact decoder; the per-channel 4-level proxy -9%); neighbour
                               cost +21%. <= RAD_REORDER_MAX_BLOCK */
} rad__reorder_input;

/* Fills perm (n entries, perm[new] = old). Deterministic for a given input, whatever the
 * parallel_for hook does. Errors: INVALID_ARGUMENT (NULL in/perm, unknown method, axis > 5;
 * for CHAIN/SKETCH: values NULL, channels not 1..4, block > 16), NONFINITE (NaN/Inf
 * position), LIMIT (n*n*channels overflows size_t), OUT_OF_MEMORY. n = 0 is a no-op. */
rad_result rad__reorder(const rad_hooks *hooks, int method, const rad__reorder_input *in,
                        uint32_t *perm);

/* The objective: sum over neighbouring rows and neighbouring columns of the permuted matrix of
 * the L1 difference over all channels (what BC1 blocks see). O(n^2 channels), no allocation.
 * Returns a negative value when in/values/perm is NULL or perm has an entry >= n. */
double rad__reorder_cost(const rad__reorder_input *in, const uint32_t *perm);

/* Applies perm symmetrically: out[i][j] = in[perm[i]][perm[j]] for an n x n row-major matrix
 * of elem_size-byte elements. in and out must not overlap. Errors: INVALID_ARGUMENT (NULL,
 * in == out, elem_size 0, perm not a permutation), LIMIT (size overflow). */
rad_result rad__permute_matrix(const rad_hooks *hooks, uint32_t n, size_t elem_size,
                               const void *in, const uint32_t *perm, void *out);

/* 1 when perm holds each of 0..n-1 exactly once (no allocation: an 8 KB stack bitmap, one pass
 * per 65536 values); 0 otherwise or when perm is NULL with n > 0. */
int rad__perm_valid(uint32_t n, const uint32_t *perm);

/* inv[perm[i]] = i. perm must be valid. */
void rad__perm_invert(uint32_t n, const uint32_t *perm, uint32_t *inv);

#endif /* RAD_REORDER_H */
