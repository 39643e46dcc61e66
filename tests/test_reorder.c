/* test_reorder.c - symmetric reordering of the 8-bit transfer matrix (rad/reorder.c):
 * permutation helpers, the objective, every method's output on a synthetic room whose matrix
 * looks like a log-scaled multi-bounce S (walls, floor, ceiling, a partition with a door gap
 * and a block), the expected ranking CHAIN <= CURVE <= random, SKETCH close to CHAIN,
 * determinism across thread counts, error paths and out-of-memory cleanup, and a report of
 * times, costs and a BC1-like block error per method. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include "reorder.h"
#include "helpers.h"
#include "test.h"
#include "threads.h"


/* Under a sanitizer the timing report would take minutes: skipped there. */
#if defined(__SANITIZE_ADDRESS__)
#define SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define SANITIZED 1
#endif
#endif
#ifndef SANITIZED
#define SANITIZED 0
#endif

/* ------------------------------------------------------------ helpers */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint64_t urand64(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

static void *xmalloc(size_t size)
{
    void *p = malloc(size ? size : 1);
    if (!p) {
        printf("FAIL test_reorder: out of memory in the test\n");
        exit(1);
    }
    return p;
}

/* Allocator that counts live blocks and can fail the k-th allocation. */
typedef struct count_alloc {
    long live, calls, fail_at;
} count_alloc;
static void *ca_alloc(size_t size, void *user)
{
    count_alloc *c = (count_alloc *)user;
    c->calls++;
    if (c->fail_at > 0 && c->calls == c->fail_at) return NULL;
    c->live++;
    return malloc(size);
}
static void ca_free(void *p, void *user)
{
    count_alloc *c = (count_alloc *)user;
    c->live--;
    free(p);
}

/* ------------------------------------------------------------ synthetic room */
/* 8 x 3 x 6 m box (y up), a partition at x = 4 over z < 4 (door gap z in [4,6]), both sides
 * patched, and a 1 m block on the floor; patches on an h-grid per face, the floor under the
 * block removed; sorted by voxel key (cell * 6 + axis) like the bake's generation order. */
typedef struct room {
    uint32_t n;
    float *pos, *nrm, *area, *rho; /* rho: 3 per patch */
    uint8_t *axis;
} room;

typedef struct face {
    float o[3], u[3], v[3], nrm[3];
    uint8_t axis;
    float rho[3];
} face;

static void room_free(room *r)
{
    free(r->pos);
    free(r->nrm);
    free(r->area);
    free(r->rho);
    free(r->axis);
}

static const float BLK0[3] = {1.5f, 0.0f, 1.5f}, BLK1[3] = {2.5f, 1.0f, 2.5f};

typedef struct tmp_patch {
    uint64_t key;
    float pos[3], nrm[3], area, rho[3];
    uint8_t axis;
} tmp_patch;

static int tmp_cmp(const void *a, const void *b)
{
    const tmp_patch *x = (const tmp_patch *)a, *y = (const tmp_patch *)b;
    return x->key < y->key ? -1 : (x->key > y->key);
}

static void room_make(double h, uint32_t max_n, room *r)
{
    face F[13];
    int nf = 0, f;
    size_t cap = 0, cnt = 0;
    tmp_patch *tp = NULL;
    uint32_t dimx = (uint32_t)ceil(8.0 / h) + 1, dimy = (uint32_t)ceil(3.0 / h) + 1;
    uint32_t i;
#define FACE(ox, oy, oz, ux, uy, uz, vx, vy, vz, nx, ny, nz, ax, r0, r1, r2) do { \
        face *q = &F[nf++]; \
        q->o[0] = ox; q->o[1] = oy; q->o[2] = oz; q->u[0] = ux; q->u[1] = uy; q->u[2] = uz; \
        q->v[0] = vx; q->v[1] = vy; q->v[2] = vz; q->nrm[0] = nx; q->nrm[1] = ny; q->nrm[2] = nz; \
        q->axis = ax; q->rho[0] = r0; q->rho[1] = r1; q->rho[2] = r2; } while (0)
    FACE(0, 0, 0, 8, 0, 0, 0, 0, 6, 0, 1, 0, 2, 0.6f, 0.5f, 0.4f);      /* floor */
    FACE(0, 3, 0, 8, 0, 0, 0, 0, 6, 0, -1, 0, 3, 0.8f, 0.8f, 0.8f);     /* ceiling */
    FACE(0, 0, 0, 0, 3, 0, 0, 0, 6, 1, 0, 0, 0, 0.7f, 0.2f, 0.2f);      /* x = 0 */
    FACE(8, 0, 0, 0, 3, 0, 0, 0, 6, -1, 0, 0, 1, 0.2f, 0.7f, 0.2f);     /* x = 8 */
    FACE(0, 0, 0, 8, 0, 0, 0, 3, 0, 0, 0, 1, 4, 0.7f, 0.7f, 0.6f);      /* z = 0 */
    FACE(0, 0, 6, 8, 0, 0, 0, 3, 0, 0, 0, -1, 5, 0.5f, 0.5f, 0.7f);     /* z = 6 */
    FACE(3.99f, 0, 0, 0, 3, 0, 0, 0, 4, -1, 0, 0, 1, 0.6f, 0.6f, 0.6f); /* partition, -x side */
    FACE(4.01f, 0, 0, 0, 3, 0, 0, 0, 4, 1, 0, 0, 0, 0.6f, 0.6f, 0.6f);  /* partition, +x side */
    FACE(1.5f, 1, 1.5f, 1, 0, 0, 0, 0, 1, 0, 1, 0, 2, 0.7f, 0.2f, 0.2f); /* block top */
    FACE(1.5f, 0, 1.5f, 0, 1, 0, 0, 0, 1, -1, 0, 0, 1, 0.7f, 0.2f, 0.2f);
    FACE(2.5f, 0, 1.5f, 0, 1, 0, 0, 0, 1, 1, 0, 0, 0, 0.7f, 0.2f, 0.2f);
    FACE(1.5f, 0, 1.5f, 1, 0, 0, 0, 1, 0, 0, 0, -1, 5, 0.7f, 0.2f, 0.2f);
    FACE(1.5f, 0, 2.5f, 1, 0, 0, 0, 1, 0, 0, 0, 1, 4, 0.7f, 0.2f, 0.2f);
#undef FACE
    for (f = 0; f < nf; ++f) {
        const face *q = &F[f];
        double lu = sqrt(RAD__DOT(q->u, q->u)), lv = sqrt(RAD__DOT(q->v, q->v));
        int nu = (int)ceil(lu / h - 1e-9), nv = (int)ceil(lv / h - 1e-9), a, b, k;
        for (a = 0; a < nu; ++a) {
            for (b = 0; b < nv; ++b) {
                tmp_patch *t;
                double su = (a + 0.5) / nu, sv = (b + 0.5) / nv;
                float p[3];
                uint32_t c[3];
                for (k = 0; k < 3; ++k) p[k] = (float)(q->o[k] + su * q->u[k] + sv * q->v[k]);
                /* floor hidden under the block */
                if (f == 0 && p[0] > BLK0[0] && p[0] < BLK1[0] && p[2] > BLK0[2] && p[2] < BLK1[2])
                    continue;
                if (cnt == cap) {
                    cap = cap ? 2 * cap : 1024;
                    tp = (tmp_patch *)realloc(tp, cap * sizeof *tp);
                    if (!tp) {
                        printf("FAIL test_reorder: out of memory in the test\n");
                        exit(1);
                    }
                }
                t = &tp[cnt++];
                for (k = 0; k < 3; ++k) {
                    t->pos[k] = p[k];
                    t->nrm[k] = q->nrm[k];
                    t->rho[k] = q->rho[k];
                    c[k] = (uint32_t)floor(p[k] / h);
                }
                t->area = (float)(lu * lv / (nu * nv));
                t->axis = q->axis;
                t->key = (uint64_t)(c[0] + dimx * (c[1] + dimy * c[2])) * 6u + q->axis;
                t->key = (t->key << 20) | (cnt - 1); /* unique: a fixed order under qsort */
            }
        }
    }
    qsort(tp, cnt, sizeof *tp, tmp_cmp);
    if (max_n && cnt > max_n) cnt = max_n;
    r->n = (uint32_t)cnt;
    r->pos = (float *)xmalloc(cnt * 3 * sizeof(float));
    r->nrm = (float *)xmalloc(cnt * 3 * sizeof(float));
    r->rho = (float *)xmalloc(cnt * 3 * sizeof(float));
    r->area = (float *)xmalloc(cnt * sizeof(float));
    r->axis = (uint8_t *)xmalloc(cnt);
    for (i = 0; i < cnt; ++i) {
        memcpy(r->pos + 3 * i, tp[i].pos, sizeof tp[i].pos);
        memcpy(r->nrm + 3 * i, tp[i].nrm, sizeof tp[i].nrm);
        memcpy(r->rho + 3 * i, tp[i].rho, sizeof tp[i].rho);
        r->area[i] = tp[i].area;
        r->axis[i] = tp[i].axis;
    }
    free(tp);
}

