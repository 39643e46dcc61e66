#version 450
// tile.comp - partial products of one tile: part[tj * side + row] = sum over the tile's columns
// of M[row][col] * xp[col]. One work group per block row (4 rows) of a tile; each invocation
// takes 4x4 blocks (adjacent invocations adjacent blocks) and keeps 4 short float sums, then a
// shared-memory tree adds the invocations: the rounding error grows with tside / (4 RAD_WG) +
// log2(RAD_WG) terms, not with n. The tiles of a chunk are gl_WorkGroupID.y.
//
// Built four ways (glslangValidator -D): RAD_TILE_bc1tex (BC1 image, decoded by the sampler),
// RAD_TILE_bc1buf (BC1 blocks in a buffer, decoded here with integer arithmetic),
// RAD_TILE_rgb (three float planes per tile), RAD_TILE_ff (one float plane of F); the BC1 two
// also with RAD_SPARSE (block-sparse views, see main below).
#extension GL_GOOGLE_include_directive : require
#include "rad_vk.glsl"

#define RAD_WG 64u
layout(local_size_x = 64) in;

#if defined(RAD_TILE_bc1tex)
layout(set = 1, binding = 1) uniform sampler2DArray rad_tex;
#elif defined(RAD_TILE_bc1buf)
layout(std430, set = 1, binding = 0) readonly buffer RadBlocks { uvec2 blk[]; };
#else
// tile planes, rows of tside floats read 4 at a time (tside is a multiple of 4)
layout(std430, set = 1, binding = 0) readonly buffer RadM { vec4 m[]; };
#endif

shared vec3 rad_red[4u * RAD_WG];

#if defined(RAD_TILE_bc1tex) || defined(RAD_TILE_bc1buf)
// rad_log_decode (rad/compress.c) per channel for a level d in [0, 255]: exactly 0 at d = 0,
// the log ramp from z up, linear below z (continuous at z). The constants are folded on the host.
vec3 rad_decode(vec3 d)
{
    vec3 e = pc.ref.xyz * exp2((d - 255.0) * pc.slope.xyz);
    vec3 v = mix(d * pc.ramp.xyz, e, greaterThanEqual(d, vec3(pc.zl.x)));
    return mix(vec3(0.0), v, greaterThan(d, vec3(0.0)));
}
#endif

#if defined(RAD_TILE_bc1buf)
// 5:6:5 endpoint to 8-bit levels by bit replication.
uvec3 rad_expand(uint c)
{
    uvec3 q = uvec3((c >> 11u) & 31u, (c >> 5u) & 63u, c & 31u);
    return uvec3((q.x << 3u) | (q.x >> 2u), (q.y << 2u) | (q.y >> 4u), (q.z << 3u) | (q.z >> 2u));
}
#endif

// sum_c M[r][c] x[c] over the 4 columns of block column bx, rows r0 + r (tile-local), as a
// small tree per row.
vec3 rad_dot4(vec3 v0, vec3 v1, vec3 v2, vec3 v3, vec3 x0, vec3 x1, vec3 x2, vec3 x3)
{
    return (v0 * x0 + v1 * x1) + (v2 * x2 + v3 * x3);
}

void rad_block(uint lt, uint bx, uint r0, vec3 x0, vec3 x1, vec3 x2, vec3 x3, inout vec3 acc[4])
{
    uint r;
#if defined(RAD_TILE_bc1tex)
    for (r = 0u; r < 4u; ++r) {
        ivec3 p = ivec3(int(4u * bx), int(r0 + r), int(lt));
        acc[r] += rad_dot4(rad_decode(255.0 * texelFetch(rad_tex, p, 0).xyz),
                           rad_decode(255.0 * texelFetch(rad_tex, p + ivec3(1, 0, 0), 0).xyz),
                           rad_decode(255.0 * texelFetch(rad_tex, p + ivec3(2, 0, 0), 0).xyz),
                           rad_decode(255.0 * texelFetch(rad_tex, p + ivec3(3, 0, 0), 0).xyz), x0, x1, x2, x3);
    }
#elif defined(RAD_TILE_bc1buf)
    // The CPU reference's palette (rad__cpu_bc1_palette): rounded integer interpolants;
    // the 4 palette entries are decoded once per block, the 16 texels select among them.
    uint tb = pc.tside >> 2u;
    uvec2 b = blk[lt * tb * tb + (r0 >> 2u) * tb + bx];
    uint c0 = b.x & 0xFFFFu, c1 = b.x >> 16u, sel = b.y;
    uvec3 e0 = rad_expand(c0), e1 = rad_expand(c1), e2, e3;
    vec3 pal[4];
    if (c0 > c1) {
        e2 = (171u * e0 + 85u * e1 + 128u) >> 8u;
        e3 = (85u * e0 + 171u * e1 + 128u) >> 8u;
    } else {
        e2 = (e0 + e1 + 1u) >> 1u;
        e3 = uvec3(0u);
    }
    pal[0] = rad_decode(vec3(e0));
    pal[1] = rad_decode(vec3(e1));
    pal[2] = rad_decode(vec3(e2));
    pal[3] = rad_decode(vec3(e3));
    for (r = 0u; r < 4u; ++r, sel >>= 8u)
        acc[r] += rad_dot4(pal[sel & 3u], pal[(sel >> 2u) & 3u], pal[(sel >> 4u) & 3u], pal[(sel >> 6u) & 3u],
                           x0, x1, x2, x3);
#elif defined(RAD_TILE_rgb)
    uint q = pc.tside >> 2u, tt = q * pc.tside, i = lt * 3u * tt + r0 * q + bx;
    for (r = 0u; r < 4u; ++r, i += q) {
        vec4 R = m[i], G = m[i + tt], B = m[i + 2u * tt];
        acc[r] += rad_dot4(vec3(R.x, G.x, B.x), vec3(R.y, G.y, B.y), vec3(R.z, G.z, B.z), vec3(R.w, G.w, B.w),
                           x0, x1, x2, x3);
    }
#else
    uint q = pc.tside >> 2u, i = lt * q * pc.tside + r0 * q + bx;
    for (r = 0u; r < 4u; ++r, i += q) {
        vec4 f = m[i];
        acc[r] += rad_dot4(vec3(f.x), vec3(f.y), vec3(f.z), vec3(f.w), x0, x1, x2, x3);
    }
#endif
}

