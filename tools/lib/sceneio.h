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
} rad_cli_scene;

/* Loads "cornell" or an OBJ+MTL file and builds the rad_scene. err gets a one-line message. */
rad_result rad_cli_scene_load(const char *arg, const rad_hooks *hooks, rad_cli_scene *out,
                              char *err, size_t err_size);
void rad_cli_scene_free(rad_cli_scene *s);
#endif
