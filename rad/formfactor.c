/* formfactor.c - patch-to-patch form factors F (row i gathers from patch j).
 *
 * Each unordered pair {i,j} gets one symmetric coupling K_ij = A_i F_ij, and then
 * F_ij = K/A_i, F_ji = K/A_j, so reciprocity holds by construction. K is estimated by one
 * of three kernels chosen by the centroid distance r and the patch sizes
 * L = max(sqrt(A), sqrt(2) * bounding radius) (L = side length for a square patch):
 *
 *  - NEAR  (r < 3 (L_i + L_j)): the outer integral over i by quadrature, the inner one over
 *    j exact: at every quadrature point x of i, the point-to-polygon form factor (Lambert's
 *    contour integral) to every piece of j, times the visibility fraction of the sample of i
 *    nearest to x (4 rays per sample to samples of j); the same from j's side, and K = the
 *    mean of the two. The quadrature points are a 7-point degree-5 Dunavant rule on each fan
 *    triangle of the patch's pieces (two unit squares sharing an edge: 0.006% error with
 *    14 points, where the 4 x 4 sample midpoints give 0.24%); a patch with more than
 *    FF_QUAD_MAX such points uses its samples instead. Exact in the inner integral, so it
 *    stays accurate for touching and adjacent patches where point kernels blow up.
 *  - MID   (r < 8 (L_i + L_j)): the regularised point-to-disk kernel
 *    a_a a_b cos_a cos_b / (pi r^2 + (a_a + a_b) / 2) summed over up to 4 x 4 sample
 *    clusters (the samples of a patch grouped by quadrant around its centroid).
 *  - FAR   (otherwise): the same kernel once between the patch centroids.
 *  MID and FAR multiply by the fraction of 4 unblocked sample-to-sample rays.
 *
 * Pairs that provably cannot see each other (a conservative bound from bounding radius,
 * thickness and normal spread) are skipped without tracing; that removes coplanar neighbours.
 * Rows whose sum exceeds 1 through discretisation are scaled: K_ij *= min(w_i, w_j) with
 * w = min(1, 1/rowsum), which keeps reciprocity and guarantees every row sum <= 1.
 * Before that, with desc->balance, rows that lose light to blockers inside voxels are raised
 * towards their measured hemisphere closure (rad/balance.c).
 *
 * Parallel structure: rows are processed in blocks; in each block rad__parallel_for runs
 * rows, and row i owns the pairs (i, i+d mod n) for d = 1..n/2, so each F entry has exactly
 * one writer and the work per row is balanced. Each row of a block has its own scratch
 * (segment batch, pending pairs) and its own ray counter. Progress and cancellation are
 * handled on the calling thread between blocks. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define FF_PI 3.14159265358979323846
#define FF_NEAR_K 3.0        /* near if r < FF_NEAR_K (L_i + L_j) */
#define FF_MID_K 8.0         /* cluster kernel if r < FF_MID_K (L_i + L_j) */
#define FF_FAR_RAYS 4u       /* rays per mid/far pair */
#define FF_NEAR_RAYS 4u      /* rays per sample of the patch with more samples */
#define FF_NEAR_SEG_CAP 512u /* most rays for one near pair */
#define FF_SEG_CAP 2048u     /* segments per visibility call */
/* Every pending pair holds >= 4 segments (far: 4, near: 4 per sample), so this suffices. */
#define FF_PEND_CAP (FF_SEG_CAP / 4u)
#define FF_BLOCK_ROWS 64u    /* rows per parallel block (progress granularity) */
#define FF_MAX_CLUSTERS 4
#define FF_QUAD_MAX 64u      /* most Dunavant points per patch before falling back to samples */
/* Most pieces a patch may have for the exact near path. Patches cut from finely meshed
 * models hold hundreds of slivers; there the cluster kernel over samples is about as
 * accurate as the scene's own tessellation and 20x cheaper (Sibenik, 820 patches:
 * 21.6 s -> 1.1 s). */
#define FF_NEAR_MAX_PIECES 64u

/* Dunavant's 7-point rule, exact to degree 5: barycentrics and weights (summing to 1). */
static const double ff_dunavant7[7][4] = {
    {0.333333333333333333, 0.333333333333333333, 0.333333333333333333, 0.225},
    {0.059715871789769820, 0.470142064105115090, 0.470142064105115090, 0.132394152788506181},
    {0.470142064105115090, 0.059715871789769820, 0.470142064105115090, 0.132394152788506181},
    {0.470142064105115090, 0.470142064105115090, 0.059715871789769820, 0.132394152788506181},
    {0.797426985353087322, 0.101286507323456339, 0.101286507323456339, 0.125939180544827153},
    {0.101286507323456339, 0.797426985353087322, 0.101286507323456339, 0.125939180544827153},
    {0.101286507323456339, 0.101286507323456339, 0.797426985353087322, 0.125939180544827153}};

/* ------------------------------------------------------------ point to polygon */

static double ff_maxabs3(const double *v)
{
    double m = fabs(v[0]);
    if (fabs(v[1]) > m) m = fabs(v[1]);
    if (fabs(v[2]) > m) m = fabs(v[2]);
    return m;
}

/* Accumulates one edge (r_a -> r_b, relative to the receiver) of the clipped polygon. */
static double ff_edge(const double ra[3], const double rb[3], const double nx[3])
{
    double c[3], sc, dt;
    /* r_b x r_a: with the polygon's front towards x and CCW winding this points to +nx. */
    c[0] = rb[1] * ra[2] - rb[2] * ra[1];
    c[1] = rb[2] * ra[0] - rb[0] * ra[2];
    c[2] = rb[0] * ra[1] - rb[1] * ra[0];
    sc = sqrt(RAD__DOT(c, c));
    /* A zero cross product means x lies on the edge's line: the edge subtends no solid
     * angle as seen from a point off the polygon's plane, so it contributes nothing. */
    if (!(sc > 0.0)) return 0.0;
    dt = RAD__DOT(ra, rb);
    return atan2(sc, dt) * (RAD__DOT(nx, c) / sc);
}

/* The contour integral with the polygon's unit front normal N known. Vertices are clipped
 * to the receiver's upper half-space on the fly (Sutherland-Hodgman, streamed, so any
 * vertex count works without a buffer). */
