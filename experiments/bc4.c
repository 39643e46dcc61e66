/* bc4.c - BC4 (RGTC1 UNORM) codec: the spec decoder and a search encoder for data (uniform
 * squared error, exact zeros kept). See bc4.h for the format and the levels.
 *
 * Internally a texel value is an integer on the 1/35-level grid ("u35", 0..8925): every
 * palette value of either mode is on it (interpolants are k/7 or k/5 of an integer sum), so
 * errors are exact integers and the search is deterministic. A candidate is (mode, lo, hi)
 * with lo <= hi the low and high ends of the evenly spaced levels:
 *   mode 8 (red0 > red1):  red0 = hi, red1 = lo, hi > lo, levels lo + k (hi - lo) / 7, k = 0..7
 *   mode 6 (red0 <= red1): red0 = lo, red1 = hi,         levels lo + k (hi - lo) / 5, k = 0..5,
 *                          plus 0 and 255. */
#include "bc4.h"

#include <string.h>

#define RAD__BC4_U35_MAX 8925 /* 35 * 255 */
#define RAD__BC4_INVALID INT64_MAX

enum { RAD__BC4_MODE8 = 0, RAD__BC4_MODE6 = 1 };

/* ------------------------------------------------------------ decoder */
static uint64_t rad__bc4_word(const uint8_t b[8])
{
    return (uint64_t)b[2] | (uint64_t)b[3] << 8 | (uint64_t)b[4] << 16 | (uint64_t)b[5] << 24 |
           (uint64_t)b[6] << 32 | (uint64_t)b[7] << 40;
}

uint64_t rad__bc4_palette35(const uint8_t block[8], uint16_t pal35[8])
{
    uint32_t r0 = block[0], r1 = block[1], i;
    pal35[0] = (uint16_t)(35u * r0);
    pal35[1] = (uint16_t)(35u * r1);
    if (r0 > r1) {
        for (i = 2; i < 8; ++i) pal35[i] = (uint16_t)(5u * ((8u - i) * r0 + (i - 1u) * r1));
    } else {
        for (i = 2; i < 6; ++i) pal35[i] = (uint16_t)(7u * ((6u - i) * r0 + (i - 1u) * r1));
        pal35[6] = 0;
        pal35[7] = (uint16_t)RAD__BC4_U35_MAX;
    }
    return rad__bc4_word(block);
}

uint64_t rad__bc4_palette(const uint8_t block[8], float pal[8])
{
    uint32_t r0 = block[0], r1 = block[1], i;
    pal[0] = (float)r0;
    pal[1] = (float)r1;
    if (r0 > r1) {
        for (i = 2; i < 8; ++i) pal[i] = (float)((8u - i) * r0 + (i - 1u) * r1) / 7.0f;
    } else {
        for (i = 2; i < 6; ++i) pal[i] = (float)((6u - i) * r0 + (i - 1u) * r1) / 5.0f;
        pal[6] = 0.0f;
        pal[7] = 255.0f;
    }
    return rad__bc4_word(block);
}

void rad__bc4_decode_block(const uint8_t block[8], float out[16])
{
    float pal[8];
    uint64_t w = rad__bc4_palette(block, pal);
    int t;
    for (t = 0; t < 16; ++t) out[t] = pal[(w >> (3 * t)) & 7u];
}

double rad__bc4_block_sse(const uint8_t block[8], const float v[16])
{
    float d[16];
    double se = 0.0;
    int t;
    rad__bc4_decode_block(block, d);
    for (t = 0; t < 16; ++t) se += ((double)d[t] - v[t]) * ((double)d[t] - v[t]);
    return se;
}

/* ------------------------------------------------------------ encoder */
typedef struct rad__bc4_in {
    int32_t x[16];   /* u35 */
    uint32_t zmask;  /* bit t: texel t is an exact zero */
    int32_t nz_min, nz_max; /* u35 range of the non-zero texels (valid when zmask != 0xFFFF) */
    int32_t mid_min, mid_max; /* the same without texels at 255 (6-level mode has 255 as is);
                                 mid_min > mid_max when there are none */
} rad__bc4_in;

typedef struct rad__bc4_cand {
    int64_t err;
    int mode, lo, hi;
} rad__bc4_cand;

static int32_t rad__bc4_u35(float v)
{
    double t;
    int32_t q;
    if (!(v > 0.0f)) return 0;
    if (v >= 255.0f) return RAD__BC4_U35_MAX;
    t = (double)v * 35.0; /* exact in double: the result does not depend on contraction */
    t += 0.5;
    q = (int32_t)t;
    return q < 1 ? 1 : q; /* non-zero stays non-zero */
}

