/* test_api.c - contracts of the public API that hold for every caller: the run-time version
 * matches the header's, a zero-initialised rad_compress_desc means the documented defaults
 * (CHAIN reordering, NORMAL encoder quality) and gives the same bake as naming them, values
 * outside the enums are refused, and rad_bake_get_matrix tells an unknown kind (invalid
 * argument) from a matrix the bake does not hold. */
#include "rad.h"
#include "test.h"

#include <stdint.h>

/* An open box (floor, four walls, no ceiling) of side 1 with a small emitter on the floor:
 * enough surface for a few dozen patches at voxel size 0.25. */
static rad_scene *box_scene(void)
{
    static const float P[] = {
        0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, /* floor, y = 0 */
        0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0, 0, /* wall z = 0 */
        0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1, /* wall z = 1 */
        0, 0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0, /* wall x = 0 */
        1, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, /* wall x = 1 */
        0.4f, 0.01f, 0.4f, 0.6f, 0.01f, 0.4f, 0.6f, 0.01f, 0.6f, 0.4f, 0.01f, 0.6f /* emitter */
    };
    /* each quad a b c d as two triangles; winding chosen so the normals face the inside */
    static const uint32_t I[] = {0, 2, 1, 0, 3, 2,     4, 6, 5, 4, 7, 6,     8, 10, 9, 8, 11, 10,
                                 12, 14, 13, 12, 15, 14, 16, 18, 17, 16, 19, 18, 20, 22, 21, 20, 23, 22};
    static const uint32_t M[] = {0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3};
    rad_material mats[4];
    rad_scene_desc d;
    rad_scene *s = NULL;
    int k;
    memset(mats, 0, sizeof mats);
    for (k = 0; k < 3; ++k) {
        mats[0].albedo[k] = 0.6f;
        mats[1].albedo[k] = k == 0 ? 0.7f : 0.3f;
        mats[2].albedo[k] = k == 1 ? 0.6f : 0.2f;
        mats[3].albedo[k] = 0.5f;
        mats[3].emission[k] = 4.0f;
    }
    memset(&d, 0, sizeof d);
    d.positions = P;
    d.vertex_count = sizeof P / sizeof P[0] / 3;
    d.indices = I;
    d.triangle_count = sizeof I / sizeof I[0] / 3;
    d.triangle_materials = M;
    d.materials = mats;
    d.material_count = 4;
    return rad_scene_create(&d, &s) == RAD_OK ? s : NULL;
}

static rad_bake *float_bake(const rad_scene *s)
{
    rad_bake_desc bd;
    rad_bake *b = NULL;
    memset(&bd, 0, sizeof bd);
    bd.scene = s;
    bd.voxel_size = 0.25f;
    bd.samples_per_patch = 4;
    bd.keep_form_factors = 0;
    return rad_bake_create(&bd, &b) == RAD_OK ? b : NULL;
}

/* The bake as bytes (malloc'd), or NULL. */
static unsigned char *save_bytes(const rad_bake *b, size_t *size)
{
    unsigned char *buf;
    *size = 0;
    if (rad_bake_save_memory(b, NULL, 0, size) != RAD_OK) return NULL;
    buf = (unsigned char *)malloc(*size);
    if (buf && rad_bake_save_memory(b, buf, *size, size) != RAD_OK) {
        free(buf);
        buf = NULL;
    }
    return buf;
}

static void test_version(void)
{
    char expect[64];
    TEST_BEGIN("api: rad_version() and rad_version_number() match RAD_VERSION_*");
    snprintf(expect, sizeof expect, "%d.%d.%d", RAD_VERSION_MAJOR, RAD_VERSION_MINOR, RAD_VERSION_PATCH);
    CHECK(rad_version() != NULL && strcmp(rad_version(), expect) == 0, "rad_version() = \"%s\", header says \"%s\"",
          rad_version() ? rad_version() : "(null)", expect);
    CHECK(rad_version_number() == (uint32_t)RAD_VERSION_NUMBER, "rad_version_number() = %u, RAD_VERSION_NUMBER = %u",
          rad_version_number(), (unsigned)RAD_VERSION_NUMBER);
    CHECK(RAD_VERSION_NUMBER == RAD_VERSION_MAJOR * 10000 + RAD_VERSION_MINOR * 100 + RAD_VERSION_PATCH,
          "RAD_VERSION_NUMBER");
    TEST_END();
}

