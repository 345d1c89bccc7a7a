/* store_pg.c - the PostgreSQL store (store.h): corpus, models, the model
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
 * once. */
#include <dirent.h>
#include <errno.h>
#include <libpq-fe.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "fileio.h"
#include "pool.h"
#include "server.h"
#include "store_impl.h"

#define RECORDING_CAP ((size_t)1 << 31)
#define BACKOFF_MIN 0.1
#define BACKOFF_MAX 5.0
/* pg_advisory_xact_lock keys: the migration, the corpus' frame rate check */
#define LOCK_MIGRATE 0x73686773LL
#define LOCK_CORPUS 0x73686763LL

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

/* ---- the schema ---------------------------------------------------------- */

/* Migration k (1-based) takes the schema from version k-1 to k.  Append,
 * never edit: a database at version k has run exactly the first k. */
static const char *const migrations[] = {
    /* 1: the first schema */
    "CREATE TABLE shigusa_recordings ("
    "  id text PRIMARY KEY,"
    "  body bytea NOT NULL,"
    "  frames integer NOT NULL,"
    "  fps double precision NOT NULL,"
    "  seconds double precision NOT NULL,"
    "  labels text NOT NULL,"
    "  size bigint NOT NULL,"
    "  created timestamptz NOT NULL DEFAULT now());"
    "CREATE TABLE shigusa_models ("
    "  version text PRIMARY KEY,"
    "  body bytea NOT NULL,"
    "  size bigint NOT NULL,"
    "  created timestamptz NOT NULL DEFAULT clock_timestamp());"
    "CREATE TABLE shigusa_pointer ("
    "  one boolean PRIMARY KEY DEFAULT true CHECK (one),"
    "  current text REFERENCES shigusa_models,"
    "  previous text REFERENCES shigusa_models,"
    "  changed timestamptz);"
    "INSERT INTO shigusa_pointer DEFAULT VALUES;"
    "CREATE TABLE shigusa_jobs ("
    "  id text PRIMARY KEY,"
    "  state text NOT NULL CHECK (state IN ('queued','running','succeeded','failed')),"
    "  options text NOT NULL,"
    "  owner text,"
    "  lease_until timestamptz,"
    "  attempts integer NOT NULL DEFAULT 0,"
    "  stage text NOT NULL DEFAULT 'queued',"
    "  iteration integer NOT NULL DEFAULT 0,"
    "  progress double precision NOT NULL DEFAULT 0,"
    "  ll double precision,"
    "  recordings integer NOT NULL DEFAULT 0,"
    "  version text,"
    "  error text,"
    "  created timestamptz NOT NULL DEFAULT now(),"
    "  started timestamptz,"
    "  finished timestamptz);"
    /* at most one queued or running job in the whole cluster */
    "CREATE UNIQUE INDEX shigusa_one_active_job ON shigusa_jobs ((true))"
    "  WHERE state IN ('queued','running');",
};
#define NMIGRATIONS ((int)(sizeof migrations / sizeof migrations[0]))

/* Jobs tried this often (replicas died or lost the lease each time) fail. */
#define MAX_ATTEMPTS 3

/* ---- connections ------------------------------------------------------- */

static PGconn *connect_db(pg_store *s, shg_err *err)
{
    const char *keys[6], *vals[6];
    int k = 0;
    keys[k] = "dbname", vals[k++] = s->conninfo;
    keys[k] = "application_name", vals[k++] = "shigusad";
    keys[k] = "connect_timeout", vals[k++] = "3";
    if (s->password[0])
        keys[k] = "password", vals[k++] = s->password;
    keys[k] = NULL, vals[k] = NULL;
    PGconn *c = PQconnectdbParams(keys, vals, 1);
    if (!c) {
        shg_errf(err, SHG_ENOMEM, "out of memory connecting to PostgreSQL");
        return NULL;
    }
    if (PQstatus(c) != CONNECTION_OK) {
        char msg[400];
        snprintf(msg, sizeof msg, "%s", PQerrorMessage(c));
        size_t n = strlen(msg);
        while (n && (msg[n - 1] == '\n' || msg[n - 1] == ' '))
            msg[--n] = '\0';
        shg_errf(err, SHG_EIO, "cannot connect to the PostgreSQL store: %s", msg);
        PQfinish(c);
        return NULL;
    }
    /* short statements only: never wait minutes on a lock; no NOTICE
     * chatter ("relation already exists, skipping") on stderr */
    PQclear(PQexec(c, "SET statement_timeout = '30s'; SET lock_timeout = '10s'; "
                      "SET client_min_messages = warning"));
    return c;
}

static void errmsg(shg_err *err, shg_status code, const char *what, const PGconn *c,
                   const PGresult *r)
{
    char msg[400];
    snprintf(msg, sizeof msg, "%s", r ? PQresultErrorMessage(r) : PQerrorMessage(c));
    size_t n = strlen(msg);
    while (n && (msg[n - 1] == '\n' || msg[n - 1] == ' '))
        msg[--n] = '\0';
    shg_errf(err, code, "%s: %s", what, msg[0] ? msg : "the PostgreSQL store failed");
}

static void mark(pg_store *s, int up)
{
    if (up && !s->was_up && s->ever_up)
        atomic_fetch_add(&s->reconnects, 1);
    if (up && !s->was_up && s->ever_up)
        shg_log(6, "store: the PostgreSQL store can be reached again");
    s->ever_up |= up;
    s->was_up = up;
    atomic_store(&s->up, up);
}

