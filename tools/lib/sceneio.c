/* sceneio.c - see sceneio.h. */
#include "sceneio.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Generated from scenes/cornell_box/ by tools/lib/embed.c at build time. */
extern const char rad_cornell_obj[];
extern const size_t rad_cornell_obj_size;
extern const char rad_cornell_mtl[];
extern const size_t rad_cornell_mtl_size;

int rad_cli_scene_opt(const char *a, const char *v, rad_cli_scene_opts *o, char *err, size_t err_size)
{
    if (strcmp(a, "--duplicates") == 0) {
        if (v && strcmp(v, "keep") == 0) o->duplicate_distance = -1.0f;
        else if (v && strcmp(v, "drop") == 0) {
            if (o->duplicate_distance < 0.0f) o->duplicate_distance = 0.0f;
        } else {
            snprintf(err, err_size, "--duplicates must be keep or drop");
            return -1;
        }
        return 1;
    }
    if (strcmp(a, "--duplicate-distance") == 0) {
        char *end;
        double x = v ? strtod(v, &end) : 0.0;
        if (!v || *end || !(x > 0.0) || !(x < 3e38)) {
            snprintf(err, err_size, "--duplicate-distance needs a positive distance");
            return -1;
        }
        if (!(o->duplicate_distance < 0.0f)) o->duplicate_distance = (float)x;
        return 1;
    }
    if (strcmp(a, "--duplicate-win") == 0) {
        if (!v || !v[0]) {
            snprintf(err, err_size, "--duplicate-win needs material names, comma-separated");
            return -1;
        }
        o->duplicate_win = v;
        return 1;
    }
    return 0;
}

/* Material priorities from a comma list of names: the first gets the highest. NULL on an
 * unknown name (err says which) or no memory. */
static int32_t *sceneio_priorities(const rad_obj *obj, const char *list, const char *arg, char *err, size_t err_size)
{
    int32_t *prio = (int32_t *)calloc(obj->material_count ? obj->material_count : 1, sizeof *prio);
    int32_t rank = 1 << 20;
    const char *p = list;
    if (!prio) {
        snprintf(err, err_size, "out of memory");
        return NULL;
    }
    while (*p) {
        const char *e = strchr(p, ',');
        size_t len = e ? (size_t)(e - p) : strlen(p), m;
        int found = 0;
        for (m = 0; m < obj->material_count; ++m)
            if (obj->material_names[m] && strlen(obj->material_names[m]) == len &&
                strncmp(obj->material_names[m], p, len) == 0) {
                prio[m] = rank;
                found = 1;
            }
        if (!found) {
            snprintf(err, err_size, "%s: --duplicate-win: no material '%.*s' in the scene", arg, (int)len, p);
            free(prio);
            return NULL;
        }
        rank--;
        if (!e) break;
        p = e + 1;
    }
    return prio;
}

/* Whether the OBJ's vt can be the scene's lightmap UVs: all or nothing, as rad_lightmap takes
 * them (every face's corners, each in [0,1] within the lightmap's 1e-4 of slack). Partial vt
 * are ignored rather than mixed with an atlas: a lightmap holds one layout. */
static int sceneio_uvs(const rad_obj *obj, const char *arg, char *note, size_t note_size)
{
    size_t i;
    note[0] = 0;
    if (!obj->uv_count || !obj->uv_indices) return 0;
    for (i = 0; i < 2 * obj->uv_count; ++i)
        if (!isfinite(obj->uvs[i])) { /* rad_scene_create refuses any, used or not */
            snprintf(note, note_size, "%s: vt %lu is not finite: its vt are not used as lightmap UVs", arg,
                     (unsigned long)(i / 2 + 1));
            return -1;
        }
    for (i = 0; i < 3 * obj->triangle_count; ++i) {
        uint32_t ui = obj->uv_indices[i];
        const float *uv;
        if (ui == UINT32_MAX || ui >= obj->uv_count) {
            snprintf(note, note_size, "%s: triangle %lu has a corner without vt: its vt are not used as lightmap UVs", arg,
                     (unsigned long)(i / 3 + 1));
            return -1;
        }
        uv = obj->uvs + 2 * (size_t)ui;
        if (!(uv[0] >= -1e-4f && uv[0] <= 1.0001f && uv[1] >= -1e-4f && uv[1] <= 1.0001f)) {
            snprintf(note, note_size, "%s: vt %lu (%g %g) is outside [0,1]: its vt are not used as lightmap UVs", arg,
                     (unsigned long)ui + 1ul, uv[0], uv[1]);
            return -1;
        }
    }
    return 1;
}

