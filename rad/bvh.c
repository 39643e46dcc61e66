/* bvh.c - binned-SAH bounding volume hierarchy over triangles, closest-hit and any-hit
 * queries, and the exact segment visibility oracle used for form factors and shadows.
 *
 * Layout: 32-byte nodes; an inner node's children are adjacent (first, first + 1); a leaf
 * holds count > 0 triangles [first, first + count) of the BVH's own reordered copy.
 * Ray/triangle: the watertight test of Woop, Benthin and Wald (JCGT 2013), with a double
 * fallback on exact zero edge functions, so rays through shared edges/vertices of a closed
 * mesh do not slip through; the distance of an accepted hit comes from the plane equation
 * in double. Box test: slabs with the far distance scaled up by 1 + 2 gamma(3) (Ize 2013)
 * so float rounding never culls a box the ray actually touches; axes the ray does not move
 * along are tested by containment. Traversal: iterative, fixed stack, nearer child first. */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <string.h>

#define RAD__BVH_BINS 16
#define RAD__BVH_MAX_LEAF 8
/* Past this depth nodes are split at the middle of their range (no SAH): the depth then
 * grows by at most log2(n) <= 32 more, so traversal fits a fixed stack. */
#define RAD__BVH_SAH_DEPTH 48
#define RAD__BVH_STACK 128

/* Segment semantics (see rad__bvh_segments_occluded). ext/embree uses the same values. */
#define RAD__SEG_REL_EPS 1e-4f
#define RAD__SEG_ABS_SCALE 1e-5f

typedef struct rad__bvh_node {
    float box[6];   /* lo xyz, hi xyz */
    uint32_t first; /* inner: left child (right = first + 1); leaf: first triangle */
    uint32_t count; /* 0 = inner node */
} rad__bvh_node;

struct rad__bvh {
    rad__bvh_node *nodes; /* 64-byte aligned view into nodes_mem */
    void *nodes_mem;
    uint32_t node_count;
    uint32_t tri_count;
    float *tris;      /* 9 per triangle, in leaf order */
    uint32_t *ids;    /* original triangle index per leaf slot */
    float seg_abs;    /* absolute endpoint tolerance for segments, scene-scaled */
};

/* ------------------------------------------------------------------ build */
/* Build records are partitioned in place (sequential memory at every level). */
typedef struct rad__bvh_prim {
    float lo[3];
    uint32_t id;
    float hi[3];
    float pad;
} rad__bvh_prim;

typedef struct rad__bvh_task {
    uint32_t node, begin, end, depth;
    float lo[3], hi[3];   /* bounds of the prims */
    float clo[3], chi[3]; /* bounds of their centroids (stored as lo + hi, i.e. doubled) */
} rad__bvh_task;

typedef struct rad__bvh_bin {
    float lo[3], hi[3];
    uint32_t count;
} rad__bvh_bin;

#define RAD__MIN(a, b) ((a) < (b) ? (a) : (b))
#define RAD__MAX(a, b) ((a) > (b) ? (a) : (b))

static void rad__box_empty(float lo[3], float hi[3])
{
    int k;
    for (k = 0; k < 3; ++k) {
        lo[k] = FLT_MAX;
        hi[k] = -FLT_MAX;
    }
}

static float rad__box_half_area(const float lo[3], const float hi[3])
{
    float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    if (!(dx >= 0.0f) || !(dy >= 0.0f) || !(dz >= 0.0f)) return 0.0f;
    return dx * dy + dy * dz + dz * dx;
}

/* Bin of a centroid coordinate; NaN-safe and clamped so every caller agrees. */
static int rad__bin_of(float c, float cmin, float scale, int nb)
{
    float f = (c - cmin) * scale;
    if (f >= (float)nb) return nb - 1;
    if (f > 0.0f) return (int)f;
    return 0;
}

/* Partitions [task->begin, task->end) at 'mid' (or by bin when axis >= 0) and fills the
 * two child tasks' bounds in the same pass. */
