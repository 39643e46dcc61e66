/* make_seeds.c - writes the seed corpora of the fuzz harnesses (tests/fuzz/corpus/):
 *   radb/  small valid bakes: 2-3 quads, a few patches, float S (with and without F, finite
 *          and infinite bounces, one with lightmap UVs) and BC1 S (several reorders, levels,
 *          outlier modes);
 *   obj/   2-byte MTL length + MTL text + OBJ text (the layout fuzz_obj.c reads), covering
 *          the dialect of tools/lib/obj.h, some errors, and the Cornell box when it is found;
 *   bc1/   blocks (8 bytes), flags and 16 texels (57 bytes) from the encoder and by hand.
 * Usage: make_seeds DIR [SCENES_DIR]   (run from the repo root: make fuzz-seeds)
 * Every seed is smaller than the harness's -max_len in tests/fuzz/fuzz.mk. */
#include "bc1.h"
#include "rad.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *g_dir;
static int g_failed;

static void put(const char *sub, const char *name, const void *data, size_t size)
{
    char path[1024];
    FILE *f;
    snprintf(path, sizeof path, "%s/%s/%s", g_dir, sub, name);
    f = fopen(path, "wb");
    if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0) {
        fprintf(stderr, "make_seeds: cannot write %s\n", path);
        g_failed = 1;
        return;
    }
    printf("%-40s %6zu bytes\n", path, size);
}

/* ------------------------------------------------------------ radb */
typedef struct quad_scene {
    float pos[3 * 16];
    uint32_t idx[6 * 4];
    uint32_t mat[2 * 4];
    rad_material mats[3];
    size_t nv, nt, nm;
} quad_scene;

static void add_quad(quad_scene *s, const float v[12], uint32_t material)
{
    uint32_t b = (uint32_t)s->nv;
    memcpy(s->pos + 3 * s->nv, v, 12 * sizeof(float));
    s->nv += 4;
    s->idx[3 * s->nt + 0] = b;
    s->idx[3 * s->nt + 1] = b + 1;
    s->idx[3 * s->nt + 2] = b + 2;
    s->mat[s->nt++] = material;
    s->idx[3 * s->nt + 0] = b;
    s->idx[3 * s->nt + 1] = b + 2;
    s->idx[3 * s->nt + 2] = b + 3;
    s->mat[s->nt++] = material;
}

/* 0: floor (white) + emissive ceiling facing it; 1: floor + back wall + left wall (red);
 * 2: scene 0 with lightmap UVs (the UVS section). */
static rad_scene *make_scene(int which)
{
    static const float uvs[16] = {0, 0, 0, 0.5f, 0.5f, 0.5f, 0.5f, 0, 0.5f, 0.5f, 1, 0.5f, 1, 1, 0.5f, 1};
    static const uint32_t uv_idx[12] = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7};
    static const float floor_q[12] = {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0};    /* normal +y */
    static const float ceil_q[12] = {0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1};     /* normal -y */
    static const float back_q[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};     /* normal +z */
    static const float left_q[12] = {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1};     /* normal +x */
    quad_scene q;
    rad_scene_desc d;
    rad_scene *s = NULL;
    rad_result r;
    memset(&q, 0, sizeof q);
    q.mats[0].albedo[0] = q.mats[0].albedo[1] = q.mats[0].albedo[2] = 0.7f;
    q.mats[1].albedo[0] = 0.2f;
    q.mats[1].emission[0] = q.mats[1].emission[1] = q.mats[1].emission[2] = 5.0f;
    q.mats[2].albedo[0] = 0.6f;
    q.mats[2].albedo[1] = 0.05f;
    q.mats[2].albedo[2] = 0.05f;
    q.nm = 3;
    add_quad(&q, floor_q, 0);
    if (which != 1) {
        add_quad(&q, ceil_q, 1);
    } else {
        add_quad(&q, back_q, 0);
        add_quad(&q, left_q, 2);
    }
    memset(&d, 0, sizeof d);
    d.positions = q.pos;
    d.vertex_count = q.nv;
    d.indices = q.idx;
    d.triangle_count = q.nt;
    d.triangle_materials = q.mat;
    d.materials = q.mats;
    d.material_count = q.nm;
    if (which == 2) {
        d.uvs = uvs;
        d.uv_count = 8;
        d.uv_indices = uv_idx;
    }
    {
        /* named materials: the seeds carry the NAMES section (and PATCH_MATS, from every bake) */
        static const char *const names[3] = {"white", "lamp", "red wall"};
        d.material_names = names;
    }
    r = rad_scene_create(&d, &s);
    if (r) {
        fprintf(stderr, "make_seeds: scene %d: %s\n", which, rad_result_string(r));
        g_failed = 1;
        return NULL;
    }
    return s;
}

