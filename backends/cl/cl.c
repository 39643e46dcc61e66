/* cl.c - the OpenCL backend: y = S x on any OpenCL 1.2 device (GPU first, then accelerator,
 * then CPU such as PoCL), with the exact semantics of the CPU reference (backends/cpu/cpu.c).
 *
 * Per multiply the host only enqueues: the write of x (upload_vector), a permute/planarise
 * kernel, one row kernel per matrix tile, a finishing kernel; read_back is one blocking read.
 * Everything else (program build at create; buffers, kernel objects and their arguments at
 * upload, plus one dry-run multiply so drivers that compile at first launch, like PoCL, do it
 * then) happens once. All state lives in the rad__cl object.
 *
 * BC1: OpenCL has no BC1 image format, so the kernel decodes blocks from a buffer with the CPU
 * reference's integer palette and the same 256-entry log tables (computed here with
 * rad_log_decode), then row_scale, the permutation and the outliers as cpu.c does. The result
 * equals the CPU backend up to float summation order.
 *
 * Tiling: no buffer may exceed CL_DEVICE_MAX_MEM_ALLOC_SIZE. The matrix is split into square
 * tiles of side T texels (T = largest multiple of 4 whose tile fits that limit, or the
 * caller's max_tile if smaller); each tile is its own buffer and kernel object, and the tiles
 * of a row are added in order on the in-order queue.
 *
 * Block-sparse BC1 (only the non-empty tiles stored, rad_matrix in rad.h): one kernel
 * (rad_bc1_sparse) per chunk of consecutive tile rows whose stored tiles fit one buffer; each
 * work group walks the stored tiles of its block row, so missing tiles cost neither memory nor
 * time. The tile index (row starts, columns) is one buffer each. */
#define CL_TARGET_OPENCL_VERSION 120
#ifdef __APPLE__
#include <OpenCL/opencl.h>
#else
#include <CL/cl.h>
#endif

#include "backend.h"
#include "internal.h"

#include "cl/rad_cl_kernels.h" /* generated: rad__cl_source[], one string per line */

#include <stdio.h>
#include <string.h>

/* Work-group sizes: the row kernels' reduction width (power of two) and the element-wise
 * kernels'. GPUs want a few warps per row; a CPU device (PoCL) runs a work group as loops
 * vectorised over work items, where fewer items mean less reduction overhead. */
#define RAD__CL_WG_GPU 128u
#define RAD__CL_WG_CPU 16u
#define RAD__CL_WE 64u

typedef struct rad__cl_tile {
    cl_mem buf;
    cl_kernel kernel;
    uint32_t rows;  /* block-sparse chunk: its block rows (one work group each) */
} rad__cl_tile;

typedef struct rad__cl {
    rad_hooks hooks;
    uint32_t flags;
    uint32_t max_tile_req; /* desc->max_tile, rounded down to a multiple of 4 (0 = none) */
    cl_platform_id platform;
    cl_device_id device;
    cl_context context;
    cl_command_queue queue;
    cl_program program;
    cl_ulong max_alloc;
    size_t wg, we;
    char name[128];
    int software;          /* a CPU device (PoCL's pthread device, Intel's CPU runtime) */
    /* the uploaded matrix (kind 0: none) */
    uint32_t kind, n, n4, bounces;
    uint32_t xs;          /* BC1: xp texels per channel (n4, or T tile_size when block-sparse) */
    uint32_t tile;        /* tile side in texels */
    uint32_t tiles_side;  /* tiles per side */
    size_t tile_count;
    rad__cl_tile *tiles;
    uint64_t device_bytes;
    cl_mem x, y;          /* 3n interleaved, original order */
    cl_mem xp, yp;        /* planar work vectors: BC1 3 n4 (permuted); float 3n (u and t) */
    cl_mem perm, inv, scale, orow, ocol, orgb, table, rho;
    int sparse;           /* BC1 block-sparse: tiles[] are chunks of tile rows */
    cl_mem trs, tcol;     /* block-sparse tile index */
    cl_kernel k_prep, k_finish, k_next; /* k_next: naive bounces after the first */
} rad__cl;

/* ------------------------------------------------------------ helpers */

static const char *rad__cl_error_name(cl_int e)
{
    switch (e) {
    case CL_SUCCESS: return "CL_SUCCESS";
    case CL_DEVICE_NOT_FOUND: return "CL_DEVICE_NOT_FOUND";
    case CL_DEVICE_NOT_AVAILABLE: return "CL_DEVICE_NOT_AVAILABLE";
    case CL_COMPILER_NOT_AVAILABLE: return "CL_COMPILER_NOT_AVAILABLE";
    case CL_MEM_OBJECT_ALLOCATION_FAILURE: return "CL_MEM_OBJECT_ALLOCATION_FAILURE";
    case CL_OUT_OF_RESOURCES: return "CL_OUT_OF_RESOURCES";
    case CL_OUT_OF_HOST_MEMORY: return "CL_OUT_OF_HOST_MEMORY";
    case CL_BUILD_PROGRAM_FAILURE: return "CL_BUILD_PROGRAM_FAILURE";
    case CL_INVALID_VALUE: return "CL_INVALID_VALUE";
    case CL_INVALID_DEVICE: return "CL_INVALID_DEVICE";
    case CL_INVALID_CONTEXT: return "CL_INVALID_CONTEXT";
    case CL_INVALID_COMMAND_QUEUE: return "CL_INVALID_COMMAND_QUEUE";
    case CL_INVALID_MEM_OBJECT: return "CL_INVALID_MEM_OBJECT";
    case CL_INVALID_BUFFER_SIZE: return "CL_INVALID_BUFFER_SIZE";
    case CL_INVALID_BUILD_OPTIONS: return "CL_INVALID_BUILD_OPTIONS";
    case CL_INVALID_PROGRAM_EXECUTABLE: return "CL_INVALID_PROGRAM_EXECUTABLE";
    case CL_INVALID_KERNEL_NAME: return "CL_INVALID_KERNEL_NAME";
    case CL_INVALID_KERNEL: return "CL_INVALID_KERNEL";
    case CL_INVALID_ARG_INDEX: return "CL_INVALID_ARG_INDEX";
    case CL_INVALID_ARG_VALUE: return "CL_INVALID_ARG_VALUE";
    case CL_INVALID_ARG_SIZE: return "CL_INVALID_ARG_SIZE";
    case CL_INVALID_KERNEL_ARGS: return "CL_INVALID_KERNEL_ARGS";
    case CL_INVALID_WORK_GROUP_SIZE: return "CL_INVALID_WORK_GROUP_SIZE";
    case CL_INVALID_WORK_ITEM_SIZE: return "CL_INVALID_WORK_ITEM_SIZE";
    case CL_INVALID_GLOBAL_WORK_SIZE: return "CL_INVALID_GLOBAL_WORK_SIZE";
    case CL_INVALID_OPERATION: return "CL_INVALID_OPERATION";
    case CL_INVALID_PLATFORM: return "CL_INVALID_PLATFORM";
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
    default: return "OpenCL error";
    }
}

