/* test_sparse.c - block-sparse BC1 storage of S (docs/sparse.md): zero-block semantics against
 * every decoder, the rooms scene generator, sparse = dense on the reference multiply, the CPU
 * backend (SIMD and portable) and OpenCL, .radb round trip, a corrupted tile index refused, edge
 * tiles (n not a multiple of the tile), tile-size validation, the Cornell box staying dense and
 * an all-zero S (no tile stored). */
#include "bc1.h"
#include "internal.h"
#include "obj.h"
#include "rad.h"
#include "scenegen.h"
#include "sceneio.h"
#include "helpers.h"
#include "test.h"
#include "threads.h"

#include <unistd.h>

static rad_hooks g_hooks;
static int g_threads;

/* ------------------------------------------------------------ helpers */
static uint32_t g_rng = 12345u;
static uint32_t rnd(void)
{
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 17;
    g_rng ^= g_rng << 5;
    return g_rng;
}

/* largest |a - b| over the largest |b|: "equal to 1e-6 relative" for every element */
static double rel_max_f(const float *a, const float *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        double d = fabs((double)a[i] - b[i]);
        if (d > num) num = d;
        if (fabs((double)b[i]) > den) den = fabs((double)b[i]);
    }
    return den > 0 ? num / den : num;
}

static double rel_max_d(const double *a, const double *b, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (fabs(a[i] - b[i]) > num) num = fabs(a[i] - b[i]);
        if (fabs(b[i]) > den) den = fabs(b[i]);
    }
    return den > 0 ? num / den : num;
}

/* The rooms scene from the generator, through the OBJ loader like the CLI; albedo_scale 0 makes
 * every surface black (S = 0). */
static rad_result rooms_scene(uint32_t count, float albedo_scale, rad_scene **out)
{
    rad_rooms_desc d;
    char *obj = NULL, *mtl = NULL, err[256];
    size_t ol = 0, ml = 0, k;
    rad_obj o;
    rad_scene_desc sd;
    rad_result r;
    memset(&d, 0, sizeof d);
    d.count = count;
    d.seed = 7;
    if (rad_rooms_generate(&d, &obj, &ol, &mtl, &ml, NULL) != 0) return RAD_ERROR_OUT_OF_MEMORY;
    r = rad_obj_load_memory(obj, ol, mtl, ml, &o, err, sizeof err);
    free(obj);
    free(mtl);
    if (r) {
        printf("  rooms OBJ: %s\n", err);
        return r;
    }
    for (k = 0; k < o.material_count; ++k) {
        o.materials[k].albedo[0] *= albedo_scale;
        o.materials[k].albedo[1] *= albedo_scale;
        o.materials[k].albedo[2] *= albedo_scale;
    }
    memset(&sd, 0, sizeof sd);
    sd.positions = o.positions;
    sd.vertex_count = o.vertex_count;
    sd.indices = o.indices;
    sd.triangle_count = o.triangle_count;
    sd.triangle_materials = o.tri_material;
    sd.materials = o.materials;
    sd.material_count = o.material_count;
    sd.hooks = g_hooks;
    r = rad_scene_create(&sd, out);
    rad_obj_free(&o);
    return r;
}

static rad_bake *bake_float(const rad_scene *s, uint32_t patches)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.target_patches = patches;
    d.hooks = g_hooks;
    if (rad_bake_create(&d, &b)) return NULL;
    return b;
}

static rad_result compress(const rad_bake *b, uint32_t tile, int dense, rad_bake **out)
{
    rad_compress_desc cd;
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    cd.reorder = RAD_REORDER_DEFAULT;
    cd.quality = RAD_QUALITY_NORMAL;
    cd.tile_size = tile;
    cd.dense = dense;
    /* the paper's fixed setting: the tile machinery is under test, not the setting search (at
     * 600 patches the 1 % target ends at 8 % of entries exact, and the chain order made from
     * what is left interleaves the rooms: no tile is empty) */
    cd.target_error = -1.0f;
    return rad_bake_compress(b, &cd, out);
}

/* A block-sparse view as dense blocks (missing tiles zero). */
static uint8_t *expand(const rad_matrix *m)
{
    size_t nb = m->n4 / 4, by, s, runs, bx0, len, j;
    uint8_t *d = (uint8_t *)calloc(nb * nb + 1, 8);
    if (!d) return NULL;
    for (by = 0; by < nb; ++by) {
        runs = rad__bc1_row_runs(m, by);
        for (s = 0; s < runs; ++s) {
            const uint8_t *run = rad__bc1_row_run(m, by, s, &bx0, &len);
            for (j = 0; j < len && bx0 + j < nb; ++j) memcpy(d + 8 * (by * nb + bx0 + j), run + 8 * j, 8);
        }
    }
    return d;
}

static rad_result relight(const rad_matrix *m, int backend, uint32_t flags, uint32_t max_tile, const float *x,
                          float *y)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    rad_result r;
    memset(&dd, 0, sizeof dd);
    dd.backend = backend;
    dd.flags = flags;
    dd.max_tile = max_tile;
    dd.hooks = g_hooks;
    r = rad_device_create(&dd, &dev);
    if (!r) r = rad_device_upload_matrix(dev, m);
    if (!r) r = rad_device_relight(dev, x, 3 * (size_t)m->n, y, 3 * (size_t)m->n);
    rad_device_destroy(dev);
    return r;
}

