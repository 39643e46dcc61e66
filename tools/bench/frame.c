/* frame.c - the whole frame (issue 14 section 3): what a relit frame costs besides the multiply.
 *
 * One frame, as an engine runs it when a light moves:
 *   direct     rad_bake_direct: direct irradiance on every patch (shadow rays to the lights,
 *              or stratified samples of the scene's emitters), Embree visibility when built;
 *   upload     rad_device_upload_vector(direct);
 *   multiply   rad_device_multiply: indirect = S direct (BC1 S, or float S);
 *   read back  rad_device_read_back(indirect);
 *   output     rad_bake_gather of direct + indirect at the mesh's vertices (area-weighted
 *              vertex normals): the per-vertex light a renderer draws with;
 * and, timed in the same frame but outside its total, the same gather at the points of one
 * 256 x 256 lightmap (65536 points spread over the surfaces by area), and with --frame-transfer
 * the output transfer's product (rad_output_transfer, built once per case at its own points:
 * issue 12 section 2, docs/output-transfer.md). The float-blas frame
 * does the multiply with OpenBLAS sgemv on the host arrays (no upload, no read back).
 *
 * The frames of one case and the CPU backend are timed round-robin (BC1, float, float-blas
 * frames in a shuffled order every round), like the relight rows; other backends run their
 * frames one matrix after the other on one device. Each row keeps the median, min and max of
 * every stage and of the per-frame total. After timing, every row's last frame is checked
 * against the same frame computed separately: S direct in double (rad_matrix_multiply_reference,
 * of the very matrix the row multiplied), plus direct, gathered at the same points. */
#include "compare.h"
#include "bench_int.h"
#include "blas.h"
#include "cliargs.h"
#include "sceneio.h"
#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FRAME_LIGHTMAP_SIDE 256
#define FRAME_MAX_LIGHTS 16

const char *const bench_frame_stage_names[FRAME_STAGES] = {"direct", "upload", "multiply", "read_back", "output",
                                                           "lightmap", "direct_cached", "transfer", "direct_map", "total"};

typedef struct frame_case {
    bench_case bc;
    double bake_s;
    int bake_cached;
} frame_case;

struct bench_frames {
    frame_case cases[BENCH_MAX_CASES];
    int ncases;
    bench_frame_row *rows;
    size_t nrows, cap;
};

/* What every frame of a case shares: the bake, the light, the receivers. */
typedef struct frame_scene {
    rad_bake *bake;
    uint32_t n;
    rad_direct_desc dd;
    rad_direct_desc dd_map;  /* dd with --shadows map (shadows == RAYS: not timed) */
    rad_light lights[FRAME_MAX_LIGHTS];
    char lights_text[96];
    char visibility[16];
#ifdef RAD_HAVE_EMBREE
    rad_embree *embree;
#endif
    float *vpos, *vnrm;     /* vertices with a normal: 3 floats each */
    uint32_t nv;
    float *lpos, *lnrm;     /* lightmap points */
    uint32_t nl;
    float *tpos, *tnrm;     /* --frame-transfer: its receivers */
    uint32_t ntr;
    rad_output_transfer *transfer;
    rad_output_transfer_info tinfo;
    double transfer_create_s;
} frame_scene;

/* One way to run the frame: a matrix on a device, or OpenBLAS. */
typedef struct frame_slot {
    const char *matrix;
    rad_matrix m;
    rad_device *dev;
    bench_blas *blas;
    float *direct, *indirect, *sum, *outv, *outl, *dcached, *outt, *dmap;
    rad_direct_cache *cache; /* shadows kept between this slot's frames */
    double t[FRAME_STAGES][BENCH_MAX_REPEAT];
    int nt, failed;
    char reason[256], device[128];
} frame_slot;

/* ------------------------------------------------------------ the cases and their bakes */

static frame_case *frame_add_case(bench_ctx *cx, const char *scene, uint32_t n_target)
{
    struct bench_frames *fs = cx->frames;
    frame_case *fc;
    bench_case *bc;
    if (fs->ncases >= BENCH_MAX_CASES) return NULL;
    fc = &fs->cases[fs->ncases++];
    memset(fc, 0, sizeof *fc);
    bc = &fc->bc;
    bc->n_target = n_target;
    bench_sfmt(bc->scene, sizeof bc->scene, "%s", scene);
    if (!strcmp(scene, "cornell")) {
        strcpy(bc->arg, "cornell");
    } else {
        bench_sfmt(bc->arg, sizeof bc->arg, "%s/%s/%s.obj", cx->scenes_dir, scene, scene);
        if (!bench_dir_exists(cx->scenes_dir) || !bench_file_exists(bc->arg)) {
            bc->skip = 1;
            bench_sfmt(bc->reason, sizeof bc->reason, "scene not found: %s (set RAD_SCENES to the scenes folder)", bc->arg);
        }
    }
    return fc;
}

