/* viewfactor.c - form factor between two triangle sets of the original scene (no voxels):
 * the reference the voxel patches are checked against, and `rad viewfactor`. */
#include "internal.h"

#include <math.h>
#include <string.h>

/* Sub-triangle q (0 <= q < k*k) of the regular k-subdivision of triangle (a, b, c). */
static void rad__subtri(const float *v, uint32_t k, uint32_t q, double out[9])
{
    /* Row i holds 2*(k-i)-1 sub-triangles: k-i "up" and k-i-1 "down". */
    uint32_t i = 0, j, up;
    double p[3][2];
    int m, c;
    while (q >= 2 * (k - i) - 1) {
        q -= 2 * (k - i) - 1;
        i++;
    }
    up = q % 2 == 0;
    j = q / 2;
    if (up) {
        p[0][0] = i; p[0][1] = j;
        p[1][0] = i + 1; p[1][1] = j;
        p[2][0] = i; p[2][1] = j + 1;
    } else {
        p[0][0] = i + 1; p[0][1] = j;
        p[1][0] = i + 1; p[1][1] = j + 1;
        p[2][0] = i; p[2][1] = j + 1;
    }
    for (m = 0; m < 3; ++m) {
        double s = p[m][0] / k, t = p[m][1] / k;
        for (c = 0; c < 3; ++c)
            out[3 * m + c] = v[c] + s * ((double)v[3 + c] - v[c]) + t * ((double)v[6 + c] - v[c]);
    }
}

typedef struct rad__vf_piece {
    double v[9];
    float centroid[3];
} rad__vf_piece;

typedef struct rad__vf_ctx {
    const rad_scene *scene;
    rad_visibility_callback vis;
    const float *spos, *snrm, *sarea; /* from samples */
    const rad__vf_piece *pieces;
    size_t piece_count;
    double *sample_f;                 /* per sample: area * point form factor */
} rad__vf_ctx;

static void rad__vf_task(void *vctx, size_t begin, size_t end)
{
    const rad__vf_ctx *ctx = (const rad__vf_ctx *)vctx;
    float from[3 * 128], to[3 * 128];
    double w[128];
    uint8_t blocked[128];
    size_t s;
    for (s = begin; s < end; ++s) {
        double x[3], nx[3], acc = 0.0;
        size_t q, cnt = 0, i;
        int k;
        for (k = 0; k < 3; ++k) {
            x[k] = ctx->spos[3 * s + k];
            nx[k] = ctx->snrm[3 * s + k];
        }
        for (q = 0; q <= ctx->piece_count; ++q) {
            if (q < ctx->piece_count) {
                double f = fabs(rad__ff_point_polygon(x, nx, ctx->pieces[q].v, 3));
                if (!(f > 0.0)) continue;
                if (!ctx->vis.occluded) {
                    acc += f;
                    continue;
                }
                memcpy(from + 3 * cnt, ctx->spos + 3 * s, 3 * sizeof(float));
                memcpy(to + 3 * cnt, ctx->pieces[q].centroid, 3 * sizeof(float));
                w[cnt++] = f;
                if (cnt < 128) continue;
            }
            if (cnt) {
                ctx->vis.occluded(ctx->vis.user, cnt, from, to, blocked);
                for (i = 0; i < cnt; ++i)
                    if (!blocked[i]) acc += w[i];
                cnt = 0;
            }
        }
        ctx->sample_f[s] = acc * ctx->sarea[s];
    }
}

