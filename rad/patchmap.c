/* patchmap.c - rad_patch_map: which caller triangles feed each patch, and which patches each
 * caller triangle's surface lands in, with the area of each pair. An engine needs it to carry
 * per-patch data (albedo edits, emitter masks, debug views) to its own mesh and back.
 *
 * A fresh bake holds the clipped pieces it voxelized: the map is those pieces (culled surface
 * excluded). A bake loaded from a .radb keeps no pieces; its scene and voxel size give the
 * same grid (rad/voxel.c's grid depends on the bounds and the float voxel size only), so the
 * triangles are clipped again, culled when that gives the bake's patches back (culling is
 * deterministic), else without: surface a bake culled is then counted in the patch of its cell
 * and class when that patch exists. */
#include "voxel.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct rad_patch_map {
    rad_hooks hooks;
    uint32_t patch_count;
    uint32_t triangle_count;     /* caller triangles (the scene's input count) */
    size_t pair_count;
    uint32_t *patch_begin;       /* patch_count + 1 */
    rad_patch_map_entry *by_patch;    /* .index = caller triangle */
    uint32_t *tri_begin;         /* triangle_count + 1 */
    rad_patch_map_entry *by_triangle; /* .index = patch */
    int reclipped;
};

typedef struct rad__pm_pair {
    uint32_t patch, tri;
    double area;
} rad__pm_pair;

static double rad__pm_piece_area(const rad__patches *p, uint32_t q)
{
    uint32_t v0 = p->piece_vbegin[q], v1 = p->piece_vbegin[q + 1], v;
    const float *a = p->piece_verts + 3 * (size_t)v0;
    double s[3] = {0.0, 0.0, 0.0};
    if (v1 < v0 + 3) return 0.0;
    for (v = v0 + 1; v + 1 < v1; ++v) {
        const float *b = p->piece_verts + 3 * (size_t)v, *c = b + 3;
        double e1[3], e2[3];
        int k;
        for (k = 0; k < 3; ++k) {
            e1[k] = (double)b[k] - a[k];
            e2[k] = (double)c[k] - a[k];
        }
        s[0] += e1[1] * e2[2] - e1[2] * e2[1];
        s[1] += e1[2] * e2[0] - e1[0] * e2[2];
        s[2] += e1[0] * e2[1] - e1[1] * e2[0];
    }
    return 0.5 * sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
}

/* Pairs (bake patch, caller triangle, area) from the pieces of src, whose patches are mapped to
 * the bake's by (cell, axis). Pairs of one patch and triangle are merged later. */
static rad_result rad__pm_collect(const rad_hooks *h, const rad_scene *s, const rad__patches *bake,
                                  const rad__patches *src, rad__pm_pair **out, size_t *count)
{
    rad__pm_pair *pairs;
    size_t np = 0;
    uint32_t i, q;
    *out = NULL;
    *count = 0;
    pairs = (rad__pm_pair *)rad__calloc(h, src->piece_count ? src->piece_count : 1, sizeof *pairs);
    if (!pairs) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < src->n; ++i) {
        uint32_t j = i, c = src->cell[i];
        if (src != bake) {
            uint32_t x = c % src->dims[0], y = (c / src->dims[0]) % src->dims[1], z = c / src->dims[0] / src->dims[1];
            j = rad__patches_find(bake, x, y, z, src->axis[i]);
            if (j == UINT32_MAX) continue; /* surface the bake culled as a whole */
        }
        for (q = src->piece_begin[i]; q < src->piece_begin[i + 1]; ++q) {
            uint32_t t = src->piece_tri[q];
            double a = rad__pm_piece_area(src, q);
            if (t >= s->tri_count || !(a > 0.0)) continue;
            pairs[np].patch = j;
            pairs[np].tri = s->tri_source ? s->tri_source[t] : t;
            pairs[np].area = a;
            np++;
        }
    }
    *out = pairs;
    *count = np;
    return RAD_OK;
}

static int rad__pm_cmp(const void *a, const void *b)
{
    uint32_t x = ((const rad_patch_map_entry *)a)->index, y = ((const rad_patch_map_entry *)b)->index;
    return x < y ? -1 : x > y;
}

