/* test_reference.c - the path-traced reference (tools/lib/reference.c) against analytic answers,
 * and the image comparison (tools/lib/compare.c) on images with known errors.
 *
 * Statistical checks use the renderer's own per-pixel variance: an image (or block) mean must
 * lie within Z standard errors of the exact value. The variance from stratified samples
 * overestimates the true one, so the bound is conservative; each check also asserts the
 * standard error is small, so a bound cannot pass by being wide. */
#include "cli.h" /* rad_cli_compare */
#include "compare.h"
#include "helpers.h"
#include "image.h"
#include "rad.h"
#include "reference.h"
#include "render.h"
#include "test.h"
#include "threads.h"
#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <unistd.h>

#define PI 3.14159265358979323846
#define Z 5.0

static rad_camera camera(float ex, float ey, float ez, float tx, float ty, float tz, float ux, float uy,
                         float uz, float fov)
{
    rad_camera c;
    c.eye[0] = ex; c.eye[1] = ey; c.eye[2] = ez;
    c.target[0] = tx; c.target[1] = ty; c.target[2] = tz;
    c.up[0] = ux; c.up[1] = uy; c.up[2] = uz;
    c.fov_deg = fov;
    return c;
}

static void desc_init(rad_reference_desc *d, const rad_scene *s, const rad_direct_desc *dd, int mode,
                      rad_camera cam, int w, int h, uint32_t spp, uint64_t seed)
{
    memset(d, 0, sizeof *d);
    d->scene = s;
    d->direct = dd;
    d->mode = mode;
    d->camera = cam;
    d->width = w;
    d->height = h;
    d->spp = spp;
    d->seed = seed;
}

/* Mean and standard error of channel c over the block [x0,x1) x [y0,y1). */
static void block_stats(const float *rgb, const float *var, int w, int x0, int y0, int x1, int y1, int c,
                        double *mean, double *se)
{
    double s = 0.0, v = 0.0;
    int x, y, n = (x1 - x0) * (y1 - y0);
    for (y = y0; y < y1; ++y)
        for (x = x0; x < x1; ++x) {
            s += rgb[3 * (y * w + x) + c];
            v += var[3 * (y * w + x) + c];
        }
    *mean = s / n;
    *se = sqrt(v) / n;
}

/* ------------------------------------------------------------ white furnace */
/* A closed room with a floating block inside, every surface of albedo a emitting Le: the
 * radiance is Le / (1 - a) everywhere; light reflected once or less: Le (1 + a); twice or
 * more: Le a^2 / (1 - a). Three albedos at once, one per channel. */