/* Maps a failed call to a rad_result and logs it. */
static rad_result rad__cl_fail(const rad__cl *c, cl_int e, const char *what)
{
    rad__log(&c->hooks, RAD_LOG_ERROR, "cl: %s failed: %s (%d)", what, rad__cl_error_name(e), (int)e);
    if (e == CL_OUT_OF_HOST_MEMORY || e == CL_MEM_OBJECT_ALLOCATION_FAILURE || e == CL_OUT_OF_RESOURCES)
        return RAD_ERROR_OUT_OF_MEMORY;
    if (e == CL_INVALID_BUFFER_SIZE) return RAD_ERROR_LIMIT;
    return RAD_ERROR_BACKEND;
}

static size_t rad__cl_round_up(size_t v, size_t m)
{
    return (v + m - 1) / m * m;
}

/* Sends a long text (the build log) to the log in pieces, line by line where possible:
 * rad__log formats into 512 bytes. */
static void rad__cl_log_text(const rad__cl *c, int level, const char *title, const char *text)
{
    size_t len = strlen(text), pos = 0;
    rad__log(&c->hooks, level, "cl: %s", title);
    while (pos < len) {
        size_t end = pos, take;
        while (end < len && text[end] != '\n' && end - pos < 400) ++end;
        take = end - pos;
        if (take) rad__log(&c->hooks, level, "cl:   %.*s", (int)take, text + pos);
        pos = end < len && text[end] == '\n' ? end + 1 : end;
    }
}

/* The context's error callback (RAD_DEVICE_DEBUG only). May run on a driver thread; it only
 * reads the hooks, which do not change after create. */
static void CL_CALLBACK rad__cl_notify(const char *errinfo, const void *private_info, size_t cb, void *user)
{
    const rad__cl *c = (const rad__cl *)user;
    (void)private_info;
    (void)cb;
    rad__log(&c->hooks, RAD_LOG_ERROR, "cl: driver: %s", errinfo ? errinfo : "(no message)");
}

static void rad__cl_release_mem(cl_mem *m)
{
    if (*m) clReleaseMemObject(*m);
    *m = NULL;
}

static void rad__cl_release_kernel(cl_kernel *k)
{
    if (*k) clReleaseKernel(*k);
    *k = NULL;
}

/* Drops the uploaded matrix and everything made for it (the device stays usable). */
static void rad__cl_free_matrix(rad__cl *c)
{
    size_t t;
    if (c->queue) clFinish(c->queue); /* nothing in flight may still use the buffers */
    if (c->tiles) {
        for (t = 0; t < c->tile_count; ++t) {
            rad__cl_release_kernel(&c->tiles[t].kernel);
            rad__cl_release_mem(&c->tiles[t].buf);
        }
        rad__free(&c->hooks, c->tiles);
    }
    c->tiles = NULL;
    c->tile_count = 0;
    c->tiles_side = 0;
    rad__cl_release_kernel(&c->k_prep);
    rad__cl_release_kernel(&c->k_finish);
    rad__cl_release_kernel(&c->k_next);
    rad__cl_release_mem(&c->x);
    rad__cl_release_mem(&c->y);
    rad__cl_release_mem(&c->xp);
    rad__cl_release_mem(&c->yp);
    rad__cl_release_mem(&c->perm);
    rad__cl_release_mem(&c->inv);
    rad__cl_release_mem(&c->scale);
    rad__cl_release_mem(&c->orow);
    rad__cl_release_mem(&c->ocol);
    rad__cl_release_mem(&c->orgb);
    rad__cl_release_mem(&c->table);
    rad__cl_release_mem(&c->rho);
    rad__cl_release_mem(&c->trs);
    rad__cl_release_mem(&c->tcol);
    c->sparse = 0;
    c->kind = c->n = c->n4 = c->bounces = 0;
    c->device_bytes = 0;
}

/* A device buffer of size bytes (at least 4), filled from data when data != NULL (blocking,
 * so the caller's memory may go right after). */
static rad_result rad__cl_buffer(rad__cl *c, cl_mem_flags flags, size_t size, const void *data, cl_mem *out)
{
    cl_int e;
    if (size < 4) size = 4;
    if ((cl_ulong)size > c->max_alloc) {
        rad__log(&c->hooks, RAD_LOG_ERROR, "cl: a buffer of %lu bytes exceeds CL_DEVICE_MAX_MEM_ALLOC_SIZE (%lu)",
                 (unsigned long)size, (unsigned long)c->max_alloc);
        return RAD_ERROR_LIMIT;
    }
    *out = clCreateBuffer(c->context, flags, size, NULL, &e);
    if (!*out || e != CL_SUCCESS) {
        *out = NULL;
        return rad__cl_fail(c, e, "clCreateBuffer");
    }
    c->device_bytes += size;
    if (data) {
        e = clEnqueueWriteBuffer(c->queue, *out, CL_TRUE, 0, size, data, 0, NULL, NULL);
        if (e != CL_SUCCESS) return rad__cl_fail(c, e, "clEnqueueWriteBuffer");
    }
    return RAD_OK;
}

