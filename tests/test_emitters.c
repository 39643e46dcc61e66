/* test_emitters.c - emitters that change at run time (rad_emitters): on the Cornell box the
 * basis with the scene's radiance equals rad_bake_direct's traced emitter term; a recoloured
 * lamp plus a block switched on as an emitter equal the traced direct light of a bake of the
 * scene with those emissions; bad radiances and sizes are refused with the output untouched. */
#include "helpers.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

static rad_bake *bake_of(const rad_cli_scene *cs, const rad_material *mats, const rad_hooks *hooks, rad_scene **out)
{
    return rad_test_bake_with_materials(cs, mats, hooks, 300, 0, 0, out);
}

int main(void)
{
    rad_cli_scene cs;
    rad_hooks hooks;
    int threads = rad_threads_count();
    char err[256];
    rad_scene *s2 = NULL;
    rad_bake *b = NULL, *b2 = NULL;
    rad_emitters *em = NULL, *em2 = NULL;
    rad_emitters_desc ed;
    rad_direct_desc dd;
    rad_material *mats = NULL;
    rad_bake_info info;
    uint32_t lamp = 0, block = 0, n = 0;
    float *traced = NULL, *basis = NULL, rad3[3], rad6[6];
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    memset(&cs, 0, sizeof cs);

    TEST_BEGIN("emitters: the Cornell box's lamp, found by name, one basis of 4 n bytes");
    CHECK_RESULT(rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err), RAD_OK);
    if (cs.scene) {
        CHECK_RESULT(rad_scene_find_material(cs.scene, "light", &lamp), RAD_OK);
        CHECK_RESULT(rad_scene_find_material(cs.scene, "shortBlock", &block), RAD_OK);
        mats = (rad_material *)malloc(cs.obj.material_count * sizeof *mats);
        if (mats) memcpy(mats, cs.obj.materials, cs.obj.material_count * sizeof *mats);
        if (mats) b = bake_of(&cs, mats, &hooks, &s2);
        rad_scene_destroy(s2);
        s2 = NULL;
    }
    CHECK(b != NULL, "bake");
    if (b) {
        rad_bake_get_info(b, &info);
        n = info.patch_count;
        memset(&ed, 0, sizeof ed);
        ed.bake = b;
        CHECK_RESULT(rad_emitters_create(&ed, &em), RAD_OK);
        CHECK(rad_emitters_count(em) == 1 && rad_emitters_material(em, 0) == lamp, "%zu emitters, first %u (lamp %u)",
              rad_emitters_count(em), rad_emitters_material(em, 0), lamp);
        CHECK(rad_emitters_material(em, 1) == UINT32_MAX, "out of range");
        CHECK(rad_emitters_bytes(em) == 4 * (size_t)n, "%zu bytes", rad_emitters_bytes(em));
    }
    TEST_END();
    if (!b || !em) goto done;
    traced = (float *)calloc(3 * (size_t)n, sizeof(float));
    basis = (float *)calloc(3 * (size_t)n, sizeof(float));
    if (!traced || !basis) goto done;

    TEST_BEGIN("emitters: the basis times the scene's radiance equals rad_bake_direct's traced emitter term");
    memset(&dd, 0, sizeof dd);
    CHECK_RESULT(rad_bake_direct(b, &dd, traced), RAD_OK);
    CHECK_RESULT(rad_emitters_default_radiance(em, rad3, 3), RAD_OK);
    CHECK(rad3[0] == mats[lamp].emission[0] && rad3[2] == mats[lamp].emission[2], "default radiance");
    CHECK_RESULT(rad_emitters_apply(em, rad3, 3, basis, 3 * (size_t)n, 0), RAD_OK);
    {
        double e = rad_test_rel_rms_f(basis, traced, 3 * (size_t)n);
        printf("  %u patches: relative RMS %.2e\n", n, e);
        CHECK(e < 1e-6, "relative RMS %.3g", e);
    }
    TEST_END();

    TEST_BEGIN("emitters: a recoloured lamp and a block switched on equal a bake with those emissions, traced");
    {
        uint32_t which[2];
        double e;
        which[0] = lamp;
        which[1] = block;
        mats[lamp].emission[0] *= 0.5f;
        mats[lamp].emission[1] *= 2.0f;
        mats[lamp].emission[2] = 0.0f;
        mats[block].emission[0] = 3.0f;
        mats[block].emission[1] = 1.0f;
        mats[block].emission[2] = 0.25f;
        b2 = bake_of(&cs, mats, &hooks, &s2);
        CHECK(b2 != NULL, "second bake");
        memset(&ed, 0, sizeof ed);
        ed.bake = b;
        ed.materials = which;
        ed.material_count = 2;
        CHECK_RESULT(rad_emitters_create(&ed, &em2), RAD_OK);
        if (b2 && em2) {
            CHECK_RESULT(rad_bake_get_info(b2, &info), RAD_OK);
            CHECK(info.patch_count == n, "the same patches (%u vs %u)", info.patch_count, n);
            CHECK_RESULT(rad_bake_direct(b2, &dd, traced), RAD_OK);
            memcpy(rad6, mats[lamp].emission, 3 * sizeof(float));
            memcpy(rad6 + 3, mats[block].emission, 3 * sizeof(float));
            CHECK_RESULT(rad_emitters_apply(em2, rad6, 6, basis, 3 * (size_t)n, 0), RAD_OK);
            e = rad_test_rel_rms_f(basis, traced, 3 * (size_t)n);
            printf("  relative RMS %.2e against the traced direct light of the re-emitting scene\n", e);
            CHECK(e < 1e-6, "relative RMS %.3g", e);
        }
    }
    TEST_END();

    TEST_BEGIN("emitters: bad radiances, sizes and materials are refused, the output untouched");
    {
        size_t i;
        int moved = 0;
        uint32_t badm = 1000;
        rad_emitters *x = NULL;
        for (i = 0; i < 3 * (size_t)n; ++i) basis[i] = 7.0f;
        rad3[0] = 1.0f;
        rad3[1] = -1.0f;
        rad3[2] = 1.0f;
        CHECK_RESULT(rad_emitters_apply(em, rad3, 3, basis, 3 * (size_t)n, 1), RAD_ERROR_BAD_MATERIAL);
        rad3[1] = (float)NAN;
        CHECK_RESULT(rad_emitters_apply(em, rad3, 3, basis, 3 * (size_t)n, 0), RAD_ERROR_NONFINITE);
        rad3[1] = 1.0f;
        CHECK_RESULT(rad_emitters_apply(em, rad3, 6, basis, 3 * (size_t)n, 0), RAD_ERROR_SIZE_MISMATCH);
        CHECK_RESULT(rad_emitters_apply(em, rad3, 3, basis, 3 * (size_t)n - 3, 0), RAD_ERROR_SIZE_MISMATCH);
        CHECK_RESULT(rad_emitters_default_radiance(em, rad6, 6), RAD_ERROR_SIZE_MISMATCH);
        for (i = 0; i < 3 * (size_t)n; ++i) moved += basis[i] != 7.0f;
        CHECK(moved == 0, "%d outputs changed", moved);
        memset(&ed, 0, sizeof ed);
        ed.bake = b;
        ed.materials = &badm;
        ed.material_count = 1;
        CHECK_RESULT(rad_emitters_create(&ed, &x), RAD_ERROR_BAD_INDEX);
        CHECK(x == NULL, "no object on failure");
        CHECK_RESULT(rad_emitters_create(NULL, &x), RAD_ERROR_INVALID_ARGUMENT);
    }
    TEST_END();
done:
    free(traced);
    free(basis);
    free(mats);
    rad_emitters_destroy(em);
    rad_emitters_destroy(em2);
    rad_bake_destroy(b);
    rad_bake_destroy(b2);
    rad_scene_destroy(s2);
    rad_cli_scene_free(&cs);
    return TEST_EXIT();
}
