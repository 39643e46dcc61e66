/* test_output_transfer.c - the precomputed output transfer (rad/output_transfer.c): a closed room
 * with uniform patch values (every ray hits, the gather is a convex combination: E = albedo E0
 * exactly, every row sums to the albedo, pruned or 16-bit too), the transfer against
 * rad_bake_final_gather with the same rays and seed in the Cornell box (float rounding), rows
 * sorted and merged, pruning's error against the unpruned transfer, bad input. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static rad_bake *ot_bake(rad_scene *s, const rad_hooks *hooks, uint32_t patches)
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

/* count points on the scene's kept triangles (hashed barycentrics) with their normals */
static void ot_surface_points(const rad_scene *s, size_t count, float *pos, float *nrm)
{
    rad_scene_info si;
    size_t i;
    rad_scene_get_info(s, &si);
    for (i = 0; i < count; ++i) {
        uint32_t h = (uint32_t)(i * 2654435761u + 12345u), tri;
        float v[9], n[3], u, w;
        int k;
        h ^= h >> 15, h *= 0x2c1b3c6du, h ^= h >> 12;
        tri = (uint32_t)(h % si.triangle_count);
        rad_scene_get_triangle(s, tri, v, n, NULL);
        u = (float)((h >> 8) & 0xffu) / 300.0f + 0.05f;
        w = (float)((h >> 16) & 0xffu) / 300.0f + 0.05f;
        if (u + w > 0.95f) u = 0.95f - u, w = 0.95f - w;
        if (u < 0.0f) u = 0.02f;
        if (w < 0.0f) w = 0.02f;
        for (k = 0; k < 3; ++k) {
            pos[3 * i + (size_t)k] = v[k] + u * (v[3 + k] - v[k]) + w * (v[6 + k] - v[k]);
            nrm[3 * i + (size_t)k] = n[k];
        }
    }
}

