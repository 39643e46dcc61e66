/* test_conformance.c - one list of cases run on every compiled backend against references
 * computed here in double precision (backends/backend.h states the contract).
 *
 * Tolerances (docs/backends.md explains them):
 *  - float paths (float S, naive F): |y - y_ref| <= 1e-5 * sum_j |S_ij x_j| per element
 *    (about 2^7 float ulps of the absolute sum; a blocked or tree sum of n float terms is
 *    bounded by (block + log2 n) eps); naive k bounces: that times k(k+1)/2 (the rounding of
 *    each bounce is carried through the later ones).
 *  - BC1, any conformant decoder: each texel channel may decode anywhere the D3D/Khronos
 *    rules allow: endpoints and 3-colour black exactly, interpolants within
 *    1 + 0.03 |c0 - c1| levels of the exact value. The log decode is monotone, so every
 *    element of y lies in [sum lo_ij x_j, sum hi_ij x_j] (x >= 0), widened by the float bound
 *    above. Elements whose whole row is exactly zero must come back exactly 0.
 *  - BC1, known decoder (the CPU and OpenCL backends decode in software with Intel-style
 *    rounding; llvmpipe/lavapipe texture units round their own way): the exact result of that
 *    decoder (rad__bc1_multiply_reference_ex) to the float bound.
 * A backend that is compiled in but cannot start is SKIPPED with its reason, unless it is
 * named in RAD_REQUIRE_BACKENDS (CI names all four), where that is a failure. */
#include "backend.h"
#include "bc1.h"
#include "internal.h"
#include "rad.h"
#include "sceneio.h"
#include "test.h"
#include "threads.h"

#include <stdint.h>

static rad_hooks g_hooks;
static int g_threads;

/* ------------------------------------------------------------ small helpers */
static uint64_t g_rng = 0x9E3779B97F4A7C15ull;
static uint32_t rnd_u32(void)
{
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 7;
    g_rng ^= g_rng << 17;
    return (uint32_t)(g_rng >> 16);
}
static double rnd01(void) { return (rnd_u32() & 0xFFFFFF) / 16777216.0; }

typedef struct log_count {
    int errors;
    char last[256];
} log_count;

static void count_log(int level, const char *msg, void *user)
{
    log_count *lc = (log_count *)user;
    if (level == RAD_LOG_ERROR) {
        lc->errors++;
        snprintf(lc->last, sizeof lc->last, "%s", msg);
    }
}

/* ------------------------------------------------------------ cases */
enum { NVEC = 5 };
typedef struct conf_case {
    char name[96];
    rad_matrix m;
    uint32_t max_tile;
    /* storage owned by the case (views of a bake point into the bake instead) */
    float *planes[3], *f, *rho, *row_scale;
    uint8_t *blocks;
    uint32_t *perm;
    rad_outlier *outl;
    rad_bake *bake;
    /* block-sparse BC1: m is the sparse view, dense the same matrix with every block (the
     * dropped tiles' blocks decode to 0); references are computed on dense */
    int sparse;
    rad_matrix dense;
    uint8_t *sblocks;
    uint32_t *trs, *tcol;
} conf_case;

static void case_free(conf_case *c)
{
    int k;
    for (k = 0; k < 3; ++k) free(c->planes[k]);
    free(c->f);
    free(c->rho);
    free(c->row_scale);
    free(c->blocks);
    free(c->perm);
    free(c->outl);
    free(c->sblocks);
    free(c->trs);
    free(c->tcol);
    rad_bake_destroy(c->bake);
    memset(c, 0, sizeof *c);
}

/* Input vectors: plain, half zeros, huge, tiny, and 40 decades in one vector. */
static void make_vector(int which, uint32_t n, float *x)
{
    uint32_t i;
    for (i = 0; i < 3 * n; ++i) {
        double u = rnd01();
        switch (which) {
        case 0: x[i] = (float)u; break;
        case 1: x[i] = (i / 3) % 2 ? 0.0f : (float)u; break;
        case 2: x[i] = (float)(1e30 * (0.5 + u)); break;
        case 3: x[i] = (float)(1e-20 * (0.5 + u)); break;
        default: x[i] = (float)pow(10.0, -20.0 + 40.0 * u); break;
        }
    }
}
static const char *const vector_names[NVEC] = {"uniform", "half zeros", "huge 1e30", "tiny 1e-20",
                                               "1e-20..1e20"};

static void case_rgb_random(conf_case *c, uint32_t n, int zero_rows)
{
    size_t nn = (size_t)n * n, e;
    int k;
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "float S random n=%u%s", n, zero_rows ? " (zero rows)" : "");
    for (k = 0; k < 3; ++k) {
        c->planes[k] = (float *)malloc(nn * sizeof(float));
        for (e = 0; e < nn; ++e) {
            size_t row = e / n;
            c->planes[k][e] = zero_rows && row % 3 == 1 ? 0.0f : (float)(rnd01() / n);
        }
        c->m.rgb[k] = c->planes[k];
    }
    c->m.kind = RAD_MATRIX_RGB_F32;
    c->m.n = n;
}

static void case_naive_random(conf_case *c, uint32_t n, uint32_t bounces)
{
    size_t nn = (size_t)n * n, e;
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "naive F random n=%u k=%u", n, bounces);
    c->f = (float *)malloc(nn * sizeof(float));
    c->rho = (float *)malloc((size_t)n * 3 * sizeof(float));
    for (e = 0; e < nn; ++e) c->f[e] = (float)(rnd01() * 1.6 / n); /* rows sum to ~0.8 */
    for (e = 0; e < 3 * (size_t)n; ++e) c->rho[e] = (float)(0.2 + 0.7 * rnd01());
    c->m.kind = RAD_MATRIX_FORM_FACTORS_F32;
    c->m.n = n;
    c->m.f = c->f;
    c->m.rho = c->rho;
    c->m.bounces = bounces;
}

/* BC1 cases. mode 0: random block bytes (every mode and selector, both colour orders);
 * 1: a smooth log-level image with whole-texel zero regions, encoded (3-colour + black);
 * 2: mostly all-zero blocks; 3: outliers only (every block zero). */
