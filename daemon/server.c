/* server.c - HTTP routes, hand-off to the worker pool, model holder, cache
 * (threading rules in server.h). */
#include "server.h"

#include <arpa/inet.h>
#include <errno.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>
#include <math.h>

#include "digest.h"
#include "fileio.h"
#include "store.h"
#include "train.h"
#include "viewer.h"
#include "metrics.h"
#include "model.h"
#include "output.h"
#include "paths.h"
#include "pool.h"
#include "request.h"
#include "synth.h"

/* ---- logging ----------------------------------------------------------- */

static pthread_mutex_t log_mu = PTHREAD_MUTEX_INITIALIZER;

void shg_log(int prio, const char *fmt, ...)
{
    char line[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    pthread_mutex_lock(&log_mu);
    fprintf(stderr, "<%d>%s\n", prio, line);
    fflush(stderr);
    pthread_mutex_unlock(&log_mu);
}

_Static_assert(SHG_REQ_ID_MAX == SHG_ID_MAX, "request and store agree on the id size");

/* ---- reference-counted holders ----------------------------------------- */

typedef struct {
    atomic_int refs;
    shg_model *m;
    char version[17];
    char path[SHG_CFG_STR_MAX];
    double load_seconds, loaded_unix;
    char *info; /* the body of GET /v1/model (without the live fields) */
} modelref;

typedef struct {
    atomic_int refs;
    shg_config c;
} cfgref;

static void model_release(modelref *r)
{
    if (r && atomic_fetch_sub(&r->refs, 1) == 1) {
        shg_model_free(r->m);
        free(r->info);
        free(r);
    }
}

static void cfg_release(cfgref *r)
{
    if (r && atomic_fetch_sub(&r->refs, 1) == 1)
        free(r);
}

/* ---- the response cache ------------------------------------------------ */

typedef struct centry {
    char *key;
    uint64_t hash;
    struct MHD_Response *resp;
    int frames;
    size_t bytes;
    struct centry *prev, *next; /* LRU list, most recent first */
} centry;

/* Bounded twice: entries (cache_entries) and bytes (cache_bytes), so that
 * distinct large requests cannot grow the daemon without limit. */
typedef struct {
    pthread_mutex_t mu;
    int cap, n;
    size_t cap_bytes, bytes;
    centry *head, *tail;
} cache;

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
static int cache_serve(cache *c, const char *key, struct MHD_Connection *conn, int *frames,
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
static int cache_put(cache *c, const char *key, struct MHD_Response *resp, int frames,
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

static void cache_clear(cache *c)
{
    pthread_mutex_lock(&c->mu);
    centry *e = c->head;
    c->head = c->tail = NULL;
    c->n = 0;
    c->bytes = 0;
    pthread_mutex_unlock(&c->mu);
    free_entries(e);
}

/* ---- connection deadlines --------------------------------------------- */

/* Every open connection, so that a request whose head and body are not in
 * after request_timeout_s can be cut, however steadily it trickles (the
 * idle timeout of libmicrohttpd is reset by every byte).  shg_server_sweep
 * shuts the socket down (never closes it: libmicrohttpd owns the fd and
 * cleans up when it sees the end). */
typedef struct conn_track {
    int fd;
    double since; /* the request being received started (about) then */
    int busy;     /* the request is complete: being answered, not cut */
    struct conn_track *prev, *next;
} conn_track;

/* ---- the server -------------------------------------------------------- */

struct shg_server {
    struct MHD_Daemon *mhd;
    shg_pool *pool;
    int workers;
    int port;
    pthread_mutex_t mu; /* guards model, cfg, last_error */
    modelref *model;
    cfgref *cfg;
    char last_error[512];
    unsigned long long reloads_failed;
    pthread_mutex_t conn_mu; /* guards conns */
    conn_track *conns;
    time_t auth_window; /* guarded by mu: the wrong-token limiter */
    int auth_failures;
    atomic_int in_flight;
    atomic_size_t buffered; /* body bytes held by all requests (max_buffered_bytes) */
    atomic_int stopping;
    cache cache;
    shg_store *store;
    char token[512];
    size_t token_len;
    int token_set;
    /* training: one job at a time, the last few kept for GET /v1/train/{id} */
    pthread_mutex_t train_mu;
    struct train_job *jobs[8];
    int njobs;
    struct train_job *active;
    pthread_t train_thread;
    int train_thread_live;
    atomic_int train_cancel;
};

typedef struct train_job {
    char id[40];
    char state[12]; /* queued, running, succeeded, failed */
    char stage[16];
    int iter;
    double ll_per_frame;
    double progress;
    char version[17];
    char error[512];
    double created, started, finished;
    /* options */
    char (*ids)[SHG_REQ_ID_MAX];
    int nids;  /* requested (0: all), each once */
    int nused; /* loaded */
    char questions[SHG_CFG_STR_MAX];
    double mdl;
    shg_server *srv;
} train_job;

typedef struct {
    shg_server *srv;
    struct MHD_Connection *conn;
    int route;
    int is_item;           /* /v1/recordings/{id}, /v1/train/{id} */
    char item[64];
    char method[16];
    char path[128];
    double t0;
    shg_dbuf body;
    int too_large;
    int status;
    int frames;
    int suspended;
    struct MHD_Response *resp; /* built by a worker, queued by the handler */
    int resp_status;
    size_t resp_len;
    modelref *model;
    cfgref *cfg;
    shg_synth_request req;
    char cache_key[512];
    double deadline;
    char cors[256]; /* Access-Control-Allow-Origin value, or "" */
    /* a request refused before its body arrived (401, 403): the answer is
     * sent once the body has been read and thrown away, so that the client,
     * still sending, does not meet a closed connection instead of it */
    int rejected;
    size_t discarded;
    size_t reserved; /* body bytes counted in srv->buffered */
    shg_problem reject;
    const char *reject_hname, *reject_hval;
} reqctx;

typedef struct {
    shg_synth_ws *ws;
    shg_dbuf out;
} workerctx;

static modelref *take_model(shg_server *s)
{
    pthread_mutex_lock(&s->mu);
    modelref *m = s->model;
    if (m)
        atomic_fetch_add(&m->refs, 1);
    pthread_mutex_unlock(&s->mu);
    return m;
}

static cfgref *take_cfg(shg_server *s)
{
    pthread_mutex_lock(&s->mu);
    cfgref *c = s->cfg;
    atomic_fetch_add(&c->refs, 1);
    pthread_mutex_unlock(&s->mu);
    return c;
}

static int route_of(const char *url, int *is_item, char item[64])
{
    static const struct {
        const char *path;
        int route, items;
    } routes[] = {{"/v1/synthesize", SHG_ROUTE_SYNTH, 0},   {"/v1/model", SHG_ROUTE_MODEL, 0},
                  {"/v1/model/rollback", SHG_ROUTE_ROLLBACK, 0},
                  {"/v1/recordings", SHG_ROUTE_RECORDINGS, 1}, {"/v1/train", SHG_ROUTE_TRAIN, 1},
                  {"/healthz", SHG_ROUTE_HEALTHZ, 0},       {"/readyz", SHG_ROUTE_READYZ, 0},
                  {"/metrics", SHG_ROUTE_METRICS, 0},         {"/", SHG_ROUTE_ROOT, 0}};
    *is_item = 0;
    item[0] = '\0';
    for (size_t i = 0; i < sizeof routes / sizeof routes[0]; i++) {
        size_t n = strlen(routes[i].path);
        if (!strcmp(url, routes[i].path))
            return routes[i].route;
        if (routes[i].items && !strncmp(url, routes[i].path, n) && url[n] == '/' && url[n + 1] &&
            !strchr(url + n + 1, '/') && strlen(url + n + 1) < 64) {
            *is_item = 1;
            snprintf(item, 64, "%s", url + n + 1);
            return routes[i].route;
        }
    }
    return SHG_ROUTE_OTHER;
}

static const char *allowed_methods(int route, int is_item)
{
    switch (route) {
    case SHG_ROUTE_SYNTH:
        return "GET, HEAD, POST, OPTIONS";
    case SHG_ROUTE_RECORDINGS:
        return is_item ? "GET, HEAD, DELETE, OPTIONS" : "GET, HEAD, POST, OPTIONS";
    case SHG_ROUTE_TRAIN:
        return is_item ? "GET, HEAD, OPTIONS" : "POST, OPTIONS";
    case SHG_ROUTE_ROLLBACK:
        return "POST, OPTIONS";
    case SHG_ROUTE_MODEL:
    case SHG_ROUTE_HEALTHZ:
    case SHG_ROUTE_READYZ:
    case SHG_ROUTE_METRICS:
    case SHG_ROUTE_ROOT:
        return "GET, HEAD, OPTIONS";
    }
    return NULL;
}

static int method_allowed(int route, int is_item, const char *m)
{
    const char *list = allowed_methods(route, is_item);
    if (!list)
        return 0;
    size_t n = strlen(m);
    for (const char *p = list; *p;) {
        size_t k = strcspn(p, ",");
        if (k == n && !strncmp(p, m, n))
            return 1;
        p += k;
        while (*p == ',' || *p == ' ')
            p++;
    }
    return 0;
}

/* Does this request change state (and so need the bearer token)? */
static int changes_state(int route, int is_item, const char *m)
{
    return (route == SHG_ROUTE_RECORDINGS && ((!is_item && !strcmp(m, "POST")) ||
                                              (is_item && !strcmp(m, "DELETE")))) ||
           (route == SHG_ROUTE_TRAIN && !is_item && !strcmp(m, "POST")) ||
           (route == SHG_ROUTE_ROLLBACK && !strcmp(m, "POST"));
}

/* Constant-time comparison of the presented token with the configured one. */
static int token_ok(const shg_server *s, const char *auth)
{
    if (!auth || strncasecmp(auth, "Bearer ", 7)) /* the scheme is case-insensitive */
        return 0;
    const char *t = auth + 7;
    size_t n = strlen(t);
    unsigned char diff = (unsigned char)(n != s->token_len);
    for (size_t i = 0; i < s->token_len; i++)
        diff |= (unsigned char)(s->token[i] ^ (i < n ? t[i] : 0));
    return diff == 0;
}

/* A wrong token: may it be answered 401 (else 429)?  A one-second window
 * shared by all clients bounds how fast a token can be guessed. */
static int auth_failure_allowed(shg_server *s, int per_s)
{
    time_t now = time(NULL);
    pthread_mutex_lock(&s->mu);
    if (now != s->auth_window) {
        s->auth_window = now;
        s->auth_failures = 0;
    }
    int ok = ++s->auth_failures <= per_s;
    pthread_mutex_unlock(&s->mu);
    return ok;
}

static enum MHD_Result count_content_length(void *cls, enum MHD_ValueKind kind, const char *key,
                                            const char *value)
{
    (void)kind;
    (void)value;
    if (!strcasecmp(key, "Content-Length"))
        (*(int *)cls)++;
    return MHD_YES;
}

/* CORS: the request's Origin if the configuration allows it. */
static void cors_check(reqctx *c, const char *origin)
{
    c->cors[0] = '\0';
    if (!origin || !*origin || !c->cfg->c.cors_origins[0])
        return;
    const char *list = c->cfg->c.cors_origins;
    size_t ol = strlen(origin);
    if (ol >= sizeof c->cors)
        return;
    for (const char *p = list; *p;) {
        while (*p == ' ')
            p++;
        size_t n = strcspn(p, " ");
        if ((n == 1 && *p == '*') || (n == ol && !strncmp(p, origin, n))) {
            /* only printable ASCII is ever echoed */
            for (size_t i = 0; i < ol; i++)
                if ((unsigned char)origin[i] < 0x21 || (unsigned char)origin[i] > 0x7e)
                    return;
            memcpy(c->cors, origin, ol + 1);
            return;
        }
        p += n;
    }
}

static void add_common_headers(reqctx *c, struct MHD_Response *r)
{
    if (c->model)
        MHD_add_response_header(r, "X-Model-Version", c->model->version);
    if (c->cors[0]) {
        MHD_add_response_header(r, "Access-Control-Allow-Origin", c->cors);
        MHD_add_response_header(r, "Access-Control-Expose-Headers",
                                "X-Model-Version, Location, Retry-After");
        MHD_add_response_header(r, "Vary", "Origin");
    }
}

/* Queue a response made of data (copied unless must_free: then owned). */
static enum MHD_Result respond(reqctx *c, int status, const char *ctype, void *data, size_t len,
                               int must_free, const char *hname, const char *hval)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(
        len, data, must_free ? MHD_RESPMEM_MUST_FREE : MHD_RESPMEM_MUST_COPY);
    if (!r) {
        if (must_free)
            free(data);
        return MHD_NO;
    }
    if (ctype)
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, ctype);
    if (hname)
        MHD_add_response_header(r, hname, hval);
    add_common_headers(c, r);
    c->status = status;
    enum MHD_Result ret = MHD_queue_response(c->conn, (unsigned)status, r);
    MHD_destroy_response(r);
    return ret;
}

static enum MHD_Result respond_text(reqctx *c, int status, const char *ctype, const char *text)
{
    return respond(c, status, ctype, (void *)text, strlen(text), 0, NULL, NULL);
}

static struct MHD_Response *problem_response(const shg_problem *p)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    shg_problem_write(p, &b);
    size_t len;
    char *data = shg_dbuf_take(&b, &len);
    struct MHD_Response *r = MHD_create_response_from_buffer(len, data, MHD_RESPMEM_MUST_FREE);
    if (!r) {
        free(data);
        return NULL;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/problem+json");
    return r;
}

static enum MHD_Result respond_problem(reqctx *c, const shg_problem *p, const char *hname,
                                       const char *hval)
{
    struct MHD_Response *r = problem_response(p);
    if (!r)
        return MHD_NO;
    if (hname)
        MHD_add_response_header(r, hname, hval);
    add_common_headers(c, r);
    c->status = p->status;
    enum MHD_Result ret = MHD_queue_response(c->conn, (unsigned)p->status, r);
    MHD_destroy_response(r);
    return ret;
}

static enum MHD_Result overloaded(reqctx *c, const char *why)
{
    shg_problem p;
    char ra[16];
    snprintf(ra, sizeof ra, "%d", c->cfg->c.retry_after_s);
    shg_problem_set(&p, 503, "overloaded", "The server is busy", "", "%s; retry after %s s", why,
                    ra);
    return respond_problem(c, &p, MHD_HTTP_HEADER_RETRY_AFTER, ra);
}

/* 507: the state directory's disk is full; nothing was written. */
static enum MHD_Result insufficient_storage(reqctx *c, const char *what)
{
    shg_problem p;
    shg_problem_set(&p, 507, "insufficient-storage", "The server's disk is full", "",
                    "%s: the disk of the server's state directory is full; nothing was "
                    "changed. Free space there (or delete recordings), then retry",
                    what);
    return respond_problem(c, &p, NULL, NULL);
}

/* ---- synthesis on a worker --------------------------------------------- */

static void *worker_init(int i)
{
    (void)i;
    workerctx *w = calloc(1, sizeof *w);
    if (!w || shg_synth_ws_new(&w->ws)) {
        free(w);
        return NULL;
    }
    return w;
}

static void worker_fini(void *p)
{
    workerctx *w = p;
    if (!w)
        return;
    shg_synth_ws_free(w->ws);
    free(w);
}

static void job_problem(reqctx *c, int status, const char *type, const char *title,
                        const char *detail)
{
    shg_problem p;
    shg_problem_set(&p, status, type, title, "", "%s", detail);
    c->resp = problem_response(&p);
    c->resp_status = status;
    if (c->resp && status == 503) {
        char ra[16];
        snprintf(ra, sizeof ra, "%d", c->cfg->c.retry_after_s);
        MHD_add_response_header(c->resp, MHD_HTTP_HEADER_RETRY_AFTER, ra);
    }
}

static void run_job(void *job, void *wctx)
{
    reqctx *c = job;
    workerctx *w = wctx;
    if (!w) {
        job_problem(c, 503, "overloaded", "The server is busy", "worker unavailable; retry");
    } else if (shg_now() > c->deadline) {
        job_problem(c, 503, "timeout", "The request waited too long",
                    "the request waited longer than the server's job_timeout_ms for a worker; "
                    "retry later");
    } else {
        shg_err e;
        shg_err_clear(&e);
        shg_synth_result *r = NULL;
        shg_status st =
            shg_synthesize(c->model->m, c->req.labels, c->req.n, &c->req.opts, w->ws, &r, &e);
        if (st == SHG_ENOTFOUND)
            job_problem(c, 422, "unknown-label", "Unknown label", e.msg);
        else if (st == SHG_ELIMIT)
            job_problem(c, 413, "too-many-frames", "The result would be too long", e.msg);
        else if (st == SHG_ENOMEM)
            job_problem(c, 503, "overloaded", "The server is out of memory", "retry later");
        else if (st)
            job_problem(c, 422, "invalid-request", "The request cannot be synthesised", e.msg);
        else {
            shg_dbuf_init(&w->out, (size_t)2 << 30);
            if (shg_result_write(r, c->model->version, c->req.format, c->req.precision, &w->out)) {
                shg_dbuf_free(&w->out);
                job_problem(c, 503, "overloaded", "The response cannot be built",
                            "the response is too large or memory ran out");
            } else {
                size_t len;
                char *data = shg_dbuf_take(&w->out, &len);
                c->resp = MHD_create_response_from_buffer(len, data, MHD_RESPMEM_MUST_FREE);
                c->resp_len = len;
                if (!c->resp) {
                    free(data);
                } else {
                    MHD_add_response_header(c->resp, MHD_HTTP_HEADER_CONTENT_TYPE,
                                            shg_format_mime(c->req.format));
                    c->resp_status = 200;
                    c->frames = r->nframes;
                }
            }
        }
        shg_synth_result_free(r);
    }
    MHD_resume_connection(c->conn);
}

/* ---- routes ------------------------------------------------------------ */

static void gauges(shg_server *s, const modelref *m, shg_gauges *g)
{
    shg_pool_stats ps;
    shg_pool_stats_get(s->pool, &ps);
    g->queue_depth = (int)ps.queued;
    g->queue_capacity = (int)ps.capacity;
    g->in_flight = atomic_load(&s->in_flight);
    g->workers = s->workers;
    g->model_version = m ? m->version : "";
    g->model_load_seconds = m ? m->load_seconds : 0;
    g->model_loaded_unix = m ? m->loaded_unix : 0;
    g->reloads_failed = s->reloads_failed;
}

static enum MHD_Result route_get(reqctx *c)
{
    shg_server *s = c->srv;
    switch (c->route) {
    case SHG_ROUTE_ROOT: {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 20);
        shg_viewer_page(&b);
        if (b.status) {
            shg_dbuf_free(&b);
            return overloaded(c, "the page could not be built");
        }
        size_t len;
        char *d = shg_dbuf_take(&b, &len);
        return respond(c, 200, "text/html; charset=utf-8", d, len, 1, NULL, NULL);
    }
    case SHG_ROUTE_HEALTHZ:
        return respond_text(c, 200, "application/json", "{\"status\":\"ok\"}\n");
    case SHG_ROUTE_READYZ: {
        shg_pool_stats ps;
        shg_pool_stats_get(s->pool, &ps);
        if (!c->model)
            return respond_text(c, 503, "application/json",
                                "{\"ready\":false,\"reason\":\"no model loaded\"}\n");
        if (ps.queued >= ps.capacity)
            return respond_text(c, 503, "application/json",
                                "{\"ready\":false,\"reason\":\"the synthesis queue is full\"}\n");
        return respond_text(c, 200, "application/json", "{\"ready\":true}\n");
    }
    case SHG_ROUTE_METRICS: {
        shg_gauges g;
        gauges(s, c->model, &g);
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 22);
        shg_metrics_write(&g, &b);
        size_t len;
        char *d = shg_dbuf_take(&b, &len);
        return respond(c, 200, "text/plain; version=0.0.4", d, len, 1, NULL, NULL);
    }
    case SHG_ROUTE_MODEL: {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 24);
        char err[600];
        pthread_mutex_lock(&s->mu);
        snprintf(err, sizeof err, "%s", s->last_error);
        pthread_mutex_unlock(&s->mu);
        const modelref *m = c->model;
        shg_dbuf_printf(&b, "{\"version\":\"%s\",\"path\":", m ? m->version : "");
        shg_json_put_safe_string(&b, m ? m->path : "");
        shg_dbuf_printf(&b, ",\"load_seconds\":%.6f,\"loaded_at_unix\":%.3f,\"last_reload_error\":",
                        m ? m->load_seconds : 0, m ? m->loaded_unix : 0);
        if (err[0])
            shg_json_put_safe_string(&b, err);
        else
            shg_dbuf_puts(&b, "null");
        char prev[1400];
        shg_dbuf_puts(&b, ",\"previous\":");
        if (s->store && shg_store_previous(s->store, prev, sizeof prev))
            shg_json_put_safe_string(&b, prev);
        else
            shg_dbuf_puts(&b, "null");
        shg_dbuf_printf(&b, ",\"model\":%s}\n", m && m->info ? m->info : "null");
        size_t len;
        char *d = shg_dbuf_take(&b, &len);
        return respond(c, 200, "application/json", d, len, 1, NULL, NULL);
    }
    }
    return MHD_NO;
}

