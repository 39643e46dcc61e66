/* cli.h - the `rad` command-line program (tools/cli/): one file per command (cmd_<name>.c),
 * the command table in main.c, and the pieces several commands share, declared here.
 * Exit status of every command: 0 success, 1 error (one line on stderr), 2 bad usage. */
#ifndef RAD_TOOLS_CLI_H
#define RAD_TOOLS_CLI_H

#include "rad.h"
#include "render.h"
#include "sceneio.h"
#include "target.h"
#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <stdint.h>

#define RAD_CLI_EXIT_USAGE 2
#define RAD_CLI_MAX_LIGHTS 64
#define RAD_CLI_MAX_EMITTERS 64

/* ------------------------------------------------------------ the commands (argv without "rad NAME") */
int rad_cli_bake(int argc, char **argv);       /* cmd_bake.c */
int rad_cli_relight(int argc, char **argv);    /* cmd_relight.c */
int rad_cli_viewfactor(int argc, char **argv); /* cmd_viewfactor.c */
int rad_cli_info(int argc, char **argv);       /* cmd_info.c */
int rad_cli_demo(int argc, char **argv);       /* cmd_demo.c */
int rad_cli_sweep(int argc, char **argv);      /* cmd_sweep.c */
int rad_cli_export(int argc, char **argv);     /* cmd_export.c */
int rad_cli_reference(int argc, char **argv);  /* cmd_reference.c; --light and --camera as relight */
int rad_cli_compare(int argc, char **argv);    /* cmd_compare.c: `rad compare A.hdr B.hdr` */
int rad_cli_scenegen(int argc, char **argv);   /* cmd_scene.c: `rad scene` (rad_cli_scene is sceneio.h's type) */
/* rad_cli_bench: tools/bench/bench.h */

/* ------------------------------------------------------------ messages, help, values (common.c) */
/* "rad: error: ..." on stderr; returns 1. */
int rad_cli_fail(const char *fmt, ...);
/* "rad CMD: ... (see 'rad CMD --help')" on stderr; returns RAD_CLI_EXIT_USAGE. */
int rad_cli_usage(const char *cmd, const char *fmt, ...);
/* 1 when an argument is --help or -h. */
int rad_cli_wants_help(int argc, char **argv);
int rad_cli_ends_with(const char *s, const char *suffix);
/* A JSON string on stdout: quotes and backslashes escaped, control characters as \uXXXX. */
void rad_cli_json_string(const char *s);
double rad_cli_now(void); /* monotonic seconds */
/* A bounce count: JSON value (a number, or "inf" quoted) and text (inf). */
void rad_cli_bounces_json(char buf[32], uint32_t bounces);
const char *rad_cli_bounces_text(uint32_t bounces); /* a static buffer: single-threaded CLI */
const char *rad_cli_reorder_name(uint32_t reorder); /* RAD_REORDER_* */
uint32_t rad_cli_quality_level(uint32_t quality);   /* RAD_QUALITY_* -> encoder level 0..2 */
/* The default view of a loaded bake (rad relight, rad reference): the one saved with it, else
 * a camera framing the scene's bounds. */
rad_camera rad_cli_bake_camera(const rad_bake *bake);

/* ------------------------------------------------------------ progress bar and stage timing (stages.c) */
typedef struct rad_cli_stages {
    const char *names[8];
    double start[8], seconds[8];
    int count;
    int bar;            /* draw a progress bar on stderr */
    double t0, last_draw;
} rad_cli_stages;
/* rad_progress_fn; user = rad_cli_stages*. A new stage ends the previous one. */
int rad_cli_stages_progress(const char *stage, double fraction, void *user);
double rad_cli_stages_seconds(const rad_cli_stages *sc, const char *stage);

/* ------------------------------------------------------------ visibility and Embree (rays.c) */
/* voxel|bvh|none|embree -> RAD_VISIBILITY_* (embree = CUSTOM), -1 when unknown. */
int rad_cli_visibility_from_name(const char *s);
const char *rad_cli_default_visibility(void); /* "embree" when built with it, else "bvh" */
typedef struct rad_cli_rays {
#ifdef RAD_HAVE_EMBREE
    rad_embree *embree;
#endif
    int use_embree;
} rad_cli_rays;
/* Sets up Embree for a scene when asked for (vis, optional, gets its visibility callback).
 * 0, or 1 after a message. */