static void rad__bc4_prepare(rad__bc4_in *in)
{
    int t;
    in->zmask = 0;
    in->nz_min = RAD__BC4_U35_MAX;
    in->nz_max = 0;
    in->mid_min = RAD__BC4_U35_MAX;
    in->mid_max = 0;
    for (t = 0; t < 16; ++t) {
        if (in->x[t] == 0) {
            in->zmask |= 1u << t;
            continue;
        }
        if (in->x[t] < in->nz_min) in->nz_min = in->x[t];
        if (in->x[t] > in->nz_max) in->nz_max = in->x[t];
        if (in->x[t] == RAD__BC4_U35_MAX) continue;
        if (in->x[t] < in->mid_min) in->mid_min = in->x[t];
        if (in->x[t] > in->mid_max) in->mid_max = in->x[t];
    }
}

/* Position k along the levels (0..K) of texel x, and its squared error; for mode 6 the extra
 * entries 0 and 255 (k = -1 and k = -2) win only when strictly closer. */
static int64_t rad__bc4_eval(const rad__bc4_in *in, int mode, int lo, int hi, int8_t *ks)
{
    int32_t base = 35 * lo, step, K;
    int64_t err = 0;
    int t;
    if (lo < 0 || hi > 255 || lo > hi) return RAD__BC4_INVALID;
    if (mode == RAD__BC4_MODE8) {
        if (hi == lo) return RAD__BC4_INVALID;
        if (in->zmask && lo != 0) return RAD__BC4_INVALID;
        step = 5 * (hi - lo);
        K = 7;
    } else {
        step = 7 * (hi - lo);
        K = 5;
    }
    for (t = 0; t < 16; ++t) {
        int32_t x = in->x[t], num, k, d;
        int64_t e;
        if (in->zmask >> t & 1u) {
            if (ks) ks[t] = mode == RAD__BC4_MODE8 ? 0 : -1; /* lo == 0 / index 6 */
            continue;
        }
        num = x - base;
        if (num <= 0 || step == 0) k = 0;
        else if (num >= K * step) k = K;
        else k = (2 * num + step) / (2 * step);
        d = x - (base + k * step);
        e = (int64_t)d * d;
        if (mode == RAD__BC4_MODE6) {
            int64_t e0 = (int64_t)x * x, e1 = (int64_t)(RAD__BC4_U35_MAX - x) * (RAD__BC4_U35_MAX - x);
            if (e0 < e && e0 <= e1) {
                e = e0;
                k = -1;
            } else if (e1 < e) {
                e = e1;
                k = -2;
            }
        }
        if (ks) ks[t] = (int8_t)k;
        err += e;
    }
    return err;
}

static void rad__bc4_try(const rad__bc4_in *in, int mode, int lo, int hi, rad__bc4_cand *best)
{
    int64_t e = rad__bc4_eval(in, mode, lo, hi, NULL);
    if (e < best->err) {
        best->err = e;
        best->mode = mode;
        best->lo = lo;
        best->hi = hi;
    }
}

static int64_t rad__bc4_floordiv(int64_t a, int64_t b)
{
    int64_t q;
    if (b < 0) {
        a = -a;
        b = -b;
    }
    q = a / b;
    if ((a % b) != 0 && a < 0) q--;
    return q;
}

static int rad__bc4_clamp255(int64_t v)
{
    return v < 0 ? 0 : v > 255 ? 255 : (int)v;
}

/* Least-squares endpoints for the indices of c, then the integer neighbours (+-radius around
 * the floor and ceiling), re-indexed; repeated while the error drops. */
static void rad__bc4_refine(const rad__bc4_in *in, rad__bc4_cand *c, int radius)
{
    int iter;
    for (iter = 0; iter < 8; ++iter) {
        int8_t ks[16];
        int64_t saa = 0, sab = 0, sbb = 0, sax = 0, sbx = 0, det, D;
        int t, lo_f, hi_f, a, b, fixed_lo;
        rad__bc4_cand start = *c;
        if (c->err == RAD__BC4_INVALID || c->err == 0) return;
        rad__bc4_eval(in, c->mode, c->lo, c->hi, ks);
        D = c->mode == RAD__BC4_MODE8 ? 7 : 5;
        for (t = 0; t < 16; ++t) {
            int64_t wa, wb, x = in->x[t];
            if ((in->zmask >> t & 1u) || ks[t] < 0) continue; /* fixed entries */
            wa = D - ks[t];
            wb = ks[t];
            saa += wa * wa;
            sab += wa * wb;
            sbb += wb * wb;
            sax += wa * x;
            sbx += wb * x;
        }
        /* Minimise sum (x/35 - (a lo + b hi)/D)^2: normal equations scaled by 35. */
        fixed_lo = c->mode == RAD__BC4_MODE8 && in->zmask != 0;
        if (fixed_lo) {
            if (sbb == 0) return;
            lo_f = 0;
            hi_f = rad__bc4_clamp255(rad__bc4_floordiv(D * sbx, 35 * sbb));
        } else {
            det = saa * sbb - sab * sab;
            if (det == 0) return;
            lo_f = rad__bc4_clamp255(rad__bc4_floordiv(D * (sbb * sax - sab * sbx), 35 * det));
            hi_f = rad__bc4_clamp255(rad__bc4_floordiv(D * (saa * sbx - sab * sax), 35 * det));
        }
        for (a = fixed_lo ? 0 : lo_f - radius; a <= (fixed_lo ? 0 : lo_f + 1 + radius); ++a)
            for (b = hi_f - radius; b <= hi_f + 1 + radius; ++b) rad__bc4_try(in, c->mode, a, b, c);
        if (c->err >= start.err) return; /* no strict improvement: c is still start */
    }
}

