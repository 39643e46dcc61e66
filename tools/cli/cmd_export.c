/* cmd_export.c - `rad export`: the compressed matrix as DDS (BC1) or PNG (log-scaled levels). */
#include "cli.h"
#include "image.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *export_help =
    "usage: rad export BAKE.radb [--dds OUT.dds] [--png OUT.png] [--decoded]\n"
    "  Writes the compressed transfer matrix for viewing in ordinary tools:\n"
    "  --dds OUT.dds   the BC1 texture in a standard DDS container (DXT1, n4 x n4)\n"
    "  --png OUT.png   the log-scaled 8-bit RGB matrix before compression, in the stored\n"
    "                  permuted order (needs a bake made with --keep-float), or with\n"
    "  --decoded       the BC1 blocks as decoded instead\n";

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

/* A block-sparse BC1 view as dense (n4/4)^2 blocks (missing tiles are zero blocks), for the DDS. */
static unsigned char *bc1_dense_blocks(const rad_matrix *m)
{
    size_t nb = m->n4 / 4, tb = m->tile_size / 4, T = (m->n4 + m->tile_size - 1) / m->tile_size, t, k, r, w;
    unsigned char *d = (unsigned char *)calloc(nb ? nb * nb : 1, 8);
    if (!d) return NULL;
    for (t = 0; t < T; ++t)
        for (k = m->tile_row_start[t]; k < m->tile_row_start[t + 1]; ++k)
            for (r = 0; r < tb && t * tb + r < nb; ++r) {
                size_t bx = (size_t)m->tile_col[k] * tb;
                w = nb - bx < tb ? nb - bx : tb;
                memcpy(d + 8 * ((t * tb + r) * nb + bx), (const unsigned char *)m->blocks + 8 * ((k * tb + r) * tb), 8 * w);
            }
    return d;
}

static int write_dds(const char *path, const rad_matrix *m)
{
    unsigned char h[128];
    char tmp[4096];
    FILE *f;
    int bad;
    unsigned char *dense = m->tile_row_start ? bc1_dense_blocks(m) : NULL;
    const void *blocks = dense ? (const void *)dense : m->blocks;
    size_t bytes = m->tile_row_start ? (size_t)(m->n4 / 4) * (m->n4 / 4) * 8 : m->block_bytes;
    if (m->tile_row_start && !dense) return rad_cli_fail("out of memory");
    memset(h, 0, sizeof h);
    memcpy(h, "DDS ", 4);
    put32(h + 4, 124);                                   /* dwSize */
    put32(h + 8, 0x1u | 0x2u | 0x4u | 0x1000u | 0x80000u); /* CAPS|HEIGHT|WIDTH|PIXELFORMAT|LINEARSIZE */
    put32(h + 12, m->n4);                                /* height */
    put32(h + 16, m->n4);                                /* width */
    put32(h + 20, (uint32_t)bytes);                      /* linear size */
    put32(h + 76, 32);                                   /* pixel format size */
    put32(h + 80, 0x4u);                                 /* DDPF_FOURCC */
    memcpy(h + 84, "DXT1", 4);
    put32(h + 108, 0x1000u);                             /* DDSCAPS_TEXTURE */
    if (strlen(path) + 8 > sizeof tmp) {
        free(dense);
        return rad_cli_fail("%s: path too long", path);
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    f = fopen(tmp, "wb");
    if (!f) {
        free(dense);
        return rad_cli_fail("%s: cannot write: %s", path, strerror(errno));
    }
    bad = fwrite(h, 1, sizeof h, f) != sizeof h;
    bad |= fwrite(blocks, 1, bytes, f) != bytes;
    bad |= fclose(f) != 0;
    free(dense);
    if (bad || rename(tmp, path) != 0) {
        remove(tmp);
        return rad_cli_fail("%s: write failed", path);
    }
    return 0;
}

int rad_cli_export(int argc, char **argv)
{
    const char *path = NULL, *dds = NULL, *png = NULL;
    int decoded = 0, i, rc = 0;
    rad_bake *bake = NULL;
    rad_matrix m;
    rad_result r;
    if (rad_cli_wants_help(argc, argv)) {
        fputs(export_help, stdout);
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--dds") == 0) {
            if (!v) return rad_cli_usage("export", "--dds needs a path");
            dds = v; i++;
        } else if (strcmp(a, "--png") == 0) {
            if (!v) return rad_cli_usage("export", "--png needs a path");
            png = v; i++;
        } else if (strcmp(a, "--decoded") == 0) {
            decoded = 1;
        } else if (a[0] == '-' && a[1]) {
            return rad_cli_usage("export", "unknown option '%s'", a);
        } else if (!path) {
            path = a;
        } else {
            return rad_cli_usage("export", "unexpected argument '%s'", a);
        }
    }
    if (!path || (!dds && !png)) return rad_cli_usage("export", "needs BAKE.radb and --dds and/or --png");
    r = rad_bake_load(path, NULL, &bake);
    if (r) return rad_cli_fail("%s: %s", path, rad_result_string(r));
    r = rad_bake_get_matrix(bake, RAD_MATRIX_BC1, &m);
    if (r) {
        rad_bake_destroy(bake);
        return rad_cli_fail("%s: not a compressed bake (bake with --format bc1)", path);
    }
    if (dds) rc = write_dds(dds, &m);
    if (!rc && png) {
        uint32_t side = 0;
        uint8_t *rgb8;
        size_t cnt;
        rad_bake_log_image(bake, decoded, NULL, 0, &side);
        cnt = (size_t)side * side * 3;
        rgb8 = malloc(cnt);
        if (!rgb8) rc = rad_cli_fail("out of memory");
        else if ((r = rad_bake_log_image(bake, decoded, rgb8, cnt, &side)) != RAD_OK)
            rc = rad_cli_fail("%s: %s%s", path, rad_result_string(r),
                      r == RAD_ERROR_NO_MATRIX ? " (no float S kept: bake with --keep-float, or use --decoded)" : "");
        else {
            r = rad_image_write_png_raw(png, (int)side, (int)side, rgb8);
            if (r) rc = rad_cli_fail("%s: %s (%s)", png, rad_result_string(r), rad_image_last_error());
        }
        free(rgb8);
    }
    rad_bake_destroy(bake);
    return rc;
}