int rad_cli_rays_open(rad_cli_rays *cr, const rad_scene *scene, int want_embree, rad_visibility_callback *vis);
void rad_cli_rays_close(rad_cli_rays *cr);
#ifdef RAD_HAVE_EMBREE
/* rad_render_desc.intersect for user = rad_embree*. */
rad_result rad_cli_embree_intersect(void *user, size_t count, const float *o, const float *d,
                                    const float *tmax, rad_hit *hits);
#endif

/* ------------------------------------------------------------ a timed relight on a device (run_relight.c) */
typedef struct rad_cli_relight_result {
    uint32_t n;
    float *direct, *indirect;
    double t_direct, t_upload, t_multiply_median, t_multiply_min, t_multiply_max, t_render;
    int backend;
    int matrix_kind;
    char device[128]; /* rad_device_info.name, JSON-safe */
    rad_device *dev;  /* kept for the GL frame (shadow maps, raster image) */
} rad_cli_relight_result;
/* Direct light (rays, or GL shadow maps with direct_gl), matrix_kind (0 = the stored form;
 * naive_k bounces for RAD_MATRIX_FORM_FACTORS_F32) uploaded to backend, repeat multiplies
 * timed. 0, or 1 after a message with nothing left to free. */
/* --emitter NAME:R,G,B (tools/cli/emitters.c) */
typedef struct rad_cli_emitters {
    int count;
    char name[RAD_CLI_MAX_EMITTERS][RAD_NAME_MAX + 1];
    float rgb[RAD_CLI_MAX_EMITTERS][3];
} rad_cli_emitters;
typedef struct rad_cli_emitters_stats {
    int count;        /* bases made */
    size_t bytes;     /* they held */
    double t_basis;   /* seconds to make them (once per bake) */
    double t_apply;   /* seconds to combine them (per frame) */
} rad_cli_emitters_stats;
/* Appends one --emitter value (the name is everything before the last ':'); 1 ok, 0 malformed. */
int rad_cli_parse_emitter(const char *arg, rad_cli_emitters *set);
/* The emitters' patch direct light (3n, malloc'd) with the named radiances and the scene's for
 * the other emitters, and the radiance each material shows (3 per material, malloc'd). Prints
 * the error (an unknown name lists the bake's materials) and returns 1 on failure. */
int rad_cli_emitters_direct(const rad_bake *bake, const rad_cli_emitters *set, const rad_direct_desc *dd,
                            float **direct, float **emission, rad_cli_emitters_stats *st);

/* extra_direct: 3n added to the direct light before the multiply (runtime emitters), or NULL. */
int rad_cli_relight_compute(const rad_bake *bake, const rad_direct_desc *dd, int backend, int matrix_kind,
                            uint32_t naive_k, int repeat, int direct_gl, const float *extra_direct,
                            const rad_hooks *hooks, rad_cli_relight_result *rr);
void rad_cli_relight_free(rad_cli_relight_result *rr);

/* ------------------------------------------------------------ images and per-patch CSV (outputs.c) */
/* .png (exposure <= 0: automatic) or .hdr by the path's ending. 0, or 1 after a message. */
int rad_cli_write_image(const char *path, int w, int h, const float *rgb, float exposure);
/* A ray-traced render (rad_render) into a new *out (free it); *secs its time. */
/* emission, albedo: 3 per material (rad_render_desc.emission / .albedo), or NULL. */
/* rad_render of rd (its scene fields filled) at the camera, size and samples, with Embree when
 * cr has it: a new w*h*3 image in *out and the seconds in *secs. 0, or the failure's exit code. */
int rad_cli_render_run(rad_render_desc *rd, const rad_camera *cam, int w, int h, int spp, rad_cli_rays *cr,
                       float **out, double *secs);
int rad_cli_render_image(const rad_bake *bake, const rad_direct_desc *dd, const float *indirect,
                         const rad_camera *cam, int w, int h, int spp, rad_cli_rays *cr, int include_direct,
                         const float *emission, const float *albedo, float **out, double *secs);
/* patch,x,y,z,nx,ny,nz,area,direct_rgb,indirect_rgb: written to PATH.tmp, then renamed. */
int rad_cli_write_patch_csv(const char *path, const rad_bake *bake, const float *direct, const float *indirect);

