/* test_compressed_matrix.c - rad_compressed_matrix_create, the compressor for a float S that
 * no bake holds (rad bench --synthetic uses it): through the public API only, the same S and
 * settings must give bit for bit what rad_bake_compress gives, the same relight, the caller's
 * planes untouched, every allocation through the hooks returned, and bad input refused. */
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static rad_hooks g_hooks;
static int g_threads;

/* Allocation counter on top of the thread pool hooks. */
static long g_live;
static void *count_alloc(size_t size, void *user)
{
    (void)user;
    g_live++;
    return malloc(size);
}
static void count_free(void *p, void *user)
{
    (void)user;
    if (p) g_live--;
    free(p);
}

static int same_matrix(const rad_matrix *a, const rad_matrix *b)
{
    size_t T = a->tile_size ? (a->n4 + a->tile_size - 1) / a->tile_size : 0;
    return a->kind == RAD_MATRIX_BC1 && b->kind == RAD_MATRIX_BC1 && a->n == b->n && a->n4 == b->n4 &&
           a->block_bytes == b->block_bytes && memcmp(a->blocks, b->blocks, a->block_bytes) == 0 &&
           memcmp(a->perm, b->perm, a->n * sizeof *a->perm) == 0 && a->shift == b->shift &&
           memcmp(a->log_ref, b->log_ref, sizeof a->log_ref) == 0 && a->zero_level == b->zero_level &&
           (a->row_scale == NULL) == (b->row_scale == NULL) &&
           (!a->row_scale || memcmp(a->row_scale, b->row_scale, 3 * a->n * sizeof(float)) == 0) &&
           a->outlier_count == b->outlier_count &&
           (!a->outlier_count || memcmp(a->outliers, b->outliers, a->outlier_count * sizeof(rad_outlier)) == 0) &&
           a->tile_size == b->tile_size && a->tile_count == b->tile_count &&
           (a->tile_row_start == NULL) == (b->tile_row_start == NULL) &&
           (!a->tile_row_start || (memcmp(a->tile_row_start, b->tile_row_start, (T + 1) * sizeof(uint32_t)) == 0 &&
                                   memcmp(a->tile_col, b->tile_col, a->tile_count * sizeof(uint32_t)) == 0));
}

static int relight(const rad_matrix *m, const float *x, float *y)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    int ok;
    memset(&dd, 0, sizeof dd);
    dd.backend = RAD_BACKEND_CPU;
    dd.hooks = g_hooks;
    ok = rad_device_create(&dd, &dev) == RAD_OK && rad_device_upload_matrix(dev, m) == RAD_OK &&
         rad_device_relight(dev, x, (size_t)3 * m->n, y, (size_t)3 * m->n) == RAD_OK;
    rad_device_destroy(dev);
    return ok;
}

