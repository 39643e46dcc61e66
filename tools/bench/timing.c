/* timing.c - timing the variants of one case on one backend (round-robin on the CPU) and
 * turning each into a row: times, bytes, errors, fraction of the bound. */
#include "bench_int.h"
#include "blas.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double rel_rms_fd(const float *a, const double *ref, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        double d = (double)a[i] - ref[i];
        num += d * d;
        den += ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static double median_of(const double *v, int n)
{
    double tmp[BENCH_MAX_REPEAT];
    int i;
    if (n <= 0) return NAN;
    for (i = 0; i < n; ++i) tmp[i] = v[i];
    qsort(tmp, (size_t)n, sizeof(double), bench_cmp_double);
    return n % 2 ? tmp[n / 2] : 0.5 * (tmp[n / 2 - 1] + tmp[n / 2]);
}

static void slot_fail(bench_slot *s, const char *what, rad_result r, const bench_log *log)
{
    s->failed = 1;
    bench_sfmt(s->reason, sizeof s->reason, "%s: %s%s%s", what, rad_result_string(r), log->last[0] ? " - " : "", log->last);
}

static int slot_open(bench_ctx *cx, bench_slot *s, int backend, rad_device *shared, const float *direct)
{
    rad_device_desc dd;
    rad_device_info info;
    rad_result r;
    double t0;
    cx->log.last[0] = 0;
    if (s->blas) {
        /* the peer baseline: BLAS on the host arrays (no upload); picks its formulation here */
        s->blas_op = bench_blas_create(&s->m, cx->threads, direct, s->reason, sizeof s->reason);
        if (!s->blas_op) {
            s->failed = 1;
            return 0;
        }
        bench_sfmt(s->device, sizeof s->device, "%s", bench_blas_desc(s->blas_op));
        s->upload_ms = NAN;
        s->device_bytes = NAN;
        return 1;
    }
    if (shared) {
        s->dev = shared;
    } else {
        memset(&dd, 0, sizeof dd);
        dd.backend = backend;
        dd.flags = s->portable ? RAD_DEVICE_PORTABLE : 0;
        dd.hooks = cx->hooks;
        r = rad_device_create(&dd, &s->dev);
        if (r) {
            slot_fail(s, "device", r, &cx->log);
            s->dev = NULL;
            return 0;
        }
    }
    t0 = bench_now_s();
    r = rad_device_upload_matrix(s->dev, &s->m);
    s->upload_ms = (bench_now_s() - t0) * 1e3;
    if (r) {
        slot_fail(s, "upload", r, &cx->log);
        return 0;
    }
    if (rad_device_get_info(s->dev, &info) == RAD_OK) {
        bench_sfmt(s->device, sizeof s->device, "%s", info.name);
        s->device_bytes = (double)info.device_bytes;
    }
    return 1;
}

static int slot_relight(bench_ctx *cx, bench_slot *s, const float *direct, double *secs)
{
    double t0 = bench_now_s();
    rad_result r;
    if (s->blas_op) {
        bench_blas_relight(s->blas_op, direct, s->y);
        *secs = bench_now_s() - t0;
        return 1;
    }
    cx->log.last[0] = 0;
    r = rad_device_relight(s->dev, direct, (size_t)s->m.n * 3, s->y, (size_t)s->m.n * 3);
    *secs = bench_now_s() - t0;
    if (r) {
        slot_fail(s, "relight", r, &cx->log);
        return 0;
    }
    return 1;
}

static void fill_row_common(bench_row *row, const bench_case *bc, int backend, const bench_slot *s)
{
    bench_sfmt(row->scene, sizeof row->scene, "%s", bc->scene);
    row->n = bc->n;
    row->n_target = bc->n_target;
    bench_sfmt(row->backend, sizeof row->backend, "%s%s", rad_backend_name(backend), s && s->portable ? "-portable" : "");
    if (s) {
        row->variant = s->variant;
        row->bounces = s->bounces;
        bench_sfmt(row->device, sizeof row->device, "%s", s->device);
        if (s->bc1) {
            char buf[32];
            bench_sfmt(row->setting, sizeof row->setting, "%s", s->bc1->set.label);
            row->shift = s->bc1->set.shift;
            bench_sfmt(row->threshold, sizeof row->threshold, "%s", bench_threshold_text(&s->bc1->set, buf, sizeof buf));
            bench_sfmt(row->reorder, sizeof row->reorder, "%s", bench_reorder_text(s->bc1->reorder_used));
            row->level = (int)s->bc1->set.quality;
        }
    }
}

