/* vk.c - the Vulkan 1.1 compute backend: y = S x with S as a BC1 texture decoded by the
 * sampler (RAD_MATRIX_BC1), float RGB planes (RAD_MATRIX_RGB_F32) or the naive k-bounce
 * products of F (RAD_MATRIX_FORM_FACTORS_F32). Semantics follow backends/cpu/cpu.c.
 *
 * Layout on the device: the n4 x n4 matrix (n rounded up to 4 for the float kinds) is cut into
 * nt x nt tiles of side te <= T, T = min(device limit, desc->max_tile); tiles live in a few
 * "chunks" (BC1: 2D array images, one tile per layer; otherwise storage buffers holding whole
 * tiles), so n is bounded by memory, not by one resource. One multiply is:
 *   prep    xp = x in the matrix's order (permuted for BC1, times rho for the naive bounces)
 *   tile    one dispatch per chunk: part[tj][row] = tile (ti, tj) . xp, shared-memory tree sums
 *   finish  y[perm[a]] = row_scale * sum_tj part[tj][a] + the row's outliers (CSR by row)
 * (tile + finish repeated per bounce for the naive kind), then y is copied to a host-visible
 * buffer. The command buffer is recorded once per upload; multiply only submits it.
 * A block-sparse BC1 view keeps only its stored tiles (one layer each) and its tile index in a
 * storage buffer; a work group per block row walks that row's stored tiles (docs/backends.md).
 *
 * x and y go through persistently mapped HOST_VISIBLE | HOST_COHERENT buffers (the spec
 * guarantees such a type for every buffer), so no flush/invalidate is needed. Driver host
 * allocations use the driver's allocator (no VkAllocationCallbacks): the library's hooks see
 * only this backend's own allocations. */
#include "backend.h"
#include "internal.h"
#include "tiles.h"

#include <vulkan/vulkan.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "vk/prep.h"
#include "vk/finish.h"
#include "vk/tile_bc1tex.h"
#include "vk/tile_bc1buf.h"
#include "vk/tile_rgb.h"
#include "vk/tile_ff.h"
#include "vk/tile_sp_bc1tex.h"
#include "vk/tile_sp_bc1buf.h"

#define RAD__VK_WG_VEC 64u   /* local size of prep.comp and finish.comp */
/* Largest chunk (one image or buffer, one allocation): well under the usual 2-4 GiB limits. */
#define RAD__VK_CHUNK_CAP ((VkDeviceSize)1 << 30)
#define RAD__VK_STAGING_CAP ((VkDeviceSize)64 << 20)
#define RAD__VK_MAX_BOUNCES 4096u /* naive kind (the CLI allows 1000) */

enum { /* = RAD_F_* in shaders/rad_vk.glsl */
    RAD__VK_F_PERM = 1,
    RAD__VK_F_RHO = 2,
    RAD__VK_F_ROW_SCALE = 4,
    RAD__VK_F_OUTLIERS = 8,
    RAD__VK_F_ACCUMULATE = 16,
    RAD__VK_F_NEXT = 32
};

enum {
    RAD__VK_PIPE_PREP,
    RAD__VK_PIPE_FINISH,
    RAD__VK_PIPE_BC1TEX,
    RAD__VK_PIPE_BC1BUF,
    RAD__VK_PIPE_RGB,
    RAD__VK_PIPE_FF,
    RAD__VK_PIPE_SP_BC1TEX, /* block-sparse BC1 */
    RAD__VK_PIPE_SP_BC1BUF,
    RAD__VK_PIPE_COUNT
};

/* Set 0 bindings (shaders/rad_vk.glsl). */
enum {
    RAD__VK_B_X, RAD__VK_B_PERM, RAD__VK_B_RHO, RAD__VK_B_XP, RAD__VK_B_PART, RAD__VK_B_ROW_SCALE,
    RAD__VK_B_ROWPTR, RAD__VK_B_OUTL, RAD__VK_B_Y, RAD__VK_B_TIDX, RAD__VK_B_COUNT
};

/* Mirrors the push-constant block RadPC (std430: 12 uints then vec4s). */
typedef struct rad__vk_pc {
    uint32_t n, side, tside, nt, t0, flags, t1, row0, slice, colofs, pad0, pad1;
    float ref[4], slope[4], ramp[4], zl[4];
} rad__vk_pc;

typedef struct rad__vk_buf {
    VkBuffer buf;
    VkDeviceMemory mem;
    VkDeviceSize size;  /* allocation size */
    void *map;          /* host buffers: persistently mapped */
} rad__vk_buf;

/* Outlier as the shader reads it (RadOutlier): permuted column, RGB value. */
typedef struct rad__vk_outlier {
    uint32_t col;
    float rgb[3];
} rad__vk_outlier;

/* A run of consecutive tiles [t0, t0 + count) in one image (a layer each) or one buffer.
 * Block-sparse: its dispatch covers block rows row0 .. row0 + rows - 1 and writes partial-sum
 * slice 'slice'. */
typedef struct rad__vk_chunk {
    uint32_t t0, count, row0, rows, slice;
    VkImage image;
    VkImageView view;
    VkDeviceMemory image_mem;
    rad__vk_buf buf;
    VkDescriptorSet set;
} rad__vk_chunk;

typedef struct rad__vk {
    rad_hooks hooks;
    uint32_t flags, max_tile_req;
    VkInstance instance;
    VkDebugUtilsMessengerEXT messenger;
    PFN_vkDestroyDebugUtilsMessengerEXT destroy_messenger;
    VkPhysicalDevice phys;
    VkPhysicalDeviceProperties props;
    VkPhysicalDeviceMemoryProperties mem_props;
    uint32_t queue_family;
    VkDevice device;
    VkQueue queue;
    VkCommandPool pool[2];      /* one per command buffer: reset as a whole */
    VkCommandBuffer cb_upload, cb_mul;
    VkFence fence;
    int in_flight;  /* cb_mul submitted, fence not yet waited for */
    VkSampler sampler;
    VkDescriptorSetLayout set_layout[2];
    VkPipelineLayout layout;
    VkPipeline pipes[RAD__VK_PIPE_COUNT];
    /* limits */
    int bc1_image;              /* BC1 sampled from an image (else decoded from a buffer) */
    uint32_t image_side;        /* largest BC1 image side */
    uint32_t image_layers;      /* largest array layer count */
    VkDeviceSize image_bytes;   /* largest image resource */
    VkDeviceSize buffer_bytes;  /* largest storage buffer chunk */
    char name[128];
    /* the uploaded matrix (kind 0: none) */
    uint32_t kind, n, side, bounces, tmax, te, nt; /* block-sparse: nt = partial-sum slices */
    int sparse;                 /* block-sparse BC1: te = the stored tiles' side */
    uint32_t sp_rows, sp_tiles; /* tile rows, stored device tiles */
    uint64_t device_bytes;
    rad__vk_chunk *chunks;
    uint32_t chunk_count;
    rad__vk_buf x, y, xp, part, ydev, perm, rho, row_scale, rowptr, outl, tidx, dummy;
    VkDeviceMemory group_mem[3]; /* the buffers above, one allocation per RAD__VK_MEM_* class */
    VkDescriptorPool dpool;
    VkDescriptorSet set0;
    rad__vk_pc pc;
} rad__vk;

static const char *rad__vk_str(VkResult r)
{
    switch (r) {
    case VK_SUCCESS: return "VK_SUCCESS";
    case VK_NOT_READY: return "VK_NOT_READY";
    case VK_TIMEOUT: return "VK_TIMEOUT";
    case VK_INCOMPLETE: return "VK_INCOMPLETE";
    case VK_ERROR_OUT_OF_HOST_MEMORY: return "VK_ERROR_OUT_OF_HOST_MEMORY";
    case VK_ERROR_OUT_OF_DEVICE_MEMORY: return "VK_ERROR_OUT_OF_DEVICE_MEMORY";
    case VK_ERROR_INITIALIZATION_FAILED: return "VK_ERROR_INITIALIZATION_FAILED";
    case VK_ERROR_DEVICE_LOST: return "VK_ERROR_DEVICE_LOST";
    case VK_ERROR_MEMORY_MAP_FAILED: return "VK_ERROR_MEMORY_MAP_FAILED";
    case VK_ERROR_LAYER_NOT_PRESENT: return "VK_ERROR_LAYER_NOT_PRESENT";
    case VK_ERROR_EXTENSION_NOT_PRESENT: return "VK_ERROR_EXTENSION_NOT_PRESENT";
    case VK_ERROR_FEATURE_NOT_PRESENT: return "VK_ERROR_FEATURE_NOT_PRESENT";
    case VK_ERROR_INCOMPATIBLE_DRIVER: return "VK_ERROR_INCOMPATIBLE_DRIVER";
    case VK_ERROR_TOO_MANY_OBJECTS: return "VK_ERROR_TOO_MANY_OBJECTS";
    case VK_ERROR_FORMAT_NOT_SUPPORTED: return "VK_ERROR_FORMAT_NOT_SUPPORTED";
    case VK_ERROR_FRAGMENTED_POOL: return "VK_ERROR_FRAGMENTED_POOL";
    case VK_ERROR_OUT_OF_POOL_MEMORY: return "VK_ERROR_OUT_OF_POOL_MEMORY";
    default: return "VkResult error";
    }
}

/* Logs a failed call and maps it: memory exhaustion is RAD_ERROR_OUT_OF_MEMORY, anything
 * else (device lost, driver failure) RAD_ERROR_BACKEND. */
static rad_result rad__vk_fail(rad__vk *vk, VkResult r, const char *what)
{
    if (r == VK_SUCCESS) return RAD_OK;
    rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: %s failed: %s (%d)", what, rad__vk_str(r), (int)r);
    if (r == VK_ERROR_OUT_OF_HOST_MEMORY || r == VK_ERROR_OUT_OF_DEVICE_MEMORY ||
        r == VK_ERROR_OUT_OF_POOL_MEMORY || r == VK_ERROR_TOO_MANY_OBJECTS)
        return RAD_ERROR_OUT_OF_MEMORY;
    return RAD_ERROR_BACKEND;
}

#define RAD__VK_CHECK(vk, call, what)                       \
    do {                                                    \
        VkResult rad__vk_r_ = (call);                       \
        if (rad__vk_r_ != VK_SUCCESS) return rad__vk_fail((vk), rad__vk_r_, (what)); \
    } while (0)

static VKAPI_ATTR VkBool32 VKAPI_CALL rad__vk_debug_cb(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                    VkDebugUtilsMessageTypeFlagsEXT types,
                                                    const VkDebugUtilsMessengerCallbackDataEXT *data,
                                                    void *user)
{
    const rad__vk *vk = (const rad__vk *)user;
    int level = RAD_LOG_DEBUG; /* info and verbose: mostly the loader's search chatter */
    (void)types;
    if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) level = RAD_LOG_ERROR;
    else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) level = RAD_LOG_WARN;
    rad__log(&vk->hooks, level, "vk: %s", data && data->pMessage ? data->pMessage : "(no message)");
    return VK_FALSE;
}

/* ------------------------------------------------------------ memory */

