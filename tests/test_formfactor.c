/* test_formfactor.c - form factors against analytic configuration factors.
 *
 * Patches are built by hand from planar quads (one piece per patch, samples at the centres
 * of an m x m grid of sub-quads, each with area A / m^2), so the test does not depend on
 * the voxelizer. */
#include "helpers.h"
#include "internal.h"
#include "test.h"
#include "threads.h"

#include <stdint.h>
#include <time.h>

#define PI 3.14159265358979323846

/* ------------------------------------------------------------ hand-built patches */
typedef struct builder {
    rad__patches p;
    uint32_t cap_n, cap_s;
} builder;

static void *xrealloc(void *ptr, size_t size)
{
    void *q = realloc(ptr, size);
    if (!q) {
        printf("FAIL test_formfactor: out of memory in the test\n");
        exit(1);
    }
    return q;
}

static void b_init(builder *b)
{
    memset(b, 0, sizeof *b);
    b->p.sample_begin = (uint32_t *)xrealloc(NULL, sizeof(uint32_t));
    b->p.piece_begin = (uint32_t *)xrealloc(NULL, sizeof(uint32_t));
    b->p.piece_vbegin = (uint32_t *)xrealloc(NULL, sizeof(uint32_t));
    b->p.sample_begin[0] = b->p.piece_begin[0] = b->p.piece_vbegin[0] = 0;
}

static void b_free(builder *b)
{
    rad__patches *p = &b->p;
    free(p->pos);
    free(p->nrm);
    free(p->area);
    free(p->piece_begin);
    free(p->piece_vbegin);
    free(p->piece_verts);
    free(p->piece_nrm);
    free(p->piece_tri);
    free(p->sample_begin);
    free(p->sample_pos);
    free(p->sample_nrm);
    free(p->sample_area);
    memset(b, 0, sizeof *b);
}

