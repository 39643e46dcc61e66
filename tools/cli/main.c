/* main.c - the `rad` command-line tool: the command table and the dispatch over it.
 * Each command is one file (cmd_<name>.c; `rad bench` is tools/bench/).
 * Exit status: 0 success, 1 error (one line on stderr), 2 bad usage. */
#include "bench.h"
#include "cli.h"

#include <stdio.h>
#include <string.h>

typedef struct rad_cli_command {
    const char *name;
    const char *help; /* its line in `rad --help` */
    int (*run)(int argc, char **argv); /* argv without "rad NAME" */
} rad_cli_command;

/* In the order of `rad --help`. */
static const rad_cli_command commands[] = {
    {"demo", "bake and relight the built-in Cornell box, print a table", rad_cli_demo},
    {"bake", "scene -> .radb (voxel patches, form factors, transfer matrix)", rad_cli_bake},
    {"relight", ".radb + lights -> per-patch light, images", rad_cli_relight},
    {"viewfactor", "form factor between two groups of an OBJ", rad_cli_viewfactor},
    {"info", "what a .radb holds", rad_cli_info},
    {"sweep", "compress a float bake many ways and measure bytes, time and error", rad_cli_sweep},
    {"export", "the compressed matrix as DDS (BC1) or PNG (log-scaled levels)", rad_cli_export},
    {"bench", "time, memory and error of naive, float S and BC1 relights (paper Fig. 5, 6)", rad_cli_bench},
    {"reference", "path-traced ground truth of a relight image (same scene, lights, camera)", rad_cli_reference},
    {"compare", "error of one .hdr image against a reference .hdr, false-colour diff", rad_cli_compare},
    {"scene", "generate a test scene: rooms joined by doors (OBJ + MTL)", rad_cli_scenegen},
};
#define COMMAND_COUNT (sizeof commands / sizeof commands[0])

static void print_help(FILE *f)
{
    size_t i;
    fputs("rad - real-time radiosity with a precomputed multi-bounce transfer matrix\n"
          "usage: rad COMMAND [options]   (rad COMMAND --help for each)\n", f);
    for (i = 0; i < COMMAND_COUNT; ++i) fprintf(f, "  %-10s  %s\n", commands[i].name, commands[i].help);
}

static int print_version(void)
{
    int b;
    printf("rad %d.%d.%d\nfeatures:", RAD_VERSION_MAJOR, RAD_VERSION_MINOR, RAD_VERSION_PATCH);
#ifdef RAD_HAVE_EMBREE
    printf(" embree");
#endif
#ifdef RAD_HAVE_BLAS
    printf(" blas");
#endif
#ifdef RAD_HAVE_STB
    printf(" images");
#endif
    printf("\nbackends:");
    for (b = RAD_BACKEND_AUTO + 1; b < RAD_BACKEND_COUNT; ++b)
        if (rad_backend_compiled(b)) printf(" %s", rad_backend_name(b));
    printf("\n");
    return 0;
}

int main(int argc, char **argv)
{
    const char *cmd;
    size_t i;
    if (argc < 2) {
        print_help(stderr);
        return RAD_CLI_EXIT_USAGE;
    }
    cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        print_help(stdout);
        return 0;
    }
    if (strcmp(cmd, "--version") == 0) return print_version();
    for (i = 0; i < COMMAND_COUNT; ++i)
        if (strcmp(cmd, commands[i].name) == 0) return commands[i].run(argc - 2, argv + 2);
    fprintf(stderr, "rad: unknown command '%s'\n", cmd);
    print_help(stderr);
    return RAD_CLI_EXIT_USAGE;
}
