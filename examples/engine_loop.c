/* engine_loop.c - an engine's use of rad, with rad.h only, built the way an engine vendors the
 * library (one compiler line, see examples/README.md). It bakes a small room once, then runs a
 * frame loop in which
 *   - a point light moves along a circle under the ceiling,
 *   - the left wall's albedo changes colour over time (rad_albedo: no re-bake),
 *   - a screen on the back wall switches on half way (rad_emitters: no tracing per frame),
 * and each frame writes an image (the output stage: per-pixel irradiance gathered from the
 * patches, as an engine reads a lightmap) and times its stages. At the end it prints the
 * per-frame table: direct, multiply, output, total, median and worst.
 *
 *     engine_loop OUTDIR [FRAMES]      (writes OUTDIR/frame_000.ppm ...)
 */
#define _POSIX_C_SOURCE 200809L
#include "rad.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define W 192
#define H 192
#define PI 3.14159265358979323846

enum { M_WHITE, M_LEFT, M_RIGHT, M_LAMP, M_SCREEN, M_BLOCK, M_COUNT };
static const char *const names[M_COUNT] = {"white", "leftWall", "rightWall", "lamp", "screen", "block"};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* ------------------------------------------------------------ the room: quads of two triangles */
typedef struct mesh {
    float pos[3 * 4 * 64];
    uint32_t idx[6 * 64], mat[2 * 64];
    size_t nv, nt;
} mesh;

/* Quad o, o+u, o+u+v, o+v; the front (lit) side along u x v. */
static void quad(mesh *m, float ox, float oy, float oz, float ux, float uy, float uz, float vx, float vy, float vz,
                 uint32_t material)
{
    float q[12] = {ox, oy, oz, ox + ux, oy + uy, oz + uz, ox + ux + vx, oy + uy + vy, oz + uz + vz, ox + vx, oy + vy, oz + vz};
    uint32_t b = (uint32_t)m->nv;
    memcpy(m->pos + 3 * m->nv, q, sizeof q);
    m->nv += 4;
    m->idx[3 * m->nt] = b;
    m->idx[3 * m->nt + 1] = b + 1;
    m->idx[3 * m->nt + 2] = b + 2;
    m->idx[3 * m->nt + 3] = b;
    m->idx[3 * m->nt + 4] = b + 2;
    m->idx[3 * m->nt + 5] = b + 3;
    m->mat[m->nt] = m->mat[m->nt + 1] = material;
    m->nt += 2;
}

/* A 1 x 1 x 1 room open at z = 1 (the camera's side), a lamp, a screen and a block. */
static void room(mesh *m)
{
    memset(m, 0, sizeof *m);
    quad(m, 0, 0, 0, 0, 0, 1, 1, 0, 0, M_WHITE);          /* floor, up */
    quad(m, 0, 1, 0, 1, 0, 0, 0, 0, 1, M_WHITE);          /* ceiling, down */
    quad(m, 0, 0, 0, 1, 0, 0, 0, 1, 0, M_WHITE);          /* back wall, +z */
    quad(m, 0, 0, 0, 0, 1, 0, 0, 0, 1, M_LEFT);           /* left wall x = 0, +x */
    quad(m, 1, 0, 0, 0, 0, 1, 0, 1, 0, M_RIGHT);          /* right wall x = 1, -x */
    quad(m, 0.4f, 0.999f, 0.4f, 0.2f, 0, 0, 0, 0, 0.2f, M_LAMP); /* lamp, down */
    quad(m, 0.3f, 0.45f, 0.002f, 0.4f, 0, 0, 0, 0.25f, 0, M_SCREEN); /* screen, +z */
    /* a block 0.3 wide on the floor: four sides and the top, facing out */
    quad(m, 0.55f, 0.0f, 0.45f, 0.3f, 0, 0, 0, 0.35f, 0, M_BLOCK);   /* front, +z */
    quad(m, 0.55f, 0.35f, 0.45f, 0.3f, 0, 0, 0, 0, -0.3f, M_BLOCK);  /* top, +y */
    quad(m, 0.55f, 0.0f, 0.15f, 0, 0.35f, 0, 0.3f, 0, 0, M_BLOCK);   /* back, -z */
    quad(m, 0.55f, 0.0f, 0.15f, 0, 0, 0.3f, 0, 0.35f, 0, M_BLOCK);   /* left side, -x */
    quad(m, 0.85f, 0.0f, 0.15f, 0, 0.35f, 0, 0, 0, 0.3f, M_BLOCK);   /* right side, +x */
}

