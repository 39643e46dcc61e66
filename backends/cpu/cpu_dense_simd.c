/* cpu_dense_simd.c - the dense row kernels (float S, naive bounces) with AVX2 + FMA and
 * AVX-512; cpu.c has the portable loop and the layout (rad__cpu_dense_view, cpu_kernels.h).
 * Like cpu_avx2.c the file needs no compiler flags: function target attributes, and the
 * processor's support is checked at run time (rad__cpu_simd_level).
 *
 * Both products stream a matrix that does not fit in any cache, so what counts is reading it
 * at the memory's speed: RAD__CPU_ROWS = 8 rows at a time (one load of x serves them all, and
 * the hardware prefetchers see 8 streams; timed single-threaded here, 4 rows at a time were
 * 5-20 % slower, 16 slower at n = 2048 and no faster at 6656, the three planes at once (12
 * streams) 1.5x slower, software prefetch no help), full-width loads of rows whose stride is a
 * multiple of RAD__CPU_PAD floats and zero-padded (no tails, no masks), one FMA chain per row
 * and right-hand side. Float S: the three planes one after the other, 8 rows each. Naive: the
 * three right-hand sides at once, so each row of F is read once per bounce, not three times
 * (AVX-512: 8 rows x 3 = 24 accumulators of the 32 registers; AVX2: 4 rows x 3 = 12 of 16).
 * Every RAD__CPU_BLOCK columns the float lanes are folded (the two halves added, once in float)
 * into double lanes; a row's double lanes are added at the end in a fixed order. */
#include "cpu_kernels.h"

#ifdef RAD__CPU_AVX2
#include <immintrin.h>

/* Rows i0 .. i0 + count - 1 of plane a, clamped to the last row (the extra rows are computed, not
 * stored). */
static void rad__cpu_dense_rowptrs(const rad__cpu_dense_view *v, const float *a, size_t i0, const float **p, size_t count)
{
    size_t r;
    for (r = 0; r < count; ++r) p[r] = a + (i0 + r < v->n ? i0 + r : v->n - 1) * v->stride;
}

/* Output row i0 + r of channel c, when it exists. */
#define RAD__DENSE_STORE(v, c, i, value) \
    do {                                 \
        if ((i) < (v)->n) (v)->y[c][(i) * (v)->ystep] = (float)(value); \
    } while (0)

/* The 8 named accumulators of 8 rows (arrays made GCC spill them, cpu_avx2.c). */
#define RAD__DENSE_EACH8(M) M(0) M(1) M(2) M(3) M(4) M(5) M(6) M(7)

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

/* Float S: 8 rows of each plane. */
RAD__AVX2_TARGET static void rad__cpu_planes_256(const rad__cpu_dense_view *v, size_t i0)
{
    size_t j0, j;
    int c, r;
    for (c = 0; c < 3; ++c) {
        const float *p[8], *x = v->x[c];
        __m256d d[8];
        rad__cpu_dense_rowptrs(v, v->a[c], i0, p, 8);
        for (r = 0; r < 8; ++r) d[r] = _mm256_setzero_pd();
        for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
            size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
#define RAD__DECL(k) __m256 s##k = _mm256_setzero_ps();
            RAD__DENSE_EACH8(RAD__DECL)
#undef RAD__DECL
            for (j = j0; j < j1; j += 8) {
                __m256 xv = _mm256_loadu_ps(x + j);
#define RAD__FMA(k) s##k = _mm256_fmadd_ps(_mm256_loadu_ps(p[k] + j), xv, s##k);
                RAD__DENSE_EACH8(RAD__FMA)
#undef RAD__FMA
            }
#define RAD__FOLD(k) d[k] = _mm256_add_pd(d[k], rad__cpu_fold256(s##k));
            RAD__DENSE_EACH8(RAD__FOLD)
#undef RAD__FOLD
        }
        for (r = 0; r < 8; ++r) RAD__DENSE_STORE(v, c, i0 + (size_t)r, rad__cpu_sum256d(d[r]));
    }
}

/* Naive: 4 rows x 3 right-hand sides, 12 accumulators (of 16 registers); the double lanes live in
 * memory (touched once per block). */