/* The operations' connection, opened when needed (s->mu held). */
static PGconn *conn_get(pg_store *s, shg_err *err)
{
    if (s->conn && PQstatus(s->conn) == CONNECTION_OK)
        return s->conn;
    if (s->conn) {
        PQfinish(s->conn);
        s->conn = NULL;
    }
    double now = shg_now();
    if (now < s->next_try) {
        shg_errf(err, SHG_EIO, "the PostgreSQL store cannot be reached (retrying in %.1f s)",
                 s->next_try - now);
        return NULL;
    }
    s->conn = connect_db(s, err);
    if (!s->conn) {
        s->backoff = s->backoff > 0 ? fmin(2 * s->backoff, BACKOFF_MAX) : BACKOFF_MIN;
        s->next_try = now + s->backoff;
        mark(s, 0);
        return NULL;
    }
    mark(s, 1);
    s->backoff = 0;
    return s->conn;
}

/* After a failed statement: was the connection lost (then it is dropped and
 * the call may be retried on a new one)? */
static int lost(pg_store *s)
{
    if (s->conn && PQstatus(s->conn) != CONNECTION_OK) {
        PQfinish(s->conn);
        s->conn = NULL;
        mark(s, 0);
        return 1;
    }
    return 0;
}

/* Run one statement (s->mu held); NULL with err set on failure.  A lost
 * connection is reopened and the statement run again once: every single
 * statement here may run twice without harm. */
static PGresult *run(pg_store *s, const char *sql, int n, const char *const *vals,
                     const int *lens, const int *fmts, int binary, shg_err *err)
{
    for (int attempt = 0; attempt < 2; attempt++) {
        PGconn *c = conn_get(s, err);
        if (!c)
            return NULL;
        PGresult *r = PQexecParams(c, sql, n, NULL, vals, lens, fmts, binary);
        ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
        if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) {
            atomic_store(&s->up, 1); /* the database answers (whatever wait() saw) */
            return r;
        }
        if (!lost(s) || attempt == 1) {
            errmsg(err, SHG_EIO, "the PostgreSQL store", c, r);
            PQclear(r);
            return NULL;
        }
        PQclear(r);
        s->next_try = 0; /* reconnect at once for the retry */
    }
    return NULL;
}

/* Within a transaction: no retry (the transaction is gone with its
 * connection); the caller rolls back. */
static PGresult *tx(pg_store *s, const char *sql, int n, const char *const *vals,
                    const int *lens, const int *fmts, int binary, shg_err *err)
{
    PGresult *r = PQexecParams(s->conn, sql, n, NULL, vals, lens, fmts, binary);
    ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK)
        return r;
    errmsg(err, SHG_EIO, "the PostgreSQL store", s->conn, r);
    PQclear(r);
    lost(s);
    return NULL;
}

static int tx_ok(pg_store *s, const char *sql, int n, const char *const *vals, shg_err *err)
{
    PGresult *r = tx(s, sql, n, vals, NULL, NULL, 0, err);
    PQclear(r);
    return r != NULL;
}

static shg_status tx_begin(pg_store *s, shg_err *err)
{
    for (int attempt = 0; attempt < 2; attempt++) {
        if (!conn_get(s, err))
            return SHG_EIO;
        PGresult *r = PQexec(s->conn, "BEGIN");
        int ok = r && PQresultStatus(r) == PGRES_COMMAND_OK;
        PQclear(r);
        if (ok)
            return SHG_OK;
        if (!lost(s) || attempt == 1)
            break;
        s->next_try = 0;
    }
    return shg_errf(err, SHG_EIO, "the PostgreSQL store cannot begin a transaction");
}

static void tx_rollback(pg_store *s)
{
    if (s->conn && PQstatus(s->conn) == CONNECTION_OK)
        PQclear(PQexec(s->conn, "ROLLBACK"));
}

static shg_status tx_commit(pg_store *s, shg_err *err)
{
    PGresult *r = PQexec(s->conn, "COMMIT");
    int ok = r && PQresultStatus(r) == PGRES_COMMAND_OK;
    if (!ok)
        errmsg(err, SHG_EIO, "the PostgreSQL store could not commit", s->conn, r);
    PQclear(r);
    if (!ok)
        lost(s);
    return ok ? SHG_OK : SHG_EIO;
}

static shg_status migrate(pg_store *s, shg_err *err)
{
    shg_status st = tx_begin(s, err);
    if (st)
        return st;
    char lock[40];
    snprintf(lock, sizeof lock, "%lld", LOCK_MIGRATE);
    const char *v[1] = {lock};
    PGresult *r = NULL;
    if (!tx_ok(s, "SELECT pg_advisory_xact_lock($1::bigint)", 1, v, err) ||
        !tx_ok(s, "CREATE TABLE IF NOT EXISTS shigusa_schema (version integer NOT NULL)", 0, NULL,
               err) ||
        !(r = tx(s, "SELECT coalesce(max(version), 0) FROM shigusa_schema", 0, NULL, NULL, NULL,
                 0, err))) {
        tx_rollback(s);
        return SHG_EIO;
    }
    int have = atoi(PQgetvalue(r, 0, 0));
    PQclear(r);
    if (have > NMIGRATIONS) {
        tx_rollback(s);
        return shg_errf(err, SHG_EINVAL,
                        "the PostgreSQL store's schema is version %d, newer than this shigusad "
                        "knows (%d): upgrade shigusad on this host",
                        have, NMIGRATIONS);
    }
    for (int k = have; k < NMIGRATIONS; k++) {
        char ver[16];
        snprintf(ver, sizeof ver, "%d", k + 1);
        const char *vv[1] = {ver};
        PGresult *m = PQexec(s->conn, migrations[k]);
        int ok = m && PQresultStatus(m) == PGRES_COMMAND_OK;
        if (!ok)
            errmsg(err, SHG_EIO, "migrating the PostgreSQL store's schema", s->conn, m);
        PQclear(m);
        if (!ok || !tx_ok(s, "INSERT INTO shigusa_schema VALUES ($1::integer)", 1, vv, err)) {
            tx_rollback(s);
            return SHG_EIO;
        }
        shg_log(6, "store: PostgreSQL schema migrated to version %d", k + 1);
    }
    return tx_commit(s, err);
}

