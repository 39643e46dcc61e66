/* test_bounce.c - rad_bounce, the first bounce from the direct light at the sample points.
 * A floor that is one patch, sunlit on one half and shaded by a plate on the other, between two
 * facing walls: the wall beside the lit half receives far more first-bounce light than the wall
 * beside the shaded half (brute force: cosine rays from the walls against the exact geometry).
 * The patch mean cannot tell them apart (both walls see the same floor patch with the same
 * form factor); the bounce set must. Also: a uniformly lit patch gives no correction, the
 * direct light is rad_bake_direct's, bad input is refused and every allocation failure is clean. */
#include "helpers.h"
#include "internal.h"
#include "rad.h"
#include "test.h"
#include "threads.h"

#define FLOOR_ALBEDO 0.5

/* The true first-bounce irradiance averaged over a wall at x = wx facing +x (dir 1) or -x
 * (dir -1), z in [0,1], y in [0, WALL_H]: sun E = 1 straight down, the floor y = 0, x in [0,1]
 * lit for x < 0.5; rays that hit the other wall (x = 1 - wx) first or leave carry nothing. */
#define WALL_H 0.9
static double brute_wall(double wx, int dir, int grid, int rays)
{
    double sum = 0.0;
    int a, b, r;
    uint32_t st = 12345u;
    for (a = 0; a < grid; ++a)
        for (b = 0; b < grid; ++b) {
            double y = (a + 0.5) / grid * WALL_H, z = (b + 0.5) / grid;
            for (r = 0; r < rays; ++r) {
                double u, v, rr, phi, d[3], t, hx, hz, tw;
                st = rad__hash32(st + 0x9e3779b9u);
                u = (r % 64 + (st & 0xffff) / 65536.0) / 64.0;
                st = rad__hash32(st + 0x9e3779b9u);
                v = (r / 64 + (st & 0xffff) / 65536.0) / (rays / 64);
                rr = sqrt(u);
                phi = 2.0 * RAD__PI * v;
                /* cosine-weighted about the wall normal (dir, 0, 0) */
                d[0] = dir * sqrt(1.0 - u);
                d[1] = rr * cos(phi);
                d[2] = rr * sin(phi);
                if (d[1] >= 0.0) continue;
                t = -y / d[1];
                tw = (1.0 - 2.0 * wx) / d[0]; /* to the other wall, at x = 1 - wx */
                if (tw > 0.0 && tw < t && y + tw * d[1] <= WALL_H && z + tw * d[2] >= 0.0 && z + tw * d[2] <= 1.0) continue;
                hx = wx + t * d[0];
                hz = z + t * d[2];
                if (hx < 0.0 || hx > 1.0 || hz < 0.0 || hz > 1.0) continue;
                if (hx < 0.5) sum += FLOOR_ALBEDO; /* radiance rho E / pi, times pi */
            }
        }
    return sum / ((double)grid * grid * rays);
}

/* An allocator that fails its call number fail_at (counting from 1; 0: never) and counts
 * live blocks. */
typedef struct fail_alloc {
    long calls, fail_at, live;
} fail_alloc;
static void *fa_alloc(size_t size, void *user)
{
    fail_alloc *f = (fail_alloc *)user;
    void *q;
    if (f->fail_at && ++f->calls == f->fail_at) return NULL;
    q = malloc(size);
    if (q) f->live++;
    return q;
}
static void fa_free(void *ptr, void *user)
{
    fail_alloc *f = (fail_alloc *)user;
    if (ptr) f->live--;
    free(ptr);
}