RAD__AVX2_TARGET static void rad__cpu_shared_256(const rad__cpu_dense_view *v, size_t i0)
{
    size_t j0, j;
    int c, r;
    const float *p[4], *x0 = v->x[0], *x1 = v->x[1], *x2 = v->x[2];
    __m256d d[4][3];
    for (r = 0; r < 4; ++r) d[r][0] = d[r][1] = d[r][2] = _mm256_setzero_pd();
    rad__cpu_dense_rowptrs(v, v->a[0], i0, p, 4);
    for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
        size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
        __m256 s00 = _mm256_setzero_ps(), s01 = s00, s02 = s00, s10 = s00, s11 = s00, s12 = s00;
        __m256 s20 = s00, s21 = s00, s22 = s00, s30 = s00, s31 = s00, s32 = s00;
        for (j = j0; j < j1; j += 8) {
            __m256 a, u0 = _mm256_loadu_ps(x0 + j), u1 = _mm256_loadu_ps(x1 + j), u2 = _mm256_loadu_ps(x2 + j);
#define RAD__SHARED(k)                                  \
    a = _mm256_loadu_ps(p[k] + j);                      \
    s##k##0 = _mm256_fmadd_ps(a, u0, s##k##0);          \
    s##k##1 = _mm256_fmadd_ps(a, u1, s##k##1);          \
    s##k##2 = _mm256_fmadd_ps(a, u2, s##k##2);
            RAD__SHARED(0) RAD__SHARED(1) RAD__SHARED(2) RAD__SHARED(3)
#undef RAD__SHARED
        }
#define RAD__FOLD(k)                                                  \
    d[k][0] = _mm256_add_pd(d[k][0], rad__cpu_fold256(s##k##0));      \
    d[k][1] = _mm256_add_pd(d[k][1], rad__cpu_fold256(s##k##1));      \
    d[k][2] = _mm256_add_pd(d[k][2], rad__cpu_fold256(s##k##2));
        RAD__FOLD(0) RAD__FOLD(1) RAD__FOLD(2) RAD__FOLD(3)
#undef RAD__FOLD
    }
    for (r = 0; r < 4; ++r)
        for (c = 0; c < 3; ++c) RAD__DENSE_STORE(v, c, i0 + (size_t)r, rad__cpu_sum256d(d[r][c]));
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

RAD__AVX512_TARGET static void rad__cpu_planes_512(const rad__cpu_dense_view *v, size_t i0)
{
    size_t j0, j;
    int c, r;
    for (c = 0; c < 3; ++c) {
        const float *p[8], *x = v->x[c];
        __m512d d[8];
        rad__cpu_dense_rowptrs(v, v->a[c], i0, p, 8);
        for (r = 0; r < 8; ++r) d[r] = _mm512_setzero_pd();
        for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
            size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
#define RAD__DECL(k) __m512 s##k = _mm512_setzero_ps();
            RAD__DENSE_EACH8(RAD__DECL)
#undef RAD__DECL
            for (j = j0; j < j1; j += 16) {
                __m512 xv = _mm512_loadu_ps(x + j);
#define RAD__FMA(k) s##k = _mm512_fmadd_ps(_mm512_loadu_ps(p[k] + j), xv, s##k);
                RAD__DENSE_EACH8(RAD__FMA)
#undef RAD__FMA
            }
#define RAD__FOLD(k) d[k] = _mm512_add_pd(d[k], rad__cpu_fold512(s##k));
            RAD__DENSE_EACH8(RAD__FOLD)
#undef RAD__FOLD
        }
        for (r = 0; r < 8; ++r) RAD__DENSE_STORE(v, c, i0 + (size_t)r, rad__cpu_sum512d(d[r]));
    }
}

/* Naive: 8 rows x 3 right-hand sides, 24 accumulators. */
RAD__AVX512_TARGET static void rad__cpu_shared_512(const rad__cpu_dense_view *v, size_t i0)
{
    size_t j0, j;
    int c, r;
    const float *p[8], *x0 = v->x[0], *x1 = v->x[1], *x2 = v->x[2];
    __m512d d[8][3];
    for (r = 0; r < 8; ++r) d[r][0] = d[r][1] = d[r][2] = _mm512_setzero_pd();
    rad__cpu_dense_rowptrs(v, v->a[0], i0, p, 8);
    for (j0 = 0; j0 < v->stride; j0 += RAD__CPU_BLOCK) {
        size_t j1 = j0 + RAD__CPU_BLOCK < v->stride ? j0 + RAD__CPU_BLOCK : v->stride;
#define RAD__DECL(k) __m512 s##k##0 = _mm512_setzero_ps(), s##k##1 = s##k##0, s##k##2 = s##k##0;
        RAD__DENSE_EACH8(RAD__DECL)
#undef RAD__DECL
        for (j = j0; j < j1; j += 16) {
            __m512 a, u0 = _mm512_loadu_ps(x0 + j), u1 = _mm512_loadu_ps(x1 + j), u2 = _mm512_loadu_ps(x2 + j);
#define RAD__SHARED(k)                                  \
    a = _mm512_loadu_ps(p[k] + j);                      \
    s##k##0 = _mm512_fmadd_ps(a, u0, s##k##0);          \
    s##k##1 = _mm512_fmadd_ps(a, u1, s##k##1);          \
    s##k##2 = _mm512_fmadd_ps(a, u2, s##k##2);
            RAD__DENSE_EACH8(RAD__SHARED)
#undef RAD__SHARED
        }
#define RAD__FOLD(k)                                                  \
    d[k][0] = _mm512_add_pd(d[k][0], rad__cpu_fold512(s##k##0));      \
    d[k][1] = _mm512_add_pd(d[k][1], rad__cpu_fold512(s##k##1));      \
    d[k][2] = _mm512_add_pd(d[k][2], rad__cpu_fold512(s##k##2));
        RAD__DENSE_EACH8(RAD__FOLD)
#undef RAD__FOLD
    }
    for (r = 0; r < 8; ++r)
        for (c = 0; c < 3; ++c) RAD__DENSE_STORE(v, c, i0 + (size_t)r, rad__cpu_sum512d(d[r][c]));
}
#endif

void rad__cpu_dense_rows_simd(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    int shared = v->a[0] == v->a[1] && v->a[1] == v->a[2];
    size_t g;
    for (g = g0; g < g1; ++g) {
        size_t i0 = RAD__CPU_ROWS * g;
#ifdef RAD__CPU_AVX512
        if (v->simd >= 2) {
            if (shared) rad__cpu_shared_512(v, i0);
            else rad__cpu_planes_512(v, i0);
            continue;
        }
#endif
        if (!shared) rad__cpu_planes_256(v, i0);
        else {
            rad__cpu_shared_256(v, i0);
            if (i0 + 4 < v->n) rad__cpu_shared_256(v, i0 + 4);
        }
    }
}
#else
void rad__cpu_dense_rows_simd(const rad__cpu_dense_view *v, size_t g0, size_t g1)
{
    (void)v;
    (void)g0;
    (void)g1;
}
#endif
