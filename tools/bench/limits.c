/* limits.c - the machine's measured limits that each time is shown against: streaming read
 * bandwidth, FMA peak, and the CPU backend's float and BC1 multiply rates on cache-resident
 * matrices. */
#include "bench_int.h"
#include "blas.h"
#include "threads.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define BENCH_X86 1
#endif

/* The streaming read bound. A kernel's fraction of it is only honest if no kernel beats it, so
 * several read loops run (scalar integer, AVX2, AVX-512, an sgemv-like multiply-add against a
 * cached vector, and OpenBLAS's own sgemv when built with it), each with all threads and with
 * one, and the best of all is the bound. The buffer holds small floats so the arithmetic stays
 * in normal range; the loops' sums are kept so the loads cannot be dropped. */
typedef struct bw_job {
    const float *buf;
    size_t chunk_floats;
    int method;
    float *part;
} bw_job;

#define BW_VEC 1024 /* floats of the cached vector of the sgemv-like read (4 KiB, in L1) */

/* XOR of 8 independent 64-bit streams: integer ops, no floating-point dependency chains. */
static float bw_scalar_xor(const float *pf, size_t nf)
{
    const uint64_t *p = (const uint64_t *)(const void *)pf;
    uint64_t a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;
    size_t i, nw = nf / 2;
    for (i = 0; i + 8 <= nw; i += 8) {
        a0 ^= p[i];
        a1 ^= p[i + 1];
        a2 ^= p[i + 2];
        a3 ^= p[i + 3];
        a4 ^= p[i + 4];
        a5 ^= p[i + 5];
        a6 ^= p[i + 6];
        a7 ^= p[i + 7];
    }
    return (float)((a0 ^ a1 ^ a2 ^ a3 ^ a4 ^ a5 ^ a6 ^ a7) & 0xFF);
}

#ifdef BENCH_X86
/* 8 independent vector sums of the loads (256 bytes per iteration). */
__attribute__((target("avx2"))) static float bw_avx2_sum(const float *p, size_t nf)
{
    __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0;
    float o[8];
    size_t i;
    for (i = 0; i + 64 <= nf; i += 64) {
        a0 = _mm256_add_ps(a0, _mm256_loadu_ps(p + i));
        a1 = _mm256_add_ps(a1, _mm256_loadu_ps(p + i + 8));
        a2 = _mm256_add_ps(a2, _mm256_loadu_ps(p + i + 16));
        a3 = _mm256_add_ps(a3, _mm256_loadu_ps(p + i + 24));
        a4 = _mm256_add_ps(a4, _mm256_loadu_ps(p + i + 32));
        a5 = _mm256_add_ps(a5, _mm256_loadu_ps(p + i + 40));
        a6 = _mm256_add_ps(a6, _mm256_loadu_ps(p + i + 48));
        a7 = _mm256_add_ps(a7, _mm256_loadu_ps(p + i + 56));
    }
    a0 = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(a0, a1), _mm256_add_ps(a2, a3)),
                       _mm256_add_ps(_mm256_add_ps(a4, a5), _mm256_add_ps(a6, a7)));
    _mm256_storeu_ps(o, a0);
    return o[0] + o[1] + o[2] + o[3] + o[4] + o[5] + o[6] + o[7];
}

/* The same with 64-byte loads (a cache line each). */
__attribute__((target("avx512f"))) static float bw_avx512_sum(const float *p, size_t nf)
{
    __m512 a0 = _mm512_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
    size_t i;
    for (i = 0; i + 64 <= nf; i += 64) {
        a0 = _mm512_add_ps(a0, _mm512_loadu_ps(p + i));
        a1 = _mm512_add_ps(a1, _mm512_loadu_ps(p + i + 16));
        a2 = _mm512_add_ps(a2, _mm512_loadu_ps(p + i + 32));
        a3 = _mm512_add_ps(a3, _mm512_loadu_ps(p + i + 48));
    }
    return _mm512_reduce_add_ps(_mm512_add_ps(_mm512_add_ps(a0, a1), _mm512_add_ps(a2, a3)));
}