typedef struct bake_case {
    const char *name;
    int scene;
    float voxel;
    uint32_t bounces, samples;
    int visibility, keep_f, camera;
    uint32_t format, reorder, quality, outlier_mode;
    float outlier_value;
    int keep_float;
} bake_case;

static void radb_seeds(void)
{
    static const bake_case cases[] = {
        {"float-inf-2quads.radb", 0, 1.0f, 0, 1, RAD_VISIBILITY_BVH, 0, 0, RAD_FORMAT_FLOAT, 0, 0, 0, 0, 0},
        {"float-k2-ff-camera.radb", 0, 0.5f, 2, 1, RAD_VISIBILITY_BVH, 1, 1, RAD_FORMAT_FLOAT, 0, 0, 0, 0, 0},
        {"float-k1-samples2.radb", 0, 1.0f, 1, 2, RAD_VISIBILITY_NONE, 1, 0, RAD_FORMAT_FLOAT, 0, 0, 0, 0, 0},
        {"float-inf-3quads-voxel.radb", 1, 1.0f, 0, 1, RAD_VISIBILITY_VOXEL, 1, 0, RAD_FORMAT_FLOAT, 0, 0, 0, 0, 0},
        {"bc1-chain-q0.radb", 0, 0.5f, 0, 1, RAD_VISIBILITY_BVH, 0, 0, RAD_FORMAT_BC1, RAD_REORDER_CHAIN, 0,
         RAD_OUTLIERS_DEFAULT, 0, 0},
        {"bc1-curve-q2-float-ff.radb", 1, 1.0f, 0, 1, RAD_VISIBILITY_BVH, 1, 1, RAD_FORMAT_BC1, RAD_REORDER_CURVE,
         2, RAD_OUTLIERS_ENTRIES, 0.05f, 1},
        {"bc1-none-q1-k3.radb", 1, 1.0f, 3, 1, RAD_VISIBILITY_BVH, 0, 0, RAD_FORMAT_BC1, RAD_REORDER_NONE, 1,
         RAD_OUTLIERS_NONE, 0, 0},
        {"bc1-sketch-abs.radb", 1, 0.6f, 0, 1, RAD_VISIBILITY_BVH, 0, 0, RAD_FORMAT_BC1, RAD_REORDER_SKETCH, 1,
         RAD_OUTLIERS_ABSOLUTE, 0.01f, 0},
        {"bc1-energy-n6.radb", 0, 0.75f, 0, 1, RAD_VISIBILITY_BVH, 0, 0, RAD_FORMAT_BC1, RAD_REORDER_CHAIN, 0,
         RAD_OUTLIERS_ENERGY, 0.2f, 0},
        {"float-k2-uvs.radb", 2, 1.0f, 2, 1, RAD_VISIBILITY_BVH, 0, 0, RAD_FORMAT_FLOAT, 0, 0, 0, 0, 0},
    };
    rad_scene *scenes[3];
    size_t c;
    scenes[0] = make_scene(0);
    scenes[1] = make_scene(1);
    scenes[2] = make_scene(2);
    if (!scenes[0] || !scenes[1] || !scenes[2]) return;
    for (c = 0; c < sizeof cases / sizeof cases[0]; ++c) {
        const bake_case *k = &cases[c];
        rad_bake_desc d;
        rad_bake *b = NULL;
        rad_result r;
        size_t size = 0;
        void *buf;
        memset(&d, 0, sizeof d);
        d.scene = scenes[k->scene];
        d.voxel_size = k->voxel;
        d.bounces = k->bounces;
        d.samples_per_patch = k->samples;
        d.visibility = k->visibility;
        d.keep_form_factors = k->keep_f;
        if (k->camera) {
            static const rad_camera cam = {{0.5f, 0.5f, 3.0f}, {0.5f, 0.5f, 0.0f}, {0.0f, 0.0f, 0.0f}, 40.0f};
            d.camera = cam;
        }
        d.compress.format = k->format;
        d.compress.reorder = k->reorder;
        d.compress.quality = RAD_QUALITY_FAST + k->quality; /* k->quality: the encoder level */
        d.compress.outlier_mode = k->outlier_mode;
        d.compress.outlier_value = k->outlier_value;
        d.compress.keep_float = k->keep_float;
        r = rad_bake_create(&d, &b);
        if (!r) r = rad_bake_save_memory(b, NULL, 0, &size);
        if (r) {
            fprintf(stderr, "make_seeds: bake %s: %s\n", k->name, rad_result_string(r));
            g_failed = 1;
            rad_bake_destroy(b);
            continue;
        }
        buf = malloc(size);
        if (buf && rad_bake_save_memory(b, buf, size, &size) == RAD_OK) {
            if (size > 8192) {
                fprintf(stderr, "make_seeds: %s is %zu bytes (keep radb seeds under 8 KB)\n", k->name, size);
                g_failed = 1;
            }
            rad_bake_info bi;
            rad_bake_get_info(b, &bi);
            printf("  n = %u patches, %u samples\n", bi.patch_count, bi.samples_total);
            put("radb", k->name, buf, size);
        } else {
            g_failed = 1;
        }
        free(buf);
        rad_bake_destroy(b);
    }
    rad_scene_destroy(scenes[0]);
    rad_scene_destroy(scenes[1]);
    rad_scene_destroy(scenes[2]);
}

