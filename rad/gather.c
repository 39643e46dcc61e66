/* gather.c - the transfer back to the original mesh (rad_bake_gather's engine): values on
 * patches interpolated at arbitrary surface points.
 *
 * The "ambient cube", for a point x with unit normal n:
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
#include "voxel.h"

#include <math.h>
#include <string.h>

/* A point takes a patch only when it lies within this many h of the patch's plane (see
 * rad__usable). Not much smaller: on a curved object of radius ~h the points of a patch's own
 * surface lie up to ~0.3 h off the plane through its centroid. */
#define RAD__GATHER_SLAB 0.5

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

/* ------------------------------------------------------------ gather weights */
/* The same interpolation as rad__patches_gather for one point, as weights: out_c =
 * sum_t w[3t + c] * patch_values[3 idx[t] + c] (terms may repeat a patch). The gather is linear
 * in the values except the edge extrapolation's clamp to [0.5, 1.5] v_n: per channel, the
 * clamp's branch is the one the reference values (3n) take, or the unclamped 2 v_n - v_f when
 * reference is NULL. Returns the term count (<= RAD__GATHER_MAX_TERMS). */
static void rad__gw_put(uint32_t *idx, float *w, size_t *nt, uint32_t j, const double wc[3])
{
    idx[*nt] = j;
    w[3 * *nt] = (float)wc[0];
    w[3 * *nt + 1] = (float)wc[1];
    w[3 * *nt + 2] = (float)wc[2];
    (*nt)++;
}

