/* gl_ctx.c - headless GL contexts for the GL backend.
 *
 * Order: an EGL hardware device (EGL_EXT_device_enumeration + EGL_EXT_platform_device,
 * surfaceless, desktop GL core), then OSMesa (Mesa's software renderer), then an EGL
 * software device. Both libraries are opened with dlopen so a machine that lacks one still
 * works with the other, and no GL library is a link-time dependency. All GL entry points go
 * through a per-device table. RAD_GL_CONTEXT=egl|osmesa (environment) narrows the order to one
 * path (rad__gl_context_create).
 *
 * Build switches (backend.mk): RAD__GL_NO_EGL / RAD__GL_NO_OSMESA compile a path out (tests
 * use them to force the other path; a system without EGL headers gets RAD__GL_NO_EGL). */
#define _POSIX_C_SOURCE 200809L
#include "gl_ctx.h"

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef RAD__GL_NO_EGL
#define EGL_NO_PLATFORM_SPECIFIC_TYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#endif

/* Mesa's libraries start threads and register exit handlers: unloading them while the
 * process runs is unsafe, so the mapping is kept (the reference count is still balanced). */
#ifdef RTLD_NODELETE
#define RAD__GL_DLFLAGS (RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE)
#else
#define RAD__GL_DLFLAGS (RTLD_NOW | RTLD_LOCAL)
#endif

/* dlsym returns an object pointer; C99 has no cast to a function pointer, memcpy is exact. */
static rad__gl_proc rad__gl_dlsym(void *lib, const char *name)
{
    void *p = lib ? dlsym(lib, name) : NULL;
    rad__gl_proc f = NULL;
    if (p) memcpy(&f, &p, sizeof f < sizeof p ? sizeof f : sizeof p);
    return f;
}

/* ---------------------------------------------------------------- OSMesa (declared here:
 * GL/osmesa.h pulls in GL/gl.h, whose typedefs clash with glcorearb.h in C99) */
#define RAD__OSMESA_RGBA 0x1908
#define RAD__OSMESA_TYPE 0x23
#define RAD__OSMESA_FORMAT 0x22
#define RAD__OSMESA_DEPTH_BITS 0x30
#define RAD__OSMESA_STENCIL_BITS 0x31
#define RAD__OSMESA_ACCUM_BITS 0x32
#define RAD__OSMESA_PROFILE 0x33
#define RAD__OSMESA_CORE_PROFILE 0x34
#define RAD__OSMESA_CONTEXT_MAJOR_VERSION 0x36
#define RAD__OSMESA_CONTEXT_MINOR_VERSION 0x37
typedef void *(*rad__osm_create_fn)(const int *attribs, void *share);
typedef void (*rad__osm_destroy_fn)(void *ctx);
typedef unsigned char (*rad__osm_make_current_fn)(void *ctx, void *buffer, GLenum type, GLsizei w, GLsizei h);
typedef void *(*rad__osm_get_current_fn)(void);
typedef void (*rad__osm_get_integerv_fn)(GLint pname, GLint *value);
typedef unsigned char (*rad__osm_get_color_buffer_fn)(void *ctx, GLint *w, GLint *h, GLint *format, void **buffer);
typedef rad__gl_proc (*rad__osm_get_proc_fn)(const char *name);
enum {
    RAD__OSM_CREATE, RAD__OSM_DESTROY, RAD__OSM_MAKE_CURRENT, RAD__OSM_GET_CURRENT,
    RAD__OSM_GET_INTEGERV, RAD__OSM_GET_COLOR_BUFFER, RAD__OSM_GET_PROC, RAD__OSM_COUNT
};
#ifndef RAD__GL_NO_OSMESA
static const char *const rad__osm_names[RAD__OSM_COUNT] = {
    "OSMesaCreateContextAttribs", "OSMesaDestroyContext", "OSMesaMakeCurrent",
    "OSMesaGetCurrentContext", "OSMesaGetIntegerv", "OSMesaGetColorBuffer", "OSMesaGetProcAddress"
};
#endif
#define RAD__OSM(g, id, type) ((type)(g)->sys.fn[RAD__OSM_##id])

