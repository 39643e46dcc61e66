/* frame_report.c - the frame rows written out (their own JSON and CSV, so the relight rows'
 * columns stay as external tools read them), the text table, and the Markdown section: stage
 * times, the dominant stage, the comparison with the OpenBLAS float S frame, and a GPU
 * estimate derived from bytes and assumed bandwidths (no GPU is measured here). */
#include "bench_int.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The GPU estimate's assumptions (stated with the table): achieved streaming read of two
 * cards, the host link, and a fixed cost per transfer and per kernel launch. */
static const struct {
    const char *name;
    double gbs;
} frame_gpus[2] = {{"360 GB/s (a 448 GB/s desktop card at 80 %)", 360.0}, {"1600 GB/s (a 2 TB/s H100 PCIe at 80 %)", 1600.0}};
#define FRAME_LINK_GBS 12.0  /* PCIe 3.0/4.0 x16, small pinned transfers */
#define FRAME_CALL_US 10.0   /* per transfer and per launch */

static void fr_json_str(FILE *f, const char *s)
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

/* Columns: fixed ones, then three per stage. Value of column c: *num (NAN = null) or *str. */
static const char *const fr_cols[] = {"status", "scene", "n", "n_target", "backend", "device", "matrix", "lights",
                                      "visibility", "vertices", "lightmap_points", "repeat", "matrix_bytes", "bytes_read",
                                      "rel_error_output", "rel_error_lightmap", "rel_error_vs_float", "out_mean", "bake_s",
                                      "bake_cached", "reason", "transfer_receivers", "transfer_rays",
                                      "transfer_nonzeros", "transfer_bytes", "transfer_create_s", "rel_error_direct_map"};
#define FR_NFIXED ((int)(sizeof fr_cols / sizeof fr_cols[0]))
#define FR_NCOLS (FR_NFIXED + 3 * FRAME_STAGES)

static void fr_col_name(int c, char *buf, size_t size)
{
    static const char *const suffix[3] = {"_ms", "_ms_min", "_ms_max"};
    if (c < FR_NFIXED) bench_sfmt(buf, size, "%s", fr_cols[c]);
    else bench_sfmt(buf, size, "%s%s", bench_frame_stage_names[(c - FR_NFIXED) / 3], suffix[(c - FR_NFIXED) % 3]);
}

static void fr_col(const bench_frame_row *r, int c, double *num, const char **str, int *boolean)
{
    *str = NULL;
    *num = NAN;
    *boolean = 0;
    if (c >= FR_NFIXED) {
        int s = (c - FR_NFIXED) / 3, k = (c - FR_NFIXED) % 3;
        *num = k == 0 ? r->ms[s] : k == 1 ? r->ms_min[s] : r->ms_max[s];
        return;
    }
    switch (c) {
    case 0: *str = r->skipped ? "skipped" : "ok"; break;
    case 1: *str = r->scene; break;
    case 2: *num = r->n; break;
    case 3: *num = r->n_target; break;
    case 4: *str = r->backend; break;
    case 5: *str = r->device; break;
    case 6: *str = r->matrix ? r->matrix : ""; break;
    case 7: *str = r->lights; break;
    case 8: *str = r->visibility; break;
    case 9: *num = r->skipped ? NAN : (double)r->vertices; break;
    case 10: *num = r->skipped ? NAN : (double)r->lightmap_points; break;
    case 11: *num = r->skipped ? NAN : (double)r->repeat; break;
    case 12: *num = r->matrix_bytes; break;
    case 13: *num = r->bytes_read; break;
    case 14: *num = r->rel_error_output; break;
    case 15: *num = r->rel_error_lightmap; break;
    case 16: *num = r->rel_error_vs_float; break;
    case 17: *num = r->out_mean; break;
    case 18: *num = r->bake_s; break;
    case 19:
        *boolean = 1;
        *num = r->skipped ? NAN : (double)r->bake_cached;
        break;
    case 20: *str = r->reason; break;
    case 21: *num = r->transfer_receivers ? (double)r->transfer_receivers : NAN; break;
    case 22: *num = r->transfer_receivers ? (double)r->transfer_rays : NAN; break;
    case 23: *num = r->transfer_receivers ? r->transfer_nonzeros : NAN; break;
    case 24: *num = r->transfer_receivers ? r->transfer_bytes : NAN; break;
    case 25: *num = r->transfer_receivers ? r->transfer_create_s : NAN; break;
    case 26: *num = r->rel_error_direct_map; break;
    default: break;
    }
}

