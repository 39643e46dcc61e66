/* lights.c - the geometry of the light types (rad_light in rad.h): checks, the range window,
 * and for rect and disk lights their polygon (exact unoccluded irradiance through the
 * point-to-polygon form factor) and their stratified shadow-ray points. rad/direct.c adds the
 * shadows and sums the lights. */
#include "internal.h"

#include <math.h>
#include <string.h>


static double rad__light_len(const float v[3])
{
    return sqrt((double)v[0] * v[0] + (double)v[1] * v[1] + (double)v[2] * v[2]);
}

static int rad__light_finite3(const float v[3])
{
    return rad__isfinite(v[0]) && rad__isfinite(v[1]) && rad__isfinite(v[2]);
}

rad_result rad__light_check(const rad_light *L)
{
    int k;
    if (L->type < RAD_LIGHT_POINT || L->type > RAD_LIGHT_DISK) return RAD_ERROR_BAD_LIGHT;
    if (!rad__light_finite3(L->position) || !rad__light_finite3(L->intensity) || !rad__light_finite3(L->direction) ||
        !rad__light_finite3(L->tangent) || !rad__isfinite(L->range) || !rad__isfinite(L->size[0]) ||
        !rad__isfinite(L->size[1]))
        return RAD_ERROR_BAD_LIGHT;
    for (k = 0; k < 3; ++k)
        if (L->intensity[k] < 0.0f) return RAD_ERROR_BAD_LIGHT;
    if (L->range < 0.0f || (L->type == RAD_LIGHT_SUN && L->range != 0.0f)) return RAD_ERROR_BAD_LIGHT;
    if (L->samples > 65536u) return RAD_ERROR_BAD_LIGHT;
    if (L->type != RAD_LIGHT_POINT && !(rad__light_len(L->direction) > 0.0)) return RAD_ERROR_BAD_LIGHT;
    if (L->type == RAD_LIGHT_SPOT &&
        (!rad__isfinite(L->inner_angle_deg) || !rad__isfinite(L->outer_angle_deg) || L->inner_angle_deg < 0.0f ||
         L->outer_angle_deg <= L->inner_angle_deg || L->outer_angle_deg > 180.0f))
        return RAD_ERROR_BAD_LIGHT;
    if (L->type == RAD_LIGHT_RECT && !(L->size[0] > 0.0f && L->size[1] > 0.0f)) return RAD_ERROR_BAD_LIGHT;
    if (L->type == RAD_LIGHT_DISK && !(L->size[0] > 0.0f)) return RAD_ERROR_BAD_LIGHT;
    return RAD_OK;
}

double rad__light_window(const rad_light *L, double dist)
{
    double q, w;
    if (!(L->range > 0.0f)) return 1.0;
    q = dist / L->range;
    q *= q;
    w = 1.0 - q * q;
    return w > 0.0 ? w * w : 0.0;
}

void rad__light_area_setup(const rad_light *L, rad__area_light *a)
{
    double n[3], t[3], b[3], len, tn;
    int k, i;
    memset(a, 0, sizeof *a);
    len = rad__light_len(L->direction);
    for (k = 0; k < 3; ++k) {
        a->c[k] = L->position[k];
        n[k] = L->direction[k] / len;
        t[k] = L->tangent[k];
    }
    /* tangent: the given one made orthogonal to n, or the axis least aligned with n */
    tn = t[0] * n[0] + t[1] * n[1] + t[2] * n[2];
    for (k = 0; k < 3; ++k) t[k] -= tn * n[k];
    len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    if (!(len > 1e-6 * (rad__light_len(L->tangent) + 1e-30))) {
        int ax = fabs(n[0]) <= fabs(n[1]) && fabs(n[0]) <= fabs(n[2]) ? 0 : fabs(n[1]) <= fabs(n[2]) ? 1 : 2;
        double e[3] = {0.0, 0.0, 0.0};
        e[ax] = 1.0;
        tn = e[0] * n[0] + e[1] * n[1] + e[2] * n[2];
        for (k = 0; k < 3; ++k) t[k] = e[k] - tn * n[k];
        len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    }
    for (k = 0; k < 3; ++k) t[k] /= len;
    /* b = n x t: (t, b, n) right-handed, so t, b order is counter-clockwise seen from the front */
    b[0] = n[1] * t[2] - n[2] * t[1];
    b[1] = n[2] * t[0] - n[0] * t[2];
    b[2] = n[0] * t[1] - n[1] * t[0];
    {
        uint32_t bits[3];
        memcpy(bits, L->position, sizeof bits);
        a->salt = rad__hash32(bits[0] ^ rad__hash32(bits[1] ^ rad__hash32(bits[2] + L->type)));
    }
    memcpy(a->n, n, sizeof n);
    memcpy(a->t, t, sizeof t);
    memcpy(a->b, b, sizeof b);
    if (L->type == RAD_LIGHT_RECT) {
        static const double su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
        a->disk = 0;
        a->hw = 0.5 * L->size[0];
        a->hh = 0.5 * L->size[1];
        a->area = (double)L->size[0] * L->size[1];
        a->count = 4;
        for (i = 0; i < 4; ++i)
            for (k = 0; k < 3; ++k) a->poly[3 * i + k] = a->c[k] + su[i] * a->hw * t[k] + sv[i] * a->hh * b[k];
    } else {
        /* A regular polygon of the disk's area: at 32 sides its irradiance is within 2e-6 of
         * the disk's on the axis and 5e-6 off it (tests/test_lights.c); 64 sides cost 1.6x
         * the time of a disk light for 1e-7. */
        double r = L->size[0], rp = r * sqrt(2.0 * RAD__PI / (RAD__AREA_SIDES * sin(2.0 * RAD__PI / RAD__AREA_SIDES)));
        a->disk = 1;
        a->hw = a->hh = r;
        a->area = RAD__PI * r * r;
        a->count = RAD__AREA_SIDES;
        for (i = 0; i < RAD__AREA_SIDES; ++i) {
            double ang = 2.0 * RAD__PI * i / RAD__AREA_SIDES, cu = rp * cos(ang), sv = rp * sin(ang);
            for (k = 0; k < 3; ++k) a->poly[3 * i + k] = a->c[k] + cu * t[k] + sv * b[k];
        }
    }
}

