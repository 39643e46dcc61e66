/* test_radb.c - the .radb format's version and compatibility, and regressions for the two
 * reader findings of the fuzzing campaign (docs/robustness.md, "Findings"):
 *  - the format version: RAD_FILE_VERSION is what a save writes (header word at byte 8) and
 *    what rad_bake_info.file_version reports, for a new bake and a loaded one; a newer
 *    version is refused with RAD_ERROR_VERSION;
 *  - files written before the API numbered the reorderings and encoder qualities from 1 (0 =
 *    default) still load and report the method and level they were made with, and a bake
 *    saved now stores the same codes as then (tests/fuzz/corpus/radb);
 *  - finding 1: a zero-size section that is not at the end of the file made the loader's
 *    padding scan loop forever;
 *  - finding 2: a BC1 bake with a row whose true dense sum is 0 in a channel (but not its BC1
 *    decode) saved a row scale of 0 that its own reader refused;
 *  - the optional sections (NAMES, PATCH_MATS, UVS): written when there is something to keep,
 *    read back exactly, corrupted ones refused. */
#include "rad.h"
#include "helpers.h"
#include "test.h"

#include <stdint.h>

/* Offset of the table entry of section type, or 0. */
static size_t find_entry(const unsigned char *d, uint32_t type)
{
    uint32_t count = rad_test_rd32(d + 16), i;
    for (i = 0; i < count; ++i)
        if (rad_test_rd32(d + 64 + 32 * (size_t)i) == type) return 64 + 32 * (size_t)i;
    return 0;
}

static unsigned char *save_bytes(const rad_bake *b, size_t extra, size_t *size)
{
    unsigned char *buf;
    *size = 0;
    if (rad_bake_save_memory(b, NULL, 0, size) != RAD_OK) return NULL;
    buf = (unsigned char *)calloc(1, *size + extra);
    if (buf && rad_bake_save_memory(b, buf, *size, size) != RAD_OK) {
        free(buf);
        buf = NULL;
    }
    return buf;
}

static unsigned char *read_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    long len;
    *size = 0;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (len = ftell(f)) > 0 && fseek(f, 0, SEEK_SET) == 0) {
        buf = (unsigned char *)malloc((size_t)len);
        if (buf && fread(buf, 1, (size_t)len, f) == (size_t)len) {
            *size = (size_t)len;
        } else {
            free(buf);
            buf = NULL;
        }
    }
    fclose(f);
    return buf;
}

/* Two facing unit quads: a floor (y = 0, up) of albedo albedo_floor and a ceiling (y = 1,
 * down) that emits, of albedo albedo_ceiling. */
static rad_scene *floor_ceiling(const float albedo_floor[3], const float albedo_ceiling[3])
{
    static const float P[] = {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1};
    static const uint32_t I[] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7};
    static const uint32_t M[] = {0, 0, 1, 1};
    rad_material mats[2];
    rad_scene_desc d;
    rad_scene *s = NULL;
    int k;
    memset(mats, 0, sizeof mats);
    for (k = 0; k < 3; ++k) {
        mats[0].albedo[k] = albedo_floor[k];
        mats[1].albedo[k] = albedo_ceiling[k];
        mats[1].emission[k] = 1.0f;
    }
    memset(&d, 0, sizeof d);
    d.positions = P;
    d.vertex_count = 8;
    d.indices = I;
    d.triangle_count = 4;
    d.triangle_materials = M;
    d.materials = mats;
    d.material_count = 2;
    return rad_scene_create(&d, &s) == RAD_OK ? s : NULL;
}

static rad_bake *bake_bc1(const rad_scene *s, uint32_t bounces, uint32_t reorder, uint32_t outlier_mode, int dense)
{
    rad_bake_desc bd;
    rad_bake *b = NULL;
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.voxel_size = 0.5f;
    bd.bounces = bounces;
    bd.compress.format = RAD_FORMAT_BC1;
    bd.compress.reorder = reorder;
    bd.compress.outlier_mode = outlier_mode;
    bd.compress.dense = dense;
    return rad_bake_create(&bd, &b) == RAD_OK ? b : NULL;
}

