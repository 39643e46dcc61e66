/* reorder.c - symmetric reordering of the 8-bit log-scaled transfer matrix (paper §2.2 step 3).
 *
 * CURVE: axis class, then a 3D Hilbert index of the position. CHAIN/SKETCH: the objective
 * (sum of L1 differences between neighbouring rows and neighbouring columns) is the length of
 * a path through the patches under d(a,b) = |row a - row b|_1 + |col a - col b|_1, so we solve
 * that travelling-salesman path: greedy nearest-neighbour chain (several starts when the
 * exact table is at hand), 2-opt and Or-opt with k-nearest neighbour lists, then an iterated
 * local search (local double-bridge kicks) for the rest of a work budget. The open path is a
 * cycle through a dummy node at distance 0 from all. CHAIN uses exact distances (an n x n
 * table); SKETCH the L1 between short summaries of each row and column. Optionally (block),
 * patches are then regrouped for a b x b block codec. Everything is deterministic: parallel
 * loops only fill disjoint slots, choices are serial with ties to the smaller id, and the
 * budget is counted in operations, not read from a clock. See shared/notes/reorder.md. */
#include "reorder.h"

#include <stdlib.h>
#include <string.h>

#define RAD__RO_BLOCK 8u       /* rows per block of the distance table (cache reuse) */
#define RAD__RO_K 12u          /* neighbour-list length for the chain and the local search */
#define RAD__RO_STARTS 8u      /* greedy starts tried when the exact table makes them cheap */
#define RAD__RO_SKB 8u         /* patches per sketch task (stack accumulators) */
#define RAD__RO_MAXC 4u        /* channels supported (the sketch accumulators are on the stack) */
/* Local-search work units per budget second: one unit is one table lookup or array move
 * (~4 ns: the table is mostly cache-resident along the path); a sketch distance counts
 * 1 + dim / 64 units (dim a multiple of 64). Calibrated on an AMD EPYC core: 1 budget second
 * took 0.3-0.9 s there. */
#define RAD__RO_WORK_PER_S 2.4e8
/* The perturbation phase also ends after this many failed kicks per patch in a row: on the
 * synthetic room the last improvement came after ~15 n kicks. */
#define RAD__RO_STALL 32u

/* ------------------------------------------------------------ L1 kernels */
/* GCC turns the fixed-length inner loop into psadbw (40 GB/s with plain SSE2, -O2); clang 14
 * does not, but vectorises the 16-bit lane accumulators of the second form (11 GB/s). */
static uint32_t rad__l1_u8(const uint8_t *a, const uint8_t *b, size_t len)
{
    uint32_t s = 0;
    size_t k = 0;
#if defined(__GNUC__) && !defined(__clang__)
    for (; k + 64 <= len; k += 64) {
        uint32_t t = 0;
        int j;
        for (j = 0; j < 64; ++j) {
            int d = (int)a[k + j] - (int)b[k + j];
            t += (uint32_t)(d < 0 ? -d : d);
        }
        s += t;
    }
    for (; k + 16 <= len; k += 16) {
        uint32_t t = 0;
        int j;
        for (j = 0; j < 16; ++j) {
            int d = (int)a[k + j] - (int)b[k + j];
            t += (uint32_t)(d < 0 ? -d : d);
        }
        s += t;
    }
#else
    while (k + 32 <= len) {
        uint16_t acc[32];
        size_t r, reps = (len - k) / 32;
        int j;
        if (reps > 256) reps = 256; /* 256 * 255 fits in 16 bits */
        for (j = 0; j < 32; ++j) acc[j] = 0;
        for (r = 0; r < reps; ++r, k += 32) {
            for (j = 0; j < 32; ++j) {
                uint8_t x = a[k + j], y = b[k + j];
                acc[j] = (uint16_t)(acc[j] + (uint8_t)(x > y ? x - y : y - x));
            }
        }
        for (j = 0; j < 32; ++j) s += acc[j];
    }
#endif
    for (; k < len; ++k) {
        int d = (int)a[k] - (int)b[k];
        s += (uint32_t)(d < 0 ? -d : d);
    }
    return s;
}

/* ------------------------------------------------------------ permutations */
int rad__perm_valid(uint32_t n, const uint32_t *perm)
{
    unsigned char seen[8192]; /* 65536 values per pass: no allocation, no hooks needed */
    uint64_t lo;
    uint32_t i;
    if (n == 0) return 1;
    if (!perm) return 0;
    for (i = 0; i < n; ++i)
        if (perm[i] >= n) return 0;
    /* n entries, all < n and pairwise distinct, is a permutation. */
    for (lo = 0; lo < n; lo += 65536u) {
        memset(seen, 0, sizeof seen);
        for (i = 0; i < n; ++i) {
            uint64_t v = (uint64_t)perm[i] - lo;
            if (perm[i] >= lo && v < 65536u) {
                unsigned bit = 1u << (unsigned)(v & 7u);
                if (seen[v >> 3] & bit) return 0;
                seen[v >> 3] = (unsigned char)(seen[v >> 3] | bit);
            }
        }
    }
    return 1;
}

void rad__perm_invert(uint32_t n, const uint32_t *perm, uint32_t *inv)
{
    uint32_t i;
    for (i = 0; i < n; ++i) inv[perm[i]] = i;
}

typedef struct rad__permute_ctx {
    uint32_t n;
    size_t es;
    const unsigned char *in;
    const uint32_t *perm;
    unsigned char *out;
} rad__permute_ctx;

static void rad__permute_task(void *vctx, size_t begin, size_t end)
{
    const rad__permute_ctx *c = (const rad__permute_ctx *)vctx;
    size_t n = c->n, es = c->es, i, j;
    for (i = begin; i < end; ++i) {
        const unsigned char *src = c->in + (size_t)c->perm[i] * n * es;
        unsigned char *dst = c->out + i * n * es;
        /* Small fixed sizes as plain copies: a memcpy call per element costs more. */
        if (es == 1) {
            for (j = 0; j < n; ++j) dst[j] = src[c->perm[j]];
        } else if (es == 3) {
            for (j = 0; j < n; ++j) {
                const unsigned char *s = src + 3 * (size_t)c->perm[j];
                dst[3 * j] = s[0];
                dst[3 * j + 1] = s[1];
                dst[3 * j + 2] = s[2];
            }
        } else {
            for (j = 0; j < n; ++j) memcpy(dst + j * es, src + (size_t)c->perm[j] * es, es);
        }
    }
}

