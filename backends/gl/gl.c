/* gl.c - the OpenGL 4.3 compute backend: y = S x with S as BC1 textures (decoded by the
 * texture unit), float RGB textures, or the naive k-bounce product with F.
 *
 * Layout on the device. The matrix (padded to n4 for BC1) is cut into tiles of side T (the
 * device's GL_MAX_TEXTURE_SIZE or desc->max_tile, a multiple of 4), one texture each, so n is
 * bounded by memory rather than by one texture. A multiply is one dispatch per tile: a work
 * group takes 4 rows of the tile, its 64 threads stride over the columns with float partial
 * sums and a shared-memory tree adds them up (the error grows with T/64 + log2(64) terms, not
 * with n). Each tile column writes its own slice of a partial-sum buffer, so tiles never race
 * and need no atomics; one "finish" dispatch then adds the slices in a fixed order, applies
 * the row scales, undoes the permutation and adds the exact outliers (CSR by row).
 * Vectors live in SSBOs as vec4 (RGB + pad). multiply only enqueues (glFlush, no glFinish);
 * read_back waits in glGetBufferSubData.
 * A block-sparse BC1 view keeps only its stored tiles, as layers of a few 2D array textures,
 * and its tile index in an SSBO; each block row walks its stored tiles (docs/backends.md). */
#include "backend.h"
#include "gl_ctx.h"
#include "tiles.h"

#include <math.h>
#include <string.h>

/* ---------------------------------------------------------------- shaders */
/* Shared head of the tile kernels: tile uniforms, vectors and the row reduction. */
static const char rad__gl_src_tile_head[] =
    "#version 430 core\n"
    "layout(local_size_x = 64) in;\n"
    "layout(location = 0) uniform ivec4 u_tile;\n" /* first row, first column, width, height */
    "layout(location = 1) uniform ivec4 u_part;\n" /* x: slice offset of this tile column */
    "layout(location = 2) uniform vec4 u_dec;\n"   /* BC1: kB, kC, kR, zero level */
    "layout(std430, binding = 0) readonly buffer Xb { vec4 xv[]; };\n"
    "layout(std430, binding = 1) writeonly buffer Pb { vec4 part[]; };\n"
    "shared vec3 red[4][64];\n"
    "#define RAD_STEP(s) if (t < s) { red[0][t] += red[0][t + s]; red[1][t] += red[1][t + s];"
    " red[2][t] += red[2][t + s]; red[3][t] += red[3][t + s]; } memoryBarrierShared(); barrier();\n"
    "void store_rows(vec3 a0, vec3 a1, vec3 a2, vec3 a3, int lr) {\n"
    "  uint t = gl_LocalInvocationID.x;\n"
    "  red[0][t] = a0; red[1][t] = a1; red[2][t] = a2; red[3][t] = a3;\n"
    "  memoryBarrierShared(); barrier();\n"
    "  RAD_STEP(32u) RAD_STEP(16u) RAD_STEP(8u) RAD_STEP(4u) RAD_STEP(2u) RAD_STEP(1u)\n"
    "  if (t < 4u && lr + int(t) < u_tile.w)\n"
    "    part[u_part.x + u_tile.x + lr + int(t)] = vec4(red[t][0], 0.0);\n"
    "}\n";

/* The dense kinds read one 2D texture per tile. */
static const char rad__gl_src_tex2d[] = "layout(binding = 0) uniform sampler2D u_tex;\n";

/* BC1 texel to value. d = 255 * texel; value / ref = 2^(kB d + kC) at and above the zero level,
 * the linear ramp kR d below it, exactly 0 for d = 0 (rad_log_decode; ref is folded into the
 * row scale). */
static const char rad__gl_src_dec[] =
    "vec3 dec(vec4 c) {\n"
    "  vec3 d = c.rgb * 255.0;\n"
    "  vec3 e = exp2(d * u_dec.x + u_dec.y);\n"
    "  vec3 v = mix(d * u_dec.z, e, greaterThanEqual(d, vec3(u_dec.w)));\n"
    "  return mix(vec3(0.0), v, greaterThan(d, vec3(0.0)));\n"
    "}\n";

/* BC1: each thread takes whole 4x4 blocks (16 texelFetch, decoded by the texture unit),
 * adjacent threads adjacent blocks. */
static const char rad__gl_src_tile_bc1[] =
    "#define TX(c, r) dec(texelFetch(u_tex, ivec2(c, r), 0))\n"
    "#define ROW(a, r) a += TX(cx, r) * x0 + TX(cx + 1, r) * x1 + TX(cx + 2, r) * x2 + TX(cx + 3, r) * x3\n"
    "void main() {\n"
    "  int lr = int(gl_WorkGroupID.x) * 4;\n"
    "  vec3 a0 = vec3(0.0), a1 = a0, a2 = a0, a3 = a0;\n"
    "  for (int cx = 4 * int(gl_LocalInvocationID.x); cx < u_tile.z; cx += 256) {\n"
    "    int j = u_tile.y + cx;\n"
    "    vec3 x0 = xv[j].rgb, x1 = xv[j + 1].rgb, x2 = xv[j + 2].rgb, x3 = xv[j + 3].rgb;\n"
    "    ROW(a0, lr); ROW(a1, lr + 1); ROW(a2, lr + 2); ROW(a3, lr + 3);\n"
    "  }\n"
    "  store_rows(a0, a1, a2, a3, lr);\n"
    "}\n";

/* Block-sparse BC1: one dispatch per texture array of stored tiles (layers k0 = u_tile.y ..
 * u_tile.z - 1, side s = u_part.y), a work group per block row (u_part.z + group id). The row's
 * stored tiles come from the index tidx (row starts, then at u_part.w the tile columns); the
 * 64 threads stride over the (tile, block column) pairs of those tiles that lie in this array,
 * so the work follows the stored tiles and a missing tile costs nothing. */