static rad_result upload_only(const rad_matrix *m, int backend)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    rad_result r;
    memset(&dd, 0, sizeof dd);
    dd.backend = backend;
    dd.hooks = g_hooks;
    r = rad_device_create(&dd, &dev);
    if (!r) r = rad_device_upload_matrix(dev, m);
    rad_device_destroy(dev);
    return r;
}

static int cl_available(void)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    rad_hooks quiet = g_hooks;
    if (!rad_backend_compiled(RAD_BACKEND_CL)) return 0;
    memset(&dd, 0, sizeof dd);
    quiet.log = NULL;
    dd.backend = RAD_BACKEND_CL;
    dd.hooks = quiet;
    if (rad_device_create(&dd, &dev) != RAD_OK) return 0;
    rad_device_destroy(dev);
    return 1;
}

/* ------------------------------------------------------------ 1. zero blocks */
static void test_zero_blocks(void)
{
    int i, dec, lvl, t;
    TEST_BEGIN("sparse: a block is zero exactly when every decoder decodes it to 0");
    for (i = 0; i < 200000; ++i) {
        uint8_t blk[8];
        int k, all_zero = 1;
        uint32_t w = rnd();
        for (k = 0; k < 8; ++k) blk[k] = (uint8_t)(rnd() >> 5);
        /* bias towards the interesting cases: zero endpoints, 3-colour black, few selectors */
        if (w % 4 == 0) blk[0] = blk[1] = 0;
        if (w % 8 == 1) blk[2] = blk[3] = 0;
        if (w % 16 == 2) memset(blk + 4, 0xFF, 4);
        if (w % 16 == 3) memset(blk + 4, 0x55, 4);
        if (w % 32 == 4) memset(blk + 4, 0x00, 4);
        if (w % 64 == 5) memset(blk, 0, 4);
        for (dec = 0; dec < RAD_BC1_DECODER_COUNT && all_zero; ++dec) {
            float px[48];
            rad__bc1_decode_block(blk, dec, px);
            for (t = 0; t < 48; ++t)
                if (px[t] != 0.0f) all_zero = 0;
        }
        if (rad__bc1_block_is_zero(blk) != all_zero) {
            CHECK(0, "block %02x%02x%02x%02x %02x%02x%02x%02x: is_zero %d, decoders %d", blk[0], blk[1], blk[2],
                  blk[3], blk[4], blk[5], blk[6], blk[7], rad__bc1_block_is_zero(blk), all_zero);
            break;
        }
    }
    {
        uint8_t zero_in[48], blk[8], z8[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        memset(zero_in, 0, sizeof zero_in);
        for (lvl = 0; lvl <= RAD_BC1_LEVEL_MAX; ++lvl) {
            memset(blk, 0xAB, sizeof blk);
            rad__bc1_encode_block(zero_in, lvl, blk);
            CHECK(memcmp(blk, z8, 8) == 0, "all-zero input at level %d must encode as 8 zero bytes", lvl);
        }
    }
    CHECK(rad_log_decode(0.0f, 0.5f, 8.0f, 8) == 0.0f, "level 0 decodes to exactly 0");
    TEST_END();
}

/* ------------------------------------------------------------ 2. the generator */
static void test_generator(void)
{
    rad_rooms_desc d;
    char *o1 = NULL, *m1 = NULL, *o2 = NULL, *m2 = NULL;
    size_t l1 = 0, l2 = 0, ml1 = 0, ml2 = 0, tris = 0;
    rad_scene *s = NULL;
    rad_scene_info si;
    TEST_BEGIN("sparse: rooms generator is deterministic and loads");
    memset(&d, 0, sizeof d);
    d.count = 5;
    d.seed = 3;
    d.grid = 1;
    d.mtllib = "x.mtl";
    CHECK(rad_rooms_generate(&d, &o1, &l1, &m1, &ml1, &tris) == 0, "generate");
    CHECK(rad_rooms_generate(&d, &o2, &l2, &m2, &ml2, NULL) == 0, "generate again");
    CHECK(o1 && o2 && l1 == l2 && memcmp(o1, o2, l1) == 0 && ml1 == ml2 && memcmp(m1, m2, ml1) == 0,
          "same text for the same desc");
    CHECK(o1 && strstr(o1, "mtllib x.mtl") != NULL, "mtllib line");
    d.count = 0;
    CHECK(rad_rooms_generate(&d, &o2, &l2, &m2, &ml2, NULL) == -1, "count 0 refused");
    free(o1);
    free(m1);
    free(o2);
    free(m2);
    CHECK_RESULT(rooms_scene(4, 1.0f, &s), RAD_OK);
    if (s) {
        rad_scene_get_info(s, &si);
        CHECK(si.emissive_triangles == 8, "one 2-triangle light per room: %lu", (unsigned long)si.emissive_triangles);
        CHECK(si.degenerate_triangles == 0, "no degenerate triangles");
        /* a row of 4 rooms 4 m wide with 0.2 m walls, 2.6 m high */
        CHECK_NEAR(si.bounds_max[0] - si.bounds_min[0], 4 * 4.0 + 3 * 0.2, 1e-5);
        CHECK_NEAR(si.bounds_max[1] - si.bounds_min[1], 2.6, 1e-5);
        /* inside area: 4 x (floor 16 + ceiling 16 + walls 4 x 10.4) - 6 door faces + 3 linings */
        CHECK_NEAR(si.total_area, 4 * (16 + 16 + 41.6) - 6 * 0.9 * 2.1 + 3 * (2 * 0.2 * 2.1 + 2 * 0.2 * 0.9), 1e-3);
    }
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ 3. sparse = dense */
typedef struct rooms_fixture {
    rad_scene *scene;
    rad_bake *flt, *sparse, *dense;
    uint32_t n;
    float *x;
} rooms_fixture;

static void compare_views(const char *what, const rad_bake *sb, const rad_bake *db, const float *x, uint32_t n,
                          int have_cl)
{
    rad_matrix ms, md;
    double *ys = (double *)calloc((size_t)n * 3, sizeof(double)), *yd = (double *)calloc((size_t)n * 3, sizeof(double));
    float *fs = (float *)calloc((size_t)n * 3, sizeof(float)), *fd = (float *)calloc((size_t)n * 3, sizeof(float));
    uint8_t *ex = NULL;
    size_t nb;
    CHECK_RESULT(rad_bake_get_matrix(sb, RAD_MATRIX_BC1, &ms), RAD_OK);
    CHECK_RESULT(rad_bake_get_matrix(db, RAD_MATRIX_BC1, &md), RAD_OK);
    CHECK(md.tile_row_start == NULL, "%s: dense view has no tile index", what);
    nb = md.n4 / 4;
    if (ms.tile_row_start) {
        ex = expand(&ms);
        CHECK(ex && md.block_bytes == nb * nb * 8 && memcmp(ex, md.blocks, md.block_bytes) == 0,
              "%s: sparse blocks expanded = dense blocks, byte for byte", what);
        free(ex);
        CHECK(ms.block_bytes < md.block_bytes, "%s: fewer block bytes (%lu vs %lu)", what,
              (unsigned long)ms.block_bytes, (unsigned long)md.block_bytes);
    }
    CHECK_RESULT(rad_matrix_multiply_reference(&ms, x, ys), RAD_OK);
    CHECK_RESULT(rad_matrix_multiply_reference(&md, x, yd), RAD_OK);
    CHECK(rel_max_d(ys, yd, (size_t)n * 3) <= 1e-12, "%s: reference multiply sparse vs dense %.3g", what,
          rel_max_d(ys, yd, (size_t)n * 3));
    {
        static const uint32_t flags[2] = {0, RAD_DEVICE_PORTABLE};
        int f;
        for (f = 0; f < 2; ++f) {
            CHECK_RESULT(relight(&ms, RAD_BACKEND_CPU, flags[f], 0, x, fs), RAD_OK);
            CHECK_RESULT(relight(&md, RAD_BACKEND_CPU, flags[f], 0, x, fd), RAD_OK);
            CHECK(rel_max_f(fs, fd, (size_t)n * 3) <= 1e-6, "%s: CPU%s sparse vs dense max rel %.3g", what,
                  f ? " portable" : "", rel_max_f(fs, fd, (size_t)n * 3));
            {
                float *yr = (float *)calloc((size_t)n * 3, sizeof(float));
                size_t k;
                for (k = 0; yr && k < (size_t)n * 3; ++k) yr[k] = (float)yd[k];
                /* the backend decodes with nearest-rounded palettes; the reference above is spec-exact */
                if (yr) CHECK(rad_test_rel_rms_f(fs, yr, (size_t)n * 3) <= 2e-3, "%s: CPU vs reference %.3g", what,
                              rad_test_rel_rms_f(fs, yr, (size_t)n * 3));
                free(yr);
            }
        }
    }
    if (have_cl) {
        uint32_t mt;
        for (mt = 0; mt <= 64; mt += 64) { /* max_tile 64: one tile row per kernel (several chunks) */
            CHECK_RESULT(relight(&ms, RAD_BACKEND_CL, 0, mt, x, fs), RAD_OK);
            CHECK_RESULT(relight(&md, RAD_BACKEND_CL, 0, mt, x, fd), RAD_OK);
            CHECK(rel_max_f(fs, fd, (size_t)n * 3) <= 1e-6, "%s: CL (max_tile %u) sparse vs dense max rel %.3g",
                  what, mt, rel_max_f(fs, fd, (size_t)n * 3));
        }
    }
    free(ys);
    free(yd);
    free(fs);
    free(fd);
}

static void test_rooms(rooms_fixture *fx, int have_cl)
{
    rad_bake_info si, di;
    uint32_t T;
    size_t k;
    TEST_BEGIN("sparse: 4 rooms: tiles dropped, sparse = dense (reference, CPU, CL)");
    CHECK_RESULT(rooms_scene(4, 1.0f, &fx->scene), RAD_OK);
    if (fx->scene) fx->flt = bake_float(fx->scene, 600);
    CHECK(fx->flt != NULL, "float bake of 4 rooms");
    if (fx->flt) {
        rad_bake_get_info(fx->flt, &si);
        fx->n = si.patch_count;
        CHECK_RESULT(compress(fx->flt, 0, 0, &fx->sparse), RAD_OK);
        CHECK_RESULT(compress(fx->flt, 0, 1, &fx->dense), RAD_OK);
    }
    if (fx->sparse && fx->dense) {
        rad_bake_get_info(fx->sparse, &si);
        rad_bake_get_info(fx->dense, &di);
        T = (((fx->n + 3u) & ~3u) + 63u) / 64u;
        printf("  n = %u: %u of %u tiles stored (64 texels), %llu bytes sparse vs %llu dense (shift %g, "
               "%llu outliers, %u settings tried)\n", fx->n, si.tiles_stored, si.tiles_total,
               (unsigned long long)si.bytes_matrix, (unsigned long long)di.bytes_matrix, si.shift,
               (unsigned long long)si.outlier_count, si.target_candidates);
        CHECK(fx->n % 64 != 0, "n = %u should not be a multiple of the tile (edge tiles padded)", fx->n);
        CHECK(si.tile_size == 64 && si.tiles_total == T * T, "tile size %u, total %u (T = %u)", si.tile_size,
              si.tiles_total, T);
        CHECK(si.tiles_stored > 0 && si.tiles_stored < si.tiles_total, "tile_count %u < T^2 = %u", si.tiles_stored,
              si.tiles_total);
        CHECK(si.bytes_matrix < di.bytes_matrix, "sparse stores fewer bytes");
        CHECK(di.tile_size == 0 && di.tiles_stored == 0 && di.tiles_total == 0, "dense reports no tiles");
        CHECK(si.s_rel_rmse == di.s_rel_rmse && si.log_rmse == di.log_rmse, "same measured errors");
        fx->x = (float *)calloc((size_t)fx->n * 3, sizeof(float));
        for (k = 0; fx->x && k < (size_t)fx->n * 3; ++k) fx->x[k] = (float)(rnd() % 1000) / 1000.0f;
        if (fx->x) compare_views("4 rooms, tile 64", fx->sparse, fx->dense, fx->x, fx->n, have_cl);
        {
            /* the decoded image as exported: the same texels */
            uint32_t side = 0;
            uint8_t *a, *b;
            rad_bake_log_image(fx->sparse, 1, NULL, 0, &side);
            a = (uint8_t *)malloc((size_t)side * side * 3);
            b = (uint8_t *)malloc((size_t)side * side * 3);
            CHECK(a && b && rad_bake_log_image(fx->sparse, 1, a, (size_t)side * side * 3, &side) == RAD_OK &&
                      rad_bake_log_image(fx->dense, 1, b, (size_t)side * side * 3, &side) == RAD_OK &&
                      memcmp(a, b, (size_t)side * side * 3) == 0,
                  "decoded log image sparse = dense");
            free(a);
            free(b);
        }
    }
    TEST_END();
}

/* ------------------------------------------------------------ 4. other tile sizes, edge tiles */
static void test_tile_sizes(const rooms_fixture *fx, int have_cl)
{
    static const uint32_t sizes[3] = {4, 20, 32};
    int i;
    TEST_BEGIN("sparse: tile sizes 4, 20, 32 (n4 not a multiple): sparse = dense of the same tile size");
    if (!fx->flt || !fx->x) {
        CHECK(0, "no fixture");
        TEST_END();
        return;
    }
    for (i = 0; i < 3; ++i) {
        rad_bake *s = NULL, *d = NULL;
        rad_bake_info si;
        char what[64];
        CHECK_RESULT(compress(fx->flt, sizes[i], 0, &s), RAD_OK);
        CHECK_RESULT(compress(fx->flt, sizes[i], 1, &d), RAD_OK);
        if (s && d) {
            uint32_t n4 = (fx->n + 3u) & ~3u;
            rad_bake_get_info(s, &si);
            printf("  tile %u: %u of %u tiles stored (n4 %% tile = %u)\n", sizes[i], si.tiles_stored, si.tiles_total,
                   n4 % sizes[i]);
            if (sizes[i] == 4) /* an index word per 8-byte block: sparse only pays with > 1/3 empty blocks */
                CHECK(si.tile_size == 0 || si.tiles_stored < si.tiles_total, "tile 4: %u of %u", si.tiles_stored,
                      si.tiles_total);
            else
                CHECK(si.tile_size == sizes[i] && si.tiles_stored < si.tiles_total, "tile %u: %u of %u", sizes[i],
                      si.tiles_stored, si.tiles_total);
            if (sizes[i] != 4) CHECK(n4 % sizes[i] != 0, "tile %u divides n4 = %u", sizes[i], n4);
            snprintf(what, sizeof what, "tile %u", sizes[i]);
            compare_views(what, s, d, fx->x, fx->n, have_cl && sizes[i] != 4);
        }
        rad_bake_destroy(s);
        rad_bake_destroy(d);
    }
    TEST_END();
}

static void test_tile_validation(const rooms_fixture *fx)
{
    static const uint32_t bad[6] = {1, 2, 3, 6, 65540, 0x80000000u};
    int i;
    TEST_BEGIN("sparse: tile sizes that are not multiples of 4 in 4..65536 are refused");
    if (!fx->flt) {
        CHECK(0, "no fixture");
        TEST_END();
        return;
    }
    for (i = 0; i < 6; ++i) {
        rad_bake *s = (rad_bake *)&g_threads;
        CHECK_RESULT(compress(fx->flt, bad[i], 0, &s), RAD_ERROR_INVALID_ARGUMENT);
        CHECK(s == NULL, "output cleared (tile %u)", bad[i]);
        s = NULL;
        CHECK_RESULT(compress(fx->flt, bad[i], 1, &s), RAD_ERROR_INVALID_ARGUMENT); /* dense too */
        rad_bake_destroy(s);
    }
    TEST_END();
}

/* ------------------------------------------------------------ 5. files */
typedef struct radb_file {
    unsigned char *d;
    size_t size;
    uint32_t count, type[64];
    uint64_t off[64], len[64];
} radb_file;

static uint32_t rd32(const unsigned char *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}
static uint64_t rd64(const unsigned char *b) { return (uint64_t)rd32(b) | ((uint64_t)rd32(b + 4) << 32); }
static void wr32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)v;
    b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16);
    b[3] = (unsigned char)(v >> 24);
}

