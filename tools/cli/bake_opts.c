/* bake_opts.c - what rad bake and rad demo share: the bake options and the bake step (scene
 * load, visibility, --target-error, rad_bake_create with progress). */
#include "cli.h"
#include "cliargs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static uint64_t physical_memory(void)
{
    long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGE_SIZE);
    return (pages > 0 && size > 0) ? (uint64_t)pages * (uint64_t)size : 0;
}

int rad_cli_bake_opts_parse(const char *cmd, int argc, char **argv, rad_cli_bake_opts *o, int need_out)
{
    int i;
    memset(o, 0, sizeof *o);
    o->keep_f = 1;
    o->visibility = rad_cli_default_visibility();
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (!v) return rad_cli_usage(cmd, "%s needs a file", a);
            o->out = v; i++;
        } else if (strcmp(a, "--patches") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1000000, &o->patches)) return rad_cli_usage(cmd, "--patches needs an integer in 1..1000000");
            i++;
        } else if (strcmp(a, "--voxel") == 0) {
            if (!rad_cli_parse_float(v, &o->voxel) || !(o->voxel > 0.0f)) return rad_cli_usage(cmd, "--voxel needs a positive size");
            i++;
        } else if (strcmp(a, "--bounces") == 0) {
            if (v && strcmp(v, "inf") == 0) o->bounces = RAD_BOUNCES_INFINITE;
            else if (!rad_cli_parse_u32(v, 1, 1000000, &o->bounces)) return rad_cli_usage(cmd, "--bounces needs K >= 1 or inf");
            i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || rad_cli_visibility_from_name(v) < 0) return rad_cli_usage(cmd, "--visibility must be voxel, bvh, embree or none");
            o->visibility = v; i++;
        } else if (strcmp(a, "--samples") == 0) {
            if (!rad_cli_parse_u32(v, 1, 4096, &o->samples)) return rad_cli_usage(cmd, "--samples needs an integer in 1..4096");
            i++;
        } else if (strcmp(a, "--max-memory") == 0) {
            float mb;
            if (!rad_cli_parse_float(v, &mb) || !(mb > 0.0f)) return rad_cli_usage(cmd, "--max-memory needs a positive number of MB");
            o->max_memory_mb = mb; i++;
        } else if (strcmp(a, "--threads") == 0) {
            uint32_t t;
            if (!rad_cli_parse_u32(v, 1, 64, &t)) return rad_cli_usage(cmd, "--threads needs 1..64");
            o->threads = (int)t; i++;
        } else if (strcmp(a, "--format") == 0) {
            if (v && strcmp(v, "float") == 0) o->comp.format = RAD_FORMAT_FLOAT;
            else if (v && strcmp(v, "bc1") == 0) o->comp.format = RAD_FORMAT_BC1;
            else return rad_cli_usage(cmd, "--format must be float or bc1");
            i++;
        } else if (strcmp(a, "--shift") == 0) {
            if (!rad_cli_parse_float(v, &o->comp.shift) || !(o->comp.shift > 0.0f && o->comp.shift <= 80.0f))
                return rad_cli_usage(cmd, "--shift needs a number in (0, 80]");
            i++;
        } else if (strcmp(a, "--compress-target") == 0) {
            float e;
            if (v && (strcmp(v, "off") == 0 || strcmp(v, "none") == 0)) e = -1.0f;
            else if (!rad_cli_parse_float(v, &e) || !(e > 0.0f && e < 1.0f))
                return rad_cli_usage(cmd, "--compress-target needs a relative error in (0, 1), or off");
            o->comp.target_error = e;
            i++;
        } else if (strcmp(a, "--threshold") == 0) {
            if (!rad_cli_parse_threshold(v, &o->comp)) return rad_cli_usage(cmd, "--threshold needs VALUE, entries:F, energy:F or none");
            i++;
        } else if (strcmp(a, "--reorder") == 0) {
            if (v && strcmp(v, "none") == 0) o->comp.reorder = RAD_REORDER_NONE;
            else if (v && strcmp(v, "curve") == 0) o->comp.reorder = RAD_REORDER_CURVE;
            else if (v && strcmp(v, "chain") == 0) o->comp.reorder = RAD_REORDER_CHAIN;
            else if (v && strcmp(v, "sketch") == 0) o->comp.reorder = RAD_REORDER_SKETCH;
            else if (v && strcmp(v, "default") == 0) o->comp.reorder = RAD_REORDER_DEFAULT;
            else return rad_cli_usage(cmd, "--reorder must be none, curve, chain, sketch or default");
            i++;
        } else if (strcmp(a, "--quality") == 0) {
            if (!rad_cli_parse_u32(v, 0, 2, &o->comp.quality)) return rad_cli_usage(cmd, "--quality needs 0, 1 or 2");
            o->comp.quality += RAD_QUALITY_FAST; /* --quality is the encoder level */
            i++;
        } else if (strcmp(a, "--dense") == 0) {
            o->comp.dense = 1;
        } else if (strcmp(a, "--tile-size") == 0) {
            if (!rad_cli_parse_u32(v, 4, 65536, &o->comp.tile_size) || o->comp.tile_size % 4)
                return rad_cli_usage(cmd, "--tile-size needs a multiple of 4 in 4..65536");
            i++;
        } else if (strcmp(a, "--keep-float") == 0) {
            o->comp.keep_float = 1;
        } else if (strcmp(a, "--no-form-factors") == 0) {
            o->keep_f = 0;
        } else if (strcmp(a, "--json") == 0) {
            o->json = 1;
        } else if (strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            char err[160];
            int took = rad_cli_scene_opt(a, v, &o->scene_opts, err, sizeof err);
            if (took < 0) return rad_cli_usage(cmd, "%s", err);
            if (took == 0) return rad_cli_usage(cmd, "unknown option '%s'", a);
            i++;
        } else if (!o->scene) {
            o->scene = a;
        } else {
            return rad_cli_usage(cmd, "unexpected argument '%s'", a);
        }
    }
    if (o->patches && o->voxel > 0.0f) return rad_cli_usage(cmd, "give --patches or --voxel, not both");
    if (need_out && !o->scene) return rad_cli_usage(cmd, "missing SCENE (an .obj file or 'cornell')");
    if (need_out && !o->out) return rad_cli_usage(cmd, "missing -o OUT.radb");
    return 0;
}