/* sgemv-like: each row of BW_VEC floats multiplied into a vector that stays in L1 (FMA). */
__attribute__((target("avx2,fma"))) static float bw_avx2_dot(const float *p, size_t nf, const float *v)
{
    __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
    float o[8];
    size_t i;
    for (i = 0; i + 32 <= nf; i += 32) {
        size_t k = i & (BW_VEC - 1);
        a0 = _mm256_fmadd_ps(_mm256_loadu_ps(p + i), _mm256_loadu_ps(v + k), a0);
        a1 = _mm256_fmadd_ps(_mm256_loadu_ps(p + i + 8), _mm256_loadu_ps(v + k + 8), a1);
        a2 = _mm256_fmadd_ps(_mm256_loadu_ps(p + i + 16), _mm256_loadu_ps(v + k + 16), a2);
        a3 = _mm256_fmadd_ps(_mm256_loadu_ps(p + i + 24), _mm256_loadu_ps(v + k + 24), a3);
    }
    a0 = _mm256_add_ps(_mm256_add_ps(a0, a1), _mm256_add_ps(a2, a3));
    _mm256_storeu_ps(o, a0);
    return o[0] + o[1] + o[2] + o[3] + o[4] + o[5] + o[6] + o[7];
}
#endif

enum { BW_SCALAR, BW_AVX2, BW_AVX512, BW_DOT, BW_SGEMV };
static const char *const bw_names[BENCH_BW_METHODS] = {"scalar 64-bit XOR, 8 streams", "AVX2 loads + adds, 8 streams",
                                                        "AVX-512 loads + adds, 4 streams",
                                                        "AVX2 FMA against a cached vector (sgemv-like)",
                                                        "OpenBLAS cblas_sgemv"};
static float bw_vec[BW_VEC];

static void bw_task(void *vctx, size_t begin, size_t end)
{
    bw_job *j = (bw_job *)vctx;
    size_t c;
    for (c = begin; c < end; ++c) {
        const float *p = j->buf + c * j->chunk_floats;
        float r = 0.0f;
        switch (j->method) {
#ifdef BENCH_X86
        case BW_AVX2: r = bw_avx2_sum(p, j->chunk_floats); break;
        case BW_AVX512: r = bw_avx512_sum(p, j->chunk_floats); break;
        case BW_DOT: r = bw_avx2_dot(p, j->chunk_floats, bw_vec); break;
#endif
        default: r = bw_scalar_xor(p, j->chunk_floats); break;
        }
        j->part[c] = r;
    }
}

static int bw_supported(int method)
{
#ifdef BENCH_X86
    __builtin_cpu_init();
    if (method == BW_AVX2) return __builtin_cpu_supports("avx2");
    if (method == BW_AVX512) return __builtin_cpu_supports("avx512f");
    if (method == BW_DOT) return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
    if (method == BW_SCALAR) return 1;
    if (method == BW_SGEMV) return bench_blas_built(NULL, 0);
    return 0;
}

/* One method at one thread count: best and median GB/s over reps passes. */
static void bw_measure(const float *buf, size_t nchunks, size_t chunk_floats, int method, int threads, int reps,
                       float *part, double *best, double *median, float *sink)
{
    double t[16], bytes = (double)nchunks * (double)chunk_floats * 4.0;
    bw_job j;
    size_t i;
    int r;
    if (reps > 16) reps = 16;
    j.buf = buf;
    j.chunk_floats = chunk_floats;
    j.method = method;
    j.part = part;
    if (method == BW_SGEMV) {
        /* the buffer as a (size / BW_VEC) x BW_VEC row-major matrix times the cached vector */
        *best = bench_blas_stream_gbs(buf, nchunks * chunk_floats / BW_VEC, BW_VEC, bw_vec, threads, reps, median);
        return;
    }
    for (r = 0; r < reps; ++r) {
        double t0 = bench_now_s();
        rad_threads_parallel_for(bw_task, &j, nchunks, &threads);
        t[r] = bench_now_s() - t0;
        for (i = 0; i < nchunks; ++i) *sink += part[i];
    }
    qsort(t, (size_t)reps, sizeof(double), bench_cmp_double);
    *best = bytes / t[0] / 1e9;
    *median = bytes / t[reps / 2] / 1e9;
}

/* Fills the bandwidth fields of l: every method at all threads and at one; the bound is the
 * best of them all. 0, or -1 when out of memory. */
