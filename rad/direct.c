/* direct.c - direct irradiance (the paper's incident(1)) from the lights (point, spot, sun,
 * rect, disk: rad/lights.c) and emissive triangles, with shadows, at surface points and
 * averaged over patches. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__SEG_BATCH 256

typedef struct rad__direct_ctx {
    const rad_scene *scene;
    const rad_direct_desc *desc;
    rad_visibility_callback vis;
    const float *pos, *nrm;
    uint32_t seed;
    uint32_t samples;
    float *out;
    const rad__area_light *area; /* per light (rect and disk entries set), or NULL */
    const uint32_t *emissive;    /* the emitting triangles: the scene's, or one material's */
    uint32_t emissive_count;
    int unit_radiance;           /* 1: every emitter has radiance (1, 1, 1) (emitter bases) */
    double sun_far;              /* a sun's shadow rays end this far away: outside the scene */
    int map_lights;              /* 1: point, spot and sun lights are left to their shadow maps */
} rad__direct_ctx;

typedef struct rad__seg_batch {
    float from[3 * RAD__SEG_BATCH];
    float to[3 * RAD__SEG_BATCH];
    float contrib[3 * RAD__SEG_BATCH];
    uint8_t blocked[RAD__SEG_BATCH];
    size_t count;
} rad__seg_batch;

static void rad__flush(const rad_visibility_callback *vis, rad__seg_batch *b, double acc[3])
{
    size_t i;
    if (b->count == 0) return;
    if (vis->occluded) vis->occluded(vis->user, b->count, b->from, b->to, b->blocked);
    else memset(b->blocked, 0, b->count);
    for (i = 0; i < b->count; ++i)
        if (!b->blocked[i]) {
            acc[0] += b->contrib[3 * i];
            acc[1] += b->contrib[3 * i + 1];
            acc[2] += b->contrib[3 * i + 2];
        }
    b->count = 0;
}

static void rad__push(const rad_visibility_callback *vis, rad__seg_batch *b, const float *from,
                      const float *to, const double c[3], double acc[3])
{
    size_t k = b->count;
    memcpy(b->from + 3 * k, from, 3 * sizeof(float));
    memcpy(b->to + 3 * k, to, 3 * sizeof(float));
    b->contrib[3 * k] = (float)c[0];
    b->contrib[3 * k + 1] = (float)c[1];
    b->contrib[3 * k + 2] = (float)c[2];
    b->count = k + 1;
    if (b->count == RAD__SEG_BATCH) rad__flush(vis, b, acc);
}

/* Sutherland-Hodgman: the part of triangle tri in front of the plane through x with normal
 * n ((p - x) . n > 0). Returns the vertex count (0, 3 or 4) written to out (12 doubles). */
static int rad__clip_front(const double tri[9], const double x[3], const double n[3], double out[12])
{
    double d[3];
    int i, k, m = 0;
    for (i = 0; i < 3; ++i)
        d[i] = (tri[3 * i] - x[0]) * n[0] + (tri[3 * i + 1] - x[1]) * n[1] + (tri[3 * i + 2] - x[2]) * n[2];
    if (d[0] > 0 && d[1] > 0 && d[2] > 0) {
        memcpy(out, tri, 9 * sizeof(double));
        return 3;
    }
    for (i = 0; i < 3; ++i) {
        int j = (i + 1) % 3;
        if (d[i] > 0 && m < 4) {
            for (k = 0; k < 3; ++k) out[3 * m + k] = tri[3 * i + k];
            m++;
        }
        if ((d[i] > 0) != (d[j] > 0) && m < 4) {
            double t = d[i] / (d[i] - d[j]);
            for (k = 0; k < 3; ++k) out[3 * m + k] = tri[3 * i + k] + t * (tri[3 * j + k] - tri[3 * i + k]);
            m++;
        }
    }
    return m;
}

/* Sample m of count on the triangle: a Hammersley point, Cranley-Patterson rotated by (ru, rv),
 * warped uniformly onto the triangle. Returns 1 when it lies in front of x's tangent plane. */