static const char rad__gl_src_tile_sparse[] =
    "layout(binding = 0) uniform sampler2DArray u_arr;\n"
    "layout(std430, binding = 2) readonly buffer Tb { uint tidx[]; };\n"
    "#define TA(c, r) dec(texelFetch(u_arr, ivec3(c, r, lay), 0))\n"
    "#define ROWA(a, r) a += TA(cx, r) * x0 + TA(cx + 1, r) * x1 + TA(cx + 2, r) * x2 + TA(cx + 3, r) * x3\n"
    "void main() {\n"
    "  int row = 4 * (u_part.z + int(gl_WorkGroupID.x)), s = u_part.y, bw = s / 4;\n"
    "  int tr = row / s, lr = row - tr * s;\n"
    "  int kb = max(int(tidx[tr]), u_tile.y), ke = min(int(tidx[tr + 1]), u_tile.z);\n"
    "  vec3 a0 = vec3(0.0), a1 = a0, a2 = a0, a3 = a0;\n"
    "  for (int q = int(gl_LocalInvocationID.x); q < (ke - kb) * bw; q += 64) {\n"
    "    int t = q / bw, k = kb + t, lay = k - u_tile.y, cx = 4 * (q - t * bw);\n"
    "    int j = int(tidx[u_part.w + k]) * s + cx;\n"
    "    vec3 x0 = xv[j].rgb, x1 = xv[j + 1].rgb, x2 = xv[j + 2].rgb, x3 = xv[j + 3].rgb;\n"
    "    ROWA(a0, lr); ROWA(a1, lr + 1); ROWA(a2, lr + 2); ROWA(a3, lr + 3);\n"
    "  }\n"
    "  store_rows(a0, a1, a2, a3, row);\n"
    "}\n";

/* Float S (RGB32F) or F (R32F, the same scalar for all three channels). */
static const char rad__gl_src_fetch_rgb[] = "#define FETCH(J, R) texelFetch(u_tex, ivec2(J, R), 0).rgb\n";
static const char rad__gl_src_fetch_f[] = "#define FETCH(J, R) vec3(texelFetch(u_tex, ivec2(J, R), 0).r)\n";
static const char rad__gl_src_tile_float[] =
    "void main() {\n"
    "  int lr = int(gl_WorkGroupID.x) * 4, rows = min(4, u_tile.w - lr);\n"
    "  vec3 a0 = vec3(0.0), a1 = a0, a2 = a0, a3 = a0;\n"
    "  for (int j = int(gl_LocalInvocationID.x); j < u_tile.z; j += 64) {\n"
    "    vec3 x = xv[u_tile.y + j].rgb;\n"
    "    a0 += FETCH(j, lr) * x;\n"
    "    if (rows > 1) a1 += FETCH(j, lr + 1) * x;\n"
    "    if (rows > 2) a2 += FETCH(j, lr + 2) * x;\n"
    "    if (rows > 3) a3 += FETCH(j, lr + 3) * x;\n"
    "  }\n"
    "  store_rows(a0, a1, a2, a3, lr);\n"
    "}\n";

static const char rad__gl_src_finish_head[] =
    "#version 430 core\n"
    "layout(local_size_x = 64) in;\n"
    "layout(location = 0) uniform ivec4 u_dims;\n" /* n, tile columns, slice stride, flags */
    "layout(std430, binding = 1) readonly buffer Pb { vec4 part[]; };\n"
    "layout(std430, binding = 2) buffer Yb { vec4 yv[]; };\n"
    "vec3 gather(int a) {\n"
    "  vec3 s = vec3(0.0);\n"
    "  for (int t = 0; t < u_dims.y; ++t) s += part[t * u_dims.z + a].rgb;\n"
    "  return s;\n"
    "}\n";

/* BC1: y_i = scale_i * dense(inv_i) + sum of row i's outliers * x(permuted column). */
static const char rad__gl_src_finish_bc1[] =
    "layout(std430, binding = 0) readonly buffer Xb { vec4 xv[]; };\n"
    "layout(std430, binding = 3) readonly buffer Sb { vec4 scale[]; };\n"
    "layout(std430, binding = 4) readonly buffer Ib { uint inv[]; };\n"
    "layout(std430, binding = 5) readonly buffer Ob { uint obeg[]; };\n"
    "layout(std430, binding = 6) readonly buffer Eb { vec4 oent[]; };\n"
    "layout(std430, binding = 7) readonly buffer Cb { uint ocol[]; };\n"
    "void main() {\n"
    "  int i = int(gl_GlobalInvocationID.x);\n"
    "  if (i >= u_dims.x) return;\n"
    "  vec3 s = gather(int(inv[i])) * scale[i].rgb;\n"
    "  for (uint o = obeg[i]; o < obeg[i + 1]; ++o) s += oent[o].rgb * xv[ocol[o]].rgb;\n"
    "  yv[i] = vec4(s, 0.0);\n"
    "}\n";

static const char rad__gl_src_finish_rgb[] =
    "void main() {\n"
    "  int i = int(gl_GlobalInvocationID.x);\n"
    "  if (i < u_dims.x) yv[i] = vec4(gather(i), 0.0);\n"
    "}\n";

/* Naive bounce: t = F u; y (+)= t; next u = rho o t. flags bit 0: first bounce, bit 1: write u. */
static const char rad__gl_src_finish_f[] =
    "layout(std430, binding = 3) readonly buffer Rb { vec4 rho[]; };\n"
    "layout(std430, binding = 4) writeonly buffer Ub { vec4 uv[]; };\n"
    "void main() {\n"
    "  int i = int(gl_GlobalInvocationID.x);\n"
    "  if (i >= u_dims.x) return;\n"
    "  vec3 t = gather(i);\n"
    "  yv[i] = vec4((u_dims.w & 1) != 0 ? t : yv[i].rgb + t, 0.0);\n"
    "  if ((u_dims.w & 2) != 0) uv[i] = vec4(rho[i].rgb * t, 0.0);\n"
    "}\n";