static void make_cache_key(reqctx *c)
{
    shg_dbuf k;
    shg_dbuf_init(&k, sizeof c->cache_key - 1);
    shg_dbuf_printf(&k, "%s|%d|%d|%.17g|%d|%.17g|", c->model->version, (int)c->req.format,
                    c->req.precision, c->req.opts.speed, c->req.opts.gv, c->req.opts.gv_weight);
    for (int i = 0; i < c->req.n; i++)
        shg_dbuf_printf(&k, "%s:%.17g ", c->req.labels[i].label, c->req.labels[i].seconds);
    c->cache_key[0] = '\0';
    if (!k.status && k.len < sizeof c->cache_key)
        memcpy(c->cache_key, k.data, k.len + 1);
    shg_dbuf_free(&k);
}

static enum MHD_Result route_synth(reqctx *c, const char *ctype, const char *accept)
{
    shg_server *s = c->srv;
    if (!c->model) {
        shg_problem p;
        shg_problem_set(&p, 503, "no-model", "No model is loaded", "",
                        "the server has no model to synthesise with; train one or fix the "
                        "'model' key and reload");
        return respond_problem(c, &p, NULL, NULL);
    }
    const shg_config *cfg = &c->cfg->c;
    shg_request_limits lim = {cfg->max_labels, cfg->max_label_seconds, cfg->max_frames,
                              cfg->precision};
    shg_problem p;
    int rc;
    if (!strcmp(c->method, "GET") || !strcmp(c->method, "HEAD")) {
        struct MHD_Connection *k = c->conn;
        rc = shg_request_parse_query(
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "labels"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "speed"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "gv"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "format"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "precision"), accept, &lim,
            c->model->m, &c->req, &p);
    } else {
        rc = shg_request_parse_synth(c->body.data ? c->body.data : "", c->body.len, ctype, accept,
                                     &lim, c->model->m, &c->req, &p);
    }
    if (rc)
        return respond_problem(c, &p, NULL, NULL);
    make_cache_key(c);
    int frames = 0;
    enum MHD_Result res = MHD_NO;
    if (!c->cors[0] && c->cache_key[0] && cache_serve(&s->cache, c->cache_key, c->conn, &frames, &res)) {
        shg_metrics_cache(1);
        c->status = 200;
        c->frames = frames;
        return res;
    }
    if (s->cache.cap > 0)
        shg_metrics_cache(0);
    c->deadline = c->t0 + cfg->job_timeout_ms / 1000.0;
    c->suspended = 1;
    MHD_suspend_connection(c->conn);
    if (shg_pool_submit(s->pool, c) != 0) {
        MHD_resume_connection(c->conn);
        c->suspended = 0;
        return overloaded(c, "the synthesis queue is full");
    }
    return MHD_YES;
}


