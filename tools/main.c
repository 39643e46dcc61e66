/* main.c - the `rad` command-line tool.
 * Exit status: 0 success, 1 error (one line on stderr), 2 bad usage. */
#include "bench.h"
#include "cliargs.h"
#ifdef RAD_WITH_GL
#include "gl/rad_gl.h"
#endif
#include "compare.h"
#include "image.h"
#include "obj.h"
#include "rad.h"
#include "reference.h"
#include "render.h"
#include "sceneio.h"
#include "scenegen.h"
#include "target.h"
#include "threads.h"
#ifdef RAD_HAVE_EMBREE
#include "rad_embree.h"
#endif

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define EXIT_USAGE 2
#define MAX_LIGHTS 64

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int fail(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad: error: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    return 1;
}

static int usage_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad %s: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (see 'rad %s --help')\n", cmd);
    return EXIT_USAGE;
}

/* ------------------------------------------------------------ argument helpers */
static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

static int wants_help(int argc, char **argv)
{
    int i;
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) return 1;
    return 0;
}

/* ------------------------------------------------------------ progress and stage timing */
typedef struct stage_clock {
    const char *names[8];
    double start[8], seconds[8];
    int count;
    int bar;            /* draw a progress bar on stderr */
    double t0, last_draw;
} stage_clock;

static int stage_index(stage_clock *sc, const char *stage)
{
    int i;
    for (i = 0; i < sc->count; ++i)
        if (strcmp(sc->names[i], stage) == 0) return i;
    return -1;
}

static int on_progress(const char *stage, double fraction, void *user)
{
    stage_clock *sc = (stage_clock *)user;
    double t = now_s();
    int i = stage_index(sc, stage);
    if (i < 0 && sc->count < 8) {
        /* A new stage ends the previous one. */
        if (sc->count > 0) sc->seconds[sc->count - 1] = t - sc->start[sc->count - 1];
        i = sc->count++;
        sc->names[i] = stage;
        sc->start[i] = t;
    }
    if (i >= 0) sc->seconds[i] = t - sc->start[i];
    if (sc->bar && (t - sc->last_draw > 0.1 || fraction >= 1.0) && t - sc->t0 > 1.0) {
        int w = 30, k, fill = (int)(fraction * w + 0.5);
        double el = t - sc->start[i >= 0 ? i : 0];
        double eta = fraction > 0.01 ? el * (1.0 - fraction) / fraction : 0.0;
        fprintf(stderr, "\r%-13s [", stage);
        for (k = 0; k < w; ++k) fputc(k < fill ? '#' : '.', stderr);
        fprintf(stderr, "] %3.0f%%  ETA %5.1fs ", 100.0 * fraction, eta);
        fflush(stderr);
        sc->last_draw = t;
    }
    return 0;
}

static double stage_seconds(const stage_clock *sc, const char *stage)
{
    int i;
    for (i = 0; i < sc->count; ++i)
        if (strcmp(sc->names[i], stage) == 0) return sc->seconds[i];
    return 0.0;
}

/* ------------------------------------------------------------ visibility choice */
static int visibility_from_name(const char *s)
{
    if (strcmp(s, "voxel") == 0) return RAD_VISIBILITY_VOXEL;
    if (strcmp(s, "bvh") == 0) return RAD_VISIBILITY_BVH;
    if (strcmp(s, "none") == 0) return RAD_VISIBILITY_NONE;
    if (strcmp(s, "embree") == 0) return RAD_VISIBILITY_CUSTOM;
    return -1;
}

static const char *default_visibility(void)
{
#ifdef RAD_HAVE_EMBREE
    return "embree";
#else
    return "bvh";
#endif
}

typedef struct cli_rays {
#ifdef RAD_HAVE_EMBREE
    rad_embree *embree;
#endif
    int use_embree;
} cli_rays;

/* Sets up Embree for a scene when asked for. */
static int rays_open(cli_rays *cr, const rad_scene *scene, int want_embree, rad_visibility_callback *vis)
{
    memset(cr, 0, sizeof *cr);
    if (!want_embree) return 0;
#ifdef RAD_HAVE_EMBREE
    {
        rad_result r = rad_embree_create(scene, &cr->embree);
        if (r) return fail("embree: %s", rad_result_string(r));
        cr->use_embree = 1;
        if (vis) *vis = rad_embree_visibility(cr->embree);
        return 0;
    }
#else
    (void)scene;
    (void)vis;
    return fail("--visibility embree: this build has no Embree (install libembree-dev and rebuild, or use bvh|voxel)");
#endif
}

static void rays_close(cli_rays *cr)
{
#ifdef RAD_HAVE_EMBREE
    rad_embree_destroy(cr->embree);
#endif
    memset(cr, 0, sizeof *cr);
}

#ifdef RAD_HAVE_EMBREE
static rad_result embree_intersect_cb(void *user, size_t count, const float *o, const float *d,
                                      const float *tmax, rad_hit *hits)
{
    return rad_embree_intersect((rad_embree *)user, count, o, d, tmax, hits);
}
#endif

/* ------------------------------------------------------------ shared relight pieces */
typedef struct relight_result {
    uint32_t n;
    float *direct, *indirect;
    double t_direct, t_upload, t_multiply_median, t_multiply_min, t_multiply_max, t_render;
    int backend;
    int matrix_kind;
    char device[128]; /* rad_device_info.name, JSON-safe */
    rad_device *dev;  /* kept for the GL frame (shadow maps, raster image) */
} relight_result;