// The shared-memory tree over the invocations' 4 row sums (uniform control flow).
void rad_tree(uint lx, vec3 acc[4])
{
    uint s;
    rad_red[lx] = acc[0];
    rad_red[RAD_WG + lx] = acc[1];
    rad_red[2u * RAD_WG + lx] = acc[2];
    rad_red[3u * RAD_WG + lx] = acc[3];
    memoryBarrierShared();
    barrier();
    for (s = RAD_WG / 2u; s > 0u; s >>= 1u) {
        if (lx < s) {
            rad_red[lx] += rad_red[lx + s];
            rad_red[RAD_WG + lx] += rad_red[RAD_WG + lx + s];
            rad_red[2u * RAD_WG + lx] += rad_red[2u * RAD_WG + lx + s];
            rad_red[3u * RAD_WG + lx] += rad_red[3u * RAD_WG + lx + s];
        }
        memoryBarrierShared();
        barrier();
    }
}

#if defined(RAD_SPARSE)
// Block-sparse: the chunk's layers are the stored device tiles t0 .. t1 - 1 (side tside), one
// work group per block row row0 + group id. The row's stored tiles come from tidx; the
// invocations stride over the (tile, block column) pairs of those in this chunk, so the work
// follows the stored tiles. A chunk writes its own partial-sum slice (chunks sharing a slice
// cover disjoint rows: vk.c assigns them), so nothing is written twice.
void main()
{
    uint row = 4u * (pc.row0 + gl_WorkGroupID.x), tb = pc.tside >> 2u;
    uint tr = row / pc.tside, r0 = row - tr * pc.tside;
    uint kb = max(tidx[tr], pc.t0), ke = min(tidx[tr + 1u], pc.t1);
    uint items = ke > kb ? (ke - kb) * tb : 0u, lx = gl_LocalInvocationID.x, q;
    vec3 acc[4];
    acc[0] = vec3(0.0);
    acc[1] = vec3(0.0);
    acc[2] = vec3(0.0);
    acc[3] = vec3(0.0);
    for (q = lx; q < items; q += RAD_WG) {
        uint t = q / tb, k = kb + t, bx = q - t * tb;
        uint c = tidx[pc.colofs + k] * pc.tside + 4u * bx;
        rad_block(k - pc.t0, bx, r0, xp[c].xyz, xp[c + 1u].xyz, xp[c + 2u].xyz, xp[c + 3u].xyz, acc);
    }
    rad_tree(lx, acc);
    if (lx < 4u) part[pc.slice * pc.side + row + lx] = vec4(rad_red[lx * RAD_WG], 0.0);
}
#else
void main()
{
    uint lt = gl_WorkGroupID.y, tile = pc.t0 + lt;
    uint ti = tile / pc.nt, tj = tile - ti * pc.nt;
    uint r0 = 4u * gl_WorkGroupID.x, row = ti * pc.tside + r0, col0 = tj * pc.tside;
    uint lx = gl_LocalInvocationID.x;
    vec3 acc[4];
    acc[0] = vec3(0.0);
    acc[1] = vec3(0.0);
    acc[2] = vec3(0.0);
    acc[3] = vec3(0.0);
    // Uniform per work group: rows/columns of edge tiles past the padded side are skipped.
    if (row < pc.side && col0 < pc.side) {
        uint wb = min(pc.tside, pc.side - col0) >> 2u, bx;
        for (bx = lx; bx < wb; bx += RAD_WG) {
            uint c = col0 + 4u * bx;
            rad_block(lt, bx, r0, xp[c].xyz, xp[c + 1u].xyz, xp[c + 2u].xyz, xp[c + 3u].xyz, acc);
        }
    }
    rad_tree(lx, acc);
    if (lx < 4u && row < pc.side) part[tj * pc.side + row + lx] = vec4(rad_red[lx * RAD_WG], 0.0);
}
#endif
