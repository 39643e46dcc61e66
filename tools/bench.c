/* bench.c - `rad bench`: the paper's Fig. 5 and 6 measured on this machine.
 *
 * For each case (the Cornell box baked at the paper's patch counts, one scene of RAD_SCENES,
 * or a synthetic S) and each compiled backend it times the three ways to relight:
 *   naive   k bounces of y = F (rho o x) with float F (RAD_MATRIX_FORM_FACTORS_F32);
 *   float   one multiply by the precomputed float RGB S (RAD_MATRIX_RGB_F32);
 *   bc1     one multiply by the compressed S (RAD_MATRIX_BC1 + outliers), per quality setting;
 * and reports per row the median time of a relight (upload x + multiply + read back) after
 * warm-up, its spread, the matrix bytes held and read per relight, and the relative RMS error
 * against the exact infinite-bounce solve in double (rad_bake_solve_exact) and against the
 * same number of bounces. The variants of one case and backend are timed round-robin (one
 * relight of each per round), so load from other processes hits all of them alike and their
 * ratios stay meaningful on a busy machine.
 *
 * The same run measures the machine's limits (streaming read bandwidth, FMA peak, the float
 * and BC1 multiply rates on cache-resident matrices) and shows each time as a fraction of
 * its bound. Bakes and compressions run in child processes (fork) so that their peak memory
 * is their own (getrusage ru_maxrss), and are cached under --cache (default build/bench/cache)
 * keyed by their options; the exact solutions are cached too.
 *
 * Synthetic S (--synthetic N) uses the library's internals (rad/internal.h) to wrap a matrix
 * in a bake for the compressor, because the public API builds bakes only from scenes. */
#include "bench.h"
#include "cliargs.h"
#include "internal.h"
#include "sceneio.h"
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
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define BENCH_X86 1
#endif

#define BENCH_CACHE_VERSION 2u
#define BENCH_PATH 1024
#define BENCH_MAX_LIST 16
#define BENCH_MAX_SETTINGS 16
#define BENCH_MAX_REPEAT 101
#define BENCH_MAX_SLOTS 32
#define BENCH_MAX_CASES 32

/* ------------------------------------------------------------ small helpers */
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* snprintf that truncates silently (paths and messages here are far below the buffer sizes;
 * a wrapper keeps GCC's -Wformat-truncation from flagging every bounded call). */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((format(printf, 3, 4)))
#endif
static void sfmt(char *buf, size_t size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, size, fmt, ap);
    va_end(ap);
}

static int bench_fail(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad bench: error: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    return 1;
}

static int bench_usage(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad bench: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (see 'rad bench --help')\n");
    return 2;
}

static void note(int quiet, const char *fmt, ...)
{
    va_list ap;
    if (quiet) return;
    fprintf(stderr, "bench: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    fflush(stderr);
}

/* "a,b,c" of integers in [lo, hi]; returns the count or -1. */
static int parse_u32_list(const char *s, uint32_t lo, uint32_t hi, uint32_t *out, int max)
{
    char buf[256], *tok, *save = NULL;
    int n = 0;
    if (!s || strlen(s) >= sizeof buf) return -1;
    strcpy(buf, s);
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (n >= max || !rad_cli_parse_u32(tok, lo, hi, &out[n])) return -1;
        n++;
    }
    return n > 0 ? n : -1;
}

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int dir_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* Peak resident set of this process so far, KiB (Linux reports ru_maxrss in KiB). */
static double peak_rss_kb(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0) return 0.0;
    return (double)ru.ru_maxrss;
}

/* Current resident set, KiB (Linux /proc; 0 elsewhere). */
static double current_rss_kb(void)
{
    FILE *f = fopen("/proc/self/statm", "r");
    unsigned long size = 0, res = 0;
    long page = sysconf(_SC_PAGESIZE);
    if (!f) return 0.0;
    if (fscanf(f, "%lu %lu", &size, &res) != 2) res = 0;
    fclose(f);
    return (double)res * (double)(page > 0 ? page : 4096) / 1024.0;
}

static double rel_rms_fd(const float *a, const double *ref, size_t n)
{
    double num = 0, den = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        double d = (double)a[i] - ref[i];
        num += d * d;
        den += ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median_of(const double *v, int n)
{
    double tmp[BENCH_MAX_REPEAT];
    int i;
    if (n <= 0) return NAN;
    for (i = 0; i < n; ++i) tmp[i] = v[i];
    qsort(tmp, (size_t)n, sizeof(double), cmp_double);
    return n % 2 ? tmp[n / 2] : 0.5 * (tmp[n / 2 - 1] + tmp[n / 2]);
}

/* Writes a whole file through a temporary name (no partial files in the cache). */
static int write_file_atomic(const char *path, const void *const *parts, const size_t *sizes, int count)
{
    char tmp[BENCH_PATH + 16];
    FILE *f;
    int i, bad = 0;
    sfmt(tmp, sizeof tmp, "%s.tmp%ld", path, (long)getpid());
    f = fopen(tmp, "wb");
    if (!f) return -1;
    for (i = 0; i < count; ++i)
        if (sizes[i] && fwrite(parts[i], 1, sizes[i], f) != sizes[i]) bad = 1;
    if (fclose(f) != 0) bad = 1;
    if (bad || rename(tmp, path) != 0) {
        remove(tmp);
        return -1;
    }
    return 0;
}

static int read_exact(FILE *f, void *dst, size_t size)
{
    return size == 0 || fread(dst, 1, size, f) == size;
}

/* ------------------------------------------------------------ options */
typedef struct bench_setting {
    char label[32];
    float shift;
    uint32_t outlier_mode;
    float outlier_value;
    uint32_t reorder;
    uint32_t quality;
} bench_setting;

typedef struct bench_opts {
    int quick, check, portable, quiet, threads, scene_set;
    int json_stdout, csv_stdout;
    const char *json_path, *csv_path, *md_path, *out_dir, *cache_dir;
    uint32_t sizes[BENCH_MAX_LIST];
    int nsizes;
    uint32_t sweep_sizes[BENCH_MAX_LIST];
    int nsweep;
    uint32_t bounces[BENCH_MAX_LIST];
    int nbounces;
    uint32_t synthetic[BENCH_MAX_LIST];
    int nsynthetic;
    const char *scene;          /* folder name under RAD_SCENES, or "none" */
    uint32_t scene_patches;
    int backends[8];
    int nbackends;
    uint32_t repeat;
    double budget_s;            /* 0: none */
    double group_s;             /* timing budget per case and backend */
    size_t bw_bytes;
} bench_opts;

static const char *bench_help =
    "usage: rad bench [options]\n"
    "  The paper's Fig. 5 and 6 on this machine: for the Cornell box baked at the paper's\n"
    "  patch counts (and one scene of RAD_SCENES), on every compiled backend, times naive\n"
    "  radiosity (k bounces with float F), the float RGB S and the compressed BC1 S (several\n"
    "  quality settings), with bytes held/read, errors against the exact double solve, the\n"
    "  machine's measured limits, bake costs and Pareto data. Bakes are cached.\n"
    "  --quick            CI smoke test (< 2 min): a small Cornell bake + synthetic S\n"
    "  --sizes LIST       Cornell patch counts (default 2048,3840,4864,5888,6656)\n"
    "  --sweep LIST       of those, the counts that get every BC1 setting (default 2048,6656)\n"
    "  --bounces LIST     naive bounces (default 2,4,8,16)\n"
    "  --scene NAME|none  scene folder under $RAD_SCENES (default ../shared/scenes), default sibenik\n"
    "  --scene-patches N  its patch count (default 2048)\n"
    "  --synthetic LIST   synthetic S of N patches instead of bakes (add --sizes to bake too)\n"
    "  --backends LIST    cpu,gl,vk,cl (default: every compiled backend)\n"
    "  --portable         also time the CPU's portable BC1 loop (RAD_DEVICE_PORTABLE)\n"
    "  --repeat N         timed relights per row after warm-up (default 11; quick 5)\n"
    "  --budget S         wall-clock budget: rows of the non-CPU backends not started by then\n"
    "                     are reported skipped (CPU rows, which carry the targets, always run)\n"
    "  --threads N        worker threads (default: all cores)\n"
    "  --cache DIR        bake cache (default build/bench/cache)\n"
    "  --out DIR          also write bench.json, bench.csv, results.md and plot data there\n"
    "  --json[=FILE]      the rows as ONE JSON array (stdout, or FILE)\n"
    "  --csv[=FILE]       the rows as CSV, same columns (stdout, or FILE)\n"
    "  --md FILE          the tables as Markdown\n"
    "  --check            exit 1 unless every row is sane (finite times, errors in range)\n"
    "  --quiet            no progress on stderr\n"
    "JSON rows: variant (naive|float|bc1), backend, n, bounces (k or \"inf\"), ms (median),\n"
    "ms_min, ms_max, bytes (matrix bytes held), bytes_read (per relight), rel_error (vs exact\n"
    "infinite bounces), rel_error_same_bounces, rel_error_vs_float, fraction_of_bound, ...;\n"
    "status \"skipped\" rows carry a reason and null measurements.\n";

static int parse_opts(int argc, char **argv, bench_opts *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->scene = "sibenik";
    o->scene_patches = 2048;
    o->nbackends = -1;
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--quick") == 0) o->quick = 1;
        else if (strcmp(a, "--check") == 0) o->check = 1;
        else if (strcmp(a, "--portable") == 0) o->portable = 1;
        else if (strcmp(a, "--quiet") == 0) o->quiet = 1;
        else if (strcmp(a, "--json") == 0) o->json_stdout = 1;
        else if (strncmp(a, "--json=", 7) == 0) o->json_path = a + 7;
        else if (strcmp(a, "--csv") == 0) o->csv_stdout = 1;
        else if (strncmp(a, "--csv=", 6) == 0) o->csv_path = a + 6;
        else if (strcmp(a, "--md") == 0) {
            if (!v) return bench_usage("--md needs a file");
            o->md_path = v, i++;
        } else if (strcmp(a, "--out") == 0) {
            if (!v) return bench_usage("--out needs a directory");
            o->out_dir = v, i++;
        } else if (strcmp(a, "--cache") == 0) {
            if (!v) return bench_usage("--cache needs a directory");
            o->cache_dir = v, i++;
        } else if (strcmp(a, "--sizes") == 0) {
            if ((o->nsizes = parse_u32_list(v, 16, 100000, o->sizes, BENCH_MAX_LIST)) < 0)
                return bench_usage("--sizes needs a list of patch counts");
            i++;
        } else if (strcmp(a, "--sweep") == 0) {
            if (v && strcmp(v, "none") == 0) o->nsweep = 0, o->sweep_sizes[0] = 0;
            else if ((o->nsweep = parse_u32_list(v, 16, 100000, o->sweep_sizes, BENCH_MAX_LIST)) < 0)
                return bench_usage("--sweep needs a list of patch counts or none");
            if (o->nsweep == 0) o->nsweep = -2; /* explicitly none */
            i++;
        } else if (strcmp(a, "--bounces") == 0) {
            if ((o->nbounces = parse_u32_list(v, 1, 1000, o->bounces, BENCH_MAX_LIST)) < 0)
                return bench_usage("--bounces needs a list of integers in 1..1000");
            i++;
        } else if (strcmp(a, "--synthetic") == 0) {
            if ((o->nsynthetic = parse_u32_list(v, 16, 20000, o->synthetic, BENCH_MAX_LIST)) < 0)
                return bench_usage("--synthetic needs a list of patch counts in 16..20000");
            i++;
        } else if (strcmp(a, "--scene") == 0) {
            if (!v || !*v || strchr(v, '/')) return bench_usage("--scene needs a folder name under RAD_SCENES, or none");
            o->scene = v, o->scene_set = 1, i++;
        } else if (strcmp(a, "--scene-patches") == 0) {
            if (!rad_cli_parse_u32(v, 16, 100000, &o->scene_patches)) return bench_usage("--scene-patches needs 16..100000");
            i++;
        } else if (strcmp(a, "--backends") == 0) {
            char buf[128], *tok, *save = NULL;
            if (!v || strlen(v) >= sizeof buf) return bench_usage("--backends needs a list");
            strcpy(buf, v);
            o->nbackends = 0;
            for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
                int b = rad_backend_from_name(tok);
                if (b <= RAD_BACKEND_AUTO || o->nbackends >= 8) return bench_usage("unknown backend '%s'", tok);
                o->backends[o->nbackends++] = b;
            }
            i++;
        } else if (strcmp(a, "--repeat") == 0) {
            if (!rad_cli_parse_u32(v, 1, BENCH_MAX_REPEAT, &o->repeat)) return bench_usage("--repeat needs 1..%d", BENCH_MAX_REPEAT);
            i++;
        } else if (strcmp(a, "--budget") == 0) {
            if (!rad_cli_parse_double(v, &o->budget_s) || o->budget_s < 0) return bench_usage("--budget needs seconds");
            i++;
        } else if (strcmp(a, "--threads") == 0) {
            uint32_t t;
            if (!rad_cli_parse_u32(v, 1, 64, &t)) return bench_usage("--threads needs 1..64");
            o->threads = (int)t, i++;
        } else {
            return bench_usage("unknown option '%s'", a);
        }
    }
    if (o->json_stdout && o->csv_stdout) return bench_usage("--json and --csv cannot both go to stdout (use --csv=FILE)");
    if (o->quick) {
        if (!o->nsizes && !o->nsynthetic) {
            o->sizes[0] = 1024, o->nsizes = 1;
            o->synthetic[0] = 1024, o->nsynthetic = 1;
        }
        if (!o->nsweep) o->sweep_sizes[0] = o->sizes[0], o->nsweep = 1;
        if (!o->nbounces) o->bounces[0] = 2, o->bounces[1] = 8, o->nbounces = 2;
        if (!o->repeat) o->repeat = 5;
        o->group_s = 3.0;
        o->bw_bytes = (size_t)128 << 20;
        if (!o->scene_set) o->scene = "none";
    } else {
        if (!o->nsizes && !o->nsynthetic) {
            static const uint32_t paper[5] = {2048, 3840, 4864, 5888, 6656};
            memcpy(o->sizes, paper, sizeof paper);
            o->nsizes = 5;
        }
        if (!o->nsweep) {
            o->sweep_sizes[0] = o->nsizes ? o->sizes[0] : 0;
            o->sweep_sizes[1] = o->nsizes ? o->sizes[o->nsizes - 1] : 0;
            o->nsweep = o->nsizes > 1 ? 2 : 1;
        }
        if (!o->nbounces) o->bounces[0] = 2, o->bounces[1] = 4, o->bounces[2] = 8, o->bounces[3] = 16, o->nbounces = 4;
        if (!o->repeat) o->repeat = 11;
        o->group_s = 20.0;
        o->bw_bytes = (size_t)512 << 20;
    }
    if (o->nsweep < 0) o->nsweep = 0;
    if (o->nsynthetic && !o->nsizes && !o->scene_set) o->scene = "none"; /* synthetic mode: no bakes unless asked */
    return 0;
}

/* ------------------------------------------------------------ rows */
typedef struct bench_row {
    int skipped;
    char reason[256];
    char scene[32];
    uint32_t n, n_target;
    char backend[24];
    char device[128];
    const char *variant;        /* "naive", "float", "bc1" */
    uint32_t bounces;           /* RAD_BOUNCES_INFINITE: "inf" */
    char setting[32];           /* BC1 setting label */
    double shift;
    char threshold[32];
    char reorder[16];
    int level;                  /* BC1 encoder level, -1 otherwise */
    double ms, ms_min, ms_max, upload_ms;
    int repeat;
    double bytes, bytes_read, device_bytes;
    double bound_ms, fraction_of_bound;
    double rel_error, rel_error_same_bounces, rel_error_vs_float;
    double log_rmse, s_rel_rmse, outliers, compress_s;
    const char *reference;      /* what rel_error compares against */
    int pareto;                 /* on the error-vs-time front of its scene, n and backend */
} bench_row;

typedef struct bench_cost {
    char scene[32];
    uint32_t n, n_target;
    double voxel, rays, samples;
    double t_voxelize, t_ff, t_transfer, t_save, t_total;
    double kb_voxelize, kb_ff, kb_transfer, kb_peak;
    double t_compress, kb_compress, kb_compress_extra; /* default BC1 setting */
    int cached;
} bench_cost;

typedef struct bench_limits {
    double bw_gbs, bw_median_gbs, bw1_gbs; /* streaming read: best and median of all threads, 1 thread */
    double fma_gflops;                     /* FMA peak, all threads */
    double float_gflops;                   /* float S multiply, cache-resident matrix, CPU backend */
    double bc1_gtexels;                    /* BC1 multiply, cache-resident matrix, CPU backend */
    uint32_t float_n, bc1_n;
    size_t bw_bytes;
    const char *fma_kind;
} bench_limits;

typedef struct bench_machine {
    char model[128], flags[96], date[40];
    int cores;
    double mem_gib;
    double load_start[3], load_end[3];
} bench_machine;

