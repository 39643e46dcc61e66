/* gl_ctx.h - private to backends/gl: the GL device object, its headless context (EGL device
 * platform or OSMesa, loaded at run time with dlopen so that either library may be missing)
 * and the per-device table of GL entry points (no globals: several devices may coexist). */
#ifndef RAD_GL_CTX_H
#define RAD_GL_CTX_H

#include "internal.h"

#include <GL/glcorearb.h>

#ifndef GL_COMPRESSED_RGB_S3TC_DXT1_EXT
#define GL_COMPRESSED_RGB_S3TC_DXT1_EXT 0x83F0
#endif

/* Every GL function the backend calls: X(type, name without the gl prefix). */
#define RAD__GL_FUNCS(X)                                                                     \
    X(PFNGLGETSTRINGPROC, GetString)                                                         \
    X(PFNGLGETSTRINGIPROC, GetStringi)                                                       \
    X(PFNGLGETINTEGERVPROC, GetIntegerv)                                                     \
    X(PFNGLGETINTEGER64VPROC, GetInteger64v)                                                 \
    X(PFNGLGETINTEGERI_VPROC, GetIntegeri_v)                                                 \
    X(PFNGLGETERRORPROC, GetError)                                                           \
    X(PFNGLENABLEPROC, Enable)                                                               \
    X(PFNGLDISABLEPROC, Disable)                                                             \
    X(PFNGLFLUSHPROC, Flush)                                                                 \
    X(PFNGLFINISHPROC, Finish)                                                               \
    X(PFNGLCREATESHADERPROC, CreateShader)                                                   \
    X(PFNGLSHADERSOURCEPROC, ShaderSource)                                                   \
    X(PFNGLCOMPILESHADERPROC, CompileShader)                                                 \
    X(PFNGLGETSHADERIVPROC, GetShaderiv)                                                     \
    X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                                           \
    X(PFNGLDELETESHADERPROC, DeleteShader)                                                   \
    X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                                 \
    X(PFNGLATTACHSHADERPROC, AttachShader)                                                   \
    X(PFNGLLINKPROGRAMPROC, LinkProgram)                                                     \
    X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                                   \
    X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                                         \
    X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                                 \
    X(PFNGLUSEPROGRAMPROC, UseProgram)                                                       \
    X(PFNGLGENBUFFERSPROC, GenBuffers)                                                       \
    X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                                 \
    X(PFNGLBINDBUFFERPROC, BindBuffer)                                                       \
    X(PFNGLBUFFERDATAPROC, BufferData)                                                       \
    X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                                                 \
    X(PFNGLGETBUFFERSUBDATAPROC, GetBufferSubData)                                           \
    X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                                               \
    X(PFNGLGENTEXTURESPROC, GenTextures)                                                     \
    X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                               \
    X(PFNGLBINDTEXTUREPROC, BindTexture)                                                     \
    X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                                 \
    X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                                 \
    X(PFNGLTEXPARAMETERFVPROC, TexParameterfv)                                               \
    X(PFNGLTEXSTORAGE2DPROC, TexStorage2D)                                                   \
    X(PFNGLTEXSTORAGE3DPROC, TexStorage3D)                                                   \
    X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                                                 \
    X(PFNGLCOMPRESSEDTEXSUBIMAGE2DPROC, CompressedTexSubImage2D)                             \
    X(PFNGLCOMPRESSEDTEXSUBIMAGE3DPROC, CompressedTexSubImage3D)                             \
    X(PFNGLPIXELSTOREIPROC, PixelStorei)                                                     \
    X(PFNGLUNIFORM1IPROC, Uniform1i)                                                         \
    X(PFNGLUNIFORM1FPROC, Uniform1f)                                                         \
    X(PFNGLUNIFORM4IPROC, Uniform4i)                                                         \
    X(PFNGLUNIFORM4FPROC, Uniform4f)                                                         \
    X(PFNGLUNIFORM4FVPROC, Uniform4fv)                                                       \
    X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                                           \
    X(PFNGLDISPATCHCOMPUTEPROC, DispatchCompute)                                             \
    X(PFNGLMEMORYBARRIERPROC, MemoryBarrier)                                                 \
    X(PFNGLDEBUGMESSAGECALLBACKPROC, DebugMessageCallback)                                   \
    X(PFNGLDEBUGMESSAGECONTROLPROC, DebugMessageControl)                                     \
    X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                                             \
    X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                                       \
    X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                                             \
    X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                                   \
    X(PFNGLFRAMEBUFFERTEXTURELAYERPROC, FramebufferTextureLayer)                             \
    X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                               \
    X(PFNGLDRAWBUFFERSPROC, DrawBuffers)                                                     \
    X(PFNGLREADBUFFERPROC, ReadBuffer)                                                       \
    X(PFNGLREADPIXELSPROC, ReadPixels)                                                       \
    X(PFNGLVIEWPORTPROC, Viewport)                                                           \
    X(PFNGLCLEARCOLORPROC, ClearColor)                                                       \
    X(PFNGLCLEARDEPTHPROC, ClearDepth)                                                       \
    X(PFNGLCLEARPROC, Clear)                                                                 \
    X(PFNGLDEPTHFUNCPROC, DepthFunc)                                                         \
    X(PFNGLPOLYGONOFFSETPROC, PolygonOffset)                                                 \
    X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                                             \
    X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                                       \
    X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                                             \
    X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                                     \
    X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)                             \
    X(PFNGLDRAWARRAYSPROC, DrawArrays)

typedef struct rad__gl_fn {
#define RAD__GL_FIELD(type, name) type name;
    RAD__GL_FUNCS(RAD__GL_FIELD)
#undef RAD__GL_FIELD
} rad__gl_fn;

