/* cpu.c - the reference CPU backend: y = S x with float S, and the naive k-bounce variant.
 *
 * Accumulation: each row is summed in float over blocks of RAD__CPU_BLOCK entries with 8
 * independent partial sums (vectorisable), and the block sums are added in double. The
 * float rounding error is then bounded by about (BLOCK/8) * eps * sum |S_ij x_j| per block
 * instead of n * eps for a plain running sum, independent of n. */
#include "backend.h"
#include "cpu_kernels.h"
#include "internal.h"

#include <stdio.h>
#include <string.h>

#define RAD__CPU_BLOCK 512

typedef struct rad__cpu {
    rad_hooks hooks;
    uint32_t kind;
    uint32_t n;
    uint32_t bounces;
    /* RAD_MATRIX_BC1 */
    uint32_t n4;
    uint8_t *blocks;
    size_t block_bytes;
    uint32_t tile_size, tile_count; /* block-sparse (tile_row_start != NULL): rad_matrix in rad.h */
    uint32_t *tile_row_start, *tile_col;
    uint32_t *perm;      /* taken from the rad__prepared (matrix.h), as are the outliers */
    float *row_scale;    /* 3n original order, or NULL */
    uint32_t *orow, *ocol; /* outliers by original row, columns permuted */
    float *orgb;
    size_t outlier_count;
    float table[3][256]; /* 8-bit decoded level -> linear value, per channel */
    float *xp[3];        /* permuted, padded input */
    float *yp;           /* permuted output, 3 * n4 interleaved */
    int use_avx2;        /* the SIMD kernels (compiled in and supported by this CPU) */
    const char *simd;    /* their name, or NULL */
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
    for (k = 0; k < 3; ++k) {
        rad__free(&c->hooks, c->xp[k]);
        c->xp[k] = NULL;
    }
    rad__free(&c->hooks, c->yp);
    rad__free(&c->hooks, c->blocks);
    rad__free(&c->hooks, c->perm);
    rad__free(&c->hooks, c->row_scale);
    rad__free(&c->hooks, c->orow);
    rad__free(&c->hooks, c->ocol);
    rad__free(&c->hooks, c->orgb);
    c->orow = c->ocol = NULL;
    c->orgb = NULL;
    rad__free(&c->hooks, c->tile_row_start);
    rad__free(&c->hooks, c->tile_col);
    c->tile_row_start = c->tile_col = NULL;
    c->tile_size = c->tile_count = 0;
    c->block_bytes = 0;
    c->row_scale = NULL;
    c->yp = NULL;
    c->blocks = NULL;
    c->perm = NULL;
    c->outlier_count = 0;
    c->n = 0;
}

/* BC1 upload: keep the blocks as they are (read once, in order, per multiply) and the
 * prepared 256-entry table per channel so no exp() runs per element. */
