/* fuzz_obj.c - libFuzzer harness for the OBJ/MTL loader (tools/lib/obj.c, rad_obj_load_memory).
 *
 * Input: a 2-byte little-endian length L, then the MTL text (L bytes, clamped to what is
 * there), then the OBJ text (the rest). L = 0xFFFF means no MTL at all (mtl_text NULL, so
 * every usemtl fails); inputs shorter than 2 bytes are OBJ text alone. Memory mode never
 * opens a file (mtllib lines load nothing).
 *
 * Invariants checked (a failure aborts, which libFuzzer reports as a crash):
 *  - the loader returns RAD_OK or a known negative error code;
 *  - on an error: a non-empty one-line message naming its source ("<obj>..." or "<mtl>...")
 *    and *out left zeroed;
 *  - on RAD_OK: at least one triangle; every index < vertex_count, every tri_material <
 *    material_count, every tri_group < group_count; positions and materials finite; names
 *    non-empty, trimmed, whitespace runs collapsed; material names distinct, group names
 *    distinct; groups listed
 *    in order of their first face and each used by a face;
 *  - rad_scene_create on the result returns a known code (any), and on RAD_OK its info
 *    agrees with the input (kept + degenerate = triangles, same material count) and a few
 *    ray queries run.
 * rad_obj_free runs on every path (ASan reports leaks and double frees). */