static int rad__emitter_sample(const double verts[9], uint32_t m, uint32_t count, double ru, double rv,
                               const double x[3], const double nx[3], float y[3])
{
    double u1 = (m + 0.5) / count + ru, u2, b0, b1, su, dd = 0.0;
    uint32_t bits = m;
    int k;
    bits = (bits << 16) | (bits >> 16);
    bits = ((bits & 0x55555555u) << 1) | ((bits & 0xAAAAAAAAu) >> 1);
    bits = ((bits & 0x33333333u) << 2) | ((bits & 0xCCCCCCCCu) >> 2);
    bits = ((bits & 0x0F0F0F0Fu) << 4) | ((bits & 0xF0F0F0F0u) >> 4);
    bits = ((bits & 0x00FF00FFu) << 8) | ((bits & 0xFF00FF00u) >> 8);
    u2 = bits * 2.3283064365386963e-10 + rv;
    if (u1 >= 1.0) u1 -= 1.0;
    if (u2 >= 1.0) u2 -= 1.0;
    su = sqrt(u1);
    b0 = 1.0 - su;
    b1 = u2 * su;
    for (k = 0; k < 3; ++k) {
        double p = b0 * verts[k] + b1 * verts[3 + k] + (1.0 - b0 - b1) * verts[6 + k];
        y[k] = (float)p;
        dd += (p - x[k]) * nx[k];
    }
    return dd > 0.0;
}

/* The point-to-point kernel cos_x cos_y / r^2 from x (normal nx) to a point y on a triangle of
 * normal tn (both cosines clamped at 0). */
static double rad__emitter_kernel(const double x[3], const double nx[3], const float tn[3], const float y[3])
{
    double v[3], r2, cx, cy;
    int k;
    for (k = 0; k < 3; ++k) v[k] = (double)y[k] - x[k];
    r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (!(r2 > 0.0)) return 0.0;
    cx = v[0] * nx[0] + v[1] * nx[1] + v[2] * nx[2];
    cy = -(v[0] * tn[0] + v[1] * tn[1] + v[2] * tn[2]);
    if (!(cx > 0.0) || !(cy > 0.0)) return 0.0;
    return cx * cy / (r2 * r2);
}

