/* luma.c - S as one BC4 luminance matrix with per-column chroma and per-row sum scales
 * (experiment; see luma.h). Outlier rule, log scaling and permutation follow compress.c. */
#include "luma.h"
#include "reorder.h"

#include <math.h>
#include <string.h>

#define RAD__LUMA_TABLE 8926u        /* 35 * 255 + 1: the 1/35-level grid of BC4 palettes */

/* ------------------------------------------------------------ helpers */
static float rad__luma_entry(const float *const S[3], size_t e)
{
    float m = S[0][e];
    if (S[1][e] > m) m = S[1][e];
    if (S[2][e] > m) m = S[2][e];
    return m;
}

rad_result rad__luma_outlier_threshold(const rad_hooks *hooks, uint32_t n, const float *const S[3],
                                       uint32_t mode, float value, float *t)
{
    return rad__outlier_threshold(hooks, n, S, mode, value, t); /* the same rule as compress.c */
}

void rad__luma_free(const rad_hooks *hooks, rad__luma *m)
{
    if (!m) return;
    rad__free(hooks, m->perm);
    rad__free(hooks, m->chroma);
    rad__free(hooks, m->row_scale);
    rad__free(hooks, m->tile_chroma);
    rad__free(hooks, m->blocks);
    rad__free(hooks, m->outliers);
    memset(m, 0, sizeof *m);
}

void rad__luma_tile_factors(const rad__luma *m, float *out)
{
    size_t t, nt2;
    if (!m || !out) return;
    if (!m->tile || !m->tiles || !m->tile_chroma) {
        out[0] = out[1] = out[2] = 1.0f;
        return;
    }
    nt2 = (size_t)m->tiles * m->tiles;
    for (t = 0; t < nt2; ++t) {
        double u = m->tile_range[0] + m->tile_chroma[2 * t] / 255.0 * (m->tile_range[1] - m->tile_range[0]);
        double v = m->tile_range[2] + m->tile_chroma[2 * t + 1] / 255.0 * (m->tile_range[3] - m->tile_range[2]);
        out[3 * t] = (float)exp(u);
        out[3 * t + 1] = 1.0f;
        out[3 * t + 2] = (float)exp(v);
    }
}

/* Tile chroma lookup during the build: tile of original index i is ti[i]; g has nt^2 * 3. */
typedef struct rad__luma_tl {
    uint32_t nt;
    const uint32_t *ti;
    const float *g;
} rad__luma_tl;

static double rad__luma_g(const rad__luma_tl *tl, size_t i, size_t j, int c)
{
    return tl->g ? (double)tl->g[((size_t)tl->ti[i] * tl->nt + tl->ti[j]) * 3 + (size_t)c] : 1.0;
}

/* L given row factors a (3n), column factors k (3n) and tile factors, dense entries only. */
static void rad__luma_fit_L(uint32_t n, const float *const S[3], float t, const double *a,
                            const double *k, const rad__luma_tl *tl, float *L)
{
    size_t i, j;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            size_t e = i * n + j;
            double num = 0.0, den = 0.0;
            int c;
            if (rad__luma_entry(S, e) > t) {
                L[e] = 0.0f;
                continue;
            }
            for (c = 0; c < 3; ++c) {
                double f = a[3 * i + c] * k[3 * j + c] * rad__luma_g(tl, i, j, c);
                num += (double)S[c][e] * f;
                den += f * f;
            }
            L[e] = den > 0.0 && num > 0.0 ? (float)(num / den) : 0.0f;
        }
}

/* Normalises each triple so its mean over channels is 1 (all-zero triples become 1). */
static void rad__luma_normalise(uint32_t n, double *f)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        double m = (f[3 * i] + f[3 * i + 1] + f[3 * i + 2]) / 3.0;
        int c;
        for (c = 0; c < 3; ++c) f[3 * i + c] = m > 0.0 ? f[3 * i + c] / m : 1.0;
    }
}

/* Least-squares factor update: side 0 = column factors k (given a, L), 1 = row factors a. */
static void rad__luma_fit_factor(uint32_t n, const float *const S[3], float t, const float *L,
                                 const double *other, double *f, double *num, double *den, int side)
{
    size_t i, j;
    memset(num, 0, (size_t)n * 3 * sizeof(double));
    memset(den, 0, (size_t)n * 3 * sizeof(double));
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            size_t e = i * n + j, own = side ? i : j, oth = side ? j : i;
            double l = L[e];
            int c;
            if (l == 0.0 || rad__luma_entry(S, e) > t) continue;
            for (c = 0; c < 3; ++c) {
                double g = other[3 * oth + c] * l;
                num[3 * own + c] += (double)S[c][e] * g;
                den[3 * own + c] += g * g;
            }
        }
    for (i = 0; i < (size_t)n * 3; ++i)
        if (den[i] > 0.0) f[i] = num[i] / den[i];
    rad__luma_normalise(n, f);
}

