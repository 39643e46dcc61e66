/* cpu.c - the reference CPU backend: y = S x with float S, and the naive k-bounce variant.
 *
 * Accumulation (float S and naive, cpu_kernels.h): each row is summed in float over blocks of
 * columns in several independent lanes, at most RAD__CPU_BLOCK / 8 = 64 terms per lane (the
 * SIMD kernels of cpu_dense_simd.c: 8 or 16 lanes over blocks of RAD__CPU_BLOCK; the portable
 * loop here: 4 lanes over half blocks), and the block sums are added in double. The float
 * rounding error is then bounded by about 64 eps sum |S_ij x_j| instead of n eps for a plain
 * running sum, independent of n. The matrices are stored with a row stride padded to
 * RAD__CPU_PAD floats (zeros past n) and 64-byte aligned, so every kernel runs full vectors. */
#include "backend.h"
#include "cpu_kernels.h"
#include "internal.h"

#include <stdio.h>
#include <string.h>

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
    int simd_level;      /* rad__cpu_simd_level(), 0 with RAD_DEVICE_PORTABLE */
    const char *simd;    /* their name, or NULL */
    /* float S and naive: rows of stride floats (n rounded up to RAD__CPU_PAD, zero-padded), all
     * 64-byte aligned inside the allocations base[] */
    size_t stride;
    float *m[3];      /* RGB planes, or m[0] = F */
    float *rho;       /* 3n (naive) */
    float *x[3];      /* planar input */
    float *y;         /* interleaved output, 3n */
    float *t[3];      /* naive scratch: current bounce */
    float *u[3];      /* naive scratch: rho o current bounce */
    void *base[12];   /* the allocations behind m, x, t, u */
} rad__cpu;

/* The portable dense rows (cpu_kernels.h): 4 float lanes per row and right-hand side over half
 * blocks (RAD__CPU_BLOCK / 8 terms per lane, as in the SIMD kernels' 8 or 16 lanes over whole
 * blocks). With gcc and clang the lanes are a generic 16-byte vector (vector_size, no
 * instruction set named: SSE2 on any x86-64, NEON on ARM); written as scalar code or loops gcc
 * did not vectorise them or kept them in memory, and so it did 32-byte vectors without AVX.
 * Other compilers get the same lanes as plain C. Loads go through memcpy (no alignment or
 * aliasing assumed); lanes are read by subscript (taking the address keeps an accumulator in
 * memory). Row counts and lanes were chosen by timing variants at n = 2048 and 6656 (SSE2). */
#if defined(__GNUC__) || defined(__clang__)
typedef float rad__cpu_f4 __attribute__((vector_size(16)));
#define RAD__CPU_MADD4(s, a, x)                                                                           \
    do {                                                                                                  \
        rad__cpu_f4 a_, x_;                                                                               \
        memcpy(&a_, (a), sizeof a_);                                                                      \
        memcpy(&x_, (x), sizeof x_);                                                                      \
        (s) += a_ * x_;                                                                                   \
    } while (0)
#else
typedef float rad__cpu_f4[4];
#define RAD__CPU_MADD4(s, a, x)                                                                           \
    ((s)[0] += (a)[0] * (x)[0], (s)[1] += (a)[1] * (x)[1], (s)[2] += (a)[2] * (x)[2], (s)[3] += (a)[3] * (x)[3])
#endif
/* The 4 lanes of s added pairwise, in double. */
#define RAD__CPU_SUM4(s) ((double)(((s)[0] + (s)[1]) + ((s)[2] + (s)[3])))

/* Float S: 8 rows of a plane x 4 lanes (8 accumulators) over half blocks, so that a lane sums at
 * most RAD__CPU_BLOCK / 8 terms; measured 1.1-1.5x faster than 4 rows x 8 lanes. */
