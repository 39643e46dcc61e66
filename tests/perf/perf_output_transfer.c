/* perf_output_transfer.c - the output stage (issue 12 section 2), run by `make bench-perf`: the
 * indirect irradiance at surface receivers of a Cornell box bake, by the interpolating gather
 * (rad_bake_gather of S direct) and by the precomputed output transfer (rad_output_transfer of
 * direct + S direct) at several ray counts, prunings and both weight formats, each against a
 * brute-force final gather with many rays (rad_bake_final_gather, another seed): relative RMS
 * error, memory, creation time, and the per-frame evaluation timed round-robin (medians and
 * min/max). Prints a Markdown table; asserts nothing on time.
 *     perf_output_transfer [PATCHES [RECEIVERS [REFERENCE_RAYS]]]   (defaults 1000 2000 8192) */
#include "helpers.h"
#include "sceneio.h"
#include "threads.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { ROUNDS = 9, MAXCFG = 16 };

typedef struct cfg {
    uint32_t rays;
    float prune;
    uint32_t format, gather;
    rad_output_transfer *t;
    rad_output_transfer_info info;
    double create_s, err, ms[ROUNDS];
    float *out;
} cfg;

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void stats(const double *t, int n, double *med, double *lo, double *hi)
{
    double s[ROUNDS];
    memcpy(s, t, (size_t)n * sizeof *s);
    qsort(s, (size_t)n, sizeof *s, cmp_d);
    *med = s[n / 2], *lo = s[0], *hi = s[n - 1];
}