static void cross3(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* One patch: the parallelogram o, o+u, o+u+v, o+v (CCW seen from the front, so the normal
 * is u x v), with m x m samples. */
static uint32_t b_quad(builder *b, const double o[3], const double u[3], const double v[3], int m)
{
    rad__patches *p = &b->p;
    uint32_t i = p->n, k, s0 = p->sample_count, pv = p->piece_count ? p->piece_vbegin[p->piece_count] : 0;
    double nrm[3], len, area;
    int a, c;
    cross3(u, v, nrm);
    len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    area = len;
    for (k = 0; k < 3; ++k) nrm[k] /= len;
    p->n++;
    p->pos = (float *)xrealloc(p->pos, 3 * sizeof(float) * p->n);
    p->nrm = (float *)xrealloc(p->nrm, 3 * sizeof(float) * p->n);
    p->area = (float *)xrealloc(p->area, sizeof(float) * p->n);
    p->sample_begin = (uint32_t *)xrealloc(p->sample_begin, sizeof(uint32_t) * (p->n + 1));
    p->piece_begin = (uint32_t *)xrealloc(p->piece_begin, sizeof(uint32_t) * (p->n + 1));
    for (k = 0; k < 3; ++k) {
        p->pos[3 * i + k] = (float)(o[k] + 0.5 * u[k] + 0.5 * v[k]);
        p->nrm[3 * i + k] = (float)nrm[k];
    }
    p->area[i] = (float)area;
    /* piece */
    p->piece_count++;
    p->piece_vbegin = (uint32_t *)xrealloc(p->piece_vbegin, sizeof(uint32_t) * (p->piece_count + 1));
    p->piece_verts = (float *)xrealloc(p->piece_verts, 3 * sizeof(float) * (pv + 4));
    p->piece_nrm = (float *)xrealloc(p->piece_nrm, 3 * sizeof(float) * p->piece_count);
    p->piece_tri = (uint32_t *)xrealloc(p->piece_tri, sizeof(uint32_t) * p->piece_count);
    for (k = 0; k < 3; ++k) {
        p->piece_verts[3 * (pv + 0) + k] = (float)o[k];
        p->piece_verts[3 * (pv + 1) + k] = (float)(o[k] + u[k]);
        p->piece_verts[3 * (pv + 2) + k] = (float)(o[k] + u[k] + v[k]);
        p->piece_verts[3 * (pv + 3) + k] = (float)(o[k] + v[k]);
        p->piece_nrm[3 * (p->piece_count - 1) + k] = (float)nrm[k];
    }
    p->piece_tri[p->piece_count - 1] = i;
    p->piece_vbegin[p->piece_count] = pv + 4;
    p->piece_begin[i + 1] = p->piece_count;
    /* samples */
    p->sample_count += (uint32_t)(m * m);
    p->sample_pos = (float *)xrealloc(p->sample_pos, 3 * sizeof(float) * p->sample_count);
    p->sample_nrm = (float *)xrealloc(p->sample_nrm, 3 * sizeof(float) * p->sample_count);
    p->sample_area = (float *)xrealloc(p->sample_area, sizeof(float) * p->sample_count);
    for (a = 0; a < m; ++a)
        for (c = 0; c < m; ++c) {
            uint32_t s = s0 + (uint32_t)(a * m + c);
            double fu = (c + 0.5) / m, fv = (a + 0.5) / m;
            for (k = 0; k < 3; ++k) {
                p->sample_pos[3 * s + k] = (float)(o[k] + fu * u[k] + fv * v[k]);
                p->sample_nrm[3 * s + k] = (float)nrm[k];
            }
            p->sample_area[s] = (float)(area / (m * m));
        }
    p->sample_begin[i + 1] = p->sample_count;
    return i;
}

/* Like b_quad, but the patch's piece is two triangles, the second stored with reversed
 * winding (its piece normal still says where the front is), as a voxelizer may emit. */
static uint32_t b_quad_tris(builder *b, const double o[3], const double u[3], const double v[3], int m)
{
    rad__patches *p = &b->p;
    uint32_t i = b_quad(b, o, u, v, m), pv, k;
    float nrm[3];
    /* replace the quad piece (the last one) by two triangles */
    p->piece_count--;
    pv = p->piece_vbegin[p->piece_count];
    memcpy(nrm, p->piece_nrm + 3 * p->piece_count, sizeof nrm);
    p->piece_count += 2;
    p->piece_vbegin = (uint32_t *)xrealloc(p->piece_vbegin, sizeof(uint32_t) * (p->piece_count + 1));
    p->piece_verts = (float *)xrealloc(p->piece_verts, 3 * sizeof(float) * (pv + 6));
    p->piece_nrm = (float *)xrealloc(p->piece_nrm, 3 * sizeof(float) * p->piece_count);
    p->piece_tri = (uint32_t *)xrealloc(p->piece_tri, sizeof(uint32_t) * p->piece_count);
    for (k = 0; k < 3; ++k) {
        p->piece_verts[3 * (pv + 0) + k] = (float)o[k];
        p->piece_verts[3 * (pv + 1) + k] = (float)(o[k] + u[k]);
        p->piece_verts[3 * (pv + 2) + k] = (float)(o[k] + u[k] + v[k]);
        /* reversed: o+v, o+u+v, o */
        p->piece_verts[3 * (pv + 3) + k] = (float)(o[k] + v[k]);
        p->piece_verts[3 * (pv + 4) + k] = (float)(o[k] + u[k] + v[k]);
        p->piece_verts[3 * (pv + 5) + k] = (float)o[k];
        p->piece_nrm[3 * (p->piece_count - 2) + k] = nrm[k];
        p->piece_nrm[3 * (p->piece_count - 1) + k] = nrm[k];
    }
    p->piece_tri[p->piece_count - 2] = p->piece_tri[p->piece_count - 1] = i;
    p->piece_vbegin[p->piece_count - 1] = pv + 3;
    p->piece_vbegin[p->piece_count] = pv + 6;
    p->piece_begin[i + 1] = p->piece_count;
    return i;
}

/* One patch whose piece list is a g x g grid of triangle pairs (2 g^2 pieces), as a finely
 * meshed surface gives: beyond the Dunavant budget, so the near path uses the samples. */
static uint32_t b_quad_fine(builder *b, const double o[3], const double u[3], const double v[3], int m, int g)
{
    rad__patches *p = &b->p;
    uint32_t i = b_quad(b, o, u, v, m), pv, k, q;
    float nrm[3];
    int a, c;
    p->piece_count--;
    pv = p->piece_vbegin[p->piece_count];
    memcpy(nrm, p->piece_nrm + 3 * p->piece_count, sizeof nrm);
    q = p->piece_count;
    p->piece_count += (uint32_t)(2 * g * g);
    p->piece_vbegin = (uint32_t *)xrealloc(p->piece_vbegin, sizeof(uint32_t) * (p->piece_count + 1));
    p->piece_verts = (float *)xrealloc(p->piece_verts, 3 * sizeof(float) * (pv + 6 * g * g));
    p->piece_nrm = (float *)xrealloc(p->piece_nrm, 3 * sizeof(float) * p->piece_count);
    p->piece_tri = (uint32_t *)xrealloc(p->piece_tri, sizeof(uint32_t) * p->piece_count);
    for (a = 0; a < g; ++a)
        for (c = 0; c < g; ++c) {
            double c00[3], c10[3], c11[3], c01[3];
            const double *tv[6];
            int t;
            for (k = 0; k < 3; ++k) {
                c00[k] = o[k] + u[k] * c / g + v[k] * a / g;
                c10[k] = o[k] + u[k] * (c + 1) / g + v[k] * a / g;
                c11[k] = o[k] + u[k] * (c + 1) / g + v[k] * (a + 1) / g;
                c01[k] = o[k] + u[k] * c / g + v[k] * (a + 1) / g;
            }
            tv[0] = c00; tv[1] = c10; tv[2] = c11; tv[3] = c00; tv[4] = c11; tv[5] = c01;
            for (t = 0; t < 6; ++t)
                for (k = 0; k < 3; ++k) p->piece_verts[3 * (pv + t) + k] = (float)tv[t][k];
            for (t = 0; t < 2; ++t) {
                for (k = 0; k < 3; ++k) p->piece_nrm[3 * q + k] = nrm[k];
                p->piece_tri[q] = i;
                p->piece_vbegin[q + 1] = pv + 3 * (uint32_t)(t + 1);
                q++;
            }
            pv += 6;
        }
    p->piece_begin[i + 1] = p->piece_count;
    return i;
}

/* A parallelogram split into k x k patches. */
static void b_split(builder *b, const double o[3], const double u[3], const double v[3], int k, int m)
{
    int a, c, t;
    for (a = 0; a < k; ++a)
        for (c = 0; c < k; ++c) {
            double oo[3], uu[3], vv[3];
            for (t = 0; t < 3; ++t) {
                oo[t] = o[t] + u[t] * c / k + v[t] * a / k;
                uu[t] = u[t] / k;
                vv[t] = v[t] / k;
            }
            b_quad(b, oo, uu, vv, m);
        }
}

/* Inward-facing faces of the box [0,s]^3, each split k x k. */
static void b_box(builder *b, double s, int k, int m)
{
    static const double O[6][3] = {{0, 0, 0}, {1, 0, 0}, {0, 0, 0}, {0, 1, 0}, {0, 0, 0}, {0, 0, 1}};
    static const double U[6][3] = {{0, 1, 0}, {0, 0, 1}, {0, 0, 1}, {1, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    static const double V[6][3] = {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, {0, 1, 0}, {1, 0, 0}};
    int f, t;
    for (f = 0; f < 6; ++f) {
        double o[3], u[3], v[3];
        for (t = 0; t < 3; ++t) {
            o[t] = O[f][t] * s;
            u[t] = U[f][t] * s;
            v[t] = V[f][t] * s;
        }
        b_split(b, o, u, v, k, m);
    }
}

/* ------------------------------------------------------------ analytic references */
/* Parallel coaxial rectangles a x b at distance c. */
static double ref_parallel(double a, double b, double c)
{
    double X = a / c, Y = b / c, x1 = sqrt(1 + X * X), y1 = sqrt(1 + Y * Y);
    return 2.0 / (PI * X * Y) *
           (log(sqrt((1 + X * X) * (1 + Y * Y) / (1 + X * X + Y * Y))) + X * y1 * atan(X / y1) +
            Y * x1 * atan(Y / x1) - X * atan(X) - Y * atan(Y));
}

/* Perpendicular rectangles sharing an edge of length l; from the w-wide one to the h-high one. */
static double ref_perpendicular(double l, double w, double h)
{
    double H = h / l, W = w / l, HW = sqrt(H * H + W * W);
    double t1 = (1 + W * W) * (1 + H * H) / (1 + W * W + H * H);
    double t2 = W * W * (1 + W * W + H * H) / ((1 + W * W) * (W * W + H * H));
    double t3 = H * H * (1 + H * H + W * W) / ((1 + H * H) * (H * H + W * W));
    return 1.0 / (PI * W) *
           (W * atan(1 / W) + H * atan(1 / H) - HW * atan(1 / HW) +
            0.25 * (log(t1) + W * W * log(t2) + H * H * log(t3)));
}

/* Differential area parallel to an a x b rectangle, normal through one corner, distance c. */
static double ref_corner(double a, double b, double c)
{
    double A = a / c, B = b / c, a1 = sqrt(1 + A * A), b1 = sqrt(1 + B * B);
    return (A / a1 * atan(B / a1) + B / b1 * atan(A / b1)) / (2 * PI);
}

/* Brute-force midpoint quadrature of cos cos / (pi r^2) over the parallelogram o,u,v. */
static double brute_point_quad(const double x[3], const double nx[3], const double o[3],
                               const double u[3], const double v[3], int g)
{
    double nrm[3], area, sum = 0;
    int a, c, k;
    cross3(u, v, nrm);
    area = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (k = 0; k < 3; ++k) nrm[k] /= area;
    for (a = 0; a < g; ++a)
        for (c = 0; c < g; ++c) {
            double y[3], d[3], r2, cx, cy;
            for (k = 0; k < 3; ++k) {
                y[k] = o[k] + u[k] * (c + 0.5) / g + v[k] * (a + 0.5) / g;
                d[k] = y[k] - x[k];
            }
            r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            cx = (d[0] * nx[0] + d[1] * nx[1] + d[2] * nx[2]);
            cy = -(d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2]);
            if (cx > 0 && cy > 0) sum += cx * cy / (PI * r2 * r2);
        }
    return sum * area / ((double)g * g);
}

static void quad_verts(const double o[3], const double u[3], const double v[3], double *vt)
{
    int k;
    for (k = 0; k < 3; ++k) {
        vt[k] = o[k];
        vt[3 + k] = o[k] + u[k];
        vt[6 + k] = o[k] + u[k] + v[k];
        vt[9 + k] = o[k] + v[k];
    }
}

/* ------------------------------------------------------------ callbacks */
static void occlude_all(void *user, size_t count, const float *from, const float *to, uint8_t *blocked)
{
    size_t i;
    (void)user;
    (void)from;
    (void)to;
    for (i = 0; i < count; ++i) blocked[i] = 1;
}

/* Blocks segments crossing the plane z = zc inside the half x < xc (a half-plane screen). */
typedef struct half_screen {
    double zc, xc;
} half_screen;
static void occlude_half(void *user, size_t count, const float *from, const float *to, uint8_t *blocked)
{
    const half_screen *h = (const half_screen *)user;
    size_t i;
    for (i = 0; i < count; ++i) {
        const float *a = from + 3 * i, *b = to + 3 * i;
        double da = a[2] - h->zc, db = b[2] - h->zc;
        blocked[i] = 0;
        if ((da < 0 && db > 0) || (da > 0 && db < 0)) {
            double t = da / (da - db), x = a[0] + t * (b[0] - a[0]);
            blocked[i] = x < h->xc;
        }
    }
}

/* An axis-aligned box obstacle (slab test), standing in for a BVH in the speed test. */
typedef struct box_obstacle {
    double lo[3], hi[3];
} box_obstacle;
static void occlude_box(void *user, size_t count, const float *from, const float *to, uint8_t *blocked)
{
    const box_obstacle *bx = (const box_obstacle *)user;
    size_t i;
    for (i = 0; i < count; ++i) {
        double t0 = 1e-4, t1 = 1 - 1e-4;
        int k, hit = 1;
        for (k = 0; k < 3 && hit; ++k) {
            double o = from[3 * i + k], d = to[3 * i + k] - o;
            if (fabs(d) < 1e-30) {
                if (o < bx->lo[k] || o > bx->hi[k]) hit = 0;
            } else {
                double ta = (bx->lo[k] - o) / d, tb = (bx->hi[k] - o) / d;
                if (ta > tb) {
                    double t = ta;
                    ta = tb;
                    tb = t;
                }
                if (ta > t0) t0 = ta;
                if (tb < t1) t1 = tb;
                if (t0 > t1) hit = 0;
            }
        }
        blocked[i] = (uint8_t)hit;
    }
}

/* ------------------------------------------------------------ helpers */
static float *ff_run(const rad__patches *p, const rad_hooks *hooks, rad_visibility_callback vis,
                     uint64_t *rays, rad_result *res)
{
    rad__ff_desc d;
    float *F = (float *)malloc(sizeof(float) * (size_t)p->n * p->n + 1);
    memset(&d, 0, sizeof d);
    d.visibility = vis;
    d.rays_traced = rays;
    *res = rad__form_factors(hooks, p, &d, F);
    return F;
}

static rad_visibility_callback no_vis(void)
{
    rad_visibility_callback v;
    v.occluded = NULL;
    v.user = NULL;
    return v;
}

static double row_sum(const float *F, uint32_t n, uint32_t i)
{
    double s = 0;
    uint32_t j;
    for (j = 0; j < n; ++j) s += F[(size_t)i * n + j];
    return s;
}

/* ------------------------------------------------------------ point-to-polygon tests */
static void test_point_polygon(void)
{
    TEST_BEGIN("ff_point_polygon_closed_forms");
    {
        static const double ds[] = {0.25, 0.5, 1.0, 3.0, 20.0};
        double x[3] = {0, 0, 0}, nx[3] = {0, 0, -1}, vt[12];
        double o[3], u[3] = {1, 0, 0}, v[3] = {0, 1, 0};
        int t;
        double maxerr = 0;
        /* Coaxial square of side 1 below x, front facing up (towards x). */
        for (t = 0; t < 5; ++t) {
            double X, ref, f;
            o[0] = -0.5;
            o[1] = -0.5;
            o[2] = -ds[t];
            quad_verts(o, u, v, vt);
            X = 0.5 / ds[t];
            ref = 4.0 / PI * (X / sqrt(1 + X * X)) * atan(X / sqrt(1 + X * X));
            f = rad__ff_point_polygon(x, nx, vt, 4);
            CHECK_NEAR(f, ref, 1e-6);
            if (fabs(f - ref) > maxerr) maxerr = fabs(f - ref);
        }
        /* Corner rectangle 1 x 2 at distance 0.7. */
        {
            double ref = ref_corner(1.0, 2.0, 0.7), f;
            double o2[3] = {0, 0, -0.7}, u2[3] = {1, 0, 0}, v2[3] = {0, 2, 0};
            quad_verts(o2, u2, v2, vt);
            f = rad__ff_point_polygon(x, nx, vt, 4);
            CHECK_NEAR(f, ref, 1e-6);
            if (fabs(f - ref) > maxerr) maxerr = fabs(f - ref);
            printf("  corner rectangle: F = %.9f, closed form %.9f\n", f, ref);
        }
        /* Disk-like polygon: regular 4096-gon of the disk's area, F -> R^2 / (R^2 + d^2). */
        {
            enum { NG = 4096 };
            static double poly[3 * NG];
            double R = 0.8, d = 0.6, Rp, f, ref;
            int k;
            /* Circumradius giving the N-gon exactly the disk's area. */
            Rp = R * sqrt(2 * PI / (NG * sin(2 * PI / NG)));
            for (k = 0; k < NG; ++k) {
                poly[3 * k] = Rp * cos(2 * PI * k / NG);
                poly[3 * k + 1] = Rp * sin(2 * PI * k / NG);
                poly[3 * k + 2] = -d;
            }
            f = rad__ff_point_polygon(x, nx, poly, NG);
            ref = R * R / (R * R + d * d);
            CHECK_NEAR(f, ref, 1e-6);
            if (fabs(f - ref) > maxerr) maxerr = fabs(f - ref);
            printf("  4096-gon vs disk: F = %.9f, disk %.9f, err %.2e\n", f, ref, fabs(f - ref));
        }
        printf("  closed forms: max abs error %.3e (tolerance 1e-6)\n", maxerr);
    }
    TEST_END();

    TEST_BEGIN("ff_point_polygon_clipped_vs_quadrature");
    {
        /* Receiver tilted so that the tangent plane cuts the square; and a perpendicular one. */
        double o[3] = {-0.5, -0.5, -0.4}, u[3] = {1, 0, 0}, v[3] = {0, 1, 0}, vt[12];
        double x[3] = {0.1, 0.2, 0}, nx[3] = {0.6, 0, -0.8};
        double f, ref;
        quad_verts(o, u, v, vt);
        f = rad__ff_point_polygon(x, nx, vt, 4);
        ref = brute_point_quad(x, nx, o, u, v, 2000);
        CHECK_NEAR(f, ref, 2e-6);
        printf("  tilted receiver (clipped): F = %.8f, quadrature %.8f, err %.2e\n", f, ref, fabs(f - ref));
        {
            double x2[3] = {0.3, 0.0, 0.25}, n2[3] = {0, 1, 0};
            /* square in the plane y = 0.5 facing -y (towards x2): u x v = -y */
            double o2[3] = {0, 0.5, 0}, uu[3] = {1, 0, 0}, vv[3] = {0, 0, 1};
            quad_verts(o2, uu, vv, vt);
            f = rad__ff_point_polygon(x2, n2, vt, 4);
            ref = brute_point_quad(x2, n2, o2, uu, vv, 2000);
            CHECK_NEAR(f, ref, 2e-6);
            printf("  parallel offset: F = %.8f, quadrature %.8f, err %.2e\n", f, ref, fabs(f - ref));
        }
        {
            /* Receiver on the floor z = 0 facing up, square in the plane x = 0 (facing +x),
             * rising from the floor: the perpendicular corner configuration. */
            double x3[3] = {0.3, 0.5, 0}, n3[3] = {0, 0, 1};
            double o3[3] = {0, 0, 0}, u3[3] = {0, 1, 0}, v3[3] = {0, 0, 1};
            double o4[3] = {0, 0, -0.5}; /* same, extending below the floor: clipped */
            double v4[3] = {0, 0, 1.5};
            quad_verts(o3, u3, v3, vt);
            f = rad__ff_point_polygon(x3, n3, vt, 4);
            ref = brute_point_quad(x3, n3, o3, u3, v3, 2000);
            CHECK_NEAR(f, ref, 2e-6);
            printf("  perpendicular: F = %.8f, quadrature %.8f, err %.2e\n", f, ref, fabs(f - ref));
            quad_verts(o4, u3, v4, vt);
            f = rad__ff_point_polygon(x3, n3, vt, 4);
            CHECK_NEAR(f, ref, 2e-6); /* the part below the floor must not count */
            printf("  perpendicular, crossing the floor (clipped): F = %.8f, expected %.8f\n", f, ref);
        }
    }
    TEST_END();

    TEST_BEGIN("ff_point_polygon_degenerate");
    {
        double o[3] = {0, 0, 0}, u[3] = {1, 0, 0}, v[3] = {0, 1, 0}, vt[12], rv[12];
        double nx[3] = {0, 0, 1}, f;
        int k;
        quad_verts(o, u, v, vt);
        /* coplanar: receiver inside, outside, on an edge */
        {
            double xa[3] = {0.5, 0.5, 0}, xb[3] = {2, 0.5, 0}, xc[3] = {1, 0.5, 0};
            CHECK(rad__ff_point_polygon(xa, nx, vt, 4) == 0.0, "coplanar inside");
            CHECK(rad__ff_point_polygon(xb, nx, vt, 4) == 0.0, "coplanar outside");
            CHECK(rad__ff_point_polygon(xc, nx, vt, 4) == 0.0, "coplanar on edge");
        }
        /* behind the polygon */
        {
            double xa[3] = {0.5, 0.5, -1}, up[3] = {0, 0, 1};
            CHECK(rad__ff_point_polygon(xa, up, vt, 4) == 0.0, "behind");
        }
        /* polygon entirely below the receiver's tangent plane */
        {
            double xa[3] = {0.5, 0.5, 1}, up[3] = {0, 0, 1};
            CHECK(rad__ff_point_polygon(xa, up, vt, 4) == 0.0, "below the tangent plane");
        }
        /* receiver on the polygon's edge line, perpendicular (edge sharing): finite */
        {
            /* the polygon is the floor square (z = 0, facing +z); the receiver sits on a
             * wall y = 0 facing +y, at the floor's edge (the shared edge) */
            double xa[3] = {0.5, 0, 0}, n2[3] = {0, 1, 0}, xs[3];
            f = rad__ff_point_polygon(xa, n2, vt, 4);
            CHECK(f >= 0.0 && f <= 1.0 && f == f, "on the shared edge: %g", f);
            printf("  receiver on the shared edge: F = %g\n", f);
            xs[0] = 0.5;
            xs[1] = 0;
            xs[2] = 1e-4;
            f = rad__ff_point_polygon(xs, n2, vt, 4);
            CHECK(f > 0.4 && f <= 0.5, "1e-4 from the shared edge: %g", f);
            printf("  receiver 1e-4 from the shared edge: F = %.9f (tends to just under 1/2)\n", f);
            xs[2] = 1e-9; /* below the float-noise tolerance: counts as on the plane */
            f = rad__ff_point_polygon(xs, n2, vt, 4);
            CHECK(f >= 0.0 && f <= 0.5 && f == f, "1e-9 from the shared edge: %g", f);
        }
        /* reversed winding: the front faces away */
        for (k = 0; k < 4; ++k) memcpy(rv + 3 * k, vt + 3 * (3 - k), 3 * sizeof(double));
        {
            double xa[3] = {0.5, 0.5, 1}, dn[3] = {0, 0, -1};
            f = rad__ff_point_polygon(xa, dn, vt, 4);
            CHECK(f > 0.1, "front: %g", f);
            CHECK(rad__ff_point_polygon(xa, dn, rv, 4) == 0.0, "reversed winding");
            CHECK(rad__ff_point_polygon(xa, dn, vt, 2) == 0.0, "2 vertices");
            CHECK(rad__ff_point_polygon(NULL, dn, vt, 4) == 0.0, "NULL");
            {
                double big[3] = {0, 0, -3}; /* non-unit receiver normal is normalised */
                CHECK_NEAR(rad__ff_point_polygon(xa, big, vt, 4), f, 1e-12);
            }
        }
    }
    TEST_END();
}

/* ------------------------------------------------------------ patch-level tests */
static void test_analytic_pairs(void)
{
    static const int ms[] = {4, 8};
    int t;
    TEST_BEGIN("ff_parallel_unit_squares");
    for (t = 0; t < 2; ++t) {
        builder b;
        double o1[3] = {0, 0, 0}, u1[3] = {1, 0, 0}, v1[3] = {0, 1, 0};
        double o2[3] = {0, 0, 1}, u2[3] = {0, 1, 0}, v2[3] = {1, 0, 0};
        double ref = ref_parallel(1, 1, 1), f12, f21;
        rad_result r;
        float *F;
        b_init(&b);
        b_quad(&b, o1, u1, v1, ms[t]);
        b_quad(&b, o2, u2, v2, ms[t]);
        F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        f12 = F[1];
        f21 = F[2];
        printf("  %dx%d samples: F12 = %.6f F21 = %.6f, analytic %.6f, rel err %.3f%%\n", ms[t], ms[t], f12,
               f21, ref, 100 * fabs(f12 - ref) / ref);
        CHECK_REL(f12, ref, 0.01);
        CHECK_REL(f12, ref, 0.001); /* the near path's quadrature does much better than 1% */
        CHECK_NEAR(ref, 0.19982, 1e-5);
        free(F);
        b_free(&b);
    }
    TEST_END();

    TEST_BEGIN("ff_perpendicular_unit_squares");
    for (t = 0; t < 2; ++t) {
        builder b;
        double o1[3] = {0, 0, 0}, u1[3] = {1, 0, 0}, v1[3] = {0, 1, 0}; /* floor, +z */
        double o2[3] = {0, 0, 0}, u2[3] = {0, 1, 0}, v2[3] = {0, 0, 1}; /* wall x = 0, +x */
        double ref = ref_perpendicular(1, 1, 1), f12;
        rad_result r;
        float *F;
        b_init(&b);
        b_quad(&b, o1, u1, v1, ms[t]);
        b_quad(&b, o2, u2, v2, ms[t]);
        F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        f12 = F[1];
        printf("  %dx%d samples: F12 = %.6f F21 = %.6f, analytic %.6f, rel err %.3f%%\n", ms[t], ms[t], f12,
               F[2], ref, 100 * fabs(f12 - ref) / ref);
        CHECK_REL(f12, ref, 0.01);
        CHECK_REL(f12, ref, 0.001);
        CHECK_NEAR(ref, 0.20004, 1e-5);
        free(F);
        b_free(&b);
    }
    TEST_END();

    /* Small patches at growing distances: near, mid (clusters) and far (centroid) kernels. */
    TEST_BEGIN("ff_kernels_vs_analytic");
    {
        static const double dist[] = {0.25, 0.5, 0.7, 1.0, 1.6, 3.0};
        int k;
        for (k = 0; k < 6; ++k) {
            builder b;
            double o1[3] = {0, 0, 0}, u1[3] = {0.1, 0, 0}, v1[3] = {0, 0.1, 0};
            double o2[3] = {0, 0, 0}, u2[3] = {0, 0.1, 0}, v2[3] = {0.1, 0, 0};
            double ref = ref_parallel(0.1, 0.1, dist[k]), err;
            rad_result r;
            float *F;
            const char *kind = dist[k] < 0.6 ? "near" : dist[k] < 1.6 ? "mid" : "far";
            o2[2] = dist[k];
            b_init(&b);
            b_quad(&b, o1, u1, v1, 4);
            b_quad(&b, o2, u2, v2, 4);
            F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
            CHECK_RESULT(r, RAD_OK);
            err = fabs(F[1] - ref) / ref;
            printf("  parallel 0.1 squares at %.2f (%s): F = %.7f analytic %.7f rel err %.3f%%\n", dist[k],
                   kind, F[1], ref, 100 * err);
            CHECK(err < 0.01, "rel err %g at distance %g", err, dist[k]);
            free(F);
            b_free(&b);
        }
        /* perpendicular small squares, offset so that they are mid/far */
        for (k = 0; k < 4; ++k) {
            builder b, rb;
            double g = 0.1 * (1 + 3 * k);
            double o1[3] = {0, 0, 0}, u1[3] = {0.1, 0, 0}, v1[3] = {0, 0.1, 0};
            double o2[3], u2[3] = {0, 0.1, 0}, v2[3] = {0, 0, 0.1};
            rad_result r;
            float *F, *R;
            o2[0] = -g;
            o2[1] = 0;
            o2[2] = g;
            b_init(&b);
            b_quad(&b, o1, u1, v1, 4);
            b_quad(&b, o2, u2, v2, 4);
            /* reference: the same pair with 16x16 samples (all through the exact near path
             * when close, else cross-checked by quadrature below) */
            b_init(&rb);
            b_quad(&rb, o1, u1, v1, 16);
            b_quad(&rb, o2, u2, v2, 16);
            F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
            R = ff_run(&rb.p, NULL, no_vis(), NULL, &r);
            {
                /* independent reference: 4-D midpoint quadrature (24^4 points) */
                double ref = 0, h = 0.1 / 24;
                int a1, a2, b1, b2;
                for (a1 = 0; a1 < 24; ++a1)
                    for (a2 = 0; a2 < 24; ++a2)
                        for (b1 = 0; b1 < 24; ++b1)
                            for (b2 = 0; b2 < 24; ++b2) {
                                double x0 = (a1 + 0.5) * h, x1 = (a2 + 0.5) * h;
                                double y0 = -g, y1 = (b1 + 0.5) * h, y2 = g + (b2 + 0.5) * h;
                                double d0 = y0 - x0, d1 = y1 - x1, d2 = y2, r2 = d0 * d0 + d1 * d1 + d2 * d2;
                                double cx = d2, cy = -d0;
                                if (cx > 0 && cy > 0) ref += cx * cy / (PI * r2 * r2) * h * h * h * h;
                            }
                ref /= 0.01;
                printf("  perpendicular 0.1 squares, gap %.2f: F = %.7f, quadrature %.7f, rel err %.3f%%"
                       " (16x16-sample run %.7f)\n",
                       g, F[1], ref, 100 * fabs(F[1] - ref) / ref, R[1]);
                CHECK(fabs(F[1] - ref) < 0.01 * ref, "perpendicular gap %g", g);
            }
            free(F);
            free(R);
            b_free(&b);
            b_free(&rb);
        }
    }
    TEST_END();
}

static void test_pieces_and_samples(void)
{
    TEST_BEGIN("ff_multi_piece_and_sampleless_patches");
    {
        builder b1, b2, b3;
        double o1[3] = {0, 0, 0}, u1[3] = {1, 0, 0}, v1[3] = {0, 1, 0};
        double o2[3] = {0, 0, 0}, u2[3] = {0, 1, 0}, v2[3] = {0, 0, 1};
        rad_result r;
        float *F1, *F2, *F3;
        double ref = ref_perpendicular(1, 1, 1);
        b_init(&b1);
        b_quad(&b1, o1, u1, v1, 8);
        b_quad(&b1, o2, u2, v2, 8);
        b_init(&b2);
        b_quad_tris(&b2, o1, u1, v1, 8);
        b_quad_tris(&b2, o2, u2, v2, 8);
        F1 = ff_run(&b1.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        F2 = ff_run(&b2.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        printf("  perpendicular squares: 1 quad piece F = %.6f, 2 triangle pieces (one reversed) F = %.6f,"
               " analytic %.6f\n",
               F1[1], F2[1], ref);
        CHECK_NEAR(F2[1], F1[1], 1e-6);
        /* finely meshed patches: the near path falls back to the 8 x 8 sample midpoints */
        {
            builder bf;
            float *FF;
            b_init(&bf);
            b_quad_fine(&bf, o1, u1, v1, 8, 4);
            b_quad_fine(&bf, o2, u2, v2, 8, 4);
            FF = ff_run(&bf.p, NULL, no_vis(), NULL, &r);
            CHECK_RESULT(r, RAD_OK);
            printf("  32 triangle pieces per patch (sample quadrature): F = %.6f, rel err %.3f%%\n", FF[1],
                   100 * fabs(FF[1] - ref) / ref);
            CHECK_REL(FF[1], ref, 0.01);
            free(FF);
            b_free(&bf);
        }
        /* a patch without samples falls back to its centroid */
        b_init(&b3);
        b_quad(&b3, o1, u1, v1, 8);
        b_quad(&b3, o2, u2, v2, 1);
        b3.p.sample_count -= 1;
        b3.p.sample_begin[2] = b3.p.sample_count;
        F3 = ff_run(&b3.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        printf("  second patch without samples (its centroid stands in for rays): F12 = %.6f\n", F3[1]);
        CHECK_REL(F3[1], ref, 0.001);
        CHECK_REL(b3.p.area[0] * F3[1], b3.p.area[1] * F3[2], 1e-6);
        free(F1);
        free(F2);
        free(F3);
        b_free(&b1);
        b_free(&b2);
        b_free(&b3);
    }
    TEST_END();
}

static void test_reciprocity(void)
{
    TEST_BEGIN("ff_reciprocity");
    {
        builder b;
        double o[3], u[3], v[3];
        rad_result r;
        float *F;
        uint32_t i, j, n, pairs = 0;
        double worst = 0;
        half_screen hs = {0.5, 0.3};
        rad_visibility_callback vis;
        b_init(&b);
        /* floor of 4x4 patches, an unequal wall, a small tilted panel, a far ceiling tile */
        o[0] = 0; o[1] = 0; o[2] = 0; u[0] = 1; u[1] = 0; u[2] = 0; v[0] = 0; v[1] = 1; v[2] = 0;
        b_split(&b, o, u, v, 4, 3);
        o[0] = 0; o[1] = 0; o[2] = 0; u[0] = 0; u[1] = 1; u[2] = 0; v[0] = 0; v[1] = 0; v[2] = 0.6;
        b_split(&b, o, u, v, 2, 5);
        o[0] = 0.3; o[1] = 0.4; o[2] = 0.8; u[0] = 0.2; u[1] = 0; u[2] = 0.05; v[0] = 0; v[1] = 0.15; v[2] = 0;
        {
            double t[3];
            t[0] = u[0]; t[1] = u[1]; t[2] = u[2];
            u[0] = v[0]; u[1] = v[1]; u[2] = v[2];
            v[0] = t[0]; v[1] = t[1]; v[2] = t[2];
        }
        b_quad(&b, o, u, v, 2);
        o[0] = 0.5; o[1] = 0.5; o[2] = 4; u[0] = 0; u[1] = 0.3; u[2] = 0; v[0] = 0.3; v[1] = 0; v[2] = 0;
        b_quad(&b, o, u, v, 4);
        n = b.p.n;
        vis.occluded = occlude_half;
        vis.user = &hs;
        F = ff_run(&b.p, NULL, vis, NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                double a = (double)b.p.area[i] * F[i * n + j], c = (double)b.p.area[j] * F[j * n + i];
                if (a == 0 && c == 0) continue;
                pairs++;
                if (fabs(a - c) / fabs(c) > worst) worst = fabs(a - c) / fabs(c);
            }
        CHECK(worst <= 1e-6, "worst relative reciprocity error %g", worst);
        CHECK(pairs > 100, "only %u nonzero pairs", pairs);
        printf("  %u patches, %u nonzero ordered pairs, worst |A_i F_ij - A_j F_ji| / (A_j F_ji) = %.2e\n", n,
               pairs, worst);
        free(F);
        b_free(&b);
    }
    TEST_END();
}

static void test_closed_box(void)
{
    static const int ks[] = {2, 3, 5};
    static const int mm[] = {8, 6, 6};
    int t;
    TEST_BEGIN("ff_closed_box_rows");
    for (t = 0; t < 3; ++t) {
        builder b;
        rad_result r;
        float *F;
        uint32_t i, j, n, k = (uint32_t)ks[t], per;
        double maxdev = 0, minsum = 2, maxsum = 0;
        int diag_ok = 1, coplanar_ok = 1;
        clock_t c0;
        b_init(&b);
        b_box(&b, 1.0, ks[t], mm[t]);
        n = b.p.n;
        per = k * k;
        c0 = clock();
        F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        for (i = 0; i < n; ++i) {
            double s = row_sum(F, n, i);
            if (fabs(s - 1) > maxdev) maxdev = fabs(s - 1);
            if (s < minsum) minsum = s;
            if (s > maxsum) maxsum = s;
            if (F[i * n + i] != 0.0f) diag_ok = 0;
            for (j = 0; j < n; ++j)
                if (i / per == j / per && F[i * n + j] != 0.0f) coplanar_ok = 0;
        }
        printf("  cube %ux%u per face (%u patches, %dx%d samples): row sums in [%.6f, %.6f], max |sum-1| = %.2e"
               " (%.3fs)\n",
               k, k, n, mm[t], mm[t], minsum, maxsum, maxdev, (double)(clock() - c0) / CLOCKS_PER_SEC);
        CHECK(maxdev <= 1e-3, "cube %u: max |row sum - 1| = %g", k, maxdev);
        CHECK(maxsum <= 1.0 + 1e-6, "row sum above 1: %g", maxsum);
        CHECK(diag_ok, "F_ii != 0");
        CHECK(coplanar_ok, "coplanar patches with F != 0");
        free(F);
        b_free(&b);
    }
    TEST_END();

    /* Rows with the production sample count (4x4): report, and require <= 1 always. */
    TEST_BEGIN("ff_closed_box_rows_16_samples");
    {
        builder b;
        rad_result r;
        float *F;
        uint32_t i, n;
        double maxdev = 0, maxsum = 0, minsum = 2;
        b_init(&b);
        b_box(&b, 1.0, 6, 4);
        n = b.p.n;
        F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        for (i = 0; i < n; ++i) {
            double s = row_sum(F, n, i);
            if (fabs(s - 1) > maxdev) maxdev = fabs(s - 1);
            if (s > maxsum) maxsum = s;
            if (s < minsum) minsum = s;
        }
        printf("  cube 6x6 per face, 4x4 samples: row sums in [%.5f, %.5f], max |sum-1| = %.2e\n", minsum, maxsum,
               maxdev);
        CHECK(maxsum <= 1.0 + 1e-6, "row sum above 1: %g", maxsum);
        CHECK(maxdev <= 0.01, "max |row sum - 1| = %g", maxdev);
        free(F);
        b_free(&b);
    }
    TEST_END();
}

static void test_visibility(void)
{
    TEST_BEGIN("ff_occlude_all");
    {
        builder b;
        rad_result r;
        float *F;
        uint64_t rays = 0;
        uint32_t i, n;
        int zero = 1;
        rad_visibility_callback vis;
        vis.occluded = occlude_all;
        vis.user = NULL;
        b_init(&b);
        b_box(&b, 1.0, 4, 3);
        n = b.p.n;
        F = ff_run(&b.p, NULL, vis, &rays, &r);
        CHECK_RESULT(r, RAD_OK);
        for (i = 0; i < n * n; ++i)
            if (F[i] != 0.0f) zero = 0;
        CHECK(zero, "F not all zero");
        CHECK(rays > 0, "no rays counted");
        printf("  all blocked: F == 0 everywhere, %llu rays\n", (unsigned long long)rays);
        free(F);
        b_free(&b);
    }
    TEST_END();

    TEST_BEGIN("ff_half_blocked");
    {
        builder b;
        double o1[3] = {0, 0, 0}, u1[3] = {1, 0, 0}, v1[3] = {0, 1, 0};
        double o2[3] = {0, 0, 1}, u2[3] = {0, 1, 0}, v2[3] = {1, 0, 0};
        half_screen hs = {0.5, 0.5};
        rad_visibility_callback vis;
        rad_result r;
        float *F0, *F1;
        double ratio;
        vis.occluded = occlude_half;
        vis.user = &hs;
        b_init(&b);
        b_quad(&b, o1, u1, v1, 8);
        b_quad(&b, o2, u2, v2, 8);
        F0 = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        F1 = ff_run(&b.p, NULL, vis, NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        ratio = F1[1] / F0[1];
        /* The screen covers x < 0.5 at mid-height: by symmetry exactly half of the exchange. */
        printf("  near pair, half screen: F = %.5f -> %.5f, ratio %.3f (expected 0.5)\n", F0[1], F1[1], ratio);
        CHECK(fabs(ratio - 0.5) < 0.1, "ratio %g", ratio);
        free(F0);
        free(F1);
        b_free(&b);
    }
    {
        /* Many mid/far pairs: two 8x8 tiled plates at distance 1, screen over half. */
        builder b;
        double o1[3] = {0, 0, 0}, u1[3] = {1, 0, 0}, v1[3] = {0, 1, 0};
        double o2[3] = {0, 0, 1}, u2[3] = {0, 1, 0}, v2[3] = {1, 0, 0};
        half_screen hs = {0.5, 0.5};
        rad_visibility_callback vis;
        rad_result r;
        float *F0, *F1;
        double k0 = 0, k1 = 0;
        uint32_t i, j, n;
        vis.occluded = occlude_half;
        vis.user = &hs;
        b_init(&b);
        b_split(&b, o1, u1, v1, 8, 4);
        b_split(&b, o2, u2, v2, 8, 4);
        n = b.p.n;
        F0 = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        F1 = ff_run(&b.p, NULL, vis, NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        for (i = 0; i < 64; ++i)
            for (j = 64; j < n; ++j) {
                k0 += b.p.area[i] * F0[i * n + j];
                k1 += b.p.area[i] * F1[i * n + j];
            }
        printf("  64x64 tiles, half screen: plate-to-plate F = %.5f -> %.5f, ratio %.3f (expected 0.5;"
               " unoccluded analytic %.5f)\n",
               k0, k1, k1 / k0, ref_parallel(1, 1, 1));
        CHECK(fabs(k1 / k0 - 0.5) < 0.05, "ratio %g", k1 / k0);
        CHECK_REL(k0, ref_parallel(1, 1, 1), 0.01);
        free(F0);
        free(F1);
        b_free(&b);
    }
    TEST_END();
}

/* ------------------------------------------------------------ with the real voxelizer */
/* Axis-aligned boxes as one scene: box 0 a room (faces inward; its top face only with lid),
 * the others solid blocks (faces outward). */
static rad_scene *boxes_scene(uint32_t nb, const double (*lo)[3], const double (*hi)[3], int lid)
{
    rad_material mat = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}};
    rad_test_geo g;
    rad_scene *sc;
    uint32_t b;
    memset(&g, 0, sizeof g);
    for (b = 0; b < nb; ++b) /* the room's top is the face of axis z at hi: bit 2 * 2 + 1 */
        rad_test_geo_box_faces(&g, lo[b], hi[b], b == 0, b == 0 && !lid ? RAD_TEST_BOX_ALL & ~(1u << 5) : RAD_TEST_BOX_ALL,
                               0);
    sc = rad_test_geo_scene(&g, &mat, 1, NULL, NULL);
    rad_test_geo_free(&g);
    return sc;
}

/* The box [0,1]^3 seen from inside (12 triangles), optionally with a solid block inside. */
static void test_voxelized(void)
{
    static const double lo[2][3] = {{0, 0, 0}, {0.3, 0.3, 0.0}}, hi[2][3] = {{1, 1, 1}, {0.6, 0.6, 0.5}};
    int pass;
    for (pass = 0; pass < 2; ++pass) {
        rad_scene *sc;
        rad__patches p;
        rad__voxelize_desc vd;
        rad__ff_desc fd;
        uint32_t i, j, n;
        float *F;
        uint64_t rays = 0;
        double minsum = 2, maxsum = 0, worst = 0;
        int diag = 1;
        uint32_t closed_rows = 0;
        rad_result r;
        TEST_BEGIN(pass ? "ff_voxelized_box_with_block" : "ff_voxelized_closed_box");
        /* box 0: the room (faces inward); box 1: a block on the floor (faces outward) */
        sc = boxes_scene(pass ? 2u : 1u, lo, hi, 1);
        memset(&vd, 0, sizeof vd);
        vd.target_patches = 600;
        vd.samples_per_patch = 16;
        memset(&p, 0, sizeof p);
        CHECK(sc != NULL, "scene");
        r = sc ? rad__voxelize(sc, &vd, &p) : RAD_ERROR_INVALID_ARGUMENT;
        CHECK_RESULT(r, RAD_OK);
        if (r != RAD_OK) {
            if (sc) rad_scene_destroy(sc);
            TEST_END();
            continue;
        }
        n = p.n;
        F = (float *)malloc(sizeof(float) * (size_t)n * n);
        memset(&fd, 0, sizeof fd);
        fd.visibility.occluded = rad__bvh_segments_occluded;
        fd.visibility.user = sc->bvh;
        fd.rays_traced = &rays;
        CHECK_RESULT(rad__form_factors(NULL, &p, &fd, F), RAD_OK);
        for (i = 0; i < n; ++i) {
            double s = 0;
            for (j = 0; j < n; ++j) {
                double a = (double)p.area[i] * F[(size_t)i * n + j], c = (double)p.area[j] * F[(size_t)j * n + i];
                s += F[(size_t)i * n + j];
                if (a > 0 && fabs(a - c) / a > worst) worst = fabs(a - c) / a;
            }
            if (F[(size_t)i * n + i] != 0.0f) diag = 0;
            if (s < minsum) minsum = s;
            if (s > maxsum) maxsum = s;
            if (fabs(s - 1) <= 2e-3) closed_rows++;
        }
        printf("  %u voxel patches (%u samples, %u pieces), BVH visibility, %llu rays: row sums in [%.5f, %.5f],"
               " %u rows within 2e-3 of 1, reciprocity %.1e\n",
               n, p.sample_count, p.piece_count, (unsigned long long)rays, minsum, maxsum, closed_rows, worst);
        CHECK(maxsum <= 1.0 + 1e-6, "row sum %g", maxsum);
        if (!pass) CHECK(minsum >= 1.0 - 2e-3, "closed room row sum %g", minsum);
        CHECK(worst <= 1e-6, "reciprocity %g", worst);
        CHECK(diag, "F_ii != 0");
        free(F);
        rad__patches_free(NULL, &p);
        rad_scene_destroy(sc);
        TEST_END();
    }
}

/* ------------------------------------------------------------ hooks, errors */
typedef struct count_alloc {
    long allocs, frees, fail_at;
} count_alloc;
static void *ca_alloc(size_t size, void *user)
{
    count_alloc *c = (count_alloc *)user;
    if (c->fail_at >= 0 && c->allocs >= c->fail_at) return NULL;
    c->allocs++;
    return malloc(size);
}
static void ca_free(void *p, void *user)
{
    count_alloc *c = (count_alloc *)user;
    if (p) c->frees++;
    free(p);
}

typedef struct prog_state {
    int calls, cancel_at, bad;
    double last;
} prog_state;
static int prog_fn(const char *stage, double f, void *user)
{
    prog_state *ps = (prog_state *)user;
    if (strcmp(stage, "form_factors") != 0) ps->bad = 1;
    if (f < ps->last || f > 1) ps->bad = 1;
    ps->last = f;
    ps->calls++;
    return ps->cancel_at >= 0 && ps->calls > ps->cancel_at;
}

/* Fails each allocation of rad__form_factors in turn (the k-th of up to 64) until a run
 * succeeds; returns the number of failure points, *k_out the run that succeeded (64: none),
 * and flags a leak or a code other than RAD_ERROR_OUT_OF_MEMORY. */
static long ff_fail_each_alloc(const rad__patches *p, const rad__ff_desc *d, float *F, int *leaks,
                               int *wrong, long *k_out)
{
    rad_hooks h;
    count_alloc ca;
    long k, failures = 0;
    *leaks = *wrong = 0;
    memset(&h, 0, sizeof h);
    h.allocator.alloc = ca_alloc;
    h.allocator.free = ca_free;
    h.allocator.user = &ca;
    for (k = 0; k < 64; ++k) {
        rad_result r;
        ca.allocs = ca.frees = 0;
        ca.fail_at = k;
        r = rad__form_factors(&h, p, d, F);
        if (ca.allocs != ca.frees) *leaks = 1;
        if (r == RAD_OK) break;
        if (r != RAD_ERROR_OUT_OF_MEMORY) *wrong = 1;
        failures++;
    }
    *k_out = k;
    return failures;
}

static void test_hooks(void)
{
    builder b;
    b_init(&b);
    b_box(&b, 1.0, 12, 2); /* 864 patches: several parallel blocks */

    TEST_BEGIN("ff_threads_identical");
    {
        rad_hooks h;
        int threads = 4;
        rad_result r1, r2;
        float *F1, *F2;
        uint64_t ray1 = 0, ray2 = 0;
        box_obstacle bx = {{0.3, 0.3, 0.3}, {0.6, 0.6, 0.6}};
        rad_visibility_callback vis;
        vis.occluded = occlude_box;
        vis.user = &bx;
        memset(&h, 0, sizeof h);
        rad_threads_hooks(&h, &threads);
        F1 = ff_run(&b.p, NULL, vis, &ray1, &r1);
        F2 = ff_run(&b.p, &h, vis, &ray2, &r2);
        CHECK_RESULT(r1, RAD_OK);
        CHECK_RESULT(r2, RAD_OK);
        CHECK(memcmp(F1, F2, sizeof(float) * b.p.n * b.p.n) == 0, "threaded F differs");
        CHECK(ray1 == ray2 && ray1 > 0, "rays %llu vs %llu", (unsigned long long)ray1, (unsigned long long)ray2);
        free(F1);
        free(F2);
    }
    TEST_END();

    TEST_BEGIN("ff_progress_cancel");
    {
        rad__ff_desc d;
        prog_state ps = {0, -1, 0, 0.0};
        float *F = (float *)malloc(sizeof(float) * b.p.n * b.p.n);
        memset(&d, 0, sizeof d);
        d.progress = prog_fn;
        d.progress_user = &ps;
        CHECK_RESULT(rad__form_factors(NULL, &b.p, &d, F), RAD_OK);
        CHECK(ps.calls >= 3 && !ps.bad && ps.last == 1.0, "calls %d bad %d last %g", ps.calls, ps.bad, ps.last);
        ps.calls = 0;
        ps.cancel_at = 2;
        ps.last = 0;
        CHECK_RESULT(rad__form_factors(NULL, &b.p, &d, F), RAD_ERROR_CANCELLED);
        ps.calls = 0;
        ps.cancel_at = 0;
        ps.last = 0;
        CHECK_RESULT(rad__form_factors(NULL, &b.p, &d, F), RAD_ERROR_CANCELLED);
        free(F);
    }
    TEST_END();

    TEST_BEGIN("ff_out_of_memory");
    {
        rad__ff_desc d;
        float *F = (float *)malloc(sizeof(float) * b.p.n * b.p.n);
        long k, failures;
        int leaks, wrong;
        memset(&d, 0, sizeof d);
        failures = ff_fail_each_alloc(&b.p, &d, F, &leaks, &wrong, &k);
        CHECK(!leaks, "leak on an error path");
        CHECK(!wrong, "wrong error code");
        CHECK(failures >= 5 && k < 64, "failures %ld", failures);
        printf("  %ld allocation failure points, all freed\n", failures);
        free(F);
    }
    TEST_END();

    TEST_BEGIN("ff_invalid_arguments");
    {
        float F[4];
        rad__patches empty;
        uint32_t saved;
        memset(&empty, 0, sizeof empty);
        CHECK_RESULT(rad__form_factors(NULL, NULL, NULL, F), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad__form_factors(NULL, &b.p, NULL, NULL), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad__form_factors(NULL, &empty, NULL, F), RAD_OK);
        saved = b.p.sample_begin[b.p.n];
        b.p.sample_begin[b.p.n] = saved + 1;
        CHECK_RESULT(rad__form_factors(NULL, &b.p, NULL, F), RAD_ERROR_INVALID_ARGUMENT);
        b.p.sample_begin[b.p.n] = saved;
        {
            float a0 = b.p.area[3];
            volatile float zero = 0.0f;
            b.p.area[3] = zero / zero; /* NaN */
            CHECK_RESULT(rad__form_factors(NULL, &b.p, NULL, F), RAD_ERROR_NONFINITE);
            b.p.area[3] = a0;
        }
    }
    TEST_END();
    b_free(&b);
}

/* ------------------------------------------------------------ row balancing (rad/balance.c) */
/* A room [0,1]^3 (faces inward; lid optional) and, optionally, 27 small cubes (faces outward). */
static rad_scene *bal_scene(int lid, int clutter)
{
    double lo[28][3], hi[28][3];
    uint32_t nb = clutter ? 28 : 1, b;
    int k;
    for (b = 0; b < nb; ++b) {
        double c[3] = {0.5, 0.5, 0.5}, e = 0.5;
        if (b) {
            c[0] = 0.25 * (1 + (b - 1) % 3);
            c[1] = 0.25 * (1 + (b - 1) / 3 % 3);
            c[2] = 0.25 * (1 + (b - 1) / 9);
            e = 0.045;
        }
        for (k = 0; k < 3; ++k) {
            lo[b][k] = c[k] - e;
            hi[b][k] = c[k] + e;
        }
    }
    return boxes_scene(nb, (const double (*)[3])lo, (const double (*)[3])hi, lid);
}

typedef struct bal_rows {
    double mean, min, max, recip;
    int diag_ok, pattern_ok;
} bal_rows;

/* Area-weighted mean row sum, extremes, reciprocity; pattern: zeros of G where F is 0. */
static bal_rows bal_measure(const rad__patches *p, const float *F, const float *G)
{
    bal_rows s;
    uint32_t i, j, n = p->n;
    double area = 0, acc = 0;
    s.min = 2;
    s.max = 0;
    s.recip = 0;
    s.diag_ok = s.pattern_ok = 1;
    for (i = 0; i < n; ++i) {
        double r = 0;
        for (j = 0; j < n; ++j) {
            double a = (double)p->area[i] * F[(size_t)i * n + j], c = (double)p->area[j] * F[(size_t)j * n + i];
            r += F[(size_t)i * n + j];
            if (a > 0 && fabs(a - c) / a > s.recip) s.recip = fabs(a - c) / a;
            if (G && (F[(size_t)i * n + j] != 0.0f) != (G[(size_t)i * n + j] != 0.0f)) s.pattern_ok = 0;
        }
        if (F[(size_t)i * n + i] != 0.0f) s.diag_ok = 0;
        if (r < s.min) s.min = r;
        if (r > s.max) s.max = r;
        acc += p->area[i] * r;
        area += p->area[i];
    }
    s.mean = acc / area;
    return s;
}

static void test_balance(void)
{
    int pass;
    /* pass 0: a closed room whose patches know nothing of 27 cubes that block its rays (the
     * light a voxel's clutter intercepts, lost to the rows); pass 1: an open box with nothing
     * unmodelled, whose rows are right and must stay so. */
    for (pass = 0; pass < 2; ++pass) {
        rad_scene *room = bal_scene(pass == 0, 0), *vis_scene = pass == 0 ? bal_scene(1, 1) : NULL;
        const rad_scene *blockers = pass == 0 ? vis_scene : room;
        rad__patches p;
        rad__voxelize_desc vd;
        rad__ff_desc fd;
        rad__balance_stats st;
        float *F = NULL, *G = NULL;
        uint64_t rays0 = 0, rays1 = 0;
        uint32_t n = 0;
        rad_result r;
        TEST_BEGIN(pass == 0 ? "ff_balance_unmodelled_clutter" : "ff_balance_open_box_unchanged");
        memset(&p, 0, sizeof p);
        CHECK(room && blockers, "scene");
        if (!room || !blockers) {
            if (room) rad_scene_destroy(room);
            if (vis_scene) rad_scene_destroy(vis_scene);
            TEST_END();
            continue;
        }
        memset(&vd, 0, sizeof vd);
        vd.target_patches = 400;
        vd.samples_per_patch = 16;
        r = rad__voxelize(room, &vd, &p);
        CHECK_RESULT(r, RAD_OK);
        if (r == RAD_OK) {
            bal_rows a, b;
            n = p.n;
            F = (float *)malloc(sizeof(float) * (size_t)n * n);
            G = (float *)malloc(sizeof(float) * (size_t)n * n);
            memset(&fd, 0, sizeof fd);
            fd.visibility.occluded = rad__bvh_segments_occluded;
            fd.visibility.user = blockers->bvh;
            fd.rays_traced = &rays0;
            CHECK_RESULT(rad__form_factors(NULL, &p, &fd, F), RAD_OK);
            fd.balance = 1;
            fd.balance_stats = &st;
            fd.rays_traced = &rays1;
            CHECK_RESULT(rad__form_factors(NULL, &p, &fd, G), RAD_OK);
            a = bal_measure(&p, F, NULL);
            b = bal_measure(&p, G, F);
            printf("  %s, %u patches: mean row sum %.4f as traced -> %.4f balanced (rows %.4f..%.4f), closure %.4f,"
                   " %u rows raised, %u sweeps, %llu closure rays, reciprocity %.1e\n",
                   pass == 0 ? "closed room, unmodelled cubes" : "open box", n, a.mean, b.mean, b.min, b.max,
                   st.closure_mean, st.rows_raised, st.sweeps, (unsigned long long)(rays1 - rays0), b.recip);
            CHECK(rays1 - rays0 == (uint64_t)n * RAD__BALANCE_RAYS, "closure rays %llu", (unsigned long long)(rays1 - rays0));
            CHECK(b.max <= 1.0 + 1e-6, "row sum %g", b.max);
            CHECK(b.recip <= 1e-6, "reciprocity %g", b.recip);
            CHECK(b.diag_ok, "F_ii != 0");
            CHECK(b.pattern_ok, "balancing created or removed couplings");
            CHECK_NEAR(st.row_sum_before, a.mean, 1e-6);
            if (pass == 0) {
                /* the premise: the cubes take a visible share of the rays */
                CHECK(a.mean < 0.95, "traced rows %g: no deficit to repair", a.mean);
                CHECK(st.closure_mean > 0.999, "closed room closure %g", st.closure_mean);
                CHECK(b.mean > 0.995 && b.min > 0.99, "balanced rows %g (min %g)", b.mean, b.min);
            } else {
                CHECK(st.closure_mean > 0.5 && st.closure_mean < 0.95, "open box closure %g", st.closure_mean);
                CHECK_NEAR(st.closure_mean, a.mean, 0.02);
                CHECK(fabs(b.mean - a.mean) < 0.01, "rows moved %g -> %g", a.mean, b.mean);
            }
        }
        free(F);
        free(G);
        rad__patches_free(NULL, &p);
        rad_scene_destroy(room);
        if (vis_scene) rad_scene_destroy(vis_scene);
        TEST_END();
    }

    TEST_BEGIN("ff_balance_hooks");
    {
        /* cancellation inside the balancing and every allocation failure, on the closed room */
        rad_scene *room = bal_scene(1, 0), *vis_scene = bal_scene(1, 1);
        rad__patches p;
        rad__voxelize_desc vd;
        memset(&p, 0, sizeof p);
        memset(&vd, 0, sizeof vd);
        vd.target_patches = 120;
        CHECK(room && vis_scene, "scene");
        if (room && vis_scene && rad__voxelize(room, &vd, &p) == RAD_OK) {
            rad__ff_desc d;
            prog_state ps = {0, -1, 0, 0.0};
            float *F = (float *)malloc(sizeof(float) * p.n * p.n);
            long k, failures, base;
            int leaks, wrong;
            memset(&d, 0, sizeof d);
            d.visibility.occluded = rad__bvh_segments_occluded;
            d.visibility.user = vis_scene->bvh;
            d.progress = prog_fn;
            d.progress_user = &ps;
            CHECK_RESULT(rad__form_factors(NULL, &p, &d, F), RAD_OK);
            base = ps.calls; /* calls without balancing */
            d.balance = 1;
            ps.calls = 0;
            ps.last = 0;
            CHECK_RESULT(rad__form_factors(NULL, &p, &d, F), RAD_OK);
            CHECK(ps.calls > base && !ps.bad && ps.last == 1.0, "calls %d (%ld) bad %d", ps.calls, base, ps.bad);
            ps.cancel_at = (int)base - 1; /* the first report from the balancing */
            ps.calls = 0;
            ps.last = 0;
            CHECK_RESULT(rad__form_factors(NULL, &p, &d, F), RAD_ERROR_CANCELLED);
            d.progress = NULL;
            failures = ff_fail_each_alloc(&p, &d, F, &leaks, &wrong, &k);
            CHECK(!leaks && !wrong && k < 64, "leaks %d wrong %d k %ld", leaks, wrong, k);
            printf("  %ld allocation failure points with balancing, all freed\n", failures);
            free(F);
        }
        rad__patches_free(NULL, &p);
        if (room) rad_scene_destroy(room);
        if (vis_scene) rad_scene_destroy(vis_scene);
    }
    TEST_END();
}

/* ------------------------------------------------------------ a big closed box */
/* Rays the form factors trace for b_box(1, k, 4): k x k square patches (side h = 1/k, 16
 * samples) per face of the unit cube, derived from the kernel rules in rad/formfactor.c
 * rather than measured: pairs on one face are coplanar and skipped; every other pair traces
 * 4 rays (mid/far) or, when near (centroid distance r < 3 (L_i + L_j) = 6 h, L = the side),
 * 4 per sample of the patch with more samples, 64. Opposite faces are 1 >= 6 h apart (k >= 6);
 * on two faces sharing an edge, patches (a, b) and (c, d) (a, c across the edge, b, d along
 * it) have r^2 / h^2 = (a + 1/2)^2 + (c + 1/2)^2 + (b - d)^2, never exactly 36. */
static uint64_t box_rays_expected(uint32_t k)
{
    uint64_t n = 6ull * k * k, pairs = n * (n - 1) / 2 - 6ull * (k * k) * (k * k - 1) / 2, near = 0;
    uint32_t a, b, c, d;
    for (a = 0; a < k; ++a)
        for (c = 0; c < k; ++c)
            for (b = 0; b < k; ++b)
                for (d = 0; d < k; ++d) {
                    double r2 = (a + 0.5) * (a + 0.5) + (c + 0.5) * (c + 0.5) + ((double)b - d) * ((double)b - d);
                    near += r2 < 36.0;
                }
    near *= 12; /* the cube's 12 edges */
    return 4 * pairs + (64 - 4) * near;
}

static void test_big_box(void)
{
    uint32_t k = getenv("RAD_FF_SMALL") ? 10 : 18;
    builder b;
    rad_result r;
    float *F;
    uint64_t rays = 0, expect = box_rays_expected(k);
    double maxdev = 0, maxsum = 0;
    uint32_t i, n;
    box_obstacle bx = {{0.35, 0.0, 0.35}, {0.65, 0.4, 0.65}};
    rad_visibility_callback vis;
    char name[64];
    vis.occluded = occlude_box;
    vis.user = &bx;
    b_init(&b);
    b_box(&b, 1.0, (int)k, 4);
    n = b.p.n;
    sprintf(name, "ff_big_box_n%u", n);
    TEST_BEGIN(name);
    {
        double minsum = 2;
        F = ff_run(&b.p, NULL, no_vis(), NULL, &r);
        CHECK_RESULT(r, RAD_OK);
        for (i = 0; i < n; ++i) {
            double s = row_sum(F, n, i);
            if (fabs(s - 1) > maxdev) maxdev = fabs(s - 1);
            if (s > maxsum) maxsum = s;
            if (s < minsum) minsum = s;
        }
        printf("  n = %u, no occlusion: row sums of the closed box in [%.5f, %.5f]\n", n, minsum, maxsum);
        CHECK(maxsum <= 1.0 + 1e-6 && maxdev < 0.01, "row sums [%g, %g]", minsum, maxsum);
        free(F);
        maxdev = maxsum = 0;
    }
    /* The work of the run, without a clock (its time is in tests/perf/perf_speed.c): exactly
     * the rays the kernel rules imply. */
    F = ff_run(&b.p, NULL, vis, &rays, &r);
    CHECK_RESULT(r, RAD_OK);
    for (i = 0; i < n; ++i) {
        double s = row_sum(F, n, i);
        if (fabs(s - 1) > maxdev) maxdev = fabs(s - 1);
        if (s > maxsum) maxsum = s;
    }
    printf("  n = %u patches x 16 samples, box occluder callback: %llu rays (%.1f per pair; expected %llu), max row "
           "sum %.5f\n",
           n, (unsigned long long)rays, (double)rays / (0.5 * n * (n - 1.0)), (unsigned long long)expect, maxsum);
    CHECK(rays == expect, "%llu rays, the kernel rules give %llu", (unsigned long long)rays, (unsigned long long)expect);
    CHECK(maxsum <= 1.0 + 1e-6, "row sum %g", maxsum);
    free(F);
    b_free(&b);
    TEST_END();
}

int main(void)
{
    test_point_polygon();
    test_analytic_pairs();
    test_pieces_and_samples();
    test_reciprocity();
    test_closed_box();
    test_visibility();
    test_voxelized();
    test_hooks();
    test_balance();
    test_big_box();
    return TEST_EXIT();
}
