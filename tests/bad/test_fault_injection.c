/* test_fault_injection.c - allocation failures and write failures (docs/robustness.md).
 *
 * 1. Allocation failures. An allocator hook counts every allocation made through
 *    rad_hooks (from 1), tracks the live pointers, and can fail the k-th one. The sequence
 *      rad_cli_scene_load("cornell") -> rad_bake_create (~60 patches, F kept, default
 *      visibility) -> rad_bake_direct -> rad_device_create/upload/relight (CPU) ->
 *      rad_bake_save_memory -> rad_bake_load_memory -> rad_bake_compress (BC1, CURVE, q0)
 *      (-> the BC1 matrix uploaded to the same device and relit)
 *    is run once to count its N allocations, then once for every k = 1..N with the k-th
 *    allocation failing, each in a child process (so that a crash is a failed case). Every
 *    call must succeed or return RAD_ERROR_OUT_OF_MEMORY, the first failing call exactly
 *    that; after destroying everything no hook allocation may be alive, and no pointer may
 *    be freed that the hook did not hand out. A final normal run must work and give the
 *    same indirect light as the first. (The OBJ parser in tools/ uses malloc directly; only
 *    the allocations that go through the hooks are counted and failed.)
 * 2. Write failures. In a child with RLIMIT_FSIZE set to a small size (SIGXFSZ ignored),
 *    rad_bake_save over an existing valid .radb must return RAD_ERROR_IO, leave no
 *    path.tmp, and leave the old file loadable and byte-identical; limits inside the
 *    header, the section table and every section. */
#include "rad.h"
#include "sceneio.h"
#include "test.h"

#include <errno.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

/* ------------------------------------------------------------ the failing, tracking allocator */
#define TRACK_CAP (1u << 16) /* open addressing; far above the live count of this sequence */

typedef struct fault {
    long count;      /* allocations requested so far */
    long fail_at;    /* 0 = never */
    long injected;   /* how many were failed */
    long live;
    long peak;
    long bad_frees;  /* free of a pointer the hook did not hand out (or twice) */
    long overflow;   /* the tracking table was full */
    void *slot[TRACK_CAP];
} fault;

static size_t slot_of(const void *p)
{
    uintptr_t h = (uintptr_t)p;
    h ^= h >> 17;
    h *= (uintptr_t)0x9E3779B97F4A7C15ull;
    return (size_t)(h >> 7) & (TRACK_CAP - 1);
}

static void *fault_alloc(size_t size, void *user)
{
    fault *f = (fault *)user;
    void *p;
    size_t i, n;
    f->count++;
    if (f->fail_at && f->count == f->fail_at) {
        f->injected++;
        return NULL;
    }
    p = malloc(size);
    if (!p) return NULL;
    for (i = slot_of(p), n = 0; n < TRACK_CAP; ++n, i = (i + 1) & (TRACK_CAP - 1))
        if (f->slot[i] == NULL || f->slot[i] == (void *)f) {
            f->slot[i] = p;
            break;
        }
    if (n == TRACK_CAP) f->overflow++;
    f->live++;
    if (f->live > f->peak) f->peak = f->live;
    return p;
}

static void fault_free(void *p, void *user)
{
    fault *f = (fault *)user;
    size_t i, n;
    if (!p) return;
    for (i = slot_of(p), n = 0; n < TRACK_CAP; ++n, i = (i + 1) & (TRACK_CAP - 1)) {
        if (f->slot[i] == p) {
            f->slot[i] = (void *)f; /* tombstone */
            f->live--;
            free(p);
            return;
        }
        if (f->slot[i] == NULL) break;
    }
    f->bad_frees++; /* not ours: do not pass it to free() */
}

static fault *g_fault;

static rad_hooks fault_hooks(fault *f)
{
    rad_hooks h;
    memset(&h, 0, sizeof h);
    h.allocator.alloc = fault_alloc;
    h.allocator.free = fault_free;
    h.allocator.user = f;
    return h;
}