int main(int argc, char **argv)
{
    uint32_t patches = argc > 1 ? (uint32_t)atoi(argv[1]) : 1000u;
    size_t m = argc > 2 ? (size_t)atol(argv[2]) : 2000u, i, n, k;
    uint32_t ref_rays = argc > 3 ? (uint32_t)atoi(argv[3]) : 8192u;
    static const uint32_t rays[] = {64, 256, 1024};
    static const float prunes[] = {0.0f, 0.01f, 0.05f};
    cfg cf[MAXCFG];
    int ncf = 0, threads = rad_threads_count(), c, r;
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake_desc bd;
    rad_bake *b = NULL;
    rad_bake_info bi;
    rad_direct_desc dd;
    rad_matrix sm;
    rad_final_gather_desc fg;
    rad_scene_info si;
    char err[256];
    float *pos, *nrm, *direct, *indirect, *sum, *ref, *interp;
    double *y, t0, tg[ROUNDS], interp_err;
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&cs, 0, sizeof cs);
    if (rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err)) {
        fprintf(stderr, "cornell: %s\n", err);
        return 1;
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.target_patches = patches;
    bd.hooks = hooks;
    if (rad_bake_create(&bd, &b) != RAD_OK) return 1;
    rad_bake_get_info(b, &bi);
    n = bi.patch_count;
    rad_scene_get_info(rad_bake_scene(b), &si);
    pos = (float *)malloc(3 * m * sizeof *pos);
    nrm = (float *)malloc(3 * m * sizeof *nrm);
    direct = (float *)calloc(3 * n, sizeof *direct);
    indirect = (float *)calloc(3 * n, sizeof *indirect);
    sum = (float *)calloc(3 * n, sizeof *sum);
    y = (double *)calloc(3 * n, sizeof *y);
    ref = (float *)calloc(3 * m, sizeof *ref);
    interp = (float *)calloc(3 * m, sizeof *interp);
    if (!pos || !nrm || !direct || !indirect || !sum || !y || !ref || !interp) return 1;
    /* receivers: points on the kept triangles by area (hashed), with their normals */
    {
        uint32_t seed = 99u;
        double cum = 0.0;
        size_t got = 0, t;
        for (t = 0; t < si.triangle_count && got < m; ++t) {
            float v[9], tn[3];
            double e1[3], e2[3], cr[3];
            size_t upto;
            rad_scene_get_triangle(rad_bake_scene(b), (uint32_t)t, v, tn, NULL);
            for (k = 0; k < 3; ++k) e1[k] = (double)v[3 + k] - v[k], e2[k] = (double)v[6 + k] - v[k];
            cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
            cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
            cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
            cum += 0.5 * sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
            upto = (size_t)floor(cum / si.total_area * (double)m + 0.5);
            if (upto > m) upto = m;
            for (; got < upto; ++got) {
                double r1, r2, su;
                seed = seed * 1664525u + 1013904223u;
                r1 = ((seed >> 8) + 0.5) / 16777216.0;
                seed = seed * 1664525u + 1013904223u;
                r2 = ((seed >> 8) + 0.5) / 16777216.0;
                su = sqrt(r1);
                for (k = 0; k < 3; ++k) {
                    pos[3 * got + k] = (float)((1.0 - su) * v[k] + su * (1.0 - r2) * v[3 + k] + su * r2 * v[6 + k]);
                    nrm[3 * got + k] = tn[k];
                }
            }
        }
        m = got;
    }
    /* the frame: the box's own ceiling light, S direct in double */
    memset(&dd, 0, sizeof dd);
    if (rad_bake_direct(b, &dd, direct) != RAD_OK || rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &sm) != RAD_OK ||
        rad_matrix_multiply_reference(&sm, direct, y) != RAD_OK)
        return 1;
    for (i = 0; i < 3 * n; ++i) {
        indirect[i] = (float)y[i];
        sum[i] = direct[i] + indirect[i];
    }
    memset(&fg, 0, sizeof fg);
    fg.rays = ref_rays;
    fg.seed = 424242u;
    t0 = rad_test_now();
    if (rad_bake_final_gather(b, &fg, m, pos, nrm, sum, 3 * n, ref) != RAD_OK) return 1;
    printf("Cornell box, %zu patches, %zu receivers on the surfaces (by area), %d threads; reference: "
           "rad_bake_final_gather with %u rays (seed %u), %.1f s\n\n",
           n, m, threads, ref_rays, fg.seed, rad_test_now() - t0);
    if (rad_bake_gather(b, m, pos, nrm, indirect, interp) != RAD_OK) return 1;
    interp_err = rad_test_rel_rms_f(interp, ref, 3 * m);
    for (k = 0; k <= sizeof rays / sizeof rays[0]; ++k)
        for (c = 0; c < (int)(sizeof prunes / sizeof prunes[0]) + 1 && ncf < MAXCFG; ++c) {
            rad_output_transfer_desc od;
            cfg *q = &cf[ncf];
            memset(q, 0, sizeof *q);
            /* k past the ray counts: the interpolating gather precomputed (float, int16) */
            if (k == sizeof rays / sizeof rays[0] && c != 0 && c != 3) continue;
            q->gather = k == sizeof rays / sizeof rays[0] ? RAD_OUTPUT_GATHER_INTERP : RAD_OUTPUT_GATHER_FINAL;
            q->rays = q->gather ? 0u : rays[k];
            q->prune = c < 3 ? prunes[c] : 0.0f;
            q->format = c < 3 ? RAD_OUTPUT_TRANSFER_F32 : RAD_OUTPUT_TRANSFER_I16;
            memset(&od, 0, sizeof od);
            od.bake = b;
            od.positions = pos;
            od.normals = nrm;
            od.count = m;
            od.rays = q->rays;
            od.seed = 7u;
            od.prune = q->prune;
            od.format = q->format;
            od.reference = q->gather ? indirect : sum;
            od.gather = q->gather;
            q->out = (float *)calloc(3 * m, sizeof *q->out);
            t0 = rad_test_now();
            if (!q->out || rad_output_transfer_create(&od, &q->t) != RAD_OK) return 1;
            q->create_s = rad_test_now() - t0;
            rad_output_transfer_get_info(q->t, &q->info);
            rad_output_transfer_evaluate(q->t, q->gather ? indirect : sum, 3 * n, q->out, 3 * m);
            q->err = rad_test_rel_rms_f(q->out, ref, 3 * m);
            ncf++;
        }
    /* per-frame cost, round-robin: the gather, then every transfer, in a rotated order */
    for (r = 0; r < ROUNDS; ++r)
        for (c = 0; c <= ncf; ++c) {
            int j = (c + r) % (ncf + 1);
            t0 = rad_test_now();
            if (j == ncf) {
                rad_bake_gather(b, m, pos, nrm, indirect, interp);
                tg[r] = rad_test_now() - t0;
            } else {
                rad_output_transfer_evaluate(cf[j].t, cf[j].gather ? indirect : sum, 3 * n, cf[j].out, 3 * m);
                cf[j].ms[r] = rad_test_now() - t0;
            }
        }
    {
        double med, lo, hi;
        stats(tg, ROUNDS, &med, &lo, &hi);
        printf("| output | rays | prune | weights | rel. RMS vs reference | non-zeros / receiver | bytes / receiver | "
               "create (s) | per frame (ms): median [min, max] |\n|---|---|---|---|---|---|---|---|---|\n");
        printf("| interpolating gather (rad_bake_gather) | - | - | - | %.4f | - | 0 | 0 | %.3f [%.3f, %.3f] |\n", interp_err,
               med * 1e3, lo * 1e3, hi * 1e3);
        for (c = 0; c < ncf; ++c) {
            stats(cf[c].ms, ROUNDS, &med, &lo, &hi);
            printf("| %s | %u | %g | %s | %.4f | %.1f | %.0f | %.2f | %.3f [%.3f, %.3f] |\n",
                   cf[c].gather ? "transfer, interpolating gather" : "transfer, final gather", cf[c].rays,
                   cf[c].prune, cf[c].format ? "int16" : "float", cf[c].err, (double)cf[c].info.nonzeros / (double)m,
                   cf[c].info.bytes_per_receiver, cf[c].create_s, med * 1e3, lo * 1e3, hi * 1e3);
        }
    }
    for (c = 0; c < ncf; ++c) {
        rad_output_transfer_destroy(cf[c].t);
        free(cf[c].out);
    }
    free(pos);
    free(nrm);
    free(direct);
    free(indirect);
    free(sum);
    free(y);
    free(ref);
    free(interp);
    rad_bake_destroy(b);
    rad_cli_scene_free(&cs);
    return 0;
}
