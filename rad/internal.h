/* internal.h - private structures and module interfaces of the rad core.
 * Not installed; backends and tests inside this repo may include it. */
#ifndef RAD_INTERNAL_H
#define RAD_INTERNAL_H

#include "rad.h"

#include <stdarg.h>

/* ------------------------------------------------------------ memory, logging */
void *rad__alloc(const rad_hooks *hooks, size_t size);
void *rad__calloc(const rad_hooks *hooks, size_t count, size_t size); /* zeroed, overflow-checked */
void rad__free(const rad_hooks *hooks, void *ptr);
/* a*b without overflow: returns 1 and writes *out, or 0 on overflow. */
int rad__mul_size(size_t a, size_t b, size_t *out);
int rad__add_size(size_t a, size_t b, size_t *out);
void rad__log(const rad_hooks *hooks, int level, const char *fmt, ...);
/* Runs fn over [0,count) through hooks->parallel_for, or serially. */
void rad__parallel_for(const rad_hooks *hooks, rad_task_fn fn, void *ctx, size_t count);
int rad__isfinite(double x);

/* ------------------------------------------------------------ small vector math */
#define RAD__DOT(a, b) ((a)[0] * (b)[0] + (a)[1] * (b)[1] + (a)[2] * (b)[2])
/* t1, t2: an orthonormal frame around the unit vector n (Duff et al. 2017, branch-free
 * apart from the sign of n_z). */
void rad__frame(const double n[3], double t1[3], double t2[3]);
/* A 32-bit integer hash (lowbias32): decorrelates deterministic per-point ray patterns. */
uint32_t rad__hash32(uint32_t x);

/* ------------------------------------------------------------ BVH (rad/bvh.c) */
typedef struct rad__bvh rad__bvh;
/* tri_verts: 9 floats per triangle. The BVH keeps its own copy. */
rad_result rad__bvh_build(const rad_hooks *hooks, const float *tri_verts, uint32_t tri_count,
                          rad__bvh **out);
void rad__bvh_destroy(const rad_hooks *hooks, rad__bvh *bvh);
/* Closest hit with t in (tmin, tmax); dir need not be unit. Returns 1 on hit. */
int rad__bvh_intersect(const rad__bvh *bvh, const float orig[3], const float dir[3], float tmin,
                       float tmax, float *t, uint32_t *tri, float *u, float *v);
/* Any hit with t in (tmin, tmax). Returns 1 when blocked. */
int rad__bvh_occluded(const rad__bvh *bvh, const float orig[3], const float dir[3], float tmin,
                      float tmax);
/* Triangles whose leaf box overlaps [lo, hi] (a superset), until visit returns non-zero. */
void rad__bvh_box_query(const rad__bvh *bvh, const float lo[3], const float hi[3],
                        int (*visit)(void *user, uint32_t id), void *user);
/* rad_visibility_callback-compatible segment test: user = const rad__bvh*. The segment
 * ends are shrunk by a small relative epsilon so surfaces at the endpoints do not count. */
void rad__bvh_segments_occluded(void *user, size_t count, const float *from, const float *to,
                                uint8_t *blocked);

/* ------------------------------------------------------------ scene (rad/scene.c) */
struct rad_scene {
    rad_hooks hooks;
    uint32_t tri_count;       /* kept (non-degenerate) triangles */
    float *tri_verts;         /* 9 per triangle */
    float *tri_normals;       /* 3 per triangle, unit geometric normal (right-hand rule) */
    float *tri_areas;         /* 1 per triangle */
    uint32_t *tri_material;   /* 1 per triangle */
    uint32_t material_count;
    rad_material *materials;
    char *names;              /* material names, each NUL-terminated, or NULL (all unnamed) */
    uint32_t *name_offset;    /* material_count offsets into names, or NULL */
    uint32_t *emissive;       /* indices of emissive triangles */
    uint32_t emissive_count;
    size_t degenerate_count;
    size_t duplicate_count;   /* coincident coplanar triangles dropped (rad/duplicates.c) */
    double duplicate_area;
    uint32_t *tri_source;     /* 1 per kept triangle: its index in the caller's input */
    float *tri_uv;            /* 6 per kept triangle: lightmap UVs (rad_scene_desc.uvs), or NULL */
    size_t input_triangle_count;
    float bmin[3], bmax[3];
    double total_area;
    rad__bvh *bvh;
};

