/* voxel.c - the simplified scene (paper section 3, preprocessing step 1): the triangles are
 * voxelized into patches, one per (voxel, axis direction) that holds surface, and values on
 * patches are transferred back to arbitrary surface points (rad__patches_gather).
 *
 * Voxelization. Every triangle is cut into convex pieces by the grid planes (slab by slab
 * along x, then y, then z; each cut is a Sutherland-Hodgman split in double that hands the
 * same intersection point to both sides, so the pieces partition the triangle exactly and
 * a triangle lying on a grid plane goes to one cell only: d >= 0 counts as "above").
 * A piece belongs to the class of its triangle's dominant normal component. Pieces below
 * RAD__TINY_PIECE * h^2 are dropped and their area given back to the triangle's other
 * pieces, so the patch areas still sum to the scene's area.
 *
 * Gather (the "ambient cube"), for a point x with unit normal n:
 *   out = sum_d w_d v_d / sum_d w_d, over the classes d = sign(n_a) of each axis a, with
 *   w_d = n_a^2 (so the weights of a unit normal sum to 1);
 *   v_d = trilinear interpolation of the class-d patch values over the 8 cells whose
 *   centres surround x, using only patches that exist and are "usable" (x lies within
 *   RAD__GATHER_SLAB * h of the patch's plane: |(x - pos_j) . nrm_j| <= 0.5 h), with the
 *   weights renormalised; a corner without one, at a surface's end, takes the clamped linear
 *   extrapolation from its neighbours along the surface (rad__edge_value);
 *   if none of the 8 is usable: the value of the nearest usable class-d patch in the 3x3x3,
 *   then 5x5x5 cells around x's cell; if there is none, class d is dropped from the sum.
 *   No usable class at all: the nearest patch in the 3x3x3 cells facing the way of x
 *   (nrm_j . n > 0), else 0. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__VOX_MAX 0x7FFFFFFFu        /* patches, pieces, piece vertices, samples */
#define RAD__CELL_MAX (0x7FFFFFFFu / 6u) /* keys cell*6+axis stay below 2^31 (as .radb expects) */
#define RAD__PIECE_MAXV 9                /* a triangle clipped to a box: 3 + 6 vertices */
#define RAD__POLY_CAP 32                 /* working polygons; > 9 only through rounding */
#define RAD__TINY_PIECE 1e-12            /* pieces below this * h^2 are slivers from rounding */
/* A point takes a patch only when it lies within this many h of the patch's plane (see
 * rad__usable). Not much smaller: on a curved object of radius ~h the points of a patch's own
 * surface lie up to ~0.3 h off the plane through its centroid. */
#define RAD__GATHER_SLAB 0.5
#define RAD__SEARCH_PASSES 12            /* counting passes when h is chosen from a target */
#define RAD__SEARCH_TOL 0.05             /* stop when the count is this close to the target */

/* ------------------------------------------------------------ growable arrays */
typedef struct rad__vec {
    void *data;
    size_t len, cap, elem;
} rad__vec;

static int rad__vec_reserve(const rad_hooks *hooks, rad__vec *v, size_t extra)
{
    size_t need, ncap, bytes;
    void *nd;
    if (!rad__add_size(v->len, extra, &need)) return 0;
    if (need <= v->cap) return 1;
    ncap = v->cap ? v->cap : 256;
    while (ncap < need) ncap = ncap > ((size_t)-1) / 2 ? need : ncap * 2;
    if (!rad__mul_size(ncap, v->elem, &bytes)) return 0;
    nd = rad__alloc(hooks, bytes);
    if (!nd) return 0;
    if (v->len) memcpy(nd, v->data, v->len * v->elem);
    rad__free(hooks, v->data);
    v->data = nd;
    v->cap = ncap;
    return 1;
}

static void rad__vec_free(const rad_hooks *hooks, rad__vec *v)
{
    rad__free(hooks, v->data);
    v->data = NULL;
    v->len = v->cap = 0;
}

/* ------------------------------------------------------------ stable radix sort */
typedef struct rad__kv {
    uint64_t key;
    uint32_t idx, pad;
} rad__kv;

/* LSD radix on the bytes that maxkey uses; stable, so equal keys keep their input order. */
static rad_result rad__radix_sort(const rad_hooks *hooks, rad__kv *a, size_t n, uint64_t maxkey)
{
    rad__kv *tmp, *src = a, *dst;
    size_t count[256], i, sum;
    unsigned shift;
    if (n < 2 || maxkey == 0) return RAD_OK;
    tmp = (rad__kv *)rad__calloc(hooks, n, sizeof *tmp);
    if (!tmp) return RAD_ERROR_OUT_OF_MEMORY;
    dst = tmp;
    for (shift = 0; shift < 64 && (maxkey >> shift) != 0; shift += 8) {
        rad__kv *t;
        memset(count, 0, sizeof count);
        for (i = 0; i < n; ++i) count[(src[i].key >> shift) & 255u]++;
        for (i = 0, sum = 0; i < 256; ++i) {
            size_t c = count[i];
            count[i] = sum;
            sum += c;
        }
        for (i = 0; i < n; ++i) dst[count[(src[i].key >> shift) & 255u]++] = src[i];
        t = src;
        src = dst;
        dst = t;
    }
    if (src != a) memcpy(a, src, n * sizeof *a);
    rad__free(hooks, tmp);
    return RAD_OK;
}

