/* synthetic.c - `rad bench --synthetic N`: a transfer matrix of N patches with a known
 * structure, for sizes no bake is made for. Built here as plain arrays; compressed through the
 * public API (rad_compressed_matrix_create, rad.h) exactly as a bake's S would be. */
#include "bench_int.h"

#include <stdlib.h>
#include <string.h>

void bench_synth_free(bench_synth *sy)
{
    int c;
    free(sy->patches);
    free(sy->F);
    free(sy->rho);
    for (c = 0; c < 3; ++c) free(sy->S[c]);
    free(sy->neumann);
    memset(sy, 0, sizeof *sy);
}

/* A room of 6 walls (unit cube) split into N patches, face by face in raster order:
 *   F_ij = A_j cos_i cos_j / (pi r^2 + A_j) between patches on different walls (0 on the same
 *          wall: coplanar), scaled so the largest row sum is 0.9;
 *   rho   per wall (red left, green right, grey floor, white others): channel-correlated;
 *   S_c   = F diag(rho_c) + beta_c u v_c^T, with u_i = sum_j F_ij, v_cj = A_j rho_jc / A,
 *           beta_c = lambda_c / (1 - lambda_c), lambda_c = sum_j v_cj u_j: the first bounce
 *           exactly plus a smooth rank-one multi-bounce term (uniform-room approximation).
 * Smooth, distance-decaying, non-negative, block-structured by wall, O(N^2) to build. S is
 * NOT (I - F diag rho)^-1 - I: float/BC1 rows are compared with this S in double, naive rows
 * with the infinite-bounce solution of F (Neumann series in double). */