void bench_frame_write_json(const bench_ctx *cx, FILE *f)
{
    size_t i, nr = bench_frame_count(cx);
    int c;
    fputs("[\n", f);
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        fputs("  {", f);
        for (c = 0; c < FR_NCOLS; ++c) {
            char name[48];
            double num;
            const char *str;
            int boolean;
            fr_col_name(c, name, sizeof name);
            fr_col(r, c, &num, &str, &boolean);
            if (c) fputc(',', f);
            fr_json_str(f, name);
            fputc(':', f);
            if (str) fr_json_str(f, str);
            else if (!isfinite(num)) fputs("null", f);
            else if (boolean) fputs(num != 0 ? "true" : "false", f);
            else fprintf(f, "%.6g", num);
        }
        fputs(i + 1 < nr ? "},\n" : "}\n", f);
    }
    fputs("]\n", f);
}

void bench_frame_write_csv(const bench_ctx *cx, FILE *f)
{
    size_t i, nr = bench_frame_count(cx);
    int c;
    for (c = 0; c < FR_NCOLS; ++c) {
        char name[48];
        fr_col_name(c, name, sizeof name);
        fprintf(f, "%s%s", c ? "," : "", name);
    }
    fputc('\n', f);
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        for (c = 0; c < FR_NCOLS; ++c) {
            double num;
            const char *str;
            int boolean;
            fr_col(r, c, &num, &str, &boolean);
            if (c) fputc(',', f);
            bench_csv_field(f, str, num);
        }
        fputc('\n', f);
    }
}

/* The largest stage of the frame's total (direct .. output). */
static int fr_dominant(const bench_frame_row *r)
{
    int k, best = FRAME_DIRECT;
    for (k = FRAME_DIRECT; k <= FRAME_OUTPUT; ++k)
        if (isfinite(r->ms[k]) && r->ms[k] > r->ms[best]) best = k;
    return best;
}

static const bench_frame_row *fr_find(const bench_ctx *cx, const char *scene, uint32_t n_target, const char *backend,
                                      const char *matrix)
{
    size_t i, nr = bench_frame_count(cx);
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        if (!r->skipped && !strcmp(r->scene, scene) && r->n_target == n_target && !strcmp(r->backend, backend) &&
            r->matrix && !strcmp(r->matrix, matrix))
            return r;
    }
    return NULL;
}

void bench_frame_write_table(const bench_ctx *cx, FILE *f)
{
    size_t i, nr = bench_frame_count(cx);
    if (!nr) return;
    fprintf(f, "\nframe: %-9s %5s %-6s %-10s %8s %8s %8s %8s %8s %9s %-9s %9s %9s %9s %9s\n", "scene", "n", "backend", "matrix",
            "direct", "upload", "multiply", "readback", "output", "total", "dominant", "lightmap", "err_out", "dir_map",
            "err_map");
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        if (r->skipped) {
            fprintf(f, "frame: %-9s %5u %-6s %-10s SKIPPED: %s\n", r->scene, r->n, r->backend, r->matrix ? r->matrix : "",
                    r->reason);
            continue;
        }
        fprintf(f, "frame: %-9s %5u %-6s %-10s %8.3f %8.3f %8.3f %8.3f %8.3f %9.3f %-9s %9.3f %9.2e %9.3f %9.2e\n", r->scene,
                r->n, r->backend, r->matrix, r->ms[FRAME_DIRECT], r->ms[FRAME_UPLOAD], r->ms[FRAME_MULTIPLY],
                r->ms[FRAME_READ_BACK], r->ms[FRAME_OUTPUT], r->ms[FRAME_TOTAL], bench_frame_stage_names[fr_dominant(r)],
                r->ms[FRAME_LIGHTMAP], r->rel_error_output, r->ms[FRAME_DIRECT_MAP], r->rel_error_direct_map);
    }
}

