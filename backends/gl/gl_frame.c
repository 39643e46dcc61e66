/* gl_frame.c - rad_gl.h: direct light from shadow maps and a rasterised image on the GL
 * device, for the paper's frame (direct -> S * direct -> image) without leaving the GPU API.
 *
 * Shadow maps hold the distance to the light (written as gl_FragDepth = distance / far), in
 * a 6-layer depth array: one layer per cube face for point lights (and wide spots), layer 0
 * for a spot's perspective map. Lookups use the hardware 2x2 comparison filter and a
 * normal-offset bias of 1.5 texels (in world units at the receiver's distance). Each light is
 * one shadow pass plus one compute pass that adds its irradiance, so any number of lights
 * works with one shadow map.
 *
 * The render is deferred: a G-buffer pass (world position + triangle id), per-light compute
 * passes for E_direct, then one compute pass that gathers E_indirect from the patch grid with
 * rad_bake_gather's rule (trilinear per normal class over the 8 surrounding cells, patches
 * within half a voxel of their plane, edge extrapolation, nearest-patch fallbacks) and writes
 * the radiance. */
#include "gl_ctx.h"
#include "rad_gl.h"

#include <math.h>
#include <string.h>

/* The rad_device -> backend state accessor (backends/backends.c). */
#include "backend.h" /* rad__device_impl */

#define RAD__GLF_PI 3.14159265358979323846

typedef struct rad__glf {
    /* the bake on the device */
    const rad_bake *bake;
    uint64_t print;
    uint32_t tris, n, samples, dims[3];
    float org[3], h, bmin[3], bmax[3];
    GLuint vao, vbo, buf_tri, buf_pn, buf_grid, buf_sbeg, buf_spos, buf_snrm, buf_epatch, buf_val;
    float *stage; /* 4 floats per patch */
    /* shadow maps */
    uint32_t shadow_size, shadow_alloc;
    GLuint shadow_tex, shadow_fbo;
    /* render targets */
    int width, height;
    GLuint gtex, gdepth, gfbo, buf_edir, buf_out;
    /* programs */
    GLuint prog_shadow, prog_gbuf, prog_patch, prog_pix, prog_shade;
} rad__glf;

/* ---------------------------------------------------------------- shaders */
static const char rad__glf_vs[] =
    "#version 430 core\n"
    "layout(location = 0) in vec3 a_pos;\n"
    "layout(location = 0) uniform mat4 u_vp;\n"
    "out vec3 v_pos;\n"
    "void main() { v_pos = a_pos; gl_Position = u_vp * vec4(a_pos, 1.0); }\n";

static const char rad__glf_fs_shadow[] =
    "#version 430 core\n"
    "in vec3 v_pos;\n"
    "layout(location = 1) uniform vec4 u_light;\n" /* position, far */
    "void main() { gl_FragDepth = length(v_pos - u_light.xyz) / u_light.w; }\n";

static const char rad__glf_fs_gbuf[] =
    "#version 430 core\n"
    "in vec3 v_pos;\n"
    "layout(location = 0) out vec4 o_g;\n"
    "void main() { o_g = vec4(v_pos, float(gl_PrimitiveID + 1)); }\n";

/* One light: irradiance at p (unit normal n) with shadow-map visibility. */
static const char rad__glf_src_light[] =
    "#version 430 core\n"
    "layout(binding = 0) uniform sampler2DArrayShadow u_shadow;\n"
    "layout(location = 0) uniform vec4 u_lpos;\n"  /* position, far distance */
    "layout(location = 1) uniform vec4 u_ldir;\n"  /* spot axis (unit), type */
    "layout(location = 2) uniform vec4 u_lint;\n"  /* intensity, texel size per unit distance */
    "layout(location = 3) uniform vec4 u_lcone;\n" /* cos inner, cos outer, layers, shadows */
    "layout(location = 4) uniform mat4 u_lvp[6];\n"
    "float rad_spot(vec3 d) {\n"
    "  float c = dot(u_ldir.xyz, d);\n"
    "  if (c >= u_lcone.x) return 1.0;\n"
    "  if (c <= u_lcone.y) return 0.0;\n"
    "  float t = (c - u_lcone.y) / (u_lcone.x - u_lcone.y);\n"
    "  return t * t * (3.0 - 2.0 * t);\n"
    "}\n"
    "float rad_visible(vec3 p, vec3 n, float r) {\n"
    "  if (u_lcone.w == 0.0) return 1.0;\n"
    "  float tw = r * u_lint.w;\n"
    "  vec3 q = p + n * (1.5 * tw);\n"
    "  vec3 w = q - u_lpos.xyz;\n"
    "  int layer = 0;\n"
    "  if (u_lcone.z > 1.5) {\n"
    "    vec3 a = abs(w);\n"
    "    if (a.x >= a.y && a.x >= a.z) layer = w.x > 0.0 ? 0 : 1;\n"
    "    else if (a.y >= a.z) layer = w.y > 0.0 ? 2 : 3;\n"
    "    else layer = w.z > 0.0 ? 4 : 5;\n"
    "  }\n"
    "  vec4 c = u_lvp[layer] * vec4(q, 1.0);\n"
    "  if (c.w <= 0.0) return 1.0;\n"
    "  vec2 uv = c.xy / c.w * 0.5 + 0.5;\n"
    "  if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) return 1.0;\n"
    "  float ref = (length(w) - 0.5 * tw) / u_lpos.w;\n"
    "  return texture(u_shadow, vec4(uv, float(layer), ref));\n"
    "}\n"
    "vec3 rad_light(vec3 p, vec3 n) {\n"
    "  vec3 v = u_lpos.xyz - p;\n"
    "  float r2 = dot(v, v);\n"
    "  if (!(r2 > 0.0)) return vec3(0.0);\n"
    "  float r = sqrt(r2), c = dot(n, v) / r;\n"
    "  if (c <= 0.0) return vec3(0.0);\n"
    "  float w = c / r2;\n"
    "  if (u_ldir.w > 1.5) w *= rad_spot(-v / r);\n"
    "  if (w <= 0.0) return vec3(0.0);\n"
    "  return u_lint.rgb * (w * rad_visible(p, n, r));\n"
    "}\n";