static double ff_point_polygon_n(const double x[3], const double nx[3], const double *verts,
                                 int count, const double N[3])
{
    double m = ff_maxabs3(x), tol, d, sum = 0.0;
    double first[3], prev[3], pa[3], ha;
    int k, have = 0, any_above = 0;
    for (k = 0; k < count; ++k) {
        double mv = ff_maxabs3(verts + 3 * k);
        if (mv > m) m = mv;
    }
    /* Inputs come from floats: distances below a few float ulps of the coordinates are
     * noise, so such a point counts as lying on the plane. */
    tol = 1e-6 * m;
    {
        double rel[3];
        rel[0] = x[0] - verts[0];
        rel[1] = x[1] - verts[1];
        rel[2] = x[2] - verts[2];
        d = RAD__DOT(N, rel);
    }
    /* Behind, coplanar or edge-on: no solid angle from the front. */
    if (!(d > tol)) return 0.0;

    {
        const double *v = verts + 3 * (count - 1);
        pa[0] = v[0] - x[0];
        pa[1] = v[1] - x[1];
        pa[2] = v[2] - x[2];
        ha = RAD__DOT(pa, nx);
        if (fabs(ha) <= tol) ha = 0.0;
    }
    for (k = 0; k < count; ++k) {
        const double *v = verts + 3 * k;
        double pb[3], hb, out[2][3];
        int nout = 0, o;
        pb[0] = v[0] - x[0];
        pb[1] = v[1] - x[1];
        pb[2] = v[2] - x[2];
        hb = RAD__DOT(pb, nx);
        if (fabs(hb) <= tol) hb = 0.0;
        if (hb > 0.0) any_above = 1;
        if ((ha > 0.0 && hb < 0.0) || (ha < 0.0 && hb > 0.0)) {
            double t = ha / (ha - hb);
            int c;
            for (c = 0; c < 3; ++c) out[nout][c] = pa[c] + t * (pb[c] - pa[c]);
            /* The crossing lies exactly on the tangent plane. */
            {
                double hc = RAD__DOT(out[nout], nx);
                for (c = 0; c < 3; ++c) out[nout][c] -= hc * nx[c];
            }
            nout++;
        }
        if (hb >= 0.0) {
            memcpy(out[nout], pb, sizeof pb);
            nout++;
        }
        for (o = 0; o < nout; ++o) {
            if (!have) {
                memcpy(first, out[o], sizeof first);
                have = 1;
            } else {
                sum += ff_edge(prev, out[o], nx);
            }
            memcpy(prev, out[o], sizeof prev);
        }
        memcpy(pa, pb, sizeof pa);
        ha = hb;
    }
    if (!any_above || !have) return 0.0;
    sum += ff_edge(prev, first, nx);
    sum /= 2.0 * FF_PI;
    if (!(sum > 0.0)) return 0.0;
    return sum < 1.0 ? sum : 1.0;
}

