/* test_device.c - the rad_device API's own checks, on every compiled backend: vector sizes
 * (a short buffer is an error, never an overrun: the buffers here are exactly as long as the
 * count says, so AddressSanitizer sees any write past them), NaN/Inf in the input vector, the
 * order of calls (nothing before an upload), and the backend list everything derives from. */
#include "rad.h"
#include "render.h"
#include "test.h"
#include "threads.h"
#ifdef RAD_WITH_GL
#include "gl/rad_gl.h"
#endif

#include <stdint.h>

static rad_hooks g_hooks;

enum { N = 7 }; /* not a multiple of 4: the BC1 padding and GPU tiles are exercised elsewhere */

typedef struct small_matrix {
    float planes[3][N * N];
    rad_matrix m;
} small_matrix;

static void small_matrix_make(small_matrix *s)
{
    int c, i;
    memset(s, 0, sizeof *s);
    for (c = 0; c < 3; ++c)
        for (i = 0; i < N * N; ++i) s->planes[c][i] = (float)((i * 7 + c * 3) % 11) / 64.0f;
    s->m.kind = RAD_MATRIX_RGB_F32;
    s->m.n = N;
    s->m.rgb[0] = s->planes[0];
    s->m.rgb[1] = s->planes[1];
    s->m.rgb[2] = s->planes[2];
}

/* y must be S x to float rounding. */
static int matches(const rad_matrix *m, const float *x, const float *y)
{
    double ref[3 * N];
    int i;
    if (rad_matrix_multiply_reference(m, x, ref) != RAD_OK) return 0;
    for (i = 0; i < 3 * N; ++i)
        if (!(fabs(y[i] - ref[i]) <= 1e-5 * fabs(ref[i]) + 1e-30)) return 0;
    return 1;
}

static int untouched(const float *y, size_t count, float v)
{
    size_t i;
    for (i = 0; i < count; ++i)
        if (y[i] != v) return 0;
    return 1;
}

