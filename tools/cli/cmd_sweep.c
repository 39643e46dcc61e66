/* cmd_sweep.c - `rad sweep`: compress a float bake many ways and measure bytes, time and error. */
#include "cli.h"
#include "cliargs.h"
#include "threads.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *sweep_help =
    "usage: rad sweep BAKE.radb [options]\n"
    "  Compresses one float bake many ways and measures each: bytes, compression time, BC1\n"
    "  error in log levels, relative error of S, relit error against float S (and against the\n"
    "  exact solve when F is stored), CPU multiply time. Lists are comma-separated.\n"
    "  --shift LIST        e.g. 8,12,16 (default 8)\n"
    "  --threshold LIST    e.g. entries:0.005,energy:0.5,none (default entries:0.005)\n"
    "  --reorder LIST      e.g. none,curve,chain (default chain)\n"
    "  --quality LIST      e.g. 0,1,2 (default 1)\n"
    "  --light SPEC        as in rad relight (default: the scene's emitters)\n"
    "  --repeat N          multiplies timed per setting (default 11)\n"
    "  --csv FILE          write the table as CSV\n"
    "  --json              one JSON object per line on stdout\n";

static int split_list(const char *arg, char out[][64], int max)
{
    int n = 0;
    const char *p = arg;
    while (*p && n < max) {
        const char *q = strchr(p, ',');
        size_t len = q ? (size_t)(q - p) : strlen(p);
        if (len == 0 || len >= 64) return -1;
        memcpy(out[n], p, len);
        out[n][len] = '\0';
        n++;
        if (!q) break;
        p = q + 1;
    }
    return n;
}

