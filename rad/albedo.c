/* albedo.c - runtime albedo changes by a low-rank correction of S (rad_albedo in rad.h).
 *
 * With T = (I - F D)^-1 = I + S and D' = D + Delta on the changed patches P, Woodbury gives
 * T' = T + T U (I - V T U)^-1 V T for U = F[:,P] Delta, V = E_P^T. Since T F D = S, the
 * columns T F[:,j] are S[:,j] / rho_j: no F and no product is needed unless rho_j = 0. So
 *     G = T U (n x k),  K = I - G[P,:] (k x k),  S' d = S d + G K^-1 (d + S d)[P].
 * Everything per colour channel. */
#include "bc1.h"
#include "internal.h"

#include <math.h>
#include <string.h>

struct rad_albedo {
    rad_hooks hooks;
    uint32_t n;
    size_t k;
    uint32_t *patch;   /* k changed patches */
    float *G;          /* 3 channels x n x k, row-major per channel */
    double *W;         /* 3 channels x k x k: K^-1 */
    float *rho;        /* 3n: the new patch albedo */
};

void rad_albedo_destroy(rad_albedo *a)
{
    rad_hooks hooks;
    if (!a) return;
    hooks = a->hooks;
    rad__free(&hooks, a->patch);
    rad__free(&hooks, a->G);
    rad__free(&hooks, a->W);
    rad__free(&hooks, a->rho);
    rad__free(&hooks, a);
}

/* Column j of the stored S, all channels: col[3i + c] = S_c[i][j]. */
static void rad__s_column(const rad_bake *b, uint32_t kind, uint32_t j, float *col)
{
    uint32_t n = b->patches.n, i;
    int c;
    if (kind == RAD_MATRIX_RGB_F32) {
        for (i = 0; i < n; ++i)
            for (c = 0; c < 3; ++c) col[3 * (size_t)i + c] = b->S[c][(size_t)i * n + j];
        return;
    }
    {
        const rad__compressed *cp = &b->comp;
        rad_matrix m;
        size_t nb = cp->n4 / 4, by, s, runs, bx0, len, o, a = 0;
        rad__compressed_view(cp, n, &m);
        memset(col, 0, (size_t)n * 3 * sizeof(float));
        while (a < n && cp->perm[a] != j) a++; /* permuted index of column j */
        for (by = 0; by < nb; ++by) {
            runs = rad__bc1_row_runs(&m, by);
            for (s = 0; s < runs; ++s) {
                const uint8_t *run = rad__bc1_row_run(&m, by, s, &bx0, &len);
                float px[48];
                int r;
                if (a / 4 < bx0 || a / 4 >= bx0 + len) continue;
                rad__bc1_decode_block(run + 8 * (a / 4 - bx0), RAD_BC1_DECODE_EXACT, px);
                for (r = 0; r < 4; ++r) {
                    size_t row = 4 * by + (size_t)r, t = 4 * (size_t)r + a % 4;
                    if (row >= n) continue;
                    for (c = 0; c < 3; ++c)
                        col[3 * (size_t)cp->perm[row] + (size_t)c] =
                            rad_log_decode(px[3 * t + (size_t)c], b->info.log_ref[c], b->info.shift, cp->zero_level) *
                            cp->row_scale[3 * (size_t)cp->perm[row] + (size_t)c];
                }
            }
        }
        for (o = 0; o < cp->outlier_count; ++o)
            if (cp->outliers[o].col == j)
                for (c = 0; c < 3; ++c) col[3 * (size_t)cp->outliers[o].row + (size_t)c] += cp->outliers[o].rgb[c];
    }
}

/* Y_c = S_c X_c for the BC1 S, X and Y n x k row-major per channel (3 n k each): every block
 * decoded once (exact decoder), its texels applied to all k columns. */