/* Per patch: area-weighted mean over its sample points (as rad_bake_direct), added up. */
static const char rad__glf_src_patch[] =
    "layout(local_size_x = 64) in;\n"
    "layout(location = 10) uniform ivec4 u_cnt;\n" /* patches, accumulate */
    "layout(std430, binding = 0) readonly buffer Sb { uint sbeg[]; };\n"
    "layout(std430, binding = 1) readonly buffer Pb { vec4 spos[]; };\n" /* position, area */
    "layout(std430, binding = 2) readonly buffer Nb { vec4 snrm[]; };\n"
    "layout(std430, binding = 3) buffer Eb { vec4 epatch[]; };\n"
    "void main() {\n"
    "  int i = int(gl_GlobalInvocationID.x);\n"
    "  if (i >= u_cnt.x) return;\n"
    "  vec3 acc = vec3(0.0);\n"
    "  float a = 0.0;\n"
    "  for (uint k = sbeg[i]; k < sbeg[i + 1]; ++k) {\n"
    "    vec4 s = spos[k];\n"
    "    acc += s.w * rad_light(s.xyz, snrm[k].xyz);\n"
    "    a += s.w;\n"
    "  }\n"
    "  vec3 e = a > 0.0 ? acc / a : vec3(0.0);\n"
    "  epatch[i] = vec4(u_cnt.y != 0 ? epatch[i].rgb + e : e, 0.0);\n"
    "}\n";

/* Per pixel of the G-buffer, normal turned to the side the camera sees. */
static const char rad__glf_src_pix[] =
    "layout(local_size_x = 8, local_size_y = 8) in;\n"
    "layout(binding = 1) uniform sampler2D u_gbuf;\n"
    "layout(location = 10) uniform ivec4 u_img;\n" /* width, height, accumulate */
    "layout(location = 11) uniform vec4 u_eye;\n"
    "layout(std430, binding = 4) readonly buffer Tb { vec4 tri[]; };\n"
    "layout(std430, binding = 5) buffer Db { vec4 edir[]; };\n"
    "void main() {\n"
    "  ivec2 px = ivec2(gl_GlobalInvocationID.xy);\n"
    "  if (px.x >= u_img.x || px.y >= u_img.y) return;\n"
    "  vec4 g = texelFetch(u_gbuf, px, 0);\n"
    "  vec3 e = vec3(0.0);\n"
    "  if (g.w > 0.5) {\n"
    "    vec3 n = tri[3 * (int(g.w + 0.5) - 1)].xyz;\n"
    "    if (dot(n, g.xyz - u_eye.xyz) > 0.0) n = -n;\n"
    "    e = rad_light(g.xyz, n);\n"
    "  }\n"
    "  int i = px.y * u_img.x + px.x;\n"
    "  edir[i] = vec4(u_img.z != 0 ? edir[i].rgb + e : e, 0.0);\n"
    "}\n";

static const char rad__glf_src_shade_head[] =
    "#version 430 core\n"
    "layout(local_size_x = 8, local_size_y = 8) in;\n"
    "layout(binding = 1) uniform sampler2D u_gbuf;\n"
    "layout(location = 0) uniform ivec4 u_img;\n"  /* width, height, 1 direct | 2 indirect | 4 Le */
    "layout(location = 1) uniform vec4 u_eye;\n"
    "layout(location = 2) uniform vec4 u_org;\n"   /* grid origin, voxel size */
    "layout(location = 3) uniform ivec4 u_dims;\n" /* cells per axis */
    "layout(std430, binding = 0) readonly buffer Tb { vec4 tri[]; };\n" /* normal, albedo, Le */
    "layout(std430, binding = 1) readonly buffer Db { vec4 edir[]; };\n"
    "layout(std430, binding = 2) readonly buffer Qb { vec4 ppn[]; };\n" /* patch position, normal */
    "layout(std430, binding = 3) readonly buffer Gb { uint grid[]; };\n" /* cell*6+class: patch+1 */
    "layout(std430, binding = 4) readonly buffer Vb { vec4 val[]; };\n"
    "layout(std430, binding = 5) writeonly buffer Ob { float rgb[]; };\n"
    "uint rad_cell(ivec3 c, int d) {\n"
    "  if (any(lessThan(c, ivec3(0))) || any(greaterThanEqual(c, u_dims.xyz))) return 0u;\n"
    "  return grid[((c.z * u_dims.y + c.y) * u_dims.x + c.x) * 6 + d];\n"
    "}\n"
    "bool rad_usable(uint j, vec3 x, float tau) {\n"
    "  float d = dot(x - ppn[2u * j].xyz, ppn[2u * j + 1u].xyz);\n"
    "  return d >= -tau && d <= tau;\n"
    "}\n"
    /* Nearest usable class-d patch (facing: any class facing n) around cell cc, as the CPU
     * scans: ring 0 = the 3x3 (y, z) rows over x in [-2, 2], giving the best inside the
     * 3x3x3 block (bi) and inside 5x5x5 so far (ba); ring 1 = the 16 outer rows. */
    "void rad_scan(ivec3 cc, int d, vec3 x, vec3 n, float tau, int ring, bool facing,\n"
    "              inout uint bi, inout float di, inout uint ba, inout float da) {\n"
    "  for (int dz = -2; dz <= 2; ++dz)\n"
    "    for (int dy = -2; dy <= 2; ++dy) {\n"
    "      bool inner = abs(dz) <= 1 && abs(dy) <= 1;\n"
    "      if (inner != (ring == 0)) continue;\n"
    "      for (int dx = -2; dx <= 2; ++dx)\n"
    "        for (int k = facing ? 0 : d; k <= (facing ? 5 : d); ++k) {\n"
    "          uint j = rad_cell(cc + ivec3(dx, dy, dz), k);\n"
    "          if (j == 0u) continue;\n"
    "          uint p = j - 1u;\n"
    "          if (facing ? !(dot(ppn[2u * p + 1u].xyz, n) > 0.0) : !rad_usable(p, x, tau)) continue;\n"
    "          vec3 e = ppn[2u * p].xyz - x;\n"
    "          float dd = dot(e, e);\n"
    "          if (dd < da || (dd == da && j < ba)) { da = dd; ba = j; }\n"
    "          if (inner && abs(dx) <= 1 && (dd < di || (dd == di && j < bi))) { di = dd; bi = j; }\n"
    "        }\n"
    "    }\n"
    "}\n";

