/* output_transfer.c - the precomputed output transfer (rad_output_transfer in rad.h): the final
 * gather of rad/finalgather.c traced once per receiver and kept as one sparse row of patch
 * weights, so a frame's irradiance at every receiver is one sparse product y = T x. Each hit's
 * reflected radiance albedo/pi * gather(x) is linear in x (rad__patches_gather_weights), so a
 * receiver's rays sum into one row; duplicate patches merge while the row is built. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__OT_BLOCK 64u          /* receivers per build block (one buffer each) */
#define RAD__OT_RAYS_DEFAULT 256u
#define RAD__OT_RAYS_MAX 1048576u

struct rad_output_transfer {
    rad_hooks hooks;
    uint32_t n;                 /* patches */
    uint32_t rays, format, gather;
    size_t count;
    size_t *row;                /* count + 1 */
    uint32_t *idx;              /* nnz */
    float *w;                   /* F32: 3 per non-zero */
    int16_t *q;                 /* I16: 3 per non-zero */
    float *scale;               /* I16: 3 per receiver */
    uint64_t pruned;
    double pruned_weight;
};

typedef struct rad__ot_block {
    size_t nnz;
    uint32_t *idx;
    float *w;
} rad__ot_block;

typedef struct rad__ot_build {
    const rad_bake *b;
    const rad_hooks *hk;
    const float *pos, *nrm, *albedo, *reference;
    size_t count;
    uint32_t rays, seed;
    int interp;                 /* RAD_OUTPUT_GATHER_INTERP: the receiver's own gather weights */
    double eps, prune;
    size_t *row_nnz;            /* count */
    rad__ot_block *blocks;
    uint64_t *pruned;           /* per block */
    double *pruned_w, *total_w; /* per block */
    int failed;
} rad__ot_build;

