/* cmd_info.c - `rad info`: what a .radb holds. */
#include "cli.h"

#include <stdio.h>
#include <string.h>

static void info_json_name(const char *nm)
{
    size_t c;
    for (c = 0; nm[c]; ++c) {
        unsigned char ch = (unsigned char)nm[c];
        if (ch == '"' || ch == '\\') printf("\\%c", ch);
        else if (ch < 32) printf("\\u%04x", ch);
        else putchar(ch);
    }
}

/* `rad info SCENE`: what rad_scene_create keeps of an OBJ (or the built-in box). */
static int info_scene(const char *path, const rad_cli_scene_opts *so, int json)
{
    rad_cli_scene cs;
    rad_scene_info si;
    char err[512];
    uint32_t m;
    double all;
    if (rad_cli_scene_load_opts(path, NULL, so, &cs, err, sizeof err)) return rad_cli_fail("%s", err);
    rad_scene_get_info(cs.scene, &si);
    all = si.total_area + si.duplicate_area;
    if (json) {
        printf("{\"scene\":");
        rad_cli_json_string(path);
        printf(",\"input_triangles\":%lu,\"triangles\":%lu,\"degenerate_triangles\":%lu,\"duplicate_triangles\":%lu,"
               "\"duplicate_area\":%.9g,\"duplicate_area_fraction\":%.6g,\"emissive_triangles\":%lu,\"area\":%.9g,"
               "\"bounds\":[[%.9g,%.9g,%.9g],[%.9g,%.9g,%.9g]],\"lightmap_uvs\":%s,\"materials\":[",
               (unsigned long)cs.obj.triangle_count, (unsigned long)si.triangle_count, (unsigned long)si.degenerate_triangles,
               (unsigned long)si.duplicate_triangles, si.duplicate_area, all > 0.0 ? si.duplicate_area / all : 0.0,
               (unsigned long)si.emissive_triangles, si.total_area, si.bounds_min[0], si.bounds_min[1], si.bounds_min[2],
               si.bounds_max[0], si.bounds_max[1], si.bounds_max[2], si.has_uvs ? "true" : "false");
        for (m = 0; m < (uint32_t)si.material_count; ++m) {
            rad_material mv;
            const char *nm = "";
            rad_scene_get_material(cs.scene, m, &mv, &nm);
            printf("%s{\"name\":\"", m ? "," : "");
            info_json_name(nm);
            printf("\",\"albedo\":[%.9g,%.9g,%.9g],\"emission\":[%.9g,%.9g,%.9g]}", mv.albedo[0], mv.albedo[1], mv.albedo[2],
                   mv.emission[0], mv.emission[1], mv.emission[2]);
        }
        printf("]}\n");
    } else {
        printf("%s: %lu triangles kept of %lu (%lu degenerate, %lu duplicates of %.4g%% of the area dropped), "
               "%lu emissive, %lu materials, area %.6g\n",
               path, (unsigned long)si.triangle_count, (unsigned long)cs.obj.triangle_count,
               (unsigned long)si.degenerate_triangles, (unsigned long)si.duplicate_triangles,
               all > 0.0 ? 100.0 * si.duplicate_area / all : 0.0, (unsigned long)si.emissive_triangles,
               (unsigned long)si.material_count, si.total_area);
        printf("  bounds %.6g,%.6g,%.6g .. %.6g,%.6g,%.6g\n", si.bounds_min[0], si.bounds_min[1], si.bounds_min[2],
               si.bounds_max[0], si.bounds_max[1], si.bounds_max[2]);
        if (si.has_uvs) printf("  lightmap UVs: the OBJ's vt (a bake keeps them)\n");
        else if (cs.uv_note[0]) printf("  note: %s\n", cs.uv_note);
    }
    rad_cli_scene_free(&cs);
    return 0;
}

