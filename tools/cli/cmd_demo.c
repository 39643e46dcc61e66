/* cmd_demo.c - `rad demo`: bake and relight the built-in Cornell box, print a table: the float S,
 * the compressed S (BC1) and, built with OpenBLAS, cblas_sgemv on the float S side by side. */
#include "compare.h"
#include "blas.h"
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


static int cmp_secs(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

#define DEMO_REPEAT 21

/* The compressed S beside the float one: compressed from the loaded bake (the default BC1
 * setting) and uploaded to a device of the same backend; built with OpenBLAS, cblas_sgemv on
 * the float S too. The three relights (float S on the demo's own device, BC1, OpenBLAS) are
 * timed in DEMO_REPEAT rounds, one of each per round in a rotating order, after two warm-up
 * rounds: load from other processes then hits them alike, as in rad bench. */
typedef struct demo_bc1 {
    rad_bake *bake;
    rad_bake_info info;
    double t_compress, t_upload, ms_median, ms_min, ms_max;
    double s_ms_median, s_ms_min, s_ms_max; /* float S in the same rounds */
    float *indirect;
    /* OpenBLAS peer */
    int blas;
    char blas_device[192], blas_why[256];
    double blas_ms_median, blas_ms_min, blas_ms_max;
    float *blas_indirect;
} demo_bc1;

static void demo_bc1_free(demo_bc1 *b)
{
    rad_bake_destroy(b->bake);
    free(b->indirect);
    free(b->blas_indirect);
    memset(b, 0, sizeof *b);
}

/* Median, min and max in ms of DEMO_REPEAT calls; t[] in seconds, sorted in place. */
static void demo_stats(double *t, double *med, double *mn, double *mx)
{
    qsort(t, DEMO_REPEAT, sizeof(double), cmp_secs);
    *med = t[DEMO_REPEAT / 2] * 1e3;
    *mn = t[0] * 1e3;
    *mx = t[DEMO_REPEAT - 1] * 1e3;
}

static int demo_run_bc1(const rad_bake *loaded, rad_device *sdev, const float *direct, int backend, int threads,
                        const rad_hooks *hooks, demo_bc1 *b)
{
    rad_compress_desc cd;
    rad_device_desc dev_desc;
    rad_device *dev = NULL;
    bench_blas *bl = NULL;
    rad_matrix m, sm;
    rad_result r;
    double t, times[3][DEMO_REPEAT];
    float *ys;
    size_t n3;
    int i, k;
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    t = rad_cli_now();
    r = rad_bake_compress(loaded, &cd, &b->bake);
    b->t_compress = rad_cli_now() - t;
    if (r) return rad_cli_fail("BC1 compression: %s", rad_result_string(r));
    rad_bake_get_info(b->bake, &b->info);
    n3 = (size_t)b->info.patch_count * 3;
    b->indirect = calloc(n3, sizeof(float));
    b->blas_indirect = calloc(n3, sizeof(float));
    ys = calloc(n3, sizeof(float));
    if (!b->indirect || !b->blas_indirect || !ys) {
        free(ys);
        return rad_cli_fail("out of memory");
    }
    memset(&dev_desc, 0, sizeof dev_desc);
    dev_desc.backend = backend;
    dev_desc.hooks = *hooks;
    r = rad_device_create(&dev_desc, &dev);
    if (!r) r = rad_bake_get_matrix(b->bake, RAD_MATRIX_BC1, &m);
    if (!r) {
        t = rad_cli_now();
        r = rad_device_upload_matrix(dev, &m);
        b->t_upload = rad_cli_now() - t;
    }
    if (r) {
        rad_device_destroy(dev);
        free(ys);
        return rad_cli_fail("BC1 on '%s': %s", rad_backend_name(backend), rad_result_string(r));
    }
    /* the library a user would reach for: cblas_sgemv on the three planes of the float S */
    if (rad_bake_get_matrix(loaded, RAD_MATRIX_RGB_F32, &sm) == RAD_OK) {
        bl = bench_blas_create(&sm, threads, direct, b->blas_why, sizeof b->blas_why);
        if (bl) snprintf(b->blas_device, sizeof b->blas_device, "%s", bench_blas_desc(bl));
    } else {
        snprintf(b->blas_why, sizeof b->blas_why, "the bake holds no float S");
    }
    for (i = 0; !r && i < DEMO_REPEAT + 2; ++i)
        for (k = 0; !r && k < 3; ++k) {
            int v = (i + k) % 3; /* 0 float S, 1 BC1, 2 OpenBLAS */
            if (v == 2 && !bl) continue;
            t = rad_cli_now();
            if (v == 0) r = rad_device_relight(sdev, direct, n3, ys, n3);
            else if (v == 1) r = rad_device_relight(dev, direct, n3, b->indirect, n3);
            else bench_blas_relight(bl, direct, b->blas_indirect);
            if (i >= 2) times[v][i - 2] = rad_cli_now() - t;
        }
    rad_device_destroy(dev);
    bench_blas_destroy(bl);
    free(ys);
    if (r) return rad_cli_fail("relight on '%s': %s", rad_backend_name(backend), rad_result_string(r));
    demo_stats(times[0], &b->s_ms_median, &b->s_ms_min, &b->s_ms_max);
    demo_stats(times[1], &b->ms_median, &b->ms_min, &b->ms_max);
    if (bl) {
        demo_stats(times[2], &b->blas_ms_median, &b->blas_ms_min, &b->blas_ms_max);
        b->blas = 1;
    }
    return 0;
}

/* The JSON string s with quotes, backslashes and control characters replaced. */
static void demo_json_safe(char *dst, size_t size, const char *s)
{
    size_t k;
    for (k = 0; s[k] && k + 1 < size; ++k)
        dst[k] = s[k] == '"' || s[k] == '\\' || (unsigned char)s[k] < 32 ? '_' : s[k];
    if (size) dst[k < size ? k : size - 1] = 0;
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
    double err_bc1 = 0, err_bc1_vs_s = 0, err_blas = 0, err_blas_vs_s = 0, err_img_bc1 = 0;
    char path_radb[4200], path_png[4200], path_hdr[4200], path_csv[4200], path_bc1[4200];
    float *rgb = NULL, *rgb_bc1 = NULL;
    double t_render = 0, t_render_bc1 = 0;
    demo_bc1 bc;
    rad_matrix fm;
    rad_result r;
    double t;
    if (rad_cli_wants_help(argc, argv)) {
        printf("usage: rad demo [--out DIR] [--patches N] [--backend B] [--spp N] [--json] [--quiet]\n"
               "  Bakes and relights the built-in Cornell box; writes DIR/cornell.png, .hdr, .radb and\n"
               "  patches.csv, and prints what each step did, how long it took, memory, and the error of\n"
               "  the float S result against the exact solution in double precision. The same relight\n"
               "  through the compressed S (BC1: bytes, time, error; image DIR/cornell_bc1.png) and, when\n"
               "  built with OpenBLAS, with cblas_sgemv on the float S, are shown beside it.\n");
        free(rest);
        return 0;
    }
    if (!rest) return rad_cli_fail("out of memory");
    memset(&bc, 0, sizeof bc);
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
    snprintf(path_bc1, sizeof path_bc1, "%s/cornell_bc1.png", outdir);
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
    rc = rad_cli_relight_compute(loaded, &dd, backend, RAD_MATRIX_RGB_F32, 8, 21, 0, NULL, &hooks, &rr);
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
    rc = demo_run_bc1(loaded, rr.dev, rr.direct, rr.backend, threads, &hooks, &bc);
    if (!rc) {
        size_t n3 = (size_t)rr.n * 3;
        /* errors of float results in float against the double solve */
        err_bc1 = rel_rms(bc.indirect, exact, n3);
        err_bc1_vs_s = rad_compare_rel_rms(bc.indirect, rr.indirect, n3);
        if (bc.blas) {
            err_blas = rel_rms(bc.blas_indirect, exact, n3);
            err_blas_vs_s = rad_compare_rel_rms(bc.blas_indirect, rr.indirect, n3);
        }
    }
    free(exact);
    free(naive);
    if (rc) goto out_rr;
    rc = rad_cli_write_patch_csv(path_csv, loaded, rr.direct, rr.indirect);
    if (!rc) rc = rad_cli_render_image(loaded, &dd, rr.indirect, &cs.camera, 256, 256, spp, &cr, 1, NULL, NULL, &rgb, &t_render);
    if (!rc) rc = rad_cli_write_image(path_png, 256, 256, rgb, 0.0f);
    if (!rc) rc = rad_cli_write_image(path_hdr, 256, 256, rgb, 0.0f);
    /* the same render with the indirect light of the BC1 S: the image a user of the
     * compressed matrix sees, and its difference from the float S image */
    if (!rc) rc = rad_cli_render_image(loaded, &dd, bc.indirect, &cs.camera, 256, 256, spp, &cr, 1, NULL, NULL, &rgb_bc1, &t_render_bc1);
    if (!rc) rc = rad_cli_write_image(path_bc1, 256, 256, rgb_bc1, 0.0f);
    if (!rc) err_img_bc1 = rad_compare_rel_rms(rgb_bc1, rgb, (size_t)256 * 256 * 3);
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
                   "\"images\":[\"%s\",\"%s\"],\"radb\":\"%s\",\"patch_csv\":\"%s\",",
                   info.patch_count, info.voxel_size, bounces, rad_backend_name(rr.backend), o.visibility,
                   (unsigned long long)info.bytes_s, (unsigned long long)info.bytes_f,
                   (unsigned long long)info.rays_traced, info.max_row_sum, info.spectral_radius, t_load,
                   rad_cli_stages_seconds(&sc, "voxelize"), rad_cli_stages_seconds(&sc, "form_factors"), rad_cli_stages_seconds(&sc, "transfer"),
                   t_save, t_reload, rr.t_direct, rr.t_upload, rr.t_multiply_median, rr.t_multiply_min,
                   rr.t_multiply_max, t_naive, t_exact, t_render, err_s, err_naive, sd[0] / area, sd[1] / area,
                   sd[2] / area, sI[0] / area, sI[1] / area, sI[2] / area, path_png, path_hdr, path_radb, path_csv);
            /* the float S relight in ms, beside the BC1 one and the OpenBLAS one */
            printf("\"float_s\":{\"bytes\":%llu,\"relight_ms\":%.6g,\"relight_min_ms\":%.6g,\"relight_max_ms\":%.6g,"
                   "\"rel_error_vs_exact\":%.6g},",
                   (unsigned long long)info.bytes_s, bc.s_ms_median, bc.s_ms_min, bc.s_ms_max, err_s);
            printf("\"bc1\":{\"bytes\":%llu,\"bytes_per_element\":%.6g,\"outliers\":%llu,\"compress_s\":%.6f,"
                   "\"upload_s\":%.6f,\"relight_ms\":%.6g,\"relight_min_ms\":%.6g,\"relight_max_ms\":%.6g,"
                   "\"rel_error_vs_float_s\":%.6g,\"rel_error_vs_exact\":%.6g,\"image\":\"%s\","
                   "\"image_rel_error_vs_float_s\":%.6g,\"render\":%.6f,\"speedup_vs_float_s\":%.6g},",
                   (unsigned long long)bc.info.bytes_matrix, (double)bc.info.bytes_matrix / ((double)rr.n * rr.n),
                   (unsigned long long)bc.info.outlier_count, bc.t_compress, bc.t_upload, bc.ms_median, bc.ms_min,
                   bc.ms_max, err_bc1_vs_s, err_bc1, path_bc1, err_img_bc1, t_render_bc1, bc.s_ms_median / bc.ms_median);
            if (bc.blas) {
                char dev[192];
                demo_json_safe(dev, sizeof dev, bc.blas_device);
                printf("\"float_blas\":{\"available\":true,\"device\":\"%s\",\"bytes\":%llu,\"relight_ms\":%.6g,"
                       "\"relight_min_ms\":%.6g,\"relight_max_ms\":%.6g,\"rel_error_vs_float_s\":%.6g,"
                       "\"rel_error_vs_exact\":%.6g,\"bc1_speedup\":%.6g}}\n",
                       dev, (unsigned long long)info.bytes_s, bc.blas_ms_median, bc.blas_ms_min, bc.blas_ms_max,
                       err_blas_vs_s, err_blas, bc.blas_ms_median / bc.ms_median);
            } else {
                char why[256];
                demo_json_safe(why, sizeof why, bc.blas_why);
                printf("\"float_blas\":{\"available\":false,\"reason\":\"%s\"}}\n", why);
            }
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
            printf("  %-34s %8.1f ms  default setting: %.2f MB = %.3f bytes/element (float S: 12), 1/%.1f of float S\n",
                   "compress S to BC1", bc.t_compress * 1e3, bc.info.bytes_matrix / 1e6,
                   (double)bc.info.bytes_matrix / ((double)rr.n * rr.n), (double)info.bytes_s / (double)bc.info.bytes_matrix);
            {
                double q = bc.s_ms_median / bc.ms_median;
                printf("  %-34s %8.3f ms  median of 21 (min %.3f, max %.3f); float S %.3f ms in the same rounds: "
                       "BC1 %.1fx %s\n",
                       "relight through BC1 S", bc.ms_median, bc.ms_min, bc.ms_max, bc.s_ms_median, q >= 1.0 ? q : 1.0 / q,
                       q >= 1.0 ? "faster" : "slower");
            }
            if (bc.blas) {
                double q = bc.blas_ms_median / bc.ms_median;
                printf("  %-34s %8.3f ms  median of 21 (min %.3f, max %.3f), same rounds: %s; BC1 %.1fx %s\n",
                       "relight, OpenBLAS on float S", bc.blas_ms_median, bc.blas_ms_min, bc.blas_ms_max, bc.blas_device,
                       q >= 1.0 ? q : 1.0 / q, q >= 1.0 ? "faster" : "slower");
            }
            else
                printf("  %-34s %8s     %s\n", "relight, OpenBLAS on float S", "-", bc.blas_why);
            printf("  %-34s %8.3f ms  8 products with F (float F, double sums)\n", "naive radiosity, 8 bounces", t_naive * 1e3);
            printf("  %-34s %8.1f ms  LU in double, infinite bounces\n", "exact solve (reference)", t_exact * 1e3);
            printf("  %-34s %8.1f ms  %s, %s (256x256, %d spp)\n", "render", t_render * 1e3, path_png, path_hdr, spp);
            printf("  %-34s %8.1f ms  %s (relit through BC1; %.2f%% from the float S image)\n", "render, BC1 S",
                   t_render_bc1 * 1e3, path_bc1, 100.0 * err_img_bc1);
            printf("  relative RMS error vs exact: float S %.2e, naive 8 bounces %.2e\n", err_s, err_naive);
            printf("  relative RMS error of BC1 S: %.2e vs exact, %.2e vs float S", err_bc1, err_bc1_vs_s);
            if (bc.blas) printf("; OpenBLAS float S %.2e vs exact", err_blas);
            printf("\n");
            printf("  area-mean irradiance: direct (%.4g %.4g %.4g), indirect (%.4g %.4g %.4g)\n", sd[0] / area,
                   sd[1] / area, sd[2] / area, sI[0] / area, sI[1] / area, sI[2] / area);
            printf("  memory: S %.1f MB float RGB, F %.1f MB\n", info.bytes_s / 1e6, info.bytes_f / 1e6);
            printf("  memory: BC1 S %.2f MB (blocks + %llu outliers + permutation + row scales)\n",
                   bc.info.bytes_matrix / 1e6, (unsigned long long)bc.info.outlier_count);
        }
    }
out_rr:
    rad_cli_relight_free(&rr);
out:
    demo_bc1_free(&bc);
    free(rgb);
    free(rgb_bc1);
    rad_bake_destroy(bake);
    rad_bake_destroy(loaded);
    rad_cli_rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}
