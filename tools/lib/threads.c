/* threads.c - a rad_parallel_for_fn on POSIX threads for the CLI and tests.
 * The library itself has no threads: engines plug in their own job system the same way. */
#include "threads.h"

#include <pthread.h>
#include <unistd.h>

typedef struct rad_pool_job {
    rad_task_fn fn;
    void *ctx;
    size_t count, next, chunk;
    pthread_mutex_t lock;
} rad_pool_job;

static void *rad_pool_worker(void *arg)
{
    rad_pool_job *job = (rad_pool_job *)arg;
    for (;;) {
        size_t begin, end;
        pthread_mutex_lock(&job->lock);
        begin = job->next;
        end = begin + job->chunk < job->count ? begin + job->chunk : job->count;
        job->next = end;
        pthread_mutex_unlock(&job->lock);
        if (begin >= end) break;
        job->fn(job->ctx, begin, end);
    }
    return NULL;
}

int rad_threads_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1) n = 1;
    if (n > 64) n = 64;
    return (int)n;
}

void rad_threads_parallel_for(rad_task_fn fn, void *ctx, size_t count, void *user)
{
    rad_pool_job job;
    pthread_t tid[64];
    int threads = user ? *(const int *)user : rad_threads_count(), started = 0, i;
    if (threads < 1) threads = 1;
    if (threads > 64) threads = 64;
    if (threads == 1 || count < 2) {
        fn(ctx, 0, count);
        return;
    }
    job.fn = fn;
    job.ctx = ctx;
    job.count = count;
    job.next = 0;
    /* Small chunks balance uneven rows (form-factor rows near walls cost more). */
    job.chunk = count / ((size_t)threads * 16);
    if (job.chunk < 1) job.chunk = 1;
    pthread_mutex_init(&job.lock, NULL);
    for (i = 1; i < threads; ++i)
        if (pthread_create(&tid[started], NULL, rad_pool_worker, &job) == 0) started++;
    rad_pool_worker(&job);
    for (i = 0; i < started; ++i) pthread_join(tid[i], NULL);
    pthread_mutex_destroy(&job.lock);
}

void rad_threads_hooks(rad_hooks *hooks, int *threads)
{
    hooks->parallel_for = rad_threads_parallel_for;
    hooks->parallel_user = threads;
}
