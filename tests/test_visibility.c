/* test_visibility.c - BVH closest/any hit against brute force, segment semantics, the
 * voxel DDA, Embree agreement (when built with RAD_HAVE_EMBREE), and a speed report. */
#include "internal.h"
#include "helpers.h"
#include "test.h"

#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <float.h>
#include <stdint.h>

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) /* uniform [0,1) */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}
static float rndf(float a, float b) { return (float)(a + (b - a) * rnd()); }

/* n small random triangles in [0,1]^3 plus a few big ones across the cube */
static float *make_soup(uint32_t n, uint32_t big, float size)
{
    float *v = (float *)malloc(9 * sizeof(float) * (n + big));
    uint32_t i;
    int k, j;
    for (i = 0; i < n; ++i) {
        float c[3];
        for (k = 0; k < 3; ++k) c[k] = rndf(0.0f, 1.0f);
        for (j = 0; j < 3; ++j)
            for (k = 0; k < 3; ++k) v[9 * i + 3 * j + k] = c[k] + rndf(-size, size);
    }
    for (i = n; i < n + big; ++i)
        for (j = 0; j < 9; ++j) v[9 * i + j] = rndf(-0.2f, 1.2f);
    return v;
}

static void random_ray(float o[3], float d[3])
{
    int k;
    double len, s;
    do {
        for (k = 0; k < 3; ++k) d[k] = rndf(-1.0f, 1.0f);
        len = sqrt((double)RAD__DOT(d, d));
    } while (len < 1e-3 || len > 1.0);
    s = pow(10.0, -1.0 + 2.0 * rnd()) / len; /* non-unit directions, lengths 0.1 .. 10 */
    for (k = 0; k < 3; ++k) {
        o[k] = rndf(-0.3f, 1.3f);
        d[k] = (float)(d[k] * s);
    }
}

/* Independent double-precision Moller-Trumbore, both sides, t in (tmin, tmax). */
static int ref_tri(const float *v, const float o[3], const float d[3], double tmin, double tmax,
                   double *t)
{
    double e1[3], e2[3], p[3], s[3], q[3], det, inv, u, w, tt;
    int k;
    for (k = 0; k < 3; ++k) {
        e1[k] = (double)v[3 + k] - v[k];
        e2[k] = (double)v[6 + k] - v[k];
        s[k] = (double)o[k] - v[k];
    }
    p[0] = d[1] * e2[2] - d[2] * e2[1];
    p[1] = d[2] * e2[0] - d[0] * e2[2];
    p[2] = d[0] * e2[1] - d[1] * e2[0];
    det = RAD__DOT(e1, p);
    if (det == 0.0) return 0;
    inv = 1.0 / det;
    u = RAD__DOT(s, p) * inv;
    if (u < 0.0 || u > 1.0) return 0;
    q[0] = s[1] * e1[2] - s[2] * e1[1];
    q[1] = s[2] * e1[0] - s[0] * e1[2];
    q[2] = s[0] * e1[1] - s[1] * e1[0];
    w = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv;
    if (w < 0.0 || u + w > 1.0) return 0;
    tt = RAD__DOT(e2, q) * inv;
    if (!(tt > tmin && tt < tmax)) return 0;
    *t = tt;
    return 1;
}

