/* test_threads.c - concurrency (robustness issue, item 7). rad.h documents that rad_scene and
 * rad_bake are immutable after creation and may be read from any number of threads at once,
 * and that independent rad_device objects may run concurrently. Here several plain pthreads
 * use one bake at the same time:
 *   - each thread its own CPU device (float S, and the naive F variant), relighting in a loop;
 *   - rad_bake_direct, rad_bake_gather and rad_scene_direct_at on the shared bake;
 *   - everything at once;
 * and every result must be bit-identical to the same call made single-threaded. The bake is
 * used twice: with the pthread parallel_for hook (calls nest their own workers) and loaded
 * again from memory with no hook (the calls run truly side by side in the library). */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

#include "common.h"

#include <pthread.h>
#include <stdint.h>

enum { NT = 4, NPTS = 3000 };

static rad_hooks g_par;    /* with the pthread parallel_for */
static rad_hooks g_serial; /* none */
static int g_threads;

/* ------------------------------------------------------------ a start gate */
typedef struct gate {
    pthread_mutex_t m;
    pthread_cond_t c;
    int open;
} gate;
static void gate_wait(gate *g)
{
    pthread_mutex_lock(&g->m);
    while (!g->open) pthread_cond_wait(&g->c, &g->m);
    pthread_mutex_unlock(&g->m);
}
static void gate_open(gate *g)
{
    pthread_mutex_lock(&g->m);
    g->open = 1;
    pthread_cond_broadcast(&g->c);
    pthread_mutex_unlock(&g->m);
}

/* ------------------------------------------------------------ per-thread inputs and references */
typedef struct fixture {
    const rad_bake *bake;
    uint32_t n;
    rad_light lights[NT][2];
    rad_direct_desc dd[NT];
    float *direct[NT];     /* reference direct per thread's lights (single-threaded) */
    float *indirect[NT];   /* reference S * direct[t] (CPU device, float S) */
    float *naive[NT];      /* reference naive 8-bounce F result */
    float *gather[NT];     /* reference gather of direct[t] + indirect[t] at pts */
    float *direct_at[NT];  /* reference rad_scene_direct_at at pts */
    float *pts, *nrm;      /* NPTS surface points with normals */
} fixture;

static void fixture_free(fixture *f)
{
    int t;
    for (t = 0; t < NT; ++t) {
        free(f->direct[t]);
        free(f->indirect[t]);
        free(f->naive[t]);
        free(f->gather[t]);
        free(f->direct_at[t]);
    }
    free(f->pts);
    free(f->nrm);
    memset(f, 0, sizeof *f);
}

/* Relight on a fresh device of the given matrix kind (naive: F with 8 bounces). */
static rad_result relight_kind(const rad_bake *b, uint32_t kind, const rad_hooks *hooks, const float *x, float *y,
                               int reps, const float *expect, int *mismatches)
{
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix m;
    rad_result r;
    uint32_t n;
    int i;
    memset(&dv, 0, sizeof dv);
    dv.backend = RAD_BACKEND_CPU;
    dv.hooks = *hooks;
    r = rad_bake_get_matrix(b, kind, &m);
    n = m.n;
    if (!r && kind == RAD_MATRIX_FORM_FACTORS_F32) m.bounces = 8;
    if (!r) r = rad_device_create(&dv, &dev);
    if (!r) r = rad_device_upload_matrix(dev, &m);
    for (i = 0; i < reps && !r; ++i) {
        r = rad_device_relight(dev, x, (size_t)3 * n, y, (size_t)3 * n);
        if (!r && expect && memcmp(y, expect, (size_t)3 * n * sizeof(float))) (*mismatches)++;
    }
    rad_device_destroy(dev);
    return r;
}

static rad_result gather_total(const rad_bake *b, const fixture *f, int t, float *tmp, float *out)
{
    size_t i;
    for (i = 0; i < (size_t)3 * f->n; ++i) tmp[i] = f->direct[t][i] + f->indirect[t][i];
    return rad_bake_gather(b, NPTS, f->pts, f->nrm, tmp, out);
}

