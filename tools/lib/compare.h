/* compare.h - image error measures for `rad compare`: a render A against a reference B.
 *
 * Over the compared pixels p and channels c (|v| is a pixel's RGB Euclidean norm):
 *   rel_rms      sqrt(sum (a - b)^2 / sum b^2)
 *   mean_rel     mean over pixels with |b| > eps of |a - b| / |b|
 *   bias         sum (a - b) / sum b            (A brighter overall: > 0)
 *   max_abs      max |a - b| over pixels and channels
 * With the reference's per-pixel variance (rad reference --variance), also
 *   noise_rel    sqrt(sum var_b / sum b^2): what B's own noise adds to rel_rms, and
 *   rel_rms_denoised  sqrt(max(0, sum (a - b)^2 - sum var_b) / sum b^2), since for A
 *                independent of B, E sum (a - b)^2 = sum (a - E b)^2 + sum var_b. */
#ifndef RAD_TOOLS_COMPARE_H
#define RAD_TOOLS_COMPARE_H
#include "rad.h"

typedef struct rad_compare_desc {
    double eps;      /* > 0: |b| threshold of mean_rel (absolute); <= 0: 1% of the mean |b| */
    int mask_zero;   /* leave out pixels where B is 0 in all three channels (background) */
    double mask_above; /* > 0: leave out pixels where a channel of B exceeds it (light sources,
                          whose edge pixels weigh more in sum b^2 than the rest of the image) */
} rad_compare_desc;

typedef struct rad_compare_result {
    double rel_rms, rel_rms_channel[3];
    double mean_rel;
    double bias;
    double max_abs;
    double eps;              /* the threshold used */
    size_t pixels;           /* compared (after the mask) */
    size_t pixels_rel;       /* of those, with |b| > eps */
    double noise_rel, rel_rms_denoised; /* 0 and rel_rms without a variance */
} rad_compare_result;

/* a, b: 3*w*h linear RGB; var_b: 3*w*h or NULL; desc NULL = defaults. diff (optional, w*h):
 * per pixel the signed relative error, sign(sum_c (a - b)) * |a - b| / max(|b|, eps), 0 for
 * masked pixels. RAD_ERROR_INVALID_ARGUMENT on NULL images or bad sizes. */
/* sqrt(sum (a - ref)^2 / sum ref^2) over n floats (sqrt(sum (a - ref)^2) when ref is all 0),
 * in double: the relative RMS every tool reports between two results. */
double rad_compare_rel_rms(const float *a, const float *ref, size_t n);

rad_result rad_compare_images(int w, int h, const float *a, const float *b, const float *var_b,
                              const rad_compare_desc *desc, rad_compare_result *out, float *diff);
#endif