static int measure_bandwidth(bench_limits *l, int threads, int reps)
{
    const size_t chunk_floats = (size_t)1 << 18; /* 1 MiB */
    size_t nchunks = l->bw_bytes / (chunk_floats * 4), i;
    float *raw, *buf, *part, sink = 0.0f;
    int m, t;
    if (nchunks < 1) nchunks = 1;
    raw = (float *)malloc(nchunks * chunk_floats * 4 + 64);
    part = (float *)calloc(nchunks, sizeof(float));
    if (!raw || !part) {
        free(raw);
        free(part);
        return -1;
    }
    buf = (float *)(void *)(((uintptr_t)raw + 63) & ~(uintptr_t)63);
    for (i = 0; i < nchunks * chunk_floats; ++i) buf[i] = (float)(i % 1000u) * 1e-6f;
    for (i = 0; i < BW_VEC; ++i) bw_vec[i] = 1.0f - (float)i * 1e-4f;
    l->bw_gbs = l->bw_median_gbs = l->bw1_gbs = 0.0;
    l->bw_best_method = -1;
    for (m = 0; m < BENCH_BW_METHODS; ++m) {
        l->bw_method_name[m] = bw_names[m];
        for (t = 0; t < 2; ++t) l->bw_method_gbs[m][t] = NAN;
        if (!bw_supported(m)) continue;
        for (t = 0; t < 2; ++t) {
            int th = t == 0 ? threads : 1;
            double best = NAN, med = NAN;
            if (t == 1 && threads == 1) {
                l->bw_method_gbs[m][1] = l->bw_method_gbs[m][0];
                continue;
            }
            bw_measure(buf, nchunks, chunk_floats, m, th, reps, part, &best, &med, &sink);
            l->bw_method_gbs[m][t] = best;
            if (best > l->bw_gbs) {
                l->bw_gbs = best;
                l->bw_median_gbs = med;
                l->bw_best_method = m;
                l->bw_best_threads = th;
            }
            if (th == 1 && best > l->bw1_gbs) l->bw1_gbs = best;
        }
    }
    free(raw);
    free(part);
    l->bw_sink = sink;
    return 0;
}

typedef struct fma_job {
    long iters;
    int avx;
    float out[256];
} fma_job;

#ifdef BENCH_X86
/* 10 independent FMA chains of 8 floats: enough to cover the FMA latency on current cores. */
__attribute__((target("avx2,fma"))) static float fma_loop_avx2(long iters)
{
    __m256 a0 = _mm256_set1_ps(1.0f), a1 = _mm256_set1_ps(1.1f), a2 = _mm256_set1_ps(1.2f), a3 = _mm256_set1_ps(1.3f);
    __m256 a4 = _mm256_set1_ps(1.4f), a5 = _mm256_set1_ps(1.5f), a6 = _mm256_set1_ps(1.6f), a7 = _mm256_set1_ps(1.7f);
    __m256 a8 = _mm256_set1_ps(1.8f), a9 = _mm256_set1_ps(1.9f);
    const __m256 b = _mm256_set1_ps(0.9999999f), c = _mm256_set1_ps(1e-7f);
    float o[8];
    long i;
    for (i = 0; i < iters; ++i) {
        a0 = _mm256_fmadd_ps(a0, b, c);
        a1 = _mm256_fmadd_ps(a1, b, c);
        a2 = _mm256_fmadd_ps(a2, b, c);
        a3 = _mm256_fmadd_ps(a3, b, c);
        a4 = _mm256_fmadd_ps(a4, b, c);
        a5 = _mm256_fmadd_ps(a5, b, c);
        a6 = _mm256_fmadd_ps(a6, b, c);
        a7 = _mm256_fmadd_ps(a7, b, c);
        a8 = _mm256_fmadd_ps(a8, b, c);
        a9 = _mm256_fmadd_ps(a9, b, c);
    }
    a0 = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(a0, a1), _mm256_add_ps(a2, a3)),
                       _mm256_add_ps(_mm256_add_ps(a4, a5), _mm256_add_ps(_mm256_add_ps(a6, a7), _mm256_add_ps(a8, a9))));
    _mm256_storeu_ps(o, a0);
    return o[0] + o[7];
}

