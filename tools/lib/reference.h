/* reference.h - an unbiased Monte Carlo path tracer for Lambertian scenes: the ground truth
 * that radiosity renders (render.h) are measured against with `rad compare`.
 *
 * It renders the quantity rad_render renders, with the same camera, pixel grid (box filter
 * over each pixel), lights and units:  L = Le (front side, seen by the camera) + albedo/pi * E.
 *   - surfaces reflect on both sides (the side a ray arrives on is shaded), emit on the front
 *     (normal) side only, as in rad/direct.c;
 *   - point lights: intensity I (W/sr), E = I cos / r^2; spot lights: times rad/direct.c's
 *     cone falloff (1 inside the inner half-angle, 0 outside the outer, smoothstep between);
 *     both times the range window of rad.h;
 *   - sun: E = E_sun cos, a shadow ray to outside the scene; rect and disk lights: one point
 *     uniform on the light's area per vertex (its own sampling, not rad/direct.c's: an
 *     independent check), E = Le cos_x cos_y area / r^2, one-sided, times the range window;
 *     lights are not geometry (nothing hits or is blocked by them);
 *   - no other light arrives from outside the scene (rays that miss carry 0).
 * Paths are classified by the number of diffuse reflections b between the light and the
 * camera: b = 0 is emission seen by the camera, b = 1 the direct light (rad_render's E_direct
 * term), b >= 2 the indirect light (rad_render's patch_indirect term).
 *
 * Estimator: stratified jittered camera rays; at every vertex next-event estimation to each
 * point/spot light and to one emissive-triangle point (picked by power, uniform on the
 * triangle), combined with the cosine-sampled bounce by multiple importance sampling (power
 * heuristic), so emitters hit by a bounce are weighted, never counted twice; Russian roulette
 * after rr_start bounces (unbiased). Deterministic for a seed, whatever the thread count. */
#ifndef RAD_TOOLS_REFERENCE_H
#define RAD_TOOLS_REFERENCE_H
#include "rad.h"
#include "render.h"

enum {
    RAD_REFERENCE_FULL = 0,     /* every b: compare with rad_render(include_direct = 1) */
    RAD_REFERENCE_DIRECT = 1,   /* b <= 1: Le + direct (rad_render without patch_indirect) */
    RAD_REFERENCE_INDIRECT = 2  /* b >= 2: compare with rad_render(include_direct = 0) */
};

typedef struct rad_reference_desc {
    const rad_scene *scene;
    const rad_direct_desc *direct;   /* lights and skip_emitters (its emitter_samples and
                                        visibility are not used); NULL = the scene's emitters */
    int mode;                        /* RAD_REFERENCE_* */
    rad_camera camera;
    int width, height;
    uint32_t spp;                    /* paths per pixel, 1..1048576 */
    uint32_t max_bounces;            /* 0 = unlimited (unbiased); else b <= max_bounces (biased) */
    uint32_t rr_start;               /* bounces before Russian roulette; 0 = 3 */
    uint64_t seed;
    /* optional closest-hit override (e.g. Embree), as in rad_render; NULL = rad_scene_intersect.
     * Called from several threads at once with one ray. */
    rad_result (*intersect)(void *user, size_t count, const float *o, const float *d,
                            const float *tmax, rad_hit *hits);
    void *intersect_user;
    /* rows are rendered through this (e.g. rad_threads_parallel_for); NULL = serial */
    rad_parallel_for_fn parallel_for;
    void *parallel_user;
} rad_reference_desc;

typedef struct rad_reference_stats {
    uint64_t paths;
    uint64_t rays;            /* closest-hit queries: bounces and shadow rays */
    double mean_vertices;     /* surface hits per path */
    double noise_rel;         /* sqrt(sum of pixel-mean variances / sum of L^2): the relative
                                 RMS error this image has from its own noise */
    double seconds;
} rad_reference_stats;

/* rgb: 3*width*height radiance, row 0 at the top. variance (optional, NULL): per pixel and
 * channel the estimated variance of the pixel value (sample variance / spp; 0 when spp = 1).
 * stats optional. RAD_ERROR_INVALID_ARGUMENT on bad sizes or camera, RAD_ERROR_BAD_LIGHT as
 * rad_scene_direct_at, RAD_ERROR_OUT_OF_MEMORY, or the intersect callback's error. */
rad_result rad_reference_render(const rad_reference_desc *desc, float *rgb, float *variance,
                                rad_reference_stats *stats);

/* Irradiance (W/m^2) on a small surface at each point (position, normal; count of each), as
 * rad relight --probe reports it: direct = the light arriving straight from the lights and
 * emitters (next-event estimation with MIS against the cosine ray), indirect = the light
 * arriving after one reflection or more (the cosine ray's path, pi * its radiance). desc: scene,
 * direct, max_bounces, rr_start, seed, intersect and parallel_for are used (camera, size, spp
 * and mode are not). samples per point; the *_var outputs (optional) get the variance of each
 * mean (sample variance / samples). rays_out (optional): rays traced. */
rad_result rad_reference_irradiance(const rad_reference_desc *desc, size_t count, const float *positions,
                                    const float *normals, uint32_t samples, float *direct, float *indirect,
                                    float *direct_var, float *indirect_var, uint64_t *rays_out);
#endif