/* ---- the model in use: swap, and which file is current ----------------- */

static shg_status load_model(const char *path, modelref **out, shg_err *err);

/* Put a new model in service; the old one lives on for its requests. */
static void swap_model(shg_server *s, modelref *nm)
{
    pthread_mutex_lock(&s->mu);
    modelref *om = s->model;
    s->model = nm;
    s->last_error[0] = '\0';
    pthread_mutex_unlock(&s->mu);
    model_release(om);
    cache_clear(&s->cache);
    sd_notifyf(0, "STATUS=serving model %s", nm->version);
}

/* The model file to serve: a trained current one, else the configured
 * one (the shipped default when the key is empty). */
static shg_status model_source(shg_server *s, const shg_config *cfg, char *path, size_t cap,
                               shg_err *err)
{
    if (s->store && shg_store_current(s->store, path, cap))
        return SHG_OK;
    return shg_paths_model(cfg->model, path, cap, err);
}

static shg_status read_token(const shg_config *cfg, char *tok, size_t cap, size_t *len, int *set,
                             shg_err *err)
{
    *set = 0;
    *len = 0;
    if (!cfg->token_file[0])
        return SHG_OK;
    char *data = NULL;
    size_t n = 0;
    shg_status st = shg_file_read(cfg->token_file, cap - 1, &data, &n, err);
    if (st) {
        shg_err_prefix(err, "token_file");
        return st;
    }
    while (n && (data[n - 1] == '\n' || data[n - 1] == '\r' || data[n - 1] == ' '))
        n--;
    if (n < 16) {
        free(data);
        return shg_errf(err, SHG_EINVAL, "token_file %s: the token needs at least 16 characters",
                        cfg->token_file);
    }
    memcpy(tok, data, n);
    tok[n] = '\0';
    free(data);
    *len = n;
    *set = 1;
    return SHG_OK;
}

