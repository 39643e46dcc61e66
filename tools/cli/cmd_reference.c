/* cmd_reference.c - `rad reference`: path-traced ground truth of a relight image (same scene,
 * lights, camera; tools/lib/reference.h). */
#include "cli.h"
#include "cliargs.h"
#include "image.h"
#include "reference.h"
#include "threads.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *reference_help =
    "usage: rad reference SCENE.obj|cornell|BAKE.radb --image OUT.hdr [options]\n"
    "  Unbiased path-traced ground truth of the image `rad relight --image` renders: same\n"
    "  scene, lights, camera, size and radiance units, so `rad compare` can measure the\n"
    "  radiosity error. Lambertian surfaces, next-event estimation with multiple importance\n"
    "  sampling, Russian roulette. Without --light the scene's own emitters light it.\n"
    "  --spp N                 paths per pixel (default 64; noise falls as 1/sqrt(N))\n"
    "  --image OUT.hdr|OUT.png the image (repeatable); --png OUT.png the same as PNG\n"
    "  --variance OUT.hdr      per-pixel variance of the estimate (for rad compare --variance-b)\n"
    "  --indirect-only         only light reflected twice or more (rad_render's indirect term)\n"
    "  --direct-only           only emission and light reflected once\n"
    "  --max-depth D           at most D reflections (biased; default 0 = unlimited)\n"
    "  --seed S                random seed (default 1); the image is deterministic per seed\n"
    RAD_CLI_LIGHT_HELP
    "  --no-emitters           the scene's emitters light nothing (still drawn, as by relight)\n"
    "  --emitter-samples N     accepted for relight compatibility (emitters are sampled per path)\n"
    "  --camera EX,EY,EZ:TX,TY,TZ:FOV  camera (default: the bake's, or the scene's)\n"
    "  --width W --height H    image size (default 256x256)\n"
    "  --exposure E            PNG exposure (default automatic)\n"
    "  --visibility V          bvh|embree ray engine (default: embree when built)\n"
    "  --threads N             worker threads (default: all cores)\n"
    RAD_CLI_SCENE_OPTS_HELP
    "                          (a .radb keeps what its bake dropped)\n"
    "  --probe X,Y,Z           irradiance (W/m^2) on a small surface at that point facing each axis\n"
    "                          direction, path traced: direct (straight from lights and emitters)\n"
    "                          and indirect (reflected once or more); in --json a top-level\n"
    "                          \"probes\" array shaped as rad relight --probe's (repeatable; --image\n"
    "                          is then optional)\n"
    "  --probe-samples N       paths per probe direction (default 262144); the JSON's\n"
    "                          \"probe_noise\" is the largest relative standard error of the values\n"
    "  --json                  machine-readable summary on stdout\n";

