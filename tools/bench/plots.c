/* plots.c - gnuplot data for the figures: fig5.dat (time vs n), fig6.dat (MB vs n),
 * pareto-N.dat + front-N.dat, plots.inc. */
#include "bench_int.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* gnuplot data: fig5.dat (time vs n), fig6.dat (MB vs n), pareto-N.dat + front-N.dat, plots.inc. */
int bench_write_plot_data(const bench_ctx *cx, const char *dir)
{
    char path[BENCH_PATH + 32];
    FILE *f;
    uint32_t sizes[BENCH_MAX_CASES];
    int nsz = 0, i, k, sw, have_blas = 0;
    size_t j;
    const char *cpu = "cpu";
    for (j = 0; j < cx->nrows; ++j) {
        const bench_row *r = &cx->rows[j];
        int seen = 0;
        if (strcmp(r->scene, "cornell") || r->skipped) continue;
        for (i = 0; i < nsz; ++i) seen |= sizes[i] == r->n_target;
        if (!seen && nsz < BENCH_MAX_CASES) sizes[nsz++] = r->n_target;
    }
    bench_sfmt(path, sizeof path, "%s/fig5.dat", dir);
    if (!(f = fopen(path, "w"))) return -1;
    fprintf(f, "n");
    for (k = 0; k < cx->o.nbounces; ++k) fprintf(f, " \"naive k=%u\"", cx->o.bounces[k]);
    /* the OpenBLAS peers as two more curves, only when timed (gnuplot refuses an all-empty column) */
    for (j = 0; j < cx->nrows; ++j) have_blas |= !cx->rows[j].skipped && !strcmp(cx->rows[j].scene, "cornell") &&
                                                  bench_variant_is_blas(cx->rows[j].variant);
    fprintf(f, " \"float RGB S\" \"BC1 S\"%s\n", have_blas ? " \"naive k=8 (OpenBLAS)\" \"float S (OpenBLAS sgemv)\"" : "");
    for (i = 0; i < nsz; ++i) {
        const bench_row *fl = bench_find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
        const bench_row *bc = bench_find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
        fprintf(f, "%u", fl ? fl->n : sizes[i]);
        for (k = 0; k < cx->o.nbounces; ++k) {
            const bench_row *nv = bench_find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[k], NULL);
            fprintf(f, " %.6g", bench_row_ms(nv));
        }
        fprintf(f, " %.6g %.6g", bench_row_ms(fl), bench_row_ms(bc));
        if (have_blas)
            fprintf(f, " %.6g %.6g", bench_row_ms(bench_find_row(cx, "cornell", sizes[i], cpu, "naive-blas", 8, NULL)),
                    bench_row_ms(bench_find_row(cx, "cornell", sizes[i], cpu, "float-blas", RAD_BOUNCES_INFINITE, NULL)));
        fprintf(f, "\n");
    }
    fclose(f);
    bench_sfmt(path, sizeof path, "%s/fig6.dat", dir);
    if (!(f = fopen(path, "w"))) return -1;
    fprintf(f, "n \"float F (naive)\" \"float RGB S\" \"BC1 S\"\n");
    for (i = 0; i < nsz; ++i) {
        const bench_row *nv = bench_find_row(cx, "cornell", sizes[i], cpu, "naive", cx->o.bounces[0], NULL);
        const bench_row *fl = bench_find_row(cx, "cornell", sizes[i], cpu, "float", RAD_BOUNCES_INFINITE, NULL);
        const bench_row *bc = bench_find_row(cx, "cornell", sizes[i], cpu, "bc1", RAD_BOUNCES_INFINITE, "default");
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
            bench_sfmt(p1, sizeof p1, "%s/pareto-%u.dat", dir, nt);
            bench_sfmt(p2, sizeof p2, "%s/front-%u.dat", dir, nt);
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
                    if (v == 0) bench_sfmt(kb, sizeof kb, "k=%u", r->bounces);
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
            bench_sfmt(targets + strlen(targets), sizeof targets - strlen(targets), "%s%u", targets[0] ? " " : "", nt);
            bench_sfmt(ns + strlen(ns), sizeof ns - strlen(ns), "%s%u", ns[0] ? " " : "", n);
        }
        bench_sfmt(path, sizeof path, "%s/plots.inc", dir);
        if (!(f = fopen(path, "w"))) return -1;
        fprintf(f, "pareto_targets = \"%s\"\npareto_ns = \"%s\"\n", targets, ns);
        fclose(f);
    }
    return 0;
}
