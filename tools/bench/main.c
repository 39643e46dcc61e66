/* main.c - `rad bench`: the paper's Fig. 5 and 6 measured on this machine.
 *
 * For each case (the Cornell box baked at the paper's patch counts, one scene of RAD_SCENES,
 * or a synthetic S) and each compiled backend it times the three ways to relight:
 *   naive   k bounces of y = F (rho o x) with float F (RAD_MATRIX_FORM_FACTORS_F32);
 *   float   one multiply by the precomputed float RGB S (RAD_MATRIX_RGB_F32);
 *   bc1     one multiply by the compressed S (RAD_MATRIX_BC1 + outliers), per quality setting;
 * and, built with OpenBLAS, on the CPU their peers as a user would write them with it (blas.c):
 *   naive-blas  the same k bounces with cblas_sgemm / sgemv on float F;
 *   float-blas  cblas_sgemv on the three planes of the float S;
 * and reports per row the median time of a relight (upload x + multiply + read back) after
 * warm-up, its spread, the matrix bytes held and read per relight, and the relative RMS error
 * against the exact infinite-bounce solve in double (rad_bake_solve_exact) and against the
 * same number of bounces. The variants of one case and backend are timed round-robin (one
 * relight of each per round), so load from other processes hits all of them alike and their
 * ratios stay meaningful on a busy machine.
 *
 * The same run measures the machine's limits (streaming read bandwidth, FMA peak, the float
 * and BC1 multiply rates on cache-resident matrices) and shows each time as a fraction of
 * its bound. Bakes and compressions run in child processes (fork) so that their peak memory
 * is their own (getrusage ru_maxrss), and are cached under --cache (default build/bench/cache)
 * keyed by their options; the exact solutions are cached too.
 *
 * Synthetic S (--synthetic N) is built as plain arrays and compressed through the public API
 * (rad_compressed_matrix_create), like everything else here: the bench uses rad.h only (and
 * cblas.h for the peers).
 *
 * The files, by job: options.c (options), cases.c (cases and bakes), compressed.c (BC1
 * settings and their cache), synthetic.c, refs.c (references), machine.c and limits.c (the
 * host and its measured limits), blas.c (the OpenBLAS peers; blas.h, shared with rad demo),
 * timing.c (timing one backend), measure.c (one case), report.c, markdown.c and plots.c
 * (JSON/CSV/table, Markdown, gnuplot data), checks.c (Pareto front, summary, --check), util.c,
 * frame.c and frame_report.c (the whole frame: direct light + multiply + output, per stage,
 * in frame.json / frame.csv and a section of the Markdown); bench_int.h declares what they share. */
#include "bench_int.h"
#include "cliargs.h"
#include "threads.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void bench_log_fn(int level, const char *msg, void *user)
{
    bench_log *l = (bench_log *)user;
    if (level <= RAD_LOG_WARN) bench_sfmt(l->last, sizeof l->last, "%s", msg);
}

static FILE *open_out(const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f) bench_fail("%s: cannot write: %s", path, strerror(errno));
    return f;
}

int rad_cli_bench(int argc, char **argv)
{
    bench_ctx *cx;
    bench_case *cases;
    int ncases = 0, backends[RAD_BACKEND_COUNT], nbk = 0, i, rc = 0, fails = 0;
    char cmdline[1024];
    const char *env;
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(bench_help, stdout);
            return 0;
        }
    cx = (bench_ctx *)calloc(1, sizeof *cx);
    cases = (bench_case *)calloc(BENCH_MAX_CASES, sizeof *cases);
    if (!cx || !cases) {
        free(cx);
        free(cases);
        return bench_fail("out of memory");
    }
    if ((rc = bench_parse_opts(argc, argv, &cx->o)) != 0) goto out;
    cx->t_start = bench_now_s();
    bench_sfmt(cmdline, sizeof cmdline, "rad bench");
    for (i = 0; i < argc; ++i)
        bench_sfmt(cmdline + strlen(cmdline), sizeof cmdline - strlen(cmdline), " %s", argv[i]);
    cx->threads = cx->o.threads ? cx->o.threads : rad_threads_count();
    rad_threads_hooks(&cx->hooks, &cx->threads);
    cx->hooks.log = bench_log_fn;
    cx->hooks.log_user = &cx->log;
    bench_sfmt(cx->cache, sizeof cx->cache, "%s", cx->o.cache_dir ? cx->o.cache_dir : "build/bench/cache");
    env = getenv("RAD_SCENES");
    bench_sfmt(cx->scenes_dir, sizeof cx->scenes_dir, "%s", env && *env ? env : "../shared/scenes");
#ifdef RAD_HAVE_EMBREE
    strcpy(cx->visibility, "embree");
#else
    strcpy(cx->visibility, "bvh");
