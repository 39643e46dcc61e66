/* rad.h - real-time radiosity with a precomputed multi-bounce transfer matrix.
 *
 * Portable C99 core. This header includes only <stddef.h> and <stdint.h>.
 *
 * Data flow:  rad_scene (triangles + materials)
 *          -> rad_bake   (voxel patches, form factors F, transfer matrix S)
 *          -> rad_matrix (a read-only view of S or F handed to a backend)
 *          -> rad_device (a backend: y = S x per frame)
 *
 * Conventions (see docs/design.md):
 *  - Emission is emitted RADIANCE (W sr^-1 m^-2 in scene units); a point light's
 *    intensity is radiant intensity (W/sr), falling off as 1/r^2.
 *  - Per-patch light vectors are IRRADIANCE (incident flux per area), RGB,
 *    stored interleaved: v[3*i + c].
 *  - direct   = incident(1): irradiance from lights and emitters, unoccluded paths only.
 *  - indirect = S * direct with S = sum_{i=1..k} (F diag(rho))^i. S does NOT include
 *    the direct term (no identity). k = RAD_BOUNCES_INFINITE gives (I - F diag(rho))^-1 - I.
 *  - F[i][j] is the form factor from patch i to patch j (row i gathers), rows sum to <= 1,
 *    A_i F_ij = A_j F_ji.
 *
 * Errors: every fallible call returns rad_result (0 = ok, < 0 = error).
 * The library never prints, exits or asserts on caller input.
 *
 * Thread safety: rad_scene and rad_bake are immutable after creation and may be
 * read from any number of threads at once. A rad_device is used by one thread at a
 * time; independent devices may run concurrently.
 */
#ifndef RAD_H
#define RAD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RAD_VERSION_MAJOR 0
#define RAD_VERSION_MINOR 1
#define RAD_VERSION_PATCH 0
/* MAJOR * 10000 + MINOR * 100 + PATCH, as rad_version_number() returns it. */
#define RAD_VERSION_NUMBER (RAD_VERSION_MAJOR * 10000 + RAD_VERSION_MINOR * 100 + RAD_VERSION_PATCH)

/* The version of the library linked in (which may differ from the header compiled against):
 * "MAJOR.MINOR.PATCH" (a static string), and the same as RAD_VERSION_NUMBER computes it. */
const char *rad_version(void);
uint32_t rad_version_number(void);

/* ---------------------------------------------------------------- results */
typedef int32_t rad_result;
enum {
    RAD_OK = 0,
    RAD_ERROR_INVALID_ARGUMENT = -1, /* NULL pointer, bad enum, out-of-range parameter */
    RAD_ERROR_OUT_OF_MEMORY = -2,
    RAD_ERROR_NONFINITE = -3,        /* NaN or Inf in positions, materials, lights or a light vector */
    RAD_ERROR_EMPTY_SCENE = -4,      /* no usable (non-degenerate) triangle */
    RAD_ERROR_BAD_MATERIAL = -5,     /* albedo outside [0,1) or negative emission */
    RAD_ERROR_BAD_INDEX = -6,        /* vertex or material index out of range */
    RAD_ERROR_NOT_CONVERGENT = -7,   /* spectral radius of F diag(rho) >= 1 */
    RAD_ERROR_IO = -8,               /* open/read/write/rename failed */
    RAD_ERROR_FORMAT = -9,           /* not a .radb file, or a corrupted field */
    RAD_ERROR_TRUNCATED = -10,       /* file or buffer shorter than its header says */
    RAD_ERROR_VERSION = -11,         /* file from a newer, unsupported version */
    RAD_ERROR_CRC = -12,             /* section checksum mismatch */
    RAD_ERROR_UNAVAILABLE = -13,     /* backend or feature not compiled in / no driver */
    RAD_ERROR_CANCELLED = -14,       /* progress callback asked to stop */
    RAD_ERROR_LIMIT = -15,           /* a size or memory limit would be exceeded */
    RAD_ERROR_BACKEND = -16,         /* the backend's driver reported a failure */
    RAD_ERROR_BAD_LIGHT = -17,       /* light: bad type, NaN, negative intensity, zero direction, size, range */
    RAD_ERROR_SIZE_MISMATCH = -18,   /* matrix/vector sizes do not agree */
    RAD_ERROR_NO_MATRIX = -19,       /* the requested matrix was not kept in this bake */
    RAD_ERROR_NOT_UPLOADED = -20,    /* a device call that needs a matrix before any was uploaded */
    RAD_ERROR_NOT_FOUND = -21        /* no material (or emitter) of that name */
};
/* A static, human-readable string for a result code (never NULL). */
const char *rad_result_string(rad_result result);

/* ------------------------------------------------------------ hooks */
/* Allocator: both NULL means malloc/free. alloc must return memory aligned for any type. */
typedef struct rad_allocator {
    void *(*alloc)(size_t size, void *user);
    void (*free)(void *ptr, void *user);
    void *user;
} rad_allocator;

enum { RAD_LOG_ERROR = 0, RAD_LOG_WARN = 1, RAD_LOG_INFO = 2, RAD_LOG_DEBUG = 3 };
typedef void (*rad_log_fn)(int level, const char *message, void *user);

/* Parallel loop hook. The library calls fn(ctx, begin, end) over [0, count) split
 * into chunks; the caller's job system may run chunks on any threads. NULL = serial. */
typedef void (*rad_task_fn)(void *ctx, size_t begin, size_t end);
typedef void (*rad_parallel_for_fn)(rad_task_fn fn, void *ctx, size_t count, void *user);

typedef struct rad_hooks {
    rad_allocator allocator;
    rad_log_fn log;              /* optional */
    void *log_user;
    rad_parallel_for_fn parallel_for; /* optional */
    void *parallel_user;
} rad_hooks;

/* Progress: stage is a static string ("voxelize", "form_factors", "transfer", ...),
 * fraction in [0,1]. Return non-zero to cancel (the call then returns RAD_ERROR_CANCELLED). */
typedef int (*rad_progress_fn)(const char *stage, double fraction, void *user);

/* ------------------------------------------------------------ scene */
typedef struct rad_material {
    float albedo[3];   /* diffuse reflectance, each in [0,1) */
    float emission[3]; /* emitted radiance, >= 0 */
} rad_material;

typedef struct rad_scene_desc {
    const float *positions;              /* 3 floats per vertex */
    size_t vertex_count;
    const uint32_t *indices;             /* 3 per triangle */
    size_t triangle_count;
    const uint32_t *triangle_materials;  /* one per triangle; NULL = all material 0 */
    const rad_material *materials;
    size_t material_count;
    rad_hooks hooks;
    /* optional: material_count names (copied; a NULL entry or NULL array = unnamed), each at
     * most RAD_NAME_MAX bytes before its NUL; saved in the .radb, found by rad_scene_find_material */
    const char *const *material_names;
    /* Coincident coplanar triangles (a material laid over another, a surface modelled twice):
     * a triangle whose corners, edge midpoints and centroid all lie within duplicate_distance
     * of same-facing triangles that win over it is dropped and counted (rad_scene_info).
     * Winning: higher material_priority, then emitting over not, then larger area, then earlier
     * in the input (material_priority is read during the call only). A smaller
     * triangle that wins over a larger one it lies on leaves both. Opposite-facing twins (the
     * two sides of a thin sheet) are kept. 0 = 1e-4 of the bounds' diagonal; < 0 = keep all. */
    float duplicate_distance;
    const int32_t *material_priority;    /* optional: material_count values; NULL = all equal */
    /* optional lightmap UVs, as rad_lightmap_desc takes them (uv_indices == NULL = none):
     * corner k of triangle t is at uvs[2 uv_indices[3t + k]] (u, v; v = 0 is texel row 0). An
     * index >= uv_count: RAD_ERROR_BAD_INDEX; a NaN or Inf among the uv_count UVs:
     * RAD_ERROR_NONFINITE; uvs without uv_indices (or the reverse, or uv_count 0):
     * RAD_ERROR_INVALID_ARGUMENT.
     * Values outside [0,1] are kept (the lightmap refuses them). The scene keeps 6 floats per
     * kept triangle, saves them in the .radb, and rad_lightmap_create uses them by default. */
    const float *uvs;                    /* 2 floats per UV */
    size_t uv_count;
    const uint32_t *uv_indices;          /* 3 per triangle (triangle_count) */
} rad_scene_desc;

#define RAD_NAME_MAX 255

typedef struct rad_scene rad_scene;

typedef struct rad_scene_info {
    size_t triangle_count;        /* usable triangles kept */
    size_t degenerate_triangles;  /* zero-area triangles skipped */
    size_t duplicate_triangles;   /* coincident coplanar triangles dropped (rad_scene_desc) */
    double duplicate_area;        /* their area */
    size_t emissive_triangles;
    size_t material_count;
    float bounds_min[3], bounds_max[3];
    double total_area;
    int has_uvs;                  /* 1: the scene holds lightmap UVs (rad_scene_desc.uvs) */
} rad_scene_info;

/* Copies the input. Zero-area and duplicate triangles are skipped and counted. */
rad_result rad_scene_create(const rad_scene_desc *desc, rad_scene **out_scene);
void rad_scene_destroy(rad_scene *scene);
rad_result rad_scene_get_info(const rad_scene *scene, rad_scene_info *info);

