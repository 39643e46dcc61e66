/* bake.c - the preprocess: voxelize -> form factors -> transfer matrix, and the bake's accessors. */
#include "internal.h"

#include <math.h>
#include <string.h>

/* Rebuilds a scene from another scene's kept triangles so that the bake owns its geometry
 * (it is saved with the .radb and used for shadows and renders at relight time). */
rad_result rad__scene_clone(const rad_scene *src, const rad_hooks *hooks, rad_scene **out)
{
    rad_scene_desc d;
    uint32_t *idx;
    size_t i, nidx;
    rad_result r;
    if (!rad__mul_size(src->tri_count, 3, &nidx)) return RAD_ERROR_LIMIT;
    idx = (uint32_t *)rad__calloc(hooks, nidx, sizeof(uint32_t));
    if (!idx) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < nidx; ++i) idx[i] = (uint32_t)i;
    memset(&d, 0, sizeof d);
    d.positions = src->tri_verts;
    d.vertex_count = nidx;
    d.indices = idx;
    d.triangle_count = src->tri_count;
    d.triangle_materials = src->tri_material;
    d.materials = src->materials;
    d.material_count = src->material_count;
    d.hooks = *hooks;
    d.duplicate_distance = -1.0f; /* the source's kept triangles stay as they are */
    if (src->tri_uv) {
        /* corner i of the copy is corner i of the source: the same identity indexes its UVs */
        d.uvs = src->tri_uv;
        d.uv_count = nidx;
        d.uv_indices = idx;
    }
    r = rad_scene_create(&d, out);
    rad__free(hooks, idx);
    if (!r) {
        /* the caller's triangle indices and what was dropped before carry over */
        if (src->tri_source)
            for (i = 0; i < src->tri_count; ++i) (*out)->tri_source[i] = src->tri_source[i];
        (*out)->input_triangle_count = src->input_triangle_count ? src->input_triangle_count : src->tri_count;
        (*out)->duplicate_count = src->duplicate_count;
        (*out)->duplicate_area = src->duplicate_area;
    }
    if (!r && src->names) {
        /* names: one pointer per material into the source's block */
        const char **nm = (const char **)rad__calloc(hooks, src->material_count, sizeof *nm);
        uint32_t m;
        if (!nm) r = RAD_ERROR_OUT_OF_MEMORY;
        for (m = 0; nm && m < src->material_count; ++m) nm[m] = rad__scene_name(src, m);
        if (!r) r = rad__scene_copy_names(*out, nm);
        rad__free(hooks, (void *)nm);
        if (r) {
            rad_scene_destroy(*out);
            *out = NULL;
        }
    }
    return r;
}

void rad_bake_destroy(rad_bake *b)
{
    rad_hooks hooks;
    int c;
    if (!b) return;
    hooks = b->hooks;
    rad__patches_free(&hooks, &b->patches);
    rad_scene_destroy(b->scene);
    rad__free(&hooks, b->F);
    for (c = 0; c < 3; ++c) rad__free(&hooks, b->S[c]);
    rad__free(&hooks, b->rho);
    rad__compressed_free(&hooks, &b->comp);
    rad__free(&hooks, b);
}

static int rad__bake_report(const rad_bake_desc *d, const char *stage, double f)
{
    return d->progress ? d->progress(stage, f, d->progress_user) : 0;
}

/* Bytes already held when the matrices are allocated: the scene copy with its BVH (about
 * 2 nodes of 32 bytes and 36 bytes of vertices per triangle) and the patch arrays. */
static double rad__held_bytes(const rad_bake *b)
{
    const rad__patches *p = &b->patches;
    double tris = (double)b->scene->tri_count, verts = p->piece_vbegin ? (double)p->piece_vbegin[p->piece_count] : 0.0;
    return tris * (36.0 + 12.0 + 4.0 + 4.0 + 4.0 + 36.0 + 64.0) + (double)p->n * (13.0 * 4.0 + 4.0 + 1.0 + 12.0 + 12.0) +
           (double)p->piece_count * (4.0 + 12.0 + 4.0) + verts * 12.0 + (double)p->sample_count * 28.0 +
           (double)p->dims[0] * p->dims[1] * p->dims[2] / 8.0;
}

