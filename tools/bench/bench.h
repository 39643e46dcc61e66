/* bench.h - `rad bench`: the benchmark suite behind the paper's Fig. 5 and 6 (tools/bench/). */
#ifndef RAD_TOOLS_BENCH_H
#define RAD_TOOLS_BENCH_H

/* argc/argv without the "rad bench" prefix. Exit status: 0 ok, 1 failure, 2 bad usage. */
int rad_cli_bench(int argc, char **argv);

#endif
