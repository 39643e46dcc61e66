/* reference.c - see reference.h: the path tracer. */
#include "reference.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define REF_PI 3.14159265358979323846
#define REF_INF_T 3.4e38f
/* A path that survives this many bounces has probability < 0.95^1000 under the roulette:
 * the cap only guards against endless loops, it biases nothing measurable. */
#define REF_HARD_BOUNCES 1000u

/* ------------------------------------------------------------ scene data */
typedef struct ref_tri {
    float v[9];        /* vertices */
    float n[3];        /* geometric unit normal (front side) */
    float albedo[3], emission[3];
    double area;
    double emit_pdf;   /* probability of picking this triangle for emitter sampling / area */
} ref_tri;

typedef struct ref_ctx {
    const rad_reference_desc *d;
    const ref_tri *tris;
    uint32_t ntris;
    const uint32_t *emit;   /* emissive triangles (empty when skip_emitters) */
    const double *emit_cdf; /* running sum of the pick probabilities, last = 1 */
    uint32_t nemit;
    const rad_light *lights;
    size_t nlights;
    double eps;             /* origin offset along the normal, scene units */
    double far;             /* a sun's shadow rays end this far away: outside the scene */
    float eye[3], fwd[3], right[3], up[3], tanh_, aspect;
    uint32_t min_b, max_b, rr_start;
    float *rgb, *var;
    rad_result *row_err;
    uint64_t *row_rays, *row_verts;
} ref_ctx;

/* ------------------------------------------------------------ random numbers */
/* PCG32 (O'Neill): small state, good statistics, one stream per (pixel, sample) so the image
 * does not depend on how rows are spread over threads. */
typedef struct ref_rng {
    uint64_t s, inc;
} ref_rng;