static int seg_blocked(const float *a, const float *b)
{
    double t0 = 1e-4, t1 = 1.0 - 1e-4;
    int k;
    /* partition: plane x = 4, z < 4 */
    if ((a[0] - 4.0) * (b[0] - 4.0) < 0.0) {
        double t = (4.0 - a[0]) / (b[0] - a[0]);
        if (a[2] + t * (b[2] - a[2]) < 4.0) return 1;
    }
    /* block (shrunk a little so that its own patches do not block themselves) */
    for (k = 0; k < 3; ++k) {
        double lo = BLK0[k] + 1e-3, hi = BLK1[k] - 1e-3, d = b[k] - a[k];
        if (fabs(d) < 1e-12) {
            if (a[k] < lo || a[k] > hi) return 0;
        } else {
            double u = (lo - a[k]) / d, w = (hi - a[k]) / d;
            if (u > w) {
                double s = u;
                u = w;
                w = s;
            }
            if (u > t0) t0 = u;
            if (w < t1) t1 = w;
            if (t0 > t1) return 0;
        }
    }
    return 1;
}

/* values[(i n + j) C + c] = 255 (ln m + 16) / 16 clamped, m = rho_j (F_ij + ambient_ij):
 * a point-to-point form factor with occlusion plus a smooth multi-bounce floor. */