int rad_cli_info(int argc, char **argv)
{
    const char *path = NULL;
    int json = 0, i;
    rad_bake *bake;
    rad_bake_info in;
    rad_scene_info si;
    rad_result r;
    char bounces[32];
    rad_cli_scene_opts so;
    memset(&so, 0, sizeof so);
    if (rad_cli_wants_help(argc, argv)) {
        printf("usage: rad info BAKE.radb|SCENE.obj|cornell [--json]\n"
               "  Prints what a bake holds, or what a scene keeps after load (triangles, degenerate\n"
               "  and duplicate ones dropped, materials). For a scene:\n" RAD_CLI_SCENE_OPTS_HELP);
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        char err[160];
        int took;
        if (strcmp(argv[i], "--json") == 0) json = 1;
        else if ((took = rad_cli_scene_opt(argv[i], i + 1 < argc ? argv[i + 1] : NULL, &so, err, sizeof err)) != 0) {
            if (took < 0) return rad_cli_usage("info", "%s", err);
            i++;
        } else if (argv[i][0] == '-' && argv[i][1]) return rad_cli_usage("info", "unknown option '%s'", argv[i]);
        else if (!path) path = argv[i];
        else return rad_cli_usage("info", "unexpected argument '%s'", argv[i]);
    }
    if (!path) return rad_cli_usage("info", "missing BAKE.radb (or SCENE.obj)");
    if (!rad_cli_ends_with(path, ".radb")) return info_scene(path, &so, json);
    r = rad_bake_load(path, NULL, &bake);
    if (r) return rad_cli_fail("%s: %s", path, rad_result_string(r));
    rad_bake_get_info(bake, &in);
    rad_scene_get_info(rad_bake_scene(bake), &si);
    rad_cli_bounces_json(bounces, in.bounces);
    if (json)
        printf("{\"file\":\"%s\",\"patches\":%u,\"voxel_size\":%.9g,\"grid\":[%u,%u,%u],\"bounces\":%s,"
               "\"triangles\":%lu,\"samples\":%u,\"bytes_s\":%llu,\"bytes_f\":%llu,\"max_row_sum\":%.9g,"
               "\"spectral_radius\":%.9g,\"format\":\"%s\",\"bytes_matrix\":%llu,\"bytes_per_element\":%.6g,"
               "\"bytes_per_element_float_f\":4,\"bytes_per_element_float_s\":12,\"outliers\":%llu,\"shift\":%.6g,"
               "\"reorder\":\"%s\",\"quality\":%u,\"log_rmse\":%.6g,\"s_rel_rmse\":%.6g,"
               "\"tile_size\":%u,\"tiles_stored\":%u,\"tiles_total\":%u,\"file_version\":%u,\"library_version\":\"%s\","
               "\"duplicate_triangles\":%lu,\"duplicate_area\":%.9g,\"outlier_fraction\":%.6g,"
               "\"compress_target\":%.6g,\"compress_probe_error\":%.6g,\"compress_candidates\":%u,\"lightmap_uvs\":%s",
               path, in.patch_count, in.voxel_size, in.grid[0], in.grid[1], in.grid[2],
               bounces, (unsigned long)si.triangle_count,
               in.samples_total, (unsigned long long)in.bytes_s, (unsigned long long)in.bytes_f, in.max_row_sum,
               in.spectral_radius, in.format == RAD_FORMAT_BC1 ? "bc1" : "float", (unsigned long long)in.bytes_matrix,
               (double)in.bytes_matrix / ((double)in.patch_count * in.patch_count), (unsigned long long)in.outlier_count,
               in.shift, rad_cli_reorder_name(in.reorder), rad_cli_quality_level(in.quality), in.log_rmse, in.s_rel_rmse,
               in.tile_size, in.tiles_stored, in.tiles_total, in.file_version, rad_version(),
               (unsigned long)si.duplicate_triangles, si.duplicate_area,
               (double)in.outlier_count / ((double)in.patch_count * in.patch_count), in.target_error,
               in.target_probe_error, in.target_candidates, si.has_uvs ? "true" : "false");
    if (json) {
        /* the materials, by the names --albedo and --emitter take */
        uint32_t m;
        printf(",\"materials\":[");
        for (m = 0; m < (uint32_t)si.material_count; ++m) {
            rad_material mv;
            const char *nm = "";
            rad_scene_get_material(rad_bake_scene(bake), m, &mv, &nm);
            printf("%s{\"name\":\"", m ? "," : "");
            info_json_name(nm);
            printf("\",\"albedo\":[%.9g,%.9g,%.9g],\"emission\":[%.9g,%.9g,%.9g]}", mv.albedo[0], mv.albedo[1], mv.albedo[2],
                   mv.emission[0], mv.emission[1], mv.emission[2]);
        }
        printf("]}\n");
    } else {
        double nn = (double)in.patch_count * in.patch_count;
        printf("%s: %u patches, voxel %.6g, grid %ux%ux%u, bounces %s, %lu triangles, max row sum %.6f, "
               "spectral radius %.6f\n",
               path, in.patch_count, in.voxel_size, in.grid[0], in.grid[1], in.grid[2], rad_cli_bounces_text(in.bounces),
               (unsigned long)si.triangle_count, in.max_row_sum, in.spectral_radius);
        if (si.duplicate_triangles)
            printf("  %lu duplicate triangles (coincident coplanar twins, %.6g of area) dropped at the bake\n",
                   (unsigned long)si.duplicate_triangles, si.duplicate_area);
        printf("  .radb format version %u (this library, %s, reads up to %u)\n", in.file_version, rad_version(),
               (unsigned)RAD_FILE_VERSION);
        printf("  S stored as %s: %.3f MB = %.3f bytes/element (float F: 4, float RGB S: 12)\n",
               in.format == RAD_FORMAT_BC1 ? "bc1" : "float RGB", in.bytes_matrix / 1e6, in.bytes_matrix / nn);
        if (in.format == RAD_FORMAT_BC1)
            printf("  bc1: shift %.3g, %llu outliers (%.3f%% of entries), reorder %s, quality %u, "
                   "log RMSE %.3f levels, S rel RMSE %.3e\n",
                   in.shift, (unsigned long long)in.outlier_count, 100.0 * in.outlier_count / nn,
                   rad_cli_reorder_name(in.reorder), rad_cli_quality_level(in.quality), in.log_rmse, in.s_rel_rmse);
        if (in.target_error > 0.0)
            printf("  bc1 setting chosen for a relit error <= %.3g%%: %.3f%% with probe lights (%u settings tried)\n",
                   100.0 * in.target_error, 100.0 * in.target_probe_error, in.target_candidates);
        if (in.tiles_total)
            printf("  block-sparse: %u of %u tiles of %u texels stored (%.1f%%)\n", in.tiles_stored,
                   in.tiles_total, in.tile_size, 100.0 * in.tiles_stored / in.tiles_total);
        if (in.bytes_f) printf("  F kept: %.3f MB (naive radiosity and exact solves available)\n", in.bytes_f / 1e6);
        if (in.bytes_s && in.format == RAD_FORMAT_BC1) printf("  float S kept too: %.3f MB\n", in.bytes_s / 1e6);
        printf("  lightmap UVs: %s\n", si.has_uvs ? "kept (relight --lightmap uses them; --lightmap-atlas for an automatic atlas)"
                                                    : "none (relight --lightmap makes an automatic atlas)");
        {
            uint32_t m;
            printf("  materials:");
            for (m = 0; m < (uint32_t)si.material_count; ++m) {
                const char *nm = "";
                rad_scene_get_material(rad_bake_scene(bake), m, NULL, &nm);
                printf(" %s", nm[0] ? nm : "(unnamed)");
            }
            printf("\n");
        }
    }
    rad_bake_destroy(bake);
    return 0;
}