static rad_result rad__cl_kernel(rad__cl *c, const char *name, cl_kernel *out)
{
    cl_int e;
    *out = clCreateKernel(c->program, name, &e);
    if (!*out || e != CL_SUCCESS) {
        *out = NULL;
        return rad__cl_fail(c, e, "clCreateKernel");
    }
    return RAD_OK;
}

/* Sets arguments from a list of (size, pointer) pairs. */
typedef struct rad__cl_arg {
    size_t size;
    const void *value;
} rad__cl_arg;

static rad_result rad__cl_args(rad__cl *c, cl_kernel k, const rad__cl_arg *args, cl_uint count)
{
    cl_uint i;
    for (i = 0; i < count; ++i) {
        cl_int e = clSetKernelArg(k, i, args[i].size, args[i].value);
        if (e != CL_SUCCESS) return rad__cl_fail(c, e, "clSetKernelArg");
    }
    return RAD_OK;
}

#define RAD__CL_MEM(m) {sizeof(cl_mem), &(m)}
#define RAD__CL_UINT(u) {sizeof(cl_uint), &(u)}

/* Tile side for a matrix whose tile of side T takes T^2 * num / den bytes: the largest
 * multiple of 4 that fits CL_DEVICE_MAX_MEM_ALLOC_SIZE, or the caller's max_tile if smaller. */
static uint32_t rad__cl_tile_side(const rad__cl *c, uint64_t num, uint64_t den)
{
    uint64_t limit = (uint64_t)c->max_alloc / num * den, t = 4, step;
    /* greedy binary search over multiples of 4 (the predicate t^2 <= limit is monotone) */
    for (step = (uint64_t)1 << 30; step >= 4; step >>= 1)
        if ((t + step) * (t + step) <= limit) t += step;
    if (c->max_tile_req && c->max_tile_req < t) t = c->max_tile_req;
    return (uint32_t)t;
}

/* ------------------------------------------------------------ create / destroy */

static void rad__cl_destroy(void *impl)
{
    rad__cl *c = (rad__cl *)impl;
    rad_hooks hooks;
    if (!c) return;
    hooks = c->hooks;
    rad__cl_free_matrix(c);
    if (c->program) clReleaseProgram(c->program);
    if (c->queue) clReleaseCommandQueue(c->queue);
    if (c->context) clReleaseContext(c->context);
    rad__free(&hooks, c);
}

/* First usable device by type preference (GPU, accelerator, CPU) over all platforms. */
static rad_result rad__cl_pick_device(rad__cl *c)
{
    static const cl_device_type types[3] = {CL_DEVICE_TYPE_GPU, CL_DEVICE_TYPE_ACCELERATOR, CL_DEVICE_TYPE_CPU};
    cl_platform_id plats[16];
    cl_uint np = 0, p, d;
    cl_int e;
    int ti, seen = 0;
    e = clGetPlatformIDs(16, plats, &np);
    if (e != CL_SUCCESS || np == 0) {
        rad__log(&c->hooks, RAD_LOG_ERROR, "cl: no OpenCL platform found (%s): is an OpenCL driver (ICD) installed?",
                 e != CL_SUCCESS ? rad__cl_error_name(e) : "none listed");
        return RAD_ERROR_UNAVAILABLE;
    }
    if (np > 16) np = 16;
    for (ti = 0; ti < 3; ++ti)
        for (p = 0; p < np; ++p) {
            cl_device_id devs[16];
            cl_uint nd = 0;
            if (clGetDeviceIDs(plats[p], types[ti], 16, devs, &nd) != CL_SUCCESS) continue;
            if (nd > 16) nd = 16;
            for (d = 0; d < nd; ++d) {
                cl_bool avail = CL_FALSE, compiler = CL_FALSE, little = CL_FALSE;
                char dn[96] = "?";
                ++seen;
                clGetDeviceInfo(devs[d], CL_DEVICE_NAME, sizeof dn, dn, NULL);
                dn[sizeof dn - 1] = 0;
                clGetDeviceInfo(devs[d], CL_DEVICE_AVAILABLE, sizeof avail, &avail, NULL);
                clGetDeviceInfo(devs[d], CL_DEVICE_COMPILER_AVAILABLE, sizeof compiler, &compiler, NULL);
                clGetDeviceInfo(devs[d], CL_DEVICE_ENDIAN_LITTLE, sizeof little, &little, NULL);
                if (!avail || !compiler || !little) {
                    /* blocks and floats are sent as little-endian bytes */
                    rad__log(&c->hooks, RAD_LOG_WARN, "cl: skipping device '%s': %s", dn,
                             !avail ? "not available" : !compiler ? "no compiler" : "big-endian");
                    continue;
                }
                c->platform = plats[p];
                c->device = devs[d];
                return RAD_OK;
            }
        }
    rad__log(&c->hooks, RAD_LOG_ERROR, "cl: %s", seen ? "no usable OpenCL device (see warnings)"
                                                       : "no OpenCL device on any platform");
    return RAD_ERROR_UNAVAILABLE;
}

/* Builds the program with work-group size wg; logs the build log on failure (and always in
 * debug mode). */
