/* clone.c - a deep copy of a bake, for rad_bake_compress.
 *
 * Compression used to copy the whole bake through an in-memory .radb (save, then load): the
 * float S was held three times (source, file image, loaded copy), 24 n^2 bytes beyond the
 * source, 1.07 GB at n = 6656. The copy here takes the arrays directly and can leave out the
 * float S and the compressed S; the compressor then reads the source's planes in place. */
#include "internal.h"

#include <string.h>

/* *dst = a copy of count elements of size bytes at src (NULL stays NULL). */
static int rad__clone_array(const rad_hooks *hooks, const void *src, size_t count, size_t size, void *dst)
{
    void *p = NULL;
    size_t bytes;
    if (src && count) {
        if (!rad__mul_size(count, size, &bytes)) return 0;
        p = rad__alloc(hooks, bytes);
        if (!p) return 0;
        memcpy(p, src, bytes);
    }
    memcpy(dst, &p, sizeof p);
    return 1;
}

static rad_result rad__clone_patches(const rad_hooks *h, const rad__patches *s, rad__patches *d)
{
    size_t n = s->n, pieces = s->piece_count, samples = s->sample_count;
    size_t verts = s->piece_vbegin ? s->piece_vbegin[pieces] : 0;
    int ok = 1;
    *d = *s;
    d->pos = d->nrm = d->area = d->albedo = d->emission = NULL;
    d->cell = d->piece_begin = d->piece_vbegin = d->piece_tri = d->sample_begin = d->key_patch = NULL;
    d->piece_verts = d->piece_nrm = d->sample_pos = d->sample_nrm = d->sample_area = NULL;
    d->axis = d->occupied = NULL;
    d->key_sorted = NULL;
    d->mat_begin = d->mat_id = NULL;
    d->mat_frac = NULL;
    ok = ok && rad__clone_array(h, s->pos, 3 * n, sizeof(float), &d->pos);
    ok = ok && rad__clone_array(h, s->nrm, 3 * n, sizeof(float), &d->nrm);
    ok = ok && rad__clone_array(h, s->area, n, sizeof(float), &d->area);
    ok = ok && rad__clone_array(h, s->albedo, 3 * n, sizeof(float), &d->albedo);
    ok = ok && rad__clone_array(h, s->emission, 3 * n, sizeof(float), &d->emission);
    ok = ok && rad__clone_array(h, s->cell, n, sizeof(uint32_t), &d->cell);
    ok = ok && rad__clone_array(h, s->axis, n, 1, &d->axis);
    ok = ok && rad__clone_array(h, s->piece_begin, n + 1, sizeof(uint32_t), &d->piece_begin);
    ok = ok && rad__clone_array(h, s->piece_vbegin, pieces + 1, sizeof(uint32_t), &d->piece_vbegin);
    ok = ok && rad__clone_array(h, s->piece_verts, 3 * verts, sizeof(float), &d->piece_verts);
    ok = ok && rad__clone_array(h, s->piece_nrm, 3 * pieces, sizeof(float), &d->piece_nrm);
    ok = ok && rad__clone_array(h, s->piece_tri, pieces, sizeof(uint32_t), &d->piece_tri);
    ok = ok && rad__clone_array(h, s->sample_begin, n + 1, sizeof(uint32_t), &d->sample_begin);
    ok = ok && rad__clone_array(h, s->sample_pos, 3 * samples, sizeof(float), &d->sample_pos);
    ok = ok && rad__clone_array(h, s->sample_nrm, 3 * samples, sizeof(float), &d->sample_nrm);
    ok = ok && rad__clone_array(h, s->sample_area, samples, sizeof(float), &d->sample_area);
    if (s->mat_begin) {
        size_t pairs = s->mat_begin[n];
        ok = ok && rad__clone_array(h, s->mat_begin, n + 1, sizeof(uint32_t), &d->mat_begin);
        ok = ok && rad__clone_array(h, s->mat_id, pairs, sizeof(uint32_t), &d->mat_id);
        ok = ok && rad__clone_array(h, s->mat_frac, pairs, sizeof(float), &d->mat_frac);
    }
    if (!ok) return RAD_ERROR_OUT_OF_MEMORY;
    /* the (cell, axis) lookup and the occupancy bits are derived data: rebuilt, not copied */
    return rad__patches_index(h, d);
}

static rad_result rad__clone_compressed(const rad_hooks *h, uint32_t n, const rad__compressed *s, rad__compressed *d)
{
    int ok = 1;
    *d = *s;
    d->perm = d->tile_row_start = d->tile_col = NULL;
    d->row_scale = NULL;
    d->blocks = NULL;
    d->outliers = NULL;
    if (s->format == RAD_FORMAT_FLOAT) return RAD_OK;
    ok = ok && rad__clone_array(h, s->perm, n, sizeof(uint32_t), &d->perm);
    ok = ok && rad__clone_array(h, s->row_scale, 3 * (size_t)n, sizeof(float), &d->row_scale);
    ok = ok && rad__clone_array(h, s->blocks, s->block_bytes, 1, &d->blocks);
    ok = ok && rad__clone_array(h, s->outliers, s->outlier_count, sizeof(rad_outlier), &d->outliers);
    if (ok && s->tile_row_start) {
        size_t t = rad__tiles_side(s->n4, s->tile_size);
        ok = rad__clone_array(h, s->tile_row_start, t + 1, sizeof(uint32_t), &d->tile_row_start) &&
             rad__clone_array(h, s->tile_col, s->tile_count, sizeof(uint32_t), &d->tile_col);
    }
    return ok ? RAD_OK : RAD_ERROR_OUT_OF_MEMORY;
}

rad_result rad__bake_clone(const rad_bake *src, int with_s, int with_comp, rad_bake **out)
{
    const rad_hooks *h = &src->hooks;
    size_t n = src->patches.n, nn = n * n;
    rad_bake *b;
    rad_result r;
    int k, ok = 1;
    *out = NULL;
    b = (rad_bake *)rad__calloc(h, 1, sizeof *b);
    if (!b) return RAD_ERROR_OUT_OF_MEMORY;
    b->hooks = src->hooks;
    b->info = src->info;
    r = rad__scene_clone(src->scene, h, &b->scene);
    if (!r) r = rad__clone_patches(h, &src->patches, &b->patches);
    if (!r) {
        ok = ok && rad__clone_array(h, src->F, nn, sizeof(float), &b->F);
        ok = ok && rad__clone_array(h, src->rho, 3 * n, sizeof(float), &b->rho);
        for (k = 0; k < 3 && with_s; ++k) ok = ok && rad__clone_array(h, src->S[k], nn, sizeof(float), &b->S[k]);
        if (!ok) r = RAD_ERROR_OUT_OF_MEMORY;
    }
    if (!r && with_comp) r = rad__clone_compressed(h, (uint32_t)n, &src->comp, &b->comp);
    if (r) {
        rad_bake_destroy(b);
        return r;
    }
    *out = b;
    return RAD_OK;
}
