/* cpu_avx2.c - the BC1 block-row kernels with AVX2 + FMA (and AVX-512 where the processor has
 * it). The file needs no compiler flags: with gcc and clang each kernel is built for its
 * instruction set by a function target attribute, with MSVC (x64) the intrinsics need nothing;
 * the processor's support is checked at run time (rad__cpu_simd), so one binary runs anywhere.
 * Other compilers and processors build no kernels here (rad__cpu_simd() is NULL there), and
 * cpu.c runs its portable loop.
 *
 * What costs time is the palette, not the multiply-adds: 12 table look-ups per block (4 entries
 * x 3 channels) against 48 multiply-adds that take 6 FMAs. The old kernel built each palette
 * with scalar integer code and 12 scalar inserts (1.0 Gtexel/s per core on the dev machine);
 * these kernels compute the palette LEVELS of several blocks at once in vector registers:
 *  - the colour word c0 | c1 << 16 holds both endpoints of a channel in its two 16-bit halves,
 *    so one 16-bit shift/mask extracts e0 and e1 together;
 *  - every palette level is (w0 e0 + w1 e1 + 128) >> 8 with integer weights per entry and mode
 *    (4-colour: 256/0, 0/256, 171/85, 85/171; 3-colour: 256/0, 0/256, 128/128, 0/0), which is
 *    exactly the nearest-rounded decode of rad__cpu_bc1_palette: one vpmaddwd gives them all.
 * The levels become floats by a gather from the 256-entry table (bit-identical to the portable
 * path), or on AVX-512, when the table is exponential above level 16 (the log scaling always
 * is), by two 16-entry register look-ups and a multiply (within 3e-7 of the table, checked per
 * call; see rad__cpu_bc1_factor). Texels index the palette register with vpermps (gather-free
 * selector expansion: the selector word shifted per lane; vpermps ignores the higher bits).
 *  AVX2: pairs of blocks; the pair's palettes sit in the two 128-bit halves of one register and
 *        are duplicated per block, then lanes = 2 texel rows x 4 columns of one block (2.6
 *        Gtexel/s per core on the dev machine).
 *  AVX-512: quads of blocks; lanes = 4 blocks x 4 columns of one texel row, so the inputs of
 *        the 4 blocks are one contiguous load and each row/channel is 1 vpermps + 1 FMA (6.5
 *        Gtexel/s per core with the factored look-up, 3.2 with gathers).
 * Rows are summed in float over runs of RAD__BC1_RUN blocks, the runs in double, as in cpu.c;
 * the results match the portable loop to ~1e-7 relative (tests/test_compress.c: < 1e-6).
 * Block-sparse matrices: a block row walks only the stored tiles of its tile row (cpu_kernels.h),
 * tile_size/4 consecutive blocks each; the float accumulators carry over from one tile to the
 * next, so the flushes stay one per RAD__BC1_RUN blocks (tests/test_sparse.c: = dense to 1e-6). */
#include "cpu_kernels.h" /* also which compilers get the kernels (RAD__CPU_AVX2, RAD__CPU_AVX512) */

#ifdef RAD__CPU_AVX2
#include <immintrin.h>
#include <math.h>
#include <string.h>

#define RAD__BC1_RUN 64 /* blocks per float partial sum (a multiple of 4) */

/* AVX2 + FMA, and the operating system saves the YMM registers. */
static int rad__cpu_has_avx2(void)
{
#ifdef _MSC_VER
    int r[4], need = (1 << 12) | (1 << 27) | (1 << 28); /* FMA, OSXSAVE, AVX in cpuid(1).ecx */
    __cpuid(r, 0);
    if (r[0] < 7) return 0;
    __cpuid(r, 1);
    if ((r[2] & need) != need || (_xgetbv(0) & 6) != 6) return 0;
    __cpuidex(r, 7, 0);
    return (r[1] >> 5) & 1; /* AVX2 in cpuid(7).ebx */
#else
    __builtin_cpu_init(); /* its checks include the OS's XSAVE support */
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
}