static void test_file_version(void)
{
    static const float grey[3] = {0.6f, 0.6f, 0.6f};
    rad_scene *s = floor_ceiling(grey, grey);
    rad_bake *b = s ? bake_bc1(s, 2, RAD_REORDER_DEFAULT, RAD_OUTLIERS_DEFAULT, 0) : NULL, *l = NULL;
    rad_bake_info info;
    unsigned char *d;
    size_t size = 0;
    TEST_BEGIN("radb: RAD_FILE_VERSION is written, reported by new and loaded bakes, newer refused");
    CHECK(RAD_FILE_VERSION >= 1, "RAD_FILE_VERSION %d", RAD_FILE_VERSION);
    CHECK(b != NULL, "bake");
    if (!b) {
        TEST_END();
        rad_scene_destroy(s);
        return;
    }
    rad_bake_get_info(b, &info);
    CHECK(info.file_version == RAD_FILE_VERSION, "new bake reports file version %u", info.file_version);
    d = save_bytes(b, 0, &size);
    CHECK(d && size > 64, "save");
    if (d) {
        CHECK(rad_test_rd32(d + 8) == RAD_FILE_VERSION, "header version word %u", rad_test_rd32(d + 8));
        CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &l), RAD_OK);
        if (l) {
            rad_bake_get_info(l, &info);
            CHECK(info.file_version == RAD_FILE_VERSION, "loaded bake reports file version %u", info.file_version);
            rad_bake_destroy(l);
            l = NULL;
        }
        /* the version word's place is fixed: a newer file is named as such */
        rad_test_wr32(d + 8, RAD_FILE_VERSION + 1);
        rad_test_radb_fix_header_crc(d);
        CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &l), RAD_ERROR_VERSION);
        CHECK(l == NULL, "a refused file gave a bake");
        rad_test_wr32(d + 8, 0);
        rad_test_radb_fix_header_crc(d);
        CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &l), RAD_ERROR_FORMAT);
        free(d);
    }
    rad_bake_destroy(b);
    rad_scene_destroy(s);
    TEST_END();
}

/* COMP words 9 and 10: the reordering code and encoder level a file stores. */
static void comp_codes(const unsigned char *d, uint32_t *reorder_code, uint32_t *level)
{
    size_t e = find_entry(d, 7 /* COMP */);
    *reorder_code = *level = 0xFFFFFFFFu;
    if (!e) return;
    *reorder_code = rad_test_rd32(d + rad_test_rd64(d + e + 8) + 36);
    *level = rad_test_rd32(d + rad_test_rd64(d + e + 8) + 40);
}

static void test_old_files(void)
{
    /* the seeds were written by earlier versions of rad, with these settings (make_seeds.c) */
    static const struct {
        const char *file;
        uint32_t reorder, quality, reorder_code, level;
    } seeds[] = {
        {"tests/fuzz/corpus/radb/bc1-chain-q0.radb", RAD_REORDER_CHAIN, RAD_QUALITY_FAST, 2, 0},
        {"tests/fuzz/corpus/radb/bc1-curve-q2-float-ff.radb", RAD_REORDER_CURVE, RAD_QUALITY_BEST, 1, 2},
        {"tests/fuzz/corpus/radb/bc1-none-q1-k3.radb", RAD_REORDER_NONE, RAD_QUALITY_NORMAL, 0, 1},
        {"tests/fuzz/corpus/radb/bc1-sketch-abs.radb", RAD_REORDER_SKETCH, RAD_QUALITY_NORMAL, 3, 1},
    };
    size_t i;
    TEST_BEGIN("radb: files from before the renumbered enums load, report their method and level, re-save the same");
    for (i = 0; i < sizeof seeds / sizeof seeds[0]; ++i) {
        size_t size = 0, size2 = 0;
        unsigned char *d = read_file(seeds[i].file, &size), *d2;
        rad_bake *b = NULL;
        rad_bake_info info;
        uint32_t code, level;
        CHECK(d != NULL, "%s not found (run from the repository root)", seeds[i].file);
        if (!d) continue;
        comp_codes(d, &code, &level);
        CHECK(code == seeds[i].reorder_code && level == seeds[i].level, "%s stores %u/%u", seeds[i].file, code, level);
        CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &b), RAD_OK);
        if (b) {
            rad_bake_get_info(b, &info);
            CHECK(info.format == RAD_FORMAT_BC1 && info.reorder == seeds[i].reorder && info.quality == seeds[i].quality,
                  "%s: reorder %u quality %u, expected %u %u", seeds[i].file, info.reorder, info.quality,
                  seeds[i].reorder, seeds[i].quality);
            CHECK(info.file_version == 1, "%s: file version %u", seeds[i].file, info.file_version);
            /* saved again: the same codes in COMP (the writer maps back to the file's numbers) */
            d2 = save_bytes(b, 0, &size2);
            CHECK(d2 != NULL, "re-save");
            if (d2) {
                comp_codes(d2, &code, &level);
                CHECK(code == seeds[i].reorder_code && level == seeds[i].level, "%s re-saved with %u/%u", seeds[i].file,
                      code, level);
            }
            free(d2);
            rad_bake_destroy(b);
        }
        free(d);
    }
    TEST_END();
}