static uint32_t rad__bvh_partition(rad__bvh_prim *pr, const rad__bvh_task *task, int axis,
                                   int split, float cmin, float bscale, int nb, rad__bvh_task *l,
                                   rad__bvh_task *r)
{
    uint32_t i = task->begin, e = task->end, j, mid;
    int k;
    if (axis >= 0) {
        while (i < e) {
            if (rad__bin_of(pr[i].lo[axis] + pr[i].hi[axis], cmin, bscale, nb) < split) {
                i++;
            } else {
                rad__bvh_prim t = pr[i];
                pr[i] = pr[--e];
                pr[e] = t;
            }
        }
        mid = i;
        if (mid == task->begin || mid == task->end) mid = task->begin + (task->end - task->begin) / 2;
    } else {
        mid = task->begin + (task->end - task->begin) / 2;
    }
    rad__box_empty(l->lo, l->hi);
    rad__box_empty(l->clo, l->chi);
    rad__box_empty(r->lo, r->hi);
    rad__box_empty(r->clo, r->chi);
    for (j = task->begin; j < task->end; ++j) {
        rad__bvh_task *t = j < mid ? l : r;
        for (k = 0; k < 3; ++k) {
            float lo = pr[j].lo[k], hi = pr[j].hi[k], c = lo + hi;
            t->lo[k] = RAD__MIN(t->lo[k], lo);
            t->hi[k] = RAD__MAX(t->hi[k], hi);
            t->clo[k] = RAD__MIN(t->clo[k], c);
            t->chi[k] = RAD__MAX(t->chi[k], c);
        }
    }
    l->begin = task->begin;
    l->end = mid;
    r->begin = mid;
    r->end = task->end;
    l->depth = r->depth = task->depth + 1;
    return mid;
}

static void *rad__bvh_array(const rad_hooks *hooks, size_t count, size_t size)
{
    size_t bytes;
    if (!rad__mul_size(count ? count : 1, size, &bytes)) return NULL;
    return rad__alloc(hooks, bytes);
}

