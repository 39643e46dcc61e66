/* compress.c - the paper's storage of S (section 2.2): outliers, log scaling to 8 bits,
 * symmetric reordering, BC1 blocks; and the reference decode/multiply of that storage. */
#include "bc1.h"
#include "internal.h"
#include "reorder.h"

#include <math.h>
#include <string.h>

#define RAD__DEFAULT_SHIFT 8.0f
#define RAD__ZERO_LEVEL 8u        /* BC1's smallest non-zero 5-bit endpoint level */
#define RAD__DEFAULT_OUTLIER_FRACTION 0.005f
#define RAD__HIST_BINS 65536u     /* positive float bits >> 15: ~1/256 relative resolution */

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

void rad__compressed_free(const rad_hooks *hooks, rad__compressed *c)
{
    rad__free(hooks, c->perm);
    rad__free(hooks, c->row_scale);
    rad__free(hooks, c->blocks);
    rad__free(hooks, c->outliers);
    rad__free(hooks, c->tile_row_start);
    rad__free(hooks, c->tile_col);
    memset(c, 0, sizeof *c);
}

/* ------------------------------------------------------------ block-sparse storage */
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
static void rad__compressed_view(const rad__compressed *c, uint32_t n, rad_matrix *m)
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
static rad_result rad__compress_sparsify(const rad_hooks *hooks, rad__compressed *c, uint32_t tile)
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

/* Histogram key of a positive float: its bits are monotone in its value. */
static uint32_t rad__hkey(float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    return u >> 15;
}

static float rad__hkey_floor(uint32_t key)
{
    uint32_t u = key << 15;
    float f;
    memcpy(&f, &u, 4);
    return f;
}

static float rad__entry_max(const float *const S[3], size_t e)
{
    float m = S[0][e];
    if (S[1][e] > m) m = S[1][e];
    if (S[2][e] > m) m = S[2][e];
    return m;
}

static float rad__entry(const rad_bake *b, size_t e)
{
    return rad__entry_max((const float *const *)b->S, e);
}

/* Threshold on the entry magnitude (largest channel): entries strictly above are outliers.
 * Works on three n x n planes so the BC4 evaluation (luma.c) shares it. */
