/* rays.c - the visibility option of the commands: names, the default, and Embree when the
 * build has it (for the bake, shadows and renders). */
#include "cli.h"

#include <string.h>

int rad_cli_visibility_from_name(const char *s)
{
    if (strcmp(s, "voxel") == 0) return RAD_VISIBILITY_VOXEL;
    if (strcmp(s, "bvh") == 0) return RAD_VISIBILITY_BVH;
    if (strcmp(s, "none") == 0) return RAD_VISIBILITY_NONE;
    if (strcmp(s, "embree") == 0) return RAD_VISIBILITY_CUSTOM;
    return -1;
}

const char *rad_cli_default_visibility(void)
{
#ifdef RAD_HAVE_EMBREE
    return "embree";
#else
    return "bvh";
#endif
}

/* Sets up Embree for a scene when asked for. */
int rad_cli_rays_open(rad_cli_rays *cr, const rad_scene *scene, int want_embree, rad_visibility_callback *vis)
{
    memset(cr, 0, sizeof *cr);
    if (!want_embree) return 0;
#ifdef RAD_HAVE_EMBREE
    {
        rad_result r = rad_embree_create(scene, &cr->embree);
        if (r) return rad_cli_fail("embree: %s", rad_result_string(r));
        cr->use_embree = 1;
        if (vis) *vis = rad_embree_visibility(cr->embree);
        return 0;
    }
#else
    (void)scene;
    (void)vis;
    return rad_cli_fail("--visibility embree: this build has no Embree (install libembree-dev and rebuild, or use bvh|voxel)");
#endif
}

void rad_cli_rays_close(rad_cli_rays *cr)
{
#ifdef RAD_HAVE_EMBREE
    rad_embree_destroy(cr->embree);
#endif
    memset(cr, 0, sizeof *cr);
}

#ifdef RAD_HAVE_EMBREE
rad_result rad_cli_embree_intersect(void *user, size_t count, const float *o, const float *d,
                                    const float *tmax, rad_hit *hits)
{
    return rad_embree_intersect((rad_embree *)user, count, o, d, tmax, hits);
}
#endif
