/* image.c - PNG/HDR output and HDR input for the rad tools (see image.h). */
#include "image.h"

#include <errno.h>
#include <float.h>
#include <limits.h>
#include <stddef.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef RAD_HAVE_STB
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#endif

static char last_error[512];

static rad_result fail(rad_result code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(last_error, sizeof last_error, fmt, ap);
    va_end(ap);
    return code;
}

const char *rad_image_last_error(void)
{
    return last_error;
}

/* w*h pixels with n channels must fit both size_t byte counts and stb's int strides. */
static int valid_size(int w, int h, int channels)
{
    if (w <= 0 || h <= 0)
        return 0;
    if (w > INT_MAX / (channels * 4) || h > INT_MAX / w)
        return 0;
    return (size_t)w * (size_t)h <= SIZE_MAX / (sizeof(float) * 3);
}

static float luminance(const float *p)
{
    float r = p[0], g = p[1], b = p[2];
    /* NaN and negative contributions would poison the percentile: count them as black. */
    r = r > 0.0f ? r : 0.0f;
    g = g > 0.0f ? g : 0.0f;
    b = b > 0.0f ? b : 0.0f;
    return 0.2126f * r + 0.7152f * g + 0.0722f * b;
}

/* k-th smallest of a[0..n) (Hoare partition + selection, expected O(n), fine with many equal
 * values such as black pixels); reorders a. No NaN in a. */
static float select_kth(float *a, size_t n, size_t k)
{
    ptrdiff_t lo = 0, hi = (ptrdiff_t)n - 1, kk = (ptrdiff_t)k;
    if (n == 0 || k >= n)
        return 0.0f;
    while (lo < hi) {
        float pivot = a[lo + (hi - lo) / 2];
        ptrdiff_t i = lo - 1, j = hi + 1;
        for (;;) {
            float t;
            do
                i++;
            while (a[i] < pivot);
            do
                j--;
            while (a[j] > pivot);
            if (i >= j)
                break;
            t = a[i];
            a[i] = a[j];
            a[j] = t;
        }
        /* now a[lo..j] <= a[j+1..hi] */
        if (kk <= j)
            hi = j;
        else
            lo = j + 1;
    }
    return a[kk];
}

float rad_image_auto_exposure(int w, int h, const float *rgb)
{
    size_t n, i, k;
    float *y, y95, ymax = 0.0f;
    if (!rgb || !valid_size(w, h, 3))
        return 1.0f;
    n = (size_t)w * (size_t)h;
    y = (float *)malloc(n * sizeof *y);
    if (!y)
        return 1.0f;
    for (i = 0; i < n; i++) {
        float l = luminance(rgb + 3 * i);
        if (!(l <= FLT_MAX)) /* +Inf: would make every exposure 0 */
            l = 0.0f;
        y[i] = l;
        if (l > ymax)
            ymax = l;
    }
    k = (size_t)((double)(n - 1) * 0.95 + 0.5);
    y95 = select_kth(y, n, k);
    free(y);
    if (!(y95 > 0.0f))
        y95 = ymax;
    if (!(y95 > 0.0f))
        return 1.0f;
    /* 1 - exp(-e * y95) = 0.8  =>  e = ln(5) / y95 */
    return (float)(1.6094379124341003 / (double)y95);
}

#ifdef RAD_HAVE_STB
/* stb writes through this callback so that short writes (disk full) are noticed. */
typedef struct file_sink {
    FILE *f;
    int failed;
} file_sink;

static void sink_write(void *context, void *data, int size)
{
    file_sink *s = (file_sink *)context;
    if (!s->failed && size > 0 && fwrite(data, 1, (size_t)size, s->f) != (size_t)size)
        s->failed = 1;
}

enum { KIND_HDR, KIND_PNG };