/* ---------------------------------------------------------------- EGL */
#ifndef RAD__GL_NO_EGL
enum {
    RAD__EGL_GET_PROC, RAD__EGL_QUERY_STRING, RAD__EGL_GET_ERROR, RAD__EGL_INITIALIZE,
    RAD__EGL_BIND_API, RAD__EGL_QUERY_API, RAD__EGL_CHOOSE_CONFIG, RAD__EGL_CREATE_CONTEXT,
    RAD__EGL_DESTROY_CONTEXT, RAD__EGL_MAKE_CURRENT, RAD__EGL_GET_CURRENT_CONTEXT,
    RAD__EGL_GET_CURRENT_DISPLAY, RAD__EGL_GET_CURRENT_SURFACE, RAD__EGL_CORE_COUNT,
    /* extensions, through eglGetProcAddress */
    RAD__EGL_QUERY_DEVICES = RAD__EGL_CORE_COUNT, RAD__EGL_QUERY_DEVICE_STRING,
    RAD__EGL_GET_PLATFORM_DISPLAY, RAD__EGL_COUNT
};
static const char *const rad__egl_names[RAD__EGL_CORE_COUNT] = {
    "eglGetProcAddress", "eglQueryString", "eglGetError", "eglInitialize", "eglBindAPI",
    "eglQueryAPI", "eglChooseConfig", "eglCreateContext", "eglDestroyContext", "eglMakeCurrent",
    "eglGetCurrentContext", "eglGetCurrentDisplay", "eglGetCurrentSurface"
};
#define RAD__EGL(g, id, type) ((type)(g)->sys.fn[RAD__EGL_##id])
typedef rad__gl_proc (*rad__egl_get_proc_fn)(const char *name);
#endif

static rad__gl_proc rad__gl_get_proc(rad__gl *g, const char *name)
{
    rad__gl_proc f = NULL;
    if (g->sys.api == RAD__GL_API_OSMESA) {
        f = RAD__OSM(g, GET_PROC, rad__osm_get_proc_fn)(name);
    }
#ifndef RAD__GL_NO_EGL
    else if (g->sys.api == RAD__GL_API_EGL) {
        f = RAD__EGL(g, GET_PROC, rad__egl_get_proc_fn)(name);
        /* EGL before 1.5 without EGL_KHR_get_all_proc_addresses only returns extensions:
         * take core functions from the GL library itself. */
        if (!f) {
            if (!g->sys.gl_lib) g->sys.gl_lib = dlopen("libOpenGL.so.0", RAD__GL_DLFLAGS);
            if (!g->sys.gl_lib) g->sys.gl_lib = dlopen("libGL.so.1", RAD__GL_DLFLAGS);
            f = rad__gl_dlsym(g->sys.gl_lib, name);
        }
    }
#endif
    return f;
}

static void APIENTRY rad__gl_debug_cb(GLenum source, GLenum type, GLuint id, GLenum severity,
                                        GLsizei length, const GLchar *message, const void *user)
{
    rad__gl *g = (rad__gl *)(uintptr_t)user;
    int level;
    const char *sev;
    (void)length;
    (void)source;
    if (type == GL_DEBUG_TYPE_ERROR || severity == GL_DEBUG_SEVERITY_HIGH) {
        level = RAD_LOG_ERROR;
        g->debug_errors++;
    } else if (severity == GL_DEBUG_SEVERITY_MEDIUM) {
        level = RAD_LOG_WARN;
    } else if (severity == GL_DEBUG_SEVERITY_LOW) {
        level = RAD_LOG_INFO;
    } else {
        level = RAD_LOG_DEBUG;
    }
    switch (severity) {
    case GL_DEBUG_SEVERITY_HIGH: sev = "high"; break;
    case GL_DEBUG_SEVERITY_MEDIUM: sev = "medium"; break;
    case GL_DEBUG_SEVERITY_LOW: sev = "low"; break;
    default: sev = "note"; break;
    }
    rad__log(&g->hooks, level, "gl: debug output (type 0x%x, id %u, %s): %s", (unsigned)type, (unsigned)id,
             sev, message ? message : "");
}

