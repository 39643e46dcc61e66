/* bounce.c - the first bounce from where the light lands (rad_bounce in rad.h).
 *
 * S * direct feeds every patch's AVERAGE direct light into the first bounce: a receiver that
 * sees only the shaded half of a half-sunlit floor patch gets the sunlit half's light too. A
 * bounce set keeps, per receiver patch i and source patch j that i's cosine rays reach, how
 * those rays spread over j's sample points, and corrects the first bounce by
 *   delta_i = sum_j F_ij rho_j (mean of E over the samples nearest to the H_ij hits - direct_j).
 * F keeps the totals per pair (its rows, reciprocity, balancing); the rays only say where on j
 * the light i receives comes from. (Shrinking a correction on few hits towards 0 by H/(H+1)
 * measured worse on Sponza: 54.0 against 52.6 % indirect at 1016 patches, 256 rays; the first
 * bounce taken wholly from the rays, without F, 54.8 % at 1024 rays against 50.4 % here.)
 * The higher bounces follow from S:
 *   indirect = S (direct + delta) + delta,
 * since S = sum_k (F rho)^k and the first bounce F rho direct becomes F rho direct + delta. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct rad_bounce {
    const rad_bake *bake;
    uint32_t n, sample_count;
    /* CSR rows of delta: col < sample_count is a sample (weight times rho of its patch and the
     * sample's direct light), else patch col - sample_count (times rho and the patch mean) */
    uint32_t *row_start; /* n + 1 */
    uint32_t *col;
    float *w;
    uint32_t *sample_patch; /* sample -> patch */
    uint64_t rays;
};

typedef struct rad__bounce_hit {
    uint32_t j, s;
} rad__bounce_hit;

typedef struct rad__bounce_ctx {
    const rad_bake *b;
    uint32_t rays, seed, cap;
    double eps;
    uint32_t *count; /* n: entries of row i */
    uint32_t *col;   /* n * cap scratch */
    float *w;
    const rad_hooks *hooks;
    int failed;
} rad__bounce_ctx;

static int rad__bounce_cmp(const void *a, const void *b)
{
    const rad__bounce_hit *x = (const rad__bounce_hit *)a, *y = (const rad__bounce_hit *)b;
    if (x->j != y->j) return x->j < y->j ? -1 : 1;
    return x->s < y->s ? -1 : x->s > y->s;
}

/* The patch holding the surface a ray hit on triangle t's front at hp, or UINT32_MAX. */
static uint32_t rad__bounce_patch(const rad__patches *p, const float *tn, const float hp[3])
{
    uint32_t c[3];
    int a = 0, k;
    if (fabs(tn[1]) > fabs(tn[a])) a = 1;
    if (fabs(tn[2]) > fabs(tn[a])) a = 2;
    for (k = 0; k < 3; ++k) {
        double x = floor(((double)hp[k] - p->origin[k]) / p->h);
        if (x < 0.0) x = 0.0;
        if (x > (double)p->dims[k] - 1.0) x = (double)p->dims[k] - 1.0;
        c[k] = (uint32_t)x;
    }
    return rad__patches_find(p, c[0], c[1], c[2], (uint32_t)(2 * a + (tn[a] < 0.0f ? 1 : 0)));
}

