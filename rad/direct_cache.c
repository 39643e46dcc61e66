/* direct_cache.c - shadows kept between frames (rad_direct_cache in rad.h). Shadows depend only
 * on where a light is, not on its colour or on the frame: for each light (and the emitters as a
 * whole) the cache keeps, per sample point and channel, the ratio of its shadowed to its
 * unshadowed irradiance, made with the same samples and seed as rad_bake_direct. A frame then
 * costs each unchanged light its unshadowed irradiance times that ratio: no rays. The scene's
 * emitters never change, so their traced light itself is kept. */
#include "internal.h"

#include <string.h>

typedef struct rad__cached_light {
    rad_light key;     /* the light as last traced */
    int valid;
    float *ratio;      /* 3 per sample */
} rad__cached_light;

struct rad_direct_cache {
    rad_hooks hooks;
    const rad_bake *bake;
    size_t samples;
    rad__cached_light *lights; /* capacity entries; entry cap is the emitters */
    size_t capacity;
    rad__cached_light emit;
    int emit_key_samples, vis_key;
    rad_visibility_callback custom_key;
    float *shadowed, *open; /* 3 per sample: scratch */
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
    c->samples = b->patches.sample_count;
    c->shadowed = (float *)rad__calloc(&c->hooks, c->samples ? c->samples : 1, 3 * sizeof(float));
    c->open = (float *)rad__calloc(&c->hooks, c->samples ? c->samples : 1, 3 * sizeof(float));
    c->vis_key = -1;
    if (!c->shadowed || !c->open) {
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
    for (l = 0; l < c->capacity; ++l) rad__free(&hooks, c->lights[l].ratio);
    rad__free(&hooks, c->lights);
    rad__free(&hooks, c->emit.ratio);
    rad__free(&hooks, c->shadowed);
    rad__free(&hooks, c->open);
    rad__free(&hooks, c);
}

size_t rad_direct_cache_bytes(const rad_direct_cache *c)
{
    size_t l, n = 0;
    if (!c) return 0;
    for (l = 0; l < c->capacity; ++l) n += c->lights[l].ratio ? 1 : 0;
    n += c->emit.ratio ? 1 : 0;
    return (n + 2) * c->samples * 3 * sizeof(float) + c->capacity * sizeof(rad__cached_light);
}

/* Per-sample irradiance of d's lights (and emitters unless skipped), with or without shadows. */
static rad_result rad__samples(const rad_bake *b, const rad_direct_desc *d, int shadows, float *e)
{
    rad_direct_desc x = *d;
    const rad__patches *p = &b->patches;
    if (!shadows) x.visibility = RAD_VISIBILITY_NONE;
    return rad__direct_points(b->scene, &x, p->sample_count, p->sample_pos, p->sample_nrm, 1u, e);
}

/* Makes entry's ratios for the lights/emitters of d (traced, then unshadowed). */
static rad_result rad__trace_entry(rad_direct_cache *c, const rad_direct_desc *d, rad__cached_light *entry)
{
    size_t i;
    rad_result r;
    if (!entry->ratio) {
        entry->ratio = (float *)rad__calloc(&c->hooks, c->samples ? c->samples : 1, 3 * sizeof(float));
        if (!entry->ratio) return RAD_ERROR_OUT_OF_MEMORY;
    }
    entry->valid = 0;
    r = rad__samples(c->bake, d, 1, c->shadowed);
    if (!r) r = rad__samples(c->bake, d, 0, c->open);
    if (r) return r;
    for (i = 0; i < 3 * c->samples; ++i)
        entry->ratio[i] = c->open[i] > 0.0f ? c->shadowed[i] / c->open[i] : 0.0f;
    entry->valid = 1;
    return RAD_OK;
}

rad_result rad_bake_direct_cached(const rad_bake *b, const rad_direct_desc *d, rad_direct_cache *c, float *direct)
{
    rad_direct_desc one;
    float *acc;
    size_t l, i;
    rad_result r;
    if (!b || !d || !c || !direct || c->bake != b) return RAD_ERROR_INVALID_ARGUMENT;
    /* every check rad_bake_direct makes, before anything is reused */
    r = rad__direct_points(b->scene, d, 0, NULL, NULL, 1u, NULL);
    if (r) return r;
    if (d->light_count > c->capacity) {
        rad__cached_light *grown = (rad__cached_light *)rad__calloc(&c->hooks, d->light_count, sizeof *grown);
        if (!grown) return RAD_ERROR_OUT_OF_MEMORY;
        if (c->capacity) memcpy(grown, c->lights, c->capacity * sizeof *grown);
        rad__free(&c->hooks, c->lights);
        c->lights = grown;
        c->capacity = d->light_count;
    }
    /* another visibility or emitter setting: nothing cached is valid */
    if (c->vis_key != d->visibility || c->emit_key_samples != (int)d->emitter_samples ||
        memcmp(&c->custom_key, &d->custom_visibility, sizeof c->custom_key) != 0) {
        for (l = 0; l < c->capacity; ++l) c->lights[l].valid = 0;
        c->emit.valid = 0;
        c->vis_key = d->visibility;
        c->emit_key_samples = (int)d->emitter_samples;
        c->custom_key = d->custom_visibility;
    }
    acc = (float *)rad__calloc(&c->hooks, c->samples ? c->samples : 1, 3 * sizeof(float));
    if (!acc) return RAD_ERROR_OUT_OF_MEMORY;
    one = *d;
    one.skip_emitters = 1;
    one.light_count = 1;
    for (l = 0; l < d->light_count && !r; ++l) {
        rad__cached_light *e = &c->lights[l];
        rad_light key = d->lights[l];
        /* colour and strength do not move shadows: the key leaves them out, and the ratios are
         * traced at intensity 1 so that a light switched off and on again keeps them */
        key.intensity[0] = key.intensity[1] = key.intensity[2] = 1.0f;
        if (!e->valid || memcmp(&e->key, &key, sizeof key) != 0) {
            one.lights = &key;
            r = rad__trace_entry(c, &one, e);
            e->key = key;
        }
        one.lights = &d->lights[l];
        if (!r) r = rad__samples(b, &one, 0, c->open);
        for (i = 0; !r && i < 3 * c->samples; ++i) acc[i] += c->open[i] * e->ratio[i];
    }
    if (!r && !d->skip_emitters && b->scene->emissive_count) {
        one = *d;
        one.lights = NULL;
        one.light_count = 0;
        /* the scene's emitters never change: their traced light itself is kept */
        if (!c->emit.valid) {
            if (!c->emit.ratio) c->emit.ratio = (float *)rad__calloc(&c->hooks, c->samples ? c->samples : 1, 3 * sizeof(float));
            if (!c->emit.ratio) r = RAD_ERROR_OUT_OF_MEMORY;
            if (!r) r = rad__samples(b, &one, 1, c->emit.ratio);
            c->emit.valid = !r;
        }
        for (i = 0; !r && i < 3 * c->samples; ++i) acc[i] += c->emit.ratio[i];
    }
    if (!r) rad__patch_means(&b->patches, acc, direct);
    rad__free(&c->hooks, acc);
    return r;
}
