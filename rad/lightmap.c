/* lightmap.c - lightmap texels as receivers (rad_lightmap in rad.h): the layout (the automatic
 * atlas of rad/atlas.c, or the caller's UVs), a conservative rasterisation of every triangle
 * into it (each texel whose square the triangle overlaps gets the triangle's point nearest the
 * texel centre; where triangles share a texel the nearest point wins), the irradiance there
 * from the patches (interpolating or final gather, optional direct light), the dilation into
 * the gutter, and bilinear fetches. */
#include "lightmap.h"

#include <math.h>
#include <string.h>

void rad_lightmap_destroy(rad_lightmap *lm)
{
    rad_hooks hk;
    if (!lm) return;
    hk = lm->hooks;
    rad__free(&hk, lm->tri_uv);
    rad__free(&hk, lm->tri_nrm);
    rad__free(&hk, lm->tri_chart);
    rad__free(&hk, lm->charts);
    rad__free(&hk, lm->tex_pos);
    rad__free(&hk, lm->tex_tri);
    rad__free(&hk, lm);
}

/* UVs this far outside [0,1] are still taken (rounding in exporters); farther is an error. */
#define RAD__LM_UV_SLACK 1e-4f

/* Caller UVs, checked, into texel units. */
static rad_result rad__lm_caller_uvs(rad_lightmap *lm, const rad_scene *s, const rad_lightmap_desc *d)
{
    uint32_t t;
    size_t i;
    if (!d->uvs && d->uv_count) return RAD_ERROR_INVALID_ARGUMENT;
    for (i = 0; i < 2 * d->uv_count; ++i)
        if (!rad__isfinite(d->uvs[i])) return RAD_ERROR_NONFINITE;
    lm->width = d->width ? d->width : d->size ? d->size : 512u;
    lm->height = d->height ? d->height : d->size ? d->size : 512u;
    if (lm->width > RAD__LM_MAX_SIDE || lm->height > RAD__LM_MAX_SIDE) return RAD_ERROR_LIMIT;
    lm->tri_uv = (float *)rad__calloc(&lm->hooks, s->tri_count, 6 * sizeof(float));
    lm->tri_chart = (uint32_t *)rad__calloc(&lm->hooks, s->tri_count, sizeof(uint32_t));
    lm->charts = (rad_lightmap_chart *)rad__calloc(&lm->hooks, 1, sizeof *lm->charts);
    if (!lm->tri_uv || !lm->tri_chart || !lm->charts) return RAD_ERROR_OUT_OF_MEMORY;
    for (t = 0; t < s->tri_count; ++t) {
        uint32_t src = s->tri_source[t], k;
        if (src >= d->uv_triangle_count) return RAD_ERROR_BAD_INDEX;
        for (k = 0; k < 3; ++k) {
            uint32_t ui = d->uv_indices[3 * (size_t)src + k];
            if (ui >= d->uv_count) return RAD_ERROR_BAD_INDEX;
            /* lightmap UVs address one atlas: tiling texture coordinates are not lightmap UVs */
            if (!(d->uvs[2 * (size_t)ui] >= -RAD__LM_UV_SLACK && d->uvs[2 * (size_t)ui] <= 1.0f + RAD__LM_UV_SLACK &&
                  d->uvs[2 * (size_t)ui + 1] >= -RAD__LM_UV_SLACK && d->uvs[2 * (size_t)ui + 1] <= 1.0f + RAD__LM_UV_SLACK))
                return RAD_ERROR_INVALID_ARGUMENT;
            lm->tri_uv[6 * (size_t)t + 2 * k] = d->uvs[2 * (size_t)ui] * (float)lm->width;
            lm->tri_uv[6 * (size_t)t + 2 * k + 1] = d->uvs[2 * (size_t)ui + 1] * (float)lm->height;
        }
        lm->tri_chart[t] = UINT32_MAX;
    }
    lm->uv_source = RAD_LIGHTMAP_UVS_DESC;
    return RAD_OK;
}

