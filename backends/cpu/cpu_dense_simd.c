/* cpu_dense_simd.c - the dense row kernels (float S, naive bounces) with AVX2 + FMA and
 * AVX-512; cpu.c has the portable loop and the layout (rad__cpu_dense_view, cpu_kernels.h).
 * Like cpu_avx2.c the file needs no compiler flags: function target attributes, and the
 * processor's support is checked at run time (rad__cpu_simd_level).
 *
 * Both products stream a matrix that does not fit in any cache, so what counts is reading it
 * at the memory's speed: RAD__CPU_ROWS rows at a time (one load of x serves them all, and the
 * hardware prefetchers see several streams), full-width loads of rows whose stride is a
 * multiple of RAD__CPU_PAD floats and zero-padded (no tails, no masks), one FMA chain per row
 * and right-hand side. Float S: the three planes one after the other, 4 rows each. Naive: the
 * three right-hand sides at once, so each row of F is read once per bounce, not three times.
 * Every RAD__CPU_BLOCK columns the float lanes are folded (the two halves added, once in float)
 * into double lanes; a row's double lanes are added at the end in a fixed order. */
#include "cpu_kernels.h"

#ifdef RAD__CPU_AVX2
#include <immintrin.h>

/* Rows i0 .. i0 + 3 of plane a, clamped to the last row (the extra rows are computed, not stored). */
static void rad__cpu_dense_rowptrs(const rad__cpu_dense_view *v, const float *a, size_t i0, const float *p[4])
{
    size_t r;
    for (r = 0; r < 4; ++r) p[r] = a + (i0 + r < v->n ? i0 + r : v->n - 1) * v->stride;
}

RAD__AVX2_TARGET static __m256d rad__cpu_fold256(__m256 s)
{
    return _mm256_cvtps_pd(_mm_add_ps(_mm256_castps256_ps128(s), _mm256_extractf128_ps(s, 1)));
}

RAD__AVX2_TARGET static double rad__cpu_sum256d(__m256d d)
{
    double l[4];
    _mm256_storeu_pd(l, d);
    return (l[0] + l[1]) + (l[2] + l[3]);
}

RAD__AVX2_TARGET static void rad__cpu_planes_256(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    size_t g, j0, j;
    int c, r;
    for (g = g0; g < g1; ++g) {
        size_t i0 = RAD__CPU_ROWS * g;
        for (c = 0; c < 3; ++c) {
            const float *p[4], *x = v->x[c];
            __m256d d0 = _mm256_setzero_pd(), d1 = d0, d2 = d0, d3 = d0;
            double out[4];
            rad__cpu_dense_rowptrs(v, v->a[c], i0, p);
            for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
                size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
                __m256 s0 = _mm256_setzero_ps(), s1 = s0, s2 = s0, s3 = s0;
                for (j = j0; j < j1; j += 8) {
                    __m256 xv = _mm256_loadu_ps(x + j);
                    s0 = _mm256_fmadd_ps(_mm256_loadu_ps(p[0] + j), xv, s0);
                    s1 = _mm256_fmadd_ps(_mm256_loadu_ps(p[1] + j), xv, s1);
                    s2 = _mm256_fmadd_ps(_mm256_loadu_ps(p[2] + j), xv, s2);
                    s3 = _mm256_fmadd_ps(_mm256_loadu_ps(p[3] + j), xv, s3);
                }
                d0 = _mm256_add_pd(d0, rad__cpu_fold256(s0));
                d1 = _mm256_add_pd(d1, rad__cpu_fold256(s1));
                d2 = _mm256_add_pd(d2, rad__cpu_fold256(s2));
                d3 = _mm256_add_pd(d3, rad__cpu_fold256(s3));
            }
            out[0] = rad__cpu_sum256d(d0);
            out[1] = rad__cpu_sum256d(d1);
            out[2] = rad__cpu_sum256d(d2);
            out[3] = rad__cpu_sum256d(d3);
            for (r = 0; r < 4 && i0 + (size_t)r < v->n; ++r) v->y[c][(i0 + (size_t)r) * v->ystep] = (float)out[r];
        }
    }
}

/* Naive: 4 rows x 3 right-hand sides, 12 accumulators; the double lanes live in memory (touched
 * once per block). */
