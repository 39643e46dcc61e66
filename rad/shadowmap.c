/* shadowmap.c - shadows of point, spot and sun lights from depth maps (RAD_SHADOWS_MAP in
 * rad.h): per light, the scene's kept triangles are rasterised into a depth cube map around a
 * point or spot light (six 90-degree perspective faces) or one orthographic map over the
 * scene's box along a sun. A receiver then compares, at each texel of its filter, the map's
 * depth with the depth of its own plane along that texel's centre ray (receiver-plane depth):
 * exact for flat receivers, so no acne and no constant bias that would let light leak at
 * contacts; a small relative and slope-scaled tolerance absorbs rounding and facets.
 *
 * Every face stores q, affine in screen space and larger for nearer surfaces (0: nothing):
 * q = 1/z for a cube face (z along the face's axis), q = qfar - s for the sun (s the distance
 * along its direction). Rendering runs in two parallel passes: the triangles are binned per
 * face in fixed chunks (each chunk writes only its own slots), then each (face, band of rows)
 * task clears and fills its rows from every chunk's list, so no two tasks write one texel. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__SM_CHUNKS 64u  /* binning chunks of triangles */
#define RAD__SM_BANDS 4u    /* row bands per face: render tasks = faces * bands */
/* Tolerance of the depth test, in texel footprints (the texel's width at the receiver):
 * a constant share (facets and curvature between a receiver and its taps, rounding) plus a
 * share times the slope tan(theta) of the receiver seen from the light (capped). */
#define RAD__SM_EPS_CONST 0.25
#define RAD__SM_EPS_SLOPE 0.25
#define RAD__SM_TAN_MAX 8.0

typedef struct rad__sm_rec {
    uint32_t tri;
    uint16_t y0, y1; /* rows it may cover (inclusive); y0's top bit: proj[tri] holds its corners */
} rad__sm_rec;
#define RAD__SM_CACHED 0x8000u

struct rad__shadow_map {
    const rad_scene *scene;
    uint32_t size, filter, faces, face_mask;
    int ortho;
    const rad_light *light;
    double L[3], near_z;               /* cube: the light, near plane */
    double o[3], t[3], b[3], d[3];     /* sun: origin (box corner side), frame, direction */
    double u0, v0, su, sv, qfar;       /* sun: screen = (T.(x-o) - u0) su, q = qfar - D.(x-o) */
    float *depth;                      /* faces * size^2 */
    rad__sm_rec *recs;                 /* faces * tri_count, chunk c's at [f*T + c*chunk] */
    float *proj;                       /* 9 per triangle: screen x, y, q of its corners, for a
                                          triangle inside one face (most): binning projects it once */
    uint32_t *counts;                  /* faces * RAD__SM_CHUNKS */
    uint32_t chunk;                    /* triangles per binning chunk */
};