/* The scene's own UVs (rad_scene_desc.uvs), checked as caller UVs are, into texel units. */
static rad_result rad__lm_scene_uvs(rad_lightmap *lm, const rad_scene *s, const rad_lightmap_desc *d)
{
    size_t i, n = (size_t)s->tri_count * 6u;
    if (d->texel_size > 0.0f) return RAD_ERROR_INVALID_ARGUMENT; /* the UVs fix the layout */
    lm->width = d->width ? d->width : d->size ? d->size : 512u;
    lm->height = d->height ? d->height : d->size ? d->size : 512u;
    if (lm->width > RAD__LM_MAX_SIDE || lm->height > RAD__LM_MAX_SIDE) return RAD_ERROR_LIMIT;
    lm->tri_uv = (float *)rad__calloc(&lm->hooks, s->tri_count, 6 * sizeof(float));
    lm->tri_chart = (uint32_t *)rad__calloc(&lm->hooks, s->tri_count, sizeof(uint32_t));
    lm->charts = (rad_lightmap_chart *)rad__calloc(&lm->hooks, 1, sizeof *lm->charts);
    if (!lm->tri_uv || !lm->tri_chart || !lm->charts) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < n; ++i) {
        float u = s->tri_uv[i];
        if (!(u >= -RAD__LM_UV_SLACK && u <= 1.0f + RAD__LM_UV_SLACK)) return RAD_ERROR_INVALID_ARGUMENT;
        lm->tri_uv[i] = u * (float)(i % 2 ? lm->height : lm->width);
    }
    for (i = 0; i < s->tri_count; ++i) lm->tri_chart[i] = UINT32_MAX;
    lm->uv_source = RAD_LIGHTMAP_UVS_SCENE;
    return RAD_OK;
}

/* The point of triangle (a, b, c) nearest p, as barycentrics w (of a, b, c); returns the
 * squared distance. */
static double rad__lm_closest(const double a[2], const double b[2], const double c[2], const double p[2], double w[3])
{
    const double *v[3];
    double e0x = b[0] - a[0], e0y = b[1] - a[1], e1x = c[0] - a[0], e1y = c[1] - a[1];
    double den = e0x * e1y - e0y * e1x, best = -1.0;
    int k;
    v[0] = a, v[1] = b, v[2] = c;
    if (fabs(den) > 0.0) {
        double px = p[0] - a[0], py = p[1] - a[1];
        double l1 = (px * e1y - py * e1x) / den, l2 = (e0x * py - e0y * px) / den;
        if (l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0) {
            w[0] = 1.0 - l1 - l2, w[1] = l1, w[2] = l2;
            return 0.0;
        }
    }
    for (k = 0; k < 3; ++k) {
        const double *s = v[k], *e = v[(k + 1) % 3];
        double dx = e[0] - s[0], dy = e[1] - s[1], l2 = dx * dx + dy * dy, u = 0.0, qx, qy, d2;
        if (l2 > 0.0) u = ((p[0] - s[0]) * dx + (p[1] - s[1]) * dy) / l2;
        u = u < 0.0 ? 0.0 : u > 1.0 ? 1.0 : u;
        qx = s[0] + u * dx - p[0];
        qy = s[1] + u * dy - p[1];
        d2 = qx * qx + qy * qy;
        if (best < 0.0 || d2 < best) {
            best = d2;
            w[k] = 1.0 - u, w[(k + 1) % 3] = u, w[(k + 2) % 3] = 0.0;
        }
    }
    return best;
}

/* 1 when the open square [x, x+1] x [y, y+1] and the triangle overlap (separating axes: the
 * square's two and the triangle's three edge normals). */
static int rad__lm_overlap(const double v[3][2], double x, double y)
{
    double sq[4][2], area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
    const double tol = 1e-9;
    int k, j;
    sq[0][0] = x, sq[0][1] = y;
    sq[1][0] = x + 1, sq[1][1] = y;
    sq[2][0] = x + 1, sq[2][1] = y + 1;
    sq[3][0] = x, sq[3][1] = y + 1;
    if (area == 0.0) return 1; /* a line in UV space: the bounding box decided */
    for (k = 0; k < 3; ++k) {
        const double *s = v[k], *e = v[(k + 1) % 3];
        /* inward normal of edge k (for a counter-clockwise triangle: left of s -> e) */
        double nx = -(e[1] - s[1]), ny = e[0] - s[0], out = 1;
        if (area < 0.0) nx = -nx, ny = -ny;
        for (j = 0; j < 4; ++j)
            if ((sq[j][0] - s[0]) * nx + (sq[j][1] - s[1]) * ny > tol * (fabs(nx) + fabs(ny))) {
                out = 0;
                break;
            }
        if (out) return 0;
    }
    return 1;
}