/* First index with key_sorted[i] >= key. */
static uint32_t rad__lower_bound(const uint64_t *ks, uint32_t n, uint64_t key)
{
    uint32_t lo = 0, hi = n;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (ks[mid] < key) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* ------------------------------------------------------------ polygons */
typedef struct rad__poly {
    int n;
    double v[RAD__POLY_CAP][3];
} rad__poly;

static void rad__poly_push(rad__poly *p, const double x[3])
{
    /* consecutive duplicates appear when a vertex lies exactly on a cutting plane */
    if (p->n > 0 && p->v[p->n - 1][0] == x[0] && p->v[p->n - 1][1] == x[1] &&
        p->v[p->n - 1][2] == x[2])
        return;
    if (p->n >= RAD__POLY_CAP) return; /* unreachable for convex input; keeps memory safe */
    p->v[p->n][0] = x[0];
    p->v[p->n][1] = x[1];
    p->v[p->n][2] = x[2];
    p->n++;
}

static void rad__poly_close(rad__poly *p)
{
    while (p->n > 1 && p->v[0][0] == p->v[p->n - 1][0] && p->v[0][1] == p->v[p->n - 1][1] &&
           p->v[0][2] == p->v[p->n - 1][2])
        p->n--;
}

/* Splits in by the plane x[axis] = X into lo (x < X) and hi (x >= X). */
static void rad__poly_split(const rad__poly *in, int axis, double X, rad__poly *lo, rad__poly *hi)
{
    int i;
    lo->n = hi->n = 0;
    for (i = 0; i < in->n; ++i) {
        const double *a = in->v[i], *b = in->v[i + 1 < in->n ? i + 1 : 0];
        double da = a[axis] - X, db = b[axis] - X;
        int ha = da >= 0.0, hb = db >= 0.0;
        rad__poly_push(ha ? hi : lo, a);
        if (ha != hb) {
            double t = da / (da - db), q[3];
            q[0] = a[0] + t * (b[0] - a[0]);
            q[1] = a[1] + t * (b[1] - a[1]);
            q[2] = a[2] + t * (b[2] - a[2]);
            q[axis] = X; /* exactly on the plane, for both sides */
            rad__poly_push(lo, q);
            rad__poly_push(hi, q);
        }
    }
    rad__poly_close(lo);
    rad__poly_close(hi);
}

/* Area (0.5 |sum of fan cross products|) and area-weighted centroid of a planar polygon. */
static double rad__poly_area(const double (*v)[3], int n, double cen[3])
{
    double s[3] = {0, 0, 0}, c[3] = {0, 0, 0}, len, wsum = 0.0;
    double cr[RAD__POLY_CAP][3];
    int i;
    for (i = 1; i + 1 < n; ++i) {
        double e1[3], e2[3];
        int k;
        for (k = 0; k < 3; ++k) {
            e1[k] = v[i][k] - v[0][k];
            e2[k] = v[i + 1][k] - v[0][k];
        }
        cr[i][0] = e1[1] * e2[2] - e1[2] * e2[1];
        cr[i][1] = e1[2] * e2[0] - e1[0] * e2[2];
        cr[i][2] = e1[0] * e2[1] - e1[1] * e2[0];
        s[0] += cr[i][0];
        s[1] += cr[i][1];
        s[2] += cr[i][2];
    }
    len = sqrt(RAD__DOT(s, s));
    if (cen) {
        for (i = 1; i + 1 < n; ++i) {
            double w = len > 0.0 ? RAD__DOT(cr[i], s) / len : 0.0;
            int k;
            for (k = 0; k < 3; ++k) c[k] += w * (v[0][k] + v[i][k] + v[i + 1][k]) * (1.0 / 3.0);
            wsum += w;
        }
        for (i = 0; i < 3; ++i) {
            if (wsum > 0.0) {
                cen[i] = c[i] / wsum;
            } else {
                int j;
                cen[i] = 0.0;
                for (j = 0; j < n; ++j) cen[i] += v[j][i];
                cen[i] /= n > 0 ? n : 1;
            }
        }
    }
    return 0.5 * len;
}

/* ------------------------------------------------------------ the voxelizer */
typedef struct rad__tpiece {
    uint64_t key;
    double area;
    double cen[3];
    uint32_t tri, vbegin, nv, pad;
} rad__tpiece;

typedef struct rad__vox {
    const rad_scene *scene;
    const rad_hooks *hooks;
    double org[3], h;
    uint32_t dims[3];
    int store;        /* 1: keep pieces with vertices; 0: count distinct keys only */
    rad__vec pieces;  /* rad__tpiece: all pieces (store) or one triangle's (count) */
    rad__vec verts;   /* float xyz (store only) */
    rad__vec keys;    /* rad__kv (count only) */
    size_t count_cap; /* count: stop when more pieces than this (h far too small) */
    size_t counted;
    int too_many;
} rad__vox;

/* Sets up the grid for cell size h: centred on the scene bounds, floor(extent/h) + 1 cells
 * per axis, so a flat scene still gets one cell and every side has some padding. */
static rad_result rad__grid(const rad_scene *s, double h, float *hf, float org[3],
                            uint32_t dims[3])
{
    double hd, cells = 1.0;
    int a;
    *hf = (float)h;
    hd = (double)*hf;
    if (!(hd > 0.0) || !rad__isfinite(hd)) return RAD_ERROR_LIMIT;
    for (a = 0; a < 3; ++a) {
        double e = (double)s->bmax[a] - (double)s->bmin[a], q, d;
        if (!(e > 0.0)) e = 0.0;
        q = e / hd;
        if (!(q < (double)RAD__CELL_MAX)) return RAD_ERROR_LIMIT;
        d = floor(q) + 1.0;
        cells *= d;
        if (cells > (double)RAD__CELL_MAX) return RAD_ERROR_LIMIT;
        dims[a] = (uint32_t)d;
        org[a] = (float)(0.5 * ((double)s->bmin[a] + (double)s->bmax[a]) - 0.5 * d * hd);
    }
    /* A cube of side h holds at most sqrt(2) h^2 of a plane: fewer pieces are impossible. */
    if (s->total_area / (1.41421356237309515 * hd * hd) > (double)RAD__VOX_MAX)
        return RAD_ERROR_LIMIT;
    return RAD_OK;
}

static int rad__tri_class(const float *n)
{
    int a = 0;
    if (fabs(n[1]) > fabs(n[a])) a = 1;
    if (fabs(n[2]) > fabs(n[a])) a = 2;
    return 2 * a + (n[a] < 0.0f ? 1 : 0);
}

static uint32_t rad__cell_of(double x, double org, double h, uint32_t dims)
{
    double c = floor((x - org) / h);
    if (!(c > 0.0)) return 0;
    if (c >= (double)dims) return dims - 1;
    return (uint32_t)c;
}

/* One piece (<= 9 vertices) into the current triangle's pieces. */
static rad_result rad__emit_one(rad__vox *vx, const double (*v)[3], int n, uint64_t key,
                                uint32_t tri)
{
    rad__tpiece *tp;
    double cen[3], area;
    area = rad__poly_area(v, n, vx->store ? cen : NULL);
    if (!(area > 0.0)) return RAD_OK;
    if (!vx->store && vx->counted + vx->pieces.len >= vx->count_cap) {
        vx->too_many = 1;
        return RAD_OK;
    }
    if (vx->store && vx->pieces.len >= RAD__VOX_MAX) return RAD_ERROR_LIMIT;
    if (!rad__vec_reserve(vx->hooks, &vx->pieces, 1)) return RAD_ERROR_OUT_OF_MEMORY;
    tp = (rad__tpiece *)vx->pieces.data + vx->pieces.len++;
    tp->key = key;
    tp->area = area;
    tp->tri = tri;
    tp->nv = (uint32_t)n;
    tp->vbegin = 0;
    tp->pad = 0;
    if (vx->store) {
        float *dst;
        int i;
        if (vx->verts.len / 3 + (size_t)n > RAD__VOX_MAX) return RAD_ERROR_LIMIT;
        if (!rad__vec_reserve(vx->hooks, &vx->verts, 3 * (size_t)n)) return RAD_ERROR_OUT_OF_MEMORY;
        tp->vbegin = (uint32_t)(vx->verts.len / 3);
        dst = (float *)vx->verts.data + vx->verts.len;
        for (i = 0; i < n; ++i) {
            dst[3 * i + 0] = (float)v[i][0];
            dst[3 * i + 1] = (float)v[i][1];
            dst[3 * i + 2] = (float)v[i][2];
        }
        vx->verts.len += 3 * (size_t)n;
        tp->cen[0] = cen[0];
        tp->cen[1] = cen[1];
        tp->cen[2] = cen[2];
    } else {
        tp->cen[0] = tp->cen[1] = tp->cen[2] = 0.0;
    }
    return RAD_OK;
}

static rad_result rad__emit(rad__vox *vx, const rad__poly *P, uint32_t i, uint32_t j, uint32_t k,
                            int cls, uint32_t tri)
{
    uint64_t cell = (uint64_t)i + (uint64_t)vx->dims[0] * ((uint64_t)j + (uint64_t)vx->dims[1] * k);
    uint64_t key = cell * 6u + (uint64_t)cls;
    rad_result r;
    int s;
    if (P->n < 3) return RAD_OK;
    if (P->n <= RAD__PIECE_MAXV) return rad__emit_one(vx, (const double(*)[3])P->v, P->n, key, tri);
    /* Rounding made more than 9 vertices: fan it into sub-polygons sharing vertex 0. */
    for (s = 1; s + 1 < P->n; s += RAD__PIECE_MAXV - 2) {
        double sub[RAD__PIECE_MAXV][3];
        int m = 1, q;
        memcpy(sub[0], P->v[0], sizeof sub[0]);
        for (q = s; q < P->n && m < RAD__PIECE_MAXV; ++q, ++m) memcpy(sub[m], P->v[q], sizeof sub[0]);
        if (m >= 3) {
            r = rad__emit_one(vx, (const double(*)[3])sub, m, key, tri);
            if (r) return r;
        }
    }
    return RAD_OK;
}

/* y slab loop then z slab loop for one x slab Px of the triangle. */
static rad_result rad__clip_yz(rad__vox *vx, const rad__poly *Px, uint32_t i, const uint32_t r0[3],
                               const uint32_t r1[3], int cls, uint32_t tri)
{
    rad__poly P, lo, hi, Q, qlo, qhi;
    double mn, mx;
    uint32_t j, j0, j1, k, k0, k1;
    int q;
    rad_result r;
    mn = mx = Px->v[0][1];
    for (q = 1; q < Px->n; ++q) {
        if (Px->v[q][1] < mn) mn = Px->v[q][1];
        if (Px->v[q][1] > mx) mx = Px->v[q][1];
    }
    j0 = rad__cell_of(mn, vx->org[1], vx->h, vx->dims[1]);
    j1 = rad__cell_of(mx, vx->org[1], vx->h, vx->dims[1]);
    if (j0 < r0[1]) j0 = r0[1];
    if (j1 > r1[1]) j1 = r1[1];
    if (j1 < j0) j1 = j0; /* rounding put a vertex a hair outside: keep the piece */
    P = *Px;
    for (j = j0; j <= j1; ++j) {
        const rad__poly *Pxy;
        if (j < j1) {
            rad__poly_split(&P, 1, vx->org[1] + (double)(j + 1) * vx->h, &lo, &hi);
            P = hi;
            Pxy = &lo;
        } else {
            Pxy = &P;
        }
        if (Pxy->n < 3) continue;
        mn = mx = Pxy->v[0][2];
        for (q = 1; q < Pxy->n; ++q) {
            if (Pxy->v[q][2] < mn) mn = Pxy->v[q][2];
            if (Pxy->v[q][2] > mx) mx = Pxy->v[q][2];
        }
        k0 = rad__cell_of(mn, vx->org[2], vx->h, vx->dims[2]);
        k1 = rad__cell_of(mx, vx->org[2], vx->h, vx->dims[2]);
        if (k0 < r0[2]) k0 = r0[2];
        if (k1 > r1[2]) k1 = r1[2];
        if (k1 < k0) k1 = k0;
        if (k0 == k1) {
            r = rad__emit(vx, Pxy, i, j, k0, cls, tri);
            if (r) return r;
            continue;
        }
        Q = *Pxy;
        for (k = k0; k <= k1; ++k) {
            if (k < k1) {
                rad__poly_split(&Q, 2, vx->org[2] + (double)(k + 1) * vx->h, &qlo, &qhi);
                Q = qhi;
                r = rad__emit(vx, &qlo, i, j, k, cls, tri);
            } else {
                r = rad__emit(vx, &Q, i, j, k, cls, tri);
            }
            if (r) return r;
            if (vx->too_many) return RAD_OK;
        }
        if (vx->too_many) return RAD_OK;
    }
    return RAD_OK;
}

/* All pieces of triangle t, then drops slivers and rescales so they sum to its area. */
static rad_result rad__voxelize_tri(rad__vox *vx, uint32_t t)
{
    const rad_scene *s = vx->scene;
    const float *tv = s->tri_verts + 9 * (size_t)t;
    rad__poly T, P, lo, hi;
    uint32_t r0[3], r1[3], i;
    size_t start = vx->store ? vx->pieces.len : 0, end, q, w, largest;
    double tri_area, kept, thr, scale;
    int cls = rad__tri_class(s->tri_normals + 3 * (size_t)t), a;
    rad_result r;

    if (!vx->store) vx->pieces.len = 0;
    T.n = 3;
    for (a = 0; a < 9; ++a) T.v[a / 3][a % 3] = (double)tv[a];
    for (a = 0; a < 3; ++a) {
        double mn = T.v[0][a], mx = T.v[0][a];
        if (T.v[1][a] < mn) mn = T.v[1][a];
        if (T.v[1][a] > mx) mx = T.v[1][a];
        if (T.v[2][a] < mn) mn = T.v[2][a];
        if (T.v[2][a] > mx) mx = T.v[2][a];
        r0[a] = rad__cell_of(mn, vx->org[a], vx->h, vx->dims[a]);
        r1[a] = rad__cell_of(mx, vx->org[a], vx->h, vx->dims[a]);
    }
    tri_area = rad__poly_area((const double(*)[3])T.v, 3, NULL);
    if (r0[0] == r1[0] && r0[1] == r1[1] && r0[2] == r1[2]) {
        /* the common case: the whole triangle in one cell */
        r = rad__emit(vx, &T, r0[0], r0[1], r0[2], cls, t);
    } else {
        P = T;
        r = RAD_OK;
        for (i = r0[0]; i <= r1[0] && !r && !vx->too_many; ++i) {
            if (i < r1[0]) {
                rad__poly_split(&P, 0, vx->org[0] + (double)(i + 1) * vx->h, &lo, &hi);
                P = hi;
                if (lo.n >= 3) r = rad__clip_yz(vx, &lo, i, r0, r1, cls, t);
            } else if (P.n >= 3) {
                r = rad__clip_yz(vx, &P, i, r0, r1, cls, t);
            }
        }
    }
    if (r) return r;
    if (vx->too_many) return RAD_OK;

    end = vx->pieces.len;
    if (end == start) return RAD_OK;
    {
        rad__tpiece *pc = (rad__tpiece *)vx->pieces.data;
        float *vv = (float *)vx->verts.data;
        size_t wv;
        largest = start;
        for (q = start + 1; q < end; ++q)
            if (pc[q].area > pc[largest].area) largest = q;
        thr = RAD__TINY_PIECE * vx->h * vx->h;
        kept = 0.0;
        for (q = start; q < end; ++q)
            if (pc[q].area >= thr || q == largest) kept += pc[q].area;
        scale = (kept > 0.0 && tri_area > 0.0) ? tri_area / kept : 1.0;
        w = start;
        wv = end > start ? (size_t)pc[start].vbegin * 3 : 0;
        for (q = start; q < end; ++q) {
            rad__tpiece x = pc[q];
            if (!(x.area >= thr || q == largest)) continue;
            x.area *= scale;
            if (vx->store) {
                if ((size_t)x.vbegin * 3 != wv)
                    memmove(vv + wv, vv + (size_t)x.vbegin * 3, (size_t)x.nv * 3 * sizeof(float));
                x.vbegin = (uint32_t)(wv / 3);
                wv += (size_t)x.nv * 3;
            }
            pc[w++] = x;
        }
        vx->pieces.len = w;
        if (vx->store) vx->verts.len = wv;
    }
    if (!vx->store) {
        /* keys only; neighbouring triangles often share cells, so skip repeats early */
        const rad__tpiece *pc = (const rad__tpiece *)vx->pieces.data;
        for (q = 0; q < vx->pieces.len; ++q) {
            rad__kv *kv = (rad__kv *)vx->keys.data;
            if (vx->keys.len && kv[vx->keys.len - 1].key == pc[q].key) continue;
            if (!rad__vec_reserve(vx->hooks, &vx->keys, 1)) return RAD_ERROR_OUT_OF_MEMORY;
            kv = (rad__kv *)vx->keys.data;
            kv[vx->keys.len].key = pc[q].key;
            kv[vx->keys.len].idx = 0;
            kv[vx->keys.len].pad = 0;
            vx->keys.len++;
        }
        vx->counted += vx->pieces.len;
        vx->pieces.len = 0;
    }
    return RAD_OK;
}

typedef struct rad__progress {
    rad_progress_fn fn;
    void *user;
} rad__progress;

static int rad__report(const rad__progress *pr, double f)
{
    return pr->fn ? pr->fn("voxelize", f, pr->user) : 0;
}

static rad_result rad__pass(rad__vox *vx, const rad__progress *pr, double f0, double f1)
{
    uint32_t t, T = vx->scene->tri_count;
    rad_result r;
    for (t = 0; t < T; ++t) {
        if ((t & 16383u) == 0 && rad__report(pr, f0 + (f1 - f0) * ((double)t / T)))
            return RAD_ERROR_CANCELLED;
        r = rad__voxelize_tri(vx, t);
        if (r) return r;
        if (vx->too_many) return RAD_OK;
    }
    return RAD_OK;
}

/* Number of patches at cell size h (SIZE_MAX: far too many, or a grid over the limits). */
static rad_result rad__count_at(rad__vox *vx, double h, const rad__progress *pr, double f0,
                                double f1, size_t *count, float *hf_out)
{
    float hf, org[3];
    rad_result r;
    size_t i, n;
    const rad__kv *kv;
    uint64_t maxkey;
    *count = (size_t)-1;
    r = rad__grid(vx->scene, h, &hf, org, vx->dims);
    *hf_out = hf;
    if (r == RAD_ERROR_LIMIT) return RAD_OK;
    if (r) return r;
    vx->h = (double)hf;
    for (i = 0; i < 3; ++i) vx->org[i] = (double)org[i];
    vx->store = 0;
    vx->pieces.len = vx->keys.len = 0;
    vx->counted = 0;
    vx->too_many = 0;
    r = rad__pass(vx, pr, f0, f1);
    if (r) return r;
    if (vx->too_many) return RAD_OK;
    maxkey = (uint64_t)vx->dims[0] * vx->dims[1] * vx->dims[2] * 6u;
    r = rad__radix_sort(vx->hooks, (rad__kv *)vx->keys.data, vx->keys.len, maxkey);
    if (r) return r;
    kv = (const rad__kv *)vx->keys.data;
    for (i = 0, n = 0; i < vx->keys.len; ++i)
        if (i == 0 || kv[i].key != kv[i - 1].key) n++;
    *count = n;
    return RAD_OK;
}

/* Cell size from the target patch count: n(h) ~ area / h^2, refined by counting passes
 * (power-law steps, safeguarded by bisection in log h once the target is bracketed). */
static rad_result rad__choose_h(rad__vox *vx, uint32_t target, const rad__progress *pr,
                                double *h_out)
{
    double h = sqrt(vx->scene->total_area / (double)target);
    double lo = 0.0, hi = HUGE_VAL, best_h = h, best_err = HUGE_VAL;
    int pass;
    size_t a, b;
    /* a counting pass gives up beyond this many pieces (h far too small); saturating */
    if (!rad__mul_size(8u, (size_t)vx->scene->tri_count, &a) || !rad__mul_size(256u, target, &b) ||
        !rad__add_size(a, b, &vx->count_cap) || !rad__add_size(vx->count_cap, 4096u, &vx->count_cap))
        vx->count_cap = (size_t)-1;
    for (pass = 0; pass < RAD__SEARCH_PASSES; ++pass) {
        size_t n;
        float hf;
        double err, g;
        double f0 = 0.4 * pass / RAD__SEARCH_PASSES, f1 = 0.4 * (pass + 1) / RAD__SEARCH_PASSES;
        rad_result r = rad__count_at(vx, h, pr, f0, f1, &n, &hf);
        if (r) return r;
        h = (double)hf;
        err = n == (size_t)-1 ? HUGE_VAL : fabs((double)n - (double)target) / (double)target;
        if (err < best_err) {
            best_err = err;
            best_h = h;
        }
        if (err <= RAD__SEARCH_TOL) break;
        if (n == (size_t)-1 || n > target) {
            lo = h;
            g = n == (size_t)-1 ? 2.0 * h : h * sqrt((double)n / (double)target);
            if (g > 4.0 * h) g = 4.0 * h;
        } else {
            hi = h;
            g = h * sqrt((double)(n ? n : 1) / (double)target);
            if (g < 0.25 * h) g = 0.25 * h;
        }
        if (lo > 0.0 && hi < HUGE_VAL && !(g > lo && g < hi)) g = sqrt(lo * hi);
        if ((float)g == (float)h) break;
        h = g;
    }
    if (best_err == HUGE_VAL) return RAD_ERROR_LIMIT;
    *h_out = best_h;
    return RAD_OK;
}

/* ------------------------------------------------------------ samples */
/* Sample points of one piece: k ~ spp * (piece share of the patch area), >= 1. k == 1: the
 * centroid; otherwise each fan triangle is split into m*m congruent sub-triangles with
 * m = round(sqrt(k * fan share)) >= 1, one sample at each centroid. The sample areas are the
 * piece area split in proportion, so they sum to it. Returns the count; writes when pos. */
static uint32_t rad__piece_samples(const float *pv, uint32_t nv, double area, double patch_area,
                                   uint32_t spp, const float *nrm, float *pos, float *snrm,
                                   float *sarea)
{
    double kd = patch_area > 0.0 ? (double)spp * area / patch_area : 1.0;
    double v[RAD__PIECE_MAXV][3], fa[RAD__PIECE_MAXV], G = 0.0, kept;
    uint32_t k = kd < 1.5 ? 1u : (uint32_t)(kd + 0.5), f, count = 0, i;
    for (i = 0; i < nv && i < RAD__PIECE_MAXV; ++i) {
        v[i][0] = pv[3 * i];
        v[i][1] = pv[3 * i + 1];
        v[i][2] = pv[3 * i + 2];
    }
    for (f = 1; f + 1 < nv; ++f) {
        double e1[3], e2[3], c[3];
        int q;
        for (q = 0; q < 3; ++q) {
            e1[q] = v[f][q] - v[0][q];
            e2[q] = v[f + 1][q] - v[0][q];
        }
        c[0] = e1[1] * e2[2] - e1[2] * e2[1];
        c[1] = e1[2] * e2[0] - e1[0] * e2[2];
        c[2] = e1[0] * e2[1] - e1[1] * e2[0];
        fa[f] = 0.5 * sqrt(RAD__DOT(c, c));
        G += fa[f];
    }
    /* fans from collinear vertices (a vertex on a cutting plane) get no sample */
    for (f = 1, kept = 0.0; f + 1 < nv; ++f) {
        if (!(fa[f] > 1e-9 * G)) fa[f] = 0.0;
        kept += fa[f];
    }
    G = kept;
    if (k == 1 || !(G > 0.0)) {
        if (pos) {
            double cen[3];
            rad__poly_area((const double(*)[3])v, (int)nv, cen);
            for (i = 0; i < 3; ++i) {
                pos[i] = (float)cen[i];
                snrm[i] = nrm[i];
            }
            sarea[0] = (float)area;
        }
        return 1;
    }
    for (f = 1; f + 1 < nv; ++f) {
        double share = fa[f] / G, mm = floor(sqrt((double)k * share) + 0.5), e1[3], e2[3], sa;
        uint32_t m = mm < 1.0 ? 1u : (uint32_t)mm, a, b;
        if (fa[f] == 0.0) continue;
        if (!pos) {
            count += m * m;
            continue;
        }
        for (i = 0; i < 3; ++i) {
            e1[i] = (v[f][i] - v[0][i]) / m;
            e2[i] = (v[f + 1][i] - v[0][i]) / m;
        }
        sa = area * share / ((double)m * m);
        for (a = 0; a < m; ++a) {
            for (b = 0; a + b < m; ++b) {
                int up;
                for (up = 0; up < 2; ++up) {
                    double oa = up ? 2.0 / 3.0 : 1.0 / 3.0;
                    if (up && a + b + 2 > m) continue; /* inverted triangles: a + b <= m - 2 */
                    for (i = 0; i < 3; ++i) {
                        pos[3 * count + i] = (float)(v[0][i] + (a + oa) * e1[i] + (b + oa) * e2[i]);
                        snrm[3 * count + i] = nrm[i];
                    }
                    sarea[count] = (float)sa;
                    count++;
                }
            }
        }
    }
    return count;
}

/* Samples of one patch. Pieces worth at least half a sample (spp * area / A >= 0.5) are
 * sampled on their own; smaller ones are pooled in order, one sample per sample's worth of
 * area at the centroid of the piece that completes it, carrying the pooled area. So a patch
 * made of hundreds of slivers (a finely meshed model) still gets about spp samples, and the
 * sample areas still sum to the patch area. Returns the count; writes when pos. */
static uint32_t rad__patch_samples(const rad__patches *P, const double *parea, uint32_t i, uint32_t spp,
                                   float *pos, float *snrm, float *sarea)
{
    double A = 0.0, acc_a = 0.0, acc_k = 0.0;
    uint32_t j, count = 0, last = UINT32_MAX;
    for (j = P->piece_begin[i]; j < P->piece_begin[i + 1]; ++j) A += parea[j];
    for (j = P->piece_begin[i]; j < P->piece_begin[i + 1]; ++j) {
        uint32_t v0 = P->piece_vbegin[j], nv = P->piece_vbegin[j + 1] - v0;
        double kd = A > 0.0 ? (double)spp * parea[j] / A : 1.0;
        if (kd >= 0.5) {
            count += rad__piece_samples(P->piece_verts + 3 * (size_t)v0, nv, parea[j], A, spp,
                                        P->piece_nrm + 3 * (size_t)j, pos ? pos + 3 * (size_t)count : NULL,
                                        pos ? snrm + 3 * (size_t)count : NULL, pos ? sarea + count : NULL);
            continue;
        }
        acc_a += parea[j];
        acc_k += kd;
        last = j;
        if (acc_k >= 1.0) {
            count += rad__piece_samples(P->piece_verts + 3 * (size_t)v0, nv, acc_a, acc_a, 1,
                                        P->piece_nrm + 3 * (size_t)j, pos ? pos + 3 * (size_t)count : NULL,
                                        pos ? snrm + 3 * (size_t)count : NULL, pos ? sarea + count : NULL);
            acc_a = acc_k = 0.0;
            last = UINT32_MAX;
        }
    }
    if (last != UINT32_MAX && acc_a > 0.0) {
        uint32_t v0 = P->piece_vbegin[last], nv = P->piece_vbegin[last + 1] - v0;
        count += rad__piece_samples(P->piece_verts + 3 * (size_t)v0, nv, acc_a, acc_a, 1,
                                    P->piece_nrm + 3 * (size_t)last, pos ? pos + 3 * (size_t)count : NULL,
                                    pos ? snrm + 3 * (size_t)count : NULL, pos ? sarea + count : NULL);
    }
    return count;
}

/* ------------------------------------------------------------ hidden-surface culling */
/* Surface that no ray from the open scene reaches gets no patch (the Cornell floor under the
 * blocks, faces inside closed objects, the backs of walls pressed against other walls).
 *
 * Test. A surface point x (normal n of its triangle) is hidden when every one of
 * RAD__CULL_RAYS rays from x + eps n over n's hemisphere (the normal itself, then a fixed
 * cosine-weighted spiral turned by a hash of the point, so the result is deterministic and
 * thread-independent) is blocked, where blocked means it hits a back face (ray direction .
 * triangle normal >= 0: it is inside a closed object) or any face closer than delta (a
 * coincident or touching surface). One ray that escapes the scene or reaches a front face
 * beyond delta makes x visible, so visible points cost about one ray; only hidden points pay
 * all of them. Surfaces that see the inside of one-sided open meshes over the whole
 * hemisphere would be culled too, which is why every ray must be blocked.
 *
 * Granularity. Each piece is cut by RAD__CULL_SUB x RAD__CULL_SUB sub-cells of its voxel along
 * the two axes other than its class axis and the centroid of each piece-sub-cell overlap is
 * tested. A piece whose sub-cells are all visible is kept as it is (so scenes without hidden
 * surface give exactly the patches they gave before); all hidden: dropped; mixed: replaced by
 * the piece clipped to rectangles of visible sub-cells (runs along u merged over equal runs
 * of consecutive v strips), so the patch area, centroid, albedo and samples describe only the
 * visible surface, to h / RAD__CULL_SUB at the boundary. */
#define RAD__CULL_SUB 8   /* 8 x 8 = 64 sub-cells: one uint64_t mask per piece */
#define RAD__CULL_RAYS 16

typedef struct rad__cull {
    const rad_scene *scene;
    const rad__vox *vx;
    uint64_t *occ, *vis; /* per piece: sub-cells holding part of it / those found visible */
    double eps, delta;
} rad__cull;

/* Sub-cell bounds of axis ax in the cell c of that axis: org + (c + s / SUB) h. */
static double rad__sub_plane(const rad__vox *vx, int ax, uint32_t c, int s)
{
    return vx->org[ax] + ((double)c + (double)s / RAD__CULL_SUB) * vx->h;
}

/* Sub-cell index (0..SUB-1) of coordinate x along ax, in cell c. */
static int rad__sub_index(const rad__vox *vx, int ax, uint32_t c, double x)
{
    double f = ((x - vx->org[ax]) / vx->h - (double)c) * RAD__CULL_SUB;
    if (!(f > 0.0)) return 0;
    if (f >= RAD__CULL_SUB - 1) return RAD__CULL_SUB - 1;
    return (int)f;
}

static void rad__piece_poly(const rad__vox *vx, const rad__tpiece *tp, rad__poly *P)
{
    const float *v = (const float *)vx->verts.data + 3 * (size_t)tp->vbegin;
    uint32_t i;
    P->n = (int)tp->nv;
    for (i = 0; i < tp->nv; ++i) {
        P->v[i][0] = v[3 * i];
        P->v[i][1] = v[3 * i + 1];
        P->v[i][2] = v[3 * i + 2];
    }
}

/* Keeps the part of P with lo <= x[ax] < hi. */
static void rad__poly_band(const rad__poly *P, int ax, double lo, double hi, rad__poly *out)
{
    rad__poly a, b;
    rad__poly_split(P, ax, lo, &a, &b);
    rad__poly_split(&b, ax, hi, out, &a);
}

static void rad__cell_coords(const rad__vox *vx, uint64_t key, uint32_t c[3])
{
    uint64_t cell = key / 6u;
    c[0] = (uint32_t)(cell % vx->dims[0]);
    c[1] = (uint32_t)((cell / vx->dims[0]) % vx->dims[1]);
    c[2] = (uint32_t)(cell / ((uint64_t)vx->dims[0] * vx->dims[1]));
}


/* 1 when some ray from x reaches open space or a front face (see the comment above). */
static int rad__point_open(const rad__cull *C, const double x[3], const float *n, uint32_t seed)
{
    const rad_scene *s = C->scene;
    double t1[3], t2[3], nd[3];
    double phi0 = (double)rad__hash32(seed) * (6.283185307179586 / 4294967296.0);
    float o[3], d[3];
    int r, k;
    nd[0] = n[0];
    nd[1] = n[1];
    nd[2] = n[2];
    rad__frame(nd, t1, t2);
    for (k = 0; k < 3; ++k) o[k] = (float)(x[k] + C->eps * n[k]);
    for (r = 0; r < RAD__CULL_RAYS; ++r) {
        float t, hu, hv;
        uint32_t tri;
        if (r == 0) {
            d[0] = n[0];
            d[1] = n[1];
            d[2] = n[2];
        } else {
            double u1 = ((double)r - 0.5) / (RAD__CULL_RAYS - 1), rad = sqrt(u1), z = sqrt(1.0 - u1);
            double phi = phi0 + 2.399963229728653 * r; /* golden angle */
            double cx = rad * cos(phi), cy = rad * sin(phi);
            for (k = 0; k < 3; ++k) d[k] = (float)(cx * t1[k] + cy * t2[k] + z * n[k]);
        }
        if (!rad__bvh_intersect(s->bvh, o, d, 0.0f, 3.4e38f, &t, &tri, &hu, &hv)) return 1;
        if ((double)t > C->delta && RAD__DOT(d, s->tri_normals + 3 * (size_t)tri) < 0.0) return 1;
    }
    return 0;
}

static void rad__cull_task(void *ctx, size_t begin, size_t end)
{
    const rad__cull *C = (const rad__cull *)ctx;
    const rad__vox *vx = C->vx;
    const rad__tpiece *pcs = (const rad__tpiece *)vx->pieces.data;
    double thr = RAD__TINY_PIECE * vx->h * vx->h;
    size_t q;
    for (q = begin; q < end; ++q) {
        const rad__tpiece *tp = &pcs[q];
        const float *n = C->scene->tri_normals + 3 * (size_t)tp->tri;
        int ax = (int)(tp->key % 6u) / 2, au = (ax + 1) % 3, av = (ax + 2) % 3, su, sv;
        uint32_t c[3];
        uint64_t occ = 0, vis = 0;
        rad__poly P, S, Q;
        int r0[2], r1[2], k;
        rad__piece_poly(vx, tp, &P);
        rad__cell_coords(vx, tp->key, c);
        /* only the sub-cells the piece's bounding box touches */
        for (k = 0; k < 2; ++k) {
            int axk = k ? av : au, i;
            double mn = P.v[0][axk], mx = mn;
            for (i = 1; i < P.n; ++i) {
                if (P.v[i][axk] < mn) mn = P.v[i][axk];
                if (P.v[i][axk] > mx) mx = P.v[i][axk];
            }
            r0[k] = rad__sub_index(vx, axk, c[axk], mn);
            r1[k] = rad__sub_index(vx, axk, c[axk], mx);
        }
        for (sv = r0[1]; sv <= r1[1]; ++sv) {
            double v0 = rad__sub_plane(vx, av, c[av], sv), v1 = rad__sub_plane(vx, av, c[av], sv + 1);
            /* the last strip takes everything above (pieces may poke out by rounding) */
            rad__poly_band(&P, av, sv ? v0 : -HUGE_VAL, sv + 1 < RAD__CULL_SUB ? v1 : HUGE_VAL, &S);
            if (S.n < 3) continue;
            for (su = r0[0]; su <= r1[0]; ++su) {
                double u0 = rad__sub_plane(vx, au, c[au], su), u1 = rad__sub_plane(vx, au, c[au], su + 1);
                double cen[3];
                uint64_t bit = (uint64_t)1 << (sv * RAD__CULL_SUB + su);
                rad__poly_band(&S, au, su ? u0 : -HUGE_VAL, su + 1 < RAD__CULL_SUB ? u1 : HUGE_VAL, &Q);
                if (Q.n < 3 || !(rad__poly_area((const double(*)[3])Q.v, Q.n, cen) > thr)) continue;
                occ |= bit;
                if (rad__point_open(C, cen, n, rad__hash32((uint32_t)q * 64u + (uint32_t)(sv * 8 + su)) ^ tp->tri))
                    vis |= bit;
            }
        }
        /* a piece too thin for any sub-cell (a sliver kept for its area) is kept */
        if (!occ) occ = vis = 1;
        C->occ[q] = occ;
        C->vis[q] = vis;
    }
}

/* Appends polygon Q (<= 9 vertices, area scaled by scale) as a piece of tp's patch. */
static rad_result rad__cull_emit1(rad__vox *vx, rad__vec *np, rad__vec *nv, const rad__tpiece *tp,
                                  const rad__poly *Q, double scale, double *kept)
{
    rad__tpiece *o;
    float *dst;
    double cen[3], area;
    int i;
    area = rad__poly_area((const double(*)[3])Q->v, Q->n, cen) * scale;
    if (!(area > 0.0)) return RAD_OK;
    if (np->len >= RAD__VOX_MAX || nv->len / 3 + (size_t)Q->n > RAD__VOX_MAX) return RAD_ERROR_LIMIT;
    if (!rad__vec_reserve(vx->hooks, np, 1) || !rad__vec_reserve(vx->hooks, nv, 3 * (size_t)Q->n))
        return RAD_ERROR_OUT_OF_MEMORY;
    o = (rad__tpiece *)np->data + np->len++;
    *o = *tp;
    o->area = area;
    o->nv = (uint32_t)Q->n;
    o->vbegin = (uint32_t)(nv->len / 3);
    for (i = 0; i < 3; ++i) o->cen[i] = cen[i];
    dst = (float *)nv->data + nv->len;
    for (i = 0; i < Q->n; ++i) {
        dst[3 * i] = (float)Q->v[i][0];
        dst[3 * i + 1] = (float)Q->v[i][1];
        dst[3 * i + 2] = (float)Q->v[i][2];
    }
    nv->len += 3 * (size_t)Q->n;
    *kept += area;
    return RAD_OK;
}

/* Q as pieces: a piece clipped by 4 more planes may have up to 13 vertices, so larger
 * polygons are fanned into sub-polygons sharing vertex 0 (as rad__emit does). */
static rad_result rad__cull_emit(rad__vox *vx, rad__vec *np, rad__vec *nv, const rad__tpiece *tp,
                                 const rad__poly *Q, double scale, double *kept)
{
    int s;
    if (Q->n < 3) return RAD_OK;
    if (Q->n <= RAD__PIECE_MAXV) return rad__cull_emit1(vx, np, nv, tp, Q, scale, kept);
    for (s = 1; s + 1 < Q->n; s += RAD__PIECE_MAXV - 2) {
        rad__poly sub;
        int q;
        rad_result r;
        sub.n = 1;
        memcpy(sub.v[0], Q->v[0], sizeof sub.v[0]);
        for (q = s; q < Q->n && sub.n < RAD__PIECE_MAXV; ++q) memcpy(sub.v[sub.n++], Q->v[q], sizeof sub.v[0]);
        if (sub.n >= 3) {
            r = rad__cull_emit1(vx, np, nv, tp, &sub, scale, kept);
            if (r) return r;
        }
    }
    return RAD_OK;
}

/* The visible part of a mixed piece: rectangles of visible sub-cells, clipped from it. */
static rad_result rad__cull_split(rad__vox *vx, rad__vec *np, rad__vec *nv, const rad__tpiece *tp,
                                  uint64_t vis, double *kept)
{
    int ax = (int)(tp->key % 6u) / 2, au = (ax + 1) % 3, av = (ax + 2) % 3, sv, s0, su;
    uint32_t c[3];
    unsigned row[RAD__CULL_SUB + 1];
    rad__poly P, S, Q;
    double a0, scale;
    rad_result r;
    rad__piece_poly(vx, tp, &P);
    rad__cell_coords(vx, tp->key, c);
    a0 = rad__poly_area((const double(*)[3])P.v, P.n, NULL);
    scale = a0 > 0.0 ? tp->area / a0 : 1.0; /* keeps the sliver compensation of the piece */
    for (sv = 0; sv < RAD__CULL_SUB; ++sv) row[sv] = (unsigned)((vis >> (sv * RAD__CULL_SUB)) & 0xFFu);
    row[RAD__CULL_SUB] = 0x100u; /* sentinel: differs from every row */
    for (s0 = 0, sv = 1; sv <= RAD__CULL_SUB; ++sv) {
        double v0, v1;
        if (row[sv] == row[s0]) continue;
        /* strips s0..sv-1 share one visibility row: one band, cut into its runs */
        v0 = s0 ? rad__sub_plane(vx, av, c[av], s0) : -HUGE_VAL;
        v1 = sv < RAD__CULL_SUB ? rad__sub_plane(vx, av, c[av], sv) : HUGE_VAL;
        if (row[s0]) {
            rad__poly_band(&P, av, v0, v1, &S);
            for (su = 0; su < RAD__CULL_SUB; ++su) {
                int e = su;
                if (!((row[s0] >> su) & 1u)) continue;
                while (e + 1 < RAD__CULL_SUB && ((row[s0] >> (e + 1)) & 1u)) e++;
                rad__poly_band(&S, au, su ? rad__sub_plane(vx, au, c[au], su) : -HUGE_VAL,
                               e + 1 < RAD__CULL_SUB ? rad__sub_plane(vx, au, c[au], e + 1) : HUGE_VAL, &Q);
                r = rad__cull_emit(vx, np, nv, tp, &Q, scale, kept);
                if (r) return r;
                su = e;
            }
        }
        s0 = sv;
    }
    return RAD_OK;
}

/* Culls vx's stored pieces in place and counts what went: patches (cell, class) that lose
 * all their surface, those that lose part of it, and the area. */
static rad_result rad__cull_pieces(rad__vox *vx, rad__patches *P)
{
    const rad_hooks *hooks = vx->hooks;
    const rad_scene *s = vx->scene;
    size_t pc = vx->pieces.len, q, g;
    rad__cull C;
    rad__vec np, nv;
    rad__kv *order = NULL;
    uint8_t *fate = NULL; /* 0 kept, 1 mixed, 2 dropped */
    double scale = 0.0, lost = 0.0;
    rad_result r = RAD_ERROR_OUT_OF_MEMORY;
    int a;
    memset(&np, 0, sizeof np);
    memset(&nv, 0, sizeof nv);
    np.elem = sizeof(rad__tpiece);
    nv.elem = sizeof(float);
    if (pc == 0 || !s->bvh) return RAD_OK;
    memset(&C, 0, sizeof C);
    C.scene = s;
    C.vx = vx;
    C.occ = (uint64_t *)rad__calloc(hooks, pc, sizeof(uint64_t));
    C.vis = (uint64_t *)rad__calloc(hooks, pc, sizeof(uint64_t));
    fate = (uint8_t *)rad__calloc(hooks, pc, 1);
    if (!C.occ || !C.vis || !fate) goto done;
    /* offsets in the scale of the coordinates, as the ray queries' own tolerances */
    for (a = 0; a < 3; ++a) {
        double m = fabs((double)s->bmin[a]) > fabs((double)s->bmax[a]) ? fabs((double)s->bmin[a])
                                                                      : fabs((double)s->bmax[a]);
        if (m > scale) scale = m;
    }
    C.eps = scale > 0.0 ? 1e-5 * scale : 1e-6;
    C.delta = 4.0 * C.eps;
    rad__parallel_for(hooks, rad__cull_task, &C, pc);

    for (q = 0; q < pc; ++q) {
        const rad__tpiece *tp = (const rad__tpiece *)vx->pieces.data + q;
        double kept = 0.0;
        if (C.vis[q] == C.occ[q]) {
            /* unchanged: copy as it is (area and centroid included) */
            if (!rad__vec_reserve(hooks, &np, 1) || !rad__vec_reserve(hooks, &nv, 3 * (size_t)tp->nv))
                goto done;
            ((rad__tpiece *)np.data)[np.len] = *tp;
            ((rad__tpiece *)np.data)[np.len].vbegin = (uint32_t)(nv.len / 3);
            memcpy((float *)nv.data + nv.len, (const float *)vx->verts.data + 3 * (size_t)tp->vbegin,
                   3 * (size_t)tp->nv * sizeof(float));
            np.len++;
            nv.len += 3 * (size_t)tp->nv;
            continue;
        }
        if (C.vis[q]) {
            r = rad__cull_split(vx, &np, &nv, tp, C.vis[q] & C.occ[q], &kept);
            if (r) goto done;
            fate[q] = 1;
        } else {
            fate[q] = 2;
        }
        lost += tp->area - kept;
    }
    /* patches that lost everything or a part: group the original pieces by key */
    order = (rad__kv *)rad__calloc(hooks, pc, sizeof *order);
    r = RAD_ERROR_OUT_OF_MEMORY;
    if (!order) goto done;
    for (q = 0; q < pc; ++q) {
        order[q].key = ((const rad__tpiece *)vx->pieces.data)[q].key;
        order[q].idx = (uint32_t)q;
    }
    r = rad__radix_sort(hooks, order, pc, (uint64_t)vx->dims[0] * vx->dims[1] * vx->dims[2] * 6u);
    if (r) goto done;
    for (q = 0; q < pc; q = g) {
        int any_kept = 0, any_lost = 0;
        for (g = q; g < pc && order[g].key == order[q].key; ++g) {
            uint8_t f = fate[order[g].idx];
            if (f != 2) any_kept = 1;
            if (f != 0) any_lost = 1;
        }
        if (!any_kept) P->culled_patches++;
        else if (any_lost) P->culled_partial++;
    }
    P->culled_area = lost;
    rad__vec_free(hooks, &vx->pieces);
    rad__vec_free(hooks, &vx->verts);
    vx->pieces = np;
    vx->verts = nv;
    memset(&np, 0, sizeof np);
    memset(&nv, 0, sizeof nv);
    r = RAD_OK;
done:
    rad__free(hooks, C.occ);
    rad__free(hooks, C.vis);
    rad__free(hooks, fate);
    rad__free(hooks, order);
    rad__vec_free(hooks, &np);
    rad__vec_free(hooks, &nv);
    return r;
}

/* ------------------------------------------------------------ public (internal) entry points */
void rad__patches_free(const rad_hooks *hooks, rad__patches *p)
{
    if (!p) return;
    rad__free(hooks, p->pos);
    rad__free(hooks, p->nrm);
    rad__free(hooks, p->area);
    rad__free(hooks, p->albedo);
    rad__free(hooks, p->emission);
    rad__free(hooks, p->cell);
    rad__free(hooks, p->axis);
    rad__free(hooks, p->piece_begin);
    rad__free(hooks, p->piece_vbegin);
    rad__free(hooks, p->piece_verts);
    rad__free(hooks, p->piece_nrm);
    rad__free(hooks, p->piece_tri);
    rad__free(hooks, p->sample_begin);
    rad__free(hooks, p->sample_pos);
    rad__free(hooks, p->sample_nrm);
    rad__free(hooks, p->sample_area);
    rad__free(hooks, p->key_sorted);
    rad__free(hooks, p->key_patch);
    rad__free(hooks, p->occupied);
    memset(p, 0, sizeof *p);
}

rad_result rad__patches_index(const rad_hooks *hooks, rad__patches *p)
{
    uint64_t cells, *ks = NULL;
    uint32_t *kp = NULL, i;
    uint8_t *occ = NULL;
    rad__kv *kv = NULL;
    rad_result r;
    if (!p || (p->n && (!p->cell || !p->axis))) return RAD_ERROR_INVALID_ARGUMENT;
    if (p->dims[0] == 0 || p->dims[1] == 0 || p->dims[2] == 0) return RAD_ERROR_FORMAT;
    cells = (uint64_t)p->dims[0] * p->dims[1] * p->dims[2];
    if (cells > RAD__CELL_MAX) return RAD_ERROR_LIMIT;
    for (i = 0; i < p->n; ++i)
        if (p->axis[i] > 5 || p->cell[i] >= cells) return RAD_ERROR_FORMAT;
    ks = (uint64_t *)rad__calloc(hooks, p->n, sizeof *ks);
    kp = (uint32_t *)rad__calloc(hooks, p->n, sizeof *kp);
    kv = (rad__kv *)rad__calloc(hooks, p->n, sizeof *kv);
    occ = (uint8_t *)rad__calloc(hooks, (size_t)((cells + 7) / 8), 1);
    r = RAD_ERROR_OUT_OF_MEMORY;
    if (!ks || !kp || !kv || !occ) goto fail;
    for (i = 0; i < p->n; ++i) {
        kv[i].key = (uint64_t)p->cell[i] * 6u + p->axis[i];
        kv[i].idx = i;
        kv[i].pad = 0;
    }
    r = rad__radix_sort(hooks, kv, p->n, cells * 6u);
    if (r) goto fail;
    for (i = 0; i < p->n; ++i) {
        if (i && kv[i].key == kv[i - 1].key) {
            r = RAD_ERROR_FORMAT; /* two patches for one (cell, axis) */
            goto fail;
        }
        ks[i] = kv[i].key;
        kp[i] = kv[i].idx;
        occ[p->cell[i] >> 3] |= (uint8_t)(1u << (p->cell[i] & 7u));
    }
    rad__free(hooks, kv);
    rad__free(hooks, p->key_sorted);
    rad__free(hooks, p->key_patch);
    rad__free(hooks, p->occupied);
    p->key_sorted = ks;
    p->key_patch = kp;
    p->occupied = occ;
    return RAD_OK;
fail:
    rad__free(hooks, ks);
    rad__free(hooks, kp);
    rad__free(hooks, kv);
    rad__free(hooks, occ);
    return r;
}

uint32_t rad__patches_find(const rad__patches *p, uint32_t x, uint32_t y, uint32_t z,
                           uint32_t axis)
{
    uint64_t key;
    uint32_t i;
    if (!p || !p->key_sorted || !p->key_patch || axis > 5 || x >= p->dims[0] || y >= p->dims[1] ||
        z >= p->dims[2])
        return UINT32_MAX;
    key = ((uint64_t)x + (uint64_t)p->dims[0] * ((uint64_t)y + (uint64_t)p->dims[1] * z)) * 6u + axis;
    i = rad__lower_bound(p->key_sorted, p->n, key);
    return (i < p->n && p->key_sorted[i] == key) ? p->key_patch[i] : UINT32_MAX;
}

rad_result rad__voxelize(const rad_scene *scene, const rad__voxelize_desc *desc, rad__patches *out)
{
    const rad_hooks *hooks;
    rad__vox vx;
    rad__patches P;
    rad__progress pr;
    rad__kv *order = NULL;
    double *parea = NULL, h;
    float hf;
    uint32_t t, spp, target, n, i;
    size_t pc, q;
    rad_result r;

    if (out) memset(out, 0, sizeof *out);
    if (!scene || !desc || !out) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(desc->voxel_size >= 0.0f) || !rad__isfinite(desc->voxel_size))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (scene->tri_count == 0 || !(scene->total_area > 0.0)) return RAD_ERROR_EMPTY_SCENE;
    if (!scene->tri_verts || !scene->tri_normals || !scene->tri_material || !scene->materials)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__isfinite(scene->total_area)) return RAD_ERROR_NONFINITE;
    for (i = 0; i < 3; ++i)
        if (!rad__isfinite(scene->bmin[i]) || !rad__isfinite(scene->bmax[i])) return RAD_ERROR_NONFINITE;
    for (t = 0; t < scene->tri_count; ++t)
        if (scene->tri_material[t] >= scene->material_count) return RAD_ERROR_BAD_INDEX;

    hooks = &scene->hooks;
    spp = desc->samples_per_patch ? desc->samples_per_patch : 1;
    target = desc->target_patches ? desc->target_patches : 1024;
    pr.fn = desc->progress;
    pr.user = desc->progress_user;
    memset(&vx, 0, sizeof vx);
    memset(&P, 0, sizeof P);
    vx.scene = scene;
    vx.hooks = hooks;
    vx.pieces.elem = sizeof(rad__tpiece);
    vx.verts.elem = sizeof(float);
    vx.keys.elem = sizeof(rad__kv);

    if (rad__report(&pr, 0.0)) return RAD_ERROR_CANCELLED;
    if (desc->voxel_size > 0.0f) {
        h = desc->voxel_size;
    } else {
        r = rad__choose_h(&vx, target, &pr, &h);
        if (r) goto fail;
    }
    rad__vec_free(hooks, &vx.keys);
    r = rad__grid(scene, h, &hf, P.origin, P.dims);
    if (r) goto fail;
    P.h = hf;
    vx.h = (double)hf;
    for (i = 0; i < 3; ++i) vx.org[i] = (double)P.origin[i];
    memcpy(vx.dims, P.dims, sizeof vx.dims);
    vx.store = 1;
    vx.pieces.len = 0;
    vx.too_many = 0;
    r = rad__pass(&vx, &pr, desc->voxel_size > 0.0f ? 0.0 : 0.4, 0.9);
    if (r) goto fail;
    if (desc->cull) {
        r = rad__cull_pieces(&vx, &P);
        if (r) goto fail;
        if (rad__report(&pr, 0.91)) {
            r = RAD_ERROR_CANCELLED;
            goto fail;
        }
    }

    /* group the pieces by key = cell*6 + class (stable: triangle order inside a patch) */
    pc = vx.pieces.len;
    if (pc == 0) {
        r = RAD_ERROR_EMPTY_SCENE;
        goto fail;
    }
    order = (rad__kv *)rad__calloc(hooks, pc, sizeof *order);
    r = RAD_ERROR_OUT_OF_MEMORY;
    if (!order) goto fail;
    {
        const rad__tpiece *tp = (const rad__tpiece *)vx.pieces.data;
        for (q = 0; q < pc; ++q) {
            order[q].key = tp[q].key;
            order[q].idx = (uint32_t)q;
            order[q].pad = 0;
        }
    }
    r = rad__radix_sort(hooks, order, pc, (uint64_t)P.dims[0] * P.dims[1] * P.dims[2] * 6u);
    if (r) goto fail;
    if (rad__report(&pr, 0.92)) {
        r = RAD_ERROR_CANCELLED;
        goto fail;
    }
    for (q = 0, n = 0; q < pc; ++q)
        if (q == 0 || order[q].key != order[q - 1].key) n++;

    P.n = n;
    P.piece_count = (uint32_t)pc;
    P.pos = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    P.nrm = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    P.area = (float *)rad__calloc(hooks, n, sizeof(float));
    P.albedo = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    P.emission = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    P.cell = (uint32_t *)rad__calloc(hooks, n, sizeof(uint32_t));
    P.axis = (uint8_t *)rad__calloc(hooks, n, 1);
    P.piece_begin = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof(uint32_t));
    P.piece_vbegin = (uint32_t *)rad__calloc(hooks, pc + 1, sizeof(uint32_t));
    P.piece_verts = (float *)rad__calloc(hooks, vx.verts.len, sizeof(float));
    P.piece_nrm = (float *)rad__calloc(hooks, pc, 3 * sizeof(float));
    P.piece_tri = (uint32_t *)rad__calloc(hooks, pc, sizeof(uint32_t));
    P.sample_begin = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof(uint32_t));
    parea = (double *)rad__calloc(hooks, pc, sizeof(double));
    r = RAD_ERROR_OUT_OF_MEMORY;
    if (!P.pos || !P.nrm || !P.area || !P.albedo || !P.emission || !P.cell || !P.axis ||
        !P.piece_begin || !P.piece_vbegin || !P.piece_verts || !P.piece_nrm || !P.piece_tri ||
        !P.sample_begin || !parea)
        goto fail;
    r = RAD_OK;

    /* pieces in patch order, and the area-weighted patch attributes (double sums) */
    {
        const rad__tpiece *tp = (const rad__tpiece *)vx.pieces.data;
        const float *tv = (const float *)vx.verts.data;
        double A = 0.0, c[3] = {0, 0, 0}, nn[3] = {0, 0, 0}, al[3] = {0, 0, 0}, em[3] = {0, 0, 0};
        uint32_t vpos = 0, pi = 0;
        for (q = 0; q < pc; ++q) {
            const rad__tpiece *x = &tp[order[q].idx];
            const float *tn = scene->tri_normals + 3 * (size_t)x->tri;
            const rad_material *m = &scene->materials[scene->tri_material[x->tri]];
            int k;
            if (q > 0 && order[q].key != order[q - 1].key) pi++;
            if (q == 0 || order[q].key != order[q - 1].key) {
                P.piece_begin[pi] = (uint32_t)q;
                P.cell[pi] = (uint32_t)(x->key / 6u);
                P.axis[pi] = (uint8_t)(x->key % 6u);
            }
            P.piece_vbegin[q] = vpos;
            memcpy(P.piece_verts + 3 * (size_t)vpos, tv + 3 * (size_t)x->vbegin,
                   (size_t)x->nv * 3 * sizeof(float));
            vpos += x->nv;
            memcpy(P.piece_nrm + 3 * q, tn, 3 * sizeof(float));
            P.piece_tri[q] = x->tri;
            parea[q] = x->area;
            A += x->area;
            for (k = 0; k < 3; ++k) {
                c[k] += x->area * x->cen[k];
                nn[k] += x->area * tn[k];
                al[k] += x->area * m->albedo[k];
                em[k] += x->area * m->emission[k];
            }
            if (q + 1 == pc || order[q + 1].key != order[q].key) {
                double len = sqrt(RAD__DOT(nn, nn));
                P.area[pi] = (float)A;
                for (k = 0; k < 3; ++k) {
                    P.pos[3 * pi + k] = (float)(c[k] / A);
                    P.nrm[3 * pi + k] = (float)(len > 0.0 ? nn[k] / len : 0.0);
                    P.albedo[3 * pi + k] = (float)(al[k] / A);
                    P.emission[3 * pi + k] = (float)(em[k] / A);
                    c[k] = nn[k] = al[k] = em[k] = 0.0;
                }
                if (!(len > 0.0)) P.nrm[3 * pi + P.axis[pi] / 2] = (P.axis[pi] & 1) ? -1.0f : 1.0f;
                A = 0.0;
            }
        }
        P.piece_begin[n] = (uint32_t)pc;
        P.piece_vbegin[pc] = vpos;
    }
    rad__free(hooks, order);
    order = NULL;
    rad__vec_free(hooks, &vx.pieces);
    rad__vec_free(hooks, &vx.verts);

    /* samples: count, then fill */
    {
        uint64_t total = 0;
        for (i = 0; i < n; ++i) {
            P.sample_begin[i] = (uint32_t)total;
            total += rad__patch_samples(&P, parea, i, spp, NULL, NULL, NULL);
            if (total > RAD__VOX_MAX) {
                r = RAD_ERROR_LIMIT;
                goto fail;
            }
        }
        P.sample_begin[n] = (uint32_t)total;
        P.sample_count = (uint32_t)total;
        r = RAD_ERROR_OUT_OF_MEMORY;
        P.sample_pos = (float *)rad__calloc(hooks, (size_t)total, 3 * sizeof(float));
        P.sample_nrm = (float *)rad__calloc(hooks, (size_t)total, 3 * sizeof(float));
        P.sample_area = (float *)rad__calloc(hooks, (size_t)total, sizeof(float));
        if (!P.sample_pos || !P.sample_nrm || !P.sample_area) goto fail;
        if (rad__report(&pr, 0.95)) {
            r = RAD_ERROR_CANCELLED;
            goto fail;
        }
        for (i = 0; i < n; ++i) {
            uint32_t s = P.sample_begin[i];
            rad__patch_samples(&P, parea, i, spp, P.sample_pos + 3 * (size_t)s, P.sample_nrm + 3 * (size_t)s,
                               P.sample_area + s);
        }
    }
    rad__free(hooks, parea);
    parea = NULL;

    r = rad__patches_index(hooks, &P);
    if (r) goto fail;
    if (rad__report(&pr, 1.0)) {
        r = RAD_ERROR_CANCELLED;
        goto fail;
    }
    *out = P;
    return RAD_OK;

