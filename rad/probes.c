/* probes.c - probe sets (rad_probes in rad.h): irradiance in free space for dynamic objects by a
 * precomputed output transfer. Creation traces each probe's rays once; every hit's reflected
 * radiance albedo/pi * gather(v) is linear in the patch values v (rad__patches_gather_weights),
 * so the probe's SH (or ambient-cube) coefficients are a sparse product T v per frame. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__PROBE_TEST_RAYS 64u
#define RAD__PROBE_BACK_MAX 0.25   /* share of back-face hits above which a point is inside */
#define RAD__PROBE_MISS_MAX 0.5    /* share of escaping rays above which a point is outside */
#define RAD__PROBE_NEAR_MIN 0.01   /* spacings: closer to a surface is "on" it */
#define RAD__PROBE_FAR_MAX 3.0     /* spacings: farther from every surface is not needed */
#define RAD__PROBE_MAX_DEFAULT 4096u
#define RAD__PROBE_NEAREST 8

struct rad_probes {
    const rad_bake *bake;
    uint32_t basis, K, n;       /* n patches */
    size_t count;
    float spacing;              /* grid spacing, or 0 for caller positions */
    float scale;                /* interpolation length: spacing or mean nearest-probe distance */
    float *pos;                 /* 3 per probe */
    size_t *row;                /* count + 1 */
    uint32_t *idx;              /* nnz */
    float *w;                   /* nnz * 3K: [nz][k][channel] */
};

uint32_t rad_probe_basis_size(uint32_t basis)
{
    return basis == RAD_PROBE_SH2 ? 9u : basis == RAD_PROBE_SH1 ? 4u : basis == RAD_PROBE_CUBE ? 6u : 0u;
}

/* Real SH up to l = 2 at unit direction d (rad.h's order). */
static void rad__probe_sh9(const double d[3], double y[9])
{
    double x = d[0], yy = d[1], z = d[2];
    y[0] = 0.282094791773878;
    y[1] = 0.488602511902920 * yy;
    y[2] = 0.488602511902920 * z;
    y[3] = 0.488602511902920 * x;
    y[4] = 1.092548430592079 * x * yy;
    y[5] = 1.092548430592079 * yy * z;
    y[6] = 0.315391565252520 * (3.0 * z * z - 1.0);
    y[7] = 1.092548430592079 * x * z;
    y[8] = 0.546274215296040 * (x * x - yy * yy);
}

rad_result rad_probe_irradiance(uint32_t basis, const float *coeffs, const float normal[3], float irradiance[3])
{
    double n[3], len, e[3] = {0.0, 0.0, 0.0};
    uint32_t K = rad_probe_basis_size(basis), k;
    int c;
    if (!K || !coeffs || !normal || !irradiance) return RAD_ERROR_INVALID_ARGUMENT;
    for (c = 0; c < 3; ++c) n[c] = normal[c];
    len = sqrt(RAD__DOT(n, n));
    if (!(len > 0.0) || !rad__isfinite(len)) return RAD_ERROR_INVALID_ARGUMENT;
    for (c = 0; c < 3; ++c) n[c] /= len;
    if (basis == RAD_PROBE_CUBE) {
        int a;
        for (a = 0; a < 3; ++a) {
            uint32_t d = (uint32_t)(2 * a + (n[a] < 0.0 ? 1 : 0));
            for (c = 0; c < 3; ++c) e[c] += n[a] * n[a] * coeffs[3 * d + (uint32_t)c];
        }
    } else {
        /* Ramamoorthi & Hanrahan: the clamped cosine's zonal factors per band */
        static const double A[9] = {RAD__PI, 2.0 * RAD__PI / 3.0, 2.0 * RAD__PI / 3.0, 2.0 * RAD__PI / 3.0,
                                    RAD__PI / 4.0, RAD__PI / 4.0, RAD__PI / 4.0, RAD__PI / 4.0, RAD__PI / 4.0};
        double y[9];
        rad__probe_sh9(n, y);
        for (k = 0; k < K; ++k)
            for (c = 0; c < 3; ++c) e[c] += A[k] * y[k] * coeffs[3 * k + (uint32_t)c];
    }
    /* truncated SH can ring below zero opposite a bright source; irradiance cannot */
    for (c = 0; c < 3; ++c) irradiance[c] = e[c] > 0.0 ? (float)e[c] : 0.0f;
    return RAD_OK;
}