static int radb_parse(radb_file *f)
{
    uint32_t i;
    if (f->size < 64) return 0;
    f->count = rd32(f->d + 16);
    if (f->count == 0 || f->count > 64 || 64 + (size_t)f->count * 32 > f->size) return 0;
    for (i = 0; i < f->count; ++i) {
        const unsigned char *e = f->d + 64 + (size_t)i * 32;
        f->type[i] = rd32(e);
        f->off[i] = rd64(e + 8);
        f->len[i] = rd64(e + 16);
    }
    return 1;
}

static int radb_find(const radb_file *f, uint32_t type)
{
    uint32_t i;
    for (i = 0; i < f->count; ++i)
        if (f->type[i] == type) return (int)i;
    return -1;
}

/* Section i's CRC, then the table's and the header's (radb.c's layout). */
static void radb_fix(const radb_file *f, unsigned char *d, uint32_t i)
{
    wr32(d + 64 + (size_t)i * 32 + 24, rad__crc32(0, d + f->off[i], (size_t)f->len[i]));
    wr32(d + 36, rad__crc32(0, d + 64, (size_t)f->count * 32));
    wr32(d + 32, 0);
    wr32(d + 32, rad__crc32(0, d, 64));
}

static rad_result load_mem(const unsigned char *d, size_t size)
{
    rad_bake *b = (rad_bake *)&g_threads;
    rad_result r = rad_bake_load_memory(d, size, &g_hooks, &b);
    if (!r) rad_bake_destroy(b);
    else if (b) r = -999; /* the output must be cleared on failure */
    return r;
}