/* ------------------------------------------------------------ obj */
static void obj_seed(const char *name, const char *mtl, size_t mtl_len, const char *obj, size_t obj_len)
{
    size_t v = mtl ? mtl_len : 0xFFFFu, size = 2 + (mtl ? mtl_len : 0) + obj_len;
    unsigned char *buf = (unsigned char *)malloc(size);
    if (!buf || (mtl && mtl_len >= 0xFFFFu)) {
        g_failed = 1;
        free(buf);
        return;
    }
    buf[0] = (unsigned char)v;
    buf[1] = (unsigned char)(v >> 8);
    if (mtl) memcpy(buf + 2, mtl, mtl_len);
    memcpy(buf + 2 + (mtl ? mtl_len : 0), obj, obj_len);
    if (size > 8192) {
        fprintf(stderr, "make_seeds: %s is %zu bytes (> -max_len 8192)\n", name, size);
        g_failed = 1;
    }
    put("obj", name, buf, size);
    free(buf);
}

#define OBJ_SEED(name, mtl, obj) obj_seed(name, mtl, (mtl) ? strlen(mtl) : 0, obj, strlen(obj))

static char *read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf;
    long n;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET)) {
        fclose(f);
        return NULL;
    }
    buf = (char *)malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) *len = (size_t)n;
    return buf;
}

