/*
 * pool.h - the bounded synthesis worker pool, with a lane for costly jobs.
 *
 * THREADING RULES
 *  - N worker threads, two bounded FIFO queues (light and heavy jobs) that
 *    share one capacity, one mutex and one condition variable.  Submitters
 *    (the HTTP I/O threads) hold the lock only to push; workers hold it
 *    only to pop and to update the counters; the main thread only to
 *    expire.  A job runs with no lock held.
 *  - A worker takes the oldest light job first; a heavy job only while
 *    fewer than heavy_max heavy jobs run, so that with heavy_max < N a
 *    worker is always free for short requests however many costly ones
 *    arrive (docs/daemon.md, "What a request costs").
 *  - A full queue is refused at once (shg_pool_submit returns 0): the
 *    caller answers 503 with Retry-After; nothing blocks an I/O thread.
 *  - A queued job whose deadline passes is taken out by shg_pool_expire
 *    (the main thread's timer) and handed to its callback, so that the
 *    client learns it at once, not when a worker gets to it.
 *  - Each worker owns the context made by `init` (its synthesis workspace
 *    and output buffer) for its whole life: no sharing, no locking.
 *  - The start time of every running job is kept, so that a job running
 *    far past its deadline (a stalled worker) is reported (/readyz,
 *    /metrics) without touching the systemd watchdog.
 *  - shg_pool_stop lets the queue drain, then joins the workers.
 */
#ifndef SHG_POOL_H
#define SHG_POOL_H

#include <stddef.h>

typedef struct shg_pool shg_pool;
typedef void (*shg_pool_fn)(void *job, void *worker_ctx);

typedef struct {
    size_t queued, running, capacity;
    size_t heavy_queued, heavy_running, heavy_max;
    unsigned long long done, expired;
    double oldest_start; /* CLOCK_MONOTONIC start of the longest-running job; 0: none runs */
} shg_pool_stats;

/* Start nworkers threads; at most heavy_max (>= 1) of them run heavy jobs
 * at once; init(i) makes worker i's context (NULL on failure), fini frees
 * it. */
shg_pool *shg_pool_new(int nworkers, size_t capacity, int heavy_max, shg_pool_fn run,
                       void *(*init)(int), void (*fini)(void *));
/* Queue a job (heavy: into the heavy lane; deadline: CLOCK_MONOTONIC
 * seconds, for shg_pool_expire): 1, or 0 when the queue is full or the
 * pool is stopping. */
int shg_pool_submit(shg_pool *p, void *job, int heavy, double deadline);
/* Take every queued job whose deadline is before now out of the queue and
 * call expired(job) for each, with no lock held; returns how many.  A
 * queue is FIFO, so this looks at each queue's oldest jobs only: a job
 * behind a later deadline (job_timeout_ms lowered by a reload) waits for
 * the worker's own check. */
int shg_pool_expire(shg_pool *p, double now, void (*expired)(void *job));
void shg_pool_stats_get(shg_pool *p, shg_pool_stats *s);
/* Finish every queued job, then join the workers and free the pool. */
void shg_pool_stop(shg_pool *p);

/* How many worker threads started (shg_pool_new succeeds with at least
 * one; the caller reports a shortfall). */
int shg_pool_workers(const shg_pool *p);

#endif
