/* rad_embree.c - Embree 3 back end for rad's ray queries (see rad_embree.h). */
#include "rad_embree.h"

#include "internal.h"

#include <embree3/rtcore.h>
#include <float.h>
#include <math.h>
#include <string.h>

/* Must match rad/bvh.c so both oracles give the same answers. */
#define RAD__SEG_REL_EPS 1e-4f
#define RAD__SEG_ABS_SCALE 1e-5f

struct rad_embree {
    rad_hooks hooks;
    RTCDevice device;
    RTCScene scene;
    const float *verts; /* Embree-owned vertex buffer: 3 vertices per triangle */
    uint32_t tri_count;
    float seg_abs;
};

/* Extended context: Embree hands the context pointer back to the filter. */
typedef struct rad__embree_ctx {
    struct RTCIntersectContext ctx; /* must be first */
    const rad_embree *e;
    const float *from, *to;
} rad__embree_ctx;

/* Embree reports through this as well as rtcGetDeviceError; the library never prints. */
static void rad__embree_quiet(void *user, enum RTCError code, const char *str)
{
    (void)user;
    (void)code;
    (void)str;
}

static rad_result rad__embree_error(RTCDevice device)
{
    enum RTCError err = rtcGetDeviceError(device);
    if (err == RTC_ERROR_NONE) return RAD_OK;
    return err == RTC_ERROR_OUT_OF_MEMORY ? RAD_ERROR_OUT_OF_MEMORY : RAD_ERROR_BACKEND;
}

void rad_embree_destroy(rad_embree *e)
{
    rad_hooks hooks;
    if (!e) return;
    if (e->scene) rtcReleaseScene(e->scene);
    if (e->device) rtcReleaseDevice(e->device);
    hooks = e->hooks;
    rad__free(&hooks, e);
}

