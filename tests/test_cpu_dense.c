/* test_cpu_dense.c - the CPU backend's dense kernels (float S and naive bounces,
 * backends/cpu/cpu_kernels.h): every path (portable C, AVX2 + FMA, AVX-512, whichever this
 * processor runs) against the double reference multiply, on sizes that leave row tails in the
 * padding, in the last row group and across the RAD__CPU_BLOCK column blocks; the error bound
 * the kernels promise (float sums over at most 64 terms per lane, then double); and results that
 * do not depend on the thread count, bit for bit. */
#include "cpu/cpu_kernels.h"
#include "rad.h"
#include "test.h"
#include "threads.h"

#include <float.h>
#include <stdint.h>

static const uint32_t g_sizes[] = {1, 2, 5, 13, 16, 17, 515, 1031};
enum { SIZE_COUNT = sizeof g_sizes / sizeof g_sizes[0] };

/* The promised bound: (RAD__CPU_BLOCK / 8 lanes + 8 roundings) float eps of sum |a_ij x_j|. */
#define DENSE_BOUND ((RAD__CPU_BLOCK / 8 + 8) * (FLT_EPSILON / 2))

static float urand(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (float)(*s >> 8) / 16777216.0f;
}

typedef struct dense_case {
    uint32_t n, bounces;
    float *planes[3], *f, *rho, *x;
    double *ref, *mag; /* reference result, and sum_j |a_ij x_j| per output (float S) */
    rad_matrix m;
} dense_case;

static void case_free(dense_case *dc)
{
    int c;
    for (c = 0; c < 3; ++c) free(dc->planes[c]);
    free(dc->f);
    free(dc->rho);
    free(dc->x);
    free(dc->ref);
    free(dc->mag);
    memset(dc, 0, sizeof *dc);
}

/* Float S with mixed signs and magnitudes over 6 decades (cancellation), or F (non-negative,
 * row sums 0.9) with rho and 3 bounces. */
static int case_make(dense_case *dc, uint32_t n, int naive)
{
    size_t nn = (size_t)n * n, i, j;
    uint32_t s = 12345u + n;
    int c;
    memset(dc, 0, sizeof *dc);
    dc->n = n;
    dc->x = (float *)malloc((size_t)n * 3 * sizeof(float));
    dc->ref = (double *)malloc((size_t)n * 3 * sizeof(double));
    dc->mag = (double *)calloc((size_t)n * 3, sizeof(double));
    if (!dc->x || !dc->ref || !dc->mag) return 0;
    for (i = 0; i < (size_t)n * 3; ++i) dc->x[i] = naive ? urand(&s) : 2.0f * urand(&s) - 0.7f;
    dc->m.n = n;
    if (!naive) {
        for (c = 0; c < 3; ++c) {
            dc->planes[c] = (float *)malloc(nn * sizeof(float));
            if (!dc->planes[c]) return 0;
            for (i = 0; i < nn; ++i) {
                float u = urand(&s);
                dc->planes[c][i] = (2.0f * urand(&s) - 1.0f) * (float)pow(10.0, -6.0 * u);
            }
            dc->m.rgb[c] = dc->planes[c];
        }
        dc->m.kind = RAD_MATRIX_RGB_F32;
        for (i = 0; i < n; ++i)
            for (c = 0; c < 3; ++c)
                for (j = 0; j < n; ++j)
                    dc->mag[3 * i + c] += fabs((double)dc->planes[c][i * n + j] * dc->x[3 * j + c]);
    } else {
        dc->f = (float *)malloc(nn * sizeof(float));
        dc->rho = (float *)malloc((size_t)n * 3 * sizeof(float));
        if (!dc->f || !dc->rho) return 0;
        for (i = 0; i < n; ++i) {
            double sum = 0.0;
            for (j = 0; j < n; ++j) sum += dc->f[i * n + j] = urand(&s) + 1e-3f;
            for (j = 0; j < n; ++j) dc->f[i * n + j] = (float)(0.9 * dc->f[i * n + j] / sum);
        }
        for (i = 0; i < (size_t)n * 3; ++i) dc->rho[i] = 0.2f + 0.7f * urand(&s);
        dc->bounces = 3;
        dc->m.kind = RAD_MATRIX_FORM_FACTORS_F32;
        dc->m.f = dc->f;
        dc->m.rho = dc->rho;
        dc->m.bounces = dc->bounces;
    }
    return rad_matrix_multiply_reference(&dc->m, dc->x, dc->ref) == RAD_OK;
}

/* Worst |y - ref| / allowed over the outputs: float S against DENSE_BOUND sum |a x|; naive
 * (everything non-negative, so sum |a x| = the result) against the bound per bounce plus the
 * rounding of rho o t, compounded over the bounces. */
static double case_excess(const dense_case *dc, const float *y)
{
    double worst = 0.0;
    size_t i;
    for (i = 0; i < (size_t)dc->n * 3; ++i) {
        double allowed = dc->f ? dc->bounces * (DENSE_BOUND + 2 * FLT_EPSILON) * dc->ref[i]
                               : DENSE_BOUND * dc->mag[i] + FLT_MIN;
        double e = fabs((double)y[i] - dc->ref[i]) / allowed;
        if (!(e <= worst)) worst = e; /* NaN counts as the worst */
    }
    return worst;
}

/* Through the public API: the default device (this processor's best kernels) and the portable
 * one, each with 1, 2 and 3 threads (bit-identical results). */