static void test_same_as_bake(const rad_bake *b)
{
    static const struct {
        const char *name;
        float shift;
        uint32_t mode;
        float value;
        uint32_t reorder, quality, tile;
        int dense;
    } set[] = {
        {"default order, level 1, dense", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1, 0, 1},
        {"curve order (positions), level 0, energy outliers", 6.0f, RAD_OUTLIERS_ENERGY, 0.5f, RAD_REORDER_CURVE, 0, 0, 1},
        {"no outliers, block-sparse allowed (tile 16)", 12.0f, RAD_OUTLIERS_NONE, 0.0f, RAD_REORDER_CHAIN, 1, 16, 0},
    };
    rad_matrix sm, mb, mc;
    rad_bake_info bi, ci;
    rad_patch *patches;
    size_t np = 0, k;
    float *copy, *x, *yb, *yc;
    int s;
    TEST_BEGIN("compressed matrix: bit for bit what rad_bake_compress makes of the same S");
    CHECK_RESULT(rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &sm), RAD_OK);
    rad_bake_get_patches(b, NULL, 0, &np);
    patches = (rad_patch *)calloc(np, sizeof *patches);
    copy = (float *)malloc(3 * np * np * sizeof(float));
    x = (float *)malloc(3 * np * sizeof(float));
    yb = (float *)calloc(3 * np, sizeof(float));
    yc = (float *)calloc(3 * np, sizeof(float));
    if (!patches || !copy || !x || !yb || !yc || rad_bake_get_patches(b, patches, np, &np) != RAD_OK) {
        CHECK(0, "setup");
        TEST_END();
        return;
    }
    for (k = 0; k < 3; ++k) memcpy(copy + k * np * np, sm.rgb[k], np * np * sizeof(float));
    for (k = 0; k < 3 * np; ++k) x[k] = (float)((k * 7919u) % 1000u) / 1000.0f;
    for (s = 0; s < (int)(sizeof set / sizeof set[0]); ++s) {
        rad_compressed_matrix_desc d;
        rad_compressed_matrix *cm = NULL;
        rad_bake *cb = NULL;
        memset(&d, 0, sizeof d);
        d.source = sm;
        d.patches = patches;
        d.compress.format = RAD_FORMAT_BC1;
        d.compress.shift = set[s].shift;
        d.compress.outlier_mode = set[s].mode;
        d.compress.outlier_value = set[s].value;
        d.compress.reorder = set[s].reorder;
        d.compress.quality = set[s].quality;
        d.compress.tile_size = set[s].tile;
        d.compress.dense = set[s].dense;
        d.hooks = g_hooks;
        CHECK_RESULT(rad_bake_compress(b, &d.compress, &cb), RAD_OK);
        CHECK_RESULT(rad_compressed_matrix_create(&d, &cm), RAD_OK);
        if (!cb || !cm) {
            rad_bake_destroy(cb);
            rad_compressed_matrix_destroy(cm);
            continue;
        }
        CHECK_RESULT(rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &mb), RAD_OK);
        CHECK_RESULT(rad_compressed_matrix_get_matrix(cm, &mc), RAD_OK);
        CHECK(same_matrix(&mb, &mc), "%s: the compressed matrices differ", set[s].name);
        rad_bake_get_info(cb, &bi);
        CHECK_RESULT(rad_compressed_matrix_get_info(cm, &ci), RAD_OK);
        CHECK(ci.patch_count == bi.patch_count && ci.format == RAD_FORMAT_BC1 && ci.bytes_matrix == bi.bytes_matrix &&
                  ci.outlier_count == bi.outlier_count && ci.shift == bi.shift && ci.reorder == bi.reorder &&
                  ci.quality == bi.quality && ci.log_rmse == bi.log_rmse && ci.s_rel_rmse == bi.s_rel_rmse &&
                  ci.tiles_stored == bi.tiles_stored && ci.tiles_total == bi.tiles_total,
              "%s: the info differs (bytes %llu vs %llu, log RMSE %g vs %g)", set[s].name,
              (unsigned long long)ci.bytes_matrix, (unsigned long long)bi.bytes_matrix, ci.log_rmse, bi.log_rmse);
        CHECK(ci.bytes_s == 0 && ci.bytes_f == 0 && ci.voxel_size == 0.0f, "%s: fields that belong to bakes set", set[s].name);
        CHECK(relight(&mb, x, yb) && relight(&mc, x, yc), "%s: relight", set[s].name);
        CHECK(memcmp(yb, yc, 3 * np * sizeof(float)) == 0, "%s: relit light differs", set[s].name);
        rad_bake_destroy(cb);
        rad_compressed_matrix_destroy(cm);
    }
    for (k = 0; k < 3; ++k)
        CHECK(memcmp(copy + k * np * np, sm.rgb[k], np * np * sizeof(float)) == 0, "the caller's plane %d changed", (int)k);
    free(patches);
    free(copy);
    free(x);
    free(yb);
    free(yc);
    TEST_END();
}

/* A small S with structure: entries decay with |i - j|, channels scaled. */
static void small_s(uint32_t n, float *planes)
{
    uint32_t i, j, c;
    for (c = 0; c < 3; ++c)
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j)
                planes[((size_t)c * n + i) * n + j] = (0.5f + 0.2f * (float)c) / (1.0f + (float)(i > j ? i - j : j - i));
}