rad_result rad_cli_scene_load(const char *arg, const rad_hooks *hooks, rad_cli_scene *out,
                              char *err, size_t err_size)
{
    return rad_cli_scene_load_opts(arg, hooks, NULL, out, err, err_size);
}

rad_result rad_cli_scene_load_opts(const char *arg, const rad_hooks *hooks, const rad_cli_scene_opts *opts,
                                   rad_cli_scene *out, char *err, size_t err_size)
{
    rad_scene_desc d;
    rad_result r;
    int32_t *prio = NULL;
    memset(out, 0, sizeof *out);
    if (strcmp(arg, "cornell") == 0) {
        r = rad_obj_load_memory(rad_cornell_obj, rad_cornell_obj_size, rad_cornell_mtl,
                                rad_cornell_mtl_size, &out->obj, err, err_size);
        out->builtin = 1;
    } else {
        r = rad_obj_load_file(arg, &out->obj, err, err_size);
    }
    if (r) return r;
    memset(&d, 0, sizeof d);
    d.positions = out->obj.positions;
    d.vertex_count = out->obj.vertex_count;
    d.indices = out->obj.indices;
    d.triangle_count = out->obj.triangle_count;
    d.triangle_materials = out->obj.tri_material;
    d.materials = out->obj.materials;
    d.material_count = out->obj.material_count;
    d.material_names = (const char *const *)out->obj.material_names;
    if (hooks) d.hooks = *hooks;
    out->uvs = sceneio_uvs(&out->obj, arg, out->uv_note, sizeof out->uv_note);
    if (out->uvs > 0) {
        d.uvs = out->obj.uvs;
        d.uv_count = out->obj.uv_count;
        d.uv_indices = out->obj.uv_indices;
    }
    if (opts) {
        d.duplicate_distance = opts->duplicate_distance;
        if (opts->duplicate_win) {
            prio = sceneio_priorities(&out->obj, opts->duplicate_win, arg, err, err_size);
            if (!prio) {
                rad_obj_free(&out->obj);
                return RAD_ERROR_INVALID_ARGUMENT;
            }
            d.material_priority = prio;
        }
    }
    r = rad_scene_create(&d, &out->scene);
    free(prio);
    if (r) {
        if (r == RAD_ERROR_BAD_MATERIAL) {
            size_t m;
            int c;
            for (m = 0; m < out->obj.material_count; ++m)
                for (c = 0; c < 3; ++c) {
                    float a = out->obj.materials[m].albedo[c], e = out->obj.materials[m].emission[c];
                    if (a < 0.0f || a >= 1.0f || e < 0.0f) {
                        snprintf(err, err_size, "%s: material '%s': %s %g outside its range (albedo in [0,1), emission >= 0)",
                                 arg, out->obj.material_names[m], (a < 0.0f || a >= 1.0f) ? "albedo" : "emission",
                                 (a < 0.0f || a >= 1.0f) ? a : e);
                        rad_cli_scene_free(out);
                        return r;
                    }
                }
        }
        snprintf(err, err_size, "%s: %s", arg, rad_result_string(r));
        rad_cli_scene_free(out);
        return r;
    }
    if (out->builtin) {
        out->camera = rad_camera_cornell();
    } else {
        rad_scene_info info;
        rad_scene_get_info(out->scene, &info);
        out->camera = rad_camera_frame(info.bounds_min, info.bounds_max);
    }
    return RAD_OK;
}

void rad_cli_scene_free(rad_cli_scene *s)
{
    if (!s) return;
    rad_scene_destroy(s->scene);
    rad_obj_free(&s->obj);
    memset(s, 0, sizeof *s);
}
