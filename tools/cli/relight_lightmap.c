/* relight_lightmap.c - `rad relight --lightmap OUT`: the lightmap receiver of rad.h
 * (rad_lightmap_*) on a loaded bake: the bake's UVs (kept from the OBJ's vt), an OBJ's vt
 * (--lightmap-uvs) or an automatic atlas of its scene, the irradiance at the
 * texels from the relit patches, the .hdr/.png, and `--render lightmap`, the ray-traced image
 * that reads the light from the atlas at each hit instead of gathering it per pixel. */
#include "relight_lightmap.h"
#include "cliargs.h"
#include "sceneio.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rad_cli_lightmap_arg(rad_cli_lightmap *l, int argc, char **argv, int *i)
{
    const char *a = argv[*i], *v = *i + 1 < argc ? argv[*i + 1] : NULL;
    if (strcmp(a, "--lightmap") == 0) {
        if (!v || (!rad_cli_ends_with(v, ".png") && !rad_cli_ends_with(v, ".hdr"))) {
            rad_cli_usage("relight", "--lightmap needs a .png or .hdr path");
            return -1;
        }
        l->out = v;
    } else if (strcmp(a, "--lightmap-direct") == 0) {
        l->direct = 1;
        return 1;
    } else if (strcmp(a, "--lightmap-size") == 0) {
        if (!rad_cli_parse_u32(v, 8, 16384, &l->size)) {
            rad_cli_usage("relight", "--lightmap-size needs 8..16384");
            return -1;
        }
    } else if (strcmp(a, "--lightmap-texel") == 0) {
        if (!rad_cli_parse_float(v, &l->texel) || !(l->texel > 0.0f)) {
            rad_cli_usage("relight", "--lightmap-texel needs a positive size in scene units");
            return -1;
        }
    } else if (strcmp(a, "--lightmap-uvs") == 0) {
        if (!v) {
            rad_cli_usage("relight", "--lightmap-uvs needs the OBJ file whose vt are the lightmap UVs");
            return -1;
        }
        l->uvs = v;
    } else if (strcmp(a, "--lightmap-atlas") == 0) {
        l->force_atlas = 1;
        return 1;
    } else if (strcmp(a, "--lightmap-gather") == 0) {
        if (!v || (strcmp(v, "interp") != 0 && strcmp(v, "final") != 0)) {
            rad_cli_usage("relight", "--lightmap-gather must be interp or final");
            return -1;
        }
        l->final_gather = strcmp(v, "final") == 0;
    } else if (strcmp(a, "--lightmap-rays") == 0) {
        if (!rad_cli_parse_u32(v, 1, 65536, &l->rays)) {
            rad_cli_usage("relight", "--lightmap-rays needs 1..65536");
            return -1;
        }
    } else {
        return 0;
    }
    (*i)++;
    return 1;
}

int rad_cli_lightmap_check(const rad_cli_lightmap *l, int nimages, int indirect_only, int direct_only)
{
    int opts = l->direct || l->size || l->texel > 0.0f || l->final_gather || l->rays || l->uvs || l->force_atlas;
    if (opts && !l->out && !l->render)
        return rad_cli_usage("relight", "--lightmap-* options need --lightmap OUT or --render lightmap");
    if (l->size && l->texel > 0.0f) return rad_cli_usage("relight", "--lightmap-size and --lightmap-texel exclude each other");
    if (l->uvs && l->texel > 0.0f)
        return rad_cli_usage("relight", "--lightmap-uvs and --lightmap-texel exclude each other (the UVs fix the layout)");
    if (l->uvs && l->force_atlas) return rad_cli_usage("relight", "--lightmap-uvs and --lightmap-atlas exclude each other");
    if (l->render && !nimages) return rad_cli_usage("relight", "--render lightmap needs --image");
    if (l->render && direct_only) return rad_cli_usage("relight", "--render lightmap with --direct-only: no light comes from the atlas");
    if (l->render && l->direct && indirect_only)
        return rad_cli_usage("relight", "--render lightmap --lightmap-direct with --indirect-only: the atlas holds the direct light");
    return 0;
}

typedef struct rad_cli_lm_uvs {
    rad_cli_scene cs;   /* the OBJ (its uvs) */
    const float *uvs;
    size_t uv_count;
    uint32_t *indices;  /* 3 per kept triangle of the bake's scene */
    size_t triangles;
} rad_cli_lm_uvs;

static void rad_cli_lightmap_uvs_free(rad_cli_lm_uvs *u)
{
    free(u->indices);
    rad_cli_scene_free(&u->cs);
    memset(u, 0, sizeof *u);
}

