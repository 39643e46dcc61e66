/* test_bad_inputs.c - the bad-input catalogue of the library (docs/robustness.md).
 *
 * Every case feeds one malformed input to the library and asserts the EXACT rad_result it
 * returns, that nothing is handed back on failure, and that no allocation made through the
 * hooks is still alive afterwards (a counting allocator wraps every call). Cases:
 *   - OBJ/MTL text through tools/lib/obj.c + rad_scene_create (what `rad bake` does),
 *   - rad_scene_desc arrays given directly,
 *   - .radb files: a small valid bake (float + F, and BC1) is saved with
 *     rad_bake_save_memory, its section table parsed here, and then truncated at every
 *     boundary and inside every section, every header field and table entry corrupted,
 *     CRCs broken, or values corrupted with all CRCs recomputed (CRC-32 implemented here)
 *     so that the checks behind the CRCs are reached,
 *   - lights, bake/compress parameters, save targets.
 * Each case prints "case NAME -> CODE (string)" and a PASS/FAIL line. */
#include "rad.h"
#include "obj.h"
#include "sceneio.h"
#include "helpers.h"
#include "test.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

/* ------------------------------------------------------------ counting allocator */
typedef struct counter {
    long live;
    long total;
} counter;

static void *count_alloc(size_t size, void *user)
{
    counter *c = (counter *)user;
    void *p = malloc(size);
    if (p) {
        c->live++;
        c->total++;
    }
    return p;
}

static void count_free(void *p, void *user)
{
    counter *c = (counter *)user;
    if (p) c->live--;
    free(p);
}

static counter g_count;
static rad_hooks g_hooks;

static void hooks_init(void)
{
    memset(&g_hooks, 0, sizeof g_hooks);
    g_hooks.allocator.alloc = count_alloc;
    g_hooks.allocator.free = count_free;
    g_hooks.allocator.user = &g_count;
}

/* ------------------------------------------------------------ cases, each in a child process */
/* A case runs in a forked child with a watchdog, so a crash or a hang in the library is
 * reported as a failed case (and does not stop the catalogue). The child sends back the
 * code and the number of hook allocations still alive after the call. */
#define OUT_NOT_NULL 1000  /* pseudo-code: an error was returned but *out was not NULL */
#define FILE_LEFT 1001     /* pseudo-code: a failed save left a file behind */
#define CASE_TIMEOUT_S 10

static int g_cases = 0;
static char g_name[256];

static pid_t case_fork(int fd[2])
{
    pid_t pid;
    fflush(stdout);
    if (pipe(fd) != 0) return -1;
    pid = fork();
    if (pid == 0) {
        close(fd[0]);
        alarm(CASE_TIMEOUT_S);
    }
    return pid;
}

static void case_child_end(int fd[2], rad_result r, long leaked)
{
    long msg[2];
    ssize_t w;
    msg[0] = r;
    msg[1] = leaked;
    fflush(stdout);
    w = write(fd[1], msg, sizeof msg);
    _exit(w == (ssize_t)sizeof msg ? 0 : 3);
}

static void case_parent_end(const char *name, rad_result expected, pid_t pid, int fd[2])
{
    long msg[2] = {0, 0};
    size_t got = 0;
    int status = 0;
    snprintf(g_name, sizeof g_name, "bad: %s", name);
    TEST_BEGIN(g_name);
    if (pid < 0) {
        CHECK(0, "fork failed: %s", strerror(errno));
        TEST_END();
        return;
    }
    close(fd[1]);
    while (got < sizeof msg) {
        ssize_t n = read(fd[0], (char *)msg + got, sizeof msg - got);
        if (n <= 0) break;
        got += (size_t)n;
    }
    close(fd[0]);
    waitpid(pid, &status, 0);
    if (got != sizeof msg || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        int sig = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
        printf("case %-58s -> %s\n", name, sig == SIGALRM ? "HANG (killed after the watchdog)" : "CRASH");
        CHECK(0, "the call did not return: %s (signal %d)", sig == SIGALRM ? "hang" : "crash", sig);
    } else {
        rad_result r = (rad_result)msg[0];
        printf("case %-58s -> %4d (%s)\n", name, (int)r,
               r == OUT_NOT_NULL ? "error but *out not NULL" : r == FILE_LEFT ? "file left behind" : rad_result_string(r));
        CHECK_RESULT(r, expected);
        CHECK(msg[1] == 0, "%ld allocation(s) leaked", msg[1]);
    }
    TEST_END();
    g_cases++;
}

/* Runs expr (a rad_result) in a child and checks it against expected. */
#define CASE(name, expected, expr)                                                          \
    do {                                                                                    \
        int fd_[2];                                                                         \
        pid_t pid_ = case_fork(fd_);                                                        \
        if (pid_ == 0) {                                                                    \
            long live_ = g_count.live;                                                      \
            rad_result r_ = (expr);                                                         \
            case_child_end(fd_, r_, g_count.live - live_);                                  \
        }                                                                                   \
        case_parent_end((name), (expected), pid_, fd_);                                     \
    } while (0)

/* ------------------------------------------------------------ .radb layout (as radb.c documents it) */
#define HDR 64u
#define ENTRY 32u
enum { S_INFO = 1, S_SCENE, S_PATCHES, S_SAMPLES, S_S, S_F, S_COMP, S_PERM, S_BC1, S_OUTLIERS, S_ROW_SCALE };
static const char *sec_name(uint32_t t)
{
    static const char *names[] = {"?", "INFO", "SCENE", "PATCHES", "SAMPLES", "S", "F",
                                  "COMP", "PERM", "BC1", "OUTLIERS", "ROW_SCALE"};
    return t <= 11 ? names[t] : "unknown";
}

typedef struct file {
    unsigned char *d;
    size_t size;
    uint32_t count;
    uint32_t type[64];
    uint64_t off[64], len[64];
} file;

static int parse(file *f)
{
    uint32_t i;
    if (f->size < HDR) return 0;
    f->count = rad_test_rd32(f->d + 16);
    if (f->count == 0 || f->count > 64 || HDR + (size_t)f->count * ENTRY > f->size) return 0;
    for (i = 0; i < f->count; ++i) {
        const unsigned char *e = f->d + HDR + (size_t)i * ENTRY;
        f->type[i] = rad_test_rd32(e);
        f->off[i] = rad_test_rd64(e + 8);
        f->len[i] = rad_test_rd64(e + 16);
    }
    return 1;
}

static int find(const file *f, uint32_t type)
{
    uint32_t i;
    for (i = 0; i < f->count; ++i)
        if (f->type[i] == type) return (int)i;
    return -1;
}

static unsigned char *entry(unsigned char *d, uint32_t i) { return d + HDR + (size_t)i * ENTRY; }

static void fix_table_crc(unsigned char *d, uint32_t count)
{
    rad_test_wr32(d + 36, rad_test_crc32(d + HDR, (size_t)count * ENTRY));
    rad_test_radb_fix_header_crc(d);
}
/* Recomputes section i's CRC from its bytes, then the table and header CRCs. */
static void fix_section(const file *f, unsigned char *d, uint32_t i)
{
    rad_test_wr32(entry(d, i) + 24, rad_test_crc32(d + f->off[i], (size_t)f->len[i]));
    fix_table_crc(d, f->count);
}