static rad_result rad__lm_rasterise(rad_lightmap *lm, const rad_scene *s)
{
    size_t ntex = (size_t)lm->width * lm->height, i;
    float *best = (float *)rad__alloc(&lm->hooks, ntex * sizeof(float));
    float *bary = (float *)rad__alloc(&lm->hooks, ntex * 2 * sizeof(float));
    double scale = 0.0, off;
    uint32_t t;
    int k;
    if (!best || !bary) {
        rad__free(&lm->hooks, best);
        rad__free(&lm->hooks, bary);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (i = 0; i < ntex; ++i) {
        best[i] = 3.4e38f;
        lm->tex_tri[i] = UINT32_MAX;
    }
    for (t = 0; t < lm->tri_count; ++t) {
        double v[3][2], lo[2], hi[2];
        long x0, x1, y0, y1, x, y;
        for (k = 0; k < 3; ++k) {
            v[k][0] = lm->tri_uv[6 * (size_t)t + 2 * (size_t)k];
            v[k][1] = lm->tri_uv[6 * (size_t)t + 2 * (size_t)k + 1];
        }
        for (k = 0; k < 2; ++k) {
            lo[k] = v[0][k] < v[1][k] ? v[0][k] : v[1][k];
            lo[k] = v[2][k] < lo[k] ? v[2][k] : lo[k];
            hi[k] = v[0][k] > v[1][k] ? v[0][k] : v[1][k];
            hi[k] = v[2][k] > hi[k] ? v[2][k] : hi[k];
        }
        /* texels whose open square meets [lo, hi]; a point exactly on a texel edge counts */
        x0 = (long)floor(lo[0]), y0 = (long)floor(lo[1]);
        x1 = (long)ceil(hi[0]) - 1, y1 = (long)ceil(hi[1]) - 1;
        if (x1 < x0) x1 = x0;
        if (y1 < y0) y1 = y0;
        if (x0 < 0) x0 = 0;
        if (y0 < 0) y0 = 0;
        if (x1 >= (long)lm->width) x1 = (long)lm->width - 1;
        if (y1 >= (long)lm->height) y1 = (long)lm->height - 1;
        for (y = y0; y <= y1; ++y)
            for (x = x0; x <= x1; ++x) {
                double c[2], w[3], d2;
                size_t ti = (size_t)y * lm->width + (size_t)x;
                if (!rad__lm_overlap((const double(*)[2])v, (double)x, (double)y)) continue;
                c[0] = x + 0.5, c[1] = y + 0.5;
                d2 = rad__lm_closest(v[0], v[1], v[2], c, w);
                if (!(d2 < best[ti])) continue;
                best[ti] = (float)d2;
                lm->tex_tri[ti] = t;
                bary[2 * ti] = (float)w[1];
                bary[2 * ti + 1] = (float)w[2];
            }
    }
    /* receivers, a little off the surface (shadow and gather rays must not start inside it) */
    for (k = 0; k < 3; ++k) {
        double m = fabs(s->bmin[k]) > fabs(s->bmax[k]) ? fabs(s->bmin[k]) : fabs(s->bmax[k]);
        if (m > scale) scale = m;
    }
    off = 1e-5 * (scale > 0.0 ? scale : 1.0);
    lm->covered = 0;
    for (i = 0; i < ntex; ++i) {
        uint32_t tri = lm->tex_tri[i];
        const float *p, *n;
        double w1, w2;
        if (tri == UINT32_MAX) continue;
        p = s->tri_verts + 9 * (size_t)tri;
        n = s->tri_normals + 3 * (size_t)tri;
        w1 = bary[2 * i], w2 = bary[2 * i + 1];
        for (k = 0; k < 3; ++k)
            lm->tex_pos[3 * i + (size_t)k] = (float)((1.0 - w1 - w2) * p[k] + w1 * p[3 + k] + w2 * p[6 + k] + off * n[k]);
        lm->covered++;
    }
    rad__free(&lm->hooks, best);
    rad__free(&lm->hooks, bary);
    return RAD_OK;
}

rad_result rad_lightmap_create(const rad_lightmap_desc *d, rad_lightmap **out)
{
    rad_lightmap *lm;
    const rad_scene *s;
    rad_result r;
    size_t ntex;
    if (out) *out = NULL;
    if (!d || !out || !d->scene) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->texel_size >= 0.0f) || !rad__isfinite(d->texel_size)) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->chart_cos >= -1.0f && d->chart_cos < 1.0f) || !(d->weld >= 0.0f) || !rad__isfinite(d->weld))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (d->gutter % 2 || d->gutter > 64) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->size > RAD__LM_MAX_SIDE || d->width > RAD__LM_MAX_SIDE || d->height > RAD__LM_MAX_SIDE) return RAD_ERROR_LIMIT;
    if (d->uv_indices == NULL && (d->uvs || d->uv_count || d->uv_triangle_count)) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->uv_indices && d->force_atlas) return RAD_ERROR_INVALID_ARGUMENT; /* asks for both layouts */
    s = d->scene;
    lm = (rad_lightmap *)rad__calloc(&d->hooks, 1, sizeof *lm);
    if (!lm) return RAD_ERROR_OUT_OF_MEMORY;
    lm->hooks = d->hooks;
    lm->tri_count = s->tri_count;
    lm->gutter = d->gutter ? d->gutter : 2u;
    lm->tri_nrm = (float *)rad__calloc(&lm->hooks, s->tri_count, 3 * sizeof(float));
    if (!lm->tri_nrm) {
        rad_lightmap_destroy(lm);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    memcpy(lm->tri_nrm, s->tri_normals, (size_t)s->tri_count * 3 * sizeof(float));
    if (d->uv_indices) r = rad__lm_caller_uvs(lm, s, d);
    else if (s->tri_uv && !d->force_atlas) r = rad__lm_scene_uvs(lm, s, d);
    else r = rad__atlas_build(lm, s, d);
    if (r) {
        rad_lightmap_destroy(lm);
        return r;
    }
    ntex = (size_t)lm->width * lm->height;
    lm->tex_pos = (float *)rad__calloc(&lm->hooks, ntex, 3 * sizeof(float));
    lm->tex_tri = (uint32_t *)rad__calloc(&lm->hooks, ntex, sizeof(uint32_t));
    if (!lm->tex_pos || !lm->tex_tri) {
        rad_lightmap_destroy(lm);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    r = rad__lm_rasterise(lm, s);
    if (r) {
        rad_lightmap_destroy(lm);
        return r;
    }
    *out = lm;
    return RAD_OK;
}

rad_result rad_lightmap_get_info(const rad_lightmap *lm, rad_lightmap_info *info)
{
    size_t ntex;
    if (!lm || !info) return RAD_ERROR_INVALID_ARGUMENT;
    ntex = (size_t)lm->width * lm->height;
    memset(info, 0, sizeof *info);
    info->width = lm->width;
    info->height = lm->height;
    info->texel_size = lm->texel;
    info->charts = lm->chart_count;
    info->gutter = lm->gutter;
    info->triangle_count = lm->tri_count;
    info->texels_covered = lm->covered;
    info->uv_source = lm->uv_source;
    info->bytes = sizeof *lm + (uint64_t)ntex * 16u + (uint64_t)lm->tri_count * 40u +
                  (uint64_t)lm->chart_count * sizeof(rad_lightmap_chart);
    return RAD_OK;
}

rad_result rad_lightmap_get_triangles(const rad_lightmap *lm, float *uvs, uint32_t *charts, size_t count)
{
    size_t i;
    if (!lm) return RAD_ERROR_INVALID_ARGUMENT;
    if (count != lm->tri_count) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; uvs && i < count; ++i) {
        int k;
        for (k = 0; k < 3; ++k) {
            uvs[6 * i + 2 * (size_t)k] = lm->tri_uv[6 * i + 2 * (size_t)k] / (float)lm->width;
            uvs[6 * i + 2 * (size_t)k + 1] = lm->tri_uv[6 * i + 2 * (size_t)k + 1] / (float)lm->height;
        }
    }
    if (charts) memcpy(charts, lm->tri_chart, count * sizeof(uint32_t));
    return RAD_OK;
}