typedef struct bench_log {
    char last[256];
} bench_log;

typedef struct bench_ctx {
    bench_opts o;
    rad_hooks hooks; /* thread pool + log capture */
    int threads;
    bench_log log;
    bench_row *rows;
    size_t nrows, caprows;
    bench_cost costs[BENCH_MAX_CASES];
    int ncosts;
    bench_limits lim;
    bench_machine mach;
    double t_start;
    char cache[BENCH_PATH];
    char scenes_dir[BENCH_PATH];
    char visibility[16];
} bench_ctx;

static void bench_log_fn(int level, const char *msg, void *user)
{
    bench_log *l = (bench_log *)user;
    if (level <= RAD_LOG_WARN) sfmt(l->last, sizeof l->last, "%s", msg);
}

static bench_row *new_row(bench_ctx *cx)
{
    bench_row *r;
    if (cx->nrows == cx->caprows) {
        size_t cap = cx->caprows ? 2 * cx->caprows : 64;
        bench_row *nr = (bench_row *)realloc(cx->rows, cap * sizeof *nr);
        if (!nr) return NULL;
        cx->rows = nr;
        cx->caprows = cap;
    }
    r = &cx->rows[cx->nrows++];
    memset(r, 0, sizeof *r);
    r->level = -1;
    r->shift = r->ms = r->ms_min = r->ms_max = r->upload_ms = NAN;
    r->bytes = r->bytes_read = r->device_bytes = r->bound_ms = r->fraction_of_bound = NAN;
    r->rel_error = r->rel_error_same_bounces = r->rel_error_vs_float = NAN;
    r->log_rmse = r->s_rel_rmse = r->outliers = r->compress_s = NAN;
    r->reference = "";
    return r;
}

static int over_budget(const bench_ctx *cx)
{
    return cx->o.budget_s > 0 && now_s() - cx->t_start > cx->o.budget_s;
}

/* ------------------------------------------------------------ machine */
static void read_loadavg(double l[3])
{
    FILE *f = fopen("/proc/loadavg", "r");
    l[0] = l[1] = l[2] = NAN;
    if (!f) return;
    if (fscanf(f, "%lf %lf %lf", &l[0], &l[1], &l[2]) != 3) l[0] = l[1] = l[2] = NAN;
    fclose(f);
}

static void machine_info(bench_machine *m)
{
    FILE *f = fopen("/proc/cpuinfo", "r");
    char line[4096];
    long pages = sysconf(_SC_PHYS_PAGES), psize = sysconf(_SC_PAGE_SIZE);
    time_t t = time(NULL);
    struct tm tmv;
    memset(m, 0, sizeof *m);
    strcpy(m->model, "unknown");
    if (f) {
        int got_model = 0, got_flags = 0;
        while (fgets(line, sizeof line, f) && !(got_model && got_flags)) {
            char *colon = strchr(line, ':');
            if (!colon) continue;
            if (!got_model && strncmp(line, "model name", 10) == 0) {
                char *s = colon + 1;
                size_t len;
                while (*s == ' ' || *s == '\t') s++;
                len = strcspn(s, "\n");
                if (len >= sizeof m->model) len = sizeof m->model - 1;
                memcpy(m->model, s, len);
                m->model[len] = 0;
                got_model = 1;
            } else if (!got_flags && strncmp(line, "flags", 5) == 0) {
                static const char *const want[] = {"sse4_2", "avx2", "fma", "avx512f", "avx512bw", "avx512vl"};
                size_t k;
                for (k = 0; k < sizeof want / sizeof want[0]; ++k) {
                    char pat[32];
                    sfmt(pat, sizeof pat, " %s", want[k]);
                    if (strstr(colon, pat)) {
                        if (m->flags[0]) strcat(m->flags, " ");
                        strcat(m->flags, want[k]);
                    }
                }
                got_flags = 1;
            }
        }
        fclose(f);
    }
    m->cores = rad_threads_count();
    m->mem_gib = (pages > 0 && psize > 0) ? (double)pages * (double)psize / 1073741824.0 : 0.0;
    read_loadavg(m->load_start);
    if (localtime_r(&t, &tmv)) strftime(m->date, sizeof m->date, "%Y-%m-%d %H:%M", &tmv);
}

/* ------------------------------------------------------------ limits */
typedef struct bw_job {
    const uint64_t *buf;
    size_t chunk_words;
    uint64_t *part;
} bw_job;

/* XOR of 8 independent streams: integer ops, so no floating-point reassociation limits it;
 * the loads are the whole cost. */
static void bw_task(void *vctx, size_t begin, size_t end)
{
    bw_job *j = (bw_job *)vctx;
    size_t c;
    for (c = begin; c < end; ++c) {
        const uint64_t *p = j->buf + c * j->chunk_words;
        uint64_t a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;
        size_t i;
        for (i = 0; i + 8 <= j->chunk_words; i += 8) {
            a0 ^= p[i];
            a1 ^= p[i + 1];
            a2 ^= p[i + 2];
            a3 ^= p[i + 3];
            a4 ^= p[i + 4];
            a5 ^= p[i + 5];
            a6 ^= p[i + 6];
            a7 ^= p[i + 7];
        }
        j->part[c] = a0 ^ a1 ^ a2 ^ a3 ^ a4 ^ a5 ^ a6 ^ a7;
    }
}

static int measure_bandwidth(size_t bytes, int threads, int reps, double *best, double *median)
{
    const size_t chunk = (size_t)1 << 20;
    size_t nchunks = bytes / chunk, i;
    uint64_t *buf, *part, sink = 0;
    double t[16];
    bw_job j;
    int r;
    if (nchunks < 1) nchunks = 1;
    if (reps > 16) reps = 16;
    buf = (uint64_t *)malloc(nchunks * chunk);
    part = (uint64_t *)calloc(nchunks, sizeof(uint64_t));
    if (!buf || !part) {
        free(buf);
        free(part);
        return -1;
    }
    for (i = 0; i < nchunks * chunk / 8; ++i) buf[i] = (uint64_t)i * 0x9E3779B97F4A7C15ull;
    j.buf = buf;
    j.chunk_words = chunk / 8;
    j.part = part;
    for (r = 0; r < reps; ++r) {
        double t0 = now_s();
        rad_threads_parallel_for(bw_task, &j, nchunks, &threads);
        t[r] = now_s() - t0;
        for (i = 0; i < nchunks; ++i) sink ^= part[i];
    }
    qsort(t, (size_t)reps, sizeof(double), cmp_double);
    *best = (double)(nchunks * chunk) / t[0] / 1e9;
    *median = (double)(nchunks * chunk) / t[reps / 2] / 1e9;
    free(buf);
    free(part);
    return sink == 0x1234567u ? 1 : 0; /* uses the sum so the loads cannot be dropped */
}

typedef struct fma_job {
    long iters;
    int avx;
    float out[256];
} fma_job;

#ifdef BENCH_X86
/* 10 independent FMA chains of 8 floats: enough to cover the FMA latency on current cores. */
__attribute__((target("avx2,fma"))) static float fma_loop_avx2(long iters)
{
    __m256 a0 = _mm256_set1_ps(1.0f), a1 = _mm256_set1_ps(1.1f), a2 = _mm256_set1_ps(1.2f), a3 = _mm256_set1_ps(1.3f);
    __m256 a4 = _mm256_set1_ps(1.4f), a5 = _mm256_set1_ps(1.5f), a6 = _mm256_set1_ps(1.6f), a7 = _mm256_set1_ps(1.7f);
    __m256 a8 = _mm256_set1_ps(1.8f), a9 = _mm256_set1_ps(1.9f);
    const __m256 b = _mm256_set1_ps(0.9999999f), c = _mm256_set1_ps(1e-7f);
    float o[8];
    long i;
    for (i = 0; i < iters; ++i) {
        a0 = _mm256_fmadd_ps(a0, b, c);
        a1 = _mm256_fmadd_ps(a1, b, c);
        a2 = _mm256_fmadd_ps(a2, b, c);
        a3 = _mm256_fmadd_ps(a3, b, c);
        a4 = _mm256_fmadd_ps(a4, b, c);
        a5 = _mm256_fmadd_ps(a5, b, c);
        a6 = _mm256_fmadd_ps(a6, b, c);
        a7 = _mm256_fmadd_ps(a7, b, c);
        a8 = _mm256_fmadd_ps(a8, b, c);
        a9 = _mm256_fmadd_ps(a9, b, c);
    }
    a0 = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(a0, a1), _mm256_add_ps(a2, a3)),
                       _mm256_add_ps(_mm256_add_ps(a4, a5), _mm256_add_ps(_mm256_add_ps(a6, a7), _mm256_add_ps(a8, a9))));
    _mm256_storeu_ps(o, a0);
    return o[0] + o[7];
}
#endif

/* The portable fallback: 10 chains of scalar multiply-adds (counted as 2 flops each). */
static float fma_loop_scalar(long iters)
{
    float a[10] = {1.0f, 1.1f, 1.2f, 1.3f, 1.4f, 1.5f, 1.6f, 1.7f, 1.8f, 1.9f};
    const float b = 0.9999999f, c = 1e-7f;
    long i;
    int k;
    for (i = 0; i < iters; ++i)
        for (k = 0; k < 10; ++k) a[k] = a[k] * b + c;
    return a[0] + a[9];
}

static void fma_task(void *vctx, size_t begin, size_t end)
{
    fma_job *j = (fma_job *)vctx;
    size_t t;
    for (t = begin; t < end; ++t) {
#ifdef BENCH_X86
        if (j->avx) {
            j->out[t & 255] = fma_loop_avx2(j->iters);
            continue;
        }
#endif
        j->out[t & 255] = fma_loop_scalar(j->iters);
    }
}

static double measure_fma(int threads, const char **kind)
{
    fma_job j;
    double t0, t, best = 0.0;
    size_t tasks = (size_t)threads * 4;
    int r;
    memset(&j, 0, sizeof j);
#ifdef BENCH_X86
    __builtin_cpu_init();
    j.avx = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
    *kind = j.avx ? "AVX2 FMA, 8 lanes" : "scalar multiply-add";
    j.iters = j.avx ? 2000000 : 500000;
    for (r = 0; r < 3; ++r) {
        double flops;
        t0 = now_s();
        rad_threads_parallel_for(fma_task, &j, tasks, &threads);
        t = now_s() - t0;
        flops = (double)tasks * (double)j.iters * 10.0 * 2.0 * (j.avx ? 8.0 : 1.0);
        if (flops / t / 1e9 > best) best = flops / t / 1e9;
    }
    return best;
}