static void rad__direct_task(void *vctx, size_t begin, size_t end)
{
    const rad__direct_ctx *ctx = (const rad__direct_ctx *)vctx;
    const rad_scene *s = ctx->scene;
    const rad_direct_desc *d = ctx->desc;
    rad__seg_batch batch;
    size_t i;
    batch.count = 0;
    for (i = begin; i < end; ++i) {
        const float *xf = ctx->pos + 3 * i;
        const float *nf = ctx->nrm + 3 * i;
        double x[3], nx[3], acc[3] = {0.0, 0.0, 0.0};
        size_t l;
        uint32_t e, n_emit = ctx->emissive_count;
        int k;
        for (k = 0; k < 3; ++k) {
            x[k] = xf[k];
            nx[k] = nf[k];
        }
        for (l = 0; l < d->light_count; ++l) {
            const rad_light *L = &d->lights[l];
            double v[3], cosx, w, c[3];
            if (ctx->map_lights && rad__light_has_map(L)) continue; /* shadowed from its map */
            if (L->type == RAD_LIGHT_SUN) {
                double len = sqrt((double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
                                  (double)L->direction[2] * L->direction[2]);
                float y[3];
                cosx = rad__light_point_weight(L, x, nx);
                if (!(cosx > 0.0)) continue;
                for (k = 0; k < 3; ++k) {
                    y[k] = (float)(x[k] - ctx->sun_far * L->direction[k] / len);
                    c[k] = cosx * L->intensity[k];
                }
                if (!ctx->vis.occluded) { /* no shadows (rad_direct_cache's open light): no batch */
                    for (k = 0; k < 3; ++k) acc[k] += c[k];
                    continue;
                }
                rad__push(&ctx->vis, &batch, xf, y, c, acc);
                continue;
            }
            if (L->type == RAD_LIGHT_RECT || L->type == RAD_LIGHT_DISK) {
                const rad__area_light *A = &ctx->area[l];
                uint32_t m, count = L->samples ? L->samples : 16u, side, rot;
                double ff, ru, rv, wsum = 0.0;
                int pass;
                for (k = 0; k < 3; ++k) v[k] = A->c[k] - x[k];
                w = rad__light_window(L, sqrt(RAD__DOT(v, v)));
                if (!(w > 0.0)) continue;
                ff = rad__light_area_ff(A, x, nx);
                if (!(ff > 0.0)) continue;
                if (!ctx->vis.occluded) { /* no shadows: the exact value, no sample points */
                    for (k = 0; k < 3; ++k) acc[k] += w * RAD__PI * ff * L->intensity[k];
                    continue;
                }
                /* Exact unoccluded irradiance times the visible share of stratified points on
                 * the light, each weighted by its kernel cos_x cos_y / r^2 (a ratio estimator:
                 * exact when nothing occludes, and in a penumbra the near, bright part of the
                 * light counts for what it gives; an unweighted share was 1 % low). */
                side = 1u;
                while (side * side < count) side++;
                /* the rotation depends on the point and the light's centre, not its index: the same
                 * light gives the same estimate alone or among others (rad_direct_cache) */
                rot = rad__hash32(ctx->seed * 0x9e3779b9U ^ rad__hash32((uint32_t)i * 2654435761U + A->salt));
                ru = (rot & 0xffffu) / 65536.0;
                rv = (rot >> 16) / 65536.0;
                for (pass = 0; pass < 2; ++pass)
                    for (m = 0; m < count; ++m) {
                        float y[3];
                        double u = ((m % side) + 0.5) / side + ru, vv = ((m / side) % side + 0.5) / side + rv, dy[3],
                               r2y, kx, ky;
                        if (u >= 1.0) u -= 1.0;
                        if (vv >= 1.0) vv -= 1.0;
                        rad__light_area_point(A, u, vv, y);
                        for (k = 0; k < 3; ++k) dy[k] = y[k] - x[k];
                        r2y = RAD__DOT(dy, dy);
                        kx = RAD__DOT(dy, nx);
                        ky = -RAD__DOT(dy, A->n);
                        if (!(kx > 0.0 && ky > 0.0 && r2y > 0.0)) continue;
                        if (pass == 0) {
                            wsum += kx * ky / (r2y * r2y);
                            continue;
                        }
                        for (k = 0; k < 3; ++k) c[k] = w * RAD__PI * ff * L->intensity[k] * (kx * ky / (r2y * r2y)) / wsum;
                        rad__push(&ctx->vis, &batch, xf, y, c, acc);
                    }
                if (!(wsum > 0.0)) { /* only a sliver is in front: one ray to the centre */
                    float y[3];
                    for (k = 0; k < 3; ++k) {
                        y[k] = (float)A->c[k];
                        c[k] = w * RAD__PI * ff * L->intensity[k];
                    }
                    rad__push(&ctx->vis, &batch, xf, y, c, acc);
                }
                continue;
            }
            w = rad__light_point_weight(L, x, nx);
            if (!(w > 0.0)) continue;
            for (k = 0; k < 3; ++k) c[k] = w * L->intensity[k];
            if (!ctx->vis.occluded) {
                for (k = 0; k < 3; ++k) acc[k] += c[k];
                continue;
            }
            rad__push(&ctx->vis, &batch, xf, L->position, c, acc);
        }
        for (e = 0; e < n_emit; ++e) {
            uint32_t t = ctx->emissive[e];
            const float *tv = s->tri_verts + 9 * (size_t)t;
            const float *tn = s->tri_normals + 3 * (size_t)t;
            static const float unit[3] = {1.0f, 1.0f, 1.0f};
            const float *Le = ctx->unit_radiance ? unit : s->materials[s->tri_material[t]].emission;
            double verts[9], F, side, c[3];
            uint32_t m, rot;
            double ru, rv;
            for (k = 0; k < 9; ++k) verts[k] = tv[k];
            /* One-sided emitters: light leaves the front (normal) side only. */
            side = (x[0] - verts[0]) * tn[0] + (x[1] - verts[1]) * tn[1] + (x[2] - verts[2]) * tn[2];
            if (side <= 0.0) continue;
            /* Exact unoccluded irradiance, E = pi L F(point -> visible part of the triangle),
             * times the visible fraction from stratified shadow rays: no noise when nothing
             * occludes. The triangle is clipped to the half-space in front of x first: an
             * emitter that straddles x's tangent plane lights x only from its front part, and
             * shadow samples behind the plane are not "blocked", they do not count at all. */
            {
                double poly[12];
                int nv = rad__clip_front(verts, x, nx, poly);
                uint32_t front = 0;
                int pass;
                if (nv < 3) continue;
                F = fabs(rad__ff_point_polygon(x, nx, poly, (uint32_t)nv));
                if (!(F > 0.0)) continue;
                if (!ctx->vis.occluded) { /* no shadows: the exact value, no sample points */
                    for (k = 0; k < 3; ++k) acc[k] += RAD__PI * Le[k] * F;
                    continue;
                }
                rot = rad__hash32(ctx->seed * 0x9e3779b9U ^ rad__hash32((uint32_t)i * 2654435761U + t));
                ru = (rot & 0xffffu) / 65536.0;
                rv = (rot >> 16) / 65536.0;
                for (m = 0; m < ctx->samples; ++m) {
                    float y[3];
                    if (rad__emitter_sample(verts, m, ctx->samples, ru, rv, x, nx, y)) front++;
                }
                if (front == 0) { /* only a sliver is in front: one ray to its centroid */
                    float y[3];
                    int q;
                    for (k = 0; k < 3; ++k) {
                        double sum = 0.0;
                        for (q = 0; q < nv; ++q) sum += poly[3 * q + k];
                        y[k] = (float)(sum / nv);
                    }
                    for (k = 0; k < 3; ++k) c[k] = RAD__PI * Le[k] * F;
                    rad__push(&ctx->vis, &batch, xf, y, c, acc);
                    continue;
                }
                /* Each sample's share is its kernel cos_x cos_y / r^2 over the kernels' sum (a
                 * ratio estimator, as for rect and disk lights): an unweighted visible fraction
                 * is biased in a penumbra where the hidden part of the emitter is nearer or
                 * more oblique than the rest (up to 8 % at the Cornell box's centre, beside the tall block). */
                {
                    double ksum = 0.0;
                    for (pass = 0; pass < 2; ++pass)
                        for (m = 0; m < ctx->samples; ++m) {
                            float y[3];
                            double kern;
                            if (!rad__emitter_sample(verts, m, ctx->samples, ru, rv, x, nx, y)) continue;
                            kern = rad__emitter_kernel(x, nx, tn, y);
                            if (pass == 0) {
                                ksum += kern;
                            } else if (ksum > 0.0) {
                                for (k = 0; k < 3; ++k) c[k] = RAD__PI * Le[k] * F * (kern / ksum);
                                rad__push(&ctx->vis, &batch, xf, y, c, acc);
                            }
                        }
                    if (!(ksum > 0.0)) { /* every kernel underflowed: the plain fraction */
                        for (k = 0; k < 3; ++k) c[k] = RAD__PI * Le[k] * F / front;
                        for (m = 0; m < ctx->samples; ++m) {
                            float y[3];
                            if (rad__emitter_sample(verts, m, ctx->samples, ru, rv, x, nx, y))
                                rad__push(&ctx->vis, &batch, xf, y, c, acc);
                        }
                    }
                }
            }
        }
        rad__flush(&ctx->vis, &batch, acc);
        for (k = 0; k < 3; ++k) ctx->out[3 * i + k] = (float)acc[k];
    }
}

static rad_result rad__check_lights(const rad_direct_desc *d)
{
    size_t l;
    if (d->light_count && !d->lights) return RAD_ERROR_INVALID_ARGUMENT;
    for (l = 0; l < d->light_count; ++l) {
        rad_result r = rad__light_check(&d->lights[l]);
        if (r) return r;
    }
    return RAD_OK;
}

/* Direct light at points from d's lights and the emitting triangles (emissive, count; with
 * unit_radiance each emits (1, 1, 1) instead of its material's emission). */
static rad_result rad__direct_points_emit(const rad_scene *s, const rad_direct_desc *d, size_t count,
                                         const float *positions, const float *normals, uint32_t seed,
                                         const uint32_t *emissive, uint32_t emissive_count, int unit_radiance,
                                         float *irradiance)
{
    rad__direct_ctx ctx;
    rad_result r;
    if (!s || !d || (count && (!positions || !normals || !irradiance))) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__check_lights(d);
    if (r) return r;
    if (d->visibility < RAD_VISIBILITY_DEFAULT || d->visibility > RAD_VISIBILITY_CUSTOM)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (d->emitter_samples > 65536) return RAD_ERROR_INVALID_ARGUMENT;
    if ((d->shadows != RAD_SHADOWS_RAYS && d->shadows != RAD_SHADOWS_MAP) || d->shadow_map_size > RAD_SHADOW_MAP_SIZE_MAX ||
        d->shadow_map_filter > 3)
        return RAD_ERROR_INVALID_ARGUMENT;
    memset(&ctx, 0, sizeof ctx);
    ctx.scene = s;
    ctx.desc = d;
    if (d->visibility == RAD_VISIBILITY_CUSTOM) {
        if (!d->custom_visibility.occluded) return RAD_ERROR_INVALID_ARGUMENT;
        ctx.vis = d->custom_visibility;
    } else if (d->visibility != RAD_VISIBILITY_NONE) {
        /* Shadows always use exact triangles: the voxel grid is too coarse for them. */
        ctx.vis.occluded = rad__bvh_segments_occluded;
        ctx.vis.user = (void *)s->bvh;
    }
    ctx.pos = positions;
    ctx.nrm = normals;
    ctx.seed = seed;
    ctx.samples = d->emitter_samples ? d->emitter_samples : 16;
    ctx.out = irradiance;
    ctx.emissive = emissive;
    ctx.emissive_count = emissive_count;
    ctx.unit_radiance = unit_radiance;
    {
        double dx = (double)s->bmax[0] - s->bmin[0], dy = (double)s->bmax[1] - s->bmin[1],
               dz = (double)s->bmax[2] - s->bmin[2];
        /* receivers lie in the scene's box (shading points may sit a little outside it) */
        ctx.sun_far = 4.0 * sqrt(dx * dx + dy * dy + dz * dz) + 1.0;
    }
    {
        rad__area_light *area = NULL;
        size_t l;
        for (l = 0; l < d->light_count && !area; ++l)
            if (d->lights[l].type == RAD_LIGHT_RECT || d->lights[l].type == RAD_LIGHT_DISK) {
                area = (rad__area_light *)rad__calloc(&s->hooks, d->light_count, sizeof *area);
                if (!area) return RAD_ERROR_OUT_OF_MEMORY;
            }
        for (l = 0; area && l < d->light_count; ++l)
            if (d->lights[l].type == RAD_LIGHT_RECT || d->lights[l].type == RAD_LIGHT_DISK)
                rad__light_area_setup(&d->lights[l], &area[l]);
        ctx.area = area;
        if (d->shadows == RAD_SHADOWS_MAP && ctx.vis.occluded && count)
            for (l = 0; l < d->light_count && !ctx.map_lights; ++l) ctx.map_lights = rad__light_has_map(&d->lights[l]);
        rad__parallel_for(&s->hooks, rad__direct_task, &ctx, count);
        rad__free(&s->hooks, area);
    }
    if (ctx.map_lights) {
        /* the point, spot and sun lights the task left out: one map at a time, then its light */
        rad__shadow_map *map = NULL;
        size_t l;
        r = rad__shadow_map_create(s, d->shadow_map_size ? d->shadow_map_size : 256u, d->shadow_map_filter, &map);
        for (l = 0; !r && l < d->light_count; ++l) {
            const rad_light *L = &d->lights[l];
            if (!rad__light_has_map(L) || (L->intensity[0] == 0.0f && L->intensity[1] == 0.0f && L->intensity[2] == 0.0f))
                continue;
            r = rad__shadow_map_render(map, L);
            if (!r) rad__shadow_map_shade(map, count, positions, normals, irradiance);
        }
        rad__shadow_map_destroy(map);
        return r;
    }
    return RAD_OK;
}

rad_result rad__direct_points(const rad_scene *s, const rad_direct_desc *d, size_t count,
                              const float *positions, const float *normals, uint32_t seed,
                              float *irradiance)
{
    if (!s || !d) return RAD_ERROR_INVALID_ARGUMENT;
    return rad__direct_points_emit(s, d, count, positions, normals, seed, s->emissive,
                                   d->skip_emitters ? 0u : s->emissive_count, 0, irradiance);
}

rad_result rad_scene_direct_at(const rad_scene *s, const rad_direct_desc *d, size_t count,
                               const float *positions, const float *normals, uint32_t seed,
                               float *irradiance)
{
    return rad__direct_points(s, d, count, positions, normals, seed, irradiance);
}

/* Patch values = area-weighted means of per-sample values e (3 per sample). */
void rad__patch_means(const rad__patches *p, const float *e, float *direct)
{
    uint32_t i, k;
    for (i = 0; i < p->n; ++i) {
        double acc[3] = {0.0, 0.0, 0.0}, a = 0.0;
        int c;
        for (k = p->sample_begin[i]; k < p->sample_begin[i + 1]; ++k) {
            double w = p->sample_area[k];
            a += w;
            for (c = 0; c < 3; ++c) acc[c] += w * e[3 * (size_t)k + c];
        }
        for (c = 0; c < 3; ++c) direct[3 * (size_t)i + c] = a > 0.0 ? (float)(acc[c] / a) : 0.0f;
    }
}

/* The patch means from a spread subset of at most m samples per patch. */
static rad_result rad__bake_direct_subset(const rad_bake *b, const rad_direct_desc *d, uint32_t m, float *direct)
{
    const rad__patches *p = &b->patches;
    size_t total = 0, k = 0;
    uint32_t i, j;
    float *pos, *nrm, *area, *e;
    rad_result r;
    for (i = 0; i < p->n; ++i) {
        uint32_t c = p->sample_begin[i + 1] - p->sample_begin[i];
        total += c < m ? c : m;
    }
    pos = (float *)rad__calloc(&b->hooks, total ? total : 1, 3 * sizeof(float));
    nrm = (float *)rad__calloc(&b->hooks, total ? total : 1, 3 * sizeof(float));
    area = (float *)rad__calloc(&b->hooks, total ? total : 1, sizeof(float));
    e = (float *)rad__calloc(&b->hooks, total ? total : 1, 3 * sizeof(float));
    r = pos && nrm && area && e ? RAD_OK : RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; !r && i < p->n; ++i) {
        uint32_t s0 = p->sample_begin[i], c = p->sample_begin[i + 1] - s0, use = c < m ? c : m;
        for (j = 0; j < use; ++j, ++k) {
            /* spread over the patch's samples (they run row by row over its pieces) */
            uint32_t s = s0 + (uint32_t)(((uint64_t)2 * j + 1) * c / (2u * (uint64_t)use));
            memcpy(pos + 3 * k, p->sample_pos + 3 * (size_t)s, 3 * sizeof(float));
            memcpy(nrm + 3 * k, p->sample_nrm + 3 * (size_t)s, 3 * sizeof(float));
            area[k] = p->sample_area[s];
        }
    }
    if (!r) r = rad__direct_points(b->scene, d, total, pos, nrm, 1u, e);
    for (i = 0, k = 0; !r && i < p->n; ++i) {
        uint32_t c = p->sample_begin[i + 1] - p->sample_begin[i], use = c < m ? c : m;
        double acc[3] = {0.0, 0.0, 0.0}, a = 0.0;
        int ch;
        for (j = 0; j < use; ++j, ++k) {
            a += area[k];
            for (ch = 0; ch < 3; ++ch) acc[ch] += (double)area[k] * e[3 * k + (size_t)ch];
        }
        for (ch = 0; ch < 3; ++ch) direct[3 * (size_t)i + ch] = a > 0.0 ? (float)(acc[ch] / a) : 0.0f;
    }
    rad__free(&b->hooks, pos);
    rad__free(&b->hooks, nrm);
    rad__free(&b->hooks, area);
    rad__free(&b->hooks, e);
    return r;
}