int main(void)
{
    rad_hooks hooks;
    int threads = rad_threads_count();
    rad_test_geo g;
    rad_scene *sc = NULL;
    rad_bake_desc bd;
    rad_bake *b = NULL, *nof = NULL;
    rad_bounce *fb = NULL;
    rad_bounce_desc fd;
    rad_bounce_info fi;
    rad_direct_desc dd;
    rad_light sun;
    rad_material mats[3];
    rad_result r;
    uint32_t n = 0, floor_p = UINT32_MAX, w0 = UINT32_MAX, w1 = UINT32_MAX, i;
    float *direct = NULL, *direct2 = NULL, *delta = NULL;
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&g, 0, sizeof g);
    memset(mats, 0, sizeof mats);
    mats[0].albedo[0] = mats[0].albedo[1] = mats[0].albedo[2] = (float)FLOOR_ALBEDO;
    mats[1].albedo[0] = mats[1].albedo[1] = mats[1].albedo[2] = 0.6f; /* walls */
    mats[2].albedo[0] = mats[2].albedo[1] = mats[2].albedo[2] = 0.3f; /* the plate */
    {
        static const double fo[3] = {0, 0, 0}, fu[3] = {0, 0, 1}, fv[3] = {1, 0, 0};        /* floor, +y */
        static const double ao[3] = {0, 0, 0}, au[3] = {0, WALL_H, 0}, av[3] = {0, 0, 1};   /* x = 0, +x */
        static const double bo[3] = {1, 0, 0}, bu[3] = {0, 0, 1}, bv[3] = {0, WALL_H, 0};   /* x = 1, -x */
        static const double po[3] = {0.5, 2, 0}, pu[3] = {0, 0, 1}, pv[3] = {0.5, 0, 0};    /* plate, +y */
        rad_test_geo_grid(&g, fo, fu, fv, 4, 4, 0);
        rad_test_geo_para(&g, ao, au, av, 1);
        rad_test_geo_para(&g, bo, bu, bv, 1);
        rad_test_geo_para(&g, po, pu, pv, 2);
    }
    sc = rad_test_geo_scene(&g, mats, 3, &hooks, &r);
    rad_test_geo_free(&g);
    memset(&sun, 0, sizeof sun);
    sun.type = RAD_LIGHT_SUN;
    sun.direction[1] = -1.0f;
    sun.intensity[0] = sun.intensity[1] = sun.intensity[2] = 1.0f;
    memset(&dd, 0, sizeof dd);
    dd.lights = &sun;
    dd.light_count = 1;
    dd.visibility = RAD_VISIBILITY_BVH;
    memset(&bd, 0, sizeof bd);
    bd.scene = sc;
    bd.voxel_size = 1.2f; /* x and z: one cell [-0.1, 1.1]; y: [-0.2, 1.0] and [1.0, 2.2] */
    bd.hooks = hooks;
    bd.keep_form_factors = 1;
    bd.samples_per_patch = 64;
    memset(&fd, 0, sizeof fd);
    fd.rays = 1024;

    TEST_BEGIN("bounce: half-sunlit floor patch, the walls beside its lit and its shaded half (brute force)");
    CHECK(sc != NULL, "scene: %d", (int)r);
    if (sc) CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    if (b) {
        const rad__patches *p = &b->patches;
        n = p->n;
        for (i = 0; i < n; ++i) {
            if (p->axis[i] == 2 && p->pos[3 * i + 1] < 0.5f) floor_p = i;
            if (p->axis[i] == 0) w0 = i;
            if (p->axis[i] == 1) w1 = i;
        }
        CHECK(floor_p != UINT32_MAX && w0 != UINT32_MAX && w1 != UINT32_MAX, "patches: %u floor %u walls %u %u", n, floor_p, w0,
              w1);
        direct = (float *)calloc(3 * (size_t)n, sizeof(float));
        direct2 = (float *)calloc(3 * (size_t)n, sizeof(float));
        delta = (float *)calloc(3 * (size_t)n, sizeof(float));
        CHECK_RESULT(rad_bounce_create(b, &fd, &fb), RAD_OK);
    }
    if (fb && direct && direct2 && delta && floor_p != UINT32_MAX && w0 != UINT32_MAX && w1 != UINT32_MAX) {
        const float *F = b->F;
        double old0, old1, new0, new1, ref0, ref1;
        CHECK_RESULT(rad_bounce_direct(fb, &dd, direct, 3 * (size_t)n, delta, 3 * (size_t)n), RAD_OK);
        CHECK_RESULT(rad_bake_direct(b, &dd, direct2), RAD_OK);
        CHECK(memcmp(direct, direct2, 3 * (size_t)n * sizeof(float)) == 0, "direct differs from rad_bake_direct");
        /* the floor patch is half lit: its mean is half the sun */
        CHECK_NEAR(direct[3 * floor_p], 0.5, 0.02);
        /* old first bounce: F rho direct (only the floor is lit below the plate) */
        old0 = F[(size_t)w0 * n + floor_p] * FLOOR_ALBEDO * direct[3 * floor_p];
        old1 = F[(size_t)w1 * n + floor_p] * FLOOR_ALBEDO * direct[3 * floor_p];
        new0 = old0 + delta[3 * w0];
        new1 = old1 + delta[3 * w1];
        ref0 = brute_wall(0.0, 1, 24, 1024);
        ref1 = brute_wall(1.0, -1, 24, 1024);
        printf("  first bounce on the wall by the lit half / by the shaded half: brute force %.4f / %.4f (ratio %.2f),\n"
               "  patch mean %.4f / %.4f (ratio %.2f), bounce set %.4f / %.4f (ratio %.2f); %llu non-zeros\n",
               ref0, ref1, ref0 / ref1, old0, old1, old0 / old1, new0, new1, new0 / new1,
               (unsigned long long)(rad_bounce_get_info(fb, &fi) == RAD_OK ? fi.nonzeros : 0));
        CHECK(ref0 > 2.5 * ref1, "the brute force must separate them: %.4f %.4f", ref0, ref1);
        CHECK(fabs(old0 / old1 - 1.0) < 0.1, "the patch mean cannot: %.4f %.4f", old0, old1);
        CHECK(old0 < 0.8 * ref0 && old1 > 1.5 * ref1, "the patch mean is that far off: %.4f %.4f", old0, old1);
        CHECK_REL(new0, ref0, 0.1);
        CHECK_REL(new1, ref1, 0.2);
        CHECK_REL(new0 / new1, ref0 / ref1, 0.2);
        /* the correction only moves light between receivers: the floor's reflected flux is kept
         * to within the rays' noise */
        {
            const rad__patches *p = &b->patches;
            double dsum = 0.0, osum = 0.0;
            for (i = 0; i < n; ++i) {
                dsum += p->area[i] * delta[3 * i];
                osum += p->area[i] * F[(size_t)i * n + floor_p] * FLOOR_ALBEDO * direct[3 * floor_p];
            }
            printf("  sum A delta / sum A F rho direct = %.4f\n", dsum / osum);
            CHECK(fabs(dsum) < 0.1 * osum, "%.4g of %.4g", dsum, osum);
        }
    }
    TEST_END();

    TEST_BEGIN("bounce: uniform light on each patch gives no correction; bad input, a bake without F and allocation failures");
    if (fb && delta && direct) {
        const rad__patches *p = &b->patches;
        float *e = (float *)calloc(3 * (size_t)p->sample_count, sizeof(float));
        float *pd = (float *)calloc(3 * (size_t)n, sizeof(float));
        double worst = 0.0;
        uint32_t k;
        for (i = 0; e && pd && i < n; ++i)
            for (k = p->sample_begin[i]; k < p->sample_begin[i + 1]; ++k) {
                e[3 * k] = pd[3 * i] = 1.0f + (float)i;
                e[3 * k + 1] = pd[3 * i + 1] = 2.0f;
                e[3 * k + 2] = pd[3 * i + 2] = 0.5f * (float)i;
            }
        if (e && pd) {
            CHECK_RESULT(rad_bounce_apply(fb, e, 3 * (size_t)p->sample_count, pd, 3 * (size_t)n, delta, 3 * (size_t)n), RAD_OK);
            for (i = 0; i < 3 * n; ++i)
                if (fabs(delta[i]) > worst) worst = fabs(delta[i]);
            CHECK(worst < 1e-6, "%.3g", worst);
            CHECK_RESULT(rad_bounce_apply(fb, e, 3 * (size_t)p->sample_count - 3, pd, 3 * (size_t)n, delta, 3 * (size_t)n),
                         RAD_ERROR_SIZE_MISMATCH);
            CHECK_RESULT(rad_bounce_direct(fb, &dd, direct, 3 * (size_t)n, delta, 3 * (size_t)n - 1), RAD_ERROR_SIZE_MISMATCH);
        }
        free(e);
        free(pd);
        CHECK(rad_bounce_get_info(fb, &fi) == RAD_OK && fi.rays == (uint64_t)n * 1024u && fi.bytes >= fi.nonzeros * 8u,
              "info");
        {
            rad_bounce *x = NULL;
            fd.rays = 70000;
            CHECK_RESULT(rad_bounce_create(b, &fd, &x), RAD_ERROR_INVALID_ARGUMENT);
            CHECK_RESULT(rad_bounce_create(NULL, NULL, &x), RAD_ERROR_INVALID_ARGUMENT);
        }
        {
            /* every allocation failure of the creation: OUT_OF_MEMORY, nothing left alive */
            fail_alloc fa;
            rad_bake_desc fbd = bd;
            rad_bake *fbk = NULL;
            long k, failures = 0;
            memset(&fa, 0, sizeof fa);
            memset(&fbd.hooks, 0, sizeof fbd.hooks);
            fbd.hooks.allocator.alloc = fa_alloc;
            fbd.hooks.allocator.free = fa_free;
            fbd.hooks.allocator.user = &fa;
            fd.rays = 64;
            CHECK_RESULT(rad_bake_create(&fbd, &fbk), RAD_OK);
            for (k = 1; fbk && k < 100; ++k) {
                rad_bounce *x = NULL;
                long live = fa.live;
                fa.calls = 0;
                fa.fail_at = k;
                r = rad_bounce_create(fbk, &fd, &x);
                fa.fail_at = 0;
                if (r == RAD_OK) {
                    rad_bounce_destroy(x);
                    break;
                }
                failures++;
                CHECK(r == RAD_ERROR_OUT_OF_MEMORY && x == NULL && fa.live == live, "failure %ld: %d, %ld blocks left", k,
                      (int)r, fa.live - live);
            }
            printf("  %ld allocation failures, each OUT_OF_MEMORY with nothing left\n", failures);
            CHECK(failures >= 5 && k < 100, "%ld", failures);
            rad_bake_destroy(fbk);
            CHECK(fa.live == 0, "%ld blocks alive", fa.live);
        }
        bd.keep_form_factors = 0;
        CHECK_RESULT(rad_bake_create(&bd, &nof), RAD_OK);
        if (nof) {
            rad_bounce *x = NULL;
            CHECK_RESULT(rad_bounce_create(nof, NULL, &x), RAD_ERROR_NO_MATRIX);
            CHECK(x == NULL, "no set");
        }
    } else {
        CHECK(0, "no bounce set");
    }
    TEST_END();

    free(direct);
    free(direct2);
    free(delta);
    rad_bounce_destroy(fb);
    rad_bake_destroy(nof);
    rad_bake_destroy(b);
    rad_scene_destroy(sc);
    return TEST_EXIT();
}