/* ------------------------------------------------------------------ (a) BVH vs brute */
static void test_bvh_brute(void)
{
    const uint32_t n = 2000, big = 16, grid = 8, nt = n + big + 2 * grid * grid, rays = 10000;
    float *soup = make_soup(n + 2 * grid * grid, big, 0.06f);
    rad__bvh *bvh = NULL, **single = (rad__bvh **)calloc(nt, sizeof(rad__bvh *));
    uint32_t i, r, tie = 0, hits = 0, ref_mismatch = 0, occ_checked = 0;
    int ok = 1, bad = 0;

    TEST_BEGIN("bvh_closest_and_any_hit_vs_brute_force");
    /* plus an axis-aligned mesh at z = 0.5 (shared edges; rays in its plane) */
    for (i = 0; i < grid * grid; ++i) {
        float x0 = (float)(i % grid) / grid, y0 = (float)(i / grid) / grid, s = 1.0f / grid;
        float q[4][3];
        float *t0 = soup + 9 * (size_t)(n + big + 2 * i), *t1 = t0 + 9;
        int k;
        q[0][0] = x0; q[0][1] = y0;
        q[1][0] = x0 + s; q[1][1] = y0;
        q[2][0] = x0 + s; q[2][1] = y0 + s;
        q[3][0] = x0; q[3][1] = y0 + s;
        for (k = 0; k < 4; ++k) q[k][2] = 0.5f;
        memcpy(t0, q[0], 12); memcpy(t0 + 3, q[1], 12); memcpy(t0 + 6, q[2], 12);
        memcpy(t1, q[0], 12); memcpy(t1 + 3, q[2], 12); memcpy(t1 + 6, q[3], 12);
    }
    CHECK_RESULT(rad__bvh_build(NULL, soup, nt, &bvh), RAD_OK);
    for (i = 0; i < nt; ++i) ok &= rad__bvh_build(NULL, soup + 9 * i, 1, &single[i]) == RAD_OK;
    CHECK(ok && bvh, "build failed");
    if (!ok || !bvh) goto out;
    for (r = 0; r < rays; ++r) {
        float o[3], d[3], tmin = 0.0f, tmax = (r & 1) ? 3.4e38f : rndf(0.05f, 2.0f);
        float t = 0, u, v, bt = tmax, bu = 0, bv = 0, tt, uu, vv;
        uint32_t tri = UINT32_MAX, btri = UINT32_MAX;
        double rt = tmax, x;
        uint32_t rtri = UINT32_MAX;
        int h, bh = 0;
        random_ray(o, d);
        /* axis-parallel components (exactly zero), some rays in the mesh plane */
        if ((r & 3) == 1) d[r % 3] = 0.0f;
        if ((r & 7) == 2) { d[r % 3] = 0.0f; d[(r + 1) % 3] = 0.0f; }
        if ((r & 15) == 5) { d[2] = 0.0f; o[2] = 0.5f; }
        if ((r % 7) == 3) tmin = rndf(0.0f, 0.5f);
        h = rad__bvh_intersect(bvh, o, d, tmin, tmax, &t, &tri, &u, &v);
        /* brute force through the same triangle kernel: one 1-triangle BVH each */
        for (i = 0; i < nt; ++i) {
            uint32_t id;
            if (rad__bvh_intersect(single[i], o, d, tmin, bt, &tt, &id, &uu, &vv)) {
                bt = tt;
                bu = uu;
                bv = vv;
                btri = i;
                bh = 1;
            }
            if (ref_tri(soup + 9 * i, o, d, tmin, rt, &x)) {
                rt = x;
                rtri = i;
            }
        }
        hits += (uint32_t)h;
        if (h != bh) {
            CHECK(h == bh, "ray %u: bvh hit %d, brute hit %d (brute t %.9g)", r, h, bh, bt);
            if (++bad > 10) break;
            continue;
        }
        if (h) {
            CHECK(t == bt, "ray %u: t %.9g vs brute %.9g", r, t, bt);
            if (tri != btri) {
                CHECK(t == bt, "ray %u: tri %u vs %u and t differ", r, tri, btri);
                tie++;
            } else {
                CHECK(u == bu && v == bv, "ray %u: barycentrics differ", r);
            }
            CHECK(u >= 0.0f && v >= 0.0f && u + v <= 1.0f + 1e-6f, "ray %u: u %g v %g", r, u, v);
        }
        /* the float kernel against a double reference: equal except grazing rays */
        if ((rtri == UINT32_MAX) != !h || (h && fabs(t - rt) > 1e-5 * fabs(rt) && tri != rtri))
            ref_mismatch++;
        else if (h && tri == rtri)
            CHECK(fabs(t - rt) <= 1e-5 * fabs(rt), "ray %u: t %.9g vs double %.9g", r, t, rt);
        /* any hit: must agree with the closest-hit answer for the same interval */
        {
            float tm2 = h ? ((r & 2) ? t * 1.001f : t * 0.999f) : tmax;
            int expect = h && t < tm2;
            if (h && !(r & 2)) {
                /* a bound just below the closest hit: blocked only by an earlier hit, none */
                expect = 0;
            }
            CHECK(rad__bvh_occluded(bvh, o, d, tmin, tm2) == expect, "ray %u: any-hit", r);
            CHECK(rad__bvh_occluded(bvh, o, d, tmin, tmax) == h, "ray %u: any-hit full", r);
            occ_checked++;
        }
    }
    printf("  %u rays, %u hits, %u exact t ties with different ids, %u any-hit checks, "
           "%u float/double grazing mismatches (allowed < 1e-3 of rays)\n",
           rays, hits, tie, occ_checked, ref_mismatch);
    CHECK(hits > rays / 6, "too few hits (%u) for a meaningful test", hits);
    CHECK(ref_mismatch * 1000u < rays, "%u mismatches against the double reference", ref_mismatch);
out:
    TEST_END();
    rad__bvh_destroy(NULL, bvh);
    for (i = 0; i < nt; ++i) rad__bvh_destroy(NULL, single[i]);
    free(single);
    free(soup);
}

/* ------------------------------------------------------------------ (b) segments */
/* Axis-aligned box room [0,S]^3 (12 triangles, inward faces) plus an optional wall at
 * x = S/2 spanning the room. Vertices offset to exercise rounding away from 0. */