RAD__AVX2_TARGET static void rad__cpu_shared_256(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    size_t g, j0, j;
    int c, r;
    for (g = g0; g < g1; ++g) {
        size_t i0 = RAD__CPU_ROWS * g;
        const float *p[4], *x0 = v->x[0], *x1 = v->x[1], *x2 = v->x[2];
        __m256d d[4][3];
        for (r = 0; r < 4; ++r) d[r][0] = d[r][1] = d[r][2] = _mm256_setzero_pd();
        rad__cpu_dense_rowptrs(v, v->a[0], i0, p);
        for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
            size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
            __m256 s00 = _mm256_setzero_ps(), s01 = s00, s02 = s00, s10 = s00, s11 = s00, s12 = s00;
            __m256 s20 = s00, s21 = s00, s22 = s00, s30 = s00, s31 = s00, s32 = s00;
            for (j = j0; j < j1; j += 8) {
                __m256 a, u0 = _mm256_loadu_ps(x0 + j), u1 = _mm256_loadu_ps(x1 + j), u2 = _mm256_loadu_ps(x2 + j);
#define RAD__SHARED256(k, sa, sb, sc)            \
    a = _mm256_loadu_ps(p[k] + j);               \
    sa = _mm256_fmadd_ps(a, u0, sa);             \
    sb = _mm256_fmadd_ps(a, u1, sb);             \
    sc = _mm256_fmadd_ps(a, u2, sc)
                RAD__SHARED256(0, s00, s01, s02);
                RAD__SHARED256(1, s10, s11, s12);
                RAD__SHARED256(2, s20, s21, s22);
                RAD__SHARED256(3, s30, s31, s32);
#undef RAD__SHARED256
            }
            d[0][0] = _mm256_add_pd(d[0][0], rad__cpu_fold256(s00));
            d[0][1] = _mm256_add_pd(d[0][1], rad__cpu_fold256(s01));
            d[0][2] = _mm256_add_pd(d[0][2], rad__cpu_fold256(s02));
            d[1][0] = _mm256_add_pd(d[1][0], rad__cpu_fold256(s10));
            d[1][1] = _mm256_add_pd(d[1][1], rad__cpu_fold256(s11));
            d[1][2] = _mm256_add_pd(d[1][2], rad__cpu_fold256(s12));
            d[2][0] = _mm256_add_pd(d[2][0], rad__cpu_fold256(s20));
            d[2][1] = _mm256_add_pd(d[2][1], rad__cpu_fold256(s21));
            d[2][2] = _mm256_add_pd(d[2][2], rad__cpu_fold256(s22));
            d[3][0] = _mm256_add_pd(d[3][0], rad__cpu_fold256(s30));
            d[3][1] = _mm256_add_pd(d[3][1], rad__cpu_fold256(s31));
            d[3][2] = _mm256_add_pd(d[3][2], rad__cpu_fold256(s32));
        }
        for (r = 0; r < 4 && i0 + (size_t)r < v->n; ++r)
            for (c = 0; c < 3; ++c) v->y[c][(i0 + (size_t)r) * v->ystep] = (float)rad__cpu_sum256d(d[r][c]);
    }
}

#ifdef RAD__CPU_AVX512
RAD__AVX512_TARGET static __m512d rad__cpu_fold512(__m512 s)
{
    __m256 hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(s), 1));
    return _mm512_cvtps_pd(_mm256_add_ps(_mm512_castps512_ps256(s), hi));
}

RAD__AVX512_TARGET static double rad__cpu_sum512d(__m512d d)
{
    double l[8];
    _mm512_storeu_pd(l, d);
    return ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
}

RAD__AVX512_TARGET static void rad__cpu_planes_512(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    size_t g, j0, j;
    int c, r;
    for (g = g0; g < g1; ++g) {
        size_t i0 = RAD__CPU_ROWS * g;
        for (c = 0; c < 3; ++c) {
            const float *p[4], *x = v->x[c];
            __m512d d0 = _mm512_setzero_pd(), d1 = d0, d2 = d0, d3 = d0;
            double out[4];
            rad__cpu_dense_rowptrs(v, v->a[c], i0, p);
            for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
                size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
                __m512 s0 = _mm512_setzero_ps(), s1 = s0, s2 = s0, s3 = s0;
                for (j = j0; j < j1; j += 16) {
                    __m512 xv = _mm512_loadu_ps(x + j);
                    s0 = _mm512_fmadd_ps(_mm512_loadu_ps(p[0] + j), xv, s0);
                    s1 = _mm512_fmadd_ps(_mm512_loadu_ps(p[1] + j), xv, s1);
                    s2 = _mm512_fmadd_ps(_mm512_loadu_ps(p[2] + j), xv, s2);
                    s3 = _mm512_fmadd_ps(_mm512_loadu_ps(p[3] + j), xv, s3);
                }
                d0 = _mm512_add_pd(d0, rad__cpu_fold512(s0));
                d1 = _mm512_add_pd(d1, rad__cpu_fold512(s1));
                d2 = _mm512_add_pd(d2, rad__cpu_fold512(s2));
                d3 = _mm512_add_pd(d3, rad__cpu_fold512(s3));
            }
            out[0] = rad__cpu_sum512d(d0);
            out[1] = rad__cpu_sum512d(d1);
            out[2] = rad__cpu_sum512d(d2);
            out[3] = rad__cpu_sum512d(d3);
            for (r = 0; r < 4 && i0 + (size_t)r < v->n; ++r) v->y[c][(i0 + (size_t)r) * v->ystep] = (float)out[r];
        }
    }
}