static void test_finding_zero_size_section(void)
{
    static const float grey[3] = {0.6f, 0.6f, 0.6f};
    rad_scene *s = floor_ceiling(grey, grey);
    rad_bake *b = s ? bake_bc1(s, 2, RAD_REORDER_CURVE, RAD_OUTLIERS_NONE, 1) : NULL, *l = NULL;
    unsigned char *d = NULL;
    size_t size = 0, e;
    TEST_BEGIN("radb: finding 1, a zero-size section before the end of the file loads (the padding scan ends)");
    CHECK(b != NULL, "bake");
    if (b) d = save_bytes(b, 8, &size);
    CHECK(d != NULL, "save");
    if (d) {
        /* BC1 without outliers: OUTLIERS has size 0 and sits at the end of the file. Eight zero
         * bytes after it put it in the middle (the reproducer of docs/robustness.md). */
        e = find_entry(d, 10 /* OUTLIERS */);
        CHECK(e && rad_test_rd64(d + e + 16) == 0 && rad_test_rd64(d + e + 8) == size, "OUTLIERS: entry %lu, size %llu at %llu of %lu",
              (unsigned long)e, e ? (unsigned long long)rad_test_rd64(d + e + 16) : 0ull,
              e ? (unsigned long long)rad_test_rd64(d + e + 8) : 0ull, (unsigned long)size);
        rad_test_wr64(d + 24, (uint64_t)size + 8u);
        rad_test_radb_fix_header_crc(d);
        CHECK_RESULT(rad_bake_load_memory(d, size + 8, NULL, &l), RAD_OK);
        rad_bake_destroy(l);
        l = NULL;
        /* a non-zero byte there is refused: the bytes around the empty section are checked */
        d[size + 3] = 1;
        CHECK_RESULT(rad_bake_load_memory(d, size + 8, NULL, &l), RAD_ERROR_FORMAT);
        free(d);
    }
    rad_bake_destroy(b);
    rad_scene_destroy(s);
    TEST_END();
}

static void test_finding_zero_row_scale(void)
{
    /* the reproducer of docs/robustness.md: grey floor under an emissive red ceiling; the
     * floor's rows are 0 in G and B, BC1 texels that are 0 in some channels only decode to
     * small non-zero values there, so those row scales are 0 */
    static const float floor_albedo[3] = {0.7f, 0.7f, 0.7f}, ceiling_albedo[3] = {0.2f, 0.0f, 0.0f};
    rad_scene *s = floor_ceiling(floor_albedo, ceiling_albedo);
    rad_bake *b = s ? bake_bc1(s, 2, RAD_REORDER_CURVE, RAD_OUTLIERS_DEFAULT, 0) : NULL, *l = NULL;
    unsigned char *d = NULL;
    size_t size = 0;
    TEST_BEGIN("radb: finding 2, a BC1 bake with zero row scales saves a file its reader loads");
    CHECK(b != NULL, "bake");
    if (b) {
        rad_matrix m, ml;
        size_t i, zeros = 0;
        CHECK_RESULT(rad_bake_get_matrix(b, RAD_MATRIX_BC1, &m), RAD_OK);
        for (i = 0; m.row_scale && i < 3 * (size_t)m.n; ++i) zeros += m.row_scale[i] == 0.0f;
        CHECK(zeros > 0, "no row scale is 0: the case is not exercised");
        d = save_bytes(b, 0, &size);
        CHECK(d != NULL, "save");
        if (d) {
            CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &l), RAD_OK);
            if (l && rad_bake_get_matrix(l, RAD_MATRIX_BC1, &ml) == RAD_OK)
                CHECK(ml.n == m.n && memcmp(ml.row_scale, m.row_scale, 3 * (size_t)m.n * sizeof(float)) == 0,
                      "row scales changed in the round trip");
            rad_bake_destroy(l);
        }
        free(d);
    }
    rad_bake_destroy(b);
    rad_scene_destroy(s);
    TEST_END();
}

/* The bake's view is a rad_camera. Its up vector lives in INFO words 24..26, zero for +y, so
 * files written before it was stored (zeros there) read as +y and re-save byte for byte. */
