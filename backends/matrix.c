/* matrix.c - the view check and BC1 host tables shared by every backend (matrix.h). */
#include "matrix.h"

#include <math.h>
#include <string.h>

void rad__matrix_release(const rad_hooks *hooks, rad__prepared *p)
{
    if (!p) return;
    rad__free(hooks, p->perm);
    rad__free(hooks, p->inv);
    rad__free(hooks, p->orow);
    rad__free(hooks, p->ocol);
    rad__free(hooks, p->orgb);
    p->perm = p->inv = p->orow = p->ocol = NULL;
    p->orgb = NULL;
}

/* The structure of a BC1 view: arrays present, sizes consistent, the tile index valid. */
static rad_result rad__matrix_check_bc1(const rad_matrix *m)
{
    size_t nb = m->n4 / 4, bytes;
    if (!m->perm || m->n4 < m->n || m->n4 % 4 || (m->outlier_count && !m->outliers))
        return RAD_ERROR_INVALID_ARGUMENT;
    if (m->tile_row_start) {
        /* the whole index is checked before anything reads it */
        if ((m->tile_count && !m->blocks) ||
            rad__tiles_check(m->n4, m->tile_size, m->tile_count, m->tile_row_start, m->tile_col, m->block_bytes))
            return RAD_ERROR_INVALID_ARGUMENT;
    } else {
        if (!m->blocks) return RAD_ERROR_INVALID_ARGUMENT;
        if (!rad__mul_size(nb, nb, &bytes) || !rad__mul_size(bytes, 8, &bytes)) return RAD_ERROR_LIMIT;
        if (m->block_bytes != bytes) return RAD_ERROR_INVALID_ARGUMENT;
    }
    if (m->outlier_count > UINT32_MAX) return RAD_ERROR_LIMIT; /* the row starts are 32-bit */
    return RAD_OK;
}

/* Inverse permutation (which validates perm), outliers by row, decode table and constants. */
static rad_result rad__matrix_tables(const rad_hooks *hooks, const rad_matrix *m, rad__prepared *p)
{
    uint32_t n = m->n, *fill;
    size_t k, count = m->outlier_count;
    double z = (double)m->zero_level;
    int c, v;
    p->perm = (uint32_t *)rad__calloc(hooks, n, sizeof(uint32_t));
    p->inv = (uint32_t *)rad__calloc(hooks, n, sizeof(uint32_t));
    p->orow = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof(uint32_t));
    p->ocol = (uint32_t *)rad__calloc(hooks, count ? count : 1, sizeof(uint32_t));
    p->orgb = (float *)rad__calloc(hooks, count ? count : 1, 3 * sizeof(float));
    fill = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof(uint32_t));
    if (!p->perm || !p->inv || !p->orow || !p->ocol || !p->orgb || !fill) {
        rad__free(hooks, fill);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    memcpy(p->perm, m->perm, (size_t)n * sizeof(uint32_t));
    for (k = 0; k < n; ++k) p->inv[k] = UINT32_MAX;
    for (k = 0; k < n; ++k) {
        if (p->perm[k] >= n || p->inv[p->perm[k]] != UINT32_MAX) {
            rad__free(hooks, fill);
            return RAD_ERROR_INVALID_ARGUMENT; /* not a permutation */
        }
        p->inv[p->perm[k]] = (uint32_t)k;
    }
    for (k = 0; k < count; ++k) {
        if (m->outliers[k].row >= n || m->outliers[k].col >= n) {
            rad__free(hooks, fill);
            return RAD_ERROR_BAD_INDEX;
        }
        ++p->orow[m->outliers[k].row + 1];
    }
    for (k = 0; k < n; ++k) p->orow[k + 1] += p->orow[k];
    memcpy(fill, p->orow, ((size_t)n + 1) * sizeof(uint32_t));
    for (k = 0; k < count; ++k) {
        const rad_outlier *o = &m->outliers[k];
        size_t at = fill[o->row]++;
        p->ocol[at] = p->inv[o->col];
        p->orgb[3 * at] = o->rgb[0];
        p->orgb[3 * at + 1] = o->rgb[1];
        p->orgb[3 * at + 2] = o->rgb[2];
    }
    rad__free(hooks, fill);
    p->outlier_count = count;
    for (c = 0; c < 3; ++c)
        for (v = 0; v < 256; ++v) p->table[c][v] = rad_log_decode((float)v, m->log_ref[c], m->shift, m->zero_level);
    p->zero_level = m->zero_level;
    p->shift = m->shift;
    if (m->zero_level < 255u) {
        p->slope = (double)m->shift / ((255.0 - z) * log(2.0));
        p->ramp = m->zero_level ? exp(-(double)m->shift) / z : 0.0;
        for (c = 0; c < 3; ++c) p->ref[c] = m->log_ref[c] > 0.0f ? m->log_ref[c] : 0.0f;
    }
    return RAD_OK;
}

rad_result rad__matrix_prepare(const rad_hooks *hooks, const rad_matrix *m, uint32_t caps, rad__prepared *p)
{
    size_t nn;
    rad_result r;
    memset(p, 0, sizeof *p);
    if (!m || m->n == 0) return RAD_ERROR_INVALID_ARGUMENT;
    p->kind = m->kind;
    p->n = m->n;
    switch (m->kind) {
    case RAD_MATRIX_RGB_F32:
        if (!(caps & RAD__CAP_RGB_F32)) return RAD_ERROR_UNAVAILABLE;
        if (!m->rgb[0] || !m->rgb[1] || !m->rgb[2]) return RAD_ERROR_INVALID_ARGUMENT;
        return rad__mul_size(m->n, m->n, &nn) ? RAD_OK : RAD_ERROR_LIMIT;
    case RAD_MATRIX_FORM_FACTORS_F32:
        if (!(caps & RAD__CAP_FORM_FACTORS)) return RAD_ERROR_UNAVAILABLE;
        if (!m->f || !m->rho || m->bounces == 0) return RAD_ERROR_INVALID_ARGUMENT;
        return rad__mul_size(m->n, m->n, &nn) ? RAD_OK : RAD_ERROR_LIMIT;
    case RAD_MATRIX_BC1:
        if (!(caps & RAD__CAP_BC1) || (m->tile_row_start && !(caps & RAD__CAP_BC1_SPARSE))) return RAD_ERROR_UNAVAILABLE;
        r = rad__matrix_check_bc1(m);
        if (r) return r;
        p->n4 = m->n4;
        p->xlen = m->n4;
        if (m->tile_row_start) {
            p->flags |= RAD__VIEW_SPARSE;
            p->tiles_side = rad__tiles_side(m->n4, m->tile_size);
            if ((uint64_t)p->tiles_side * m->tile_size > UINT32_MAX) return RAD_ERROR_LIMIT;
            p->xlen = p->tiles_side * m->tile_size;
        }
        if (m->row_scale) p->flags |= RAD__VIEW_ROW_SCALE;
        if (m->outlier_count) p->flags |= RAD__VIEW_OUTLIERS;
        return rad__matrix_tables(hooks, m, p);
    default:
        return RAD_ERROR_UNAVAILABLE;
    }
}