static int fixture_init(fixture *f, const rad_bake *b)
{
    const rad_scene *s = rad_bake_scene(b);
    rad_bake_info info;
    rad_scene_info si;
    float *tmp;
    uint32_t i;
    int t, k, dummy = 0;
    memset(f, 0, sizeof *f);
    rad_bake_get_info(b, &info);
    rad_scene_get_info(s, &si);
    f->bake = b;
    f->n = info.patch_count;
    f->pts = (float *)calloc((size_t)3 * NPTS, sizeof(float));
    f->nrm = (float *)calloc((size_t)3 * NPTS, sizeof(float));
    tmp = (float *)calloc((size_t)3 * f->n, sizeof(float));
    if (!f->pts || !f->nrm || !tmp) return 0;
    /* random points on random triangles, with their normals */
    for (i = 0; i < NPTS; ++i) {
        float v[9], nn[3];
        double a = num_rng_unit(), c = num_rng_unit();
        uint32_t tri = (uint32_t)(num_rng_u64() % si.triangle_count);
        if (a + c > 1.0) {
            a = 1.0 - a;
            c = 1.0 - c;
        }
        rad_scene_get_triangle(s, tri, v, nn, NULL);
        for (k = 0; k < 3; ++k) {
            f->pts[3 * i + k] = (float)((1.0 - a - c) * v[k] + a * v[3 + k] + c * v[6 + k]);
            f->nrm[3 * i + k] = nn[k];
        }
    }
    for (t = 0; t < NT; ++t) {
        /* thread t: a point light somewhere in the box, t of them also a spot, emitters on/off */
        rad_light *L = f->lights[t];
        memset(L, 0, 2 * sizeof *L);
        L[0].type = RAD_LIGHT_POINT;
        L[0].position[0] = 100.0f + 90.0f * (float)t;
        L[0].position[1] = 300.0f + 40.0f * (float)t;
        L[0].position[2] = 200.0f + 30.0f * (float)t;
        L[0].intensity[0] = 1e4f * (float)(t + 1);
        L[0].intensity[1] = 2e4f;
        L[0].intensity[2] = 3e4f / (float)(t + 1);
        L[1].type = RAD_LIGHT_SPOT;
        L[1].position[0] = 278.0f;
        L[1].position[1] = 540.0f;
        L[1].position[2] = 279.0f;
        L[1].direction[0] = 0.1f * (float)t;
        L[1].direction[1] = -1.0f;
        L[1].intensity[0] = L[1].intensity[1] = L[1].intensity[2] = 5e4f;
        L[1].inner_angle_deg = 20.0f;
        L[1].outer_angle_deg = 35.0f;
        memset(&f->dd[t], 0, sizeof f->dd[t]);
        f->dd[t].lights = L;
        f->dd[t].light_count = (size_t)1 + (size_t)(t % 2);
        f->dd[t].skip_emitters = t == 3;
        f->dd[t].emitter_samples = 8;
        f->direct[t] = (float *)calloc((size_t)3 * f->n, sizeof(float));
        f->indirect[t] = (float *)calloc((size_t)3 * f->n, sizeof(float));
        f->naive[t] = (float *)calloc((size_t)3 * f->n, sizeof(float));
        f->gather[t] = (float *)calloc((size_t)3 * NPTS, sizeof(float));
        f->direct_at[t] = (float *)calloc((size_t)3 * NPTS, sizeof(float));
        if (!f->direct[t] || !f->indirect[t] || !f->naive[t] || !f->gather[t] || !f->direct_at[t]) break;
        if (rad_bake_direct(b, &f->dd[t], f->direct[t]) ||
            relight_kind(b, RAD_MATRIX_RGB_F32, &g_serial, f->direct[t], f->indirect[t], 1, NULL, &dummy) ||
            relight_kind(b, RAD_MATRIX_FORM_FACTORS_F32, &g_serial, f->direct[t], f->naive[t], 1, NULL, &dummy) ||
            gather_total(b, f, t, tmp, f->gather[t]) ||
            rad_scene_direct_at(s, &f->dd[t], NPTS, f->pts, f->nrm, 7u + (uint32_t)t, f->direct_at[t]))
            break;
    }
    free(tmp);
    return t == NT;
}

/* ------------------------------------------------------------ workers */
enum { JOB_DEVICE = 1, JOB_DIRECT = 2, JOB_GATHER = 4 };
typedef struct worker {
    pthread_t tid;
    const fixture *f;
    const rad_bake *bake; /* the bake to read (the fixture's, or a reloaded copy) */
    const rad_hooks *dev_hooks;
    gate *start;
    int t, jobs, reps;
    int mismatches, failures;
    int calls;
} worker;

