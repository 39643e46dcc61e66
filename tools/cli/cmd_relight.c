/* cmd_relight.c - `rad relight`: .radb + lights -> per-patch light, images. */
#include "cli.h"
#include "relight_lightmap.h"
#include "relight_vertex.h"
#include "cliargs.h"
#include "threads.h"
#ifdef RAD_WITH_GL
#include "gl/rad_gl.h"
#endif

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *matrix_name(int kind)
{
    switch (kind) {
    case RAD_MATRIX_RGB_F32: return "float";
    case RAD_MATRIX_FORM_FACTORS_F32: return "naive";
    case RAD_MATRIX_BC1: return "bc1";
    default: return "none";
    }
}

static const char *relight_help =
    "usage: rad relight BAKE.radb [options]\n"
    "  Direct light on the patches, indirect = S * direct on a backend, and optionally a\n"
    "  render of the original mesh. Without --light the scene's own emitters light it.\n"
    RAD_CLI_LIGHT_HELP
    "  --no-emitters           ignore the scene's emissive surfaces\n"
    "  --emitter NAME:R,G,B    set the radiance (W/(m^2 sr)) of material NAME's surfaces, emitting\n"
    "                          in the bake or not (0,0,0 switches one off; repeatable): through\n"
    "                          per-emitter direct-light bases made once, no tracing per frame\n"
    "  --probe X,Y,Z           irradiance (W/m^2) at a point in free space (a probe for dynamic\n"
    "                          objects) on a small surface facing each axis direction: direct\n"
    "                          (lights and emitters, shadowed, 4096 rays per emissive triangle) and\n"
    "                          indirect (a probe set at the points, rad_probes: 65536 rays per\n"
    "                          direction gathering the surfaces' reflected light); in --json as\n"
    "                          \"probes\" (repeatable). A point outside the scene, inside a wall\n"
    "                          or on a surface is refused (docs/probes.md)\n"
    "  --probes OUT.csv        the automatic probe set (rad_probes: a grid over the scene kept where\n"
    "                          it is free space inside the scene near surfaces) with its indirect\n"
    "                          light as SH: columns x,y,z then per coefficient k the channels\n"
    "                          shK_r,shK_g,shK_b (k = 0..8: real SH l <= 2 of the incident radiance,\n"
    "                          order Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22; irradiance at n =\n"
    "                          sum A_l Y_k(n) sh_k, A = pi, 2pi/3, pi/4; docs/probes.md)\n"
    "  --probe-spacing S       the automatic grid's spacing (default: the longest side / 8)\n"
    "  --probe-rays N          rays per probe (cube: per direction; default 65536 for --probe,\n"
    "                          4096 for --probes)\n"
    "  --probe-basis B         sh2|sh1|cube: the sets' basis (default: cube for --probe, sh2 for\n"
    "                          --probes; cube columns cubeK_*, K = 0..5: +x,-x,+y,-y,+z,-z)\n"
    "  --probe-spheres R       --image: draw the probes (the automatic set with --probes or without\n"
    "                          --probe, else the --probe points) as balls of radius R lit by their\n"
    "                          probe (and the direct light)\n"
    "  --albedo NAME:R,G,B     repaint material NAME (each in [0,1); repeatable) without a re-bake:\n"
    "                          a low-rank correction of S over the patches it covers\n"
    "  --emitter-samples N     shadow rays per emissive triangle (default 16)\n"
    "  --image OUT.png|OUT.hdr render the mesh (repeatable: both formats)\n"
    RAD_CLI_LIGHTMAP_HELP
    "  --patch-csv OUT.csv     per-patch direct and indirect irradiance\n"
    RAD_CLI_VERTEX_HELP
    "  --backend B             " RAD_BACKEND_NAMES " (default cpu)\n"
    "  --matrix M              float|bc1|naive[:K] (default: the stored form)\n"
    "  --camera EX,EY,EZ:TX,TY,TZ:FOV  camera (default: the bake's)\n"
    "  --width W --height H    image size (default 256x256)\n"
    "  --spp N                 samples per pixel (default 4)\n"
    "  --exposure E            PNG exposure (default automatic)\n"
    "  --repeat N              time N multiplies (median reported)\n"
    "  --visibility V          bvh|embree for shadows (default: embree when built)\n"
    "  --shadows S             rays|map[:SIZE[:FILTER]]: how point, spot and sun lights shadow the\n"
    "                          patches' direct light: shadow rays (default) or CPU depth maps\n"
    "                          (SIZE texels per cube face side, default 256; FILTER 1 one texel,\n"
    "                          2 bilinear 2x2 (the default), 3 tent 3x3); rect and disk lights and\n"
    "                          emitters keep their rays, images and lightmaps their per-point rays\n"
    "                          (docs/dynamic.md)\n"
    "  --threads N             worker threads\n"
    "  --direct rays|shadowmap direct light on the patches: shadow rays (default) or, with\n"
    "                          --backend gl, GL shadow maps (the paper's frame; emitters on the CPU)\n"
    "  --render rays|gl|lightmap  image: ray-traced on the CPU, or rasterised with GL (default gl\n"
    "                          with --backend gl, else rays), or ray-traced through the lightmap\n"
    "  --first-bounce RAYS[:SEED]\n"
    "                          the first bounce from the direct light at the sample points, not the\n"
    "                          patch means (rad_bounce: RAYS cosine rays per patch traced once, 1024\n"
    "                          measured best; the bake must hold F); 0 = off (default)\n"
    "  --indirect-only         image of the indirect light only (L = albedo/pi E_indirect)\n"
    "  --direct-only           image without the indirect light\n"
    "  --json                  machine-readable summary on stdout\n";

