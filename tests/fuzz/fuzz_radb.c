/* fuzz_radb.c - libFuzzer harness for the .radb reader (rad_bake_load_memory).
 *
 * Every input is loaded twice: as it is, and as a "repaired" copy whose header file size,
 * section CRCs, table CRC and header CRC are recomputed (otherwise almost every mutation
 * stops at the first CRC and the section parsers are never reached).
 *
 * Invariants checked (a failure aborts, which libFuzzer reports as a crash):
 *  - the loader returns RAD_OK with a bake, or a known negative error code with *out NULL;
 *  - on RAD_OK: rad_bake_save_memory succeeds (size query, then the same size written), the
 *    saved bytes load again with the same patch count and info, and saving that second bake
 *    gives byte-identical output (the writer's output is a fixed point of load + save);
 *  - the loaded bake is usable by every read-only API without a sanitizer report: patches
 *    (voxel inside the grid, area > 0, axis <= 5), scene info and ray queries, every matrix
 *    view through the reference multiply (each BC1 decoder too), the CPU backend, direct
 *    light, gather, the log image, the exact solve and a BC1 re-compression (small bakes)
 *    whose result must again survive save + load.
 * Work per input is bounded by the input size (n^2 at most); nothing bakes. */
#include "rad.h"
#include "bc1.h"
#include "internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_CHECK(cond, ...)                                                                 \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            fprintf(stderr, "fuzz_radb: %s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                                     \
            fputc('\n', stderr);                                                              \
            abort();                                                                          \
        }                                                                                     \
    } while (0)

static int known_error(rad_result r)
{
    return r < 0 && r >= RAD_ERROR_NO_MATRIX;
}

static uint32_t rd32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static uint64_t rd64(const uint8_t *b)
{
    return (uint64_t)rd32(b) | ((uint64_t)rd32(b + 4) << 32);
}

static void wr32(uint8_t *b, uint32_t v)
{
    b[0] = (uint8_t)v;
    b[1] = (uint8_t)(v >> 8);
    b[2] = (uint8_t)(v >> 16);
    b[3] = (uint8_t)(v >> 24);
}

static void wr64(uint8_t *b, uint64_t v)
{
    wr32(b, (uint32_t)v);
    wr32(b + 4, (uint32_t)(v >> 32));
}

/* Recomputes what a CRC or the file size guards, where the fields can be located. */
static void repair(uint8_t *d, size_t size)
{
    uint32_t count, i;
    if (size < 64) return;
    wr64(d + 24, (uint64_t)size);
    count = rd32(d + 16);
    if (count >= 1 && count <= 64 && 64u + (size_t)count * 32u <= size) {
        for (i = 0; i < count; ++i) {
            uint8_t *e = d + 64 + (size_t)i * 32;
            uint64_t off = rd64(e + 8), sz = rd64(e + 16);
            if (off <= size && sz <= size - off) wr32(e + 24, rad__crc32(0, d + off, (size_t)sz));
        }
        wr32(d + 36, rad__crc32(0, d + 64, (size_t)count * 32));
    }
    wr32(d + 32, 0);
    wr32(d + 32, rad__crc32(0, d, 64));
}

static uint8_t *save_all(const rad_bake *b, size_t *size)
{
    size_t need = 0, got = 0;
    uint8_t *buf;
    rad_result r = rad_bake_save_memory(b, NULL, 0, &need);
    FUZZ_CHECK(r == RAD_OK, "size query of a loaded bake: %d (%s)", (int)r, rad_result_string(r));
    FUZZ_CHECK(need >= 64, "saved size %zu", need);
    buf = (uint8_t *)malloc(need);
    FUZZ_CHECK(buf != NULL, "malloc(%zu)", need);
    if (need > 1) {
        r = rad_bake_save_memory(b, buf, need - 1, &got);
        FUZZ_CHECK(r == RAD_ERROR_SIZE_MISMATCH, "save into a short buffer: %d", (int)r);
    }
    r = rad_bake_save_memory(b, buf, need, &got);
    FUZZ_CHECK(r == RAD_OK, "save of a loaded bake: %d (%s)", (int)r, rad_result_string(r));
    FUZZ_CHECK(got == need, "saved %zu bytes, size query said %zu", got, need);
    *size = got;
    return buf;
}