static uint32_t make_room(float *v, float S, const float off[3], int wall)
{
    static const int faces[6][4][3] = {
        {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}},
        {{0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}}, {{1, 0, 0}, {1, 0, 1}, {1, 1, 1}, {1, 1, 0}},
        {{0, 0, 0}, {0, 0, 1}, {1, 0, 1}, {1, 0, 0}}, {{0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1}}};
    uint32_t t = 0;
    int f, k, j;
    for (f = 0; f < 6; ++f) {
        static const int tri_idx[2][3] = {{0, 1, 2}, {0, 2, 3}};
        int q;
        for (q = 0; q < 2; ++q, ++t)
            for (j = 0; j < 3; ++j)
                for (k = 0; k < 3; ++k)
                    v[9 * t + 3 * j + k] = off[k] + S * (float)faces[f][tri_idx[q][j]][k];
    }
    if (wall) {
        float w[4][3];
        static const int tri_idx[2][3] = {{0, 1, 2}, {0, 2, 3}};
        int q;
        for (j = 0; j < 4; ++j) {
            w[j][0] = off[0] + 0.5f * S;
            w[j][1] = off[1] + ((j == 1 || j == 2) ? S : 0.0f);
            w[j][2] = off[2] + (j >= 2 ? S : 0.0f);
        }
        for (q = 0; q < 2; ++q, ++t)
            for (j = 0; j < 3; ++j)
                for (k = 0; k < 3; ++k) v[9 * t + 3 * j + k] = w[tri_idx[q][j]][k];
    }
    return t;
}

/* a random point on triangle tri, computed in float like the library's sample points */
static void point_on(const float *v, float p[3])
{
    float a = (float)rnd(), b = (float)rnd();
    int k;
    if (a + b > 1.0f) {
        a = 1.0f - a;
        b = 1.0f - b;
    }
    for (k = 0; k < 3; ++k) p[k] = v[k] + a * (v[3 + k] - v[k]) + b * (v[6 + k] - v[k]);
}