/* Compresses b with desc; returns the new bake (NULL on failure, with *r set). */
static rad_bake *compress(const rad_bake *b, const rad_compress_desc *cd, rad_result *r)
{
    rad_bake *c = NULL;
    *r = rad_bake_compress(b, cd, &c);
    return c;
}

static void test_compress_defaults(const rad_bake *fb)
{
    rad_compress_desc zero, named;
    rad_bake *cz, *cn;
    rad_bake_info iz, in;
    rad_result r;
    TEST_BEGIN("api: a zero rad_compress_desc (format BC1) = CHAIN reordering, NORMAL quality, byte for byte");
    memset(&zero, 0, sizeof zero);
    zero.format = RAD_FORMAT_BC1;
    named = zero;
    named.reorder = RAD_REORDER_CHAIN;
    named.quality = RAD_QUALITY_NORMAL;
    cz = compress(fb, &zero, &r);
    CHECK_RESULT(r, RAD_OK);
    cn = compress(fb, &named, &r);
    CHECK_RESULT(r, RAD_OK);
    if (cz && cn) {
        size_t sz = 0, sn = 0;
        unsigned char *bz = save_bytes(cz, &sz), *bn = save_bytes(cn, &sn);
        rad_bake_get_info(cz, &iz);
        rad_bake_get_info(cn, &in);
        CHECK(iz.format == RAD_FORMAT_BC1, "format %u", iz.format);
        CHECK(iz.reorder == RAD_REORDER_CHAIN, "default reorder reported as %u, expected CHAIN (%d)", iz.reorder,
              RAD_REORDER_CHAIN);
        CHECK(iz.quality == RAD_QUALITY_NORMAL, "default quality reported as %u, expected NORMAL (%d)", iz.quality,
              RAD_QUALITY_NORMAL);
        CHECK(in.reorder == RAD_REORDER_CHAIN && in.quality == RAD_QUALITY_NORMAL, "named: %u %u", in.reorder,
              in.quality);
        CHECK(bz && bn && sz == sn && memcmp(bz, bn, sz) == 0, "zero desc and named defaults give different files");
        free(bz);
        free(bn);
    }
    rad_bake_destroy(cz);
    rad_bake_destroy(cn);
    TEST_END();

    TEST_BEGIN("api: every named reordering and quality is used and reported as asked");
    {
        static const uint32_t reorders[] = {RAD_REORDER_NONE, RAD_REORDER_CURVE, RAD_REORDER_CHAIN, RAD_REORDER_SKETCH};
        static const uint32_t qualities[] = {RAD_QUALITY_FAST, RAD_QUALITY_NORMAL, RAD_QUALITY_BEST};
        size_t a;
        for (a = 0; a < 4; ++a) {
            rad_compress_desc cd;
            rad_bake *c;
            memset(&cd, 0, sizeof cd);
            cd.format = RAD_FORMAT_BC1;
            cd.reorder = reorders[a];
            cd.quality = qualities[a % 3];
            c = compress(fb, &cd, &r);
            CHECK(r == RAD_OK && c, "reorder %u quality %u: %d", cd.reorder, cd.quality, (int)r);
            if (!c) continue;
            rad_bake_get_info(c, &in);
            CHECK(in.reorder == cd.reorder && in.quality == cd.quality, "asked %u/%u, reported %u/%u", cd.reorder,
                  cd.quality, in.reorder, in.quality);
            if (cd.reorder == RAD_REORDER_NONE) {
                /* NONE keeps the generation order: the identity permutation */
                rad_matrix m;
                uint32_t i, ident = 1;
                CHECK_RESULT(rad_bake_get_matrix(c, RAD_MATRIX_BC1, &m), RAD_OK);
                for (i = 0; i < m.n && m.perm; ++i) ident &= m.perm[i] == i;
                CHECK(m.perm && ident, "RAD_REORDER_NONE did not keep the identity permutation");
            }
            rad_bake_destroy(c);
        }
    }
    TEST_END();

    TEST_BEGIN("api: reorder and quality outside their enums are refused (the old DEFAULT 255 included)");
    {
        static const uint32_t bad_reorder[] = {RAD_REORDER_SKETCH + 1, 17, 255, 0xFFFFFFFFu};
        static const uint32_t bad_quality[] = {RAD_QUALITY_BEST + 1, 255, 0xFFFFFFFFu};
        size_t a;
        for (a = 0; a < sizeof bad_reorder / sizeof bad_reorder[0]; ++a) {
            rad_compress_desc cd;
            rad_bake *c;
            memset(&cd, 0, sizeof cd);
            cd.format = RAD_FORMAT_BC1;
            cd.reorder = bad_reorder[a];
            c = compress(fb, &cd, &r);
            CHECK(r == RAD_ERROR_INVALID_ARGUMENT && !c, "reorder %u: %d", cd.reorder, (int)r);
            rad_bake_destroy(c);
        }
        for (a = 0; a < sizeof bad_quality / sizeof bad_quality[0]; ++a) {
            rad_compress_desc cd;
            rad_bake *c;
            memset(&cd, 0, sizeof cd);
            cd.format = RAD_FORMAT_BC1;
            cd.quality = bad_quality[a];
            c = compress(fb, &cd, &r);
            CHECK(r == RAD_ERROR_INVALID_ARGUMENT && !c, "quality %u: %d", cd.quality, (int)r);
            rad_bake_destroy(c);
        }
    }
    TEST_END();
}

