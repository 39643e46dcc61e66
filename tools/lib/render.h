/* render.h - camera render of the original mesh, lit by direct light at every shading point
 * plus indirect light transferred from the patches: L = Le + albedo/pi * (E_direct + E_indirect). */
#ifndef RAD_TOOLS_RENDER_H
#define RAD_TOOLS_RENDER_H
#include "rad.h"

typedef struct rad_render_desc {
    const rad_bake *bake;
    const rad_direct_desc *direct;   /* lights; emitters unless skip_emitters */
    const float *patch_indirect;     /* 3n indirect irradiance per patch, or NULL */
    int include_direct;              /* 0: indirect only (for comparisons) */
    const float *emission;           /* optional: 3 per material, the radiance emitters show
                                        (runtime emitters); NULL: the scene's */
    const float *albedo;             /* optional: 3 per material (runtime albedo); NULL: the scene's */
    rad_camera camera;
    int width, height, spp;
    /* optional closest-hit override (e.g. Embree); NULL = rad_scene_intersect */
    rad_result (*intersect)(void *user, size_t count, const float *o, const float *d,
                            const float *tmax, rad_hit *hits);
    void *intersect_user;
    /* optional: the indirect irradiance at the shading points instead of rad_bake_gather of
     * patch_indirect (a lightmap fetch): count points, their hits (triangle, barycentrics), the
     * positions and the normals of the side seen, out 3 per point */
    rad_result (*indirect_at)(void *user, size_t count, const rad_hit *hits, const float *pos, const float *nrm,
                              float *out);
    void *indirect_user;
} rad_render_desc;

/* rgb: width*height*3 linear radiance, row 0 at the top. */
rad_result rad_render(const rad_render_desc *desc, float *rgb);

/* The Cornell box data page camera, and a framing camera for any scene bounds. */
rad_camera rad_camera_cornell(void);
rad_camera rad_camera_frame(const float bmin[3], const float bmax[3]);
#endif