/* The OBJ's vt per kept triangle of the bake's scene. The .radb keeps only the kept triangles
 * (identity source mapping), so the OBJ is loaded as `rad bake` loads it and its kept triangles
 * are mapped to their OBJ triangles; they must be the bake's, corner for corner. */
static int rad_cli_lightmap_uvs(const char *path, const rad_scene *bs, rad_cli_lm_uvs *u)
{
    char err[512];
    rad_scene_info bi, oi;
    rad_result r;
    uint32_t t;
    memset(u, 0, sizeof *u);
    err[0] = 0;
    r = rad_cli_scene_load(path, NULL, &u->cs, err, sizeof err);
    if (r) return rad_cli_fail("--lightmap-uvs: %s", err[0] ? err : rad_result_string(r));
    rad_scene_get_info(bs, &bi);
    rad_scene_get_info(u->cs.scene, &oi);
    if (bi.triangle_count != oi.triangle_count) {
        rad_cli_lightmap_uvs_free(u);
        return rad_cli_fail("--lightmap-uvs %s: %zu triangles kept, the bake has %zu: not the OBJ it was made from", path,
                            oi.triangle_count, bi.triangle_count);
    }
    if (!u->cs.obj.uv_count) {
        rad_cli_lightmap_uvs_free(u);
        return rad_cli_fail("--lightmap-uvs %s: the OBJ has no vt (leave --lightmap-uvs out for an automatic atlas)", path);
    }
    u->indices = malloc(3 * bi.triangle_count * sizeof(uint32_t));
    if (!u->indices) {
        rad_cli_lightmap_uvs_free(u);
        return rad_cli_fail("out of memory");
    }
    for (t = 0; t < (uint32_t)bi.triangle_count; ++t) {
        float vb[9], vo[9];
        uint32_t src = 0, k;
        rad_scene_get_triangle(bs, t, vb, NULL, NULL);
        rad_scene_get_triangle(u->cs.scene, t, vo, NULL, NULL);
        rad_scene_get_triangle_source(u->cs.scene, t, &src);
        for (k = 0; k < 9; ++k)
            if (vb[k] != vo[k]) {
                rad_cli_lightmap_uvs_free(u);
                return rad_cli_fail("--lightmap-uvs %s: triangle %u differs from the bake's: not the OBJ it was made from", path,
                                    (unsigned)src + 1u);
            }
        for (k = 0; k < 3; ++k) {
            uint32_t ui = u->cs.obj.uv_indices[3 * (size_t)src + k];
            const float *uv;
            if (ui == UINT32_MAX) {
                rad_cli_lightmap_uvs_free(u);
                return rad_cli_fail("--lightmap-uvs %s: triangle %u (in file order) has a corner without vt: every face needs "
                                    "lightmap UVs", path, (unsigned)src + 1u);
            }
            uv = u->cs.obj.uvs + 2 * (size_t)ui;
            if (!(uv[0] >= -1e-4f && uv[0] <= 1.0001f && uv[1] >= -1e-4f && uv[1] <= 1.0001f)) {
                double uu = uv[0], vv = uv[1]; /* uv dies with u */
                rad_cli_lightmap_uvs_free(u);
                return rad_cli_fail("--lightmap-uvs %s: vt %u (%g %g) of triangle %u is outside [0,1]: tiling texture "
                                    "coordinates are not lightmap UVs", path, (unsigned)ui + 1u, uu, vv, (unsigned)src + 1u);
            }
            u->indices[3 * (size_t)t + k] = ui;
        }
    }
    u->uvs = u->cs.obj.uvs;
    u->uv_count = u->cs.obj.uv_count;
    u->triangles = bi.triangle_count;
    return 0;
}