static void test_get_matrix(const rad_bake *fb)
{
    static const uint32_t unknown[] = {0, 4, 42, 0xFFFFFFFFu};
    rad_matrix m;
    size_t a;
    TEST_BEGIN("api: rad_bake_get_matrix: unknown kind = INVALID_ARGUMENT, a kind not kept = NO_MATRIX");
    for (a = 0; a < sizeof unknown / sizeof unknown[0]; ++a)
        CHECK(rad_bake_get_matrix(fb, unknown[a], &m) == RAD_ERROR_INVALID_ARGUMENT, "kind %u: %d", unknown[a],
              (int)rad_bake_get_matrix(fb, unknown[a], &m));
    /* a float bake without F: both valid kinds it does not hold say so */
    CHECK_RESULT(rad_bake_get_matrix(fb, RAD_MATRIX_FORM_FACTORS_F32, &m), RAD_ERROR_NO_MATRIX);
    CHECK_RESULT(rad_bake_get_matrix(fb, RAD_MATRIX_BC1, &m), RAD_ERROR_NO_MATRIX);
    CHECK_RESULT(rad_bake_get_matrix(fb, RAD_MATRIX_RGB_F32, &m), RAD_OK);
    CHECK_RESULT(rad_bake_get_matrix(NULL, RAD_MATRIX_RGB_F32, &m), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_bake_get_matrix(fb, RAD_MATRIX_RGB_F32, NULL), RAD_ERROR_INVALID_ARGUMENT);
    TEST_END();
}

int main(void)
{
    rad_scene *s;
    rad_bake *fb;
    test_version();
    s = box_scene();
    fb = s ? float_bake(s) : NULL;
    TEST_BEGIN("api: the test scene bakes");
    CHECK(s && fb, "box scene or its bake failed");
    if (fb) {
        rad_bake_info info;
        rad_bake_get_info(fb, &info);
        CHECK(info.patch_count >= 16, "%u patches", info.patch_count);
        CHECK(info.format == RAD_FORMAT_FLOAT && info.reorder == 0 && info.quality == 0,
              "float bake: format %u reorder %u quality %u (0 = none for float)", info.format, info.reorder,
              info.quality);
    }
    TEST_END();
    if (fb) {
        test_compress_defaults(fb);
        test_get_matrix(fb);
    }
    rad_bake_destroy(fb);
    rad_scene_destroy(s);
    return TEST_EXIT();
}