/* Counting sort of pairs by key (patch or triangle), merging equal (patch, triangle) pairs
 * that follow each other, into CSR begin[] / entries[]. */
static rad_result rad__pm_csr(const rad_hooks *h, const rad__pm_pair *pairs, size_t np, uint32_t keys, int by_tri,
                              uint32_t **begin_out, rad_patch_map_entry **entries_out, size_t *count)
{
    uint32_t *begin = (uint32_t *)rad__calloc(h, (size_t)keys + 1, sizeof(uint32_t));
    uint32_t *fill = (uint32_t *)rad__calloc(h, (size_t)keys + 1, sizeof(uint32_t));
    rad_patch_map_entry *e = (rad_patch_map_entry *)rad__calloc(h, np ? np : 1, sizeof *e);
    size_t k, w;
    uint32_t key;
    *begin_out = NULL;
    *entries_out = NULL;
    if (!begin || !fill || !e) {
        rad__free(h, begin);
        rad__free(h, fill);
        rad__free(h, e);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (k = 0; k < np; ++k) begin[(by_tri ? pairs[k].tri : pairs[k].patch) + 1]++;
    for (key = 0; key < keys; ++key) begin[key + 1] += begin[key];
    memcpy(fill, begin, ((size_t)keys + 1) * sizeof(uint32_t));
    for (k = 0; k < np; ++k) {
        uint32_t kk = by_tri ? pairs[k].tri : pairs[k].patch;
        rad_patch_map_entry *x = &e[fill[kk]++];
        x->index = by_tri ? pairs[k].patch : pairs[k].tri;
        x->area = (float)pairs[k].area;
    }
    /* merge repeats within each key (pieces of one triangle in one patch): sorted by index */
    w = 0;
    for (key = 0; key < keys; ++key) {
        uint32_t b = begin[key], end = begin[key + 1], a;
        if (end > b + 1) qsort(e + b, end - b, sizeof *e, rad__pm_cmp);
        begin[key] = (uint32_t)w;
        for (a = b; a < end; ++a) {
            if (w > begin[key] && e[w - 1].index == e[a].index) e[w - 1].area += e[a].area;
            else e[w++] = e[a];
        }
    }
    begin[keys] = (uint32_t)w;
    rad__free(h, fill);
    *begin_out = begin;
    *entries_out = e;
    *count = w;
    return RAD_OK;
}

/* The patches of a culled re-voxelization are the bake's: same count, each found with its area. */
static int rad__pm_same_patches(const rad__patches *p, const rad__patches *t)
{
    uint32_t i;
    if (t->n != p->n) return 0;
    for (i = 0; i < t->n; ++i) {
        uint32_t c = t->cell[i], x = c % t->dims[0], y = (c / t->dims[0]) % t->dims[1], z = c / t->dims[0] / t->dims[1];
        uint32_t j = rad__patches_find(p, x, y, z, t->axis[i]);
        if (j == UINT32_MAX || !(fabs((double)t->area[i] - p->area[j]) <= 1e-5 * p->area[j])) return 0;
    }
    return 1;
}

rad_result rad_patch_map_create(const rad_bake *bake, rad_patch_map **out)
{
    const rad__patches *p;
    const rad_scene *s;
    const rad_hooks *h;
    rad__patches tmp;
    rad__pm_pair *pairs = NULL;
    size_t np = 0, n1 = 0, n2 = 0;
    rad_patch_map *m;
    rad_result r;
    if (out) *out = NULL;
    if (!bake || !out) return RAD_ERROR_INVALID_ARGUMENT;
    p = &bake->patches;
    s = bake->scene;
    h = &bake->hooks;
    memset(&tmp, 0, sizeof tmp);
    m = (rad_patch_map *)rad__calloc(h, 1, sizeof *m);
    if (!m) return RAD_ERROR_OUT_OF_MEMORY;
    m->hooks = *h;
    m->patch_count = p->n;
    m->triangle_count = (uint32_t)(s->input_triangle_count > s->tri_count ? s->input_triangle_count : s->tri_count);
    if (p->piece_begin && p->piece_tri && p->piece_vbegin && p->piece_verts) {
        r = rad__pm_collect(h, s, p, p, &pairs, &np);
    } else {
        rad__voxelize_desc vd;
        int pass;
        /* culled first: when it gives the bake's patches back (the bake culled, as by default),
         * hidden surface stays out of the map; else without culling */
        for (pass = 0; pass < 2; ++pass) {
            memset(&vd, 0, sizeof vd);
            vd.voxel_size = p->h;
            vd.samples_per_patch = 1;
            vd.cull = pass == 0;
            r = rad__voxelize(s, &vd, &tmp);
            /* the same grid, or the file's scene is not the one its patches came from */
            if (!r && (tmp.dims[0] != p->dims[0] || tmp.dims[1] != p->dims[1] || tmp.dims[2] != p->dims[2] ||
                       memcmp(tmp.origin, p->origin, sizeof tmp.origin) != 0 || tmp.h != p->h))
                r = RAD_ERROR_FORMAT;
            if (!r && pass == 0 && !rad__pm_same_patches(p, &tmp)) {
                rad__patches_free(&s->hooks, &tmp);
                continue;
            }
            if (!r) r = rad__pm_collect(h, s, p, &tmp, &pairs, &np);
            rad__patches_free(&s->hooks, &tmp);
            m->reclipped = pass == 0 ? 1 : 2;
            break;
        }
    }
    if (!r) r = rad__pm_csr(h, pairs, np, m->patch_count, 0, &m->patch_begin, &m->by_patch, &n1);
    if (!r) r = rad__pm_csr(h, pairs, np, m->triangle_count, 1, &m->tri_begin, &m->by_triangle, &n2);
    rad__free(h, pairs);
    m->pair_count = n1;
    if (r || n1 != n2) {
        rad_patch_map_destroy(m);
        return r ? r : RAD_ERROR_FORMAT;
    }
    *out = m;
    return RAD_OK;
}

void rad_patch_map_destroy(rad_patch_map *m)
{
    rad_hooks h;
    if (!m) return;
    h = m->hooks;
    rad__free(&h, m->patch_begin);
    rad__free(&h, m->by_patch);
    rad__free(&h, m->tri_begin);
    rad__free(&h, m->by_triangle);
    rad__free(&h, m);
}

rad_result rad_patch_map_get_info(const rad_patch_map *m, rad_patch_map_info *info)
{
    if (!m || !info) return RAD_ERROR_INVALID_ARGUMENT;
    memset(info, 0, sizeof *info);
    info->patch_count = m->patch_count;
    info->triangle_count = m->triangle_count;
    info->pair_count = m->pair_count;
    info->reclipped = m->reclipped;
    info->bytes = sizeof *m + ((size_t)m->patch_count + m->triangle_count + 2) * sizeof(uint32_t) +
                  2 * m->pair_count * sizeof(rad_patch_map_entry);
    return RAD_OK;
}

rad_result rad_patch_map_patch(const rad_patch_map *m, uint32_t patch, const rad_patch_map_entry **triangles,
                               size_t *count)
{
    if (triangles) *triangles = NULL;
    if (count) *count = 0;
    if (!m || !triangles || !count) return RAD_ERROR_INVALID_ARGUMENT;
    if (patch >= m->patch_count) return RAD_ERROR_BAD_INDEX;
    *triangles = m->by_patch + m->patch_begin[patch];
    *count = m->patch_begin[patch + 1] - m->patch_begin[patch];
    return RAD_OK;
}

rad_result rad_patch_map_triangle(const rad_patch_map *m, uint32_t triangle, const rad_patch_map_entry **patches,
                                  size_t *count)
{
    if (patches) *patches = NULL;
    if (count) *count = 0;
    if (!m || !patches || !count) return RAD_ERROR_INVALID_ARGUMENT;
    if (triangle >= m->triangle_count) return RAD_ERROR_BAD_INDEX;
    *patches = m->by_triangle + m->tri_begin[triangle];
    *count = m->tri_begin[triangle + 1] - m->tri_begin[triangle];
    return RAD_OK;
}