/* ---- open / close ---------------------------------------------------------- */

static const shg_store_ops pg_ops;

static int has_password(const char *spec, shg_err *err)
{
    char *msg = NULL;
    PQconninfoOption *o = PQconninfoParse(spec, &msg);
    if (!o) {
        shg_errf(err, SHG_EINVAL, "store: not a PostgreSQL connection string or URI: %s",
                 msg ? msg : "cannot parse it");
        PQfreemem(msg);
        return -1;
    }
    int has = 0;
    for (PQconninfoOption *p = o; p->keyword; p++)
        if (!strcmp(p->keyword, "password") && p->val && p->val[0])
            has = 1;
    PQconninfoFree(o);
    return has;
}

shg_status shg_store_pg_check(const char *conninfo, const char *password_file, shg_err *err)
{
    int hp = has_password(conninfo, err);
    if (hp < 0)
        return SHG_EINVAL;
    if (hp)
        return shg_errf(err, SHG_EINVAL,
                        "store: the connection string holds a password; put it in the file "
                        "named by store_password_file instead (the configuration is readable "
                        "by more people than a secret should be)");
    if (strlen(conninfo) >= sizeof((pg_store *)0)->conninfo)
        return shg_errf(err, SHG_EINVAL, "store: the connection string is too long");
    if (password_file && password_file[0] && access(password_file, R_OK) != 0)
        return shg_errf(err, SHG_EIO, "store_password_file %s: %s", password_file,
                        strerror(errno));
    return SHG_OK;
}

shg_status shg_store_pg_open(const char *conninfo, const char *password_file, const char *dir,
                             shg_store **out, shg_err *err)
{
    *out = NULL;
    shg_status cst = shg_store_pg_check(conninfo, NULL, err);
    if (cst)
        return cst;
    pg_store *s = calloc(1, sizeof *s);
    if (!s)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    s->base.ops = &pg_ops;
    pthread_mutex_init(&s->mu, NULL);
    snprintf(s->conninfo, sizeof s->conninfo, "%s", conninfo);
    snprintf(s->dir, sizeof s->dir, "%s", dir);
    snprintf(s->models, sizeof s->models, "%s/models", dir);
    atomic_init(&s->up, 0);
    atomic_init(&s->reconnects, 0);
    shg_status st = SHG_OK;
    if (password_file && password_file[0]) {
        char *data = NULL;
        size_t n = 0;
        st = shg_file_read(password_file, sizeof s->password - 1, &data, &n, err);
        if (st) {
            shg_err_prefix(err, "store_password_file");
        } else {
            while (n && (data[n - 1] == '\n' || data[n - 1] == '\r'))
                n--;
            memcpy(s->password, data, n);
            s->password[n] = '\0';
            free(data);
        }
    }
    if (!st)
        st = shg_mkdirs(s->models, err);
    if (st) {
        pthread_mutex_destroy(&s->mu);
        free(s);
        return st;
    }
    shg_dir_clean_tmp(s->models);
    /* the version current when this replica last reached the store */
    char p[1200], *data = NULL;
    size_t n = 0;
    snprintf(p, sizeof p, "%s/pg-current", s->dir);
    if (shg_file_read(p, 64, &data, &n, NULL) == SHG_OK) {
        while (n && (data[n - 1] == '\n' || data[n - 1] == ' '))
            n--;
        if (n == 16)
            snprintf(s->last_current, sizeof s->last_current, "%.16s", data);
        free(data);
    }
    /* reachable now: migrate (a schema that cannot be migrated is fatal);
     * unreachable: start down and serve from the cache */
    shg_err e;
    shg_err_clear(&e);
    pthread_mutex_lock(&s->mu);
    if (conn_get(s, &e)) {
        st = migrate(s, err);
    } else {
        shg_log(4, "store: %s; serving from the local cache until it can be reached", e.msg);
    }
    pthread_mutex_unlock(&s->mu);
    if (st) {
        s->base.ops->close(&s->base);
        return st;
    }
    *out = &s->base;
    return SHG_OK;
}

static void pg_close(shg_store *b)
{
    pg_store *s = (pg_store *)b;
    if (s->conn)
        PQfinish(s->conn);
    if (s->lconn)
        PQfinish(s->lconn);
    pthread_mutex_destroy(&s->mu);
    memset(s->password, 0, sizeof s->password);
    free(s);
}

static const char *pg_dir(const shg_store *b)
{
    return ((const pg_store *)b)->dir;
}

static int pg_up(const shg_store *b)
{
    return atomic_load(&((const pg_store *)b)->up);
}

static unsigned long long pg_reconnects(const shg_store *b)
{
    return atomic_load(&((const pg_store *)b)->reconnects);
}

/* ---- recordings --------------------------------------------------------- */

