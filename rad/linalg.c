/* linalg.c - dense double-precision linear algebra for the transfer matrix.
 *
 * Two implementations behind one interface:
 *  - RAD_HAVE_BLAS: cblas_dgemm for products, LAPACKE_dgetrf (+ cblas_dtrsm) for solves.
 *  - otherwise a portable C99 fallback: a cache-blocked, register-tiled product
 *    (4 x 8 register tile, packed 8-column B panels on the stack, i-k-j order inside the
 *    tile), parallelised over 2-D tiles of C with rad__parallel_for, and a blocked
 *    right-looking LU with partial pivoting whose trailing updates use that product.
 *
 * Both paths factor the SAME matrix the same way, so they pick the same pivots and agree
 * to rounding: the row-major n x n buffer is, read column-major, the transpose A^T, and
 * both paths run LAPACK's algorithm (dgetrf: partial pivoting by rows) on that column-major
 * view, which avoids LAPACKE's row-major transposition copies (n*n doubles each).
 * With A^T = P L U we have A = U^T L^T P^T; read row-major, the factored buffer holds U^T in
 * its lower triangle (with the diagonal) and L^T (unit diagonal implied) strictly above it.
 * A X = B is then solved with a lower non-unit triangular solve (U^T), an upper unit
 * triangular solve (L^T) and the row interchanges applied to X in reverse order.
 *
 * Pivot rule (both paths): a pivot |u_kk| <= 1e-13 * ||A||_inf (max absolute row sum of the
 * input, computed before factoring) is "numerically zero" -> RAD_ERROR_NOT_CONVERGENT.
 *
 * Besides the internal.h interface this file defines two helpers used by transfer.c
 * (prototypes repeated there): rad__gemm_ex_d (general strided C = alpha A B + beta C)
 * and rad__solve_progress_d (rad__solve_d with a progress/cancel callback).
 */
#include "internal.h"

#include <math.h>
#include <string.h>

#if defined(RAD_HAVE_BLAS) && RAD_HAVE_BLAS
#include <cblas.h>
#include <lapacke.h>
#define RAD__USE_BLAS 1
#else
#define RAD__USE_BLAS 0
#endif

#define RAD__PIVOT_REL 1e-13


/* Max absolute row sum. */
static double rad__norm_inf(uint32_t n, const double *A)
{
    double mx = 0.0;
    size_t i, j;
    int bad = 0;
    for (i = 0; i < n; ++i) {
        const double *row = A + i * (size_t)n;
        double s = 0.0;
        for (j = 0; j < n; ++j) s += fabs(row[j]);
        if (!rad__isfinite(s)) bad = 1;
        else if (s > mx) mx = s;
    }
    return bad ? HUGE_VAL : mx;
}

#if !RAD__USE_BLAS
/* ====================================================================== portable GEMM */
#define RAD__MR 4   /* register tile rows */
#define RAD__NR 8   /* register tile columns */
#define RAD__KC 256 /* depth of one packed B panel (KC x NR doubles = 16 KiB on the stack) */
#define RAD__MC 64  /* rows of C per task tile (A block MC x KC = 128 KiB, stays in L2) */
#define RAD__NC 512 /* columns of C per task tile */

typedef struct rad__gemm_ctx {
    uint32_t m, p, q;
    double alpha, beta;
    const double *A, *B;
    double *C;
    size_t lda, ldb, ldc;
    uint32_t tiles_p; /* tiles along the columns of C */
} rad__gemm_ctx;

