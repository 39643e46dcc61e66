/* test_duplicates.c - coincident coplanar triangles at scene load (rad/duplicates.c) on a small
 * synthetic scene with known twins: exact duplicates in another material, a decal inside a
 * larger triangle, a twin slightly above, and the near misses that must stay (an opposite-facing
 * twin, coplanar neighbours, a triangle out of the plane, one larger than what it lies on).
 * Checks the counts and areas, which material wins (default and by priority), the kept-to-caller
 * mapping, the tolerance, the .radb round trip, and the physics: a sun on the lower of two
 * twins 0.01 apart is shadowed while both are kept, and lit once one is dropped. */
#include "helpers.h"
#include "rad.h"
#include "test.h"

#include <stdio.h>

enum { M_FLOOR = 0, M_CARPET = 1, M_DECAL = 2, M_OTHER = 3, M_COUNT = 4 };

typedef struct dup_case {
    rad_test_geo g;
    uint32_t floor_first;   /* the two floor triangles */
    uint32_t carpet_first;  /* their exact twins (carpet) */
    uint32_t decal;         /* small, inside floor triangle 0, 1e-5 above */
    uint32_t lifted;        /* a 0.2-sized triangle 0.05 above: not a twin */
    uint32_t below;         /* the floor's opposite-facing twin: kept */
    uint32_t neighbour;     /* coplanar, next to the floor: kept */
} dup_case;

static void dup_build(dup_case *c)
{
    static const double o[3] = {0, 0, 0}, u[3] = {1, 0, 0}, v[3] = {0, 0, -1};
    static const double uo[3] = {0, 0, -1}, vo[3] = {1, 0, 0};
    static const double n0[3] = {1, 0, 0}, nu[3] = {1, 0, 0}, nv[3] = {0, 0, -1};
    /* decal: inside triangle (o, o+u, o+u+v) of the floor, facing +y like it */
    static const double d0[3] = {0.6, 1e-5, -0.1}, d1[3] = {0.9, 1e-5, -0.1}, d2[3] = {0.9, 1e-5, -0.3};
    static const double l0[3] = {0.6, 0.05, -0.1}, l1[3] = {0.9, 0.05, -0.1}, l2[3] = {0.9, 0.05, -0.3};
    memset(c, 0, sizeof *c);
    c->floor_first = c->g.nt;
    rad_test_geo_para(&c->g, o, u, v, M_FLOOR);          /* normal u x v = +y */
    c->carpet_first = c->g.nt;
    rad_test_geo_para(&c->g, o, u, v, M_CARPET);         /* exact twins, later, other material */
    c->decal = c->g.nt;
    rad_test_geo_tri(&c->g, d0, d1, d2, M_DECAL);
    c->lifted = c->g.nt;
    rad_test_geo_tri(&c->g, l0, l1, l2, M_OTHER);
    c->below = c->g.nt;
    rad_test_geo_para(&c->g, o, uo, vo, M_OTHER);        /* the same square facing -y */
    c->neighbour = c->g.nt;
    rad_test_geo_para(&c->g, n0, nu, nv, M_OTHER);       /* x in [1, 2]: shares an edge */
}

static rad_scene *dup_scene(const dup_case *c, float distance, const int32_t *priority, rad_result *res)
{
    rad_material mats[M_COUNT];
    rad_scene_desc d;
    rad_scene *s = NULL;
    int m;
    memset(mats, 0, sizeof mats);
    for (m = 0; m < M_COUNT; ++m) mats[m].albedo[0] = mats[m].albedo[1] = mats[m].albedo[2] = 0.2f + 0.1f * (float)m;
    memset(&d, 0, sizeof d);
    d.positions = c->g.pos;
    d.vertex_count = c->g.nv;
    d.indices = c->g.idx;
    d.triangle_count = c->g.nt;
    d.triangle_materials = c->g.mat;
    d.materials = mats;
    d.material_count = M_COUNT;
    d.duplicate_distance = distance;
    d.material_priority = priority;
    *res = rad_scene_create(&d, &s);
    return s;
}

/* Is caller triangle `src` among the kept ones? */
static int dup_kept(const rad_scene *s, uint32_t src)
{
    rad_scene_info si;
    uint32_t t, k;
    rad_scene_get_info(s, &si);
    for (t = 0; t < (uint32_t)si.triangle_count; ++t)
        if (rad_scene_get_triangle_source(s, t, &k) == RAD_OK && k == src) return 1;
    return 0;
}

