/* cmd_scene.c - `rad scene rooms`: write a generated test scene (tools/lib/scenegen.h). */
#include "cli.h"
#include "cliargs.h"
#include "scenegen.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *scene_help =
    "usage: rad scene rooms --count R [options]\n"
    "  Writes a test scene as OBJ + MTL (metres): R rooms of 4 x 4 x 2.6 m joined by doors\n"
    "  (0.9 x 2.1 m holes in 0.2 m walls, lined), a different wall colour per room, and a\n"
    "  1 x 1 m emissive ceiling panel (Ke 10) in every room. Deterministic for a given seed.\n"
    "  --count R        rooms, 1..4096 (required)\n"
    "  --out FILE.obj   output (default rooms.obj); the MTL goes next to it as FILE.mtl\n"
    "  --seed S         wall colours (default 1)\n"
    "  --grid           rooms in a near-square grid, doors to every neighbour (default: a row)\n"
    "  --light first    a light panel in room 0 only (default: all, one per room)\n"
    "  --json           print {\"obj\":...,\"mtl\":...,\"rooms\":R,\"triangles\":N}\n";

static int scene_usage(const char *fmt, const char *arg)
{
    fprintf(stderr, "rad scene: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n(rad scene --help for usage)\n");
    return 2;
}

/* Writes path.tmp then renames it: no partial file on failure. */
static int write_file(const char *path, const char *data, size_t len)
{
    char tmp[4096];
    FILE *f;
    int bad;
    if (strlen(path) + 5 > sizeof tmp) return -1;
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    f = fopen(tmp, "wb");
    if (!f) return -1;
    bad = fwrite(data, 1, len, f) != len;
    bad |= fclose(f) != 0;
    if (bad || rename(tmp, path) != 0) {
        remove(tmp);
        return -1;
    }
    return 0;
}

int rad_cli_scenegen(int argc, char **argv)
{
    const char *out = "rooms.obj";
    char mtl_path[4096];
    const char *base, *slash;
    rad_rooms_desc d;
    char *obj = NULL, *mtl = NULL;
    size_t obj_len = 0, mtl_len = 0, tris = 0, len;
    int i, json = 0, have_count = 0, rc = 0;
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(scene_help, stdout);
            return 0;
        }
    if (argc < 1) {
        fputs(scene_help, stderr);
        return 2;
    }
    if (strcmp(argv[0], "rooms") != 0) return scene_usage("unknown scene kind '%s' (only 'rooms')", argv[0]);
    memset(&d, 0, sizeof d);
    d.seed = 1;
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--count") == 0) {
            if (!rad_cli_parse_u32(v, 1, RAD_ROOMS_MAX, &d.count)) return scene_usage("--count needs 1..4096%s", "");
            have_count = 1;
            i++;
        } else if (strcmp(a, "--out") == 0 || strcmp(a, "-o") == 0) {
            if (!v) return scene_usage("%s needs a file", a);
            out = v;
            i++;
        } else if (strcmp(a, "--seed") == 0) {
            if (!rad_cli_parse_u32(v, 0, 0xffffffffu, &d.seed)) return scene_usage("--seed needs an unsigned integer%s", "");
            i++;
        } else if (strcmp(a, "--grid") == 0) {
            d.grid = 1;
        } else if (strcmp(a, "--light") == 0) {
            if (v && strcmp(v, "first") == 0) d.light_first_only = 1;
            else if (v && strcmp(v, "all") == 0) d.light_first_only = 0;
            else return scene_usage("--light must be first or all%s", "");
            i++;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else {
            return scene_usage("unexpected argument '%s'", a);
        }
    }
    if (!have_count) return scene_usage("missing --count R%s", "");
    len = strlen(out);
    if (len < 5 || strcmp(out + len - 4, ".obj") != 0) return scene_usage("--out must end in .obj ('%s')", out);
    if (len + 1 > sizeof mtl_path) return scene_usage("path too long: '%s'", out);
    memcpy(mtl_path, out, len - 4);
    memcpy(mtl_path + len - 4, ".mtl", 5);
    slash = strrchr(mtl_path, '/');
    base = slash ? slash + 1 : mtl_path; /* mtllib is relative to the OBJ's folder */
    d.mtllib = base;
    if (rad_rooms_generate(&d, &obj, &obj_len, &mtl, &mtl_len, &tris) != 0) {
        fprintf(stderr, "rad scene: out of memory\n");
        return 1;
    }
    if (write_file(mtl_path, mtl, mtl_len) != 0 || write_file(out, obj, obj_len) != 0) {
        fprintf(stderr, "rad scene: cannot write %s / %s: %s\n", out, mtl_path, strerror(errno));
        remove(mtl_path);
        rc = 1;
    } else if (json) {
        printf("{\"command\":\"scene\",\"kind\":\"rooms\",\"obj\":\"%s\",\"mtl\":\"%s\",\"rooms\":%u,\"triangles\":%lu,"
               "\"grid\":%s,\"lights\":\"%s\"}\n",
               out, mtl_path, d.count, (unsigned long)tris, d.grid ? "true" : "false",
               d.light_first_only ? "first" : "all");
    } else {
        printf("wrote %s + %s: %u rooms, %lu triangles\n", out, mtl_path, d.count, (unsigned long)tris);
    }
    free(obj);
    free(mtl);
    return rc;
}