static void rad__bounce_task(void *vctx, size_t begin, size_t end)
{
    rad__bounce_ctx *ctx = (rad__bounce_ctx *)vctx;
    const rad_bake *b = ctx->b;
    const rad__patches *p = &b->patches;
    const rad_scene *sc = b->scene;
    uint32_t n = p->n;
    rad__bounce_hit *hits = (rad__bounce_hit *)rad__alloc(ctx->hooks, (size_t)ctx->rays * sizeof *hits);
    size_t i;
    if (!hits) {
        ctx->failed = 1;
        return;
    }
    for (i = begin; i < end; ++i) {
        uint32_t s0 = p->sample_begin[i], sc_n = p->sample_begin[i + 1] - s0, r, nh = 0, q, e = 0;
        uint32_t *col = ctx->col + i * (size_t)ctx->cap;
        float *w = ctx->w + i * (size_t)ctx->cap;
        double atot = 0.0, cum, u0;
        uint32_t rot = rad__hash32(ctx->seed * 0x9e3779b9u ^ rad__hash32((uint32_t)i * 0x85ebca6bu + 0x165667b1u));
        if (!sc_n) {
            ctx->count[i] = 0;
            continue;
        }
        for (q = 0; q < sc_n; ++q) atot += p->sample_area[s0 + q];
        u0 = (rot & 0xffffu) / 65536.0;
        /* ray r starts at the sample its stratum (r + u0) / rays of the area falls in, so the
         * rays spread over the patch by area */
        for (r = 0, q = 0, cum = p->sample_area[s0]; r < ctx->rays; ++r) {
            double t = (r + u0) / ctx->rays * atot;
            rad__fg_rays fr;
            float dir[3], hp[3], hn[3];
            const float *tn;
            uint32_t tri, j;
            while (q + 1 < sc_n && cum < t) cum += p->sample_area[s0 + ++q];
            rad__fg_rays_init(&fr, ctx->seed, (size_t)(s0 + q), 16u, p->sample_pos + 3 * (size_t)(s0 + q),
                              p->sample_nrm + 3 * (size_t)(s0 + q), ctx->eps);
            /* directions: the strata of a side x side pattern turned per patch, visited in an
             * order that decorrelates them from the position on the patch */
            fr.side = 1;
            while (fr.side * fr.side < ctx->rays) fr.side++;
            fr.ru = u0;
            fr.rv = (rot >> 16) / 65536.0;
            rad__fg_ray(&fr, (uint32_t)(((uint64_t)r * 40503u + rot) % ctx->rays), dir);
            if (!rad__fg_hit(sc, fr.org, dir, &tri, hp, hn)) continue;
            tn = sc->tri_normals + 3 * (size_t)tri;
            if ((double)tn[0] * dir[0] + (double)tn[1] * dir[1] + (double)tn[2] * dir[2] >= 0.0)
                continue; /* a back face: patches reflect on their front */
            j = rad__bounce_patch(p, tn, hp);
            if (j == UINT32_MAX || j == i || b->F[(size_t)i * n + j] <= 0.0f) continue;
            {
                /* the nearest sample of j to the hit among those facing the way the hit surface
                 * does (a patch's pieces may be a column's front and its flank), else of all */
                uint32_t k, best = p->sample_begin[j];
                double bd = 1e300;
                int pass;
                for (pass = 0; pass < 2 && bd == 1e300; ++pass)
                    for (k = p->sample_begin[j]; k < p->sample_begin[j + 1]; ++k) {
                        const float *sp = p->sample_pos + 3 * (size_t)k, *sn = p->sample_nrm + 3 * (size_t)k;
                        double dx = sp[0] - hp[0], dy = sp[1] - hp[1], dz = sp[2] - hp[2], d2 = dx * dx + dy * dy + dz * dz;
                        if (!pass && (double)sn[0] * tn[0] + (double)sn[1] * tn[1] + (double)sn[2] * tn[2] < 0.8) continue;
                        if (d2 < bd) bd = d2, best = k;
                    }
                hits[nh].j = j;
                hits[nh].s = best;
                nh++;
            }
        }
        qsort(hits, nh, sizeof *hits, rad__bounce_cmp);
        for (q = 0; q < nh;) {
            uint32_t j = hits[q].j, q1 = q, k;
            double f, scale;
            while (q1 < nh && hits[q1].j == j) q1++;
            f = b->F[i * (size_t)n + j];
            scale = f / (double)(q1 - q); /* F_ij / H per hit */
            for (k = q; k < q1;) {
                uint32_t s = hits[k].s, k1 = k;
                while (k1 < q1 && hits[k1].s == s) k1++;
                col[e] = s;
                w[e++] = (float)(scale * (k1 - k));
                k = k1;
            }
            col[e] = p->sample_count + j;
            w[e++] = (float)(-scale * (q1 - q));
            q = q1;
        }
        ctx->count[i] = e;
    }
    rad__free(ctx->hooks, hits);
}