static rad_result rad__cl_build(rad__cl *c, size_t wg)
{
    char opts[96];
    cl_int e, be;
    size_t log_size = 0;
    if (c->program) clReleaseProgram(c->program);
    /* the cast only drops the array's own const: the API reads the strings */
    c->program = clCreateProgramWithSource(c->context, (cl_uint)(sizeof rad__cl_source / sizeof rad__cl_source[0]),
                                           (const char **)rad__cl_source, NULL, &e);
    if (!c->program || e != CL_SUCCESS) {
        c->program = NULL;
        return rad__cl_fail(c, e, "clCreateProgramWithSource");
    }
    sprintf(opts, "-D RAD_WG=%u -D RAD_WE=%u", (unsigned)wg, (unsigned)c->we);
    be = clBuildProgram(c->program, 1, &c->device, opts, NULL, NULL);
    if (be != CL_SUCCESS || (c->flags & RAD_DEVICE_DEBUG)) {
        e = clGetProgramBuildInfo(c->program, c->device, CL_PROGRAM_BUILD_LOG, 0, NULL, &log_size);
        if (e == CL_SUCCESS && log_size > 1) {
            char *text = (char *)rad__alloc(&c->hooks, log_size + 1);
            if (text) {
                if (clGetProgramBuildInfo(c->program, c->device, CL_PROGRAM_BUILD_LOG, log_size, text, NULL) ==
                    CL_SUCCESS) {
                    text[log_size] = 0;
                    rad__cl_log_text(c, be != CL_SUCCESS ? RAD_LOG_ERROR : RAD_LOG_INFO, "kernel build log:", text);
                }
                rad__free(&c->hooks, text);
            }
        } else if (be == CL_SUCCESS) {
            rad__log(&c->hooks, RAD_LOG_INFO, "cl: kernel build log: (empty)");
        }
    }
    if (be != CL_SUCCESS) return rad__cl_fail(c, be, "clBuildProgram");
    return RAD_OK;
}

/* The largest work-group sizes the built kernels allow (CL_KERNEL_WORK_GROUP_SIZE): the row
 * kernels' least in *rows, the element-wise kernels' least in *elems. */
static rad_result rad__cl_kernel_wg(rad__cl *c, size_t *rows, size_t *elems)
{
    static const char *const names[7] = {"rad_bc1_tile",    "rad_f32_tile",   "rad_bc1_sparse", "rad_bc1_permute",
                                         "rad_bc1_finish", "rad_f32_planar", "rad_f32_output"};
    int i;
    *rows = *elems = (size_t)-1;
    for (i = 0; i < 7; ++i) {
        cl_kernel k;
        size_t v = 0, *least = i < 3 ? rows : elems;
        rad_result r = rad__cl_kernel(c, names[i], &k);
        cl_int e;
        if (r) return r;
        e = clGetKernelWorkGroupInfo(k, c->device, CL_KERNEL_WORK_GROUP_SIZE, sizeof v, &v, NULL);
        clReleaseKernel(k);
        if (e != CL_SUCCESS) return rad__cl_fail(c, e, "clGetKernelWorkGroupInfo");
        if (v < *least) *least = v;
    }
    return RAD_OK;
}

