/* kernels.cl - OpenCL C kernels of the rad OpenCL backend (embedded into the binary at build
 * time by backends/cl/backend.mk). OpenCL C 1.1 compatible, float only.
 *
 * Build options from the host: -D RAD_WG=<work-group size of the row kernels, a power of two>
 * and -D RAD_WE=<work-group size of the element-wise kernels>.
 *
 * Layouts: vectors the host writes and reads are 3n floats, RGB interleaved, original patch
 * order. Device-side working vectors are planar: channel c at [c * stride + i].
 *
 * Row kernels: one work group per matrix row (float) or block row (BC1); its work items stride
 * over the columns so neighbouring items read neighbouring elements/blocks (coalesced), keep a
 * few float partial sums each, and a local-memory tree adds the partial sums. A row's float
 * rounding is then bounded by (columns / RAD_WG + log2 RAD_WG) eps, not columns * eps. */

#ifndef RAD_WG
#define RAD_WG 64
#endif
#ifndef RAD_WE
#define RAD_WE 64
#endif

/* Tree reduction of E values per work item held in red[e * RAD_WG + lid]; on return item 0's
 * slots hold the sums. Every item of the group must call it. */
#define RAD_REDUCE(red, E, lid)                                                    \
    do {                                                                           \
        uint s_, e_;                                                               \
        for (s_ = RAD_WG / 2; s_ > 0; s_ >>= 1) {                                  \
            barrier(CLK_LOCAL_MEM_FENCE);                                          \
            if ((lid) < s_)                                                        \
                for (e_ = 0; e_ < (E); ++e_)                                       \
                    (red)[e_ * RAD_WG + (lid)] += (red)[e_ * RAD_WG + (lid) + s_]; \
        }                                                                          \
        barrier(CLK_LOCAL_MEM_FENCE);                                              \
    } while (0)

/* ------------------------------------------------------------------ BC1 */

/* xp[c * n4 + a] = x[3 perm[a] + c] for a < n, 0 in the padding (padded columns add 0); n4 here is
 * the width the host gives: n rounded up to 4, or T tile_size for a block-sparse matrix. */
__kernel __attribute__((reqd_work_group_size(RAD_WE, 1, 1)))
void rad_bc1_permute(__global const float *x, __global const uint *perm, __global float *xp,
                     uint n, uint n4)
{
    uint a = (uint)get_global_id(0);
    if (a >= n4) return;
    if (a < n) {
        size_t src = 3 * (size_t)perm[a];
        xp[a] = x[src];
        xp[n4 + a] = x[src + 1];
        xp[2 * (size_t)n4 + a] = x[src + 2];
    } else {
        xp[a] = 0.0f;
        xp[n4 + a] = 0.0f;
        xp[2 * (size_t)n4 + a] = 0.0f;
    }
}

/* The 2-bit selector q picks one of four palette values (selects, no private-array indexing). */
#define RAD_PICK(q, p0, p1, p2, p3) (((q) & 2u) ? (((q) & 1u) ? (p3) : (p2)) : (((q) & 1u) ? (p1) : (p0)))

/* One BC1 block times its 4 inputs per channel, added to the rows' partial sums a* (rows 0..3 in
 * x..w). The palette is decoded once in integers exactly as the CPU reference
 * (rad__cpu_bc1_palette: bit-replicated endpoints, (171c0 + 85c1 + 128) >> 8 in 4-colour mode,
 * (c0 + c1 + 1) >> 1 and black in 3-colour mode) and mapped through the 256-entry log table. */