rad_result rad_bounce_create(const rad_bake *b, const rad_bounce_desc *d, rad_bounce **out)
{
    rad_bounce_desc dd;
    rad__bounce_ctx ctx;
    rad_bounce *fb = NULL;
    const rad__patches *p;
    size_t total = 0, i, nc;
    rad_result r = RAD_OK;
    if (out) *out = NULL;
    if (!b || !out) return RAD_ERROR_INVALID_ARGUMENT;
    memset(&dd, 0, sizeof dd);
    if (d) dd = *d;
    if (dd.rays > 65536u) return RAD_ERROR_INVALID_ARGUMENT;
    if (!dd.rays) dd.rays = 1024u;
    if (!dd.seed) dd.seed = 1u;
    if (!b->F) return RAD_ERROR_NO_MATRIX;
    p = &b->patches;
    memset(&ctx, 0, sizeof ctx);
    ctx.b = b;
    ctx.rays = dd.rays;
    ctx.seed = dd.seed;
    ctx.cap = 2u * dd.rays; /* at most one sample and one patch entry per ray */
    ctx.eps = rad__fg_eps(b->scene);
    ctx.hooks = &b->hooks;
    if (!rad__mul_size((size_t)p->n, ctx.cap, &nc)) return RAD_ERROR_OUT_OF_MEMORY;
    ctx.count = (uint32_t *)rad__calloc(&b->hooks, p->n ? p->n : 1, sizeof(uint32_t));
    ctx.col = (uint32_t *)rad__calloc(&b->hooks, nc ? nc : 1, sizeof(uint32_t));
    ctx.w = (float *)rad__calloc(&b->hooks, nc ? nc : 1, sizeof(float));
    fb = (rad_bounce *)rad__calloc(&b->hooks, 1, sizeof *fb);
    if (fb) fb->bake = b; /* first: rad_bounce_destroy frees through its hooks */
    if (!ctx.count || !ctx.col || !ctx.w || !fb) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    rad__parallel_for(&b->hooks, rad__bounce_task, &ctx, p->n);
    if (ctx.failed) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (i = 0; i < p->n; ++i) total += ctx.count[i];
    fb->n = p->n;
    fb->sample_count = p->sample_count;
    fb->rays = (uint64_t)p->n * dd.rays;
    fb->row_start = (uint32_t *)rad__calloc(&b->hooks, (size_t)p->n + 1, sizeof(uint32_t));
    fb->col = (uint32_t *)rad__calloc(&b->hooks, total ? total : 1, sizeof(uint32_t));
    fb->w = (float *)rad__calloc(&b->hooks, total ? total : 1, sizeof(float));
    fb->sample_patch = (uint32_t *)rad__calloc(&b->hooks, p->sample_count ? p->sample_count : 1, sizeof(uint32_t));
    if (!fb->row_start || !fb->col || !fb->w || !fb->sample_patch || total > 0xffffffffu) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (i = 0; i < p->n; ++i) {
        uint32_t k;
        fb->row_start[i + 1] = fb->row_start[i] + ctx.count[i];
        memcpy(fb->col + fb->row_start[i], ctx.col + i * (size_t)ctx.cap, ctx.count[i] * sizeof(uint32_t));
        memcpy(fb->w + fb->row_start[i], ctx.w + i * (size_t)ctx.cap, ctx.count[i] * sizeof(float));
        for (k = p->sample_begin[i]; k < p->sample_begin[i + 1]; ++k) fb->sample_patch[k] = (uint32_t)i;
    }
done:
    rad__free(&b->hooks, ctx.count);
    rad__free(&b->hooks, ctx.col);
    rad__free(&b->hooks, ctx.w);
    if (r) {
        rad_bounce_destroy(fb);
        return r;
    }
    *out = fb;
    return RAD_OK;
}

void rad_bounce_destroy(rad_bounce *fb)
{
    const rad_hooks *h;
    if (!fb) return;
    h = &fb->bake->hooks;
    rad__free(h, fb->row_start);
    rad__free(h, fb->col);
    rad__free(h, fb->w);
    rad__free(h, fb->sample_patch);
    rad__free(h, fb);
}

rad_result rad_bounce_get_info(const rad_bounce *fb, rad_bounce_info *info)
{
    if (!fb || !info) return RAD_ERROR_INVALID_ARGUMENT;
    memset(info, 0, sizeof *info);
    info->patch_count = fb->n;
    info->sample_count = fb->sample_count;
    info->nonzeros = fb->row_start ? fb->row_start[fb->n] : 0;
    info->bytes = (uint64_t)info->nonzeros * 8u + ((uint64_t)fb->n + 1) * 4u + (uint64_t)fb->sample_count * 4u;
    info->rays = fb->rays;
    return RAD_OK;
}