static uint8_t *room_matrix(const room *r, uint32_t C)
{
    uint32_t n = r->n, i, j, c;
    uint8_t *v = (uint8_t *)xmalloc((size_t)n * n * C);
    double atot = 0;
    for (i = 0; i < n; ++i) atot += r->area[i];
    for (i = 0; i < n; ++i) {
        const float *pi = r->pos + 3 * i, *ni = r->nrm + 3 * i;
        for (j = 0; j < n; ++j) {
            const float *pj = r->pos + 3 * j, *nj = r->nrm + 3 * j;
            double d[3], r2, ci, cj, ff = 0.0, amb, dist;
            int occ;
            d[0] = pj[0] - pi[0];
            d[1] = pj[1] - pi[1];
            d[2] = pj[2] - pi[2];
            r2 = RAD__DOT(d, d);
            dist = sqrt(r2);
            occ = i != j && seg_blocked(pi, pj);
            if (i != j && r2 > 0) {
                ci = RAD__DOT(ni, d) / dist;
                cj = -RAD__DOT(nj, d) / dist;
                if (ci > 0 && cj > 0 && !occ) ff = ci * cj * r->area[j] / (3.14159265358979 * r2 + r->area[j]);
            }
            amb = 0.3 * r->area[j] / atot * (0.5 + 0.5 * exp(-dist / 4.0)) * (occ ? 0.6 : 1.0);
            for (c = 0; c < C; ++c) {
                double rho = C == 1 ? (r->rho[3 * j] + r->rho[3 * j + 1] + r->rho[3 * j + 2]) / 3.0
                                    : r->rho[3 * j + c];
                double m = rho * (ff + amb), q = 255.0 * (log(m) + 16.0) / 16.0;
                v[((size_t)i * n + j) * C + c] = (uint8_t)(q <= 0 ? 0 : q >= 255 ? 255 : q + 0.5);
            }
        }
    }
    return v;
}

static void random_perm(uint32_t n, uint32_t *p)
{
    uint32_t i;
    for (i = 0; i < n; ++i) p[i] = i;
    for (i = n; i > 1; --i) {
        uint32_t j = (uint32_t)(urand64() % i), t = p[i - 1];
        p[i - 1] = p[j];
        p[j] = t;
    }
}

/* BC1-like error of the permuted matrix: per 4x4 block and channel, 4 evenly spaced levels
 * between least-squares endpoints (min/max, then 3 rounds of select + refit). q5: the
 * endpoints then go to the 5-bit levels of BC1's red/blue ((q << 3) | (q >> 2)), trying the
 * level below and above each, and the output is rounded to integers as a decoder's.
 * Returns the RMSE in 8-bit levels over the full blocks. */
static double fit_levels(const double x[16], double e0, double e1, int round_out)
{
    double se = 0;
    int t, k;
    for (t = 0; t < 16; ++t) {
        double best = 1e300;
        for (k = 0; k < 4; ++k) {
            double y = e0 + (e1 - e0) * k / 3.0, d;
            if (round_out) y = floor(y + 0.5);
            d = (y - x[t]) * (y - x[t]);
            if (d < best) best = d;
        }
        se += best;
    }
    return se;
}

static double block_error(const double x[16], int q5)
{
    double e0 = 1e9, e1 = -1e9, w[16];
    int t, it;
    for (t = 0; t < 16; ++t) {
        if (x[t] < e0) e0 = x[t];
        if (x[t] > e1) e1 = x[t];
    }
    for (it = 0; it < 3 && e1 > e0; ++it) {
        double sw = 0, sww = 0, sx = 0, swx = 0, det;
        for (t = 0; t < 16; ++t) {
            double q = floor(3.0 * (x[t] - e0) / (e1 - e0) + 0.5);
            w[t] = (q < 0 ? 0 : q > 3 ? 3 : q) / 3.0;
            sw += w[t];
            sww += w[t] * w[t];
            sx += x[t];
            swx += w[t] * x[t];
        }
        det = 16.0 * sww - sw * sw;
        if (fabs(det) > 1e-12) {
            double b = (16.0 * swx - sw * sx) / det, a = (sx - b * sw) / 16.0;
            e0 = a;
            e1 = a + b;
        }
    }
    if (!q5) return fit_levels(x, e0, e1, 0);
    {
        double lv[2][2], best = 1e300;
        int k, i, j;
        for (k = 0; k < 2; ++k) {
            double e = k ? e1 : e0;
            int q;
            lv[k][0] = 0;
            lv[k][1] = 255;
            for (q = 0; q < 32; ++q) {
                double l = (double)((q << 3) | (q >> 2));
                if (l <= e) lv[k][0] = l;
                if (l >= e && l < lv[k][1]) lv[k][1] = l;
            }
        }
        for (i = 0; i < 2; ++i)
            for (j = 0; j < 2; ++j) {
                double se = fit_levels(x, lv[0][i], lv[1][j], 1);
                if (se < best) best = se;
            }
        return best;
    }
}

