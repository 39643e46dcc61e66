/* backends.c - registry of the compiled-in backends and the rad_device API on top of it. Both
 * are derived from RAD_BACKEND_LIST (rad.h): a new backend needs no line here. */
#include "backend.h"
#include "internal.h"

#include <float.h>
#include <string.h>

struct rad_device {
    rad_hooks hooks;
    const rad__backend *backend;
    void *impl;
    uint32_t n;      /* size of the uploaded matrix, 0 before upload */
    int has_vector;
};

/* Indexed by kind: the table of a compiled-in backend, NULL for AUTO and the others. */
#define RAD__BACKEND_ENTRY(id, name) RAD__CAT(RAD__ENTRY_, RAD__WITH(id))(rad__backend_##name),
#define RAD__ENTRY_0(table) NULL
#define RAD__ENTRY_1(table) &table
static const rad__backend *const rad__backends[RAD_BACKEND_COUNT] = {NULL, RAD_BACKEND_LIST(RAD__BACKEND_ENTRY)};
#undef RAD__BACKEND_ENTRY

#define RAD__BACKEND_NAME(id, name) #name,
static const char *const rad__backend_names[RAD_BACKEND_COUNT] = {"auto", RAD_BACKEND_LIST(RAD__BACKEND_NAME)};
#undef RAD__BACKEND_NAME

static const rad__backend *rad__find_backend(int kind)
{
    return kind > RAD_BACKEND_AUTO && kind < RAD_BACKEND_COUNT ? rad__backends[kind] : NULL;
}

int rad_backend_compiled(int backend)
{
    return rad__find_backend(backend) != NULL;
}

uint32_t rad__backend_caps(int backend)
{
    const rad__backend *b = rad__find_backend(backend);
    return b ? b->caps : 0u;
}

const char *rad_backend_name(int backend)
{
    return backend >= RAD_BACKEND_AUTO && backend < RAD_BACKEND_COUNT ? rad__backend_names[backend] : "unknown";
}

int rad_backend_from_name(const char *name)
{
    int k;
    if (!name) return -1;
    for (k = RAD_BACKEND_AUTO; k < RAD_BACKEND_COUNT; ++k)
        if (strcmp(name, rad__backend_names[k]) == 0) return k;
    return -1;
}

/* AUTO, in list order within each pass: 0, GPU APIs on hardware devices; 1, the host (CPU)
 * backends; 2, GPU APIs on software devices (llvmpipe, lavapipe, PoCL), which pass 0 passed
 * over. The first device that starts is kept. */
static rad_result rad__create_auto(const rad_device_desc *desc, rad_device *dev)
{
    rad_result r = RAD_ERROR_UNAVAILABLE, e;
    int pass, k;
    for (pass = 0; pass < 3; ++pass)
        for (k = RAD_BACKEND_AUTO + 1; k < RAD_BACKEND_COUNT; ++k) {
            const rad__backend *b = rad__backends[k];
            rad_device_info info;
            if (!b || (pass == 1) != ((b->caps & RAD__CAP_HOST) != 0)) continue;
            e = b->create(desc, &dev->impl);
            if (e == RAD_ERROR_OUT_OF_MEMORY) return e;
            if (e != RAD_OK) {
                r = e;
                continue;
            }
            memset(&info, 0, sizeof info);
            if (b->get_info) b->get_info(dev->impl, &info);
            if (pass == 0 && info.software) {
                rad__log(&desc->hooks, RAD_LOG_INFO, "auto: passing over %s on %s (a software device)", b->name,
                         info.name);
                b->destroy(dev->impl);
                dev->impl = NULL;
                continue;
            }
            dev->backend = b;
            return RAD_OK;
        }
    return r;
}