rad_result rad__permute_matrix(const rad_hooks *hooks, uint32_t n, size_t elem_size,
                               const void *in, const uint32_t *perm, void *out)
{
    rad__permute_ctx ctx;
    size_t nn, bytes;
    if (n == 0) return RAD_OK;
    if (!in || !out || !perm || in == out || elem_size == 0) return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__mul_size(n, n, &nn) || !rad__mul_size(nn, elem_size, &bytes)) return RAD_ERROR_LIMIT;
    if (!rad__perm_valid(n, perm)) return RAD_ERROR_INVALID_ARGUMENT;
    ctx.n = n;
    ctx.es = elem_size;
    ctx.in = (const unsigned char *)in;
    ctx.perm = perm;
    ctx.out = (unsigned char *)out;
    rad__parallel_for(hooks, rad__permute_task, &ctx, n);
    return RAD_OK;
}

/* ------------------------------------------------------------ objective */
double rad__reorder_cost(const rad__reorder_input *in, const uint32_t *perm)
{
    size_t n, C, len, i, k, c;
    double total = 0.0;
    if (!in || !perm || !in->values || in->channels == 0) return -1.0;
    n = in->n;
    C = in->channels;
    for (i = 0; i < n; ++i)
        if (perm[i] >= n) return -1.0;
    if (n < 2) return 0.0;
    len = n * C;
    /* Vertical neighbours: whole rows, contiguous. */
    for (i = 0; i + 1 < n; ++i)
        total += (double)rad__l1_u8(in->values + perm[i] * len, in->values + perm[i + 1] * len, len);
    /* Horizontal neighbours row by row, so that the gathers stay inside one row (cached). */
    for (k = 0; k < n; ++k) {
        const uint8_t *row = in->values + k * len;
        uint64_t acc = 0;
        for (i = 0; i + 1 < n; ++i) {
            const uint8_t *a = row + (size_t)perm[i] * C, *b = row + (size_t)perm[i + 1] * C;
            for (c = 0; c < C; ++c) {
                int d = (int)a[c] - (int)b[c];
                acc += (uint64_t)(d < 0 ? -d : d);
            }
        }
        total += (double)acc;
    }
    return total;
}

/* ------------------------------------------------------------ CURVE */
/* Skilling's transpose algorithm (AIP Conf. Proc. 707, 2004), 10 bits per axis: index of
 * the cell on the 3D Hilbert curve, 30 bits. */
static uint32_t rad__hilbert3(const uint32_t q[3])
{
    uint32_t X[3], P, Q, t, h = 0;
    int i, b;
    X[0] = q[0];
    X[1] = q[1];
    X[2] = q[2];
    for (Q = 1u << 9; Q > 1; Q >>= 1) {
        P = Q - 1;
        for (i = 0; i < 3; ++i) {
            if (X[i] & Q) {
                X[0] ^= P;
            } else {
                t = (X[0] ^ X[i]) & P;
                X[0] ^= t;
                X[i] ^= t;
            }
        }
    }
    for (i = 1; i < 3; ++i) X[i] ^= X[i - 1];
    t = 0;
    for (Q = 1u << 9; Q > 1; Q >>= 1)
        if (X[2] & Q) t ^= Q - 1;
    for (i = 0; i < 3; ++i) X[i] ^= t;
    for (b = 9; b >= 0; --b)
        for (i = 0; i < 3; ++i) h = (h << 1) | ((X[i] >> b) & 1u);
    return h;
}

typedef struct rad__curve_key {
    uint64_t key; /* axis class << 30 | Hilbert index */
    uint32_t idx;
} rad__curve_key;

static int rad__curve_cmp(const void *pa, const void *pb)
{
    const rad__curve_key *a = (const rad__curve_key *)pa, *b = (const rad__curve_key *)pb;
    if (a->key != b->key) return a->key < b->key ? -1 : 1;
    return a->idx < b->idx ? -1 : (a->idx > b->idx); /* unique keys: qsort's order is fixed */
}

static rad_result rad__curve_order(const rad_hooks *hooks, const rad__reorder_input *in,
                                   uint32_t *perm)
{
    uint32_t n = in->n, i;
    int a;
    float bmin[3] = {0, 0, 0}, bmax[3] = {0, 0, 0};
    double scale[3] = {0, 0, 0};
    rad__curve_key *keys;
    if (in->pos) {
        for (i = 0; i < 3u * n; ++i)
            if (!rad__isfinite(in->pos[i])) return RAD_ERROR_NONFINITE;
        for (a = 0; a < 3; ++a) bmin[a] = bmax[a] = in->pos[a];
        for (i = 1; i < n; ++i) {
            for (a = 0; a < 3; ++a) {
                float v = in->pos[3 * (size_t)i + a];
                if (v < bmin[a]) bmin[a] = v;
                if (v > bmax[a]) bmax[a] = v;
            }
        }
        /* One box for all classes, so that e.g. two parallel walls keep their layout. */
        for (a = 0; a < 3; ++a)
            if (bmax[a] > bmin[a]) scale[a] = 1024.0 / ((double)bmax[a] - (double)bmin[a]);
    }
    keys = (rad__curve_key *)rad__calloc(hooks, n, sizeof *keys);
    if (!keys) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < n; ++i) {
        uint64_t cls = in->axis ? in->axis[i] : 0u;
        uint32_t h = 0;
        if (in->pos) {
            uint32_t q[3];
            for (a = 0; a < 3; ++a) {
                double t = ((double)in->pos[3 * (size_t)i + a] - (double)bmin[a]) * scale[a];
                q[a] = t >= 1023.0 ? 1023u : (t > 0.0 ? (uint32_t)t : 0u);
            }
            h = rad__hilbert3(q);
        }
        keys[i].key = (cls << 30) | h;
        keys[i].idx = i;
    }
    qsort(keys, n, sizeof *keys, rad__curve_cmp);
    for (i = 0; i < n; ++i) perm[i] = keys[i].idx;
    rad__free(hooks, keys);
    return RAD_OK;
}

