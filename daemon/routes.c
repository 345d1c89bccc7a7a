/* routes.c - the route table, and the handlers of the small resources
 * (the viewer, health, readiness, metrics, the model, rollback) and of the
 * corpus (recordings).  Synthesis is in synthesis.c, training in
 * training.c.  Handlers run on I/O threads and answer at once. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "log.h"
#include "server_impl.h"

#include "metrics.h"
#include "openapi.h"
#include "shape_json.h"
#include "viewer.h"

/* ---- routes ------------------------------------------------------------ */

static void gauges(shg_server *s, const modelref *m, shg_gauges *g)
{
    shg_pool_stats ps;
    shg_pool_stats_get(s->pool, &ps);
    g->queue_depth = (int)ps.queued;
    g->queue_capacity = (int)ps.capacity;
    g->in_flight = atomic_load(&s->in_flight);
    g->workers = s->workers;
    g->heavy_queued = (int)ps.heavy_queued;
    g->heavy_running = (int)ps.heavy_running;
    g->heavy_max = (int)ps.heavy_max;
    g->jobs_expired = ps.expired;
    g->stalled_seconds = shg_server_stalled(s);
    g->answer_bytes = atomic_load(&s->answers);
    g->buffered_bytes = atomic_load(&s->buffered);
    g->model_version = m ? m->version : "";
    g->model_load_seconds = m ? m->load_seconds : 0;
    g->model_loaded_unix = m ? m->loaded_unix : 0;
    g->reloads_failed = s->reloads_failed;
    g->store_kind = shg_store_kind(s->store);
    g->store_up = shg_store_up(s->store);
    g->store_reconnects = shg_store_reconnects(s->store);
}

/* GET /: the viewer's page, or, when three.js is missing, a page that says
 * what to install (503: the page cannot work; the API is unaffected). */
static enum MHD_Result route_root(reqctx *c)
{
    const char *dir = c->cfg->c.viewer_three_dir;
    shg_dbuf miss;
    shg_dbuf_init(&miss, 1 << 16);
    if (shg_viewer_three_missing(dir, &miss)) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 16);
        shg_dbuf_add(&miss, "", 1);
        shg_viewer_missing_page(dir, miss.status ? "three.js" : miss.data, &b);
        shg_dbuf_clear(&miss);
        if (b.status) {
            shg_dbuf_clear(&b);
            return srv_overloaded(c, "the page could not be built");
        }
        size_t len;
        char *d = shg_dbuf_take(&b, &len);
        return srv_respond(c, 503, "text/html; charset=utf-8", d, len, 1, "Cache-Control",
                           "no-store");
    }
    shg_dbuf_clear(&miss);
    const shg_www_file *f = shg_viewer_file("index.html");
    return srv_respond(c, 200, shg_viewer_ctype(f->name), (void *)f->data, f->len, 0,
                       "Cache-Control", "no-cache");
}

/* GET /static/{name}: the page's own files, and three.js from
 * viewer_three_dir.  Only the names in the tables: no path reaches the
 * file system from the URL. */
static enum MHD_Result route_static(reqctx *c)
{
    const shg_www_file *f = shg_viewer_file(c->item);
    if (f && strcmp(f->name, "index.html"))
        return srv_respond(c, 200, shg_viewer_ctype(f->name), (void *)f->data, f->len, 0,
                           "Cache-Control", "no-cache");
    char path[2048];
    shg_problem p;
    if (!shg_viewer_three_path(c->item, c->cfg->c.viewer_three_dir, path, sizeof path)) {
        shg_dbuf names;
        shg_dbuf_init(&names, 4096);
        shg_viewer_names(&names);
        shg_dbuf_add(&names, "", 1);
        shg_problem_set(&p, 404, "not-found", "No such file", "",
                        "no static file '%s' (there are: %s)", c->item,
                        names.status ? "" : names.data);
        shg_dbuf_clear(&names);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) || !S_ISREG(st.st_mode)) {
        int e = fd < 0 ? errno : EISDIR;
        if (fd >= 0)
            close(fd);
        shg_problem_set(&p, 404, "not-found", "three.js is missing", "",
                        "%s: %s; the viewer needs Debian's libjs-three (apt-get install "
                        "libjs-three) or viewer_three_dir set to where three.js is",
                        path, strerror(e));
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    return srv_respond_fd(c, 200, shg_viewer_ctype(c->item), fd, (uint64_t)st.st_size,
                          "Cache-Control", "public, max-age=3600");
}

static enum MHD_Result route_healthz(reqctx *c)
{
    return srv_respond_text(c, 200, "application/json", "{\"status\":\"ok\"}\n");
}