rad_result rad_lightmap_get_charts(const rad_lightmap *lm, rad_lightmap_chart *charts, size_t capacity, size_t *count)
{
    if (!lm || !count) return RAD_ERROR_INVALID_ARGUMENT;
    *count = lm->chart_count;
    if (!charts) return RAD_OK;
    if (capacity < lm->chart_count) return RAD_ERROR_SIZE_MISMATCH;
    if (lm->chart_count) memcpy(charts, lm->charts, lm->chart_count * sizeof *charts);
    return RAD_OK;
}

rad_result rad_lightmap_get_texels(const rad_lightmap *lm, float *positions, float *normals, uint32_t *triangles,
                                   size_t count)
{
    size_t i;
    if (!lm) return RAD_ERROR_INVALID_ARGUMENT;
    if (count != (size_t)lm->width * lm->height) return RAD_ERROR_SIZE_MISMATCH;
    if (positions) memcpy(positions, lm->tex_pos, count * 3 * sizeof(float));
    if (triangles) memcpy(triangles, lm->tex_tri, count * sizeof(uint32_t));
    for (i = 0; normals && i < count; ++i) {
        uint32_t t = lm->tex_tri[i];
        int k;
        for (k = 0; k < 3; ++k) normals[3 * i + (size_t)k] = t == UINT32_MAX ? 0.0f : lm->tri_nrm[3 * (size_t)t + (size_t)k];
    }
    return RAD_OK;
}

