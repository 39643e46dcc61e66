/* test_patchmap.c - rad_patch_map: patches <-> caller triangles with areas. A room (a box seen
 * from inside, tessellated) with a block in it, an exact duplicate of one floor triangle and a
 * degenerate triangle among the caller's: every patch's triangle areas add up to its area,
 * every triangle's patch areas to the triangle's area (no culling), both directions hold the
 * same pairs, the dropped triangles feed nothing, a loaded bake (clipped again) gives the same
 * map, and bad indices are refused. */
#include "helpers.h"
#include "rad.h"
#include "test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double tri_area(const float *p, const uint32_t *idx)
{
    const float *a = p + 3 * idx[0], *b = p + 3 * idx[1], *c = p + 3 * idx[2];
    double u[3], v[3], x, y, z;
    int k;
    for (k = 0; k < 3; ++k) {
        u[k] = (double)b[k] - a[k];
        v[k] = (double)c[k] - a[k];
    }
    x = u[1] * v[2] - u[2] * v[1];
    y = u[2] * v[0] - u[0] * v[2];
    z = u[0] * v[1] - u[1] * v[0];
    return 0.5 * sqrt(x * x + y * y + z * z);
}

/* Same pairs both ways, patch areas match the bake's patches, triangle areas their own
 * (when surface is not culled). Returns the number of failed checks. */
static int check_map(const rad_patch_map *m, const rad_bake *b, const rad_test_geo *g, uint32_t dup,
                     uint32_t degen, int no_cull)
{
    rad_patch_map_info mi;
    rad_patch *pt = NULL;
    size_t np = 0, k, pairs = 0;
    uint32_t i, t;
    double worst_p = 0.0, worst_t = 0.0;
    int bad = 0, missing = 0;
    if (rad_patch_map_get_info(m, &mi) != RAD_OK) return 1;
    rad_bake_get_patches(b, NULL, 0, &np);
    pt = (rad_patch *)calloc(np ? np : 1, sizeof *pt);
    if (!pt || rad_bake_get_patches(b, pt, np, &np) != RAD_OK) {
        free(pt);
        return 1;
    }
    if (mi.patch_count != np || mi.triangle_count != g->nt) bad++;
    for (i = 0; i < mi.patch_count; ++i) {
        const rad_patch_map_entry *e;
        size_t c;
        double s = 0.0;
        if (rad_patch_map_patch(m, i, &e, &c) != RAD_OK) return bad + 1;
        if (c == 0) missing++;
        for (k = 0; k < c; ++k) {
            const rad_patch_map_entry *f;
            size_t fc, q;
            int found = 0;
            s += e[k].area;
            if (k && e[k].index <= e[k - 1].index) bad++; /* ascending, merged */
            if (e[k].index == dup || e[k].index == degen || e[k].index >= g->nt) bad++;
            if (rad_patch_map_triangle(m, e[k].index, &f, &fc) != RAD_OK) return bad + 1;
            for (q = 0; q < fc; ++q)
                if (f[q].index == i && f[q].area == e[k].area) found = 1;
            if (!found) bad++;
        }
        pairs += c;
        if (fabs(s - pt[i].area) > worst_p * pt[i].area) worst_p = fabs(s - pt[i].area) / pt[i].area;
    }
    for (t = 0; t < g->nt; ++t) {
        const rad_patch_map_entry *f;
        size_t fc;
        double s = 0.0, a = tri_area(g->pos, g->idx + 3 * t);
        if (rad_patch_map_triangle(m, t, &f, &fc) != RAD_OK) return bad + 1;
        for (k = 0; k < fc; ++k) s += f[k].area;
        if (t == dup || t == degen) {
            if (fc != 0) bad++;
            continue;
        }
        if (no_cull && a > 0.0 && fabs(s - a) / a > worst_t) worst_t = fabs(s - a) / a;
    }
    printf("  %u patches, %u triangles, %zu pairs (%zu bytes); worst area sum: patches %.2e, triangles %.2e%s\n",
           mi.patch_count, mi.triangle_count, mi.pair_count, mi.bytes, worst_p, worst_t,
           mi.reclipped ? " (clipped again)" : "");
    CHECK(worst_p < 1e-4, "a patch's triangle areas are %.3g off its area", worst_p);
    CHECK(!no_cull || worst_t < 1e-4, "a triangle's patch areas are %.3g off its area", worst_t);
    CHECK(missing == 0, "%d patches without a triangle", missing);
    CHECK(pairs == mi.pair_count, "pairs %zu, info %zu", pairs, mi.pair_count);
    free(pt);
    return bad;
}