int rad_cli_relight(int argc, char **argv)
{
    const char *bake_path = NULL, *images[4], *csv = NULL, *vis = rad_cli_default_visibility();
    int nimages = 0, nlights = 0, no_emit = 0, json = 0, backend = RAD_BACKEND_CPU, i, rc = 0, threads;
    int width = 256, height = 256, has_cam = 0, matrix_kind = 0;
    int direct_gl = 0, render_gl = -1, indirect_only = 0, direct_only = 0;
    uint32_t spp = 4, repeat = 1, esamples = 16, u, naive_k = 8, nthreads = 0, fb_rays = 0, fb_seed = 0;
    rad_bounce *fb = NULL;
    rad_bounce_info fbi;
    double t_fb_create = 0.0, t_fb_frame = 0.0;
    float exposure = 0.0f;
    rad_light lights[RAD_CLI_MAX_LIGHTS];
    static rad_cli_emitters emitters; /* large: not on the stack */
    rad_cli_emitters_stats est;
    float *edirect = NULL, *emission = NULL, *albedo_mat = NULL;
    static rad_cli_emitters repaint; /* --albedo: the same NAME:R,G,B lists */
    static float probes[RAD_CLI_MAX_EMITTERS][3];
    static float probe_out[RAD_CLI_MAX_EMITTERS][2][6][3]; /* [probe][direct, indirect][+x..-z][rgb] */
    int nprobes = 0;
    static rad_cli_probes pset; /* --probes, --probe-spheres (relight_probes.c) */
    rad_albedo *alb = NULL;
    double t_alb_create = 0.0, t_alb_apply = 0.0;
    rad_camera cam;
    rad_hooks hooks;
    rad_bake *bake = NULL;
    rad_bake_info info;
    rad_direct_desc dd, shadow_opts, pdd_map;
    rad_cli_relight_result rr;
    rad_cli_rays cr;
    rad_result r;
    double t_load, t;
    float *rgb = NULL;
    double t_render = 0.0;
    rad_cli_lightmap lmo;
    rad_cli_vertex vxo;
    int lk;
    memset(&lmo, 0, sizeof lmo);
    memset(&vxo, 0, sizeof vxo);
    if (rad_cli_wants_help(argc, argv)) {
        fputs(relight_help, stdout);
        return 0;
    }
    memset(&cam, 0, sizeof cam);
    memset(&shadow_opts, 0, sizeof shadow_opts);
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        int po = rad_cli_probes_option(&pset, a, v);
        if (po < 0) return pset.usage_rc;
        if (po > 0) {
            i++;
        } else if (strcmp(a, "--light") == 0) {
            if (!v || nlights >= RAD_CLI_MAX_LIGHTS || !rad_cli_parse_light(v, &lights[nlights]))
                return rad_cli_usage("relight", "%s", RAD_CLI_LIGHT_ERROR);
            nlights++; i++;
        } else if (strcmp(a, "--emitter") == 0) {
            if (!v || !rad_cli_parse_emitter(v, &emitters))
                return rad_cli_usage("relight", "--emitter needs NAME:R,G,B (at most %d)", RAD_CLI_MAX_EMITTERS);
            i++;
        } else if (strcmp(a, "--probe") == 0) {
            if (!v || nprobes >= RAD_CLI_MAX_EMITTERS || !rad_cli_parse_vec(v, 3, probes[nprobes]))
                return rad_cli_usage("relight", "--probe needs X,Y,Z (at most %d)", RAD_CLI_MAX_EMITTERS);
            nprobes++;
            i++;
        } else if (strcmp(a, "--albedo") == 0) {
            if (!v || !rad_cli_parse_emitter(v, &repaint))
                return rad_cli_usage("relight", "--albedo needs NAME:R,G,B (at most %d)", RAD_CLI_MAX_EMITTERS);
            i++;
        } else if (strcmp(a, "--image") == 0) {
            if (!v || nimages >= 4) return rad_cli_usage("relight", "--image needs a .png or .hdr path");
            if (!rad_cli_ends_with(v, ".png") && !rad_cli_ends_with(v, ".hdr")) return rad_cli_usage("relight", "--image must end in .png or .hdr");
            images[nimages++] = v; i++;
        } else if (strcmp(a, "--patch-csv") == 0) {
            if (!v) return rad_cli_usage("relight", "--patch-csv needs a path");
            csv = v; i++;
        } else if (strcmp(a, "--backend") == 0) {
            backend = v ? rad_backend_from_name(v) : -1;
            if (backend < 0) return rad_cli_usage("relight", "--backend must be one of " RAD_BACKEND_NAMES);
            i++;
        } else if (strcmp(a, "--camera") == 0) {
            if (!v || !rad_cli_parse_camera(v, &cam)) return rad_cli_usage("relight", "--camera needs EX,EY,EZ:TX,TY,TZ:FOV");
            has_cam = 1; i++;
        } else if (strcmp(a, "--width") == 0 || strcmp(a, "--height") == 0) {
            if (!rad_cli_parse_u32(v, 1, 8192, &u)) return rad_cli_usage("relight", "%s needs 1..8192", a);
            if (a[2] == 'w') width = (int)u; else height = (int)u;
            i++;
        } else if (strcmp(a, "--spp") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1024, &spp)) return rad_cli_usage("relight", "--spp needs 1..1024");
            i++;
        } else if (strcmp(a, "--emitter-samples") == 0) {
            if (!rad_cli_parse_u32(v, 1, 4096, &esamples)) return rad_cli_usage("relight", "--emitter-samples needs 1..4096");
            i++;
        } else if (strcmp(a, "--repeat") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1000, &repeat)) return rad_cli_usage("relight", "--repeat needs 1..1000");
            i++;
        } else if (strcmp(a, "--exposure") == 0) {
            if (!rad_cli_parse_float(v, &exposure) || !(exposure > 0.0f)) return rad_cli_usage("relight", "--exposure needs a positive number");
            i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || (strcmp(v, "bvh") != 0 && strcmp(v, "embree") != 0 && strcmp(v, "none") != 0))
                return rad_cli_usage("relight", "--visibility must be bvh, embree or none");
            vis = v; i++;
        } else if (strcmp(a, "--shadows") == 0) {
            if (!rad_cli_parse_shadows(v, &shadow_opts)) return rad_cli_usage("relight", RAD_CLI_SHADOWS_ERROR);
            i++;
        } else if (strcmp(a, "--threads") == 0) {
            if (!rad_cli_parse_u32(v, 1, 64, &nthreads)) return rad_cli_usage("relight", "--threads needs 1..64");
            i++;
        } else if (strcmp(a, "--direct") == 0) {
            if (!v || (strcmp(v, "rays") != 0 && strcmp(v, "shadowmap") != 0))
                return rad_cli_usage("relight", "--direct must be rays or shadowmap");
            direct_gl = strcmp(v, "shadowmap") == 0;
            i++;
        } else if (strcmp(a, "--render") == 0) {
            if (!v || (strcmp(v, "rays") != 0 && strcmp(v, "gl") != 0 && strcmp(v, "lightmap") != 0))
                return rad_cli_usage("relight", "--render must be rays, gl or lightmap");
            render_gl = strcmp(v, "gl") == 0;
            lmo.render = strcmp(v, "lightmap") == 0;
            i++;
        } else if (strcmp(a, "--first-bounce") == 0) {
            {
                /* RAYS[:SEED] */
                char buf[32];
                const char *colon = v ? strchr(v, ':') : NULL;
                size_t len = colon ? (size_t)(colon - v) : (v ? strlen(v) : 0);
                if (!v || len == 0 || len >= sizeof buf) return rad_cli_usage("relight", "--first-bounce needs RAYS[:SEED], RAYS in 0..65536");
                memcpy(buf, v, len);
                buf[len] = 0;
                if (!rad_cli_parse_u32(buf, 0, 65536, &fb_rays) || (colon && !rad_cli_parse_u32(colon + 1, 1, 0xffffffffu, &fb_seed)))
                    return rad_cli_usage("relight", "--first-bounce needs RAYS[:SEED], RAYS in 0..65536");
            }
            i++;
        } else if (strcmp(a, "--indirect-only") == 0) {
            indirect_only = 1;
        } else if (strcmp(a, "--direct-only") == 0) {
            direct_only = 1;
        } else if (strcmp(a, "--matrix") == 0) {
            if (v && strcmp(v, "float") == 0) matrix_kind = RAD_MATRIX_RGB_F32;
            else if (v && strcmp(v, "bc1") == 0) matrix_kind = RAD_MATRIX_BC1;
            else if (v && strncmp(v, "naive", 5) == 0) {
                matrix_kind = RAD_MATRIX_FORM_FACTORS_F32;
                if (v[5] == ':' && !rad_cli_parse_u32(v + 6, 1, 1000, &naive_k))
                    return rad_cli_usage("relight", "--matrix naive:K needs K in 1..1000");
            } else return rad_cli_usage("relight", "--matrix must be float, bc1 or naive[:K]");
            i++;
        } else if (strcmp(a, "--no-emitters") == 0) {
            no_emit = 1;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if ((lk = rad_cli_lightmap_arg(&lmo, argc, argv, &i)) != 0) {
            if (lk < 0) return RAD_CLI_EXIT_USAGE;
        } else if ((lk = rad_cli_vertex_arg(&vxo, argc, argv, &i)) != 0) {
            if (lk < 0) return RAD_CLI_EXIT_USAGE;
        } else if (a[0] == '-' && a[1]) {
            return rad_cli_usage("relight", "unknown option '%s'", a);
        } else if (!bake_path) {
            bake_path = a;
        } else {
            return rad_cli_usage("relight", "unexpected argument '%s'", a);
        }
    }
    if (!bake_path) return rad_cli_usage("relight", "missing BAKE.radb");
    if (indirect_only && direct_only) return rad_cli_usage("relight", "--indirect-only and --direct-only exclude each other");
    if (emitters.count && no_emit) return rad_cli_usage("relight", "--emitter and --no-emitters exclude each other");
    if (emitters.count && nprobes)
        return rad_cli_usage("relight", "--probe with --emitter: a probe's direct light takes the bake's emitters, not the set ones");
    if (repaint.count && render_gl > 0 && nimages)
        return rad_cli_fail("--albedo with --render gl: the GL renderer takes the baked albedo (use --render cpu)");
    if ((lk = rad_cli_lightmap_check(&lmo, nimages, indirect_only, direct_only)) != 0) return lk;
    if ((lk = rad_cli_vertex_check(&vxo)) != 0) return lk;
    if (fb_rays && (emitters.count || repaint.count || direct_gl))
        return rad_cli_usage("relight", "--first-bounce takes the traced direct light only (not --emitter, --albedo or --direct shadowmap)");
    if (render_gl < 0) render_gl = backend == RAD_BACKEND_GL;
    if ((direct_gl || (render_gl && nimages)) && backend != RAD_BACKEND_GL)
        return rad_cli_usage("relight", "--direct shadowmap and --render gl need --backend gl");
