/* checks.c - the Pareto front of each scene, n and backend, the one-line summary, and the
 * sanity checks of --check (make bench-quick). */
#include "bench_int.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* A row is on the front of its scene, n and backend when no other timed row there is at
 * least as fast AND at least as accurate (against the exact solve), one of them strictly. */
void bench_mark_pareto(bench_ctx *cx)
{
    size_t i, j;
    for (i = 0; i < cx->nrows; ++i) {
        bench_row *a = &cx->rows[i];
        if (a->skipped || !isfinite(a->ms) || !isfinite(a->rel_error)) continue;
        a->pareto = 1;
        for (j = 0; j < cx->nrows && a->pareto; ++j) {
            const bench_row *b = &cx->rows[j];
            if (j == i || b->skipped || !isfinite(b->ms) || !isfinite(b->rel_error)) continue;
            if (strcmp(a->scene, b->scene) || a->n != b->n || strcmp(a->backend, b->backend)) continue;
            if (b->ms <= a->ms && b->rel_error <= a->rel_error && (b->ms < a->ms || b->rel_error < a->rel_error))
                a->pareto = 0;
        }
    }
}

static const bench_row *largest_default(const bench_ctx *cx, const char *variant, uint32_t bounces, const char **scene_out)
{
    const char *scenes[2] = {"cornell", "synthetic"};
    int s;
    for (s = 0; s < 2; ++s) {
        const bench_row *best = NULL;
        size_t j;
        for (j = 0; j < cx->nrows; ++j) {
            const bench_row *r = &cx->rows[j];
            if (r->skipped || strcmp(r->scene, scenes[s]) || strcmp(r->backend, "cpu") || strcmp(r->variant, "bc1") ||
                strcmp(r->setting, "default"))
                continue;
            if (!best || r->n > best->n) best = r;
        }
        if (best) {
            *scene_out = scenes[s];
            return bench_find_row(cx, scenes[s], best->n_target, "cpu", variant, bounces, strcmp(variant, "bc1") ? NULL : "default");
        }
    }
    return NULL;
}

void bench_print_summary(const bench_ctx *cx, int failures, double secs)
{
    const char *scene = "";
    const bench_row *bc = largest_default(cx, "bc1", RAD_BOUNCES_INFINITE, &scene);
    const bench_row *fl = largest_default(cx, "float", RAD_BOUNCES_INFINITE, &scene);
    const bench_row *n8 = largest_default(cx, "naive", 8, &scene);
    const bench_row *fb = largest_default(cx, "float-blas", RAD_BOUNCES_INFINITE, &scene);
    const bench_row *nb = largest_default(cx, "naive-blas", 8, &scene);
    size_t j, skipped = 0;
    char why[256];
    for (j = 0; j < cx->nrows; ++j) skipped += cx->rows[j].skipped != 0;
    fprintf(stderr, "rad bench: %s, %lu rows (%lu skipped) in %.0f s", failures ? "FAILED" : "OK", (unsigned long)cx->nrows,
            (unsigned long)skipped, secs);
    if (bc && fl) {
        fprintf(stderr, "; %s n=%u cpu: BC1 %.3f ms = %.2fx float S (%.3f ms)", scene, bc->n, bc->ms, fl->ms / bc->ms, fl->ms);
        if (n8) fprintf(stderr, ", %.1fx naive k=8 (%.2f ms)", n8->ms / bc->ms, n8->ms);
        if (fb) fprintf(stderr, ", %.2fx float-blas (%.3f ms)", fb->ms / bc->ms, fb->ms);
        if (nb) fprintf(stderr, ", %.1fx naive-blas k=8 (%.2f ms)", nb->ms / bc->ms, nb->ms);
        if (!bench_blas_wanted(cx, why, sizeof why)) fprintf(stderr, " (no OpenBLAS rows: %s)", why);
        fprintf(stderr, "; BC1 error %.2f%% vs float S, memory %.3f B/element", 100.0 * bc->rel_error_vs_float,
                bc->bytes / ((double)bc->n * bc->n));
    }
    fprintf(stderr, "\n");
}

