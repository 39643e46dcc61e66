/* refs.c - the references every row is measured against: k-bounce sums of F in double, and
 * the exact infinite-bounce solve (cached per bake and light). */
#include "bench_int.h"
#include "threads.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void bench_refs_free(bench_refs *r)
{
    int k;
    free(r->direct);
    free(r->exact);
    if (r->exact_naive != r->exact) free(r->exact_naive);
    free(r->sref);
    for (k = 0; k < BENCH_MAX_LIST; ++k) free(r->kref[k]);
    memset(r, 0, sizeof *r);
}

typedef struct bounce_job {
    const float *F;
    const double *u;
    double *t;
    uint32_t n;
} bounce_job;

static void bounce_task(void *vctx, size_t begin, size_t end)
{
    const bounce_job *j = (const bounce_job *)vctx;
    size_t i, jj;
    for (i = begin; i < end; ++i) {
        const float *row = j->F + i * j->n;
        double s0 = 0, s1 = 0, s2 = 0;
        for (jj = 0; jj < j->n; ++jj) {
            double f = row[jj];
            s0 += f * j->u[3 * jj];
            s1 += f * j->u[3 * jj + 1];
            s2 += f * j->u[3 * jj + 2];
        }
        j->t[3 * i] = s0;
        j->t[3 * i + 1] = s1;
        j->t[3 * i + 2] = s2;
    }
}

/* k-bounce references for every k in ks (ascending or not) in one pass up to max k:
 * t_1 = F (rho o x), t_{i+1} = F (rho o t_i), y_k = sum_{i<=k} t_i, all in double. */
int bench_bounce_refs(bench_ctx *cx, const rad_matrix *fm, const float *x, const uint32_t *ks, int nk, double **out)
{
    uint32_t n = fm->n, kmax = 0, b, i;
    double *t = (double *)calloc((size_t)n * 3, sizeof(double)), *u = (double *)calloc((size_t)n * 3, sizeof(double));
    double *y = (double *)calloc((size_t)n * 3, sizeof(double));
    bounce_job j;
    int q;
    if (!t || !u || !y) {
        free(t);
        free(u);
        free(y);
        return -1;
    }
    for (q = 0; q < nk; ++q) {
        if (ks[q] > kmax) kmax = ks[q];
        out[q] = (double *)calloc((size_t)n * 3, sizeof(double));
        if (!out[q]) kmax = 0;
    }
    for (i = 0; i < 3 * n; ++i) t[i] = x[i];
    j.F = fm->f;
    j.u = u;
    j.t = t;
    j.n = n;
    for (b = 1; b <= kmax; ++b) {
        for (i = 0; i < 3 * n; ++i) u[i] = (double)fm->rho[i] * t[i];
        rad_threads_parallel_for(bounce_task, &j, n, &cx->threads);
        for (i = 0; i < 3 * n; ++i) y[i] += t[i];
        for (q = 0; q < nk; ++q)
            if (ks[q] == b && out[q]) memcpy(out[q], y, (size_t)n * 3 * sizeof(double));
    }
    free(t);
    free(u);
    free(y);
    return kmax ? 0 : -1;
}

typedef struct bench_exact_header {
    char magic[8];
    uint32_t version, n;
    double sum, sum2; /* of the direct light it was solved for */
} bench_exact_header;

static void direct_sums(const float *d, uint32_t n, double *s, double *s2)
{
    uint32_t i;
    *s = *s2 = 0.0;
    for (i = 0; i < 3 * n; ++i) {
        *s += d[i];
        *s2 += (double)d[i] * d[i] * (double)(i % 7 + 1);
    }
}

/* Exact infinite-bounce solution (O(n^3) LU in double), cached per bake and light. */
int bench_exact_solution(bench_ctx *cx, const bench_case *bc, const rad_bake *bake, const float *direct, double *out)
{
    char path[BENCH_PATH + 16];
    bench_exact_header h;
    FILE *f;
    double s, s2, t0;
    rad_result r;
    bench_sfmt(path, sizeof path, "%s.exact", bc->radb);
    direct_sums(direct, bc->n, &s, &s2);
    f = fopen(path, "rb");
    if (f) {
        int ok = bench_read_exact(f, &h, sizeof h) && memcmp(h.magic, "RADBEXA\0", 8) == 0 && h.version == BENCH_CACHE_VERSION &&
                 h.n == bc->n && h.sum == s && h.sum2 == s2 && bench_read_exact(f, out, (size_t)bc->n * 3 * sizeof(double));
        fclose(f);
        if (ok) return 0;
    }
    bench_note(cx->o.quiet, "%s n=%u: exact solve in double (LU)", bc->scene, bc->n);
    t0 = bench_now_s();
    r = rad_bake_solve_exact(bake, direct, out);
    if (r) return bench_fail("exact solve: %s", rad_result_string(r));
    bench_note(cx->o.quiet, "%s n=%u: exact solve %.1f s", bc->scene, bc->n, bench_now_s() - t0);
    memset(&h, 0, sizeof h);
    memcpy(h.magic, "RADBEXA\0", 8);
    h.version = BENCH_CACHE_VERSION;
    h.n = bc->n;
    h.sum = s;
    h.sum2 = s2;
    {
        const void *parts[2];
        size_t sizes[2];
        parts[0] = &h, sizes[0] = sizeof h;
        parts[1] = out, sizes[1] = (size_t)bc->n * 3 * sizeof(double);
        bench_write_file_atomic(path, parts, sizes, 2); /* a failed cache write only costs time */
    }
    return 0;
}