static void rad__ot_build_task(void *vctx, size_t begin, size_t end)
{
    rad__ot_build *c = (rad__ot_build *)vctx;
    const rad_hooks *hk = c->hk;
    const rad_scene *sc = c->b->scene;
    uint32_t n = c->b->patches.n;
    int32_t *slot = (int32_t *)rad__alloc(hk, (size_t)n * sizeof *slot);
    uint32_t *touched = (uint32_t *)rad__alloc(hk, (size_t)n * sizeof *touched);
    double *acc = (double *)rad__calloc(hk, (size_t)n * 3, sizeof *acc);
    size_t blk;
    if (!slot || !touched || !acc) {
        c->failed = 1;
        goto done;
    }
    memset(slot, 0xFF, (size_t)n * sizeof *slot);
    for (blk = begin; blk < end; ++blk) {
        size_t i0 = blk * RAD__OT_BLOCK, i1 = i0 + RAD__OT_BLOCK < c->count ? i0 + RAD__OT_BLOCK : c->count, i;
        size_t cap = 0, used = 0;
        uint32_t *bidx = NULL;
        float *bw = NULL;
        for (i = i0; i < i1; ++i) {
            size_t nt = 0, t, kept;
            double rowmax = 0.0, sum[3] = {0, 0, 0}, ksum[3] = {0, 0, 0}, fix[3];
            rad__fg_rays fr;
            uint32_t r;
            int ch;
            if (c->interp) {
                uint32_t gi[RAD__GATHER_MAX_TERMS];
                float gw[3 * RAD__GATHER_MAX_TERMS];
                size_t ng = rad__patches_gather_weights(&c->b->patches, c->pos + 3 * i, c->nrm + 3 * i, c->reference, gi, gw), g;
                for (g = 0; g < ng; ++g) {
                    uint32_t j = gi[g];
                    if (slot[j] < 0) {
                        slot[j] = (int32_t)nt;
                        touched[nt++] = j;
                    }
                    for (ch = 0; ch < 3; ++ch) acc[3 * (size_t)slot[j] + (size_t)ch] += gw[3 * g + (size_t)ch];
                }
            }
            if (!c->interp) rad__fg_rays_init(&fr, c->seed, i, c->rays, c->pos + 3 * i, c->nrm + 3 * i, c->eps);
            for (r = 0; !c->interp && r < c->rays; ++r) {
                uint32_t tri, gi[RAD__GATHER_MAX_TERMS];
                float dir[3], hp[3], hn[3], gw[3 * RAD__GATHER_MAX_TERMS];
                const float *a;
                size_t ng, g;
                rad__fg_ray(&fr, r, dir);
                if (!rad__fg_hit(sc, fr.org, dir, &tri, hp, hn)) continue;
                a = c->albedo ? c->albedo + 3 * (size_t)sc->tri_material[tri] : sc->materials[sc->tri_material[tri]].albedo;
                ng = rad__patches_gather_weights(&c->b->patches, hp, hn, c->reference, gi, gw);
                for (g = 0; g < ng; ++g) {
                    uint32_t j = gi[g];
                    double *dst;
                    if (slot[j] < 0) {
                        slot[j] = (int32_t)nt;
                        touched[nt++] = j;
                    }
                    dst = acc + 3 * (size_t)slot[j];
                    /* E = mean over rays of albedo * E_hit (rad/finalgather.c) */
                    for (ch = 0; ch < 3; ++ch) dst[ch] += (double)a[ch] * gw[3 * g + (size_t)ch];
                }
            }
            for (t = 0; t < nt; ++t) {
                double *s = acc + 3 * t;
                for (ch = 0; ch < 3; ++ch) {
                    if (!c->interp) s[ch] /= c->rays;
                    sum[ch] += s[ch];
                    if (fabs(s[ch]) > rowmax) rowmax = fabs(s[ch]);
                    c->total_w[blk] += fabs(s[ch]);
                }
            }
            /* prune: drop the weights below prune * the row's largest, then rescale the rest
             * per channel so the row keeps its sum (a uniform light stays exact) */
            kept = nt;
            if (c->prune > 0.0) {
                double thr = c->prune * rowmax;
                kept = 0;
                for (t = 0; t < nt; ++t) {
                    double *s = acc + 3 * t, m = fabs(s[0]) > fabs(s[1]) ? fabs(s[0]) : fabs(s[1]);
                    if (fabs(s[2]) > m) m = fabs(s[2]);
                    if (m < thr) {
                        c->pruned[blk]++;
                        c->pruned_w[blk] += fabs(s[0]) + fabs(s[1]) + fabs(s[2]);
                        s[0] = s[1] = s[2] = 0.0;
                        continue;
                    }
                    for (ch = 0; ch < 3; ++ch) ksum[ch] += s[ch];
                    kept++;
                }
            }
            for (ch = 0; ch < 3; ++ch) fix[ch] = c->prune > 0.0 && ksum[ch] != 0.0 ? sum[ch] / ksum[ch] : 1.0;
            if (used + kept > cap) {
                size_t nc = 2 * cap + kept + 256;
                uint32_t *ni = (uint32_t *)rad__alloc(hk, nc * sizeof *ni);
                float *nw = (float *)rad__alloc(hk, nc * 3 * sizeof *nw);
                if (!ni || !nw) {
                    rad__free(hk, ni);
                    rad__free(hk, nw);
                    c->failed = 1;
                } else {
                    if (used) {
                        memcpy(ni, bidx, used * sizeof *ni);
                        memcpy(nw, bw, used * 3 * sizeof *nw);
                    }
                    rad__free(hk, bidx);
                    rad__free(hk, bw);
                    bidx = ni;
                    bw = nw;
                    cap = nc;
                }
            }
            c->row_nnz[i] = 0;
            for (t = 0; t < nt; ++t) {
                double *s = acc + 3 * t;
                uint32_t j = touched[t];
                slot[j] = -1;
                if (c->failed || (c->prune > 0.0 && s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0)) {
                    s[0] = s[1] = s[2] = 0.0;
                    continue;
                }
                bidx[used] = j;
                for (ch = 0; ch < 3; ++ch) bw[3 * used + (size_t)ch] = (float)(s[ch] * fix[ch]);
                s[0] = s[1] = s[2] = 0.0;
                used++;
                c->row_nnz[i]++;
            }
        }
        c->blocks[blk].nnz = used;
        c->blocks[blk].idx = bidx;
        c->blocks[blk].w = bw;
    }
done:
    rad__free(hk, slot);
    rad__free(hk, touched);
    rad__free(hk, acc);
}

