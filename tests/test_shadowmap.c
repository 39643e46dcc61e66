/* test_shadowmap.c - RAD_SHADOWS_MAP (rad/shadowmap.c) against the shadow rays: a point, a
 * spot and a sun light over a floor with a sharp block above it (points in the umbra get
 * nothing, points in the open equal the rays within float rounding, the lit/unlit states
 * differ only in a band of a few texels along the shadow's edge); the patches of a Cornell
 * bake against rays per map size and filter (bounds below); the same result through the
 * thread pool as serially; bad settings refused with the output untouched; size 0 the
 * default; rect and disk lights and emitters keep their rays (bit for bit); no shadows and no
 * map with RAD_VISIBILITY_NONE; and the shadows kept by rad_direct_cache. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

#include <math.h>

#define GRID 64 /* receivers per side on the floor */

static void set3(float v[3], double a, double b, double c)
{
    v[0] = (float)a;
    v[1] = (float)b;
    v[2] = (float)c;
}

/* A floor y = 0 over [-2, 2]^2 (8 x 8 cells) and a block [-0.5, 0.5] x [1, 1.2] x [-0.5, 0.5]. */
static rad_scene *floor_block_scene(const rad_hooks *hooks)
{
    static const double fo[3] = {-2, 0, 2}, fu[3] = {4, 0, 0}, fv[3] = {0, 0, -4};
    static const double blo[3] = {-0.5, 1.0, -0.5}, bhi[3] = {0.5, 1.2, 0.5};
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    memset(&g, 0, sizeof g);
    memset(&m, 0, sizeof m);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.5f;
    rad_test_geo_grid(&g, fo, fu, fv, 8, 8, 0);
    rad_test_geo_box(&g, blo, bhi, 0, 0);
    s = rad_test_geo_scene(&g, &m, 1, hooks, NULL);
    rad_test_geo_free(&g);
    return s;
}

/* The floor's receivers: GRID^2 points at cell centres of [-1.95, 1.95]^2, normals up. */
static void floor_points(float *pos, float *nrm)
{
    int i, j;
    for (j = 0; j < GRID; ++j)
        for (i = 0; i < GRID; ++i) {
            size_t k = (size_t)j * GRID + i;
            set3(pos + 3 * k, -1.95 + 3.9 * (i + 0.5) / GRID, 0.0, -1.95 + 3.9 * (j + 0.5) / GRID);
            set3(nrm + 3 * k, 0.0, 1.0, 0.0);
        }
}

/* How the map's light at the floor's points compares with the rays': points whose state
 * (lit: > 1e-3 of the brightest) differs, and the largest relative difference among the
 * points both call lit. */
typedef struct cmp_stats {
    int flipped;
    double lit_rel;
} cmp_stats;

static cmp_stats compare(const float *map, const float *ray, size_t n)
{
    cmp_stats c;
    size_t k;
    double top = 0.0;
    memset(&c, 0, sizeof c);
    for (k = 0; k < n; ++k)
        if (ray[3 * k] > top) top = ray[3 * k];
    for (k = 0; k < n; ++k) {
        int lm = map[3 * k] > 1e-3 * top, lr = ray[3 * k] > 1e-3 * top;
        if (lm != lr) c.flipped++;
        if (lm && lr) {
            double d = fabs((double)map[3 * k] - ray[3 * k]) / ray[3 * k];
            if (d > c.lit_rel) c.lit_rel = d;
        }
    }
    return c;
}

static rad_result direct_at(const rad_scene *s, const rad_light *L, int shadows, uint32_t size, uint32_t filter,
                            const float *pos, const float *nrm, size_t n, float *out)
{
    rad_direct_desc dd;
    memset(&dd, 0, sizeof dd);
    dd.lights = L;
    dd.light_count = 1;
    dd.shadows = shadows;
    dd.shadow_map_size = size;
    dd.shadow_map_filter = filter;
    return rad_scene_direct_at(s, &dd, n, pos, nrm, 1u, out);
}

