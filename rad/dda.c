/* dda.c - approximate segment visibility through the voxel occupancy grid (3D-DDA,
 * Amanatides & Woo 1987). Needs no triangles: only p->occupied, p->origin, p->h, p->dims.
 *
 * Rule. Let L = |to - from|, C_f / C_t the cells containing from / to (floor of
 * (x - origin) / h, not clamped). When C_f and C_t are equal or neighbours (every
 * coordinate differs by <= 1) the segment is never blocked. Otherwise the segment, clipped to the grid box, is walked cell by
 * cell; a visited cell C, crossed for parameters [t0, t1] of from + t (to - from), blocks
 * when it is occupied and none of these holds:
 *   1. C == C_f or C == C_t (the endpoints' own surfaces);
 *   2. C is one of the 26 neighbours of C_f (max |coordinate difference| == 1) and the
 *      segment enters C within one cell size of from: t0 * L < h;
 *   3. C is one of the 26 neighbours of C_t and the segment leaves C within one cell size
 *      of to: (1 - t1) * L < h.
 * Rules 2-3 exist because a surface point near a cell face or in a corner shares the
 * neighbouring cells with the adjoining surfaces (a floor next to a wall); limiting them
 * to one cell of travel keeps a wall more than a cell away from blocking as it should.
 *
 * Refinement when the patch lookup is present (p->key_sorted, as after rad__voxelize):
 * an occupied cell other than the endpoint cells blocks only when the segment crosses the
 * plane of one of the cell's patches (centroid, normal) inside that cell, from one side to
 * the other by more than 1e-3 h, within a disc of about the patch's area around its
 * centroid (r^2 <= 0.6 A + 0.01 h^2). A floor then no longer blocks the grazing rays that run
 * above it through its own cell layer, while walls, blocks and thin partitions still do. */
#include "internal.h"

#include <float.h>
#include <math.h>

static int rad__dda_occ(const rad__patches *p, int64_t x, int64_t y, int64_t z)
{
    uint64_t bit = (uint64_t)x + (uint64_t)p->dims[0] * ((uint64_t)y + (uint64_t)p->dims[1] * (uint64_t)z);
    return (p->occupied[bit >> 3] >> (bit & 7u)) & 1u;
}

static int64_t rad__dda_cell(double x, double origin, double h)
{
    double c = floor((x - origin) / h);
    /* keep far-away points representable; anything this far is outside any grid anyway */
    if (c < -1e15) c = -1e15;
    if (c > 1e15) c = 1e15;
    return (int64_t)c;
}

static int rad__dda_neighbour(const int64_t a[3], const int64_t b[3])
{
    int k;
    for (k = 0; k < 3; ++k) {
        int64_t d = a[k] - b[k];
        if (d < -1 || d > 1) return 0;
    }
    return 1;
}

/* Does the piece [t0, t1] of from + t d cross the plane of a patch of cell c? */
static int rad__dda_crosses(const rad__patches *p, const int64_t c[3], const double f[3], const double d[3],
                            double t0, double t1)
{
    uint32_t a;
    double eps = 1e-3 * (double)p->h;
    for (a = 0; a < 6; ++a) {
        uint32_t j = rad__patches_find(p, (uint32_t)c[0], (uint32_t)c[1], (uint32_t)c[2], a);
        const float *pc, *pn;
        double d0 = 0.0, d1 = 0.0;
        int k;
        if (j == UINT32_MAX) continue;
        pc = p->pos + 3 * (size_t)j;
        pn = p->nrm + 3 * (size_t)j;
        for (k = 0; k < 3; ++k) {
            d0 += (f[k] + t0 * d[k] - pc[k]) * pn[k];
            d1 += (f[k] + t1 * d[k] - pc[k]) * pn[k];
        }
        if ((d0 > eps && d1 < -eps) || (d0 < -eps && d1 > eps)) {
            /* Only near the patch's actual surface: within a disc of about its area around
             * the centroid, not the plane's whole extent through the cell (block corners). */
            double tc = t0 + (t1 - t0) * d0 / (d0 - d1), r2 = 0.0;
            for (k = 0; k < 3; ++k) {
                double x = f[k] + tc * d[k] - pc[k];
                r2 += x * x;
            }
            if (r2 <= 0.6 * (double)p->area[j] + 0.01 * (double)p->h * p->h) return 1;
        }
    }
    return 0;
}

