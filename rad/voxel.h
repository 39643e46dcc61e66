/* voxel.h - private interface of the voxelizer's files: voxel.c (grid, clipping, patches),
 * samples.c (sample points), cull.c (hidden-surface culling) and gather.c (transfer back).
 * Nothing outside these four includes it. */
#ifndef RAD_VOXEL_H
#define RAD_VOXEL_H

#include "internal.h"

#define RAD__VOX_MAX 0x7FFFFFFFu        /* patches, pieces, piece vertices, samples */
#define RAD__PIECE_MAXV 9                /* a triangle clipped to a box: 3 + 6 vertices */
#define RAD__POLY_CAP 32                 /* working polygons; > 9 only through rounding */
#define RAD__TINY_PIECE 1e-12            /* pieces below this * h^2 are slivers from rounding */

/* ------------------------------------------------------------ growable arrays */
typedef struct rad__vec {
    void *data;
    size_t len, cap, elem;
} rad__vec;

/* Room for extra more elements (doubling); 0 on overflow or out of memory. */
int rad__vec_reserve(const rad_hooks *hooks, rad__vec *v, size_t extra);
void rad__vec_free(const rad_hooks *hooks, rad__vec *v);

/* ------------------------------------------------------------ stable radix sort */
typedef struct rad__kv {
    uint64_t key;
    uint32_t idx, pad;
} rad__kv;

/* LSD radix on the bytes that maxkey uses; stable, so equal keys keep their input order. */
rad_result rad__radix_sort(const rad_hooks *hooks, rad__kv *a, size_t n, uint64_t maxkey);
/* First index with ks[i] >= key in the ascending ks[0..n). */
uint32_t rad__lower_bound(const uint64_t *ks, uint32_t n, uint64_t key);

/* ------------------------------------------------------------ polygons */
typedef struct rad__poly {
    int n;
    double v[RAD__POLY_CAP][3];
} rad__poly;

/* Splits in by the plane x[axis] = X into lo (x < X) and hi (x >= X). */
void rad__poly_split(const rad__poly *in, int axis, double X, rad__poly *lo, rad__poly *hi);
/* Area (0.5 |sum of fan cross products|) and, when cen, area-weighted centroid of a planar
 * polygon. */
double rad__poly_area(const double (*v)[3], int n, double cen[3]);

/* ------------------------------------------------------------ the voxelizer's state */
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

/* Culls vx's stored pieces in place (cull.c) and counts what went in P->culled_*. */
rad_result rad__cull_pieces(rad__vox *vx, rad__patches *P);
/* Sample points of patch i (samples.c) from its pieces (parea: their areas), about spp of
 * them. Returns the count; writes pos, snrm, sarea when pos is not NULL. */
uint32_t rad__patch_samples(const rad__patches *P, const double *parea, uint32_t i, uint32_t spp,
                            float *pos, float *snrm, float *sarea);

#endif /* RAD_VOXEL_H */
