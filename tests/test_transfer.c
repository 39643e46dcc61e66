/* test_transfer.c - dense linear algebra (rad/linalg.c) and the transfer matrix
 * (rad/transfer.c): products, LU solves, spectral-radius bounds, S_k by doubling, the exact
 * infinite sum, the naive k-bounce reference, error paths, and timings of the products.
 * Build it once with and once without -DRAD_HAVE_BLAS=1: every check compares against an
 * independent double reference computed here, so both paths are held to the same numbers. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include "internal.h"
#include "helpers.h"
#include "test.h"
#include "threads.h"

#if defined(RAD_HAVE_BLAS) && RAD_HAVE_BLAS
#define PATH_NAME "blas"
#else
#define PATH_NAME "fallback"
#endif

/* ------------------------------------------------------------ helpers */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double urand(void) /* [0,1) */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static int g_threads = 2;

/* Counting allocator that can fail the N-th allocation. */
typedef struct count_alloc {
    long live, calls, fail_at; /* fail_at < 0: never */
} count_alloc;
static void *ca_alloc(size_t size, void *user)
{
    count_alloc *c = (count_alloc *)user;
    void *p;
    if (c->fail_at >= 0 && c->calls++ == c->fail_at) return NULL;
    if (c->fail_at < 0) c->calls++;
    p = malloc(size);
    if (p) c->live++;
    return p;
}
static void ca_free(void *ptr, void *user)
{
    count_alloc *c = (count_alloc *)user;
    if (ptr) c->live--;
    free(ptr);
}

static double *dalloc(size_t count)
{
    double *p = (double *)calloc(count ? count : 1, sizeof(double));
    if (!p) { printf("FAIL test_transfer: out of memory in the test\n"); exit(1); }
    return p;
}
static float *falloc(size_t count)
{
    float *p = (float *)calloc(count ? count : 1, sizeof(float));
    if (!p) { printf("FAIL test_transfer: out of memory in the test\n"); exit(1); }
    return p;
}

static void naive_gemm(uint32_t n, const double *A, const double *B, double *C)
{
    uint32_t i, j, k;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            long double s = 0.0L;
            for (k = 0; k < n; ++k) s += (long double)A[(size_t)i * n + k] * B[(size_t)k * n + j];
            C[(size_t)i * n + j] = (double)s;
        }
}

/* Random non-negative F (zero diagonal) with row sums in [smin, smax]. */
static void random_f(uint32_t n, float *F, double smin, double smax)
{
    uint32_t i, j;
    for (i = 0; i < n; ++i) {
        double s = 0.0, target = smin + (smax - smin) * urand();
        for (j = 0; j < n; ++j) {
            double v = (i == j) ? 0.0 : urand();
            F[(size_t)i * n + j] = (float)v;
            s += v;
        }
        for (j = 0; j < n; ++j) F[(size_t)i * n + j] = (float)(F[(size_t)i * n + j] * target / s);
    }
}

/* Exactly stochastic F: entries m/2^20 with integer m summing to 2^20 per row (exact in
 * float and in double sums). Zero diagonal. */
static void stochastic_f(uint32_t n, float *F)
{
    const double unit = 1.0 / 1048576.0;
    uint32_t i, j;
    for (i = 0; i < n; ++i) {
        long left = 1048576, m;
        uint32_t last = (i == n - 1) ? n - 2 : n - 1;
        for (j = 0; j < n; ++j) {
            F[(size_t)i * n + j] = 0.0f;
            if (j == i || j == last) continue;
            m = (long)(urand() * 1.8 * 1048576.0 / n);
            if (m > left) m = left;
            left -= m;
            F[(size_t)i * n + j] = (float)(m * unit);
        }
        F[(size_t)i * n + last] = (float)(left * unit);
    }
}

static void build_a(uint32_t n, const float *F, const float *rho, int c, double *A)
{
    size_t i, j;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) A[i * n + j] = (double)F[i * n + j] * rho[3 * j + (size_t)c];
}

/* Explicit sum of k powers of A (double, naive products). */
static void explicit_sum(uint32_t n, const double *A, uint32_t k, double *S)
{
    size_t nn = (size_t)n * n, i;
    double *P = dalloc(nn), *T = dalloc(nn);
    uint32_t p;
    memcpy(P, A, nn * sizeof(double));
    memcpy(S, A, nn * sizeof(double));
    for (p = 2; p <= k; ++p) {
        naive_gemm(n, P, A, T);
        memcpy(P, T, nn * sizeof(double));
        for (i = 0; i < nn; ++i) S[i] += P[i];
    }
    free(P);
    free(T);
}

static double max_rel_err_f(size_t count, const float *a, const double *ref)
{
    double mx = 0.0, scale = 0.0;
    size_t i;
    for (i = 0; i < count; ++i) if (fabs(ref[i]) > scale) scale = fabs(ref[i]);
    for (i = 0; i < count; ++i) {
        double d = fabs((double)a[i] - ref[i]) / fmax(fabs(ref[i]), 1e-3 * scale);
        if (d > mx) mx = d;
    }
    return mx;
}

static rad_result transfer(uint32_t n, const float *F, const float *rho, uint32_t k, float *S[3])
{
    return rad__transfer_matrix(NULL, n, F, rho, k, S, NULL, NULL);
}