/* Deterministic pseudo-random numbers for synthetic data (no global state). */
static uint32_t lcg_next(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

/* Best relight time of a matrix on a fresh CPU device. */
static double time_cpu_relight(const rad_hooks *hooks, const rad_matrix *m, uint32_t flags, int reps)
{
    rad_device_desc dd;
    rad_device *dev = NULL;
    float *x, *y;
    double t[BENCH_MAX_REPEAT], med = NAN;
    uint32_t i, seed = 7;
    int r;
    if (reps > BENCH_MAX_REPEAT) reps = BENCH_MAX_REPEAT;
    x = (float *)malloc((size_t)m->n * 3 * sizeof(float));
    y = (float *)malloc((size_t)m->n * 3 * sizeof(float));
    memset(&dd, 0, sizeof dd);
    dd.backend = RAD_BACKEND_CPU;
    dd.flags = flags;
    dd.hooks = *hooks;
    if (x && y && rad_device_create(&dd, &dev) == RAD_OK && rad_device_upload_matrix(dev, m) == RAD_OK) {
        for (i = 0; i < 3 * m->n; ++i) x[i] = (float)(lcg_next(&seed) & 0xFFFF) / 65536.0f;
        for (r = 0; r < 3; ++r) rad_device_relight(dev, x, y);
        for (r = 0; r < reps; ++r) {
            double t0 = now_s();
            if (rad_device_relight(dev, x, y) != RAD_OK) break;
            t[r] = now_s() - t0;
        }
        if (r == reps) {
            /* the best run: the machine's capability, not its load */
            med = t[0];
            for (r = 1; r < reps; ++r)
                if (t[r] < med) med = t[r];
        }
    }
    rad_device_destroy(dev);
    free(x);
    free(y);
    return med;
}

static void measure_limits(bench_ctx *cx)
{
    bench_limits *l = &cx->lim;
    rad_matrix m;
    int one = 1;
    uint32_t sz;
    double tmp;
    memset(l, 0, sizeof *l);
    l->bw_bytes = cx->o.bw_bytes;
    if (measure_bandwidth(l->bw_bytes, cx->threads, cx->o.quick ? 4 : 7, &l->bw_gbs, &l->bw_median_gbs) < 0) {
        l->bw_gbs = l->bw_median_gbs = NAN;
    }
    if (measure_bandwidth(l->bw_bytes, one, cx->o.quick ? 3 : 5, &l->bw1_gbs, &tmp) < 0) l->bw1_gbs = NAN;
    l->fma_gflops = measure_fma(cx->threads, &l->fma_kind);
    /* float S multiply on a matrix that stays in cache (3 planes of 512^2 floats = 3 MiB) */
    {
        uint32_t n = 512, seed = 1;
        size_t k, nn = (size_t)n * n;
        float *s = (float *)malloc(nn * 3 * sizeof(float));
        l->float_n = n;
        l->float_gflops = NAN;
        if (s) {
            for (k = 0; k < nn * 3; ++k) s[k] = (float)(lcg_next(&seed) & 0xFFFF) * 1e-9f;
            memset(&m, 0, sizeof m);
            m.kind = RAD_MATRIX_RGB_F32;
            m.n = n;
            m.rgb[0] = s;
            m.rgb[1] = s + nn;
            m.rgb[2] = s + 2 * nn;
            tmp = time_cpu_relight(&cx->hooks, &m, 0, 51);
            l->float_gflops = 6.0 * (double)nn / tmp / 1e9;
            free(s);
        }
    }
    /* BC1 multiply on matrices whose blocks stay in cache (2048^2 and 4096^2 texels: 2 and 8
     * MiB of blocks; the larger one amortises the per-multiply work, the best rate counts) */
    l->bc1_gtexels = NAN;
    for (sz = 2048; sz <= 4096; sz *= 2) {
        uint32_t n = sz, seed = 3, i;
        size_t nb = (size_t)(n / 4) * (n / 4), k;
        uint8_t *blocks = (uint8_t *)malloc(nb * 8);
        uint32_t *perm = (uint32_t *)malloc(n * sizeof(uint32_t));
        if (blocks && perm) {
            for (k = 0; k < nb * 8; ++k) blocks[k] = (uint8_t)lcg_next(&seed);
            for (i = 0; i < n; ++i) perm[i] = i;
            memset(&m, 0, sizeof m);
            m.kind = RAD_MATRIX_BC1;
            m.n = n;
            m.n4 = n;
            m.blocks = blocks;
            m.block_bytes = nb * 8;
            m.perm = perm;
            m.shift = 8.0f;
            m.log_ref[0] = m.log_ref[1] = m.log_ref[2] = 0.01f;
            m.zero_level = 8;
            tmp = time_cpu_relight(&cx->hooks, &m, 0, 31);
            if (!(l->bc1_gtexels >= (double)n * n / tmp / 1e9)) {
                l->bc1_gtexels = (double)n * n / tmp / 1e9;
                l->bc1_n = n;
            }
        }
        free(blocks);
        free(perm);
    }
}

/* ------------------------------------------------------------ cases and bakes */
typedef struct bench_case {
    char scene[32];          /* "cornell", a RAD_SCENES folder, or "synthetic" */
    char arg[BENCH_PATH];    /* argument for rad_cli_scene_load */
    uint32_t n_target, n;
    float voxel;
    int sweep;               /* every BC1 setting, not only the default */
    int synthetic;
    int point_light;         /* the scene has no emitters: light it with a point light */
    char key[192];           /* cache key: scene, patch target, samples, visibility, version */
    char radb[BENCH_PATH];
    int skip;
    char reason[256];
} bench_case;

typedef struct probe_ctx {
    uint32_t n;
} probe_ctx;

/* The bake logs "bake of N patches needs about ..." when it refuses a size limit: with a
 * limit of 1 byte it stops right after voxelizing, which is how the patch count of a voxel
 * size is found without running the form factors. */
static void probe_log(int level, const char *msg, void *user)
{
    unsigned n;
    (void)level;
    if (sscanf(msg, "bake of %u patches", &n) == 1) ((probe_ctx *)user)->n = n;
}

static uint32_t probe_patches(const rad_scene *scene, float h)
{
    rad_bake_desc d;
    rad_bake *b = NULL;
    probe_ctx pc;
    rad_result r;
    memset(&d, 0, sizeof d);
    memset(&pc, 0, sizeof pc);
    d.scene = scene;
    d.voxel_size = h;
    d.max_memory = 1; /* same samples as the real bake: the patch set must be identical */
    d.visibility = RAD_VISIBILITY_NONE;
    d.hooks.log = probe_log;
    d.hooks.log_user = &pc;
    r = rad_bake_create(&d, &b);
    if (r == RAD_OK) {
        rad_bake_info info;
        rad_bake_get_info(b, &info);
        pc.n = info.patch_count;
        rad_bake_destroy(b);
    }
    return pc.n;
}

/* The voxel size whose patch count is closest to target (patch counts jump in steps as grid
 * lines cross walls, so not every count exists): a few Newton-like steps on n ~ 1/h^2, then
 * bisection on the crossing, keeping the best probe. */
static float find_voxel(const rad_scene *scene, uint32_t target, uint32_t *n_best)
{
    rad_scene_info si;
    double h, lo = 0, hi = 0, best_h = 0;
    uint32_t best_d = UINT32_MAX, n;
    int it;
    rad_scene_get_info(scene, &si);
    h = sqrt(si.total_area / (double)target);
    *n_best = 0;
#define BENCH_PROBE(hh)                                                            \
    do {                                                                           \
        n = probe_patches(scene, (float)(hh));                                     \
        if (n) {                                                                   \
            uint32_t dd = n > target ? n - target : target - n;                    \
            if (dd < best_d) best_d = dd, best_h = (float)(hh), *n_best = n;       \
            if (n >= target && (float)(hh) > lo) lo = (float)(hh);                 \
            if (n < target && (hi == 0 || (float)(hh) < hi)) hi = (float)(hh);     \
        }                                                                          \
    } while (0)
    for (it = 0; it < 12 && best_d; ++it) {
        double f;
        BENCH_PROBE(h);
        if (!n) return 0.0f;
        f = sqrt((double)n / (double)target);
        if (f > 1.5) f = 1.5;
        if (f < 0.67) f = 0.67;
        if (fabs(f - 1.0) < 1e-4) f = n > target ? 1.0005 : 0.9995;
        h *= f;
    }
    for (it = 0; it < 40 && best_d && lo > 0 && hi > lo && (hi - lo) > 1e-6 * hi; ++it) BENCH_PROBE(0.5 * (lo + hi));
#undef BENCH_PROBE
    return (float)best_h;
}

typedef struct stage_rec {
    char names[8][24];
    double seconds[8], kb[8];
    int count, current;
    double t_mark;
} stage_rec;

static void stage_close(stage_rec *s, double t)
{
    if (s->current >= 0) {
        s->seconds[s->current] += t - s->t_mark;
        s->kb[s->current] = peak_rss_kb();
    }
    s->current = -1;
}

/* Progress hook of the bake child: time and peak RSS at the end of every stage. */
static int stage_progress(const char *stage, double fraction, void *user)
{
    stage_rec *s = (stage_rec *)user;
    double t = now_s();
    int i;
    (void)fraction;
    if (s->current >= 0 && strcmp(s->names[s->current], stage) == 0) return 0;
    stage_close(s, t);
    for (i = 0; i < s->count; ++i)
        if (strcmp(s->names[i], stage) == 0) break;
    if (i == s->count) {
        if (s->count == 8) return 0;
        sfmt(s->names[s->count++], sizeof s->names[0], "%s", stage);
    }
    s->current = i;
    s->t_mark = t;
    return 0;
}

static double stage_get(const stage_rec *s, const char *name, int kb)
{
    int i;
    for (i = 0; i < s->count; ++i)
        if (strcmp(s->names[i], name) == 0) return kb ? s->kb[i] : s->seconds[i];
    return 0.0;
}

/* In the child: bake, save, write the cost sidecar. Returns the exit status. */
static int bake_child(const bench_ctx *cx, const bench_case *bc, const char *sidecar)
{
    rad_hooks hooks;
    rad_cli_scene cs;
    rad_bake_desc bd;
    rad_bake *bake = NULL;
    rad_bake_info info;
    stage_rec sr;
    char err[512];
    int threads = cx->threads;
    double t0, t_bake, t_save;
    rad_result r;
    FILE *f;
#ifdef RAD_HAVE_EMBREE
    rad_embree *emb = NULL;
#endif
    memset(&hooks, 0, sizeof hooks);
    rad_threads_hooks(&hooks, &threads);
    if (rad_cli_scene_load(bc->arg, &hooks, &cs, err, sizeof err) != RAD_OK) {
        fprintf(stderr, "rad bench: %s\n", err);
        return 1;
    }
    memset(&bd, 0, sizeof bd);
    bd.scene = cs.scene;
    bd.voxel_size = bc->voxel;
    bd.target_patches = bc->voxel > 0 ? 0 : bc->n_target;
    bd.bounces = RAD_BOUNCES_INFINITE;
    bd.visibility = RAD_VISIBILITY_BVH;
    bd.keep_form_factors = 1;
    bd.hooks = hooks;
#ifdef RAD_HAVE_EMBREE
    if (rad_embree_create(cs.scene, &emb) == RAD_OK) {
        bd.visibility = RAD_VISIBILITY_CUSTOM;
        bd.custom_visibility = rad_embree_visibility(emb);
    }
#endif
    memset(&sr, 0, sizeof sr);
    sr.current = -1;
    bd.progress = stage_progress;
    bd.progress_user = &sr;
    t0 = now_s();
    r = rad_bake_create(&bd, &bake);
    stage_close(&sr, now_s());
    t_bake = now_s() - t0;
    if (r) {
        fprintf(stderr, "rad bench: bake of %s: %s\n", bc->arg, rad_result_string(r));
        rad_cli_scene_free(&cs);
        return 1;
    }
    t0 = now_s();
    r = rad_bake_save(bake, bc->radb);
    t_save = now_s() - t0;
    rad_bake_get_info(bake, &info);
    rad_bake_destroy(bake);
#ifdef RAD_HAVE_EMBREE
    rad_embree_destroy(emb);
#endif
    rad_cli_scene_free(&cs);
    if (r) {
        fprintf(stderr, "rad bench: %s: %s\n", bc->radb, rad_result_string(r));
        return 1;
    }
    f = fopen(sidecar, "w");
    if (!f) return 1;
    fprintf(f, "patches %u\nvoxel %.9g\nrays %llu\nsamples %u\nt_voxelize %.6f\nt_form_factors %.6f\n"
               "t_transfer %.6f\nt_save %.6f\nt_total %.6f\nkb_voxelize %.0f\nkb_form_factors %.0f\n"
               "kb_transfer %.0f\nkb_peak %.0f\n",
            info.patch_count, info.voxel_size, (unsigned long long)info.rays_traced, info.samples_total,
            stage_get(&sr, "voxelize", 0), stage_get(&sr, "form_factors", 0),
            stage_get(&sr, "transfer", 0) + stage_get(&sr, "solve", 0), t_save, t_bake + t_save,
            stage_get(&sr, "voxelize", 1), stage_get(&sr, "form_factors", 1),
            stage_get(&sr, "solve", 1) > stage_get(&sr, "transfer", 1) ? stage_get(&sr, "solve", 1) : stage_get(&sr, "transfer", 1),
            peak_rss_kb());
    return fclose(f) == 0 ? 0 : 1;
}

/* Runs fn(cx, a, b) in a forked child; returns its exit status (or -1). */
typedef int (*child_fn)(const bench_ctx *cx, const void *a, const void *b);

static int run_child(const bench_ctx *cx, child_fn fn, const void *a, const void *b)
{
    pid_t pid;
    int st = 0;
    fflush(stdout);
    fflush(stderr);
    pid = fork();
    if (pid < 0) return -1;
    if (pid == 0) _exit(fn(cx, a, b));
    if (waitpid(pid, &st, 0) != pid) return -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int bake_child_fn(const bench_ctx *cx, const void *a, const void *b)
{
    return bake_child(cx, (const bench_case *)a, (const char *)b);
}

static double sidecar_get(const char *path, const char *key)
{
    FILE *f = fopen(path, "r");
    char k[64];
    double v, out = NAN;
    if (!f) return NAN;
    while (fscanf(f, "%63s %lf", k, &v) == 2)
        if (strcmp(k, key) == 0) out = v;
    fclose(f);
    return out;
}

/* Finds the voxel size (cached), bakes when the cache has no bake for the key (in a child),
 * and records the bake cost. */
static int prepare_case(bench_ctx *cx, bench_case *bc)
{
    char vpath[BENCH_PATH + 64], side[BENCH_PATH + 16], err[512];
    bench_cost *cost;
    FILE *f;
    int cached;
    sfmt(vpath, sizeof vpath, "%s/voxel-%s-%u.txt", cx->cache, bc->scene, bc->n_target);
    f = fopen(vpath, "r");
    if (!f || fscanf(f, "%f %u", &bc->voxel, &bc->n) != 2 || !(bc->voxel > 0)) {
        rad_cli_scene cs;
        rad_hooks plain;
        if (f) fclose(f);
        f = NULL;
        memset(&plain, 0, sizeof plain);
        if (rad_cli_scene_load(bc->arg, &plain, &cs, err, sizeof err) != RAD_OK) {
            bc->skip = 1;
            sfmt(bc->reason, sizeof bc->reason, "%s", err);
            return 0;
        }
        {
            rad_scene_info si;
            rad_scene_get_info(cs.scene, &si);
            bc->point_light = si.emissive_triangles == 0;
        }
        note(cx->o.quiet, "%s: finding the voxel size for %u patches", bc->scene, bc->n_target);
        bc->voxel = find_voxel(cs.scene, bc->n_target, &bc->n);
        rad_cli_scene_free(&cs);
        if (!(bc->voxel > 0)) {
            /* the probe depends on a log message; without it the bake's own target is close */
            note(cx->o.quiet, "%s: no voxel size found, baking with target_patches = %u", bc->scene, bc->n_target);
            bc->voxel = 0.0f;
            bc->n = bc->n_target;
        } else {
            f = fopen(vpath, "w");
            if (f) fprintf(f, "%.9g %u %d\n", bc->voxel, bc->n, bc->point_light);
        }
    } else {
        int pl = 0;
        if (fscanf(f, "%d", &pl) == 1) bc->point_light = pl;
    }
    if (f) fclose(f);
    sfmt(bc->key, sizeof bc->key, "%s-%u-h%.6g-s16-%s-v%u", bc->scene, bc->n_target, bc->voxel, cx->visibility,
             BENCH_CACHE_VERSION);
    sfmt(bc->radb, sizeof bc->radb, "%s/%s.radb", cx->cache, bc->key);
    sfmt(side, sizeof side, "%s.cost", bc->radb);
    cached = file_exists(bc->radb) && file_exists(side);
    if (!cached) {
        double t0 = now_s();
        int rc;
        note(cx->o.quiet, "%s: baking %u patches (voxel %.4g) -> %s", bc->scene, bc->n, bc->voxel, bc->radb);
        rc = run_child(cx, bake_child_fn, bc, side);
        if (rc != 0) {
            bc->skip = 1;
            sfmt(bc->reason, sizeof bc->reason, "bake failed (child exit %d)", rc);
            return 0;
        }
        note(cx->o.quiet, "%s: baked in %.1f s", bc->scene, now_s() - t0);
    }
    if (cx->ncosts < BENCH_MAX_CASES) {
        cost = &cx->costs[cx->ncosts++];
        memset(cost, 0, sizeof *cost);
        sfmt(cost->scene, sizeof cost->scene, "%s", bc->scene);
        cost->n = (uint32_t)sidecar_get(side, "patches");
        cost->n_target = bc->n_target;
        cost->voxel = sidecar_get(side, "voxel");
        cost->rays = sidecar_get(side, "rays");
        cost->samples = sidecar_get(side, "samples");
        cost->t_voxelize = sidecar_get(side, "t_voxelize");
        cost->t_ff = sidecar_get(side, "t_form_factors");
        cost->t_transfer = sidecar_get(side, "t_transfer");
        cost->t_save = sidecar_get(side, "t_save");
        cost->t_total = sidecar_get(side, "t_total");
        cost->kb_voxelize = sidecar_get(side, "kb_voxelize");
        cost->kb_ff = sidecar_get(side, "kb_form_factors");
        cost->kb_transfer = sidecar_get(side, "kb_transfer");
        cost->kb_peak = sidecar_get(side, "kb_peak");
        cost->t_compress = cost->kb_compress = cost->kb_compress_extra = NAN;
        cost->cached = cached;
    }
    return 0;
}

static bench_cost *find_cost(bench_ctx *cx, const char *scene, uint32_t n_target)
{
    int i;
    for (i = 0; i < cx->ncosts; ++i)
        if (strcmp(cx->costs[i].scene, scene) == 0 && cx->costs[i].n_target == n_target) return &cx->costs[i];
    return NULL;
}

/* ------------------------------------------------------------ compressed matrices */
typedef struct bench_bc1 {
    bench_setting set;
    rad_matrix m;            /* a view of the arrays below */
    uint8_t *blocks;
    uint32_t *perm;
    float *row_scale;
    rad_outlier *outliers;
    double log_rmse, s_rel_rmse, bytes_matrix, compress_s, peak_kb, extra_kb;
    uint32_t reorder_used;
    int ok;
    char reason[256];
} bench_bc1;

typedef struct bench_bc1_header {
    char magic[8];
    uint32_t version, n, n4, zero_level, reorder_used, quality, has_row_scale, pad;
    float shift, log_ref[3];
    uint64_t block_bytes, outlier_count;
    double log_rmse, s_rel_rmse, bytes_matrix, compress_s, peak_kb, extra_kb;
} bench_bc1_header;

static void bc1_free(bench_bc1 *c)
{
    free(c->blocks);
    free(c->perm);
    free(c->row_scale);
    free(c->outliers);
    c->blocks = NULL;
    c->perm = NULL;
    c->row_scale = NULL;
    c->outliers = NULL;
    c->ok = 0;
}

static int bc1_write(const char *path, const rad_matrix *m, const bench_bc1_header *h)
{
    const void *parts[5];
    size_t sizes[5];
    parts[0] = h, sizes[0] = sizeof *h;
    parts[1] = m->blocks, sizes[1] = m->block_bytes;
    parts[2] = m->perm, sizes[2] = (size_t)m->n * sizeof(uint32_t);
    parts[3] = m->row_scale, sizes[3] = m->row_scale ? (size_t)m->n * 3 * sizeof(float) : 0;
    parts[4] = m->outliers, sizes[4] = m->outlier_count * sizeof(rad_outlier);
    return write_file_atomic(path, parts, sizes, 5);
}

static void bc1_view(bench_bc1 *c, const bench_bc1_header *h)
{
    memset(&c->m, 0, sizeof c->m);
    c->m.kind = RAD_MATRIX_BC1;
    c->m.n = h->n;
    c->m.blocks = c->blocks;
    c->m.block_bytes = (size_t)h->block_bytes;
    c->m.n4 = h->n4;
    c->m.perm = c->perm;
    c->m.shift = h->shift;
    memcpy(c->m.log_ref, h->log_ref, sizeof h->log_ref);
    c->m.zero_level = h->zero_level;
    c->m.row_scale = c->row_scale;
    c->m.outliers = c->outliers;
    c->m.outlier_count = (size_t)h->outlier_count;
    c->log_rmse = h->log_rmse;
    c->s_rel_rmse = h->s_rel_rmse;
    c->bytes_matrix = h->bytes_matrix;
    c->compress_s = h->compress_s;
    c->peak_kb = h->peak_kb;
    c->extra_kb = h->extra_kb;
    c->reorder_used = h->reorder_used;
    c->ok = 1;
}

static int bc1_read(const char *path, uint32_t n, bench_bc1 *c)
{
    bench_bc1_header h;
    FILE *f = fopen(path, "rb");
    int ok;
    if (!f) return 0;
    ok = read_exact(f, &h, sizeof h) && memcmp(h.magic, "RADBBC1\0", 8) == 0 && h.version == BENCH_CACHE_VERSION &&
         h.n == n && h.n4 >= n && h.n4 % 4 == 0 && h.block_bytes == (uint64_t)(h.n4 / 4) * (h.n4 / 4) * 8 &&
         h.outlier_count <= (uint64_t)n * n;
    if (ok) {
        c->blocks = (uint8_t *)malloc((size_t)h.block_bytes);
        c->perm = (uint32_t *)malloc((size_t)n * sizeof(uint32_t));
        c->row_scale = h.has_row_scale ? (float *)malloc((size_t)n * 3 * sizeof(float)) : NULL;
        c->outliers = (rad_outlier *)malloc((size_t)(h.outlier_count ? h.outlier_count : 1) * sizeof(rad_outlier));
        ok = c->blocks && c->perm && c->outliers && (!h.has_row_scale || c->row_scale) &&
             read_exact(f, c->blocks, (size_t)h.block_bytes) && read_exact(f, c->perm, (size_t)n * sizeof(uint32_t)) &&
             (!h.has_row_scale || read_exact(f, c->row_scale, (size_t)n * 3 * sizeof(float))) &&
             read_exact(f, c->outliers, (size_t)h.outlier_count * sizeof(rad_outlier));
    }
    fclose(f);
    if (!ok) {
        bc1_free(c);
        return 0;
    }
    bc1_view(c, &h);
    return 1;
}

static void bc1_header_from(bench_bc1_header *h, const rad_matrix *m, const rad_bake_info *ci, double secs,
                            double peak_kb, double extra_kb)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, "RADBBC1\0", 8);
    h->version = BENCH_CACHE_VERSION;
    h->n = m->n;
    h->n4 = m->n4;
    h->zero_level = m->zero_level;
    h->reorder_used = ci->reorder;
    h->quality = ci->quality;
    h->has_row_scale = m->row_scale != NULL;
    h->shift = m->shift;
    memcpy(h->log_ref, m->log_ref, sizeof h->log_ref);
    h->block_bytes = m->block_bytes;
    h->outlier_count = m->outlier_count;
    h->log_rmse = ci->log_rmse;
    h->s_rel_rmse = ci->s_rel_rmse;
    h->bytes_matrix = (double)ci->bytes_matrix;
    h->compress_s = secs;
    h->peak_kb = peak_kb;
    h->extra_kb = extra_kb;
}

