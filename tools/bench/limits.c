/* limits.c - the machine's measured limits that each time is shown against: streaming read
 * bandwidth, FMA peak, and the CPU backend's float and BC1 multiply rates on cache-resident
 * matrices. */
#include "bench_int.h"
#include "threads.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define BENCH_X86 1
#endif

typedef struct bw_job {
    const uint64_t *buf;
    size_t chunk_words;
    uint64_t *part;
} bw_job;

/* XOR of 8 independent streams: integer ops, so no floating-point reassociation limits it;
 * the loads are the whole cost. */
static void bw_task(void *vctx, size_t begin, size_t end)
{
    bw_job *j = (bw_job *)vctx;
    size_t c;
    for (c = begin; c < end; ++c) {
        const uint64_t *p = j->buf + c * j->chunk_words;
        uint64_t a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;
        size_t i;
        for (i = 0; i + 8 <= j->chunk_words; i += 8) {
            a0 ^= p[i];
            a1 ^= p[i + 1];
            a2 ^= p[i + 2];
            a3 ^= p[i + 3];
            a4 ^= p[i + 4];
            a5 ^= p[i + 5];
            a6 ^= p[i + 6];
            a7 ^= p[i + 7];
        }
        j->part[c] = a0 ^ a1 ^ a2 ^ a3 ^ a4 ^ a5 ^ a6 ^ a7;
    }
}

static int measure_bandwidth(size_t bytes, int threads, int reps, double *best, double *median)
{
    const size_t chunk = (size_t)1 << 20;
    size_t nchunks = bytes / chunk, i;
    uint64_t *buf, *part, sink = 0;
    double t[16];
    bw_job j;
    int r;
    if (nchunks < 1) nchunks = 1;
    if (reps > 16) reps = 16;
    buf = (uint64_t *)malloc(nchunks * chunk);
    part = (uint64_t *)calloc(nchunks, sizeof(uint64_t));
    if (!buf || !part) {
        free(buf);
        free(part);
        return -1;
    }
    for (i = 0; i < nchunks * chunk / 8; ++i) buf[i] = (uint64_t)i * 0x9E3779B97F4A7C15ull;
    j.buf = buf;
    j.chunk_words = chunk / 8;
    j.part = part;
    for (r = 0; r < reps; ++r) {
        double t0 = bench_now_s();
        rad_threads_parallel_for(bw_task, &j, nchunks, &threads);
        t[r] = bench_now_s() - t0;
        for (i = 0; i < nchunks; ++i) sink ^= part[i];
    }
    qsort(t, (size_t)reps, sizeof(double), bench_cmp_double);
    *best = (double)(nchunks * chunk) / t[0] / 1e9;
    *median = (double)(nchunks * chunk) / t[reps / 2] / 1e9;
    free(buf);
    free(part);
    return sink == 0x1234567u ? 1 : 0; /* uses the sum so the loads cannot be dropped */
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
        if (j->avx) {
            j->out[t & 255] = fma_loop_avx2(j->iters);
            continue;
        }
#endif
        j->out[t & 255] = fma_loop_scalar(j->iters);
    }
}

static double measure_fma(int threads, const char **kind)
{
    fma_job j;
    double t0, t, best = 0.0;
    size_t tasks = (size_t)threads * 4;
    int r;
    memset(&j, 0, sizeof j);
#ifdef BENCH_X86
    __builtin_cpu_init();
    j.avx = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
    *kind = j.avx ? "AVX2 FMA, 8 lanes" : "scalar multiply-add";
    j.iters = j.avx ? 2000000 : 500000;
    for (r = 0; r < 3; ++r) {
        double flops;
        t0 = bench_now_s();
        rad_threads_parallel_for(fma_task, &j, tasks, &threads);
        t = bench_now_s() - t0;
        flops = (double)tasks * (double)j.iters * 10.0 * 2.0 * (j.avx ? 8.0 : 1.0);
        if (flops / t / 1e9 > best) best = flops / t / 1e9;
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
    if (measure_bandwidth(l->bw_bytes, cx->threads, cx->o.quick ? 4 : 7, &l->bw_gbs, &l->bw_median_gbs) < 0) {
        l->bw_gbs = l->bw_median_gbs = NAN;
    }
    if (measure_bandwidth(l->bw_bytes, one, cx->o.quick ? 3 : 5, &l->bw1_gbs, &tmp) < 0) l->bw1_gbs = NAN;
    l->fma_gflops = measure_fma(cx->threads, &l->fma_kind);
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
