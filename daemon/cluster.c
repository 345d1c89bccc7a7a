/* cluster.c - a replica's agent for a shared store (docs/scale-out.md): one
 * thread that
 *   - swaps in the model the store makes current (on its NOTIFY at once,
 *     and by reading the pointer every second in case a notification was
 *     lost with a connection), with the same refcounted swap as a local
 *     training;
 *   - claims a queued job (or one whose lease expired) when this replica
 *     trains nothing, and runs it on the training thread;
 *   - renews the lease of the job it runs every third of job_lease_s, and
 *     stops that job when the lease turns out to be lost.
 * It never blocks synthesis: requests only read the served model. */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "log.h"
#include "server_impl.h"

/* Serve the store's current model if it is not the one served. */
static void sync_model(shg_server *s)
{
    char v[17];
    if (shg_store_current_version(s->store, v) < 0 || !v[0])
        return;
    modelref *m = srv_take_model(s);
    int same = m && !strcmp(m->version, v);
    srv_model_release(m);
    if (same)
        return;
    char path[1400];
    if (!shg_store_current(s->store, path, sizeof path))
        return;
    modelref *nm = NULL;
    shg_err e;
    shg_err_clear(&e);
    if (srv_load_model(path, &nm, &e)) {
        shg_log(3, "cluster: the store's current model %s cannot be loaded, still serving the "
                   "last one: %s",
                v, e.msg);
        return;
    }
    char nv[17];
    snprintf(nv, sizeof nv, "%s", nm->version);
    srv_swap_model(s, nm);
    shg_log(6, "cluster: serving model %s, made current in the store", nv);
    /* the cache keeps what the store keeps */
    cfgref *cf = srv_take_cfg(s);
    shg_store_prune(s->store, cf->c.keep_models);
    srv_cfg_release(cf);
}

static void maybe_claim(shg_server *s, int lease_s)
{
    pthread_mutex_lock(&s->train_mu);
    int busy = s->active != NULL;
    pthread_mutex_unlock(&s->train_mu);
    if (busy || atomic_load(&s->stopping))
        return;
    shg_store_job j;
    shg_err e;
    shg_err_clear(&e);
    if (shg_store_job_claim(s->store, s->owner, lease_s, &j, &e))
        return;
    shg_log(6, "cluster: training job %s claimed by this replica (attempt %d)", j.id, j.attempts);
    srv_train_claimed(s, &j);
    shg_store_job_clear(&j);
}

static void heartbeat(shg_server *s, int lease_s)
{
    shg_store_job j;
    if (!srv_train_active(s, &j))
        return;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_store_job_heartbeat(s->store, &j, lease_s, &e);
    if (st == SHG_ENOTFOUND) {
        shg_log(4, "cluster: %s; stopping it here", e.msg);
        srv_train_lost(s, j.id);
    }
}

static void *agent_main(void *arg)
{
    shg_server *s = arg;
    cfgref *cf = srv_take_cfg(s);
    int lease_s = cf->c.job_lease_s;
    srv_cfg_release(cf);
    double last_sync = 0, last_beat = 0;
    while (!atomic_load(&s->stopping)) {
        char what[128];
        int r = shg_store_wait(s->store, 200, what, sizeof what);
        double now = shg_now();
        if (r == 1 || now - last_sync >= 1.0) {
            last_sync = now;
            sync_model(s);
            maybe_claim(s, lease_s);
        }
        if (now - last_beat >= lease_s / 3.0) {
            last_beat = now;
            heartbeat(s, lease_s);
        }
    }
    return NULL;
}

void srv_cluster_start(shg_server *s)
{
    if (!shg_store_shared(s->store))
        return;
    if (pthread_create(&s->agent_thread, NULL, agent_main, s) == 0)
        s->agent_live = 1;
    else
        shg_log(3, "cluster: cannot start the store's agent thread: this replica will not "
                   "follow model changes or train");
}

/* After s->stopping is set. */
void srv_cluster_stop(shg_server *s)
{
    if (s->agent_live)
        pthread_join(s->agent_thread, NULL);
    s->agent_live = 0;
}
