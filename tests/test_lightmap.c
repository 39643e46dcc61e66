/* test_lightmap.c - rad_lightmap: the automatic atlas (charts never overlap, every triangle's UVs
 * lie in its chart inside the gutter, a texel size is honoured as an isometry, every point of a
 * triangle falls in a covered texel), the receivers (on their triangle, within the texel), the
 * dilation (no black seams: bilinear fetches at chart borders equal the gather at those points),
 * a closed room with uniform patch values gives a uniform lightmap (interpolating and final
 * gather), texel values equal rad_bake_gather and rad_scene_direct_at at the receivers, caller
 * UVs (mapping through rad_scene_get_triangle_source, bad indices), the scene's own UVs
 * (rad_scene_desc.uvs: the default layout), and bad input. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static double lm_rand(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (*s >> 8) / 16777216.0;
}

/* The checks of the layout on any lightmap: charts disjoint and inside the atlas, each
 * triangle's UVs in its chart's inner rectangle, random points of every triangle in a covered
 * texel of the same chart, receivers on their triangle and within the texel. Returns the
 * number of problems (printed). iso_tol: the largest change of an edge's length in texels
 * against its length / texel (0 for coplanar charts, 1 - chart_cos for curved ones). */
static int lm_check_layout(const rad_lightmap *lm, const rad_scene *sc, double iso_tol)
{
    rad_lightmap_info info;
    rad_lightmap_chart *ch = NULL;
    size_t nch = 0, i, j, ntex;
    float *uv, *tp, *tn;
    uint32_t *tc, *tt, seed = 7u, pad;
    int bad = 0, k;
    double worst_iso = 0.0, worst_rec = 0.0, worst_plane = 0.0;
    rad_lightmap_get_info(lm, &info);
    pad = info.gutter / 2;
    rad_lightmap_get_charts(lm, NULL, 0, &nch);
    ch = (rad_lightmap_chart *)malloc((nch ? nch : 1) * sizeof *ch);
    uv = (float *)malloc(6 * (size_t)info.triangle_count * sizeof(float));
    tc = (uint32_t *)malloc((size_t)info.triangle_count * sizeof(uint32_t));
    ntex = (size_t)info.width * info.height;
    tp = (float *)malloc(3 * ntex * sizeof(float));
    tn = (float *)malloc(3 * ntex * sizeof(float));
    tt = (uint32_t *)malloc(ntex * sizeof(uint32_t));
    if (!ch || !uv || !tc || !tp || !tn || !tt) {
        printf("  out of memory\n");
        return 1;
    }
    CHECK_RESULT(rad_lightmap_get_charts(lm, ch, nch, &nch), RAD_OK);
    CHECK_RESULT(rad_lightmap_get_triangles(lm, uv, tc, info.triangle_count), RAD_OK);
    CHECK_RESULT(rad_lightmap_get_texels(lm, tp, tn, tt, ntex), RAD_OK);
    for (i = 0; i < nch; ++i) {
        if (ch[i].x + ch[i].width > info.width || ch[i].y + ch[i].height > info.height) {
            if (bad++ < 5) printf("  chart %zu outside the %ux%u atlas\n", i, info.width, info.height);
        }
        for (j = i + 1; j < nch; ++j)
            if (ch[i].x < ch[j].x + ch[j].width && ch[j].x < ch[i].x + ch[i].width && ch[i].y < ch[j].y + ch[j].height &&
                ch[j].y < ch[i].y + ch[i].height) {
                if (bad++ < 5) printf("  charts %zu and %zu overlap\n", i, j);
            }
    }
    for (i = 0; i < info.triangle_count; ++i) {
        const rad_lightmap_chart *c = tc[i] < nch ? ch + tc[i] : NULL;
        float v[9], n[3];
        if (!c) {
            if (bad++ < 5) printf("  triangle %zu: chart %u of %zu\n", i, tc[i], nch);
            continue;
        }
        rad_scene_get_triangle(sc, (uint32_t)i, v, n, NULL);
        for (k = 0; k < 3; ++k) {
            double x = uv[6 * i + 2 * (size_t)k] * (double)info.width, y = uv[6 * i + 2 * (size_t)k + 1] * (double)info.height;
            if (!(x >= c->x + pad - 1e-3 && x <= c->x + c->width - pad + 1e-3 && y >= c->y + pad - 1e-3 &&
                  y <= c->y + c->height - pad + 1e-3)) {
                if (bad++ < 5) printf("  triangle %zu corner %d at (%g, %g) outside its chart's inner rectangle\n", i, k, x, y);
            }
        }
        {
            /* a chart's projection keeps lengths in its plane: |uv edge| * W = |edge| / texel */
            for (k = 0; k < 3; ++k) {
                int k1 = (k + 1) % 3;
                double du = (uv[6 * i + 2 * (size_t)k1] - uv[6 * i + 2 * (size_t)k]) * (double)info.width;
                double dv = (uv[6 * i + 2 * (size_t)k1 + 1] - uv[6 * i + 2 * (size_t)k + 1]) * (double)info.height;
                double dx = v[3 * k1] - v[3 * k], dy = v[3 * k1 + 1] - v[3 * k + 1], dz = v[3 * k1 + 2] - v[3 * k + 2];
                double lt = sqrt(du * du + dv * dv), lw = sqrt(dx * dx + dy * dy + dz * dz) / info.texel_size;
                if (lw > 1.0 && fabs(lt / lw - 1.0) > worst_iso) worst_iso = fabs(lt / lw - 1.0);
            }
        }
        for (j = 0; j < 16; ++j) {
            /* conservative: any point of the triangle lies in a covered texel of its chart */
            double a = lm_rand(&seed), b = lm_rand(&seed), x, y;
            size_t tx, ty;
            uint32_t t;
            if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
            x = ((1 - a - b) * uv[6 * i] + a * uv[6 * i + 2] + b * uv[6 * i + 4]) * info.width;
            y = ((1 - a - b) * uv[6 * i + 1] + a * uv[6 * i + 3] + b * uv[6 * i + 5]) * info.height;
            tx = (size_t)x, ty = (size_t)y;
            if (tx >= info.width || ty >= info.height) {
                if (bad++ < 5) printf("  triangle %zu: point outside the atlas\n", i);
                continue;
            }
            t = tt[ty * info.width + tx];
            if (t == UINT32_MAX || tc[t] != tc[i]) {
                if (bad++ < 5) printf("  triangle %zu: texel (%zu, %zu) under it not covered by its chart\n", i, tx, ty);
            }
        }
    }
    {
        /* receivers: on their triangle's plane (within the offset), within the texel they serve */
        uint64_t covered = 0;
        for (i = 0; i < ntex; ++i) {
            float v[9], n[3];
            double d, e1[3], e2[3], q[3], a11, a12, a22, b1, b2, det, l1, l2, x, y, cx, cy;
            uint32_t t = tt[i];
            if (t == UINT32_MAX) continue;
            covered++;
            rad_scene_get_triangle(sc, t, v, n, NULL);
            for (k = 0; k < 3; ++k) {
                e1[k] = v[3 + k] - v[k];
                e2[k] = v[6 + k] - v[k];
                q[k] = tp[3 * i + (size_t)k] - v[k];
            }
            d = fabs(q[0] * n[0] + q[1] * n[1] + q[2] * n[2]);
            if (d > worst_plane) worst_plane = d;
            a11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
            a12 = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
            a22 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
            b1 = q[0] * e1[0] + q[1] * e1[1] + q[2] * e1[2];
            b2 = q[0] * e2[0] + q[1] * e2[1] + q[2] * e2[2];
            det = a11 * a22 - a12 * a12;
            l1 = (a22 * b1 - a12 * b2) / det;
            l2 = (a11 * b2 - a12 * b1) / det;
            x = ((1 - l1 - l2) * uv[6 * (size_t)t] + l1 * uv[6 * (size_t)t + 2] + l2 * uv[6 * (size_t)t + 4]) * info.width;
            y = ((1 - l1 - l2) * uv[6 * (size_t)t + 1] + l1 * uv[6 * (size_t)t + 3] + l2 * uv[6 * (size_t)t + 5]) * info.height;
            cx = (double)(i % info.width) + 0.5, cy = (double)(i / info.width) + 0.5;
            d = sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy));
            if (d > worst_rec) worst_rec = d;
            if (l1 < -1e-4 || l2 < -1e-4 || l1 + l2 > 1 + 1e-4) {
                if (bad++ < 5) printf("  texel %zu: receiver off its triangle (%g, %g)\n", i, l1, l2);
            }
        }
        if (covered != info.texels_covered) {
            bad++;
            printf("  %llu covered texels, info says %llu\n", (unsigned long long)covered, (unsigned long long)info.texels_covered);
        }
    }
    printf("  %ux%u texels, texel %.4g, %zu charts, %llu covered (%.1f %%); receivers <= %.3f texel from the centre, "
           "%.2g off the plane; texel isometry %.2g\n",
           info.width, info.height, info.texel_size, nch, (unsigned long long)info.texels_covered,
           100.0 * (double)info.texels_covered / (double)ntex, worst_rec, worst_plane, worst_iso);
    if (worst_rec > 0.7072) bad++, printf("  a receiver lies outside its texel's reach: %g\n", worst_rec);
    if (worst_iso > iso_tol + 1e-4) bad++, printf("  texel size not honoured: %g\n", worst_iso);
    free(ch);
    free(uv);
    free(tc);
    free(tp);
    free(tn);
    free(tt);
    return bad;
}