/* ------------------------------------------------------------ the sequence */
enum {
    STEP_SCENE, STEP_BAKE, STEP_DIRECT, STEP_DEVICE, STEP_UPLOAD, STEP_RELIGHT, STEP_SAVE_SIZE,
    STEP_SAVE, STEP_LOAD, STEP_COMPRESS, STEP_UPLOAD_BC1, STEP_RELIGHT_BC1, STEP_COUNT
};
static const char *step_name[STEP_COUNT] = {
    "rad_cli_scene_load", "rad_bake_create", "rad_bake_direct", "rad_device_create",
    "rad_device_upload_matrix", "rad_device_relight", "rad_bake_save_memory(size)",
    "rad_bake_save_memory", "rad_bake_load_memory", "rad_bake_compress", "rad_device_upload_matrix(BC1)",
    "rad_device_relight(BC1)"};

typedef struct outcome {
    int failed_step;      /* first step that returned an error, -1 = none */
    rad_result code;      /* its code */
    int later_error;      /* a step after an error was not skipped: never */
    long allocations;     /* allocations requested */
    long injected;
    long live_after;
    long bad_frees;
    long overflow;
    long peak;
    double checksum;      /* sum of the indirect light (when the relight ran) */
    double comp_checksum; /* sum of the indirect light through the BC1 matrix */
} outcome;

static void run_sequence(fault *f, outcome *o)
{
    rad_hooks hooks = fault_hooks(f);
    rad_cli_scene cs;
    rad_bake *bake = NULL, *loaded = NULL, *comp = NULL;
    rad_device *dev = NULL;
    rad_bake_desc bd;
    rad_direct_desc dd;
    rad_device_desc devd;
    rad_compress_desc cd;
    rad_matrix m;
    rad_bake_info info;
    float *direct = NULL, *indirect = NULL;
    unsigned char *buf = NULL;
    size_t size = 0, i;
    char err[512];
    rad_result r;
    int step = 0;
    memset(o, 0, sizeof *o);
    o->failed_step = -1;
    memset(&cs, 0, sizeof cs);

#define STEP(id, expr)                                                                       \
    do {                                                                                     \
        step = (id);                                                                         \
        r = (expr);                                                                          \
        if (r != RAD_OK) goto failed;                                                        \
    } while (0)

    STEP(STEP_SCENE, rad_cli_scene_load("cornell", &hooks, &cs, err, sizeof err));
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.target_patches = 60;
    bd.keep_form_factors = 1;
    bd.hooks = hooks;
    STEP(STEP_BAKE, rad_bake_create(&bd, &bake));
    rad_bake_get_info(bake, &info);
    direct = (float *)calloc((size_t)info.patch_count * 3, sizeof(float));
    indirect = (float *)calloc((size_t)info.patch_count * 3, sizeof(float));
    if (!direct || !indirect) {
        r = -1000;
        goto failed;
    }
    memset(&dd, 0, sizeof dd);
    STEP(STEP_DIRECT, rad_bake_direct(bake, &dd, direct));
    memset(&devd, 0, sizeof devd);
    devd.backend = RAD_BACKEND_CPU;
    devd.hooks = hooks;
    STEP(STEP_DEVICE, rad_device_create(&devd, &dev));
    r = rad_bake_get_matrix(bake, RAD_MATRIX_RGB_F32, &m);
    if (r) goto failed;
    STEP(STEP_UPLOAD, rad_device_upload_matrix(dev, &m));
    STEP(STEP_RELIGHT, rad_device_relight(dev, direct, 3 * (size_t)m.n, indirect, 3 * (size_t)m.n));
    for (i = 0; i < (size_t)info.patch_count * 3; ++i) o->checksum += indirect[i];
    STEP(STEP_SAVE_SIZE, rad_bake_save_memory(bake, NULL, 0, &size));
    buf = (unsigned char *)malloc(size);
    if (!buf) {
        r = -1000;
        goto failed;
    }
    STEP(STEP_SAVE, rad_bake_save_memory(bake, buf, size, &size));
    STEP(STEP_LOAD, rad_bake_load_memory(buf, size, &hooks, &loaded));
    memset(&cd, 0, sizeof cd);
    cd.format = RAD_FORMAT_BC1;
    cd.reorder = RAD_REORDER_CURVE;
    cd.quality = RAD_QUALITY_FAST;
    STEP(STEP_COMPRESS, rad_bake_compress(loaded, &cd, &comp));
    /* Beyond the brief's sequence: the compressed matrix on the same device. */
    r = rad_bake_get_matrix(comp, RAD_MATRIX_BC1, &m);
    if (r) goto failed;
    STEP(STEP_UPLOAD_BC1, rad_device_upload_matrix(dev, &m));
    STEP(STEP_RELIGHT_BC1, rad_device_relight(dev, direct, 3 * (size_t)m.n, indirect, 3 * (size_t)m.n));
    for (i = 0; i < (size_t)info.patch_count * 3; ++i) o->comp_checksum += indirect[i];
    goto done;
failed:
    o->failed_step = step;
    o->code = r;
done:
#undef STEP
    rad_bake_destroy(comp);
    rad_bake_destroy(loaded);
    rad_device_destroy(dev);
    rad_bake_destroy(bake);
    rad_cli_scene_free(&cs);
    free(direct);
    free(indirect);
    free(buf);
    o->allocations = f->count;
    o->injected = f->injected;
    o->live_after = f->live;
    o->bad_frees = f->bad_frees;
    o->overflow = f->overflow;
    o->peak = f->peak;
}