enum { SEC_COMP = 7, SEC_BC1 = 9, SEC_TILES = 12 };

/* One 32-bit word of section `type` at byte `at` set to value, CRCs fixed: the load result. */
static rad_result word_case(const radb_file *f, uint32_t type, size_t at, uint32_t value)
{
    int i = radb_find(f, type);
    unsigned char *c;
    rad_result r;
    if (i < 0 || at + 4 > f->len[i]) return -998;
    c = (unsigned char *)malloc(f->size);
    if (!c) return RAD_ERROR_OUT_OF_MEMORY;
    memcpy(c, f->d, f->size);
    wr32(c + f->off[i] + at, value);
    radb_fix(f, c, (uint32_t)i);
    r = load_mem(c, f->size);
    free(c);
    return r;
}

static void test_files(const rooms_fixture *fx)
{
    radb_file f;
    rad_bake *back = NULL;
    rad_matrix a, b;
    char path[] = "/tmp/rad_sparse_XXXXXX";
    int fd;
    TEST_BEGIN("sparse: .radb round trip keeps the tile index and the blocks");
    memset(&f, 0, sizeof f);
    if (!fx->sparse) {
        CHECK(0, "no sparse bake");
        TEST_END();
        return;
    }
    CHECK_RESULT(rad_bake_save_memory(fx->sparse, NULL, 0, &f.size), RAD_OK);
    f.d = (unsigned char *)malloc(f.size);
    CHECK(f.d && rad_bake_save_memory(fx->sparse, f.d, f.size, &f.size) == RAD_OK && radb_parse(&f), "save");
    CHECK(radb_find(&f, SEC_TILES) >= 0, "TILES section written");
    CHECK(rd32(f.d + 8) == 1, "still format version 1 (a new section, not a new version)");
    if (f.d) CHECK_RESULT(rad_bake_load_memory(f.d, f.size, &g_hooks, &back), RAD_OK);
    if (back) {
        rad_bake_info i1, i2;
        rad_bake_get_matrix(fx->sparse, RAD_MATRIX_BC1, &a);
        rad_bake_get_matrix(back, RAD_MATRIX_BC1, &b);
        rad_bake_get_info(fx->sparse, &i1);
        rad_bake_get_info(back, &i2);
        CHECK(b.tile_row_start && a.tile_size == b.tile_size && a.tile_count == b.tile_count &&
                  memcmp(a.tile_row_start, b.tile_row_start, 4 * ((size_t)(a.n4 + a.tile_size - 1) / a.tile_size + 1)) == 0 &&
                  memcmp(a.tile_col, b.tile_col, 4 * (size_t)a.tile_count) == 0,
              "tile index");
        CHECK(a.block_bytes == b.block_bytes && memcmp(a.blocks, b.blocks, a.block_bytes) == 0, "blocks");
        CHECK(i1.tiles_stored == i2.tiles_stored && i1.tiles_total == i2.tiles_total && i1.tile_size == i2.tile_size &&
                  i1.bytes_matrix == i2.bytes_matrix,
              "info: tiles %u/%u vs %u/%u, bytes %llu vs %llu", i1.tiles_stored, i1.tiles_total, i2.tiles_stored,
              i2.tiles_total, (unsigned long long)i1.bytes_matrix, (unsigned long long)i2.bytes_matrix);
        if (fx->x) {
            float *y1 = (float *)calloc((size_t)fx->n * 3, sizeof(float)), *y2 = (float *)calloc((size_t)fx->n * 3, sizeof(float));
            CHECK(y1 && y2 && relight(&a, RAD_BACKEND_CPU, 0, 0, fx->x, y1) == RAD_OK &&
                      relight(&b, RAD_BACKEND_CPU, 0, 0, fx->x, y2) == RAD_OK &&
                      memcmp(y1, y2, (size_t)fx->n * 3 * sizeof(float)) == 0,
                  "loaded bake relights identically");
            free(y1);
            free(y2);
        }
        rad_bake_destroy(back);
        back = NULL;
    }
    /* through a real file too */
    fd = mkstemp(path);
    if (fd >= 0) {
        close(fd);
        CHECK_RESULT(rad_bake_save(fx->sparse, path), RAD_OK);
        CHECK_RESULT(rad_bake_load(path, &g_hooks, &back), RAD_OK);
        rad_bake_destroy(back);
        remove(path);
    }
    TEST_END();

    TEST_BEGIN("sparse: a corrupted tile index is refused (RAD_ERROR_FORMAT, or CRC when not fixed)");
    if (f.d && radb_find(&f, SEC_TILES) >= 0) {
        int it = radb_find(&f, SEC_TILES), ic = radb_find(&f, SEC_COMP);
        const unsigned char *ts = f.d + f.off[it];
        uint32_t tile = rd32(ts), T = rd32(ts + 4), cnt = rd32(ts + 8);
        size_t rs = 16, col = 16 + 4 * ((size_t)T + 1);
        uint32_t k, row_with_two = T;
        /* a tile row holding two tiles or more (to break the column order inside it) */
        for (k = 0; k < T && row_with_two == T; ++k)
            if (rd32(ts + rs + 4 * ((size_t)k + 1)) - rd32(ts + rs + 4 * (size_t)k) >= 2) row_with_two = k;
        CHECK(T == (((fx->n + 3u) & ~3u) + tile - 1) / tile, "T in the file");
        CHECK_RESULT(word_case(&f, SEC_TILES, 0, 6), RAD_ERROR_FORMAT);           /* tile 6 */
        CHECK_RESULT(word_case(&f, SEC_TILES, 0, 0), RAD_ERROR_FORMAT);           /* tile 0 */
        CHECK_RESULT(word_case(&f, SEC_TILES, 0, 131072), RAD_ERROR_FORMAT);      /* above the limit */
        CHECK_RESULT(word_case(&f, SEC_TILES, 0, tile * 2), RAD_ERROR_FORMAT);    /* T no longer matches */
        CHECK_RESULT(word_case(&f, SEC_TILES, 4, T + 1), RAD_ERROR_FORMAT);       /* T wrong */
        CHECK_RESULT(word_case(&f, SEC_TILES, 4, 0xFFFFFFFFu), RAD_ERROR_FORMAT); /* T huge */
        CHECK_RESULT(word_case(&f, SEC_TILES, 8, cnt + 1), RAD_ERROR_FORMAT);     /* count vs sizes */
        CHECK_RESULT(word_case(&f, SEC_TILES, 8, 0xFFFFFFFFu), RAD_ERROR_FORMAT); /* count > T^2 */
        CHECK_RESULT(word_case(&f, SEC_TILES, 12, 1), RAD_ERROR_FORMAT);          /* reserved word */
        CHECK_RESULT(word_case(&f, SEC_TILES, rs, 1), RAD_ERROR_FORMAT);          /* row_start[0] != 0 */
        CHECK_RESULT(word_case(&f, SEC_TILES, rs + 4 * (size_t)T, cnt - 1), RAD_ERROR_FORMAT); /* last != count */
        CHECK_RESULT(word_case(&f, SEC_TILES, rs + 4, 0xFFFFFFF0u), RAD_ERROR_FORMAT);        /* beyond count */
        if (T >= 3) /* row starts decreasing: row 1 starts after row 2 */
            CHECK_RESULT(word_case(&f, SEC_TILES, rs + 4, rd32(ts + rs + 8) + 1), RAD_ERROR_FORMAT);
        CHECK_RESULT(word_case(&f, SEC_TILES, col, T), RAD_ERROR_FORMAT);          /* column = T */
        CHECK_RESULT(word_case(&f, SEC_TILES, col, 0x80000000u), RAD_ERROR_FORMAT);
        if (row_with_two < T) {
            size_t at = col + 4 * (size_t)rd32(ts + rs + 4 * (size_t)row_with_two);
            CHECK_RESULT(word_case(&f, SEC_TILES, at + 4, rd32(ts + at)), RAD_ERROR_FORMAT); /* duplicate column */
            CHECK_RESULT(word_case(&f, SEC_TILES, at, rd32(ts + at + 4) + 1), RAD_ERROR_FORMAT); /* descending */
        } else {
            CHECK(0, "no tile row with two stored tiles to corrupt");
        }
        /* COMP's block bytes disagree with the index (+ one tile), and the floor-tile edge */
        CHECK_RESULT(word_case(&f, SEC_COMP, 60, rd32(f.d + f.off[ic] + 60) + tile / 4 * (tile / 4) * 8),
                     RAD_ERROR_FORMAT);
        CHECK_RESULT(word_case(&f, SEC_COMP, 68, 6), RAD_ERROR_FORMAT);
        /* the TILES section typed as unknown: the reader skips it and the dense size check fails */
        {
            unsigned char *c = (unsigned char *)malloc(f.size);
            if (c) {
                memcpy(c, f.d, f.size);
                wr32(c + 64 + (size_t)it * 32, 200);
                radb_fix(&f, c, (uint32_t)it);
                CHECK_RESULT(load_mem(c, f.size), RAD_ERROR_FORMAT);
                /* a flipped byte in the index without fixing the CRC */
                memcpy(c, f.d, f.size);
                c[f.off[it] + col] ^= 1;
                CHECK_RESULT(load_mem(c, f.size), RAD_ERROR_CRC);
                free(c);
            }
        }
        CHECK_RESULT(load_mem(f.d, f.size), RAD_OK); /* control */
    } else {
        CHECK(0, "no TILES section");
    }
    TEST_END();

    TEST_BEGIN("sparse: corrupted views are refused by the reference multiply and the backends");
    if (fx->sparse && fx->x) {
        rad_matrix m, bad;
        uint32_t T, *rs, *col;
        double *y = (double *)calloc((size_t)fx->n * 3, sizeof(double));
        int backends[2] = {RAD_BACKEND_CPU, RAD_BACKEND_CL}, bi;
        rad_bake_get_matrix(fx->sparse, RAD_MATRIX_BC1, &m);
        T = (m.n4 + m.tile_size - 1) / m.tile_size;
        rs = (uint32_t *)malloc(4 * ((size_t)T + 1));
        col = (uint32_t *)malloc(4 * ((size_t)m.tile_count + 1));
        if (y && rs && col) {
            memcpy(rs, m.tile_row_start, 4 * ((size_t)T + 1));
            memcpy(col, m.tile_col, 4 * (size_t)m.tile_count);
            for (bi = 0; bi < 2; ++bi) {
                int be = backends[bi];
                if (be == RAD_BACKEND_CL && !cl_available()) continue;
                bad = m;
                bad.tile_size = 6;
                CHECK_RESULT(upload_only(&bad, be), RAD_ERROR_INVALID_ARGUMENT);
                bad = m;
                bad.block_bytes -= 8;
                CHECK_RESULT(upload_only(&bad, be), RAD_ERROR_INVALID_ARGUMENT);
                bad = m;
                bad.tile_count += 1;
                CHECK_RESULT(upload_only(&bad, be), RAD_ERROR_INVALID_ARGUMENT);
                bad = m;
                bad.tile_row_start = rs;
                bad.tile_col = col;
                col[0] = T;
                CHECK_RESULT(upload_only(&bad, be), RAD_ERROR_INVALID_ARGUMENT);
                col[0] = m.tile_col[0];
                rs[1] = rs[T] + 1;
                CHECK_RESULT(upload_only(&bad, be), RAD_ERROR_INVALID_ARGUMENT);
                rs[1] = m.tile_row_start[1];
                CHECK_RESULT(upload_only(&bad, be), RAD_OK); /* restored: accepted */
            }
            bad = m;
            bad.tile_size = 0;
            CHECK_RESULT(rad_matrix_multiply_reference(&bad, fx->x, y), RAD_ERROR_INVALID_ARGUMENT);
            bad = m;
            bad.block_bytes += 8;
            CHECK_RESULT(rad_matrix_multiply_reference(&bad, fx->x, y), RAD_ERROR_INVALID_ARGUMENT);
        }
        free(y);
        free(rs);
        free(col);
    } else {
        CHECK(0, "no fixture");
    }
    TEST_END();
    free(f.d);
}