/* Scene UVs (rad_scene_desc.uvs): kept per kept triangle through the degenerate and duplicate
 * compaction, copied by the bake, used by rad_lightmap_create by default (the same texels as
 * the same UVs given in the desc), force_atlas, and bad input. */
static void test_scene_uvs(void)
{
    /* caller 0 is a line (degenerate), caller 2 repeats caller 1 (a later twin: dropped), so
     * kept 0 = caller 1 and kept 1 = caller 3 */
    static const float P[] = {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 2, 0, 0};
    static const uint32_t I[] = {0, 4, 1, 0, 3, 2, 0, 3, 2, 0, 2, 1};
    static const float UV[] = {0, 0, 1, 0, 1, 1, 0, 1, 0.5f, 0.5f};
    static const uint32_t UI[] = {4, 4, 4, 0, 3, 2, 4, 4, 4, 0, 2, 1};
    rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    rad_scene_desc sd;
    rad_scene *sc = NULL, *plain = NULL, *bad = NULL;
    rad_scene_info si;
    rad_lightmap_desc ld;
    rad_lightmap *lm = NULL, *lc = NULL;
    rad_lightmap_info li, lci;
    float uv[6];
    uint32_t badui[12];
    TEST_BEGIN("lightmap: scene UVs (rad_scene_desc) follow the kept triangles, are the default layout, equal the same caller UVs; bad ones refused");
    memset(&sd, 0, sizeof sd);
    sd.positions = P;
    sd.vertex_count = 5;
    sd.indices = I;
    sd.triangle_count = 4;
    sd.materials = &m;
    sd.material_count = 1;
    CHECK_RESULT(rad_scene_create(&sd, &plain), RAD_OK);
    sd.uvs = UV;
    sd.uv_count = 5;
    sd.uv_indices = UI;
    CHECK_RESULT(rad_scene_create(&sd, &sc), RAD_OK);
    if (sc && plain) {
        rad_scene_get_info(plain, &si);
        CHECK(si.has_uvs == 0, "a scene without UVs reports has_uvs %d", si.has_uvs);
        CHECK_RESULT(rad_scene_get_triangle_uvs(plain, 0, uv), RAD_ERROR_NOT_FOUND);
        rad_scene_get_info(sc, &si);
        CHECK(si.has_uvs == 1 && si.triangle_count == 2 && si.degenerate_triangles == 1 && si.duplicate_triangles == 1,
              "has_uvs %d, %zu kept, %zu degenerate, %zu duplicate", si.has_uvs, si.triangle_count, si.degenerate_triangles,
              si.duplicate_triangles);
        CHECK_RESULT(rad_scene_get_triangle_uvs(sc, 0, uv), RAD_OK);
        CHECK(uv[0] == 0 && uv[1] == 0 && uv[2] == 0 && uv[3] == 1 && uv[4] == 1 && uv[5] == 1, "kept 0: caller 1's UVs");
        CHECK_RESULT(rad_scene_get_triangle_uvs(sc, 1, uv), RAD_OK);
        CHECK(uv[0] == 0 && uv[1] == 0 && uv[2] == 1 && uv[3] == 1 && uv[4] == 1 && uv[5] == 0, "kept 1: caller 3's UVs");
        CHECK_RESULT(rad_scene_get_triangle_uvs(sc, 2, uv), RAD_ERROR_INVALID_ARGUMENT);

        /* the default layout: the scene's UVs; the same UVs as caller UVs give the same texels */
        memset(&ld, 0, sizeof ld);
        ld.scene = sc;
        ld.width = 16;
        ld.height = 8;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
        ld.scene = plain;
        ld.uvs = UV;
        ld.uv_count = 5;
        ld.uv_indices = UI;
        ld.uv_triangle_count = 4;
        CHECK_RESULT(rad_lightmap_create(&ld, &lc), RAD_OK);
        if (lm && lc) {
            float tp[128 * 3], tq[128 * 3];
            uint32_t tt[128], tu[128];
            rad_lightmap_get_info(lm, &li);
            rad_lightmap_get_info(lc, &lci);
            CHECK(li.uv_source == RAD_LIGHTMAP_UVS_SCENE && lci.uv_source == RAD_LIGHTMAP_UVS_DESC, "sources %u %u",
                  li.uv_source, lci.uv_source);
            CHECK(li.width == 16 && li.height == 8 && li.charts == 0 && li.texel_size == 0.0f && li.texels_covered == 128,
                  "%ux%u, %u charts, %llu covered", li.width, li.height, li.charts, (unsigned long long)li.texels_covered);
            rad_lightmap_get_texels(lm, tp, NULL, tt, 128);
            rad_lightmap_get_texels(lc, tq, NULL, tu, 128);
            CHECK(memcmp(tp, tq, sizeof tp) == 0 && memcmp(tt, tu, sizeof tt) == 0, "scene UVs and caller UVs differ");
        }
        rad_lightmap_destroy(lm);
        rad_lightmap_destroy(lc);
        lm = lc = NULL;
        /* caller UVs win over the scene's; force_atlas gives the atlas; both at once, or a
         * texel size with scene UVs, are contradictions */
        ld.scene = sc;
        CHECK_RESULT(rad_lightmap_create(&ld, &lc), RAD_OK);
        if (lc) rad_lightmap_get_info(lc, &lci);
        CHECK(lc && lci.uv_source == RAD_LIGHTMAP_UVS_DESC, "caller UVs on a scene with UVs");
        ld.force_atlas = 1;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
        ld.uvs = NULL;
        ld.uv_count = 0;
        ld.uv_indices = NULL;
        ld.uv_triangle_count = 0;
        ld.width = ld.height = 0;
        ld.size = 64;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
        if (lm) rad_lightmap_get_info(lm, &li);
        CHECK(lm && li.uv_source == RAD_LIGHTMAP_UVS_ATLAS && li.charts == 1 && li.texel_size > 0.0f,
              "force_atlas: source %u, %u charts", li.uv_source, li.charts);
        rad_lightmap_destroy(lm);
        rad_lightmap_destroy(lc);
        lm = lc = NULL;
        ld.force_atlas = 0;
        ld.size = 0;
        ld.texel_size = 0.1f;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
        ld.texel_size = 0.0f;

        /* the bake's copy of the scene keeps them */
        {
            rad_bake_desc bd;
            rad_bake *b = NULL;
            memset(&bd, 0, sizeof bd);
            bd.scene = sc;
            bd.voxel_size = 0.5f;
            CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
            if (b) {
                CHECK_RESULT(rad_scene_get_triangle_uvs(rad_bake_scene(b), 1, uv), RAD_OK);
                CHECK(uv[2] == 1 && uv[3] == 1 && uv[4] == 1 && uv[5] == 0, "the bake's scene: caller 3's UVs");
            }
            rad_bake_destroy(b);
        }
    }
    /* bad input: an index out of range, NaN and Inf, one array without the other; values outside
     * [0,1] are the scene's to keep and the lightmap's to refuse */
    memcpy(badui, UI, sizeof badui);
    badui[10] = 5;
    sd.uv_indices = badui;
    CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_BAD_INDEX);
    badui[10] = 2;
    badui[1] = 7; /* on the degenerate triangle: still an index into nothing */
    CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_BAD_INDEX);
    sd.uv_indices = UI;
    {
        float nanuv[10];
        memcpy(nanuv, UV, sizeof nanuv);
        sd.uvs = nanuv;
        nanuv[9] = NAN;
        CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_NONFINITE);
        nanuv[9] = INFINITY;
        CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_NONFINITE);
        nanuv[9] = 0.5f;
        nanuv[2] = 3.0f; /* UV 1: used by kept triangle 1 */
        CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_OK);
        if (bad) {
            memset(&ld, 0, sizeof ld);
            ld.scene = bad;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
            ld.force_atlas = 1;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
            rad_lightmap_destroy(lm);
            lm = NULL;
            rad_scene_destroy(bad);
            bad = NULL;
        }
        sd.uvs = UV;
    }
    sd.uv_indices = NULL;
    CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_INVALID_ARGUMENT);
    sd.uv_indices = UI;
    sd.uvs = NULL;
    CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_INVALID_ARGUMENT);
    sd.uvs = UV;
    sd.uv_count = 0;
    CHECK_RESULT(rad_scene_create(&sd, &bad), RAD_ERROR_INVALID_ARGUMENT);
    CHECK(bad == NULL, "nothing on failure");
    rad_scene_destroy(sc);
    rad_scene_destroy(plain);
    TEST_END();
}