/* Ray queries against the scene's triangles (exact, with an internal BVH). */
typedef struct rad_hit {
    float t;            /* distance along dir (dir need not be unit: t in dir units) */
    uint32_t triangle;  /* index among the kept triangles; UINT32_MAX = miss */
    float u, v;         /* barycentrics of vertex 1 and 2 */
} rad_hit;
/* count rays: origins/dirs 3 floats each; tmax may be NULL (infinite). */
rad_result rad_scene_intersect(const rad_scene *scene, size_t count, const float *origins,
                               const float *dirs, const float *tmax, rad_hit *hits);
/* Material index's values and name ("" when unnamed; valid while the scene lives). Either
 * output may be NULL. */
rad_result rad_scene_get_material(const rad_scene *scene, uint32_t material, rad_material *values,
                                  const char **name);
/* The material index of a kept triangle. */
rad_result rad_scene_get_triangle_material(const rad_scene *scene, uint32_t triangle, uint32_t *material);
/* The first material called name: RAD_OK, or RAD_ERROR_NOT_FOUND. */
rad_result rad_scene_find_material(const rad_scene *scene, const char *name, uint32_t *material);
/* The caller's index (as given to rad_scene_create) of a kept triangle: kept triangles skip the
 * degenerate and duplicate ones. A scene loaded from a .radb holds only kept triangles, so
 * there the mapping is the identity. */
rad_result rad_scene_get_triangle_source(const rad_scene *scene, uint32_t triangle, uint32_t *source);
/* Per kept triangle: vertices (9 floats), geometric unit normal and material. */
rad_result rad_scene_get_triangle(const rad_scene *scene, uint32_t triangle, float verts[9],
                                  float normal[3], rad_material *material);
/* A kept triangle's lightmap UVs (u, v of its 3 corners, as given to rad_scene_create):
 * RAD_ERROR_NOT_FOUND when the scene has none (info.has_uvs 0). */
rad_result rad_scene_get_triangle_uvs(const rad_scene *scene, uint32_t triangle, float uvs[6]);

/* ------------------------------------------------------------ visibility */
/* A visibility oracle for segments. For i in [0,count): blocked[i] = 1 when the open
 * segment from[i] -> to[i] (3 floats each) hits geometry, else 0. Must be thread-safe. */
typedef struct rad_visibility_callback {
    void (*occluded)(void *user, size_t count, const float *from, const float *to,
                     uint8_t *blocked);
    void *user;
} rad_visibility_callback;

enum {
    RAD_VISIBILITY_DEFAULT = 0, /* = RAD_VISIBILITY_BVH */
    RAD_VISIBILITY_VOXEL = 1,   /* 3D-DDA through the patch occupancy grid (approximate) */
    RAD_VISIBILITY_BVH = 2,     /* exact triangles, internal BVH */
    RAD_VISIBILITY_NONE = 3,    /* everything visible (only for convex scenes and tests) */
    RAD_VISIBILITY_CUSTOM = 4   /* the caller's callback (e.g. ext/embree) */
};

/* ------------------------------------------------------------ view factors */
/* Area-weighted form factor between two sets of the scene's triangles (with occlusion by
 * the whole scene): F = (1/A_from) integral over 'from' of the point-to-'to' form factor.
 * Each point-to-triangle term is Lambert's exact contour integral; occlusion is the visible
 * fraction of rays to the 'to' set, finely subdivided. Masks are indexed by the triangle
 * indices given to rad_scene_create (degenerate ones included). */
typedef struct rad_view_factor_desc {
    const uint8_t *from_mask;
    const uint8_t *to_mask;
    uint32_t samples;      /* sample points on 'from'; 0 = 4096 */
    uint32_t to_pieces;    /* sub-triangles on 'to' for visibility; 0 = 1024 */
    int visibility;        /* RAD_VISIBILITY_DEFAULT/BVH, NONE or CUSTOM */
    rad_visibility_callback custom_visibility;
} rad_view_factor_desc;
rad_result rad_scene_view_factor(const rad_scene *scene, const rad_view_factor_desc *desc,
                                 double *F);

/* ------------------------------------------------------------ compression (paper 2.2) */
/* Storage of S: float RGB, or the paper's pipeline: large entries split out as exact sparse
 * outliers, the rest log-scaled to 8 bits per channel, rows and columns permuted together,
 * and coded as a BC1 (DXT1) texture that GPUs decode in hardware. */
enum { RAD_FORMAT_FLOAT = 0, RAD_FORMAT_BC1 = 1 };
enum {
    RAD_REORDER_DEFAULT = 0, /* = CHAIN (which runs SKETCH above a size) */
    RAD_REORDER_NONE = 1,    /* patch generation order (voxel key) */
    RAD_REORDER_CURVE = 2,   /* normal class, then Hilbert curve on position: milliseconds */
    RAD_REORDER_CHAIN = 3,   /* nearest-neighbour chain on [row | column] + 2-opt: best */
    RAD_REORDER_SKETCH = 4   /* the chain on row sketches: large n */
};
/* BC1 encoder effort: its levels 0, 1, 2 (rad/bc1.h; a .radb file stores the level). */
enum {
    RAD_QUALITY_DEFAULT = 0, /* = NORMAL */
    RAD_QUALITY_FAST = 1,    /* level 0: principal-axis fit + least squares (~35 ms per Mtexel) */
    RAD_QUALITY_NORMAL = 2,  /* level 1: + optimal 5:6:5 rounding (~1.5x FAST) */
    RAD_QUALITY_BEST = 3     /* level 2: + cluster fit (~20x NORMAL for ~4% less error) */
};
enum {
    RAD_OUTLIERS_DEFAULT = 0,   /* fraction of entries 0.5% */
    RAD_OUTLIERS_ABSOLUTE = 1,  /* value: entries whose largest channel exceeds it */
    RAD_OUTLIERS_ENTRIES = 2,   /* value: fraction of entries (largest first) kept exact */
    RAD_OUTLIERS_ENERGY = 3,    /* value: fraction of the matrix sum kept exact */
    RAD_OUTLIERS_NONE = 4
};
typedef struct rad_compress_desc {
    uint32_t format;        /* RAD_FORMAT_FLOAT (default) or RAD_FORMAT_BC1 */
    float shift;            /* log range in e-folds below the largest dense entry; 0 = 8 */
    uint32_t outlier_mode;  /* RAD_OUTLIERS_* */
    float outlier_value;
    uint32_t reorder;       /* RAD_REORDER_*; 0 = DEFAULT */
    uint32_t quality;       /* RAD_QUALITY_*; 0 = DEFAULT */
    int keep_float;         /* also keep the float S (for comparisons) */
    uint32_t tile_size;     /* block-sparse BC1: tile edge in texels, a multiple of 4; 0 = 64.
                               Tiles whose every texel is 0 after log scaling are not stored. */
    int dense;              /* 1: always store every block (no tile index) */
    /* BC1: the relit error against the float S the bake aims for, measured with probe lights
     * (6 shadowed point lights 3 voxels in front of spread patches, plus the scene's
     * emitters): shifts 8, 6, 11 at the given outlier share, then the best of them with 1, 2,
     * 4, 8, 16 % of entries kept exact, until one meets it; if none does, the best measured. A
     * shift given stands, as does an outlier rule other than RAD_OUTLIERS_ENTRIES. 0 = 0.01
     * when shift and outlier rule are left at their defaults, else off (explicit settings
     * stand); < 0 = off. Costs one compression and 7 reference multiplies per setting tried,
     * at most 8 (docs/compression.md). */
    float target_error;
} rad_compress_desc;

/* One exact entry of S kept out of the dense part (original, unpermuted indices). */
typedef struct rad_outlier {
    uint32_t row, col;
    float rgb[3];
} rad_outlier;

/* ------------------------------------------------------------ camera */
/* A pinhole camera: the optional view saved with a bake (rad_bake_desc.camera), the renders of
 * the tools (tools/lib/render.h) and the GL frame API (backends/gl/rad_gl.h). */
typedef struct rad_camera {
    float eye[3], target[3];
    float up[3];   /* need not be unit, nor orthogonal to target - eye; not parallel to it.
                      All zero in a bake desc means +y */
    float fov_deg; /* vertical field of view in degrees, in (0, 180); 0 in a bake desc: none */
} rad_camera;

/* ------------------------------------------------------------ bake */
#define RAD_BOUNCES_INFINITE 0xFFFFFFFFu

typedef struct rad_bake_desc {
    const rad_scene *scene;
    float voxel_size;          /* > 0: cell size in scene units; 0: chosen from target_patches */
    uint32_t target_patches;   /* used when voxel_size == 0; 0 = 1024 */
    uint32_t bounces;          /* k >= 1, or RAD_BOUNCES_INFINITE; 0 = infinite */
    int visibility;            /* RAD_VISIBILITY_* */
    rad_visibility_callback custom_visibility; /* used with RAD_VISIBILITY_CUSTOM */
    uint32_t samples_per_patch;/* form-factor sample points per patch; 0 = 16 */
    int keep_form_factors;     /* keep F (needed for the naive k-bounce variant) */
    int no_cull;               /* 1: keep hidden surface (default 0: surface no ray from the open
                                  scene reaches gets no patch; see rad_bake_info.culled_*) */
    int no_balance;            /* 1: keep the form-factor rows as traced (default 0: rows that
                                  lose light to clutter inside voxels are raised towards the
                                  measured hemisphere closure, reciprocity kept; see
                                  rad_bake_info.closure_mean; needs visibility, not NONE) */
    uint64_t max_memory;       /* refuse when the estimate exceeds this many bytes; 0 = no limit */
    rad_camera camera;         /* optional view saved with the bake (fov_deg 0: none; up 0: +y) */
    rad_compress_desc compress;/* storage of S (default float RGB) */
    rad_progress_fn progress;
    void *progress_user;
    rad_hooks hooks;
} rad_bake_desc;