/* Newell normal (unnormalised, length = 2 * area). */
static void ff_newell(const double *verts, int count, double N[3])
{
    int k;
    N[0] = N[1] = N[2] = 0.0;
    for (k = 0; k < count; ++k) {
        const double *a = verts + 3 * k, *b = verts + 3 * ((k + 1) % count);
        N[0] += (a[1] - b[1]) * (a[2] + b[2]);
        N[1] += (a[2] - b[2]) * (a[0] + b[0]);
        N[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
}

double rad__ff_point_polygon(const double x[3], const double nx[3], const double *verts,
                             int count)
{
    double N[3], un[3], len, ln;
    if (!x || !nx || !verts || count < 3) return 0.0;
    ff_newell(verts, count, N);
    len = sqrt(RAD__DOT(N, N));
    ln = sqrt(RAD__DOT(nx, nx));
    if (!(len > 0.0) || !rad__isfinite(len) || !(ln > 0.0) || !rad__isfinite(ln)) return 0.0;
    N[0] /= len;
    N[1] /= len;
    N[2] /= len;
    un[0] = nx[0] / ln;
    un[1] = nx[1] / ln;
    un[2] = nx[2] / ln;
    return ff_point_polygon_n(x, un, verts, count, N);
}

/* ------------------------------------------------------------ precomputed patch data */

typedef struct ff_cluster {
    double p[3]; /* area-weighted position */
    double v[3]; /* vector area: sum of a_s n_s */
    double a;    /* area */
} ff_cluster;

typedef struct ff_patch {
    double c[3], n[3], A;
    double V[3];  /* vector area of the whole patch */
    double L;     /* size: max(sqrt(A), sqrt(2) R) */
    double R;     /* bounding radius about c (pieces and samples) */
    double tau;   /* max |n.(x - c)|: thickness about the mean plane */
    double mu;    /* max |n_s - n| over sample and piece normals */
    double tol;   /* float-noise scale of this patch's coordinates */
    uint32_t s0, ns, step;  /* samples [s0, s0+ns) in the unified arrays; coprime stride */
    uint32_t g0, ng;        /* near-field quadrature points [g0, g0+ng) */
    int dunavant;           /* the points are Dunavant's on the pieces, not the samples */
    uint32_t q0, nq;        /* pieces */
    uint32_t nqv;           /* usable pieces (>= 3 vertices, non-zero area) */
    uint32_t ncl;
    ff_cluster cl[FF_MAX_CLUSTERS];
    int valid;
} ff_patch;

typedef struct ff_piece {
    uint32_t v0;  /* first vertex (in doubles / 3) */
    int nv;       /* 0 = unusable */
    double N[3];  /* unit front normal (Newell, winding fixed to the piece normal) */
} ff_piece;

typedef struct ff_pending {
    uint32_t j;
    uint32_t seg0, nseg;
    uint32_t val0;  /* near: values for i's quadrature points, then j's */
    uint32_t off;   /* near: sample offset of the mapping */
    int near_pair;
    int a_is_i;     /* near: the side with more samples (the ray-mapping's 'a') is i */
    double k0;      /* mid/far: unoccluded coupling */
} ff_pending;

typedef struct ff_scratch {
    float *from, *to;
    uint8_t *blocked;
    ff_pending *pend;
    double *val;
    uint32_t *cnt; /* per-sample ray and hit counts, 4 * smax */
    uint32_t nseg, npend, nval;
    uint64_t rays;
} ff_scratch;

typedef struct ff_ctx {
    uint32_t n;
    const ff_patch *pt;
    const ff_piece *pc;
    const double *pv;
    const float *sf;            /* sample positions as floats for rays */
    const double *gx, *gn, *gw; /* quadrature points: pos, normal, weight (area) */
    const uint32_t *gs;         /* nearest sample of the patch (local index) per point */
    rad_visibility_callback vis;
    float *F;
    uint64_t *rays_row;
    ff_scratch *slots;
    uint32_t block0;
    uint32_t val_cap;
    /* row-sum pass */
    double *w;
} ff_ctx;

static uint32_t ff_hash(uint32_t a, uint32_t b)
{
    uint32_t h = a * 0x9E3779B1u ^ (b + 0x7F4A7C15u + (a << 6) + (a >> 2));
    h ^= h >> 16;
    h *= 0x85EBCA6Bu;
    h ^= h >> 13;
    h *= 0xC2B2AE35u;
    h ^= h >> 16;
    return h;
}

static uint32_t ff_gcd(uint32_t a, uint32_t b)
{
    while (b) {
        uint32_t t = a % b;
        a = b;
        b = t;
    }
    return a;
}

/* A stride coprime with ns of about ns/4 + 1: successive picks spread over a sample grid. */
static uint32_t ff_step(uint32_t ns)
{
    uint32_t s;
    if (ns < 8) return 1;
    s = ns / 4 + 1;
    while (ff_gcd(s, ns) != 1) s++;
    return s;
}

/* ------------------------------------------------------------ kernels */

/* Conservative: 0 only when no sample of P can have any point of Q strictly in front. */
static int ff_may_see(const ff_patch *P, const ff_patch *Q, const double d[3], double r)
{
    double cn = RAD__DOT(P->n, Q->n), s2 = 1.0 - cn * cn, u;
    if (s2 < 0.0) s2 = 0.0;
    u = RAD__DOT(P->n, d) + fabs(cn) * Q->tau + sqrt(s2) * Q->R + P->tau +
        P->mu * (r + P->R + Q->R);
    return u > P->tol + Q->tol;
}

static double ff_disk_kernel(const double pa[3], const double va[3], double aa,
                             const double pb[3], const double vb[3], double ab)
{
    double d[3], r2, ci, cj;
    d[0] = pb[0] - pa[0];
    d[1] = pb[1] - pa[1];
    d[2] = pb[2] - pa[2];
    r2 = RAD__DOT(d, d);
    ci = RAD__DOT(va, d);
    cj = -RAD__DOT(vb, d);
    if (!(ci > 0.0) || !(cj > 0.0) || !(r2 > 0.0)) return 0.0;
    /* (A_a cos_a)(A_b cos_b) / (pi r^2 + mean area): the area term is the point-to-disk
     * regularisation that keeps the kernel finite as r -> 0. */
    return ci * cj / (r2 * (FF_PI * r2 + 0.5 * (aa + ab)));
}

static double ff_mid_kernel(const ff_patch *P, const ff_patch *Q)
{
    double k = 0.0;
    uint32_t a, b;
    for (a = 0; a < P->ncl; ++a)
        for (b = 0; b < Q->ncl; ++b)
            k += ff_disk_kernel(P->cl[a].p, P->cl[a].v, P->cl[a].a, Q->cl[b].p, Q->cl[b].v,
                                Q->cl[b].a);
    return k;
}

/* Over the quadrature points x of P: w_x * sum over pieces of Q of F(x -> piece); into val. */
static double ff_near_side(const ff_ctx *c, const ff_patch *P, const ff_patch *Q, double *val)
{
    double total = 0.0;
    uint32_t g, q;
    for (g = 0; g < P->ng; ++g) {
        const double *x = c->gx + 3 * (size_t)(P->g0 + g), *nx = c->gn + 3 * (size_t)(P->g0 + g);
        double f = 0.0;
        for (q = 0; q < Q->nq; ++q) {
            const ff_piece *pc = &c->pc[Q->q0 + q];
            if (pc->nv < 3) continue;
            f += ff_point_polygon_n(x, nx, c->pv + 3 * (size_t)pc->v0, pc->nv, pc->N);
        }
        val[g] = f * c->gw[P->g0 + g];
        total += val[g];
    }
    return total;
}

/* ------------------------------------------------------------ rows */

static void ff_write(const ff_ctx *c, uint32_t i, uint32_t j, double k)
{
    size_t n = c->n;
    if (!(k > 0.0) || !rad__isfinite(k)) k = 0.0;
    c->F[(size_t)i * n + j] = (float)(k / c->pt[i].A);
    c->F[(size_t)j * n + i] = (float)(k / c->pt[j].A);
}

static void ff_push_seg(ff_scratch *s, const float *from, const float *to)
{
    float *f = s->from + 3 * (size_t)s->nseg, *t = s->to + 3 * (size_t)s->nseg;
    f[0] = from[0];
    f[1] = from[1];
    f[2] = from[2];
    t[0] = to[0];
    t[1] = to[1];
    t[2] = to[2];
    s->nseg++;
}

/* Near-pair ray m joins sample a of the side with more samples (A) to sample b of B. */
static void ff_near_map(uint32_t m, uint32_t na, uint32_t nb, uint32_t stepb, uint32_t off,
                        uint32_t *a, uint32_t *b)
{
    uint32_t k = m / na;
    *a = m % na;
    *b = (uint32_t)(((uint64_t)*a + (uint64_t)k * stepb + off) % nb);
}

static double ff_near_finish(const ff_ctx *c, ff_scratch *s, uint32_t i, const ff_pending *pp)
{
    const ff_patch *P = &c->pt[i], *Q = &c->pt[pp->j];
    const ff_patch *A = pp->a_is_i ? P : Q, *B = pp->a_is_i ? Q : P;
    uint32_t *ca = s->cnt, *ha, *cb, *hb, m, k, vis_all = 0;
    const double *va, *vb;
    double ka = 0.0, kb = 0.0, mean;
    ha = ca + A->ns;
    cb = ha + A->ns;
    hb = cb + B->ns;
    memset(ca, 0, sizeof(uint32_t) * 2 * ((size_t)A->ns + B->ns));
    for (m = 0; m < pp->nseg; ++m) {
        uint32_t a, b, vis = s->blocked[pp->seg0 + m] ? 0u : 1u;
        ff_near_map(m, A->ns, B->ns, B->step, pp->off, &a, &b);
        ca[a]++;
        ha[a] += vis;
        cb[b]++;
        hb[b] += vis;
        vis_all += vis;
    }
    mean = pp->nseg ? (double)vis_all / (double)pp->nseg : 1.0;
    va = s->val + pp->val0 + (pp->a_is_i ? 0 : P->ng);
    vb = s->val + pp->val0 + (pp->a_is_i ? P->ng : 0);
    /* Each quadrature point takes the visibility of its nearest sample; samples that got
     * no ray take the pair's mean. */
    for (k = 0; k < A->ng; ++k) {
        uint32_t t = c->gs[A->g0 + k];
        ka += va[k] * (ca[t] ? (double)ha[t] / ca[t] : mean);
    }
    for (k = 0; k < B->ng; ++k) {
        uint32_t t = c->gs[B->g0 + k];
        kb += vb[k] * (cb[t] ? (double)hb[t] / cb[t] : mean);
    }
    return 0.5 * (ka + kb);
}

static void ff_flush(const ff_ctx *c, ff_scratch *s, uint32_t i)
{
    uint32_t q;
    if (s->nseg) {
        c->vis.occluded(c->vis.user, s->nseg, s->from, s->to, s->blocked);
        s->rays += s->nseg;
    }
    for (q = 0; q < s->npend; ++q) {
        const ff_pending *pp = &s->pend[q];
        double k;
        if (pp->near_pair) {
            k = ff_near_finish(c, s, i, pp);
        } else {
            uint32_t m, vis = 0;
            for (m = 0; m < pp->nseg; ++m) vis += s->blocked[pp->seg0 + m] ? 0u : 1u;
            k = pp->k0 * (double)vis / (double)pp->nseg;
        }
        ff_write(c, i, pp->j, k);
    }
    s->nseg = s->npend = s->nval = 0;
}

static void ff_pair(const ff_ctx *c, ff_scratch *s, uint32_t i, uint32_t j)
{
    const ff_patch *P = &c->pt[i], *Q = &c->pt[j];
    double d[3], md[3], r, size;
    int occl = c->vis.occluded != NULL;
    if (!P->valid || !Q->valid) {
        c->F[(size_t)i * c->n + j] = 0.0f;
        c->F[(size_t)j * c->n + i] = 0.0f;
        return;
    }
    d[0] = Q->c[0] - P->c[0];
    d[1] = Q->c[1] - P->c[1];
    d[2] = Q->c[2] - P->c[2];
    md[0] = -d[0];
    md[1] = -d[1];
    md[2] = -d[2];
    r = sqrt(RAD__DOT(d, d));
    if (!ff_may_see(P, Q, d, r) || !ff_may_see(Q, P, md, r)) {
        ff_write(c, i, j, 0.0);
        return;
    }
    size = P->L + Q->L;
    /* The near path needs polygons on both sides; without them the cluster kernel serves. */
    if (r < FF_NEAR_K * size && P->nqv > 0 && Q->nqv > 0 && P->nq <= FF_NEAR_MAX_PIECES &&
        Q->nq <= FF_NEAR_MAX_PIECES) {
        /* NEAR: exact inner integral from every quadrature point, both directions. */
        uint32_t nval = P->ng + Q->ng, na, nb, nseg, off, m;
        const ff_patch *A, *B;
        double ki, kj;
        int a_is_i = P->ns >= Q->ns;
        ff_pending *pp;
        A = a_is_i ? P : Q;
        B = a_is_i ? Q : P;
        na = A->ns;
        nb = B->ns;
        nseg = na * FF_NEAR_RAYS;
        if (nseg > FF_NEAR_SEG_CAP || nseg / FF_NEAR_RAYS != na) nseg = FF_NEAR_SEG_CAP;
        if (occl && (s->nval + nval > c->val_cap || s->nseg + nseg > FF_SEG_CAP ||
                     s->npend >= FF_PEND_CAP))
            ff_flush(c, s, i);
        ki = ff_near_side(c, P, Q, s->val + s->nval);
        kj = ff_near_side(c, Q, P, s->val + s->nval + P->ng);
        if (!(ki + kj > 0.0)) {
            ff_write(c, i, j, 0.0);
            return;
        }
        if (!occl) {
            ff_write(c, i, j, 0.5 * (ki + kj));
            return;
        }
        off = ff_hash(i, j) % nb;
        pp = &s->pend[s->npend++];
        pp->j = j;
        pp->seg0 = s->nseg;
        pp->nseg = nseg;
        pp->val0 = s->nval;
        pp->off = off;
        pp->near_pair = 1;
        pp->a_is_i = a_is_i;
        pp->k0 = 0.0;
        s->nval += nval;
        for (m = 0; m < nseg; ++m) {
            uint32_t a, b, si, sj;
            ff_near_map(m, na, nb, B->step, off, &a, &b);
            si = a_is_i ? P->s0 + a : P->s0 + b;
            sj = a_is_i ? Q->s0 + b : Q->s0 + a;
            ff_push_seg(s, c->sf + 3 * (size_t)si, c->sf + 3 * (size_t)sj);
        }
    } else {
        double k0;
        uint32_t h, m;
        ff_pending *pp;
        if (r < FF_MID_K * size)
            k0 = ff_mid_kernel(P, Q);
        else
            k0 = ff_disk_kernel(P->c, P->V, P->A, Q->c, Q->V, Q->A);
        if (!(k0 > 0.0)) {
            ff_write(c, i, j, 0.0);
            return;
        }
        if (!occl) {
            ff_write(c, i, j, k0);
            return;
        }
        if (s->nseg + FF_FAR_RAYS > FF_SEG_CAP || s->npend >= FF_PEND_CAP) ff_flush(c, s, i);
        h = ff_hash(i, j);
        pp = &s->pend[s->npend++];
        pp->j = j;
        pp->seg0 = s->nseg;
        pp->nseg = FF_FAR_RAYS;
        pp->val0 = 0;
        pp->off = 0;
        pp->near_pair = 0;
        pp->a_is_i = 0;
        pp->k0 = k0;
        for (m = 0; m < FF_FAR_RAYS; ++m) {
            uint32_t a = (uint32_t)(((uint64_t)(h & 0xFFFFu) + (uint64_t)m * P->step) % P->ns);
            uint32_t b = (uint32_t)(((uint64_t)(h >> 16) + (uint64_t)m * Q->step) % Q->ns);
            ff_push_seg(s, c->sf + 3 * (size_t)(P->s0 + a), c->sf + 3 * (size_t)(Q->s0 + b));
        }
    }
}

static void ff_rows_task(void *vctx, size_t begin, size_t end)
{
    const ff_ctx *c = (const ff_ctx *)vctx;
    size_t row;
    for (row = begin; row < end; ++row) {
        uint32_t i = c->block0 + (uint32_t)row, n = c->n, d, half = (n - 1) / 2;
        ff_scratch *s = &c->slots[row];
        s->nseg = s->npend = s->nval = 0;
        s->rays = 0;
        c->F[(size_t)i * n + i] = 0.0f;
        for (d = 1; d <= half; ++d) ff_pair(c, s, i, (i + d) % n);
        /* n even: the pair at distance n/2 belongs to the lower index only. */
        if (n % 2 == 0 && n >= 2 && i < n / 2) ff_pair(c, s, i, i + n / 2);
        ff_flush(c, s, i);
        c->rays_row[i] = s->rays;
    }
}

static void ff_rowsum_task(void *vctx, size_t begin, size_t end)
{
    const ff_ctx *c = (const ff_ctx *)vctx;
    size_t i, j, n = c->n;
    for (i = begin; i < end; ++i) {
        const float *row = c->F + i * n;
        double sum = 0.0;
        for (j = 0; j < n; ++j) sum += row[j];
        c->w[i] = sum > 1.0 ? 1.0 / sum : 1.0;
    }
}

static void ff_scale_task(void *vctx, size_t begin, size_t end)
{
    const ff_ctx *c = (const ff_ctx *)vctx;
    size_t i, j, n = c->n;
    for (i = begin; i < end; ++i) {
        float *row = c->F + i * n;
        double wi = c->w[i];
        for (j = 0; j < n; ++j) {
            double w = c->w[j] < wi ? c->w[j] : wi;
            /* The same factor for (i,j) and (j,i) keeps A_i F_ij = A_j F_ji. */
            if (w < 1.0) row[j] = (float)((double)row[j] * w);
        }
    }
}

/* ------------------------------------------------------------ setup */

typedef struct ff_data {
    ff_patch *pt;
    ff_piece *pc;
    double *pv;
    double *sx, *sn, *sa;
    float *sf;
    double *gx, *gn, *gw;
    uint32_t *gs;
    uint64_t *rays_row;
    ff_scratch *slots;
    void *slot_mem;
    double *w;
} ff_data;

static void ff_data_free(const rad_hooks *hooks, ff_data *d)
{
    rad__free(hooks, d->pt);
    rad__free(hooks, d->pc);
    rad__free(hooks, d->pv);
    rad__free(hooks, d->sx);
    rad__free(hooks, d->sn);
    rad__free(hooks, d->sa);
    rad__free(hooks, d->sf);
    rad__free(hooks, d->gx);
    rad__free(hooks, d->gn);
    rad__free(hooks, d->gw);
    rad__free(hooks, d->gs);
    rad__free(hooks, d->rays_row);
    rad__free(hooks, d->slots);
    rad__free(hooks, d->slot_mem);
    rad__free(hooks, d->w);
    memset(d, 0, sizeof *d);
}

static int ff_finite3f(const float *v)
{
    return rad__isfinite(v[0]) && rad__isfinite(v[1]) && rad__isfinite(v[2]);
}

/* Checks the index arrays so that no later access can go out of bounds. */
static rad_result ff_validate(const rad__patches *p)
{
    uint32_t i, n = p->n;
    if (!p->pos || !p->nrm || !p->area || !p->sample_begin || !p->piece_begin)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (p->sample_count && (!p->sample_pos || !p->sample_nrm || !p->sample_area))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (p->piece_count && (!p->piece_vbegin || !p->piece_verts))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (p->sample_begin[0] != 0 || p->sample_begin[n] != p->sample_count) return RAD_ERROR_INVALID_ARGUMENT;
    if (p->piece_begin[0] != 0 || p->piece_begin[n] != p->piece_count) return RAD_ERROR_INVALID_ARGUMENT;
    for (i = 0; i < n; ++i) {
        if (p->sample_begin[i + 1] < p->sample_begin[i]) return RAD_ERROR_INVALID_ARGUMENT;
        if (p->piece_begin[i + 1] < p->piece_begin[i]) return RAD_ERROR_INVALID_ARGUMENT;
        if (!ff_finite3f(p->pos + 3 * (size_t)i) || !ff_finite3f(p->nrm + 3 * (size_t)i) ||
            !rad__isfinite(p->area[i]))
            return RAD_ERROR_NONFINITE;
    }
    if (p->piece_count) {
        if (p->piece_vbegin[0] != 0) return RAD_ERROR_INVALID_ARGUMENT;
        for (i = 0; i < p->piece_count; ++i)
            if (p->piece_vbegin[i + 1] < p->piece_vbegin[i]) return RAD_ERROR_INVALID_ARGUMENT;
    }
    for (i = 0; i < p->sample_count; ++i)
        if (!ff_finite3f(p->sample_pos + 3 * (size_t)i) || !ff_finite3f(p->sample_nrm + 3 * (size_t)i) ||
            !rad__isfinite(p->sample_area[i]))
            return RAD_ERROR_NONFINITE;
    if (p->piece_count) {
        uint32_t nv = p->piece_vbegin[p->piece_count];
        for (i = 0; i < nv; ++i)
            if (!ff_finite3f(p->piece_verts + 3 * (size_t)i)) return RAD_ERROR_NONFINITE;
    }
    return RAD_OK;
}

static void ff_sub3(const double *a, const double *b, double *o)
{
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}

/* Grows R / tau of P with point v. */
static void ff_extent(ff_patch *P, const double v[3])
{
    double e[3], h, r;
    ff_sub3(v, P->c, e);
    r = sqrt(RAD__DOT(e, e));
    h = fabs(RAD__DOT(e, P->n));
    if (r > P->R) P->R = r;
    if (h > P->tau) P->tau = h;
}

static void ff_spread(ff_patch *P, const double nv[3])
{
    double e[3], m;
    ff_sub3(nv, P->n, e);
    m = sqrt(RAD__DOT(e, e));
    if (m > P->mu) P->mu = m;
}

static rad_result ff_quadrature(const rad_hooks *hooks, const rad__patches *p, ff_data *D,
                                uint32_t *gmax_out);

/* Fills the unified samples (a patch without samples gets its centroid as one), the pieces
 * in double with a consistent winding, the per-patch bounds and clusters, and then the
 * near-field quadrature points. */
static rad_result ff_prepare(const rad_hooks *hooks, const rad__patches *p, ff_data *D,
                             uint32_t *smax_out, uint32_t *gmax_out)
{
    uint32_t n = p->n, i, total = 0, smax = 1, nverts;
    size_t k;
    for (i = 0; i < n; ++i) {
        uint32_t ns = p->sample_begin[i + 1] - p->sample_begin[i];
        if (ns == 0) ns = 1;
        if (ns > smax) smax = ns;
        if (total > UINT32_MAX - ns) return RAD_ERROR_LIMIT;
        total += ns;
    }
    nverts = p->piece_count ? p->piece_vbegin[p->piece_count] : 0;
    D->pt = (ff_patch *)rad__calloc(hooks, n, sizeof(ff_patch));
    D->pc = (ff_piece *)rad__calloc(hooks, p->piece_count, sizeof(ff_piece));
    D->pv = (double *)rad__calloc(hooks, (size_t)nverts, 3 * sizeof(double));
    D->sx = (double *)rad__calloc(hooks, total, 3 * sizeof(double));
    D->sn = (double *)rad__calloc(hooks, total, 3 * sizeof(double));
    D->sa = (double *)rad__calloc(hooks, total, sizeof(double));
    D->sf = (float *)rad__calloc(hooks, total, 3 * sizeof(float));
    if (!D->pt || !D->pc || !D->pv || !D->sx || !D->sn || !D->sa || !D->sf)
        return RAD_ERROR_OUT_OF_MEMORY;

    /* Pieces: double copies, winding made to agree with the stored piece normal. */
    for (k = 0; k < p->piece_count; ++k) {
        uint32_t v0 = p->piece_vbegin[k], nv = p->piece_vbegin[k + 1] - v0, t;
        ff_piece *pc = &D->pc[k];
        double *dst = D->pv + 3 * (size_t)v0, N[3], len;
        pc->v0 = v0;
        pc->nv = 0;
        for (t = 0; t < 3 * nv; ++t) dst[t] = p->piece_verts[3 * (size_t)v0 + t];
        if (nv < 3 || nv > 0x7FFFFFFFu) continue;
        ff_newell(dst, (int)nv, N);
        len = sqrt(RAD__DOT(N, N));
        if (!(len > 0.0)) continue;
        if (p->piece_nrm) {
            const float *pn = p->piece_nrm + 3 * k;
            if (N[0] * pn[0] + N[1] * pn[1] + N[2] * pn[2] < 0.0) {
                uint32_t a, b;
                for (a = 0, b = nv - 1; a < b; ++a, --b) {
                    int c;
                    for (c = 0; c < 3; ++c) {
                        double tmp = dst[3 * a + c];
                        dst[3 * a + c] = dst[3 * b + c];
                        dst[3 * b + c] = tmp;
                    }
                }
                len = -len;
            }
        }
        pc->N[0] = N[0] / len;
        pc->N[1] = N[1] / len;
        pc->N[2] = N[2] / len;
        pc->nv = (int)nv;
    }

    total = 0;
    for (i = 0; i < n; ++i) {
        ff_patch *P = &D->pt[i];
        uint32_t b = p->sample_begin[i], ns = p->sample_begin[i + 1] - b, s, q, cl;
        double len, t1[3], t2[3], m;
        for (k = 0; k < 3; ++k) {
            P->c[k] = p->pos[3 * i + k];
            P->n[k] = p->nrm[3 * i + k];
        }
        P->A = p->area[i];
        len = sqrt(RAD__DOT(P->n, P->n));
        if (len > 0.0) {
            P->n[0] /= len;
            P->n[1] /= len;
            P->n[2] /= len;
        }
        P->s0 = total;
        P->q0 = p->piece_begin[i];
        P->nq = p->piece_begin[i + 1] - P->q0;
        if (ns == 0) {
            /* No samples: the centroid stands in for the whole patch. */
            for (k = 0; k < 3; ++k) {
                D->sx[3 * (size_t)total + k] = P->c[k];
                D->sn[3 * (size_t)total + k] = P->n[k];
                D->sf[3 * (size_t)total + k] = p->pos[3 * i + k];
            }
            D->sa[total] = P->A;
            P->ns = 1;
        } else {
            for (s = 0; s < ns; ++s) {
                size_t src = (size_t)b + s, dst = (size_t)total + s;
                double *sn = D->sn + 3 * dst, sl;
                for (k = 0; k < 3; ++k) {
                    D->sx[3 * dst + k] = p->sample_pos[3 * src + k];
                    sn[k] = p->sample_nrm[3 * src + k];
                    D->sf[3 * dst + k] = p->sample_pos[3 * src + k];
                }
                /* The contour integral needs a unit receiver normal. */
                sl = sqrt(RAD__DOT(sn, sn));
                if (sl > 0.0) {
                    sn[0] /= sl;
                    sn[1] /= sl;
                    sn[2] /= sl;
                }
                D->sa[dst] = p->sample_area[src] > 0.0f ? p->sample_area[src] : 0.0;
            }
            P->ns = ns;
        }
        total += P->ns;
        P->step = ff_step(P->ns);

        /* Bounds. */
        m = ff_maxabs3(P->c);
        for (s = 0; s < P->ns; ++s) {
            ff_extent(P, D->sx + 3 * (size_t)(P->s0 + s));
            ff_spread(P, D->sn + 3 * (size_t)(P->s0 + s));
            if (ff_maxabs3(D->sx + 3 * (size_t)(P->s0 + s)) > m) m = ff_maxabs3(D->sx + 3 * (size_t)(P->s0 + s));
        }
        for (q = 0; q < P->nq; ++q) {
            const ff_piece *pc = &D->pc[P->q0 + q];
            uint32_t v;
            if (pc->nv >= 3) {
                ff_spread(P, pc->N);
                P->nqv++;
            }
            for (v = p->piece_vbegin[P->q0 + q]; v < p->piece_vbegin[P->q0 + q + 1]; ++v) {
                ff_extent(P, D->pv + 3 * (size_t)v);
                if (ff_maxabs3(D->pv + 3 * (size_t)v) > m) m = ff_maxabs3(D->pv + 3 * (size_t)v);
            }
        }
        P->tol = 1e-6 * (m + P->R);
        P->L = sqrt(P->A > 0.0 ? P->A : 0.0);
        if (1.41421356237309505 * P->R > P->L) P->L = 1.41421356237309505 * P->R;
        P->valid = P->A > 0.0 && len > 0.0;

        /* Clusters: samples grouped by quadrant in a tangent frame about the centroid. */
        if (fabs(P->n[0]) < 0.6) {
            t1[0] = 0.0;
            t1[1] = P->n[2];
            t1[2] = -P->n[1];
        } else {
            t1[0] = -P->n[2];
            t1[1] = 0.0;
            t1[2] = P->n[0];
        }
        len = sqrt(RAD__DOT(t1, t1));
        if (len > 0.0) {
            t1[0] /= len;
            t1[1] /= len;
            t1[2] /= len;
        }
        t2[0] = P->n[1] * t1[2] - P->n[2] * t1[1];
        t2[1] = P->n[2] * t1[0] - P->n[0] * t1[2];
        t2[2] = P->n[0] * t1[1] - P->n[1] * t1[0];
        {
            ff_cluster tmp[FF_MAX_CLUSTERS];
            memset(tmp, 0, sizeof tmp);
            memset(P->V, 0, sizeof P->V);
            for (s = 0; s < P->ns; ++s) {
                const double *x = D->sx + 3 * (size_t)(P->s0 + s), *nx = D->sn + 3 * (size_t)(P->s0 + s);
                double e[3], a = D->sa[P->s0 + s];
                int qd;
                ff_sub3(x, P->c, e);
                qd = (RAD__DOT(e, t1) >= 0.0 ? 1 : 0) + (RAD__DOT(e, t2) >= 0.0 ? 2 : 0);
                for (k = 0; k < 3; ++k) {
                    tmp[qd].p[k] += a * x[k];
                    tmp[qd].v[k] += a * nx[k];
                    P->V[k] += a * nx[k];
                }
                tmp[qd].a += a;
            }
            P->ncl = 0;
            for (cl = 0; cl < FF_MAX_CLUSTERS; ++cl) {
                if (!(tmp[cl].a > 0.0)) continue;
                for (k = 0; k < 3; ++k) tmp[cl].p[k] /= tmp[cl].a;
                P->cl[P->ncl++] = tmp[cl];
            }
        }
    }
    *smax_out = smax;
    return ff_quadrature(hooks, p, D, gmax_out);
}

/* Near-field quadrature points: Dunavant on the fan triangles of the pieces when that is
 * at most FF_QUAD_MAX points, else the samples themselves. Each point remembers its nearest
 * sample, whose rays give the point's visibility. */
static rad_result ff_quadrature(const rad_hooks *hooks, const rad__patches *p, ff_data *D,
                                uint32_t *gmax_out)
{
    uint32_t n = p->n, i, total = 0, gmax = 1;
    for (i = 0; i < n; ++i) {
        ff_patch *P = &D->pt[i];
        uint32_t q, tris = 0;
        for (q = 0; q < P->nq && tris <= FF_QUAD_MAX; ++q) {
            int nv = D->pc[P->q0 + q].nv;
            if (nv >= 3) tris += (uint32_t)(nv - 2);
        }
        P->dunavant = tris > 0 && 7u * tris <= FF_QUAD_MAX;
        P->ng = P->dunavant ? 7u * tris : P->ns;
        P->g0 = total;
        if (P->ng > gmax) gmax = P->ng;
        if (total > UINT32_MAX - P->ng) return RAD_ERROR_LIMIT;
        total += P->ng;
    }
    D->gx = (double *)rad__calloc(hooks, total, 3 * sizeof(double));
    D->gn = (double *)rad__calloc(hooks, total, 3 * sizeof(double));
    D->gw = (double *)rad__calloc(hooks, total, sizeof(double));
    D->gs = (uint32_t *)rad__calloc(hooks, total, sizeof(uint32_t));
    if (!D->gx || !D->gn || !D->gw || !D->gs) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < n; ++i) {
        const ff_patch *P = &D->pt[i];
        uint32_t g = P->g0, q, k, s;
        if (!P->dunavant) {
            for (s = 0; s < P->ns; ++s, ++g) {
                for (k = 0; k < 3; ++k) {
                    D->gx[3 * (size_t)g + k] = D->sx[3 * (size_t)(P->s0 + s) + k];
                    D->gn[3 * (size_t)g + k] = D->sn[3 * (size_t)(P->s0 + s) + k];
                }
                D->gw[g] = D->sa[P->s0 + s];
                D->gs[g] = s;
            }
            continue;
        }
        for (q = 0; q < P->nq; ++q) {
            const ff_piece *pc = &D->pc[P->q0 + q];
            const double *v = D->pv + 3 * (size_t)pc->v0;
            int t;
            if (pc->nv < 3) continue;
            for (t = 1; t + 1 < pc->nv; ++t) {
                const double *a = v, *b = v + 3 * t, *c = v + 3 * (t + 1);
                double e1[3], e2[3], cr[3], area;
                int r;
                ff_sub3(b, a, e1);
                ff_sub3(c, a, e2);
                cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
                cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
                cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
                area = 0.5 * sqrt(RAD__DOT(cr, cr));
                for (r = 0; r < 7; ++r, ++g) {
                    double *x = D->gx + 3 * (size_t)g, best = -1.0;
                    for (k = 0; k < 3; ++k) {
                        x[k] = ff_dunavant7[r][0] * a[k] + ff_dunavant7[r][1] * b[k] +
                               ff_dunavant7[r][2] * c[k];
                        D->gn[3 * (size_t)g + k] = pc->N[k];
                    }
                    D->gw[g] = area * ff_dunavant7[r][3];
                    D->gs[g] = 0;
                    for (s = 0; s < P->ns; ++s) {
                        double e[3], d2;
                        ff_sub3(x, D->sx + 3 * (size_t)(P->s0 + s), e);
                        d2 = RAD__DOT(e, e);
                        /* Regular sample grids give exact ties, and float sample positions
                         * break them differently at each scale; a 1e-5 relative margin keeps
                         * the lowest index (same F in mm and in m). */
                        if (best < 0.0 || d2 < best * (1.0 - 1e-5)) {
                            best = d2;
                            D->gs[g] = s;
                        }
                    }
                }
            }
        }
    }
    *gmax_out = gmax;
    return RAD_OK;
}

static rad_result ff_alloc_slots(const rad_hooks *hooks, ff_data *D, uint32_t slots,
                                 uint32_t val_cap, uint32_t smax)
{
    size_t per, bytes, off, t;
    size_t seg_f = (size_t)FF_SEG_CAP * 3 * sizeof(float);
    size_t pend = ((size_t)FF_PEND_CAP * sizeof(ff_pending) + 7) & ~(size_t)7;
    size_t blk = ((size_t)FF_SEG_CAP + 7) & ~(size_t)7;
    size_t val, cnt;
    unsigned char *mem;
    /* Each part is a multiple of 8 bytes so the next stays aligned for doubles. */
    if (!rad__mul_size((size_t)val_cap, sizeof(double), &val) ||
        !rad__mul_size((size_t)smax, 4 * sizeof(uint32_t), &cnt) ||
        !rad__add_size(cnt, 7, &cnt))
        return RAD_ERROR_LIMIT;
    cnt &= ~(size_t)7;
    if (!rad__add_size(2 * seg_f + pend + blk, val, &per) || !rad__add_size(per, cnt, &per) ||
        !rad__mul_size(per, slots, &bytes))
        return RAD_ERROR_LIMIT;
    D->slots = (ff_scratch *)rad__calloc(hooks, slots, sizeof(ff_scratch));
    D->slot_mem = rad__alloc(hooks, bytes);
    if (!D->slots || !D->slot_mem) return RAD_ERROR_OUT_OF_MEMORY;
    mem = (unsigned char *)D->slot_mem;
    for (t = 0; t < slots; ++t) {
        ff_scratch *s = &D->slots[t];
        off = t * per;
        s->pend = (ff_pending *)(void *)(mem + off);
        off += pend;
        s->val = (double *)(void *)(mem + off);
        off += val;
        s->from = (float *)(void *)(mem + off);
        off += seg_f;
        s->to = (float *)(void *)(mem + off);
        off += seg_f;
        s->cnt = (uint32_t *)(void *)(mem + off);
        off += cnt;
        s->blocked = mem + off;
    }
    return RAD_OK;
}

rad_result rad__form_factors(const rad_hooks *hooks, const rad__patches *p,
                             const rad__ff_desc *desc, float *F)
{
    ff_data D;
    ff_ctx C;
    rad_result res;
    uint32_t n, smax = 1, gmax = 1, slots, val_cap, b0;
    uint64_t rays = 0;
    size_t i;
    rad_progress_fn progress = desc ? desc->progress : NULL;
    void *puser = desc ? desc->progress_user : NULL;

    memset(&D, 0, sizeof D);
    if (desc && desc->rays_traced) *desc->rays_traced = 0;
    if (!p || (p->n && !F)) return RAD_ERROR_INVALID_ARGUMENT;
    n = p->n;
    if (n == 0) return RAD_OK;
    res = ff_validate(p);
    if (res != RAD_OK) return res;
    if (progress && progress("form_factors", 0.0, puser)) return RAD_ERROR_CANCELLED;

    res = ff_prepare(hooks, p, &D, &smax, &gmax);
    if (res != RAD_OK) goto done;
    /* Room for at least two near pairs of the largest patches per batch. */
    if (smax > (UINT32_MAX - 4096u) / 4u || gmax > (UINT32_MAX - 4096u) / 4u) {
        res = RAD_ERROR_LIMIT;
        goto done;
    }
    val_cap = 4u * gmax > 4096u ? 4u * gmax : 4096u;
    slots = n < FF_BLOCK_ROWS ? n : FF_BLOCK_ROWS;
    res = ff_alloc_slots(hooks, &D, slots, val_cap, smax);
    if (res != RAD_OK) goto done;
    D.rays_row = (uint64_t *)rad__calloc(hooks, n, sizeof(uint64_t));
    D.w = (double *)rad__calloc(hooks, n, sizeof(double));
    if (!D.rays_row || !D.w) {
        res = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }

    memset(&C, 0, sizeof C);
    C.n = n;
    C.pt = D.pt;
    C.pc = D.pc;
    C.pv = D.pv;
    C.sf = D.sf;
    C.gx = D.gx;
    C.gn = D.gn;
    C.gw = D.gw;
    C.gs = D.gs;
    if (desc) C.vis = desc->visibility;
    if (!C.vis.occluded) C.vis.user = NULL;
    C.F = F;
    C.rays_row = D.rays_row;
    C.slots = D.slots;
    C.val_cap = val_cap;
    C.w = D.w;

    for (b0 = 0; b0 < n; b0 += slots) {
        uint32_t cnt = n - b0 < slots ? n - b0 : slots;
        C.block0 = b0;
        rad__parallel_for(hooks, ff_rows_task, &C, cnt);
        if (progress && progress("form_factors", 0.95 * (double)(b0 + cnt) / (double)n, puser)) {
            res = RAD_ERROR_CANCELLED;
            goto done;
        }
    }
    for (i = 0; i < n; ++i) rays += D.rays_row[i];
    if (desc && desc->balance && C.vis.occluded) {
        res = rad__ff_balance(hooks, p, C.vis, F, progress, puser, 0.95, 0.995,
                              desc->balance_stats, &rays);
        if (res != RAD_OK) goto done;
    }
    /* Rows above 1 (discretisation) are scaled down symmetrically. */
    rad__parallel_for(hooks, ff_rowsum_task, &C, n);
    for (i = 0; i < n; ++i)
        if (D.w[i] < 1.0) break;
    if (i < n) rad__parallel_for(hooks, ff_scale_task, &C, n);
    if (desc && desc->rays_traced) *desc->rays_traced = rays;
    /* The work is complete: a cancel request at 1.0 has nothing left to stop. */
    if (progress) (void)progress("form_factors", 1.0, puser);
done:
    ff_data_free(hooks, &D);
    return res;
}