static void device_paths(int naive)
{
    static const uint32_t flags[2] = {0, RAD_DEVICE_PORTABLE};
    char name[128];
    int k, f, t;
    snprintf(name, sizeof name, "cpu %s: default and portable kernels within the bound, any thread count",
             naive ? "naive (F read once per bounce)" : "float S");
    TEST_BEGIN(name);
    for (k = 0; k < SIZE_COUNT; ++k) {
        dense_case dc;
        uint32_t n = g_sizes[k];
        if (!case_make(&dc, n, naive)) {
            CHECK(0, "n = %u: out of memory or reference failed", n);
            case_free(&dc);
            continue;
        }
        for (f = 0; f < 2; ++f) {
            float *y[3];
            rad_device_info info;
            strcpy(info.name, "no device");
            for (t = 0; t < 3; ++t) {
                rad_device_desc dd;
                rad_device *dev = NULL;
                int threads = t + 1;
                y[t] = (float *)malloc((size_t)n * 3 * sizeof(float));
                memset(&dd, 0, sizeof dd);
                dd.backend = RAD_BACKEND_CPU;
                dd.flags = flags[f];
                rad_threads_hooks(&dd.hooks, &threads);
                CHECK_RESULT(rad_device_create(&dd, &dev), RAD_OK);
                if (!dev || !y[t]) continue;
                CHECK_RESULT(rad_device_upload_matrix(dev, &dc.m), RAD_OK);
                CHECK_RESULT(rad_device_relight(dev, dc.x, (size_t)n * 3, y[t], (size_t)n * 3), RAD_OK);
                CHECK_RESULT(rad_device_get_info(dev, &info), RAD_OK);
                rad_device_destroy(dev);
            }
            if (y[0]) {
                double e = case_excess(&dc, y[0]);
                CHECK(e <= 1.0, "n = %u, %s: error %.3g of the bound", n, info.name, e);
                if (n == 1031) printf("  n = %u, %s: worst error %.3f of the bound\n", n, info.name, e);
            }
            for (t = 1; t < 3; ++t)
                CHECK(y[0] && y[t] && memcmp(y[0], y[t], (size_t)n * 3 * sizeof(float)) == 0,
                      "n = %u, %s: %d threads differ from 1", n, info.name, t + 1);
            for (t = 0; t < 3; ++t) free(y[t]);
        }
        case_free(&dc);
    }
    TEST_END();
}

/* Each SIMD level this processor has, called directly (the default device only runs the best
 * one): on rows laid out as the backend lays them out, split into tasks at odd places. */
static void simd_levels(void)
{
    int level, k, top = rad__cpu_simd_level();
    if (top == 0) {
        TEST_SKIP("cpu dense kernels: every SIMD level this processor runs, direct calls",
                  "no SIMD kernels in this build or on this processor");
        return;
    }
    TEST_BEGIN("cpu dense kernels: every SIMD level this processor runs, direct calls");
    for (level = 1; level <= top; ++level)
        for (k = 0; k < SIZE_COUNT; ++k) {
            int naive;
            for (naive = 0; naive < 2; ++naive) {
                dense_case dc;
                uint32_t n = g_sizes[k];
                size_t stride = (n + RAD__CPU_PAD - 1) / RAD__CPU_PAD * RAD__CPU_PAD, i, j, groups, g;
                float *a[3] = {NULL, NULL, NULL}, *x[3] = {NULL, NULL, NULL}, *y = NULL;
                rad__cpu_dense_view v;
                int c, ok = case_make(&dc, n, naive);
                /* one product (naive: the first bounce, y = F (rho o x)) */
                for (c = 0; ok && c < 3; ++c) {
                    a[c] = (float *)calloc((size_t)n * stride, sizeof(float));
                    x[c] = (float *)calloc(stride, sizeof(float));
                    if (!a[c] || !x[c]) ok = 0;
                }
                y = (float *)malloc((size_t)n * 3 * sizeof(float));
                if (!ok || !y) {
                    CHECK(0, "n = %u: out of memory", n);
                } else {
                    dense_case one = dc;
                    double e;
                    for (c = 0; c < 3; ++c) {
                        const float *src = naive ? dc.f : dc.planes[c];
                        for (i = 0; i < n; ++i) memcpy(a[c] + i * stride, src + i * n, n * sizeof(float));
                        for (j = 0; j < n; ++j) x[c][j] = naive ? dc.rho[3 * j + c] * dc.x[3 * j + c] : dc.x[3 * j + c];
                    }
                    memset(&v, 0, sizeof v);
                    v.n = n;
                    v.stride = stride;
                    for (c = 0; c < 3; ++c) {
                        v.a[c] = naive ? a[0] : a[c]; /* the same pointer: the shared path */
                        v.x[c] = x[c];
                        v.y[c] = y + c;
                    }
                    v.ystep = 3;
                    v.simd = level;
                    groups = (n + RAD__CPU_ROWS - 1) / RAD__CPU_ROWS;
                    for (g = 0; g < groups; g += 3) rad__cpu_dense_rows_simd(&v, g, g + 3 < groups ? g + 3 : groups);
                    if (naive) {
                        /* the reference of one bounce */
                        one.bounces = 1;
                        one.m.bounces = 1;
                        CHECK_RESULT(rad_matrix_multiply_reference(&one.m, dc.x, dc.ref), RAD_OK);
                    }
                    e = case_excess(&one, y);
                    CHECK(e <= 1.0, "level %d, n = %u, %s: error %.3g of the bound", level, n,
                          naive ? "shared F" : "planes", e);
                }
                for (c = 0; c < 3; ++c) {
                    free(a[c]);
                    free(x[c]);
                }
                free(y);
                case_free(&dc);
            }
        }
    TEST_END();
}

int main(void)
{
    device_paths(0);
    device_paths(1);
    simd_levels();
    return TEST_EXIT();
}