/* acc(MR x NR) = sum_k a_r[k] * bp[k][0..NR); a rows given by 4 pointers. */
static void rad__kernel_4x8(uint32_t kc, const double *a0, const double *a1, const double *a2,
                            const double *a3, const double *bp, double acc[RAD__MR][RAD__NR])
{
    double c00 = 0, c01 = 0, c02 = 0, c03 = 0, c04 = 0, c05 = 0, c06 = 0, c07 = 0;
    double c10 = 0, c11 = 0, c12 = 0, c13 = 0, c14 = 0, c15 = 0, c16 = 0, c17 = 0;
    double c20 = 0, c21 = 0, c22 = 0, c23 = 0, c24 = 0, c25 = 0, c26 = 0, c27 = 0;
    double c30 = 0, c31 = 0, c32 = 0, c33 = 0, c34 = 0, c35 = 0, c36 = 0, c37 = 0;
    uint32_t k;
    for (k = 0; k < kc; ++k) {
        const double *b = bp + (size_t)k * RAD__NR;
        double b0 = b[0], b1 = b[1], b2 = b[2], b3 = b[3];
        double b4 = b[4], b5 = b[5], b6 = b[6], b7 = b[7];
        double a;
        a = a0[k];
        c00 += a * b0; c01 += a * b1; c02 += a * b2; c03 += a * b3;
        c04 += a * b4; c05 += a * b5; c06 += a * b6; c07 += a * b7;
        a = a1[k];
        c10 += a * b0; c11 += a * b1; c12 += a * b2; c13 += a * b3;
        c14 += a * b4; c15 += a * b5; c16 += a * b6; c17 += a * b7;
        a = a2[k];
        c20 += a * b0; c21 += a * b1; c22 += a * b2; c23 += a * b3;
        c24 += a * b4; c25 += a * b5; c26 += a * b6; c27 += a * b7;
        a = a3[k];
        c30 += a * b0; c31 += a * b1; c32 += a * b2; c33 += a * b3;
        c34 += a * b4; c35 += a * b5; c36 += a * b6; c37 += a * b7;
    }
    acc[0][0] = c00; acc[0][1] = c01; acc[0][2] = c02; acc[0][3] = c03;
    acc[0][4] = c04; acc[0][5] = c05; acc[0][6] = c06; acc[0][7] = c07;
    acc[1][0] = c10; acc[1][1] = c11; acc[1][2] = c12; acc[1][3] = c13;
    acc[1][4] = c14; acc[1][5] = c15; acc[1][6] = c16; acc[1][7] = c17;
    acc[2][0] = c20; acc[2][1] = c21; acc[2][2] = c22; acc[2][3] = c23;
    acc[2][4] = c24; acc[2][5] = c25; acc[2][6] = c26; acc[2][7] = c27;
    acc[3][0] = c30; acc[3][1] = c31; acc[3][2] = c32; acc[3][3] = c33;
    acc[3][4] = c34; acc[3][5] = c35; acc[3][6] = c36; acc[3][7] = c37;
}

static void rad__gemm_tile(const rad__gemm_ctx *g, uint32_t i0, uint32_t i1, uint32_t j0,
                           uint32_t j1)
{
    double bp[RAD__KC * RAD__NR];
    double acc[RAD__MR][RAD__NR];
    uint32_t i, j, k0, jr, ir, kk;

    /* beta: 0 overwrites (no 0 * NaN), 1 keeps, anything else scales. */
    if (g->beta != 1.0) {
        for (i = i0; i < i1; ++i) {
            double *c = g->C + (size_t)i * g->ldc;
            if (g->beta == 0.0)
                for (j = j0; j < j1; ++j) c[j] = 0.0;
            else
                for (j = j0; j < j1; ++j) c[j] *= g->beta;
        }
    }
    if (g->alpha == 0.0 || g->q == 0) return;

    for (k0 = 0; k0 < g->q; k0 += RAD__KC) {
        uint32_t kc = g->q - k0 < RAD__KC ? g->q - k0 : RAD__KC;
        for (jr = j0; jr < j1; jr += RAD__NR) {
            uint32_t nr = j1 - jr < RAD__NR ? j1 - jr : RAD__NR;
            /* pack B[k0..k0+kc, jr..jr+nr) into bp, zero-padded to NR columns */
            for (kk = 0; kk < kc; ++kk) {
                const double *b = g->B + (size_t)(k0 + kk) * g->ldb + jr;
                double *d = bp + (size_t)kk * RAD__NR;
                if (nr == RAD__NR) {
                    d[0] = b[0]; d[1] = b[1]; d[2] = b[2]; d[3] = b[3];
                    d[4] = b[4]; d[5] = b[5]; d[6] = b[6]; d[7] = b[7];
                } else {
                    for (j = 0; j < nr; ++j) d[j] = b[j];
                    for (; j < RAD__NR; ++j) d[j] = 0.0;
                }
            }
            for (ir = i0; ir < i1; ir += RAD__MR) {
                uint32_t mr = i1 - ir < RAD__MR ? i1 - ir : RAD__MR;
                const double *a[RAD__MR];
                uint32_t r;
                for (r = 0; r < RAD__MR; ++r) {
                    uint32_t row = ir + (r < mr ? r : mr - 1); /* clamp: never stored */
                    a[r] = g->A + (size_t)row * g->lda + k0;
                }
                rad__kernel_4x8(kc, a[0], a[1], a[2], a[3], bp, acc);
                for (r = 0; r < mr; ++r) {
                    double *c = g->C + (size_t)(ir + r) * g->ldc + jr;
                    const double al = g->alpha;
                    if (nr == RAD__NR && al == 1.0) {
                        c[0] += acc[r][0]; c[1] += acc[r][1]; c[2] += acc[r][2];
                        c[3] += acc[r][3]; c[4] += acc[r][4]; c[5] += acc[r][5];
                        c[6] += acc[r][6]; c[7] += acc[r][7];
                    } else {
                        for (j = 0; j < nr; ++j) c[j] += al * acc[r][j];
                    }
                }
            }
        }
    }
}

