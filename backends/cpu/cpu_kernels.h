/* cpu_kernels.h - what the CPU backend's SIMD kernels share with cpu.c. */
#ifndef RAD_CPU_KERNELS_H
#define RAD_CPU_KERNELS_H

#include <stddef.h>
#include <stdint.h>

typedef struct rad__cpu_bc1_view {
    size_t n4;
    const uint8_t *blocks;
    const float (*table)[256]; /* 3 channels */
    const float *xp[3];        /* permuted input planes, zero-padded (n4 each; T tile_size when
                                  block-sparse, so edge tiles read zeros past n4) */
    float *yp;                 /* 3 * n4 interleaved output, permuted order */
    /* block-sparse (rad_matrix in rad.h); tile_row_start == NULL: dense rows of n4/4 blocks */
    size_t tb;                 /* blocks per tile side */
    const uint32_t *tile_row_start, *tile_col;
} rad__cpu_bc1_view;

/* Block row by as runs of consecutive blocks: one (the whole row) when dense, one per stored tile
 * of its tile row when block-sparse (tb blocks each, edge tiles padded with zero blocks). */
static inline size_t rad__cpu_bc1_runs(const rad__cpu_bc1_view *v, size_t by)
{
    size_t t;
    if (!v->tile_row_start) return 1;
    t = by / v->tb;
    return v->tile_row_start[t + 1] - v->tile_row_start[t];
}

/* Run s of block row by: its blocks, first block column and length. */
static inline const uint8_t *rad__cpu_bc1_run(const rad__cpu_bc1_view *v, size_t by, size_t s, size_t *bx0,
                                              size_t *len)
{
    size_t k;
    if (!v->tile_row_start) {
        *bx0 = 0;
        *len = v->n4 / 4;
        return v->blocks + 8 * by * (v->n4 / 4);
    }
    k = v->tile_row_start[by / v->tb] + s;
    *bx0 = (size_t)v->tile_col[k] * v->tb;
    *len = v->tb;
    return v->blocks + 8 * ((k * v->tb + by % v->tb) * v->tb);
}

/* Integer palette of one block, nearest-rounded (RAD_BC1_DECODE_INTEL); returns selectors. */
uint32_t rad__cpu_bc1_palette(const uint8_t *blk, uint8_t pal[4][3]);

/* The SIMD kernels this build and this processor run ("AVX-512", "AVX2+FMA"), NULL for none. */
const char *rad__cpu_simd(void);
/* The same as a level: 0 none, 1 AVX2 + FMA, 2 AVX-512. */
int rad__cpu_simd_level(void);
/* Block rows [begin, end) with the best of them (only when rad__cpu_simd() is not NULL). */
void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end);

/* Dense rows (float S and naive bounces): y_c[i] = sum_j a_c[i][j] x_c[j], c = 0..2. Each row is
 * summed in float in several lanes over blocks of columns, at most RAD__CPU_BLOCK / 8 terms per
 * lane, and the block sums are added in double: the float rounding error is bounded by about
 * (RAD__CPU_BLOCK / 8 + log2 lanes) eps sum_j |a_ij x_j| whatever n is. Task g is rows
 * RAD__CPU_ROWS g .. (each load of x serves several rows); every output element is one fixed
 * sequence of operations, whichever task or thread computes it. */
#define RAD__CPU_BLOCK 512 /* a multiple of RAD__CPU_PAD */
#define RAD__CPU_PAD 16    /* floats: row stride and vector lengths are multiples of it */
#define RAD__CPU_ROWS 8    /* the kernels are written for 8 */
typedef struct rad__cpu_dense_view {
    size_t n;          /* rows (and columns that count) */
    size_t stride;     /* floats per stored row: n rounded up to RAD__CPU_PAD, zero past n */
    const float *a[3]; /* row-major planes (float S), or F three times (naive: each row of F is
                          then read once for the three right-hand sides) */
    const float *x[3]; /* planar inputs, stride floats each, zero past n */
    float *y[3];       /* outputs: y[c][i * ystep] */
    size_t ystep;
    int simd;          /* rad__cpu_simd_level() of the device (0 with RAD_DEVICE_PORTABLE) */
} rad__cpu_dense_view;

/* Row groups [g0, g1) with the SIMD kernel of v->simd (1 or 2). */
void rad__cpu_dense_rows_simd(const rad__cpu_dense_view *v, size_t g0, size_t g1);

/* Compilers and processors with the SIMD kernels (cpu_avx2.c, cpu_dense_simd.c): gcc >= 5 and
 * clang >= 4 compile intrinsics inside target-attributed functions without -m flags; AVX-512
 * needs gcc 7 / clang 6. RAD_CPU_NO_SIMD=1 leaves every kernel out. */
#if (defined(__x86_64__) || defined(__i386__)) && !defined(RAD_CPU_NO_SIMD) && \
    ((defined(__clang__) && __clang_major__ >= 4) || (defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 5))
#define RAD__CPU_AVX2 1
#define RAD__AVX2_TARGET __attribute__((target("avx2,fma")))
#if ((defined(__clang__) && __clang_major__ >= 6) || (!defined(__clang__) && __GNUC__ >= 7)) && !defined(RAD_CPU_NO_AVX512)
#define RAD__CPU_AVX512 1
#define RAD__AVX512_TARGET __attribute__((target("avx512f,avx512bw,avx512vl,avx2,fma")))
#endif
#elif defined(_MSC_VER) && defined(_M_X64) && !defined(__clang__) && !defined(RAD_CPU_NO_SIMD)
#define RAD__CPU_AVX2 1
#define RAD__AVX2_TARGET
#include <intrin.h>
#endif

#endif