static shg_status pg_add(shg_store *b, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                         shg_err *err)
{
    pg_store *s = (pg_store *)b;
    shg_dbuf d;
    shg_dbuf_init(&d, RECORDING_CAP);
    char *labels = shg_store_labels_json(r);
    if (shg_recording_to_json(r, 6, &d) || !labels) {
        shg_dbuf_free(&d);
        free(labels);
        return shg_errf(err, SHG_ENOMEM, "out of memory storing the recording");
    }
    *size = d.len;
    char frames[24], fps[40], secs[40], sz[24], lock[40];
    snprintf(frames, sizeof frames, "%d", r->nframes);
    snprintf(fps, sizeof fps, "%.17g", r->fps);
    snprintf(secs, sizeof secs, "%.17g", r->nframes / r->fps);
    snprintf(sz, sizeof sz, "%zu", d.len);
    snprintf(lock, sizeof lock, "%lld", LOCK_CORPUS);
    pthread_mutex_lock(&s->mu);
    shg_status st = tx_begin(s, err);
    PGresult *q = NULL;
    const char *lv[1] = {lock};
    if (!st && (!tx_ok(s, "SELECT pg_advisory_xact_lock($1::bigint)", 1, lv, err) ||
                !(q = tx(s, "SELECT fps FROM shigusa_recordings LIMIT 1", 0, NULL, NULL, NULL, 0,
                         err))))
        st = SHG_EIO;
    if (!st && PQntuples(q) == 1 && strtod(PQgetvalue(q, 0, 0), NULL) != r->fps) {
        double have = strtod(PQgetvalue(q, 0, 0), NULL);
        st = shg_errf(err, SHG_EINVAL,
                      "the corpus is at %g fps and this recording at %g; a model is trained at "
                      "one frame rate: resample the recording to %g fps",
                      have, r->fps, have);
    }
    PQclear(q);
    if (!st) {
        shg_store_new_id(id);
        const char *v[7] = {id, d.data, frames, fps, secs, labels, sz};
        int lens[7] = {0, (int)d.len, 0, 0, 0, 0, 0}, fmts[7] = {0, 1, 0, 0, 0, 0, 0};
        /* a 64-bit random id never repeats in practice; a collision is an
         * error (the primary key), never an overwrite */
        PGresult *ins = tx(s,
                           "INSERT INTO shigusa_recordings (id, body, frames, fps, seconds, labels, "
                           "size) VALUES ($1, $2, $3::integer, $4::float8, $5::float8, $6, "
                           "$7::bigint)",
                           7, v, lens, fmts, 0, err);
        st = ins ? SHG_OK : SHG_EIO;
        PQclear(ins);
    }
    if (!st)
        st = tx_commit(s, err);
    else
        tx_rollback(s);
    pthread_mutex_unlock(&s->mu);
    shg_dbuf_free(&d);
    free(labels);
    return st;
}

static shg_status pg_list(shg_store *b, shg_dbuf *out)
{
    pg_store *s = (pg_store *)b;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s,
                      "SELECT id, frames, seconds, labels, size FROM shigusa_recordings ORDER BY "
                      "id COLLATE \"C\"",
                      0, NULL, NULL, NULL, 0, &e);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int n = PQntuples(r);
    shg_dbuf_printf(out, "{\"count\":%d,\"recordings\":[", n);
    for (int i = 0; i < n; i++)
        shg_dbuf_printf(out,
                        "%s{\"id\":\"%s\",\"frames\":%s,\"seconds\":%.3f,\"labels\":%s,\"size\":%s}",
                        i ? "," : "", PQgetvalue(r, i, 0), PQgetvalue(r, i, 1),
                        strtod(PQgetvalue(r, i, 2), NULL), PQgetvalue(r, i, 3),
                        PQgetvalue(r, i, 4));
    PQclear(r);
    return shg_dbuf_puts(out, "]}\n");
}

/* The body of recording id (binary), or NULL: *st says why. */
static PGresult *fetch_body(pg_store *s, const char *id, shg_status *st, shg_err *err)
{
    if (!shg_store_valid_id(id)) {
        *st = shg_errf(err, SHG_ENOTFOUND, "no recording with that id");
        return NULL;
    }
    const char *v[1] = {id};
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, "SELECT body FROM shigusa_recordings WHERE id = $1", 1, v, NULL, NULL, 1,
                      err);
    pthread_mutex_unlock(&s->mu);
    if (!r) {
        *st = SHG_EIO;
        return NULL;
    }
    if (PQntuples(r) != 1) {
        PQclear(r);
        *st = shg_errf(err, SHG_ENOTFOUND, "no recording '%s' in the corpus", id);
        return NULL;
    }
    *st = SHG_OK;
    return r;
}