rad_result rad__shadow_map_create(const rad_scene *s, uint32_t size, uint32_t filter, rad__shadow_map **out)
{
    rad__shadow_map *m;
    size_t texels, recs;
    if (!s || !out || size == 0 || size > RAD_SHADOW_MAP_SIZE_MAX || filter > 3) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    m = (rad__shadow_map *)rad__calloc(&s->hooks, 1, sizeof *m);
    if (!m) return RAD_ERROR_OUT_OF_MEMORY;
    m->scene = s;
    m->size = size;
    m->filter = filter ? filter : 2u; /* bilinear: the lowest error at every size measured */
    texels = (size_t)size * size * 6;
    recs = (size_t)(s->tri_count ? s->tri_count : 1) * 6;
    m->chunk = (s->tri_count + RAD__SM_CHUNKS - 1) / RAD__SM_CHUNKS;
    if (m->chunk == 0) m->chunk = 1;
    /* not zeroed: every render clears the faces it uses, and the bins are written before read */
    m->depth = (float *)rad__alloc(&s->hooks, texels * sizeof(float));
    m->recs = (rad__sm_rec *)rad__alloc(&s->hooks, recs * sizeof(rad__sm_rec));
    m->proj = (float *)rad__alloc(&s->hooks, (recs / 6) * 9 * sizeof(float));
    m->counts = (uint32_t *)rad__calloc(&s->hooks, 6 * RAD__SM_CHUNKS, sizeof(uint32_t));
    if (!m->depth || !m->recs || !m->proj || !m->counts) {
        rad__shadow_map_destroy(m);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    *out = m;
    return RAD_OK;
}

void rad__shadow_map_destroy(rad__shadow_map *m)
{
    const rad_hooks *h;
    if (!m) return;
    h = &m->scene->hooks;
    rad__free(h, m->depth);
    rad__free(h, m->recs);
    rad__free(h, m->proj);
    rad__free(h, m->counts);
    rad__free(h, m);
}

/* ceil(v) and floor(v) as int, v first clamped to [lo, hi] (so the conversion is defined; a
 * near-clipped triangle may reach far off the face). Plain conversions: libm's ceil and floor
 * are calls without SSE4.1, and they ran per row. */
static int rad__sm_ceil(double v, int lo, int hi)
{
    int i;
    if (!(v > lo)) return lo;
    if (v > hi) return hi;
    i = (int)v; /* truncation: v > lo >= -1 here, so only an exact integer is not rounded up */
    return i + ((double)i < v);
}

static int rad__sm_floor(double v, int lo, int hi)
{
    int i;
    if (!(v > lo)) return lo;
    if (v > hi) return hi;
    i = (int)v;
    return i - ((double)i > v);
}

/* ------------------------------------------------------------ projection */

/* Point p in face f's frame: cube faces f = 2a + (negative), z along axis a, (u, v) along the
 * next two axes; the sun's single face: (T, B, q). */
static void rad__sm_face_coords(const rad__shadow_map *m, uint32_t f, const float *p, double out[3])
{
    double d[3];
    int k;
    if (m->ortho) {
        for (k = 0; k < 3; ++k) d[k] = (double)p[k] - m->o[k];
        out[0] = RAD__DOT(d, m->t);
        out[1] = RAD__DOT(d, m->b);
        out[2] = RAD__DOT(d, m->d);
        return;
    }
    {
        uint32_t a = f >> 1, bx = (a + 1) % 3, cx = (a + 2) % 3;
        double sg = (f & 1u) ? -1.0 : 1.0;
        for (k = 0; k < 3; ++k) d[k] = (double)p[k] - m->L[k];
        out[0] = d[bx];
        out[1] = d[cx];
        out[2] = sg * d[a];
    }
}

/* Face coordinates to screen (texel units) and q. Cube: needs z > 0. */
static void rad__sm_project(const rad__shadow_map *m, const double c[3], double s[3])
{
    double h = 0.5 * m->size;
    if (m->ortho) {
        s[0] = (c[0] - m->u0) * m->su;
        s[1] = (c[1] - m->v0) * m->sv;
        s[2] = m->qfar - c[2];
        return;
    }
    s[0] = (c[0] / c[2] + 1.0) * h;
    s[1] = (c[1] / c[2] + 1.0) * h;
    s[2] = 1.0 / c[2];
}

/* ------------------------------------------------------------ binning */

typedef struct rad__sm_ctx {
    rad__shadow_map *m;
    const float *pos, *nrm;
    float *out;
} rad__sm_ctx;

/* The rows a triangle's corners (screen x, y per corner, stride 3) may cover: 1, or 0 when its
 * box holds no texel centre. */
static int rad__sm_rows(const double *sc, double R, uint32_t *y0, uint32_t *y1)
{
    double xmin = sc[0], xmax = sc[0], ymin = sc[1], ymax = sc[1];
    int i, x0, x1, ya, yb;
    for (i = 1; i < 3; ++i) {
        if (sc[3 * i] < xmin) xmin = sc[3 * i];
        if (sc[3 * i] > xmax) xmax = sc[3 * i];
        if (sc[3 * i + 1] < ymin) ymin = sc[3 * i + 1];
        if (sc[3 * i + 1] > ymax) ymax = sc[3 * i + 1];
    }
    int r = (int)R;
    x0 = rad__sm_ceil(xmin - 0.5, 0, r);
    x1 = rad__sm_floor(xmax - 0.5, -1, r - 1);
    ya = rad__sm_ceil(ymin - 0.5, 0, r);
    yb = rad__sm_floor(ymax - 0.5, -1, r - 1);
    if (x0 > x1 || ya > yb) return 0;
    *y0 = (uint32_t)ya;
    *y1 = (uint32_t)yb;
    return 1;
}

/* The cube face of direction d: 2 a + (d[a] < 0) for its largest component a. */
static uint32_t rad__sm_face_of(const double d[3])
{
    int a = 0;
    if (fabs(d[1]) > fabs(d[a])) a = 1;
    if (fabs(d[2]) > fabs(d[a])) a = 2;
    return 2u * (uint32_t)a + (d[a] < 0.0);
}

static void rad__sm_bin_task(void *vctx, size_t begin, size_t end)
{
    rad__shadow_map *m = ((rad__sm_ctx *)vctx)->m;
    const rad_scene *s = m->scene;
    const rad_light *L = m->light;
    double R = (double)m->size;
    size_t c;
    for (c = begin; c < end; ++c) {
        uint32_t t0 = (uint32_t)c * m->chunk, t1 = t0 + m->chunk, t, f;
        uint32_t cnt[6] = {0, 0, 0, 0, 0, 0};
        if (t1 > s->tri_count) t1 = s->tri_count;
        for (t = t0; t < t1; ++t) {
            const float *v = s->tri_verts + 9 * (size_t)t;
            double d[3][3];
            uint32_t out_and = 0x3fffffffu, i, k, y0, y1, fv[3];
            if (L->range > 0.0f) { /* the triangle's box beyond the range casts no shadow it could light */
                double dd = 0.0;
                for (k = 0; k < 3; ++k) {
                    double lo = v[k], hi = v[k], p = L->position[k], e = 0.0;
                    if (v[3 + k] < lo) lo = v[3 + k];
                    if (v[6 + k] < lo) lo = v[6 + k];
                    if (v[3 + k] > hi) hi = v[3 + k];
                    if (v[6 + k] > hi) hi = v[6 + k];
                    if (p < lo) e = lo - p;
                    else if (p > hi) e = p - hi;
                    dd += e * e;
                }
                if (dd >= (double)L->range * L->range) continue;
            }
            if (m->ortho) {
                double sc[9];
                for (i = 0; i < 3; ++i) {
                    double fc[3];
                    rad__sm_face_coords(m, 0, v + 3 * i, fc);
                    rad__sm_project(m, fc, sc + 3 * i);
                }
                if (!rad__sm_rows(sc, R, &y0, &y1)) continue;
                for (k = 0; k < 9; ++k) m->proj[9 * (size_t)t + k] = (float)sc[k];
                {
                    rad__sm_rec *r = m->recs + t0 + cnt[0]++;
                    r->tri = t;
                    r->y0 = (uint16_t)(y0 | RAD__SM_CACHED);
                    r->y1 = (uint16_t)y1;
                }
                continue;
            }
            for (i = 0; i < 3; ++i) {
                for (k = 0; k < 3; ++k) d[i][k] = (double)v[3 * i + k] - m->L[k];
                fv[i] = rad__sm_face_of(d[i]);
            }
            if (fv[0] == fv[1] && fv[1] == fv[2]) {
                /* all corners in one face's pyramid (convex): the whole triangle is, and no other
                 * face sees it; projected here once */
                uint32_t a, bx, cx;
                double sg, sc[9], h = 0.5 * R;
                int ok = 1;
                f = fv[0];
                if (!(m->face_mask >> f & 1u)) continue;
                a = f >> 1;
                bx = (a + 1) % 3;
                cx = (a + 2) % 3;
                sg = (f & 1u) ? -1.0 : 1.0;
                for (i = 0; i < 3 && ok; ++i) {
                    double z = sg * d[i][a];
                    if (!(z > m->near_z)) ok = 0;
                    else {
                        double iz = 1.0 / z;
                        sc[3 * i] = (d[i][bx] * iz + 1.0) * h;
                        sc[3 * i + 1] = (d[i][cx] * iz + 1.0) * h;
                        sc[3 * i + 2] = iz;
                    }
                }
                if (ok) {
                    if (!rad__sm_rows(sc, R, &y0, &y1)) continue;
                    for (k = 0; k < 9; ++k) m->proj[9 * (size_t)t + k] = (float)sc[k];
                    {
                        rad__sm_rec *r = m->recs + (size_t)f * s->tri_count + t0 + cnt[f]++;
                        r->tri = t;
                        r->y0 = (uint16_t)(y0 | RAD__SM_CACHED);
                        r->y1 = (uint16_t)y1;
                    }
                    continue;
                }
            }
            /* across faces (or at the light): outcodes per face, 5 planes (z <= near, |u| > z,
             * |v| > z); a triangle with all three corners outside one plane misses the face */
            for (i = 0; i < 3; ++i) {
                uint32_t code = 0;
                for (f = 0; f < 6; ++f) {
                    uint32_t a = f >> 1;
                    double z = (f & 1u) ? -d[i][a] : d[i][a], p = d[i][(a + 1) % 3], q = d[i][(a + 2) % 3];
                    uint32_t bits = (z <= m->near_z) | (p > z) << 1 | (-p > z) << 2 | (q > z) << 3 | (-q > z) << 4;
                    code |= bits << (5 * f);
                }
                out_and &= code;
            }
            for (f = 0; f < 6; ++f) {
                double sc[9];
                int clipped = 0;
                y0 = 0;
                y1 = m->size - 1;
                if (!(m->face_mask >> f & 1u) || ((out_and >> (5 * f)) & 31u)) continue;
                for (i = 0; i < 3; ++i) {
                    double fc[3];
                    rad__sm_face_coords(m, f, v + 3 * i, fc);
                    if (fc[2] <= m->near_z) {
                        clipped = 1;
                        break;
                    }
                    rad__sm_project(m, fc, sc + 3 * i);
                }
                if (!clipped && !rad__sm_rows(sc, R, &y0, &y1)) continue;
                {
                    rad__sm_rec *r = m->recs + (size_t)f * s->tri_count + t0 + cnt[f]++;
                    r->tri = t;
                    r->y0 = (uint16_t)y0;
                    r->y1 = (uint16_t)y1;
                }
            }
        }
        for (f = 0; f < 6; ++f) m->counts[f * RAD__SM_CHUNKS + c] = cnt[f];
    }
}

/* ------------------------------------------------------------ rasterising */

/* Triangle (screen x, y, q per corner) into rows [r0, r1) of face row-major texels: q kept
 * where larger (nearer) at every texel centre inside (edges inclusive). */
static void rad__sm_raster(float *face, uint32_t R, uint32_t r0, uint32_t r1, const double *p0, const double *p1,
                           const double *p2)
{
    const double *p[3];
    double area = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]), dqx, dqy, ymin, ymax;
    double ea[3], eb[3], ex[3], es[3]; /* per edge: y range, x at its lower end, dx/dy */
    int j0, j1, j, e, ne = 0;
    if (!(fabs(area) > 1e-12)) return; /* edge-on: its neighbours cover the texels */
    p[0] = p0, p[1] = p1, p[2] = p2;
    dqx = ((p1[2] - p0[2]) * (p2[1] - p0[1]) - (p2[2] - p0[2]) * (p1[1] - p0[1])) / area;
    dqy = ((p1[0] - p0[0]) * (p2[2] - p0[2]) - (p2[0] - p0[0]) * (p1[2] - p0[2])) / area;
    ymin = ymax = p0[1];
    for (e = 0; e < 3; ++e) {
        const double *a = p[e], *b = p[(e + 1) % 3];
        if (a[1] < ymin) ymin = a[1];
        if (a[1] > ymax) ymax = a[1];
        if (a[1] == b[1]) continue; /* horizontal: the other two edges bound its row */
        if (a[1] > b[1]) {
            const double *t = a;
            a = b;
            b = t;
        }
        ea[ne] = a[1];
        eb[ne] = b[1];
        ex[ne] = a[0];
        es[ne] = (b[0] - a[0]) / (b[1] - a[1]);
        ne++;
    }
    j0 = rad__sm_ceil(ymin - 0.5, (int)r0, (int)r1);
    j1 = rad__sm_floor(ymax - 0.5, (int)r0 - 1, (int)r1 - 1);
    for (j = j0; j <= j1; ++j) {
        double yc = j + 0.5, xl = 1e300, xr = -1e300;
        float q, dq = (float)dqx;
        int i0, i1, i;
        float *row = face + (size_t)j * R;
        for (e = 0; e < ne; ++e) {
            double x;
            if (yc < ea[e] || yc > eb[e]) continue;
            x = ex[e] + (yc - ea[e]) * es[e];
            if (x < xl) xl = x;
            if (x > xr) xr = x;
        }
        if (!(xl <= xr)) continue;
        i0 = rad__sm_ceil(xl - 0.5, 0, (int)R);
        i1 = rad__sm_floor(xr - 0.5, -1, (int)R - 1);
        q = (float)(p0[2] + dqx * (i0 + 0.5 - p0[0]) + dqy * (yc - p0[1]));
        for (i = i0; i <= i1; ++i) { /* q from the row's start, not summed: no drift on long rows */
            float qi = q + dq * (float)(i - i0);
            if (qi > row[i]) row[i] = qi;
        }
    }
}