static void test_camera(void)
{
    static const float grey[3] = {0.5f, 0.5f, 0.5f};
    rad_scene *s = floor_ceiling(grey, grey);
    rad_bake_desc d;
    rad_bake *b = NULL, *l = NULL;
    rad_bake_info info;
    unsigned char *buf = NULL, *old = NULL, *again = NULL;
    size_t size = 0, osize = 0, asize = 0, e;
    TEST_BEGIN("radb: the bake's camera (rad_camera) saves and loads, up included; old files read +y");
    CHECK(s != NULL, "scene");
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.voxel_size = 0.5f;
    d.camera.eye[0] = 0.5f; d.camera.eye[1] = 0.5f; d.camera.eye[2] = 3.0f;
    d.camera.target[0] = 0.5f; d.camera.target[1] = 0.5f;
    d.camera.up[0] = 0.25f; d.camera.up[1] = 1.0f; /* tilted: must survive the file */
    d.camera.fov_deg = 40.0f;
    CHECK_RESULT(rad_bake_create(&d, &b), RAD_OK);
    if (b) {
        buf = save_bytes(b, 0, &size);
        CHECK(buf && rad_bake_load_memory(buf, size, NULL, &l) == RAD_OK, "load");
        if (l) {
            rad_bake_get_info(l, &info);
            CHECK(info.has_camera && info.camera.up[0] == 0.25f && info.camera.up[1] == 1.0f &&
                      info.camera.up[2] == 0.0f && info.camera.eye[2] == 3.0f && info.camera.fov_deg == 40.0f,
                  "loaded camera: up %g %g %g, eye z %g, fov %g", info.camera.up[0], info.camera.up[1],
                  info.camera.up[2], info.camera.eye[2], info.camera.fov_deg);
            rad_bake_destroy(l);
            l = NULL;
        }
        rad_bake_destroy(b);
        b = NULL;
    }
    /* a zero up in the desc means +y, and is stored as zeros (the layout of older files) */
    d.camera.up[0] = d.camera.up[1] = 0.0f;
    CHECK_RESULT(rad_bake_create(&d, &b), RAD_OK);
    if (b) {
        rad_bake_get_info(b, &info);
        CHECK(info.camera.up[0] == 0.0f && info.camera.up[1] == 1.0f && info.camera.up[2] == 0.0f, "default up");
        free(buf);
        buf = save_bytes(b, 0, &size);
        e = buf ? find_entry(buf, 1) : 0;
        CHECK(e != 0, "INFO entry");
        if (e) {
            const unsigned char *w = buf + rad_test_rd64(buf + e + 8) + 4 * 24;
            CHECK(rad_test_rd32(w) == 0 && rad_test_rd32(w + 4) == 0 && rad_test_rd32(w + 8) == 0, "up +y stored as zeros");
        }
        rad_bake_destroy(b);
        b = NULL;
    }
    /* an old file with a camera (a seed written before up was stored) */
    old = read_file("tests/fuzz/corpus/radb/float-k2-ff-camera.radb", &osize);
    CHECK(old != NULL, "seed not found (run from the repository root)");
    if (old && rad_bake_load_memory(old, osize, NULL, &l) == RAD_OK) {
        rad_bake_get_info(l, &info);
        CHECK(info.has_camera && info.camera.up[1] == 1.0f && info.camera.up[0] == 0.0f, "old file: up +y");
        again = save_bytes(l, 0, &asize);
        CHECK(again && asize == osize && memcmp(again, old, osize) == 0, "old file re-saves byte for byte");
        rad_bake_destroy(l);
    } else {
        CHECK(0, "old camera seed does not load");
    }
    /* bad views are refused at bake time (the reader would refuse the file) */
    d.camera.up[1] = 1.0f;
    d.camera.eye[0] = (float)HUGE_VAL;
    CHECK_RESULT(rad_bake_create(&d, &b), RAD_ERROR_NONFINITE);
    d.camera.eye[0] = 0.5f;
    d.camera.fov_deg = 180.0f;
    CHECK_RESULT(rad_bake_create(&d, &b), RAD_ERROR_INVALID_ARGUMENT);
    CHECK(b == NULL, "nothing returned");
    free(buf);
    free(old);
    free(again);
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ material names */
static rad_scene *named_scene(const char *const *names)
{
    static const float P[] = {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1};
    static const uint32_t I[] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7};
    static const uint32_t M[] = {0, 0, 1, 1};
    rad_material mats[3];
    rad_scene_desc d;
    rad_scene *s = NULL;
    int k;
    memset(mats, 0, sizeof mats);
    for (k = 0; k < 3; ++k) {
        mats[0].albedo[k] = mats[1].albedo[k] = mats[2].albedo[k] = 0.5f;
        mats[1].emission[k] = 1.0f;
    }
    memset(&d, 0, sizeof d);
    d.positions = P;
    d.vertex_count = 8;
    d.indices = I;
    d.triangle_count = 4;
    d.triangle_materials = M;
    d.materials = mats;
    d.material_count = 3;
    d.material_names = names;
    return rad_scene_create(&d, &s) == RAD_OK ? s : NULL;
}

/* Recomputes the CRC of the section at table entry e, then the table and header CRCs. */
static void fix_all_crcs(unsigned char *d, size_t e)
{
    uint32_t count = rad_test_rd32(d + 16);
    rad_test_wr32(d + e + 24, rad_test_crc32(d + rad_test_rd64(d + e + 8), (size_t)rad_test_rd64(d + e + 16)));
    rad_test_wr32(d + 36, rad_test_crc32(d + 64, (size_t)count * 32));
    rad_test_radb_fix_header_crc(d);
}