rad_result rad__bvh_build(const rad_hooks *hooks, const float *tri_verts, uint32_t tri_count,
                          rad__bvh **out)
{
    rad__bvh *b;
    rad__bvh_prim *pr = NULL;
    rad__bvh_task stack[RAD__BVH_STACK];
    int sp = 0;
    size_t nodes_cap, i, nt;
    float scale;
    int k;

    if (!out || (tri_count && !tri_verts)) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    b = (rad__bvh *)rad__calloc(hooks, 1, sizeof *b);
    if (!b) return RAD_ERROR_OUT_OF_MEMORY;
    if (tri_count > 0x7FFFFFF0u) {
        /* node indices are 32-bit: 2 n + 2 of them must fit */
        rad__free(hooks, b);
        return RAD_ERROR_LIMIT;
    }
    pr = (rad__bvh_prim *)rad__bvh_array(hooks, tri_count, sizeof(rad__bvh_prim));
    if (!pr) {
        rad__free(hooks, b);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (i = 0; i < tri_count; ++i) {
        const float *v = tri_verts + 9 * i;
        for (k = 0; k < 3; ++k) {
            pr[i].lo[k] = RAD__MIN(RAD__MIN(v[k], v[3 + k]), v[6 + k]);
            pr[i].hi[k] = RAD__MAX(RAD__MAX(v[k], v[3 + k]), v[6 + k]);
        }
        pr[i].id = (uint32_t)i;
        pr[i].pad = 0.0f;
    }
    nt = tri_count;
    b->tri_count = tri_count;

    /* A binary tree with leaves of >= 1 triangle has at most 2 n - 1 nodes. Not
     * zeroed: every slot read is written first. Slot 1 is left unused so that sibling
     * pairs start at even slots: with the array 64-byte aligned, both boxes tested at an
     * inner node share one cache line. */
    nodes_cap = 2 * nt + 2;
    b->nodes_mem = rad__bvh_array(hooks, nodes_cap + 2, sizeof(rad__bvh_node));
    if (b->nodes_mem) {
        uintptr_t a = (uintptr_t)b->nodes_mem;
        b->nodes = (rad__bvh_node *)((char *)b->nodes_mem + ((64u - (unsigned)(a & 63u)) & 63u));
    }
    b->tris = (float *)rad__bvh_array(hooks, nt, 9 * sizeof(float));
    b->ids = (uint32_t *)rad__bvh_array(hooks, nt, sizeof(uint32_t));
    if (!b->nodes || !b->tris || !b->ids) {
        rad__free(hooks, pr);
        rad__bvh_destroy(hooks, b);
        return RAD_ERROR_OUT_OF_MEMORY;
    }

    stack[0].node = 0;
    stack[0].begin = 0;
    stack[0].end = (uint32_t)nt;
    stack[0].depth = 0;
    rad__box_empty(stack[0].lo, stack[0].hi);
    rad__box_empty(stack[0].clo, stack[0].chi);
    for (i = 0; i < nt; ++i) {
        for (k = 0; k < 3; ++k) {
            float lo = pr[i].lo[k], hi = pr[i].hi[k];
            stack[0].lo[k] = RAD__MIN(stack[0].lo[k], lo);
            stack[0].hi[k] = RAD__MAX(stack[0].hi[k], hi);
            stack[0].clo[k] = RAD__MIN(stack[0].clo[k], lo + hi);
            stack[0].chi[k] = RAD__MAX(stack[0].chi[k], lo + hi);
        }
    }

    /* Scene scale for the segment tolerance: covers both the size of the scene and the
     * magnitude of its coordinates (float rounding of points far from the origin). */
    scale = 0.0f;
    if (tri_count) {
        float d2 = 0.0f;
        for (k = 0; k < 3; ++k) {
            float e = stack[0].hi[k] - stack[0].lo[k];
            float m = RAD__MAX(fabsf(stack[0].lo[k]), fabsf(stack[0].hi[k]));
            d2 += e * e;
            scale = RAD__MAX(scale, m);
        }
        scale = RAD__MAX(scale, sqrtf(d2));
    }
    b->seg_abs = RAD__SEG_ABS_SCALE * scale;

    b->node_count = 2;
    if (tri_count == 0) {
        rad__box_empty(b->nodes[0].box, b->nodes[0].box + 3);
        rad__free(hooks, pr);
        *out = b;
        return RAD_OK;
    }

    sp = 1;
    while (sp > 0) {
        rad__bvh_task task = stack[--sp];
        rad__bvh_node *node = &b->nodes[task.node];
        uint32_t n = task.end - task.begin, j;
        float area, bscale[3];
        /* fewer bins for small nodes: the sweeps' fixed cost dominates down there */
        int nb = n < RAD__BVH_BINS ? (n < 4 ? 4 : (int)n) : RAD__BVH_BINS;
        int best_axis = -1, best_split = 0;
        float best_cost = FLT_MAX;

        for (k = 0; k < 3; ++k) {
            node->box[k] = task.lo[k];
            node->box[3 + k] = task.hi[k];
        }
        if (n <= 2) {
            /* a split could at best save one triangle test; not worth a node */
            node->first = task.begin;
            node->count = n;
            continue;
        }
        area = rad__box_half_area(task.lo, task.hi);
        for (k = 0; k < 3; ++k) {
            float ext = task.chi[k] - task.clo[k];
            bscale[k] = ext > 0.0f ? (float)nb / ext : 0.0f;
        }

        if (task.depth < RAD__BVH_SAH_DEPTH) {
            rad__bvh_bin bins[3][RAD__BVH_BINS];
            int a, s;
            for (a = 0; a < 3; ++a)
                for (s = 0; s < nb; ++s) {
                    rad__box_empty(bins[a][s].lo, bins[a][s].hi);
                    bins[a][s].count = 0;
                }
            for (j = task.begin; j < task.end; ++j) {
                const rad__bvh_prim *p = &pr[j];
                for (a = 0; a < 3; ++a) {
                    rad__bvh_bin *bn = &bins[a][rad__bin_of(p->lo[a] + p->hi[a], task.clo[a], bscale[a], nb)];
                    bn->count++;
                    for (k = 0; k < 3; ++k) {
                        bn->lo[k] = RAD__MIN(bn->lo[k], p->lo[k]);
                        bn->hi[k] = RAD__MAX(bn->hi[k], p->hi[k]);
                    }
                }
            }
            for (a = 0; a < 3; ++a) {
                float racc[RAD__BVH_BINS];
                uint32_t rcnt[RAD__BVH_BINS];
                float lo[3], hi[3];
                uint32_t cnt = 0;
                if (bscale[a] == 0.0f) continue;
                /* right sweep: racc[s] = count * half area of bins [s, nb) */
                rad__box_empty(lo, hi);
                for (s = nb - 1; s > 0; --s) {
                    for (k = 0; k < 3; ++k) {
                        lo[k] = RAD__MIN(lo[k], bins[a][s].lo[k]);
                        hi[k] = RAD__MAX(hi[k], bins[a][s].hi[k]);
                    }
                    cnt += bins[a][s].count;
                    rcnt[s] = cnt;
                    racc[s] = cnt ? rad__box_half_area(lo, hi) * (float)cnt : 0.0f;
                }
                rad__box_empty(lo, hi);
                cnt = 0;
                for (s = 1; s < nb; ++s) {
                    float cost;
                    for (k = 0; k < 3; ++k) {
                        lo[k] = RAD__MIN(lo[k], bins[a][s - 1].lo[k]);
                        hi[k] = RAD__MAX(hi[k], bins[a][s - 1].hi[k]);
                    }
                    cnt += bins[a][s - 1].count;
                    if (cnt == 0 || rcnt[s] == 0) continue;
                    cost = rad__box_half_area(lo, hi) * (float)cnt + racc[s];
                    if (cost < best_cost) {
                        best_cost = cost;
                        best_axis = a;
                        best_split = s;
                    }
                }
            }
            if (best_axis >= 0) {
                /* SAH with traversal cost 1 and intersection cost 1 per triangle */
                float split_cost = area > 0.0f ? 1.0f + best_cost / area : (float)n;
                if (n <= RAD__BVH_MAX_LEAF && split_cost >= (float)n) best_axis = -1;
            } else if (n <= RAD__BVH_MAX_LEAF) {
                best_axis = -1; /* identical centroids, small enough for one leaf */
            } else {
                best_axis = -2; /* identical centroids: split the range in half */
            }
        } else {
            best_axis = n <= RAD__BVH_MAX_LEAF ? -1 : -2;
        }
        /* (the depth bound keeps sp far below the stack size; the test is belt and braces) */
        if (best_axis == -1 || sp + 2 > RAD__BVH_STACK) {
            node->first = task.begin;
            node->count = n;
            continue;
        }
        {
            rad__bvh_task *l = &stack[sp + 1], *r = &stack[sp];
            int ax = best_axis >= 0 ? best_axis : -1;
            rad__bvh_partition(pr, &task, ax, best_split, ax >= 0 ? task.clo[ax] : 0.0f,
                               ax >= 0 ? bscale[ax] : 0.0f, nb, l, r);
            node->first = b->node_count;
            node->count = 0;
            /* right below left on the stack: the left subtree is laid out (and popped) first */
            l->node = b->node_count;
            r->node = b->node_count + 1;
            sp += 2;
            b->node_count += 2;
        }
    }

    for (i = 0; i < nt; ++i) {
        b->ids[i] = pr[i].id;
        memcpy(b->tris + 9 * i, tri_verts + 9 * (size_t)pr[i].id, 9 * sizeof(float));
    }
    rad__free(hooks, pr);
    *out = b;
    return RAD_OK;
}

void rad__bvh_destroy(const rad_hooks *hooks, rad__bvh *bvh)
{
    if (!bvh) return;
    rad__free(hooks, bvh->nodes_mem);
    rad__free(hooks, bvh->tris);
    rad__free(hooks, bvh->ids);
    rad__free(hooks, bvh);
}

/* ------------------------------------------------------------------ queries */
typedef struct rad__ray {
    float o[3], d[3], inv[3];
    int flat[3]; /* axis the ray (practically) does not move along: containment test */
    int any_flat;
    int near[3], far[3]; /* index into rad__bvh_node.box of the slab planes met first/last */
    int kx, ky, kz;
    float sx, sy, sz;
} rad__ray;

/* Returns 0 for a zero or non-finite direction (nothing can be hit). */
static int rad__ray_setup(rad__ray *r, const float o[3], const float d[3])
{
    int k;
    float ax = fabsf(d[0]), ay = fabsf(d[1]), az = fabsf(d[2]), dmax;
    if (ax >= ay && ax >= az) r->kz = 0;
    else if (ay >= az) r->kz = 1;
    else r->kz = 2;
    dmax = fabsf(d[r->kz]);
    if (!(dmax > 0.0f) || !(dmax <= FLT_MAX)) return 0;
    for (k = 0; k < 3; ++k) {
        float a = fabsf(d[k]);
        r->o[k] = o[k];
        r->d[k] = d[k];
        /* A slab the ray runs parallel to is tested by containment: 0 * inf would be NaN,
         * and a large finite 1/d would drop rays lying exactly in a box face (segments
         * between points of one axis-aligned floor). */
        r->flat[k] = a < 1e-30f * dmax || a < 1e-35f;
        r->inv[k] = r->flat[k] ? 0.0f : 1.0f / d[k];
        r->near[k] = d[k] < 0.0f ? 3 + k : k;
        r->far[k] = d[k] < 0.0f ? k : 3 + k;
    }
    r->any_flat = r->flat[0] | r->flat[1] | r->flat[2];
    r->kx = (r->kz + 1) % 3;
    r->ky = (r->kx + 1) % 3;
    r->sx = d[r->kx] / d[r->kz];
    r->sy = d[r->ky] / d[r->kz];
    r->sz = 1.0f / d[r->kz];
    return 1;
}

/* 1 + 2 gamma(3), gamma(n) = n u / (1 - n u), u = 2^-24 */
#define RAD__BOX_PAD 1.00000036f

static int rad__ray_box(const rad__ray *r, const rad__bvh_node *n, float tmin, float tmax,
                        float *tnear)
{
    const float *bx = n->box;
    float tn = tmin, tf, f = FLT_MAX;
    int k;
    if (!r->any_flat) {
        /* planes pre-ordered by the direction's signs: no compare-and-swap per axis */
        float n0 = (bx[r->near[0]] - r->o[0]) * r->inv[0];
        float n1 = (bx[r->near[1]] - r->o[1]) * r->inv[1];
        float n2 = (bx[r->near[2]] - r->o[2]) * r->inv[2];
        float f0 = (bx[r->far[0]] - r->o[0]) * r->inv[0];
        float f1 = (bx[r->far[1]] - r->o[1]) * r->inv[1];
        float f2 = (bx[r->far[2]] - r->o[2]) * r->inv[2];
        tn = RAD__MAX(RAD__MAX(tn, n0), RAD__MAX(n1, n2));
        f = RAD__MIN(RAD__MIN(f0, f1), f2);
    } else {
        for (k = 0; k < 3; ++k) {
            float a, c;
            if (r->flat[k]) {
                if (r->o[k] < bx[k] || r->o[k] > bx[3 + k]) return 0;
                continue;
            }
            a = (bx[r->near[k]] - r->o[k]) * r->inv[k];
            c = (bx[r->far[k]] - r->o[k]) * r->inv[k];
            tn = RAD__MAX(tn, a);
            f = RAD__MIN(f, c);
        }
    }
    tf = f * RAD__BOX_PAD;
    if (tmax < tf) tf = tmax;
    *tnear = tn;
    return tn <= tf;
}

/* Watertight ray/triangle (both sides). t in (tmin, tmax). */
static int rad__ray_tri(const rad__ray *r, const float *v, float tmin, float tmax, float *t,
                        float *bu, float *bv)
{
    const int kx = r->kx, ky = r->ky, kz = r->kz;
    float A[3], B[3], C[3];
    float ax, ay, bx, by, cx, cy, U, V, W, det, T, tt;
    int k;
    for (k = 0; k < 3; ++k) {
        A[k] = v[k] - r->o[k];
        B[k] = v[3 + k] - r->o[k];
        C[k] = v[6 + k] - r->o[k];
    }
    ax = A[kx] - r->sx * A[kz];
    ay = A[ky] - r->sy * A[kz];
    bx = B[kx] - r->sx * B[kz];
    by = B[ky] - r->sy * B[kz];
    cx = C[kx] - r->sx * C[kz];
    cy = C[ky] - r->sy * C[kz];
    U = cx * by - cy * bx;
    V = ax * cy - ay * cx;
    W = bx * ay - by * ax;
    if (U == 0.0f || V == 0.0f || W == 0.0f) {
        /* exact zero edge function: decide the edge case in double (watertightness) */
        U = (float)((double)cx * by - (double)cy * bx);
        V = (float)((double)ax * cy - (double)ay * cx);
        W = (float)((double)bx * ay - (double)by * ax);
    }
    if ((U < 0.0f || V < 0.0f || W < 0.0f) && (U > 0.0f || V > 0.0f || W > 0.0f)) return 0;
    det = U + V + W;
    if (det == 0.0f) return 0;
    {
        /* The float T / det loses digits on grazing triangles; the hit is rare enough to
         * afford the plane distance in double (exact t for the float inputs, ~1e-15). */
        double e1[3], e2[3], n[3], nd;
        for (k = 0; k < 3; ++k) {
            e1[k] = (double)v[3 + k] - v[k];
            e2[k] = (double)v[6 + k] - v[k];
        }
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
        nd = n[0] * r->d[0] + n[1] * r->d[1] + n[2] * r->d[2];
        if (nd != 0.0) {
            tt = (float)((n[0] * ((double)v[0] - r->o[0]) + n[1] * ((double)v[1] - r->o[1]) +
                          n[2] * ((double)v[2] - r->o[2])) / nd);
        } else {
            T = U * (r->sz * A[kz]) + V * (r->sz * B[kz]) + W * (r->sz * C[kz]);
            tt = T / det;
        }
    }
    if (!(tt > tmin && tt < tmax)) return 0;
    *t = tt;
    *bu = V / det;
    *bv = W / det;
    return 1;
}

int rad__bvh_intersect(const rad__bvh *bvh, const float orig[3], const float dir[3], float tmin,
                       float tmax, float *t, uint32_t *tri, float *u, float *v)
{
    rad__ray r;
    uint32_t stack[RAD__BVH_STACK];
    float stack_t[RAD__BVH_STACK];
    int sp = 0, found = 0;
    uint32_t node = 0, best_slot = 0;
    float best = tmax, bu = 0.0f, bv = 0.0f, tn;

    if (!bvh || bvh->tri_count == 0 || !rad__ray_setup(&r, orig, dir)) return 0;
    if (!(tmin < tmax)) return 0;
    if (!rad__ray_box(&r, &bvh->nodes[0], tmin, best, &tn)) return 0;
    for (;;) {
        const rad__bvh_node *n = &bvh->nodes[node];
        if (n->count) {
            uint32_t j, e = n->first + n->count;
            for (j = n->first; j < e; ++j) {
                float tt, uu, vv;
                if (rad__ray_tri(&r, bvh->tris + 9 * (size_t)j, tmin, best, &tt, &uu, &vv)) {
                    best = tt;
                    bu = uu;
                    bv = vv;
                    best_slot = j;
                    found = 1;
                }
            }
        } else {
            float tl, tr;
            int hl = rad__ray_box(&r, &bvh->nodes[n->first], tmin, best, &tl);
            int hr = rad__ray_box(&r, &bvh->nodes[n->first + 1], tmin, best, &tr);
            if (hl && hr) {
                if (tr < tl) {
                    stack[sp] = n->first;
                    stack_t[sp++] = tl;
                    node = n->first + 1;
                } else {
                    stack[sp] = n->first + 1;
                    stack_t[sp++] = tr;
                    node = n->first;
                }
                continue;
            }
            if (hl) {
                node = n->first;
                continue;
            }
            if (hr) {
                node = n->first + 1;
                continue;
            }
        }
        /* pop, skipping subtrees entered beyond the closest hit so far */
        for (;;) {
            if (sp == 0) goto done;
            --sp;
            if (stack_t[sp] <= best) break;
        }
        node = stack[sp];
    }
done:
    if (!found) return 0;
    if (t) *t = best;
    if (tri) *tri = bvh->ids[best_slot];
    if (u) *u = bu;
    if (v) *v = bv;
    return 1;
}

/* Any hit. With seg != NULL (segment mode) hits on triangles whose plane holds either
 * segment end (within seg_abs) are ignored: a line meets a plane once, so a segment that
 * starts or ends on a plane can cross it only there; any other hit on it is float rounding
 * (a grazing ray re-hitting its own surface, or a segment running along the surface). */
static int rad__bvh_any(const rad__bvh *bvh, const rad__ray *r, float tmin, float tmax,
                        const float *seg_from, const float *seg_to)
{
    uint32_t stack[RAD__BVH_STACK];
    int sp = 0;
    uint32_t node = 0;
    float tn;
    if (!rad__ray_box(r, &bvh->nodes[0], tmin, tmax, &tn)) return 0;
    for (;;) {
        const rad__bvh_node *n = &bvh->nodes[node];
        if (n->count) {
            uint32_t j, e = n->first + n->count;
            for (j = n->first; j < e; ++j) {
                const float *v = bvh->tris + 9 * (size_t)j;
                float tt, uu, vv;
                if (rad__ray_tri(r, v, tmin, tmax, &tt, &uu, &vv)) {
                    if (seg_from) {
                        double e1[3], e2[3], nn[3], df = 0.0, dt = 0.0, len;
                        int k;
                        for (k = 0; k < 3; ++k) {
                            e1[k] = (double)v[3 + k] - v[k];
                            e2[k] = (double)v[6 + k] - v[k];
                        }
                        nn[0] = e1[1] * e2[2] - e1[2] * e2[1];
                        nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
                        nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
                        len = sqrt(RAD__DOT(nn, nn)) * bvh->seg_abs;
                        for (k = 0; k < 3; ++k) {
                            df += nn[k] * ((double)seg_from[k] - v[k]);
                            dt += nn[k] * ((double)seg_to[k] - v[k]);
                        }
                        if (fabs(df) <= len || fabs(dt) <= len) continue;
                    }
                    return 1;
                }
            }
        } else {
            float tl, tr;
            int hl = rad__ray_box(r, &bvh->nodes[n->first], tmin, tmax, &tl);
            int hr = rad__ray_box(r, &bvh->nodes[n->first + 1], tmin, tmax, &tr);
            if (hl && hr) {
                if (tr < tl) {
                    stack[sp++] = n->first;
                    node = n->first + 1;
                } else {
                    stack[sp++] = n->first + 1;
                    node = n->first;
                }
                continue;
            }
            if (hl) {
                node = n->first;
                continue;
            }
            if (hr) {
                node = n->first + 1;
                continue;
            }
        }
        if (sp == 0) return 0;
        node = stack[--sp];
    }
}

int rad__bvh_occluded(const rad__bvh *bvh, const float orig[3], const float dir[3], float tmin,
                      float tmax)
{
    rad__ray r;
    if (!bvh || bvh->tri_count == 0 || !rad__ray_setup(&r, orig, dir)) return 0;
    if (!(tmin < tmax)) return 0;
    return rad__bvh_any(bvh, &r, tmin, tmax, NULL, NULL);
}

/* Segment from -> to, dir = to - from, t in (tmin, tmax) with
 *   tmin = max(1e-4, a / L), tmax = min(1 - 1e-4, 1 - a / L),
 * L = |to - from|, a = 1e-5 * max(scene bounds diagonal, largest |coordinate|).
 * So surfaces at either endpoint (the sample points lie on them) never block, neither do
 * surfaces within a of an endpoint, and segments shorter than 2a are never blocked.
 * Hits on a triangle whose plane passes within a of either end are ignored (see
 * rad__bvh_any). */
void rad__bvh_segments_occluded(void *user, size_t count, const float *from, const float *to,
                                uint8_t *blocked)
{
    const rad__bvh *bvh = (const rad__bvh *)user;
    size_t i;
    for (i = 0; i < count; ++i) {
        const float *f = from + 3 * i, *g = to + 3 * i;
        float d[3], tmin, tmax, L, ra;
        rad__ray r;
        blocked[i] = 0;
        if (!bvh || bvh->tri_count == 0) continue;
        d[0] = g[0] - f[0];
        d[1] = g[1] - f[1];
        d[2] = g[2] - f[2];
        L = sqrtf(RAD__DOT(d, d));
        if (!(L > 2.0f * bvh->seg_abs) || !(L <= FLT_MAX)) continue;
        ra = bvh->seg_abs / L;
        tmin = ra > RAD__SEG_REL_EPS ? ra : RAD__SEG_REL_EPS;
        tmax = 1.0f - tmin;
        if (!(tmin < tmax) || !rad__ray_setup(&r, f, d)) continue;
        blocked[i] = (uint8_t)rad__bvh_any(bvh, &r, tmin, tmax, f, g);
    }
}

/* Every triangle whose leaf box overlaps [lo, hi]: visit(user, id) with the caller's triangle
 * index (a superset: leaves are tested by box, not by triangle). Stops when visit returns
 * non-zero. */
void rad__bvh_box_query(const rad__bvh *bvh, const float lo[3], const float hi[3],
                        int (*visit)(void *user, uint32_t id), void *user)
{
    uint32_t stack[RAD__BVH_STACK];
    int sp = 0;
    if (!bvh || bvh->tri_count == 0 || bvh->node_count == 0) return;
    stack[sp++] = 0;
    while (sp > 0) {
        const rad__bvh_node *nd = &bvh->nodes[stack[--sp]];
        int k, out = 0;
        for (k = 0; k < 3; ++k)
            if (nd->box[k] > hi[k] || nd->box[3 + k] < lo[k]) out = 1;
        if (out) continue;
        if (nd->count) {
            uint32_t i;
            for (i = nd->first; i < nd->first + nd->count; ++i)
                if (visit(user, bvh->ids[i])) return;
        } else if (sp + 2 <= RAD__BVH_STACK) {
            stack[sp++] = nd->first;
            stack[sp++] = nd->first + 1;
        }
    }
}
