/* relight_vertex.c - `rad relight --vertex-csv OUT [--vertex-transfer]`: per-vertex indirect
 * irradiance by the interpolating gather or the precomputed output transfer (rad.h). */
#include "relight_vertex.h"
#include "cliargs.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rad_cli_vertex_arg(rad_cli_vertex *v, int argc, char **argv, int *i)
{
    const char *a = argv[*i], *val = *i + 1 < argc ? argv[*i + 1] : NULL;
    if (strcmp(a, "--vertex-csv") == 0) {
        if (!val) {
            rad_cli_usage("relight", "--vertex-csv needs a path");
            return -1;
        }
        v->out = val;
        ++*i;
    } else if (strcmp(a, "--vertex-transfer") == 0) {
        v->transfer = 1;
    } else if (strcmp(a, "--vertex-i16") == 0) {
        v->i16 = 1;
    } else if (strcmp(a, "--vertex-rays") == 0) {
        if (!rad_cli_parse_u32(val, 1, 1048576, &v->rays)) {
            rad_cli_usage("relight", "--vertex-rays needs 1..1048576");
            return -1;
        }
        ++*i;
    } else if (strcmp(a, "--vertex-prune") == 0) {
        if (!val || !rad_cli_parse_float(val, &v->prune) || !(v->prune >= 0.0f && v->prune < 1.0f)) {
            rad_cli_usage("relight", "--vertex-prune needs E in [0, 1)");
            return -1;
        }
        ++*i;
    } else {
        return 0;
    }
    return 1;
}

int rad_cli_vertex_check(const rad_cli_vertex *v)
{
    if (!v->out && (v->transfer || v->rays || v->prune > 0.0f || v->i16))
        return rad_cli_usage("relight", "--vertex-* options need --vertex-csv OUT");
    if (!v->transfer && (v->rays || v->prune > 0.0f || v->i16))
        return rad_cli_usage("relight", "--vertex-rays, --vertex-prune and --vertex-i16 need --vertex-transfer");
    return 0;
}