/* ------------------------------------------------------------ gemm */
static void test_gemm(void)
{
    static const uint32_t sizes[] = {1, 3, 8, 37, 64, 100, 257};
    size_t s;
    rad_hooks par;
    memset(&par, 0, sizeof par);
    par.parallel_for = rad_threads_parallel_for;
    par.parallel_user = &g_threads;
    TEST_BEGIN("gemm_vs_triple_loop");
    for (s = 0; s < sizeof sizes / sizeof sizes[0]; ++s) {
        uint32_t n = sizes[s];
        size_t nn = (size_t)n * n, i;
        double *A = dalloc(nn), *B = dalloc(nn), *C = dalloc(nn), *R = dalloc(nn);
        double err = 0.0, scale = 0.0;
        int pass;
        for (i = 0; i < nn; ++i) { A[i] = urand() - 0.3; B[i] = urand() - 0.3; }
        naive_gemm(n, A, B, R);
        for (i = 0; i < nn; ++i) scale = fmax(scale, fabs(R[i]));
        for (pass = 0; pass < 2; ++pass) {
            for (i = 0; i < nn; ++i) C[i] = NAN; /* beta = 0 must not read C */
            rad__gemm_d(pass ? &par : NULL, n, A, B, C);
            err = 0.0;
            for (i = 0; i < nn; ++i) err = fmax(err, fabs(C[i] - R[i]));
            CHECK(err <= 1e-13 * (scale > 0 ? scale : 1) * (n > 1 ? log((double)n) + 1 : 1),
                  "n=%u %s: max abs err %.3g (scale %.3g)", n, pass ? "threaded" : "serial", err,
                  scale);
        }
        free(A); free(B); free(C); free(R);
    }
    TEST_END();
}

/* ------------------------------------------------------------ solve */
static void test_solve(void)
{
    TEST_BEGIN("solve_known_solution");
    {
        static const uint32_t sizes[] = {1, 5, 64, 65, 300};
        static const uint32_t rhs[] = {1, 7, 300};
        size_t s, t;
        for (s = 0; s < sizeof sizes / sizeof sizes[0]; ++s)
            for (t = 0; t < sizeof rhs / sizeof rhs[0]; ++t) {
                uint32_t n = sizes[s], m = rhs[t], i, j, k;
                double *A = dalloc((size_t)n * n), *A0 = dalloc((size_t)n * n);
                double *X = dalloc((size_t)n * m), *B = dalloc((size_t)n * m);
                double err = 0.0, res = 0.0, xs = 0.0, bs = 0.0;
                /* well conditioned, and with a zero diagonal so pivoting is exercised:
                 * a row-permuted diagonally dominant matrix */
                for (i = 0; i < n; ++i)
                    for (j = 0; j < n; ++j) A0[(size_t)i * n + j] = urand() - 0.5;
                for (i = 0; i < n; ++i) {
                    uint32_t col = (i + n / 2) % n;
                    A0[(size_t)i * n + col] += (double)n * (i % 2 ? 1.0 : -1.0);
                    if (n > 1) A0[(size_t)i * n + i] = 0.0;
                }
                if (n == 1) A0[0] = 3.0;
                for (i = 0; i < n * m; ++i) X[i] = urand() * 2.0 - 1.0;
                for (i = 0; i < n; ++i)
                    for (j = 0; j < m; ++j) {
                        long double acc = 0.0L;
                        for (k = 0; k < n; ++k)
                            acc += (long double)A0[(size_t)i * n + k] * X[(size_t)k * m + j];
                        B[(size_t)i * m + j] = (double)acc;
                    }
                memcpy(A, A0, (size_t)n * n * sizeof(double));
                CHECK_RESULT(rad__solve_d(NULL, n, A, m, B), RAD_OK);
                for (i = 0; i < n * m; ++i) {
                    err = fmax(err, fabs(B[i] - X[i]));
                    xs = fmax(xs, fabs(X[i]));
                }
                /* residual of the computed solution, relative to ||A|| ||x|| */
                {
                    double an = 0.0;
                    for (i = 0; i < n; ++i) {
                        double rs = 0.0;
                        for (k = 0; k < n; ++k) rs += fabs(A0[(size_t)i * n + k]);
                        an = fmax(an, rs);
                    }
                    for (i = 0; i < n; ++i)
                        for (j = 0; j < m; ++j) {
                            long double acc = 0.0L, bb = 0.0L;
                            for (k = 0; k < n; ++k) {
                                acc += (long double)A0[(size_t)i * n + k] * B[(size_t)k * m + j];
                                bb += (long double)A0[(size_t)i * n + k] * X[(size_t)k * m + j];
                            }
                            res = fmax(res, fabs((double)(acc - bb)));
                            bs = fmax(bs, fabs((double)bb));
                        }
                    res /= an * xs;
                }
                CHECK(err <= 1e-12 * xs, "n=%u m=%u: max err vs known X %.3g", n, m, err);
                CHECK(res <= 1e-14, "n=%u m=%u: relative residual %.3g", n, m, res);
                (void)bs;
                free(A); free(A0); free(X); free(B);
            }
    }
    TEST_END();

    TEST_BEGIN("solve_singular_and_errors");
    {
        uint32_t n = 50, i, j;
        double *A = dalloc((size_t)n * n), *B = dalloc(n);
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) A[(size_t)i * n + j] = urand();
        for (j = 0; j < n; ++j) A[(size_t)7 * n + j] = A[(size_t)3 * n + j] + A[(size_t)11 * n + j];
        for (i = 0; i < n; ++i) B[i] = 1.0;
        CHECK_RESULT(rad__solve_d(NULL, n, A, 1, B), RAD_ERROR_NOT_CONVERGENT);
        memset(A, 0, (size_t)n * n * sizeof(double));
        CHECK_RESULT(rad__solve_d(NULL, n, A, 1, B), RAD_ERROR_NOT_CONVERGENT);
        /* allocation failure of the pivot array, no leak */
        {
            count_alloc ca = {0, 0, 0};
            rad_hooks h;
            memset(&h, 0, sizeof h);
            h.allocator.alloc = ca_alloc;
            h.allocator.free = ca_free;
            h.allocator.user = &ca;
            for (i = 0; i < n; ++i) A[(size_t)i * n + i] = 2.0;
            CHECK_RESULT(rad__solve_d(&h, n, A, 1, B), RAD_ERROR_OUT_OF_MEMORY);
            CHECK(ca.live == 0, "leaked %ld blocks", ca.live);
            ca.fail_at = -1;
            CHECK_RESULT(rad__solve_d(&h, n, A, 1, B), RAD_OK);
            CHECK(ca.live == 0, "leaked %ld blocks", ca.live);
            CHECK_NEAR(B[0], 0.5, 1e-15);
        }
        free(A); free(B);
    }
    TEST_END();
}