static void rad__gemm_task(void *ctx, size_t begin, size_t end)
{
    const rad__gemm_ctx *g = (const rad__gemm_ctx *)ctx;
    size_t t;
    for (t = begin; t < end; ++t) {
        uint32_t ti = (uint32_t)(t / g->tiles_p), tj = (uint32_t)(t % g->tiles_p);
        uint32_t i0 = ti * RAD__MC, j0 = tj * RAD__NC;
        uint32_t i1 = g->m - i0 < RAD__MC ? g->m : i0 + RAD__MC;
        uint32_t j1 = g->p - j0 < RAD__NC ? g->p : j0 + RAD__NC;
        rad__gemm_tile(g, i0, i1, j0, j1);
    }
}
#endif /* !RAD__USE_BLAS */

/* C (m x p, ldc) = alpha * A (m x q, lda) * B (q x p, ldb) + beta * C, row-major.
 * C must not overlap A or B. beta == 0 overwrites C without reading it. */
void rad__gemm_ex_d(const rad_hooks *hooks, uint32_t m, uint32_t p, uint32_t q, double alpha,
                    const double *A, size_t lda, const double *B, size_t ldb, double beta,
                    double *C, size_t ldc)
{
    if (m == 0 || p == 0) return;
#if RAD__USE_BLAS
    (void)hooks;
    if (q == 0) {
        uint32_t i, j;
        for (i = 0; i < m; ++i)
            for (j = 0; j < p; ++j)
                C[(size_t)i * ldc + j] = beta == 0.0 ? 0.0 : beta * C[(size_t)i * ldc + j];
        return;
    }
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)m, (int)p, (int)q, alpha, A,
                (int)lda, B, (int)ldb, beta, C, (int)ldc);
#else
    {
        rad__gemm_ctx g;
        size_t tiles_m = ((size_t)m + RAD__MC - 1) / RAD__MC;
        g.m = m; g.p = p; g.q = q;
        g.alpha = alpha; g.beta = beta;
        g.A = A; g.B = B; g.C = C;
        g.lda = lda; g.ldb = ldb; g.ldc = ldc;
        g.tiles_p = (uint32_t)(((size_t)p + RAD__NC - 1) / RAD__NC);
        rad__parallel_for(hooks, rad__gemm_task, &g, tiles_m * g.tiles_p);
    }
#endif
}

void rad__gemm_d(const rad_hooks *hooks, uint32_t n, const double *A, const double *B, double *C)
{
    rad__gemm_ex_d(hooks, n, n, n, 1.0, A, n, B, n, 0.0, C, n);
}