double rad__light_area_ff(const rad__area_light *a, const double x[3], const double nx[3])
{
    double rel[3];
    int k;
    for (k = 0; k < 3; ++k) rel[k] = x[k] - a->c[k];
    if (!(rel[0] * a->n[0] + rel[1] * a->n[1] + rel[2] * a->n[2] > 0.0)) return 0.0; /* one-sided */
    /* the polygon is counter-clockwise seen from its front; the form factor clips it to the
     * half-space above the receiver */
    return fabs(rad__ff_point_polygon(x, nx, a->poly, a->count));
}

void rad__light_area_point(const rad__area_light *a, double u, double v, float y[3])
{
    double pu, pv;
    int k;
    if (a->disk) {
        /* Shirley-Chiu concentric map: strata stay compact on the disk */
        double s = 2.0 * u - 1.0, t = 2.0 * v - 1.0, r, phi;
        if (s == 0.0 && t == 0.0) {
            r = 0.0;
            phi = 0.0;
        } else if (fabs(s) > fabs(t)) {
            r = s;
            phi = (RAD__PI / 4.0) * (t / s);
        } else {
            r = t;
            phi = RAD__PI / 2.0 - (RAD__PI / 4.0) * (s / t);
        }
        pu = a->hw * r * cos(phi);
        pv = a->hw * r * sin(phi);
    } else {
        pu = (2.0 * u - 1.0) * a->hw;
        pv = (2.0 * v - 1.0) * a->hh;
    }
    for (k = 0; k < 3; ++k) y[k] = (float)(a->c[k] + pu * a->t[k] + pv * a->b[k]);
}

/* Spot falloff: 1 inside the inner cone, 0 outside the outer, smoothstep between. */
static double rad__spot(const rad_light *l, const double dir_from_light[3])
{
    double ax[3], len, cosa, ci, co, t;
    ax[0] = l->direction[0];
    ax[1] = l->direction[1];
    ax[2] = l->direction[2];
    len = sqrt(RAD__DOT(ax, ax));
    cosa = RAD__DOT(ax, dir_from_light) / len;
    ci = cos(l->inner_angle_deg * RAD__PI / 180.0);
    co = cos(l->outer_angle_deg * RAD__PI / 180.0);
    if (cosa >= ci) return 1.0;
    if (cosa <= co) return 0.0;
    t = (cosa - co) / (ci - co);
    return t * t * (3.0 - 2.0 * t);
}

/* The unshadowed light of a point, spot or sun light at x (unit normal nx) per unit intensity:
 * cos/r^2 times the range window and the cone (a sun: the cosine). rad/direct.c's shadow rays
 * and rad/shadowmap.c's maps both weigh their samples with it. */
double rad__light_point_weight(const rad_light *L, const double x[3], const double nx[3])
{
    double v[3], r2, r, cosx, w;
    int k;
    if (L->type == RAD_LIGHT_SUN) {
        double len = sqrt((double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
                          (double)L->direction[2] * L->direction[2]);
        cosx = -RAD__DOT(nx, L->direction) / len;
        return cosx > 0.0 ? cosx : 0.0;
    }
    for (k = 0; k < 3; ++k) v[k] = (double)L->position[k] - x[k];
    r2 = RAD__DOT(v, v);
    if (!(r2 > 0.0)) return 0.0;
    r = sqrt(r2);
    cosx = RAD__DOT(nx, v) / r;
    if (cosx <= 0.0) return 0.0;
    w = cosx / r2 * rad__light_window(L, r);
    if (L->type == RAD_LIGHT_SPOT) {
        double back[3];
        for (k = 0; k < 3; ++k) back[k] = -v[k] / r;
        w *= rad__spot(L, back);
    }
    return w > 0.0 ? w : 0.0;
}