/* ------------------------------------------------------------ metric */
typedef struct rad__metric {
    uint32_t n;
    const uint32_t *D;  /* exact table n x n (CHAIN), or NULL */
    const uint8_t *f;   /* sketches n x dim (SKETCH) */
    size_t dim;
} rad__metric;

static uint32_t rad__md(const rad__metric *m, uint32_t a, uint32_t b)
{
    if (m->D) return m->D[(size_t)a * m->n + b];
    return rad__l1_u8(m->f + (size_t)a * m->dim, m->f + (size_t)b * m->dim, m->dim);
}

/* Transpose (T[i][k] = V[k][i], per channel), blocks of 32 rows of T. */
typedef struct rad__tr_ctx {
    const uint8_t *V;
    uint8_t *T;
    size_t n, C;
} rad__tr_ctx;

static void rad__transpose_task(void *vctx, size_t begin, size_t end)
{
    const rad__tr_ctx *c = (const rad__tr_ctx *)vctx;
    size_t n = c->n, C = c->C, b, i, k, ch;
    for (b = begin; b < end; ++b) {
        size_t i0 = b * 32, i1 = i0 + 32 < n ? i0 + 32 : n;
        for (k = 0; k < n; ++k) {
            const uint8_t *src = c->V + (k * n + i0) * C;
            for (i = i0; i < i1; ++i)
                for (ch = 0; ch < C; ++ch) c->T[(i * n + k) * C + ch] = src[(i - i0) * C + ch];
        }
    }
}

/* Upper triangle of the exact table, by blocks of rows: the block's rows stay in L2 while
 * every later row streams past once. Task t does blocks t and nb-1-t, so tasks weigh alike. */
typedef struct rad__dist_ctx {
    const uint8_t *V, *T;
    size_t len;
    uint32_t n, nb;
    uint32_t *D;
} rad__dist_ctx;

static void rad__dist_block(const rad__dist_ctx *c, uint32_t blk)
{
    uint32_t i0 = blk * RAD__RO_BLOCK, i1 = i0 + RAD__RO_BLOCK, i, j;
    size_t len = c->len;
    if (i1 > c->n) i1 = c->n;
    for (j = i0 + 1; j < c->n; ++j) {
        const uint8_t *vj = c->V + (size_t)j * len, *tj = c->T + (size_t)j * len;
        for (i = i0; i < i1 && i < j; ++i)
            c->D[(size_t)i * c->n + j] = rad__l1_u8(c->V + (size_t)i * len, vj, len) +
                                         rad__l1_u8(c->T + (size_t)i * len, tj, len);
    }
}

static void rad__dist_task(void *vctx, size_t begin, size_t end)
{
    const rad__dist_ctx *c = (const rad__dist_ctx *)vctx;
    size_t t;
    for (t = begin; t < end; ++t) {
        uint32_t a = (uint32_t)t, b = c->nb - 1 - (uint32_t)t;
        rad__dist_block(c, a);
        if (b != a) rad__dist_block(c, b);
    }
}

static void rad__mirror_task(void *vctx, size_t begin, size_t end)
{
    const rad__dist_ctx *c = (const rad__dist_ctx *)vctx;
    size_t n = c->n, i, j;
    for (j = begin; j < end; ++j) {
        for (i = 0; i < j; ++i) c->D[j * n + i] = c->D[i * n + j];
        c->D[j * n + j] = 0;
    }
}

/* Sketches: per patch, the row and the column averaged over groups of G consecutive patches
 * of the CURVE order, per channel, as round(sum / G) in 8 bits (keeping 4 more fractional
 * bits in 16 changed the final cost by < 0.5% and ran the L1 5x slower). Layout: [row groups |
 * column groups], each g * C. A short last group weighs less, as its share of the L1 does. */
typedef struct rad__sk_ctx {
    const uint8_t *V;
    const uint32_t *curve;
    uint8_t *f;
    size_t n, C, G, g, dim;
} rad__sk_ctx;

static void rad__sketch_task(void *vctx, size_t begin, size_t end)
{
    const rad__sk_ctx *c = (const rad__sk_ctx *)vctx;
    uint32_t acc[RAD__RO_SKB][RAD_REORDER_SKETCH_GROUPS * RAD__RO_MAXC];
    size_t n = c->n, C = c->C, G = c->G, gc = c->g * c->C, b, i, k, e, ch;
    for (b = begin; b < end; ++b) {
        size_t i0 = b * RAD__RO_SKB, cnt = n - i0 < RAD__RO_SKB ? n - i0 : RAD__RO_SKB;
        /* Columns i0..i0+cnt: walk the rows in curve order, each read once per block. */
        for (i = 0; i < cnt; ++i)
            for (e = 0; e < gc; ++e) acc[i][e] = 0;
        for (k = 0; k < n; ++k) {
            const uint8_t *src = c->V + ((size_t)c->curve[k] * n + i0) * C;
            size_t off = (k / G) * C;
            for (i = 0; i < cnt; ++i)
                for (ch = 0; ch < C; ++ch) acc[i][off + ch] += src[i * C + ch];
        }
        for (i = 0; i < cnt; ++i)
            for (e = 0; e < gc; ++e)
                c->f[(i0 + i) * c->dim + gc + e] = (uint8_t)((acc[i][e] + G / 2) / G);
        /* Rows. */
        for (i = 0; i < cnt; ++i) {
            const uint8_t *row = c->V + (i0 + i) * n * C;
            for (e = 0; e < gc; ++e) acc[0][e] = 0;
            for (k = 0; k < n; ++k) {
                const uint8_t *src = row + (size_t)c->curve[k] * C;
                size_t off = (k / G) * C;
                for (ch = 0; ch < C; ++ch) acc[0][off + ch] += src[ch];
            }
            for (e = 0; e < gc; ++e)
                c->f[(i0 + i) * c->dim + e] = (uint8_t)((acc[0][e] + G / 2) / G);
        }
    }
}