/* ------------------------------------------------------------ spectral radius */
static void check_sr(const char *what, uint32_t n, const float *F, const float *rho, int c,
                     double truth, double gap)
{
    double lo = -1, up = -1;
    CHECK_RESULT(rad__spectral_radius(NULL, n, F, rho, c, &lo, &up), RAD_OK);
    CHECK(lo <= truth * (1 + 1e-12) + 1e-15 && truth <= up * (1 + 1e-12) + 1e-15,
          "%s: bounds [%.12g, %.12g] do not bracket %.12g", what, lo, up, truth);
    CHECK(up - lo <= gap, "%s: gap %.3g (bounds [%.12g, %.12g], true %.12g)", what, up - lo, lo,
          up, truth);
}

static void test_spectral_radius(void)
{
    TEST_BEGIN("spectral_radius_bounds");
    {
        uint32_t n = 60, i, j;
        size_t nn = (size_t)n * n;
        float *F = falloc(nn), *rho = falloc(3 * (size_t)n);
        double *d = dalloc(n);
        /* constant matrix c/n * ones: rho = c exactly */
        for (i = 0; i < nn; ++i) F[i] = (float)(0.8 / n);
        for (i = 0; i < 3 * n; ++i) rho[i] = 1.0f;
        check_sr("constant", n, F, rho, 0, (double)(float)(0.8 / n) * n, 1e-6);
        /* similarity D^-1 K D of a matrix K with constant row sums c: Perron root c, but the
         * Perron vector is not constant */
        for (i = 0; i < n; ++i) d[i] = 0.2 + urand();
        {
            double *K = dalloc(nn), c = 0.7;
            for (i = 0; i < n; ++i) {
                double s = 0.0;
                for (j = 0; j < n; ++j) s += (K[(size_t)i * n + j] = urand());
                for (j = 0; j < n; ++j) K[(size_t)i * n + j] *= c / s;
            }
            /* F = D^-1 K D with rho = 1; the float rounding perturbs the root by ~1e-7 */
            for (i = 0; i < n; ++i)
                for (j = 0; j < n; ++j)
                    F[(size_t)i * n + j] = (float)(K[(size_t)i * n + j] * d[j] / d[i]);
            /* truth: power iteration in double on the rounded F (K is positive: converges) */
            {
                double *x = dalloc(n), *y = dalloc(n), lam = 0.0;
                int it;
                for (i = 0; i < n; ++i) x[i] = 1.0;
                for (it = 0; it < 2000; ++it) {
                    double mx = 0.0;
                    for (i = 0; i < n; ++i) {
                        double s = 0.0;
                        for (j = 0; j < n; ++j) s += (double)F[(size_t)i * n + j] * x[j];
                        y[i] = s;
                        mx = fmax(mx, s);
                    }
                    lam = mx;
                    for (i = 0; i < n; ++i) x[i] = y[i] / mx;
                }
                CHECK_NEAR(lam, c, 1e-6);
                check_sr("similar_to_constant_rows", n, F, rho, 1, lam, 1e-6);
                free(x); free(y);
            }
            free(K);
        }
        /* bipartite (two facing walls): eigenvalues +-r, plain power iteration oscillates.
         * K with constant row sums 0.6 between the two halves only, then D similarity. */
        for (i = 0; i < nn; ++i) F[i] = 0.0f;
        for (i = 0; i < n; ++i) {
            double s = 0.0, v[60];
            for (j = 0; j < n; ++j) {
                v[j] = ((i < n / 2) != (j < n / 2)) ? urand() : 0.0;
                s += v[j];
            }
            for (j = 0; j < n; ++j) F[(size_t)i * n + j] = (float)(v[j] * 0.6 / s * d[j] / d[i]);
        }
        {
            /* truth from the squared matrix (primitive on each half) by power iteration */
            double *x = dalloc(n), *y = dalloc(n), *z = dalloc(n), lam2 = 0.0;
            int it;
            for (i = 0; i < n; ++i) x[i] = 1.0;
            for (it = 0; it < 2000; ++it) {
                double mx = 0.0;
                for (i = 0; i < n; ++i) {
                    double s = 0.0;
                    for (j = 0; j < n; ++j) s += (double)F[(size_t)i * n + j] * x[j];
                    y[i] = s;
                }
                for (i = 0; i < n; ++i) {
                    double s = 0.0;
                    for (j = 0; j < n; ++j) s += (double)F[(size_t)i * n + j] * y[j];
                    z[i] = s;
                    mx = fmax(mx, s);
                }
                lam2 = mx;
                for (i = 0; i < n; ++i) x[i] = z[i] / mx;
            }
            CHECK_NEAR(sqrt(lam2), 0.6, 1e-6);
            check_sr("bipartite", n, F, rho, 2, sqrt(lam2), 1e-6);
            free(x); free(y); free(z);
        }
        /* reducible: block diagonal 0.9 (constant block) and 0.3, a patch that sees nothing
         * (zero row), a patch nobody sees, and a black patch (rho = 0: zero column) */
        for (i = 0; i < nn; ++i) F[i] = 0.0f;
        for (i = 0; i < 20; ++i)
            for (j = 0; j < 20; ++j) F[(size_t)i * n + j] = (float)(0.3 / 20);
        for (i = 20; i < 50; ++i)
            for (j = 20; j < 50; ++j) F[(size_t)i * n + j] = (float)(0.9 / 30 * (0.5 + urand()));
        for (j = 0; j < 50; ++j) F[(size_t)55 * n + j] = 0.01f; /* 55 sees the blocks */
        for (i = 0; i < 50; ++i) F[(size_t)i * n + 56] = 0.01f; /* everybody sees 56 ... */
        for (i = 0; i < 3 * n; ++i) rho[i] = 1.0f;
        rho[3 * 56] = rho[3 * 56 + 1] = rho[3 * 56 + 2] = 0.0f; /* ... which is black */
        {
            /* truth: the 0.9 block alone (rows 20..49), by double power iteration */
            double *x = dalloc(n), *y = dalloc(n), lam = 0.0;
            int it;
            for (i = 0; i < n; ++i) x[i] = 1.0;
            for (it = 0; it < 3000; ++it) {
                double mx = 0.0;
                for (i = 20; i < 50; ++i) {
                    double s = 0.0;
                    for (j = 20; j < 50; ++j) s += (double)F[(size_t)i * n + j] * x[j];
                    y[i] = s;
                    mx = fmax(mx, s);
                }
                lam = mx;
                for (i = 20; i < 50; ++i) x[i] = y[i] / mx;
            }
            check_sr("reducible_zero_rows", n, F, rho, 0, lam, 1e-6);
            /* the dominant block upstream of a transient one */
            for (i = 0; i < 20; ++i) F[(size_t)i * n + 30] = 0.2f;
            check_sr("reducible_coupled", n, F, rho, 0, lam, 1e-6);
            /* and the dominant block upstream: one of its patches sees the weak block */
            for (i = 0; i < 20; ++i) F[(size_t)i * n + 30] = 0.0f;
            F[(size_t)25 * n + 5] = 0.2f;
            check_sr("reducible_upstream", n, F, rho, 0, lam, 1e-6);
            free(x); free(y);
        }
        /* A = 0 */
        for (i = 0; i < 3 * n; ++i) rho[i] = 0.0f;
        check_sr("zero", n, F, rho, 1, 0.0, 0.0);
        /* argument errors */
        {
            double lo, up;
            CHECK_RESULT(rad__spectral_radius(NULL, n, F, rho, 3, &lo, &up), RAD_ERROR_INVALID_ARGUMENT);
            CHECK_RESULT(rad__spectral_radius(NULL, n, F, rho, 0, NULL, &up), RAD_ERROR_INVALID_ARGUMENT);
            rho[5] = -0.5f;
            CHECK_RESULT(rad__spectral_radius(NULL, n, F, rho, 0, &lo, &up), RAD_ERROR_INVALID_ARGUMENT);
        }
        free(F); free(rho); free(d);
    }
    TEST_END();
}