/* Direction `id` of side x side stratified uniform directions over the sphere: equal-area strata
 * in (z, phi), z at the strata centres (a midpoint rule: sums of z and z^2 are exact, so a
 * constant radiance leaves no l = 1 or 2 residue; shifting z instead leaves up to 1/side), phi
 * shifted by the rotation (periodic: no bias), then the whole pattern turned to a frame whose
 * pole is drawn from rot, so probes do not share one pattern. */
static void rad__probe_sphere_dir(uint32_t id, uint32_t side, uint32_t rot, float dir[3])
{
    uint32_t r2 = rad__hash32(rot ^ 0x68e31da4u);
    double rv = (rot >> 16) / 65536.0, pz = 1.0 - 2.0 * ((r2 & 0xffffu) / 65536.0), pphi = 2.0 * RAD__PI * (r2 >> 16) / 65536.0;
    double u = ((id % side) + 0.5) / side, v = ((id / side) % side + 0.5) / side + rv, z, r, phi, pole[3], t[3], s[3], pr;
    int k;
    if (v >= 1.0) v -= 1.0;
    z = 1.0 - 2.0 * u;
    r = sqrt(1.0 - z * z > 0.0 ? 1.0 - z * z : 0.0);
    phi = 2.0 * RAD__PI * v;
    pr = sqrt(1.0 - pz * pz > 0.0 ? 1.0 - pz * pz : 0.0);
    pole[0] = pr * cos(pphi);
    pole[1] = pr * sin(pphi);
    pole[2] = pz;
    rad__frame(pole, t, s);
    for (k = 0; k < 3; ++k) dir[k] = (float)(r * cos(phi) * t[k] + r * sin(phi) * s[k] + z * pole[k]);
}

static float rad__probe_default_spacing(const rad_scene *sc)
{
    float m = 0.0f;
    int k;
    for (k = 0; k < 3; ++k)
        if (sc->bmax[k] - sc->bmin[k] > m) m = sc->bmax[k] - sc->bmin[k];
    return m > 0.0f ? m / 8.0f : 1.0f;
}

/* The placement test of one point (rad.h: RAD_PROBE_*). */
static uint8_t rad__probe_classify(const rad_scene *sc, const float x[3], double spacing, int far_test, uint32_t salt)
{
    uint32_t r, back = 0, miss = 0, side = 8, rot = rad__hash32(salt * 0x9e3779b9u + 0x7f4a7c15u);
    double mind = HUGE_VAL;
    int k;
    for (k = 0; k < 3; ++k)
        if (!rad__isfinite(x[k]) || !(x[k] >= sc->bmin[k] && x[k] <= sc->bmax[k])) return RAD_PROBE_OUT_OF_BOUNDS;
    for (r = 0; r < RAD__PROBE_TEST_RAYS; ++r) {
        float dir[3], t, u, v;
        uint32_t tri;
        rad__probe_sphere_dir(r, side, rot, dir);
        if (rad__bvh_intersect(sc->bvh, x, dir, 0.0f, 3.4e38f, &t, &tri, &u, &v)) {
            const float *tn = sc->tri_normals + 3 * (size_t)tri;
            if (RAD__DOT(tn, dir) > 0.0f) back++;
            if (t < mind) mind = t;
        } else {
            miss++;
        }
    }
    if (back > RAD__PROBE_BACK_MAX * RAD__PROBE_TEST_RAYS) return RAD_PROBE_INSIDE;
    if (miss > RAD__PROBE_MISS_MAX * RAD__PROBE_TEST_RAYS) return RAD_PROBE_OUTSIDE;
    if (mind < RAD__PROBE_NEAR_MIN * spacing) return RAD_PROBE_ON_SURFACE;
    if (far_test && !(mind <= RAD__PROBE_FAR_MAX * spacing)) return RAD_PROBE_FAR;
    return RAD_PROBE_FREE;
}