rad_result rad_device_create(const rad_device_desc *desc, rad_device **out)
{
    rad_device *dev;
    rad_result r = RAD_ERROR_UNAVAILABLE;
    if (!desc || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if (desc->backend < RAD_BACKEND_AUTO || desc->backend >= RAD_BACKEND_COUNT) return RAD_ERROR_INVALID_ARGUMENT;
    dev = (rad_device *)rad__calloc(&desc->hooks, 1, sizeof *dev);
    if (!dev) return RAD_ERROR_OUT_OF_MEMORY;
    dev->hooks = desc->hooks;
    if (desc->backend == RAD_BACKEND_AUTO) {
        r = rad__create_auto(desc, dev);
    } else {
        const rad__backend *b = rad__find_backend(desc->backend);
        if (b) {
            r = b->create(desc, &dev->impl);
            if (r == RAD_OK) dev->backend = b;
        } else {
            rad__log(&desc->hooks, RAD_LOG_ERROR, "backend '%s' is not compiled into this build",
                     rad_backend_name(desc->backend));
        }
    }
    if (!dev->backend) {
        rad__free(&desc->hooks, dev);
        return r;
    }
    *out = dev;
    return RAD_OK;
}

void rad_device_destroy(rad_device *dev)
{
    rad_hooks hooks;
    if (!dev) return;
    hooks = dev->hooks;
    dev->backend->destroy(dev->impl);
    rad__free(&hooks, dev);
}

int rad_device_backend(const rad_device *dev)
{
    return dev ? dev->backend->kind : RAD_BACKEND_AUTO;
}

/* The backend's state behind a device, for backend-specific APIs (backends/gl/rad_gl.h). */
void *rad__device_impl(rad_device *dev)
{
    return dev ? dev->impl : NULL;
}

rad_result rad_device_get_info(const rad_device *dev, rad_device_info *info)
{
    if (!dev || !info) return RAD_ERROR_INVALID_ARGUMENT;
    memset(info, 0, sizeof *info);
    if (dev->backend->get_info) dev->backend->get_info(dev->impl, info);
    info->backend = dev->backend->kind;
    info->name[sizeof info->name - 1] = 0;
    return RAD_OK;
}

/* The view is checked and its tables built once here (matrix.c), for every backend. */
rad_result rad_device_upload_matrix(rad_device *dev, const rad_matrix *m)
{
    rad__prepared p;
    rad_result r;
    if (!dev || !m || m->n == 0) return RAD_ERROR_INVALID_ARGUMENT;
    dev->n = 0;
    dev->has_vector = 0;
    r = rad__matrix_prepare(&dev->hooks, m, dev->backend->caps, &p);
    if (!r) r = dev->backend->upload_matrix(dev->impl, m, &p);
    rad__matrix_release(&dev->hooks, &p);
    if (!r) dev->n = m->n;
    return r;
}

/* The checks every vector call shares: a matrix, and count = 3n. */
static rad_result rad__device_vector_check(const rad_device *dev, const float *v, size_t count)
{
    if (!dev || !v) return RAD_ERROR_INVALID_ARGUMENT;
    if (!dev->n) return RAD_ERROR_NOT_UPLOADED;
    return count == 3 * (size_t)dev->n ? RAD_OK : RAD_ERROR_SIZE_MISMATCH;
}

rad_result rad_device_upload_vector(rad_device *dev, const float *x, size_t count)
{
    rad_result r = rad__device_vector_check(dev, x, count);
    size_t i;
    if (r) return r;
    /* before the backend sees it: a refused vector leaves the device as it was */
    for (i = 0; i < count; ++i)
        if (!(x[i] >= -FLT_MAX && x[i] <= FLT_MAX)) return RAD_ERROR_NONFINITE;
    r = dev->backend->upload_vector(dev->impl, x);
    dev->has_vector = r == RAD_OK;
    return r;
}

rad_result rad_device_multiply(rad_device *dev)
{
    if (!dev) return RAD_ERROR_INVALID_ARGUMENT;
    if (!dev->n) return RAD_ERROR_NOT_UPLOADED;
    if (!dev->has_vector) return RAD_ERROR_INVALID_ARGUMENT;
    return dev->backend->multiply(dev->impl);
}

rad_result rad_device_read_back(rad_device *dev, float *y, size_t count)
{
    rad_result r = rad__device_vector_check(dev, y, count);
    return r ? r : dev->backend->read_back(dev->impl, y);
}

rad_result rad_device_relight(rad_device *dev, const float *direct, size_t direct_count, float *indirect,
                              size_t indirect_count)
{
    /* both sizes first: a short output is refused before the input is taken */
    rad_result r = rad__device_vector_check(dev, indirect, indirect_count);
    if (!r) r = rad_device_upload_vector(dev, direct, direct_count);
    if (!r) r = rad_device_multiply(dev);
    if (!r) r = rad_device_read_back(dev, indirect, indirect_count);
    return r;
}
