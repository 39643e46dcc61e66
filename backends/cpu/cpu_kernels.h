/* cpu_kernels.h - what the CPU backend's SIMD kernels share with cpu.c. */
#ifndef RAD_CPU_KERNELS_H
#define RAD_CPU_KERNELS_H

#include <stddef.h>
#include <stdint.h>

typedef struct rad__cpu_bc1_view {
    size_t n4;
    const uint8_t *blocks;
    const float (*table)[256]; /* 3 channels */
    const float *xp[3];        /* permuted, padded input planes (n4 each) */
    float *yp;                 /* 3 * n4 interleaved output, permuted order */
} rad__cpu_bc1_view;

/* Integer palette of one block, nearest-rounded (RAD_BC1_DECODE_INTEL); returns selectors. */
uint32_t rad__cpu_bc1_palette(const uint8_t *blk, uint8_t pal[4][3]);

int rad__cpu_avx2_compiled(void);
void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end);

#endif