static shg_status pg_get(shg_store *b, const char *id, char **data, size_t *len, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    *data = NULL;
    shg_status st;
    PGresult *r = fetch_body(s, id, &st, err);
    if (!r)
        return st;
    size_t n = (size_t)PQgetlength(r, 0, 0);
    char *d = malloc(n + 1);
    if (!d) {
        PQclear(r);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    memcpy(d, PQgetvalue(r, 0, 0), n);
    d[n] = '\0';
    PQclear(r);
    *data = d;
    *len = n;
    return SHG_OK;
}

static shg_status pg_delete(shg_store *b, const char *id, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    if (!shg_store_valid_id(id))
        return shg_errf(err, SHG_ENOTFOUND, "no recording with that id");
    const char *v[1] = {id};
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, "DELETE FROM shigusa_recordings WHERE id = $1", 1, v, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int gone = atoi(PQcmdTuples(r));
    PQclear(r);
    return gone ? SHG_OK : shg_errf(err, SHG_ENOTFOUND, "no recording '%s'", id);
}

static shg_status pg_load(shg_store *b, const char *const *ids, int n, const atomic_int *cancel,
                          shg_recording ***recs, int *count, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    *recs = NULL;
    *count = 0;
    /* the ids first (all of them, or check the given ones), then one body
     * at a time: never the whole corpus in one result */
    PGresult *list = NULL;
    int total = n;
    if (n == 0) {
        pthread_mutex_lock(&s->mu);
        list = run(s, "SELECT id FROM shigusa_recordings ORDER BY id COLLATE \"C\"", 0, NULL,
                   NULL, NULL, 0, err);
        pthread_mutex_unlock(&s->mu);
        if (!list)
            return SHG_EIO;
        total = PQntuples(list);
        if (total == 0) {
            PQclear(list);
            return shg_errf(err, SHG_EINVAL, "the corpus is empty: upload recordings first");
        }
    }
    shg_recording **r = calloc((size_t)total, sizeof *r);
    shg_status st = r ? SHG_OK : shg_errf(err, SHG_ENOMEM, "out of memory");
    for (int i = 0; !st && i < total; i++) {
        if (cancel && atomic_load(cancel)) {
            st = shg_errf(err, SHG_ECANCELED, "training cancelled");
            break;
        }
        const char *id = n > 0 ? ids[i] : PQgetvalue(list, i, 0);
        PGresult *body = fetch_body(s, id, &st, err);
        if (!body)
            break;
        st = shg_recording_parse(PQgetvalue(body, 0, 0), (size_t)PQgetlength(body, 0, 0), NULL,
                                 &r[i], err);
        if (st)
            shg_err_prefix(err, id);
        PQclear(body);
    }
    PQclear(list);
    if (st) {
        shg_store_free_recordings(r, total);
        return st;
    }
    *recs = r;
    *count = total;
    return SHG_OK;
}

static int pg_has(shg_store *b, const char *id)
{
    pg_store *s = (pg_store *)b;
    if (!shg_store_valid_id(id))
        return 0;
    const char *v[1] = {id};
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, "SELECT 1 FROM shigusa_recordings WHERE id = $1", 1, v, NULL, NULL, 0, &e);
    pthread_mutex_unlock(&s->mu);
    int has = r && PQntuples(r) == 1;
    PQclear(r);
    return has;
}

static int pg_count(shg_store *b)
{
    pg_store *s = (pg_store *)b;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, "SELECT count(*) FROM shigusa_recordings", 0, NULL, NULL, NULL, 0, &e);
    pthread_mutex_unlock(&s->mu);
    int n = r ? atoi(PQgetvalue(r, 0, 0)) : -1;
    PQclear(r);
    return n;
}

/* ---- models ----------------------------------------------------------- */

static void model_path(const pg_store *s, const char *version, char *path, size_t cap)
{
    snprintf(path, cap, "%s/%s.shg", s->models, version);
}

static int valid_version(const char *v)
{
    if (strlen(v) != 16)
        return 0;
    for (int i = 0; i < 16; i++)
        if (!((v[i] >= '0' && v[i] <= '9') || (v[i] >= 'a' && v[i] <= 'f')))
            return 0;
    return 1;
}

/* The version of a local model file: its name (models/VERSION.shg). */
static int version_of(const char *path, char v[17])
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    size_t n = strlen(b);
    if (n != 20 || strcmp(b + 16, ".shg"))
        return 0;
    snprintf(v, 17, "%.16s", b);
    return valid_version(v);
}

static shg_status pg_save_model(shg_store *b, const shg_model *m, char *path, size_t cap,
                                shg_err *err)
{
    pg_store *s = (pg_store *)b;
    model_path(s, shg_model_version(m), path, cap);
    return shg_model_save(m, path, err);
}

/* Make sure the local cache holds model `version` (s->mu held); path
 * receives the file. */
static shg_status fetch_model(pg_store *s, const char *version, char *path, size_t cap,
                              shg_err *err)
{
    if (!valid_version(version))
        return shg_errf(err, SHG_EINVAL, "the store names a model '%.40s' that is no version",
                        version);
    model_path(s, version, path, cap);
    struct stat sb;
    if (stat(path, &sb) == 0 && sb.st_size > 0)
        return SHG_OK; /* files are complete or absent (written atomically) */
    const char *v[1] = {version};
    PGresult *r = run(s, "SELECT body FROM shigusa_models WHERE version = $1", 1, v, NULL, NULL, 1,
                      err);
    if (!r)
        return SHG_EIO;
    shg_status st = PQntuples(r) == 1
                        ? shg_file_write_atomic(path, PQgetvalue(r, 0, 0),
                                                (size_t)PQgetlength(r, 0, 0), err)
                        : shg_errf(err, SHG_ENOTFOUND, "the store has no model %s", version);
    PQclear(r);
    return st;
}

static void remember_current(pg_store *s, const char *version)
{
    if (!strcmp(s->last_current, version))
        return;
    snprintf(s->last_current, sizeof s->last_current, "%s", version);
    char p[1200], line[24];
    snprintf(p, sizeof p, "%s/pg-current", s->dir);
    int n = snprintf(line, sizeof line, "%s\n", version);
    shg_file_write_atomic(p, line, (size_t)n, NULL);
}

/* The local file of the pointer's column col ("current", "previous"). */
static int pointer_path(pg_store *s, const char *col, char *path, size_t cap)
{
    char sql[120];
    snprintf(sql, sizeof sql, "SELECT coalesce(%s, '') FROM shigusa_pointer", col);
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, sql, 0, NULL, NULL, NULL, 0, &e);
    int ok = 0;
    if (r && PQntuples(r) == 1 && PQgetvalue(r, 0, 0)[0]) {
        char v[40];
        snprintf(v, sizeof v, "%s", PQgetvalue(r, 0, 0));
        ok = fetch_model(s, v, path, cap, &e) == SHG_OK;
        if (ok && !strcmp(col, "current"))
            remember_current(s, v);
        if (!ok)
            shg_log(4, "store: cannot fetch model %s: %s", v, e.msg);
    } else if (!r && !strcmp(col, "current") && s->last_current[0]) {
        /* unreachable: the last current model, when this replica has it */
        model_path(s, s->last_current, path, cap);
        ok = access(path, R_OK) == 0;
    }
    PQclear(r);
    pthread_mutex_unlock(&s->mu);
    return ok;
}