typedef struct rad__bounce_apply_ctx {
    const rad_bounce *fb;
    const float *v; /* rho E per sample, then rho direct per patch: the columns' values */
    float *delta;
} rad__bounce_apply_ctx;

static void rad__bounce_apply_task(void *vctx, size_t begin, size_t end)
{
    const rad__bounce_apply_ctx *ctx = (const rad__bounce_apply_ctx *)vctx;
    const rad_bounce *fb = ctx->fb;
    size_t i;
    for (i = begin; i < end; ++i) {
        double a0 = 0.0, a1 = 0.0, a2 = 0.0;
        uint32_t k;
        for (k = fb->row_start[i]; k < fb->row_start[i + 1]; ++k) {
            const float *v = ctx->v + 3 * (size_t)fb->col[k];
            double w = fb->w[k];
            a0 += w * v[0];
            a1 += w * v[1];
            a2 += w * v[2];
        }
        ctx->delta[3 * i] = (float)a0;
        ctx->delta[3 * i + 1] = (float)a1;
        ctx->delta[3 * i + 2] = (float)a2;
    }
}

rad_result rad_bounce_apply(const rad_bounce *fb, const float *sample_direct, size_t sample_len, const float *direct,
                            size_t direct_len, float *delta, size_t delta_len)
{
    rad__bounce_apply_ctx ctx;
    const float *rho;
    float *v;
    size_t k, ns, n;
    if (!fb || !sample_direct || !direct || !delta) return RAD_ERROR_INVALID_ARGUMENT;
    if (sample_len != (size_t)fb->sample_count * 3 || direct_len != (size_t)fb->n * 3 || delta_len != (size_t)fb->n * 3)
        return RAD_ERROR_SIZE_MISMATCH;
    ns = fb->sample_count;
    n = fb->n;
    rho = fb->bake->rho;
    /* the albedo folded in once per column, so the product reads one array in column order */
    v = (float *)rad__calloc(&fb->bake->hooks, ns + n ? ns + n : 1, 3 * sizeof(float));
    if (!v) return RAD_ERROR_OUT_OF_MEMORY;
    for (k = 0; k < ns; ++k) {
        const float *r = rho + 3 * (size_t)fb->sample_patch[k];
        v[3 * k] = r[0] * sample_direct[3 * k];
        v[3 * k + 1] = r[1] * sample_direct[3 * k + 1];
        v[3 * k + 2] = r[2] * sample_direct[3 * k + 2];
    }
    for (k = 0; k < 3 * n; ++k) v[3 * ns + k] = rho[k] * direct[k];
    ctx.fb = fb;
    ctx.v = v;
    ctx.delta = delta;
    rad__parallel_for(&fb->bake->hooks, rad__bounce_apply_task, &ctx, n);
    rad__free(&fb->bake->hooks, v);
    return RAD_OK;
}

rad_result rad_bounce_direct(const rad_bounce *fb, const rad_direct_desc *d, float *direct, size_t direct_len,
                             float *delta, size_t delta_len)
{
    const rad__patches *p;
    float *e;
    rad_result r;
    if (!fb || !d || !direct || !delta) return RAD_ERROR_INVALID_ARGUMENT;
    if (direct_len != (size_t)fb->n * 3 || delta_len != (size_t)fb->n * 3) return RAD_ERROR_SIZE_MISMATCH;
    if (d->patch_samples) return RAD_ERROR_INVALID_ARGUMENT; /* the correction needs every sample */
    p = &fb->bake->patches;
    e = (float *)rad__calloc(&fb->bake->hooks, p->sample_count ? p->sample_count : 1, 3 * sizeof(float));
    if (!e) return RAD_ERROR_OUT_OF_MEMORY;
    /* the samples and seed of rad_bake_direct, so direct is the same */
    r = rad__direct_points(fb->bake->scene, d, p->sample_count, p->sample_pos, p->sample_nrm, 1u, e);
    if (!r) {
        rad__patch_means(p, e, direct);
        r = rad_bounce_apply(fb, e, (size_t)p->sample_count * 3, direct, direct_len, delta, delta_len);
    }
    rad__free(&fb->bake->hooks, e);
    return r;
}
