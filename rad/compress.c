/* compress.c - the paper's storage of S (section 2.2): outliers split out, the rest log-scaled
 * to 8 bits (logscale.c), rows and columns permuted together (reorder.c), BC1 blocks (bc1.c),
 * stored dense or block-sparse (sparse.c); and the reference decode/multiply of that storage. */
#include "bc1.h"
#include "internal.h"
#include "reorder.h"

#include <math.h>
#include <string.h>

#define RAD__DEFAULT_SHIFT 8.0f
#define RAD__ZERO_LEVEL 8u        /* BC1's smallest non-zero 5-bit endpoint level */
#define RAD__DEFAULT_OUTLIER_FRACTION 0.005f
#define RAD__HIST_BINS 65536u     /* positive float bits >> 15: ~1/256 relative resolution */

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

/* ------------------------------------------------------------ outliers */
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

float rad__entry_max(const float *const S[3], size_t e)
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
 * Works on three n x n planes so the BC4 evaluation (experiments/luma.c) shares it. */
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

/* ------------------------------------------------------------ the pipeline */
rad_result rad__compress(rad_bake *b, const rad_compress_desc *d, rad_progress_fn progress,
                         void *progress_user)
{
    rad__compressed *c = &b->comp;
    uint32_t n = b->patches.n, n4, i, j;
    size_t nn, e, nout = 0, tex_bytes, nblocks;
    float t, shift;
    uint8_t *q = NULL, *tex = NULL;
    rad_result r;
    float ref[3] = {0.0f, 0.0f, 0.0f};
    int k, reorder;
    uint32_t tile, quality;
    if (!d || d->format != RAD_FORMAT_BC1) return RAD_ERROR_INVALID_ARGUMENT;
    tile = d->tile_size ? d->tile_size : RAD__TILE_DEFAULT;
    if (tile < 4u || tile % 4u || tile > RAD__TILE_MAX) return RAD_ERROR_INVALID_ARGUMENT;
    if (!b->S[0]) return RAD_ERROR_NO_MATRIX;
    shift = d->shift == 0.0f ? RAD__DEFAULT_SHIFT : d->shift;
    if (!(shift > 0.0f && shift <= 80.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->quality > RAD_QUALITY_BEST) return RAD_ERROR_INVALID_ARGUMENT;
    quality = d->quality == RAD_QUALITY_DEFAULT ? RAD_QUALITY_NORMAL : d->quality;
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
                    if (b->S[k][e] > ref[k]) ref[k] = b->S[k][e];
            }
        }
    for (k = 0; k < 3; ++k)
        if (!(ref[k] > 0.0f)) ref[k] = 1.0f; /* channel all zero or all outliers */
    rad__log_quantise(&b->hooks, n, (const float *const *)b->S, t, ref, shift, RAD__ZERO_LEVEL, q);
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
    rad__free(&b->hooks, q); /* the permuted texture replaces it: 3 n^2 bytes less at the encode */
    q = NULL;
    rad__zero_floor_tiles(tex, n4, tile, RAD__ZERO_LEVEL);
    c->floor_tile = tile;
    r = rad__bc1_encode_image(&b->hooks, tex, n4, n4, (int)(quality - RAD_QUALITY_FAST), c->blocks);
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
                            double dec = rad_log_decode(px[3 * tt + k], ref[k], shift, RAD__ZERO_LEVEL);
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
        r = rad__tiles_sparsify(&b->hooks, c, tile);
        if (r) goto fail;
    }
    c->format = RAD_FORMAT_BC1;
    b->info.format = RAD_FORMAT_BC1;
    b->info.outlier_count = c->outlier_count;
    b->info.shift = shift;
    for (k = 0; k < 3; ++k) b->info.log_ref[k] = ref[k];
    b->info.reorder = (uint32_t)reorder;
    b->info.quality = quality;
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
    rad_compress_desc keep;
    rad_bake *b;
    rad_result r;
    int k;
    if (!src || !d || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if (!src->S[0]) return RAD_ERROR_NO_MATRIX;
    if (d->format == RAD_FORMAT_BC1 && d->quality > RAD_QUALITY_BEST) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->format == RAD_FORMAT_FLOAT) return rad__bake_clone(src, 1, 1, out);
    if (d->format != RAD_FORMAT_BC1) return RAD_ERROR_INVALID_ARGUMENT;
    /* Everything but the float and compressed S is copied; the compressor reads the source's
     * planes in place (borrowed, never written or freed here). */
    r = rad__bake_clone(src, 0, 0, out);
    if (r) return r;
    b = *out;
    for (k = 0; k < 3; ++k) b->S[k] = src->S[k];
    keep = *d;
    keep.keep_float = 1;
    r = rad__compress_target(b, &keep, NULL, NULL);
    for (k = 0; k < 3; ++k) b->S[k] = NULL;
    if (!r && d->keep_float) {
        size_t nn = (size_t)b->patches.n * b->patches.n;
        for (k = 0; k < 3 && !r; ++k) {
            b->S[k] = (float *)rad__alloc(&b->hooks, nn * sizeof(float));
            if (!b->S[k]) r = RAD_ERROR_OUT_OF_MEMORY;
            else memcpy(b->S[k], src->S[k], nn * sizeof(float));
        }
    }
    if (!r && !d->keep_float) b->info.bytes_s = 0;
    if (r) {
        rad_bake_destroy(b);
        *out = NULL;
    }
    return r;
}