void rad_bc1_block(uint2 b, float4 x4r, float4 x4g, float4 x4b, __local const float *tab, float4 *ar,
                   float4 *ag, float4 *ab)
{
    uint c0 = b.x & 0xFFFFu, c1 = b.x >> 16, sel = b.y;
    uint r0 = (c0 >> 11) & 31u, g0 = (c0 >> 5) & 63u, b0 = c0 & 31u;
    uint r1 = (c1 >> 11) & 31u, g1 = (c1 >> 5) & 63u, b1 = c1 & 31u;
    uint4 pr, pg, pb; /* palette levels per channel, entries 0..3 */
    float lr0, lr1, lr2, lr3, lg0, lg1, lg2, lg3, lb0, lb1, lb2, lb3;
    float4 sr = *ar, sg = *ag, sb = *ab;
    pr.x = r0 << 3 | r0 >> 2;
    pr.y = r1 << 3 | r1 >> 2;
    pg.x = g0 << 2 | g0 >> 4;
    pg.y = g1 << 2 | g1 >> 4;
    pb.x = b0 << 3 | b0 >> 2;
    pb.y = b1 << 3 | b1 >> 2;
    if (c0 > c1) {
        pr.z = (171u * pr.x + 85u * pr.y + 128u) >> 8;
        pr.w = (85u * pr.x + 171u * pr.y + 128u) >> 8;
        pg.z = (171u * pg.x + 85u * pg.y + 128u) >> 8;
        pg.w = (85u * pg.x + 171u * pg.y + 128u) >> 8;
        pb.z = (171u * pb.x + 85u * pb.y + 128u) >> 8;
        pb.w = (85u * pb.x + 171u * pb.y + 128u) >> 8;
    } else {
        pr.z = (pr.x + pr.y + 1u) >> 1;
        pg.z = (pg.x + pg.y + 1u) >> 1;
        pb.z = (pb.x + pb.y + 1u) >> 1;
        pr.w = pg.w = pb.w = 0u; /* black: table[0] = 0 exactly */
    }
    lr0 = tab[pr.x]; lr1 = tab[pr.y]; lr2 = tab[pr.z]; lr3 = tab[pr.w];
    lg0 = tab[256 + pg.x]; lg1 = tab[256 + pg.y]; lg2 = tab[256 + pg.z]; lg3 = tab[256 + pg.w];
    lb0 = tab[512 + pb.x]; lb1 = tab[512 + pb.y]; lb2 = tab[512 + pb.z]; lb3 = tab[512 + pb.w];
    /* texel (row r, column k) uses selector bits 2 (4r + k); columns added in order 0..3 */
#define RAD_TEXEL(comp, k)                                                                   \
    {                                                                                        \
        uint q_ = (s >> (2 * (k))) & 3u;                                                     \
        sr.comp += RAD_PICK(q_, lr0, lr1, lr2, lr3) * x4r.s##k;                              \
        sg.comp += RAD_PICK(q_, lg0, lg1, lg2, lg3) * x4g.s##k;                              \
        sb.comp += RAD_PICK(q_, lb0, lb1, lb2, lb3) * x4b.s##k;                              \
    }
#define RAD_ROW(comp, shift)                                                                 \
    {                                                                                        \
        uint s = sel >> (shift);                                                             \
        RAD_TEXEL(comp, 0) RAD_TEXEL(comp, 1) RAD_TEXEL(comp, 2) RAD_TEXEL(comp, 3)           \
    }
    RAD_ROW(x, 0)
    RAD_ROW(y, 8)
    RAD_ROW(z, 16)
    RAD_ROW(w, 24)
#undef RAD_ROW
#undef RAD_TEXEL
    *ar = sr;
    *ag = sg;
    *ab = sb;
}

/* The work group's 4 x 3 row sums (slot e = 3 r + c) reduced and written to yp (planar, stride
 * n4) at block row by; accumulate != 0 adds to what is there. */
#define RAD_BC1_STORE(red, lid, ar, ag, ab, yp, n4, by, accumulate)                                    \
    do {                                                                                               \
        red[0 * RAD_WG + lid] = ar.x; red[1 * RAD_WG + lid] = ag.x; red[2 * RAD_WG + lid] = ab.x;      \
        red[3 * RAD_WG + lid] = ar.y; red[4 * RAD_WG + lid] = ag.y; red[5 * RAD_WG + lid] = ab.y;      \
        red[6 * RAD_WG + lid] = ar.z; red[7 * RAD_WG + lid] = ag.z; red[8 * RAD_WG + lid] = ab.z;      \
        red[9 * RAD_WG + lid] = ar.w; red[10 * RAD_WG + lid] = ag.w; red[11 * RAD_WG + lid] = ab.w;    \
        RAD_REDUCE(red, 12u, lid);                                                                     \
        if (lid < 12) {                                                                                \
            size_t dst_ = (size_t)(lid % 3) * (n4) + 4 * (size_t)(by) + lid / 3;                       \
            float v_ = red[lid * RAD_WG];                                                              \
            yp[dst_] = (accumulate) ? yp[dst_] + v_ : v_;                                              \
        }                                                                                              \
    } while (0)