/* Peak bytes of the matrix stages for n patches: F (float) + S (3 float planes) + the
 * transfer's double scratch (transfer.c: 16 n^2 + 8 n for k = inf, 24 n^2 + 8 n min(n, 256)
 * for finite k), + the per-patch arrays and the compression's 8-bit copies when asked. */
static int rad__estimate_memory(uint32_t n, uint32_t bounces, int compress, double held, uint64_t *bytes)
{
    double nn = (double)n * (double)n, panel = (double)n * (n < 256u ? n : 256u);
    double scratch = bounces == RAD_BOUNCES_INFINITE ? 16.0 * nn + 8.0 * n : 24.0 * nn + 8.0 * panel;
    double b = nn * (4.0 + 12.0) + scratch + 256.0 * n + held;
    if (compress) b += 6.0 * nn; /* 8-bit matrix + padded texture, after the doubles are freed */
    if (b > 1.8e19) return 0;
    *bytes = (uint64_t)b;
    return 1;
}

rad_result rad_bake_create(const rad_bake_desc *d, rad_bake **out)
{
    rad_bake *b;
    rad__voxelize_desc vd;
    rad__ff_desc fd;
    rad__balance_stats bst;
    rad_result r;
    uint32_t n, i;
    size_t nn;
    uint64_t need;
    int c;
    if (out) *out = NULL;
    if (!d || !out || !d->scene) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->voxel_size >= 0.0f) || !rad__isfinite(d->voxel_size)) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->visibility < RAD_VISIBILITY_DEFAULT || d->visibility > RAD_VISIBILITY_CUSTOM)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (d->visibility == RAD_VISIBILITY_CUSTOM && !d->custom_visibility.occluded)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (d->samples_per_patch > 4096 || d->target_patches > 0x7fffffffu) return RAD_ERROR_INVALID_ARGUMENT;
    /* The saved view: the file stores it and its reader refuses a non-finite one. */
    for (c = 0; c < 3; ++c)
        if (!rad__isfinite(d->camera.eye[c]) || !rad__isfinite(d->camera.target[c]) || !rad__isfinite(d->camera.up[c]))
            return RAD_ERROR_NONFINITE;
    if (!rad__isfinite(d->camera.fov_deg)) return RAD_ERROR_NONFINITE;
    if (d->camera.fov_deg >= 180.0f) return RAD_ERROR_INVALID_ARGUMENT;

    b = (rad_bake *)rad__calloc(&d->hooks, 1, sizeof *b);
    if (!b) return RAD_ERROR_OUT_OF_MEMORY;
    b->hooks = d->hooks;
    r = rad__scene_clone(d->scene, &b->hooks, &b->scene);
    if (r) goto fail;

    if (rad__bake_report(d, "voxelize", 0.0)) { r = RAD_ERROR_CANCELLED; goto fail; }
    memset(&vd, 0, sizeof vd);
    vd.voxel_size = d->voxel_size;
    vd.target_patches = d->target_patches ? d->target_patches : 1024;
    vd.samples_per_patch = d->samples_per_patch ? d->samples_per_patch : 16;
    vd.progress = d->progress;
    vd.progress_user = d->progress_user;
    vd.cull = !d->no_cull;
    r = rad__voxelize(b->scene, &vd, &b->patches);
    if (r) goto fail;
    b->info.culled_patches = b->patches.culled_patches;
    b->info.culled_partial = b->patches.culled_partial;
    b->info.culled_area = b->patches.culled_area;
    r = rad__patch_materials(&b->hooks, b->scene, &b->patches);
    if (r) goto fail;
    n = b->patches.n;
    if (n == 0) { r = RAD_ERROR_EMPTY_SCENE; goto fail; }
    if (!rad__estimate_memory(n, d->bounces == 0 ? RAD_BOUNCES_INFINITE : d->bounces,
                              d->compress.format != RAD_FORMAT_FLOAT, rad__held_bytes(b), &need)) {
        r = RAD_ERROR_LIMIT;
        goto fail;
    }
    if (d->max_memory && need > d->max_memory) {
        rad__log(&b->hooks, RAD_LOG_ERROR,
                 "bake of %u patches needs about %.0f MB, above the limit of %.0f MB", n,
                 (double)need / 1e6, (double)d->max_memory / 1e6);
        r = RAD_ERROR_LIMIT;
        goto fail;
    }
    if (!rad__mul_size(n, n, &nn)) { r = RAD_ERROR_LIMIT; goto fail; }

    b->rho = (float *)rad__calloc(&b->hooks, n, 3 * sizeof(float));
    b->F = (float *)rad__calloc(&b->hooks, nn, sizeof(float));
    if (!b->rho || !b->F) { r = RAD_ERROR_OUT_OF_MEMORY; goto fail; }
    memcpy(b->rho, b->patches.albedo, (size_t)n * 3 * sizeof(float));

    if (rad__bake_report(d, "form_factors", 0.0)) { r = RAD_ERROR_CANCELLED; goto fail; }
    memset(&fd, 0, sizeof fd);
    switch (d->visibility) {
    case RAD_VISIBILITY_VOXEL:
        fd.visibility.occluded = rad__dda_segments_occluded;
        fd.visibility.user = (void *)&b->patches;
        break;
    case RAD_VISIBILITY_NONE:
        break;
    case RAD_VISIBILITY_CUSTOM:
        fd.visibility = d->custom_visibility;
        break;
    default:
        fd.visibility.occluded = rad__bvh_segments_occluded;
        fd.visibility.user = (void *)b->scene->bvh;
        break;
    }
    fd.progress = d->progress;
    fd.progress_user = d->progress_user;
    fd.rays_traced = &b->info.rays_traced;
    fd.balance = !d->no_balance;
    fd.balance_stats = &bst;
    memset(&bst, 0, sizeof bst);
    r = rad__form_factors(&b->hooks, &b->patches, &fd, b->F);
    if (r) goto fail;
    b->info.closure_mean = bst.closure_mean;
    b->info.row_sum_traced = bst.row_sum_before;
    b->info.rows_raised = bst.rows_raised;
    b->info.balance_sweeps = bst.sweeps;

    {
        double mx = 0.0, lo, hi, sr = 0.0, asum = 0.0, wsum = 0.0;
        for (i = 0; i < n; ++i) {
            double s = 0.0;
            uint32_t j;
            const float *row = b->F + (size_t)i * n;
            for (j = 0; j < n; ++j) s += row[j];
            if (s > mx) mx = s;
            asum += b->patches.area[i];
            wsum += b->patches.area[i] * s;
        }
        b->info.max_row_sum = mx;
        b->info.row_sum_mean = asum > 0.0 ? wsum / asum : 0.0;
        for (c = 0; c < 3; ++c) {
            r = rad__spectral_radius(&b->hooks, n, b->F, b->rho, c, &lo, &hi);
            if (r) goto fail;
            if (0.5 * (lo + hi) > sr) sr = 0.5 * (lo + hi);
        }
        b->info.spectral_radius = sr;
    }

    if (rad__bake_report(d, "transfer", 0.0)) { r = RAD_ERROR_CANCELLED; goto fail; }
    for (c = 0; c < 3; ++c) {
        b->S[c] = (float *)rad__calloc(&b->hooks, nn, sizeof(float));
        if (!b->S[c]) { r = RAD_ERROR_OUT_OF_MEMORY; goto fail; }
    }
    b->info.bounces = (d->bounces == 0) ? RAD_BOUNCES_INFINITE : d->bounces;
    r = rad__transfer_matrix(&b->hooks, n, b->F, b->rho, b->info.bounces, b->S, d->progress,
                             d->progress_user);
    if (r) goto fail;
    if (!d->keep_form_factors) {
        rad__free(&b->hooks, b->F);
        b->F = NULL;
    }
    b->info.bytes_s = (uint64_t)nn * 3u * sizeof(float);
    b->info.bytes_matrix = b->info.bytes_s;
    if (d->compress.format == RAD_FORMAT_BC1) {
        r = rad__compress_target(b, &d->compress, d->progress, d->progress_user);
        if (r) goto fail;
    } else if (d->compress.format != RAD_FORMAT_FLOAT) {
        r = RAD_ERROR_INVALID_ARGUMENT;
        goto fail;
    }
    if (rad__bake_report(d, "done", 1.0)) { r = RAD_ERROR_CANCELLED; goto fail; }

    b->info.patch_count = n;
    b->info.voxel_size = b->patches.h;
    for (c = 0; c < 3; ++c) {
        b->info.grid[c] = b->patches.dims[c];
        b->info.grid_origin[c] = b->patches.origin[c];
    }
    b->info.samples_total = b->patches.sample_count;
    b->info.bytes_f = b->F ? (uint64_t)nn * sizeof(float) : 0u;
    b->info.camera = d->camera;
    if (d->camera.up[0] == 0.0f && d->camera.up[1] == 0.0f && d->camera.up[2] == 0.0f)
        b->info.camera.up[1] = 1.0f;
    b->info.has_camera = d->camera.fov_deg > 0.0f;
    b->info.file_version = RAD_FILE_VERSION; /* what a save writes */
    *out = b;
    return RAD_OK;