typedef struct rad_bake rad_bake;

typedef struct rad_bake_info {
    uint32_t patch_count;
    float voxel_size;
    uint32_t grid[3];
    float grid_origin[3];
    uint32_t bounces;            /* RAD_BOUNCES_INFINITE for the exact sum */
    uint32_t samples_total;      /* form-factor sample points over all patches */
    uint64_t bytes_s;            /* bytes of float RGB S */
    uint64_t bytes_f;            /* bytes of float F, 0 when not kept */
    double max_row_sum;          /* max_i sum_j F_ij */
    double spectral_radius;      /* estimate of rho(F diag(rho)), max over channels */
    uint64_t rays_traced;        /* visibility segments tested during the bake */
    rad_camera camera;           /* the bake's view (up +y when the desc gave none) */
    int has_camera;
    /* compression */
    uint32_t format;             /* RAD_FORMAT_* of S */
    uint64_t bytes_matrix;       /* bytes of S as stored: blocks + outliers + permutation */
    uint64_t outlier_count;
    float shift;
    float log_ref[3];            /* largest dense entry per channel */
    uint32_t reorder, quality;   /* RAD_REORDER_* and RAD_QUALITY_* used (never DEFAULT; 0 for float) */
    double log_rmse;             /* BC1 error in 8-bit log levels (dense texels) */
    double s_rel_rmse;           /* ||S_decoded - S||_F / ||S||_F */
    /* the BC1 setting chosen to a target (rad_compress_desc.target_error; all 0 when off;
     * kept in the .radb) */
    double target_error;         /* the target aimed at */
    double target_probe_error;   /* relit error of the setting kept, with the probe lights */
    uint32_t target_candidates;  /* settings compressed and measured */
    /* hidden-surface culling (0 when no_cull, and in a bake loaded from a file) */
    uint32_t culled_patches;     /* patches that would exist without culling but hold only hidden surface */
    uint32_t culled_partial;     /* patches that kept part of their surface */
    double culled_area;          /* hidden area removed, scene units^2 */
    /* block-sparse BC1 (all 0 when the blocks are stored dense) */
    uint32_t tile_size;          /* tile edge in texels */
    uint32_t tiles_stored;       /* non-empty tiles kept */
    uint32_t tiles_total;        /* T^2, T = ceil(n4 / tile_size) */
    /* form-factor row balancing (0 when no_balance, without visibility, and in a loaded bake) */
    double closure_mean;         /* area-weighted fraction of cosine rays that hit the scene */
    double row_sum_traced;       /* area-weighted mean row sum of F as traced */
    double row_sum_mean;         /* ... of F as used (after balancing and the cap at 1) */
    uint32_t rows_raised;        /* rows whose sum was raised */
    uint32_t balance_sweeps;     /* symmetric scaling sweeps used */
    /* .radb format version: of the file a loaded bake came from, else RAD_FILE_VERSION (what
     * rad_bake_save writes) */
    uint32_t file_version;
} rad_bake_info;

/* The whole preprocess: voxelize, form factors, transfer matrix. */
rad_result rad_bake_create(const rad_bake_desc *desc, rad_bake **out_bake);
void rad_bake_destroy(rad_bake *bake);
rad_result rad_bake_get_info(const rad_bake *bake, rad_bake_info *info);
/* The scene baked (owned by the bake; valid until rad_bake_destroy). */
const rad_scene *rad_bake_scene(const rad_bake *bake);

typedef struct rad_patch {
    float position[3]; /* area-weighted centroid of the surface inside the voxel */
    float normal[3];   /* area-weighted unit normal */
    float area;
    float albedo[3];   /* area-weighted */
    float emission[3]; /* area-weighted radiance */
    uint32_t voxel[3];
    uint32_t axis;     /* 0..5 = +x, -x, +y, -y, +z, -z */
} rad_patch;
/* Size query: patches == NULL returns the count in *count. */
rad_result rad_bake_get_patches(const rad_bake *bake, rad_patch *patches, size_t capacity,
                                size_t *count);

/* ------------------------------------------------------------ matrix view */
enum {
    RAD_MATRIX_RGB_F32 = 1,           /* S, three row-major planes n*n */
    RAD_MATRIX_FORM_FACTORS_F32 = 2,  /* F (one plane) + rho: naive k-bounce per multiply */
    RAD_MATRIX_BC1 = 3                /* compressed S (reserved for the compression module) */
};

typedef struct rad_matrix {
    uint32_t kind;
    uint32_t n;
    /* RAD_MATRIX_RGB_F32 */
    const float *rgb[3];
    /* RAD_MATRIX_FORM_FACTORS_F32: y = sum_{i=1..bounces} (F diag(rho))^i x */
    const float *f;
    const float *rho;        /* 3 per patch, interleaved */
    uint32_t bounces;
    /* RAD_MATRIX_BC1: y = R P^T D(blocks) P x + outliers x, with D the decoded dense part,
 * R = diag(row_scale):
     * texel (row a, col b) of the padded n4 x n4 texture codes S[perm[a]][perm[b]];
     * an 8-bit decoded value d maps to rad_log_decode(d, ...) per channel. */
    const void *blocks;          /* (n4/4)^2 BC1 blocks of 8 bytes, block rows top to bottom */
    size_t block_bytes;
    uint32_t n4;                 /* n rounded up to a multiple of 4 */
    const uint32_t *perm;        /* perm[a] = original patch of permuted index a */
    float shift;
    float log_ref[3];
    uint32_t zero_level;         /* smallest level used by non-zero entries */
    const float *row_scale;      /* 3n, original order: dense row i, channel c is scaled by
                                    row_scale[3i+c] (restores each row's sum; NULL = 1) */
    const rad_outlier *outliers;
    size_t outlier_count;
    /* Block-sparse BC1 (tile_row_start == NULL: dense, the layout above). The n4 x n4 texture
     * is cut into T x T tiles of tile_size texels (T = ceil(n4 / tile_size); edge tiles are
     * padded with zero blocks to the full size). Only tiles with a non-zero texel are stored:
     * those of tile row t are k = tile_row_start[t] .. tile_row_start[t + 1] - 1, at tile column
     * tile_col[k] (ascending within a row), their (tile_size/4)^2 blocks at
     * blocks + k (tile_size/4)^2 8 bytes, block rows top to bottom within the tile.
     * Missing tiles decode to 0. block_bytes = tile_count (tile_size/4)^2 8. */
    uint32_t tile_size;
    uint32_t tile_count;
    const uint32_t *tile_row_start; /* T + 1 entries */
    const uint32_t *tile_col;       /* tile_count entries */
} rad_matrix;

/* The log scaling of the compressed matrix (documented in docs/compression.md):
 *   q(m) = 0 for m = 0, else clamp(z + (255 - z) (ln(m / ref) + shift) / shift, z, 255)
 *   m(d) = ref exp(((d - z) / (255 - z) - 1) shift) for d >= z; a linear ramp to 0 below z. */
float rad_log_encode(float m, float ref, float shift, uint32_t zero_level);
float rad_log_decode(float d, float ref, float shift, uint32_t zero_level);

/* A view into the bake's own storage (valid until rad_bake_destroy). RAD_ERROR_NO_MATRIX when
 * the bake does not hold that matrix, RAD_ERROR_INVALID_ARGUMENT for an unknown kind. */
rad_result rad_bake_get_matrix(const rad_bake *bake, uint32_t kind, rad_matrix *matrix);

/* Reference multiply on the CPU in double accumulation (for tests and error measures). */
rad_result rad_matrix_multiply_reference(const rad_matrix *matrix, const float *x, double *y);

/* Exact infinite-bounce indirect light in double precision: solves
 * (I - F diag(rho)) (d + y) = d for y, given direct d. Needs keep_form_factors. */
rad_result rad_bake_solve_exact(const rad_bake *bake, const float *direct, double *indirect);

/* A new bake with S stored as desc says (from a bake that holds float S): the same patches,
 * form factors and metadata. Lets one bake be compressed many ways. */
rad_result rad_bake_compress(const rad_bake *bake, const rad_compress_desc *desc,
                             rad_bake **out_bake);

/* The compressed matrix as an 8-bit RGB image (n4 x n4 texels, rows top to bottom, in the
 * stored permuted order). decoded = 0: the log-scaled matrix before BC1 (needs the float S,
 * i.e. compress.keep_float); 1: the BC1 blocks as decoded (spec-exact, rounded).
 * Size query: rgb == NULL returns the side n4 in *side. */
rad_result rad_bake_log_image(const rad_bake *bake, int decoded, uint8_t *rgb, size_t capacity,
                              uint32_t *side);

/* ------------------------------------------------------------ lights, direct light */
/* Light types. Point and spot lights are points with a radiant intensity; a sun is a direction
 * with an irradiance (parallel rays from outside the scene); rect and disk lights are one-sided
 * area lights with a radiance, and cast soft shadows. None of them is geometry: they light
 * surfaces but never block or reflect light themselves. */