/* Writes data to path.tmp, then renames it over path. */
static rad_result write_atomic(const char *path, int kind, int w, int h, const void *data)
{
    size_t pl = strlen(path);
    char *tmp = (char *)malloc(pl + 5);
    file_sink sink;
    int ok, closed;
    if (!tmp)
        return fail(RAD_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    memcpy(tmp, path, pl);
    memcpy(tmp + pl, ".tmp", 5);
    sink.f = fopen(tmp, "wb");
    sink.failed = 0;
    if (!sink.f) {
        rad_result r = fail(RAD_ERROR_IO, "%s: cannot create: %s", tmp, strerror(errno));
        free(tmp);
        return r;
    }
    if (kind == KIND_HDR)
        ok = stbi_write_hdr_to_func(sink_write, &sink, w, h, 3, (const float *)data);
    else
        ok = stbi_write_png_to_func(sink_write, &sink, w, h, 3, data, w * 3);
    closed = fclose(sink.f) == 0;
    if (!ok || sink.failed || !closed) {
        rad_result r = fail(ok ? RAD_ERROR_IO : RAD_ERROR_OUT_OF_MEMORY, "%s: %s", tmp,
                            ok ? "write failed" : "encoder failed (out of memory?)");
        remove(tmp);
        free(tmp);
        return r;
    }
    if (rename(tmp, path) != 0) {
        rad_result r = fail(RAD_ERROR_IO, "%s: cannot rename to %s: %s", tmp, path,
                            strerror(errno));
        remove(tmp);
        free(tmp);
        return r;
    }
    free(tmp);
    return RAD_OK;
}

static unsigned char to_srgb8(float v)
{
    double s;
    if (!(v > 0.0f))
        return 0;
    if (v >= 1.0f)
        return 255;
    s = v <= 0.0031308f ? 12.92 * v : 1.055 * pow((double)v, 1.0 / 2.4) - 0.055;
    return (unsigned char)(s * 255.0 + 0.5);
}

/* Polynomial fit of matplotlib's viridis (Matt Zucconi, CC0), output already sRGB-encoded. */
static void viridis(float t, unsigned char out[3])
{
    static const double c[7][3] = {
        {0.2777273272234177, 0.005407344544966578, 0.3340998053353061},
        {0.1050930431085774, 1.404613529898575, 1.384590162594685},
        {-0.3308618287255563, 0.214847559468213, 0.09509516302823659},
        {-4.634230498983486, -5.799100973351585, -19.33244095627987},
        {6.228269936347081, 14.17993336680509, 56.69055260068105},
        {4.776384997670288, -13.74514537774601, -65.35303263337234},
        {-5.435455855934631, 4.645852612178535, 26.3124352495832}};
    int ch, k;
    for (ch = 0; ch < 3; ch++) {
        double v = c[6][ch];
        for (k = 5; k >= 0; k--)
            v = v * t + c[k][ch];
        v = v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
        out[ch] = (unsigned char)(v * 255.0 + 0.5);
    }
}
#endif /* RAD_HAVE_STB */

#define UNAVAILABLE(fn) \
    fail(RAD_ERROR_UNAVAILABLE, "%s: built without stb_image (RAD_HAVE_STB)", fn)

rad_result rad_image_write_hdr(const char *path, int w, int h, const float *rgb)
{
#ifdef RAD_HAVE_STB
    size_t n, i;
    float *clean;
    rad_result r;
    if (!path || !rgb || !valid_size(w, h, 3))
        return fail(RAD_ERROR_INVALID_ARGUMENT, "rad_image_write_hdr: bad argument");
    n = 3 * (size_t)w * (size_t)h;
    /* RGBE cannot store NaN/negative values; stb would emit garbage bytes for them. */
    clean = (float *)malloc(n * sizeof *clean);
    if (!clean)
        return fail(RAD_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    for (i = 0; i < n; i++) {
        float v = rgb[i];
        /* 1e38 < 2^127, the largest RGBE exponent (FLT_MAX would wrap the exponent byte) */
        clean[i] = v > 0.0f ? (v <= 1e38f ? v : 1e38f) : 0.0f;
    }
    r = write_atomic(path, KIND_HDR, w, h, clean);
    free(clean);
    return r;
#else
    (void)path, (void)w, (void)h, (void)rgb;
    return UNAVAILABLE("rad_image_write_hdr");
#endif
}

rad_result rad_image_write_png_raw(const char *path, int w, int h, const uint8_t *rgb)
{
#ifdef RAD_HAVE_STB
    if (!path || !rgb || !valid_size(w, h, 3))
        return fail(RAD_ERROR_INVALID_ARGUMENT, "rad_image_write_png_raw: bad argument");
    return write_atomic(path, KIND_PNG, w, h, rgb);
#else
    (void)path, (void)w, (void)h, (void)rgb;
    return UNAVAILABLE("rad_image_write_png_raw");
#endif
}

rad_result rad_image_write_png(const char *path, int w, int h, const float *rgb, float exposure)
{
#ifdef RAD_HAVE_STB
    size_t n, i;
    unsigned char *px;
    rad_result r;
    if (!path || !rgb || !valid_size(w, h, 3) || exposure != exposure || isinf(exposure))
        return fail(RAD_ERROR_INVALID_ARGUMENT, "rad_image_write_png: bad argument");
    if (exposure <= 0.0f)
        exposure = rad_image_auto_exposure(w, h, rgb);
    n = 3 * (size_t)w * (size_t)h;
    px = (unsigned char *)malloc(n);
    if (!px)
        return fail(RAD_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    for (i = 0; i < n; i++) {
        float l = rgb[i];
        float v = l > 0.0f ? (float)(1.0 - exp(-(double)exposure * (double)l)) : 0.0f;
        px[i] = to_srgb8(v);
    }
    r = write_atomic(path, KIND_PNG, w, h, px);
    free(px);
    return r;
#else
    (void)path, (void)w, (void)h, (void)rgb, (void)exposure;
    return UNAVAILABLE("rad_image_write_png");
#endif
}

rad_result rad_image_write_false_colour(const char *path, int w, int h, const float *values,
                                        float vmax)
{
#ifdef RAD_HAVE_STB
    size_t n, i;
    unsigned char *px;
    rad_result r;
    if (!path || !values || !valid_size(w, h, 3))
        return fail(RAD_ERROR_INVALID_ARGUMENT, "rad_image_write_false_colour: bad argument");
    n = (size_t)w * (size_t)h;
    if (!(vmax > 0.0f) || !(vmax <= FLT_MAX)) {
        vmax = 0.0f;
        for (i = 0; i < n; i++)
            if (values[i] > vmax && values[i] <= FLT_MAX)
                vmax = values[i];
        if (!(vmax > 0.0f))
            vmax = 1.0f;
    }
    px = (unsigned char *)malloc(3 * n);
    if (!px)
        return fail(RAD_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    for (i = 0; i < n; i++) {
        float v = values[i];
        if (!isfinite(v)) {
            px[3 * i] = 255, px[3 * i + 1] = 0, px[3 * i + 2] = 255;
        } else {
            float t = v / vmax;
            viridis(t < 0.0f ? 0.0f : t > 1.0f ? 1.0f : t, px + 3 * i);
        }
    }
    r = write_atomic(path, KIND_PNG, w, h, px);
    free(px);
    return r;
#else
    (void)path, (void)w, (void)h, (void)values, (void)vmax;
    return UNAVAILABLE("rad_image_write_false_colour");
#endif
}

rad_result rad_image_read_hdr(const char *path, int *w, int *h, float **rgb)
{
    if (w)
        *w = 0;
    if (h)
        *h = 0;
    if (rgb)
        *rgb = NULL;
    if (!path || !w || !h || !rgb)
        return fail(RAD_ERROR_INVALID_ARGUMENT, "rad_image_read_hdr: NULL argument");
#ifdef RAD_HAVE_STB
    {
        FILE *f = fopen(path, "rb");
        int x = 0, y = 0, comp = 0;
        float *data;
        if (!f)
            return fail(RAD_ERROR_IO, "%s: cannot open: %s", path, strerror(errno));
        if (!stbi_is_hdr_from_file(f)) {
            int io = ferror(f);
            fclose(f);
            return io ? fail(RAD_ERROR_IO, "%s: read error", path)
                      : fail(RAD_ERROR_FORMAT, "%s: not a Radiance .hdr file", path);
        }
        data = stbi_loadf_from_file(f, &x, &y, &comp, 3);
        fclose(f);
        if (!data)
            return fail(RAD_ERROR_FORMAT, "%s: cannot decode .hdr: %s", path,
                        stbi_failure_reason() ? stbi_failure_reason() : "unknown error");
        if (x <= 0 || y <= 0) {
            free(data);
            return fail(RAD_ERROR_FORMAT, "%s: bad .hdr dimensions", path);
        }
        *w = x;
        *h = y;
        *rgb = data;
        return RAD_OK;
    }
#else
    return UNAVAILABLE("rad_image_read_hdr");
#endif
}
