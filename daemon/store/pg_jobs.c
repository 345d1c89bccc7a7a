/* pg_jobs.c - the PostgreSQL store (pg.h): training jobs: enqueue, claim
 * under a lease, heartbeat, finish, read. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log.h"
#include "pg.h"

/* ---- training jobs ------------------------------------------------------- */

shg_status shg_pg_job_enqueue(shg_store *b, const char *id, const char *options, char active[40],
                              shg_err *err)
{
    pg_store *s = (pg_store *)b;
    active[0] = '\0';
    const char *v[2] = {id, options};
    pthread_mutex_lock(&s->mu);
    shg_status st = shg_pg_tx_begin(s, err);
    if (!st) {
        /* the insert and its notification commit together */
        PGresult *r = PQexecParams(s->conn,
                                   "INSERT INTO shigusa_jobs (id, state, options) VALUES ($1, "
                                   "'queued', $2)",
                                   2, NULL, v, NULL, NULL, 0);
        if (!r || PQresultStatus(r) != PGRES_COMMAND_OK) {
            const char *code = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : NULL;
            if (code && !strcmp(code, "23505")) {
                st = SHG_ELIMIT; /* the one active job already exists */
            } else {
                shg_pg_errmsg(err, SHG_EIO, "the PostgreSQL store", s->conn, r);
                st = SHG_EIO;
            }
        }
        PQclear(r);
        if (!st && !shg_pg_tx_ok(s, "SELECT pg_notify('shigusa', 'job ' || $1)", 1, v, err))
            st = SHG_EIO;
        if (!st)
            st = shg_pg_tx_commit(s, err);
        else
            shg_pg_tx_rollback(s);
    }
    if (st == SHG_ELIMIT) {
        PGresult *r =
            shg_pg_run(s, "SELECT id FROM shigusa_jobs WHERE state IN ('queued', 'running')", 0,
                       NULL, NULL, NULL, 0, err);
        if (r && PQntuples(r) == 1)
            snprintf(active, 40, "%s", PQgetvalue(r, 0, 0));
        PQclear(r);
        shg_errf(err, SHG_ELIMIT, "training job %s is queued or running", active);
    }
    pthread_mutex_unlock(&s->mu);
    return st;
}

#define JOB_COLS                                                                                   \
    "id, state, stage, coalesce(owner, ''), coalesce(version, ''), coalesce(error, ''), "          \
    "iteration, recordings, attempts, progress, coalesce(ll, 'NaN'::float8), "                     \
    "extract(epoch from created), coalesce(extract(epoch from started), 0), "                      \
    "coalesce(extract(epoch from finished), 0), options"

static void job_row(const PGresult *r, int i, shg_store_job *j, int with_options)
{
    snprintf(j->id, sizeof j->id, "%s", PQgetvalue(r, i, 0));
    snprintf(j->state, sizeof j->state, "%s", PQgetvalue(r, i, 1));
    snprintf(j->stage, sizeof j->stage, "%s", PQgetvalue(r, i, 2));
    snprintf(j->owner, sizeof j->owner, "%s", PQgetvalue(r, i, 3));
    snprintf(j->version, sizeof j->version, "%s", PQgetvalue(r, i, 4));
    snprintf(j->error, sizeof j->error, "%s", PQgetvalue(r, i, 5));
    j->iteration = atoi(PQgetvalue(r, i, 6));
    j->recordings = atoi(PQgetvalue(r, i, 7));
    j->attempts = atoi(PQgetvalue(r, i, 8));
    j->progress = strtod(PQgetvalue(r, i, 9), NULL);
    j->ll_per_frame = strtod(PQgetvalue(r, i, 10), NULL);
    j->created = strtod(PQgetvalue(r, i, 11), NULL);
    j->started = strtod(PQgetvalue(r, i, 12), NULL);
    j->finished = strtod(PQgetvalue(r, i, 13), NULL);
    j->options = with_options ? strdup(PQgetvalue(r, i, 14)) : NULL;
}

