/* tiles.c - see tiles.h. */
#include "tiles.h"

rad_result rad__tiles_device_index(const rad_hooks *hooks, const rad_matrix *m, uint32_t max_side,
                                   uint32_t **idx_out, rad__tile_src **src_out, uint32_t *side,
                                   uint32_t *rows_out, uint32_t *count_out)
{
    uint32_t q = m->tile_size / 4, d = q < max_side / 4 ? q : max_side / 4, s, r, rows, tr, sy, sx;
    uint32_t T = rad__tiles_side(m->n4, m->tile_size), k, *idx = NULL;
    size_t count = 0, at = 0;
    rad__tile_src *src = NULL;
    int pass;
    *idx_out = NULL;
    *src_out = NULL;
    if (d < 1) d = 1;
    while (q % d) --d;
    s = 4 * d;
    r = m->tile_size / s;
    rows = m->n4 / s + (m->n4 % s != 0);
    for (pass = 0; pass < 2; ++pass) {
        for (tr = 0, at = 0; tr < T; ++tr)
            for (sy = 0; sy < r && (uint64_t)tr * r + sy < rows; ++sy) {
                if (pass) idx[(uint64_t)tr * r + sy] = (uint32_t)at;
                for (k = m->tile_row_start[tr]; k < m->tile_row_start[tr + 1]; ++k)
                    for (sx = 0; sx < r && (uint64_t)m->tile_col[k] * r + sx < rows; ++sx, ++at)
                        if (pass) {
                            idx[rows + 1 + at] = m->tile_col[k] * r + sx;
                            src[at].k = k;
                            src[at].sy = sy;
                            src[at].sx = sx;
                        }
            }
        if (pass) break;
        count = at;
        /* the shaders index with 32-bit ints */
        if (count > 0x7FFFFFFFu - (size_t)rows - 1 || (uint64_t)rows * s > 0x7FFFFFFFu) return RAD_ERROR_LIMIT;
        idx = (uint32_t *)rad__calloc(hooks, (size_t)rows + 1 + count, sizeof(uint32_t));
        src = (rad__tile_src *)rad__calloc(hooks, count ? count : 1, sizeof *src);
        if (!idx || !src) {
            rad__free(hooks, idx);
            rad__free(hooks, src);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
    }
    idx[rows] = (uint32_t)count;
    *side = s;
    *rows_out = rows;
    *count_out = (uint32_t)count;
    *idx_out = idx;
    *src_out = src;
    return RAD_OK;
}

uint32_t rad__tiles_pack(const uint32_t *idx, uint32_t rows, uint32_t L, uint32_t s, rad__tile_range *out,
                         uint32_t *end, uint32_t *slices)
{
    uint32_t tr, n = 0, cur = 0, k0 = 0, first = 0, last = 0, ns = 0, j, sl;
    for (tr = 0; tr <= rows; ++tr) {
        uint32_t cnt = tr < rows ? idx[tr + 1] - idx[tr] : 0, k = tr < rows ? idx[tr] : 0;
        /* close the open run at the end, or when this row does not fit in it but fits in a
         * run of its own */
        if (cur && (tr == rows || (cur + cnt > L && cnt <= L))) {
            if (out) {
                out[n].k0 = k0;
                out[n].count = cur;
                out[n].row0 = first;
                out[n].rows = last + 1 - first;
            }
            ++n;
            cur = 0;
        }
        while (cnt) {
            uint32_t take = cnt < L - cur ? cnt : L - cur;
            if (!cur) {
                k0 = k;
                first = tr;
            }
            last = tr;
            cur += take;
            cnt -= take;
            k += take;
            if (cur == L) {
                if (out) {
                    out[n].k0 = k0;
                    out[n].count = cur;
                    out[n].row0 = first;
                    out[n].rows = last + 1 - first;
                }
                ++n;
                cur = 0;
            }
        }
    }
    if (!out) return n;
    for (j = 0; j < n; ++j) { /* runs come in row order: greedy colouring is enough */
        for (sl = 0; sl < ns && end[sl] > out[j].row0; ++sl) {}
        if (sl == ns) ++ns;
        end[sl] = out[j].row0 + out[j].rows;
        out[j].slice = sl;
        out[j].row0 *= s / 4;
        out[j].rows *= s / 4;
    }
    *slices = ns;
    return n;
}
