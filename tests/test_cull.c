/* test_cull.c - hidden-surface culling checked surface by surface against an independent test.
 *
 * Points are drawn uniformly (by area) over each scene's triangles. Each is classified on its
 * own: visible when one of CULL_CHECK_RAYS random cosine rays from it leaves the scene or
 * reaches a front face (16x the voxelizer's rays, fresh random directions, no sub-cells),
 * hidden otherwise. Then the patches of a culled voxelization are asked whether a kept piece
 * of the point's own triangle still covers it. Measured, as fractions of the scene's area:
 *   wrongly culled = visible but not covered (the error culling may cause: light missing on
 *                    surface someone can see), also weighted by its open fraction;
 *   left           = hidden but covered (harmless: a little work spent on it);
 *   uncovered      = not covered at all, which must agree with the reported culled area.
 * The checker is checked too: without culling every point must be covered.
 * The Cornell box (built in) always runs; the real scenes run when $RAD_SCENES (default
 * ../shared/scenes) has them, else SKIP. */
#include "internal.h"
#include "sceneio.h"
#include "helpers.h"
#include "test.h"
#include "threads.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CULL_CHECK_RAYS 256

static uint64_t rng_state;
static double rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

/* Open rays among CULL_CHECK_RAYS random cosine rays from x (normal n): rays that leave the
 * scene or reach a front face beyond delta. With stop_at_first, stops at the first (0 or 1). */
static int open_rays(const rad_scene *s, const double x[3], const float *n, double eps, double delta,
                     int stop_at_first)
{
    double t1[3], t2[3], nd[3];
    float o[3], d[3];
    int r, k, open = 0;
    nd[0] = n[0];
    nd[1] = n[1];
    nd[2] = n[2];
    rad__frame(nd, t1, t2);
    for (k = 0; k < 3; ++k) o[k] = (float)(x[k] + eps * n[k]);
    for (r = 0; r < CULL_CHECK_RAYS; ++r) {
        double u1 = rnd(), phi = 6.283185307179586 * rnd(), rr = sqrt(u1), z = sqrt(1.0 - u1);
        float th, hu, hv;
        uint32_t tri;
        for (k = 0; k < 3; ++k) d[k] = (float)(rr * cos(phi) * t1[k] + rr * sin(phi) * t2[k] + z * n[k]);
        if (!rad__bvh_intersect(s->bvh, o, d, 0.0f, 3.4e38f, &th, &tri, &hu, &hv) ||
            ((double)th > delta && RAD__DOT(d, s->tri_normals + 3 * (size_t)tri) < 0.0)) {
            ++open;
            if (stop_at_first) return 1;
        }
    }
    return open;
}

/* 1 when a kept piece of triangle t, in the patch of x's class in x's cell or a neighbour
 * (x may sit on a cell face), contains x. */
static int point_covered(const rad__patches *p, uint32_t t, const double x[3], const float *n)
{
    int ax = fabs(n[0]) >= fabs(n[1]) && fabs(n[0]) >= fabs(n[2]) ? 0 : fabs(n[1]) >= fabs(n[2]) ? 1 : 2;
    uint32_t cls = (uint32_t)(2 * ax + (n[ax] < 0.0f ? 1 : 0));
    int64_t c[3];
    int dx, dy, dz, k;
    double tol = 1e-4 * p->h;
    for (k = 0; k < 3; ++k) c[k] = (int64_t)floor((x[k] - p->origin[k]) / p->h);
    for (dz = -1; dz <= 1; ++dz)
        for (dy = -1; dy <= 1; ++dy)
            for (dx = -1; dx <= 1; ++dx) {
                int64_t q[3];
                uint32_t j, pc;
                q[0] = c[0] + dx;
                q[1] = c[1] + dy;
                q[2] = c[2] + dz;
                if (q[0] < 0 || q[1] < 0 || q[2] < 0) continue;
                j = rad__patches_find(p, (uint32_t)q[0], (uint32_t)q[1], (uint32_t)q[2], cls);
                if (j == UINT32_MAX) continue;
                for (pc = p->piece_begin[j]; pc < p->piece_begin[j + 1]; ++pc) {
                    uint32_t v0 = p->piece_vbegin[pc], nv = p->piece_vbegin[pc + 1] - v0, e;
                    int pos = 0, neg = 0;
                    if (p->piece_tri[pc] != t) continue;
                    for (e = 0; e < nv; ++e) {
                        const float *A = p->piece_verts + 3 * (size_t)(v0 + e);
                        const float *B = p->piece_verts + 3 * (size_t)(v0 + (e + 1) % nv);
                        double u[3], w[3], cr[3], s, len;
                        for (k = 0; k < 3; ++k) {
                            u[k] = (double)B[k] - A[k];
                            w[k] = x[k] - A[k];
                        }
                        cr[0] = u[1] * w[2] - u[2] * w[1];
                        cr[1] = u[2] * w[0] - u[0] * w[2];
                        cr[2] = u[0] * w[1] - u[1] * w[0];
                        s = cr[0] * n[0] + cr[1] * n[1] + cr[2] * n[2];
                        len = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
                        if (s > tol * len) pos = 1;
                        if (s < -tol * len) neg = 1;
                    }
                    if (!(pos && neg)) return 1;
                }
            }
    return 0;
}

