/* perf_speed.c - speed bounds that the unit tests used to assert with a clock (they flaked
 * under load), run by `make bench` (scripts/bench.mk) on a quiet machine. Each case prints
 * its time and its bound; any time above its bound makes the program exit 1. The bounds are
 * the ones the tests had: loose, so that they catch a pathological (e.g. quadratic) regression,
 * not a slow machine. All on one thread (the library's default hooks).
 *   bvh    rad__bvh_build of 331k random small triangles                           < 20 s
 *   voxel  voxelize a 329k-triangle room with a sphere into 16k patches           < 30 s
 *   ff     form factors of a closed unit box, 1944 patches (16 samples asked), with
 *          a block as occluder                                                     < 30 s
 * What the tests still check without a clock: test_visibility (bvh_331k_random_triangles),
 * test_voxel (voxel_330k_triangles_16k_patches), test_formfactor (ff_big_box: its exact ray
 * count). */
#include "helpers.h"
#include "internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int g_failed;

static void report(const char *name, double secs, double bound, const char *what)
{
    int ok = secs < bound;
    printf("perf %-6s %8.3f s (bound %.0f s): %s%s\n", name, secs, bound, what, ok ? "" : "  REGRESSION");
    if (!ok) g_failed = 1;
}

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) /* [0,1) */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static void perf_bvh(void)
{
    const uint32_t nt = 331000;
    rad_test_geo g;
    rad__bvh *bvh = NULL;
    uint32_t i;
    int k;
    double t0, t;
    char what[96];
    memset(&g, 0, sizeof g);
    for (i = 0; i < nt; ++i) { /* as test_visibility's soup: 331k triangles of size ~0.004 in [0,1]^3 */
        double c[3], v[3][3];
        int j;
        for (k = 0; k < 3; ++k) c[k] = rnd();
        for (j = 0; j < 3; ++j)
            for (k = 0; k < 3; ++k) v[j][k] = c[k] + 0.004 * (2.0 * rnd() - 1.0);
        rad_test_geo_tri(&g, v[0], v[1], v[2], 0);
    }
    if (g.failed) {
        printf("perf bvh: out of memory\n");
        g_failed = 1;
        return;
    }
    t0 = rad_test_now();
    if (rad__bvh_build(NULL, g.pos, g.nt, &bvh) != RAD_OK) {
        printf("perf bvh: build failed\n");
        g_failed = 1;
    }
    t = rad_test_now() - t0;
    snprintf(what, sizeof what, "BVH build, %u random triangles", nt);
    report("bvh", t, 20.0, what);
    rad__bvh_destroy(NULL, bvh);
    rad_test_geo_free(&g);
}

static void perf_voxel(void)
{
    /* test_voxel's scene: a 10 x 8 x 3 room (walls finely tessellated: 128k triangles) and a
     * sphere of 201k, 16000 patches of 16 samples, no culling */
    rad_test_geo g;
    rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    rad_scene *s;
    rad__voxelize_desc d;
    rad__patches p;
    double t0, t;
    char what[128];
    memset(&g, 0, sizeof g);
    rad_test_geo_room_sphere(&g, 0);
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    if (!s) {
        printf("perf voxel: scene failed\n");
        g_failed = 1;
        return;
    }
    memset(&d, 0, sizeof d);
    memset(&p, 0, sizeof p);
    d.target_patches = 16000;
    d.samples_per_patch = 16;
    t0 = rad_test_now();
    if (rad__voxelize(s, &d, &p) != RAD_OK) {
        printf("perf voxel: voxelize failed\n");
        g_failed = 1;
    }
    t = rad_test_now() - t0;
    snprintf(what, sizeof what, "voxelize %u triangles -> %u patches, %u samples", s->tri_count, p.n, p.sample_count);
    report("voxel", t, 30.0, what);
    rad__patches_free(NULL, &p);
    rad_scene_destroy(s);
}

static void perf_ff(void)
{
    /* test_formfactor's big box: the unit cube, 18 x 18 patches per face (h = 1/18), about 16
     * samples each (the voxelizer's); occluded by the block [0.35, 0.65] x [0, 0.4] x [0.35, 0.65] (a BVH) */
    const double lo[3] = {0.35, 0.0, 0.35}, hi[3] = {0.65, 0.4, 0.65};
    rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    rad_test_geo g;
    rad_scene *room, *block;
    rad__voxelize_desc vd;
    rad__patches p;
    rad__ff_desc fd;
    float *F = NULL;
    uint64_t rays = 0;
    double t0, t = 0.0;
    char what[128];
    memset(&g, 0, sizeof g);
    memset(&p, 0, sizeof p);
    room = rad_test_room_scene(0.5f, NULL, NULL);
    rad_test_geo_box(&g, lo, hi, 0, 0);
    block = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    memset(&vd, 0, sizeof vd);
    vd.voxel_size = 1.0f / 18.0f;
    vd.samples_per_patch = 16;
    if (!room || !block || rad__voxelize(room, &vd, &p) != RAD_OK ||
        !(F = (float *)malloc(sizeof(float) * (size_t)p.n * p.n + 1))) {
        printf("perf ff: setup failed\n");
        g_failed = 1;
    } else {
        memset(&fd, 0, sizeof fd);
        fd.visibility.occluded = rad__bvh_segments_occluded;
        fd.visibility.user = block->bvh;
        fd.rays_traced = &rays;
        t0 = rad_test_now();
        if (rad__form_factors(NULL, &p, &fd, F) != RAD_OK) {
            printf("perf ff: form factors failed\n");
            g_failed = 1;
        }
        t = rad_test_now() - t0;
        snprintf(what, sizeof what, "form factors, %u patches, %u samples, %llu rays", p.n, p.sample_count,
                 (unsigned long long)rays);
        report("ff", t, 30.0, what);
    }
    free(F);
    rad__patches_free(NULL, &p);
    rad_scene_destroy(room);
    rad_scene_destroy(block);
}

int main(void)
{
    perf_bvh();
    perf_voxel();
    perf_ff();
    printf("perf_speed: %s\n", g_failed ? "REGRESSION (or failure) above" : "all within bounds");
    return g_failed;
}