static rad_result rad__gl_programs(rad__gl *g, uint32_t kind, int sparse)
{
    uint32_t k = kind - 1;
    if (sparse && !g->prog_sparse) {
        const char *src[3];
        src[0] = rad__gl_src_tile_head;
        src[1] = rad__gl_src_dec;
        src[2] = rad__gl_src_tile_sparse;
        g->prog_sparse = rad__gl_compute_program(g, src, 3);
        if (!g->prog_sparse) return RAD_ERROR_BACKEND;
    }
    if (!sparse && !g->prog_tile[k]) {
        const char *src[4];
        int count = 0;
        src[count++] = rad__gl_src_tile_head;
        src[count++] = rad__gl_src_tex2d;
        if (kind == RAD_MATRIX_BC1) {
            src[count++] = rad__gl_src_dec;
            src[count++] = rad__gl_src_tile_bc1;
        } else {
            src[count++] = kind == RAD_MATRIX_RGB_F32 ? rad__gl_src_fetch_rgb : rad__gl_src_fetch_f;
            src[count++] = rad__gl_src_tile_float;
        }
        g->prog_tile[k] = rad__gl_compute_program(g, src, count);
        if (!g->prog_tile[k]) return RAD_ERROR_BACKEND;
    }
    if (!g->prog_finish[k]) {
        const char *src[2];
        src[0] = rad__gl_src_finish_head;
        src[1] = kind == RAD_MATRIX_BC1 ? rad__gl_src_finish_bc1
                 : kind == RAD_MATRIX_RGB_F32 ? rad__gl_src_finish_rgb : rad__gl_src_finish_f;
        g->prog_finish[k] = rad__gl_compute_program(g, src, 2);
        if (!g->prog_finish[k]) return RAD_ERROR_BACKEND;
    }
    return RAD_OK;
}

/* ---------------------------------------------------------------- matrix state */
static void rad__gl_delete_buffer(rad__gl *g, GLuint *b)
{
    if (*b) g->gl.DeleteBuffers(1, b);
    *b = 0;
}

/* Frees the uploaded matrix (context current). */
static void rad__gl_free_matrix(rad__gl *g)
{
    uint32_t k;
    if (g->tiles) {
        for (k = 0; k < g->tiles_x * g->tiles_y; ++k)
            if (g->tiles[k].tex) g->gl.DeleteTextures(1, &g->tiles[k].tex);
        rad__free(&g->hooks, g->tiles);
    }
    g->tiles = NULL;
    g->tiles_x = g->tiles_y = 0;
    if (g->arrays) {
        for (k = 0; k < g->array_count; ++k)
            if (g->arrays[k].tex) g->gl.DeleteTextures(1, &g->arrays[k].tex);
        rad__free(&g->hooks, g->arrays);
    }
    g->arrays = NULL;
    g->array_count = 0;
    g->sparse = 0;
    g->sp_side = g->sp_rows = g->sp_tiles = 0;
    rad__gl_delete_buffer(g, &g->buf_tidx);
    rad__gl_delete_buffer(g, &g->buf_x);
    rad__gl_delete_buffer(g, &g->buf_u[0]);
    rad__gl_delete_buffer(g, &g->buf_u[1]);
    rad__gl_delete_buffer(g, &g->buf_part);
    rad__gl_delete_buffer(g, &g->buf_y);
    rad__gl_delete_buffer(g, &g->buf_scale);
    rad__gl_delete_buffer(g, &g->buf_inv);
    rad__gl_delete_buffer(g, &g->buf_obeg);
    rad__gl_delete_buffer(g, &g->buf_oent);
    rad__gl_delete_buffer(g, &g->buf_ocol);
    rad__free(&g->hooks, g->perm);
    rad__free(&g->hooks, g->rho);
    rad__free(&g->hooks, g->stage);
    g->perm = NULL;
    g->rho = NULL;
    g->stage = NULL;
    g->kind = g->n = g->n4 = g->bounces = g->stride = g->rows_x = 0;
    g->device_bytes = 0;
}

/* A storage buffer of size bytes (at least 16: empty bindings are not portable), with data
 * or zeros. The size is checked against GL_MAX_SHADER_STORAGE_BLOCK_SIZE. */
static rad_result rad__gl_buffer(rad__gl *g, GLuint *b, size_t size, const void *data, GLenum usage)
{
    unsigned char pad[16];
    if (size < 16) { /* the caller's data is only size bytes: pad a copy */
        memset(pad, 0, sizeof pad);
        if (data) memcpy(pad, data, size);
        data = data ? pad : NULL;
        size = 16;
    }
    if ((uint64_t)size > (uint64_t)g->max_ssbo || size > (size_t)0x7fffffff) {
        rad__log(&g->hooks, RAD_LOG_ERROR,
                 "gl: a %llu-byte storage buffer exceeds GL_MAX_SHADER_STORAGE_BLOCK_SIZE (%lld)",
                 (unsigned long long)size, (long long)g->max_ssbo);
        return RAD_ERROR_LIMIT;
    }
    g->gl.GenBuffers(1, b);
    g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, *b);
    g->gl.BufferData(GL_SHADER_STORAGE_BUFFER, (GLsizeiptr)size, data, usage);
    return RAD_OK;
}

/* Zero-filled buffer (BufferData(NULL) leaves the contents undefined) through a host scratch:
 * once per upload. */
static rad_result rad__gl_zero_buffer(rad__gl *g, GLuint *b, size_t size)
{
    void *z;
    rad_result r;
    if (size < 16) size = 16;
    z = rad__calloc(&g->hooks, size, 1);
    if (!z) return RAD_ERROR_OUT_OF_MEMORY;
    r = rad__gl_buffer(g, b, size, z, GL_DYNAMIC_COPY);
    rad__free(&g->hooks, z);
    return r;
}