/* One block the scalar way (row tails that do not fill a pair or quad). */
RAD__AVX2_TARGET static void rad__cpu_bc1_block_scalar(const rad__cpu_bc1_view *v, const uint8_t *blk, size_t bx, double acc[4][3])
{
    uint8_t pal[4][3];
    uint32_t sel = rad__cpu_bc1_palette(blk, pal);
    int r, k, c;
    for (r = 0; r < 4; ++r, sel >>= 8) {
        float s[3] = {0, 0, 0};
        for (k = 0; k < 4; ++k) {
            uint32_t q = (sel >> (2 * k)) & 3u;
            for (c = 0; c < 3; ++c) s[c] += v->table[c][pal[q][c]] * v->xp[c][4 * bx + (size_t)k];
        }
        for (c = 0; c < 3; ++c) acc[r][c] += (double)s[c];
    }
}

RAD__AVX2_TARGET static void rad__cpu_bc1_store(const rad__cpu_bc1_view *v, size_t by, double acc[4][3])
{
    int r, k;
    for (r = 0; r < 4; ++r)
        for (k = 0; k < 3; ++k) v->yp[3 * (4 * by + (size_t)r) + (size_t)k] = (float)acc[r][k];
}

/* Palette levels of 2 blocks (lanes 4j + entry) for one channel: e holds (e0, e1) per lane in
 * 16-bit halves, w the per-entry weights of the block's mode. */
#define RAD__LEVELS256(e, w) _mm256_srli_epi32(_mm256_add_epi32(_mm256_madd_epi16((e), (w)), _mm256_set1_epi32(128)), 8)

/* Row sums of one channel: lanes 0-3 / 4-7 of a01 are rows 0 / 1, of a23 rows 2 / 3. */
RAD__AVX2_TARGET static void rad__cpu_bc1_reduce256(__m256 a01, __m256 a23, double acc[4][3], int c)
{
    float l[8], h[8];
    _mm256_storeu_ps(l, a01);
    _mm256_storeu_ps(h, a23);
    acc[0][c] += (double)((l[0] + l[1]) + (l[2] + l[3]));
    acc[1][c] += (double)((l[4] + l[5]) + (l[6] + l[7]));
    acc[2][c] += (double)((h[0] + h[1]) + (h[2] + h[3]));
    acc[3][c] += (double)((h[4] + h[5]) + (h[6] + h[7]));
}