static const char rad__glf_src_shade_main[] =
    "vec3 rad_gather(vec3 x, vec3 nn) {\n"
    "  float h = u_org.w, tau = 0.5 * h, len = length(nn), wsum = 0.0;\n"
    "  vec3 u = clamp((x - u_org.xyz) / h - 0.5, vec3(-8.0), vec3(u_dims.xyz) + 8.0);\n"
    "  ivec3 i0 = ivec3(floor(u)), cc = ivec3(floor(u + 0.5));\n"
    "  vec3 f = u - vec3(i0), acc = vec3(0.0);\n"
    "  if (!(len > 0.0)) return vec3(0.0);\n"
    "  vec3 n = nn / len;\n"
    "  for (int a = 0; a < 3; ++a) {\n"
    "    float na = n[a], den = 0.0;\n"
    "    if (na == 0.0) continue;\n"
    "    int d = 2 * a + (na < 0.0 ? 1 : 0);\n"
    "    vec3 num = vec3(0.0);\n"
    "    uint cj[8];\n"
    "    for (int c = 0; c < 8; ++c) {\n"
    "      uint j = rad_cell(i0 + ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1), d);\n"
    "      cj[c] = j != 0u && rad_usable(j - 1u, x, tau) ? j : 0u;\n"
    "    }\n"
    "    for (int c = 0; c < 8; ++c) {\n"
    "      ivec3 o = ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);\n"
    "      vec3 wv = mix(1.0 - f, f, vec3(o));\n"
    "      float w = wv.x * wv.y * wv.z;\n"
    "      if (cj[c] != 0u) { num += w * val[cj[c] - 1u].rgb; den += w; continue; }\n"
    /* edge extrapolation (rad__edge_value): no patch in either layer along a; from each
     * in-plane neighbour n with one, 2 v_n - v_f through the patch one cell beyond n,
     * clamped to [0.5, 1.5] v_n, averaged */
    "      if (cj[c ^ (1 << a)] != 0u) continue;\n"
    "      vec3 e = vec3(0.0);\n"
    "      int m = 0;\n"
    "      for (int k = 0; k < 3; ++k) {\n"
    "        int nb = c ^ (1 << k);\n"
    "        uint jn = cj[nb];\n"
    "        if (k == a || jn == 0u) continue;\n"
    "        ivec3 q = i0 + ivec3(nb & 1, (nb >> 1) & 1, (nb >> 2) & 1);\n"
    "        q[k] += o[k] != 0 ? -1 : 1;\n"
    "        uint jf = rad_cell(q, d);\n"
    "        if (jf == 0u || !rad_usable(jf - 1u, x, tau)) continue;\n"
    "        vec3 vn = val[jn - 1u].rgb;\n"
    "        e += clamp(2.0 * vn - val[jf - 1u].rgb, min(0.5 * vn, 1.5 * vn), max(0.5 * vn, 1.5 * vn));\n"
    "        ++m;\n"
    "      }\n"
    "      if (m > 0) { num += w * (e / float(m)); den += w; }\n"
    "    }\n"
    "    if (den > 0.0) { acc += na * na * num / den; wsum += na * na; continue; }\n"
    "    uint bi = 0u, ba = 0u;\n"
    "    float di = 3.4e38, da = 3.4e38;\n"
    "    rad_scan(cc, d, x, n, tau, 0, false, bi, di, ba, da);\n"
    "    if (bi == 0u) rad_scan(cc, d, x, n, tau, 1, false, bi, di, ba, da);\n"
    "    uint b = bi != 0u ? bi : ba;\n"
    "    if (b == 0u) continue;\n"
    "    acc += na * na * val[b - 1u].rgb;\n"
    "    wsum += na * na;\n"
    "  }\n"
    "  if (wsum > 0.0) return acc / wsum;\n"
    "  uint bi = 0u, ba = 0u;\n"
    "  float di = 3.4e38, da = 3.4e38;\n"
    "  rad_scan(cc, 0, x, n, tau, 0, true, bi, di, ba, da);\n"
    "  return bi == 0u ? vec3(0.0) : val[bi - 1u].rgb;\n"
    "}\n"
    "void main() {\n"
    "  ivec2 px = ivec2(gl_GlobalInvocationID.xy);\n"
    "  if (px.x >= u_img.x || px.y >= u_img.y) return;\n"
    "  vec4 g = texelFetch(u_gbuf, px, 0);\n"
    "  vec3 L = vec3(0.0);\n"
    "  if (g.w > 0.5) {\n"
    "    int t = int(g.w + 0.5) - 1;\n"
    "    vec3 n = tri[3 * t].xyz;\n"
    "    bool back = dot(n, g.xyz - u_eye.xyz) > 0.0;\n"
    "    if (back) n = -n;\n"
    "    vec3 e = (u_img.z & 1) != 0 ? edir[px.y * u_img.x + px.x].rgb : vec3(0.0);\n"
    "    if ((u_img.z & 2) != 0) e += rad_gather(g.xyz, n);\n"
    "    L = tri[3 * t + 1].rgb * (0.31830988618379067 * e);\n"
    "    if (!back && (u_img.z & 4) != 0) L += tri[3 * t + 2].rgb;\n"
    "  }\n"
    "  int o = 3 * ((u_img.y - 1 - px.y) * u_img.x + px.x);\n"
    "  rgb[o] = L.r;\n"
    "  rgb[o + 1] = L.g;\n"
    "  rgb[o + 2] = L.b;\n"
    "}\n";

/* ---------------------------------------------------------------- small math (column-major) */
static void rad__glf_lookat(const double eye[3], const double dir[3], const double upv[3], float m[16])
{
    double f[3], s[3], u[3], l;
    int k;
    l = sqrt(RAD__DOT(dir, dir));
    for (k = 0; k < 3; ++k) f[k] = dir[k] / l;
    s[0] = f[1] * upv[2] - f[2] * upv[1];
    s[1] = f[2] * upv[0] - f[0] * upv[2];
    s[2] = f[0] * upv[1] - f[1] * upv[0];
    l = sqrt(RAD__DOT(s, s));
    for (k = 0; k < 3; ++k) s[k] /= l;
    u[0] = s[1] * f[2] - s[2] * f[1];
    u[1] = s[2] * f[0] - s[0] * f[2];
    u[2] = s[0] * f[1] - s[1] * f[0];
    for (k = 0; k < 3; ++k) {
        m[4 * k] = (float)s[k];
        m[4 * k + 1] = (float)u[k];
        m[4 * k + 2] = (float)-f[k];
        m[4 * k + 3] = 0.0f;
    }
    m[12] = (float)-RAD__DOT(s, eye);
    m[13] = (float)-RAD__DOT(u, eye);
    m[14] = (float)RAD__DOT(f, eye);
    m[15] = 1.0f;
}