fail:
    rad_bake_destroy(b);
    return r;
}

rad_result rad_bake_get_info(const rad_bake *b, rad_bake_info *info)
{
    if (!b || !info) return RAD_ERROR_INVALID_ARGUMENT;
    *info = b->info;
    return RAD_OK;
}

const rad_scene *rad_bake_scene(const rad_bake *b)
{
    return b ? b->scene : NULL;
}

rad_result rad_bake_get_patches(const rad_bake *b, rad_patch *out, size_t capacity, size_t *count)
{
    const rad__patches *p;
    uint32_t i;
    if (!b || !count) return RAD_ERROR_INVALID_ARGUMENT;
    p = &b->patches;
    *count = p->n;
    if (!out) return RAD_OK;
    if (capacity < p->n) return RAD_ERROR_SIZE_MISMATCH;
    for (i = 0; i < p->n; ++i) {
        rad_patch *q = &out[i];
        uint32_t cell = p->cell[i];
        int k;
        for (k = 0; k < 3; ++k) {
            q->position[k] = p->pos[3 * i + k];
            q->normal[k] = p->nrm[3 * i + k];
            q->albedo[k] = p->albedo[3 * i + k];
            q->emission[k] = p->emission[3 * i + k];
        }
        q->area = p->area[i];
        q->voxel[0] = cell % p->dims[0];
        q->voxel[1] = (cell / p->dims[0]) % p->dims[1];
        q->voxel[2] = cell / (p->dims[0] * p->dims[1]);
        q->axis = p->axis[i];
    }
    return RAD_OK;
}