RAD__AVX2_TARGET static void rad__cpu_bc1_rows_256(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
    const __m256i shlo = _mm256_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14);
    const __m256i shhi = _mm256_setr_epi32(16, 18, 20, 22, 24, 26, 28, 30);
    const __m256i pcol = _mm256_setr_epi32(0, 0, 0, 0, 2, 2, 2, 2);
    const __m256i w4 = _mm256_setr_epi32(256, 256 << 16, 171 | (85 << 16), 85 | (171 << 16),
                                         256, 256 << 16, 171 | (85 << 16), 85 | (171 << 16));
    const __m256i w3 = _mm256_setr_epi32(256, 256 << 16, 128 | (128 << 16), 0, 256, 256 << 16, 128 | (128 << 16), 0);
    const __m256i lo16 = _mm256_set1_epi32(0xFFFF), m6 = _mm256_set1_epi32(0x003F003F), m5 = _mm256_set1_epi32(0x001F001F);
    size_t by, bx;
    for (by = begin; by < end; ++by) {
        double acc[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        /* accumulators per (row pair, channel), named so that they stay in registers; they run
         * across the runs of a block-sparse row and are flushed every RAD__BC1_RUN blocks */
        __m256 a01r = _mm256_setzero_ps(), a01g = a01r, a01b = a01r, a23r = a01r, a23g = a01r, a23b = a01r;
        size_t run = 0, s, runs = rad__cpu_bc1_runs(v, by);
        for (s = 0; s < runs; ++s) {
            size_t bx0, len, npair;
            const uint8_t *row = rad__cpu_bc1_run(v, by, s, &bx0, &len);
            const float *xr = v->xp[0] + 4 * bx0, *xg = v->xp[1] + 4 * bx0, *xb = v->xp[2] + 4 * bx0;
            npair = len & ~(size_t)1;
            for (bx = 0; bx < npair; bx += 2) {
                const uint8_t *blk = row + 8 * bx;
                __m256i raw = _mm256_castsi128_si256(_mm_loadu_si128((const __m128i *)(const void *)blk));
                __m256i col = _mm256_permutevar8x32_epi32(raw, pcol);
                __m256i mode = _mm256_cmpgt_epi32(_mm256_and_si256(col, lo16), _mm256_srli_epi32(col, 16));
                __m256i w = _mm256_blendv_epi8(w3, w4, mode), q, e, bs, i01, i23;
                __m256 pr, pg, pb, p, xv;
                int32_t sw;
                q = _mm256_srli_epi16(col, 11);
                e = _mm256_or_si256(_mm256_slli_epi16(q, 3), _mm256_srli_epi16(q, 2));
                pr = _mm256_i32gather_ps(v->table[0], RAD__LEVELS256(e, w), 4);
                q = _mm256_and_si256(_mm256_srli_epi16(col, 5), m6);
                e = _mm256_or_si256(_mm256_slli_epi16(q, 2), _mm256_srli_epi16(q, 4));
                pg = _mm256_i32gather_ps(v->table[1], RAD__LEVELS256(e, w), 4);
                q = _mm256_and_si256(col, m5);
                e = _mm256_or_si256(_mm256_slli_epi16(q, 3), _mm256_srli_epi16(q, 2));
                pb = _mm256_i32gather_ps(v->table[2], RAD__LEVELS256(e, w), 4);
                /* block j of the pair: its palette in both halves (bit 2 of the index is then
                 * don't-care), its 4 inputs in both halves, rows 0-1 and 2-3 of its selectors */
#define RAD__BLOCK256(j, half)                                                                    \
    memcpy(&sw, blk + 8 * (j) + 4, 4);                                                            \
    bs = _mm256_set1_epi32(sw);                                                                   \
    i01 = _mm256_srlv_epi32(bs, shlo);                                                            \
    i23 = _mm256_srlv_epi32(bs, shhi);                                                            \
    p = _mm256_permute2f128_ps(pr, pr, half);                                                     \
    xv = _mm256_broadcast_ps((const __m128 *)(const void *)(xr + 4 * (bx + (j))));                 \
    a01r = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(p, i01), xv, a01r);                           \
    a23r = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(p, i23), xv, a23r);                           \
    p = _mm256_permute2f128_ps(pg, pg, half);                                                     \
    xv = _mm256_broadcast_ps((const __m128 *)(const void *)(xg + 4 * (bx + (j))));                 \
    a01g = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(p, i01), xv, a01g);                           \
    a23g = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(p, i23), xv, a23g);                           \
    p = _mm256_permute2f128_ps(pb, pb, half);                                                     \
    xv = _mm256_broadcast_ps((const __m128 *)(const void *)(xb + 4 * (bx + (j))));                 \
    a01b = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(p, i01), xv, a01b);                           \
    a23b = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(p, i23), xv, a23b)
                RAD__BLOCK256(0, 0x00);
                RAD__BLOCK256(1, 0x11);
#undef RAD__BLOCK256
                run += 2;
                if (run == RAD__BC1_RUN) {
                    rad__cpu_bc1_reduce256(a01r, a23r, acc, 0);
                    rad__cpu_bc1_reduce256(a01g, a23g, acc, 1);
                    rad__cpu_bc1_reduce256(a01b, a23b, acc, 2);
                    a01r = a01g = a01b = a23r = a23g = a23b = _mm256_setzero_ps();
                    run = 0;
                }
            }
            for (; bx < len; ++bx) rad__cpu_bc1_block_scalar(v, row + 8 * bx, bx0 + bx, acc);
        }
        if (run) {
            rad__cpu_bc1_reduce256(a01r, a23r, acc, 0);
            rad__cpu_bc1_reduce256(a01g, a23g, acc, 1);
            rad__cpu_bc1_reduce256(a01b, a23b, acc, 2);
        }
        rad__cpu_bc1_store(v, by, acc);
    }
}

#ifdef RAD__CPU_AVX512
#define RAD__LEVELS512(e, w) _mm512_srli_epi32(_mm512_add_epi32(_mm512_madd_epi16((e), (w)), _mm512_set1_epi32(128)), 8)