/* proj * view, with a symmetric frustum of half-angle tangent t (vertical) and aspect a */
static void rad__glf_viewproj(const float view[16], double t, double a, double znear, double zfar, float out[16])
{
    double p[16];
    int r, c, k;
    memset(p, 0, sizeof p);
    p[0] = 1.0 / (t * a);
    p[5] = 1.0 / t;
    p[10] = (zfar + znear) / (znear - zfar);
    p[11] = -1.0;
    p[14] = 2.0 * zfar * znear / (znear - zfar);
    for (c = 0; c < 4; ++c)
        for (r = 0; r < 4; ++r) {
            double s = 0.0;
            for (k = 0; k < 4; ++k) s += p[4 * k + r] * (double)view[4 * c + k];
            out[4 * c + r] = (float)s;
        }
}

/* Largest distance from p to the scene box (plus a margin), so every surface fits. */
static double rad__glf_far(const rad__glf *f, const double p[3])
{
    double best = 0.0;
    int c, k;
    for (c = 0; c < 8; ++c) {
        double d2 = 0.0;
        for (k = 0; k < 3; ++k) {
            double v = ((c >> k) & 1 ? f->bmax[k] : f->bmin[k]) - p[k];
            d2 += v * v;
        }
        if (d2 > best) best = d2;
    }
    best = sqrt(best);
    return best * 1.01 + 1e-6 * (1.0 + best);
}

/* ---------------------------------------------------------------- state */
static void rad__glf_del_buf(rad__gl *g, GLuint *b)
{
    if (*b) g->gl.DeleteBuffers(1, b);
    *b = 0;
}

static void rad__glf_del_tex(rad__gl *g, GLuint *t)
{
    if (*t) g->gl.DeleteTextures(1, t);
    *t = 0;
}

static void rad__glf_free_scene(rad__gl *g, rad__glf *f)
{
    if (f->vao) g->gl.DeleteVertexArrays(1, &f->vao);
    f->vao = 0;
    rad__glf_del_buf(g, &f->vbo);
    rad__glf_del_buf(g, &f->buf_tri);
    rad__glf_del_buf(g, &f->buf_pn);
    rad__glf_del_buf(g, &f->buf_grid);
    rad__glf_del_buf(g, &f->buf_sbeg);
    rad__glf_del_buf(g, &f->buf_spos);
    rad__glf_del_buf(g, &f->buf_snrm);
    rad__glf_del_buf(g, &f->buf_epatch);
    rad__glf_del_buf(g, &f->buf_val);
    rad__free(&g->hooks, f->stage);
    f->stage = NULL;
    f->bake = NULL;
    f->print = 0;
}

static void rad__glf_free_targets(rad__gl *g, rad__glf *f)
{
    if (f->gfbo) g->gl.DeleteFramebuffers(1, &f->gfbo);
    f->gfbo = 0;
    rad__glf_del_tex(g, &f->gtex);
    rad__glf_del_tex(g, &f->gdepth);
    rad__glf_del_buf(g, &f->buf_edir);
    rad__glf_del_buf(g, &f->buf_out);
    f->width = f->height = 0;
}

static void rad__glf_destroy(rad__gl *g, int with_context)
{
    rad__glf *f = (rad__glf *)g->frame;
    if (!f) return;
    if (with_context) {
        rad__glf_free_scene(g, f);
        rad__glf_free_targets(g, f);
        if (f->shadow_fbo) g->gl.DeleteFramebuffers(1, &f->shadow_fbo);
        rad__glf_del_tex(g, &f->shadow_tex);
        if (f->prog_shadow) g->gl.DeleteProgram(f->prog_shadow);
        if (f->prog_gbuf) g->gl.DeleteProgram(f->prog_gbuf);
        if (f->prog_patch) g->gl.DeleteProgram(f->prog_patch);
        if (f->prog_pix) g->gl.DeleteProgram(f->prog_pix);
        if (f->prog_shade) g->gl.DeleteProgram(f->prog_shade);
    }
    rad__free(&g->hooks, f->stage);
    rad__free(&g->hooks, f);
    g->frame = NULL;
    g->frame_destroy = NULL;
}

/* The GL device behind a rad_device, or NULL when it is not one. */
static rad__gl *rad__glf_device(rad_device *device)
{
    if (!device || rad_device_backend(device) != RAD_BACKEND_GL) return NULL;
    return (rad__gl *)rad__device_impl(device);
}

static rad_result rad__glf_state(rad__gl *g, rad__glf **out)
{
    rad__glf *f = (rad__glf *)g->frame;
    if (!f) {
        f = (rad__glf *)rad__calloc(&g->hooks, 1, sizeof *f);
        if (!f) return RAD_ERROR_OUT_OF_MEMORY;
        f->shadow_size = 1024;
        g->frame = f;
        g->frame_destroy = rad__glf_destroy;
    }
    *out = f;
    return RAD_OK;
}

static rad_result rad__glf_programs(rad__gl *g, rad__glf *f)
{
    if (!f->prog_shadow) {
        const char *vs = rad__glf_vs, *fs = rad__glf_fs_shadow;
        f->prog_shadow = rad__gl_render_program(g, &vs, 1, &fs, 1);
        if (!f->prog_shadow) return RAD_ERROR_BACKEND;
    }
    if (!f->prog_gbuf) {
        const char *vs = rad__glf_vs, *fs = rad__glf_fs_gbuf;
        f->prog_gbuf = rad__gl_render_program(g, &vs, 1, &fs, 1);
        if (!f->prog_gbuf) return RAD_ERROR_BACKEND;
    }
    if (!f->prog_patch) {
        const char *src[2];
        src[0] = rad__glf_src_light;
        src[1] = rad__glf_src_patch;
        f->prog_patch = rad__gl_compute_program(g, src, 2);
        if (!f->prog_patch) return RAD_ERROR_BACKEND;
    }
    if (!f->prog_pix) {
        const char *src[2];
        src[0] = rad__glf_src_light;
        src[1] = rad__glf_src_pix;
        f->prog_pix = rad__gl_compute_program(g, src, 2);
        if (!f->prog_pix) return RAD_ERROR_BACKEND;
    }
    if (!f->prog_shade) {
        const char *src[2];
        src[0] = rad__glf_src_shade_head;
        src[1] = rad__glf_src_shade_main;
        f->prog_shade = rad__gl_compute_program(g, src, 2);
        if (!f->prog_shade) return RAD_ERROR_BACKEND;
    }
    return RAD_OK;
}

/* FNV-1a over the bake's identity and metadata: a freed bake whose address is reused by a
 * different one is told apart by its data. */