static void rad__sm_render_task(void *vctx, size_t begin, size_t end)
{
    rad__shadow_map *m = ((rad__sm_ctx *)vctx)->m;
    const rad_scene *s = m->scene;
    uint32_t R = m->size;
    size_t task;
    for (task = begin; task < end; ++task) {
        uint32_t f = (uint32_t)(task / RAD__SM_BANDS), band = (uint32_t)(task % RAD__SM_BANDS);
        uint32_t r0 = R * band / RAD__SM_BANDS, r1 = R * (band + 1) / RAD__SM_BANDS, c, k;
        float *face = m->depth + (size_t)f * R * R;
        if (!(m->face_mask >> f & 1u) || r0 >= r1) continue;
        memset(face + (size_t)r0 * R, 0, (size_t)(r1 - r0) * R * sizeof(float));
        for (c = 0; c < RAD__SM_CHUNKS; ++c) {
            const rad__sm_rec *rec = m->recs + (size_t)f * s->tri_count + (size_t)c * m->chunk;
            uint32_t n = m->counts[f * RAD__SM_CHUNKS + c];
            for (k = 0; k < n; ++k) {
                const float *v = s->tri_verts + 9 * (size_t)rec[k].tri;
                double fc[4][3], sc[4][3];
                int nv = 0, i, inside[3], all = 1;
                if (rec[k].y1 < r0 || (uint32_t)(rec[k].y0 & ~RAD__SM_CACHED) >= r1) continue;
                if (rec[k].y0 & RAD__SM_CACHED) {
                    const float *pj = m->proj + 9 * (size_t)rec[k].tri;
                    for (i = 0; i < 9; ++i) sc[i / 3][i % 3] = pj[i];
                    rad__sm_raster(face, R, r0, r1, sc[0], sc[1], sc[2]);
                    continue;
                }
                for (i = 0; i < 3; ++i) {
                    rad__sm_face_coords(m, f, v + 3 * i, fc[i]);
                    inside[i] = m->ortho || fc[i][2] > m->near_z;
                    all &= inside[i];
                }
                if (all) {
                    nv = 3;
                } else {
                    /* the part in front of the near plane (Sutherland-Hodgman): 0, 3 or 4 corners */
                    double in[3][3];
                    int q;
                    memcpy(in, fc, sizeof in);
                    for (i = 0; i < 3; ++i) {
                        int j = (i + 1) % 3;
                        if (inside[i]) memcpy(fc[nv++], in[i], sizeof in[i]);
                        if (inside[i] != inside[j]) {
                            double tt = (m->near_z - in[i][2]) / (in[j][2] - in[i][2]);
                            for (q = 0; q < 3; ++q) fc[nv][q] = in[i][q] + tt * (in[j][q] - in[i][q]);
                            fc[nv][2] = m->near_z;
                            nv++;
                        }
                    }
                }
                for (i = 0; i < nv; ++i) rad__sm_project(m, fc[i], sc[i]);
                for (i = 1; i + 1 < nv; ++i) rad__sm_raster(face, R, r0, r1, sc[0], sc[i], sc[i + 1]);
            }
        }
    }
}

