/* relight_lightmap.h - `rad relight --lightmap ...` (tools/cli/relight_lightmap.c): the options,
 * the atlas of the bake's scene and its irradiance, the file, the render through it, the JSON. */
#ifndef RAD_TOOLS_RELIGHT_LIGHTMAP_H
#define RAD_TOOLS_RELIGHT_LIGHTMAP_H

#include "cli.h"

#define RAD_CLI_LIGHTMAP_HELP \
    "  --lightmap OUT.hdr|OUT.png  write the indirect irradiance (W/m^2) at the lightmap texels: laid\n" \
    "                          out by the bake's UVs when it has them (the OBJ's vt, every face\n" \
    "                          with vt in [0,1]), else an automatic atlas of the mesh (charts of\n" \
    "                          connected near-coplanar triangles), dilated into the gutter\n" \
    "  --lightmap-atlas        the automatic atlas even when the bake has UVs\n" \
    "  --lightmap-direct       the atlas holds the direct light too\n" \
    "  --lightmap-size N       atlas of N x N texels, texel size chosen to fit (default 512)\n" \
    "  --lightmap-texel T      texel side in scene units instead (atlas size follows; a bake with\n" \
    "                          UVs needs --lightmap-atlas with it)\n" \
    "  --lightmap-uvs SCENE.obj  the OBJ's vt as the lightmap UVs (over the bake's own, if any)\n" \
    "                          (the OBJ the bake was made from; every face needs vt in [0,1];\n" \
    "                          atlas of --lightmap-size texels)\n" \
    "  --lightmap-gather interp|final  texel irradiance from the patches: interpolated (default) or\n" \
    "                          a final gather of --lightmap-rays rays per texel (default 256)\n" \
    "  --render lightmap       ray-traced image whose indirect light (and with --lightmap-direct\n" \
    "                          all its light) is a bilinear fetch from the atlas at each hit\n"

typedef struct rad_cli_lightmap {
    const char *out;      /* --lightmap */
    int direct;           /* --lightmap-direct */
    float texel;          /* --lightmap-texel; 0: --lightmap-size */
    uint32_t size;        /* --lightmap-size; 0 = 512 */
    const char *uvs;      /* --lightmap-uvs: the OBJ whose vt are the UVs; NULL = the bake's, or an atlas */
    int force_atlas;      /* --lightmap-atlas: the automatic atlas even when the bake has UVs */
    int final_gather;     /* --lightmap-gather final */
    uint32_t rays;        /* --lightmap-rays; 0 = 256 */
    int render;           /* --render lightmap */
    int written;          /* out was written (the caller removes it when the command fails) */
    rad_lightmap *lm;
    float *atlas;
    rad_lightmap_info info;
    double t_create, t_evaluate, t_write;
    uint64_t fallback_points; /* render hits seen from behind: shaded by the per-pixel gather */
} rad_cli_lightmap;

/* argv[*i] is a lightmap option: 1 (consumed, *i at its last word), 0 not one, -1 after a usage
 * message (exit RAD_CLI_EXIT_USAGE). --render lightmap is handled by the caller (sets render). */
int rad_cli_lightmap_arg(rad_cli_lightmap *l, int argc, char **argv, int *i);
/* The option combination (after parsing): 0, or RAD_CLI_EXIT_USAGE after a message. */
int rad_cli_lightmap_check(const rad_cli_lightmap *l, int nimages, int indirect_only, int direct_only);
/* The atlas, its irradiance from the patches (patch direct and indirect, 3n each), the file.
 * albedo: 3 per material for the final gather (runtime albedo) or NULL. 0, or 1 after a message. */
int rad_cli_lightmap_make(rad_cli_lightmap *l, const rad_bake *bake, const rad_direct_desc *dd, const float *patch_direct,
                          const float *patch_indirect, const float *albedo, float exposure);
/* rad_cli_render_image through the atlas. */
int rad_cli_lightmap_render(rad_cli_lightmap *l, const rad_bake *bake, const rad_direct_desc *dd,
                            const float *patch_indirect, const rad_camera *cam, int w, int h, int spp, rad_cli_rays *cr,
                            int include_direct, const float *emission, const float *albedo, float **out, double *secs);
/* ,"lightmap":{...} on stdout when a lightmap was made. */
void rad_cli_lightmap_json(const rad_cli_lightmap *l);
/* One human line on stdout when a lightmap was made. */
void rad_cli_lightmap_print(const rad_cli_lightmap *l);
void rad_cli_lightmap_free(rad_cli_lightmap *l);

#endif
