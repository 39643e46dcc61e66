/* scene.c - validated, owned copy of the input triangles and materials, plus its BVH. */
#include "internal.h"

#include <math.h>
#include <string.h>

static rad_result rad__validate_materials(const rad_scene_desc *d)
{
    size_t m;
    int c;
    for (m = 0; m < d->material_count; ++m) {
        const rad_material *mat = &d->materials[m];
        for (c = 0; c < 3; ++c) {
            if (!rad__isfinite(mat->albedo[c]) || !rad__isfinite(mat->emission[c]))
                return RAD_ERROR_NONFINITE;
            /* Albedo 1 is refused: energy conservation needs rho < 1 for the series. */
            if (mat->albedo[c] < 0.0f || mat->albedo[c] >= 1.0f) return RAD_ERROR_BAD_MATERIAL;
            if (mat->emission[c] < 0.0f) return RAD_ERROR_BAD_MATERIAL;
        }
    }
    return RAD_OK;
}

static rad_result rad__scene_drop_duplicates(rad_scene *s, const rad_scene_desc *d);

/* The optional lightmap UVs: present together, indices in range, values finite (values outside
 * [0,1] are the lightmap's to refuse: the scene does not know what they will be used for). */
static rad_result rad__validate_uvs(const rad_scene_desc *d)
{
    size_t i;
    if (!d->uv_indices) return d->uvs || d->uv_count ? RAD_ERROR_INVALID_ARGUMENT : RAD_OK;
    if (!d->uvs || !d->uv_count) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->uv_count > ((size_t)-1) / 2u) return RAD_ERROR_LIMIT;
    for (i = 0; i < 2 * d->uv_count; ++i)
        if (!rad__isfinite(d->uvs[i])) return RAD_ERROR_NONFINITE;
    for (i = 0; i < 3 * d->triangle_count; ++i)
        if (d->uv_indices[i] >= d->uv_count) return RAD_ERROR_BAD_INDEX;
    return RAD_OK;
}

void rad_scene_destroy(rad_scene *s)
{
    rad_hooks hooks;
    if (!s) return;
    hooks = s->hooks;
    rad__bvh_destroy(&hooks, s->bvh);
    rad__free(&hooks, s->tri_verts);
    rad__free(&hooks, s->tri_normals);
    rad__free(&hooks, s->tri_areas);
    rad__free(&hooks, s->tri_material);
    rad__free(&hooks, s->materials);
    rad__free(&hooks, s->names);
    rad__free(&hooks, s->name_offset);
    rad__free(&hooks, s->emissive);
    rad__free(&hooks, s->tri_source);
    rad__free(&hooks, s->tri_uv);
    rad__free(&hooks, s);
}