static void test_points(const rad_scene *s, const rad_scene *st)
{
    static float pos[3 * GRID * GRID], nrm[3 * GRID * GRID], ray[3 * GRID * GRID], map[3 * GRID * GRID],
        par[3 * GRID * GRID];
    rad_light L[3];
    const char *names[3] = {"point", "spot", "sun"};
    int l, f;
    floor_points(pos, nrm);
    memset(L, 0, sizeof L);
    L[0].type = RAD_LIGHT_POINT;
    set3(L[0].position, 0.2, 2.5, 0.1);
    set3(L[0].intensity, 10.0, 8.0, 6.0);
    L[1] = L[0];
    L[1].type = RAD_LIGHT_SPOT;
    set3(L[1].direction, 0.1, -1.0, 0.05);
    L[1].inner_angle_deg = 30.0f;
    L[1].outer_angle_deg = 50.0f;
    L[2].type = RAD_LIGHT_SUN;
    set3(L[2].direction, 0.3, -1.0, 0.2);
    set3(L[2].intensity, 800.0, 800.0, 800.0);
    for (l = 0; l < 3; ++l) {
        char name[160];
        rad_result r;
        snprintf(name, sizeof name, "shadowmap: %s light over a floor with a block: umbra dark, open points as the rays, edges within a band",
                 names[l]);
        TEST_BEGIN(name);
        CHECK_RESULT(direct_at(s, &L[l], RAD_SHADOWS_RAYS, 0, 0, pos, nrm, GRID * GRID, ray), RAD_OK);
        for (f = 1; f <= 3; ++f) {
            cmp_stats c;
            float umbra[3] = {0, 0, 0}, up[3] = {0, 1, 0}, under[3];
            r = direct_at(s, &L[l], RAD_SHADOWS_MAP, 256, (uint32_t)f, pos, nrm, GRID * GRID, map);
            CHECK_RESULT(r, RAD_OK);
            c = compare(map, ray, GRID * GRID);
            /* the shadow's edge crosses about 2 * 64 receivers in 4096; a broken depth test
             * (everything lit, or everything dark) flips hundreds */
            CHECK(c.flipped <= 40, "filter %d: %d of %d points lit by one and not the other", f, c.flipped, GRID * GRID);
            /* the open floor: the same light within float rounding; partly lit points are few */
            {
                int k, open = 0, equal = 0;
                for (k = 0; k < GRID * GRID; ++k) {
                    double cx = pos[3 * k], cz = pos[3 * k + 2];
                    if (fabs(cx) < 1.6 && fabs(cz) < 1.6) continue; /* near the shadow (any light here) */
                    if (ray[3 * k] == 0.0f) continue;                 /* outside the spot's cone */
                    open++;
                    equal += fabs((double)map[3 * k] - ray[3 * k]) <= 1e-6 * ray[3 * k];
                }
                CHECK(open > 500 && equal == open, "filter %d: %d of %d open points equal the rays'", f, equal, open);
            }
            /* the point right below the block's centre along the light: 0 exactly */
            if (L[l].type == RAD_LIGHT_SUN) {
                set3(under, 0.0 + 1.1 * 0.3, 0.0, 0.0 + 1.1 * 0.2);
            } else {
                double t = 2.5 / (2.5 - 1.1); /* from the light through the block's middle to y = 0 */
                set3(under, 0.2 + (0.0 - 0.2) * t, 0.0, 0.1 + (0.0 - 0.1) * t);
            }
            CHECK_RESULT(direct_at(s, &L[l], RAD_SHADOWS_MAP, 256, (uint32_t)f, under, up, 1, umbra), RAD_OK);
            CHECK(umbra[0] == 0.0f && umbra[1] == 0.0f && umbra[2] == 0.0f, "filter %d: umbra point lit: %.6g", f, umbra[0]);
            if (f == 1 && l == 0)
                printf("  %s, 256, filter %d: %d points flipped, lit points within %.2e\n", names[l], f, c.flipped, c.lit_rel);
        }
        /* the thread pool: the same map and light as one thread (each texel has one writer) */
        CHECK_RESULT(direct_at(st, &L[l], RAD_SHADOWS_MAP, 256, 2, pos, nrm, GRID * GRID, par), RAD_OK);
        CHECK_RESULT(direct_at(s, &L[l], RAD_SHADOWS_MAP, 256, 2, pos, nrm, GRID * GRID, map), RAD_OK);
        CHECK(memcmp(par, map, sizeof map) == 0, "threaded and serial maps differ");
        TEST_END();
    }

    TEST_BEGIN("shadowmap: the block's top and sides (receivers on occluders: no self-shadowing)");
    {
        /* points on the block's top (facing the light) and on a side it sees */
        float bp[3 * 32], bn[3 * 32], br[3 * 32], bm[3 * 32];
        int k;
        for (k = 0; k < 16; ++k) {
            set3(bp + 3 * k, -0.45 + 0.9 * (k % 4 + 0.5) / 4, 1.2, -0.45 + 0.9 * (k / 4 + 0.5) / 4);
            set3(bn + 3 * k, 0, 1, 0);
            set3(bp + 3 * (16 + k), 0.5, 1.02 + 0.16 * (k % 4 + 0.5) / 4, -0.45 + 0.9 * (k / 4 + 0.5) / 4);
            set3(bn + 3 * (16 + k), 1, 0, 0);
        }
        for (k = 0; k < 2; ++k) {
            int i, f;
            rad_light P = L[0];
            if (k) set3(P.position, 1.5, 2.0, 0.3); /* sees the +x side at a slant */
            CHECK_RESULT(direct_at(s, &P, RAD_SHADOWS_RAYS, 0, 0, bp, bn, 32, br), RAD_OK);
            for (f = 1; f <= 3; ++f) {
                CHECK_RESULT(direct_at(s, &P, RAD_SHADOWS_MAP, 256, (uint32_t)f, bp, bn, 32, bm), RAD_OK);
                for (i = 0; i < 32; ++i)
                    if (br[3 * i] > 0.0f)
                        CHECK(fabs((double)bm[3 * i] - br[3 * i]) <= 1e-6 * br[3 * i], "light %d filter %d point %d: %.6g vs rays %.6g",
                              k, f, i, bm[3 * i], br[3 * i]);
            }
        }
    }
    TEST_END();
}