static void rad__bc1_times(const rad_bake *b, size_t k, const float *X, double *Y)
{
    const rad__compressed *cp = &b->comp;
    uint32_t n = b->patches.n;
    size_t nb = cp->n4 / 4, by, s, runs, bx0, len, j, o, g, nk = (size_t)n * k;
    rad_matrix m;
    int c;
    rad__compressed_view(cp, n, &m);
    memset(Y, 0, 3 * nk * sizeof(double));
    for (by = 0; by < nb; ++by) {
        runs = rad__bc1_row_runs(&m, by);
        for (s = 0; s < runs; ++s) {
            const uint8_t *run = rad__bc1_row_run(&m, by, s, &bx0, &len);
            for (j = 0; j < len && bx0 + j < nb; ++j) {
                float px[48];
                int tt;
                if (rad__bc1_block_is_zero(run + 8 * j)) continue;
                rad__bc1_decode_block(run + 8 * j, RAD_BC1_DECODE_EXACT, px);
                for (tt = 0; tt < 16; ++tt) {
                    size_t row = 4 * by + (size_t)(tt / 4), col = 4 * (bx0 + j) + (size_t)(tt % 4), ri, ci;
                    if (row >= n || col >= n) continue;
                    ri = cp->perm[row];
                    ci = cp->perm[col];
                    for (c = 0; c < 3; ++c) {
                        double v = rad_log_decode(px[3 * tt + c], b->info.log_ref[c], b->info.shift, cp->zero_level) *
                                   cp->row_scale[3 * ri + (size_t)c];
                        const float *x = X + (size_t)c * nk + ci * k;
                        double *y = Y + (size_t)c * nk + ri * k;
                        if (v == 0.0) continue;
                        for (g = 0; g < k; ++g) y[g] += v * x[g];
                    }
                }
            }
        }
    }
    for (o = 0; o < cp->outlier_count; ++o) {
        const rad_outlier *ol = &cp->outliers[o];
        for (c = 0; c < 3; ++c)
            for (g = 0; g < k; ++g)
                Y[(size_t)c * nk + (size_t)ol->row * k + g] += (double)ol->rgb[c] * X[(size_t)c * nk + (size_t)ol->col * k + g];
    }
}