rad_result rad_scene_create(const rad_scene_desc *d, rad_scene **out)
{
    rad_scene *s;
    size_t t, kept = 0, nemit = 0, i;
    rad_result r;
    if (!d || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if ((d->vertex_count && !d->positions) || (d->triangle_count && !d->indices))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (d->material_count == 0 || !d->materials) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->triangle_count == 0 || d->vertex_count == 0) return RAD_ERROR_EMPTY_SCENE;
    if (d->triangle_count > 0x7fffffffu || d->material_count > 0x7fffffffu) return RAD_ERROR_LIMIT;
    for (i = 0; i < d->vertex_count * 3; ++i)
        if (!rad__isfinite(d->positions[i])) return RAD_ERROR_NONFINITE;
    r = rad__validate_materials(d);
    if (r) return r;
    if (d->material_names)
        for (i = 0; i < d->material_count; ++i)
            if (d->material_names[i] && !memchr(d->material_names[i], 0, RAD_NAME_MAX + 1))
                return RAD_ERROR_LIMIT; /* a name longer than RAD_NAME_MAX */
    for (t = 0; t < d->triangle_count; ++t) {
        int k;
        for (k = 0; k < 3; ++k)
            if (d->indices[3 * t + k] >= d->vertex_count) return RAD_ERROR_BAD_INDEX;
        if (d->triangle_materials && d->triangle_materials[t] >= d->material_count)
            return RAD_ERROR_BAD_INDEX;
    }
    r = rad__validate_uvs(d);
    if (r) return r;

    s = (rad_scene *)rad__calloc(&d->hooks, 1, sizeof *s);
    if (!s) return RAD_ERROR_OUT_OF_MEMORY;
    s->hooks = d->hooks;
    s->tri_verts = (float *)rad__calloc(&s->hooks, d->triangle_count, 9 * sizeof(float));
    s->tri_normals = (float *)rad__calloc(&s->hooks, d->triangle_count, 3 * sizeof(float));
    s->tri_areas = (float *)rad__calloc(&s->hooks, d->triangle_count, sizeof(float));
    s->tri_material = (uint32_t *)rad__calloc(&s->hooks, d->triangle_count, sizeof(uint32_t));
    s->materials = (rad_material *)rad__calloc(&s->hooks, d->material_count, sizeof(rad_material));
    s->tri_source = (uint32_t *)rad__calloc(&s->hooks, d->triangle_count, sizeof(uint32_t));
    if (d->uv_indices) s->tri_uv = (float *)rad__calloc(&s->hooks, d->triangle_count, 6 * sizeof(float));
    if (!s->tri_verts || !s->tri_normals || !s->tri_areas || !s->tri_material || !s->materials ||
        !s->tri_source || (d->uv_indices && !s->tri_uv)) {
        rad_scene_destroy(s);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    memcpy(s->materials, d->materials, d->material_count * sizeof(rad_material));
    s->material_count = (uint32_t)d->material_count;
    r = rad__scene_copy_names(s, d->material_names);
    if (r) {
        rad_scene_destroy(s);
        return r;
    }
    s->input_triangle_count = d->triangle_count;
    for (i = 0; i < 3; ++i) {
        s->bmin[i] = 3.4e38f;
        s->bmax[i] = -3.4e38f;
    }

    for (t = 0; t < d->triangle_count; ++t) {
        const float *a = d->positions + 3 * (size_t)d->indices[3 * t];
        const float *b = d->positions + 3 * (size_t)d->indices[3 * t + 1];
        const float *c = d->positions + 3 * (size_t)d->indices[3 * t + 2];
        double e1[3], e2[3], cr[3], len, scale;
        int k;
        for (k = 0; k < 3; ++k) {
            e1[k] = (double)b[k] - a[k];
            e2[k] = (double)c[k] - a[k];
        }
        cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
        cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
        cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
        len = sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        scale = (RAD__DOT(e1, e1) + RAD__DOT(e2, e2));
        /* Degenerate: zero area, or so thin that its normal is noise. */
        if (!(len > 1e-12 * scale) || !rad__isfinite(len)) {
            s->degenerate_count++;
            continue;
        }
        memcpy(s->tri_verts + 9 * kept, a, 3 * sizeof(float));
        memcpy(s->tri_verts + 9 * kept + 3, b, 3 * sizeof(float));
        memcpy(s->tri_verts + 9 * kept + 6, c, 3 * sizeof(float));
        for (k = 0; k < 3; ++k) {
            s->tri_normals[3 * kept + k] = (float)(cr[k] / len);
            s->bmin[k] = fminf(s->bmin[k], fminf(a[k], fminf(b[k], c[k])));
            s->bmax[k] = fmaxf(s->bmax[k], fmaxf(a[k], fmaxf(b[k], c[k])));
        }
        s->tri_areas[kept] = (float)(0.5 * len);
        s->tri_source[kept] = (uint32_t)t;
        for (k = 0; s->tri_uv && k < 3; ++k)
            memcpy(s->tri_uv + 6 * kept + 2 * k, d->uvs + 2 * (size_t)d->uv_indices[3 * t + k], 2 * sizeof(float));
        s->total_area += 0.5 * len;
        s->tri_material[kept] = d->triangle_materials ? d->triangle_materials[t] : 0;
        {
            const float *em = s->materials[s->tri_material[kept]].emission;
            if (em[0] > 0.0f || em[1] > 0.0f || em[2] > 0.0f) nemit++;
        }
        kept++;
    }
    s->tri_count = (uint32_t)kept;
    if (kept == 0) {
        rad_scene_destroy(s);
        return RAD_ERROR_EMPTY_SCENE;
    }
    r = rad__bvh_build(&s->hooks, s->tri_verts, s->tri_count, &s->bvh);
    if (r) {
        rad_scene_destroy(s);
        return r;
    }
    r = rad__scene_drop_duplicates(s, d);
    if (r) {
        rad_scene_destroy(s);
        return r;
    }
    nemit = 0;
    for (t = 0; t < s->tri_count; ++t) {
        const float *em = s->materials[s->tri_material[t]].emission;
        if (em[0] > 0.0f || em[1] > 0.0f || em[2] > 0.0f) nemit++;
    }
    if (nemit) {
        s->emissive = (uint32_t *)rad__calloc(&s->hooks, nemit, sizeof(uint32_t));
        if (!s->emissive) {
            rad_scene_destroy(s);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        for (t = 0; t < s->tri_count; ++t) {
            const float *em = s->materials[s->tri_material[t]].emission;
            if (em[0] > 0.0f || em[1] > 0.0f || em[2] > 0.0f) s->emissive[s->emissive_count++] = (uint32_t)t;
        }
    }
    *out = s;
    return RAD_OK;
}

/* Finds and removes duplicates (rad/duplicates.c), then rebuilds the BVH over what is left. */
static rad_result rad__scene_drop_duplicates(rad_scene *s, const rad_scene_desc *d)
{
    uint8_t *drop;
    size_t count, t, k = 0;
    if (d->duplicate_distance < 0.0f || s->tri_count < 2) return RAD_OK;
    drop = (uint8_t *)rad__calloc(&s->hooks, s->tri_count, 1);
    if (!drop) return RAD_ERROR_OUT_OF_MEMORY;
    count = rad__scene_find_duplicates(s, d, drop);
    if (count == 0) {
        rad__free(&s->hooks, drop);
        return RAD_OK;
    }
    for (t = 0; t < s->tri_count; ++t) {
        if (drop[t]) {
            s->duplicate_area += s->tri_areas[t];
            continue;
        }
        if (k != t) {
            memmove(s->tri_verts + 9 * k, s->tri_verts + 9 * t, 9 * sizeof(float));
            memmove(s->tri_normals + 3 * k, s->tri_normals + 3 * t, 3 * sizeof(float));
            s->tri_areas[k] = s->tri_areas[t];
            s->tri_material[k] = s->tri_material[t];
            s->tri_source[k] = s->tri_source[t];
            if (s->tri_uv) memmove(s->tri_uv + 6 * k, s->tri_uv + 6 * t, 6 * sizeof(float));
        }
        k++;
    }
    rad__free(&s->hooks, drop);
    s->duplicate_count = count;
    s->total_area -= s->duplicate_area;
    s->tri_count = (uint32_t)k;
    rad__bvh_destroy(&s->hooks, s->bvh);
    s->bvh = NULL;
    return rad__bvh_build(&s->hooks, s->tri_verts, s->tri_count, &s->bvh);
}

rad_result rad_scene_get_info(const rad_scene *s, rad_scene_info *info)
{
    int k;
    if (!s || !info) return RAD_ERROR_INVALID_ARGUMENT;
    memset(info, 0, sizeof *info);
    info->triangle_count = s->tri_count;
    info->degenerate_triangles = s->degenerate_count;
    info->duplicate_triangles = s->duplicate_count;
    info->duplicate_area = s->duplicate_area;
    info->emissive_triangles = s->emissive_count;
    info->material_count = s->material_count;
    for (k = 0; k < 3; ++k) {
        info->bounds_min[k] = s->bmin[k];
        info->bounds_max[k] = s->bmax[k];
    }
    info->total_area = s->total_area;
    info->has_uvs = s->tri_uv != NULL;
    return RAD_OK;
}

rad_result rad__scene_copy_names(rad_scene *s, const char *const *names)
{
    size_t total = 0, len;
    uint32_t m;
    int any = 0;
    for (m = 0; names && m < s->material_count; ++m)
        if (names[m]) {
            total += strlen(names[m]);
            any |= names[m][0] != 0;
        }
    if (!any) return RAD_OK; /* all unnamed: nothing kept */
    s->names = (char *)rad__alloc(&s->hooks, total + s->material_count);
    s->name_offset = (uint32_t *)rad__calloc(&s->hooks, s->material_count, sizeof(uint32_t));
    if (!s->names || !s->name_offset) return RAD_ERROR_OUT_OF_MEMORY;
    for (total = 0, m = 0; m < s->material_count; ++m) {
        len = names[m] ? strlen(names[m]) : 0;
        s->name_offset[m] = (uint32_t)total;
        if (len) memcpy(s->names + total, names[m], len);
        s->names[total + len] = 0;
        total += len + 1;
    }
    return RAD_OK;
}

const char *rad__scene_name(const rad_scene *s, uint32_t m)
{
    return s->names && m < s->material_count ? s->names + s->name_offset[m] : "";
}

rad_result rad_scene_get_material(const rad_scene *s, uint32_t m, rad_material *values, const char **name)
{
    if (!s || m >= s->material_count) return RAD_ERROR_INVALID_ARGUMENT;
    if (values) *values = s->materials[m];
    if (name) *name = rad__scene_name(s, m);
    return RAD_OK;
}

rad_result rad_scene_get_triangle_material(const rad_scene *s, uint32_t t, uint32_t *material)
{
    if (!s || !material || t >= s->tri_count) return RAD_ERROR_INVALID_ARGUMENT;
    *material = s->tri_material[t];
    return RAD_OK;
}

rad_result rad_scene_get_triangle_source(const rad_scene *s, uint32_t t, uint32_t *source)
{
    if (!s || !source || t >= s->tri_count) return RAD_ERROR_INVALID_ARGUMENT;
    *source = s->tri_source ? s->tri_source[t] : t;
    return RAD_OK;
}

rad_result rad_scene_find_material(const rad_scene *s, const char *name, uint32_t *material)
{
    uint32_t m;
    if (!s || !name || !material) return RAD_ERROR_INVALID_ARGUMENT;
    for (m = 0; m < s->material_count; ++m)
        if (strcmp(rad__scene_name(s, m), name) == 0 && name[0]) {
            *material = m;
            return RAD_OK;
        }
    return RAD_ERROR_NOT_FOUND;
}

rad_result rad_scene_get_triangle(const rad_scene *s, uint32_t t, float verts[9], float normal[3],
                                  rad_material *material)
{
    if (!s || t >= s->tri_count) return RAD_ERROR_INVALID_ARGUMENT;
    if (verts) memcpy(verts, s->tri_verts + 9 * (size_t)t, 9 * sizeof(float));
    if (normal) memcpy(normal, s->tri_normals + 3 * (size_t)t, 3 * sizeof(float));
    if (material) *material = s->materials[s->tri_material[t]];
    return RAD_OK;
}

rad_result rad_scene_get_triangle_uvs(const rad_scene *s, uint32_t t, float uvs[6])
{
    if (!s || !uvs || t >= s->tri_count) return RAD_ERROR_INVALID_ARGUMENT;
    if (!s->tri_uv) return RAD_ERROR_NOT_FOUND;
    memcpy(uvs, s->tri_uv + 6 * (size_t)t, 6 * sizeof(float));
    return RAD_OK;
}

rad_result rad_scene_intersect(const rad_scene *s, size_t count, const float *origins,
                               const float *dirs, const float *tmax, rad_hit *hits)
{
    size_t i;
    if (!s || (count && (!origins || !dirs || !hits))) return RAD_ERROR_INVALID_ARGUMENT;
    for (i = 0; i < count; ++i) {
        float t, u, v;
        uint32_t tri;
        float tm = tmax ? tmax[i] : 3.4e38f;
        if (rad__bvh_intersect(s->bvh, origins + 3 * i, dirs + 3 * i, 0.0f, tm, &t, &tri, &u, &v)) {
            hits[i].t = t;
            hits[i].triangle = tri;
            hits[i].u = u;
            hits[i].v = v;
        } else {
            hits[i].t = tm;
            hits[i].triangle = UINT32_MAX;
            hits[i].u = hits[i].v = 0.0f;
        }
    }
    return RAD_OK;
}