static void setting_desc(const bench_setting *s, rad_compress_desc *cd)
{
    memset(cd, 0, sizeof *cd);
    cd->format = RAD_FORMAT_BC1;
    cd->shift = s->shift;
    cd->outlier_mode = s->outlier_mode;
    cd->outlier_value = s->outlier_value;
    cd->reorder = s->reorder;
    cd->quality = RAD_QUALITY_FAST + s->quality; /* s->quality is the encoder level */
    cd->dense = 1; /* the bench's BC1 cache files and views hold the dense block layout */
}

typedef struct compress_job {
    const rad_bake *bake;
    const bench_setting *set;
    const char *path;
    double rss_at_fork_kb;
} compress_job;

/* In a child: compress the inherited float bake one way and write the result to the cache. */
static int compress_child(const bench_ctx *cx, const void *a, const void *b)
{
    const compress_job *j = (const compress_job *)a;
    rad_compress_desc cd;
    rad_bake *cb = NULL;
    rad_bake_info ci;
    rad_matrix m;
    bench_bc1_header h;
    double t0, secs, peak;
    rad_result r;
    (void)b;
    setting_desc(j->set, &cd);
    t0 = now_s();
    r = rad_bake_compress(j->bake, &cd, &cb);
    secs = now_s() - t0;
    if (r) {
        fprintf(stderr, "rad bench: compress %s: %s\n", j->set->label, rad_result_string(r));
        return 1;
    }
    peak = peak_rss_kb();
    rad_bake_get_info(cb, &ci);
    rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &m);
    bc1_header_from(&h, &m, &ci, secs, peak, peak - j->rss_at_fork_kb);
    r = bc1_write(j->path, &m, &h) == 0 ? RAD_OK : RAD_ERROR_IO;
    rad_bake_destroy(cb);
    (void)cx;
    return r == RAD_OK ? 0 : 1;
}

static const char *threshold_text(const bench_setting *s, char *buf, size_t size)
{
    switch (s->outlier_mode) {
    case RAD_OUTLIERS_NONE: sfmt(buf, size, "none"); break;
    case RAD_OUTLIERS_ENTRIES: sfmt(buf, size, "entries:%g", s->outlier_value); break;
    case RAD_OUTLIERS_ENERGY: sfmt(buf, size, "energy:%g", s->outlier_value); break;
    case RAD_OUTLIERS_ABSOLUTE: sfmt(buf, size, "%g", s->outlier_value); break;
    default: sfmt(buf, size, "default"); break;
    }
    return buf;
}

static const char *reorder_text(uint32_t r)
{
    switch (r) {
    case RAD_REORDER_NONE: return "none";
    case RAD_REORDER_CURVE: return "curve";
    case RAD_REORDER_CHAIN: return "chain";
    case RAD_REORDER_SKETCH: return "sketch";
    default: return "default";
    }
}

/* The settings: the default everywhere; on sweep sizes one change at a time around it (all of
 * them up to 4096 patches; above, where one compression takes tens of seconds, the ones that
 * move the error or the time most: level 0, shift 6, 2 % outliers, curve order). */
static int bench_settings(int sweep, int quick, uint32_t n, bench_setting *out)
{
    static const bench_setting all[] = {
        {"default", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"level0", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 0},
        {"level2", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 2},
        {"shift4", 4.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"shift6", 6.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"shift12", 12.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"outliers-none", 8.0f, RAD_OUTLIERS_NONE, 0.0f, RAD_REORDER_DEFAULT, 1},
        {"outliers-0.1%", 8.0f, RAD_OUTLIERS_ENTRIES, 0.001f, RAD_REORDER_DEFAULT, 1},
        {"outliers-2%", 8.0f, RAD_OUTLIERS_ENTRIES, 0.02f, RAD_REORDER_DEFAULT, 1},
        {"reorder-none", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_NONE, 1},
        {"reorder-curve", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_CURVE, 1},
    };
    static const int large[] = {0, 1, 4, 8, 10};
    int count = sweep ? (quick ? 2 : (int)(sizeof all / sizeof all[0])) : 1, i;
    if (sweep && !quick && n > 4096) {
        count = (int)(sizeof large / sizeof large[0]);
        for (i = 0; i < count; ++i) out[i] = all[large[i]];
        return count;
    }
    memcpy(out, all, (size_t)count * sizeof all[0]);
    return count;
}

/* ------------------------------------------------------------ synthetic S */
typedef struct bench_synth {
    rad_bake *bake; /* built through rad/internal.h: patches, F, rho, S (see below) */
    double *neumann;/* infinite-bounce solution of F for the direct light, double */
} bench_synth;

/* A room of 6 walls (unit cube) split into N patches, face by face in raster order:
 *   F_ij = A_j cos_i cos_j / (pi r^2 + A_j) between patches on different walls (0 on the same
 *          wall: coplanar), scaled so the largest row sum is 0.9;
 *   rho   per wall (red left, green right, grey floor, white others): channel-correlated;
 *   S_c   = F diag(rho_c) + beta_c u v_c^T, with u_i = sum_j F_ij, v_cj = A_j rho_jc / A,
 *           beta_c = lambda_c / (1 - lambda_c), lambda_c = sum_j v_cj u_j: the first bounce
 *           exactly plus a smooth rank-one multi-bounce term (uniform-room approximation).
 * Smooth, distance-decaying, non-negative, block-structured by wall, O(N^2) to build. S is
 * NOT (I - F diag rho)^-1 - I: float/BC1 rows are compared with this S in double, naive rows
 * with the infinite-bounce solution of F (Neumann series in double). */