/* With a context current: GL table, version, extensions, limits, name. */
static rad_result rad__gl_finish_setup(rad__gl *g, char *why, size_t why_size)
{
    const char *missing = NULL, *renderer, *version;
    GLint next = 0, i;
#define RAD__GL_LOAD(type, name)                                            \
    g->gl.name = (type)rad__gl_get_proc(g, "gl" #name);                     \
    if (!g->gl.name && !missing) missing = "gl" #name;
    RAD__GL_FUNCS(RAD__GL_LOAD)
#undef RAD__GL_LOAD
    if (missing) {
        snprintf(why, why_size, "entry point %s not found", missing);
        return RAD_ERROR_UNAVAILABLE;
    }
    while (g->gl.GetError() != GL_NO_ERROR) {}
    g->gl.GetIntegerv(GL_MAJOR_VERSION, &g->gl_major);
    g->gl.GetIntegerv(GL_MINOR_VERSION, &g->gl_minor);
    if (g->gl_major < 4 || (g->gl_major == 4 && g->gl_minor < 3)) {
        snprintf(why, why_size, "OpenGL %d.%d, compute shaders need 4.3", g->gl_major, g->gl_minor);
        return RAD_ERROR_UNAVAILABLE;
    }
    g->gl.GetIntegerv(GL_NUM_EXTENSIONS, &next);
    for (i = 0; i < next; ++i) {
        const char *e = (const char *)g->gl.GetStringi(GL_EXTENSIONS, (GLuint)i);
        if (e && strcmp(e, "GL_EXT_texture_compression_s3tc") == 0) g->has_s3tc = 1;
    }
    g->gl.GetIntegerv(GL_MAX_TEXTURE_SIZE, &g->max_texture);
    g->gl.GetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &g->max_ssbo);
    g->gl.GetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &g->max_groups);
    g->gl.GetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &g->max_layers);
    if (g->max_texture < 4 || g->max_ssbo < 16 || g->max_groups < 1 || g->max_layers < 1) {
        snprintf(why, why_size, "implausible limits (texture %d, storage block %lld, groups %d)",
                 (int)g->max_texture, (long long)g->max_ssbo, (int)g->max_groups);
        return RAD_ERROR_UNAVAILABLE;
    }
    renderer = (const char *)g->gl.GetString(GL_RENDERER);
    version = (const char *)g->gl.GetString(GL_VERSION);
    /* GL_VERSION carries the driver's own version ("4.6.0 NVIDIA 580.x", "4.5 (Core Profile)
     * Mesa 22.3.6"): a GPU run's report names the driver it measured */
    if (version && *version)
        snprintf(g->name, sizeof g->name, "%s (OpenGL %.48s, %s)", renderer ? renderer : "unknown", version,
                 g->sys.api == RAD__GL_API_EGL ? "EGL device" : "OSMesa");
    else
        snprintf(g->name, sizeof g->name, "%s (OpenGL %d.%d, %s)", renderer ? renderer : "unknown", g->gl_major,
                 g->gl_minor, g->sys.api == RAD__GL_API_EGL ? "EGL device" : "OSMesa");
    if (g->flags & RAD_DEVICE_DEBUG) {
        g->gl.Enable(GL_DEBUG_OUTPUT);
        /* synchronous: messages arrive inside the call that caused them, on its thread */
        g->gl.Enable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
        g->gl.DebugMessageCallback(rad__gl_debug_cb, g);
        g->gl.DebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0, NULL, GL_TRUE);
    }
    if (g->gl.GetError() != GL_NO_ERROR) {
        snprintf(why, why_size, "GL error during setup");
        return RAD_ERROR_UNAVAILABLE;
    }
    return RAD_OK;
}

/* ---------------------------------------------------------------- OSMesa path */
#ifndef RAD__GL_NO_OSMESA
static rad_result rad__gl_try_osmesa(rad__gl *g, char *why, size_t why_size)
{
    static const int versions[2][2] = {{4, 5}, {4, 3}};
    int k, v;
    void *ctx = NULL;
    rad_result r;
    g->sys.lib = dlopen("libOSMesa.so.8", RAD__GL_DLFLAGS);
    if (!g->sys.lib) g->sys.lib = dlopen("libOSMesa.so", RAD__GL_DLFLAGS);
    if (!g->sys.lib) {
        snprintf(why, why_size, "libOSMesa not found");
        return RAD_ERROR_UNAVAILABLE;
    }
    for (k = 0; k < RAD__OSM_COUNT; ++k) {
        g->sys.fn[k] = rad__gl_dlsym(g->sys.lib, rad__osm_names[k]);
        if (!g->sys.fn[k]) {
            snprintf(why, why_size, "%s missing from libOSMesa", rad__osm_names[k]);
            goto fail;
        }
    }
    for (v = 0; v < 2 && !ctx; ++v) {
        const int attribs[] = {RAD__OSMESA_FORMAT, RAD__OSMESA_RGBA, RAD__OSMESA_DEPTH_BITS, 0,
                               RAD__OSMESA_STENCIL_BITS, 0, RAD__OSMESA_ACCUM_BITS, 0,
                               RAD__OSMESA_PROFILE, RAD__OSMESA_CORE_PROFILE,
                               RAD__OSMESA_CONTEXT_MAJOR_VERSION, versions[v][0],
                               RAD__OSMESA_CONTEXT_MINOR_VERSION, versions[v][1], 0};
        ctx = RAD__OSM(g, CREATE, rad__osm_create_fn)(attribs, NULL);
    }
    if (!ctx) {
        snprintf(why, why_size, "OSMesaCreateContextAttribs found no core 4.3 context");
        goto fail;
    }
    g->sys.context = ctx;
    g->sys.api = RAD__GL_API_OSMESA;
    if (!RAD__OSM(g, MAKE_CURRENT, rad__osm_make_current_fn)(ctx, g->sys.pixel, GL_UNSIGNED_BYTE, 1, 1)) {
        snprintf(why, why_size, "OSMesaMakeCurrent failed");
        goto fail;
    }
    r = rad__gl_finish_setup(g, why, why_size);
    RAD__OSM(g, MAKE_CURRENT, rad__osm_make_current_fn)(NULL, NULL, 0, 0, 0);
    if (r) goto fail;
    return RAD_OK;
fail:
    if (g->sys.context) RAD__OSM(g, DESTROY, rad__osm_destroy_fn)(g->sys.context);
    dlclose(g->sys.lib);
    memset(&g->sys, 0, sizeof g->sys);
    return RAD_ERROR_UNAVAILABLE;
}
#endif