static void test_segments(void)
{
    float room[14 * 9];
    const float off[3] = {-3.7f, 12.25f, 101.3f};
    const float S = 5.0f;
    rad__bvh *open = NULL, *walled = NULL;
    uint32_t nt, i, blocked_open = 0, pairs = 0, cross = 0, cross_blocked = 0, same = 0,
             same_side = 0, same_side_blocked = 0, axis_hits = 0;
    uint8_t blk[2];

    TEST_BEGIN("bvh_segment_semantics");
    nt = make_room(room, S, off, 0);
    CHECK_RESULT(rad__bvh_build(NULL, room, nt, &open), RAD_OK);
    nt = make_room(room, S, off, 1);
    CHECK_RESULT(rad__bvh_build(NULL, room, nt, &walled), RAD_OK);
    if (!open || !walled) goto out;
    /* points on the room's faces: segments between them are never blocked in the empty
     * (convex) room - neither on the same face (coplanar, across the face diagonal) nor
     * between faces, including segments along corner edges */
    for (i = 0; i < 20000; ++i) {
        uint32_t ta = (uint32_t)(rnd() * 12), tb = (uint32_t)(rnd() * 12);
        float p[6];
        point_on(room + 9 * ta, p);
        point_on(room + 9 * tb, p + 3);
        rad__bvh_segments_occluded(open, 1, p, p + 3, blk);
        rad__bvh_segments_occluded(open, 1, p + 3, p, blk + 1);
        blocked_open += blk[0] + blk[1];
        pairs++;
        if (ta / 2 == tb / 2) same++;
        /* with the wall (it spans the room, standing on the floor): blocked exactly when
         * the two points are on opposite sides of x = S/2; points closer to the wall plane
         * than 0.01 (> the 1e-3 endpoint tolerance here) are not judged */
        rad__bvh_segments_occluded(walled, 1, p, p + 3, blk);
        {
            double xa = p[0] - (off[0] + 0.5 * S), xb = p[3] - (off[0] + 0.5 * S);
            if ((xa < -0.01 && xb > 0.01) || (xa > 0.01 && xb < -0.01)) {
                cross++;
                cross_blocked += blk[0];
                if (!blk[0] && getenv("DBG")) printf("  DBG tri %u %u: %.9g %.9g %.9g -> %.9g %.9g %.9g\n", ta, tb, p[0], p[1], p[2], p[3], p[4], p[5]);
            } else if ((xa < -0.01 && xb < -0.01) || (xa > 0.01 && xb > 0.01)) {
                same_side++;
                same_side_blocked += blk[0];
            }
        }
    }
    printf("  %u random face-to-face pairs (%u on the same face): %u blocked in the empty room; "
           "with a wall: %u of %u crossing pairs blocked, %u of %u same-side pairs blocked\n",
           pairs, same, blocked_open, cross_blocked, cross, same_side_blocked, same_side);
    CHECK(blocked_open == 0, "%u segments blocked in an empty convex room", blocked_open);
    CHECK(cross_blocked == cross, "%u of %u wall crossings not blocked", cross - cross_blocked, cross);
    CHECK(same_side_blocked == 0, "%u same-side pairs blocked", same_side_blocked);
    {
        /* hand-made cases */
        float a[3], b[3];
        float y = off[1] + 1.3f, z = off[2] + 2.1f;
        a[0] = off[0] + 1.0f; a[1] = y; a[2] = z;
        b[0] = off[0] + 4.0f; b[1] = y + 0.5f; b[2] = z - 0.2f;
        rad__bvh_segments_occluded(walled, 1, a, b, blk);
        CHECK(blk[0] == 1, "segment crossing the wall not blocked");
        rad__bvh_segments_occluded(open, 1, a, b, blk);
        CHECK(blk[0] == 0, "free segment blocked");
        /* ending exactly on the wall (either direction): not blocked */
        b[0] = off[0] + 0.5f * S;
        rad__bvh_segments_occluded(walled, 1, a, b, blk);
        rad__bvh_segments_occluded(walled, 1, b, a, blk + 1);
        CHECK(blk[0] == 0 && blk[1] == 0, "segment ending on the wall blocked (%d %d)", blk[0], blk[1]);
        /* from the floor to the ceiling on the same side: not blocked */
        a[2] = off[2];
        b[0] = off[0] + 2.0f; b[2] = off[2] + S;
        rad__bvh_segments_occluded(walled, 1, a, b, blk);
        CHECK(blk[0] == 0, "floor to ceiling blocked");
        /* floor point to ceiling point on the other side of the wall: blocked */
        b[0] = off[0] + 4.5f;
        rad__bvh_segments_occluded(walled, 1, a, b, blk);
        CHECK(blk[0] == 1, "floor to ceiling across the wall not blocked");
        /* degenerate: zero length */
        rad__bvh_segments_occluded(walled, 1, a, a, blk);
        CHECK(blk[0] == 0, "zero-length segment blocked");
        /* segments through the room's corner vertex and edges from outside hit it (the
         * watertight kernel does not let rays slip between triangles sharing an edge) */
        for (i = 0; i < 2000; ++i) {
            float o[3], d[3], t;
            uint32_t tri;
            int k, e = (int)(rnd() * 3);
            float tgt[3];
            for (k = 0; k < 3; ++k) tgt[k] = off[k] + (rnd() < 0.5 ? 0.0f : S);
            /* a target on a random box edge: two coordinates at 0/S, one free */
            tgt[e] = off[e] + (float)(rnd() * S);
            for (k = 0; k < 3; ++k) o[k] = off[k] + rndf(0.3f, S - 0.3f);
            for (k = 0; k < 3; ++k) d[k] = tgt[k] - o[k];
            if (rad__bvh_intersect(open, o, d, 0.0f, 3.4e38f, &t, &tri, NULL, NULL)) axis_hits++;
        }
        CHECK(axis_hits == 2000, "rays from inside a closed box towards its edges escaped: %u of 2000 hit",
              axis_hits);
        /* rays lying in the floor or ceiling plane (zero z direction, origin exactly in the
         * plane, which is also a face of many node boxes) hit a side wall */
        axis_hits = 0;
        for (i = 0; i < 2000; ++i) {
            float o[3], d[3], t = 0.0f;
            uint32_t tri = UINT32_MAX;
            o[0] = off[0] + rndf(0.1f, S - 0.1f);
            o[1] = off[1] + rndf(0.1f, S - 0.1f);
            o[2] = off[2] + ((i & 1) ? S : 0.0f);
            d[0] = rndf(-1.0f, 1.0f);
            d[1] = (i & 2) ? 0.0f : rndf(-1.0f, 1.0f);
            d[2] = 0.0f;
            if (d[0] == 0.0f) d[0] = 0.5f;
            if (rad__bvh_intersect(walled, o, d, 0.0f, 3.4e38f, &t, &tri, NULL, NULL) && tri >= 4)
                axis_hits++;
        }
        CHECK(axis_hits == 2000, "rays in the floor/ceiling plane: %u of 2000 hit a wall", axis_hits);
    }
out:
    TEST_END();
    rad__bvh_destroy(NULL, open);
    rad__bvh_destroy(NULL, walled);
}

/* ------------------------------------------------------------------ (d) DDA */
typedef struct grid {
    rad__patches p;
    uint8_t bits[(12 * 10 * 8 + 7) / 8];
} grid;