/* ------------------------------------------------------------ 6. Cornell stays dense */
static void test_cornell_dense(void)
{
    rad_cli_scene cs;
    char err[256];
    rad_bake *fb = NULL, *cb = NULL;
    TEST_BEGIN("sparse: the Cornell box has no zero tile and stays dense");
    memset(&cs, 0, sizeof cs);
    CHECK_RESULT(rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err), RAD_OK);
    if (cs.scene) fb = bake_float(cs.scene, 700);
    CHECK(fb != NULL, "bake");
    if (fb) CHECK_RESULT(compress(fb, 0, 0, &cb), RAD_OK);
    if (cb) {
        rad_matrix m;
        rad_bake_info in;
        size_t nb, T, tb = 16, ty, tx, by, bx, zero_tiles = 0;
        rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &m);
        rad_bake_get_info(cb, &in);
        CHECK(m.tile_row_start == NULL && in.tiles_total == 0, "stored dense");
        nb = m.n4 / 4;
        T = (nb + tb - 1) / tb;
        for (ty = 0; ty < T; ++ty)
            for (tx = 0; tx < T; ++tx) {
                int zero = 1;
                for (by = ty * tb; by < nb && by < ty * tb + tb && zero; ++by)
                    for (bx = tx * tb; bx < nb && bx < tx * tb + tb; ++bx)
                        if (!rad__bc1_block_is_zero((const uint8_t *)m.blocks + 8 * (by * nb + bx))) {
                            zero = 0;
                            break;
                        }
                zero_tiles += (size_t)zero;
            }
        printf("  Cornell n = %u: %lu of %lu tiles of 64 texels are zero\n", m.n, (unsigned long)zero_tiles,
               (unsigned long)(T * T));
        CHECK(zero_tiles == 0, "zero tiles in the Cornell box");
    }
    rad_bake_destroy(cb);
    rad_bake_destroy(fb);
    rad_cli_scene_free(&cs);
    TEST_END();
}

