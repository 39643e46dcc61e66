#version 450
// finish.comp - one thread per row: adds the tile columns' partial sums in order, applies the
// row scale, adds the row's exact outliers and writes y in original patch order.
#extension GL_GOOGLE_include_directive : require
#include "rad_vk.glsl"

layout(local_size_x = 64) in;

void main()
{
    uint a = gl_GlobalInvocationID.x, i, tj, k;
    vec3 s = vec3(0.0);
    if (a >= pc.n) return;
    for (tj = 0u; tj < pc.nt; ++tj) s += part[tj * pc.side + a].xyz;
    i = (pc.flags & RAD_F_PERM) != 0u ? perm[a] : a;
    if ((pc.flags & RAD_F_ROW_SCALE) != 0u)
        s *= vec3(row_scale[3u * i], row_scale[3u * i + 1u], row_scale[3u * i + 2u]);
    if ((pc.flags & RAD_F_OUTLIERS) != 0u)
        for (k = rowptr[i]; k < rowptr[i + 1u]; ++k)
            s += vec3(outl[k].r, outl[k].g, outl[k].b) * xp[outl[k].col].xyz;
    if ((pc.flags & RAD_F_ACCUMULATE) != 0u) {
        y[3u * i] += s.x;
        y[3u * i + 1u] += s.y;
        y[3u * i + 2u] += s.z;
    } else {
        y[3u * i] = s.x;
        y[3u * i + 1u] = s.y;
        y[3u * i + 2u] = s.z;
    }
    // Naive bounces run unpermuted (a == i) without outliers, so nothing else reads xp here.
    if ((pc.flags & RAD_F_NEXT) != 0u)
        xp[i] = vec4(s * vec3(rho[3u * i], rho[3u * i + 1u], rho[3u * i + 2u]), 0.0);
}