int bench_frame_prepare(bench_ctx *cx)
{
    int s, k;
    if (cx->o.nframe_sizes <= 0 || cx->o.nframe_scenes <= 0) return 0;
    cx->frames = (struct bench_frames *)calloc(1, sizeof *cx->frames);
    if (!cx->frames) return bench_fail("out of memory");
    for (s = 0; s < cx->o.nframe_scenes; ++s)
        for (k = 0; k < cx->o.nframe_sizes; ++k) {
            frame_case *fc = frame_add_case(cx, cx->o.frame_scenes[s], cx->o.frame_sizes[k]);
            int nc = cx->ncosts;
            bench_cost *cost;
            if (!fc || fc->bc.skip) continue;
            /* the same voxel size, bake and cache file as a relight case of this scene and size */
            if (bench_prepare_case(cx, &fc->bc) != 0) return 1;
            cost = cx->ncosts > nc ? &cx->costs[cx->ncosts - 1] : NULL;
            if (cost) {
                fc->bake_s = cost->t_total;
                fc->bake_cached = cost->cached;
                /* the bake-cost table lists the relight cases; a frame case already there is not repeated */
                {
                    int i, dup = 0;
                    for (i = 0; i < nc; ++i) dup |= !strcmp(cx->costs[i].scene, cost->scene) && cx->costs[i].n_target == cost->n_target;
                    if (dup) cx->ncosts--;
                }
            } else {
                fc->bake_s = NAN;
            }
        }
    return 0;
}

/* ------------------------------------------------------------ lights and receivers */

/* The --light lines of scenes/lights/NAME.txt (the project's lights of its real scenes). */
static int read_scene_lights(const char *scene, rad_light *lights, int max)
{
    char path[256], line[512];
    FILE *f;
    int n = 0;
    bench_sfmt(path, sizeof path, "scenes/lights/%s.txt", scene);
    f = fopen(path, "r");
    if (!f) return 0;
    while (n < max && fgets(line, sizeof line, f)) {
        char *p = line, *e;
        while (*p == ' ' || *p == '\t') p++;
        if (strncmp(p, "--light", 7) != 0) continue;
        p += 7;
        while (*p == ' ' || *p == '\t' || *p == '=') p++;
        for (e = p + strlen(p); e > p && (e[-1] == '\n' || e[-1] == '\r' || e[-1] == ' '); --e) e[-1] = 0;
        if (rad_cli_parse_light(p, &lights[n])) n++;
    }
    fclose(f);
    return n;
}

static void frame_lights(frame_scene *fsc, const bench_case *bc)
{
    rad_scene_info si;
    int nl;
    memset(&fsc->dd, 0, sizeof fsc->dd);
    rad_scene_get_info(rad_bake_scene(fsc->bake), &si);
    if (si.emissive_triangles > 0) {
        bench_sfmt(fsc->lights_text, sizeof fsc->lights_text, "its emitters (%lu triangles, 16 samples each)",
                   (unsigned long)si.emissive_triangles);
    } else if ((nl = read_scene_lights(bc->scene, fsc->lights, FRAME_MAX_LIGHTS)) > 0) {
        fsc->dd.lights = fsc->lights;
        fsc->dd.light_count = (size_t)nl;
        fsc->dd.skip_emitters = 1;
        bench_sfmt(fsc->lights_text, sizeof fsc->lights_text, "%d light%s of scenes/lights/%s.txt", nl, nl == 1 ? "" : "s",
                   bc->scene);
    } else if (!strcmp(bc->scene, "sibenik")) {
        /* the same two nave lamps, when the bench runs outside the repository's root */
        int k;
        memset(fsc->lights, 0, 2 * sizeof fsc->lights[0]);
        for (k = 0; k < 2; ++k) {
            fsc->lights[k].type = RAD_LIGHT_POINT;
            fsc->lights[k].position[0] = k ? 3.0f : -4.0f;
            fsc->lights[k].position[1] = -5.5f;
            fsc->lights[k].intensity[0] = 60.0f;
            fsc->lights[k].intensity[1] = 51.0f;
            fsc->lights[k].intensity[2] = 36.0f;
        }
        fsc->dd.lights = fsc->lights;
        fsc->dd.light_count = 2;
        fsc->dd.skip_emitters = 1;
        bench_sfmt(fsc->lights_text, sizeof fsc->lights_text, "its 2 nave lamps (docs/scenes.md)");
    } else {
        fsc->lights_text[0] = 0; /* no light: the case is skipped */
    }
    strcpy(fsc->visibility, "bvh");
    fsc->dd.visibility = RAD_VISIBILITY_BVH;
#ifdef RAD_HAVE_EMBREE
    if (rad_embree_create(rad_bake_scene(fsc->bake), &fsc->embree) == RAD_OK) {
        fsc->dd.visibility = RAD_VISIBILITY_CUSTOM;
        fsc->dd.custom_visibility = rad_embree_visibility(fsc->embree);
        strcpy(fsc->visibility, "embree");
    }
#endif
}

/* The mesh's vertices with area-weighted normals (a renderer's smooth normals for a mesh that
 * has none), dropping vertices no triangle with area uses. 0 or -1 (message in err). */
