/* target.c - picks the voxel size for `rad bake --target-error E` from a quick estimate.
 *
 * Method (docs/accuracy.md, "Choosing the patch budget by its error"):
 *  1. three coarse bakes at 128, 256 and 512 patches (8 samples per patch, float S), the
 *     voxel sizes h0 > h1 > h2 that the patch search gives;
 *  2. each is relit by the scene's emitters (a scene without any: a point light at the
 *     camera eye) and rendered at 64 x 64 (1 spp, fixed pixel centres), indirect light only:
 *     the direct light is computed per shading point and does not depend on h;
 *  3. d_ab (ab = 01, 12, 02) = relative RMS difference of two probes' images, normalised by
 *     the full image (direct + indirect; pixels brighter than 10x the mean, i.e. emitters in
 *     view, left out, as `rad compare --mask-above`);
 *  4. with e(h) = C h^p the error against the converged (h -> 0) image and errors of two bakes
 *     correlated by rho (rho = 1: the same error shape, shrinking; rho = 0: unrelated),
 *     d_ab^2 = C^2 (h_a^2p + h_b^2p - 2 rho h_a^p h_b^p): three equations for p, rho and C,
 *     fitted by a grid search over p in [0.25, 3] and rho in [0, 1] with C in closed form
 *     (least squares in log d^2). Assuming rho = 1 alone (Richardson) overestimates the error
 *     about 2x on the Cornell box: neighbouring bakes' errors are only partly alike;
 *  5. h = (E / C)^(1/p), at least the size whose patch count (area law n ~ n2 (h2/h)^2)
 *     fits 0.8^2 of max_memory with bake.c's estimate (32 n^2 bytes, 38 n^2 with BC1), at most
 *     2 h0.
 * The estimate is of the discretisation error only (what h controls): the part of the error
 * that does not shrink with h (direct-light bias, the gather's interpolation) is not in it. */
#include "target.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define TGT_W 64
#define TGT_H 64

static const uint32_t tgt_counts[RAD_TARGET_PROBES] = {128, 256, 512};

static double tgt_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* One probe: bake, relight, render (indirect only into ind, full into full when not NULL). */
static rad_result tgt_probe(const rad_bake_desc *base, uint32_t count, const rad_camera *cam,
                            const rad_direct_desc *dd, float *ind, float *full, double *voxel,
                            uint32_t *patches)
{
    rad_bake_desc d = *base;
    rad_bake *b = NULL;
    rad_bake_info bi;
    rad_render_desc rd;
    rad_matrix m;
    float *direct = NULL, *indirect = NULL;
    double *y = NULL;
    rad_result r;
    uint32_t i, n;
    d.voxel_size = 0.0f;
    d.target_patches = count;
    /* same samples as the bake asked for: the form factors behave as in the final bake */
    d.bounces = RAD_BOUNCES_INFINITE;
    d.keep_form_factors = 0;
    d.max_memory = 0;
    memset(&d.compress, 0, sizeof d.compress);
    d.progress = NULL;
    d.progress_user = NULL;
    r = rad_bake_create(&d, &b);
    if (r) return r;
    rad_bake_get_info(b, &bi);
    n = bi.patch_count;
    *voxel = bi.voxel_size;
    *patches = n;
    direct = (float *)calloc((size_t)n * 3, sizeof(float));
    indirect = (float *)calloc((size_t)n * 3, sizeof(float));
    y = (double *)calloc((size_t)n * 3, sizeof(double));
    r = RAD_ERROR_OUT_OF_MEMORY;
    if (!direct || !indirect || !y) goto done;
    r = rad_bake_direct(b, dd, direct);
    if (!r) r = rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &m);
    if (!r) r = rad_matrix_multiply_reference(&m, direct, y);
    if (r) goto done;
    for (i = 0; i < 3 * n; ++i) indirect[i] = (float)y[i];
    memset(&rd, 0, sizeof rd);
    rd.bake = b;
    rd.direct = dd;
    rd.patch_indirect = indirect;
    rd.camera = *cam;
    rd.width = TGT_W;
    rd.height = TGT_H;
    rd.spp = 4; /* box-filtered like the images the error is quoted on */
    rd.include_direct = 0;
    r = rad_render(&rd, ind);
    if (!r && full) {
        rd.include_direct = 1;
        r = rad_render(&rd, full);
    }
done:
    free(direct);
    free(indirect);
    free(y);
    rad_bake_destroy(b);
    return r;
}

