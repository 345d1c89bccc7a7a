/* pg.c - the PostgreSQL store (pg.h): open, check and close, the
 * listening connection's notifications (shg_store_wait), and the
 * operations table (store/backend.h) over pg_corpus.c, pg_models.c and
 * pg_jobs.c. */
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
        return shg_errf(err, SHG_EIO, "store_password_file %s: %s", password_file, strerror(errno));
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
    if (shg_pg_conn_get(s, &e)) {
        st = shg_pg_migrate(s, err);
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
        s->lconn = shg_pg_connect(s, &e);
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
    .add = shg_pg_add,
    .list = shg_pg_list,
    .get = shg_pg_get,
    .del = shg_pg_delete,
    .load = shg_pg_load,
    .has = shg_pg_has,
    .count = shg_pg_count,
    .save_model = shg_pg_save_model,
    .set_current = shg_pg_set_current,
    .current = shg_pg_current,
    .previous = shg_pg_previous,
    .prune = shg_pg_prune,
    .rollback = shg_pg_rollback,
    .commit_model = shg_pg_commit_model,
    .models = shg_pg_models,
    .model_file = shg_pg_model_file,
    .activate = shg_pg_activate,
    .job_enqueue = shg_pg_job_enqueue,
    .job_claim = shg_pg_job_claim,
    .job_heartbeat = shg_pg_job_heartbeat,
    .job_finish = shg_pg_job_finish,
    .job_get = shg_pg_job_get,
    .wait = pg_wait,
    .current_version = shg_pg_current_version,
};
