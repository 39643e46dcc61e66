/* threads.c - a rad_parallel_for_fn on a persistent POSIX thread pool, for the CLI and tests.
 * The library itself has no threads: engines plug in their own job system the same way.
 *
 * Workers are started once (lazily, up to the largest count asked for) and sleep on a condition
 * variable between calls: starting threads per call cost tens of microseconds a thread and,
 * on a loaded machine, millisecond spikes in a 0.3 ms relight. Each call queues a job; the
 * caller works on its own job and waits only for the chunks other threads took. Any thread may
 * call at any time, calls may nest (a task may call parallel_for), and no wait can form a cycle:
 * a thread only waits for its own job, whose outstanding chunks are running on other threads.
 * How the range is cut never changes a result: each index is done by exactly one task call. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include "threads.h"

#include <pthread.h>
#include <stdlib.h>
#include <unistd.h>

enum { RAD_POOL_MAX = 64 };

typedef struct rad_pool_job {
    rad_task_fn fn;
    void *ctx;
    size_t count, next, chunk, done;
    int helpers, helpers_max; /* workers that joined, and how many may */
    struct rad_pool_job *queue_next;
} rad_pool_job;

typedef struct rad_pool {
    pthread_mutex_t lock;
    pthread_cond_t work; /* workers: a job was queued, or stop */
    pthread_cond_t done; /* callers: chunks of some job finished */
    rad_pool_job *head, *tail; /* jobs with unclaimed chunks */
    pthread_t tid[RAD_POOL_MAX];
    int workers, stop, calls; /* calls: parallel_for calls in flight */
} rad_pool;

/* One pool per process; the CLI and tests are its only users (not the library). */
static rad_pool g_pool = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER, PTHREAD_COND_INITIALIZER, NULL, NULL,
                          {0}, 0, 0, 0};
static pthread_once_t g_pool_once = PTHREAD_ONCE_INIT;

static void rad_pool_unlink(rad_pool_job *job)
{
    rad_pool_job **p = &g_pool.head, *prev = NULL;
    while (*p && *p != job) {
        prev = *p;
        p = &(*p)->queue_next;
    }
    if (!*p) return;
    *p = job->queue_next;
    if (g_pool.tail == job) g_pool.tail = prev;
    job->queue_next = NULL;
}

/* Under the lock: claims the next chunk of job, or returns 0 when none is left. */
static int rad_pool_claim(rad_pool_job *job, size_t *begin, size_t *end)
{
    if (job->next >= job->count) return 0;
    *begin = job->next;
    *end = job->count - job->next > job->chunk ? job->next + job->chunk : job->count;
    job->next = *end;
    if (job->next >= job->count) rad_pool_unlink(job);
    return 1;
}

/* Under the lock on entry and exit: runs chunks of job until none is left to claim. */
static void rad_pool_drain(rad_pool_job *job)
{
    size_t begin, end;
    while (rad_pool_claim(job, &begin, &end)) {
        pthread_mutex_unlock(&g_pool.lock);
        job->fn(job->ctx, begin, end);
        pthread_mutex_lock(&g_pool.lock);
        job->done += end - begin;
        if (job->done == job->count) pthread_cond_broadcast(&g_pool.done);
    }
}

static void *rad_pool_worker(void *arg)
{
    (void)arg;
    pthread_mutex_lock(&g_pool.lock);
    for (;;) {
        rad_pool_job *job = g_pool.head;
        while (job && job->helpers >= job->helpers_max) job = job->queue_next;
        if (job) {
            job->helpers++;
            rad_pool_drain(job);
            continue;
        }
        if (g_pool.stop) break;
        pthread_cond_wait(&g_pool.work, &g_pool.lock);
    }
    pthread_mutex_unlock(&g_pool.lock);
    return NULL;
}

/* At exit: stop and join the workers, unless a call is still running somewhere (exit from a
 * task), where joining could wait for ever; the process ends either way. */
