/* cache.c - the response cache: identical synthesis requests answered with
 * the same bytes (a reference-counted body under a new libmicrohttpd
 * response per hit, so that each carries its own X-Request-Id).  LRU, bounded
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

static void blob_unref(void *cls)
{
    srv_blob *b = cls;
    if (atomic_fetch_sub(&b->refs, 1) == 1) {
        free(b->data);
        free(b);
    }
}

static struct MHD_Response *blob_response(srv_blob *b)
{
    atomic_fetch_add(&b->refs, 1);
    struct MHD_Response *r =
        MHD_create_response_from_buffer_with_free_callback_cls(b->len, b->data, blob_unref, b);
    if (!r)
        blob_unref(b);
    return r;
}

/* A response over data (malloc'd; taken, freed on failure too) whose body
 * can be shared by later responses (*blob); NULL when out of memory. */
struct MHD_Response *srv_blob_response(char *data, size_t len, srv_blob **blob)
{
    *blob = NULL;
    srv_blob *b = malloc(sizeof *b);
    if (!b) {
        free(data);
        return NULL;
    }
    atomic_init(&b->refs, 0);
    b->len = len;
    b->data = data;
    struct MHD_Response *r = blob_response(b); /* frees b and data when it fails */
    if (r)
        *blob = b;
    return r;
}

/* the headers a hit copies: all but the ones of the request that made it */
static enum MHD_Result copy_header(void *cls, enum MHD_ValueKind kind, const char *name,
                                   const char *value)
{
    if (kind == MHD_HEADER_KIND && strcasecmp(name, "X-Request-Id") &&
        strcasecmp(name, "X-Model-Version") && strcasecmp(name, "X-Replica"))
        MHD_add_response_header(cls, name, value);
    return MHD_YES;
}

/* On a hit, a new response over the cached body with the cached headers
 * but the request's own (the caller adds them); NULL on a miss. */
struct MHD_Response *srv_cache_get(cache *c, const char *key, int *frames)
{
    if (c->cap <= 0)
        return NULL;
    uint64_t h = shg_fnv1a64(SHG_FNV1A64_INIT, key, strlen(key));
    struct MHD_Response *r = NULL;
    pthread_mutex_lock(&c->mu);
    for (centry *e = c->head; e; e = e->next)
        if (e->hash == h && !strcmp(e->key, key)) {
            cache_unlink(c, e);
            cache_front(c, e);
            *frames = e->frames;
            /* under the lock: no eviction frees the entry meanwhile */
            r = blob_response(e->blob);
            if (r)
                MHD_get_response_headers(e->resp, copy_header, r);
            break;
        }
    pthread_mutex_unlock(&c->mu);
    return r;
}

/* Keep resp and its body blob (the cache takes over the caller's
 * reference); returns 0 when it did not (no cache, no memory, already
 * there): the caller keeps it. */
int srv_cache_put(cache *c, const char *key, struct MHD_Response *resp, srv_blob *blob, int frames,
                  size_t bytes)
{
    if (!blob)
        return 0;
    if (c->cap <= 0 || bytes > c->cap_bytes / 4)
        return 0;
    centry *e = calloc(1, sizeof *e);
    if (!e || !(e->key = strdup(key))) {
        free(e);
        return 0;
    }
    e->hash = shg_fnv1a64(SHG_FNV1A64_INIT, key, strlen(key));
    e->resp = resp;
    e->blob = blob;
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