/* Runs the sequence with allocation k failing in a child; 0 = child ran, -1 = it crashed. */
static int run_child(long k, outcome *o, int *signal_out)
{
    int fd[2], status = 0;
    pid_t pid;
    size_t got = 0;
    *signal_out = 0;
    fflush(stdout);
    if (pipe(fd) != 0) return -1;
    pid = fork();
    if (pid < 0) {
        close(fd[0]);
        close(fd[1]);
        return -1;
    }
    if (pid == 0) {
        ssize_t w;
        close(fd[0]);
        alarm(60);
        memset(g_fault, 0, sizeof *g_fault);
        g_fault->fail_at = k;
        run_sequence(g_fault, o);
        fflush(stdout);
        w = write(fd[1], o, sizeof *o);
        _exit(w == (ssize_t)sizeof *o ? 0 : 3);
    }
    close(fd[1]);
    while (got < sizeof *o) {
        ssize_t n = read(fd[0], (char *)o + got, sizeof *o - got);
        if (n <= 0) break;
        got += (size_t)n;
    }
    close(fd[0]);
    waitpid(pid, &status, 0);
    if (got != sizeof *o || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        *signal_out = WIFSIGNALED(status) ? WTERMSIG(status) : -WEXITSTATUS(status);
        return -1;
    }
    return 0;
}

