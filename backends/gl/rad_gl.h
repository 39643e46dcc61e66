/* rad_gl.h - optional GL-only frame API: the paper's per-frame work besides the multiply,
 * on the GL device that runs it (a rad_device created with RAD_BACKEND_GL).
 *
 *   direct   = rad_gl_direct(device, bake, lights)       shadow maps, per patch
 *   indirect = rad_device_relight(device, direct)        S * direct (the backend proper)
 *   image    = rad_gl_render(device, {bake, lights, indirect, camera})
 *
 * Both functions use shadow maps for point lights (a 6-face cube) and spot lights (one
 * perspective map, or a cube when the cone is wider than 60 degrees half-angle); visibility
 * RAD_VISIBILITY_NONE turns shadows off, every other value means the shadow maps.
 *
 * Emissive triangles are NOT included in the direct light computed here (only the lights
 * of the rad_direct_desc): their direct light does not change with the lights, so compute it
 * once on the CPU with rad_bake_direct (light_count = 0) and add it to the result, or add it
 * to patch_indirect for rad_gl_render. The emitted radiance Le itself is drawn by the render.
 *
 * The device keeps a copy of the bake's triangles, patch sample points and patch grid on the
 * GPU between calls and uploads them again when another bake is passed (recognised by its
 * address and a fingerprint of its metadata). Errors: RAD_ERROR_INVALID_ARGUMENT when the
 * device is not a GL device or an argument is bad, RAD_ERROR_BAD_LIGHT as rad_bake_direct,
 * RAD_ERROR_OUT_OF_MEMORY, RAD_ERROR_LIMIT, RAD_ERROR_BACKEND. */
#ifndef RAD_GL_H
#define RAD_GL_H

#include <stddef.h>
#include <stdint.h>

#include "rad.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Direct irradiance from the lights on every patch (3n floats, the layout of rad_bake_direct):
 * the same sample points and area weights as rad_bake_direct, with shadow-map visibility
 * (2x2 percentage-closer filtering, normal-offset bias) instead of shadow rays. */
rad_result rad_gl_direct(rad_device *device, const rad_bake *bake, const rad_direct_desc *desc,
                         float *direct);

/* Shadow map side in texels (per cube face; default 1024, 16..8192, clamped to the device's
 * texture limit). */
rad_result rad_gl_set_shadow_size(rad_device *device, uint32_t size);

typedef struct rad_gl_render_desc {
    const rad_bake *bake;
    const rad_direct_desc *direct;  /* lights, or NULL */
    const float *patch_indirect;    /* 3n indirect irradiance per patch, or NULL */
    int include_direct;             /* 0: indirect only (for comparisons) */
    rad_camera camera;              /* rad.h */
    int width, height;
} rad_gl_render_desc;

/* Rasterises the bake's original mesh: rgb receives width*height*3 floats of linear radiance,
 * row 0 at the top, L = Le + albedo/pi * (E_direct + E_indirect) with the conventions of the
 * CPU ray-traced renderer (tools/render.c) at one sample per pixel centre: a surface seen
 * from behind is shaded on the side the camera sees and shows no emission; Le is shown when
 * include_direct is set or no lights are given. E_direct is evaluated per pixel with the
 * shadow maps; E_indirect is interpolated per pixel from the patches exactly as
 * rad_bake_gather does (trilinear over the patch grid, per normal class). */
rad_result rad_gl_render(rad_device *device, const rad_gl_render_desc *desc, float *rgb);

#ifdef __cplusplus
}
#endif
#endif