static rad_result rad__cl_create(const rad_device_desc *desc, void **impl)
{
    rad__cl *c;
    cl_context_properties props[3];
    cl_device_type type = 0;
    size_t max_wg = 0, items[3] = {0, 0, 0}, wg;
    char dev_name[96] = "?", plat_name[96] = "?", driver[48] = "?";
    cl_int e;
    rad_result r;
    *impl = NULL;
    c = (rad__cl *)rad__calloc(&desc->hooks, 1, sizeof *c);
    if (!c) return RAD_ERROR_OUT_OF_MEMORY;
    c->hooks = desc->hooks;
    c->flags = desc->flags;
    if (desc->max_tile) {
        c->max_tile_req = desc->max_tile < 4 ? 4 : desc->max_tile / 4 * 4;
        if (c->max_tile_req != desc->max_tile)
            rad__log(&c->hooks, RAD_LOG_WARN, "cl: max_tile %u is not a multiple of 4 (>= 4): using %u",
                     (unsigned)desc->max_tile, (unsigned)c->max_tile_req);
    }
    r = rad__cl_pick_device(c);
    if (r) goto fail;
    clGetDeviceInfo(c->device, CL_DEVICE_NAME, sizeof dev_name, dev_name, NULL);
    clGetPlatformInfo(c->platform, CL_PLATFORM_NAME, sizeof plat_name, plat_name, NULL);
    /* the driver's version too: a GPU run's report names the driver it measured */
    clGetDeviceInfo(c->device, CL_DRIVER_VERSION, sizeof driver, driver, NULL);
    dev_name[sizeof dev_name - 1] = plat_name[sizeof plat_name - 1] = driver[sizeof driver - 1] = 0;
    if (snprintf(c->name, sizeof c->name, "%s (%s, driver %s)", dev_name, plat_name, driver) >= (int)sizeof c->name)
        rad__log(&c->hooks, RAD_LOG_DEBUG, "cl: device name cut to %u bytes", (unsigned)sizeof c->name - 1);
    e = clGetDeviceInfo(c->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof c->max_alloc, &c->max_alloc, NULL);
    if (e == CL_SUCCESS) e = clGetDeviceInfo(c->device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
    if (e == CL_SUCCESS) e = clGetDeviceInfo(c->device, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof max_wg, &max_wg, NULL);
    if (e == CL_SUCCESS) e = clGetDeviceInfo(c->device, CL_DEVICE_MAX_WORK_ITEM_SIZES, sizeof items, items, NULL);
    if (e != CL_SUCCESS) {
        r = rad__cl_fail(c, e, "clGetDeviceInfo");
        goto fail;
    }
    if (items[0] && items[0] < max_wg) max_wg = items[0];
    /* pow2 work-group sizes not above the device's limit */
    c->software = (type & CL_DEVICE_TYPE_CPU) != 0;
    wg = c->software ? RAD__CL_WG_CPU : RAD__CL_WG_GPU;
    while (wg > 1 && wg > max_wg) wg >>= 1;
    c->we = RAD__CL_WE;
    while (c->we > 1 && c->we > max_wg) c->we >>= 1;
    props[0] = CL_CONTEXT_PLATFORM;
    props[1] = (cl_context_properties)c->platform;
    props[2] = 0;
    c->context = clCreateContext(props, 1, &c->device, (c->flags & RAD_DEVICE_DEBUG) ? rad__cl_notify : NULL,
                                 (c->flags & RAD_DEVICE_DEBUG) ? c : NULL, &e);
    if (!c->context || e != CL_SUCCESS) {
        c->context = NULL;
        r = e == CL_DEVICE_NOT_AVAILABLE ? RAD_ERROR_UNAVAILABLE : rad__cl_fail(c, e, "clCreateContext");
        if (r == RAD_ERROR_UNAVAILABLE) rad__log(&c->hooks, RAD_LOG_ERROR, "cl: device '%s' not available", c->name);
        goto fail;
    }
    c->queue = clCreateCommandQueue(c->context, c->device, 0, &e);
    if (!c->queue || e != CL_SUCCESS) {
        c->queue = NULL;
        r = rad__cl_fail(c, e, "clCreateCommandQueue");
        goto fail;
    }
    /* Build; if a kernel cannot run groups of the chosen size (registers, local memory),
     * rebuild with the size it allows. */
    for (;;) {
        size_t krows = 0, kelems = 0;
        r = rad__cl_build(c, wg);
        if (r) goto fail;
        r = rad__cl_kernel_wg(c, &krows, &kelems);
        if (r) goto fail;
        if ((krows >= wg || wg == 1) && (kelems >= c->we || c->we == 1)) break;
        while (wg > 1 && wg > krows) wg >>= 1;
        while (c->we > 1 && c->we > kelems) c->we >>= 1;
    }
    c->wg = wg;
    rad__log(&c->hooks, RAD_LOG_INFO, "cl: device %s, max alloc %lu MiB, work group %u", c->name,
             (unsigned long)(c->max_alloc >> 20), (unsigned)c->wg);
    *impl = c;
    return RAD_OK;
fail:
    rad__cl_destroy(c);
    return r;
}

/* ------------------------------------------------------------ upload */

/* Tile (ti, tj) of nb x nb units (blocks or elements) split by side ts: origin and extent. */
static void rad__cl_tile_rect(uint32_t nb, uint32_t ts, uint32_t ti, uint32_t tj, uint32_t *r0, uint32_t *c0,
                              uint32_t *h, uint32_t *w)
{
    *r0 = ti * ts;
    *c0 = tj * ts;
    *h = nb - *r0 < ts ? nb - *r0 : ts;
    *w = nb - *c0 < ts ? nb - *c0 : ts;
}

static rad_result rad__cl_alloc_tiles(rad__cl *c, uint32_t units, uint32_t unit_side)
{
    size_t count;
    c->tiles_side = (units + unit_side - 1) / unit_side;
    if (!rad__mul_size(c->tiles_side, c->tiles_side, &count)) return RAD_ERROR_LIMIT;
    c->tiles = (rad__cl_tile *)rad__calloc(&c->hooks, count, sizeof *c->tiles);
    if (!c->tiles) return RAD_ERROR_OUT_OF_MEMORY;
    c->tile_count = count;
    return RAD_OK;
}

/* Block-sparse BC1: chunks of consecutive tile rows, each chunk's stored tiles in one buffer (at
 * most CL_DEVICE_MAX_MEM_ALLOC_SIZE, and at most max_tile / tile_size tile rows when the caller
 * set max_tile, so tests can force several chunks), one rad_bc1_sparse kernel per chunk. */
static rad_result rad__cl_upload_sparse(rad__cl *c, const rad_matrix *m, uint32_t xs)
{
    uint32_t T = rad__tiles_side(m->n4, m->tile_size), tb = m->tile_size / 4, nb = m->n4 / 4, t0, t1, chunks = 0;
    uint32_t rows_cap = c->max_tile_req ? (c->max_tile_req / m->tile_size ? c->max_tile_req / m->tile_size : 1u) : T;
    size_t per = (size_t)tb * tb * 8, k;
    rad_result r;
    /* count the chunks first (the same greedy split as below) */
    for (t0 = 0; t0 < T; t0 = t1) {
        for (t1 = t0 + 1; t1 < T && t1 - t0 < rows_cap &&
                          (cl_ulong)(m->tile_row_start[t1 + 1] - m->tile_row_start[t0]) * per <= c->max_alloc;
             ++t1) {
        }
        if ((cl_ulong)(m->tile_row_start[t1] - m->tile_row_start[t0]) * per > c->max_alloc) {
            rad__log(&c->hooks, RAD_LOG_ERROR, "cl: one tile row of %lu bytes exceeds CL_DEVICE_MAX_MEM_ALLOC_SIZE",
                     (unsigned long)((m->tile_row_start[t1] - m->tile_row_start[t0]) * per));
            return RAD_ERROR_LIMIT;
        }
        ++chunks;
    }
    c->tiles = (rad__cl_tile *)rad__calloc(&c->hooks, chunks, sizeof *c->tiles);
    if (!c->tiles) return RAD_ERROR_OUT_OF_MEMORY;
    c->tile_count = chunks;
    c->sparse = 1;
    r = rad__cl_buffer(c, CL_MEM_READ_ONLY, ((size_t)T + 1) * sizeof(uint32_t), m->tile_row_start, &c->trs);
    if (!r)
        r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (m->tile_count ? m->tile_count : 1u) * sizeof(uint32_t),
                           m->tile_count ? (const void *)m->tile_col : NULL, &c->tcol);
    for (k = 0, t0 = 0; t0 < T && !r; t0 = t1, ++k) {
        rad__cl_tile *ch = &c->tiles[k];
        cl_uint k0, by0;
        size_t bytes;
        for (t1 = t0 + 1; t1 < T && t1 - t0 < rows_cap &&
                          (cl_ulong)(m->tile_row_start[t1 + 1] - m->tile_row_start[t0]) * per <= c->max_alloc;
             ++t1) {
        }
        k0 = m->tile_row_start[t0];
        by0 = t0 * tb;
        bytes = (size_t)(m->tile_row_start[t1] - k0) * per;
        ch->rows = (t1 * tb < nb ? t1 * tb : nb) - by0;
        r = rad__cl_buffer(c, CL_MEM_READ_ONLY, bytes, bytes ? (const uint8_t *)m->blocks + (size_t)k0 * per : NULL,
                           &ch->buf);
        if (!r) r = rad__cl_kernel(c, "rad_bc1_sparse", &ch->kernel);
        if (!r) {
            rad__cl_arg args[11] = {RAD__CL_MEM(ch->buf), RAD__CL_MEM(c->trs),   RAD__CL_MEM(c->tcol),
                                    RAD__CL_UINT(k0),     RAD__CL_UINT(tb),      RAD__CL_UINT(by0),
                                    RAD__CL_MEM(c->xp),   RAD__CL_UINT(xs),      RAD__CL_MEM(c->table),
                                    RAD__CL_MEM(c->yp),   RAD__CL_UINT(c->n4)};
            r = rad__cl_args(c, ch->kernel, args, 11);
        }
    }
    return r;
}