rad_result rad_bake_get_matrix(const rad_bake *b, uint32_t kind, rad_matrix *m)
{
    if (!b || !m) return RAD_ERROR_INVALID_ARGUMENT;
    memset(m, 0, sizeof *m);
    m->kind = kind;
    m->n = b->patches.n;
    switch (kind) {
    case RAD_MATRIX_RGB_F32:
        if (!b->S[0]) return RAD_ERROR_NO_MATRIX;
        m->rgb[0] = b->S[0];
        m->rgb[1] = b->S[1];
        m->rgb[2] = b->S[2];
        return RAD_OK;
    case RAD_MATRIX_FORM_FACTORS_F32:
        if (!b->F) return RAD_ERROR_NO_MATRIX;
        m->f = b->F;
        m->rho = b->rho;
        /* The naive variant does as many bounces as the bake; an exact bake has none to
         * match, so callers set m->bounces themselves (8 is the paper-like default). */
        m->bounces = b->info.bounces == RAD_BOUNCES_INFINITE ? 8u : b->info.bounces;
        return RAD_OK;
    case RAD_MATRIX_BC1:
        if (b->comp.format != RAD_FORMAT_BC1) return RAD_ERROR_NO_MATRIX;
        m->blocks = b->comp.blocks;
        m->block_bytes = b->comp.block_bytes;
        m->n4 = b->comp.n4;
        m->perm = b->comp.perm;
        m->shift = b->info.shift;
        m->log_ref[0] = b->info.log_ref[0];
        m->log_ref[1] = b->info.log_ref[1];
        m->log_ref[2] = b->info.log_ref[2];
        m->zero_level = b->comp.zero_level;
        m->row_scale = b->comp.row_scale;
        m->outliers = b->comp.outliers;
        m->outlier_count = b->comp.outlier_count;
        if (b->comp.tile_row_start) { /* block-sparse: only the non-empty tiles are stored */
            m->tile_size = b->comp.tile_size;
            m->tile_count = b->comp.tile_count;
            m->tile_row_start = b->comp.tile_row_start;
            m->tile_col = b->comp.tile_col;
        }
        return RAD_OK;
    default:
        return RAD_ERROR_INVALID_ARGUMENT; /* not a RAD_MATRIX_* kind */
    }
}