/* ---- recordings ---------------------------------------------------------- */

static enum MHD_Result respond_json_owned(reqctx *c, int status, shg_dbuf *b, const char *hname,
                                          const char *hval)
{
    if (b->status) {
        shg_dbuf_free(b);
        return overloaded(c, "the response could not be built");
    }
    size_t len;
    char *d = shg_dbuf_take(b, &len);
    return respond(c, status, "application/json", d, len, 1, hname, hval);
}

/* 404 for /v1/recordings/{id} when the store has no such id. */
static enum MHD_Result no_such_recording(reqctx *c)
{
    shg_problem p;
    shg_problem_set(&p, 404, "not-found", "No such recording", "", "no recording '%s'",
                    c->path + strlen("/v1/recordings/"));
    return respond_problem(c, &p, NULL, NULL);
}

static enum MHD_Result route_recordings(reqctx *c, const char *ctype)
{
    shg_server *s = c->srv;
    shg_problem p;
    shg_err e;
    shg_err_clear(&e);
    if (c->is_item) {
        if (!strcmp(c->method, "DELETE")) {
            shg_status st = shg_store_delete(s->store, c->item, &e);
            if (st == SHG_ENOTFOUND)
                return no_such_recording(c);
            if (st)
                return overloaded(c, "the recording could not be deleted");
            return respond(c, 204, NULL, NULL, 0, 0, NULL, NULL);
        }
        char *data = NULL;
        size_t len = 0;
        shg_status st = shg_store_get(s->store, c->item, &data, &len, &e);
        if (st == SHG_ENOTFOUND)
            return no_such_recording(c);
        if (st)
            return overloaded(c, "the recording could not be read");
        return respond(c, 200, "application/json", data, len, 1, NULL, NULL);
    }
    if (!strcmp(c->method, "GET") || !strcmp(c->method, "HEAD")) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 26);
        shg_store_list(s->store, &b);
        return respond_json_owned(c, 200, &b, NULL, NULL);
    }
    /* POST: validate fully, store atomically */
    if (!shg_content_type_json(ctype)) {
        shg_problem_set(&p, 415, "unsupported-media-type", "The body must be JSON", "",
                        "send the recording as JSON (docs/corpus-format.md) with 'Content-Type: "
                        "application/json'");
        return respond_problem(c, &p, NULL, NULL);
    }
    shg_rec_limits lim = {SHG_DEFAULT_MAX_FRAMES, SHG_DEFAULT_MAX_SEGMENTS};
    shg_recording *r = NULL;
    shg_status st = shg_recording_parse(c->body.data ? c->body.data : "", c->body.len, &lim, &r, &e);
    if (st) {
        char d[520];
        size_t k = 0;
        for (const char *q = e.msg; *q && k + 1 < sizeof d; q++)
            d[k++] = ((unsigned char)*q >= 0x20 && (unsigned char)*q < 0x7f) ? *q : '?';
        d[k] = '\0';
        if (st == SHG_EPARSE)
            shg_problem_set(&p, 400, "invalid-json", "The body is not valid JSON", "", "%s", d);
        else if (st == SHG_ELIMIT)
            shg_problem_set(&p, 413, "recording-too-large", "The recording is too large",
                            e.pointer, "%s", d);
        else
            shg_problem_set(&p, 422, "invalid-recording", "The recording is not valid", e.pointer,
                            "%s", d);
        return respond_problem(c, &p, NULL, NULL);
    }
    if (r->nseg == 0) {
        shg_recording_free(r);
        shg_problem_set(&p, 422, "invalid-recording", "The recording is not valid", "/labels",
                        "a corpus recording needs labels");
        return respond_problem(c, &p, NULL, NULL);
    }
    char id[SHG_ID_MAX], loc[96];
    size_t size = 0;
    st = shg_store_add(s->store, r, id, &size, &e);
    if (st) {
        shg_recording_free(r);
        if (st == SHG_EINVAL) {
            shg_problem_set(&p, 422, "invalid-recording", "The recording does not fit the corpus",
                            "/fps", "%s", e.msg);
            return respond_problem(c, &p, NULL, NULL);
        }
        shg_log(3, "cannot store a recording: %s", e.msg);
        if (st == SHG_ENOSPC)
            return insufficient_storage(c, "the recording was not stored");
        return overloaded(c, "the recording could not be stored");
    }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_printf(&b, "{\"id\":\"%s\",\"frames\":%d,\"seconds\":%.3f,\"segments\":%d,\"size\":%zu}\n",
                    id, r->nframes, r->nframes / r->fps, r->nseg, size);
    shg_recording_free(r);
    snprintf(loc, sizeof loc, "/v1/recordings/%s", id);
    return respond_json_owned(c, 201, &b, MHD_HTTP_HEADER_LOCATION, loc);
}

/* ---- training -------------------------------------------------------------- */

static const char *const stage_order[] = {"mono-init",     "mono-kmeans",  "mono-bw",
                                          "mono-embedded", "tri-embedded", "cluster",
                                          "tied-embedded"};

static void job_json(const train_job *j, shg_dbuf *b)
{
    shg_dbuf_printf(b, "{\"id\":\"%s\",\"state\":\"%s\",\"stage\":\"%s\",\"iteration\":%d,"
                       "\"progress\":%.3f,",
                    j->id, j->state, j->stage, j->iter, j->progress);
    if (isfinite(j->ll_per_frame))
        shg_dbuf_printf(b, "\"log_likelihood_per_frame\":%.6f,", j->ll_per_frame);
    shg_dbuf_printf(b, "\"model_version\":%s%s%s,\"error\":", j->version[0] ? "\"" : "",
                    j->version[0] ? j->version : "null", j->version[0] ? "\"" : "");
    if (j->error[0])
        shg_json_put_safe_string(b, j->error);
    else
        shg_dbuf_puts(b, "null");
    shg_dbuf_printf(b, ",\"recordings\":%d,\"mdl\":%g,\"questions\":", j->nused ? j->nused : j->nids,
                    j->mdl);
    shg_json_put_safe_string(b, j->questions);
    shg_dbuf_printf(b, ",\"created_unix\":%.3f,\"started_unix\":%.3f,\"finished_unix\":%.3f}\n",
                    j->created, j->started, j->finished);
}

static void train_progress(void *ctx, const char *stage, int iter, double llpf)
{
    train_job *j = ctx;
    shg_server *s = j->srv;
    pthread_mutex_lock(&s->train_mu);
    snprintf(j->stage, sizeof j->stage, "%s", stage);
    j->iter = iter;
    if (isfinite(llpf))
        j->ll_per_frame = llpf;
    for (int k = 0; k < 7; k++)
        if (!strcmp(stage, stage_order[k]))
            j->progress = (k + 0.5) / 7.0;
    pthread_mutex_unlock(&s->train_mu);
}

static void job_finish(shg_server *s, train_job *j, const char *version, const char *error)
{
    pthread_mutex_lock(&s->train_mu);
    snprintf(j->state, sizeof j->state, "%s", error ? "failed" : "succeeded");
    if (version)
        snprintf(j->version, sizeof j->version, "%s", version);
    if (error)
        snprintf(j->error, sizeof j->error, "%s", error);
    else
        j->progress = 1.0;
    j->finished = (double)time(NULL);
    s->active = NULL;
    pthread_mutex_unlock(&s->train_mu);
}

/* The default question directory: the configured one, ./config in a source
 * tree, else the installed copy. */
static void questions_dir(shg_server *s, const shg_config *cfg, const char *name, char *dir,
                          size_t cap)
{
    dir[0] = '\0';
    if (name[0] && strcmp(name, "default"))
        snprintf(dir, cap, "%.1000s/questions/%.63s", shg_store_dir(s->store), name);
    else if (cfg->questions_dir[0])
        snprintf(dir, cap, "%s", cfg->questions_dir);
}

/* Copy msg with every absolute path cut to its last component
 * ("/var/lib/shigusa/corpus/x.json" -> ".../x.json"). */
static void scrub_paths(const char *msg, char *out, size_t cap)
{
    size_t k = 0;
    for (const char *p = msg; *p && k + 1 < cap;) {
        if (*p == '/' && (p == msg || p[-1] == ' ' || p[-1] == '\'' || p[-1] == '(')) {
            const char *end = p + strcspn(p, " ':,;)");
            const char *last = p;
            for (const char *q = p; q < end; q++)
                if (*q == '/')
                    last = q + 1;
            k += (size_t)snprintf(out + k, cap - k, ".../%.*s", (int)(end - last), last);
            if (k >= cap)
                k = cap - 1;
            p = end;
        } else {
            out[k++] = *p++;
        }
    }
    out[k] = '\0';
}