/* Table look-up without gathers: for levels >= 16 the decode table is exponential,
 * table[l] = K E^l (rad_log_decode above the zero level), so table[l] = A[l >> 4] * B[l & 15] with
 * two 16-entry tables that each fit one register (one vpermps each); levels 0..15 (exact zero,
 * the ramp below the zero level, the first exponential levels) come from the table itself.
 * The factors are fitted per call from the caller's table and every one of the 240 products is
 * checked against it: within RAD__FACTOR_TOL relative (1-2 float roundings; the relit result
 * moves by about 1e-7), otherwise the gather kernel runs. */
#define RAD__FACTOR_TOL 3e-7

typedef struct rad__cpu_factors {
    float a[3][16], b[3][16], low[3][16];
} rad__cpu_factors;

static int rad__cpu_bc1_factor(const float *t, float a[16], float b[16], float low[16])
{
    double e, k;
    int l, h;
    if (!(t[16] > 0.0f) || !(t[255] > t[16])) return 0;
    /* two pow() per channel and products in double: cheap enough to redo on every call */
    e = pow((double)t[255] / (double)t[16], 1.0 / 239.0);
    k = (double)t[255] / pow(e, 255.0);
    {
        double e16 = 1.0, eh = 1.0, ak = k;
        for (h = 0; h < 16; ++h) e16 *= e;
        for (h = 0; h < 16; ++h) {
            a[h] = (float)ak;
            b[h] = (float)eh;
            low[h] = t[h];
            ak *= e16;
            eh *= e;
        }
    }
    for (l = 16; l < 256; ++l) {
        float p = a[l >> 4] * b[l & 15];
        if (!(fabs((double)p - (double)t[l]) <= RAD__FACTOR_TOL * (double)t[l])) return 0;
    }
    return 1;
}

/* The kernel body for both look-ups: factored is a compile-time constant in each caller. */
RAD__AVX512_TARGET static inline __attribute__((always_inline)) void
rad__cpu_bc1_rows_512_impl(const rad__cpu_bc1_view *v, size_t begin, size_t end, const rad__cpu_factors *fac,
                           int factored)
{
    const __m512i pcol = _mm512_setr_epi32(0, 0, 0, 0, 2, 2, 2, 2, 4, 4, 4, 4, 6, 6, 6, 6);
    const __m512i psel = _mm512_setr_epi32(1, 1, 1, 1, 3, 3, 3, 3, 5, 5, 5, 5, 7, 7, 7, 7);
    const __m512i w4 = _mm512_setr_epi32(256, 256 << 16, 171 | (85 << 16), 85 | (171 << 16),
                                         256, 256 << 16, 171 | (85 << 16), 85 | (171 << 16),
                                         256, 256 << 16, 171 | (85 << 16), 85 | (171 << 16),
                                         256, 256 << 16, 171 | (85 << 16), 85 | (171 << 16));
    const __m512i w3 = _mm512_setr_epi32(256, 256 << 16, 128 | (128 << 16), 0, 256, 256 << 16, 128 | (128 << 16), 0,
                                         256, 256 << 16, 128 | (128 << 16), 0, 256, 256 << 16, 128 | (128 << 16), 0);
    /* lane 4j + k reads entry (selector & 3) of block j's palette, which sits at 4j.. */
    const __m512i offs = _mm512_setr_epi32(0, 0, 0, 0, 4, 4, 4, 4, 8, 8, 8, 8, 12, 12, 12, 12);
    const __m512i sh0 = _mm512_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6, 0, 2, 4, 6, 0, 2, 4, 6);
    const __m512i three = _mm512_set1_epi32(3), sixteen = _mm512_set1_epi32(16);
    const __m512i lo16 = _mm512_set1_epi32(0xFFFF), m6 = _mm512_set1_epi32(0x003F003F), m5 = _mm512_set1_epi32(0x001F001F);
    __m512 far = _mm512_setzero_ps(), fag = far, fab = far, fbr = far, fbg = far, fbb = far, flr = far, flg = far, flb = far;
    size_t by, bx;
    if (factored) {
        far = _mm512_loadu_ps(fac->a[0]);
        fag = _mm512_loadu_ps(fac->a[1]);
        fab = _mm512_loadu_ps(fac->a[2]);
        fbr = _mm512_loadu_ps(fac->b[0]);
        fbg = _mm512_loadu_ps(fac->b[1]);
        fbb = _mm512_loadu_ps(fac->b[2]);
        flr = _mm512_loadu_ps(fac->low[0]);
        flg = _mm512_loadu_ps(fac->low[1]);
        flb = _mm512_loadu_ps(fac->low[2]);
    }