static void rad__cpu_planes_c(const rad__cpu_dense_view *v, size_t i0, size_t rows)
{
    int c;
    for (c = 0; c < 3; ++c) {
        const float *p[8], *x = v->x[c];
        double d[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        size_t j0, r;
        for (r = 0; r < 8; ++r) p[r] = v->a[c] + (i0 + (r < rows ? r : rows - 1)) * v->stride;
        for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK / 2) {
            size_t j1 = j0 + RAD__CPU_BLOCK / 2 < v->stride ? j0 + RAD__CPU_BLOCK / 2 : v->stride, j;
            rad__cpu_f4 s0 = {0}, s1 = {0}, s2 = {0}, s3 = {0}, s4 = {0}, s5 = {0}, s6 = {0}, s7 = {0};
            for (j = j0; j < j1; j += 4) {
                RAD__CPU_MADD4(s0, p[0] + j, x + j);
                RAD__CPU_MADD4(s1, p[1] + j, x + j);
                RAD__CPU_MADD4(s2, p[2] + j, x + j);
                RAD__CPU_MADD4(s3, p[3] + j, x + j);
                RAD__CPU_MADD4(s4, p[4] + j, x + j);
                RAD__CPU_MADD4(s5, p[5] + j, x + j);
                RAD__CPU_MADD4(s6, p[6] + j, x + j);
                RAD__CPU_MADD4(s7, p[7] + j, x + j);
            }
            d[0] += RAD__CPU_SUM4(s0);
            d[1] += RAD__CPU_SUM4(s1);
            d[2] += RAD__CPU_SUM4(s2);
            d[3] += RAD__CPU_SUM4(s3);
            d[4] += RAD__CPU_SUM4(s4);
            d[5] += RAD__CPU_SUM4(s5);
            d[6] += RAD__CPU_SUM4(s6);
            d[7] += RAD__CPU_SUM4(s7);
        }
        for (r = 0; r < rows; ++r) v->y[c][(i0 + r) * v->ystep] = (float)d[r];
    }
}

/* Naive: 3 rows of F x 3 right-hand sides in 4 lanes each (9 accumulators; with the 3 loads of x,
 * one of F and a product 14 SSE registers: 4 rows spilled), over half blocks so that a lane still
 * sums at most RAD__CPU_BLOCK / 8 terms. Timed at n = 2048 / 6656: as fast as / 1.4x faster than
 * one row x 3 x 8 lanes, which rereads all three x (80 KB at 6656, past L1) per row. */
