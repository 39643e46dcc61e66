/* scenegen.h - generated test scenes for the rad tools: `rad scene rooms` (tools/cli/cmd_scene.c).
 *
 * rooms: R rooms, 4 m x 4 m, 2.6 m high (metres), in a row along +x or in a near-square grid,
 * separated by 0.2 m thick walls. Neighbouring rooms are joined by a 0.9 m x 2.1 m door: the
 * hole is cut out of both wall faces (the faces around it are separate quads) and the opening
 * is lined with jambs, a lintel and a threshold, so the rooms are closed except through their
 * doors. Doors alternate between 1/4 and 3/4 along their wall, so consecutive doors do not line
 * up. Every surface faces into its room. Materials: floor, ceiling, door linings, one wall
 * colour per room (from the seed), and a 1 m x 1 m emissive ceiling panel (Ke 10, Kd 0.8) in the
 * centre of every room (or of room 0 only). Output is deterministic: coordinates are whole
 * millimetres printed as integers, so the text does not depend on the locale or the platform. */
#ifndef RAD_TOOLS_SCENEGEN_H
#define RAD_TOOLS_SCENEGEN_H

#include <stddef.h>
#include <stdint.h>

#define RAD_ROOMS_MAX 4096u

typedef struct rad_rooms_desc {
    uint32_t count;       /* rooms, 1..RAD_ROOMS_MAX */
    uint32_t seed;        /* wall colours */
    int grid;             /* 0: a row along +x; 1: a near-square grid (rows along +z) */
    int light_first_only; /* 1: a light panel in room 0 only; 0: one in every room */
    const char *mtllib;   /* MTL file name the OBJ refers to (NULL: no mtllib line) */
} rad_rooms_desc;

/* Writes the OBJ and MTL texts into malloc'ed, NUL-terminated buffers (free() them).
 * Returns 0, or -1 for a bad desc or out of memory (nothing to free then). Also reports the
 * triangle count when triangles != NULL. */
int rad_rooms_generate(const rad_rooms_desc *desc, char **obj, size_t *obj_len, char **mtl, size_t *mtl_len,
                       size_t *triangles);

#endif
