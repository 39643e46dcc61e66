/* sceneio.h - scene arguments of the CLI: "cornell" (built in) or an OBJ path. */
#ifndef RAD_TOOLS_SCENEIO_H
#define RAD_TOOLS_SCENEIO_H
#include "obj.h"
#include "rad.h"
#include "render.h"

typedef struct rad_cli_scene {
    rad_obj obj;
    rad_scene *scene;
    rad_camera camera;
    int builtin;          /* 1 for the built-in Cornell box */
    /* The OBJ's vt as the scene's lightmap UVs (rad_scene_desc.uvs): 1 = passed (every corner of
     * every face has a vt, all in [0,1]); 0 = the OBJ has no vt; -1 = some corner lacks one, or a
     * vt the faces use lies outside [0,1] (tiling texture coordinates): not passed, the lightmap
     * makes its own atlas (uv_note says why, for a one-line note). */
    int uvs;
    char uv_note[160];
} rad_cli_scene;

/* How duplicate geometry is treated (rad_scene_desc.duplicate_distance, material_priority). */
typedef struct rad_cli_scene_opts {
    float duplicate_distance;   /* 0 = the library's default, < 0 = keep duplicates */
    const char *duplicate_win;  /* comma-separated material names, the first wins most; NULL = none */
} rad_cli_scene_opts;
#define RAD_CLI_SCENE_OPTS_HELP \
    "  --duplicates keep|drop  coincident coplanar triangles (one material laid over another, a\n" \
    "                          surface modelled twice): drop the covered twin (default) or keep all\n" \
    "  --duplicate-distance D  how close twins are, in scene units (default 1e-4 of the diagonal)\n" \
    "  --duplicate-win NAMES   comma-separated materials whose triangles win over their twins,\n" \
    "                          first strongest (default: the larger, then the earlier, triangle)\n"
/* One of the options above at argv a (value v): 1 = taken with its value, 0 = not one of them,
 * -1 = a bad value (err says why). */
int rad_cli_scene_opt(const char *a, const char *v, rad_cli_scene_opts *o, char *err, size_t err_size);

/* Loads "cornell" or an OBJ+MTL file and builds the rad_scene. err gets a one-line message. */
rad_result rad_cli_scene_load(const char *arg, const rad_hooks *hooks, rad_cli_scene *out,
                              char *err, size_t err_size);
rad_result rad_cli_scene_load_opts(const char *arg, const rad_hooks *hooks, const rad_cli_scene_opts *opts,
                                   rad_cli_scene *out, char *err, size_t err_size);
void rad_cli_scene_free(rad_cli_scene *s);
#endif