static uint64_t rad__glf_hash(uint64_t h, const void *data, size_t size)
{
    const unsigned char *p = (const unsigned char *)data;
    size_t i;
    for (i = 0; i < size; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

static uint64_t rad__glf_fingerprint(const rad_bake *b)
{
    const rad__patches *p = &b->patches;
    const rad_scene *s = b->scene;
    uint64_t h = 14695981039346656037ull;
    h = rad__glf_hash(h, &b, sizeof b);
    h = rad__glf_hash(h, &s, sizeof s);
    h = rad__glf_hash(h, &p->n, sizeof p->n);
    h = rad__glf_hash(h, &p->sample_count, sizeof p->sample_count);
    h = rad__glf_hash(h, &p->h, sizeof p->h);
    h = rad__glf_hash(h, p->origin, sizeof p->origin);
    h = rad__glf_hash(h, p->dims, sizeof p->dims);
    h = rad__glf_hash(h, &s->tri_count, sizeof s->tri_count);
    h = rad__glf_hash(h, s->bmin, sizeof s->bmin);
    h = rad__glf_hash(h, s->bmax, sizeof s->bmax);
    h = rad__glf_hash(h, &s->total_area, sizeof s->total_area);
    h = rad__glf_hash(h, s->materials, s->material_count * sizeof(rad_material));
    h = rad__glf_hash(h, &b->info.spectral_radius, sizeof b->info.spectral_radius);
    h = rad__glf_hash(h, &b->info.max_row_sum, sizeof b->info.max_row_sum);
    return h ? h : 1;
}

static rad_result rad__glf_buffer(rad__gl *g, GLuint *b, size_t size, const void *data)
{
    if (size < 16) size = 16;
    if ((uint64_t)size > (uint64_t)g->max_ssbo || size > (size_t)0x7fffffff) {
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: a %llu-byte buffer exceeds GL_MAX_SHADER_STORAGE_BLOCK_SIZE",
                 (unsigned long long)size);
        return RAD_ERROR_LIMIT;
    }
    g->gl.GenBuffers(1, b);
    g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, *b);
    g->gl.BufferData(GL_SHADER_STORAGE_BUFFER, (GLsizeiptr)size, data, data ? GL_STATIC_DRAW : GL_DYNAMIC_COPY);
    return RAD_OK;
}

/* Uploads the bake's triangles, patches, grid and sample points (once per bake). */
static rad_result rad__glf_scene(rad__gl *g, rad__glf *f, const rad_bake *b)
{
    const rad__patches *p = &b->patches;
    const rad_scene *s = b->scene;
    uint64_t print = rad__glf_fingerprint(b);
    float *tri = NULL, *pn = NULL, *spos = NULL, *snrm = NULL;
    uint32_t *grid = NULL;
    size_t cells = 0, t, i;
    rad_result r = RAD_OK;
    if (f->bake == b && f->print == print) return RAD_OK;
    rad__glf_free_scene(g, f);
    if (!s || p->n == 0 || s->tri_count == 0) return RAD_ERROR_INVALID_ARGUMENT;
    if (s->tri_count >= (1u << 24)) {
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: the render keeps triangle ids as floats: at most 2^24 triangles");
        return RAD_ERROR_LIMIT;
    }
    if (!rad__mul_size(p->dims[0], p->dims[1], &cells) || !rad__mul_size(cells, p->dims[2], &cells) ||
        cells > 0x7fffffffu / 6u)
        return RAD_ERROR_LIMIT;
    tri = (float *)rad__calloc(&g->hooks, s->tri_count, 12 * sizeof(float));
    pn = (float *)rad__calloc(&g->hooks, p->n, 8 * sizeof(float));
    spos = (float *)rad__calloc(&g->hooks, p->sample_count ? p->sample_count : 1, 4 * sizeof(float));
    snrm = (float *)rad__calloc(&g->hooks, p->sample_count ? p->sample_count : 1, 4 * sizeof(float));
    grid = (uint32_t *)rad__calloc(&g->hooks, cells ? cells * 6 : 1, sizeof(uint32_t));
    f->stage = (float *)rad__calloc(&g->hooks, p->n, 4 * sizeof(float));
    if (!tri || !pn || !spos || !snrm || !grid || !f->stage) {
        r = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (t = 0; t < s->tri_count; ++t) {
        const rad_material *m = &s->materials[s->tri_material[t]];
        memcpy(tri + 12 * t, s->tri_normals + 3 * t, 3 * sizeof(float));
        memcpy(tri + 12 * t + 4, m->albedo, 3 * sizeof(float));
        memcpy(tri + 12 * t + 8, m->emission, 3 * sizeof(float));
    }
    for (i = 0; i < p->n; ++i) {
        memcpy(pn + 8 * i, p->pos + 3 * i, 3 * sizeof(float));
        memcpy(pn + 8 * i + 4, p->nrm + 3 * i, 3 * sizeof(float));
        if (p->cell[i] < cells && p->axis[i] < 6) grid[(size_t)p->cell[i] * 6 + p->axis[i]] = (uint32_t)i + 1;
    }
    for (i = 0; i < p->sample_count; ++i) {
        memcpy(spos + 4 * i, p->sample_pos + 3 * i, 3 * sizeof(float));
        spos[4 * i + 3] = p->sample_area[i];
        memcpy(snrm + 4 * i, p->sample_nrm + 3 * i, 3 * sizeof(float));
    }
    g->gl.GenVertexArrays(1, &f->vao);
    g->gl.BindVertexArray(f->vao);
    g->gl.GenBuffers(1, &f->vbo);
    g->gl.BindBuffer(GL_ARRAY_BUFFER, f->vbo);
    g->gl.BufferData(GL_ARRAY_BUFFER, (GLsizeiptr)((size_t)s->tri_count * 9 * sizeof(float)), s->tri_verts, GL_STATIC_DRAW);
    g->gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), NULL);
    g->gl.EnableVertexAttribArray(0);
    g->gl.BindVertexArray(0);
    g->gl.BindBuffer(GL_ARRAY_BUFFER, 0);
    r = rad__glf_buffer(g, &f->buf_tri, (size_t)s->tri_count * 48, tri);
    if (!r) r = rad__glf_buffer(g, &f->buf_pn, (size_t)p->n * 32, pn);
    if (!r) r = rad__glf_buffer(g, &f->buf_grid, cells * 24, grid);
    if (!r) r = rad__glf_buffer(g, &f->buf_sbeg, ((size_t)p->n + 1) * 4, p->sample_begin);
    if (!r) r = rad__glf_buffer(g, &f->buf_spos, (size_t)p->sample_count * 16, spos);
    if (!r) r = rad__glf_buffer(g, &f->buf_snrm, (size_t)p->sample_count * 16, snrm);
    if (!r) r = rad__glf_buffer(g, &f->buf_epatch, (size_t)p->n * 16, NULL);
    if (!r) r = rad__glf_buffer(g, &f->buf_val, (size_t)p->n * 16, NULL);
    if (!r) r = rad__gl_check(g, "frame: scene upload");
    if (r) goto done;
    f->tris = s->tri_count;
    f->n = p->n;
    f->samples = p->sample_count;
    memcpy(f->dims, p->dims, sizeof f->dims);
    memcpy(f->org, p->origin, sizeof f->org);
    f->h = p->h;
    memcpy(f->bmin, s->bmin, sizeof f->bmin);
    memcpy(f->bmax, s->bmax, sizeof f->bmax);
    f->bake = b;
    f->print = print;