static void allocation_failures(void)
{
    outcome ref, o;
    long n, k, failures = 0, ok_despite = 0, leaks = 0, crashes = 0, wrong = 0, bad_frees = 0;
    long per_step[STEP_COUNT];
    int s;
    memset(per_step, 0, sizeof per_step);

    TEST_BEGIN("fault: reference run counts the hook allocations");
    memset(g_fault, 0, sizeof *g_fault);
    run_sequence(g_fault, &ref);
    CHECK(ref.failed_step == -1, "step %s failed with %d", ref.failed_step >= 0 ? step_name[ref.failed_step] : "-",
          (int)ref.code);
    CHECK(ref.live_after == 0 && ref.bad_frees == 0 && ref.overflow == 0, "live %ld, bad frees %ld, overflow %ld",
          ref.live_after, ref.bad_frees, ref.overflow);
    CHECK(ref.allocations > 0, "no allocation went through the hooks");
    printf("reference run: N = %ld allocations through the hooks, peak %ld live, indirect sum %.9g\n",
           ref.allocations, ref.peak, ref.checksum);
    TEST_END();
    if (ref.failed_step != -1 || ref.allocations <= 0) return;
    n = ref.allocations;

    for (k = 1; k <= n; ++k) {
        int sig;
        int bad = 0;
        if (run_child(k, &o, &sig) != 0) {
            printf("  k = %ld: the sequence crashed or hung (signal %d)\n", k, sig);
            crashes++;
            continue;
        }
        if (o.injected != 1) {
            printf("  k = %ld: %ld allocation(s) were failed (the count differs from the reference run: %ld)\n", k,
                   o.injected, o.allocations);
            bad = 1;
        }
        if (o.failed_step < 0) {
            /* The failure was absorbed: fine only if nothing changed. */
            ok_despite++;
            if (o.checksum != ref.checksum || o.comp_checksum != ref.comp_checksum) {
                printf("  k = %ld: every call succeeded after a failed allocation but the results differ "
                       "(indirect sum %.9g vs %.9g)\n", k, o.checksum, ref.checksum);
                bad = 1;
            }
        } else {
            failures++;
            per_step[o.failed_step]++;
            if (o.code != RAD_ERROR_OUT_OF_MEMORY) {
                printf("  k = %ld: %s returned %d (%s), expected RAD_ERROR_OUT_OF_MEMORY\n", k,
                       step_name[o.failed_step], (int)o.code, rad_result_string(o.code));
                wrong++;
                bad = 1;
            }
        }
        if (o.live_after != 0) {
            printf("  k = %ld (failing in %s): %ld allocation(s) leaked\n", k,
                   o.failed_step >= 0 ? step_name[o.failed_step] : "no call", o.live_after);
            leaks++;
            bad = 1;
        }
        if (o.bad_frees || o.overflow) {
            printf("  k = %ld: %ld free(s) of pointers the hook never returned (or double frees)\n", k, o.bad_frees);
            bad_frees++;
            bad = 1;
        }
        (void)bad;
    }
    printf("fault injection: N = %ld, failing calls %ld (", n, failures);
    for (s = 0; s < STEP_COUNT; ++s) printf("%s%s %ld", s ? ", " : "", step_name[s], per_step[s]);
    printf("), absorbed %ld, wrong codes %ld, leaks %ld, bad frees %ld, crashes %ld\n", ok_despite, wrong, leaks,
           bad_frees, crashes);

    TEST_BEGIN("fault: every failed allocation gives RAD_ERROR_OUT_OF_MEMORY from the failing call");
    CHECK(wrong == 0, "%ld of %ld runs returned another code", wrong, n);
    TEST_END();
    TEST_BEGIN("fault: no leak after any failed allocation");
    CHECK(leaks == 0, "%ld of %ld runs leaked", leaks, n);
    TEST_END();
    TEST_BEGIN("fault: no crash or hang after any failed allocation");
    CHECK(crashes == 0, "%ld of %ld runs crashed or hung", crashes, n);
    TEST_END();
    TEST_BEGIN("fault: frees only of pointers the hook handed out");
    CHECK(bad_frees == 0, "%ld runs freed foreign pointers", bad_frees);
    TEST_END();

    TEST_BEGIN("fault: a normal run after the failures works and gives the same result");
    memset(g_fault, 0, sizeof *g_fault);
    run_sequence(g_fault, &o);
    CHECK(o.failed_step == -1, "step %d failed with %d", o.failed_step, (int)o.code);
    CHECK(o.live_after == 0, "%ld leaked", o.live_after);
    CHECK(o.allocations == n, "%ld allocations, reference %ld", o.allocations, n);
    CHECK(o.checksum == ref.checksum, "indirect sum %.9g vs %.9g", o.checksum, ref.checksum);
    TEST_END();
}

