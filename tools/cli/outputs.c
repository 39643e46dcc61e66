/* outputs.c - the files the commands write: images (.png, .hdr), ray-traced renders of the
 * mesh, and the per-patch CSV. */
#include "cli.h"
#include "image.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rad_cli_write_image(const char *path, int w, int h, const float *rgb, float exposure)
{
    rad_result r;
    if (rad_cli_ends_with(path, ".hdr")) r = rad_image_write_hdr(path, w, h, rgb);
    else if (rad_cli_ends_with(path, ".png")) {
        if (!(exposure > 0.0f)) exposure = rad_image_auto_exposure(w, h, rgb);
        r = rad_image_write_png(path, w, h, rgb, exposure);
    } else {
        return rad_cli_fail("%s: image must end in .png or .hdr", path);
    }
    if (r) return rad_cli_fail("%s: %s (%s)", path, rad_result_string(r), rad_image_last_error());
    return 0;
}

int rad_cli_render_run(rad_render_desc *rd, const rad_camera *cam, int w, int h, int spp, rad_cli_rays *cr,
                       float **out, double *secs)
{
    rad_result r;
    double t = rad_cli_now();
    float *rgb = calloc((size_t)w * h * 3, sizeof(float));
    if (!rgb) return rad_cli_fail("out of memory for a %dx%d image", w, h);
    rd->camera = *cam;
    rd->width = w;
    rd->height = h;
    rd->spp = spp;
#ifdef RAD_HAVE_EMBREE
    if (cr && cr->use_embree) {
        rd->intersect = rad_cli_embree_intersect;
        rd->intersect_user = cr->embree;
    }
#else
    (void)cr;
#endif
    r = rad_render(rd, rgb);
    if (r) {
        free(rgb);
        return rad_cli_fail("render: %s", rad_result_string(r));
    }
    *secs = rad_cli_now() - t;
    *out = rgb;
    return 0;
}

int rad_cli_render_image(const rad_bake *bake, const rad_direct_desc *dd, const float *indirect,
                         const rad_camera *cam, int w, int h, int spp, rad_cli_rays *cr, int include_direct,
                         const float *emission, const float *albedo, float **out, double *secs)
{
    rad_render_desc rd;
    memset(&rd, 0, sizeof rd);
    rd.bake = bake;
    rd.direct = dd;
    rd.patch_indirect = indirect;
    rd.include_direct = include_direct;
    rd.emission = emission;
    rd.albedo = albedo;
    return rad_cli_render_run(&rd, cam, w, h, spp, cr, out, secs);
}

int rad_cli_write_patch_csv(const char *path, const rad_bake *bake, const float *direct, const float *indirect)
{
    size_t n, i;
    rad_patch *p;
    FILE *f;
    char tmp[4096];
    if (rad_bake_get_patches(bake, NULL, 0, &n)) return rad_cli_fail("patches");
    p = calloc(n ? n : 1, sizeof *p);
    if (!p) return rad_cli_fail("out of memory");
    rad_bake_get_patches(bake, p, n, &n);
    if (strlen(path) + 8 > sizeof tmp) {
        free(p);
        return rad_cli_fail("%s: path too long", path);
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    f = fopen(tmp, "w");
    if (!f) {
        free(p);
        return rad_cli_fail("%s: cannot write: %s", path, strerror(errno));
    }
    fprintf(f, "patch,x,y,z,nx,ny,nz,area,direct_r,direct_g,direct_b,indirect_r,indirect_g,indirect_b\n");
    for (i = 0; i < n; ++i)
        fprintf(f, "%lu,%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", (unsigned long)i,
                p[i].position[0], p[i].position[1], p[i].position[2], p[i].normal[0], p[i].normal[1],
                p[i].normal[2], p[i].area, direct[3 * i], direct[3 * i + 1], direct[3 * i + 2],
                indirect[3 * i], indirect[3 * i + 1], indirect[3 * i + 2]);
    free(p);
    if (fclose(f) != 0 || rename(tmp, path) != 0) {
        remove(tmp);
        return rad_cli_fail("%s: write failed", path);
    }
    return 0;
}