static double bc1_like_rmse(const uint8_t *v, uint32_t n, uint32_t C, const uint32_t *perm, int q5)
{
    uint32_t nb = n / 4, bi, bj, c, t;
    double se = 0.0;
    size_t cnt = 0;
    for (bi = 0; bi < nb; ++bi)
        for (bj = 0; bj < nb; ++bj)
            for (c = 0; c < C; ++c) {
                double x[16];
                for (t = 0; t < 16; ++t)
                    x[t] = v[((size_t)perm[4 * bi + t / 4] * n + perm[4 * bj + t % 4]) * C + c];
                se += block_error(x, q5);
                cnt += 16;
            }
    return cnt ? sqrt(se / (double)cnt) : 0.0;
}

/* The objective from its definition, on the explicitly permuted matrix. */
static double brute_cost(const uint8_t *v, uint32_t n, uint32_t C, const uint32_t *perm)
{
    double s = 0;
    uint32_t i, j, c;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j)
            for (c = 0; c < C; ++c) {
                int x = v[((size_t)perm[i] * n + perm[j]) * C + c];
                if (i + 1 < n) s += abs(x - (int)v[((size_t)perm[i + 1] * n + perm[j]) * C + c]);
                if (j + 1 < n) s += abs(x - (int)v[((size_t)perm[i] * n + perm[j + 1]) * C + c]);
            }
    return s;
}

static rad_hooks hooks_threads(int *nt)
{
    rad_hooks h;
    memset(&h, 0, sizeof h);
    h.parallel_for = rad_threads_parallel_for;
    h.parallel_user = nt;
    return h;
}

static const char *method_name(int m)
{
    switch (m) {
    case RAD_REORDER_NONE: return "none";
    case RAD_REORDER_CURVE: return "curve";
    case RAD_REORDER_CHAIN: return "chain";
    case RAD_REORDER_SKETCH: return "sketch";
    default: return "chain/sketch";
    }
}

/* ------------------------------------------------------------ tests */
static void test_perm_helpers(void)
{
    uint32_t p[8] = {3, 1, 4, 0, 2, 7, 6, 5}, inv[8], i;
    uint32_t *big;
    const uint32_t nbig = 200000;
    TEST_BEGIN("reorder perm_valid / perm_invert");
    CHECK(rad__perm_valid(8, p), "valid");
    CHECK(rad__perm_valid(0, NULL), "n = 0 is valid");
    CHECK(!rad__perm_valid(3, NULL), "NULL");
    rad__perm_invert(8, p, inv);
    for (i = 0; i < 8; ++i) CHECK(inv[p[i]] == i && p[inv[i]] == i, "inverse at %u", i);
    p[2] = 1;
    CHECK(!rad__perm_valid(8, p), "duplicate");
    p[2] = 8;
    CHECK(!rad__perm_valid(8, p), "out of range");
    p[2] = 4;
    /* beyond one 65536-value window of the bitmap */
    big = (uint32_t *)xmalloc(nbig * sizeof *big);
    for (i = 0; i < nbig; ++i) big[i] = nbig - 1 - i;
    CHECK(rad__perm_valid(nbig, big), "large reversed");
    big[10] = big[nbig - 3]; /* value 2 twice (first window) */
    CHECK(!rad__perm_valid(nbig, big), "large duplicate in window 0");
    big[10] = nbig - 11;
    big[5] = big[nbig - 150001]; /* value 150000 twice (third window) */
    CHECK(!rad__perm_valid(nbig, big), "large duplicate in window 2");
    free(big);
    TEST_END();
}

static void test_permute_matrix(void)
{
    static const size_t sizes[4] = {1, 3, 4, 12};
    uint32_t n = 37, perm[37], inv[37], i, j;
    int nt = 3, s;
    rad_hooks h = hooks_threads(&nt);
    TEST_BEGIN("reorder permute_matrix (perm then inverse = identity)");
    random_perm(n, perm);
    rad__perm_invert(n, perm, inv);
    for (s = 0; s < 4; ++s) {
        size_t es = sizes[s], bytes = (size_t)n * n * es, k;
        unsigned char *a = (unsigned char *)xmalloc(bytes), *b = (unsigned char *)xmalloc(bytes),
                      *c = (unsigned char *)xmalloc(bytes);
        for (k = 0; k < bytes; ++k) a[k] = (unsigned char)urand64();
        CHECK_RESULT(rad__permute_matrix(&h, n, es, a, perm, b), RAD_OK);
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j)
                CHECK(memcmp(b + ((size_t)i * n + j) * es, a + ((size_t)perm[i] * n + perm[j]) * es, es) == 0,
                      "es %u at %u,%u", (unsigned)es, i, j);
        CHECK_RESULT(rad__permute_matrix(NULL, n, es, b, inv, c), RAD_OK);
        CHECK(memcmp(a, c, bytes) == 0, "round trip, elem_size %u", (unsigned)es);
        CHECK_RESULT(rad__permute_matrix(NULL, n, es, a, perm, a), RAD_ERROR_INVALID_ARGUMENT);
        free(a);
        free(b);
        free(c);
    }
    {
        uint32_t bad[3] = {0, 0, 1};
        unsigned char x[9], y[9];
        memset(x, 0, sizeof x);
        CHECK_RESULT(rad__permute_matrix(NULL, 3, 1, x, bad, y), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad__permute_matrix(NULL, 3, 0, x, perm, y), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad__permute_matrix(NULL, 3, 1, NULL, perm, y), RAD_ERROR_INVALID_ARGUMENT);
        CHECK_RESULT(rad__permute_matrix(NULL, 0, 1, NULL, NULL, NULL), RAD_OK);
    }
    TEST_END();
}