static int pg_current(shg_store *b, char *path, size_t cap)
{
    return pointer_path((pg_store *)b, "current", path, cap);
}

static int pg_previous(shg_store *b, char *path, size_t cap)
{
    return pointer_path((pg_store *)b, "previous", path, cap);
}

static int pg_current_version(shg_store *b, char version[17])
{
    pg_store *s = (pg_store *)b;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, "SELECT coalesce(current, '') FROM shigusa_pointer", 0, NULL, NULL, NULL,
                      0, &e);
    int ok = r && PQntuples(r) == 1;
    if (ok)
        snprintf(version, 17, "%.16s", PQgetvalue(r, 0, 0));
    PQclear(r);
    pthread_mutex_unlock(&s->mu);
    return ok ? 0 : -1;
}

/* INSERT the local model file path (in a transaction; s->mu held). */
static shg_status tx_insert_model(pg_store *s, const char *path, char version[17], shg_err *err)
{
    if (!version_of(path, version))
        return shg_errf(err, SHG_EINVAL, "%s is not a model of the store's cache", path);
    char *data = NULL;
    size_t len = 0;
    shg_status st = shg_file_read(path, (size_t)1 << 31, &data, &len, err);
    if (st)
        return st;
    char sz[24];
    snprintf(sz, sizeof sz, "%zu", len);
    const char *v[3] = {version, data, sz};
    int lens[3] = {0, (int)len, 0}, fmts[3] = {0, 1, 0};
    PGresult *r = tx(s,
                     "INSERT INTO shigusa_models (version, body, size) VALUES ($1, $2, $3::bigint) "
                     "ON CONFLICT (version) DO NOTHING",
                     3, v, lens, fmts, 0, err);
    free(data);
    PQclear(r);
    return r ? SHG_OK : SHG_EIO;
}

/* End a change of the pointer (s->mu held, in a transaction, st the status
 * so far): sql (with $1 = version, the new current), NOTIFY 'model
 * VERSION', commit - or roll back on any failure; then remember the new
 * current for a start without the database. */
static shg_status tx_point(pg_store *s, shg_status st, const char *sql, const char *version,
                           shg_err *err)
{
    const char *v[1] = {version};
    if (!st && (!tx_ok(s, sql, 1, v, err) ||
                !tx_ok(s, "SELECT pg_notify('shigusa', 'model ' || $1)", 1, v, err)))
        st = SHG_EIO;
    if (!st)
        st = tx_commit(s, err);
    else
        tx_rollback(s);
    if (!st)
        remember_current(s, version);
    return st;
}