int rad_cli_lightmap_make(rad_cli_lightmap *l, const rad_bake *bake, const rad_direct_desc *dd, const float *patch_direct,
                          const float *patch_indirect, const float *albedo, float exposure)
{
    rad_lightmap_desc ld;
    rad_lightmap_eval_desc ed;
    rad_bake_info bi;
    rad_result r;
    rad_cli_lm_uvs uvi;
    float *sum = NULL;
    size_t n3, ntex, k;
    double t = rad_cli_now();
    rad_bake_get_info(bake, &bi);
    n3 = 3 * (size_t)bi.patch_count;
    memset(&ld, 0, sizeof ld);
    ld.scene = rad_bake_scene(bake);
    ld.texel_size = l->texel;
    ld.size = l->size;
    ld.force_atlas = l->force_atlas;
    if (!l->uvs && !l->force_atlas && l->texel > 0.0f) {
        rad_scene_info si;
        rad_scene_get_info(ld.scene, &si);
        if (si.has_uvs)
            return rad_cli_fail("--lightmap-texel: the bake's lightmap UVs fix the layout (add --lightmap-atlas for an "
                                "automatic atlas at that texel size)");
    }
    if (l->uvs) {
        if (rad_cli_lightmap_uvs(l->uvs, ld.scene, &uvi)) return 1;
        ld.uvs = uvi.uvs;
        ld.uv_count = uvi.uv_count;
        ld.uv_indices = uvi.indices;
        ld.uv_triangle_count = uvi.triangles;
    }
    r = rad_lightmap_create(&ld, &l->lm);
    if (l->uvs) rad_cli_lightmap_uvs_free(&uvi);
    if (r == RAD_ERROR_LIMIT)
        return rad_cli_fail("--lightmap: the charts do not fit (%s): a larger --lightmap-size or --lightmap-texel", rad_result_string(r));
    if (r) return rad_cli_fail("--lightmap: %s", rad_result_string(r));
    rad_lightmap_get_info(l->lm, &l->info);
    l->t_create = rad_cli_now() - t;
    ntex = (size_t)l->info.width * l->info.height;
    l->atlas = malloc(3 * ntex * sizeof(float));
    if (!l->atlas) return rad_cli_fail("out of memory for a %ux%u lightmap", l->info.width, l->info.height);
    t = rad_cli_now();
    memset(&ed, 0, sizeof ed);
    ed.patch_values = patch_indirect;
    ed.patch_values_count = n3;
    if (l->final_gather) {
        /* the final gather takes the light the surfaces reflect: direct + indirect */
        sum = malloc(n3 * sizeof(float));
        if (!sum) return rad_cli_fail("out of memory");
        for (k = 0; k < n3; ++k) sum[k] = patch_direct[k] + patch_indirect[k];
        ed.patch_values = sum;
        ed.gather = RAD_LIGHTMAP_GATHER_FINAL;
        ed.final_gather.rays = l->rays ? l->rays : 256u;
        ed.final_gather.albedo = albedo;
    }
    if (l->direct) ed.direct = dd;
    ed.seed = 5u;
    r = rad_lightmap_evaluate(l->lm, bake, &ed, l->atlas, 3 * ntex);
    free(sum);
    if (r) return rad_cli_fail("--lightmap: %s", rad_result_string(r));
    l->t_evaluate = rad_cli_now() - t;
    if (l->out) {
        t = rad_cli_now();
        if (rad_cli_write_image(l->out, (int)l->info.width, (int)l->info.height, l->atlas, exposure)) return 1;
        l->written = 1;
        l->t_write = rad_cli_now() - t;
    }
    return 0;
}

typedef struct rad_cli_lightmap_ctx {
    rad_cli_lightmap *l;
    const rad_bake *bake;
    const float *patch_indirect;
    const rad_direct_desc *dd; /* non-NULL: the atlas holds the direct light */
    uint32_t calls;
} rad_cli_lightmap_ctx;

/* rad_render_desc.indirect_at: front hits fetch the atlas; hits seen from behind (the atlas holds
 * the front side) gather per point as the plain render does. */
static rad_result rad_cli_lightmap_at(void *user, size_t count, const rad_hit *hits, const float *pos, const float *nrm,
                                      float *out)
{
    rad_cli_lightmap_ctx *c = (rad_cli_lightmap_ctx *)user;
    const rad_scene *sc = rad_bake_scene(c->bake);
    size_t i, nb = 0, ntex = (size_t)c->l->info.width * c->l->info.height;
    uint32_t *tri = malloc(count * sizeof(uint32_t));
    float *bar = malloc(count * 2 * sizeof(float)), *bp = malloc(count * 3 * sizeof(float));
    float *bn = malloc(count * 3 * sizeof(float)), *be = malloc(count * 3 * sizeof(float));
    float *bd = malloc(count * 3 * sizeof(float));
    size_t *bi = malloc(count * sizeof(size_t));
    rad_result r = RAD_OK;
    if (!tri || !bar || !bp || !bn || !be || !bd || !bi) r = RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; !r && i < count; ++i) {
        float tv[9], tn[3];
        tri[i] = hits[i].triangle;
        bar[2 * i] = hits[i].u;
        bar[2 * i + 1] = hits[i].v;
        rad_scene_get_triangle(sc, hits[i].triangle, tv, tn, NULL);
        if (tn[0] * nrm[3 * i] + tn[1] * nrm[3 * i + 1] + tn[2] * nrm[3 * i + 2] < 0.0f) {
            memcpy(bp + 3 * nb, pos + 3 * i, 3 * sizeof(float));
            memcpy(bn + 3 * nb, nrm + 3 * i, 3 * sizeof(float));
            bi[nb++] = i;
        }
    }
    if (!r) r = rad_lightmap_sample(c->l->lm, c->l->atlas, 3 * ntex, count, tri, bar, out);
    if (!r && nb) {
        memset(bd, 0, nb * 3 * sizeof(float));
        r = rad_bake_gather(c->bake, nb, bp, bn, c->patch_indirect, be);
        if (!r && c->dd) r = rad_scene_direct_at(sc, c->dd, nb, bp, bn, 91u + c->calls, bd);
        for (i = 0; !r && i < nb; ++i) {
            int k;
            for (k = 0; k < 3; ++k) out[3 * bi[i] + (size_t)k] = be[3 * i + (size_t)k] + bd[3 * i + (size_t)k];
        }
        c->l->fallback_points += nb;
    }
    c->calls++;
    free(tri);
    free(bar);
    free(bp);
    free(bn);
    free(be);
    free(bd);
    free(bi);
    return r;
}