/* n = 1, 2, 3, 17, 500: every method gives a permutation; NONE is the identity; the cost
 * matches its definition. */
static void test_all_methods_valid(void)
{
    static const uint32_t ns[5] = {1, 2, 3, 17, 500};
    int nt = 2, k, method;
    rad_hooks h = hooks_threads(&nt);
    TEST_BEGIN("reorder every method (and block 4) returns a permutation (n = 1, 2, 3, 17, 500); NONE = identity");
    for (k = 0; k < 5; ++k) {
        room r;
        uint32_t n, C, i;
        uint8_t *v;
        uint32_t *perm;
        room_make(0.25, ns[k], &r);
        n = r.n;
        CHECK(n == ns[k], "room has %u patches, wanted %u", n, ns[k]);
        for (C = 1; C <= 3; C += 2) {
            rad__reorder_input in;
            v = room_matrix(&r, C);
            perm = (uint32_t *)xmalloc(n * sizeof *perm);
            memset(&in, 0, sizeof in);
            in.n = n;
            in.pos = r.pos;
            in.axis = r.axis;
            in.values = v;
            in.channels = C;
            in.time_budget_s = 0.2;
            for (method = RAD_REORDER_NONE; method <= RAD_REORDER_SKETCH + 2; ++method) {
                in.block = method > RAD_REORDER_SKETCH ? 4 : 0;
                memset(perm, 0xFF, n * sizeof *perm);
                CHECK_RESULT(rad__reorder(&h, method > RAD_REORDER_SKETCH ? method - 2 : method, &in, perm), RAD_OK);
                CHECK(rad__perm_valid(n, perm), "n %u C %u method %s block %u", n, C, method_name(method), in.block);
                if (method == RAD_REORDER_NONE)
                    for (i = 0; i < n; ++i) CHECK(perm[i] == i, "identity at %u", i);
                if (n <= 17) {
                    double c0 = rad__reorder_cost(&in, perm), c1 = brute_cost(v, n, C, perm);
                    CHECK_NEAR(c0, c1, 0.0);
                }
            }
            free(perm);
            free(v);
        }
        room_free(&r);
    }
    TEST_END();
}

static void test_curve(void)
{
    /* 16^3 lattice in class 0: the quantised cells fall in distinct cells of the level-4
     * Hilbert partition, so consecutive points of the order must be lattice neighbours. */
    uint32_t n = 4096, i, *perm = (uint32_t *)xmalloc(4096 * sizeof *perm), bad = 0;
    float *pos = (float *)xmalloc(3 * 4096 * sizeof *pos);
    uint8_t *axis = (uint8_t *)xmalloc(4096);
    rad__reorder_input in;
    TEST_BEGIN("reorder CURVE: Hilbert steps are unit steps; classes sorted");
    for (i = 0; i < n; ++i) {
        pos[3 * i] = (float)(i % 16);
        pos[3 * i + 1] = (float)((i / 16) % 16);
        pos[3 * i + 2] = (float)(i / 256);
        axis[i] = 0;
    }
    memset(&in, 0, sizeof in);
    in.n = n;
    in.pos = pos;
    in.axis = axis;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, perm), RAD_OK);
    CHECK(rad__perm_valid(n, perm), "valid");
    for (i = 0; i + 1 < n; ++i) {
        const float *a = pos + 3 * perm[i], *b = pos + 3 * perm[i + 1];
        double d = fabs(a[0] - b[0]) + fabs(a[1] - b[1]) + fabs(a[2] - b[2]);
        if (d != 1.0) bad++;
    }
    CHECK(bad == 0, "%u non-unit steps", bad);
    /* classes: sorted by axis first, whatever the position */
    for (i = 0; i < n; ++i) axis[i] = (uint8_t)((i * 7u) % 6u);
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, perm), RAD_OK);
    for (i = 0; i + 1 < n; ++i) CHECK(axis[perm[i]] <= axis[perm[i + 1]], "class order at %u", i);
    /* without positions: by class, then index */
    in.pos = NULL;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, perm), RAD_OK);
    for (i = 0; i + 1 < n; ++i)
        CHECK(axis[perm[i]] < axis[perm[i + 1]] || (axis[perm[i]] == axis[perm[i + 1]] && perm[i] < perm[i + 1]),
              "class then index at %u", i);
    free(perm);
    free(pos);
    free(axis);
    TEST_END();
}