fail:
    rad__free(hooks, order);
    rad__free(hooks, parea);
    rad__vec_free(hooks, &vx.pieces);
    rad__vec_free(hooks, &vx.verts);
    rad__vec_free(hooks, &vx.keys);
    rad__patches_free(hooks, &P);
    return r;
}

/* ------------------------------------------------------------ gather */
typedef struct rad__gpt {
    double x[3], n[3], tau;
} rad__gpt;

/* Patch j may inform point x when x lies within tau of j's plane (through its centroid,
 * along its normal). In front by more: j is a parallel surface behind x's surface (a floor
 * under a floor); behind by more: j faces away from x (the far side of a thin wall). Using
 * j's normal, not x's, keeps tilted shading normals from rejecting x's own surface. */
static int rad__usable(const rad__patches *p, uint32_t j, const rad__gpt *g)
{
    const float *q = p->pos + 3 * (size_t)j, *m = p->nrm + 3 * (size_t)j;
    double d = (g->x[0] - (double)q[0]) * m[0] + (g->x[1] - (double)q[1]) * m[1] +
               (g->x[2] - (double)q[2]) * m[2];
    return d >= -g->tau && d <= g->tau;
}

/* lower_bound for key, given that the answer is >= from (rows are visited in increasing key
 * order, so each search gallops forward from the previous one: a few steps, not log n). */