int rad_cli_lightmap_render(rad_cli_lightmap *l, const rad_bake *bake, const rad_direct_desc *dd,
                            const float *patch_indirect, const rad_camera *cam, int w, int h, int spp, rad_cli_rays *cr,
                            int include_direct, const float *emission, const float *albedo, float **out, double *secs)
{
    rad_render_desc rd;
    rad_cli_lightmap_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    ctx.l = l;
    ctx.bake = bake;
    ctx.patch_indirect = patch_indirect;
    ctx.dd = l->direct ? dd : NULL;
    memset(&rd, 0, sizeof rd);
    rd.bake = bake;
    /* with the direct light in the atlas nothing is traced per pixel (emitters still show) */
    rd.direct = l->direct ? NULL : dd;
    rd.include_direct = l->direct ? 0 : include_direct;
    rd.patch_indirect = patch_indirect;
    rd.indirect_at = rad_cli_lightmap_at;
    rd.indirect_user = &ctx;
    rd.emission = emission;
    rd.albedo = albedo;
    return rad_cli_render_run(&rd, cam, w, h, spp, cr, out, secs);
}

void rad_cli_lightmap_json(const rad_cli_lightmap *l)
{
    if (!l->lm) return;
    printf(",\"lightmap\":{\"path\":");
    if (l->out) rad_cli_json_string(l->out);
    else printf("null");
    printf(",\"uvs\":");
    if (l->uvs) rad_cli_json_string(l->uvs);
    else printf("null");
    printf(",\"uv_source\":\"%s\"", l->info.uv_source == RAD_LIGHTMAP_UVS_DESC    ? "obj"
                                   : l->info.uv_source == RAD_LIGHTMAP_UVS_SCENE ? "bake"
                                                                                 : "atlas");
    printf(",\"width\":%u,\"height\":%u,\"texel\":%.9g,\"charts\":%u,\"texels_covered\":%llu,\"bytes\":%llu,"
           "\"gather\":\"%s\",\"direct\":%s,\"seconds\":%.6f,\"create_s\":%.6f,\"evaluate_s\":%.6f,\"render\":%s,"
           "\"render_fallback_points\":%llu}",
           l->info.width, l->info.height, l->info.texel_size, l->info.charts, (unsigned long long)l->info.texels_covered,
           (unsigned long long)l->info.bytes, l->final_gather ? "final" : "interp", l->direct ? "true" : "false",
           l->t_create + l->t_evaluate + l->t_write, l->t_create, l->t_evaluate, l->render ? "true" : "false",
           (unsigned long long)l->fallback_points);
}

void rad_cli_lightmap_print(const rad_cli_lightmap *l)
{
    if (!l->lm) return;
    if (l->info.uv_source != RAD_LIGHTMAP_UVS_ATLAS)
        printf("lightmap %s: %ux%u texels from the vt of %s, %.1f %% covered, %s%s, %.3fs\n", l->out ? l->out : "(render only)",
               l->info.width, l->info.height, l->uvs ? l->uvs : "the bake's scene", 100.0 * (double)l->info.texels_covered / ((double)l->info.width * l->info.height),
               l->direct ? "direct + indirect" : "indirect", l->final_gather ? " (final gather)" : "",
               l->t_create + l->t_evaluate + l->t_write);
    else
        printf("lightmap %s: %ux%u texels of %.4g scene units, %u charts, %.1f %% covered, %s%s, %.3fs\n",
               l->out ? l->out : "(render only)", l->info.width, l->info.height, l->info.texel_size, l->info.charts,
               100.0 * (double)l->info.texels_covered / ((double)l->info.width * l->info.height),
               l->direct ? "direct + indirect" : "indirect", l->final_gather ? " (final gather)" : "",
               l->t_create + l->t_evaluate + l->t_write);
}

void rad_cli_lightmap_free(rad_cli_lightmap *l)
{
    rad_lightmap_destroy(l->lm);
    free(l->atlas);
    l->lm = NULL;
    l->atlas = NULL;
}
