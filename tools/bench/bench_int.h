/* bench_int.h - what the files of `rad bench` (tools/bench/) share: options, rows, cases,
 * matrices, references and the context of a run, and each file's entry points. Internal to
 * tools/bench/: the CLI sees only bench.h. */
#ifndef RAD_TOOLS_BENCH_INT_H
#define RAD_TOOLS_BENCH_INT_H

#include "bench.h"
#include "rad.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define BENCH_CACHE_VERSION 2u
#define BENCH_PATH 1024
#define BENCH_MAX_LIST 16
#define BENCH_MAX_SETTINGS 16
#define BENCH_MAX_REPEAT 101
#define BENCH_MAX_SLOTS 32
#define BENCH_MAX_CASES 32

/* ------------------------------------------------------------ options (options.c) */
typedef struct bench_setting {
    char label[32];
    float shift;
    uint32_t outlier_mode;
    float outlier_value;
    uint32_t reorder;
    uint32_t quality;
} bench_setting;

typedef struct bench_opts {
    int quick, check, portable, quiet, threads, scene_set, no_blas;
    int sweep_set; /* --sweep given: it also picks the synthetic sizes that get the sweep */
    int json_stdout, csv_stdout;
    const char *json_path, *csv_path, *md_path, *out_dir, *cache_dir;
    uint32_t sizes[BENCH_MAX_LIST];
    int nsizes;
    uint32_t sweep_sizes[BENCH_MAX_LIST];
    int nsweep;
    uint32_t bounces[BENCH_MAX_LIST];
    int nbounces;
    uint32_t synthetic[BENCH_MAX_LIST];
    int nsynthetic;
    const char *scene;          /* folder name under RAD_SCENES, or "none" */
    uint32_t scene_patches;
    int backends[RAD_BACKEND_COUNT];
    int nbackends;
    uint32_t repeat;
    double budget_s;            /* 0: none */
    double group_s;             /* timing budget per case and backend */
    size_t bw_bytes;
    /* the whole frame (frame.c): patch targets and scenes ("cornell" or a RAD_SCENES folder) */
    uint32_t frame_sizes[BENCH_MAX_LIST];
    int nframe_sizes;           /* -1 while unset (the defaults apply), 0 for none */
    char frame_scene_buf[256];
    const char *frame_scenes[BENCH_MAX_LIST];
    int nframe_scenes;          /* -1 while unset */
    int frame_only;             /* --frame-only: no relight cases */
    rad_direct_desc frame_shadows; /* --shadows: its shadows, shadow_map_size, shadow_map_filter */
    const char *frame_json_path, *frame_csv_path;
    /* --frame-transfer RAYS: the output transfer stage (rad_output_transfer at frame_transfer_points
     * surface points, built once per case with RAYS rays each); 0: off */
    uint32_t frame_transfer_rays, frame_transfer_points;
    float frame_transfer_prune;
    uint32_t frame_transfer_format;
} bench_opts;

extern const char *const bench_help;
/* 0, or the usage exit status after a message. */
int bench_parse_opts(int argc, char **argv, bench_opts *o);

/* ------------------------------------------------------------ rows, machine, limits, the run */
typedef struct bench_row {
    int skipped;
    char reason[256];
    char scene[32];
    uint32_t n, n_target;
    char backend[24];
    char device[128];
    const char *variant;        /* "naive", "float", "bc1"; OpenBLAS baselines "naive-blas", "float-blas" */
    uint32_t bounces;           /* RAD_BOUNCES_INFINITE: "inf" */
    char setting[32];           /* BC1 setting label */
    double shift;
    char threshold[32];
    char reorder[16];
    int level;                  /* BC1 encoder level, -1 otherwise */
    double ms, ms_min, ms_max, upload_ms;
    int repeat;
    double bytes, bytes_read, device_bytes;
    double bound_ms, fraction_of_bound;
    double rel_error, rel_error_same_bounces, rel_error_vs_float;
    double log_rmse, s_rel_rmse, outliers, compress_s;
    const char *reference;      /* what rel_error compares against */
    int pareto;                 /* on the error-vs-time front of its scene, n and backend */
} bench_row;

