/* models.c - models as versions: GET /v1/models (every stored model, and
 * the one served when the store does not hold it yet: the -m file or the
 * shipped default) and POST /v1/models/{version}/activate (serve a stored
 * version; a shared store tells every replica).  The list reads each
 * model's training record from its file, so it runs on a worker. */
#include <jansson.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "log.h"
#include "server_impl.h"

/* The members of a model's training record that say where it came from. */
static void training_of(const shg_model *m, shg_dbuf *b)
{
    json_t *rec = json_loads(shg_model_meta(m) ? shg_model_meta(m) : "{}", 0, NULL);
    json_t *out = json_object();
    static const char *const keep[] = {"trained_at", "job",     "corpus",  "corpus_digest",
                                       "recording_ids", "recordings", "frames", "options"};
    for (size_t i = 0; rec && i < sizeof keep / sizeof keep[0]; i++) {
        json_t *v = json_object_get(rec, keep[i]);
        if (v)
            json_object_set(out, keep[i], v);
    }
    char *t = json_dumps(out, JSON_COMPACT);
    shg_dbuf_puts(b, t ? t : "{}");
    free(t);
    json_decref(out);
    json_decref(rec);
}

static void entry(shg_dbuf *b, int first, const char *version, double created, long long size,
                  int current, int previous, int stored, const char *path)
{
    shg_dbuf_printf(b,
                    "%s{\"version\":\"%s\",\"created_unix\":%.3f,\"size\":%lld,\"current\":%s,"
                    "\"previous\":%s,\"stored\":%s,\"training\":",
                    first ? "" : ",", version, created, size, current ? "true" : "false",
                    previous ? "true" : "false", stored ? "true" : "false");
    shg_model *m = NULL;
    shg_err e;
    if (path && shg_model_load(path, &m, &e) == SHG_OK)
        training_of(m, b);
    else
        shg_dbuf_puts(b, "null");
    shg_model_free(m);
    shg_dbuf_puts(b, "}");
}

/* GET /v1/models on a worker (c->work) */
static void list_job(reqctx *c)
{
    shg_server *s = c->srv;
    shg_store_model *list = NULL;
    int n = 0;
    shg_err e;
    shg_err_clear(&e);
    if (shg_store_models(s->store, &list, &n, &e)) {
        srv_overloaded(c, "the store's models cannot be read");
        return;
    }
    const char *served = c->model ? c->model->version : "";
    int listed = 0;
    for (int i = 0; i < n; i++)
        listed |= !strcmp(list[i].version, served);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 22);
    shg_dbuf_printf(&b, "{\"serving\":\"%s\",\"keep_models\":%d,\"models\":[", served,
                    c->cfg->c.keep_models);
    int first = 1;
    if (served[0] && !listed) { /* the -m file or the shipped default, not stored yet */
        struct stat sb;
        int ok = stat(c->model->path, &sb) == 0;
        entry(&b, first, served,
              ok ? (double)sb.st_mtim.tv_sec + sb.st_mtim.tv_nsec * 1e-9 : c->model->loaded_unix,
              ok ? (long long)sb.st_size : 0, 1, 0, 0, c->model->path);
        first = 0;
    }
    for (int i = 0; i < n; i++) {
        char path[1400];
        shg_err fe;
        int have = shg_store_model_file(s->store, list[i].version, path, sizeof path, &fe) == 0;
        entry(&b, first, list[i].version, list[i].created, list[i].size,
              !strcmp(list[i].version, served), list[i].previous, 1, have ? path : NULL);
        first = 0;
    }
    shg_dbuf_puts(&b, "]}\n");
    free(list);
    srv_respond_json(c, 200, &b, NULL, NULL);
}

static enum MHD_Result no_such_model(reqctx *c)
{
    shg_problem p;
    shg_problem_set(&p, 404, "no-such-model", "No such model", "",
                    "the store has no model '%.40s'; GET /v1/models lists the versions kept "
                    "(keep_models)",
                    c->item);
    return srv_respond_problem(c, &p, NULL, NULL);
}

/* POST /v1/models/{version}/activate: load it, make it current in the
 * store (one step; a shared store's NOTIFY reaches every replica), serve
 * it.  The answer names it in its header as in its body. */
static enum MHD_Result activate(reqctx *c)
{
    shg_server *s = c->srv;
    const char *v = c->item;
    char was[17] = "";
    if (c->model)
        snprintf(was, sizeof was, "%s", c->model->version);
    shg_err e;
    shg_err_clear(&e);
    char path[1400];
    shg_status st = shg_store_model_file(s->store, v, path, sizeof path, &e);
    if (st == SHG_ENOTFOUND) {
        if (!strcmp(v, was)) { /* the served -m model, not stored: it is current already */
            shg_dbuf b;
            shg_dbuf_init(&b, 4096);
            shg_dbuf_printf(&b, "{\"version\":\"%s\",\"previous\":\"%s\",\"changed\":false}\n",
                            v, was);
            return srv_respond_json(c, 200, &b, NULL, NULL);
        }
        return no_such_model(c);
    }
    if (st)
        return srv_overloaded(c, "the store cannot be read");
    modelref *nm = NULL;
    if (srv_load_model(path, &nm, &e)) {
        shg_problem p;
        shg_problem_set(&p, 409, "unusable-model", "The model cannot be loaded", "",
                        "model %s is in the store but cannot be loaded: %.300s", v, e.msg);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    st = shg_store_activate(s->store, v, &e);
    if (st == SHG_ENOTFOUND) {
        srv_model_release(nm);
        return no_such_model(c);
    }
    if (st) {
        srv_model_release(nm);
        shg_log(3, "activate %s: %s", v, e.msg);
        return srv_store_failed(c, st, "the activation was not recorded");
    }
    int changed = strcmp(v, was) != 0;
    srv_swap_model_for(c, nm);
    shg_log(6, "activate: serving model %s (was %s)", v, was[0] ? was : "none");
    shg_dbuf b;
    shg_dbuf_init(&b, 4096);
    shg_dbuf_printf(&b, "{\"version\":\"%s\",\"previous\":\"%s\",\"changed\":%s}\n", v, was,
                    changed ? "true" : "false");
    return srv_respond_json(c, 200, &b, NULL, NULL);
}

enum MHD_Result srv_route_models(reqctx *c)
{
    if (c->is_item)
        return activate(c);
    c->work = list_job;
    c->deadline = shg_now() + c->cfg->c.request_timeout_s;
    return srv_submit(c, 0);
}
