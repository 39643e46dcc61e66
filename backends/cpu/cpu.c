/* cpu.c - the reference CPU backend: y = S x with float S, and the naive k-bounce variant.
 *
 * Accumulation: each row is summed in float over blocks of RAD__CPU_BLOCK entries with 8
 * independent partial sums (vectorisable), and the block sums are added in double. The
 * float rounding error is then bounded by about (BLOCK/8) * eps * sum |S_ij x_j| per block
 * instead of n * eps for a plain running sum, independent of n. */
#include "backend.h"
#include "internal.h"

#include <string.h>

#define RAD__CPU_BLOCK 512

typedef struct rad__cpu {
    rad_hooks hooks;
    uint32_t kind;
    uint32_t n;
    uint32_t bounces;
    float *m[3];      /* RGB planes, or m[0] = F */
    float *rho;       /* 3n (naive) */
    float *x[3];      /* planar input */
    float *y;         /* interleaved output, 3n */
    float *t[3];      /* naive scratch: current bounce */
    float *u[3];      /* naive scratch: rho o current bounce */
} rad__cpu;

static double rad__cpu_dot(const float *a, const float *x, uint32_t n)
{
    double total = 0.0;
    uint32_t j0;
    for (j0 = 0; j0 < n; j0 += RAD__CPU_BLOCK) {
        uint32_t j1 = j0 + RAD__CPU_BLOCK < n ? j0 + RAD__CPU_BLOCK : n, j = j0;
        float s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        for (; j + 8 <= j1; j += 8) {
            s[0] += a[j] * x[j];
            s[1] += a[j + 1] * x[j + 1];
            s[2] += a[j + 2] * x[j + 2];
            s[3] += a[j + 3] * x[j + 3];
            s[4] += a[j + 4] * x[j + 4];
            s[5] += a[j + 5] * x[j + 5];
            s[6] += a[j + 6] * x[j + 6];
            s[7] += a[j + 7] * x[j + 7];
        }
        for (; j < j1; ++j) s[0] += a[j] * x[j];
        total += (double)((s[0] + s[1]) + (s[2] + s[3])) + (double)((s[4] + s[5]) + (s[6] + s[7]));
    }
    return total;
}

static void rad__cpu_free_all(rad__cpu *c)
{
    int k;
    for (k = 0; k < 3; ++k) {
        rad__free(&c->hooks, c->m[k]);
        rad__free(&c->hooks, c->x[k]);
        rad__free(&c->hooks, c->t[k]);
        rad__free(&c->hooks, c->u[k]);
        c->m[k] = c->x[k] = c->t[k] = c->u[k] = NULL;
    }
    rad__free(&c->hooks, c->rho);
    rad__free(&c->hooks, c->y);
    c->rho = c->y = NULL;
    c->n = 0;
}

static rad_result rad__cpu_create(const rad_device_desc *desc, void **impl)
{
    rad__cpu *c = (rad__cpu *)rad__calloc(&desc->hooks, 1, sizeof *c);
    if (!c) return RAD_ERROR_OUT_OF_MEMORY;
    c->hooks = desc->hooks;
    *impl = c;
    return RAD_OK;
}

static void rad__cpu_destroy(void *impl)
{
    rad__cpu *c = (rad__cpu *)impl;
    rad_hooks hooks;
    if (!c) return;
    hooks = c->hooks;
    rad__cpu_free_all(c);
    rad__free(&hooks, c);
}

static rad_result rad__cpu_upload_matrix(void *impl, const rad_matrix *m)
{
    rad__cpu *c = (rad__cpu *)impl;
    size_t nn, n = m->n;
    int k, planes;
    rad__cpu_free_all(c);
    if (m->kind != RAD_MATRIX_RGB_F32 && m->kind != RAD_MATRIX_FORM_FACTORS_F32)
        return RAD_ERROR_UNAVAILABLE;
    if (m->kind == RAD_MATRIX_RGB_F32 && (!m->rgb[0] || !m->rgb[1] || !m->rgb[2]))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (m->kind == RAD_MATRIX_FORM_FACTORS_F32 && (!m->f || !m->rho || m->bounces == 0))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__mul_size(n, n, &nn)) return RAD_ERROR_LIMIT;
    planes = m->kind == RAD_MATRIX_RGB_F32 ? 3 : 1;
    for (k = 0; k < planes; ++k) {
        c->m[k] = (float *)rad__calloc(&c->hooks, nn, sizeof(float));
        if (!c->m[k]) goto oom;
        memcpy(c->m[k], m->kind == RAD_MATRIX_RGB_F32 ? m->rgb[k] : m->f, nn * sizeof(float));
    }
    for (k = 0; k < 3; ++k) {
        c->x[k] = (float *)rad__calloc(&c->hooks, n, sizeof(float));
        if (!c->x[k]) goto oom;
        if (planes == 1) {
            c->t[k] = (float *)rad__calloc(&c->hooks, n, sizeof(float));
            c->u[k] = (float *)rad__calloc(&c->hooks, n, sizeof(float));
            if (!c->t[k] || !c->u[k]) goto oom;
        }
    }
    c->y = (float *)rad__calloc(&c->hooks, n, 3 * sizeof(float));
    if (!c->y) goto oom;
    if (planes == 1) {
        c->rho = (float *)rad__calloc(&c->hooks, n, 3 * sizeof(float));
        if (!c->rho) goto oom;
        memcpy(c->rho, m->rho, n * 3 * sizeof(float));
        c->bounces = m->bounces;
    }
    c->kind = m->kind;
    c->n = m->n;
    return RAD_OK;