rad_result rad_bake_direct(const rad_bake *b, const rad_direct_desc *d, float *direct)
{
    const rad__patches *p;
    float *e;
    rad_result r;
    if (!b || !d || !direct) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->patch_samples) return rad__bake_direct_subset(b, d, d->patch_samples, direct);
    p = &b->patches;
    e = (float *)rad__calloc(&b->hooks, p->sample_count ? p->sample_count : 1, 3 * sizeof(float));
    if (!e) return RAD_ERROR_OUT_OF_MEMORY;
    r = rad__direct_points(b->scene, d, p->sample_count, p->sample_pos, p->sample_nrm, 1u, e);
    if (!r) rad__patch_means(p, e, direct);
    rad__free(&b->hooks, e);
    return r;
}

rad_result rad__bake_direct_unit(const rad_bake *b, const rad_direct_desc *d, const uint32_t *tris, uint32_t tri_count,
                                 float *direct)
{
    const rad__patches *p = &b->patches;
    rad_direct_desc none = *d;
    float *e;
    rad_result r;
    none.lights = NULL;
    none.light_count = 0;
    e = (float *)rad__calloc(&b->hooks, p->sample_count ? p->sample_count : 1, 3 * sizeof(float));
    if (!e) return RAD_ERROR_OUT_OF_MEMORY;
    /* seed 1 as rad_bake_direct: the basis times the baked radiance is its emitter term */
    r = rad__direct_points_emit(b->scene, &none, p->sample_count, p->sample_pos, p->sample_nrm, 1u, tris, tri_count, 1, e);
    if (!r) rad__patch_means(p, e, direct);
    rad__free(&b->hooks, e);
    return r;
}