rad_result rad_albedo_create(const rad_albedo_desc *d, rad_albedo **out)
{
    const rad_bake *b;
    const rad__patches *p;
    rad_albedo *a;
    uint32_t kind, n, i, q;
    size_t g, h, k = 0, nk, kk;
    float *col = NULL, *fcol = NULL;
    double *K = NULL;
    rad_result r = RAD_OK;
    int c;
    if (!d || !out || !d->bake || (d->change_count && !d->changes)) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    b = d->bake;
    p = &b->patches;
    n = p->n;
    kind = d->matrix_kind ? d->matrix_kind : (b->comp.format == RAD_FORMAT_BC1 ? RAD_MATRIX_BC1 : RAD_MATRIX_RGB_F32);
    if (kind != RAD_MATRIX_RGB_F32 && kind != RAD_MATRIX_BC1) return RAD_ERROR_INVALID_ARGUMENT;
    if ((kind == RAD_MATRIX_RGB_F32 && !b->S[0]) || (kind == RAD_MATRIX_BC1 && b->comp.format != RAD_FORMAT_BC1))
        return RAD_ERROR_NO_MATRIX;
    if (!p->mat_begin) return RAD_ERROR_UNAVAILABLE; /* a file from before patch materials */
    for (g = 0; g < d->change_count; ++g) {
        const rad_albedo_change *ch = &d->changes[g];
        if (ch->material >= b->scene->material_count) return RAD_ERROR_BAD_INDEX;
        for (c = 0; c < 3; ++c) {
            if (!rad__isfinite(ch->albedo[c])) return RAD_ERROR_NONFINITE;
            if (ch->albedo[c] < 0.0f || ch->albedo[c] >= 1.0f) return RAD_ERROR_BAD_MATERIAL;
        }
        for (h = 0; h < g; ++h)
            if (d->changes[h].material == ch->material) return RAD_ERROR_INVALID_ARGUMENT;
    }
    a = (rad_albedo *)rad__calloc(&b->hooks, 1, sizeof *a);
    if (!a) return RAD_ERROR_OUT_OF_MEMORY;
    a->hooks = b->hooks;
    a->n = n;
    a->rho = (float *)rad__calloc(&a->hooks, n ? n : 1, 3 * sizeof(float));
    a->patch = (uint32_t *)rad__calloc(&a->hooks, n ? n : 1, sizeof(uint32_t));
    if (!a->rho || !a->patch) { r = RAD_ERROR_OUT_OF_MEMORY; goto done; }
    /* the new patch albedo: each material's change times its area share */
    memcpy(a->rho, b->rho, (size_t)n * 3 * sizeof(float));
    for (i = 0; i < n; ++i) {
        int changed = 0;
        for (q = p->mat_begin[i]; q < p->mat_begin[i + 1]; ++q)
            for (g = 0; g < d->change_count; ++g)
                if (d->changes[g].material == p->mat_id[q]) {
                    const float *old = b->scene->materials[p->mat_id[q]].albedo;
                    for (c = 0; c < 3; ++c) {
                        float v = a->rho[3 * (size_t)i + c] + p->mat_frac[q] * (d->changes[g].albedo[c] - old[c]);
                        a->rho[3 * (size_t)i + c] = v < 0.0f ? 0.0f : v;
                    }
                    changed = 1;
                }
        if (changed) {
            if (a->rho[3 * (size_t)i] != b->rho[3 * (size_t)i] || a->rho[3 * (size_t)i + 1] != b->rho[3 * (size_t)i + 1] ||
                a->rho[3 * (size_t)i + 2] != b->rho[3 * (size_t)i + 2])
                a->patch[k++] = i;
        }
    }
    a->k = k;
    if (k == 0) goto done;
    if (!rad__mul_size((size_t)n, k, &nk) || !rad__mul_size(k, k, &kk) || nk > ((size_t)-1) / 12u) {
        r = RAD_ERROR_LIMIT;
        goto done;
    }
    a->G = (float *)rad__calloc(&a->hooks, nk, 3 * sizeof(float));
    a->W = (double *)rad__calloc(&a->hooks, kk, 3 * sizeof(double));
    K = (double *)rad__calloc(&a->hooks, kk, sizeof(double));
    col = (float *)rad__calloc(&a->hooks, n, 3 * sizeof(float));
    fcol = (float *)rad__calloc(&a->hooks, n, 3 * sizeof(float));
    if (!a->G || !a->W || !K || !col || !fcol) { r = RAD_ERROR_OUT_OF_MEMORY; goto done; }
    if (kind == RAD_MATRIX_BC1 && b->F) {
        /* BC1: G = (I + S) F[:, P] Delta. Its error is S's error times F, where S[:, j] / rho_j
         * would multiply BC1's error of column j by Delta / rho_j (10 for a red wall painted
         * blue). One pass over the blocks for all k columns: O(n^2 k). */
        float *X = (float *)rad__calloc(&a->hooks, nk, 3 * sizeof(float));
        double *Y = (double *)rad__calloc(&a->hooks, nk, 3 * sizeof(double));
        if (!X || !Y) r = RAD_ERROR_OUT_OF_MEMORY;
        for (i = 0; !r && i < n; ++i)
            for (g = 0; g < k; ++g)
                for (c = 0; c < 3; ++c) X[(size_t)c * nk + (size_t)i * k + g] = b->F[(size_t)i * n + a->patch[g]];
        if (!r) rad__bc1_times(b, k, X, Y);
        for (c = 0; !r && c < 3; ++c)
            for (g = 0; g < k; ++g) {
                uint32_t j = a->patch[g];
                double delta = (double)a->rho[3 * (size_t)j + c] - b->rho[3 * (size_t)j + c];
                for (i = 0; i < n; ++i) {
                    size_t e = (size_t)c * nk + (size_t)i * k + g;
                    a->G[e] = (float)(((double)X[e] + Y[e]) * delta);
                }
            }
        rad__free(&a->hooks, X);
        rad__free(&a->hooks, Y);
    }
    /* G[:, g] = T F[:, j] Delta_j = S[:, j] Delta_j / rho_j, or (I + S) F[:, j] Delta_j at rho_j = 0 */
    for (g = 0; g < k && !r && !(kind == RAD_MATRIX_BC1 && b->F); ++g) {
        uint32_t j = a->patch[g];
        int zero = 0;
        rad__s_column(b, kind, j, col);
        for (c = 0; c < 3; ++c) zero |= b->rho[3 * (size_t)j + c] == 0.0f && a->rho[3 * (size_t)j + c] != 0.0f;
        if (zero) {
            /* (I + S) F[:, j]: the product through the stored S's reference multiply */
            rad_matrix m;
            double *y = (double *)rad__calloc(&a->hooks, n, 3 * sizeof(double));
            if (!b->F) r = RAD_ERROR_NO_MATRIX;
            else if (!y) r = RAD_ERROR_OUT_OF_MEMORY;
            for (i = 0; !r && i < n; ++i)
                for (c = 0; c < 3; ++c) fcol[3 * (size_t)i + c] = b->F[(size_t)i * n + j];
            if (!r) r = rad_bake_get_matrix(b, kind, &m);
            if (!r) r = rad_matrix_multiply_reference(&m, fcol, y);
            for (i = 0; !r && i < n; ++i)
                for (c = 0; c < 3; ++c)
                    if (b->rho[3 * (size_t)j + c] == 0.0f) col[3 * (size_t)i + c] = (float)(fcol[3 * (size_t)i + c] + y[3 * (size_t)i + c]);
            rad__free(&a->hooks, y);
        }
        for (c = 0; !r && c < 3; ++c) {
            double rho0 = b->rho[3 * (size_t)j + c], delta = (double)a->rho[3 * (size_t)j + c] - rho0;
            double scale = delta == 0.0 ? 0.0 : rho0 > 0.0 ? delta / rho0 : delta;
            for (i = 0; i < n; ++i) a->G[(size_t)c * nk + (size_t)i * k + g] = (float)(col[3 * (size_t)i + c] * scale);
        }
    }
    /* W = K^-1 with K = I - G[P, :], per channel */
    for (c = 0; c < 3 && !r; ++c) {
        double *W = a->W + (size_t)c * kk;
        for (g = 0; g < k; ++g)
            for (h = 0; h < k; ++h) {
                K[g * k + h] = (g == h) - (double)a->G[(size_t)c * nk + (size_t)a->patch[g] * k + h];
                W[g * k + h] = g == h;
            }
        r = rad__solve_d(&a->hooks, (uint32_t)k, K, (uint32_t)k, W);
        if (r == RAD_ERROR_NOT_CONVERGENT) break; /* the new albedo makes the series diverge */
    }
done:
    rad__free(&a->hooks, K);
    rad__free(&a->hooks, col);
    rad__free(&a->hooks, fcol);
    if (r) {
        rad_albedo_destroy(a);
        return r;
    }
    *out = a;
    return RAD_OK;
}