/* A loaded bake's map (clipped again: culled 1, without culling 2) against the fresh one. */
static void compare_loaded(const rad_patch_map *m, const rad_patch_map *ml, const rad_scene *s, int reclipped)
{
    rad_patch_map_info a, c;
    uint32_t i;
    int diff = 0;
    double worst = 0.0;
    rad_patch_map_get_info(m, &a);
    rad_patch_map_get_info(ml, &c);
    CHECK(c.reclipped == reclipped && a.reclipped == 0, "reclipped %d / %d", c.reclipped, a.reclipped);
    CHECK(c.pair_count == a.pair_count && c.patch_count == a.patch_count, "pairs %zu vs %zu", c.pair_count, a.pair_count);
    for (i = 0; i < a.patch_count && c.patch_count == a.patch_count; ++i) {
        const rad_patch_map_entry *x, *y;
        size_t nx, ny, k;
        rad_patch_map_patch(m, i, &x, &nx);
        rad_patch_map_patch(ml, i, &y, &ny);
        if (nx != ny) {
            diff++;
            continue;
        }
        for (k = 0; k < nx; ++k) {
            uint32_t src = 0;
            /* the loaded scene holds the kept triangles only: compare through their sources */
            rad_scene_get_triangle_source(s, y[k].index, &src);
            if (src != x[k].index) diff++;
            if (fabs(x[k].area - y[k].area) > worst * x[k].area) worst = fabs(x[k].area - y[k].area) / x[k].area;
        }
    }
    printf("  loaded: %zu pairs, %d differ, worst area %.2e\n", c.pair_count, diff, worst);
    CHECK(diff == 0 && worst < 1e-5, "%d pairs differ, worst area %.3g", diff, worst);
}

static rad_bake *reload(const rad_bake *b)
{
    size_t size = 0;
    unsigned char *buf;
    rad_bake *l = NULL;
    rad_bake_save_memory(b, NULL, 0, &size);
    buf = (unsigned char *)malloc(size);
    if (buf && rad_bake_save_memory(b, buf, size, &size) == RAD_OK) CHECK_RESULT(rad_bake_load_memory(buf, size, NULL, &l), RAD_OK);
    free(buf);
    return l;
}