int rad_cli_sweep(int argc, char **argv)
{
    const char *path = NULL, *csv = NULL;
    char shifts[16][64], thresholds[16][64], reorders[8][64], qualities[4][64];
    int ns = 1, nt = 1, nr = 1, nq = 1, json = 0, i, a, b2, c2, d2, rc = 0, threads, nlights = 0;
    uint32_t repeat = 11;
    rad_light lights[RAD_CLI_MAX_LIGHTS];
    rad_hooks hooks;
    rad_bake *bake = NULL;
    rad_bake_info info;
    rad_direct_desc dd;
    rad_cli_relight_result base;
    double *exact = NULL;
    FILE *out = NULL;
    rad_result r;
    if (rad_cli_wants_help(argc, argv)) {
        fputs(sweep_help, stdout);
        return 0;
    }
    strcpy(shifts[0], "8");
    strcpy(thresholds[0], "entries:0.005");
    strcpy(reorders[0], "chain");
    strcpy(qualities[0], "1");
    for (i = 0; i < argc; ++i) {
        const char *o = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(o, "--shift") == 0) {
            if (!v || (ns = split_list(v, shifts, 16)) < 1) return rad_cli_usage("sweep", "--shift needs a list");
            i++;
        } else if (strcmp(o, "--threshold") == 0) {
            if (!v || (nt = split_list(v, thresholds, 16)) < 1) return rad_cli_usage("sweep", "--threshold needs a list");
            i++;
        } else if (strcmp(o, "--reorder") == 0) {
            if (!v || (nr = split_list(v, reorders, 8)) < 1) return rad_cli_usage("sweep", "--reorder needs a list");
            i++;
        } else if (strcmp(o, "--quality") == 0) {
            if (!v || (nq = split_list(v, qualities, 4)) < 1) return rad_cli_usage("sweep", "--quality needs a list");
            i++;
        } else if (strcmp(o, "--light") == 0) {
            if (!v || nlights >= RAD_CLI_MAX_LIGHTS || !rad_cli_parse_light(v, &lights[nlights])) return rad_cli_usage("sweep", "%s", RAD_CLI_LIGHT_ERROR);
            nlights++;
            i++;
        } else if (strcmp(o, "--repeat") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1000, &repeat)) return rad_cli_usage("sweep", "--repeat needs 1..1000");
            i++;
        } else if (strcmp(o, "--csv") == 0) {
            if (!v) return rad_cli_usage("sweep", "--csv needs a path");
            csv = v;
            i++;
        } else if (strcmp(o, "--json") == 0) {
            json = 1;
        } else if (o[0] == '-' && o[1]) {
            return rad_cli_usage("sweep", "unknown option '%s'", o);
        } else if (!path) {
            path = o;
        } else {
            return rad_cli_usage("sweep", "unexpected argument '%s'", o);
        }
    }
    if (!path) return rad_cli_usage("sweep", "missing BAKE.radb");
    memset(&hooks, 0, sizeof hooks);
    threads = rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    r = rad_bake_load(path, &hooks, &bake);
    if (r) return rad_cli_fail("%s: %s", path, rad_result_string(r));
    rad_bake_get_info(bake, &info);
    memset(&dd, 0, sizeof dd);
    dd.lights = lights;
    dd.light_count = (size_t)nlights;
    dd.skip_emitters = nlights > 0;
    rc = rad_cli_relight_compute(bake, &dd, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, 8, (int)repeat, 0, NULL, &hooks, &base);
    if (rc) {
        rad_bake_destroy(bake);
        return rc;
    }
    exact = calloc((size_t)base.n * 3, sizeof(double));
    if (!exact || rad_bake_solve_exact(bake, base.direct, exact) != RAD_OK) {
        free(exact);
        exact = NULL; /* no F stored: only the comparison against float S */
    }
    if (csv) {
        out = fopen(csv, "w");
        if (!out) {
            rc = rad_cli_fail("%s: cannot write: %s", csv, strerror(errno));
            goto done;
        }
        fprintf(out, "patches,shift,threshold,reorder,quality,bytes,bytes_per_element,outliers,compress_s,log_rmse,"
                     "s_rel_rmse,relit_err_vs_float,relit_err_vs_exact,multiply_ms,float_multiply_ms\n");
    }
    if (!json)
        printf("%6s %5s %-14s %-7s %2s %10s %6s %8s %8s %8s %9s %10s %10s %9s\n", "n", "shift", "threshold", "reorder",
               "q", "bytes", "B/elem", "outliers", "comp_s", "logRMSE", "S_relRMS", "err_float", "err_exact", "mult_ms");
    for (a = 0; a < ns; ++a)
        for (b2 = 0; b2 < nt; ++b2)
            for (c2 = 0; c2 < nr; ++c2)
                for (d2 = 0; d2 < nq; ++d2) {
                    rad_compress_desc cd;
                    rad_bake *cb = NULL;
                    rad_bake_info ci;
                    rad_cli_relight_result rr;
                    double t, tcomp, ef, ee = -1;
                    size_t k;
                    uint32_t qv;
                    memset(&cd, 0, sizeof cd);
                    cd.format = RAD_FORMAT_BC1;
                    if (!rad_cli_parse_float(shifts[a], &cd.shift) || !(cd.shift > 0)) { rc = rad_cli_usage("sweep", "bad shift '%s'", shifts[a]); goto done; }
                    if (!rad_cli_parse_threshold(thresholds[b2], &cd)) { rc = rad_cli_usage("sweep", "bad threshold '%s'", thresholds[b2]); goto done; }
                    if (strcmp(reorders[c2], "none") == 0) cd.reorder = RAD_REORDER_NONE;
                    else if (strcmp(reorders[c2], "curve") == 0) cd.reorder = RAD_REORDER_CURVE;
                    else if (strcmp(reorders[c2], "chain") == 0) cd.reorder = RAD_REORDER_CHAIN;
                    else if (strcmp(reorders[c2], "sketch") == 0) cd.reorder = RAD_REORDER_SKETCH;
                    else { rc = rad_cli_usage("sweep", "bad reorder '%s'", reorders[c2]); goto done; }
                    if (!rad_cli_parse_u32(qualities[d2], 0, 2, &qv)) { rc = rad_cli_usage("sweep", "bad quality '%s'", qualities[d2]); goto done; }
                    cd.quality = RAD_QUALITY_FAST + qv;
                    t = rad_cli_now();
                    r = rad_bake_compress(bake, &cd, &cb);
                    tcomp = rad_cli_now() - t;
                    if (r) { rc = rad_cli_fail("compress: %s", rad_result_string(r)); goto done; }
                    rad_bake_get_info(cb, &ci);
                    rc = rad_cli_relight_compute(cb, &dd, RAD_BACKEND_CPU, RAD_MATRIX_BC1, 8, (int)repeat, 0, NULL, &hooks, &rr);
                    if (rc) { rad_bake_destroy(cb); goto done; }
                    {
                        double num = 0, den = 0, ne = 0, de = 0;
                        for (k = 0; k < (size_t)rr.n * 3; ++k) {
                            double dlt = (double)rr.indirect[k] - base.indirect[k];
                            num += dlt * dlt;
                            den += (double)base.indirect[k] * base.indirect[k];
                            if (exact) {
                                dlt = (double)rr.indirect[k] - exact[k];
                                ne += dlt * dlt;
                                de += exact[k] * exact[k];
                            }
                        }
                        ef = den > 0 ? sqrt(num / den) : 0;
                        if (exact) ee = de > 0 ? sqrt(ne / de) : 0;
                    }
                    if (json)
                        printf("{\"patches\":%u,\"shift\":%s,\"threshold\":\"%s\",\"reorder\":\"%s\",\"quality\":%u,"
                               "\"bytes\":%llu,\"bytes_per_element\":%.6g,\"outliers\":%llu,\"compress_s\":%.4f,"
                               "\"log_rmse\":%.6g,\"s_rel_rmse\":%.6g,\"relit_err_vs_float\":%.6g,\"relit_err_vs_exact\":%.6g,"
                               "\"multiply_ms\":%.6g,\"float_multiply_ms\":%.6g}\n",
                               rr.n, shifts[a], thresholds[b2], reorders[c2], qv, (unsigned long long)ci.bytes_matrix,
                               (double)ci.bytes_matrix / ((double)rr.n * rr.n), (unsigned long long)ci.outlier_count, tcomp,
                               ci.log_rmse, ci.s_rel_rmse, ef, ee, rr.t_multiply_median * 1e3, base.t_multiply_median * 1e3);
                    else
                        printf("%6u %5s %-14s %-7s %2u %10llu %6.3f %8llu %8.2f %8.3f %9.3e %10.3e %10.3e %9.3f\n", rr.n,
                               shifts[a], thresholds[b2], reorders[c2], qv, (unsigned long long)ci.bytes_matrix,
                               (double)ci.bytes_matrix / ((double)rr.n * rr.n), (unsigned long long)ci.outlier_count, tcomp,
                               ci.log_rmse, ci.s_rel_rmse, ef, ee, rr.t_multiply_median * 1e3);
                    if (out)
                        fprintf(out, "%u,%s,%s,%s,%u,%llu,%.6g,%llu,%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", rr.n, shifts[a],
                                thresholds[b2], reorders[c2], qv, (unsigned long long)ci.bytes_matrix,
                                (double)ci.bytes_matrix / ((double)rr.n * rr.n), (unsigned long long)ci.outlier_count,
                                tcomp, ci.log_rmse, ci.s_rel_rmse, ef, ee, rr.t_multiply_median * 1e3,
                                base.t_multiply_median * 1e3);
                    rad_cli_relight_free(&rr);
                    rad_bake_destroy(cb);
                }
    if (!json)
        printf("float S: %llu bytes (12 per element), multiply %.3f ms\n", (unsigned long long)info.bytes_s,
               base.t_multiply_median * 1e3);
done:
    if (out && fclose(out) != 0 && !rc) rc = rad_cli_fail("%s: write failed", csv);
    free(exact);
    rad_cli_relight_free(&base);
    rad_bake_destroy(bake);
    return rc;
}
