/* test_probes.c - probe sets (rad/probes.c): SH projection and evaluation against analytic cases
 * (uniform radiance in a closed room: E = pi L for every normal; a single lit patch: the L2 and
 * L1 truncations of the clamped cosine), the sparse transfer against rad_bake_final_gather with
 * the same rays, the gather weights against the gather, automatic placement in a room with a
 * solid block (never inside it, never outside the room), interpolation past a wall, bad input,
 * the direct light in a penumbra (the emitters' kernel-weighted shadow fraction). */
#include "../rad/internal.h"
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static float *probes_values(size_t n, float v)
{
    float *a = (float *)malloc(3 * n * sizeof(float));
    size_t i;
    for (i = 0; a && i < 3 * n; ++i) a[i] = v;
    return a;
}

static rad_bake *probes_bake(rad_scene *s, const rad_hooks *hooks, uint32_t patches)
{
    rad_bake_desc bd;
    rad_bake *b = NULL;
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.target_patches = patches;
    bd.hooks = *hooks;
    bd.bounces = 1;
    if (rad_bake_create(&bd, &b) != RAD_OK) return NULL;
    return b;
}

int main(void)
{
    rad_hooks hooks;
    int threads = rad_threads_count();
    rad_result r;
    rad_scene *room = NULL, *blocks = NULL, *walled = NULL;
    rad_bake *b = NULL, *bb = NULL, *wb = NULL, *cb = NULL;
    rad_bake_info info;
    rad_probes_desc pd;
    rad_probes *pr = NULL;
    rad_cli_scene cs;
    char err[256];
    const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, blo[3] = {0.25, 0.0, 0.3}, bhi[3] = {0.65, 0.55, 0.7};
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&cs, 0, sizeof cs);

    room = rad_test_room_scene(0.6f, &hooks, &r);
    if (room) b = probes_bake(room, &hooks, 200);

    TEST_BEGIN("probes: closed room, uniform E0 on every patch: E = albedo E0 = pi L for every normal (SH2, SH1, cube)");
    CHECK(b != NULL, "room bake");
    if (b) {
        static const float pos[6] = {0.5f, 0.5f, 0.5f, 0.2f, 0.7f, 0.35f};
        static const float nrm[5][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}, {0.3f, -0.5f, 0.8f}, {-0.6f, 0.1f, -0.2f}};
        uint32_t basis;
        float *v;
        rad_bake_get_info(b, &info);
        v = probes_values(info.patch_count, 2.5f);
        for (basis = 0; v && basis < 3; ++basis) {
            float coeffs[2 * 27], e[3];
            double worst = 0.0;
            int p, k, c;
            memset(&pd, 0, sizeof pd);
            pd.bake = b;
            pd.positions = pos;
            pd.count = 2;
            pd.basis = basis;
            pd.rays = 1024;
            CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_OK);
            if (!pr) continue;
            CHECK_RESULT(rad_probes_update(pr, v, 3 * (size_t)info.patch_count, coeffs, 2 * 3 * rad_probe_basis_size(basis)), RAD_OK);
            for (p = 0; p < 2; ++p)
                for (k = 0; k < 5; ++k) {
                    CHECK_RESULT(rad_probe_irradiance(basis, coeffs + 3 * rad_probe_basis_size(basis) * (size_t)p, nrm[k], e), RAD_OK);
                    for (c = 0; c < 3; ++c)
                        if (fabs(e[c] / 1.5 - 1.0) > worst) worst = fabs(e[c] / 1.5 - 1.0);
                }
            printf("  basis %u: %zu non-zeros, %zu bytes, worst relative error %.2e\n", basis, rad_probes_nonzeros(pr),
                   rad_probes_bytes(pr), worst);
            /* SH: the l >= 1 coefficients of a constant vanish only up to the stratified sums */
            CHECK(worst < (basis == RAD_PROBE_CUBE ? 1e-5 : 2e-3), "%.3g", worst);
            rad_probes_destroy(pr);
            pr = NULL;
        }
        free(v);
    }
    TEST_END();

    TEST_BEGIN("probes: one lit patch: SH2 facing it = (1/4 + 1/2 + 5/16) of the true irradiance, 1/16 facing away; SH1 3/4");
    if (b) {
        rad_patch *pa;
        size_t np = 0, j, best = 0;
        const float x[3] = {0.5f, 0.5f, 0.5f};
        rad_bake_get_patches(b, NULL, 0, &np);
        pa = (rad_patch *)malloc(np * sizeof *pa);
        if (pa) rad_bake_get_patches(b, pa, np, &np);
        /* the floor patch right under the probe */
        for (j = 0; pa && j < np; ++j) {
            double dj = fabs(pa[j].position[0] - 0.5) + fabs(pa[j].position[2] - 0.5) + pa[j].position[1];
            double db = fabs(pa[best].position[0] - 0.5) + fabs(pa[best].position[2] - 0.5) + pa[best].position[1];
            if (dj < db) best = j;
        }
        if (pa) {
            float *v = probes_values(np, 0.0f), d[6], xs[6], truth[6], coeffs[27], e[3];
            double len = 0.0;
            uint32_t basis;
            rad_final_gather_desc fg;
            int k;
            for (k = 0; k < 3; ++k) {
                d[k] = pa[best].position[k] - x[k];
                len += (double)d[k] * d[k];
            }
            for (k = 0; k < 3; ++k) {
                d[k] = (float)(d[k] / sqrt(len));
                d[3 + k] = -d[k];
                xs[k] = xs[3 + k] = x[k];
            }
            v[3 * best] = v[3 * best + 1] = v[3 * best + 2] = 10.0f;
            memset(&fg, 0, sizeof fg);
            fg.rays = 65536;
            CHECK_RESULT(rad_bake_final_gather(b, &fg, 2, xs, d, v, 3 * np, truth), RAD_OK);
            for (basis = 0; basis < 2; ++basis) {
                float up[3], down[3];
                memset(&pd, 0, sizeof pd);
                pd.bake = b;
                pd.positions = x;
                pd.count = 1;
                pd.basis = basis;
                pd.rays = 65536;
                pd.reference = v; /* the gather's edge clamp as for these values */
                CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_OK);
                if (!pr) continue;
                CHECK_RESULT(rad_probes_update(pr, v, 3 * np, coeffs, 3 * rad_probe_basis_size(basis)), RAD_OK);
                rad_probe_irradiance(basis, coeffs, d, up);
                rad_probe_irradiance(basis, coeffs, d + 3, down);
                printf("  %s: facing %.5g, away %.5g; true (final gather, 65536 rays) %.5g and %.5g: ratio %.4f, %.4f\n",
                       basis == RAD_PROBE_SH2 ? "SH2" : "SH1", up[0], down[0], truth[0], truth[3], up[0] / truth[0],
                       down[0] / truth[0]);
                CHECK(truth[3] == 0.0f, "nothing lights the ceiling side: %g", truth[3]);
                if (basis == RAD_PROBE_SH2) {
                    CHECK_NEAR(up[0] / truth[0], 1.0625, 0.03);
                    CHECK_NEAR(down[0] / truth[0], 0.0625, 0.02);
                } else {
                    CHECK_NEAR(up[0] / truth[0], 0.75, 0.03);
                    CHECK(down[0] == 0.0f, "SH1 facing away: 1/4 - 1/2 < 0, clamped: %g", down[0]);
                }
                (void)e;
                rad_probes_destroy(pr);
                pr = NULL;
            }
            free(v);
        }
        free(pa);
    }
    TEST_END();

    TEST_BEGIN("probes: gather weights reproduce the gather; the cube transfer equals rad_bake_final_gather (same rays)");
    if (rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err) == RAD_OK) {
        rad_bake_desc bd;
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 600;
        bd.hooks = hooks;
        CHECK_RESULT(rad_bake_create(&bd, &cb), RAD_OK);
    } else {
        CHECK(0, "cornell: %s", err);
    }
    if (cb) {
        const float pts[5 * 3] = {278, 274, 280, 150, 350, 450, 420, 400, 420, 100, 450, 300, 450, 200, 100};
        float *v, *pos = NULL, *nrm = NULL, *fgo = NULL, coeffs[5 * 18];
        static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        rad_final_gather_desc fg;
        size_t n, i, k, c;
        double worst = 0.0, worstg = 0.0;
        rad_scene_info si;
        rad_bake_get_info(cb, &info);
        rad_scene_get_info(rad_bake_scene(cb), &si);
        n = info.patch_count;
        v = probes_values(n, 0.0f);
        /* patch values with structure: a hash per patch and channel, in [0.5, 10.5] */
        for (i = 0; v && i < 3 * n; ++i) v[i] = 0.5f + (float)(rad__hash32((uint32_t)i * 2654435761u) % 1000u) / 100.0f;
        /* 1. the gather's weights at many surface and free points */
        for (i = 0; v && i < 2000; ++i) {
            uint32_t idx[RAD__GATHER_MAX_TERMS], h = rad__hash32((uint32_t)i + 77u);
            float w[3 * RAD__GATHER_MAX_TERMS], x[3], nn[3], out[3];
            size_t nt, t;
            for (k = 0; k < 3; ++k) {
                x[k] = si.bounds_min[k] + (si.bounds_max[k] - si.bounds_min[k]) * (float)((h >> (8 * k)) & 0xffu) / 255.0f;
                nn[k] = axes[(h >> 24) % 6u][k] + 0.3f * (float)(k + 1) * ((h >> 27) & 1u ? 1.0f : -1.0f);
            }
            rad__patches_gather(&cb->patches, 1, x, nn, v, out);
            nt = rad__patches_gather_weights(&cb->patches, x, nn, v, idx, w);
            for (c = 0; c < 3; ++c) {
                double s = 0.0;
                for (t = 0; t < nt; ++t) s += (double)w[3 * t + c] * v[3 * (size_t)idx[t] + c];
                if (fabs(s - out[c]) > worstg * (fabs(out[c]) + 1e-6)) worstg = fabs(s - out[c]) / (fabs(out[c]) + 1e-6);
            }
        }
        printf("  gather weights vs gather, 2000 points: worst relative difference %.2e\n", worstg);
        CHECK(worstg < 1e-5, "%.3g", worstg);
        /* 2. the cube transfer */
        memset(&pd, 0, sizeof pd);
        pd.bake = cb;
        pd.positions = pts;
        pd.count = 5;
        pd.basis = RAD_PROBE_CUBE;
        pd.rays = 2048;
        pd.seed = 5;
        pd.reference = v;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_OK);
        pos = (float *)malloc(30 * 3 * sizeof(float));
        nrm = (float *)malloc(30 * 3 * sizeof(float));
        fgo = (float *)malloc(30 * 3 * sizeof(float));
        if (pr && v && pos && nrm && fgo) {
            for (i = 0; i < 30; ++i)
                for (k = 0; k < 3; ++k) {
                    pos[3 * i + k] = pts[3 * (i / 6) + k];
                    nrm[3 * i + k] = axes[i % 6][k];
                }
            memset(&fg, 0, sizeof fg);
            fg.rays = 2048;
            fg.seed = 5;
            CHECK_RESULT(rad_bake_final_gather(cb, &fg, 30, pos, nrm, v, 3 * n, fgo), RAD_OK);
            CHECK_RESULT(rad_probes_update(pr, v, 3 * n, coeffs, 5 * 18), RAD_OK);
            for (i = 0; i < 90; ++i) {
                double d = fabs(coeffs[i] - fgo[i]) / fabs(fgo[i]);
                if (d > worst) worst = d;
            }
            printf("  5 probes x 6 directions, 2048 rays: worst relative difference %.2e; %zu non-zeros (%.0f per probe), %zu bytes\n",
                   worst, rad_probes_nonzeros(pr), rad_probes_nonzeros(pr) / 5.0, rad_probes_bytes(pr));
            CHECK(worst < 2e-5, "%.3g", worst);
        }
        free(pos);
        free(nrm);
        free(fgo);
        free(v);
        rad_probes_destroy(pr);
        pr = NULL;
    }
    TEST_END();

    TEST_BEGIN("probes: automatic placement in a room with a solid block: none inside the block or outside the room");
    {
        rad_test_geo g;
        rad_material m;
        memset(&g, 0, sizeof g);
        memset(&m, 0, sizeof m);
        m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.5f;
        rad_test_geo_box(&g, lo, hi, 1, 0);
        rad_test_geo_box(&g, blo, bhi, 0, 0);
        blocks = rad_test_geo_scene(&g, &m, 1, &hooks, &r);
        rad_test_geo_free(&g);
        if (blocks) bb = probes_bake(blocks, &hooks, 300);
        CHECK(bb != NULL, "block bake");
    }
    if (bb) {
        float *pos;
        size_t np, i, in_block = 0, outside = 0, near_block = 0;
        memset(&pd, 0, sizeof pd);
        pd.bake = bb;
        pd.spacing = 0.1f;
        pd.rays = 64;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_OK);
        np = rad_probes_count(pr);
        pos = (float *)malloc((np ? np : 1) * 3 * sizeof(float));
        if (pr && pos) {
            CHECK_RESULT(rad_probes_get_positions(pr, pos, 3 * np), RAD_OK);
            for (i = 0; i < np; ++i) {
                const float *x = pos + 3 * i;
                int k, inb = 1, inr = 1, nearb = 1;
                for (k = 0; k < 3; ++k) {
                    if (!(x[k] > blo[k] && x[k] < bhi[k])) inb = 0;
                    if (!(x[k] > 0.0f && x[k] < 1.0f)) inr = 0;
                    if (!(x[k] > blo[k] - 0.15 && x[k] < bhi[k] + 0.15)) nearb = 0;
                }
                in_block += (size_t)inb;
                outside += (size_t)!inr;
                near_block += (size_t)(nearb && !inb);
            }
            /* 10 x 10 x 10 grid centres: 4 x 5 x 4 = 80 of them in the block */
            printf("  %zu probes at spacing %.2f (1000 grid points): %zu in the block, %zu outside the room, %zu beside the block\n",
                   np, rad_probes_spacing(pr), in_block, outside, near_block);
            CHECK(in_block == 0 && outside == 0, "%zu, %zu", in_block, outside);
            CHECK(np >= 850 && np <= 920, "%zu: the grid less the block's 80 and the points on its faces", np);
            CHECK(near_block > 50, "%zu", near_block);
        }
        free(pos);
        rad_probes_destroy(pr);
        pr = NULL;
        {
            const float q[4 * 3] = {0.45f, 0.2f, 0.5f, 0.1f, 0.9f, 0.1f, 1.5f, 0.5f, 0.5f, 0.45f, 0.5505f, 0.5f};
            uint8_t st[4];
            CHECK_RESULT(rad_bake_probe_test(bb, 4, q, 0.1f, 0, st), RAD_OK);
            CHECK(st[0] == RAD_PROBE_INSIDE && st[1] == RAD_PROBE_FREE && st[2] == RAD_PROBE_OUT_OF_BOUNDS &&
                  st[3] == RAD_PROBE_ON_SURFACE, "%d %d %d %d", st[0], st[1], st[2], st[3]);
        }
    }
    TEST_END();

    TEST_BEGIN("probes: interpolation ignores a probe behind a wall; all hidden: the nearest");
    {
        rad_test_geo g;
        rad_material m;
        const double wlo[3] = {0.48, 0.0, 0.0}, whi[3] = {0.52, 1.0, 1.0};
        memset(&g, 0, sizeof g);
        memset(&m, 0, sizeof m);
        m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.5f;
        rad_test_geo_box(&g, lo, hi, 1, 0);
        rad_test_geo_box(&g, wlo, whi, 0, 0);
        walled = rad_test_geo_scene(&g, &m, 1, &hooks, &r);
        rad_test_geo_free(&g);
        if (walled) wb = probes_bake(walled, &hooks, 200);
        CHECK(wb != NULL, "walled bake");
    }
    if (wb) {
        const float pp[6] = {0.25f, 0.5f, 0.5f, 0.75f, 0.5f, 0.5f};
        const float q[3 * 3] = {0.45f, 0.5f, 0.5f, 0.49f, 0.5f, 0.5f, 0.55f, 0.52f, 0.5f};
        const float qn[3 * 3] = {1, 0, 0, 0, 1, 0, -1, 0, 0};
        float coeffs[2 * 27], out[9];
        memset(&pd, 0, sizeof pd);
        pd.bake = wb;
        pd.positions = pp;
        pd.count = 2;
        pd.rays = 16;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_OK);
        if (pr) {
            /* uniform irradiance 1 at probe 0, 100 at probe 1: L00 = E / (pi Y00) */
            memset(coeffs, 0, sizeof coeffs);
            coeffs[0] = coeffs[1] = coeffs[2] = (float)(1.0 / (3.14159265358979 * 0.282094791773878));
            coeffs[27] = coeffs[28] = coeffs[29] = (float)(100.0 / (3.14159265358979 * 0.282094791773878));
            CHECK_RESULT(rad_probes_interpolate(pr, coeffs, 54, 3, q, qn, out), RAD_OK);
            printf("  beside the wall at x = 0.45: %.5g (probe 0 is 1, probe 1 behind the wall 100); x = 0.55: %.5g; inside the wall: %.5g\n",
                   out[0], out[6], out[3]);
            CHECK_REL(out[0], 1.0, 1e-5);
            CHECK_REL(out[6], 100.0, 1e-5);
            CHECK_REL(out[3], 1.0, 1e-5); /* x = 0.5: inside the wall: both hidden; probe 0 is the nearer */
            rad_probes_destroy(pr);
            pr = NULL;
        }
        {
            /* the same probes in the room without the wall mix: the test above can fail */
            rad_probes *pr2 = NULL;
            pd.bake = b;
            if (b && rad_probes_create(&pd, &pr2) == RAD_OK) {
                CHECK_RESULT(rad_probes_interpolate(pr2, coeffs, 54, 1, q, qn, out), RAD_OK);
                printf("  without the wall at x = 0.45: %.5g\n", out[0]);
                CHECK(out[0] > 10.0f, "%g", out[0]);
            }
            rad_probes_destroy(pr2);
        }
    }
    TEST_END();

    TEST_BEGIN("probes: bad input is refused");
    if (bb) {
        const float outside[3] = {2.0f, 0.5f, 0.5f}, inside[3] = {0.45f, 0.2f, 0.5f}, ok[3] = {0.1f, 0.9f, 0.1f};
        const float nanp[3] = {NAN, 0.5f, 0.5f};
        float coeffs[27], *v, e[3];
        const float zero[3] = {0, 0, 0};
        memset(&pd, 0, sizeof pd);
        CHECK_RESULT(rad_probes_create(NULL, &pr), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_INVALID_ARGUMENT); /* no bake */
        pd.bake = bb;
        pd.count = 1;
        pd.positions = outside;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_INVALID_ARGUMENT);
        pd.positions = inside;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_INVALID_ARGUMENT);
        pd.positions = nanp;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_NONFINITE);
        pd.positions = ok;
        pd.basis = 7;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_INVALID_ARGUMENT);
        pd.basis = 0;
        pd.rays = 2000000;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_INVALID_ARGUMENT);
        pd.rays = 64;
        pd.positions = NULL;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_INVALID_ARGUMENT); /* count without positions */
        pd.count = 0;
        pd.spacing = 0.001f;
        pd.max_probes = 100;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_ERROR_LIMIT);
        CHECK(pr == NULL, "no set on failure");
        pd.spacing = 0.0f;
        pd.positions = ok;
        pd.count = 1;
        CHECK_RESULT(rad_probes_create(&pd, &pr), RAD_OK);
        rad_bake_get_info(bb, &info);
        v = probes_values(info.patch_count, 1.0f);
        if (pr && v) {
            CHECK_RESULT(rad_probes_update(pr, v, 3 * (size_t)info.patch_count - 3, coeffs, 27), RAD_ERROR_SIZE_MISMATCH);
            CHECK_RESULT(rad_probes_update(pr, v, 3 * (size_t)info.patch_count, coeffs, 26), RAD_ERROR_SIZE_MISMATCH);
            v[5] = NAN;
            CHECK_RESULT(rad_probes_update(pr, v, 3 * (size_t)info.patch_count, coeffs, 27), RAD_ERROR_NONFINITE);
            CHECK_RESULT(rad_probes_interpolate(pr, coeffs, 27, 1, ok, zero, e), RAD_ERROR_INVALID_ARGUMENT);
            CHECK_RESULT(rad_probe_irradiance(RAD_PROBE_SH2, coeffs, zero, e), RAD_ERROR_INVALID_ARGUMENT);
            CHECK_RESULT(rad_probe_irradiance(9, coeffs, ok, e), RAD_ERROR_INVALID_ARGUMENT);
        }
        free(v);
        rad_probes_destroy(pr);
        pr = NULL;
    }
    TEST_END();

    /* rad relight --probe's direct light: a probe in free space is often in a penumbra (the
     * Cornell box's centre is, beside the tall block); the emitters' shadow fraction weights each
     * sample by its kernel, so a tilted receiver whose near half of the emitter is hidden gets
     * the exact value, not the unweighted visible area times the whole emitter's. */
    TEST_BEGIN("probes: direct light in a penumbra = the exact value of the visible half of the emitter");
    {
        rad_test_geo g1, g2;
        rad_material mats[2];
        rad_scene *s1, *s2;
        rad_result r1, r2;
        rad_direct_desc dd;
        const double eo[3] = {-1, -1, 1}, eu[3] = {0, 2, 0}, ev[3] = {2, 0, 0}; /* emitter, facing -z */
        const double ho[3] = {0, -1, 1}, hv[3] = {1, 0, 0};                      /* its x > 0 half */
        const double oo[3] = {-5, -5, 0.5}, ou[3] = {0, 10, 0}, ov[3] = {5, 0, 0}; /* blocker, x < 0 */
        const float x[3] = {0, 0, 0}, n[3] = {0.8660254f, 0.0f, 0.5f};
        float e1[3] = {0, 0, 0}, e2[3] = {0, 0, 0};
        memset(&g1, 0, sizeof g1);
        memset(&g2, 0, sizeof g2);
        memset(mats, 0, sizeof mats);
        mats[0].emission[0] = mats[0].emission[1] = mats[0].emission[2] = 1.0f;
        mats[1].albedo[0] = mats[1].albedo[1] = mats[1].albedo[2] = 0.5f;
        rad_test_geo_para(&g1, eo, eu, ev, 0);
        rad_test_geo_para(&g1, oo, ou, ov, 1);
        rad_test_geo_para(&g2, ho, eu, hv, 0);
        s1 = rad_test_geo_scene(&g1, mats, 2, &hooks, &r1);
        s2 = rad_test_geo_scene(&g2, mats, 2, &hooks, &r2);
        CHECK(s1 && s2, "scenes: %s %s", rad_result_string(r1), rad_result_string(r2));
        if (s1 && s2) {
            memset(&dd, 0, sizeof dd);
            dd.emitter_samples = 4096;
            dd.visibility = RAD_VISIBILITY_BVH;
            CHECK_RESULT(rad_scene_direct_at(s1, &dd, 1, x, n, 7u, e1), RAD_OK);
            dd.visibility = RAD_VISIBILITY_NONE; /* exact: pi L F(x -> the half) */
            CHECK_RESULT(rad_scene_direct_at(s2, &dd, 1, x, n, 7u, e2), RAD_OK);
            printf("  behind the blocker's edge, normal tilted 60 deg: %.6f, exact %.6f (%.2e)\n", e1[0], e2[0],
                   e1[0] / e2[0] - 1.0);
            CHECK(e2[0] > 0.1f && fabs(e1[0] / e2[0] - 1.0) < 3e-3, "%g vs %g", e1[0], e2[0]);
        }
        rad_scene_destroy(s1);
        rad_scene_destroy(s2);
        rad_test_geo_free(&g1);
        rad_test_geo_free(&g2);
    }
    TEST_END();

    rad_bake_destroy(b);
    rad_bake_destroy(bb);
    rad_bake_destroy(wb);
    rad_bake_destroy(cb);
    rad_scene_destroy(room);
    rad_scene_destroy(blocks);
    rad_scene_destroy(walled);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