/* ---------------------------------------------------------------- EGL path */
#ifndef RAD__GL_NO_EGL
/* Whole-word search in a space-separated extension string (EGL only: a build without the EGL
 * headers must not carry it unused). */
static int rad__gl_has_word(const char *list, const char *word)
{
    size_t len = strlen(word);
    const char *p = list;
    if (!list) return 0;
    while ((p = strstr(p, word)) != NULL) {
        if ((p == list || p[-1] == ' ') && (p[len] == ' ' || p[len] == 0)) return 1;
        p += len;
    }
    return 0;
}

typedef EGLBoolean (*rad__egl_query_devices_fn)(EGLint, EGLDeviceEXT *, EGLint *);
typedef const char *(*rad__egl_query_device_string_fn)(EGLDeviceEXT, EGLint);
typedef EGLDisplay (*rad__egl_get_platform_display_fn)(EGLenum, void *, const EGLint *);
typedef const char *(*rad__egl_query_string_fn)(EGLDisplay, EGLint);
typedef EGLint (*rad__egl_get_error_fn)(void);
typedef EGLBoolean (*rad__egl_initialize_fn)(EGLDisplay, EGLint *, EGLint *);
typedef EGLBoolean (*rad__egl_bind_api_fn)(EGLenum);
typedef EGLenum (*rad__egl_query_api_fn)(void);
typedef EGLBoolean (*rad__egl_choose_config_fn)(EGLDisplay, const EGLint *, EGLConfig *, EGLint, EGLint *);
typedef EGLContext (*rad__egl_create_context_fn)(EGLDisplay, EGLConfig, EGLContext, const EGLint *);
typedef EGLBoolean (*rad__egl_destroy_context_fn)(EGLDisplay, EGLContext);
typedef EGLBoolean (*rad__egl_make_current_fn)(EGLDisplay, EGLSurface, EGLSurface, EGLContext);
typedef EGLContext (*rad__egl_get_current_context_fn)(void);
typedef EGLDisplay (*rad__egl_get_current_display_fn)(void);
typedef EGLSurface (*rad__egl_get_current_surface_fn)(EGLint);

/* A context on one display: 4.5 then 4.3 core, debug flag when asked. */
static EGLContext rad__gl_egl_context(rad__gl *g, EGLDisplay dpy, char *why, size_t why_size)
{
    const char *ext = RAD__EGL(g, QUERY_STRING, rad__egl_query_string_fn)(dpy, EGL_EXTENSIONS);
    EGLConfig config = (EGLConfig)0;
    EGLContext ctx = EGL_NO_CONTEXT;
    int v;
    if (!rad__gl_has_word(ext, "EGL_KHR_surfaceless_context") || !rad__gl_has_word(ext, "EGL_KHR_create_context")) {
        snprintf(why, why_size, "display lacks EGL_KHR_surfaceless_context or EGL_KHR_create_context");
        return EGL_NO_CONTEXT;
    }
    if (!RAD__EGL(g, BIND_API, rad__egl_bind_api_fn)(EGL_OPENGL_API)) {
        snprintf(why, why_size, "eglBindAPI(EGL_OPENGL_API) failed: no desktop GL");
        return EGL_NO_CONTEXT;
    }
    if (!rad__gl_has_word(ext, "EGL_KHR_no_config_context")) {
        const EGLint want[] = {EGL_SURFACE_TYPE, 0, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
        EGLint count = 0;
        if (!RAD__EGL(g, CHOOSE_CONFIG, rad__egl_choose_config_fn)(dpy, want, &config, 1, &count) || count < 1) {
            snprintf(why, why_size, "no EGL config for desktop OpenGL");
            return EGL_NO_CONTEXT;
        }
    }
    /* 4.5 then 4.3; a driver that refuses the debug flag still gets GL_DEBUG_OUTPUT later */
    for (v = 0; v < 4 && ctx == EGL_NO_CONTEXT; ++v) {
        int debug = (g->flags & RAD_DEVICE_DEBUG) && !(v & 1);
        const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION_KHR, 4, EGL_CONTEXT_MINOR_VERSION_KHR, v < 2 ? 5 : 3,
                                  EGL_CONTEXT_OPENGL_PROFILE_MASK_KHR, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT_KHR,
                                  EGL_CONTEXT_FLAGS_KHR, debug ? EGL_CONTEXT_OPENGL_DEBUG_BIT_KHR : 0, EGL_NONE};
        if ((v & 1) && !(g->flags & RAD_DEVICE_DEBUG)) continue;
        ctx = RAD__EGL(g, CREATE_CONTEXT, rad__egl_create_context_fn)(dpy, config, EGL_NO_CONTEXT, attribs);
    }
    if (ctx == EGL_NO_CONTEXT)
        snprintf(why, why_size, "eglCreateContext (GL 4.3 core) failed, EGL error 0x%x",
                 (unsigned)RAD__EGL(g, GET_ERROR, rad__egl_get_error_fn)());
    return ctx;
}