static void same_info(const rad_bake_info *a, const rad_bake_info *b)
{
    int k;
    FUZZ_CHECK(a->patch_count == b->patch_count, "patch count %u vs %u", a->patch_count, b->patch_count);
    FUZZ_CHECK(a->format == b->format, "format %u vs %u", a->format, b->format);
    FUZZ_CHECK(a->bounces == b->bounces, "bounces %u vs %u", a->bounces, b->bounces);
    FUZZ_CHECK(a->samples_total == b->samples_total, "samples");
    FUZZ_CHECK(a->outlier_count == b->outlier_count, "outliers");
    FUZZ_CHECK(a->bytes_s == b->bytes_s && a->bytes_f == b->bytes_f && a->bytes_matrix == b->bytes_matrix,
               "bytes");
    FUZZ_CHECK(a->has_camera == b->has_camera, "has_camera");
    FUZZ_CHECK(a->voxel_size == b->voxel_size, "voxel size");
    for (k = 0; k < 3; ++k) FUZZ_CHECK(a->grid[k] == b->grid[k], "grid");
}

/* The loaded bake through every read-only consumer. */
static void exercise(const rad_bake *b, int depth)
{
    rad_bake_info info;
    rad_scene_info si;
    const rad_scene *scene;
    rad_patch *patches;
    size_t n = 0, i, got = 0;
    float *pos, *nrm, *direct, *out;
    double *y;
    rad_matrix m;
    uint32_t kind;
    rad_result r;
    int k;

    FUZZ_CHECK(rad_bake_get_info(b, &info) == RAD_OK, "get_info");
    FUZZ_CHECK(rad_bake_get_patches(b, NULL, 0, &n) == RAD_OK, "patch count query");
    FUZZ_CHECK(n == info.patch_count && n > 0, "patches %zu, info %u", n, info.patch_count);
    patches = (rad_patch *)calloc(n, sizeof *patches);
    pos = (float *)calloc(n, 3 * sizeof(float));
    nrm = (float *)calloc(n, 3 * sizeof(float));
    direct = (float *)calloc(n, 3 * sizeof(float));
    out = (float *)calloc(n, 3 * sizeof(float));
    y = (double *)calloc(n, 3 * sizeof(double));
    FUZZ_CHECK(patches && pos && nrm && direct && out && y, "malloc");
    FUZZ_CHECK(rad_bake_get_patches(b, patches, n, &got) == RAD_OK && got == n, "get_patches");
    for (i = 0; i < n; ++i) {
        const rad_patch *p = &patches[i];
        FUZZ_CHECK(p->area > 0.0f, "patch %zu area %g", i, (double)p->area);
        FUZZ_CHECK(p->axis <= 5, "patch %zu axis %u", i, p->axis);
        for (k = 0; k < 3; ++k) {
            FUZZ_CHECK(p->voxel[k] < info.grid[k], "patch %zu voxel[%d] %u >= grid %u", i, k, p->voxel[k],
                       info.grid[k]);
            pos[3 * i + k] = p->position[k];
            nrm[3 * i + k] = p->normal[k];
        }
    }

    scene = rad_bake_scene(b);
    FUZZ_CHECK(scene != NULL, "bake without scene");
    FUZZ_CHECK(rad_scene_get_info(scene, &si) == RAD_OK && si.triangle_count > 0, "scene info");
    {
        /* lightmap UVs (UVS): present as info says, finite as the reader promised */
        float uv[6];
        uint32_t t;
        FUZZ_CHECK((rad_scene_get_triangle_uvs(scene, 0, uv) == RAD_OK) == (si.has_uvs != 0), "has_uvs");
        for (t = 0; si.has_uvs && t < si.triangle_count; ++t) {
            FUZZ_CHECK(rad_scene_get_triangle_uvs(scene, t, uv) == RAD_OK, "triangle uvs");
            for (k = 0; k < 6; ++k) FUZZ_CHECK(rad__isfinite(uv[k]), "triangle %u uv %g", t, (double)uv[k]);
        }
    }
    {
        size_t rays = n < 16 ? n : 16;
        rad_hit hits[16];
        float dirs[48];
        for (i = 0; i < 3 * rays; ++i) dirs[i] = -nrm[i];
        r = rad_scene_intersect(scene, rays, pos, dirs, NULL, hits);
        FUZZ_CHECK(known_error(r) || r == RAD_OK, "intersect %d", (int)r);
        for (i = 0; i < rays && r == RAD_OK; ++i)
            FUZZ_CHECK(hits[i].triangle == UINT32_MAX || hits[i].triangle < si.triangle_count, "hit triangle");
    }

    /* direct light: one point light above the scene, no emitters (cost: one ray per sample) */
    {
        rad_light light;
        rad_direct_desc dd;
        memset(&light, 0, sizeof light);
        memset(&dd, 0, sizeof dd);
        light.type = RAD_LIGHT_POINT;
        for (k = 0; k < 3; ++k) {
            light.position[k] = 0.5f * (si.bounds_min[k] + si.bounds_max[k]);
            light.intensity[k] = 1.0f;
        }
        light.position[1] = si.bounds_max[1] + 0.25f * (si.bounds_max[1] - si.bounds_min[1]) + 0.01f;
        dd.lights = &light;
        dd.light_count = 1;
        dd.skip_emitters = 1;
        dd.visibility = RAD_VISIBILITY_BVH;
        r = rad_bake_direct(b, &dd, direct);
        FUZZ_CHECK(known_error(r) || r == RAD_OK, "direct %d", (int)r);
        if (r != RAD_OK)
            for (i = 0; i < 3 * n; ++i) direct[i] = 1.0f;
        if (si.emissive_triangles && (uint64_t)si.emissive_triangles * info.samples_total <= 4096) {
            float *d2 = (float *)calloc(n, 3 * sizeof(float));
            FUZZ_CHECK(d2 != NULL, "malloc");
            dd.skip_emitters = 0;
            dd.emitter_samples = 1;
            dd.light_count = 0;
            dd.lights = NULL;
            r = rad_bake_direct(b, &dd, d2);
            FUZZ_CHECK(known_error(r) || r == RAD_OK, "direct (emitters) %d", (int)r);
            free(d2);
        }
    }

    r = rad_bake_gather(b, n, pos, nrm, direct, out);
    FUZZ_CHECK(r == RAD_OK, "gather %d", (int)r);

    /* matrices: reference multiply, then the CPU backend */
    for (kind = RAD_MATRIX_RGB_F32; kind <= RAD_MATRIX_BC1; ++kind) {
        rad_device_desc dv;
        rad_device *dev = NULL;
        r = rad_bake_get_matrix(b, kind, &m);
        if (r == RAD_ERROR_NO_MATRIX) continue;
        FUZZ_CHECK(r == RAD_OK, "get_matrix(%u) %d", kind, (int)r);
        FUZZ_CHECK(m.n == n, "matrix n %u", m.n);
        /* A loaded bake may say any bounce count >= 1 (up to 2^32-2): the naive variant then
         * does that many n^2 products per multiply. Keep it short here. */
        if (kind == RAD_MATRIX_FORM_FACTORS_F32 && m.bounces > 3) m.bounces = 3;
        r = rad_matrix_multiply_reference(&m, direct, y);
        FUZZ_CHECK(r == RAD_OK, "multiply_reference(kind %u) %d (%s)", kind, (int)r, rad_result_string(r));
        if (kind == RAD_MATRIX_BC1) {
            int dec;
            for (dec = 0; dec < RAD_BC1_DECODER_COUNT; ++dec) {
                r = rad__bc1_multiply_reference_ex(&m, dec, direct, y);
                FUZZ_CHECK(r == RAD_OK, "bc1 multiply decoder %d: %d", dec, (int)r);
            }
        }
        memset(&dv, 0, sizeof dv);
        dv.backend = RAD_BACKEND_CPU;
        r = rad_device_create(&dv, &dev);
        FUZZ_CHECK(r == RAD_OK && dev, "cpu device %d", (int)r);
        r = rad_device_upload_matrix(dev, &m);
        FUZZ_CHECK(known_error(r) || r == RAD_OK, "upload %d", (int)r);
        if (r == RAD_OK) {
            r = rad_device_relight(dev, direct, 3 * n, out, 3 * n);
            FUZZ_CHECK(r == RAD_OK, "relight(kind %u) %d (%s)", kind, (int)r, rad_result_string(r));
        }
        rad_device_destroy(dev);
    }

    /* the log image of a compressed bake, decoded and (with float S) before BC1 */
    if (info.format == RAD_FORMAT_BC1) {
        uint32_t side = 0;
        int decoded;
        FUZZ_CHECK(rad_bake_log_image(b, 1, NULL, 0, &side) == RAD_OK, "log image size");
        FUZZ_CHECK(side >= n && side % 4 == 0 && side < n + 4, "log image side %u for n %zu", side, n);
        for (decoded = 0; decoded <= 1; ++decoded) {
            size_t bytes = (size_t)side * side * 3;
            uint8_t *img = (uint8_t *)malloc(bytes);
            FUZZ_CHECK(img != NULL, "malloc");
            r = rad_bake_log_image(b, decoded, img, bytes, &side);
            FUZZ_CHECK(r == RAD_OK || (decoded == 0 && r == RAD_ERROR_NO_MATRIX && info.bytes_s == 0),
                       "log image (decoded %d) %d", decoded, (int)r);
            free(img);
        }
    }

    if (info.bytes_f && n <= 64) {
        r = rad_bake_solve_exact(b, direct, y);
        FUZZ_CHECK(known_error(r) || r == RAD_OK, "solve_exact %d", (int)r);
    }

    /* Re-compression of a small float bake: whatever it returns, a bake it makes must save
     * and load again (the writer may never produce a file the reader refuses). */
    if (depth == 0 && info.bytes_s && n <= 32) {
        rad_compress_desc cd;
        rad_bake *c = NULL;
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.reorder = RAD_REORDER_CURVE;
        cd.quality = RAD_QUALITY_FAST;
        r = rad_bake_compress(b, &cd, &c);
        FUZZ_CHECK(known_error(r) || r == RAD_OK, "compress %d", (int)r);
        if (r == RAD_OK) {
            size_t sz;
            uint8_t *buf = save_all(c, &sz);
            rad_bake *c2 = NULL;
            r = rad_bake_load_memory(buf, sz, NULL, &c2);
            FUZZ_CHECK(r == RAD_OK, "reload of a re-compressed bake: %d (%s)", (int)r, rad_result_string(r));
            FUZZ_CHECK(rad_bake_get_info(c2, &info) == RAD_OK && info.patch_count == n, "re-compressed n");
            exercise(c2, depth + 1);
            rad_bake_destroy(c2);
            free(buf);
        } else {
            FUZZ_CHECK(c == NULL, "compress failed but returned a bake");
        }
        rad_bake_destroy(c);
    }

    free(patches);
    free(pos);
    free(nrm);
    free(direct);
    free(out);
    free(y);
}

