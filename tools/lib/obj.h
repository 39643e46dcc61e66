/* obj.h - Wavefront OBJ + MTL loader for the rad tools (not part of the core library).
 *
 * Reads positions, texture coordinates (vt: lightmap UVs, see tools/lib/sceneio.c) and
 * faces; everything else a radiosity bake does not need (vn, s, l, p, usemap, curves, ...) is
 * skipped. The result maps directly onto rad_scene_desc:
 *   desc.positions = o.positions, desc.indices = o.indices, desc.triangle_materials = o.tri_material,
 *   desc.materials = o.materials (and the counts).
 *
 * Choices (documented here because callers see them):
 *  - Polygons are fan-triangulated from their first vertex: (v0 v1 v2), (v0 v2 v3), ...
 *    Degenerate triangles are kept (rad_scene_create skips and counts zero-area ones).
 *  - Vertex, vt and vn indices may be positive (1-based) or negative (relative to the vertices
 *    read so far). They must refer to an element already defined: 0, or beyond the count so far,
 *    is RAD_ERROR_BAD_INDEX. vn indices are range-checked but otherwise ignored; vt indices
 *    are kept per triangle corner (uv_indices; UINT32_MAX on a corner without one).
 *  - vt u [v [w]]: u and v are kept (v = 0 when absent); a malformed number is RAD_ERROR_FORMAT,
 *    a NaN/Inf one is kept (the CLI's scene loader then leaves the vt out of the scene, and
 *    rad_lightmap_create rejects it as caller UVs).
 *  - Extra numbers on a v line (w, or vertex colour r g b) are ignored, but must be numbers.
 *  - Groups: the group of a face is the most recent o or g statement. A g line with several
 *    names gives ONE group named by the joined names, separated by single spaces
 *    ("g a  b" -> "a b"). A bare "g"/"o", or faces before any o/g, give the group "default".
 *    Groups are listed in order of their first face; a name that has no face is not listed.
 *    The same name used again (o or g, before or after collapsing whitespace, and "g default"
 *    after the implicit "default") continues the same group: group names are distinct.
 *  - Materials: every material defined in the loaded MTL files is listed, in definition order,
 *    used or not (so indices are stable). A newmtl name defined again replaces the earlier one
 *    (last definition wins, same index). Kd = albedo, Ke = emitted radiance, other keys ignored.
 *    "Kd r" means r r r. A material without Kd gets Kd 0.8 0.8 0.8 (same as the built-in
 *    default); without Ke it emits 0. Values are not range-checked (rad_scene_create does);
 *    NaN/Inf is RAD_ERROR_NONFINITE.
 *  - Faces before any usemtl use the material named "(default)": an extra built-in one, Kd 0.8
 *    grey, appended after the MTL materials (only when such faces exist), unless an MTL
 *    defines "(default)" itself; then that material is the default (its Kd/Ke, its index) and
 *    nothing is appended. So names are always distinct, and a caller that addresses
 *    "(default)" by name reaches every face listed under it. ("default" is an ordinary name.)
 *  - usemtl names are resolved after the whole OBJ is read, so an mtllib line may come after
 *    the usemtl that needs it. A name defined in no loaded MTL is RAD_ERROR_FORMAT, reported at
 *    the line of its first usemtl.
 *  - Names (o, g, usemtl, newmtl) are the rest of the line, trimmed, whitespace runs collapsed.
 *  - '#' starts a comment at the start of a line or of a token ("usemtl a#1" keeps "a#1").
 *    A backslash at the end of a line continues the statement on the next line.
 *  - Line endings LF, CRLF or CR. A UTF-8 byte order mark and a trailing DOS ^Z are skipped.
 *    Other control bytes (NUL, ...) anywhere mean the file is binary: RAD_ERROR_FORMAT.
 *  - Numbers are parsed by a locale-independent parser (no strtod), so setlocale() in the CLI
 *    cannot break loading.
 *
 * Errors: a rad_result and a one-line message "file:line: what" in err (may be NULL). On error
 * *out is left zeroed (nothing to free, rad_obj_free is still safe).
 *   RAD_ERROR_INVALID_ARGUMENT  NULL path/out/obj_text
 *   RAD_ERROR_IO                OBJ or an mtllib file cannot be opened or read
 *   RAD_ERROR_FORMAT            malformed number/face/statement, binary data, unknown usemtl
 *   RAD_ERROR_BAD_INDEX         index 0 or out of range
 *   RAD_ERROR_NONFINITE         NaN/Inf (or overflowing) coordinate, Kd or Ke
 *   RAD_ERROR_EMPTY_SCENE       no faces
 *   RAD_ERROR_LIMIT             more than UINT32_MAX vertices/triangles
 *   RAD_ERROR_OUT_OF_MEMORY
 */
#ifndef RAD_OBJ_H
#define RAD_OBJ_H

#include <stddef.h>
#include <stdint.h>

#include "rad.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rad_obj {
    float *positions;        /* 3 per vertex */
    size_t vertex_count;
    uint32_t *indices;       /* 3 per triangle, 0-based */
    size_t triangle_count;
    uint32_t *tri_material;  /* per triangle, index into materials */
    rad_material *materials;
    char **material_names;   /* material_count names */
    size_t material_count;
    uint32_t *tri_group;     /* per triangle, index into group_names */
    char **group_names;
    size_t group_count;
    float *uvs;              /* 2 per vt (u, v), in file order */
    size_t uv_count;
    uint32_t *uv_indices;    /* 3 per triangle: index into uvs per corner, UINT32_MAX = none */
} rad_obj;

/* mtllib paths are relative to the directory of path (absolute paths are used as they are). */
rad_result rad_obj_load_file(const char *path, rad_obj *out, char *err, size_t err_size);

/* obj_text need not be NUL-terminated. mtl_text (NULL = none) is the material library: when
 * given it is parsed once, and mtllib lines then load nothing more; with NULL, mtllib lines
 * are ignored (so any usemtl fails). Messages name the sources "<obj>" and "<mtl>". */
rad_result rad_obj_load_memory(const char *obj_text, size_t obj_len, const char *mtl_text,
                               size_t mtl_len, rad_obj *out, char *err, size_t err_size);

/* Frees everything and zeroes *o. NULL and a zeroed struct are fine. */
void rad_obj_free(rad_obj *o);

/* Index of the group called name, -1 if none. */
int rad_obj_find_group(const rad_obj *o, const char *name);

#ifdef __cplusplus
}
#endif
#endif /* RAD_OBJ_H */
