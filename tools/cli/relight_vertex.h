/* relight_vertex.h - `rad relight --vertex-csv OUT` (tools/cli/relight_vertex.c): the indirect
 * irradiance at the mesh's vertices, by the interpolating gather (default) or through the
 * precomputed output transfer (--vertex-transfer, rad_output_transfer). */
#ifndef RAD_TOOLS_RELIGHT_VERTEX_H
#define RAD_TOOLS_RELIGHT_VERTEX_H

#include "cli.h"

#define RAD_CLI_VERTEX_HELP \
    "  --vertex-csv OUT.csv    the indirect irradiance (W/m^2) at the mesh's vertices: one row per\n" \
    "                          corner of each kept triangle (a .radb holds triangles, not shared\n" \
    "                          vertices), the point 1e-4 of the way to the centroid, the triangle's\n" \
    "                          normal: columns triangle,corner,x,y,z,nx,ny,nz,r,g,b. By the\n" \
    "                          interpolating gather of the patches' indirect light (rad_bake_gather)\n" \
    "  --vertex-transfer       ... through the precomputed output transfer instead: a final gather\n" \
    "                          with visibility traced once per vertex and kept as a sparse row of\n" \
    "                          patch weights, then one sparse product of direct + indirect\n" \
    "                          (rad_output_transfer; docs/output-transfer.md)\n" \
    "  --vertex-rays N         the transfer's rays per vertex (default 256)\n" \
    "  --vertex-prune E        the transfer's relative pruning epsilon in [0, 1) (default 0)\n" \
    "  --vertex-i16            the transfer's weights as int16 (10 instead of 16 bytes per weight)\n"

typedef struct rad_cli_vertex {
    const char *out;       /* --vertex-csv */
    int transfer;          /* --vertex-transfer */
    uint32_t rays;         /* --vertex-rays; 0 = 256 */
    float prune;           /* --vertex-prune */
    int i16;               /* --vertex-i16 */
    int written;
    size_t count;
    rad_output_transfer_info info;
    double t_create, t_evaluate;
} rad_cli_vertex;

/* argv[*i] is a vertex option: 1 (consumed, *i at its last word), 0 not one, -1 after a usage
 * message (exit RAD_CLI_EXIT_USAGE). */
int rad_cli_vertex_arg(rad_cli_vertex *v, int argc, char **argv, int *i);
/* The option combination (after parsing): 0, or RAD_CLI_EXIT_USAGE after a message. */
int rad_cli_vertex_check(const rad_cli_vertex *v);
/* The receivers, their irradiance and the file. albedo: 3 per material (runtime albedo) or NULL.
 * 0, or 1 after a message. */
int rad_cli_vertex_make(rad_cli_vertex *v, const rad_bake *bake, const float *patch_direct, const float *patch_indirect,
                        const float *albedo);
/* ,"vertices":{...} on stdout when the file was made. */
void rad_cli_vertex_json(const rad_cli_vertex *v);
/* One human line on stdout when the file was made. */
void rad_cli_vertex_print(const rad_cli_vertex *v);

#endif