static const char *matrix_name(int kind)
{
    switch (kind) {
    case RAD_MATRIX_RGB_F32: return "float";
    case RAD_MATRIX_FORM_FACTORS_F32: return "naive";
    case RAD_MATRIX_BC1: return "bc1";
    default: return "none";
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void relight_result_free(relight_result *rr);

static int compute_relight_impl(const rad_bake *bake, const rad_direct_desc *dd, int backend, int matrix_kind,
                                uint32_t naive_k, int repeat, int direct_gl, const rad_hooks *hooks, relight_result *rr)
{
    rad_device_desc dev_desc;
    rad_device *dev = NULL;
    rad_matrix m;
    rad_bake_info info;
    rad_result r;
    double t, times[1000];
    int i;
    rad_bake_get_info(bake, &info);
    memset(rr, 0, sizeof *rr);
    rr->n = info.patch_count;
    rr->direct = calloc((size_t)rr->n * 3, sizeof(float));
    rr->indirect = calloc((size_t)rr->n * 3, sizeof(float));
    if (!rr->direct || !rr->indirect) return fail("out of memory");
    memset(&dev_desc, 0, sizeof dev_desc);
    dev_desc.backend = backend;
    dev_desc.hooks = *hooks;
    r = rad_device_create(&dev_desc, &dev);
    if (r) return fail("backend '%s': %s", rad_backend_name(backend), rad_result_string(r));
    rr->dev = dev;
    rr->backend = rad_device_backend(dev);
    t = now_s();
    if (direct_gl) {
#ifdef RAD_WITH_GL
        /* The paper's frame: lights through GL shadow maps; emitters do not change with the
         * lights, so their part comes from the CPU path (rad_gl.h). */
        rad_direct_desc emit = *dd;
        float *e = calloc((size_t)rr->n * 3, sizeof(float));
        size_t k;
        if (!e) return fail("out of memory");
        emit.lights = NULL;
        emit.light_count = 0;
        r = rad_gl_direct(dev, bake, dd, rr->direct);
        if (!r && !dd->skip_emitters) r = rad_bake_direct(bake, &emit, e);
        for (k = 0; !r && k < (size_t)rr->n * 3; ++k) rr->direct[k] += e[k];
        free(e);
#else
        r = RAD_ERROR_UNAVAILABLE;
#endif
    } else {
        r = rad_bake_direct(bake, dd, rr->direct);
    }
    if (r) return fail("direct light%s: %s", direct_gl ? " (GL shadow maps)" : "", rad_result_string(r));
    rr->t_direct = now_s() - t;
    {
        rad_device_info di;
        size_t k;
        if (rad_device_get_info(dev, &di) == RAD_OK) {
            for (k = 0; di.name[k] && k + 1 < sizeof rr->device; ++k)
                rr->device[k] = di.name[k] == '"' || di.name[k] == '\\' || (unsigned char)di.name[k] < 32 ? '_' : di.name[k];
            rr->device[k] = 0;
        }
    }
    /* The stored form: BC1 when the bake is compressed (unless asked otherwise), else float. */
    if (matrix_kind == 0) matrix_kind = info.format == RAD_FORMAT_BC1 ? RAD_MATRIX_BC1 : RAD_MATRIX_RGB_F32;
    r = rad_bake_get_matrix(bake, (uint32_t)matrix_kind, &m);
    if (r) {
        return fail("matrix: %s", rad_result_string(r));
    }
    if (matrix_kind == RAD_MATRIX_FORM_FACTORS_F32) m.bounces = naive_k;
    rr->matrix_kind = matrix_kind;
    t = now_s();
    r = rad_device_upload_matrix(dev, &m);
    rr->t_upload = now_s() - t;
    if (r) {
        return fail("upload matrix: %s", rad_result_string(r));
    }
    if (repeat < 1) repeat = 1;
    if (repeat > 1000) repeat = 1000;
    for (i = 0; i < repeat; ++i) {
        t = now_s();
        r = rad_device_relight(dev, rr->direct, rr->indirect);
        times[i] = now_s() - t;
        if (r) {
            return fail("relight: %s", rad_result_string(r));
        }
    }
    qsort(times, (size_t)repeat, sizeof(double), cmp_double);
    rr->t_multiply_median = times[repeat / 2];
    rr->t_multiply_min = times[0];
    rr->t_multiply_max = times[repeat - 1];
    return 0;
}

/* On failure nothing is left to free: the device and the buffers go with the error. */
static int compute_relight(const rad_bake *bake, const rad_direct_desc *dd, int backend, int matrix_kind,
                           uint32_t naive_k, int repeat, int direct_gl, const rad_hooks *hooks, relight_result *rr)
{
    int rc = compute_relight_impl(bake, dd, backend, matrix_kind, naive_k, repeat, direct_gl, hooks, rr);
    if (rc) relight_result_free(rr);
    return rc;
}

static void relight_result_free(relight_result *rr)
{
    rad_device_destroy(rr->dev);
    free(rr->direct);
    free(rr->indirect);
    memset(rr, 0, sizeof *rr);
}

static int write_image(const char *path, int w, int h, const float *rgb, float exposure)
{
    rad_result r;
    if (ends_with(path, ".hdr")) r = rad_image_write_hdr(path, w, h, rgb);
    else if (ends_with(path, ".png")) {
        if (!(exposure > 0.0f)) exposure = rad_image_auto_exposure(w, h, rgb);
        r = rad_image_write_png(path, w, h, rgb, exposure);
    } else {
        return fail("%s: image must end in .png or .hdr", path);
    }
    if (r) return fail("%s: %s (%s)", path, rad_result_string(r), rad_image_last_error());
    return 0;
}

static int render_image(const rad_bake *bake, const rad_direct_desc *dd, const float *indirect,
                        const rad_camera *cam, int w, int h, int spp, cli_rays *cr, int include_direct,
                        float **out, double *secs)
{
    rad_render_desc rd;
    rad_result r;
    double t = now_s();
    float *rgb = calloc((size_t)w * h * 3, sizeof(float));
    if (!rgb) return fail("out of memory for a %dx%d image", w, h);
    memset(&rd, 0, sizeof rd);
    rd.bake = bake;
    rd.direct = dd;
    rd.patch_indirect = indirect;
    rd.include_direct = include_direct;
    rd.camera = *cam;
    rd.width = w;
    rd.height = h;
    rd.spp = spp;
#ifdef RAD_HAVE_EMBREE
    if (cr && cr->use_embree) {
        rd.intersect = embree_intersect_cb;
        rd.intersect_user = cr->embree;
    }
#else
    (void)cr;
#endif
    r = rad_render(&rd, rgb);
    if (r) {
        free(rgb);
        return fail("render: %s", rad_result_string(r));
    }
    *secs = now_s() - t;
    *out = rgb;
    return 0;
}

static int write_patch_csv(const char *path, const rad_bake *bake, const float *direct, const float *indirect)
{
    size_t n, i;
    rad_patch *p;
    FILE *f;
    char tmp[4096];
    if (rad_bake_get_patches(bake, NULL, 0, &n)) return fail("patches");
    p = calloc(n ? n : 1, sizeof *p);
    if (!p) return fail("out of memory");
    rad_bake_get_patches(bake, p, n, &n);
    if (strlen(path) + 8 > sizeof tmp) {
        free(p);
        return fail("%s: path too long", path);
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    f = fopen(tmp, "w");
    if (!f) {
        free(p);
        return fail("%s: cannot write: %s", path, strerror(errno));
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
        return fail("%s: write failed", path);
    }
    return 0;
}

/* JSON value for a bounce count: a number, or "inf". */
static void fmt_bounces(char buf[32], uint32_t b)
{
    if (b == RAD_BOUNCES_INFINITE) strcpy(buf, "\"inf\"");
    else snprintf(buf, 32, "%u", b);
}

static const char *bounces_text(uint32_t b)
{
    static char buf[32]; /* CLI only, single-threaded */
    if (b == RAD_BOUNCES_INFINITE) return "inf";
    snprintf(buf, sizeof buf, "%u", b);
    return buf;
}

/* ------------------------------------------------------------ rad bake */
static const char *bake_help =
    "usage: rad bake SCENE|cornell -o OUT.radb [options]\n"
    "  Voxelizes the scene into patches, computes form factors and the multi-bounce\n"
    "  transfer matrix S = sum_{i=1..k} (F diag(rho))^i, and saves it.\n"
    "  -o, --output FILE       the .radb file to write (required)\n"
    "  --patches N             target patch count (default 1024)\n"
    "  --voxel H               voxel size in scene units (instead of --patches)\n"
    "  --bounces K|inf         bounces in S (default inf: exact (I - F diag(rho))^-1 - I)\n"
    "  --visibility V          voxel|bvh|embree|none (default: embree when built, else bvh)\n"
    "  --samples N             sample points per patch for form factors (default 16)\n"
    "  --no-form-factors       do not store F in the file (no naive variant, no exact check)\n"
    "  --format float|bc1      storage of S (default float; bc1 = the paper's compressed texture)\n"
    "  --shift S               bc1: log range in e-folds below the largest dense entry (default 8)\n"
    "  --threshold T           bc1: outliers kept exact: VALUE, entries:F, energy:F or none\n"
    "                          (default entries:0.005)\n"
    "  --reorder R             bc1: none|curve|chain|sketch|default (default: chain, sketch for large n)\n"
    "  --quality Q             bc1: encoder level 0..2 (default 1; 2 is ~20x slower for ~4% less error)\n"
    "  --keep-float            bc1: also keep the float S in the file\n"
    "  --tile-size N           bc1: block-sparse tile edge in texels, a multiple of 4 (default 64)\n"
    "  --dense                 bc1: store every block (no tile index, never block-sparse)\n"
    "  --target-error E        choose the voxel size for a relative image error E (0 < E <= 1)\n"
    "                          from three coarse probe bakes (error ~ C h^p; docs/accuracy.md)\n"
    "  --no-cull               keep hidden surface (default: no patches for surface that no ray\n"
    "                          from the open scene reaches, e.g. under objects, inside closed ones)\n"
    "  --no-balance            keep the form-factor rows as traced (default: rows that lose light\n"
    "                          to clutter inside voxels are raised towards the measured fraction\n"
    "                          of their hemisphere that hits the scene; docs/accuracy.md)\n"
    "  --max-memory MB         refuse bakes whose matrices need more (default: physical memory)\n"
    "  --threads N             worker threads (default: all cores)\n"
    "  --quiet                 no progress bar\n"
    "  --json                  machine-readable summary on stdout\n";

typedef struct bake_opts {
    const char *scene, *out;
    uint32_t patches, samples, bounces;
    float voxel;
    const char *visibility;
    int keep_f, json, quiet, threads;
    double max_memory_mb;
    rad_compress_desc comp;
    int no_cull;          /* rad bake --no-cull */
    int no_balance;       /* rad bake --no-balance */
    double target_error;  /* rad bake --target-error E; 0 = off */
} bake_opts;

static const char *reorder_name(uint32_t r)
{
    switch (r) {
    case 0: /* a float bake: nothing reordered */
    case RAD_REORDER_NONE: return "none";
    case RAD_REORDER_CURVE: return "curve";
    case RAD_REORDER_CHAIN: return "chain";
    case RAD_REORDER_SKETCH: return "sketch";
    default: return "default";
    }
}

/* --threshold: an absolute value, entries:F, energy:F or none. */
static int parse_threshold(const char *v, rad_compress_desc *c)
{
    float f;
    if (!v) return 0;
    if (strcmp(v, "none") == 0) {
        c->outlier_mode = RAD_OUTLIERS_NONE;
        return 1;
    }
    if (strncmp(v, "entries:", 8) == 0 && rad_cli_parse_float(v + 8, &f) && f >= 0.0f && f <= 1.0f) {
        c->outlier_mode = RAD_OUTLIERS_ENTRIES;
        c->outlier_value = f;
        return 1;
    }
    if (strncmp(v, "energy:", 7) == 0 && rad_cli_parse_float(v + 7, &f) && f >= 0.0f && f <= 1.0f) {
        c->outlier_mode = RAD_OUTLIERS_ENERGY;
        c->outlier_value = f;
        return 1;
    }
    if (rad_cli_parse_float(v, &f) && f >= 0.0f) {
        c->outlier_mode = RAD_OUTLIERS_ABSOLUTE;
        c->outlier_value = f;
        return 1;
    }
    return 0;
}

static uint64_t physical_memory(void)
{
    long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGE_SIZE);
    return (pages > 0 && size > 0) ? (uint64_t)pages * (uint64_t)size : 0;
}

static int parse_bake_opts(const char *cmd, int argc, char **argv, bake_opts *o, int need_out)
{
    int i;
    memset(o, 0, sizeof *o);
    o->keep_f = 1;
    o->visibility = default_visibility();
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (!v) return usage_error(cmd, "%s needs a file", a);
            o->out = v; i++;
        } else if (strcmp(a, "--patches") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1000000, &o->patches)) return usage_error(cmd, "--patches needs an integer in 1..1000000");
            i++;
        } else if (strcmp(a, "--voxel") == 0) {
            if (!rad_cli_parse_float(v, &o->voxel) || !(o->voxel > 0.0f)) return usage_error(cmd, "--voxel needs a positive size");
            i++;
        } else if (strcmp(a, "--bounces") == 0) {
            if (v && strcmp(v, "inf") == 0) o->bounces = RAD_BOUNCES_INFINITE;
            else if (!rad_cli_parse_u32(v, 1, 1000000, &o->bounces)) return usage_error(cmd, "--bounces needs K >= 1 or inf");
            i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || visibility_from_name(v) < 0) return usage_error(cmd, "--visibility must be voxel, bvh, embree or none");
            o->visibility = v; i++;
        } else if (strcmp(a, "--samples") == 0) {
            if (!rad_cli_parse_u32(v, 1, 4096, &o->samples)) return usage_error(cmd, "--samples needs an integer in 1..4096");
            i++;
        } else if (strcmp(a, "--max-memory") == 0) {
            float mb;
            if (!rad_cli_parse_float(v, &mb) || !(mb > 0.0f)) return usage_error(cmd, "--max-memory needs a positive number of MB");
            o->max_memory_mb = mb; i++;
        } else if (strcmp(a, "--threads") == 0) {
            uint32_t t;
            if (!rad_cli_parse_u32(v, 1, 64, &t)) return usage_error(cmd, "--threads needs 1..64");
            o->threads = (int)t; i++;
        } else if (strcmp(a, "--format") == 0) {
            if (v && strcmp(v, "float") == 0) o->comp.format = RAD_FORMAT_FLOAT;
            else if (v && strcmp(v, "bc1") == 0) o->comp.format = RAD_FORMAT_BC1;
            else return usage_error(cmd, "--format must be float or bc1");
            i++;
        } else if (strcmp(a, "--shift") == 0) {
            if (!rad_cli_parse_float(v, &o->comp.shift) || !(o->comp.shift > 0.0f && o->comp.shift <= 80.0f))
                return usage_error(cmd, "--shift needs a number in (0, 80]");
            i++;
        } else if (strcmp(a, "--threshold") == 0) {
            if (!parse_threshold(v, &o->comp)) return usage_error(cmd, "--threshold needs VALUE, entries:F, energy:F or none");
            i++;
        } else if (strcmp(a, "--reorder") == 0) {
            if (v && strcmp(v, "none") == 0) o->comp.reorder = RAD_REORDER_NONE;
            else if (v && strcmp(v, "curve") == 0) o->comp.reorder = RAD_REORDER_CURVE;
            else if (v && strcmp(v, "chain") == 0) o->comp.reorder = RAD_REORDER_CHAIN;
            else if (v && strcmp(v, "sketch") == 0) o->comp.reorder = RAD_REORDER_SKETCH;
            else if (v && strcmp(v, "default") == 0) o->comp.reorder = RAD_REORDER_DEFAULT;
            else return usage_error(cmd, "--reorder must be none, curve, chain, sketch or default");
            i++;
        } else if (strcmp(a, "--quality") == 0) {
            if (!rad_cli_parse_u32(v, 0, 2, &o->comp.quality)) return usage_error(cmd, "--quality needs 0, 1 or 2");
            o->comp.quality += RAD_QUALITY_FAST; /* --quality is the encoder level */
            i++;
        } else if (strcmp(a, "--dense") == 0) {
            o->comp.dense = 1;
        } else if (strcmp(a, "--tile-size") == 0) {
            if (!rad_cli_parse_u32(v, 4, 65536, &o->comp.tile_size) || o->comp.tile_size % 4)
                return usage_error(cmd, "--tile-size needs a multiple of 4 in 4..65536");
            i++;
        } else if (strcmp(a, "--keep-float") == 0) {
            o->comp.keep_float = 1;
        } else if (strcmp(a, "--no-form-factors") == 0) {
            o->keep_f = 0;
        } else if (strcmp(a, "--json") == 0) {
            o->json = 1;
        } else if (strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            return usage_error(cmd, "unknown option '%s'", a);
        } else if (!o->scene) {
            o->scene = a;
        } else {
            return usage_error(cmd, "unexpected argument '%s'", a);
        }
    }
    if (o->patches && o->voxel > 0.0f) return usage_error(cmd, "give --patches or --voxel, not both");
    if (need_out && !o->scene) return usage_error(cmd, "missing SCENE (an .obj file or 'cornell')");
    if (need_out && !o->out) return usage_error(cmd, "missing -o OUT.radb");
    return 0;
}

