/* test_lights.c - the light types of rad_light against closed forms and quadrature: the disk
 * light on its axis (E = pi L sin^2 theta), disk and rectangle lights seen from tilted
 * receivers (the light partly behind the receiver's plane) against a brute-force integral,
 * the rectangle's closed form below its centre, a half-hidden rectangle (soft shadow: half the
 * light), the sun (E cos, shadowed behind a block), the range window, and bad lights refused
 * without touching the output. The path-traced check is in test_reference.c. */
#include "helpers.h"
#include "rad.h"
#include "test.h"

#include <math.h>

#define PI 3.14159265358979323846

static rad_scene *far_triangle_scene(void)
{
    /* a scene needs a triangle: one far away that blocks nothing */
    static const double a[3] = {100, 100, 100}, b[3] = {101, 100, 100}, c[3] = {100, 101, 100};
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    memset(&g, 0, sizeof g);
    memset(&m, 0, sizeof m);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.5f;
    rad_test_geo_tri(&g, a, b, c, 0);
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    return s;
}

static double irradiance_at(const rad_scene *s, const rad_light *L, size_t nl, const double x[3], const double n[3],
                            rad_result *res)
{
    rad_direct_desc dd;
    float p[3], nn[3], e[3] = {0, 0, 0};
    int k;
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (k = 0; k < 3; ++k) {
        p[k] = (float)x[k];
        nn[k] = (float)(n[k] / len);
    }
    memset(&dd, 0, sizeof dd);
    dd.lights = L;
    dd.light_count = nl;
    *res = rad_scene_direct_at(s, &dd, 1, p, nn, 1, e);
    return e[0];
}

