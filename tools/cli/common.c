/* common.c - what every command of tools/cli/ uses: error and usage messages, --help
 * detection, a clock, JSON strings, and the names of bounce counts and reorderings. */
#include "cli.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

double rad_cli_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int rad_cli_fail(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad: error: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    return 1;
}

int rad_cli_usage(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "rad %s: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (see 'rad %s --help')\n", cmd);
    return RAD_CLI_EXIT_USAGE;
}

int rad_cli_ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

int rad_cli_wants_help(int argc, char **argv)
{
    int i;
    for (i = 0; i < argc; ++i)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) return 1;
    return 0;
}

void rad_cli_json_string(const char *s)
{
    putchar('"');
    for (; *s; ++s) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') printf("\\%c", ch);
        else if (ch < 32) printf("\\u%04x", ch);
        else putchar(ch);
    }
    putchar('"');
}

/* JSON value for a bounce count: a number, or "inf". */
void rad_cli_bounces_json(char buf[32], uint32_t b)
{
    if (b == RAD_BOUNCES_INFINITE) strcpy(buf, "\"inf\"");
    else snprintf(buf, 32, "%u", b);
}

const char *rad_cli_bounces_text(uint32_t b)
{
    static char buf[32]; /* CLI only, single-threaded */
    if (b == RAD_BOUNCES_INFINITE) return "inf";
    snprintf(buf, sizeof buf, "%u", b);
    return buf;
}

rad_camera rad_cli_bake_camera(const rad_bake *bake)
{
    rad_bake_info info;
    rad_scene_info si;
    rad_bake_get_info(bake, &info);
    if (info.has_camera) return info.camera;
    rad_scene_get_info(rad_bake_scene(bake), &si);
    return rad_camera_frame(si.bounds_min, si.bounds_max);
}

/* rad_bake_info.quality (RAD_QUALITY_*, 0 for float bakes) as the encoder level 0..2 the CLI
 * prints and takes. */
uint32_t rad_cli_quality_level(uint32_t quality)
{
    return quality ? quality - RAD_QUALITY_FAST : 0u;
}

const char *rad_cli_reorder_name(uint32_t r)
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