static void grid_init(grid *g)
{
    memset(g, 0, sizeof *g);
    g->p.h = 0.5f;
    g->p.origin[0] = -2.0f;
    g->p.origin[1] = 1.0f;
    g->p.origin[2] = 3.0f;
    g->p.dims[0] = 12;
    g->p.dims[1] = 10;
    g->p.dims[2] = 8;
    g->p.occupied = g->bits;
}
static void grid_set(grid *g, int x, int y, int z)
{
    uint32_t b = (uint32_t)x + 12u * ((uint32_t)y + 10u * (uint32_t)z);
    g->bits[b >> 3] |= (uint8_t)(1u << (b & 7u));
}
/* world point at cell coordinates (fractional) */
static void gp(const grid *g, double cx, double cy, double cz, float out[3])
{
    out[0] = (float)(g->p.origin[0] + cx * g->p.h);
    out[1] = (float)(g->p.origin[1] + cy * g->p.h);
    out[2] = (float)(g->p.origin[2] + cz * g->p.h);
}
static int dda(const grid *g, const float a[3], const float b[3])
{
    uint8_t blk = 2;
    rad__dda_segments_occluded((void *)&g->p, 1, a, b, &blk);
    return blk;
}

static void test_dda(void)
{
    grid g;
    float a[3], b[3];
    int y, z, i, checked = 0, wrong = 0;

    TEST_BEGIN("dda_occupancy_grid");
    grid_init(&g);
    gp(&g, 1.5, 4.5, 3.5, a);
    gp(&g, 10.5, 5.5, 4.5, b);
    CHECK(dda(&g, a, b) == 0, "empty grid blocks");
    for (y = 0; y < 10; ++y)
        for (z = 0; z < 8; ++z) grid_set(&g, 6, y, z);
    CHECK(dda(&g, a, b) == 1, "wall of occupied cells does not block");
    CHECK(dda(&g, b, a) == 1, "wall does not block (reversed)");
    /* parallel to the wall: free */
    gp(&g, 2.5, 0.5, 0.5, a);
    gp(&g, 2.5, 9.5, 7.5, b);
    CHECK(dda(&g, a, b) == 0, "segment beside the wall blocked");
    /* starting outside the grid, ending beyond the wall: blocked; entirely outside: free */
    gp(&g, -4.0, 4.5, 3.5, a);
    gp(&g, 10.5, 4.5, 3.5, b);
    CHECK(dda(&g, a, b) == 1, "segment entering the grid through the wall not blocked");
    gp(&g, -4.0, 4.5, 3.5, a);
    gp(&g, -1.0, 14.5, 3.5, b);
    CHECK(dda(&g, a, b) == 0, "segment outside the grid blocked");
    /* endpoint cells inside the wall: from a wall cell to free space is not blocked, from
     * one wall cell to a far wall cell along the wall is (the wall between them) */
    gp(&g, 6.5, 2.5, 2.5, a);
    gp(&g, 1.5, 7.5, 6.5, b);
    CHECK(dda(&g, a, b) == 0, "own (occupied) endpoint cell blocks");
    CHECK(dda(&g, b, a) == 0, "own (occupied) endpoint cell blocks (reversed)");
    gp(&g, 6.5, 0.5, 0.5, b);
    gp(&g, 6.5, 9.5, 7.5, a);
    CHECK(dda(&g, a, b) == 1, "segment along the inside of the wall not blocked");

    /* neighbour rule */
    grid_init(&g);
    grid_set(&g, 1, 1, 1);   /* from's own cell */
    grid_set(&g, 2, 1, 1);   /* its +x face neighbour */
    grid_set(&g, 10, 8, 1);  /* to's cell */
    grid_set(&g, 9, 7, 1);   /* to's diagonal neighbour */
    gp(&g, 1.9, 1.5, 1.5, a); /* enters (2,1,1) after 0.1 cells */
    gp(&g, 10.5, 8.5, 1.5, b);
    CHECK(dda(&g, a, b) == 0, "neighbour entered within one cell blocks");
    CHECK(dda(&g, b, a) == 0, "neighbour left within one cell of 'to' blocks");
    gp(&g, 1.02, 1.02, 1.5, a); /* direction (1, 0.9): enters (2,1,1) after ~1.3 cells */
    gp(&g, 1.02 + 8.0, 1.02 + 7.2, 1.5, b);
    grid_init(&g);
    grid_set(&g, 2, 1, 1);
    CHECK(dda(&g, a, b) == 1, "neighbour entered beyond one cell does not block");
    CHECK(dda(&g, b, a) == 1, "neighbour left beyond one cell of 'to' does not block");
    /* endpoints in adjacent cells: never blocked, even in a full grid */
    memset(g.bits, 0xFF, sizeof g.bits);
    gp(&g, 3.5, 3.5, 3.5, a);
    gp(&g, 4.9, 4.1, 2.2, b);
    CHECK(dda(&g, a, b) == 0, "adjacent endpoint cells blocked");
    gp(&g, 7.5, 3.5, 3.5, b);
    CHECK(dda(&g, a, b) == 1, "full grid does not block a long segment");

    /* exactness of the walk: a single occupied cell away from both endpoints blocks iff
     * the segment passes through its interior (skip near-grazing cases) */
    for (i = 0; i < 20000; ++i) {
        double A[3], B[3], lo[3], t0 = 0.0, t1 = 1.0;
        int c[3], ca[3], cb[3], k;
        grid_init(&g);
        for (k = 0; k < 3; ++k) {
            double n = (double)g.p.dims[k];
            A[k] = rnd() * (n + 2.0) - 1.0;
            B[k] = rnd() * (n + 2.0) - 1.0;
            ca[k] = (int)floor(A[k]);
            cb[k] = (int)floor(B[k]);
        }
        /* a cell on (or near) the segment, within the grid */
        {
            double s = rnd();
            for (k = 0; k < 3; ++k) {
                c[k] = (int)floor(A[k] + s * (B[k] - A[k]) + rndf(-1.0f, 1.0f));
                if (c[k] < 0) c[k] = 0;
                if (c[k] >= (int)g.p.dims[k]) c[k] = (int)g.p.dims[k] - 1;
            }
        }
        /* require the cell to be outside both endpoint neighbourhoods */
        {
            int fa = 0, fb = 0;
            for (k = 0; k < 3; ++k) {
                fa |= abs(c[k] - ca[k]) > 1;
                fb |= abs(c[k] - cb[k]) > 1;
            }
            if (!fa || !fb) continue;
        }
        grid_set(&g, c[0], c[1], c[2]);
        for (k = 0; k < 3; ++k) {
            double d = B[k] - A[k], ta, tb;
            lo[k] = c[k];
            if (d == 0.0) {
                if (A[k] <= lo[k] || A[k] >= lo[k] + 1.0) t1 = -1.0;
                continue;
            }
            ta = (lo[k] - A[k]) / d;
            tb = (lo[k] + 1.0 - A[k]) / d;
            if (ta > tb) { double s = ta; ta = tb; tb = s; }
            if (ta > t0) t0 = ta;
            if (tb < t1) t1 = tb;
        }
        {
            double len = sqrt((B[0] - A[0]) * (B[0] - A[0]) + (B[1] - A[1]) * (B[1] - A[1]) +
                              (B[2] - A[2]) * (B[2] - A[2]));
            double overlap = (t1 - t0) * len;
            int expect;
            if (fabs(overlap) < 1e-4) continue; /* grazing an edge or corner */
            expect = overlap > 0.0;
            gp(&g, A[0], A[1], A[2], a);
            gp(&g, B[0], B[1], B[2], b);
            checked++;
            if (dda(&g, a, b) != expect || dda(&g, b, a) != expect) wrong++;
        }
    }
    printf("  %d random single-cell walks checked, %d wrong\n", checked, wrong);
    CHECK(checked > 5000 && wrong == 0, "%d of %d walks wrong", wrong, checked);
    TEST_END();
}