static void test_hooks_and_order(void)
{
    enum { N = 37 };
    static float planes[3 * N * N];
    rad_compressed_matrix_desc d;
    rad_compressed_matrix *cm = NULL;
    rad_matrix m;
    uint32_t i;
    int identity = 1;
    TEST_BEGIN("compressed matrix: allocations through the hooks, curve order without patches");
    small_s(N, planes);
    memset(&d, 0, sizeof d);
    d.source.kind = RAD_MATRIX_RGB_F32;
    d.source.n = N;
    d.source.rgb[0] = planes;
    d.source.rgb[1] = planes + N * N;
    d.source.rgb[2] = planes + 2 * N * N;
    d.compress.reorder = RAD_REORDER_CURVE; /* format 0: BC1 all the same */
    d.hooks.allocator.alloc = count_alloc;
    d.hooks.allocator.free = count_free;
    g_live = 0;
    CHECK_RESULT(rad_compressed_matrix_create(&d, &cm), RAD_OK);
    CHECK(g_live > 0, "nothing allocated through the hooks");
    if (cm) {
        CHECK_RESULT(rad_compressed_matrix_get_matrix(cm, &m), RAD_OK);
        CHECK(m.n == N && m.n4 == 40 && m.blocks && m.perm, "view");
        for (i = 0; i < N; ++i) identity &= m.perm[i] == i;
        CHECK(identity, "CURVE without positions must keep the given order");
    }
    rad_compressed_matrix_destroy(cm);
    CHECK(g_live == 0, "%ld allocations not returned", g_live);
    TEST_END();
}

/* Two rooms that do not see each other: S is block diagonal, so block-sparse storage drops
 * the off-diagonal tiles; the result must still relight like the float S. */
static void test_block_sparse(void)
{
    enum { N = 61, ROOM = 32 };
    static float planes[3 * N * N];
    float x[3 * N], y[3 * N];
    double ref[3 * N], num = 0.0, den = 0.0;
    rad_compressed_matrix_desc d;
    rad_compressed_matrix *cm = NULL;
    rad_matrix m;
    rad_bake_info info;
    uint32_t i, j, c;
    TEST_BEGIN("compressed matrix: block-sparse S relights like the float S");
    for (c = 0; c < 3; ++c)
        for (i = 0; i < N; ++i)
            for (j = 0; j < N; ++j)
                planes[((size_t)c * N + i) * N + j] =
                    (i < ROOM) == (j < ROOM) ? (0.02f + 0.01f * (float)c) / (1.0f + 0.1f * (float)(i > j ? i - j : j - i)) : 0.0f;
    for (i = 0; i < 3 * N; ++i) x[i] = 1.0f + (float)(i % 5);
    memset(&d, 0, sizeof d);
    d.source.kind = RAD_MATRIX_RGB_F32;
    d.source.n = N;
    d.source.rgb[0] = planes;
    d.source.rgb[1] = planes + N * N;
    d.source.rgb[2] = planes + 2 * N * N;
    d.compress.format = RAD_FORMAT_BC1;
    d.compress.reorder = RAD_REORDER_NONE;
    d.compress.quality = 1;
    d.compress.tile_size = 8;
    d.hooks = g_hooks;
    CHECK_RESULT(rad_compressed_matrix_create(&d, &cm), RAD_OK);
    if (cm) {
        CHECK_RESULT(rad_compressed_matrix_get_matrix(cm, &m), RAD_OK);
        CHECK_RESULT(rad_compressed_matrix_get_info(cm, &info), RAD_OK);
        CHECK(m.tile_row_start != NULL && m.tile_count == 32u && info.tiles_stored == m.tile_count &&
                  info.tiles_total == 64u,
              "not just the 32 diagonal tiles: %u of %u stored", info.tiles_stored, info.tiles_total);
        CHECK_RESULT(rad_matrix_multiply_reference(&d.source, x, ref), RAD_OK);
        CHECK(relight(&m, x, y), "relight");
        for (i = 0; i < 3 * N; ++i) {
            num += ((double)y[i] - ref[i]) * ((double)y[i] - ref[i]);
            den += ref[i] * ref[i];
        }
        CHECK(den > 0.0 && sqrt(num / den) < 0.01, "relative RMS %.3g against the float S", den > 0.0 ? sqrt(num / den) : -1.0);
        CHECK(info.s_rel_rmse > 0.0 && info.s_rel_rmse < 0.05, "S rel RMSE %.3g", info.s_rel_rmse);
    }
    rad_compressed_matrix_destroy(cm);
    TEST_END();
}