/* drop[t] = 1 for each kept triangle that duplicates winning ones (needs s->bvh); returns the
 * count. */
size_t rad__scene_find_duplicates(const rad_scene *s, const rad_scene_desc *d, uint8_t *drop);

/* ---------------------------------------- patches (rad/voxel.c, cull.c, samples.c, gather.c) */
/* The simplified scene: one patch per (voxel, axis direction) holding surface.
 * Axis classes: 0 = +x, 1 = -x, 2 = +y, 3 = -y, 4 = +z, 5 = -z; a triangle piece goes to
 * the class of its normal's dominant component. */
typedef struct rad__patches {
    uint32_t n;
    float h;                  /* voxel size */
    float origin[3];          /* grid corner */
    uint32_t dims[3];         /* cells per axis */
    /* per patch */
    float *pos;               /* 3n, area-weighted centroid */
    float *nrm;               /* 3n, area-weighted unit normal */
    float *area;              /* n */
    float *albedo;            /* 3n, area-weighted */
    float *emission;          /* 3n, area-weighted radiance */
    uint32_t *cell;           /* n, linear voxel index x + dims[0]*(y + dims[1]*z) */
    uint8_t *axis;            /* n */
    /* clipped polygon pieces (convex, <= 9 vertices each), grouped by patch */
    uint32_t *piece_begin;    /* n+1: pieces of patch i are [piece_begin[i], piece_begin[i+1]) */
    uint32_t *piece_vbegin;   /* piece_count+1: vertex ranges into piece_verts */
    float *piece_verts;       /* 3 per vertex */
    float *piece_nrm;         /* 3 per piece, unit normal of the source triangle */
    uint32_t *piece_tri;      /* source triangle per piece */
    uint32_t piece_count;
    /* form-factor / direct-light sample points, grouped by patch; areas sum to patch area */
    uint32_t *sample_begin;   /* n+1 */
    float *sample_pos;        /* 3 per sample */
    float *sample_nrm;        /* 3 per sample */
    float *sample_area;       /* 1 per sample */
    uint32_t sample_count;
    /* lookup (cell, axis) -> patch: keys cell*6+axis sorted ascending, with patch ids */
    uint64_t *key_sorted;
    uint32_t *key_patch;
    /* occupancy bitset over cells (any patch), for the DDA */
    uint8_t *occupied;        /* (dims[0]*dims[1]*dims[2] + 7) / 8 bytes */
    /* the materials of each patch's surface: pairs [mat_begin[i], mat_begin[i+1]) of material
     * and area fraction (summing to 1), from the pieces at bake time, kept in the file; NULL
     * for files from before it (runtime albedo changes need them) */
    uint32_t *mat_begin;      /* n+1 */
    uint32_t *mat_id;
    float *mat_frac;
    /* hidden-surface culling at voxelization (0 when off or after loading a file) */
    uint32_t culled_patches;  /* (cell, class) pairs whose surface was all hidden */
    uint32_t culled_partial;  /* patches that lost part of their surface */
    double culled_area;       /* hidden area removed */
} rad__patches;

typedef struct rad__voxelize_desc {
    float voxel_size;          /* > 0, or 0 to choose from target_patches */
    uint32_t target_patches;
    uint32_t samples_per_patch;/* target sample points per patch (>= 1) */
    rad_progress_fn progress;  /* optional, stage "voxelize" */
    void *progress_user;
    int cull;                  /* 1: no patches for hidden surface (rad/cull.c) */
} rad__voxelize_desc;

rad_result rad__voxelize(const rad_scene *scene, const rad__voxelize_desc *desc,
                         rad__patches *out);
void rad__patches_free(const rad_hooks *hooks, rad__patches *p);
/* Fills p->mat_begin/mat_id/mat_frac from the pieces (rad/patchmat.c). */
rad_result rad__patch_materials(const rad_hooks *hooks, const rad_scene *s, rad__patches *p);
/* Patch id for (cell coords, axis) or UINT32_MAX. */
uint32_t rad__patches_find(const rad__patches *p, uint32_t x, uint32_t y, uint32_t z,
                           uint32_t axis);
/* Transfer back (rad_bake_gather's engine, rad/gather.c). */
void rad__patches_gather(const rad__patches *p, size_t count, const float *positions,
                         const float *normals, const float *patch_values, float *out);
