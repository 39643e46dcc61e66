/* test_obj.c - OBJ/MTL loader: the Cornell box, face syntaxes, groups/materials, every error
 * code, robustness against mutated and binary input, and the shared benchmark scenes. */
#include "obj.h"
#include "helpers.h"
#include "test.h"

#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>

static char tmpdir[256];

static int file_exists(const char *p)
{
    FILE *f = fopen(p, "rb");
    if (!f)
        return 0;
    fclose(f);
    return 1;
}

static int write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    size_t n = strlen(text);
    if (!f)
        return -1;
    if (fwrite(text, 1, n, f) != n) {
        fclose(f);
        return -1;
    }
    return fclose(f) == 0 ? 0 : -1;
}

static char *read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf;
    long n;
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    buf = (char *)malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) {
        buf[n] = '\0';
        *len = (size_t)n;
    }
    return buf;
}

/* Loads from an exactly sized copy (no NUL after it) so that AddressSanitizer catches any
 * read past obj_len. */
static rad_result load_mem(const char *obj, size_t obj_len, const char *mtl, rad_obj *o,
                           char *err, size_t err_size)
{
    char *copy = (char *)malloc(obj_len ? obj_len : 1);
    char *mcopy = NULL;
    size_t ml = mtl ? strlen(mtl) : 0;
    rad_result r;
    if (!copy)
        return RAD_ERROR_OUT_OF_MEMORY;
    memcpy(copy, obj, obj_len);
    if (mtl) {
        mcopy = (char *)malloc(ml ? ml : 1);
        if (!mcopy) {
            free(copy);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        memcpy(mcopy, mtl, ml);
    }
    r = rad_obj_load_memory(copy, obj_len, mcopy, ml, o, err, err_size);
    free(copy);
    free(mcopy);
    return r;
}

static rad_result load_str(const char *obj, const char *mtl, rad_obj *o, char *err, size_t n)
{
    return load_mem(obj, strlen(obj), mtl, o, err, n);
}

/* Every index in range, every array present: what a consumer relies on after RAD_OK. */
static int obj_consistent(const rad_obj *o)
{
    size_t t;
    if (!o->positions || !o->indices || !o->tri_material || !o->tri_group || !o->materials ||
        !o->material_names || !o->group_names || o->triangle_count == 0)
        return 0;
    for (t = 0; t < 3 * o->triangle_count; t++)
        if (o->indices[t] >= o->vertex_count)
            return 0;
    for (t = 0; t < o->triangle_count; t++)
        if (o->tri_material[t] >= o->material_count || o->tri_group[t] >= o->group_count)
            return 0;
    for (t = 0; t < o->material_count; t++)
        if (!o->material_names[t])
            return 0;
    for (t = 0; t < o->group_count; t++)
        if (!o->group_names[t])
            return 0;
    return 1;
}

static int find_material(const rad_obj *o, const char *name)
{
    size_t k;
    for (k = 0; k < o->material_count; k++)
        if (strcmp(o->material_names[k], name) == 0)
            return (int)k;
    return -1;
}

static double group_area(const rad_obj *o, int g)
{
    double a = 0.0;
    size_t t;
    for (t = 0; t < o->triangle_count; t++) {
        const float *p0, *p1, *p2;
        double u[3], v[3], c[3];
        int k;
        if ((int)o->tri_group[t] != g)
            continue;
        p0 = o->positions + 3 * o->indices[3 * t];
        p1 = o->positions + 3 * o->indices[3 * t + 1];
        p2 = o->positions + 3 * o->indices[3 * t + 2];
        for (k = 0; k < 3; k++) {
            u[k] = (double)p1[k] - p0[k];
            v[k] = (double)p2[k] - p0[k];
        }
        c[0] = u[1] * v[2] - u[2] * v[1];
        c[1] = u[2] * v[0] - u[0] * v[2];
        c[2] = u[0] * v[1] - u[1] * v[0];
        a += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    }
    return a;
}

static size_t group_tris(const rad_obj *o, int g)
{
    size_t t, n = 0;
    for (t = 0; t < o->triangle_count; t++)
        n += (int)o->tri_group[t] == g;
    return n;
}

static const char *cornell_dir(void)
{
    static const char *candidates[] = {"scenes/cornell_box", "../scenes/cornell_box",
                                       "../../scenes/cornell_box", "../../../scenes/cornell_box"};
    static char buf[512];
    size_t k;
    for (k = 0; k < sizeof candidates / sizeof *candidates; k++) {
        snprintf(buf, sizeof buf, "%s/cornell_box_holed_ceiling.obj", candidates[k]);
        if (file_exists(buf))
            return candidates[k];
    }
    return NULL;
}

/* ---------------------------------------------------------------- Cornell box */
static void check_cornell_holed(const rad_obj *o)
{
    static const char *groups[8] = {"floor",     "ceiling",  "light",      "backWall",
                                    "rightWall", "leftWall", "shortBlock", "tallBlock"};
    static const size_t tris[8] = {2, 8, 2, 2, 2, 2, 10, 10};
    int k, m;
    size_t t;
    CHECK(o->triangle_count == 38, "triangles %zu", o->triangle_count);
    CHECK(o->vertex_count == 76, "vertices %zu", o->vertex_count);
    CHECK(o->group_count == 8, "groups %zu", o->group_count);
    CHECK(o->material_count == 8, "materials %zu (no built-in default expected)",
          o->material_count);
    CHECK(obj_consistent(o), "inconsistent arrays");
    for (k = 0; k < 8 && (size_t)k < o->group_count; k++) {
        CHECK(strcmp(o->group_names[k], groups[k]) == 0, "group %d is '%s', expected '%s'", k,
              o->group_names[k], groups[k]);
        CHECK(rad_obj_find_group(o, groups[k]) == k, "find_group(%s)", groups[k]);
        CHECK(group_tris(o, k) == tris[k], "group %s has %zu triangles", groups[k],
              group_tris(o, k));
    }
    CHECK(rad_obj_find_group(o, "nope") == -1, "unknown group found");
    CHECK(rad_obj_find_group(o, NULL) == -1, "NULL name");
    CHECK(rad_obj_find_group(NULL, "floor") == -1, "NULL obj");
    /* README areas (mm^2): ceiling without the opening 297265.2, light 13650, floor 308231 */
    CHECK_REL(group_area(o, rad_obj_find_group(o, "light")), 13650.0, 1e-5);
    CHECK_REL(group_area(o, rad_obj_find_group(o, "ceiling")), 297265.2, 1e-5);
    CHECK_REL(group_area(o, rad_obj_find_group(o, "floor")), 308231.0, 1e-4);
    m = find_material(o, "light");
    CHECK(m >= 0, "no light material");
    if (m >= 0) {
        CHECK_NEAR(o->materials[m].emission[0], 20.7467, 1e-4);
        CHECK_NEAR(o->materials[m].emission[1], 10.8234, 1e-4);
        CHECK_NEAR(o->materials[m].emission[2], 2.7646, 1e-4);
        CHECK_NEAR(o->materials[m].albedo[0], 0.0, 0.0);
        for (t = 0; t < o->triangle_count; t++)
            if (o->tri_group[t] == (uint32_t)rad_obj_find_group(o, "light"))
                CHECK(o->tri_material[t] == (uint32_t)m, "light triangle %zu material", t);
    }
    m = find_material(o, "leftWall");
    CHECK(m >= 0, "no leftWall material");
    if (m >= 0) {
        CHECK_NEAR(o->materials[m].albedo[0], 0.5713, 1e-6);
        CHECK_NEAR(o->materials[m].albedo[1], 0.0424, 1e-6);
        CHECK_NEAR(o->materials[m].albedo[2], 0.0445, 1e-6);
        CHECK(o->materials[m].albedo[0] > 5 * o->materials[m].albedo[1], "leftWall not red");
        CHECK_NEAR(o->materials[m].emission[0], 0.0, 0.0);
    }
    /* First quad "f 1 2 3 4" fans into (0 1 2) (0 2 3). */
    CHECK(o->indices[0] == 0 && o->indices[1] == 1 && o->indices[2] == 2, "fan tri 0");
    CHECK(o->indices[3] == 0 && o->indices[4] == 2 && o->indices[5] == 3, "fan tri 1");
    CHECK_NEAR(o->positions[0], 552.8, 1e-4);
    CHECK_NEAR(o->positions[3 * 75 + 0], 423.0, 0.0); /* last vertex 423 0 247 */
    CHECK_NEAR(o->positions[3 * 75 + 2], 247.0, 0.0);
}

static void test_cornell(const char *dir)
{
    char path[600], err[512];
    rad_obj o;
    rad_result r;

    TEST_BEGIN("obj_cornell_holed_ceiling");
    snprintf(path, sizeof path, "%s/cornell_box_holed_ceiling.obj", dir);
    r = rad_obj_load_file(path, &o, err, sizeof err);
    CHECK(r == RAD_OK, "%d %s", r, err);
    if (r == RAD_OK)
        check_cornell_holed(&o);
    rad_obj_free(&o);
    CHECK(o.positions == NULL && o.triangle_count == 0, "free does not zero");
    rad_obj_free(&o); /* twice is fine */
    rad_obj_free(NULL);
    TEST_END();

    TEST_BEGIN("obj_cornell_faithful");
    snprintf(path, sizeof path, "%s/cornell_box.obj", dir);
    r = rad_obj_load_file(path, &o, err, sizeof err);
    CHECK(r == RAD_OK, "%d %s", r, err);
    if (r == RAD_OK) {
        CHECK(o.triangle_count == 32, "triangles %zu", o.triangle_count);
        CHECK(o.group_count == 8, "groups %zu", o.group_count);
        CHECK(obj_consistent(&o), "inconsistent");
        CHECK_REL(group_area(&o, rad_obj_find_group(&o, "ceiling")), 310915.2, 1e-5);
    }
    rad_obj_free(&o);
    TEST_END();

    TEST_BEGIN("obj_cornell_memory_and_crlf");
    {
        char mpath[600];
        size_t ol = 0, ml = 0, k, n;
        char *obj, *mtl, *crlf, *cr;
        snprintf(path, sizeof path, "%s/cornell_box_holed_ceiling.obj", dir);
        snprintf(mpath, sizeof mpath, "%s/cornell_box.mtl", dir);
        obj = read_text(path, &ol);
        mtl = read_text(mpath, &ml);
        CHECK(obj && mtl, "cannot read the Cornell files");
        if (obj && mtl) {
            r = load_mem(obj, ol, mtl, &o, err, sizeof err);
            CHECK(r == RAD_OK, "memory: %d %s", r, err);
            if (r == RAD_OK)
                check_cornell_holed(&o);
            rad_obj_free(&o);
            /* CRLF and CR-only (old Mac) line endings, for the OBJ and the MTL. */
            crlf = (char *)malloc(2 * ol + 2 * ml + 2);
            cr = (char *)malloc(ol + 1);
            if (crlf && cr) {
                char *mcrlf;
                for (k = n = 0; k < ol; k++) {
                    if (obj[k] == '\n')
                        crlf[n++] = '\r';
                    crlf[n++] = obj[k];
                }
                crlf[n] = '\0';
                mcrlf = crlf + n + 1;
                {
                    size_t m2 = 0;
                    for (k = 0; k < ml; k++) {
                        if (mtl[k] == '\n')
                            mcrlf[m2++] = '\r';
                        mcrlf[m2++] = mtl[k];
                    }
                    mcrlf[m2] = '\0';
                }
                r = load_mem(crlf, n, mcrlf, &o, err, sizeof err);
                CHECK(r == RAD_OK, "CRLF: %d %s", r, err);
                if (r == RAD_OK)
                    check_cornell_holed(&o);
                rad_obj_free(&o);
                for (k = 0; k < ol; k++)
                    cr[k] = obj[k] == '\n' ? '\r' : obj[k];
                r = load_mem(cr, ol, mtl, &o, err, sizeof err);
                CHECK(r == RAD_OK, "CR: %d %s", r, err);
                if (r == RAD_OK)
                    check_cornell_holed(&o);
                rad_obj_free(&o);
                /* error lines are counted the same way with CRLF */
                {
                    const char *bad = "v 0 0 0\r\nv 1 0 0\r\n\r\nf 1 2 x\r\n";
                    r = load_str(bad, NULL, &o, err, sizeof err);
                    CHECK(r == RAD_ERROR_FORMAT && strstr(err, "<obj>:4:"), "%d '%s'", r, err);
                }
            }
            free(crlf);
            free(cr);
        }
        free(obj);
        free(mtl);
    }
    TEST_END();
}

/* ---------------------------------------------------------------- syntax */
static void test_syntax(void)
{
    char err[512];
    rad_obj o;
    rad_result r;

    TEST_BEGIN("obj_face_formats");
    {
        const char *text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\nv 2 2 2 0.5 0.5 0.5\n"
                           "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
                           "f 1 2 3\n"
                           "f 1/1 2/2 3/3\n"
                           "f 1//1 2//1 3//1\n"
                           "f 1/1/1 2/2/1 3/3/1\n"
                           "f -5 -4 -3\n"           /* relative: vertices 1 2 3 */
                           "f -3/-3 -2/-2 -1/-1\n"  /* vertices 3 4 5, vt 1 2 3 */
                           "f 1 2 3 4\n"            /* quad -> 2 */
                           "f 1 2 3 4 5\n";         /* pentagon -> 3 */
        r = load_str(text, NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            static const uint32_t expect[] = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2,
                                              2, 3, 4, 0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 3,
                                              0, 3, 4};
            size_t k;
            CHECK(o.vertex_count == 5, "vertices %zu", o.vertex_count);
            CHECK(o.triangle_count == 11, "triangles %zu", o.triangle_count);
            for (k = 0; k < 33 && k < 3 * o.triangle_count; k++)
                CHECK(o.indices[k] == expect[k], "index %zu = %u, expected %u", k,
                      (unsigned)o.indices[k], (unsigned)expect[k]);
            CHECK_NEAR(o.positions[3 * 4 + 0], 2.0, 0.0);
            CHECK(o.group_count == 1 && strcmp(o.group_names[0], "default") == 0,
                  "default group");
            CHECK(o.material_count == 1 && strcmp(o.material_names[0], "(default)") == 0,
                  "default material");
            CHECK_NEAR(o.materials[0].albedo[0], 0.8, 1e-7);
            CHECK_NEAR(o.materials[0].albedo[2], 0.8, 1e-7);
            CHECK_NEAR(o.materials[0].emission[1], 0.0, 0.0);
            CHECK(obj_consistent(&o), "inconsistent");
        }
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_vt: texture coordinates kept per triangle corner (lightmap UVs), through fans");
    {
        const char *text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                           "vt 0.25\nvt 0.5 0.75\nvt 0.125 0.375 9\nvt nan 0\nvn 0 0 1\n"
                           "f 1/3 2/2 3/1 4/2\n"   /* quad -> (1 2 3) (1 3 4) */
                           "f 1 2 3\n"             /* no vt */
                           "f 1//1 2/-1 3/-4\n";   /* a corner without vt; relative vt 4 and 1 */
        r = load_str(text, NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            static const uint32_t expect[] = {2, 1, 0, 2, 0, 1, UINT32_MAX, UINT32_MAX, UINT32_MAX, UINT32_MAX, 3, 0};
            size_t k;
            CHECK(o.uv_count == 4 && o.uv_indices && o.triangle_count == 4, "%zu vt, %zu triangles", o.uv_count,
                  o.triangle_count);
            for (k = 0; o.uv_indices && k < 12 && k < 3 * o.triangle_count; k++)
                CHECK(o.uv_indices[k] == expect[k], "uv index %zu = %u, expected %u", k, (unsigned)o.uv_indices[k],
                      (unsigned)expect[k]);
            if (o.uv_count == 4) {
                CHECK(o.uvs[0] == 0.25f && o.uvs[1] == 0.0f, "vt u alone: v = 0 (%g %g)", o.uvs[0], o.uvs[1]);
                CHECK(o.uvs[2] == 0.5f && o.uvs[3] == 0.75f, "vt 2 (%g %g)", o.uvs[2], o.uvs[3]);
                CHECK(o.uvs[4] == 0.125f && o.uvs[5] == 0.375f, "vt w ignored (%g %g)", o.uvs[4], o.uvs[5]);
                CHECK(isnan(o.uvs[6]), "a NaN vt is kept for rad_lightmap_create to refuse");
            }
        }
        rad_obj_free(&o);
        r = load_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 x\nf 1 2 3\n", NULL, &o, err, sizeof err);
        CHECK(r == RAD_ERROR_FORMAT && strstr(err, ":4:") && strstr(err, "vt"), "malformed vt: %d %s", r, err);
        rad_obj_free(&o);
        r = load_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt\nf 1 2 3\n", NULL, &o, err, sizeof err);
        CHECK(r == RAD_ERROR_FORMAT && strstr(err, "vt"), "empty vt: %d %s", r, err);
        rad_obj_free(&o);
        r = load_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/2\n", NULL, &o, err, sizeof err);
        CHECK(r == RAD_ERROR_BAD_INDEX && strstr(err, "texture coordinate index 2"), "vt out of range: %d %s", r, err);
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_numbers");
    {
        const char *text = "v 1.5 -2.25e2 +3.\nv .5 1E-3 -0\nv 123456789012345678901234 "
                           "0.000000000000000000000000001 1e-50\nv\t7\t8\t9   # comment\n"
                           "f 1 2 3 4\n";
        r = load_str(text, NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            CHECK_NEAR(o.positions[0], 1.5, 0.0);
            CHECK_NEAR(o.positions[1], -225.0, 0.0);
            CHECK_NEAR(o.positions[2], 3.0, 0.0);
            CHECK_NEAR(o.positions[3], 0.5, 0.0);
            CHECK_NEAR(o.positions[4], (float)1e-3, 0.0);
            CHECK_REL(o.positions[6], 1.2345678901234568e23, 1e-7);
            CHECK_REL(o.positions[7], 1e-27, 1e-7);
            CHECK_NEAR(o.positions[8], 0.0, 1e-40);
            CHECK_NEAR(o.positions[9], 7.0, 0.0);
            CHECK_NEAR(o.positions[11], 9.0, 0.0);
        }
        rad_obj_free(&o);
        /* the fast path must agree with strtod to float precision on typical values */
        {
            static const char *nums[] = {"0.1", "552.8", "-946.888", "0.005407344544966578",
                                         "3.4028234e38", "1.17549435e-38", "99999999999999999",
                                         "0.3333333333333333333333", "2e22", "2e23", "7e-23"};
            size_t k;
            for (k = 0; k < sizeof nums / sizeof *nums; k++) {
                char buf[200];
                snprintf(buf, sizeof buf, "v %s 0 0\nf 1 1 1\n", nums[k]);
                r = load_str(buf, NULL, &o, err, sizeof err);
                CHECK(r == RAD_OK, "%s: %d %s", nums[k], r, err);
                if (r == RAD_OK)
                    CHECK(o.positions[0] == (float)strtod(nums[k], NULL), "%s parsed as %.9g",
                          nums[k], o.positions[0]);
                rad_obj_free(&o);
            }
        }
    }
    TEST_END();

    TEST_BEGIN("obj_groups");
    {
        const char *text = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
                           "f 1 2 3\n"             /* default */
                           "o objA\nf 1 2 3\n"     /* objA */
                           "o objB\ng grpB\nf 1 2 3\n" /* g after o wins */
                           "g a   b\tc # comment\nf 1 2 3\n" /* joined "a b c" */
                           "g\nf 1 2 3\n"          /* bare g -> default */
                           "g unused\n"            /* no faces: not listed */
                           "o objA\nf 1 2 3\n"     /* back to objA */
                           "g x#1\nf 1 2 3\n";     /* '#' inside a name is kept */
        r = load_str(text, NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            static const char *names[] = {"default", "objA", "grpB", "a b c", "x#1"};
            static const uint32_t tg[] = {0, 1, 2, 3, 0, 1, 4};
            size_t k;
            CHECK(o.group_count == 5, "groups %zu", o.group_count);
            for (k = 0; k < 5 && k < o.group_count; k++)
                CHECK(strcmp(o.group_names[k], names[k]) == 0, "group %zu '%s'", k,
                      o.group_names[k]);
            CHECK(o.triangle_count == 7, "triangles %zu", o.triangle_count);
            for (k = 0; k < 7 && k < o.triangle_count; k++)
                CHECK(o.tri_group[k] == tg[k], "tri %zu group %u", k, (unsigned)o.tri_group[k]);
            CHECK(rad_obj_find_group(&o, "unused") == -1, "unused group listed");
            CHECK(rad_obj_find_group(&o, "a b c") == 3, "joined name");
        }
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_materials");
    {
        const char *mtl = "# comment\nnewmtl red\nKd 0.9 0.1 0.1\nKa 1 1 1\nNs 10\nillum 2\n"
                          "map_Kd tex.png\n"
                          "newmtl nokd\nKe 1 2 3\n"
                          "newmtl grey\nKd 0.5\n"
                          "newmtl bright\nKd 1.5 2 3\nKe 0 0 0\n" /* not range-checked here */
                          "newmtl red\nKd 0.7 0 0\n";             /* redefinition: last wins */
        const char *text = "mtllib whatever.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                           "f 1 2 3\n"
                           "usemtl red\nf 1 2 3\nusemtl nokd\nf 1 2 3\nusemtl grey\nf 1 2 3\n"
                           "usemtl bright\nf 1 2 3\n";
        r = load_str(text, mtl, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            int red = find_material(&o, "red"), nokd = find_material(&o, "nokd");
            int grey = find_material(&o, "grey"), def = find_material(&o, "(default)");
            CHECK(o.material_count == 5, "materials %zu", o.material_count);
            CHECK(red == 0 && nokd == 1 && grey == 2 && def == 4, "order %d %d %d %d", red,
                  nokd, grey, def);
            if (red == 0 && nokd == 1 && grey == 2 && def == 4) {
                CHECK_NEAR(o.materials[red].albedo[0], 0.7, 1e-7);
                CHECK_NEAR(o.materials[red].albedo[1], 0.0, 0.0);
                CHECK_NEAR(o.materials[nokd].albedo[0], 0.8, 1e-7);
                CHECK_NEAR(o.materials[nokd].emission[2], 3.0, 0.0);
                CHECK_NEAR(o.materials[grey].albedo[2], 0.5, 0.0);
                CHECK_NEAR(o.materials[3].albedo[2], 3.0, 0.0);
                CHECK(o.tri_material[0] == 4 && o.tri_material[1] == 0 &&
                          o.tri_material[2] == 1 && o.tri_material[3] == 2 &&
                          o.tri_material[4] == 3,
                      "triangle materials");
            }
        }
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_default_material_name");
    {
        /* An MTL "(default)" is the default material (fuzz_obj found two materials of that
         * name): faces before any usemtl and "usemtl (default)" share it, nothing is
         * appended, its Kd/Ke apply. Whitespace around the name collapses to the same name. */
        static const char *mtls[] = {"newmtl red\nKd 0.9 0 0\nnewmtl (default)\nKd 0.3\nKe 1 2 3\n",
                                     "newmtl red\nKd 0.9 0 0\nnewmtl \t (default)   # c\nKd 0.3\nKe 1 2 3\n"};
        const char *text = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
                           "f 1 2 3\nusemtl red\nf 1 2 3\nusemtl (default)\nf 1 2 3\n";
        size_t m;
        for (m = 0; m < 2; m++) {
            r = load_str(text, mtls[m], &o, err, sizeof err);
            CHECK(r == RAD_OK, "%zu: %d %s", m, r, err);
            if (r == RAD_OK) {
                CHECK(o.material_count == 2, "%zu: materials %zu", m, o.material_count);
                CHECK(find_material(&o, "red") == 0 && find_material(&o, "(default)") == 1, "%zu: order", m);
                if (o.material_count == 2 && o.triangle_count == 3) {
                    CHECK(strcmp(o.material_names[0], o.material_names[1]) != 0, "%zu: one name twice", m);
                    CHECK(o.tri_material[0] == 1 && o.tri_material[1] == 0 && o.tri_material[2] == 1,
                          "%zu: triangle materials %u %u %u", m, (unsigned)o.tri_material[0],
                          (unsigned)o.tri_material[1], (unsigned)o.tri_material[2]);
                    CHECK_NEAR(o.materials[1].albedo[1], 0.3, 1e-7);
                    CHECK_NEAR(o.materials[1].emission[2], 3.0, 0.0);
                }
            }
            rad_obj_free(&o);
        }
        /* Defined but every face has a usemtl: listed once, as an MTL material. */
        r = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n", mtls[0], &o, err, sizeof err);
        CHECK(r == RAD_OK && o.material_count == 2 && find_material(&o, "(default)") == 1, "%d %s", r, err);
        rad_obj_free(&o);
        /* "default" (no parentheses) is an ordinary name beside the built-in "(default)". */
        r = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nusemtl default\nf 1 2 3\n",
                     "newmtl default\nKd 0.1\n", &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            CHECK(o.material_count == 2 && find_material(&o, "default") == 0 &&
                      find_material(&o, "(default)") == 1,
                  "materials %zu", o.material_count);
            CHECK(o.tri_material[0] == 1 && o.tri_material[1] == 0, "triangle materials");
            CHECK_NEAR(o.materials[1].albedo[0], 0.8, 1e-7);
        }
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_group_names_distinct");
    {
        /* Every spelling of one name is one group: the implicit "default" and "g default" /
         * "o default" / bare "g" / "o"; "g a  b", "o a b", "g a\tb # c" and "o a b\\<nl>"
         * (a continuation) after whitespace collapsing. */
        const char *text = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
                           "f 1 2 3\n"
                           "g default\nf 1 2 3\n"
                           "o default\nf 1 2 3\n"
                           "g a  b\nf 1 2 3\n"
                           "g\nf 1 2 3\n"
                           "o a b\nf 1 2 3\n"
                           "o\nf 1 2 3\n"
                           "g a\tb # c\nf 1 2 3\n"
                           "g  a \\\n b \nf 1 2 3\n";
        r = load_str(text, NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            static const uint32_t tg[] = {0, 0, 0, 1, 0, 1, 0, 1, 1};
            size_t k;
            CHECK(o.group_count == 2, "groups %zu", o.group_count);
            CHECK(o.group_count >= 2 && strcmp(o.group_names[0], "default") == 0 &&
                      strcmp(o.group_names[1], "a b") == 0,
                  "group names");
            CHECK(o.triangle_count == 9, "triangles %zu", o.triangle_count);
            for (k = 0; k < 9 && k < o.triangle_count; k++)
                CHECK(o.tri_group[k] == tg[k], "tri %zu group %u", k, (unsigned)o.tri_group[k]);
        }
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_misc_syntax");
    {
        /* BOM, ignored statements, inline comments, continuation lines, blank lines, ^Z */
        const char *text = "\xEF\xBB\xBF# header\n\n   \n"
                           "v 0 0 0 # a comment\nv 1 0 0\nv \\\n 0 1 0\n"
                           "vt 0 0\nvn 0 0 1\nvp 0.5\ns off\ns 1\nl 1 2\np 1\nusemap x\n"
                           "curv 0 1 1 2\nmaplib a b\ncstype bezier\n"
                           "f 1 2 \\\r\n3\n\x1A";
        r = load_str(text, NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            CHECK(o.vertex_count == 3, "vertices %zu", o.vertex_count);
            CHECK(o.triangle_count == 1, "triangles %zu", o.triangle_count);
            CHECK_NEAR(o.positions[7], 1.0, 0.0);
        }
        rad_obj_free(&o);
        /* after a continuation, line numbers keep counting physical lines */
        r = load_str("v 0 0 0\nv 1 \\\n0 0\nv 0 1 0\nf 1 2 q\n", NULL, &o, err, sizeof err);
        CHECK(r == RAD_ERROR_FORMAT && strstr(err, "<obj>:5:"), "%d '%s'", r, err);
        /* no trailing newline */
        r = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3", NULL, &o, err, sizeof err);
        CHECK(r == RAD_OK && o.triangle_count == 1, "%d %s", r, err);
        rad_obj_free(&o);
    }
    TEST_END();
}

/* ---------------------------------------------------------------- files */
static void test_files(void)
{
    char dir[400], path[600], err[512];
    rad_obj o;
    rad_result r;
    snprintf(dir, sizeof dir, "%s/sub", tmpdir);
    mkdir(dir, 0700);

    TEST_BEGIN("obj_mtllib_relative_multiple");
    snprintf(path, sizeof path, "%s/m1.mtl", dir);
    write_text(path, "newmtl a\nKd 0.1 0.2 0.3\n");
    snprintf(path, sizeof path, "%s/m2.mtl", dir);
    write_text(path, "newmtl b\nKd 0.4 0.5 0.6\nKe 1 1 1\n");
    snprintf(path, sizeof path, "%s/m 3.mtl", dir);
    write_text(path, "newmtl c\nKd 0.2 0.2 0.2\n");
    snprintf(path, sizeof path, "%s/a.obj", dir);
    /* usemtl before the mtllib that defines its material is fine (resolved at the end) */
    write_text(path, "usemtl b\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nmtllib m1.mtl m2.mtl\n"
                     "mtllib m 3.mtl\nusemtl a\nf 3 2 1\nusemtl c\nf 1 2 3\n");
    r = rad_obj_load_file(path, &o, err, sizeof err);
    CHECK(r == RAD_OK, "%d %s", r, err);
    if (r == RAD_OK) {
        CHECK(o.material_count == 3, "materials %zu", o.material_count);
        CHECK(o.tri_material[0] == (uint32_t)find_material(&o, "b"), "b");
        CHECK(o.tri_material[1] == (uint32_t)find_material(&o, "a"), "a");
        CHECK(o.tri_material[2] == (uint32_t)find_material(&o, "c"), "c");
        CHECK_NEAR(o.materials[find_material(&o, "b")].emission[0], 1.0, 0.0);
        CHECK(obj_consistent(&o), "inconsistent");
    }
    rad_obj_free(&o);
    TEST_END();

    TEST_BEGIN("obj_error_io");
    snprintf(path, sizeof path, "%s/does_not_exist.obj", tmpdir);
    CHECK_RESULT(rad_obj_load_file(path, &o, err, sizeof err), RAD_ERROR_IO);
    CHECK(strstr(err, "does_not_exist.obj") != NULL, "message '%s'", err);
    CHECK(o.positions == NULL && o.triangle_count == 0, "out not zeroed");
    CHECK_RESULT(rad_obj_load_file(tmpdir, &o, err, sizeof err), RAD_ERROR_IO); /* a directory */
    snprintf(path, sizeof path, "%s/b.obj", dir);
    write_text(path, "mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    CHECK_RESULT(rad_obj_load_file(path, &o, err, sizeof err), RAD_ERROR_IO);
    CHECK(strstr(err, "b.obj:1:") && strstr(err, "missing.mtl"), "message '%s'", err);
    /* file-based errors name the file and line */
    snprintf(path, sizeof path, "%s/c.obj", dir);
    write_text(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    CHECK_RESULT(rad_obj_load_file(path, &o, err, sizeof err), RAD_ERROR_BAD_INDEX);
    CHECK(strstr(err, "c.obj:4:") != NULL, "message '%s'", err);
    snprintf(path, sizeof path, "%s/bad.mtl", dir);
    write_text(path, "newmtl x\nKd 0.5 zz 0.5\n");
    snprintf(path, sizeof path, "%s/d.obj", dir);
    write_text(path, "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    CHECK_RESULT(rad_obj_load_file(path, &o, err, sizeof err), RAD_ERROR_FORMAT);
    CHECK(strstr(err, "bad.mtl:2:") != NULL, "message '%s'", err);
    snprintf(path, sizeof path, "%s/empty.obj", dir);
    write_text(path, "");
    CHECK_RESULT(rad_obj_load_file(path, &o, err, sizeof err), RAD_ERROR_EMPTY_SCENE);
    CHECK_RESULT(rad_obj_load_file(NULL, &o, err, sizeof err), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_obj_load_file(path, NULL, err, sizeof err), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_obj_load_file(path, &o, NULL, 0), RAD_ERROR_EMPTY_SCENE); /* no err buf */
    TEST_END();
}

/* ---------------------------------------------------------------- errors */
typedef struct error_case {
    const char *name;
    const char *obj;
    const char *mtl;
    rad_result expect;
    const char *in_message; /* substring the message must contain, NULL = any */
} error_case;

#define TRI "v 0 0 0\nv 1 0 0\nv 0 1 0\n"

static const error_case error_cases[] = {
    {"malformed x", TRI "v 1 2 x\nf 1 2 3\n", NULL, RAD_ERROR_FORMAT, "<obj>:4:"},
    {"malformed 1.2.3", "v 1.2.3 0 0\n", NULL, RAD_ERROR_FORMAT, "'1.2.3'"},
    {"malformed 1e", "v 1e 0 0\n", NULL, RAD_ERROR_FORMAT, "<obj>:1:"},
    {"malformed -", "v - 0 0\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"malformed .", "v . 0 0\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"malformed hex", "v 0x10 0 0\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"malformed 1,5", "v 1,5 0 0\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"two coords", "v 1 2\n", NULL, RAD_ERROR_FORMAT, "3 coordinates"},
    {"bad extra", TRI "v 1 2 3 w\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"face letter", TRI "f 1 2 a\n", NULL, RAD_ERROR_FORMAT, "'a'"},
    {"face two", TRI "f 1 2\n", NULL, RAD_ERROR_FORMAT, "at least 3"},
    {"face none", TRI "f\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"face slash end", TRI "vt 0 0\nf 1/ 2 3\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"face double end", TRI "f 1// 2 3\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"face triple", TRI "vn 0 0 1\nf 1///1 2 3\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"face trailing", TRI "vt 0 0\nvn 0 0 1\nf 1/1/1/ 2 3\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"face float", TRI "f 1.0 2 3\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"index 0", TRI "f 0 1 2\n", NULL, RAD_ERROR_BAD_INDEX, "<obj>:4:"},
    {"index -0", TRI "f -0 1 2\n", NULL, RAD_ERROR_BAD_INDEX, NULL},
    {"index past", TRI "f 1 2 4\n", NULL, RAD_ERROR_BAD_INDEX, "index 4"},
    {"index forward", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", NULL, RAD_ERROR_BAD_INDEX, NULL},
    {"index -4", TRI "f -1 -2 -4\n", NULL, RAD_ERROR_BAD_INDEX, NULL},
    {"index huge", TRI "f 1 2 99999999999999999999999\n", NULL, RAD_ERROR_BAD_INDEX, NULL},
    {"index 2^32+1", TRI "f 1 2 4294967297\n", NULL, RAD_ERROR_BAD_INDEX, NULL},
    {"vt range", TRI "vt 0 0\nf 1/1 2/2 3/1\n", NULL, RAD_ERROR_BAD_INDEX, "texture"},
    {"vn range", TRI "f 1//1 2//1 3//1\n", NULL, RAD_ERROR_BAD_INDEX, "normal"},
    {"nan", "v nan 0 0\n", NULL, RAD_ERROR_NONFINITE, "<obj>:1:"},
    {"NaN", TRI "v 0 NaN 0\n", NULL, RAD_ERROR_NONFINITE, NULL},
    {"inf", "v 0 0 inf\n", NULL, RAD_ERROR_NONFINITE, NULL},
    {"-Infinity", "v -Infinity 0 0\n", NULL, RAD_ERROR_NONFINITE, NULL},
    {"overflow", "v 1e39 0 0\n", NULL, RAD_ERROR_NONFINITE, NULL},
    {"overflow2", "v 1e99999999999 0 0\n", NULL, RAD_ERROR_NONFINITE, NULL},
    {"Kd nan", "mtllib m\n" TRI "usemtl a\nf 1 2 3\n", "newmtl a\nKd nan 0 0\n",
     RAD_ERROR_NONFINITE, "<mtl>:2:"},
    {"Ke inf", TRI "f 1 2 3\n", "newmtl a\nKe 1 inf 0\n", RAD_ERROR_NONFINITE, NULL},
    {"usemtl unknown", "mtllib m\n" TRI "usemtl nosuch\nf 1 2 3\n", "newmtl a\nKd 1 1 1\n",
     RAD_ERROR_FORMAT, "'nosuch'"},
    {"usemtl no mtl", TRI "usemtl wood\nf 1 2 3\n", NULL, RAD_ERROR_FORMAT, "<obj>:4:"},
    {"usemtl empty", TRI "usemtl\nf 1 2 3\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"Kd malformed", TRI "f 1 2 3\n", "newmtl a\nKd 0.5 x 0.5\n", RAD_ERROR_FORMAT, "<mtl>:2:"},
    {"Kd two", TRI "f 1 2 3\n", "newmtl a\nKd 0.5 0.5\n", RAD_ERROR_FORMAT, NULL},
    {"Kd four", TRI "f 1 2 3\n", "newmtl a\nKd 0.5 0.5 0.5 1\n", RAD_ERROR_FORMAT, NULL},
    {"Kd spectral", TRI "f 1 2 3\n", "newmtl a\nKd spectral x.rfl\n", RAD_ERROR_FORMAT, NULL},
    {"Kd orphan", TRI "f 1 2 3\n", "Kd 0.5 0.5 0.5\n", RAD_ERROR_FORMAT, "before any newmtl"},
    {"newmtl empty", TRI "f 1 2 3\n", "newmtl\n", RAD_ERROR_FORMAT, NULL},
    {"mtl binary", TRI "f 1 2 3\n", "newmtl a\n\x01\x02\n", RAD_ERROR_FORMAT, "<mtl>:2:"},
    {"empty", "", NULL, RAD_ERROR_EMPTY_SCENE, NULL},
    {"comments only", "# nothing\n\n# here\n", NULL, RAD_ERROR_EMPTY_SCENE, NULL},
    {"no faces", TRI "vt 0 0\n", NULL, RAD_ERROR_EMPTY_SCENE, "no faces"},
    {"binary ctrl", TRI "f 1 2 3\n\x01\x7f\x03\n", NULL, RAD_ERROR_FORMAT, "<obj>:5:"},
    {"del byte", TRI "f 1 2 3\x7f\n", NULL, RAD_ERROR_FORMAT, NULL},
    {"escape", "\x1b[31mred\n", NULL, RAD_ERROR_FORMAT, NULL},
};

static void test_errors(void)
{
    char err[512];
    rad_obj o;
    size_t k;
    TEST_BEGIN("obj_error_codes");
    for (k = 0; k < sizeof error_cases / sizeof *error_cases; k++) {
        const error_case *c = &error_cases[k];
        rad_result r;
        memset(err, 'x', sizeof err);
        err[sizeof err - 1] = '\0';
        r = load_str(c->obj, c->mtl, &o, err, sizeof err);
        CHECK(r == c->expect, "%s: got %d (%s), expected %d", c->name, r, err, c->expect);
        CHECK(r == RAD_OK || (strlen(err) > 0 && strchr(err, '\n') == NULL && err[0] != 'x'),
              "%s: message '%s'", c->name, err);
        if (c->in_message)
            CHECK(strstr(err, c->in_message) != NULL, "%s: message '%s' lacks '%s'", c->name,
                  err, c->in_message);
        CHECK(o.positions == NULL && o.indices == NULL && o.triangle_count == 0 &&
                  o.material_names == NULL,
              "%s: out not zeroed", c->name);
        rad_obj_free(&o);
    }
    TEST_END();

    TEST_BEGIN("obj_error_nul_bytes");
    {
        static const char nul_text[] = "v 0 0 0\nv 1 0\0 0\nv 0 1 0\nf 1 2 3\n";
        rad_result r = load_mem(nul_text, sizeof nul_text - 1, NULL, &o, err, sizeof err);
        CHECK(r == RAD_ERROR_FORMAT, "got %d", r);
        CHECK(strstr(err, "<obj>:2:") != NULL, "message '%s'", err);
        CHECK_RESULT(rad_obj_load_memory(NULL, 5, NULL, 0, &o, err, sizeof err),
                     RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad_obj_load_memory("f", 1, NULL, 0, NULL, err, sizeof err),
                     RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad_obj_load_memory(NULL, 0, NULL, 0, &o, err, sizeof err),
                     RAD_ERROR_EMPTY_SCENE);
        /* a tiny message buffer is truncated, never overflowed */
        r = load_str("v 1 2\n", NULL, &o, err, 4);
        CHECK(r == RAD_ERROR_FORMAT && strlen(err) == 3, "truncation '%s'", err);
    }
    TEST_END();
}

/* ---------------------------------------------------------------- robustness */
static uint32_t rng_state = 12345u;
static uint32_t rng(void)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return rng_state >> 8;
}

static int known_code(rad_result r)
{
    return r == RAD_OK || r == RAD_ERROR_FORMAT || r == RAD_ERROR_BAD_INDEX ||
           r == RAD_ERROR_NONFINITE || r == RAD_ERROR_EMPTY_SCENE;
}

static void test_fuzz(const char *dir)
{
    char path[600], mpath[600], err[512];
    size_t ol = 0, ml = 0;
    char *obj = NULL, *mtl = NULL;
    static const char alphabet[] = " \t\n\r/-+.#\\0123456789eEfvgonatiu\x01\x80";
    int it, counts[4] = {0, 0, 0, 0};
    TEST_BEGIN("obj_fuzz_mutations");
    if (dir) {
        snprintf(path, sizeof path, "%s/cornell_box_holed_ceiling.obj", dir);
        snprintf(mpath, sizeof mpath, "%s/cornell_box.mtl", dir);
        obj = read_text(path, &ol);
        mtl = read_text(mpath, &ml);
    }
    if (!obj || !mtl) {
        free(obj);
        free(mtl);
        obj = (char *)malloc(200);
        mtl = (char *)malloc(100);
        if (!obj || !mtl) {
            CHECK(0, "no memory");
            TEST_END();
            return;
        }
        strcpy(obj, "mtllib x\nusemtl a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
                    "f -1/1 -2 -3\nvt 0 0\ng grp\nf 1//1 2 3\n");
        strcpy(mtl, "newmtl a\nKd 0.5 0.5 0.5\nKe 1 1 1\n");
        ol = strlen(obj);
        ml = strlen(mtl);
    }
    for (it = 0; it < 6000; it++) {
        size_t n = ol, k, edits = 1 + rng() % 6;
        char *buf = (char *)malloc(ol + 16);
        rad_obj o;
        rad_result r;
        if (!buf)
            break;
        memcpy(buf, obj, ol);
        for (k = 0; k < edits && n > 0; k++) {
            size_t at = rng() % n;
            switch (rng() % 4) {
            case 0: /* replace */
                buf[at] = alphabet[rng() % (sizeof alphabet - 1)];
                break;
            case 1: /* delete */
                memmove(buf + at, buf + at + 1, n - at - 1);
                n--;
                break;
            case 2: /* insert */
                if (n < ol + 15) {
                    memmove(buf + at + 1, buf + at, n - at);
                    buf[at] = alphabet[rng() % (sizeof alphabet - 1)];
                    n++;
                }
                break;
            default: /* truncate */
                n = at;
                break;
            }
        }
        r = load_mem(buf, n, (it & 1) ? mtl : NULL, &o, err, sizeof err);
        CHECK(known_code(r), "iteration %d: code %d (%s)", it, r, err);
        if (r == RAD_OK)
            CHECK(obj_consistent(&o), "iteration %d: inconsistent result", it);
        counts[r == RAD_OK ? 0 : r == RAD_ERROR_FORMAT ? 1 : r == RAD_ERROR_BAD_INDEX ? 2 : 3]++;
        rad_obj_free(&o);
        free(buf);
    }
    /* pure random bytes: binary garbage must be refused as FORMAT */
    for (it = 0; it < 300; it++) {
        size_t n = 64 + rng() % 600, k; /* shorter can be all printable by chance */
        unsigned char *buf = (unsigned char *)malloc(n);
        rad_obj o;
        rad_result r;
        if (!buf)
            break;
        for (k = 0; k < n; k++)
            buf[k] = (unsigned char)rng();
        r = load_mem((const char *)buf, n, NULL, &o, err, sizeof err);
        CHECK(r == RAD_ERROR_FORMAT, "random %d: code %d (%s)", it, r, err);
        rad_obj_free(&o);
        free(buf);
    }
    printf("  mutations: %d ok, %d format, %d bad index, %d other\n", counts[0], counts[1],
           counts[2], counts[3]);
    free(obj);
    free(mtl);
    TEST_END();
}

/* ---------------------------------------------------------------- shared scenes */
typedef struct scene_case {
    const char *name;
    const char *file;
    size_t triangles, vertices, min_materials;
} scene_case;

static void test_shared_scenes(void)
{
    static const scene_case scenes[] = {
        {"cornell_box", "cornell_box/cornell_box_holed_ceiling.obj", 38, 76, 8},
        {"sibenik", "sibenik/sibenik.obj", 75165, 44713, 15},
        {"conference", "conference/conference.obj", 331179, 194399, 1},
        {"sponza", "sponza/sponza.obj", 262205, 165046, 24},
    };
    const char *root = getenv("RAD_SCENES");
    size_t k;
    if (!root || !root[0])
        root = "../shared/scenes";
    for (k = 0; k < sizeof scenes / sizeof *scenes; k++) {
        char name[64], path[1024], err[512];
        rad_obj o;
        rad_result r;
        double t0, t1;
        snprintf(name, sizeof name, "obj_scene_%s", scenes[k].name);
        snprintf(path, sizeof path, "%s/%s", root, scenes[k].file);
        if (!file_exists(path)) {
            TEST_SKIP(name, "scenes not found");
            continue;
        }
        TEST_BEGIN(name);
        t0 = rad_test_now();
        r = rad_obj_load_file(path, &o, err, sizeof err);
        t1 = rad_test_now();
        CHECK(r == RAD_OK, "%d %s", r, err);
        if (r == RAD_OK) {
            size_t used = 0, m, t;
            unsigned char *seen = (unsigned char *)calloc(o.material_count, 1);
            if (seen) {
                for (t = 0; t < o.triangle_count; t++)
                    seen[o.tri_material[t]] = 1;
                for (m = 0; m < o.material_count; m++)
                    used += seen[m];
                free(seen);
            }
            printf("  %s: %zu vertices, %zu triangles, %zu materials (%zu used), %zu groups, "
                   "%.3f s\n",
                   scenes[k].name, o.vertex_count, o.triangle_count, o.material_count, used,
                   o.group_count, t1 - t0);
            CHECK(o.triangle_count == scenes[k].triangles, "triangles %zu, expected %zu",
                  o.triangle_count, scenes[k].triangles);
            CHECK(o.vertex_count == scenes[k].vertices, "vertices %zu, expected %zu",
                  o.vertex_count, scenes[k].vertices);
            CHECK(used >= scenes[k].min_materials, "materials used %zu", used);
            CHECK(find_material(&o, "(default)") < 0, "faces without usemtl");
            CHECK(obj_consistent(&o), "inconsistent");
        }
        rad_obj_free(&o);
        TEST_END();
    }
}

int main(void)
{
    const char *dir = cornell_dir();
    const char *t = getenv("TMPDIR");
    snprintf(tmpdir, sizeof tmpdir, "%s/rad_test_obj_XXXXXX", t && t[0] ? t : "/tmp");
    if (!mkdtemp(tmpdir)) {
        printf("FAIL obj_setup: mkdtemp failed\n");
        return 1;
    }
    if (dir)
        test_cornell(dir);
    else
        TEST_SKIP("obj_cornell", "scenes/cornell_box not found (run from the repo root)");
    test_syntax();
    test_files();
    test_errors();
    test_fuzz(dir);
    test_shared_scenes();
    {
        /* tidy up the scratch files (best effort) */
        char cmd[600];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
        if (system(cmd) != 0)
            printf("  (could not remove %s)\n", tmpdir);
    }
    return TEST_EXIT();
}
