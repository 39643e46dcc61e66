/* run_relight.c - one relight as rad relight, demo and sweep time it: direct light on the
 * patches, the matrix uploaded to a device, indirect = S * direct repeated and timed. */
#include "cli.h"
#ifdef RAD_WITH_GL
#include "gl/rad_gl.h"
#endif

#include <stdlib.h>
#include <string.h>

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static int relight_compute_impl(const rad_bake *bake, const rad_direct_desc *dd, const float *extra_direct, int backend, int matrix_kind,
                                uint32_t naive_k, int repeat, int direct_gl, const rad_hooks *hooks, rad_cli_relight_result *rr)
{
    rad_device_desc dev_desc;
    rad_device *dev = NULL;
    rad_matrix m;
    rad_bake_info info;
    rad_result r;
    double t, times[1000];
    int i;
    rad_bake_get_info(bake, &info);
    memset(rr, 0, sizeof *rr);
    rr->n = info.patch_count;
    rr->direct = calloc((size_t)rr->n * 3, sizeof(float));
    rr->indirect = calloc((size_t)rr->n * 3, sizeof(float));
    if (!rr->direct || !rr->indirect) return rad_cli_fail("out of memory");
    memset(&dev_desc, 0, sizeof dev_desc);
    dev_desc.backend = backend;
    dev_desc.hooks = *hooks;
    r = rad_device_create(&dev_desc, &dev);
    if (r) return rad_cli_fail("backend '%s': %s", rad_backend_name(backend), rad_result_string(r));
    rr->dev = dev;
    rr->backend = rad_device_backend(dev);
    t = rad_cli_now();
    if (direct_gl) {
#ifdef RAD_WITH_GL
        /* The paper's frame: lights through GL shadow maps; emitters do not change with the
         * lights, so their part comes from the CPU path (rad_gl.h). */
        rad_direct_desc emit = *dd;
        float *e = calloc((size_t)rr->n * 3, sizeof(float));
        size_t k;
        if (!e) return rad_cli_fail("out of memory");
        emit.lights = NULL;
        emit.light_count = 0;
        r = rad_gl_direct(dev, bake, dd, rr->direct);
        if (!r && !dd->skip_emitters) r = rad_bake_direct(bake, &emit, e);
        for (k = 0; !r && k < (size_t)rr->n * 3; ++k) rr->direct[k] += e[k];
        free(e);
#else
        r = RAD_ERROR_UNAVAILABLE;
#endif
    } else {
        r = rad_bake_direct(bake, dd, rr->direct);
    }
    if (r) return rad_cli_fail("direct light%s: %s", direct_gl ? " (GL shadow maps)" : "", rad_result_string(r));
    if (extra_direct) {
        size_t k;
        for (k = 0; k < (size_t)rr->n * 3; ++k) rr->direct[k] += extra_direct[k];
    }
    rr->t_direct = rad_cli_now() - t;
    {
        rad_device_info di;
        size_t k;
        if (rad_device_get_info(dev, &di) == RAD_OK) {
            for (k = 0; di.name[k] && k + 1 < sizeof rr->device; ++k)
                rr->device[k] = di.name[k] == '"' || di.name[k] == '\\' || (unsigned char)di.name[k] < 32 ? '_' : di.name[k];
            rr->device[k] = 0;
        }
    }
    /* The stored form: BC1 when the bake is compressed (unless asked otherwise), else float. */
    if (matrix_kind == 0) matrix_kind = info.format == RAD_FORMAT_BC1 ? RAD_MATRIX_BC1 : RAD_MATRIX_RGB_F32;
    r = rad_bake_get_matrix(bake, (uint32_t)matrix_kind, &m);
    if (r) {
        return rad_cli_fail("matrix: %s", rad_result_string(r));
    }
    if (matrix_kind == RAD_MATRIX_FORM_FACTORS_F32) m.bounces = naive_k;
    rr->matrix_kind = matrix_kind;
    t = rad_cli_now();
    r = rad_device_upload_matrix(dev, &m);
    rr->t_upload = rad_cli_now() - t;
    if (r) {
        return rad_cli_fail("upload matrix: %s", rad_result_string(r));
    }
    if (repeat < 1) repeat = 1;
    if (repeat > 1000) repeat = 1000;
    for (i = 0; i < repeat; ++i) {
        t = rad_cli_now();
        r = rad_device_relight(dev, rr->direct, (size_t)rr->n * 3, rr->indirect, (size_t)rr->n * 3);
        times[i] = rad_cli_now() - t;
        if (r) {
            return rad_cli_fail("relight: %s", rad_result_string(r));
        }
    }
    qsort(times, (size_t)repeat, sizeof(double), cmp_double);
    rr->t_multiply_median = times[repeat / 2];
    rr->t_multiply_min = times[0];
    rr->t_multiply_max = times[repeat - 1];
    return 0;
}

/* On failure nothing is left to free: the device and the buffers go with the error. */
int rad_cli_relight_compute(const rad_bake *bake, const rad_direct_desc *dd, int backend, int matrix_kind,
                            uint32_t naive_k, int repeat, int direct_gl, const float *extra_direct,
                            const rad_hooks *hooks, rad_cli_relight_result *rr)
{
    int rc = relight_compute_impl(bake, dd, extra_direct, backend, matrix_kind, naive_k, repeat, direct_gl, hooks, rr);
    if (rc) rad_cli_relight_free(rr);
    return rc;
}

void rad_cli_relight_free(rad_cli_relight_result *rr)
{
    rad_device_destroy(rr->dev);
    free(rr->direct);
    free(rr->indirect);
    memset(rr, 0, sizeof *rr);
}
