/* pg_conn.c - the PostgreSQL store's connections (pg.h): opening one,
 * the backoff, statements with and without a transaction, and the
 * schema's migrations. */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "fileio.h"
#include "log.h"
#include "pg.h"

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

/* ---- connections ------------------------------------------------------- */

PGconn *shg_pg_connect(pg_store *s, shg_err *err)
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

void shg_pg_errmsg(shg_err *err, shg_status code, const char *what, const PGconn *c,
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
PGconn *shg_pg_conn_get(pg_store *s, shg_err *err)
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
    s->conn = shg_pg_connect(s, err);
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
int shg_pg_lost(pg_store *s)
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
PGresult *shg_pg_run(pg_store *s, const char *sql, int n, const char *const *vals, const int *lens,
                     const int *fmts, int binary, shg_err *err)
{
    for (int attempt = 0; attempt < 2; attempt++) {
        PGconn *c = shg_pg_conn_get(s, err);
        if (!c)
            return NULL;
        PGresult *r = PQexecParams(c, sql, n, NULL, vals, lens, fmts, binary);
        ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
        if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) {
            atomic_store(&s->up, 1); /* the database answers (whatever wait() saw) */
            return r;
        }
        if (!shg_pg_lost(s) || attempt == 1) {
            shg_pg_errmsg(err, SHG_EIO, "the PostgreSQL store", c, r);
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
PGresult *shg_pg_tx(pg_store *s, const char *sql, int n, const char *const *vals, const int *lens,
                    const int *fmts, int binary, shg_err *err)
{
    PGresult *r = PQexecParams(s->conn, sql, n, NULL, vals, lens, fmts, binary);
    ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK)
        return r;
    shg_pg_errmsg(err, SHG_EIO, "the PostgreSQL store", s->conn, r);
    PQclear(r);
    shg_pg_lost(s);
    return NULL;
}

int shg_pg_tx_ok(pg_store *s, const char *sql, int n, const char *const *vals, shg_err *err)
{
    PGresult *r = shg_pg_tx(s, sql, n, vals, NULL, NULL, 0, err);
    PQclear(r);
    return r != NULL;
}

shg_status shg_pg_tx_begin(pg_store *s, shg_err *err)
{
    for (int attempt = 0; attempt < 2; attempt++) {
        if (!shg_pg_conn_get(s, err))
            return SHG_EIO;
        PGresult *r = PQexec(s->conn, "BEGIN");
        int ok = r && PQresultStatus(r) == PGRES_COMMAND_OK;
        PQclear(r);
        if (ok)
            return SHG_OK;
        if (!shg_pg_lost(s) || attempt == 1)
            break;
        s->next_try = 0;
    }
    return shg_errf(err, SHG_EIO, "the PostgreSQL store cannot begin a transaction");
}

void shg_pg_tx_rollback(pg_store *s)
{
    if (s->conn && PQstatus(s->conn) == CONNECTION_OK)
        PQclear(PQexec(s->conn, "ROLLBACK"));
}

shg_status shg_pg_tx_commit(pg_store *s, shg_err *err)
{
    PGresult *r = PQexec(s->conn, "COMMIT");
    int ok = r && PQresultStatus(r) == PGRES_COMMAND_OK;
    if (!ok)
        shg_pg_errmsg(err, SHG_EIO, "the PostgreSQL store could not commit", s->conn, r);
    PQclear(r);
    if (!ok)
        shg_pg_lost(s);
    return ok ? SHG_OK : SHG_EIO;
}

shg_status shg_pg_migrate(pg_store *s, shg_err *err)
{
    shg_status st = shg_pg_tx_begin(s, err);
    if (st)
        return st;
    char lock[40];
    snprintf(lock, sizeof lock, "%lld", LOCK_MIGRATE);
    const char *v[1] = {lock};
    PGresult *r = NULL;
    if (!shg_pg_tx_ok(s, "SELECT pg_advisory_xact_lock($1::bigint)", 1, v, err) ||
        !shg_pg_tx_ok(s, "CREATE TABLE IF NOT EXISTS shigusa_schema (version integer NOT NULL)", 0,
                      NULL, err) ||
        !(r = shg_pg_tx(s, "SELECT coalesce(max(version), 0) FROM shigusa_schema", 0, NULL, NULL,
                        NULL, 0, err))) {
        shg_pg_tx_rollback(s);
        return SHG_EIO;
    }
    int have = atoi(PQgetvalue(r, 0, 0));
    PQclear(r);
    if (have > NMIGRATIONS) {
        shg_pg_tx_rollback(s);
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
            shg_pg_errmsg(err, SHG_EIO, "migrating the PostgreSQL store's schema", s->conn, m);
        PQclear(m);
        if (!ok ||
            !shg_pg_tx_ok(s, "INSERT INTO shigusa_schema VALUES ($1::integer)", 1, vv, err)) {
            shg_pg_tx_rollback(s);
            return SHG_EIO;
        }
        shg_log(6, "store: PostgreSQL schema migrated to version %d", k + 1);
    }
    return shg_pg_tx_commit(s, err);
}
