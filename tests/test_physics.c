/* test_physics.c - analytic checks of the whole pipeline: configuration factors on the
 * original triangles, and the white furnace through voxelize -> F -> S -> direct. */
#include "helpers.h"
#include "rad.h"
#include "test.h"
#include "threads.h"

static rad_hooks g_hooks;
static int g_threads;

/* Adds q with its vertex order fixed so that the normal faces the point c. */
static void quad_facing(rad_test_geo *g, const float q[12], const float c[3], uint32_t mat)
{
    float toward[3];
    int k;
    for (k = 0; k < 3; ++k) toward[k] = c[k] - q[k];
    rad_test_geo_quad(g, q, toward, mat);
}

static rad_scene *make_scene(const rad_test_geo *g, const rad_material *mats, uint32_t nm)
{
    return rad_test_geo_scene(g, mats, nm, &g_hooks, NULL);
}

static void test_configuration_factors(void)
{
    /* Square A: z = 0, facing +z. B parallel: z = 1 facing -z. C perpendicular: x = 0 plane,
     * sharing A's edge x = 0, facing +x. D: a blocker between A and B (z = 0.5, half of it). */
    const float A[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const float B[12] = {0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1};
    const float C[12] = {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1};
    rad_test_geo g;
    uint32_t k;
    rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    uint8_t ma[8] = {1, 1, 0, 0, 0, 0, 0, 0}, mb[8] = {0, 0, 1, 1, 0, 0, 0, 0}, mc[8] = {0, 0, 0, 0, 1, 1, 0, 0};
    rad_view_factor_desc vd;
    rad_scene *s;
    double F = 0, Fr = 0;
    memset(&g, 0, sizeof g);
    rad_test_geo_quad(&g, A, NULL, 0);
    rad_test_geo_quad(&g, B, NULL, 0);
    rad_test_geo_quad(&g, C, NULL, 0);
    s = make_scene(&g, &m, 1);

    TEST_BEGIN("viewfactor: parallel unit squares 1 apart, F = 0.19982 (within 1%)");
    memset(&vd, 0, sizeof vd);
    vd.from_mask = ma;
    vd.to_mask = mb;
    CHECK_RESULT(rad_scene_view_factor(s, &vd, &F), RAD_OK);
    printf("  F = %.6f (analytic 0.199825), rel err %.2e\n", F, fabs(F - 0.199825) / 0.199825);
    CHECK_REL(F, 0.199825, 0.01);
    CHECK_REL(F, 0.199825, 0.002); /* we do better than the required 1% */
    vd.from_mask = mb;
    vd.to_mask = ma;
    CHECK_RESULT(rad_scene_view_factor(s, &vd, &Fr), RAD_OK);
    CHECK_REL(Fr, F, 1e-3); /* reciprocity with equal areas */
    TEST_END();

    TEST_BEGIN("viewfactor: perpendicular unit squares sharing an edge, F = 0.20004 (within 1%)");
    vd.from_mask = ma;
    vd.to_mask = mc;
    CHECK_RESULT(rad_scene_view_factor(s, &vd, &F), RAD_OK);
    printf("  F = %.6f (analytic 0.200044), rel err %.2e\n", F, fabs(F - 0.200044) / 0.200044);
    CHECK_REL(F, 0.200044, 0.01);
    CHECK_REL(F, 0.200044, 0.002);
    vd.from_mask = mc;
    vd.to_mask = ma;
    CHECK_RESULT(rad_scene_view_factor(s, &vd, &Fr), RAD_OK);
    CHECK_REL(Fr, F, 2e-3);
    TEST_END();
    rad_scene_destroy(s);

    TEST_BEGIN("viewfactor: an opaque plate between the squares blocks the exchange");
    {
        /* A plate covering the whole gap region at z = 0.5 (both sides) blocks everything. */
        const float P[12] = {-1, -1, 0.5f, 2, -1, 0.5f, 2, 2, 0.5f, -1, 2, 0.5f};
        uint8_t ma2[8] = {1, 1, 0, 0, 0, 0, 0, 0}, mb2[8] = {0, 0, 1, 1, 0, 0, 0, 0};
        g.nv = g.nt = 0;
        rad_test_geo_quad(&g, A, NULL, 0);
        rad_test_geo_quad(&g, B, NULL, 0);
        rad_test_geo_quad(&g, P, NULL, 0);
        s = make_scene(&g, &m, 1);
        vd.from_mask = ma2;
        vd.to_mask = mb2;
        CHECK_RESULT(rad_scene_view_factor(s, &vd, &F), RAD_OK);
        CHECK(F == 0.0, "blocked F = %g", F);
        vd.visibility = RAD_VISIBILITY_NONE;
        CHECK_RESULT(rad_scene_view_factor(s, &vd, &F), RAD_OK);
        CHECK_REL(F, 0.199825, 0.002);
        vd.visibility = RAD_VISIBILITY_DEFAULT;
        rad_scene_destroy(s);
    }
    TEST_END();

    TEST_BEGIN("viewfactor: scale invariance (mm and km give the same F)");
    {
        double Fs[2];
        int sc;
        for (sc = 0; sc < 2; ++sc) {
            float q[3][12];
            float f = sc == 0 ? 1e-3f : 1e3f;
            for (k = 0; k < 12; ++k) {
                q[0][k] = A[k] * f;
                q[1][k] = B[k] * f;
            }
            g.nv = g.nt = 0;
            rad_test_geo_quad(&g, q[0], NULL, 0);
            rad_test_geo_quad(&g, q[1], NULL, 0);
            s = make_scene(&g, &m, 1);
            vd.from_mask = ma;
            vd.to_mask = mb;
            CHECK_RESULT(rad_scene_view_factor(s, &vd, &Fs[sc]), RAD_OK);
            rad_scene_destroy(s);
        }
        CHECK_REL(Fs[0], Fs[1], 1e-5);
        CHECK_REL(Fs[0], 0.199825, 0.002);
    }
    TEST_END();
    rad_test_geo_free(&g);
}

/* Closed unit cube, normals inward, every surface with albedo rho and radiance Le. */
static void furnace(double rho, double tol)
{
    const float faces[6][12] = {
        {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1}, /* floor y=0, facing +y */
        {0, 1, 0, 0, 1, 1, 1, 1, 1, 1, 1, 0}, /* ceiling y=1, facing -y */
        {0, 0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0}, /* x=0 facing +x */
        {1, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1}, /* x=1 facing -x */
        {0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0, 0}, /* z=0 facing +z */
        {0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1}, /* z=1 facing -z */
    };
    rad_test_geo g;
    uint32_t f, i;
    rad_material m;
    rad_scene *s;
    rad_bake_desc bd;
    rad_bake *b = NULL;
    rad_bake_info info;
    rad_direct_desc dd;
    float *direct, *indirect;
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix mx;
    char name[128];
    const float centre[3] = {0.5f, 0.5f, 0.5f};
    double Le = 2.0, expect = rho / (1.0 - rho), worst = 0, worst_direct = 0, mean = 0;
    snprintf(name, sizeof name, "furnace: closed box, albedo %.2f: indirect/direct = rho/(1-rho) within %.2g%%", rho, tol * 100);
    TEST_BEGIN(name);
    memset(&g, 0, sizeof g);
    for (f = 0; f < 6; ++f) quad_facing(&g, faces[f], centre, 0);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = (float)rho;
    m.emission[0] = m.emission[1] = m.emission[2] = (float)Le;
    s = make_scene(&g, &m, 1);
    rad_test_geo_free(&g);
    CHECK(s != NULL, "scene");
    if (!s) { TEST_END(); return; }
    {
        rad_scene_info si;
        rad_scene_get_info(s, &si);
        CHECK_NEAR(si.total_area, 6.0, 1e-5);
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.voxel_size = 0.125f; /* 8 x 8 patches per face */
    bd.hooks = g_hooks;
    CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    if (b) {
        rad_bake_get_info(b, &info);
        printf("  %u patches, max row sum %.6f, spectral radius %.6f\n", info.patch_count, info.max_row_sum, info.spectral_radius);
        direct = calloc((size_t)info.patch_count * 3, sizeof(float));
        indirect = calloc((size_t)info.patch_count * 3, sizeof(float));
        memset(&dd, 0, sizeof dd);
        dd.emitter_samples = 4;
        CHECK_RESULT(rad_bake_direct(b, &dd, direct), RAD_OK);
        memset(&dv, 0, sizeof dv);
        dv.backend = RAD_BACKEND_CPU;
        rad_device_create(&dv, &dev);
        rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &mx);
        rad_device_upload_matrix(dev, &mx);
        CHECK_RESULT(rad_device_relight(dev, direct, 3 * (size_t)info.patch_count, indirect, 3 * (size_t)info.patch_count), RAD_OK);
        for (i = 0; i < 3 * info.patch_count; ++i) {
            /* direct = pi Le exactly: every point's hemisphere sees the emitting box. */
            double ed = fabs(direct[i] - 3.14159265358979 * Le) / (3.14159265358979 * Le);
            double r = indirect[i] / direct[i], e = fabs(r - expect) / expect;
            if (ed > worst_direct) worst_direct = ed;
            if (e > worst) worst = e;
            mean += r;
        }
        mean /= 3 * info.patch_count;
        printf("  direct vs pi*Le: worst rel err %.2e; indirect/direct mean %.6f, expected %.6f, worst rel err %.2e\n",
               worst_direct, mean, expect, worst);
        CHECK(worst_direct < 1e-3, "direct worst %.3g", worst_direct);
        CHECK(worst < tol, "furnace worst rel err %.3g", worst);
        rad_device_destroy(dev);
        free(direct);
        free(indirect);
        rad_bake_destroy(b);
    }
    rad_scene_destroy(s);
    TEST_END();
}

static void test_not_convergent(void)
{
    /* A closed box with albedo just below 1 in a finite series is fine; the exact sum of a
     * lossless box is refused (F rows sum to 1, rho -> 1 makes I - F^c singular). */
    TEST_BEGIN("transfer: albedo 0.9999 closed box bakes; the series stays finite");
    {
        const float faces[6][12] = {
            {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1}, {0, 1, 0, 0, 1, 1, 1, 1, 1, 1, 1, 0},
            {0, 0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0}, {1, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1},
            {0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0, 0}, {0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1},
        };
        rad_test_geo g;
        uint32_t f;
        rad_material m = {{0.9999f, 0.9999f, 0.9999f}, {0, 0, 0}};
        rad_scene *s;
        rad_bake_desc bd;
        rad_bake *b = NULL;
        const float centre[3] = {0.5f, 0.5f, 0.5f};
        memset(&g, 0, sizeof g);
        for (f = 0; f < 6; ++f) quad_facing(&g, faces[f], centre, 0);
        s = make_scene(&g, &m, 1);
        rad_test_geo_free(&g);
        memset(&bd, 0, sizeof bd);
        bd.scene = s;
        bd.voxel_size = 0.25f;
        bd.bounces = 4;
        bd.hooks = g_hooks;
        CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
        rad_bake_destroy(b);
        b = NULL;
        rad_scene_destroy(s);
    }
    TEST_END();
}

static void test_point_and_spot(void)
{
    /* A 10 x 10 floor facing +y; a light at height 2 above (1, 0, 1). */
    const float floor_q[12] = {-5, 0, -5, -5, 0, 5, 5, 0, 5, 5, 0, -5};
    float pts[3 * 4], nrm[3 * 4], E[3 * 4];
    rad_test_geo g;
    uint32_t k;
    rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    rad_scene *s;
    rad_light L;
    rad_direct_desc dd;
    const float xs[4] = {1.0f, 3.0f, -2.0f, 1.0f}, zs[4] = {1.0f, 1.0f, 4.0f, 1.9326153f}; /* last: 25 deg */
    TEST_BEGIN("direct: point light irradiance I cos / r^2; spot cone; shadows; bad lights");
    memset(&g, 0, sizeof g);
    rad_test_geo_quad(&g, floor_q, NULL, 0);
    s = make_scene(&g, &m, 1);
    for (k = 0; k < 4; ++k) {
        pts[3 * k] = xs[k];
        pts[3 * k + 1] = 0.0f;
        pts[3 * k + 2] = zs[k];
        nrm[3 * k] = 0.0f;
        nrm[3 * k + 1] = 1.0f;
        nrm[3 * k + 2] = 0.0f;
    }
    memset(&L, 0, sizeof L);
    L.type = RAD_LIGHT_POINT;
    L.position[0] = 1.0f;
    L.position[1] = 2.0f;
    L.position[2] = 1.0f;
    L.intensity[0] = 10.0f;
    L.intensity[1] = 20.0f;
    L.intensity[2] = 30.0f;
    memset(&dd, 0, sizeof dd);
    dd.lights = &L;
    dd.light_count = 1;
    CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_OK);
    for (k = 0; k < 4; ++k) {
        double dx = L.position[0] - xs[k], dy = 2.0, dz = L.position[2] - zs[k];
        double r2 = dx * dx + dy * dy + dz * dz, cosv = dy / sqrt(r2);
        CHECK_REL(E[3 * k], 10.0 * cosv / r2, 1e-5);
        CHECK_REL(E[3 * k + 2], 30.0 * cosv / r2, 1e-5);
    }
    /* Spot pointing straight down, full inside 20 deg, zero outside 30 deg. */
    L.type = RAD_LIGHT_SPOT;
    L.direction[1] = -1.0f;
    L.inner_angle_deg = 20.0f;
    L.outer_angle_deg = 30.0f;
    CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_OK);
    CHECK_REL(E[0], 10.0 / 4.0, 1e-5); /* straight below: 0 deg */
    CHECK(E[3] == 0.0f, "45 deg off axis must be dark, got %g", E[3]);
    {
        /* 25 deg: between the cones, smoothstep falloff t^2 (3 - 2t) */
        double r2 = 4.0 + 0.9326153 * 0.9326153, c25 = cos(25.0 * 3.14159265358979 / 180.0);
        double t = (c25 - cos(30.0 * 3.14159265358979 / 180.0)) /
                   (cos(20.0 * 3.14159265358979 / 180.0) - cos(30.0 * 3.14159265358979 / 180.0));
        CHECK_REL(E[9], 10.0 * c25 / r2 * t * t * (3.0 - 2.0 * t), 1e-4);
    }
    rad_scene_destroy(s);
    /* A blocker between the light and the point casts a shadow. */
    {
        const float blk[12] = {0.5f, 1, 0.5f, 1.5f, 1, 0.5f, 1.5f, 1, 1.5f, 0.5f, 1, 1.5f};
        g.nv = g.nt = 0;
        rad_test_geo_quad(&g, floor_q, NULL, 0);
        rad_test_geo_quad(&g, blk, NULL, 0);
        s = make_scene(&g, &m, 1);
        L.type = RAD_LIGHT_POINT;
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_OK);
        CHECK(E[0] == 0.0f, "shadowed point lit: %g", E[0]);
        CHECK(E[3] > 0.0f, "unshadowed point dark");
        dd.visibility = RAD_VISIBILITY_NONE;
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_OK);
        CHECK(E[0] > 0.0f, "no-visibility mode still shadows");
        dd.visibility = RAD_VISIBILITY_DEFAULT;
        L.intensity[1] = -1.0f;
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_ERROR_BAD_LIGHT);
        L.intensity[1] = NAN;
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_ERROR_BAD_LIGHT);
        L.intensity[1] = 1.0f;
        L.type = RAD_LIGHT_SPOT;
        L.direction[1] = 0.0f;
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 4, pts, nrm, 0, E), RAD_ERROR_BAD_LIGHT);
        rad_scene_destroy(s);
    }
    rad_test_geo_free(&g);
    TEST_END();
}