/* k nearest neighbours of every patch, sorted by (distance, id). */
typedef struct rad__knn_ctx {
    const rad__metric *m;
    uint32_t K;
    uint32_t *nbr, *nd;
} rad__knn_ctx;

static void rad__knn_task(void *vctx, size_t begin, size_t end)
{
    const rad__knn_ctx *c = (const rad__knn_ctx *)vctx;
    uint32_t n = c->m->n, K = c->K, i, j, cnt, r;
    uint32_t bd[RAD__RO_K], bi[RAD__RO_K];
    for (i = (uint32_t)begin; i < (uint32_t)end; ++i) {
        cnt = 0;
        for (j = 0; j < n; ++j) {
            uint32_t d;
            if (j == i) continue;
            d = rad__md(c->m, i, j);
            /* j ascends, so an equal distance never displaces an earlier id. */
            if (cnt == K && d >= bd[K - 1]) continue;
            r = cnt < K ? cnt++ : K - 1;
            while (r > 0 && bd[r - 1] > d) {
                bd[r] = bd[r - 1];
                bi[r] = bi[r - 1];
                --r;
            }
            bd[r] = d;
            bi[r] = j;
        }
        for (r = 0; r < K; ++r) {
            c->nbr[(size_t)i * K + r] = bi[r];
            c->nd[(size_t)i * K + r] = bd[r];
        }
    }
}

/* ------------------------------------------------------------ greedy chain */
typedef struct rad__scan_ctx {
    const rad__metric *m;
    uint32_t cur;
    const uint32_t *rem;
    uint32_t *out;
} rad__scan_ctx;

static void rad__scan_task(void *vctx, size_t begin, size_t end)
{
    const rad__scan_ctx *c = (const rad__scan_ctx *)vctx;
    size_t t;
    for (t = begin; t < end; ++t) c->out[t] = rad__md(c->m, c->cur, c->rem[t]);
}

typedef struct rad__chain_ws {
    const rad_hooks *hooks;
    const rad__metric *m;
    const uint32_t *nbr, *nd;
    uint32_t K;
    uint8_t *vis;
    uint32_t *rem, *where, *dbuf;
} rad__chain_ws;

/* Nearest-neighbour chain from start into path; returns its length. The first unvisited
 * entry of a (distance, id)-sorted neighbour list is the nearest unvisited patch overall, so
 * a full scan is needed only when the whole list is used up. Ties go to the smaller id. */
static uint64_t rad__greedy(const rad__chain_ws *w, uint32_t start, uint32_t *path)
{
    const rad__metric *m = w->m;
    uint32_t n = m->n, cnt = n, cur, s, r, i;
    uint64_t len = 0;
    for (i = 0; i < n; ++i) {
        w->vis[i] = 0;
        w->rem[i] = i;
        w->where[i] = i;
    }
    cur = start;
    for (s = 0;; ++s) {
        uint32_t next = UINT32_MAX, bd = UINT32_MAX, at, last;
        /* Visit cur: swap-remove it from the unvisited list. */
        w->vis[cur] = 1;
        at = w->where[cur];
        last = w->rem[--cnt];
        w->rem[at] = last;
        w->where[last] = at;
        path[s] = cur;
        if (cnt == 0) break;
        for (r = 0; r < w->K; ++r) {
            uint32_t c = w->nbr[(size_t)cur * w->K + r];
            if (!w->vis[c]) {
                next = c;
                bd = w->nd[(size_t)cur * w->K + r];
                break;
            }
        }
        if (next == UINT32_MAX) {
            if (m->D) {
                const uint32_t *row = m->D + (size_t)cur * n;
                for (i = 0; i < cnt; ++i) {
                    uint32_t c = w->rem[i], d = row[c];
                    if (d < bd || (d == bd && c < next)) {
                        bd = d;
                        next = c;
                    }
                }
            } else {
                rad__scan_ctx sc;
                sc.m = m;
                sc.cur = cur;
                sc.rem = w->rem;
                sc.out = w->dbuf;
                /* Small scans are not worth a dispatch. */
                if ((size_t)cnt * m->dim < 65536u) rad__scan_task(&sc, 0, cnt);
                else rad__parallel_for(w->hooks, rad__scan_task, &sc, cnt);
                for (i = 0; i < cnt; ++i) {
                    uint32_t c = w->rem[i], d = w->dbuf[i];
                    if (d < bd || (d == bd && c < next)) {
                        bd = d;
                        next = c;
                    }
                }
            }
        }
        len += bd;
        cur = next;
    }
    return len;
}

/* ------------------------------------------------------------ local search */
typedef struct rad__ls {
    uint32_t m, dummy;          /* m = n + 1 nodes on the cycle; dummy = n */
    uint32_t *tour, *pos;
    const rad__metric *md;
    const uint32_t *nbr, *nd;
    uint32_t K;
    uint32_t *queue;
    uint8_t *inq;
    uint32_t qhead, qcount;
    uint64_t work, budget, unit;
    int64_t len;                /* current cycle length, kept up to date by every move */
} rad__ls;

static uint32_t rad__ls_d(rad__ls *s, uint32_t a, uint32_t b)
{
    if (a == s->dummy || b == s->dummy) return 0;
    s->work += s->unit;
    return rad__md(s->md, a, b);
}

static uint32_t rad__ls_succ(const rad__ls *s, uint32_t x)
{
    uint32_t p = s->pos[x] + 1;
    return s->tour[p == s->m ? 0 : p];
}

static uint32_t rad__ls_pred(const rad__ls *s, uint32_t x)
{
    uint32_t p = s->pos[x];
    return s->tour[p == 0 ? s->m - 1 : p - 1];
}

static void rad__ls_push(rad__ls *s, uint32_t x)
{
    if (x == s->dummy || s->inq[x]) return;
    s->inq[x] = 1;
    s->queue[(s->qhead + s->qcount) % s->m] = x;
    s->qcount++;
}

/* Reverses tour positions i..j (cyclic, inclusive), or the complement when shorter: the
 * same undirected cycle either way. */
