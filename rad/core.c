/* core.c - the version, result strings, allocation through the caller's hooks, logging, parallel
 * loops. */
#include "internal.h"

#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RAD__VERSION_TEXT(x) #x
#define RAD__VERSION_STR(x) RAD__VERSION_TEXT(x)

const char *rad_version(void)
{
    return RAD__VERSION_STR(RAD_VERSION_MAJOR) "." RAD__VERSION_STR(RAD_VERSION_MINOR) "." RAD__VERSION_STR(
        RAD_VERSION_PATCH);
}

uint32_t rad_version_number(void)
{
    return (uint32_t)RAD_VERSION_NUMBER;
}

const char *rad_result_string(rad_result result)
{
    switch (result) {
    case RAD_OK: return "ok";
    case RAD_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RAD_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RAD_ERROR_NONFINITE: return "non-finite value (NaN or Inf) in the input";
    case RAD_ERROR_EMPTY_SCENE: return "empty scene: no triangle with non-zero area";
    case RAD_ERROR_BAD_MATERIAL: return "bad material: albedo must be in [0,1) and emission >= 0";
    case RAD_ERROR_BAD_INDEX: return "index out of range";
    case RAD_ERROR_NOT_CONVERGENT: return "the bounce series does not converge (spectral radius >= 1, e.g. albedo 1 in a closed room)";
    case RAD_ERROR_IO: return "file input/output failed";
    case RAD_ERROR_FORMAT: return "not a valid .radb file (bad magic or corrupted field)";
    case RAD_ERROR_TRUNCATED: return "data truncated: shorter than its header says";
    case RAD_ERROR_VERSION: return "unsupported file version (written by a newer rad)";
    case RAD_ERROR_CRC: return "checksum mismatch: the data is corrupted";
    case RAD_ERROR_UNAVAILABLE: return "not available: backend or feature not compiled in, or no driver";
    case RAD_ERROR_CANCELLED: return "cancelled by the progress callback";
    case RAD_ERROR_LIMIT: return "a size or memory limit would be exceeded";
    case RAD_ERROR_BACKEND: return "the backend's driver reported a failure";
    case RAD_ERROR_BAD_LIGHT: return "bad light: an unknown type, or a value not finite, a negative intensity, a zero direction, a size or range out of range, or bad cone angles";
    case RAD_ERROR_SIZE_MISMATCH: return "matrix and vector sizes do not agree";
    case RAD_ERROR_NO_MATRIX: return "that matrix was not kept in this bake";
    case RAD_ERROR_NOT_UPLOADED: return "no matrix uploaded to this device (rad_device_upload_matrix first)";
    case RAD_ERROR_NOT_FOUND: return "not found: no material or emitter of that name";
    default: return "unknown error";
    }
}

void *rad__alloc(const rad_hooks *hooks, size_t size)
{
    if (size == 0) size = 1;
    if (hooks && hooks->allocator.alloc) return hooks->allocator.alloc(size, hooks->allocator.user);
    return malloc(size);
}

void *rad__calloc(const rad_hooks *hooks, size_t count, size_t size)
{
    size_t bytes;
    void *p;
    if (!rad__mul_size(count, size, &bytes)) return NULL;
    p = rad__alloc(hooks, bytes);
    if (p) memset(p, 0, bytes ? bytes : 1);
    return p;
}

void rad__free(const rad_hooks *hooks, void *ptr)
{
    if (!ptr) return;
    if (hooks && hooks->allocator.free) {
        hooks->allocator.free(ptr, hooks->allocator.user);
        return;
    }
    free(ptr);
}

int rad__mul_size(size_t a, size_t b, size_t *out)
{
    if (a != 0 && b > (size_t)-1 / a) return 0;
    *out = a * b;
    return 1;
}

int rad__add_size(size_t a, size_t b, size_t *out)
{
    if (b > (size_t)-1 - a) return 0;
    *out = a + b;
    return 1;
}

void rad__log(const rad_hooks *hooks, int level, const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    if (!hooks || !hooks->log) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    hooks->log(level, buf, hooks->log_user);
}

void rad__parallel_for(const rad_hooks *hooks, rad_task_fn fn, void *ctx, size_t count)
{
    if (count == 0) return;
    if (hooks && hooks->parallel_for) {
        hooks->parallel_for(fn, ctx, count, hooks->parallel_user);
        return;
    }
    fn(ctx, 0, count);
}

int rad__isfinite(double x)
{
    /* Portable without relying on C99 isfinite's macro edge cases under -ffast-math. */
    return x == x && x <= DBL_MAX && x >= -DBL_MAX;
}

void rad__frame(const double n[3], double t1[3], double t2[3])
{
    double sg = n[2] >= 0.0 ? 1.0 : -1.0, a = -1.0 / (sg + n[2]), b = n[0] * n[1] * a;
    t1[0] = 1.0 + sg * n[0] * n[0] * a;
    t1[1] = sg * b;
    t1[2] = -sg * n[0];
    t2[0] = b;
    t2[1] = sg + n[1] * n[1] * a;
    t2[2] = -n[1];
}

uint32_t rad__hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}