rad_result rad_matrix_multiply_reference(const rad_matrix *m, const float *x, double *y)
{
    uint32_t n, i, j;
    int c;
    if (!m || !x || !y) return RAD_ERROR_INVALID_ARGUMENT;
    n = m->n;
    if (m->kind == RAD_MATRIX_RGB_F32) {
        if (!m->rgb[0] || !m->rgb[1] || !m->rgb[2]) return RAD_ERROR_INVALID_ARGUMENT;
        for (i = 0; i < n; ++i)
            for (c = 0; c < 3; ++c) {
                const float *row = m->rgb[c] + (size_t)i * n;
                double s = 0.0;
                for (j = 0; j < n; ++j) s += (double)row[j] * x[3 * (size_t)j + c];
                y[3 * (size_t)i + c] = s;
            }
        return RAD_OK;
    }
    if (m->kind == RAD_MATRIX_FORM_FACTORS_F32) {
        if (!m->f || !m->rho || m->bounces == 0) return RAD_ERROR_INVALID_ARGUMENT;
        return rad__naive_bounces(NULL, n, m->f, m->rho, m->bounces, x, y);
    }
    if (m->kind == RAD_MATRIX_BC1) return rad__bc1_multiply_reference(m, x, y);
    return RAD_ERROR_INVALID_ARGUMENT;
}

rad_result rad_bake_solve_exact(const rad_bake *b, const float *direct, double *indirect)
{
    uint32_t n, i, j;
    double *A, *rhs;
    size_t nn;
    rad_result r = RAD_OK;
    int c;
    if (!b || !direct || !indirect) return RAD_ERROR_INVALID_ARGUMENT;
    if (!b->F) return RAD_ERROR_NO_MATRIX;
    n = b->patches.n;
    if (!rad__mul_size(n, n, &nn)) return RAD_ERROR_LIMIT;
    A = (double *)rad__calloc(&b->hooks, nn, sizeof(double));
    rhs = (double *)rad__calloc(&b->hooks, n, sizeof(double));
    if (!A || !rhs) {
        rad__free(&b->hooks, A);
        rad__free(&b->hooks, rhs);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (c = 0; c < 3 && !r; ++c) {
        /* (I - F^c) y = F^c d: y is the indirect part alone, no cancellation against d. */
        for (i = 0; i < n; ++i) {
            const float *row = b->F + (size_t)i * n;
            double s = 0.0;
            for (j = 0; j < n; ++j) {
                double a = (double)row[j] * b->rho[3 * (size_t)j + c];
                A[(size_t)i * n + j] = (i == j ? 1.0 : 0.0) - a;
                s += a * direct[3 * (size_t)j + c];
            }
            rhs[i] = s;
        }
        r = rad__solve_d(&b->hooks, n, A, 1, rhs);
        for (i = 0; i < n && !r; ++i) indirect[3 * (size_t)i + c] = rhs[i];
    }
    rad__free(&b->hooks, A);
    rad__free(&b->hooks, rhs);
    return r;
}

typedef struct rad__gather_job {
    const rad__patches *p;
    size_t count;
    const float *pos, *nrm, *values;
    float *out;
} rad__gather_job;

#define RAD__GATHER_BLOCK 256u /* points per task: every point is independent */

static void rad__gather_task(void *ctx, size_t begin, size_t end)
{
    const rad__gather_job *j = (const rad__gather_job *)ctx;
    size_t s0 = begin * RAD__GATHER_BLOCK, s1 = end * RAD__GATHER_BLOCK;
    if (s1 > j->count) s1 = j->count;
    if (s0 < s1) rad__patches_gather(j->p, s1 - s0, j->pos + 3 * s0, j->nrm + 3 * s0, j->values, j->out + 3 * s0);
}

rad_result rad_bake_gather(const rad_bake *b, size_t count, const float *positions,
                           const float *normals, const float *patch_values, float *out)
{
    rad__gather_job job;
    if (!b || (count && (!positions || !normals || !patch_values || !out)))
        return RAD_ERROR_INVALID_ARGUMENT;
    job.p = &b->patches;
    job.count = count;
    job.pos = positions;
    job.nrm = normals;
    job.values = patch_values;
    job.out = out;
    /* the output stage is per point: in parallel through the caller's hook */
    rad__parallel_for(&b->hooks, rad__gather_task, &job, (count + RAD__GATHER_BLOCK - 1) / RAD__GATHER_BLOCK);
    return RAD_OK;
}