/* ------------------------------------------------------------ relight's probe sets (relight_probes.c) */
typedef struct rad_cli_probes {
    const char *csv;           /* --probes OUT.csv */
    float spacing;             /* --probe-spacing (0: the library's default) */
    float radius;              /* --probe-spheres R (0: none) */
    uint32_t rays;             /* --probe-rays (0: the library's default, 4096) */
    int basis;                 /* --probe-basis: RAD_PROBE_*; after the run, the automatic set's */
    int basis_given;           /* --probe-basis given (else cube for --probe, sh2 for --probes) */
    int usage_rc, written;
    rad_probes *set;           /* the automatic set (--probes, or --probe-spheres without --probe) */
    float *coeffs;
    size_t count;
    rad_probes *points;        /* the --probe points' set */
    float *points_coeffs;
    int points_basis;
    double t_create, t_update;
} rad_cli_probes;
/* 0: not a probe-set option; 1: consumed with its value (skip it); -1: bad, usage_rc to return. */
int rad_cli_probes_option(rad_cli_probes *st, const char *a, const char *v);
/* After the frame: the --probe points' set (a clear error for a point outside the scene, inside
 * a wall or on a surface), its indirect irradiance facing +x..-z into axes_out[p][1]; the
 * automatic set with --probes (CSV written) or --probe-spheres alone. Both from direct +
 * indirect on the patches. 0, or 1 after a message. */
int rad_cli_probes_run(rad_cli_probes *st, const rad_bake *bake, const float *direct, const float *indirect, uint32_t n,
                       const float *albedo, const float (*given)[3], int ngiven, float (*axes_out)[2][6][3]);
/* --probe-spheres: draws the probes (the automatic set, else the --probe points) as balls
 * (albedo 0.8) over a render of cam, lit by their probe and, with include_direct, by dd's
 * direct light. */
int rad_cli_probes_draw(const rad_cli_probes *st, const rad_bake *bake, const rad_direct_desc *dd, const rad_camera *cam,
                        int w, int h, int include_direct, float *rgb);
void rad_cli_probes_json(const rad_cli_probes *st); /* ,"probe_set":{...} for the automatic set */
/* ,"probes":[{"position":[..],"indirect":{"+x":[r,g,b],..},"direct":{..}},..]: out[probe][direct,
 * indirect][+x..-z][rgb] (the shape rad relight --probe and rad reference --probe share) */
void rad_cli_probe_values_json(int count, const float (*pos)[3], const float (*out)[2][6][3]);
void rad_cli_probes_fail(rad_cli_probes *st); /* removes the CSV written */
void rad_cli_probes_free(rad_cli_probes *st);

/* ------------------------------------------------------------ bake options and the bake step (bake_opts.c) */
/* What `rad bake` and `rad demo` share. */
typedef struct rad_cli_bake_opts {
    const char *scene, *out;
    uint32_t patches, samples, bounces;
    float voxel;
    const char *visibility;
    int keep_f, json, quiet, threads;
    double max_memory_mb;
    rad_compress_desc comp;
    int no_cull;          /* rad bake --no-cull */
    int no_balance;       /* rad bake --no-balance */
    double target_error;  /* rad bake --target-error E; 0 = off */
    rad_cli_scene_opts scene_opts; /* --duplicates, --duplicate-distance, --duplicate-win */
} rad_cli_bake_opts;
/* The bake options of `rad bake --help` but --no-cull, --no-balance and --target-error
 * (rad bake's own). need_out: SCENE and -o are required. 0, or the usage exit status. */
int rad_cli_bake_opts_parse(const char *cmd, int argc, char **argv, rad_cli_bake_opts *o, int need_out);
/* Loads the scene into cs and bakes it (progress into sc, Embree in cr when asked for).
 * tr: filled when o->target_error > 0 (the voxel size is then chosen by rad_target_choose).
 * 0, or 1 after a message (the caller frees cs and cr either way). */
int rad_cli_bake_run(const rad_cli_bake_opts *o, rad_hooks *hooks, rad_cli_scene *cs, rad_bake **out_bake,
                     rad_cli_stages *sc, rad_cli_rays *cr, double *t_load, rad_target_result *tr);

#endif
