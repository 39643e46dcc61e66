/* test_pool.c - the CLI's thread pool (tools/lib/threads.c): threads are started once, not per
 * call; every index of every call is done exactly once whatever the thread count; calls from
 * several threads at once and nested calls finish; a forked child gets a working pool. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include "helpers.h"
#include "test.h"
#include "threads.h"

#include <pthread.h>
#include <stdint.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

enum { N = 997, CALLS = 20000, NT = 4 };

typedef struct fill {
    uint32_t *out; /* out[i] counts how often index i was done, plus a value that depends on i */
    uint32_t salt;
} fill;

static void fill_task(void *ctx, size_t begin, size_t end)
{
    fill *f = (fill *)ctx;
    size_t i;
    for (i = begin; i < end; ++i) f->out[i] += 1u + ((uint32_t)i * 2654435761u ^ f->salt) * 2u;
}

/* Counts the indices not done exactly once (each got 1 + an even number). */
static int fill_check(const uint32_t *out, size_t n, uint32_t salt)
{
    size_t i;
    int bad = 0;
    for (i = 0; i < n; ++i) bad += out[i] != 1u + ((uint32_t)i * 2654435761u ^ salt) * 2u;
    return bad;
}

static int run_calls(int threads, int calls, size_t n, uint32_t salt0)
{
    uint32_t *out = (uint32_t *)malloc(n * sizeof *out);
    int c, bad = 0;
    if (!out) return -1;
    for (c = 0; c < calls; ++c) {
        fill f;
        memset(out, 0, n * sizeof *out);
        f.out = out;
        f.salt = salt0 + (uint32_t)c;
        rad_threads_parallel_for(fill_task, &f, n, &threads);
        bad += fill_check(out, n, f.salt) != 0;
    }
    free(out);
    return bad;
}

/* ------------------------------------------------------------ nested: each outer index runs an inner call */
typedef struct nest {
    uint32_t *out; /* 64 x 97 */
    int threads;
} nest;

static void nest_task(void *ctx, size_t begin, size_t end)
{
    nest *ns = (nest *)ctx;
    size_t i;
    for (i = begin; i < end; ++i) {
        fill f;
        f.out = ns->out + 97 * i;
        f.salt = (uint32_t)i;
        rad_threads_parallel_for(fill_task, &f, 97, &ns->threads);
    }
}

/* ------------------------------------------------------------ several callers at once */
typedef struct caller {
    pthread_t tid;
    int threads, bad;
} caller;

static void *caller_main(void *arg)
{
    caller *c = (caller *)arg;
    c->bad = run_calls(c->threads, 2000, 211 + (size_t)c->threads, (uint32_t)c->threads * 7919u);
    return NULL;
}

int main(void)
{
    double t0, secs;
    int bad, t;

    TEST_BEGIN("pool: a single thread or an empty range runs inline");
    CHECK(run_calls(1, 10, N, 1) == 0, "1 thread");
    {
        int four = NT;
        rad_threads_parallel_for(fill_task, NULL, 0, &four); /* must not call the task */
    }
    CHECK(rad_threads_pool_size() == 0, "no worker started for inline calls: %d", rad_threads_pool_size());
    TEST_END();

    TEST_BEGIN("pool: 20000 calls of 4 threads start 3 workers once, every index done exactly once");
    t0 = rad_test_now();
    bad = run_calls(NT, CALLS, N, 12345);
    secs = rad_test_now() - t0;
    printf("  %d calls, %.1f us a call (%d cores)\n", CALLS, 1e6 * secs / CALLS, rad_threads_count());
    CHECK(bad == 0, "%d calls left an index undone or done twice", bad);
    CHECK(rad_threads_pool_size() == NT - 1, "pool has %d workers, expected %d", rad_threads_pool_size(), NT - 1);
    TEST_END();

    TEST_BEGIN("pool: results independent of the thread count (1..9 threads, ranges 2..1000)");
    bad = 0;
    for (t = 1; t <= 9; ++t) {
        size_t n;
        for (n = 2; n <= 1000; n = n * 3 + 1) bad += run_calls(t, 3, n, (uint32_t)(t * 1000 + n));
    }
    CHECK(bad == 0, "%d calls wrong", bad);
    CHECK(rad_threads_pool_size() == 8, "pool grew to %d workers, expected 8", rad_threads_pool_size());
    TEST_END();

    TEST_BEGIN("pool: nested calls (a task calling parallel_for) finish and are right");
    {
        uint32_t *out = (uint32_t *)calloc(64 * 97, sizeof *out);
        nest ns;
        size_t i;
        bad = out ? 0 : 1;
        ns.out = out;
        ns.threads = 3;
        if (out) rad_threads_parallel_for(nest_task, &ns, 64, &ns.threads);
        for (i = 0; out && i < 64; ++i) bad += fill_check(out + 97 * i, 97, (uint32_t)i) != 0;
        CHECK(bad == 0, "%d inner calls wrong", bad);
        free(out);
    }
    TEST_END();

    TEST_BEGIN("pool: four threads calling at once with 2..5 threads each");
    {
        caller c[4];
        int started = 0;
        bad = 0;
        for (t = 0; t < 4; ++t) {
            c[t].threads = 2 + t;
            c[t].bad = 0;
            if (pthread_create(&c[t].tid, NULL, caller_main, &c[t]) == 0) started |= 1 << t;
        }
        for (t = 0; t < 4; ++t)
            if (started & (1 << t)) {
                pthread_join(c[t].tid, NULL);
                bad += c[t].bad;
            }
        CHECK(started == 15, "could not start the callers");
        CHECK(bad == 0, "%d calls wrong", bad);
    }
    TEST_END();

    TEST_BEGIN("pool: a forked child starts its own workers and gets right results");
    {
        pid_t pid;
        int st = 0;
        fflush(stdout);
        pid = fork();
        if (pid == 0) {
            alarm(60); /* a deadlock in the child fails the test instead of hanging it */
            _exit(rad_threads_pool_size() == 0 && run_calls(NT, 500, N, 99) == 0 && rad_threads_pool_size() == NT - 1
                      ? 0
                      : 1);
        }
        CHECK(pid > 0, "fork failed");
        if (pid > 0) {
            CHECK(waitpid(pid, &st, 0) == pid, "waitpid");
            CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0, "child status %d", st);
        }
        CHECK(run_calls(NT, 100, N, 7) == 0, "parent after the fork");
    }
    TEST_END();
    return TEST_EXIT();
}