/* The project row a BLAS row is the peer of (same scene, n, backend, bounces), or NULL. */
static const bench_row *blas_twin(const bench_ctx *cx, const bench_row *r)
{
    return bench_find_row(cx, r->scene, r->n_target, r->backend, bench_variant_kind(r->variant) == 1 ? "naive" : "float",
                          r->bounces, NULL);
}

/* Sanity of every row (for --check / make bench-quick). Returns the number of failures. */
int bench_check_rows(const bench_ctx *cx)
{
    static const char *const names[5] = {"naive", "float", "bc1", "naive-blas", "float-blas"};
    int fails = 0, seen[5] = {0, 0, 0, 0, 0}, want = bench_blas_wanted(cx, NULL, 0) ? 5 : 3;
    size_t j;
    for (j = 0; j < cx->nrows; ++j) {
        const bench_row *r = &cx->rows[j];
        const char *why = NULL;
        int kind = bench_variant_kind(r->variant), blas = bench_variant_is_blas(r->variant);
        /* v: index into names (the kind of the row; BLAS rows are checked like their project peer) */
        int v = kind == 0 ? -1 : blas ? kind + 2 : kind - 1;
        int w = kind == 1 ? 0 : kind == 2 ? 1 : kind == 3 ? 2 : -1;
        if (r->skipped) {
            /* the CPU backend always starts: its rows may only be skipped for a missing scene or the budget */
            if (!strcmp(r->backend, "cpu") && !strstr(r->reason, "budget")) why = "CPU row skipped";
            if (why) {
                fprintf(stderr, "rad bench: CHECK FAILED: %s n=%u %s %s %s: %s (%s)\n", r->scene, r->n, r->backend,
                        r->variant ? r->variant : "", r->setting, why, r->reason);
                fails++;
            }
            continue;
        }
        if (v >= 0 && !strncmp(r->backend, "cpu", 3)) seen[v] = 1;
        if (!(r->ms > 0) || !(r->ms_min > 0) || !(r->ms_max >= r->ms_min)) why = "time not positive";
        else if (!(r->bytes > 0) || !(r->bytes_read > 0)) why = "bytes not positive";
        else if (!isfinite(r->rel_error) || !isfinite(r->rel_error_same_bounces)) why = "error not finite";
        else if (w == 1 && !(r->rel_error_vs_float < 1e-4)) why = "float S result differs from float S in double";
        else if (w == 2 && !(r->rel_error_vs_float < 0.05)) why = "BC1 result more than 5% from float S";
        else if (w == 0 && !(r->rel_error_same_bounces < 1e-4)) why = "naive result differs from the k-bounce reference";
        else if (w != 0 && !(r->rel_error < 0.05)) why = "error against the exact solution above 5%";
        else if (blas) {
            /* the peer computes the same thing as the project's row: the same error against the
             * same references (both are float sums, each within 1e-4 of the double one) */
            const bench_row *t = blas_twin(cx, r);
            if (!t) why = "no project row to compare the BLAS row with";
            else if (!(fabs(r->rel_error - t->rel_error) <= 1e-3 * t->rel_error + 2e-6))
                why = "BLAS row's error against the exact solve differs from the project row's";
            else if (!(fabs(r->rel_error_same_bounces - t->rel_error_same_bounces) <= 1e-3 * t->rel_error_same_bounces + 2e-6))
                why = "BLAS row's error against the same bounces differs from the project row's";
            else if (!(fabs(r->bytes_read - t->bytes_read) <= 0.0)) why = "BLAS row reads other bytes than the project row";
        }
        if (why) {
            fprintf(stderr, "rad bench: CHECK FAILED: %s n=%u %s %s %s: %s\n", r->scene, r->n, r->backend, r->variant,
                    r->setting, why);
            fails++;
        }
    }
    for (j = 0; j < (size_t)want && !cx->o.frame_only; ++j)
        if (!seen[j]) {
            fprintf(stderr, "rad bench: CHECK FAILED: no timed CPU %s row\n", names[j]);
            fails++;
        }
    return fails;
}

/* The frame rows (--check): every stage timed and positive, the total no less than its
 * stages' minima, and the frame's result right: the vertex and lightmap output equal
 * gather(direct + S direct) computed separately in double with the same matrix (float
 * rounding only; BC1: decoder rounding), the OpenBLAS float S frame equals the float S frame, the BC1 frame stays
 * within 5 % of it, and a lit frame is not black. Returns the number of failures. */