static rad_result rad__cl_upload_bc1(rad__cl *c, const rad_matrix *m, rad__prepared *p)
{
    size_t nb = m->n4 / 4, k, count = m->outlier_count;
    uint32_t *ocol = NULL, tb, ti, tj, n = m->n, n4 = m->n4;
    float *ones = NULL;
    rad_result r = RAD_OK;
    cl_uint acc, xs = p->xlen; /* xp stride per channel: n4, or T tile_size texels when block-sparse */
    /* the prepared outliers (by original row), columns back to original indices: the finish
     * kernel reads x in patch order */
    ocol = (uint32_t *)rad__calloc(&c->hooks, count ? count : 1, sizeof(uint32_t));
    if (!m->row_scale) ones = (float *)rad__calloc(&c->hooks, n, 3 * sizeof(float));
    if (!ocol || (!m->row_scale && !ones)) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (k = 0; k < count; ++k) ocol[k] = p->perm[p->ocol[k]];
    if (ones)
        for (k = 0; k < 3 * (size_t)n; ++k) ones[k] = 1.0f;

    c->kind = RAD_MATRIX_BC1;
    c->n = n;
    c->n4 = n4;
    c->xs = xs;
    c->tile = m->tile_row_start ? m->tile_size : rad__cl_tile_side(c, 1, 2); /* T^2 / 2 bytes per tile */
    tb = c->tile / 4;
    if (!m->tile_row_start) r = rad__cl_alloc_tiles(c, (uint32_t)nb, tb);
    if (r) goto done;
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, 3 * (size_t)n * sizeof(float), NULL, &c->x);
    if (!r) r = rad__cl_buffer(c, CL_MEM_WRITE_ONLY, 3 * (size_t)n * sizeof(float), NULL, &c->y);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_WRITE, 3 * (size_t)xs * sizeof(float), NULL, &c->xp);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_WRITE, 3 * (size_t)n4 * sizeof(float), NULL, &c->yp);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (size_t)n * sizeof(uint32_t), m->perm, &c->perm);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (size_t)n * sizeof(uint32_t), p->inv, &c->inv);
    if (!r)
        r = rad__cl_buffer(c, CL_MEM_READ_ONLY, 3 * (size_t)n * sizeof(float), m->row_scale ? m->row_scale : ones,
                           &c->scale);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, ((size_t)n + 1) * sizeof(uint32_t), p->orow, &c->orow);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (count ? count : 1) * sizeof(uint32_t), ocol, &c->ocol);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (count ? count : 1) * 3 * sizeof(float), p->orgb, &c->orgb);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, sizeof p->table, p->table, &c->table);
    if (!r && m->tile_row_start) r = rad__cl_upload_sparse(c, m, xs);
    if (r) goto done;
    for (ti = 0; ti < c->tiles_side && !r; ++ti)
        for (tj = 0; tj < c->tiles_side && !r; ++tj) {
            rad__cl_tile *t = &c->tiles[(size_t)ti * c->tiles_side + tj];
            uint32_t br0, bc0, bh, bw, row0, col0;
            size_t buf_origin[3] = {0, 0, 0}, host_origin[3], region[3];
            cl_int e;
            rad__cl_tile_rect((uint32_t)nb, tb, ti, tj, &br0, &bc0, &bh, &bw);
            r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (size_t)bh * bw * 8, NULL, &t->buf);
            if (r) break;
            host_origin[0] = (size_t)bc0 * 8;
            host_origin[1] = br0;
            host_origin[2] = 0;
            region[0] = (size_t)bw * 8;
            region[1] = bh;
            region[2] = 1;
            e = clEnqueueWriteBufferRect(c->queue, t->buf, CL_TRUE, buf_origin, host_origin, region, (size_t)bw * 8, 0,
                                         nb * 8, 0, m->blocks, 0, NULL, NULL);
            if (e != CL_SUCCESS) {
                r = rad__cl_fail(c, e, "clEnqueueWriteBufferRect");
                break;
            }
            r = rad__cl_kernel(c, "rad_bc1_tile", &t->kernel);
            if (r) break;
            row0 = br0;
            col0 = bc0 * 4;
            acc = tj > 0;
            {
                rad__cl_arg args[9] = {RAD__CL_MEM(t->buf), RAD__CL_UINT(bw), RAD__CL_UINT(row0), RAD__CL_UINT(col0),
                                       RAD__CL_MEM(c->xp),  RAD__CL_MEM(c->table), RAD__CL_MEM(c->yp),
                                       RAD__CL_UINT(n4),    RAD__CL_UINT(acc)};
                r = rad__cl_args(c, t->kernel, args, 9);
            }
        }
    if (r) goto done;
    r = rad__cl_kernel(c, "rad_bc1_permute", &c->k_prep);
    if (!r) {
        /* the permute writes xs texels per channel: zeros past n, so padded tiles read 0 */
        rad__cl_arg args[5] = {RAD__CL_MEM(c->x), RAD__CL_MEM(c->perm), RAD__CL_MEM(c->xp), RAD__CL_UINT(n),
                               RAD__CL_UINT(xs)};
        r = rad__cl_args(c, c->k_prep, args, 5);
    }
    if (!r) r = rad__cl_kernel(c, "rad_bc1_finish", &c->k_finish);
    if (!r) {
        rad__cl_arg args[10] = {RAD__CL_MEM(c->yp),   RAD__CL_MEM(c->inv),  RAD__CL_MEM(c->scale), RAD__CL_MEM(c->orow),
                                RAD__CL_MEM(c->ocol), RAD__CL_MEM(c->orgb), RAD__CL_MEM(c->x),     RAD__CL_MEM(c->y),
                                RAD__CL_UINT(n),      RAD__CL_UINT(n4)};
        r = rad__cl_args(c, c->k_finish, args, 10);
    }