void bench_skip_row(bench_ctx *cx, const bench_case *bc, int backend, const char *variant, uint32_t bounces,
                    const char *setting, const char *reason)
{
    bench_row *row = bench_new_row(cx);
    if (!row) return;
    fill_row_common(row, bc, backend, NULL);
    if (backend < 0) strcpy(row->backend, "-");
    row->skipped = 1;
    row->variant = variant;
    row->bounces = bounces;
    if (setting) bench_sfmt(row->setting, sizeof row->setting, "%s", setting);
    bench_sfmt(row->reason, sizeof row->reason, "%s", reason);
}

void bench_emit_slot_row(bench_ctx *cx, const bench_case *bc, int backend, bench_slot *s, const bench_refs *rf)
{
    bench_row *row = bench_new_row(cx);
    double n2 = (double)bc->n * (double)bc->n;
    size_t n3 = (size_t)bc->n * 3;
    if (!row) return;
    fill_row_common(row, bc, backend, s);
    if (s->failed || s->nt == 0) {
        row->skipped = 1;
        bench_sfmt(row->reason, sizeof row->reason, "%s", s->failed ? s->reason : "not timed");
        return;
    }
    row->ms = median_of(s->t, s->nt) * 1e3;
    {
        double mn = s->t[0], mx = s->t[0];
        int i;
        for (i = 1; i < s->nt; ++i) {
            if (s->t[i] < mn) mn = s->t[i];
            if (s->t[i] > mx) mx = s->t[i];
        }
        row->ms_min = mn * 1e3;
        row->ms_max = mx * 1e3;
    }
    row->repeat = s->nt;
    row->upload_ms = s->upload_ms;
    row->device_bytes = s->device_bytes;
    if (bench_variant_kind(s->variant) == 1) {
        row->bytes = 4.0 * n2 + 12.0 * bc->n;
        row->bytes_read = (double)s->bounces * (4.0 * n2 + 12.0 * bc->n);
        row->rel_error = rel_rms_fd(s->y, rf->exact_naive, n3);
        row->rel_error_same_bounces = rf->kref[s->kidx] ? rel_rms_fd(s->y, rf->kref[s->kidx], n3) : NAN;
        row->reference = rf->ref_naive;
        row->bound_ms = row->bytes_read / (cx->lim.bw_gbs * 1e9) * 1e3;
    } else if (bench_variant_kind(s->variant) == 2) {
        row->bytes = 12.0 * n2;
        row->bytes_read = 12.0 * n2;
        row->rel_error = rel_rms_fd(s->y, rf->exact, n3);
        row->rel_error_same_bounces = row->rel_error;
        row->reference = rf->ref_s;
        row->bound_ms = row->bytes_read / (cx->lim.bw_gbs * 1e9) * 1e3;
    } else {
        const bench_bc1 *c = s->bc1;
        double n4 = (double)c->m.n4, mem_ms, alu_ms;
        row->bytes = c->bytes_matrix;
        row->bytes_read = (double)c->m.block_bytes + (double)c->m.outlier_count * sizeof(rad_outlier) +
                          (double)bc->n * (4.0 + (c->m.row_scale ? 12.0 : 0.0));
        row->rel_error = rel_rms_fd(s->y, rf->exact, n3);
        row->rel_error_same_bounces = row->rel_error;
        row->reference = rf->ref_s;
        row->log_rmse = c->log_rmse;
        row->s_rel_rmse = c->s_rel_rmse;
        row->outliers = (double)c->m.outlier_count;
        row->compress_s = c->compress_s;
        mem_ms = row->bytes_read / (cx->lim.bw_gbs * 1e9) * 1e3;
        alu_ms = n4 * n4 / (cx->lim.bc1_gtexels * 1e9) * 1e3;
        /* the portable loop has no measured rate of its own: no bound */
        row->bound_ms = s->portable ? NAN : (alu_ms > mem_ms ? alu_ms : mem_ms);
    }
    row->rel_error_vs_float = rf->sref ? rel_rms_fd(s->y, rf->sref, n3) : NAN;
    /* the bounds are this host's: only meaningful for the CPU backend */
    if (backend == RAD_BACKEND_CPU && isfinite(row->bound_ms)) row->fraction_of_bound = row->bound_ms / row->ms;
    else row->bound_ms = NAN;
}