static void test_errors(void)
{
    uint32_t perm[4];
    float pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    uint8_t axis[4] = {0, 1, 2, 6}, v[16];
    rad__reorder_input in;
    TEST_BEGIN("reorder error paths");
    memset(v, 7, sizeof v);
    memset(&in, 0, sizeof in);
    in.n = 4;
    in.pos = pos;
    in.axis = axis;
    in.channels = 1;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    axis[3] = 5;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, perm), RAD_OK);
    CHECK_RESULT(rad__reorder(NULL, 4, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__reorder(NULL, -1, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, NULL, perm), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, NULL), RAD_ERROR_INVALID_ARGUMENT);
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, perm), RAD_ERROR_INVALID_ARGUMENT);  /* values NULL */
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_SKETCH, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    in.values = v;
    in.channels = 0;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    in.channels = 5;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    in.channels = 1;
    in.block = 17;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, perm), RAD_ERROR_INVALID_ARGUMENT);
    in.block = 4;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, perm), RAD_OK);
    CHECK(rad__perm_valid(4, perm), "constant matrix");
    in.block = 0;
    pos[4] = (float)strtod("nan", NULL);
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CURVE, &in, perm), RAD_ERROR_NONFINITE);
    pos[4] = 0;
    in.n = 0;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, NULL), RAD_OK);
    in.n = 4;
    CHECK(rad__reorder_cost(NULL, perm) < 0, "cost NULL input");
    CHECK(rad__reorder_cost(&in, NULL) < 0, "cost NULL perm");
    perm[0] = 9;
    CHECK(rad__reorder_cost(&in, perm) < 0, "cost bad perm");
    in.values = NULL;
    perm[0] = 0;
    CHECK(rad__reorder_cost(&in, perm) < 0, "cost NULL values");
    TEST_END();
}

/* Every allocation failing in turn: OUT_OF_MEMORY and nothing leaked. */
static void test_oom(void)
{
    room r;
    uint8_t *v;
    uint32_t *perm;
    int method;
    TEST_BEGIN("reorder out-of-memory at every allocation frees everything");
    room_make(0.5, 300, &r);
    v = room_matrix(&r, 3);
    perm = (uint32_t *)xmalloc(r.n * sizeof *perm);
    for (method = RAD_REORDER_CURVE; method <= RAD_REORDER_SKETCH; ++method) {
        count_alloc ca;
        rad_hooks h;
        rad__reorder_input in;
        long total, k;
        memset(&in, 0, sizeof in);
        in.n = r.n;
        in.pos = r.pos;
        in.axis = r.axis;
        in.values = v;
        in.channels = 3;
        in.time_budget_s = 0.05;
        in.block = 4;
        memset(&h, 0, sizeof h);
        memset(&ca, 0, sizeof ca);
        h.allocator.alloc = ca_alloc;
        h.allocator.free = ca_free;
        h.allocator.user = &ca;
        CHECK_RESULT(rad__reorder(&h, method, &in, perm), RAD_OK);
        CHECK(ca.live == 0, "%ld blocks leaked (%s)", ca.live, method_name(method));
        total = ca.calls;
        for (k = 1; k <= total; ++k) {
            memset(&ca, 0, sizeof ca);
            ca.fail_at = k;
            CHECK_RESULT(rad__reorder(&h, method, &in, perm), RAD_ERROR_OUT_OF_MEMORY);
            CHECK(ca.live == 0, "%ld blocks leaked, failing allocation %ld (%s)", ca.live, k, method_name(method));
        }
    }
    free(perm);
    free(v);
    room_free(&r);
    TEST_END();
}

/* Same permutation whatever the thread count. */
static void test_determinism(void)
{
    room r;
    uint8_t *v;
    uint32_t *p1, *p4;
    int nt1 = 1, nt4 = 4, method;
    rad_hooks h1 = hooks_threads(&nt1), h4 = hooks_threads(&nt4);
    TEST_BEGIN("reorder deterministic across thread counts");
    room_make(0.6, 0, &r);
    v = room_matrix(&r, 3);
    p1 = (uint32_t *)xmalloc(r.n * sizeof *p1);
    p4 = (uint32_t *)xmalloc(r.n * sizeof *p4);
    for (method = RAD_REORDER_CURVE; method <= RAD_REORDER_SKETCH; ++method) {
        rad__reorder_input in;
        memset(&in, 0, sizeof in);
        in.n = r.n;
        in.pos = r.pos;
        in.axis = r.axis;
        in.values = v;
        in.channels = 3;
        in.time_budget_s = 0.2;
        in.block = method == RAD_REORDER_SKETCH ? 4 : 0;
        CHECK_RESULT(rad__reorder(&h1, method, &in, p1), RAD_OK);
        CHECK_RESULT(rad__reorder(&h4, method, &in, p4), RAD_OK);
        CHECK(memcmp(p1, p4, r.n * sizeof *p1) == 0, "%s differs", method_name(method));
        CHECK_RESULT(rad__reorder(NULL, method, &in, p4), RAD_OK);
        CHECK(memcmp(p1, p4, r.n * sizeof *p1) == 0, "%s differs serial", method_name(method));
    }
    free(p1);
    free(p4);
    free(v);
    room_free(&r);
    TEST_END();
}

typedef struct method_result {
    double cost, time, rmse, rmse5;
} method_result;