typedef struct rad__probe_test_ctx {
    const rad_scene *sc;
    const float *pos;
    double spacing;
    int far_test;
    uint8_t *status;
} rad__probe_test_ctx;

static void rad__probe_test_task(void *vctx, size_t begin, size_t end)
{
    const rad__probe_test_ctx *c = (const rad__probe_test_ctx *)vctx;
    size_t i;
    for (i = begin; i < end; ++i) c->status[i] = rad__probe_classify(c->sc, c->pos + 3 * i, c->spacing, c->far_test, (uint32_t)i);
}

rad_result rad_bake_probe_test(const rad_bake *bake, size_t count, const float *positions, float spacing, int far_test,
                               uint8_t *status)
{
    rad__probe_test_ctx c;
    if (!bake || (count && (!positions || !status)) || !(spacing >= 0.0f) || !rad__isfinite(spacing))
        return RAD_ERROR_INVALID_ARGUMENT;
    c.sc = bake->scene;
    c.pos = positions;
    c.spacing = spacing > 0.0f ? spacing : rad__probe_default_spacing(bake->scene);
    c.far_test = far_test;
    c.status = status;
    rad__parallel_for(&bake->hooks, rad__probe_test_task, &c, count);
    return RAD_OK;
}

/* ------------------------------------------------------------ the transfer */
typedef struct rad__probe_build {
    const rad_bake *b;
    const rad_probes *pr;
    uint32_t rays, seed;
    const float *albedo, *reference;
    double eps;
    /* per probe results, joined afterwards */
    uint32_t **idx;
    float **w;
    size_t *nnz;
    int failed;
} rad__probe_build;

/* Adds one hit's weights (scale * albedo per channel * the gather's weights) for coefficient
 * weights basis[k] (K of them) into the probe's compact accumulator. */
static int rad__probe_add(const rad__probe_build *c, const float hp[3], const float hn[3], uint32_t tri,
                          const double *basis, uint32_t K, double scale, int32_t *slot, uint32_t *touched,
                          size_t *ntouched, double *acc)
{
    uint32_t idx[RAD__GATHER_MAX_TERMS], k;
    float w[3 * RAD__GATHER_MAX_TERMS];
    const rad_scene *sc = c->b->scene;
    uint32_t mat = sc->tri_material[tri];
    const float *a = c->albedo ? c->albedo + 3 * (size_t)mat : sc->materials[mat].albedo;
    size_t nt = rad__patches_gather_weights(&c->b->patches, hp, hn, c->reference, idx, w), t;
    int ch;
    for (t = 0; t < nt; ++t) {
        uint32_t j = idx[t];
        double *dst;
        if (slot[j] < 0) {
            slot[j] = (int32_t)*ntouched;
            touched[(*ntouched)++] = j;
        }
        dst = acc + (size_t)slot[j] * 3 * K;
        for (k = 0; k < K; ++k)
            for (ch = 0; ch < 3; ++ch) dst[3 * k + (uint32_t)ch] += scale * basis[k] * a[ch] * w[3 * t + (size_t)ch];
    }
    return 0;
}

