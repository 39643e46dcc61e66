/* sparse.c - block-sparse BC1 storage: the tile index (checked the same way for files and
 * for views handed to backends), walking a block row as runs of stored blocks, and dropping
 * the tiles that decode to exact zeros. */
#include "internal.h"

#include <string.h>

uint32_t rad__tiles_side(uint32_t n4, uint32_t tile_size)
{
    return tile_size ? (uint32_t)(((uint64_t)n4 + tile_size - 1u) / tile_size) : 0u;
}

rad_result rad__tiles_check(uint32_t n4, uint32_t ts, uint32_t count, const uint32_t *rs, const uint32_t *col,
                            size_t block_bytes)
{
    uint32_t T, t, k;
    size_t per, need;
    if (ts < 4u || ts % 4u || ts > RAD__TILE_MAX || n4 % 4u || !rs || (count && !col))
        return RAD_ERROR_INVALID_ARGUMENT;
    T = rad__tiles_side(n4, ts);
    if ((uint64_t)count > (uint64_t)T * T) return RAD_ERROR_INVALID_ARGUMENT;
    per = (size_t)(ts / 4u) * (ts / 4u) * 8u;
    if (!rad__mul_size(count, per, &need) || need != block_bytes) return RAD_ERROR_INVALID_ARGUMENT;
    if (rs[0] != 0 || rs[T] != count) return RAD_ERROR_INVALID_ARGUMENT;
    for (t = 0; t < T; ++t) {
        /* bound before use: every k below indexes col[] within tile_count */
        if (rs[t + 1] < rs[t] || rs[t + 1] > count) return RAD_ERROR_INVALID_ARGUMENT;
        for (k = rs[t]; k < rs[t + 1]; ++k)
            if (col[k] >= T || (k > rs[t] && col[k] <= col[k - 1])) return RAD_ERROR_INVALID_ARGUMENT;
    }
    return RAD_OK;
}

size_t rad__bc1_row_runs(const rad_matrix *m, size_t by)
{
    size_t t;
    if (!m->tile_row_start) return 1;
    t = by / (m->tile_size / 4u);
    return m->tile_row_start[t + 1] - m->tile_row_start[t];
}

const uint8_t *rad__bc1_row_run(const rad_matrix *m, size_t by, size_t s, size_t *bx0, size_t *len)
{
    const uint8_t *blocks = (const uint8_t *)m->blocks;
    size_t nb = m->n4 / 4u, tb, k;
    if (!m->tile_row_start) {
        *bx0 = 0;
        *len = nb;
        return blocks + 8 * by * nb;
    }
    tb = m->tile_size / 4u;
    k = m->tile_row_start[by / tb] + s;
    *bx0 = (size_t)m->tile_col[k] * tb;
    *len = tb;
    return blocks + 8 * ((k * tb + by % tb) * tb);
}

int rad__bc1_block_is_zero(const uint8_t b[8])
{
    uint32_t c0 = (uint32_t)b[0] | ((uint32_t)b[1] << 8), c1 = (uint32_t)b[2] | ((uint32_t)b[3] << 8);
    uint32_t sel = (uint32_t)b[4] | ((uint32_t)b[5] << 8) | ((uint32_t)b[6] << 16) | ((uint32_t)b[7] << 24);
    int t;
    if (c0 == 0 && c1 == 0) return 1; /* what the encoder writes for all-zero input */
    for (t = 0; t < 16; ++t, sel >>= 2) {
        uint32_t q = sel & 3u;
        if (q == 0 && c0 != 0) return 0;
        if (q == 1 && c1 != 0) return 0;
        if (q == 2) return 0;          /* an interpolant of two endpoints that are not both 0 */
        if (q == 3 && c0 > c1) return 0; /* 4-colour: the second interpolant */
    }
    return 1;
}