/* Tile grid over an N x N matrix: tiles_x = tiles_y = ceil(N / T). */
static rad_result rad__gl_tiles(rad__gl *g, uint32_t N)
{
    uint32_t T = g->tile, t, tx, ty;
    size_t count;
    t = N / T + (N % T != 0);
    if (!rad__mul_size(t, t, &count)) return RAD_ERROR_LIMIT;
    g->tiles = (rad__gl_tile *)rad__calloc(&g->hooks, count, sizeof(rad__gl_tile));
    if (!g->tiles) return RAD_ERROR_OUT_OF_MEMORY;
    g->tiles_x = g->tiles_y = t;
    for (ty = 0; ty < t; ++ty)
        for (tx = 0; tx < t; ++tx) {
            rad__gl_tile *tl = &g->tiles[(size_t)ty * t + tx];
            tl->r0 = ty * T;
            tl->c0 = tx * T;
            tl->w = N - tl->c0 < T ? N - tl->c0 : T;
            tl->h = N - tl->r0 < T ? N - tl->r0 : T;
        }
    return RAD_OK;
}

static void rad__gl_new_texture(rad__gl *g, rad__gl_tile *tl, GLenum format)
{
    g->gl.GenTextures(1, &tl->tex);
    g->gl.BindTexture(GL_TEXTURE_2D, tl->tex);
    g->gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    g->gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    g->gl.TexStorage2D(GL_TEXTURE_2D, 1, format, (GLsizei)tl->w, (GLsizei)tl->h);
}

/* The buffers every kind needs: x (rows_x vec4), partial sums, y. */
static rad_result rad__gl_common_buffers(rad__gl *g, uint32_t n, uint32_t rows_x)
{
    rad_result r;
    size_t part;
    g->stride = (n + 3u) & ~3u;
    if (g->stride < rows_x) g->stride = rows_x;
    if (!rad__mul_size((size_t)g->tiles_x * 16u, g->stride, &part)) return RAD_ERROR_LIMIT;
    g->stage = (float *)rad__calloc(&g->hooks, rows_x, 4 * sizeof(float));
    if (!g->stage) return RAD_ERROR_OUT_OF_MEMORY;
    r = rad__gl_zero_buffer(g, &g->buf_x, (size_t)rows_x * 16u);
    if (!r) r = rad__gl_zero_buffer(g, &g->buf_part, part);
    if (!r) r = rad__gl_zero_buffer(g, &g->buf_y, (size_t)n * 16u);
    return r;
}

static rad_result rad__gl_check_groups(rad__gl *g, uint32_t n)
{
    uint32_t rows = g->tile < n ? g->tile : n;
    if ((rows + 3u) / 4u > (uint32_t)g->max_groups || (n + 63u) / 64u > (uint32_t)g->max_groups) {
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: %u rows exceed GL_MAX_COMPUTE_WORK_GROUP_COUNT (%d)", (unsigned)n,
                 (int)g->max_groups);
        return RAD_ERROR_LIMIT;
    }
    return RAD_OK;
}

/* ---------------------------------------------------------------- block-sparse BC1 */
/* The device's tile index and packing are backends/tiles.c's (shared with Vulkan). */
typedef rad__tile_src rad__gl_src;

static rad_result rad__gl_sparse_index(rad__gl *g, const rad_matrix *m, uint32_t **idx_out,
                                       rad__gl_src **src_out)
{
    return rad__tiles_device_index(&g->hooks, m, g->tile, idx_out, src_out, &g->sp_side, &g->sp_rows,
                                   &g->sp_tiles);
}

/* The arrays and their layers. With s = tile_size (the usual case) device tile d is the view's
 * tile d and an array's layers are contiguous in the view: one copy per array; sub-tiles are
 * gathered through a host scratch of a few MiB. */
static rad_result rad__gl_upload_arrays(rad__gl *g, const rad_matrix *m, const rad__gl_src *src)
{
    uint32_t s = g->sp_side, qs = s / 4, qt = m->tile_size / 4, a, l, l0, by;
    size_t layer = (size_t)qs * qs * 8, tile = (size_t)qt * qt * 8, batch = 1;
    const uint8_t *blocks = (const uint8_t *)m->blocks;
    uint8_t *stage = NULL;
    if (s != m->tile_size) {
        batch = ((size_t)4 << 20) / layer;
        if (batch < 1) batch = 1;
        stage = (uint8_t *)rad__calloc(&g->hooks, batch, layer);
        if (!stage) return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (a = 0; a < g->array_count; ++a) {
        rad__gl_array *ar = &g->arrays[a];
        g->gl.GenTextures(1, &ar->tex);
        g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, ar->tex);
        g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        g->gl.TexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_COMPRESSED_RGB_S3TC_DXT1_EXT, (GLsizei)s, (GLsizei)s,
                           (GLsizei)ar->count);
        if (!stage) {
            g->gl.CompressedTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, 0, (GLsizei)s, (GLsizei)s, (GLsizei)ar->count,
                                          GL_COMPRESSED_RGB_S3TC_DXT1_EXT, (GLsizei)(ar->count * layer),
                                          blocks + (size_t)ar->k0 * tile);
            continue;
        }
        for (l0 = 0; l0 < ar->count; l0 += (uint32_t)batch) {
            uint32_t nl = ar->count - l0 < batch ? ar->count - l0 : (uint32_t)batch;
            for (l = 0; l < nl; ++l) {
                const rad__gl_src *sr = &src[ar->k0 + l0 + l];
                for (by = 0; by < qs; ++by)
                    memcpy(stage + l * layer + (size_t)by * qs * 8,
                           blocks + sr->k * tile + (((size_t)sr->sy * qs + by) * qt + (size_t)sr->sx * qs) * 8,
                           (size_t)qs * 8);
            }
            g->gl.CompressedTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, (GLint)l0, (GLsizei)s, (GLsizei)s, (GLsizei)nl,
                                          GL_COMPRESSED_RGB_S3TC_DXT1_EXT, (GLsizei)(nl * layer), stage);
        }
    }
    g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, 0);
    rad__free(&g->hooks, stage);
    return RAD_OK;
}