static void test_names(void)
{
    static const char *names[3] = {"floor", "lamp \xc3\xa9", NULL};
    char longname[RAD_NAME_MAX + 2];
    const char *too_long[3];
    rad_scene *s = named_scene(names), *u = named_scene(NULL), *bad;
    rad_bake_desc bd;
    rad_bake *b = NULL, *l = NULL, *ub = NULL, *ul = NULL;
    unsigned char *d = NULL, *ud = NULL;
    size_t size = 0, usize = 0, e;
    const char *nm = NULL;
    uint32_t m = 99;
    TEST_BEGIN("radb: material names are kept by the scene, the bake and the file; unnamed files have no NAMES");
    CHECK(s && u, "scenes");
    if (s) {
        CHECK_RESULT(rad_scene_find_material(s, "lamp \xc3\xa9", &m), RAD_OK);
        CHECK(m == 1, "found %u", m);
        CHECK_RESULT(rad_scene_find_material(s, "lamp", &m), RAD_ERROR_NOT_FOUND);
        CHECK_RESULT(rad_scene_find_material(s, "", &m), RAD_ERROR_NOT_FOUND);
        CHECK_RESULT(rad_scene_get_material(s, 2, NULL, &nm), RAD_OK);
        CHECK(nm && nm[0] == 0, "a NULL name reads as empty");
        CHECK_RESULT(rad_scene_get_material(s, 3, NULL, &nm), RAD_ERROR_INVALID_ARGUMENT);
        memset(&bd, 0, sizeof bd);
        bd.scene = s;
        bd.voxel_size = 0.5f;
        CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
        bd.scene = u;
        if (u) CHECK_RESULT(rad_bake_create(&bd, &ub), RAD_OK);
    }
    if (b) {
        d = save_bytes(b, 0, &size);
        CHECK(d && find_entry(d, 13) != 0, "a named bake writes NAMES");
        if (d) CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &l), RAD_OK);
        if (l) {
            CHECK_RESULT(rad_scene_get_material(rad_bake_scene(l), 0, NULL, &nm), RAD_OK);
            CHECK(nm && strcmp(nm, "floor") == 0, "name 0 '%s'", nm ? nm : "(null)");
            CHECK_RESULT(rad_scene_find_material(rad_bake_scene(l), "lamp \xc3\xa9", &m), RAD_OK);
            CHECK(m == 1, "loaded: found %u", m);
        }
    }
    if (ub) {
        ud = save_bytes(ub, 0, &usize);
        CHECK(ud && find_entry(ud, 13) == 0, "an unnamed bake writes no NAMES");
        if (ud) CHECK_RESULT(rad_bake_load_memory(ud, usize, NULL, &ul), RAD_OK);
        if (ul) CHECK_RESULT(rad_scene_find_material(rad_bake_scene(ul), "floor", &m), RAD_ERROR_NOT_FOUND);
    }
    memset(longname, 'x', sizeof longname - 1);
    longname[sizeof longname - 1] = 0; /* RAD_NAME_MAX + 1 bytes */
    too_long[0] = "a";
    too_long[1] = longname;
    too_long[2] = "c";
    bad = named_scene(too_long);
    CHECK(bad == NULL, "a name longer than RAD_NAME_MAX was accepted");
    rad_scene_destroy(bad);
    longname[RAD_NAME_MAX] = 0;
    bad = named_scene(too_long);
    CHECK(bad != NULL, "a name of RAD_NAME_MAX bytes was refused");
    rad_scene_destroy(bad);
    TEST_END();

    TEST_BEGIN("radb: corrupted NAMES sections are refused with RAD_ERROR_FORMAT (CRCs fixed up)");
    e = d ? find_entry(d, 13) : 0;
    CHECK(e != 0, "no NAMES section");
    if (e) {
        size_t off = (size_t)rad_test_rd64(d + e + 8);
        int t, wrong = 0;
        for (t = 0; t < 6; ++t) {
            unsigned char *c = (unsigned char *)malloc(size);
            rad_bake *x = NULL;
            rad_result r;
            if (!c) continue;
            memcpy(c, d, size);
            switch (t) {
            case 0: rad_test_wr32(c + off, 2); break;                   /* count != material count */
            case 1: rad_test_wr32(c + off + 4, RAD_NAME_MAX + 1); break; /* length above the limit */
            case 2: c[off + 8 + 2] = 0; break;                           /* a NUL inside "floor" */
            case 3: c[off + 8 + 7] = 'z'; break;                         /* padding after "floor" */
            case 4: rad_test_wr32(c + off + 4, 4); break;                /* shorter: bytes left over */
            case 5: rad_test_wr32(c + off + 4, 200); break;              /* longer than the section */
            }
            fix_all_crcs(c, e);
            r = rad_bake_load_memory(c, size, NULL, &x);
            if (r != RAD_ERROR_FORMAT || x) {
                wrong++;
                printf("  case %d: %d\n", t, (int)r);
            }
            rad_bake_destroy(x);
            free(c);
        }
        CHECK(wrong == 0, "%d corruptions not refused", wrong);
    }
    TEST_END();

    TEST_BEGIN("radb: patch materials (PATCH_MATS) are written, and corrupted ones refused with RAD_ERROR_FORMAT");
    e = d ? find_entry(d, 14) : 0;
    CHECK(e != 0, "no PATCH_MATS section");
    if (e) {
        size_t off = (size_t)rad_test_rd64(d + e + 8);
        uint32_t np = rad_test_rd32(d + off), n = (uint32_t)((rad_test_rd64(d + e + 16) - 4 - 8 * (uint64_t)np) / 4 - 1);
        size_t pairs = off + 4 + 4 * ((size_t)n + 1);
        int t, wrong = 0;
        CHECK(n > 0 && np >= n, "%u patches, %u pairs", n, np);
        for (t = 0; t < 5; ++t) {
            unsigned char *c = (unsigned char *)malloc(size);
            rad_bake *x = NULL;
            rad_result r;
            if (!c) continue;
            memcpy(c, d, size);
            switch (t) {
            case 0: rad_test_wr32(c + pairs, 3); break;                          /* material 3 of 3 */
            case 1: rad_test_wr32(c + pairs + 4, 0x3f000000u); break;            /* fraction 0.5: sum != 1 */
            case 2: rad_test_wr32(c + pairs + 4, 0x7fc00000u); break;            /* NaN */
            case 3: rad_test_wr32(c + off + 8, 0); break;                        /* patch 0 gets no pair */
            case 4: rad_test_wr32(c + off, np + 1); break;                       /* pair count vs size */
            }
            fix_all_crcs(c, e);
            r = rad_bake_load_memory(c, size, NULL, &x);
            if (r != RAD_ERROR_FORMAT || x) {
                wrong++;
                printf("  case %d: %d\n", t, (int)r);
            }
            rad_bake_destroy(x);
            free(c);
        }
        CHECK(wrong == 0, "%d corruptions not refused", wrong);
        /* Earlier writers stored sums up to ~1.2e-4 off 1 (areas summed in float): a sum within
         * 1e-3 loads (made exact), one 2e-3 off does not (single fractions above 1 stay refused). Patch 0 with one pair of fraction 1. */
        if (rad_test_rd32(d + off + 8) - rad_test_rd32(d + off + 4) == 1 && rad_test_rd32(d + pairs + 4) == 0x3f800000u) {
            for (t = 0; t < 2; ++t) {
                unsigned char *c = (unsigned char *)malloc(size);
                rad_bake *x = NULL;
                if (!c) continue;
                memcpy(c, d, size);
                rad_test_wr32(c + pairs + 4, t == 0 ? 0x3f7fdf3bu : 0x3f7f7ceeu); /* 0.9995, 0.998 */
                fix_all_crcs(c, e);
                CHECK_RESULT(rad_bake_load_memory(c, size, NULL, &x), t == 0 ? RAD_OK : RAD_ERROR_FORMAT);
                rad_bake_destroy(x);
                free(c);
            }
        } else {
            CHECK(0, "patch 0 of the test bake should hold one material");
        }
    }
    TEST_END();
    free(d);
    free(ud);
    rad_bake_destroy(l);
    rad_bake_destroy(b);
    rad_bake_destroy(ul);
    rad_bake_destroy(ub);
    rad_scene_destroy(s);
    rad_scene_destroy(u);
}

