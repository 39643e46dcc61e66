#version 450
// prep.comp - the input vector in the matrix's order: xp[a] = x[perm[a]] (times rho for the
// naive bounces), zero for the padding a >= n so padded columns add nothing.
#extension GL_GOOGLE_include_directive : require
#include "rad_vk.glsl"

layout(local_size_x = 64) in;

void main()
{
    uint a = gl_GlobalInvocationID.x;
    vec3 v = vec3(0.0);
    if (a >= pc.side) return;
    if (a < pc.n) {
        uint j = (pc.flags & RAD_F_PERM) != 0u ? perm[a] : a;
        v = vec3(x[3u * j], x[3u * j + 1u], x[3u * j + 2u]);
        if ((pc.flags & RAD_F_RHO) != 0u) v *= vec3(rho[3u * j], rho[3u * j + 1u], rho[3u * j + 2u]);
    }
    xp[a] = vec4(v, 0.0);
}