static void fr_ms(char *buf, size_t size, double ms)
{
    if (!isfinite(ms)) bench_sfmt(buf, size, "-");
    else if (ms < 1) bench_sfmt(buf, size, "%.3f", ms);
    else if (ms < 100) bench_sfmt(buf, size, "%.2f", ms);
    else bench_sfmt(buf, size, "%.1f", ms);
}

/* The multiply and the transfers of a row on an assumed GPU, ms. */
static double fr_gpu_matrix_ms(const bench_frame_row *r, double gbs)
{
    double link = 2.0 * (FRAME_CALL_US * 1e-3 + 12.0 * r->n / (FRAME_LINK_GBS * 1e9) * 1e3);
    return link + FRAME_CALL_US * 1e-3 + r->bytes_read / (gbs * 1e9) * 1e3;
}

void bench_frame_write_markdown(const bench_ctx *cx, FILE *f)
{
    size_t i, nr = bench_frame_count(cx);
    int any = 0;
    if (!nr) return;
    fprintf(f, "\n### The whole frame: direct light + upload + multiply + read back + output, ms\n\n");
    fprintf(f, "Each stage is the median over the frames (min-max in the JSON/CSV, `frame.json`, `frame.csv`); "
               "total = the median of the per-frame sums; output = `rad_bake_gather` of direct + indirect at the mesh's "
               "vertices; lightmap = the same gather at the %u points of one 256 x 256 lightmap, timed in the same frame but "
               "not in the total; direct, shadows kept = the same direct light by `rad_bake_direct_cached` (the lights did "
               "not move since the previous frame: no rays), also timed in the frame and not in the total. CPU frames of one "
               "case ran round-robin.\n\n",
               (unsigned)(256 * 256));
    fprintf(f, "| scene | n | backend | S | direct | direct, shadows kept | direct, shadow maps (error) | upload | multiply | read back | output (vertices) | total | dominant | "
               "lightmap | float-blas frame / this frame: total, S part | output error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i), *fb;
        char b[FRAME_STAGES][32], ratio[32];
        int k;
        if (r->skipped) {
            fprintf(f, "| %s | %u | %s | %s | SKIPPED: %s | | | | | | | | | | | |\n", r->scene, r->n, r->backend,
                    r->matrix ? r->matrix : "", r->reason);
            continue;
        }
        for (k = 0; k < FRAME_STAGES; ++k) fr_ms(b[k], sizeof b[k], r->ms[k]);
        fb = fr_find(cx, r->scene, r->n_target, "cpu", "float-blas");
        if (fb && fb != r) {
            double part = r->ms[FRAME_MULTIPLY] + (isfinite(r->ms[FRAME_UPLOAD]) ? r->ms[FRAME_UPLOAD] + r->ms[FRAME_READ_BACK] : 0.0);
            bench_sfmt(ratio, sizeof ratio, "%.2f, %.2f", fb->ms[FRAME_TOTAL] / r->ms[FRAME_TOTAL], fb->ms[FRAME_MULTIPLY] / part);
        }
        else bench_sfmt(ratio, sizeof ratio, "-");
        {
            char mp[64];
            if (isfinite(r->ms[FRAME_DIRECT_MAP])) bench_sfmt(mp, sizeof mp, "%s (%.1e)", b[FRAME_DIRECT_MAP], r->rel_error_direct_map);
            else bench_sfmt(mp, sizeof mp, "-");
        fprintf(f, "| %s | %u | %s | %s | %s | %s | %s | %s | %s | %s | %s (%u) | **%s** | %s | %s | %s | %.1e |\n", r->scene, r->n,
                r->backend, r->matrix, b[FRAME_DIRECT], b[FRAME_DIRECT_CACHED], mp, b[FRAME_UPLOAD], b[FRAME_MULTIPLY], b[FRAME_READ_BACK],
                b[FRAME_OUTPUT], r->vertices, b[FRAME_TOTAL], bench_frame_stage_names[fr_dominant(r)], b[FRAME_LIGHTMAP],
                ratio, r->rel_error_output);
        }
    }
    fprintf(f, "\n\"float-blas frame / this frame\": the OpenBLAS float S frame's total over this row's, and its multiply "
               "over this row's upload + multiply + read back (> 1: this row is faster; the CPU float-blas frame is the "
               "baseline of every backend's rows). Output error: relative RMS against gather(direct + S direct) with S "
               "direct computed in double from the same matrix. Backends that queue their work (Vulkan, OpenCL) return from "
               "the multiply once it is submitted and wait for it in the read back: read their upload + multiply + read back "
               "as one figure.\n");
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        if (!r->skipped && r->lights[0] && (i == 0 || strcmp(r->scene, bench_frame_get(cx, i - 1)->scene))) {
            if (!any) fprintf(f, "\nLights:\n\n");
            fprintf(f, "- %s: direct light from %s, %s shadow rays.\n", r->scene, r->lights, r->visibility);
            any = 1;
        }
    }
    any = 0;

    /* the GPU estimate, from the CPU rows */
    for (i = 0; i < nr; ++i) {
        const bench_frame_row *r = bench_frame_get(cx, i);
        int g;
        double host;
        if (r->skipped || strcmp(r->backend, "cpu") || strcmp(r->matrix, "float-blas") == 0) continue;
        if (!any) {
            fprintf(f, "\n**GPU estimate (not measured: this machine has no GPU).** Direct light and output stay on the "
                       "CPU at the times measured above; the multiply reads the matrix once at an assumed achieved "
                       "bandwidth (BC1: its blocks + outliers + indices, float S: 12 n^2 bytes), and the vector goes up "
                       "and comes back over a %.0f GB/s link, with %.0f us per transfer and per launch. Assumed cards: "
                       "A = %s, B = %s.\n\n",
                       FRAME_LINK_GBS, FRAME_CALL_US, frame_gpus[0].name, frame_gpus[1].name);
            fprintf(f, "| scene | n | S | direct + output (CPU, measured) | GPU upload + multiply + read back, A / B | "
                       "frame on A / B | the multiply's share on A / B |\n|---|---|---|---|---|---|---|\n");
            any = 1;
        }
        host = r->ms[FRAME_DIRECT] + r->ms[FRAME_OUTPUT];
        fprintf(f, "| %s | %u | %s | %.2f |", r->scene, r->n, r->matrix, host);
        for (g = 0; g < 2; ++g) fprintf(f, "%s%.3f", g ? " / " : " ", fr_gpu_matrix_ms(r, frame_gpus[g].gbs));
        fprintf(f, " |");
        for (g = 0; g < 2; ++g) fprintf(f, "%s%.2f", g ? " / " : " ", host + fr_gpu_matrix_ms(r, frame_gpus[g].gbs));
        fprintf(f, " |");
        for (g = 0; g < 2; ++g)
            fprintf(f, "%s%.0f %%", g ? " / " : " ", 100.0 * fr_gpu_matrix_ms(r, frame_gpus[g].gbs) / (host + fr_gpu_matrix_ms(r, frame_gpus[g].gbs)));
        fprintf(f, " |\n");
    }
}