/* tr: filled when o->target_error > 0 (the voxel size is then chosen by rad_target_choose). */
int rad_cli_bake_run(const rad_cli_bake_opts *o, rad_hooks *hooks, rad_cli_scene *cs, rad_bake **out_bake,
                     rad_cli_stages *sc, rad_cli_rays *cr, double *t_load, rad_target_result *tr)
{
    rad_bake_desc bd;
    rad_result r;
    char err[512];
    double t = rad_cli_now();
    r = rad_cli_scene_load_opts(o->scene, hooks, &o->scene_opts, cs, err, sizeof err);
    if (r) return rad_cli_fail("%s", err);
    *t_load = rad_cli_now() - t;
    memset(&bd, 0, sizeof bd);
    bd.scene = cs->scene;
    bd.voxel_size = o->voxel;
    bd.target_patches = o->patches;
    bd.bounces = o->bounces;
    bd.visibility = rad_cli_visibility_from_name(o->visibility);
    bd.samples_per_patch = o->samples;
    bd.keep_form_factors = o->keep_f;
    bd.no_cull = o->no_cull;
    bd.no_balance = o->no_balance;
    bd.max_memory = o->max_memory_mb > 0 ? (uint64_t)(o->max_memory_mb * 1e6) : physical_memory();
    bd.camera = cs->camera;
    bd.compress = o->comp;
    bd.progress = rad_cli_stages_progress;
    bd.progress_user = sc;
    bd.hooks = *hooks;
    if (bd.visibility == RAD_VISIBILITY_CUSTOM) {
        if (rad_cli_rays_open(cr, cs->scene, 1, &bd.custom_visibility)) return 1;
    }
    if (o->target_error > 0.0) {
        r = rad_target_choose(&bd, &cs->camera, o->target_error, bd.max_memory, tr, err, sizeof err);
        if (r) return rad_cli_fail("%s", err);
        bd.voxel_size = (float)tr->voxel;
    }
    memset(sc, 0, sizeof *sc);
    sc->bar = !o->quiet && isatty(2);
    sc->t0 = rad_cli_now();
    r = rad_bake_create(&bd, out_bake);
    if (sc->bar && sc->t0 + 1.0 < rad_cli_now()) fprintf(stderr, "\n");
    if (r == RAD_ERROR_LIMIT)
        return rad_cli_fail("bake: %s (the matrices would exceed --max-memory %.0f MB; use fewer --patches)",
                    rad_result_string(r), (double)bd.max_memory / 1e6);
    if (r) return rad_cli_fail("bake: %s", rad_result_string(r));
    return 0;
}