/* ====================================================================== solve */
static int rad__report_progress(const char *stage, rad_progress_fn progress, void *user,
                                double f)
{
    if (!progress) return 0;
    if (f < 0.0) f = 0.0;
    if (f > 1.0) f = 1.0;
    return progress(stage ? stage : "solve", f, user) != 0;
}

#if !RAD__USE_BLAS
#define RAD__NB 64   /* LU / triangular-solve block size */
#define RAD__SW 256  /* columns of B per task in the in-block triangular solves */

/* Unblocked LU with partial pivoting of the column-major panel Ac(k0.., k0..k0+kb), with
 * Ac(i,j) = a[i + j*n]. Row interchanges are applied to all n columns. */
static int rad__lu_panel(uint32_t n, double *a, uint32_t k0, uint32_t kb, uint32_t *ipiv,
                         double tol)
{
    uint32_t k, i, j;
    for (k = k0; k < k0 + kb; ++k) {
        double *col = a + (size_t)k * n;
        uint32_t p = k;
        double best = fabs(col[k]), piv, inv;
        for (i = k + 1; i < n; ++i)
            if (fabs(col[i]) > best) { best = fabs(col[i]); p = i; }
        if (!(best > tol)) return 0; /* also catches NaN */
        ipiv[k] = p;
        if (p != k) {
            for (j = 0; j < n; ++j) {
                double *cj = a + (size_t)j * n, t = cj[k];
                cj[k] = cj[p];
                cj[p] = t;
            }
        }
        piv = col[k];
        inv = 1.0 / piv;
        for (i = k + 1; i < n; ++i) col[i] *= inv;
        /* rank-1 update of the remaining panel columns */
        for (j = k + 1; j < k0 + kb; ++j) {
            double *cj = a + (size_t)j * n;
            double f = cj[k];
            if (f != 0.0)
                for (i = k + 1; i < n; ++i) cj[i] -= col[i] * f;
        }
    }
    return 1;
}

/* Column-major blocked LU (LAPACK dgetrf's right-looking algorithm) of Ac = A^T. */
static rad_result rad__lu_factor(const rad_hooks *hooks, uint32_t n, double *a, uint32_t *ipiv,
                                 double tol, const char *stage, rad_progress_fn progress,
                                 void *user, double f0, double f1)
{
    uint32_t k0;
    for (k0 = 0; k0 < n; k0 += RAD__NB) {
        uint32_t kb = n - k0 < RAD__NB ? n - k0 : RAD__NB;
        uint32_t e = k0 + kb, j, i, l;
        if (!rad__lu_panel(n, a, k0, kb, ipiv, tol)) return RAD_ERROR_NOT_CONVERGENT;
        if (e < n) {
            /* U12 = L11^-1 A12: columns j >= e, rows [k0, e) (unit lower forward subst.) */
            for (j = e; j < n; ++j) {
                double *cj = a + (size_t)j * n;
                for (l = k0; l < e; ++l) {
                    double f = cj[l];
                    const double *cl = a + (size_t)l * n;
                    if (f != 0.0)
                        for (i = l + 1; i < e; ++i) cj[i] -= cl[i] * f;
                }
            }
            /* A22 -= L21 U12 (column-major); row-major view: A22^T -= U12^T L21^T */
            rad__gemm_ex_d(hooks, n - e, n - e, kb, -1.0, a + (size_t)e * n + k0, n,
                           a + (size_t)k0 * n + e, n, 1.0, a + (size_t)e * n + e, n);
        }
        /* LU work from block k0 on is ~ (n - k0)^3: report the cumulative fraction. */
        if (progress) {
            double rem = (double)(n - e) / (double)n;
            if (rad__report_progress(stage, progress, user, f0 + (f1 - f0) * (1.0 - rem * rem * rem)))
                return RAD_ERROR_CANCELLED;
        }
    }
    return RAD_OK;
}

typedef struct rad__trsm_ctx {
    uint32_t n, m, k0, kb;
    const double *a; /* factored buffer, row-major view */
    double *B;
    int lower;       /* 1: U^T block (non-unit, forward), 0: L^T block (unit, backward) */
} rad__trsm_ctx;

/* In-block triangular solve on the block rows [k0, k0+kb) of B, for a range of column
 * chunks (task index = chunk of RAD__SW columns). */