static void *worker_main(void *arg)
{
    worker *w = (worker *)arg;
    const fixture *f = w->f;
    uint32_t n = f->n;
    float *d = (float *)calloc((size_t)3 * n, sizeof(float));
    float *y = (float *)calloc((size_t)3 * n, sizeof(float));
    float *g = (float *)calloc((size_t)3 * NPTS, sizeof(float));
    float *tmp = (float *)calloc((size_t)3 * n, sizeof(float));
    int i;
    gate_wait(w->start);
    if (!d || !y || !g || !tmp) {
        w->failures++;
        goto out;
    }
    for (i = 0; i < w->reps; ++i) {
        if (w->jobs & JOB_DEVICE) {
            /* own device: float S (even threads) or naive F (odd threads), several relights */
            uint32_t kind = (w->t % 2) ? RAD_MATRIX_FORM_FACTORS_F32 : RAD_MATRIX_RGB_F32;
            const float *expect = (w->t % 2) ? f->naive[w->t] : f->indirect[w->t];
            if (relight_kind(w->bake, kind, w->dev_hooks, f->direct[w->t], y, 8, expect, &w->mismatches)) w->failures++;
            w->calls += 8;
        }
        if (w->jobs & JOB_DIRECT) {
            if (rad_bake_direct(w->bake, &f->dd[w->t], d)) w->failures++;
            else if (memcmp(d, f->direct[w->t], (size_t)3 * n * sizeof(float))) w->mismatches++;
            if (rad_scene_direct_at(rad_bake_scene(w->bake), &f->dd[w->t], NPTS, f->pts, f->nrm, 7u + (uint32_t)w->t, g))
                w->failures++;
            else if (memcmp(g, f->direct_at[w->t], (size_t)3 * NPTS * sizeof(float))) w->mismatches++;
            w->calls += 2;
        }
        if (w->jobs & JOB_GATHER) {
            if (gather_total(w->bake, f, w->t, tmp, g)) w->failures++;
            else if (memcmp(g, f->gather[w->t], (size_t)3 * NPTS * sizeof(float))) w->mismatches++;
            w->calls++;
        }
    }
out:
    free(d);
    free(y);
    free(g);
    free(tmp);
    return NULL;
}

/* Runs NT workers with the given jobs at once; returns total mismatches (failures in *fail). */
static int run_workers(const fixture *f, const rad_bake *bake, const rad_hooks *dev_hooks, const int jobs[NT], int reps,
                       int *fail, int *calls, double *secs)
{
    worker w[NT];
    gate g;
    int t, started = 0, mm = 0;
    double t0;
    memset(w, 0, sizeof w);
    pthread_mutex_init(&g.m, NULL);
    pthread_cond_init(&g.c, NULL);
    g.open = 0;
    *fail = 0;
    *calls = 0;
    for (t = 0; t < NT; ++t) {
        w[t].f = f;
        w[t].bake = bake;
        w[t].dev_hooks = dev_hooks;
        w[t].start = &g;
        w[t].t = t;
        w[t].jobs = jobs[t];
        w[t].reps = reps;
        if (pthread_create(&w[t].tid, NULL, worker_main, &w[t]) == 0) started |= 1 << t;
        else (*fail)++;
    }
    t0 = rad_test_now();
    gate_open(&g);
    for (t = 0; t < NT; ++t)
        if (started & (1 << t)) {
            pthread_join(w[t].tid, NULL);
            mm += w[t].mismatches;
            *fail += w[t].failures;
            *calls += w[t].calls;
        }
    *secs = rad_test_now() - t0;
    pthread_cond_destroy(&g.c);
    pthread_mutex_destroy(&g.m);
    return mm;
}

