/* cmd_compare.c - `rad compare`: the error of one .hdr image against a reference .hdr, with a
 * false-colour diff (the measures: tools/lib/compare.h). */
#include "cli.h"
#include "compare.h"
#include "image.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Box-filters an image into ceil(w/n) x ceil(h/n) blocks (in place of the caller's arrays).
 * scale_sq: variances, whose block value is sum var / count^2 (pixels independent). */
static float *cmp_block(const float *img, int w, int h, int n, int scale_sq, int *bw, int *bh)
{
    int W = (w + n - 1) / n, H = (h + n - 1) / n, x, y, c;
    float *out = (float *)calloc((size_t)W * H * 3, sizeof *out);
    if (!out) return NULL;
    for (y = 0; y < H; ++y)
        for (x = 0; x < W; ++x) {
            int x0 = x * n, y0 = y * n, x1 = x0 + n < w ? x0 + n : w, y1 = y0 + n < h ? y0 + n : h, i, j;
            double acc[3] = {0, 0, 0}, cnt = (double)(x1 - x0) * (y1 - y0);
            for (j = y0; j < y1; ++j)
                for (i = x0; i < x1; ++i)
                    for (c = 0; c < 3; ++c) acc[c] += img[3 * ((size_t)j * w + i) + c];
            for (c = 0; c < 3; ++c) out[3 * ((size_t)y * W + x) + c] = (float)(acc[c] / (scale_sq ? cnt * cnt : cnt));
        }
    *bw = W;
    *bh = H;
    return out;
}

static const char *compare_help =
    "usage: rad compare A.hdr B.hdr [options]\n"
    "  Error of image A against the reference B (e.g. rad relight --image A.hdr against\n"
    "  rad reference --image B.hdr): relative RMS sqrt(sum|a-b|^2 / sum|b|^2) over pixels and\n"
    "  channels, mean relative error |a-b|/|b| over pixels with |b| > eps, bias\n"
    "  sum(a-b)/sum(b) and the largest difference. To leave the direct light out, compare\n"
    "  indirect-only images (rad reference --indirect-only).\n"
    "  --diff OUT.png      false-colour |a-b|/|b| per pixel (viridis, 0 .. --diff-max)\n"
    "  --signed            --diff as a diverging map: blue A darker, red A brighter\n"
    "  --diff-max V        relative error at the top of the colour scale (default 0.5)\n"
    "  --mask-zero         leave out pixels where B is black (background)\n"
    "  --mask-above V      leave out pixels where a channel of B exceeds V (light sources)\n"
    "  --eps E             |b| threshold of the mean relative error (default 1% of mean |b|)\n"
    "  --variance-b V.hdr  B's per-pixel variance (rad reference --variance): also report\n"
    "                      B's own noise and the relative RMS with that noise taken out\n"    "  --block N           compare means of N x N pixel blocks (less noise, coarser detail)\n"
    "  --json              machine-readable summary on stdout\n";

static int cmp_parse_pos(const char *s, double *out)
{
    char *end;
    double v;
    if (!s || !*s) return 0;
    v = strtod(s, &end);
    if (*end || !(v > 0.0) || !(v < 1e300)) return 0;
    *out = v;
    return 1;
}

/* JSON has no Inf: print null for it. */
static void cmp_json_num(const char *key, double v)
{
    if (isfinite(v)) printf(",\"%s\":%.9g", key, v);
    else printf(",\"%s\":null", key);
}

/* A blue - light grey - red diverging map (after Moreland's cool-warm), t in [-1, 1]. */
static void cmp_diverging(double t, unsigned char *px)
{
    static const double neg[3] = {59, 76, 192}, mid[3] = {221, 221, 221}, pos[3] = {180, 4, 38};
    const double *end = t < 0.0 ? neg : pos;
    double s = fabs(t);
    int c;
    if (s > 1.0) s = 1.0;
    for (c = 0; c < 3; ++c) px[c] = (unsigned char)(mid[c] + s * (end[c] - mid[c]) + 0.5);
}

static int cmp_read(const char *path, int *w, int *h, float **rgb)
{
    rad_result r = rad_image_read_hdr(path, w, h, rgb);
    if (r) {
        fprintf(stderr, "rad: error: %s: %s (%s)\n", path, rad_result_string(r), rad_image_last_error());
        return 1;
    }
    return 0;
}

