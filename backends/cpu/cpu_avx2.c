/* cpu_avx2.c - the BC1 block-row kernel with AVX2 + FMA, compiled with -mavx2 -mfma and
 * called only when the processor has both (checked at run time in cpu.c).
 *
 * Per block: the 4-entry palette of each channel sits in one register; the 2-bit selectors of
 * two texel rows (8 texels) index it with vpermps; one FMA per channel and row pair against
 * the block's 4 inputs broadcast to both halves. 6 permutes + 6 FMAs per 16 texels x 3
 * channels, instead of 48 scalar multiply-adds. */
#include "cpu_kernels.h"

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>

int rad__cpu_avx2_compiled(void)
{
    return 1;
}

void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
    size_t nb = v->n4 / 4, by, bx;
    const __m256i shifts = _mm256_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14);
    const __m256i three = _mm256_set1_epi32(3);
    for (by = begin; by < end; ++by) {
        const uint8_t *blk = v->blocks + 8 * by * nb;
        double acc[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        for (bx = 0; bx < nb;) {
            __m256 a[2][3];
            size_t stop = bx + 64 < nb ? bx + 64 : nb;
            int p, k;
            for (p = 0; p < 2; ++p)
                for (k = 0; k < 3; ++k) a[p][k] = _mm256_setzero_ps();
            for (; bx < stop; ++bx, blk += 8) {
                uint8_t pal[4][3];
                uint32_t sel = rad__cpu_bc1_palette(blk, pal);
                __m256 lin[3], xv[3];
                __m256i idx0 = _mm256_and_si256(_mm256_srlv_epi32(_mm256_set1_epi32((int)(sel & 0xFFFFu)), shifts), three);
                __m256i idx1 = _mm256_and_si256(_mm256_srlv_epi32(_mm256_set1_epi32((int)(sel >> 16)), shifts), three);
                for (k = 0; k < 3; ++k) {
                    const float *t = v->table[k];
                    lin[k] = _mm256_setr_ps(t[pal[0][k]], t[pal[1][k]], t[pal[2][k]], t[pal[3][k]], 0, 0, 0, 0);
                    xv[k] = _mm256_broadcast_ps((const __m128 *)(const void *)(v->xp[k] + 4 * bx));
                    a[0][k] = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(lin[k], idx0), xv[k], a[0][k]);
                    a[1][k] = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(lin[k], idx1), xv[k], a[1][k]);
                }
            }
            for (p = 0; p < 2; ++p)
                for (k = 0; k < 3; ++k) {
                    float l[8];
                    _mm256_storeu_ps(l, a[p][k]);
                    acc[2 * p][k] += (double)((l[0] + l[1]) + (l[2] + l[3]));
                    acc[2 * p + 1][k] += (double)((l[4] + l[5]) + (l[6] + l[7]));
                }
        }
        {
            int r, k;
            for (r = 0; r < 4; ++r)
                for (k = 0; k < 3; ++k) v->yp[3 * (4 * by + (size_t)r) + (size_t)k] = (float)acc[r][k];
        }
    }
}
#else
int rad__cpu_avx2_compiled(void)
{
    return 0;
}

void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
    (void)v;
    (void)begin;
    (void)end;
}
#endif