static enum MHD_Result route_readyz(reqctx *c)
{
    shg_pool_stats ps;
    shg_pool_stats_get(c->srv->pool, &ps);
    if (!c->model)
        return srv_respond_text(c, 503, "application/json",
                                "{\"ready\":false,\"reason\":\"no model loaded\"}\n");
    if (ps.queued >= ps.capacity)
        return srv_respond_text(c, 503, "application/json",
                                "{\"ready\":false,\"reason\":\"the synthesis queue is full\"}\n");
    double stalled = shg_server_stalled(c->srv);
    if (stalled > 0) {
        char why[256];
        snprintf(why, sizeof why,
                 "{\"ready\":false,\"reason\":\"a synthesis worker is stalled: its job is "
                 "%.0f s past its deadline (job_timeout_ms) and the %.0f s grace\"}\n",
                 stalled, SHG_STALL_GRACE_S);
        return srv_respond_text(c, 503, "application/json", why);
    }
    if (!shg_store_up(c->srv->store)) {
        /* synthesis needs only the loaded model: serving on is the default */
        if (!c->cfg->c.store_down_ready)
            return srv_respond_text(c, 503, "application/json",
                                    "{\"ready\":false,\"reason\":\"the PostgreSQL store cannot "
                                    "be reached (store_down_ready = false)\"}\n");
        return srv_respond_text(c, 200, "application/json",
                                "{\"ready\":true,\"degraded\":true,\"reason\":\"the PostgreSQL "
                                "store cannot be reached: serving the last model; uploads and "
                                "training answer 503 until it is back\"}\n");
    }
    return srv_respond_text(c, 200, "application/json", "{\"ready\":true}\n");
}

static enum MHD_Result route_openapi(reqctx *c);

static enum MHD_Result route_metrics(reqctx *c)
{
    shg_gauges g;
    gauges(c->srv, c->model, &g);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 22);
    shg_metrics_write(&g, &b);
    size_t len;
    char *d = shg_dbuf_take(&b, &len);
    return srv_respond(c, 200, "text/plain; version=0.0.4", d, len, 1, NULL, NULL);
}

static enum MHD_Result route_model(reqctx *c)
{
    shg_server *s = c->srv;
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
    return srv_respond(c, 200, "application/json", d, len, 1, NULL, NULL);
}

/* GET /v1/shapes: the model's shape table, each shape's finger states and
 * whether the model's training saw each (proto/shape_json.h) */
static enum MHD_Result route_shapes(reqctx *c)
{
    if (!c->model) {
        shg_problem p;
        shg_problem_set(&p, 503, "no-model", "No model is loaded", "", "no model is loaded yet");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 22);
    shg_shapes_list_json(c->model->m, &b);
    return srv_respond_json(c, 200, &b, NULL, NULL);
}

