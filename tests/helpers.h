/* helpers.h - what several test programs (tests/test_*.c, tests/<dir>/test_*.c) and the
 * benchmarks (tests/perf/) share instead of keeping copies: a monotonic clock, relative error
 * norms, little-endian byte access and CRC-32 for tests that edit .radb bytes, and a growable triangle soup with quads and axis-aligned boxes from which scenes are
 * built. The threaded parallel_for hook is tools/threads.h (rad_threads_hooks), already in the
 * tool library every test links. tests/helpers.c is compiled into each test program and
 * benchmark (the Makefile's test rule, scripts/bench.mk's perf rule). */
#ifndef RAD_TESTS_HELPERS_H
#define RAD_TESTS_HELPERS_H

#include "rad.h"

#include <stddef.h>
#include <stdint.h>

/* ------------------------------------------------------------ clock */
/* Seconds on a monotonic clock (CLOCK_MONOTONIC): for printed timings and benchmarks; unit
 * tests do not assert on it (they would flake under load). */
double rad_test_now(void);

/* ------------------------------------------------------------ error norms */
/* ||a - b||_2 / ||b||_2, or ||a - b||_2 when b is all zero; accumulated in double. */
double rad_test_rel_rms(const double *a, const double *b, size_t n);
double rad_test_rel_rms_f(const float *a, const float *b, size_t n);
double rad_test_rel_rms_fd(const float *a, const double *b, size_t n);

/* ------------------------------------------------------------ file bytes (.radb editing) */
/* Little-endian reads and writes, as the .radb format stores every word. */
uint32_t rad_test_rd32(const unsigned char *b);
uint64_t rad_test_rd64(const unsigned char *b);
void rad_test_wr32(unsigned char *b, uint32_t v);
void rad_test_wr64(unsigned char *b, uint64_t v);
/* CRC-32 (IEEE 802.3, reflected, as zlib): an implementation independent of the library's. */
uint32_t rad_test_crc32(const unsigned char *p, size_t n);
/* Recomputes a .radb header's CRC (word at byte 32, over the 64 header bytes with it zero). */
void rad_test_radb_fix_header_crc(unsigned char *d);

/* ------------------------------------------------------------ triangle soup */
/* Zero-initialised = empty. An allocation failure sets failed and makes every later add a
 * no-op; rad_test_geo_scene then reports RAD_ERROR_OUT_OF_MEMORY. */
typedef struct rad_test_geo {
    float *pos;
    uint32_t *idx, *mat;
    uint32_t nv, nt, cap_v, cap_t;
    int failed;
} rad_test_geo;

void rad_test_geo_free(rad_test_geo *g);
/* Room for dv more vertices and dt more triangles; 0 (and failed set) when out of memory. */
int rad_test_geo_reserve(rad_test_geo *g, uint32_t dv, uint32_t dt);
/* Triangle a, b, c (CCW seen from its front), in double, stored as float; own 3 vertices, so
 * pos holds 9 floats per triangle in order (the layout of rad_scene's tri_verts). */
void rad_test_geo_tri(rad_test_geo *g, const double a[3], const double b[3], const double c[3], uint32_t mat);
/* Parallelogram o, o+u, o+u+v, o+v: two triangles (own vertices), front normal along u x v. */
void rad_test_geo_para(rad_test_geo *g, const double o[3], const double u[3], const double v[3], uint32_t mat);
/* The parallelogram o, o+u, o+u+v, o+v split into nu x nv cells (row by row along u), two
 * triangles each (own vertices), front along u x v. */
void rad_test_geo_grid(rad_test_geo *g, const double o[3], const double u[3], const double v[3], uint32_t nu, uint32_t nv,
                       uint32_t mat);
/* The big voxelization scene: a 10 x 8 x 3 room with finely tessellated walls (128k triangles,
 * material 0) and a sphere of 201k triangles (radius 1.2 at (5, 4, 1.5), sphere_mat). */
void rad_test_geo_room_sphere(rad_test_geo *g, uint32_t sphere_mat);
/* Quad q[0..3] (a planar polygon in order) as (0 1 2), (0 2 3) on 4 shared vertices. With
 * toward != NULL the order is reversed when needed so that the normal has a non-negative
 * component along toward; with NULL it is kept (front = CCW). */
void rad_test_geo_quad(rad_test_geo *g, const float q[12], const float toward[3], uint32_t mat);
/* Axis-aligned box [lo, hi] as 6 parallelograms, normals inward (a room) or outward (a
 * block). _faces keeps only the faces in the mask: bit 2 a + s is the face of axis a at lo
 * (s = 0) or hi (s = 1). */
#define RAD_TEST_BOX_ALL 0x3Fu
void rad_test_geo_box(rad_test_geo *g, const double lo[3], const double hi[3], int inward, uint32_t mat);
void rad_test_geo_box_faces(rad_test_geo *g, const double lo[3], const double hi[3], int inward, unsigned faces,
                            uint32_t mat);

/* The scene of g (copied by rad_scene_create; g may be freed after). hooks may be NULL;
 * res (may be NULL) gets the result; NULL on failure. */
rad_scene *rad_test_geo_scene(const rad_test_geo *g, const rad_material *mats, uint32_t nm, const rad_hooks *hooks,
                              rad_result *res);
/* A bake of a scene loaded by rad_cli_scene_load (tools/lib/sceneio.h) with its materials
 * replaced by mats (the same count, the same names): patches, F kept or not, BC1 (keeping the
 * float S too) or not. *scene gets the scene made (the caller destroys it); NULL: destroyed
 * here. NULL on failure. */
struct rad_cli_scene;
rad_bake *rad_test_bake_with_materials(const struct rad_cli_scene *cs, const rad_material *mats, const rad_hooks *hooks,
                                       uint32_t patches, int keep_form_factors, int bc1, rad_scene **scene);
/* The closed unit room [0,1]^3 (faces inward, 12 triangles), one grey material of albedo a. */
rad_scene *rad_test_room_scene(float albedo, const rad_hooks *hooks, rad_result *res);

#endif