/* Fills the empty texels next to filled ones, pass after pass (mask: 0 empty, p + 1 filled in
 * pass p, 1 covered); a pass reads only texels filled before it. */
static void rad__lm_dilate(uint32_t W, uint32_t H, float *atlas, uint8_t *mask, uint32_t passes)
{
    uint32_t p, x, y;
    for (p = 1; p <= passes; ++p) {
        uint8_t lvl = (uint8_t)(p < 254 ? p : 254);
        int any = 0;
        for (y = 0; y < H; ++y)
            for (x = 0; x < W; ++x) {
                size_t i = (size_t)y * W + x;
                double sum[3] = {0.0, 0.0, 0.0};
                int n = 0, dx, dy, k;
                if (mask[i]) continue;
                for (dy = -1; dy <= 1; ++dy)
                    for (dx = -1; dx <= 1; ++dx) {
                        long xx = (long)x + dx, yy = (long)y + dy;
                        size_t j;
                        if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= (long)W || yy >= (long)H) continue;
                        j = (size_t)yy * W + (size_t)xx;
                        if (!mask[j] || mask[j] > lvl) continue;
                        for (k = 0; k < 3; ++k) sum[k] += atlas[3 * j + (size_t)k];
                        n++;
                    }
                if (!n) continue;
                for (k = 0; k < 3; ++k) atlas[3 * i + (size_t)k] = (float)(sum[k] / n);
                mask[i] = (uint8_t)(lvl + 1);
                any = 1;
            }
        if (!any) break;
    }
}

rad_result rad_lightmap_evaluate(const rad_lightmap *lm, const rad_bake *bake, const rad_lightmap_eval_desc *d, float *atlas,
                                 size_t atlas_count)
{
    size_t ntex, nc = 0, i, j;
    const rad_scene *s;
    rad_bake_info info;
    uint32_t *idx = NULL;
    float *pos = NULL, *nrm = NULL, *e = NULL, *ed = NULL;
    uint8_t *mask = NULL;
    rad_result r = RAD_OK;
    if (!lm || !bake || !d || !atlas || !d->patch_values) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->gather > RAD_LIGHTMAP_GATHER_FINAL) return RAD_ERROR_INVALID_ARGUMENT;
    ntex = (size_t)lm->width * lm->height;
    if (atlas_count != 3 * ntex) return RAD_ERROR_SIZE_MISMATCH;
    s = rad_bake_scene(bake);
    rad_bake_get_info(bake, &info);
    if (s->tri_count != lm->tri_count || d->patch_values_count != 3 * (size_t)info.patch_count) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; i < d->patch_values_count; ++i)
        if (!rad__isfinite(d->patch_values[i])) return RAD_ERROR_NONFINITE;
    idx = (uint32_t *)rad__calloc(&lm->hooks, lm->covered ? lm->covered : 1, sizeof(uint32_t));
    pos = (float *)rad__calloc(&lm->hooks, lm->covered ? lm->covered : 1, 3 * sizeof(float));
    nrm = (float *)rad__calloc(&lm->hooks, lm->covered ? lm->covered : 1, 3 * sizeof(float));
    e = (float *)rad__calloc(&lm->hooks, lm->covered ? lm->covered : 1, 3 * sizeof(float));
    mask = (uint8_t *)rad__calloc(&lm->hooks, ntex, 1);
    if (d->direct) ed = (float *)rad__calloc(&lm->hooks, lm->covered ? lm->covered : 1, 3 * sizeof(float));
    if (!idx || !pos || !nrm || !e || !mask || (d->direct && !ed)) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (i = 0; i < ntex; ++i) {
        uint32_t t = lm->tex_tri[i];
        if (t == UINT32_MAX) continue;
        idx[nc] = (uint32_t)i;
        memcpy(pos + 3 * nc, lm->tex_pos + 3 * i, 3 * sizeof(float));
        memcpy(nrm + 3 * nc, lm->tri_nrm + 3 * (size_t)t, 3 * sizeof(float));
        nc++;
    }
    if (nc) {
        rad_output_transfer_info ti;
        if (d->transfer && (rad_output_transfer_get_info(d->transfer, &ti) != RAD_OK || ti.receivers != nc))
            r = RAD_ERROR_SIZE_MISMATCH;
        else if (d->transfer) /* the precomputed output transfer (rad/output_transfer.c) */
            r = rad_output_transfer_evaluate(d->transfer, d->patch_values, d->patch_values_count, e, 3 * nc);
        else if (d->gather == RAD_LIGHTMAP_GATHER_FINAL)
            r = rad_bake_final_gather(bake, &d->final_gather, nc, pos, nrm, d->patch_values, d->patch_values_count, e);
        else
            r = rad_bake_gather(bake, nc, pos, nrm, d->patch_values, e);
        if (!r && d->direct) r = rad_scene_direct_at(s, d->direct, nc, pos, nrm, d->seed, ed);
        if (r) goto done;
    }
    memset(atlas, 0, atlas_count * sizeof(float));
    for (j = 0; j < nc; ++j) {
        int k;
        for (k = 0; k < 3; ++k) atlas[3 * (size_t)idx[j] + (size_t)k] = e[3 * j + (size_t)k] + (ed ? ed[3 * j + (size_t)k] : 0.0f);
        mask[idx[j]] = 1;
    }
    rad__lm_dilate(lm->width, lm->height, atlas, mask, d->dilate ? d->dilate : lm->gutter);
