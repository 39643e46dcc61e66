/* matrix.h - the one prepare step of every backend: a matrix view checked against what the
 * backend implements, and for BC1 the host-side tables every backend derives from the view
 * (inverse permutation, outliers grouped by row, the log decode as a table and as constants).
 * backends.c runs it in rad_device_upload_matrix and hands the result to the backend. */
#ifndef RAD_BACKENDS_MATRIX_H
#define RAD_BACKENDS_MATRIX_H

#include "internal.h"

/* Capability bits of a backend (rad__backend.caps). */
enum {
    RAD__CAP_RGB_F32 = 1u << 0,      /* RAD_MATRIX_RGB_F32 */
    RAD__CAP_FORM_FACTORS = 1u << 1, /* RAD_MATRIX_FORM_FACTORS_F32 */
    RAD__CAP_BC1 = 1u << 2,          /* RAD_MATRIX_BC1, dense */
    RAD__CAP_BC1_SPARSE = 1u << 3,   /* RAD_MATRIX_BC1, block-sparse */
    /* Runs natively on the host CPU: AUTO takes a GPU API on a hardware device first, then a
     * host backend, and a GPU API on a software device (llvmpipe, PoCL) only after both. */
    RAD__CAP_HOST = 1u << 4
};
#define RAD__CAP_ALL_VIEWS (RAD__CAP_RGB_F32 | RAD__CAP_FORM_FACTORS | RAD__CAP_BC1 | RAD__CAP_BC1_SPARSE)

/* What a checked view holds (rad__prepared.flags). */
enum {
    RAD__VIEW_SPARSE = 1u << 0,    /* block-sparse BC1: tile_row_start != NULL */
    RAD__VIEW_ROW_SCALE = 1u << 1, /* BC1 with row_scale */
    RAD__VIEW_OUTLIERS = 1u << 2   /* BC1 with at least one outlier */
};

typedef struct rad__prepared {
    uint32_t kind, n;
    uint32_t flags;      /* RAD__VIEW_* */
    /* RAD_MATRIX_BC1 only (the arrays are NULL otherwise) */
    uint32_t n4;
    uint32_t tiles_side; /* block-sparse: T = ceil(n4 / tile_size) tiles per side; else 0 */
    uint32_t xlen;       /* texels of a padded input plane: n4, or T tile_size when block-sparse
                            (the edge tiles read their padding columns, which hold zeros) */
    uint32_t *perm;      /* n: a copy of the view's perm */
    uint32_t *inv;       /* n: inv[perm[a]] = a */
    /* Outliers grouped by original row (a stable counting sort: within a row they keep the
     * view's order, the order in which every backend adds them): those of row i are
     * orow[i] .. orow[i + 1] - 1. */
    size_t outlier_count;
    uint32_t *orow;      /* n + 1 */
    uint32_t *ocol;      /* outlier_count: the column as a permuted index, inv[col] */
    float *orgb;         /* 3 outlier_count */
    /* The log decode (rad_log_decode) per 8-bit level and channel, and as constants for
     * shaders: m(d) = ref 2^((d - 255) slope) for d >= zero_level, d ref ramp for
     * 0 < d < zero_level, 0 for d = 0. ref[c] is 0 for a channel whose table is all zero
     * (log_ref <= 0, or zero_level 255). */
    float table[3][256];
    float ref[3];
    double slope;        /* shift / ((255 - zero_level) ln 2) */
    double ramp;         /* exp(-shift) / zero_level; 0 when zero_level is 0 */
    uint32_t zero_level;
    float shift;
} rad__prepared;

/* Checks the view and, for BC1, fills the tables (allocated from hooks). Errors, in the order
 * they are checked: RAD_ERROR_UNAVAILABLE for a kind (or a block-sparse view) caps lack;
 * RAD_ERROR_INVALID_ARGUMENT for a missing array, sizes that disagree or a broken tile index;
 * RAD_ERROR_LIMIT for sizes that overflow; RAD_ERROR_INVALID_ARGUMENT for a perm that is not a
 * permutation; RAD_ERROR_BAD_INDEX for an outlier outside n x n. Call rad__matrix_release
 * afterwards, on success and on failure. */
rad_result rad__matrix_prepare(const rad_hooks *hooks, const rad_matrix *m, uint32_t caps, rad__prepared *p);
void rad__matrix_release(const rad_hooks *hooks, rad__prepared *p);

#endif
