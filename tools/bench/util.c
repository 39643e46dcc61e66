/* util.c - small helpers of the bench: clock, messages, files, memory use, sorting. */
#include "bench_int.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

double bench_now_s(void)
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
void bench_sfmt(char *buf, size_t size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, size, fmt, ap);
    va_end(ap);
}

int bench_fail(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad bench: error: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    return 1;
}

int bench_usage(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad bench: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (see 'rad bench --help')\n");
    return 2;
}

void bench_note(int quiet, const char *fmt, ...)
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

int bench_file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

int bench_dir_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* Peak resident set of this process so far, KiB (Linux reports ru_maxrss in KiB). */
double bench_peak_rss_kb(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0) return 0.0;
    return (double)ru.ru_maxrss;
}

/* Current resident set, KiB (Linux /proc; 0 elsewhere). */
double bench_current_rss_kb(void)
{
    FILE *f = fopen("/proc/self/statm", "r");
    unsigned long size = 0, res = 0;
    long page = sysconf(_SC_PAGESIZE);
    if (!f) return 0.0;
    if (fscanf(f, "%lu %lu", &size, &res) != 2) res = 0;
    fclose(f);
    return (double)res * (double)(page > 0 ? page : 4096) / 1024.0;
}

int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Writes a whole file through a temporary name (no partial files in the cache). */
int bench_write_file_atomic(const char *path, const void *const *parts, const size_t *sizes, int count)
{
    char tmp[BENCH_PATH + 16];
    FILE *f;
    int i, bad = 0;
    bench_sfmt(tmp, sizeof tmp, "%s.tmp%ld", path, (long)getpid());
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

int bench_read_exact(FILE *f, void *dst, size_t size)
{
    return size == 0 || fread(dst, 1, size, f) == size;
}

/* Deterministic pseudo-random numbers for synthetic data (no global state). */
uint32_t bench_lcg_next(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

bench_row *bench_new_row(bench_ctx *cx)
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

int bench_over_budget(const bench_ctx *cx)
{
    return cx->o.budget_s > 0 && bench_now_s() - cx->t_start > cx->o.budget_s;
}

int bench_rounds(const bench_ctx *cx, int rounds, double round_s)
{
    if (round_s > 0) {
        int fit = (int)(0.5 * cx->o.group_s / round_s);
        if (fit > rounds) rounds = fit;
        if (rounds > BENCH_MAX_REPEAT) rounds = BENCH_MAX_REPEAT;
        if (rounds * round_s > cx->o.group_s) rounds = (int)(cx->o.group_s / round_s);
        if (rounds < 3) rounds = 3;
    }
    return rounds;
}

void bench_csv_field(FILE *f, const char *str, double num)
{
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
