/* options.c - `rad bench` options: --help text, parsing and the defaults of full and --quick runs. */
#include "bench_int.h"
#include "cliargs.h"

#include <stdio.h>
#include <string.h>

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

const char *const bench_help =
    "usage: rad bench [options]\n"
    "  The paper's Fig. 5 and 6 on this machine: for the Cornell box baked at the paper's\n"
    "  patch counts (and one scene of RAD_SCENES), on every compiled backend, times naive\n"
    "  radiosity (k bounces with float F), the float RGB S and the compressed BC1 S (several\n"
    "  quality settings), with bytes held/read, errors against the exact double solve, the\n"
    "  machine's measured limits, bake costs and Pareto data. Bakes are cached.\n"
    "  --quick            CI smoke test (< 2 min): a small Cornell bake + synthetic S\n"
    "  --sizes LIST       Cornell patch counts (default 2048,3840,4864,5888,6656)\n"
    "  --sweep LIST|none  of those, the counts that get every BC1 setting (default 2048,6656;\n"
    "                     synthetic: the first size, or those of LIST)\n"
    "  --bounces LIST     naive bounces (default 2,4,8,16)\n"
    "  --scene NAME|none  scene folder under $RAD_SCENES (default ../shared/scenes), default sibenik\n"
    "  --scene-patches N  its patch count (default 2048)\n"
    "  --synthetic LIST   synthetic S of N patches instead of bakes (add --sizes to bake too)\n"
    "  --backends LIST    comma-separated: " RAD_BACKEND_NAMES " except auto (default: every compiled backend)\n"
    "  --portable         also time the CPU's portable BC1 loop (RAD_DEVICE_PORTABLE)\n"
    "  --no-blas          no OpenBLAS peer rows (naive-blas, float-blas; built with BLAS they\n"
    "                     are timed on the CPU beside the project's rows)\n"
    "  --repeat N         timed relights per row after warm-up (default 11; quick 5)\n"
    "  --budget S         wall-clock budget: rows of the non-CPU backends not started by then\n"
    "                     are reported skipped (CPU rows, which carry the targets, always run)\n"
    "  --threads N        worker threads (default: all cores)\n"
    "  --cache DIR        bake cache (default build/bench/cache)\n"
    "  --out DIR          also write bench.json, bench.csv, results.md and plot data there\n"
    "  --json[=FILE]      the rows as ONE JSON array (stdout, or FILE)\n"
    "  --csv[=FILE]       the rows as CSV, same columns (stdout, or FILE)\n"
    "  --md FILE          the tables as Markdown\n"
    "  --frame-sizes LIST|none  the whole frame (direct light + upload + multiply + read back +\n"
    "                     output to the mesh's vertices, and a 256x256 lightmap's points), each\n"
    "                     stage timed, per backend, with BC1 S, float S and (built with BLAS)\n"
    "                     OpenBLAS float S as the multiply, at these patch targets (default\n"
    "                     1000,4000,8000; --quick 1024; none when --sizes or --synthetic is\n"
    "                     given without a --frame option)\n"
    "  --frame-scenes LIST     their scenes: cornell and RAD_SCENES folders (default\n"
    "                     cornell,sibenik; --quick cornell); lights: the scene's emitters, else\n"
    "                     scenes/lights/NAME.txt (Sibenik: its two nave lamps); SKIPPED when absent\n"
    "  --frame-only       only the frame rows (no relight cases)\n"
    "  --shadows map[:SIZE[:FILTER]]  also time, in every frame (outside its total), the direct\n"
    "                     light with CPU shadow maps for the point, spot and sun lights (stage\n"
    "                     direct_map; rel_error_direct_map: its patches against the rays';\n"
    "                     SIZE default 256, FILTER 1..3, default 2; docs/dynamic.md)\n"
    "  --frame-json=FILE, --frame-csv=FILE  the frame rows (also frame.json, frame.csv in --out)\n"
    "  --frame-transfer RAYS|interp  add the output transfer stage (rad_output_transfer, built once\n"
    "                     per case with RAYS final-gather rays per receiver, or interp: the\n"
    "                     interpolating gather's weights; creation not timed in the frame):\n"
    "                     transfer_ms is its per-frame product at the receivers (default off)\n"
    "  --frame-transfer-points N  its receivers, spread over the surfaces by area (default 100000)\n"
    "  --frame-transfer-prune E   its relative pruning epsilon (default 0)\n"
    "  --frame-transfer-i16   its weights as int16 (default float)\n"
    "  --check            exit 1 unless every row is sane (finite times, errors in range)\n"
    "  --quiet            no progress on stderr\n"
    "JSON rows: variant (naive|float|bc1|naive-blas|float-blas), backend, n, bounces (k or \"inf\"), ms (median),\n"
    "ms_min, ms_max, bytes (matrix bytes held), bytes_read (per relight), rel_error (vs exact\n"
    "infinite bounces), rel_error_same_bounces, rel_error_vs_float, fraction_of_bound, ...;\n"
    "status \"skipped\" rows carry a reason and null measurements. Frame rows go to their own files:\n"
    "scene, n, backend, matrix (bc1|float|float-blas), <stage>_ms, <stage>_ms_min, <stage>_ms_max for\n"
    "direct, upload, multiply, read_back, output, lightmap, direct_cached, transfer, total; rel_error_output, ...\n";