#define RAD__LOOKUP512(lev, c, fa, fb, fl)                                                              \
    (factored ? _mm512_mask_blend_ps(_mm512_cmplt_epu32_mask((lev), sixteen),                           \
                                     _mm512_mul_ps(_mm512_permutexvar_ps(_mm512_srli_epi32((lev), 4), fa), \
                                                   _mm512_permutexvar_ps((lev), fb)),                  \
                                     _mm512_permutexvar_ps((lev), fl))                                  \
              : _mm512_i32gather_ps((lev), v->table[c], 4))
#define RAD__FLUSH512()                                                                                  \
    do {                                                                                                \
        acc[0][0] += (double)_mm512_reduce_add_ps(a0r);                                                 \
        acc[0][1] += (double)_mm512_reduce_add_ps(a0g);                                                 \
        acc[0][2] += (double)_mm512_reduce_add_ps(a0b);                                                 \
        acc[1][0] += (double)_mm512_reduce_add_ps(a1r);                                                 \
        acc[1][1] += (double)_mm512_reduce_add_ps(a1g);                                                 \
        acc[1][2] += (double)_mm512_reduce_add_ps(a1b);                                                 \
        acc[2][0] += (double)_mm512_reduce_add_ps(a2r);                                                 \
        acc[2][1] += (double)_mm512_reduce_add_ps(a2g);                                                 \
        acc[2][2] += (double)_mm512_reduce_add_ps(a2b);                                                 \
        acc[3][0] += (double)_mm512_reduce_add_ps(a3r);                                                 \
        acc[3][1] += (double)_mm512_reduce_add_ps(a3g);                                                 \
        acc[3][2] += (double)_mm512_reduce_add_ps(a3b);                                                 \
    } while (0)
    for (by = begin; by < end; ++by) {
        double acc[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        /* 12 named accumulators (row r, channel c) so that they stay in registers; they run across
         * the runs of a block-sparse row and are flushed every RAD__BC1_RUN blocks */
        __m512 a0r = _mm512_setzero_ps(), a0g = a0r, a0b = a0r, a1r = a0r, a1g = a0r, a1b = a0r;
        __m512 a2r = a0r, a2g = a0r, a2b = a0r, a3r = a0r, a3g = a0r, a3b = a0r;
        size_t run = 0, s, runs = rad__cpu_bc1_runs(v, by);
        for (s = 0; s < runs; ++s) {
            size_t bx0, len, nquad;
            const uint8_t *row = rad__cpu_bc1_run(v, by, s, &bx0, &len);
            const float *xr0 = v->xp[0] + 4 * bx0, *xg0 = v->xp[1] + 4 * bx0, *xb0 = v->xp[2] + 4 * bx0;
            nquad = len & ~(size_t)3;
            for (bx = 0; bx < nquad; bx += 4) {
                const uint8_t *blk = row + 8 * bx;
                __m512i raw = _mm512_castsi256_si512(_mm256_loadu_si256((const __m256i *)(const void *)blk));
                __m512i col = _mm512_permutexvar_epi32(pcol, raw), sel = _mm512_permutexvar_epi32(psel, raw);
                __mmask16 mode = _mm512_cmpgt_epu32_mask(_mm512_and_si512(col, lo16), _mm512_srli_epi32(col, 16));
                __m512i w = _mm512_mask_blend_epi32(mode, w3, w4), q, e, lev, idx;
                __m512 pr, pg, pb, xr, xg, xb;
                q = _mm512_srli_epi16(col, 11);
                e = _mm512_or_si512(_mm512_slli_epi16(q, 3), _mm512_srli_epi16(q, 2));
                lev = RAD__LEVELS512(e, w);
                pr = RAD__LOOKUP512(lev, 0, far, fbr, flr);
                q = _mm512_and_si512(_mm512_srli_epi16(col, 5), m6);
                e = _mm512_or_si512(_mm512_slli_epi16(q, 2), _mm512_srli_epi16(q, 4));
                lev = RAD__LEVELS512(e, w);
                pg = RAD__LOOKUP512(lev, 1, fag, fbg, flg);
                q = _mm512_and_si512(col, m5);
                e = _mm512_or_si512(_mm512_slli_epi16(q, 3), _mm512_srli_epi16(q, 2));
                lev = RAD__LEVELS512(e, w);
                pb = RAD__LOOKUP512(lev, 2, fab, fbb, flb);
                xr = _mm512_loadu_ps(xr0 + 4 * bx);
                xg = _mm512_loadu_ps(xg0 + 4 * bx);
                xb = _mm512_loadu_ps(xb0 + 4 * bx);
                /* (selector & 3) | 4j in one ternary-logic op, per texel row */
#define RAD__ROW512(ar, ag, ab)                                                                      \
    idx = _mm512_ternarylogic_epi32(_mm512_srlv_epi32(sel, sh0), three, offs, 0xEA);                 \
    ar = _mm512_fmadd_ps(_mm512_permutexvar_ps(idx, pr), xr, ar);                                    \
    ag = _mm512_fmadd_ps(_mm512_permutexvar_ps(idx, pg), xg, ag);                                    \
    ab = _mm512_fmadd_ps(_mm512_permutexvar_ps(idx, pb), xb, ab);                                    \
    sel = _mm512_srli_epi32(sel, 8)
                RAD__ROW512(a0r, a0g, a0b);
                RAD__ROW512(a1r, a1g, a1b);
                RAD__ROW512(a2r, a2g, a2b);
                RAD__ROW512(a3r, a3g, a3b);
#undef RAD__ROW512
                run += 4;
                if (run == RAD__BC1_RUN) {
                    RAD__FLUSH512();
                    a0r = a0g = a0b = a1r = a1g = a1b = a2r = a2g = a2b = a3r = a3g = a3b = _mm512_setzero_ps();
                    run = 0;
                }
            }
            for (; bx < len; ++bx) rad__cpu_bc1_block_scalar(v, row + 8 * bx, bx0 + bx, acc);
        }
        if (run) RAD__FLUSH512();
        rad__cpu_bc1_store(v, by, acc);
    }
#undef RAD__FLUSH512
#undef RAD__LOOKUP512
}