#ifndef RAD_WITH_GL
    if (direct_gl || (render_gl && nimages))
        return rad_cli_fail("--direct shadowmap / --render gl: the gl backend is not compiled into this build");
#endif
    memset(&hooks, 0, sizeof hooks);
    threads = nthreads ? (int)nthreads : rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    t = rad_cli_now();
    r = rad_bake_load(bake_path, &hooks, &bake);
    if (r) return rad_cli_fail("%s: %s", bake_path, rad_result_string(r));
    t_load = rad_cli_now() - t;
    rad_bake_get_info(bake, &info);
    if (!has_cam) cam = rad_cli_bake_camera(bake);
    memset(&dd, 0, sizeof dd);
    dd.lights = lights;
    dd.light_count = (size_t)nlights;
    dd.skip_emitters = no_emit;
    dd.emitter_samples = esamples;
    dd.visibility = strcmp(vis, "none") == 0 ? RAD_VISIBILITY_NONE : RAD_VISIBILITY_BVH;
    if (rad_cli_rays_open(&cr, rad_bake_scene(bake), strcmp(vis, "embree") == 0, &dd.custom_visibility)) {
        rad_bake_destroy(bake);
        return 1;
    }
    if (cr.use_embree) dd.visibility = RAD_VISIBILITY_CUSTOM;
    memset(&est, 0, sizeof est);
    if (emitters.count) {
        /* the emitters' part from their bases; the lights' part traced as usual */
        if (rad_cli_emitters_direct(bake, &emitters, &dd, &edirect, &emission, &est)) {
            rad_cli_rays_close(&cr);
            rad_bake_destroy(bake);
            return 1;
        }
        dd.skip_emitters = 1;
    }
    if (repaint.count) {
        rad_albedo_change ch[RAD_CLI_MAX_EMITTERS];
        rad_albedo_desc ad;
        const rad_scene *sc = rad_bake_scene(bake);
        rad_scene_info si;
        int k2;
        rad_scene_get_info(sc, &si);
        albedo_mat = calloc(si.material_count * 3, sizeof(float));
        for (k2 = 0; albedo_mat && k2 < (int)si.material_count; ++k2) {
            rad_material mv;
            rad_scene_get_material(sc, (uint32_t)k2, &mv, NULL);
            memcpy(albedo_mat + 3 * k2, mv.albedo, sizeof mv.albedo);
        }
        for (k2 = 0; k2 < repaint.count && albedo_mat; ++k2) {
            if (rad_scene_find_material(sc, repaint.name[k2], &ch[k2].material) != RAD_OK) {
                rc = rad_cli_fail("--albedo: no material '%s' in this bake", repaint.name[k2]);
                break;
            }
            memcpy(ch[k2].albedo, repaint.rgb[k2], sizeof ch[k2].albedo);
            memcpy(albedo_mat + 3 * ch[k2].material, repaint.rgb[k2], 3 * sizeof(float));
        }
        if (!albedo_mat) rc = rad_cli_fail("out of memory");
        if (!rc) {
            memset(&ad, 0, sizeof ad);
            ad.bake = bake;
            ad.changes = ch;
            ad.change_count = (size_t)repaint.count;
            ad.matrix_kind = (uint32_t)(matrix_kind == RAD_MATRIX_FORM_FACTORS_F32 ? 0 : matrix_kind);
            t = rad_cli_now();
            r = rad_albedo_create(&ad, &alb);
            t_alb_create = rad_cli_now() - t;
            if (r == RAD_ERROR_UNAVAILABLE)
                rc = rad_cli_fail("--albedo: %s was baked before patch materials were saved: bake it again", bake_path);
            else if (r)
                rc = rad_cli_fail("--albedo: %s", rad_result_string(r));
        }
        if (rc) {
            free(albedo_mat);
            free(edirect);
            free(emission);
            rad_cli_rays_close(&cr);
            rad_bake_destroy(bake);
            return rc;
        }
    }
    /* --shadows: the patches' direct light only (images and lightmaps shade many small batches
     * of points, each of which would rasterise its own maps) */
    pdd_map = dd;
    pdd_map.shadows = shadow_opts.shadows;
    pdd_map.shadow_map_size = shadow_opts.shadow_map_size;
    pdd_map.shadow_map_filter = shadow_opts.shadow_map_filter;
    rc = rad_cli_relight_compute(bake, &pdd_map, backend, matrix_kind, naive_k, (int)repeat, direct_gl, edirect, &hooks, &rr);
    memset(&fbi, 0, sizeof fbi);
    if (!rc && fb_rays) {
        /* indirect = S (direct + delta) + delta: the first bounce from the direct light at the
         * samples; the direct light is traced again here with the samples kept */
        rad_bounce_desc fbd;
        float *x = calloc((size_t)rr.n * 3, sizeof(float)), *delta = calloc((size_t)rr.n * 3, sizeof(float));
        size_t k;
        memset(&fbd, 0, sizeof fbd);
        fbd.rays = fb_rays;
        fbd.seed = fb_seed;
        t = rad_cli_now();
        r = x && delta ? rad_bounce_create(bake, &fbd, &fb) : RAD_ERROR_OUT_OF_MEMORY;
        t_fb_create = rad_cli_now() - t;
        if (r) rc = rad_cli_fail("--first-bounce: %s%s", rad_result_string(r), r == RAD_ERROR_NO_MATRIX ? " (bake without --no-form-factors)" : "");
        if (!rc) {
            rad_bounce_get_info(fb, &fbi);
            t = rad_cli_now();
            r = rad_bounce_direct(fb, &dd, x, (size_t)rr.n * 3, delta, (size_t)rr.n * 3);
            t_fb_frame = rad_cli_now() - t;
            for (k = 0; !r && k < (size_t)rr.n * 3; ++k) x[k] += delta[k];
            if (!r) r = rad_device_relight(rr.dev, x, (size_t)rr.n * 3, rr.indirect, (size_t)rr.n * 3);
            for (k = 0; !r && k < (size_t)rr.n * 3; ++k) rr.indirect[k] += delta[k];
            if (r) rc = rad_cli_fail("--first-bounce: %s", rad_result_string(r));
        }
        free(x);
        free(delta);
    }
    if (!rc && alb) {
        /* the repaint: S' direct from the multiply's S direct */
        t = rad_cli_now();
        r = rad_albedo_apply(alb, rr.direct, (size_t)rr.n * 3, rr.indirect, (size_t)rr.n * 3);
        t_alb_apply = rad_cli_now() - t;
        if (r) rc = rad_cli_fail("--albedo: %s", rad_result_string(r));
    }
    /* --probe: the indirect light from a probe set at the points (refusing points outside the
     * scene or in walls), --probes / --probe-spheres: the automatic set */
    if (!rc)
        rc = rad_cli_probes_run(&pset, bake, rr.direct, rr.indirect, rr.n, albedo_mat, (const float (*)[3])probes, nprobes,
                                probe_out);
    if (!rc && nprobes) {
        /* the probes' direct light per axis direction, traced with many shadow rays: a probe in
         * free space is often in a penumbra (the Cornell box's centre is, by the tall block) */
        static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        static rad_light plights[RAD_CLI_MAX_LIGHTS];
        rad_direct_desc pdd = dd;
        float pos[18], nrm[18];
        int pi2, k2, c2;
        for (k2 = 0; k2 < nlights; ++k2) {
            plights[k2] = lights[k2];
            if (plights[k2].samples < 1024) plights[k2].samples = 1024;
        }
        pdd.lights = plights;
        if (pdd.emitter_samples < 4096) pdd.emitter_samples = 4096;
        for (pi2 = 0; !rc && pi2 < nprobes; ++pi2) {
            for (k2 = 0; k2 < 6; ++k2)
                for (c2 = 0; c2 < 3; ++c2) {
                    pos[3 * k2 + c2] = probes[pi2][c2];
                    nrm[3 * k2 + c2] = axes[k2][c2];
                }
            if ((r = rad_scene_direct_at(rad_bake_scene(bake), &pdd, 6, pos, nrm, 11u + (uint32_t)pi2, probe_out[pi2][0][0])) != RAD_OK)
                rc = rad_cli_fail("--probe: %s", rad_result_string(r));
        }
    }
    if (!rc && (lmo.out || lmo.render)) rc = rad_cli_lightmap_make(&lmo, bake, &dd, rr.direct, rr.indirect, albedo_mat, exposure);
    if (!rc && vxo.out) rc = rad_cli_vertex_make(&vxo, bake, rr.direct, rr.indirect, albedo_mat);
    {
        int csv_written = 0, images_written = 0;
        if (!rc && csv) csv_written = !(rc = rad_cli_write_patch_csv(csv, bake, rr.direct, rr.indirect));
        if (!rc && nimages && render_gl) {
#ifdef RAD_WITH_GL
            rad_gl_render_desc gd;
            double t0 = rad_cli_now();
            float *patch_light = calloc((size_t)rr.n * 3, sizeof(float));
            size_t k;
            memset(&gd, 0, sizeof gd);
            /* GL draws the lights' direct light per pixel from shadow maps; the emitters' direct
             * light (constant under relighting) is interpolated from the patches with the
             * indirect light (rad_gl.h). */
            if (!patch_light) rc = rad_cli_fail("out of memory");
            if (!rc && !direct_only) memcpy(patch_light, rr.indirect, (size_t)rr.n * 3 * sizeof(float));
            if (!indirect_only && edirect) {
                for (k = 0; k < (size_t)rr.n * 3; ++k) patch_light[k] += edirect[k];
            } else if (!indirect_only && !no_emit) {
                rad_direct_desc emit = dd;
                float *e = calloc((size_t)rr.n * 3, sizeof(float));
                emit.lights = NULL;
                emit.light_count = 0;
                if (!e || (r = rad_bake_direct(bake, &emit, e)) != RAD_OK) rc = rad_cli_fail("emitter direct light failed");
                for (k = 0; !rc && k < (size_t)rr.n * 3; ++k) patch_light[k] += e[k];
                free(e);
            }
            gd.bake = bake;
            gd.direct = &dd;
            gd.patch_indirect = patch_light;
            gd.include_direct = !indirect_only;
            gd.camera = cam;
            gd.width = width;
            gd.height = height;
            rgb = calloc((size_t)width * height * 3, sizeof(float));
            if (!rgb) rc = rad_cli_fail("out of memory for a %dx%d image", width, height);
            else if (!rc && (r = rad_gl_render(rr.dev, &gd, rgb)) != RAD_OK) rc = rad_cli_fail("GL render: %s", rad_result_string(r));
            free(patch_light);
            t_render = rad_cli_now() - t0;
#endif
        } else if (!rc && nimages && lmo.render) {
            rc = rad_cli_lightmap_render(&lmo, bake, &dd, rr.indirect, &cam, width, height, (int)spp, &cr, !indirect_only,
                                         emission, albedo_mat, &rgb, &t_render);
        } else if (!rc && nimages && edirect) {
            /* the emitters' direct light comes from the patches (their bases), the lights' per pixel */
            float *patch_light = calloc((size_t)rr.n * 3, sizeof(float));
            size_t k;
            if (!patch_light) rc = rad_cli_fail("out of memory");
            for (k = 0; patch_light && k < (size_t)rr.n * 3; ++k)
                patch_light[k] = (direct_only ? 0.0f : rr.indirect[k]) + (indirect_only ? 0.0f : edirect[k]);
            if (!rc)
                rc = rad_cli_render_image(bake, &dd, patch_light, &cam, width, height, (int)spp, &cr, !indirect_only, emission,
                                          albedo_mat, &rgb, &t_render);
            free(patch_light);
        } else if (!rc && nimages) {
            rc = rad_cli_render_image(bake, &dd, direct_only ? NULL : rr.indirect, &cam, width, height, (int)spp, &cr,
                              !indirect_only, NULL, albedo_mat, &rgb, &t_render);
        }
        if (!rc && rgb && !render_gl) rc = rad_cli_probes_draw(&pset, bake, &dd, &cam, width, height, !indirect_only, rgb);
        for (i = 0; !rc && rgb && i < nimages; ++i)
            if (!(rc = rad_cli_write_image(images[i], width, height, rgb, exposure))) images_written++;
        if (rc) {
            /* All or nothing: a failed command removes the outputs it wrote itself. */
            if (csv_written) remove(csv);
            if (lmo.written) remove(lmo.out);
            if (vxo.written) remove(vxo.out);
            rad_cli_probes_fail(&pset);
            for (i = 0; i < images_written; ++i) remove(images[i]);
        }
    }
    if (!rc) {
        double sd[3] = {0, 0, 0}, si_[3] = {0, 0, 0};
        uint32_t p;
        int c;
        for (p = 0; p < rr.n; ++p)
            for (c = 0; c < 3; ++c) {
                sd[c] += rr.direct[3 * p + c];
                si_[c] += rr.indirect[3 * p + c];
            }
        if (json) {
            printf("{\"command\":\"relight\",\"bake\":\"%s\",\"patches\":%u,\"backend\":\"%s\",\"device\":\"%s\",\"matrix\":\"%s\",\"lights\":%d,"
                   "\"emitters\":%s,\"bytes_matrix\":%llu,\"bytes_s\":%llu,\"direct_mean\":[%.9g,%.9g,%.9g],\"indirect_mean\":[%.9g,%.9g,%.9g],"
                   "\"timings\":{\"load\":%.6f,\"direct\":%.6f,\"upload\":%.6f,\"multiply\":%.6f,"
                   "\"multiply_min\":%.6f,\"multiply_max\":%.6f,\"render\":%.6f},\"repeat\":%u",
                   bake_path, rr.n, rad_backend_name(rr.backend), rr.device, matrix_name(rr.matrix_kind), nlights,
                   no_emit ? "false" : "true", (unsigned long long)info.bytes_matrix, (unsigned long long)info.bytes_s, sd[0] / rr.n, sd[1] / rr.n, sd[2] / rr.n, si_[0] / rr.n,
                   si_[1] / rr.n, si_[2] / rr.n, t_load, rr.t_direct, rr.t_upload, rr.t_multiply_median,
                   rr.t_multiply_min, rr.t_multiply_max, t_render, repeat);
            if (fb)
                printf(",\"first_bounce\":{\"rays\":%u,\"nonzeros\":%llu,\"bytes\":%llu,\"create_s\":%.6f,\"frame_s\":%.6f}", fb_rays,
                       (unsigned long long)fbi.nonzeros, (unsigned long long)fbi.bytes, t_fb_create, t_fb_frame);
            if (emitters.count)
                printf(",\"emitter_bases\":{\"count\":%d,\"bytes\":%zu,\"basis_s\":%.6f,\"apply_s\":%.6f}", est.count, est.bytes,
                       est.t_basis, est.t_apply);
            if (nprobes) {
                rad_cli_probe_values_json(nprobes, (const float (*)[3])probes, (const float (*)[2][6][3])probe_out);
            }
            rad_cli_probes_json(&pset);
            if (alb)
                printf(",\"albedo_update\":{\"patches\":%zu,\"bytes\":%zu,\"create_s\":%.6f,\"apply_s\":%.6f}",
                       rad_albedo_patch_count(alb), rad_albedo_bytes(alb), t_alb_create, t_alb_apply);
            rad_cli_lightmap_json(&lmo);
            rad_cli_vertex_json(&vxo);
            printf(",\"images\":[");
            for (i = 0; i < nimages; ++i) printf("%s\"%s\"", i ? "," : "", images[i]);
            printf("]}\n");
        } else {
            printf("relit %s: %u patches, %s matrix on %s, direct %.3fs, multiply %.3f ms (median of %u), render %.2fs\n",
                   bake_path, rr.n, matrix_name(rr.matrix_kind), rad_backend_name(rr.backend), rr.t_direct,
                   rr.t_multiply_median * 1e3, repeat, t_render);
            rad_cli_lightmap_print(&lmo);
            rad_cli_vertex_print(&vxo);
            if (fb)
                printf("first bounce from the samples: %u rays per patch, %llu non-zeros (%.1f MB), create %.2fs, frame %.3fs\n",
                       fb_rays, (unsigned long long)fbi.nonzeros, fbi.bytes / 1e6, t_fb_create, t_fb_frame);
        }
    }
    free(rgb);
    free(edirect);
    free(emission);
    free(albedo_mat);
    rad_cli_lightmap_free(&lmo);
    rad_albedo_destroy(alb);
    rad_bounce_destroy(fb);
    rad_cli_probes_free(&pset);
    rad_cli_relight_free(&rr);
    rad_cli_rays_close(&cr);
    rad_bake_destroy(bake);
    return rc;
}
