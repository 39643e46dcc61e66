/* backends.c - registry of the compiled-in backends and the rad_device API on top of it. */
#include "backend.h"
#include "internal.h"

#include <string.h>

struct rad_device {
    rad_hooks hooks;
    const rad__backend *backend;
    void *impl;
    uint32_t n;      /* size of the uploaded matrix, 0 before upload */
    int has_vector;
};

/* AUTO tries GPU backends first, then the CPU reference. */
static const rad__backend *const rad__backends[] = {
#ifdef RAD_WITH_GL
    &rad__backend_gl,
#endif
#ifdef RAD_WITH_VK
    &rad__backend_vk,
#endif
#ifdef RAD_WITH_CL
    &rad__backend_cl,
#endif
#ifdef RAD_WITH_CPU
    &rad__backend_cpu,
#endif
    NULL
};

static const rad__backend *rad__find_backend(int kind)
{
    size_t i;
    for (i = 0; rad__backends[i]; ++i)
        if (rad__backends[i]->kind == kind) return rad__backends[i];
    return NULL;
}

int rad_backend_compiled(int backend)
{
    return rad__find_backend(backend) != NULL;
}

const char *rad_backend_name(int backend)
{
    switch (backend) {
    case RAD_BACKEND_AUTO: return "auto";
    case RAD_BACKEND_CPU: return "cpu";
    case RAD_BACKEND_GL: return "gl";
    case RAD_BACKEND_VK: return "vk";
    case RAD_BACKEND_CL: return "cl";
    default: return "unknown";
    }
}

int rad_backend_from_name(const char *name)
{
    int k;
    if (!name) return -1;
    for (k = RAD_BACKEND_AUTO; k <= RAD_BACKEND_CL; ++k)
        if (strcmp(name, rad_backend_name(k)) == 0) return k;
    return -1;
}

rad_result rad_device_create(const rad_device_desc *desc, rad_device **out)
{
    rad_device *dev;
    rad_result r = RAD_ERROR_UNAVAILABLE;
    size_t i;
    if (!desc || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if (desc->backend < RAD_BACKEND_AUTO || desc->backend > RAD_BACKEND_CL) return RAD_ERROR_INVALID_ARGUMENT;
    dev = (rad_device *)rad__calloc(&desc->hooks, 1, sizeof *dev);
    if (!dev) return RAD_ERROR_OUT_OF_MEMORY;
    dev->hooks = desc->hooks;
    if (desc->backend == RAD_BACKEND_AUTO) {
        /* Pass 0: GPU APIs on hardware, then the CPU backend; pass 1: software GPU devices
         * (llvmpipe, lavapipe, PoCL), only when no CPU backend was compiled in. */
        int pass;
        for (pass = 0; pass < 2 && !dev->backend && r != RAD_ERROR_OUT_OF_MEMORY; ++pass)
            for (i = 0; rad__backends[i]; ++i) {
                rad_device_info info;
                r = rad__backends[i]->create(desc, &dev->impl);
                if (r == RAD_ERROR_OUT_OF_MEMORY) break;
                if (r != RAD_OK) continue;
                memset(&info, 0, sizeof info);
                if (rad__backends[i]->get_info) rad__backends[i]->get_info(dev->impl, &info);
                if (pass == 0 && info.software) {
                    rad__log(&desc->hooks, RAD_LOG_INFO, "auto: passing over %s on %s (a software device)",
                             rad__backends[i]->name, info.name);
                    rad__backends[i]->destroy(dev->impl);
                    dev->impl = NULL;
                    r = RAD_ERROR_UNAVAILABLE;
                    continue;
                }
                dev->backend = rad__backends[i];
                break;
            }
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

rad_result rad_device_upload_matrix(rad_device *dev, const rad_matrix *m)
{
    rad_result r;
    if (!dev || !m || m->n == 0) return RAD_ERROR_INVALID_ARGUMENT;
    r = dev->backend->upload_matrix(dev->impl, m);
    dev->n = r ? 0 : m->n;
    dev->has_vector = 0;
    return r;
}

rad_result rad_device_upload_vector(rad_device *dev, const float *x)
{
    rad_result r;
    if (!dev || !x) return RAD_ERROR_INVALID_ARGUMENT;
    if (!dev->n) return RAD_ERROR_NO_MATRIX;
    r = dev->backend->upload_vector(dev->impl, x);
    dev->has_vector = r == RAD_OK;
    return r;
}

rad_result rad_device_multiply(rad_device *dev)
{
    if (!dev) return RAD_ERROR_INVALID_ARGUMENT;
    if (!dev->n) return RAD_ERROR_NO_MATRIX;
    if (!dev->has_vector) return RAD_ERROR_INVALID_ARGUMENT;
    return dev->backend->multiply(dev->impl);
}

rad_result rad_device_read_back(rad_device *dev, float *y)
{
    if (!dev || !y) return RAD_ERROR_INVALID_ARGUMENT;
    if (!dev->n) return RAD_ERROR_NO_MATRIX;
    return dev->backend->read_back(dev->impl, y);
}

rad_result rad_device_relight(rad_device *dev, const float *direct, float *indirect)
{
    rad_result r = rad_device_upload_vector(dev, direct);
    if (!r) r = rad_device_multiply(dev);
    if (!r) r = rad_device_read_back(dev, indirect);
    return r;
}