#include "obj.h"
#include "rad.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_CHECK(cond, ...)                                                                \
    do {                                                                                     \
        if (!(cond)) {                                                                       \
            fprintf(stderr, "fuzz_obj: %s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                                    \
            fputc('\n', stderr);                                                             \
            abort();                                                                         \
        }                                                                                    \
    } while (0)

static int known_error(rad_result r)
{
    return r < 0 && r >= RAD_ERROR_NO_MATRIX;
}

static int is_ws(char c)
{
    return c == ' ' || c == '\t';
}

static void check_name(const char *what, size_t i, const char *s)
{
    size_t k, len;
    FUZZ_CHECK(s != NULL, "%s %zu: NULL name", what, i);
    len = strlen(s);
    FUZZ_CHECK(len > 0, "%s %zu: empty name", what, i);
    FUZZ_CHECK(!is_ws(s[0]) && !is_ws(s[len - 1]), "%s %zu: name '%s' not trimmed", what, i, s);
    for (k = 0; k < len; ++k) {
        FUZZ_CHECK((unsigned char)s[k] >= 0x20 || s[k] == '\t', "%s %zu: control byte 0x%02x in name", what, i,
                   (unsigned)(unsigned char)s[k]);
        FUZZ_CHECK(!(k && is_ws(s[k]) && is_ws(s[k - 1])), "%s %zu: whitespace run in name '%s'", what, i, s);
    }
}

static void check_obj(const rad_obj *o)
{
    size_t i, j, max_group = 0;
    int seen_group = 0;
    FUZZ_CHECK(o->triangle_count > 0, "OK with no triangles");
    FUZZ_CHECK(o->positions && o->indices && o->tri_material && o->tri_group, "NULL arrays");
    FUZZ_CHECK(o->material_count > 0 && o->materials && o->material_names, "no materials");
    FUZZ_CHECK(o->group_count > 0 && o->group_names, "no groups");
    for (i = 0; i < 3 * o->vertex_count; ++i)
        FUZZ_CHECK(isfinite(o->positions[i]), "position %zu not finite", i);
    for (i = 0; i < 3 * o->triangle_count; ++i)
        FUZZ_CHECK(o->indices[i] < o->vertex_count, "index %zu = %u >= vertex_count %zu", i, o->indices[i],
                   o->vertex_count);
    for (i = 0; i < o->triangle_count; ++i) {
        FUZZ_CHECK(o->tri_material[i] < o->material_count, "tri_material[%zu] = %u >= %zu", i, o->tri_material[i],
                   o->material_count);
        FUZZ_CHECK(o->tri_group[i] < o->group_count, "tri_group[%zu] = %u >= %zu", i, o->tri_group[i],
                   o->group_count);
        /* groups in order of their first face */
        FUZZ_CHECK(o->tri_group[i] <= (seen_group ? max_group + 1 : 0), "group %u first used after group %zu",
                   o->tri_group[i], max_group);
        if (!seen_group || o->tri_group[i] > max_group) max_group = o->tri_group[i];
        seen_group = 1;
    }
    FUZZ_CHECK(max_group + 1 == o->group_count, "%zu groups listed, %zu used", o->group_count, max_group + 1);
    for (i = 0; i < o->material_count; ++i) {
        int k;
        for (k = 0; k < 3; ++k)
            FUZZ_CHECK(isfinite(o->materials[i].albedo[k]) && isfinite(o->materials[i].emission[k]),
                       "material %zu not finite", i);
        check_name("material", i, o->material_names[i]);
        for (j = 0; j < i; ++j)
            FUZZ_CHECK(strcmp(o->material_names[i], o->material_names[j]) != 0, "material name '%s' twice",
                       o->material_names[i]);
    }
    for (i = 0; i < o->group_count; ++i) {
        check_name("group", i, o->group_names[i]);
        for (j = 0; j < i; ++j)
            FUZZ_CHECK(strcmp(o->group_names[i], o->group_names[j]) != 0, "group name '%s' twice",
                       o->group_names[i]);
    }
}

static void check_scene(const rad_obj *o)
{
    rad_scene_desc sd;
    rad_scene *scene = (rad_scene *)&sd;
    rad_scene_info si;
    rad_result r;
    memset(&sd, 0, sizeof sd); /* default hooks */
    sd.positions = o->positions;
    sd.vertex_count = o->vertex_count;
    sd.indices = o->indices;
    sd.triangle_count = o->triangle_count;
    sd.triangle_materials = o->tri_material;
    sd.materials = o->materials;
    sd.material_count = o->material_count;
    r = rad_scene_create(&sd, &scene);
    FUZZ_CHECK(r == RAD_OK || known_error(r), "rad_scene_create: unknown result %d", (int)r);
    if (r != RAD_OK) {
        FUZZ_CHECK(scene == NULL, "rad_scene_create failed (%d) but *out was not cleared", (int)r);
        return;
    }
    FUZZ_CHECK(scene != NULL, "RAD_OK without a scene");
    FUZZ_CHECK(rad_scene_get_info(scene, &si) == RAD_OK, "scene info");
    FUZZ_CHECK(si.triangle_count > 0, "scene with no kept triangle");
    /* coincident coplanar twins are dropped at load and counted (rad/duplicates.c) */
    FUZZ_CHECK(si.triangle_count + si.degenerate_triangles + si.duplicate_triangles == o->triangle_count,
               "kept %zu + degenerate %zu + duplicate %zu != %zu triangles", si.triangle_count,
               si.degenerate_triangles, si.duplicate_triangles, o->triangle_count);
    FUZZ_CHECK(si.duplicate_area >= 0.0 && si.duplicate_area == si.duplicate_area, "duplicate area %g",
               si.duplicate_area);
    FUZZ_CHECK(si.material_count == o->material_count, "material count");
    {
        /* rays from outside the bounds towards the centre, and from the centre outwards */
        float orig[18], dir[18], c[3], e[3];
        rad_hit hits[6];
        int a, k;
        for (k = 0; k < 3; ++k) {
            c[k] = 0.5f * (si.bounds_min[k] + si.bounds_max[k]);
            e[k] = si.bounds_max[k] - si.bounds_min[k] + 1.0f;
        }
        for (a = 0; a < 3; ++a)
            for (k = 0; k < 3; ++k) {
                orig[3 * a + k] = c[k] + (k == a ? e[k] : 0.0f);
                dir[3 * a + k] = k == a ? -1.0f : 0.0f;
                orig[9 + 3 * a + k] = c[k];
                dir[9 + 3 * a + k] = k == a ? 1.0f : 0.3f;
            }
        r = rad_scene_intersect(scene, 6, orig, dir, NULL, hits);
        FUZZ_CHECK(r == RAD_OK || known_error(r), "intersect %d", (int)r);
        for (a = 0; a < 6 && r == RAD_OK; ++a)
            FUZZ_CHECK(hits[a].triangle == UINT32_MAX || hits[a].triangle < si.triangle_count, "hit triangle %u",
                       hits[a].triangle);
    }
    rad_scene_destroy(scene);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *mtl = NULL, *obj = (const char *)data;
    size_t mtl_len = 0, obj_len = size;
    char err[512];
    rad_obj o;
    rad_result r;

    if (size >= 2) {
        size_t v = (size_t)data[0] | ((size_t)data[1] << 8);
        obj = (const char *)data + 2;
        obj_len = size - 2;
        if (v != 0xFFFFu) {
            mtl_len = v < obj_len ? v : obj_len;
            mtl = obj;
            obj += mtl_len;
            obj_len -= mtl_len;
        }
    }
    memset(err, 'x', sizeof err);
    memset(&o, 0x5a, sizeof o);
    r = rad_obj_load_memory(obj, obj_len, mtl, mtl_len, &o, err, sizeof err);
    if (r != RAD_OK) {
        static const rad_obj zero;
        size_t len;
        FUZZ_CHECK(known_error(r), "unknown result %d", (int)r);
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL, "message not terminated");
        len = strlen(err);
        FUZZ_CHECK(len > 0, "error %d (%s) with an empty message", (int)r, rad_result_string(r));
        FUZZ_CHECK(strchr(err, '\n') == NULL && strchr(err, '\r') == NULL, "message not one line: '%s'", err);
        FUZZ_CHECK(strncmp(err, "<obj>", 5) == 0 || strncmp(err, "<mtl>", 5) == 0,
                   "message does not name its source: '%s'", err);
        FUZZ_CHECK(memcmp(&o, &zero, sizeof o) == 0, "error %d but *out not zeroed", (int)r);
        rad_obj_free(&o);
        return 0;
    }
    check_obj(&o);
    check_scene(&o);
    rad_obj_free(&o);
    return 0;
}
