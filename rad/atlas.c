/* atlas.c - the automatic lightmap atlas (rad_lightmap_desc without caller UVs):
 *  1 weld: triangle corners closer than the weld distance are one vertex (a hash grid of
 *    that cell size, 27 neighbour cells), since OBJ meshes repeat positions per material;
 *  2 charts: from the largest unassigned triangle, a breadth-first growth over shared edges
 *    (welded) takes every triangle whose normal . the seed's normal > chart_cos;
 *  3 each chart is projected onto the seed's plane and turned to its smallest bounding
 *    rectangle (over the edges of its convex hull), laid wider than high;
 *  4 packing: rectangles of ceil(extent / texel + 0.5) texels plus gutter / 2 on every side,
 *    by decreasing height, each where the skyline leaves its top lowest. For a requested
 *    size N the texel size is bisected (to 1 %) to the smallest whose packing fits N x N. */
#include "lightmap.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct rad__atlas_chart {
    double a1[3], a2[3];      /* in-plane axes of the bounding rectangle (a1 the longer side) */
    double amin, bmin, wa, hb;/* the rectangle in scene units */
    uint32_t tri_begin;       /* into the chart-ordered triangle list */
    uint32_t tri_count;
} rad__atlas_chart;

/* ------------------------------------------------------------ 1 weld */
static uint64_t rad__atlas_cell_hash(int64_t x, int64_t y, int64_t z)
{
    uint64_t h = (uint64_t)x * 0x9E3779B97F4A7C15ull ^ (uint64_t)y * 0xC2B2AE3D27D4EB4Full ^ (uint64_t)z * 0x165667B19E3779F9ull;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 32;
    return h;
}