static int rad__vk_memtype(const rad__vk *vk, uint32_t bits, VkMemoryPropertyFlags need,
                           VkMemoryPropertyFlags prefer)
{
    uint32_t i;
    for (i = 0; i < vk->mem_props.memoryTypeCount; ++i)
        if ((bits & (1u << i)) &&
            (vk->mem_props.memoryTypes[i].propertyFlags & (need | prefer)) == (need | prefer))
            return (int)i;
    for (i = 0; i < vk->mem_props.memoryTypeCount; ++i)
        if ((bits & (1u << i)) && (vk->mem_props.memoryTypes[i].propertyFlags & need) == need)
            return (int)i;
    return -1;
}

enum { RAD__VK_MEM_DEVICE, RAD__VK_MEM_UPLOAD, RAD__VK_MEM_READBACK };

static rad_result rad__vk_alloc(rad__vk *vk, const VkMemoryRequirements *req, int where,
                                VkDeviceMemory *mem)
{
    VkMemoryAllocateInfo ai;
    VkMemoryPropertyFlags need = 0, prefer = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
    int type;
    if (where != RAD__VK_MEM_DEVICE) {
        need = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        prefer = where == RAD__VK_MEM_READBACK ? VK_MEMORY_PROPERTY_HOST_CACHED_BIT : 0;
    }
    type = rad__vk_memtype(vk, req->memoryTypeBits, need, prefer);
    if (type < 0) {
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: no memory type for a %s resource",
                 where == RAD__VK_MEM_DEVICE ? "device" : "host-visible");
        return RAD_ERROR_BACKEND;
    }
    memset(&ai, 0, sizeof ai);
    ai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
    ai.allocationSize = req->size;
    ai.memoryTypeIndex = (uint32_t)type;
    RAD__VK_CHECK(vk, vkAllocateMemory(vk->device, &ai, NULL, mem), "vkAllocateMemory");
    return RAD_OK;
}

static void rad__vk_buf_free(rad__vk *vk, rad__vk_buf *b)
{
    if (b->map && b->mem) vkUnmapMemory(vk->device, b->mem);
    vkDestroyBuffer(vk->device, b->buf, NULL);
    vkFreeMemory(vk->device, b->mem, NULL);
    memset(b, 0, sizeof *b);
}

static rad_result rad__vk_buf_create(rad__vk *vk, rad__vk_buf *b, VkDeviceSize size,
                                     VkBufferUsageFlags usage, int where)
{
    VkBufferCreateInfo bi;
    VkMemoryRequirements req;
    rad_result r;
    memset(&bi, 0, sizeof bi);
    bi.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    bi.size = size ? size : 16;
    bi.usage = usage;
    bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    RAD__VK_CHECK(vk, vkCreateBuffer(vk->device, &bi, NULL, &b->buf), "vkCreateBuffer");
    vkGetBufferMemoryRequirements(vk->device, b->buf, &req);
    r = rad__vk_alloc(vk, &req, where, &b->mem);
    if (r) return r;
    b->size = req.size;
    RAD__VK_CHECK(vk, vkBindBufferMemory(vk->device, b->buf, b->mem, 0), "vkBindBufferMemory");
    if (where != RAD__VK_MEM_DEVICE) {
        RAD__VK_CHECK(vk, vkMapMemory(vk->device, b->mem, 0, VK_WHOLE_SIZE, 0, &b->map), "vkMapMemory");
    }
    return RAD_OK;
}

/* The per-matrix buffers, grouped: one allocation per memory class (sub-allocated at each
 * buffer's alignment), host classes mapped once. The buffers do not own their memory. */
typedef struct rad__vk_breq {
    rad__vk_buf *buf;
    VkDeviceSize size;
    VkBufferUsageFlags usage;
    int where;
} rad__vk_breq;

static rad_result rad__vk_buffers(rad__vk *vk, const rad__vk_breq *req, int count)
{
    VkDeviceSize offset[16];
    int w, i;
    if (count > 16) return RAD_ERROR_INVALID_ARGUMENT;
    for (w = RAD__VK_MEM_DEVICE; w <= RAD__VK_MEM_READBACK; ++w) {
        VkMemoryRequirements all;
        void *base = NULL;
        int used = 0;
        rad_result r;
        all.size = 0;
        all.alignment = 1;
        all.memoryTypeBits = 0xFFFFFFFFu;
        for (i = 0; i < count; ++i) {
            VkBufferCreateInfo bi;
            VkMemoryRequirements mr;
            if (req[i].where != w) continue;
            memset(&bi, 0, sizeof bi);
            bi.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
            bi.size = req[i].size ? req[i].size : 16;
            bi.usage = req[i].usage;
            bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
            RAD__VK_CHECK(vk, vkCreateBuffer(vk->device, &bi, NULL, &req[i].buf->buf), "vkCreateBuffer");
            vkGetBufferMemoryRequirements(vk->device, req[i].buf->buf, &mr);
            offset[i] = (all.size + mr.alignment - 1) / mr.alignment * mr.alignment;
            all.size = offset[i] + mr.size;
            all.memoryTypeBits &= mr.memoryTypeBits;
            req[i].buf->size = mr.size;
            used = 1;
        }
        if (!used) continue;
        r = rad__vk_alloc(vk, &all, w, &vk->group_mem[w]);
        if (r) return r;
        if (w != RAD__VK_MEM_DEVICE)
            RAD__VK_CHECK(vk, vkMapMemory(vk->device, vk->group_mem[w], 0, VK_WHOLE_SIZE, 0, &base), "vkMapMemory");
        for (i = 0; i < count; ++i) {
            if (req[i].where != w) continue;
            RAD__VK_CHECK(vk, vkBindBufferMemory(vk->device, req[i].buf->buf, vk->group_mem[w], offset[i]),
                          "vkBindBufferMemory");
            if (base) req[i].buf->map = (uint8_t *)base + offset[i];
        }
    }
    return RAD_OK;
}

/* ------------------------------------------------------------ staging uploads */

/* Streams data to device buffers and images through one mapped buffer: the caller reserves
 * space, fills it, and commits it to a destination; consecutive commits to contiguous
 * destinations merge into one copy command. When the buffer is full the copies recorded so
 * far are submitted and waited for. */
typedef struct rad__vk_stage {
    rad__vk *vk;
    rad__vk_buf buf;
    VkDeviceSize cap, used;
    int open;       /* cb_upload is recording */
    int pending;    /* 0 none, 1 buffer copy, 2 image copy */
    VkDeviceSize src, dst, size;
    VkBuffer dst_buf;
    VkImage image;
    uint32_t side, layer, layers, row, rows; /* image copy: layers, block rows within a layer */
} rad__vk_stage;

static void rad__vk_stage_emit(rad__vk_stage *st)
{
    if (st->pending == 1) {
        VkBufferCopy c;
        c.srcOffset = st->src;
        c.dstOffset = st->dst;
        c.size = st->size;
        vkCmdCopyBuffer(st->vk->cb_upload, st->buf.buf, st->dst_buf, 1, &c);
    } else if (st->pending == 2) {
        VkBufferImageCopy c;
        memset(&c, 0, sizeof c);
        c.bufferOffset = st->src;
        c.imageSubresource.aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
        c.imageSubresource.baseArrayLayer = st->layer;
        c.imageSubresource.layerCount = st->layers;
        c.imageOffset.y = (int32_t)(4 * st->row);
        c.imageExtent.width = st->side;
        c.imageExtent.height = 4 * st->rows;
        c.imageExtent.depth = 1;
        vkCmdCopyBufferToImage(st->vk->cb_upload, st->buf.buf, st->image,
                               VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &c);
    }
    st->pending = 0;
}

static rad_result rad__vk_stage_open(rad__vk_stage *st)
{
    VkCommandBufferBeginInfo bi;
    if (st->open) return RAD_OK;
    RAD__VK_CHECK(st->vk, vkResetCommandPool(st->vk->device, st->vk->pool[0], 0), "vkResetCommandPool");
    memset(&bi, 0, sizeof bi);
    bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    RAD__VK_CHECK(st->vk, vkBeginCommandBuffer(st->vk->cb_upload, &bi), "vkBeginCommandBuffer");
    st->open = 1;
    return RAD_OK;
}