static shg_status pg_commit_model(shg_store *b, const char *path, const shg_model *base,
                                  const char *job, const char *owner, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    char version[17], bversion[17] = "", bpath[1400];
    if (base) {
        model_path(s, shg_model_version(base), bpath, sizeof bpath);
        shg_status bst = access(bpath, R_OK) == 0 ? SHG_OK : shg_model_save(base, bpath, err);
        if (bst)
            return bst;
    }
    pthread_mutex_lock(&s->mu);
    shg_status st = tx_begin(s, err);
    if (!st && job) {
        /* the job ends here only if this replica still holds it */
        if (!version_of(path, version)) {
            st = shg_errf(err, SHG_EINVAL, "%s is not a model of the store's cache", path);
        } else {
            const char *v[3] = {job, owner ? owner : "", version};
            PGresult *r = tx(s,
                             "UPDATE shigusa_jobs SET state = 'succeeded', "
                             "progress = 1, version = $3, finished = now(), lease_until = NULL "
                             "WHERE id = $1 AND owner = $2 AND state = 'running'",
                             3, v, NULL, NULL, 0, err);
            if (!r)
                st = SHG_EIO;
            else if (atoi(PQcmdTuples(r)) != 1)
                st = shg_errf(err, SHG_ENOTFOUND,
                              "training job %s is no longer this replica's (its lease expired "
                              "and another replica took it over)",
                              job);
            PQclear(r);
        }
    }
    if (!st)
        st = tx_insert_model(s, path, version, err);
    PGresult *cur = NULL;
    if (!st && !(cur = tx(s, "SELECT coalesce(current, '') FROM shigusa_pointer FOR UPDATE", 0,
                          NULL, NULL, NULL, 0, err)))
        st = SHG_EIO;
    if (!st && base && !PQgetvalue(cur, 0, 0)[0]) {
        /* the first model made current: the one served until now becomes
         * previous, for rollback */
        st = tx_insert_model(s, bpath, bversion, err);
        const char *v[1] = {bversion};
        if (!st && !tx_ok(s, "UPDATE shigusa_pointer SET current = $1", 1, v, err))
            st = SHG_EIO;
    }
    PQclear(cur);
    st = tx_point(s, st,
                  "UPDATE shigusa_pointer SET previous = CASE WHEN current IS DISTINCT FROM $1 "
                  "THEN current ELSE previous END, current = $1, changed = now()",
                  version, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

static shg_status pg_set_current(shg_store *b, const char *path, shg_err *err)
{
    return pg_commit_model(b, path, NULL, NULL, NULL, err);
}

static shg_status pg_rollback(shg_store *b, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    pthread_mutex_lock(&s->mu);
    shg_status st = tx_begin(s, err);
    PGresult *r = NULL;
    if (!st && !(r = tx(s,
                        "SELECT coalesce(current, ''), coalesce(previous, '') FROM "
                        "shigusa_pointer FOR UPDATE",
                        0, NULL, NULL, NULL, 0, err)))
        st = SHG_EIO;
    char prev[40] = "";
    if (!st) {
        snprintf(prev, sizeof prev, "%s", PQgetvalue(r, 0, 1));
        if (!prev[0])
            st = shg_errf(err, SHG_ENOTFOUND, "there is no previous model to roll back to");
    }
    PQclear(r);
    st = tx_point(s, st,
                  "UPDATE shigusa_pointer SET current = $1, previous = current, changed = now()",
                  prev, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

/* The models beyond the `keep` newest besides current and previous leave
 * the store; the local cache keeps only what the store still has (another
 * replica's prune removed rows this one has files of), but for files of
 * the last 10 minutes. */
static int pg_prune(shg_store *b, int keep)
{
    pg_store *s = (pg_store *)b;
    char k[16];
    snprintf(k, sizeof k, "%d", keep);
    const char *v[1] = {k};
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s,
                      "DELETE FROM shigusa_models WHERE version IN (SELECT version FROM "
                      "shigusa_models WHERE version NOT IN (SELECT current FROM shigusa_pointer "
                      "WHERE current IS NOT NULL UNION SELECT previous FROM shigusa_pointer WHERE "
                      "previous IS NOT NULL) ORDER BY created DESC OFFSET $1::integer) RETURNING "
                      "version",
                      1, v, NULL, NULL, 0, &e);
    int removed = r ? PQntuples(r) : 0;
    for (int i = 0; i < removed; i++) {
        char path[1400];
        if (!valid_version(PQgetvalue(r, i, 0)))
            continue;
        model_path(s, PQgetvalue(r, i, 0), path, sizeof path);
        unlink(path);
    }
    PQclear(r);
    PGresult *have = r ? run(s, "SELECT version FROM shigusa_models", 0, NULL, NULL, NULL, 0, &e)
                       : NULL;
    DIR *d = have ? opendir(s->models) : NULL;
    struct dirent *de;
    while (d && (de = readdir(d))) {
        char ver[17];
        if (!version_of(de->d_name, ver))
            continue;
        int kept = 0;
        for (int i = 0; i < PQntuples(have) && !kept; i++)
            kept = !strcmp(PQgetvalue(have, i, 0), ver);
        char path[1400];
        model_path(s, ver, path, sizeof path);
        struct stat sb;
        /* a file of the last minutes may be a model being trained here,
         * saved but not yet committed */
        if (!kept && stat(path, &sb) == 0 && time(NULL) - sb.st_mtime > 600)
            unlink(path);
    }
    if (d)
        closedir(d);
    PQclear(have);
    pthread_mutex_unlock(&s->mu);
    return removed;
}

/* ---- training jobs ------------------------------------------------------- */

static shg_status pg_job_enqueue(shg_store *b, const char *id, const char *options,
                                 char active[40], shg_err *err)
{
    pg_store *s = (pg_store *)b;
    active[0] = '\0';
    const char *v[2] = {id, options};
    pthread_mutex_lock(&s->mu);
    shg_status st = tx_begin(s, err);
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
                errmsg(err, SHG_EIO, "the PostgreSQL store", s->conn, r);
                st = SHG_EIO;
            }
        }
        PQclear(r);
        if (!st && !tx_ok(s, "SELECT pg_notify('shigusa', 'job ' || $1)", 1, v, err))
            st = SHG_EIO;
        if (!st)
            st = tx_commit(s, err);
        else
            tx_rollback(s);
    }
    if (st == SHG_ELIMIT) {
        PGresult *r = run(s,
                          "SELECT id FROM shigusa_jobs WHERE state IN ('queued', 'running')", 0,
                          NULL, NULL, NULL, 0, err);
        if (r && PQntuples(r) == 1)
            snprintf(active, 40, "%s", PQgetvalue(r, 0, 0));
        PQclear(r);
        shg_errf(err, SHG_ELIMIT, "training job %s is queued or running", active);
    }
    pthread_mutex_unlock(&s->mu);
    return st;
}

#define JOB_COLS                                                                               \
    "id, state, stage, coalesce(owner, ''), coalesce(version, ''), coalesce(error, ''), "      \
    "iteration, recordings, attempts, progress, coalesce(ll, 'NaN'::float8), "                 \
    "extract(epoch from created), coalesce(extract(epoch from started), 0), "                  \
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