/* software = 0: hardware devices only; 1: software devices only. */
static rad_result rad__gl_try_egl(rad__gl *g, int software, char *why, size_t why_size)
{
    EGLDeviceEXT devices[16];
    EGLint count = 0, i;
    const char *cext;
    int k;
    g->sys.lib = dlopen("libEGL.so.1", RAD__GL_DLFLAGS);
    if (!g->sys.lib) {
        snprintf(why, why_size, "libEGL.so.1 not found");
        return RAD_ERROR_UNAVAILABLE;
    }
    for (k = 0; k < RAD__EGL_CORE_COUNT; ++k) {
        g->sys.fn[k] = rad__gl_dlsym(g->sys.lib, rad__egl_names[k]);
        if (!g->sys.fn[k]) {
            snprintf(why, why_size, "%s missing from libEGL", rad__egl_names[k]);
            goto fail;
        }
    }
    cext = RAD__EGL(g, QUERY_STRING, rad__egl_query_string_fn)(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!rad__gl_has_word(cext, "EGL_EXT_platform_device") ||
        !(rad__gl_has_word(cext, "EGL_EXT_device_enumeration") || rad__gl_has_word(cext, "EGL_EXT_device_base"))) {
        snprintf(why, why_size, "no EGL_EXT_platform_device / EGL_EXT_device_enumeration");
        goto fail;
    }
    g->sys.fn[RAD__EGL_QUERY_DEVICES] = RAD__EGL(g, GET_PROC, rad__egl_get_proc_fn)("eglQueryDevicesEXT");
    g->sys.fn[RAD__EGL_QUERY_DEVICE_STRING] = RAD__EGL(g, GET_PROC, rad__egl_get_proc_fn)("eglQueryDeviceStringEXT");
    g->sys.fn[RAD__EGL_GET_PLATFORM_DISPLAY] = RAD__EGL(g, GET_PROC, rad__egl_get_proc_fn)("eglGetPlatformDisplayEXT");
    if (!g->sys.fn[RAD__EGL_QUERY_DEVICES] || !g->sys.fn[RAD__EGL_QUERY_DEVICE_STRING] ||
        !g->sys.fn[RAD__EGL_GET_PLATFORM_DISPLAY]) {
        snprintf(why, why_size, "EGL device functions not found");
        goto fail;
    }
    if (!RAD__EGL(g, QUERY_DEVICES, rad__egl_query_devices_fn)(16, devices, &count) || count < 1) {
        snprintf(why, why_size, "eglQueryDevicesEXT found no device");
        goto fail;
    }
    snprintf(why, why_size, "no %s EGL device", software ? "software" : "hardware");
    for (i = 0; i < count; ++i) {
        const char *dext = RAD__EGL(g, QUERY_DEVICE_STRING, rad__egl_query_device_string_fn)(devices[i], EGL_EXTENSIONS);
        int is_soft = rad__gl_has_word(dext, "EGL_MESA_device_software");
        EGLDisplay dpy;
        EGLint major = 0, minor = 0;
        EGLContext ctx;
        rad_result r;
        if (is_soft != software) continue;
        dpy = RAD__EGL(g, GET_PLATFORM_DISPLAY, rad__egl_get_platform_display_fn)(EGL_PLATFORM_DEVICE_EXT, devices[i], NULL);
        /* The display is shared by everyone in the process who opens this device, so it is
         * never terminated here (that would destroy other users' contexts). */
        if (dpy == EGL_NO_DISPLAY || !RAD__EGL(g, INITIALIZE, rad__egl_initialize_fn)(dpy, &major, &minor)) {
            snprintf(why, why_size, "eglInitialize failed on device %d", (int)i);
            continue;
        }
        {
            EGLenum api = RAD__EGL(g, QUERY_API, rad__egl_query_api_fn)();
            EGLContext prev_ctx = RAD__EGL(g, GET_CURRENT_CONTEXT, rad__egl_get_current_context_fn)();
            EGLDisplay prev_dpy = RAD__EGL(g, GET_CURRENT_DISPLAY, rad__egl_get_current_display_fn)();
            EGLSurface prev_draw = RAD__EGL(g, GET_CURRENT_SURFACE, rad__egl_get_current_surface_fn)(EGL_DRAW);
            EGLSurface prev_read = RAD__EGL(g, GET_CURRENT_SURFACE, rad__egl_get_current_surface_fn)(EGL_READ);
            ctx = rad__gl_egl_context(g, dpy, why, why_size);
            if (ctx == EGL_NO_CONTEXT) {
                RAD__EGL(g, BIND_API, rad__egl_bind_api_fn)(api);
                continue;
            }
            g->sys.api = RAD__GL_API_EGL;
            g->sys.display = dpy;
            g->sys.context = ctx;
            if (!RAD__EGL(g, MAKE_CURRENT, rad__egl_make_current_fn)(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
                snprintf(why, why_size, "eglMakeCurrent (surfaceless) failed");
                r = RAD_ERROR_UNAVAILABLE;
            } else {
                r = rad__gl_finish_setup(g, why, why_size);
                if (prev_ctx != EGL_NO_CONTEXT)
                    RAD__EGL(g, MAKE_CURRENT, rad__egl_make_current_fn)(prev_dpy, prev_draw, prev_read, prev_ctx);
                else
                    RAD__EGL(g, MAKE_CURRENT, rad__egl_make_current_fn)(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
            }
            RAD__EGL(g, BIND_API, rad__egl_bind_api_fn)(api);
            if (r == RAD_OK) return RAD_OK;
            RAD__EGL(g, DESTROY_CONTEXT, rad__egl_destroy_context_fn)(dpy, ctx);
            g->sys.api = RAD__GL_API_NONE;
            g->sys.context = NULL;
            g->sys.display = NULL;
            memset(&g->gl, 0, sizeof g->gl);
            g->has_s3tc = 0;
        }
    }
fail:
    if (g->sys.gl_lib) dlclose(g->sys.gl_lib);
    dlclose(g->sys.lib);
    memset(&g->sys, 0, sizeof g->sys);
    return RAD_ERROR_UNAVAILABLE;
}
#endif

/* RAD_GL_CONTEXT picks the context path at run time: unset, empty or "auto" keeps the order
 * above; "egl" tries only EGL devices (hardware, then software), "osmesa" only OSMesa. It is an
 * environment variable, like Mesa's own switches, because the choice belongs to the machine a
 * program runs on (a GPU box without OSMesa, a CI box whose EGL lacks a device), not to the
 * program; an unknown value is refused rather than guessed at. */
rad_result rad__gl_context_create(rad__gl *g)
{
    char why_hw[160] = "compiled out", why_osm[160] = "compiled out", why_sw[160] = "compiled out";
    const char *want = getenv("RAD_GL_CONTEXT");
    int egl = 1, osmesa = 1;
    if (want && *want && strcmp(want, "auto") != 0) {
        egl = strcmp(want, "egl") == 0;
        osmesa = strcmp(want, "osmesa") == 0;
        if (!egl && !osmesa) {
            rad__log(&g->hooks, RAD_LOG_ERROR, "gl: RAD_GL_CONTEXT=%.40s: expected auto, egl or osmesa", want);
            return RAD_ERROR_UNAVAILABLE;
        }
        if (!egl) snprintf(why_hw, sizeof why_hw, "not tried (RAD_GL_CONTEXT=osmesa)");
        if (!egl) snprintf(why_sw, sizeof why_sw, "not tried (RAD_GL_CONTEXT=osmesa)");
        if (!osmesa) snprintf(why_osm, sizeof why_osm, "not tried (RAD_GL_CONTEXT=egl)");
    }
#ifndef RAD__GL_NO_EGL
    if (egl && rad__gl_try_egl(g, 0, why_hw, sizeof why_hw) == RAD_OK) return RAD_OK;
#endif
#ifndef RAD__GL_NO_OSMESA
    if (osmesa && rad__gl_try_osmesa(g, why_osm, sizeof why_osm) == RAD_OK) return RAD_OK;
#endif
#ifndef RAD__GL_NO_EGL
    if (egl && rad__gl_try_egl(g, 1, why_sw, sizeof why_sw) == RAD_OK) return RAD_OK;
#endif
    rad__log(&g->hooks, RAD_LOG_ERROR,
             "gl: no OpenGL 4.3 core context (EGL hardware device: %s; OSMesa: %s; EGL software device: %s)",
             why_hw, why_osm, why_sw);
    return RAD_ERROR_UNAVAILABLE;
}

void rad__gl_context_destroy(rad__gl *g)
{
    if (g->sys.api == RAD__GL_API_OSMESA) {
        RAD__OSM(g, DESTROY, rad__osm_destroy_fn)(g->sys.context);
    }
#ifndef RAD__GL_NO_EGL
    else if (g->sys.api == RAD__GL_API_EGL) {
        RAD__EGL(g, DESTROY_CONTEXT, rad__egl_destroy_context_fn)(g->sys.display, g->sys.context);
    }
#endif
    if (g->sys.gl_lib) dlclose(g->sys.gl_lib);
    if (g->sys.lib) dlclose(g->sys.lib);
    memset(&g->sys, 0, sizeof g->sys);
}

rad_result rad__gl_enter(rad__gl *g, rad__gl_saved *s)
{
    memset(s, 0, sizeof *s);
    if (g->sys.api == RAD__GL_API_OSMESA) {
        void *prev = RAD__OSM(g, GET_CURRENT, rad__osm_get_current_fn)();
        if (prev == g->sys.context) {
            s->mine = 1;
            return RAD_OK;
        }
        if (prev) {
            GLint w = 0, h = 0, fmt = 0, type = 0;
            void *buf = NULL;
            RAD__OSM(g, GET_INTEGERV, rad__osm_get_integerv_fn)(RAD__OSMESA_TYPE, &type);
            RAD__OSM(g, GET_COLOR_BUFFER, rad__osm_get_color_buffer_fn)(prev, &w, &h, &fmt, &buf);
            s->context = prev;
            s->buffer = buf;
            s->width = w;
            s->height = h;
            s->type = type;
        }
        if (!RAD__OSM(g, MAKE_CURRENT, rad__osm_make_current_fn)(g->sys.context, g->sys.pixel, GL_UNSIGNED_BYTE, 1, 1)) {
            rad__log(&g->hooks, RAD_LOG_ERROR, "gl: OSMesaMakeCurrent failed");
            return RAD_ERROR_BACKEND;
        }
        return RAD_OK;
    }
#ifndef RAD__GL_NO_EGL
    if (g->sys.api == RAD__GL_API_EGL) {
        s->api = RAD__EGL(g, QUERY_API, rad__egl_query_api_fn)();
        if (s->api != EGL_OPENGL_API) RAD__EGL(g, BIND_API, rad__egl_bind_api_fn)(EGL_OPENGL_API);
        s->context = RAD__EGL(g, GET_CURRENT_CONTEXT, rad__egl_get_current_context_fn)();
        if (s->context == g->sys.context) {
            s->mine = 1;
            return RAD_OK;
        }
        s->display = RAD__EGL(g, GET_CURRENT_DISPLAY, rad__egl_get_current_display_fn)();
        s->draw = RAD__EGL(g, GET_CURRENT_SURFACE, rad__egl_get_current_surface_fn)(EGL_DRAW);
        s->read = RAD__EGL(g, GET_CURRENT_SURFACE, rad__egl_get_current_surface_fn)(EGL_READ);
        if (!RAD__EGL(g, MAKE_CURRENT, rad__egl_make_current_fn)(g->sys.display, EGL_NO_SURFACE, EGL_NO_SURFACE,
                                                                 g->sys.context)) {
            rad__log(&g->hooks, RAD_LOG_ERROR,
                     "gl: eglMakeCurrent failed (EGL error 0x%x; is the device in use on another thread?)",
                     (unsigned)RAD__EGL(g, GET_ERROR, rad__egl_get_error_fn)());
            if (s->api != EGL_OPENGL_API) RAD__EGL(g, BIND_API, rad__egl_bind_api_fn)(s->api);
            return RAD_ERROR_BACKEND;
        }
        return RAD_OK;
    }
#endif
    return RAD_ERROR_BACKEND;
}

void rad__gl_leave(rad__gl *g, const rad__gl_saved *s)
{
    if (g->sys.api == RAD__GL_API_OSMESA) {
        if (s->mine) return;
        if (s->context)
            RAD__OSM(g, MAKE_CURRENT, rad__osm_make_current_fn)(s->context, s->buffer, (GLenum)s->type, s->width,
                                                                s->height);
        else
            RAD__OSM(g, MAKE_CURRENT, rad__osm_make_current_fn)(NULL, NULL, 0, 0, 0);
        return;
    }
#ifndef RAD__GL_NO_EGL
    if (g->sys.api == RAD__GL_API_EGL) {
        if (!s->mine) {
            /* Releasing lets another thread make the context current for the next call. */
            if (s->context != EGL_NO_CONTEXT)
                RAD__EGL(g, MAKE_CURRENT, rad__egl_make_current_fn)(s->display, s->draw, s->read, s->context);
            else
                RAD__EGL(g, MAKE_CURRENT, rad__egl_make_current_fn)(g->sys.display, EGL_NO_SURFACE, EGL_NO_SURFACE,
                                                                    EGL_NO_CONTEXT);
        }
        if (s->api != EGL_OPENGL_API) RAD__EGL(g, BIND_API, rad__egl_bind_api_fn)(s->api);
    }
#endif
}

/* ---------------------------------------------------------------- shaders */
static GLuint rad__gl_shader(rad__gl *g, GLenum type, const char *const *pieces, int count)
{
    GLuint sh = g->gl.CreateShader(type);
    GLint ok = 0;
    if (!sh) return 0;
    g->gl.ShaderSource(sh, count, (const GLchar *const *)pieces, NULL);
    g->gl.CompileShader(sh);
    g->gl.GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char info[1024];
        GLsizei len = 0;
        g->gl.GetShaderInfoLog(sh, (GLsizei)sizeof info, &len, info);
        info[len > 0 && len < (GLsizei)sizeof info ? len : (GLsizei)sizeof info - 1] = 0;
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: shader compile failed: %s", info);
        g->gl.DeleteShader(sh);
        return 0;
    }
    return sh;
}

static GLuint rad__gl_link(rad__gl *g, GLuint a, GLuint b)
{
    GLuint prog = g->gl.CreateProgram();
    GLint ok = 0;
    if (prog) {
        g->gl.AttachShader(prog, a);
        if (b) g->gl.AttachShader(prog, b);
        g->gl.LinkProgram(prog);
        g->gl.GetProgramiv(prog, GL_LINK_STATUS, &ok);
        if (!ok) {
            char info[1024];
            GLsizei len = 0;
            g->gl.GetProgramInfoLog(prog, (GLsizei)sizeof info, &len, info);
            info[len > 0 && len < (GLsizei)sizeof info ? len : (GLsizei)sizeof info - 1] = 0;
            rad__log(&g->hooks, RAD_LOG_ERROR, "gl: program link failed: %s", info);
            g->gl.DeleteProgram(prog);
            prog = 0;
        }
    }
    /* the program keeps the shaders alive while attached */
    g->gl.DeleteShader(a);
    if (b) g->gl.DeleteShader(b);
    return prog;
}

GLuint rad__gl_compute_program(rad__gl *g, const char *const *pieces, int count)
{
    GLuint sh = rad__gl_shader(g, GL_COMPUTE_SHADER, pieces, count);
    return sh ? rad__gl_link(g, sh, 0) : 0;
}

GLuint rad__gl_render_program(rad__gl *g, const char *const *vs, int vs_count, const char *const *fs,
                              int fs_count)
{
    GLuint v = rad__gl_shader(g, GL_VERTEX_SHADER, vs, vs_count), f = 0;
    if (!v) return 0;
    if (fs) {
        f = rad__gl_shader(g, GL_FRAGMENT_SHADER, fs, fs_count);
        if (!f) {
            g->gl.DeleteShader(v);
            return 0;
        }
    }
    return rad__gl_link(g, v, f);
}

rad_result rad__gl_check(rad__gl *g, const char *what)
{
    rad_result r = RAD_OK;
    GLenum e;
    int guard = 0;
    while ((e = g->gl.GetError()) != GL_NO_ERROR && guard++ < 16) {
        if (e == GL_OUT_OF_MEMORY) {
            rad__log(&g->hooks, RAD_LOG_ERROR, "gl: out of device memory (%s)", what);
            r = RAD_ERROR_OUT_OF_MEMORY;
        } else {
            rad__log(&g->hooks, RAD_LOG_ERROR, "gl: error 0x%x (%s)", (unsigned)e, what);
            if (r == RAD_OK) r = RAD_ERROR_BACKEND;
        }
    }
    return r;
}
