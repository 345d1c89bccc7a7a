/* pool.c - bounded worker pool (threading rules in pool.h). */
#include "pool.h"

#include <pthread.h>
#include <stdlib.h>
#include <time.h>

#include "log.h"

struct shg_pool {
    pthread_mutex_t mu;
    pthread_cond_t nonempty;
    void **ring;
    size_t cap, head, count;
    size_t running;
    unsigned long long done;
    double last_progress;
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

static void *worker(void *arg)
{
    worker_arg *wa = arg;
    shg_pool *p = wa->p;
    void *ctx = p->init ? p->init(wa->index) : NULL;
    free(wa);
    for (;;) {
        pthread_mutex_lock(&p->mu);
        while (p->count == 0 && !p->stopping)
            pthread_cond_wait(&p->nonempty, &p->mu);
        if (p->count == 0 && p->stopping) {
            pthread_mutex_unlock(&p->mu);
            break;
        }
        void *job = p->ring[p->head];
        p->head = (p->head + 1) % p->cap;
        p->count--;
        p->running++;
        p->last_progress = shg_now();
        pthread_mutex_unlock(&p->mu);
        p->run(job, ctx);
        pthread_mutex_lock(&p->mu);
        p->running--;
        p->done++;
        p->last_progress = shg_now();
        pthread_mutex_unlock(&p->mu);
    }
    if (p->fini)
        p->fini(ctx);
    return NULL;
}

shg_pool *shg_pool_new(int nworkers, size_t capacity, shg_pool_fn run, void *(*init)(int),
                       void (*fini)(void *))
{
    shg_pool *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    p->ring = calloc(capacity ? capacity : 1, sizeof *p->ring);
    p->threads = calloc((size_t)nworkers, sizeof *p->threads);
    if (!p->ring || !p->threads) {
        free(p->ring);
        free(p->threads);
        free(p);
        return NULL;
    }
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->nonempty, NULL);
    p->cap = capacity ? capacity : 1;
    p->run = run;
    p->init = init;
    p->fini = fini;
    p->last_progress = shg_now();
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

int shg_pool_submit(shg_pool *p, void *job)
{
    pthread_mutex_lock(&p->mu);
    if (p->stopping || p->count == p->cap) {
        pthread_mutex_unlock(&p->mu);
        return 0;
    }
    p->ring[(p->head + p->count) % p->cap] = job;
    p->count++;
    pthread_cond_signal(&p->nonempty);
    pthread_mutex_unlock(&p->mu);
    return 1;
}

void shg_pool_stats_get(shg_pool *p, shg_pool_stats *s)
{
    pthread_mutex_lock(&p->mu);
    s->queued = p->count;
    s->running = p->running;
    s->capacity = p->cap;
    s->done = p->done;
    s->last_progress = p->last_progress;
    pthread_mutex_unlock(&p->mu);
}

void shg_pool_stop(shg_pool *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&p->mu);
    p->stopping = 1;
    pthread_cond_broadcast(&p->nonempty);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nworkers; i++)
        pthread_join(p->threads[i], NULL);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->nonempty);
    free(p->ring);
    free(p->threads);
    free(p);
}

int shg_pool_workers(const shg_pool *p)
{
    return p->nworkers;
}
