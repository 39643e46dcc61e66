/* measure.c - one case measured: its bake (or synthetic S), references, BC1 settings, and
 * the rows of every backend. */
#include "bench_int.h"
#include "blas.h"

#include <stdlib.h>
#include <string.h>

static void point_light_for(const rad_bake *bake, rad_light *l)
{
    rad_scene_info si;
    double ext = 0.0;
    int k;
    rad_scene_get_info(rad_bake_scene(bake), &si);
    memset(l, 0, sizeof *l);
    l->type = RAD_LIGHT_POINT;
    for (k = 0; k < 3; ++k) {
        double e = (double)si.bounds_max[k] - si.bounds_min[k];
        l->position[k] = 0.5f * (si.bounds_min[k] + si.bounds_max[k]);
        if (e > ext) ext = e;
    }
    /* a point in the middle of the room, slightly up; irradiance ~1 at the walls */
    l->position[1] = si.bounds_min[1] + 0.7f * (si.bounds_max[1] - si.bounds_min[1]);
    l->intensity[0] = (float)(0.25 * ext * ext);
    l->intensity[1] = (float)(0.22 * ext * ext);
    l->intensity[2] = (float)(0.18 * ext * ext);
}

int bench_run_case(bench_ctx *cx, bench_case *bc, const int *backends, int nbk)
{
    bench_refs rf;
    bench_bc1 bc1s[BENCH_MAX_SETTINGS];
    bench_setting sets[BENCH_MAX_SETTINGS];
    bench_slot slots[BENCH_MAX_SLOTS];
    bench_synth sy;
    rad_bake *bake = NULL;
    rad_matrix fm, sm;
    rad_result r;
    int nset, i, k, b, rc = 0;
    const uint32_t *ks = cx->o.bounces;
    int nk = cx->o.nbounces;
    memset(&rf, 0, sizeof rf);
    memset(&sy, 0, sizeof sy);
    memset(bc1s, 0, sizeof bc1s);
    if (bc->skip) {
        bench_note(cx->o.quiet, "%s: SKIPPED: %s", bc->scene, bc->reason);
        bench_skip_row(cx, bc, -1, "naive", ks[0], NULL, bc->reason);
        bench_skip_row(cx, bc, -1, "float", RAD_BOUNCES_INFINITE, NULL, bc->reason);
        bench_skip_row(cx, bc, -1, "bc1", RAD_BOUNCES_INFINITE, "default", bc->reason);
        return 0;
    }
    if (bc->synthetic) {
        bench_note(cx->o.quiet, "synthetic n=%u: building F and S", bc->n);
        r = bench_synth_build(&cx->hooks, bc->n, &sy);
        if (r) return bench_fail("synthetic S: %s", rad_result_string(r));
    } else {
        double t0 = bench_now_s();
        r = rad_bake_load(bc->radb, &cx->hooks, &bake);
        if (r) return bench_fail("%s: %s", bc->radb, rad_result_string(r));
        bench_note(cx->o.quiet, "%s n=%u: loaded the bake in %.1f s", bc->scene, bc->n, bench_now_s() - t0);
    }
    if (bc->synthetic) {
        bc->n = sy.n;
    } else {
        rad_bake_info info;
        rad_bake_get_info(bake, &info);
        bc->n = info.patch_count;
    }
    rf.n = bc->n;
    rf.direct = (float *)calloc((size_t)bc->n * 3, sizeof(float));
    rf.exact = (double *)calloc((size_t)bc->n * 3, sizeof(double));
    rf.sref = (double *)calloc((size_t)bc->n * 3, sizeof(double));
    if (!rf.direct || !rf.exact || !rf.sref) {
        rc = bench_fail("out of memory");
        goto done;
    }
    if (bc->synthetic) {
        bench_synth_views(&sy, &fm, &sm);
    } else if (rad_bake_get_matrix(bake, RAD_MATRIX_FORM_FACTORS_F32, &fm) || rad_bake_get_matrix(bake, RAD_MATRIX_RGB_F32, &sm)) {
        rc = bench_fail("%s: the bake holds no F or no float S", bc->radb);
        goto done;
    }
    if (bc->synthetic) {
        bench_synth_direct(&sy, rf.direct);
        rad_matrix_multiply_reference(&sm, rf.direct, rf.sref);
        memcpy(rf.exact, rf.sref, (size_t)bc->n * 3 * sizeof(double));
        rf.exact_naive = sy.neumann;
        sy.neumann = NULL;
        bench_neumann_solve(&sy, rf.direct, rf.exact_naive);
        rf.ref_s = "synthetic S in double";
        rf.ref_naive = "infinite bounces of the synthetic F in double (Neumann series)";
    } else {
        rad_direct_desc dd;
        rad_light light;
        memset(&dd, 0, sizeof dd);
        if (bc->point_light) {
            point_light_for(bake, &light);
            dd.lights = &light;
            dd.light_count = 1;
            dd.skip_emitters = 1;
        }
        r = rad_bake_direct(bake, &dd, rf.direct);
        if (r) {
            rc = bench_fail("direct light: %s", rad_result_string(r));
            goto done;
        }
        if (bench_exact_solution(cx, bc, bake, rf.direct, rf.exact)) {
            rc = 1;
            goto done;
        }
        rf.exact_naive = rf.exact;
        rad_matrix_multiply_reference(&sm, rf.direct, rf.sref);
        rf.ref_s = rf.ref_naive = "exact infinite bounces in double (rad_bake_solve_exact)";
    }
    if (bench_bounce_refs(cx, &fm, rf.direct, ks, nk, rf.kref)) {
        rc = bench_fail("out of memory (k-bounce references)");
        goto done;
    }
    nset = bench_settings(bc->sweep, cx->o.quick, bc->n, sets);
    for (i = 0; i < nset; ++i) {
        if (bench_over_budget(cx) && i > 0) {
            bench_sfmt(bc1s[i].reason, sizeof bc1s[i].reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
            bc1s[i].set = sets[i];
            continue;
        }
        bench_load_bc1_setting(cx, bc, bake, bc->synthetic ? &sy : NULL, &sets[i], &bc1s[i]);
    }
    {
        bench_cost *cost = bench_find_cost(cx, bc->scene, bc->n_target);
        if (cost && bc1s[0].ok) {
            cost->t_compress = bc1s[0].compress_s;
            cost->kb_compress = bc1s[0].peak_kb;
            cost->kb_compress_extra = bc1s[0].extra_kb;
        }
    }
    for (b = 0; b < nbk; ++b) {
        int backend = backends[b], ns = 0;
        memset(slots, 0, sizeof slots);
        for (k = 0; k < nk && ns < BENCH_MAX_SLOTS; ++k) {
            bench_slot *s = &slots[ns++];
            s->variant = "naive";
            s->bounces = ks[k];
            s->kidx = k;
            s->m = fm;
            s->m.bounces = ks[k];
        }
        slots[ns].variant = "float";
        slots[ns].bounces = RAD_BOUNCES_INFINITE;
        slots[ns++].m = sm;
        /* the OpenBLAS peers of naive and float, on the CPU, in the same round-robin */
        if (backend == RAD_BACKEND_CPU && bench_blas_wanted(cx, NULL, 0)) {
            for (k = 0; k < nk && ns < BENCH_MAX_SLOTS; ++k) {
                bench_slot *s = &slots[ns++];
                s->variant = "naive-blas";
                s->blas = 1;
                s->bounces = ks[k];
                s->kidx = k;
                s->m = fm;
                s->m.bounces = ks[k];
            }
            if (ns < BENCH_MAX_SLOTS) {
                slots[ns].variant = "float-blas";
                slots[ns].blas = 1;
                slots[ns].bounces = RAD_BOUNCES_INFINITE;
                slots[ns++].m = sm;
            }
        }
        for (i = 0; i < nset && ns < BENCH_MAX_SLOTS; ++i) {
            bench_slot *s = &slots[ns++];
            s->variant = "bc1";
            s->bounces = RAD_BOUNCES_INFINITE;
            s->bc1 = &bc1s[i];
            if (bc1s[i].ok) s->m = bc1s[i].m;
            else {
                s->failed = 1;
                bench_sfmt(s->reason, sizeof s->reason, "%s", bc1s[i].reason);
            }
        }
        if (cx->o.portable && backend == RAD_BACKEND_CPU && bc1s[0].ok && ns < BENCH_MAX_SLOTS) {
            bench_slot *s = &slots[ns++];
            s->variant = "bc1";
            s->bounces = RAD_BOUNCES_INFINITE;
            s->bc1 = &bc1s[0];
            s->m = bc1s[0].m;
            s->portable = 1;
        }
        if (!rad_backend_compiled(backend)) {
            for (i = 0; i < ns; ++i) {
                slots[i].failed = 1;
                bench_sfmt(slots[i].reason, sizeof slots[i].reason, "backend '%s' is not compiled into this build",
                         rad_backend_name(backend));
                bench_emit_slot_row(cx, bc, backend, &slots[i], &rf);
            }
            continue;
        }
        /* The CPU rows carry the targets: they are always timed (each case's timing is bounded
         * by group_s anyway); the budget skips only the other backends' rows. */
        if (backend != RAD_BACKEND_CPU && bench_over_budget(cx)) {
            for (i = 0; i < ns; ++i) {
                slots[i].failed = 1;
                bench_sfmt(slots[i].reason, sizeof slots[i].reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
                bench_emit_slot_row(cx, bc, backend, &slots[i], &rf);
            }
            continue;
        }
        bench_note(cx->o.quiet, "%s n=%u: timing %d variants on %s", bc->scene, bc->n, ns, rad_backend_name(backend));
        bench_run_backend(cx, bc, backend, slots, ns, &rf);
    }
done:
    for (i = 0; i < BENCH_MAX_SETTINGS; ++i) bench_bc1_free(&bc1s[i]);
    bench_refs_free(&rf);
    bench_synth_free(&sy);
    rad_bake_destroy(bake);
    return rc;
}
