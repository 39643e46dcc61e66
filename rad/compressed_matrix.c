/* compressed_matrix.c - the BC1 compressor of rad_bake_compress for a float RGB S that no bake
 * holds (rad.h, "compressing a caller's S"): a matrix from another solver, or a synthetic one
 * (rad bench --synthetic). The caller's planes are wrapped in a bake that holds nothing else
 * (no scene, no F), so exactly the bake's compression path runs, and only its compressed S is
 * kept. */
#include "internal.h"

#include <string.h>

struct rad_compressed_matrix {
    rad_bake *bake; /* patches.n (+ positions and axes when given) and comp; never S, F or a scene */
};

/* S must be finite and non-negative: the log scaling and the outlier rule assume both. */
static rad_result rad__cm_check_planes(uint32_t n, const float *const rgb[3])
{
    size_t nn = (size_t)n * n, e;
    int c;
    for (c = 0; c < 3; ++c)
        for (e = 0; e < nn; ++e) {
            float v = rgb[c][e];
            if (!rad__isfinite(v)) return RAD_ERROR_NONFINITE;
            if (v < 0.0f) return RAD_ERROR_INVALID_ARGUMENT;
        }
    return RAD_OK;
}

/* Positions and axis classes for the reorderings that use them (CURVE, SKETCH). */
static rad_result rad__cm_patches(rad_bake *b, const rad_patch *patches)
{
    rad__patches *p = &b->patches;
    uint32_t i;
    int k;
    p->pos = (float *)rad__calloc(&b->hooks, p->n, 3 * sizeof(float));
    p->axis = (uint8_t *)rad__calloc(&b->hooks, p->n, 1);
    if (!p->pos || !p->axis) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < p->n; ++i) {
        if (patches[i].axis > 5u) return RAD_ERROR_INVALID_ARGUMENT;
        for (k = 0; k < 3; ++k) {
            if (!rad__isfinite(patches[i].position[k])) return RAD_ERROR_NONFINITE;
            p->pos[3 * (size_t)i + k] = patches[i].position[k];
        }
        p->axis[i] = (uint8_t)patches[i].axis;
    }
    return RAD_OK;
}

void rad_compressed_matrix_destroy(rad_compressed_matrix *cm)
{
    rad_hooks hooks;
    if (!cm) return;
    memset(&hooks, 0, sizeof hooks);
    if (cm->bake) hooks = cm->bake->hooks;
    rad_bake_destroy(cm->bake);
    rad__free(&hooks, cm);
}

rad_result rad_compressed_matrix_create(const rad_compressed_matrix_desc *d, rad_compressed_matrix **out)
{
    rad_compressed_matrix *cm;
    rad_compress_desc cd;
    rad_bake *b;
    rad_result r;
    int c;
    if (out) *out = NULL;
    if (!d || !out) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->source.kind != RAD_MATRIX_RGB_F32 || d->source.n == 0 || !d->source.rgb[0] || !d->source.rgb[1] ||
        !d->source.rgb[2])
        return RAD_ERROR_INVALID_ARGUMENT;
    if (d->compress.format != RAD_FORMAT_FLOAT && d->compress.format != RAD_FORMAT_BC1) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__cm_check_planes(d->source.n, d->source.rgb);
    if (r) return r;
    cm = (rad_compressed_matrix *)rad__calloc(&d->hooks, 1, sizeof *cm);
    if (!cm) return RAD_ERROR_OUT_OF_MEMORY;
    b = cm->bake = (rad_bake *)rad__calloc(&d->hooks, 1, sizeof *b);
    if (!b) {
        rad__free(&d->hooks, cm);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    b->hooks = d->hooks;
    b->patches.n = d->source.n;
    r = d->patches ? rad__cm_patches(b, d->patches) : RAD_OK;
    if (!r) {
        /* Borrowed for the call: keep_float stops the compressor from freeing them, and they
         * are let go before anything else could. */
        for (c = 0; c < 3; ++c) b->S[c] = (float *)d->source.rgb[c];
        cd = d->compress;
        cd.format = RAD_FORMAT_BC1;
        cd.keep_float = 1;
        r = rad__compress(b, &cd, NULL, NULL);
        for (c = 0; c < 3; ++c) b->S[c] = NULL;
    }
    if (r) {
        rad_compressed_matrix_destroy(cm);
        return r;
    }
    b->info.patch_count = d->source.n;
    b->info.bytes_s = 0;
    *out = cm;
    return RAD_OK;
}

rad_result rad_compressed_matrix_get_matrix(const rad_compressed_matrix *cm, rad_matrix *matrix)
{
    if (!cm || !matrix) return RAD_ERROR_INVALID_ARGUMENT;
    return rad_bake_get_matrix(cm->bake, RAD_MATRIX_BC1, matrix);
}

rad_result rad_compressed_matrix_get_info(const rad_compressed_matrix *cm, rad_bake_info *info)
{
    if (!cm || !info) return RAD_ERROR_INVALID_ARGUMENT;
    *info = cm->bake->info; /* only what the compressor and create set: the rest is 0 */
    return RAD_OK;
}