#define RAD__LUMA_TILE_LOG_MAX 6.0 /* |ln ratio| clamp of the tile chroma */

/* Tile chroma: least-squares g per tile and channel given a, L, k; to log ratios against G,
 * 8-bit codes over the observed ranges; then L again given the decoded factors. */
static rad_result rad__luma_fit_tiles(const rad_hooks *hooks, uint32_t n, const float *const S[3], float t,
                                      const double *a, const double *k, rad__luma *m, const uint32_t *ti,
                                      float *g, float *L)
{
    size_t nt = m->tiles, nt2 = nt * nt, i, j, e;
    double *gn = (double *)rad__calloc(hooks, nt2 * 3, sizeof(double));
    double *gd = (double *)rad__calloc(hooks, nt2 * 3, sizeof(double));
    double *uv = (double *)rad__calloc(hooks, nt2 * 2, sizeof(double));
    rad__luma_tl tl;
    int pass, c;
    if (!gn || !gd || !uv) {
        rad__free(hooks, gn);
        rad__free(hooks, gd);
        rad__free(hooks, uv);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    tl.nt = (uint32_t)nt;
    tl.ti = ti;
    tl.g = g;
    for (pass = 0; pass < 3; ++pass) {
        double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
        memset(gn, 0, nt2 * 3 * sizeof(double));
        memset(gd, 0, nt2 * 3 * sizeof(double));
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                size_t tt = ((size_t)ti[i] * nt + ti[j]) * 3;
                e = i * n + j;
                if (L[e] == 0.0f || rad__luma_entry(S, e) > t) continue;
                for (c = 0; c < 3; ++c) {
                    double v = (double)L[e] * a[3 * i + (size_t)c] * k[3 * j + (size_t)c];
                    gn[tt + (size_t)c] += (double)S[c][e] * v;
                    gd[tt + (size_t)c] += v * v;
                }
            }
        for (e = 0; e < nt2; ++e) {
            double q[3];
            int ok = 1, h;
            for (c = 0; c < 3; ++c) {
                q[c] = gd[3 * e + (size_t)c] > 0.0 ? gn[3 * e + (size_t)c] / gd[3 * e + (size_t)c] : 0.0;
                if (!(q[c] > 0.0)) ok = 0;
            }
            for (h = 0; h < 2; ++h) {
                double u = ok ? log(q[2 * h] / q[1]) : 0.0;
                if (u < -RAD__LUMA_TILE_LOG_MAX) u = -RAD__LUMA_TILE_LOG_MAX;
                if (u > RAD__LUMA_TILE_LOG_MAX) u = RAD__LUMA_TILE_LOG_MAX;
                uv[2 * e + (size_t)h] = u;
                if (ok && u < lo[h]) lo[h] = u;
                if (ok && u > hi[h]) hi[h] = u;
            }
        }
        for (c = 0; c < 2; ++c) {
            if (lo[c] > hi[c]) lo[c] = hi[c] = 0.0;
            m->tile_range[2 * c] = (float)lo[c];
            m->tile_range[2 * c + 1] = (float)hi[c] > (float)lo[c] ? (float)hi[c] : (float)lo[c];
        }
        for (e = 0; e < nt2 * 2; ++e) {
            double lo_ = m->tile_range[2 * (e & 1)], w = m->tile_range[2 * (e & 1) + 1] - lo_, q;
            q = w > 0.0 ? (uv[e] - lo_) / w * 255.0 + 0.5 : 0.0;
            m->tile_chroma[e] = (uint8_t)(q < 0.0 ? 0.0 : q > 255.0 ? 255.0 : q);
        }
        rad__luma_tile_factors(m, g);
        rad__luma_fit_L(n, S, t, a, k, &tl, L);
    }
    rad__free(hooks, gn);
    rad__free(hooks, gd);
    rad__free(hooks, uv);
    return RAD_OK;
}