static int frame_vertices(frame_scene *fsc, const bench_case *bc, char *err, size_t esize)
{
    rad_cli_scene cs;
    rad_hooks plain;
    double *acc;
    size_t v, t;
    uint32_t k = 0;
    memset(&plain, 0, sizeof plain);
    if (rad_cli_scene_load(bc->arg, &plain, &cs, err, esize) != RAD_OK) return -1;
    acc = (double *)calloc(cs.obj.vertex_count * 3 + 1, sizeof(double));
    fsc->vpos = (float *)malloc((cs.obj.vertex_count * 3 + 1) * sizeof(float));
    fsc->vnrm = (float *)malloc((cs.obj.vertex_count * 3 + 1) * sizeof(float));
    if (!acc || !fsc->vpos || !fsc->vnrm) {
        free(acc);
        rad_cli_scene_free(&cs);
        bench_sfmt(err, esize, "out of memory");
        return -1;
    }
    for (t = 0; t < cs.obj.triangle_count; ++t) {
        const uint32_t *ix = cs.obj.indices + 3 * t;
        const float *a = cs.obj.positions + 3 * (size_t)ix[0], *b = cs.obj.positions + 3 * (size_t)ix[1],
                    *c = cs.obj.positions + 3 * (size_t)ix[2];
        double e1[3], e2[3], nn[3];
        int q, m;
        for (q = 0; q < 3; ++q) e1[q] = (double)b[q] - a[q], e2[q] = (double)c[q] - a[q];
        nn[0] = e1[1] * e2[2] - e1[2] * e2[1]; /* |cross| = 2 area: area weighting for free */
        nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
        nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (m = 0; m < 3; ++m)
            for (q = 0; q < 3; ++q) acc[3 * (size_t)ix[m] + q] += nn[q];
    }
    for (v = 0; v < cs.obj.vertex_count; ++v) {
        const double *a = acc + 3 * v;
        double len = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        int q;
        if (!(len > 0)) continue;
        for (q = 0; q < 3; ++q) {
            fsc->vpos[3 * (size_t)k + q] = cs.obj.positions[3 * v + q];
            fsc->vnrm[3 * (size_t)k + q] = (float)(a[q] / len);
        }
        k++;
    }
    fsc->nv = k;
    free(acc);
    rad_cli_scene_free(&cs);
    return 0;
}

/* FRAME_LIGHTMAP_SIDE^2 points on the scene's triangles, as many per triangle as its share of
 * the area (cumulative rounding), uniform inside it, with its geometric normal: the texel
 * centres of one lightmap, without building a chart layout. Deterministic. */
static int frame_points(const frame_scene *fsc, uint32_t want, uint32_t seed, float **out_pos, float **out_nrm,
                        uint32_t *out_count)
{
    const rad_scene *sc = rad_bake_scene(fsc->bake);
    rad_scene_info si;
    uint32_t k = 0;
    size_t t;
    double cum = 0.0;
    float *lpos, *lnrm;
    rad_scene_get_info(sc, &si);
    lpos = *out_pos = (float *)malloc((size_t)want * 3 * sizeof(float));
    lnrm = *out_nrm = (float *)malloc((size_t)want * 3 * sizeof(float));
    if (!lpos || !lnrm || !(si.total_area > 0)) return -1;
    for (t = 0; t < si.triangle_count && k < want; ++t) {
        float v[9], nrm[3];
        rad_material mat;
        double e1[3], e2[3], cr[3], area;
        uint32_t upto;
        int q;
        if (rad_scene_get_triangle(sc, (uint32_t)t, v, nrm, &mat) != RAD_OK) continue;
        for (q = 0; q < 3; ++q) e1[q] = (double)v[3 + q] - v[q], e2[q] = (double)v[6 + q] - v[q];
        cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
        cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
        cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
        area = 0.5 * sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        cum += area;
        upto = (uint32_t)floor(cum / si.total_area * want + 0.5);
        if (upto > want) upto = want;
        for (; k < upto; ++k) {
            double r1 = (bench_lcg_next(&seed) + 0.5) / 16777216.0, r2 = (bench_lcg_next(&seed) + 0.5) / 16777216.0;
            double su = sqrt(r1), b0 = 1.0 - su, b1 = su * (1.0 - r2), b2 = su * r2;
            for (q = 0; q < 3; ++q) {
                lpos[3 * (size_t)k + q] = (float)(b0 * v[q] + b1 * v[3 + q] + b2 * v[6 + q]);
                lnrm[3 * (size_t)k + q] = nrm[q];
            }
        }
    }
    *out_count = k;
    return k > 0 ? 0 : -1;
}

static int frame_lightmap(frame_scene *fsc)
{
    return frame_points(fsc, FRAME_LIGHTMAP_SIDE * FRAME_LIGHTMAP_SIDE, 777u, &fsc->lpos, &fsc->lnrm, &fsc->nl);
}

/* --frame-transfer: the receivers (other points than the lightmap's: another seed) and the
 * transfer, built once per case; its creation time is reported, not part of any frame. */
