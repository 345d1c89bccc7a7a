/*
 * pg.h - the PostgreSQL store's own parts (pg.c: open, close,
 * notifications and the operations table; pg_conn.c: connections,
 * statements and the schema; pg_corpus.c: recordings; pg_models.c: models
 * and the pointer; pg_jobs.c: training jobs).  Private to those files.
 *
 * The PostgreSQL store (store.h): corpus, models, the model
 * pointer and the training jobs in tables every replica shares; models are
 * fetched into the local cache STATE/models to be served from a file.
 *
 * Two connections: `conn` for the operations (one mutex: the daemon's
 * database traffic is small - uploads, listings, a pointer read a second,
 * a heartbeat) and `lconn`, the listening connection of shg_store_wait,
 * used by one thread only (the cluster agent).  A lost connection is
 * reopened on the next use, never more often than the backoff allows
 * (0.1 s doubling to 5 s), so that a database that is down costs a failed
 * call, not a stalled one.  The schema is versioned (shigusa_schema) and
 * migrated under an advisory lock, so replicas starting together migrate
 * once.
 */
#ifndef SHG_STORE_PG_H
#define SHG_STORE_PG_H

#include <libpq-fe.h>
#include <pthread.h>
#include <stdatomic.h>

#include "backend.h"
#include "common.h"

#define RECORDING_CAP ((size_t)1 << 31)
#define BACKOFF_MIN 0.1
#define BACKOFF_MAX 5.0
/* pg_advisory_xact_lock keys: the migration, the corpus' frame rate check */
#define LOCK_MIGRATE 0x73686773LL
#define LOCK_CORPUS 0x73686763LL
/* Jobs tried this often (replicas died or lost the lease each time) fail. */
#define MAX_ATTEMPTS 3

typedef struct {
    shg_store base;
    pthread_mutex_t mu; /* conn, next_try, backoff, last_current */
    PGconn *conn;
    double next_try, backoff;
    PGconn *lconn; /* the agent's thread only */
    double lnext_try, lbackoff;
    char conninfo[2048];
    char password[512];
    char dir[1024], models[1100];
    char last_current[17]; /* the last current version read (served when down) */
    atomic_int up;
    atomic_ullong reconnects;
    int was_up, ever_up;
} pg_store;

/* ---- pg_conn.c: connections and statements (s->mu held, but for the
 * listening connection's own thread) */
PGconn *shg_pg_connect(pg_store *s, shg_err *err);
PGconn *shg_pg_conn_get(pg_store *s, shg_err *err);
shg_status shg_pg_migrate(pg_store *s, shg_err *err);
void shg_pg_errmsg(shg_err *err, shg_status code, const char *what, const PGconn *c,
                   const PGresult *r);
int shg_pg_lost(pg_store *s);
PGresult *shg_pg_run(pg_store *s, const char *sql, int n, const char *const *vals, const int *lens,
                     const int *fmts, int binary, shg_err *err);
PGresult *shg_pg_tx(pg_store *s, const char *sql, int n, const char *const *vals, const int *lens,
                    const int *fmts, int binary, shg_err *err);
int shg_pg_tx_ok(pg_store *s, const char *sql, int n, const char *const *vals, shg_err *err);
shg_status shg_pg_tx_begin(pg_store *s, shg_err *err);
void shg_pg_tx_rollback(pg_store *s);
shg_status shg_pg_tx_commit(pg_store *s, shg_err *err);

/* ---- the operations (the table in pg.c) */
shg_status shg_pg_add(shg_store *b, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                      shg_err *err);
shg_status shg_pg_list(shg_store *b, shg_dbuf *out);
shg_status shg_pg_get(shg_store *b, const char *id, char **data, size_t *len, shg_err *err);
shg_status shg_pg_delete(shg_store *b, const char *id, shg_err *err);
shg_status shg_pg_load(shg_store *b, const char *const *ids, int n, const atomic_int *cancel,
                       shg_recording ***recs, int *count, shg_err *err);
int shg_pg_has(shg_store *b, const char *id);
int shg_pg_count(shg_store *b);
shg_status shg_pg_save_model(shg_store *b, const shg_model *m, char *path, size_t cap,
                             shg_err *err);
int shg_pg_current(shg_store *b, char *path, size_t cap);
int shg_pg_previous(shg_store *b, char *path, size_t cap);
int shg_pg_current_version(shg_store *b, char version[17]);
shg_status shg_pg_commit_model(shg_store *b, const char *path, const shg_model *base,
                               const char *job, const char *owner, shg_err *err);
shg_status shg_pg_set_current(shg_store *b, const char *path, shg_err *err);
shg_status shg_pg_rollback(shg_store *b, shg_err *err);
int shg_pg_prune(shg_store *b, int keep);
shg_status shg_pg_models(shg_store *b, shg_store_model **list, int *n, shg_err *err);
shg_status shg_pg_model_file(shg_store *b, const char *version, char *path, size_t cap,
                             shg_err *err);
shg_status shg_pg_activate(shg_store *b, const char *version, shg_err *err);
shg_status shg_pg_job_enqueue(shg_store *b, const char *id, const char *options, char active[40],
                              shg_err *err);
shg_status shg_pg_job_claim(shg_store *b, const char *owner, int lease_s, shg_store_job *j,
                            shg_err *err);
shg_status shg_pg_job_heartbeat(shg_store *b, const shg_store_job *j, int lease_s, shg_err *err);
shg_status shg_pg_job_finish(shg_store *b, const char *id, const char *owner, const char *error,
                             shg_err *err);
shg_status shg_pg_job_get(shg_store *b, const char *id, shg_store_job *j, shg_err *err);

#endif