/* tr: filled when o->target_error > 0 (the voxel size is then chosen by rad_target_choose). */
static int do_bake(const bake_opts *o, rad_hooks *hooks, rad_cli_scene *cs, rad_bake **out_bake,
                   stage_clock *sc, cli_rays *cr, double *t_load, rad_target_result *tr)
{
    rad_bake_desc bd;
    rad_result r;
    char err[512];
    double t = now_s();
    r = rad_cli_scene_load(o->scene, hooks, cs, err, sizeof err);
    if (r) return fail("%s", err);
    *t_load = now_s() - t;
    memset(&bd, 0, sizeof bd);
    bd.scene = cs->scene;
    bd.voxel_size = o->voxel;
    bd.target_patches = o->patches;
    bd.bounces = o->bounces;
    bd.visibility = visibility_from_name(o->visibility);
    bd.samples_per_patch = o->samples;
    bd.keep_form_factors = o->keep_f;
    bd.no_cull = o->no_cull;
    bd.no_balance = o->no_balance;
    bd.max_memory = o->max_memory_mb > 0 ? (uint64_t)(o->max_memory_mb * 1e6) : physical_memory();
    bd.camera[0] = cs->camera.eye[0];
    bd.camera[1] = cs->camera.eye[1];
    bd.camera[2] = cs->camera.eye[2];
    bd.camera[3] = cs->camera.target[0];
    bd.camera[4] = cs->camera.target[1];
    bd.camera[5] = cs->camera.target[2];
    bd.camera[6] = cs->camera.fov_deg;
    bd.compress = o->comp;
    bd.progress = on_progress;
    bd.progress_user = sc;
    bd.hooks = *hooks;
    if (bd.visibility == RAD_VISIBILITY_CUSTOM) {
        if (rays_open(cr, cs->scene, 1, &bd.custom_visibility)) return 1;
    }
    if (o->target_error > 0.0) {
        r = rad_target_choose(&bd, &cs->camera, o->target_error, bd.max_memory, tr, err, sizeof err);
        if (r) return fail("%s", err);
        bd.voxel_size = (float)tr->voxel;
    }
    memset(sc, 0, sizeof *sc);
    sc->bar = !o->quiet && isatty(2);
    sc->t0 = now_s();
    r = rad_bake_create(&bd, out_bake);
    if (sc->bar && sc->t0 + 1.0 < now_s()) fprintf(stderr, "\n");
    if (r == RAD_ERROR_LIMIT)
        return fail("bake: %s (the matrices would exceed --max-memory %.0f MB; use fewer --patches)",
                    rad_result_string(r), (double)bd.max_memory / 1e6);
    if (r) return fail("bake: %s", rad_result_string(r));
    return 0;
}

/* rad bake's own options, taken out of argv before parse_bake_opts (which other commands
 * share): --no-cull, --no-balance and --target-error E. Returns 0, or the usage exit status. */
static int bake_own_opts(int argc, char **argv, char **rest, int *nrest, int *no_cull,
                         int *no_balance, double *target)
{
    int i;
    *nrest = 0;
    *no_cull = 0;
    *no_balance = 0;
    *target = 0.0;
    for (i = 0; i < argc; ++i) {
        if (strcmp(argv[i], "--no-cull") == 0) {
            *no_cull = 1;
        } else if (strcmp(argv[i], "--no-balance") == 0) {
            *no_balance = 1;
        } else if (strcmp(argv[i], "--target-error") == 0) {
            const char *v = i + 1 < argc ? argv[i + 1] : NULL;
            char *end = NULL;
            double e = v ? strtod(v, &end) : 0.0;
            if (!v || end == v || *end || !(e > 0.0 && e <= 1.0))
                return usage_error("bake", "--target-error needs a relative error E with 0 < E <= 1 (e.g. 0.05)");
            *target = e;
            i++;
        } else {
            rest[(*nrest)++] = argv[i];
        }
    }
    return 0;
}

static int cmd_bake(int argc, char **argv)
{
    bake_opts o;
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake *bake = NULL;
    stage_clock sc;
    cli_rays cr;
    rad_bake_info info;
    rad_scene_info si;
    rad_target_result tr;
    char **rest;
    double t_load = 0, t_save, t, target = 0.0;
    int rc, threads, nrest, no_cull, no_balance;
    rad_result r;
    if (wants_help(argc, argv)) {
        fputs(bake_help, stdout);
        return 0;
    }
    rest = (char **)malloc(((size_t)argc + 1) * sizeof *rest);
    if (!rest) return fail("out of memory");
    rc = bake_own_opts(argc, argv, rest, &nrest, &no_cull, &no_balance, &target);
    if (!rc) rc = parse_bake_opts("bake", nrest, rest, &o, 1);
    free(rest);
    if (rc) return rc;
    if (target > 0.0 && (o.patches || o.voxel > 0.0f))
        return usage_error("bake", "give one of --target-error, --patches and --voxel");
    memset(&hooks, 0, sizeof hooks);
    memset(&tr, 0, sizeof tr);
    threads = o.threads ? o.threads : rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    memset(&cr, 0, sizeof cr);
    memset(&cs, 0, sizeof cs);
    o.no_cull = no_cull;
    o.no_balance = no_balance;
    o.target_error = target;
    rc = do_bake(&o, &hooks, &cs, &bake, &sc, &cr, &t_load, &tr);
    if (rc) {
        rad_cli_scene_free(&cs);
        rays_close(&cr);
        return rc;
    }
    t = now_s();
    r = rad_bake_save(bake, o.out);
    t_save = now_s() - t;
    if (r) {
        rc = fail("%s: cannot save: %s", o.out, rad_result_string(r));
    } else {
        double area_frac;
        rad_bake_get_info(bake, &info);
        rad_scene_get_info(cs.scene, &si);
        area_frac = si.total_area > 0.0 ? info.culled_area / si.total_area : 0.0;
        if (o.json) {
            char bounces[32];
            fmt_bounces(bounces, info.bounces);
            printf("{\"command\":\"bake\",\"scene\":\"%s\",\"output\":\"%s\",\"triangles\":%lu,"
                   "\"degenerate_triangles\":%lu,\"patches\":%u,\"voxel_size\":%.9g,\"grid\":[%u,%u,%u],"
                   "\"bounces\":%s,\"visibility\":\"%s\",\"samples\":%u,\"rays\":%llu,"
                   "\"bytes_s\":%llu,\"bytes_f\":%llu,\"max_row_sum\":%.9g,\"spectral_radius\":%.9g,"
                   "\"format\":\"%s\",\"bytes_matrix\":%llu,\"bytes_per_element\":%.6g,\"outliers\":%llu,"
                   "\"shift\":%.6g,\"reorder\":\"%s\",\"quality\":%u,\"log_rmse\":%.6g,\"s_rel_rmse\":%.6g,"
                   "\"cull\":%s,\"culled_patches\":%u,\"culled_partial\":%u,\"culled_area\":%.9g,"
                   "\"culled_area_fraction\":%.6g,\"balance\":%s,\"closure\":%.6g,"
                   "\"row_sum_traced\":%.6g,\"row_sum\":%.6g,\"rows_raised\":%u,\"balance_sweeps\":%u,",
                   o.scene, o.out, (unsigned long)si.triangle_count, (unsigned long)si.degenerate_triangles,
                   info.patch_count, info.voxel_size, info.grid[0], info.grid[1], info.grid[2],
                   bounces, o.visibility, info.samples_total, (unsigned long long)info.rays_traced,
                   (unsigned long long)info.bytes_s, (unsigned long long)info.bytes_f, info.max_row_sum,
                   info.spectral_radius, info.format == RAD_FORMAT_BC1 ? "bc1" : "float",
                   (unsigned long long)info.bytes_matrix,
                   (double)info.bytes_matrix / ((double)info.patch_count * info.patch_count),
                   (unsigned long long)info.outlier_count, info.shift, reorder_name(info.reorder), info.quality ? info.quality - RAD_QUALITY_FAST : 0u,
                   info.log_rmse, info.s_rel_rmse, no_cull ? "false" : "true", info.culled_patches,
                   info.culled_partial, info.culled_area, area_frac,
                   info.closure_mean > 0.0 ? "true" : "false", info.closure_mean, info.row_sum_traced,
                   info.row_sum_mean, info.rows_raised, info.balance_sweeps);
            if (target > 0.0)
                printf("\"target_error\":{\"target\":%.6g,\"estimated_error\":%.6g,\"voxel_size\":%.9g,"
                       "\"patches_estimated\":%u,\"order\":%.4g,\"coeff\":%.6g,\"correlation\":%.3g,"
                       "\"probe_patches\":[%u,%u,%u],\"probe_voxel\":[%.6g,%.6g,%.6g],"
                       "\"probe_diff\":[%.6g,%.6g,%.6g],\"memory_clamped\":%s,"
                       "\"coarse_clamped\":%s,\"seconds\":%.3f},",
                       target, tr.error_est, tr.voxel, tr.patches_est, tr.order, tr.coeff, tr.correlation,
                       tr.probe_patches[0], tr.probe_patches[1], tr.probe_patches[2], tr.probe_voxel[0],
                       tr.probe_voxel[1], tr.probe_voxel[2], tr.probe_diff[0], tr.probe_diff[1], tr.probe_diff02,
                       tr.memory_clamped ? "true" : "false",
                       tr.coarse_clamped ? "true" : "false", tr.seconds);
            printf("\"timings\":{\"load\":%.6f,\"target\":%.6f,\"voxelize\":%.6f,\"form_factors\":%.6f,"
                   "\"transfer\":%.6f,\"compress\":%.6f,\"save\":%.6f}}\n",
                   t_load, tr.seconds, stage_seconds(&sc, "voxelize"), stage_seconds(&sc, "form_factors"),
                   stage_seconds(&sc, "transfer"), stage_seconds(&sc, "compress"), t_save);
        } else {
            if (target > 0.0)
                printf("target error %.3g: voxel %.4g (about %u patches), estimated error %.3g "
                       "(error ~ %.3g h^%.2f, probe correlation %.2f, from probes of %u/%u/%u patches%s, %.1fs)\n",
                       target, tr.voxel, tr.patches_est, tr.error_est, tr.coeff, tr.order, tr.correlation, tr.probe_patches[0],
                       tr.probe_patches[1], tr.probe_patches[2],
                       tr.memory_clamped ? "; clamped by --max-memory" : tr.coarse_clamped ? "; clamped to 2x the coarsest probe" : "",
                       tr.seconds);
            printf("baked %s -> %s: %u patches (voxel %.4g, grid %ux%ux%u), %s bounces, S as %s %.2f MB "
                   "(%.3g bytes/element), voxelize %.2fs, form factors %.2fs, transfer %.2fs, compress %.2fs\n",
                   o.scene, o.out, info.patch_count, info.voxel_size, info.grid[0], info.grid[1], info.grid[2],
                   bounces_text(info.bounces), info.format == RAD_FORMAT_BC1 ? "bc1" : "float",
                   (double)info.bytes_matrix / 1e6, (double)info.bytes_matrix / ((double)info.patch_count * info.patch_count),
                   stage_seconds(&sc, "voxelize"), stage_seconds(&sc, "form_factors"), stage_seconds(&sc, "transfer"),
                   stage_seconds(&sc, "compress"));
            if (no_cull)
                printf("culling off (--no-cull): hidden surface kept\n");
            else
                printf("culled hidden surface: %u patches dropped, %u trimmed, %.4g of %.4g area (%.2f%%)\n",
                       info.culled_patches, info.culled_partial, info.culled_area, si.total_area, 100.0 * area_frac);
            if (info.closure_mean > 0.0)
                printf("row balancing: mean form-factor row sum %.3f as traced -> %.3f (hemisphere closure "
                       "%.3f), %u rows raised, %u sweeps\n",
                       info.row_sum_traced, info.row_sum_mean, info.closure_mean, info.rows_raised,
                       info.balance_sweeps);
            else
                printf("row balancing off (%s): mean form-factor row sum %.3f\n",
                       no_balance ? "--no-balance" : "no visibility", info.row_sum_mean);
        }
    }
    rad_bake_destroy(bake);
    rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}

