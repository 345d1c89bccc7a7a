/* cache.c - the response cache: identical synthesis requests answered with
 * the same libmicrohttpd response (itself reference-counted).  LRU, bounded
 * by entries and by bytes; one mutex, never held while a response is freed.
 * Keys name the model version, so a swap clears it (srv_swap_model). */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "server_impl.h"

#include "digest.h"

static void cache_unlink(cache *c, centry *e)
{
    if (e->prev)
        e->prev->next = e->next;
    else
        c->head = e->next;
    if (e->next)
        e->next->prev = e->prev;
    else
        c->tail = e->prev;
    e->prev = e->next = NULL;
}

static void cache_front(cache *c, centry *e)
{
    e->next = c->head;
    e->prev = NULL;
    if (c->head)
        c->head->prev = e;
    c->head = e;
    if (!c->tail)
        c->tail = e;
}

/* Free a list of entries linked by next (outside the cache's lock). */
static void free_entries(centry *e)
{
    while (e) {
        centry *n = e->next;
        MHD_destroy_response(e->resp);
        free(e->key);
        free(e);
        e = n;
    }
}

/* On a hit, queue the cached response on conn (under the lock, so that
 * no eviction can free it in between) and return 1. */
int srv_cache_serve(cache *c, const char *key, struct MHD_Connection *conn, int *frames,
                       enum MHD_Result *res)
{
    if (c->cap <= 0)
        return 0;
    uint64_t h = shg_fnv1a64(SHG_FNV1A64_INIT, key, strlen(key));
    int hit = 0;
    pthread_mutex_lock(&c->mu);
    for (centry *e = c->head; e; e = e->next)
        if (e->hash == h && !strcmp(e->key, key)) {
            cache_unlink(c, e);
            cache_front(c, e);
            *frames = e->frames;
            *res = MHD_queue_response(conn, MHD_HTTP_OK, e->resp);
            hit = 1;
            break;
        }
    pthread_mutex_unlock(&c->mu);
    return hit;
}

/* Keep resp (the cache takes over the caller's reference); returns 0 when
 * it did not (no cache, no memory, already there): the caller keeps it. */
int srv_cache_put(cache *c, const char *key, struct MHD_Response *resp, int frames,
                     size_t bytes)
{
    if (c->cap <= 0 || bytes > c->cap_bytes / 4)
        return 0;
    centry *e = calloc(1, sizeof *e);
    if (!e || !(e->key = strdup(key))) {
        free(e);
        return 0;
    }
    e->hash = shg_fnv1a64(SHG_FNV1A64_INIT, key, strlen(key));
    e->resp = resp;
    e->frames = frames;
    e->bytes = bytes;
    pthread_mutex_lock(&c->mu);
    for (centry *o = c->head; o; o = o->next)
        if (o->hash == e->hash && !strcmp(o->key, key)) { /* raced: keep the old */
            pthread_mutex_unlock(&c->mu);
            free(e->key);
            free(e);
            return 0;
        }
    cache_front(c, e);
    c->n++;
    c->bytes += bytes;
    centry *evicted = NULL; /* freed outside the lock */
    while (c->n > c->cap || c->bytes > c->cap_bytes) {
        centry *old = c->tail;
        cache_unlink(c, old);
        c->n--;
        c->bytes -= old->bytes;
        old->next = evicted;
        evicted = old;
    }
    pthread_mutex_unlock(&c->mu);
    free_entries(evicted);
    return 1;
}

void srv_cache_clear(cache *c)
{
    pthread_mutex_lock(&c->mu);
    centry *e = c->head;
    c->head = c->tail = NULL;
    c->n = 0;
    c->bytes = 0;
    pthread_mutex_unlock(&c->mu);
    free_entries(e);
}