static int frame_transfer(bench_ctx *cx, frame_scene *fsc)
{
    rad_output_transfer_desc od;
    double t0;
    rad_result r;
    if (frame_points(fsc, cx->o.frame_transfer_points, 4099u, &fsc->tpos, &fsc->tnrm, &fsc->ntr)) return -1;
    memset(&od, 0, sizeof od);
    od.bake = fsc->bake;
    od.positions = fsc->tpos;
    od.normals = fsc->tnrm;
    od.count = fsc->ntr;
    od.gather = cx->o.frame_transfer_rays == UINT32_MAX ? RAD_OUTPUT_GATHER_INTERP : RAD_OUTPUT_GATHER_FINAL;
    od.rays = od.gather ? 0u : cx->o.frame_transfer_rays;
    od.seed = 1;
    od.prune = cx->o.frame_transfer_prune;
    od.format = cx->o.frame_transfer_format;
    t0 = bench_now_s();
    if ((r = rad_output_transfer_create(&od, &fsc->transfer)) != RAD_OK) return -1;
    fsc->transfer_create_s = bench_now_s() - t0;
    rad_output_transfer_get_info(fsc->transfer, &fsc->tinfo);
    return 0;
}

static void frame_scene_free(frame_scene *fsc)
{
#ifdef RAD_HAVE_EMBREE
    rad_embree_destroy(fsc->embree);
#endif
    free(fsc->vpos);
    free(fsc->vnrm);
    free(fsc->lpos);
    free(fsc->lnrm);
    free(fsc->tpos);
    free(fsc->tnrm);
    rad_output_transfer_destroy(fsc->transfer);
    rad_bake_destroy(fsc->bake);
    memset(fsc, 0, sizeof *fsc);
}

/* ------------------------------------------------------------ rows */

static bench_frame_row *frame_new_row(bench_ctx *cx, const frame_case *fc, int backend, const char *matrix)
{
    struct bench_frames *fs = cx->frames;
    bench_frame_row *r;
    int k;
    if (fs->nrows == fs->cap) {
        size_t cap = fs->cap ? 2 * fs->cap : 32;
        bench_frame_row *nr = (bench_frame_row *)realloc(fs->rows, cap * sizeof *nr);
        if (!nr) return NULL;
        fs->rows = nr;
        fs->cap = cap;
    }
    r = &fs->rows[fs->nrows++];
    memset(r, 0, sizeof *r);
    bench_sfmt(r->scene, sizeof r->scene, "%s", fc->bc.scene);
    r->n = fc->bc.n;
    r->n_target = fc->bc.n_target;
    bench_sfmt(r->backend, sizeof r->backend, "%s", backend < 0 ? "-" : rad_backend_name(backend));
    r->matrix = matrix;
    for (k = 0; k < FRAME_STAGES; ++k) r->ms[k] = r->ms_min[k] = r->ms_max[k] = NAN;
    r->matrix_bytes = r->bytes_read = NAN;
    r->rel_error_output = r->rel_error_lightmap = r->rel_error_vs_float = r->out_mean = r->rel_error_direct_map = NAN;
    r->bake_s = fc->bake_s;
    r->bake_cached = fc->bake_cached;
    return r;
}

static void frame_skip(bench_ctx *cx, const frame_case *fc, int backend, const char *matrix, const char *reason)
{
    bench_frame_row *r = frame_new_row(cx, fc, backend, matrix);
    if (!r) return;
    r->skipped = 1;
    bench_sfmt(r->reason, sizeof r->reason, "%s", reason);
}


static void stats_of(const double *t, int n, double *med, double *mn, double *mx)
{
    double tmp[BENCH_MAX_REPEAT];
    int i;
    *med = *mn = *mx = NAN;
    if (n <= 0) return;
    for (i = 0; i < n; ++i) tmp[i] = t[i];
    qsort(tmp, (size_t)n, sizeof(double), bench_cmp_double);
    *med = (n % 2 ? tmp[n / 2] : 0.5 * (tmp[n / 2 - 1] + tmp[n / 2])) * 1e3;
    *mn = tmp[0] * 1e3;
    *mx = tmp[n - 1] * 1e3;
}

/* The reference of a slot's last frame: gather(direct + S direct) with S direct in double. */
typedef struct frame_ref {
    float *v, *l;  /* at the vertices, at the lightmap points */
} frame_ref;

static int frame_reference(const frame_scene *fsc, const rad_matrix *m, const float *direct, frame_ref *out)
{
    size_t n3 = (size_t)fsc->n * 3, i;
    double *y = (double *)malloc(n3 * sizeof(double));
    float *sum = (float *)malloc(n3 * sizeof(float));
    int rc = -1;
    out->v = (float *)malloc(((size_t)fsc->nv * 3 + 1) * sizeof(float));
    out->l = (float *)malloc(((size_t)fsc->nl * 3 + 1) * sizeof(float));
    if (y && sum && out->v && out->l && rad_matrix_multiply_reference(m, direct, y) == RAD_OK) {
        for (i = 0; i < n3; ++i) sum[i] = (float)((double)direct[i] + y[i]);
        if (rad_bake_gather(fsc->bake, fsc->nv, fsc->vpos, fsc->vnrm, sum, out->v) == RAD_OK &&
            rad_bake_gather(fsc->bake, fsc->nl, fsc->lpos, fsc->lnrm, sum, out->l) == RAD_OK)
            rc = 0;
    }
    free(y);
    free(sum);
    return rc;
}

static void frame_ref_free(frame_ref *r)
{
    free(r->v);
    free(r->l);
    r->v = r->l = NULL;
}