/* ------------------------------------------------------------ rad relight */
static const char *relight_help =
    "usage: rad relight BAKE.radb [options]\n"
    "  Direct light on the patches, indirect = S * direct on a backend, and optionally a\n"
    "  render of the original mesh. Without --light the scene's own emitters light it.\n"
    "  --light point:X,Y,Z:R,G,B                 point light, intensity in W/sr (repeatable)\n"
    "  --light spot:X,Y,Z:DX,DY,DZ:IN:OUT:R,G,B  spot light, cone half-angles in degrees\n"
    "  --no-emitters           ignore the scene's emissive surfaces\n"
    "  --emitter-samples N     shadow rays per emissive triangle (default 16)\n"
    "  --image OUT.png|OUT.hdr render the mesh (repeatable: both formats)\n"
    "  --patch-csv OUT.csv     per-patch direct and indirect irradiance\n"
    "  --backend B             cpu|gl|vk|cl|auto (default cpu)\n"
    "  --matrix M              float|bc1|naive[:K] (default: the stored form)\n"
    "  --camera EX,EY,EZ:TX,TY,TZ:FOV  camera (default: the bake's)\n"
    "  --width W --height H    image size (default 256x256)\n"
    "  --spp N                 samples per pixel (default 4)\n"
    "  --exposure E            PNG exposure (default automatic)\n"
    "  --repeat N              time N multiplies (median reported)\n"
    "  --visibility V          bvh|embree for shadows (default: embree when built)\n"
    "  --threads N             worker threads\n"
    "  --direct rays|shadowmap direct light on the patches: shadow rays (default) or, with\n"
    "                          --backend gl, GL shadow maps (the paper's frame; emitters on the CPU)\n"
    "  --render rays|gl        image: ray-traced on the CPU, or rasterised with GL (default gl\n"
    "                          with --backend gl, else rays)\n"
    "  --indirect-only         image of the indirect light only (L = albedo/pi E_indirect)\n"
    "  --direct-only           image without the indirect light\n"
    "  --json                  machine-readable summary on stdout\n";

static int cmd_relight(int argc, char **argv)
{
    const char *bake_path = NULL, *images[4], *csv = NULL, *vis = default_visibility();
    int nimages = 0, nlights = 0, no_emit = 0, json = 0, backend = RAD_BACKEND_CPU, i, rc = 0, threads;
    int width = 256, height = 256, has_cam = 0, matrix_kind = 0;
    int direct_gl = 0, render_gl = -1, indirect_only = 0, direct_only = 0;
    uint32_t spp = 4, repeat = 1, esamples = 16, u, naive_k = 8, nthreads = 0;
    float exposure = 0.0f;
    rad_light lights[MAX_LIGHTS];
    rad_camera cam;
    rad_hooks hooks;
    rad_bake *bake = NULL;
    rad_bake_info info;
    rad_direct_desc dd;
    relight_result rr;
    cli_rays cr;
    rad_result r;
    double t_load, t;
    float *rgb = NULL;
    double t_render = 0.0;
    if (wants_help(argc, argv)) {
        fputs(relight_help, stdout);
        return 0;
    }
    memset(&cam, 0, sizeof cam);
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--light") == 0) {
            if (!v || nlights >= MAX_LIGHTS || !rad_cli_parse_light(v, &lights[nlights]))
                return usage_error("relight", "--light needs point:X,Y,Z:R,G,B or spot:X,Y,Z:DX,DY,DZ:IN:OUT:R,G,B");
            nlights++; i++;
        } else if (strcmp(a, "--image") == 0) {
            if (!v || nimages >= 4) return usage_error("relight", "--image needs a .png or .hdr path");
            if (!ends_with(v, ".png") && !ends_with(v, ".hdr")) return usage_error("relight", "--image must end in .png or .hdr");
            images[nimages++] = v; i++;
        } else if (strcmp(a, "--patch-csv") == 0) {
            if (!v) return usage_error("relight", "--patch-csv needs a path");
            csv = v; i++;
        } else if (strcmp(a, "--backend") == 0) {
            backend = v ? rad_backend_from_name(v) : -1;
            if (backend < 0) return usage_error("relight", "--backend must be cpu, gl, vk, cl or auto");
            i++;
        } else if (strcmp(a, "--camera") == 0) {
            if (!v || !rad_cli_parse_camera(v, &cam)) return usage_error("relight", "--camera needs EX,EY,EZ:TX,TY,TZ:FOV");
            has_cam = 1; i++;
        } else if (strcmp(a, "--width") == 0 || strcmp(a, "--height") == 0) {
            if (!rad_cli_parse_u32(v, 1, 8192, &u)) return usage_error("relight", "%s needs 1..8192", a);
            if (a[2] == 'w') width = (int)u; else height = (int)u;
            i++;
        } else if (strcmp(a, "--spp") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1024, &spp)) return usage_error("relight", "--spp needs 1..1024");
            i++;
        } else if (strcmp(a, "--emitter-samples") == 0) {
            if (!rad_cli_parse_u32(v, 1, 4096, &esamples)) return usage_error("relight", "--emitter-samples needs 1..4096");
            i++;
        } else if (strcmp(a, "--repeat") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1000, &repeat)) return usage_error("relight", "--repeat needs 1..1000");
            i++;
        } else if (strcmp(a, "--exposure") == 0) {
            if (!rad_cli_parse_float(v, &exposure) || !(exposure > 0.0f)) return usage_error("relight", "--exposure needs a positive number");
            i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || (strcmp(v, "bvh") != 0 && strcmp(v, "embree") != 0 && strcmp(v, "none") != 0))
                return usage_error("relight", "--visibility must be bvh, embree or none");
            vis = v; i++;
        } else if (strcmp(a, "--threads") == 0) {
            if (!rad_cli_parse_u32(v, 1, 64, &nthreads)) return usage_error("relight", "--threads needs 1..64");
            i++;
        } else if (strcmp(a, "--direct") == 0) {
            if (!v || (strcmp(v, "rays") != 0 && strcmp(v, "shadowmap") != 0))
                return usage_error("relight", "--direct must be rays or shadowmap");
            direct_gl = strcmp(v, "shadowmap") == 0;
            i++;
        } else if (strcmp(a, "--render") == 0) {
            if (!v || (strcmp(v, "rays") != 0 && strcmp(v, "gl") != 0))
                return usage_error("relight", "--render must be rays or gl");
            render_gl = strcmp(v, "gl") == 0;
            i++;
        } else if (strcmp(a, "--indirect-only") == 0) {
            indirect_only = 1;
        } else if (strcmp(a, "--direct-only") == 0) {
            direct_only = 1;
        } else if (strcmp(a, "--matrix") == 0) {
            if (v && strcmp(v, "float") == 0) matrix_kind = RAD_MATRIX_RGB_F32;
            else if (v && strcmp(v, "bc1") == 0) matrix_kind = RAD_MATRIX_BC1;
            else if (v && strncmp(v, "naive", 5) == 0) {
                matrix_kind = RAD_MATRIX_FORM_FACTORS_F32;
                if (v[5] == ':' && !rad_cli_parse_u32(v + 6, 1, 1000, &naive_k))
                    return usage_error("relight", "--matrix naive:K needs K in 1..1000");
            } else return usage_error("relight", "--matrix must be float, bc1 or naive[:K]");
            i++;
        } else if (strcmp(a, "--no-emitters") == 0) {
            no_emit = 1;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (a[0] == '-' && a[1]) {
            return usage_error("relight", "unknown option '%s'", a);
        } else if (!bake_path) {
            bake_path = a;
        } else {
            return usage_error("relight", "unexpected argument '%s'", a);
        }
    }
    if (!bake_path) return usage_error("relight", "missing BAKE.radb");
    if (indirect_only && direct_only) return usage_error("relight", "--indirect-only and --direct-only exclude each other");
    if (render_gl < 0) render_gl = backend == RAD_BACKEND_GL;
    if ((direct_gl || (render_gl && nimages)) && backend != RAD_BACKEND_GL)
        return usage_error("relight", "--direct shadowmap and --render gl need --backend gl");
#ifndef RAD_WITH_GL
    if (direct_gl || (render_gl && nimages))
        return fail("--direct shadowmap / --render gl: the gl backend is not compiled into this build");