/* ------------------------------------------------------------ build */
rad_result rad__luma_build(const rad_hooks *hooks, const rad__luma_desc *d, rad__luma *m)
{
    uint32_t n, n4, z, a_, b_;
    size_t nn, tex_count, nblocks, e, i, j, nout = 0;
    float shift, t, ref = 0.0f;
    double *fa = NULL, *fk = NULL, *num = NULL, *den = NULL, *tsum = NULL, *dsum = NULL;
    float *L = NULL, *tex = NULL, *g = NULL;
    uint32_t *ti = NULL;
    uint8_t *q8 = NULL;
    rad__luma_tl tl;
    rad_result r = RAD_OK;
    int c, reorder;
    if (!d || !m) return RAD_ERROR_INVALID_ARGUMENT;
    memset(m, 0, sizeof *m);
    memset(&tl, 0, sizeof tl);
    n = d->n;
    if (n == 0 || !d->S[0] || !d->S[1] || !d->S[2]) return RAD_ERROR_INVALID_ARGUMENT;
    shift = d->shift == 0.0f ? RAD_LUMA_DEFAULT_SHIFT : d->shift;
    z = d->zero_level == 0 ? RAD_LUMA_ZERO_LEVEL : d->zero_level;
    if (!(shift > 0.0f && shift <= 80.0f) || z >= 255u) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->chroma < RAD_LUMA_CHROMA_MEAN || d->chroma > RAD_LUMA_CHROMA_ALS) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->level < 0 || d->level > RAD_BC4_LEVEL_MAX) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->chroma_tile && (d->chroma_tile % 4u || d->chroma_tile > 1024u)) return RAD_ERROR_INVALID_ARGUMENT;
    reorder = d->reorder == RAD_REORDER_DEFAULT ? RAD_REORDER_CHAIN : d->reorder;
    if (!d->perm && (reorder < RAD_REORDER_NONE || reorder > RAD_REORDER_SKETCH)) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->perm && !rad__perm_valid(n, d->perm)) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->outlier_threshold >= 0.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__mul_size(n, n, &nn)) return RAD_ERROR_LIMIT;
    n4 = (n + 3u) & ~3u;
    if (n4 < n || !rad__mul_size(n4, n4, &tex_count) || !rad__mul_size(tex_count, sizeof(float), &e))
        return RAD_ERROR_LIMIT;
    nblocks = tex_count / 16;
    t = d->outlier_threshold;
    for (e = 0; e < nn; ++e) {
        for (c = 0; c < 3; ++c) {
            float v = d->S[c][e];
            if (!rad__isfinite(v)) return RAD_ERROR_NONFINITE;
            if (v < 0.0f) return RAD_ERROR_INVALID_ARGUMENT;
        }
        if (rad__luma_entry(d->S, e) > t) nout++;
    }

    m->perm = (uint32_t *)rad__calloc(hooks, n, sizeof(uint32_t));
    m->chroma = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    m->row_scale = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    m->blocks = (uint8_t *)rad__calloc(hooks, nblocks, 8);
    m->outliers = (rad_outlier *)rad__calloc(hooks, nout ? nout : 1, sizeof(rad_outlier));
    fa = (double *)rad__calloc(hooks, n, 3 * sizeof(double));
    fk = (double *)rad__calloc(hooks, n, 3 * sizeof(double));
    num = (double *)rad__calloc(hooks, n, 3 * sizeof(double));
    den = (double *)rad__calloc(hooks, n, 3 * sizeof(double));
    tsum = (double *)rad__calloc(hooks, n, 3 * sizeof(double));
    dsum = (double *)rad__calloc(hooks, n, 3 * sizeof(double));
    L = (float *)rad__calloc(hooks, nn, sizeof(float));
    q8 = (uint8_t *)rad__calloc(hooks, nn, 1);
    if (!m->perm || !m->chroma || !m->row_scale || !m->blocks || !m->outliers || !fa || !fk || !num || !den ||
        !tsum || !dsum || !L || !q8) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    m->n = n;
    m->n4 = n4;
    m->zero_level = z;
    m->shift = shift;
    m->block_bytes = nblocks * 8;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            e = i * n + j;
            if (rad__luma_entry(d->S, e) > t) {
                rad_outlier *o = &m->outliers[m->outlier_count++];
                o->row = (uint32_t)i;
                o->col = (uint32_t)j;
                for (c = 0; c < 3; ++c) o->rgb[c] = d->S[c][e];
            }
        }

    /* Row and column factors, L. */
    for (e = 0; e < (size_t)n * 3; ++e) fa[e] = fk[e] = 1.0;
    if (d->chroma != RAD_LUMA_CHROMA_MEAN) {
        memset(num, 0, (size_t)n * 3 * sizeof(double));
        for (e = 0; e < nn; ++e) {
            if (rad__luma_entry(d->S, e) > t) continue;
            for (c = 0; c < 3; ++c) num[3 * (e % n) + (size_t)c] += d->S[c][e];
        }
        memcpy(fk, num, (size_t)n * 3 * sizeof(double));
        rad__luma_normalise(n, fk);
    }
    rad__luma_fit_L(n, d->S, t, fa, fk, &tl, L);
    if (d->chroma == RAD_LUMA_CHROMA_ALS) {
        uint32_t it, iters = d->chroma_iterations ? d->chroma_iterations : 4u;
        for (it = 0; it < iters; ++it) {
            rad__luma_fit_factor(n, d->S, t, L, fa, fk, num, den, 0);
            rad__luma_fit_factor(n, d->S, t, L, fk, fa, num, den, 1);
            rad__luma_fit_L(n, d->S, t, fa, fk, &tl, L);
        }
    }
    for (e = 0; e < (size_t)n * 3; ++e) m->chroma[e] = (float)fk[e];

    /* Permutation (on the 8-bit log L of the factor fit). */
    for (e = 0; e < nn; ++e) if (L[e] > ref) ref = L[e];
    if (!(ref > 0.0f)) ref = 1.0f;
    if (d->perm) {
        memcpy(m->perm, d->perm, (size_t)n * sizeof(uint32_t));
    } else {
        rad__reorder_input in;
        for (e = 0; e < nn; ++e) q8[e] = (uint8_t)(rad_log_encode(L[e], ref, shift, z) + 0.5f);
        memset(&in, 0, sizeof in);
        in.n = n;
        in.pos = d->pos;
        in.axis = d->axis;
        in.values = q8;
        in.channels = 1;
        r = rad__reorder(hooks, reorder, &in, m->perm);
        if (r) goto done;
        if (!rad__perm_valid(n, m->perm)) {
            r = RAD_ERROR_INVALID_ARGUMENT;
            goto done;
        }
    }

    /* Tile chroma in the permuted order. */
    if (d->chroma_tile) {
        m->tile = d->chroma_tile;
        m->tiles = (n4 + d->chroma_tile - 1u) / d->chroma_tile;
        m->tile_chroma = (uint8_t *)rad__calloc(hooks, (size_t)m->tiles * m->tiles, 2);
        g = (float *)rad__calloc(hooks, (size_t)m->tiles * m->tiles, 3 * sizeof(float));
        ti = (uint32_t *)rad__calloc(hooks, n, sizeof(uint32_t));
        if (!m->tile_chroma || !g || !ti) {
            r = RAD_ERROR_OUT_OF_MEMORY;
            goto done;
        }
        for (a_ = 0; a_ < n; ++a_) ti[m->perm[a_]] = a_ / m->tile;
        r = rad__luma_fit_tiles(hooks, n, d->S, t, fa, fk, m, ti, g, L);
        if (r) goto done;
        tl.nt = m->tiles;
        tl.ti = ti;
        tl.g = g;
    }

    /* The model's own error with float L and its own row scales (the floor of this storage). */
    {
        double se = 0.0, st = 0.0;
        int pass;
        ref = 0.0f;
        for (pass = 0; pass < 2; ++pass)
            for (i = 0; i < n; ++i)
                for (j = 0; j < n; ++j) {
                    int outl;
                    e = i * n + j;
                    outl = rad__luma_entry(d->S, e) > t;
                    if (pass == 0 && L[e] > ref) ref = L[e];
                    for (c = 0; c < 3; ++c) {
                        double s = d->S[c][e], v = (double)L[e] * m->chroma[3 * j + (size_t)c] * rad__luma_g(&tl, i, j, c);
                        if (pass == 0) {
                            if (outl) continue;
                            tsum[3 * i + (size_t)c] += s;
                            dsum[3 * i + (size_t)c] += v;
                        } else {
                            double rs = dsum[3 * i + (size_t)c] > 0.0 ? tsum[3 * i + (size_t)c] / dsum[3 * i + (size_t)c] : 1.0;
                            if (!outl) se += (rs * v - s) * (rs * v - s);
                            st += s * s;
                        }
                    }
                }
        m->model_rel_rmse = st > 0.0 ? sqrt(se / st) : 0.0;
    }
    if (!(ref > 0.0f)) ref = 1.0f;
    m->log_ref = ref;

    /* Log scaling: L becomes the unrounded level, q8 the rounded one. */
    for (e = 0; e < nn; ++e) {
        float q = rad_log_encode(L[e], ref, shift, z);
        L[e] = q;
        q8[e] = (uint8_t)(q + 0.5f);
    }

    tex = (float *)rad__calloc(hooks, tex_count, sizeof(float));
    if (!tex) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (a_ = 0; a_ < n; ++a_)
        for (b_ = 0; b_ < n; ++b_) {
            e = (size_t)m->perm[a_] * n + m->perm[b_];
            tex[(size_t)a_ * n4 + b_] = d->encode_float ? L[e] : (float)q8[e];
        }
    r = rad__bc4_encode_image(hooks, tex, n4, n4, d->level, m->blocks);
    if (r) goto done;

    /* Row scales and the measures (two passes over the decoded blocks). */
    memset(tsum, 0, (size_t)n * 3 * sizeof(double));
    memset(dsum, 0, (size_t)n * 3 * sizeof(double));
    {
        double se8 = 0.0, sef = 0.0, se = 0.0, st = 0.0;
        size_t nb = n4 / 4, bx, by;
        int pass;
        for (pass = 0; pass < 2; ++pass) {
            for (by = 0; by < nb; ++by)
                for (bx = 0; bx < nb; ++bx) {
                    float lev[16];
                    int tt;
                    rad__bc4_decode_block(m->blocks + 8 * (by * nb + bx), lev);
                    for (tt = 0; tt < 16; ++tt) {
                        size_t row = 4 * by + (size_t)(tt / 4), col = 4 * bx + (size_t)(tt % 4), oi, oj;
                        double dv;
                        int outl;
                        if (row >= n || col >= n) continue;
                        oi = m->perm[row];
                        oj = m->perm[col];
                        e = oi * n + oj;
                        outl = rad__luma_entry(d->S, e) > t;
                        dv = rad_log_decode(lev[tt], ref, shift, z);
                        if (pass == 0) {
                            se8 += ((double)lev[tt] - q8[e]) * ((double)lev[tt] - q8[e]);
                            sef += ((double)lev[tt] - L[e]) * ((double)lev[tt] - L[e]);
                        }
                        for (c = 0; c < 3; ++c) {
                            double s = d->S[c][e], v = dv * m->chroma[3 * oj + (size_t)c] * rad__luma_g(&tl, oi, oj, c);
                            if (pass == 0) {
                                if (outl) continue;
                                tsum[3 * oi + (size_t)c] += s;
                                dsum[3 * oi + (size_t)c] += v;
                            } else {
                                v = outl ? s : v * m->row_scale[3 * oi + (size_t)c];
                                se += (v - s) * (v - s);
                                st += s * s;
                            }
                        }
                    }
                }
            if (pass == 0)
                for (e = 0; e < (size_t)n * 3; ++e)
                    m->row_scale[e] = dsum[e] > 0.0 ? (float)(tsum[e] / dsum[e]) : 1.0f;
        }
        m->log_rmse = sqrt(se8 / (double)nn);
        m->log_rmse_float = sqrt(sef / (double)nn);
        m->s_rel_rmse = st > 0.0 ? sqrt(se / st) : 0.0;
    }
    m->bytes = (uint64_t)m->block_bytes + (uint64_t)m->outlier_count * sizeof(rad_outlier) +
               (uint64_t)n * (sizeof(uint32_t) + 6 * sizeof(float));
    if (m->tile) m->bytes += (uint64_t)m->tiles * m->tiles * 2 + sizeof m->tile_range;