static void test_counts_and_winner(const dup_case *c)
{
    rad_scene *s;
    rad_scene_info si;
    rad_result r;
    int32_t prio[M_COUNT] = {0, 5, 0, 0};
    uint32_t t, src = 0;
    TEST_BEGIN("duplicates_default");
    s = dup_scene(c, 0.0f, NULL, &r);
    CHECK_RESULT(r, RAD_OK);
    if (s) {
        rad_scene_get_info(s, &si);
        /* dropped: the two carpet twins (equal area, later) and the decal (inside the floor) */
        CHECK(si.duplicate_triangles == 3, "%lu duplicates", (unsigned long)si.duplicate_triangles);
        CHECK(si.triangle_count == c->g.nt - 3u, "%lu kept of %u", (unsigned long)si.triangle_count, c->g.nt);
        CHECK_REL(si.duplicate_area, 1.0 + 0.5 * 0.3 * 0.2, 1e-5);
        CHECK(dup_kept(s, c->floor_first) && dup_kept(s, c->floor_first + 1), "the earlier floor stays");
        CHECK(!dup_kept(s, c->carpet_first) && !dup_kept(s, c->carpet_first + 1), "the carpet twins go");
        CHECK(!dup_kept(s, c->decal), "the decal inside the floor goes");
        CHECK(dup_kept(s, c->lifted), "a triangle 0.05 above is no twin");
        CHECK(dup_kept(s, c->below) && dup_kept(s, c->below + 1), "the opposite-facing twin stays");
        CHECK(dup_kept(s, c->neighbour) && dup_kept(s, c->neighbour + 1), "a coplanar neighbour stays");
        /* the mapping is monotone and skips exactly the dropped ones */
        for (t = 0; t < (uint32_t)si.triangle_count; ++t) {
            uint32_t k;
            CHECK_RESULT(rad_scene_get_triangle_source(s, t, &k), RAD_OK);
            CHECK(t == 0 || k > src, "source %u after %u", k, src);
            src = k;
        }
        CHECK_RESULT(rad_scene_get_triangle_source(s, (uint32_t)si.triangle_count, &src), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad_scene_get_triangle_source(s, 0, NULL), RAD_ERROR_INVALID_ARGUMENT);
    }
    rad_scene_destroy(s);
    TEST_END();

    TEST_BEGIN("duplicates_priority");
    s = dup_scene(c, 0.0f, prio, &r);
    CHECK_RESULT(r, RAD_OK);
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == 3, "%lu duplicates", (unsigned long)si.duplicate_triangles);
        CHECK(dup_kept(s, c->carpet_first) && dup_kept(s, c->carpet_first + 1), "the carpet wins by priority");
        CHECK(!dup_kept(s, c->floor_first) && !dup_kept(s, c->floor_first + 1), "the floor twins go");
        for (t = 0; t < (uint32_t)si.triangle_count; ++t) {
            uint32_t m, k;
            rad_scene_get_triangle_source(s, t, &k);
            rad_scene_get_triangle_material(s, t, &m);
            if (k == c->carpet_first) CHECK(m == M_CARPET, "material %u", m);
        }
    }
    rad_scene_destroy(s);
    /* a decal of higher priority than the floor it lies on: both stay (no cutting) */
    prio[M_CARPET] = 0;
    prio[M_DECAL] = 9;
    s = dup_scene(c, 0.0f, prio, &r);
    CHECK_RESULT(r, RAD_OK);
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == 2, "%lu duplicates", (unsigned long)si.duplicate_triangles);
        CHECK(dup_kept(s, c->decal) && dup_kept(s, c->floor_first), "decal and floor both stay");
    }
    rad_scene_destroy(s);
    TEST_END();

    TEST_BEGIN("duplicates_tolerance");
    s = dup_scene(c, -1.0f, NULL, &r); /* keep all */
    CHECK_RESULT(r, RAD_OK);
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == 0 && si.triangle_count == c->g.nt, "%lu dropped", (unsigned long)si.duplicate_triangles);
        CHECK(si.duplicate_area == 0.0, "area %g", si.duplicate_area);
    }
    rad_scene_destroy(s);
    s = dup_scene(c, 1e-6f, NULL, &r); /* the decal 1e-5 above is now too far */
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == 2 && dup_kept(s, c->decal), "%lu dropped", (unsigned long)si.duplicate_triangles);
    }
    rad_scene_destroy(s);
    s = dup_scene(c, 0.1f, NULL, &r); /* now the lifted triangle 0.05 above is a twin too */
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == 4 && !dup_kept(s, c->lifted), "%lu dropped", (unsigned long)si.duplicate_triangles);
    }
    rad_scene_destroy(s);
    TEST_END();
}

