/* machine.c - what the bench reports about the host: CPU model and flags, cores, memory,
 * date and load average. */
#include "bench_int.h"
#include "threads.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

void bench_read_loadavg(double l[3])
{
    FILE *f = fopen("/proc/loadavg", "r");
    l[0] = l[1] = l[2] = NAN;
    if (!f) return;
    if (fscanf(f, "%lf %lf %lf", &l[0], &l[1], &l[2]) != 3) l[0] = l[1] = l[2] = NAN;
    fclose(f);
}

void bench_machine_info(bench_machine *m)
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
                    bench_sfmt(pat, sizeof pat, " %s", want[k]);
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
    bench_read_loadavg(m->load_start);
    if (localtime_r(&t, &tmv)) strftime(m->date, sizeof m->date, "%Y-%m-%d %H:%M", &tmv);
}
