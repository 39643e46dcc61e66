/* render.c - see render.h. Rows are rendered in batches so that the library's parallel
 * direct-light evaluation gets large batches of shading points. */
#include "render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RAD_PI 3.14159265358979323846

static void v_sub(float *o, const float *a, const float *b) { o[0] = a[0] - b[0]; o[1] = a[1] - b[1]; o[2] = a[2] - b[2]; }
static void v_cross(float *o, const float *a, const float *b)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
static void v_norm(float *a)
{
    float l = sqrtf(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (l > 0) { a[0] /= l; a[1] /= l; a[2] /= l; }
}

rad_camera rad_camera_cornell(void)
{
    rad_camera c;
    c.eye[0] = 278.0f; c.eye[1] = 273.0f; c.eye[2] = -800.0f;
    c.target[0] = 278.0f; c.target[1] = 273.0f; c.target[2] = 0.0f;
    c.up[0] = 0.0f; c.up[1] = 1.0f; c.up[2] = 0.0f;
    c.fov_deg = 39.3077f;
    return c;
}

rad_camera rad_camera_frame(const float bmin[3], const float bmax[3])
{
    rad_camera c;
    float ext[3];
    int k;
    for (k = 0; k < 3; ++k) {
        ext[k] = bmax[k] - bmin[k];
        c.target[k] = 0.5f * (bmin[k] + bmax[k]);
    }
    /* Indoor scenes: stand inside, back along the longer horizontal axis, look at the centre. */
    memcpy(c.eye, c.target, sizeof c.eye);
    if (ext[0] >= ext[2]) c.eye[0] = bmin[0] + 0.08f * ext[0];
    else c.eye[2] = bmin[2] + 0.08f * ext[2];
    c.eye[1] = bmin[1] + 0.4f * ext[1];
    c.target[1] = c.eye[1];
    c.up[0] = 0.0f; c.up[1] = 1.0f; c.up[2] = 0.0f;
    c.fov_deg = 60.0f;
    return c;
}

rad_result rad_render(const rad_render_desc *d, float *rgb)
{
    const rad_scene *scene;
    float fwd[3], right[3], up[3], tanh_;
    int rows_per_batch = 8, y0, spp, W, H;
    size_t cap;
    float *o = NULL, *dir = NULL, *pos = NULL, *nrm = NULL, *ed = NULL, *ei = NULL;
    rad_hit *hits = NULL, *shade_hits = NULL;
    uint8_t *valid = NULL;
    rad_result r = RAD_OK;
    if (!d || !rgb || !d->bake || d->width <= 0 || d->height <= 0 || d->spp <= 0 ||
        d->width > 16384 || d->height > 16384 || d->spp > 4096)
        return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->camera.fov_deg > 0.0f && d->camera.fov_deg < 180.0f)) return RAD_ERROR_INVALID_ARGUMENT;
    scene = rad_bake_scene(d->bake);
    W = d->width; H = d->height; spp = d->spp;
    v_sub(fwd, d->camera.target, d->camera.eye);
    v_norm(fwd);
    v_cross(right, fwd, d->camera.up);
    v_norm(right);
    v_cross(up, right, fwd);
    tanh_ = tanf(0.5f * d->camera.fov_deg * (float)RAD_PI / 180.0f);
    cap = (size_t)rows_per_batch * W * spp;
    o = malloc(cap * 3 * sizeof(float));
    dir = malloc(cap * 3 * sizeof(float));
    pos = malloc(cap * 3 * sizeof(float));
    nrm = malloc(cap * 3 * sizeof(float));
    ed = malloc(cap * 3 * sizeof(float));
    ei = malloc(cap * 3 * sizeof(float));
    hits = malloc(cap * sizeof(rad_hit));
    valid = malloc(cap);
    if (d->indirect_at) shade_hits = malloc(cap * sizeof(rad_hit));
    if (!o || !dir || !pos || !nrm || !ed || !ei || !hits || !valid || (d->indirect_at && !shade_hits)) { r = RAD_ERROR_OUT_OF_MEMORY; goto done; }
    /* right = fwd x up: for the Cornell camera (looking +z, right-handed) that is -x, so the
     * red wall at x = 556 appears on the left, as in the photographs. */
    for (y0 = 0; y0 < H && !r; y0 += rows_per_batch) {
        int y1 = y0 + rows_per_batch < H ? y0 + rows_per_batch : H, y, x, s, k;
        size_t m = 0, i, nhit = 0;
        int side = 1;
        while (side * side < spp) side++;
        for (y = y0; y < y1; ++y)
            for (x = 0; x < W; ++x)
                for (s = 0; s < spp; ++s) {
                    /* Stratified jitter inside the pixel (deterministic). */
                    unsigned h = (unsigned)(x * 73856093u) ^ (unsigned)(y * 19349663u) ^ (unsigned)(s * 83492791u);
                    float jx, jy, px, py;
                    h ^= h >> 13; h *= 0x5bd1e995u; h ^= h >> 15;
                    jx = ((s % side) + (float)(h & 0xffff) / 65536.0f) / side;
                    jy = ((s / side) % side + (float)(h >> 16) / 65536.0f) / side;
                    if (spp == 1) jx = jy = 0.5f;
                    px = (2.0f * (x + jx) / W - 1.0f) * tanh_ * ((float)W / H);
                    py = (1.0f - 2.0f * (y + jy) / H) * tanh_;
                    for (k = 0; k < 3; ++k) {
                        o[3 * m + k] = d->camera.eye[k];
                        dir[3 * m + k] = fwd[k] + px * right[k] + py * up[k];
                    }
                    m++;
                }
        if (d->intersect) r = d->intersect(d->intersect_user, m, o, dir, NULL, hits);
        else r = rad_scene_intersect(scene, m, o, dir, NULL, hits);
        if (r) break;
        for (i = 0; i < m; ++i) {
            float tv[9], tn[3];
            valid[i] = 0;
            if (hits[i].triangle == UINT32_MAX) continue;
            rad_scene_get_triangle(scene, hits[i].triangle, tv, tn, NULL);
            for (k = 0; k < 3; ++k) {
                pos[3 * nhit + k] = o[3 * i + k] + hits[i].t * dir[3 * i + k];
                nrm[3 * nhit + k] = tn[k];
            }
            /* Seen from behind: shade the side the camera sees. */
            if (tn[0] * dir[3 * i] + tn[1] * dir[3 * i + 1] + tn[2] * dir[3 * i + 2] > 0.0f) {
                for (k = 0; k < 3; ++k) nrm[3 * nhit + k] = -tn[k];
                valid[i] = 2;
            } else {
                valid[i] = 1;
            }
            if (shade_hits) shade_hits[nhit] = hits[i];
            nhit++;
        }
        memset(ed, 0, nhit * 3 * sizeof(float));
        memset(ei, 0, nhit * 3 * sizeof(float));
        if (d->include_direct && d->direct && nhit)
            r = rad_scene_direct_at(scene, d->direct, nhit, pos, nrm, (uint32_t)y0 + 7u, ed);
        if (!r && d->indirect_at && nhit)
            r = d->indirect_at(d->indirect_user, nhit, shade_hits, pos, nrm, ei);
        else if (!r && d->patch_indirect && nhit)
            r = rad_bake_gather(d->bake, nhit, pos, nrm, d->patch_indirect, ei);
        if (r) break;
        /* Accumulate into pixels. */
        {
            size_t hi = 0;
            i = 0;
            for (y = y0; y < y1; ++y)
                for (x = 0; x < W; ++x) {
                    double acc[3] = {0, 0, 0};
                    for (s = 0; s < spp; ++s, ++i) {
                        rad_material mat;
                        if (!valid[i]) continue;
                        rad_scene_get_triangle(scene, hits[i].triangle, NULL, NULL, &mat);
                        if (d->emission || d->albedo) {
                            uint32_t mi = 0;
                            rad_scene_get_triangle_material(scene, hits[i].triangle, &mi);
                            if (d->emission) memcpy(mat.emission, d->emission + 3 * (size_t)mi, sizeof mat.emission);
                            if (d->albedo) memcpy(mat.albedo, d->albedo + 3 * (size_t)mi, sizeof mat.albedo);
                        }
                        for (k = 0; k < 3; ++k) {
                            double L = mat.albedo[k] / RAD_PI * ((double)ed[3 * hi + k] + ei[3 * hi + k]);
                            if (valid[i] == 1 && (d->include_direct || !d->direct)) L += mat.emission[k];
                            acc[k] += L;
                        }
                        hi++;
                    }
                    for (k = 0; k < 3; ++k) rgb[3 * ((size_t)y * W + x) + k] = (float)(acc[k] / spp);
                }
        }
    }
done:
    free(o); free(dir); free(pos); free(nrm); free(ed); free(ei); free(hits); free(shade_hits); free(valid);
    return r;
}