static void device_api(int kind)
{
    const size_t len = 3 * N;
    small_matrix sm;
    rad_device_desc dd;
    rad_device *dev = NULL;
    rad_result r;
    char name[160];
    float *x = (float *)malloc(len * sizeof(float)), *x2 = (float *)malloc(len * sizeof(float));
    float *y = (float *)malloc(len * sizeof(float)), *shorty = (float *)malloc((len - 3) * sizeof(float));
    size_t i;
    small_matrix_make(&sm);
    for (i = 0; i < len; ++i) {
        x[i] = 1.0f + (float)(i % 5);
        x2[i] = 0.5f * (float)(i % 3);
    }
    memset(&dd, 0, sizeof dd);
    dd.backend = kind;
    dd.hooks = g_hooks;
    snprintf(name, sizeof name, "device %s: sizes, non-finite input and call order are checked", rad_backend_name(kind));
    r = rad_device_create(&dd, &dev);
    if (r != RAD_OK) {
        char why[200];
        snprintf(why, sizeof why, "the device does not start: %s", rad_result_string(r));
        TEST_SKIP(name, why);
        goto out;
    }
    TEST_BEGIN(name);
    /* before any upload: "no matrix uploaded", not "not kept in this bake" */
    CHECK_RESULT(rad_device_upload_vector(dev, x, len), RAD_ERROR_NOT_UPLOADED);
    CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_NOT_UPLOADED);
    CHECK_RESULT(rad_device_read_back(dev, y, len), RAD_ERROR_NOT_UPLOADED);
    CHECK_RESULT(rad_device_relight(dev, x, len, y, len), RAD_ERROR_NOT_UPLOADED);
    CHECK(strstr(rad_result_string(RAD_ERROR_NOT_UPLOADED), "no matrix uploaded") != NULL, "string '%s'",
          rad_result_string(RAD_ERROR_NOT_UPLOADED));
    CHECK(strcmp(rad_result_string(RAD_ERROR_NOT_UPLOADED), rad_result_string(RAD_ERROR_NO_MATRIX)) != 0,
          "the two codes say the same");

    CHECK_RESULT(rad_device_upload_matrix(dev, &sm.m), RAD_OK);
    /* NaN before any vector: refused, and there is still no vector to multiply */
    x2[4] = NAN;
    CHECK_RESULT(rad_device_upload_vector(dev, x2, len), RAD_ERROR_NONFINITE);
    CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_INVALID_ARGUMENT);
    x2[4] = 0.5f;

    /* counts in floats, exactly 3n */
    CHECK_RESULT(rad_device_upload_vector(dev, x, len - 1), RAD_ERROR_SIZE_MISMATCH);
    CHECK_RESULT(rad_device_upload_vector(dev, x, len + 1), RAD_ERROR_SIZE_MISMATCH);
    CHECK_RESULT(rad_device_upload_vector(dev, x, N), RAD_ERROR_SIZE_MISMATCH);
    CHECK_RESULT(rad_device_upload_vector(dev, x, 0), RAD_ERROR_SIZE_MISMATCH);
    CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_INVALID_ARGUMENT); /* none of those was taken */
    CHECK_RESULT(rad_device_upload_vector(dev, x, len), RAD_OK);
    CHECK_RESULT(rad_device_multiply(dev), RAD_OK);
    for (i = 0; i < len - 3; ++i) shorty[i] = -7.0f;
    CHECK_RESULT(rad_device_read_back(dev, shorty, len - 3), RAD_ERROR_SIZE_MISMATCH);
    CHECK(untouched(shorty, len - 3, -7.0f), "a refused read_back wrote to the buffer");
    CHECK_RESULT(rad_device_read_back(dev, y, len), RAD_OK);
    CHECK(matches(&sm.m, x, y), "read_back after upload_vector + multiply differs from S x");

    /* relight: a short output or input is refused before anything is taken or written */
    for (i = 0; i < len - 3; ++i) shorty[i] = -7.0f;
    CHECK_RESULT(rad_device_relight(dev, x2, len, shorty, len - 3), RAD_ERROR_SIZE_MISMATCH);
    CHECK(untouched(shorty, len - 3, -7.0f), "a refused relight wrote to the output");
    for (i = 0; i < len; ++i) y[i] = -7.0f;
    CHECK_RESULT(rad_device_relight(dev, x2, len - 3, y, len), RAD_ERROR_SIZE_MISMATCH);
    CHECK_RESULT(rad_device_relight(dev, x2, len + 3, y, len), RAD_ERROR_SIZE_MISMATCH);
    CHECK(untouched(y, len, -7.0f), "a refused relight wrote to the output");
    CHECK_RESULT(rad_device_relight(dev, NULL, len, y, len), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_device_relight(dev, x2, len, NULL, len), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_device_read_back(dev, NULL, len), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_device_upload_vector(NULL, x, len), RAD_ERROR_INVALID_ARGUMENT);

    /* NaN and +-Inf in direct: an error that changes nothing (the device keeps x) */
    {
        static const float bad[3] = {NAN, INFINITY, -INFINITY};
        int b;
        for (b = 0; b < 3; ++b) {
            x2[(size_t)(5 * b + 1) % len] = bad[b];
            for (i = 0; i < len; ++i) y[i] = -7.0f;
            CHECK_RESULT(rad_device_relight(dev, x2, len, y, len), RAD_ERROR_NONFINITE);
            CHECK(untouched(y, len, -7.0f), "a refused relight (%g) wrote to the output", (double)bad[b]);
            CHECK_RESULT(rad_device_upload_vector(dev, x2, len), RAD_ERROR_NONFINITE);
            x2[(size_t)(5 * b + 1) % len] = 0.25f;
        }
        CHECK_RESULT(rad_device_multiply(dev), RAD_OK);
        CHECK_RESULT(rad_device_read_back(dev, y, len), RAD_OK);
        CHECK(matches(&sm.m, x, y), "the refused vectors changed the device's input");
    }
    CHECK_RESULT(rad_device_relight(dev, x2, len, y, len), RAD_OK);
    CHECK(matches(&sm.m, x2, y), "relight differs from S x");

    /* a refused matrix leaves no matrix: the vector calls say so again */
    sm.m.rgb[1] = NULL;
    CHECK_RESULT(rad_device_upload_matrix(dev, &sm.m), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad_device_relight(dev, x, len, y, len), RAD_ERROR_NOT_UPLOADED);
    CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_NOT_UPLOADED);
    sm.m.rgb[1] = sm.planes[1];
    CHECK_RESULT(rad_device_upload_matrix(dev, &sm.m), RAD_OK);
    CHECK_RESULT(rad_device_multiply(dev), RAD_ERROR_INVALID_ARGUMENT); /* a new matrix needs a new vector */
    CHECK_RESULT(rad_device_relight(dev, x, len, y, len), RAD_OK);
    CHECK(matches(&sm.m, x, y), "relight after a re-upload differs from S x");
    TEST_END();
out:
    rad_device_destroy(dev);
    free(x);
    free(x2);
    free(y);
    free(shorty);
}