RAD__AVX512_TARGET static void rad__cpu_bc1_rows_512_gather(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
    rad__cpu_bc1_rows_512_impl(v, begin, end, NULL, 0);
}

RAD__AVX512_TARGET static void rad__cpu_bc1_rows_512_factored(const rad__cpu_bc1_view *v, size_t begin, size_t end,
                                                              const rad__cpu_factors *fac)
{
    rad__cpu_bc1_rows_512_impl(v, begin, end, fac, 1);
}

static void rad__cpu_bc1_rows_512(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
    rad__cpu_factors fac;
    if (rad__cpu_bc1_factor(v->table[0], fac.a[0], fac.b[0], fac.low[0]) &&
        rad__cpu_bc1_factor(v->table[1], fac.a[1], fac.b[1], fac.low[1]) &&
        rad__cpu_bc1_factor(v->table[2], fac.a[2], fac.b[2], fac.low[2]))
        rad__cpu_bc1_rows_512_factored(v, begin, end, &fac);
    else
        rad__cpu_bc1_rows_512_gather(v, begin, end);
}

static int rad__cpu_has_avx512(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vl");
}
#endif

int rad__cpu_simd_level(void)
{
    if (!rad__cpu_has_avx2()) return 0;
#ifdef RAD__CPU_AVX512
    if (rad__cpu_has_avx512()) return 2;
#endif
    return 1;
}

const char *rad__cpu_simd(void)
{
    static const char *const names[3] = {NULL, "AVX2+FMA", "AVX-512"};
    return names[rad__cpu_simd_level()];
}

void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
#ifdef RAD__CPU_AVX512
    if (rad__cpu_has_avx512()) {
        rad__cpu_bc1_rows_512(v, begin, end);
        return;
    }
#endif
    rad__cpu_bc1_rows_256(v, begin, end);
}
#else
int rad__cpu_simd_level(void)
{
    return 0;
}

const char *rad__cpu_simd(void)
{
    return NULL;
}

void rad__cpu_bc1_rows_avx2(const rad__cpu_bc1_view *v, size_t begin, size_t end)
{
    (void)v;
    (void)begin;
    (void)end;
}
#endif
