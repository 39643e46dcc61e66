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
/* Block rows [begin, end) with the best of them (only when rad__cpu_simd() is not NULL). */
void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end);

#endif