rad_result rad_embree_create(const rad_scene *scene, rad_embree **out)
{
    rad_embree *e;
    RTCGeometry geom;
    float *vb;
    unsigned *ib;
    rad_result r;
    float scale = 0.0f, d2 = 0.0f;
    uint32_t i;
    int k;

    if (!out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    if (!scene || (scene->tri_count && !scene->tri_verts)) return RAD_ERROR_INVALID_ARGUMENT;
    e = (rad_embree *)rad__calloc(&scene->hooks, 1, sizeof *e);
    if (!e) return RAD_ERROR_OUT_OF_MEMORY;
    e->hooks = scene->hooks;
    e->tri_count = scene->tri_count;

    /* same scale rule as rad/bvh.c: bounds of the kept triangles */
    if (scene->tri_count) {
        for (k = 0; k < 3; ++k) {
            float ext = scene->bmax[k] - scene->bmin[k];
            float m = fabsf(scene->bmin[k]) > fabsf(scene->bmax[k]) ? fabsf(scene->bmin[k])
                                                                  : fabsf(scene->bmax[k]);
            d2 += ext * ext;
            if (m > scale) scale = m;
        }
        if (sqrtf(d2) > scale) scale = sqrtf(d2);
    }
    e->seg_abs = RAD__SEG_ABS_SCALE * scale;

    e->device = rtcNewDevice(NULL);
    if (!e->device) {
        r = rad__embree_error(NULL);
        rad_embree_destroy(e);
        return r ? r : RAD_ERROR_BACKEND;
    }
    rtcSetDeviceErrorFunction(e->device, rad__embree_quiet, NULL);
    e->scene = rtcNewScene(e->device);
    if (!e->scene) goto fail;
    /* robust: no precision-reducing shortcuts (closer to watertight); context filter: the
     * segment query ignores hits along the segment's own surface plane. */
    rtcSetSceneFlags(e->scene, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    rtcSetSceneBuildQuality(e->scene, RTC_BUILD_QUALITY_HIGH);
    if (scene->tri_count) {
        geom = rtcNewGeometry(e->device, RTC_GEOMETRY_TYPE_TRIANGLE);
        if (!geom) goto fail;
        vb = (float *)rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                              3 * sizeof(float), 3 * (size_t)scene->tri_count);
        ib = (unsigned *)rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                 3 * sizeof(unsigned), scene->tri_count);
        if (!vb || !ib) {
            rtcReleaseGeometry(geom);
            goto fail;
        }
        memcpy(vb, scene->tri_verts, 9 * sizeof(float) * (size_t)scene->tri_count);
        for (i = 0; i < 3 * scene->tri_count; ++i) ib[i] = i;
        e->verts = vb;
        rtcCommitGeometry(geom);
        /* the first geometry attached gets id 0; primID is then the scene triangle id */
        rtcAttachGeometry(e->scene, geom);
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(e->scene);
    r = rad__embree_error(e->device);
    if (r) {
        rad_embree_destroy(e);
        return r;
    }
    *out = e;
    return RAD_OK;
fail:
    r = rad__embree_error(e->device);
    rad_embree_destroy(e);
    return r ? r : RAD_ERROR_BACKEND;
}

/* Rejects hits on triangles whose plane holds either segment end (same rule as bvh.c). */
static void rad__embree_seg_filter(const struct RTCFilterFunctionNArguments *args)
{
    const rad__embree_ctx *c = (const rad__embree_ctx *)args->context;
    const float *hit = (const float *)args->hit;
    unsigned n = args->N, i;
    for (i = 0; i < n; ++i) {
        unsigned prim;
        const float *v;
        double e1[3], e2[3], nn[3], df = 0.0, dt = 0.0, len;
        int k;
        if (args->valid[i] != -1) continue;
        /* RTCHitN is SOA: Ng_x, Ng_y, Ng_z, u, v, primID, ... each N wide */
        memcpy(&prim, hit + 5 * n + i, sizeof prim);
        if (prim >= c->e->tri_count) continue;
        v = c->e->verts + 9 * (size_t)prim;
        for (k = 0; k < 3; ++k) {
            e1[k] = (double)v[3 + k] - v[k];
            e2[k] = (double)v[6 + k] - v[k];
        }
        nn[0] = e1[1] * e2[2] - e1[2] * e2[1];
        nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
        nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
        len = sqrt(RAD__DOT(nn, nn)) * c->e->seg_abs;
        for (k = 0; k < 3; ++k) {
            df += nn[k] * ((double)c->from[k] - v[k]);
            dt += nn[k] * ((double)c->to[k] - v[k]);
        }
        if (fabs(df) <= len || fabs(dt) <= len) args->valid[i] = 0;
    }
}

static void rad__embree_occluded(void *user, size_t count, const float *from, const float *to,
                                 uint8_t *blocked)
{
    const rad_embree *e = (const rad_embree *)user;
    rad__embree_ctx c;
    size_t i;
    if (!e || e->tri_count == 0) {
        for (i = 0; i < count; ++i) blocked[i] = 0;
        return;
    }
    rtcInitIntersectContext(&c.ctx);
    c.ctx.filter = rad__embree_seg_filter;
    c.e = e;
    for (i = 0; i < count; ++i) {
        const float *f = from + 3 * i, *g = to + 3 * i;
        struct RTCRay ray;
        float d[3], L, ra, tmin;
        blocked[i] = 0;
        d[0] = g[0] - f[0];
        d[1] = g[1] - f[1];
        d[2] = g[2] - f[2];
        L = sqrtf(RAD__DOT(d, d));
        if (!(L > 2.0f * e->seg_abs) || !(L <= FLT_MAX)) continue;
        ra = e->seg_abs / L;
        tmin = ra > RAD__SEG_REL_EPS ? ra : RAD__SEG_REL_EPS;
        if (!(tmin < 1.0f - tmin)) continue;
        ray.org_x = f[0];
        ray.org_y = f[1];
        ray.org_z = f[2];
        ray.tnear = tmin;
        ray.dir_x = d[0];
        ray.dir_y = d[1];
        ray.dir_z = d[2];
        ray.time = 0.0f;
        ray.tfar = 1.0f - tmin;
        ray.mask = 0xFFFFFFFFu;
        ray.id = 0;
        ray.flags = 0;
        c.from = f;
        c.to = g;
        rtcOccluded1(e->scene, &c.ctx, &ray);
        /* Embree marks an occluded ray with tfar = -inf */
        blocked[i] = (uint8_t)(ray.tfar < 0.0f);
    }
}

rad_visibility_callback rad_embree_visibility(rad_embree *e)
{
    rad_visibility_callback cb;
    cb.occluded = rad__embree_occluded;
    cb.user = e;
    return cb;
}

rad_result rad_embree_intersect(rad_embree *e, size_t count, const float *origins,
                                const float *dirs, const float *tmax, rad_hit *hits)
{
    struct RTCIntersectContext ctx;
    size_t i;
    if (!e || (count && (!origins || !dirs || !hits))) return RAD_ERROR_INVALID_ARGUMENT;
    rtcInitIntersectContext(&ctx);
    for (i = 0; i < count; ++i) {
        struct RTCRayHit rh;
        float tm = tmax ? tmax[i] : 3.4e38f;
        hits[i].t = tm;
        hits[i].triangle = UINT32_MAX;
        hits[i].u = hits[i].v = 0.0f;
        if (e->tri_count == 0 || !(tm > 0.0f)) continue;
        rh.ray.org_x = origins[3 * i];
        rh.ray.org_y = origins[3 * i + 1];
        rh.ray.org_z = origins[3 * i + 2];
        rh.ray.tnear = 0.0f;
        rh.ray.dir_x = dirs[3 * i];
        rh.ray.dir_y = dirs[3 * i + 1];
        rh.ray.dir_z = dirs[3 * i + 2];
        rh.ray.time = 0.0f;
        rh.ray.tfar = tm;
        rh.ray.mask = 0xFFFFFFFFu;
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(e->scene, &ctx, &rh);
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
            hits[i].t = rh.ray.tfar;
            hits[i].triangle = rh.hit.primID;
            hits[i].u = rh.hit.u;
            hits[i].v = rh.hit.v;
        }
    }
    return RAD_OK;
}