/* Final indices for the candidate's endpoints under the spec palette (first nearest entry;
 * zeros forced to an exactly-zero entry). */
static int64_t rad__bc4_emit(const rad__bc4_in *in, int r0, int r1, int force_zero, uint8_t out[8])
{
    uint16_t pal[8];
    uint64_t w = 0;
    int64_t err = 0;
    int t, i;
    out[0] = (uint8_t)r0;
    out[1] = (uint8_t)r1;
    memset(out + 2, 0, 6);
    rad__bc4_palette35(out, pal);
    for (t = 0; t < 16; ++t) {
        int best = -1;
        int64_t be = RAD__BC4_INVALID;
        for (i = 0; i < 8; ++i) {
            int64_t d = (int64_t)in->x[t] - pal[i], e = d * d;
            if (force_zero && (in->zmask >> t & 1u) && pal[i] != 0) continue;
            if (e < be) {
                be = e;
                best = i;
            }
        }
        if (best < 0) return RAD__BC4_INVALID;
        w |= (uint64_t)best << (3 * t);
        err += be;
    }
    for (i = 0; i < 6; ++i) out[2 + i] = (uint8_t)(w >> (8 * i));
    return err;
}

static void rad__bc4_baseline_ends(const rad__bc4_in *in, int *r0, int *r1)
{
    int32_t mn = RAD__BC4_U35_MAX, mx = 0;
    int t;
    for (t = 0; t < 16; ++t) {
        if (in->x[t] < mn) mn = in->x[t];
        if (in->x[t] > mx) mx = in->x[t];
    }
    *r0 = (mx + 17) / 35; /* nearest 8-bit level of the u35 value */
    *r1 = (mn + 17) / 35;
}

static void rad__bc4_encode_in(const rad__bc4_in *in, int level, uint8_t out[8])
{
    rad__bc4_cand best, m8, m6;
    int lo0, hi0, lo6, hi6, r0, r1, a, b;
    if (in->zmask == 0xFFFFu) {
        memset(out, 0, 8);
        return;
    }
    best.err = RAD__BC4_INVALID;
    best.mode = RAD__BC4_MODE6;
    best.lo = best.hi = 0;
    /* The baseline's endpoints (as a candidate that keeps zeros exact). */
    rad__bc4_baseline_ends(in, &r0, &r1);
    if (r0 > r1) rad__bc4_try(in, RAD__BC4_MODE8, r1, r0, &best);
    else rad__bc4_try(in, RAD__BC4_MODE6, r0, r0, &best);
    lo0 = in->nz_min / 35;
    hi0 = (in->nz_max + 34) / 35;
    /* 6-level ranges leave out texels at 255 (index 7 holds them exactly) */
    if (in->mid_min <= in->mid_max) {
        lo6 = in->mid_min / 35;
        hi6 = (in->mid_max + 34) / 35;
    } else {
        lo6 = hi6 = 0;
    }
    /* Level 0: range fits, then least squares. */
    m8 = best;
    m8.err = RAD__BC4_INVALID;
    m6 = m8;
    if (in->zmask) {
        /* zeros: index 6, or an endpoint 0 (which also puts the lowest level at 0) */
        rad__bc4_try(in, RAD__BC4_MODE8, 0, hi0 > 0 ? hi0 : 1, &m8);
        rad__bc4_try(in, RAD__BC4_MODE6, 0, hi6, &m6);
    } else {
        rad__bc4_try(in, RAD__BC4_MODE8, lo0, hi0 > lo0 ? hi0 : lo0 + 1, &m8);
    }
    rad__bc4_try(in, RAD__BC4_MODE6, lo0, hi0, &m6);
    rad__bc4_try(in, RAD__BC4_MODE6, lo6, hi6, &m6);
    rad__bc4_refine(in, &m8, 0);
    rad__bc4_refine(in, &m6, 0);
    if (m8.err < best.err) best = m8;
    if (m6.err < best.err) best = m6;
    if (level >= 1) {
        /* Neighbourhoods of the range ends, both modes. */
        for (a = lo0 - 2; a <= lo0 + 6; ++a)
            for (b = hi0 - 6; b <= hi0 + 2; ++b)
                if (!in->zmask) rad__bc4_try(in, RAD__BC4_MODE8, a, b, &m8);
        for (a = lo6 - 2; a <= lo6 + 6; ++a)
            for (b = hi6 - 6; b <= hi6 + 2; ++b) rad__bc4_try(in, RAD__BC4_MODE6, a, b, &m6);
        if (in->zmask) {
            for (b = hi0 - 8; b <= hi0 + 2; ++b) rad__bc4_try(in, RAD__BC4_MODE8, 0, b, &m8);
            for (b = hi6 - 8; b <= hi6 + 2; ++b) rad__bc4_try(in, RAD__BC4_MODE6, 0, b, &m6);
        }
        rad__bc4_refine(in, &m8, 2);
        rad__bc4_refine(in, &m6, 2);
        if (m8.err < best.err) best = m8;
        if (m6.err < best.err) best = m6;
    }
    if (level >= 2 && best.err > 0) {
        int d = (hi0 - lo0) / 5 + 2, amin = lo0 - d < 0 ? 0 : lo0 - d, bmax = hi0 + d > 255 ? 255 : hi0 + d;
        for (a = amin; a <= hi0; ++a)
            for (b = a; b <= bmax; ++b) {
                if (!in->zmask || a == 0) rad__bc4_try(in, RAD__BC4_MODE8, a, b, &best);
                rad__bc4_try(in, RAD__BC4_MODE6, a, b, &best);
            }
    }
    if (best.mode == RAD__BC4_MODE8) rad__bc4_emit(in, best.hi, best.lo, 1, out);
    else rad__bc4_emit(in, best.lo, best.hi, 1, out);
}