/* ids[c] for the 3T corners: the index of the first corner within eps (its own when none). */
static rad_result rad__atlas_weld(const rad_hooks *hk, const float *verts, size_t nc, double eps, uint32_t *ids)
{
    size_t cap = 1, i;
    uint32_t *head, *next;
    int64_t *cells;
    double inv = 1.0 / eps, e2 = eps * eps;
    while (cap < 2 * nc) cap *= 2;
    head = (uint32_t *)rad__alloc(hk, cap * sizeof(uint32_t));
    next = (uint32_t *)rad__alloc(hk, nc * sizeof(uint32_t));
    cells = (int64_t *)rad__alloc(hk, nc * 3 * sizeof(int64_t));
    if (!head || !next || !cells) {
        rad__free(hk, head);
        rad__free(hk, next);
        rad__free(hk, cells);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    memset(head, 0xff, cap * sizeof(uint32_t));
    for (i = 0; i < nc; ++i) {
        const float *p = verts + 3 * i;
        int64_t c[3];
        int k, dx, dy, dz;
        uint32_t found = UINT32_MAX;
        for (k = 0; k < 3; ++k) {
            double q = floor(p[k] * inv);
            q = q > 1e18 ? 1e18 : q < -1e18 ? -1e18 : q; /* far beyond the weld scale: cells merge */
            c[k] = cells[3 * i + (size_t)k] = (int64_t)q;
        }
        for (dx = -1; dx <= 1 && found == UINT32_MAX; ++dx)
            for (dy = -1; dy <= 1 && found == UINT32_MAX; ++dy)
                for (dz = -1; dz <= 1 && found == UINT32_MAX; ++dz) {
                    int64_t q[3];
                    size_t slot;
                    q[0] = c[0] + dx, q[1] = c[1] + dy, q[2] = c[2] + dz;
                    /* open addressing on the cell; each slot heads a chain of the corners in it */
                    for (slot = rad__atlas_cell_hash(q[0], q[1], q[2]) & (cap - 1); head[slot] != UINT32_MAX;
                         slot = (slot + 1) & (cap - 1)) {
                        uint32_t j = head[slot];
                        if (cells[3 * (size_t)j] != q[0] || cells[3 * (size_t)j + 1] != q[1] || cells[3 * (size_t)j + 2] != q[2])
                            continue;
                        for (; j != UINT32_MAX; j = next[j]) {
                            const float *r = verts + 3 * (size_t)j;
                            double ex = (double)p[0] - r[0], ey = (double)p[1] - r[1], ez = (double)p[2] - r[2];
                            if (ex * ex + ey * ey + ez * ez <= e2) {
                                found = ids[j];
                                break;
                            }
                        }
                        break;
                    }
                }
        ids[i] = found == UINT32_MAX ? (uint32_t)i : found;
        {
            size_t slot;
            for (slot = rad__atlas_cell_hash(c[0], c[1], c[2]) & (cap - 1); head[slot] != UINT32_MAX; slot = (slot + 1) & (cap - 1)) {
                uint32_t j = head[slot];
                if (cells[3 * (size_t)j] == c[0] && cells[3 * (size_t)j + 1] == c[1] && cells[3 * (size_t)j + 2] == c[2]) break;
            }
            next[i] = head[slot];
            head[slot] = (uint32_t)i;
        }
    }
    rad__free(hk, head);
    rad__free(hk, next);
    rad__free(hk, cells);
    return RAD_OK;
}

/* ------------------------------------------------------------ 2 charts */
typedef struct rad__atlas_edge {
    uint64_t key; /* (min id << 32) | max id */
    uint32_t tri;
} rad__atlas_edge;

static int rad__atlas_edge_cmp(const void *a, const void *b)
{
    const rad__atlas_edge *x = (const rad__atlas_edge *)a, *y = (const rad__atlas_edge *)b;
    if (x->key != y->key) return x->key < y->key ? -1 : 1;
    return x->tri < y->tri ? -1 : x->tri > y->tri;
}

/* qsort has no context pointer: the keys travel with the indices (no globals, thread safe) */
typedef struct rad__atlas_akey {
    float area;
    uint32_t i;
} rad__atlas_akey;
static int rad__atlas_area_cmp(const void *a, const void *b)
{
    const rad__atlas_akey *x = (const rad__atlas_akey *)a, *y = (const rad__atlas_akey *)b;
    if (x->area != y->area) return x->area > y->area ? -1 : 1;
    return x->i < y->i ? -1 : x->i > y->i;
}

/* ------------------------------------------------------------ 3 bounding rectangles */
typedef struct rad__atlas_pt {
    double x, y;
} rad__atlas_pt;

static int rad__atlas_pt_cmp(const void *a, const void *b)
{
    const rad__atlas_pt *p = (const rad__atlas_pt *)a, *q = (const rad__atlas_pt *)b;
    if (p->x != q->x) return p->x < q->x ? -1 : 1;
    return p->y < q->y ? -1 : p->y > q->y;
}

static double rad__atlas_cross(rad__atlas_pt o, rad__atlas_pt a, rad__atlas_pt b)
{
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

/* Convex hull of p[0..n) (sorted in place) into h (room for n + 1); returns its size. */
static size_t rad__atlas_hull(rad__atlas_pt *p, size_t n, rad__atlas_pt *h)
{
    size_t k = 0, i, t;
    qsort(p, n, sizeof *p, rad__atlas_pt_cmp);
    if (n < 3) {
        for (i = 0; i < n; ++i) h[i] = p[i];
        return n;
    }
    for (i = 0; i < n; ++i) {
        while (k >= 2 && rad__atlas_cross(h[k - 2], h[k - 1], p[i]) <= 0.0) k--;
        h[k++] = p[i];
    }
    for (i = n - 1, t = k + 1; i-- > 0;) {
        while (k >= t && rad__atlas_cross(h[k - 2], h[k - 1], p[i]) <= 0.0) k--;
        h[k++] = p[i];
    }
    return k > 1 ? k - 1 : k;
}

/* The smallest-area rectangle around the hull: its axis (dx, dy) and extents. */
static void rad__atlas_min_rect(const rad__atlas_pt *h, size_t n, double *dxo, double *dyo, double mn[2], double ext[2])
{
    size_t e, i, step = n > 64 ? n / 64 : 1;
    double best = -1.0;
    *dxo = 1.0, *dyo = 0.0;
    mn[0] = mn[1] = ext[0] = ext[1] = 0.0;
    for (e = 0; e < (n > 1 ? n : 1); e += step) {
        double dx = 1.0, dy = 0.0, len, lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300}, area;
        if (n > 1) {
            dx = h[(e + 1) % n].x - h[e].x;
            dy = h[(e + 1) % n].y - h[e].y;
            len = sqrt(dx * dx + dy * dy);
            if (!(len > 0.0)) continue;
            dx /= len, dy /= len;
        }
        for (i = 0; i < n; ++i) {
            double a = h[i].x * dx + h[i].y * dy, b = -h[i].x * dy + h[i].y * dx;
            if (a < lo[0]) lo[0] = a;
            if (a > hi[0]) hi[0] = a;
            if (b < lo[1]) lo[1] = b;
            if (b > hi[1]) hi[1] = b;
        }
        area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        if (best < 0.0 || area < best * (1.0 - 1e-9)) {
            best = area;
            *dxo = dx, *dyo = dy;
            mn[0] = lo[0], mn[1] = lo[1];
            ext[0] = hi[0] - lo[0], ext[1] = hi[1] - lo[1];
        }
    }
}

/* ------------------------------------------------------------ 4 packing */
typedef struct rad__atlas_rect {
    uint32_t w, h, x, y;
} rad__atlas_rect;
typedef struct rad__atlas_node {
    uint32_t x, y, w;
} rad__atlas_node;

typedef struct rad__atlas_rkey {
    uint32_t h, w, i;
} rad__atlas_rkey;
static int rad__atlas_rect_cmp(const void *a, const void *b)
{
    const rad__atlas_rkey *p = (const rad__atlas_rkey *)a, *q = (const rad__atlas_rkey *)b;
    if (p->h != q->h) return p->h > q->h ? -1 : 1;
    if (p->w != q->w) return p->w > q->w ? -1 : 1;
    return p->i < q->i ? -1 : p->i > q->i;
}

/* Rectangle sizes at texel size t (pad texels on every side); 0 when one exceeds the limit. */
static int rad__atlas_sizes(const rad__atlas_chart *ch, uint32_t nc, double t, uint32_t pad, rad__atlas_rect *r)
{
    uint32_t c;
    for (c = 0; c < nc; ++c) {
        double w = ceil(ch[c].wa / t + 0.5), h = ceil(ch[c].hb / t + 0.5);
        if (!(w + 2.0 * pad <= RAD__LM_MAX_SIDE && h + 2.0 * pad <= RAD__LM_MAX_SIDE)) return 0;
        r[c].w = (uint32_t)w + 2 * pad;
        r[c].h = (uint32_t)h + 2 * pad;
    }
    return 1;
}

/* Skyline packing of r (sizes set) into width W, height at most hmax: positions into r, the
 * height used into *used. 1 when everything fits. order and nodes: scratch of nc and nc + 2. */
static int rad__atlas_pack(rad__atlas_rect *r, uint32_t nc, uint32_t W, uint32_t hmax, rad__atlas_rkey *order,
                           rad__atlas_node *nodes, uint32_t *used)
{
    uint32_t c, nn = 1, top = 0;
    for (c = 0; c < nc; ++c) {
        order[c].h = r[c].h;
        order[c].w = r[c].w;
        order[c].i = c;
    }
    qsort(order, nc, sizeof *order, rad__atlas_rect_cmp);
    nodes[0].x = 0, nodes[0].y = 0, nodes[0].w = W;
    for (c = 0; c < nc; ++c) {
        rad__atlas_rect *q = r + order[c].i;
        uint32_t i, best = UINT32_MAX, best_y = 0, best_top = UINT32_MAX;
        for (i = 0; i < nn; ++i) {
            uint32_t j = i, y = 0, cover = 0;
            if (nodes[i].x + q->w > W) break;
            while (cover < q->w) {
                if (nodes[j].y > y) y = nodes[j].y;
                cover += nodes[j].w;
                j++;
            }
            if (y + q->h <= hmax && y + q->h < best_top) {
                best = i;
                best_y = y;
                best_top = y + q->h;
            }
        }
        if (best == UINT32_MAX) return 0;
        q->x = nodes[best].x;
        q->y = best_y;
        if (best_top > top) top = best_top;
        {
            /* the new node covers [x, x + w); the nodes under it shrink or go */
            uint32_t end = q->x + q->w, j = best, k;
            while (j < nn && nodes[j].x + nodes[j].w <= end) j++;
            if (j < nn && nodes[j].x < end) {
                nodes[j].w -= end - nodes[j].x;
                nodes[j].x = end;
            }
            /* nodes[best .. j) are replaced by one */
            memmove(nodes + best + 1, nodes + j, (nn - j) * sizeof *nodes);
            nn = nn - (j - best) + 1;
            nodes[best].x = q->x, nodes[best].y = best_top, nodes[best].w = q->w;
            /* merge equal heights */
            for (k = 0; k + 1 < nn;) {
                if (nodes[k].y == nodes[k + 1].y) {
                    nodes[k].w += nodes[k + 1].w;
                    memmove(nodes + k + 1, nodes + k + 2, (nn - k - 2) * sizeof *nodes);
                    nn--;
                } else {
                    k++;
                }
            }
        }
    }
    *used = top;
    return 1;
}

/* ------------------------------------------------------------ the whole atlas */
rad_result rad__atlas_build(rad_lightmap *lm, const rad_scene *s, const rad_lightmap_desc *d)
{
    const rad_hooks *hk = &lm->hooks;
    uint32_t T = s->tri_count, nc = 0, c, i, pad = lm->gutter / 2, W = 0, H = 0;
    size_t ncorner = 3 * (size_t)T, ne;
    double extent = 0.0, eps, cosmax = d->chart_cos != 0.0f ? d->chart_cos : 0.98, t = 0.0;
    uint32_t *ids = NULL, *queue = NULL, *list = NULL, *pos_in = NULL;
    rad__atlas_akey *order = NULL;
    rad__atlas_rkey *porder = NULL;
    rad__atlas_edge *edges = NULL;
    rad__atlas_chart *ch = NULL;
    rad__atlas_rect *rects = NULL;
    rad__atlas_node *nodes = NULL;
    rad__atlas_pt *pts = NULL, *hull = NULL;
    rad_result r = RAD_OK;
    int k;
    for (k = 0; k < 3; ++k)
        if (s->bmax[k] - s->bmin[k] > extent) extent = (double)s->bmax[k] - s->bmin[k];
    eps = d->weld > 0.0f ? d->weld : 1e-5 * (extent > 0.0 ? extent : 1.0);
    ids = (uint32_t *)rad__calloc(hk, ncorner, sizeof(uint32_t));
    edges = (rad__atlas_edge *)rad__calloc(hk, ncorner, sizeof *edges);
    pos_in = (uint32_t *)rad__calloc(hk, ncorner, sizeof(uint32_t));
    order = (rad__atlas_akey *)rad__calloc(hk, T, sizeof *order);
    queue = (uint32_t *)rad__calloc(hk, T, sizeof(uint32_t));
    lm->tri_chart = (uint32_t *)rad__calloc(hk, T, sizeof(uint32_t));
    lm->tri_uv = (float *)rad__calloc(hk, T, 6 * sizeof(float));
    if (!ids || !edges || !pos_in || !order || !queue || !lm->tri_chart || !lm->tri_uv) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    r = rad__atlas_weld(hk, s->tri_verts, ncorner, eps, ids);
    if (r) goto done;
    /* edges by welded end points; a triangle's neighbours across edge k are the other entries
     * with the same key (pos_in: where corner-edge 3t + k landed after the sort) */
    for (ne = 0, i = 0; i < T; ++i)
        for (k = 0; k < 3; ++k) {
            uint32_t a = ids[3 * (size_t)i + (size_t)k], b = ids[3 * (size_t)i + (size_t)(k + 1) % 3];
            edges[ne].key = a == b ? UINT64_MAX : a < b ? ((uint64_t)a << 32 | b) : ((uint64_t)b << 32 | a);
            edges[ne].tri = i;
            ne++;
        }
    qsort(edges, ne, sizeof *edges, rad__atlas_edge_cmp);
    {
        /* pos_in[3t + k]: the first sorted entry of t's edge k's group */
        size_t g = 0, e;
        uint32_t *seen = queue; /* per triangle, how many of its edges were placed */
        memset(seen, 0, T * sizeof(uint32_t));
        for (e = 0; e < ne; ++e) {
            if (e > 0 && edges[e].key != edges[e - 1].key) g = e;
            pos_in[3 * (size_t)edges[e].tri + seen[edges[e].tri]++] = edges[e].key == UINT64_MAX ? UINT32_MAX : (uint32_t)g;
        }
    }
    /* charts: seeds by decreasing area */
    for (i = 0; i < T; ++i) {
        order[i].area = s->tri_areas[i];
        order[i].i = i;
        lm->tri_chart[i] = UINT32_MAX;
    }
    qsort(order, T, sizeof *order, rad__atlas_area_cmp);
    list = (uint32_t *)rad__calloc(hk, T, sizeof(uint32_t)); /* triangles in chart order */
    ch = (rad__atlas_chart *)rad__calloc(hk, T, sizeof *ch);
    if (!list || !ch) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    {
        uint32_t nl = 0, si;
        for (si = 0; si < T; ++si) {
            uint32_t seed = order[si].i, qh = 0, qt = 0;
            const float *ns = s->tri_normals + 3 * (size_t)seed;
            if (lm->tri_chart[seed] != UINT32_MAX) continue;
            ch[nc].tri_begin = nl;
            lm->tri_chart[seed] = nc;
            queue[qt++] = seed;
            while (qh < qt) {
                uint32_t tcur = queue[qh++];
                list[nl++] = tcur;
                for (k = 0; k < 3; ++k) {
                    uint32_t g = pos_in[3 * (size_t)tcur + (size_t)k];
                    size_t e;
                    if (g == UINT32_MAX) continue;
                    for (e = g; e < ne && edges[e].key == edges[g].key; ++e) {
                        uint32_t u = edges[e].tri;
                        const float *nu = s->tri_normals + 3 * (size_t)u;
                        if (lm->tri_chart[u] != UINT32_MAX) continue;
                        if ((double)nu[0] * ns[0] + (double)nu[1] * ns[1] + (double)nu[2] * ns[2] <= cosmax) continue;
                        lm->tri_chart[u] = nc;
                        queue[qt++] = u;
                    }
                }
            }
            ch[nc].tri_count = nl - ch[nc].tri_begin;
            nc++;
        }
    }
    /* each chart's smallest rectangle in the seed's plane */
    {
        uint32_t maxc = 0;
        for (c = 0; c < nc; ++c)
            if (ch[c].tri_count > maxc) maxc = ch[c].tri_count;
        pts = (rad__atlas_pt *)rad__calloc(hk, 3 * (size_t)maxc, sizeof *pts);
        hull = (rad__atlas_pt *)rad__calloc(hk, 3 * (size_t)maxc + 1, sizeof *hull);
        if (!pts || !hull) {
            r = RAD_ERROR_OUT_OF_MEMORY;
            goto done;
        }
    }
    for (c = 0; c < nc; ++c) {
        const float *fn = s->tri_normals + 3 * (size_t)list[ch[c].tri_begin];
        double n[3], e1[3], e2[3], dx, dy, mn[2], ext[2];
        size_t np = 0, nh;
        uint32_t q;
        for (k = 0; k < 3; ++k) n[k] = fn[k];
        rad__frame(n, e1, e2);
        for (q = 0; q < ch[c].tri_count; ++q) {
            const float *v = s->tri_verts + 9 * (size_t)list[ch[c].tri_begin + q];
            for (k = 0; k < 3; ++k, ++np) {
                pts[np].x = RAD__DOT(v + 3 * k, e1);
                pts[np].y = RAD__DOT(v + 3 * k, e2);
            }
        }
        nh = rad__atlas_hull(pts, np, hull);
        rad__atlas_min_rect(hull, nh, &dx, &dy, mn, ext);
        for (k = 0; k < 3; ++k) {
            ch[c].a1[k] = dx * e1[k] + dy * e2[k];
            ch[c].a2[k] = -dy * e1[k] + dx * e2[k];
        }
        ch[c].amin = mn[0], ch[c].bmin = mn[1], ch[c].wa = ext[0], ch[c].hb = ext[1];
        if (ch[c].hb > ch[c].wa) {
            /* lay it wider than high: a1 <-> a2 (the packing fills rows) */
            double tmp;
            for (k = 0; k < 3; ++k) {
                tmp = ch[c].a1[k], ch[c].a1[k] = ch[c].a2[k], ch[c].a2[k] = tmp;
            }
            tmp = ch[c].amin, ch[c].amin = ch[c].bmin, ch[c].bmin = tmp;
            tmp = ch[c].wa, ch[c].wa = ch[c].hb, ch[c].hb = tmp;
        }
    }
    rects = (rad__atlas_rect *)rad__calloc(hk, nc, sizeof *rects);
    porder = (rad__atlas_rkey *)rad__calloc(hk, nc, sizeof *porder);
    nodes = (rad__atlas_node *)rad__calloc(hk, (size_t)nc + 2, sizeof *nodes);
    if (!rects || !porder || !nodes) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    if (d->texel_size > 0.0f) {
        double area = 0.0;
        uint32_t maxw = 0;
        t = d->texel_size;
        if (!rad__atlas_sizes(ch, nc, t, pad, rects)) {
            r = RAD_ERROR_LIMIT;
            goto done;
        }
        for (c = 0; c < nc; ++c) {
            area += (double)rects[c].w * rects[c].h;
            if (rects[c].w > maxw) maxw = rects[c].w;
        }
        /* near square: the skyline fills about 90 % */
        area = ceil(sqrt(area * 1.1));
        W = area > RAD__LM_MAX_SIDE ? RAD__LM_MAX_SIDE : (uint32_t)area;
        W = (W + 3u) & ~3u;
        if (W < maxw) W = maxw;
        if (W > RAD__LM_MAX_SIDE || !rad__atlas_pack(rects, nc, W, RAD__LM_MAX_SIDE, porder, nodes, &H)) {
            r = RAD_ERROR_LIMIT;
            goto done;
        }
    } else {
        uint32_t N = d->size ? d->size : 512u, used;
        double area = 0.0, lo, hi;
        int it;
        if (N > RAD__LM_MAX_SIDE) {
            r = RAD_ERROR_LIMIT;
            goto done;
        }
        for (c = 0; c < nc; ++c) area += ch[c].wa * ch[c].hb;
        /* lo: no packing beats the area bound; hi: grown until the packing fits */
        lo = sqrt(area / ((double)N * N));
        if (!(lo > 0.0)) lo = extent > 0.0 ? extent * 1e-9 : 1e-9;
        hi = lo;
        for (it = 0; it < 200; ++it) {
            if (rad__atlas_sizes(ch, nc, hi, pad, rects) && rad__atlas_pack(rects, nc, N, N, porder, nodes, &used)) break;
            lo = hi;
            hi *= 1.25;
        }
        if (it == 200) {
            r = RAD_ERROR_LIMIT; /* too many charts for N x N at any texel size */
            goto done;
        }
        if (it == 0) lo = hi * 0.5; /* (the area bound fitted: unusual) */
        while (hi > lo * 1.01) {
            double mid = sqrt(lo * hi);
            if (rad__atlas_sizes(ch, nc, mid, pad, rects) && rad__atlas_pack(rects, nc, N, N, porder, nodes, &used)) hi = mid;
            else lo = mid;
        }
        t = hi;
        if (!rad__atlas_sizes(ch, nc, t, pad, rects) || !rad__atlas_pack(rects, nc, N, N, porder, nodes, &used)) {
            r = RAD_ERROR_LIMIT;
            goto done;
        }
        W = H = N;
    }
    if (H == 0) H = 1;
    /* UVs in texels: the chart centred in its rectangle inside the pad */
    lm->charts = (rad_lightmap_chart *)rad__calloc(hk, nc ? nc : 1, sizeof *lm->charts);
    if (!lm->charts) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (c = 0; c < nc; ++c) {
        double ox = rects[c].x + pad + 0.5 * ((rects[c].w - 2.0 * pad) - ch[c].wa / t);
        double oy = rects[c].y + pad + 0.5 * ((rects[c].h - 2.0 * pad) - ch[c].hb / t);
        uint32_t q;
        lm->charts[c].x = rects[c].x;
        lm->charts[c].y = rects[c].y;
        lm->charts[c].width = rects[c].w;
        lm->charts[c].height = rects[c].h;
        lm->charts[c].triangle_count = ch[c].tri_count;
        for (q = 0; q < ch[c].tri_count; ++q) {
            uint32_t tri = list[ch[c].tri_begin + q];
            const float *v = s->tri_verts + 9 * (size_t)tri;
            for (k = 0; k < 3; ++k) {
                double a = RAD__DOT(v + 3 * k, ch[c].a1) - ch[c].amin, b = RAD__DOT(v + 3 * k, ch[c].a2) - ch[c].bmin;
                lm->tri_uv[6 * (size_t)tri + 2 * (size_t)k] = (float)(ox + a / t);
                lm->tri_uv[6 * (size_t)tri + 2 * (size_t)k + 1] = (float)(oy + b / t);
            }
        }
    }
    lm->chart_count = nc;
    lm->width = W;
    lm->height = H;
    lm->texel = (float)t;
done:
    rad__free(hk, ids);
    rad__free(hk, edges);
    rad__free(hk, pos_in);
    rad__free(hk, order);
    rad__free(hk, queue);
    rad__free(hk, list);
    rad__free(hk, ch);
    rad__free(hk, rects);
    rad__free(hk, porder);
    rad__free(hk, nodes);
    rad__free(hk, pts);
    rad__free(hk, hull);
    return r;
}
