/* holder.c - the served model and configuration: immutable,
 * reference-counted snapshots behind shg_server.mu, held only to take or
 * swap a pointer (build-then-swap: a request keeps the model it started
 * with); the bearer token lives in the configuration snapshot. */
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

#include "log.h"
#include "server_impl.h"

#include <systemd/sd-daemon.h>

#include "fileio.h"
#include "paths.h"

void srv_model_release(modelref *r)
{
    if (r && atomic_fetch_sub(&r->refs, 1) == 1) {
        shg_model_free(r->m);
        free(r->info);
        free(r);
    }
}

void srv_cfg_release(cfgref *r)
{
    if (r && atomic_fetch_sub(&r->refs, 1) == 1)
        free(r);
}

modelref *srv_take_model(shg_server *s)
{
    pthread_mutex_lock(&s->mu);
    modelref *m = s->model;
    if (m)
        atomic_fetch_add(&m->refs, 1);
    pthread_mutex_unlock(&s->mu);
    return m;
}

cfgref *srv_take_cfg(shg_server *s)
{
    pthread_mutex_lock(&s->mu);
    cfgref *c = s->cfg;
    atomic_fetch_add(&c->refs, 1);
    pthread_mutex_unlock(&s->mu);
    return c;
}

/* ---- model loading ----------------------------------------------------- */

shg_status srv_load_model(const char *path, modelref **out, shg_err *err)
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
        shg_dbuf_clear(&b);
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

/* srv_swap_model for the request that made nm current (a rollback, an
 * activation): its answer keeps a reference of its own to nm, so that its
 * X-Model-Version names the model it made current, not the one it began
 * with. */
void srv_swap_model_for(reqctx *c, modelref *nm)
{
    atomic_fetch_add(&nm->refs, 1);
    srv_swap_model(c->srv, nm);
    srv_model_release(c->model);
    c->model = nm;
}

/* Put a new model in service; the old one lives on for its requests. */
void srv_swap_model(shg_server *s, modelref *nm)
{
    pthread_mutex_lock(&s->mu);
    modelref *om = s->model;
    s->model = nm;
    s->last_error[0] = '\0';
    pthread_mutex_unlock(&s->mu);
    srv_model_release(om);
    srv_cache_clear(&s->cache);
    sd_notifyf(0, "STATUS=serving model %s", nm->version);
}

/* The model file to serve: a trained current one, else the configured
 * one (the shipped default when the key is empty). */
shg_status srv_model_source(shg_server *s, const shg_config *cfg, char *path, size_t cap,
                               shg_err *err)
{
    if (s->store && shg_store_current(s->store, path, cap))
        return SHG_OK;
    return shg_paths_model(cfg->model, path, cap, err);
}

shg_status srv_read_token(const shg_config *cfg, char *tok, size_t cap, size_t *len, int *set,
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
