/* finalgather.c - irradiance at any point from the light the surfaces reflect, by cosine-weighted
 * rays (rad_bake_final_gather in rad.h): the receivers that the patch interpolation of
 * rad/gather.c cannot serve, such as probes in free space. E = pi * mean(L) over the rays, with
 * L = albedo/pi * (the patches' incident light gathered at the hit point, on the side hit). */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__FG_BATCH 64u

typedef struct rad__fg_ctx {
    const rad_bake *b;
    uint32_t rays, seed;
    const float *albedo;
    const float *pos, *nrm, *values;
    float *out;
    double eps;
} rad__fg_ctx;

/* A unit frame (t, s, n) around n. */
static void rad__fg_frame(const double n[3], double t[3], double s[3])
{
    double a[3] = {0.0, 0.0, 0.0}, len;
    int ax = fabs(n[0]) <= fabs(n[1]) && fabs(n[0]) <= fabs(n[2]) ? 0 : fabs(n[1]) <= fabs(n[2]) ? 1 : 2;
    a[ax] = 1.0;
    t[0] = a[1] * n[2] - a[2] * n[1];
    t[1] = a[2] * n[0] - a[0] * n[2];
    t[2] = a[0] * n[1] - a[1] * n[0];
    len = sqrt(RAD__DOT(t, t));
    t[0] /= len, t[1] /= len, t[2] /= len;
    s[0] = n[1] * t[2] - n[2] * t[1];
    s[1] = n[2] * t[0] - n[0] * t[2];
    s[2] = n[0] * t[1] - n[1] * t[0];
}

void rad__fg_rays_init(rad__fg_rays *r, uint32_t seed, size_t index, uint32_t rays, const float *position,
                       const float *normal, double eps)
{
    double len;
    uint32_t rot;
    int k;
    r->side = 1;
    while (r->side * r->side < rays) r->side++;
    for (k = 0; k < 3; ++k) r->n[k] = normal[k];
    len = sqrt(RAD__DOT(r->n, r->n));
    for (k = 0; k < 3; ++k) {
        r->n[k] /= len;
        r->org[k] = (float)(position[k] + eps * r->n[k]);
    }
    rad__fg_frame(r->n, r->t, r->s);
    rot = rad__hash32(seed * 0x9e3779b9u ^ rad__hash32((uint32_t)index * 0x85ebca6bu + 0x27d4eb2fu));
    r->ru = (rot & 0xffffu) / 65536.0;
    r->rv = (rot >> 16) / 65536.0;
}

void rad__fg_ray(const rad__fg_rays *r, uint32_t id, float dir[3])
{
    /* stratum id of side x side, cosine-weighted (Malley) */
    uint32_t side = r->side;
    double u = ((id % side) + 0.5) / side + r->ru, v = ((id / side) % side + 0.5) / side + r->rv, rr, phi, z;
    int k;
    if (u >= 1.0) u -= 1.0;
    if (v >= 1.0) v -= 1.0;
    rr = sqrt(u);
    phi = 2.0 * RAD__PI * v;
    z = sqrt(1.0 - u > 0.0 ? 1.0 - u : 0.0);
    for (k = 0; k < 3; ++k) dir[k] = (float)(rr * cos(phi) * r->t[k] + rr * sin(phi) * r->s[k] + z * r->n[k]);
}

int rad__fg_hit(const rad_scene *sc, const float org[3], const float dir[3], uint32_t *tri, float hp[3], float hn[3])
{
    float tt, uu, vv;
    int k;
    if (rad__bvh_intersect(sc->bvh, org, dir, 0.0f, 3.4e38f, &tt, tri, &uu, &vv)) {
        const float *tn = sc->tri_normals + 3 * (size_t)*tri;
        double dn = (double)tn[0] * dir[0] + (double)tn[1] * dir[1] + (double)tn[2] * dir[2];
        for (k = 0; k < 3; ++k) {
            hp[k] = org[k] + tt * dir[k];
            hn[k] = dn > 0.0 ? -tn[k] : tn[k]; /* the side the ray arrives on */
        }
        return 1;
    }
    return 0;
}