void rad__bc4_encode_block(const float v[16], int level, uint8_t block[8])
{
    rad__bc4_in in;
    int t;
    for (t = 0; t < 16; ++t) in.x[t] = rad__bc4_u35(v[t]);
    rad__bc4_prepare(&in);
    rad__bc4_encode_in(&in, level < 0 ? 0 : level > RAD_BC4_LEVEL_MAX ? RAD_BC4_LEVEL_MAX : level, block);
}

void rad__bc4_encode_block_u8(const uint8_t v[16], int level, uint8_t block[8])
{
    rad__bc4_in in;
    int t;
    for (t = 0; t < 16; ++t) in.x[t] = 35 * (int32_t)v[t];
    rad__bc4_prepare(&in);
    rad__bc4_encode_in(&in, level < 0 ? 0 : level > RAD_BC4_LEVEL_MAX ? RAD_BC4_LEVEL_MAX : level, block);
}

void rad__bc4_encode_block_baseline(const float v[16], uint8_t block[8])
{
    rad__bc4_in in;
    int t, r0, r1;
    for (t = 0; t < 16; ++t) in.x[t] = rad__bc4_u35(v[t]);
    rad__bc4_prepare(&in);
    rad__bc4_baseline_ends(&in, &r0, &r1);
    rad__bc4_emit(&in, r0, r0 > r1 ? r1 : r0, 0, block);
}

typedef struct rad__bc4_job {
    const float *values;
    uint32_t width;
    int level;
    uint8_t *blocks;
} rad__bc4_job;

static void rad__bc4_rows(void *vjob, size_t begin, size_t end)
{
    const rad__bc4_job *job = (const rad__bc4_job *)vjob;
    size_t nbx = job->width / 4, by, bx;
    for (by = begin; by < end; ++by)
        for (bx = 0; bx < nbx; ++bx) {
            float v[16];
            int t;
            for (t = 0; t < 16; ++t)
                v[t] = job->values[(4 * by + (size_t)(t / 4)) * job->width + 4 * bx + (size_t)(t % 4)];
            rad__bc4_encode_block(v, job->level, job->blocks + 8 * (by * nbx + bx));
        }
}

rad_result rad__bc4_encode_image(const rad_hooks *hooks, const float *values, uint32_t width,
                                 uint32_t height, int level, uint8_t *blocks)
{
    rad__bc4_job job;
    size_t texels;
    if ((width & 3u) || (height & 3u)) return RAD_ERROR_INVALID_ARGUMENT;
    if (level < 0 || level > RAD_BC4_LEVEL_MAX) return RAD_ERROR_INVALID_ARGUMENT;
    if (width == 0 || height == 0) return RAD_OK;
    if (!values || !blocks) return RAD_ERROR_INVALID_ARGUMENT;
    if (!rad__mul_size(width, height, &texels)) return RAD_ERROR_LIMIT;
    job.values = values;
    job.width = width;
    job.level = level;
    job.blocks = blocks;
    rad__parallel_for(hooks, rad__bc4_rows, &job, height / 4);
    return RAD_OK;
}