static unsigned char *dup_buf(const file *f)
{
    unsigned char *c = (unsigned char *)malloc(f->size);
    if (c) memcpy(c, f->d, f->size);
    return c;
}

static rad_result load_once(const unsigned char *buf, size_t size)
{
    rad_bake *b = (rad_bake *)&g_count; /* must be overwritten */
    rad_result r = rad_bake_load_memory(buf, size, &g_hooks, &b);
    if (r == RAD_OK) rad_bake_destroy(b);
    else if (b != NULL) r = OUT_NOT_NULL;
    return r;
}

static void load_case(const char *name, const unsigned char *buf, size_t size, rad_result expected)
{
    CASE(name, expected, load_once(buf, size));
}

/* Mutation of one 32-bit word at byte offset `at` inside section `type`, CRCs recomputed. */
static void word_case(const file *f, const char *name, uint32_t type, size_t at, uint32_t value,
                      rad_result expected)
{
    int i = find(f, type);
    unsigned char *c;
    if (i < 0) {
        TEST_SKIP(name, "section missing");
        return;
    }
    c = dup_buf(f);
    rad_test_wr32(c + f->off[i] + at, value);
    fix_section(f, c, (uint32_t)i);
    load_case(name, c, f->size, expected);
    free(c);
}

static void float_case(const file *f, const char *name, uint32_t type, size_t at, float value,
                       rad_result expected)
{
    uint32_t u;
    memcpy(&u, &value, 4);
    word_case(f, name, type, at, u, expected);
}

/* ------------------------------------------------------------ OBJ / MTL cases */
/* Loads OBJ (+ MTL) text like the CLI, then builds the scene: the first error. */
static rad_result obj_scene(const char *obj, const char *mtl, char *err, size_t errn)
{
    rad_obj o;
    rad_scene_desc d;
    rad_scene *s = NULL;
    rad_result r;
    memset(&o, 0, sizeof o);
    err[0] = '\0';
    r = rad_obj_load_memory(obj, strlen(obj), mtl, mtl ? strlen(mtl) : 0, &o, err, errn);
    if (r) return r;
    memset(&d, 0, sizeof d);
    d.positions = o.positions;
    d.vertex_count = o.vertex_count;
    d.indices = o.indices;
    d.triangle_count = o.triangle_count;
    d.triangle_materials = o.tri_material;
    d.materials = o.materials;
    d.material_count = o.material_count;
    d.hooks = g_hooks;
    r = rad_scene_create(&d, &s);
    if (r == RAD_OK) rad_scene_destroy(s);
    else if (s) r = OUT_NOT_NULL;
    rad_obj_free(&o);
    return r;
}

static rad_result obj_once(const char *obj, const char *mtl)
{
    char err[512];
    rad_result r = obj_scene(obj, mtl, err, sizeof err);
    if (err[0]) printf("  message: %s\n", err);
    return r;
}

static void obj_case(const char *name, const char *obj, const char *mtl, rad_result expected)
{
    CASE(name, expected, obj_once(obj, mtl));
}

#define TRI "v 0 0 0\nv 1 0 0\nv 0 1 0\n"

static rad_result obj_mem_once(const char *buf, size_t len)
{
    rad_obj o;
    char err[512];
    rad_result r;
    memset(&o, 0, sizeof o);
    r = rad_obj_load_memory(buf, len, NULL, 0, &o, err, sizeof err);
    if (r) printf("  message: %s\n", err);
    rad_obj_free(&o);
    return r;
}

static rad_result obj_file_once(const char *path)
{
    rad_obj o;
    char err[512];
    rad_result r;
    memset(&o, 0, sizeof o);
    r = rad_obj_load_file(path, &o, err, sizeof err);
    if (r) printf("  message: %s\n", err);
    rad_obj_free(&o);
    return r;
}

