/* test_image.c - HDR/PNG writers, the HDR reader, tone-map exposure, atomic writes; and that
 * a build without stb (no RAD_HAVE_STB) answers RAD_ERROR_UNAVAILABLE. */
#include "image.h"
#include "test.h"

#include <stdint.h>
#include <unistd.h>

static char tmpdir[256];

enum { W = 37, H = 19 };

static void gradient(float *rgb)
{
    int x, y;
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) {
            float *p = rgb + 3 * (y * W + x);
            p[0] = 4.0f * (float)x / (W - 1);        /* 0..4: beyond LDR range */
            p[1] = (float)y / (H - 1);               /* 0..1 */
            p[2] = 0.01f + 100.0f * (float)(x * y) / ((W - 1) * (H - 1)); /* wide range */
        }
}

static int exists(const char *path)
{
    return access(path, F_OK) == 0;
}

#ifdef RAD_HAVE_STB
static unsigned char *read_bytes(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    long n;
    if (!f)
        return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        buf = (unsigned char *)malloc((size_t)n + 1);
        if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
            free(buf);
            buf = NULL;
        }
        if (buf)
            *len = (size_t)n;
    }
    fclose(f);
    return buf;
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static void check_png(const char *path, int w, int h)
{
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    size_t len = 0;
    unsigned char *b = read_bytes(path, &len);
    CHECK(b != NULL, "cannot read %s", path);
    if (!b)
        return;
    CHECK(len > 33 && memcmp(b, sig, 8) == 0, "PNG signature");
    if (len > 33) {
        CHECK(memcmp(b + 12, "IHDR", 4) == 0, "IHDR");
        CHECK(be32(b + 16) == (uint32_t)w && be32(b + 20) == (uint32_t)h, "size %ux%u",
              (unsigned)be32(b + 16), (unsigned)be32(b + 20));
        CHECK(b[24] == 8 && b[25] == 2, "8-bit RGB (depth %d, colour type %d)", b[24], b[25]);
    }
    free(b);
}

#endif

static void test_exposure(void)
{
    float img[3 * 100];
    int i;
    float e;
    TEST_BEGIN("image_auto_exposure");
    for (i = 0; i < 100; i++)
        img[3 * i] = img[3 * i + 1] = img[3 * i + 2] = 2.0f;
    e = rad_image_auto_exposure(10, 10, img);
    CHECK_NEAR(1.0 - exp(-e * 2.0), 0.8, 1e-5);
    /* 95th percentile: 94 dark pixels (0.1) and 6 bright ones (50) -> the 95% pixel is bright */
    for (i = 0; i < 100; i++)
        img[3 * i] = img[3 * i + 1] = img[3 * i + 2] = i % 17 == 3 ? 50.0f : 0.1f;
    e = rad_image_auto_exposure(10, 10, img);
    CHECK_NEAR(1.0 - exp(-e * 50.0), 0.8, 1e-5);
    for (i = 0; i < 100; i++)
        img[3 * i] = img[3 * i + 1] = img[3 * i + 2] = i == 7 ? 1.0f : i < 3 ? 3.0f : 0.5f;
    e = rad_image_auto_exposure(10, 10, img);
    CHECK_NEAR(1.0 - exp(-e * 0.5), 0.8, 1e-5);
    /* luminance weights: pure green counts 0.7152 */
    for (i = 0; i < 100; i++)
        img[3 * i] = img[3 * i + 2] = 0.0f, img[3 * i + 1] = 1.0f;
    e = rad_image_auto_exposure(10, 10, img);
    CHECK_NEAR(1.0 - exp(-e * 0.7152), 0.8, 1e-4);
    /* mostly black: falls back to the maximum; all black / invalid -> 1 */
    memset(img, 0, sizeof img);
    img[3 * 42] = 4.0f;
    e = rad_image_auto_exposure(10, 10, img);
    CHECK_NEAR(1.0 - exp(-e * 4.0 * 0.2126), 0.8, 1e-4);
    memset(img, 0, sizeof img);
    CHECK_NEAR(rad_image_auto_exposure(10, 10, img), 1.0, 0.0);
    img[0] = NAN;
    img[4] = -5.0f;
    img[8] = INFINITY;
    CHECK_NEAR(rad_image_auto_exposure(10, 10, img), 1.0, 0.0);
    CHECK_NEAR(rad_image_auto_exposure(0, 10, img), 1.0, 0.0);
    CHECK_NEAR(rad_image_auto_exposure(10, 10, NULL), 1.0, 0.0);
    TEST_END();
}