/* One tile of BC1 blocks (bh block rows of bw blocks, row-major, 8 bytes each as uint2:
 * colours, selectors; little-endian device). Work group g handles the tile's block row g:
 * texel rows 4 (row0 + g) .. +3 of the permuted matrix, columns from col0 (texels).
 * yp (planar, stride n4) gets the 4 x 3 row sums; accumulate != 0 adds to what is there
 * (tiles to the left ran before on the in-order queue). */
__kernel __attribute__((reqd_work_group_size(RAD_WG, 1, 1)))
void rad_bc1_tile(__global const uint2 *blocks, uint bw, uint row0, uint col0,
                  __global const float4 *xp, __global const float *table, __global float *yp,
                  uint n4, uint accumulate)
{
    __local float tab[3 * 256];
    __local float red[12 * RAD_WG];
    uint lid = (uint)get_local_id(0), g = (uint)get_group_id(0), i, bx;
    __global const uint2 *row = blocks + (size_t)g * bw;
    __global const float4 *xr = xp + col0 / 4, *xg = xp + (n4 + col0) / 4, *xb = xp + (2 * n4 + col0) / 4;
    float4 ar = (float4)(0.0f), ag = (float4)(0.0f), ab = (float4)(0.0f); /* rows 0..3 */
    for (i = lid; i < 3 * 256; i += RAD_WG) tab[i] = table[i];
    barrier(CLK_LOCAL_MEM_FENCE);
    for (bx = lid; bx < bw; bx += RAD_WG) rad_bc1_block(row[bx], xr[bx], xg[bx], xb[bx], tab, &ar, &ag, &ab);
    RAD_BC1_STORE(red, lid, ar, ag, ab, yp, n4, row0 + g, accumulate);
}

/* Block-sparse BC1 (rad_matrix in rad.h): only the non-empty tiles of tb x tb blocks are stored.
 * Work group g handles block row by = by0 + g, in tile row t = by / tb, whose stored tiles are
 * k = rs[t] .. rs[t + 1] - 1 at tile columns tcol[k]. Its items stride over those tiles' blocks
 * j (neighbouring items read neighbouring blocks of one tile row): tile k = rs[t] + j / tb, block
 * column tcol[k] tb + j % tb, stored at ((k - k0) tb + by % tb) tb + j % tb of this buffer (k0:
 * the first tile it holds). Missing tiles are never read. xp is padded with zeros to T tile_size
 * texels per channel (stride xs); yp has stride n4. */
__kernel __attribute__((reqd_work_group_size(RAD_WG, 1, 1)))
void rad_bc1_sparse(__global const uint2 *blocks, __global const uint *rs, __global const uint *tcol, uint k0,
                    uint tb, uint by0, __global const float4 *xp, uint xs, __global const float *table,
                    __global float *yp, uint n4)
{
    __local float tab[3 * 256];
    __local float red[12 * RAD_WG];
    uint lid = (uint)get_local_id(0), by = by0 + (uint)get_group_id(0), i, j, t = by / tb, r = by % tb;
    uint first = rs[t], len = (rs[t + 1] - first) * tb;
    __global const float4 *xr = xp, *xg = xp + xs / 4, *xb = xp + 2 * (xs / 4);
    float4 ar = (float4)(0.0f), ag = (float4)(0.0f), ab = (float4)(0.0f); /* rows 0..3 */
    for (i = lid; i < 3 * 256; i += RAD_WG) tab[i] = table[i];
    barrier(CLK_LOCAL_MEM_FENCE);
    for (j = lid; j < len; j += RAD_WG) {
        uint k = first + j / tb, c = j % tb;
        size_t bx = (size_t)tcol[k] * tb + c;
        rad_bc1_block(blocks[((size_t)(k - k0) * tb + r) * tb + c], xr[bx], xg[bx], xb[bx], tab, &ar, &ag, &ab);
    }
    RAD_BC1_STORE(red, lid, ar, ag, ab, yp, n4, by, 0);
}

/* y[3i + c] = yp[c n4 + inv[i]] row_scale[3i + c] + sum of row i's outliers (CSR, original
 * indices, in the order given) times x. */