static void rad__ls_reverse(rad__ls *s, uint32_t i, uint32_t j)
{
    uint32_t m = s->m, len = (j + m - i) % m + 1, k;
    if (2 * len > m) {
        uint32_t ni = j + 1 == m ? 0 : j + 1, nj = i == 0 ? m - 1 : i - 1;
        i = ni;
        j = nj;
        len = m - len;
    }
    s->work += len / 2 + 1;
    for (k = 0; k < len / 2; ++k) {
        uint32_t a = s->tour[i], b = s->tour[j];
        s->tour[i] = b;
        s->pos[b] = i;
        s->tour[j] = a;
        s->pos[a] = j;
        i = i + 1 == m ? 0 : i + 1;
        j = j == 0 ? m - 1 : j - 1;
    }
}

/* 2-opt around a: new edge (a, c) for c among a's neighbours (and the dummy, which makes a
 * an endpoint of the path), only while d(a,c) is below the edge it replaces. */
static int rad__ls_2opt(rad__ls *s, uint32_t a)
{
    int dir;
    uint32_t r;
    for (dir = 0; dir < 2; ++dir) {
        uint32_t b = dir == 0 ? rad__ls_succ(s, a) : rad__ls_pred(s, a);
        uint32_t dab = rad__ls_d(s, a, b);
        for (r = 0; r <= s->K; ++r) {
            uint32_t c, dac, e;
            int64_t gain;
            if (r == 0) {
                c = s->dummy;
                dac = 0;
            } else {
                c = s->nbr[(size_t)a * s->K + r - 1];
                dac = s->nd[(size_t)a * s->K + r - 1];
            }
            if (dac >= dab) break;
            if (c == b) continue;
            e = dir == 0 ? rad__ls_succ(s, c) : rad__ls_pred(s, c);
            if (e == a) continue;
            gain = (int64_t)dab + rad__ls_d(s, c, e) - dac - rad__ls_d(s, b, e);
            if (gain > 0) {
                s->len -= gain;
                /* dir 0: a b .. c e -> a c .. b e;  dir 1: b a .. e c -> b e .. a c */
                if (dir == 0) rad__ls_reverse(s, s->pos[b], s->pos[c]);
                else rad__ls_reverse(s, s->pos[a], s->pos[e]);
                rad__ls_push(s, a);
                rad__ls_push(s, b);
                rad__ls_push(s, c);
                rad__ls_push(s, e);
                return 1;
            }
        }
    }
    return 0;
}

/* Moves the L nodes at positions i.. (cyclic) to between node t and its successor, reversed
 * when rev; shifts whichever side of the cycle is shorter. t is outside the segment and is
 * not the node just before it. */
static void rad__ls_move(rad__ls *s, uint32_t i, uint32_t L, uint32_t t, int rev)
{
    uint32_t m = s->m, seg[3], k, q = s->pos[t], se = (i + L - 1) % m;
    uint32_t K1 = (q + m - se) % m, K2 = m - L - K1, base;
    for (k = 0; k < L; ++k) seg[k] = s->tour[(i + k) % m];
    if (K1 <= K2) {
        /* nx..t move back by L; the segment lands just before t's old successor. */
        for (k = 0; k < K1; ++k) {
            uint32_t dst = (i + k) % m, x = s->tour[(i + L + k) % m];
            s->tour[dst] = x;
            s->pos[x] = dst;
        }
        base = (i + K1) % m;
    } else {
        /* t's successor..p move forward by L; the segment lands just after t. */
        for (k = K2; k-- > 0;) {
            uint32_t dst = (q + 1 + k + L) % m, x = s->tour[(q + 1 + k) % m];
            s->tour[dst] = x;
            s->pos[x] = dst;
        }
        base = (q + 1) % m;
    }
    s->work += (K1 <= K2 ? K1 : K2) + L;
    for (k = 0; k < L; ++k) {
        uint32_t x = seg[rev ? L - 1 - k : k], dst = (base + k) % m;
        s->tour[dst] = x;
        s->pos[x] = dst;
    }
}

/* Or-opt: the segment of 1..3 nodes starting at a moves next to a neighbour of one of its
 * ends, in either orientation. */
static int rad__ls_oropt(rad__ls *s, uint32_t a)
{
    uint32_t m = s->m, L, end, r;
    if (m < 8) return 0;
    for (L = 1; L <= 3; ++L) {
        uint32_t i = s->pos[a], s1 = a, s2 = s->tour[(i + L - 1) % m];
        uint32_t p = rad__ls_pred(s, s1), nx = rad__ls_succ(s, s2);
        int64_t g1 = (int64_t)rad__ls_d(s, p, s1) + rad__ls_d(s, s2, nx) - rad__ls_d(s, p, nx);
        if (g1 <= 0) continue;
        for (end = 0; end < 2; ++end) {
            uint32_t x = end ? s2 : s1, other = end ? s1 : s2;
            if (x == s->dummy) continue;
            for (r = 0; r < s->K; ++r) {
                uint32_t c = s->nbr[(size_t)x * s->K + r], dxc = s->nd[(size_t)x * s->K + r];
                if ((int64_t)dxc >= g1) break;
                if ((s->pos[c] + m - i) % m < L) continue; /* inside the segment */
                if (c != p) { /* c, x..other, e */
                    uint32_t e = rad__ls_succ(s, c);
                    int64_t add = (int64_t)dxc + rad__ls_d(s, other, e) - rad__ls_d(s, c, e);
                    if (g1 - add > 0) {
                        s->len -= g1 - add;
                        rad__ls_move(s, i, L, c, x == s2);
                        rad__ls_push(s, p);
                        rad__ls_push(s, nx);
                        rad__ls_push(s, s1);
                        rad__ls_push(s, s2);
                        rad__ls_push(s, c);
                        rad__ls_push(s, e);
                        return 1;
                    }
                }
                if (c != nx) { /* f, other..x, c */
                    uint32_t f = rad__ls_pred(s, c);
                    int64_t add = (int64_t)dxc + rad__ls_d(s, f, other) - rad__ls_d(s, f, c);
                    if (g1 - add > 0) {
                        s->len -= g1 - add;
                        rad__ls_move(s, i, L, f, x == s1);
                        rad__ls_push(s, p);
                        rad__ls_push(s, nx);
                        rad__ls_push(s, s1);
                        rad__ls_push(s, s2);
                        rad__ls_push(s, c);
                        rad__ls_push(s, f);
                        return 1;
                    }
                }
            }
        }
    }
    return 0;
}