int main(void)
{
    rad_hooks hooks;
    int threads = rad_threads_count();
    rad_result r;
    rad_scene *room = NULL;
    rad_bake *b = NULL, *cb = NULL;
    rad_bake_info info;
    rad_output_transfer_desc od;
    rad_output_transfer *t = NULL;
    rad_output_transfer_info oi;
    rad_cli_scene cs;
    char err[256];
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&cs, 0, sizeof cs);

    room = rad_test_room_scene(0.6f, &hooks, &r);
    if (room) b = ot_bake(room, &hooks, 200);

    TEST_BEGIN("output transfer: closed room, uniform E0: E = albedo E0 at every receiver, rows sum to the albedo "
               "(float, pruned, int16)");
    CHECK(b != NULL, "room bake");
    if (b) {
        enum { NR = 64 };
        float pos[3 * NR], nrm[3 * NR], *v, y[3 * NR], wts[3 * 2048];
        uint32_t idx[2048];
        size_t n, i, m, z, cfg;
        rad_bake_get_info(b, &info);
        n = info.patch_count;
        v = (float *)malloc(3 * n * sizeof *v);
        for (i = 0; v && i < 3 * n; ++i) v[i] = 2.0f;
        ot_surface_points(rad_bake_scene(b), NR, pos, nrm);
        for (cfg = 0; v && cfg < 3; ++cfg) {
            double worst = 0.0, worst_sum = 0.0;
            int sorted = 1;
            memset(&od, 0, sizeof od);
            od.bake = b;
            od.positions = pos;
            od.normals = nrm;
            od.count = NR;
            od.rays = 64;
            od.prune = cfg == 1 ? 0.02f : 0.0f;
            od.format = cfg == 2 ? RAD_OUTPUT_TRANSFER_I16 : RAD_OUTPUT_TRANSFER_F32;
            CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
            if (!t) continue;
            CHECK_RESULT(rad_output_transfer_get_info(t, &oi), RAD_OK);
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 3 * NR), RAD_OK);
            for (i = 0; i < 3 * NR; ++i)
                if (fabs(y[i] - 1.2) > worst) worst = fabs(y[i] - 1.2);
            for (i = 0; i < NR; ++i) {
                double s[3] = {0, 0, 0};
                int c;
                if (rad_output_transfer_get_row(t, i, NULL, NULL, 0, &m) != RAD_OK || m > 2048) {
                    CHECK(0, "row %zu size", i);
                    continue;
                }
                CHECK_RESULT(rad_output_transfer_get_row(t, i, idx, wts, 2048, &m), RAD_OK);
                for (z = 0; z < m; ++z) {
                    if (z && idx[z] <= idx[z - 1]) sorted = 0; /* ascending, so merged */
                    for (c = 0; c < 3; ++c) s[c] += wts[3 * z + (size_t)c];
                }
                for (c = 0; c < 3; ++c)
                    if (fabs(s[c] - 0.6) > worst_sum) worst_sum = fabs(s[c] - 0.6);
            }
            printf("  %s: %llu non-zeros (%.1f per receiver), %.0f bytes per receiver, pruned %llu (%.2e of |w|); "
                   "worst |E - 1.2| %.2e, worst |row sum - 0.6| %.2e\n",
                   cfg == 0 ? "float" : cfg == 1 ? "prune 0.02" : "int16", (unsigned long long)oi.nonzeros,
                   (double)oi.nonzeros / NR, oi.bytes_per_receiver, (unsigned long long)oi.pruned, oi.pruned_weight, worst,
                   worst_sum);
            CHECK(oi.receivers == NR && oi.patches == n && oi.rays == 64, "info");
            CHECK(sorted, "rows ascending without duplicates");
            CHECK(worst < (cfg == 2 ? 2e-4 : 1e-5), "cfg %zu: worst %.3g", cfg, worst);
            CHECK(worst_sum < (cfg == 2 ? 1e-4 : 5e-6), "cfg %zu: row sums %.3g", cfg, worst_sum);
            CHECK(cfg != 1 || oi.pruned > 0, "prune 0.02 dropped nothing");
            CHECK(cfg == 1 || oi.pruned == 0, "pruned without prune");
            CHECK(oi.bytes > oi.nonzeros * (cfg == 2 ? 10u : 16u), "bytes %llu", (unsigned long long)oi.bytes);
            rad_output_transfer_destroy(t);
            t = NULL;
        }
        free(v);
    }
    TEST_END();

    TEST_BEGIN("output transfer: Cornell box surface points: T v = rad_bake_final_gather(v) with the same rays and seed; "
               "pruning and int16 against it");
    if (rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err) == RAD_OK) {
        cb = ot_bake(cs.scene, &hooks, 600);
        CHECK(cb != NULL, "cornell bake");
    } else {
        CHECK(0, "cornell: %s", err);
    }
    if (cb) {
        enum { NR = 200 };
        float *v, pos[3 * NR], nrm[3 * NR], fgo[3 * NR], y[3 * NR], yp[3 * NR];
        rad_final_gather_desc fg;
        size_t n, i, cfg;
        double worst = 0.0;
        rad_bake_get_info(cb, &info);
        n = info.patch_count;
        v = (float *)malloc(3 * n * sizeof *v);
        /* patch values with structure: a hash per patch and channel, in [0.5, 10.5] */
        for (i = 0; v && i < 3 * n; ++i) {
            uint32_t h = (uint32_t)i * 2654435761u;
            h ^= h >> 13, h *= 0x5bd1e995u, h ^= h >> 15;
            v[i] = 0.5f + (float)(h % 1000u) / 100.0f;
        }
        ot_surface_points(rad_bake_scene(cb), NR, pos, nrm);
        memset(&od, 0, sizeof od);
        od.bake = cb;
        od.positions = pos;
        od.normals = nrm;
        od.count = NR;
        od.rays = 400;
        od.seed = 9;
        od.reference = v;
        memset(&fg, 0, sizeof fg);
        fg.rays = 400;
        fg.seed = 9;
        if (v) {
            CHECK_RESULT(rad_bake_final_gather(cb, &fg, NR, pos, nrm, v, 3 * n, fgo), RAD_OK);
            CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
        }
        if (t) {
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 3 * NR), RAD_OK);
            rad_output_transfer_get_info(t, &oi);
            for (i = 0; i < 3 * NR; ++i) {
                double d = fabs(y[i] - fgo[i]) / (fabs(fgo[i]) + 1e-3);
                if (d > worst) worst = d;
            }
            printf("  %d receivers, 400 rays: worst relative difference %.2e; %.1f non-zeros, %.0f bytes per receiver\n",
                   NR, worst, (double)oi.nonzeros / NR, oi.bytes_per_receiver);
            CHECK(worst < 2e-5, "%.3g", worst);
            CHECK(oi.pruned == 0 && oi.pruned_weight == 0.0, "nothing pruned by default");
            rad_output_transfer_destroy(t);
            t = NULL;
        }
        /* the interpolating gather precomputed: its rows are rad_bake_gather's weights */
        od.gather = RAD_OUTPUT_GATHER_INTERP;
        if (v) CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
        if (t) {
            worst = 0.0;
            CHECK_RESULT(rad_bake_gather(cb, NR, pos, nrm, v, fgo), RAD_OK);
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 3 * NR), RAD_OK);
            rad_output_transfer_get_info(t, &oi);
            for (i = 0; i < 3 * NR; ++i) {
                double d = fabs(y[i] - fgo[i]) / (fabs(fgo[i]) + 1e-3);
                if (d > worst) worst = d;
            }
            printf("  interpolating gather as a transfer: worst relative difference to rad_bake_gather %.2e; %.1f non-zeros, "
                   "%.0f bytes per receiver\n", worst, (double)oi.nonzeros / NR, oi.bytes_per_receiver);
            CHECK(worst < 2e-5, "%.3g", worst);
            CHECK(oi.rays == 0 && oi.gather == RAD_OUTPUT_GATHER_INTERP, "interp info");
            rad_output_transfer_destroy(t);
            t = NULL;
            CHECK_RESULT(rad_bake_final_gather(cb, &fg, NR, pos, nrm, v, 3 * n, fgo), RAD_OK);
        }
        od.gather = RAD_OUTPUT_GATHER_FINAL;
        /* lightmap texels as receivers (rad_lightmap_eval_desc.transfer): the same as the
         * lightmap's own final gather with the same rays and seed */
        if (v) {
            rad_lightmap_desc ld;
            rad_lightmap *lm = NULL;
            rad_lightmap_info li;
            memset(&ld, 0, sizeof ld);
            ld.scene = rad_bake_scene(cb);
            ld.size = 48;
            ld.hooks = hooks;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
            if (lm && rad_lightmap_get_info(lm, &li) == RAD_OK) {
                size_t nt = (size_t)li.width * li.height, nc = 0, q;
                float *tp = (float *)malloc(3 * nt * sizeof *tp), *tn = (float *)malloc(3 * nt * sizeof *tn);
                float *a0 = (float *)malloc(3 * nt * sizeof *a0), *a1 = (float *)malloc(3 * nt * sizeof *a1);
                uint32_t *tt = (uint32_t *)malloc(nt * sizeof *tt);
                rad_lightmap_eval_desc ed;
                double lw = 0.0;
                if (tp && tn && a0 && a1 && tt && rad_lightmap_get_texels(lm, tp, tn, tt, nt) == RAD_OK) {
                    for (q = 0; q < nt; ++q)
                        if (tt[q] != UINT32_MAX) {
                            memmove(tp + 3 * nc, tp + 3 * q, 3 * sizeof *tp);
                            memmove(tn + 3 * nc, tn + 3 * q, 3 * sizeof *tn);
                            nc++;
                        }
                    od.positions = tp;
                    od.normals = tn;
                    od.count = nc;
                    od.rays = 64;
                    od.seed = 3;
                    CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
                    memset(&ed, 0, sizeof ed);
                    ed.patch_values = v;
                    ed.patch_values_count = 3 * n;
                    ed.gather = RAD_LIGHTMAP_GATHER_FINAL;
                    ed.final_gather.rays = 64;
                    ed.final_gather.seed = 3;
                    CHECK_RESULT(rad_lightmap_evaluate(lm, cb, &ed, a0, 3 * nt), RAD_OK);
                    ed.transfer = t;
                    CHECK_RESULT(rad_lightmap_evaluate(lm, cb, &ed, a1, 3 * nt), RAD_OK);
                    for (q = 0; q < 3 * nt; ++q) {
                        double dd = fabs(a1[q] - a0[q]) / (fabs(a0[q]) + 1e-3);
                        if (dd > lw) lw = dd;
                    }
                    printf("  %zu lightmap texels as receivers, 64 rays: worst relative difference to the lightmap's "
                           "final gather %.2e\n", nc, lw);
                    CHECK(nc > 100 && lw < 2e-5, "%zu texels, %.3g", nc, lw);
                    if (t) {
                        rad_lightmap *lm2 = NULL;
                        ld.size = 32; /* other texels: the transfer does not fit them */
                        if (rad_lightmap_create(&ld, &lm2) == RAD_OK) {
                            rad_lightmap_info l2;
                            rad_lightmap_get_info(lm2, &l2);
                            CHECK_RESULT(rad_lightmap_evaluate(lm2, cb, &ed, a1, 3 * (size_t)l2.width * l2.height),
                                         RAD_ERROR_SIZE_MISMATCH);
                        }
                        rad_lightmap_destroy(lm2);
                    }
                    rad_output_transfer_destroy(t);
                    t = NULL;
                    od.positions = pos;
                    od.normals = nrm;
                    od.count = NR;
                    od.rays = 400;
                    od.seed = 9;
                }
                free(tp);
                free(tn);
                free(a0);
                free(a1);
                free(tt);
            }
            rad_lightmap_destroy(lm);
        }
        for (cfg = 0; v && cfg < 2; ++cfg) {
            double e;
            od.prune = cfg == 0 ? 0.01f : 0.0f;
            od.format = cfg == 0 ? RAD_OUTPUT_TRANSFER_F32 : RAD_OUTPUT_TRANSFER_I16;
            CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
            if (!t) continue;
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, yp, 3 * NR), RAD_OK);
            rad_output_transfer_get_info(t, &oi);
            e = rad_test_rel_rms_f(yp, fgo, 3 * NR);
            printf("  %s: relative RMS against the final gather %.2e; %.1f non-zeros, %.0f bytes per receiver\n",
                   cfg == 0 ? "prune 0.01" : "int16", e, (double)oi.nonzeros / NR, oi.bytes_per_receiver);
            CHECK(e < (cfg == 0 ? 0.02 : 1e-4), "%.3g", e);
            CHECK(cfg != 0 || oi.nonzeros < (uint64_t)NR * 1000u, "pruned rows");
            rad_output_transfer_destroy(t);
            t = NULL;
        }
        free(v);
    }
    TEST_END();

    TEST_BEGIN("output transfer: an open floor: receivers facing the sky get empty rows and 0, the rest their floor");
    {
        const double o[3] = {0, 0, 0}, u[3] = {0, 0, 1}, w[3] = {1, 0, 0};
        rad_test_geo g;
        rad_material mat;
        rad_scene *fs = NULL;
        rad_bake *fb = NULL;
        memset(&g, 0, sizeof g);
        memset(&mat, 0, sizeof mat);
        mat.albedo[0] = mat.albedo[1] = mat.albedo[2] = 0.5f;
        rad_test_geo_grid(&g, o, u, w, 4, 4, 0); /* y = 0, facing +y */
        fs = rad_test_geo_scene(&g, &mat, 1, &hooks, &r);
        rad_test_geo_free(&g);
        if (fs) fb = ot_bake(fs, &hooks, 64);
        CHECK(fb != NULL, "floor bake");
        if (fb) {
            /* 64 receivers over the floor, every 64th batch of 64 in one build block: facing up
             * (all rays leave), and one facing down from above (rays hit the floor) */
            enum { NR = 130 };
            float pos[3 * NR], nrm[3 * NR], y[3 * NR], *v;
            size_t n, i, m, empty = 0;
            rad_bake_get_info(fb, &info);
            n = info.patch_count;
            v = (float *)malloc(3 * n * sizeof *v);
            for (i = 0; v && i < 3 * n; ++i) v[i] = 4.0f;
            for (i = 0; i < NR; ++i) {
                int down = i == NR - 1;
                pos[3 * i] = 0.1f + 0.8f * (float)(i % 11) / 10.0f;
                pos[3 * i + 1] = down ? 0.3f : 0.0f;
                pos[3 * i + 2] = 0.1f + 0.8f * (float)(i % 7) / 6.0f;
                nrm[3 * i] = nrm[3 * i + 2] = 0.0f;
                nrm[3 * i + 1] = down ? -1.0f : 1.0f;
            }
            memset(&od, 0, sizeof od);
            od.bake = fb;
            od.positions = pos;
            od.normals = nrm;
            od.count = NR;
            od.rays = 32;
            CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
            if (t && v) {
                CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 3 * NR), RAD_OK);
                for (i = 0; i + 1 < NR; ++i) {
                    rad_output_transfer_get_row(t, i, NULL, NULL, 0, &m);
                    empty += m == 0;
                    CHECK(y[3 * i] == 0.0f && y[3 * i + 2] == 0.0f, "receiver %zu facing the sky: %g", i, y[3 * i]);
                }
                CHECK(empty == NR - 1, "%zu empty rows", empty);
                /* from 0.3 above a unit floor, facing it: most rays hit it, each gives 0.5 * 4 */
                CHECK(y[3 * (NR - 1)] > 0.5f && y[3 * (NR - 1)] <= 2.0f + 1e-5f, "facing the floor: %g", y[3 * (NR - 1)]);
            }
            rad_output_transfer_destroy(t);
            t = NULL;
            free(v);
        }
        rad_bake_destroy(fb);
        rad_scene_destroy(fs);
    }
    TEST_END();

    TEST_BEGIN("output transfer: bad input is refused");
    if (b) {
        float pos[6] = {0.5f, 0.0f, 0.5f, 0.5f, 1.0f, 0.5f}, nrm[6] = {0, 1, 0, 0, -1, 0}, y[6], *v;
        size_t n;
        rad_bake_get_info(b, &info);
        n = info.patch_count;
        v = (float *)calloc(3 * n, sizeof *v);
        memset(&od, 0, sizeof od);
        od.bake = b;
        od.positions = pos;
        od.normals = nrm;
        od.count = 2;
        od.rays = 16;
        CHECK_RESULT(rad_output_transfer_create(NULL, &t), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad_output_transfer_create(&od, NULL), RAD_ERROR_INVALID_ARGUMENT);
        od.count = 0;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.count = 2;
        od.positions = NULL;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.positions = pos;
        od.bake = NULL;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.bake = b;
        pos[4] = NAN;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_NONFINITE);
        pos[4] = 1.0f;
        nrm[3] = nrm[4] = nrm[5] = 0.0f;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        nrm[4] = -1.0f;
        od.prune = 1.0f;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.prune = NAN;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.prune = -0.1f;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.prune = 0.0f;
        od.format = 7;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.format = 0;
        od.gather = 2;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.gather = 0;
        od.rays = 1048577u;
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_ERROR_INVALID_ARGUMENT);
        od.rays = 16;
        CHECK(t == NULL, "no transfer on failure");
        CHECK_RESULT(rad_output_transfer_create(&od, &t), RAD_OK);
        if (t && v) {
            size_t m;
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n - 3, y, 6), RAD_ERROR_SIZE_MISMATCH);
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 3), RAD_ERROR_SIZE_MISMATCH);
            CHECK_RESULT(rad_output_transfer_evaluate(t, NULL, 3 * n, y, 6), RAD_ERROR_INVALID_ARGUMENT);
            CHECK_RESULT(rad_output_transfer_evaluate(NULL, v, 3 * n, y, 6), RAD_ERROR_INVALID_ARGUMENT);
            v[4] = INFINITY;
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 6), RAD_ERROR_NONFINITE);
            v[4] = 0.0f;
            CHECK_RESULT(rad_output_transfer_evaluate(t, v, 3 * n, y, 6), RAD_OK);
            CHECK(y[0] == 0.0f && y[5] == 0.0f, "zero light gives zero");
            CHECK_RESULT(rad_output_transfer_get_row(t, 2, NULL, NULL, 0, &m), RAD_ERROR_INVALID_ARGUMENT);
            CHECK_RESULT(rad_output_transfer_get_info(t, NULL), RAD_ERROR_INVALID_ARGUMENT);
        }
        rad_output_transfer_destroy(t);
        t = NULL;
        rad_output_transfer_destroy(NULL);
        free(v);
    }
    TEST_END();

    rad_bake_destroy(b);
    rad_bake_destroy(cb);
    rad_scene_destroy(room);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