shg_status shg_pg_job_claim(shg_store *b, const char *owner, int lease_s, shg_store_job *j,
                            shg_err *err)
{
    pg_store *s = (pg_store *)b;
    char lease[16], maxa[16];
    snprintf(lease, sizeof lease, "%d", lease_s);
    snprintf(maxa, sizeof maxa, "%d", MAX_ATTEMPTS);
    const char *v[3] = {owner, lease, maxa};
    pthread_mutex_lock(&s->mu);
    /* a job tried MAX_ATTEMPTS times already, whose lease ran out again,
     * fails instead of being tried forever */
    PGresult *r =
        shg_pg_run(s,
                   "UPDATE shigusa_jobs SET state = 'failed', finished = now(), lease_until = "
                   "NULL, error = 'training was interrupted ' || attempts || ' times (the "
                   "replicas running it stopped or lost their lease); start it again' WHERE "
                   "state = 'running' AND lease_until < now() AND attempts >= $1::integer",
                   1, v + 2, NULL, NULL, 0, err);
    PQclear(r);
    r = r ? shg_pg_run(
                s,
                "UPDATE shigusa_jobs SET state = 'running', owner = $1, lease_until = now() + "
                "make_interval(secs => $2::integer), attempts = attempts + 1, started = "
                "coalesce(started, now()), stage = 'starting' WHERE id = (SELECT id FROM "
                "shigusa_jobs WHERE state = 'queued' OR (state = 'running' AND lease_until < "
                "now()) ORDER BY created LIMIT 1 FOR UPDATE SKIP LOCKED) RETURNING " JOB_COLS,
                2, v, NULL, NULL, 0, err)
          : NULL;
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    shg_status st = SHG_OK;
    if (PQntuples(r) == 1)
        job_row(r, 0, j, 1);
    else
        st = SHG_ENOTFOUND;
    PQclear(r);
    if (!st && !j->options)
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
    return st;
}

shg_status shg_pg_job_heartbeat(shg_store *b, const shg_store_job *j, int lease_s, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    char lease[16], it[16], rec[16], prog[40], ll[40];
    snprintf(lease, sizeof lease, "%d", lease_s);
    snprintf(it, sizeof it, "%d", j->iteration);
    snprintf(rec, sizeof rec, "%d", j->recordings);
    snprintf(prog, sizeof prog, "%.6f", j->progress);
    if (isfinite(j->ll_per_frame))
        snprintf(ll, sizeof ll, "%.9g", j->ll_per_frame);
    const char *v[8] = {j->id, j->owner, lease, j->stage,
                        it,    rec,      prog,  isfinite(j->ll_per_frame) ? ll : NULL};
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        shg_pg_run(s,
                   "UPDATE shigusa_jobs SET lease_until = now() + make_interval(secs => "
                   "$3::integer), stage = $4, iteration = $5::integer, recordings = "
                   "$6::integer, progress = $7::float8, ll = $8::float8 WHERE id = $1 AND "
                   "owner = $2 AND state = 'running'",
                   8, v, NULL, NULL, 0, err);
    int n = r ? atoi(PQcmdTuples(r)) : 0;
    PQclear(r);
    PGresult *w = NULL;
    if (r && n == 0) /* just committed by its owner (a heartbeat racing the end) is no loss */
        w = shg_pg_run(s,
                       "SELECT 1 FROM shigusa_jobs WHERE id = $1 AND owner = $2 AND state = "
                       "'succeeded'",
                       2, v, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int done = w && PQntuples(w) == 1;
    PQclear(w);
    return n == 1 || done ? SHG_OK
                          : shg_errf(err, SHG_ENOTFOUND,
                                     "training job %s is no longer leased to %s", j->id, j->owner);
}

shg_status shg_pg_job_finish(shg_store *b, const char *id, const char *owner, const char *error,
                             shg_err *err)
{
    pg_store *s = (pg_store *)b;
    const char *v[3] = {id, owner, error};
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        error
            ? shg_pg_run(s,
                         "UPDATE shigusa_jobs SET state = 'failed', error = $3, finished = now(), "
                         "lease_until = NULL WHERE id = $1 AND owner = $2 AND state = 'running'",
                         3, v, NULL, NULL, 0, err)
            : shg_pg_run(
                  s,
                  "WITH q AS (UPDATE shigusa_jobs SET state = 'queued', owner = NULL, "
                  "lease_until = NULL, stage = 'queued' WHERE id = $1 AND owner = $2 AND state "
                  "= 'running' RETURNING id) SELECT pg_notify('shigusa', 'job ' || id) FROM q",
                  2, v, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    PQclear(r);
    return r ? SHG_OK : SHG_EIO;
}

shg_status shg_pg_job_get(shg_store *b, const char *id, shg_store_job *j, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    const char *v[1] = {id};
    pthread_mutex_lock(&s->mu);
    PGresult *r = shg_pg_run(s, "SELECT " JOB_COLS " FROM shigusa_jobs WHERE id = $1", 1, v, NULL,
                             NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    shg_status st = SHG_OK;
    if (PQntuples(r) == 1)
        job_row(r, 0, j, 1);
    else
        st = shg_errf(err, SHG_ENOTFOUND, "no training job '%.40s'", id);
    PQclear(r);
    return st;
}