static void test_furnace(void)
{
    static const float alb[3] = {0.5f, 0.8f, 0.3f}, le[3] = {1.0f, 0.5f, 2.0f};
    static const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, blo[3] = {0.35f, 0.2f, 0.55f},
                       bhi[3] = {0.65f, 0.5f, 0.85f};
    enum { W = 32, H = 32, SPP = 64, B = 8 };
    static float rgb[3 * W * H], var[3 * W * H];
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    rad_reference_desc d;
    rad_reference_stats st;
    int mode, c, bx, by;
    double worst_z = 0.0, worst_se = 0.0;
    TEST_BEGIN("reference: white furnace, albedo 0.5/0.8/0.3: full, direct-only, indirect-only exact within 5 SE");
    memset(&g, 0, sizeof g);
    rad_test_geo_box(&g, lo, hi, 1, 0);
    rad_test_geo_box(&g, blo, bhi, 0, 0);
    memcpy(m.albedo, alb, sizeof alb);
    memcpy(m.emission, le, sizeof le);
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    CHECK(s != NULL, "scene");
    if (!s) { TEST_END(); return; }
    for (mode = 0; mode < 3; ++mode) {
        desc_init(&d, s, NULL, mode, camera(0.5f, 0.5f, 0.08f, 0.5f, 0.45f, 1.0f, 0, 1, 0, 90.0f), W, H, SPP,
                  11u + (unsigned)mode);
        CHECK_RESULT(rad_reference_render(&d, rgb, var, &st), RAD_OK);
        for (c = 0; c < 3; ++c) {
            double a = alb[c], exact = mode == RAD_REFERENCE_FULL ? le[c] / (1.0 - a)
                                     : mode == RAD_REFERENCE_DIRECT ? le[c] * (1.0 + a)
                                                                    : le[c] * a * a / (1.0 - a);
            double mean, se;
            block_stats(rgb, var, W, 0, 0, W, H, c, &mean, &se);
            CHECK(fabs(mean - exact) <= Z * se, "mode %d channel %d: image mean %.6f, exact %.6f, SE %.2g (%.1f SE)",
                  mode, c, mean, exact, se, fabs(mean - exact) / se);
            CHECK(se < 0.01 * exact, "mode %d channel %d: SE %.3g is not small against %.3g", mode, c, se, exact);
            for (by = 0; by < H; by += B)
                for (bx = 0; bx < W; bx += B) {
                    double z;
                    block_stats(rgb, var, W, bx, by, bx + B, by + B, c, &mean, &se);
                    z = fabs(mean - exact) / se;
                    if (z > worst_z) worst_z = z;
                    if (se / exact > worst_se) worst_se = se / exact;
                    CHECK(z <= Z, "mode %d channel %d block (%d,%d): %.6f vs %.6f, %.1f SE", mode, c, bx, by, mean,
                          exact, z);
                }
        }
        if (mode == RAD_REFERENCE_FULL) {
            /* Open paths would not keep a = 0.8 alive this long: 1 / (1 - 0.8) = 5 bounces. */
            CHECK(st.mean_vertices > 4.0 && st.mean_vertices < 12.0, "mean vertices %.2f", st.mean_vertices);
            CHECK(st.noise_rel > 0.0 && st.noise_rel < 0.1, "noise %.3g", st.noise_rel);
        }
    }
    printf("  worst 8x8 block %.2f SE, largest block SE %.2g%% of the value\n", worst_z, 100.0 * worst_se);
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ point light in a closed cube */
/* Solid angle of the rectangle [x0,x1] x [y0,y1] in a plane at distance h from the point. */
static double rect_solid_angle(double x0, double x1, double y0, double y1, double h)
{
#define F_(x, y) atan((x) * (y) / (h * sqrt((x) * (x) + (y) * (y) + h * h)))
    return F_(x1, y1) - F_(x0, y1) - F_(x1, y0) + F_(x0, y0);
#undef F_
}

/* Unit cube, albedo a, point light I at the centre, six 90-degree cameras at the centre: each
 * sees one wall face-on, so a pixel covers a square of the wall and its exact direct value is
 * a/pi I Omega(pixel) / area(pixel). Energy: sum over walls of mean L * area is 4 a I / (1 - a)
 * for all bounces (flux 4 pi I, all of it absorbed in the end), 4 a I for the direct part. */
static void test_point_light_cube(void)
{
    static const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    enum { W = 16, SPP = 16 };
    static float rgb[3 * W * W], var[3 * W * W];
    static const float dirs[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    const double a = 0.5;
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    rad_light L;
    rad_direct_desc dd;
    rad_reference_desc d;
    int f, x, y, c, mode;
    double worst = 0.0, flux[2][3] = {{0, 0, 0}, {0, 0, 0}}, fvar[2][3] = {{0, 0, 0}, {0, 0, 0}};
    TEST_BEGIN("reference: point light in a closed cube: direct E = I cos/r^2 per pixel, energy 4aI/(1-a)");
    memset(&g, 0, sizeof g);
    rad_test_geo_box(&g, lo, hi, 1, 0);
    memset(&m, 0, sizeof m);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = (float)a;
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    CHECK(s != NULL, "scene");
    if (!s) { TEST_END(); return; }
    memset(&L, 0, sizeof L);
    L.type = RAD_LIGHT_POINT;
    L.position[0] = L.position[1] = L.position[2] = 0.5f;
    L.intensity[0] = 1.0f; L.intensity[1] = 2.0f; L.intensity[2] = 3.0f;
    memset(&dd, 0, sizeof dd);
    dd.lights = &L;
    dd.light_count = 1;
    for (mode = 0; mode < 2; ++mode)
        for (f = 0; f < 6; ++f) {
            const float *v = dirs[f];
            float up[3] = {0, 1, 0};
            if (v[1] != 0.0f) { up[1] = 0.0f; up[2] = 1.0f; }
            desc_init(&d, s, &dd, mode, camera(0.5f, 0.5f, 0.5f, 0.5f + v[0], 0.5f + v[1], 0.5f + v[2], up[0], up[1], up[2], 90.0f),
                      W, W, mode ? SPP : 4 * SPP, 100u + (unsigned)f);
            CHECK_RESULT(rad_reference_render(&d, rgb, var, NULL), RAD_OK);
            for (y = 0; y < W; ++y)
                for (x = 0; x < W; ++x) {
                    /* the wall is 0.5 away; the pixel spans 1/W of it in each direction */
                    double x0 = -0.5 + (double)x / W, x1 = x0 + 1.0 / W, y0 = 0.5 - (double)(y + 1) / W, y1 = y0 + 1.0 / W;
                    double om = rect_solid_angle(x0, x1, y0, y1, 0.5), area = 1.0 / (W * W);
                    for (c = 0; c < 3; ++c) {
                        double got = rgb[3 * (y * W + x) + c], sd = sqrt(var[3 * (y * W + x) + c]);
                        flux[mode][c] += got * area;
                        fvar[mode][c] += var[3 * (y * W + x) + c] * area * area;
                        if (mode == RAD_REFERENCE_DIRECT) {
                            double exact = a / PI * L.intensity[c] * om / area;
                            double err = fabs(got - exact) / (sd + 1e-6 * exact);
                            if (err > worst) worst = err;
                            CHECK(err <= 6.0, "face %d pixel (%d,%d) ch %d: %.7g vs %.7g (sd %.2g)", f, x, y, c, got, exact, sd);
                        }
                    }
                }
        }
    for (c = 0; c < 3; ++c) {
        double full = 4.0 * a * L.intensity[c] / (1.0 - a), direct = 4.0 * a * L.intensity[c];
        double sf = sqrt(fvar[0][c]), sdd = sqrt(fvar[1][c]);
        CHECK(fabs(flux[0][c] - full) <= Z * sf && sf < 0.01 * full, "all bounces ch %d: sum L A = %.6f, exact %.6f, SE %.2g",
              c, flux[0][c], full, sf);
        CHECK(fabs(flux[1][c] - direct) <= Z * sdd + 1e-5 * direct, "direct ch %d: sum L A = %.7f, exact %.7f, SE %.2g", c,
              flux[1][c], direct, sdd);
    }
    printf("  direct pixels: worst %.2f SD; energy sum L A: %.5f (all bounces, exact 4, SE %.2g), %.6f (direct, exact 2, SE %.2g)\n",
           worst, flux[0][0], sqrt(fvar[0][0]), flux[1][0], sqrt(fvar[1][0]));
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ reciprocity */
/* Perpendicular rectangles sharing an edge of length 1 (Howell's catalogue C-14): the form
 * factor from the one of width w to the one of height h. */
static double ff_perpendicular(double w, double h)
{
    double W = w, H = h, W2 = W * W, H2 = H * H, S = W2 + H2;
    double t = W * atan(1.0 / W) + H * atan(1.0 / H) - sqrt(S) * atan(1.0 / sqrt(S));
    double l = log((1.0 + W2) * (1.0 + H2) / (1.0 + S)) + W2 * log(W2 * (1.0 + S) / ((1.0 + W2) * S)) +
               H2 * log(H2 * (1.0 + S) / ((1.0 + H2) * S));
    return (t + 0.25 * l) / (PI * W);
}

/* Floor A (1 x 1) and wall B (1 wide, 2 high) meet at a common edge. A emits, B reflects:
 * mean L_B = a Le F_BA; and the other way round mean L_A = a Le F_AB. A_A F_AB = A_B F_BA. */
static void test_reciprocity(void)
{
    enum { SPP = 64 };
    static float rgb[3 * 32 * 32], var[3 * 32 * 32];
    static const float fa[12] = {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1}, fb[12] = {0, 0, 0, 1, 0, 0, 1, 2, 0, 0, 2, 0};
    static const float up_y[3] = {0, 1, 0}, up_z[3] = {0, 0, 1};
    const double a = 0.5, Fab = ff_perpendicular(1.0, 2.0), Fba = ff_perpendicular(2.0, 1.0);
    double la, lb, sa, sb;
    int emit_a;
    TEST_BEGIN("reference: reciprocity A_A F_AB = A_B F_BA and the C-14 form factors, perpendicular rectangles");
    for (emit_a = 0; emit_a < 2; ++emit_a) {
        rad_test_geo g;
        rad_material m[2];
        rad_scene *s;
        rad_reference_desc d;
        memset(&g, 0, sizeof g);
        memset(m, 0, sizeof m);
        rad_test_geo_quad(&g, fa, up_y, 0);
        rad_test_geo_quad(&g, fb, up_z, 1);
        /* material 0 = A, 1 = B: one emits (albedo 0), the other reflects */
        m[emit_a ? 0 : 1].emission[0] = m[emit_a ? 0 : 1].emission[1] = m[emit_a ? 0 : 1].emission[2] = 1.0f;
        m[emit_a ? 1 : 0].albedo[0] = m[emit_a ? 1 : 0].albedo[1] = m[emit_a ? 1 : 0].albedo[2] = (float)a;
        s = rad_test_geo_scene(&g, m, 2, NULL, NULL);
        rad_test_geo_free(&g);
        CHECK(s != NULL, "scene");
        if (!s) break;
        if (emit_a) {
            /* look at B face-on: from z = 2, 1 high, so tan(fov/2) = 1/2, image 1:2 */
            desc_init(&d, s, NULL, RAD_REFERENCE_FULL, camera(0.5f, 1.0f, 2.0f, 0.5f, 1.0f, 0.0f, 0, 1, 0, 53.130102f), 16, 32, SPP, 7);
            CHECK_RESULT(rad_reference_render(&d, rgb, var, NULL), RAD_OK);
            block_stats(rgb, var, 16, 0, 0, 16, 32, 0, &lb, &sb);
        } else {
            desc_init(&d, s, NULL, RAD_REFERENCE_FULL, camera(0.5f, 2.0f, 0.5f, 0.5f, 0.0f, 0.5f, 0, 0, 1, 28.072487f), 32, 32, SPP, 8);
            CHECK_RESULT(rad_reference_render(&d, rgb, var, NULL), RAD_OK);
            block_stats(rgb, var, 32, 0, 0, 32, 32, 0, &la, &sa);
        }
        rad_scene_destroy(s);
    }
    if (!rad_test_current_failed) {
        CHECK(fabs(la - a * Fab) <= Z * sa && sa < 0.01 * la, "mean L_A %.6f vs a F_AB = %.6f (SE %.2g)", la, a * Fab, sa);
        CHECK(fabs(lb - a * Fba) <= Z * sb && sb < 0.01 * lb, "mean L_B %.6f vs a F_BA = %.6f (SE %.2g)", lb, a * Fba, sb);
        /* reciprocity from the two renders alone: 1 * L_A = 2 * L_B */
        CHECK(fabs(la - 2.0 * lb) <= Z * sqrt(sa * sa + 4.0 * sb * sb), "A_A L_A = %.6f, A_B L_B = %.6f", la, 2.0 * lb);
        printf("  F_AB %.6f (exact %.6f), F_BA %.6f (exact %.6f)\n", la / a, Fab, lb / a, Fba);
    }
    TEST_END();
}

/* ------------------------------------------------------------ conventions vs rad_render */
/* Direct light only, in a room with a block, a point light, a spot light and an emitter: the
 * reference and rad_render (no patch indirect) estimate the same pixel averages. rad_render's
 * emitter term is exact unoccluded irradiance times a 16-sample visible fraction, so they
 * agree to noise plus penumbra error. Also: full = direct + indirect in expectation. */
static void test_matches_render(void)
{
    static const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, blo[3] = {0.3f, 0.0f, 0.4f}, bhi[3] = {0.6f, 0.35f, 0.7f};
    static const float lq[12] = {0.4f, 0.999f, 0.4f, 0.6f, 0.999f, 0.4f, 0.6f, 0.999f, 0.6f, 0.4f, 0.999f, 0.6f};
    static const float down[3] = {0, -1, 0};
    enum { W = 24, H = 24, SPP = 64 };
    static float ref[3 * W * H], var[3 * W * H], ren[3 * W * H], ind[3 * W * H], ivar[3 * W * H], full[3 * W * H],
        fvar[3 * W * H];
    rad_test_geo g;
    rad_material m[3];
    rad_scene *s;
    rad_bake *bake = NULL;
    rad_bake_desc bd;
    rad_light lights[2];
    rad_direct_desc dd;
    rad_reference_desc d;
    rad_render_desc rd;
    rad_compare_result cr;
    rad_camera cam = camera(0.5f, 0.55f, 0.02f, 0.5f, 0.4f, 1.0f, 0, 1, 0, 75.0f);
    int c;
    TEST_BEGIN("reference: direct-only matches rad_render's conventions; full = direct + indirect");
    memset(&g, 0, sizeof g);
    memset(m, 0, sizeof m);
    rad_test_geo_box(&g, lo, hi, 1, 0);
    rad_test_geo_box(&g, blo, bhi, 0, 1);
    rad_test_geo_quad(&g, lq, down, 2);
    m[0].albedo[0] = 0.7f; m[0].albedo[1] = 0.6f; m[0].albedo[2] = 0.5f;
    m[1].albedo[0] = 0.2f; m[1].albedo[1] = 0.8f; m[1].albedo[2] = 0.3f;
    m[2].emission[0] = 4.0f; m[2].emission[1] = 3.0f; m[2].emission[2] = 2.0f;
    s = rad_test_geo_scene(&g, m, 3, NULL, NULL);
    rad_test_geo_free(&g);
    CHECK(s != NULL, "scene");
    if (!s) { TEST_END(); return; }
    memset(lights, 0, sizeof lights);
    lights[0].type = RAD_LIGHT_POINT;
    lights[0].position[0] = 0.8f; lights[0].position[1] = 0.8f; lights[0].position[2] = 0.3f;
    lights[0].intensity[0] = 0.3f; lights[0].intensity[1] = 0.2f; lights[0].intensity[2] = 0.1f;
    lights[1].type = RAD_LIGHT_SPOT;
    lights[1].position[0] = 0.2f; lights[1].position[1] = 0.9f; lights[1].position[2] = 0.8f;
    lights[1].direction[0] = 0.3f; lights[1].direction[1] = -1.0f; lights[1].direction[2] = -0.2f;
    lights[1].inner_angle_deg = 20.0f; lights[1].outer_angle_deg = 35.0f;
    lights[1].intensity[0] = 0.5f; lights[1].intensity[1] = 0.5f; lights[1].intensity[2] = 0.8f;
    memset(&dd, 0, sizeof dd);
    dd.lights = lights;
    dd.light_count = 2;
    dd.emitter_samples = 64;
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.target_patches = 64;
    CHECK_RESULT(rad_bake_create(&bd, &bake), RAD_OK);
    if (!bake) { rad_scene_destroy(s); TEST_END(); return; }
    memset(&rd, 0, sizeof rd);
    rd.bake = bake;
    rd.direct = &dd;
    rd.include_direct = 1;
    rd.camera = cam;
    rd.width = W;
    rd.height = H;
    rd.spp = 16;
    CHECK_RESULT(rad_render(&rd, ren), RAD_OK);
    desc_init(&d, rad_bake_scene(bake), &dd, RAD_REFERENCE_DIRECT, cam, W, H, SPP, 5);
    CHECK_RESULT(rad_reference_render(&d, ref, var, NULL), RAD_OK);
    CHECK_RESULT(rad_compare_images(W, H, ren, ref, var, NULL, &cr, NULL), RAD_OK);
    printf("  rad_render vs reference, direct only: relative RMS %.4f (reference noise %.4f), bias %+.4f\n", cr.rel_rms,
           cr.noise_rel, cr.bias);
    CHECK(cr.rel_rms_denoised < 0.03 && fabs(cr.bias) < 0.01, "relative RMS %.4f (noise %.4f), bias %.4f", cr.rel_rms,
          cr.noise_rel, cr.bias);
    /* full = direct + indirect, each with its own seed */
    d.mode = RAD_REFERENCE_INDIRECT;
    d.seed = 6;
    CHECK_RESULT(rad_reference_render(&d, ind, ivar, NULL), RAD_OK);
    d.mode = RAD_REFERENCE_FULL;
    d.seed = 7;
    CHECK_RESULT(rad_reference_render(&d, full, fvar, NULL), RAD_OK);
    for (c = 0; c < 3; ++c) {
        double mf, sf, md, sd, mi, si;
        block_stats(full, fvar, W, 0, 0, W, H, c, &mf, &sf);
        block_stats(ref, var, W, 0, 0, W, H, c, &md, &sd);
        block_stats(ind, ivar, W, 0, 0, W, H, c, &mi, &si);
        CHECK(fabs(mf - md - mi) <= Z * sqrt(sf * sf + sd * sd + si * si), "ch %d: full %.5f, direct %.5f + indirect %.5f", c,
              mf, md, mi);
        CHECK(mi > 0.05 * mf, "ch %d: indirect %.5f is a real part of %.5f", c, mi, mf);
    }
    rad_bake_destroy(bake);
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ sun, rect and disk lights */
/* Direct light only on an open floor with a block: a sun, a rectangle light and a disk light
 * (soft shadows). The reference samples the area lights uniformly (its own sampling);
 * rad_render's direct light is exact unoccluded irradiance times a stratified visible
 * fraction. They must agree to noise plus penumbra error, as for point lights. */
static void test_new_lights(void)
{
    static const double fo[3] = {-1, 0, 1}, fu[3] = {2, 0, 0}, fv[3] = {0, 0, -2};
    static const double blo[3] = {-0.3f, 0.0f, -0.2f}, bhi[3] = {0.1f, 0.4f, 0.3f};
    enum { W = 24, H = 24, SPP = 256 }; /* uniform area sampling has a heavy tail near the lights */
    static float ref[3 * W * H], var[3 * W * H], ren[3 * W * H];
    rad_test_geo g;
    rad_material m[2];
    rad_scene *s;
    rad_bake *bake = NULL;
    rad_bake_desc bd;
    rad_light lights[3];
    rad_direct_desc dd;
    rad_reference_desc d;
    rad_render_desc rd;
    rad_compare_result cr;
    rad_camera cam = camera(0.2f, 2.2f, 1.4f, 0.0f, 0.0f, 0.0f, 0, 1, 0, 60.0f);
    int set;
    memset(&g, 0, sizeof g);
    memset(m, 0, sizeof m);
    rad_test_geo_para(&g, fo, fu, fv, 0);
    rad_test_geo_box(&g, blo, bhi, 0, 1);
    m[0].albedo[0] = 0.7f; m[0].albedo[1] = 0.6f; m[0].albedo[2] = 0.5f;
    m[1].albedo[0] = 0.2f; m[1].albedo[1] = 0.8f; m[1].albedo[2] = 0.3f;
    s = rad_test_geo_scene(&g, m, 2, NULL, NULL);
    rad_test_geo_free(&g);
    memset(lights, 0, sizeof lights);
    lights[0].type = RAD_LIGHT_SUN;
    lights[0].direction[0] = 0.5f; lights[0].direction[1] = -1.0f; lights[0].direction[2] = -0.3f;
    lights[0].intensity[0] = 1.0f; lights[0].intensity[1] = 0.9f; lights[0].intensity[2] = 0.7f;
    lights[1].type = RAD_LIGHT_RECT;
    lights[1].position[0] = -0.4f; lights[1].position[1] = 0.9f; lights[1].position[2] = 0.4f;
    lights[1].direction[0] = 0.3f; lights[1].direction[1] = -1.0f; lights[1].direction[2] = -0.2f;
    lights[1].tangent[0] = 1.0f;
    lights[1].size[0] = 0.5f; lights[1].size[1] = 0.3f;
    lights[1].intensity[0] = 0.8f; lights[1].intensity[1] = 0.8f; lights[1].intensity[2] = 1.2f;
    lights[2].type = RAD_LIGHT_DISK;
    lights[2].position[0] = 0.5f; lights[2].position[1] = 0.7f; lights[2].position[2] = -0.3f;
    lights[2].direction[0] = -0.4f; lights[2].direction[1] = -1.0f; lights[2].direction[2] = 0.2f;
    lights[2].size[0] = 0.25f;
    lights[2].range = 1.6f;
    lights[2].intensity[0] = 2.0f; lights[2].intensity[1] = 1.0f; lights[2].intensity[2] = 0.5f;
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.target_patches = 64;
    if (s) rad_bake_create(&bd, &bake);
    for (set = 0; set < 4; ++set) {
        static const char *names[4] = {"a sun", "a rectangle light", "a disk light with a range", "all three"};
        char name[160];
        snprintf(name, sizeof name, "reference: %s, direct only, matches rad_render (soft shadows of a block)", names[set]);
        TEST_BEGIN(name);
        CHECK(s && bake, "scene and bake");
        if (!s || !bake) {
            TEST_END();
            continue;
        }
        memset(&dd, 0, sizeof dd);
        dd.lights = set == 3 ? lights : lights + set;
        dd.light_count = set == 3 ? 3 : 1;
        memset(&rd, 0, sizeof rd);
        rd.bake = bake;
        rd.direct = &dd;
        rd.include_direct = 1;
        rd.camera = cam;
        rd.width = W;
        rd.height = H;
        rd.spp = 64; /* the sun's hard shadow edges need it: 16 leaves 2.8 % per pixel */
        CHECK_RESULT(rad_render(&rd, ren), RAD_OK);
        desc_init(&d, rad_bake_scene(bake), &dd, RAD_REFERENCE_DIRECT, cam, W, H, SPP, 11 + (uint64_t)set);
        CHECK_RESULT(rad_reference_render(&d, ref, var, NULL), RAD_OK);
        CHECK_RESULT(rad_compare_images(W, H, ren, ref, var, NULL, &cr, NULL), RAD_OK);
        printf("  rad_render vs reference: relative RMS %.4f (reference noise %.4f, denoised %.4f), bias %+.4f\n",
               cr.rel_rms, cr.noise_rel, cr.rel_rms_denoised, cr.bias);
        CHECK(cr.rel_rms_denoised < 0.03 && fabs(cr.bias) < 0.01, "relative RMS %.4f (noise %.4f), bias %.4f", cr.rel_rms,
              cr.noise_rel, cr.bias);
        TEST_END();
    }
    rad_bake_destroy(bake);
    rad_scene_destroy(s);
}

/* ------------------------------------------------------------ determinism, threads, Embree */
#ifdef RAD_HAVE_EMBREE
static rad_result embree_cb(void *user, size_t count, const float *o, const float *dd, const float *tmax, rad_hit *hits)
{
    return rad_embree_intersect((rad_embree *)user, count, o, dd, tmax, hits);
}
#endif

static void test_determinism(void)
{
    static const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, blo[3] = {0.35f, 0.2f, 0.55f}, bhi[3] = {0.65f, 0.5f, 0.85f};
    enum { W = 16, H = 12, SPP = 9 };
    static float a[3 * W * H], b[3 * W * H], v[3 * W * H];
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    rad_reference_desc d;
    int threads = 3;
    TEST_BEGIN("reference: one image per seed whatever the threads; other seeds differ; Embree agrees");
    memset(&g, 0, sizeof g);
    rad_test_geo_box(&g, lo, hi, 1, 0);
    rad_test_geo_box(&g, blo, bhi, 0, 0);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.6f;
    m.emission[0] = m.emission[1] = m.emission[2] = 1.0f;
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    CHECK(s != NULL, "scene");
    if (!s) { TEST_END(); return; }
    desc_init(&d, s, NULL, RAD_REFERENCE_FULL, camera(0.5f, 0.5f, 0.08f, 0.5f, 0.45f, 1.0f, 0, 1, 0, 90.0f), W, H, SPP, 42);
    CHECK_RESULT(rad_reference_render(&d, a, NULL, NULL), RAD_OK);
    d.parallel_for = rad_threads_parallel_for;
    d.parallel_user = &threads;
    CHECK_RESULT(rad_reference_render(&d, b, v, NULL), RAD_OK);
    CHECK(memcmp(a, b, sizeof a) == 0, "3 threads differ from serial");
    d.seed = 43;
    CHECK_RESULT(rad_reference_render(&d, b, NULL, NULL), RAD_OK);
    CHECK(memcmp(a, b, sizeof a) != 0, "another seed gave the same image");
#ifdef RAD_HAVE_EMBREE
    {
        rad_embree *e = NULL;
        rad_compare_result cr;
        CHECK_RESULT(rad_embree_create(s, &e), RAD_OK);
        d.seed = 42;
        d.intersect = embree_cb;
        d.intersect_user = e;
        CHECK_RESULT(rad_reference_render(&d, b, NULL, NULL), RAD_OK);
        CHECK_RESULT(rad_compare_images(W, H, b, a, NULL, NULL, &cr, NULL), RAD_OK);
        /* same rays; hits may differ in the last bits, which changes a few paths at most */
        CHECK(cr.rel_rms < 0.02, "Embree vs internal BVH: relative RMS %.3g", cr.rel_rms);
        rad_embree_destroy(e);
    }
#endif
    rad_scene_destroy(s);
    TEST_END();
}

static void test_arguments(void)
{
    static const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    float img[3 * 4];
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    rad_reference_desc d;
    rad_light L;
    rad_direct_desc dd;
    TEST_BEGIN("reference: bad arguments are refused");
    memset(&g, 0, sizeof g);
    rad_test_geo_box(&g, lo, hi, 1, 0);
    memset(&m, 0, sizeof m);
    m.albedo[0] = 0.5f;
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    CHECK(s != NULL, "scene");
    if (!s) { TEST_END(); return; }
    desc_init(&d, s, NULL, 0, camera(0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 1.0f, 0, 1, 0, 60.0f), 2, 2, 1, 0);
    CHECK_RESULT(rad_reference_render(&d, img, NULL, NULL), RAD_OK);
    CHECK_RESULT(rad_reference_render(NULL, img, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_reference_render(&d, NULL, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    d.spp = 0;
    CHECK_RESULT(rad_reference_render(&d, img, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    d.spp = 1;
    d.mode = 7;
    CHECK_RESULT(rad_reference_render(&d, img, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    d.mode = 0;
    d.camera.fov_deg = 180.0f;
    CHECK_RESULT(rad_reference_render(&d, img, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    d.camera = camera(0.5f, 0.5f, 0.5f, 0.5f, 1.0f, 0.5f, 0, 1, 0, 60.0f); /* up along the view */
    CHECK_RESULT(rad_reference_render(&d, img, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
    d.camera = camera(0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 1.0f, 0, 1, 0, 60.0f);
    memset(&L, 0, sizeof L);
    L.type = RAD_LIGHT_POINT;
    L.intensity[0] = -1.0f;
    memset(&dd, 0, sizeof dd);
    dd.lights = &L;
    dd.light_count = 1;
    d.direct = &dd;
    CHECK_RESULT(rad_reference_render(&d, img, NULL, NULL), RAD_ERROR_BAD_LIGHT);
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ rad compare */
/* 2x2 images with hand-computed answers. B = (1,2,2) (0,0,0) (2,4,4) (0,3,4), norms 3 0 6 5;
 * A - B = 0, (0,0,1), (2,0,0), (0,0,-2). Every value is exact in RGBE, so the .hdr round
 * trip gives the same numbers. */
static const float cmp_b[12] = {1, 2, 2, 0, 0, 0, 2, 4, 4, 0, 3, 4};
static const float cmp_a[12] = {1, 2, 2, 0, 0, 1, 4, 4, 4, 0, 3, 2};

static void check_compare_numbers(const float *a, const float *b)
{
    rad_compare_result r;
    rad_compare_desc d;
    float diff[4], var[12];
    int i;
    CHECK_RESULT(rad_compare_images(2, 2, a, b, NULL, NULL, &r, diff), RAD_OK);
    CHECK_NEAR(r.rel_rms, sqrt(9.0 / 70.0), 1e-12);
    CHECK_NEAR(r.rel_rms_channel[0], sqrt(4.0 / 5.0), 1e-12);
    CHECK_NEAR(r.rel_rms_channel[1], 0.0, 0.0);
    CHECK_NEAR(r.rel_rms_channel[2], sqrt(5.0 / 36.0), 1e-12);
    CHECK_NEAR(r.eps, 0.01 * 3.5, 1e-12);
    CHECK(r.pixels == 4 && r.pixels_rel == 3, "pixels %zu, with |b| > eps %zu", r.pixels, r.pixels_rel);
    CHECK_NEAR(r.mean_rel, (0.0 + 2.0 / 6.0 + 2.0 / 5.0) / 3.0, 1e-12);
    CHECK_NEAR(r.bias, 1.0 / 22.0, 1e-12);
    CHECK_NEAR(r.max_abs, 2.0, 0.0);
    CHECK_NEAR(r.noise_rel, 0.0, 0.0);
    CHECK_NEAR(r.rel_rms_denoised, r.rel_rms, 0.0);
    CHECK_NEAR(diff[0], 0.0, 0.0);
    CHECK_NEAR(diff[1], 1.0 / 0.035, 1e-4);
    CHECK_NEAR(diff[2], 1.0 / 3.0, 1e-7);
    CHECK_NEAR(diff[3], -0.4, 1e-7);
    memset(&d, 0, sizeof d);
    d.mask_zero = 1;
    CHECK_RESULT(rad_compare_images(2, 2, a, b, NULL, &d, &r, diff), RAD_OK);
    CHECK_NEAR(r.rel_rms, sqrt(8.0 / 70.0), 1e-12);
    CHECK(r.pixels == 3 && r.pixels_rel == 3, "masked: pixels %zu/%zu", r.pixels, r.pixels_rel);
    CHECK_NEAR(r.eps, 0.01 * 14.0 / 3.0, 1e-12);
    CHECK_NEAR(r.bias, 0.0, 1e-15);
    CHECK_NEAR(diff[1], 0.0, 0.0);
    d.mask_zero = 0;
    d.mask_above = 3.5; /* leaves out (2,4,4) and (0,3,4) */
    CHECK_RESULT(rad_compare_images(2, 2, a, b, NULL, &d, &r, NULL), RAD_OK);
    CHECK(r.pixels == 2, "mask above 3.5: %zu pixels", r.pixels);
    CHECK_NEAR(r.rel_rms, 1.0 / 3.0, 1e-12);
    d.mask_above = 0.0;
    d.eps = 4.0;
    for (i = 0; i < 12; ++i) var[i] = 0.1f;
    CHECK_RESULT(rad_compare_images(2, 2, a, b, var, &d, &r, NULL), RAD_OK);
    CHECK(r.pixels_rel == 2, "eps 4: %zu pixels", r.pixels_rel);
    CHECK_NEAR(r.mean_rel, (2.0 / 6.0 + 2.0 / 5.0) / 2.0, 1e-12);
    CHECK_NEAR(r.noise_rel, sqrt(1.2 / 70.0), 1e-7);
    CHECK_NEAR(r.rel_rms_denoised, sqrt(7.8 / 70.0), 1e-7);
    /* identical images */
    CHECK_RESULT(rad_compare_images(2, 2, b, b, NULL, NULL, &r, NULL), RAD_OK);
    CHECK(r.rel_rms == 0.0 && r.mean_rel == 0.0 && r.max_abs == 0.0 && r.bias == 0.0, "self-compare not 0");
}

#ifdef RAD_HAVE_STB
static int exists(const char *p) { return access(p, F_OK) == 0; }
#endif

static void test_compare(void)
{
    rad_compare_result r;
    TEST_BEGIN("compare: relative RMS, mean relative error, bias, mask, eps, variance on known images");
    check_compare_numbers(cmp_a, cmp_b);
    CHECK_RESULT(rad_compare_images(0, 2, cmp_a, cmp_b, NULL, NULL, &r, NULL), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_compare_images(2, 2, NULL, cmp_b, NULL, NULL, &r, NULL), RAD_ERROR_INVALID_ARGUMENT);
    TEST_END();

#ifdef RAD_HAVE_STB
    {
        char dir[] = "/tmp/rad-test-reference-XXXXXX", pa[128], pb[128], pc[128], pd[128], pv[128];
        float *ra = NULL, *rb = NULL, big[3 * 6];
        int w = 0, h = 0, w2 = 0, h2 = 0;
        TEST_BEGIN("compare: the same numbers through .hdr files; rad compare exit codes and --diff");
        if (!mkdtemp(dir)) {
            CHECK(0, "mkdtemp");
            TEST_END();
            return;
        }
        snprintf(pa, sizeof pa, "%s/a.hdr", dir);
        snprintf(pb, sizeof pb, "%s/b.hdr", dir);
        snprintf(pc, sizeof pc, "%s/c.hdr", dir);
        snprintf(pd, sizeof pd, "%s/d.png", dir);
        snprintf(pv, sizeof pv, "%s/v.hdr", dir);
        memset(big, 0, sizeof big);
        CHECK_RESULT(rad_image_write_hdr(pa, 2, 2, cmp_a), RAD_OK);
        CHECK_RESULT(rad_image_write_hdr(pb, 2, 2, cmp_b), RAD_OK);
        CHECK_RESULT(rad_image_write_hdr(pc, 3, 2, big), RAD_OK);
        CHECK_RESULT(rad_image_read_hdr(pa, &w, &h, &ra), RAD_OK);
        CHECK_RESULT(rad_image_read_hdr(pb, &w2, &h2, &rb), RAD_OK);
        if (ra && rb && w == 2 && h == 2 && w2 == 2 && h2 == 2) {
            CHECK(memcmp(ra, cmp_a, sizeof cmp_a) == 0 && memcmp(rb, cmp_b, sizeof cmp_b) == 0, "RGBE round trip not exact");
            check_compare_numbers(ra, rb);
        } else {
            CHECK(0, "read back %dx%d, %dx%d", w, h, w2, h2);
        }
        free(ra);
        free(rb);
        {
            char *ok[] = {pa, pb, "--diff", pd, "--json"};
            char *sig[] = {pa, pb, "--diff", pd, "--signed", "--mask-zero", "--eps", "0.5"};
            char *blk[] = {pa, pb, "--block", "2", "--diff", pd, "--mask-above", "10", "--variance-b", pb};
            char *mismatch[] = {pa, pc};
            char *missing[] = {pa};
            char *bad[] = {pa, pb, "--frob"};
            char *nofile[] = {pa, "/nonexistent/x.hdr"};
            fflush(stdout);
            CHECK(rad_cli_compare(5, ok) == 0, "rad compare A B --diff --json");
            CHECK(exists(pd), "--diff wrote nothing");
            remove(pd);
            CHECK(rad_cli_compare(8, sig) == 0 && exists(pd), "--signed --mask-zero --eps");
            remove(pd);
            CHECK(rad_cli_compare(10, blk) == 0 && exists(pd), "--block 2 --mask-above --variance-b");
            CHECK(rad_cli_compare(2, mismatch) == 1, "size mismatch is an error");
            CHECK(rad_cli_compare(1, missing) == 2, "one image is a usage error");
            CHECK(rad_cli_compare(3, bad) == 2, "unknown flag is a usage error");
            CHECK(rad_cli_compare(2, nofile) == 1, "missing file is an error");
        }
        {
            /* the CLI: a tiny Cornell render with its variance; --light has rad relight's syntax */
            char *args[] = {"cornell", "--spp", "2", "--width", "8", "--height", "6", "--image", pa, "--variance", pv,
                            "--threads", "1", "--visibility", "bvh"};
            char *light[] = {"cornell", "--image", pa, "--light", "point:0,0:1,1,1"};
            char *lit[] = {"cornell", "--spp", "1", "--width", "4", "--height", "4", "--image", pa,
                           "--light", "point:278,400,279:1,1,1", "--no-emitters", "--visibility", "bvh"};
            char *noimg[] = {"cornell", "--spp", "2"};
            char *cmpv[] = {pa, pa, "--variance-b", pv};
            remove(pa);
            CHECK(rad_cli_reference(15, args) == 0 && exists(pa) && exists(pv), "rad reference cornell");
            CHECK(rad_cli_compare(4, cmpv) == 0, "rad compare --variance-b");
            CHECK(rad_cli_reference(5, light) == 2, "a malformed --light is a usage error");
            CHECK(rad_cli_reference(14, lit) == 0, "rad reference with a point light");
            CHECK(rad_cli_reference(3, noimg) == 2, "no output is a usage error");
        }
        remove(pa); remove(pb); remove(pc); remove(pd); remove(pv);
        rmdir(dir);
        TEST_END();
    }
#else
    TEST_SKIP("compare: .hdr files and the CLI", "built without stb (RAD_HAVE_STB)");
#endif
}

int main(void)
{
    test_furnace();
    test_new_lights();
    test_point_light_cube();
    test_reciprocity();
    test_matches_render();
    test_determinism();
    test_arguments();
    test_compare();
    return TEST_EXIT();
}