rad_result rad_target_choose(const rad_bake_desc *base, const rad_camera *cam, double target,
                             uint64_t max_memory, rad_target_result *out, char *err, size_t err_size)
{
    float *ind[RAD_TARGET_PROBES] = {NULL, NULL, NULL}, *full = NULL;
    rad_direct_desc dd;
    rad_light light;
    rad_scene_info si;
    double t0 = tgt_now(), norm = 0.0, mean = 0.0, p, C, h, hmin, per_n2;
    size_t px = (size_t)TGT_W * TGT_H, k;
    rad_result r = RAD_OK;
    int i;
    memset(out, 0, sizeof *out);
    if (!base || !base->scene || !cam || !(target > 0.0 && target <= 1.0)) return RAD_ERROR_INVALID_ARGUMENT;
    rad_scene_get_info(base->scene, &si);
    memset(&dd, 0, sizeof dd);
    dd.visibility = RAD_VISIBILITY_BVH;
    if (si.emissive_triangles == 0) {
        /* no emitters: a white point light at the camera eye, so every pixel is lit */
        memset(&light, 0, sizeof light);
        light.type = RAD_LIGHT_POINT;
        for (i = 0; i < 3; ++i) {
            light.position[i] = cam->eye[i];
            light.intensity[i] = 1.0f;
        }
        dd.lights = &light;
        dd.light_count = 1;
        dd.skip_emitters = 1;
    }
    for (i = 0; i < RAD_TARGET_PROBES; ++i) {
        ind[i] = (float *)calloc(px * 3, sizeof(float));
        if (!ind[i]) r = RAD_ERROR_OUT_OF_MEMORY;
    }
    full = (float *)calloc(px * 3, sizeof(float));
    if (!full) r = RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < RAD_TARGET_PROBES && !r; ++i) {
        r = tgt_probe(base, tgt_counts[i], cam, &dd, ind[i], i == RAD_TARGET_PROBES - 1 ? full : NULL,
                      &out->probe_voxel[i], &out->probe_patches[i]);
        if (r) snprintf(err, err_size, "target error: probe bake of %u patches: %s", tgt_counts[i],
                        rad_result_string(r));
    }
    if (r) goto done;
    for (i = 1; i < RAD_TARGET_PROBES; ++i) {
        if (!(out->probe_voxel[i] < out->probe_voxel[i - 1])) {
            snprintf(err, err_size, "target error: the probe bakes did not get finer (scene too small?)");
            r = RAD_ERROR_LIMIT;
            goto done;
        }
    }
    /* the image norm, emitters in view left out (they would dominate it) */
    for (k = 0; k < 3 * px; ++k) mean += full[k];
    mean /= (double)(3 * px);
    for (k = 0; k < px; ++k) {
        const float *f = full + 3 * k;
        if (f[0] > 10.0 * mean || f[1] > 10.0 * mean || f[2] > 10.0 * mean) continue;
        norm += (double)f[0] * f[0] + (double)f[1] * f[1] + (double)f[2] * f[2];
    }
    if (!(norm > 0.0)) {
        snprintf(err, err_size, "target error: the estimate's image is black (no light reaches the camera)");
        r = RAD_ERROR_LIMIT;
        goto done;
    }
    /* d_ab = relative RMS difference of probes a and b, for the three pairs */
    {
        static const int pa[3] = {0, 1, 0}, pb[3] = {1, 2, 2};
        double dd[3], best = HUGE_VAL, lc = 0.0;
        int q, ip, ir;
        for (q = 0; q < 3; ++q) {
            double s = 0.0;
            for (k = 0; k < px; ++k) {
                const float *f = full + 3 * k;
                int c;
                if (f[0] > 10.0 * mean || f[1] > 10.0 * mean || f[2] > 10.0 * mean) continue;
                for (c = 0; c < 3; ++c) {
                    double e = (double)ind[pa[q]][3 * k + c] - ind[pb[q]][3 * k + c];
                    s += e * e;
                }
            }
            dd[q] = sqrt(s / norm);
        }
        out->probe_diff[0] = dd[0];
        out->probe_diff[1] = dd[1];
        out->probe_diff02 = dd[2];
        if (!(dd[0] > 0.0 && dd[1] > 0.0 && dd[2] > 0.0)) {
            snprintf(err, err_size, "target error: the probe bakes give identical images (nothing to fit)");
            r = RAD_ERROR_LIMIT;
            goto done;
        }
        /* fit p and rho by a grid search, C in closed form (least squares in log d^2) */
        p = 1.0;
        out->correlation = 1.0;
        for (ip = 0; ip <= 275; ++ip) {
            double pp = 0.25 + 0.01 * ip;
            for (ir = 0; ir <= 100; ++ir) {
                double rho = 0.01 * ir, lm[3], sum = 0.0, res = 0.0, c2;
                int ok = 1;
                for (q = 0; q < 3; ++q) {
                    double x = pow(out->probe_voxel[pa[q]], pp), y = pow(out->probe_voxel[pb[q]], pp);
                    double m = x * x + y * y - 2.0 * rho * x * y;
                    if (!(m > 0.0)) ok = 0;
                    else lm[q] = log(m);
                }
                if (!ok) continue;
                for (q = 0; q < 3; ++q) sum += 2.0 * log(dd[q]) - lm[q];
                c2 = sum / 3.0;
                for (q = 0; q < 3; ++q) {
                    double e = 2.0 * log(dd[q]) - lm[q] - c2;
                    res += e * e;
                }
                if (res < best - 1e-12) {
                    best = res;
                    p = pp;
                    out->correlation = rho;
                    lc = 0.5 * c2;
                }
            }
        }
        C = exp(lc);
    }
    out->order = p;
    out->coeff = C;
    h = C > 0.0 ? pow(target / C, 1.0 / p) : HUGE_VAL;
    if (h > 2.0 * out->probe_voxel[0]) {
        h = 2.0 * out->probe_voxel[0];
        out->coarse_clamped = 1;
    }
    /* memory: bake.c needs about 32 n^2 bytes (F, S and the double LU scratch), +6 n^2 for BC1 */
    per_n2 = base->compress.format == RAD_FORMAT_BC1 ? 38.0 : 32.0;
    hmin = 0.0;
    if (max_memory) {
        /* 0.8: room for the per-patch arrays and for the count jumping above the area law */
        double nmax = 0.8 * sqrt((double)max_memory / per_n2);
        hmin = out->probe_voxel[2] * sqrt((double)out->probe_patches[2] / nmax);
    }
    if (h < hmin) {
        h = hmin;
        out->memory_clamped = 1;
    }
    out->voxel = h;
    out->error_est = C * pow(h, p);
    {
        double ne = (double)out->probe_patches[2] * pow(out->probe_voxel[2] / h, 2.0);
        out->patches_est = ne > 4e9 ? 4000000000u : (uint32_t)(ne + 0.5);
    }
done:
    for (i = 0; i < RAD_TARGET_PROBES; ++i) free(ind[i]);
    free(full);
    out->seconds = tgt_now() - t0;
    return r;
}