#endif
    memset(&hooks, 0, sizeof hooks);
    threads = nthreads ? (int)nthreads : rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    t = now_s();
    r = rad_bake_load(bake_path, &hooks, &bake);
    if (r) return fail("%s: %s", bake_path, rad_result_string(r));
    t_load = now_s() - t;
    rad_bake_get_info(bake, &info);
    if (!has_cam) {
        if (info.has_camera) {
            memcpy(cam.eye, info.camera, sizeof cam.eye);
            memcpy(cam.target, info.camera + 3, sizeof cam.target);
            cam.up[0] = 0.0f; cam.up[1] = 1.0f; cam.up[2] = 0.0f;
            cam.fov_deg = info.camera[6];
        } else {
            rad_scene_info si;
            rad_scene_get_info(rad_bake_scene(bake), &si);
            cam = rad_camera_frame(si.bounds_min, si.bounds_max);
        }
    }
    memset(&dd, 0, sizeof dd);
    dd.lights = lights;
    dd.light_count = (size_t)nlights;
    dd.skip_emitters = no_emit;
    dd.emitter_samples = esamples;
    dd.visibility = strcmp(vis, "none") == 0 ? RAD_VISIBILITY_NONE : RAD_VISIBILITY_BVH;
    if (rays_open(&cr, rad_bake_scene(bake), strcmp(vis, "embree") == 0, &dd.custom_visibility)) {
        rad_bake_destroy(bake);
        return 1;
    }
    if (cr.use_embree) dd.visibility = RAD_VISIBILITY_CUSTOM;
    rc = compute_relight(bake, &dd, backend, matrix_kind, naive_k, (int)repeat, direct_gl, &hooks, &rr);
    {
        int csv_written = 0, images_written = 0;
        if (!rc && csv) csv_written = !(rc = write_patch_csv(csv, bake, rr.direct, rr.indirect));
        if (!rc && nimages && render_gl) {
#ifdef RAD_WITH_GL
            rad_gl_render_desc gd;
            double t0 = now_s();
            float *patch_light = calloc((size_t)rr.n * 3, sizeof(float));
            size_t k;
            memset(&gd, 0, sizeof gd);
            /* GL draws the lights' direct light per pixel from shadow maps; the emitters' direct
             * light (constant under relighting) is interpolated from the patches with the
             * indirect light (rad_gl.h). */
            if (!patch_light) rc = fail("out of memory");
            if (!rc && !direct_only) memcpy(patch_light, rr.indirect, (size_t)rr.n * 3 * sizeof(float));
            if (!indirect_only && !no_emit) {
                rad_direct_desc emit = dd;
                float *e = calloc((size_t)rr.n * 3, sizeof(float));
                emit.lights = NULL;
                emit.light_count = 0;
                if (!e || (r = rad_bake_direct(bake, &emit, e)) != RAD_OK) rc = fail("emitter direct light failed");
                for (k = 0; !rc && k < (size_t)rr.n * 3; ++k) patch_light[k] += e[k];
                free(e);
            }
            gd.bake = bake;
            gd.direct = &dd;
            gd.patch_indirect = patch_light;
            gd.include_direct = !indirect_only;
            memcpy(gd.camera.eye, cam.eye, sizeof cam.eye);
            memcpy(gd.camera.target, cam.target, sizeof cam.target);
            memcpy(gd.camera.up, cam.up, sizeof cam.up);
            gd.camera.fov_deg = cam.fov_deg;
            gd.width = width;
            gd.height = height;
            rgb = calloc((size_t)width * height * 3, sizeof(float));
            if (!rgb) rc = fail("out of memory for a %dx%d image", width, height);
            else if (!rc && (r = rad_gl_render(rr.dev, &gd, rgb)) != RAD_OK) rc = fail("GL render: %s", rad_result_string(r));
            free(patch_light);
            t_render = now_s() - t0;
#endif
        } else if (!rc && nimages) {
            rc = render_image(bake, &dd, direct_only ? NULL : rr.indirect, &cam, width, height, (int)spp, &cr,
                              !indirect_only, &rgb, &t_render);
        }
        for (i = 0; !rc && rgb && i < nimages; ++i)
            if (!(rc = write_image(images[i], width, height, rgb, exposure))) images_written++;
        if (rc) {
            /* All or nothing: a failed command removes the outputs it wrote itself. */
            if (csv_written) remove(csv);
            for (i = 0; i < images_written; ++i) remove(images[i]);
        }
    }
    if (!rc) {
        double sd[3] = {0, 0, 0}, si_[3] = {0, 0, 0};
        uint32_t p;
        int c;
        for (p = 0; p < rr.n; ++p)
            for (c = 0; c < 3; ++c) {
                sd[c] += rr.direct[3 * p + c];
                si_[c] += rr.indirect[3 * p + c];
            }
        if (json) {
            printf("{\"command\":\"relight\",\"bake\":\"%s\",\"patches\":%u,\"backend\":\"%s\",\"device\":\"%s\",\"matrix\":\"%s\",\"lights\":%d,"
                   "\"emitters\":%s,\"bytes_matrix\":%llu,\"bytes_s\":%llu,\"direct_mean\":[%.9g,%.9g,%.9g],\"indirect_mean\":[%.9g,%.9g,%.9g],"
                   "\"timings\":{\"load\":%.6f,\"direct\":%.6f,\"upload\":%.6f,\"multiply\":%.6f,"
                   "\"multiply_min\":%.6f,\"multiply_max\":%.6f,\"render\":%.6f},\"repeat\":%u",
                   bake_path, rr.n, rad_backend_name(rr.backend), rr.device, matrix_name(rr.matrix_kind), nlights,
                   no_emit ? "false" : "true", (unsigned long long)info.bytes_matrix, (unsigned long long)info.bytes_s, sd[0] / rr.n, sd[1] / rr.n, sd[2] / rr.n, si_[0] / rr.n,
                   si_[1] / rr.n, si_[2] / rr.n, t_load, rr.t_direct, rr.t_upload, rr.t_multiply_median,
                   rr.t_multiply_min, rr.t_multiply_max, t_render, repeat);
            printf(",\"images\":[");
            for (i = 0; i < nimages; ++i) printf("%s\"%s\"", i ? "," : "", images[i]);
            printf("]}\n");
        } else {
            printf("relit %s: %u patches, %s matrix on %s, direct %.3fs, multiply %.3f ms (median of %u), render %.2fs\n",
                   bake_path, rr.n, matrix_name(rr.matrix_kind), rad_backend_name(rr.backend), rr.t_direct,
                   rr.t_multiply_median * 1e3, repeat, t_render);
        }
    }
    free(rgb);
    relight_result_free(&rr);
    rays_close(&cr);
    rad_bake_destroy(bake);
    return rc;
}

/* ------------------------------------------------------------ rad viewfactor */
static const char *viewfactor_help =
    "usage: rad viewfactor SCENE.obj|cornell --from GROUP --to GROUP [options]\n"
    "  Area-weighted form factor from one o/g group to another, on the original triangles\n"
    "  (exact point-to-triangle integrals, occlusion by the whole scene).\n"
    "  --samples N      sample points on the 'from' group (default 4096)\n"
    "  --visibility V   bvh|embree|none (default bvh)\n"
    "  --json           {\"from\":...,\"to\":...,\"F\":..., \"F_reverse\":..., ...}\n";

static int cmd_viewfactor(int argc, char **argv)
{
    const char *scene_arg = NULL, *from = NULL, *to = NULL, *vis = "bvh";
    uint32_t samples = 4096;
    int json = 0, i, gf, gt, rc = 0, threads;
    rad_hooks hooks;
    rad_cli_scene cs;
    char err[512];
    rad_result r;
    uint8_t *mf, *mt;
    rad_view_factor_desc vd;
    double F = 0, Fr = 0, af = 0, at = 0, t;
    cli_rays cr;
    if (wants_help(argc, argv)) {
        fputs(viewfactor_help, stdout);
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--from") == 0) {
            if (!v) return usage_error("viewfactor", "--from needs a group name");
            from = v; i++;
        } else if (strcmp(a, "--to") == 0) {
            if (!v) return usage_error("viewfactor", "--to needs a group name");
            to = v; i++;
        } else if (strcmp(a, "--samples") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1u << 22, &samples)) return usage_error("viewfactor", "--samples needs 1..4194304");
            i++;
        } else if (strcmp(a, "--visibility") == 0) {
            if (!v || (strcmp(v, "bvh") && strcmp(v, "embree") && strcmp(v, "none")))
                return usage_error("viewfactor", "--visibility must be bvh, embree or none");
            vis = v; i++;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (a[0] == '-' && a[1]) {
            return usage_error("viewfactor", "unknown option '%s'", a);
        } else if (!scene_arg) {
            scene_arg = a;
        } else {
            return usage_error("viewfactor", "unexpected argument '%s'", a);
        }
    }
    if (!scene_arg || !from || !to) return usage_error("viewfactor", "needs SCENE, --from GROUP and --to GROUP");
    memset(&hooks, 0, sizeof hooks);
    threads = rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    r = rad_cli_scene_load(scene_arg, &hooks, &cs, err, sizeof err);
    if (r) return fail("%s", err);
    gf = rad_obj_find_group(&cs.obj, from);
    gt = rad_obj_find_group(&cs.obj, to);
    if (gf < 0 || gt < 0) {
        rc = fail("%s: no group named '%s'", scene_arg, gf < 0 ? from : to);
        rad_cli_scene_free(&cs);
        return rc;
    }
    mf = calloc(cs.obj.triangle_count, 1);
    mt = calloc(cs.obj.triangle_count, 1);
    if (!mf || !mt) {
        free(mf); free(mt);
        rad_cli_scene_free(&cs);
        return fail("out of memory");
    }
    for (i = 0; i < (int)cs.obj.triangle_count; ++i) {
        mf[i] = cs.obj.tri_group[i] == (uint32_t)gf;
        mt[i] = cs.obj.tri_group[i] == (uint32_t)gt;
    }
    memset(&vd, 0, sizeof vd);
    vd.samples = samples;
    vd.visibility = strcmp(vis, "none") == 0 ? RAD_VISIBILITY_NONE : RAD_VISIBILITY_BVH;
    if (rays_open(&cr, cs.scene, strcmp(vis, "embree") == 0, &vd.custom_visibility)) {
        free(mf); free(mt);
        rad_cli_scene_free(&cs);
        return 1;
    }
    if (cr.use_embree) vd.visibility = RAD_VISIBILITY_CUSTOM;
    t = now_s();
    vd.from_mask = mf;
    vd.to_mask = mt;
    r = rad_scene_view_factor(cs.scene, &vd, &F);
    if (!r) {
        vd.from_mask = mt;
        vd.to_mask = mf;
        r = rad_scene_view_factor(cs.scene, &vd, &Fr);
    }
    t = now_s() - t;
    if (r) {
        rc = fail("viewfactor: %s", rad_result_string(r));
    } else {
        uint32_t k;
        for (k = 0; k < cs.obj.triangle_count; ++k) {
            const float *p = cs.obj.positions;
            const uint32_t *ix = cs.obj.indices + 3 * k;
            double e1[3], e2[3], c[3];
            int q;
            for (q = 0; q < 3; ++q) {
                e1[q] = p[3 * ix[1] + q] - p[3 * ix[0] + q];
                e2[q] = p[3 * ix[2] + q] - p[3 * ix[0] + q];
            }
            c[0] = e1[1] * e2[2] - e1[2] * e2[1];
            c[1] = e1[2] * e2[0] - e1[0] * e2[2];
            c[2] = e1[0] * e2[1] - e1[1] * e2[0];
            if (mf[k]) af += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
            if (mt[k]) at += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        }
        if (json)
            printf("{\"from\":\"%s\",\"to\":\"%s\",\"F\":%.9g,\"F_reverse\":%.9g,\"area_from\":%.9g,\"area_to\":%.9g,"
                   "\"reciprocity_error\":%.3g,\"samples\":%u,\"visibility\":\"%s\",\"seconds\":%.4f}\n",
                   from, to, F, Fr, af, at, (af * F - at * Fr) / (af * F > 0 ? af * F : 1.0), samples, vis, t);
        else
            printf("F(%s -> %s) = %.6f   F(%s -> %s) = %.6f   (A %.6g, %.6g; %.3fs)\n", from, to, F, to, from, Fr, af,
                   at, t);
    }
    free(mf);
    free(mt);
    rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}