static void rad_pool_shutdown(void)
{
    int i, n;
    pthread_mutex_lock(&g_pool.lock);
    if (g_pool.calls) {
        pthread_mutex_unlock(&g_pool.lock);
        return;
    }
    g_pool.stop = 1;
    n = g_pool.workers;
    pthread_cond_broadcast(&g_pool.work);
    pthread_mutex_unlock(&g_pool.lock);
    for (i = 0; i < n; ++i) pthread_join(g_pool.tid[i], NULL);
    pthread_mutex_lock(&g_pool.lock);
    g_pool.workers = 0;
    g_pool.stop = 0;
    pthread_mutex_unlock(&g_pool.lock);
}

/* fork (the bench bakes in child processes): the child has only the forking thread, so it starts
 * with an empty pool; the lock is held across the fork so that no job is half queued. */
static void rad_pool_prefork(void) { pthread_mutex_lock(&g_pool.lock); }
static void rad_pool_postfork_parent(void) { pthread_mutex_unlock(&g_pool.lock); }
static void rad_pool_postfork_child(void)
{
    pthread_mutex_init(&g_pool.lock, NULL);
    pthread_cond_init(&g_pool.work, NULL);
    pthread_cond_init(&g_pool.done, NULL);
    g_pool.head = g_pool.tail = NULL;
    g_pool.workers = g_pool.stop = g_pool.calls = 0;
}

static void rad_pool_once(void)
{
    atexit(rad_pool_shutdown);
    pthread_atfork(rad_pool_prefork, rad_pool_postfork_parent, rad_pool_postfork_child);
}

int rad_threads_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1) n = 1;
    if (n > RAD_POOL_MAX) n = RAD_POOL_MAX;
    return (int)n;
}

int rad_threads_pool_size(void)
{
    int n;
    pthread_mutex_lock(&g_pool.lock);
    n = g_pool.workers;
    pthread_mutex_unlock(&g_pool.lock);
    return n;
}

void rad_threads_parallel_for(rad_task_fn fn, void *ctx, size_t count, void *user)
{
    rad_pool_job job;
    int wake, threads = user ? *(const int *)user : rad_threads_count();
    if (threads < 1) threads = 1;
    if (threads > RAD_POOL_MAX) threads = RAD_POOL_MAX;
    if (threads == 1 || count < 2) {
        if (count) fn(ctx, 0, count);
        return;
    }
    pthread_once(&g_pool_once, rad_pool_once);
    job.fn = fn;
    job.ctx = ctx;
    job.count = count;
    job.next = job.done = 0;
    /* Small chunks balance uneven rows (form-factor rows near walls cost more). */
    job.chunk = count / ((size_t)threads * 16);
    if (job.chunk < 1) job.chunk = 1;
    job.helpers = 0;
    job.helpers_max = threads - 1;
    job.queue_next = NULL;

    pthread_mutex_lock(&g_pool.lock);
    /* Grow the pool to what this call asks for; a failed start just means fewer helpers. */
    while (g_pool.workers < threads - 1 && !g_pool.stop)
        if (pthread_create(&g_pool.tid[g_pool.workers], NULL, rad_pool_worker, NULL) == 0) g_pool.workers++;
        else break;
    g_pool.calls++;
    if (g_pool.tail) g_pool.tail->queue_next = &job;
    else g_pool.head = &job;
    g_pool.tail = &job;
    /* wake only as many sleepers as may join (a broadcast would wake the whole pool) */
    for (wake = 0; wake < job.helpers_max && wake < g_pool.workers; ++wake) pthread_cond_signal(&g_pool.work);
    rad_pool_drain(&job);
    while (job.done < job.count) pthread_cond_wait(&g_pool.done, &g_pool.lock);
    g_pool.calls--;
    pthread_mutex_unlock(&g_pool.lock);
}

void rad_threads_hooks(rad_hooks *hooks, int *threads)
{
    hooks->parallel_for = rad_threads_parallel_for;
    hooks->parallel_user = threads;
}