done:
    rad__free(&lm->hooks, idx);
    rad__free(&lm->hooks, pos);
    rad__free(&lm->hooks, nrm);
    rad__free(&lm->hooks, e);
    rad__free(&lm->hooks, ed);
    rad__free(&lm->hooks, mask);
    return r;
}

rad_result rad_lightmap_sample(const rad_lightmap *lm, const float *atlas, size_t atlas_count, size_t count,
                               const uint32_t *tris, const float *bary, float *out)
{
    size_t i;
    long W, H;
    if (!lm || (count && (!atlas || !tris || !bary || !out))) return RAD_ERROR_INVALID_ARGUMENT;
    if (atlas_count != 3 * (size_t)lm->width * lm->height) return RAD_ERROR_SIZE_MISMATCH;
    W = (long)lm->width, H = (long)lm->height;
    for (i = 0; i < count; ++i) {
        uint32_t t = tris[i];
        const float *uv;
        double b1 = bary[2 * i], b2 = bary[2 * i + 1], x, y, fx, fy, acc[3] = {0.0, 0.0, 0.0};
        long x0, y0, dx, dy;
        int k;
        if (t >= lm->tri_count) return RAD_ERROR_BAD_INDEX;
        if (!rad__isfinite(b1) || !rad__isfinite(b2)) return RAD_ERROR_NONFINITE;
        uv = lm->tri_uv + 6 * (size_t)t;
        x = (1.0 - b1 - b2) * uv[0] + b1 * uv[2] + b2 * uv[4] - 0.5;
        y = (1.0 - b1 - b2) * uv[1] + b1 * uv[3] + b2 * uv[5] - 0.5;
        x0 = (long)floor(x), y0 = (long)floor(y);
        fx = x - x0, fy = y - y0;
        for (dy = 0; dy <= 1; ++dy)
            for (dx = 0; dx <= 1; ++dx) {
                long xx = x0 + dx, yy = y0 + dy;
                double w = (dx ? fx : 1.0 - fx) * (dy ? fy : 1.0 - fy);
                const float *v;
                xx = xx < 0 ? 0 : xx >= W ? W - 1 : xx;
                yy = yy < 0 ? 0 : yy >= H ? H - 1 : yy;
                v = atlas + 3 * ((size_t)yy * (size_t)W + (size_t)xx);
                for (k = 0; k < 3; ++k) acc[k] += w * v[k];
            }
        for (k = 0; k < 3; ++k) out[3 * i + (size_t)k] = (float)acc[k];
    }
    return RAD_OK;
}