static rad_result synth_build(const rad_hooks *hooks, uint32_t n, bench_synth *out)
{
    static const float albedo[6][3] = {{0.62f, 0.10f, 0.09f}, {0.12f, 0.50f, 0.10f}, {0.40f, 0.36f, 0.30f},
                                       {0.60f, 0.60f, 0.58f}, {0.60f, 0.60f, 0.58f}, {0.60f, 0.60f, 0.58f}};
    rad_bake *b;
    rad__patches *p;
    uint32_t i, j, f, c;
    size_t nn = (size_t)n * n;
    double *u, atot = 0.0, maxrow = 0.0, lam[3] = {0, 0, 0};
    memset(out, 0, sizeof *out);
    b = (rad_bake *)rad__calloc(hooks, 1, sizeof *b);
    if (!b) return RAD_ERROR_OUT_OF_MEMORY;
    b->hooks = *hooks;
    p = &b->patches;
    p->n = n;
    p->pos = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    p->nrm = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    p->area = (float *)rad__calloc(hooks, n, sizeof(float));
    p->albedo = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    p->axis = (uint8_t *)rad__calloc(hooks, n, 1);
    b->rho = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    b->F = (float *)rad__calloc(hooks, nn, sizeof(float));
    for (c = 0; c < 3; ++c) b->S[c] = (float *)rad__calloc(hooks, nn, sizeof(float));
    u = (double *)calloc(n, sizeof(double));
    out->neumann = (double *)calloc((size_t)n * 3, sizeof(double));
    if (!p->pos || !p->nrm || !p->area || !p->albedo || !p->axis || !b->rho || !b->F || !b->S[0] || !b->S[1] ||
        !b->S[2] || !u || !out->neumann) {
        rad_bake_destroy(b);
        free(u);
        free(out->neumann);
        out->neumann = NULL;
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    /* patches: wall f gets n/6 (+1 for the first n%6), on a g x g grid of its unit square */
    for (f = 0, i = 0; f < 6; ++f) {
        uint32_t cnt = n / 6 + (f < n % 6 ? 1u : 0u), g = 1, k, axis = f / 2;
        float sign = (f % 2) ? -1.0f : 1.0f, plane = (f % 2) ? 1.0f : 0.0f;
        while (g * g < cnt) g++;
        for (k = 0; k < cnt; ++k, ++i) {
            float s = ((float)(k % g) + 0.5f) / (float)g, t = ((float)(k / g) + 0.5f) / (float)g;
            float *pp = p->pos + 3 * (size_t)i, *nn3 = p->nrm + 3 * (size_t)i;
            pp[axis] = plane;
            pp[(axis + 1) % 3] = s;
            pp[(axis + 2) % 3] = t;
            nn3[0] = nn3[1] = nn3[2] = 0.0f;
            nn3[axis] = sign; /* inward */
            p->area[i] = 1.0f / (float)(g * g);
            p->axis[i] = (uint8_t)(2 * axis + (sign < 0 ? 1 : 0));
            for (c = 0; c < 3; ++c) p->albedo[3 * (size_t)i + c] = b->rho[3 * (size_t)i + c] = albedo[f][c];
            atot += p->area[i];
        }
    }
    for (i = 0; i < n; ++i) {
        const float *pi = p->pos + 3 * (size_t)i, *ni = p->nrm + 3 * (size_t)i;
        float *row = b->F + (size_t)i * n;
        double s = 0.0;
        for (j = 0; j < n; ++j) {
            const float *pj = p->pos + 3 * (size_t)j, *nj = p->nrm + 3 * (size_t)j;
            float d[3], r2, ci, cj;
            if (p->axis[i] == p->axis[j]) continue;
            d[0] = pj[0] - pi[0];
            d[1] = pj[1] - pi[1];
            d[2] = pj[2] - pi[2];
            r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            ci = (ni[0] * d[0] + ni[1] * d[1] + ni[2] * d[2]);
            cj = -(nj[0] * d[0] + nj[1] * d[1] + nj[2] * d[2]);
            if (ci <= 0.0f || cj <= 0.0f) continue;
            row[j] = p->area[j] * (ci * cj / r2) / (3.14159265f * r2 + p->area[j]);
            s += row[j];
        }
        if (s > maxrow) maxrow = s;
    }
    for (i = 0; i < n; ++i) {
        float *row = b->F + (size_t)i * n;
        double s = 0.0;
        for (j = 0; j < n; ++j) {
            row[j] = (float)(row[j] * (0.9 / maxrow));
            s += row[j];
        }
        u[i] = s;
    }
    for (c = 0; c < 3; ++c) {
        for (j = 0; j < n; ++j) lam[c] += p->area[j] * b->rho[3 * (size_t)j + c] / atot * u[j];
    }
    for (c = 0; c < 3; ++c) {
        double beta = lam[c] / (1.0 - lam[c]);
        for (i = 0; i < n; ++i) {
            const float *frow = b->F + (size_t)i * n;
            float *srow = b->S[c] + (size_t)i * n;
            for (j = 0; j < n; ++j)
                srow[j] = (float)((double)frow[j] * b->rho[3 * (size_t)j + c] +
                                  beta * u[i] * p->area[j] * b->rho[3 * (size_t)j + c] / atot);
        }
    }
    free(u);
    b->info.patch_count = n;
    b->info.bounces = RAD_BOUNCES_INFINITE;
    b->info.bytes_s = (uint64_t)nn * 12u;
    b->info.bytes_f = (uint64_t)nn * 4u;
    b->info.bytes_matrix = b->info.bytes_s;
    out->bake = b;
    return RAD_OK;
}

/* Direct light for the synthetic room: a warm ceiling lamp, falling off with distance. */
static void synth_direct(const rad_bake *b, float *direct)
{
    const rad__patches *p = &b->patches;
    uint32_t i;
    for (i = 0; i < p->n; ++i) {
        const float *q = p->pos + 3 * (size_t)i;
        float d2 = (q[0] - 0.5f) * (q[0] - 0.5f) + (q[1] - 0.95f) * (q[1] - 0.95f) + (q[2] - 0.5f) * (q[2] - 0.5f);
        float e = 1.0f / (0.05f + d2);
        direct[3 * (size_t)i] = e;
        direct[3 * (size_t)i + 1] = 0.8f * e;
        direct[3 * (size_t)i + 2] = 0.6f * e;
    }
}

/* y = sum_{i>=1} (F diag rho)^i x in double, until the terms stop mattering. */
static void neumann_solve(const rad_bake *b, const float *x, double *y)
{
    uint32_t n = b->patches.n, i, j, it;
    double *t = (double *)calloc((size_t)n * 3, sizeof(double)), *u = (double *)calloc((size_t)n * 3, sizeof(double));
    int c;
    if (!t || !u) {
        free(t);
        free(u);
        return;
    }
    for (i = 0; i < 3 * n; ++i) t[i] = x[i], y[i] = 0.0;
    for (it = 0; it < 500; ++it) {
        double tn = 0.0, yn = 0.0;
        for (j = 0; j < n; ++j)
            for (c = 0; c < 3; ++c) u[3 * (size_t)j + c] = b->rho[3 * (size_t)j + c] * t[3 * (size_t)j + c];
        for (i = 0; i < n; ++i) {
            const float *row = b->F + (size_t)i * n;
            double s0 = 0, s1 = 0, s2 = 0;
            for (j = 0; j < n; ++j) {
                double f = row[j];
                s0 += f * u[3 * (size_t)j];
                s1 += f * u[3 * (size_t)j + 1];
                s2 += f * u[3 * (size_t)j + 2];
            }
            t[3 * (size_t)i] = s0;
            t[3 * (size_t)i + 1] = s1;
            t[3 * (size_t)i + 2] = s2;
        }
        for (i = 0; i < 3 * n; ++i) {
            y[i] += t[i];
            tn += t[i] * t[i];
            yn += y[i] * y[i];
        }
        if (tn <= 1e-28 * yn) break;
    }
    free(t);
    free(u);
}

/* In process: compress the synthetic bake (it keeps its float S for the next setting). */
static int synth_compress(bench_synth *sy, const bench_setting *set, bench_bc1 *out)
{
    rad_compress_desc cd;
    rad_bake_info ci;
    rad_matrix m;
    bench_bc1_header h;
    double t0, secs, rss0 = current_rss_kb();
    rad_result r;
    setting_desc(set, &cd);
    cd.keep_float = 1;
    t0 = now_s();
    r = rad__compress(sy->bake, &cd, NULL, NULL);
    secs = now_s() - t0;
    if (r) {
        sfmt(out->reason, sizeof out->reason, "compress: %s", rad_result_string(r));
        return 0;
    }
    rad_bake_get_info(sy->bake, &ci);
    rad_bake_get_matrix(sy->bake, RAD_MATRIX_BC1, &m);
    bc1_header_from(&h, &m, &ci, secs, peak_rss_kb(), current_rss_kb() - rss0);
    out->blocks = (uint8_t *)malloc(m.block_bytes);
    out->perm = (uint32_t *)malloc((size_t)m.n * sizeof(uint32_t));
    out->row_scale = m.row_scale ? (float *)malloc((size_t)m.n * 3 * sizeof(float)) : NULL;
    out->outliers = (rad_outlier *)malloc((m.outlier_count ? m.outlier_count : 1) * sizeof(rad_outlier));
    if (!out->blocks || !out->perm || !out->outliers || (m.row_scale && !out->row_scale)) {
        bc1_free(out);
        sfmt(out->reason, sizeof out->reason, "out of memory");
        return 0;
    }
    memcpy(out->blocks, m.blocks, m.block_bytes);
    memcpy(out->perm, m.perm, (size_t)m.n * sizeof(uint32_t));
    if (m.row_scale) memcpy(out->row_scale, m.row_scale, (size_t)m.n * 3 * sizeof(float));
    memcpy(out->outliers, m.outliers, m.outlier_count * sizeof(rad_outlier));
    bc1_view(out, &h);
    return 1;
}

/* ------------------------------------------------------------ references */
typedef struct bench_refs {
    uint32_t n;
    float *direct;
    double *exact;        /* float/BC1 rows: exact solve (bakes) or the synthetic S in double */
    double *exact_naive;  /* naive rows: exact solve (bakes) or the Neumann solution of F */
    double *sref;         /* float S in double */
    double *kref[BENCH_MAX_LIST]; /* sum_{i=1..k} (F diag rho)^i direct in double, per bounce count */
    const char *ref_s, *ref_naive;
} bench_refs;

static void refs_free(bench_refs *r)
{
    int k;
    free(r->direct);
    free(r->exact);
    if (r->exact_naive != r->exact) free(r->exact_naive);
    free(r->sref);
    for (k = 0; k < BENCH_MAX_LIST; ++k) free(r->kref[k]);
    memset(r, 0, sizeof *r);
}

typedef struct bounce_job {
    const float *F;
    const double *u;
    double *t;
    uint32_t n;
} bounce_job;

static void bounce_task(void *vctx, size_t begin, size_t end)
{
    const bounce_job *j = (const bounce_job *)vctx;
    size_t i, jj;
    for (i = begin; i < end; ++i) {
        const float *row = j->F + i * j->n;
        double s0 = 0, s1 = 0, s2 = 0;
        for (jj = 0; jj < j->n; ++jj) {
            double f = row[jj];
            s0 += f * j->u[3 * jj];
            s1 += f * j->u[3 * jj + 1];
            s2 += f * j->u[3 * jj + 2];
        }
        j->t[3 * i] = s0;
        j->t[3 * i + 1] = s1;
        j->t[3 * i + 2] = s2;
    }
}

/* k-bounce references for every k in ks (ascending or not) in one pass up to max k:
 * t_1 = F (rho o x), t_{i+1} = F (rho o t_i), y_k = sum_{i<=k} t_i, all in double. */
static int bounce_refs(bench_ctx *cx, const rad_matrix *fm, const float *x, const uint32_t *ks, int nk, double **out)
{
    uint32_t n = fm->n, kmax = 0, b, i;
    double *t = (double *)calloc((size_t)n * 3, sizeof(double)), *u = (double *)calloc((size_t)n * 3, sizeof(double));
    double *y = (double *)calloc((size_t)n * 3, sizeof(double));
    bounce_job j;
    int q;
    if (!t || !u || !y) {
        free(t);
        free(u);
        free(y);
        return -1;
    }
    for (q = 0; q < nk; ++q) {
        if (ks[q] > kmax) kmax = ks[q];
        out[q] = (double *)calloc((size_t)n * 3, sizeof(double));
        if (!out[q]) kmax = 0;
    }
    for (i = 0; i < 3 * n; ++i) t[i] = x[i];
    j.F = fm->f;
    j.u = u;
    j.t = t;
    j.n = n;
    for (b = 1; b <= kmax; ++b) {
        for (i = 0; i < 3 * n; ++i) u[i] = (double)fm->rho[i] * t[i];
        rad_threads_parallel_for(bounce_task, &j, n, &cx->threads);
        for (i = 0; i < 3 * n; ++i) y[i] += t[i];
        for (q = 0; q < nk; ++q)
            if (ks[q] == b && out[q]) memcpy(out[q], y, (size_t)n * 3 * sizeof(double));
    }
    free(t);
    free(u);
    free(y);
    return kmax ? 0 : -1;
}

typedef struct bench_exact_header {
    char magic[8];
    uint32_t version, n;
    double sum, sum2; /* of the direct light it was solved for */
} bench_exact_header;

static void direct_sums(const float *d, uint32_t n, double *s, double *s2)
{
    uint32_t i;
    *s = *s2 = 0.0;
    for (i = 0; i < 3 * n; ++i) {
        *s += d[i];
        *s2 += (double)d[i] * d[i] * (double)(i % 7 + 1);
    }
}

/* Exact infinite-bounce solution (O(n^3) LU in double), cached per bake and light. */
static int exact_solution(bench_ctx *cx, const bench_case *bc, const rad_bake *bake, const float *direct, double *out)
{
    char path[BENCH_PATH + 16];
    bench_exact_header h;
    FILE *f;
    double s, s2, t0;
    rad_result r;
    sfmt(path, sizeof path, "%s.exact", bc->radb);
    direct_sums(direct, bc->n, &s, &s2);
    f = fopen(path, "rb");
    if (f) {
        int ok = read_exact(f, &h, sizeof h) && memcmp(h.magic, "RADBEXA\0", 8) == 0 && h.version == BENCH_CACHE_VERSION &&
                 h.n == bc->n && h.sum == s && h.sum2 == s2 && read_exact(f, out, (size_t)bc->n * 3 * sizeof(double));
        fclose(f);
        if (ok) return 0;
    }
    note(cx->o.quiet, "%s n=%u: exact solve in double (LU)", bc->scene, bc->n);
    t0 = now_s();
    r = rad_bake_solve_exact(bake, direct, out);
    if (r) return bench_fail("exact solve: %s", rad_result_string(r));
    note(cx->o.quiet, "%s n=%u: exact solve %.1f s", bc->scene, bc->n, now_s() - t0);
    memset(&h, 0, sizeof h);
    memcpy(h.magic, "RADBEXA\0", 8);
    h.version = BENCH_CACHE_VERSION;
    h.n = bc->n;
    h.sum = s;
    h.sum2 = s2;
    {
        const void *parts[2];
        size_t sizes[2];
        parts[0] = &h, sizes[0] = sizeof h;
        parts[1] = out, sizes[1] = (size_t)bc->n * 3 * sizeof(double);
        write_file_atomic(path, parts, sizes, 2); /* a failed cache write only costs time */
    }
    return 0;
}

/* ------------------------------------------------------------ timing */
typedef struct bench_slot {
    const char *variant;
    uint32_t bounces;
    int kidx;                 /* index into the bounce list (naive) */
    const bench_bc1 *bc1;     /* bc1 */
    int portable;
    rad_matrix m;
    rad_device *dev;
    float *y;
    double t[BENCH_MAX_REPEAT];
    int nt;
    double upload_ms, device_bytes;
    char device[128];
    int failed;
    char reason[256];
} bench_slot;

static void slot_fail(bench_slot *s, const char *what, rad_result r, const bench_log *log)
{
    s->failed = 1;
    sfmt(s->reason, sizeof s->reason, "%s: %s%s%s", what, rad_result_string(r), log->last[0] ? " - " : "", log->last);
}

static int slot_open(bench_ctx *cx, bench_slot *s, int backend, rad_device *shared)
{
    rad_device_desc dd;
    rad_device_info info;
    rad_result r;
    double t0;
    cx->log.last[0] = 0;
    if (shared) {
        s->dev = shared;
    } else {
        memset(&dd, 0, sizeof dd);
        dd.backend = backend;
        dd.flags = s->portable ? RAD_DEVICE_PORTABLE : 0;
        dd.hooks = cx->hooks;
        r = rad_device_create(&dd, &s->dev);
        if (r) {
            slot_fail(s, "device", r, &cx->log);
            s->dev = NULL;
            return 0;
        }
    }
    t0 = now_s();
    r = rad_device_upload_matrix(s->dev, &s->m);
    s->upload_ms = (now_s() - t0) * 1e3;
    if (r) {
        slot_fail(s, "upload", r, &cx->log);
        return 0;
    }
    if (rad_device_get_info(s->dev, &info) == RAD_OK) {
        sfmt(s->device, sizeof s->device, "%s", info.name);
        s->device_bytes = (double)info.device_bytes;
    }
    return 1;
}

static int slot_relight(bench_ctx *cx, bench_slot *s, const float *direct, double *secs)
{
    double t0 = now_s();
    rad_result r;
    cx->log.last[0] = 0;
    r = rad_device_relight(s->dev, direct, s->y);
    *secs = now_s() - t0;
    if (r) {
        slot_fail(s, "relight", r, &cx->log);
        return 0;
    }
    return 1;
}

static void fill_row_common(bench_row *row, const bench_case *bc, int backend, const bench_slot *s)
{
    sfmt(row->scene, sizeof row->scene, "%s", bc->scene);
    row->n = bc->n;
    row->n_target = bc->n_target;
    sfmt(row->backend, sizeof row->backend, "%s%s", rad_backend_name(backend), s && s->portable ? "-portable" : "");
    if (s) {
        row->variant = s->variant;
        row->bounces = s->bounces;
        sfmt(row->device, sizeof row->device, "%s", s->device);
        if (s->bc1) {
            char buf[32];
            sfmt(row->setting, sizeof row->setting, "%s", s->bc1->set.label);
            row->shift = s->bc1->set.shift;
            sfmt(row->threshold, sizeof row->threshold, "%s", threshold_text(&s->bc1->set, buf, sizeof buf));
            sfmt(row->reorder, sizeof row->reorder, "%s", reorder_text(s->bc1->reorder_used));
            row->level = (int)s->bc1->set.quality;
        }
    }
}

static void skip_row(bench_ctx *cx, const bench_case *bc, int backend, const char *variant, uint32_t bounces,
                     const char *setting, const char *reason)
{
    bench_row *row = new_row(cx);
    if (!row) return;
    fill_row_common(row, bc, backend, NULL);
    if (backend < 0) strcpy(row->backend, "-");
    row->skipped = 1;
    row->variant = variant;
    row->bounces = bounces;
    if (setting) sfmt(row->setting, sizeof row->setting, "%s", setting);
    sfmt(row->reason, sizeof row->reason, "%s", reason);
}

static void emit_slot_row(bench_ctx *cx, const bench_case *bc, int backend, bench_slot *s, const bench_refs *rf)
{
    bench_row *row = new_row(cx);
    double n2 = (double)bc->n * (double)bc->n;
    size_t n3 = (size_t)bc->n * 3;
    if (!row) return;
    fill_row_common(row, bc, backend, s);
    if (s->failed || s->nt == 0) {
        row->skipped = 1;
        sfmt(row->reason, sizeof row->reason, "%s", s->failed ? s->reason : "not timed");
        return;
    }
    row->ms = median_of(s->t, s->nt) * 1e3;
    {
        double mn = s->t[0], mx = s->t[0];
        int i;
        for (i = 1; i < s->nt; ++i) {
            if (s->t[i] < mn) mn = s->t[i];
            if (s->t[i] > mx) mx = s->t[i];
        }
        row->ms_min = mn * 1e3;
        row->ms_max = mx * 1e3;
    }
    row->repeat = s->nt;
    row->upload_ms = s->upload_ms;
    row->device_bytes = s->device_bytes;
    if (strcmp(s->variant, "naive") == 0) {
        row->bytes = 4.0 * n2 + 12.0 * bc->n;
        row->bytes_read = (double)s->bounces * (4.0 * n2 + 12.0 * bc->n);
        row->rel_error = rel_rms_fd(s->y, rf->exact_naive, n3);
        row->rel_error_same_bounces = rf->kref[s->kidx] ? rel_rms_fd(s->y, rf->kref[s->kidx], n3) : NAN;
        row->reference = rf->ref_naive;
        row->bound_ms = row->bytes_read / (cx->lim.bw_gbs * 1e9) * 1e3;
    } else if (strcmp(s->variant, "float") == 0) {
        row->bytes = 12.0 * n2;
        row->bytes_read = 12.0 * n2;
        row->rel_error = rel_rms_fd(s->y, rf->exact, n3);
        row->rel_error_same_bounces = row->rel_error;
        row->reference = rf->ref_s;
        row->bound_ms = row->bytes_read / (cx->lim.bw_gbs * 1e9) * 1e3;
    } else {
        const bench_bc1 *c = s->bc1;
        double n4 = (double)c->m.n4, mem_ms, alu_ms;
        row->bytes = c->bytes_matrix;
        row->bytes_read = (double)c->m.block_bytes + (double)c->m.outlier_count * sizeof(rad_outlier) +
                          (double)bc->n * (4.0 + (c->m.row_scale ? 12.0 : 0.0));
        row->rel_error = rel_rms_fd(s->y, rf->exact, n3);
        row->rel_error_same_bounces = row->rel_error;
        row->reference = rf->ref_s;
        row->log_rmse = c->log_rmse;
        row->s_rel_rmse = c->s_rel_rmse;
        row->outliers = (double)c->m.outlier_count;
        row->compress_s = c->compress_s;
        mem_ms = row->bytes_read / (cx->lim.bw_gbs * 1e9) * 1e3;
        alu_ms = n4 * n4 / (cx->lim.bc1_gtexels * 1e9) * 1e3;
        /* the portable loop has no measured rate of its own: no bound */
        row->bound_ms = s->portable ? NAN : (alu_ms > mem_ms ? alu_ms : mem_ms);
    }
    row->rel_error_vs_float = rf->sref ? rel_rms_fd(s->y, rf->sref, n3) : NAN;
    /* the bounds are this host's: only meaningful for the CPU backend */
    if (backend == RAD_BACKEND_CPU && isfinite(row->bound_ms)) row->fraction_of_bound = row->bound_ms / row->ms;
    else row->bound_ms = NAN;
}

/* Times every slot on one backend. CPU: one device per slot, all uploaded, then round-robin
 * rounds (one relight of each per round) so that load from other processes hits every variant
 * alike. Other backends: one device, the slots one after the other (a GPU context per matrix
 * would be wasteful), each with its own warm-up. */
static void run_backend(bench_ctx *cx, const bench_case *bc, int backend, bench_slot *slots, int ns,
                        const bench_refs *rf)
{
    int i, k, r, rounds = (int)cx->o.repeat;
    uint32_t seed = 12345u;
    double dt;
    for (i = 0; i < ns; ++i) {
        slots[i].y = (float *)calloc((size_t)bc->n * 3, sizeof(float));
        slots[i].nt = 0;
        /* a slot that failed before (a setting not compressed) keeps its reason */
        if (!slots[i].y && !slots[i].failed) {
            slots[i].failed = 1;
            sfmt(slots[i].reason, sizeof slots[i].reason, "out of memory");
        }
    }
    if (backend == RAD_BACKEND_CPU) {
        double round_s = 0.0;
        for (i = 0; i < ns; ++i)
            if (!slots[i].failed && slot_open(cx, &slots[i], backend, NULL)) {
                int w;
                for (w = 0; w < 2 && slot_relight(cx, &slots[i], rf->direct, &dt); ++w) {
                }
                if (!slots[i].failed) round_s += dt;
            }
        /* --repeat rounds at least, more while they fit in half the group budget (better
         * medians for the cheap sizes), fewer (>= 3) when even --repeat would not fit */
        if (round_s > 0) {
            int fit = (int)(0.5 * cx->o.group_s / round_s);
            if (fit > rounds) rounds = fit;
            if (rounds > BENCH_MAX_REPEAT) rounds = BENCH_MAX_REPEAT;
            if (rounds * round_s > cx->o.group_s) rounds = (int)(cx->o.group_s / round_s);
            if (rounds < 3) rounds = 3;
        }
        /* a new order every round (seeded shuffle), so that no variant always follows the same
         * one (a cache-flushing float S pass) or sits at the same place in a burst of load */
        for (r = 0; r < rounds; ++r) {
            int order[BENCH_MAX_SLOTS];
            for (k = 0; k < ns; ++k) order[k] = k;
            for (k = ns - 1; k > 0; --k) {
                int j = (int)(lcg_next(&seed) % (uint32_t)(k + 1)), t = order[k];
                order[k] = order[j];
                order[j] = t;
            }
            for (k = 0; k < ns; ++k) {
                bench_slot *s = &slots[order[k]];
                if (!s->failed && slot_relight(cx, s, rf->direct, &dt)) s->t[s->nt++] = dt;
            }
        }
        for (i = 0; i < ns; ++i) {
            emit_slot_row(cx, bc, backend, &slots[i], rf);
            rad_device_destroy(slots[i].dev);
            slots[i].dev = NULL;
        }
    } else {
        rad_device_desc dd;
        rad_device *dev = NULL;
        rad_result res;
        memset(&dd, 0, sizeof dd);
        dd.backend = backend;
        dd.hooks = cx->hooks;
        cx->log.last[0] = 0;
        res = rad_device_create(&dd, &dev);
        for (i = 0; i < ns; ++i) {
            bench_slot *s = &slots[i];
            if (res) {
                slot_fail(s, "device", res, &cx->log);
            } else if (over_budget(cx)) {
                s->failed = 1;
                sfmt(s->reason, sizeof s->reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
            } else if (!s->failed && slot_open(cx, s, backend, dev) && slot_relight(cx, s, rf->direct, &dt)) {
                int reps = rounds;
                if (dt * reps > cx->o.group_s / ns) reps = (int)(cx->o.group_s / ns / dt);
                if (reps < 1) reps = 1;
                if (slot_relight(cx, s, rf->direct, &dt))
                    for (r = 0; r < reps && slot_relight(cx, s, rf->direct, &dt); ++r) s->t[s->nt++] = dt;
            }
            emit_slot_row(cx, bc, backend, s, rf);
            s->dev = NULL;
        }
        rad_device_destroy(dev);
    }
    for (i = 0; i < ns; ++i) {
        free(slots[i].y);
        slots[i].y = NULL;
    }
}

/* ------------------------------------------------------------ one case */
static void point_light_for(const rad_bake *bake, rad_light *l)
{
    rad_scene_info si;
    double ext = 0.0;
    int k;
    rad_scene_get_info(rad_bake_scene(bake), &si);
    memset(l, 0, sizeof *l);
    l->type = RAD_LIGHT_POINT;
    for (k = 0; k < 3; ++k) {
        double e = (double)si.bounds_max[k] - si.bounds_min[k];
        l->position[k] = 0.5f * (si.bounds_min[k] + si.bounds_max[k]);
        if (e > ext) ext = e;
    }
    /* a point in the middle of the room, slightly up; irradiance ~1 at the walls */
    l->position[1] = si.bounds_min[1] + 0.7f * (si.bounds_max[1] - si.bounds_min[1]);
    l->intensity[0] = (float)(0.25 * ext * ext);
    l->intensity[1] = (float)(0.22 * ext * ext);
    l->intensity[2] = (float)(0.18 * ext * ext);
}

static int load_bc1_setting(bench_ctx *cx, const bench_case *bc, const rad_bake *bake, bench_synth *sy,
                            const bench_setting *set, bench_bc1 *out)
{
    char path[BENCH_PATH + 64];
    memset(out, 0, sizeof *out);
    out->set = *set;
    if (sy) return synth_compress(sy, set, out);
    sfmt(path, sizeof path, "%s/%s-bc1-%s.bin", cx->cache, bc->key, set->label);
    if (bc1_read(path, bc->n, out)) return 1;
    {
        compress_job j;
        int rc;
        double t0 = now_s();
        note(cx->o.quiet, "%s n=%u: compressing (%s)", bc->scene, bc->n, set->label);
        j.bake = bake;
        j.set = set;
        j.path = path;
        j.rss_at_fork_kb = current_rss_kb();
        rc = run_child(cx, compress_child, &j, NULL);
        if (rc != 0) {
            sfmt(out->reason, sizeof out->reason, "compression failed (child exit %d)", rc);
            return 0;
        }
        note(cx->o.quiet, "%s n=%u: compressed (%s) in %.1f s", bc->scene, bc->n, set->label, now_s() - t0);
    }
    if (!bc1_read(path, bc->n, out)) {
        sfmt(out->reason, sizeof out->reason, "cannot read back %s", path);
        return 0;
    }
    return 1;
}

static int run_case(bench_ctx *cx, bench_case *bc, const int *backends, int nbk)
{
    bench_refs rf;
    bench_bc1 bc1s[BENCH_MAX_SETTINGS];
    bench_setting sets[BENCH_MAX_SETTINGS];
    bench_slot slots[BENCH_MAX_SLOTS];
    bench_synth sy;
    rad_bake *bake = NULL;
    rad_matrix fm, sm;
    rad_result r;
    int nset, i, k, b, rc = 0;
    const uint32_t *ks = cx->o.bounces;
    int nk = cx->o.nbounces;
    memset(&rf, 0, sizeof rf);
    memset(&sy, 0, sizeof sy);
    memset(bc1s, 0, sizeof bc1s);
    if (bc->skip) {
        note(cx->o.quiet, "%s: SKIPPED: %s", bc->scene, bc->reason);
        skip_row(cx, bc, -1, "naive", ks[0], NULL, bc->reason);
        skip_row(cx, bc, -1, "float", RAD_BOUNCES_INFINITE, NULL, bc->reason);
        skip_row(cx, bc, -1, "bc1", RAD_BOUNCES_INFINITE, "default", bc->reason);
        return 0;
    }
    if (bc->synthetic) {
        note(cx->o.quiet, "synthetic n=%u: building F and S", bc->n);
        r = synth_build(&cx->hooks, bc->n, &sy);
        if (r) return bench_fail("synthetic S: %s", rad_result_string(r));
        bake = sy.bake;
    } else {
        double t0 = now_s();
        r = rad_bake_load(bc->radb, &cx->hooks, &bake);
        if (r) return bench_fail("%s: %s", bc->radb, rad_result_string(r));
        note(cx->o.quiet, "%s n=%u: loaded the bake in %.1f s", bc->scene, bc->n, now_s() - t0);
    }
    {
        rad_bake_info info;
        rad_bake_get_info(bake, &info);
        bc->n = info.patch_count;
    }
    rf.n = bc->n;
    rf.direct = (float *)calloc((size_t)bc->n * 3, sizeof(float));
    rf.exact = (double *)calloc((size_t)bc->n * 3, sizeof(double));
    rf.sref = (double *)calloc((size_t)bc->n * 3, sizeof(double));
    if (!rf.direct || !rf.exact || !rf.sref) {
        rc = bench_fail("out of memory");
        goto done;
    }
    if (rad_bake_get_matrix(bake, RAD_MATRIX_FORM_FACTORS_F32, &fm) || rad_bake_get_matrix(bake, RAD_MATRIX_RGB_F32, &sm)) {
        rc = bench_fail("%s: the bake holds no F or no float S", bc->radb);
        goto done;
    }
    if (bc->synthetic) {
        synth_direct(bake, rf.direct);
        rad_matrix_multiply_reference(&sm, rf.direct, rf.sref);
        memcpy(rf.exact, rf.sref, (size_t)bc->n * 3 * sizeof(double));
        rf.exact_naive = sy.neumann;
        sy.neumann = NULL;
        neumann_solve(bake, rf.direct, rf.exact_naive);
        rf.ref_s = "synthetic S in double";
        rf.ref_naive = "infinite bounces of the synthetic F in double (Neumann series)";
    } else {
        rad_direct_desc dd;
        rad_light light;
        memset(&dd, 0, sizeof dd);
        if (bc->point_light) {
            point_light_for(bake, &light);
            dd.lights = &light;
            dd.light_count = 1;
            dd.skip_emitters = 1;
        }
        r = rad_bake_direct(bake, &dd, rf.direct);
        if (r) {
            rc = bench_fail("direct light: %s", rad_result_string(r));
            goto done;
        }
        if (exact_solution(cx, bc, bake, rf.direct, rf.exact)) {
            rc = 1;
            goto done;
        }
        rf.exact_naive = rf.exact;
        rad_matrix_multiply_reference(&sm, rf.direct, rf.sref);
        rf.ref_s = rf.ref_naive = "exact infinite bounces in double (rad_bake_solve_exact)";
    }
    if (bounce_refs(cx, &fm, rf.direct, ks, nk, rf.kref)) {
        rc = bench_fail("out of memory (k-bounce references)");
        goto done;
    }
    nset = bench_settings(bc->sweep, cx->o.quick, bc->n, sets);
    for (i = 0; i < nset; ++i) {
        if (over_budget(cx) && i > 0) {
            sfmt(bc1s[i].reason, sizeof bc1s[i].reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
            bc1s[i].set = sets[i];
            continue;
        }
        load_bc1_setting(cx, bc, bake, bc->synthetic ? &sy : NULL, &sets[i], &bc1s[i]);
    }
    {
        bench_cost *cost = find_cost(cx, bc->scene, bc->n_target);
        if (cost && bc1s[0].ok) {
            cost->t_compress = bc1s[0].compress_s;
            cost->kb_compress = bc1s[0].peak_kb;
            cost->kb_compress_extra = bc1s[0].extra_kb;
        }
    }
    for (b = 0; b < nbk; ++b) {
        int backend = backends[b], ns = 0;
        memset(slots, 0, sizeof slots);
        for (k = 0; k < nk && ns < BENCH_MAX_SLOTS; ++k) {
            bench_slot *s = &slots[ns++];
            s->variant = "naive";
            s->bounces = ks[k];
            s->kidx = k;
            s->m = fm;
            s->m.bounces = ks[k];
        }
        slots[ns].variant = "float";
        slots[ns].bounces = RAD_BOUNCES_INFINITE;
        slots[ns++].m = sm;
        for (i = 0; i < nset && ns < BENCH_MAX_SLOTS; ++i) {
            bench_slot *s = &slots[ns++];
            s->variant = "bc1";
            s->bounces = RAD_BOUNCES_INFINITE;
            s->bc1 = &bc1s[i];
            if (bc1s[i].ok) s->m = bc1s[i].m;
            else {
                s->failed = 1;
                sfmt(s->reason, sizeof s->reason, "%s", bc1s[i].reason);
            }
        }
        if (cx->o.portable && backend == RAD_BACKEND_CPU && bc1s[0].ok && ns < BENCH_MAX_SLOTS) {
            bench_slot *s = &slots[ns++];
            s->variant = "bc1";
            s->bounces = RAD_BOUNCES_INFINITE;
            s->bc1 = &bc1s[0];
            s->m = bc1s[0].m;
            s->portable = 1;
        }
        if (!rad_backend_compiled(backend)) {
            for (i = 0; i < ns; ++i) {
                slots[i].failed = 1;
                sfmt(slots[i].reason, sizeof slots[i].reason, "backend '%s' is not compiled into this build",
                         rad_backend_name(backend));
                emit_slot_row(cx, bc, backend, &slots[i], &rf);
            }
            continue;
        }
        /* The CPU rows carry the targets: they are always timed (each case's timing is bounded
         * by group_s anyway); the budget skips only the other backends' rows. */
        if (backend != RAD_BACKEND_CPU && over_budget(cx)) {
            for (i = 0; i < ns; ++i) {
                slots[i].failed = 1;
                sfmt(slots[i].reason, sizeof slots[i].reason, "time budget (--budget %.0f s) used up", cx->o.budget_s);
                emit_slot_row(cx, bc, backend, &slots[i], &rf);
            }
            continue;
        }
        note(cx->o.quiet, "%s n=%u: timing %d variants on %s", bc->scene, bc->n, ns, rad_backend_name(backend));
        run_backend(cx, bc, backend, slots, ns, &rf);
    }
done:
    for (i = 0; i < BENCH_MAX_SETTINGS; ++i) bc1_free(&bc1s[i]);
    refs_free(&rf);
    free(sy.neumann);
    rad_bake_destroy(bake);
    return rc;
}

/* ------------------------------------------------------------ Pareto front */
/* A row is on the front of its scene, n and backend when no other timed row there is at
 * least as fast AND at least as accurate (against the exact solve), one of them strictly. */
static void mark_pareto(bench_ctx *cx)
{
    size_t i, j;
    for (i = 0; i < cx->nrows; ++i) {
        bench_row *a = &cx->rows[i];
        if (a->skipped || !isfinite(a->ms) || !isfinite(a->rel_error)) continue;
        a->pareto = 1;
        for (j = 0; j < cx->nrows && a->pareto; ++j) {
            const bench_row *b = &cx->rows[j];
            if (j == i || b->skipped || !isfinite(b->ms) || !isfinite(b->rel_error)) continue;
            if (strcmp(a->scene, b->scene) || a->n != b->n || strcmp(a->backend, b->backend)) continue;
            if (b->ms <= a->ms && b->rel_error <= a->rel_error && (b->ms < a->ms || b->rel_error < a->rel_error))
                a->pareto = 0;
        }
    }
}

/* ------------------------------------------------------------ output */
static void json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; ++s) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') fprintf(f, "\\%c", ch);
        else if (ch < 0x20) fprintf(f, "\\u%04x", ch);
        else fputc(ch, f);
    }
    fputc('"', f);
}

