/* cmd_viewfactor.c - `rad viewfactor`: the form factor between two groups of an OBJ. */
#include "cli.h"
#include "cliargs.h"
#include "threads.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *viewfactor_help =
    "usage: rad viewfactor SCENE.obj|cornell --from GROUP --to GROUP [options]\n"
    "  Area-weighted form factor from one o/g group to another, on the original triangles\n"
    "  (exact point-to-triangle integrals, occlusion by the whole scene).\n"
    "  --samples N      sample points on the 'from' group (default 4096)\n"
    "  --visibility V   bvh|embree|none (default bvh)\n"
    "  --json           {\"from\":...,\"to\":...,\"F\":..., \"F_reverse\":..., ...}\n";

int rad_cli_viewfactor(int argc, char **argv)
{
    const char *scene_arg = NULL, *from = NULL, *to = NULL, *vis = "bvh";
    uint32_t samples = 4096;
    int json = 0, i, gf, gt, rc = 0, threads;
    rad_hooks hooks;
    rad_cli_scene cs;
    char err[512];
    rad_result r;
    uint8_t *mf, *mt;
    rad_view_factor_desc vd;
    double F = 0, Fr = 0, af = 0, at = 0, t;
    rad_cli_rays cr;
    if (rad_cli_wants_help(argc, argv)) {
        fputs(viewfactor_help, stdout);
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--from") == 0) {
            if (!v) return rad_cli_usage("viewfactor", "--from needs a group name");
            from = v; i++;
        } else if (strcmp(a, "--to") == 0) {
            if (!v) return rad_cli_usage("viewfactor", "--to needs a group name");
            to = v; i++;
        } else if (strcmp(a, "--samples") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1u << 22, &samples)) return rad_cli_usage("viewfactor", "--samples needs 1..4194304");
            i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || (strcmp(v, "bvh") && strcmp(v, "embree") && strcmp(v, "none")))
                return rad_cli_usage("viewfactor", "--visibility must be bvh, embree or none");
            vis = v; i++;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (a[0] == '-' && a[1]) {
            return rad_cli_usage("viewfactor", "unknown option '%s'", a);
        } else if (!scene_arg) {
            scene_arg = a;
        } else {
            return rad_cli_usage("viewfactor", "unexpected argument '%s'", a);
        }
    }
    if (!scene_arg || !from || !to) return rad_cli_usage("viewfactor", "needs SCENE, --from GROUP and --to GROUP");
    memset(&hooks, 0, sizeof hooks);
    threads = rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    r = rad_cli_scene_load(scene_arg, &hooks, &cs, err, sizeof err);
    if (r) return rad_cli_fail("%s", err);
    gf = rad_obj_find_group(&cs.obj, from);
    gt = rad_obj_find_group(&cs.obj, to);
    if (gf < 0 || gt < 0) {
        rc = rad_cli_fail("%s: no group named '%s'", scene_arg, gf < 0 ? from : to);
        rad_cli_scene_free(&cs);
        return rc;
    }
    mf = calloc(cs.obj.triangle_count, 1);
    mt = calloc(cs.obj.triangle_count, 1);
    if (!mf || !mt) {
        free(mf); free(mt);
        rad_cli_scene_free(&cs);
        return rad_cli_fail("out of memory");
    }
    for (i = 0; i < (int)cs.obj.triangle_count; ++i) {
        mf[i] = cs.obj.tri_group[i] == (uint32_t)gf;
        mt[i] = cs.obj.tri_group[i] == (uint32_t)gt;
    }
    memset(&vd, 0, sizeof vd);
    vd.samples = samples;
    vd.visibility = strcmp(vis, "none") == 0 ? RAD_VISIBILITY_NONE : RAD_VISIBILITY_BVH;
    if (rad_cli_rays_open(&cr, cs.scene, strcmp(vis, "embree") == 0, &vd.custom_visibility)) {
        free(mf); free(mt);
        rad_cli_scene_free(&cs);
        return 1;
    }
    if (cr.use_embree) vd.visibility = RAD_VISIBILITY_CUSTOM;
    t = rad_cli_now();
    vd.from_mask = mf;
    vd.to_mask = mt;
    r = rad_scene_view_factor(cs.scene, &vd, &F);
    if (!r) {
        vd.from_mask = mt;
        vd.to_mask = mf;
        r = rad_scene_view_factor(cs.scene, &vd, &Fr);
    }
    t = rad_cli_now() - t;
    if (r) {
        rc = rad_cli_fail("viewfactor: %s", rad_result_string(r));
    } else {
        uint32_t k;
        for (k = 0; k < cs.obj.triangle_count; ++k) {
            const float *p = cs.obj.positions;
            const uint32_t *ix = cs.obj.indices + 3 * k;
            double e1[3], e2[3], c[3];
            int q;
            for (q = 0; q < 3; ++q) {
                e1[q] = p[3 * ix[1] + q] - p[3 * ix[0] + q];
                e2[q] = p[3 * ix[2] + q] - p[3 * ix[0] + q];
            }
            c[0] = e1[1] * e2[2] - e1[2] * e2[1];
            c[1] = e1[2] * e2[0] - e1[0] * e2[2];
            c[2] = e1[0] * e2[1] - e1[1] * e2[0];
            if (mf[k]) af += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
            if (mt[k]) at += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        }
        if (json)
            printf("{\"from\":\"%s\",\"to\":\"%s\",\"F\":%.9g,\"F_reverse\":%.9g,\"area_from\":%.9g,\"area_to\":%.9g,"
                   "\"reciprocity_error\":%.3g,\"samples\":%u,\"visibility\":\"%s\",\"seconds\":%.4f}\n",
                   from, to, F, Fr, af, at, (af * F - at * Fr) / (af * F > 0 ? af * F : 1.0), samples, vis, t);
        else
            printf("F(%s -> %s) = %.6f   F(%s -> %s) = %.6f   (A %.6g, %.6g; %.3fs)\n", from, to, F, to, from, Fr, af,
                   at, t);
    }
    free(mf);
    free(mt);
    rad_cli_rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}