/* Index, arrays and slices of a validated sparse view; the textures come later. */
static rad_result rad__gl_sparse_layout(rad__gl *g, const rad_matrix *m, uint32_t **idx, rad__gl_src **src)
{
    uint32_t s, L, n, a, *end;
    rad__tile_range *runs;
    size_t layer;
    rad_result r = rad__gl_sparse_index(g, m, idx, src);
    if (r) return r;
    s = g->sp_side;
    if ((uint64_t)g->sp_rows * s / 4 > (uint64_t)g->max_groups) {
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: %u rows exceed GL_MAX_COMPUTE_WORK_GROUP_COUNT (%d)",
                 (unsigned)(g->sp_rows * s), (int)g->max_groups);
        return RAD_ERROR_LIMIT;
    }
    /* layers per array: the driver's limit, 1 GiB per texture, and under a forced max_tile no
     * more texels than one dense tile holds (so tests reach several arrays and slices) */
    layer = (size_t)s * s / 2;
    L = (uint32_t)g->max_layers;
    if ((size_t)L > ((size_t)1 << 30) / layer) L = (uint32_t)(((size_t)1 << 30) / layer);
    if (g->tile_forced && L > (g->tile / s) * (g->tile / s)) L = (g->tile / s) * (g->tile / s);
    if (L < 1) L = 1;
    n = rad__tiles_pack(*idx, g->sp_rows, L, s, NULL, NULL, NULL);
    g->arrays = (rad__gl_array *)rad__calloc(&g->hooks, n ? n : 1, sizeof *g->arrays);
    end = (uint32_t *)rad__calloc(&g->hooks, n ? n : 1, sizeof *end);
    runs = (rad__tile_range *)rad__calloc(&g->hooks, n ? n : 1, sizeof *runs);
    if (!g->arrays || !end || !runs) {
        rad__free(&g->hooks, end);
        rad__free(&g->hooks, runs);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    g->array_count = n;
    rad__tiles_pack(*idx, g->sp_rows, L, s, runs, end, &g->tiles_x);
    for (a = 0; a < n; ++a) {
        g->arrays[a].k0 = runs[a].k0;
        g->arrays[a].count = runs[a].count;
        g->arrays[a].row0 = runs[a].row0;
        g->arrays[a].rows = runs[a].rows;
        g->arrays[a].slice = runs[a].slice;
    }
    rad__free(&g->hooks, end);
    rad__free(&g->hooks, runs);
    g->tiles_y = 1;
    g->sparse = 1;
    return RAD_OK;
}