static int rad__dda_segment(const rad__patches *p, const float *from, const float *to)
{
    double f[3], d[3], h = (double)p->h, L, ta = 0.0, tb = 1.0;
    double tmax[3], tdelta[3], t0;
    int64_t cf[3], ct[3], c[3], dims[3];
    int step[3], k, planes;
    uint64_t guard;

    for (k = 0; k < 3; ++k) {
        f[k] = from[k];
        d[k] = (double)to[k] - from[k];
        dims[k] = p->dims[k];
        if (!(f[k] == f[k]) || !(d[k] == d[k])) return 0;
    }
    L = sqrt(RAD__DOT(d, d));
    if (!(L > 0.0) || !(L <= DBL_MAX)) return 0;
    for (k = 0; k < 3; ++k) {
        cf[k] = rad__dda_cell(f[k], p->origin[k], h);
        ct[k] = rad__dda_cell((double)to[k], p->origin[k], h);
    }
    planes = p->key_sorted && p->key_patch && p->pos && p->nrm;
    if (!planes && rad__dda_neighbour(cf, ct)) return 0; /* every cell visited is rule 1 or 2/3-adjacent */

    /* clip [0,1] to the grid box */
    for (k = 0; k < 3; ++k) {
        double lo = p->origin[k], hi = p->origin[k] + (double)dims[k] * h;
        if (d[k] == 0.0) {
            if (f[k] < lo || f[k] >= hi) return 0;
        } else {
            double a = (lo - f[k]) / d[k], b = (hi - f[k]) / d[k];
            if (a > b) {
                double s = a;
                a = b;
                b = s;
            }
            if (a > ta) ta = a;
            if (b < tb) tb = b;
        }
    }
    if (!(ta < tb)) return 0;

    /* start cell: at the entry point, clamped into the grid against rounding */
    for (k = 0; k < 3; ++k) {
        double x = f[k] + ta * d[k];
        c[k] = ta > 0.0 ? rad__dda_cell(x, p->origin[k], h) : cf[k];
        if (c[k] < 0) c[k] = 0;
        if (c[k] >= dims[k]) c[k] = dims[k] - 1;
        if (d[k] > 0.0) {
            step[k] = 1;
            tmax[k] = (p->origin[k] + (double)(c[k] + 1) * h - f[k]) / d[k];
            tdelta[k] = h / d[k];
        } else if (d[k] < 0.0) {
            step[k] = -1;
            tmax[k] = (p->origin[k] + (double)c[k] * h - f[k]) / d[k];
            tdelta[k] = -h / d[k];
        } else {
            step[k] = 0;
            tmax[k] = DBL_MAX;
            tdelta[k] = DBL_MAX;
        }
    }

    t0 = ta;
    /* each step leaves a cell through a face: at most the sum of the dims, plus slack */
    guard = (uint64_t)dims[0] + (uint64_t)dims[1] + (uint64_t)dims[2] + 3u;
    while (guard--) {
        int a = tmax[0] < tmax[1] ? (tmax[0] < tmax[2] ? 0 : 2) : (tmax[1] < tmax[2] ? 1 : 2);
        double t1 = tmax[a] < tb ? tmax[a] : tb;
        if (rad__dda_occ(p, c[0], c[1], c[2])) {
            int own = (c[0] == cf[0] && c[1] == cf[1] && c[2] == cf[2]) ||
                      (c[0] == ct[0] && c[1] == ct[1] && c[2] == ct[2]);
            if (planes) {
                if (!own && rad__dda_crosses(p, c, f, d, t0, t1)) return 1;
            } else {
                int skip = own || (rad__dda_neighbour(c, cf) && t0 * L < h) ||
                           (rad__dda_neighbour(c, ct) && (1.0 - t1) * L < h);
                if (!skip) return 1;
            }
        }
        if (tmax[a] >= tb) break;
        c[a] += step[a];
        if (c[a] < 0 || c[a] >= dims[a]) break;
        t0 = tmax[a];
        tmax[a] += tdelta[a];
    }
    return 0;
}

void rad__dda_segments_occluded(void *user, size_t count, const float *from, const float *to,
                                uint8_t *blocked)
{
    const rad__patches *p = (const rad__patches *)user;
    size_t i;
    int ok = p && p->occupied && p->h > 0.0f && p->dims[0] && p->dims[1] && p->dims[2];
    for (i = 0; i < count; ++i)
        blocked[i] = ok ? (uint8_t)rad__dda_segment(p, from + 3 * i, to + 3 * i) : 0;
}