/* ------------------------------------------------------------ 7. all-zero S */
static void test_all_zero(void)
{
    rad_scene *s = NULL;
    rad_bake *fb = NULL, *cb = NULL, *back = NULL;
    TEST_BEGIN("sparse: black rooms (S = 0): no tile stored, multiply 0, round trip");
    CHECK_RESULT(rooms_scene(2, 0.0f, &s), RAD_OK);
    if (s) fb = bake_float(s, 150);
    CHECK(fb != NULL, "bake");
    if (fb) {
        /* tile 4 (one block per tile): every block is empty, so the index-only form wins */
        rad_bake *c4 = NULL;
        rad_matrix m4;
        CHECK_RESULT(compress(fb, 4, 0, &c4), RAD_OK);
        if (c4) {
            rad_bake_get_matrix(c4, RAD_MATRIX_BC1, &m4);
            CHECK(m4.tile_row_start && m4.tile_size == 4 && m4.tile_count == 0, "tile 4: sparse with no tile");
        }
        rad_bake_destroy(c4);
        CHECK_RESULT(compress(fb, 0, 0, &cb), RAD_OK);
    }
    if (cb) {
        rad_matrix m;
        rad_bake_info in;
        float *x, *y;
        double *yr;
        size_t size = 0, k;
        unsigned char *buf;
        int ok = 1;
        rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &m);
        rad_bake_get_info(cb, &in);
        CHECK(m.tile_row_start && m.tile_count == 0 && m.block_bytes == 0 && in.tiles_stored == 0,
              "tile_count %u, block bytes %lu", m.tile_count, (unsigned long)m.block_bytes);
        x = (float *)calloc((size_t)m.n * 3, sizeof(float));
        y = (float *)calloc((size_t)m.n * 3, sizeof(float));
        yr = (double *)calloc((size_t)m.n * 3, sizeof(double));
        for (k = 0; x && k < (size_t)m.n * 3; ++k) x[k] = 1.0f;
        if (x && y && yr) {
            CHECK_RESULT(rad_matrix_multiply_reference(&m, x, yr), RAD_OK);
            CHECK_RESULT(relight(&m, RAD_BACKEND_CPU, 0, 0, x, y), RAD_OK);
            for (k = 0; k < (size_t)m.n * 3; ++k) ok &= y[k] == 0.0f && yr[k] == 0.0;
            CHECK(ok, "y = 0");
            if (cl_available()) {
                CHECK_RESULT(relight(&m, RAD_BACKEND_CL, 0, 0, x, y), RAD_OK);
                for (k = 0; k < (size_t)m.n * 3; ++k) ok &= y[k] == 0.0f;
                CHECK(ok, "CL: y = 0");
            }
        }
        rad_bake_save_memory(cb, NULL, 0, &size);
        buf = (unsigned char *)malloc(size);
        CHECK(buf && rad_bake_save_memory(cb, buf, size, &size) == RAD_OK, "save");
        if (buf) CHECK_RESULT(rad_bake_load_memory(buf, size, &g_hooks, &back), RAD_OK);
        free(buf);
        free(x);
        free(y);
        free(yr);
    }
    rad_bake_destroy(back);
    rad_bake_destroy(cb);
    rad_bake_destroy(fb);
    rad_scene_destroy(s);
    TEST_END();
}

int main(void)
{
    rooms_fixture fx;
    int have_cl;
    memset(&g_hooks, 0, sizeof g_hooks);
    g_threads = rad_threads_count();
    rad_threads_hooks(&g_hooks, &g_threads);
    memset(&fx, 0, sizeof fx);
    have_cl = cl_available();
    if (!have_cl) TEST_SKIP("sparse: OpenCL comparisons", "no OpenCL device");
    test_zero_blocks();
    test_generator();
    test_rooms(&fx, have_cl);
    test_tile_sizes(&fx, have_cl);
    test_tile_validation(&fx);
    test_files(&fx);
    test_cornell_dense();
    test_all_zero();
    rad_bake_destroy(fx.sparse);
    rad_bake_destroy(fx.dense);
    rad_bake_destroy(fx.flt);
    rad_scene_destroy(fx.scene);
    free(fx.x);
    return TEST_EXIT();
}