typedef struct bench_cost {
    char scene[32];
    uint32_t n, n_target;
    double voxel, rays, samples;
    double t_voxelize, t_ff, t_transfer, t_save, t_total;
    double kb_voxelize, kb_ff, kb_transfer, kb_peak;
    double t_compress, kb_compress, kb_compress_extra; /* default BC1 setting */
    int cached;
} bench_cost;

#define BENCH_BW_METHODS 5
typedef struct bench_limits {
    double bw_gbs, bw_median_gbs, bw1_gbs; /* streaming read: the best of every method and thread
                                              count (the bound), the median of that one, best at 1 thread */
    double bw_method_gbs[BENCH_BW_METHODS][2]; /* best per read loop, [0] all threads, [1] one; NAN: not run */
    const char *bw_method_name[BENCH_BW_METHODS];
    int bw_best_method, bw_best_threads;   /* which gave bw_gbs (-1: none) */
    float bw_sink;                         /* the loops' sums, kept */
    double fma_gflops, fma1_gflops;        /* FMA peak, all threads and one */
    double float_gflops;                   /* float S multiply, cache-resident matrix, CPU backend */
    double bc1_gtexels;                    /* BC1 multiply, cache-resident matrix, CPU backend */
    uint32_t float_n, bc1_n;
    size_t bw_bytes;
    const char *fma_kind;
} bench_limits;

typedef struct bench_machine {
    char model[128], flags[96], date[40];
    int cores;
    double mem_gib;
    double load_start[3], load_end[3];
} bench_machine;

typedef struct bench_log {
    char last[256];
} bench_log;

typedef struct bench_ctx {
    bench_opts o;
    rad_hooks hooks; /* thread pool + log capture */
    int threads;
    bench_log log;
    bench_row *rows;
    size_t nrows, caprows;
    bench_cost costs[BENCH_MAX_CASES];
    int ncosts;
    bench_limits lim;
    bench_machine mach;
    double t_start;
    char cache[BENCH_PATH];
    char scenes_dir[BENCH_PATH];
    char visibility[16];
    struct bench_frames *frames; /* frame.c; NULL when no frame rows are wanted */
} bench_ctx;

/* machine.c */
void bench_machine_info(bench_machine *m);
void bench_read_loadavg(double l[3]);
/* limits.c: fills cx->lim */
void bench_measure_limits(bench_ctx *cx);

/* ------------------------------------------------------------ cases and bakes (cases.c) */
typedef struct bench_case {
    char scene[32];          /* "cornell", a RAD_SCENES folder, or "synthetic" */
    char arg[BENCH_PATH];    /* argument for rad_cli_scene_load */
    uint32_t n_target, n;
    float voxel;
    int sweep;               /* every BC1 setting, not only the default */
    int synthetic;
    int point_light;         /* the scene has no emitters: light it with a point light */
    char key[192];           /* cache key: scene, patch target, samples, visibility, version */
    char radb[BENCH_PATH];
    int skip;
    char reason[256];
} bench_case;

/* Runs fn(cx, a, b) in a forked child; returns its exit status (or -1). */
typedef int (*bench_child_fn)(const bench_ctx *cx, const void *a, const void *b);
int bench_run_child(const bench_ctx *cx, bench_child_fn fn, const void *a, const void *b);
/* The case list of the options: Cornell sizes, the RAD_SCENES scene, synthetic sizes. */
int bench_list_cases(const bench_ctx *cx, bench_case *cases);
int bench_prepare_case(bench_ctx *cx, bench_case *bc);
bench_cost *bench_find_cost(bench_ctx *cx, const char *scene, uint32_t n_target);