done:
    rad__free(hooks, fa);
    rad__free(hooks, fk);
    rad__free(hooks, num);
    rad__free(hooks, den);
    rad__free(hooks, tsum);
    rad__free(hooks, dsum);
    rad__free(hooks, L);
    rad__free(hooks, q8);
    rad__free(hooks, tex);
    rad__free(hooks, g);
    rad__free(hooks, ti);
    if (r) rad__luma_free(hooks, m);
    return r;
}

/* ------------------------------------------------------------ decode, reference multiply */
static rad_result rad__luma_check(const rad__luma *m)
{
    if (!m || !m->blocks || !m->perm || !m->chroma || !m->row_scale || m->n == 0 || m->n4 < m->n ||
        m->n4 % 4 || m->block_bytes != (size_t)(m->n4 / 4) * (m->n4 / 4) * 8 || (m->outlier_count && !m->outliers))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (m->tile && (m->tile % 4u || !m->tile_chroma || m->tiles != (m->n4 + m->tile - 1u) / m->tile))
        return RAD_ERROR_INVALID_ARGUMENT;
    return RAD_OK;
}

/* Tile factors of texel (row, col) of the permuted matrix (the same arithmetic as
 * rad__luma_tile_factors). */
static void rad__luma_texel_g(const rad__luma *m, size_t row, size_t col, float g[3])
{
    size_t tt;
    double u, v;
    if (!m->tile) {
        g[0] = g[1] = g[2] = 1.0f;
        return;
    }
    tt = (row / m->tile) * m->tiles + col / m->tile;
    u = m->tile_range[0] + m->tile_chroma[2 * tt] / 255.0 * (m->tile_range[1] - m->tile_range[0]);
    v = m->tile_range[2] + m->tile_chroma[2 * tt + 1] / 255.0 * (m->tile_range[3] - m->tile_range[2]);
    g[0] = (float)exp(u);
    g[1] = 1.0f;
    g[2] = (float)exp(v);
}