static void obj_cases(void)
{
    static const char garbage[] = "\x7f" "ELF\x02\x01\x01\x00\x00\x00\x00\x00\x00\x00\x00\x00\x03\x00>\x00";
    char bin[sizeof garbage + 16];
    obj_case("obj: NaN coordinate", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", NULL, RAD_ERROR_NONFINITE);
    obj_case("obj: Inf coordinate", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", NULL, RAD_ERROR_NONFINITE);
    obj_case("obj: -Inf coordinate", "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n", NULL, RAD_ERROR_NONFINITE);
    obj_case("obj: huge coordinate 1e39 (overflows float)", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n", NULL,
             RAD_ERROR_NONFINITE);
    obj_case("obj: face index 0", TRI "f 0 1 2\n", NULL, RAD_ERROR_BAD_INDEX);
    obj_case("obj: face index beyond vertex count", TRI "f 1 2 4\n", NULL, RAD_ERROR_BAD_INDEX);
    obj_case("obj: negative face index beyond start", TRI "f -1 -2 -4\n", NULL, RAD_ERROR_BAD_INDEX);
    obj_case("obj: face index 2^32+1 (wraps to 1 if truncated)", TRI "f 4294967297 2 3\n", NULL,
             RAD_ERROR_BAD_INDEX);
    obj_case("mtl: malformed Kd number", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd 0.5 abc 0.5\n",
             RAD_ERROR_FORMAT);
    obj_case("mtl: Kd with 2 numbers", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd 0.5 0.5\n", RAD_ERROR_FORMAT);
    obj_case("mtl: NaN Kd", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd nan 0.5 0.5\n", RAD_ERROR_NONFINITE);
    obj_case("obj: usemtl of an undefined material", "usemtl nothere\n" TRI "f 1 2 3\n", "newmtl m\nKd 0.5\n",
             RAD_ERROR_FORMAT);
    obj_case("mtl: albedo Kd 1.5 > 1", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd 1.5 0.5 0.5\n",
             RAD_ERROR_BAD_MATERIAL);
    obj_case("mtl: albedo Kd -0.1 < 0", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd -0.1 0.5 0.5\n",
             RAD_ERROR_BAD_MATERIAL);
    obj_case("mtl: albedo Kd 1 (closed interval end)", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd 1\n",
             RAD_ERROR_BAD_MATERIAL);
    obj_case("mtl: negative emission Ke -1", "usemtl m\n" TRI "f 1 2 3\n", "newmtl m\nKd 0.5\nKe 1 -1 1\n",
             RAD_ERROR_BAD_MATERIAL);
    obj_case("obj: empty file", "", NULL, RAD_ERROR_EMPTY_SCENE);
    obj_case("obj: only comments and vertices, no face", "# nothing\n" TRI, NULL, RAD_ERROR_EMPTY_SCENE);
    obj_case("obj: only degenerate triangles", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 0 0\nf 1 2 3\nf 1 1 2\nf 1 4 2\n",
             NULL, RAD_ERROR_EMPTY_SCENE);
    obj_case("obj: malformed number in v", "v 0 0 0\nv 1 0x 0\nv 0 1 0\nf 1 2 3\n", NULL, RAD_ERROR_FORMAT);
    obj_case("obj: face with 2 vertices", TRI "f 1 2\n", NULL, RAD_ERROR_FORMAT);

    /* Binary data: an ELF-like header (NUL bytes), through the length-aware entry point. */
    memcpy(bin, garbage, sizeof garbage);
    CASE("obj: binary garbage (ELF header)", RAD_ERROR_FORMAT, obj_mem_once(bin, sizeof garbage - 1));
}

/* Files: a missing mtllib, a missing OBJ. */
static void obj_file_cases(const char *dir)
{
    char path[1024];
    FILE *f;
    snprintf(path, sizeof path, "%s/missing_mtl.obj", dir);
    f = fopen(path, "w");
    if (!f) {
        TEST_SKIP("bad: obj: missing MTL file", "cannot write a temporary file");
        return;
    }
    fputs("mtllib does_not_exist.mtl\nusemtl m\n" TRI "f 1 2 3\n", f);
    fclose(f);
    CASE("obj: missing MTL file", RAD_ERROR_IO, obj_file_once(path));
    remove(path);
    snprintf(path, sizeof path, "%s/no_such.obj", dir);
    CASE("obj: missing OBJ file", RAD_ERROR_IO, obj_file_once(path));
}

/* ------------------------------------------------------------ scene arrays given directly */
static rad_result desc_once(const float *pos, size_t nv, const uint32_t *idx, size_t nt, const uint32_t *tm,
                            const rad_material *mat, size_t nm)
{
    rad_scene_desc d;
    rad_scene *s = (rad_scene *)&g_count;
    rad_result r;
    memset(&d, 0, sizeof d);
    d.positions = pos;
    d.vertex_count = nv;
    d.indices = idx;
    d.triangle_count = nt;
    d.triangle_materials = tm;
    d.materials = mat;
    d.material_count = nm;
    d.hooks = g_hooks;
    r = rad_scene_create(&d, &s);
    if (r == RAD_OK) rad_scene_destroy(s);
    else if (s != NULL) r = OUT_NOT_NULL;
    return r;
}

static void desc_case(const char *name, const float *pos, size_t nv, const uint32_t *idx, size_t nt,
                      const uint32_t *tm, const rad_material *mat, size_t nm, rad_result expected)
{
    CASE(name, expected, desc_once(pos, nv, idx, nt, tm, mat, nm));
}

static void scene_desc_cases(void)
{
    float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t idx[3] = {0, 1, 2}, bad_idx[3] = {0, 1, 3}, tm_bad[1] = {1};
    rad_material good = {{0.5f, 0.5f, 0.5f}, {0, 0, 0}}, m;
    float p2[9];
    rad_scene *s = NULL;
    memcpy(p2, pos, sizeof p2);
    p2[4] = (float)strtod("nan", NULL);
    desc_case("scene: NaN position", p2, 3, idx, 1, NULL, &good, 1, RAD_ERROR_NONFINITE);
    memcpy(p2, pos, sizeof p2);
    p2[0] = (float)strtod("inf", NULL);
    desc_case("scene: Inf position", p2, 3, idx, 1, NULL, &good, 1, RAD_ERROR_NONFINITE);
    desc_case("scene: vertex index out of range", pos, 3, bad_idx, 1, NULL, &good, 1, RAD_ERROR_BAD_INDEX);
    desc_case("scene: material index out of range", pos, 3, idx, 1, tm_bad, &good, 1, RAD_ERROR_BAD_INDEX);
    m = good;
    m.albedo[1] = (float)strtod("nan", NULL);
    desc_case("scene: NaN albedo", pos, 3, idx, 1, NULL, &m, 1, RAD_ERROR_NONFINITE);
    m = good;
    m.emission[2] = (float)strtod("inf", NULL);
    desc_case("scene: Inf emission", pos, 3, idx, 1, NULL, &m, 1, RAD_ERROR_NONFINITE);
    m = good;
    m.albedo[0] = 1.5f;
    desc_case("scene: albedo 1.5", pos, 3, idx, 1, NULL, &m, 1, RAD_ERROR_BAD_MATERIAL);
    m = good;
    m.albedo[2] = -0.1f;
    desc_case("scene: albedo -0.1", pos, 3, idx, 1, NULL, &m, 1, RAD_ERROR_BAD_MATERIAL);
    m = good;
    m.emission[0] = -1e-3f;
    desc_case("scene: negative emission", pos, 3, idx, 1, NULL, &m, 1, RAD_ERROR_BAD_MATERIAL);
    desc_case("scene: no triangles", pos, 3, idx, 0, NULL, &good, 1, RAD_ERROR_EMPTY_SCENE);
    desc_case("scene: no materials", pos, 3, idx, 1, NULL, &good, 0, RAD_ERROR_INVALID_ARGUMENT);
    desc_case("scene: NULL positions with vertices", NULL, 3, idx, 1, NULL, &good, 1, RAD_ERROR_INVALID_ARGUMENT);
    memcpy(p2, pos, sizeof p2);
    p2[3] = 0.0f; /* all three on a line */
    p2[6] = 0.0f;
    p2[7] = 0.0f;
    desc_case("scene: only a zero-area triangle", p2, 3, idx, 1, NULL, &good, 1, RAD_ERROR_EMPTY_SCENE);
    CASE("scene: NULL desc", RAD_ERROR_INVALID_ARGUMENT, rad_scene_create(NULL, &s));
}

/* ------------------------------------------------------------ .radb cases */
/* RAD_ERROR_TRUNCATED when every proper prefix of the file gives it, else the first other code. */
static rad_result all_prefixes_once(const file *f)
{
    size_t len;
    for (len = 0; len < f->size; ++len) {
        rad_result r = load_once(f->d, len);
        if (r != RAD_ERROR_TRUNCATED) {
            printf("  prefix of %lu bytes: %d\n", (unsigned long)len, (int)r);
            return r;
        }
    }
    return RAD_ERROR_TRUNCATED;
}

static void truncation_cases(const file *f, const char *tag)
{
    char name[160];
    uint32_t i;
    /* At every boundary: inside the magic, the header, the end of the header, the end of
     * the table, and the start, middle and last byte of every section. */
    {
        size_t cuts[] = {0, 4, 8, 40, HDR - 1, HDR};
        for (i = 0; i < sizeof cuts / sizeof cuts[0]; ++i) {
            snprintf(name, sizeof name, "radb %s: truncated to %lu bytes (header)", tag, (unsigned long)cuts[i]);
            load_case(name, f->d, cuts[i], RAD_ERROR_TRUNCATED);
        }
    }
    snprintf(name, sizeof name, "radb %s: truncated at the end of the section table", tag);
    load_case(name, f->d, HDR + (size_t)f->count * ENTRY, RAD_ERROR_TRUNCATED);
    for (i = 0; i < f->count; ++i) {
        snprintf(name, sizeof name, "radb %s: truncated at the start of %s", tag, sec_name(f->type[i]));
        load_case(name, f->d, (size_t)f->off[i], RAD_ERROR_TRUNCATED);
        snprintf(name, sizeof name, "radb %s: truncated inside %s", tag, sec_name(f->type[i]));
        load_case(name, f->d, (size_t)(f->off[i] + f->len[i] / 2), RAD_ERROR_TRUNCATED);
        snprintf(name, sizeof name, "radb %s: truncated 1 byte before the end of %s", tag, sec_name(f->type[i]));
        load_case(name, f->d, (size_t)(f->off[i] + f->len[i] - 1), RAD_ERROR_TRUNCATED);
    }
    /* Every other length too (one aggregate case). */
    snprintf(name, sizeof name, "radb %s: every prefix 0..%lu bytes is TRUNCATED", tag, (unsigned long)f->size - 1);
    CASE(name, RAD_ERROR_TRUNCATED, all_prefixes_once(f));

    /* Truncated inside each section with the header's file size (and CRC) made consistent:
     * the section bounds check must catch it. */
    for (i = 0; i < f->count; ++i) {
        unsigned char *c = dup_buf(f);
        size_t cut = (size_t)(f->off[i] + f->len[i] / 2);
        rad_test_wr64(c + 24, cut);
        rad_test_radb_fix_header_crc(c);
        snprintf(name, sizeof name, "radb %s: cut inside %s, header file size = cut", tag, sec_name(f->type[i]));
        load_case(name, c, cut, RAD_ERROR_TRUNCATED);
        free(c);
    }
}

static void header_cases(const file *f, const char *tag)
{
    char name[160];
    unsigned char *c;
    size_t k;
#define MUT(label, stmt, fixcrc, expected)                                                   \
    do {                                                                                     \
        c = dup_buf(f);                                                                      \
        stmt;                                                                                \
        if (fixcrc) rad_test_radb_fix_header_crc(c);                                                       \
        snprintf(name, sizeof name, "radb %s: %s", tag, label);                              \
        load_case(name, c, f->size, expected);                                               \
        free(c);                                                                             \
    } while (0)
    MUT("bad magic byte 0", c[0] = 'X', 0, RAD_ERROR_FORMAT);
    MUT("bad magic byte 7 (line-ending mangling)", c[7] = '\r', 0, RAD_ERROR_FORMAT);
    MUT("bad magic, CRC fixed", c[3] = 'C', 1, RAD_ERROR_FORMAT);
    MUT("future version 2", rad_test_wr32(c + 8, 2), 0, RAD_ERROR_VERSION);
    MUT("future version 2, CRC fixed", rad_test_wr32(c + 8, 2), 1, RAD_ERROR_VERSION);
    MUT("future version 0xFFFFFFFF", rad_test_wr32(c + 8, 0xFFFFFFFFu), 0, RAD_ERROR_VERSION);
    MUT("version 0, header CRC not fixed", rad_test_wr32(c + 8, 0), 0, RAD_ERROR_CRC);
    MUT("version 0, CRC fixed", rad_test_wr32(c + 8, 0), 1, RAD_ERROR_FORMAT);
    MUT("header size 65, CRC not fixed", rad_test_wr32(c + 12, 65), 0, RAD_ERROR_CRC);
    MUT("header size 65, CRC fixed", rad_test_wr32(c + 12, 65), 1, RAD_ERROR_FORMAT);
    MUT("header size 0, CRC fixed", rad_test_wr32(c + 12, 0), 1, RAD_ERROR_FORMAT);
    MUT("section count 0, CRC fixed", rad_test_wr32(c + 16, 0), 1, RAD_ERROR_FORMAT);
    MUT("section count 65 (> max), CRC fixed", rad_test_wr32(c + 16, 65), 1, RAD_ERROR_FORMAT);
    MUT("section count 0xFFFFFFFF, CRC fixed", rad_test_wr32(c + 16, 0xFFFFFFFFu), 1, RAD_ERROR_FORMAT);
    MUT("section count + 1, header CRC fixed (table CRC differs)", rad_test_wr32(c + 16, f->count + 1), 1, RAD_ERROR_CRC);
    MUT("section count + 1, table and header CRC fixed",
        (rad_test_wr32(c + 16, f->count + 1), fix_table_crc(c, f->count + 1)), 1, RAD_ERROR_FORMAT);
    MUT("section count - 1, table and header CRC fixed",
        (rad_test_wr32(c + 16, f->count - 1), fix_table_crc(c, f->count - 1)), 1, RAD_ERROR_FORMAT);
    MUT("flags 1, CRC not fixed", rad_test_wr32(c + 20, 1), 0, RAD_ERROR_CRC);
    MUT("flags 1, CRC fixed", rad_test_wr32(c + 20, 1), 1, RAD_ERROR_FORMAT);
    MUT("file size + 8, CRC fixed", rad_test_wr64(c + 24, f->size + 8), 1, RAD_ERROR_TRUNCATED);
    MUT("file size - 8 (trailing bytes), CRC fixed", rad_test_wr64(c + 24, f->size - 8), 1, RAD_ERROR_FORMAT);
    MUT("file size 0xFFFFFFFFFFFFFFF0, CRC fixed", rad_test_wr64(c + 24, 0xFFFFFFFFFFFFFFF0ull), 1, RAD_ERROR_TRUNCATED);
    MUT("file size 0, CRC fixed", rad_test_wr64(c + 24, 0), 1, RAD_ERROR_FORMAT);
    MUT("file size, CRC not fixed", rad_test_wr64(c + 24, f->size - 8), 0, RAD_ERROR_CRC);
    MUT("header CRC flipped", c[32] ^= 1, 0, RAD_ERROR_CRC);
    MUT("table CRC flipped, header CRC fixed", c[36] ^= 0x80, 1, RAD_ERROR_CRC);
    MUT("table CRC flipped, header CRC not fixed", c[36] ^= 0x80, 0, RAD_ERROR_CRC);
    MUT("reserved header byte 40 set, CRC fixed", c[40] = 1, 1, RAD_ERROR_FORMAT);
    MUT("reserved header byte 63 set, CRC fixed", c[63] = 0x80, 1, RAD_ERROR_FORMAT);
    MUT("table byte flipped (table CRC mismatch)", c[HDR + 9] ^= 4, 0, RAD_ERROR_CRC);
    /* Trailing garbage after a valid file: size says more than the header. */
    c = (unsigned char *)calloc(1, f->size + 8);
    memcpy(c, f->d, f->size);
    snprintf(name, sizeof name, "radb %s: 8 trailing bytes after the file", tag);
    load_case(name, c, f->size + 8, RAD_ERROR_FORMAT);
    free(c);
    /* Not a .radb at all. */
    c = (unsigned char *)malloc(f->size);
    for (k = 0; k < f->size; ++k) c[k] = (unsigned char)(k * 131u + 7u);
    snprintf(name, sizeof name, "radb %s: binary garbage of the same size", tag);
    load_case(name, c, f->size, RAD_ERROR_FORMAT);
    free(c);
#undef MUT
}

static void table_cases(const file *f, const char *tag)
{
    char name[160];
    unsigned char *c;
    uint32_t i;
#define TMUT(label, stmt, expected)                                                          \
    do {                                                                                     \
        c = dup_buf(f);                                                                      \
        stmt;                                                                                \
        fix_table_crc(c, f->count);                                                          \
        snprintf(name, sizeof name, "radb %s: %s", tag, label);                              \
        load_case(name, c, f->size, expected);                                               \
        free(c);                                                                             \
    } while (0)
    /* CRC mismatch in each section (one byte flipped in its middle, table untouched). */
    for (i = 0; i < f->count; ++i) {
        c = dup_buf(f);
        c[f->off[i] + f->len[i] / 2] ^= 0x10;
        snprintf(name, sizeof name, "radb %s: CRC mismatch in %s", tag, sec_name(f->type[i]));
        load_case(name, c, f->size, RAD_ERROR_CRC);
        free(c);
        c = dup_buf(f);
        rad_test_wr32(entry(c, i) + 24, rad_test_rd32(entry(c, i) + 24) ^ 1u);
        fix_table_crc(c, f->count);
        snprintf(name, sizeof name, "radb %s: stored CRC of %s wrong (table CRC fixed)", tag, sec_name(f->type[i]));
        load_case(name, c, f->size, RAD_ERROR_CRC);
        free(c);
    }
    /* Padding between sections must be zero. */
    {
        int found = 0;
        for (i = 0; i + 1 < f->count && !found; ++i) {
            uint64_t end = f->off[i] + f->len[i];
            if (end < f->off[i + 1]) {
                c = dup_buf(f);
                c[end] = 0xAA;
                snprintf(name, sizeof name, "radb %s: non-zero padding after %s", tag, sec_name(f->type[i]));
                load_case(name, c, f->size, RAD_ERROR_FORMAT);
                free(c);
                found = 1;
            }
        }
        if (!found) printf("  (radb %s: no padding between sections)\n", tag);
    }
    /* Entry fields; offsets and sizes chosen so that unchecked 64-bit sums would wrap. */
    i = (uint32_t)find(f, S_SCENE);
    TMUT("entry flags 1", rad_test_wr32(entry(c, i) + 4, 1), RAD_ERROR_FORMAT);
    TMUT("entry reserved word 1", rad_test_wr32(entry(c, i) + 28, 1), RAD_ERROR_FORMAT);
    TMUT("offset 0xFFFFFFFFFFFFFFF0 (wraps with size)", rad_test_wr64(entry(c, i) + 8, 0xFFFFFFFFFFFFFFF0ull),
         RAD_ERROR_TRUNCATED);
    TMUT("size 0xFFFFFFFFFFFFFFF0 (offset + size wraps)", rad_test_wr64(entry(c, i) + 16, 0xFFFFFFFFFFFFFFF0ull),
         RAD_ERROR_TRUNCATED);
    TMUT("offset = file size - 8, size 2^64 - 8 (sum wraps to 0)",
         (rad_test_wr64(entry(c, i) + 8, f->size - 8), rad_test_wr64(entry(c, i) + 16, 0xFFFFFFFFFFFFFFF8ull)), RAD_ERROR_TRUNCATED);
    TMUT("offset 2^63, size 2^63 (sum wraps to 0)",
         (rad_test_wr64(entry(c, i) + 8, 0x8000000000000000ull), rad_test_wr64(entry(c, i) + 16, 0x8000000000000000ull)),
         RAD_ERROR_TRUNCATED);
    TMUT("offset = file size, size 1", (rad_test_wr64(entry(c, i) + 8, f->size), rad_test_wr64(entry(c, i) + 16, 1)),
         RAD_ERROR_TRUNCATED);
    TMUT("offset inside the header", rad_test_wr64(entry(c, i) + 8, 16), RAD_ERROR_FORMAT);
    TMUT("offset inside the section table", rad_test_wr64(entry(c, i) + 8, HDR + 8), RAD_ERROR_FORMAT);
    /* Overlaps: SCENE moved onto INFO (same bytes), and SAMPLES grown into the next section. */
    TMUT("SCENE overlapping INFO", (rad_test_wr64(entry(c, i) + 8, f->off[0]), rad_test_wr64(entry(c, i) + 16, f->len[0]),
                                    rad_test_wr32(entry(c, i) + 24, rad_test_crc32(c + f->off[0], (size_t)f->len[0]))),
         RAD_ERROR_FORMAT);
    {
        uint32_t j = (uint32_t)find(f, S_SAMPLES);
        if (j + 1 < f->count) {
            uint64_t grown = f->off[j + 1] - f->off[j] + 8;
            TMUT("SAMPLES overlapping the next section by 8 bytes",
                 (rad_test_wr64(entry(c, j) + 16, grown), rad_test_wr32(entry(c, j) + 24, rad_test_crc32(c + f->off[j], (size_t)grown))),
                 RAD_ERROR_FORMAT);
        }
    }
    TMUT("duplicate section (SCENE typed as INFO)", rad_test_wr32(entry(c, i), S_INFO), RAD_ERROR_FORMAT);
    TMUT("required section missing (SCENE typed as unknown 200)", rad_test_wr32(entry(c, i), 200), RAD_ERROR_FORMAT);
    TMUT("section size 0 (SCENE empty)", (rad_test_wr64(entry(c, i) + 16, 0), rad_test_wr32(entry(c, i) + 24, 0)), RAD_ERROR_FORMAT);
#undef TMUT
}

static void field_cases(const file *f, const char *tag, int bc1)
{
    char name[160];
    uint32_t n = rad_test_rd32(f->d + f->off[find(f, S_INFO)]);
#define NAME(label) (snprintf(name, sizeof name, "radb %s: %s", tag, label), name)
    /* INFO */
    word_case(f, NAME("INFO patch count n = 2^31 (CRCs fixed)"), S_INFO, 0, 0x80000000u, RAD_ERROR_FORMAT);
    /* radb.c refuses n > 2^30 with RAD_ERROR_LIMIT before looking further (n*n*12 < 2^64). */
    word_case(f, NAME("INFO patch count n = 2^30 + 1 (above the reader's limit)"), S_INFO, 0, 0x40000001u,
              RAD_ERROR_LIMIT);
    word_case(f, NAME("INFO patch count n = 0xFFFFFFFF (CRCs fixed)"), S_INFO, 0, 0xFFFFFFFFu, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO patch count n = 0"), S_INFO, 0, 0, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO patch count n + 1"), S_INFO, 0, n + 1, RAD_ERROR_FORMAT);
    float_case(f, NAME("INFO voxel size NaN"), S_INFO, 4, (float)strtod("nan", NULL), RAD_ERROR_FORMAT);
    float_case(f, NAME("INFO voxel size -1"), S_INFO, 4, -1.0f, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO grid dims 0"), S_INFO, 8, 0, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO grid 2^31 cells per axis"), S_INFO, 12, 0x80000000u, RAD_ERROR_FORMAT);
    float_case(f, NAME("INFO grid origin Inf"), S_INFO, 20, (float)strtod("inf", NULL), RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO bounces 0"), S_INFO, 32, 0, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO bounces 2000000 (above the CLI's bound)"), S_INFO, 32, 2000000u, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO sample count + 1"), S_INFO, 36, rad_test_rd32(f->d + f->off[0] + 36) + 1, RAD_ERROR_FORMAT);
    float_case(f, NAME("INFO camera NaN"), S_INFO, 56, (float)strtod("nan", NULL), RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO has_camera 2"), S_INFO, 84, 2, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO has_f flipped"), S_INFO, 88, rad_test_rd32(f->d + f->off[0] + 88) ^ 1u, RAD_ERROR_FORMAT);
    word_case(f, NAME("INFO has_s flipped"), S_INFO, 92, rad_test_rd32(f->d + f->off[0] + 92) ^ 1u, RAD_ERROR_FORMAT);
    /* SCENE */
    word_case(f, NAME("SCENE triangle count 0xFFFFFFFF"), S_SCENE, 0, 0xFFFFFFFFu, RAD_ERROR_FORMAT);
    word_case(f, NAME("SCENE triangle count 0"), S_SCENE, 0, 0, RAD_ERROR_FORMAT);
    word_case(f, NAME("SCENE material count 2^31"), S_SCENE, 4, 0x80000000u, RAD_ERROR_FORMAT);
    float_case(f, NAME("SCENE vertex NaN"), S_SCENE, 8, (float)strtod("nan", NULL), RAD_ERROR_FORMAT);
    {
        int is = find(f, S_SCENE);
        uint32_t tc = rad_test_rd32(f->d + f->off[is]), mc = rad_test_rd32(f->d + f->off[is] + 4);
        size_t mat0 = 8 + (size_t)tc * 36, mats = 8 + (size_t)tc * 40;
        word_case(f, NAME("SCENE triangle material index out of range"), S_SCENE, mat0, mc, RAD_ERROR_FORMAT);
        float_case(f, NAME("SCENE material albedo 1.5"), S_SCENE, mats, 1.5f, RAD_ERROR_FORMAT);
        float_case(f, NAME("SCENE material emission -1"), S_SCENE, mats + 12, -1.0f, RAD_ERROR_FORMAT);
        /* All three vertices of triangle 0 equal: degenerate, so the kept count differs. */
        {
            unsigned char *c = dup_buf(f);
            memcpy(c + f->off[is] + 8 + 12, c + f->off[is] + 8, 12);
            memcpy(c + f->off[is] + 8 + 24, c + f->off[is] + 8, 12);
            fix_section(f, c, (uint32_t)is);
            load_case(NAME("SCENE degenerate triangle (count changes on re-validation)"), c, f->size,
                      RAD_ERROR_FORMAT);
            free(c);
        }
    }
    /* PATCHES: u32 n, pos 3n, nrm 3n, area n, albedo 3n, emission 3n, cell n, axis n. */
    word_case(f, NAME("PATCHES count differs from INFO"), S_PATCHES, 0, n - 1, RAD_ERROR_FORMAT);
    float_case(f, NAME("PATCHES position NaN"), S_PATCHES, 4, (float)strtod("nan", NULL), RAD_ERROR_FORMAT);
    float_case(f, NAME("PATCHES area 0"), S_PATCHES, 4 + 24 * (size_t)n, 0.0f, RAD_ERROR_FORMAT);
    float_case(f, NAME("PATCHES albedo 1.0"), S_PATCHES, 4 + 28 * (size_t)n, 1.0f, RAD_ERROR_FORMAT);
    float_case(f, NAME("PATCHES albedo -0.5"), S_PATCHES, 4 + 28 * (size_t)n + 4, -0.5f, RAD_ERROR_FORMAT);
    float_case(f, NAME("PATCHES emission -1"), S_PATCHES, 4 + 40 * (size_t)n, -1.0f, RAD_ERROR_FORMAT);
    word_case(f, NAME("PATCHES cell beyond the grid"), S_PATCHES, 4 + 52 * (size_t)n, 0xFFFFFFF0u, RAD_ERROR_FORMAT);
    word_case(f, NAME("PATCHES axis 6"), S_PATCHES, 4 + 56 * (size_t)n, 6, RAD_ERROR_FORMAT);
    /* SAMPLES: u32 ns, begin n+1, ... */
    word_case(f, NAME("SAMPLES count differs from INFO"), S_SAMPLES, 0, 1, RAD_ERROR_FORMAT);
    word_case(f, NAME("SAMPLES begin[0] != 0"), S_SAMPLES, 4, 1, RAD_ERROR_FORMAT);
    word_case(f, NAME("SAMPLES begin decreasing"), S_SAMPLES, 8, 0xFFFFFFFFu, RAD_ERROR_FORMAT);
    float_case(f, NAME("SAMPLES position NaN"), S_SAMPLES, 4 + 4 * ((size_t)n + 1), (float)strtod("nan", NULL),
               RAD_ERROR_FORMAT);
    /* normals must be unit (fuzz_radb: a finite 1e20 normal overflowed direct light to Inf) */
    float_case(f, NAME("PATCHES normal of length 1e20"), S_PATCHES, 4 + 12 * (size_t)n, 1e20f, RAD_ERROR_FORMAT);
    float_case(f, NAME("PATCHES normal of length 0.5"), S_PATCHES, 4 + 12 * (size_t)n, 0.5f, RAD_ERROR_FORMAT);
    {
        int j = find(f, S_SAMPLES);
        if (j >= 0) {
            uint32_t ns = rad_test_rd32(f->d + f->off[j]);
            float_case(f, NAME("SAMPLES normal of length 1e20"), S_SAMPLES, 4 + 4 * ((size_t)n + 1) + 12 * (size_t)ns,
                       1e20f, RAD_ERROR_FORMAT);
        }
    }
    if (find(f, S_S) >= 0) float_case(f, NAME("S entry NaN"), S_S, 40, (float)strtod("nan", NULL), RAD_ERROR_FORMAT);
    if (find(f, S_F) >= 0) float_case(f, NAME("F entry Inf"), S_F, 40, (float)strtod("inf", NULL), RAD_ERROR_FORMAT);
    if (!bc1) return;
    /* COMP: fmt, n4, zero level, outlier mode, value, shift, ref[3], reorder, quality, ... */
    word_case(f, NAME("COMP format 2"), S_COMP, 0, 2, RAD_ERROR_FORMAT);
    word_case(f, NAME("COMP n4 not n rounded up to 4"), S_COMP, 4, ((n + 3u) & ~3u) + 4u, RAD_ERROR_FORMAT);
    word_case(f, NAME("COMP zero level 0"), S_COMP, 8, 0, RAD_ERROR_FORMAT);
    word_case(f, NAME("COMP zero level 255"), S_COMP, 8, 255, RAD_ERROR_FORMAT);
    float_case(f, NAME("COMP shift 0"), S_COMP, 20, 0.0f, RAD_ERROR_FORMAT);
    float_case(f, NAME("COMP shift NaN"), S_COMP, 20, (float)strtod("nan", NULL), RAD_ERROR_FORMAT);
    float_case(f, NAME("COMP log reference 0"), S_COMP, 24, 0.0f, RAD_ERROR_FORMAT);
    word_case(f, NAME("COMP reorder method 9"), S_COMP, 36, 9, RAD_ERROR_FORMAT);
    word_case(f, NAME("COMP outlier count 2^32 (hi word)"), S_COMP, 56, 1, RAD_ERROR_FORMAT);
    word_case(f, NAME("COMP block bytes + 8"), S_COMP, 60, rad_test_rd32(f->d + f->off[find(f, S_COMP)] + 60) + 8,
              RAD_ERROR_FORMAT);
    /* PERM: a duplicate entry (perm[1] = perm[0]), and an entry >= n. */
    {
        int ip2 = find(f, S_PERM);
        word_case(f, NAME("BC1 permutation with a duplicate entry (CRCs fixed)"), S_PERM, 4,
                  rad_test_rd32(f->d + f->off[ip2]), RAD_ERROR_FORMAT);
        word_case(f, NAME("BC1 permutation entry = n"), S_PERM, 0, n, RAD_ERROR_FORMAT);
    }
    float_case(f, NAME("ROW_SCALE -1"), S_ROW_SCALE, 0, -1.0f, RAD_ERROR_FORMAT); /* 0 is valid: an all-zero row */
    float_case(f, NAME("ROW_SCALE Inf"), S_ROW_SCALE, 4, (float)strtod("inf", NULL), RAD_ERROR_FORMAT);
    {
        int io = find(f, S_OUTLIERS);
        if (io >= 0 && f->len[io] >= 20) {
            word_case(f, NAME("OUTLIERS row = n"), S_OUTLIERS, 0, n, RAD_ERROR_FORMAT);
            float_case(f, NAME("OUTLIERS value negative"), S_OUTLIERS, 8, -1.0f, RAD_ERROR_FORMAT);
        } else {
            printf("  (radb %s: no outliers stored)\n", tag);
        }
    }
#undef NAME
}

/* ------------------------------------------------------------ lights and parameters */
static rad_result light_once(const rad_bake *b, const rad_light *l, size_t count)
{
    rad_direct_desc dd;
    rad_bake_info info;
    float *direct;
    rad_result r;
    rad_bake_get_info(b, &info);
    direct = (float *)calloc((size_t)info.patch_count * 3, sizeof(float));
    memset(&dd, 0, sizeof dd);
    dd.lights = l;
    dd.light_count = count;
    dd.skip_emitters = 1;
    r = rad_bake_direct(b, &dd, direct);
    free(direct);
    return r;
}

static void light_case(const rad_bake *b, const char *name, const rad_light *l, size_t count, rad_result expected)
{
    CASE(name, expected, light_once(b, l, count));
}

static void light_cases(const rad_bake *b)
{
    rad_light l;
    float nan = (float)strtod("nan", NULL);
    memset(&l, 0, sizeof l);
    l.type = RAD_LIGHT_POINT;
    l.position[0] = 278;
    l.position[1] = 400;
    l.position[2] = 279;
    l.intensity[0] = l.intensity[1] = l.intensity[2] = 1000;
    {
        rad_light x = l;
        x.intensity[1] = nan;
        light_case(b, "light: point, NaN intensity", &x, 1, RAD_ERROR_BAD_LIGHT);
        x = l;
        x.intensity[2] = -1.0f;
        light_case(b, "light: point, negative intensity", &x, 1, RAD_ERROR_BAD_LIGHT);
        x = l;
        x.position[0] = (float)strtod("inf", NULL);
        light_case(b, "light: point, Inf position", &x, 1, RAD_ERROR_BAD_LIGHT);
        x = l;
        x.type = 7;
        light_case(b, "light: unknown type 7", &x, 1, RAD_ERROR_BAD_LIGHT);
        x = l;
        x.type = RAD_LIGHT_SPOT;
        x.inner_angle_deg = 20;
        x.outer_angle_deg = 30;
        light_case(b, "light: spot with zero direction", &x, 1, RAD_ERROR_BAD_LIGHT);
        x.direction[1] = -1.0f;
        x.outer_angle_deg = 10;
        light_case(b, "light: spot, outer angle < inner angle", &x, 1, RAD_ERROR_BAD_LIGHT);
        x.outer_angle_deg = nan;
        light_case(b, "light: spot, NaN outer angle", &x, 1, RAD_ERROR_BAD_LIGHT);
        x.outer_angle_deg = 30;
        x.direction[0] = nan;
        light_case(b, "light: spot, NaN direction", &x, 1, RAD_ERROR_BAD_LIGHT);
        light_case(b, "light: count 1 with NULL lights", NULL, 1, RAD_ERROR_INVALID_ARGUMENT);
        light_case(b, "light: valid point light (control)", &l, 1, RAD_OK);
    }
}

static rad_result bake_once(const rad_bake_desc *bd)
{
    rad_bake *o = (rad_bake *)&g_count;
    rad_result r = rad_bake_create(bd, &o);
    if (r == RAD_OK) rad_bake_destroy(o);
    else if (o) r = OUT_NOT_NULL;
    return r;
}

static rad_result compress_once(const rad_bake *b, const rad_compress_desc *cd)
{
    rad_bake *o = (rad_bake *)&g_count;
    rad_result r = rad_bake_compress(b, cd, &o);
    if (r == RAD_OK) rad_bake_destroy(o);
    else if (o) r = OUT_NOT_NULL;
    return r;
}

/* rad_bake_save to path; on failure neither path (when it was absent) nor path.tmp may exist. */
static rad_result save_once(const rad_bake *b, const char *path)
{
    char tmp[1200];
    struct stat st;
    int existed = stat(path, &st) == 0;
    rad_result r = rad_bake_save(b, path);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    if (r != RAD_OK && ((!existed && stat(path, &st) == 0) || stat(tmp, &st) == 0)) {
        printf("  %s or its .tmp left behind\n", path);
        remove(tmp);
        return FILE_LEFT;
    }
    return r;
}

static rad_result file_load_once(const char *path)
{
    rad_bake *o = (rad_bake *)&g_count;
    rad_result r = rad_bake_load(path, &g_hooks, &o);
    if (r == RAD_OK) rad_bake_destroy(o);
    else if (o) r = OUT_NOT_NULL;
    return r;
}

static void param_cases(rad_bake *b, const rad_scene *scene, const char *dir)
{
    rad_bake_desc bd;
    rad_compress_desc cd;
    rad_bake *o = NULL;
    char path[1024];
    size_t size = 0;
    unsigned char small[16];
#define BAKE_CASE(label, stmt, expected)                                                     \
    do {                                                                                     \
        memset(&bd, 0, sizeof bd);                                                           \
        bd.scene = scene;                                                                    \
        bd.target_patches = 40;                                                              \
        bd.hooks = g_hooks;                                                                  \
        stmt;                                                                                \
        CASE(label, expected, bake_once(&bd));                                               \
    } while (0)
    BAKE_CASE("bake: voxel size -1", bd.voxel_size = -1.0f, RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: voxel size NaN", bd.voxel_size = (float)strtod("nan", NULL), RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: voxel size Inf", bd.voxel_size = (float)strtod("inf", NULL), RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: visibility 9", bd.visibility = 9, RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: custom visibility without a callback", bd.visibility = RAD_VISIBILITY_CUSTOM,
              RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: 5000 samples per patch", bd.samples_per_patch = 5000, RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: max_memory 1 byte", bd.max_memory = 1, RAD_ERROR_LIMIT);
    BAKE_CASE("bake: storage format 7", bd.compress.format = 7, RAD_ERROR_INVALID_ARGUMENT);
    BAKE_CASE("bake: NULL scene", bd.scene = NULL, RAD_ERROR_INVALID_ARGUMENT);
#undef BAKE_CASE
#define COMP_CASE(label, stmt, expected)                                                     \
    do {                                                                                     \
        memset(&cd, 0, sizeof cd);                                                           \
        cd.format = RAD_FORMAT_BC1;                                                          \
        cd.reorder = RAD_REORDER_CURVE;                                                      \
        stmt;                                                                                \
        CASE(label, expected, compress_once(b, &cd));                                        \
    } while (0)
    COMP_CASE("compress: shift -1", cd.shift = -1.0f, RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: shift 81", cd.shift = 81.0f, RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: shift NaN", cd.shift = (float)strtod("nan", NULL), RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: quality 4", cd.quality = 4, RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: reorder 17", cd.reorder = 17, RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: outliers entries fraction -1",
              (cd.outlier_mode = RAD_OUTLIERS_ENTRIES, cd.outlier_value = -1.0f), RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: outlier mode 9", cd.outlier_mode = 9, RAD_ERROR_INVALID_ARGUMENT);
    COMP_CASE("compress: format 5", cd.format = 5, RAD_ERROR_INVALID_ARGUMENT);
#undef COMP_CASE
    /* Save targets. */
    CASE("save: memory buffer too small", RAD_ERROR_SIZE_MISMATCH, rad_bake_save_memory(b, small, sizeof small, &size));
    snprintf(path, sizeof path, "%s/no_such_dir/x.radb", dir);
    CASE("save: into a directory that does not exist (no file, no .tmp)", RAD_ERROR_IO, save_once(b, path));
    CASE("save: onto an existing directory (rename fails, no .tmp left)", RAD_ERROR_IO, save_once(b, dir));
    CASE("save: empty path", RAD_ERROR_INVALID_ARGUMENT, save_once(b, ""));
    /* Loading paths. */
    snprintf(path, sizeof path, "%s/nope.radb", dir);
    CASE("load: file does not exist", RAD_ERROR_IO, file_load_once(path));
    CASE("load: path is a directory", RAD_ERROR_IO, file_load_once(dir));
    CASE("load_memory: NULL data with size 5", RAD_ERROR_INVALID_ARGUMENT, rad_bake_load_memory(NULL, 5, &g_hooks, &o));
    CASE("load_memory: empty buffer", RAD_ERROR_TRUNCATED, rad_bake_load_memory(small, 0, &g_hooks, &o));
}

/* ------------------------------------------------------------ main */
static int make_bake(const rad_scene *scene, int bc1, rad_bake **out)
{
    rad_bake_desc bd;
    rad_bake *b = NULL;
    rad_result r;
    memset(&bd, 0, sizeof bd);
    bd.scene = scene;
    bd.target_patches = 60;
    bd.keep_form_factors = 1;
    bd.hooks = g_hooks;
    bd.camera.fov_deg = 40.0f;
    r = rad_bake_create(&bd, &b);
    if (r) return r;
    if (bc1) {
        rad_compress_desc cd;
        rad_bake *c = NULL;
        memset(&cd, 0, sizeof cd);
        cd.format = RAD_FORMAT_BC1;
        cd.reorder = RAD_REORDER_CURVE;
        cd.outlier_mode = RAD_OUTLIERS_ENTRIES;
        cd.outlier_value = 0.01f;
        r = rad_bake_compress(b, &cd, &c);
        rad_bake_destroy(b);
        if (r) return r;
        b = c;
    }
    *out = b;
    return RAD_OK;
}

static int to_file(const rad_bake *b, file *f)
{
    memset(f, 0, sizeof *f);
    if (rad_bake_save_memory(b, NULL, 0, &f->size)) return 0;
    f->d = (unsigned char *)malloc(f->size);
    if (!f->d || rad_bake_save_memory(b, f->d, f->size, &f->size)) return 0;
    return parse(f);
}

int main(void)
{
    rad_cli_scene cs;
    char err[512], dir[] = "/tmp/rad_bad_XXXXXX";
    rad_bake *fb = NULL, *cb = NULL;
    file ff, cf;
    rad_result r;
    uint32_t i;
    hooks_init();
    memset(&ff, 0, sizeof ff);
    memset(&cf, 0, sizeof cf);
    if (!mkdtemp(dir)) {
        printf("FAIL bad: cannot create a temporary directory: %s\n", strerror(errno));
        return 1;
    }

    obj_cases();
    obj_file_cases(dir);
    scene_desc_cases();

    memset(&cs, 0, sizeof cs);
    r = rad_cli_scene_load("cornell", &g_hooks, &cs, err, sizeof err);
    TEST_BEGIN("bad: setup: a small Cornell bake, float and BC1");
    CHECK_RESULT(r, RAD_OK);
    if (!r) CHECK_RESULT(make_bake(cs.scene, 0, &fb), RAD_OK);
    if (fb) CHECK_RESULT(make_bake(cs.scene, 1, &cb), RAD_OK);
    CHECK(fb && cb && to_file(fb, &ff) && to_file(cb, &cf), "saving to memory / parsing the table failed");
    TEST_END();
    if (!fb || !cb || !ff.d || !cf.d) {
        rad_bake_destroy(fb);
        rad_bake_destroy(cb);
        rad_cli_scene_free(&cs);
        return TEST_EXIT();
    }
    printf("float bake: %lu bytes, %u sections:", (unsigned long)ff.size, ff.count);
    for (i = 0; i < ff.count; ++i)
        printf(" %s@%llu+%llu", sec_name(ff.type[i]), (unsigned long long)ff.off[i], (unsigned long long)ff.len[i]);
    printf("\nbc1 bake: %lu bytes, %u sections:", (unsigned long)cf.size, cf.count);
    for (i = 0; i < cf.count; ++i)
        printf(" %s@%llu+%llu", sec_name(cf.type[i]), (unsigned long long)cf.off[i], (unsigned long long)cf.len[i]);
    printf("\n");
    /* Controls: the untouched files load, and the independent CRC agrees with the file's. */
    load_case("radb float: unmodified file loads (control)", ff.d, ff.size, RAD_OK);
    load_case("radb bc1: unmodified file loads (control)", cf.d, cf.size, RAD_OK);
    TEST_BEGIN("bad: independent CRC-32 matches the header CRC");
    {
        unsigned char h[HDR];
        memcpy(h, ff.d, HDR);
        rad_test_wr32(h + 32, 0);
        CHECK(rad_test_crc32(h, HDR) == rad_test_rd32(ff.d + 32), "CRC-32 differs from the file's");
        CHECK(rad_test_crc32(ff.d + HDR, ff.count * ENTRY) == rad_test_rd32(ff.d + 36), "table CRC differs");
    }
    TEST_END();

    truncation_cases(&ff, "float");
    truncation_cases(&cf, "bc1");
    header_cases(&ff, "float");
    table_cases(&ff, "float");
    table_cases(&cf, "bc1");
    field_cases(&ff, "float", 0);
    field_cases(&cf, "bc1", 1);
    light_cases(fb);
    param_cases(fb, cs.scene, dir);

    rad_bake_destroy(fb);
    rad_bake_destroy(cb);
    rad_cli_scene_free(&cs);
    free(ff.d);
    free(cf.d);
    TEST_BEGIN("bad: no allocation alive at the end of the setup");
    CHECK(g_count.live == 0, "%ld live allocations", g_count.live);
    TEST_END();
    rmdir(dir);
    printf("%d bad-input cases\n", g_cases);
    return TEST_EXIT();
}