static void json_num(FILE *f, double v)
{
    if (isfinite(v)) fprintf(f, "%.6g", v);
    else fputs("null", f);
}

/* Column names shared by JSON keys and the CSV header. */
static const char *const bench_cols[] = {
    "status", "scene", "n", "n_target", "backend", "device", "variant", "bounces", "setting", "shift", "threshold",
    "reorder", "level", "ms", "ms_min", "ms_max", "repeat", "upload_ms", "bytes", "bytes_per_element", "bytes_read",
    "device_bytes", "bound_ms", "fraction_of_bound", "rel_error", "rel_error_same_bounces", "rel_error_vs_float",
    "log_rmse", "s_rel_rmse", "outliers", "compress_s", "pareto", "reference", "reason"};
#define BENCH_NCOLS ((int)(sizeof bench_cols / sizeof bench_cols[0]))

/* Value of column c of a row: *num is set for numbers (NAN = null), *str for strings. */
static void row_col(const bench_row *r, int c, double *num, const char **str, char *buf, size_t size)
{
    *str = NULL;
    *num = NAN;
    switch (c) {
    case 0: *str = r->skipped ? "skipped" : "ok"; break;
    case 1: *str = r->scene; break;
    case 2: *num = r->n; break;
    case 3: *num = r->n_target; break;
    case 4: *str = r->backend; break;
    case 5: *str = r->device; break;
    case 6: *str = r->variant ? r->variant : ""; break;
    case 7:
        if (r->bounces == RAD_BOUNCES_INFINITE) *str = "inf";
        else *num = r->bounces;
        break;
    case 8: *str = r->setting; break;
    case 9: *num = r->shift; break;
    case 10: *str = r->threshold; break;
    case 11: *str = r->reorder; break;
    case 12: *num = r->level >= 0 ? (double)r->level : NAN; break;
    case 13: *num = r->ms; break;
    case 14: *num = r->ms_min; break;
    case 15: *num = r->ms_max; break;
    case 16: *num = r->skipped ? NAN : (double)r->repeat; break;
    case 17: *num = r->upload_ms; break;
    case 18: *num = r->bytes; break;
    case 19: *num = r->bytes / ((double)r->n * r->n); break;
    case 20: *num = r->bytes_read; break;
    case 21: *num = r->device_bytes; break;
    case 22: *num = r->bound_ms; break;
    case 23: *num = r->fraction_of_bound; break;
    case 24: *num = r->rel_error; break;
    case 25: *num = r->rel_error_same_bounces; break;
    case 26: *num = r->rel_error_vs_float; break;
    case 27: *num = r->log_rmse; break;
    case 28: *num = r->s_rel_rmse; break;
    case 29: *num = r->outliers; break;
    case 30: *num = r->compress_s; break;
    case 31: *num = r->skipped ? NAN : (double)r->pareto; break;
    case 32: *str = r->reference; break;
    case 33: *str = r->reason; break;
    default: break;
    }
    (void)buf;
    (void)size;
}

static void write_json(const bench_ctx *cx, FILE *f)
{
    size_t i;
    int c;
    fputs("[\n", f);
    for (i = 0; i < cx->nrows; ++i) {
        const bench_row *r = &cx->rows[i];
        fputs("  {", f);
        for (c = 0; c < BENCH_NCOLS; ++c) {
            double num;
            const char *str;
            char buf[64];
            row_col(r, c, &num, &str, buf, sizeof buf);
            if (c) fputc(',', f);
            json_str(f, bench_cols[c]);
            fputc(':', f);
            if (str) json_str(f, str);
            else if (c == 31) fputs(isfinite(num) ? (num != 0 ? "true" : "false") : "null", f);
            else json_num(f, num);
        }
        fputs(i + 1 < cx->nrows ? "},\n" : "}\n", f);
    }
    fputs("]\n", f);
}

static void write_csv(const bench_ctx *cx, FILE *f)
{
    size_t i;
    int c;
    for (c = 0; c < BENCH_NCOLS; ++c) fprintf(f, "%s%s", c ? "," : "", bench_cols[c]);
    fputc('\n', f);
    for (i = 0; i < cx->nrows; ++i) {
        for (c = 0; c < BENCH_NCOLS; ++c) {
            double num;
            const char *str;
            char buf[64];
            row_col(&cx->rows[i], c, &num, &str, buf, sizeof buf);
            if (c) fputc(',', f);
            if (str) {
                const char *p;
                fputc('"', f);
                for (p = str; *p; ++p) {
                    if (*p == '"') fputc('"', f);
                    fputc(*p, f);
                }
                fputc('"', f);
            } else if (isfinite(num)) {
                fprintf(f, "%.6g", num);
            }
        }
        fputc('\n', f);
    }
}

static const char *bounces_str(uint32_t b, char *buf, size_t size)
{
    if (b == RAD_BOUNCES_INFINITE) sfmt(buf, size, "inf");
    else sfmt(buf, size, "%u", b);
    return buf;
}

static void write_table(const bench_ctx *cx, FILE *f)
{
    size_t i;
    fprintf(f, "%-9s %5s %-12s %-5s %3s %-13s %9s %17s %9s %9s %9s %9s %9s %6s\n", "scene", "n", "backend", "var",
            "k", "setting", "ms", "(min-max)", "MB", "MB_read", "err", "err_k", "err_vs_S", "bound");
    for (i = 0; i < cx->nrows; ++i) {
        const bench_row *r = &cx->rows[i];
        char kb[16], mm[40], bd[16];
        bounces_str(r->bounces, kb, sizeof kb);
        if (r->skipped) {
            fprintf(f, "%-9s %5u %-12s %-5s %3s %-13s SKIPPED: %s\n", r->scene, r->n, r->backend, r->variant ? r->variant : "",
                    kb, r->setting, r->reason);
            continue;
        }
        sfmt(mm, sizeof mm, "(%.3f-%.3f)", r->ms_min, r->ms_max);
        if (isfinite(r->fraction_of_bound)) sfmt(bd, sizeof bd, "%5.0f%%", 100.0 * r->fraction_of_bound);
        else sfmt(bd, sizeof bd, "%6s", "-");
        fprintf(f, "%-9s %5u %-12s %-5s %3s %-13s %9.3f %17s %9.2f %9.2f %9.2e %9.2e %9.2e %s\n", r->scene, r->n,
                r->backend, r->variant, kb, r->setting, r->ms, mm, r->bytes / 1e6, r->bytes_read / 1e6, r->rel_error,
                r->rel_error_same_bounces, r->rel_error_vs_float, bd);
    }
}

