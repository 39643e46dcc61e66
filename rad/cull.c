/* cull.c - hidden-surface culling at voxelization: pieces of surface that no ray from the
 * open scene reaches are dropped or cut down before the pieces are grouped into patches. */
#include "voxel.h"

#include <math.h>
#include <string.h>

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
 * polygons are fanned into sub-polygons sharing vertex 0 (as rad__vox_emit does). */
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
rad_result rad__cull_pieces(rad__vox *vx, rad__patches *P)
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