static void write_ppm(const char *path, const float *rgb, float exposure)
{
    FILE *f = fopen(path, "wb");
    size_t i;
    if (!f) return;
    fprintf(f, "P6\n%d %d\n255\n", W, H);
    for (i = 0; i < (size_t)W * H * 3; ++i) {
        double v = rgb[i] * exposure;
        v = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055; /* sRGB */
        fputc(v >= 1.0 ? 255 : v <= 0.0 ? 0 : (int)(v * 255.0 + 0.5), f);
    }
    fclose(f);
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

#define CHECK(call)                                                                                        \
    do {                                                                                                   \
        rad_result r_ = (call);                                                                            \
        if (r_ != RAD_OK) {                                                                                \
            fprintf(stderr, "engine_loop: %s: %s\n", #call, rad_result_string(r_));                       \
            return 1;                                                                                      \
        }                                                                                                  \
    } while (0)

int main(int argc, char **argv)
{
    static mesh m;
    static float org[3 * W * H], dir[3 * W * H], hitp[3 * W * H], hitn[3 * W * H], light[3 * W * H], img[3 * W * H];
    static rad_hit hits[W * H];
    static uint32_t hitmat[W * H];
    rad_material mats[M_COUNT];
    rad_scene_desc sd;
    rad_scene *scene = NULL;
    rad_bake_desc bd;
    rad_bake *bake = NULL;
    rad_bake_info info;
    rad_device_desc dv;
    rad_device *dev = NULL;
    rad_matrix matrix;
    rad_emitters_desc ed;
    rad_emitters *emitters = NULL;
    uint32_t emit_mats[2] = {M_LAMP, M_SCREEN};
    float radiance[6];
    const char *out = argc > 1 ? argv[1] : ".";
    int frames = argc > 2 ? atoi(argv[2]) : 48, f, k;
    double *t_direct, *t_mul, *t_out, *t_total;
    float *direct, *indirect, *total;
    size_t n, i, nhit;
    double t0;
    if (frames < 1 || frames > 1000) frames = 48;

    /* ---------------------------------------------------------- bake once */
    memset(mats, 0, sizeof mats);
    for (k = 0; k < 3; ++k) mats[M_WHITE].albedo[k] = mats[M_BLOCK].albedo[k] = 0.7f;
    mats[M_LEFT].albedo[0] = 0.65f, mats[M_LEFT].albedo[1] = 0.08f, mats[M_LEFT].albedo[2] = 0.06f;
    mats[M_RIGHT].albedo[0] = 0.1f, mats[M_RIGHT].albedo[1] = 0.5f, mats[M_RIGHT].albedo[2] = 0.1f;
    mats[M_LAMP].albedo[0] = mats[M_LAMP].albedo[1] = mats[M_LAMP].albedo[2] = 0.5f;
    mats[M_LAMP].emission[0] = 12.0f, mats[M_LAMP].emission[1] = 10.0f, mats[M_LAMP].emission[2] = 7.0f;
    mats[M_SCREEN].albedo[0] = mats[M_SCREEN].albedo[1] = mats[M_SCREEN].albedo[2] = 0.05f;
    room(&m);
    memset(&sd, 0, sizeof sd);
    sd.positions = m.pos;
    sd.vertex_count = m.nv;
    sd.indices = m.idx;
    sd.triangle_count = m.nt;
    sd.triangle_materials = m.mat;
    sd.materials = mats;
    sd.material_count = M_COUNT;
    sd.material_names = names;
    CHECK(rad_scene_create(&sd, &scene));
    memset(&bd, 0, sizeof bd);
    bd.scene = scene;
    bd.target_patches = 1000;
    t0 = now();
    CHECK(rad_bake_create(&bd, &bake));
    CHECK(rad_bake_get_info(bake, &info));
    n = info.patch_count;
    printf("baked %zu patches in %.2f s\n", n, now() - t0);

    /* the device holds S; the emitters' bases are made once */
    memset(&dv, 0, sizeof dv);
    dv.backend = RAD_BACKEND_CPU;
    CHECK(rad_device_create(&dv, &dev));
    CHECK(rad_bake_get_matrix(bake, RAD_MATRIX_RGB_F32, &matrix));
    CHECK(rad_device_upload_matrix(dev, &matrix));
    memset(&ed, 0, sizeof ed);
    ed.bake = bake;
    ed.materials = emit_mats;
    ed.material_count = 2;
    t0 = now();
    CHECK(rad_emitters_create(&ed, &emitters));
    printf("emitter bases: 2 in %.3f s, %zu bytes\n", now() - t0, rad_emitters_bytes(emitters));

    /* the camera's rays and what they hit do not change: traced once */
    for (i = 0; i < (size_t)W * H; ++i) {
        float x = ((float)(i % W) + 0.5f) / W * 2.0f - 1.0f, y = 1.0f - ((float)(i / W) + 0.5f) / H * 2.0f;
        org[3 * i] = 0.5f, org[3 * i + 1] = 0.5f, org[3 * i + 2] = 2.2f;
        dir[3 * i] = x * 0.42f, dir[3 * i + 1] = y * 0.42f, dir[3 * i + 2] = -1.0f;
    }
    CHECK(rad_scene_intersect(scene, (size_t)W * H, org, dir, NULL, hits));
    for (i = 0, nhit = 0; i < (size_t)W * H; ++i) {
        float v[9], nrm[3];
        if (hits[i].triangle == UINT32_MAX) continue;
        CHECK(rad_scene_get_triangle(scene, hits[i].triangle, v, nrm, NULL));
        CHECK(rad_scene_get_triangle_material(scene, hits[i].triangle, &hitmat[i]));
        for (k = 0; k < 3; ++k) {
            hitp[3 * nhit + k] = org[3 * i + k] + hits[i].t * dir[3 * i + k];
            /* shade the side the camera sees */
            hitn[3 * nhit + k] = nrm[0] * dir[3 * i] + nrm[1] * dir[3 * i + 1] + nrm[2] * dir[3 * i + 2] > 0 ? -nrm[k] : nrm[k];
        }
        nhit++;
    }

    direct = (float *)calloc(3 * n, sizeof(float));
    indirect = (float *)calloc(3 * n, sizeof(float));
    total = (float *)calloc(3 * n, sizeof(float));
    t_direct = (double *)calloc((size_t)frames, sizeof(double));
    t_mul = (double *)calloc((size_t)frames, sizeof(double));
    t_out = (double *)calloc((size_t)frames, sizeof(double));
    t_total = (double *)calloc((size_t)frames, sizeof(double));
    if (!direct || !indirect || !total || !t_direct || !t_mul || !t_out || !t_total) return 1;

    /* ---------------------------------------------------------- the frame loop */
    for (f = 0; f < frames; ++f) {
        double ph = 2.0 * PI * f / frames, s = 0.5 - 0.5 * cos(ph), ta = now(), tb, tc, td;
        rad_light L;
        rad_direct_desc dd;
        rad_albedo_change repaint;
        rad_albedo_desc ad;
        rad_albedo *albedo = NULL;
        float alb[3 * M_COUNT], emi[3 * M_COUNT];
        char path[4096];
        size_t h;
        /* a point light on a circle under the ceiling */
        memset(&L, 0, sizeof L);
        L.type = RAD_LIGHT_POINT;
        L.position[0] = (float)(0.5 + 0.3 * cos(ph)), L.position[1] = 0.85f, L.position[2] = (float)(0.5 + 0.3 * sin(ph));
        L.intensity[0] = 0.5f, L.intensity[1] = 0.45f, L.intensity[2] = 0.4f;
        memset(&dd, 0, sizeof dd);
        dd.lights = &L;
        dd.light_count = 1;
        dd.skip_emitters = 1; /* the emitters come from their bases */
        /* the left wall goes from red to blue and back; the screen is on in the second half */
        repaint.material = M_LEFT;
        repaint.albedo[0] = (float)(0.65 * (1 - s) + 0.05 * s);
        repaint.albedo[1] = (float)(0.08 * (1 - s) + 0.20 * s);
        repaint.albedo[2] = (float)(0.06 * (1 - s) + 0.70 * s);
        memcpy(radiance, mats[M_LAMP].emission, 3 * sizeof(float));
        radiance[3] = radiance[4] = radiance[5] = 0.0f;
        if (f >= frames / 2) radiance[3] = 2.0f, radiance[4] = 4.0f, radiance[5] = 9.0f;

        /* direct light: the moving light traced, the emitters from their bases */
        CHECK(rad_bake_direct(bake, &dd, direct));
        CHECK(rad_emitters_apply(emitters, radiance, 6, direct, 3 * n, 1));
        tb = now();
        /* multiply on the device, then the repaint's low-rank correction */
        CHECK(rad_device_relight(dev, direct, 3 * n, indirect, 3 * n));
        memset(&ad, 0, sizeof ad);
        ad.bake = bake;
        ad.changes = &repaint;
        ad.change_count = 1;
        CHECK(rad_albedo_create(&ad, &albedo));
        CHECK(rad_albedo_apply(albedo, direct, 3 * n, indirect, 3 * n));
        rad_albedo_destroy(albedo);
        tc = now();
        /* output stage: irradiance at every visible point from the patches, then radiance */
        for (i = 0; i < 3 * n; ++i) total[i] = direct[i] + indirect[i];
        CHECK(rad_bake_gather(bake, nhit, hitp, hitn, total, light));
        for (k = 0; k < M_COUNT; ++k)
            for (h = 0; h < 3; ++h) {
                alb[3 * k + h] = mats[k].albedo[h];
                emi[3 * k + h] = 0.0f;
            }
        memcpy(alb + 3 * M_LEFT, repaint.albedo, sizeof repaint.albedo);
        memcpy(emi + 3 * M_LAMP, radiance, 3 * sizeof(float));
        memcpy(emi + 3 * M_SCREEN, radiance + 3, 3 * sizeof(float));
        for (i = 0, h = 0; i < (size_t)W * H; ++i) {
            if (hits[i].triangle == UINT32_MAX) {
                img[3 * i] = img[3 * i + 1] = img[3 * i + 2] = 0.0f;
                continue;
            }
            for (k = 0; k < 3; ++k)
                img[3 * i + k] = (float)(alb[3 * hitmat[i] + k] / PI * light[3 * h + k]) + emi[3 * hitmat[i] + k];
            h++;
        }
        td = now();
        snprintf(path, sizeof path, "%s/frame_%03d.ppm", out, f);
        write_ppm(path, img, 0.35f);
        t_direct[f] = tb - ta;
        t_mul[f] = tc - tb;
        t_out[f] = td - tc;
        t_total[f] = td - ta;
    }

    /* ---------------------------------------------------------- the frame budget */
    {
        double *cols[4] = {t_direct, t_mul, t_out, t_total};
        const char *hdr[4] = {"direct", "multiply + albedo", "output", "total"};
        printf("\n%d frames of %zu patches, %dx%d output (%zu visible points), ms per frame:\n", frames, n, W, H, nhit);
        printf("| stage | median | worst |\n|---|---|---|\n");
        for (k = 0; k < 4; ++k) {
            double worst;
            qsort(cols[k], (size_t)frames, sizeof(double), cmp);
            worst = cols[k][frames - 1];
            printf("| %s | %.3f | %.3f |\n", hdr[k], 1e3 * cols[k][frames / 2], 1e3 * worst);
        }
    }
    free(direct);
    free(indirect);
    free(total);
    free(t_direct);
    free(t_mul);
    free(t_out);
    free(t_total);
    rad_emitters_destroy(emitters);
    rad_device_destroy(dev);
    rad_bake_destroy(bake);
    rad_scene_destroy(scene);
    return 0;
}
