/* blas.c - the OpenBLAS peer baseline (blas.h): float-blas and naive-blas, each in the fastest
 * of a few BLAS formulations measured on this machine. */
#include "blas.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(RAD_HAVE_BLAS) && RAD_HAVE_BLAS
#include <cblas.h>
#include <time.h>

/* Formulations. float S: the planes are row-major n x n and x is interleaved RGB, so either
 * sgemv reads x and writes y with stride 3, or x is split into planes first (unit stride).
 * naive: one bounce is T = F U with U the n x 3 interleaved vector: one sgemm with 3 columns
 * (F read once, but OpenBLAS packs F for it), or three sgemv (F read three times, no copy).
 * Each with one thread or with the caller's count. */
enum { BLAS_S_STRIDED, BLAS_S_PLANES, BLAS_F_SGEMM, BLAS_F_SGEMV, BLAS_FORMS };
static const char *const blas_form_names[BLAS_FORMS] = {"sgemv x3 (stride 3)", "sgemv x3 (split planes)",
                                                         "sgemm n x 3 per bounce", "sgemv x3 per bounce"};

struct bench_blas {
    rad_matrix m;
    int form, threads;
    float *t, *u, *p, *q; /* 3n each: bounce vectors, split planes */
    char desc[192];
};

/* OpenBLAS's idle worker threads busy-wait for about 0.1 s after each call (its
 * THREAD_TIMEOUT). On a 2-core machine they then hold a core while the next row of the
 * round-robin runs: measured at n = 1024, the project's naive k = 8 took 12-15 ms right after
 * BLAS rows against 7.4 ms without them. So after a call with more than one thread the
 * workers are stopped (blas_thread_shutdown_, what OpenBLAS itself calls before fork; the next
 * threaded call starts them again, a cost that lands in that call, as the project's thread
 * pool, which starts its threads per call, pays it too). A weak reference: a BLAS without it
 * leaves its workers running. */
#if defined(OPENBLAS_VERSION) && (defined(__GNUC__) || defined(__clang__)) && defined(__ELF__)
extern int blas_thread_shutdown_(void) __attribute__((weak));
#define BLAS_CAN_STOP_WORKERS 1
#endif

static void blas_set_threads(int threads)
{
#ifdef OPENBLAS_VERSION
    if (threads > 0 && openblas_get_num_threads() != threads) openblas_set_num_threads(threads);
#else
    (void)threads;
#endif
}

static void blas_stop_workers(int threads)
{
#ifdef BLAS_CAN_STOP_WORKERS
    if (threads > 1 && blas_thread_shutdown_) blas_thread_shutdown_();
#else
    (void)threads;
#endif
}

static double blas_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void blas_s_multiply(bench_blas *b, int form, const float *x, float *y)
{
    const int n = (int)b->m.n;
    int c, i;
    if (form == BLAS_S_STRIDED) {
        for (c = 0; c < 3; ++c)
            cblas_sgemv(CblasRowMajor, CblasNoTrans, n, n, 1.0f, b->m.rgb[c], n, x + c, 3, 0.0f, y + c, 3);
        return;
    }
    for (i = 0; i < n; ++i)
        for (c = 0; c < 3; ++c) b->p[(size_t)c * n + i] = x[3 * (size_t)i + c];
    for (c = 0; c < 3; ++c)
        cblas_sgemv(CblasRowMajor, CblasNoTrans, n, n, 1.0f, b->m.rgb[c], n, b->p + (size_t)c * n, 1, 0.0f,
                    b->q + (size_t)c * n, 1);
    for (i = 0; i < n; ++i)
        for (c = 0; c < 3; ++c) y[3 * (size_t)i + c] = b->q[(size_t)c * n + i];
}

