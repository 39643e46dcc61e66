/* threads.h - a parallel_for hook on a persistent POSIX thread pool, for the CLI and tests.
 * Thread safe: any thread may call at any time, and calls may nest. */
#ifndef RAD_TOOLS_THREADS_H
#define RAD_TOOLS_THREADS_H
#include "rad.h"
int rad_threads_count(void);
/* user: NULL = all cores, or a pointer to an int thread count. */
void rad_threads_parallel_for(rad_task_fn fn, void *ctx, size_t count, void *user);
/* Workers started so far (the pool grows to the largest thread count asked for, minus one). */
int rad_threads_pool_size(void);
/* Sets hooks->parallel_for; threads may be NULL (all cores); it must outlive the hooks. */
void rad_threads_hooks(rad_hooks *hooks, int *threads);
#endif
