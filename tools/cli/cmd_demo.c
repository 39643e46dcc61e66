/* cmd_demo.c - `rad demo`: bake and relight the built-in Cornell box, print a table. */
#include "cli.h"
#include "cliargs.h"
#include "threads.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double rel_rms(const float *a, const double *ref, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        double d = a[i] - ref[i];
        num += d * d;
        den += ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

int rad_cli_demo(int argc, char **argv)
{
    const char *outdir = "build/demo";
    rad_cli_bake_opts o;
    int json = 0, i, rc, threads, backend = RAD_BACKEND_CPU, spp = 16;
    char **rest = calloc((size_t)argc + 1, sizeof(char *));
    int nrest = 0;
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake *bake = NULL, *loaded = NULL;
    rad_cli_stages sc;
    rad_cli_rays cr;
    rad_bake_info info;
    rad_direct_desc dd;
    rad_cli_relight_result rr;
    double t_load = 0, t_save, t_reload, t_exact, t_naive, err_s, err_naive, *exact, *naive;
    char path_radb[4200], path_png[4200], path_hdr[4200], path_csv[4200];
    float *rgb = NULL;
    double t_render = 0;
    rad_matrix fm;
    rad_result r;
    double t;
    if (rad_cli_wants_help(argc, argv)) {
        printf("usage: rad demo [--out DIR] [--patches N] [--backend B] [--spp N] [--json] [--quiet]\n"
               "  Bakes and relights the built-in Cornell box; writes DIR/cornell.png, .hdr, .radb and\n"
               "  patches.csv, and prints what each step did, how long it took, memory, and the error of\n"
               "  the float S result against the exact solution in double precision.\n");
        free(rest);
        return 0;
    }
    if (!rest) return rad_cli_fail("out of memory");
    for (i = 0; i < argc; ++i) {
        if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) outdir = argv[++i];
        else if (strcmp(argv[i], "--json") == 0) json = 1;
        else if (strcmp(argv[i], "--backend") == 0 && i + 1 < argc) {
            backend = rad_backend_from_name(argv[++i]);
            if (backend < 0) { free(rest); return rad_cli_usage("demo", "--backend must be one of " RAD_BACKEND_NAMES); }
        } else if (strcmp(argv[i], "--spp") == 0 && i + 1 < argc) {
            uint32_t u;
            if (!rad_cli_parse_u32(argv[++i], 1, 1024, &u)) { free(rest); return rad_cli_usage("demo", "--spp needs 1..1024"); }
            spp = (int)u;
        } else rest[nrest++] = argv[i];
    }
    rest[nrest++] = "cornell";
    rc = rad_cli_bake_opts_parse("demo", nrest, rest, &o, 0);
    free(rest);
    if (rc) return rc;
    if (!o.patches && !(o.voxel > 0.0f)) o.patches = 1500;
    o.keep_f = 1;
    if (rad_cli_mkdir_p(outdir) != 0) return rad_cli_fail("%s: cannot create directory: %s", outdir, strerror(errno));
    snprintf(path_radb, sizeof path_radb, "%s/cornell.radb", outdir);
    snprintf(path_png, sizeof path_png, "%s/cornell.png", outdir);
    snprintf(path_hdr, sizeof path_hdr, "%s/cornell.hdr", outdir);
    snprintf(path_csv, sizeof path_csv, "%s/patches.csv", outdir);
    memset(&hooks, 0, sizeof hooks);
    threads = o.threads ? o.threads : rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    memset(&cr, 0, sizeof cr);
    rc = rad_cli_bake_run(&o, &hooks, &cs, &bake, &sc, &cr, &t_load, NULL);
    if (rc) goto out;
    t = rad_cli_now();
    r = rad_bake_save(bake, path_radb);
    t_save = rad_cli_now() - t;
    if (r) { rc = rad_cli_fail("%s: %s", path_radb, rad_result_string(r)); goto out; }
    /* Relight from the file, as an engine would. */
    t = rad_cli_now();
    r = rad_bake_load(path_radb, &hooks, &loaded);
    t_reload = rad_cli_now() - t;
    if (r) { rc = rad_cli_fail("%s: %s", path_radb, rad_result_string(r)); goto out; }
    rad_bake_get_info(loaded, &info);
    memset(&dd, 0, sizeof dd);
    dd.emitter_samples = 16;
    dd.visibility = RAD_VISIBILITY_BVH;
    if (cr.use_embree) {
        rad_cli_rays_close(&cr);
    }
    if (rad_cli_rays_open(&cr, rad_bake_scene(loaded), strcmp(o.visibility, "embree") == 0, &dd.custom_visibility)) {
        rc = 1;
        goto out;
    }
    if (cr.use_embree) dd.visibility = RAD_VISIBILITY_CUSTOM;
    rc = rad_cli_relight_compute(loaded, &dd, backend, RAD_MATRIX_RGB_F32, 8, 21, 0, &hooks, &rr);
    if (rc) goto out;
    exact = calloc((size_t)rr.n * 3, sizeof(double));
    naive = calloc((size_t)rr.n * 3, sizeof(double));
    if (!exact || !naive) { free(exact); free(naive); rc = rad_cli_fail("out of memory"); goto out_rr; }
    t = rad_cli_now();
    r = rad_bake_solve_exact(loaded, rr.direct, exact);
    t_exact = rad_cli_now() - t;
    if (r) { free(exact); free(naive); rc = rad_cli_fail("exact solve: %s", rad_result_string(r)); goto out_rr; }
    rad_bake_get_matrix(loaded, RAD_MATRIX_FORM_FACTORS_F32, &fm);
    fm.bounces = 8;
    t = rad_cli_now();
    rad_matrix_multiply_reference(&fm, rr.direct, naive);
    t_naive = rad_cli_now() - t;
    err_s = rel_rms(rr.indirect, exact, (size_t)rr.n * 3);
    {
        float *nf = malloc((size_t)rr.n * 3 * sizeof(float));
        size_t k;
        if (!nf) { free(exact); free(naive); rc = rad_cli_fail("out of memory"); goto out_rr; }
        for (k = 0; k < (size_t)rr.n * 3; ++k) nf[k] = (float)naive[k];
        err_naive = rel_rms(nf, exact, (size_t)rr.n * 3);
        free(nf);
    }
    free(exact);
    free(naive);
    rc = rad_cli_write_patch_csv(path_csv, loaded, rr.direct, rr.indirect);
    if (!rc) rc = rad_cli_render_image(loaded, &dd, rr.indirect, &cs.camera, 256, 256, spp, &cr, 1, &rgb, &t_render);
    if (!rc) rc = rad_cli_write_image(path_png, 256, 256, rgb, 0.0f);
    if (!rc) rc = rad_cli_write_image(path_hdr, 256, 256, rgb, 0.0f);
    if (!rc) {
        double sd[3] = {0, 0, 0}, sI[3] = {0, 0, 0}, area = 0;
        size_t np, k;
        rad_patch *pp;
        rad_bake_get_patches(loaded, NULL, 0, &np);
        pp = calloc(np ? np : 1, sizeof *pp);
        if (!pp) { rc = rad_cli_fail("out of memory"); goto out_rr; }
        rad_bake_get_patches(loaded, pp, np, &np);
        for (k = 0; k < np; ++k) {
            int c;
            area += pp[k].area;
            for (c = 0; c < 3; ++c) {
                sd[c] += pp[k].area * rr.direct[3 * k + c];
                sI[c] += pp[k].area * rr.indirect[3 * k + c];
            }
        }
        free(pp);
        if (json) {
            char bounces[32];
            rad_cli_bounces_json(bounces, info.bounces);
            printf("{\"command\":\"demo\",\"scene\":\"cornell\",\"patches\":%u,\"voxel_size\":%.9g,\"bounces\":%s,"
                   "\"backend\":\"%s\",\"visibility\":\"%s\",\"bytes_s\":%llu,\"bytes_f\":%llu,\"rays\":%llu,"
                   "\"max_row_sum\":%.9g,\"spectral_radius\":%.9g,"
                   "\"timings\":{\"load\":%.6f,\"voxelize\":%.6f,\"form_factors\":%.6f,\"transfer\":%.6f,\"save\":%.6f,"
                   "\"reload\":%.6f,\"direct\":%.6f,\"upload\":%.6f,\"multiply\":%.6f,\"multiply_min\":%.6f,"
                   "\"multiply_max\":%.6f,\"naive8\":%.6f,\"exact_solve\":%.6f,\"render\":%.6f},"
                   "\"error_vs_exact\":{\"float_s\":%.6g,\"naive8\":%.6g},"
                   "\"mean_direct\":[%.9g,%.9g,%.9g],\"mean_indirect\":[%.9g,%.9g,%.9g],"
                   "\"images\":[\"%s\",\"%s\"],\"radb\":\"%s\",\"patch_csv\":\"%s\"}\n",
                   info.patch_count, info.voxel_size, bounces, rad_backend_name(rr.backend), o.visibility,
                   (unsigned long long)info.bytes_s, (unsigned long long)info.bytes_f,
                   (unsigned long long)info.rays_traced, info.max_row_sum, info.spectral_radius, t_load,
                   rad_cli_stages_seconds(&sc, "voxelize"), rad_cli_stages_seconds(&sc, "form_factors"), rad_cli_stages_seconds(&sc, "transfer"),
                   t_save, t_reload, rr.t_direct, rr.t_upload, rr.t_multiply_median, rr.t_multiply_min,
                   rr.t_multiply_max, t_naive, t_exact, t_render, err_s, err_naive, sd[0] / area, sd[1] / area,
                   sd[2] / area, sI[0] / area, sI[1] / area, sI[2] / area, path_png, path_hdr, path_radb, path_csv);
        } else {
            printf("rad demo: built-in Cornell box (measured data, holed ceiling), backend %s, visibility %s\n",
                   rad_backend_name(rr.backend), o.visibility);
            printf("  %-34s %10s  %s\n", "step", "time", "what");
            printf("  %-34s %8.1f ms  %u patches, voxel %.1f mm, grid %ux%ux%u\n", "voxelize",
                   rad_cli_stages_seconds(&sc, "voxelize") * 1e3, info.patch_count, info.voxel_size, info.grid[0], info.grid[1], info.grid[2]);
            printf("  %-34s %8.1f ms  %llu visibility rays, max row sum %.4f\n", "form factors F",
                   rad_cli_stages_seconds(&sc, "form_factors") * 1e3, (unsigned long long)info.rays_traced, info.max_row_sum);
            printf("  %-34s %8.1f ms  S = (I - F diag(rho))^-1 - I, spectral radius %.4f\n", "transfer matrix S",
                   rad_cli_stages_seconds(&sc, "transfer") * 1e3, info.spectral_radius);
            printf("  %-34s %8.1f ms  %s (S %.1f MB + F %.1f MB)\n", "save + reload .radb", (t_save + t_reload) * 1e3,
                   path_radb, info.bytes_s / 1e6, info.bytes_f / 1e6);
            printf("  %-34s %8.1f ms  from the light, 16 shadow rays per emitter triangle\n", "direct light on patches",
                   rr.t_direct * 1e3);
            printf("  %-34s %8.3f ms  median of 21 (min %.3f, max %.3f)\n", "relight: indirect = S * direct",
                   rr.t_multiply_median * 1e3, rr.t_multiply_min * 1e3, rr.t_multiply_max * 1e3);
            printf("  %-34s %8.3f ms  8 products with F (float F, double sums)\n", "naive radiosity, 8 bounces", t_naive * 1e3);
            printf("  %-34s %8.1f ms  LU in double, infinite bounces\n", "exact solve (reference)", t_exact * 1e3);
            printf("  %-34s %8.1f ms  %s, %s (256x256, %d spp)\n", "render", t_render * 1e3, path_png, path_hdr, spp);
            printf("  relative RMS error vs exact: float S %.2e, naive 8 bounces %.2e\n", err_s, err_naive);
            printf("  area-mean irradiance: direct (%.4g %.4g %.4g), indirect (%.4g %.4g %.4g)\n", sd[0] / area,
                   sd[1] / area, sd[2] / area, sI[0] / area, sI[1] / area, sI[2] / area);
            printf("  memory: S %.1f MB float RGB, F %.1f MB\n", info.bytes_s / 1e6, info.bytes_f / 1e6);
        }
    }
out_rr:
    rad_cli_relight_free(&rr);
out:
    free(rgb);
    rad_bake_destroy(bake);
    rad_bake_destroy(loaded);
    rad_cli_rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}