/* The same with 16 lanes (cores that split 512-bit FMAs in two reach the AVX2 rate). */
__attribute__((target("avx512f"))) static float fma_loop_avx512(long iters)
{
    __m512 a0 = _mm512_set1_ps(1.0f), a1 = _mm512_set1_ps(1.1f), a2 = _mm512_set1_ps(1.2f), a3 = _mm512_set1_ps(1.3f);
    __m512 a4 = _mm512_set1_ps(1.4f), a5 = _mm512_set1_ps(1.5f), a6 = _mm512_set1_ps(1.6f), a7 = _mm512_set1_ps(1.7f);
    __m512 a8 = _mm512_set1_ps(1.8f), a9 = _mm512_set1_ps(1.9f);
    const __m512 b = _mm512_set1_ps(0.9999999f), c = _mm512_set1_ps(1e-7f);
    long i;
    for (i = 0; i < iters; ++i) {
        a0 = _mm512_fmadd_ps(a0, b, c);
        a1 = _mm512_fmadd_ps(a1, b, c);
        a2 = _mm512_fmadd_ps(a2, b, c);
        a3 = _mm512_fmadd_ps(a3, b, c);
        a4 = _mm512_fmadd_ps(a4, b, c);
        a5 = _mm512_fmadd_ps(a5, b, c);
        a6 = _mm512_fmadd_ps(a6, b, c);
        a7 = _mm512_fmadd_ps(a7, b, c);
        a8 = _mm512_fmadd_ps(a8, b, c);
        a9 = _mm512_fmadd_ps(a9, b, c);
    }
    a0 = _mm512_add_ps(_mm512_add_ps(_mm512_add_ps(a0, a1), _mm512_add_ps(a2, a3)),
                       _mm512_add_ps(_mm512_add_ps(a4, a5), _mm512_add_ps(_mm512_add_ps(a6, a7), _mm512_add_ps(a8, a9))));
    return _mm512_reduce_add_ps(a0);
}
#endif

/* The portable fallback: 10 chains of scalar multiply-adds (counted as 2 flops each). */
static float fma_loop_scalar(long iters)
{
    float a[10] = {1.0f, 1.1f, 1.2f, 1.3f, 1.4f, 1.5f, 1.6f, 1.7f, 1.8f, 1.9f};
    const float b = 0.9999999f, c = 1e-7f;
    long i;
    int k;
    for (i = 0; i < iters; ++i)
        for (k = 0; k < 10; ++k) a[k] = a[k] * b + c;
    return a[0] + a[9];
}

static void fma_task(void *vctx, size_t begin, size_t end)
{
    fma_job *j = (fma_job *)vctx;
    size_t t;
    for (t = begin; t < end; ++t) {
#ifdef BENCH_X86
        if (j->avx == 2) {
            j->out[t & 255] = fma_loop_avx512(j->iters);
            continue;
        }
        if (j->avx == 1) {
            j->out[t & 255] = fma_loop_avx2(j->iters);
            continue;
        }
#endif
        j->out[t & 255] = fma_loop_scalar(j->iters);
    }
}

/* The FMA peak: the widest multiply-add loops this CPU runs (scalar, AVX2, AVX-512), the best. */
static double measure_fma(int threads, const char **kind)
{
    static const char *const kinds[3] = {"scalar multiply-add", "AVX2 FMA, 8 lanes", "AVX-512 FMA, 16 lanes"};
    fma_job j;
    double t0, t, best = 0.0;
    size_t tasks = (size_t)threads * 4;
    int r, isa, top = 0;
    memset(&j, 0, sizeof j);
#ifdef BENCH_X86
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) top = 1;
    if (top == 1 && __builtin_cpu_supports("avx512f")) top = 2;
#endif
    *kind = kinds[0];
    for (isa = top ? 1 : 0; isa <= top; ++isa) {
        j.avx = isa;
        j.iters = isa == 2 ? 1000000 : isa == 1 ? 2000000 : 500000;
        for (r = 0; r < 3; ++r) {
            double flops;
            t0 = bench_now_s();
            rad_threads_parallel_for(fma_task, &j, tasks, &threads);
            t = bench_now_s() - t0;
            flops = (double)tasks * (double)j.iters * 10.0 * 2.0 * (isa == 2 ? 16.0 : isa == 1 ? 8.0 : 1.0);
            if (flops / t / 1e9 > best) {
                best = flops / t / 1e9;
                *kind = kinds[isa];
            }
        }
    }
    return best;
}