done:
    rad__free(&c->hooks, ocol);
    rad__free(&c->hooks, ones);
    if (r) rad__cl_free_matrix(c);
    return r;
}

static rad_result rad__cl_upload_f32(rad__cl *c, const rad_matrix *m)
{
    uint32_t n = m->n, planes = m->kind == RAD_MATRIX_RGB_F32 ? 3u : 1u, ti, tj, p;
    cl_uint zero = 0, one = 1, has_rho = planes == 1;
    rad_result r;
    c->kind = m->kind; /* rad__matrix_prepare checked the view */
    c->n = n;
    c->bounces = planes == 1 ? m->bounces : 1;
    c->tile = rad__cl_tile_side(c, 4 * planes, 1); /* 4 planes T^2 bytes per tile */
    r = rad__cl_alloc_tiles(c, n, c->tile);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, 3 * (size_t)n * sizeof(float), NULL, &c->x);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_WRITE, 3 * (size_t)n * sizeof(float), NULL, &c->y);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_WRITE, 3 * (size_t)n * sizeof(float), NULL, &c->xp);
    if (!r) r = rad__cl_buffer(c, CL_MEM_READ_WRITE, 3 * (size_t)n * sizeof(float), NULL, &c->yp);
    if (!r && has_rho) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, 3 * (size_t)n * sizeof(float), m->rho, &c->rho);
    if (!r && !has_rho) r = rad__cl_buffer(c, CL_MEM_READ_ONLY, 4, NULL, &c->rho); /* unused argument */
    for (ti = 0; ti < c->tiles_side && !r; ++ti)
        for (tj = 0; tj < c->tiles_side && !r; ++tj) {
            rad__cl_tile *t = &c->tiles[(size_t)ti * c->tiles_side + tj];
            uint32_t r0, c0, th, tw;
            cl_uint acc = tj > 0;
            rad__cl_tile_rect(n, c->tile, ti, tj, &r0, &c0, &th, &tw);
            r = rad__cl_buffer(c, CL_MEM_READ_ONLY, (size_t)planes * th * tw * sizeof(float), NULL, &t->buf);
            for (p = 0; p < planes && !r; ++p) {
                size_t buf_origin[3] = {0, 0, 0}, host_origin[3], region[3];
                cl_int e;
                buf_origin[1] = (size_t)p * th;
                host_origin[0] = (size_t)c0 * sizeof(float);
                host_origin[1] = r0;
                host_origin[2] = 0;
                region[0] = (size_t)tw * sizeof(float);
                region[1] = th;
                region[2] = 1;
                e = clEnqueueWriteBufferRect(c->queue, t->buf, CL_TRUE, buf_origin, host_origin, region,
                                             (size_t)tw * sizeof(float), 0, (size_t)n * sizeof(float), 0,
                                             planes == 3 ? (const void *)m->rgb[p] : (const void *)m->f, 0, NULL, NULL);
                if (e != CL_SUCCESS) r = rad__cl_fail(c, e, "clEnqueueWriteBufferRect");
            }
            if (!r) r = rad__cl_kernel(c, "rad_f32_tile", &t->kernel);
            if (!r) {
                rad__cl_arg args[10] = {RAD__CL_MEM(t->buf), RAD__CL_UINT(th),   RAD__CL_UINT(tw),   RAD__CL_UINT(planes),
                                        RAD__CL_UINT(r0),    RAD__CL_UINT(c0),   RAD__CL_MEM(c->xp), RAD__CL_MEM(c->yp),
                                        RAD__CL_UINT(n),     RAD__CL_UINT(acc)};
                r = rad__cl_args(c, t->kernel, args, 10);
            }
        }
    if (!r) r = rad__cl_kernel(c, "rad_f32_planar", &c->k_prep);
    if (!r) {
        rad__cl_arg args[5] = {RAD__CL_MEM(c->x), RAD__CL_MEM(c->rho), RAD__CL_MEM(c->xp), RAD__CL_UINT(n),
                               RAD__CL_UINT(has_rho)};
        r = rad__cl_args(c, c->k_prep, args, 5);
    }
    /* output after the first product (y = t) and after later bounces (y += t) */
    if (!r) r = rad__cl_kernel(c, "rad_f32_output", &c->k_finish);
    if (!r) {
        rad__cl_arg args[7] = {RAD__CL_MEM(c->yp), RAD__CL_MEM(c->rho), RAD__CL_MEM(c->xp), RAD__CL_MEM(c->y),
                               RAD__CL_UINT(n),    RAD__CL_UINT(zero),  RAD__CL_UINT(has_rho)};
        r = rad__cl_args(c, c->k_finish, args, 7);
    }
    if (!r && has_rho) r = rad__cl_kernel(c, "rad_f32_output", &c->k_next);
    if (!r && has_rho) {
        rad__cl_arg args[7] = {RAD__CL_MEM(c->yp), RAD__CL_MEM(c->rho), RAD__CL_MEM(c->xp), RAD__CL_MEM(c->y),
                               RAD__CL_UINT(n),    RAD__CL_UINT(one),   RAD__CL_UINT(has_rho)};
        r = rad__cl_args(c, c->k_next, args, 7);
    }
    if (r) rad__cl_free_matrix(c);
    return r;
}

static rad_result rad__cl_multiply(void *impl);