static rad_result rad__gl_upload_bc1(rad__gl *g, const rad_matrix *m, rad__prepared *p)
{
    size_t nb = m->n4 / 4, k, o, nn = nb * nb * 8; /* rad__matrix_prepare checked the view */
    uint32_t *tidx = NULL, n = m->n;
    rad__gl_src *tsrc = NULL;
    float *scale = NULL, *oent = NULL;
    double kb = 0.0, kc = 0.0, kr = 0.0, s = m->shift, z = m->zero_level;
    rad_result r = RAD_OK;
    int c, sparse = (p->flags & RAD__VIEW_SPARSE) != 0;
    if (!g->has_s3tc) {
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: the driver lacks GL_EXT_texture_compression_s3tc (needed for BC1)");
        return RAD_ERROR_UNAVAILABLE;
    }
    r = rad__gl_check_groups(g, m->n4);
    if (r) return r;
    scale = (float *)rad__calloc(&g->hooks, n, 4 * sizeof(float));
    oent = (float *)rad__calloc(&g->hooks, m->outlier_count ? m->outlier_count : 1, 4 * sizeof(float));
    if (!scale || !oent) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    g->perm = p->perm; /* the host-side permute of upload_vector */
    p->perm = NULL;
    /* the prepared outliers (by original row, columns permuted), padded to vec4 */
    for (o = 0; o < m->outlier_count; ++o) memcpy(oent + 4 * o, p->orgb + 3 * o, 3 * sizeof(float));
    /* log decode constants: exp2(d kb + kc) = 2^((d - 255) slope); the per-channel ref (0 for a
     * channel whose table is all zero) goes into the row scale */
    if (m->zero_level < 255u) {
        kb = p->slope;
        kc = -z * kb - s / log(2.0);
        kr = p->ramp;
    }
    g->dec[0] = (float)kb;
    g->dec[1] = (float)kc;
    g->dec[2] = (float)kr;
    g->dec[3] = (float)z;
    for (k = 0; k < n; ++k)
        for (c = 0; c < 3; ++c)
            scale[4 * k + (size_t)c] = (m->row_scale ? m->row_scale[3 * k + (size_t)c] : 1.0f) * p->ref[c];
    /* device objects */
    r = rad__gl_programs(g, RAD_MATRIX_BC1, sparse);
    if (sparse) {
        if (!r) r = rad__gl_sparse_layout(g, m, &tidx, &tsrc);
        g->rows_x = g->sp_rows * g->sp_side; /* the columns of the padded edge tiles read x */
        if (!r) r = rad__gl_common_buffers(g, n, g->rows_x);
        if (!r) r = rad__gl_buffer(g, &g->buf_tidx, ((size_t)g->sp_rows + 1 + g->sp_tiles) * 4u, tidx, GL_STATIC_DRAW);
    } else {
        g->rows_x = m->n4;
        if (!r) r = rad__gl_tiles(g, m->n4);
        if (!r) r = rad__gl_common_buffers(g, n, m->n4);
    }
    if (!r) r = rad__gl_buffer(g, &g->buf_scale, (size_t)n * 16u, scale, GL_STATIC_DRAW);
    if (!r) r = rad__gl_buffer(g, &g->buf_inv, (size_t)n * 4u, p->inv, GL_STATIC_DRAW);
    if (!r) r = rad__gl_buffer(g, &g->buf_obeg, ((size_t)n + 1) * 4u, p->orow, GL_STATIC_DRAW);
    if (!r) r = rad__gl_buffer(g, &g->buf_oent, m->outlier_count * 16u, oent, GL_STATIC_DRAW);
    if (!r) r = rad__gl_buffer(g, &g->buf_ocol, m->outlier_count * 4u, p->ocol, GL_STATIC_DRAW);
    if (r) goto done;
    g->device_bytes = (uint64_t)n * (16u + 4u + 4u) + 4u + (uint64_t)m->outlier_count * 20u;
    if (sparse) {
        /* stored layers and the index: tile_count, not T^2 */
        g->device_bytes += (uint64_t)g->sp_tiles * g->sp_side * g->sp_side / 2 +
                           ((uint64_t)g->sp_rows + 1 + g->sp_tiles) * 4u;
        r = rad__gl_upload_arrays(g, m, tsrc);
        if (!r) r = rad__gl_check(g, "sparse BC1 upload");
        if (r) goto done;
    } else {
        g->device_bytes += (uint64_t)nn;
    }
    for (k = 0; !sparse && k < (size_t)g->tiles_x * g->tiles_y; ++k) {
        rad__gl_tile *tl = &g->tiles[k];
        const uint8_t *src = (const uint8_t *)m->blocks;
        size_t bw = tl->w / 4, by;
        rad__gl_new_texture(g, tl, GL_COMPRESSED_RGB_S3TC_DXT1_EXT);
        if (tl->w == m->n4) {
            /* full-width tile: its block rows are contiguous in the view */
            g->gl.CompressedTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, (GLsizei)tl->w, (GLsizei)tl->h,
                                          GL_COMPRESSED_RGB_S3TC_DXT1_EXT, (GLsizei)(bw * (tl->h / 4) * 8),
                                          src + 8 * ((size_t)tl->r0 / 4) * nb);
        } else {
            for (by = 0; by < tl->h / 4; ++by)
                g->gl.CompressedTexSubImage2D(GL_TEXTURE_2D, 0, 0, (GLint)(4 * by), (GLsizei)tl->w, 4,
                                              GL_COMPRESSED_RGB_S3TC_DXT1_EXT, (GLsizei)(bw * 8),
                                              src + 8 * (((size_t)tl->r0 / 4 + by) * nb + tl->c0 / 4));
        }
    }
    g->gl.BindTexture(GL_TEXTURE_2D, 0);
    r = rad__gl_check(g, "BC1 upload");
    if (r) goto done;
    g->kind = RAD_MATRIX_BC1;
    g->n = n;
    g->n4 = m->n4;
done:
    rad__free(&g->hooks, scale);
    rad__free(&g->hooks, oent);
    rad__free(&g->hooks, tidx);
    rad__free(&g->hooks, tsrc);
    if (r) rad__gl_free_matrix(g);
    return r;
}

/* Float S (three planes -> RGB32F tiles) or F (one plane -> R32F tiles). */
static rad_result rad__gl_upload_float(rad__gl *g, const rad_matrix *m)
{
    uint32_t n = m->n;
    int rgb = m->kind == RAD_MATRIX_RGB_F32;
    size_t nn = (size_t)n * n, k, strip_rows = 1, wmax; /* rad__matrix_prepare checked the view */
    float *strip = NULL;
    rad_result r = rad__gl_check_groups(g, n);
    if (r) return r;
    g->rows_x = n;
    r = rad__gl_programs(g, m->kind, 0);
    if (!r) r = rad__gl_tiles(g, n);
    if (!r) r = rad__gl_common_buffers(g, n, n);
    if (r) goto done;
    if (!rgb) {
        float *rho4;
        g->rho = (float *)rad__calloc(&g->hooks, n, 3 * sizeof(float));
        rho4 = (float *)rad__calloc(&g->hooks, n, 4 * sizeof(float));
        if (!g->rho || !rho4) {
            rad__free(&g->hooks, rho4);
            r = RAD_ERROR_OUT_OF_MEMORY;
            goto done;
        }
        memcpy(g->rho, m->rho, (size_t)n * 3 * sizeof(float));
        for (k = 0; k < n; ++k) memcpy(rho4 + 4 * k, m->rho + 3 * k, 3 * sizeof(float));
        r = rad__gl_buffer(g, &g->buf_scale, (size_t)n * 16u, rho4, GL_STATIC_DRAW);
        rad__free(&g->hooks, rho4);
        if (!r) r = rad__gl_zero_buffer(g, &g->buf_u[0], (size_t)n * 16u);
        if (!r) r = rad__gl_zero_buffer(g, &g->buf_u[1], (size_t)n * 16u);
        if (r) goto done;
        g->bounces = m->bounces;
    } else {
        /* interleaving three planes needs a staging strip: about 4 MiB at a time */
        wmax = g->tile < n ? g->tile : n;
        strip_rows = ((size_t)4 << 20) / (wmax * 12u);
        if (strip_rows < 1) strip_rows = 1;
        if (strip_rows > wmax) strip_rows = wmax;
        strip = (float *)rad__calloc(&g->hooks, strip_rows * wmax, 3 * sizeof(float));
        if (!strip) {
            r = RAD_ERROR_OUT_OF_MEMORY;
            goto done;
        }
    }
    g->device_bytes = (uint64_t)nn * (rgb ? 12u : 4u) + (rgb ? 0u : (uint64_t)n * 16u);
    g->gl.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
    for (k = 0; k < (size_t)g->tiles_x * g->tiles_y; ++k) {
        rad__gl_tile *tl = &g->tiles[k];
        rad__gl_new_texture(g, tl, rgb ? GL_RGB32F : GL_R32F);
        if (!rgb) {
            g->gl.PixelStorei(GL_UNPACK_ROW_LENGTH, (GLint)n);
            g->gl.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, (GLsizei)tl->w, (GLsizei)tl->h, GL_RED, GL_FLOAT,
                                m->f + (size_t)tl->r0 * n + tl->c0);
            g->gl.PixelStorei(GL_UNPACK_ROW_LENGTH, 0);
        } else {
            size_t y0, y, x;
            for (y0 = 0; y0 < tl->h; y0 += strip_rows) {
                size_t rows = tl->h - y0 < strip_rows ? tl->h - y0 : strip_rows;
                for (y = 0; y < rows; ++y) {
                    size_t src = (tl->r0 + y0 + y) * (size_t)n + tl->c0;
                    float *dst = strip + 3 * y * tl->w;
                    for (x = 0; x < tl->w; ++x) {
                        dst[3 * x] = m->rgb[0][src + x];
                        dst[3 * x + 1] = m->rgb[1][src + x];
                        dst[3 * x + 2] = m->rgb[2][src + x];
                    }
                }
                g->gl.TexSubImage2D(GL_TEXTURE_2D, 0, 0, (GLint)y0, (GLsizei)tl->w, (GLsizei)rows, GL_RGB, GL_FLOAT,
                                    strip);
            }
        }
    }
    g->gl.BindTexture(GL_TEXTURE_2D, 0);
    r = rad__gl_check(g, "float matrix upload");
    if (r) goto done;
    g->kind = m->kind;
    g->n = n;