/* ------------------------------------------------------------ write failures */
static unsigned char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    unsigned char *b = NULL;
    long len;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (len = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        b = (unsigned char *)malloc((size_t)len + 1);
        if (b && fread(b, 1, (size_t)len, f) != (size_t)len) {
            free(b);
            b = NULL;
        }
        *size = (size_t)len;
    }
    fclose(f);
    return b;
}

static int write_all(const char *path, const unsigned char *d, size_t n)
{
    FILE *f = fopen(path, "wb");
    int ok;
    if (!f) return 0;
    ok = fwrite(d, 1, n, f) == n;
    ok &= fclose(f) == 0;
    return ok;
}

static uint32_t rd32(const unsigned char *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

/* rad_bake_save in a child limited to `limit` bytes per file; returns its code (or -1000). */
static rad_result save_limited(const rad_bake *b, const char *path, rlim_t limit)
{
    int status = 0;
    pid_t pid;
    fflush(stdout);
    pid = fork();
    if (pid < 0) return -1000;
    if (pid == 0) {
        struct rlimit rl;
        rad_result r;
        signal(SIGXFSZ, SIG_IGN);
        rl.rlim_cur = rl.rlim_max = limit;
        if (setrlimit(RLIMIT_FSIZE, &rl) != 0) _exit(200);
        alarm(60);
        r = rad_bake_save(b, path);
        _exit((int)(unsigned char)(-r)); /* 0 ok, 8 = RAD_ERROR_IO, ... */
    }
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) == 200) return -1000;
    return -(rad_result)WEXITSTATUS(status);
}

