/* emitters.c - per-material direct-light bases: emitters whose radiance changes every frame
 * (rad_emitters in rad.h). Direct light is linear in each emitter's radiance, so one shadowed
 * irradiance per patch for radiance 1 per emitter, made once, gives any frame's emitter term
 * exactly as rad_bake_direct would trace it (same samples, same seed). */
#include "internal.h"

#include <string.h>

struct rad_emitters {
    rad_hooks hooks;
    const rad_bake *bake;
    uint32_t n;          /* patches */
    size_t count;        /* emitters */
    uint32_t *material;  /* count */
    float *basis;        /* count x n: irradiance for radiance 1 */
};

void rad_emitters_destroy(rad_emitters *e)
{
    rad_hooks hooks;
    if (!e) return;
    hooks = e->hooks;
    rad__free(&hooks, e->material);
    rad__free(&hooks, e->basis);
    rad__free(&hooks, e);
}

static int rad__emits(const rad_material *m)
{
    return m->emission[0] > 0.0f || m->emission[1] > 0.0f || m->emission[2] > 0.0f;
}

rad_result rad_emitters_create(const rad_emitters_desc *d, rad_emitters **out)
{
    const rad_scene *s;
    rad_emitters *e;
    rad_direct_desc dd;
    uint32_t *tris = NULL, nt, t, m;
    float *tmp = NULL;
    size_t g, i, nb;
    rad_result r = RAD_OK;
    if (!d || !out || !d->bake) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if (d->material_count && !d->materials) return RAD_ERROR_INVALID_ARGUMENT;
    s = d->bake->scene;
    for (g = 0; g < d->material_count; ++g)
        if (d->materials[g] >= s->material_count) return RAD_ERROR_BAD_INDEX;
    memset(&dd, 0, sizeof dd);
    dd.emitter_samples = d->emitter_samples;
    dd.visibility = d->visibility;
    dd.custom_visibility = d->custom_visibility;
    e = (rad_emitters *)rad__calloc(&d->bake->hooks, 1, sizeof *e);
    if (!e) return RAD_ERROR_OUT_OF_MEMORY;
    e->hooks = d->bake->hooks;
    e->bake = d->bake;
    e->n = d->bake->patches.n;
    if (d->materials) e->count = d->material_count;
    else
        for (m = 0; m < s->material_count; ++m) e->count += rad__emits(&s->materials[m]);
    e->material = (uint32_t *)rad__calloc(&e->hooks, e->count ? e->count : 1, sizeof(uint32_t));
    if (!e->material || !rad__mul_size(e->count ? e->count : 1, e->n ? e->n : 1, &nb)) r = e->material ? RAD_ERROR_LIMIT : RAD_ERROR_OUT_OF_MEMORY;
    if (!r) e->basis = (float *)rad__calloc(&e->hooks, nb, sizeof(float));
    tris = (uint32_t *)rad__calloc(&e->hooks, s->tri_count ? s->tri_count : 1, sizeof(uint32_t));
    tmp = (float *)rad__calloc(&e->hooks, e->n ? e->n : 1, 3 * sizeof(float));
    if (!r && (!e->basis || !tris || !tmp)) r = RAD_ERROR_OUT_OF_MEMORY;
    for (g = 0, m = 0; !r && g < e->count; ++g) {
        if (d->materials) m = d->materials[g];
        else
            while (!rad__emits(&s->materials[m])) m++;
        e->material[g] = m;
        for (nt = 0, t = 0; t < s->tri_count; ++t)
            if (s->tri_material[t] == m && s->tri_areas[t] > 0.0f) tris[nt++] = t;
        r = rad__bake_direct_unit(d->bake, &dd, tris, nt, tmp);
        for (i = 0; !r && i < e->n; ++i) e->basis[g * e->n + i] = tmp[3 * i];
        if (!d->materials) m++;
    }
    rad__free(&e->hooks, tris);
    rad__free(&e->hooks, tmp);
    if (r) {
        rad_emitters_destroy(e);
        return r;
    }
    *out = e;
    return RAD_OK;
}

size_t rad_emitters_count(const rad_emitters *e) { return e ? e->count : 0; }

uint32_t rad_emitters_material(const rad_emitters *e, size_t g)
{
    return e && g < e->count ? e->material[g] : UINT32_MAX;
}

size_t rad_emitters_bytes(const rad_emitters *e)
{
    return e ? e->count * (size_t)e->n * sizeof(float) : 0;
}

rad_result rad_emitters_default_radiance(const rad_emitters *e, float *radiance, size_t count)
{
    size_t g;
    if (!e || (e->count && !radiance)) return RAD_ERROR_INVALID_ARGUMENT;
    if (count != 3 * e->count) return RAD_ERROR_SIZE_MISMATCH;
    for (g = 0; g < e->count; ++g)
        memcpy(radiance + 3 * g, e->bake->scene->materials[e->material[g]].emission, 3 * sizeof(float));
    return RAD_OK;
}

rad_result rad_emitters_apply(const rad_emitters *e, const float *radiance, size_t radiance_count, float *direct,
                              size_t direct_count, int accumulate)
{
    size_t g, i;
    if (!e || !direct || (e->count && !radiance)) return RAD_ERROR_INVALID_ARGUMENT;
    if (radiance_count != 3 * e->count || direct_count != 3 * (size_t)e->n) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; i < radiance_count; ++i)
        if (!rad__isfinite(radiance[i])) return RAD_ERROR_NONFINITE;
        else if (radiance[i] < 0.0f) return RAD_ERROR_BAD_MATERIAL;
    if (!accumulate) memset(direct, 0, direct_count * sizeof(float));
    for (g = 0; g < e->count; ++g) {
        const float *b = e->basis + g * e->n, *L = radiance + 3 * g;
        if (L[0] == 0.0f && L[1] == 0.0f && L[2] == 0.0f) continue;
        for (i = 0; i < e->n; ++i) {
            direct[3 * i] += L[0] * b[i];
            direct[3 * i + 1] += L[1] * b[i];
            direct[3 * i + 2] += L[2] * b[i];
        }
    }
    return RAD_OK;
}