static void obj_seeds(const char *scenes)
{
    static const char mtl2[] =
        "# two materials\n"
        "newmtl white\nKd 0.7 0.7 0.7\nKs 0 0 0\nillum 1\n"
        "newmtl light\nKd 0.1\nKe 10 9 8\n"
        "newmtl red\nKd 0.6 0.05 0.05\n"
        "newmtl white\nKd 0.75 0.75 0.75\n";
    static const char quads[] =
        "mtllib scene.mtl\n"
        "o floor\nv 0 0 0\nv 0 0 1\nv 1 0 1\nv 1 0 0\nusemtl white\nf 1 2 3 4\n"
        "o ceiling\nv 0 1 0\nv 1 1 0\nv 1 1 1\nv 0 1 1\nusemtl light\nf -4 -3 -2 -1\n"
        "g left wall\nv 0 0 0\nv 0 1 0\nv 0 1 1\nv 0 0 1\nusemtl red\nf 9 10 11\nf 9 11 12\n";
    static const char vtvn[] =
        "\xEF\xBB\xBF# BOM, CRLF, vt/vn, negative indices, continuation\r\n"
        "v 0 0 0 1\r\nv 1 0 0 1.0 0.5 0.5 0.5\r\nv 1 1 0\r\nv 0 1 0\r\n"
        "vt 0 0\r\nvt 1 0\r\nvt 1 1\r\nvn 0 0 1\r\n"
        "f 1/1/1 2/2/1 3/3/1\r\n"
        "f -4//-1 -2//-1 \\\r\n -1//-1\r\n"
        "f 1/1 3/3 4/3\r\n"
        "s off\r\nl 1 2\r\np 3\r\n\x1a";
    static const char groups[] =
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
        "f 1 2 3\n"
        "g  a   b \t c\nf 1 3 4\n"
        "g\nf 1 2 4\n"
        "o a b c\nf 2 3 4\n"
        "g x#1 # a comment\nf 1 2 3 4\n";
    static const char numbers[] =
        "v 1e3 -2.5E-2 +.5\nv -0 0. 1e-38\nv 3.4e38 -3.4e38 12345678901234567890\n"
        "f 1 2 3\n";
    static const char cr_only[] = "v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r";
    static const char bad_index[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n";
    static const char bad_nan[] = "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    static const char bad_usemtl[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl nothere\nf 1 2 3\n";
    static const char bad_binary[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\0013\n";
    static const char bad_empty[] = "# nothing\nv 0 0 0\n";
    static const char mtl_bad[] = "Kd 1 1 1\nnewmtl late\nKd 0.5 0.5\n";
    static const char mtl_inf[] = "newmtl hot\nKe inf 1 1\n";
    static const char tri[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    /* Name collisions: an MTL "(default)" beside faces without usemtl (once two materials of
     * one name), and every spelling of the implicit group "default" and of one joined name. */
    static const char mtl_default[] = "newmtl red\nKd 0.9 0 0\nnewmtl  (default) \nKd 0.3\n";
    static const char tri_default[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nusemtl red\nf 1 2 3\n"
                                      "usemtl (default)\nf 1 2 3\n";
    static const char group_names[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\ng default\nf 1 2 3\n"
                                      "o default\nf 1 2 3\ng a  b\nf 1 2 3\ng\nf 1 2 3\no a b\nf 1 2 3\n"
                                      "o\nf 1 2 3\ng a\tb # c\nf 1 2 3\n";
    static const char degenerate[] = "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 1\n";
    char path[1024];
    char *cobj, *cmtl;
    size_t lobj = 0, lmtl = 0;

    OBJ_SEED("triangle-no-mtl.obj", NULL, tri);
    OBJ_SEED("quads-mtl.obj", mtl2, quads);
    OBJ_SEED("quads-no-mtl.obj", NULL, quads);
    OBJ_SEED("vt-vn-crlf-bom.obj", NULL, vtvn);
    OBJ_SEED("groups-comments.obj", "", groups);
    OBJ_SEED("numbers.obj", NULL, numbers);
    OBJ_SEED("cr-only.obj", NULL, cr_only);
    OBJ_SEED("degenerate.obj", NULL, degenerate);
    OBJ_SEED("err-index.obj", NULL, bad_index);
    OBJ_SEED("err-nan.obj", NULL, bad_nan);
    OBJ_SEED("err-usemtl.obj", mtl2, bad_usemtl);
    obj_seed("err-binary.obj", NULL, 0, bad_binary, sizeof bad_binary - 1);
    OBJ_SEED("err-empty.obj", NULL, bad_empty);
    OBJ_SEED("err-mtl-before-newmtl.obj", mtl_bad, tri);
    OBJ_SEED("err-mtl-inf.obj", mtl_inf, tri);
    OBJ_SEED("name-default-material.obj", mtl_default, tri_default);
    OBJ_SEED("name-default-group.obj", NULL, group_names);

    snprintf(path, sizeof path, "%s/cornell_box_holed_ceiling.obj", scenes);
    cobj = read_text(path, &lobj);
    snprintf(path, sizeof path, "%s/cornell_box.mtl", scenes);
    cmtl = read_text(path, &lmtl);
    if (cobj && cmtl) {
        obj_seed("cornell-box.obj", cmtl, lmtl, cobj, lobj);
    } else {
        fprintf(stderr, "make_seeds: no Cornell box under %s (skipped)\n", scenes);
    }
    free(cobj);
    free(cmtl);
}

/* ------------------------------------------------------------ bc1 */
static void bc1_seed(const char *name, const uint8_t block[8], int flags, const uint8_t *rgb)
{
    uint8_t buf[9 + 48];
    size_t size = 8;
    memcpy(buf, block, 8);
    if (flags >= 0) buf[size++] = (uint8_t)flags;
    if (rgb) {
        memcpy(buf + 9, rgb, 48);
        size = 9 + 48;
    }
    put("bc1", name, buf, size);
}

static void bc1_seeds(void)
{
    static const uint8_t zero[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    static const uint8_t ones[8] = {0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff};
    static const uint8_t four[8] = {0xff, 0xff, 0x00, 0x00, 0xe4, 0xe4, 0xe4, 0xe4};  /* 4-colour ramp */
    static const uint8_t three[8] = {0x00, 0x00, 0xff, 0xff, 0xe4, 0xe4, 0xe4, 0xe4}; /* 3-colour + black */
    static const uint8_t equal[8] = {0x10, 0x84, 0x10, 0x84, 0x1b, 0x1b, 0x1b, 0x1b}; /* c0 == c1 */
    static const uint8_t dark[8] = {0x01, 0x00, 0x00, 0x00, 0xaa, 0x55, 0xff, 0x00};  /* tiny B */
    static const uint8_t green[8] = {0x20, 0x00, 0x00, 0x00, 0x4e, 0x4e, 0x4e, 0x4e}; /* tiny G */
    uint8_t rgb[48], blk[8];
    int t, level;
    char name[64];

    bc1_seed("zero", zero, -1, NULL);
    bc1_seed("ones", ones, -1, NULL);
    bc1_seed("four-colour", four, -1, NULL);
    bc1_seed("three-colour", three, 1, NULL);
    bc1_seed("equal-endpoints", equal, 2, NULL);
    bc1_seed("dark-blue", dark, -1, NULL);
    bc1_seed("dark-green", green, 3, NULL);

    /* a smooth ramp, a ramp with zero texels, two colours with zeros, noise-like */
    for (t = 0; t < 16; ++t) {
        rgb[3 * t] = (uint8_t)(40 + 12 * t);
        rgb[3 * t + 1] = (uint8_t)(200 - 9 * t);
        rgb[3 * t + 2] = (uint8_t)(90 + (t % 4) * 20);
    }
    for (level = 0; level <= RAD_BC1_LEVEL_MAX; ++level) {
        rad__bc1_encode_block(rgb, level, blk);
        snprintf(name, sizeof name, "ramp-level%d", level);
        bc1_seed(name, blk, level, rgb);
    }
    for (t = 0; t < 16; t += 3) rgb[3 * t] = rgb[3 * t + 1] = rgb[3 * t + 2] = 0;
    rad__bc1_encode_block(rgb, 1, blk);
    bc1_seed("ramp-zeros-level1", blk, 4 | 1, rgb);
    for (t = 0; t < 16; ++t) {
        int on = (t * 7) % 3;
        rgb[3 * t] = on == 0 ? 0 : on == 1 ? 250 : 3;
        rgb[3 * t + 1] = on == 0 ? 0 : on == 1 ? 128 : 1;
        rgb[3 * t + 2] = on == 0 ? 0 : on == 1 ? 7 : 0;
    }
    rad__bc1_encode_block(rgb, 2, blk);
    bc1_seed("two-colours-zeros-level2", blk, 2, rgb);
    for (t = 0; t < 48; ++t) rgb[t] = (uint8_t)((t * 97 + 13) ^ (t * 31));
    rad__bc1_encode_block(rgb, 0, blk);
    bc1_seed("noise-level0", blk, 4, rgb);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: make_seeds DIR [SCENES_DIR]\n");
        return 2;
    }
    g_dir = argv[1];
    radb_seeds();
    obj_seeds(argc > 2 ? argv[2] : "scenes/cornell_box");
    bc1_seeds();
    return g_failed;
}
