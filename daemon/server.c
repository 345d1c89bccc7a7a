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
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "digest.h"
#include "metrics.h"
#include "model.h"
#include "output.h"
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
    struct centry *prev, *next; /* LRU list, most recent first */
} centry;

typedef struct {
    pthread_mutex_t mu;
    int cap, n;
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
static int cache_put(cache *c, const char *key, struct MHD_Response *resp, int frames)
{
    if (c->cap <= 0)
        return 0;
    centry *e = calloc(1, sizeof *e);
    if (!e || !(e->key = strdup(key))) {
        free(e);
        return 0;
    }
    e->hash = shg_fnv1a64(SHG_FNV1A64_INIT, key, strlen(key));
    e->resp = resp;
    e->frames = frames;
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
    centry *old = NULL;
    if (c->n > c->cap) {
        old = c->tail;
        cache_unlink(c, old);
        c->n--;
    }
    pthread_mutex_unlock(&c->mu);
    if (old) {
        MHD_destroy_response(old->resp);
        free(old->key);
        free(old);
    }
    return 1;
}

static void cache_clear(cache *c)
{
    pthread_mutex_lock(&c->mu);
    centry *e = c->head;
    c->head = c->tail = NULL;
    c->n = 0;
    pthread_mutex_unlock(&c->mu);
    while (e) {
        centry *n = e->next;
        MHD_destroy_response(e->resp);
        free(e->key);
        free(e);
        e = n;
    }
}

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
    atomic_int in_flight;
    atomic_int stopping;
    cache cache;
};