#ifdef RAD_HAVE_STB
static void test_with_stb(void)
{
    char hdr[400], png[400], fc[400], tmp[420], bad[400];
    float rgb[3 * W * H], values[W * H];
    float *back = NULL;
    int w = 0, h = 0, i;
    rad_result r;
    gradient(rgb);
    snprintf(hdr, sizeof hdr, "%s/g.hdr", tmpdir);
    snprintf(png, sizeof png, "%s/g.png", tmpdir);
    snprintf(fc, sizeof fc, "%s/fc.png", tmpdir);

    TEST_BEGIN("image_hdr_roundtrip");
    r = rad_image_write_hdr(hdr, W, H, rgb);
    CHECK(r == RAD_OK, "%d %s", r, rad_image_last_error());
    snprintf(tmp, sizeof tmp, "%s.tmp", hdr);
    CHECK(!exists(tmp), "temp file left behind");
    r = rad_image_read_hdr(hdr, &w, &h, &back);
    CHECK(r == RAD_OK, "%d %s", r, rad_image_last_error());
    CHECK(w == W && h == H, "size %dx%d", w, h);
    if (r == RAD_OK && w == W && h == H) {
        double worst = 0.0;
        for (i = 0; i < W * H; i++) {
            const float *a = rgb + 3 * i, *b = back + 3 * i;
            double m = fmax(a[0], fmax(a[1], a[2]));
            int c;
            /* RGBE: 8-bit mantissas sharing the exponent of the largest channel */
            for (c = 0; c < 3; c++) {
                double e = fabs((double)a[c] - b[c]) / m;
                if (e > worst)
                    worst = e;
            }
        }
        CHECK(worst <= 0.01, "worst error %.4f of the pixel maximum", worst);
        /* the largest channel itself is within 1% */
        CHECK_REL(back[3 * (W * H - 1) + 2], rgb[3 * (W * H - 1) + 2], 0.01);
        CHECK_REL(back[3 * (W - 1)], 4.0, 0.01);
    }
    free(back);
    back = NULL;
    /* invalid values are sanitised, not written as garbage */
    {
        float odd[12] = {NAN, 1.0f, -3.0f, INFINITY, 0.5f, 0.25f, 1.0f, 1.0f, 1.0f, 0, 0, 0};
        r = rad_image_write_hdr(hdr, 2, 2, odd);
        CHECK(r == RAD_OK, "%d", r);
        r = rad_image_read_hdr(hdr, &w, &h, &back);
        CHECK(r == RAD_OK && w == 2 && h == 2, "%d %dx%d", r, w, h);
        if (r == RAD_OK) {
            CHECK(back[0] == 0.0f && back[2] == 0.0f, "NaN/negative -> 0: %g %g", back[0],
                  back[2]);
            CHECK_REL(back[1], 1.0, 0.01);
            CHECK_REL(back[3], 1e38, 0.01); /* Inf -> 1e38 */
            CHECK_REL(back[6], 1.0, 0.01);
        }
        free(back);
        back = NULL;
    }
    TEST_END();

    TEST_BEGIN("image_png");
    r = rad_image_write_png(png, W, H, rgb, 1.0f);
    CHECK(r == RAD_OK, "%d %s", r, rad_image_last_error());
    check_png(png, W, H);
    snprintf(tmp, sizeof tmp, "%s.tmp", png);
    CHECK(!exists(tmp), "temp file left behind");
    r = rad_image_write_png(png, W, H, rgb, 0.0f); /* auto exposure */
    CHECK(r == RAD_OK, "%d %s", r, rad_image_last_error());
    check_png(png, W, H);
    CHECK_RESULT(rad_image_write_png(png, W, H, rgb, NAN), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_write_png(png, 0, H, rgb, 1.0f), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_write_png(png, W, -1, rgb, 1.0f), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_write_png(NULL, W, H, rgb, 1.0f), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_write_png(png, W, H, NULL, 1.0f), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_write_png(png, 1 << 30, 1 << 30, rgb, 1.0f),
                 RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_write_hdr(hdr, W, 0, rgb), RAD_ERROR_INVALID_ARGUMENT);
    TEST_END();

    TEST_BEGIN("image_false_colour");
    for (i = 0; i < W * H; i++)
        values[i] = (float)i / (W * H - 1) * 2.0f - 0.2f; /* some negative, some above vmax */
    values[5] = NAN;
    values[6] = INFINITY;
    r = rad_image_write_false_colour(fc, W, H, values, 1.0f);
    CHECK(r == RAD_OK, "%d %s", r, rad_image_last_error());
    check_png(fc, W, H);
    r = rad_image_write_false_colour(fc, W, H, values, 0.0f); /* auto range */
    CHECK(r == RAD_OK, "%d %s", r, rad_image_last_error());
    check_png(fc, W, H);
    CHECK_RESULT(rad_image_write_false_colour(fc, W, H, NULL, 1.0f), RAD_ERROR_INVALID_ARGUMENT);
    TEST_END();

    TEST_BEGIN("image_errors_atomic");
    /* a directory that does not exist: IO, and nothing is created */
    snprintf(bad, sizeof bad, "%s/no/such/dir/x.png", tmpdir);
    r = rad_image_write_png(bad, W, H, rgb, 1.0f);
    CHECK(r == RAD_ERROR_IO, "%d", r);
    CHECK(strlen(rad_image_last_error()) > 0, "no message");
    CHECK_RESULT(rad_image_write_hdr(bad, W, H, rgb), RAD_ERROR_IO);
    /* renaming onto a directory fails: the temp file is removed */
    snprintf(bad, sizeof bad, "%s", tmpdir);
    r = rad_image_write_hdr(bad, W, H, rgb);
    CHECK(r == RAD_ERROR_IO, "%d", r);
    snprintf(tmp, sizeof tmp, "%s.tmp", tmpdir);
    CHECK(!exists(tmp), "temp file left after a failed rename");
    /* reading */
    snprintf(bad, sizeof bad, "%s/missing.hdr", tmpdir);
    back = (float *)&w; /* must be reset to NULL on failure */
    CHECK_RESULT(rad_image_read_hdr(bad, &w, &h, &back), RAD_ERROR_IO);
    CHECK(back == NULL && w == 0 && h == 0, "outputs not reset");
    CHECK_RESULT(rad_image_read_hdr(png, &w, &h, &back), RAD_ERROR_FORMAT);
    snprintf(bad, sizeof bad, "%s/trunc.hdr", tmpdir);
    {
        FILE *f = fopen(bad, "wb");
        if (f) {
            fputs("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100 +X 100\n\x02\x02", f);
            fclose(f);
        }
    }
    CHECK_RESULT(rad_image_read_hdr(bad, &w, &h, &back), RAD_ERROR_FORMAT);
    CHECK(back == NULL, "no image on error");
    CHECK_RESULT(rad_image_read_hdr(NULL, &w, &h, &back), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_image_read_hdr(hdr, NULL, &h, &back), RAD_ERROR_INVALID_ARGUMENT);
    /* an existing file survives a failed write */
    {
        size_t before = 0, after = 0;
        unsigned char *b0 = read_bytes(png, &before), *b1;
        CHECK_RESULT(rad_image_write_png(png, 0, 0, rgb, 1.0f), RAD_ERROR_INVALID_ARGUMENT);
        b1 = read_bytes(png, &after);
        CHECK(b0 && b1 && before == after && memcmp(b0, b1, before) == 0, "file changed");
        free(b0);
        free(b1);
    }
    TEST_END();
    remove(hdr);
    remove(png);
    remove(fc);
    snprintf(bad, sizeof bad, "%s/trunc.hdr", tmpdir);
    remove(bad);
}
#else
static void test_without_stb(void)
{
    char path[400];
    float rgb[3 * W * H], *back = (float *)rgb;
    int w = 1, h = 1;
    gradient(rgb);
    snprintf(path, sizeof path, "%s/x.png", tmpdir);
    TEST_BEGIN("image_unavailable_without_stb");
    CHECK_RESULT(rad_image_write_png(path, W, H, rgb, 1.0f), RAD_ERROR_UNAVAILABLE);
    CHECK(strstr(rad_image_last_error(), "RAD_HAVE_STB") != NULL, "message '%s'",
          rad_image_last_error());
    CHECK_RESULT(rad_image_write_hdr(path, W, H, rgb), RAD_ERROR_UNAVAILABLE);
    CHECK_RESULT(rad_image_write_false_colour(path, W, H, rgb, 1.0f), RAD_ERROR_UNAVAILABLE);
    CHECK_RESULT(rad_image_read_hdr(path, &w, &h, &back), RAD_ERROR_UNAVAILABLE);
    CHECK(back == NULL && w == 0 && h == 0, "outputs not reset");
    CHECK(!exists(path), "a file was written");
    TEST_END();
}
#endif

int main(void)
{
    const char *t = getenv("TMPDIR");
    snprintf(tmpdir, sizeof tmpdir, "%s/rad_test_image_XXXXXX", t && t[0] ? t : "/tmp");
    if (!mkdtemp(tmpdir)) {
        printf("FAIL image_setup: mkdtemp failed\n");
        return 1;
    }
    test_exposure();
#ifdef RAD_HAVE_STB
    test_with_stb();
#else
    test_without_stb();
#endif
    rmdir(tmpdir);
    return TEST_EXIT();
}