static uint64_t ref_mix64(uint64_t x)
{
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

static uint32_t ref_u32(ref_rng *r)
{
    uint64_t old = r->s;
    uint32_t xs, rot;
    r->s = old * 6364136223846793005ULL + r->inc;
    xs = (uint32_t)(((old >> 18) ^ old) >> 27);
    rot = (uint32_t)(old >> 59);
    return (xs >> rot) | (xs << ((32u - rot) & 31u));
}

/* Uniform in [0, 1). */
static double ref_u01(ref_rng *r)
{
    return ref_u32(r) * (1.0 / 4294967296.0);
}

static void ref_rng_init(ref_rng *r, uint64_t seed, uint64_t pixel, uint64_t sample)
{
    uint64_t k = ref_mix64(ref_mix64(seed) ^ ref_mix64(pixel * 0x632be59bd9b4e019ULL + sample));
    r->s = ref_mix64(k);
    r->inc = ref_mix64(k ^ 0xda942042e4dd58b5ULL) | 1u;
    (void)ref_u32(r);
}

/* ------------------------------------------------------------ small vector helpers */
static double dot3d(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void ref_cross_f(float *o, const float *a, const float *b)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static int ref_norm_f(float *a)
{
    float l = sqrtf(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(l > 0.0f) || !(l < 3.4e38f)) return 0;
    a[0] /= l; a[1] /= l; a[2] /= l;
    return 1;
}

static rad_result ref_cast(const ref_ctx *c, const float o[3], const float dir[3], float tmax, rad_hit *h)
{
    if (c->d->intersect) return c->d->intersect(c->d->intersect_user, 1, o, dir, &tmax, h);
    return rad_scene_intersect(c->d->scene, 1, o, dir, &tmax, h);
}

/* The range window of rad.h: (1 - (d/range)^4)^2, clamped at 0; 1 without a range. */
static double ref_window(const rad_light *l, double dist)
{
    double q = l->range > 0.0f ? dist / l->range : 0.0, w;
    w = 1.0 - q * q * q * q;
    return w > 0.0 ? w * w : 0.0;
}

/* A rect or disk light's frame: unit normal n (emitting side), tangent t, bitangent b = n x t,
 * from rad.h's definition (tangent made orthogonal to n; zero or parallel: the axis least
 * aligned with n). */
static void ref_area_frame(const rad_light *l, double n[3], double t[3], double b[3])
{
    double len = sqrt((double)l->direction[0] * l->direction[0] + (double)l->direction[1] * l->direction[1] +
                      (double)l->direction[2] * l->direction[2]), tl, tn;
    int k;
    for (k = 0; k < 3; ++k) {
        n[k] = l->direction[k] / len;
        t[k] = l->tangent[k];
    }
    tl = sqrt(dot3d(t, t));
    tn = dot3d(t, n);
    for (k = 0; k < 3; ++k) t[k] -= tn * n[k];
    if (!(sqrt(dot3d(t, t)) > 1e-6 * (tl + 1e-30))) {
        int ax = fabs(n[0]) <= fabs(n[1]) && fabs(n[0]) <= fabs(n[2]) ? 0 : fabs(n[1]) <= fabs(n[2]) ? 1 : 2;
        for (k = 0; k < 3; ++k) t[k] = (k == ax) - n[ax] * n[k];
    }
    tl = sqrt(dot3d(t, t));
    for (k = 0; k < 3; ++k) t[k] /= tl;
    b[0] = n[1] * t[2] - n[2] * t[1];
    b[1] = n[2] * t[0] - n[0] * t[2];
    b[2] = n[0] * t[1] - n[1] * t[0];
}

/* Spot cone falloff, the rule of rad/direct.c (kept identical so both renders agree). */
static double ref_spot(const rad_light *l, const double dir_from_light[3])
{
    double ax[3], len, cosa, ci, co, t;
    ax[0] = l->direction[0];
    ax[1] = l->direction[1];
    ax[2] = l->direction[2];
    len = sqrt(dot3d(ax, ax));
    cosa = dot3d(ax, dir_from_light) / len;
    ci = cos(l->inner_angle_deg * REF_PI / 180.0);
    co = cos(l->outer_angle_deg * REF_PI / 180.0);
    if (cosa >= ci) return 1.0;
    if (cosa <= co) return 0.0;
    t = (cosa - co) / (ci - co);
    return t * t * (3.0 - 2.0 * t);
}

/* Index of the emitter whose CDF interval holds u. */
static uint32_t ref_pick(const ref_ctx *c, double u)
{
    uint32_t lo = 0, hi = c->nemit - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (u < c->emit_cdf[mid]) hi = mid;
        else lo = mid + 1;
    }
    return lo;
}

/* Power heuristic weight of strategy a against b. */
static double ref_mis(double pa, double pb)
{
    double a2 = pa * pa, b2 = pb * pb;
    return a2 + b2 > 0.0 ? a2 / (a2 + b2) : 0.0;
}

/* Light arriving at p (shading normal ns, offset origin xo) straight from the lights and one
 * emitter sample: the irradiance estimate E, to be scaled by albedo/pi * throughput. */
static rad_result ref_nee(const ref_ctx *c, ref_rng *rng, const double p[3], const double ns[3],
                          const float xo[3], double E[3], uint64_t *rays)
{
    size_t l;
    int k;
    rad_result r;
    E[0] = E[1] = E[2] = 0.0;
    for (l = 0; l < c->nlights; ++l) {
        const rad_light *L = &c->lights[l];
        double v[3], r2, rr, cosx, w;
        float sd[3];
        rad_hit h;
        if (L->type == RAD_LIGHT_SUN) {
            double len = sqrt((double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
                              (double)L->direction[2] * L->direction[2]);
            cosx = -(ns[0] * L->direction[0] + ns[1] * L->direction[1] + ns[2] * L->direction[2]) / len;
            if (!(cosx > 0.0)) continue;
            for (k = 0; k < 3; ++k) sd[k] = (float)(-c->far * L->direction[k] / len);
            r = ref_cast(c, xo, sd, 1.0f, &h);
            (*rays)++;
            if (r) return r;
            if (h.triangle != UINT32_MAX) continue;
            for (k = 0; k < 3; ++k) E[k] += cosx * L->intensity[k];
            continue;
        }
        if (L->type == RAD_LIGHT_RECT || L->type == RAD_LIGHT_DISK) {
            /* one point uniform on the light's area (pdf 1/area): E = Le cos_x cos_y area / r^2 */
            double n[3], t[3], b[3], y[3], wv[3], pu, pv, area, cosy, u1 = ref_u01(rng), u2 = ref_u01(rng);
            ref_area_frame(L, n, t, b);
            if (L->type == RAD_LIGHT_RECT) {
                pu = (u1 - 0.5) * L->size[0];
                pv = (u2 - 0.5) * L->size[1];
                area = (double)L->size[0] * L->size[1];
            } else {
                double rad = L->size[0] * sqrt(u1), phi = 2.0 * REF_PI * u2;
                pu = rad * cos(phi);
                pv = rad * sin(phi);
                area = REF_PI * (double)L->size[0] * L->size[0];
            }
            for (k = 0; k < 3; ++k) {
                y[k] = L->position[k] + pu * t[k] + pv * b[k];
                wv[k] = y[k] - p[k];
                v[k] = (double)L->position[k] - p[k];
            }
            w = ref_window(L, sqrt(dot3d(v, v)));
            r2 = dot3d(wv, wv);
            if (!(w > 0.0) || !(r2 > 0.0)) continue;
            rr = sqrt(r2);
            cosx = dot3d(ns, wv) / rr;
            cosy = -dot3d(n, wv) / rr;
            if (!(cosx > 0.0 && cosy > 0.0)) continue;
            for (k = 0; k < 3; ++k) sd[k] = (float)(y[k] - xo[k]);
            r = ref_cast(c, xo, sd, 1.0f, &h);
            (*rays)++;
            if (r) return r;
            if (h.triangle != UINT32_MAX) continue;
            for (k = 0; k < 3; ++k) E[k] += w * L->intensity[k] * cosx * cosy * area / r2;
            continue;
        }
        for (k = 0; k < 3; ++k) v[k] = (double)L->position[k] - p[k];
        r2 = dot3d(v, v);
        if (!(r2 > 0.0)) continue;
        rr = sqrt(r2);
        cosx = dot3d(ns, v) / rr;
        if (cosx <= 0.0) continue;
        w = cosx / r2 * ref_window(L, rr);
        if (L->type == RAD_LIGHT_SPOT) {
            double back[3];
            for (k = 0; k < 3; ++k) back[k] = -v[k] / rr;
            w *= ref_spot(L, back);
        }
        if (!(w > 0.0)) continue;
        for (k = 0; k < 3; ++k) sd[k] = L->position[k] - xo[k];
        r = ref_cast(c, xo, sd, 1.0f, &h);
        (*rays)++;
        if (r) return r;
        if (h.triangle != UINT32_MAX) continue;
        for (k = 0; k < 3; ++k) E[k] += w * L->intensity[k];
    }
    if (c->nemit) {
        double u = ref_u01(rng), u1 = ref_u01(rng), u2 = ref_u01(rng);
        uint32_t e = ref_pick(c, u);
        const ref_tri *T = &c->tris[c->emit[e]];
        double su = sqrt(u1), b0 = 1.0 - su, b1 = u2 * su, b2 = 1.0 - b0 - b1;
        double y[3], wv[3], rel[3], r2, rr, cosx, cosy, pl, pb, n[3];
        float tgt[3], sd[3];
        rad_hit h;
        for (k = 0; k < 3; ++k) {
            n[k] = T->n[k];
            y[k] = b0 * T->v[k] + b1 * T->v[3 + k] + b2 * T->v[6 + k];
            wv[k] = y[k] - p[k];
            rel[k] = p[k] - (double)T->v[k];
        }
        r2 = dot3d(wv, wv);
        /* One-sided emitters: p must lie in front of the emitter's plane. */
        if (r2 > 0.0 && dot3d(rel, n) > 0.0) {
            rr = sqrt(r2);
            cosx = dot3d(ns, wv) / rr;
            cosy = -dot3d(n, wv) / rr;
            if (cosx > 0.0 && cosy > 0.0) {
                /* The target sits eps in front of the emitter so that the emitter itself lies
                 * beyond t = 1 and only true blockers stop the ray. */
                for (k = 0; k < 3; ++k) {
                    tgt[k] = (float)(y[k] + c->eps * n[k]);
                    sd[k] = tgt[k] - xo[k];
                }
                r = ref_cast(c, xo, sd, 1.0f, &h);
                (*rays)++;
                if (r) return r;
                if (h.triangle == UINT32_MAX) {
                    pl = T->emit_pdf * r2 / cosy;  /* solid-angle pdf of this sample */
                    pb = cosx / REF_PI;            /* cosine bounce pdf of the same direction */
                    for (k = 0; k < 3; ++k) E[k] += T->emission[k] * cosx / pl * ref_mis(pl, pb);
                }
            }
        }
    }
    return RAD_OK;
}

/* One path from the camera: its radiance estimate in L. */
static rad_result ref_path(const ref_ctx *c, ref_rng *rng, const float o0[3], const float d0[3],
                           double L[3], uint64_t *rays, uint64_t *verts)
{
    float o[3], dir[3];
    double beta[3] = {1.0, 1.0, 1.0}, prev_p[3] = {0, 0, 0}, prev_pdf = 0.0;
    uint32_t b = 0;
    int k;
    rad_result r;
    L[0] = L[1] = L[2] = 0.0;
    memcpy(o, o0, sizeof o);
    memcpy(dir, d0, sizeof dir);
    for (;;) {
        rad_hit h;
        const ref_tri *T;
        double n[3], dd[3], p[3], ns[3], dn, amax, tx[3], ty[3], u1, u2, rr, phi, lx, ly, lz, q;
        float xo[3];
        int front;
        r = ref_cast(c, o, dir, REF_INF_T, &h);
        (*rays)++;
        if (r) return r;
        if (h.triangle == UINT32_MAX || h.triangle >= c->ntris) break;
        (*verts)++;
        T = &c->tris[h.triangle];
        for (k = 0; k < 3; ++k) {
            n[k] = T->n[k];
            dd[k] = dir[k];
            /* From the barycentrics: on the triangle's plane to rounding, unlike o + t d. */
            p[k] = T->v[k] + h.u * ((double)T->v[3 + k] - T->v[k]) + h.v * ((double)T->v[6 + k] - T->v[k]);
        }
        dn = dot3d(dd, n);
        front = dn < 0.0;
        if (front && b >= c->min_b && (T->emission[0] > 0.0f || T->emission[1] > 0.0f || T->emission[2] > 0.0f)) {
            double w = 1.0;
            /* Camera rays see emitters even with skip_emitters, as rad_render draws them. */
            if (b > 0) {
                if (!c->nemit) w = 0.0;
                else if (T->emit_pdf > 0.0) {
                    double rel[3], d2, cosy;
                    for (k = 0; k < 3; ++k) rel[k] = p[k] - prev_p[k];
                    d2 = dot3d(rel, rel);
                    cosy = -dn / sqrt(dot3d(dd, dd));
                    w = cosy > 0.0 ? ref_mis(prev_pdf, T->emit_pdf * d2 / cosy) : 0.0;
                }
            }
            for (k = 0; k < 3; ++k) L[k] += beta[k] * T->emission[k] * w;
        }
        if (b >= c->max_b) break;
        amax = T->albedo[0] > T->albedo[1] ? T->albedo[0] : T->albedo[1];
        if (T->albedo[2] > amax) amax = T->albedo[2];
        if (!(amax > 0.0)) break;
        /* Both sides reflect: shade the side the ray arrived on. */
        for (k = 0; k < 3; ++k) {
            ns[k] = front ? n[k] : -n[k];
            xo[k] = (float)(p[k] + c->eps * ns[k]);
        }
        if (b + 1 >= c->min_b && (c->nlights || c->nemit)) {
            double E[3];
            r = ref_nee(c, rng, p, ns, xo, E, rays);
            if (r) return r;
            for (k = 0; k < 3; ++k) L[k] += beta[k] * T->albedo[k] / REF_PI * E[k];
        }
        /* Cosine-weighted bounce: throughput times albedo/pi cos / (cos/pi) = albedo. */
        if (fabs(ns[0]) > 0.5) { tx[0] = ns[1]; tx[1] = -ns[0]; tx[2] = 0.0; }
        else { tx[0] = 0.0; tx[1] = ns[2]; tx[2] = -ns[1]; }
        rr = sqrt(dot3d(tx, tx));
        for (k = 0; k < 3; ++k) tx[k] /= rr;
        ty[0] = ns[1] * tx[2] - ns[2] * tx[1];
        ty[1] = ns[2] * tx[0] - ns[0] * tx[2];
        ty[2] = ns[0] * tx[1] - ns[1] * tx[0];
        u1 = ref_u01(rng);
        u2 = ref_u01(rng);
        rr = sqrt(u1);
        phi = 2.0 * REF_PI * u2;
        lx = rr * cos(phi);
        ly = rr * sin(phi);
        lz = sqrt(1.0 - u1);
        if (!(lz > 0.0)) break; /* tangent direction: probability 0 */
        for (k = 0; k < 3; ++k) {
            dir[k] = (float)(lx * tx[k] + ly * ty[k] + lz * ns[k]);
            o[k] = xo[k];
            prev_p[k] = p[k];
            beta[k] *= T->albedo[k];
        }
        prev_pdf = lz / REF_PI;
        b++;
        if (b >= c->rr_start) {
            q = beta[0] > beta[1] ? beta[0] : beta[1];
            if (beta[2] > q) q = beta[2];
            if (q > 0.95) q = 0.95;
            if (!(q > 0.0) || ref_u01(rng) >= q) break;
            for (k = 0; k < 3; ++k) beta[k] /= q;
        }
    }
    return RAD_OK;
}

static void ref_rows(void *vctx, size_t begin, size_t end)
{
    const ref_ctx *c = (const ref_ctx *)vctx;
    const rad_reference_desc *d = c->d;
    int W = d->width, H = d->height;
    uint32_t spp = d->spp, side = 1, nstrat, s;
    size_t y;
    while ((side + 1) * (side + 1) <= spp) side++;
    /* Whole sets of side*side strata, the rest uniform: every set and every extra sample is
     * an unbiased estimate of the pixel average. */
    nstrat = (spp / (side * side)) * side * side;
    for (y = begin; y < end; ++y) {
        rad_result r = RAD_OK;
        uint64_t rays = 0, verts = 0;
        int x, k;
        for (x = 0; x < W && !r; ++x) {
            double sum[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
            size_t pix = y * (size_t)W + (size_t)x;
            for (s = 0; s < spp; ++s) {
                ref_rng rng;
                float jx, jy, px, py, dir[3];
                double L[3];
                ref_rng_init(&rng, d->seed, pix, s);
                if (s < nstrat) {
                    uint32_t st = s % (side * side);
                    jx = (float)(((st % side) + ref_u01(&rng)) / side);
                    jy = (float)(((st / side) + ref_u01(&rng)) / side);
                } else {
                    jx = (float)ref_u01(&rng);
                    jy = (float)ref_u01(&rng);
                }
                /* The pixel mapping of rad_render. */
                px = (2.0f * (x + jx) / W - 1.0f) * c->tanh_ * c->aspect;
                py = (1.0f - 2.0f * ((float)y + jy) / H) * c->tanh_;
                for (k = 0; k < 3; ++k) dir[k] = c->fwd[k] + px * c->right[k] + py * c->up[k];
                r = ref_path(c, &rng, c->eye, dir, L, &rays, &verts);
                if (r) break;
                for (k = 0; k < 3; ++k) {
                    sum[k] += L[k];
                    sq[k] += L[k] * L[k];
                }
            }
            for (k = 0; k < 3; ++k) {
                double m = sum[k] / spp;
                c->rgb[3 * pix + k] = (float)m;
                if (c->var) {
                    double v = spp > 1 ? (sq[k] - spp * m * m) / ((double)spp - 1.0) / spp : 0.0;
                    c->var[3 * pix + k] = (float)(v > 0.0 ? v : 0.0);
                }
            }
        }
        c->row_err[y] = r;
        c->row_rays[y] = rays;
        c->row_verts[y] = verts;
    }
}

static double ref_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* What rad_reference_render and rad_reference_irradiance share: the triangles, the emitters
 * picked by power, the offsets; c->d, lights, bounce limits set. Frees nothing on failure (the
 * caller frees *tris, *emit, *cdf, NULL or not). */
static rad_result ref_prepare(const rad_reference_desc *d, ref_ctx *c, ref_tri **out_tris, uint32_t **out_emit,
                              double **out_cdf)
{
    rad_scene_info info;
    rad_direct_desc check;
    ref_tri *tris = NULL;
    uint32_t *emit = NULL;
    double *cdf = NULL, total = 0.0, scale = 0.0, diag2 = 0.0;
    rad_result r;
    uint32_t i, ne = 0;
    int k, skip;
    /* Light validation is the library's own (RAD_ERROR_BAD_LIGHT for the same lights). */
    memset(&check, 0, sizeof check);
    if (d->direct) {
        check.lights = d->direct->lights;
        check.light_count = d->direct->light_count;
    }
    check.visibility = RAD_VISIBILITY_NONE;
    r = rad_scene_direct_at(d->scene, &check, 0, NULL, NULL, 0, NULL);
    if (r) return r;
    r = rad_scene_get_info(d->scene, &info);
    if (r) return r;
    if (info.triangle_count > UINT32_MAX - 1) return RAD_ERROR_LIMIT;
    skip = d->direct && d->direct->skip_emitters;
    *out_tris = tris = (ref_tri *)malloc((info.triangle_count ? info.triangle_count : 1) * sizeof *tris);
    if (!tris) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < (uint32_t)info.triangle_count; ++i) {
        ref_tri *T = &tris[i];
        rad_material m;
        double e1[3], e2[3], cr[3];
        rad_scene_get_triangle(d->scene, i, T->v, T->n, &m);
        for (k = 0; k < 3; ++k) {
            T->albedo[k] = m.albedo[k];
            T->emission[k] = m.emission[k];
            e1[k] = (double)T->v[3 + k] - T->v[k];
            e2[k] = (double)T->v[6 + k] - T->v[k];
        }
        cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
        cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
        cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
        T->area = 0.5 * sqrt(dot3d(cr, cr));
        T->emit_pdf = 0.0;
        if (!skip && T->area > 0.0 && m.emission[0] + m.emission[1] + m.emission[2] > 0.0f) ne++;
    }
    if (ne) {
        *out_emit = emit = (uint32_t *)malloc(ne * sizeof *emit);
        *out_cdf = cdf = (double *)malloc(ne * sizeof *cdf);
        if (!emit || !cdf) return RAD_ERROR_OUT_OF_MEMORY;
        ne = 0;
        for (i = 0; i < (uint32_t)info.triangle_count; ++i) {
            const ref_tri *T = &tris[i];
            double pw = T->area * ((double)T->emission[0] + T->emission[1] + T->emission[2]);
            if (skip || !(T->area > 0.0) || !(pw > 0.0)) continue;
            /* Picked in proportion to emitted power (summed over channels). */
            total += pw;
            emit[ne] = i;
            cdf[ne++] = total;
        }
        for (i = 0; i < ne; ++i) {
            ref_tri *T = &tris[emit[i]];
            double pw = T->area * ((double)T->emission[0] + T->emission[1] + T->emission[2]);
            cdf[i] /= total;
            T->emit_pdf = pw / total / T->area;
        }
        cdf[ne - 1] = 1.0;
    }
    /* Offsets in the scale of the coordinates, as the ray queries' own tolerances. */
    for (k = 0; k < 3; ++k) {
        double ext = (double)info.bounds_max[k] - info.bounds_min[k];
        double m = fabs(info.bounds_min[k]) > fabs(info.bounds_max[k]) ? fabs(info.bounds_min[k]) : fabs(info.bounds_max[k]);
        diag2 += ext * ext;
        if (m > scale) scale = m;
    }
    if (sqrt(diag2) > scale) scale = sqrt(diag2);
    c->eps = scale > 0.0 ? 1e-5 * scale : 1e-6;
    c->far = 4.0 * sqrt(diag2) + 1.0;
    c->d = d;
    c->tris = tris;
    c->ntris = (uint32_t)info.triangle_count;
    c->emit = emit;
    c->emit_cdf = cdf;
    c->nemit = ne;
    c->lights = d->direct ? d->direct->lights : NULL;
    c->nlights = d->direct ? d->direct->light_count : 0;
    c->min_b = d->mode == RAD_REFERENCE_INDIRECT ? 2u : 0u;
    c->max_b = d->mode == RAD_REFERENCE_DIRECT ? 1u : REF_HARD_BOUNCES;
    if (d->max_bounces && d->max_bounces < c->max_b) c->max_b = d->max_bounces;
    c->rr_start = d->rr_start ? d->rr_start : 3u;
    return RAD_OK;
}

rad_result rad_reference_render(const rad_reference_desc *d, float *rgb, float *variance,
                                rad_reference_stats *stats)
{
    ref_ctx c;
    ref_tri *tris = NULL;
    uint32_t *emit = NULL;
    double *cdf = NULL, t0 = ref_now();
    rad_result r;
    size_t y, npix;
    int k;
    if (stats) memset(stats, 0, sizeof *stats);
    if (!d || !rgb || !d->scene || d->width <= 0 || d->height <= 0 || d->width > 16384 ||
        d->height > 16384 || d->spp < 1 || d->spp > 1048576u || d->mode < RAD_REFERENCE_FULL ||
        d->mode > RAD_REFERENCE_INDIRECT)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->camera.fov_deg > 0.0f && d->camera.fov_deg < 180.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    memset(&c, 0, sizeof c);
    /* Camera basis exactly as rad_render computes it. */
    for (k = 0; k < 3; ++k) {
        c.eye[k] = d->camera.eye[k];
        c.fwd[k] = d->camera.target[k] - d->camera.eye[k];
    }
    if (!ref_norm_f(c.fwd)) return RAD_ERROR_INVALID_ARGUMENT;
    ref_cross_f(c.right, c.fwd, d->camera.up);
    if (!ref_norm_f(c.right)) return RAD_ERROR_INVALID_ARGUMENT;
    ref_cross_f(c.up, c.right, c.fwd);
    c.tanh_ = tanf(0.5f * d->camera.fov_deg * (float)REF_PI / 180.0f);
    c.aspect = (float)d->width / d->height;
    r = ref_prepare(d, &c, &tris, &emit, &cdf);
    if (r) goto done;
    c.rgb = rgb;
    c.var = variance;
    c.row_err = (rad_result *)calloc((size_t)d->height, sizeof *c.row_err);
    c.row_rays = (uint64_t *)calloc((size_t)d->height, sizeof *c.row_rays);
    c.row_verts = (uint64_t *)calloc((size_t)d->height, sizeof *c.row_verts);
    if (!c.row_err || !c.row_rays || !c.row_verts) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    if (d->parallel_for) d->parallel_for(ref_rows, &c, (size_t)d->height, d->parallel_user);
    else ref_rows(&c, 0, (size_t)d->height);
    for (y = 0; y < (size_t)d->height && !r; ++y) r = c.row_err[y];
    if (!r && stats) {
        double sv = 0.0, s2 = 0.0;
        npix = (size_t)d->width * d->height;
        stats->paths = (uint64_t)npix * d->spp;
        for (y = 0; y < (size_t)d->height; ++y) {
            stats->rays += c.row_rays[y];
            stats->mean_vertices += (double)c.row_verts[y];
        }
        stats->mean_vertices /= (double)stats->paths;
        for (y = 0; y < 3 * npix; ++y) {
            s2 += (double)rgb[y] * rgb[y];
            if (variance) sv += variance[y];
        }
        stats->noise_rel = variance && s2 > 0.0 ? sqrt(sv / s2) : 0.0;
        stats->seconds = ref_now() - t0;
    }
done:
    free(c.row_err);
    free(c.row_rays);
    free(c.row_verts);
    free(tris);
    free(emit);
    free(cdf);
    return r;
}

/* ------------------------------------------------------------ irradiance at points (probes) */
typedef struct ref_irr_ctx {
    const ref_ctx *c;      /* min_b = 1: the paths' light after at least one reflection */
    size_t count;
    uint32_t samples;
    const float *pos, *nrm;
    double *sum;           /* per point: direct, indirect mean and variance (12) */
    rad_result *err;
    uint64_t *rays;
} ref_irr_ctx;

static void ref_irr_points(void *vctx, size_t begin, size_t end)
{
    const ref_irr_ctx *ic = (const ref_irr_ctx *)vctx;
    const ref_ctx *c = ic->c;
    size_t i;
    for (i = begin; i < end; ++i) {
        double n[3], p[3], tx[3], ty[3], len, s1[6] = {0, 0, 0, 0, 0, 0}, s2[6] = {0, 0, 0, 0, 0, 0};
        float xo[3];
        uint32_t s;
        uint64_t rays = 0, verts = 0;
        rad_result r = RAD_OK;
        int k;
        for (k = 0; k < 3; ++k) n[k] = ic->nrm[3 * i + (size_t)k];
        len = sqrt(dot3d(n, n));
        for (k = 0; k < 3; ++k) {
            n[k] /= len;
            p[k] = ic->pos[3 * i + (size_t)k];
            xo[k] = (float)(p[k] + c->eps * n[k]);
        }
        if (fabs(n[0]) > 0.5) { tx[0] = n[1]; tx[1] = -n[0]; tx[2] = 0.0; }
        else { tx[0] = 0.0; tx[1] = n[2]; tx[2] = -n[1]; }
        len = sqrt(dot3d(tx, tx));
        for (k = 0; k < 3; ++k) tx[k] /= len;
        ty[0] = n[1] * tx[2] - n[2] * tx[1];
        ty[1] = n[2] * tx[0] - n[0] * tx[2];
        ty[2] = n[0] * tx[1] - n[1] * tx[0];
        for (s = 0; s < ic->samples && !r; ++s) {
            ref_rng rng;
            double Ed[3] = {0, 0, 0}, L[3], u1, u2, rr, phi, lz, e[6];
            float dir[3];
            rad_hit h;
            ref_rng_init(&rng, c->d->seed ^ 0x5bd1e995ULL, (uint64_t)i, s);
            /* direct: next-event estimation at the point, plus emitters hit by the cosine ray (MIS) */
            if (c->nlights || c->nemit) {
                r = ref_nee(c, &rng, p, n, xo, Ed, &rays);
                if (r) break;
            }
            u1 = ref_u01(&rng);
            u2 = ref_u01(&rng);
            rr = sqrt(u1);
            phi = 2.0 * REF_PI * u2;
            lz = sqrt(1.0 - u1);
            for (k = 0; k < 3; ++k) dir[k] = (float)(rr * cos(phi) * tx[k] + rr * sin(phi) * ty[k] + lz * n[k]);
            r = ref_cast(c, xo, dir, REF_INF_T, &h);
            rays++;
            if (r) break;
            if (h.triangle != UINT32_MAX && h.triangle < c->ntris && c->nemit && lz > 0.0) {
                const ref_tri *T = &c->tris[h.triangle];
                double dd[3] = {dir[0], dir[1], dir[2]}, nn[3] = {T->n[0], T->n[1], T->n[2]}, dn = dot3d(dd, nn);
                if (dn < 0.0 && T->emit_pdf > 0.0) {
                    double hp[3], rel[3], d2, cosy = -dn / sqrt(dot3d(dd, dd)), w;
                    for (k = 0; k < 3; ++k) {
                        hp[k] = T->v[k] + h.u * ((double)T->v[3 + k] - T->v[k]) + h.v * ((double)T->v[6 + k] - T->v[k]);
                        rel[k] = hp[k] - p[k];
                    }
                    d2 = dot3d(rel, rel);
                    w = cosy > 0.0 ? ref_mis(lz / REF_PI, T->emit_pdf * d2 / cosy) : 0.0;
                    /* cosine sampling: E = pi * L */
                    for (k = 0; k < 3; ++k) Ed[k] += REF_PI * T->emission[k] * w;
                }
            }
            /* indirect: the radiance of the path along the same ray, reflected once or more */
            r = ref_path(c, &rng, xo, dir, L, &rays, &verts);
            if (r) break;
            for (k = 0; k < 3; ++k) {
                e[k] = Ed[k];
                e[3 + k] = REF_PI * L[k];
            }
            for (k = 0; k < 6; ++k) {
                s1[k] += e[k];
                s2[k] += e[k] * e[k];
            }
        }
        ic->err[i] = r;
        ic->rays[i] = rays;
        for (k = 0; k < 6; ++k) {
            double m = s1[k] / ic->samples, v = ic->samples > 1 ? (s2[k] - ic->samples * m * m) / (ic->samples - 1.0) / ic->samples : 0.0;
            ic->sum[12 * i + (size_t)k] = m;
            ic->sum[12 * i + 6 + (size_t)k] = v > 0.0 ? v : 0.0;
        }
    }
}

rad_result rad_reference_irradiance(const rad_reference_desc *d, size_t count, const float *positions, const float *normals,
                                    uint32_t samples, float *direct, float *indirect, float *direct_var, float *indirect_var,
                                    uint64_t *rays_out)
{
    ref_ctx c;
    ref_irr_ctx ic;
    ref_tri *tris = NULL;
    uint32_t *emit = NULL;
    double *cdf = NULL;
    rad_result r;
    size_t i;
    int k;
    if (rays_out) *rays_out = 0;
    if (!d || !d->scene || (count && (!positions || !normals || !direct || !indirect)) || samples < 1 ||
        samples > (1u << 30))
        return RAD_ERROR_INVALID_ARGUMENT;
    for (i = 0; i < 3 * count; ++i)
        if (!isfinite(positions[i]) || !isfinite(normals[i])) return RAD_ERROR_NONFINITE;
    for (i = 0; i < count; ++i) {
        const float *nn = normals + 3 * i;
        if (!((double)nn[0] * nn[0] + (double)nn[1] * nn[1] + (double)nn[2] * nn[2] > 0.0)) return RAD_ERROR_INVALID_ARGUMENT;
    }
    memset(&c, 0, sizeof c);
    memset(&ic, 0, sizeof ic);
    r = ref_prepare(d, &c, &tris, &emit, &cdf);
    if (r) goto done;
    c.min_b = 1u; /* the path from the point's ray: emission seen straight is the direct part */
    c.max_b = REF_HARD_BOUNCES;
    if (d->max_bounces && d->max_bounces < c.max_b) c.max_b = d->max_bounces;
    ic.c = &c;
    ic.count = count;
    ic.samples = samples;
    ic.pos = positions;
    ic.nrm = normals;
    ic.sum = (double *)calloc(count ? 12 * count : 1, sizeof *ic.sum);
    ic.err = (rad_result *)calloc(count ? count : 1, sizeof *ic.err);
    ic.rays = (uint64_t *)calloc(count ? count : 1, sizeof *ic.rays);
    if (!ic.sum || !ic.err || !ic.rays) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    if (d->parallel_for) d->parallel_for(ref_irr_points, &ic, count, d->parallel_user);
    else ref_irr_points(&ic, 0, count);
    for (i = 0; i < count && !r; ++i) r = ic.err[i];
    for (i = 0; !r && i < count; ++i) {
        for (k = 0; k < 3; ++k) {
            direct[3 * i + (size_t)k] = (float)ic.sum[12 * i + (size_t)k];
            indirect[3 * i + (size_t)k] = (float)ic.sum[12 * i + 3 + (size_t)k];
            if (direct_var) direct_var[3 * i + (size_t)k] = (float)ic.sum[12 * i + 6 + (size_t)k];
            if (indirect_var) indirect_var[3 * i + (size_t)k] = (float)ic.sum[12 * i + 9 + (size_t)k];
        }
        if (rays_out) *rays_out += ic.rays[i];
    }
done:
    free(ic.sum);
    free(ic.err);
    free(ic.rays);
    free(tris);
    free(emit);
    free(cdf);
    return r;
}