static void *train_main(void *arg)
{
    train_job *j = arg;
    shg_server *s = j->srv;
    cfgref *cfg = take_cfg(s);
    /* lower priority than the synthesis workers (this thread only) */
    setpriority(PRIO_PROCESS, (id_t)syscall(SYS_gettid), cfg->c.train_nice);
    pthread_mutex_lock(&s->train_mu);
    snprintf(j->state, sizeof j->state, "running");
    j->started = (double)time(NULL);
    pthread_mutex_unlock(&s->train_mu);
    shg_err e;
    shg_err_clear(&e);
    shg_recording **recs = NULL;
    int n = 0;
    shg_qset *qs[SHG_NSTREAM + 1] = {0};
    shg_model *m = NULL;
    modelref *nm = NULL;
    char qdir[1200], path[1400] = "", wd[1300], wa[1300];
    const char **ids = NULL;
    if (j->nids > 0 && !(ids = calloc((size_t)j->nids, sizeof *ids))) {
        shg_errf(&e, SHG_ENOMEM, "out of memory");
        goto fail;
    }
    for (int i = 0; i < j->nids; i++)
        ids[i] = j->ids[i];
    if (shg_store_load(s->store, ids, j->nids, &s->train_cancel, &recs, &n, &e))
        goto fail;
    pthread_mutex_lock(&s->train_mu);
    j->nused = n;
    pthread_mutex_unlock(&s->train_mu);
    char qwant[1200];
    questions_dir(s, &cfg->c, j->questions, qwant, sizeof qwant);
    shg_train_opts o;
    shg_train_default_opts(&o);
    if (shg_paths_training(NULL, qwant, qdir, sizeof qdir, wd, wa, sizeof wd, &e) ||
        shg_train_load_questions(qdir, qs, &e) || shg_windows_load(&o.win, wd, wa, &e))
        goto fail;
    for (int k = 0; k <= SHG_NSTREAM; k++)
        o.qs[k] = qs[k];
    o.mdl_alpha = j->mdl;
    o.progress = train_progress;
    o.progress_ctx = j;
    o.cancel = &s->train_cancel;
    o.corpus_name = "api";
    if (shg_train(recs, n, &o, &m, NULL, &e))
        goto fail;
    /* write it, load it back from disk (the file is what restarts will
     * serve), make it current on disk, then in memory */
    if (shg_store_save_model(s->store, m, path, sizeof path, &e) || load_model(path, &nm, &e))
        goto fail;
    /* the first trained model: keep the one served until now (the
     * configured file) in the store too, so that rollback can return to it */
    char cur[1400];
    if (!shg_store_current(s->store, cur, sizeof cur)) {
        modelref *om = take_model(s);
        char opath[1400];
        shg_status ost = om ? shg_store_save_model(s->store, om->m, opath, sizeof opath, &e)
                            : SHG_EINVAL;
        if (!ost)
            ost = shg_store_set_current(s->store, opath, &e);
        model_release(om);
        if (ost)
            goto fail;
    }
    if (shg_store_set_current(s->store, path, &e))
        goto fail;
    path[0] = '\0'; /* current now: never removed below */
    char version[17];
    snprintf(version, sizeof version, "%s", nm->version);
    swap_model(s, nm);
    nm = NULL;
    int pruned = shg_store_prune(s->store, cfg->c.keep_models);
    shg_log(6, "training %s: serving the new model %s%s", j->id, version,
            pruned > 0 ? " (older models deleted)" : "");
    job_finish(s, j, version, NULL);
    goto out;
fail:
    shg_log(4, "training %s failed, the served model is unchanged: %s", j->id, e.msg);
    if (path[0]) /* written but never made current: no orphan stays behind */
        unlink(path);
    {
        /* GET /v1/train/ID needs no token: no server paths in what it shows */
        char shown[512];
        scrub_paths(e.msg[0] ? e.msg : "training failed", shown, sizeof shown);
        job_finish(s, j, NULL, shown);
    }
out:
    model_release(nm);
    shg_model_free(m);
    for (int k = 0; k <= SHG_NSTREAM; k++)
        shg_qset_free(qs[k]);
    for (int i = 0; i < n; i++)
        shg_recording_free(recs[i]);
    free(recs);
    free(ids);
    cfg_release(cfg);
    return NULL;
}

static void job_free(train_job *j)
{
    if (j) {
        free(j->ids);
        free(j);
    }
}

static enum MHD_Result route_train(reqctx *c)
{
    shg_server *s = c->srv;
    shg_problem p;
    if (c->is_item) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 20);
        int found = 0;
        pthread_mutex_lock(&s->train_mu);
        for (int i = 0; i < s->njobs; i++)
            if (!strcmp(s->jobs[i]->id, c->item)) {
                job_json(s->jobs[i], &b);
                found = 1;
            }
        pthread_mutex_unlock(&s->train_mu);
        if (!found) {
            shg_dbuf_free(&b);
            shg_problem_set(&p, 404, "not-found", "No such training job", "",
                            "no training job with this id (the last 8 are kept)");
            return respond_problem(c, &p, NULL, NULL);
        }
        return respond_json_owned(c, 200, &b, NULL, NULL);
    }
    /* options: {"recordings": [ids], "questions": "default" | NAME, "mdl": number},
     * parsed and validated in proto/; the ids must exist now, not only when
     * the job runs */
    shg_train_request tq;
    if (shg_request_parse_train(c->body.data, c->body.len, &tq, &p))
        return respond_problem(c, &p, NULL, NULL);
    for (int i = 0; i < tq.nids; i++)
        if (!shg_store_has(s->store, tq.ids[i])) {
            shg_problem_set(&p, 422, "invalid-field", "A field has the wrong type or value", "",
                            "no recording '%s' in the corpus", tq.ids[i]);
            snprintf(p.pointer, sizeof p.pointer, "/recordings/%d", tq.index[i]);
            shg_train_request_free(&tq);
            return respond_problem(c, &p, NULL, NULL);
        }
    train_job *j = calloc(1, sizeof *j);
    if (!j) {
        shg_train_request_free(&tq);
        return overloaded(c, "out of memory");
    }
    j->srv = s;
    j->mdl = tq.mdl;
    j->ll_per_frame = NAN;
    snprintf(j->questions, sizeof j->questions, "%s", tq.questions);
    j->ids = tq.ids; /* taken over */
    j->nids = tq.nids;
    free(tq.index);
    /* the recordings must exist now, not only when the job runs */
    if (shg_store_count(s->store) == 0) {
        job_free(j);
        shg_problem_set(&p, 409, "empty-corpus", "The corpus is empty", "",
                        "upload recordings with POST /v1/recordings before training");
        return respond_problem(c, &p, NULL, NULL);
    }
    pthread_mutex_lock(&s->train_mu);
    if (s->active) {
        char loc[80];
        snprintf(loc, sizeof loc, "/v1/train/%s", s->active->id);
        pthread_mutex_unlock(&s->train_mu);
        job_free(j);
        shg_problem_set(&p, 409, "training-in-progress", "A training job is running", "",
                        "training job %s is still running; wait for it (GET %s)",
                        loc + strlen("/v1/train/"), loc);
        return respond_problem(c, &p, MHD_HTTP_HEADER_LOCATION, loc);
    }
    static atomic_int seq;
    snprintf(j->id, sizeof j->id, "train-%lld-%d", (long long)time(NULL), atomic_fetch_add(&seq, 1));
    snprintf(j->state, sizeof j->state, "queued");
    snprintf(j->stage, sizeof j->stage, "queued");
    j->created = (double)time(NULL);
    /* the previous thread has finished (active is NULL): join it */
    if (s->train_thread_live) {
        pthread_join(s->train_thread, NULL);
        s->train_thread_live = 0;
    }
    if (s->njobs == 8) {
        job_free(s->jobs[0]);
        memmove(s->jobs, s->jobs + 1, 7 * sizeof s->jobs[0]);
        s->njobs--;
    }
    s->jobs[s->njobs++] = j;
    s->active = j;
    int rc = pthread_create(&s->train_thread, NULL, train_main, j);
    if (rc) {
        s->active = NULL;
        snprintf(j->state, sizeof j->state, "failed");
        snprintf(j->error, sizeof j->error, "cannot start the training thread");
    } else {
        s->train_thread_live = 1;
    }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    job_json(j, &b);
    char loc[80];
    snprintf(loc, sizeof loc, "/v1/train/%s", j->id);
    pthread_mutex_unlock(&s->train_mu);
    if (rc)
        return overloaded(c, "cannot start the training thread");
    return respond_json_owned(c, 202, &b, MHD_HTTP_HEADER_LOCATION, loc);
}

