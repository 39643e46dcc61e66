/* lightmap.h - the private interface between rad/atlas.c (charts and packing) and
 * rad/lightmap.c (texel receivers, evaluation, fetches). */
#ifndef RAD_LIGHTMAP_PRIVATE_H
#define RAD_LIGHTMAP_PRIVATE_H

#include "internal.h"

#define RAD__LM_MAX_SIDE 16384u /* atlas side limit (texels) */

struct rad_lightmap {
    rad_hooks hooks;
    uint32_t width, height, tri_count, chart_count, gutter;
    float texel;              /* scene units per texel; 0 with caller or scene UVs */
    float *tri_uv;            /* 6 per triangle, in texel units (x in [0, width]) */
    float *tri_nrm;           /* 3 per triangle: the scene's unit normals */
    uint32_t *tri_chart;      /* per triangle; UINT32_MAX with caller or scene UVs */
    rad_lightmap_chart *charts;
    float *tex_pos;           /* 3 per texel: the receiver (0 where not covered) */
    uint32_t *tex_tri;        /* per texel: its triangle, UINT32_MAX = not covered */
    uint64_t covered;
    uint32_t uv_source;       /* RAD_LIGHTMAP_UVS_* */
};

/* The automatic atlas of the scene's kept triangles into lm: tri_uv, tri_chart, charts,
 * chart_count, width, height, texel (lm->hooks and lm->gutter set by the caller). */
rad_result rad__atlas_build(rad_lightmap *lm, const rad_scene *scene, const rad_lightmap_desc *d);

#endif