static void case_bc1_synthetic(conf_case *c, uint32_t n, int mode)
{
    static const char *const names[4] = {"random blocks", "encoded smooth + zeros", "zero blocks",
                                         "outliers only"};
    uint32_t n4 = (n + 3) / 4 * 4, nb = n4 / 4, i, j;
    size_t b;
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "bc1 %s n=%u", names[mode], n);
    c->blocks = (uint8_t *)calloc((size_t)nb * nb, 8);
    if (mode == 0) {
        for (b = 0; b < (size_t)nb * nb * 8; ++b) c->blocks[b] = (uint8_t)rnd_u32();
    } else if (mode == 1 || mode == 2) {
        uint8_t *img = (uint8_t *)calloc((size_t)n4 * n4, 3);
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                double d = fabs((double)i - j) / n, v = 255.0 - 240.0 * d;
                int k, zero = mode == 1 ? ((i / 7 + j / 5) % 4 == 0) : ((i / 4 + j / 4) % 5 != 0);
                for (k = 0; k < 3; ++k) {
                    double q = zero ? 0.0 : v - 20.0 * k * rnd01();
                    img[((size_t)i * n4 + j) * 3 + (size_t)k] = (uint8_t)(q < 8 ? 8 : q);
                    if (zero) img[((size_t)i * n4 + j) * 3 + (size_t)k] = 0;
                }
            }
        rad__bc1_encode_image(NULL, img, n4, n4, RAD_BC1_LEVEL_DEFAULT, c->blocks);
        free(img);
    }
    c->perm = (uint32_t *)malloc(n * sizeof(uint32_t));
    for (i = 0; i < n; ++i) c->perm[i] = i;
    for (i = n; i > 1; --i) { /* random permutation */
        uint32_t r = rnd_u32() % i, t = c->perm[i - 1];
        c->perm[i - 1] = c->perm[r];
        c->perm[r] = t;
    }
    c->row_scale = (float *)malloc((size_t)n * 3 * sizeof(float));
    for (i = 0; i < 3 * n; ++i) c->row_scale[i] = (float)(0.6 + 0.8 * rnd01());
    c->m.outlier_count = mode == 3 ? (size_t)n * 2 : (size_t)n / 3;
    c->outl = (rad_outlier *)calloc(c->m.outlier_count + 1, sizeof(rad_outlier));
    for (b = 0; b < c->m.outlier_count; ++b) { /* distinct (row, col) pairs */
        c->outl[b].row = (uint32_t)(b % n);
        c->outl[b].col = (uint32_t)((b / n + 1 + b * 7) % n);
        c->outl[b].rgb[0] = (float)(0.05 + 0.3 * rnd01());
        c->outl[b].rgb[1] = (float)(0.05 + 0.3 * rnd01());
        c->outl[b].rgb[2] = (float)(0.05 + 0.3 * rnd01());
    }
    if (mode == 3 && n > 1) /* a few columns of outliers collide per row: keep them distinct */
        for (b = 0; b < c->m.outlier_count; ++b) c->outl[b].col = (uint32_t)((b % n + 1 + b / n) % n);
    c->m.kind = RAD_MATRIX_BC1;
    c->m.n = n;
    c->m.n4 = n4;
    c->m.blocks = c->blocks;
    c->m.block_bytes = (size_t)nb * nb * 8;
    c->m.perm = c->perm;
    c->m.shift = 8.0f;
    c->m.log_ref[0] = 0.21f;
    c->m.log_ref[1] = 0.17f;
    c->m.log_ref[2] = 0.09f;
    c->m.zero_level = 8;
    c->m.row_scale = c->row_scale;
    c->m.outliers = c->outl;
}

/* ------------------------------------------------------------ block-sparse BC1 cases */
/* Every texel of the block decodes to 0 in every channel under the exact rule: then under
 * every decoder too (endpoints and 3-colour black are exact). */
static int block_is_zero(const uint8_t *blk)
{
    float pal[12];
    uint32_t sel = rad__bc1_palette(blk, RAD_BC1_DECODE_EXACT, pal);
    int t, k;
    for (t = 0; t < 16; ++t)
        for (k = 0; k < 3; ++k)
            if (pal[3 * ((sel >> (2 * t)) & 3u) + (uint32_t)k] != 0.0f) return 0;
    return 1;
}

/* Turns the dense BC1 case c into a block-sparse one with tiles of ts texels: tiles with a
 * texel that is not zero are stored (edge tiles padded with zero blocks), the others dropped;
 * c->dense keeps the dense view. */
static void make_sparse(conf_case *c, uint32_t ts)
{
    uint32_t nb = c->m.n4 / 4, q = ts / 4, T = (c->m.n4 + ts - 1) / ts, ti, tj, by, bx, k = 0;
    size_t tb = (size_t)q * q * 8;
    uint8_t *keep = (uint8_t *)calloc((size_t)T * T, 1);
    for (by = 0; by < nb; ++by)
        for (bx = 0; bx < nb; ++bx)
            if (!block_is_zero(c->blocks + 8 * ((size_t)by * nb + bx))) keep[(size_t)(by / q) * T + bx / q] = 1;
    for (ti = 0; ti < (size_t)T * T; ++ti) k += keep[ti];
    c->dense = c->m;
    c->sparse = 1;
    c->sblocks = (uint8_t *)calloc(k ? k : 1, tb); /* zero tiles: no block, a valid pointer */
    c->trs = (uint32_t *)calloc((size_t)T + 1, sizeof(uint32_t));
    c->tcol = (uint32_t *)calloc(k ? k : 1, sizeof(uint32_t));
    for (ti = 0, k = 0; ti < T; ++ti) {
        c->trs[ti] = k;
        for (tj = 0; tj < T; ++tj) {
            if (!keep[(size_t)ti * T + tj]) continue;
            c->tcol[k] = tj;
            for (by = 0; by < q; ++by)
                for (bx = 0; bx < q; ++bx) {
                    uint32_t gy = ti * q + by, gx = tj * q + bx;
                    if (gy < nb && gx < nb)
                        memcpy(c->sblocks + k * tb + 8 * ((size_t)by * q + bx), c->blocks + 8 * ((size_t)gy * nb + gx), 8);
                }
            ++k;
        }
    }
    c->trs[T] = k;
    c->m.blocks = c->sblocks;
    c->m.block_bytes = k * tb;
    c->m.tile_size = ts;
    c->m.tile_count = k;
    c->m.tile_row_start = c->trs;
    c->m.tile_col = c->tcol;
    free(keep);
}