/* ------------------------------------------------------------------ (c) Embree */
#ifdef RAD_HAVE_EMBREE
static rad_scene *make_scene(const float *tris, uint32_t nt)
{
    rad_scene_desc d;
    rad_material m;
    uint32_t *idx = (uint32_t *)malloc(3 * sizeof(uint32_t) * nt), i;
    rad_scene *s = NULL;
    rad_result r;
    for (i = 0; i < 3 * nt; ++i) idx[i] = i;
    memset(&d, 0, sizeof d);
    memset(&m, 0, sizeof m);
    m.albedo[0] = m.albedo[1] = m.albedo[2] = 0.5f;
    d.positions = tris;
    d.vertex_count = 3 * (size_t)nt;
    d.indices = idx;
    d.triangle_count = nt;
    d.materials = &m;
    d.material_count = 1;
    r = rad_scene_create(&d, &s);
    free(idx);
    return r == RAD_OK ? s : NULL;
}

static void test_embree(void)
{
    const uint32_t n = 20000, big = 32, nt = n + big, rays = 100000, segs = 100000;
    float *soup = make_soup(n, big, 0.03f);
    float *o = (float *)malloc(sizeof(float) * 3 * rays), *d = (float *)malloc(sizeof(float) * 3 * rays);
    float *from = (float *)malloc(sizeof(float) * 3 * segs), *to = (float *)malloc(sizeof(float) * 3 * segs);
    uint8_t *b1 = (uint8_t *)malloc(segs), *b2 = (uint8_t *)malloc(segs);
    rad_hit *h1 = (rad_hit *)malloc(sizeof(rad_hit) * rays), *h2 = (rad_hit *)malloc(sizeof(rad_hit) * rays);
    rad_scene *s;
    rad_scene_info info;
    rad_embree *e = NULL;
    rad_visibility_callback cb;
    uint32_t i, hitdiff = 0, blkdiff = 0, nhit = 0, nblk = 0;

    TEST_BEGIN("embree_agrees_with_bvh");
    s = make_scene(soup, nt);
    CHECK(s != NULL, "rad_scene_create failed");
    if (!s) goto out;
    CHECK_RESULT(rad_scene_get_info(s, &info), RAD_OK);
    CHECK(info.triangle_count == nt, "kept %u of %u triangles", (unsigned)info.triangle_count, nt);
    CHECK_RESULT(rad_embree_create(s, &e), RAD_OK);
    if (!e) goto out;
    for (i = 0; i < rays; ++i) random_ray(o + 3 * i, d + 3 * i);
    CHECK_RESULT(rad_scene_intersect(s, rays, o, d, NULL, h1), RAD_OK);
    CHECK_RESULT(rad_embree_intersect(e, rays, o, d, NULL, h2), RAD_OK);
    for (i = 0; i < rays; ++i) {
        /* Embree's float t is accurate to ~1e-7 of the vertex distances, not of t: compare
         * hit distances in world units, 1e-5 of the scene size (or 1e-5 of t) */
        const float *dd = d + 3 * i;
        float tol = 1e-5f * 1.7f / sqrtf(RAD__DOT(dd, dd)), dt = fabsf(h1[i].t - h2[i].t);
        int same = h1[i].triangle == h2[i].triangle;
        if (tol < 1e-5f * fabsf(h1[i].t)) tol = 1e-5f * fabsf(h1[i].t);
        if (h1[i].triangle != UINT32_MAX) nhit++;
        if (same && h1[i].triangle != UINT32_MAX)
            same = dt <= tol && fabsf(h1[i].u - h2[i].u) <= 1e-3f && fabsf(h1[i].v - h2[i].v) <= 1e-3f;
        else if (!same && h1[i].triangle != UINT32_MAX && h2[i].triangle != UINT32_MAX)
            same = dt <= tol; /* a tie */
        if (!same) hitdiff++;
        if (!same && getenv("DBG"))
            printf("  DBG ray %u: bvh tri %u t %.9g u %.6g v %.6g | embree tri %u t %.9g u %.6g v %.6g\n", i,
                   h1[i].triangle, h1[i].t, h1[i].u, h1[i].v, h2[i].triangle, h2[i].t, h2[i].u, h2[i].v);
        if (h1[i].triangle == UINT32_MAX)
            CHECK(h2[i].triangle != UINT32_MAX || h2[i].t == h1[i].t, "miss t differs");
    }
    /* segments: between random points of the soup's triangles and random points */
    for (i = 0; i < segs; ++i) {
        int k;
        point_on(soup + 9 * (size_t)(rnd() * nt), from + 3 * i);
        if (i % 3 == 0) point_on(soup + 9 * (size_t)(rnd() * nt), to + 3 * i);
        else if (i % 3 == 1) for (k = 0; k < 3; ++k) to[3 * i + k] = rndf(-0.2f, 1.2f);
        else for (k = 0; k < 3; ++k) to[3 * i + k] = from[3 * i + k] + rndf(-0.05f, 0.05f);
    }
    rad__bvh_segments_occluded(s->bvh, segs, from, to, b1);
    cb = rad_embree_visibility(e);
    cb.occluded(cb.user, segs, from, to, b2);
    for (i = 0; i < segs; ++i) {
        nblk += b1[i];
        blkdiff += b1[i] != b2[i];
    }
    printf("  %u rays (%u hits): %u disagreements; %u segments (%u blocked): %u disagreements "
           "(allowed: < 1e-3 of each, grazing cases)\n", rays, nhit, hitdiff, segs, nblk, blkdiff);
    CHECK(hitdiff * 1000u < rays, "%u of %u rays disagree", hitdiff, rays);
    CHECK(blkdiff * 1000u < segs, "%u of %u segments disagree", blkdiff, segs);
    CHECK(nhit > rays / 10 && nblk > segs / 10, "too few hits for a meaningful test");
    {
        /* the open-room segment semantics through Embree as well */
        float room[14 * 9];
        const float off[3] = {-3.7f, 12.25f, 101.3f};
        uint32_t rn = make_room(room, 5.0f, off, 0), blocked = 0;
        rad_scene *rs = make_scene(room, rn);
        rad_embree *re = NULL;
        CHECK(rs != NULL, "room scene");
        if (rs && rad_embree_create(rs, &re) == RAD_OK) {
            rad_visibility_callback rcb = rad_embree_visibility(re);
            for (i = 0; i < 20000; ++i) {
                float p[6];
                uint8_t blk;
                point_on(room + 9 * (uint32_t)(rnd() * 12), p);
                point_on(room + 9 * (uint32_t)(rnd() * 12), p + 3);
                rcb.occluded(rcb.user, 1, p, p + 3, &blk);
                blocked += blk;
            }
            CHECK(blocked == 0, "embree: %u of 20000 segments blocked in an empty room", blocked);
        } else {
            CHECK(0, "rad_embree_create on the room failed");
        }
        rad_embree_destroy(re);
        rad_scene_destroy(rs);
    }
    CHECK_RESULT(rad_embree_intersect(NULL, 1, o, d, NULL, h2), RAD_ERROR_INVALID_ARGUMENT);
    {
        rad_embree *none = (rad_embree *)&info; /* must be reset to NULL on failure */
        CHECK_RESULT(rad_embree_create(NULL, &none), RAD_ERROR_INVALID_ARGUMENT);
        CHECK(none == NULL, "out not cleared on failure");
    }
out:
    TEST_END();
    rad_embree_destroy(e);
    rad_scene_destroy(s);
    free(soup); free(o); free(d); free(from); free(to); free(b1); free(b2); free(h1); free(h2);
}
#endif