static shg_status pg_job_claim(shg_store *b, const char *owner, int lease_s, shg_store_job *j,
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
    PGresult *r = run(s,
                      "UPDATE shigusa_jobs SET state = 'failed', finished = now(), lease_until = "
                      "NULL, error = 'training was interrupted ' || attempts || ' times (the "
                      "replicas running it stopped or lost their lease); start it again' WHERE "
                      "state = 'running' AND lease_until < now() AND attempts >= $1::integer",
                      1, v + 2, NULL, NULL, 0, err);
    PQclear(r);
    r = r ? run(s,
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

static shg_status pg_job_heartbeat(shg_store *b, const shg_store_job *j, int lease_s,
                                   shg_err *err)
{
    pg_store *s = (pg_store *)b;
    char lease[16], it[16], rec[16], prog[40], ll[40];
    snprintf(lease, sizeof lease, "%d", lease_s);
    snprintf(it, sizeof it, "%d", j->iteration);
    snprintf(rec, sizeof rec, "%d", j->recordings);
    snprintf(prog, sizeof prog, "%.6f", j->progress);
    if (isfinite(j->ll_per_frame))
        snprintf(ll, sizeof ll, "%.9g", j->ll_per_frame);
    const char *v[8] = {j->id, j->owner, lease, j->stage, it, rec, prog,
                        isfinite(j->ll_per_frame) ? ll : NULL};
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s,
                      "UPDATE shigusa_jobs SET lease_until = now() + make_interval(secs => "
                      "$3::integer), stage = $4, iteration = $5::integer, recordings = "
                      "$6::integer, progress = $7::float8, ll = $8::float8 WHERE id = $1 AND "
                      "owner = $2 AND state = 'running'",
                      8, v, NULL, NULL, 0, err);
    int n = r ? atoi(PQcmdTuples(r)) : 0;
    PQclear(r);
    PGresult *w = NULL;
    if (r && n == 0) /* just committed by its owner (a heartbeat racing the end) is no loss */
        w = run(s, "SELECT 1 FROM shigusa_jobs WHERE id = $1 AND owner = $2 AND state = "
                   "'succeeded'",
                2, v, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int done = w && PQntuples(w) == 1;
    PQclear(w);
    return n == 1 || done ? SHG_OK
                          : shg_errf(err, SHG_ENOTFOUND,
                                     "training job %s is no longer leased to %s", j->id,
                                     j->owner);
}

static shg_status pg_job_finish(shg_store *b, const char *id, const char *owner,
                                const char *error, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    const char *v[3] = {id, owner, error};
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        error ? run(s,
                    "UPDATE shigusa_jobs SET state = 'failed', error = $3, finished = now(), "
                    "lease_until = NULL WHERE id = $1 AND owner = $2 AND state = 'running'",
                    3, v, NULL, NULL, 0, err)
              : run(s,
                    "WITH q AS (UPDATE shigusa_jobs SET state = 'queued', owner = NULL, "
                    "lease_until = NULL, stage = 'queued' WHERE id = $1 AND owner = $2 AND state "
                    "= 'running' RETURNING id) SELECT pg_notify('shigusa', 'job ' || id) FROM q",
                    2, v, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    PQclear(r);
    return r ? SHG_OK : SHG_EIO;
}

static shg_status pg_job_get(shg_store *b, const char *id, shg_store_job *j, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    const char *v[1] = {id};
    pthread_mutex_lock(&s->mu);
    PGresult *r = run(s, "SELECT " JOB_COLS " FROM shigusa_jobs WHERE id = $1", 1, v, NULL, NULL,
                      0, err);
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

/* ---- notifications ------------------------------------------------------- */

static int pg_wait(shg_store *b, int timeout_ms, char *what, size_t cap)
{
    pg_store *s = (pg_store *)b;
    if (!s->lconn || PQstatus(s->lconn) != CONNECTION_OK) {
        if (s->lconn) {
            PQfinish(s->lconn);
            s->lconn = NULL;
        }
        double now = shg_now();
        if (now < s->lnext_try) {
            double ms = fmin((s->lnext_try - now) * 1000, timeout_ms);
            usleep((useconds_t)(ms * 1000));
            return -1;
        }
        shg_err e;
        shg_err_clear(&e);
        s->lconn = connect_db(s, &e);
        PGresult *r = s->lconn ? PQexec(s->lconn, "LISTEN shigusa") : NULL;
        int ok = r && PQresultStatus(r) == PGRES_COMMAND_OK;
        PQclear(r);
        if (!ok) {
            if (s->lconn)
                PQfinish(s->lconn);
            s->lconn = NULL;
            s->lbackoff = s->lbackoff > 0 ? fmin(2 * s->lbackoff, BACKOFF_MAX) : BACKOFF_MIN;
            s->lnext_try = now + s->lbackoff;
            atomic_store(&s->up, 0);
            usleep((useconds_t)(fmin(s->lbackoff * 1000, timeout_ms) * 1000));
            return -1;
        }
        s->lbackoff = 0;
        atomic_store(&s->up, 1);
        snprintf(what, cap, "listening");
        return 1; /* missed notifications: the caller looks at everything again */
    }
    PGnotify *n = PQnotifies(s->lconn);
    if (!n) {
        struct pollfd p = {.fd = PQsocket(s->lconn), .events = POLLIN};
        int pr = poll(&p, 1, timeout_ms);
        if (pr < 0 && errno != EINTR)
            return 0;
        if (pr > 0 && !PQconsumeInput(s->lconn)) {
            shg_log(4, "store: lost the PostgreSQL store's listening connection: %s",
                    PQerrorMessage(s->lconn));
            PQfinish(s->lconn);
            s->lconn = NULL;
            s->lbackoff = BACKOFF_MIN;
            s->lnext_try = shg_now() + s->lbackoff;
            atomic_store(&s->up, 0);
            return -1;
        }
        n = PQnotifies(s->lconn);
    }
    if (!n)
        return 0;
    snprintf(what, cap, "%s", n->extra);
    PQfreemem(n);
    return 1;
}

static const shg_store_ops pg_ops = {
    .kind = "postgresql",
    .shared = 1,
    .close = pg_close,
    .dir = pg_dir,
    .up = pg_up,
    .reconnects = pg_reconnects,
    .add = pg_add,
    .list = pg_list,
    .get = pg_get,
    .del = pg_delete,
    .load = pg_load,
    .has = pg_has,
    .count = pg_count,
    .save_model = pg_save_model,
    .set_current = pg_set_current,
    .current = pg_current,
    .previous = pg_previous,
    .prune = pg_prune,
    .rollback = pg_rollback,
    .commit_model = pg_commit_model,
    .job_enqueue = pg_job_enqueue,
    .job_claim = pg_job_claim,
    .job_heartbeat = pg_job_heartbeat,
    .job_finish = pg_job_finish,
    .job_get = pg_job_get,
    .wait = pg_wait,
    .current_version = pg_current_version,
};