static rad_result rad__vk_submit_wait(rad__vk *vk, VkCommandBuffer cb)
{
    VkSubmitInfo si;
    memset(&si, 0, sizeof si);
    si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cb;
    RAD__VK_CHECK(vk, vkResetFences(vk->device, 1, &vk->fence), "vkResetFences");
    RAD__VK_CHECK(vk, vkQueueSubmit(vk->queue, 1, &si, vk->fence), "vkQueueSubmit");
    RAD__VK_CHECK(vk, vkWaitForFences(vk->device, 1, &vk->fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
    return RAD_OK;
}

static rad_result rad__vk_stage_flush(rad__vk_stage *st)
{
    rad__vk_stage_emit(st);
    if (st->open) {
        st->open = 0;
        RAD__VK_CHECK(st->vk, vkEndCommandBuffer(st->vk->cb_upload), "vkEndCommandBuffer");
        {
            rad_result r = rad__vk_submit_wait(st->vk, st->vk->cb_upload);
            if (r) return r;
        }
    }
    st->used = 0;
    return RAD_OK;
}

static rad_result rad__vk_stage_reserve(rad__vk_stage *st, VkDeviceSize size, uint8_t **p)
{
    rad_result r;
    if (st->used + size > st->cap) {
        r = rad__vk_stage_flush(st);
        if (r) return r;
    }
    r = rad__vk_stage_open(st);
    if (r) return r;
    *p = (uint8_t *)st->buf.map + st->used;
    return RAD_OK;
}

/* Offsets stay 8-byte aligned (BC1 copies need multiples of the 8-byte block); sizes that are
 * not break the merging, never the copies. */
static void rad__vk_stage_advance(rad__vk_stage *st, VkDeviceSize size)
{
    st->used += (size + 7) & ~(VkDeviceSize)7;
}

static void rad__vk_stage_commit_buffer(rad__vk_stage *st, VkBuffer dst, VkDeviceSize offset,
                                        VkDeviceSize size)
{
    if (!(st->pending == 1 && st->dst_buf == dst && st->src + st->size == st->used &&
          st->dst + st->size == offset)) {
        rad__vk_stage_emit(st);
        st->pending = 1;
        st->dst_buf = dst;
        st->src = st->used;
        st->dst = offset;
        st->size = 0;
    }
    st->size += size;
    rad__vk_stage_advance(st, size);
}

/* rows block rows (4 texel rows each) of layer 'layer', starting at block row 'row'. */
static void rad__vk_stage_commit_image(rad__vk_stage *st, VkImage image, uint32_t side,
                                       uint32_t layer, uint32_t row, uint32_t rows)
{
    VkDeviceSize row_bytes = (VkDeviceSize)(side / 4) * 8;
    uint32_t full = side / 4;
    int merged = 0;
    if (st->pending == 2 && st->image == image &&
        st->src + (VkDeviceSize)st->layers * st->rows * row_bytes == st->used) {
        if (st->layers == 1 && layer == st->layer && row == st->row + st->rows) {
            st->rows += rows;
            merged = 1;
        } else if (st->row == 0 && st->rows == full && row == 0 && rows == full &&
                   layer == st->layer + st->layers) {
            ++st->layers;
            merged = 1;
        }
    }
    if (!merged) {
        rad__vk_stage_emit(st);
        st->pending = 2;
        st->image = image;
        st->side = side;
        st->src = st->used;
        st->layer = layer;
        st->layers = 1;
        st->row = row;
        st->rows = rows;
    }
    rad__vk_stage_advance(st, rows * row_bytes);
}

/* Copies size bytes (src NULL: zeros) to dst at offset, in pieces that fit the staging buffer. */
static rad_result rad__vk_stage_write(rad__vk_stage *st, VkBuffer dst, VkDeviceSize offset,
                                      const void *src, VkDeviceSize size)
{
    while (size > 0) {
        VkDeviceSize piece = size < st->cap ? size : st->cap;
        uint8_t *p;
        rad_result r = rad__vk_stage_reserve(st, piece, &p);
        if (r) return r;
        if (src) memcpy(p, src, (size_t)piece);
        else memset(p, 0, (size_t)piece);
        rad__vk_stage_commit_buffer(st, dst, offset, piece);
        if (src) src = (const uint8_t *)src + piece;
        offset += piece;
        size -= piece;
    }
    return RAD_OK;
}

/* ------------------------------------------------------------ pipelines */

static rad_result rad__vk_pipeline(rad__vk *vk, int which)
{
    static const struct { const uint32_t *code; size_t size; } spv[RAD__VK_PIPE_COUNT] = {
        {rad__vk_spv_prep, sizeof rad__vk_spv_prep},
        {rad__vk_spv_finish, sizeof rad__vk_spv_finish},
        {rad__vk_spv_tile_bc1tex, sizeof rad__vk_spv_tile_bc1tex},
        {rad__vk_spv_tile_bc1buf, sizeof rad__vk_spv_tile_bc1buf},
        {rad__vk_spv_tile_rgb, sizeof rad__vk_spv_tile_rgb},
        {rad__vk_spv_tile_ff, sizeof rad__vk_spv_tile_ff},
        {rad__vk_spv_tile_sp_bc1tex, sizeof rad__vk_spv_tile_sp_bc1tex},
        {rad__vk_spv_tile_sp_bc1buf, sizeof rad__vk_spv_tile_sp_bc1buf},
    };
    VkShaderModuleCreateInfo mi;
    VkComputePipelineCreateInfo pi;
    VkShaderModule module;
    VkResult res;
    if (vk->pipes[which]) return RAD_OK;
    memset(&mi, 0, sizeof mi);
    mi.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
    mi.codeSize = spv[which].size;
    mi.pCode = spv[which].code;
    RAD__VK_CHECK(vk, vkCreateShaderModule(vk->device, &mi, NULL, &module), "vkCreateShaderModule");
    memset(&pi, 0, sizeof pi);
    pi.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
    pi.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    pi.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    pi.stage.module = module;
    pi.stage.pName = "main";
    pi.layout = vk->layout;
    res = vkCreateComputePipelines(vk->device, VK_NULL_HANDLE, 1, &pi, NULL, &vk->pipes[which]);
    vkDestroyShaderModule(vk->device, module, NULL);
    if (res != VK_SUCCESS) {
        vk->pipes[which] = VK_NULL_HANDLE;
        return rad__vk_fail(vk, res, "vkCreateComputePipelines");
    }
    return RAD_OK;
}

/* ------------------------------------------------------------ device */

static void rad__vk_free_matrix(rad__vk *vk)
{
    uint32_t k;
    rad__vk_buf *bufs[] = {&vk->x, &vk->y, &vk->xp, &vk->part, &vk->ydev, &vk->perm, &vk->rho,
                           &vk->row_scale, &vk->rowptr, &vk->outl, &vk->tidx, &vk->dummy};
    if (!vk->device) return;
    for (k = 0; k < vk->chunk_count; ++k) {
        rad__vk_chunk *c = &vk->chunks[k];
        vkDestroyImageView(vk->device, c->view, NULL);
        vkDestroyImage(vk->device, c->image, NULL);
        vkFreeMemory(vk->device, c->image_mem, NULL);
        rad__vk_buf_free(vk, &c->buf);
    }
    rad__free(&vk->hooks, vk->chunks);
    vk->chunks = NULL;
    vk->chunk_count = 0;
    for (k = 0; k < sizeof bufs / sizeof bufs[0]; ++k) rad__vk_buf_free(vk, bufs[k]);
    for (k = 0; k < 3; ++k) {
        if (k != RAD__VK_MEM_DEVICE && vk->group_mem[k]) vkUnmapMemory(vk->device, vk->group_mem[k]);
        vkFreeMemory(vk->device, vk->group_mem[k], NULL);
        vk->group_mem[k] = VK_NULL_HANDLE;
    }
    vkDestroyDescriptorPool(vk->device, vk->dpool, NULL); /* frees the sets */
    vk->dpool = VK_NULL_HANDLE;
    vk->set0 = VK_NULL_HANDLE;
    vk->kind = vk->n = vk->side = vk->nt = vk->te = vk->tmax = vk->bounces = 0;
    vk->sparse = 0;
    vk->sp_rows = vk->sp_tiles = 0;
    vk->device_bytes = 0;
}

/* Waits for the last multiply; the fence is the only thing in flight between calls. */
static rad_result rad__vk_wait(rad__vk *vk)
{
    if (!vk->in_flight) return RAD_OK;
    vk->in_flight = 0;
    RAD__VK_CHECK(vk, vkWaitForFences(vk->device, 1, &vk->fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
    return RAD_OK;
}

static void rad__vk_destroy(void *impl)
{
    rad__vk *vk = (rad__vk *)impl;
    rad_hooks hooks;
    int k;
    if (!vk) return;
    hooks = vk->hooks;
    if (vk->device) {
        vkDeviceWaitIdle(vk->device);
        rad__vk_free_matrix(vk);
        for (k = 0; k < RAD__VK_PIPE_COUNT; ++k) vkDestroyPipeline(vk->device, vk->pipes[k], NULL);
        vkDestroyPipelineLayout(vk->device, vk->layout, NULL);
        vkDestroyDescriptorSetLayout(vk->device, vk->set_layout[0], NULL);
        vkDestroyDescriptorSetLayout(vk->device, vk->set_layout[1], NULL);
        vkDestroySampler(vk->device, vk->sampler, NULL);
        vkDestroyFence(vk->device, vk->fence, NULL);
        vkDestroyCommandPool(vk->device, vk->pool[0], NULL);
        vkDestroyCommandPool(vk->device, vk->pool[1], NULL);
        vkDestroyDevice(vk->device, NULL);
    }
    if (vk->messenger) vk->destroy_messenger(vk->instance, vk->messenger, NULL);
    if (vk->instance) vkDestroyInstance(vk->instance, NULL);
    rad__free(&hooks, vk);
}

static int rad__vk_has_ext(const VkExtensionProperties *e, uint32_t count, const char *name)
{
    uint32_t i;
    for (i = 0; i < count; ++i)
        if (strcmp(e[i].extensionName, name) == 0) return 1;
    return 0;
}

/* Instance extensions of the loader + drivers (layer NULL) or of one layer; *out freed by the caller. */
static rad_result rad__vk_instance_exts(rad__vk *vk, const char *layer, VkExtensionProperties **out,
                                        uint32_t *count)
{
    VkResult res;
    *out = NULL;
    *count = 0;
    RAD__VK_CHECK(vk, vkEnumerateInstanceExtensionProperties(layer, count, NULL),
                  "vkEnumerateInstanceExtensionProperties");
    *out = (VkExtensionProperties *)rad__calloc(&vk->hooks, *count ? *count : 1, sizeof **out);
    if (!*out) return RAD_ERROR_OUT_OF_MEMORY;
    res = vkEnumerateInstanceExtensionProperties(layer, count, *out);
    if (res != VK_SUCCESS && res != VK_INCOMPLETE) return rad__vk_fail(vk, res, "vkEnumerateInstanceExtensionProperties");
    return RAD_OK;
}

static rad_result rad__vk_init_instance(rad__vk *vk)
{
    static const char validation[] = "VK_LAYER_KHRONOS_validation";
    PFN_vkEnumerateInstanceVersion enum_version;
    VkApplicationInfo app;
    VkInstanceCreateInfo ci;
    VkDebugUtilsMessengerCreateInfoEXT mi;
    VkExtensionProperties *exts = NULL, *lexts = NULL;
    VkLayerProperties *layers = NULL;
    uint32_t version = VK_API_VERSION_1_0, ext_count = 0, lext_count = 0, layer_count = 0, i;
    const char *enable_exts[2], *enable_layers[1];
    uint32_t n_exts = 0, n_layers = 0;
    int debug = (vk->flags & RAD_DEVICE_DEBUG) != 0, debug_utils = 0;
    VkResult res;
    rad_result r;

    enum_version = (PFN_vkEnumerateInstanceVersion)vkGetInstanceProcAddr(NULL, "vkEnumerateInstanceVersion");
    if (enum_version && enum_version(&version) != VK_SUCCESS) version = VK_API_VERSION_1_0;
    if (version < VK_API_VERSION_1_1) {
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: the Vulkan loader supports only version 1.0; 1.1 is needed");
        return RAD_ERROR_UNAVAILABLE;
    }
    r = rad__vk_instance_exts(vk, NULL, &exts, &ext_count);
    if (r) goto done;
    if (debug) {
        res = vkEnumerateInstanceLayerProperties(&layer_count, NULL);
        if (res == VK_SUCCESS && layer_count) {
            layers = (VkLayerProperties *)rad__calloc(&vk->hooks, layer_count, sizeof *layers);
            if (!layers) {
                r = RAD_ERROR_OUT_OF_MEMORY;
                goto done;
            }
            res = vkEnumerateInstanceLayerProperties(&layer_count, layers);
            if (res != VK_SUCCESS && res != VK_INCOMPLETE) layer_count = 0;
        }
        for (i = 0; i < layer_count; ++i)
            if (strcmp(layers[i].layerName, validation) == 0) break;
        if (i < layer_count) {
            enable_layers[n_layers++] = validation;
            r = rad__vk_instance_exts(vk, validation, &lexts, &lext_count);
            if (r) goto done;
        } else {
            rad__log(&vk->hooks, RAD_LOG_WARN,
                     "vk: RAD_DEVICE_DEBUG: %s is not installed; running without validation", validation);
        }
        debug_utils = rad__vk_has_ext(exts, ext_count, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) ||
                      rad__vk_has_ext(lexts, lext_count, VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        if (debug_utils) enable_exts[n_exts++] = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
        else rad__log(&vk->hooks, RAD_LOG_WARN, "vk: RAD_DEVICE_DEBUG: %s is not available; messages are not logged",
                      VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    }
    memset(&app, 0, sizeof app);
    app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
    app.pApplicationName = "rad";
    app.pEngineName = "rad";
    app.engineVersion = VK_MAKE_VERSION(RAD_VERSION_MAJOR, RAD_VERSION_MINOR, RAD_VERSION_PATCH);
    app.apiVersion = VK_API_VERSION_1_1;
    memset(&ci, 0, sizeof ci);
    ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
    ci.pApplicationInfo = &app;
#ifdef VK_KHR_portability_enumeration
    /* Drivers layered on other APIs (MoltenVK) are listed only when the application asks. */
    if (rad__vk_has_ext(exts, ext_count, VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
        enable_exts[n_exts++] = VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME;
        ci.flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
    }
#endif
    ci.enabledLayerCount = n_layers;
    ci.ppEnabledLayerNames = n_layers ? enable_layers : NULL;
    ci.enabledExtensionCount = n_exts;
    ci.ppEnabledExtensionNames = n_exts ? enable_exts : NULL;
    memset(&mi, 0, sizeof mi);
    mi.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
    mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_VERBOSE_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_INFO_BIT_EXT |
                         VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mi.pfnUserCallback = rad__vk_debug_cb;
    mi.pUserData = vk;
    if (debug_utils) ci.pNext = &mi; /* also reports vkCreateInstance / vkDestroyInstance */
    res = vkCreateInstance(&ci, NULL, &vk->instance);
    if (res != VK_SUCCESS) {
        vk->instance = VK_NULL_HANDLE;
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: vkCreateInstance failed: %s (no usable Vulkan 1.1 driver)",
                 rad__vk_str(res));
        r = res == VK_ERROR_OUT_OF_HOST_MEMORY ? RAD_ERROR_OUT_OF_MEMORY : RAD_ERROR_UNAVAILABLE;
        goto done;
    }
    if (debug_utils) {
        PFN_vkCreateDebugUtilsMessengerEXT create = (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(
            vk->instance, "vkCreateDebugUtilsMessengerEXT");
        vk->destroy_messenger = (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(
            vk->instance, "vkDestroyDebugUtilsMessengerEXT");
        if (create && vk->destroy_messenger && create(vk->instance, &mi, NULL, &vk->messenger) != VK_SUCCESS)
            vk->messenger = VK_NULL_HANDLE;
        if (!vk->messenger)
            rad__log(&vk->hooks, RAD_LOG_WARN, "vk: RAD_DEVICE_DEBUG: the debug messenger could not be created");
    }
    r = RAD_OK;
done:
    rad__free(&vk->hooks, exts);
    rad__free(&vk->hooks, lexts);
    rad__free(&vk->hooks, layers);
    return r;
}

/* Picks a Vulkan 1.1 device with a compute queue; real GPUs (discrete, then integrated,
 * then virtual) before CPU implementations such as lavapipe. */
static rad_result rad__vk_pick_device(rad__vk *vk)
{
    static const int score_of_type[] = {1, 4, 5, 3, 2}; /* OTHER, INTEGRATED, DISCRETE, VIRTUAL, CPU */
    VkPhysicalDevice *devs = NULL;
    VkQueueFamilyProperties *fams = NULL;
    uint32_t count = 0, i, best_score = 0;
    VkResult res = vkEnumeratePhysicalDevices(vk->instance, &count, NULL);
    if (res != VK_SUCCESS || count == 0) {
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: no Vulkan device found (%s)", rad__vk_str(res));
        return res == VK_ERROR_OUT_OF_HOST_MEMORY ? RAD_ERROR_OUT_OF_MEMORY : RAD_ERROR_UNAVAILABLE;
    }
    devs = (VkPhysicalDevice *)rad__calloc(&vk->hooks, count, sizeof *devs);
    if (!devs) return RAD_ERROR_OUT_OF_MEMORY;
    res = vkEnumeratePhysicalDevices(vk->instance, &count, devs);
    if (res != VK_SUCCESS && res != VK_INCOMPLETE) {
        rad__free(&vk->hooks, devs);
        return rad__vk_fail(vk, res, "vkEnumeratePhysicalDevices");
    }
    for (i = 0; i < count; ++i) {
        VkPhysicalDeviceProperties p;
        uint32_t nf = 0, f, score;
        vkGetPhysicalDeviceProperties(devs[i], &p);
        if (p.apiVersion < VK_API_VERSION_1_1) {
            rad__log(&vk->hooks, RAD_LOG_INFO, "vk: skipping '%s': Vulkan 1.0 only", p.deviceName);
            continue;
        }
        vkGetPhysicalDeviceQueueFamilyProperties(devs[i], &nf, NULL);
        fams = (VkQueueFamilyProperties *)rad__calloc(&vk->hooks, nf ? nf : 1, sizeof *fams);
        if (!fams) {
            rad__free(&vk->hooks, devs);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        vkGetPhysicalDeviceQueueFamilyProperties(devs[i], &nf, fams);
        for (f = 0; f < nf; ++f)
            if ((fams[f].queueFlags & VK_QUEUE_COMPUTE_BIT) && fams[f].queueCount > 0) break;
        rad__free(&vk->hooks, fams);
        fams = NULL;
        if (f == nf) {
            rad__log(&vk->hooks, RAD_LOG_INFO, "vk: skipping '%s': no compute queue", p.deviceName);
            continue;
        }
        score = (uint32_t)p.deviceType < 5 ? (uint32_t)score_of_type[p.deviceType] : 1u;
        if (score > best_score) {
            best_score = score;
            vk->phys = devs[i];
            vk->queue_family = f;
            vk->props = p;
        }
    }
    rad__free(&vk->hooks, devs);
    if (!vk->phys) {
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: none of the %u Vulkan devices supports 1.1 with a compute queue", count);
        return RAD_ERROR_UNAVAILABLE;
    }
    vkGetPhysicalDeviceMemoryProperties(vk->phys, &vk->mem_props);
    return RAD_OK;
}

static rad_result rad__vk_init_device(rad__vk *vk)
{
    VkPhysicalDeviceFeatures have, want;
    VkDeviceQueueCreateInfo qi;
    VkDeviceCreateInfo di;
    VkExtensionProperties *exts = NULL;
    uint32_t ext_count = 0;
    const char *enable_exts[1];
    uint32_t n_exts = 0;
    float priority = 1.0f;
    VkResult res;
    vkGetPhysicalDeviceFeatures(vk->phys, &have);
    memset(&want, 0, sizeof want);
    /* BC formats may only be used when the feature is enabled. */
    want.textureCompressionBC = have.textureCompressionBC;
    res = vkEnumerateDeviceExtensionProperties(vk->phys, NULL, &ext_count, NULL);
    if (res == VK_SUCCESS && ext_count) {
        exts = (VkExtensionProperties *)rad__calloc(&vk->hooks, ext_count, sizeof *exts);
        if (!exts) return RAD_ERROR_OUT_OF_MEMORY;
        res = vkEnumerateDeviceExtensionProperties(vk->phys, NULL, &ext_count, exts);
        if (res != VK_SUCCESS && res != VK_INCOMPLETE) ext_count = 0;
    }
    /* The spec requires enabling VK_KHR_portability_subset where a device exposes it. */
    if (rad__vk_has_ext(exts, ext_count, "VK_KHR_portability_subset")) enable_exts[n_exts++] = "VK_KHR_portability_subset";
    rad__free(&vk->hooks, exts);
    memset(&qi, 0, sizeof qi);
    qi.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
    qi.queueFamilyIndex = vk->queue_family;
    qi.queueCount = 1;
    qi.pQueuePriorities = &priority;
    memset(&di, 0, sizeof di);
    di.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
    di.queueCreateInfoCount = 1;
    di.pQueueCreateInfos = &qi;
    di.enabledExtensionCount = n_exts;
    di.ppEnabledExtensionNames = n_exts ? enable_exts : NULL;
    di.pEnabledFeatures = &want;
    res = vkCreateDevice(vk->phys, &di, NULL, &vk->device);
    if (res != VK_SUCCESS) {
        vk->device = VK_NULL_HANDLE;
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: vkCreateDevice on '%s' failed: %s", vk->props.deviceName,
                 rad__vk_str(res));
        return res == VK_ERROR_OUT_OF_HOST_MEMORY ? RAD_ERROR_OUT_OF_MEMORY : RAD_ERROR_UNAVAILABLE;
    }
    vkGetDeviceQueue(vk->device, vk->queue_family, 0, &vk->queue);
    /* The shaders bind RAD__VK_B_COUNT + 1 storage buffers (the spec's minimum limit is 4;
     * desktop GPUs allow far more). */
    if (vk->props.limits.maxPerStageDescriptorStorageBuffers < RAD__VK_B_COUNT + 1 ||
        vk->props.limits.maxDescriptorSetStorageBuffers < RAD__VK_B_COUNT + 1) {
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: '%s' allows %u storage buffers per shader stage; %u are needed",
                 vk->props.deviceName, vk->props.limits.maxPerStageDescriptorStorageBuffers, RAD__VK_B_COUNT + 1);
        return RAD_ERROR_UNAVAILABLE;
    }

    /* Limits: one image (BC1 tiles, one per layer) and one storage buffer chunk. */
    {
        VkPhysicalDeviceMaintenance3Properties m3;
        VkPhysicalDeviceProperties2 p2;
        VkFormatProperties fp;
        VkImageFormatProperties ip;
        const VkPhysicalDeviceLimits *lim = &vk->props.limits;
        memset(&m3, 0, sizeof m3);
        m3.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES;
        memset(&p2, 0, sizeof p2);
        p2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
        p2.pNext = &m3;
        vkGetPhysicalDeviceProperties2(vk->phys, &p2);
        vk->buffer_bytes = RAD__VK_CHUNK_CAP;
        if (lim->maxStorageBufferRange < vk->buffer_bytes) vk->buffer_bytes = lim->maxStorageBufferRange;
        if (m3.maxMemoryAllocationSize && m3.maxMemoryAllocationSize < vk->buffer_bytes)
            vk->buffer_bytes = m3.maxMemoryAllocationSize;
        vkGetPhysicalDeviceFormatProperties(vk->phys, VK_FORMAT_BC1_RGB_UNORM_BLOCK, &fp);
        vk->bc1_image = want.textureCompressionBC &&
                        (fp.optimalTilingFeatures & VK_FORMAT_FEATURE_SAMPLED_IMAGE_BIT) &&
                        vkGetPhysicalDeviceImageFormatProperties(
                            vk->phys, VK_FORMAT_BC1_RGB_UNORM_BLOCK, VK_IMAGE_TYPE_2D, VK_IMAGE_TILING_OPTIMAL,
                            VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, 0, &ip) == VK_SUCCESS;
#ifdef RAD_VK_FORCE_BC1_BUFFER
        vk->bc1_image = 0; /* tests the fallback on devices that have the format */
#endif
        if (vk->bc1_image) {
            vk->image_side = lim->maxImageDimension2D;
            if (ip.maxExtent.width < vk->image_side) vk->image_side = ip.maxExtent.width;
            if (ip.maxExtent.height < vk->image_side) vk->image_side = ip.maxExtent.height;
            vk->image_layers = ip.maxArrayLayers < lim->maxImageArrayLayers ? ip.maxArrayLayers : lim->maxImageArrayLayers;
            vk->image_bytes = RAD__VK_CHUNK_CAP;
            if (ip.maxResourceSize < vk->image_bytes) vk->image_bytes = ip.maxResourceSize;
            if (m3.maxMemoryAllocationSize && m3.maxMemoryAllocationSize < vk->image_bytes)
                vk->image_bytes = m3.maxMemoryAllocationSize;
            if (vk->image_side < 4 || vk->image_layers < 1) vk->bc1_image = 0;
        }
        {
            /* the API and driver versions too (a GPU run's report names the driver it measured);
             * NVIDIA packs driverVersion as 10.8.8.6 bits, Mesa and most others as VK_MAKE_VERSION */
            uint32_t v = vk->props.driverVersion, a = vk->props.apiVersion;
            char drv[32];
            if (vk->props.vendorID == 0x10DE)
                (void)snprintf(drv, sizeof drv, "%u.%u.%02u", (unsigned)(v >> 22), (unsigned)((v >> 14) & 0xff),
                         (unsigned)((v >> 6) & 0xff));
            else
                (void)snprintf(drv, sizeof drv, "%u.%u.%u", (unsigned)(v >> 22), (unsigned)((v >> 12) & 0x3ff),
                         (unsigned)(v & 0xfff));
            if (snprintf(vk->name, sizeof vk->name, "%.80s (Vulkan %u.%u, driver %.16s)", vk->props.deviceName,
                         (unsigned)(a >> 22), (unsigned)((a >> 12) & 0x3ff), drv) >= (int)sizeof vk->name)
                rad__log(&vk->hooks, RAD_LOG_DEBUG, "vk: device name cut to %u bytes", (unsigned)sizeof vk->name - 1);
        }
        if (!vk->bc1_image) {
            size_t len = strlen(vk->name);
            static const char note[] = " [BC1 decoded in the shader]";
            if (len + sizeof note > sizeof vk->name) len = sizeof vk->name - sizeof note;
            memcpy(vk->name + len, note, sizeof note);
        }
    }
    return RAD_OK;
}

static rad_result rad__vk_init_objects(rad__vk *vk)
{
    VkCommandPoolCreateInfo pi;
    VkCommandBufferAllocateInfo ai;
    VkCommandBuffer cbs[2];
    VkFenceCreateInfo fi;
    VkSamplerCreateInfo si;
    VkDescriptorSetLayoutBinding b[RAD__VK_B_COUNT];
    VkDescriptorSetLayoutCreateInfo li;
    VkPipelineLayoutCreateInfo pli;
    VkPushConstantRange range;
    uint32_t k;

    memset(&pi, 0, sizeof pi);
    pi.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pi.queueFamilyIndex = vk->queue_family;
    memset(&ai, 0, sizeof ai);
    ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    for (k = 0; k < 2; ++k) {
        RAD__VK_CHECK(vk, vkCreateCommandPool(vk->device, &pi, NULL, &vk->pool[k]), "vkCreateCommandPool");
        ai.commandPool = vk->pool[k];
        RAD__VK_CHECK(vk, vkAllocateCommandBuffers(vk->device, &ai, &cbs[k]), "vkAllocateCommandBuffers");
    }
    vk->cb_upload = cbs[0];
    vk->cb_mul = cbs[1];
    memset(&fi, 0, sizeof fi);
    fi.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    RAD__VK_CHECK(vk, vkCreateFence(vk->device, &fi, NULL, &vk->fence), "vkCreateFence");
    memset(&si, 0, sizeof si);
    si.sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO;
    si.magFilter = si.minFilter = VK_FILTER_NEAREST;
    si.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
    si.addressModeU = si.addressModeV = si.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    si.maxLod = 0.0f;
    RAD__VK_CHECK(vk, vkCreateSampler(vk->device, &si, NULL, &vk->sampler), "vkCreateSampler");

    memset(b, 0, sizeof b);
    for (k = 0; k < RAD__VK_B_COUNT; ++k) {
        b[k].binding = k;
        b[k].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        b[k].descriptorCount = 1;
        b[k].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    memset(&li, 0, sizeof li);
    li.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    li.bindingCount = RAD__VK_B_COUNT;
    li.pBindings = b;
    RAD__VK_CHECK(vk, vkCreateDescriptorSetLayout(vk->device, &li, NULL, &vk->set_layout[0]), "vkCreateDescriptorSetLayout");
    /* Set 1, per chunk: binding 0 the tiles' buffer or binding 1 the tiles' image; a chunk
     * writes only the one its tile shader reads. */
    b[1].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    b[1].pImmutableSamplers = &vk->sampler;
    li.bindingCount = 2;
    RAD__VK_CHECK(vk, vkCreateDescriptorSetLayout(vk->device, &li, NULL, &vk->set_layout[1]), "vkCreateDescriptorSetLayout");
    range.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    range.offset = 0;
    range.size = sizeof(rad__vk_pc);
    memset(&pli, 0, sizeof pli);
    pli.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    pli.setLayoutCount = 2;
    pli.pSetLayouts = vk->set_layout;
    pli.pushConstantRangeCount = 1;
    pli.pPushConstantRanges = &range;
    RAD__VK_CHECK(vk, vkCreatePipelineLayout(vk->device, &pli, NULL, &vk->layout), "vkCreatePipelineLayout");
    /* prep and finish serve every matrix kind; compiled now so a bad driver fails at create. */
    {
        rad_result r = rad__vk_pipeline(vk, RAD__VK_PIPE_PREP);
        if (!r) r = rad__vk_pipeline(vk, RAD__VK_PIPE_FINISH);
        if (r) return r;
    }
    return RAD_OK;
}

static rad_result rad__vk_create(const rad_device_desc *desc, void **impl)
{
    rad__vk *vk = (rad__vk *)rad__calloc(&desc->hooks, 1, sizeof *vk);
    rad_result r;
    *impl = NULL;
    if (!vk) return RAD_ERROR_OUT_OF_MEMORY;
    vk->hooks = desc->hooks;
    vk->flags = desc->flags;
    vk->max_tile_req = desc->max_tile;
    r = rad__vk_init_instance(vk);
    if (!r) r = rad__vk_pick_device(vk);
    if (!r) r = rad__vk_init_device(vk);
    if (!r) r = rad__vk_init_objects(vk);
    if (r) {
        rad__vk_destroy(vk);
        return r;
    }
    rad__log(&vk->hooks, RAD_LOG_INFO, "vk: using '%s' (Vulkan %u.%u), BC1 %s", vk->props.deviceName,
             (unsigned)(vk->props.apiVersion >> 22), (unsigned)((vk->props.apiVersion >> 12) & 0x3FFu),
             vk->bc1_image ? "sampled from images" : "decoded in the shader");
    *impl = vk;
    return RAD_OK;
}

/* ------------------------------------------------------------ upload */

/* Tile side limit for a matrix kind: T = min(device limit, desc->max_tile), a multiple of 4. */
static uint32_t rad__vk_tile_limit(const rad__vk *vk, uint32_t kind)
{
    double bytes_per_texel = kind == RAD_MATRIX_RGB_F32 ? 12.0 : kind == RAD_MATRIX_FORM_FACTORS_F32 ? 4.0 : 0.5;
    double t;
    uint32_t side;
    if (kind == RAD_MATRIX_BC1 && vk->bc1_image) {
        side = vk->image_side;
        t = sqrt((double)vk->image_bytes / bytes_per_texel); /* one layer must fit the resource */
    } else {
        side = 0xFFFFFFFFu;
        t = sqrt((double)vk->buffer_bytes / bytes_per_texel);
    }
    if (t < (double)side) side = (uint32_t)t;
    /* dispatch: Te/4 work groups in x */
    if (side / 4 > vk->props.limits.maxComputeWorkGroupCount[0]) side = 4 * vk->props.limits.maxComputeWorkGroupCount[0];
    if (vk->max_tile_req && vk->max_tile_req < side) side = vk->max_tile_req;
    side &= ~3u;
    return side < 4 ? 4 : side;
}

/* The image (BC1: one layer per tile) or storage buffer of one chunk, counted in device_bytes. */
static rad_result rad__vk_chunk_storage(rad__vk *vk, rad__vk_chunk *c, int image, VkDeviceSize tile_bytes)
{
    if (image) {
        VkImageCreateInfo ii;
        VkImageViewCreateInfo vi;
        VkMemoryRequirements req;
        rad_result r;
        memset(&ii, 0, sizeof ii);
        ii.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO;
        ii.imageType = VK_IMAGE_TYPE_2D;
        ii.format = VK_FORMAT_BC1_RGB_UNORM_BLOCK;
        ii.extent.width = ii.extent.height = vk->te;
        ii.extent.depth = 1;
        ii.mipLevels = 1;
        ii.arrayLayers = c->count;
        ii.samples = VK_SAMPLE_COUNT_1_BIT;
        ii.tiling = VK_IMAGE_TILING_OPTIMAL;
        ii.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
        ii.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
        ii.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        RAD__VK_CHECK(vk, vkCreateImage(vk->device, &ii, NULL, &c->image), "vkCreateImage");
        vkGetImageMemoryRequirements(vk->device, c->image, &req);
        r = rad__vk_alloc(vk, &req, RAD__VK_MEM_DEVICE, &c->image_mem);
        if (r) return r;
        RAD__VK_CHECK(vk, vkBindImageMemory(vk->device, c->image, c->image_mem, 0), "vkBindImageMemory");
        vk->device_bytes += req.size;
        memset(&vi, 0, sizeof vi);
        vi.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO;
        vi.image = c->image;
        vi.viewType = VK_IMAGE_VIEW_TYPE_2D_ARRAY;
        vi.format = ii.format;
        vi.subresourceRange.aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
        vi.subresourceRange.levelCount = 1;
        vi.subresourceRange.layerCount = c->count;
        RAD__VK_CHECK(vk, vkCreateImageView(vk->device, &vi, NULL, &c->view), "vkCreateImageView");
    } else {
        rad_result r = rad__vk_buf_create(vk, &c->buf, tile_bytes * c->count,
                                          VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                          RAD__VK_MEM_DEVICE);
        if (r) return r;
        vk->device_bytes += c->buf.size;
    }
    return RAD_OK;
}

static rad_result rad__vk_make_chunks(rad__vk *vk, int image, VkDeviceSize tile_bytes)
{
    uint32_t tiles = vk->nt * vk->nt, per, k;
    VkDeviceSize cap = image ? vk->image_bytes : vk->buffer_bytes;
    per = cap / tile_bytes > 0xFFFFu ? 0xFFFFu : (uint32_t)(cap / tile_bytes);
    if (per > vk->props.limits.maxComputeWorkGroupCount[1]) per = vk->props.limits.maxComputeWorkGroupCount[1];
    if (image && per > vk->image_layers) per = vk->image_layers;
    if (per < 1) per = 1;
    vk->chunk_count = (tiles + per - 1) / per;
    vk->chunks = (rad__vk_chunk *)rad__calloc(&vk->hooks, vk->chunk_count, sizeof *vk->chunks);
    if (!vk->chunks) {
        vk->chunk_count = 0;
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (k = 0; k < vk->chunk_count; ++k) {
        rad__vk_chunk *c = &vk->chunks[k];
        rad_result r;
        c->t0 = k * per;
        c->count = tiles - c->t0 < per ? tiles - c->t0 : per;
        r = rad__vk_chunk_storage(vk, c, image, tile_bytes);
        if (r) return r;
    }
    return RAD_OK;
}

/* ------------------------------------------------------------ block-sparse BC1 */

/* The device's tile index and packing are backends/tiles.c's (shared with GL). */
typedef rad__tile_src rad__vk_src;

/* Sets te (the device tile side), sp_rows and sp_tiles. */
static rad_result rad__vk_sparse_index(rad__vk *vk, const rad_matrix *m, uint32_t **idx_out, rad__vk_src **src_out)
{
    return rad__tiles_device_index(&vk->hooks, m, vk->tmax, idx_out, src_out, &vk->te, &vk->sp_rows, &vk->sp_tiles);
}

/* The chunks of a sparse view: layers per chunk bounded like the dense chunks and, under a
 * forced max_tile, by the texels of one T x T tile (so tests reach several chunks and slices).
 * Sets chunks and nt (the slice count). */
static rad_result rad__vk_make_sparse_chunks(rad__vk *vk, int image, VkDeviceSize tile_bytes, const uint32_t *idx)
{
    VkDeviceSize cap = image ? vk->image_bytes : vk->buffer_bytes;
    uint32_t L = cap / tile_bytes > 0xFFFFu ? 0xFFFFu : (uint32_t)(cap / tile_bytes), k, *end;
    uint32_t s = vk->te;
    rad__tile_range *runs;
    rad_result r;
    if (image && L > vk->image_layers) L = vk->image_layers;
    if (vk->max_tile_req && L > (vk->tmax / s) * (vk->tmax / s)) L = (vk->tmax / s) * (vk->tmax / s);
    if (L < 1) L = 1;
    vk->chunk_count = rad__tiles_pack(idx, vk->sp_rows, L, s, NULL, NULL, NULL);
    vk->nt = 0;
    if (!vk->chunk_count) return RAD_OK;
    vk->chunks = (rad__vk_chunk *)rad__calloc(&vk->hooks, vk->chunk_count, sizeof *vk->chunks);
    end = (uint32_t *)rad__calloc(&vk->hooks, vk->chunk_count, sizeof *end);
    runs = (rad__tile_range *)rad__calloc(&vk->hooks, vk->chunk_count, sizeof *runs);
    if (!vk->chunks || !end || !runs) {
        rad__free(&vk->hooks, end);
        rad__free(&vk->hooks, runs);
        vk->chunk_count = 0;
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    rad__tiles_pack(idx, vk->sp_rows, L, s, runs, end, &vk->nt);
    for (k = 0; k < vk->chunk_count; ++k) {
        vk->chunks[k].t0 = runs[k].k0;
        vk->chunks[k].count = runs[k].count;
        vk->chunks[k].row0 = runs[k].row0;
        vk->chunks[k].rows = runs[k].rows;
        vk->chunks[k].slice = runs[k].slice;
    }
    rad__free(&vk->hooks, end);
    rad__free(&vk->hooks, runs);
    for (k = 0; k < vk->chunk_count; ++k) {
        r = rad__vk_chunk_storage(vk, &vk->chunks[k], image, tile_bytes);
        if (r) return r;
    }
    return RAD_OK;
}

/* Streams the stored tiles to their layers (image) or places (buffer); a device tile is s x s
 * blocks of one of the view's tiles, copied block row by block row. */
static rad_result rad__vk_stage_sparse(rad__vk *vk, rad__vk_stage *st, const rad_matrix *m, const rad__vk_src *src)
{
    uint32_t qs = vk->te / 4, qt = m->tile_size / 4, k, lt, rows_per = qs;
    VkDeviceSize row_bytes = (VkDeviceSize)qs * 8;
    size_t tile = (size_t)qt * qt * 8;
    const uint8_t *blocks = (const uint8_t *)m->blocks;
    if ((VkDeviceSize)rows_per * row_bytes > st->cap) rows_per = (uint32_t)(st->cap / row_bytes);
    for (k = 0; k < vk->chunk_count; ++k) {
        const rad__vk_chunk *c = &vk->chunks[k];
        for (lt = 0; lt < c->count; ++lt) {
            const rad__vk_src *sr = &src[c->t0 + lt];
            const uint8_t *base = blocks + sr->k * tile + ((size_t)sr->sy * qs * qt + (size_t)sr->sx * qs) * 8;
            uint32_t by = 0;
            while (by < qs) {
                uint32_t rows = qs - by < rows_per ? qs - by : rows_per, rr;
                uint8_t *p;
                rad_result r = rad__vk_stage_reserve(st, rows * row_bytes, &p);
                if (r) return r;
                for (rr = 0; rr < rows; ++rr)
                    memcpy(p + rr * row_bytes, base + (size_t)(by + rr) * qt * 8, (size_t)row_bytes);
                if (c->image) rad__vk_stage_commit_image(st, c->image, vk->te, lt, by, rows);
                else rad__vk_stage_commit_buffer(st, c->buf.buf, (VkDeviceSize)lt * qs * qs * 8 + by * row_bytes,
                                                 rows * row_bytes);
                by += rows;
            }
        }
    }
    return RAD_OK;
}

/* Layout transitions around the image copies (all chunks at once). */
static void rad__vk_image_barriers(rad__vk *vk, int to_shader)
{
    uint32_t k;
    for (k = 0; k < vk->chunk_count; ++k) {
        VkImageMemoryBarrier b;
        if (!vk->chunks[k].image) continue;
        memset(&b, 0, sizeof b);
        b.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER;
        b.srcAccessMask = to_shader ? VK_ACCESS_TRANSFER_WRITE_BIT : 0;
        b.dstAccessMask = to_shader ? VK_ACCESS_SHADER_READ_BIT : VK_ACCESS_TRANSFER_WRITE_BIT;
        b.oldLayout = to_shader ? VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL : VK_IMAGE_LAYOUT_UNDEFINED;
        b.newLayout = to_shader ? VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL : VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.image = vk->chunks[k].image;
        b.subresourceRange.aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
        b.subresourceRange.levelCount = 1;
        b.subresourceRange.layerCount = vk->chunks[k].count;
        vkCmdPipelineBarrier(vk->cb_upload,
                             to_shader ? VK_PIPELINE_STAGE_TRANSFER_BIT : VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
                             to_shader ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0,
                             NULL, 0, NULL, 1, &b);
    }
}

/* Streams the tiles: BC1 blocks (image layers or buffer) or float rows, zero-padded. */
static rad_result rad__vk_stage_tiles(rad__vk *vk, rad__vk_stage *st, const rad_matrix *m)
{
    uint32_t te = vk->te, k, lt;
    for (k = 0; k < vk->chunk_count; ++k) {
        const rad__vk_chunk *c = &vk->chunks[k];
        for (lt = 0; lt < c->count; ++lt) {
            uint32_t tile = c->t0 + lt, ti = tile / vk->nt, tj = tile % vk->nt;
            rad_result r;
            if (m->kind == RAD_MATRIX_BC1) {
                /* block rows of tile (ti, tj); as many per reservation as the staging holds */
                uint32_t tb = te / 4, nb = m->n4 / 4, by = 0, rows_per = tb;
                VkDeviceSize row_bytes = (VkDeviceSize)tb * 8;
                if ((VkDeviceSize)rows_per * row_bytes > st->cap) rows_per = (uint32_t)(st->cap / row_bytes);
                while (by < tb) {
                    uint32_t rows = tb - by < rows_per ? tb - by : rows_per, rr;
                    uint8_t *p;
                    r = rad__vk_stage_reserve(st, rows * row_bytes, &p);
                    if (r) return r;
                    for (rr = 0; rr < rows; ++rr, p += row_bytes) {
                        size_t gby = (size_t)ti * tb + by + rr, gbx = (size_t)tj * tb, valid = 0;
                        if (gby < nb && gbx < nb) valid = nb - gbx < tb ? nb - gbx : tb;
                        if (valid) memcpy(p, (const uint8_t *)m->blocks + 8 * (gby * nb + gbx), 8 * valid);
                        memset(p + 8 * valid, 0, (size_t)(row_bytes - 8 * valid));
                    }
                    if (c->image) rad__vk_stage_commit_image(st, c->image, te, lt, by, rows);
                    else rad__vk_stage_commit_buffer(st, c->buf.buf, (VkDeviceSize)lt * tb * tb * 8 + by * row_bytes,
                                                     rows * row_bytes);
                    by += rows;
                }
            } else {
                int planes = m->kind == RAD_MATRIX_RGB_F32 ? 3 : 1, pl;
                uint32_t row;
                size_t n = m->n;
                for (pl = 0; pl < planes; ++pl) {
                    const float *src = m->kind == RAD_MATRIX_RGB_F32 ? m->rgb[pl] : m->f;
                    for (row = 0; row < te; ++row) {
                        size_t gr = (size_t)ti * te + row, gc = (size_t)tj * te, valid = 0;
                        uint8_t *p;
                        r = rad__vk_stage_reserve(st, (VkDeviceSize)te * 4, &p);
                        if (r) return r;
                        if (gr < n && gc < n) valid = n - gc < te ? n - gc : te;
                        if (valid) memcpy(p, src + gr * n + gc, 4 * valid);
                        memset(p + 4 * valid, 0, 4 * (te - valid));
                        rad__vk_stage_commit_buffer(
                            st, c->buf.buf, (((VkDeviceSize)lt * planes + (VkDeviceSize)pl) * te + row) * te * 4,
                            (VkDeviceSize)te * 4);
                    }
                }
            }
        }
    }
    return RAD_OK;
}

static void rad__vk_set_buffer(VkWriteDescriptorSet *w, VkDescriptorBufferInfo *bi, VkDescriptorSet set,
                               uint32_t binding, VkBuffer buf)
{
    memset(w, 0, sizeof *w);
    bi->buffer = buf;
    bi->offset = 0;
    bi->range = VK_WHOLE_SIZE;
    w->sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    w->dstSet = set;
    w->dstBinding = binding;
    w->descriptorCount = 1;
    w->descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    w->pBufferInfo = bi;
}

static rad_result rad__vk_descriptors(rad__vk *vk)
{
    VkDescriptorPoolSize sizes[2];
    VkDescriptorPoolCreateInfo pi;
    VkDescriptorSetAllocateInfo ai;
    VkWriteDescriptorSet w[RAD__VK_B_COUNT];
    VkDescriptorBufferInfo bi[RAD__VK_B_COUNT];
    VkBuffer set0[RAD__VK_B_COUNT];
    uint32_t k;
    sizes[0].type = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    sizes[0].descriptorCount = RAD__VK_B_COUNT + vk->chunk_count;
    sizes[1].type = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    sizes[1].descriptorCount = vk->chunk_count;
    memset(&pi, 0, sizeof pi);
    pi.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pi.maxSets = 1 + vk->chunk_count;
    pi.poolSizeCount = vk->chunk_count ? 2 : 1; /* a pool size may not be 0 (sparse, no tile) */
    pi.pPoolSizes = sizes;
    RAD__VK_CHECK(vk, vkCreateDescriptorPool(vk->device, &pi, NULL, &vk->dpool), "vkCreateDescriptorPool");
    memset(&ai, 0, sizeof ai);
    ai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    ai.descriptorPool = vk->dpool;
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &vk->set_layout[0];
    RAD__VK_CHECK(vk, vkAllocateDescriptorSets(vk->device, &ai, &vk->set0), "vkAllocateDescriptorSets");
    /* unused inputs point at a small dummy buffer: every binding stays valid */
    set0[RAD__VK_B_X] = vk->x.buf;
    set0[RAD__VK_B_PERM] = vk->perm.buf ? vk->perm.buf : vk->dummy.buf;
    set0[RAD__VK_B_RHO] = vk->rho.buf ? vk->rho.buf : vk->dummy.buf;
    set0[RAD__VK_B_XP] = vk->xp.buf;
    set0[RAD__VK_B_PART] = vk->part.buf;
    set0[RAD__VK_B_ROW_SCALE] = vk->row_scale.buf ? vk->row_scale.buf : vk->dummy.buf;
    set0[RAD__VK_B_ROWPTR] = vk->rowptr.buf ? vk->rowptr.buf : vk->dummy.buf;
    set0[RAD__VK_B_OUTL] = vk->outl.buf ? vk->outl.buf : vk->dummy.buf;
    set0[RAD__VK_B_Y] = vk->ydev.buf;
    set0[RAD__VK_B_TIDX] = vk->tidx.buf ? vk->tidx.buf : vk->dummy.buf;
    for (k = 0; k < RAD__VK_B_COUNT; ++k) rad__vk_set_buffer(&w[k], &bi[k], vk->set0, k, set0[k]);
    vkUpdateDescriptorSets(vk->device, RAD__VK_B_COUNT, w, 0, NULL);
    for (k = 0; k < vk->chunk_count; ++k) {
        rad__vk_chunk *c = &vk->chunks[k];
        VkDescriptorImageInfo ii;
        ai.pSetLayouts = &vk->set_layout[1];
        RAD__VK_CHECK(vk, vkAllocateDescriptorSets(vk->device, &ai, &c->set), "vkAllocateDescriptorSets");
        if (c->image) {
            memset(&w[0], 0, sizeof w[0]);
            ii.sampler = VK_NULL_HANDLE; /* immutable */
            ii.imageView = c->view;
            ii.imageLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
            w[0].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
            w[0].dstSet = c->set;
            w[0].dstBinding = 1;
            w[0].descriptorCount = 1;
            w[0].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
            w[0].pImageInfo = &ii;
        } else {
            rad__vk_set_buffer(&w[0], &bi[0], c->set, 0, c->buf.buf);
        }
        vkUpdateDescriptorSets(vk->device, 1, w, 0, NULL);
    }
    return RAD_OK;
}

static void rad__vk_barrier(VkCommandBuffer cb, VkPipelineStageFlags src_stage, VkAccessFlags src,
                            VkPipelineStageFlags dst_stage, VkAccessFlags dst)
{
    VkMemoryBarrier b;
    memset(&b, 0, sizeof b);
    b.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    b.srcAccessMask = src;
    b.dstAccessMask = dst;
    vkCmdPipelineBarrier(cb, src_stage, dst_stage, 0, 1, &b, 0, NULL, 0, NULL);
}

static void rad__vk_compute_barrier(VkCommandBuffer cb)
{
    rad__vk_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT,
                    VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

/* The whole multiply, recorded once per upload. */
static rad_result rad__vk_record(rad__vk *vk, int tile_pipe, uint32_t prep_flags, uint32_t finish_flags)
{
    VkCommandBufferBeginInfo bi;
    VkCommandBuffer cb = vk->cb_mul;
    VkBufferCopy copy;
    rad__vk_pc pc = vk->pc;
    uint32_t b, k, bounces = vk->kind == RAD_MATRIX_FORM_FACTORS_F32 ? vk->bounces : 1;
    memset(&bi, 0, sizeof bi);
    bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    RAD__VK_CHECK(vk, vkBeginCommandBuffer(cb, &bi), "vkBeginCommandBuffer");
    vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, vk->layout, 0, 1, &vk->set0, 0, NULL);
    pc.flags = prep_flags;
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, vk->pipes[RAD__VK_PIPE_PREP]);
    vkCmdPushConstants(cb, vk->layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof pc, &pc);
    vkCmdDispatch(cb, (vk->side + RAD__VK_WG_VEC - 1) / RAD__VK_WG_VEC, 1, 1);
    for (b = 0; b < bounces; ++b) {
        rad__vk_compute_barrier(cb);
        vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, vk->pipes[tile_pipe]);
        for (k = 0; k < vk->chunk_count; ++k) {
            const rad__vk_chunk *c = &vk->chunks[k];
            pc.t0 = c->t0;
            pc.t1 = c->t0 + c->count;
            pc.row0 = c->row0;
            pc.slice = c->slice;
            vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, vk->layout, 1, 1, &c->set, 0, NULL);
            vkCmdPushConstants(cb, vk->layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof pc, &pc);
            /* chunks write disjoint parts of the partial sums: no barrier between them */
            if (vk->sparse) vkCmdDispatch(cb, c->rows, 1, 1);
            else vkCmdDispatch(cb, vk->te / 4, c->count, 1);
        }
        rad__vk_compute_barrier(cb);
        pc.flags = finish_flags;
        if (b > 0) pc.flags |= RAD__VK_F_ACCUMULATE;
        if (b + 1 < bounces) pc.flags |= RAD__VK_F_NEXT;
        vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, vk->pipes[RAD__VK_PIPE_FINISH]);
        vkCmdPushConstants(cb, vk->layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof pc, &pc);
        vkCmdDispatch(cb, (vk->n + RAD__VK_WG_VEC - 1) / RAD__VK_WG_VEC, 1, 1);
    }
    rad__vk_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                    VK_ACCESS_TRANSFER_READ_BIT);
    copy.srcOffset = copy.dstOffset = 0;
    copy.size = (VkDeviceSize)vk->n * 3 * sizeof(float);
    vkCmdCopyBuffer(cb, vk->ydev.buf, vk->y.buf, 1, &copy);
    rad__vk_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                    VK_ACCESS_HOST_READ_BIT);
    RAD__VK_CHECK(vk, vkEndCommandBuffer(cb), "vkEndCommandBuffer");
    return RAD_OK;
}

/* The prepared outliers (by row, in the view's order within a row as the CPU backend adds them,
 * columns permuted) as the shader reads them. */
static rad_result rad__vk_bc1_outliers(rad__vk *vk, const rad__prepared *p, rad__vk_outlier **outl_out)
{
    rad__vk_outlier *outl;
    size_t k;
    *outl_out = NULL;
    outl = (rad__vk_outlier *)rad__calloc(&vk->hooks, p->outlier_count ? p->outlier_count : 1, sizeof *outl);
    if (!outl) return RAD_ERROR_OUT_OF_MEMORY;
    for (k = 0; k < p->outlier_count; ++k) {
        outl[k].col = p->ocol[k];
        memcpy(outl[k].rgb, p->orgb + 3 * k, sizeof outl[k].rgb);
    }
    *outl_out = outl;
    return RAD_OK;
}

/* rad_log_decode's constants per channel (matrix.h): m(d) = ref exp2((d - 255) slope) for
 * d >= z (one rounding in the exponent, none at d = 255), and d * ramp for 0 < d < z. A channel
 * that is all zero keeps ref = 0. */
static void rad__vk_decode_constants(const rad__prepared *p, rad__vk_pc *pc)
{
    int c;
    pc->zl[0] = (float)p->zero_level;
    for (c = 0; c < 3; ++c) {
        if (!(p->ref[c] > 0.0f)) continue;
        pc->ref[c] = p->ref[c];
        pc->slope[c] = (float)p->slope;
        pc->ramp[c] = (float)((double)p->ref[c] * p->ramp);
    }
}

static rad_result rad__vk_upload(rad__vk *vk, const rad_matrix *m, const rad__prepared *p)
{
    rad__vk_stage st;
    uint32_t *tidx = NULL, prep_flags = 0, finish_flags = 0, planes;
    rad__vk_outlier *outl = NULL;
    rad__vk_src *tsrc = NULL;
    VkDeviceSize tidx_bytes = 0, tile_total;
    VkDeviceSize tile_bytes, side_bytes;
    const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    const VkPhysicalDeviceLimits *lim = &vk->props.limits;
    int tile_pipe, image;
    size_t outl_count = 0;
    rad_result r;

    memset(&st, 0, sizeof st);
    st.vk = vk;
    if (m->kind == RAD_MATRIX_BC1) {
        r = rad__vk_bc1_outliers(vk, p, &outl);
        if (r) return r;
        outl_count = m->outlier_count;
        vk->side = m->n4;
        image = vk->bc1_image;
        vk->sparse = m->tile_row_start != NULL;
        tile_pipe = vk->sparse ? (image ? RAD__VK_PIPE_SP_BC1TEX : RAD__VK_PIPE_SP_BC1BUF)
                               : (image ? RAD__VK_PIPE_BC1TEX : RAD__VK_PIPE_BC1BUF);
        prep_flags = RAD__VK_F_PERM;
        finish_flags = RAD__VK_F_PERM | (p->flags & RAD__VIEW_ROW_SCALE ? RAD__VK_F_ROW_SCALE : 0u) |
                       (p->flags & RAD__VIEW_OUTLIERS ? RAD__VK_F_OUTLIERS : 0u);
        rad__vk_decode_constants(p, &vk->pc);
    } else {
        vk->side = (m->n + 3u) & ~3u;
        image = 0;
        tile_pipe = m->kind == RAD_MATRIX_RGB_F32 ? RAD__VK_PIPE_RGB : RAD__VK_PIPE_FF;
        if (m->kind == RAD_MATRIX_FORM_FACTORS_F32) prep_flags = RAD__VK_F_RHO;
        vk->bounces = m->bounces;
    }
    vk->kind = m->kind;
    vk->n = m->n;
    /* tiles: nt = ceil(side / T) per side, all of the same side te <= T (balanced, so the
     * padding is < 4 nt texels per side instead of up to T) */
    vk->tmax = rad__vk_tile_limit(vk, m->kind);
    if (vk->sparse) {
        /* stored tiles only: side te = s, the side padded to whole tiles (edge tiles read x
         * there: zeros), nt = partial-sum slices */
        r = rad__vk_sparse_index(vk, m, &tidx, &tsrc);
        if (r) goto fail;
        if ((uint64_t)vk->sp_rows * vk->te > 0x3FFFFFFFu) {
            r = RAD_ERROR_LIMIT;
            goto fail;
        }
        vk->side = vk->sp_rows * vk->te;
        tidx_bytes = ((VkDeviceSize)vk->sp_rows + 1 + vk->sp_tiles) * 4;
        tile_bytes = (VkDeviceSize)vk->te * vk->te / 2;
        r = rad__vk_make_sparse_chunks(vk, image, tile_bytes, tidx);
        if (r) goto fail;
        tile_total = (VkDeviceSize)vk->sp_tiles * tile_bytes;
    } else {
        vk->nt = (vk->side + vk->tmax - 1) / vk->tmax;
        vk->te = 4 * (((vk->side / 4) + vk->nt - 1) / vk->nt);
        planes = m->kind == RAD_MATRIX_RGB_F32 ? 3u : 1u;
        tile_bytes = m->kind == RAD_MATRIX_BC1 ? (VkDeviceSize)vk->te * vk->te / 2
                                               : (VkDeviceSize)vk->te * vk->te * 4 * planes;
        tile_total = (VkDeviceSize)vk->nt * vk->nt * tile_bytes;
    }
    side_bytes = (VkDeviceSize)vk->side * 16;
    if ((uint64_t)vk->nt * vk->nt > 0xFFFFFFFFu || side_bytes * vk->nt > lim->maxStorageBufferRange ||
        (VkDeviceSize)outl_count * sizeof(rad__vk_outlier) > lim->maxStorageBufferRange ||
        tidx_bytes > lim->maxStorageBufferRange ||
        (vk->sparse && vk->side / 4 > lim->maxComputeWorkGroupCount[0]) ||
        (vk->side + RAD__VK_WG_VEC - 1) / RAD__VK_WG_VEC > lim->maxComputeWorkGroupCount[0]) {
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: matrix of side %u with %u x %u tiles exceeds the device limits",
                 vk->side, vk->nt, vk->nt);
        r = RAD_ERROR_LIMIT;
        goto fail;
    }
    r = rad__vk_pipeline(vk, tile_pipe);
    if (r) goto fail;
    if (!vk->sparse) r = rad__vk_make_chunks(vk, image, tile_bytes);
    if (r) goto fail;
    /* vectors and per-row data */
    {
        rad__vk_breq q[12];
        int nq = 0;
#define RAD__VK_REQ(b, sz, us, wh) (q[nq].buf = (b), q[nq].size = (sz), q[nq].usage = (us), q[nq++].where = (wh))
        RAD__VK_REQ(&vk->x, (VkDeviceSize)m->n * 12, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, RAD__VK_MEM_UPLOAD);
        RAD__VK_REQ(&vk->y, (VkDeviceSize)m->n * 12, VK_BUFFER_USAGE_TRANSFER_DST_BIT, RAD__VK_MEM_READBACK);
        RAD__VK_REQ(&vk->xp, side_bytes, storage, RAD__VK_MEM_DEVICE);
        RAD__VK_REQ(&vk->part, side_bytes * vk->nt, storage, RAD__VK_MEM_DEVICE);
        RAD__VK_REQ(&vk->ydev, (VkDeviceSize)m->n * 12, storage | VK_BUFFER_USAGE_TRANSFER_SRC_BIT, RAD__VK_MEM_DEVICE);
        RAD__VK_REQ(&vk->dummy, 256, storage, RAD__VK_MEM_DEVICE);
        if (m->kind == RAD_MATRIX_BC1) {
            RAD__VK_REQ(&vk->perm, (VkDeviceSize)m->n * 4, storage, RAD__VK_MEM_DEVICE);
            if (m->row_scale) RAD__VK_REQ(&vk->row_scale, (VkDeviceSize)m->n * 12, storage, RAD__VK_MEM_DEVICE);
            if (outl_count) {
                RAD__VK_REQ(&vk->rowptr, ((VkDeviceSize)m->n + 1) * 4, storage, RAD__VK_MEM_DEVICE);
                RAD__VK_REQ(&vk->outl, (VkDeviceSize)outl_count * sizeof *outl, storage, RAD__VK_MEM_DEVICE);
            }
            if (vk->sparse) RAD__VK_REQ(&vk->tidx, tidx_bytes, storage, RAD__VK_MEM_DEVICE);
        }
        if (m->kind == RAD_MATRIX_FORM_FACTORS_F32) RAD__VK_REQ(&vk->rho, (VkDeviceSize)m->n * 12, storage, RAD__VK_MEM_DEVICE);
#undef RAD__VK_REQ
        r = rad__vk_buffers(vk, q, nq);
        if (r) goto fail;
    }
    memset(vk->x.map, 0, (size_t)m->n * 12);
    memset(vk->y.map, 0, (size_t)m->n * 12);
    vk->device_bytes += vk->perm.size + vk->row_scale.size + vk->rowptr.size + vk->outl.size + vk->rho.size +
                        vk->tidx.size;

    /* copy everything through one staging buffer */
    {
        VkDeviceSize total = tile_total + tidx_bytes + (VkDeviceSize)m->n * 32 +
                             (VkDeviceSize)outl_count * sizeof *outl + side_bytes * (vk->nt + 1) + 1024;
        st.cap = total < RAD__VK_STAGING_CAP ? total : RAD__VK_STAGING_CAP;
        r = rad__vk_buf_create(vk, &st.buf, st.cap, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, RAD__VK_MEM_UPLOAD);
        if (r) goto fail;
    }
    r = rad__vk_stage_open(&st);
    if (r) goto fail;
    rad__vk_image_barriers(vk, 0);
    r = vk->sparse ? rad__vk_stage_sparse(vk, &st, m, tsrc) : rad__vk_stage_tiles(vk, &st, m);
    /* the padding of xp and the partial sums start at zero */
    if (!r) r = rad__vk_stage_write(&st, vk->xp.buf, 0, NULL, side_bytes);
    if (!r) r = rad__vk_stage_write(&st, vk->part.buf, 0, NULL, side_bytes * vk->nt);
    if (!r) r = rad__vk_stage_write(&st, vk->ydev.buf, 0, NULL, (VkDeviceSize)m->n * 12);
    if (!r) r = rad__vk_stage_write(&st, vk->dummy.buf, 0, NULL, 256);
    if (!r && vk->perm.buf) r = rad__vk_stage_write(&st, vk->perm.buf, 0, m->perm, (VkDeviceSize)m->n * 4);
    if (!r && vk->row_scale.buf) r = rad__vk_stage_write(&st, vk->row_scale.buf, 0, m->row_scale, (VkDeviceSize)m->n * 12);
    if (!r && vk->rowptr.buf) r = rad__vk_stage_write(&st, vk->rowptr.buf, 0, p->orow, ((VkDeviceSize)m->n + 1) * 4);
    if (!r && vk->outl.buf) r = rad__vk_stage_write(&st, vk->outl.buf, 0, outl, (VkDeviceSize)outl_count * sizeof *outl);
    if (!r && vk->rho.buf) r = rad__vk_stage_write(&st, vk->rho.buf, 0, m->rho, (VkDeviceSize)m->n * 12);
    if (!r && vk->tidx.buf) r = rad__vk_stage_write(&st, vk->tidx.buf, 0, tidx, tidx_bytes);
    if (!r) r = rad__vk_stage_open(&st);
    if (!r) {
        rad__vk_stage_emit(&st);
        rad__vk_image_barriers(vk, 1);
        rad__vk_barrier(vk->cb_upload, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
        r = rad__vk_stage_flush(&st);
    }
    if (st.open) { /* an error left the upload command buffer recording: close it unsubmitted */
        vkEndCommandBuffer(vk->cb_upload);
        vkResetCommandPool(vk->device, vk->pool[0], 0);
    }
    rad__vk_buf_free(vk, &st.buf);
    if (r) goto fail;

    vk->pc.n = m->n;
    vk->pc.side = vk->side;
    vk->pc.tside = vk->te;
    vk->pc.nt = vk->nt;
    vk->pc.colofs = vk->sp_rows + 1;
    r = rad__vk_descriptors(vk);
    if (!r) r = rad__vk_record(vk, tile_pipe, prep_flags, finish_flags);
    if (r) goto fail;
    rad__free(&vk->hooks, outl);
    rad__free(&vk->hooks, tidx);
    rad__free(&vk->hooks, tsrc);
    return RAD_OK;
fail:
    if (st.buf.buf) {
        if (st.open) {
            vkEndCommandBuffer(vk->cb_upload);
            vkResetCommandPool(vk->device, vk->pool[0], 0);
        }
        rad__vk_buf_free(vk, &st.buf);
    }
    rad__free(&vk->hooks, outl);
    rad__free(&vk->hooks, tidx);
    rad__free(&vk->hooks, tsrc);
    rad__vk_free_matrix(vk);
    return r;
}

static rad_result rad__vk_upload_matrix(void *impl, const rad_matrix *m, rad__prepared *p)
{
    rad__vk *vk = (rad__vk *)impl;
    rad_result r = rad__vk_wait(vk);
    if (r) return r;
    /* the previous matrix goes first, as in the CPU backend; the multiply buffer is re-recorded */
    vkResetCommandPool(vk->device, vk->pool[1], 0);
    rad__vk_free_matrix(vk);
    memset(&vk->pc, 0, sizeof vk->pc);
    /* rad__matrix_prepare checked the view; what is left are this backend's limits */
    if (m->kind == RAD_MATRIX_FORM_FACTORS_F32 && m->bounces > RAD__VK_MAX_BOUNCES) {
        /* every bounce is recorded in the command buffer */
        rad__log(&vk->hooks, RAD_LOG_ERROR, "vk: %u naive bounces; at most %u are supported", m->bounces,
                 RAD__VK_MAX_BOUNCES);
        return RAD_ERROR_LIMIT;
    }
    if (m->n > 0x3FFFFFFFu) return RAD_ERROR_LIMIT;
    return rad__vk_upload(vk, m, p);
}

static rad_result rad__vk_upload_vector(void *impl, const float *x)
{
    rad__vk *vk = (rad__vk *)impl;
    rad_result r;
    if (!vk->kind) return RAD_ERROR_NO_MATRIX;
    r = rad__vk_wait(vk); /* the last multiply may still read x */
    if (r) return r;
    memcpy(vk->x.map, x, (size_t)vk->n * 3 * sizeof(float));
    return RAD_OK;
}

static rad_result rad__vk_multiply(void *impl)
{
    rad__vk *vk = (rad__vk *)impl;
    VkSubmitInfo si;
    rad_result r;
    if (!vk->kind) return RAD_ERROR_NO_MATRIX;
    r = rad__vk_wait(vk);
    if (r) return r;
    memset(&si, 0, sizeof si);
    si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    si.commandBufferCount = 1;
    si.pCommandBuffers = &vk->cb_mul;
    RAD__VK_CHECK(vk, vkResetFences(vk->device, 1, &vk->fence), "vkResetFences");
    RAD__VK_CHECK(vk, vkQueueSubmit(vk->queue, 1, &si, vk->fence), "vkQueueSubmit");
    vk->in_flight = 1;
    return RAD_OK;
}

static rad_result rad__vk_read_back(void *impl, float *y)
{
    rad__vk *vk = (rad__vk *)impl;
    rad_result r;
    if (!vk->kind) return RAD_ERROR_NO_MATRIX;
    r = rad__vk_wait(vk);
    if (r) return r;
    memcpy(y, vk->y.map, (size_t)vk->n * 3 * sizeof(float));
    return RAD_OK;
}

static void rad__vk_get_info(void *impl, rad_device_info *info)
{
    const rad__vk *vk = (const rad__vk *)impl;
    memcpy(info->name, vk->name, sizeof info->name);
    info->max_tile = vk->kind ? vk->tmax : rad__vk_tile_limit(vk, RAD_MATRIX_BC1);
    info->tiles = vk->sparse ? vk->sp_tiles : vk->nt * vk->nt;
    info->device_bytes = vk->device_bytes;
    info->software = vk->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
}

const rad__backend rad__backend_vk = {
    RAD_BACKEND_VK, "vk", RAD__CAP_ALL_VIEWS, rad__vk_create, rad__vk_destroy, rad__vk_upload_matrix,
    rad__vk_upload_vector, rad__vk_multiply, rad__vk_read_back, rad__vk_get_info
};