/* Rows in patch order: the product then walks x forward (cache-friendly gathers). */
static void rad__ot_sort_row(uint32_t *idx, float *w, size_t m)
{
    size_t a, b;
    for (a = 1; a < m; ++a) {
        uint32_t k = idx[a];
        float w0 = w[3 * a], w1 = w[3 * a + 1], w2 = w[3 * a + 2];
        for (b = a; b > 0 && idx[b - 1] > k; --b) {
            idx[b] = idx[b - 1];
            memcpy(w + 3 * b, w + 3 * (b - 1), 3 * sizeof *w);
        }
        idx[b] = k;
        w[3 * b] = w0, w[3 * b + 1] = w1, w[3 * b + 2] = w2;
    }
}

void rad_output_transfer_destroy(rad_output_transfer *t)
{
    rad_hooks hk;
    if (!t) return;
    hk = t->hooks;
    rad__free(&hk, t->row);
    rad__free(&hk, t->idx);
    rad__free(&hk, t->w);
    rad__free(&hk, t->q);
    rad__free(&hk, t->scale);
    rad__free(&hk, t);
}

rad_result rad_output_transfer_create(const rad_output_transfer_desc *d, rad_output_transfer **out)
{
    rad_output_transfer *t;
    const rad_bake *b;
    rad__ot_build c;
    size_t i, nblocks, nnz = 0, blk;
    double total = 0.0, prunedw = 0.0;
    rad_result r = RAD_OK;
    if (out) *out = NULL;
    if (!d || !out || !d->bake || !d->count || !d->positions || !d->normals || d->rays > RAD__OT_RAYS_MAX ||
        d->format > RAD_OUTPUT_TRANSFER_I16 || d->gather > RAD_OUTPUT_GATHER_INTERP || !(d->prune >= 0.0f && d->prune < 1.0f))
        return RAD_ERROR_INVALID_ARGUMENT;
    b = d->bake;
    if (d->count > SIZE_MAX / 64) return RAD_ERROR_LIMIT;
    for (i = 0; i < 3 * d->count; ++i)
        if (!rad__isfinite(d->positions[i]) || !rad__isfinite(d->normals[i])) return RAD_ERROR_NONFINITE;
    for (i = 0; i < d->count; ++i) {
        const float *nn = d->normals + 3 * i;
        if (!((double)nn[0] * nn[0] + (double)nn[1] * nn[1] + (double)nn[2] * nn[2] > 0.0)) return RAD_ERROR_INVALID_ARGUMENT;
    }
    if (d->reference)
        for (i = 0; i < 3 * (size_t)b->patches.n; ++i)
            if (!rad__isfinite(d->reference[i])) return RAD_ERROR_NONFINITE;
    if (d->albedo)
        for (i = 0; i < 3 * (size_t)b->scene->material_count; ++i)
            if (!rad__isfinite(d->albedo[i])) return RAD_ERROR_NONFINITE;
    {
        /* all-zero hooks: the bake's; else each part as given */
        rad_hooks hz;
        memset(&hz, 0, sizeof hz);
        t = NULL;
        if (memcmp(&d->hooks, &hz, sizeof hz) == 0) hz = b->hooks;
        else hz = d->hooks;
        t = (rad_output_transfer *)rad__calloc(&hz, 1, sizeof *t);
        if (!t) return RAD_ERROR_OUT_OF_MEMORY;
        t->hooks = hz;
    }
    t->n = b->patches.n;
    t->rays = d->gather == RAD_OUTPUT_GATHER_INTERP ? 0u : d->rays ? d->rays : RAD__OT_RAYS_DEFAULT;
    t->format = d->format;
    t->gather = d->gather;
    t->count = d->count;
    nblocks = (d->count + RAD__OT_BLOCK - 1) / RAD__OT_BLOCK;
    memset(&c, 0, sizeof c);
    c.b = b;
    c.hk = &t->hooks;
    c.pos = d->positions;
    c.nrm = d->normals;
    c.albedo = d->albedo;
    c.reference = d->reference;
    c.count = d->count;
    c.rays = t->rays;
    c.interp = d->gather == RAD_OUTPUT_GATHER_INTERP;
    c.seed = d->seed;
    c.eps = rad__fg_eps(b->scene);
    c.prune = d->prune;
    c.row_nnz = (size_t *)rad__calloc(c.hk, d->count, sizeof *c.row_nnz);
    c.blocks = (rad__ot_block *)rad__calloc(c.hk, nblocks, sizeof *c.blocks);
    c.pruned = (uint64_t *)rad__calloc(c.hk, nblocks, sizeof *c.pruned);
    c.pruned_w = (double *)rad__calloc(c.hk, nblocks, sizeof *c.pruned_w);
    c.total_w = (double *)rad__calloc(c.hk, nblocks, sizeof *c.total_w);
    t->row = (size_t *)rad__calloc(c.hk, d->count + 1, sizeof *t->row);
    if (!c.row_nnz || !c.blocks || !c.pruned || !c.pruned_w || !c.total_w || !t->row) r = RAD_ERROR_OUT_OF_MEMORY;
    if (!r) {
        rad__parallel_for(c.hk, rad__ot_build_task, &c, nblocks);
        if (c.failed) r = RAD_ERROR_OUT_OF_MEMORY;
    }
    if (!r) {
        for (i = 0; i < d->count; ++i) {
            t->row[i] = nnz;
            nnz += c.row_nnz[i];
        }
        t->row[d->count] = nnz;
        t->idx = (uint32_t *)rad__alloc(c.hk, (nnz ? nnz : 1) * sizeof *t->idx);
        if (t->format == RAD_OUTPUT_TRANSFER_F32) {
            t->w = (float *)rad__alloc(c.hk, (nnz ? nnz : 1) * 3 * sizeof *t->w);
            if (!t->w) r = RAD_ERROR_OUT_OF_MEMORY;
        } else {
            t->q = (int16_t *)rad__alloc(c.hk, (nnz ? nnz : 1) * 3 * sizeof *t->q);
            t->scale = (float *)rad__calloc(c.hk, 3 * d->count, sizeof *t->scale);
            if (!t->q || !t->scale) r = RAD_ERROR_OUT_OF_MEMORY;
        }
        if (!t->idx) r = RAD_ERROR_OUT_OF_MEMORY;
    }
    for (blk = 0; !r && blk < nblocks; ++blk) {
        size_t i0 = blk * RAD__OT_BLOCK, i1 = i0 + RAD__OT_BLOCK < d->count ? i0 + RAD__OT_BLOCK : d->count, off = 0;
        total += c.total_w[blk];
        prunedw += c.pruned_w[blk];
        t->pruned += c.pruned[blk];
        for (i = i0; i < i1; ++i) {
            size_t m = c.row_nnz[i], z;
            uint32_t *ri;
            float *rw;
            if (!m) continue; /* every ray missed: an empty row (the block may hold no buffer) */
            ri = c.blocks[blk].idx + off;
            rw = c.blocks[blk].w + 3 * off;
            rad__ot_sort_row(ri, rw, m);
            memcpy(t->idx + t->row[i], ri, m * sizeof *ri);
            if (t->w) {
                memcpy(t->w + 3 * t->row[i], rw, 3 * m * sizeof *rw);
            } else {
                /* 16 bits per channel against the row's largest magnitude in that channel */
                int ch;
                for (ch = 0; ch < 3; ++ch) {
                    float mx = 0.0f, s;
                    for (z = 0; z < m; ++z)
                        if (fabsf(rw[3 * z + (size_t)ch]) > mx) mx = fabsf(rw[3 * z + (size_t)ch]);
                    s = mx > 0.0f ? mx / 32767.0f : 0.0f;
                    t->scale[3 * i + (size_t)ch] = s;
                    for (z = 0; z < m; ++z) {
                        double v = s > 0.0f ? rw[3 * z + (size_t)ch] / s : 0.0;
                        long qv = (long)floor(v + 0.5);
                        if (qv > 32767) qv = 32767;
                        if (qv < -32767) qv = -32767;
                        t->q[3 * (t->row[i] + z) + (size_t)ch] = (int16_t)qv;
                    }
                }
            }
            off += m;
        }
    }
    for (blk = 0; c.blocks && blk < nblocks; ++blk) {
        rad__free(c.hk, c.blocks[blk].idx);
        rad__free(c.hk, c.blocks[blk].w);
    }
    rad__free(c.hk, c.row_nnz);
    rad__free(c.hk, c.blocks);
    rad__free(c.hk, c.pruned);
    rad__free(c.hk, c.pruned_w);
    rad__free(c.hk, c.total_w);
    if (r) {
        rad_output_transfer_destroy(t);
        return r;
    }
    t->pruned_weight = total > 0.0 ? prunedw / total : 0.0;
    *out = t;
    return RAD_OK;
}

