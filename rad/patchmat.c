/* patchmat.c - which materials each patch's surface is made of, with their area fractions:
 * what a runtime albedo change of a material does to a patch (rad/albedo.c). Taken from the
 * clipped pieces, whose areas also weight the patch's albedo (rad/voxel.c). */
#include "internal.h"

#include <math.h>
#include <string.h>

/* Area of piece q (a convex planar polygon). */
static double rad__piece_area(const rad__patches *p, uint32_t q)
{
    uint32_t v0 = p->piece_vbegin[q], v1 = p->piece_vbegin[q + 1], v;
    const float *a = p->piece_verts + 3 * (size_t)v0;
    double cx = 0.0, cy = 0.0, cz = 0.0;
    for (v = v0 + 1; v + 1 < v1; ++v) {
        const float *b = p->piece_verts + 3 * (size_t)v, *c = b + 3;
        double u[3], w[3];
        int k;
        for (k = 0; k < 3; ++k) {
            u[k] = (double)b[k] - a[k];
            w[k] = (double)c[k] - a[k];
        }
        cx += u[1] * w[2] - u[2] * w[1];
        cy += u[2] * w[0] - u[0] * w[2];
        cz += u[0] * w[1] - u[1] * w[0];
    }
    return 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
}

rad_result rad__patch_materials(const rad_hooks *hooks, const rad_scene *s, rad__patches *p)
{
    uint32_t i, q, pairs = 0, cap = p->piece_count ? p->piece_count : 1;
    rad__free(hooks, p->mat_begin);
    rad__free(hooks, p->mat_id);
    rad__free(hooks, p->mat_frac);
    p->mat_begin = (uint32_t *)rad__calloc(hooks, (size_t)p->n + 1, sizeof(uint32_t));
    p->mat_id = (uint32_t *)rad__calloc(hooks, cap, sizeof(uint32_t));
    p->mat_frac = (float *)rad__calloc(hooks, cap, sizeof(float));
    if (!p->mat_begin || !p->mat_id || !p->mat_frac) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < p->n; ++i) {
        uint32_t first = pairs, k;
        double total = 0.0;
        p->mat_begin[i] = pairs;
        for (q = p->piece_begin[i]; q < p->piece_begin[i + 1]; ++q) {
            uint32_t m = s->tri_material[p->piece_tri[q]];
            double a = rad__piece_area(p, q);
            total += a;
            for (k = first; k < pairs && p->mat_id[k] != m; ++k) {}
            if (k == pairs) {
                p->mat_id[pairs] = m;
                p->mat_frac[pairs++] = 0.0f;
            }
            p->mat_frac[k] += (float)a; /* areas for now, fractions below */
        }
        /* The per-material areas were summed in float: the fractions take the sum of those
         * sums as the whole, so they add up to 1 to float rounding whatever the piece count
         * (against the double total a patch of thousands of pieces was 1.2e-4 off). */
        total = 0.0;
        for (k = first; k < pairs; ++k) total += p->mat_frac[k];
        for (k = first; k < pairs; ++k) {
            float f = total > 0.0 ? (float)(p->mat_frac[k] / total) : 1.0f / (float)(pairs - first);
            p->mat_frac[k] = f > 1.0f ? 1.0f : f;
        }
    }
    p->mat_begin[p->n] = pairs;
    return RAD_OK;
}