/* Dense BC1 matrices with zero tiles, made sparse: random blocks (mode 0) or an encoded smooth
 * image (mode 1) kept where the pattern says, blocks elsewhere replaced by zero blocks with
 * random selectors (zero in value, not in bytes). Patterns: */
enum { PAT_BAND, PAT_DIAG_TILES, PAT_HALF_TILES, PAT_ONE_TILE, PAT_NO_TILE };
static void case_bc1_sparse(conf_case *c, uint32_t n, int mode, uint32_t ts, int pattern, uint32_t arg)
{
    static const char *const pats[5] = {"band", "diagonal tiles", "half the tiles", "one tile", "no tile"};
    uint32_t nb, q = ts / 4, T, by, bx;
    uint8_t *coin;
    case_bc1_synthetic(c, n, mode);
    nb = c->m.n4 / 4;
    T = (c->m.n4 + ts - 1) / ts;
    coin = (uint8_t *)malloc((size_t)T * T);
    for (by = 0; by < T * T; ++by) coin[by] = (uint8_t)(rnd_u32() & 1);
    for (by = 0; by < nb; ++by)
        for (bx = 0; bx < nb; ++bx) {
            uint32_t ti = by / q, tj = bx / q, keep;
            uint8_t *blk = c->blocks + 8 * ((size_t)by * nb + bx);
            switch (pattern) {
            case PAT_BAND: keep = (by > bx ? by - bx : bx - by) <= arg; break;
            case PAT_DIAG_TILES: keep = ti == tj; break;
            case PAT_HALF_TILES: keep = coin[ti * T + tj]; break;
            case PAT_ONE_TILE: keep = ti * T + tj == arg; break;
            default: keep = 0; break;
            }
            if (!keep) {
                uint32_t sel = rnd_u32();
                memset(blk, 0, 4);
                memcpy(blk + 4, &sel, 4);
            }
        }
    free(coin);
    make_sparse(c, ts);
    snprintf(c->name, sizeof c->name, "bc1 sparse %s %s n=%u tile %u (%u of %u tiles)", pats[pattern],
             mode ? "encoded" : "random", n, ts, c->m.tile_count, T * T);
}

/* ------------------------------------------------------------ references */
static void ref_float(const rad_matrix *m, const float *x, double *y, double *a)
{
    uint32_t n = m->n, i, j;
    int k;
    if (m->kind == RAD_MATRIX_RGB_F32) {
        for (i = 0; i < n; ++i)
            for (k = 0; k < 3; ++k) {
                double s = 0, sa = 0;
                for (j = 0; j < n; ++j) {
                    double p = (double)m->rgb[k][(size_t)i * n + j] * x[3 * (size_t)j + k];
                    s += p;
                    sa += fabs(p);
                }
                y[3 * i + k] = s;
                a[3 * i + k] = sa;
            }
        return;
    }
    { /* naive: t_1 = F (rho o x), t_{b+1} = F (rho o t_b), y = sum t_b (and |.| throughout) */
        double *t = (double *)calloc(3 * (size_t)n, sizeof(double)), *ta = (double *)calloc(3 * (size_t)n, sizeof(double));
        double *u = (double *)calloc(3 * (size_t)n, sizeof(double)), *ua = (double *)calloc(3 * (size_t)n, sizeof(double));
        uint32_t b;
        for (i = 0; i < 3 * n; ++i) {
            t[i] = x[i];
            ta[i] = fabs(x[i]);
            y[i] = a[i] = 0;
        }
        for (b = 0; b < m->bounces; ++b) {
            for (i = 0; i < 3 * n; ++i) {
                u[i] = m->rho[i] * t[i];
                ua[i] = fabs(m->rho[i]) * ta[i];
            }
            for (i = 0; i < n; ++i)
                for (k = 0; k < 3; ++k) {
                    double s = 0, sa = 0;
                    for (j = 0; j < n; ++j) {
                        double fv = m->f[(size_t)i * n + j];
                        s += fv * u[3 * j + k];
                        sa += fabs(fv) * ua[3 * j + k];
                    }
                    t[3 * i + k] = s;
                    ta[3 * i + k] = sa;
                }
            for (i = 0; i < 3 * n; ++i) {
                y[i] += t[i];
                a[i] += ta[i];
            }
        }
        free(t);
        free(ta);
        free(u);
        free(ua);
    }
}

/* Per-texel decode interval allowed by the format rules, in 8-bit levels. */
static void texel_bounds(const uint8_t blk[8], int t, int k, double *lo, double *hi)
{
    float pal[12];
    uint32_t sel = rad__bc1_palette(blk, RAD_BC1_DECODE_EXACT, pal);
    uint32_t c0 = (uint32_t)blk[0] | ((uint32_t)blk[1] << 8), c1 = (uint32_t)blk[2] | ((uint32_t)blk[3] << 8);
    uint32_t s = (sel >> (2 * t)) & 3u;
    double v = pal[3 * s + k];
    if (s <= 1 || (c0 <= c1 && s == 3)) {
        *lo = *hi = v; /* endpoints and 3-colour black are exact in every decoder */
        return;
    }
    {
        double tol = 1.0 + 0.03 * fabs((double)pal[k] - pal[3 + k]);
        *lo = v - tol < 0 ? 0 : v - tol;
        *hi = v + tol > 255 ? 255 : v + tol;
        if (pal[k] == 0 && pal[3 + k] == 0) *lo = *hi = 0; /* both endpoints 0: exactly 0 */
    }
}