uint64_t rad__compressed_bytes(uint32_t n, const rad__compressed *c)
{
    uint64_t bytes = (uint64_t)c->block_bytes + (uint64_t)c->outlier_count * sizeof(rad_outlier) +
                     (uint64_t)n * (sizeof(uint32_t) + 3 * sizeof(float));
    if (c->tile_row_start)
        bytes += 4u * ((uint64_t)rad__tiles_side(c->n4, c->tile_size) + 1u) + 4u * (uint64_t)c->tile_count;
    return bytes;
}

/* A BC1 view of the compressed storage (blocks and tiles only: what the block walkers need). */
void rad__compressed_view(const rad__compressed *c, uint32_t n, rad_matrix *m)
{
    memset(m, 0, sizeof *m);
    m->kind = RAD_MATRIX_BC1;
    m->n = n;
    m->n4 = c->n4;
    m->blocks = c->blocks;
    m->block_bytes = c->block_bytes;
    m->perm = c->perm;
    m->tile_size = c->tile_size;
    m->tile_count = c->tile_count;
    m->tile_row_start = c->tile_row_start;
    m->tile_col = c->tile_col;
}

/* Keeps only the tiles with a texel that decodes to non-zero, when that stores fewer bytes
 * (blocks + index) than the dense blocks. The dropped tiles are exact zeros: level 0 decodes
 * to 0 and the encoder writes all-zero input as zero blocks, so no result changes. */
rad_result rad__tiles_sparsify(const rad_hooks *hooks, rad__compressed *c, uint32_t tile)
{
    size_t nb = c->n4 / 4u, tb = tile / 4u, T = rad__tiles_side(c->n4, tile), tt, by, bx, count = 0, k, per;
    size_t bytes;
    uint64_t sparse;
    uint8_t *keep, *blocks;
    uint32_t *rs, *col;
    if (!rad__mul_size(T, T, &tt)) return RAD_ERROR_LIMIT;
    keep = (uint8_t *)rad__calloc(hooks, tt, 1);
    if (!keep) return RAD_ERROR_OUT_OF_MEMORY;
    for (by = 0; by < nb; ++by)
        for (bx = 0; bx < nb; ++bx)
            if (!rad__bc1_block_is_zero(c->blocks + 8 * (by * nb + bx))) keep[(by / tb) * T + bx / tb] = 1;
    for (k = 0; k < tt; ++k) count += keep[k];
    per = tb * tb * 8u;
    sparse = (uint64_t)count * per + 4u * (uint64_t)count + 4u * ((uint64_t)T + 1u);
    if (sparse >= (uint64_t)c->block_bytes || count > 0xffffffffu || !rad__mul_size(count, per, &bytes)) {
        rad__free(hooks, keep); /* dense stays (the Cornell box: every tile has light) */
        return RAD_OK;
    }
    blocks = (uint8_t *)rad__calloc(hooks, bytes ? bytes : 1u, 1); /* padding blocks are zero */
    rs = (uint32_t *)rad__calloc(hooks, T + 1u, sizeof(uint32_t));
    col = (uint32_t *)rad__calloc(hooks, count ? count : 1u, sizeof(uint32_t));
    if (!blocks || !rs || !col) {
        rad__free(hooks, keep);
        rad__free(hooks, blocks);
        rad__free(hooks, rs);
        rad__free(hooks, col);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    k = 0;
    for (by = 0; by < T; ++by) {
        rs[by] = (uint32_t)k;
        for (bx = 0; bx < T; ++bx) {
            size_t r, len = nb - bx * tb < tb ? nb - bx * tb : tb;
            if (!keep[by * T + bx]) continue;
            col[k] = (uint32_t)bx;
            for (r = 0; r < tb && by * tb + r < nb; ++r)
                memcpy(blocks + 8 * ((k * tb + r) * tb), c->blocks + 8 * ((by * tb + r) * nb + bx * tb), 8 * len);
            ++k;
        }
    }
    rs[T] = (uint32_t)k;
    rad__free(hooks, keep);
    rad__free(hooks, c->blocks);
    c->blocks = blocks;
    c->block_bytes = bytes;
    c->tile_size = tile;
    c->tile_count = (uint32_t)count;
    c->tile_row_start = rs;
    c->tile_col = col;
    return RAD_OK;
}
