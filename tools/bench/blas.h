/* blas.h - the OpenBLAS peer baseline of `rad bench` and `rad demo` (tools/bench/blas.c): the
 * relight a user would write with the library at hand, to time the project's kernels against.
 *   float-blas  indirect = S direct with cblas_sgemv on the three planes of the float RGB S;
 *   naive-blas  k bounces t <- F (rho o t) on float F with cblas_sgemm (3 right-hand columns)
 *               or cblas_sgemv per channel, summed.
 * Each tries its formulations on the caller's vector and keeps the fastest (its description says
 * which). Without RAD_HAVE_BLAS every call reports that the build has no BLAS. */
#ifndef RAD_TOOLS_BENCH_BLAS_H
#define RAD_TOOLS_BENCH_BLAS_H

#include "rad.h"

#include <stddef.h>

typedef struct bench_blas bench_blas;

/* 1 when built with BLAS; else 0 and why in why[size]. */
int bench_blas_built(char *why, size_t size);
/* m: RAD_MATRIX_RGB_F32, or RAD_MATRIX_FORM_FACTORS_F32 with bounces >= 1; a view that must
 * outlive the result. threads > 0 sets the BLAS thread count (a process-wide setting of
 * OpenBLAS). x: 3n floats, the vector the formulations are timed on. NULL with why on failure. */
bench_blas *bench_blas_create(const rad_matrix *m, int threads, const float *x, char *why, size_t size);
/* "OpenBLAS 0.3.21 (Haswell), 2 threads, sgemv x3 strided". */
const char *bench_blas_desc(const bench_blas *b);
/* y (3n) = the relight of x (3n). */
void bench_blas_relight(bench_blas *b, const float *x, float *y);
void bench_blas_destroy(bench_blas *b);
/* The streaming read of cblas_sgemv: a rows x cols row-major matrix times v (cols floats), best
 * GB/s of reps passes (and the median in *median) with threads BLAS threads (then set back to
 * what they were). NAN without BLAS. */
double bench_blas_stream_gbs(const float *a, size_t rows, size_t cols, const float *v, int threads, int reps,
                             double *median);

#endif