/* Times every slot on one backend. CPU: one device per slot, all uploaded, then round-robin
 * rounds (one relight of each per round) so that load from other processes hits every variant
 * alike. Other backends: one device, the slots one after the other (a GPU context per matrix
 * would be wasteful), each with its own warm-up. */
void bench_run_backend(bench_ctx *cx, const bench_case *bc, int backend, bench_slot *slots, int ns,
                       const bench_refs *rf)
{
    int i, k, r, rounds = (int)cx->o.repeat;
    uint32_t seed = 12345u;
    double dt;
    for (i = 0; i < ns; ++i) {
        slots[i].y = (float *)calloc((size_t)bc->n * 3, sizeof(float));
        slots[i].nt = 0;
        /* a slot that failed before (a setting not compressed) keeps its reason */
        if (!slots[i].y && !slots[i].failed) {
            slots[i].failed = 1;
            bench_sfmt(slots[i].reason, sizeof slots[i].reason, "out of memory");
        }
    }
    if (backend == RAD_BACKEND_CPU) {
        double round_s = 0.0;
        for (i = 0; i < ns; ++i)
            if (!slots[i].failed && slot_open(cx, &slots[i], backend, NULL, rf->direct)) {
                int w;
                for (w = 0; w < 2 && slot_relight(cx, &slots[i], rf->direct, &dt); ++w) {
                }
                if (!slots[i].failed) round_s += dt;
            }
        /* --repeat rounds at least, more while they fit in half the group budget (better
         * medians for the cheap sizes), fewer (>= 3) when even --repeat would not fit */
        rounds = bench_rounds(cx, rounds, round_s);
        /* a new order every round (seeded shuffle), so that no variant always follows the same
         * one (a cache-flushing float S pass) or sits at the same place in a burst of load */
        for (r = 0; r < rounds; ++r) {
            int order[BENCH_MAX_SLOTS];
            for (k = 0; k < ns; ++k) order[k] = k;
            for (k = ns - 1; k > 0; --k) {
                int j = (int)(bench_lcg_next(&seed) % (uint32_t)(k + 1)), t = order[k];
                order[k] = order[j];
                order[j] = t;
            }
            for (k = 0; k < ns; ++k) {
                bench_slot *s = &slots[order[k]];
                if (!s->failed && slot_relight(cx, s, rf->direct, &dt)) s->t[s->nt++] = dt;
            }
        }
        for (i = 0; i < ns; ++i) {
            bench_emit_slot_row(cx, bc, backend, &slots[i], rf);
            rad_device_destroy(slots[i].dev);
            slots[i].dev = NULL;
            bench_blas_destroy(slots[i].blas_op);
            slots[i].blas_op = NULL;
        }
    } else {
        rad_device_desc dd;
        rad_device *dev = NULL;
        rad_result res;
        memset(&dd, 0, sizeof dd);
        dd.backend = backend;
        dd.hooks = cx->hooks;
        cx->log.last[0] = 0;
        res = rad_device_create(&dd, &dev);
        for (i = 0; i < ns; ++i) {
            bench_slot *s = &slots[i];
            if (res) {
                slot_fail(s, "device", res, &cx->log);
            } else if (bench_over_budget(cx)) {
                s->failed = 1;
                bench_sfmt(s->reason, sizeof s->reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
            } else if (!s->failed && slot_open(cx, s, backend, dev, rf->direct) && slot_relight(cx, s, rf->direct, &dt)) {
                int reps = rounds;
                if (dt * reps > cx->o.group_s / ns) reps = (int)(cx->o.group_s / ns / dt);
                if (reps < 1) reps = 1;
                if (slot_relight(cx, s, rf->direct, &dt))
                    for (r = 0; r < reps && slot_relight(cx, s, rf->direct, &dt); ++r) s->t[s->nt++] = dt;
            }
            bench_emit_slot_row(cx, bc, backend, s, rf);
            s->dev = NULL;
        }
        rad_device_destroy(dev);
    }
    for (i = 0; i < ns; ++i) {
        free(slots[i].y);
        slots[i].y = NULL;
    }
}
