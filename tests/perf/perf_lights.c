/* perf_lights.c - many lights (issue 13 §3), run by `make bench-perf`: direct light on the
 * patches of a Cornell box bake of about 4000 patches with 64 point lights with ranges, against
 * 2 point lights without, and the cost of each light type, timed round-robin (medians and
 * min/max of 9 rounds); then the error and time of lighting fewer sample points per patch
 * (rad_direct_desc.patch_samples), and of CPU shadow maps (rad_direct_desc.shadows, sizes 128 to
 * 1024, filters 1 to 3) against the rays (Embree when built), round-robin in rotated order. Exits
 * 1 when 64 ranged lights take more than 4x the time of 2 lights (the target).
 *     perf_lights [PATCHES] [BAKE.radb LIGHT...]
 * PATCHES: the Cornell bake's target (default 4000); with BAKE.radb and lights in the CLI's
 * --light syntax, the patch_samples and shadow-map sweeps run on that bake with those lights
 * instead. */
#include "cliargs.h"
#include "helpers.h"
#include "sceneio.h"
#include "threads.h"
#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { ROUNDS = 9, SETS = 6 };

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    static rad_light many[64], two[2], sun, rect, disk;
    rad_cli_scene cs;
    rad_hooks hooks;
    rad_bake_desc bd;
    rad_bake *b = NULL;
    rad_bake_info info;
    rad_direct_desc dd[SETS];
    const char *names[SETS] = {"2 point lights, no range", "64 point lights, range 120", "64 point lights, no range",
                               "1 sun", "1 rect light (16 rays)", "1 disk light (16 rays)"};
    double t[SETS][ROUNDS], med[SETS];
    char err[256];
    int threads = rad_threads_count(), i, r, s;
    uint32_t target = argc > 1 ? (uint32_t)atoi(argv[1]) : 4000u;
    float *direct;
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    if (rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err)) {
        fprintf(stderr, "perf_lights: %s\n", err);
        return 1;
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.target_patches = target;
    bd.hooks = hooks;
    bd.bounces = 1; /* only the patches matter here: the cheapest S */
    if (rad_bake_create(&bd, &b)) {
        fprintf(stderr, "perf_lights: bake failed\n");
        return 1;
    }
    rad_bake_get_info(b, &info);
    direct = (float *)calloc(3 * (size_t)info.patch_count, sizeof(float));
    /* 64 lights on an 8 x 8 grid under the ceiling of the 556 mm box; a range of 120 mm */
    for (i = 0; i < 64; ++i) {
        memset(&many[i], 0, sizeof many[i]);
        many[i].type = RAD_LIGHT_POINT;
        many[i].position[0] = 40.0f + 68.0f * (float)(i % 8);
        many[i].position[1] = 60.0f + 60.0f * (float)((i / 8) % 8);
        many[i].position[2] = 40.0f + 68.0f * (float)((i * 5) % 8);
        many[i].intensity[0] = many[i].intensity[1] = many[i].intensity[2] = 500.0f;
        many[i].range = 120.0f;
    }
    for (i = 0; i < 2; ++i) {
        two[i] = many[i * 37];
        two[i].range = 0.0f;
    }
    memset(&sun, 0, sizeof sun);
    sun.type = RAD_LIGHT_SUN;
    sun.direction[0] = 0.1f, sun.direction[1] = -0.3f, sun.direction[2] = 1.0f;
    sun.intensity[0] = sun.intensity[1] = sun.intensity[2] = 1.0f;
    memset(&rect, 0, sizeof rect);
    rect.type = RAD_LIGHT_RECT;
    rect.position[0] = 278.0f, rect.position[1] = 540.0f, rect.position[2] = 280.0f;
    rect.direction[1] = -1.0f;
    rect.size[0] = 130.0f, rect.size[1] = 105.0f;
    rect.intensity[0] = rect.intensity[1] = rect.intensity[2] = 10.0f;
    disk = rect;
    disk.type = RAD_LIGHT_DISK;
    disk.size[0] = 60.0f;
    for (s = 0; s < SETS; ++s) {
        memset(&dd[s], 0, sizeof dd[s]);
        dd[s].skip_emitters = 1;
    }
    dd[0].lights = two, dd[0].light_count = 2;
    dd[1].lights = many, dd[1].light_count = 64;
    dd[3].lights = &sun, dd[3].light_count = 1;
    dd[4].lights = &rect, dd[4].light_count = 1;
    dd[5].lights = &disk, dd[5].light_count = 1;
    {
        static rad_light unranged[64];
        for (i = 0; i < 64; ++i) {
            unranged[i] = many[i];
            unranged[i].range = 0.0f;
        }
        dd[2].lights = unranged, dd[2].light_count = 64;
        for (r = 0; r < ROUNDS; ++r)
            for (s = 0; s < SETS; ++s) {
                double t0 = rad_test_now();
                rad_bake_direct(b, &dd[s], direct);
                t[s][r] = rad_test_now() - t0;
            }
    }
    printf("perf_lights: Cornell box, %u patches, %llu sample points, %d threads, ms (median [min, max] of %d rounds):\n",
           info.patch_count, (unsigned long long)info.samples_total, threads, ROUNDS);
    for (s = 0; s < SETS; ++s) {
        qsort(t[s], ROUNDS, sizeof(double), cmp);
        med[s] = t[s][ROUNDS / 2];
        printf("  %-28s %8.2f [%.2f, %.2f]\n", names[s], 1e3 * med[s], 1e3 * t[s][0], 1e3 * t[s][ROUNDS - 1]);
    }
    printf("perf lights64 x%.2f of 2 lights (bound x4)%s\n", med[1] / med[0], med[1] / med[0] <= 4.0 ? "" : "  REGRESSION");
    {
        /* fewer sample points per patch: error against all of them, and time (round-robin) */
        static const uint32_t ms[5] = {1, 2, 4, 8, 0};
        static rad_light given[16];
        const rad_bake *sb = b;
        rad_bake *loaded = NULL;
        rad_bake_info si;
        rad_direct_desc sd = dd[0];
        double ts[5][ROUNDS];
        float *ref, *x;
        int j;
        if (argc > 3) {
            int ng = 0;
            if (rad_bake_load(argv[2], &hooks, &loaded) != RAD_OK) {
                fprintf(stderr, "perf_lights: cannot load %s\n", argv[2]);
                return 1;
            }
            for (j = 3; j < argc && ng < 16; ++j)
                if (rad_cli_parse_light(argv[j], &given[ng])) ng++;
            sb = loaded;
            sd.lights = given;
            sd.light_count = (size_t)ng;
            sd.skip_emitters = 1;
        }
        rad_bake_get_info(sb, &si);
        ref = (float *)calloc(3 * (size_t)si.patch_count, sizeof(float));
        x = (float *)calloc(3 * (size_t)si.patch_count, sizeof(float));
        for (r = 0; ref && x && r < ROUNDS; ++r)
            for (s = 0; s < 5; ++s) {
                double t0 = rad_test_now();
                sd.patch_samples = ms[s];
                rad_bake_direct(sb, &sd, s == 4 ? ref : x);
                ts[s][r] = rad_test_now() - t0;
            }
        printf("perf_lights: patch_samples on %s (%u patches, %llu samples, %zu lights), ms and relative RMS against all:\n",
               argc > 3 ? argv[2] : "the Cornell bake", si.patch_count, (unsigned long long)si.samples_total, sd.light_count);
        for (s = 0; ref && x && s < 5; ++s) {
            double e = 0.0;
            sd.patch_samples = ms[s];
            rad_bake_direct(sb, &sd, x);
            e = rad_test_rel_rms_f(x, ref, 3 * (size_t)si.patch_count);
            qsort(ts[s], ROUNDS, sizeof(double), cmp);
            printf("  patch_samples %-4s %8.2f [%.2f, %.2f]  error %.2e\n", ms[s] ? (ms[s] == 1 ? "1" : ms[s] == 2 ? "2" : ms[s] == 4 ? "4" : "8") : "all",
                   1e3 * ts[s][ROUNDS / 2], 1e3 * ts[s][0], 1e3 * ts[s][ROUNDS - 1], e);
        }
        /* shadow maps for the same lights (rad_direct_desc.shadows): time against the rays
         * (Embree when built, as the frame bench) round-robin, error against the rays */
        if (ref && x) {
            enum { NM = 1 + 3 * 4 };
            static const uint32_t msz[4] = {128, 256, 512, 1024};
            rad_direct_desc md[NM];
            double tm[NM][ROUNDS], load[3] = {0, 0, 0};
            const char *vis = "bvh";
            FILE *lf;
#ifdef RAD_HAVE_EMBREE
            rad_embree *emb = NULL;
#endif
            md[0] = sd;
            md[0].patch_samples = 0;
#ifdef RAD_HAVE_EMBREE
            if (rad_embree_create(rad_bake_scene(sb), &emb) == RAD_OK) {
                md[0].visibility = RAD_VISIBILITY_CUSTOM;
                md[0].custom_visibility = rad_embree_visibility(emb);
                vis = "embree";
            }
#endif
            for (s = 1; s < NM; ++s) {
                md[s] = md[0];
                md[s].shadows = RAD_SHADOWS_MAP;
                md[s].shadow_map_size = msz[(s - 1) / 3];
                md[s].shadow_map_filter = (uint32_t)((s - 1) % 3 + 1);
            }
            lf = fopen("/proc/loadavg", "r");
            if (lf) {
                if (fscanf(lf, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
                fclose(lf);
            }
            rad_bake_direct(sb, &md[0], ref);
            for (r = 0; r < ROUNDS; ++r)
                for (s = 0; s < NM; ++s) {
                    /* rotated order: no row always runs right after another */
                    int q = (s + r) % NM;
                    double t0 = rad_test_now();
                    rad_bake_direct(sb, &md[q], x);
                    tm[q][r] = rad_test_now() - t0;
                }
            printf("perf_lights: shadow maps on %s (%u patches, %zu lights, %d threads, load %.1f), ms median [min, max] of %d "
                   "rounds, relative RMS of the patches' direct light against the rays:\n",
                   argc > 3 ? argv[2] : "the Cornell bake", si.patch_count, sd.light_count, threads, load[0], ROUNDS);
            for (s = 0; s < NM; ++s) {
                double e = 0.0;
                if (s) {
                    rad_bake_direct(sb, &md[s], x);
                    e = rad_test_rel_rms_f(x, ref, 3 * (size_t)si.patch_count);
                }
                qsort(tm[s], ROUNDS, sizeof(double), cmp);
                if (s == 0)
                    printf("  rays (%s)            %8.2f [%.2f, %.2f]\n", vis, 1e3 * tm[s][ROUNDS / 2], 1e3 * tm[s][0],
                           1e3 * tm[s][ROUNDS - 1]);
                else
                    printf("  map %4u, filter %u   %8.2f [%.2f, %.2f]  error %.2e\n", md[s].shadow_map_size,
                           md[s].shadow_map_filter, 1e3 * tm[s][ROUNDS / 2], 1e3 * tm[s][0], 1e3 * tm[s][ROUNDS - 1], e);
            }
#ifdef RAD_HAVE_EMBREE
            rad_embree_destroy(emb);
#endif
        }
        free(ref);
        free(x);
        rad_bake_destroy(loaded);
    }
    free(direct);
    rad_bake_destroy(b);
    rad_cli_scene_free(&cs);
    return med[1] / med[0] <= 4.0 ? 0 : 1;
}