int rad_cli_compare(int argc, char **argv)
{
    const char *pa = NULL, *pb = NULL, *diff_path = NULL, *var_path = NULL;
    int json = 0, sign = 0, wa = 0, ha = 0, wb = 0, hb = 0, wv = 0, hv = 0, i, rc = 0, block = 1;
    double diff_max = 0.5;
    float *a = NULL, *b = NULL, *var = NULL, *diff = NULL;
    rad_compare_desc desc;
    rad_compare_result res;
    rad_result r;
    memset(&desc, 0, sizeof desc);
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(compare_help, stdout);
            return 0;
        }
    for (i = 0; i < argc; ++i) {
        const char *o = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(o, "--diff") == 0) {
            if (!v || !rad_cli_ends_with(v, ".png")) return rad_cli_usage("compare", "%s", "--diff needs a .png path");
            diff_path = v; i++;
        } else if (strcmp(o, "--diff-max") == 0) {
            if (!cmp_parse_pos(v, &diff_max)) return rad_cli_usage("compare", "%s", "--diff-max needs a positive number");
            i++;
        } else if (strcmp(o, "--eps") == 0) {
            if (!cmp_parse_pos(v, &desc.eps)) return rad_cli_usage("compare", "%s", "--eps needs a positive number");
            i++;
        } else if (strcmp(o, "--mask-above") == 0) {
            if (!cmp_parse_pos(v, &desc.mask_above)) return rad_cli_usage("compare", "%s", "--mask-above needs a positive number");
            i++;
        } else if (strcmp(o, "--variance-b") == 0) {
            if (!v) return rad_cli_usage("compare", "%s", "--variance-b needs a .hdr path");
            var_path = v; i++;
        } else if (strcmp(o, "--block") == 0) {
            char *end;
            long n = v ? strtol(v, &end, 10) : 0;
            if (!v || *end || n < 1 || n > 256) return rad_cli_usage("compare", "%s", "--block needs 1..256");
            block = (int)n; i++;
        } else if (strcmp(o, "--signed") == 0) {
            sign = 1;
        } else if (strcmp(o, "--mask-zero") == 0) {
            desc.mask_zero = 1;
        } else if (strcmp(o, "--json") == 0) {
            json = 1;
        } else if (o[0] == '-' && o[1]) {
            return rad_cli_usage("compare", "unknown option '%s'", o);
        } else if (!pa) {
            pa = o;
        } else if (!pb) {
            pb = o;
        } else {
            return rad_cli_usage("compare", "unexpected argument '%s'", o);
        }
    }
    if (!pa || !pb) return rad_cli_usage("compare", "%s", "needs two images: A.hdr B.hdr (B is the reference)");
    if (cmp_read(pa, &wa, &ha, &a) || cmp_read(pb, &wb, &hb, &b) || (var_path && cmp_read(var_path, &wv, &hv, &var))) {
        rc = 1;
        goto done;
    }
    if (wa != wb || ha != hb || (var && (wv != wb || hv != hb))) {
        fprintf(stderr, "rad: error: image sizes differ: %s is %dx%d, %s is %dx%d%s\n", pa, wa, ha, pb, wb, hb,
                var && (wv != wb || hv != hb) ? " (and the variance image differs)" : "");
        rc = 1;
        goto done;
    }
    if (block > 1) {
        int bw = 0, bh = 0;
        float *na = cmp_block(a, wa, ha, block, 0, &bw, &bh), *nb = cmp_block(b, wa, ha, block, 0, &bw, &bh);
        float *nv = var ? cmp_block(var, wa, ha, block, 1, &bw, &bh) : NULL;
        free(a);
        free(b);
        free(var);
        a = na;
        b = nb;
        var = nv;
        if (!a || !b || (wv && !var)) {
            fprintf(stderr, "rad: error: out of memory\n");
            rc = 1;
            goto done;
        }
        wa = bw;
        ha = bh;
    }
    diff = (float *)malloc((size_t)wa * ha * sizeof *diff);
    if (!diff) {
        fprintf(stderr, "rad: error: out of memory\n");
        rc = 1;
        goto done;
    }
    r = rad_compare_images(wa, ha, a, b, var, &desc, &res, diff);
    if (r) {
        fprintf(stderr, "rad: error: compare: %s\n", rad_result_string(r));
        rc = 1;
        goto done;
    }
    if (diff_path && block > 1) {
        /* Drawn at the images' own size, each block as a flat square. */
        float *full = (float *)malloc((size_t)wb * hb * sizeof *full);
        int x, y;
        if (!full) {
            fprintf(stderr, "rad: error: out of memory\n");
            rc = 1;
            goto done;
        }
        for (y = 0; y < hb; ++y)
            for (x = 0; x < wb; ++x) full[(size_t)y * wb + x] = diff[(size_t)(y / block) * wa + x / block];
        free(diff);
        diff = full;
    }
    if (diff_path) {
        int dw = block > 1 ? wb : wa, dh = block > 1 ? hb : ha;
        size_t p, n = (size_t)dw * dh;
        if (sign) {
            unsigned char *px = (unsigned char *)malloc(3 * n);
            if (!px) {
                fprintf(stderr, "rad: error: out of memory\n");
                rc = 1;
                goto done;
            }
            for (p = 0; p < n; ++p) cmp_diverging(diff[p] / diff_max, px + 3 * p);
            r = rad_image_write_png_raw(diff_path, dw, dh, px);
            free(px);
        } else {
            for (p = 0; p < n; ++p) diff[p] = fabsf(diff[p]);
            r = rad_image_write_false_colour(diff_path, dw, dh, diff, (float)diff_max);
        }
        if (r) {
            fprintf(stderr, "rad: error: %s: %s (%s)\n", diff_path, rad_result_string(r), rad_image_last_error());
            rc = 1;
            goto done;
        }
    }
    if (json) {
        printf("{\"command\":\"compare\",\"a\":");
        rad_cli_json_string(pa);
        printf(",\"b\":");
        rad_cli_json_string(pb);
        printf(",\"width\":%d,\"height\":%d,\"pixels\":%llu,\"pixels_rel\":%llu", wa, ha,
               (unsigned long long)res.pixels, (unsigned long long)res.pixels_rel);
        cmp_json_num("rel_rms", res.rel_rms);
        printf(",\"rel_rms_channel\":[");
        for (i = 0; i < 3; ++i) {
            if (isfinite(res.rel_rms_channel[i])) printf("%s%.9g", i ? "," : "", res.rel_rms_channel[i]);
            else printf("%snull", i ? "," : "");
        }
        printf("]");
        cmp_json_num("mean_rel", res.mean_rel);
        cmp_json_num("bias", res.bias);
        cmp_json_num("max_abs", res.max_abs);
        cmp_json_num("eps", res.eps);
        if (var) {
            cmp_json_num("noise_rel", res.noise_rel);
            cmp_json_num("rel_rms_denoised", res.rel_rms_denoised);
        }
        printf(",\"block\":%d,\"mask_zero\":%s", block, desc.mask_zero ? "true" : "false");
        cmp_json_num("mask_above", desc.mask_above);
        printf(",\"diff\":");
        if (diff_path) rad_cli_json_string(diff_path);
        else printf("null");
        printf(",\"diff_max\":%.9g}\n", diff_max);
    } else {
        if (block > 1) printf("(%dx%d blocks) ", block, block);
        printf("%s vs %s (reference), %dx%d, %llu pixels: relative RMS %.4g (r %.4g g %.4g b %.4g), "
               "mean relative error %.4g (%llu pixels with |b| > %.3g), bias %+.4g, max |a-b| %.4g\n",
               pa, pb, wa, ha, (unsigned long long)res.pixels, res.rel_rms, res.rel_rms_channel[0],
               res.rel_rms_channel[1], res.rel_rms_channel[2], res.mean_rel,
               (unsigned long long)res.pixels_rel, res.eps, res.bias, res.max_abs);
        if (var)
            printf("reference noise %.4g relative RMS; relative RMS without it %.4g\n", res.noise_rel,
                   res.rel_rms_denoised);
    }
done:
    free(a);
    free(b);
    free(var);
    free(diff);
    return rc;
}