/* y_lo, y_hi: the interval of the spec bound; a: sum of |hi x| (for the float slack);
 * zero: 1 where the row is exactly zero for this x. */
static void ref_bc1_bounds(const rad_matrix *m, const float *x, double *ylo, double *yhi, double *a, int *zero)
{
    uint32_t n = m->n, nb = m->n4 / 4, by, bx;
    size_t o, i;
    for (i = 0; i < 3 * (size_t)n; ++i) ylo[i] = yhi[i] = a[i] = 0;
    for (by = 0; by < nb; ++by)
        for (bx = 0; bx < nb; ++bx) {
            const uint8_t *blk = (const uint8_t *)m->blocks + 8 * ((size_t)by * nb + bx);
            int t, k;
            for (t = 0; t < 16; ++t) {
                uint32_t row = 4 * by + (uint32_t)t / 4, col = 4 * bx + (uint32_t)t % 4, oi, oj;
                if (row >= n || col >= n) continue;
                oi = m->perm[row];
                oj = m->perm[col];
                for (k = 0; k < 3; ++k) {
                    double lo, hi, sc = m->row_scale ? m->row_scale[3 * oi + k] : 1.0, xv = x[3 * oj + k];
                    double vlo, vhi;
                    texel_bounds(blk, t, k, &lo, &hi);
                    vlo = rad_log_decode((float)lo, m->log_ref[k], m->shift, m->zero_level) * (1 - 1e-6);
                    vhi = rad_log_decode((float)hi, m->log_ref[k], m->shift, m->zero_level) * (1 + 1e-6);
                    ylo[3 * oi + k] += vlo * sc * xv;
                    yhi[3 * oi + k] += vhi * sc * xv;
                    a[3 * oi + k] += fabs(vhi * sc * xv);
                }
            }
        }
    for (o = 0; o < m->outlier_count; ++o) {
        const rad_outlier *ol = &m->outliers[o];
        int k;
        for (k = 0; k < 3; ++k) {
            double p = (double)ol->rgb[k] * x[3 * (size_t)ol->col + k];
            ylo[3 * (size_t)ol->row + k] += p;
            yhi[3 * (size_t)ol->row + k] += p;
            a[3 * (size_t)ol->row + k] += fabs(p);
        }
    }
    for (i = 0; i < 3 * (size_t)n; ++i) zero[i] = yhi[i] == 0.0;
}

/* ------------------------------------------------------------ running a case */
typedef struct backend_slot {
    int kind;
    const char *name;
    rad_device *dev;       /* default tiling */
    rad_device_info info;
    int known_decoder;     /* RAD_BC1_DECODE_* or -1 */
    int sparse_ok;         /* accepts block-sparse BC1 views */
    char sparse_why[200];  /* why not */
    log_count log;
    rad_hooks hooks;
} backend_slot;

/* Backends whose caps say they implement block-sparse BC1 views (all four): refusing one is a
 * failure there, a SKIP only for a backend that does not claim them. */
static int must_sparse(int kind) { return (rad__backend_caps(kind) & RAD__CAP_BC1_SPARSE) != 0; }

/* Whether name is in the comma/space-separated list of environment variable var. */
static int listed(const char *var, const char *name)
{
    const char *req = getenv(var);
    size_t len = strlen(name);
    while (req && *req) {
        while (*req == ' ' || *req == ',') ++req;
        if (strncmp(req, name, len) == 0 && (req[len] == 0 || req[len] == ' ' || req[len] == ',')) return 1;
        while (*req && *req != ' ' && *req != ',') ++req;
    }
    return 0;
}

static int required(const char *name) { return listed("RAD_REQUIRE_BACKENDS", name); }

/* RAD_TEST_BACKENDS limits the run to the backends it names (scripts/gpu-check.sh runs the GL
 * backend once per context path); unset: every compiled backend. */
static int selected(const char *name)
{
    const char *sel = getenv("RAD_TEST_BACKENDS");
    return !sel || !*sel || listed("RAD_TEST_BACKENDS", name);
}

static rad_result open_device(backend_slot *s, uint32_t max_tile, uint32_t flags, rad_device **dev)
{
    rad_device_desc d;
    memset(&d, 0, sizeof d);
    d.backend = s->kind;
    d.max_tile = max_tile;
    d.flags = flags;
    d.hooks = s->hooks;
    return rad_device_create(&d, dev);
}

static uint32_t sparse_tiles(rad_device *dev)
{
    rad_device_info info;
    return rad_device_get_info(dev, &info) == RAD_OK ? info.tiles : 0;
}

static int decoder_of(const rad_device_info *info)
{
    if (info->backend == RAD_BACKEND_CPU || info->backend == RAD_BACKEND_CL) return RAD_BC1_DECODE_INTEL;
    /* Vulkan's buffer fallback (no BC1 images, or RAD_VK_FORCE_BC1_BUFFER) decodes like the CPU */
    if (strstr(info->name, "[BC1 decoded in the shader]")) return RAD_BC1_DECODE_INTEL;
    if (strstr(info->name, "llvmpipe") || strstr(info->name, "lavapipe")) return RAD_BC1_DECODE_LLVMPIPE;
    return -1;
}

/* Runs one case on one device for every input vector; prints the worst error / allowed.
 * A sparse case runs the equivalent dense view first: the sparse result must match that to
 * the float bound, and both the references of the dense view. check_bytes: the sparse view
 * must take device memory by its stored tiles (default tiling only). */
