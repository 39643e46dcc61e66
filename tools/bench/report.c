/* report.c - the rows written out: one JSON array, CSV with the same columns, and the text
 * table; the row lookups the other reports share. */
#include "bench_int.h"
#include "blas.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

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

void bench_write_json(const bench_ctx *cx, FILE *f)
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

void bench_write_csv(const bench_ctx *cx, FILE *f)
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
            bench_csv_field(f, str, num);
        }
        fputc('\n', f);
    }
}

const char *bench_bounces_str(uint32_t b, char *buf, size_t size)
{
    if (b == RAD_BOUNCES_INFINITE) bench_sfmt(buf, size, "inf");
    else bench_sfmt(buf, size, "%u", b);
    return buf;
}

void bench_write_table(const bench_ctx *cx, FILE *f)
{
    size_t i;
    fprintf(f, "%-9s %5s %-12s %-10s %3s %-13s %9s %17s %9s %9s %9s %9s %9s %6s\n", "scene", "n", "backend", "var",
            "k", "setting", "ms", "(min-max)", "MB", "MB_read", "err", "err_k", "err_vs_S", "bound");
    for (i = 0; i < cx->nrows; ++i) {
        const bench_row *r = &cx->rows[i];
        char kb[16], mm[40], bd[16];
        bench_bounces_str(r->bounces, kb, sizeof kb);
        if (r->skipped) {
            fprintf(f, "%-9s %5u %-12s %-10s %3s %-13s SKIPPED: %s\n", r->scene, r->n, r->backend, r->variant ? r->variant : "",
                    kb, r->setting, r->reason);
            continue;
        }
        bench_sfmt(mm, sizeof mm, "(%.3f-%.3f)", r->ms_min, r->ms_max);
        if (isfinite(r->fraction_of_bound)) bench_sfmt(bd, sizeof bd, "%5.0f%%", 100.0 * r->fraction_of_bound);
        else bench_sfmt(bd, sizeof bd, "%6s", "-");
        fprintf(f, "%-9s %5u %-12s %-10s %3s %-13s %9.3f %17s %9.2f %9.2f %9.2e %9.2e %9.2e %s\n", r->scene, r->n,
                r->backend, r->variant, kb, r->setting, r->ms, mm, r->bytes / 1e6, r->bytes_read / 1e6, r->rel_error,
                r->rel_error_same_bounces, r->rel_error_vs_float, bd);
    }
}

/* The row of a (scene, n_target, backend, variant, bounces, setting) or NULL. */
const bench_row *bench_find_row(const bench_ctx *cx, const char *scene, uint32_t n_target, const char *backend,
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

int bench_variant_kind(const char *variant)
{
    if (!variant) return 0;
    if (!strcmp(variant, "naive") || !strcmp(variant, "naive-blas")) return 1;
    if (!strcmp(variant, "float") || !strcmp(variant, "float-blas")) return 2;
    return !strcmp(variant, "bc1") ? 3 : 0;
}

int bench_variant_is_blas(const char *variant)
{
    return variant && (!strcmp(variant, "naive-blas") || !strcmp(variant, "float-blas"));
}

int bench_blas_wanted(const bench_ctx *cx, char *why, size_t size)
{
    if (!bench_blas_built(why, size)) return 0;
    if (cx->o.no_blas) {
        bench_sfmt(why, size, "left out (--no-blas)");
        return 0;
    }
    return 1;
}

double bench_row_ms(const bench_row *r)
{
    return r ? r->ms : NAN;
}