enum MHD_Result srv_route_rollback(reqctx *c)
{
    shg_server *s = c->srv;
    shg_problem p;
    shg_err e;
    shg_err_clear(&e);
    char prev[1400];
    if (!shg_store_previous(s->store, prev, sizeof prev)) {
        shg_problem_set(&p, 409, "no-previous-model", "There is no previous model", "",
                        "rollback needs a model trained before the current one");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    modelref *nm = NULL;
    if (srv_load_model(prev, &nm, &e)) {
        shg_problem_set(&p, 409, "no-previous-model", "The previous model cannot be loaded", "",
                        "the previous model is unusable: %.300s", e.msg);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    shg_status rst = shg_store_rollback(s->store, &e);
    if (rst) {
        srv_model_release(nm);
        shg_log(3, "rollback: %s", e.msg);
        return srv_store_failed(c, rst, "the rollback was not recorded");
    }
    char v[17];
    snprintf(v, sizeof v, "%s", nm->version);
    srv_swap_model_for(c, nm);
    shg_log(6, "rollback: serving model %s", v);
    shg_dbuf b;
    shg_dbuf_init(&b, 4096);
    shg_dbuf_printf(&b, "{\"version\":\"%s\"}\n", v);
    return srv_respond_json(c, 200, &b, NULL, NULL);
}

/* ---- the route table ---------------------------------------------------- */

#define RW "GET, HEAD, OPTIONS"
#define PRIV "GET, HEAD" /* the corpus: a person's hands */
/* clang-format off: a table is easier to read aligned */
static const srv_route routes[] = {
    /* path                items label               methods                       token     reads  upload  handler, action */
    {"/v1/synthesize",     0, "/v1/synthesize",     "GET, HEAD, POST, OPTIONS",   "",       "",    "",     srv_route_synth, NULL},
    {"/v1/model",          0, "/v1/model",          RW,                           "",       "",    "",     route_model, NULL},
    {"/v1/shapes",         0, "/v1/shapes",         RW,                           "",       "",    "",     route_shapes, NULL},
    {"/v1/model/rollback", 0, "/v1/model/rollback", "POST, OPTIONS",              "POST",   "",    "",     srv_route_rollback, NULL},
    {"/v1/models",         0, "/v1/models",         RW,                           "",       "",    "",     srv_route_models, NULL},
    {"/v1/models",         1, "/v1/models",         "POST, OPTIONS",              "POST",   "",    "",     srv_route_models, "activate"},
    {"/v1/recordings",     0, "/v1/recordings",     "GET, HEAD, POST, OPTIONS",   "POST",   PRIV,  "POST", srv_route_recordings, NULL},
    {"/v1/recordings",     1, "/v1/recordings",     "GET, HEAD, DELETE, OPTIONS", "DELETE", PRIV,  "",     srv_route_recordings, NULL},
    {"/v1/sessions",       0, "/v1/sessions",       "POST, OPTIONS",              "",       "",    "",     srv_route_sessions, NULL},
    {"/v1/sessions",       1, "/v1/sessions",       "GET, HEAD, POST, DELETE, OPTIONS", "", "",    "",     srv_route_sessions, NULL},
    {"/v1/train",          0, "/v1/train",          "POST, OPTIONS",              "POST",   "",    "",     srv_route_train, NULL},
    {"/v1/train",          1, "/v1/train",          RW,                           "",       "",    "",     srv_route_train, NULL},
    {"/v1/openapi.json",   0, "/v1/openapi.json",   RW,                           "",       "",    "",     route_openapi, NULL},
    {"/healthz",           0, "/healthz",           RW,                           "",       "",    "",     route_healthz, NULL},
    {"/readyz",            0, "/readyz",            RW,                           "",       "",    "",     route_readyz, NULL},
    {"/metrics",           0, "/metrics",           RW,                           "",       "",    "",     route_metrics, NULL},
    {"/static",            1, "/static",            RW,                           "",       "",    "",     route_static, NULL},
    {"/",                  0, "/",                  RW,                           "",       "",    "",     route_root, NULL},
};
/* clang-format on */
#define NROUTES ((int)(sizeof routes / sizeof routes[0]))

/* GET /v1/openapi.json (openapi.c), from this table */
static enum MHD_Result route_openapi(reqctx *c)
{
    const char *why;
    const char *doc = srv_openapi(routes, NROUTES, &why);
    if (!doc) {
        shg_problem p;
        shg_problem_set(&p, 500, "no-description", "The API description cannot be built", "",
                        "%s", why);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    return srv_respond_text(c, 200, "application/json", doc);
}

/* the labels, each once, in table order; computed on first use (the table
 * is constant, so every caller computes the same) */
static const char *labels[NROUTES];
static int nlabels, label_of[NROUTES];
static pthread_once_t labels_once = PTHREAD_ONCE_INIT;

static void make_labels(void)
{
    for (int i = 0; i < NROUTES; i++) {
        int k = 0;
        while (k < nlabels && strcmp(labels[k], routes[i].label))
            k++;
        if (k == nlabels)
            labels[nlabels++] = routes[i].label;
        label_of[i] = k;
    }
}

const char *const *srv_route_labels(int *n)
{
    pthread_once(&labels_once, make_labels);
    *n = nlabels;
    return labels;
}

int srv_route_label_index(const srv_route *r)
{
    pthread_once(&labels_once, make_labels);
    return r ? label_of[r - routes] : nlabels;
}

const char *srv_route_label(int index)
{
    pthread_once(&labels_once, make_labels);
    return index >= 0 && index < nlabels ? labels[index] : "other";
}

void shg_server_print_routes(FILE *out)
{
    for (int i = 0; i < NROUTES; i++)
        fprintf(out, "%s%s%s%s\t%s\t%s\t%s\n", routes[i].path, routes[i].items ? "/{id}" : "",
                routes[i].action ? "/" : "", routes[i].action ? routes[i].action : "",
                routes[i].methods, routes[i].token[0] ? routes[i].token : "-",
                routes[i].reads[0] ? routes[i].reads : "-");
}

const srv_route *srv_route_find(const char *url, char item[64])
{
    item[0] = '\0';
    for (int i = 0; i < NROUTES; i++) {
        const srv_route *r = &routes[i];
        size_t n = strlen(r->path);
        if (!r->items && !strcmp(url, r->path))
            return r;
        if (!r->items || strncmp(url, r->path, n) || url[n] != '/' || !url[n + 1])
            continue;
        const char *id = url + n + 1, *slash = strchr(id, '/');
        size_t idn = slash ? (size_t)(slash - id) : strlen(id);
        if (!idn || idn >= 64)
            continue;
        /* PATH/{id}, or PATH/{id}/ACTION for a row with an action */
        if (r->action ? !(slash && !strcmp(slash + 1, r->action)) : slash != NULL)
            continue;
        snprintf(item, 64, "%.*s", (int)idn, id);
        return r;
    }
    return NULL;
}