/* One point's gather as weights (rad/gather.c): out_c = sum_t w[3t+c] v[3 idx[t]+c], equal to
 * rad__patches_gather's out within float rounding; the edge clamp's branch per channel is the
 * reference values' (3n; NULL: unclamped). idx, w: room for RAD__GATHER_MAX_TERMS terms. */
#define RAD__GATHER_MAX_TERMS 96
size_t rad__patches_gather_weights(const rad__patches *p, const float position[3], const float normal[3],
                                   const float *reference, uint32_t *idx, float *w);
/* Rebuilds lookup and occupancy from cell/axis arrays (used after loading a file). */
rad_result rad__patches_index(const rad_hooks *hooks, rad__patches *p);

/* ------------------------------------------------------------ voxel DDA (rad/dda.c) */
/* rad_visibility_callback-compatible: user = const rad__patches*. 3D-DDA through the
 * occupancy grid; the endpoint cells, and occupied neighbours of an endpoint cell entered
 * within one cell of travel from that endpoint, never block (surfaces in corners share
 * cells). Exact rule in dda.c. */
void rad__dda_segments_occluded(void *user, size_t count, const float *from, const float *to,
                                uint8_t *blocked);

/* ------------------------------------------------------------ form factors (rad/formfactor.c) */
typedef struct rad__ff_desc {
    rad_visibility_callback visibility; /* occluded == NULL: no occlusion */
    rad_progress_fn progress;           /* optional, stage "form_factors" */
    void *progress_user;
    uint64_t *rays_traced;              /* optional out: visibility segments tested */
    int balance;                        /* raise rows to the measured closure (rad/balance.c) */
    struct rad__balance_stats *balance_stats; /* optional out */
} rad__ff_desc;
/* F: n*n floats, row-major, F[i*n+j] = form factor from patch i to patch j.
 * Reciprocity A_i F_ij = A_j F_ji holds exactly; F_ii = 0. */
rad_result rad__form_factors(const rad_hooks *hooks, const rad__patches *p,
                             const rad__ff_desc *desc, float *F);
/* Row balancing (rad/balance.c): each row's sum raised towards the fraction of its
 * hemisphere that hits the scene (closure rays through vis), by symmetric scaling
 * F_ij <- d_i d_j F_ij, so reciprocity holds. Progress reported as stage "form_factors"
 * between f0 and f1. rays (optional) is incremented by the rays traced. */
#define RAD__BALANCE_RAYS 512u /* closure rays per patch */
typedef struct rad__balance_stats {
    double closure_mean;    /* area-weighted mean closure c_i */
    double row_sum_before;  /* area-weighted mean row sum before */
    double row_sum_after;   /* ... after (before rows above 1 are scaled down) */
    uint32_t rows_raised;
    uint32_t sweeps;        /* Sinkhorn sweeps used */
} rad__balance_stats;
rad_result rad__ff_balance(const rad_hooks *hooks, const rad__patches *p,
                           rad_visibility_callback vis, float *F, rad_progress_fn progress,
                           void *progress_user, double f0, double f1, rad__balance_stats *st,
                           uint64_t *rays);
/* Unoccluded form factor from a differential area at point x (unit normal nx) to a planar
 * polygon (verts, count, CCW seen from its front), clipped to the receiver's upper
 * half-space. Exact (Lambert's contour integral). */
double rad__ff_point_polygon(const double x[3], const double nx[3], const double *verts,
                             int count);

/* Patch values (3n) = area-weighted means of per-sample values e (3 per sample). */
void rad__patch_means(const rad__patches *p, const float *e, float *direct);
/* Patch direct light (3n, all channels equal) from the triangles tris emitting radiance 1 and
 * no lights, with d's samples and visibility (rad/direct.c; the emitter bases). */
rad_result rad__bake_direct_unit(const rad_bake *b, const rad_direct_desc *d, const uint32_t *tris, uint32_t tri_count,
                                 float *direct);

/* ------------------------------------------------------------ light types (rad/lights.c) */
#define RAD__PI 3.14159265358979323846
#define RAD__AREA_SIDES 32 /* a disk light is the regular polygon of its area with this many sides */
/* A rect or disk light, ready for many receivers: centre, unit frame (t, b, n: counter-
 * clockwise seen from the emitting side n), half sizes (hw = hh = radius for a disk), area,
 * and its polygon. */