int main(void)
{
    rad_hooks hooks;
    int threads = rad_threads_count();
    rad_cli_scene cs;
    char err[256];
    rad_lightmap_desc ld;
    rad_lightmap *lm = NULL;
    rad_lightmap_info li;
    rad_bake_desc bd;
    rad_bake *cb = NULL, *rb = NULL;
    rad_bake_info info;
    rad_scene *room = NULL;
    rad_result r;
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&cs, 0, sizeof cs);

    TEST_BEGIN("lightmap atlas: Cornell box at --lightmap-size 512 and at a texel size: charts disjoint, UVs inside, conservative");
    if (rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err) == RAD_OK) {
        memset(&ld, 0, sizeof ld);
        ld.scene = cs.scene;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
        if (lm) {
            rad_lightmap_get_info(lm, &li);
            CHECK(li.width == 512 && li.height == 512, "%ux%u", li.width, li.height);
            CHECK(li.charts >= 15 && li.charts <= 40, "%u charts (5 walls, a light, 2 blocks)", li.charts);
            /* the packing uses the square well: over half the texels carry light */
            CHECK((double)li.texels_covered > 0.5 * 512 * 512, "%llu", (unsigned long long)li.texels_covered);
            CHECK(lm_check_layout(lm, cs.scene, 0.0) == 0, "layout");
            rad_lightmap_destroy(lm);
            lm = NULL;
        }
        ld.texel_size = 10.0f;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
        if (lm) {
            rad_lightmap_get_info(lm, &li);
            CHECK(li.texel_size == 10.0f, "%g", li.texel_size);
            CHECK(lm_check_layout(lm, cs.scene, 0.0) == 0, "layout");
            rad_lightmap_destroy(lm);
            lm = NULL;
        }
    } else {
        CHECK(0, "cornell: %s", err);
    }
    TEST_END();

    TEST_BEGIN("lightmap atlas: 400 boxes and a tessellated curved strip (many charts, T-junction-free grids)");
    {
        rad_test_geo g;
        rad_scene *sc;
        rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
        uint32_t seed = 3u, b, q;
        memset(&g, 0, sizeof g);
        for (b = 0; b < 400; ++b) {
            double lo[3], hi[3];
            int k;
            for (k = 0; k < 3; ++k) {
                lo[k] = lm_rand(&seed) * 10.0;
                hi[k] = lo[k] + 0.05 + lm_rand(&seed) * 0.8;
            }
            rad_test_geo_box(&g, lo, hi, 0, 0);
        }
        /* a cylinder strip of 64 facets: neighbours differ by 5.6 degrees, so charts take a few each */
        for (q = 0; q < 64; ++q) {
            double a0 = q * 2 * 3.14159265358979 / 64, a1 = (q + 1) * 2 * 3.14159265358979 / 64;
            double o[3] = {15 + 3 * cos(a0), 0, 3 * sin(a0)}, u[3] = {3 * (cos(a1) - cos(a0)), 0, 3 * (sin(a1) - sin(a0))},
                   v[3] = {0, 4, 0};
            rad_test_geo_grid(&g, o, u, v, 1, 4, 0);
        }
        sc = rad_test_geo_scene(&g, &m, 1, &hooks, &r);
        CHECK(sc != NULL, "%d", (int)r);
        if (sc) {
            memset(&ld, 0, sizeof ld);
            ld.scene = sc;
            ld.size = 1024;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
            if (lm) {
                rad_lightmap_get_info(lm, &li);
                /* 400 boxes x 6 faces + the strip's charts (each <= 11.5 degrees wide: >= 6) */
                CHECK(li.charts >= 2400 + 6 && li.charts <= 2400 + 64, "%u charts", li.charts);
                CHECK(lm_check_layout(lm, sc, 1.0 - 0.98) == 0, "layout");
                rad_lightmap_destroy(lm);
                lm = NULL;
            }
            /* too many charts for 32 x 32 at any texel size: each needs >= (1 + gutter)^2 texels */
            ld.size = 32;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_LIMIT);
            CHECK(lm == NULL, "no lightmap on failure");
            ld.size = 0;
            ld.texel_size = 1e-5f; /* a 16384-texel chart side is the limit */
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_LIMIT);
            rad_scene_destroy(sc);
        }
        rad_test_geo_free(&g);
    }
    TEST_END();

    TEST_BEGIN("lightmap: closed room, uniform patch values: a uniform lightmap, gutter dilated (interp and final gather)");
    room = rad_test_room_scene(0.5f, &hooks, &r);
    CHECK(room != NULL, "%d", (int)r);
    if (room) {
        memset(&bd, 0, sizeof bd);
        bd.scene = room;
        bd.target_patches = 300;
        bd.bounces = 1;
        bd.hooks = hooks;
        CHECK_RESULT(rad_bake_create(&bd, &rb), RAD_OK);
    }
    if (rb) {
        float *v, *atlas;
        uint32_t *tt;
        size_t n3, ntex, i, near_empty = 0, uncovered_filled = 0;
        double worst = 0.0, worst_fg = 0.0;
        rad_lightmap_eval_desc ed;
        rad_bake_get_info(rb, &info);
        n3 = 3 * (size_t)info.patch_count;
        memset(&ld, 0, sizeof ld);
        ld.scene = rad_bake_scene(rb);
        ld.size = 64;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
        if (lm) {
            rad_lightmap_get_info(lm, &li);
            CHECK(li.charts == 6, "%u charts for 6 walls", li.charts);
            ntex = (size_t)li.width * li.height;
            v = (float *)malloc(n3 * sizeof(float));
            atlas = (float *)malloc(3 * ntex * sizeof(float));
            tt = (uint32_t *)malloc(ntex * sizeof(uint32_t));
            for (i = 0; v && i < n3; ++i) v[i] = 2.0f;
            memset(&ed, 0, sizeof ed);
            ed.patch_values = v;
            ed.patch_values_count = n3;
            if (v && atlas && tt) {
                long x, y;
                CHECK_RESULT(rad_lightmap_evaluate(lm, rb, &ed, atlas, 3 * ntex), RAD_OK);
                rad_lightmap_get_texels(lm, NULL, NULL, tt, ntex);
                for (y = 0; y < (long)li.height; ++y)
                    for (x = 0; x < (long)li.width; ++x) {
                        size_t ti = (size_t)y * li.width + (size_t)x;
                        int dx, dy, near = 0;
                        for (dy = -2; dy <= 2; ++dy)
                            for (dx = -2; dx <= 2; ++dx) {
                                long xx = x + dx, yy = y + dy;
                                if (xx >= 0 && yy >= 0 && xx < (long)li.width && yy < (long)li.height &&
                                    tt[(size_t)yy * li.width + (size_t)xx] != UINT32_MAX)
                                    near = 1;
                            }
                        if (tt[ti] != UINT32_MAX || near) {
                            /* covered, or within the 2 dilation passes of a covered texel */
                            double e = fabs(atlas[3 * ti] / 2.0 - 1.0);
                            if (e > worst) worst = e;
                            if (tt[ti] == UINT32_MAX) uncovered_filled++;
                            if (atlas[3 * ti] == 0.0f) near_empty++;
                        }
                    }
                printf("  %ux%u, %llu covered, %zu gutter texels filled, worst relative deviation %.2e\n", li.width, li.height,
                       (unsigned long long)li.texels_covered, uncovered_filled, worst);
                CHECK(worst < 1e-5, "%g", worst);
                CHECK(near_empty == 0, "%zu black texels within 2 of a chart", near_empty);
                CHECK(uncovered_filled > 0, "the gutter was filled");
                /* the final gather in a closed room: albedo * E0 everywhere */
                ed.gather = RAD_LIGHTMAP_GATHER_FINAL;
                ed.final_gather.rays = 64;
                CHECK_RESULT(rad_lightmap_evaluate(lm, rb, &ed, atlas, 3 * ntex), RAD_OK);
                for (i = 0; i < ntex; ++i)
                    if (tt[i] != UINT32_MAX && fabs(atlas[3 * i + 1] / (0.5 * 2.0) - 1.0) > worst_fg)
                        worst_fg = fabs(atlas[3 * i + 1] / (0.5 * 2.0) - 1.0);
                printf("  final gather: worst relative deviation from albedo * E0 %.2e\n", worst_fg);
                CHECK(worst_fg < 1e-5, "%g", worst_fg);
                /* bad input */
                CHECK_RESULT(rad_lightmap_evaluate(lm, rb, &ed, atlas, 3 * ntex - 1), RAD_ERROR_SIZE_MISMATCH);
                ed.patch_values_count = n3 - 3;
                CHECK_RESULT(rad_lightmap_evaluate(lm, rb, &ed, atlas, 3 * ntex), RAD_ERROR_SIZE_MISMATCH);
                ed.patch_values_count = n3;
                ed.gather = 7;
                CHECK_RESULT(rad_lightmap_evaluate(lm, rb, &ed, atlas, 3 * ntex), RAD_ERROR_INVALID_ARGUMENT);
                ed.gather = 0;
                v[4] = NAN;
                CHECK_RESULT(rad_lightmap_evaluate(lm, rb, &ed, atlas, 3 * ntex), RAD_ERROR_NONFINITE);
            }
            free(v);
            free(atlas);
            free(tt);
            rad_lightmap_destroy(lm);
            lm = NULL;
        }
    }
    TEST_END();

    TEST_BEGIN("lightmap: Cornell texels equal rad_bake_gather + rad_scene_direct_at at the receivers; no seams under bilinear fetches");
    if (cs.scene) {
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 600;
        bd.hooks = hooks;
        CHECK_RESULT(rad_bake_create(&bd, &cb), RAD_OK);
    }
    if (cb) {
        rad_direct_desc dd;
        rad_lightmap_eval_desc ed;
        float *direct, *ind, *atlas, *tp, *tn, *g, *gd, *uv;
        uint32_t *tt, *cpos;
        size_t n3, ntex, i, nc = 0, pts = 0;
        double worst = 0.0, se = 0.0, sr = 0.0, worst_seam = 0.0;
        rad_matrix m;
        rad_bake_get_info(cb, &info);
        n3 = 3 * (size_t)info.patch_count;
        memset(&dd, 0, sizeof dd);
        direct = (float *)malloc(n3 * sizeof(float));
        ind = (float *)malloc(n3 * sizeof(float));
        memset(&ld, 0, sizeof ld);
        ld.scene = rad_bake_scene(cb);
        ld.size = 128;
        CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
        if (lm && direct && ind) {
            double *y = (double *)malloc(n3 * sizeof(double));
            rad_lightmap_get_info(lm, &li);
            ntex = (size_t)li.width * li.height;
            atlas = (float *)malloc(3 * ntex * sizeof(float));
            tp = (float *)malloc(3 * ntex * sizeof(float));
            tn = (float *)malloc(3 * ntex * sizeof(float));
            g = (float *)malloc(3 * ntex * sizeof(float));
            gd = (float *)calloc(3 * ntex, sizeof(float));
            tt = (uint32_t *)malloc(ntex * sizeof(uint32_t));
            cpos = (uint32_t *)malloc(ntex * sizeof(uint32_t));
            uv = (float *)malloc(6 * (size_t)li.triangle_count * sizeof(float));
            CHECK_RESULT(rad_bake_direct(cb, &dd, direct), RAD_OK);
            CHECK_RESULT(rad_bake_get_matrix(cb, RAD_MATRIX_RGB_F32, &m), RAD_OK);
            if (y) CHECK_RESULT(rad_matrix_multiply_reference(&m, direct, y), RAD_OK);
            for (i = 0; y && i < n3; ++i) ind[i] = (float)y[i];
            free(y);
            if (atlas && tp && tn && g && gd && tt && cpos && uv) {
                memset(&ed, 0, sizeof ed);
                ed.patch_values = ind;
                ed.patch_values_count = n3;
                ed.direct = &dd;
                ed.seed = 9u;
                CHECK_RESULT(rad_lightmap_evaluate(lm, cb, &ed, atlas, 3 * ntex), RAD_OK);
                rad_lightmap_get_texels(lm, tp, tn, tt, ntex);
                /* brute force at the covered texels' receivers, compacted in texel order */
                for (i = 0; i < ntex; ++i)
                    if (tt[i] != UINT32_MAX) {
                        memmove(tp + 3 * nc, tp + 3 * i, 3 * sizeof(float));
                        memmove(tn + 3 * nc, tn + 3 * i, 3 * sizeof(float));
                        cpos[nc++] = (uint32_t)i;
                    }
                CHECK_RESULT(rad_bake_gather(cb, nc, tp, tn, ind, g), RAD_OK);
                CHECK_RESULT(rad_scene_direct_at(rad_bake_scene(cb), &dd, nc, tp, tn, 9u, gd), RAD_OK);
                for (i = 0; i < nc; ++i) {
                    int k;
                    for (k = 0; k < 3; ++k) {
                        double a = atlas[3 * (size_t)cpos[i] + (size_t)k], b = (double)g[3 * i + (size_t)k] + gd[3 * i + (size_t)k];
                        if (fabs(a - b) > worst * (fabs(b) + 1e-6)) worst = fabs(a - b) / (fabs(b) + 1e-6);
                    }
                }
                printf("  %zu covered texels: worst relative difference from gather + direct at the receivers %.2e\n", nc, worst);
                CHECK(worst < 1e-5, "%g", worst);
                /* seams: indirect only, then bilinear fetches near every triangle corner (where the
                 * chart borders are) against the gather at the same point; a black or foreign
                 * gutter texel would pull a corner fetch down by 25 % or more */
                ed.direct = NULL;
                CHECK_RESULT(rad_lightmap_evaluate(lm, cb, &ed, atlas, 3 * ntex), RAD_OK);
                rad_lightmap_get_triangles(lm, uv, NULL, li.triangle_count);
                {
                    uint32_t t;
                    size_t cap = 9 * (size_t)li.triangle_count;
                    uint32_t *st = (uint32_t *)malloc(cap * sizeof(uint32_t));
                    float *sb = (float *)malloc(2 * cap * sizeof(float)), *sp = (float *)malloc(3 * cap * sizeof(float));
                    float *sn = (float *)malloc(3 * cap * sizeof(float)), *so = (float *)malloc(3 * cap * sizeof(float));
                    float *sg = (float *)malloc(3 * cap * sizeof(float));
                    static const float bc[9][2] = {{0.002f, 0.002f}, {0.996f, 0.002f}, {0.002f, 0.996f}, {0.5f, 0.002f},
                                                   {0.002f, 0.5f},   {0.499f, 0.499f}, {0.25f, 0.002f}, {0.002f, 0.75f},
                                                   {0.33f, 0.33f}};
                    for (t = 0; st && sb && sp && sn && so && sg && t < li.triangle_count; ++t) {
                        float v[9], n[3];
                        int q, k;
                        rad_scene_get_triangle(rad_bake_scene(cb), t, v, n, NULL);
                        for (q = 0; q < 9; ++q) {
                            float u1 = bc[q][0], u2 = bc[q][1];
                            st[pts] = t;
                            sb[2 * pts] = u1;
                            sb[2 * pts + 1] = u2;
                            for (k = 0; k < 3; ++k) {
                                sp[3 * pts + (size_t)k] = (1 - u1 - u2) * v[k] + u1 * v[3 + k] + u2 * v[6 + k];
                                sn[3 * pts + (size_t)k] = n[k];
                            }
                            pts++;
                        }
                    }
                    if (pts) {
                        CHECK_RESULT(rad_lightmap_sample(lm, atlas, 3 * ntex, pts, st, sb, so), RAD_OK);
                        CHECK_RESULT(rad_bake_gather(cb, pts, sp, sn, ind, sg), RAD_OK);
                        for (i = 0; i < pts; ++i) {
                            int k;
                            for (k = 0; k < 3; ++k) {
                                double a = so[3 * i + (size_t)k], b = sg[3 * i + (size_t)k];
                                se += (a - b) * (a - b);
                                sr += b * b;
                            }
                            /* luminance-like: the green channel, relative to the point's own value */
                            if (sg[3 * i + 1] > 0.0f && fabs(so[3 * i + 1] / sg[3 * i + 1] - 1.0) > worst_seam)
                                worst_seam = fabs(so[3 * i + 1] / sg[3 * i + 1] - 1.0);
                        }
                        /* bad input to the fetch */
                        st[0] = li.triangle_count;
                        CHECK_RESULT(rad_lightmap_sample(lm, atlas, 3 * ntex, 1, st, sb, so), RAD_ERROR_BAD_INDEX);
                        CHECK_RESULT(rad_lightmap_sample(lm, atlas, 3 * ntex - 3, 1, st, sb, so), RAD_ERROR_SIZE_MISMATCH);
                    }
                    printf("  %zu fetches at triangle corners, edges and centres: relative RMS %.3f %% against the gather "
                           "there, worst point %.1f %%\n",
                           pts, 100.0 * sqrt(se / (sr > 0 ? sr : 1)), 100.0 * worst_seam);
                    CHECK(sqrt(se / (sr > 0 ? sr : 1)) < 0.02, "%g", sqrt(se / sr));
                    CHECK(worst_seam < 0.15, "a seam: a fetch %.1f %% off", 100.0 * worst_seam);
                    free(st);
                    free(sb);
                    free(sp);
                    free(sn);
                    free(so);
                    free(sg);
                }
                {
                    /* a fetch at a texel centre is that texel */
                    size_t ti = cpos[nc / 2];
                    uint32_t t = tt[ti];
                    double x = (double)(ti % li.width) + 0.5, yy = (double)(ti / li.width) + 0.5;
                    double u0 = uv[6 * t] * li.width, v0 = uv[6 * t + 1] * li.height, u1 = uv[6 * t + 2] * li.width,
                           v1 = uv[6 * t + 3] * li.height, u2 = uv[6 * t + 4] * li.width, v2 = uv[6 * t + 5] * li.height;
                    double det = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0);
                    float b[2], out[3];
                    b[0] = (float)(((x - u0) * (v2 - v0) - (u2 - u0) * (yy - v0)) / det);
                    b[1] = (float)(((u1 - u0) * (yy - v0) - (x - u0) * (v1 - v0)) / det);
                    CHECK_RESULT(rad_lightmap_sample(lm, atlas, 3 * ntex, 1, &t, b, out), RAD_OK);
                    CHECK_NEAR(out[1], atlas[3 * ti + 1], 1e-4 * fabs(atlas[3 * ti + 1]) + 1e-7);
                }
            }
            free(atlas);
            free(tp);
            free(tn);
            free(g);
            free(gd);
            free(tt);
            free(cpos);
            free(uv);
        }
        free(direct);
        free(ind);
        rad_lightmap_destroy(lm);
        lm = NULL;
    }
    TEST_END();

    TEST_BEGIN("lightmap: caller UVs map through the caller's triangle indices; bad indices are RAD_ERROR_BAD_INDEX, UVs outside [0,1] INVALID_ARGUMENT");
    {
        /* a unit square floor as 2 triangles after a degenerate one (caller triangle 0 is dropped,
         * so kept triangle k is caller triangle k + 1) */
        static const float P[] = {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 2, 0, 0};
        static const uint32_t I[] = {0, 4, 1, 0, 3, 2, 0, 2, 1}; /* (0 4 1) is a line: degenerate */
        static const float UV[] = {0, 0, 1, 0, 1, 1, 0, 1};
        /* UV corners per caller triangle: the floor's x -> u, z -> v */
        static const uint32_t UI[] = {0, 0, 0, 0, 3, 2, 0, 2, 1};
        uint32_t badui[9];
        rad_scene_desc sd;
        rad_material m = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
        rad_scene *sc = NULL;
        memset(&sd, 0, sizeof sd);
        sd.positions = P;
        sd.vertex_count = 5;
        sd.indices = I;
        sd.triangle_count = 3;
        sd.materials = &m;
        sd.material_count = 1;
        CHECK_RESULT(rad_scene_create(&sd, &sc), RAD_OK);
        if (sc) {
            uint32_t src = 0;
            rad_scene_get_triangle_source(sc, 0, &src);
            CHECK(src == 1, "kept 0 is caller %u", src);
            memset(&ld, 0, sizeof ld);
            ld.scene = sc;
            ld.uvs = UV;
            ld.uv_count = 4;
            ld.uv_indices = UI;
            ld.uv_triangle_count = 3;
            ld.width = 16;
            ld.height = 8;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
            if (lm) {
                float tp[16 * 8 * 3];
                uint32_t tt[16 * 8], ch[2];
                size_t i, nch = 5;
                double worst = 0.0;
                rad_lightmap_get_info(lm, &li);
                CHECK(li.width == 16 && li.height == 8 && li.charts == 0 && li.texels_covered == 128, "%ux%u %u charts %llu covered",
                      li.width, li.height, li.charts, (unsigned long long)li.texels_covered);
                rad_lightmap_get_texels(lm, tp, NULL, tt, 128);
                for (i = 0; i < 128; ++i) {
                    /* texel centre ((x + .5) / 16, (y + .5) / 8) is the point (u, 0, v) */
                    double ex = ((double)(i % 16) + 0.5) / 16, ez = ((double)(i / 16) + 0.5) / 8;
                    double e = fabs(tp[3 * i] - ex) + fabs(tp[3 * i + 2] - ez);
                    if (e > worst) worst = e;
                }
                CHECK(worst < 1e-5, "receivers off the texel centres by %g", worst);
                rad_lightmap_get_triangles(lm, NULL, ch, 2);
                CHECK(ch[0] == UINT32_MAX && ch[1] == UINT32_MAX, "no charts with caller UVs");
                CHECK_RESULT(rad_lightmap_get_charts(lm, NULL, 0, &nch), RAD_OK);
                CHECK(nch == 0, "%zu", nch);
                rad_lightmap_destroy(lm);
                lm = NULL;
            }
            memcpy(badui, UI, sizeof badui);
            badui[7] = 4; /* uv index out of range */
            ld.uv_indices = badui;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_BAD_INDEX);
            CHECK(lm == NULL, "nothing on failure");
            ld.uv_indices = UI;
            ld.uv_triangle_count = 2; /* kept triangle 1 is caller triangle 2: not covered */
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_BAD_INDEX);
            ld.uv_triangle_count = 3;
            {
                float nanuv[8];
                memcpy(nanuv, UV, sizeof nanuv);
                nanuv[3] = NAN;
                ld.uvs = nanuv;
                CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_NONFINITE);
                ld.uvs = UV;
            }
            {
                /* a used UV outside [0,1] (tiling texture coordinates) is refused; exporters'
                 * rounding (1e-4) and an unused far UV (index 4) are not */
                float far[10];
                memcpy(far, UV, sizeof UV);
                far[8] = 3.0f, far[9] = -2.0f;
                ld.uvs = far;
                ld.uv_count = 5;
                far[4] = 1.00005f;
                CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_OK);
                rad_lightmap_destroy(lm);
                lm = NULL;
                far[4] = 1.01f;
                CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
                far[4] = 1.0f, far[1] = -0.5f;
                CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
                CHECK(lm == NULL, "nothing on failure");
                ld.uvs = UV;
                ld.uv_count = 4;
            }
            /* other bad input */
            ld.uv_indices = NULL;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT); /* uvs without indices */
            memset(&ld, 0, sizeof ld);
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
            ld.scene = sc;
            ld.gutter = 3;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
            ld.gutter = 0;
            ld.texel_size = -1.0f;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
            ld.texel_size = 0.0f;
            ld.chart_cos = 1.0f;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_INVALID_ARGUMENT);
            ld.chart_cos = 0.0f;
            ld.size = 20000;
            CHECK_RESULT(rad_lightmap_create(&ld, &lm), RAD_ERROR_LIMIT);
            CHECK_RESULT(rad_lightmap_create(NULL, &lm), RAD_ERROR_INVALID_ARGUMENT);
            rad_scene_destroy(sc);
        }
    }
    TEST_END();

    rad_bake_destroy(cb);
    rad_bake_destroy(rb);
    rad_scene_destroy(room);
    rad_cli_scene_free(&cs);
    test_scene_uvs();
    return TEST_EXIT();
}