RAD__AVX512_TARGET static void rad__cpu_shared_512(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    size_t g, j0, j;
    int c, r;
    for (g = g0; g < g1; ++g) {
        size_t i0 = RAD__CPU_ROWS * g;
        const float *p[4], *x0 = v->x[0], *x1 = v->x[1], *x2 = v->x[2];
        __m512d d[4][3];
        for (r = 0; r < 4; ++r) d[r][0] = d[r][1] = d[r][2] = _mm512_setzero_pd();
        rad__cpu_dense_rowptrs(v, v->a[0], i0, p);
        for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
            size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
            __m512 s00 = _mm512_setzero_ps(), s01 = s00, s02 = s00, s10 = s00, s11 = s00, s12 = s00;
            __m512 s20 = s00, s21 = s00, s22 = s00, s30 = s00, s31 = s00, s32 = s00;
            for (j = j0; j < j1; j += 16) {
                __m512 a, u0 = _mm512_loadu_ps(x0 + j), u1 = _mm512_loadu_ps(x1 + j), u2 = _mm512_loadu_ps(x2 + j);
#define RAD__SHARED512(k, sa, sb, sc)            \
    a = _mm512_loadu_ps(p[k] + j);               \
    sa = _mm512_fmadd_ps(a, u0, sa);             \
    sb = _mm512_fmadd_ps(a, u1, sb);             \
    sc = _mm512_fmadd_ps(a, u2, sc)
                RAD__SHARED512(0, s00, s01, s02);
                RAD__SHARED512(1, s10, s11, s12);
                RAD__SHARED512(2, s20, s21, s22);
                RAD__SHARED512(3, s30, s31, s32);
#undef RAD__SHARED512
            }
            d[0][0] = _mm512_add_pd(d[0][0], rad__cpu_fold512(s00));
            d[0][1] = _mm512_add_pd(d[0][1], rad__cpu_fold512(s01));
            d[0][2] = _mm512_add_pd(d[0][2], rad__cpu_fold512(s02));
            d[1][0] = _mm512_add_pd(d[1][0], rad__cpu_fold512(s10));
            d[1][1] = _mm512_add_pd(d[1][1], rad__cpu_fold512(s11));
            d[1][2] = _mm512_add_pd(d[1][2], rad__cpu_fold512(s12));
            d[2][0] = _mm512_add_pd(d[2][0], rad__cpu_fold512(s20));
            d[2][1] = _mm512_add_pd(d[2][1], rad__cpu_fold512(s21));
            d[2][2] = _mm512_add_pd(d[2][2], rad__cpu_fold512(s22));
            d[3][0] = _mm512_add_pd(d[3][0], rad__cpu_fold512(s30));
            d[3][1] = _mm512_add_pd(d[3][1], rad__cpu_fold512(s31));
            d[3][2] = _mm512_add_pd(d[3][2], rad__cpu_fold512(s32));
        }
        for (r = 0; r < 4 && i0 + (size_t)r < v->n; ++r)
            for (c = 0; c < 3; ++c) v->y[c][(i0 + (size_t)r) * v->ystep] = (float)rad__cpu_sum512d(d[r][c]);
    }
}
#endif

void rad__cpu_dense_rows_simd(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    int shared = v->a[0] == v->a[1] && v->a[1] == v->a[2];
#ifdef RAD__CPU_AVX512
    if (v->simd >= 2) {
        if (shared) rad__cpu_shared_512(v, g0, g1);
        else rad__cpu_planes_512(v, g0, g1);
        return;
    }
#endif
    if (shared) rad__cpu_shared_256(v, g0, g1);
    else rad__cpu_planes_256(v, g0, g1);
}
#else
void rad__cpu_dense_rows_simd(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    (void)v;
    (void)g0;
    (void)g1;
}
#endif