double rad__fg_eps(const rad_scene *sc)
{
    /* rays start a little off the surface a point may lie on, in the scale of the scene */
    double scale = 0.0;
    int k;
    for (k = 0; k < 3; ++k) {
        double m = fabs(sc->bmin[k]) > fabs(sc->bmax[k]) ? fabs(sc->bmin[k]) : fabs(sc->bmax[k]);
        if (m > scale) scale = m;
    }
    return 1e-5 * (scale > 0.0 ? scale : 1.0);
}

static void rad__fg_task(void *vctx, size_t begin, size_t end)
{
    const rad__fg_ctx *c = (const rad__fg_ctx *)vctx;
    const rad_scene *sc = c->b->scene;
    uint32_t m;
    size_t i;
    for (i = begin; i < end; ++i) {
        double sum[3] = {0.0, 0.0, 0.0};
        float dir[3], hp[3 * RAD__FG_BATCH], hn[3 * RAD__FG_BATCH], e[3 * RAD__FG_BATCH];
        uint32_t tri[RAD__FG_BATCH];
        rad__fg_rays fr;
        int k;
        rad__fg_rays_init(&fr, c->seed, i, c->rays, c->pos + 3 * i, c->nrm + 3 * i, c->eps);
        for (m = 0; m < c->rays; m += RAD__FG_BATCH) {
            uint32_t nb = c->rays - m < RAD__FG_BATCH ? c->rays - m : RAD__FG_BATCH, q, nh = 0;
            for (q = 0; q < nb; ++q) {
                rad__fg_ray(&fr, m + q, dir);
                if (rad__fg_hit(sc, fr.org, dir, &tri[nh], hp + 3 * nh, hn + 3 * nh)) nh++;
            }
            if (nh) rad__patches_gather(&c->b->patches, nh, hp, hn, c->values, e);
            for (q = 0; q < nh; ++q) {
                uint32_t mat = sc->tri_material[tri[q]];
                const float *a = c->albedo ? c->albedo + 3 * (size_t)mat : sc->materials[mat].albedo;
                for (k = 0; k < 3; ++k) sum[k] += (double)a[k] * e[3 * q + (size_t)k];
            }
        }
        /* E = pi * mean(L) = pi * mean(albedo / pi * E_hit) = mean(albedo * E_hit) */
        for (k = 0; k < 3; ++k) c->out[3 * i + (size_t)k] = (float)(sum[k] / c->rays);
    }
}

rad_result rad_bake_final_gather(const rad_bake *b, const rad_final_gather_desc *d, size_t count, const float *positions,
                                 const float *normals, const float *patch_values, size_t patch_values_count,
                                 float *irradiance)
{
    rad__fg_ctx c;
    size_t i;
    if (!b || !d || (count && (!positions || !normals || !irradiance)) || !patch_values) return RAD_ERROR_INVALID_ARGUMENT;
    if (patch_values_count != 3 * (size_t)b->patches.n) return RAD_ERROR_SIZE_MISMATCH;
    if (d->rays > 1048576u) return RAD_ERROR_INVALID_ARGUMENT;
    for (i = 0; i < 3 * count; ++i)
        if (!rad__isfinite(positions[i]) || !rad__isfinite(normals[i])) return RAD_ERROR_NONFINITE;
    for (i = 0; i < count; ++i) {
        const float *nn = normals + 3 * i;
        if (!((double)nn[0] * nn[0] + (double)nn[1] * nn[1] + (double)nn[2] * nn[2] > 0.0)) return RAD_ERROR_INVALID_ARGUMENT;
    }
    for (i = 0; i < patch_values_count; ++i)
        if (!rad__isfinite(patch_values[i])) return RAD_ERROR_NONFINITE;
    memset(&c, 0, sizeof c);
    c.b = b;
    c.rays = d->rays ? d->rays : 1024u;
    c.seed = d->seed;
    c.albedo = d->albedo;
    c.pos = positions;
    c.nrm = normals;
    c.values = patch_values;
    c.out = irradiance;
    c.eps = rad__fg_eps(b->scene);
    rad__parallel_for(&b->hooks, rad__fg_task, &c, count);
    return RAD_OK;
}