static int ref_parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out)
{
    char *end;
    unsigned long long v;
    if (!s || !*s || *s == '-') return 0;
    errno = 0;
    v = strtoull(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return 0;
    *out = (uint64_t)v;
    return 1;
}

#define REF_MAX_LIGHTS 64
#define REF_MAX_IMAGES 4
#define REF_MAX_PROBES 64

/* --probe: the six axis directions at each point, path traced (reference.h). */
static int ref_probes(const rad_reference_desc *rd, int nprobes, float (*probes)[3], uint32_t samples, float *out,
                      double *noise, double *seconds, uint64_t *rays)
{
    static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    size_t n = 6 * (size_t)nprobes, i;
    float *pos = malloc(n * 3 * sizeof *pos), *nrm = malloc(n * 3 * sizeof *nrm), *d = malloc(n * 3 * sizeof *d);
    float *ind = malloc(n * 3 * sizeof *ind), *dv = malloc(n * 3 * sizeof *dv), *iv = malloc(n * 3 * sizeof *iv);
    double t0 = rad_cli_now();
    rad_result r = RAD_ERROR_OUT_OF_MEMORY;
    int k;
    *noise = 0.0;
    if (pos && nrm && d && ind && dv && iv) {
        for (i = 0; i < n; ++i)
            for (k = 0; k < 3; ++k) {
                pos[3 * i + k] = probes[i / 6][k];
                nrm[3 * i + k] = axes[i % 6][k];
            }
        r = rad_reference_irradiance(rd, n, pos, nrm, samples, d, ind, dv, iv, rays);
    }
    /* out: [probe][direct, indirect][+x..-z][rgb], as cmd_relight.c */
    for (i = 0; r == RAD_OK && i < n; ++i)
        for (k = 0; k < 3; ++k) {
            size_t p = i / 6, a = i % 6;
            out[((p * 2 + 0) * 6 + a) * 3 + k] = d[3 * i + k];
            out[((p * 2 + 1) * 6 + a) * 3 + k] = ind[3 * i + k];
            if (d[3 * i + k] > 0.0f && sqrt(dv[3 * i + k]) / d[3 * i + k] > *noise) *noise = sqrt(dv[3 * i + k]) / d[3 * i + k];
            if (ind[3 * i + k] > 0.0f && sqrt(iv[3 * i + k]) / ind[3 * i + k] > *noise) *noise = sqrt(iv[3 * i + k]) / ind[3 * i + k];
        }
    *seconds = rad_cli_now() - t0;
    free(pos);
    free(nrm);
    free(d);
    free(ind);
    free(dv);
    free(iv);
    if (r) return rad_cli_fail("--probe: %s", rad_result_string(r));
    return 0;
}

int rad_cli_reference(int argc, char **argv)
{
    const char *scene_arg = NULL, *images[REF_MAX_IMAGES], *var_path = NULL;
    const char *vis = NULL, *mode_name;
    rad_light lights[REF_MAX_LIGHTS];
    rad_camera cam;
    rad_reference_desc rd;
    rad_reference_stats st;
    rad_direct_desc dd;
    rad_cli_scene cs;
    rad_cli_scene_opts scene_opts;
    rad_bake *bake = NULL;
    const rad_scene *scene = NULL;
    rad_hooks hooks;
    uint64_t u, seed = 1, spp = 64, maxd = 0;
    int nimages = 0, nlights = 0, no_emit = 0, json = 0, has_cam = 0, mode = RAD_REFERENCE_FULL;
    int width = 256, height = 256, threads = rad_threads_count(), i, rc = 0, written = 0;
    float exposure = 0.0f, *rgb = NULL, *var = NULL;
    static float probes[REF_MAX_PROBES][3], probe_out[REF_MAX_PROBES][2][6][3];
    int nprobes = 0;
    uint32_t probe_samples = 262144;
    double probe_noise = 0.0, probe_s = 0.0;
    uint64_t probe_rays = 0;
    rad_result r;
#ifdef RAD_HAVE_EMBREE
    rad_embree *emb = NULL;
    vis = "embree";
#else
    vis = "bvh";
#endif
    memset(&cs, 0, sizeof cs);
    memset(&scene_opts, 0, sizeof scene_opts);
    memset(&cam, 0, sizeof cam);
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(reference_help, stdout);
            return 0;
        }
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--light") == 0) {
            if (!v || nlights >= REF_MAX_LIGHTS || !rad_cli_parse_light(v, &lights[nlights]))
                return rad_cli_usage("reference", "%s", RAD_CLI_LIGHT_ERROR);
            nlights++; i++;
        } else if (strcmp(a, "--camera") == 0) {
            if (!v || !rad_cli_parse_camera(v, &cam)) return rad_cli_usage("reference", "%s", "--camera needs EX,EY,EZ:TX,TY,TZ:FOV");
            has_cam = 1; i++;
        } else if (strcmp(a, "--image") == 0 || strcmp(a, "--png") == 0) {
            if (!v || nimages >= REF_MAX_IMAGES) return rad_cli_usage("reference", "%s needs a path (at most 4 images)", a);
            if (a[2] == 'p' ? !rad_cli_ends_with(v, ".png") : !rad_cli_ends_with(v, ".png") && !rad_cli_ends_with(v, ".hdr"))
                return rad_cli_usage("reference", "%s: the image must end in .png or .hdr (--png: .png)", v);
            images[nimages++] = v; i++;
        } else if (strcmp(a, "--variance") == 0) {
            if (!v || !rad_cli_ends_with(v, ".hdr")) return rad_cli_usage("reference", "%s", "--variance needs a .hdr path");
            var_path = v; i++;
        } else if (strcmp(a, "--spp") == 0) {
            if (!ref_parse_u64(v, 1, 1048576, &spp)) return rad_cli_usage("reference", "%s", "--spp needs 1..1048576");
            i++;
        } else if (strcmp(a, "--width") == 0 || strcmp(a, "--height") == 0) {
            if (!ref_parse_u64(v, 1, 8192, &u)) return rad_cli_usage("reference", "%s needs 1..8192", a);
            if (a[2] == 'w') width = (int)u; else height = (int)u;
            i++;
        } else if (strcmp(a, "--max-depth") == 0) {
            if (!ref_parse_u64(v, 0, 1000, &maxd)) return rad_cli_usage("reference", "%s", "--max-depth needs 0..1000 (0 = unlimited)");
            i++;
        } else if (strcmp(a, "--seed") == 0) {
            if (!ref_parse_u64(v, 0, UINT64_MAX, &seed)) return rad_cli_usage("reference", "%s", "--seed needs a non-negative integer");
            i++;
        } else if (strcmp(a, "--emitter-samples") == 0) {
            if (!ref_parse_u64(v, 1, 4096, &u)) return rad_cli_usage("reference", "%s", "--emitter-samples needs 1..4096");
            i++;
        } else if (strcmp(a, "--exposure") == 0) {
            char *end;
            double e = v ? strtod(v, &end) : 0.0;
            if (!v || *end || !(e > 0.0) || !(e < 3e38)) return rad_cli_usage("reference", "%s", "--exposure needs a positive number");
            exposure = (float)e; i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || (strcmp(v, "bvh") != 0 && strcmp(v, "embree") != 0))
                return rad_cli_usage("reference", "%s", "--visibility must be bvh or embree (a path tracer needs shadows)");
            vis = v; i++;
        } else if (strcmp(a, "--threads") == 0) {
            if (!ref_parse_u64(v, 1, 64, &u)) return rad_cli_usage("reference", "%s", "--threads needs 1..64");
            threads = (int)u; i++;
        } else if (strcmp(a, "--indirect-only") == 0 || strcmp(a, "--direct-only") == 0) {
            int m = a[2] == 'i' ? RAD_REFERENCE_INDIRECT : RAD_REFERENCE_DIRECT;
            if (mode != RAD_REFERENCE_FULL && mode != m) return rad_cli_usage("reference", "%s", "--indirect-only and --direct-only exclude each other");
            mode = m;
        } else if (strcmp(a, "--no-emitters") == 0) {
            no_emit = 1;
        } else if (strcmp(a, "--probe") == 0) {
            if (!v || nprobes >= REF_MAX_PROBES || !rad_cli_parse_vec(v, 3, probes[nprobes]))
                return rad_cli_usage("reference", "--probe needs X,Y,Z (at most %d)", REF_MAX_PROBES);
            nprobes++;
            i++;
        } else if (strcmp(a, "--probe-samples") == 0) {
            if (!ref_parse_u64(v, 1, 1u << 30, &u)) return rad_cli_usage("reference", "%s", "--probe-samples needs 1..1073741824");
            probe_samples = (uint32_t)u;
            i++;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (a[0] == '-' && a[1]) {
            char err[160];
            int took = rad_cli_scene_opt(a, v, &scene_opts, err, sizeof err);
            if (took < 0) return rad_cli_usage("reference", "%s", err);
            if (took == 0) return rad_cli_usage("reference", "unknown option '%s'", a);
            i++;
        } else if (!scene_arg) {
            scene_arg = a;
        } else {
            return rad_cli_usage("reference", "unexpected argument '%s'", a);
        }
    }
    if (!scene_arg) return rad_cli_usage("reference", "%s", "missing SCENE.obj|cornell|BAKE.radb");
    if (!nimages && !var_path && !nprobes)
        return rad_cli_usage("reference", "%s", "nothing to write: give --image (or --png, --variance) or --probe");
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    if (rad_cli_ends_with(scene_arg, ".radb")) {
        r = rad_bake_load(scene_arg, &hooks, &bake);
        if (r) return rad_cli_fail("%s: %s", scene_arg, rad_result_string(r));
        scene = rad_bake_scene(bake);
        if (!has_cam) cam = rad_cli_bake_camera(bake); /* the default camera of rad relight */
    } else {
        char err[512];
        r = rad_cli_scene_load_opts(scene_arg, &hooks, &scene_opts, &cs, err, sizeof err);
        if (r) {
            fprintf(stderr, "rad: error: %s\n", err);
            return 1;
        }
        scene = cs.scene;
        /* rad bake stores this camera, so relight of that bake uses the same one. */
        if (!has_cam) cam = cs.camera;
    }
    memset(&dd, 0, sizeof dd);
    dd.lights = lights;
    dd.light_count = (size_t)nlights;
    dd.skip_emitters = no_emit;
    memset(&rd, 0, sizeof rd);
    rd.scene = scene;
    rd.direct = &dd;
    rd.mode = mode;
    rd.camera = cam;
    rd.width = width;
    rd.height = height;
    rd.spp = (uint32_t)spp;
    rd.max_bounces = (uint32_t)maxd;
    rd.seed = seed;
    rd.parallel_for = hooks.parallel_for;
    rd.parallel_user = hooks.parallel_user;
    if (strcmp(vis, "embree") == 0) {
#ifdef RAD_HAVE_EMBREE
        r = rad_embree_create(scene, &emb);
        if (r) {
            rc = rad_cli_fail("%s: %s", "embree", rad_result_string(r));
            goto done;
        }
        rd.intersect = rad_cli_embree_intersect;
        rd.intersect_user = emb;
#else
        rc = rad_cli_fail("%s: %s", "--visibility embree", "this build has no Embree (install libembree-dev and rebuild, or use bvh)");
        goto done;
#endif
    }
    if (nprobes) {
        rad_scene_info si;
        int c2;
        rad_scene_get_info(scene, &si);
        for (i = 0; i < nprobes; ++i)
            for (c2 = 0; c2 < 3; ++c2)
                if (!(probes[i][c2] >= si.bounds_min[c2] && probes[i][c2] <= si.bounds_max[c2])) {
                    rc = rad_cli_fail("--probe %g,%g,%g: outside the scene's bounds", probes[i][0], probes[i][1], probes[i][2]);
                    goto done;
                }
        if ((rc = ref_probes(&rd, nprobes, probes, probe_samples, probe_out[0][0][0], &probe_noise, &probe_s, &probe_rays)))
            goto done;
    }
    memset(&st, 0, sizeof st);
    rgb = (float *)malloc((size_t)width * height * 3 * sizeof *rgb);
    var = (float *)malloc((size_t)width * height * 3 * sizeof *var);
    if (!rgb || !var) {
        rc = rad_cli_fail("%s: %s", "reference", "out of memory for the image");
        goto done;
    }
    if (nimages || var_path) {
        r = rad_reference_render(&rd, rgb, var, &st);
        if (r) {
            rc = rad_cli_fail("%s: %s", "reference", rad_result_string(r));
            goto done;
        }
    } else {
        memset(rgb, 0, (size_t)width * height * 3 * sizeof *rgb);
    }
    for (i = 0; i <= nimages && !rc; ++i) {
        const char *path = i < nimages ? images[i] : var_path;
        if (!path) break;
        if (i == nimages) r = rad_image_write_hdr(path, width, height, var);
        else if (rad_cli_ends_with(path, ".hdr")) r = rad_image_write_hdr(path, width, height, rgb);
        else r = rad_image_write_png(path, width, height, rgb, exposure > 0.0f ? exposure : rad_image_auto_exposure(width, height, rgb));
        if (r) {
            fprintf(stderr, "rad: error: %s: %s (%s)\n", path, rad_result_string(r), rad_image_last_error());
            rc = 1;
        } else {
            written++;
        }
    }
    if (rc) {
        /* All or nothing: a failed command removes the outputs it wrote itself. */
        for (i = 0; i < written; ++i) remove(i < nimages ? images[i] : var_path);
        goto done;
    }
    mode_name = mode == RAD_REFERENCE_FULL ? "full" : mode == RAD_REFERENCE_DIRECT ? "direct" : "indirect";
    {
        double mean[3] = {0, 0, 0};
        size_t p, npix = (size_t)width * height;
        int k;
        for (p = 0; p < npix; ++p)
            for (k = 0; k < 3; ++k) mean[k] += rgb[3 * p + k];
        for (k = 0; k < 3; ++k) mean[k] /= (double)npix;
        if (json) {
            printf("{\"command\":\"reference\",\"scene\":");
            rad_cli_json_string(scene_arg);
            printf(",\"mode\":\"%s\",\"width\":%d,\"height\":%d,\"spp\":%llu,\"seed\":%llu,\"max_depth\":%llu,"
                   "\"lights\":%d,\"emitters\":%s,\"engine\":\"%s\",\"threads\":%d,\"paths\":%llu,\"rays\":%llu,"
                   "\"mean_vertices\":%.6g,\"mean\":[%.9g,%.9g,%.9g],\"noise_rel\":%.6g,\"seconds\":%.6f,"
                   "\"mrays_per_s\":%.6g,\"images\":[",
                   mode_name, width, height, (unsigned long long)spp, (unsigned long long)seed,
                   (unsigned long long)maxd, nlights, no_emit ? "false" : "true", vis, threads,
                   (unsigned long long)st.paths, (unsigned long long)st.rays, st.mean_vertices, mean[0],
                   mean[1], mean[2], st.noise_rel, st.seconds,
                   st.seconds > 0.0 ? (double)st.rays / st.seconds * 1e-6 : 0.0);
            for (i = 0; i < nimages; ++i) {
                if (i) putchar(',');
                rad_cli_json_string(images[i]);
            }
            printf("],\"variance\":");
            if (var_path) rad_cli_json_string(var_path);
            else printf("null");
            {
                rad_scene_info si;
                rad_scene_get_info(scene, &si);
                printf(",\"duplicate_triangles\":%lu,\"duplicate_area\":%.9g", (unsigned long)si.duplicate_triangles,
                       si.duplicate_area);
            }
            if (nprobes) {
                printf(",\"probe_samples\":%u,\"probe_noise\":%.6g,\"probe_rays\":%llu,\"probe_seconds\":%.6f",
                       probe_samples, probe_noise, (unsigned long long)probe_rays, probe_s);
                rad_cli_probe_values_json(nprobes, (const float (*)[3])probes, (const float (*)[2][6][3])probe_out);
            }
            printf("}\n");
        } else if (!nimages && !var_path) {
            static const char *keys[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
            int pi2, k2;
            for (pi2 = 0; pi2 < nprobes; ++pi2)
                for (k2 = 0; k2 < 6; ++k2)
                    printf("probe %g,%g,%g %s: direct %.6g %.6g %.6g, indirect %.6g %.6g %.6g W/m^2\n", probes[pi2][0],
                           probes[pi2][1], probes[pi2][2], keys[k2], probe_out[pi2][0][k2][0], probe_out[pi2][0][k2][1],
                           probe_out[pi2][0][k2][2], probe_out[pi2][1][k2][0], probe_out[pi2][1][k2][1], probe_out[pi2][1][k2][2]);
            printf("reference probes: %u paths per direction, largest relative standard error %.3g%%, %.2fs\n", probe_samples,
                   100.0 * probe_noise, probe_s);
        } else {
            printf("reference %s: %dx%d, %llu spp, %s, %.2fs (%.2f Mrays/s, %.2f vertices/path), "
                   "noise %.3g%% relative RMS\n",
                   scene_arg, width, height, (unsigned long long)spp, mode_name, st.seconds,
                   st.seconds > 0.0 ? (double)st.rays / st.seconds * 1e-6 : 0.0, st.mean_vertices,
                   100.0 * st.noise_rel);
        }
    }
done:
    free(rgb);
    free(var);
#ifdef RAD_HAVE_EMBREE
    rad_embree_destroy(emb);
#endif
    rad_bake_destroy(bake);
    rad_cli_scene_free(&cs);
    return rc;
}