static enum MHD_Result route_rollback(reqctx *c)
{
    shg_server *s = c->srv;
    shg_problem p;
    shg_err e;
    shg_err_clear(&e);
    char prev[1400];
    if (!shg_store_previous(s->store, prev, sizeof prev)) {
        shg_problem_set(&p, 409, "no-previous-model", "There is no previous model", "",
                        "rollback needs a model trained before the current one");
        return respond_problem(c, &p, NULL, NULL);
    }
    modelref *nm = NULL;
    if (load_model(prev, &nm, &e)) {
        shg_problem_set(&p, 409, "no-previous-model", "The previous model cannot be loaded", "",
                        "the previous model is unusable: %.300s", e.msg);
        return respond_problem(c, &p, NULL, NULL);
    }
    if (shg_store_rollback(s->store, &e)) {
        model_release(nm);
        return overloaded(c, "the rollback could not be recorded");
    }
    char v[17];
    snprintf(v, sizeof v, "%s", nm->version);
    swap_model(s, nm);
    shg_log(6, "rollback: serving model %s", v);
    shg_dbuf b;
    shg_dbuf_init(&b, 4096);
    shg_dbuf_printf(&b, "{\"version\":\"%s\"}\n", v);
    return respond_json_owned(c, 200, &b, NULL, NULL);
}

/* Reserve n more body bytes against max_buffered_bytes; 0 when over. */
static int reserve_body(reqctx *c, size_t n)
{
    size_t cap = (size_t)c->cfg->c.max_buffered_bytes;
    size_t was = atomic_fetch_add(&c->srv->buffered, n);
    if (was + n > cap) {
        atomic_fetch_sub(&c->srv->buffered, n);
        return 0;
    }
    c->reserved += n;
    return 1;
}

static enum MHD_Result respond_too_large(reqctx *c)
{
    if (c->status) /* already answered while the body arrived */
        return MHD_YES;
    shg_problem p;
    shg_problem_set(&p, 413, "body-too-large", "The body is too large", "",
                    "the body may be at most %zu bytes (the server's %s)", c->body.cap,
                    c->route == SHG_ROUTE_RECORDINGS ? "max_upload_bytes" : "max_body_bytes");
    return respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
}

static void notify_connection(void *cls, struct MHD_Connection *conn, void **socket_context,
                              enum MHD_ConnectionNotificationCode code)
{
    shg_server *s = cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        conn_track *t = calloc(1, sizeof *t);
        const union MHD_ConnectionInfo *ci =
            MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (!t || !ci) {
            free(t);
            return;
        }
        t->fd = ci->connect_fd;
        t->since = shg_now();
        pthread_mutex_lock(&s->conn_mu);
        t->next = s->conns;
        if (s->conns)
            s->conns->prev = t;
        s->conns = t;
        pthread_mutex_unlock(&s->conn_mu);
        *socket_context = t;
    } else if (code == MHD_CONNECTION_NOTIFY_CLOSED && *socket_context) {
        conn_track *t = *socket_context;
        pthread_mutex_lock(&s->conn_mu);
        if (t->prev)
            t->prev->next = t->next;
        else
            s->conns = t->next;
        if (t->next)
            t->next->prev = t->prev;
        pthread_mutex_unlock(&s->conn_mu);
        free(t);
        *socket_context = NULL;
    }
}