static void check_load(const uint8_t *data, size_t size)
{
    rad_hooks hooks;
    rad_bake *b = (rad_bake *)&hooks, *b2 = NULL;
    rad_bake_info i1, i2;
    rad_result r;
    uint8_t *s1, *s2;
    size_t z1, z2;

    memset(&hooks, 0, sizeof hooks); /* default allocator */
    r = rad_bake_load_memory(data, size, &hooks, &b);
    if (r != RAD_OK) {
        FUZZ_CHECK(known_error(r), "unknown result %d", (int)r);
        FUZZ_CHECK(b == NULL, "error %d but *out was not cleared", (int)r);
        FUZZ_CHECK(rad_result_string(r)[0] != '\0', "empty result string");
        return;
    }
    FUZZ_CHECK(b != NULL, "RAD_OK without a bake");
    FUZZ_CHECK(rad_bake_get_info(b, &i1) == RAD_OK, "info");

    s1 = save_all(b, &z1);
    r = rad_bake_load_memory(s1, z1, &hooks, &b2);
    FUZZ_CHECK(r == RAD_OK, "re-load of the re-saved bake: %d (%s)", (int)r, rad_result_string(r));
    FUZZ_CHECK(rad_bake_get_info(b2, &i2) == RAD_OK, "info 2");
    same_info(&i1, &i2);
    s2 = save_all(b2, &z2);
    FUZZ_CHECK(z1 == z2 && memcmp(s1, s2, z1) == 0, "save(load(save(x))) differs from save(x): %zu vs %zu bytes",
               z1, z2);

    exercise(b, 0);

    free(s1);
    free(s2);
    rad_bake_destroy(b2);
    rad_bake_destroy(b);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    check_load(data, size);
    if (size >= 64) {
        uint8_t *copy = (uint8_t *)malloc(size);
        if (!copy) return 0;
        memcpy(copy, data, size);
        repair(copy, size);
        if (memcmp(copy, data, size) != 0) check_load(copy, size);
        free(copy);
    }
    return 0;
}