static void rad__probe_build_task(void *vctx, size_t begin, size_t end)
{
    rad__probe_build *c = (rad__probe_build *)vctx;
    const rad_hooks *hk = &c->b->hooks;
    const rad_scene *sc = c->b->scene;
    uint32_t n = c->b->patches.n, K = c->pr->K, k;
    int32_t *slot = (int32_t *)rad__alloc(hk, (size_t)n * sizeof *slot);
    uint32_t *touched = (uint32_t *)rad__alloc(hk, (size_t)n * sizeof *touched);
    double *acc = (double *)rad__calloc(hk, (size_t)n * 3 * K, sizeof *acc);
    size_t i, t;
    if (!slot || !touched || !acc) {
        c->failed = 1;
        goto done;
    }
    memset(slot, 0xFF, (size_t)n * sizeof *slot);
    for (i = begin; i < end; ++i) {
        const float *x = c->pr->pos + 3 * i;
        size_t ntouched = 0;
        uint32_t r;
        float dir[3], hp[3], hn[3];
        uint32_t tri;
        if (c->pr->basis == RAD_PROBE_CUBE) {
            /* rad_bake_final_gather's rays for the points (x, axis) at indices 6i + k */
            static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
            for (k = 0; k < 6; ++k) {
                double e1[6] = {0, 0, 0, 0, 0, 0};
                rad__fg_rays fr;
                e1[k] = 1.0;
                rad__fg_rays_init(&fr, c->seed, 6 * i + k, c->rays, x, axes[k], c->eps);
                for (r = 0; r < c->rays; ++r) {
                    rad__fg_ray(&fr, r, dir);
                    if (rad__fg_hit(sc, fr.org, dir, &tri, hp, hn))
                        rad__probe_add(c, hp, hn, tri, e1, K, 1.0 / c->rays, slot, touched, &ntouched, acc);
                }
            }
        } else {
            uint32_t side = 1, rot = rad__hash32(c->seed * 0x9e3779b9u ^ rad__hash32((uint32_t)i * 0x85ebca6bu + 0x165667b1u));
            while (side * side < c->rays) side++;
            for (r = 0; r < c->rays; ++r) {
                double y[9], d[3];
                rad__probe_sphere_dir(r, side, rot, dir);
                if (!rad__fg_hit(sc, x, dir, &tri, hp, hn)) continue;
                d[0] = dir[0], d[1] = dir[1], d[2] = dir[2];
                rad__probe_sh9(d, y);
                /* L_k = 4 pi / R sum_r Y_k(w_r) albedo/pi E_hit */
                rad__probe_add(c, hp, hn, tri, y, K, 4.0 / c->rays, slot, touched, &ntouched, acc);
            }
        }
        c->nnz[i] = ntouched;
        c->idx[i] = (uint32_t *)rad__alloc(hk, (ntouched ? ntouched : 1) * sizeof(uint32_t));
        c->w[i] = (float *)rad__alloc(hk, (ntouched ? ntouched : 1) * 3 * K * sizeof(float));
        if (!c->idx[i] || !c->w[i]) c->failed = 1;
        for (t = 0; t < ntouched; ++t) {
            uint32_t j = touched[t];
            double *src = acc + t * 3 * K;
            if (c->idx[i] && c->w[i]) {
                c->idx[i][t] = j;
                for (k = 0; k < 3 * K; ++k) c->w[i][t * 3 * K + k] = (float)src[k];
            }
            memset(src, 0, 3 * K * sizeof *src);
            slot[j] = -1;
        }
    }
done:
    rad__free(hk, slot);
    rad__free(hk, touched);
    rad__free(hk, acc);
}

void rad_probes_destroy(rad_probes *p)
{
    const rad_hooks *hk;
    if (!p) return;
    hk = &p->bake->hooks;
    rad__free(hk, p->pos);
    rad__free(hk, p->row);
    rad__free(hk, p->idx);
    rad__free(hk, p->w);
    rad__free(hk, p);
}