rad_result rad__luma_decode(const rad__luma *m, float *const planes[3])
{
    size_t n, nb, bx, by;
    rad_result r = rad__luma_check(m);
    if (r) return r;
    if (!planes || !planes[0] || !planes[1] || !planes[2]) return RAD_ERROR_INVALID_ARGUMENT;
    n = m->n;
    nb = m->n4 / 4;
    for (by = 0; by < nb; ++by)
        for (bx = 0; bx < nb; ++bx) {
            float lev[16];
            int tt, c;
            rad__bc4_decode_block(m->blocks + 8 * (by * nb + bx), lev);
            for (tt = 0; tt < 16; ++tt) {
                size_t row = 4 * by + (size_t)(tt / 4), col = 4 * bx + (size_t)(tt % 4), oi, oj;
                float dv, g[3];
                if (row >= n || col >= n) continue;
                oi = m->perm[row];
                oj = m->perm[col];
                dv = rad_log_decode(lev[tt], m->log_ref, m->shift, m->zero_level);
                rad__luma_texel_g(m, row, col, g);
                for (c = 0; c < 3; ++c)
                    planes[c][oi * n + oj] = dv * m->chroma[3 * oj + (size_t)c] * g[c] * m->row_scale[3 * oi + (size_t)c];
            }
        }
    return RAD_OK;
}

