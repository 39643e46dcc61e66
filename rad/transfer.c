/* transfer.c - the multi-bounce transfer matrix S = sum_{i=1..k} (F diag(rho_c))^i.
 *
 * Notation: for a colour channel c, A = F diag(rho_c), A_ij = F_ij * rho[3*j + c]
 * (row i gathers from patch j, which reflects with its albedo). A is non-negative.
 *
 * Finite k: S_k by binary powering on the pair (S_m, P_m = A^m), most significant bit first:
 *     doubling  S_2m = S_m + P_m S_m,   P_2m = P_m P_m
 *     plus one  S_m+1 = A + S_m A,      P_m+1 = P_m A
 * (S and P are polynomials in A, so they commute with A and the "+1" step may multiply on
 * the right, in place, one row panel at a time). At most 4 floor(log2 k) products.
 *
 * k = RAD_BOUNCES_INFINITE: S = (I - A)^-1 - I, computed without cancellation as the X that
 * solves (I - A) X = A (LU with partial pivoting in double, rad__solve_progress_d).
 *
 * Convergence rule (infinite bounces), per channel, with Collatz-Wielandt bounds
 * lower <= rho(A) <= upper from rad__spectral_radius:
 *     upper <  1 - 1e-9                       -> converges, solve;
 *     lower >= 1 - 1e-7                       -> RAD_ERROR_NOT_CONVERGENT;
 *     otherwise (bounds did not separate)     -> the estimate (lower + upper) / 2 decides:
 *                                                 < 1 - 1e-8 solve, else NOT_CONVERGENT.
 * The solve itself is a second guard: a pivot below 1e-13 ||I - A||_inf, or a non-finite
 * result, also gives RAD_ERROR_NOT_CONVERGENT. Entries of S are >= 0 exactly in exact
 * arithmetic; tiny negative rounding residues are clamped to 0.
 *
 * Peak memory of rad__transfer_matrix beyond its inputs (F: 4n^2, rho) and the three float
 * output planes (12 n^2 bytes), for the bake's estimate:
 *     k = 1:          0 (S is A rounded to float)
 *     2 <= k < inf:   3 double matrices + one row panel = 24 n^2 + 8 n min(n, 256) bytes
 *     k = infinite:   2 double matrices + pivots        = 16 n^2 + 8 n bytes
 *                     (+ 24 n bytes for the spectral-radius vectors, freed before)
 * e.g. n = 6656: 1.08 GB (finite k >= 2) or 709 MB (infinite), plus 532 MB of output.
 * With BLAS, OpenBLAS/LAPACK add their own small internal buffers.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <string.h>

#define RAD__SR_MAX_ITER 200
#define RAD__SR_GAP 1e-6
#define RAD__CONV_SURE 1e-9      /* upper < 1 - this: converges */
#define RAD__DIVERGE_SURE 1e-7   /* lower >= 1 - this: does not converge */
#define RAD__CONV_ESTIMATE 1e-8  /* in between: estimate < 1 - this converges */
#define RAD__PANEL_ROWS 256u     /* rows per product panel (and per cancellation point) */

static const char rad__stage[] = "transfer";

/* ------------------------------------------------------------ spectral radius */
typedef struct rad__mv_ctx {
    uint32_t n;
    const float *F;
    const double *z;
    double *y;
} rad__mv_ctx;

/* y_i = sum_j F_ij z_j for rows [begin, end). */
static void rad__mv_task(void *ctx, size_t begin, size_t end)
{
    const rad__mv_ctx *m = (const rad__mv_ctx *)ctx;
    size_t i, j, n = m->n;
    for (i = begin; i < end; ++i) {
        const float *row = m->F + i * n;
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (j = 0; j + 4 <= n; j += 4) {
            s0 += (double)row[j] * m->z[j];
            s1 += (double)row[j + 1] * m->z[j + 1];
            s2 += (double)row[j + 2] * m->z[j + 2];
            s3 += (double)row[j + 3] * m->z[j + 3];
        }
        for (; j < n; ++j) s0 += (double)row[j] * m->z[j];
        m->y[i] = (s0 + s1) + (s2 + s3);
    }
}

static int rad__valid_rho(uint32_t n, const float *rho)
{
    size_t i;
    for (i = 0; i < 3 * (size_t)n; ++i)
        if (!(rho[i] >= 0.0f) || !rad__isfinite(rho[i])) return 0;
    return 1;
}