static rad_result rad__cpu_upload_bc1(rad__cpu *c, const rad_matrix *m, rad__prepared *p)
{
    size_t k;
    if (m->tile_row_start) {
        uint32_t T = p->tiles_side;
        c->tile_row_start = (uint32_t *)rad__calloc(&c->hooks, (size_t)T + 1, sizeof(uint32_t));
        c->tile_col = (uint32_t *)rad__calloc(&c->hooks, m->tile_count ? m->tile_count : 1, sizeof(uint32_t));
        if (!c->tile_row_start || !c->tile_col) {
            rad__cpu_free_all(c);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        memcpy(c->tile_row_start, m->tile_row_start, ((size_t)T + 1) * sizeof(uint32_t));
        if (m->tile_count) memcpy(c->tile_col, m->tile_col, (size_t)m->tile_count * sizeof(uint32_t));
        c->tile_size = m->tile_size;
        c->tile_count = m->tile_count;
    }
    c->block_bytes = m->block_bytes;
    c->blocks = (uint8_t *)rad__alloc(&c->hooks, m->block_bytes);
    c->yp = (float *)rad__calloc(&c->hooks, m->n4, 3 * sizeof(float));
    c->y = (float *)rad__calloc(&c->hooks, m->n, 3 * sizeof(float));
    for (k = 0; k < 3; ++k) c->xp[k] = (float *)rad__calloc(&c->hooks, p->xlen, sizeof(float));
    if (m->row_scale) c->row_scale = (float *)rad__calloc(&c->hooks, m->n, 3 * sizeof(float));
    if (!c->blocks || !c->yp || !c->y || !c->xp[0] || !c->xp[1] || !c->xp[2] || (m->row_scale && !c->row_scale)) {
        rad__cpu_free_all(c);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    if (m->block_bytes) memcpy(c->blocks, m->blocks, m->block_bytes);
    if (m->row_scale) memcpy(c->row_scale, m->row_scale, (size_t)m->n * 3 * sizeof(float));
    c->perm = p->perm;
    c->orow = p->orow;
    c->ocol = p->ocol;
    c->orgb = p->orgb;
    p->perm = p->orow = p->ocol = NULL;
    p->orgb = NULL;
    memcpy(c->table, p->table, sizeof c->table);
    c->outlier_count = p->outlier_count;
    c->n4 = m->n4;
    c->kind = m->kind;
    c->n = m->n;
    return RAD_OK;
}

/* Integer palette of one block, rounded to the nearest level (the Intel/AMD-style decode:
 * tests check it against rad__bc1_palette(RAD_BC1_DECODE_INTEL)). Returns the selectors. */
uint32_t rad__cpu_bc1_palette(const uint8_t *blk, uint8_t pal[4][3])
{
    uint32_t c0 = (uint32_t)blk[0] | ((uint32_t)blk[1] << 8), c1 = (uint32_t)blk[2] | ((uint32_t)blk[3] << 8);
    uint32_t e0[3], e1[3];
    int k;
    e0[0] = ((c0 >> 11) & 31u) << 3 | ((c0 >> 11) & 31u) >> 2;
    e0[1] = ((c0 >> 5) & 63u) << 2 | ((c0 >> 5) & 63u) >> 4;
    e0[2] = (c0 & 31u) << 3 | (c0 & 31u) >> 2;
    e1[0] = ((c1 >> 11) & 31u) << 3 | ((c1 >> 11) & 31u) >> 2;
    e1[1] = ((c1 >> 5) & 63u) << 2 | ((c1 >> 5) & 63u) >> 4;
    e1[2] = (c1 & 31u) << 3 | (c1 & 31u) >> 2;
    for (k = 0; k < 3; ++k) {
        pal[0][k] = (uint8_t)e0[k];
        pal[1][k] = (uint8_t)e1[k];
        if (c0 > c1) {
            pal[2][k] = (uint8_t)((171u * e0[k] + 85u * e1[k] + 128u) >> 8);
            pal[3][k] = (uint8_t)((85u * e0[k] + 171u * e1[k] + 128u) >> 8);
        } else {
            pal[2][k] = (uint8_t)((e0[k] + e1[k] + 1u) >> 1);
            pal[3][k] = 0;
        }
    }
    return (uint32_t)blk[4] | ((uint32_t)blk[5] << 8) | ((uint32_t)blk[6] << 16) | ((uint32_t)blk[7] << 24);
}

static void rad__cpu_bc1_rows(void *vc, size_t begin, size_t end)
{
    rad__cpu *c = (rad__cpu *)vc;
    rad__cpu_bc1_view v;
    size_t by;
    v.n4 = c->n4;
    v.blocks = c->blocks;
    v.table = (const float(*)[256])c->table;
    v.xp[0] = c->xp[0];
    v.xp[1] = c->xp[1];
    v.xp[2] = c->xp[2];
    v.yp = c->yp;
    v.tb = c->tile_size / 4;
    v.tile_row_start = c->tile_row_start;
    v.tile_col = c->tile_col;
    if (c->use_avx2) {
        rad__cpu_bc1_rows_avx2(&v, begin, end);
        return;
    }
    for (by = begin; by < end; ++by) {
        double acc[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        /* float sums over a run of 64 blocks, then double: bounded rounding, fast inner loop; the
         * run carries across the stored tiles of a block-sparse row */
        float fa[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        size_t run = 0, s, runs = rad__cpu_bc1_runs(&v, by);
        int r, k;
        for (s = 0; s < runs; ++s) {
            size_t bx0, len, j;
            const uint8_t *blk = rad__cpu_bc1_run(&v, by, s, &bx0, &len);
            for (j = 0; j < len; ++j, blk += 8) {
                uint8_t pal[4][3];
                float lin[4][3];
                uint32_t sel = rad__cpu_bc1_palette(blk, pal);
                size_t bx = bx0 + j;
                const float *x0 = c->xp[0] + 4 * bx, *x1 = c->xp[1] + 4 * bx, *x2 = c->xp[2] + 4 * bx;
                int q;
                for (q = 0; q < 4; ++q) {
                    lin[q][0] = c->table[0][pal[q][0]];
                    lin[q][1] = c->table[1][pal[q][1]];
                    lin[q][2] = c->table[2][pal[q][2]];
                }
                for (r = 0; r < 4; ++r, sel >>= 8)
                    for (k = 0; k < 4; ++k) {
                        uint32_t e = (sel >> (2 * k)) & 3u;
                        fa[r][0] += lin[e][0] * x0[k];
                        fa[r][1] += lin[e][1] * x1[k];
                        fa[r][2] += lin[e][2] * x2[k];
                    }
                if (++run == 64) {
                    for (r = 0; r < 4; ++r)
                        for (k = 0; k < 3; ++k) {
                            acc[r][k] += fa[r][k];
                            fa[r][k] = 0.0f;
                        }
                    run = 0;
                }
            }
        }
        for (r = 0; r < 4; ++r)
            for (k = 0; k < 3; ++k) {
                acc[r][k] += fa[r][k];
                c->yp[3 * (4 * by + (size_t)r) + (size_t)k] = (float)acc[r][k];
            }
    }
}

static rad_result rad__cpu_create(const rad_device_desc *desc, void **impl)
{
    rad__cpu *c = (rad__cpu *)rad__calloc(&desc->hooks, 1, sizeof *c);
    if (!c) return RAD_ERROR_OUT_OF_MEMORY;
    c->hooks = desc->hooks;
    c->simd = desc->flags & RAD_DEVICE_PORTABLE ? NULL : rad__cpu_simd();
    c->use_avx2 = c->simd != NULL;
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

static rad_result rad__cpu_upload_matrix(void *impl, const rad_matrix *m, rad__prepared *p)
{
    rad__cpu *c = (rad__cpu *)impl;
    size_t nn = (size_t)m->n * m->n, n = m->n; /* rad__matrix_prepare checked the product */
    int k, planes;
    rad__cpu_free_all(c);
    if (m->kind == RAD_MATRIX_BC1) return rad__cpu_upload_bc1(c, m, p);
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
    if (c->kind == RAD_MATRIX_BC1) {
        for (j = 0; j < c->n; ++j) {
            const float *v = x + 3 * (size_t)c->perm[j];
            c->xp[0][j] = v[0];
            c->xp[1][j] = v[1];
            c->xp[2][j] = v[2];
        }
        return RAD_OK;
    }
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
    if (c->kind == RAD_MATRIX_BC1) {
        size_t o, a, row;
        rad__parallel_for(&c->hooks, rad__cpu_bc1_rows, c, c->n4 / 4);
        for (a = 0; a < c->n; ++a) {
            size_t i = c->perm[a];
            float *dst = c->y + 3 * i;
            const float one[3] = {1.0f, 1.0f, 1.0f};
            const float *sc = c->row_scale ? c->row_scale + 3 * i : one;
            dst[0] = c->yp[3 * a] * sc[0];
            dst[1] = c->yp[3 * a + 1] * sc[1];
            dst[2] = c->yp[3 * a + 2] * sc[2];
        }
        /* Outliers: exact entries by original row, x read from the permuted copy. */
        for (row = 0; c->outlier_count && row < c->n; ++row) {
            float *dst = c->y + 3 * row;
            for (o = c->orow[row]; o < c->orow[row + 1]; ++o) {
                const float *rgb = c->orgb + 3 * o;
                size_t src = c->ocol[o];
                dst[0] += rgb[0] * c->xp[0][src];
                dst[1] += rgb[1] * c->xp[1][src];
                dst[2] += rgb[2] * c->xp[2][src];
            }
        }
        return RAD_OK;
    }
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

static void rad__cpu_get_info(void *impl, rad_device_info *info)
{
    const rad__cpu *c = (const rad__cpu *)impl;
    size_t bytes = 0;
    int k;
    if (c->simd) snprintf(info->name, sizeof info->name, "cpu (%s kernels)", c->simd);
    else strcpy(info->name, "cpu (portable C)");
    if (c->kind == RAD_MATRIX_BC1) {
        bytes = c->block_bytes + c->outlier_count * sizeof(rad_outlier);
        if (c->tile_row_start) bytes += 4 * ((size_t)rad__tiles_side(c->n4, c->tile_size) + 1 + c->tile_count);
    }
    else
        for (k = 0; k < 3; ++k)
            if (c->m[k]) bytes += (size_t)c->n * c->n * sizeof(float);
    info->device_bytes = bytes;
}

const rad__backend rad__backend_cpu = {
    RAD_BACKEND_CPU, "cpu", RAD__CAP_ALL_VIEWS | RAD__CAP_HOST, rad__cpu_create, rad__cpu_destroy, rad__cpu_upload_matrix,
    rad__cpu_upload_vector, rad__cpu_multiply, rad__cpu_read_back, rad__cpu_get_info
};