typedef struct rad__area_light {
    double c[3], n[3], t[3], b[3];
    double hw, hh, area;
    int disk, count;
    uint32_t salt;             /* a hash of the centre: decorrelates lights' sample patterns */
    double poly[3 * RAD__AREA_SIDES];
} rad__area_light;
/* RAD_OK or RAD_ERROR_BAD_LIGHT: type, finite fields, signs, sizes, cone angles (rad.h). */
rad_result rad__light_check(const rad_light *L);
/* The range window at distance dist: (1 - (dist/range)^4)^2 clamped at 0, or 1 without range. */
double rad__light_window(const rad_light *L, double dist);
void rad__light_area_setup(const rad_light *L, rad__area_light *a);
/* Unoccluded pi-less form factor from the receiver (x, unit nx) to the front-clipped light;
 * 0 behind the light's emitting side. Irradiance = pi * radiance * this. */
double rad__light_area_ff(const rad__area_light *a, const double x[3], const double nx[3]);
/* The light's point at (u, v) in [0,1)^2: uniform by area (concentric map for a disk). */
void rad__light_area_point(const rad__area_light *a, double u, double v, float y[3]);
/* Point, spot and sun lights: the unshadowed light at x (unit normal nx) per unit intensity,
 * >= 0 (cos/r^2, range window, cone; a sun: the cosine). */
double rad__light_point_weight(const rad_light *L, const double x[3], const double nx[3]);
/* 1 for the types RAD_SHADOWS_MAP shadows with a map (point, spot, sun). */
#define rad__light_has_map(L) ((L)->type == RAD_LIGHT_POINT || (L)->type == RAD_LIGHT_SPOT || (L)->type == RAD_LIGHT_SUN)

/* ------------------------------------------------------------ shadow maps (rad/shadowmap.c) */
/* Depth maps of one light at a time (RAD_SHADOWS_MAP in rad.h); size = texels per face side. */
typedef struct rad__shadow_map rad__shadow_map;
rad_result rad__shadow_map_create(const rad_scene *s, uint32_t size, uint32_t filter, rad__shadow_map **out);
void rad__shadow_map_destroy(rad__shadow_map *m);
/* Rasterises the scene for light L (point, spot or sun). */
rad_result rad__shadow_map_render(rad__shadow_map *m, const rad_light *L);
/* irradiance[3i..] += L's shadowed light at the points (in parallel). */
void rad__shadow_map_shade(const rad__shadow_map *m, size_t count, const float *positions, const float *normals,
                           float *irradiance);

/* ------------------------------------------------------------ dense linear algebra (rad/linalg.c) */
/* C = A * B, all n x n row-major double. Uses BLAS when built with RAD_HAVE_BLAS. */
void rad__gemm_d(const rad_hooks *hooks, uint32_t n, const double *A, const double *B, double *C);
/* C = alpha A B + beta C for strided row-major blocks (A m x p, B p x q, C m x q). */
void rad__gemm_ex_d(const rad_hooks *hooks, uint32_t m, uint32_t p, uint32_t q, double alpha,
                    const double *A, size_t lda, const double *B, size_t ldb, double beta,
                    double *C, size_t ldc);
/* rad__solve_d with progress (fractions f0..f1 of stage) and cancellation. */
rad_result rad__solve_progress_d(const rad_hooks *hooks, uint32_t n, double *A, uint32_t m,
                                 double *B, const char *stage, rad_progress_fn progress,
                                 void *progress_user, double f0, double f1);
/* Solves A X = B in place for X (B n x m row-major, overwritten), A n x n overwritten by
 * its LU factors. Returns RAD_ERROR_NOT_CONVERGENT when a pivot is (numerically) zero. */
rad_result rad__solve_d(const rad_hooks *hooks, uint32_t n, double *A, uint32_t m, double *B);

/* ------------------------------------------------------------ transfer (rad/transfer.c) */
/* Bounds on the spectral radius of F diag(rho_c) for channel c by Collatz-Wielandt
 * iteration on the non-negative matrix. */
rad_result rad__spectral_radius(const rad_hooks *hooks, uint32_t n, const float *F,
                                const float *rho /* 3n */, int channel, double *lower,
                                double *upper);
/* S_c = sum_{i=1..k} (F diag(rho_c))^i for each channel (k = RAD_BOUNCES_INFINITE: exact
 * (I - F^c)^-1 - I by LU in double). S: three planes of n*n floats. */