/* ------------------------------------------------------------ rad info */
static int cmd_info(int argc, char **argv)
{
    const char *path = NULL;
    int json = 0, i;
    rad_bake *bake;
    rad_bake_info in;
    rad_scene_info si;
    rad_result r;
    char bounces[32];
    if (wants_help(argc, argv)) {
        printf("usage: rad info BAKE.radb [--json]\n  Prints what a bake holds.\n");
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        if (strcmp(argv[i], "--json") == 0) json = 1;
        else if (argv[i][0] == '-' && argv[i][1]) return usage_error("info", "unknown option '%s'", argv[i]);
        else if (!path) path = argv[i];
        else return usage_error("info", "unexpected argument '%s'", argv[i]);
    }
    if (!path) return usage_error("info", "missing BAKE.radb");
    r = rad_bake_load(path, NULL, &bake);
    if (r) return fail("%s: %s", path, rad_result_string(r));
    rad_bake_get_info(bake, &in);
    rad_scene_get_info(rad_bake_scene(bake), &si);
    fmt_bounces(bounces, in.bounces);
    if (json)
        printf("{\"file\":\"%s\",\"patches\":%u,\"voxel_size\":%.9g,\"grid\":[%u,%u,%u],\"bounces\":%s,"
               "\"triangles\":%lu,\"samples\":%u,\"bytes_s\":%llu,\"bytes_f\":%llu,\"max_row_sum\":%.9g,"
               "\"spectral_radius\":%.9g,\"format\":\"%s\",\"bytes_matrix\":%llu,\"bytes_per_element\":%.6g,"
               "\"bytes_per_element_float_f\":4,\"bytes_per_element_float_s\":12,\"outliers\":%llu,\"shift\":%.6g,"
               "\"reorder\":\"%s\",\"quality\":%u,\"log_rmse\":%.6g,\"s_rel_rmse\":%.6g,"
               "\"tile_size\":%u,\"tiles_stored\":%u,\"tiles_total\":%u}\n",
               path, in.patch_count, in.voxel_size, in.grid[0], in.grid[1], in.grid[2],
               bounces, (unsigned long)si.triangle_count,
               in.samples_total, (unsigned long long)in.bytes_s, (unsigned long long)in.bytes_f, in.max_row_sum,
               in.spectral_radius, in.format == RAD_FORMAT_BC1 ? "bc1" : "float", (unsigned long long)in.bytes_matrix,
               (double)in.bytes_matrix / ((double)in.patch_count * in.patch_count), (unsigned long long)in.outlier_count,
               in.shift, reorder_name(in.reorder), in.quality ? in.quality - RAD_QUALITY_FAST : 0u, in.log_rmse, in.s_rel_rmse,
               in.tile_size, in.tiles_stored, in.tiles_total);
    else {
        double nn = (double)in.patch_count * in.patch_count;
        printf("%s: %u patches, voxel %.6g, grid %ux%ux%u, bounces %s, %lu triangles, max row sum %.6f, "
               "spectral radius %.6f\n",
               path, in.patch_count, in.voxel_size, in.grid[0], in.grid[1], in.grid[2], bounces_text(in.bounces),
               (unsigned long)si.triangle_count, in.max_row_sum, in.spectral_radius);
        printf("  S stored as %s: %.3f MB = %.3f bytes/element (float F: 4, float RGB S: 12)\n",
               in.format == RAD_FORMAT_BC1 ? "bc1" : "float RGB", in.bytes_matrix / 1e6, in.bytes_matrix / nn);
        if (in.format == RAD_FORMAT_BC1)
            printf("  bc1: shift %.3g, %llu outliers (%.3f%% of entries), reorder %s, quality %u, "
                   "log RMSE %.3f levels, S rel RMSE %.3e\n",
                   in.shift, (unsigned long long)in.outlier_count, 100.0 * in.outlier_count / nn,
                   reorder_name(in.reorder), in.quality ? in.quality - RAD_QUALITY_FAST : 0u, in.log_rmse, in.s_rel_rmse);
        if (in.tiles_total)
            printf("  block-sparse: %u of %u tiles of %u texels stored (%.1f%%)\n", in.tiles_stored,
                   in.tiles_total, in.tile_size, 100.0 * in.tiles_stored / in.tiles_total);
        if (in.bytes_f) printf("  F kept: %.3f MB (naive radiosity and exact solves available)\n", in.bytes_f / 1e6);
        if (in.bytes_s && in.format == RAD_FORMAT_BC1) printf("  float S kept too: %.3f MB\n", in.bytes_s / 1e6);
    }
    rad_bake_destroy(bake);
    return 0;
}

/* ------------------------------------------------------------ rad demo */
static double rel_rms(const float *a, const double *ref, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        double d = a[i] - ref[i];
        num += d * d;
        den += ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static int cmd_demo(int argc, char **argv)
{
    const char *outdir = "build/demo";
    bake_opts o;
    int json = 0, i, rc, threads, backend = RAD_BACKEND_CPU, spp = 16;
    char **rest = calloc((size_t)argc + 1, sizeof(char *));
    int nrest = 0;
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake *bake = NULL, *loaded = NULL;
    stage_clock sc;
    cli_rays cr;
    rad_bake_info info;
    rad_direct_desc dd;
    relight_result rr;
    double t_load = 0, t_save, t_reload, t_exact, t_naive, err_s, err_naive, *exact, *naive;
    char path_radb[4200], path_png[4200], path_hdr[4200], path_csv[4200];
    float *rgb = NULL;
    double t_render = 0;
    rad_matrix fm;
    rad_result r;
    double t;
    if (wants_help(argc, argv)) {
        printf("usage: rad demo [--out DIR] [--patches N] [--backend B] [--spp N] [--json] [--quiet]\n"
               "  Bakes and relights the built-in Cornell box; writes DIR/cornell.png, .hdr, .radb and\n"
               "  patches.csv, and prints what each step did, how long it took, memory, and the error of\n"
               "  the float S result against the exact solution in double precision.\n");
        free(rest);
        return 0;
    }
    if (!rest) return fail("out of memory");
    for (i = 0; i < argc; ++i) {
        if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) outdir = argv[++i];
        else if (strcmp(argv[i], "--json") == 0) json = 1;
        else if (strcmp(argv[i], "--backend") == 0 && i + 1 < argc) {
            backend = rad_backend_from_name(argv[++i]);
            if (backend < 0) { free(rest); return usage_error("demo", "--backend must be cpu, gl, vk, cl or auto"); }
        } else if (strcmp(argv[i], "--spp") == 0 && i + 1 < argc) {
            uint32_t u;
            if (!rad_cli_parse_u32(argv[++i], 1, 1024, &u)) { free(rest); return usage_error("demo", "--spp needs 1..1024"); }
            spp = (int)u;
        } else rest[nrest++] = argv[i];
    }
    rest[nrest++] = "cornell";
    rc = parse_bake_opts("demo", nrest, rest, &o, 0);
    free(rest);
    if (rc) return rc;
    if (!o.patches && !(o.voxel > 0.0f)) o.patches = 1500;
    o.keep_f = 1;
    if (rad_cli_mkdir_p(outdir) != 0) return fail("%s: cannot create directory: %s", outdir, strerror(errno));
    snprintf(path_radb, sizeof path_radb, "%s/cornell.radb", outdir);
    snprintf(path_png, sizeof path_png, "%s/cornell.png", outdir);
    snprintf(path_hdr, sizeof path_hdr, "%s/cornell.hdr", outdir);
    snprintf(path_csv, sizeof path_csv, "%s/patches.csv", outdir);
    memset(&hooks, 0, sizeof hooks);
    threads = o.threads ? o.threads : rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    memset(&cr, 0, sizeof cr);
    rc = do_bake(&o, &hooks, &cs, &bake, &sc, &cr, &t_load, NULL);
    if (rc) goto out;
    t = now_s();
    r = rad_bake_save(bake, path_radb);
    t_save = now_s() - t;
    if (r) { rc = fail("%s: %s", path_radb, rad_result_string(r)); goto out; }
    /* Relight from the file, as an engine would. */
    t = now_s();
    r = rad_bake_load(path_radb, &hooks, &loaded);
    t_reload = now_s() - t;
    if (r) { rc = fail("%s: %s", path_radb, rad_result_string(r)); goto out; }
    rad_bake_get_info(loaded, &info);
    memset(&dd, 0, sizeof dd);
    dd.emitter_samples = 16;
    dd.visibility = RAD_VISIBILITY_BVH;
    if (cr.use_embree) {
        rays_close(&cr);
    }
    if (rays_open(&cr, rad_bake_scene(loaded), strcmp(o.visibility, "embree") == 0, &dd.custom_visibility)) {
        rc = 1;
        goto out;
    }
    if (cr.use_embree) dd.visibility = RAD_VISIBILITY_CUSTOM;
    rc = compute_relight(loaded, &dd, backend, RAD_MATRIX_RGB_F32, 8, 21, 0, &hooks, &rr);
    if (rc) goto out;
    exact = calloc((size_t)rr.n * 3, sizeof(double));
    naive = calloc((size_t)rr.n * 3, sizeof(double));
    if (!exact || !naive) { free(exact); free(naive); rc = fail("out of memory"); goto out_rr; }
    t = now_s();
    r = rad_bake_solve_exact(loaded, rr.direct, exact);
    t_exact = now_s() - t;
    if (r) { free(exact); free(naive); rc = fail("exact solve: %s", rad_result_string(r)); goto out_rr; }
    rad_bake_get_matrix(loaded, RAD_MATRIX_FORM_FACTORS_F32, &fm);
    fm.bounces = 8;
    t = now_s();
    rad_matrix_multiply_reference(&fm, rr.direct, naive);
    t_naive = now_s() - t;
    err_s = rel_rms(rr.indirect, exact, (size_t)rr.n * 3);
    {
        float *nf = malloc((size_t)rr.n * 3 * sizeof(float));
        size_t k;
        if (!nf) { free(exact); free(naive); rc = fail("out of memory"); goto out_rr; }
        for (k = 0; k < (size_t)rr.n * 3; ++k) nf[k] = (float)naive[k];
        err_naive = rel_rms(nf, exact, (size_t)rr.n * 3);
        free(nf);
    }
    free(exact);
    free(naive);
    rc = write_patch_csv(path_csv, loaded, rr.direct, rr.indirect);
    if (!rc) rc = render_image(loaded, &dd, rr.indirect, &cs.camera, 256, 256, spp, &cr, 1, &rgb, &t_render);
    if (!rc) rc = write_image(path_png, 256, 256, rgb, 0.0f);
    if (!rc) rc = write_image(path_hdr, 256, 256, rgb, 0.0f);
    if (!rc) {
        double sd[3] = {0, 0, 0}, sI[3] = {0, 0, 0}, area = 0;
        size_t np, k;
        rad_patch *pp;
        rad_bake_get_patches(loaded, NULL, 0, &np);
        pp = calloc(np ? np : 1, sizeof *pp);
        if (!pp) { rc = fail("out of memory"); goto out_rr; }
        rad_bake_get_patches(loaded, pp, np, &np);
        for (k = 0; k < np; ++k) {
            int c;
            area += pp[k].area;
            for (c = 0; c < 3; ++c) {
                sd[c] += pp[k].area * rr.direct[3 * k + c];
                sI[c] += pp[k].area * rr.indirect[3 * k + c];
            }
        }
        free(pp);
        if (json) {
            char bounces[32];
            fmt_bounces(bounces, info.bounces);
            printf("{\"command\":\"demo\",\"scene\":\"cornell\",\"patches\":%u,\"voxel_size\":%.9g,\"bounces\":%s,"
                   "\"backend\":\"%s\",\"visibility\":\"%s\",\"bytes_s\":%llu,\"bytes_f\":%llu,\"rays\":%llu,"
                   "\"max_row_sum\":%.9g,\"spectral_radius\":%.9g,"
                   "\"timings\":{\"load\":%.6f,\"voxelize\":%.6f,\"form_factors\":%.6f,\"transfer\":%.6f,\"save\":%.6f,"
                   "\"reload\":%.6f,\"direct\":%.6f,\"upload\":%.6f,\"multiply\":%.6f,\"multiply_min\":%.6f,"
                   "\"multiply_max\":%.6f,\"naive8\":%.6f,\"exact_solve\":%.6f,\"render\":%.6f},"
                   "\"error_vs_exact\":{\"float_s\":%.6g,\"naive8\":%.6g},"
                   "\"mean_direct\":[%.9g,%.9g,%.9g],\"mean_indirect\":[%.9g,%.9g,%.9g],"
                   "\"images\":[\"%s\",\"%s\"],\"radb\":\"%s\",\"patch_csv\":\"%s\"}\n",
                   info.patch_count, info.voxel_size, bounces, rad_backend_name(rr.backend), o.visibility,
                   (unsigned long long)info.bytes_s, (unsigned long long)info.bytes_f,
                   (unsigned long long)info.rays_traced, info.max_row_sum, info.spectral_radius, t_load,
                   stage_seconds(&sc, "voxelize"), stage_seconds(&sc, "form_factors"), stage_seconds(&sc, "transfer"),
                   t_save, t_reload, rr.t_direct, rr.t_upload, rr.t_multiply_median, rr.t_multiply_min,
                   rr.t_multiply_max, t_naive, t_exact, t_render, err_s, err_naive, sd[0] / area, sd[1] / area,
                   sd[2] / area, sI[0] / area, sI[1] / area, sI[2] / area, path_png, path_hdr, path_radb, path_csv);
        } else {
            printf("rad demo: built-in Cornell box (measured data, holed ceiling), backend %s, visibility %s\n",
                   rad_backend_name(rr.backend), o.visibility);
            printf("  %-34s %10s  %s\n", "step", "time", "what");
            printf("  %-34s %8.1f ms  %u patches, voxel %.1f mm, grid %ux%ux%u\n", "voxelize",
                   stage_seconds(&sc, "voxelize") * 1e3, info.patch_count, info.voxel_size, info.grid[0], info.grid[1], info.grid[2]);
            printf("  %-34s %8.1f ms  %llu visibility rays, max row sum %.4f\n", "form factors F",
                   stage_seconds(&sc, "form_factors") * 1e3, (unsigned long long)info.rays_traced, info.max_row_sum);
            printf("  %-34s %8.1f ms  S = (I - F diag(rho))^-1 - I, spectral radius %.4f\n", "transfer matrix S",
                   stage_seconds(&sc, "transfer") * 1e3, info.spectral_radius);
            printf("  %-34s %8.1f ms  %s (S %.1f MB + F %.1f MB)\n", "save + reload .radb", (t_save + t_reload) * 1e3,
                   path_radb, info.bytes_s / 1e6, info.bytes_f / 1e6);
            printf("  %-34s %8.1f ms  from the light, 16 shadow rays per emitter triangle\n", "direct light on patches",
                   rr.t_direct * 1e3);
            printf("  %-34s %8.3f ms  median of 21 (min %.3f, max %.3f)\n", "relight: indirect = S * direct",
                   rr.t_multiply_median * 1e3, rr.t_multiply_min * 1e3, rr.t_multiply_max * 1e3);
            printf("  %-34s %8.3f ms  8 products with F (float F, double sums)\n", "naive radiosity, 8 bounces", t_naive * 1e3);
            printf("  %-34s %8.1f ms  LU in double, infinite bounces\n", "exact solve (reference)", t_exact * 1e3);
            printf("  %-34s %8.1f ms  %s, %s (256x256, %d spp)\n", "render", t_render * 1e3, path_png, path_hdr, spp);
            printf("  relative RMS error vs exact: float S %.2e, naive 8 bounces %.2e\n", err_s, err_naive);
            printf("  area-mean irradiance: direct (%.4g %.4g %.4g), indirect (%.4g %.4g %.4g)\n", sd[0] / area,
                   sd[1] / area, sd[2] / area, sI[0] / area, sI[1] / area, sI[2] / area);
            printf("  memory: S %.1f MB float RGB, F %.1f MB\n", info.bytes_s / 1e6, info.bytes_f / 1e6);
        }
    }
out_rr:
    relight_result_free(&rr);
out:
    free(rgb);
    rad_bake_destroy(bake);
    rad_bake_destroy(loaded);
    rays_close(&cr);
    rad_cli_scene_free(&cs);
    return rc;
}