/* The row of a (scene, n_target, backend, variant, bounces, setting) or NULL. */
static const bench_row *find_row(const bench_ctx *cx, const char *scene, uint32_t n_target, const char *backend,
                                 const char *variant, uint32_t bounces, const char *setting)
{
    size_t i;
    for (i = 0; i < cx->nrows; ++i) {
        const bench_row *r = &cx->rows[i];
        if (r->skipped || strcmp(r->scene, scene) || r->n_target != n_target || strcmp(r->backend, backend) ||
            !r->variant || strcmp(r->variant, variant) || r->bounces != bounces)
            continue;
        if (setting && strcmp(r->setting, setting)) continue;
        return r;
    }
    return NULL;
}

static double row_ms(const bench_row *r)
{
    return r ? r->ms : NAN;
}

static void fmt_ms(char *buf, size_t size, double ms)
{
    if (!isfinite(ms)) sfmt(buf, size, "-");
    else if (ms < 10) sfmt(buf, size, "%.3f", ms);
    else if (ms < 100) sfmt(buf, size, "%.2f", ms);
    else sfmt(buf, size, "%.1f", ms);
}

/* Least-squares slope of log(y) on log(x): the growth exponent. */
static double growth(const double *x, const double *y, int n)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int i, m = 0;
    for (i = 0; i < n; ++i) {
        if (!(x[i] > 0) || !(y[i] > 0)) continue;
        sx += log(x[i]);
        sy += log(y[i]);
        sxx += log(x[i]) * log(x[i]);
        sxy += log(x[i]) * log(y[i]);
        m++;
    }
    if (m < 2 || sxx * m - sx * sx <= 0) return NAN;
    return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

static void write_markdown(const bench_ctx *cx, FILE *f, const char *cmdline)
{
    const bench_machine *m = &cx->mach;
    const bench_limits *l = &cx->lim;
    uint32_t sizes[BENCH_MAX_CASES];
    int nsz = 0, i, k;
    size_t j;
    const char *cpu = "cpu";
    double busy = m->load_start[0] > 0.5 * m->cores || m->load_end[0] > 0.5 * m->cores;
    /* Cornell sizes present in the rows */
    for (j = 0; j < cx->nrows; ++j) {
        const bench_row *r = &cx->rows[j];
        int seen = 0;
        if (strcmp(r->scene, "cornell") || r->skipped) continue;
        for (i = 0; i < nsz; ++i) seen |= sizes[i] == r->n_target;
        if (!seen && nsz < BENCH_MAX_CASES) sizes[nsz++] = r->n_target;
    }
    fprintf(f, "<!-- generated by: %s -->\n\n", cmdline);
    fprintf(f, "### Machine and limits\n\n");
    fprintf(f, "| | |\n|---|---|\n");
    fprintf(f, "| CPU | %s, %d cores (%s) |\n", m->model, m->cores, m->flags);
    fprintf(f, "| memory | %.1f GiB |\n", m->mem_gib);
    fprintf(f, "| date | %s |\n", m->date);
    fprintf(f, "| load average (1 min) at start / end | %.2f / %.2f%s |\n", m->load_start[0], m->load_end[0],
            busy ? " (**busy**: other jobs shared the cores; ratios within the run are what to read)" : "");
    fprintf(f, "| streaming read, %d threads (%zu MiB) | %.1f GB/s best, %.1f median |\n", cx->threads, l->bw_bytes >> 20,
            l->bw_gbs, l->bw_median_gbs);
    fprintf(f, "| streaming read, 1 thread | %.1f GB/s |\n", l->bw1_gbs);
    fprintf(f, "| FMA peak, %d threads (%s) | %.1f GFLOP/s |\n", cx->threads, l->fma_kind ? l->fma_kind : "", l->fma_gflops);
    fprintf(f, "| float S multiply, cache-resident (n = %u) | %.1f GFLOP/s |\n", l->float_n, l->float_gflops);
    fprintf(f, "| BC1 decode + multiply, cache-resident (best of n = 2048, 4096: n = %u) | %.2f Gtexel/s |\n\n", l->bc1_n, l->bc1_gtexels);

    if (nsz) {
        char b[32];
        fprintf(f, "### Relight time vs n (Fig. 5), Cornell box, CPU backend, ms (median)\n\n");
        fprintf(f, "| n (paper) |");
        for (k = 0; k < cx->o.nbounces; ++k) fprintf(f, " naive k=%u |", cx->o.bounces[k]);
        fprintf(f, " float S | BC1 | BC1 vs float S | BC1 vs naive k=8 |\n|---|");
        for (k = 0; k < cx->o.nbounces + 4; ++k) fprintf(f, "---|");
        fprintf(f, "\n");
        for (i = 0; i < nsz; ++i) {
            const bench_row *fl = find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
            const bench_row *bc = find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
            const bench_row *n8 = find_row(cx, "cornell", sizes[i], cpu, "naive", 8, NULL);
            fprintf(f, "| %u (%u) |", fl ? fl->n : (bc ? bc->n : 0), sizes[i]);
            for (k = 0; k < cx->o.nbounces; ++k) {
                const bench_row *nv = find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[k], NULL);
                fmt_ms(b, sizeof b, row_ms(nv));
                fprintf(f, " %s |", b);
            }
            fmt_ms(b, sizeof b, row_ms(fl));
            fprintf(f, " %s |", b);
            fmt_ms(b, sizeof b, row_ms(bc));
            fprintf(f, " %s |", b);
            fprintf(f, " %.2fx | %.1fx |\n", row_ms(fl) / row_ms(bc), row_ms(n8) / row_ms(bc));
        }
        fprintf(f, "\nFraction of the bound (bound = bytes read / streaming bandwidth for naive and float S; "
                   "texels / cache-resident BC1 rate for BC1):\n\n| n |");
        for (k = 0; k < cx->o.nbounces; ++k) fprintf(f, " naive k=%u |", cx->o.bounces[k]);
        fprintf(f, " float S | BC1 |\n|---|");
        for (k = 0; k < cx->o.nbounces + 2; ++k) fprintf(f, "---|");
        fprintf(f, "\n");
        for (i = 0; i < nsz; ++i) {
            const bench_row *fl = find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
            const bench_row *bc = find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
            fprintf(f, "| %u |", fl ? fl->n : 0);
            for (k = 0; k < cx->o.nbounces; ++k) {
                const bench_row *nv = find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[k], NULL);
                fprintf(f, " %.0f%% |", nv ? 100.0 * nv->fraction_of_bound : NAN);
            }
            fprintf(f, " %.0f%% | %.0f%% |\n", fl ? 100.0 * fl->fraction_of_bound : NAN, bc ? 100.0 * bc->fraction_of_bound : NAN);
        }

        fprintf(f, "\n### Matrix memory vs n (Fig. 6), MB held\n\n");
        fprintf(f, "| n | float F (naive) | float RGB S | BC1 S (blocks + outliers + perm + row scales) | outliers | "
                   "BC1 / F | BC1 / S |\n|---|---|---|---|---|---|---|\n");
        for (i = 0; i < nsz; ++i) {
            const bench_row *nv = find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[0], NULL);
            const bench_row *fl = find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
            const bench_row *bc = find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
            if (!nv || !fl || !bc) continue;
            fprintf(f, "| %u | %.1f | %.1f | %.2f | %.0f | 1/%.1f | 1/%.1f |\n", fl->n, nv->bytes / 1e6, fl->bytes / 1e6,
                    bc->bytes / 1e6, bc->outliers, nv->bytes / bc->bytes, fl->bytes / bc->bytes);
        }

        fprintf(f, "\n### Error vs n: relative RMS of the patch result against the exact infinite-bounce solve\n\n");
        fprintf(f, "| n |");
        for (k = 0; k < cx->o.nbounces; ++k) fprintf(f, " naive k=%u (vs k-bounce exact) |", cx->o.bounces[k]);
        fprintf(f, " float S | BC1 | BC1 vs float S |\n|---|");
        for (k = 0; k < cx->o.nbounces + 3; ++k) fprintf(f, "---|");
        fprintf(f, "\n");
        for (i = 0; i < nsz; ++i) {
            const bench_row *fl = find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
            const bench_row *bc = find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
            fprintf(f, "| %u |", fl ? fl->n : 0);
            for (k = 0; k < cx->o.nbounces; ++k) {
                const bench_row *nv = find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[k], NULL);
                if (nv) fprintf(f, " %.2e (%.1e) |", nv->rel_error, nv->rel_error_same_bounces);
                else fprintf(f, " - |");
            }
            fprintf(f, " %.1e | %.2e | %.2e |\n", fl ? fl->rel_error : NAN, bc ? bc->rel_error : NAN,
                    bc ? bc->rel_error_vs_float : NAN);
        }

        /* targets at the largest size */
        {
            uint32_t big = sizes[nsz - 1];
            const bench_row *fl = find_row(cx, "cornell", big, cpu, "float", RAD_BOUNCES_INFINITE, NULL);
            const bench_row *bc = find_row(cx, "cornell", big, cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
            const bench_row *n8 = find_row(cx, "cornell", big, cpu, "naive", 8, NULL);
            const bench_row *n1 = find_row(cx, "cornell", big, cpu, "naive", cx->o.bounces[0], NULL);
            if (fl && bc && n8 && n1) {
                double s_naive = n8->ms / bc->ms, s_float = fl->ms / bc->ms, mem = bc->bytes / n1->bytes;
                fprintf(f, "\n### Targets (CPU backend, n = %u, ratios within this run)\n\n", bc->n);
                fprintf(f, "| target | measured | met |\n|---|---|---|\n");
                fprintf(f, "| BC1 >= 10x faster than naive k = 8 (aim 20x) | %.1fx (%.2f vs %.2f ms) | %s |\n", s_naive,
                        bc->ms, n8->ms, s_naive >= 10 ? "yes" : "**no**");
                fprintf(f, "| BC1 >= 2x faster than float RGB S | %.2fx (%.2f vs %.2f ms) | %s |\n", s_float, bc->ms,
                        fl->ms, s_float >= 2 ? "yes" : "**no**");
                fprintf(f, "| BC1 memory <= 1/6 of float F (incl. outliers, indices) | 1/%.2f (%.1f vs %.1f MB) | %s |\n",
                        1.0 / mem, bc->bytes / 1e6, n1->bytes / 1e6, mem <= 1.0 / 6.0 ? "yes" : "**no**");
                fprintf(f, "| BC1 relit error vs float S <= 1%% | %.2f%% | %s |\n", 100.0 * bc->rel_error_vs_float,
                        bc->rel_error_vs_float <= 0.01 ? "yes" : "**no**");
                if (isfinite(fl->bound_ms))
                    fprintf(f, "| (reference) BC1 against an ideal float S kernel at the measured bandwidth "
                               "(12 n^2 bytes / %.1f GB/s = %.2f ms) | %.2fx | |\n",
                            cx->lim.bw_gbs, fl->bound_ms, fl->bound_ms / bc->ms);
            }
        }
    }

    /* every setting at the sweep sizes */
    {
        int sw;
        for (sw = 0; sw < cx->o.nsweep; ++sw) {
            uint32_t nt = cx->o.sweep_sizes[sw];
            int any = 0;
            for (j = 0; j < cx->nrows; ++j) {
                const bench_row *r = &cx->rows[j];
                char kb[16], b[32];
                if (r->skipped || strcmp(r->scene, "cornell") || r->n_target != nt || strcmp(r->backend, cpu)) continue;
                if (!any) {
                    fprintf(f, "\n### Every setting, Cornell box n = %u, CPU backend (Pareto front: error vs time)\n\n", r->n);
                    fprintf(f, "| variant | k | setting | shift | outliers | reorder | level | ms | MB | rel error | "
                               "vs float S | log RMSE | compress s | front |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
                    any = 1;
                }
                fmt_ms(b, sizeof b, r->ms);
                fprintf(f, "| %s | %s | %s |", r->variant, bounces_str(r->bounces, kb, sizeof kb), r->setting);
                if (!strcmp(r->variant, "bc1"))
                    fprintf(f, " %g | %s | %s | %d |", r->shift, r->threshold, r->reorder, r->level);
                else
                    fprintf(f, " | | | |");
                fprintf(f, " %s | %.2f | %.2e |", b, r->bytes / 1e6, r->rel_error);
                if (!strcmp(r->variant, "bc1"))
                    fprintf(f, " %.2e | %.2f | %.1f |", r->rel_error_vs_float, r->log_rmse, r->compress_s);
                else
                    fprintf(f, " %.1e | | |", r->rel_error_vs_float);
                fprintf(f, " %s |\n", r->pareto ? "**yes**" : "");
            }
        }
    }

    /* other scenes, other backends, skipped rows */
    {
        int any = 0;
        for (j = 0; j < cx->nrows; ++j) {
            const bench_row *r = &cx->rows[j];
            char kb[16], b[32];
            int other = strcmp(r->scene, "cornell") != 0 || strcmp(r->backend, cpu) != 0;
            if (!other || (r->variant && !strcmp(r->variant, "bc1") && strcmp(r->setting, "default") && !r->skipped)) continue;
            if (!any) {
                fprintf(f, "\n### Other scenes and backends\n\n| scene | n | backend | variant | k | ms | rel error | "
                           "vs float S | note |\n|---|---|---|---|---|---|---|---|---|\n");
                any = 1;
            }
            fmt_ms(b, sizeof b, r->ms);
            if (r->skipped)
                fprintf(f, "| %s | %u | %s | %s | %s | - | - | - | SKIPPED: %s |\n", r->scene, r->n, r->backend,
                        r->variant ? r->variant : "", bounces_str(r->bounces, kb, sizeof kb), r->reason);
            else
                fprintf(f, "| %s | %u | %s | %s | %s | %s | %.2e | %.2e | %s |\n", r->scene, r->n, r->backend, r->variant,
                        bounces_str(r->bounces, kb, sizeof kb), b, r->rel_error, r->rel_error_vs_float, r->device);
        }
    }

    /* bake cost */
    if (cx->ncosts) {
        double xn[BENCH_MAX_CASES], tv[BENCH_MAX_CASES], tf[BENCH_MAX_CASES], ts[BENCH_MAX_CASES], tc[BENCH_MAX_CASES],
            mk[BENCH_MAX_CASES];
        int nc = 0;
        fprintf(f, "\n### Bake cost (child process per bake; peak = getrusage ru_maxrss high-water mark at the end of "
                   "each step)\n\n| scene | n | voxel | voxelize s | form factors s (rays) | S = (I - F rho)^-1 - I s | "
                   "compress (default) s | save s | peak MB after voxelize / F / S | compress peak MB (extra) | timed |\n"
                   "|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (i = 0; i < cx->ncosts; ++i) {
            const bench_cost *c = &cx->costs[i];
            fprintf(f, "| %s | %u | %.4g | %.2f | %.2f (%.3g) | %.2f | %.2f | %.2f | %.0f / %.0f / %.0f | %.0f (%.0f) | %s |\n",
                    c->scene, c->n, c->voxel, c->t_voxelize, c->t_ff, c->rays, c->t_transfer, c->t_compress, c->t_save,
                    c->kb_voxelize / 1024, c->kb_ff / 1024, c->kb_transfer / 1024, c->kb_compress / 1024,
                    c->kb_compress_extra / 1024, c->cached ? "earlier run (cache)" : "this run");
            if (!strcmp(c->scene, "cornell") && nc < BENCH_MAX_CASES) {
                xn[nc] = c->n;
                tv[nc] = c->t_voxelize;
                tf[nc] = c->t_ff;
                ts[nc] = c->t_transfer;
                tc[nc] = c->t_compress;
                mk[nc] = c->kb_transfer;
                nc++;
            }
        }
        if (nc >= 2)
            fprintf(f, "\nGrowth with n (least-squares exponent over the Cornell sizes): voxelize n^%.2f, form factors "
                       "n^%.2f, S n^%.2f, compression n^%.2f, peak memory n^%.2f.\n",
                    growth(xn, tv, nc), growth(xn, tf, nc), growth(xn, ts, nc), growth(xn, tc, nc), growth(xn, mk, nc));
        fprintf(f, "\n\"timed\": bakes made in this run were timed now; the others come from the cache's record of "
                   "the run that made them (the compression times come from the run that compressed them).\n");
    }
}