oom:
    rad__cpu_free_all(c);
    return RAD_ERROR_OUT_OF_MEMORY;
}

static rad_result rad__cpu_upload_vector(void *impl, const float *x)
{
    rad__cpu *c = (rad__cpu *)impl;
    uint32_t j;
    for (j = 0; j < c->n; ++j) {
        c->x[0][j] = x[3 * (size_t)j];
        c->x[1][j] = x[3 * (size_t)j + 1];
        c->x[2][j] = x[3 * (size_t)j + 2];
    }
    return RAD_OK;
}

typedef struct rad__cpu_job {
    rad__cpu *c;
    float *const *m;     /* planes (or F thrice) */
    float *const *x;     /* planar inputs */
    float *out[3];       /* planar outputs (naive) or NULL */
    int interleaved;     /* write c->y */
} rad__cpu_job;

static void rad__cpu_rows(void *vjob, size_t begin, size_t end)
{
    const rad__cpu_job *job = (const rad__cpu_job *)vjob;
    uint32_t n = job->c->n;
    size_t i;
    int k;
    for (i = begin; i < end; ++i)
        for (k = 0; k < 3; ++k) {
            double v = rad__cpu_dot(job->m[k] + i * n, job->x[k], n);
            if (job->interleaved) job->c->y[3 * i + k] = (float)v;
            else job->out[k][i] = (float)v;
        }
}

static rad_result rad__cpu_multiply(void *impl)
{
    rad__cpu *c = (rad__cpu *)impl;
    rad__cpu_job job;
    memset(&job, 0, sizeof job);
    job.c = c;
    if (c->kind == RAD_MATRIX_RGB_F32) {
        job.m = c->m;
        job.x = c->x;
        job.interleaved = 1;
        rad__parallel_for(&c->hooks, rad__cpu_rows, &job, c->n);
    } else {
        /* Naive radiosity: k products t_{i+1} = F (rho o t_i), y = sum of the t_i. */
        float *fm[3];
        uint32_t b, j;
        int k;
        fm[0] = fm[1] = fm[2] = c->m[0];
        memset(c->y, 0, (size_t)c->n * 3 * sizeof(float));
        for (k = 0; k < 3; ++k) memcpy(c->t[k], c->x[k], (size_t)c->n * sizeof(float));
        for (b = 0; b < c->bounces; ++b) {
            for (k = 0; k < 3; ++k)
                for (j = 0; j < c->n; ++j) c->u[k][j] = c->rho[3 * (size_t)j + k] * c->t[k][j];
            job.m = fm;
            job.x = c->u;
            job.out[0] = c->t[0];
            job.out[1] = c->t[1];
            job.out[2] = c->t[2];
            job.interleaved = 0;
            rad__parallel_for(&c->hooks, rad__cpu_rows, &job, c->n);
            for (k = 0; k < 3; ++k)
                for (j = 0; j < c->n; ++j) c->y[3 * (size_t)j + k] += c->t[k][j];
        }
    }
    return RAD_OK;
}

static rad_result rad__cpu_read_back(void *impl, float *y)
{
    rad__cpu *c = (rad__cpu *)impl;
    memcpy(y, c->y, (size_t)c->n * 3 * sizeof(float));
    return RAD_OK;
}

const rad__backend rad__backend_cpu = {
    RAD_BACKEND_CPU, "cpu", rad__cpu_create, rad__cpu_destroy, rad__cpu_upload_matrix,
    rad__cpu_upload_vector, rad__cpu_multiply, rad__cpu_read_back
};