static void rad__trsm_block_task(void *ctx, size_t begin, size_t end)
{
    const rad__trsm_ctx *t = (const rad__trsm_ctx *)ctx;
    size_t ch;
    for (ch = begin; ch < end; ++ch) {
        uint32_t c0 = (uint32_t)ch * RAD__SW;
        uint32_t c1 = t->m - c0 < RAD__SW ? t->m : c0 + RAD__SW;
        uint32_t i, l, j;
        if (t->lower) {
            for (i = t->k0; i < t->k0 + t->kb; ++i) {
                const double *ar = t->a + (size_t)i * t->n;
                double *bi = t->B + (size_t)i * t->m;
                double inv;
                for (l = t->k0; l < i; ++l) {
                    const double f = ar[l];
                    const double *bl = t->B + (size_t)l * t->m;
                    if (f != 0.0)
                        for (j = c0; j < c1; ++j) bi[j] -= f * bl[j];
                }
                inv = 1.0 / ar[i];
                for (j = c0; j < c1; ++j) bi[j] *= inv;
            }
        } else {
            for (i = t->k0 + t->kb; i-- > t->k0;) {
                const double *ar = t->a + (size_t)i * t->n;
                double *bi = t->B + (size_t)i * t->m;
                for (l = i + 1; l < t->k0 + t->kb; ++l) {
                    const double f = ar[l];
                    const double *bl = t->B + (size_t)l * t->m;
                    if (f != 0.0)
                        for (j = c0; j < c1; ++j) bi[j] -= f * bl[j];
                }
            }
        }
    }
}
#endif /* !RAD__USE_BLAS */

rad_result rad__solve_progress_d(const rad_hooks *hooks, uint32_t n, double *A, uint32_t m,
                                 double *B, const char *stage, rad_progress_fn progress,
                                 void *progress_user, double f0, double f1)
{
    double norm, tol;
    size_t nn;
    uint32_t i;
    rad_result r = RAD_OK;
    if (n == 0) return RAD_OK;
    if (!A || (m && !B)) return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__mul_size(n, n, &nn)) return RAD_ERROR_LIMIT;
#if RAD__USE_BLAS
    if (n > 0x7fffffffu || m > 0x7fffffffu) return RAD_ERROR_LIMIT;
#endif
    norm = rad__norm_inf(n, A);
    if (!rad__isfinite(norm)) return RAD_ERROR_NONFINITE;
    tol = RAD__PIVOT_REL * norm;
    if (rad__report_progress(stage, progress, progress_user, f0)) return RAD_ERROR_CANCELLED;
#if RAD__USE_BLAS
    {
        lapack_int *ipiv = (lapack_int *)rad__calloc(hooks, n, sizeof(lapack_int));
        lapack_int info;
        double fm = f0 + (f1 - f0) * 0.25; /* LU is ~1/4 of the work for m = n */
        if (!ipiv) return RAD_ERROR_OUT_OF_MEMORY;
        /* Column-major view of the row-major buffer is A^T: factor A^T = P L U in place. */
        info = LAPACKE_dgetrf(LAPACK_COL_MAJOR, (lapack_int)n, (lapack_int)n, A, (lapack_int)n,
                              ipiv);
        if (info < 0) r = RAD_ERROR_INVALID_ARGUMENT;
        else if (info > 0) r = RAD_ERROR_NOT_CONVERGENT;
        for (i = 0; i < n && !r; ++i)
            if (!(fabs(A[(size_t)i * n + i]) > tol)) r = RAD_ERROR_NOT_CONVERGENT;
        if (!r && rad__report_progress(stage, progress, progress_user, fm)) r = RAD_ERROR_CANCELLED;
        if (!r && m) {
            /* A = U^T L^T P^T, row-major buffer: U^T lower (non-unit), L^T strictly upper */
            cblas_dtrsm(CblasRowMajor, CblasLeft, CblasLower, CblasNoTrans, CblasNonUnit,
                        (int)n, (int)m, 1.0, A, (int)n, B, (int)m);
            cblas_dtrsm(CblasRowMajor, CblasLeft, CblasUpper, CblasNoTrans, CblasUnit, (int)n,
                        (int)m, 1.0, A, (int)n, B, (int)m);
            for (i = n; i-- > 0;) {
                uint32_t p = (uint32_t)(ipiv[i] - 1); /* 1-based */
                if (p != i) {
                    double *bi = B + (size_t)i * m, *bp = B + (size_t)p * m;
                    uint32_t j;
                    for (j = 0; j < m; ++j) { double t = bi[j]; bi[j] = bp[j]; bp[j] = t; }
                }
            }
        }
        rad__free(hooks, ipiv);
    }
