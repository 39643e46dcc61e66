/* cases.c - the cases (Cornell sizes, one scene of RAD_SCENES, synthetic sizes) and their
 * bakes: the voxel size per patch target, the bake in a child process (its own peak memory),
 * the cache, and the cost record of every bake. */
#include "bench_int.h"
#include "sceneio.h"
#include "threads.h"
#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

typedef struct probe_ctx {
    uint32_t n;
} probe_ctx;

/* The bake logs "bake of N patches needs about ..." when it refuses a size limit: with a
 * limit of 1 byte it stops right after voxelizing, which is how the patch count of a voxel
 * size is found without running the form factors. */
static void probe_log(int level, const char *msg, void *user)
{
    unsigned n;
    (void)level;
    if (sscanf(msg, "bake of %u patches", &n) == 1) ((probe_ctx *)user)->n = n;
}

static uint32_t probe_patches(const rad_scene *scene, float h)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    probe_ctx pc;
    rad_result r;
    memset(&d, 0, sizeof d);
    memset(&pc, 0, sizeof pc);
    d.scene = scene;
    d.voxel_size = h;
    d.max_memory = 1; /* same samples as the real bake: the patch set must be identical */
    d.visibility = RAD_VISIBILITY_NONE;
    d.hooks.log = probe_log;
    d.hooks.log_user = &pc;
    r = rad_bake_create(&d, &b);
    if (r == RAD_OK) {
        rad_bake_info info;
        rad_bake_get_info(b, &info);
        pc.n = info.patch_count;
        rad_bake_destroy(b);
    }
    return pc.n;
}

/* The voxel size whose patch count is closest to target (patch counts jump in steps as grid
 * lines cross walls, so not every count exists): a few Newton-like steps on n ~ 1/h^2, then
 * bisection on the crossing, keeping the best probe. */
static float find_voxel(const rad_scene *scene, uint32_t target, uint32_t *n_best)
{
    rad_scene_info si;
    double h, lo = 0, hi = 0, best_h = 0;
    uint32_t best_d = UINT32_MAX, n;
    int it;
    rad_scene_get_info(scene, &si);
    h = sqrt(si.total_area / (double)target);
    *n_best = 0;
#define BENCH_PROBE(hh)                                                            \
    do {                                                                           \
        n = probe_patches(scene, (float)(hh));                                     \
        if (n) {                                                                   \
            uint32_t dd = n > target ? n - target : target - n;                    \
            if (dd < best_d) best_d = dd, best_h = (float)(hh), *n_best = n;       \
            if (n >= target && (float)(hh) > lo) lo = (float)(hh);                 \
            if (n < target && (hi == 0 || (float)(hh) < hi)) hi = (float)(hh);     \
        }                                                                          \
    } while (0)
    for (it = 0; it < 12 && best_d; ++it) {
        double f;
        BENCH_PROBE(h);
        if (!n) return 0.0f;
        f = sqrt((double)n / (double)target);
        if (f > 1.5) f = 1.5;
        if (f < 0.67) f = 0.67;
        if (fabs(f - 1.0) < 1e-4) f = n > target ? 1.0005 : 0.9995;
        h *= f;
    }
    for (it = 0; it < 40 && best_d && lo > 0 && hi > lo && (hi - lo) > 1e-6 * hi; ++it) BENCH_PROBE(0.5 * (lo + hi));
#undef BENCH_PROBE
    return (float)best_h;
}

typedef struct stage_rec {
    char names[8][24];
    double seconds[8], kb[8];
    int count, current;
    double t_mark;
} stage_rec;

static void stage_close(stage_rec *s, double t)
{
    if (s->current >= 0) {
        s->seconds[s->current] += t - s->t_mark;
        s->kb[s->current] = bench_peak_rss_kb();
    }
    s->current = -1;
}