rad_result rad__luma_multiply_reference(const rad__luma *m, const float *x, double *y)
{
    size_t n, nb, bx, by, o;
    rad_result r = rad__luma_check(m);
    if (r) return r;
    if (!x || !y) return RAD_ERROR_INVALID_ARGUMENT;
    n = m->n;
    nb = m->n4 / 4;
    for (o = 0; o < n; ++o)
        if (m->perm[o] >= n) return RAD_ERROR_BAD_INDEX;
    memset(y, 0, n * 3 * sizeof(double));
    for (by = 0; by < nb; ++by)
        for (bx = 0; bx < nb; ++bx) {
            float lev[16];
            int tt, c;
            rad__bc4_decode_block(m->blocks + 8 * (by * nb + bx), lev);
            for (tt = 0; tt < 16; ++tt) {
                size_t row = 4 * by + (size_t)(tt / 4), col = 4 * bx + (size_t)(tt % 4), oi, oj;
                double dv;
                float g[3];
                if (row >= n || col >= n) continue;
                oi = m->perm[row];
                oj = m->perm[col];
                dv = rad_log_decode(lev[tt], m->log_ref, m->shift, m->zero_level);
                rad__luma_texel_g(m, row, col, g);
                for (c = 0; c < 3; ++c)
                    y[3 * oi + (size_t)c] += dv * m->chroma[3 * oj + (size_t)c] * g[c] * x[3 * oj + (size_t)c];
            }
        }
    for (o = 0; o < n * 3; ++o) y[o] *= m->row_scale[o];
    for (o = 0; o < m->outlier_count; ++o) {
        const rad_outlier *ol = &m->outliers[o];
        int c;
        if (ol->row >= n || ol->col >= n) return RAD_ERROR_BAD_INDEX;
        for (c = 0; c < 3; ++c) y[3 * (size_t)ol->row + (size_t)c] += (double)ol->rgb[c] * x[3 * (size_t)ol->col + (size_t)c];
    }
    return RAD_OK;
}

/* ------------------------------------------------------------ fast CPU multiply */
struct rad__luma_cpu {
    rad_hooks hooks;
    uint32_t n, n4;
    uint8_t *blocks;
    uint32_t *perm;
    float *chroma;     /* 3n original order */
    float *row_scale;  /* 3n original order */
    rad_outlier *outliers;
    size_t outlier_count;
    float *table;      /* RAD__LUMA_TABLE: u35 palette value -> linear L */
    float *g;          /* tile factors, tiles^2 * 3 (one tile of all ones without tile chroma) */
    uint32_t tiles, tile_blocks; /* tiles per side; blocks per tile side (UINT32_MAX: none) */
    float *xk[3];      /* permuted, padded x * chroma, per channel */
    float *yp;         /* permuted output, 3 * n4 interleaved */
};