done:
    rad__free(&g->hooks, strip);
    if (r) rad__gl_free_matrix(g);
    return r;
}

/* ---------------------------------------------------------------- vtable */
static void rad__gl_destroy(void *impl)
{
    rad__gl *g = (rad__gl *)impl;
    rad__gl_saved saved;
    rad_hooks hooks;
    int k;
    if (!g) return;
    hooks = g->hooks;
    if (rad__gl_enter(g, &saved) == RAD_OK) {
        rad__gl_free_matrix(g);
        if (g->frame_destroy) g->frame_destroy(g, 1);
        for (k = 0; k < 3; ++k) {
            if (g->prog_tile[k]) g->gl.DeleteProgram(g->prog_tile[k]);
            if (g->prog_finish[k]) g->gl.DeleteProgram(g->prog_finish[k]);
        }
        if (g->prog_sparse) g->gl.DeleteProgram(g->prog_sparse);
        rad__gl_leave(g, &saved);
    } else {
        /* objects die with the context; host memory is ours to free */
        rad__free(&hooks, g->tiles);
        rad__free(&hooks, g->arrays);
        rad__free(&hooks, g->perm);
        rad__free(&hooks, g->rho);
        rad__free(&hooks, g->stage);
        if (g->frame_destroy) g->frame_destroy(g, 0);
    }
    rad__gl_context_destroy(g);
    rad__free(&hooks, g);
}

static rad_result rad__gl_create(const rad_device_desc *desc, void **impl)
{
    rad__gl *g = (rad__gl *)rad__calloc(&desc->hooks, 1, sizeof *g);
    rad_result r;
    uint32_t T;
    if (!g) return RAD_ERROR_OUT_OF_MEMORY;
    g->hooks = desc->hooks;
    g->flags = desc->flags;
    r = rad__gl_context_create(g);
    if (r) {
        rad__free(&desc->hooks, g);
        return r;
    }
    T = (uint32_t)g->max_texture;
    if (desc->max_tile && desc->max_tile < T) T = desc->max_tile;
    T &= ~3u;
    g->tile = T < 4 ? 4 : T;
    g->tile_forced = desc->max_tile != 0;
    *impl = g;
    return RAD_OK;
}

static rad_result rad__gl_upload_matrix(void *impl, const rad_matrix *m, rad__prepared *p)
{
    rad__gl *g = (rad__gl *)impl;
    rad__gl_saved saved;
    rad_result r = rad__gl_enter(g, &saved);
    if (r) return r;
    rad__gl_free_matrix(g);
    if (m->kind == RAD_MATRIX_BC1) r = rad__gl_upload_bc1(g, m, p);
    else r = rad__gl_upload_float(g, m);
    rad__gl_leave(g, &saved);
    return r;
}

static rad_result rad__gl_upload_vector(void *impl, const float *x)
{
    rad__gl *g = (rad__gl *)impl;
    rad__gl_saved saved;
    uint32_t j, rows = g->rows_x;
    rad_result r;
    if (!g->kind) return RAD_ERROR_NO_MATRIX;
    /* host-side permutation / rho product: O(n), no allocation (stage is sized at upload) */
    for (j = 0; j < g->n; ++j) {
        const float *v = x + 3 * (size_t)(g->kind == RAD_MATRIX_BC1 ? g->perm[j] : j);
        float *d = g->stage + 4 * (size_t)j;
        if (g->kind == RAD_MATRIX_FORM_FACTORS_F32) {
            const float *p = g->rho + 3 * (size_t)j;
            d[0] = p[0] * v[0];
            d[1] = p[1] * v[1];
            d[2] = p[2] * v[2];
        } else {
            d[0] = v[0];
            d[1] = v[1];
            d[2] = v[2];
        }
        d[3] = 0.0f;
    }
    for (; j < rows; ++j) memset(g->stage + 4 * (size_t)j, 0, 4 * sizeof(float));
    r = rad__gl_enter(g, &saved);
    if (r) return r;
    g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, g->buf_x);
    g->gl.BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)rows * 16, g->stage);
    rad__gl_leave(g, &saved);
    return RAD_OK;
}