static void run_case(backend_slot *s, rad_device *dev, const conf_case *c, const char *tile_note, int check_bytes)
{
    const rad_matrix *ref = c->sparse ? &c->dense : &c->m;
    uint32_t n = c->m.n;
    size_t i, len = 3 * (size_t)n;
    float *x = (float *)malloc(len * sizeof(float)), *y = (float *)malloc(len * sizeof(float));
    float *xs = NULL, *yd = NULL;
    double *r = (double *)malloc(len * sizeof(double)), *r2 = (double *)malloc(len * sizeof(double));
    double *a = (double *)malloc(len * sizeof(double)), *a2 = (double *)malloc(len * sizeof(double));
    int *zero = (int *)malloc(len * sizeof(int));
    double worst = 0, worst_dec = 0, worst_dense = 0;
    uint64_t dense_bytes = 0, sparse_bytes = 0;
    char name[200];
    int v;
    rad_result res;
    snprintf(name, sizeof name, "conformance %s: %s%s", s->name, c->name, tile_note);
    if (c->sparse && !s->sparse_ok && !must_sparse(s->kind)) {
        TEST_SKIP(name, s->sparse_why);
        goto out;
    }
    TEST_BEGIN(name);
    if (c->sparse) {
        rad_device_info info;
        xs = (float *)malloc(NVEC * len * sizeof(float));
        yd = (float *)malloc(NVEC * len * sizeof(float));
        for (v = 0; v < NVEC; ++v) make_vector(v, n, xs + v * len);
        res = rad_device_upload_matrix(dev, &c->dense);
        CHECK_RESULT(res, RAD_OK);
        for (v = 0; v < NVEC && res == RAD_OK; ++v)
            CHECK_RESULT(rad_device_relight(dev, xs + v * len, len, yd + v * len, len), RAD_OK);
        rad_device_get_info(dev, &info);
        dense_bytes = info.device_bytes;
    }
    res = rad_device_upload_matrix(dev, &c->m);
    CHECK_RESULT(res, RAD_OK);
    if (c->sparse && res == RAD_OK) {
        rad_device_info info;
        uint32_t ts = c->m.tile_size, T = (c->m.n4 + ts - 1) / ts;
        uint64_t limit = dense_bytes - (uint64_t)c->m.n4 * c->m.n4 / 2 + c->m.block_bytes +
                         4 * ((uint64_t)T + 1 + c->m.tile_count) + 65536;
        rad_device_get_info(dev, &info);
        sparse_bytes = info.device_bytes;
        if (check_bytes && must_sparse(s->kind))
            CHECK(sparse_bytes <= limit, "sparse view takes %llu device bytes, dense %llu: more than the stored tiles "
                  "explain (%llu)", (unsigned long long)sparse_bytes, (unsigned long long)dense_bytes,
                  (unsigned long long)limit);
    }
    for (v = 0; v < NVEC && res == RAD_OK; ++v) {
        if (c->sparse) memcpy(x, xs + v * len, len * sizeof(float));
        else make_vector(v, n, x);
        for (i = 0; i < len; ++i) y[i] = -12345.0f;
        CHECK_RESULT(rad_device_relight(dev, x, len, y, len), RAD_OK);
        if (c->m.kind != RAD_MATRIX_BC1) {
            double k = c->m.kind == RAD_MATRIX_FORM_FACTORS_F32 ? c->m.bounces * (c->m.bounces + 1.0) / 2 : 1.0;
            ref_float(&c->m, x, r, a);
            for (i = 0; i < len; ++i) {
                double err = fabs(y[i] - r[i]), tol = 1e-5 * k * a[i];
                if (!(err <= tol)) {
                    CHECK(err <= tol, "%s x: y[%zu] = %.9g, reference %.9g, |err| %.3g > %.3g",
                          vector_names[v], i, (double)y[i], r[i], err, tol);
                    break;
                }
                if (tol > 0 && err / tol > worst) worst = err / tol;
            }
            continue;
        }
        ref_bc1_bounds(ref, x, r, r2, a, zero);
        if (c->sparse) {
            /* the same backend on the dense view: float rounding apart, the same sums */
            const float *d = yd + v * len;
            for (i = 0; i < len; ++i) {
                double e = fabs((double)y[i] - d[i]), tol = 1e-5 * a[i];
                if (!(e <= tol)) {
                    CHECK(e <= tol, "%s x: y[%zu] = %.9g, the dense view gave %.9g, |err| %.3g > %.3g", vector_names[v],
                          i, (double)y[i], (double)d[i], e, tol);
                    break;
                }
                if (tol > 0 && e / tol > worst_dense) worst_dense = e / tol;
            }
        }
        for (i = 0; i < len; ++i) {
            double slack = 1e-5 * a[i], err = 0;
            if (zero[i]) {
                if (y[i] != 0.0f) {
                    CHECK(y[i] == 0.0f, "%s x: y[%zu] = %.9g must be exactly 0", vector_names[v], i, (double)y[i]);
                    break;
                }
                continue;
            }
            if (y[i] < r[i] - slack || y[i] > r2[i] + slack || y[i] != y[i]) {
                CHECK(0, "%s x: y[%zu] = %.9g outside the decoding-rule bound [%.9g, %.9g]", vector_names[v], i,
                      (double)y[i], r[i], r2[i]);
                break;
            }
            if (y[i] < r[i]) err = (r[i] - y[i]) / slack;
            if (y[i] > r2[i]) err = (y[i] - r2[i]) / slack;
            if (err > worst) worst = err;
        }
        if (s->known_decoder >= 0) {
            /* the exact result of this backend's decoder */
            CHECK_RESULT(rad__bc1_multiply_reference_ex(ref, s->known_decoder, x, r), RAD_OK);
            for (i = 0; i < len; ++i) {
                double e = fabs(y[i] - r[i]), tol = 1e-5 * a[i];
                if (!(e <= tol)) {
                    CHECK(e <= tol, "%s x: y[%zu] = %.9g, decoder reference %.9g, |err| %.3g > %.3g", vector_names[v],
                          i, (double)y[i], r[i], e, tol);
                    break;
                }
                if (tol > 0 && e / tol > worst_dec) worst_dec = e / tol;
            }
        }
    }
    if (c->m.kind == RAD_MATRIX_BC1)
        printf("  %s: worst excess over the decoding-rule interval %.2g of the float slack; vs own decoder %.2g%s\n",
               name, worst, worst_dec, s->known_decoder >= 0 ? "" : " (decoder unknown: not checked)");
    else
        printf("  %s: worst error %.2g of the float bound\n", name, worst);
    if (c->sparse)
        printf("  %s: vs the dense view %.2g of the float bound; device bytes dense %llu, sparse %llu (%u tiles on the "
               "device)\n", name, worst_dense, (unsigned long long)dense_bytes, (unsigned long long)sparse_bytes,
               sparse_tiles(dev));
    TEST_END();
out:
    free(x);
    free(y);
    free(xs);
    free(yd);
    free(r);
    free(r2);
    free(a);
    free(a2);
    free(zero);
}