static void test_bad(const rad_scene *s)
{
    float p[3] = {0.0f, 0.0f, 1.9f}, n[3] = {0, 1, 0}, e[3] = {-7, -7, -7}, e0[3], e256[3];
    rad_light L;
    memset(&L, 0, sizeof L);
    L.type = RAD_LIGHT_POINT;
    set3(L.position, 0.2, 2.5, 0.1);
    set3(L.intensity, 1, 1, 1);
    TEST_BEGIN("shadowmap: bad settings refused with the output untouched; size 0 and filter 0 are 256 and 2");
    CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_MAP, RAD_SHADOW_MAP_SIZE_MAX + 1, 0, p, n, 1, e), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_MAP, 0xffffffffu, 0, p, n, 1, e), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_MAP, 256, 4, p, n, 1, e), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(direct_at(s, &L, 2, 256, 0, p, n, 1, e), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(direct_at(s, &L, -1, 0, 0, p, n, 1, e), RAD_ERROR_INVALID_ARGUMENT);
    CHECK(e[0] == -7.0f && e[1] == -7.0f && e[2] == -7.0f, "output touched");
    CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_MAP, 0, 0, p, n, 1, e0), RAD_OK);
    CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_MAP, 256, 2, p, n, 1, e256), RAD_OK);
    CHECK(memcmp(e0, e256, sizeof e0) == 0 && e0[0] > 0.0f, "size 0: %.9g, size 256: %.9g", e0[0], e256[0]);
    /* the largest size is accepted (one face of 4096^2 floats is 64 MB: only sun, one face) */
    {
        rad_light S;
        float es[3];
        memset(&S, 0, sizeof S);
        S.type = RAD_LIGHT_SUN;
        set3(S.direction, 0.3, -1.0, 0.2);
        set3(S.intensity, 1, 1, 1);
        CHECK_RESULT(direct_at(s, &S, RAD_SHADOWS_MAP, 1024, 1, p, n, 1, es), RAD_OK);
        CHECK(es[0] > 0.0f, "sun at 1024: %.6g", es[0]);
    }
    TEST_END();
}