static conn_track *track_of(struct MHD_Connection *conn)
{
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(conn, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return ci ? ci->socket_context : NULL;
}

/* The request on conn is complete (busy) or done (the next one starts). */
static void track_mark(shg_server *s, struct MHD_Connection *conn, int busy)
{
    conn_track *t = track_of(conn);
    if (!t)
        return;
    pthread_mutex_lock(&s->conn_mu);
    t->busy = busy;
    if (!busy)
        t->since = shg_now();
    pthread_mutex_unlock(&s->conn_mu);
}

int shg_server_sweep(shg_server *s)
{
    pthread_mutex_lock(&s->mu);
    double limit = s->cfg->c.request_timeout_s;
    pthread_mutex_unlock(&s->mu);
    double now = shg_now();
    int cut = 0;
    pthread_mutex_lock(&s->conn_mu);
    for (conn_track *t = s->conns; t; t = t->next)
        if (!t->busy && now - t->since > limit && t->fd >= 0) {
            shutdown(t->fd, SHUT_RDWR);
            t->fd = -1; /* once */
            cut++;
        }
    pthread_mutex_unlock(&s->conn_mu);
    if (cut)
        shg_metrics_timeouts(cut);
    return cut;
}

/* Does a request body follow the head (a length above 0, or chunked)? */
static int body_follows(struct MHD_Connection *conn)
{
    const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
    const char *te = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Transfer-Encoding");
    return (cl && strtoull(cl, NULL, 10) > 0) || (te && *te);
}

static int expects_continue(struct MHD_Connection *conn)
{
    const char *ex = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Expect");
    return ex && !strcasecmp(ex, "100-continue");
}

static enum MHD_Result handler(void *cls, struct MHD_Connection *conn, const char *url,
                               const char *method, const char *version, const char *upload,
                               size_t *upload_size, void **con_cls)
{
    (void)version;
    shg_server *s = cls;
    reqctx *c = *con_cls;
    if (!c) {
        c = calloc(1, sizeof *c);
        if (!c)
            return MHD_NO;
        *con_cls = c;
        atomic_fetch_add(&s->in_flight, 1);
        c->srv = s;
        c->conn = conn;
        c->t0 = shg_now();
        snprintf(c->method, sizeof c->method, "%s", method);
        /* the path is logged: keep printable ASCII only */
        size_t k = 0;
        for (const char *q = url; *q && k + 1 < sizeof c->path; q++)
            c->path[k++] = ((unsigned char)*q > 0x20 && (unsigned char)*q < 0x7f) ? *q : '?';
        c->path[k] = '\0';
        c->route = route_of(url, &c->is_item, c->item);
        c->model = take_model(s);
        c->cfg = take_cfg(s);
        shg_dbuf_init(&c->body, (size_t)c->cfg->c.max_body_bytes);
        cors_check(c, MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Origin"));
        if (c->route == SHG_ROUTE_OTHER) {
            shg_problem p;
            shg_problem_set(&p, 404, "not-found", "No such resource", "",
                            "no resource at this path; see GET / (the viewer), POST "
                            "/v1/synthesize, GET /v1/model, /v1/recordings, /v1/train, /healthz, "
                            "/readyz, /metrics");
            return respond_problem(c, &p, NULL, NULL);
        }
        const char *allow = allowed_methods(c->route, c->is_item);
        if (!method_allowed(c->route, c->is_item, method)) {
            shg_problem p;
            shg_problem_set(&p, 405, "method-not-allowed", "Method not allowed", "",
                            "use %s on this resource", allow);
            return respond_problem(c, &p, MHD_HTTP_HEADER_ALLOW, allow);
        }
        /* framing a proxy and this server could read differently is
         * refused (request smuggling): several Content-Length headers, or a
         * transfer coding other than chunked */
        int ncl = 0;
        MHD_get_connection_values(conn, MHD_HEADER_KIND, count_content_length, &ncl);
        const char *te = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Transfer-Encoding");
        if (ncl > 1 || (te && strcasecmp(te, "chunked"))) {
            shg_problem p;
            if (ncl > 1)
                shg_problem_set(&p, 400, "bad-request", "Ambiguous request framing", "",
                                "the request has %d Content-Length headers; send exactly one",
                                ncl);
            else
                shg_problem_set(&p, 501, "not-implemented", "Unsupported transfer coding", "",
                                "Transfer-Encoding '%.40s' is not supported: send the body "
                                "as is, or chunked",
                                te);
            return respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
        }
        if (changes_state(c->route, c->is_item, method)) {
            const char *authz = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
            if (!s->token_set) {
                shg_problem_set(&c->reject, 403, "forbidden", "State changes are disabled", "",
                                "this server has no token configured, so it accepts no uploads, "
                                "training or rollback; set 'token_file' in its configuration");
                c->rejected = 1;
            } else if (!token_ok(s, authz)) {
                /* a guess (a wrong token, not a missing one) past the limit: 429 */
                if (authz && !auth_failure_allowed(s, c->cfg->c.auth_failures_per_s)) {
                    shg_problem_set(&c->reject, 429, "too-many-requests",
                                    "Too many requests with a wrong token", "",
                                    "more than %d requests with a wrong token arrived in the last "
                                    "second; retry in a second with the right one",
                                    c->cfg->c.auth_failures_per_s);
                    c->reject_hname = MHD_HTTP_HEADER_RETRY_AFTER;
                    c->reject_hval = "1";
                } else {
                    shg_problem_set(&c->reject, 401, "unauthorized", "Authorization required", "",
                                    "send 'Authorization: Bearer TOKEN' with the server's token");
                    c->reject_hname = MHD_HTTP_HEADER_WWW_AUTHENTICATE;
                    c->reject_hval = "Bearer realm=\"shigusa\"";
                }
                c->rejected = 1;
            }
            /* answer now when no body follows or the client waits for a
             * 100 Continue (it then sends none); else after the body */
            if (c->rejected && (!body_follows(conn) || expects_continue(conn)))
                return respond_problem(c, &c->reject, c->reject_hname, c->reject_hval);
        }
        if (c->route == SHG_ROUTE_RECORDINGS && !c->is_item && !strcmp(method, "POST")) {
            shg_dbuf_free(&c->body);
            shg_dbuf_init(&c->body, (size_t)c->cfg->c.max_upload_bytes);
        }
        const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
        if (cl) {
            char *end;
            errno = 0;
            unsigned long long v = strtoull(cl, &end, 10);
            if (end == cl || errno || v > (unsigned long long)c->body.cap) {
                if (c->rejected) /* too much to throw away: answer and close */
                    return respond_problem(c, &c->reject, c->reject_hname, c->reject_hval);
                shg_problem p;
                shg_problem_set(&p, 413, "body-too-large", "The body is too large", "",
                                "the body may be at most %zu bytes (the server's %s)",
                                c->body.cap,
                                c->route == SHG_ROUTE_RECORDINGS ? "max_upload_bytes"
                                                                 : "max_body_bytes");
                return respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
            }
            /* the body's bytes, reserved against the budget of all bodies
             * held at once (4096 connections x 1 MB would be 4 GB) */
            if (!c->rejected && v > 0 && !reserve_body(c, (size_t)v))
                return overloaded(c, "the server holds too many request bodies at once");
        }
        return MHD_YES;
    }
    if (*upload_size) {
        /* a chunked body reserves as it arrives; past the budget the
         * connection is cut (no answer can be queued mid-body) */
        if (!c->rejected && !MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length") &&
            !reserve_body(c, *upload_size)) {
            c->status = 503;
            return MHD_NO;
        }
        if (c->rejected) {
            /* thrown away, but counted against the same cap */
            c->discarded += *upload_size;
            if (c->discarded > c->body.cap)
                c->too_large = 1;
        } else if (!c->too_large && shg_dbuf_add(&c->body, upload, *upload_size) != SHG_OK) {
            c->too_large = 1;
        }
        *upload_size = 0;
        /* a chunked body past the cap: do not read 1 GiB to refuse it.
         * libmicrohttpd 0.9.75 cannot queue an answer while the body is
         * arriving, so the connection is closed (a body announced by
         * Content-Length gets its 413 before it is sent) */
        if (c->too_large) {
            c->status = 413;
            return MHD_NO;
        }
        return MHD_YES;
    }
    track_mark(s, conn, 1); /* the whole request is in: no deadline while it is answered */
    if (c->rejected)
        return respond_problem(c, &c->reject, c->reject_hname, c->reject_hval);
    if (c->suspended) {
        /* resumed by the worker: queue what it built */
        c->suspended = 0;
        if (!c->resp)
            return overloaded(c, "the response could not be built");
        c->status = c->resp_status;
        add_common_headers(c, c->resp);
        enum MHD_Result r = MHD_queue_response(conn, (unsigned)c->resp_status, c->resp);
        /* only now, with the connection holding its own reference, may the
         * cache take over ours: a cache_clear (model swap) cannot free a
         * response that is about to be queued */
        if (!(r == MHD_YES && c->resp_status == 200 && !c->cors[0] && c->cache_key[0] &&
              cache_put(&c->srv->cache, c->cache_key, c->resp, c->frames, c->resp_len)))
            MHD_destroy_response(c->resp);
        c->resp = NULL;
        return r;
    }
    if (c->too_large)
        return respond_too_large(c);
    if (!strcmp(method, "OPTIONS")) {
        struct MHD_Response *r = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
        if (!r)
            return MHD_NO;
        MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, allowed_methods(c->route, c->is_item));
        if (c->cors[0]) {
            MHD_add_response_header(r, "Access-Control-Allow-Methods",
                                    allowed_methods(c->route, c->is_item));
            MHD_add_response_header(r, "Access-Control-Allow-Headers",
                                    "Content-Type, Accept, Authorization");
            MHD_add_response_header(r, "Access-Control-Max-Age", "600");
        }
        add_common_headers(c, r);
        c->status = 204;
        enum MHD_Result ret = MHD_queue_response(conn, 204, r);
        MHD_destroy_response(r);
        return ret;
    }
    if (c->route == SHG_ROUTE_SYNTH)
        return route_synth(c, MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Type"),
                           MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Accept"));
    if (c->route == SHG_ROUTE_RECORDINGS)
        return route_recordings(c, MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Type"));
    if (c->route == SHG_ROUTE_TRAIN)
        return route_train(c);
    if (c->route == SHG_ROUTE_ROLLBACK)
        return route_rollback(c);
    return route_get(c);
}

static void completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    shg_server *s = cls;
    track_mark(s, conn, 0); /* the next request on this connection starts its deadline */
    reqctx *c = *con_cls;
    if (!c)
        return;
    double dt = shg_now() - c->t0;
    int status = c->status ? c->status : 500;
    shg_metrics_request(c->route, status, dt, c->frames);
    if (c->cfg->c.log_requests || status >= 500)
        shg_log(status >= 500 ? 4 : 6, "%s %s %d %.3fms frames=%d%s", c->method, c->path, status,
                dt * 1e3, c->frames,
                toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " (connection closed early)");
    if (c->resp)
        MHD_destroy_response(c->resp);
    shg_synth_request_free(&c->req);
    shg_dbuf_free(&c->body);
    atomic_fetch_sub(&s->buffered, c->reserved);
    model_release(c->model);
    cfg_release(c->cfg);
    free(c);
    *con_cls = NULL;
    atomic_fetch_sub(&s->in_flight, 1);
}

static void mhd_log(void *cls, const char *fmt, va_list ap)
{
    (void)cls;
    char m[1024];
    vsnprintf(m, sizeof m, fmt, ap);
    size_t n = strlen(m);
    while (n && (m[n - 1] == '\n' || m[n - 1] == '\r'))
        m[--n] = '\0';
    shg_log(4, "libmicrohttpd: %s", m);
}

/* ---- model loading ----------------------------------------------------- */

static shg_status load_model(const char *path, modelref **out, shg_err *err)
{
    *out = NULL;
    double t0 = shg_now();
    shg_model *m = NULL;
    shg_status st = shg_model_load(path, &m, err);
    if (st)
        return st;
    modelref *r = calloc(1, sizeof *r);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 24);
    if (!r || shg_model_info_json(m, &b)) {
        free(r);
        shg_dbuf_free(&b);
        shg_model_free(m);
        return shg_errf(err, SHG_ENOMEM, "out of memory loading %s", path);
    }
    /* the info ends with a newline: drop it to embed the object */
    if (b.len && b.data[b.len - 1] == '\n')
        b.data[--b.len] = '\0';
    r->info = shg_dbuf_take(&b, NULL);
    atomic_init(&r->refs, 1);
    r->m = m;
    snprintf(r->version, sizeof r->version, "%s", shg_model_version(m));
    snprintf(r->path, sizeof r->path, "%s", path);
    r->load_seconds = shg_now() - t0;
    r->loaded_unix = (double)time(NULL);
    *out = r;
    return SHG_OK;
}

/* ---- lifecycle --------------------------------------------------------- */

shg_status shg_server_start(const shg_config *cfg, int listen_fd, shg_server **out, shg_err *err)
{
    *out = NULL;
    shg_server *s = calloc(1, sizeof *s);
    if (!s)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    pthread_mutex_init(&s->mu, NULL);
    pthread_mutex_init(&s->cache.mu, NULL);
    pthread_mutex_init(&s->conn_mu, NULL);
    s->cache.cap = cfg->cache_entries;
    s->cache.cap_bytes = (size_t)cfg->cache_bytes;
    s->cfg = calloc(1, sizeof *s->cfg);
    if (!s->cfg) {
        free(s);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    atomic_init(&s->cfg->refs, 1);
    s->cfg->c = *cfg;
    pthread_mutex_init(&s->train_mu, NULL);
    shg_metrics_init();
    shg_status st = read_token(cfg, s->token, sizeof s->token, &s->token_len, &s->token_set, err);
    char state[SHG_CFG_STR_MAX];
    shg_paths_state(cfg->state_dir, state, sizeof state);
    if (!st)
        st = shg_store_open(state, &s->store, err);
    if (!st) {
        shg_log(6, "corpus: %d recordings in %s (%d parsed, the others from its index)",
                shg_store_count(s->store), state, shg_store_reparsed(s->store));
        if (shg_store_quarantined(s->store))
            shg_log(4, "corpus: %d stored recordings fail validation and were moved to "
                       "%s/quarantine (never trained on)",
                    shg_store_quarantined(s->store), state);
    }
    if (st) {
        cfg_release(s->cfg);
        free(s);
        return st;
    }
    /* the last model made current (trained through the API), else the
     * configured one */
    char path[1400], configured[1400];
    st = model_source(s, cfg, path, sizeof path, err);
    if (!st)
        st = load_model(path, &s->model, err);
    if (st && shg_paths_model(cfg->model, configured, sizeof configured, NULL) == SHG_OK &&
        strcmp(path, configured)) {
        shg_log(4, "the current trained model is unusable (%s); serving %s", err->msg,
                configured);
        st = load_model(configured, &s->model, err);
    }
    if (st) {
        shg_store_close(s->store);
        cfg_release(s->cfg);
        free(s);
        return st;
    }
    long nc = sysconf(_SC_NPROCESSORS_ONLN);
    s->workers = cfg->workers > 0 ? cfg->workers : (nc > 0 ? (int)nc : 1);
    s->pool = shg_pool_new(s->workers, (size_t)cfg->queue_size, run_job, worker_init, worker_fini);
    if (!s->pool) {
        int n = s->workers;
        shg_store_close(s->store);
        model_release(s->model);
        cfg_release(s->cfg);
        free(s);
        return shg_errf(err, SHG_ENOMEM, "cannot start %d worker threads", n);
    }
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME |
                     MHD_USE_ERROR_LOG | MHD_USE_ITC;
    struct sockaddr_in sa4;
    struct sockaddr_in6 sa6;
    struct sockaddr *sa = NULL;
    if (listen_fd < 0) {
        memset(&sa4, 0, sizeof sa4);
        memset(&sa6, 0, sizeof sa6);
        if (inet_pton(AF_INET, cfg->listen_address, &sa4.sin_addr) == 1) {
            sa4.sin_family = AF_INET;
            sa4.sin_port = htons((uint16_t)cfg->port);
            sa = (struct sockaddr *)&sa4;
        } else if (inet_pton(AF_INET6, cfg->listen_address, &sa6.sin6_addr) == 1) {
            sa6.sin6_family = AF_INET6;
            sa6.sin6_port = htons((uint16_t)cfg->port);
            sa = (struct sockaddr *)&sa6;
            flags |= MHD_USE_IPv6;
        } else {
            shg_pool_stop(s->pool);
            shg_store_close(s->store);
            model_release(s->model);
            cfg_release(s->cfg);
            free(s);
            return shg_errf(err, SHG_EINVAL,
                            "listen_address '%s' is not an IPv4 or IPv6 address literal",
                            cfg->listen_address);
        }
    }
    s->mhd = MHD_start_daemon(
        flags, (uint16_t)cfg->port, NULL, NULL, handler, s, MHD_OPTION_EXTERNAL_LOGGER, mhd_log,
        NULL, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)cfg->io_threads,
        MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)cfg->connection_timeout_s,
        MHD_OPTION_CONNECTION_LIMIT, (unsigned)cfg->connection_limit,
        MHD_OPTION_NOTIFY_CONNECTION, notify_connection, s,
        MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)65536, listen_fd >= 0 ? MHD_OPTION_LISTEN_SOCKET : MHD_OPTION_SOCK_ADDR,
        listen_fd >= 0 ? (void *)(intptr_t)listen_fd : (void *)sa, MHD_OPTION_END);
    if (!s->mhd) {
        int e = errno;
        shg_pool_stop(s->pool);
        shg_store_close(s->store);
        model_release(s->model);
        cfg_release(s->cfg);
        free(s);
        if (listen_fd >= 0)
            return shg_errf(err, SHG_EIO, "cannot serve on the socket passed by systemd: %s",
                            strerror(e));
        if (e == EADDRINUSE)
            return shg_errf(err, SHG_EIO,
                            "cannot listen on %s port %d: %s; another program has this port: "
                            "pick another one with -p PORT (make run RUN_PORT=PORT), or 0 for "
                            "any free port",
                            cfg->listen_address, cfg->port, strerror(e));
        return shg_errf(err, SHG_EIO, "cannot listen on %s port %d: %s", cfg->listen_address,
                        cfg->port, strerror(e));
    }
    const union MHD_DaemonInfo *di = MHD_get_daemon_info(s->mhd, MHD_DAEMON_INFO_BIND_PORT);
    s->port = di ? (int)di->port : cfg->port;
    *out = s;
    return SHG_OK;
}

