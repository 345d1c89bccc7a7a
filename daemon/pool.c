/* pool.c - bounded worker pool with a heavy lane (threading rules in
 * pool.h). */
#include "pool.h"

#include <pthread.h>
#include <stdlib.h>
#include <time.h>

#include "log.h"

typedef struct {
    void *job;
    double deadline;
} slot;

typedef struct {
    slot *ring;
    size_t head, count;
} lane;

struct shg_pool {
    pthread_mutex_t mu;
    pthread_cond_t ready; /* a job may be taken, or the pool stops */
    lane lanes[2];        /* 0 light, 1 heavy */
    size_t cap;           /* jobs queued in both lanes together */
    size_t running, heavy_running, heavy_max;
    unsigned long long done, expired;
    double *started; /* per worker: its job's start, 0 when idle */
    int stopping;
    int nworkers;
    pthread_t *threads;
    shg_pool_fn run;
    void *(*init)(int);
    void (*fini)(void *);
};

typedef struct {
    shg_pool *p;
    int index;
} worker_arg;

static void lane_push(lane *l, size_t cap, void *job, double deadline)
{
    l->ring[(l->head + l->count) % cap] = (slot){job, deadline};
    l->count++;
}

static slot lane_pop(lane *l, size_t cap)
{
    slot s = l->ring[l->head];
    l->head = (l->head + 1) % cap;
    l->count--;
    return s;
}

/* The lane a worker takes from now: 0 light, 1 heavy, -1 none. */
static int lane_ready(const shg_pool *p)
{
    if (p->lanes[0].count)
        return 0;
    if (p->lanes[1].count && p->heavy_running < p->heavy_max)
        return 1;
    return -1;
}

static void *worker(void *arg)
{
    worker_arg *wa = arg;
    shg_pool *p = wa->p;
    int me = wa->index;
    void *ctx = p->init ? p->init(me) : NULL;
    free(wa);
    for (;;) {
        pthread_mutex_lock(&p->mu);
        int l;
        while ((l = lane_ready(p)) < 0 && !(p->stopping && !p->lanes[0].count && !p->lanes[1].count))
            pthread_cond_wait(&p->ready, &p->mu);
        if (l < 0) { /* stopping, both lanes empty */
            pthread_mutex_unlock(&p->mu);
            break;
        }
        slot s = lane_pop(&p->lanes[l], p->cap);
        p->running++;
        p->heavy_running += (size_t)l;
        p->started[me] = shg_now();
        pthread_mutex_unlock(&p->mu);
        p->run(s.job, ctx);
        pthread_mutex_lock(&p->mu);
        p->running--;
        p->heavy_running -= (size_t)l;
        p->done++;
        p->started[me] = 0;
        if (l) /* a heavy slot is free: a waiting worker may take the next */
            pthread_cond_broadcast(&p->ready);
        pthread_mutex_unlock(&p->mu);
    }
    if (p->fini)
        p->fini(ctx);
    return NULL;
}

shg_pool *shg_pool_new(int nworkers, size_t capacity, int heavy_max, shg_pool_fn run,
                       void *(*init)(int), void (*fini)(void *))
{
    shg_pool *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    p->cap = capacity ? capacity : 1;
    p->lanes[0].ring = calloc(p->cap, sizeof(slot));
    p->lanes[1].ring = calloc(p->cap, sizeof(slot));
    p->threads = calloc((size_t)nworkers, sizeof *p->threads);
    p->started = calloc((size_t)nworkers, sizeof *p->started);
    if (!p->lanes[0].ring || !p->lanes[1].ring || !p->threads || !p->started) {
        free(p->lanes[0].ring);
        free(p->lanes[1].ring);
        free(p->threads);
        free(p->started);
        free(p);
        return NULL;
    }
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->ready, NULL);
    p->heavy_max = heavy_max < 1 ? 1 : (size_t)heavy_max;
    p->run = run;
    p->init = init;
    p->fini = fini;
    for (int i = 0; i < nworkers; i++) {
        worker_arg *wa = malloc(sizeof *wa);
        if (!wa)
            break;
        wa->p = p;
        wa->index = i;
        if (pthread_create(&p->threads[i], NULL, worker, wa)) {
            free(wa);
            break;
        }
        p->nworkers++;
    }
    if (p->nworkers == 0) {
        shg_pool_stop(p);
        return NULL;
    }
    return p;
}

int shg_pool_submit(shg_pool *p, void *job, int heavy, double deadline)
{
    pthread_mutex_lock(&p->mu);
    if (p->stopping || p->lanes[0].count + p->lanes[1].count >= p->cap) {
        pthread_mutex_unlock(&p->mu);
        return 0;
    }
    lane_push(&p->lanes[heavy ? 1 : 0], p->cap, job, deadline);
    /* every waiting worker looks: the one that may take it does */
    pthread_cond_broadcast(&p->ready);
    pthread_mutex_unlock(&p->mu);
    return 1;
}

int shg_pool_expire(shg_pool *p, double now, void (*expired)(void *job))
{
    int n = 0;
    for (;;) {
        void *job = NULL;
        pthread_mutex_lock(&p->mu);
        for (int l = 0; l < 2 && !job; l++) {
            lane *q = &p->lanes[l];
            if (q->count && q->ring[q->head].deadline < now)
                job = lane_pop(q, p->cap).job;
        }
        if (job)
            p->expired++;
        pthread_mutex_unlock(&p->mu);
        if (!job)
            return n;
        expired(job);
        n++;
    }
}

void shg_pool_stats_get(shg_pool *p, shg_pool_stats *s)
{
    pthread_mutex_lock(&p->mu);
    s->queued = p->lanes[0].count + p->lanes[1].count;
    s->heavy_queued = p->lanes[1].count;
    s->running = p->running;
    s->heavy_running = p->heavy_running;
    s->heavy_max = p->heavy_max;
    s->capacity = p->cap;
    s->done = p->done;
    s->expired = p->expired;
    s->oldest_start = 0;
    for (int i = 0; i < p->nworkers; i++)
        if (p->started[i] > 0 && (s->oldest_start == 0 || p->started[i] < s->oldest_start))
            s->oldest_start = p->started[i];
    pthread_mutex_unlock(&p->mu);
}

void shg_pool_stop(shg_pool *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&p->mu);
    p->stopping = 1;
    pthread_cond_broadcast(&p->ready);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nworkers; i++)
        pthread_join(p->threads[i], NULL);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->ready);
    free(p->lanes[0].ring);
    free(p->lanes[1].ring);
    free(p->threads);
    free(p->started);
    free(p);
}

int shg_pool_workers(const shg_pool *p)
{
    return p->nworkers;
}