typedef struct cull_case {
    const char *name, *file; /* file NULL: the built-in Cornell box */
    uint32_t patches, points;
    double max_open_lost;    /* wrongly culled area times its open fraction, fraction of the area */
} cull_case;

static void run_case(const cull_case *cc, const char *root)
{
    char name[96], path[1024], err[512];
    rad_cli_scene cs;
    rad_hooks hooks;
    rad__patches p, p0; /* culled, and the same voxelization without culling */
    rad__voxelize_desc vd;
    int threads = 0;
    double t_cull = 0.0, t_plain = 0.0;
    rad_result r;
    snprintf(name, sizeof name, "cull_surface_by_surface_%s", cc->name);
    if (cc->file) {
        FILE *f;
        snprintf(path, sizeof path, "%s/%s", root, cc->file);
        f = fopen(path, "rb");
        if (!f) {
            TEST_SKIP(name, "scene not found (set RAD_SCENES)");
            return;
        }
        fclose(f);
    } else {
        snprintf(path, sizeof path, "cornell");
    }
    TEST_BEGIN(name);
    memset(&hooks, 0, sizeof hooks);
    memset(&cs, 0, sizeof cs);
    memset(&p, 0, sizeof p);
    memset(&p0, 0, sizeof p0);
    rad_threads_hooks(&hooks, &threads);
    r = rad_cli_scene_load(path, &hooks, &cs, err, sizeof err);
    CHECK(r == RAD_OK, "%s: %s", path, err);
    if (r == RAD_OK) {
        memset(&vd, 0, sizeof vd);
        vd.target_patches = cc->patches;
        vd.samples_per_patch = 16;
        t_plain = rad_test_now();
        r = rad__voxelize(cs.scene, &vd, &p0);
        t_plain = rad_test_now() - t_plain;
        CHECK_RESULT(r, RAD_OK);
        vd.voxel_size = p0.h; /* the same grid */
        vd.cull = 1;
        t_cull = rad_test_now();
        if (r == RAD_OK) r = rad__voxelize(cs.scene, &vd, &p);
        t_cull = rad_test_now() - t_cull;
        CHECK_RESULT(r, RAD_OK);
    }
    if (r == RAD_OK) {
        const rad_scene *s = cs.scene;
        double *cdf = (double *)malloc(sizeof(double) * s->tri_count), acc = 0.0, scale = 0.0, eps, delta;
        uint32_t i, vis_n = 0, wrong = 0, left = 0, uncovered = 0, uncovered0 = 0, N = cc->points;
        double reported = p.culled_area / s->total_area, se, open_lost = 0.0;
        int k;
        for (i = 0; i < s->tri_count; ++i) cdf[i] = (acc += s->tri_areas[i]);
        for (k = 0; k < 3; ++k) {
            double m = fabs((double)s->bmin[k]) > fabs((double)s->bmax[k]) ? fabs((double)s->bmin[k]) : fabs((double)s->bmax[k]);
            if (m > scale) scale = m;
        }
        eps = scale > 0.0 ? 1e-5 * scale : 1e-6; /* the voxelizer's offsets */
        delta = 4.0 * eps;
        rng_state = 0x9E3779B97F4A7C15ull ^ (uint64_t)N;
        for (i = 0; i < N; ++i) {
            double u = rnd() * acc, a = rnd(), b = rnd(), x[3];
            uint32_t lo = 0, hi = s->tri_count - 1, t;
            const float *v, *n;
            int vis, cov, cov0, nopen;
            while (lo < hi) {
                uint32_t mid = lo + (hi - lo) / 2;
                if (cdf[mid] < u) lo = mid + 1;
                else hi = mid;
            }
            t = lo;
            if (a + b > 1.0) {
                a = 1.0 - a;
                b = 1.0 - b;
            }
            v = s->tri_verts + 9 * (size_t)t;
            n = s->tri_normals + 3 * (size_t)t;
            for (k = 0; k < 3; ++k) x[k] = v[k] + a * ((double)v[3 + k] - v[k]) + b * ((double)v[6 + k] - v[k]);
            cov0 = point_covered(&p0, t, x, n);
            cov = point_covered(&p, t, x, n);
            uncovered0 += (uint32_t)!cov0;
            uncovered += (uint32_t)!cov;
            if (!cov0) continue; /* not culling's doing (the checker's own floor, below) */
            /* culled points get every ray: how open the wrongly culled ones are */
            nopen = open_rays(s, x, n, eps, delta, cov);
            vis = nopen > 0;
            vis_n += (uint32_t)vis;
            if (vis && !cov) {
                wrong++;
                open_lost += (double)nopen / CULL_CHECK_RAYS;
            }
            if (!vis && cov) left++;
        }
        se = sqrt(reported * (1.0 - reported) / N);
        printf("  %s, %u patches (voxelized in %.2f s, %.2f s with culling), %u points: hidden %.2f %% of the area "
               "(independent test), culled %.2f %% (reported) / %.2f %% (points that lost their cover); "
               "wrongly culled %.3f %% of the area, their mean open fraction %.3f, i.e. %.3f %% of the area fully "
               "open; hidden but kept %.2f %%; checker floor (uncovered without culling) %.3f %%\n",
               cc->name, p.n, t_plain, t_cull, N, 100.0 * (1.0 - (double)vis_n / (N - uncovered0)), 100.0 * reported,
               100.0 * (uncovered - uncovered0) / N, 100.0 * wrong / N, wrong ? open_lost / wrong : 0.0,
               100.0 * open_lost / N, 100.0 * left / N, 100.0 * uncovered0 / N);
        /* the checker itself: every point is covered when nothing is culled */
        CHECK(uncovered0 <= N / 1000, "uncovered without culling: %u of %u", uncovered0, N);
        /* the accounting: the culled area reported is the area that lost its cover */
        CHECK(fabs((double)(uncovered - uncovered0) / N - reported) <= 4.0 * se + 2e-3,
              "uncovered %.4f vs reported %.4f", (double)(uncovered - uncovered0) / N, reported);
        /* what matters for the light and the image: visible surface lost, weighted by how
         * much of its hemisphere is open (a crevice seen through 1 % of it carries little) */
        CHECK(open_lost / N <= cc->max_open_lost, "wrongly culled, open-weighted: %.4f of the area (max %.4f)",
              open_lost / N, cc->max_open_lost);
        /* culling must catch most of what is hidden, or it is not doing its job */
        CHECK((double)left <= 0.5 * (double)(N - uncovered0 - vis_n) + 4.0 * sqrt((double)N),
              "hidden but kept %u of %u hidden points", left, N - uncovered0 - vis_n);
        free(cdf);
    }
    rad__patches_free(NULL, &p);
    rad__patches_free(NULL, &p0);
    rad_cli_scene_free(&cs);
    TEST_END();
}

int main(void)
{
    /* Two kinds of wrongly culled surface: a mixed sub-cell (h/8 wide) is kept or dropped by
     * its centroid, so a band along every hidden/visible boundary can go either way (fully
     * open points: the Cornell box's only kind), and a crevice whose 16 culling rays all hit
     * back faces although a few percent of its hemisphere is open. The bounds are about twice
     * the measured open-weighted values (docs/accuracy.md, section 4). */
    static const cull_case cases[] = {
        {"cornell", NULL, 1000, 100000, 1e-3},
        {"sibenik", "sibenik/sibenik.obj", 1000, 40000, 4e-3},
        {"conference", "conference/conference.obj", 1000, 40000, 7e-3},
        {"sponza", "sponza/sponza.obj", 1000, 40000, 9e-3},
    };
    const char *root = getenv("RAD_SCENES");
    size_t k;
    if (!root || !root[0]) root = "../shared/scenes";
    for (k = 0; k < sizeof cases / sizeof *cases; ++k) run_case(&cases[k], root);
    return TEST_EXIT();
}