/* The one list (RAD_BACKEND_LIST) gives the enum, the names and their help string. */
static void backend_list(void)
{
    char joined[256] = "";
    int k, j;
    rad_device_desc dd;
    rad_device *dev = NULL;
    TEST_BEGIN("backend list: names, kinds and the help string agree");
    CHECK(RAD_BACKEND_CPU == 1 && RAD_BACKEND_GL == 2 && RAD_BACKEND_VK == 3 && RAD_BACKEND_CL == 4,
          "the enum values moved (they are ABI)");
    CHECK(strcmp(rad_backend_name(RAD_BACKEND_AUTO), "auto") == 0, "auto is '%s'", rad_backend_name(0));
    CHECK(rad_backend_from_name("auto") == RAD_BACKEND_AUTO, "from_name(auto)");
    for (k = RAD_BACKEND_AUTO + 1; k < RAD_BACKEND_COUNT; ++k) {
        const char *nm = rad_backend_name(k);
        CHECK(strcmp(nm, "unknown") != 0, "kind %d has no name", k);
        CHECK(rad_backend_from_name(nm) == k, "from_name(%s) = %d, not %d", nm, rad_backend_from_name(nm), k);
        for (j = 1; j < k; ++j) CHECK(strcmp(nm, rad_backend_name(j)) != 0, "kinds %d and %d share '%s'", j, k, nm);
        snprintf(joined + strlen(joined), sizeof joined - strlen(joined), "%s|", nm);
    }
    snprintf(joined + strlen(joined), sizeof joined - strlen(joined), "auto");
    CHECK(strcmp(joined, RAD_BACKEND_NAMES) == 0, "RAD_BACKEND_NAMES '%s', names '%s'", RAD_BACKEND_NAMES, joined);
    CHECK(strcmp(rad_backend_name(RAD_BACKEND_COUNT), "unknown") == 0, "past the end: '%s'",
          rad_backend_name(RAD_BACKEND_COUNT));
    CHECK(strcmp(rad_backend_name(-1), "unknown") == 0, "before the start");
    CHECK(rad_backend_from_name("cuda") == -1 && rad_backend_from_name(NULL) == -1, "unknown names");
    CHECK(!rad_backend_compiled(RAD_BACKEND_AUTO) && !rad_backend_compiled(RAD_BACKEND_COUNT), "compiled out of range");
    CHECK(rad_backend_compiled(RAD_BACKEND_CPU), "the CPU backend is in every default build");
    memset(&dd, 0, sizeof dd);
    dd.backend = RAD_BACKEND_COUNT;
    CHECK_RESULT(rad_device_create(&dd, &dev), RAD_ERROR_INVALID_ARGUMENT);
    dd.backend = -1;
    CHECK_RESULT(rad_device_create(&dd, &dev), RAD_ERROR_INVALID_ARGUMENT);
    CHECK(dev == NULL, "no device on failure");
    TEST_END();
}

/* The CPU backend's SIMD kernels are chosen at run time (no compiler flag): on a processor with
 * AVX2 + FMA the default device runs them, and RAD_DEVICE_PORTABLE turns them off. */
static void cpu_kernels(void)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    rad_device_info info;
    int simd = 0;
#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();
    simd = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
    TEST_BEGIN("device cpu: the SIMD kernels are chosen at run time");
    memset(&dd, 0, sizeof dd);
    dd.backend = RAD_BACKEND_CPU;
    CHECK_RESULT(rad_device_create(&dd, &dev), RAD_OK);
    if (dev) {
        CHECK_RESULT(rad_device_get_info(dev, &info), RAD_OK);
        printf("  cpu device: %s\n", info.name);
        if (simd) CHECK(strstr(info.name, "AVX") != NULL, "this processor has AVX2+FMA, the device runs '%s'", info.name);
        else CHECK(strstr(info.name, "portable") != NULL, "no AVX2 here, yet the device says '%s'", info.name);
        rad_device_destroy(dev);
        dev = NULL;
    }
    dd.flags = RAD_DEVICE_PORTABLE;
    CHECK_RESULT(rad_device_create(&dd, &dev), RAD_OK);
    if (dev) {
        CHECK_RESULT(rad_device_get_info(dev, &info), RAD_OK);
        CHECK(strstr(info.name, "portable") != NULL, "RAD_DEVICE_PORTABLE runs '%s'", info.name);
        rad_device_destroy(dev);
    }
    TEST_END();
}

/* One camera type (rad.h) for the tools' renderer and the GL frame API: these assignments only
 * compile when the types are the same. */
static void camera_type(void)
{
    rad_camera cam = rad_camera_cornell();
    rad_render_desc rd;
    TEST_BEGIN("camera: one public type, rad_camera in rad.h");
    memset(&rd, 0, sizeof rd);
    rd.camera = cam;
#ifdef RAD_WITH_GL
    {
        rad_gl_render_desc gd;
        memset(&gd, 0, sizeof gd);
        gd.camera = rd.camera;
        CHECK(memcmp(&gd.camera, &cam, sizeof cam) == 0, "the GL desc holds another camera");
    }
#endif
    CHECK(cam.fov_deg > 0.0f && cam.fov_deg < 180.0f, "fov %g", (double)cam.fov_deg);
    CHECK(sizeof(rad_camera) == 10 * sizeof(float), "rad_camera is %zu bytes", sizeof(rad_camera));
    TEST_END();
}

int main(void)
{
    int k, threads;
    rad_threads_hooks(&g_hooks, &threads);
    backend_list();
    cpu_kernels();
    camera_type();
    for (k = RAD_BACKEND_AUTO + 1; k < RAD_BACKEND_COUNT; ++k) {
        if (!rad_backend_compiled(k)) {
            char name[96];
            snprintf(name, sizeof name, "device %s: sizes, non-finite input and call order are checked",
                     rad_backend_name(k));
            TEST_SKIP(name, "not compiled into this build");
            continue;
        }
        device_api(k);
    }
    return TEST_EXIT();
}