int rad_cli_vertex_make(rad_cli_vertex *v, const rad_bake *bake, const float *patch_direct, const float *patch_indirect,
                        const float *albedo)
{
    const rad_scene *sc = rad_bake_scene(bake);
    rad_scene_info si;
    rad_bake_info bi;
    float *pos = NULL, *nrm = NULL, *out = NULL, *sum = NULL;
    size_t nt, i, n3;
    rad_result r = RAD_OK;
    int rc = 0;
    FILE *f;
    char tmp[4096];
    if (!v->out) return 0;
    rad_scene_get_info(sc, &si);
    rad_bake_get_info(bake, &bi);
    nt = si.triangle_count;
    n3 = 3 * (size_t)bi.patch_count;
    v->count = 3 * nt;
    pos = (float *)malloc(v->count * 3 * sizeof *pos + 1);
    nrm = (float *)malloc(v->count * 3 * sizeof *nrm + 1);
    out = (float *)malloc(v->count * 3 * sizeof *out + 1);
    if (!pos || !nrm || !out) rc = rad_cli_fail("out of memory");
    for (i = 0; !rc && i < nt; ++i) {
        float tv[9], tn[3];
        int c, k;
        rad_scene_get_triangle(sc, (uint32_t)i, tv, tn, NULL);
        for (c = 0; c < 3; ++c)
            for (k = 0; k < 3; ++k) {
                float cen = (tv[k] + tv[3 + k] + tv[6 + k]) / 3.0f;
                /* inside the triangle, off the edge it shares with a wall at an angle */
                pos[3 * (3 * i + (size_t)c) + (size_t)k] = tv[3 * c + k] + 1e-4f * (cen - tv[3 * c + k]);
                nrm[3 * (3 * i + (size_t)c) + (size_t)k] = tn[k];
            }
    }
    if (!rc && v->transfer) {
        rad_output_transfer_desc od;
        rad_output_transfer *t = NULL;
        double t0;
        memset(&od, 0, sizeof od);
        od.bake = bake;
        od.positions = pos;
        od.normals = nrm;
        od.count = v->count;
        od.rays = v->rays;
        od.albedo = albedo;
        od.prune = v->prune;
        od.format = v->i16 ? RAD_OUTPUT_TRANSFER_I16 : RAD_OUTPUT_TRANSFER_F32;
        sum = (float *)malloc(n3 * sizeof *sum + 1);
        if (!sum) rc = rad_cli_fail("out of memory");
        /* the final gather takes the light the surfaces reflect: direct + indirect */
        for (i = 0; !rc && i < n3; ++i) sum[i] = patch_direct[i] + patch_indirect[i];
        /* the frame's own values fix the gather's edge clamp, as rad_bake_final_gather does */
        od.reference = sum;
        t0 = rad_cli_now();
        if (!rc) r = rad_output_transfer_create(&od, &t);
        v->t_create = rad_cli_now() - t0;
        if (!rc && !r) {
            rad_output_transfer_get_info(t, &v->info);
            t0 = rad_cli_now();
            r = rad_output_transfer_evaluate(t, sum, n3, out, v->count * 3);
            v->t_evaluate = rad_cli_now() - t0;
        }
        rad_output_transfer_destroy(t);
        if (!rc && r) rc = rad_cli_fail("--vertex-transfer: %s", rad_result_string(r));
    } else if (!rc) {
        double t0 = rad_cli_now();
        r = rad_bake_gather(bake, v->count, pos, nrm, patch_indirect, out);
        v->t_evaluate = rad_cli_now() - t0;
        if (r) rc = rad_cli_fail("--vertex-csv: %s", rad_result_string(r));
    }
    if (!rc && strlen(v->out) + 8 > sizeof tmp) rc = rad_cli_fail("%s: path too long", v->out);
    if (!rc) {
        snprintf(tmp, sizeof tmp, "%s.tmp", v->out);
        f = fopen(tmp, "w");
        if (!f) {
            rc = rad_cli_fail("%s: cannot write: %s", v->out, strerror(errno));
        } else {
            fprintf(f, "triangle,corner,x,y,z,nx,ny,nz,r,g,b\n");
            for (i = 0; i < v->count; ++i)
                fprintf(f, "%lu,%lu,%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%.9g,%.9g,%.9g\n", (unsigned long)(i / 3),
                        (unsigned long)(i % 3), pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], nrm[3 * i], nrm[3 * i + 1],
                        nrm[3 * i + 2], out[3 * i], out[3 * i + 1], out[3 * i + 2]);
            if (fclose(f) != 0 || rename(tmp, v->out) != 0) {
                remove(tmp);
                rc = rad_cli_fail("%s: write failed", v->out);
            } else {
                v->written = 1;
            }
        }
    }
    free(pos);
    free(nrm);
    free(out);
    free(sum);
    return rc;
}

void rad_cli_vertex_json(const rad_cli_vertex *v)
{
    if (!v->written) return;
    printf(",\"vertices\":{\"file\":\"%s\",\"count\":%zu,\"gather\":\"%s\",\"evaluate_s\":%.6f", v->out, v->count,
           v->transfer ? "transfer" : "interp", v->t_evaluate);
    if (v->transfer)
        printf(",\"rays\":%u,\"format\":\"%s\",\"prune\":%g,\"nonzeros\":%llu,\"bytes\":%llu,\"bytes_per_vertex\":%.1f,"
               "\"create_s\":%.6f",
               v->info.rays, v->i16 ? "i16" : "f32", v->prune, (unsigned long long)v->info.nonzeros,
               (unsigned long long)v->info.bytes, v->info.bytes_per_receiver, v->t_create);
    printf("}");
}

void rad_cli_vertex_print(const rad_cli_vertex *v)
{
    if (!v->written) return;
    if (v->transfer)
        printf("vertices: %zu -> %s through the output transfer (%u rays, %.1f non-zeros and %.0f bytes per vertex; "
               "made in %.2f s, evaluated in %.3f ms)\n",
               v->count, v->out, v->info.rays, (double)v->info.nonzeros / (double)v->count, v->info.bytes_per_receiver,
               v->t_create, v->t_evaluate * 1e3);
    else
        printf("vertices: %zu -> %s by the interpolating gather (%.3f ms)\n", v->count, v->out, v->t_evaluate * 1e3);
}