rad_result rad__transfer_matrix(const rad_hooks *hooks, uint32_t n, const float *F,
                                const float *rho, uint32_t bounces, float *S[3],
                                rad_progress_fn progress, void *progress_user);
/* Naive radiosity: y = sum_{i=1..k} (F diag(rho))^i x, by k products (float F, double acc). */
rad_result rad__naive_bounces(const rad_hooks *hooks, uint32_t n, const float *F, const float *rho,
                              uint32_t bounces, const float *x, double *y);

/* ---------------------------------------- compressed S (rad/compress.c, logscale.c, sparse.c) */
typedef struct rad__compressed {
    uint32_t format;          /* RAD_FORMAT_BC1 */
    uint32_t n4;
    uint32_t zero_level;
    uint32_t outlier_mode;
    float outlier_value;
    uint32_t *perm;           /* n */
    float *row_scale;         /* 3n: true dense row sum / decoded dense row sum */
    uint8_t *blocks;          /* (n4/4)^2 * 8 */
    size_t block_bytes;
    rad_outlier *outliers;
    size_t outlier_count;
    /* Block-sparse storage (tile_row_start == NULL: dense), the layout of rad_matrix in rad.h:
     * blocks then holds only the non-empty tiles, tile_count (tile_size/4)^2 blocks. */
    uint32_t floor_tile;      /* tiles below the log range were zeroed at this edge (0: files
                                 from before that rule) */
    uint32_t tile_size;
    uint32_t tile_count;
    uint32_t *tile_row_start; /* T + 1 */
    uint32_t *tile_col;       /* tile_count */
} rad__compressed;

/* ------------------------------------------------------------ bake (rad/bake.c) */
struct rad_bake {
    rad_hooks hooks;
    rad_scene *scene;         /* owned copy */
    rad__patches patches;
    float *F;                 /* n*n or NULL */
    float *S[3];              /* n*n each, or NULL when only the compressed S is kept */
    float *rho;               /* 3n (patch albedo) */
    rad__compressed comp;     /* format != 0 when S is compressed */
    rad_bake_info info;
};

/* A deep copy of src (rad/clone.c), with or without the float S planes and the compressed S. */
rad_result rad__bake_clone(const rad_bake *src, int with_s, int with_comp, rad_bake **out);
/* Builds b->comp from b->S (float planes) per desc; frees the float S unless keep_float. */
rad_result rad__compress(rad_bake *b, const rad_compress_desc *desc, rad_progress_fn progress,
                         void *progress_user);
void rad__compressed_free(const rad_hooks *hooks, rad__compressed *c);
/* rad__compress to desc->target_error (rad/compress_target.c): picks the setting per scene. */
rad_result rad__compress_target(rad_bake *b, const rad_compress_desc *desc, rad_progress_fn progress,
                                void *progress_user);
/* Outlier threshold t on max-over-channels entry magnitude for three n x n planes
 * (entries > t are outliers) per an RAD_OUTLIERS_* rule. */
rad_result rad__outlier_threshold(const rad_hooks *hooks, uint32_t n, const float *const S[3], uint32_t mode,
                                  float value, float *t);
/* Reference y = S x for a RAD_MATRIX_BC1 view (exact decoder, double sums). */
rad_result rad__bc1_multiply_reference(const rad_matrix *m, const float *x, double *y);
/* The same under any RAD_BC1_DECODE_* decoder (rad/bc1.h). */
rad_result rad__bc1_multiply_reference_ex(const rad_matrix *m, int decoder, const float *x, double *y);
/* Reference decode of the compressed dense part into three n x n float planes (original order). */
rad_result rad__compressed_decode(const rad_hooks *hooks, uint32_t n, const rad__compressed *c,
                                  const float ref[3], float shift, float *planes[3]);

/* The largest channel of entry e of three planes. */
float rad__entry_max(const float *const S[3], size_t e);

/* Log scaling (rad/logscale.c): the 8-bit levels of the three n x n planes S (original
 * order) into q (3 per entry, interleaved), entries above t (outliers) as 0; in parallel. */
void rad__log_quantise(const rad_hooks *hooks, uint32_t n, const float *const S[3], float t, const float ref[3],
                       float shift, uint32_t z, uint8_t *q);
/* Sets every tile x tile tile of the n4 x n4 level image (3 per texel) whose texels are all <= z
 * to level 0 (exact zero in every decoder): entries below the log range. */
void rad__zero_floor_tiles(uint8_t *tex, uint32_t n4, uint32_t tile, uint32_t z);