/* ------------------------------------------------------------ transfer */
static void test_doubling(void)
{
    static const uint32_t ks[] = {1, 2, 3, 5, 8, 13};
    uint32_t n = 40, i;
    size_t nn = (size_t)n * n, t;
    float *F = falloc(nn), *rho = falloc(3 * (size_t)n), *S[3];
    double *A = dalloc(nn), *R = dalloc(nn);
    int c;
    random_f(n, F, 0.6, 0.95);
    for (i = 0; i < 3 * n; ++i) rho[i] = (float)(0.2 + 0.75 * urand());
    for (c = 0; c < 3; ++c) S[c] = falloc(nn);
    TEST_BEGIN("doubling_equals_explicit_sum");
    for (t = 0; t < sizeof ks / sizeof ks[0]; ++t) {
        CHECK_RESULT(transfer(n, F, rho, ks[t], S), RAD_OK);
        for (c = 0; c < 3; ++c) {
            double e;
            build_a(n, F, rho, c, A);
            explicit_sum(n, A, ks[t], R);
            e = max_rel_err_f(nn, S[c], R);
            CHECK(e <= 1e-6, "k=%u channel %d: max rel err %.3g", ks[t], c, e);
        }
    }
    TEST_END();

    TEST_BEGIN("naive_bounces_equals_S_k_x");
    {
        static const uint32_t kn[] = {1, 2, 5, 13};
        float *x = falloc(3 * (size_t)n);
        double *y = dalloc(3 * (size_t)n);
        for (i = 0; i < 3 * n; ++i) x[i] = (float)urand();
        for (t = 0; t < sizeof kn / sizeof kn[0]; ++t) {
            double e = 0.0, sc = 0.0;
            CHECK_RESULT(transfer(n, F, rho, kn[t], S), RAD_OK);
            CHECK_RESULT(rad__naive_bounces(NULL, n, F, rho, kn[t], x, y), RAD_OK);
            for (i = 0; i < n; ++i)
                for (c = 0; c < 3; ++c) {
                    double s = 0.0;
                    uint32_t j;
                    for (j = 0; j < n; ++j) s += (double)S[c][(size_t)i * n + j] * x[3 * j + c];
                    e = fmax(e, fabs(s - y[3 * i + c]) / fabs(s));
                    sc = fmax(sc, s);
                }
            CHECK(e <= 1e-5, "k=%u: max rel err %.3g", kn[t], e);
        }
        /* heap scratch path (n > 512) against the explicit double powers */
        {
            uint32_t n2 = 600, k = 3, j;
            size_t nn2 = (size_t)n2 * n2;
            float *F2 = falloc(nn2), *r2 = falloc(3 * (size_t)n2), *x2 = falloc(3 * (size_t)n2);
            double *y2 = dalloc(3 * (size_t)n2), *v = dalloc(n2), *w = dalloc(n2), *acc = dalloc(n2);
            double e2 = 0.0;
            uint32_t b;
            random_f(n2, F2, 0.5, 0.9);
            for (i = 0; i < 3 * n2; ++i) { r2[i] = (float)urand(); x2[i] = (float)urand(); }
            CHECK_RESULT(rad__naive_bounces(NULL, n2, F2, r2, k, x2, y2), RAD_OK);
            for (c = 0; c < 3; ++c) {
                for (i = 0; i < n2; ++i) { v[i] = x2[3 * i + c]; acc[i] = 0.0; }
                for (b = 0; b < k; ++b) {
                    for (i = 0; i < n2; ++i) {
                        double s = 0.0;
                        for (j = 0; j < n2; ++j)
                            s += (double)F2[(size_t)i * n2 + j] * r2[3 * j + c] * v[j];
                        w[i] = s;
                    }
                    for (i = 0; i < n2; ++i) { v[i] = w[i]; acc[i] += w[i]; }
                }
                for (i = 0; i < n2; ++i) e2 = fmax(e2, fabs(acc[i] - y2[3 * i + c]) / acc[i]);
            }
            CHECK(e2 <= 1e-12, "n=600 k=3: max rel err %.3g", e2);
            free(F2); free(r2); free(x2); free(y2); free(v); free(w); free(acc);
        }
        free(x); free(y);
    }
    TEST_END();

    TEST_BEGIN("rho_zero_gives_zero");
    {
        static const uint32_t kz[] = {1, 2, 7, RAD_BOUNCES_INFINITE};
        float *z = falloc(3 * (size_t)n);
        for (t = 0; t < sizeof kz / sizeof kz[0]; ++t) {
            size_t bad = 0;
            for (c = 0; c < 3; ++c)
                for (i = 0; i < nn; ++i) S[c][i] = 1.0f;
            CHECK_RESULT(transfer(n, F, z, kz[t], S), RAD_OK);
            for (c = 0; c < 3; ++c)
                for (i = 0; i < nn; ++i) bad += S[c][i] != 0.0f;
            CHECK(bad == 0, "k=%u: %zu non-zero entries", kz[t], bad);
        }
        free(z);
    }
    TEST_END();

    for (c = 0; c < 3; ++c) free(S[c]);
    free(F); free(rho); free(A); free(R);
}

