/* cmd_info.c - `rad info`: what a .radb holds. */
#include "cli.h"

#include <stdio.h>
#include <string.h>

int rad_cli_info(int argc, char **argv)
{
    const char *path = NULL;
    int json = 0, i;
    rad_bake *bake;
    rad_bake_info in;
    rad_scene_info si;
    rad_result r;
    char bounces[32];
    if (rad_cli_wants_help(argc, argv)) {
        printf("usage: rad info BAKE.radb [--json]\n  Prints what a bake holds.\n");
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        if (strcmp(argv[i], "--json") == 0) json = 1;
        else if (argv[i][0] == '-' && argv[i][1]) return rad_cli_usage("info", "unknown option '%s'", argv[i]);
        else if (!path) path = argv[i];
        else return rad_cli_usage("info", "unexpected argument '%s'", argv[i]);
    }
    if (!path) return rad_cli_usage("info", "missing BAKE.radb");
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
               "\"tile_size\":%u,\"tiles_stored\":%u,\"tiles_total\":%u,\"file_version\":%u,\"library_version\":\"%s\"",
               path, in.patch_count, in.voxel_size, in.grid[0], in.grid[1], in.grid[2],
               bounces, (unsigned long)si.triangle_count,
               in.samples_total, (unsigned long long)in.bytes_s, (unsigned long long)in.bytes_f, in.max_row_sum,
               in.spectral_radius, in.format == RAD_FORMAT_BC1 ? "bc1" : "float", (unsigned long long)in.bytes_matrix,
               (double)in.bytes_matrix / ((double)in.patch_count * in.patch_count), (unsigned long long)in.outlier_count,
               in.shift, rad_cli_reorder_name(in.reorder), rad_cli_quality_level(in.quality), in.log_rmse, in.s_rel_rmse,
               in.tile_size, in.tiles_stored, in.tiles_total, in.file_version, rad_version());
    if (json) {
        /* the materials, by the names --albedo and --emitter take */
        uint32_t m;
        printf(",\"materials\":[");
        for (m = 0; m < (uint32_t)si.material_count; ++m) {
            rad_material mv;
            const char *nm = "";
            size_t c;
            rad_scene_get_material(rad_bake_scene(bake), m, &mv, &nm);
            printf("%s{\"name\":\"", m ? "," : "");
            for (c = 0; nm[c]; ++c) {
                unsigned char ch = (unsigned char)nm[c];
                if (ch == '"' || ch == '\\') printf("\\%c", ch);
                else if (ch < 32) printf("\\u%04x", ch);
                else putchar(ch);
            }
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
        printf("  .radb format version %u (this library, %s, reads up to %u)\n", in.file_version, rad_version(),
               (unsigned)RAD_FILE_VERSION);
        printf("  S stored as %s: %.3f MB = %.3f bytes/element (float F: 4, float RGB S: 12)\n",
               in.format == RAD_FORMAT_BC1 ? "bc1" : "float RGB", in.bytes_matrix / 1e6, in.bytes_matrix / nn);
        if (in.format == RAD_FORMAT_BC1)
            printf("  bc1: shift %.3g, %llu outliers (%.3f%% of entries), reorder %s, quality %u, "
                   "log RMSE %.3f levels, S rel RMSE %.3e\n",
                   in.shift, (unsigned long long)in.outlier_count, 100.0 * in.outlier_count / nn,
                   rad_cli_reorder_name(in.reorder), rad_cli_quality_level(in.quality), in.log_rmse, in.s_rel_rmse);
        if (in.tiles_total)
            printf("  block-sparse: %u of %u tiles of %u texels stored (%.1f%%)\n", in.tiles_stored,
                   in.tiles_total, in.tile_size, 100.0 * in.tiles_stored / in.tiles_total);
        if (in.bytes_f) printf("  F kept: %.3f MB (naive radiosity and exact solves available)\n", in.bytes_f / 1e6);
        if (in.bytes_s && in.format == RAD_FORMAT_BC1) printf("  float S kept too: %.3f MB\n", in.bytes_s / 1e6);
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
