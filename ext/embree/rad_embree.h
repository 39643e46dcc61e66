/* rad_embree.h - optional Embree 3 ray tracing for rad (built when HAVE_EMBREE=1, which
 * defines RAD_HAVE_EMBREE). A drop-in for the internal BVH: the same segment semantics
 * (rad_visibility_callback for RAD_VISIBILITY_CUSTOM) and the same closest-hit queries. */
#ifndef RAD_EMBREE_H
#define RAD_EMBREE_H

#include "rad.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rad_embree rad_embree;

/* Builds an Embree scene from the scene's kept triangles (triangle ids match the
 * scene's). The scene need not outlive the result. Errors: RAD_ERROR_INVALID_ARGUMENT,
 * RAD_ERROR_OUT_OF_MEMORY, RAD_ERROR_BACKEND (any other Embree failure). */
rad_result rad_embree_create(const rad_scene *scene, rad_embree **out);
void rad_embree_destroy(rad_embree *e);

/* Segment visibility with the internal BVH's rules: the open segment from -> to is
 * tested for t in (max(1e-4, a/L), min(1 - 1e-4, 1 - a/L)), L = |to - from|,
 * a = 1e-5 * max(scene bounds diagonal, largest |coordinate|); hits on a triangle whose
 * plane lies within a of either end are ignored. Thread-safe. Valid until destroy. */
rad_visibility_callback rad_embree_visibility(rad_embree *e);

/* Same semantics as rad_scene_intersect: closest hit with t in [0, tmax) (tmax NULL =
 * unbounded); a miss has triangle = UINT32_MAX, t = tmax (3.4e38 when NULL), u = v = 0. */
rad_result rad_embree_intersect(rad_embree *e, size_t count, const float *origins,
                                const float *dirs, const float *tmax, rad_hit *hits);

#ifdef __cplusplus
}
#endif
#endif /* RAD_EMBREE_H */
