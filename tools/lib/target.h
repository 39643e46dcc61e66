/* target.h - `rad bake --target-error E`: the voxel size chosen from a quick error estimate. */
#ifndef RAD_TOOLS_TARGET_H
#define RAD_TOOLS_TARGET_H
#include "rad.h"
#include "render.h"

#define RAD_TARGET_PROBES 3

typedef struct rad_target_result {
    uint32_t probe_patches[RAD_TARGET_PROBES]; /* the coarse bakes, coarsest first */
    double probe_voxel[RAD_TARGET_PROBES];
    double probe_diff[RAD_TARGET_PROBES - 1];  /* relative RMS image difference of neighbours */
    double probe_diff02;   /* the same for the coarsest and the finest probe */
    double correlation;    /* fitted rho: how alike two probes' errors are */
    double order;          /* fitted p of error ~ C h^p */
    double coeff;          /* fitted C */
    double voxel;          /* chosen voxel size */
    uint32_t patches_est;  /* patch count expected at that size (area law from the finest probe) */
    double error_est;      /* C voxel^p */
    int memory_clamped;    /* 1: the memory limit made the voxel larger than the target asks */
    int coarse_clamped;    /* 1: the target is looser than twice the coarsest probe's error */
    double seconds;
} rad_target_result;

/* base: the bake as asked (scene, visibility, hooks, no_cull, compress format); cam: the image
 * the error is measured on. target in (0, 1]. max_memory: bytes (0 = no limit). err gets a
 * one-line reason on failure. */
rad_result rad_target_choose(const rad_bake_desc *base, const rad_camera *cam, double target,
                             uint64_t max_memory, rad_target_result *out, char *err, size_t err_size);
#endif
