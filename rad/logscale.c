/* logscale.c - the log scaling of S to 8-bit levels (paper section 2.2, documented in
 * docs/compression.md): the encode/decode pair, the quantisation of the dense part, the
 * zeroing of tiles below the log range, and the level image of a compressed bake. */
#include "bc1.h"
#include "internal.h"

#include <math.h>
#include <string.h>

float rad_log_encode(float m, float ref, float shift, uint32_t z)
{
    double q;
    if (!(m > 0.0f) || !(ref > 0.0f) || !(shift > 0.0f) || z >= 255u) return 0.0f;
    q = z + (255.0 - z) * (log((double)m / ref) + shift) / shift;
    if (q < z) q = z;
    if (q > 255.0) q = 255.0;
    return (float)q;
}

float rad_log_decode(float d, float ref, float shift, uint32_t z)
{
    if (!(d > 0.0f) || !(ref > 0.0f) || z >= 255u) return 0.0f;
    if (d >= (float)z || z == 0) return (float)(ref * exp(((d - (double)z) / (255.0 - z) - 1.0) * shift));
    /* Below the smallest level (only interpolants reach here): a ramp down to exact 0. */
    return (float)(ref * exp(-(double)shift) * d / z);
}

typedef struct rad__qctx {
    const float *const *S;
    uint32_t n;
    float t, ref[3], shift;
    uint32_t z;
    uint8_t *q; /* n*n*3 original order */
} rad__qctx;

static void rad__quantise_rows(void *vctx, size_t begin, size_t end)
{
    const rad__qctx *c = (const rad__qctx *)vctx;
    size_t n = c->n, i, j;
    int k;
    for (i = begin; i < end; ++i)
        for (j = 0; j < n; ++j) {
            size_t e = i * n + j;
            int outlier = rad__entry_max(c->S, e) > c->t;
            for (k = 0; k < 3; ++k) {
                float v = outlier ? 0.0f : c->S[k][e];
                float q = rad_log_encode(v, c->ref[k], c->shift, c->z);
                c->q[3 * e + k] = (uint8_t)(q + 0.5f);
            }
        }
}

void rad__log_quantise(const rad_hooks *hooks, uint32_t n, const float *const S[3], float t, const float ref[3],
                       float shift, uint32_t z, uint8_t *q)
{
    rad__qctx qc;
    int k;
    qc.S = S;
    qc.n = n;
    qc.t = t;
    for (k = 0; k < 3; ++k) qc.ref[k] = ref[k];
    qc.shift = shift;
    qc.z = z;
    qc.q = q;
    rad__parallel_for(hooks, rad__quantise_rows, &qc, n);
}

/* "Zero after log scaling" for a whole tile (tile x tile texels of the permuted n4 x n4 level
 * image): a tile whose every texel is at or below the smallest level z in every channel holds only
 * entries below the log range ref e^-shift (or exact zeros), which each entry-level clamp would
 * round up to the floor anyway; it is set to level 0 (exact zero in every decoder). The per-entry
 * error is bounded by the floor value either way, and the row scales still restore each row's sum.
 * Done for dense and block-sparse storage alike, so both hold the same matrix; a tile with any
 * entry above the floor keeps the usual clamp (no 0 next to non-zero entries in its blocks). In a
 * single room (the Cornell box) no tile is that dark; between rooms that see each other only
 * through several doors most are. */
void rad__zero_floor_tiles(uint8_t *tex, uint32_t n4, uint32_t tile, uint32_t z)
{
    size_t ty, tx, y, x, y1, x1;
    for (ty = 0; ty < n4; ty += tile)
        for (tx = 0; tx < n4; tx += tile) {
            int dark = 1;
            y1 = ty + tile < n4 ? ty + tile : n4;
            x1 = tx + tile < n4 ? tx + tile : n4;
            for (y = ty; y < y1 && dark; ++y) {
                const uint8_t *row = tex + (y * n4 + tx) * 3;
                for (x = 0; x < 3 * (x1 - tx); ++x)
                    if (row[x] > z) {
                        dark = 0;
                        break;
                    }
            }
            if (dark)
                for (y = ty; y < y1; ++y) memset(tex + (y * n4 + tx) * 3, 0, 3 * (x1 - tx));
        }
}

rad_result rad_bake_log_image(const rad_bake *b, int decoded, uint8_t *rgb, size_t capacity, uint32_t *side)
{
    const rad__compressed *c;
    size_t n, n4, need, i, j;
    if (!b || !side) return RAD_ERROR_INVALID_ARGUMENT;
    c = &b->comp;
    if (c->format != RAD_FORMAT_BC1) return RAD_ERROR_NO_MATRIX;
    n = b->patches.n;
    n4 = c->n4;
    *side = c->n4;
    if (!rgb) return RAD_OK;
    if (!rad__mul_size(n4 * n4, 3, &need)) return RAD_ERROR_LIMIT;
    if (capacity < need) return RAD_ERROR_SIZE_MISMATCH;
    memset(rgb, 0, need);
    if (decoded) {
        size_t nb = n4 / 4, bx, by, s, j, runs, bx0, len;
        rad_matrix m;
        rad__compressed_view(c, (uint32_t)n, &m);
        for (by = 0; by < nb; ++by) {
            runs = rad__bc1_row_runs(&m, by);
            for (s = 0; s < runs; ++s) { /* missing tiles stay 0 (memset above) */
                const uint8_t *run = rad__bc1_row_run(&m, by, s, &bx0, &len);
                for (j = 0; j < len && bx0 + j < nb; ++j) {
                    float px[48];
                    int tt, k;
                    bx = bx0 + j;
                    rad__bc1_decode_block(run + 8 * j, RAD_BC1_DECODE_EXACT, px);
                    for (tt = 0; tt < 16; ++tt)
                        for (k = 0; k < 3; ++k)
                            rgb[((4 * by + (size_t)(tt / 4)) * n4 + 4 * bx + (size_t)(tt % 4)) * 3 + (size_t)k] =
                                (uint8_t)(px[3 * tt + k] + 0.5f);
                }
            }
        }
        return RAD_OK;
    }
    if (!b->S[0]) return RAD_ERROR_NO_MATRIX;
    {
        /* Outliers are zero in the dense part: mark them (they are stored row-major sorted). */
        size_t o = 0;
        uint8_t *mark;
        if (!rad__mul_size(n, n, &need)) return RAD_ERROR_LIMIT;
        mark = (uint8_t *)rad__calloc(&b->hooks, need, 1);
        if (!mark) return RAD_ERROR_OUT_OF_MEMORY;
        for (o = 0; o < c->outlier_count; ++o) mark[(size_t)c->outliers[o].row * n + c->outliers[o].col] = 1;
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                size_t e = (size_t)c->perm[i] * n + c->perm[j];
                int k;
                for (k = 0; k < 3; ++k) {
                    float q = mark[e] ? 0.0f
                                      : rad_log_encode(b->S[k][e], b->info.log_ref[k], b->info.shift, c->zero_level);
                    rgb[(i * n4 + j) * 3 + (size_t)k] = (uint8_t)(q + 0.5f);
                }
            }
        rad__free(&b->hooks, mark);
        if (c->floor_tile) rad__zero_floor_tiles(rgb, (uint32_t)n4, c->floor_tile, c->zero_level); /* as encoded */
    }
    return RAD_OK;
}