int main(void)
{
    rad_cli_scene cs;
    char err[256];
    rad_bake *bake = NULL, *serial = NULL;
    rad_bake_desc bd;
    fixture f;
    rad_result r;
    int ok = 0, t;
    double t_start = rad_test_now();
    memset(&g_par, 0, sizeof g_par);
    memset(&g_serial, 0, sizeof g_serial);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_par, &g_threads);
    memset(&cs, 0, sizeof cs);
    memset(&f, 0, sizeof f);

    TEST_BEGIN("threads: Cornell bake (shared by all threads) and single-threaded references");
    r = rad_cli_scene_load("cornell", &g_par, &cs, err, sizeof err);
    CHECK(r == RAD_OK, "cornell: %s", err);
    if (!r) {
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 400;
        bd.keep_form_factors = 1;
        bd.hooks = g_par;
        r = rad_bake_create(&bd, &bake);
        CHECK(r == RAD_OK, "bake: %s", rad_result_string(r));
    }
    if (bake) {
        /* the same bake without a parallel_for hook, through the in-memory .radb */
        size_t size = 0;
        void *mem;
        rad_bake_save_memory(bake, NULL, 0, &size);
        mem = malloc(size);
        r = mem ? rad_bake_save_memory(bake, mem, size, &size) : RAD_ERROR_OUT_OF_MEMORY;
        if (!r) r = rad_bake_load_memory(mem, size, &g_serial, &serial);
        CHECK(r == RAD_OK, "reload: %s", rad_result_string(r));
        free(mem);
        ok = fixture_init(&f, serial ? serial : bake);
        CHECK(ok, "references");
        printf("  %u patches, %d points, %d threads of work, %d cores\n", f.n, NPTS, NT, g_threads);
    }
    TEST_END();
    if (!ok || !serial) goto done;

    TEST_BEGIN("threads: results with the parallel_for hook equal the serial ones bit for bit");
    {
        /* a partitioned loop must not change a single bit (each row/point is independent) */
        float *d = (float *)calloc((size_t)3 * f.n, sizeof(float)), *y = (float *)calloc((size_t)3 * f.n, sizeof(float));
        int mm = 0;
        for (t = 0; t < NT && d && y; ++t) {
            CHECK_RESULT(rad_bake_direct(bake, &f.dd[t], d), RAD_OK);
            CHECK(!memcmp(d, f.direct[t], (size_t)3 * f.n * sizeof(float)), "direct %d differs", t);
            CHECK_RESULT(relight_kind(bake, RAD_MATRIX_RGB_F32, &g_par, f.direct[t], y, 1, f.indirect[t], &mm), RAD_OK);
            CHECK_RESULT(relight_kind(bake, RAD_MATRIX_FORM_FACTORS_F32, &g_par, f.direct[t], y, 1, f.naive[t], &mm),
                         RAD_OK);
        }
        CHECK(mm == 0, "%d relights differ", mm);
        free(d);
        free(y);
    }
    TEST_END();

    {
        static const int dev_jobs[NT] = {JOB_DEVICE, JOB_DEVICE, JOB_DEVICE, JOB_DEVICE};
        static const int dg_jobs[NT] = {JOB_DIRECT | JOB_GATHER, JOB_DIRECT | JOB_GATHER, JOB_DIRECT | JOB_GATHER,
                                        JOB_DIRECT | JOB_GATHER};
        static const int mix_jobs[NT] = {JOB_DEVICE | JOB_GATHER, JOB_DIRECT, JOB_DEVICE | JOB_DIRECT | JOB_GATHER,
                                         JOB_GATHER | JOB_DIRECT};
        struct {
            const char *name;
            const int *jobs;
            int reps;
        } phases[3] = {{"own devices relighting (float S and naive F), same bake read at once", dev_jobs, 12},
                       {"rad_bake_direct + rad_scene_direct_at + rad_bake_gather on one bake at once", dg_jobs, 6},
                       {"devices, direct and gather all at once", mix_jobs, 6}};
        int p, v;
        for (p = 0; p < 3; ++p)
            for (v = 0; v < 2; ++v) {
                /* v = 0: the bake without hooks (calls overlap inside the library);
                 * v = 1: the bake with the pthread parallel_for (workers of several calls nest) */
                char name[200];
                int fail, calls, mm;
                double secs;
                snprintf(name, sizeof name, "threads: %d pthreads, %s (%s): bit-identical to single-threaded", NT,
                         phases[p].name, v ? "bake and devices with the parallel_for hook" : "no parallel_for hook");
                TEST_BEGIN(name);
                mm = run_workers(&f, v ? bake : serial, v ? &g_par : &g_serial, phases[p].jobs, phases[p].reps, &fail,
                                 &calls, &secs);
                printf("  %d calls in %.2f s: %d results differ, %d calls failed\n", calls, secs, mm, fail);
                CHECK(mm == 0, "%d results differ from the single-threaded run", mm);
                CHECK(fail == 0, "%d calls failed", fail);
                CHECK(calls > 0, "nothing ran");
                TEST_END();
            }
    }
done:
    fixture_free(&f);
    rad_bake_destroy(serial);
    rad_bake_destroy(bake);
    rad_cli_scene_free(&cs);
    printf("  test_threads: %.1f s\n", rad_test_now() - t_start);
    return TEST_EXIT();
}