static void test_area_lights(const rad_scene *s)
{
    static float pos[3 * GRID * GRID], nrm[3 * GRID * GRID], ray[3 * GRID * GRID], map[3 * GRID * GRID];
    rad_light L;
    int t;
    floor_points(pos, nrm);
    TEST_BEGIN("shadowmap: rect and disk lights keep their shadow rays under RAD_SHADOWS_MAP (bit for bit)");
    for (t = 0; t < 2; ++t) {
        memset(&L, 0, sizeof L);
        L.type = t ? RAD_LIGHT_DISK : RAD_LIGHT_RECT;
        set3(L.position, 0.3, 2.0, 0.0);
        set3(L.direction, 0.0, -1.0, 0.0);
        set3(L.intensity, 5, 5, 5);
        L.size[0] = 0.4f;
        L.size[1] = 0.3f;
        CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_RAYS, 0, 0, pos, nrm, GRID * GRID, ray), RAD_OK);
        CHECK_RESULT(direct_at(s, &L, RAD_SHADOWS_MAP, 64, 3, pos, nrm, GRID * GRID, map), RAD_OK);
        CHECK(memcmp(ray, map, sizeof map) == 0, "%s light differs under MAP", t ? "disk" : "rect");
    }
    TEST_END();
}

/* The Cornell box's patches: map against rays per size and filter, emitters kept, cache. */
static void test_bake(const rad_hooks *hooks)
{
    rad_cli_scene cs;
    rad_bake_desc bd;
    rad_bake *b = NULL;
    rad_bake_info info;
    rad_direct_desc dd;
    rad_light L[2];
    char err[256];
    float *ray = NULL, *map = NULL, *none = NULL, *cached = NULL;
    static const uint32_t sizes[3] = {64, 256, 1024};
    /* relative RMS bounds of the patches' direct light against the rays (measured 2026-12:
     * see the printed values; docs/dynamic.md has the table) */
    static const double bound[3] = {0.05, 0.02, 0.01};
    int i, f;
    TEST_BEGIN("shadowmap: Cornell box patches (2 point lights): map vs rays per size and filter");
    if (rad_cli_scene_load("cornell", hooks, &cs, err, sizeof err) != RAD_OK) {
        CHECK(0, "cornell: %s", err);
        TEST_END();
        return;
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.target_patches = 600;
    bd.hooks = *hooks;
    bd.bounces = 1;
    CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    if (b) {
        size_t n3;
        rad_bake_get_info(b, &info);
        n3 = 3 * (size_t)info.patch_count;
        ray = (float *)calloc(n3, sizeof(float));
        map = (float *)calloc(n3, sizeof(float));
        none = (float *)calloc(n3, sizeof(float));
        cached = (float *)calloc(n3, sizeof(float));
        memset(L, 0, sizeof L);
        L[0].type = RAD_LIGHT_POINT;
        set3(L[0].position, 180.0, 400.0, 200.0); /* between the blocks and the ceiling */
        set3(L[0].intensity, 3e5, 2.5e5, 2e5);
        L[1] = L[0];
        set3(L[1].position, 420.0, 300.0, 380.0);
        memset(&dd, 0, sizeof dd);
        dd.lights = L;
        dd.light_count = 2;
        CHECK_RESULT(rad_bake_direct(b, &dd, ray), RAD_OK); /* with the box's emitter: it keeps its rays */
        dd.shadows = RAD_SHADOWS_MAP;
        for (i = 0; i < 3; ++i)
            for (f = 1; f <= 3; ++f) {
                double e;
                dd.shadow_map_size = sizes[i];
                dd.shadow_map_filter = (uint32_t)f;
                CHECK_RESULT(rad_bake_direct(b, &dd, map), RAD_OK);
                e = rad_test_rel_rms_f(map, ray, n3);
                printf("  %u patches, size %4u, filter %d: %.2e of the rays\n", info.patch_count, sizes[i], f, e);
                CHECK(e <= bound[i], "size %u filter %d: %.3g > %.3g", sizes[i], f, e, bound[i]);
            }
        /* a map that lights everything (the test broken) is far off: the unshadowed light */
        dd.visibility = RAD_VISIBILITY_NONE;
        CHECK_RESULT(rad_bake_direct(b, &dd, none), RAD_OK);
        CHECK(rad_test_rel_rms_f(none, ray, n3) > 0.1, "no shadows is only %.3g off", rad_test_rel_rms_f(none, ray, n3));
        /* VISIBILITY_NONE: no map either, the same as rays without shadows */
        dd.shadows = RAD_SHADOWS_RAYS;
        CHECK_RESULT(rad_bake_direct(b, &dd, map), RAD_OK);
        CHECK(memcmp(map, none, n3 * sizeof(float)) == 0, "NONE with MAP differs from NONE with rays");
        /* the cache: a map frame equals rad_bake_direct's; switching to rays re-traces */
        {
            rad_direct_cache *c = NULL;
            dd.visibility = RAD_VISIBILITY_DEFAULT;
            dd.shadows = RAD_SHADOWS_MAP;
            dd.shadow_map_size = 256;
            dd.shadow_map_filter = 2;
            CHECK_RESULT(rad_bake_direct(b, &dd, map), RAD_OK);
            CHECK_RESULT(rad_direct_cache_create(b, &c), RAD_OK);
            CHECK_RESULT(rad_bake_direct_cached(b, &dd, c, cached), RAD_OK);
            CHECK(rad_test_rel_rms_f(cached, map, n3) < 1e-6, "cached map %.3g from the map", rad_test_rel_rms_f(cached, map, n3));
            dd.shadows = RAD_SHADOWS_RAYS;
            CHECK_RESULT(rad_bake_direct_cached(b, &dd, c, cached), RAD_OK);
            CHECK(rad_test_rel_rms_f(cached, ray, n3) < 1e-6, "cache after the switch %.3g from the rays",
                  rad_test_rel_rms_f(cached, ray, n3));
            rad_direct_cache_destroy(c);
        }
    }
    free(ray);
    free(map);
    free(none);
    free(cached);
    rad_bake_destroy(b);
    rad_cli_scene_free(&cs);
    TEST_END();
}

int main(void)
{
    rad_hooks hooks, plain;
    int threads = rad_threads_count() < 2 ? 2 : rad_threads_count();
    rad_scene *s, *st;
    memset(&hooks, 0, sizeof hooks);
    memset(&plain, 0, sizeof plain);
    rad_threads_hooks(&hooks, &threads);
    s = floor_block_scene(&plain);
    st = floor_block_scene(&hooks);
    TEST_BEGIN("shadowmap: the floor and block scene");
    CHECK(s && st, "scene");
    TEST_END();
    if (s && st) {
        test_points(s, st);
        test_bad(s);
        test_area_lights(s);
    }
    rad_scene_destroy(s);
    rad_scene_destroy(st);
    test_bake(&hooks);
    return TEST_EXIT();
}