static void test_refused(void)
{
    enum { N = 8 };
    static float planes[3 * N * N];
    rad_compressed_matrix_desc d, bad;
    rad_compressed_matrix *cm;
    rad_patch patches[N];
    rad_matrix m;
    rad_bake_info info;
    uint32_t i;
    TEST_BEGIN("compressed matrix: bad input refused, nothing returned");
    small_s(N, planes);
    memset(patches, 0, sizeof patches);
    for (i = 0; i < N; ++i) patches[i].position[0] = (float)i;
    memset(&d, 0, sizeof d);
    d.source.kind = RAD_MATRIX_RGB_F32;
    d.source.n = N;
    d.source.rgb[0] = planes;
    d.source.rgb[1] = planes + N * N;
    d.source.rgb[2] = planes + 2 * N * N;
    d.patches = patches;
    d.hooks = g_hooks;
    CHECK_RESULT(rad_compressed_matrix_create(NULL, &cm), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_compressed_matrix_create(&d, NULL), RAD_ERROR_INVALID_ARGUMENT);
#define REFUSED(edit, expected)                                               \
    do {                                                                      \
        bad = d;                                                              \
        edit;                                                                 \
        cm = (rad_compressed_matrix *)&bad; /* must be cleared */             \
        CHECK_RESULT(rad_compressed_matrix_create(&bad, &cm), expected);      \
        CHECK(cm == NULL, "%s: a result on failure", #edit);                  \
    } while (0)
    REFUSED(bad.source.kind = RAD_MATRIX_FORM_FACTORS_F32, RAD_ERROR_INVALID_ARGUMENT);
    REFUSED(bad.source.n = 0, RAD_ERROR_INVALID_ARGUMENT);
    REFUSED(bad.source.rgb[1] = NULL, RAD_ERROR_INVALID_ARGUMENT);
    REFUSED(bad.compress.format = 7, RAD_ERROR_INVALID_ARGUMENT);
    REFUSED(bad.compress.quality = 9, RAD_ERROR_INVALID_ARGUMENT);
    REFUSED(bad.compress.tile_size = 6, RAD_ERROR_INVALID_ARGUMENT);
    REFUSED(bad.compress.reorder = 77, RAD_ERROR_INVALID_ARGUMENT);
    patches[3].axis = 6;
    REFUSED((void)0, RAD_ERROR_INVALID_ARGUMENT);
    patches[3].axis = 0;
    patches[5].position[1] = (float)NAN;
    REFUSED((void)0, RAD_ERROR_NONFINITE);
    patches[5].position[1] = 0.0f;
    planes[N * N + 11] = (float)INFINITY;
    REFUSED((void)0, RAD_ERROR_NONFINITE);
    planes[N * N + 11] = (float)NAN;
    REFUSED((void)0, RAD_ERROR_NONFINITE);
    planes[N * N + 11] = -1e-3f;
    REFUSED((void)0, RAD_ERROR_INVALID_ARGUMENT);
    planes[N * N + 11] = 0.1f;
#undef REFUSED
    cm = NULL;
    CHECK_RESULT(rad_compressed_matrix_create(&d, &cm), RAD_OK);
    CHECK_RESULT(rad_compressed_matrix_get_matrix(NULL, &m), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_compressed_matrix_get_matrix(cm, NULL), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_compressed_matrix_get_info(NULL, &info), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_compressed_matrix_get_info(cm, NULL), RAD_ERROR_INVALID_ARGUMENT);
    rad_compressed_matrix_destroy(cm);
    rad_compressed_matrix_destroy(NULL);
    TEST_END();
}

int main(void)
{
    rad_cli_scene cs;
    rad_bake_desc bd;
    rad_bake *b = NULL;
    char err[256];
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    test_hooks_and_order();
    test_block_sparse();
    test_refused();
    if (rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err) != RAD_OK) {
        TEST_BEGIN("compressed matrix: the Cornell box loads");
        CHECK(0, "%s", err);
        TEST_END();
        return TEST_EXIT();
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.target_patches = 400;
    bd.hooks = g_hooks;
    if (rad_bake_create(&bd, &b) != RAD_OK) {
        TEST_BEGIN("compressed matrix: the Cornell box bakes");
        CHECK(0, "bake failed");
        TEST_END();
    } else {
        test_same_as_bake(b);
    }
    rad_bake_destroy(b);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