/* One product over all tiles: input x in binding 0, partial sums in binding 1. */
static void rad__gl_tile_pass(rad__gl *g, GLuint input)
{
    uint32_t k;
    g->gl.UseProgram(g->sparse ? g->prog_sparse : g->prog_tile[g->kind - 1]);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, input);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, g->buf_part);
    g->gl.ActiveTexture(GL_TEXTURE0);
    if (g->kind == RAD_MATRIX_BC1) g->gl.Uniform4f(2, g->dec[0], g->dec[1], g->dec[2], g->dec[3]);
    if (g->sparse) {
        /* binding 2 is y in the finish pass, which rebinds it */
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, g->buf_tidx);
        for (k = 0; k < g->array_count; ++k) {
            const rad__gl_array *a = &g->arrays[k];
            g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, a->tex);
            g->gl.Uniform4i(0, 0, (GLint)a->k0, (GLint)(a->k0 + a->count), (GLint)g->rows_x);
            g->gl.Uniform4i(1, (GLint)(a->slice * g->stride), (GLint)g->sp_side, (GLint)a->row0,
                            (GLint)(g->sp_rows + 1));
            g->gl.DispatchCompute(a->rows, 1, 1);
        }
        g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, 0);
    }
    for (k = 0; !g->sparse && k < g->tiles_x * g->tiles_y; ++k) {
        const rad__gl_tile *tl = &g->tiles[k];
        g->gl.BindTexture(GL_TEXTURE_2D, tl->tex);
        g->gl.Uniform4i(0, (GLint)tl->r0, (GLint)tl->c0, (GLint)tl->w, (GLint)tl->h);
        g->gl.Uniform4i(1, (GLint)((k % g->tiles_x) * g->stride), 0, 0, 0);
        g->gl.DispatchCompute((tl->h + 3u) / 4u, 1, 1);
    }
    /* the finish pass reads what the tiles wrote */
    g->gl.MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

static void rad__gl_finish_pass(rad__gl *g, int flags)
{
    g->gl.UseProgram(g->prog_finish[g->kind - 1]);
    g->gl.Uniform4i(0, (GLint)g->n, (GLint)g->tiles_x, (GLint)g->stride, flags);
    g->gl.DispatchCompute((g->n + 63u) / 64u, 1, 1);
    g->gl.MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

static rad_result rad__gl_multiply(void *impl)
{
    rad__gl *g = (rad__gl *)impl;
    rad__gl_saved saved;
    rad_result r;
    if (!g->kind) return RAD_ERROR_NO_MATRIX;
    r = rad__gl_enter(g, &saved);
    if (r) return r;
    /* the previous multiply's reads of the scratch buffers come before this one's writes */
    g->gl.MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    if (g->kind == RAD_MATRIX_FORM_FACTORS_F32) {
        uint32_t b;
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, g->buf_y);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, g->buf_scale);
        for (b = 0; b < g->bounces; ++b) {
            /* u ping-pongs so a pass never overwrites the vector it reads */
            rad__gl_tile_pass(g, b == 0 ? g->buf_x : g->buf_u[(b + 1) & 1]);
            g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, g->buf_u[b & 1]);
            rad__gl_finish_pass(g, (b == 0 ? 1 : 0) | (b + 1 < g->bounces ? 2 : 0));
        }
    } else {
        rad__gl_tile_pass(g, g->buf_x);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, g->buf_x);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, g->buf_y);
        if (g->kind == RAD_MATRIX_BC1) {
            g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, g->buf_scale);
            g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, g->buf_inv);
            g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, g->buf_obeg);
            g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 6, g->buf_oent);
            g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 7, g->buf_ocol);
        }
        rad__gl_finish_pass(g, 0);
    }
    g->gl.MemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    g->gl.Flush(); /* start the work now; read_back waits for it */
    rad__gl_leave(g, &saved);
    return RAD_OK;
}

static rad_result rad__gl_read_back(void *impl, float *y)
{
    rad__gl *g = (rad__gl *)impl;
    rad__gl_saved saved;
    rad_result r;
    uint32_t i;
    if (!g->kind) return RAD_ERROR_NO_MATRIX;
    r = rad__gl_enter(g, &saved);
    if (r) return r;
    g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, g->buf_y);
    g->gl.GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)g->n * 16, g->stage);
    /* the wait has happened: checking errors here costs nothing extra */
    r = rad__gl_check(g, "multiply / read-back");
    rad__gl_leave(g, &saved);
    if (r) return r;
    for (i = 0; i < g->n; ++i) {
        y[3 * (size_t)i] = g->stage[4 * (size_t)i];
        y[3 * (size_t)i + 1] = g->stage[4 * (size_t)i + 1];
        y[3 * (size_t)i + 2] = g->stage[4 * (size_t)i + 2];
    }
    return RAD_OK;
}

static void rad__gl_get_info(void *impl, rad_device_info *info)
{
    const rad__gl *g = (const rad__gl *)impl;
    memcpy(info->name, g->name, sizeof info->name);
    info->name[sizeof info->name - 1] = 0;
    info->max_tile = g->tile;
    info->tiles = !g->kind ? 0 : g->sparse ? g->sp_tiles : g->tiles_x * g->tiles_y;
    info->device_bytes = g->kind ? g->device_bytes : 0;
    info->software = strstr(g->name, "llvmpipe") || strstr(g->name, "softpipe") || strstr(g->name, "swrast") ||
                     strstr(g->name, "SwiftShader");
}

const rad__backend rad__backend_gl = {
    RAD_BACKEND_GL, "gl", RAD__CAP_ALL_VIEWS, rad__gl_create, rad__gl_destroy, rad__gl_upload_matrix,
    rad__gl_upload_vector, rad__gl_multiply, rad__gl_read_back, rad__gl_get_info
};
