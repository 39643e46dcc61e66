/* cmd_bake.c - `rad bake`: scene -> .radb (voxel patches, form factors, transfer matrix). */
#include "cli.h"
#include "threads.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *bake_help =
    "usage: rad bake SCENE|cornell -o OUT.radb [options]\n"
    "  Voxelizes the scene into patches, computes form factors and the multi-bounce\n"
    "  transfer matrix S = sum_{i=1..k} (F diag(rho))^i, and saves it.\n"
    "  -o, --output FILE       the .radb file to write (required)\n"
    "  --patches N             target patch count (default 1024)\n"
    "  --voxel H               voxel size in scene units (instead of --patches)\n"
    "  --bounces K|inf         bounces in S (default inf: exact (I - F diag(rho))^-1 - I)\n"
    "  --visibility V          voxel|bvh|embree|none (default: embree when built, else bvh)\n"
    "  --samples N             sample points per patch for form factors (default 16)\n"
    "  --no-form-factors       do not store F in the file (no naive variant, no exact check)\n"
    "  --format float|bc1      storage of S (default float; bc1 = the paper's compressed texture)\n"
    "  --shift S               bc1: log range in e-folds below the largest dense entry (default 8)\n"
    "  --threshold T           bc1: outliers kept exact: VALUE, entries:F, energy:F or none\n"
    "                          (default entries:0.005)\n"
    "  --compress-target E     bc1: relit error against the float S to stay within, measured\n"
    "                          with probe lights; tries shifts 8/6/11, then 1..16 % exact, until met\n"
    "                          (default 0.01 unless --shift/--threshold are given; off to disable)\n"
    "  --reorder R             bc1: none|curve|chain|sketch|default (default: chain, sketch for large n)\n"
    "  --quality Q             bc1: encoder level 0..2 (default 1; 2 is ~20x slower for ~4% less error)\n"
    "  --keep-float            bc1: also keep the float S in the file\n"
    "  --tile-size N           bc1: block-sparse tile edge in texels, a multiple of 4 (default 64)\n"
    "  --dense                 bc1: store every block (no tile index, never block-sparse)\n"
    "  --target-error E        choose the voxel size for a relative image error E (0 < E <= 1)\n"
    "                          from three coarse probe bakes (error ~ C h^p; docs/accuracy.md)\n"
    "  --no-cull               keep hidden surface (default: no patches for surface that no ray\n"
    "                          from the open scene reaches, e.g. under objects, inside closed ones)\n"
    "  --no-balance            keep the form-factor rows as traced (default: rows that lose light\n"
    "                          to clutter inside voxels are raised towards the measured fraction\n"
    "                          of their hemisphere that hits the scene; docs/accuracy.md)\n"
    "  --max-memory MB         refuse bakes whose matrices need more (default: physical memory)\n"
    RAD_CLI_SCENE_OPTS_HELP
    "  --threads N             worker threads (default: all cores)\n"
    "  --quiet                 no progress bar\n"
    "  --json                  machine-readable summary on stdout\n";

/* rad bake's own options, taken out of argv before rad_cli_bake_opts_parse (which rad demo
 * shares): --no-cull, --no-balance and --target-error E. Returns 0, or the usage exit status. */
static int bake_own_opts(int argc, char **argv, char **rest, int *nrest, int *no_cull,
                         int *no_balance, double *target)
{
    int i;
    *nrest = 0;
    *no_cull = 0;
    *no_balance = 0;
    *target = 0.0;
    for (i = 0; i < argc; ++i) {
        if (strcmp(argv[i], "--no-cull") == 0) {
            *no_cull = 1;
        } else if (strcmp(argv[i], "--no-balance") == 0) {
            *no_balance = 1;
        } else if (strcmp(argv[i], "--target-error") == 0) {
            const char *v = i + 1 < argc ? argv[i + 1] : NULL;
            char *end = NULL;
            double e = v ? strtod(v, &end) : 0.0;
            if (!v || end == v || *end || !(e > 0.0 && e <= 1.0))
                return rad_cli_usage("bake", "--target-error needs a relative error E with 0 < E <= 1 (e.g. 0.05)");
            *target = e;
            i++;
        } else {
            rest[(*nrest)++] = argv[i];
        }
    }
    return 0;
}