static void frame_emit(bench_ctx *cx, const frame_case *fc, const frame_scene *fsc, int backend, frame_slot *s,
                       const frame_ref *ref, const frame_ref *float_ref)
{
    bench_frame_row *r = frame_new_row(cx, fc, backend, s->matrix);
    int k;
    if (!r) return;
    bench_sfmt(r->device, sizeof r->device, "%s", s->device);
    bench_sfmt(r->lights, sizeof r->lights, "%s", fsc->lights_text);
    bench_sfmt(r->visibility, sizeof r->visibility, "%s", fsc->visibility);
    r->vertices = fsc->nv;
    r->lightmap_points = fsc->nl;
    if (fsc->transfer) {
        r->transfer_receivers = fsc->ntr;
        r->transfer_rays = fsc->tinfo.rays;
        r->transfer_nonzeros = (double)fsc->tinfo.nonzeros;
        r->transfer_bytes = (double)fsc->tinfo.bytes;
        r->transfer_create_s = fsc->transfer_create_s;
    }
    if (s->failed || s->nt == 0) {
        r->skipped = 1;
        bench_sfmt(r->reason, sizeof r->reason, "%s", s->failed ? s->reason : "not timed");
        return;
    }
    r->repeat = s->nt;
    for (k = 0; k < FRAME_STAGES; ++k)
        if (!(s->blas && (k == FRAME_UPLOAD || k == FRAME_READ_BACK)) && !(k == FRAME_TRANSFER && !fsc->transfer) &&
            !(k == FRAME_DIRECT_MAP && fsc->dd_map.shadows != RAD_SHADOWS_MAP))
            stats_of(s->t[k], s->nt, &r->ms[k], &r->ms_min[k], &r->ms_max[k]);
    if (fsc->dd_map.shadows == RAD_SHADOWS_MAP)
        r->rel_error_direct_map = rad_compare_rel_rms(s->dmap, s->direct, (size_t)fsc->n * 3);
    if (s->m.kind == RAD_MATRIX_BC1) {
        r->matrix_bytes = (double)s->m.block_bytes + (double)s->m.outlier_count * sizeof(rad_outlier) +
                          (double)s->m.n * (4.0 + (s->m.row_scale ? 12.0 : 0.0));
        r->bytes_read = r->matrix_bytes;
    } else {
        r->matrix_bytes = r->bytes_read = 12.0 * (double)s->m.n * s->m.n;
    }
    if (ref && ref->v) {
        double sum = 0;
        size_t i;
        r->rel_error_output = rad_compare_rel_rms(s->outv, ref->v, (size_t)fsc->nv * 3);
        r->rel_error_lightmap = rad_compare_rel_rms(s->outl, ref->l, (size_t)fsc->nl * 3);
        for (i = 0; i < (size_t)fsc->nv * 3; ++i) sum += s->outv[i];
        r->out_mean = fsc->nv ? sum / (3.0 * fsc->nv) : NAN;
    }
    if (float_ref && float_ref->v) r->rel_error_vs_float = rad_compare_rel_rms(s->outv, float_ref->v, (size_t)fsc->nv * 3);
}

/* ------------------------------------------------------------ one frame */

static int frame_slot_alloc(frame_slot *s, const frame_scene *fsc)
{
    size_t n3 = (size_t)fsc->n * 3;
    s->direct = (float *)calloc(n3, sizeof(float));
    s->indirect = (float *)calloc(n3, sizeof(float));
    s->sum = (float *)calloc(n3, sizeof(float));
    s->outv = (float *)calloc((size_t)fsc->nv * 3 + 1, sizeof(float));
    s->outl = (float *)calloc((size_t)fsc->nl * 3 + 1, sizeof(float));
    s->dcached = (float *)calloc(n3, sizeof(float));
    s->outt = (float *)calloc((size_t)fsc->ntr * 3 + 1, sizeof(float));
    s->dmap = (float *)calloc(n3, sizeof(float));
    if (s->outt && s->direct && s->dcached && rad_direct_cache_create(fsc->bake, &s->cache) != RAD_OK) s->cache = NULL;
    if (s->direct && s->indirect && s->sum && s->outv && s->outl && s->dcached && s->dmap && s->cache) return 1;
    s->failed = 1;
    bench_sfmt(s->reason, sizeof s->reason, "out of memory");
    return 0;
}

static void frame_slot_release(frame_slot *s)
{
    free(s->direct);
    free(s->indirect);
    free(s->sum);
    free(s->outv);
    free(s->outl);
    free(s->dcached);
    free(s->outt);
    s->outt = NULL;
    free(s->dmap);
    rad_direct_cache_destroy(s->cache);
    s->cache = NULL;
    s->direct = s->indirect = s->sum = s->outv = s->outl = s->dcached = s->dmap = NULL;
    bench_blas_destroy(s->blas);
    s->blas = NULL;
}

static void frame_slot_fail(bench_ctx *cx, frame_slot *s, const char *what, rad_result r)
{
    s->failed = 1;
    bench_sfmt(s->reason, sizeof s->reason, "%s: %s%s%s", what, rad_result_string(r), cx->log.last[0] ? " - " : "", cx->log.last);
}