rad_result rad_output_transfer_get_info(const rad_output_transfer *t, rad_output_transfer_info *info)
{
    size_t nnz;
    if (!t || !info) return RAD_ERROR_INVALID_ARGUMENT;
    memset(info, 0, sizeof *info);
    nnz = t->row[t->count];
    info->receivers = t->count;
    info->patches = t->n;
    info->nonzeros = nnz;
    info->rays = t->rays;
    info->format = t->format;
    info->gather = t->gather;
    info->pruned = t->pruned;
    info->pruned_weight = t->pruned_weight;
    info->bytes = sizeof *t + (t->count + 1) * sizeof(size_t) + nnz * sizeof(uint32_t) +
                  (t->format == RAD_OUTPUT_TRANSFER_F32 ? nnz * 3 * sizeof(float)
                                                        : nnz * 3 * sizeof(int16_t) + t->count * 3 * sizeof(float));
    info->bytes_per_receiver = (double)info->bytes / (double)t->count;
    return RAD_OK;
}

typedef struct rad__ot_eval {
    const rad_output_transfer *t;
    const float *x;
    float *y;
} rad__ot_eval;

static void rad__ot_eval_task(void *vctx, size_t begin, size_t end)
{
    const rad__ot_eval *c = (const rad__ot_eval *)vctx;
    const rad_output_transfer *t = c->t;
    const float *x = c->x;
    size_t i, z;
    if (t->w) {
        for (i = begin; i < end; ++i) {
            float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f;
            const float *w = t->w + 3 * t->row[i];
            for (z = t->row[i]; z < t->row[i + 1]; ++z, w += 3) {
                const float *v = x + 3 * (size_t)t->idx[z];
                a0 += w[0] * v[0];
                a1 += w[1] * v[1];
                a2 += w[2] * v[2];
            }
            c->y[3 * i] = a0, c->y[3 * i + 1] = a1, c->y[3 * i + 2] = a2;
        }
    } else {
        for (i = begin; i < end; ++i) {
            float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f;
            const int16_t *q = t->q + 3 * t->row[i];
            const float *s = t->scale + 3 * i;
            for (z = t->row[i]; z < t->row[i + 1]; ++z, q += 3) {
                const float *v = x + 3 * (size_t)t->idx[z];
                a0 += (float)q[0] * v[0];
                a1 += (float)q[1] * v[1];
                a2 += (float)q[2] * v[2];
            }
            c->y[3 * i] = a0 * s[0], c->y[3 * i + 1] = a1 * s[1], c->y[3 * i + 2] = a2 * s[2];
        }
    }
}