/* INFO words 29..31: the BC1 compression target, the relit error of the setting kept and the
 * settings tried. They round-trip, are zero without COMP, and bad values are refused. */
static void test_compress_target(void)
{
    static const float grey[3] = {0.6f, 0.6f, 0.6f};
    rad_scene *s = floor_ceiling(grey, grey);
    rad_bake_desc d;
    rad_compress_desc cd;
    rad_bake *fb = NULL, *b = NULL, *l = NULL;
    rad_bake_info bi, li;
    unsigned char *buf = NULL, *fbuf = NULL;
    size_t size = 0, fsize = 0, e = 0;
    int t;
    TEST_BEGIN("radb: the BC1 target (INFO 29..31) saves and loads; bad values and targets without COMP refused");
    memset(&d, 0, sizeof d);
    d.scene = s;
    d.voxel_size = 0.25f;
    CHECK_RESULT(rad_bake_create(&d, &fb), RAD_OK);
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    if (fb) CHECK_RESULT(rad_bake_compress(fb, &cd, &b), RAD_OK);
    if (b) {
        rad_bake_get_info(b, &bi);
        CHECK(bi.target_error > 0.0 && bi.target_candidates >= 1, "default target %g, %u tried", bi.target_error,
              bi.target_candidates);
        buf = save_bytes(b, 0, &size);
        e = buf ? find_entry(buf, 1) : 0;
        CHECK(e != 0, "INFO entry");
    }
    if (e) {
        CHECK_RESULT(rad_bake_load_memory(buf, size, NULL, &l), RAD_OK);
        if (l) {
            rad_bake_get_info(l, &li);
            CHECK(li.target_error == (float)bi.target_error && li.target_probe_error == (float)bi.target_probe_error &&
                      li.target_candidates == bi.target_candidates,
                  "loaded %g %g %u, saved %g %g %u", li.target_error, li.target_probe_error, li.target_candidates,
                  bi.target_error, bi.target_probe_error, bi.target_candidates);
            rad_bake_destroy(l);
            l = NULL;
        }
        for (t = 0; t < 4; ++t) {
            /* target 1.5, a negative error, 9 settings tried, a NaN target */
            static const uint32_t word[4] = {29, 30, 31, 29};
            static const uint32_t val[4] = {0x3fc00000u, 0xbf800000u, 9u, 0x7fc00000u};
            unsigned char *c = (unsigned char *)malloc(size);
            if (!c) continue;
            memcpy(c, buf, size);
            rad_test_wr32(c + rad_test_rd64(c + e + 8) + 4 * word[t], val[t]);
            fix_all_crcs(c, e);
            CHECK_RESULT(rad_bake_load_memory(c, size, NULL, &l), RAD_ERROR_FORMAT);
            rad_bake_destroy(l);
            l = NULL;
            free(c);
        }
    }
    /* a float bake writes zeros there, and a target in a file without COMP is refused */
    if (fb) {
        fbuf = save_bytes(fb, 0, &fsize);
        e = fbuf ? find_entry(fbuf, 1) : 0;
        CHECK(e != 0, "float INFO entry");
        if (e) {
            const unsigned char *w = fbuf + rad_test_rd64(fbuf + e + 8) + 4 * 29;
            CHECK(rad_test_rd32(w) == 0 && rad_test_rd32(w + 4) == 0 && rad_test_rd32(w + 8) == 0, "float bake: zeros");
            rad_test_wr32(fbuf + rad_test_rd64(fbuf + e + 8) + 4 * 29, 0x3c23d70au); /* 0.01 */
            fix_all_crcs(fbuf, e);
            CHECK_RESULT(rad_bake_load_memory(fbuf, fsize, NULL, &l), RAD_ERROR_FORMAT);
            rad_bake_destroy(l);
        }
    }
    free(buf);
    free(fbuf);
    rad_bake_destroy(b);
    rad_bake_destroy(fb);
    rad_scene_destroy(s);
    TEST_END();
}

