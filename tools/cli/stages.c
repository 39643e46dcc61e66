/* stages.c - the bake's progress callback for the CLI: a progress bar on stderr and the
 * time of each stage (voxelize, form_factors, transfer, compress) for the summaries. */
#include "cli.h"

#include <stdio.h>
#include <string.h>

static int stage_index(rad_cli_stages *sc, const char *stage)
{
    int i;
    for (i = 0; i < sc->count; ++i)
        if (strcmp(sc->names[i], stage) == 0) return i;
    return -1;
}

int rad_cli_stages_progress(const char *stage, double fraction, void *user)
{
    rad_cli_stages *sc = (rad_cli_stages *)user;
    double t = rad_cli_now();
    int i = stage_index(sc, stage);
    if (i < 0 && sc->count < 8) {
        /* A new stage ends the previous one. */
        if (sc->count > 0) sc->seconds[sc->count - 1] = t - sc->start[sc->count - 1];
        i = sc->count++;
        sc->names[i] = stage;
        sc->start[i] = t;
    }
    if (i >= 0) sc->seconds[i] = t - sc->start[i];
    if (sc->bar && (t - sc->last_draw > 0.1 || fraction >= 1.0) && t - sc->t0 > 1.0) {
        int w = 30, k, fill = (int)(fraction * w + 0.5);
        double el = t - sc->start[i >= 0 ? i : 0];
        double eta = fraction > 0.01 ? el * (1.0 - fraction) / fraction : 0.0;
        fprintf(stderr, "\r%-13s [", stage);
        for (k = 0; k < w; ++k) fputc(k < fill ? '#' : '.', stderr);
        fprintf(stderr, "] %3.0f%%  ETA %5.1fs ", 100.0 * fraction, eta);
        fflush(stderr);
        sc->last_draw = t;
    }
    return 0;
}

double rad_cli_stages_seconds(const rad_cli_stages *sc, const char *stage)
{
    int i;
    for (i = 0; i < sc->count; ++i)
        if (strcmp(sc->names[i], stage) == 0) return sc->seconds[i];
    return 0.0;
}