#else
    {
        uint32_t *ipiv = (uint32_t *)rad__calloc(hooks, n, sizeof(uint32_t));
        double fm = f0 + (f1 - f0) * (m ? 0.25 : 1.0);
        uint32_t k0;
        if (!ipiv) return RAD_ERROR_OUT_OF_MEMORY;
        r = rad__lu_factor(hooks, n, A, ipiv, tol, stage, progress, progress_user, f0, fm);
        if (!r && m) {
            rad__trsm_ctx t;
            size_t chunks = ((size_t)m + RAD__SW - 1) / RAD__SW;
            t.n = n; t.m = m; t.a = A; t.B = B;
            /* forward: U^T Z = B (row-major lower, non-unit), block rows top-down */
            t.lower = 1;
            for (k0 = 0; k0 < n && !r; k0 += RAD__NB) {
                t.k0 = k0;
                t.kb = n - k0 < RAD__NB ? n - k0 : RAD__NB;
                if (k0)
                    rad__gemm_ex_d(hooks, t.kb, m, k0, -1.0, A + (size_t)k0 * n, n, B, m, 1.0,
                                   B + (size_t)k0 * m, m);
                rad__parallel_for(hooks, rad__trsm_block_task, &t, chunks);
                if (progress && rad__report_progress(stage, progress, progress_user,
                        fm + (f1 - fm) * 0.5 * ((double)(k0 + t.kb) / n) * ((double)(k0 + t.kb) / n)))
                    r = RAD_ERROR_CANCELLED;
            }
            /* backward: L^T W = Z (row-major strictly upper, unit), block rows bottom-up */
            t.lower = 0;
            for (k0 = ((n - 1) / RAD__NB) * RAD__NB; !r; k0 -= RAD__NB) {
                uint32_t e;
                t.k0 = k0;
                t.kb = n - k0 < RAD__NB ? n - k0 : RAD__NB;
                e = k0 + t.kb;
                if (e < n)
                    rad__gemm_ex_d(hooks, t.kb, m, n - e, -1.0, A + (size_t)k0 * n + e, n,
                                   B + (size_t)e * m, m, 1.0, B + (size_t)k0 * m, m);
                rad__parallel_for(hooks, rad__trsm_block_task, &t, chunks);
                if (progress && rad__report_progress(stage, progress, progress_user,
                        fm + (f1 - fm) * (0.5 + 0.5 * ((double)(n - k0) / n) * ((double)(n - k0) / n))))
                    r = RAD_ERROR_CANCELLED;
                if (k0 == 0) break;
            }
            /* X = P W: interchanges in reverse order */
            for (i = n; i-- > 0 && !r;) {
                uint32_t p = ipiv[i];
                if (p != i) {
                    double *bi = B + (size_t)i * m, *bp = B + (size_t)p * m;
                    uint32_t j;
                    for (j = 0; j < m; ++j) { double t2 = bi[j]; bi[j] = bp[j]; bp[j] = t2; }
                }
            }
        }
        rad__free(hooks, ipiv);
    }
#endif
    (void)nn;
    if (!r && rad__report_progress(stage, progress, progress_user, f1)) r = RAD_ERROR_CANCELLED;
    return r;
}

rad_result rad__solve_d(const rad_hooks *hooks, uint32_t n, double *A, uint32_t m, double *B)
{
    return rad__solve_progress_d(hooks, n, A, m, B, NULL, NULL, NULL, 0.0, 1.0);
}