static void test_convergence(void)
{
    uint32_t n = 48, i, j;
    size_t nn = (size_t)n * n;
    float *F = falloc(nn), *rho = falloc(3 * (size_t)n), *S[3], *Sk[3];
    int c;
    for (c = 0; c < 3; ++c) { S[c] = falloc(nn); Sk[c] = falloc(nn); }
    random_f(n, F, 0.9, 0.9);
    for (i = 0; i < n; ++i) {
        rho[3 * i] = 0.9f;
        rho[3 * i + 1] = (float)(0.6 + 0.3 * urand());
        rho[3 * i + 2] = (float)(0.5 + 0.2 * urand());
    }
    TEST_BEGIN("S_k_converges_like_rho_pow_k");
    CHECK_RESULT(transfer(n, F, rho, RAD_BOUNCES_INFINITE, S), RAD_OK);
    for (c = 0; c < 3; ++c) {
        double lo, up, rr, e[16];
        uint32_t k;
        int bad = 0;
        CHECK_RESULT(rad__spectral_radius(NULL, n, F, rho, c, &lo, &up), RAD_OK);
        rr = 0.5 * (lo + up);
        for (k = 4; k < 16; ++k) {
            double s = 0.0;
            CHECK_RESULT(transfer(n, F, rho, k, Sk), RAD_OK);
            for (i = 0; i < nn; ++i) {
                double d = (double)S[c][i] - Sk[c][i];
                s += d * d;
            }
            e[k] = sqrt(s);
        }
        for (k = 5; k < 16; ++k) {
            double ratio = e[k] / e[k - 1];
            if (e[k] < 1e-5 * e[4]) break; /* float noise of S would dominate */
            if (fabs(ratio - rr) > 0.1 * rr) {
                bad = 1;
                printf("  channel %d: e_%u / e_%u = %.4f vs rho %.4f\n", c, k, k - 1, ratio, rr);
            }
        }
        CHECK(!bad, "channel %d: error ratios do not match rho(A) = %.5f", c, rr);
        printf("  channel %d: rho(A) in [%.7f, %.7f], e_15/e_14 = %.5f, e_15 = %.3g\n", c, lo, up,
               e[15] / e[14], e[15]);
    }
    TEST_END();

    TEST_BEGIN("closed_room_rho_1_not_convergent");
    stochastic_f(n, F);
    {
        double lo, up;
        for (i = 0; i < 3 * n; ++i) rho[i] = 1.0f;
        CHECK_RESULT(rad__spectral_radius(NULL, n, F, rho, 0, &lo, &up), RAD_OK);
        CHECK(lo >= 1.0 - 1e-12 && up <= 1.0 + 1e-12, "bounds [%.15g, %.15g]", lo, up);
        CHECK_RESULT(transfer(n, F, rho, RAD_BOUNCES_INFINITE, S), RAD_ERROR_NOT_CONVERGENT);
        /* finite k works: rows of A^i sum to 1, so S_k 1 = k */
        CHECK_RESULT(transfer(n, F, rho, 6, S), RAD_OK);
        for (c = 0; c < 3; ++c)
            for (i = 0; i < n; ++i) {
                double s = 0.0;
                for (j = 0; j < n; ++j) s += S[c][(size_t)i * n + j];
                CHECK_REL(s, 6.0, 1e-6);
            }
        /* one channel at 1, the others below: still refused */
        for (i = 0; i < n; ++i) rho[3 * i + 1] = rho[3 * i + 2] = 0.5f;
        CHECK_RESULT(transfer(n, F, rho, RAD_BOUNCES_INFINITE, S), RAD_ERROR_NOT_CONVERGENT);
    }
    TEST_END();

    TEST_BEGIN("closed_room_rho_0.99_stable");
    {
        /* condition of I - A: ||I - A||_inf <= 1 + 0.99 and ||(I - A)^-1||_inf = 1/(1-0.99)
         * (rows of the non-negative inverse sum to 1/(1 - rho)), so kappa_inf ~ 100..199 */
        double kappa, na = 0.0, ninv = 0.0, emax = 0.0;
        for (i = 0; i < n; ++i) rho[3 * i] = rho[3 * i + 1] = rho[3 * i + 2] = 0.99f;
        CHECK_RESULT(transfer(n, F, rho, RAD_BOUNCES_INFINITE, S), RAD_OK);
        /* long series: 0.99^8192 ~ 1e-36, far below float precision */
        CHECK_RESULT(transfer(n, F, rho, 8192, Sk), RAD_OK);
        for (c = 0; c < 3; ++c)
            for (i = 0; i < nn; ++i) {
                double a = S[c][i], b = Sk[c][i];
                emax = fmax(emax, fabs(a - b) / fmax(fabs(b), 1e-30));
            }
        CHECK(emax <= 1e-5, "exact vs 8192-term series: max rel err %.3g", emax);
        for (i = 0; i < n; ++i) {
            double ra = 1.0, ri = 1.0;
            for (j = 0; j < n; ++j) {
                ra += (double)F[(size_t)i * n + j] * 0.99f;
                ri += S[0][(size_t)i * n + j]; /* (I - A)^-1 = I + S */
            }
            na = fmax(na, ra);
            ninv = fmax(ninv, ri);
        }
        kappa = na * ninv;
        CHECK_REL(ninv, 1.0 / (1.0 - (double)0.99f), 1e-5);
        CHECK(kappa >= 99.0 && kappa <= 200.0, "kappa_inf = %.3g", kappa);
        /* the same in double: rad__solve_d on (I - A) X = A against a 2^13-term series
         * summed here by naive doubling; expected error ~ kappa * eps ~ 2e-14 */
        {
            double *Ad = dalloc(nn), *M = dalloc(nn), *X = dalloc(nn), *Ss = dalloc(nn);
            double *P = dalloc(nn), *T = dalloc(nn), ed = 0.0, sc = 0.0;
            int d;
            build_a(n, F, rho, 0, Ad);
            for (i = 0; i < nn; ++i) { X[i] = Ad[i]; M[i] = -Ad[i]; }
            for (i = 0; i < n; ++i) M[(size_t)i * n + i] += 1.0;
            CHECK_RESULT(rad__solve_d(NULL, n, M, n, X), RAD_OK);
            memcpy(Ss, Ad, nn * sizeof(double));
            memcpy(P, Ad, nn * sizeof(double));
            for (d = 0; d < 13; ++d) { /* S_2m = S_m + P S_m, P_2m = P^2 */
                naive_gemm(n, P, Ss, T);
                for (i = 0; i < nn; ++i) Ss[i] += T[i];
                naive_gemm(n, P, P, T);
                memcpy(P, T, nn * sizeof(double));
            }
            for (i = 0; i < nn; ++i) {
                ed = fmax(ed, fabs(X[i] - Ss[i]));
                sc = fmax(sc, fabs(Ss[i]));
            }
            CHECK(ed <= 1e-11 * sc, "double exact vs series: max err %.3g (scale %.3g)", ed, sc);
            printf("  rho = 0.99 closed room: kappa_inf(I - A) = %.1f = (1 + rho)/(1 - rho), i.e. ~ 1/(1-0.99);"
                   " double solve vs 8192-term series: rel err %.2g; float S: %.2g\n",
                   kappa, ed / sc, emax);
            free(Ad); free(M); free(X); free(Ss); free(P); free(T);
        }
    }
    TEST_END();

    TEST_BEGIN("white_furnace");
    {
        static const float albedo[] = {0.3f, 0.7f, 0.95f};
        size_t a;
        for (a = 0; a < 3; ++a) {
            double want = (double)albedo[a] / (1.0 - (double)albedo[a]);
            for (i = 0; i < 3 * n; ++i) rho[i] = albedo[a];
            CHECK_RESULT(transfer(n, F, rho, RAD_BOUNCES_INFINITE, S), RAD_OK);
            for (c = 0; c < 3; ++c)
                for (i = 0; i < n; ++i) {
                    double s = 0.0;
                    for (j = 0; j < n; ++j) s += S[c][(size_t)i * n + j];
                    CHECK_REL(s, want, 1e-6);
                }
        }
    }
    TEST_END();

    for (c = 0; c < 3; ++c) { free(S[c]); free(Sk[c]); }
    free(F); free(rho);
}

