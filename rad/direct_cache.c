/* direct_cache.c - shadows kept between frames (rad_direct_cache in rad.h). A light's direct
 * light on the patches is its intensity times a fixed shape g (shadows included) as long as it
 * does not move: the cache keeps g per light (n floats, traced at intensity 1 with the samples
 * and seed of rad_bake_direct) and the scene's emitters' traced light (3n), so a frame costs
 * each unmoved light 3 n multiply-adds and no rays; a light that moved is traced again. */
#include "internal.h"

#include <string.h>

typedef struct rad__cached_light {
    rad_light key;     /* the light as last traced, intensity 1 */
    int valid;
    float *g;          /* n: patch direct light at intensity 1 (all channels alike) */
} rad__cached_light;

struct rad_direct_cache {
    rad_hooks hooks;
    const rad_bake *bake;
    uint32_t n;
    rad__cached_light *lights;
    size_t capacity;
    float *emit;       /* 3n: the emitters' traced light, or NULL */
    int emit_valid, vis_key, emit_samples_key;
    uint32_t patch_samples_key;
    int shadows_key;
    uint32_t map_size_key, map_filter_key;
    rad_visibility_callback custom_key;
    float *tmp;        /* 3n scratch */
};

rad_result rad_direct_cache_create(const rad_bake *b, rad_direct_cache **out)
{
    rad_direct_cache *c;
    if (!b || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    c = (rad_direct_cache *)rad__calloc(&b->hooks, 1, sizeof *c);
    if (!c) return RAD_ERROR_OUT_OF_MEMORY;
    c->hooks = b->hooks;
    c->bake = b;
    c->n = b->patches.n;
    c->vis_key = -1;
    c->tmp = (float *)rad__calloc(&c->hooks, c->n ? c->n : 1, 3 * sizeof(float));
    if (!c->tmp) {
        rad_direct_cache_destroy(c);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    *out = c;
    return RAD_OK;
}

void rad_direct_cache_destroy(rad_direct_cache *c)
{
    rad_hooks hooks;
    size_t l;
    if (!c) return;
    hooks = c->hooks;
    for (l = 0; l < c->capacity; ++l) rad__free(&hooks, c->lights[l].g);
    rad__free(&hooks, c->lights);
    rad__free(&hooks, c->emit);
    rad__free(&hooks, c->tmp);
    rad__free(&hooks, c);
}

size_t rad_direct_cache_bytes(const rad_direct_cache *c)
{
    size_t l, bytes;
    if (!c) return 0;
    bytes = 3 * (size_t)c->n * sizeof(float) + c->capacity * sizeof(rad__cached_light);
    for (l = 0; l < c->capacity; ++l)
        if (c->lights[l].g) bytes += (size_t)c->n * sizeof(float);
    if (c->emit) bytes += 3 * (size_t)c->n * sizeof(float);
    return bytes;
}

rad_result rad_bake_direct_cached(const rad_bake *b, const rad_direct_desc *d, rad_direct_cache *c, float *direct)
{
    rad_direct_desc one;
    size_t l, i, n3;
    rad_result r;
    if (!b || !d || !c || !direct || c->bake != b) return RAD_ERROR_INVALID_ARGUMENT;
    /* every check rad_bake_direct makes, before anything is reused or changed */
    r = rad__direct_points(b->scene, d, 0, NULL, NULL, 1u, NULL);
    if (r) return r;
    n3 = 3 * (size_t)c->n;
    if (d->light_count > c->capacity) {
        rad__cached_light *grown = (rad__cached_light *)rad__calloc(&c->hooks, d->light_count, sizeof *grown);
        if (!grown) return RAD_ERROR_OUT_OF_MEMORY;
        if (c->capacity) memcpy(grown, c->lights, c->capacity * sizeof *grown);
        rad__free(&c->hooks, c->lights);
        c->lights = grown;
        c->capacity = d->light_count;
    }
    /* another visibility or emitter setting: nothing kept is valid */
    if (c->vis_key != d->visibility || c->emit_samples_key != (int)d->emitter_samples ||
        c->patch_samples_key != d->patch_samples || c->shadows_key != d->shadows ||
        c->map_size_key != d->shadow_map_size || c->map_filter_key != d->shadow_map_filter ||
        memcmp(&c->custom_key, &d->custom_visibility, sizeof c->custom_key) != 0) {
        for (l = 0; l < c->capacity; ++l) c->lights[l].valid = 0;
        c->emit_valid = 0;
        c->vis_key = d->visibility;
        c->emit_samples_key = (int)d->emitter_samples;
        c->patch_samples_key = d->patch_samples;
        c->shadows_key = d->shadows;
        c->map_size_key = d->shadow_map_size;
        c->map_filter_key = d->shadow_map_filter;
        c->custom_key = d->custom_visibility;
    }
    one = *d;
    one.skip_emitters = 1;
    one.light_count = 1;
    for (l = 0; l < d->light_count; ++l) {
        rad__cached_light *e = &c->lights[l];
        rad_light key = d->lights[l];
        /* colour and strength do not move shadows: traced at intensity 1, kept while the rest
         * of the light is unchanged (so switching it off and on keeps it too) */
        key.intensity[0] = key.intensity[1] = key.intensity[2] = 1.0f;
        if (e->valid && memcmp(&e->key, &key, sizeof key) == 0) continue;
        if (!e->g) e->g = (float *)rad__calloc(&c->hooks, c->n ? c->n : 1, sizeof(float));
        if (!e->g) return RAD_ERROR_OUT_OF_MEMORY;
        e->valid = 0;
        one.lights = &key;
        r = rad_bake_direct(b, &one, c->tmp);
        if (r) return r;
        for (i = 0; i < c->n; ++i) e->g[i] = c->tmp[3 * i];
        e->key = key;
        e->valid = 1;
    }
    if (!d->skip_emitters && b->scene->emissive_count && !c->emit_valid) {
        one = *d;
        one.lights = NULL;
        one.light_count = 0;
        if (!c->emit) c->emit = (float *)rad__calloc(&c->hooks, n3 ? n3 : 1, sizeof(float));
        if (!c->emit) return RAD_ERROR_OUT_OF_MEMORY;
        r = rad_bake_direct(b, &one, c->emit);
        if (r) return r;
        c->emit_valid = 1;
    }
    if (!d->skip_emitters && b->scene->emissive_count) memcpy(direct, c->emit, n3 * sizeof(float));
    else memset(direct, 0, n3 * sizeof(float));
    for (l = 0; l < d->light_count; ++l) {
        const float *g = c->lights[l].g, *I = d->lights[l].intensity;
        if (I[0] == 0.0f && I[1] == 0.0f && I[2] == 0.0f) continue;
        for (i = 0; i < c->n; ++i) {
            direct[3 * i] += I[0] * g[i];
            direct[3 * i + 1] += I[1] * g[i];
            direct[3 * i + 2] += I[2] * g[i];
        }
    }
    return RAD_OK;
}