/* ------------------------------------------------------------ compressed matrices (compressed.c) */
typedef struct bench_bc1 {
    bench_setting set;
    rad_matrix m;            /* a view of the arrays below */
    uint8_t *blocks;
    uint32_t *perm;
    float *row_scale;
    rad_outlier *outliers;
    double log_rmse, s_rel_rmse, bytes_matrix, compress_s, peak_kb, extra_kb;
    uint32_t reorder_used;
    int ok;
    char reason[256];
} bench_bc1;

typedef struct bench_bc1_header {
    char magic[8];
    uint32_t version, n, n4, zero_level, reorder_used, quality, has_row_scale, pad;
    float shift, log_ref[3];
    uint64_t block_bytes, outlier_count;
    double log_rmse, s_rel_rmse, bytes_matrix, compress_s, peak_kb, extra_kb;
} bench_bc1_header;

void bench_bc1_free(bench_bc1 *c);
void bench_bc1_view(bench_bc1 *c, const bench_bc1_header *h);
void bench_bc1_header_from(bench_bc1_header *h, const rad_matrix *m, const rad_bake_info *ci, double secs,
                           double peak_kb, double extra_kb);
void bench_setting_desc(const bench_setting *s, rad_compress_desc *cd);
const char *bench_threshold_text(const bench_setting *s, char *buf, size_t size);
const char *bench_reorder_text(uint32_t r);
int bench_settings(int sweep, int quick, uint32_t n, bench_setting *out);

/* ------------------------------------------------------------ synthetic S (synthetic.c) */
typedef struct bench_synth {
    uint32_t n;
    rad_patch *patches; /* the room's patches: position, normal, area, albedo, axis */
    float *F;           /* n*n row-major form factors */
    float *rho;         /* 3n albedo */
    float *S[3];        /* n*n per channel: the synthetic transfer matrix */
    double *neumann;    /* infinite-bounce solution of F for the direct light, double */
    rad_hooks hooks;    /* for the compressor (thread pool) */
} bench_synth;

rad_result bench_synth_build(const rad_hooks *hooks, uint32_t n, bench_synth *out);
void bench_synth_free(bench_synth *sy);
/* Views of the synthetic F (naive, 8 bounces unless changed) and S (float RGB); either may be NULL. */
void bench_synth_views(const bench_synth *sy, rad_matrix *fm, rad_matrix *sm);
void bench_synth_direct(const bench_synth *sy, float *direct);
void bench_neumann_solve(const bench_synth *sy, const float *x, double *y);
/* In process: compress the synthetic S one way (1 ok, 0 with out->reason). */
int bench_synth_compress(bench_synth *sy, const bench_setting *set, bench_bc1 *out);
/* A setting's matrix: from the cache, else compressed in a child (sy: synthetic, in process). */
int bench_load_bc1_setting(bench_ctx *cx, const bench_case *bc, const rad_bake *bake, bench_synth *sy,
                           const bench_setting *set, bench_bc1 *out);

/* ------------------------------------------------------------ references (refs.c) */
typedef struct bench_refs {
    uint32_t n;
    float *direct;
    double *exact;        /* float/BC1 rows: exact solve (bakes) or the synthetic S in double */
    double *exact_naive;  /* naive rows: exact solve (bakes) or the Neumann solution of F */
    double *sref;         /* float S in double */
    double *kref[BENCH_MAX_LIST]; /* sum_{i=1..k} (F diag rho)^i direct in double, per bounce count */
    const char *ref_s, *ref_naive;
} bench_refs;

void bench_refs_free(bench_refs *r);
int bench_bounce_refs(bench_ctx *cx, const rad_matrix *fm, const float *x, const uint32_t *ks, int nk, double **out);
int bench_exact_solution(bench_ctx *cx, const bench_case *bc, const rad_bake *bake, const float *direct, double *out);