/* Automatic placement: grid centres that pass the test (far test on). */
static rad_result rad__probe_place(const rad_bake *b, const rad_probes_desc *d, float **out_pos, size_t *out_count,
                                   float *out_spacing)
{
    const rad_scene *sc = b->scene;
    const rad_hooks *hk = &b->hooks;
    uint32_t maxp = d->max_probes ? d->max_probes : RAD__PROBE_MAX_DEFAULT;
    double s = d->spacing > 0.0f ? d->spacing : rad__probe_default_spacing(sc);
    for (;;) {
        size_t dims[3], total = 1, i, kept = 0;
        float *pos;
        uint8_t *st;
        int k;
        rad_result r;
        for (k = 0; k < 3; ++k) {
            double ext = (double)sc->bmax[k] - sc->bmin[k];
            double nd = floor(ext / s + 0.5); /* round: 1 / 0.1f is 9.99 */
            dims[k] = nd < 1.0 ? 1u : nd > 4096.0 ? 4096u : (size_t)nd;
            total *= dims[k];
        }
        if (total > (size_t)16 * maxp || total > ((size_t)1 << 26)) {
            if (d->spacing > 0.0f) return RAD_ERROR_LIMIT;
            s *= 1.25;
            continue;
        }
        pos = (float *)rad__calloc(hk, total * 3, sizeof *pos);
        st = (uint8_t *)rad__calloc(hk, total, 1);
        if (!pos || !st) {
            rad__free(hk, pos);
            rad__free(hk, st);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        /* the grid's cells centred in the bounds: the margin to the walls is half a cell or more */
        for (i = 0; i < total; ++i) {
            size_t q[3];
            q[0] = i % dims[0];
            q[1] = (i / dims[0]) % dims[1];
            q[2] = i / (dims[0] * dims[1]);
            for (k = 0; k < 3; ++k) {
                double ext = (double)sc->bmax[k] - sc->bmin[k];
                double start = sc->bmin[k] + 0.5 * (ext - (double)(dims[k] - 1) * s);
                pos[3 * i + (size_t)k] = (float)(dims[k] == 1 ? sc->bmin[k] + 0.5 * ext : start + (double)q[k] * s);
            }
        }
        r = rad_bake_probe_test(b, total, pos, (float)s, 1, st);
        for (i = 0; r == RAD_OK && i < total; ++i)
            if (st[i] == RAD_PROBE_FREE) {
                memmove(pos + 3 * kept, pos + 3 * i, 3 * sizeof *pos);
                kept++;
            }
        rad__free(hk, st);
        if (r) {
            rad__free(hk, pos);
            return r;
        }
        if (kept > maxp) {
            rad__free(hk, pos);
            if (d->spacing > 0.0f) return RAD_ERROR_LIMIT;
            s *= 1.25;
            continue;
        }
        if (!kept) {
            rad__free(hk, pos);
            return RAD_ERROR_EMPTY_SCENE;
        }
        *out_pos = pos;
        *out_count = kept;
        *out_spacing = (float)s;
        return RAD_OK;
    }
}

rad_result rad_probes_create(const rad_probes_desc *d, rad_probes **out)
{
    rad_probes *p;
    const rad_bake *b;
    const rad_hooks *hk;
    rad__probe_build c;
    size_t i, nnz = 0;
    rad_result r = RAD_OK;
    if (out) *out = NULL;
    if (!d || !out || !d->bake || (d->positions == NULL && d->count != 0) || (d->positions && d->count == 0) ||
        !rad_probe_basis_size(d->basis) || d->rays > 1048576u || !(d->spacing >= 0.0f) || !rad__isfinite(d->spacing))
        return RAD_ERROR_INVALID_ARGUMENT;
    b = d->bake;
    hk = &b->hooks;
    if (d->reference)
        for (i = 0; i < 3 * (size_t)b->patches.n; ++i)
            if (!rad__isfinite(d->reference[i])) return RAD_ERROR_NONFINITE;
    p = (rad_probes *)rad__calloc(hk, 1, sizeof *p);
    if (!p) return RAD_ERROR_OUT_OF_MEMORY;
    p->bake = b;
    p->basis = d->basis;
    p->K = rad_probe_basis_size(d->basis);
    p->n = b->patches.n;
    if (d->positions) {
        uint8_t *st = (uint8_t *)rad__alloc(hk, d->count);
        for (i = 0; i < 3 * d->count; ++i)
            if (!rad__isfinite(d->positions[i])) {
                rad__free(hk, st);
                rad_probes_destroy(p);
                return RAD_ERROR_NONFINITE;
            }
        p->pos = (float *)rad__alloc(hk, 3 * d->count * sizeof *p->pos);
        if (!st || !p->pos) r = RAD_ERROR_OUT_OF_MEMORY;
        if (!r) r = rad_bake_probe_test(b, d->count, d->positions, d->spacing, 0, st);
        for (i = 0; !r && i < d->count; ++i)
            if (st[i] != RAD_PROBE_FREE) {
                static const char *why[6] = {"free", "outside the scene bounds", "inside a wall or solid",
                                             "outside the scene", "on a surface", "far from every surface"};
                rad__log(hk, RAD_LOG_ERROR, "probe %zu (%g, %g, %g): %s", i, d->positions[3 * i], d->positions[3 * i + 1],
                         d->positions[3 * i + 2], why[st[i] < 6 ? st[i] : 0]);
                r = RAD_ERROR_INVALID_ARGUMENT;
            }
        rad__free(hk, st);
        if (r) {
            rad_probes_destroy(p);
            return r;
        }
        memcpy(p->pos, d->positions, 3 * d->count * sizeof *p->pos);
        p->count = d->count;
    } else {
        r = rad__probe_place(b, d, &p->pos, &p->count, &p->spacing);
        if (r) {
            rad_probes_destroy(p);
            return r;
        }
    }
    /* interpolation length: the spacing, or the mean nearest-neighbour distance */
    if (p->spacing > 0.0f) {
        p->scale = p->spacing;
    } else {
        double sum = 0.0;
        size_t j, m = 0;
        for (i = 0; i < p->count; ++i) {
            double best = HUGE_VAL;
            for (j = 0; j < p->count; ++j) {
                double e[3], dd;
                if (j == i) continue;
                e[0] = (double)p->pos[3 * j] - p->pos[3 * i];
                e[1] = (double)p->pos[3 * j + 1] - p->pos[3 * i + 1];
                e[2] = (double)p->pos[3 * j + 2] - p->pos[3 * i + 2];
                dd = RAD__DOT(e, e);
                if (dd < best) best = dd;
            }
            if (best < HUGE_VAL) {
                sum += sqrt(best);
                m++;
            }
        }
        p->scale = m && sum > 0.0 ? (float)(sum / m) : rad__probe_default_spacing(b->scene);
    }
    memset(&c, 0, sizeof c);
    c.b = b;
    c.pr = p;
    c.rays = d->rays ? d->rays : 4096u;
    c.seed = d->seed;
    c.albedo = d->albedo;
    c.reference = d->reference;
    c.eps = rad__fg_eps(b->scene);
    c.idx = (uint32_t **)rad__calloc(hk, p->count, sizeof *c.idx);
    c.w = (float **)rad__calloc(hk, p->count, sizeof *c.w);
    c.nnz = (size_t *)rad__calloc(hk, p->count, sizeof *c.nnz);
    p->row = (size_t *)rad__calloc(hk, p->count + 1, sizeof *p->row);
    if (!c.idx || !c.w || !c.nnz || !p->row) r = RAD_ERROR_OUT_OF_MEMORY;
    if (!r) {
        rad__parallel_for(hk, rad__probe_build_task, &c, p->count);
        if (c.failed) r = RAD_ERROR_OUT_OF_MEMORY;
    }
    if (!r) {
        for (i = 0; i < p->count; ++i) {
            p->row[i] = nnz;
            nnz += c.nnz[i];
        }
        p->row[p->count] = nnz;
        p->idx = (uint32_t *)rad__alloc(hk, (nnz ? nnz : 1) * sizeof *p->idx);
        p->w = (float *)rad__calloc(hk, (nnz ? nnz : 1) * 3, p->K * sizeof *p->w);
        if (!p->idx || !p->w) r = RAD_ERROR_OUT_OF_MEMORY;
        for (i = 0; !r && i < p->count; ++i) {
            memcpy(p->idx + p->row[i], c.idx[i], c.nnz[i] * sizeof *p->idx);
            memcpy(p->w + p->row[i] * 3 * p->K, c.w[i], c.nnz[i] * 3 * p->K * sizeof *p->w);
        }
    }
    for (i = 0; c.idx && c.w && i < p->count; ++i) {
        rad__free(hk, c.idx[i]);
        rad__free(hk, c.w[i]);
    }
    rad__free(hk, c.idx);
    rad__free(hk, c.w);
    rad__free(hk, c.nnz);
    if (r) {
        rad_probes_destroy(p);
        return r;
    }
    *out = p;
    return RAD_OK;
}

size_t rad_probes_count(const rad_probes *p) { return p ? p->count : 0; }
uint32_t rad_probes_basis(const rad_probes *p) { return p ? p->basis : 0; }
float rad_probes_spacing(const rad_probes *p) { return p ? p->spacing : 0.0f; }
size_t rad_probes_nonzeros(const rad_probes *p) { return p ? p->row[p->count] : 0; }

size_t rad_probes_bytes(const rad_probes *p)
{
    if (!p) return 0;
    return sizeof *p + p->count * (3 * sizeof(float) + sizeof(size_t)) + sizeof(size_t) +
           p->row[p->count] * (sizeof(uint32_t) + 3 * (size_t)p->K * sizeof(float));
}

rad_result rad_probes_get_positions(const rad_probes *p, float *positions, size_t count)
{
    if (!p || !positions) return RAD_ERROR_INVALID_ARGUMENT;
    if (count != 3 * p->count) return RAD_ERROR_SIZE_MISMATCH;
    memcpy(positions, p->pos, count * sizeof *positions);
    return RAD_OK;
}

typedef struct rad__probe_update_ctx {
    const rad_probes *p;
    const float *v;
    float *out;
} rad__probe_update_ctx;

static void rad__probe_update_task(void *vctx, size_t begin, size_t end)
{
    const rad__probe_update_ctx *c = (const rad__probe_update_ctx *)vctx;
    const rad_probes *p = c->p;
    uint32_t K3 = 3 * p->K, k;
    size_t i, z;
    for (i = begin; i < end; ++i) {
        float acc[27];
        memset(acc, 0, sizeof acc);
        for (z = p->row[i]; z < p->row[i + 1]; ++z) {
            const float *v = c->v + 3 * (size_t)p->idx[z], *w = p->w + z * K3;
            for (k = 0; k < K3; k += 3) {
                acc[k] += w[k] * v[0];
                acc[k + 1] += w[k + 1] * v[1];
                acc[k + 2] += w[k + 2] * v[2];
            }
        }
        memcpy(c->out + i * K3, acc, K3 * sizeof *acc);
    }
}

rad_result rad_probes_update(const rad_probes *p, const float *patch_values, size_t patch_values_count, float *coeffs,
                             size_t coeffs_count)
{
    rad__probe_update_ctx c;
    size_t i;
    if (!p || !patch_values || !coeffs) return RAD_ERROR_INVALID_ARGUMENT;
    if (patch_values_count != 3 * (size_t)p->n || coeffs_count != p->count * 3 * p->K) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; i < patch_values_count; ++i)
        if (!rad__isfinite(patch_values[i])) return RAD_ERROR_NONFINITE;
    c.p = p;
    c.v = patch_values;
    c.out = coeffs;
    rad__parallel_for(&p->bake->hooks, rad__probe_update_task, &c, p->count);
    return RAD_OK;
}