enum { RAD_LIGHT_POINT = 1, RAD_LIGHT_SPOT = 2, RAD_LIGHT_SUN = 3, RAD_LIGHT_RECT = 4, RAD_LIGHT_DISK = 5 };
typedef struct rad_light {
    uint32_t type;
    float position[3];    /* point, spot: the light; rect, disk: the centre */
    float direction[3];   /* need not be unit. spot: the axis; sun: the way its light travels
                             (from the sun into the scene); rect, disk: the normal of the side
                             that emits */
    float intensity[3];   /* RGB, >= 0. point, spot: radiant intensity W/sr; sun: irradiance
                             W/m^2 on a surface facing it; rect, disk: radiance W/(m^2 sr) */
    float inner_angle_deg;/* spot: full intensity inside (half-angle) */
    float outer_angle_deg;/* spot: zero outside (half-angle); smooth in between */
    float range;          /* > 0: no light at or beyond this distance from the light (from the
                             centre for rect and disk), smoothly: times (1 - (d/range)^4)^2
                             (clamped at 0); 0: unlimited. Not for a sun (must be 0). */
    float size[2];        /* rect: width (along tangent) and height; disk: size[0] = radius */
    float tangent[3];     /* rect: the width axis, made orthogonal to direction; zero: any */
    uint32_t samples;     /* rect, disk: stratified shadow rays per point; 0 = 16 */
} rad_light;

typedef struct rad_direct_desc {
    const rad_light *lights;
    size_t light_count;
    int skip_emitters;         /* non-zero: ignore the scene's emissive triangles */
    uint32_t emitter_samples;  /* stratified samples per emissive triangle; 0 = 16 */
    int visibility;            /* RAD_VISIBILITY_* for shadows (VOXEL means BVH here) */
    rad_visibility_callback custom_visibility;
    uint32_t patch_samples;    /* rad_bake_direct: sample points per patch it lights (a spread
                                  subset of the bake's, area-weighted); 0 = all. Fewer rays per
                                  frame for some error in penumbrae (docs/dynamic.md). */
    int shadows;               /* RAD_SHADOWS_RAYS (0) or RAD_SHADOWS_MAP, below */
    uint32_t shadow_map_size;  /* RAD_SHADOWS_MAP: texels per side of a map face; 0 = 256;
                                  above RAD_SHADOW_MAP_SIZE_MAX: RAD_ERROR_INVALID_ARGUMENT */
    uint32_t shadow_map_filter;/* RAD_SHADOWS_MAP: taps per side of the percentage-closer
                                  filter: 1 one texel, 0 or 2 bilinear 2x2, 3 tent 3x3; > 3:
                                  RAD_ERROR_INVALID_ARGUMENT */
} rad_direct_desc;

/* How point, spot and sun lights are shadowed (rad_direct_desc.shadows). RAYS: one shadow ray
 * per sample point and light through the visibility setting. MAP: per light and call, the
 * scene's kept triangles are rasterised (through hooks.parallel_for) into a depth cube map
 * around a point or spot light (6 faces of shadow_map_size^2 floats; a spot only the faces its
 * cone reaches) or one orthographic map over the scene's box along a sun, and each sample point
 * compares the depth of its own plane with the map at its texels (receiver-plane depth, a small
 * slope-scaled tolerance). The unshadowed light is the same as RAYS (same points, weights,
 * range, cone); shadows differ within a texel of shadow edges and of contacts (docs/dynamic.md
 * gives the error against rays per size and filter). Rect and disk lights and emissive
 * triangles keep their shadow rays under MAP (their shadows are soft: a map from one point
 * would drop the penumbra); the map shadows from the scene's own triangles, so with
 * RAD_VISIBILITY_CUSTOM it replaces the callback for point, spot and sun lights only.
 * RAD_VISIBILITY_NONE: no shadows, no map. Scratch per call: 4 size^2 bytes per face (one
 * light at a time) + 84 bytes per triangle. */
enum { RAD_SHADOWS_RAYS = 0, RAD_SHADOWS_MAP = 1 };
#define RAD_SHADOW_MAP_SIZE_MAX 4096u

/* Direct irradiance on every patch (3*n floats), averaged over the patch's sample points. */
rad_result rad_bake_direct(const rad_bake *bake, const rad_direct_desc *desc, float *direct);

/* Shadows kept between frames: rad_bake_direct_cached reuses, for every light that did not
 * move since the previous call with the same cache (the same rad_light at the same index but
 * for its intensity, which may change freely; the same visibility, shadow and emitter settings), its
 * shadows on the patches' sample points, and traces only the lights that moved (and the
 * emitters once). A light that did not move costs 3 n multiply-adds (n patches), no rays.
 * Memory: 4 n bytes per light, 12 n for the emitters. A cache is used by one call at a time. */
typedef struct rad_direct_cache rad_direct_cache;
rad_result rad_direct_cache_create(const rad_bake *bake, rad_direct_cache **out_cache);
void rad_direct_cache_destroy(rad_direct_cache *cache);
/* rad_bake_direct with the cache; the result equals rad_bake_direct's within float rounding. */
rad_result rad_bake_direct_cached(const rad_bake *bake, const rad_direct_desc *desc, rad_direct_cache *cache,
                                  float *direct);
/* Bytes the cache holds now. */
size_t rad_direct_cache_bytes(const rad_direct_cache *cache);

/* Direct irradiance at arbitrary surface points (position, unit normal), count*3 out.
 * Used per shading point in renders. seed decorrelates the stratification. */
rad_result rad_scene_direct_at(const rad_scene *scene, const rad_direct_desc *desc, size_t count,
                               const float *positions, const float *normals, uint32_t seed,
                               float *irradiance);

/* Transfer back to the original mesh: irradiance at any surface point, interpolated from
 * patches of matching orientation on the same side of the surface (no leaks through walls).
 * patch_values: 3*n, out: 3*count. Works per vertex or per shading point. */
rad_result rad_bake_gather(const rad_bake *bake, size_t count, const float *positions,
                           const float *normals, const float *patch_values, float *out);

/* ------------------------------------------------------------ patches <-> caller triangles */
/* Which caller triangles (indices as given to rad_scene_create) feed each patch, and which
 * patches each caller triangle's surface lands in, with the area of each (patch, triangle)
 * pair in scene units^2 (rad/patchmap.c). A fresh bake maps from the pieces it voxelized
 * (surface culled as hidden is in no patch); a bake loaded from a .radb clips its triangles
 * again on the same grid, culled as the bake was when that gives its patches back (same
 * patches, same areas), else without culling (surface the bake culled then counts in the patch
 * of its voxel and class when that patch exists); a loaded scene's triangles are its kept ones
 * (rad_scene_get_triangle_source). A loaded bake's map costs a voxelization with culling
 * (1.6 s Sibenik, 8 s Sponza, 13 s the conference room at ~2000 patches on a loaded 2-core
 * machine), plus one without for a bake made without culling. Degenerate and duplicate triangles feed no patch. Which
 * patches a receiver point gathers from is rad_bake_gather's rule (docs/design.md).
 * Memory: 8 bytes per pair twice, 4 per patch and per triangle. Immutable after creation;
 * thread safe to read. */
typedef struct rad_patch_map rad_patch_map;
typedef struct rad_patch_map_entry {
    uint32_t index;              /* a caller triangle (by patch) or a patch (by triangle) */
    float area;                  /* the triangle's area inside the patch */
} rad_patch_map_entry;
typedef struct rad_patch_map_info {
    uint32_t patch_count;
    uint32_t triangle_count;     /* caller triangles (kept, degenerate and duplicate) */
    size_t pair_count;           /* (patch, triangle) pairs */
    size_t bytes;
    int reclipped;               /* loaded bake, triangles clipped again: 1 culled (it gave the
                                    bake's patches back), 2 without culling; 0 fresh */
} rad_patch_map_info;
/* RAD_ERROR_INVALID_ARGUMENT, RAD_ERROR_OUT_OF_MEMORY, RAD_ERROR_FORMAT (a loaded bake whose
 * scene does not give its grid back). */
rad_result rad_patch_map_create(const rad_bake *bake, rad_patch_map **out_map);
void rad_patch_map_destroy(rad_patch_map *map);
rad_result rad_patch_map_get_info(const rad_patch_map *map, rad_patch_map_info *info);
/* The triangles of a patch (ascending caller index; valid while the map lives), or the
 * patches of a caller triangle (ascending; none for a degenerate or duplicate one).
 * RAD_ERROR_BAD_INDEX when out of range. */
rad_result rad_patch_map_patch(const rad_patch_map *map, uint32_t patch, const rad_patch_map_entry **triangles,
                               size_t *count);
rad_result rad_patch_map_triangle(const rad_patch_map *map, uint32_t triangle, const rad_patch_map_entry **patches,
                                  size_t *count);

/* ------------------------------------------------------------ emitters that change at run time */
/* Emissive surfaces whose radiance changes every frame at no ray-tracing cost. Each emitter
 * (one material) has its direct light on every patch precomputed once, for radiance 1, with
 * shadows; a frame then adds sum_e radiance_e * basis_e to the lights' direct light (taken
 * with skip_emitters set). A material that does not emit in the scene can be an emitter too
 * (a screen switched on). Memory: 4 n bytes per emitter (n patches); a frame costs 3 n
 * multiply-adds per emitter. Immutable after creation; thread safe to read. */