/* ------------------------------------------------------------ timing (timing.c) and one case (measure.c) */
typedef struct bench_slot {
    const char *variant;
    uint32_t bounces;
    int kidx;                 /* index into the bounce list (naive) */
    const bench_bc1 *bc1;     /* bc1 */
    int portable;
    int blas;                 /* naive-blas, float-blas: BLAS on the host arrays, no device */
    struct bench_blas *blas_op;
    rad_matrix m;
    rad_device *dev;
    float *y;
    double t[BENCH_MAX_REPEAT];
    int nt;
    double upload_ms, device_bytes;
    char device[128];
    int failed;
    char reason[256];
} bench_slot;

void bench_skip_row(bench_ctx *cx, const bench_case *bc, int backend, const char *variant, uint32_t bounces,
                    const char *setting, const char *reason);
void bench_emit_slot_row(bench_ctx *cx, const bench_case *bc, int backend, bench_slot *s, const bench_refs *rf);
void bench_run_backend(bench_ctx *cx, const bench_case *bc, int backend, bench_slot *slots, int ns,
                       const bench_refs *rf);
int bench_run_case(bench_ctx *cx, bench_case *bc, const int *backends, int nbk);

/* ------------------------------------------------------------ reports (report.c, markdown.c, plots.c) and checks (checks.c) */
void bench_write_json(const bench_ctx *cx, FILE *f);
void bench_write_csv(const bench_ctx *cx, FILE *f);
void bench_write_table(const bench_ctx *cx, FILE *f);
void bench_write_markdown(const bench_ctx *cx, FILE *f, const char *cmdline);
int bench_write_plot_data(const bench_ctx *cx, const char *dir);
/* 1 for "naive" and "naive-blas", 2 for "float" and "float-blas", 3 for "bc1", 0 otherwise. */
int bench_variant_kind(const char *variant);
int bench_variant_is_blas(const char *variant);
/* 1 when this run times the OpenBLAS peers; else 0 and why in why[size]. */
int bench_blas_wanted(const bench_ctx *cx, char *why, size_t size);
/* The row of a (scene, n_target, backend, variant, bounces, setting) or NULL. */
const bench_row *bench_find_row(const bench_ctx *cx, const char *scene, uint32_t n_target, const char *backend,
                                const char *variant, uint32_t bounces, const char *setting);
double bench_row_ms(const bench_row *r); /* NAN for NULL */
const char *bench_bounces_str(uint32_t b, char *buf, size_t size);
void bench_mark_pareto(bench_ctx *cx);
void bench_print_summary(const bench_ctx *cx, int failures, double secs);
int bench_check_rows(const bench_ctx *cx); /* the number of failures */

/* ------------------------------------------------------------ the whole frame (frame.c, frame_report.c) */
/* Stages of one frame, in order; FRAME_TOTAL = direct + upload + multiply + read back + output
 * (per frame, then the median). FRAME_LIGHTMAP (the gather at a 256x256 lightmap's points) and
 * FRAME_DIRECT_CACHED (the same direct light with its shadows kept from the previous frame,
 * rad_bake_direct_cached: the lights did not move), with --shadows map FRAME_DIRECT_MAP (the
 * direct light with CPU shadow maps: the lights moved), and FRAME_TRANSFER (--frame-transfer:
 * rad_output_transfer_evaluate of direct + indirect at the transfer's points; NAN when off) are
 * timed in the same frame, kept out of it. */
enum { FRAME_DIRECT, FRAME_UPLOAD, FRAME_MULTIPLY, FRAME_READ_BACK, FRAME_OUTPUT, FRAME_LIGHTMAP, FRAME_DIRECT_CACHED,
       FRAME_TRANSFER, FRAME_DIRECT_MAP, FRAME_TOTAL, FRAME_STAGES };
extern const char *const bench_frame_stage_names[FRAME_STAGES];