/* Puts the slot's matrix on dev (or sets up OpenBLAS). 1 ok, 0 failed (reason set). */
static int frame_slot_open(bench_ctx *cx, frame_slot *s, rad_device *dev, const float *x)
{
    rad_device_info info;
    rad_result r;
    cx->log.last[0] = 0;
    if (s->failed) return 0;
    if (!strcmp(s->matrix, "float-blas")) {
        s->blas = bench_blas_create(&s->m, cx->threads, x, s->reason, sizeof s->reason);
        if (!s->blas) {
            s->failed = 1;
            return 0;
        }
        bench_sfmt(s->device, sizeof s->device, "%s", bench_blas_desc(s->blas));
        return 1;
    }
    s->dev = dev;
    if ((r = rad_device_upload_matrix(dev, &s->m)) != RAD_OK) {
        frame_slot_fail(cx, s, "upload", r);
        return 0;
    }
    if (rad_device_get_info(dev, &info) == RAD_OK) bench_sfmt(s->device, sizeof s->device, "%s", info.name);
    return 1;
}

/* One frame; its stage times go to slot entry `at` (at < 0: a warm-up, not kept). */
static int frame_once(bench_ctx *cx, const frame_scene *fsc, frame_slot *s, int at)
{
    size_t n3 = (size_t)fsc->n * 3, i;
    double t[FRAME_STAGES + 1], t0;
    rad_result r;
    cx->log.last[0] = 0;
    t0 = bench_now_s();
    if ((r = rad_bake_direct(fsc->bake, &fsc->dd, s->direct)) != RAD_OK) {
        frame_slot_fail(cx, s, "direct light", r);
        return 0;
    }
    t[0] = bench_now_s();
    if (s->blas) {
        t[1] = t[0];
        bench_blas_relight(s->blas, s->direct, s->indirect);
        t[2] = t[3] = bench_now_s();
    } else {
        if ((r = rad_device_upload_vector(s->dev, s->direct, n3)) != RAD_OK) {
            frame_slot_fail(cx, s, "upload vector", r);
            return 0;
        }
        t[1] = bench_now_s();
        if ((r = rad_device_multiply(s->dev)) != RAD_OK) {
            frame_slot_fail(cx, s, "multiply", r);
            return 0;
        }
        t[2] = bench_now_s();
        if ((r = rad_device_read_back(s->dev, s->indirect, n3)) != RAD_OK) {
            frame_slot_fail(cx, s, "read back", r);
            return 0;
        }
        t[3] = bench_now_s();
    }
    for (i = 0; i < n3; ++i) s->sum[i] = s->direct[i] + s->indirect[i];
    if ((r = rad_bake_gather(fsc->bake, fsc->nv, fsc->vpos, fsc->vnrm, s->sum, s->outv)) != RAD_OK) {
        frame_slot_fail(cx, s, "gather (vertices)", r);
        return 0;
    }
    t[4] = bench_now_s();
    if ((r = rad_bake_gather(fsc->bake, fsc->nl, fsc->lpos, fsc->lnrm, s->sum, s->outl)) != RAD_OK) {
        frame_slot_fail(cx, s, "gather (lightmap)", r);
        return 0;
    }
    t[5] = bench_now_s();
    /* the same direct light with the shadows of the previous frame (the lights did not move) */
    if ((r = rad_bake_direct_cached(fsc->bake, &fsc->dd, s->cache, s->dcached)) != RAD_OK) {
        frame_slot_fail(cx, s, "direct light (cached shadows)", r);
        return 0;
    }
    t[6] = bench_now_s();
    if (fsc->transfer &&
        (r = rad_output_transfer_evaluate(fsc->transfer, s->sum, n3, s->outt, (size_t)fsc->ntr * 3)) != RAD_OK) {
        frame_slot_fail(cx, s, "output transfer", r);
        return 0;
    }
    t[7] = bench_now_s();
    /* the same direct light with shadow maps (the lights moved: every map rasterised again) */
    if (fsc->dd_map.shadows == RAD_SHADOWS_MAP && (r = rad_bake_direct(fsc->bake, &fsc->dd_map, s->dmap)) != RAD_OK) {
        frame_slot_fail(cx, s, "direct light (shadow maps)", r);
        return 0;
    }
    t[8] = bench_now_s();
    if (at >= 0) {
        s->t[FRAME_DIRECT][at] = t[0] - t0;
        s->t[FRAME_UPLOAD][at] = t[1] - t[0];
        s->t[FRAME_MULTIPLY][at] = t[2] - t[1];
        s->t[FRAME_READ_BACK][at] = t[3] - t[2];
        s->t[FRAME_OUTPUT][at] = t[4] - t[3];
        s->t[FRAME_LIGHTMAP][at] = t[5] - t[4];
        s->t[FRAME_DIRECT_CACHED][at] = t[6] - t[5];
        s->t[FRAME_TRANSFER][at] = t[7] - t[6];
        s->t[FRAME_DIRECT_MAP][at] = t[8] - t[7];
        s->t[FRAME_TOTAL][at] = t[4] - t0;
    }
    return 1;
}

/* ------------------------------------------------------------ a case on every backend */