int main(void)
{
    static const double lo[3] = {0, 0, 0}, hi[3] = {4, 3, 5}, blo[3] = {1, 0, 1.5}, bhi[3] = {2.2, 1.3, 2.5};
    static const double o[3] = {0, 0, 0}, u[3] = {4, 0, 0}, v[3] = {0, 0, 5};
    rad_material mats[2];
    rad_test_geo g;
    rad_scene *s = NULL;
    rad_scene_info si;
    rad_bake_desc bd;
    rad_bake *b = NULL, *bc = NULL, *l = NULL;
    rad_patch_map *m = NULL, *mc = NULL, *ml = NULL;
    uint32_t dup, degen, floor0;
    int bad;

    memset(&g, 0, sizeof g);
    memset(mats, 0, sizeof mats);
    mats[0].albedo[0] = mats[0].albedo[1] = mats[0].albedo[2] = 0.6f;
    mats[1].albedo[0] = mats[1].albedo[1] = mats[1].albedo[2] = 0.3f;
    mats[1].emission[0] = mats[1].emission[1] = mats[1].emission[2] = 1.0f;
    /* the floor as a 5 x 6 grid (triangles smaller and larger than a voxel), then the rest */
    floor0 = g.nt;
    rad_test_geo_grid(&g, o, v, u, 5, 6, 0);
    rad_test_geo_box_faces(&g, lo, hi, 1, RAD_TEST_BOX_ALL & ~(1u << 2), 0); /* all but the floor */
    rad_test_geo_box(&g, blo, bhi, 0, 1);
    /* an exact duplicate of floor triangle 3, and a degenerate triangle */
    dup = g.nt;
    rad_test_geo_tri(&g, (const double[3]){g.pos[9 * (floor0 + 3)], g.pos[9 * (floor0 + 3) + 1], g.pos[9 * (floor0 + 3) + 2]},
                     (const double[3]){g.pos[9 * (floor0 + 3) + 3], g.pos[9 * (floor0 + 3) + 4], g.pos[9 * (floor0 + 3) + 5]},
                     (const double[3]){g.pos[9 * (floor0 + 3) + 6], g.pos[9 * (floor0 + 3) + 7], g.pos[9 * (floor0 + 3) + 8]}, 0);
    degen = g.nt;
    rad_test_geo_tri(&g, (const double[3]){1, 1, 1}, (const double[3]){2, 2, 2}, (const double[3]){3, 3, 3}, 0);
    {
        /* the last walls' triangles after the dropped ones keep their caller indices */
        static const double wlo[3] = {0.5, 0.5, 4.0}, wu[3] = {1, 0, 0}, wv[3] = {0, 1, 0};
        rad_test_geo_para(&g, wlo, wu, wv, 0);
    }

    TEST_BEGIN("patchmap: fresh bake without culling: areas add up both ways, dropped triangles feed nothing");
    s = rad_test_geo_scene(&g, mats, 2, NULL, NULL);
    CHECK(s != NULL, "scene");
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == 1 && si.degenerate_triangles == 1, "dup %zu, degenerate %zu",
              si.duplicate_triangles, si.degenerate_triangles);
        memset(&bd, 0, sizeof bd);
        bd.scene = s;
        bd.target_patches = 400;
        bd.no_cull = 1;
        CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    }
    if (b) {
        CHECK_RESULT(rad_patch_map_create(b, &m), RAD_OK);
        if (m) {
            bad = check_map(m, b, &g, dup, degen, 1);
            CHECK(bad == 0, "%d inconsistent entries", bad);
        }
    }
    TEST_END();

    TEST_BEGIN("patchmap: loaded bakes, clipped again on their grid (culled as the bake, or not), give the same map");
    if (b && m) l = reload(b);
    if (l) {
        CHECK_RESULT(rad_patch_map_create(l, &ml), RAD_OK);
        if (ml) compare_loaded(m, ml, s, 2);
    }
    TEST_END();

    TEST_BEGIN("patchmap: with culling the map follows the kept surface; bad input refused");
    if (s) {
        bd.no_cull = 0;
        CHECK_RESULT(rad_bake_create(&bd, &bc), RAD_OK);
    }
    if (bc) {
        const rad_patch_map_entry *e = NULL;
        size_t c = 1;
        rad_bake_info bi;
        rad_bake_get_info(bc, &bi);
        CHECK_RESULT(rad_patch_map_create(bc, &mc), RAD_OK);
        if (mc) {
            printf("  culling: %u patches dropped, %u trimmed\n", bi.culled_patches, bi.culled_partial);
            CHECK(bi.culled_patches + bi.culled_partial > 0, "the block on the floor hides surface: culling must act");
            bad = check_map(mc, bc, &g, dup, degen, 0);
            CHECK(bad == 0, "%d inconsistent entries", bad);
            CHECK_RESULT(rad_patch_map_patch(mc, bi.patch_count, &e, &c), RAD_ERROR_BAD_INDEX);
            CHECK(e == NULL && c == 0, "outputs cleared");
            CHECK_RESULT(rad_patch_map_triangle(mc, g.nt, &e, &c), RAD_ERROR_BAD_INDEX);
            CHECK_RESULT(rad_patch_map_triangle(mc, 0, NULL, &c), RAD_ERROR_INVALID_ARGUMENT);
            {
                /* the culled bake loaded: culling again gives its patches back, and its map */
                rad_bake *lc = reload(bc);
                rad_patch_map *mlc = NULL;
                if (lc) CHECK_RESULT(rad_patch_map_create(lc, &mlc), RAD_OK);
                if (mlc) compare_loaded(mc, mlc, s, 1);
                rad_patch_map_destroy(mlc);
                rad_bake_destroy(lc);
            }
        }
    }
    {
        rad_patch_map *x = (rad_patch_map *)&g; /* must be cleared */
        CHECK_RESULT(rad_patch_map_create(NULL, &x), RAD_ERROR_INVALID_ARGUMENT);
        CHECK(x == NULL, "*out cleared on failure");
    }
    CHECK_RESULT(rad_patch_map_get_info(NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    rad_patch_map_destroy(NULL);
    TEST_END();

    rad_patch_map_destroy(m);
    rad_patch_map_destroy(mc);
    rad_patch_map_destroy(ml);
    rad_bake_destroy(b);
    rad_bake_destroy(bc);
    rad_bake_destroy(l);
    rad_scene_destroy(s);
    rad_test_geo_free(&g);
    return TEST_EXIT();
}