int bench_parse_opts(int argc, char **argv, bench_opts *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->scene = "sibenik";
    o->scene_patches = 2048;
    o->nbackends = -1;
    o->nframe_sizes = o->nframe_scenes = -1;
    o->frame_transfer_points = 100000;
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--quick") == 0) o->quick = 1;
        else if (strcmp(a, "--check") == 0) o->check = 1;
        else if (strcmp(a, "--portable") == 0) o->portable = 1;
        else if (strcmp(a, "--no-blas") == 0) o->no_blas = 1;
        else if (strcmp(a, "--quiet") == 0) o->quiet = 1;
        else if (strcmp(a, "--json") == 0) o->json_stdout = 1;
        else if (strncmp(a, "--json=", 7) == 0) o->json_path = a + 7;
        else if (strcmp(a, "--csv") == 0) o->csv_stdout = 1;
        else if (strncmp(a, "--csv=", 6) == 0) o->csv_path = a + 6;
        else if (strncmp(a, "--frame-json=", 13) == 0) o->frame_json_path = a + 13;
        else if (strncmp(a, "--frame-csv=", 12) == 0) o->frame_csv_path = a + 12;
        else if (strcmp(a, "--frame-only") == 0) o->frame_only = 1;
        else if (strcmp(a, "--frame-transfer-i16") == 0) o->frame_transfer_format = RAD_OUTPUT_TRANSFER_I16;
        else if (strcmp(a, "--frame-transfer") == 0) {
            if (v && strcmp(v, "interp") == 0) o->frame_transfer_rays = UINT32_MAX; /* the gather's own weights */
            else if (!v || !rad_cli_parse_u32(v, 1, 65536, &o->frame_transfer_rays))
                return bench_usage("--frame-transfer needs RAYS in 1..65536 or interp");
            i++;
        } else if (strcmp(a, "--frame-transfer-points") == 0) {
            if (!v || !rad_cli_parse_u32(v, 1, 10000000, &o->frame_transfer_points))
                return bench_usage("--frame-transfer-points needs 1..10000000");
            i++;
        } else if (strcmp(a, "--frame-transfer-prune") == 0) {
            if (!v || !rad_cli_parse_float(v, &o->frame_transfer_prune) || !(o->frame_transfer_prune >= 0.0f && o->frame_transfer_prune < 1.0f))
                return bench_usage("--frame-transfer-prune needs E in [0, 1)");
            i++;
        } else if (strcmp(a, "--shadows") == 0) {
            if (!rad_cli_parse_shadows(v, &o->frame_shadows)) return bench_usage(RAD_CLI_SHADOWS_ERROR);
            i++;
        }
        else if (strcmp(a, "--frame-sizes") == 0) {
            if (v && strcmp(v, "none") == 0) o->nframe_sizes = 0;
            else if ((o->nframe_sizes = parse_u32_list(v, 16, 100000, o->frame_sizes, BENCH_MAX_LIST)) < 0)
                return bench_usage("--frame-sizes needs a list of patch counts or none");
            i++;
        } else if (strcmp(a, "--frame-scenes") == 0) {
            char *tok, *save = NULL;
            if (!v || !*v || strlen(v) >= sizeof o->frame_scene_buf) return bench_usage("--frame-scenes needs a list of scenes");
            strcpy(o->frame_scene_buf, v);
            o->nframe_scenes = 0;
            for (tok = strtok_r(o->frame_scene_buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
                if (o->nframe_scenes >= BENCH_MAX_LIST || strchr(tok, '/') || strlen(tok) >= 32)
                    return bench_usage("--frame-scenes: '%s' is not a scene folder name (at most %d)", tok, BENCH_MAX_LIST);
                o->frame_scenes[o->nframe_scenes++] = tok;
            }
            if (o->nframe_scenes == 0) return bench_usage("--frame-scenes needs a list of scenes");
            i++;
        }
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
            o->sweep_set = 1;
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
                if (b <= RAD_BACKEND_AUTO || o->nbackends >= RAD_BACKEND_COUNT)
                    return bench_usage("unknown backend '%s'", tok);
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
    /* frames: on by default in the standard runs; a run that names its own cases (--sizes,
     * --synthetic) gets them only when it asks for them */
    if (o->nframe_sizes < 0) {
        if ((o->nsizes || o->nsynthetic) && o->nframe_scenes < 0 && !o->frame_only) o->nframe_sizes = 0;
        else if (o->quick) o->frame_sizes[0] = 1024, o->nframe_sizes = 1;
        else o->frame_sizes[0] = 1000, o->frame_sizes[1] = 4000, o->frame_sizes[2] = 8000, o->nframe_sizes = 3;
    }
    if (o->nframe_scenes < 0) {
        o->frame_scenes[0] = "cornell";
        o->frame_scenes[1] = "sibenik";
        o->nframe_scenes = o->quick ? 1 : 2;
    }
    if (o->frame_only && o->nframe_sizes == 0) return bench_usage("--frame-only with --frame-sizes none leaves nothing to do");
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