typedef struct prog_state {
    int calls, cancel_at, bad;
    double last;
} prog_state;
static int prog_cb(const char *stage, double f, void *user)
{
    prog_state *p = (prog_state *)user;
    if (strcmp(stage, "transfer") != 0 || f < 0.0 || f > 1.0 || f < p->last - 1e-12) p->bad = 1;
    p->last = f;
    return ++p->calls == p->cancel_at;
}

static void test_errors(void)
{
    uint32_t n = 70, i;
    size_t nn = (size_t)n * n;
    float *F = falloc(nn), *rho = falloc(3 * (size_t)n), *S[3];
    int c;
    static const uint32_t ks[] = {1, 6, RAD_BOUNCES_INFINITE};
    size_t t;
    for (c = 0; c < 3; ++c) S[c] = falloc(nn);
    random_f(n, F, 0.5, 0.9);
    for (i = 0; i < 3 * n; ++i) rho[i] = (float)(0.8 * urand());
    TEST_BEGIN("transfer_errors_and_progress");
    CHECK_RESULT(transfer(n, F, rho, 0, S), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(transfer(n, NULL, rho, 3, S), RAD_ERROR_INVALID_ARGUMENT);
    F[5] = -1.0f;
    CHECK_RESULT(transfer(n, F, rho, 3, S), RAD_ERROR_INVALID_ARGUMENT);
    F[5] = NAN;
    CHECK_RESULT(transfer(n, F, rho, 3, S), RAD_ERROR_INVALID_ARGUMENT);
    F[5] = 0.0f;
    for (t = 0; t < sizeof ks / sizeof ks[0]; ++t) {
        prog_state p;
        int cut;
        memset(&p, 0, sizeof p);
        p.cancel_at = -1;
        CHECK_RESULT(rad__transfer_matrix(NULL, n, F, rho, ks[t], S, prog_cb, &p), RAD_OK);
        CHECK(!p.bad && p.calls >= 2 && p.last == 1.0, "k=%u: progress calls %d bad %d last %g",
              ks[t], p.calls, p.bad, p.last);
        /* cancel at every possible call, with a counting allocator: no leaks */
        for (cut = 1; cut <= p.calls; ++cut) {
            count_alloc ca = {0, 0, -1};
            rad_hooks h;
            prog_state q;
            memset(&h, 0, sizeof h);
            h.allocator.alloc = ca_alloc;
            h.allocator.free = ca_free;
            h.allocator.user = &ca;
            memset(&q, 0, sizeof q);
            q.cancel_at = cut;
            CHECK_RESULT(rad__transfer_matrix(&h, n, F, rho, ks[t], S, prog_cb, &q), RAD_ERROR_CANCELLED);
            CHECK(ca.live == 0, "k=%u cancel at %d: leaked %ld", ks[t], cut, ca.live);
        }
        /* fail every allocation in turn */
        {
            long fail;
            for (fail = 0; fail < 50; ++fail) {
                count_alloc ca = {0, 0, 0};
                rad_hooks h;
                rad_result r;
                ca.fail_at = fail;
                memset(&h, 0, sizeof h);
                h.allocator.alloc = ca_alloc;
                h.allocator.free = ca_free;
                h.allocator.user = &ca;
                r = rad__transfer_matrix(&h, n, F, rho, ks[t], S, NULL, NULL);
                CHECK(ca.live == 0, "k=%u fail at %ld: leaked %ld", ks[t], fail, ca.live);
                if (r == RAD_OK) break;
                CHECK_RESULT(r, RAD_ERROR_OUT_OF_MEMORY);
            }
        }
    }
    /* threaded hook gives the same S (to rounding) */
    {
        rad_hooks par;
        float *T[3];
        double e = 0.0;
        memset(&par, 0, sizeof par);
        par.parallel_for = rad_threads_parallel_for;
        par.parallel_user = &g_threads;
        for (c = 0; c < 3; ++c) T[c] = falloc(nn);
        CHECK_RESULT(transfer(n, F, rho, RAD_BOUNCES_INFINITE, S), RAD_OK);
        CHECK_RESULT(rad__transfer_matrix(&par, n, F, rho, RAD_BOUNCES_INFINITE, T, NULL, NULL), RAD_OK);
        for (c = 0; c < 3; ++c)
            for (i = 0; i < nn; ++i) e = fmax(e, fabs((double)S[c][i] - T[c][i]) / fmax(S[c][i], 1e-30));
        CHECK(e <= 1e-6, "threaded vs serial: %.3g", e);
        for (c = 0; c < 3; ++c) free(T[c]);
    }
    TEST_END();
    for (c = 0; c < 3; ++c) free(S[c]);
    free(F); free(rho);
}

/* ------------------------------------------------------------ timings */
static void time_products(void)
{
    static const uint32_t sizes[] = {1000, 2000};
    size_t s;
    rad_hooks par;
    memset(&par, 0, sizeof par);
    par.parallel_for = rad_threads_parallel_for;
    par.parallel_user = &g_threads;
    if (getenv("RAD_TEST_NO_TIMING")) {
        TEST_SKIP("timing", "RAD_TEST_NO_TIMING is set");
        return;
    }
    for (s = 0; s < sizeof sizes / sizeof sizes[0]; ++s) {
        uint32_t n = sizes[s];
        size_t nn = (size_t)n * n, i;
        double *A = dalloc(nn), *B = dalloc(nn), *C = dalloc(nn), t0, t1, t2;
        double gf = 2.0 * n * (double)n * n * 1e-9;
        for (i = 0; i < nn; ++i) { A[i] = urand(); B[i] = urand(); }
        int rep;
        double ts = HUGE_VAL, tp = HUGE_VAL; /* best of 2: the timing machine may be noisy */
        for (rep = 0; rep < 2; ++rep) {
            t0 = rad_test_now();
            rad__gemm_d(NULL, n, A, B, C);
            t1 = rad_test_now();
            rad__gemm_d(&par, n, A, B, C);
            t2 = rad_test_now();
            ts = fmin(ts, t1 - t0);
            tp = fmin(tp, t2 - t1);
        }
        printf("TIME gemm %s n=%u: %.3f s (%.2f GFLOP/s) default hooks; %.3f s (%.2f GFLOP/s) with a %d-thread parallel_for%s\n",
               PATH_NAME, n, ts, gf / ts, tp, gf / tp, g_threads,
               strcmp(PATH_NAME, "blas") == 0 ? " (ignored: OpenBLAS runs its own threads)" : "");
        free(A); free(B); free(C);
    }
    {
        uint32_t n = 1000;
        size_t nn = (size_t)n * n, i;
        float *F = falloc(nn), *rho = falloc(3 * (size_t)n), *S[3];
        double t0, t1, t2;
        int c;
        random_f(n, F, 0.5, 0.95);
        for (i = 0; i < 3 * n; ++i) rho[i] = (float)(0.2 + 0.7 * urand());
        for (c = 0; c < 3; ++c) S[c] = falloc(nn);
        t0 = rad_test_now();
        if (rad__transfer_matrix(&par, n, F, rho, RAD_BOUNCES_INFINITE, S, NULL, NULL) != RAD_OK)
            printf("  transfer timing run failed\n");
        t1 = rad_test_now();
        if (rad__transfer_matrix(&par, n, F, rho, 8, S, NULL, NULL) != RAD_OK)
            printf("  transfer timing run failed\n");
        t2 = rad_test_now();
        printf("TIME transfer %s n=%u (3 channels, %d threads): infinite %.3f s, k=8 %.3f s\n",
               PATH_NAME, n, g_threads, t1 - t0, t2 - t1);
        for (c = 0; c < 3; ++c) free(S[c]);
        free(F); free(rho);
    }
}

int main(void)
{
    if (getenv("RAD_TEST_THREADS")) g_threads = atoi(getenv("RAD_TEST_THREADS"));
    printf("test_transfer: %s path\n", PATH_NAME);
    test_gemm();
    test_solve();
    test_spectral_radius();
    test_doubling();
    test_convergence();
    test_errors();
    time_products();
    return TEST_EXIT();
}