done:
    rad__free(&g->hooks, tri);
    rad__free(&g->hooks, pn);
    rad__free(&g->hooks, spos);
    rad__free(&g->hooks, snrm);
    rad__free(&g->hooks, grid);
    if (r) rad__glf_free_scene(g, f);
    return r;
}

static rad_result rad__glf_shadow_alloc(rad__gl *g, rad__glf *f)
{
    uint32_t size = f->shadow_size;
    GLenum none = GL_NONE;
    if (size > (uint32_t)g->max_texture) size = (uint32_t)g->max_texture;
    if (f->shadow_tex && f->shadow_alloc == size) return RAD_OK;
    rad__glf_del_tex(g, &f->shadow_tex);
    if (!f->shadow_fbo) g->gl.GenFramebuffers(1, &f->shadow_fbo);
    g->gl.GenTextures(1, &f->shadow_tex);
    g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, f->shadow_tex);
    g->gl.TexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_DEPTH_COMPONENT32F, (GLsizei)size, (GLsizei)size, 6);
    g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
    g->gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, 0);
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, f->shadow_fbo);
    g->gl.FramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, f->shadow_tex, 0, 0);
    g->gl.DrawBuffers(1, &none);
    g->gl.ReadBuffer(GL_NONE);
    if (g->gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        g->gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: shadow-map framebuffer incomplete");
        return RAD_ERROR_BACKEND;
    }
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    f->shadow_alloc = size;
    return rad__gl_check(g, "frame: shadow map");
}

/* What the light compute passes need besides the shadow map. */
typedef struct rad__glf_light {
    float pos[4], dir[4], inten[4], cone[4];
    float vp[6][16];
} rad__glf_light;

/* Renders the light's shadow map(s) and fills the uniforms for the lookups. */
static void rad__glf_shadow_pass(rad__gl *g, rad__glf *f, const rad_light *L, int shadows, rad__glf_light *u)
{
    /* cube faces: +x, -x, +y, -y, +z, -z (the lookup picks the face by the major axis) */
    static const double face_dir[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    static const double face_up[6][3] = {{0, -1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, -1, 0}};
    double p[3], far_, t, d[3], len;
    uint32_t S = f->shadow_alloc;
    int layers, k, spot = L->type == RAD_LIGHT_SPOT;
    memset(u, 0, sizeof *u);
    for (k = 0; k < 3; ++k) p[k] = L->position[k];
    far_ = rad__glf_far(f, p);
    len = sqrt((double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
               (double)L->direction[2] * L->direction[2]);
    for (k = 0; k < 3; ++k) d[k] = spot && len > 0.0 ? L->direction[k] / len : 0.0;
    /* a spot up to 60 degrees gets one map just wider than its cone (2 texels of margin for
     * the filter); wider cones and point lights get the cube, faces widened the same way */
    layers = spot && L->outer_angle_deg <= 60.0f ? 1 : 6;
    if (layers == 1) t = tan(L->outer_angle_deg * RAD__GLF_PI / 180.0) * (1.0 + 4.0 / S);
    else t = 1.0 + 4.0 / S;
    for (k = 0; k < 3; ++k) {
        u->pos[k] = L->position[k];
        u->dir[k] = (float)d[k];
        u->inten[k] = L->intensity[k];
    }
    u->pos[3] = (float)far_;
    u->dir[3] = spot ? 2.0f : 1.0f;
    u->inten[3] = (float)(2.0 * t / S);
    u->cone[0] = spot ? (float)cos(L->inner_angle_deg * RAD__GLF_PI / 180.0) : -2.0f;
    u->cone[1] = spot ? (float)cos(L->outer_angle_deg * RAD__GLF_PI / 180.0) : -3.0f;
    u->cone[2] = (float)layers;
    u->cone[3] = shadows ? 1.0f : 0.0f;
    for (k = 0; k < layers; ++k) {
        float view[16];
        if (layers == 1) {
            /* any up vector not parallel to the axis */
            double up[3] = {0, 1, 0};
            if (fabs(d[1]) > 0.9) {
                up[1] = 0;
                up[2] = 1;
            }
            rad__glf_lookat(p, d, up, view);
        } else {
            rad__glf_lookat(p, face_dir[k], face_up[k], view);
        }
        rad__glf_viewproj(view, t, 1.0, far_ * 1e-4, far_, u->vp[k]);
    }
    if (!shadows) return;
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, f->shadow_fbo);
    g->gl.Viewport(0, 0, (GLsizei)S, (GLsizei)S);
    g->gl.Enable(GL_DEPTH_TEST);
    g->gl.DepthFunc(GL_LESS);
    g->gl.ClearDepth(1.0);
    g->gl.UseProgram(f->prog_shadow);
    g->gl.Uniform4f(1, u->pos[0], u->pos[1], u->pos[2], u->pos[3]);
    g->gl.BindVertexArray(f->vao);
    for (k = 0; k < layers; ++k) {
        g->gl.FramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, f->shadow_tex, 0, k);
        g->gl.Clear(GL_DEPTH_BUFFER_BIT);
        g->gl.UniformMatrix4fv(0, 1, GL_FALSE, u->vp[k]);
        g->gl.DrawArrays(GL_TRIANGLES, 0, (GLsizei)(3 * f->tris));
    }
    g->gl.BindVertexArray(0);
    g->gl.Disable(GL_DEPTH_TEST);
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
}

/* Light uniforms on the current (patch or pixel) program. */
static void rad__glf_light_uniforms(rad__gl *g, rad__glf *f, const rad__glf_light *u)
{
    g->gl.Uniform4fv(0, 1, u->pos);
    g->gl.Uniform4fv(1, 1, u->dir);
    g->gl.Uniform4fv(2, 1, u->inten);
    g->gl.Uniform4fv(3, 1, u->cone);
    g->gl.UniformMatrix4fv(4, 6, GL_FALSE, &u->vp[0][0]);
    g->gl.ActiveTexture(GL_TEXTURE0);
    g->gl.BindTexture(GL_TEXTURE_2D_ARRAY, f->shadow_tex);
}