rad_result rad_scene_view_factor(const rad_scene *sc, const rad_view_factor_desc *d, double *F)
{
    double afrom = 0.0, ato = 0.0, total = 0.0;
    uint32_t t, nsamp = 0, npieces = 0, target_s, target_p;
    float *spos = NULL, *snrm = NULL, *sarea = NULL;
    rad__vf_piece *pieces = NULL;
    double *sf = NULL;
    rad__vf_ctx ctx;
    rad_result r = RAD_OK;
    if (!sc || !d || !F || !d->from_mask || !d->to_mask) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->samples > (1u << 24) || d->to_pieces > (1u << 20)) return RAD_ERROR_INVALID_ARGUMENT;
    *F = 0.0;
    target_s = d->samples ? d->samples : 4096;
    target_p = d->to_pieces ? d->to_pieces : 1024;
    for (t = 0; t < sc->tri_count; ++t) {
        uint32_t src = sc->tri_source[t];
        if (d->from_mask[src]) afrom += sc->tri_areas[t];
        if (d->to_mask[src]) ato += sc->tri_areas[t];
    }
    if (!(afrom > 0.0) || !(ato > 0.0)) return RAD_ERROR_EMPTY_SCENE;
    /* Pass 1 counts, pass 2 fills: k*k sub-triangles per triangle, k from its area share. */
    {
        int pass;
        for (pass = 0; pass < 2; ++pass) {
            uint32_t si = 0, pi = 0;
            for (t = 0; t < sc->tri_count; ++t) {
                uint32_t src = sc->tri_source[t], k, q;
                const float *v = sc->tri_verts + 9 * (size_t)t;
                if (d->from_mask[src]) {
                    k = (uint32_t)ceil(sqrt(target_s * (double)sc->tri_areas[t] / afrom));
                    if (k < 1) k = 1;
                    if (k > 2048) k = 2048;
                    if (pass == 1)
                        for (q = 0; q < k * k; ++q) {
                            double tv[9];
                            int c;
                            rad__subtri(v, k, q, tv);
                            for (c = 0; c < 3; ++c) {
                                spos[3 * (si + q) + c] = (float)((tv[c] + tv[3 + c] + tv[6 + c]) / 3.0);
                                snrm[3 * (si + q) + c] = sc->tri_normals[3 * (size_t)t + c];
                            }
                            sarea[si + q] = sc->tri_areas[t] / (float)(k * k);
                        }
                    si += k * k;
                }
                if (d->to_mask[src]) {
                    k = (uint32_t)ceil(sqrt(target_p * (double)sc->tri_areas[t] / ato));
                    if (k < 1) k = 1;
                    if (k > 1024) k = 1024;
                    if (pass == 1)
                        for (q = 0; q < k * k; ++q) {
                            rad__vf_piece *p = &pieces[pi + q];
                            int c;
                            rad__subtri(v, k, q, p->v);
                            for (c = 0; c < 3; ++c)
                                p->centroid[c] = (float)((p->v[c] + p->v[3 + c] + p->v[6 + c]) / 3.0);
                        }
                    pi += k * k;
                }
                if (si > (1u << 26) || pi > (1u << 24)) return RAD_ERROR_LIMIT;
            }
            if (pass == 0) {
                nsamp = si;
                npieces = pi;
                spos = (float *)rad__calloc(&sc->hooks, nsamp, 3 * sizeof(float));
                snrm = (float *)rad__calloc(&sc->hooks, nsamp, 3 * sizeof(float));
                sarea = (float *)rad__calloc(&sc->hooks, nsamp, sizeof(float));
                sf = (double *)rad__calloc(&sc->hooks, nsamp, sizeof(double));
                pieces = (rad__vf_piece *)rad__calloc(&sc->hooks, npieces, sizeof(rad__vf_piece));
                if (!spos || !snrm || !sarea || !sf || !pieces) {
                    r = RAD_ERROR_OUT_OF_MEMORY;
                    goto done;
                }
            }
        }
    }
    memset(&ctx, 0, sizeof ctx);
    ctx.scene = sc;
    if (d->visibility == RAD_VISIBILITY_CUSTOM) {
        if (!d->custom_visibility.occluded) { r = RAD_ERROR_INVALID_ARGUMENT; goto done; }
        ctx.vis = d->custom_visibility;
    } else if (d->visibility == RAD_VISIBILITY_DEFAULT || d->visibility == RAD_VISIBILITY_BVH) {
        ctx.vis.occluded = rad__bvh_segments_occluded;
        ctx.vis.user = (void *)sc->bvh;
    } else if (d->visibility != RAD_VISIBILITY_NONE) {
        r = RAD_ERROR_INVALID_ARGUMENT;
        goto done;
    }
    ctx.spos = spos;
    ctx.snrm = snrm;
    ctx.sarea = sarea;
    ctx.pieces = pieces;
    ctx.piece_count = npieces;
    ctx.sample_f = sf;
    rad__parallel_for(&sc->hooks, rad__vf_task, &ctx, nsamp);
    for (t = 0; t < nsamp; ++t) total += sf[t];
    *F = total / afrom;
done:
    rad__free(&sc->hooks, spos);
    rad__free(&sc->hooks, snrm);
    rad__free(&sc->hooks, sarea);
    rad__free(&sc->hooks, sf);
    rad__free(&sc->hooks, pieces);
    return r;
}