rad_result rad__shadow_map_render(rad__shadow_map *m, const rad_light *L)
{
    const rad_scene *s = m->scene;
    rad__sm_ctx ctx;
    double diag[3], dlen;
    int k;
    if (!rad__light_has_map(L)) return RAD_ERROR_INVALID_ARGUMENT;
    m->light = L;
    for (k = 0; k < 3; ++k) diag[k] = (double)s->bmax[k] - s->bmin[k];
    dlen = sqrt(RAD__DOT(diag, diag));
    if (!(dlen > 0.0)) dlen = 1.0;
    m->ortho = L->type == RAD_LIGHT_SUN;
    if (m->ortho) {
        /* the scene's box seen along the sun: its corners' extents in the light's frame */
        double len = sqrt((double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
                          (double)L->direction[2] * L->direction[2]);
        double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, pad;
        int c;
        for (k = 0; k < 3; ++k) {
            m->d[k] = L->direction[k] / len;
            m->o[k] = s->bmin[k];
        }
        rad__frame(m->d, m->t, m->b);
        for (c = 0; c < 8; ++c) {
            double p[3], e[3];
            for (k = 0; k < 3; ++k) p[k] = ((c >> k) & 1 ? s->bmax[k] : s->bmin[k]) - m->o[k];
            e[0] = RAD__DOT(p, m->t);
            e[1] = RAD__DOT(p, m->b);
            e[2] = RAD__DOT(p, m->d);
            for (k = 0; k < 3; ++k) {
                if (e[k] < lo[k]) lo[k] = e[k];
                if (e[k] > hi[k]) hi[k] = e[k];
            }
        }
        pad = 1e-3 * dlen; /* receivers a little outside the box (shading points) stay on the map */
        m->u0 = lo[0] - pad;
        m->v0 = lo[1] - pad;
        m->su = m->size / (hi[0] - lo[0] + 2.0 * pad);
        m->sv = m->size / (hi[1] - lo[1] + 2.0 * pad);
        m->qfar = hi[2] + 0.5 * dlen; /* q > 0 for everything in the box */
        m->faces = 1;
        m->face_mask = 1u;
    } else {
        uint32_t f;
        for (k = 0; k < 3; ++k) m->L[k] = L->position[k];
        m->near_z = 1e-6 * dlen;
        m->faces = 6;
        m->face_mask = 0x3fu;
        if (L->type == RAD_LIGHT_SPOT && L->outer_angle_deg + 55.8f < 180.0f) {
            /* a face whose axis is further from the spot's than the cone's half-angle plus the
             * face's own (54.74 degrees to its corners) holds no direction the spot lights */
            double ax[3], len;
            for (k = 0; k < 3; ++k) ax[k] = L->direction[k];
            len = sqrt(RAD__DOT(ax, ax));
            m->face_mask = 0;
            for (f = 0; f < 6; ++f) {
                double cosa = ((f & 1u) ? -ax[f >> 1] : ax[f >> 1]) / len;
                if (cosa >= cos((L->outer_angle_deg + 55.8) * RAD__PI / 180.0)) m->face_mask |= 1u << f;
            }
        }
    }
    ctx.m = m;
    rad__parallel_for(&s->hooks, rad__sm_bin_task, &ctx, RAD__SM_CHUNKS);
    rad__parallel_for(&s->hooks, rad__sm_render_task, &ctx, (size_t)m->faces * RAD__SM_BANDS);
    return RAD_OK;
}

/* ------------------------------------------------------------ shading */

/* Visible share of the light at x (normal nx, facing the light) from the filter's texels. */
static double rad__sm_visibility(const rad__shadow_map *m, const double x[3], const double nx[3])
{
    uint32_t R = m->size, f = 0;
    double d[3], fc[3] = {0.0, 0.0, 0.0}, px, py, z, nd, wsum = 0.0, lit = 0.0, tol, tanv, foot, iz;
    int k, a = 0, bx = 1, cx = 2, ti, tj, ic, jc, n1 = 0;
    double tw[9];
    int tx[9], ty[9];
    if (m->ortho) {
        for (k = 0; k < 3; ++k) d[k] = x[k] - m->o[k];
        fc[0] = RAD__DOT(d, m->t);
        fc[1] = RAD__DOT(d, m->b);
        fc[2] = RAD__DOT(d, m->d);
        px = (fc[0] - m->u0) * m->su;
        py = (fc[1] - m->v0) * m->sv;
        if (px < 0.0 || py < 0.0 || px >= R || py >= R) return 1.0; /* no scene along its ray */
        nd = RAD__DOT(nx, m->d); /* < 0: it faces the sun */
        if (!(nd < 0.0)) return 1.0;
        tanv = sqrt(fmax(0.0, 1.0 - nd * nd)) / -nd;
        foot = 1.0 / (m->su < m->sv ? m->su : m->sv);
        z = fc[2];
    } else {
        for (k = 0; k < 3; ++k) d[k] = x[k] - m->L[k];
        if (fabs(d[1]) > fabs(d[a])) a = 1;
        if (fabs(d[2]) > fabs(d[a])) a = 2;
        f = 2u * (uint32_t)a + (d[a] < 0.0);
        bx = (a + 1) % 3;
        cx = (a + 2) % 3;
        z = fabs(d[a]);
        if (!(z > 0.0)) return 1.0;
        iz = 0.5 * R / z;
        px = d[bx] * iz + 0.5 * R;
        py = d[cx] * iz + 0.5 * R;
        nd = RAD__DOT(nx, d); /* < 0: it faces the light */
        if (!(nd < 0.0)) return 1.0;
        /* tan of the angle between the normal and the light: |d x n| / -(n.d), |n| = 1 */
        tanv = sqrt(fmax(0.0, RAD__DOT(d, d) - nd * nd)) / -nd;
        foot = 2.0 * z / R;
    }
    if (tanv > RAD__SM_TAN_MAX) tanv = RAD__SM_TAN_MAX;
    /* depth tolerance: rounding and facets (relative), and the slope over part of a texel */
    tol = foot * (RAD__SM_EPS_CONST + RAD__SM_EPS_SLOPE * tanv);
    if (px >= R) px = R - 1e-9;
    if (py >= R) py = R - 1e-9;
    if (px < 0.0) px = 0.0;
    if (py < 0.0) py = 0.0;
    ic = (int)px;
    jc = (int)py;
    if (m->filter == 2) {
        double fx = px - 0.5, fy = py - 0.5, ux, uy;
        int i0 = (int)floor(fx), j0 = (int)floor(fy);
        ux = fx - i0;
        uy = fy - j0;
        for (tj = 0; tj < 2; ++tj)
            for (ti = 0; ti < 2; ++ti) {
                tx[n1] = i0 + ti;
                ty[n1] = j0 + tj;
                tw[n1++] = (ti ? ux : 1.0 - ux) * (tj ? uy : 1.0 - uy);
            }
    } else if (m->filter == 3) {
        static const double w3[3] = {1.0, 2.0, 1.0};
        for (tj = -1; tj <= 1; ++tj)
            for (ti = -1; ti <= 1; ++ti) {
                tx[n1] = ic + ti;
                ty[n1] = jc + tj;
                tw[n1++] = w3[ti + 1] * w3[tj + 1];
            }
    } else {
        tx[0] = ic;
        ty[0] = jc;
        tw[0] = 1.0;
        n1 = 1;
    }
    for (k = 0; k < n1; ++k) {
        int i = tx[k] < 0 ? 0 : tx[k] >= (int)R ? (int)R - 1 : tx[k];
        int j = ty[k] < 0 ? 0 : ty[k] >= (int)R ? (int)R - 1 : ty[k];
        double uc, vc, qo = m->depth[((size_t)f * R + (size_t)j) * R + (size_t)i], zr, nD;
        if (tw[k] == 0.0) continue;
        if (m->ortho) {
            /* the receiver's plane along the texel's centre ray: s where it crosses */
            uc = m->u0 + (i + 0.5) / m->su;
            vc = m->v0 + (j + 0.5) / m->sv;
            zr = z + ((fc[0] - uc) * RAD__DOT(nx, m->t) + (fc[1] - vc) * RAD__DOT(nx, m->b)) / nd;
            wsum += tw[k];
            if (!(qo > m->qfar - zr + tol)) lit += tw[k];
            continue;
        }
        uc = 2.0 * (i + 0.5) / R - 1.0;
        vc = 2.0 * (j + 0.5) / R - 1.0;
        /* the texel's centre ray L + z D, D = (face axis, uc, vc): it meets the plane at z = n.d / n.D */
        nD = ((f & 1u) ? -nx[a] : nx[a]) + uc * nx[bx] + vc * nx[cx];
        if (!(nD < 0.0)) continue; /* the ray never reaches the receiver's plane: not its texel */
        wsum += tw[k];
        /* occluder nearer than zr - tol, zr = nd / nD: qo (zr - tol) > 1, times nD < 0 */
        if (!((double)qo * (nd - tol * nD) < nD)) lit += tw[k];
    }
    return wsum > 0.0 ? lit / wsum : 1.0;
}

static void rad__sm_shade_task(void *vctx, size_t begin, size_t end)
{
    const rad__sm_ctx *ctx = (const rad__sm_ctx *)vctx;
    const rad__shadow_map *m = ctx->m;
    const rad_light *L = m->light;
    size_t i;
    int k;
    for (i = begin; i < end; ++i) {
        double x[3], nx[3], w, vis;
        for (k = 0; k < 3; ++k) {
            x[k] = ctx->pos[3 * i + k];
            nx[k] = ctx->nrm[3 * i + k];
        }
        w = rad__light_point_weight(L, x, nx);
        if (!(w > 0.0)) continue;
        vis = rad__sm_visibility(m, x, nx);
        if (!(vis > 0.0)) continue;
        for (k = 0; k < 3; ++k) ctx->out[3 * i + k] += (float)(vis * (w * L->intensity[k]));
    }
}

void rad__shadow_map_shade(const rad__shadow_map *m, size_t count, const float *positions, const float *normals,
                           float *irradiance)
{
    rad__sm_ctx ctx;
    ctx.m = (rad__shadow_map *)m;
    ctx.pos = positions;
    ctx.nrm = normals;
    ctx.out = irradiance;
    rad__parallel_for(&m->scene->hooks, rad__sm_shade_task, &ctx, count);
}