rad_result rad__outlier_threshold(const rad_hooks *hooks, uint32_t n, const float *const S[3], uint32_t mode,
                                  float value, float *t)
{
    size_t nn = (size_t)n * n, e;
    double *hist, total = 0.0, target, acc = 0.0;
    uint32_t k;
    if (!t || (n && (!S || !S[0] || !S[1] || !S[2]))) return RAD_ERROR_INVALID_ARGUMENT;
    if (mode == RAD_OUTLIERS_NONE) {
        *t = 3.4e38f;
        return RAD_OK;
    }
    if (mode == RAD_OUTLIERS_ABSOLUTE) {
        if (!(value >= 0.0f)) return RAD_ERROR_INVALID_ARGUMENT;
        *t = value;
        return RAD_OK;
    }
    if (mode == RAD_OUTLIERS_DEFAULT) {
        mode = RAD_OUTLIERS_ENTRIES;
        value = RAD__DEFAULT_OUTLIER_FRACTION;
    }
    if (mode != RAD_OUTLIERS_ENTRIES && mode != RAD_OUTLIERS_ENERGY) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(value >= 0.0f && value <= 1.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    *t = 3.4e38f;
    if (value == 0.0f) return RAD_OK;
    hist = (double *)rad__calloc(hooks, RAD__HIST_BINS, sizeof(double));
    if (!hist) return RAD_ERROR_OUT_OF_MEMORY;
    for (e = 0; e < nn; ++e) {
        float m = rad__entry_max(S, e);
        double w;
        if (!(m > 0.0f)) continue;
        w = mode == RAD_OUTLIERS_ENTRIES ? 1.0 : (double)S[0][e] + S[1][e] + S[2][e];
        hist[rad__hkey(m)] += w;
        total += w;
    }
    /* ENTRIES counts against all n^2 entries (zeros included), ENERGY against the sum. */
    target = value * (mode == RAD_OUTLIERS_ENTRIES ? (double)nn : total);
    /* Walk down from the largest bin until the kept mass reaches the target; the bin's lower
     * edge makes the count slightly >= target. */
    for (k = RAD__HIST_BINS; k-- > 0;) {
        if (hist[k] == 0.0) continue;
        acc += hist[k];
        if (acc >= target) {
            *t = nextafterf(k ? rad__hkey_floor(k) : 0.0f, 0.0f);
            break;
        }
    }
    rad__free(hooks, hist);
    return RAD_OK;
}

typedef struct rad__qctx {
    const rad_bake *b;
    float t, ref[3], shift;
    uint32_t z;
    uint8_t *q; /* n*n*3 original order */
} rad__qctx;

static void rad__quantise_rows(void *vctx, size_t begin, size_t end)
{
    const rad__qctx *c = (const rad__qctx *)vctx;
    size_t n = c->b->patches.n, i, j;
    int k;
    for (i = begin; i < end; ++i)
        for (j = 0; j < n; ++j) {
            size_t e = i * n + j;
            int outlier = rad__entry(c->b, e) > c->t;
            for (k = 0; k < 3; ++k) {
                float v = outlier ? 0.0f : c->b->S[k][e];
                float q = rad_log_encode(v, c->ref[k], c->shift, c->z);
                c->q[3 * e + k] = (uint8_t)(q + 0.5f);
            }
        }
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
static void rad__zero_floor_tiles(uint8_t *tex, uint32_t n4, uint32_t tile, uint32_t z)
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

rad_result rad__compress(rad_bake *b, const rad_compress_desc *d, rad_progress_fn progress,
                         void *progress_user)
{
    rad__compressed *c = &b->comp;
    uint32_t n = b->patches.n, n4, i, j;
    size_t nn, e, nout = 0, tex_bytes, nblocks;
    float t, shift;
    uint8_t *q = NULL, *tex = NULL;
    rad_result r;
    rad__qctx qc;
    int k, reorder;
    uint32_t tile;
    if (!d || d->format != RAD_FORMAT_BC1) return RAD_ERROR_INVALID_ARGUMENT;
    tile = d->tile_size ? d->tile_size : RAD__TILE_DEFAULT;
    if (tile < 4u || tile % 4u || tile > RAD__TILE_MAX) return RAD_ERROR_INVALID_ARGUMENT;
    if (!b->S[0]) return RAD_ERROR_NO_MATRIX;
    shift = d->shift == 0.0f ? RAD__DEFAULT_SHIFT : d->shift;
    if (!(shift > 0.0f && shift <= 80.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->quality > RAD_BC1_LEVEL_MAX) return RAD_ERROR_INVALID_ARGUMENT;
    reorder = d->reorder == RAD_REORDER_DEFAULT ? RAD_REORDER_CHAIN : (int)d->reorder;
    if (reorder < RAD_REORDER_NONE || reorder > RAD_REORDER_SKETCH) return RAD_ERROR_INVALID_ARGUMENT;
    if (progress && progress("compress", 0.0, progress_user)) return RAD_ERROR_CANCELLED;
    rad__compressed_free(&b->hooks, c);
    nn = (size_t)n * n;
    n4 = (n + 3u) & ~3u;
    if (!rad__mul_size((size_t)n4 * n4, 3, &tex_bytes)) return RAD_ERROR_LIMIT;
    nblocks = (size_t)(n4 / 4) * (n4 / 4);

    r = rad__outlier_threshold(&b->hooks, n, (const float *const *)b->S, d->outlier_mode, d->outlier_value, &t);
    if (r) return r;
    for (e = 0; e < nn; ++e)
        if (rad__entry(b, e) > t) nout++;
    c->outliers = (rad_outlier *)rad__calloc(&b->hooks, nout ? nout : 1, sizeof(rad_outlier));
    c->perm = (uint32_t *)rad__calloc(&b->hooks, n, sizeof(uint32_t));
    c->row_scale = (float *)rad__calloc(&b->hooks, n, 3 * sizeof(float));
    c->blocks = (uint8_t *)rad__calloc(&b->hooks, nblocks, 8);
    q = (uint8_t *)rad__calloc(&b->hooks, nn, 3);
    if (!c->outliers || !c->perm || !c->row_scale || !c->blocks || !q) { r = RAD_ERROR_OUT_OF_MEMORY; goto fail; }
    c->block_bytes = nblocks * 8;
    c->n4 = n4;
    c->zero_level = RAD__ZERO_LEVEL;
    c->outlier_mode = d->outlier_mode;
    c->outlier_value = d->outlier_value;

    /* Outliers (original indices) and the dense reference per channel. */
    memset(&qc, 0, sizeof qc);
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            e = (size_t)i * n + j;
            if (rad__entry(b, e) > t) {
                rad_outlier *o = &c->outliers[c->outlier_count++];
                o->row = i;
                o->col = j;
                for (k = 0; k < 3; ++k) o->rgb[k] = b->S[k][e];
            } else {
                for (k = 0; k < 3; ++k)
                    if (b->S[k][e] > qc.ref[k]) qc.ref[k] = b->S[k][e];
            }
        }
    for (k = 0; k < 3; ++k)
        if (!(qc.ref[k] > 0.0f)) qc.ref[k] = 1.0f; /* channel all zero or all outliers */
    qc.b = b;
    qc.t = t;
    qc.shift = shift;
    qc.z = RAD__ZERO_LEVEL;
    qc.q = q;
    rad__parallel_for(&b->hooks, rad__quantise_rows, &qc, n);
    if (progress && progress("compress", 0.2, progress_user)) { r = RAD_ERROR_CANCELLED; goto fail; }

    /* Symmetric permutation on the 8-bit matrix (what the blocks will see). */
    {
        rad__reorder_input in;
        memset(&in, 0, sizeof in);
        in.n = n;
        in.pos = b->patches.pos;
        in.axis = b->patches.axis;
        in.values = q;
        in.channels = 3;
        in.block = 4;
        r = rad__reorder(&b->hooks, reorder, &in, c->perm);
        if (r) goto fail;
        if (!rad__perm_valid(n, c->perm)) { r = RAD_ERROR_INVALID_ARGUMENT; goto fail; }
    }
    if (progress && progress("compress", 0.5, progress_user)) { r = RAD_ERROR_CANCELLED; goto fail; }

    tex = (uint8_t *)rad__calloc(&b->hooks, tex_bytes, 1);
    if (!tex) { r = RAD_ERROR_OUT_OF_MEMORY; goto fail; }
    for (i = 0; i < n; ++i) {
        const uint8_t *src = q + (size_t)c->perm[i] * n * 3;
        uint8_t *dst = tex + (size_t)i * n4 * 3;
        for (j = 0; j < n; ++j) memcpy(dst + 3 * j, src + 3 * (size_t)c->perm[j], 3);
    }
    rad__zero_floor_tiles(tex, n4, tile, RAD__ZERO_LEVEL);
    c->floor_tile = tile;
    r = rad__bc1_encode_image(&b->hooks, tex, n4, n4, (int)d->quality, c->blocks);
    if (r) goto fail;
    if (progress && progress("compress", 0.9, progress_user)) { r = RAD_ERROR_CANCELLED; goto fail; }

    /* Row scales: log-domain errors bias the decoded values upward (E[e^d] > 1) and leave
     * each row's sum off by a few percent; scaling dense row i by true/decoded sum restores
     * the response to uniform light exactly, at 12 bytes per patch. Then the measured errors:
     * 8-bit log levels over the dense texels, and S as decoded (scaled, with outliers). */
    {
        double *tsum = (double *)rad__calloc(&b->hooks, (size_t)n * 3, sizeof(double));
        double *dsum = (double *)rad__calloc(&b->hooks, (size_t)n * 3, sizeof(double));
        double se = 0.0, num = 0.0, den = 0.0;
        size_t cnt = 0, bx, by, nb = n4 / 4;
        int pass;
        if (!tsum || !dsum) {
            rad__free(&b->hooks, tsum);
            rad__free(&b->hooks, dsum);
            r = RAD_ERROR_OUT_OF_MEMORY;
            goto fail;
        }
        for (pass = 0; pass < 2; ++pass)
            for (by = 0; by < nb; ++by)
                for (bx = 0; bx < nb; ++bx) {
                    float px[48];
                    int tt;
                    rad__bc1_decode_block(c->blocks + 8 * (by * nb + bx), RAD_BC1_DECODE_EXACT, px);
                    for (tt = 0; tt < 16; ++tt) {
                        size_t row = 4 * by + (size_t)(tt / 4), col = 4 * bx + (size_t)(tt % 4);
                        size_t oi, oj;
                        int outl;
                        if (row >= n || col >= n) continue;
                        oi = c->perm[row];
                        oj = c->perm[col];
                        outl = rad__entry(b, oi * n + oj) > t;
                        for (k = 0; k < 3; ++k) {
                            double s = b->S[k][oi * n + oj];
                            double dec = rad_log_decode(px[3 * tt + k], qc.ref[k], shift, RAD__ZERO_LEVEL);
                            if (pass == 0) {
                                double dv = px[3 * tt + k] - (double)tex[(row * n4 + col) * 3 + k];
                                se += dv * dv;
                                if (!outl) {
                                    tsum[3 * oi + k] += s;
                                    dsum[3 * oi + k] += dec;
                                }
                            } else {
                                dec = outl ? s : dec * c->row_scale[3 * oi + k];
                                num += (dec - s) * (dec - s);
                                den += s * s;
                            }
                        }
                        if (pass == 0) cnt += 3;
                    }
                    if (pass == 0 && by == nb - 1 && bx == nb - 1)
                        for (e = 0; e < (size_t)n * 3; ++e)
                            c->row_scale[e] = dsum[e] > 0.0 ? (float)(tsum[e] / dsum[e]) : 1.0f;
                }
        rad__free(&b->hooks, tsum);
        rad__free(&b->hooks, dsum);
        b->info.log_rmse = cnt ? sqrt(se / cnt) : 0.0;
        b->info.s_rel_rmse = den > 0.0 ? sqrt(num / den) : 0.0;
    }
    rad__free(&b->hooks, tex);
    tex = NULL;
    rad__free(&b->hooks, q);
    q = NULL;
    if (!d->dense) {
        r = rad__compress_sparsify(&b->hooks, c, tile);
        if (r) goto fail;
    }
    c->format = RAD_FORMAT_BC1;
    b->info.format = RAD_FORMAT_BC1;
    b->info.outlier_count = c->outlier_count;
    b->info.shift = shift;
    for (k = 0; k < 3; ++k) b->info.log_ref[k] = qc.ref[k];
    b->info.reorder = (uint32_t)reorder;
    b->info.quality = d->quality;
    b->info.bytes_matrix = rad__compressed_bytes(n, c);
    b->info.tile_size = c->tile_row_start ? c->tile_size : 0u;
    b->info.tiles_stored = c->tile_row_start ? c->tile_count : 0u;
    if (c->tile_row_start) {
        uint64_t T = rad__tiles_side(n4, c->tile_size);
        b->info.tiles_total = T * T > 0xffffffffu ? 0xffffffffu : (uint32_t)(T * T); /* info only: saturates */
    } else {
        b->info.tiles_total = 0u;
    }
    if (!d->keep_float) {
        for (k = 0; k < 3; ++k) {
            rad__free(&b->hooks, b->S[k]);
            b->S[k] = NULL;
        }
        b->info.bytes_s = 0;
    }
    if (progress && progress("compress", 1.0, progress_user)) return RAD_ERROR_CANCELLED;
    return RAD_OK;
fail:
    rad__free(&b->hooks, tex);
    rad__free(&b->hooks, q);
    rad__compressed_free(&b->hooks, c);
    return r;
}

rad_result rad__compressed_decode(const rad_hooks *hooks, uint32_t n, const rad__compressed *c,
                                  const float ref[3], float shift, float *planes[3])
{
    size_t nb = c->n4 / 4, by, s, j, runs, bx0, len;
    rad_matrix m;
    int k;
    (void)hooks;
    rad__compressed_view(c, n, &m);
    /* missing tiles decode to 0 */
    for (k = 0; k < 3; ++k) memset(planes[k], 0, (size_t)n * n * sizeof(float));
    for (by = 0; by < nb; ++by) {
        runs = rad__bc1_row_runs(&m, by);
        for (s = 0; s < runs; ++s) {
            const uint8_t *run = rad__bc1_row_run(&m, by, s, &bx0, &len);
            for (j = 0; j < len && bx0 + j < nb; ++j) {
                float px[48];
                size_t bx = bx0 + j;
                int tt;
                rad__bc1_decode_block(run + 8 * j, RAD_BC1_DECODE_EXACT, px);
                for (tt = 0; tt < 16; ++tt) {
                    size_t row = 4 * by + (size_t)(tt / 4), col = 4 * bx + (size_t)(tt % 4);
                    if (row >= n || col >= n) continue;
                    for (k = 0; k < 3; ++k)
                        planes[k][(size_t)c->perm[row] * n + c->perm[col]] =
                            rad_log_decode(px[3 * tt + k], ref[k], shift, c->zero_level) *
                            c->row_scale[3 * (size_t)c->perm[row] + (size_t)k];
                }
            }
        }
    }
    return RAD_OK;
}

/* Reference y = S x for a BC1 matrix view under a given decoder, exp per texel, double sums. */
rad_result rad__bc1_multiply_reference_ex(const rad_matrix *m, int decoder, const float *x, double *y)
{
    size_t n = m->n, nb, by, o, s, j, runs, bx0, len;
    if (!m->blocks || !m->perm || m->n4 < n || m->n4 % 4 || (m->outlier_count && !m->outliers))
        return RAD_ERROR_INVALID_ARGUMENT;
    nb = m->n4 / 4;
    if (m->tile_row_start) {
        rad_result r = rad__tiles_check(m->n4, m->tile_size, m->tile_count, m->tile_row_start, m->tile_col,
                                        m->block_bytes);
        if (r) return r;
    } else if (m->block_bytes != nb * nb * 8) {
        return RAD_ERROR_SIZE_MISMATCH;
    }
    memset(y, 0, n * 3 * sizeof(double));
    for (by = 0; by < nb; ++by) {
        runs = rad__bc1_row_runs(m, by);
        for (s = 0; s < runs; ++s) { /* block-sparse: only the stored tiles of this tile row */
            const uint8_t *run = rad__bc1_row_run(m, by, s, &bx0, &len);
            for (j = 0; j < len && bx0 + j < nb; ++j) {
                float px[48];
                size_t bx = bx0 + j;
                int tt, k;
                rad__bc1_decode_block(run + 8 * j, decoder, px);
                for (tt = 0; tt < 16; ++tt) {
                    size_t row = 4 * by + (size_t)(tt / 4), col = 4 * bx + (size_t)(tt % 4), oi, oj;
                    if (row >= n || col >= n) continue;
                    oi = m->perm[row];
                    oj = m->perm[col];
                    for (k = 0; k < 3; ++k)
                        y[3 * oi + k] += (double)rad_log_decode(px[3 * tt + k], m->log_ref[k], m->shift, m->zero_level) *
                                         x[3 * oj + k] * (m->row_scale ? m->row_scale[3 * oi + k] : 1.0f);
                }
            }
        }
    }
    for (o = 0; o < m->outlier_count; ++o) {
        const rad_outlier *ol = &m->outliers[o];
        int k;
        if (ol->row >= n || ol->col >= n) return RAD_ERROR_BAD_INDEX;
        for (k = 0; k < 3; ++k) y[3 * (size_t)ol->row + k] += (double)ol->rgb[k] * x[3 * (size_t)ol->col + k];
    }
    return RAD_OK;
}

rad_result rad__bc1_multiply_reference(const rad_matrix *m, const float *x, double *y)
{
    return rad__bc1_multiply_reference_ex(m, RAD_BC1_DECODE_EXACT, x, y);
}

rad_result rad_bake_compress(const rad_bake *src, const rad_compress_desc *d, rad_bake **out)
{
    size_t size = 0;
    void *buf;
    rad_result r;
    if (!src || !d || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if (!src->S[0]) return RAD_ERROR_NO_MATRIX;
    if (d->format == RAD_FORMAT_BC1 && d->quality > RAD_BC1_LEVEL_MAX) return RAD_ERROR_INVALID_ARGUMENT;
    /* A deep copy through the file format: one well-tested path for every field. */
    r = rad_bake_save_memory(src, NULL, 0, &size);
    if (r) return r;
    buf = rad__alloc(&src->hooks, size);
    if (!buf) return RAD_ERROR_OUT_OF_MEMORY;
    r = rad_bake_save_memory(src, buf, size, &size);
    if (!r) r = rad_bake_load_memory(buf, size, &src->hooks, out);
    rad__free(&src->hooks, buf);
    if (r) return r;
    if (d->format == RAD_FORMAT_FLOAT) return RAD_OK;
    r = rad__compress(*out, d, NULL, NULL);
    if (r) {
        rad_bake_destroy(*out);
        *out = NULL;
    }
    return r;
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
