// rad_vk.glsl - declarations shared by the Vulkan backend's compute shaders. The push-constant
// block mirrors rad__vk_pc in vk.c (std430 offsets: 12 uints, then 16-byte aligned vec4s).

layout(push_constant, std430) uniform RadPC {
    uint n;      // patches
    uint side;   // padded matrix side (a multiple of 4)
    uint tside;  // tile side (a multiple of 4)
    uint nt;     // tiles per matrix side
    uint t0;     // first tile of the chunk bound at set 1
    uint flags;  // RAD_F_* (prep, finish)
    uint t1;     // block-sparse: end of the chunk's tiles (t0 + count)
    uint row0;   // block-sparse: first block row the chunk's dispatch covers
    uint slice;  // block-sparse: the partial-sum slice the chunk writes
    uint colofs; // block-sparse: where the tile columns start in tidx (tile rows + 1)
    uint pad0, pad1;
    vec4 ref;    // BC1 log decode per channel: ref (0 = channel is all zero)
    vec4 slope;  // d >= z: ref * exp2((d - 255) * slope), exact at the top level
    vec4 ramp;   // 0 < d < z: d * ramp
    vec4 zl;     // x: zero level z
} pc;

#define RAD_F_PERM 1u       // prep/finish: entry a is patch perm[a]
#define RAD_F_RHO 2u        // prep: x is scaled by rho (naive bounces)
#define RAD_F_ROW_SCALE 4u  // finish: dense rows scaled by row_scale (original order)
#define RAD_F_OUTLIERS 8u   // finish: add the exact entries of row i
#define RAD_F_ACCUMULATE 16u// finish: y += result instead of y = result
#define RAD_F_NEXT 32u      // finish: xp = rho o result, the next bounce's input

struct RadOutlier {
    uint col;                // PERMUTED column: x is read from xp
    float r, g, b;
};

layout(std430, set = 0, binding = 0) readonly buffer RadX { float x[]; };       // 3n, host-visible
layout(std430, set = 0, binding = 1) readonly buffer RadPerm { uint perm[]; };  // n
layout(std430, set = 0, binding = 2) readonly buffer RadRho { float rho[]; };   // 3n
layout(std430, set = 0, binding = 3) buffer RadXp { vec4 xp[]; };               // side, permuted x
layout(std430, set = 0, binding = 4) buffer RadPart { vec4 part[]; };           // nt * side partial rows
layout(std430, set = 0, binding = 5) readonly buffer RadRowScale { float row_scale[]; }; // 3n
layout(std430, set = 0, binding = 6) readonly buffer RadRowPtr { uint rowptr[]; };       // n + 1
layout(std430, set = 0, binding = 7) readonly buffer RadOutl { RadOutlier outl[]; };
layout(std430, set = 0, binding = 8) buffer RadY { float y[]; };                // 3n, original order
// Block-sparse BC1: tile rows + 1 row starts, then the column of each stored device tile.
layout(std430, set = 0, binding = 9) readonly buffer RadTidx { uint tidx[]; };