/* Best relight time of a matrix on a fresh CPU device. */
static double time_cpu_relight(const rad_hooks *hooks, const rad_matrix *m, uint32_t flags, int reps)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    float *x, *y;
    double t[BENCH_MAX_REPEAT], med = NAN;
    uint32_t i, seed = 7;
    int r;
    if (reps > BENCH_MAX_REPEAT) reps = BENCH_MAX_REPEAT;
    x = (float *)malloc((size_t)m->n * 3 * sizeof(float));
    y = (float *)malloc((size_t)m->n * 3 * sizeof(float));
    memset(&dd, 0, sizeof dd);
    dd.backend = RAD_BACKEND_CPU;
    dd.flags = flags;
    dd.hooks = *hooks;
    if (x && y && rad_device_create(&dd, &dev) == RAD_OK && rad_device_upload_matrix(dev, m) == RAD_OK) {
        for (i = 0; i < 3 * m->n; ++i) x[i] = (float)(bench_lcg_next(&seed) & 0xFFFF) / 65536.0f;
        for (r = 0; r < 3; ++r) rad_device_relight(dev, x, (size_t)m->n * 3, y, (size_t)m->n * 3);
        for (r = 0; r < reps; ++r) {
            double t0 = bench_now_s();
            if (rad_device_relight(dev, x, (size_t)m->n * 3, y, (size_t)m->n * 3) != RAD_OK) break;
            t[r] = bench_now_s() - t0;
        }
        if (r == reps) {
            /* the best run: the machine's capability, not its load */
            med = t[0];
            for (r = 1; r < reps; ++r)
                if (t[r] < med) med = t[r];
        }
    }
    rad_device_destroy(dev);
    free(x);
    free(y);
    return med;
}

void bench_measure_limits(bench_ctx *cx)
{
    bench_limits *l = &cx->lim;
    rad_matrix m;
    int one = 1;
    uint32_t sz;
    double tmp;
    memset(l, 0, sizeof *l);
    l->bw_bytes = cx->o.bw_bytes;
    if (measure_bandwidth(l, cx->threads, cx->o.quick ? 4 : 7) < 0) l->bw_gbs = l->bw_median_gbs = l->bw1_gbs = NAN;
    l->fma_gflops = measure_fma(cx->threads, &l->fma_kind);
    l->fma1_gflops = cx->threads > 1 ? measure_fma(one, &l->fma_kind) : l->fma_gflops;
    /* float S multiply on a matrix that stays in cache (3 planes of 512^2 floats = 3 MiB) */
    {
        uint32_t n = 512, seed = 1;
        size_t k, nn = (size_t)n * n;
        float *s = (float *)malloc(nn * 3 * sizeof(float));
        l->float_n = n;
        l->float_gflops = NAN;
        if (s) {
            for (k = 0; k < nn * 3; ++k) s[k] = (float)(bench_lcg_next(&seed) & 0xFFFF) * 1e-9f;
            memset(&m, 0, sizeof m);
            m.kind = RAD_MATRIX_RGB_F32;
            m.n = n;
            m.rgb[0] = s;
            m.rgb[1] = s + nn;
            m.rgb[2] = s + 2 * nn;
            tmp = time_cpu_relight(&cx->hooks, &m, 0, 51);
            l->float_gflops = 6.0 * (double)nn / tmp / 1e9;
            free(s);
        }
    }
    /* BC1 multiply on matrices whose blocks stay in cache (2048^2 and 4096^2 texels: 2 and 8
     * MiB of blocks; the larger one amortises the per-multiply work, the best rate counts) */
    l->bc1_gtexels = NAN;
    for (sz = 2048; sz <= 4096; sz *= 2) {
        uint32_t n = sz, seed = 3, i;
        size_t nb = (size_t)(n / 4) * (n / 4), k;
        uint8_t *blocks = (uint8_t *)malloc(nb * 8);
        uint32_t *perm = (uint32_t *)malloc(n * sizeof(uint32_t));
        if (blocks && perm) {
            for (k = 0; k < nb * 8; ++k) blocks[k] = (uint8_t)bench_lcg_next(&seed);
            for (i = 0; i < n; ++i) perm[i] = i;
            memset(&m, 0, sizeof m);
            m.kind = RAD_MATRIX_BC1;
            m.n = n;
            m.n4 = n;
            m.blocks = blocks;
            m.block_bytes = nb * 8;
            m.perm = perm;
            m.shift = 8.0f;
            m.log_ref[0] = m.log_ref[1] = m.log_ref[2] = 0.01f;
            m.zero_level = 8;
            tmp = time_cpu_relight(&cx->hooks, &m, 0, 31);
            if (!(l->bc1_gtexels >= (double)n * n / tmp / 1e9)) {
                l->bc1_gtexels = (double)n * n / tmp / 1e9;
                l->bc1_n = n;
            }
        }
        free(blocks);
        free(perm);
    }
}