/* An emitter that straddles the receiver's tangent plane lights it only from its front part:
 * the full rectangle (half below the horizon) must give exactly what its upper half alone
 * gives (exact form factor of the clipped polygon; samples behind the plane do not count as
 * blocked). A floor the receiver lies on makes the back half really invisible. Regression:
 * the Cornell tall block's front face got 13.5 % too little light (found by rad reference). */
static void test_emitter_across_horizon(void)
{
    /* receiver: the top face (z = 0) of a closed box below it; rays to the back half of the
     * emitter run through the box and are blocked */
    const float cube_c[3] = {0, 0, -0.5f};
    float box[6][12];
    const float full[12] = {-0.5f, 1, -1, 0.5f, 1, -1, 0.5f, 1, 1, -0.5f, 1, 1};
    const float upper[12] = {-0.5f, 1, 0, 0.5f, 1, 0, 0.5f, 1, 1, -0.5f, 1, 1};
    const float origin[3] = {0, 0, 0};
    rad_material mats[2] = {{{0.5f, 0.5f, 0.5f}, {0, 0, 0}}, {{0, 0, 0}, {3, 2, 1}}};
    float E[2][3 * 3];
    float pts[9] = {0, 0, 0, 0.2f, 0.1f, 0, -0.3f, 0.4f, 0}, nrm[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    int v, k, f;
    for (f = 0; f < 6; ++f) { /* the faces of [-0.5,0.5]^2 x [-1,0] */
        int axis = f / 2, c;
        float side = f % 2 ? 0.5f : -0.5f;
        for (c = 0; c < 4; ++c) {
            float uv[2] = {c == 1 || c == 2 ? 0.5f : -0.5f, c >= 2 ? 0.5f : -0.5f}, p[3];
            p[axis] = side;
            p[(axis + 1) % 3] = uv[0];
            p[(axis + 2) % 3] = uv[1];
            box[f][3 * c] = p[0];
            box[f][3 * c + 1] = p[1];
            box[f][3 * c + 2] = p[2] * (axis == 2 ? 1.0f : 1.0f) - 0.5f; /* shift z by -0.5 */
        }
    }
    TEST_BEGIN("direct: emitter across the receiver's horizon counts only its front part");
    for (v = 0; v < 2; ++v) {
        float away[3];
        rad_test_geo g;
        rad_scene *s;
        rad_direct_desc dd;
        memset(&g, 0, sizeof g);
        for (f = 0; f < 6; ++f) {
            /* outward: face the point mirrored through the face, away from the centre */
            for (k = 0; k < 3; ++k) away[k] = 2.0f * box[f][k] - cube_c[k] + (box[f][6 + k] - box[f][k]) * 0.5f;
            quad_facing(&g, box[f], away, 0);
        }
        quad_facing(&g, v ? upper : full, origin, 1);
        s = make_scene(&g, mats, 2);
        rad_test_geo_free(&g);
        CHECK(s != NULL, "scene");
        if (!s) break;
        memset(&dd, 0, sizeof dd);
        dd.emitter_samples = 64;
        CHECK_RESULT(rad_scene_direct_at(s, &dd, 3, pts, nrm, 0, E[v]), RAD_OK);
        rad_scene_destroy(s);
    }
    for (k = 0; k < 9; ++k) CHECK_REL(E[0][k], E[1][k], 1e-5);
    CHECK(E[1][0] > 0.1f, "lit: %g", E[1][0]);
    TEST_END();
}

int main(void)
{
    memset(&g_hooks, 0, sizeof g_hooks);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    test_configuration_factors();
    furnace(0.5, 0.005);
    furnace(0.9, 0.005);
    test_not_convergent();
    test_point_and_spot();
    test_emitter_across_horizon();
    return TEST_EXIT();
}