typedef struct rad_emitters rad_emitters;
typedef struct rad_emitters_desc {
    const rad_bake *bake;        /* must outlive the emitters */
    const uint32_t *materials;   /* the emitters' materials; NULL: every material that emits */
    size_t material_count;
    uint32_t emitter_samples;    /* shadow rays per emissive triangle, as rad_direct_desc; 0 = 16 */
    int visibility;              /* RAD_VISIBILITY_* as rad_direct_desc */
    rad_visibility_callback custom_visibility;
} rad_emitters_desc;
rad_result rad_emitters_create(const rad_emitters_desc *desc, rad_emitters **out_emitters);
void rad_emitters_destroy(rad_emitters *emitters);
size_t rad_emitters_count(const rad_emitters *emitters);
/* Emitter e's material index; UINT32_MAX when e is out of range. */
uint32_t rad_emitters_material(const rad_emitters *emitters, size_t e);
/* Bytes the bases hold. */
size_t rad_emitters_bytes(const rad_emitters *emitters);
/* The scene's own radiance of every emitter (its material's emission): 3 per emitter. */
rad_result rad_emitters_default_radiance(const rad_emitters *emitters, float *radiance, size_t radiance_count);
/* direct (3n) = (accumulate ? direct : 0) + sum_e radiance[3e + c] basis_e, radiance 3 per
 * emitter: finite (else RAD_ERROR_NONFINITE) and >= 0 (else RAD_ERROR_BAD_MATERIAL); on an
 * error direct is left alone. */
rad_result rad_emitters_apply(const rad_emitters *emitters, const float *radiance, size_t radiance_count, float *direct,
                              size_t direct_count, int accumulate);

/* ------------------------------------------------------------ albedo at run time */
/* Materials repainted after the bake, without re-baking: a low-rank (Woodbury) correction of
 * S over the k patches whose albedo changes (a patch made of several materials changes by
 * their area-weighted share). With rho' = rho + Delta on those patches P,
 *     S' d = S d + S[:,P] R (I - S[P,P] R)^-1 (d + S d)[P],   R = diag(Delta / rho)
 * exactly (a patch whose old albedo is 0 uses (I + S) F[:,P] Delta instead and needs the
 * bake's F). A frame runs the usual multiply S d on any backend, then apply: 2 n k + k^2
 * multiply-adds per channel on the host. Creation reads the k columns of the stored S (float,
 * or decoded BC1: then the correction carries BC1's error) and inverts three k x k matrices:
 * O(n k + k^3). Memory 12 n k + 24 k^2 bytes. Folding the change into S (re-baking) costs
 * O(n^3): worth it once the per-frame 6 n k exceeds what the frame can spare. Needs a bake
 * with patch materials (files from before them: RAD_ERROR_UNAVAILABLE). Immutable. */
typedef struct rad_albedo_change {
    uint32_t material;
    float albedo[3];             /* the new albedo, each in [0, 1) */
} rad_albedo_change;
typedef struct rad_albedo_desc {
    const rad_bake *bake;        /* must outlive the update */
    const rad_albedo_change *changes;
    size_t change_count;         /* each material at most once */
    uint32_t matrix_kind;        /* the S whose columns are read: 0 = the stored form (BC1 when
                                    compressed, else float), RAD_MATRIX_RGB_F32 or RAD_MATRIX_BC1 */
} rad_albedo_desc;
typedef struct rad_albedo rad_albedo;
rad_result rad_albedo_create(const rad_albedo_desc *desc, rad_albedo **out_albedo);
void rad_albedo_destroy(rad_albedo *albedo);
/* k, the patches whose albedo changed. */
size_t rad_albedo_patch_count(const rad_albedo *albedo);
size_t rad_albedo_bytes(const rad_albedo *albedo);
/* The patches' albedo after the change (3n). */
rad_result rad_albedo_get_patch_albedo(const rad_albedo *albedo, float *rho, size_t count);
/* indirect (3n, = S direct from any backend on entry) becomes S' direct. */
rad_result rad_albedo_apply(const rad_albedo *albedo, const float *direct, size_t direct_count, float *indirect,
                            size_t indirect_count);

/* ------------------------------------------------------------ final gather, probes */
/* Irradiance at any points and normals (on surfaces, or in free space: probes for dynamic
 * objects) from the light the scene's surfaces reflect: `rays` cosine-weighted rays per point
 * (stratified, rotated per point) find the first surface each hits, whose reflected radiance is
 * albedo/pi * gather(patch_values) there (the side the ray arrives on; emission is not
 * included: direct light from emitters and lights is rad_scene_direct_at's). With patch_values
 * = direct + indirect on the patches this is the point's indirect irradiance. Rays that leave
 * the scene carry nothing. A point inside a closed solid sees that solid's inside faces.
 * Deterministic for a seed whatever the thread count (hooks.parallel_for of the bake). */
typedef struct rad_final_gather_desc {
    uint32_t rays;               /* per point; 0 = 1024; at most 1048576 */
    uint32_t seed;
    const float *albedo;         /* optional: 3 per material (runtime albedo); NULL: the scene's */
} rad_final_gather_desc;
rad_result rad_bake_final_gather(const rad_bake *bake, const rad_final_gather_desc *desc, size_t count,
                                 const float *positions, const float *normals, const float *patch_values,
                                 size_t patch_values_count, float *irradiance);

/* ------------------------------------------------------------ lightmaps */
/* Irradiance at lightmap texels (rad/atlas.c, rad/lightmap.c). A rad_lightmap is the texel
 * layout of a scene's kept triangles: either an automatic atlas (charts of edge-connected,
 * near-coplanar triangles, each projected onto its plane in its smallest bounding rectangle and
 * packed into one W x H texture with a gutter of >= 2 texels between charts), the caller's
 * UVs, or the scene's own (rad_scene_desc.uvs; used by default when the desc has none). Every
 * texel a triangle touches (its square overlaps the triangle) gets a receiver: the point of
 * the triangle nearest the texel centre (the centre itself when it lies inside), moved
 * 1e-5 of the scene's extent off the surface along the triangle's normal (the front side).
 * rad_lightmap_evaluate fills the texels from the patches and dilates the result into the
 * gutter, so bilinear fetches (rad_lightmap_sample) show no seams at chart borders.
 * Memory: 16 bytes per texel (receiver position and triangle) + 40 per kept triangle (UVs,
 * chart, normal) + 20 per chart; creation needs 12 more per texel while it runs. Creation costs O(T log T) for the charts (T kept triangles), a few tens of packings
 * (O(C log C + C S), C charts, S skyline steps) for a requested size, and one conservative
 * rasterisation (O(texels touched)). Immutable after creation; thread safe to read. */
typedef struct rad_lightmap rad_lightmap;
typedef struct rad_output_transfer rad_output_transfer; /* (the output transfer, below) */
typedef struct rad_lightmap_desc {
    const rad_scene *scene;      /* its kept triangles get texels (copied: it need not outlive) */
    float texel_size;            /* > 0: texel side in scene units (automatic atlas; its width is
                                    chosen near square, its height what the packing uses) */
    uint32_t size;               /* texel_size == 0: a size x size atlas, with the smallest texel
                                    size (within 1 %) whose charts fit; 0 = 512 */
    float chart_cos;             /* a triangle joins a chart when its normal . the chart's first
                                    (largest) triangle's normal > chart_cos; 0 = 0.98 */
    float weld;                  /* corners closer than this are shared (meshes that do not share
                                    vertices across materials); 0 = 1e-5 of the scene's extent */
    uint32_t gutter;             /* texels between charts, even, >= 2; 0 = 2 */
    /* Caller UVs instead of an atlas (uv_indices != NULL): corner k of caller triangle t (the
     * index given to rad_scene_create) is at uvs[2 uv_indices[3t + k]] (u, v in [0,1] over the
     * atlas; v = 0 is texel row 0). A kept triangle whose caller index is >= uv_triangle_count,
     * or an index >= uv_count: RAD_ERROR_BAD_INDEX; a UV a kept triangle uses outside [0,1]
     * (1e-4 of slack; tiling texture coordinates): RAD_ERROR_INVALID_ARGUMENT. Charts are not
     * known then (info.charts 0). */
    const float *uvs;
    size_t uv_count;             /* uvs (2 floats each) */
    const uint32_t *uv_indices;  /* 3 per caller triangle */
    size_t uv_triangle_count;
    uint32_t width, height;      /* caller or scene UVs: the atlas size; 0 = size (default 512) */
    rad_hooks hooks;
    /* Without caller UVs, a scene that has UVs (rad_scene_desc.uvs, kept in the .radb) is laid
     * out by them, checked as caller UVs are; texel_size > 0 then is RAD_ERROR_INVALID_ARGUMENT
     * (the UVs fix the layout). force_atlas = 1: the automatic atlas all the same (with caller
     * UVs: RAD_ERROR_INVALID_ARGUMENT). */
    int force_atlas;
} rad_lightmap_desc;

enum {
    RAD_LIGHTMAP_UVS_ATLAS = 0,  /* the automatic atlas */
    RAD_LIGHTMAP_UVS_DESC = 1,   /* rad_lightmap_desc.uvs */
    RAD_LIGHTMAP_UVS_SCENE = 2   /* the scene's UVs */
};

typedef struct rad_lightmap_info {
    uint32_t width, height;      /* texels; row 0 is v = 0 */
    float texel_size;            /* scene units per texel (0 with caller or scene UVs) */
    uint32_t charts;             /* 0 with caller or scene UVs */
    uint32_t gutter;
    uint32_t triangle_count;     /* kept triangles of the scene */
    uint64_t texels_covered;     /* texels with a receiver */
    uint64_t bytes;              /* what the lightmap holds */
    uint32_t uv_source;          /* RAD_LIGHTMAP_UVS_*: where the layout came from */
} rad_lightmap_info;

/* A chart's rectangle in the atlas, in texels, its gutter share (gutter / 2 on every side)
 * included; rectangles never overlap. */
typedef struct rad_lightmap_chart {
    uint32_t x, y, width, height;
    uint32_t triangle_count;
} rad_lightmap_chart;

