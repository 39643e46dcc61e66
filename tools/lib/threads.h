/* threads.h - POSIX-threads parallel_for hook for the CLI and tests. */
#ifndef RAD_TOOLS_THREADS_H
#define RAD_TOOLS_THREADS_H
#include "rad.h"
int rad_threads_count(void);
/* user: NULL = all cores, or a pointer to an int thread count. */
void rad_threads_parallel_for(rad_task_fn fn, void *ctx, size_t count, void *user);
/* Sets hooks->parallel_for; threads may be NULL (all cores); it must outlive the hooks. */
void rad_threads_hooks(rad_hooks *hooks, int *threads);
#endif