static uint32_t rad__gallop(const uint64_t *ks, uint32_t n, uint32_t from, uint64_t key)
{
    uint32_t lo, hi, step = 1;
    if (from == 0) return rad__lower_bound(ks, n, key); /* the first row: plain search */
    if (from >= n || ks[from] >= key) return from;
    lo = from; /* ks[lo] < key */
    while (step < n - lo && ks[lo + step] < key) {
        lo += step;
        step *= 2;
    }
    hi = step < n - lo ? lo + step : n; /* ks[hi] >= key or hi == n */
    lo += 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (ks[mid] < key) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* Nearest-patch searches around cell c, per class (bit d of mask = class d wanted):
 * ring 0 scans the 3x3 rows (y, z) around c over x in [c-2, c+2] and fills near->in (cells
 * within the 3x3x3 block) and near->all (within 5x5x5); ring 1 adds the 16 outer rows of
 * the 5x5x5 block to near->all. facing: instead of usable patches of the class, any patch
 * facing the way of x (nrm . n > 0), reported as class 0. */
typedef struct rad__near {
    uint32_t in[6], all[6];
    double din[6], dall[6];
} rad__near;

static void rad__near_init(rad__near *nr)
{
    int k;
    for (k = 0; k < 6; ++k) {
        nr->in[k] = nr->all[k] = UINT32_MAX;
        nr->din[k] = nr->dall[k] = HUGE_VAL;
    }
}

static void rad__near_put(uint32_t *best, double *bestd, uint32_t j, double dd)
{
    if (dd < *bestd || (dd == *bestd && j < *best)) {
        *bestd = dd;
        *best = j;
    }
}

static void rad__scan(const rad__patches *p, const int64_t c[3], int ring, unsigned mask, int facing,
                      const rad__gpt *g, rad__near *nr)
{
    int64_t y, z, x0 = c[0] - 2, x1 = c[0] + 2;
    uint32_t i = 0;
    if (x0 < 0) x0 = 0;
    if (x1 > (int64_t)p->dims[0] - 1) x1 = (int64_t)p->dims[0] - 1;
    if (x0 > x1) return;
    for (z = c[2] - 2; z <= c[2] + 2; ++z) {
        int zin = z >= c[2] - 1 && z <= c[2] + 1;
        if (z < 0 || z >= (int64_t)p->dims[2]) continue;
        for (y = c[1] - 2; y <= c[1] + 2; ++y) {
            int yzin = zin && y >= c[1] - 1 && y <= c[1] + 1;
            uint64_t row, lo, hi, b;
            if (y < 0 || y >= (int64_t)p->dims[1] || yzin != !ring) continue;
            row = (uint64_t)p->dims[0] * ((uint64_t)y + (uint64_t)p->dims[1] * (uint64_t)z);
            /* most rows of a block around a surface are empty: skip them by the bitset */
            for (b = row + (uint64_t)x0; b <= row + (uint64_t)x1; ++b)
                if ((p->occupied[b >> 3] >> (b & 7u)) & 1u) break;
            if (b > row + (uint64_t)x1) continue;
            lo = (row + (uint64_t)x0) * 6u;
            hi = (row + (uint64_t)x1) * 6u + 6u;
            for (i = rad__gallop(p->key_sorted, p->n, i, lo); i < p->n && p->key_sorted[i] < hi; ++i) {
                uint64_t key = p->key_sorted[i];
                uint32_t j = p->key_patch[i], d = facing ? 0u : (uint32_t)(key % 6u);
                int64_t dx = (int64_t)(key / 6u - row) - c[0];
                const float *q = p->pos + 3 * (size_t)j;
                double dd, e[3];
                if (facing ? !(RAD__DOT(p->nrm + 3 * (size_t)j, g->n) > 0.0)
                           : (!((mask >> d) & 1u) || !rad__usable(p, j, g)))
                    continue;
                e[0] = q[0] - g->x[0];
                e[1] = q[1] - g->x[1];
                e[2] = q[2] - g->x[2];
                dd = RAD__DOT(e, e);
                rad__near_put(&nr->all[d], &nr->dall[d], j, dd);
                if (yzin && dx >= -1 && dx <= 1) rad__near_put(&nr->in[d], &nr->din[d], j, dd);
            }
        }
    }
}

/* Edge extrapolation: a value for corner c of x's cell, which has no usable class-d patch (cj:
 * the usable patch per corner or UINT32_MAX; a = the class's axis). Dropping c would hold the
 * last patch's value flat past a surface's last patch centre (open edge, concave corner, base
 * of a block): too bright where light falls off into a corner. When c's partner along a has no
 * patch either (the surface ends, rather than a tilted one stepping into the other layer),
 * each in-plane neighbour corner n with a patch gives 2 v_n - v_f, f the usable patch one cell
 * beyond n, clamped per channel to [0.5, 1.5] v_n (a steep gradient must not run away); c takes
 * their mean. Returns 0 (c stays out) when none does. */
static int rad__edge_value(const rad__patches *p, const rad__gpt *g, const float *vals,
                           const int64_t i0[3], int a, uint32_t d, const uint32_t cj[8], int c,
                           double e[3])
{
    int b, k, m = 0;
    e[0] = e[1] = e[2] = 0.0;
    if (cj[c ^ (1 << a)] != UINT32_MAX) return 0;
    for (b = 0; b < 3; ++b) {
        int nb = c ^ (1 << b);
        int64_t q[3];
        uint32_t jn = cj[nb], jf;
        if (b == a || jn == UINT32_MAX) continue;
        /* n's cell (in the grid, since it holds a patch), then one step away from c */
        for (k = 0; k < 3; ++k) q[k] = i0[k] + ((nb >> k) & 1);
        q[b] += ((c >> b) & 1) ? -1 : 1;
        if (q[b] < 0 || q[b] >= (int64_t)p->dims[b]) continue;
        jf = rad__patches_find(p, (uint32_t)q[0], (uint32_t)q[1], (uint32_t)q[2], d);
        if (jf == UINT32_MAX || !rad__usable(p, jf, g)) continue;
        for (k = 0; k < 3; ++k) {
            double vn = vals[3 * (size_t)jn + k], vf = vals[3 * (size_t)jf + k];
            double t = 2.0 * vn - vf, lo = 0.5 * vn, hi = 1.5 * vn;
            if (lo > hi) { /* a negative value: keep the interval ordered */
                double sw = lo;
                lo = hi;
                hi = sw;
            }
            e[k] += t < lo ? lo : t > hi ? hi : t;
        }
        ++m;
    }
    if (!m) return 0;
    for (k = 0; k < 3; ++k) e[k] /= m;
    return 1;
}

void rad__patches_gather(const rad__patches *p, size_t count, const float *positions,
                         const float *normals, const float *patch_values, float *out)
{
    double h, inv_h, org[3];
    size_t s;
    if (!out) return;
    if (!p || !positions || !normals || !patch_values || p->n == 0 || !p->key_sorted ||
        !p->key_patch || !p->occupied || !p->pos || !p->nrm || !(p->h > 0.0f) ||
        !rad__isfinite(p->h)) {
        for (s = 0; s < 3 * count; ++s) out[s] = 0.0f;
        return;
    }
    h = (double)p->h;
    inv_h = 1.0 / h;
    org[0] = p->origin[0];
    org[1] = p->origin[1];
    org[2] = p->origin[2];
    for (s = 0; s < count; ++s) {
        rad__gpt g;
        uint32_t corner[8][6], at;
        rad__near nr;
        int64_t i0[3], cc[3];
        double f[3], len, acc[3] = {0, 0, 0}, wsum = 0.0;
        int a, ok = 1, dy, dz, c, scanned = 0;
        unsigned mask = 0;
        float *o = out + 3 * s;
        for (a = 0; a < 3; ++a) {
            double u;
            g.x[a] = positions[3 * s + a];
            g.n[a] = normals[3 * s + a];
            u = (g.x[a] - org[a]) * inv_h - 0.5;
            if (!rad__isfinite(u) || !rad__isfinite(g.n[a])) ok = 0;
            if (!ok) break;
            /* far outside the grid: clamp so the integer conversion stays defined */
            if (u < -8.0) u = -8.0;
            if (u > (double)p->dims[a] + 8.0) u = (double)p->dims[a] + 8.0;
            i0[a] = (int64_t)floor(u);
            f[a] = u - (double)i0[a];
            cc[a] = (int64_t)floor(u + 0.5); /* the cell containing x */
        }
        len = ok ? sqrt(RAD__DOT(g.n, g.n)) : 0.0;
        if (!(len > 0.0)) {
            o[0] = o[1] = o[2] = 0.0f;
            continue;
        }
        g.n[0] /= len;
        g.n[1] /= len;
        g.n[2] /= len;
        g.tau = RAD__GATHER_SLAB * h;
        for (a = 0; a < 3; ++a)
            if (g.n[a] != 0.0) mask |= 1u << (2 * a + (g.n[a] < 0.0 ? 1 : 0));

        /* the 8 surrounding cells: one search per (y, z) row, galloping forward */
        memset(corner, 0xFF, sizeof corner);
        at = 0;
        for (dz = 0; dz < 2; ++dz) {
            int64_t z = i0[2] + dz;
            if (z < 0 || z >= (int64_t)p->dims[2]) continue;
            for (dy = 0; dy < 2; ++dy) {
                int64_t y = i0[1] + dy, xa = i0[0], xb = i0[0] + 1;
                uint64_t row, lo, hi;
                uint32_t i;
                if (y < 0 || y >= (int64_t)p->dims[1]) continue;
                if (xa < 0) xa = 0;
                if (xb > (int64_t)p->dims[0] - 1) xb = (int64_t)p->dims[0] - 1;
                if (xa > xb) continue;
                row = (uint64_t)p->dims[0] * ((uint64_t)y + (uint64_t)p->dims[1] * (uint64_t)z);
                lo = (row + (uint64_t)xa) * 6u;
                hi = (row + (uint64_t)xb) * 6u + 6u;
                for (i = at = rad__gallop(p->key_sorted, p->n, at, lo); i < p->n && p->key_sorted[i] < hi; ++i) {
                    uint64_t key = p->key_sorted[i];
                    int64_t dx = (int64_t)(key / 6u - row) - i0[0];
                    corner[dx + 2 * dy + 4 * dz][key % 6u] = p->key_patch[i];
                }
            }
        }

        for (a = 0; a < 3; ++a) {
            double na = g.n[a], wd, num[3] = {0, 0, 0}, den = 0.0;
            uint32_t d, cj[8];
            if (na == 0.0) continue;
            d = (uint32_t)(2 * a + (na < 0.0 ? 1 : 0));
            wd = na * na;
            for (c = 0; c < 8; ++c) {
                uint32_t j = corner[c][d];
                cj[c] = (j != UINT32_MAX && rad__usable(p, j, &g)) ? j : UINT32_MAX;
            }
            for (c = 0; c < 8; ++c) {
                double w = ((c & 1) ? f[0] : 1.0 - f[0]) * ((c & 2) ? f[1] : 1.0 - f[1]) *
                           ((c & 4) ? f[2] : 1.0 - f[2]), e[3];
                if (cj[c] != UINT32_MAX) {
                    const float *v = patch_values + 3 * (size_t)cj[c];
                    e[0] = v[0];
                    e[1] = v[1];
                    e[2] = v[2];
                } else if (!rad__edge_value(p, &g, patch_values, i0, a, d, cj, c, e)) {
                    continue;
                }
                num[0] += w * e[0];
                num[1] += w * e[1];
                num[2] += w * e[2];
                den += w;
            }
            if (den > 0.0) {
                acc[0] += wd * num[0] / den;
                acc[1] += wd * num[1] / den;
                acc[2] += wd * num[2] / den;
                wsum += wd;
            } else {
                uint32_t j;
                /* the block scans serve every class of this point */
                if (scanned < 1) {
                    rad__near_init(&nr);
                    rad__scan(p, cc, 0, mask, 0, &g, &nr);
                    scanned = 1;
                }
                j = nr.in[d];
                if (j == UINT32_MAX) {
                    if (scanned < 2) rad__scan(p, cc, 1, mask, 0, &g, &nr);
                    scanned = 2;
                    j = nr.all[d];
                }
                if (j == UINT32_MAX) continue; /* class d has nothing here: drop it */
                acc[0] += wd * patch_values[3 * (size_t)j];
                acc[1] += wd * patch_values[3 * (size_t)j + 1];
                acc[2] += wd * patch_values[3 * (size_t)j + 2];
                wsum += wd;
            }
        }
        if (wsum > 0.0) {
            o[0] = (float)(acc[0] / wsum);
            o[1] = (float)(acc[1] / wsum);
            o[2] = (float)(acc[2] / wsum);
        } else {
            /* Last resort (x far from every patch plane, e.g. a very rough surface inside one
             * cell): the nearest patch nearby that faces the same way as x, else 0. */
            uint32_t j;
            rad__near_init(&nr);
            rad__scan(p, cc, 0, 0, 1, &g, &nr);
            j = nr.in[0];
            if (j == UINT32_MAX) {
                o[0] = o[1] = o[2] = 0.0f;
            } else {
                o[0] = patch_values[3 * (size_t)j];
                o[1] = patch_values[3 * (size_t)j + 1];
                o[2] = patch_values[3 * (size_t)j + 2];
            }
        }
    }
}