/* One multiply of x = 0 at upload: drivers that compile kernels at first launch (PoCL builds
 * the work-group functions per launch shape, ~0.5 s cold) do it here, not in the first frame,
 * and any launch error shows up at upload. */
static rad_result rad__cl_warm_up(rad__cl *c)
{
    const float zero = 0.0f;
    cl_int e = clEnqueueFillBuffer(c->queue, c->x, &zero, sizeof zero, 0, 3 * (size_t)c->n * sizeof(float), 0, NULL, NULL);
    rad_result r;
    if (e != CL_SUCCESS) return rad__cl_fail(c, e, "clEnqueueFillBuffer");
    r = rad__cl_multiply(c);
    if (r) return r;
    e = clFinish(c->queue);
    return e == CL_SUCCESS ? RAD_OK : rad__cl_fail(c, e, "clFinish");
}

static rad_result rad__cl_upload_matrix(void *impl, const rad_matrix *m, rad__prepared *p)
{
    rad__cl *c = (rad__cl *)impl;
    rad_result r;
    rad__cl_free_matrix(c);
    if (m->kind == RAD_MATRIX_BC1) r = rad__cl_upload_bc1(c, m, p);
    else r = rad__cl_upload_f32(c, m);
    if (!r) {
        r = rad__cl_warm_up(c);
        if (r) rad__cl_free_matrix(c);
    }
    return r;
}

/* ------------------------------------------------------------ per frame */

static rad_result rad__cl_upload_vector(void *impl, const float *x)
{
    rad__cl *c = (rad__cl *)impl;
    /* blocking: the caller may reuse x as soon as this returns */
    cl_int e = clEnqueueWriteBuffer(c->queue, c->x, CL_TRUE, 0, 3 * (size_t)c->n * sizeof(float), x, 0, NULL, NULL);
    return e == CL_SUCCESS ? RAD_OK : rad__cl_fail(c, e, "clEnqueueWriteBuffer (x)");
}

static rad_result rad__cl_run(rad__cl *c, cl_kernel k, size_t global, size_t local)
{
    cl_int e = clEnqueueNDRangeKernel(c->queue, k, 1, NULL, &global, &local, 0, NULL, NULL);
    return e == CL_SUCCESS ? RAD_OK : rad__cl_fail(c, e, "clEnqueueNDRangeKernel");
}

/* The tile kernels in row-major tile order: tile (ti, 0) writes, the others of row ti add. */
static rad_result rad__cl_run_tiles(rad__cl *c)
{
    uint32_t ti, tj, units = c->kind == RAD_MATRIX_BC1 ? c->n4 / 4 : c->n;
    uint32_t side = c->kind == RAD_MATRIX_BC1 ? c->tile / 4 : c->tile;
    rad_result r = RAD_OK;
    if (c->sparse) {
        size_t k;
        for (k = 0; k < c->tile_count && !r; ++k)
            r = rad__cl_run(c, c->tiles[k].kernel, (size_t)c->tiles[k].rows * c->wg, c->wg);
        return r;
    }
    for (ti = 0; ti < c->tiles_side && !r; ++ti) {
        uint32_t h = units - ti * side < side ? units - ti * side : side;
        for (tj = 0; tj < c->tiles_side && !r; ++tj)
            r = rad__cl_run(c, c->tiles[(size_t)ti * c->tiles_side + tj].kernel, (size_t)h * c->wg, c->wg);
    }
    return r;
}

static rad_result rad__cl_multiply(void *impl)
{
    rad__cl *c = (rad__cl *)impl;
    rad_result r;
    uint32_t b;
    cl_int e;
    if (c->kind == RAD_MATRIX_BC1) {
        r = rad__cl_run(c, c->k_prep, rad__cl_round_up(c->xs, c->we), c->we);
        if (!r) r = rad__cl_run_tiles(c);
        if (!r) r = rad__cl_run(c, c->k_finish, rad__cl_round_up(c->n, c->we), c->we);
    } else {
        /* naive: u = rho o x; per bounce t = F u, then y (+)= t and u = rho o t.
         * float S: u = x, t = S u, y = t. */
        r = rad__cl_run(c, c->k_prep, rad__cl_round_up(c->n, c->we), c->we);
        for (b = 0; b < c->bounces && !r; ++b) {
            r = rad__cl_run_tiles(c);
            if (!r) r = rad__cl_run(c, b == 0 ? c->k_finish : c->k_next, rad__cl_round_up(c->n, c->we), c->we);
        }
    }
    if (r) return r;
    e = clFlush(c->queue); /* start the work; read_back waits for it */
    return e == CL_SUCCESS ? RAD_OK : rad__cl_fail(c, e, "clFlush");
}

static rad_result rad__cl_read_back(void *impl, float *y)
{
    rad__cl *c = (rad__cl *)impl;
    cl_int e = clEnqueueReadBuffer(c->queue, c->y, CL_TRUE, 0, 3 * (size_t)c->n * sizeof(float), y, 0, NULL, NULL);
    return e == CL_SUCCESS ? RAD_OK : rad__cl_fail(c, e, "clEnqueueReadBuffer (y)");
}

static void rad__cl_get_info(void *impl, rad_device_info *info)
{
    const rad__cl *c = (const rad__cl *)impl;
    memcpy(info->name, c->name, sizeof info->name < sizeof c->name ? sizeof info->name : sizeof c->name);
    info->name[sizeof info->name - 1] = 0;
    /* before an upload: the side a BC1 matrix would get */
    info->max_tile = c->kind ? c->tile : rad__cl_tile_side(c, 1, 2);
    info->tiles = (uint32_t)c->tile_count;
    info->device_bytes = c->device_bytes;
    info->software = c->software;
}

const rad__backend rad__backend_cl = {
    RAD_BACKEND_CL, "cl", RAD__CAP_ALL_VIEWS, rad__cl_create, rad__cl_destroy, rad__cl_upload_matrix,
    rad__cl_upload_vector, rad__cl_multiply, rad__cl_read_back, rad__cl_get_info
};