rad_result rad_output_transfer_evaluate(const rad_output_transfer *t, const float *patch_values, size_t patch_values_count,
                                        float *irradiance, size_t irradiance_count)
{
    rad__ot_eval c;
    size_t i;
    if (!t || !patch_values || !irradiance) return RAD_ERROR_INVALID_ARGUMENT;
    if (patch_values_count != 3 * (size_t)t->n || irradiance_count != 3 * t->count) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; i < patch_values_count; ++i)
        if (!rad__isfinite(patch_values[i])) return RAD_ERROR_NONFINITE;
    c.t = t;
    c.x = patch_values;
    c.y = irradiance;
    rad__parallel_for(&t->hooks, rad__ot_eval_task, &c, t->count);
    return RAD_OK;
}

rad_result rad_output_transfer_get_row(const rad_output_transfer *t, size_t receiver, uint32_t *patches, float *weights,
                                       size_t capacity, size_t *count)
{
    size_t m, z;
    if (!t || !count || receiver >= t->count) return RAD_ERROR_INVALID_ARGUMENT;
    m = t->row[receiver + 1] - t->row[receiver];
    *count = m;
    if (!patches && !weights) return RAD_OK;
    if (capacity < m) return RAD_ERROR_SIZE_MISMATCH;
    for (z = 0; z < m; ++z) {
        size_t k = t->row[receiver] + z;
        int ch;
        if (patches) patches[z] = t->idx[k];
        if (weights)
            for (ch = 0; ch < 3; ++ch)
                weights[3 * z + (size_t)ch] = t->w ? t->w[3 * k + (size_t)ch]
                                                   : (float)t->q[3 * k + (size_t)ch] * t->scale[3 * receiver + (size_t)ch];
    }
    return RAD_OK;
}