/* RAD_ERROR_INVALID_ARGUMENT (NULL, texel_size < 0 or NaN, chart_cos outside [-1, 1), odd or
 * oversized gutter, a caller or scene UV outside [0,1], texel_size > 0 with scene UVs,
 * force_atlas with caller UVs), RAD_ERROR_NONFINITE (a NaN or Inf UV), RAD_ERROR_BAD_INDEX
 * (caller UVs),
 * RAD_ERROR_LIMIT (the atlas would exceed 16384 x 16384 texels, or the charts cannot fit in
 * size x size at any texel size), RAD_ERROR_OUT_OF_MEMORY. */
rad_result rad_lightmap_create(const rad_lightmap_desc *desc, rad_lightmap **out_lightmap);
void rad_lightmap_destroy(rad_lightmap *lightmap);
rad_result rad_lightmap_get_info(const rad_lightmap *lightmap, rad_lightmap_info *info);
/* Per kept triangle (count = info.triangle_count): uvs 6 floats (u, v of its 3 corners, in
 * [0,1]; texel (x, y) covers [x, x+1]/W x [y, y+1]/H) and its chart (UINT32_MAX with caller or
 * scene UVs). Either output may be NULL. */
rad_result rad_lightmap_get_triangles(const rad_lightmap *lightmap, float *uvs, uint32_t *charts, size_t count);
/* Size query: charts == NULL returns the count in *count. */
rad_result rad_lightmap_get_charts(const rad_lightmap *lightmap, rad_lightmap_chart *charts, size_t capacity,
                                   size_t *count);
/* Per texel (count = width * height, row by row): the receiver's position and normal (3 floats
 * each; 0 where no triangle covers it) and its kept triangle (UINT32_MAX: not covered). Any
 * output may be NULL. */
rad_result rad_lightmap_get_texels(const rad_lightmap *lightmap, float *positions, float *normals,
                                   uint32_t *triangles, size_t count);

enum {
    RAD_LIGHTMAP_GATHER_INTERP = 0, /* rad_bake_gather at each texel (patch_values = indirect) */
    RAD_LIGHTMAP_GATHER_FINAL = 1   /* rad_bake_final_gather at each texel (patch_values = direct +
                                       indirect: the light the surfaces reflect) */
};
typedef struct rad_lightmap_eval_desc {
    const float *patch_values;   /* 3n on the bake's patches, as gather says */
    size_t patch_values_count;   /* 3n */
    uint32_t gather;             /* RAD_LIGHTMAP_GATHER_* */
    rad_final_gather_desc final_gather; /* with GATHER_FINAL (rays, seed, albedo) */
    const rad_direct_desc *direct; /* non-NULL: adds rad_scene_direct_at's direct light per texel */
    uint32_t seed;               /* direct light's stratification */
    uint32_t dilate;             /* dilation passes (each fills the empty texels next to filled
                                    ones with the mean of their filled 8-neighbours); 0 = gutter */
    /* optional: the covered texels' irradiance is transfer * patch_values instead of `gather`
     * (rad_output_transfer; patch_values as its gather says). Its receivers must be the covered
     * texels in row order, with the positions and normals rad_lightmap_get_texels gives (texels
     * whose triangle is not UINT32_MAX), else RAD_ERROR_SIZE_MISMATCH. Built with the final
     * gather's rays and seed it gives GATHER_FINAL's values within float rounding. */
    const rad_output_transfer *transfer;
} rad_lightmap_eval_desc;
/* Irradiance (W/m^2, RGB) at every covered texel into atlas (3 * width * height floats, row by
 * row), then dilated; texels neither covered nor reached by the dilation are 0. The bake's
 * scene must have the lightmap's triangles (else RAD_ERROR_SIZE_MISMATCH). Cost: one gather
 * per covered texel (GATHER_FINAL: rays of them), plus the direct light's shadow rays per texel
 * when asked, then 8 reads per texel per dilation pass. Scratch: 40 bytes per covered texel
 * (52 with direct light) + 1 per texel. */
rad_result rad_lightmap_evaluate(const rad_lightmap *lightmap, const rad_bake *bake, const rad_lightmap_eval_desc *desc,
                                 float *atlas, size_t atlas_count);
/* Bilinear fetch from an atlas (3 * width * height) at points of kept triangles: triangle i and
 * barycentrics (u, v) of its corners 1 and 2 (as rad_hit), 2 floats per point; out 3 per point.
 * Texel centres are at ((x + 0.5) / W, (y + 0.5) / H); outside the atlas the edge texels hold. */
rad_result rad_lightmap_sample(const rad_lightmap *lightmap, const float *atlas, size_t atlas_count, size_t count,
                               const uint32_t *triangles, const float *barycentrics, float *out);
/* Probe sets (rad/probes.c): irradiance for dynamic objects at points in free space, through a
 * precomputed output transfer. Each probe traces `rays` rays once at creation; each hit's
 * reflected radiance albedo/pi * gather(patch_values) is linear in the patch values, so the
 * probe's coefficients are one sparse product per frame: coeffs = T * patch_values, with T's
 * weights (the hit surfaces' albedo and the gather's interpolation weights folded in) per patch,
 * coefficient and channel. With patch_values = direct + indirect on the patches (the frame's
 * rad_bake_direct + S * direct) a probe holds the INDIRECT light at its point: the light the
 * scene's surfaces reflect. Direct light (lights, emitters) is not in the probes: an engine
 * lights its dynamic objects directly with its own lights (rad_scene_direct_at for this
 * library's lights). Emission seen by a probe's rays is left out for the same reason.
 *
 * Bases (coefficients per channel):
 *   RAD_PROBE_SH2 (default, 9): real spherical harmonics up to l = 2 of the incident radiance,
 *     L_lm = integral L(w) Y_lm(w) dw by `rays` stratified uniform directions over the sphere;
 *     irradiance at unit normal n (Ramamoorthi & Hanrahan 2001): E(n) = sum_lm A_l L_lm Y_lm(n),
 *     A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4.
 *   RAD_PROBE_SH1 (4): the same up to l = 1.
 *   RAD_PROBE_CUBE (6): an ambient cube, the irradiance facing +x, -x, +y, -y, +z, -z, each by
 *     rad_bake_final_gather's own cosine-weighted rays (the same rays: T v equals
 *     rad_bake_final_gather(v) at normals +x..-z within float rounding); E(n) = sum_a n_a^2
 *     E_{sign(n_a) a}.
 * The real SH, in the coefficient order k = 0..8: Y00 = 0.282095; Y1-1 = 0.488603 y,
 * Y10 = 0.488603 z, Y11 = 0.488603 x; Y2-2 = 1.092548 xy, Y2-1 = 1.092548 yz,
 * Y20 = 0.315392 (3z^2 - 1), Y21 = 1.092548 xz, Y22 = 0.546274 (x^2 - y^2).
 * Coefficient arrays: probe-major, then coefficient, then channel: c[(p K + k) 3 + ch].
 *
 * Placement: the caller's positions, or automatic (positions == NULL): the centres of a grid of
 * `spacing` over the scene bounds (0: the bounds' longest side / 8, made larger until at most
 * max_probes fit), each tested with 64 rays over the sphere; a point is kept when it lies in free
 * space inside the scene: at most 25 % of its rays hit a back face (a point inside a wall or solid
 * sees the back of the faces around it), at most 50 % leave the scene (outside it, or at an open
 * side), no surface within 1 % of the spacing, and some surface within 3 spacings (near the
 * geometry). rad_bake_probe_test applies the same test to any points. Caller positions that are
 * outside the scene bounds or fail the test are refused with RAD_ERROR_INVALID_ARGUMENT (the log
 * names the first); rad_bake_probe_test says which and why. */
enum {
    RAD_PROBE_SH2 = 0,
    RAD_PROBE_SH1 = 1,
    RAD_PROBE_CUBE = 2
};
enum {
    RAD_PROBE_FREE = 0,          /* in free space inside the scene: a probe can go there */
    RAD_PROBE_OUT_OF_BOUNDS = 1, /* outside the scene's bounding box (or not finite) */
    RAD_PROBE_INSIDE = 2,        /* inside a wall or solid: > 25 % of its rays hit back faces */
    RAD_PROBE_OUTSIDE = 3,       /* > 50 % of its rays leave the scene */
    RAD_PROBE_ON_SURFACE = 4,    /* a surface within 1 % of the spacing */
    RAD_PROBE_FAR = 5            /* no surface within 3 spacings (automatic placement only) */
};
typedef struct rad_probes_desc {
    const rad_bake *bake;        /* must outlive the probe set */
    const float *positions;      /* 3 per probe; NULL: automatic placement */
    size_t count;                /* probes given (with positions) */
    float spacing;               /* automatic grid spacing, scene units; 0 = longest side / 8 */
    uint32_t max_probes;         /* automatic placement: at most this many (0 = 4096) */
    uint32_t basis;              /* RAD_PROBE_SH2 (0), SH1 or CUBE */
    uint32_t rays;               /* per probe (CUBE: per direction); 0 = 4096; at most 1048576 */
    uint32_t seed;
    const float *albedo;         /* optional: 3 per material (runtime albedo); NULL: the scene's */
    const float *reference;      /* optional 3n patch values (a typical frame): the gather's edge
                                    extrapolation is clamped per channel as for these values (it is
                                    the one non-linear step); NULL: unclamped */
} rad_probes_desc;
typedef struct rad_probes rad_probes;
/* RAD_ERROR_INVALID_ARGUMENT (bad desc or a bad caller position), RAD_ERROR_NONFINITE,
 * RAD_ERROR_SIZE_MISMATCH (reference), RAD_ERROR_LIMIT (more than max_probes automatic probes
 * at the given spacing; with spacing 0 it grows instead), RAD_ERROR_EMPTY_SCENE (automatic
 * placement found no free point), RAD_ERROR_OUT_OF_MEMORY. Immutable; thread safe to read. */