static void frame_time_backend(bench_ctx *cx, const frame_case *fc, const frame_scene *fsc, int backend, frame_slot *slots,
                               int ns, const float *direct, const frame_ref *refs, const frame_ref *float_ref)
{
    rad_device_desc dd;
    rad_device *devs[3] = {NULL, NULL, NULL};
    int i, r, rounds = (int)cx->o.repeat;
    uint32_t seed = 4242u;
    double round_s = 0.0;
    memset(&dd, 0, sizeof dd);
    dd.backend = backend;
    dd.hooks = cx->hooks;
    for (i = 0; i < ns; ++i) {
        slots[i].nt = 0;
        frame_slot_alloc(&slots[i], fsc);
    }
    if (backend == RAD_BACKEND_CPU) {
        /* one device per matrix, all open, frames round-robin */
        for (i = 0; i < ns; ++i) {
            frame_slot *s = &slots[i];
            rad_result res = RAD_OK;
            double t0;
            if (s->failed) continue;
            if (strcmp(s->matrix, "float-blas")) {
                cx->log.last[0] = 0;
                res = rad_device_create(&dd, &devs[i]);
                if (res) {
                    frame_slot_fail(cx, s, "device", res);
                    continue;
                }
            }
            if (!frame_slot_open(cx, s, devs[i], direct)) continue;
            t0 = bench_now_s();
            if (frame_once(cx, fsc, s, -1) && frame_once(cx, fsc, s, -1)) round_s += 0.5 * (bench_now_s() - t0);
        }
        rounds = bench_rounds(cx, rounds, round_s);
        for (r = 0; r < rounds; ++r) {
            int order[3], k;
            for (k = 0; k < ns; ++k) order[k] = k;
            for (k = ns - 1; k > 0; --k) {
                int j = (int)(bench_lcg_next(&seed) % (uint32_t)(k + 1)), t = order[k];
                order[k] = order[j];
                order[j] = t;
            }
            for (k = 0; k < ns; ++k) {
                frame_slot *s = &slots[order[k]];
                if (!s->failed && frame_once(cx, fsc, s, s->nt)) s->nt++;
            }
        }
    } else {
        /* one device, the matrices one after the other, each with its own warm-up */
        rad_result res;
        cx->log.last[0] = 0;
        res = rad_device_create(&dd, &devs[0]);
        for (i = 0; i < ns; ++i) {
            frame_slot *s = &slots[i];
            double t0, dt;
            int reps = rounds;
            if (res) {
                frame_slot_fail(cx, s, "device", res);
                continue;
            }
            if (bench_over_budget(cx)) {
                s->failed = 1;
                bench_sfmt(s->reason, sizeof s->reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
                continue;
            }
            if (!frame_slot_open(cx, s, devs[0], NULL)) continue;
            t0 = bench_now_s();
            if (!frame_once(cx, fsc, s, -1)) continue;
            dt = bench_now_s() - t0;
            if (dt * reps > cx->o.group_s / ns) reps = (int)(cx->o.group_s / ns / dt);
            if (reps < 3) reps = 3;
            for (r = 0; r < reps && r < BENCH_MAX_REPEAT && frame_once(cx, fsc, s, s->nt); ++r) s->nt++;
        }
    }
    for (i = 0; i < ns; ++i) {
        const frame_ref *ref = !strcmp(slots[i].matrix, "bc1") ? &refs[0] : &refs[1];
        frame_emit(cx, fc, fsc, backend, &slots[i], ref, float_ref);
        frame_slot_release(&slots[i]);
    }
    for (i = 0; i < 3; ++i) rad_device_destroy(devs[i]);
}

static int frame_run_case(bench_ctx *cx, frame_case *fc, const int *backends, int nbk)
{
    bench_case *bc = &fc->bc;
    frame_scene fsc;
    bench_setting sets[BENCH_MAX_SETTINGS];
    bench_bc1 bc1;
    rad_matrix sm;
    frame_ref refs[2];
    float *direct = NULL;
    char err[512];
    int b, rc = 0, blas = bench_blas_wanted(cx, NULL, 0);
    rad_result r;
    double t0 = bench_now_s();
    memset(&fsc, 0, sizeof fsc);
    memset(&sm, 0, sizeof sm);
    memset(&bc1, 0, sizeof bc1);
    memset(refs, 0, sizeof refs);
    if (bc->skip) {
        bench_note(cx->o.quiet, "frame %s %u: SKIPPED: %s", bc->scene, bc->n_target, bc->reason);
        frame_skip(cx, fc, -1, "bc1", bc->reason);
        frame_skip(cx, fc, -1, "float", bc->reason);
        if (blas) frame_skip(cx, fc, -1, "float-blas", bc->reason);
        return 0;
    }
    if ((r = rad_bake_load(bc->radb, &cx->hooks, &fsc.bake)) != RAD_OK) return bench_fail("%s: %s", bc->radb, rad_result_string(r));
    {
        rad_bake_info info;
        rad_bake_get_info(fsc.bake, &info);
        bc->n = fsc.n = info.patch_count;
    }
    bench_note(cx->o.quiet, "frame %s n=%u: loaded the bake in %.1f s", bc->scene, bc->n, bench_now_s() - t0);
    frame_lights(&fsc, bc);
    fsc.dd_map = fsc.dd;
    fsc.dd_map.shadows = cx->o.frame_shadows.shadows;
    fsc.dd_map.shadow_map_size = cx->o.frame_shadows.shadow_map_size;
    fsc.dd_map.shadow_map_filter = cx->o.frame_shadows.shadow_map_filter;
    if (!fsc.lights_text[0] || frame_vertices(&fsc, bc, err, sizeof err) || frame_lightmap(&fsc) ||
        rad_bake_get_matrix(fsc.bake, RAD_MATRIX_RGB_F32, &sm) != RAD_OK ||
        (cx->o.frame_transfer_rays && frame_transfer(cx, &fsc))) {
        const char *why = !fsc.lights_text[0] ? "no emitters and no scenes/lights file: nothing lights the frame"
                        : fsc.vpos && fsc.nv == 0 ? "the mesh has no vertex with a normal"
                        : !fsc.vpos ? err : !fsc.nl ? "no lightmap points"
                        : sm.kind != RAD_MATRIX_RGB_F32 ? "the bake holds no float S" : "output transfer failed";
        frame_skip(cx, fc, -1, "bc1", why);
        frame_skip(cx, fc, -1, "float", why);
        goto done;
    }
    bench_settings(0, cx->o.quick, bc->n, sets);
    bench_load_bc1_setting(cx, bc, fsc.bake, NULL, &sets[0], &bc1);
    /* the references, from one direct-light pass (the frames recompute it every time: the
     * same deterministic result) */
    direct = (float *)calloc((size_t)bc->n * 3, sizeof(float));
    if (!direct || rad_bake_direct(fsc.bake, &fsc.dd, direct) != RAD_OK) {
        rc = bench_fail("frame %s n=%u: direct light failed", bc->scene, bc->n);
        goto done;
    }
    if ((bc1.ok && frame_reference(&fsc, &bc1.m, direct, &refs[0])) || frame_reference(&fsc, &sm, direct, &refs[1])) {
        rc = bench_fail("frame %s n=%u: reference frame failed", bc->scene, bc->n);
        goto done;
    }
    bench_note(cx->o.quiet, "frame %s n=%u: %s, %s shadow rays, %u vertices, %u lightmap points", bc->scene, bc->n,
               fsc.lights_text, fsc.visibility, fsc.nv, fsc.nl);
    if (fsc.transfer)
        bench_note(cx->o.quiet, "frame %s n=%u: output transfer: %u receivers x %u rays in %.1f s, %.1f non-zeros and %.0f bytes per receiver",
                   bc->scene, bc->n, fsc.ntr, fsc.tinfo.rays, fsc.transfer_create_s, (double)fsc.tinfo.nonzeros / fsc.ntr,
                   fsc.tinfo.bytes_per_receiver);
    for (b = 0; b < nbk; ++b) {
        frame_slot slots[3];
        int backend = backends[b], ns = 0, i;
        memset(slots, 0, sizeof slots);
        slots[ns].matrix = "bc1";
        if (bc1.ok) slots[ns].m = bc1.m;
        else {
            slots[ns].failed = 1;
            bench_sfmt(slots[ns].reason, sizeof slots[ns].reason, "%s", bc1.reason);
        }
        ns++;
        slots[ns].matrix = "float";
        slots[ns++].m = sm;
        if (backend == RAD_BACKEND_CPU && blas) {
            slots[ns].matrix = "float-blas";
            slots[ns++].m = sm;
        }
        if (!rad_backend_compiled(backend) || (backend != RAD_BACKEND_CPU && bench_over_budget(cx))) {
            for (i = 0; i < ns; ++i)
                if (!rad_backend_compiled(backend))
                    frame_skip(cx, fc, backend, slots[i].matrix, "backend not compiled into this build");
                else
                    frame_skip(cx, fc, backend, slots[i].matrix, "time budget (--budget) used up");
            continue;
        }
        bench_note(cx->o.quiet, "frame %s n=%u: timing %d frames on %s", bc->scene, bc->n, ns, rad_backend_name(backend));
        frame_time_backend(cx, fc, &fsc, backend, slots, ns, direct, refs, &refs[1]);
    }
done:
    free(direct);
    frame_ref_free(&refs[0]);
    frame_ref_free(&refs[1]);
    bench_bc1_free(&bc1);
    frame_scene_free(&fsc);
    return rc;
}

int bench_frame_run(bench_ctx *cx, const int *backends, int nbk)
{
    int i;
    if (!cx->frames) return 0;
    for (i = 0; i < cx->frames->ncases; ++i)
        if (frame_run_case(cx, &cx->frames->cases[i], backends, nbk) != 0) return 1;
    return 0;
}

void bench_frame_free(bench_ctx *cx)
{
    if (!cx->frames) return;
    free(cx->frames->rows);
    free(cx->frames);
    cx->frames = NULL;
}

size_t bench_frame_count(const bench_ctx *cx)
{
    return cx->frames ? cx->frames->nrows : 0;
}

const bench_frame_row *bench_frame_get(const bench_ctx *cx, size_t i)
{
    return cx->frames && i < cx->frames->nrows ? &cx->frames->rows[i] : NULL;
}