static void rad__cpu_shared_c(const rad__cpu_dense_view *v, size_t i0, size_t rows)
{
    const float *p0, *p1, *p2, *x0 = v->x[0], *x1 = v->x[1], *x2 = v->x[2];
    double d[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    size_t j0, last = i0 + rows - 1, r;
    int c;
    p0 = v->a[0] + i0 * v->stride;
    p1 = v->a[0] + (rows > 1 ? i0 + 1 : last) * v->stride;
    p2 = v->a[0] + (rows > 2 ? i0 + 2 : last) * v->stride;
    for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK / 2) {
        size_t j1 = j0 + RAD__CPU_BLOCK / 2 < v->stride ? j0 + RAD__CPU_BLOCK / 2 : v->stride, j;
        rad__cpu_f4 s00 = {0}, s01 = {0}, s02 = {0}, s10 = {0}, s11 = {0}, s12 = {0}, s20 = {0}, s21 = {0}, s22 = {0};
        for (j = j0; j < j1; j += 4) {
#define RAD__CPU_SHARED4(k, p)                \
    RAD__CPU_MADD4(s##k##0, (p) + j, x0 + j); \
    RAD__CPU_MADD4(s##k##1, (p) + j, x1 + j); \
    RAD__CPU_MADD4(s##k##2, (p) + j, x2 + j)
            RAD__CPU_SHARED4(0, p0);
            RAD__CPU_SHARED4(1, p1);
            RAD__CPU_SHARED4(2, p2);
#undef RAD__CPU_SHARED4
        }
#define RAD__CPU_SUM3(k)                  \
    d[k][0] += RAD__CPU_SUM4(s##k##0); \
    d[k][1] += RAD__CPU_SUM4(s##k##1); \
    d[k][2] += RAD__CPU_SUM4(s##k##2)
        RAD__CPU_SUM3(0);
        RAD__CPU_SUM3(1);
        RAD__CPU_SUM3(2);
#undef RAD__CPU_SUM3
    }
    for (r = 0; r < rows; ++r)
        for (c = 0; c < 3; ++c) v->y[c][(i0 + r) * v->ystep] = (float)d[r][c];
}

static void rad__cpu_dense_rows_c(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    int shared = v->a[0] == v->a[1] && v->a[1] == v->a[2];
    size_t g, r;
    for (g = g0; g < g1; ++g) {
        size_t i0 = RAD__CPU_ROWS * g, rows = v->n - i0 < RAD__CPU_ROWS ? v->n - i0 : RAD__CPU_ROWS;
        if (!shared) rad__cpu_planes_c(v, i0, rows);
        else
            for (r = 0; r < rows; r += 3) rad__cpu_shared_c(v, i0 + r, rows - r < 3 ? rows - r : 3);
    }
}

static void rad__cpu_dense_task(void *vv, size_t g0, size_t g1)
{
    const rad__cpu_dense_view *v = (const rad__cpu_dense_view *)vv;
    if (v->simd) rad__cpu_dense_rows_simd(v, g0, g1);
    else rad__cpu_dense_rows_c(v, g0, g1);
}

static void rad__cpu_free_all(rad__cpu *c)
{
    int k;
    for (k = 0; k < 12; ++k) {
        rad__free(&c->hooks, c->base[k]);
        c->base[k] = NULL;
    }
    for (k = 0; k < 3; ++k) c->m[k] = c->x[k] = c->t[k] = c->u[k] = NULL;
    c->stride = 0;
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
    c->simd_level = desc->flags & RAD_DEVICE_PORTABLE ? 0 : rad__cpu_simd_level();
    c->simd = c->simd_level ? rad__cpu_simd() : NULL;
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

/* count zeroed floats, 64-byte aligned, held by allocation slot c->base[slot]. */
static float *rad__cpu_aligned(rad__cpu *c, int slot, size_t count)
{
    c->base[slot] = rad__calloc(&c->hooks, count + 64 / sizeof(float), sizeof(float));
    if (!c->base[slot]) return NULL;
    return (float *)(((uintptr_t)c->base[slot] + 63u) & ~(uintptr_t)63u);
}

static rad_result rad__cpu_upload_matrix(void *impl, const rad_matrix *m, rad__prepared *p)
{
    rad__cpu *c = (rad__cpu *)impl;
    size_t n = m->n, stride, i;
    int k, planes;
    rad__cpu_free_all(c);
    if (m->kind == RAD_MATRIX_BC1) return rad__cpu_upload_bc1(c, m, p);
    planes = m->kind == RAD_MATRIX_RGB_F32 ? 3 : 1;
    stride = (n + RAD__CPU_PAD - 1) / RAD__CPU_PAD * RAD__CPU_PAD; /* rows padded with zeros */
    if (stride > ((size_t)-1 - 64) / n) return RAD_ERROR_OUT_OF_MEMORY;
    for (k = 0; k < planes; ++k) {
        const float *src = m->kind == RAD_MATRIX_RGB_F32 ? m->rgb[k] : m->f;
        c->m[k] = rad__cpu_aligned(c, k, n * stride);
        if (!c->m[k]) goto oom;
        for (i = 0; i < n; ++i) memcpy(c->m[k] + i * stride, src + i * n, n * sizeof(float));
    }
    for (k = 0; k < 3; ++k) {
        c->x[k] = rad__cpu_aligned(c, 3 + k, stride);
        if (!c->x[k]) goto oom;
        if (planes == 1) {
            c->t[k] = rad__cpu_aligned(c, 6 + k, stride);
            c->u[k] = rad__cpu_aligned(c, 9 + k, stride);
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
    c->stride = stride;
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

static rad_result rad__cpu_multiply(void *impl)
{
    rad__cpu *c = (rad__cpu *)impl;
    rad__cpu_dense_view v;
    size_t groups;
    int k;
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
    memset(&v, 0, sizeof v);
    v.n = c->n;
    v.stride = c->stride;
    v.simd = c->simd_level;
    groups = (c->n + RAD__CPU_ROWS - 1) / RAD__CPU_ROWS;
    if (c->kind == RAD_MATRIX_RGB_F32) {
        for (k = 0; k < 3; ++k) {
            v.a[k] = c->m[k];
            v.x[k] = c->x[k];
            v.y[k] = c->y + k;
        }
        v.ystep = 3;
        rad__parallel_for(&c->hooks, rad__cpu_dense_task, &v, groups);
    } else {
        /* Naive radiosity: k products t_{i+1} = F (rho o t_i), y = sum of the t_i; F is read
         * once per bounce for the three channels (the kernels' shared path). */
        uint32_t b, j;
        for (k = 0; k < 3; ++k) {
            v.a[k] = c->m[0];
            v.x[k] = c->u[k];
            v.y[k] = c->t[k];
        }
        v.ystep = 1;
        memset(c->y, 0, (size_t)c->n * 3 * sizeof(float));
        for (k = 0; k < 3; ++k) memcpy(c->t[k], c->x[k], (size_t)c->n * sizeof(float));
        for (b = 0; b < c->bounces; ++b) {
            for (k = 0; k < 3; ++k)
                for (j = 0; j < c->n; ++j) c->u[k][j] = c->rho[3 * (size_t)j + k] * c->t[k][j];
            rad__parallel_for(&c->hooks, rad__cpu_dense_task, &v, groups);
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
            if (c->m[k]) bytes += (size_t)c->n * c->stride * sizeof(float);
    info->device_bytes = bytes;
}

const rad__backend rad__backend_cpu = {
    RAD_BACKEND_CPU, "cpu", RAD__CAP_ALL_VIEWS | RAD__CAP_HOST, rad__cpu_create, rad__cpu_destroy, rad__cpu_upload_matrix,
    rad__cpu_upload_vector, rad__cpu_multiply, rad__cpu_read_back, rad__cpu_get_info
};