typedef struct rad__probe_interp_ctx {
    const rad_probes *p;
    const float *coeffs, *pos, *nrm;
    float *out;
    double lift;
} rad__probe_interp_ctx;

static void rad__probe_interp_task(void *vctx, size_t begin, size_t end)
{
    const rad__probe_interp_ctx *c = (const rad__probe_interp_ctx *)vctx;
    const rad_probes *p = c->p;
    const rad_scene *sc = p->bake->scene;
    double s2 = 0.0625 * (double)p->scale * p->scale;
    size_t i, j;
    for (i = begin; i < end; ++i) {
        size_t best[RAD__PROBE_NEAREST];
        double bd[RAD__PROBE_NEAREST], n[3], len, acc[3] = {0, 0, 0}, wsum = 0.0;
        float org[3], e[3];
        int nb = 0, q, k;
        for (k = 0; k < 3; ++k) n[k] = c->nrm[3 * i + (size_t)k];
        len = sqrt(RAD__DOT(n, n));
        for (k = 0; k < 3; ++k) org[k] = (float)(c->pos[3 * i + (size_t)k] + c->lift * n[k] / len);
        /* the 8 nearest probes, by insertion */
        for (j = 0; j < p->count; ++j) {
            double dv[3], dd;
            for (k = 0; k < 3; ++k) dv[k] = (double)p->pos[3 * j + (size_t)k] - org[k];
            dd = RAD__DOT(dv, dv);
            if (nb == RAD__PROBE_NEAREST && dd >= bd[nb - 1]) continue;
            q = nb < RAD__PROBE_NEAREST ? nb++ : nb - 1;
            while (q > 0 && bd[q - 1] > dd) {
                bd[q] = bd[q - 1];
                best[q] = best[q - 1];
                q--;
            }
            bd[q] = dd;
            best[q] = j;
        }
        for (q = 0; q < nb; ++q) {
            float dir[3];
            const float *x = p->pos + 3 * best[q];
            double w;
            for (k = 0; k < 3; ++k) dir[k] = x[k] - org[k];
            /* a probe behind a wall does not light the point */
            if (rad__bvh_occluded(sc->bvh, org, dir, 0.0f, 1.0f)) continue;
            w = 1.0 / (bd[q] + s2);
            rad_probe_irradiance(p->basis, c->coeffs + best[q] * 3 * p->K, c->nrm + 3 * i, e);
            for (k = 0; k < 3; ++k) acc[k] += w * e[k];
            wsum += w;
        }
        if (wsum > 0.0) {
            for (k = 0; k < 3; ++k) c->out[3 * i + (size_t)k] = (float)(acc[k] / wsum);
        } else if (nb) {
            /* every near probe hidden (a point in a closet between probes): the nearest one */
            rad_probe_irradiance(p->basis, c->coeffs + best[0] * 3 * p->K, c->nrm + 3 * i, c->out + 3 * i);
        } else {
            c->out[3 * i] = c->out[3 * i + 1] = c->out[3 * i + 2] = 0.0f;
        }
    }
}

rad_result rad_probes_interpolate(const rad_probes *p, const float *coeffs, size_t coeffs_count, size_t count,
                                  const float *positions, const float *normals, float *irradiance)
{
    rad__probe_interp_ctx c;
    size_t i;
    if (!p || !coeffs || (count && (!positions || !normals || !irradiance))) return RAD_ERROR_INVALID_ARGUMENT;
    if (coeffs_count != p->count * 3 * p->K) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; i < 3 * count; ++i)
        if (!rad__isfinite(positions[i]) || !rad__isfinite(normals[i])) return RAD_ERROR_NONFINITE;
    for (i = 0; i < count; ++i) {
        const float *nn = normals + 3 * i;
        if (!((double)nn[0] * nn[0] + (double)nn[1] * nn[1] + (double)nn[2] * nn[2] > 0.0)) return RAD_ERROR_INVALID_ARGUMENT;
    }
    c.p = p;
    c.coeffs = coeffs;
    c.pos = positions;
    c.nrm = normals;
    c.out = irradiance;
    c.lift = 10.0 * rad__fg_eps(p->bake->scene);
    rad__parallel_for(&p->bake->hooks, rad__probe_interp_task, &c, count);
    return RAD_OK;
}