/* Progress hook of the bake child: time and peak RSS at the end of every stage. */
static int stage_progress(const char *stage, double fraction, void *user)
{
    stage_rec *s = (stage_rec *)user;
    double t = bench_now_s();
    int i;
    (void)fraction;
    if (s->current >= 0 && strcmp(s->names[s->current], stage) == 0) return 0;
    stage_close(s, t);
    for (i = 0; i < s->count; ++i)
        if (strcmp(s->names[i], stage) == 0) break;
    if (i == s->count) {
        if (s->count == 8) return 0;
        bench_sfmt(s->names[s->count++], sizeof s->names[0], "%s", stage);
    }
    s->current = i;
    s->t_mark = t;
    return 0;
}

static double stage_get(const stage_rec *s, const char *name, int kb)
{
    int i;
    for (i = 0; i < s->count; ++i)
        if (strcmp(s->names[i], name) == 0) return kb ? s->kb[i] : s->seconds[i];
    return 0.0;
}

/* In the child: bake, save, write the cost sidecar. Returns the exit status. */
static int bake_child(const bench_ctx *cx, const bench_case *bc, const char *sidecar)
{
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake_desc bd;
    rad_bake *bake = NULL;
    rad_bake_info info;
    stage_rec sr;
    char err[512];
    int threads = cx->threads;
    double t0, t_bake, t_save;
    rad_result r;
    FILE *f;
#ifdef RAD_HAVE_EMBREE
    rad_embree *emb = NULL;
#endif
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    if (rad_cli_scene_load(bc->arg, &hooks, &cs, err, sizeof err) != RAD_OK) {
        fprintf(stderr, "rad bench: %s\n", err);
        return 1;
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.voxel_size = bc->voxel;
    bd.target_patches = bc->voxel > 0 ? 0 : bc->n_target;
    bd.bounces = RAD_BOUNCES_INFINITE;
    bd.visibility = RAD_VISIBILITY_BVH;
    bd.keep_form_factors = 1;
    bd.hooks = hooks;
#ifdef RAD_HAVE_EMBREE
    if (rad_embree_create(cs.scene, &emb) == RAD_OK) {
        bd.visibility = RAD_VISIBILITY_CUSTOM;
        bd.custom_visibility = rad_embree_visibility(emb);
    }
#endif
    memset(&sr, 0, sizeof sr);
    sr.current = -1;
    bd.progress = stage_progress;
    bd.progress_user = &sr;
    t0 = bench_now_s();
    r = rad_bake_create(&bd, &bake);
    stage_close(&sr, bench_now_s());
    t_bake = bench_now_s() - t0;
    if (r) {
        fprintf(stderr, "rad bench: bake of %s: %s\n", bc->arg, rad_result_string(r));
        rad_cli_scene_free(&cs);
        return 1;
    }
    t0 = bench_now_s();
    r = rad_bake_save(bake, bc->radb);
    t_save = bench_now_s() - t0;
    rad_bake_get_info(bake, &info);
    rad_bake_destroy(bake);
#ifdef RAD_HAVE_EMBREE
    rad_embree_destroy(emb);
#endif
    rad_cli_scene_free(&cs);
    if (r) {
        fprintf(stderr, "rad bench: %s: %s\n", bc->radb, rad_result_string(r));
        return 1;
    }
    f = fopen(sidecar, "w");
    if (!f) return 1;
    fprintf(f, "patches %u\nvoxel %.9g\nrays %llu\nsamples %u\nt_voxelize %.6f\nt_form_factors %.6f\n"
               "t_transfer %.6f\nt_save %.6f\nt_total %.6f\nkb_voxelize %.0f\nkb_form_factors %.0f\n"
               "kb_transfer %.0f\nkb_peak %.0f\n",
            info.patch_count, info.voxel_size, (unsigned long long)info.rays_traced, info.samples_total,
            stage_get(&sr, "voxelize", 0), stage_get(&sr, "form_factors", 0),
            stage_get(&sr, "transfer", 0) + stage_get(&sr, "solve", 0), t_save, t_bake + t_save,
            stage_get(&sr, "voxelize", 1), stage_get(&sr, "form_factors", 1),
            stage_get(&sr, "solve", 1) > stage_get(&sr, "transfer", 1) ? stage_get(&sr, "solve", 1) : stage_get(&sr, "transfer", 1),
            bench_peak_rss_kb());
    return fclose(f) == 0 ? 0 : 1;
}

int bench_run_child(const bench_ctx *cx, bench_child_fn fn, const void *a, const void *b)
{
    pid_t pid;
    int st = 0;
    fflush(stdout);
    fflush(stderr);
    pid = fork();
    if (pid < 0) return -1;
    if (pid == 0) _exit(fn(cx, a, b));
    if (waitpid(pid, &st, 0) != pid) return -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int bake_child_fn(const bench_ctx *cx, const void *a, const void *b)
{
    return bake_child(cx, (const bench_case *)a, (const char *)b);
}

static double sidecar_get(const char *path, const char *key)
{
    FILE *f = fopen(path, "r");
    char k[64];
    double v, out = NAN;
    if (!f) return NAN;
    while (fscanf(f, "%63s %lf", k, &v) == 2)
        if (strcmp(k, key) == 0) out = v;
    fclose(f);
    return out;
}

/* Finds the voxel size (cached), bakes when the cache has no bake for the key (in a child),
 * and records the bake cost. */
int bench_prepare_case(bench_ctx *cx, bench_case *bc)
{
    char vpath[BENCH_PATH + 64], side[BENCH_PATH + 16], err[512];
    bench_cost *cost;
    FILE *f;
    int cached;
    bench_sfmt(vpath, sizeof vpath, "%s/voxel-%s-%u.txt", cx->cache, bc->scene, bc->n_target);
    f = fopen(vpath, "r");
    if (!f || fscanf(f, "%f %u", &bc->voxel, &bc->n) != 2 || !(bc->voxel > 0)) {
        rad_cli_scene cs;
        rad_hooks plain;
        if (f) fclose(f);
        f = NULL;
        memset(&plain, 0, sizeof plain);
        if (rad_cli_scene_load(bc->arg, &plain, &cs, err, sizeof err) != RAD_OK) {
            bc->skip = 1;
            bench_sfmt(bc->reason, sizeof bc->reason, "%s", err);
            return 0;
        }
        {
            rad_scene_info si;
            rad_scene_get_info(cs.scene, &si);
            bc->point_light = si.emissive_triangles == 0;
        }
        bench_note(cx->o.quiet, "%s: finding the voxel size for %u patches", bc->scene, bc->n_target);
        bc->voxel = find_voxel(cs.scene, bc->n_target, &bc->n);
        rad_cli_scene_free(&cs);
        if (!(bc->voxel > 0)) {
            /* the probe depends on a log message; without it the bake's own target is close */
            bench_note(cx->o.quiet, "%s: no voxel size found, baking with target_patches = %u", bc->scene, bc->n_target);
            bc->voxel = 0.0f;
            bc->n = bc->n_target;
        } else {
            f = fopen(vpath, "w");
            if (f) fprintf(f, "%.9g %u %d\n", bc->voxel, bc->n, bc->point_light);
        }
    } else {
        int pl = 0;
        if (fscanf(f, "%d", &pl) == 1) bc->point_light = pl;
    }
    if (f) fclose(f);
    bench_sfmt(bc->key, sizeof bc->key, "%s-%u-h%.6g-s16-%s-v%u", bc->scene, bc->n_target, bc->voxel, cx->visibility,
             BENCH_CACHE_VERSION);
    bench_sfmt(bc->radb, sizeof bc->radb, "%s/%s.radb", cx->cache, bc->key);
    bench_sfmt(side, sizeof side, "%s.cost", bc->radb);
    cached = bench_file_exists(bc->radb) && bench_file_exists(side);
    if (!cached) {
        double t0 = bench_now_s();
        int rc;
        bench_note(cx->o.quiet, "%s: baking %u patches (voxel %.4g) -> %s", bc->scene, bc->n, bc->voxel, bc->radb);
        rc = bench_run_child(cx, bake_child_fn, bc, side);
        if (rc != 0) {
            bc->skip = 1;
            bench_sfmt(bc->reason, sizeof bc->reason, "bake failed (child exit %d)", rc);
            return 0;
        }
        bench_note(cx->o.quiet, "%s: baked in %.1f s", bc->scene, bench_now_s() - t0);
    }
    if (cx->ncosts < BENCH_MAX_CASES) {
        cost = &cx->costs[cx->ncosts++];
        memset(cost, 0, sizeof *cost);
        bench_sfmt(cost->scene, sizeof cost->scene, "%s", bc->scene);
        cost->n = (uint32_t)sidecar_get(side, "patches");
        cost->n_target = bc->n_target;
        cost->voxel = sidecar_get(side, "voxel");
        cost->rays = sidecar_get(side, "rays");
        cost->samples = sidecar_get(side, "samples");
        cost->t_voxelize = sidecar_get(side, "t_voxelize");
        cost->t_ff = sidecar_get(side, "t_form_factors");
        cost->t_transfer = sidecar_get(side, "t_transfer");
        cost->t_save = sidecar_get(side, "t_save");
        cost->t_total = sidecar_get(side, "t_total");
        cost->kb_voxelize = sidecar_get(side, "kb_voxelize");
        cost->kb_ff = sidecar_get(side, "kb_form_factors");
        cost->kb_transfer = sidecar_get(side, "kb_transfer");
        cost->kb_peak = sidecar_get(side, "kb_peak");
        cost->t_compress = cost->kb_compress = cost->kb_compress_extra = NAN;
        cost->cached = cached;
    }
    return 0;
}

bench_cost *bench_find_cost(bench_ctx *cx, const char *scene, uint32_t n_target)
{
    int i;
    for (i = 0; i < cx->ncosts; ++i)
        if (strcmp(cx->costs[i].scene, scene) == 0 && cx->costs[i].n_target == n_target) return &cx->costs[i];
    return NULL;
}

/* The cases in order: the Cornell sizes, the RAD_SCENES scene (skipped when missing), the
 * synthetic sizes. Returns the count (at most BENCH_MAX_CASES); cases must be zeroed. */
int bench_list_cases(const bench_ctx *cx, bench_case *cases)
{
    int ncases = 0, i;
    for (i = 0; i < cx->o.nsizes && ncases < BENCH_MAX_CASES; ++i) {
        bench_case *bc = &cases[ncases++];
        int s;
        strcpy(bc->scene, "cornell");
        strcpy(bc->arg, "cornell");
        bc->n_target = cx->o.sizes[i];
        for (s = 0; s < cx->o.nsweep; ++s) bc->sweep |= cx->o.sweep_sizes[s] == bc->n_target;
    }
    if (strcmp(cx->o.scene, "none") != 0 && ncases < BENCH_MAX_CASES) {
        bench_case *bc = &cases[ncases++];
        bench_sfmt(bc->scene, sizeof bc->scene, "%s", cx->o.scene);
        bench_sfmt(bc->arg, sizeof bc->arg, "%s/%s/%s.obj", cx->scenes_dir, cx->o.scene, cx->o.scene);
        bc->n_target = cx->o.scene_patches;
        if (!bench_dir_exists(cx->scenes_dir) || !bench_file_exists(bc->arg)) {
            bc->skip = 1;
            bench_sfmt(bc->reason, sizeof bc->reason, "scene not found: %s (set RAD_SCENES to the scenes folder)", bc->arg);
        }
    }
    for (i = 0; i < cx->o.nsynthetic && ncases < BENCH_MAX_CASES; ++i) {
        bench_case *bc = &cases[ncases++];
        int s;
        strcpy(bc->scene, "synthetic");
        bc->synthetic = 1;
        bc->n = bc->n_target = cx->o.synthetic[i];
        bc->sweep = cx->o.quick || (!cx->o.sweep_set && i == 0);
        for (s = 0; cx->o.sweep_set && s < cx->o.nsweep; ++s) bc->sweep |= cx->o.sweep_sizes[s] == bc->n;
        bench_sfmt(bc->key, sizeof bc->key, "synthetic-%u", bc->n);
    }
    return ncases;
}