/* A sun straight down on a point of the lower twin: shadowed by the upper twin 0.01 above
 * (farther than the shadow rays' own epsilon) while both stay; lit (E = the sun's
 * irradiance) once the duplicate is dropped with a tolerance that covers the gap. */
static void test_shadow(void)
{
    static const double o[3] = {0, 0, 0}, u[3] = {1, 0, 0}, v[3] = {0, 0, -1}, o2[3] = {0, 1e-2, 0};
    rad_test_geo g;
    rad_material m[2];
    rad_scene_desc d;
    rad_scene *s;
    rad_light sun;
    rad_direct_desc dd;
    float p[3] = {0.3f, 0.0f, -0.6f}, n[3] = {0, 1, 0};
    int keep;
    memset(&g, 0, sizeof g);
    memset(m, 0, sizeof m);
    m[0].albedo[0] = m[0].albedo[1] = m[0].albedo[2] = 0.5f;
    m[1] = m[0];
    rad_test_geo_para(&g, o, u, v, 0);
    rad_test_geo_para(&g, o2, u, v, 1);
    memset(&sun, 0, sizeof sun);
    sun.type = RAD_LIGHT_SUN;
    sun.direction[1] = -1.0f;
    sun.intensity[0] = sun.intensity[1] = sun.intensity[2] = 2.0f;
    memset(&dd, 0, sizeof dd);
    dd.lights = &sun;
    dd.light_count = 1;
    TEST_BEGIN("duplicates_shadow");
    for (keep = 0; keep < 2; ++keep) {
        float e[3] = {-1, -1, -1};
        rad_scene_info si;
        memset(&d, 0, sizeof d);
        d.positions = g.pos;
        d.vertex_count = g.nv;
        d.indices = g.idx;
        d.triangle_count = g.nt;
        d.triangle_materials = g.mat;
        d.materials = m;
        d.material_count = 2;
        d.duplicate_distance = keep ? -1.0f : 2e-2f;
        s = NULL;
        CHECK_RESULT(rad_scene_create(&d, &s), RAD_OK);
        if (!s) continue;
        rad_scene_get_info(s, &si);
        CHECK(si.duplicate_triangles == (keep ? 0u : 2u), "keep %d: %lu", keep, (unsigned long)si.duplicate_triangles);
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 1, p, n, 1, e), RAD_OK);
        if (keep) CHECK(e[0] < 1e-6f, "twins kept: the lower is shadowed, E = %g", e[0]);
        else CHECK_NEAR(e[0], 2.0, 1e-5);
        rad_scene_destroy(s);
    }
    TEST_END();
    rad_test_geo_free(&g);
}

/* The bake keeps the count through save and load (INFO words 27, 28). */
static void test_radb(const dup_case *c)
{
    rad_scene *s;
    rad_bake *b = NULL, *b2 = NULL;
    rad_bake_desc bd;
    rad_result r;
    size_t size = 0;
    void *mem;
    TEST_BEGIN("duplicates_radb");
    s = dup_scene(c, 0.0f, NULL, &r);
    CHECK_RESULT(r, RAD_OK);
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.target_patches = 16;
    if (s) CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    if (b && rad_bake_save_memory(b, NULL, 0, &size) == RAD_OK && (mem = malloc(size)) != NULL) {
        rad_scene_info si;
        rad_scene_get_info(rad_bake_scene(b), &si);
        CHECK(si.duplicate_triangles == 3, "bake's scene: %lu", (unsigned long)si.duplicate_triangles);
        CHECK_RESULT(rad_bake_save_memory(b, mem, size, &size), RAD_OK);
        CHECK_RESULT(rad_bake_load_memory(mem, size, NULL, &b2), RAD_OK);
        if (b2) {
            rad_scene_get_info(rad_bake_scene(b2), &si);
            CHECK(si.duplicate_triangles == 3, "loaded: %lu", (unsigned long)si.duplicate_triangles);
            CHECK_REL(si.duplicate_area, 1.03, 1e-5);
            CHECK(si.triangle_count == c->g.nt - 3u, "%lu kept", (unsigned long)si.triangle_count);
        }
        free(mem);
    } else {
        CHECK(0, "no bake");
    }
    rad_bake_destroy(b2);
    rad_bake_destroy(b);
    rad_scene_destroy(s);
    TEST_END();
}

int main(void)
{
    dup_case c;
    dup_build(&c);
    test_counts_and_winner(&c);
    test_shadow();
    test_radb(&c);
    rad_test_geo_free(&c.g);
    return TEST_EXIT();
}