/* ------------------------------------------------------------ rad sweep / rad compress */
static const char *sweep_help =
    "usage: rad sweep BAKE.radb [options]\n"
    "  Compresses one float bake many ways and measures each: bytes, compression time, BC1\n"
    "  error in log levels, relative error of S, relit error against float S (and against the\n"
    "  exact solve when F is stored), CPU multiply time. Lists are comma-separated.\n"
    "  --shift LIST        e.g. 8,12,16 (default 8)\n"
    "  --threshold LIST    e.g. entries:0.005,energy:0.5,none (default entries:0.005)\n"
    "  --reorder LIST      e.g. none,curve,chain (default chain)\n"
    "  --quality LIST      e.g. 0,1,2 (default 1)\n"
    "  --light SPEC        as in rad relight (default: the scene's emitters)\n"
    "  --repeat N          multiplies timed per setting (default 11)\n"
    "  --csv FILE          write the table as CSV\n"
    "  --json              one JSON object per line on stdout\n";

static int split_list(const char *arg, char out[][64], int max)
{
    int n = 0;
    const char *p = arg;
    while (*p && n < max) {
        const char *q = strchr(p, ',');
        size_t len = q ? (size_t)(q - p) : strlen(p);
        if (len == 0 || len >= 64) return -1;
        memcpy(out[n], p, len);
        out[n][len] = '\0';
        n++;
        if (!q) break;
        p = q + 1;
    }
    return n;
}

static int cmd_sweep(int argc, char **argv)
{
    const char *path = NULL, *csv = NULL;
    char shifts[16][64], thresholds[16][64], reorders[8][64], qualities[4][64];
    int ns = 1, nt = 1, nr = 1, nq = 1, json = 0, i, a, b2, c2, d2, rc = 0, threads, nlights = 0;
    uint32_t repeat = 11;
    rad_light lights[MAX_LIGHTS];
    rad_hooks hooks;
    rad_bake *bake = NULL;
    rad_bake_info info;
    rad_direct_desc dd;
    relight_result base;
    double *exact = NULL;
    FILE *out = NULL;
    rad_result r;
    if (wants_help(argc, argv)) {
        fputs(sweep_help, stdout);
        return 0;
    }
    strcpy(shifts[0], "8");
    strcpy(thresholds[0], "entries:0.005");
    strcpy(reorders[0], "chain");
    strcpy(qualities[0], "1");
    for (i = 0; i < argc; ++i) {
        const char *o = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(o, "--shift") == 0) {
            if (!v || (ns = split_list(v, shifts, 16)) < 1) return usage_error("sweep", "--shift needs a list");
            i++;
        } else if (strcmp(o, "--threshold") == 0) {
            if (!v || (nt = split_list(v, thresholds, 16)) < 1) return usage_error("sweep", "--threshold needs a list");
            i++;
        } else if (strcmp(o, "--reorder") == 0) {
            if (!v || (nr = split_list(v, reorders, 8)) < 1) return usage_error("sweep", "--reorder needs a list");
            i++;
        } else if (strcmp(o, "--quality") == 0) {
            if (!v || (nq = split_list(v, qualities, 4)) < 1) return usage_error("sweep", "--quality needs a list");
            i++;
        } else if (strcmp(o, "--light") == 0) {
            if (!v || nlights >= MAX_LIGHTS || !rad_cli_parse_light(v, &lights[nlights])) return usage_error("sweep", "bad --light");
            nlights++;
            i++;
        } else if (strcmp(o, "--repeat") == 0) {
            if (!rad_cli_parse_u32(v, 1, 1000, &repeat)) return usage_error("sweep", "--repeat needs 1..1000");
            i++;
        } else if (strcmp(o, "--csv") == 0) {
            if (!v) return usage_error("sweep", "--csv needs a path");
            csv = v;
            i++;
        } else if (strcmp(o, "--json") == 0) {
            json = 1;
        } else if (o[0] == '-' && o[1]) {
            return usage_error("sweep", "unknown option '%s'", o);
        } else if (!path) {
            path = o;
        } else {
            return usage_error("sweep", "unexpected argument '%s'", o);
        }
    }
    if (!path) return usage_error("sweep", "missing BAKE.radb");
    memset(&hooks, 0, sizeof hooks);
    threads = rad_threads_count();
    rad_threads_hooks(&hooks, &threads);
    r = rad_bake_load(path, &hooks, &bake);
    if (r) return fail("%s: %s", path, rad_result_string(r));
    rad_bake_get_info(bake, &info);
    memset(&dd, 0, sizeof dd);
    dd.lights = lights;
    dd.light_count = (size_t)nlights;
    dd.skip_emitters = nlights > 0;
    rc = compute_relight(bake, &dd, RAD_BACKEND_CPU, RAD_MATRIX_RGB_F32, 8, (int)repeat, 0, &hooks, &base);
    if (rc) {
        rad_bake_destroy(bake);
        return rc;
    }
    exact = calloc((size_t)base.n * 3, sizeof(double));
    if (!exact || rad_bake_solve_exact(bake, base.direct, exact) != RAD_OK) {
        free(exact);
        exact = NULL; /* no F stored: only the comparison against float S */
    }
    if (csv) {
        out = fopen(csv, "w");
        if (!out) {
            rc = fail("%s: cannot write: %s", csv, strerror(errno));
            goto done;
        }
        fprintf(out, "patches,shift,threshold,reorder,quality,bytes,bytes_per_element,outliers,compress_s,log_rmse,"
                     "s_rel_rmse,relit_err_vs_float,relit_err_vs_exact,multiply_ms,float_multiply_ms\n");
    }
    if (!json)
        printf("%6s %5s %-14s %-7s %2s %10s %6s %8s %8s %8s %9s %10s %10s %9s\n", "n", "shift", "threshold", "reorder",
               "q", "bytes", "B/elem", "outliers", "comp_s", "logRMSE", "S_relRMS", "err_float", "err_exact", "mult_ms");
    for (a = 0; a < ns; ++a)
        for (b2 = 0; b2 < nt; ++b2)
            for (c2 = 0; c2 < nr; ++c2)
                for (d2 = 0; d2 < nq; ++d2) {
                    rad_compress_desc cd;
                    rad_bake *cb = NULL;
                    rad_bake_info ci;
                    relight_result rr;
                    double t, tcomp, ef, ee = -1;
                    size_t k;
                    uint32_t qv;
                    memset(&cd, 0, sizeof cd);
                    cd.format = RAD_FORMAT_BC1;
                    if (!rad_cli_parse_float(shifts[a], &cd.shift) || !(cd.shift > 0)) { rc = usage_error("sweep", "bad shift '%s'", shifts[a]); goto done; }
                    if (!parse_threshold(thresholds[b2], &cd)) { rc = usage_error("sweep", "bad threshold '%s'", thresholds[b2]); goto done; }
                    if (strcmp(reorders[c2], "none") == 0) cd.reorder = RAD_REORDER_NONE;
                    else if (strcmp(reorders[c2], "curve") == 0) cd.reorder = RAD_REORDER_CURVE;
                    else if (strcmp(reorders[c2], "chain") == 0) cd.reorder = RAD_REORDER_CHAIN;
                    else if (strcmp(reorders[c2], "sketch") == 0) cd.reorder = RAD_REORDER_SKETCH;
                    else { rc = usage_error("sweep", "bad reorder '%s'", reorders[c2]); goto done; }
                    if (!rad_cli_parse_u32(qualities[d2], 0, 2, &qv)) { rc = usage_error("sweep", "bad quality '%s'", qualities[d2]); goto done; }
                    cd.quality = RAD_QUALITY_FAST + qv;
                    t = now_s();
                    r = rad_bake_compress(bake, &cd, &cb);
                    tcomp = now_s() - t;
                    if (r) { rc = fail("compress: %s", rad_result_string(r)); goto done; }
                    rad_bake_get_info(cb, &ci);
                    rc = compute_relight(cb, &dd, RAD_BACKEND_CPU, RAD_MATRIX_BC1, 8, (int)repeat, 0, &hooks, &rr);
                    if (rc) { rad_bake_destroy(cb); goto done; }
                    {
                        double num = 0, den = 0, ne = 0, de = 0;
                        for (k = 0; k < (size_t)rr.n * 3; ++k) {
                            double dlt = (double)rr.indirect[k] - base.indirect[k];
                            num += dlt * dlt;
                            den += (double)base.indirect[k] * base.indirect[k];
                            if (exact) {
                                dlt = (double)rr.indirect[k] - exact[k];
                                ne += dlt * dlt;
                                de += exact[k] * exact[k];
                            }
                        }
                        ef = den > 0 ? sqrt(num / den) : 0;
                        if (exact) ee = de > 0 ? sqrt(ne / de) : 0;
                    }
                    if (json)
                        printf("{\"patches\":%u,\"shift\":%s,\"threshold\":\"%s\",\"reorder\":\"%s\",\"quality\":%u,"
                               "\"bytes\":%llu,\"bytes_per_element\":%.6g,\"outliers\":%llu,\"compress_s\":%.4f,"
                               "\"log_rmse\":%.6g,\"s_rel_rmse\":%.6g,\"relit_err_vs_float\":%.6g,\"relit_err_vs_exact\":%.6g,"
                               "\"multiply_ms\":%.6g,\"float_multiply_ms\":%.6g}\n",
                               rr.n, shifts[a], thresholds[b2], reorders[c2], qv, (unsigned long long)ci.bytes_matrix,
                               (double)ci.bytes_matrix / ((double)rr.n * rr.n), (unsigned long long)ci.outlier_count, tcomp,
                               ci.log_rmse, ci.s_rel_rmse, ef, ee, rr.t_multiply_median * 1e3, base.t_multiply_median * 1e3);
                    else
                        printf("%6u %5s %-14s %-7s %2u %10llu %6.3f %8llu %8.2f %8.3f %9.3e %10.3e %10.3e %9.3f\n", rr.n,
                               shifts[a], thresholds[b2], reorders[c2], qv, (unsigned long long)ci.bytes_matrix,
                               (double)ci.bytes_matrix / ((double)rr.n * rr.n), (unsigned long long)ci.outlier_count, tcomp,
                               ci.log_rmse, ci.s_rel_rmse, ef, ee, rr.t_multiply_median * 1e3);
                    if (out)
                        fprintf(out, "%u,%s,%s,%s,%u,%llu,%.6g,%llu,%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", rr.n, shifts[a],
                                thresholds[b2], reorders[c2], qv, (unsigned long long)ci.bytes_matrix,
                                (double)ci.bytes_matrix / ((double)rr.n * rr.n), (unsigned long long)ci.outlier_count,
                                tcomp, ci.log_rmse, ci.s_rel_rmse, ef, ee, rr.t_multiply_median * 1e3,
                                base.t_multiply_median * 1e3);
                    relight_result_free(&rr);
                    rad_bake_destroy(cb);
                }
    if (!json)
        printf("float S: %llu bytes (12 per element), multiply %.3f ms\n", (unsigned long long)info.bytes_s,
               base.t_multiply_median * 1e3);