/* Collatz-Wielandt bounds from one pair (x > 0, y = A x); r = row sums of A.
 * upper = max_i y_i / x_i (valid because x > 0 strictly).
 * lower: for any subset I, x_I = x restricted to I satisfies (A x_I)_i >= y_i - r_i max_{j not
 * in I} x_j, so min_{i in I} (y_i - r_i xJ) / x_i is a lower bound. Taking I = {x_i >=
 * sigma max x} for several sigma keeps the bound sharp on reducible matrices, where the
 * entries of x outside the dominant block decay to 0 (and for patches that see nothing,
 * whose rows are zero). */
static void rad__cw_bounds(uint32_t n, const double *x, const double *y, const double *r,
                           double *lower, double *upper)
{
    static const double sig[] = {0.0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14};
    double up = 0.0, lo = 0.0, xmax = 0.0;
    size_t i, s;
    for (i = 0; i < n; ++i) {
        double q = y[i] / x[i];
        if (q > up) up = q;
        if (x[i] > xmax) xmax = x[i];
    }
    for (s = 0; s < sizeof sig / sizeof sig[0]; ++s) {
        double th = sig[s] * xmax, xj = 0.0, m = HUGE_VAL;
        for (i = 0; i < n; ++i)
            if (x[i] < th && x[i] > xj) xj = x[i];
        for (i = 0; i < n; ++i)
            if (x[i] >= th) {
                double q = (y[i] - r[i] * xj) / x[i];
                if (q < m) m = q;
            }
        if (m != HUGE_VAL && m > lo) lo = m;
    }
    *lower = lo;
    *upper = up;
}

rad_result rad__spectral_radius(const rad_hooks *hooks, uint32_t n, const float *F,
                                const float *rho, int channel, double *lower, double *upper)
{
    double *buf, *x, *y, *r, *z;
    double best_lo = 0.0, best_up = HUGE_VAL, rowmax = 0.0;
    size_t bytes, i, j;
    int it;
    rad__mv_ctx mv;
    if (!lower || !upper) return RAD_ERROR_INVALID_ARGUMENT;
    *lower = 0.0;
    *upper = 0.0;
    if (channel < 0 || channel > 2) return RAD_ERROR_INVALID_ARGUMENT;
    if (n == 0) return RAD_OK;
    if (!F || !rho) return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__valid_rho(n, rho)) return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__mul_size((size_t)n, 4 * sizeof(double), &bytes)) return RAD_ERROR_LIMIT;
    buf = (double *)rad__alloc(hooks, bytes);
    if (!buf) return RAD_ERROR_OUT_OF_MEMORY;
    x = buf;
    y = buf + n;
    r = buf + 2 * (size_t)n;
    z = buf + 3 * (size_t)n;

    /* Row sums r = A 1 (also the first y, for x = 1), validating F on the way. */
    for (i = 0; i < n; ++i) {
        const float *row = F + i * (size_t)n;
        double s = 0.0;
        for (j = 0; j < n; ++j) {
            float f = row[j];
            if (!(f >= 0.0f) || f > FLT_MAX) {
                rad__free(hooks, buf);
                return RAD_ERROR_INVALID_ARGUMENT;
            }
            s += (double)f * rho[3 * j + (size_t)channel];
        }
        r[i] = s;
        y[i] = s;
        x[i] = 1.0;
        if (s > rowmax) rowmax = s;
    }
    if (rowmax == 0.0) { /* A = 0 */
        rad__free(hooks, buf);
        return RAD_OK;
    }
    best_up = rowmax; /* ||A||_inf: always a valid upper bound */

    mv.n = n;
    mv.F = F;
    mv.z = z;
    mv.y = y;
    for (it = 0;; ++it) {
        double lo, up, shift, mx = 0.0, inv;
        rad__cw_bounds(n, x, y, r, &lo, &up);
        if (lo > best_lo) best_lo = lo;
        if (up < best_up) best_up = up;
        if (best_up - best_lo < RAD__SR_GAP || it >= RAD__SR_MAX_ITER) break;
        /* x <- (A + s I) x, normalised. The shift s = rho/4 makes the iteration aperiodic
         * (radiosity matrices often have the eigenvalue -rho: two facing walls). */
        shift = 0.25 * up;
        for (i = 0; i < n; ++i) {
            x[i] = y[i] + shift * x[i];
            if (x[i] > mx) mx = x[i];
        }
        if (!(mx > 0.0) || !rad__isfinite(mx)) break;
        inv = 1.0 / mx;
        for (i = 0; i < n; ++i) {
            x[i] *= inv;
            if (x[i] < 1e-200) x[i] = 1e-200; /* stay strictly positive (no underflow) */
            z[i] = x[i] * rho[3 * i + (size_t)channel];
        }
        rad__parallel_for(hooks, rad__mv_task, &mv, n);
    }
    if (best_lo > best_up) best_lo = best_up; /* rounding */
    *lower = best_lo;
    *upper = best_up;
    rad__free(hooks, buf);
    return RAD_OK;
}