int rad_cli_bake(int argc, char **argv)
{
    rad_cli_bake_opts o;
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake *bake = NULL;
    rad_cli_stages sc;
    rad_cli_rays cr;
    rad_bake_info info;
    rad_scene_info si;
    rad_target_result tr;
    char **rest;
    double t_load = 0, t_save, t, target = 0.0;
    int rc, threads, nrest, no_cull, no_balance;
    rad_result r;
    if (rad_cli_wants_help(argc, argv)) {
        fputs(bake_help, stdout);
        return 0;
    }
    rest = (char **)malloc(((size_t)argc + 1) * sizeof *rest);
    if (!rest) return rad_cli_fail("out of memory");
    rc = bake_own_opts(argc, argv, rest, &nrest, &no_cull, &no_balance, &target);
    if (!rc) rc = rad_cli_bake_opts_parse("bake", nrest, rest, &o, 1);
    free(rest);
    if (rc) return rc;
    if (target > 0.0 && (o.patches || o.voxel > 0.0f))
        return rad_cli_usage("bake", "give one of --target-error, --patches and --voxel");
    memset(&hooks, 0, sizeof hooks);
    memset(&tr, 0, sizeof tr);
    threads = o.threads ? o.threads : rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    memset(&cr, 0, sizeof cr);
    memset(&cs, 0, sizeof cs);
    o.no_cull = no_cull;
    o.no_balance = no_balance;
    o.target_error = target;
    rc = rad_cli_bake_run(&o, &hooks, &cs, &bake, &sc, &cr, &t_load, &tr);
    if (rc) {
        rad_cli_scene_free(&cs);
        rad_cli_rays_close(&cr);
        return rc;
    }
    t = rad_cli_now();
    r = rad_bake_save(bake, o.out);
    t_save = rad_cli_now() - t;
    if (r) {
        rc = rad_cli_fail("%s: cannot save: %s", o.out, rad_result_string(r));
    } else {
        double area_frac;
        rad_bake_get_info(bake, &info);
        rad_scene_get_info(cs.scene, &si);
        area_frac = si.total_area > 0.0 ? info.culled_area / si.total_area : 0.0;
        if (o.json) {
            char bounces[32];
            rad_cli_bounces_json(bounces, info.bounces);
            printf("{\"command\":\"bake\",\"scene\":\"%s\",\"output\":\"%s\",\"triangles\":%lu,"
                   "\"degenerate_triangles\":%lu,\"duplicate_triangles\":%lu,\"duplicate_area\":%.9g,\"patches\":%u,\"voxel_size\":%.9g,\"grid\":[%u,%u,%u],"
                   "\"bounces\":%s,\"visibility\":\"%s\",\"samples\":%u,\"rays\":%llu,"
                   "\"bytes_s\":%llu,\"bytes_f\":%llu,\"max_row_sum\":%.9g,\"spectral_radius\":%.9g,"
                   "\"format\":\"%s\",\"bytes_matrix\":%llu,\"bytes_per_element\":%.6g,\"outliers\":%llu,"
                   "\"shift\":%.6g,\"reorder\":\"%s\",\"quality\":%u,\"log_rmse\":%.6g,\"s_rel_rmse\":%.6g,"
                   "\"outlier_fraction\":%.6g,\"compress_target\":%.6g,\"compress_probe_error\":%.6g,"
                   "\"compress_candidates\":%u,"
                   "\"cull\":%s,\"culled_patches\":%u,\"culled_partial\":%u,\"culled_area\":%.9g,"
                   "\"culled_area_fraction\":%.6g,\"balance\":%s,\"closure\":%.6g,"
                   "\"row_sum_traced\":%.6g,\"row_sum\":%.6g,\"rows_raised\":%u,\"balance_sweeps\":%u,",
                   o.scene, o.out, (unsigned long)si.triangle_count, (unsigned long)si.degenerate_triangles,
                   (unsigned long)si.duplicate_triangles, si.duplicate_area,
                   info.patch_count, info.voxel_size, info.grid[0], info.grid[1], info.grid[2],
                   bounces, o.visibility, info.samples_total, (unsigned long long)info.rays_traced,
                   (unsigned long long)info.bytes_s, (unsigned long long)info.bytes_f, info.max_row_sum,
                   info.spectral_radius, info.format == RAD_FORMAT_BC1 ? "bc1" : "float",
                   (unsigned long long)info.bytes_matrix,
                   (double)info.bytes_matrix / ((double)info.patch_count * info.patch_count),
                   (unsigned long long)info.outlier_count, info.shift, rad_cli_reorder_name(info.reorder), rad_cli_quality_level(info.quality),
                   info.log_rmse, info.s_rel_rmse,
                   (double)info.outlier_count / ((double)info.patch_count * info.patch_count), info.target_error,
                   info.target_probe_error, info.target_candidates, no_cull ? "false" : "true", info.culled_patches,
                   info.culled_partial, info.culled_area, area_frac,
                   info.closure_mean > 0.0 ? "true" : "false", info.closure_mean, info.row_sum_traced,
                   info.row_sum_mean, info.rows_raised, info.balance_sweeps);
            /* the OBJ's vt kept as the bake's lightmap UVs (and why not, when it has some) */
            printf("\"lightmap_uvs\":%s,", si.has_uvs ? "true" : "false");
            if (cs.uv_note[0]) {
                printf("\"lightmap_uvs_note\":");
                rad_cli_json_string(cs.uv_note);
                printf(",");
            }
            if (target > 0.0)
                printf("\"target_error\":{\"target\":%.6g,\"estimated_error\":%.6g,\"voxel_size\":%.9g,"
                       "\"patches_estimated\":%u,\"order\":%.4g,\"coeff\":%.6g,\"correlation\":%.3g,"
                       "\"probe_patches\":[%u,%u,%u],\"probe_voxel\":[%.6g,%.6g,%.6g],"
                       "\"probe_diff\":[%.6g,%.6g,%.6g],\"memory_clamped\":%s,"
                       "\"coarse_clamped\":%s,\"seconds\":%.3f},",
                       target, tr.error_est, tr.voxel, tr.patches_est, tr.order, tr.coeff, tr.correlation,
                       tr.probe_patches[0], tr.probe_patches[1], tr.probe_patches[2], tr.probe_voxel[0],
                       tr.probe_voxel[1], tr.probe_voxel[2], tr.probe_diff[0], tr.probe_diff[1], tr.probe_diff02,
                       tr.memory_clamped ? "true" : "false",
                       tr.coarse_clamped ? "true" : "false", tr.seconds);
            printf("\"timings\":{\"load\":%.6f,\"target\":%.6f,\"voxelize\":%.6f,\"form_factors\":%.6f,"
                   "\"transfer\":%.6f,\"compress\":%.6f,\"save\":%.6f}}\n",
                   t_load, tr.seconds, rad_cli_stages_seconds(&sc, "voxelize"), rad_cli_stages_seconds(&sc, "form_factors"),
                   rad_cli_stages_seconds(&sc, "transfer"), rad_cli_stages_seconds(&sc, "compress"), t_save);
        } else {
            if (target > 0.0)
                printf("target error %.3g: voxel %.4g (about %u patches), estimated error %.3g "
                       "(error ~ %.3g h^%.2f, probe correlation %.2f, from probes of %u/%u/%u patches%s, %.1fs)\n",
                       target, tr.voxel, tr.patches_est, tr.error_est, tr.coeff, tr.order, tr.correlation, tr.probe_patches[0],
                       tr.probe_patches[1], tr.probe_patches[2],
                       tr.memory_clamped ? "; clamped by --max-memory" : tr.coarse_clamped ? "; clamped to 2x the coarsest probe" : "",
                       tr.seconds);
            printf("baked %s -> %s: %u patches (voxel %.4g, grid %ux%ux%u), %s bounces, S as %s %.2f MB "
                   "(%.3g bytes/element), voxelize %.2fs, form factors %.2fs, transfer %.2fs, compress %.2fs\n",
                   o.scene, o.out, info.patch_count, info.voxel_size, info.grid[0], info.grid[1], info.grid[2],
                   rad_cli_bounces_text(info.bounces), info.format == RAD_FORMAT_BC1 ? "bc1" : "float",
                   (double)info.bytes_matrix / 1e6, (double)info.bytes_matrix / ((double)info.patch_count * info.patch_count),
                   rad_cli_stages_seconds(&sc, "voxelize"), rad_cli_stages_seconds(&sc, "form_factors"), rad_cli_stages_seconds(&sc, "transfer"),
                   rad_cli_stages_seconds(&sc, "compress"));
            if (si.has_uvs)
                printf("lightmap UVs: the OBJ's vt, kept in the bake (relight --lightmap uses them; --lightmap-atlas "
                       "for an automatic atlas)\n");
            else if (cs.uv_note[0])
                printf("note: %s (relight --lightmap makes an automatic atlas)\n", cs.uv_note);
            if (no_cull)
                printf("culling off (--no-cull): hidden surface kept\n");
            else
                printf("culled hidden surface: %u patches dropped, %u trimmed, %.4g of %.4g area (%.2f%%)\n",
                       info.culled_patches, info.culled_partial, info.culled_area, si.total_area, 100.0 * area_frac);
            if (info.closure_mean > 0.0)
                printf("row balancing: mean form-factor row sum %.3f as traced -> %.3f (hemisphere closure "
                       "%.3f), %u rows raised, %u sweeps\n",
                       info.row_sum_traced, info.row_sum_mean, info.closure_mean, info.rows_raised,
                       info.balance_sweeps);
            else
                printf("row balancing off (%s): mean form-factor row sum %.3f\n",
                       no_balance ? "--no-balance" : "no visibility", info.row_sum_mean);
        }
    }
    rad_bake_destroy(bake);
    rad_cli_rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}