size_t rad__patches_gather_weights(const rad__patches *p, const float position[3], const float normal[3],
                                   const float *reference, uint32_t *idx, float *w)
{
    double h, inv_h;
    rad__gpt g;
    uint32_t corner[8][6], at = 0, dterm_j[3][8 * 4];
    double dterm_w[3][8 * 4][3], dden[3], dwd[3], wsum = 0.0, len;
    size_t dn[3] = {0, 0, 0}, nt = 0, t;
    int64_t i0[3], cc[3];
    double f[3];
    int a, ok = 1, dy, dz, c, scanned = 0, k, cls_used[3] = {0, 0, 0};
    uint32_t cls_near[3] = {UINT32_MAX, UINT32_MAX, UINT32_MAX};
    unsigned mask = 0;
    rad__near nr;
    if (!p || p->n == 0 || !p->key_sorted || !p->key_patch || !p->occupied || !p->pos || !p->nrm ||
        !(p->h > 0.0f) || !rad__isfinite(p->h))
        return 0;
    h = (double)p->h;
    inv_h = 1.0 / h;
    for (a = 0; a < 3; ++a) {
        double u;
        g.x[a] = position[a];
        g.n[a] = normal[a];
        u = (g.x[a] - (double)p->origin[a]) * inv_h - 0.5;
        if (!rad__isfinite(u) || !rad__isfinite(g.n[a])) ok = 0;
        if (!ok) break;
        if (u < -8.0) u = -8.0;
        if (u > (double)p->dims[a] + 8.0) u = (double)p->dims[a] + 8.0;
        i0[a] = (int64_t)floor(u);
        f[a] = u - (double)i0[a];
        cc[a] = (int64_t)floor(u + 0.5);
    }
    len = ok ? sqrt(RAD__DOT(g.n, g.n)) : 0.0;
    if (!(len > 0.0)) return 0;
    g.n[0] /= len;
    g.n[1] /= len;
    g.n[2] /= len;
    g.tau = RAD__GATHER_SLAB * h;
    for (a = 0; a < 3; ++a)
        if (g.n[a] != 0.0) mask |= 1u << (2 * a + (g.n[a] < 0.0 ? 1 : 0));
    memset(corner, 0xFF, sizeof corner);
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
        double na = g.n[a];
        uint32_t d, cj[8];
        dden[a] = 0.0;
        dwd[a] = 0.0;
        if (na == 0.0) continue;
        d = (uint32_t)(2 * a + (na < 0.0 ? 1 : 0));
        dwd[a] = na * na;
        for (c = 0; c < 8; ++c) {
            uint32_t j = corner[c][d];
            cj[c] = (j != UINT32_MAX && rad__usable(p, j, &g)) ? j : UINT32_MAX;
        }
        for (c = 0; c < 8; ++c) {
            double wc = ((c & 1) ? f[0] : 1.0 - f[0]) * ((c & 2) ? f[1] : 1.0 - f[1]) * ((c & 4) ? f[2] : 1.0 - f[2]);
            if (cj[c] != UINT32_MAX) {
                dterm_j[a][dn[a]] = cj[c];
                dterm_w[a][dn[a]][0] = dterm_w[a][dn[a]][1] = dterm_w[a][dn[a]][2] = wc;
                dn[a]++;
                dden[a] += wc;
                continue;
            }
            /* rad__edge_value as weights */
            if (cj[c ^ (1 << a)] != UINT32_MAX) continue;
            {
                int b, m = 0;
                size_t first = dn[a];
                for (b = 0; b < 3; ++b) {
                    int nb = c ^ (1 << b);
                    int64_t q[3];
                    uint32_t jn = cj[nb], jf;
                    if (b == a || jn == UINT32_MAX) continue;
                    for (k = 0; k < 3; ++k) q[k] = i0[k] + ((nb >> k) & 1);
                    q[b] += ((c >> b) & 1) ? -1 : 1;
                    if (q[b] < 0 || q[b] >= (int64_t)p->dims[b]) continue;
                    jf = rad__patches_find(p, (uint32_t)q[0], (uint32_t)q[1], (uint32_t)q[2], d);
                    if (jf == UINT32_MAX || !rad__usable(p, jf, &g)) continue;
                    dterm_j[a][dn[a]] = jn;
                    dterm_j[a][dn[a] + 1] = jf;
                    for (k = 0; k < 3; ++k) {
                        double wn = 2.0, wf = -1.0;
                        if (reference) {
                            double vn = reference[3 * (size_t)jn + k], vf = reference[3 * (size_t)jf + k];
                            double tv = 2.0 * vn - vf, lo = 0.5 * vn, hi = 1.5 * vn;
                            if (lo > hi) {
                                double sw = lo;
                                lo = hi;
                                hi = sw;
                            }
                            if (tv < lo) wn = lo == 0.5 * vn ? 0.5 : 1.5, wf = 0.0;
                            else if (tv > hi) wn = hi == 1.5 * vn ? 1.5 : 0.5, wf = 0.0;
                        }
                        dterm_w[a][dn[a]][k] = wn;
                        dterm_w[a][dn[a] + 1][k] = wf;
                    }
                    dn[a] += 2;
                    ++m;
                }
                if (!m) continue;
                for (t = first; t < dn[a]; ++t)
                    for (k = 0; k < 3; ++k) dterm_w[a][t][k] *= wc / m;
                dden[a] += wc;
            }
        }
        if (dden[a] > 0.0) {
            cls_used[a] = 1;
            wsum += dwd[a];
        } else {
            uint32_t j;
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
            if (j == UINT32_MAX) continue;
            cls_near[a] = j;
            cls_used[a] = 2;
            wsum += dwd[a];
        }
    }
    if (wsum > 0.0) {
        for (a = 0; a < 3; ++a) {
            if (cls_used[a] == 1) {
                double s = dwd[a] / wsum / dden[a];
                for (t = 0; t < dn[a]; ++t) {
                    double wc[3];
                    for (k = 0; k < 3; ++k) wc[k] = s * dterm_w[a][t][k];
                    rad__gw_put(idx, w, &nt, dterm_j[a][t], wc);
                }
            } else if (cls_used[a] == 2) {
                double wc[3];
                wc[0] = wc[1] = wc[2] = dwd[a] / wsum;
                rad__gw_put(idx, w, &nt, cls_near[a], wc);
            }
        }
    } else {
        uint32_t j;
        rad__near_init(&nr);
        rad__scan(p, cc, 0, 0, 1, &g, &nr);
        j = nr.in[0];
        if (j != UINT32_MAX) {
            double wc[3] = {1.0, 1.0, 1.0};
            rad__gw_put(idx, w, &nt, j, wc);
        }
    }
    return nt;
}