/* with_rmse: 0 none, 1 the float-endpoint proxy, 2 also the 5-bit one (slow at n = 4000).
 * Rows of the report: the four methods, CHAIN with block = 4, and a random order. */
enum { R_NONE, R_CURVE, R_CHAIN, R_SKETCH, R_BLOCK, R_RANDOM, R_COUNT };
static const char *row_name(int k)
{
    static const char *names[R_COUNT] = {"none", "curve", "chain", "sketch", "chain+block4", "random"};
    return names[k];
}

static void run_methods(const room *r, const uint8_t *v, uint32_t C, int nt, double budget,
                        int with_rmse, method_result res[R_COUNT])
{
    uint32_t n = r->n, *perm = (uint32_t *)xmalloc(n * sizeof *perm);
    rad_hooks h = hooks_threads(&nt);
    rad__reorder_input in;
    int k;
    memset(&in, 0, sizeof in);
    in.n = n;
    in.pos = r->pos;
    in.axis = r->axis;
    in.values = v;
    in.channels = C;
    in.time_budget_s = budget;
    for (k = 0; k < R_COUNT; ++k) {
        double t0 = rad_test_now();
        res[k].cost = res[k].time = res[k].rmse = res[k].rmse5 = -1;
        in.block = k == R_BLOCK ? 4 : 0;
        if (k == R_RANDOM) {
            random_perm(n, perm);
        } else if (rad__reorder(&h, k == R_BLOCK ? RAD_REORDER_CHAIN : RAD_REORDER_NONE + k, &in, perm) != RAD_OK ||
                   !rad__perm_valid(n, perm)) {
            res[k].cost = -2;
            continue;
        }
        res[k].time = rad_test_now() - t0;
        res[k].cost = rad__reorder_cost(&in, perm);
        if (with_rmse >= 1) res[k].rmse = bc1_like_rmse(v, n, C, perm, 0);
        if (with_rmse >= 2) res[k].rmse5 = bc1_like_rmse(v, n, C, perm, 1);
    }
    free(perm);
}

static void print_results(const char *label, uint32_t n, uint32_t C, const method_result res[R_COUNT])
{
    int k;
    double per = 2.0 * (n - 1) * (double)n * C; /* neighbour pairs */
    for (k = 0; k < R_COUNT; ++k) {
        if (res[k].cost < 0) continue;
        printf("  %s n=%u C=%u %-12s: %7.3f s  cost/random %.4f  mean neighbour diff %6.3f", label, n, C,
               row_name(k), res[k].time, res[k].cost / res[R_RANDOM].cost, res[k].cost / per);
        if (res[k].rmse >= 0) printf("  BC1-like RMSE %.3f", res[k].rmse);
        if (res[k].rmse5 >= 0) printf(" (5-bit endpoints %.3f)", res[k].rmse5);
        printf("\n");
    }
}

/* The ranking on a room-like matrix, SKETCH close to CHAIN, and block = 4 lowering the
 * BC1-like error; n ~ 1500, 3 channels. */
static void test_quality(void)
{
    room r;
    uint8_t *v;
    method_result res[R_COUNT];
    TEST_BEGIN("reorder quality: cost CHAIN <= CURVE <= random; SKETCH within 5% of CHAIN; block 4 (n ~ 1500)");
    /* n = 1476; under a sanitizer (no vectorised L1, 10x slower) n = 700 and a small budget */
    room_make(SANITIZED ? 0.55 : 0.392, 0, &r);
    v = room_matrix(&r, 3);
    run_methods(&r, v, 3, 4, SANITIZED ? 0.05 : 1.0, 2, res);
    print_results("quality", r.n, 3, res);
    CHECK(SANITIZED || (r.n > 1300 && r.n < 1700), "n = %u", r.n);
    CHECK(res[R_CHAIN].cost <= res[R_CURVE].cost, "chain %.0f curve %.0f", res[R_CHAIN].cost, res[R_CURVE].cost);
    CHECK(res[R_CURVE].cost <= res[R_RANDOM].cost, "curve %.0f random %.0f", res[R_CURVE].cost, res[R_RANDOM].cost);
    CHECK(res[R_SKETCH].cost <= 1.05 * res[R_CHAIN].cost, "sketch %.0f chain %.0f", res[R_SKETCH].cost,
          res[R_CHAIN].cost);
    CHECK(res[R_CHAIN].rmse <= res[R_CURVE].rmse && res[R_CURVE].rmse <= res[R_RANDOM].rmse,
          "BC1-like RMSE chain %.3f curve %.3f random %.3f", res[R_CHAIN].rmse, res[R_CURVE].rmse,
          res[R_RANDOM].rmse);
    CHECK(res[R_BLOCK].rmse < 0.97 * res[R_CHAIN].rmse, "block 4 RMSE %.3f vs chain %.3f", res[R_BLOCK].rmse,
          res[R_CHAIN].rmse);
    CHECK(res[R_BLOCK].cost < res[R_CURVE].cost, "block 4 cost %.0f vs curve %.0f", res[R_BLOCK].cost,
          res[R_CURVE].cost);
    free(v);
    room_free(&r);
    TEST_END();
}

/* The local search pays: CHAIN beats the best plain nearest-neighbour chain over all starts
 * (exact distances computed here, independently of the library). */