done:
    if (out && fclose(out) != 0 && !rc) rc = fail("%s: write failed", csv);
    free(exact);
    relight_result_free(&base);
    rad_bake_destroy(bake);
    return rc;
}

/* ------------------------------------------------------------ rad export */
static const char *export_help =
    "usage: rad export BAKE.radb [--dds OUT.dds] [--png OUT.png] [--decoded]\n"
    "  Writes the compressed transfer matrix for viewing in ordinary tools:\n"
    "  --dds OUT.dds   the BC1 texture in a standard DDS container (DXT1, n4 x n4)\n"
    "  --png OUT.png   the log-scaled 8-bit RGB matrix before compression, in the stored\n"
    "                  permuted order (needs a bake made with --keep-float), or with\n"
    "  --decoded       the BC1 blocks as decoded instead\n";

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

/* A block-sparse BC1 view as dense (n4/4)^2 blocks (missing tiles are zero blocks), for the DDS. */
static unsigned char *bc1_dense_blocks(const rad_matrix *m)
{
    size_t nb = m->n4 / 4, tb = m->tile_size / 4, T = (m->n4 + m->tile_size - 1) / m->tile_size, t, k, r, w;
    unsigned char *d = (unsigned char *)calloc(nb ? nb * nb : 1, 8);
    if (!d) return NULL;
    for (t = 0; t < T; ++t)
        for (k = m->tile_row_start[t]; k < m->tile_row_start[t + 1]; ++k)
            for (r = 0; r < tb && t * tb + r < nb; ++r) {
                size_t bx = (size_t)m->tile_col[k] * tb;
                w = nb - bx < tb ? nb - bx : tb;
                memcpy(d + 8 * ((t * tb + r) * nb + bx), (const unsigned char *)m->blocks + 8 * ((k * tb + r) * tb), 8 * w);
            }
    return d;
}

static int write_dds(const char *path, const rad_matrix *m)
{
    unsigned char h[128];
    char tmp[4096];
    FILE *f;
    int bad;
    unsigned char *dense = m->tile_row_start ? bc1_dense_blocks(m) : NULL;
    const void *blocks = dense ? (const void *)dense : m->blocks;
    size_t bytes = m->tile_row_start ? (size_t)(m->n4 / 4) * (m->n4 / 4) * 8 : m->block_bytes;
    if (m->tile_row_start && !dense) return fail("out of memory");
    memset(h, 0, sizeof h);
    memcpy(h, "DDS ", 4);
    put32(h + 4, 124);                                   /* dwSize */
    put32(h + 8, 0x1u | 0x2u | 0x4u | 0x1000u | 0x80000u); /* CAPS|HEIGHT|WIDTH|PIXELFORMAT|LINEARSIZE */
    put32(h + 12, m->n4);                                /* height */
    put32(h + 16, m->n4);                                /* width */
    put32(h + 20, (uint32_t)bytes);                      /* linear size */
    put32(h + 76, 32);                                   /* pixel format size */
    put32(h + 80, 0x4u);                                 /* DDPF_FOURCC */
    memcpy(h + 84, "DXT1", 4);
    put32(h + 108, 0x1000u);                             /* DDSCAPS_TEXTURE */
    if (strlen(path) + 8 > sizeof tmp) {
        free(dense);
        return fail("%s: path too long", path);
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    f = fopen(tmp, "wb");
    if (!f) {
        free(dense);
        return fail("%s: cannot write: %s", path, strerror(errno));
    }
    bad = fwrite(h, 1, sizeof h, f) != sizeof h;
    bad |= fwrite(blocks, 1, bytes, f) != bytes;
    bad |= fclose(f) != 0;
    free(dense);
    if (bad || rename(tmp, path) != 0) {
        remove(tmp);
        return fail("%s: write failed", path);
    }
    return 0;
}

static int cmd_export(int argc, char **argv)
{
    const char *path = NULL, *dds = NULL, *png = NULL;
    int decoded = 0, i, rc = 0;
    rad_bake *bake = NULL;
    rad_matrix m;
    rad_result r;
    if (wants_help(argc, argv)) {
        fputs(export_help, stdout);
        return 0;
    }
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--dds") == 0) {
            if (!v) return usage_error("export", "--dds needs a path");
            dds = v; i++;
        } else if (strcmp(a, "--png") == 0) {
            if (!v) return usage_error("export", "--png needs a path");
            png = v; i++;
        } else if (strcmp(a, "--decoded") == 0) {
            decoded = 1;
        } else if (a[0] == '-' && a[1]) {
            return usage_error("export", "unknown option '%s'", a);
        } else if (!path) {
            path = a;
        } else {
            return usage_error("export", "unexpected argument '%s'", a);
        }
    }
    if (!path || (!dds && !png)) return usage_error("export", "needs BAKE.radb and --dds and/or --png");
    r = rad_bake_load(path, NULL, &bake);
    if (r) return fail("%s: %s", path, rad_result_string(r));
    r = rad_bake_get_matrix(bake, RAD_MATRIX_BC1, &m);
    if (r) {
        rad_bake_destroy(bake);
        return fail("%s: not a compressed bake (bake with --format bc1)", path);
    }
    if (dds) rc = write_dds(dds, &m);
    if (!rc && png) {
        uint32_t side = 0;
        uint8_t *rgb8;
        size_t cnt;
        rad_bake_log_image(bake, decoded, NULL, 0, &side);
        cnt = (size_t)side * side * 3;
        rgb8 = malloc(cnt);
        if (!rgb8) rc = fail("out of memory");
        else if ((r = rad_bake_log_image(bake, decoded, rgb8, cnt, &side)) != RAD_OK)
            rc = fail("%s: %s%s", path, rad_result_string(r),
                      r == RAD_ERROR_NO_MATRIX ? " (no float S kept: bake with --keep-float, or use --decoded)" : "");
        else {
            r = rad_image_write_png_raw(png, (int)side, (int)side, rgb8);
            if (r) rc = fail("%s: %s (%s)", png, rad_result_string(r), rad_image_last_error());
        }
        free(rgb8);
    }
    rad_bake_destroy(bake);
    return rc;
}

/* ------------------------------------------------------------ main */
static const char *main_help =
    "rad - real-time radiosity with a precomputed multi-bounce transfer matrix\n"
    "usage: rad COMMAND [options]   (rad COMMAND --help for each)\n"
    "  demo        bake and relight the built-in Cornell box, print a table\n"
    "  bake        scene -> .radb (voxel patches, form factors, transfer matrix)\n"
    "  relight     .radb + lights -> per-patch light, images\n"
    "  viewfactor  form factor between two groups of an OBJ\n"
    "  info        what a .radb holds\n"
    "  sweep       compress a float bake many ways and measure bytes, time and error\n"
    "  export      the compressed matrix as DDS (BC1) or PNG (log-scaled levels)\n"
    "  bench       time, memory and error of naive, float S and BC1 relights (paper Fig. 5, 6)\n"
    "  reference   path-traced ground truth of a relight image (same scene, lights, camera)\n"
    "  compare     error of one .hdr image against a reference .hdr, false-colour diff\n"
    "  scene       generate a test scene: rooms joined by doors (OBJ + MTL)\n";

int main(int argc, char **argv)
{
    const char *cmd;
    if (argc < 2) {
        fputs(main_help, stderr);
        return EXIT_USAGE;
    }
    cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        fputs(main_help, stdout);
        return 0;
    }
    if (strcmp(cmd, "--version") == 0) {
        int b;
        printf("rad %d.%d.%d\nfeatures:", RAD_VERSION_MAJOR, RAD_VERSION_MINOR, RAD_VERSION_PATCH);
#ifdef RAD_HAVE_EMBREE
        printf(" embree");
#endif
#ifdef RAD_HAVE_BLAS
        printf(" blas");
#endif
#ifdef RAD_HAVE_STB
        printf(" images");
#endif
        printf("\nbackends:");
        for (b = RAD_BACKEND_CPU; b <= RAD_BACKEND_CL; ++b)
            if (rad_backend_compiled(b)) printf(" %s", rad_backend_name(b));
        printf("\n");
        return 0;
    }
    if (strcmp(cmd, "bake") == 0) return cmd_bake(argc - 2, argv + 2);
    if (strcmp(cmd, "relight") == 0) return cmd_relight(argc - 2, argv + 2);
    if (strcmp(cmd, "viewfactor") == 0) return cmd_viewfactor(argc - 2, argv + 2);
    if (strcmp(cmd, "info") == 0) return cmd_info(argc - 2, argv + 2);
    if (strcmp(cmd, "demo") == 0) return cmd_demo(argc - 2, argv + 2);
    if (strcmp(cmd, "sweep") == 0) return cmd_sweep(argc - 2, argv + 2);
    if (strcmp(cmd, "export") == 0) return cmd_export(argc - 2, argv + 2);
    if (strcmp(cmd, "bench") == 0) return rad_cli_bench(argc - 2, argv + 2);
    if (strcmp(cmd, "reference") == 0) return rad_cli_reference(argc - 2, argv + 2);
    if (strcmp(cmd, "compare") == 0) return rad_cli_compare(argc - 2, argv + 2);
    if (strcmp(cmd, "scene") == 0) return rad_cli_scenegen(argc - 2, argv + 2);
    fprintf(stderr, "rad: unknown command '%s'\n%s", cmd, main_help);
    return EXIT_USAGE;
}