size_t rad_albedo_patch_count(const rad_albedo *a) { return a ? a->k : 0; }

size_t rad_albedo_bytes(const rad_albedo *a)
{
    return a ? 12u * (size_t)a->n * a->k + 24u * a->k * a->k + 16u * (size_t)a->n : 0;
}

rad_result rad_albedo_get_patch_albedo(const rad_albedo *a, float *rho, size_t count)
{
    if (!a || !rho) return RAD_ERROR_INVALID_ARGUMENT;
    if (count != 3 * (size_t)a->n) return RAD_ERROR_SIZE_MISMATCH;
    memcpy(rho, a->rho, count * sizeof(float));
    return RAD_OK;
}

typedef struct rad__albedo_job {
    const rad_albedo *a;
    const double *w; /* 3 x k: K^-1 z per channel */
    float *indirect;
} rad__albedo_job;

/* Rows [begin, end) of indirect += G w, every channel (rows are independent). */
static void rad__albedo_rows(void *ctx, size_t begin, size_t end)
{
    const rad__albedo_job *j = (const rad__albedo_job *)ctx;
    size_t i, g, k = j->a->k, nk = (size_t)j->a->n * k;
    int c;
    for (c = 0; c < 3; ++c) {
        const float *G = j->a->G + (size_t)c * nk;
        const double *w = j->w + (size_t)c * k;
        for (i = begin; i < end; ++i) {
            const float *row = G + i * k;
            double s0 = 0.0, s1 = 0.0;
            for (g = 0; g + 2 <= k; g += 2) {
                s0 += row[g] * w[g];
                s1 += row[g + 1] * w[g + 1];
            }
            if (g < k) s0 += row[g] * w[g];
            j->indirect[3 * i + (size_t)c] += (float)(s0 + s1);
        }
    }
}

rad_result rad_albedo_apply(const rad_albedo *a, const float *direct, size_t direct_count, float *indirect,
                            size_t indirect_count)
{
    size_t g, h, k;
    double *zw;
    rad__albedo_job job;
    int c;
    if (!a || !direct || !indirect) return RAD_ERROR_INVALID_ARGUMENT;
    if (direct_count != 3 * (size_t)a->n || indirect_count != 3 * (size_t)a->n) return RAD_ERROR_SIZE_MISMATCH;
    k = a->k;
    if (k == 0) return RAD_OK;
    zw = (double *)rad__calloc(&a->hooks, 4 * k, sizeof(double)); /* z (k), then w (3 k) */
    if (!zw) return RAD_ERROR_OUT_OF_MEMORY;
    for (c = 0; c < 3; ++c) {
        const double *W = a->W + (size_t)c * k * k;
        double *w = zw + k + (size_t)c * k;
        for (g = 0; g < k; ++g) zw[g] = (double)direct[3 * (size_t)a->patch[g] + c] + indirect[3 * (size_t)a->patch[g] + c];
        for (g = 0; g < k; ++g) {
            double s = 0.0;
            for (h = 0; h < k; ++h) s += W[g * k + h] * zw[h];
            w[g] = s;
        }
    }
    job.a = a;
    job.w = zw + k;
    job.indirect = indirect;
    /* the n x k product through the caller's parallel_for: the same result for any thread count */
    rad__parallel_for(&a->hooks, rad__albedo_rows, &job, a->n);
    rad__free(&a->hooks, zw);
    return RAD_OK;
}