/* ------------------------------------------------------------------ speed report */
static void test_speed(void)
{
    const uint32_t nt = 331000, rays = 200000;
    float *soup = make_soup(nt, 0, 0.004f);
    float *o = (float *)malloc(sizeof(float) * 3 * rays), *to = (float *)malloc(sizeof(float) * 3 * rays);
    uint8_t *blk = (uint8_t *)malloc(rays);
    rad__bvh *bvh = NULL;
    double t0, tb, tr, ts;
    uint32_t i, hits = 0, nblk = 0;

    TEST_BEGIN("bvh_331k_random_triangles");
    t0 = rad_test_now();
    CHECK_RESULT(rad__bvh_build(NULL, soup, nt, &bvh), RAD_OK);
    tb = rad_test_now() - t0;
    if (!bvh) goto out;
    for (i = 0; i < rays; ++i) {
        float d[3];
        random_ray(o + 3 * i, d);
        to[3 * i] = o[3 * i] + d[0];
        to[3 * i + 1] = o[3 * i + 1] + d[1];
        to[3 * i + 2] = o[3 * i + 2] + d[2];
    }
    t0 = rad_test_now();
    for (i = 0; i < rays; ++i) {
        float d[3], t;
        uint32_t tri;
        d[0] = to[3 * i] - o[3 * i];
        d[1] = to[3 * i + 1] - o[3 * i + 1];
        d[2] = to[3 * i + 2] - o[3 * i + 2];
        hits += (uint32_t)rad__bvh_intersect(bvh, o + 3 * i, d, 0.0f, 3.4e38f, &t, &tri, NULL, NULL);
    }
    tr = rad_test_now() - t0;
    t0 = rad_test_now();
    rad__bvh_segments_occluded(bvh, rays, o, to, blk);
    ts = rad_test_now() - t0;
    for (i = 0; i < rays; ++i) nblk += blk[i];
    printf("  %u random triangles: build %.3f s; closest hit %.2f Mrays/s (%u hits); "
           "segments %.2f M/s (%u blocked), one thread\n",
           nt, tb, rays / tr * 1e-6, hits, rays / ts * 1e-6, nblk);
    /* how long the build may take (a quadratic build): tests/perf/perf_speed.c (make bench) */
    {
        /* DDA through a 64^3 grid with 3% of the cells occupied */
        rad__patches p;
        uint8_t *bits = (uint8_t *)calloc((64 * 64 * 64 + 7) / 8, 1);
        memset(&p, 0, sizeof p);
        p.h = 1.0f / 64.0f;
        p.dims[0] = p.dims[1] = p.dims[2] = 64;
        p.occupied = bits;
        for (i = 0; i < 64 * 64 * 64; ++i)
            if (rnd() < 0.03) bits[i >> 3] |= (uint8_t)(1u << (i & 7u));
        t0 = rad_test_now();
        rad__dda_segments_occluded(&p, rays, o, to, blk);
        ts = rad_test_now() - t0;
        for (i = 0, nblk = 0; i < rays; ++i) nblk += blk[i];
        printf("  DDA 64^3 grid, 3%% occupied: %.2f M segments/s (%u blocked)\n", rays / ts * 1e-6, nblk);
        free(bits);
    }
out:
    TEST_END();
    rad__bvh_destroy(NULL, bvh);
    free(soup); free(o); free(to); free(blk);
}

int main(void)
{
    test_bvh_brute();
    test_segments();
    test_dda();
#ifdef RAD_HAVE_EMBREE
    test_embree();
#else
    TEST_SKIP("embree_agrees_with_bvh", "built without RAD_HAVE_EMBREE");
#endif
    test_speed();
    return TEST_EXIT();
}