int bench_check_frames(const bench_ctx *cx)
{
    size_t i, nr = bench_frame_count(cx);
    int fails = 0, timed_cpu = 0;
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        const char *why = NULL;
        int k, blas = r->matrix && !strcmp(r->matrix, "float-blas"), bc1 = r->matrix && !strcmp(r->matrix, "bc1");
        double sum_min = 0.0;
        /* float: float rounding of the sums. BC1: the public reference decodes the blocks
         * exactly, the backends as their decoder rounds the two interpolated palette entries
         * (a level or so apart, ~3 % of an entry on the log scale, on a fraction of the
         * texels). The CPU and OpenCL backends decode in software, Intel-style: 2.3e-4 to
         * 7.4e-4 measured at n = 1000..8050; a GPU's decoder is its own (llvmpipe's gave
         * 1.9e-3 to 2.6e-3), below BC1's own error against float S at the output (5.8e-3). */
        double tol = !bc1 ? 1e-4 : (!strcmp(r->backend, "cpu") || !strcmp(r->backend, "cl")) ? 2e-3 : 1e-2;
        if (r->skipped) {
            if (!strcmp(r->backend, "cpu") && !strstr(r->reason, "budget")) why = "CPU frame row skipped";
        } else {
            if (!strcmp(r->backend, "cpu")) timed_cpu++;
            for (k = 0; k < FRAME_STAGES && !why; ++k) {
                int absent = (blas && (k == FRAME_UPLOAD || k == FRAME_READ_BACK)) || (k == FRAME_TRANSFER && !r->transfer_receivers) ||
                             (k == FRAME_DIRECT_MAP && !isfinite(r->ms[k])); /* only with --shadows map */
                if (absent ? isfinite(r->ms[k]) : !(r->ms[k] >= 0 && r->ms_min[k] >= 0 && r->ms_max[k] >= r->ms_min[k]))
                    why = "a stage time is missing or not in order";
                if (!absent && k != FRAME_LIGHTMAP && k != FRAME_DIRECT_CACHED && k != FRAME_TRANSFER && k != FRAME_DIRECT_MAP &&
                    k != FRAME_TOTAL)
                    sum_min += r->ms_min[k];
            }
            if (why) {
            } else if (!(r->ms[FRAME_DIRECT] > 0 && r->ms[FRAME_MULTIPLY] > 0 && r->ms[FRAME_OUTPUT] > 0 && r->ms[FRAME_TOTAL] > 0))
                why = "direct, multiply, output or total not positive";
            else if (!(r->ms_max[FRAME_TOTAL] >= 0.999 * sum_min)) why = "the frame took less than its stages";
            else if (!(r->vertices > 0 && r->lightmap_points > 0)) why = "no receivers";
            else if (!(r->rel_error_output < tol)) why = "vertex output differs from gather(direct + S direct) in double";
            else if (!(r->rel_error_lightmap < tol)) why = "lightmap output differs from gather(direct + S direct) in double";
            else if (!(r->out_mean > 0)) why = "the frame is black";
            else if (!bc1 && !(r->rel_error_vs_float < 1e-4)) why = "float S frame differs from the float S reference frame";
            else if (bc1 && !(r->rel_error_vs_float < 0.05)) why = "BC1 frame more than 5% from the float S frame";
        }
        if (why) {
            fprintf(stderr, "rad bench: CHECK FAILED: frame %s n=%u %s %s: %s%s%s\n", r->scene, r->n, r->backend,
                    r->matrix ? r->matrix : "", why, r->skipped ? " - " : "", r->skipped ? r->reason : "");
            fails++;
        }
    }
    if (cx->o.nframe_sizes > 0 && cx->o.nframe_scenes > 0 && !timed_cpu) {
        int any_case = 0;
        for (i = 0; i < nr; ++i) any_case |= strstr(bench_frame_get(cx, i)->reason, "scene not found") == NULL;
        if (any_case || !nr) {
            fprintf(stderr, "rad bench: CHECK FAILED: no timed CPU frame row\n");
            fails++;
        }
    }
    return fails;
}