/* 2-opt and Or-opt from the queued nodes until none improves or the budget is spent. */
static void rad__ls_run(rad__ls *s)
{
    while (s->qcount && s->work < s->budget) {
        uint32_t a = s->queue[s->qhead];
        s->qhead = s->qhead + 1 == s->m ? 0 : s->qhead + 1;
        s->qcount--;
        s->inq[a] = 0;
        if (rad__ls_2opt(s, a) || rad__ls_oropt(s, a)) rad__ls_push(s, a);
    }
    while (s->qcount) { /* budget spent: forget the rest */
        s->inq[s->queue[s->qhead]] = 0;
        s->qhead = s->qhead + 1 == s->m ? 0 : s->qhead + 1;
        s->qcount--;
    }
}

static uint32_t rad__xorshift(uint64_t *state)
{
    uint64_t x = *state;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    *state = x;
    return (uint32_t)(x >> 32);
}

/* Iterated local search for the rest of the budget: swap two short adjacent segments (a
 * local double bridge, which 2-opt and Or-opt cannot undo in one step), re-optimise around
 * the cut, keep the result only when the cycle got shorter. save, seg: m entries. */
static void rad__ls_ils(rad__ls *s, uint32_t *save, uint32_t *seg)
{
    uint64_t rng = 0x9E3779B97F4A7C15ull ^ s->m, stall = 0, stall_max;
    uint32_t m = s->m, W = m / 4 < 30 ? m / 4 : 30, k;
    if (m < 12) return;
    stall_max = (uint64_t)RAD__RO_STALL * m + 1000u;
    while (s->work < s->budget && stall < stall_max) {
        int64_t before = s->len;
        uint32_t p0 = rad__xorshift(&rng) % m, b = 1 + rad__xorshift(&rng) % W,
                 c = 1 + rad__xorshift(&rng) % W;
        uint32_t a = s->tour[p0], B0 = s->tour[(p0 + 1) % m], Bend = s->tour[(p0 + b) % m];
        uint32_t C0 = s->tour[(p0 + b + 1) % m], Cend = s->tour[(p0 + b + c) % m];
        uint32_t d = s->tour[(p0 + b + c + 1) % m];
        memcpy(save, s->tour, m * sizeof *save);
        s->work += m / 16 + b + c; /* a sequential copy is far cheaper than a lookup */
        s->len += (int64_t)rad__ls_d(s, a, C0) + rad__ls_d(s, Cend, B0) + rad__ls_d(s, Bend, d) -
                  rad__ls_d(s, a, B0) - rad__ls_d(s, Bend, C0) - rad__ls_d(s, Cend, d);
        /* a B C d -> a C B d */
        for (k = 0; k < b + c; ++k) seg[k] = s->tour[(p0 + 1 + (k + b) % (b + c)) % m];
        for (k = 0; k < b + c; ++k) {
            uint32_t dst = (p0 + 1 + k) % m;
            s->tour[dst] = seg[k];
            s->pos[seg[k]] = dst;
        }
        rad__ls_push(s, a);
        rad__ls_push(s, B0);
        rad__ls_push(s, Bend);
        rad__ls_push(s, C0);
        rad__ls_push(s, Cend);
        rad__ls_push(s, d);
        rad__ls_run(s);
        if (s->len < before) {
            stall = 0;
            continue;
        }
        stall++;
        memcpy(s->tour, save, m * sizeof *save);
        for (k = 0; k < m; ++k) s->pos[s->tour[k]] = k;
        s->work += m / 8;
        s->len = before;
    }
}

/* ------------------------------------------------------------ block regrouping */
/* A block codec (BC1/BC4: 4x4 texels) codes rows and columns bI..bI+b-1 together, and in a
 * symmetric order the same b patches span a block's rows and its columns: the block errors
 * depend on which patches share a group, not on the order inside or between groups. So swap
 * patches between the aligned groups of b positions while the sum of pairwise distances
 * inside the groups drops (candidate groups: those of the k nearest neighbours), then chain
 * each group's members on from the previous group so that neighbouring rows stay alike.
 * A trailing partial group stays as it is. where: n scratch. */