/* ------------------------------------------------------------ transfer matrix */
/* D = F diag(rho_c) in double (exact: a float product fits a double). */
static void rad__build_a(uint32_t n, const float *F, const float *rho, int c, double *D)
{
    size_t i, j;
    for (i = 0; i < n; ++i) {
        const float *row = F + i * (size_t)n;
        double *d = D + i * (size_t)n;
        for (j = 0; j < n; ++j) d[j] = (double)row[j] * rho[3 * j + (size_t)c];
    }
}

/* Validates F: finite and >= 0. */
static int rad__valid_f(uint32_t n, const float *F)
{
    size_t i, nn = (size_t)n * n;
    for (i = 0; i < nn; ++i)
        if (!(F[i] >= 0.0f) || F[i] > FLT_MAX) return 0;
    return 1;
}

/* Writes D to a float plane; NOT_CONVERGENT when something is not finite or overflows. */
static rad_result rad__store(uint32_t n, const double *D, float *out)
{
    size_t i, nn = (size_t)n * n;
    for (i = 0; i < nn; ++i) {
        double v = D[i];
        if (!(v >= -DBL_MAX && v <= (double)FLT_MAX)) return RAD_ERROR_NOT_CONVERGENT;
        out[i] = v > 0.0 ? (float)v : 0.0f;
    }
    return RAD_OK;
}

typedef struct rad__tm_progress {
    rad_progress_fn fn;
    void *user;
} rad__tm_progress;

static int rad__tm_report(const rad__tm_progress *p, double f)
{
    if (!p->fn) return 0;
    if (f < 0.0) f = 0.0;
    if (f > 1.0) f = 1.0;
    return p->fn(rad__stage, f, p->user) != 0;
}

/* Progress of the finite-k powering: product number 'step' of 'total' for channel c. */
typedef struct rad__fin_state {
    const rad__tm_progress *pr;
    int c;
    uint32_t step, total;
} rad__fin_state;

static int rad__fin_report(const rad__fin_state *st, uint32_t done_rows, uint32_t n)
{
    double f = ((double)st->step + (double)done_rows / (double)n) / (double)st->total;
    return rad__tm_report(st->pr, (st->c + f) / 3.0);
}

/* C = A B (n x n), by row panels of C so a long product can be cancelled in between. */
static rad_result rad__prod(const rad_hooks *hooks, uint32_t n, const double *A,
                            const double *B, double *C, uint32_t rows, rad__fin_state *st)
{
    uint32_t r0;
    for (r0 = 0; r0 < n; r0 += rows) {
        uint32_t b = n - r0 < rows ? n - r0 : rows;
        rad__gemm_ex_d(hooks, b, n, n, 1.0, A + (size_t)r0 * n, n, B, n, 0.0,
                       C + (size_t)r0 * n, n);
        if (rad__fin_report(st, r0 + b, n)) return RAD_ERROR_CANCELLED;
    }
    st->step++;
    return RAD_OK;
}

/* X <- X A in place, by row panels of W's height (W: rows x n scratch). */
static rad_result rad__rmul(const rad_hooks *hooks, uint32_t n, double *X, const double *A,
                            double *W, uint32_t rows, rad__fin_state *st)
{
    uint32_t r0;
    for (r0 = 0; r0 < n; r0 += rows) {
        uint32_t b = n - r0 < rows ? n - r0 : rows;
        memcpy(W, X + (size_t)r0 * n, (size_t)b * n * sizeof(double));
        rad__gemm_ex_d(hooks, b, n, n, 1.0, W, n, A, n, 0.0, X + (size_t)r0 * n, n);
        if (rad__fin_report(st, r0 + b, n)) return RAD_ERROR_CANCELLED;
    }
    st->step++;
    return RAD_OK;
}

static void rad__add(size_t nn, double *S, const double *T)
{
    size_t i;
    for (i = 0; i < nn; ++i) S[i] += T[i];
}

/* Number of products binary powering does for k >= 2; *top = index of the highest bit. */
static uint32_t rad__power_products(uint32_t k, int *top)
{
    int b = 31, bit;
    uint32_t count = 0;
    while (!((k >> b) & 1u)) --b;
    *top = b;
    for (bit = b - 1; bit >= 0; --bit) {
        int more = bit > 0, set = (int)((k >> bit) & 1u);
        count += 1u + (uint32_t)more + (uint32_t)set * (1u + (uint32_t)more);
    }
    return count;
}