rad_result rad_probes_create(const rad_probes_desc *desc, rad_probes **out_probes);
void rad_probes_destroy(rad_probes *probes);
size_t rad_probes_count(const rad_probes *probes);
uint32_t rad_probes_basis(const rad_probes *probes);
/* Coefficients per channel of the set's basis: 9, 4 or 6 (0 for an unknown basis). */
uint32_t rad_probe_basis_size(uint32_t basis);
/* The spacing used (automatic placement; 0 for caller positions). */
float rad_probes_spacing(const rad_probes *probes);
/* 3 per probe. */
rad_result rad_probes_get_positions(const rad_probes *probes, float *positions, size_t count);
/* Non-zero patches summed over the probes (each holds 3K float weights and one index). */
size_t rad_probes_nonzeros(const rad_probes *probes);
/* Bytes the set holds: 4 + 12 K per non-zero, plus the positions and row starts. */
size_t rad_probes_bytes(const rad_probes *probes);
/* The frame: coeffs (count * K * 3) = T * patch_values (3n), through the bake's parallel_for;
 * a frame costs 3 K multiply-adds per non-zero. */
rad_result rad_probes_update(const rad_probes *probes, const float *patch_values, size_t patch_values_count,
                             float *coeffs, size_t coeffs_count);
/* Irradiance (3) at unit-length-or-not normal n from one probe's K*3 coefficients of a basis. */
rad_result rad_probe_irradiance(uint32_t basis, const float *coeffs, const float normal[3], float irradiance[3]);
/* Irradiance at any points and normals (3 each, count) from the set's coefficients (as
 * rad_probes_update writes them): inverse-distance weights 1/(d^2 + (s/4)^2) over the 8 nearest
 * probes (s: the spacing, or the mean nearest-probe distance of caller sets) whose segment to the
 * point (lifted 1e-4 of the scene off its surface along the normal) is unblocked: a probe behind
 * a wall gets weight 0. When every one of the 8 is hidden, the nearest of them is used. */
rad_result rad_probes_interpolate(const rad_probes *probes, const float *coeffs, size_t coeffs_count, size_t count,
                                  const float *positions, const float *normals, float *irradiance);
/* The placement test for any points: status (count) per RAD_PROBE_FREE..FAR; spacing as the
 * desc's (0: the longest side / 8; RAD_PROBE_FAR only reported when far_test is non-zero). */
rad_result rad_bake_probe_test(const rad_bake *bake, size_t count, const float *positions, float spacing,
                               int far_test, uint8_t *status);

/* ------------------------------------------------------------ output transfer */
/* The final gather precomputed (rad/output_transfer.c): irradiance at fixed surface receivers
 * (mesh vertices, lightmap texels) as one sparse product per frame, irradiance = T patch_values.
 * Creation traces rad_bake_final_gather's rays once per receiver (the same rays for the same
 * seed and receiver index); each hit's reflected light albedo/pi * gather(patch_values) is
 * linear in the patch values, so a receiver's rays sum into one sparse row of RGB weights per
 * patch (duplicates merged, patches ascending; the hit surfaces' albedo folded in). With
 * patch_values = direct + indirect on the patches a receiver gets its INDIRECT irradiance, as
 * rad_bake_final_gather does: T v equals rad_bake_final_gather(v) within float rounding when
 * reference = v (the gather's edge clamp is its one non-linear step; with reference NULL it is
 * left out). The cheap alternative is rad_bake_gather of the indirect light (no visibility, no
 * memory). Memory: rad_output_transfer_info.bytes; a frame costs 3 multiply-adds per non-zero.
 * Prune: per row, weights whose largest channel is below prune * the row's largest are dropped
 * and the rest scaled per channel to keep the row's sum (a uniform light stays exact).
 * docs/output-transfer.md has the measured error, time and memory. */
enum {
    RAD_OUTPUT_GATHER_FINAL = 0, /* the final gather above (patch_values = direct + indirect) */
    RAD_OUTPUT_GATHER_INTERP = 1 /* no rays: the row is rad_bake_gather's own interpolation weights
                                    at the receiver (patch_values = indirect; T v = rad_bake_gather(v)
                                    within float rounding when reference = v): the cheap gather,
                                    precomputed (no visibility beyond the gather's own slab test) */
};
enum {
    RAD_OUTPUT_TRANSFER_F32 = 0, /* 4-byte patch index + 3 floats per non-zero (16 bytes) */
    RAD_OUTPUT_TRANSFER_I16 = 1  /* 4-byte index + 3 int16 per non-zero (10 bytes), scaled per
                                    receiver and channel by its largest |weight| / 32767 */
};
typedef struct rad_output_transfer_desc {
    const rad_bake *bake;        /* read during creation only */
    const float *positions;      /* 3 per receiver, on (or just in front of) a surface */
    const float *normals;        /* 3 per receiver, the side to gather; any non-zero length */
    size_t count;                /* receivers, >= 1 */
    uint32_t rays;               /* cosine-weighted rays per receiver; 0 = 256; at most 1048576 */
    uint32_t seed;
    const float *albedo;         /* optional: 3 per material (runtime albedo); NULL: the scene's */
    const float *reference;      /* optional 3n patch values (a typical frame): the gather's edge
                                    extrapolation is clamped per channel as for these; NULL: unclamped */
    float prune;                 /* relative epsilon in [0, 1); 0 = keep every weight */
    uint32_t format;             /* RAD_OUTPUT_TRANSFER_F32 (0) or _I16 */
    uint32_t gather;             /* RAD_OUTPUT_GATHER_FINAL (0) or _INTERP (rays unused) */
    rad_hooks hooks;             /* all zero: the bake's (allocator and parallel_for, also per frame) */
} rad_output_transfer_desc;
typedef struct rad_output_transfer_info {
    size_t receivers;
    uint32_t patches;            /* n: patch_values holds 3n */
    uint32_t rays, format, gather; /* rays 0 with RAD_OUTPUT_GATHER_INTERP */
    uint64_t nonzeros;           /* patch weights over all rows */
    uint64_t bytes;              /* what the transfer holds */
    double bytes_per_receiver;
    uint64_t pruned;             /* weights dropped by prune */
    double pruned_weight;        /* their share of the sum of |weights| before pruning */
} rad_output_transfer_info;
/* RAD_ERROR_INVALID_ARGUMENT (NULL, count 0, rays > 1048576, prune outside [0, 1) or NaN, bad
 * format or gather, a normal of zero length), RAD_ERROR_NONFINITE (positions, normals, albedo, reference),
 * RAD_ERROR_LIMIT (count beyond SIZE_MAX / 64), RAD_ERROR_OUT_OF_MEMORY. Immutable; thread safe to read. */
rad_result rad_output_transfer_create(const rad_output_transfer_desc *desc, rad_output_transfer **out_transfer);
void rad_output_transfer_destroy(rad_output_transfer *transfer);
rad_result rad_output_transfer_get_info(const rad_output_transfer *transfer, rad_output_transfer_info *info);
/* irradiance (3 per receiver) = T patch_values (3n), through the hooks' parallel_for (on the
 * CPU, in the core: no backend has a sparse kernel). RAD_ERROR_SIZE_MISMATCH, RAD_ERROR_NONFINITE. */
rad_result rad_output_transfer_evaluate(const rad_output_transfer *transfer, const float *patch_values,
                                        size_t patch_values_count, float *irradiance, size_t irradiance_count);
/* One receiver's row: patch indices (ascending) and RGB weights (3 each, decoded for I16). Size
 * query: patches and weights NULL return the count in *count; else capacity must hold it. */
rad_result rad_output_transfer_get_row(const rad_output_transfer *transfer, size_t receiver, uint32_t *patches,
                                       float *weights, size_t capacity, size_t *count);
/* ------------------------------------------------------------ first bounce (rad/bounce.c) */
/* The first bounce from where the light lands. S * direct reflects each patch's AVERAGE direct
 * light: a receiver that sees only the shaded part of a half-sunlit patch gets the sunlit part's
 * light too (Sponza's floor under a sun). A bounce set traces `rays` cosine rays from each
 * patch's sample points once (the bake's F must be kept) and keeps, per receiver i and source
 * patch j the rays reach, where on j (at which of j's sample points) they land. A frame's
 * correction of the first bounce is one sparse product over the direct light at the samples:
 *   delta_i = sum_j F_ij rho_j (mean over the H_ij hits of E at the nearest sample - direct_j),
 * and then   indirect = S (direct + delta) + delta   (S = sum_k (F rho)^k: its first term
 * F rho direct becomes F rho direct + delta; with a finite-bounce S one bounce more). F keeps
 * the totals; sum_i A_i delta_i is not forced to 0 but is small. */
typedef struct rad_bounce rad_bounce;
typedef struct rad_bounce_desc {
    uint32_t rays;               /* per patch; 0 = 1024; at most 65536 */
    uint32_t seed;               /* 0 = 1 */
} rad_bounce_desc;
typedef struct rad_bounce_info {
    uint32_t patch_count, sample_count;
    uint64_t nonzeros;           /* sparse entries (4-byte index + 4-byte weight each) */
    uint64_t bytes;              /* what the set holds */
    uint64_t rays;               /* traced at creation */
} rad_bounce_info;
/* RAD_ERROR_NO_MATRIX when the bake kept no F, RAD_ERROR_INVALID_ARGUMENT, RAD_ERROR_OUT_OF_MEMORY.
 * The bake must outlive the set; immutable, thread safe to read. */