/* rad_bake_direct's light checks (the library's copy is private to rad/direct.c). */
static rad_result rad__glf_check_lights(const rad_direct_desc *d)
{
    size_t l;
    int k;
    if (d->light_count && !d->lights) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->visibility < RAD_VISIBILITY_DEFAULT || d->visibility > RAD_VISIBILITY_CUSTOM) return RAD_ERROR_INVALID_ARGUMENT;
    for (l = 0; l < d->light_count; ++l) {
        const rad_light *L = &d->lights[l];
        if (L->type < RAD_LIGHT_POINT || L->type > RAD_LIGHT_DISK) return RAD_ERROR_BAD_LIGHT;
        /* the shadow-map frame path has point and spot lights only: say so, never drop a light */
        if (L->type != RAD_LIGHT_POINT && L->type != RAD_LIGHT_SPOT) return RAD_ERROR_UNAVAILABLE;
        if (!(L->range >= 0.0f) || !rad__isfinite(L->range)) return RAD_ERROR_BAD_LIGHT;
        if (L->range > 0.0f) return RAD_ERROR_UNAVAILABLE;
        for (k = 0; k < 3; ++k) {
            if (!rad__isfinite(L->position[k]) || !rad__isfinite(L->intensity[k]) || !rad__isfinite(L->direction[k]))
                return RAD_ERROR_BAD_LIGHT;
            if (L->intensity[k] < 0.0f) return RAD_ERROR_BAD_LIGHT;
        }
        if (L->type == RAD_LIGHT_SPOT) {
            double len = (double)L->direction[0] * L->direction[0] + (double)L->direction[1] * L->direction[1] +
                         (double)L->direction[2] * L->direction[2];
            if (!(len > 0.0)) return RAD_ERROR_BAD_LIGHT;
            if (!rad__isfinite(L->inner_angle_deg) || !rad__isfinite(L->outer_angle_deg) || L->inner_angle_deg < 0.0f ||
                L->outer_angle_deg <= L->inner_angle_deg || L->outer_angle_deg > 180.0f)
                return RAD_ERROR_BAD_LIGHT;
        }
    }
    return RAD_OK;
}

/* Everything a frame call needs before its passes: context, state, programs, bake. */
static rad_result rad__glf_begin(rad_device *device, const rad_bake *bake, rad__gl **out_g, rad__glf **out_f,
                                 rad__gl_saved *saved)
{
    rad__gl *g = rad__glf_device(device);
    rad__glf *f;
    rad_result r;
    if (!g || !bake) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__gl_enter(g, saved);
    if (r) return r;
    r = rad__glf_state(g, &f);
    if (!r) r = rad__glf_programs(g, f);
    if (!r) r = rad__glf_scene(g, f, bake);
    if (!r) r = rad__glf_shadow_alloc(g, f);
    if (r) {
        rad__gl_leave(g, saved);
        return r;
    }
    *out_g = g;
    *out_f = f;
    return RAD_OK;
}

rad_result rad_gl_set_shadow_size(rad_device *device, uint32_t size)
{
    rad__gl *g = rad__glf_device(device);
    rad__glf *f;
    rad_result r;
    if (!g || size < 16 || size > 8192) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__glf_state(g, &f);
    if (!r) f->shadow_size = size;
    return r;
}

rad_result rad_gl_direct(rad_device *device, const rad_bake *bake, const rad_direct_desc *desc, float *direct)
{
    rad__gl *g;
    rad__glf *f;
    rad__gl_saved saved;
    rad_result r;
    size_t l, i;
    if (!desc || !direct || !rad__glf_device(device) || !bake) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__glf_check_lights(desc);
    if (r) return r;
    r = rad__glf_begin(device, bake, &g, &f, &saved);
    if (r) return r;
    if (desc->light_count == 0) {
        memset(direct, 0, (size_t)f->n * 3 * sizeof(float));
        rad__gl_leave(g, &saved);
        return RAD_OK;
    }
    for (l = 0; l < desc->light_count; ++l) {
        rad__glf_light u;
        rad__glf_shadow_pass(g, f, &desc->lights[l], desc->visibility != RAD_VISIBILITY_NONE, &u);
        g->gl.UseProgram(f->prog_patch);
        rad__glf_light_uniforms(g, f, &u);
        g->gl.Uniform4i(10, (GLint)f->n, l > 0, 0, 0);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, f->buf_sbeg);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, f->buf_spos);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, f->buf_snrm);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, f->buf_epatch);
        g->gl.DispatchCompute((f->n + 63u) / 64u, 1, 1);
        g->gl.MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
    }
    g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, f->buf_epatch);
    g->gl.GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)f->n * 16, f->stage);
    r = rad__gl_check(g, "rad_gl_direct");
    if (!r)
        for (i = 0; i < f->n; ++i) memcpy(direct + 3 * i, f->stage + 4 * i, 3 * sizeof(float));
    rad__gl_leave(g, &saved);
    return r;
}

static rad_result rad__glf_targets(rad__gl *g, rad__glf *f, int w, int h)
{
    GLenum att = GL_COLOR_ATTACHMENT0;
    rad_result r;
    if (f->gfbo && f->width == w && f->height == h) return RAD_OK;
    rad__glf_free_targets(g, f);
    g->gl.GenTextures(1, &f->gtex);
    g->gl.BindTexture(GL_TEXTURE_2D, f->gtex);
    g->gl.TexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA32F, w, h);
    g->gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    g->gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    g->gl.GenTextures(1, &f->gdepth);
    g->gl.BindTexture(GL_TEXTURE_2D, f->gdepth);
    g->gl.TexStorage2D(GL_TEXTURE_2D, 1, GL_DEPTH_COMPONENT32F, w, h);
    g->gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    g->gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    g->gl.BindTexture(GL_TEXTURE_2D, 0);
    g->gl.GenFramebuffers(1, &f->gfbo);
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, f->gfbo);
    g->gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, f->gtex, 0);
    g->gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, f->gdepth, 0);
    g->gl.DrawBuffers(1, &att);
    if (g->gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        g->gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
        rad__glf_free_targets(g, f);
        rad__log(&g->hooks, RAD_LOG_ERROR, "gl: G-buffer framebuffer incomplete");
        return RAD_ERROR_BACKEND;
    }
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    r = rad__glf_buffer(g, &f->buf_edir, (size_t)w * h * 16, NULL);
    if (!r) r = rad__glf_buffer(g, &f->buf_out, (size_t)w * h * 12, NULL);
    if (!r) r = rad__gl_check(g, "frame: render targets");
    if (r) {
        rad__glf_free_targets(g, f);
        return r;
    }
    f->width = w;
    f->height = h;
    return RAD_OK;
}