/* The AUTO device must give the reference result too (within the decoding-rule bound). */
static int run_auto_case(rad_device *dev, const conf_case *c)
{
    size_t i, len = 3 * (size_t)c->m.n;
    float *x = (float *)malloc(len * sizeof(float)), *y = (float *)malloc(len * sizeof(float));
    double *lo = (double *)malloc(len * sizeof(double)), *hi = (double *)malloc(len * sizeof(double));
    double *a = (double *)malloc(len * sizeof(double));
    int *zero = (int *)malloc(len * sizeof(int)), ok = 1;
    make_vector(0, c->m.n, x);
    ok = rad_device_upload_matrix(dev, &c->m) == RAD_OK && rad_device_relight(dev, x, len, y, len) == RAD_OK;
    ref_bc1_bounds(&c->m, x, lo, hi, a, zero);
    for (i = 0; ok && i < len; ++i)
        ok = zero[i] ? y[i] == 0.0f : (y[i] >= lo[i] - 1e-5 * a[i] && y[i] <= hi[i] + 1e-5 * a[i]);
    free(x);
    free(y);
    free(lo);
    free(hi);
    free(a);
    free(zero);
    return ok;
}

/* Bad views are refused the same way by every backend. */
static void run_bad_views(backend_slot *s, rad_device *dev)
{
    conf_case c;
    char name[160];
    uint32_t save;
    snprintf(name, sizeof name, "conformance %s: bad matrix views are refused", s->name);
    TEST_BEGIN(name);
    case_bc1_synthetic(&c, 9, 0);
    save = c.perm[1];
    c.perm[1] = c.perm[0]; /* not a permutation */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.perm[1] = save;
    c.outl[0].col = 9; /* index out of range */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_BAD_INDEX);
    c.outl[0].col = 0;
    c.m.block_bytes -= 8;
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.m.block_bytes += 8;
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_OK);
    {
        rad_device_info info;
        CHECK_RESULT(rad_device_get_info(dev, &info), RAD_OK);
        CHECK(info.backend == s->kind, "info.backend %d", info.backend);
        CHECK(info.device_bytes >= c.m.block_bytes, "device_bytes %llu < %zu", (unsigned long long)info.device_bytes,
              c.m.block_bytes);
    }
    case_free(&c);
    TEST_END();
}

/* Does the backend take block-sparse views? Tried on a small valid one: RAD_ERROR_UNAVAILABLE
 * or RAD_ERROR_INVALID_ARGUMENT means no (its sparse cases SKIP with that reason; this check
 * FAILS where must_sparse); anything else means yes, and every sparse case must then pass. */
static void probe_sparse(backend_slot *s)
{
    conf_case c;
    rad_result r;
    char name[160];
    case_bc1_sparse(&c, 8, 0, 4, PAT_ONE_TILE, 1);
    r = rad_device_upload_matrix(s->dev, &c.m);
    s->sparse_ok = !(r == RAD_ERROR_UNAVAILABLE || r == RAD_ERROR_INVALID_ARGUMENT);
    snprintf(s->sparse_why, sizeof s->sparse_why, "the backend refuses block-sparse BC1 views (%s)",
             rad_result_string(r));
    snprintf(name, sizeof name, "conformance %s: accepts block-sparse BC1 views", s->name);
    if (s->sparse_ok || must_sparse(s->kind)) {
        TEST_BEGIN(name);
        CHECK_RESULT(r, RAD_OK);
        TEST_END();
    } else {
        TEST_SKIP(name, s->sparse_why);
    }
    case_free(&c);
}

/* Broken tile indexes are refused with RAD_ERROR_INVALID_ARGUMENT by every backend, before
 * anything reaches a device (and without reading past the view's arrays). */
static void run_bad_sparse(backend_slot *s, rad_device *dev)
{
    conf_case c;
    char name[160];
    uint32_t save, T, k;
    size_t bytes;
    snprintf(name, sizeof name, "conformance %s: bad block-sparse tile indexes are refused", s->name);
    TEST_BEGIN(name);
    case_bc1_sparse(&c, 37, 0, 8, PAT_BAND, 2); /* T = 5, rows of 2-3 tiles */
    T = (c.m.n4 + 7) / 8;
    bytes = c.m.block_bytes;
    CHECK(c.m.tile_count > T && c.trs[2] > c.trs[1] + 1, "test matrix: %u tiles", c.m.tile_count);
    save = c.trs[2];
    c.trs[2] = c.trs[1] - 1; /* row starts not monotone */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.trs[2] = save;
    save = c.tcol[1];
    c.tcol[1] = T; /* column past the last tile */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.tcol[1] = c.tcol[0]; /* columns not ascending within the row */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.tcol[1] = save;
    c.m.tile_count++; /* tile count disagrees with block_bytes and the last row start */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.m.tile_count--;
    c.m.block_bytes -= 8; /* block bytes not tile_count whole tiles */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.m.block_bytes = bytes;
    c.trs[T]--; /* last row start is not tile_count */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.trs[T]++;
    c.trs[0] = 1; /* first row start is not 0 */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.trs[0] = 0;
    c.m.tile_size = 6; /* not a multiple of 4 */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.m.tile_size = 0;
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.m.tile_size = 8;
    k = c.m.tile_count;
    c.m.tile_col = NULL; /* stored tiles without columns */
    CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_ERROR_INVALID_ARGUMENT);
    c.m.tile_col = c.tcol;
    CHECK(k == c.trs[T], "restored");
    if (s->sparse_ok) CHECK_RESULT(rad_device_upload_matrix(dev, &c.m), RAD_OK);
    case_free(&c);
    TEST_END();
}