rad_result bench_synth_build(const rad_hooks *hooks, uint32_t n, bench_synth *out)
{
    static const float albedo[6][3] = {{0.62f, 0.10f, 0.09f}, {0.12f, 0.50f, 0.10f}, {0.40f, 0.36f, 0.30f},
                                       {0.60f, 0.60f, 0.58f}, {0.60f, 0.60f, 0.58f}, {0.60f, 0.60f, 0.58f}};
    rad_patch *p;
    uint32_t i, j, f, c;
    size_t nn = (size_t)n * n;
    double *u, atot = 0.0, maxrow = 0.0, lam[3] = {0, 0, 0};
    memset(out, 0, sizeof *out);
    out->n = n;
    out->hooks = *hooks;
    p = out->patches = (rad_patch *)calloc(n, sizeof *p);
    out->rho = (float *)calloc(n, 3 * sizeof(float));
    out->F = (float *)calloc(nn, sizeof(float));
    for (c = 0; c < 3; ++c) out->S[c] = (float *)calloc(nn, sizeof(float));
    u = (double *)calloc(n, sizeof(double));
    out->neumann = (double *)calloc((size_t)n * 3, sizeof(double));
    if (!p || !out->rho || !out->F || !out->S[0] || !out->S[1] || !out->S[2] || !u || !out->neumann) {
        free(u);
        bench_synth_free(out);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    /* patches: wall f gets n/6 (+1 for the first n%6), on a g x g grid of its unit square */
    for (f = 0, i = 0; f < 6; ++f) {
        uint32_t cnt = n / 6 + (f < n % 6 ? 1u : 0u), g = 1, k, axis = f / 2;
        float sign = (f % 2) ? -1.0f : 1.0f, plane = (f % 2) ? 1.0f : 0.0f;
        while (g * g < cnt) g++;
        for (k = 0; k < cnt; ++k, ++i) {
            float s = ((float)(k % g) + 0.5f) / (float)g, t = ((float)(k / g) + 0.5f) / (float)g;
            float *pp = p[i].position, *nn3 = p[i].normal;
            pp[axis] = plane;
            pp[(axis + 1) % 3] = s;
            pp[(axis + 2) % 3] = t;
            nn3[0] = nn3[1] = nn3[2] = 0.0f;
            nn3[axis] = sign; /* inward */
            p[i].area = 1.0f / (float)(g * g);
            p[i].axis = 2 * axis + (sign < 0 ? 1 : 0);
            for (c = 0; c < 3; ++c) p[i].albedo[c] = out->rho[3 * (size_t)i + c] = albedo[f][c];
            atot += p[i].area;
        }
    }
    for (i = 0; i < n; ++i) {
        const float *pi = p[i].position, *ni = p[i].normal;
        float *row = out->F + (size_t)i * n;
        double s = 0.0;
        for (j = 0; j < n; ++j) {
            const float *pj = p[j].position, *nj = p[j].normal;
            float d[3], r2, ci, cj;
            if (p[i].axis == p[j].axis) continue;
            d[0] = pj[0] - pi[0];
            d[1] = pj[1] - pi[1];
            d[2] = pj[2] - pi[2];
            r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            ci = (ni[0] * d[0] + ni[1] * d[1] + ni[2] * d[2]);
            cj = -(nj[0] * d[0] + nj[1] * d[1] + nj[2] * d[2]);
            if (ci <= 0.0f || cj <= 0.0f) continue;
            row[j] = p[j].area * (ci * cj / r2) / (3.14159265f * r2 + p[j].area);
            s += row[j];
        }
        if (s > maxrow) maxrow = s;
    }
    for (i = 0; i < n; ++i) {
        float *row = out->F + (size_t)i * n;
        double s = 0.0;
        for (j = 0; j < n; ++j) {
            row[j] = (float)(row[j] * (0.9 / maxrow));
            s += row[j];
        }
        u[i] = s;
    }
    for (c = 0; c < 3; ++c) {
        for (j = 0; j < n; ++j) lam[c] += p[j].area * out->rho[3 * (size_t)j + c] / atot * u[j];
    }
    for (c = 0; c < 3; ++c) {
        double beta = lam[c] / (1.0 - lam[c]);
        for (i = 0; i < n; ++i) {
            const float *frow = out->F + (size_t)i * n;
            float *srow = out->S[c] + (size_t)i * n;
            for (j = 0; j < n; ++j)
                srow[j] = (float)((double)frow[j] * out->rho[3 * (size_t)j + c] +
                                  beta * u[i] * p[j].area * out->rho[3 * (size_t)j + c] / atot);
        }
    }
    free(u);
    return RAD_OK;
}

/* As rad_bake_get_matrix gives them for a bake: F with rho (8 bounces, an exact S has none to
 * match) and the float RGB S. */
void bench_synth_views(const bench_synth *sy, rad_matrix *fm, rad_matrix *sm)
{
    if (fm) {
        memset(fm, 0, sizeof *fm);
        fm->kind = RAD_MATRIX_FORM_FACTORS_F32;
        fm->n = sy->n;
        fm->f = sy->F;
        fm->rho = sy->rho;
        fm->bounces = 8;
    }
    if (sm) {
        memset(sm, 0, sizeof *sm);
        sm->kind = RAD_MATRIX_RGB_F32;
        sm->n = sy->n;
        sm->rgb[0] = sy->S[0];
        sm->rgb[1] = sy->S[1];
        sm->rgb[2] = sy->S[2];
    }
}

/* Direct light for the synthetic room: a warm ceiling lamp, falling off with distance. */
void bench_synth_direct(const bench_synth *sy, float *direct)
{
    uint32_t i;
    for (i = 0; i < sy->n; ++i) {
        const float *q = sy->patches[i].position;
        float d2 = (q[0] - 0.5f) * (q[0] - 0.5f) + (q[1] - 0.95f) * (q[1] - 0.95f) + (q[2] - 0.5f) * (q[2] - 0.5f);
        float e = 1.0f / (0.05f + d2);
        direct[3 * (size_t)i] = e;
        direct[3 * (size_t)i + 1] = 0.8f * e;
        direct[3 * (size_t)i + 2] = 0.6f * e;
    }
}

/* y = sum_{i>=1} (F diag rho)^i x in double, until the terms stop mattering. */
void bench_neumann_solve(const bench_synth *sy, const float *x, double *y)
{
    uint32_t n = sy->n, i, j, it;
    double *t = (double *)calloc((size_t)n * 3, sizeof(double)), *u = (double *)calloc((size_t)n * 3, sizeof(double));
    int c;
    if (!t || !u) {
        free(t);
        free(u);
        return;
    }
    for (i = 0; i < 3 * n; ++i) t[i] = x[i], y[i] = 0.0;
    for (it = 0; it < 500; ++it) {
        double tn = 0.0, yn = 0.0;
        for (j = 0; j < n; ++j)
            for (c = 0; c < 3; ++c) u[3 * (size_t)j + c] = sy->rho[3 * (size_t)j + c] * t[3 * (size_t)j + c];
        for (i = 0; i < n; ++i) {
            const float *row = sy->F + (size_t)i * n;
            double s0 = 0, s1 = 0, s2 = 0;
            for (j = 0; j < n; ++j) {
                double f = row[j];
                s0 += f * u[3 * (size_t)j];
                s1 += f * u[3 * (size_t)j + 1];
                s2 += f * u[3 * (size_t)j + 2];
            }
            t[3 * (size_t)i] = s0;
            t[3 * (size_t)i + 1] = s1;
            t[3 * (size_t)i + 2] = s2;
        }
        for (i = 0; i < 3 * n; ++i) {
            y[i] += t[i];
            tn += t[i] * t[i];
            yn += y[i] * y[i];
        }
        if (tn <= 1e-28 * yn) break;
    }
    free(t);
    free(u);
}

/* In process: compress the synthetic S one way (the patches give CURVE/SKETCH their order). */
int bench_synth_compress(bench_synth *sy, const bench_setting *set, bench_bc1 *out)
{
    rad_compressed_matrix_desc cd;
    rad_compressed_matrix *cm = NULL;
    rad_bake_info ci;
    rad_matrix m;
    bench_bc1_header h;
    double t0, secs, rss0 = bench_current_rss_kb();
    rad_result r;
    memset(&cd, 0, sizeof cd);
    bench_synth_views(sy, NULL, &cd.source);
    cd.patches = sy->patches;
    bench_setting_desc(set, &cd.compress);
    cd.hooks = sy->hooks;
    t0 = bench_now_s();
    r = rad_compressed_matrix_create(&cd, &cm);
    secs = bench_now_s() - t0;
    if (r) {
        bench_sfmt(out->reason, sizeof out->reason, "compress: %s", rad_result_string(r));
        return 0;
    }
    rad_compressed_matrix_get_info(cm, &ci);
    rad_compressed_matrix_get_matrix(cm, &m);
    bench_bc1_header_from(&h, &m, &ci, secs, bench_peak_rss_kb(), bench_current_rss_kb() - rss0);
    out->blocks = (uint8_t *)malloc(m.block_bytes);
    out->perm = (uint32_t *)malloc((size_t)m.n * sizeof(uint32_t));
    out->row_scale = m.row_scale ? (float *)malloc((size_t)m.n * 3 * sizeof(float)) : NULL;
    out->outliers = (rad_outlier *)malloc((m.outlier_count ? m.outlier_count : 1) * sizeof(rad_outlier));
    if (!out->blocks || !out->perm || !out->outliers || (m.row_scale && !out->row_scale)) {
        bench_bc1_free(out);
        rad_compressed_matrix_destroy(cm);
        bench_sfmt(out->reason, sizeof out->reason, "out of memory");
        return 0;
    }
    memcpy(out->blocks, m.blocks, m.block_bytes);
    memcpy(out->perm, m.perm, (size_t)m.n * sizeof(uint32_t));
    if (m.row_scale) memcpy(out->row_scale, m.row_scale, (size_t)m.n * 3 * sizeof(float));
    memcpy(out->outliers, m.outliers, m.outlier_count * sizeof(rad_outlier));
    rad_compressed_matrix_destroy(cm);
    bench_bc1_view(out, &h);
    return 1;
}