rad_result rad_gl_render(rad_device *device, const rad_gl_render_desc *d, float *rgb)
{
    rad__gl *g;
    rad__glf *f;
    rad__gl_saved saved;
    rad_result r;
    double eye[3], dir[3], up[3], s[3], near_, far_, dist = 0.0;
    float view[16], vp[16];
    size_t l, i;
    int k, flags = 0, lights;
    if (!d || !rgb || !rad__glf_device(device) || !d->bake) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->width <= 0 || d->height <= 0 || d->width > 16384 || d->height > 16384) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->camera.fov_deg > 0.0f && d->camera.fov_deg < 180.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    for (k = 0; k < 3; ++k) {
        eye[k] = d->camera.eye[k];
        dir[k] = (double)d->camera.target[k] - eye[k];
        up[k] = d->camera.up[k];
        if (!rad__isfinite(eye[k]) || !rad__isfinite(dir[k]) || !rad__isfinite(up[k])) return RAD_ERROR_INVALID_ARGUMENT;
    }
    s[0] = dir[1] * up[2] - dir[2] * up[1];
    s[1] = dir[2] * up[0] - dir[0] * up[2];
    s[2] = dir[0] * up[1] - dir[1] * up[0];
    if (!(RAD__DOT(dir, dir) > 0.0) || !(RAD__DOT(s, s) > 0.0)) return RAD_ERROR_INVALID_ARGUMENT;
    if (d->direct) {
        r = rad__glf_check_lights(d->direct);
        if (r) return r;
    }
    r = rad__glf_begin(device, d->bake, &g, &f, &saved);
    if (r) return r;
    if (d->width > g->max_texture || d->height > g->max_texture) {
        rad__gl_leave(g, &saved);
        return RAD_ERROR_LIMIT;
    }
    r = rad__glf_targets(g, f, d->width, d->height);
    if (r) {
        rad__gl_leave(g, &saved);
        return r;
    }
    /* depth range: the whole scene box; the near plane as far out as the box allows */
    far_ = rad__glf_far(f, eye);
    for (k = 0; k < 3; ++k) {
        double e = eye[k] < f->bmin[k] ? f->bmin[k] - eye[k] : eye[k] > f->bmax[k] ? eye[k] - f->bmax[k] : 0.0;
        dist += e * e;
    }
    near_ = 0.5 * sqrt(dist);
    if (near_ < far_ * 1e-4) near_ = far_ * 1e-4;
    rad__glf_lookat(eye, dir, up, view);
    rad__glf_viewproj(view, tan(0.5 * d->camera.fov_deg * RAD__GLF_PI / 180.0), (double)d->width / d->height, near_,
                      far_, vp);
    /* G-buffer */
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, f->gfbo);
    g->gl.Viewport(0, 0, d->width, d->height);
    g->gl.Enable(GL_DEPTH_TEST);
    g->gl.DepthFunc(GL_LESS);
    g->gl.ClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    g->gl.ClearDepth(1.0);
    g->gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    g->gl.UseProgram(f->prog_gbuf);
    g->gl.UniformMatrix4fv(0, 1, GL_FALSE, vp);
    g->gl.BindVertexArray(f->vao);
    g->gl.DrawArrays(GL_TRIANGLES, 0, (GLsizei)(3 * f->tris));
    g->gl.BindVertexArray(0);
    g->gl.Disable(GL_DEPTH_TEST);
    g->gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    g->gl.ActiveTexture(GL_TEXTURE1);
    g->gl.BindTexture(GL_TEXTURE_2D, f->gtex);
    /* direct light per pixel, light by light */
    lights = d->include_direct && d->direct ? (int)d->direct->light_count : 0;
    for (l = 0; l < (size_t)lights; ++l) {
        rad__glf_light u;
        rad__glf_shadow_pass(g, f, &d->direct->lights[l], d->direct->visibility != RAD_VISIBILITY_NONE, &u);
        g->gl.UseProgram(f->prog_pix);
        rad__glf_light_uniforms(g, f, &u);
        g->gl.Uniform4i(10, d->width, d->height, l > 0, 0);
        g->gl.Uniform4f(11, (float)eye[0], (float)eye[1], (float)eye[2], 0.0f);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, f->buf_tri);
        g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, f->buf_edir);
        g->gl.DispatchCompute(((GLuint)d->width + 7u) / 8u, ((GLuint)d->height + 7u) / 8u, 1);
        g->gl.MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    }
    if (lights) flags |= 1;
    if (d->patch_indirect) {
        for (i = 0; i < f->n; ++i) {
            memcpy(f->stage + 4 * i, d->patch_indirect + 3 * i, 3 * sizeof(float));
            f->stage[4 * i + 3] = 0.0f;
        }
        g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, f->buf_val);
        g->gl.BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)f->n * 16, f->stage);
        flags |= 2;
    }
    if (d->include_direct || !d->direct) flags |= 4;
    /* shade */
    g->gl.UseProgram(f->prog_shade);
    g->gl.ActiveTexture(GL_TEXTURE1);
    g->gl.BindTexture(GL_TEXTURE_2D, f->gtex);
    g->gl.Uniform4i(0, d->width, d->height, flags, 0);
    g->gl.Uniform4f(1, (float)eye[0], (float)eye[1], (float)eye[2], 0.0f);
    g->gl.Uniform4f(2, f->org[0], f->org[1], f->org[2], f->h);
    g->gl.Uniform4i(3, (GLint)f->dims[0], (GLint)f->dims[1], (GLint)f->dims[2], 0);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, f->buf_tri);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, f->buf_edir);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, f->buf_pn);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, f->buf_grid);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, f->buf_val);
    g->gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, f->buf_out);
    g->gl.DispatchCompute(((GLuint)d->width + 7u) / 8u, ((GLuint)d->height + 7u) / 8u, 1);
    g->gl.MemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    g->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, f->buf_out);
    g->gl.GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)((size_t)d->width * d->height * 12), rgb);
    r = rad__gl_check(g, "rad_gl_render");
    rad__gl_leave(g, &saved);
    return r;
}
