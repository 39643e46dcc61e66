/* duplicates.c - coincident coplanar triangles found at scene load (one material laid over
 * another, a surface modelled twice). Ray tracers disagree on such twins: a shadow ray leaving
 * one hits the other a fraction of a millimetre away, so the lower twin's samples go dark.
 * A triangle is dropped when points spread over it (corners, edge midpoints, centroid) all lie
 * on same-facing triangles within the distance tolerance that win over it. Winning is a total
 * order (material priority, then emitting over not, then area, then input order: the earlier
 * wins), so of every set
 * of twins the top one is kept and the covered ones go; a smaller triangle of higher priority
 * over a larger one leaves both (the library does not cut triangles). */
#include "internal.h"

#include <math.h>
#include <string.h>

typedef struct rad__dup_ctx {
    const rad_scene *s;
    const rad_scene_desc *d;
    float tol;
    uint8_t *drop;
} rad__dup_ctx;

typedef struct rad__dup_query {
    const rad__dup_ctx *c;
    uint32_t a;
    float edge_tol;
    float pts[7][3];
    uint8_t covered[7];
    int left;
} rad__dup_query;

static int32_t rad__dup_priority(const rad__dup_ctx *c, uint32_t t)
{
    return c->d->material_priority ? c->d->material_priority[c->s->tri_material[t]] : 0;
}

static int rad__dup_emits(const rad__dup_ctx *c, uint32_t t)
{
    const float *e = c->s->materials[c->s->tri_material[t]].emission;
    return e[0] > 0.0f || e[1] > 0.0f || e[2] > 0.0f;
}

/* b wins over a: higher priority, else emitting over not (a light panel just below a ceiling
 * is meant), else larger area, else earlier in the input. */
static int rad__dup_wins(const rad__dup_ctx *c, uint32_t b, uint32_t a)
{
    int32_t pb = rad__dup_priority(c, b), pa = rad__dup_priority(c, a);
    float ab = c->s->tri_areas[b], aa = c->s->tri_areas[a];
    int eb, ea;
    if (pb != pa) return pb > pa;
    eb = rad__dup_emits(c, b);
    ea = rad__dup_emits(c, a);
    if (eb != ea) return eb;
    if (ab != aa) return ab > aa;
    return c->s->tri_source[b] < c->s->tri_source[a];
}

/* Point p within tol of triangle t's plane and inside it grown by edge_tol (distance to each
 * edge's line). edge_tol is tiny against the covered triangle's size: with the plane
 * tolerance there, every sliver of a finely tessellated surface would count as covered by
 * its neighbour. */
static int rad__dup_inside(const rad_scene *s, uint32_t t, const float p[3], float tol, float edge_tol)
{
    const float *v = s->tri_verts + 9 * (size_t)t, *n = s->tri_normals + 3 * (size_t)t;
    double dp[3], dist;
    int e, k;
    for (k = 0; k < 3; ++k) dp[k] = (double)p[k] - v[k];
    dist = dp[0] * n[0] + dp[1] * n[1] + dp[2] * n[2];
    if (fabs(dist) > tol) return 0;
    for (e = 0; e < 3; ++e) {
        const float *p0 = v + 3 * e, *p1 = v + 3 * ((e + 1) % 3);
        double ed[3], w[3], en[3], len, side;
        for (k = 0; k < 3; ++k) {
            ed[k] = (double)p1[k] - p0[k];
            w[k] = (double)p[k] - p0[k];
        }
        /* inward edge normal in the plane: n x edge */
        en[0] = n[1] * ed[2] - n[2] * ed[1];
        en[1] = n[2] * ed[0] - n[0] * ed[2];
        en[2] = n[0] * ed[1] - n[1] * ed[0];
        len = sqrt(en[0] * en[0] + en[1] * en[1] + en[2] * en[2]);
        if (!(len > 0.0)) return 0;
        side = (w[0] * en[0] + w[1] * en[1] + w[2] * en[2]) / len;
        if (side < -edge_tol) return 0;
    }
    return 1;
}

static int rad__dup_visit(void *user, uint32_t b)
{
    rad__dup_query *q = (rad__dup_query *)user;
    const rad__dup_ctx *c = q->c;
    const rad_scene *s = c->s;
    const float *na = s->tri_normals + 3 * (size_t)q->a, *nb = s->tri_normals + 3 * (size_t)b;
    int i;
    if (b == q->a || RAD__DOT(na, nb) < 0.9995f || !rad__dup_wins(c, b, q->a)) return 0;
    for (i = 0; i < 7; ++i)
        if (!q->covered[i] && rad__dup_inside(s, b, q->pts[i], c->tol, q->edge_tol)) {
            q->covered[i] = 1;
            q->left--;
        }
    return q->left == 0;
}

static void rad__dup_task(void *ctx, size_t begin, size_t end)
{
    const rad__dup_ctx *c = (const rad__dup_ctx *)ctx;
    const rad_scene *s = c->s;
    size_t t;
    for (t = begin; t < end; ++t) {
        const float *v = s->tri_verts + 9 * t;
        rad__dup_query q;
        float lo[3], hi[3];
        int k, i;
        memset(&q, 0, sizeof q);
        q.c = c;
        q.a = (uint32_t)t;
        for (k = 0; k < 3; ++k) {
            lo[k] = fminf(v[k], fminf(v[3 + k], v[6 + k])) - c->tol;
            hi[k] = fmaxf(v[k], fmaxf(v[3 + k], v[6 + k])) + c->tol;
            for (i = 0; i < 3; ++i) {
                q.pts[i][k] = v[3 * i + k];
                q.pts[3 + i][k] = 0.5f * (v[3 * i + k] + v[3 * ((i + 1) % 3) + k]);
            }
            q.pts[6][k] = (v[k] + v[3 + k] + v[6 + k]) / 3.0f;
        }
        q.left = 7;
        q.edge_tol = 1e-3f * sqrtf(s->tri_areas[t]);
        rad__bvh_box_query(s->bvh, lo, hi, rad__dup_visit, &q);
        c->drop[t] = q.left == 0;
    }
}

size_t rad__scene_find_duplicates(const rad_scene *s, const rad_scene_desc *d, uint8_t *drop)
{
    rad__dup_ctx c;
    double diag = 0.0;
    size_t t, count = 0;
    int k;
    memset(drop, 0, s->tri_count);
    if (d->duplicate_distance < 0.0f || !s->bvh) return 0;
    for (k = 0; k < 3; ++k) diag += ((double)s->bmax[k] - s->bmin[k]) * ((double)s->bmax[k] - s->bmin[k]);
    c.s = s;
    c.d = d;
    c.tol = d->duplicate_distance > 0.0f ? d->duplicate_distance : (float)(1e-4 * sqrt(diag));
    c.drop = drop;
    rad__parallel_for(&s->hooks, rad__dup_task, &c, s->tri_count);
    for (t = 0; t < s->tri_count; ++t) count += drop[t];
    return count;
}