static void test_beats_greedy(void)
{
    room r;
    uint8_t *v, *vis;
    uint32_t n, i, j, k, s, *perm, C = 3;
    uint64_t *D, best = UINT64_MAX;
    rad__reorder_input in;
    double chain;
    TEST_BEGIN("reorder CHAIN shorter than the best greedy chain over all starts (n = 500)");
    room_make(0.3, 500, &r);
    n = r.n;
    v = room_matrix(&r, C);
    D = (uint64_t *)xmalloc((size_t)n * n * sizeof *D);
    perm = (uint32_t *)xmalloc(n * sizeof *perm);
    vis = (uint8_t *)xmalloc(n);
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            uint64_t d = 0;
            for (k = 0; k < n * C; ++k) {
                d += (uint64_t)abs((int)v[(size_t)i * n * C + k] - (int)v[(size_t)j * n * C + k]);
                d += (uint64_t)abs((int)v[((size_t)(k / C) * n + i) * C + k % C] - (int)v[((size_t)(k / C) * n + j) * C + k % C]);
            }
            D[(size_t)i * n + j] = d;
        }
    for (s = 0; s < n; ++s) {
        uint64_t len = 0;
        uint32_t cur = s;
        memset(vis, 0, n);
        vis[cur] = 1;
        for (k = 1; k < n; ++k) {
            uint32_t nx = 0;
            uint64_t bd = UINT64_MAX;
            for (j = 0; j < n; ++j)
                if (!vis[j] && D[(size_t)cur * n + j] < bd) {
                    bd = D[(size_t)cur * n + j];
                    nx = j;
                }
            vis[nx] = 1;
            len += bd;
            cur = nx;
        }
        if (len < best) best = len;
    }
    memset(&in, 0, sizeof in);
    in.n = n;
    in.pos = r.pos;
    in.axis = r.axis;
    in.values = v;
    in.channels = C;
    CHECK_RESULT(rad__reorder(NULL, RAD_REORDER_CHAIN, &in, perm), RAD_OK);
    chain = rad__reorder_cost(&in, perm);
    /* the path length under D equals the objective */
    {
        uint64_t len = 0;
        for (i = 0; i + 1 < n; ++i) len += D[(size_t)perm[i] * n + perm[i + 1]];
        CHECK_NEAR(chain, (double)len, 0.0);
    }
    printf("  n=%u: best greedy chain %.0f, CHAIN %.0f (%.1f%% shorter)\n", n, (double)best, chain,
           100.0 * (1.0 - chain / (double)best));
    CHECK(chain < 0.99 * (double)best, "chain %.0f vs greedy %.0f", chain, (double)best);
    free(D);
    free(perm);
    free(vis);
    free(v);
    room_free(&r);
    TEST_END();
}

/* Times for n ~ 1000, 2000 (all methods) and 4000 (CHAIN switches to SKETCH). */
static void test_timings(void)
{
    static const double hs[3] = {0.478, 0.336, 0.236}; /* n = 1029, 1877, 3875 */
    int k, nt = 4;
    if (SANITIZED) { /* the work budget is not in seconds: minutes there, and no timing */
        TEST_SKIP("reorder timings", "built with a sanitizer");
        return;
    }
    TEST_BEGIN("reorder timings n ~ 1000, 2000 (CHAIN exact), 4000 (CHAIN = SKETCH)");
    for (k = 0; k < 3; ++k) {
        room r;
        uint8_t *v;
        method_result res[R_COUNT];
        double t0 = rad_test_now(), tg;
        room_make(hs[k], 0, &r);
        v = room_matrix(&r, 3);
        tg = rad_test_now() - t0;
        run_methods(&r, v, 3, nt, 1.0, r.n < 3000 ? 2 : 1, res);
        printf("TIME reorder n=%u (3 channels, %d threads, budget 1 s; matrix generation %.2f s): none %.4f s, curve %.4f s, chain %.3f s%s, sketch %.3f s, chain+block4 %.3f s\n",
               r.n, nt, tg, res[R_NONE].time, res[R_CURVE].time, res[R_CHAIN].time,
               r.n > RAD_REORDER_EXACT_MAX_N ? " (= sketch above the threshold)" : "", res[R_SKETCH].time,
               res[R_BLOCK].time);
        print_results("timing", r.n, 3, res);
        CHECK(res[R_CHAIN].cost >= 0 && res[R_SKETCH].cost >= 0, "runs failed");
        CHECK(res[R_SKETCH].cost <= res[R_CURVE].cost, "sketch %.0f curve %.0f", res[R_SKETCH].cost,
              res[R_CURVE].cost);
        if (r.n > RAD_REORDER_EXACT_MAX_N)
            CHECK(res[R_CHAIN].cost == res[R_SKETCH].cost, "CHAIN above the threshold is SKETCH");
        free(v);
        room_free(&r);
    }
    TEST_END();
}

int main(void)
{
    test_perm_helpers();
    test_permute_matrix();
    test_all_methods_valid();
    test_curve();
    test_errors();
    test_oom();
    test_determinism();
    test_beats_greedy();
    test_quality();
    test_timings();
    return TEST_EXIT();
}
