/* sceneio.c - see sceneio.h. */
#include "sceneio.h"

#include <stdio.h>
#include <string.h>

/* Generated from scenes/cornell_box/ by tools/lib/embed.c at build time. */
extern const char rad_cornell_obj[];
extern const size_t rad_cornell_obj_size;
extern const char rad_cornell_mtl[];
extern const size_t rad_cornell_mtl_size;

rad_result rad_cli_scene_load(const char *arg, const rad_hooks *hooks, rad_cli_scene *out,
                              char *err, size_t err_size)
{
    rad_scene_desc d;
    rad_result r;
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
    r = rad_scene_create(&d, &out->scene);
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