/* ------------------------------------------------------------ lightmap UVs */
/* The UVS section (15): written only for a scene with UVs, loaded back exactly, re-saved byte for
 * byte; a wrong size, NaN or Inf, and a second UVS section refused with RAD_ERROR_FORMAT. */
static void test_uvs(void)
{
    static const float P[] = {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1};
    static const uint32_t I[] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7};
    static const uint32_t M[] = {0, 0, 1, 1};
    /* outside [0,1] on purpose: the file keeps what the scene kept */
    static const float UV[] = {0, 0, 1, 0, 1, 1, 0, 1, 0.25f, 0.5f, 2.0f, -1.0f};
    static const uint32_t UI[] = {0, 2, 1, 0, 3, 2, 4, 5, 3, 4, 3, 0};
    static const char *names[2] = {"floor", "lamp"};
    rad_material mats[2];
    rad_scene_desc sd;
    rad_scene *s = NULL, *plain = NULL;
    rad_bake_desc bd;
    rad_bake *b = NULL, *pb = NULL, *l = NULL;
    unsigned char *d = NULL, *pd = NULL, *d2 = NULL;
    size_t size = 0, psize = 0, size2 = 0, e = 0;
    int k;
    memset(mats, 0, sizeof mats);
    for (k = 0; k < 3; ++k) {
        mats[0].albedo[k] = mats[1].albedo[k] = 0.5f;
        mats[1].emission[k] = 1.0f;
    }
    memset(&sd, 0, sizeof sd);
    sd.positions = P;
    sd.vertex_count = 8;
    sd.indices = I;
    sd.triangle_count = 4;
    sd.triangle_materials = M;
    sd.materials = mats;
    sd.material_count = 2;
    sd.material_names = names;
    TEST_BEGIN("radb: lightmap UVs (UVS) round-trip and re-save byte for byte; scenes without them write no UVS");
    CHECK_RESULT(rad_scene_create(&sd, &plain), RAD_OK);
    sd.uvs = UV;
    sd.uv_count = 6;
    sd.uv_indices = UI;
    CHECK_RESULT(rad_scene_create(&sd, &s), RAD_OK);
    memset(&bd, 0, sizeof bd);
    bd.voxel_size = 0.5f;
    bd.scene = s;
    if (s) CHECK_RESULT(rad_bake_create(&bd, &b), RAD_OK);
    bd.scene = plain;
    if (plain) CHECK_RESULT(rad_bake_create(&bd, &pb), RAD_OK);
    if (pb) {
        pd = save_bytes(pb, 0, &psize);
        CHECK(pd && find_entry(pd, 15) == 0, "a bake without UVs writes no UVS");
    }
    if (b) {
        d = save_bytes(b, 0, &size);
        e = d ? find_entry(d, 15) : 0;
        CHECK(e != 0, "a bake with UVs writes UVS");
        CHECK(!e || rad_test_rd64(d + e + 16) == 4u * 24u, "UVS of %llu bytes", e ? (unsigned long long)rad_test_rd64(d + e + 16) : 0ull);
        CHECK(pd && size == psize + 4u * 24u + 32u, "%zu bytes with UVs, %zu without: not one table entry and 96 bytes more", size,
              psize);
        if (d) CHECK_RESULT(rad_bake_load_memory(d, size, NULL, &l), RAD_OK);
    }
    if (l) {
        rad_scene_info si;
        uint32_t t;
        int same = 1;
        rad_scene_get_info(rad_bake_scene(l), &si);
        CHECK(si.has_uvs == 1, "loaded scene has_uvs %d", si.has_uvs);
        for (t = 0; t < 4; ++t) {
            float a[6], c[6];
            if (rad_scene_get_triangle_uvs(rad_bake_scene(b), t, a) || rad_scene_get_triangle_uvs(rad_bake_scene(l), t, c) ||
                memcmp(a, c, sizeof a) != 0)
                same = 0;
            for (k = 0; k < 3; ++k)
                if (a[2 * k] != UV[2 * UI[3 * t + (uint32_t)k]] || a[2 * k + 1] != UV[2 * UI[3 * t + (uint32_t)k] + 1]) same = 0;
        }
        CHECK(same, "loaded UVs differ from the scene's");
        d2 = save_bytes(l, 0, &size2);
        CHECK(d2 && size2 == size && memcmp(d2, d, size) == 0, "re-saved file differs");
    }
    {
        /* the fuzz seed with UVS (tests/fuzz/make_seeds.c) loads with them and re-saves the same */
        size_t ssize = 0, rsize = 0;
        unsigned char *sd8 = read_file("tests/fuzz/corpus/radb/float-k2-uvs.radb", &ssize), *rs = NULL;
        rad_bake *sb = NULL;
        CHECK(sd8 && find_entry(sd8, 15) != 0, "the UVS seed (run from the repository root)");
        if (sd8) CHECK_RESULT(rad_bake_load_memory(sd8, ssize, NULL, &sb), RAD_OK);
        if (sb) {
            rad_scene_info si;
            rad_scene_get_info(rad_bake_scene(sb), &si);
            rs = save_bytes(sb, 0, &rsize);
            CHECK(si.has_uvs == 1 && rs && rsize == ssize && memcmp(rs, sd8, ssize) == 0, "seed: has_uvs %d, re-save %s",
                  si.has_uvs, rs && rsize == ssize && memcmp(rs, sd8, ssize) == 0 ? "same" : "differs");
        }
        free(rs);
        free(sd8);
        rad_bake_destroy(sb);
    }
    TEST_END();

    TEST_BEGIN("radb: corrupted UVS sections are refused with RAD_ERROR_FORMAT (CRCs fixed up)");
    CHECK(e != 0, "no UVS section");
    if (e) {
        size_t off = (size_t)rad_test_rd64(d + e + 8);
        int t, wrong = 0;
        for (t = 0; t < 5; ++t) {
            unsigned char *c = (unsigned char *)malloc(size);
            rad_bake *x = NULL;
            rad_result r;
            if (!c) continue;
            memcpy(c, d, size);
            switch (t) {
            case 0: rad_test_wr32(c + off + 20, 0x7fc00000u); break; /* NaN */
            case 1: rad_test_wr32(c + off + 4, 0xff800000u); break;  /* -Inf */
            case 2:                                                  /* a float short: size != 24 per triangle */
                rad_test_wr64(c + e + 16, 4u * 24u - 4u);
                memset(c + off + 4u * 24u - 4u, 0, 4); /* the dropped float reads as zero padding */
                break;
            case 3: rad_test_wr64(c + e + 16, 3u * 24u); memset(c + off + 3u * 24u, 0, 24); break; /* a triangle short */
            case 4: { /* a second UVS: NAMES's entry retyped */
                size_t en = find_entry(c, 13);
                if (en) rad_test_wr32(c + en, 15);
                break;
            }
            }
            fix_all_crcs(c, e);
            r = rad_bake_load_memory(c, size, NULL, &x);
            if (r != RAD_ERROR_FORMAT || x) {
                wrong++;
                printf("  case %d: %d\n", t, (int)r);
            }
            rad_bake_destroy(x);
            free(c);
        }
        CHECK(wrong == 0, "%d corruptions not refused", wrong);
        /* and the same file with UVS retyped as a section no reader knows: loads, without UVs */
        {
            unsigned char *c = (unsigned char *)malloc(size);
            rad_bake *x = NULL;
            if (c) {
                rad_scene_info si;
                memcpy(c, d, size);
                rad_test_wr32(c + e, 60);
                fix_all_crcs(c, e);
                CHECK_RESULT(rad_bake_load_memory(c, size, NULL, &x), RAD_OK);
                if (x) {
                    rad_scene_get_info(rad_bake_scene(x), &si);
                    CHECK(si.has_uvs == 0, "an unknown section gave UVs");
                }
                rad_bake_destroy(x);
                free(c);
            }
        }
    }
    TEST_END();
    free(d);
    free(d2);
    free(pd);
    rad_bake_destroy(l);
    rad_bake_destroy(b);
    rad_bake_destroy(pb);
    rad_scene_destroy(s);
    rad_scene_destroy(plain);
}

int main(void)
{
    test_file_version();
    test_old_files();
    test_camera();
    test_finding_zero_size_section();
    test_finding_zero_row_scale();
    test_names();
    test_compress_target();
    test_uvs();
    return TEST_EXIT();
}