/* Block-sparse BC1 (rad/sparse.c). Tile edges allowed: multiples of 4 in [4, 65536]. */
#define RAD__TILE_MAX 65536u
#define RAD__TILE_DEFAULT 64u
/* Tiles per side T = ceil(n4 / tile_size) (tile_size a valid edge). */
uint32_t rad__tiles_side(uint32_t n4, uint32_t tile_size);
/* Checks a block-sparse index against a texture side n4 and the block bytes it claims:
 * tile_size valid, row starts from 0, non-decreasing, ending at tile_count, columns strictly
 * ascending within a tile row and < T, block_bytes = tile_count (tile_size/4)^2 8 (overflow-
 * checked). RAD_OK, or RAD_ERROR_INVALID_ARGUMENT. */
rad_result rad__tiles_check(uint32_t n4, uint32_t tile_size, uint32_t tile_count, const uint32_t *row_start,
                            const uint32_t *col, size_t block_bytes);
/* Block row by of a BC1 view as runs of consecutive blocks: dense has one run (the nb blocks of
 * the row), block-sparse one per stored tile of its tile row (tile_size/4 blocks; the last may
 * reach past nb into the zero padding). Returns the run count; rad__bc1_row_run gives run s:
 * its first block column and its blocks (count in *len). */
size_t rad__bc1_row_runs(const rad_matrix *m, size_t by);
const uint8_t *rad__bc1_row_run(const rad_matrix *m, size_t by, size_t s, size_t *bx0, size_t *len);
/* 1 when every texel of the block decodes to exactly 0 under every RAD_BC1_DECODE_* decoder
 * (each selector picks an entry that is 0 in all of them: an endpoint equal to 0, the 3-colour
 * midpoint of two zero endpoints, or 3-colour black). */
int rad__bc1_block_is_zero(const uint8_t block[8]);
/* A BC1 view of the compressed storage (blocks and tiles only: what the block walkers need). */
void rad__compressed_view(const rad__compressed *c, uint32_t n, rad_matrix *m);
/* Keeps only the tiles of c's dense blocks with a texel that decodes to non-zero, when that
 * stores fewer bytes (blocks + index) than the dense blocks; else leaves c dense. */
rad_result rad__tiles_sparsify(const rad_hooks *hooks, rad__compressed *c, uint32_t tile);
/* Bytes of the stored compressed S: blocks, tile index, outliers, permutation, row scales. */
uint64_t rad__compressed_bytes(uint32_t n, const rad__compressed *c);

rad_result rad__scene_clone(const rad_scene *src, const rad_hooks *hooks, rad_scene **out);
/* Copies names (material_count entries or NULL) into s->names (nothing when all are empty). */
rad_result rad__scene_copy_names(rad_scene *s, const char *const *names);
/* Material m's name, "" when unnamed. */
const char *rad__scene_name(const rad_scene *s, uint32_t m);

/* ------------------------------------------------------------ direct light (rad/direct.c) */
/* Irradiance at surface points from lights and emissive triangles (with shadows). */
rad_result rad__direct_points(const rad_scene *scene, const rad_direct_desc *desc, size_t count,
                              const float *positions, const float *normals, uint32_t seed,
                              float *irradiance);

/* ------------------------------------------------------------ final gather rays (rad/finalgather.c) */
/* The rays of rad_bake_final_gather's point `index` (shared with rad/probes.c, so a probe's
 * transfer traces exactly the same rays). */
typedef struct rad__fg_rays {
    uint32_t side;
    double n[3], t[3], s[3], ru, rv;
    float org[3];
} rad__fg_rays;
void rad__fg_rays_init(rad__fg_rays *r, uint32_t seed, size_t index, uint32_t rays, const float *position,
                       const float *normal, double eps);
void rad__fg_ray(const rad__fg_rays *r, uint32_t id, float dir[3]);
/* Closest hit: triangle, hit point and the normal of the side the ray arrives on. */
int rad__fg_hit(const rad_scene *sc, const float org[3], const float dir[3], uint32_t *tri, float hp[3], float hn[3]);
/* The origin offset along the normal, in the scale of the scene. */
double rad__fg_eps(const rad_scene *sc);

/* ------------------------------------------------------------ CRC (rad/radb.c) */
uint32_t rad__crc32(uint32_t crc, const void *data, size_t size);

#endif /* RAD_INTERNAL_H */