__kernel __attribute__((reqd_work_group_size(RAD_WE, 1, 1)))
void rad_bc1_finish(__global const float *yp, __global const uint *inv, __global const float *row_scale,
                    __global const uint *orow, __global const uint *ocol, __global const float *orgb,
                    __global const float *x, __global float *y, uint n, uint n4)
{
    uint i = (uint)get_global_id(0), o, o1;
    size_t a;
    float v0, v1, v2;
    if (i >= n) return;
    a = inv[i];
    v0 = yp[a] * row_scale[3 * (size_t)i];
    v1 = yp[n4 + a] * row_scale[3 * (size_t)i + 1];
    v2 = yp[2 * (size_t)n4 + a] * row_scale[3 * (size_t)i + 2];
    o1 = orow[i + 1];
    for (o = orow[i]; o < o1; ++o) {
        size_t j = 3 * (size_t)ocol[o];
        v0 += orgb[3 * (size_t)o] * x[j];
        v1 += orgb[3 * (size_t)o + 1] * x[j + 1];
        v2 += orgb[3 * (size_t)o + 2] * x[j + 2];
    }
    y[3 * (size_t)i] = v0;
    y[3 * (size_t)i + 1] = v1;
    y[3 * (size_t)i + 2] = v2;
}

/* ------------------------------------------------------------------ float S, naive F */

/* u[c n + j] = x[3j + c] (times rho[3j + c] when has_rho: the naive variant's first bounce). */
__kernel __attribute__((reqd_work_group_size(RAD_WE, 1, 1)))
void rad_f32_planar(__global const float *x, __global const float *rho, __global float *u, uint n,
                    uint has_rho)
{
    uint j = (uint)get_global_id(0);
    size_t s = 3 * (size_t)j;
    if (j >= n) return;
    if (has_rho) {
        u[j] = rho[s] * x[s];
        u[n + j] = rho[s + 1] * x[s + 1];
        u[2 * (size_t)n + j] = rho[s + 2] * x[s + 2];
    } else {
        u[j] = x[s];
        u[n + j] = x[s + 1];
        u[2 * (size_t)n + j] = x[s + 2];
    }
}

/* One tile (th rows x tw columns, row-major; planes = 3: three planes th*tw of S, channel c
 * from plane c; planes = 1: one plane of F for all channels). Work group g handles tile row g:
 * t[c n + row0 + g] (+)= sum_j m[g][j] u[c n + col0 + j]. */
__kernel __attribute__((reqd_work_group_size(RAD_WG, 1, 1)))
void rad_f32_tile(__global const float *m, uint th, uint tw, uint planes, uint row0, uint col0,
                  __global const float *u, __global float *t, uint n, uint accumulate)
{
    __local float red[3 * RAD_WG];
    uint lid = (uint)get_local_id(0), g = (uint)get_group_id(0), j;
    size_t plane = (size_t)th * tw;
    __global const float *m0 = m + (size_t)g * tw;
    __global const float *u0 = u + col0, *u1 = u + (size_t)n + col0, *u2 = u + 2 * (size_t)n + col0;
    float s0 = 0.0f, s1 = 0.0f, s2 = 0.0f;
    if (planes == 3) {
        __global const float *m1 = m0 + plane, *m2 = m0 + 2 * plane;
        for (j = lid; j < tw; j += RAD_WG) {
            s0 += m0[j] * u0[j];
            s1 += m1[j] * u1[j];
            s2 += m2[j] * u2[j];
        }
    } else {
        for (j = lid; j < tw; j += RAD_WG) {
            float f = m0[j];
            s0 += f * u0[j];
            s1 += f * u1[j];
            s2 += f * u2[j];
        }
    }
    red[lid] = s0;
    red[RAD_WG + lid] = s1;
    red[2 * RAD_WG + lid] = s2;
    RAD_REDUCE(red, 3u, lid);
    if (lid < 3) {
        size_t dst = (size_t)lid * n + row0 + g;
        float v = red[lid * RAD_WG];
        t[dst] = accumulate ? t[dst] + v : v;
    }
}

/* After a product: y[3j + c] (+)= t[c n + j]; with has_rho also u = rho o t for the next
 * bounce of the naive variant. */
__kernel __attribute__((reqd_work_group_size(RAD_WE, 1, 1)))
void rad_f32_output(__global const float *t, __global const float *rho, __global float *u,
                    __global float *y, uint n, uint accumulate, uint has_rho)
{
    uint j = (uint)get_global_id(0), c;
    if (j >= n) return;
    for (c = 0; c < 3; ++c) {
        float v = t[(size_t)c * n + j];
        size_t d = 3 * (size_t)j + c;
        y[d] = accumulate ? y[d] + v : v;
        if (has_rho) u[(size_t)c * n + j] = rho[d] * v;
    }
}