/* gnuplot data: fig5.dat (time vs n), fig6.dat (MB vs n), pareto-N.dat + front-N.dat, plots.inc. */
static int write_plot_data(const bench_ctx *cx, const char *dir)
{
    char path[BENCH_PATH + 32];
    FILE *f;
    uint32_t sizes[BENCH_MAX_CASES];
    int nsz = 0, i, k, sw;
    size_t j;
    const char *cpu = "cpu";
    for (j = 0; j < cx->nrows; ++j) {
        const bench_row *r = &cx->rows[j];
        int seen = 0;
        if (strcmp(r->scene, "cornell") || r->skipped) continue;
        for (i = 0; i < nsz; ++i) seen |= sizes[i] == r->n_target;
        if (!seen && nsz < BENCH_MAX_CASES) sizes[nsz++] = r->n_target;
    }
    sfmt(path, sizeof path, "%s/fig5.dat", dir);
    if (!(f = fopen(path, "w"))) return -1;
    fprintf(f, "n");
    for (k = 0; k < cx->o.nbounces; ++k) fprintf(f, " \"naive k=%u\"", cx->o.bounces[k]);
    fprintf(f, " \"float RGB S\" \"BC1 S\"\n");
    for (i = 0; i < nsz; ++i) {
        const bench_row *fl = find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
        const bench_row *bc = find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
        fprintf(f, "%u", fl ? fl->n : sizes[i]);
        for (k = 0; k < cx->o.nbounces; ++k) {
            const bench_row *nv = find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[k], NULL);
            fprintf(f, " %.6g", row_ms(nv));
        }
        fprintf(f, " %.6g %.6g\n", row_ms(fl), row_ms(bc));
    }
    fclose(f);
    sfmt(path, sizeof path, "%s/fig6.dat", dir);
    if (!(f = fopen(path, "w"))) return -1;
    fprintf(f, "n \"float F (naive)\" \"float RGB S\" \"BC1 S\"\n");
    for (i = 0; i < nsz; ++i) {
        const bench_row *nv = find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[0], NULL);
        const bench_row *fl = find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
        const bench_row *bc = find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
        fprintf(f, "%u %.6g %.6g %.6g\n", fl ? fl->n : sizes[i], nv ? nv->bytes / 1e6 : NAN, fl ? fl->bytes / 1e6 : NAN,
                bc ? bc->bytes / 1e6 : NAN);
    }
    fclose(f);
    {
        char targets[256] = "", ns[256] = "";
        for (sw = 0; sw < cx->o.nsweep; ++sw) {
            uint32_t nt = cx->o.sweep_sizes[sw];
            FILE *p, *q;
            char p1[BENCH_PATH + 32], p2[BENCH_PATH + 32];
            const char *var[3] = {"naive", "float", "bc1"};
            int v, any = 0;
            uint32_t n = 0;
            for (j = 0; j < cx->nrows; ++j)
                if (!cx->rows[j].skipped && !strcmp(cx->rows[j].scene, "cornell") && cx->rows[j].n_target == nt)
                    any = 1, n = cx->rows[j].n;
            if (!any) continue;
            sfmt(p1, sizeof p1, "%s/pareto-%u.dat", dir, nt);
            sfmt(p2, sizeof p2, "%s/front-%u.dat", dir, nt);
            p = fopen(p1, "w");
            q = fopen(p2, "w");
            if (!p || !q) {
                if (p) fclose(p);
                if (q) fclose(q);
                return -1;
            }
            /* one index block per variant: ms, error, label */
            for (v = 0; v < 3; ++v) {
                fprintf(p, "# %s\n", var[v]);
                for (j = 0; j < cx->nrows; ++j) {
                    const bench_row *r = &cx->rows[j];
                    char kb[16];
                    if (r->skipped || strcmp(r->scene, "cornell") || r->n_target != nt || strcmp(r->backend, cpu) ||
                        strcmp(r->variant, var[v]))
                        continue;
                    if (v == 0) sfmt(kb, sizeof kb, "k=%u", r->bounces);
                    fprintf(p, "%.6g %.6g \"%s\"\n", r->ms, r->rel_error, v == 0 ? kb : (v == 1 ? "float S" : r->setting));
                }
                fprintf(p, "\n\n");
            }
            {
                /* the front, sorted by time */
                const bench_row *front[64];
                int nf = 0, a, b2;
                for (j = 0; j < cx->nrows && nf < 64; ++j) {
                    const bench_row *r = &cx->rows[j];
                    if (!r->skipped && r->pareto && !strcmp(r->scene, "cornell") && r->n_target == nt &&
                        !strcmp(r->backend, cpu))
                        front[nf++] = r;
                }
                for (a = 1; a < nf; ++a)
                    for (b2 = a; b2 > 0 && front[b2]->ms < front[b2 - 1]->ms; --b2) {
                        const bench_row *t = front[b2];
                        front[b2] = front[b2 - 1];
                        front[b2 - 1] = t;
                    }
                for (a = 0; a < nf; ++a) fprintf(q, "%.6g %.6g\n", front[a]->ms, front[a]->rel_error);
            }
            fclose(p);
            fclose(q);
            sfmt(targets + strlen(targets), sizeof targets - strlen(targets), "%s%u", targets[0] ? " " : "", nt);
            sfmt(ns + strlen(ns), sizeof ns - strlen(ns), "%s%u", ns[0] ? " " : "", n);
        }
        sfmt(path, sizeof path, "%s/plots.inc", dir);
        if (!(f = fopen(path, "w"))) return -1;
        fprintf(f, "pareto_targets = \"%s\"\npareto_ns = \"%s\"\n", targets, ns);
        fclose(f);
    }
    return 0;
}

/* ------------------------------------------------------------ summary and checks */
static const bench_row *largest_default(const bench_ctx *cx, const char *variant, uint32_t bounces, const char **scene_out)
{
    const char *scenes[2] = {"cornell", "synthetic"};
    int s;
    for (s = 0; s < 2; ++s) {
        const bench_row *best = NULL;
        size_t j;
        for (j = 0; j < cx->nrows; ++j) {
            const bench_row *r = &cx->rows[j];
            if (r->skipped || strcmp(r->scene, scenes[s]) || strcmp(r->backend, "cpu") || strcmp(r->variant, "bc1") ||
                strcmp(r->setting, "default"))
                continue;
            if (!best || r->n > best->n) best = r;
        }
        if (best) {
            *scene_out = scenes[s];
            return find_row(cx, scenes[s], best->n_target, "cpu", variant, bounces, strcmp(variant, "bc1") ? NULL : "default");
        }
    }
    return NULL;
}

static void print_summary(const bench_ctx *cx, int failures, double secs)
{
    const char *scene = "";
    const bench_row *bc = largest_default(cx, "bc1", RAD_BOUNCES_INFINITE, &scene);
    const bench_row *fl = largest_default(cx, "float", RAD_BOUNCES_INFINITE, &scene);
    const bench_row *n8 = largest_default(cx, "naive", 8, &scene);
    size_t j, skipped = 0;
    for (j = 0; j < cx->nrows; ++j) skipped += cx->rows[j].skipped != 0;
    fprintf(stderr, "rad bench: %s, %lu rows (%lu skipped) in %.0f s", failures ? "FAILED" : "OK", (unsigned long)cx->nrows,
            (unsigned long)skipped, secs);
    if (bc && fl) {
        fprintf(stderr, "; %s n=%u cpu: BC1 %.3f ms = %.2fx float S (%.3f ms)", scene, bc->n, bc->ms, fl->ms / bc->ms, fl->ms);
        if (n8) fprintf(stderr, ", %.1fx naive k=8 (%.2f ms)", n8->ms / bc->ms, n8->ms);
        fprintf(stderr, "; BC1 error %.2f%% vs float S, memory %.3f B/element", 100.0 * bc->rel_error_vs_float,
                bc->bytes / ((double)bc->n * bc->n));
    }
    fprintf(stderr, "\n");
}

/* Sanity of every row (for --check / make bench-quick). Returns the number of failures. */
static int check_rows(const bench_ctx *cx)
{
    int fails = 0, seen[3] = {0, 0, 0};
    size_t j;
    for (j = 0; j < cx->nrows; ++j) {
        const bench_row *r = &cx->rows[j];
        const char *why = NULL;
        int v = !r->variant ? -1 : !strcmp(r->variant, "naive") ? 0 : !strcmp(r->variant, "float") ? 1 : 2;
        if (r->skipped) {
            /* the CPU backend always starts: its rows may only be skipped for a missing scene or the budget */
            if (!strcmp(r->backend, "cpu") && !strstr(r->reason, "budget")) why = "CPU row skipped";
            if (why) {
                fprintf(stderr, "rad bench: CHECK FAILED: %s n=%u %s %s %s: %s (%s)\n", r->scene, r->n, r->backend,
                        r->variant ? r->variant : "", r->setting, why, r->reason);
                fails++;
            }
            continue;
        }
        if (v >= 0 && !strncmp(r->backend, "cpu", 3)) seen[v] = 1;
        if (!(r->ms > 0) || !(r->ms_min > 0) || !(r->ms_max >= r->ms_min)) why = "time not positive";
        else if (!(r->bytes > 0) || !(r->bytes_read > 0)) why = "bytes not positive";
        else if (!isfinite(r->rel_error) || !isfinite(r->rel_error_same_bounces)) why = "error not finite";
        else if (v == 1 && !(r->rel_error_vs_float < 1e-4)) why = "float S result differs from float S in double";
        else if (v == 2 && !(r->rel_error_vs_float < 0.05)) why = "BC1 result more than 5% from float S";
        else if (v == 0 && !(r->rel_error_same_bounces < 1e-4)) why = "naive result differs from the k-bounce reference";
        else if (v != 0 && !(r->rel_error < 0.05)) why = "error against the exact solution above 5%";
        if (why) {
            fprintf(stderr, "rad bench: CHECK FAILED: %s n=%u %s %s %s: %s\n", r->scene, r->n, r->backend, r->variant,
                    r->setting, why);
            fails++;
        }
    }
    for (j = 0; j < 3; ++j)
        if (!seen[j]) {
            fprintf(stderr, "rad bench: CHECK FAILED: no timed CPU %s row\n", j == 0 ? "naive" : j == 1 ? "float" : "bc1");
            fails++;
        }
    return fails;
}

static FILE *open_out(const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f) bench_fail("%s: cannot write: %s", path, strerror(errno));
    return f;
}

/* ------------------------------------------------------------ rad bench */
int rad_cli_bench(int argc, char **argv)
{
    bench_ctx *cx;
    bench_case *cases;
    int ncases = 0, backends[8], nbk = 0, i, rc = 0, fails = 0;
    char cmdline[1024];
    const char *env;
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(bench_help, stdout);
            return 0;
        }
    cx = (bench_ctx *)calloc(1, sizeof *cx);
    cases = (bench_case *)calloc(BENCH_MAX_CASES, sizeof *cases);
    if (!cx || !cases) {
        free(cx);
        free(cases);
        return bench_fail("out of memory");
    }
    if ((rc = parse_opts(argc, argv, &cx->o)) != 0) goto out;
    cx->t_start = now_s();
    sfmt(cmdline, sizeof cmdline, "rad bench");
    for (i = 0; i < argc; ++i)
        sfmt(cmdline + strlen(cmdline), sizeof cmdline - strlen(cmdline), " %s", argv[i]);
    cx->threads = cx->o.threads ? cx->o.threads : rad_threads_count();
    rad_threads_hooks(&cx->hooks, &cx->threads);
    cx->hooks.log = bench_log_fn;
    cx->hooks.log_user = &cx->log;
    sfmt(cx->cache, sizeof cx->cache, "%s", cx->o.cache_dir ? cx->o.cache_dir : "build/bench/cache");
    env = getenv("RAD_SCENES");
    sfmt(cx->scenes_dir, sizeof cx->scenes_dir, "%s", env && *env ? env : "../shared/scenes");
#ifdef RAD_HAVE_EMBREE
    strcpy(cx->visibility, "embree");
#else
    strcpy(cx->visibility, "bvh");
#endif
    if (rad_cli_mkdir_p(cx->cache) != 0) {
        rc = bench_fail("%s: cannot create: %s", cx->cache, strerror(errno));
        goto out;
    }
    if (cx->o.out_dir && rad_cli_mkdir_p(cx->o.out_dir) != 0) {
        rc = bench_fail("%s: cannot create: %s", cx->o.out_dir, strerror(errno));
        goto out;
    }
    machine_info(&cx->mach);
    if (cx->o.nbackends < 0) {
        int b;
        for (b = RAD_BACKEND_CPU; b <= RAD_BACKEND_CL; ++b)
            if (rad_backend_compiled(b)) backends[nbk++] = b;
    } else {
        for (i = 0; i < cx->o.nbackends; ++i) backends[nbk++] = cx->o.backends[i];
    }
    note(cx->o.quiet, "%s, %d cores, %.1f GiB, load %.2f; backends:%s%s%s%s", cx->mach.model, cx->mach.cores,
         cx->mach.mem_gib, cx->mach.load_start[0], rad_backend_compiled(RAD_BACKEND_CPU) ? " cpu" : "",
         rad_backend_compiled(RAD_BACKEND_GL) ? " gl" : "", rad_backend_compiled(RAD_BACKEND_VK) ? " vk" : "",
         rad_backend_compiled(RAD_BACKEND_CL) ? " cl" : "");

    /* the cases */
    for (i = 0; i < cx->o.nsizes && ncases < BENCH_MAX_CASES; ++i) {
        bench_case *bc = &cases[ncases++];
        int s;
        strcpy(bc->scene, "cornell");
        strcpy(bc->arg, "cornell");
        bc->n_target = cx->o.sizes[i];
        for (s = 0; s < cx->o.nsweep; ++s) bc->sweep |= cx->o.sweep_sizes[s] == bc->n_target;
    }
    if (strcmp(cx->o.scene, "none") != 0 && ncases < BENCH_MAX_CASES) {
        bench_case *bc = &cases[ncases++];
        sfmt(bc->scene, sizeof bc->scene, "%s", cx->o.scene);
        sfmt(bc->arg, sizeof bc->arg, "%s/%s/%s.obj", cx->scenes_dir, cx->o.scene, cx->o.scene);
        bc->n_target = cx->o.scene_patches;
        if (!dir_exists(cx->scenes_dir) || !file_exists(bc->arg)) {
            bc->skip = 1;
            sfmt(bc->reason, sizeof bc->reason, "scene not found: %s (set RAD_SCENES to the scenes folder)", bc->arg);
        }
    }
    for (i = 0; i < cx->o.nsynthetic && ncases < BENCH_MAX_CASES; ++i) {
        bench_case *bc = &cases[ncases++];
        strcpy(bc->scene, "synthetic");
        bc->synthetic = 1;
        bc->n = bc->n_target = cx->o.synthetic[i];
        bc->sweep = cx->o.quick || i == 0;
        sfmt(bc->key, sizeof bc->key, "synthetic-%u", bc->n);
    }

    /* 1. bakes first, in child processes, before this process starts any BLAS threads */
    for (i = 0; i < ncases; ++i)
        if (!cases[i].synthetic && !cases[i].skip && prepare_case(cx, &cases[i]) != 0) {
            rc = 1;
            goto out;
        }
    /* 2. the machine's limits */
    note(cx->o.quiet, "measuring the machine: bandwidth, FMA, cache-resident multiply rates");
    measure_limits(cx);
    note(cx->o.quiet, "bandwidth %.1f GB/s (%d threads), %.1f GB/s (1 thread); FMA %.0f GFLOP/s; float S %.1f GFLOP/s, "
                      "BC1 %.2f Gtexel/s in cache",
         cx->lim.bw_gbs, cx->threads, cx->lim.bw1_gbs, cx->lim.fma_gflops, cx->lim.float_gflops, cx->lim.bc1_gtexels);
    /* 3. the cases */
    for (i = 0; i < ncases; ++i)
        if (run_case(cx, &cases[i], backends, nbk) != 0) {
            rc = 1;
            goto out;
        }
    read_loadavg(cx->mach.load_end);
    mark_pareto(cx);

    /* outputs */
    if (cx->o.json_stdout) write_json(cx, stdout);
    else if (cx->o.csv_stdout) write_csv(cx, stdout);
    else write_table(cx, stdout);
    fflush(stdout);
    {
        const char *paths[3] = {cx->o.json_path, cx->o.csv_path, cx->o.md_path};
        char extra[3][BENCH_PATH + 32];
        int k;
        for (k = 0; k < 3; ++k) {
            FILE *f;
            const char *p = paths[k];
            if (!p && cx->o.out_dir) {
                sfmt(extra[k], sizeof extra[k], "%s/%s", cx->o.out_dir, k == 0 ? "bench.json" : k == 1 ? "bench.csv" : "results.md");
                p = extra[k];
            }
            if (!p) continue;
            if (!(f = open_out(p))) {
                rc = 1;
                continue;
            }
            if (k == 0) write_json(cx, f);
            else if (k == 1) write_csv(cx, f);
            else write_markdown(cx, f, cmdline);
            if (fclose(f) != 0) rc = bench_fail("%s: write failed", p);
        }
        if (cx->o.out_dir && write_plot_data(cx, cx->o.out_dir) != 0) rc = bench_fail("%s: cannot write plot data", cx->o.out_dir);
    }
    if (cx->o.check) fails = check_rows(cx);
    print_summary(cx, fails || rc, now_s() - cx->t_start);
    if (fails) rc = 1;
out:
    free(cx->rows);
    free(cx);
    free(cases);
    return rc;
}