typedef struct bench_frame_row {
    int skipped;
    char reason[256];
    char scene[32];
    uint32_t n, n_target;
    char backend[24];
    char device[128];
    const char *matrix;        /* "bc1" (default setting), "float", "float-blas" */
    char lights[96];           /* what lit the direct stage */
    char visibility[16];       /* shadow rays of the direct stage */
    uint32_t vertices, lightmap_points;
    /* --frame-transfer: receivers, rays, non-zeros, bytes held, creation seconds (0 when off) */
    uint32_t transfer_receivers, transfer_rays;
    double transfer_nonzeros, transfer_bytes, transfer_create_s;
    int repeat;
    double ms[FRAME_STAGES], ms_min[FRAME_STAGES], ms_max[FRAME_STAGES]; /* NAN: the stage does not exist */
    double matrix_bytes, bytes_read;   /* held, read per multiply */
    double rel_error_output;   /* vertices: against gather(direct + S direct) computed separately in double */
    double rel_error_lightmap; /* the same at the lightmap points */
    double rel_error_vs_float; /* vertices: against the float S frame's reference */
    double rel_error_direct_map; /* --shadows map: the patches' direct light against the rays' */
    double out_mean;           /* mean of the vertex output (a lit frame is not black) */
    double bake_s;             /* wall clock of the bake (this run or the cache's record) */
    int bake_cached;
} bench_frame_row;

/* Bakes the frame cases (before any BLAS thread starts, like the relight cases). 0 or 1. */
int bench_frame_prepare(bench_ctx *cx);
/* Times every frame case on every backend into cx->frames. 0 or 1. */
int bench_frame_run(bench_ctx *cx, const int *backends, int nbk);
void bench_frame_free(bench_ctx *cx);
size_t bench_frame_count(const bench_ctx *cx);
const bench_frame_row *bench_frame_get(const bench_ctx *cx, size_t i);
void bench_frame_write_json(const bench_ctx *cx, FILE *f);
void bench_frame_write_csv(const bench_ctx *cx, FILE *f);
void bench_frame_write_table(const bench_ctx *cx, FILE *f);
void bench_frame_write_markdown(const bench_ctx *cx, FILE *f);
int bench_check_frames(const bench_ctx *cx); /* checks.c: the number of failures */

/* ------------------------------------------------------------ helpers (util.c) */
double bench_now_s(void);
/* snprintf that truncates silently (paths and messages here are far below the buffer sizes;
 * a wrapper keeps GCC's -Wformat-truncation from flagging every bounded call). */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((format(printf, 3, 4)))
#endif
void bench_sfmt(char *buf, size_t size, const char *fmt, ...);
/* Rounds of a round-robin group: --repeat at least, more while they fit in half the group
 * budget, fewer (>= 3) when even --repeat would not fit; round_s: one round's seconds. */
int bench_rounds(const bench_ctx *cx, int rounds, double round_s);
/* One CSV field: str quoted (quotes doubled), else num (%.6g), empty when not finite. */
void bench_csv_field(FILE *f, const char *str, double num);
int bench_fail(const char *fmt, ...);  /* "rad bench: error: ..."; returns 1 */
int bench_usage(const char *fmt, ...); /* "rad bench: ... (see 'rad bench --help')"; returns 2 */
void bench_note(int quiet, const char *fmt, ...); /* progress on stderr */
int bench_file_exists(const char *path);
int bench_dir_exists(const char *path);
double bench_peak_rss_kb(void);    /* this process so far, KiB */
double bench_current_rss_kb(void); /* KiB (Linux /proc; 0 elsewhere) */
int bench_cmp_double(const void *a, const void *b);
int bench_write_file_atomic(const char *path, const void *const *parts, const size_t *sizes, int count);
int bench_read_exact(FILE *f, void *dst, size_t size);
uint32_t bench_lcg_next(uint32_t *s);
bench_row *bench_new_row(bench_ctx *cx); /* NULL when out of memory */
int bench_over_budget(const bench_ctx *cx);

#endif