static void write_failures(void)
{
    char dir[] = "/tmp/rad_fault_XXXXXX", path[256], tmp[300];
    rad_cli_scene cs;
    rad_bake *b = NULL, *old = NULL;
    rad_bake_desc bd;
    unsigned char *newbytes = NULL, *oldbytes = NULL;
    size_t nsize = 0, osize = 0;
    char err[512];
    rad_result r;
    struct {
        const char *what;
        size_t limit;
    } lim[40];
    int nl = 0, i;
    uint32_t count, s;

    TEST_BEGIN("fault: setup of the write-failure cases");
    memset(&cs, 0, sizeof cs);
    r = rad_cli_scene_load("cornell", NULL, &cs, err, sizeof err);
    CHECK_RESULT(r, RAD_OK);
    if (!r) {
        memset(&bd, 0, sizeof bd);
        bd.scene = cs.scene;
        bd.target_patches = 60;
        bd.keep_form_factors = 1;
        r = rad_bake_create(&bd, &b);
        CHECK_RESULT(r, RAD_OK);
        bd.target_patches = 30; /* the "older" file: a different bake */
        bd.keep_form_factors = 0;
        if (!r) CHECK_RESULT(r = rad_bake_create(&bd, &old), RAD_OK);
    }
    CHECK(mkdtemp(dir) != NULL, "mkdtemp: %s", strerror(errno));
    snprintf(path, sizeof path, "%s/scene.radb", dir);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    if (!r) {
        CHECK_RESULT(rad_bake_save_memory(b, NULL, 0, &nsize), RAD_OK);
        newbytes = (unsigned char *)malloc(nsize);
        CHECK(newbytes && rad_bake_save_memory(b, newbytes, nsize, &nsize) == RAD_OK, "save_memory");
        CHECK_RESULT(rad_bake_save(old, path), RAD_OK);
        oldbytes = read_all(path, &osize);
        CHECK(oldbytes != NULL, "cannot read %s back", path);
    }
    TEST_END();
    if (r || !newbytes || !oldbytes) goto out;

    /* Limits: inside the header, inside the section table, inside and at the end of every section. */
    count = rd32(newbytes + 16);
    lim[nl].what = "1 byte (inside the magic)", lim[nl++].limit = 1;
    lim[nl].what = "32 bytes (inside the header)", lim[nl++].limit = 32;
    lim[nl].what = "63 bytes (1 short of the header)", lim[nl++].limit = 63;
    lim[nl].what = "inside the section table", lim[nl++].limit = 64 + 16;
    for (s = 0; s < count && nl < 36; ++s) {
        static const char *names[] = {"?", "INFO", "SCENE", "PATCHES", "SAMPLES", "S", "F", "COMP", "PERM", "BC1",
                                      "OUTLIERS", "ROW_SCALE"};
        const unsigned char *e = newbytes + 64 + 32 * (size_t)s;
        uint32_t type = rd32(e);
        uint64_t off = (uint64_t)rd32(e + 8) | ((uint64_t)rd32(e + 12) << 32);
        uint64_t len = (uint64_t)rd32(e + 16) | ((uint64_t)rd32(e + 20) << 32);
        static char labels[32][64];
        snprintf(labels[s], sizeof labels[s], "inside %s", type <= 11 ? names[type] : "?");
        lim[nl].what = labels[s], lim[nl++].limit = (size_t)(off + len / 2);
    }
    lim[nl].what = "1 byte short of the whole file", lim[nl++].limit = nsize - 1;

    for (i = 0; i < nl; ++i) {
        char name[160];
        unsigned char *now;
        size_t nowsize = 0;
        rad_bake *chk = NULL;
        struct stat st;
        snprintf(name, sizeof name, "fault: save over an old .radb with the file size limited to %lu bytes (%s)",
                 (unsigned long)lim[i].limit, lim[i].what);
        TEST_BEGIN(name);
        r = save_limited(b, path, (rlim_t)lim[i].limit);
        printf("case save, RLIMIT_FSIZE %7lu (%s) -> %d (%s)\n", (unsigned long)lim[i].limit, lim[i].what, (int)r,
               r == -1000 ? "child failed" : rad_result_string(r));
        CHECK_RESULT(r, RAD_ERROR_IO);
        CHECK(stat(tmp, &st) != 0, "%s left behind (%ld bytes)", tmp, (long)st.st_size);
        now = read_all(path, &nowsize);
        CHECK(now && nowsize == osize && memcmp(now, oldbytes, osize) == 0, "the old file changed (%lu bytes now, %lu before)",
              (unsigned long)nowsize, (unsigned long)osize);
        CHECK_RESULT(rad_bake_load(path, NULL, &chk), RAD_OK);
        rad_bake_destroy(chk);
        free(now);
        remove(tmp);
        if (now == NULL || nowsize != osize) write_all(path, oldbytes, osize); /* restore for the next case */
        TEST_END();
    }
    /* Control: with room for the whole file the save succeeds and replaces the old one. */
    {
        unsigned char *now;
        size_t nowsize = 0;
        struct stat st;
        TEST_BEGIN("fault: save with the limit = the file size succeeds and replaces the old file");
        r = save_limited(b, path, (rlim_t)nsize);
        printf("case save, RLIMIT_FSIZE %7lu (the whole file) -> %d (%s)\n", (unsigned long)nsize, (int)r,
               r == -1000 ? "child failed" : rad_result_string(r));
        CHECK_RESULT(r, RAD_OK);
        CHECK(stat(tmp, &st) != 0, "%s left behind", tmp);
        now = read_all(path, &nowsize);
        CHECK(now && nowsize == nsize && memcmp(now, newbytes, nsize) == 0, "the new file differs from save_memory");
        free(now);
        TEST_END();
    }
out:
    remove(tmp);
    remove(path);
    rmdir(dir);
    free(newbytes);
    free(oldbytes);
    rad_bake_destroy(b);
    rad_bake_destroy(old);
    rad_cli_scene_free(&cs);
}

int main(void)
{
    g_fault = (fault *)calloc(1, sizeof *g_fault);
    if (!g_fault) return 1;
    allocation_failures();
    write_failures();
    free(g_fault);
    return TEST_EXIT();
}