/* Brute-force E / L = integral over the light of cos_x+ cos_y / r^2 dA (midpoint rule). */
static double quad_area_light(const rad_light *L, const double x[3], const double n[3])
{
    double nl[3], t[3], b[3], len, tn, sum = 0.0, nlen = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    int i, j, k, NI = 600, NJ = 600;
    len = sqrt((double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
               (double)L->direction[2] * L->direction[2]);
    for (k = 0; k < 3; ++k) {
        nl[k] = L->direction[k] / len;
        t[k] = L->tangent[k];
    }
    tn = t[0] * nl[0] + t[1] * nl[1] + t[2] * nl[2];
    for (k = 0; k < 3; ++k) t[k] -= tn * nl[k];
    len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (k = 0; k < 3; ++k) t[k] /= len;
    b[0] = nl[1] * t[2] - nl[2] * t[1];
    b[1] = nl[2] * t[0] - nl[0] * t[2];
    b[2] = nl[0] * t[1] - nl[1] * t[0];
    for (i = 0; i < NI; ++i)
        for (j = 0; j < NJ; ++j) {
            double pu, pv, dA, y[3], w[3], r2, cx, cy;
            if (L->type == RAD_LIGHT_DISK) {
                double r = L->size[0] * (i + 0.5) / NI, phi = 2.0 * PI * (j + 0.5) / NJ;
                pu = r * cos(phi);
                pv = r * sin(phi);
                dA = r * (L->size[0] / NI) * (2.0 * PI / NJ);
            } else {
                pu = ((i + 0.5) / NI - 0.5) * L->size[0];
                pv = ((j + 0.5) / NJ - 0.5) * L->size[1];
                dA = (double)L->size[0] * L->size[1] / ((double)NI * NJ);
            }
            for (k = 0; k < 3; ++k) {
                y[k] = L->position[k] + pu * t[k] + pv * b[k];
                w[k] = y[k] - x[k];
            }
            r2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            cx = (w[0] * n[0] + w[1] * n[1] + w[2] * n[2]) / (nlen * sqrt(r2));
            cy = -(w[0] * nl[0] + w[1] * nl[1] + w[2] * nl[2]) / sqrt(r2);
            if (cx > 0.0 && cy > 0.0) sum += cx * cy / r2 * dA;
        }
    return sum;
}

static void set3(float v[3], double a, double b, double c)
{
    v[0] = (float)a;
    v[1] = (float)b;
    v[2] = (float)c;
}

static void test_area_analytic(const rad_scene *s)
{
    rad_light L;
    rad_result r;
    double hs[4] = {0.1, 0.5, 1.0, 3.0}, worst = 0.0;
    int i;
    TEST_BEGIN("lights: disk light on its axis, E = pi L sin^2(theta) (R = 0.5, h = 0.1 .. 3)");
    memset(&L, 0, sizeof L);
    L.type = RAD_LIGHT_DISK;
    set3(L.position, 0.0, 2.0, 0.0);
    set3(L.direction, 0.0, -1.0, 0.0);
    set3(L.intensity, 3.0, 3.0, 3.0);
    L.size[0] = 0.5f;
    for (i = 0; i < 4; ++i) {
        double x[3] = {0.0, 2.0 - hs[i], 0.0}, n[3] = {0.0, 1.0, 0.0};
        double e = irradiance_at(s, &L, 1, x, n, &r), ex = PI * 3.0 * 0.25 / (0.25 + hs[i] * hs[i]);
        CHECK_RESULT(r, RAD_OK);
        CHECK_REL(e, ex, 1e-5);
        if (fabs(e / ex - 1.0) > worst) worst = fabs(e / ex - 1.0);
    }
    printf("  worst relative error %.2e (the 32-gon of the disk's area)\n", worst);
    TEST_END();

    TEST_BEGIN("lights: rectangle light below its centre: the closed form (4 corner terms)");
    {
        double a = 0.8, bh = 0.5, c = 0.7, A = 0.5 * a / c, B = 0.5 * bh / c, x[3] = {0.0, 2.0 - c, 0.0},
               n[3] = {0.0, 1.0, 0.0}, F, e;
        memset(&L, 0, sizeof L);
        L.type = RAD_LIGHT_RECT;
        set3(L.position, 0.0, 2.0, 0.0);
        set3(L.direction, 0.0, -1.0, 0.0);
        set3(L.tangent, 1.0, 0.0, 0.0);
        set3(L.intensity, 2.0, 2.0, 2.0);
        L.size[0] = (float)a;
        L.size[1] = (float)bh;
        /* point below a corner of an A x B rectangle (sides over distance), times 4 */
        F = 4.0 / (2.0 * PI) *
            (A / sqrt(1 + A * A) * atan(B / sqrt(1 + A * A)) + B / sqrt(1 + B * B) * atan(A / sqrt(1 + B * B)));
        e = irradiance_at(s, &L, 1, x, n, &r);
        CHECK_RESULT(r, RAD_OK);
        CHECK_REL(e, PI * 2.0 * F, 1e-5);
    }
    TEST_END();

    TEST_BEGIN("lights: disk and rectangle lights seen from tilted receivers (partly below their plane) vs quadrature");
    {
        static const double xs[4][6] = {{0.3, 1.2, -0.2, 0.4, 1.0, 0.1},
                                        {-0.6, 1.7, 0.2, 1.0, 0.2, 0.0},
                                        {0.0, 1.9, 0.0, 0.0, 0.3, 1.0},
                                        {1.5, 1.0, 0.5, -1.0, 1.0, -0.3}};
        int t;
        worst = 0.0;
        for (t = 0; t < 2; ++t) {
            memset(&L, 0, sizeof L);
            L.type = t ? RAD_LIGHT_RECT : RAD_LIGHT_DISK;
            set3(L.position, 0.1, 2.0, -0.1);
            set3(L.direction, 0.2, -1.0, 0.1);
            set3(L.tangent, 1.0, 0.3, 0.0);
            set3(L.intensity, 1.0, 1.0, 1.0);
            L.size[0] = 0.6f;
            L.size[1] = 0.35f;
            for (i = 0; i < 4; ++i) {
                double e = irradiance_at(s, &L, 1, xs[i], xs[i] + 3, &r), q = quad_area_light(&L, xs[i], xs[i] + 3);
                CHECK_RESULT(r, RAD_OK);
                CHECK(q > 1e-3, "case %d: the quadrature sees the light (%g)", i, q);
                CHECK(fabs(e - q) <= 1e-4 * q, "%s, case %d: E/L %.6g vs quadrature %.6g", t ? "rect" : "disk", i, e, q);
                if (fabs(e / q - 1.0) > worst) worst = fabs(e / q - 1.0);
            }
        }
        printf("  worst relative difference from a 600 x 600 midpoint quadrature: %.2e\n", worst);
    }
    TEST_END();
}

static void test_shadows(void)
{
    /* a floor y = 0 (x, z in [-2, 2]) and a block [-0.5, 0.5] x [1, 1.2] x [-0.5, 0.5] above it */
    static const double fo[3] = {-2, 0, 2}, fu[3] = {4, 0, 0}, fv[3] = {0, 0, -4};
    static const double blo[3] = {-0.5, 1.0, -0.5}, bhi[3] = {0.5, 1.2, 0.5};
    rad_test_geo g;
    rad_material m;
    rad_scene *s;
    rad_light L;
    rad_result r;
    double up[3] = {0, 1, 0};
    memset(&g, 0, sizeof g);
    memset(&m, 0, sizeof m);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.5f;
    rad_test_geo_para(&g, fo, fu, fv, 0);
    rad_test_geo_box(&g, blo, bhi, 0, 0);
    s = rad_test_geo_scene(&g, &m, 1, NULL, NULL);
    rad_test_geo_free(&g);
    TEST_BEGIN("lights: sun: E = E_sun cos in the open, 0 in the block's shadow and facing away");
    CHECK(s != NULL, "scene");
    if (s) {
        double open[3] = {1.5, 0.0, 1.5}, under[3] = {0.0, 0.0, 0.0}, top[3] = {0.0, 1.2, 0.0}, down[3] = {0, -1, 0};
        double d[3] = {0.3, -1.0, 0.2}, len = sqrt(0.09 + 1.0 + 0.04), e;
        memset(&L, 0, sizeof L);
        L.type = RAD_LIGHT_SUN;
        set3(L.direction, d[0], d[1], d[2]);
        set3(L.intensity, 800.0, 800.0, 800.0);
        e = irradiance_at(s, &L, 1, open, up, &r);
        CHECK_RESULT(r, RAD_OK);
        CHECK_REL(e, 800.0 / len, 1e-6);
        CHECK(irradiance_at(s, &L, 1, under, up, &r) == 0.0, "shadowed point lit");
        CHECK_REL(irradiance_at(s, &L, 1, top, up, &r), 800.0 / len, 1e-6);
        CHECK(irradiance_at(s, &L, 1, top, down, &r) == 0.0, "a surface facing away is lit");
    }
    TEST_END();

    TEST_BEGIN("lights: soft shadow: a rectangle light half hidden by the block's edge gives half its light");
    if (s) {
        /* light in x in [-0.6, 0.4] at y = 2, receiver below x = 0.5's plane... chosen so that the
         * plane x = 0.5 (the block's side) splits the light in two equal halves as seen from x */
        double x[3] = {0.5, 0.0, 0.0}, e_open, e;
        memset(&L, 0, sizeof L);
        L.type = RAD_LIGHT_RECT;
        set3(L.position, 0.5, 2.0, 0.0);
        set3(L.direction, 0.0, -1.0, 0.0);
        set3(L.tangent, 1.0, 0.0, 0.0);
        set3(L.intensity, 5.0, 5.0, 5.0);
        L.size[0] = 0.4f;
        L.size[1] = 0.4f;
        L.samples = 16;
        /* unoccluded: the same light seen from the open floor at the same relative place */
        {
            double xo[3] = {1.5, 0.0, 1.5};
            rad_light L2 = L;
            set3(L2.position, 1.5, 2.0, 1.5);
            e_open = irradiance_at(s, &L2, 1, xo, up, &r);
        }
        e = irradiance_at(s, &L, 1, x, up, &r);
        CHECK_RESULT(r, RAD_OK);
        CHECK(e_open > 0.0, "open light");
        /* the block's side x = 0.5 from y = 1 to 1.2 hides the part x < 0.5 of the light from the
         * point (0.5, 0, 0): its rays to x < 0.5 pass through the block, the others miss it */
        /* the visible share of 16 kernel-weighted points: within 1 % of one half here */
        CHECK(fabs(e - 0.5 * e_open) <= 1e-2 * e_open, "penumbra %.6g vs half of %.6g", e, e_open);
    }
    TEST_END();
    rad_scene_destroy(s);
}

static void test_range(const rad_scene *s)
{
    rad_light L;
    rad_result r;
    double n[3] = {0, 1, 0};
    int i;
    TEST_BEGIN("lights: range: E = I cos / d^2 (1 - (d/range)^4)^2, and 0 at or beyond the range");
    memset(&L, 0, sizeof L);
    L.type = RAD_LIGHT_POINT;
    set3(L.position, 0.0, 3.0, 0.0);
    set3(L.intensity, 10.0, 10.0, 10.0);
    L.range = 2.5f;
    for (i = 0; i < 5; ++i) {
        double d = 0.5 + 0.5 * i, x[3] = {0.0, 3.0 - d, 0.0}, q = d / 2.5, w = 1.0 - q * q * q * q;
        double ex = d < 2.5 ? 10.0 / (d * d) * w * w : 0.0, e = irradiance_at(s, &L, 1, x, n, &r);
        CHECK_RESULT(r, RAD_OK);
        if (ex > 0.0) CHECK_REL(e, ex, 1e-6);
        else CHECK(e == 0.0, "d = %g beyond the range: %g", d, e);
    }
    TEST_END();
}

static void test_bad(const rad_scene *s)
{
    rad_light good, L;
    rad_direct_desc dd;
    float p[3] = {0, 0, 0}, nrm[3] = {0, 1, 0}, e[3];
    int t, bad = 0;
    memset(&good, 0, sizeof good);
    good.type = RAD_LIGHT_DISK;
    set3(good.position, 0.0, 1.0, 0.0);
    set3(good.direction, 0.0, -1.0, 0.0);
    set3(good.intensity, 1.0, 1.0, 1.0);
    good.size[0] = 0.5f;
    TEST_BEGIN("lights: bad lights give RAD_ERROR_BAD_LIGHT and leave the output alone");
    for (t = 0; t < 13; ++t) {
        rad_result r;
        L = good;
        switch (t) {
        case 0: L.type = 6; break;
        case 1: L.type = 0; break;
        case 2: L.size[0] = 0.0f; break;
        case 3: L.size[0] = -1.0f; break;
        case 4: set3(L.direction, 0, 0, 0); break;
        case 5: L.intensity[1] = -1.0f; break;
        case 6: L.position[2] = (float)NAN; break;
        case 7: L.range = -1.0f; break;
        case 8: L.type = RAD_LIGHT_SUN; L.range = 5.0f; break;
        case 9: L.type = RAD_LIGHT_SUN; set3(L.direction, 0, 0, 0); break;
        case 10: L.type = RAD_LIGHT_RECT; L.size[1] = 0.0f; break;
        case 11: L.samples = 65537; break;
        case 12: L.tangent[0] = (float)INFINITY; break;
        }
        e[0] = e[1] = e[2] = 42.0f;
        memset(&dd, 0, sizeof dd);
        dd.lights = &L;
        dd.light_count = 1;
        r = rad_scene_direct_at(s, &dd, 1, p, nrm, 1, e);
        if (r != RAD_ERROR_BAD_LIGHT || e[0] != 42.0f || e[1] != 42.0f || e[2] != 42.0f) {
            bad++;
            printf("  case %d: result %d, output %g\n", t, (int)r, e[0]);
        }
    }
    CHECK(bad == 0, "%d bad lights not refused cleanly", bad);
    memset(&dd, 0, sizeof dd);
    dd.lights = &good;
    dd.light_count = 1;
    CHECK_RESULT(rad_scene_direct_at(s, &dd, 1, p, nrm, 1, e), RAD_OK);
    TEST_END();
}

int main(void)
{
    rad_scene *s = far_triangle_scene();
    TEST_BEGIN("lights: a scene to light");
    CHECK(s != NULL, "scene");
    TEST_END();
    if (s) {
        test_area_analytic(s);
        test_range(s);
        test_bad(s);
    }
    test_shadows();
    rad_scene_destroy(s);
    return TEST_EXIT();
}
