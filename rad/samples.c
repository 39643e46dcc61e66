/* samples.c - the form-factor and direct-light sample points of the patches (voxel.c calls
 * rad__patch_samples once to count and once to fill). */
#include "voxel.h"

#include <math.h>

/* ------------------------------------------------------------ samples */
/* Sample points of one piece: k ~ spp * (piece share of the patch area), >= 1. k == 1: the
 * centroid; otherwise each fan triangle is split into m*m congruent sub-triangles with
 * m = round(sqrt(k * fan share)) >= 1, one sample at each centroid. The sample areas are the
 * piece area split in proportion, so they sum to it. Returns the count; writes when pos. */
static uint32_t rad__piece_samples(const float *pv, uint32_t nv, double area, double patch_area,
                                   uint32_t spp, const float *nrm, float *pos, float *snrm,
                                   float *sarea)
{
    double kd = patch_area > 0.0 ? (double)spp * area / patch_area : 1.0;
    double v[RAD__PIECE_MAXV][3], fa[RAD__PIECE_MAXV], G = 0.0, kept;
    uint32_t k = kd < 1.5 ? 1u : (uint32_t)(kd + 0.5), f, count = 0, i;
    for (i = 0; i < nv && i < RAD__PIECE_MAXV; ++i) {
        v[i][0] = pv[3 * i];
        v[i][1] = pv[3 * i + 1];
        v[i][2] = pv[3 * i + 2];
    }
    for (f = 1; f + 1 < nv; ++f) {
        double e1[3], e2[3], c[3];
        int q;
        for (q = 0; q < 3; ++q) {
            e1[q] = v[f][q] - v[0][q];
            e2[q] = v[f + 1][q] - v[0][q];
        }
        c[0] = e1[1] * e2[2] - e1[2] * e2[1];
        c[1] = e1[2] * e2[0] - e1[0] * e2[2];
        c[2] = e1[0] * e2[1] - e1[1] * e2[0];
        fa[f] = 0.5 * sqrt(RAD__DOT(c, c));
        G += fa[f];
    }
    /* fans from collinear vertices (a vertex on a cutting plane) get no sample */
    for (f = 1, kept = 0.0; f + 1 < nv; ++f) {
        if (!(fa[f] > 1e-9 * G)) fa[f] = 0.0;
        kept += fa[f];
    }
    G = kept;
    if (k == 1 || !(G > 0.0)) {
        if (pos) {
            double cen[3];
            rad__poly_area((const double(*)[3])v, (int)nv, cen);
            for (i = 0; i < 3; ++i) {
                pos[i] = (float)cen[i];
                snrm[i] = nrm[i];
            }
            sarea[0] = (float)area;
        }
        return 1;
    }
    for (f = 1; f + 1 < nv; ++f) {
        double share = fa[f] / G, mm = floor(sqrt((double)k * share) + 0.5), e1[3], e2[3], sa;
        uint32_t m = mm < 1.0 ? 1u : (uint32_t)mm, a, b;
        if (fa[f] == 0.0) continue;
        if (!pos) {
            count += m * m;
            continue;
        }
        for (i = 0; i < 3; ++i) {
            e1[i] = (v[f][i] - v[0][i]) / m;
            e2[i] = (v[f + 1][i] - v[0][i]) / m;
        }
        sa = area * share / ((double)m * m);
        for (a = 0; a < m; ++a) {
            for (b = 0; a + b < m; ++b) {
                int up;
                for (up = 0; up < 2; ++up) {
                    double oa = up ? 2.0 / 3.0 : 1.0 / 3.0;
                    if (up && a + b + 2 > m) continue; /* inverted triangles: a + b <= m - 2 */
                    for (i = 0; i < 3; ++i) {
                        pos[3 * count + i] = (float)(v[0][i] + (a + oa) * e1[i] + (b + oa) * e2[i]);
                        snrm[3 * count + i] = nrm[i];
                    }
                    sarea[count] = (float)sa;
                    count++;
                }
            }
        }
    }
    return count;
}

/* Samples of one patch. Pieces worth at least half a sample (spp * area / A >= 0.5) are
 * sampled on their own; smaller ones are pooled in order, one sample per sample's worth of
 * area at the centroid of the piece that completes it, carrying the pooled area. So a patch
 * made of hundreds of slivers (a finely meshed model) still gets about spp samples, and the
 * sample areas still sum to the patch area. Returns the count; writes when pos. */
uint32_t rad__patch_samples(const rad__patches *P, const double *parea, uint32_t i, uint32_t spp,
                                   float *pos, float *snrm, float *sarea)
{
    double A = 0.0, acc_a = 0.0, acc_k = 0.0;
    uint32_t j, count = 0, last = UINT32_MAX;
    for (j = P->piece_begin[i]; j < P->piece_begin[i + 1]; ++j) A += parea[j];
    for (j = P->piece_begin[i]; j < P->piece_begin[i + 1]; ++j) {
        uint32_t v0 = P->piece_vbegin[j], nv = P->piece_vbegin[j + 1] - v0;
        double kd = A > 0.0 ? (double)spp * parea[j] / A : 1.0;
        if (kd >= 0.5) {
            count += rad__piece_samples(P->piece_verts + 3 * (size_t)v0, nv, parea[j], A, spp,
                                        P->piece_nrm + 3 * (size_t)j, pos ? pos + 3 * (size_t)count : NULL,
                                        pos ? snrm + 3 * (size_t)count : NULL, pos ? sarea + count : NULL);
            continue;
        }
        acc_a += parea[j];
        acc_k += kd;
        last = j;
        if (acc_k >= 1.0) {
            count += rad__piece_samples(P->piece_verts + 3 * (size_t)v0, nv, acc_a, acc_a, 1,
                                        P->piece_nrm + 3 * (size_t)j, pos ? pos + 3 * (size_t)count : NULL,
                                        pos ? snrm + 3 * (size_t)count : NULL, pos ? sarea + count : NULL);
            acc_a = acc_k = 0.0;
            last = UINT32_MAX;
        }
    }
    if (last != UINT32_MAX && acc_a > 0.0) {
        uint32_t v0 = P->piece_vbegin[last], nv = P->piece_vbegin[last + 1] - v0;
        count += rad__piece_samples(P->piece_verts + 3 * (size_t)v0, nv, acc_a, acc_a, 1,
                                    P->piece_nrm + 3 * (size_t)last, pos ? pos + 3 * (size_t)count : NULL,
                                    pos ? snrm + 3 * (size_t)count : NULL, pos ? sarea + count : NULL);
    }
    return count;
}
