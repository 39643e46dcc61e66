/* compare.c - see compare.h. */
#include "compare.h"

#include "image.h"

#include <math.h>
#include <stdio.h>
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

/* ------------------------------------------------------------ rad compare */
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

static int cmp_usage(const char *fmt, const char *arg)
{
    fprintf(stderr, "rad compare: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, " (see 'rad compare --help')\n");
    return 2;
}

static int cmp_ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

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

static void cmp_json_string(const char *s)
{
    putchar('"');
    for (; *s; ++s) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') printf("\\%c", ch);
        else if (ch < 32) printf("\\u%04x", ch);
        else putchar(ch);
    }
    putchar('"');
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
            if (!v || !cmp_ends_with(v, ".png")) return cmp_usage("%s", "--diff needs a .png path");
            diff_path = v; i++;
        } else if (strcmp(o, "--diff-max") == 0) {
            if (!cmp_parse_pos(v, &diff_max)) return cmp_usage("%s", "--diff-max needs a positive number");
            i++;
        } else if (strcmp(o, "--eps") == 0) {
            if (!cmp_parse_pos(v, &desc.eps)) return cmp_usage("%s", "--eps needs a positive number");
            i++;
        } else if (strcmp(o, "--mask-above") == 0) {
            if (!cmp_parse_pos(v, &desc.mask_above)) return cmp_usage("%s", "--mask-above needs a positive number");
            i++;
        } else if (strcmp(o, "--variance-b") == 0) {
            if (!v) return cmp_usage("%s", "--variance-b needs a .hdr path");
            var_path = v; i++;
        } else if (strcmp(o, "--block") == 0) {
            char *end;
            long n = v ? strtol(v, &end, 10) : 0;
            if (!v || *end || n < 1 || n > 256) return cmp_usage("%s", "--block needs 1..256");
            block = (int)n; i++;
        } else if (strcmp(o, "--signed") == 0) {
            sign = 1;
        } else if (strcmp(o, "--mask-zero") == 0) {
            desc.mask_zero = 1;
        } else if (strcmp(o, "--json") == 0) {
            json = 1;
        } else if (o[0] == '-' && o[1]) {
            return cmp_usage("unknown option '%s'", o);
        } else if (!pa) {
            pa = o;
        } else if (!pb) {
            pb = o;
        } else {
            return cmp_usage("unexpected argument '%s'", o);
        }
    }
    if (!pa || !pb) return cmp_usage("%s", "needs two images: A.hdr B.hdr (B is the reference)");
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
        cmp_json_string(pa);
        printf(",\"b\":");
        cmp_json_string(pb);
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
        if (diff_path) cmp_json_string(diff_path);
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