#endif
    if (rad_cli_mkdir_p(cx->cache) != 0) {
        rc = bench_fail("%s: cannot create: %s", cx->cache, strerror(errno));
        goto out;
    }
    if (cx->o.out_dir && rad_cli_mkdir_p(cx->o.out_dir) != 0) {
        rc = bench_fail("%s: cannot create: %s", cx->o.out_dir, strerror(errno));
        goto out;
    }
    bench_machine_info(&cx->mach);
    if (cx->o.nbackends < 0) {
        int b;
        for (b = RAD_BACKEND_AUTO + 1; b < RAD_BACKEND_COUNT; ++b)
            if (rad_backend_compiled(b)) backends[nbk++] = b;
    } else {
        for (i = 0; i < cx->o.nbackends; ++i) backends[nbk++] = cx->o.backends[i];
    }
    {
        char names[8 * RAD_BACKEND_COUNT] = "";
        int b;
        for (b = RAD_BACKEND_AUTO + 1; b < RAD_BACKEND_COUNT; ++b)
            if (rad_backend_compiled(b)) bench_sfmt(names + strlen(names), sizeof names - strlen(names), " %s", rad_backend_name(b));
        bench_note(cx->o.quiet, "%s, %d cores, %.1f GiB, load %.2f; backends:%s", cx->mach.model, cx->mach.cores,
             cx->mach.mem_gib, cx->mach.load_start[0], names);
    }

    /* the cases */
    ncases = cx->o.frame_only ? 0 : bench_list_cases(cx, cases);

    /* 1. bakes first, in child processes, before this process starts any BLAS threads */
    for (i = 0; i < ncases; ++i)
        if (!cases[i].synthetic && !cases[i].skip && bench_prepare_case(cx, &cases[i]) != 0) {
            rc = 1;
            goto out;
        }
    if (bench_frame_prepare(cx) != 0) {
        rc = 1;
        goto out;
    }
    /* 2. the machine's limits */
    bench_note(cx->o.quiet, "measuring the machine: bandwidth, FMA, cache-resident multiply rates");
    bench_measure_limits(cx);
    bench_note(cx->o.quiet, "bandwidth %.1f GB/s (best of %d read loops: %s, %d thread%s), %.1f GB/s (1 thread); FMA %.0f GFLOP/s "
                      "(%s; 1 thread %.0f); float S %.1f GFLOP/s, BC1 %.2f Gtexel/s in cache",
         cx->lim.bw_gbs, BENCH_BW_METHODS, cx->lim.bw_best_method >= 0 ? cx->lim.bw_method_name[cx->lim.bw_best_method] : "none",
         cx->lim.bw_best_threads, cx->lim.bw_best_threads == 1 ? "" : "s", cx->lim.bw1_gbs, cx->lim.fma_gflops,
         cx->lim.fma_kind ? cx->lim.fma_kind : "", cx->lim.fma1_gflops, cx->lim.float_gflops, cx->lim.bc1_gtexels);
    {
        char why[256];
        if (bench_blas_wanted(cx, why, sizeof why)) bench_note(cx->o.quiet, "OpenBLAS peers: naive-blas and float-blas rows on the CPU backend");
        else bench_note(cx->o.quiet, "no naive-blas, float-blas rows: %s", why);
    }
    /* 3. the cases */
    for (i = 0; i < ncases; ++i)
        if (bench_run_case(cx, &cases[i], backends, nbk) != 0) {
            rc = 1;
            goto out;
        }
    if (bench_frame_run(cx, backends, nbk) != 0) {
        rc = 1;
        goto out;
    }
    bench_read_loadavg(cx->mach.load_end);
    bench_mark_pareto(cx);

    /* outputs */
    if (cx->o.json_stdout) bench_write_json(cx, stdout);
    else if (cx->o.csv_stdout) bench_write_csv(cx, stdout);
    else {
        bench_write_table(cx, stdout);
        bench_frame_write_table(cx, stdout);
    }
    fflush(stdout);
    {
        const char *paths[5] = {cx->o.json_path, cx->o.csv_path, cx->o.md_path, cx->o.frame_json_path, cx->o.frame_csv_path};
        static const char *const names[5] = {"bench.json", "bench.csv", "results.md", "frame.json", "frame.csv"};
        char extra[5][BENCH_PATH + 32];
        int k;
        for (k = 0; k < 5; ++k) {
            FILE *f;
            const char *p = paths[k];
            if (k >= 3 && !bench_frame_count(cx)) continue;
            if (!p && cx->o.out_dir) {
                bench_sfmt(extra[k], sizeof extra[k], "%s/%s", cx->o.out_dir, names[k]);
                p = extra[k];
            }
            if (!p) continue;
            if (!(f = open_out(p))) {
                rc = 1;
                continue;
            }
            if (k == 0) bench_write_json(cx, f);
            else if (k == 1) bench_write_csv(cx, f);
            else if (k == 2) {
                bench_write_markdown(cx, f, cmdline);
                bench_frame_write_markdown(cx, f);
            } else if (k == 3) bench_frame_write_json(cx, f);
            else bench_frame_write_csv(cx, f);
            if (fclose(f) != 0) rc = bench_fail("%s: write failed", p);
        }
        if (cx->o.out_dir && bench_write_plot_data(cx, cx->o.out_dir) != 0) rc = bench_fail("%s: cannot write plot data", cx->o.out_dir);
    }
    if (cx->o.check) fails = bench_check_rows(cx) + bench_check_frames(cx);
    bench_print_summary(cx, fails || rc, bench_now_s() - cx->t_start);
    if (fails) rc = 1;
out:
    bench_frame_free(cx);
    free(cx->rows);
    free(cx);
    free(cases);
    return rc;
}