static rad_result rad__transfer_finite(const rad_hooks *hooks, uint32_t n, const float *F,
                                       const float *rho, uint32_t k, float *S[3],
                                       const rad__tm_progress *pr)
{
    size_t nn = (size_t)n * n, bytes, wbytes;
    /* row panels of 256 rows: efficient products, a cancellation point after each panel */
    uint32_t rows = RAD__PANEL_ROWS;
    double *Sd = NULL, *P = NULL, *T = NULL, *W = NULL;
    rad_result r = RAD_OK;
    rad__fin_state st;
    int c, top;

    if (k == 1) {
        /* S = A: no products, no scratch */
        size_t i, j;
        for (c = 0; c < 3; ++c) {
            for (i = 0; i < n; ++i) {
                const float *row = F + i * n;
                float *o = S[c] + i * n;
                for (j = 0; j < n; ++j) o[j] = (float)((double)row[j] * rho[3 * j + (size_t)c]);
            }
            if (rad__tm_report(pr, (c + 1) / 3.0)) return RAD_ERROR_CANCELLED;
        }
        return RAD_OK;
    }

    if (rows > n) rows = n;
    if (!rad__mul_size(nn, sizeof(double), &bytes) ||
        !rad__mul_size((size_t)rows * n, sizeof(double), &wbytes))
        return RAD_ERROR_LIMIT;
    Sd = (double *)rad__alloc(hooks, bytes);
    P = (double *)rad__alloc(hooks, bytes);
    T = (double *)rad__alloc(hooks, bytes);
    W = (double *)rad__alloc(hooks, wbytes);
    if (!Sd || !P || !T || !W) { r = RAD_ERROR_OUT_OF_MEMORY; goto done; }

    st.pr = pr;
    st.total = rad__power_products(k, &top);
    for (c = 0; c < 3 && !r; ++c) {
        int bit;
        st.c = c;
        st.step = 0;
        rad__build_a(n, F, rho, c, Sd); /* S_1 = A */
        memcpy(P, Sd, bytes);           /* P_1 = A */
        for (bit = top - 1; bit >= 0 && !r; --bit) {
            int more = bit > 0, set = (int)((k >> bit) & 1u);
            /* doubling: S_2m = S_m + P_m S_m, P_2m = P_m^2 (only when needed later) */
            r = rad__prod(hooks, n, P, Sd, T, rows, &st);
            if (r) break;
            rad__add(nn, Sd, T);
            if (more) {
                double *tmp;
                r = rad__prod(hooks, n, P, P, T, rows, &st);
                if (r) break;
                tmp = P; P = T; T = tmp;
            }
            if (set) {
                /* plus one: S_m+1 = S_m A + A, P_m+1 = P_m A, with T = A */
                rad__build_a(n, F, rho, c, T);
                r = rad__rmul(hooks, n, Sd, T, W, rows, &st);
                if (r) break;
                rad__add(nn, Sd, T);
                if (more) r = rad__rmul(hooks, n, P, T, W, rows, &st);
            }
        }
        if (!r) r = rad__store(n, Sd, S[c]);
    }
done:
    rad__free(hooks, W);
    rad__free(hooks, T);
    rad__free(hooks, P);
    rad__free(hooks, Sd);
    return r;
}

static rad_result rad__transfer_infinite(const rad_hooks *hooks, uint32_t n, const float *F,
                                         const float *rho, float *S[3],
                                         const rad__tm_progress *pr)
{
    size_t nn = (size_t)n * n, bytes, i;
    double *M = NULL, *X = NULL;
    rad_result r = RAD_OK;
    int c;

    /* Convergence first, for all channels, before any heavy work (5% of the progress). */
    for (c = 0; c < 3; ++c) {
        double lo, up;
        r = rad__spectral_radius(hooks, n, F, rho, c, &lo, &up);
        if (r) return r;
        if (!(up < 1.0 - RAD__CONV_SURE)) {
            if (lo >= 1.0 - RAD__DIVERGE_SURE) return RAD_ERROR_NOT_CONVERGENT;
            if (!(0.5 * (lo + up) < 1.0 - RAD__CONV_ESTIMATE)) return RAD_ERROR_NOT_CONVERGENT;
        }
        if (rad__tm_report(pr, 0.05 * (c + 1) / 3.0)) return RAD_ERROR_CANCELLED;
    }

    if (!rad__mul_size(nn, sizeof(double), &bytes)) return RAD_ERROR_LIMIT;
    M = (double *)rad__alloc(hooks, bytes);
    X = (double *)rad__alloc(hooks, bytes);
    if (!M || !X) { r = RAD_ERROR_OUT_OF_MEMORY; goto done; }

    for (c = 0; c < 3 && !r; ++c) {
        double f0 = 0.05 + 0.95 * c / 3.0, f1 = 0.05 + 0.95 * (c + 1) / 3.0;
        rad__build_a(n, F, rho, c, X); /* right-hand side A */
        for (i = 0; i < nn; ++i) M[i] = -X[i];
        for (i = 0; i < n; ++i) M[i * n + i] += 1.0; /* M = I - A */
        r = rad__solve_progress_d(hooks, n, M, n, X, rad__stage, pr->fn, pr->user, f0, f1);
        if (!r) r = rad__store(n, X, S[c]);
    }
done:
    rad__free(hooks, X);
    rad__free(hooks, M);
    return r;
}