enum { RAD__GL_API_NONE = 0, RAD__GL_API_EGL = 1, RAD__GL_API_OSMESA = 2 };

typedef void (*rad__gl_proc)(void);

/* The windowing side: library handles, entry points and the context. Opaque pointers are
 * EGLDisplay/EGLContext/OSMesaContext; declared here as void* so that only gl_ctx.c needs
 * the EGL headers. */
typedef struct rad__gl_sys {
    int api;
    void *lib;       /* libEGL or libOSMesa (dlopen) */
    void *gl_lib;    /* libOpenGL/libGL, only when eglGetProcAddress misses core functions */
    void *display;   /* EGLDisplay */
    void *context;   /* EGLContext or OSMesaContext */
    unsigned char pixel[16]; /* OSMesa's colour buffer: nothing is drawn into it */
    rad__gl_proc fn[24];     /* EGL or OSMesa entry points (gl_ctx.c indexes them) */
} rad__gl_sys;

/* What was current on this thread before a call, so it can be put back afterwards. */
typedef struct rad__gl_saved {
    int mine;             /* our context was already current: leave it */
    unsigned int api;     /* EGL: the bound client API */
    void *display, *draw, *read, *context;
    void *buffer;         /* OSMesa: the previous context's colour buffer */
    int width, height, type;
} rad__gl_saved;

typedef struct rad__gl_tile {
    GLuint tex;
    uint32_t r0, c0, w, h; /* rows r0.., columns c0.. of the (padded) matrix, w x h texels */
} rad__gl_tile;

/* Block-sparse BC1: one GL_TEXTURE_2D_ARRAY of stored tiles [k0, k0 + count), one layer each,
 * dispatched over block rows row0 .. row0 + rows - 1, writing partial-sum slice 'slice'. */
typedef struct rad__gl_array {
    GLuint tex;
    uint32_t k0, count, row0, rows, slice;
} rad__gl_array;

typedef struct rad__gl rad__gl;
struct rad__gl {
    rad_hooks hooks;
    uint32_t flags;
    rad__gl_sys sys;
    rad__gl_fn gl;
    char name[128];
    int gl_major, gl_minor;
    int has_s3tc;
    GLint max_texture;
    GLint64 max_ssbo;
    GLint max_groups;   /* GL_MAX_COMPUTE_WORK_GROUP_COUNT[0] */
    GLint max_layers;   /* GL_MAX_ARRAY_TEXTURE_LAYERS */
    uint32_t tile;      /* T: the tile side in texels */
    int tile_forced;    /* desc->max_tile set: it also bounds the texels of one sparse array */
    unsigned long debug_errors; /* debug-output messages of error severity/type seen */
    /* the uploaded matrix (gl.c) */
    uint32_t kind, n, n4, bounces;
    rad__gl_tile *tiles;
    uint32_t tiles_x, tiles_y;
    uint32_t stride;        /* rows per tile column in the partial-sum buffer */
    uint32_t rows_x;        /* rows of x on the device (the padded side) */
    GLuint prog_tile[3], prog_finish[3]; /* by matrix kind - 1, compiled on first use */
    GLuint prog_sparse;     /* block-sparse BC1 tile kernel */
    GLuint buf_x, buf_u[2], buf_part, buf_y, buf_scale, buf_inv, buf_obeg, buf_oent, buf_ocol;
    /* block-sparse BC1 (sparse = 1): the stored tiles in arrays, their index in buf_tidx;
     * tiles_x is then the number of partial-sum slices */
    int sparse;
    rad__gl_array *arrays;
    uint32_t array_count;
    uint32_t sp_side, sp_rows, sp_tiles; /* layer side s, tile rows, stored device tiles */
    GLuint buf_tidx;
    float dec[4];           /* BC1 decode constants: kB, kC, kR, zero level */
    uint32_t *perm;         /* BC1: host copy for permuting x */
    float *rho;             /* form factors: 3n, host copy (rho o x is formed on upload) */
    float *stage;           /* 4 floats per row: vector upload and read-back staging */
    uint64_t device_bytes;
    /* gl_frame.c's state, created on first use and freed with the device (with_context = 0:
     * the context could not be made current, free host memory only) */
    void *frame;
    void (*frame_destroy)(rad__gl *gl, int with_context);
};

/* Creates the context (EGL hardware device, then OSMesa, then an EGL software device),
 * loads the GL table and checks GL 4.3. RAD_ERROR_UNAVAILABLE with a logged reason. */
rad_result rad__gl_context_create(rad__gl *g);
void rad__gl_context_destroy(rad__gl *g);
/* Makes the device's context current on this thread (saving what was current). */
rad_result rad__gl_enter(rad__gl *g, rad__gl_saved *saved);
/* Puts back what was current before rad__gl_enter (or nothing). */
void rad__gl_leave(rad__gl *g, const rad__gl_saved *saved);

/* Compiles a compute program from source pieces (each under C99's 4095-character literal
 * limit). Returns 0 and logs the info log on failure. */
GLuint rad__gl_compute_program(rad__gl *g, const char *const *pieces, int count);
/* Compiles and links a vertex + fragment program (fragment may be NULL for depth-only). */
GLuint rad__gl_render_program(rad__gl *g, const char *const *vs, int vs_count,
                              const char *const *fs, int fs_count);
/* Drains glGetError: RAD_OK, RAD_ERROR_OUT_OF_MEMORY for GL_OUT_OF_MEMORY, otherwise
 * RAD_ERROR_BACKEND (logged with what). */
rad_result rad__gl_check(rad__gl *g, const char *what);

#endif
