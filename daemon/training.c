/* training.c - POST /v1/train and GET /v1/train/{id}: one job at a time on
 * its own thread (niced below the workers), the last 8 kept; a finished job
 * writes its model, makes it current and swaps it in.  shg_server.train_mu
 * guards the jobs and the active pointer. */
#include <errno.h>
#include <jansson.h>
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
#include "metrics.h"
#include "server_impl.h"

#include <sys/resource.h>
#include <sys/syscall.h>

#include "paths.h"
#include "train.h"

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
    shg_dbuf_printf(b, ",\"recordings\":%d,\"mdl\":%g,\"keep_penetration\":%s,\"questions\":",
                    j->nused ? j->nused : j->nids, j->mdl,
                    j->keep_penetration ? "true" : "false");
    shg_json_put_safe_string(b, j->questions);
    shg_dbuf_printf(b, ",\"created_unix\":%.3f,\"started_unix\":%.3f,\"finished_unix\":%.3f",
                    j->created, j->started, j->finished);
    if (j->owner[0]) { /* a shared store's job: the replica that runs or ran it */
        shg_dbuf_puts(b, ",\"replica\":");
        shg_json_put_safe_string(b, j->owner);
    }
    shg_dbuf_puts(b, "}\n");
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
    double ran = j->run_t0 > 0 ? shg_now() - j->run_t0 : -1;
    s->active = NULL;
    pthread_mutex_unlock(&s->train_mu);
    shg_metrics_training(!error, ran, j->finished);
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
        /* (the API's own paths, /v1/..., are not the server's files) */
        if (*p == '/' && (p == msg || p[-1] == ' ' || p[-1] == '\'' || p[-1] == '(') &&
            strncmp(p, "/v1/", 4)) {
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

/* Make the model at path current.  A shared store that cannot be reached
 * is tried again for up to 20 s (a database restart must not throw away a
 * finished training); a lost lease is final. */
static shg_status commit(shg_server *s, train_job *j, const char *path, shg_err *e)
{
    shg_store_job hb;
    if (j->shared && srv_train_active(s, &hb)) {
        /* the job's last stage and counts, for GET /v1/train/ID anywhere */
        cfgref *cf = srv_take_cfg(s);
        shg_err he;
        if (shg_store_job_heartbeat(s->store, &hb, cf->c.job_lease_s, &he) == SHG_ENOTFOUND)
            atomic_store(&j->lost, 1);
        srv_cfg_release(cf);
    }
    modelref *om = srv_take_model(s);
    shg_status st = SHG_OK;
    for (int attempt = 0; attempt < 40; attempt++) {
        st = shg_store_commit_model(s->store, path, om ? om->m : NULL, j->shared ? j->id : NULL,
                                    j->shared ? s->owner : NULL, e);
        if (st != SHG_EIO || !j->shared || atomic_load(&s->stopping))
            break;
        struct timespec ts = {0, 500 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    srv_model_release(om);
    if (st == SHG_ENOTFOUND)
        atomic_store(&j->lost, 1);
    return st;
}

/* The ids of the corpus as the store lists them now (*ids point into the
 * returned listing; the caller frees both), or NULL with e set. */
static json_t *corpus_ids(shg_server *s, const char ***ids, int *n, shg_err *e)
{
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 28);
    if (shg_store_list(s->store, &b) || !b.data) {
        shg_dbuf_clear(&b);
        shg_errf(e, SHG_EIO, "the corpus cannot be listed");
        return NULL;
    }
    json_t *l = json_loadb(b.data, b.len, 0, NULL);
    shg_dbuf_clear(&b);
    json_t *recs = json_object_get(l, "recordings");
    size_t cnt = json_array_size(recs);
    *ids = cnt ? calloc(cnt, sizeof **ids) : NULL;
    if (!l || (cnt && !*ids)) {
        json_decref(l);
        shg_errf(e, SHG_ENOMEM, "out of memory");
        return NULL;
    }
    int k = 0;
    for (size_t i = 0; i < cnt; i++) {
        const char *id = json_string_value(json_object_get(json_array_get(recs, i), "id"));
        if (id)
            (*ids)[k++] = id;
    }
    *n = k;
    return l;
}

static void *train_main(void *arg)
{
    train_job *j = arg;
    shg_server *s = j->srv;
    shg_log_request(j->reqid[0] ? j->reqid : NULL); /* its lines name the request that began it */
    cfgref *cfg = srv_take_cfg(s);
    /* lower priority than the synthesis workers (this thread only) */
    setpriority(PRIO_PROCESS, (id_t)syscall(SYS_gettid), cfg->c.train_nice);
    pthread_mutex_lock(&s->train_mu);
    snprintf(j->state, sizeof j->state, "running");
    j->started = (double)time(NULL);
    j->run_t0 = shg_now();
    pthread_mutex_unlock(&s->train_mu);
    shg_err e;
    shg_err_clear(&e);
    shg_recording **recs = NULL;
    int n = 0;
    shg_qset *qs[SHG_NSTREAM + 1] = {0};
    shg_model *m = NULL;
    shg_shapes *table = NULL;
    modelref *nm = NULL;
    char qdir[1200], path[1400] = "", wd[1300], wa[1300];
    const char **ids = NULL;
    int nids = j->nids;
    json_t *listing = NULL;
    /* the whole corpus: the ids listed now, so that the model's record
     * names exactly what it was trained on */
    if (nids == 0 && !(listing = corpus_ids(s, &ids, &nids, &e)))
        goto fail;
    if (j->nids > 0 && !(ids = calloc((size_t)j->nids, sizeof *ids))) {
        shg_errf(&e, SHG_ENOMEM, "out of memory");
        goto fail;
    }
    for (int i = 0; i < j->nids; i++)
        ids[i] = j->ids[i];
    if (nids == 0) {
        shg_errf(&e, SHG_EINVAL, "the corpus is empty");
        goto fail;
    }
    if (shg_store_load(s->store, ids, nids, &s->train_cancel, &recs, &n, &e))
        goto fail;
    pthread_mutex_lock(&s->train_mu);
    j->nused = n;
    pthread_mutex_unlock(&s->train_mu);
    char qwant[1200];
    questions_dir(s, &cfg->c, j->questions, qwant, sizeof qwant);
    shg_train_opts o;
    shg_train_default_opts(&o);
    /* no question set named or configured: the shape table's, generated
     * from the finger states (every label must be a shape of it) */
    if (!qwant[0] && shg_paths_shapes(&table, &e))
        goto fail;
    o.shapes = table;
    if (shg_paths_training(NULL, qwant, qdir, sizeof qdir, wd, wa, sizeof wd, &e) ||
        shg_train_setup(qwant[0] ? qdir : NULL, wd, wa, &o, qs, &e))
        goto fail;
    o.mdl_alpha = j->mdl;
    o.keep_penetration = j->keep_penetration;
    o.progress = train_progress;
    o.progress_ctx = j;
    o.cancel = &s->train_cancel;
    o.corpus_name = "api";
    o.job = j->id;
    o.recording_ids = ids;
    o.nrecording_ids = nids;
    if (shg_train(recs, n, &o, &m, NULL, &e))
        goto fail;
    /* write it, load it back from disk (the file is what restarts will
     * serve), make it current on disk, then in memory */
    if (shg_store_save_model(s->store, m, path, sizeof path, &e) || srv_load_model(path, &nm, &e))
        goto fail;
    /* current in one step (a shared store: with the end of the job, in one
     * transaction); the first trained model keeps the one served until now
     * (the configured file) in the store too, so that rollback can return
     * to it */
    if (commit(s, j, path, &e))
        goto fail;
    path[0] = '\0'; /* current now: never removed below */
    char version[17];
    snprintf(version, sizeof version, "%s", nm->version);
    srv_swap_model(s, nm);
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
        /* a shared job: failed for everyone, or handed back to the queue
         * when this replica is stopping; a lost one belongs to another */
        if (j->shared && !atomic_load(&j->lost)) {
            int requeue = atomic_load(&s->stopping);
            shg_err fe;
            if (shg_store_job_finish(s->store, j->id, s->owner, requeue ? NULL : shown, &fe))
                shg_log(4, "training %s: cannot record its end in the store: %s", j->id, fe.msg);
            else if (requeue)
                shg_log(6, "training %s: handed back to the queue (shutting down)", j->id);
        }
    }
out:
    srv_model_release(nm);
    shg_model_free(m);
    shg_shapes_free(table);
    for (int k = 0; k <= SHG_NSTREAM; k++)
        shg_qset_free(qs[k]);
    for (int i = 0; i < n; i++)
        shg_recording_free(recs[i]);
    free(recs);
    free(ids);
    json_decref(listing);
    srv_cfg_release(cfg);
    return NULL;
}

/* Start j on the training thread (train_mu held, no job active); 0 when
 * it started, else j is kept as failed. */
static int launch(shg_server *s, train_job *j)
{
    snprintf(j->state, sizeof j->state, "queued");
    snprintf(j->stage, sizeof j->stage, "queued");
    if (!j->created)
        j->created = (double)time(NULL);
    /* the previous thread has finished (active is NULL): join it */
    if (s->train_thread_live) {
        pthread_join(s->train_thread, NULL);
        s->train_thread_live = 0;
    }
    if (s->njobs == 8) {
        srv_job_free(s->jobs[0]);
        memmove(s->jobs, s->jobs + 1, 7 * sizeof s->jobs[0]);
        s->njobs--;
    }
    s->jobs[s->njobs++] = j;
    s->active = j;
    if (!atomic_load(&s->stopping))
        atomic_store(&s->train_cancel, 0); /* a lost lease cancelled the last one */
    int rc = pthread_create(&s->train_thread, NULL, train_main, j);
    if (rc) {
        s->active = NULL;
        snprintf(j->state, sizeof j->state, "failed");
        snprintf(j->error, sizeof j->error, "cannot start the training thread");
    } else {
        s->train_thread_live = 1;
    }
    return rc;
}

void srv_job_free(train_job *j)
{
    if (j) {
        free(j->ids);
        free(j);
    }
}

/* ---- jobs of a shared store (cluster.c claims them) ---------------------- */

static enum MHD_Result store_unreachable(reqctx *c)
{
    shg_problem p;
    shg_problem_set(&p, 503, "store-unavailable", "The shared store cannot be reached", "",
                    "the PostgreSQL store cannot be reached; synthesis goes on with the served "
                    "model; retry this request later");
    return srv_respond_problem(c, &p, "Retry-After", "5");
}

/* j's options from a parsed request (its ids taken over, tq emptied). */
static void job_take_options(train_job *j, shg_train_request *tq)
{
    j->mdl = tq->mdl;
    j->keep_penetration = tq->keep_penetration;
    snprintf(j->questions, sizeof j->questions, "%s", tq->questions);
    j->ids = tq->ids;
    j->nids = tq->nids;
    free(tq->index);
    tq->ids = NULL;
    tq->index = NULL;
}

/* j's options from the store's copy of the request body (validated when
 * it was queued); 0 when they parse. */
static int options_of(train_job *j, const char *options)
{
    shg_train_request tq;
    shg_problem p;
    if (shg_request_parse_train(options, strlen(options), &tq, &p))
        return -1;
    free(j->ids);
    job_take_options(j, &tq);
    return 0;
}

static void job_of_store(const shg_store_job *sj, train_job *j)
{
    snprintf(j->id, sizeof j->id, "%s", sj->id);
    snprintf(j->state, sizeof j->state, "%s", sj->state);
    snprintf(j->stage, sizeof j->stage, "%s", sj->stage);
    snprintf(j->version, sizeof j->version, "%s", sj->version);
    snprintf(j->error, sizeof j->error, "%s", sj->error);
    snprintf(j->owner, sizeof j->owner, "%s", sj->owner);
    j->iter = sj->iteration;
    j->progress = sj->progress;
    j->ll_per_frame = sj->ll_per_frame;
    j->nused = sj->recordings;
    j->created = sj->created;
    j->started = sj->started;
    j->finished = sj->finished;
}

static enum MHD_Result train_shared(reqctx *c, train_job *j)
{
    shg_server *s = c->srv;
    shg_problem p;
    /* a random id: replicas queue jobs independently */
    unsigned char r[6] = {0};
    if (getentropy(r, sizeof r))
        memset(r, 0, sizeof r);
    snprintf(j->id, sizeof j->id, "train-%lld-%02x%02x%02x%02x%02x%02x", (long long)time(NULL),
             r[0], r[1], r[2], r[3], r[4], r[5]);
    snprintf(j->state, sizeof j->state, "queued");
    snprintf(j->stage, sizeof j->stage, "queued");
    j->created = (double)time(NULL);
    char *opts = malloc(c->body.len + 1);
    if (!opts) {
        srv_job_free(j);
        return srv_overloaded(c, "out of memory");
    }
    memcpy(opts, c->body.data ? c->body.data : "", c->body.len);
    opts[c->body.len] = '\0';
    char active[40];
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_store_job_enqueue(s->store, j->id, opts, active, &e);
    free(opts);
    if (st == SHG_ELIMIT) {
        srv_job_free(j);
        char loc[80];
        snprintf(loc, sizeof loc, "/v1/train/%s", active);
        shg_problem_set(&p, 409, "training-in-progress", "A training job is running", "",
                        "training job %s is queued or running in the cluster; wait for it "
                        "(GET %s)",
                        active, loc);
        return srv_respond_problem(c, &p, MHD_HTTP_HEADER_LOCATION, loc);
    }
    if (st) {
        shg_log(4, "training: cannot queue a job: %s", e.msg);
        srv_job_free(j);
        return store_unreachable(c);
    }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    job_json(j, &b);
    char loc[80];
    snprintf(loc, sizeof loc, "/v1/train/%s", j->id);
    srv_job_free(j);
    return srv_respond_json(c, 202, &b, MHD_HTTP_HEADER_LOCATION, loc);
}

static enum MHD_Result get_shared(reqctx *c)
{
    shg_problem p;
    shg_store_job sj;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_store_job_get(c->srv->store, c->item, &sj, &e);
    if (st == SHG_ENOTFOUND) {
        shg_problem_set(&p, 404, "not-found", "No such training job", "",
                        "no training job with this id in the cluster");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    if (st)
        return store_unreachable(c);
    train_job j = {0};
    job_of_store(&sj, &j);
    if (sj.options)
        options_of(&j, sj.options);
    shg_store_job_clear(&sj);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    job_json(&j, &b);
    free(j.ids);
    return srv_respond_json(c, 200, &b, NULL, NULL);
}

int srv_train_claimed(shg_server *s, const shg_store_job *sj)
{
    train_job *j = calloc(1, sizeof *j);
    if (!j)
        return 0;
    j->srv = s;
    j->shared = 1;
    job_of_store(sj, j);
    j->ll_per_frame = NAN;
    shg_err e;
    if (!sj->options || options_of(j, sj->options)) {
        shg_store_job_finish(s->store, sj->id, s->owner, "the job's options cannot be read", &e);
        srv_job_free(j);
        return 0;
    }
    pthread_mutex_lock(&s->train_mu);
    int rc = -1;
    if (!s->active) {
        rc = launch(s, j); /* j is in the job list now, failed or not */
    } else {
        srv_job_free(j);
    }
    pthread_mutex_unlock(&s->train_mu);
    if (rc) /* claimed but not started: back to the queue */
        shg_store_job_finish(s->store, sj->id, s->owner, NULL, &e);
    return rc == 0;
}

int srv_train_active(shg_server *s, shg_store_job *out)
{
    memset(out, 0, sizeof *out);
    pthread_mutex_lock(&s->train_mu);
    train_job *j = s->active;
    int have = j && j->shared && !atomic_load(&j->lost);
    if (have) {
        snprintf(out->id, sizeof out->id, "%s", j->id);
        snprintf(out->owner, sizeof out->owner, "%s", s->owner);
        snprintf(out->stage, sizeof out->stage, "%s", j->stage);
        out->iteration = j->iter;
        out->recordings = j->nused;
        out->progress = j->progress;
        out->ll_per_frame = j->ll_per_frame;
    }
    pthread_mutex_unlock(&s->train_mu);
    return have;
}

/* The heartbeat found the lease lost: stop the job, change nothing. */
void srv_train_lost(shg_server *s, const char *id)
{
    pthread_mutex_lock(&s->train_mu);
    if (s->active && !strcmp(s->active->id, id)) {
        atomic_store(&s->active->lost, 1);
        atomic_store(&s->train_cancel, 1);
    }
    pthread_mutex_unlock(&s->train_mu);
}

enum MHD_Result srv_route_train(reqctx *c)
{
    shg_server *s = c->srv;
    shg_problem p;
    if (c->is_item && shg_store_shared(s->store))
        return get_shared(c);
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
            shg_dbuf_clear(&b);
            shg_problem_set(&p, 404, "not-found", "No such training job", "",
                            "no training job with this id (the last 8 are kept)");
            return srv_respond_problem(c, &p, NULL, NULL);
        }
        return srv_respond_json(c, 200, &b, NULL, NULL);
    }
    /* options: {"recordings": [ids], "questions": "default" | NAME, "mdl": number,
     * "keep_penetration": bool},
     * parsed and validated in proto/; the ids must exist now, not only when
     * the job runs */
    shg_train_request tq;
    if (shg_request_parse_train(c->body.data, c->body.len, &tq, &p))
        return srv_respond_problem(c, &p, NULL, NULL);
    int count = shg_store_count(s->store);
    if (count < 0) {
        shg_train_request_clear(&tq);
        return store_unreachable(c);
    }
    for (int i = 0; i < tq.nids; i++)
        if (!shg_store_has(s->store, tq.ids[i])) {
            shg_problem_set(&p, 422, "invalid-field", "A field has the wrong type or value", "",
                            "no recording '%s' in the corpus", tq.ids[i]);
            snprintf(p.pointer, sizeof p.pointer, "/recordings/%d", tq.index[i]);
            shg_train_request_clear(&tq);
            return srv_respond_problem(c, &p, NULL, NULL);
        }
    train_job *j = calloc(1, sizeof *j);
    if (!j) {
        shg_train_request_clear(&tq);
        return srv_overloaded(c, "out of memory");
    }
    j->srv = s;
    j->ll_per_frame = NAN;
    memcpy(j->reqid, c->reqid, sizeof j->reqid);
    job_take_options(j, &tq);
    /* the recordings must exist now, not only when the job runs */
    if (count == 0) {
        srv_job_free(j);
        shg_problem_set(&p, 409, "empty-corpus", "The corpus is empty", "",
                        "upload recordings with POST /v1/recordings before training");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    if (shg_store_shared(s->store))
        return train_shared(c, j);
    pthread_mutex_lock(&s->train_mu);
    if (s->active) {
        char loc[80];
        snprintf(loc, sizeof loc, "/v1/train/%s", s->active->id);
        pthread_mutex_unlock(&s->train_mu);
        srv_job_free(j);
        shg_problem_set(&p, 409, "training-in-progress", "A training job is running", "",
                        "training job %s is still running; wait for it (GET %s)",
                        loc + strlen("/v1/train/"), loc);
        return srv_respond_problem(c, &p, MHD_HTTP_HEADER_LOCATION, loc);
    }
    static atomic_int seq;
    snprintf(j->id, sizeof j->id, "train-%lld-%d", (long long)time(NULL), atomic_fetch_add(&seq, 1));
    int rc = launch(s, j);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    job_json(j, &b);
    char loc[80];
    snprintf(loc, sizeof loc, "/v1/train/%s", j->id);
    pthread_mutex_unlock(&s->train_mu);
    if (rc)
        return srv_overloaded(c, "cannot start the training thread");
    return srv_respond_json(c, 202, &b, MHD_HTTP_HEADER_LOCATION, loc);
}