int shg_server_port(const shg_server *s)
{
    return s->port;
}

const char *shg_server_model_version(shg_server *s, char out[17])
{
    pthread_mutex_lock(&s->mu);
    snprintf(out, 17, "%s", s->model ? s->model->version : "");
    pthread_mutex_unlock(&s->mu);
    return out;
}

shg_status shg_server_reload(shg_server *s, const shg_config *next, shg_err *err)
{
    cfgref *nc = calloc(1, sizeof *nc);
    if (!nc)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    atomic_init(&nc->refs, 1);
    pthread_mutex_lock(&s->mu);
    nc->c = s->cfg->c;
    pthread_mutex_unlock(&s->mu);
    shg_dbuf changed;
    shg_dbuf_init(&changed, 4096);
    if (shg_config_apply_reload(&nc->c, next, &changed))
        shg_log(4, "reload: %s changed but needs a restart; the running values are kept",
                changed.data);
    shg_dbuf_free(&changed);
    char tok[512];
    size_t tlen = 0;
    int tset = 0;
    shg_err te;
    shg_err_clear(&te);
    if (read_token(&nc->c, tok, sizeof tok, &tlen, &tset, &te) == SHG_OK) {
        pthread_mutex_lock(&s->mu);
        memcpy(s->token, tok, sizeof tok);
        s->token_len = tlen;
        s->token_set = tset;
        pthread_mutex_unlock(&s->mu);
    } else {
        shg_log(3, "reload: %s; the old token stays", te.msg);
    }
    /* build the new model beside the old one, swap only on success */
    modelref *nm = NULL;
    char path[1400];
    shg_status st = model_source(s, &nc->c, path, sizeof path, err);
    if (!st)
        st = load_model(path, &nm, err);
    pthread_mutex_lock(&s->mu);
    cfgref *oc = s->cfg;
    s->cfg = nc;
    modelref *om = NULL;
    if (st) {
        snprintf(s->last_error, sizeof s->last_error, "%s", err ? err->msg : "reload failed");
        s->reloads_failed++;
    } else {
        om = s->model;
        s->model = nm;
        s->last_error[0] = '\0';
    }
    pthread_mutex_unlock(&s->mu);
    cfg_release(oc);
    if (om) {
        model_release(om);
        cache_clear(&s->cache); /* responses of the old model (also keyed by version) */
    }
    return st;
}

int shg_server_progressing(shg_server *s, double stuck)
{
    shg_pool_stats ps;
    shg_pool_stats_get(s->pool, &ps);
    if (ps.queued == 0 && ps.running == 0)
        return 1;
    return shg_now() - ps.last_progress < stuck;
}

void shg_server_stop(shg_server *s, double grace)
{
    if (!s)
        return;
    atomic_store(&s->stopping, 1);
    /* stop accepting; the listening socket stays open for systemd */
    MHD_socket lfd = MHD_quiesce_daemon(s->mhd);
    double t0 = shg_now();
    while (atomic_load(&s->in_flight) > 0 && shg_now() - t0 < grace) {
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    int left = atomic_load(&s->in_flight);
    if (left)
        shg_log(4, "shutdown: %d requests still in flight after %.0f s", left, grace);
    /* a training job is cancelled (its model is not half-written: files
     * are atomic) */
    atomic_store(&s->train_cancel, 1);
    if (s->train_thread_live)
        pthread_join(s->train_thread, NULL);
    for (int i = 0; i < s->njobs; i++)
        job_free(s->jobs[i]);
    /* every suspended connection is resumed by its worker: drain the pool
     * before stopping libmicrohttpd */
    shg_pool_stop(s->pool);
    MHD_stop_daemon(s->mhd);
    if (lfd != MHD_INVALID_SOCKET)
        close(lfd);
    cache_clear(&s->cache);
    model_release(s->model);
    cfg_release(s->cfg);
    shg_store_close(s->store);
    pthread_mutex_destroy(&s->mu);
    pthread_mutex_destroy(&s->cache.mu);
    pthread_mutex_destroy(&s->conn_mu);
    pthread_mutex_destroy(&s->train_mu);
    free(s);
}
