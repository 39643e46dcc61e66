/* compare.c - see compare.h. */
#include "compare.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int cmp_masked(const rad_compare_desc *d, const float *b)
{
    if (d->mask_zero && b[0] == 0.0f && b[1] == 0.0f && b[2] == 0.0f) return 1;
    return d->mask_above > 0.0 && (b[0] > d->mask_above || b[1] > d->mask_above || b[2] > d->mask_above);
}

rad_result rad_compare_images(int w, int h, const float *a, const float *b, const float *var_b,
                              const rad_compare_desc *desc, rad_compare_result *out, float *diff)
{
    rad_compare_desc def;
    size_t n, p;
    double d2[3] = {0, 0, 0}, b2[3] = {0, 0, 0}, sd = 0.0, sb = 0.0, sv = 0.0, nb = 0.0, rel = 0.0;
    double td2, tb2;
    int c;
    if (!a || !b || !out || w <= 0 || h <= 0 || (size_t)w > ((size_t)-1) / 12 / (size_t)h)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (!desc) {
        memset(&def, 0, sizeof def);
        desc = &def;
    }
    memset(out, 0, sizeof *out);
    n = (size_t)w * (size_t)h;
    /* First pass: the default threshold needs the mean |b| of the compared pixels. */
    for (p = 0; p < n; ++p) {
        const float *pb = b + 3 * p;
        if (cmp_masked(desc, pb)) continue;
        nb += sqrt((double)pb[0] * pb[0] + (double)pb[1] * pb[1] + (double)pb[2] * pb[2]);
        out->pixels++;
    }
    out->eps = desc->eps > 0.0 ? desc->eps : out->pixels ? 0.01 * nb / (double)out->pixels : 0.0;
    for (p = 0; p < n; ++p) {
        const float *pa = a + 3 * p, *pb = b + 3 * p;
        double e2 = 0.0, bn2 = 0.0, s = 0.0, en, bn;
        if (cmp_masked(desc, pb)) {
            if (diff) diff[p] = 0.0f;
            continue;
        }
        for (c = 0; c < 3; ++c) {
            double e = (double)pa[c] - pb[c];
            e2 += e * e;
            bn2 += (double)pb[c] * pb[c];
            d2[c] += e * e;
            b2[c] += (double)pb[c] * pb[c];
            s += e;
            sb += pb[c];
            if (fabs(e) > out->max_abs) out->max_abs = fabs(e);
            if (var_b) sv += var_b[3 * p + c];
        }
        sd += s;
        en = sqrt(e2);
        bn = sqrt(bn2);
        if (bn > out->eps) {
            rel += en / bn;
            out->pixels_rel++;
        }
        if (diff) {
            double den = bn > out->eps ? bn : out->eps;
            double v = den > 0.0 ? en / den : (en > 0.0 ? HUGE_VAL : 0.0);
            diff[p] = (float)(s < 0.0 ? -v : v);
        }
    }
    td2 = d2[0] + d2[1] + d2[2];
    tb2 = b2[0] + b2[1] + b2[2];
    for (c = 0; c < 3; ++c)
        out->rel_rms_channel[c] = b2[c] > 0.0 ? sqrt(d2[c] / b2[c]) : d2[c] > 0.0 ? HUGE_VAL : 0.0;
    out->rel_rms = tb2 > 0.0 ? sqrt(td2 / tb2) : td2 > 0.0 ? HUGE_VAL : 0.0;
    out->mean_rel = out->pixels_rel ? rel / (double)out->pixels_rel : 0.0;
    out->bias = sb > 0.0 ? sd / sb : 0.0;
    out->noise_rel = var_b && tb2 > 0.0 ? sqrt(sv / tb2) : 0.0;
    out->rel_rms_denoised = out->rel_rms;
    if (var_b && tb2 > 0.0) out->rel_rms_denoised = td2 > sv ? sqrt((td2 - sv) / tb2) : 0.0;
    return RAD_OK;
}

double rad_compare_rel_rms(const float *a, const float *ref, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        double d = (double)a[i] - ref[i];
        num += d * d;
        den += (double)ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}