rad_result rad__transfer_matrix(const rad_hooks *hooks, uint32_t n, const float *F,
                                const float *rho, uint32_t bounces, float *S[3],
                                rad_progress_fn progress, void *progress_user)
{
    rad__tm_progress pr;
    rad_result r;
    if (bounces == 0 || !S) return RAD_ERROR_INVALID_ARGUMENT;
    if (n == 0) return RAD_OK;
    if (!F || !rho || !S[0] || !S[1] || !S[2]) return RAD_ERROR_INVALID_ARGUMENT;
    {
        size_t nn;
        if (!rad__mul_size(n, n, &nn) || !rad__mul_size(nn, 3 * sizeof(double), &nn))
            return RAD_ERROR_LIMIT;
    }
    if (!rad__valid_rho(n, rho) || !rad__valid_f(n, F)) return RAD_ERROR_INVALID_ARGUMENT;
    pr.fn = progress;
    pr.user = progress_user;
    if (rad__tm_report(&pr, 0.0)) return RAD_ERROR_CANCELLED;
    if (bounces == RAD_BOUNCES_INFINITE)
        r = rad__transfer_infinite(hooks, n, F, rho, S, &pr);
    else
        r = rad__transfer_finite(hooks, n, F, rho, bounces, S, &pr);
    if (!r && rad__tm_report(&pr, 1.0)) r = RAD_ERROR_CANCELLED;
    return r;
}

/* ------------------------------------------------------------ naive k bounces */
/* Horner form, k products with F: h_1 = F (rho o x), h_m = F (rho o (x + h_(m-1))), so
 * h_k = sum_{i=1..k} (F diag(rho))^i x. All three channels per pass over F (F is read once
 * per bounce). Scratch: 3n doubles, on the stack for n <= 512, else from the default
 * allocator (this interface has no hooks); should that fail, y is filled with NaN. */
#define RAD__NAIVE_STACK 512u
rad_result rad__naive_bounces(const rad_hooks *hooks, uint32_t n, const float *F, const float *rho,
                              uint32_t bounces, const float *x, double *y)
{
    double stack_v[3 * RAD__NAIVE_STACK];
    double *v = stack_v;
    size_t i, j, n3;
    uint32_t b;
    if (!F || !rho || !x || !y || n == 0) return RAD_ERROR_INVALID_ARGUMENT;
    n3 = 3 * (size_t)n;
    for (i = 0; i < n3; ++i) y[i] = 0.0;
    if (bounces == 0) return RAD_OK;
    if (n > RAD__NAIVE_STACK) {
        size_t bytes;
        if (!rad__mul_size(n3, sizeof(double), &bytes)) return RAD_ERROR_LIMIT;
        v = (double *)rad__alloc(hooks, bytes);
        if (!v) return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (b = 0; b < bounces; ++b) {
        for (i = 0; i < n3; ++i) v[i] = (double)rho[i] * ((double)x[i] + y[i]);
        for (i = 0; i < n; ++i) {
            const float *row = F + i * (size_t)n;
            double s0 = 0.0, s1 = 0.0, s2 = 0.0;
            for (j = 0; j < n; ++j) {
                const double f = row[j];
                s0 += f * v[3 * j];
                s1 += f * v[3 * j + 1];
                s2 += f * v[3 * j + 2];
            }
            y[3 * i] = s0;
            y[3 * i + 1] = s1;
            y[3 * i + 2] = s2;
        }
    }
    if (v != stack_v) rad__free(hooks, v);
    return RAD_OK;
}