rad_result rad_bounce_create(const rad_bake *bake, const rad_bounce_desc *desc, rad_bounce **out);
void rad_bounce_destroy(rad_bounce *bounce);
rad_result rad_bounce_get_info(const rad_bounce *bounce, rad_bounce_info *info);
/* delta (3n) from the direct light at the bake's sample points (3 per sample, in the bake's
 * sample order) and its patch means direct (3n). */
rad_result rad_bounce_apply(const rad_bounce *bounce, const float *sample_direct, size_t sample_len, const float *direct,
                            size_t direct_len, float *delta, size_t delta_len);
/* rad_bake_direct (same samples and seed: the same direct, 3n) and delta (3n) in one call;
 * desc->patch_samples must be 0 (the correction needs every sample). */
rad_result rad_bounce_direct(const rad_bounce *bounce, const rad_direct_desc *desc, float *direct, size_t direct_len,
                             float *delta, size_t delta_len);

/* ------------------------------------------------------------ files (.radb) */
/* The .radb format version rad_bake_save writes; rad_bake_load reads every version from 1 up to
 * it and refuses newer files with RAD_ERROR_VERSION (docs/design.md, "The .radb file"). */
#define RAD_FILE_VERSION 1
/* Writes to a temporary file then renames: no partial file, the old file stays on failure. */
rad_result rad_bake_save(const rad_bake *bake, const char *path);
/* Size query: buffer == NULL returns the size in *size. */
rad_result rad_bake_save_memory(const rad_bake *bake, void *buffer, size_t capacity, size_t *size);
rad_result rad_bake_load(const char *path, const rad_hooks *hooks, rad_bake **out_bake);
rad_result rad_bake_load_memory(const void *data, size_t size, const rad_hooks *hooks,
                                rad_bake **out_bake);

/* ------------------------------------------------------------ devices (backends) */
/* The backends, one X(ID, name) entry each, in enum order: RAD_BACKEND_<ID> (1, 2, ...), the
 * name rad_backend_name returns, the folder backends/<name>/, the compile switch RAD_WITH_<ID>
 * and the table rad__backend_<name> it defines. Append only: the values are part of the ABI.
 * Everything else (names, the registry, AUTO, the CLI, the bench, the conformance suite) is
 * derived from this list; docs/backends.md says how to add a backend. */
#define RAD_BACKEND_LIST(X) \
    X(CPU, cpu) \
    X(GL, gl) \
    X(VK, vk) \
    X(CL, cl)

#define RAD__BACKEND_ENUM(id, name) RAD_BACKEND_##id,
enum {
    RAD_BACKEND_AUTO = 0,
    RAD_BACKEND_LIST(RAD__BACKEND_ENUM)
    RAD_BACKEND_COUNT /* one past the last backend: kinds are AUTO .. RAD_BACKEND_COUNT - 1 */
};
#undef RAD__BACKEND_ENUM
/* "cpu|gl|vk|cl|auto": every name rad_backend_from_name takes, for help texts. */
#define RAD__BACKEND_BAR(id, name) #name "|"
#define RAD_BACKEND_NAMES RAD_BACKEND_LIST(RAD__BACKEND_BAR) "auto"

/* Non-zero when the backend was compiled into this build. */
int rad_backend_compiled(int backend);
const char *rad_backend_name(int backend);   /* "cpu", "gl", ..., "auto", or "unknown" */
int rad_backend_from_name(const char *name); /* -1 when unknown */

enum {
    RAD_DEVICE_PORTABLE = 1, /* CPU backend without SIMD paths (tests, comparisons) */
    RAD_DEVICE_DEBUG = 2     /* GPU backends: turn on the API's validation (Vulkan validation
                                layer, GL debug output, CL build log) and send every message it
                                reports to the log callback (errors as RAD_LOG_ERROR) */
};
typedef struct rad_device_desc {
    int backend;   /* RAD_BACKEND_*; AUTO = first compiled GPU backend that starts on a hardware
                      device (GL, Vulkan, OpenCL), else CPU, else a software GPU device */
    uint32_t flags;/* RAD_DEVICE_* */
    /* Largest matrix tile side in texels (a multiple of 4) a GPU backend may put in one
     * texture/buffer; 0 = the device's own limit (GL_MAX_TEXTURE_SIZE, maxImageDimension2D,
     * CL_DEVICE_MAX_MEM_ALLOC_SIZE). Larger matrices are split over several tiles. Tests set
     * it small to exercise the tiling on any device. Ignored by the CPU backend. */
    uint32_t max_tile;
    rad_hooks hooks;
} rad_device_desc;

typedef struct rad_device rad_device;

/* What a device runs on (filled by rad_device_get_info). */
typedef struct rad_device_info {
    int backend;          /* RAD_BACKEND_* */
    char name[128];       /* driver / device, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)" */
    uint32_t max_tile;    /* tile side in texels the backend uses (0: not tiled) */
    uint32_t tiles;       /* tiles of the uploaded matrix (0 before an upload) */
    uint64_t device_bytes;/* bytes the uploaded matrix occupies on the device */
    int software;         /* 1: a GPU API implemented on the CPU (llvmpipe, lavapipe, PoCL's CPU
                             device); AUTO passes over these for the native CPU backend */
} rad_device_info;

/* RAD_ERROR_UNAVAILABLE when the backend is not compiled in or cannot start (no driver, no
 * device); the log callback says why. */
rad_result rad_device_create(const rad_device_desc *desc, rad_device **out_device);
void rad_device_destroy(rad_device *device);
int rad_device_backend(const rad_device *device);
rad_result rad_device_get_info(const rad_device *device, rad_device_info *info);
/* Copies the matrix to the device (once); the view may be freed afterwards. The view is checked
 * first (RAD_ERROR_INVALID_ARGUMENT, RAD_ERROR_BAD_INDEX, RAD_ERROR_LIMIT; RAD_ERROR_UNAVAILABLE
 * for a kind the backend does not implement). */
rad_result rad_device_upload_matrix(rad_device *device, const rad_matrix *matrix);
/* Vectors are 3n floats, interleaved RGB in patch order; every count is in floats and must be
 * 3n (else RAD_ERROR_SIZE_MISMATCH). A vector with NaN or Inf is refused (RAD_ERROR_NONFINITE)
 * and the device keeps the vector it had. Before any matrix upload these calls and
 * rad_device_multiply return RAD_ERROR_NOT_UPLOADED; multiply before a vector upload returns
 * RAD_ERROR_INVALID_ARGUMENT. */
rad_result rad_device_upload_vector(rad_device *device, const float *x, size_t count);
rad_result rad_device_multiply(rad_device *device);
rad_result rad_device_read_back(rad_device *device, float *y, size_t count);
/* upload_vector + multiply + read_back: indirect = S direct. */
rad_result rad_device_relight(rad_device *device, const float *direct, size_t direct_count, float *indirect,
                              size_t indirect_count);

/* ------------------------------------------------------------ compressing a caller's S
 * (rad/compressed_matrix.c) The compression of rad_bake_compress for a float RGB S that no
 * bake holds: a matrix from another solver, or a synthetic one (rad bench --synthetic). The
 * result owns its storage; its RAD_MATRIX_BC1 view goes to rad_device_upload_matrix and
 * rad_matrix_multiply_reference like a bake's. */
typedef struct rad_compressed_matrix rad_compressed_matrix;

typedef struct rad_compressed_matrix_desc {
    rad_matrix source;          /* RAD_MATRIX_RGB_F32 view (kind, n >= 1, rgb[3]); entries finite
                                   and >= 0; read during the call only */
    const rad_patch *patches;   /* optional, n entries: position and axis give the patch order
                                   of RAD_REORDER_CURVE and SKETCH (NULL: CURVE keeps the order) */
    rad_compress_desc compress; /* as rad_bake_desc.compress; format 0 or RAD_FORMAT_BC1 (BC1 is
                                   made either way); keep_float is ignored (nothing is kept) */
    rad_hooks hooks;
} rad_compressed_matrix_desc;

/* RAD_ERROR_INVALID_ARGUMENT (bad view, negative entry, axis > 5, bad compress settings),
 * RAD_ERROR_NONFINITE (NaN or Inf in S or a position), RAD_ERROR_OUT_OF_MEMORY, RAD_ERROR_LIMIT. */
rad_result rad_compressed_matrix_create(const rad_compressed_matrix_desc *desc,
                                        rad_compressed_matrix **out_matrix);
void rad_compressed_matrix_destroy(rad_compressed_matrix *matrix);
/* The compressed S (kind RAD_MATRIX_BC1), valid until rad_compressed_matrix_destroy. */
rad_result rad_compressed_matrix_get_matrix(const rad_compressed_matrix *matrix, rad_matrix *view);
/* What a bake compressed this way reports: patch_count, format, bytes_matrix, outlier_count,
 * shift, log_ref, reorder (the one used), quality, log_rmse, s_rel_rmse and the tile fields of
 * rad_bake_info; the other fields are 0. */
rad_result rad_compressed_matrix_get_info(const rad_compressed_matrix *matrix, rad_bake_info *info);

#ifdef __cplusplus
}
#endif
#endif /* RAD_H */
