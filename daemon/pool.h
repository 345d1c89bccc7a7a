/*
 * pool.h - the bounded synthesis worker pool.
 *
 * THREADING RULES
 *  - N worker threads, one bounded FIFO queue, one mutex and one condition
 *    variable (the queue is not empty, or the pool stops).  Submitters (the HTTP I/O threads) hold the lock only to
 *    push; workers hold it only to pop and to update the counters.  A job
 *    runs with no lock held.
 *  - A full queue is refused at once (shg_pool_submit returns 0): the
 *    caller answers 503 with Retry-After; nothing blocks an I/O thread.
 *  - Each worker owns the context made by `init` (its synthesis workspace
 *    and output buffer) for its whole life: no sharing, no locking.
 *  - Progress (a job started or finished) is timestamped so that the
 *    systemd watchdog is fed only while the pool moves.
 *  - shg_pool_stop lets the queue drain, then joins the workers.
 */
#ifndef SHG_POOL_H
#define SHG_POOL_H

#include <stddef.h>

typedef struct shg_pool shg_pool;
typedef void (*shg_pool_fn)(void *job, void *worker_ctx);

typedef struct {
    size_t queued, running, capacity;
    unsigned long long done;
    double last_progress; /* CLOCK_MONOTONIC seconds */
} shg_pool_stats;

/* Start nworkers threads; init(i) makes worker i's context (NULL on
 * failure), fini frees it. */
shg_pool *shg_pool_new(int nworkers, size_t capacity, shg_pool_fn run, void *(*init)(int),
                       void (*fini)(void *));
/* Queue a job: 1, or 0 when the queue is full or the pool is stopping. */
int shg_pool_submit(shg_pool *p, void *job);
void shg_pool_stats_get(shg_pool *p, shg_pool_stats *s);
/* Finish every queued job, then join the workers and free the pool. */
void shg_pool_stop(shg_pool *p);

/* How many worker threads started (shg_pool_new succeeds with at least
 * one; the caller reports a shortfall). */
int shg_pool_workers(const shg_pool *p);

#endif