static void rad__regroup(rad__ls *s, uint32_t n, uint32_t b, uint32_t *perm, uint32_t *where)
{
    uint32_t ng = n / b, full = ng * b, i, pass, g, k, j;
    uint32_t pw[RAD_REORDER_MAX_BLOCK][RAD_REORDER_MAX_BLOCK], dxy[RAD_REORDER_MAX_BLOCK];
    if (ng < 2 || s->K == 0) return;
    for (i = 0; i < n; ++i) where[perm[i]] = i;
    for (pass = 0; pass < 64 && s->work < s->budget; ++pass) {
        uint32_t moves = 0, x;
        for (x = 0; x < n && s->work < s->budget; ++x) {
            uint32_t px = where[x], gx = px / b, bz = UINT32_MAX, r;
            const uint32_t *Gx = perm + (size_t)gx * b;
            int64_t ox = 0, bestg = 0;
            if (px >= full) continue;
            for (k = 0; k < b; ++k)
                if (Gx[k] != x) ox += rad__ls_d(s, x, Gx[k]);
            for (r = 0; r < s->K; ++r) {
                uint32_t y = s->nbr[(size_t)x * s->K + r], py = where[y], gy = py / b, q;
                const uint32_t *Gy = perm + (size_t)gy * b;
                int64_t sx = 0;
                if (py >= full || gy == gx) continue;
                for (q = 0; q < r; ++q) /* a group already tried through a nearer neighbour */
                    if (where[s->nbr[(size_t)x * s->K + q]] / b == gy) break;
                if (q < r) continue;
                for (k = 0; k < b; ++k) {
                    dxy[k] = rad__ls_d(s, x, Gy[k]);
                    sx += dxy[k];
                    pw[k][k] = 0;
                    for (j = 0; j < k; ++j) pw[k][j] = pw[j][k] = rad__ls_d(s, Gy[k], Gy[j]);
                }
                for (k = 0; k < b; ++k) { /* swap x with z = Gy[k] */
                    uint32_t z = Gy[k];
                    int64_t oz = 0, zx = 0, gain;
                    for (j = 0; j < b; ++j) oz += pw[k][j];
                    for (j = 0; j < b; ++j)
                        if (Gx[j] != x) zx += rad__ls_d(s, z, Gx[j]);
                    gain = ox + oz - zx - (sx - dxy[k]);
                    if (gain > bestg) {
                        bestg = gain;
                        bz = z;
                    }
                }
            }
            if (bz != UINT32_MAX) {
                uint32_t pz = where[bz];
                perm[px] = bz;
                perm[pz] = x;
                where[bz] = px;
                where[x] = pz;
                moves++;
            }
        }
        if (!moves) break;
    }
    /* Inside each group: a nearest-neighbour chain from each member in turn; keep the one
     * that links best to the previous group's last patch and the next group's nearest. */
    for (g = 0; g < ng; ++g) {
        uint32_t *G = perm + (size_t)g * b, c[RAD_REORDER_MAX_BLOCK], bestc[RAD_REORDER_MAX_BLOCK];
        uint64_t bestcost = UINT64_MAX;
        uint32_t f;
        for (f = 0; f < b; ++f) {
            uint64_t cost = g > 0 ? rad__md(s->md, perm[(size_t)g * b - 1], G[f]) : 0;
            uint32_t t, tail = UINT32_MAX;
            for (k = 0; k < b; ++k) c[k] = G[k];
            c[0] = G[f];
            c[f] = G[0];
            for (k = 1; k < b; ++k) {
                uint32_t bj = k, bd = UINT32_MAX;
                for (j = k; j < b; ++j) {
                    uint32_t d = rad__md(s->md, c[k - 1], c[j]);
                    if (d < bd) {
                        bd = d;
                        bj = j;
                    }
                }
                t = c[k];
                c[k] = c[bj];
                c[bj] = t;
                cost += bd;
            }
            if ((size_t)(g + 1) * b < n) {
                const uint32_t *N = perm + (size_t)(g + 1) * b;
                uint32_t nn = n - (g + 1) * b < b ? n - (g + 1) * b : b;
                for (j = 0; j < nn; ++j) {
                    uint32_t d = rad__md(s->md, c[b - 1], N[j]);
                    if (d < tail) tail = d;
                }
                cost += tail;
            }
            if (cost < bestcost) {
                bestcost = cost;
                for (k = 0; k < b; ++k) bestc[k] = c[k];
            }
        }
        for (k = 0; k < b; ++k) G[k] = bestc[k];
    }
}

