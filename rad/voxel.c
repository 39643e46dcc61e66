/* voxel.c - the simplified scene (paper section 3, preprocessing step 1): the triangles are
 * voxelized into patches, one per (voxel, axis direction) that holds surface. Sample points
 * are in samples.c, hidden-surface culling in cull.c, the transfer back to surface points in
 * gather.c; voxel.h is their shared interface.
 *
 * Voxelization. Every triangle is cut into convex pieces by the grid planes (slab by slab
 * along x, then y, then z; each cut is a Sutherland-Hodgman split in double that hands the
 * same intersection point to both sides, so the pieces partition the triangle exactly and
 * a triangle lying on a grid plane goes to one cell only: d >= 0 counts as "above").
 * A piece belongs to the class of its triangle's dominant normal component. Pieces below
 * RAD__TINY_PIECE * h^2 are dropped and their area given back to the triangle's other
 * pieces, so the patch areas still sum to the scene's area. */
#include "voxel.h"

#include <math.h>
#include <string.h>

#define RAD__CELL_MAX (0x7FFFFFFFu / 6u) /* keys cell*6+axis stay below 2^31 (as .radb expects) */
#define RAD__SEARCH_PASSES 12            /* counting passes when h is chosen from a target */
#define RAD__SEARCH_TOL 0.05             /* stop when the count is this close to the target */

/* ------------------------------------------------------------ growable arrays */
int rad__vec_reserve(const rad_hooks *hooks, rad__vec *v, size_t extra)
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

void rad__vec_free(const rad_hooks *hooks, rad__vec *v)
{
    rad__free(hooks, v->data);
    v->data = NULL;
    v->len = v->cap = 0;
}

/* ------------------------------------------------------------ stable radix sort */
/* LSD radix on the bytes that maxkey uses; stable, so equal keys keep their input order. */
rad_result rad__radix_sort(const rad_hooks *hooks, rad__kv *a, size_t n, uint64_t maxkey)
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
uint32_t rad__lower_bound(const uint64_t *ks, uint32_t n, uint64_t key)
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
void rad__poly_split(const rad__poly *in, int axis, double X, rad__poly *lo, rad__poly *hi)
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
double rad__poly_area(const double (*v)[3], int n, double cen[3])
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

static rad_result rad__vox_emit(rad__vox *vx, const rad__poly *P, uint32_t i, uint32_t j, uint32_t k,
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
            r = rad__vox_emit(vx, Pxy, i, j, k0, cls, tri);
            if (r) return r;
            continue;
        }
        Q = *Pxy;
        for (k = k0; k <= k1; ++k) {
            if (k < k1) {
                rad__poly_split(&Q, 2, vx->org[2] + (double)(k + 1) * vx->h, &qlo, &qhi);
                Q = qhi;
                r = rad__vox_emit(vx, &qlo, i, j, k, cls, tri);
            } else {
                r = rad__vox_emit(vx, &Q, i, j, k, cls, tri);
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
        r = rad__vox_emit(vx, &T, r0[0], r0[1], r0[2], cls, t);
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

static int rad__vox_report(const rad__progress *pr, double f)
{
    return pr->fn ? pr->fn("voxelize", f, pr->user) : 0;
}

static rad_result rad__pass(rad__vox *vx, const rad__progress *pr, double f0, double f1)
{
    uint32_t t, T = vx->scene->tri_count;
    rad_result r;
    for (t = 0; t < T; ++t) {
        if ((t & 16383u) == 0 && rad__vox_report(pr, f0 + (f1 - f0) * ((double)t / T)))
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
    rad__free(hooks, p->mat_begin);
    rad__free(hooks, p->mat_id);
    rad__free(hooks, p->mat_frac);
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

    if (rad__vox_report(&pr, 0.0)) return RAD_ERROR_CANCELLED;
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
        if (rad__vox_report(&pr, 0.91)) {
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
    if (rad__vox_report(&pr, 0.92)) {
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
        if (rad__vox_report(&pr, 0.95)) {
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
    if (rad__vox_report(&pr, 1.0)) {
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