int main(void)
{
    enum { NCASE = 32 };
    conf_case cases[NCASE];
    int nc = 0, nc_dense, first_sparse, b, i;
    rad_cli_scene cs;
    char err[256];

    rad_threads_hooks(&g_hooks, &g_threads);
    memset(cases, 0, sizeof cases);
    /* float S and naive F: sizes 1, not a multiple of 4, a few hundred */
    case_rgb_random(&cases[nc++], 1, 0);
    case_rgb_random(&cases[nc++], 37, 1);
    case_rgb_random(&cases[nc++], 301, 0);
    case_naive_random(&cases[nc++], 1, 3);
    case_naive_random(&cases[nc++], 37, 8);
    case_naive_random(&cases[nc++], 301, 4);
    case_bc1_synthetic(&cases[nc++], 1, 0);
    case_bc1_synthetic(&cases[nc++], 5, 0);
    case_bc1_synthetic(&cases[nc++], 37, 0);
    case_bc1_synthetic(&cases[nc++], 301, 0);
    case_bc1_synthetic(&cases[nc++], 150, 1);
    case_bc1_synthetic(&cases[nc++], 150, 2);
    case_bc1_synthetic(&cases[nc++], 150, 3);
    /* the Cornell box bake: float S, naive F (8 bounces), BC1 with the default settings */
    if (rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err) == RAD_OK) {
        rad_bake_desc bd;
        rad_bake *fb = NULL, *cb = NULL;
        rad_compress_desc cd;
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 400;
        bd.keep_form_factors = 1;
        bd.hooks = g_hooks;
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.reorder = RAD_REORDER_DEFAULT;
        cd.quality = RAD_QUALITY_NORMAL;
        if (rad_bake_create(&bd, &fb) == RAD_OK && rad_bake_compress(fb, &cd, &cb) == RAD_OK) {
            rad_bake_info info;
            rad_bake_get_info(fb, &info);
            cases[nc].bake = fb;
            rad_bake_get_matrix(fb, RAD_MATRIX_RGB_F32, &cases[nc].m);
            snprintf(cases[nc++].name, sizeof cases[0].name, "float S cornell n=%u", info.patch_count);
            rad_bake_get_matrix(fb, RAD_MATRIX_FORM_FACTORS_F32, &cases[nc].m);
            cases[nc].m.bounces = 8;
            snprintf(cases[nc++].name, sizeof cases[0].name, "naive F cornell n=%u k=8", info.patch_count);
            cases[nc].bake = cb;
            rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &cases[nc].m);
            snprintf(cases[nc].name, sizeof cases[0].name, "bc1 cornell n=%u (%zu outliers)", info.patch_count,
                     cases[nc].m.outlier_count);
            nc++;
        } else {
            TEST_BEGIN("conformance: cornell bake");
            CHECK(0, "bake failed");
            TEST_END();
            rad_bake_destroy(fb);
        }
        rad_cli_scene_free(&cs);
    }
    nc_dense = nc;
    /* block-sparse BC1: tiles of 4, 64 and 128 texels, n not a multiple of the tile, edge
     * tiles padded; band and diagonal-tile matrices, half the tiles (tile 4: several thousand
     * tiles, more than one texture array holds), one tile, none (outliers only) */
    first_sparse = nc;
    case_bc1_sparse(&cases[nc++], 301, 0, 64, PAT_BAND, 6);
    case_bc1_sparse(&cases[nc++], 301, 0, 64, PAT_DIAG_TILES, 0);
    case_bc1_sparse(&cases[nc++], 301, 0, 4, PAT_HALF_TILES, 0);
    case_bc1_sparse(&cases[nc++], 301, 1, 128, PAT_BAND, 20);
    case_bc1_sparse(&cases[nc++], 150, 1, 128, PAT_DIAG_TILES, 0);
    case_bc1_sparse(&cases[nc++], 37, 0, 64, PAT_ONE_TILE, 0);
    case_bc1_sparse(&cases[nc++], 150, 0, 4, PAT_ONE_TILE, 37 * 38);
    case_bc1_sparse(&cases[nc++], 150, 3, 64, PAT_NO_TILE, 0);

    for (b = RAD_BACKEND_AUTO + 1; b < RAD_BACKEND_COUNT; ++b) { /* every backend of the list */
        backend_slot s;
        rad_result r;
        char name[160];
        memset(&s, 0, sizeof s);
        s.kind = b;
        s.name = rad_backend_name(b);
        s.hooks = g_hooks;
        s.hooks.log = count_log;
        s.hooks.log_user = &s.log;
        snprintf(name, sizeof name, "conformance %s: device starts", s.name);
        if (!selected(s.name)) {
            TEST_SKIP(name, "not selected (RAD_TEST_BACKENDS)");
            continue;
        }
        if (!rad_backend_compiled(s.kind)) {
            if (required(s.name)) {
                TEST_BEGIN(name);
                CHECK(0, "backend %s is required (RAD_REQUIRE_BACKENDS) but not compiled in", s.name);
                TEST_END();
            } else {
                TEST_SKIP(name, "not compiled into this build");
            }
            continue;
        }
        r = open_device(&s, 0, 0, &s.dev);
        if (r != RAD_OK) {
            char why[400];
            snprintf(why, sizeof why, "%s: %s", rad_result_string(r), s.log.last[0] ? s.log.last : "no reason logged");
            if (required(s.name)) {
                TEST_BEGIN(name);
                CHECK(0, "required backend cannot start: %s", why);
                TEST_END();
            } else {
                TEST_SKIP(name, why);
            }
            continue;
        }
        rad_device_get_info(s.dev, &s.info);
        s.known_decoder = decoder_of(&s.info);
        printf("  %s device: %s (max tile %u)\n", s.name, s.info.name, s.info.max_tile);
        probe_sparse(&s);
        for (i = 0; i < nc; ++i) run_case(&s, s.dev, &cases[i], "", 1);
        run_bad_views(&s, s.dev);
        run_bad_sparse(&s, s.dev);
        /* the matrix split over several tiles, forced small (a non-multiple of 4 rounds down), on
         * every backend that tiles (max_tile 0: it does not, as the CPU backend) */
        if (s.info.max_tile != 0) {
            static const uint32_t tiles[2] = {10, 64};
            int t;
            for (t = 0; t < 2; ++t) {
                rad_device *dev = NULL;
                char note[64];
                snprintf(note, sizeof note, " [max_tile %u]", tiles[t]);
                if (open_device(&s, tiles[t], 0, &dev) != RAD_OK) {
                    TEST_BEGIN(name);
                    CHECK(0, "device with max_tile %u does not start", tiles[t]);
                    TEST_END();
                    continue;
                }
                for (i = 0; i < nc; ++i)
                    if (cases[i].m.n >= 37) {
                        rad_device_info info;
                        run_case(&s, dev, &cases[i], note, 0);
                        rad_device_get_info(dev, &info);
                        if (i == nc_dense - 1) {
                            char tn[200];
                            uint32_t n4 = (cases[i].m.n + 3) / 4 * 4, side = tiles[t] / 4 * 4, want;
                            want = (n4 + side - 1) / side;
                            snprintf(tn, sizeof tn, "conformance %s: max_tile %u splits n=%u into %u^2 tiles", s.name,
                                     tiles[t], cases[i].m.n, want);
                            TEST_BEGIN(tn);
                            CHECK(info.max_tile == side, "max_tile reported %u, expected %u", info.max_tile, side);
                            CHECK(info.tiles == want * want, "tiles reported %u, expected %u", info.tiles, want * want);
                            TEST_END();
                        }
                    }
                rad_device_destroy(dev);
            }
        }
        /* the API's own validation: no error messages on a full cycle */
        {
            rad_device *dev = NULL;
            int before = s.log.errors;
            snprintf(name, sizeof name, "conformance %s: debug/validation run reports no errors", s.name);
            r = open_device(&s, 16, RAD_DEVICE_DEBUG, &dev);
            if (dev) {
                run_case(&s, dev, &cases[8], " [debug]", 0);
                run_case(&s, dev, &cases[4], " [debug]", 0);
                run_case(&s, dev, &cases[first_sparse], " [debug]", 0);
                run_case(&s, dev, &cases[first_sparse + 2], " [debug]", 0);
                run_case(&s, dev, &cases[first_sparse + 7], " [debug]", 0); /* no tile: no array at all */
                rad_device_destroy(dev);
            }
            TEST_BEGIN(name);
            CHECK_RESULT(r, RAD_OK);
            CHECK(s.log.errors == before, "%d error messages, last: %s", s.log.errors - before, s.log.last);
            TEST_END();
        }
        rad_device_destroy(s.dev);
    }
    { /* AUTO: a GPU API on hardware if one starts, else the native CPU backend, never a
       * software GPU device while the CPU backend is compiled in */
        rad_device_desc d;
        rad_device *dev = NULL;
        rad_device_info info;
        TEST_BEGIN("conformance: auto picks hardware or the CPU backend");
        memset(&d, 0, sizeof d);
        d.backend = RAD_BACKEND_AUTO;
        d.hooks = g_hooks;
        CHECK_RESULT(rad_device_create(&d, &dev), RAD_OK);
        if (dev) {
            CHECK_RESULT(rad_device_get_info(dev, &info), RAD_OK);
            printf("  auto chose %s (%s)\n", rad_backend_name(info.backend), info.name);
            CHECK(!info.software || !rad_backend_compiled(RAD_BACKEND_CPU), "auto chose software device %s", info.name);
            CHECK(run_auto_case(dev, &cases[9]), "auto device result differs from the reference");
            rad_device_destroy(dev);
        }
        TEST_END();
    }
    if (rad_backend_compiled(RAD_BACKEND_GL) && selected("gl")) {
        /* RAD_GL_CONTEXT: each path gives a device of that path or none; others are refused */
        static const char *const want[3] = {"egl", "osmesa", "bogus"}, *const tag[3] = {"EGL device", "OSMesa", ""};
        const char *prev = getenv("RAD_GL_CONTEXT");
        char saved[64];
        int k;
        snprintf(saved, sizeof saved, "%s", prev ? prev : "");
        TEST_BEGIN("conformance gl: RAD_GL_CONTEXT picks the context path");
        for (k = 0; k < 3; ++k) {
            backend_slot s;
            rad_device *dev = NULL;
            rad_result r;
            memset(&s, 0, sizeof s);
            s.kind = RAD_BACKEND_GL;
            s.hooks = g_hooks;
            s.hooks.log = count_log;
            s.hooks.log_user = &s.log;
            setenv("RAD_GL_CONTEXT", want[k], 1);
            r = open_device(&s, 0, 0, &dev);
            if (k == 2) {
                CHECK_RESULT(r, RAD_ERROR_UNAVAILABLE);
                CHECK(strstr(s.log.last, "RAD_GL_CONTEXT") != NULL, "refusal not logged: %s", s.log.last);
            } else if (r == RAD_OK) {
                rad_device_info info;
                rad_device_get_info(dev, &info);
                printf("  RAD_GL_CONTEXT=%s: %s\n", want[k], info.name);
                CHECK(strstr(info.name, tag[k]) != NULL, "RAD_GL_CONTEXT=%s gave %s", want[k], info.name);
            } else {
                printf("  RAD_GL_CONTEXT=%s: no device (%s)\n", want[k], s.log.last);
                CHECK_RESULT(r, RAD_ERROR_UNAVAILABLE);
            }
            rad_device_destroy(dev);
        }
        if (prev) setenv("RAD_GL_CONTEXT", saved, 1);
        else unsetenv("RAD_GL_CONTEXT");
        TEST_END();
    }
    for (i = 0; i < nc; ++i) case_free(&cases[i]);
    return TEST_EXIT();
}