/* y = sum_{i=1..k} (F diag rho)^i x, as the CPU backend's naive path defines it. */
static void blas_f_bounces(bench_blas *b, int form, uint32_t k, const float *x, float *y)
{
    const int n = (int)b->m.n;
    const size_t n3 = (size_t)n * 3;
    const float *t = x;
    size_t i;
    uint32_t r;
    int c;
    memset(y, 0, n3 * sizeof(float));
    for (r = 0; r < k; ++r) {
        for (i = 0; i < n3; ++i) b->u[i] = b->m.rho[i] * t[i];
        if (form == BLAS_F_SGEMM)
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, 3, n, 1.0f, b->m.f, n, b->u, 3, 0.0f, b->t, 3);
        else
            for (c = 0; c < 3; ++c)
                cblas_sgemv(CblasRowMajor, CblasNoTrans, n, n, 1.0f, b->m.f, n, b->u + c, 3, 0.0f, b->t + c, 3);
        for (i = 0; i < n3; ++i) y[i] += b->t[i];
        t = b->t;
    }
}

int bench_blas_built(char *why, size_t size)
{
    if (why && size) why[0] = 0;
    return 1;
}

bench_blas *bench_blas_create(const rad_matrix *m, int threads, const float *x, char *why, size_t size)
{
    bench_blas *b;
    size_t n3;
    int first, last, f, r, tc, nthr, thr[2];
    double t_best[BLAS_FORMS][2];
    float *y;
    if (!m || !x || m->n < 1 || m->n > 46340 ||
        !(m->kind == RAD_MATRIX_RGB_F32 || (m->kind == RAD_MATRIX_FORM_FACTORS_F32 && m->bounces >= 1 && m->f && m->rho))) {
        snprintf(why, size, "BLAS baseline: needs a float RGB S or float F with bounces >= 1");
        return NULL;
    }
    n3 = (size_t)m->n * 3;
    b = (bench_blas *)calloc(1, sizeof *b);
    y = (float *)malloc(n3 * sizeof(float));
    if (b) {
        b->t = (float *)malloc(n3 * sizeof(float));
        b->u = (float *)malloc(n3 * sizeof(float));
        b->p = (float *)malloc(n3 * sizeof(float));
        b->q = (float *)malloc(n3 * sizeof(float));
    }
    if (!b || !y || !b->t || !b->u || !b->p || !b->q) {
        free(y);
        bench_blas_destroy(b);
        snprintf(why, size, "BLAS baseline: out of memory");
        return NULL;
    }
    b->m = *m;
    /* the candidates: each formulation with one thread and with `threads` (as it will run:
     * workers stopped after each threaded call), in turn for 6 rounds, the first a warm-up;
     * each keeps its best time (one bounce for F: the formulations differ per bounce only).
     * Taking turns and the best makes a burst of load unlikely to decide the choice. */
    thr[0] = 1;
    thr[1] = threads;
    nthr = threads > 1 ? 2 : 1;
    first = m->kind == RAD_MATRIX_RGB_F32 ? BLAS_S_STRIDED : BLAS_F_SGEMM;
    last = m->kind == RAD_MATRIX_RGB_F32 ? BLAS_S_PLANES : BLAS_F_SGEMV;
    for (f = first; f <= last; ++f) t_best[f][0] = t_best[f][1] = 1e30;
    for (r = 0; r < 6; ++r)
        for (f = first; f <= last; ++f)
            for (tc = 0; tc < nthr; ++tc) {
                double t0, dt;
                blas_set_threads(thr[tc]);
                t0 = blas_now_s();
                if (m->kind == RAD_MATRIX_RGB_F32) blas_s_multiply(b, f, x, y);
                else blas_f_bounces(b, f, 1, x, y);
                dt = blas_now_s() - t0;
                blas_stop_workers(thr[tc]);
                if (r > 0 && dt < t_best[f][tc]) t_best[f][tc] = dt;
            }
    b->form = first;
    b->threads = 1;
    for (f = first; f <= last; ++f)
        for (tc = 0; tc < nthr; ++tc)
            if (t_best[f][tc] < t_best[b->form][b->threads == 1 ? 0 : 1]) {
                b->form = f;
                b->threads = thr[tc];
            }
    free(y);
#ifdef OPENBLAS_VERSION
    {
        /* OPENBLAS_VERSION is " OpenBLAS 0.3.21 ": trimmed */
        char ver[32];
        const char *v = OPENBLAS_VERSION;
        size_t k;
        while (*v == ' ') v++;
        snprintf(ver, sizeof ver, "%s", v);
        for (k = strlen(ver); k > 0 && ver[k - 1] == ' '; --k) ver[k - 1] = 0;
        snprintf(b->desc, sizeof b->desc, "%s (%s), %d thread%s, %s", ver, openblas_get_corename(), b->threads,
                 b->threads == 1 ? "" : "s", blas_form_names[b->form]);
    }
#else
    snprintf(b->desc, sizeof b->desc, "CBLAS, %s", blas_form_names[b->form]);
#endif
    if (why && size) why[0] = 0;
    return b;
}