typedef struct {
    shg_server *srv;
    struct MHD_Connection *conn;
    int route;
    char method[16];
    char path[128];
    double t0;
    shg_dbuf body;
    int too_large;
    int status;
    int frames;
    int suspended;
    struct MHD_Response *resp; /* built by a worker */
    int resp_status;
    int resp_cached; /* the cache owns resp's reference */
    modelref *model;
    cfgref *cfg;
    shg_synth_request req;
    char cache_key[512];
    double deadline;
    char cors[256]; /* Access-Control-Allow-Origin value, or "" */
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

static int route_of(const char *url)
{
    static const struct {
        const char *path;
        int route;
    } routes[] = {{"/v1/synthesize", SHG_ROUTE_SYNTH}, {"/v1/model", SHG_ROUTE_MODEL},
                  {"/healthz", SHG_ROUTE_HEALTHZ},     {"/readyz", SHG_ROUTE_READYZ},
                  {"/metrics", SHG_ROUTE_METRICS}};
    for (size_t i = 0; i < sizeof routes / sizeof routes[0]; i++)
        if (!strcmp(url, routes[i].path))
            return routes[i].route;
    return SHG_ROUTE_OTHER;
}

static const char *allowed_methods(int route)
{
    switch (route) {
    case SHG_ROUTE_SYNTH:
        return "GET, POST, OPTIONS";
    case SHG_ROUTE_MODEL:
    case SHG_ROUTE_HEALTHZ:
    case SHG_ROUTE_READYZ:
    case SHG_ROUTE_METRICS:
        return "GET, HEAD, OPTIONS";
    }
    return NULL;
}

static int method_allowed(int route, const char *m)
{
    if (!strcmp(m, "OPTIONS"))
        return 1;
    if (route == SHG_ROUTE_SYNTH)
        return !strcmp(m, "POST") || !strcmp(m, "GET");
    return !strcmp(m, "GET") || !strcmp(m, "HEAD");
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
                if (!c->resp) {
                    free(data);
                } else {
                    MHD_add_response_header(c->resp, MHD_HTTP_HEADER_CONTENT_TYPE,
                                            shg_format_mime(c->req.format));
                    MHD_add_response_header(c->resp, "X-Model-Version", c->model->version);
                    c->resp_status = 200;
                    c->frames = r->nframes;
                    if (!c->cors[0] && c->cache_key[0])
                        c->resp_cached = cache_put(&c->srv->cache, c->cache_key, c->resp,
                                                   r->nframes);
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
    if (!strcmp(c->method, "GET")) {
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
        c->route = route_of(url);
        c->model = take_model(s);
        c->cfg = take_cfg(s);
        shg_dbuf_init(&c->body, (size_t)c->cfg->c.max_body_bytes);
        cors_check(c, MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Origin"));
        if (c->route == SHG_ROUTE_OTHER) {
            shg_problem p;
            shg_problem_set(&p, 404, "not-found", "No such resource", "",
                            "no resource at this path; see GET /v1/model, POST /v1/synthesize, "
                            "/healthz, /readyz, /metrics");
            return respond_problem(c, &p, NULL, NULL);
        }
        if (!method_allowed(c->route, method)) {
            shg_problem p;
            shg_problem_set(&p, 405, "method-not-allowed", "Method not allowed", "",
                            "use %s on this resource", allowed_methods(c->route));
            return respond_problem(c, &p, MHD_HTTP_HEADER_ALLOW, allowed_methods(c->route));
        }
        const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
        if (cl) {
            char *end;
            errno = 0;
            unsigned long long v = strtoull(cl, &end, 10);
            if (end == cl || errno || v > (unsigned long long)c->cfg->c.max_body_bytes) {
                shg_problem p;
                shg_problem_set(&p, 413, "body-too-large", "The body is too large", "",
                                "the body may be at most %d bytes (the server's max_body_bytes)",
                                c->cfg->c.max_body_bytes);
                return respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
            }
        }
        return MHD_YES;
    }
    if (*upload_size) {
        if (!c->too_large && shg_dbuf_add(&c->body, upload, *upload_size) != SHG_OK)
            c->too_large = 1;
        *upload_size = 0;
        return MHD_YES;
    }
    if (c->suspended) {
        /* resumed by the worker: queue what it built */
        c->suspended = 0;
        if (!c->resp)
            return overloaded(c, "the response could not be built");
        c->status = c->resp_status;
        add_common_headers(c, c->resp);
        enum MHD_Result r = MHD_queue_response(conn, (unsigned)c->resp_status, c->resp);
        if (!c->resp_cached)
            MHD_destroy_response(c->resp);
        c->resp = NULL;
        return r;
    }
    if (c->too_large) {
        shg_problem p;
        shg_problem_set(&p, 413, "body-too-large", "The body is too large", "",
                        "the body may be at most %d bytes (the server's max_body_bytes)",
                        c->cfg->c.max_body_bytes);
        return respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
    }
    if (!strcmp(method, "OPTIONS")) {
        struct MHD_Response *r = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
        if (!r)
            return MHD_NO;
        MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, allowed_methods(c->route));
        if (c->cors[0]) {
            MHD_add_response_header(r, "Access-Control-Allow-Methods", allowed_methods(c->route));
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
    return route_get(c);
}

static void completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    (void)conn;
    shg_server *s = cls;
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
    if (c->resp && !c->resp_cached)
        MHD_destroy_response(c->resp);
    shg_synth_request_free(&c->req);
    shg_dbuf_free(&c->body);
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
    s->cache.cap = cfg->cache_entries;
    s->cfg = calloc(1, sizeof *s->cfg);
    if (!s->cfg) {
        free(s);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    atomic_init(&s->cfg->refs, 1);
    s->cfg->c = *cfg;
    shg_metrics_init();
    shg_status st = load_model(cfg->model, &s->model, err);
    if (st) {
        cfg_release(s->cfg);
        free(s);
        return st;
    }
    long nc = sysconf(_SC_NPROCESSORS_ONLN);
    s->workers = cfg->workers > 0 ? cfg->workers : (nc > 0 ? (int)nc : 1);
    s->pool = shg_pool_new(s->workers, (size_t)cfg->queue_size, run_job, worker_init, worker_fini);
    if (!s->pool) {
        int n = s->workers;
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
        MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)65536, listen_fd >= 0 ? MHD_OPTION_LISTEN_SOCKET : MHD_OPTION_SOCK_ADDR,
        listen_fd >= 0 ? (void *)(intptr_t)listen_fd : (void *)sa, MHD_OPTION_END);
    if (!s->mhd) {
        int e = errno;
        shg_pool_stop(s->pool);
        model_release(s->model);
        cfg_release(s->cfg);
        free(s);
        if (listen_fd >= 0)
            return shg_errf(err, SHG_EIO, "cannot serve on the socket passed by systemd: %s",
                            strerror(e));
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
    /* build the new model beside the old one, swap only on success */
    modelref *nm = NULL;
    shg_status st = load_model(nc->c.model, &nm, err);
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
    /* every suspended connection is resumed by its worker: drain the pool
     * before stopping libmicrohttpd */
    shg_pool_stop(s->pool);
    MHD_stop_daemon(s->mhd);
    if (lfd != MHD_INVALID_SOCKET)
        close(lfd);
    cache_clear(&s->cache);
    model_release(s->model);
    cfg_release(s->cfg);
    pthread_mutex_destroy(&s->mu);
    pthread_mutex_destroy(&s->cache.mu);
    free(s);
}