/* ------------------------------------------------------------ CHAIN / SKETCH driver */
static rad_result rad__chain(const rad_hooks *hooks, int exact, const rad__reorder_input *in,
                             uint32_t *perm /* in: CURVE order; out: result */)
{
    rad_result res = RAD_ERROR_OUT_OF_MEMORY;
    uint32_t n = in->n, K = n - 1 < RAD__RO_K ? n - 1 : RAD__RO_K, i, s, nstarts;
    size_t C = in->channels, len = (size_t)n * C;
    uint32_t *D = NULL, *nbr = NULL, *nd = NULL, *rem = NULL, *where = NULL, *dbuf = NULL;
    uint32_t *path = NULL, *best = NULL, *tour = NULL, *tpos = NULL, *queue = NULL;
    uint8_t *f = NULL, *T = NULL, *vis = NULL, *inq = NULL;
    uint32_t starts[RAD__RO_STARTS];
    uint64_t best_len = UINT64_MAX;
    rad__metric m;
    rad__knn_ctx kc;
    rad__chain_ws w;
    rad__ls ls;
    double budget;

    m.n = n;
    m.D = NULL;
    m.f = NULL;
    m.dim = 0;
    if (exact) {
        rad__tr_ctx tc;
        rad__dist_ctx dc;
        T = (uint8_t *)rad__calloc(hooks, len, n);
        D = (uint32_t *)rad__calloc(hooks, (size_t)n * n, sizeof *D);
        if (!T || !D) goto done;
        tc.V = in->values;
        tc.T = T;
        tc.n = n;
        tc.C = C;
        rad__parallel_for(hooks, rad__transpose_task, &tc, (n + 31) / 32);
        dc.V = in->values;
        dc.T = T;
        dc.len = len;
        dc.n = n;
        dc.nb = (n + RAD__RO_BLOCK - 1) / RAD__RO_BLOCK;
        dc.D = D;
        rad__parallel_for(hooks, rad__dist_task, &dc, (dc.nb + 1) / 2);
        rad__parallel_for(hooks, rad__mirror_task, &dc, n);
        rad__free(hooks, T);
        T = NULL;
        m.D = D;
    } else {
        rad__sk_ctx sc;
        sc.V = in->values;
        sc.curve = perm;
        sc.n = n;
        sc.C = C;
        sc.G = (n + RAD_REORDER_SKETCH_GROUPS - 1) / RAD_REORDER_SKETCH_GROUPS;
        sc.g = (n + sc.G - 1) / sc.G;
        sc.dim = (2 * sc.g * C + 63) & ~(size_t)63; /* zero padding: whole kernel blocks */
        f = (uint8_t *)rad__calloc(hooks, (size_t)n * sc.dim, 1);
        if (!f) goto done;
        sc.f = f;
        rad__parallel_for(hooks, rad__sketch_task, &sc, (n + RAD__RO_SKB - 1) / RAD__RO_SKB);
        m.f = f;
        m.dim = sc.dim;
    }

    nbr = (uint32_t *)rad__calloc(hooks, (size_t)n * K, sizeof *nbr);
    nd = (uint32_t *)rad__calloc(hooks, (size_t)n * K, sizeof *nd);
    rem = (uint32_t *)rad__calloc(hooks, n, sizeof *rem);
    where = (uint32_t *)rad__calloc(hooks, n, sizeof *where);
    dbuf = (uint32_t *)rad__calloc(hooks, n, sizeof *dbuf);
    path = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof *path); /* m: ILS scratch later */
    best = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof *best);
    vis = (uint8_t *)rad__calloc(hooks, n, 1);
    if (!nbr || !nd || !rem || !where || !dbuf || !path || !best || !vis) goto done;
    kc.m = &m;
    kc.K = K;
    kc.nbr = nbr;
    kc.nd = nd;
    rad__parallel_for(hooks, rad__knn_task, &kc, n);

    /* Starts: the curve's first patch, the patch farthest from it (an extreme row is a
     * natural path end) and, with the table, patches spread along the curve. */
    starts[0] = perm[0];
    {
        uint32_t far = perm[0], fd = 0;
        for (i = 0; i < n; ++i) {
            uint32_t d = rad__md(&m, perm[0], i);
            if (d > fd) {
                fd = d;
                far = i;
            }
        }
        starts[1] = far;
    }
    nstarts = exact ? RAD__RO_STARTS : 2;
    for (s = 2; s < nstarts; ++s) starts[s] = perm[(uint32_t)(((uint64_t)n * (s - 1)) / (nstarts - 1))];
    w.hooks = hooks;
    w.m = &m;
    w.nbr = nbr;
    w.nd = nd;
    w.K = K;
    w.vis = vis;
    w.rem = rem;
    w.where = where;
    w.dbuf = dbuf;
    for (s = 0; s < nstarts; ++s) {
        uint64_t l;
        uint32_t t;
        for (t = 0; t < s; ++t)
            if (starts[t] == starts[s]) break;
        if (t < s) continue;
        l = rad__greedy(&w, starts[s], path);
        if (l < best_len) {
            uint32_t *tmp = best;
            best = path;
            path = tmp;
            best_len = l;
        }
    }

    /* Local search on the cycle dummy, best[0..n-1]. */
    tour = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof *tour);
    tpos = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof *tpos);
    queue = (uint32_t *)rad__calloc(hooks, (size_t)n + 1, sizeof *queue);
    inq = (uint8_t *)rad__calloc(hooks, (size_t)n + 1, 1);
    if (!tour || !tpos || !queue || !inq) goto done;
    ls.m = n + 1;
    ls.dummy = n;
    ls.tour = tour;
    ls.pos = tpos;
    ls.md = &m;
    ls.nbr = nbr;
    ls.nd = nd;
    ls.K = K;
    ls.queue = queue;
    ls.inq = inq;
    ls.qhead = 0;
    ls.qcount = 0;
    ls.work = 0;
    ls.unit = exact ? 1u : 1u + (uint64_t)m.dim / 64u;
    budget = in->time_budget_s > 0.0 && rad__isfinite(in->time_budget_s) ? in->time_budget_s : 1.0;
    budget *= RAD__RO_WORK_PER_S;
    ls.budget = budget >= 1.8e19 ? UINT64_MAX : (uint64_t)budget;
    tour[0] = n;
    tpos[n] = 0;
    for (i = 0; i < n; ++i) {
        tour[i + 1] = best[i];
        tpos[best[i]] = i + 1;
    }
    ls.len = (int64_t)best_len;
    if (K > 0) {
        for (i = 0; i < n; ++i) rad__ls_push(&ls, best[i]);
        rad__ls_run(&ls);
        /* path and best are free now: scratch for the perturbation */
        rad__ls_ils(&ls, path, best);
    }
    for (i = 0; i < n; ++i) perm[i] = tour[(tpos[n] + 1 + i) % ls.m];
    if (in->block >= 2) {
        ls.work = 0; /* a budget of its own */
        rad__regroup(&ls, n, in->block, perm, rem);
    }
    res = RAD_OK;

done:
    rad__free(hooks, T);
    rad__free(hooks, D);
    rad__free(hooks, f);
    rad__free(hooks, nbr);
    rad__free(hooks, nd);
    rad__free(hooks, rem);
    rad__free(hooks, where);
    rad__free(hooks, dbuf);
    rad__free(hooks, path);
    rad__free(hooks, best);
    rad__free(hooks, vis);
    rad__free(hooks, tour);
    rad__free(hooks, tpos);
    rad__free(hooks, queue);
    rad__free(hooks, inq);
    return res;
}

/* ------------------------------------------------------------ entry point */
rad_result rad__reorder(const rad_hooks *hooks, int method, const rad__reorder_input *in,
                        uint32_t *perm)
{
    uint32_t n, i;
    size_t nn, bytes;
    rad_result r;
    if (!in) return RAD_ERROR_INVALID_ARGUMENT;
    n = in->n;
    if (method < RAD_REORDER_NONE || method > RAD_REORDER_SKETCH) return RAD_ERROR_INVALID_ARGUMENT;
    if (n == 0) return RAD_OK;
    if (!perm) return RAD_ERROR_INVALID_ARGUMENT;
    if (in->axis)
        for (i = 0; i < n; ++i)
            if (in->axis[i] > 5) return RAD_ERROR_INVALID_ARGUMENT;
    if (method == RAD_REORDER_CHAIN || method == RAD_REORDER_SKETCH) {
        if (!in->values || in->channels == 0 || in->channels > RAD__RO_MAXC ||
            in->block > RAD_REORDER_MAX_BLOCK)
            return RAD_ERROR_INVALID_ARGUMENT;
        if (!rad__mul_size(n, n, &nn) || !rad__mul_size(nn, in->channels, &bytes) ||
            n > 0x7FFFFFFFu)
            return RAD_ERROR_LIMIT;
    }
    if (method == RAD_REORDER_NONE) {
        for (i = 0; i < n; ++i) perm[i] = i;
        return RAD_OK;
    }
    r = rad__curve_order(hooks, in, perm);
    if (r != RAD_OK || method == RAD_REORDER_CURVE || n < 3) return r;
    /* The exact table is n^2 uint32 and n^3 channels work: above the threshold, sketches. */
    return rad__chain(hooks, method == RAD_REORDER_CHAIN && n <= RAD_REORDER_EXACT_MAX_N, in, perm);
}