void rad__luma_cpu_destroy(rad__luma_cpu *c)
{
    rad_hooks hooks;
    int k;
    if (!c) return;
    hooks = c->hooks;
    rad__free(&hooks, c->blocks);
    rad__free(&hooks, c->perm);
    rad__free(&hooks, c->chroma);
    rad__free(&hooks, c->row_scale);
    rad__free(&hooks, c->outliers);
    rad__free(&hooks, c->table);
    rad__free(&hooks, c->g);
    for (k = 0; k < 3; ++k) rad__free(&hooks, c->xk[k]);
    rad__free(&hooks, c->yp);
    rad__free(&hooks, c);
}

rad_result rad__luma_cpu_create(const rad_hooks *hooks, const rad__luma *m, rad__luma_cpu **out)
{
    rad__luma_cpu *c;
    rad_hooks h;
    size_t k;
    rad_result r;
    if (!out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    r = rad__luma_check(m);
    if (r) return r;
    if (!rad__perm_valid(m->n, m->perm)) return RAD_ERROR_INVALID_ARGUMENT;
    for (k = 0; k < m->outlier_count; ++k)
        if (m->outliers[k].row >= m->n || m->outliers[k].col >= m->n) return RAD_ERROR_BAD_INDEX;
    if (hooks) h = *hooks;
    else memset(&h, 0, sizeof h);
    c = (rad__luma_cpu *)rad__calloc(&h, 1, sizeof *c);
    if (!c) return RAD_ERROR_OUT_OF_MEMORY;
    c->hooks = h;
    c->blocks = (uint8_t *)rad__alloc(&h, m->block_bytes);
    c->perm = (uint32_t *)rad__calloc(&h, m->n, sizeof(uint32_t));
    c->chroma = (float *)rad__calloc(&h, m->n, 3 * sizeof(float));
    c->row_scale = (float *)rad__calloc(&h, m->n, 3 * sizeof(float));
    c->outliers = (rad_outlier *)rad__calloc(&h, m->outlier_count ? m->outlier_count : 1, sizeof(rad_outlier));
    c->table = (float *)rad__calloc(&h, RAD__LUMA_TABLE, sizeof(float));
    c->tiles = m->tile ? m->tiles : 1u;
    c->tile_blocks = m->tile ? m->tile / 4u : UINT32_MAX;
    c->g = (float *)rad__calloc(&h, (size_t)c->tiles * c->tiles, 3 * sizeof(float));
    c->yp = (float *)rad__calloc(&h, m->n4, 3 * sizeof(float));
    for (k = 0; k < 3; ++k) c->xk[k] = (float *)rad__calloc(&h, m->n4, sizeof(float));
    if (!c->blocks || !c->perm || !c->chroma || !c->row_scale || !c->outliers || !c->table || !c->g || !c->yp || !c->xk[0] ||
        !c->xk[1] || !c->xk[2]) {
        rad__luma_cpu_destroy(c);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    memcpy(c->blocks, m->blocks, m->block_bytes);
    memcpy(c->perm, m->perm, (size_t)m->n * sizeof(uint32_t));
    memcpy(c->chroma, m->chroma, (size_t)m->n * 3 * sizeof(float));
    memcpy(c->row_scale, m->row_scale, (size_t)m->n * 3 * sizeof(float));
    if (m->outlier_count) memcpy(c->outliers, m->outliers, m->outlier_count * sizeof(rad_outlier));
    c->outlier_count = m->outlier_count;
    rad__luma_tile_factors(m, c->g);
    /* (float)k / 35 is the correctly rounded k/35, the same float as the spec palette's
     * (float)num / 7 or / 5 for the same real value: identical to the reference decode. */
    for (k = 0; k < RAD__LUMA_TABLE; ++k)
        c->table[k] = rad_log_decode((float)k / 35.0f, m->log_ref, m->shift, m->zero_level);
    c->n = m->n;
    c->n4 = m->n4;
    *out = c;
    return RAD_OK;
}

static void rad__luma_cpu_rows(void *vc, size_t begin, size_t end)
{
    const rad__luma_cpu *c = (const rad__luma_cpu *)vc;
    const float *tab = c->table;
    size_t nb = c->n4 / 4, by, bx;
    for (by = begin; by < end; ++by) {
        const uint8_t *blk = c->blocks + 8 * by * nb;
        const float *grow = c->g + (size_t)3 * c->tiles * (by / c->tile_blocks);
        double acc[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        int r, k;
        for (bx = 0; bx < nb;) {
            float fs[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
            size_t stop = bx + 64 < nb ? bx + 64 : nb;
            const float *g = grow + 3 * (bx / c->tile_blocks);
            uint32_t in_tile = (uint32_t)(bx % c->tile_blocks);
            for (; bx < stop; ++bx, blk += 8) {
                uint32_t r0 = blk[0], r1 = blk[1];
                uint64_t w = (uint64_t)blk[2] | (uint64_t)blk[3] << 8 | (uint64_t)blk[4] << 16 |
                             (uint64_t)blk[5] << 24 | (uint64_t)blk[6] << 32 | (uint64_t)blk[7] << 40;
                const float *x0 = c->xk[0] + 4 * bx, *x1 = c->xk[1] + 4 * bx, *x2 = c->xk[2] + 4 * bx;
                float lin[8];
                lin[0] = tab[35u * r0];
                lin[1] = tab[35u * r1];
                if (r0 > r1) {
                    lin[2] = tab[5u * (6u * r0 + r1)];
                    lin[3] = tab[5u * (5u * r0 + 2u * r1)];
                    lin[4] = tab[5u * (4u * r0 + 3u * r1)];
                    lin[5] = tab[5u * (3u * r0 + 4u * r1)];
                    lin[6] = tab[5u * (2u * r0 + 5u * r1)];
                    lin[7] = tab[5u * (r0 + 6u * r1)];
                } else {
                    lin[2] = tab[7u * (4u * r0 + r1)];
                    lin[3] = tab[7u * (3u * r0 + 2u * r1)];
                    lin[4] = tab[7u * (2u * r0 + 3u * r1)];
                    lin[5] = tab[7u * (r0 + 4u * r1)];
                    lin[6] = 0.0f;
                    lin[7] = tab[RAD__LUMA_TABLE - 1u];
                }
                for (r = 0; r < 4; ++r, w >>= 12) {
                    float v0 = lin[w & 7u], v1 = lin[(w >> 3) & 7u], v2 = lin[(w >> 6) & 7u], v3 = lin[(w >> 9) & 7u];
                    fs[r][0] += g[0] * ((v0 * x0[0] + v1 * x0[1]) + (v2 * x0[2] + v3 * x0[3]));
                    fs[r][1] += g[1] * ((v0 * x1[0] + v1 * x1[1]) + (v2 * x1[2] + v3 * x1[3]));
                    fs[r][2] += g[2] * ((v0 * x2[0] + v1 * x2[1]) + (v2 * x2[2] + v3 * x2[3]));
                }
                if (++in_tile == c->tile_blocks) {
                    in_tile = 0;
                    g += 3;
                }
            }
            for (r = 0; r < 4; ++r)
                for (k = 0; k < 3; ++k) acc[r][k] += fs[r][k];
        }
        for (r = 0; r < 4; ++r)
            for (k = 0; k < 3; ++k) c->yp[3 * (4 * by + (size_t)r) + (size_t)k] = (float)acc[r][k];
    }
}

rad_result rad__luma_cpu_multiply(rad__luma_cpu *c, const float *x, float *y)
{
    size_t a, o;
    if (!c || !x || !y) return RAD_ERROR_INVALID_ARGUMENT;
    for (a = 0; a < c->n; ++a) {
        size_t j = c->perm[a];
        c->xk[0][a] = x[3 * j] * c->chroma[3 * j];
        c->xk[1][a] = x[3 * j + 1] * c->chroma[3 * j + 1];
        c->xk[2][a] = x[3 * j + 2] * c->chroma[3 * j + 2];
    }
    rad__parallel_for(&c->hooks, rad__luma_cpu_rows, c, c->n4 / 4);
    for (a = 0; a < c->n; ++a) {
        size_t i = c->perm[a];
        y[3 * i] = c->yp[3 * a] * c->row_scale[3 * i];
        y[3 * i + 1] = c->yp[3 * a + 1] * c->row_scale[3 * i + 1];
        y[3 * i + 2] = c->yp[3 * a + 2] * c->row_scale[3 * i + 2];
    }
    for (o = 0; o < c->outlier_count; ++o) {
        const rad_outlier *ol = &c->outliers[o];
        float *dst = y + 3 * (size_t)ol->row;
        const float *src = x + 3 * (size_t)ol->col;
        dst[0] += ol->rgb[0] * src[0];
        dst[1] += ol->rgb[1] * src[1];
        dst[2] += ol->rgb[2] * src[2];
    }
    return RAD_OK;
}