const char *bench_blas_desc(const bench_blas *b)
{
    return b ? b->desc : "";
}

void bench_blas_relight(bench_blas *b, const float *x, float *y)
{
    blas_set_threads(b->threads);
    if (b->m.kind == RAD_MATRIX_RGB_F32) blas_s_multiply(b, b->form, x, y);
    else blas_f_bounces(b, b->form, b->m.bounces, x, y);
    blas_stop_workers(b->threads);
}

void bench_blas_destroy(bench_blas *b)
{
    if (!b) return;
    free(b->t);
    free(b->u);
    free(b->p);
    free(b->q);
    free(b);
}

static int blas_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

double bench_blas_stream_gbs(const float *a, size_t rows, size_t cols, const float *v, int threads, int reps,
                             double *median)
{
    double t[16], bytes = (double)rows * (double)cols * 4.0;
    float *y = (float *)malloc((rows ? rows : 1) * sizeof(float));
    int r;
#ifdef OPENBLAS_VERSION
    int before = openblas_get_num_threads();
    if (threads > 0) openblas_set_num_threads(threads);
#else
    (void)threads;
#endif
    if (reps > 16) reps = 16;
    if (reps < 1) reps = 1;
    *median = NAN;
    if (!y || rows > 2147483647u || cols > 2147483647u) {
        free(y);
        return NAN;
    }
    for (r = 0; r < reps; ++r) {
        double t0 = blas_now_s();
        cblas_sgemv(CblasRowMajor, CblasNoTrans, (int)rows, (int)cols, 1.0f, a, (int)cols, v, 1, 0.0f, y, 1);
        t[r] = blas_now_s() - t0;
    }
    blas_stop_workers(threads);
#ifdef OPENBLAS_VERSION
    openblas_set_num_threads(before);
#endif
    free(y);
    qsort(t, (size_t)reps, sizeof(double), blas_cmp_double);
    *median = bytes / t[reps / 2] / 1e9;
    return bytes / t[0] / 1e9;
}

#else /* no BLAS in this build */

struct bench_blas {
    int unused;
};

static const char blas_absent[] = "this build has no BLAS (HAVE_BLAS=0, or OpenBLAS not found)";

int bench_blas_built(char *why, size_t size)
{
    if (why && size) snprintf(why, size, "%s", blas_absent);
    return 0;
}

bench_blas *bench_blas_create(const rad_matrix *m, int threads, const float *x, char *why, size_t size)
{
    (void)m;
    (void)threads;
    (void)x;
    if (why && size) snprintf(why, size, "%s", blas_absent);
    return NULL;
}

const char *bench_blas_desc(const bench_blas *b)
{
    (void)b;
    return "";
}

void bench_blas_relight(bench_blas *b, const float *x, float *y)
{
    (void)b;
    (void)x;
    (void)y;
}

void bench_blas_destroy(bench_blas *b)
{
    (void)b;
}

double bench_blas_stream_gbs(const float *a, size_t rows, size_t cols, const float *v, int threads, int reps,
                             double *median)
{
    (void)a;
    (void)rows;
    (void)cols;
    (void)v;
    (void)threads;
    (void)reps;
    *median = NAN;
    return NAN;
}

#endif
