/* pg_models.c - the PostgreSQL store (pg.h): models: saved in the
 * database and fetched into the local cache, the current and previous
 * pointers, commit, rollback, prune. */
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fileio.h"
#include "log.h"
#include "common.h"
#include "pg.h"

/* ---- models ----------------------------------------------------------- */

static void model_path(const pg_store *s, const char *version, char *path, size_t cap)
{
    snprintf(path, cap, "%s/%s.shg", s->models, version);
}

shg_status shg_pg_save_model(shg_store *b, const shg_model *m, char *path, size_t cap, shg_err *err)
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
    if (!shg_store_valid_version(version))
        return shg_errf(err, SHG_EINVAL, "the store names a model '%.40s' that is no version",
                        version);
    model_path(s, version, path, cap);
    struct stat sb;
    if (stat(path, &sb) == 0 && sb.st_size > 0)
        return SHG_OK; /* files are complete or absent (written atomically) */
    const char *v[1] = {version};
    PGresult *r = shg_pg_run(s, "SELECT body FROM shigusa_models WHERE version = $1", 1, v, NULL,
                             NULL, 1, err);
    if (!r)
        return SHG_EIO;
    shg_status st =
        PQntuples(r) == 1
            ? shg_file_write_atomic(path, PQgetvalue(r, 0, 0), (size_t)PQgetlength(r, 0, 0), err)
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
    PGresult *r = shg_pg_run(s, sql, 0, NULL, NULL, NULL, 0, &e);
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

int shg_pg_current(shg_store *b, char *path, size_t cap)
{
    return pointer_path((pg_store *)b, "current", path, cap);
}

int shg_pg_previous(shg_store *b, char *path, size_t cap)
{
    return pointer_path((pg_store *)b, "previous", path, cap);
}

int shg_pg_current_version(shg_store *b, char version[17])
{
    pg_store *s = (pg_store *)b;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r = shg_pg_run(s, "SELECT coalesce(current, '') FROM shigusa_pointer", 0, NULL, NULL,
                             NULL, 0, &e);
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
    if (!shg_store_version_of(path, version))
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
    PGresult *r =
        shg_pg_tx(s,
                  "INSERT INTO shigusa_models (version, body, size) VALUES ($1, $2, $3::bigint) "
                  "ON CONFLICT (version) DO NOTHING",
                  3, v, lens, fmts, 0, err);
    free(data);
    PQclear(r);
    return r ? SHG_OK : SHG_EIO;
}

/* $1 becomes current; the current one previous (unless it is $1) */
#define MAKE_CURRENT                                                                      \
    "UPDATE shigusa_pointer SET previous = CASE WHEN current IS DISTINCT FROM $1 THEN " \
    "current ELSE previous END, current = $1, changed = now()"

/* End a change of the pointer (s->mu held, in a transaction, st the status
 * so far): sql (with $1 = version, the new current), NOTIFY 'model
 * VERSION', commit - or roll back on any failure; then remember the new
 * current for a start without the database. */
static shg_status tx_point(pg_store *s, shg_status st, const char *sql, const char *version,
                           shg_err *err)
{
    const char *v[1] = {version};
    if (!st && (!shg_pg_tx_ok(s, sql, 1, v, err) ||
                !shg_pg_tx_ok(s, "SELECT pg_notify('shigusa', 'model ' || $1)", 1, v, err)))
        st = SHG_EIO;
    if (!st)
        st = shg_pg_tx_commit(s, err);
    else
        shg_pg_tx_rollback(s);
    if (!st)
        remember_current(s, version);
    return st;
}

shg_status shg_pg_commit_model(shg_store *b, const char *path, const shg_model *base,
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
    shg_status st = shg_pg_tx_begin(s, err);
    if (!st && job) {
        /* the job ends here only if this replica still holds it */
        if (!shg_store_version_of(path, version)) {
            st = shg_errf(err, SHG_EINVAL, "%s is not a model of the store's cache", path);
        } else {
            const char *v[3] = {job, owner ? owner : "", version};
            PGresult *r =
                shg_pg_tx(s,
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
    if (!st && !(cur = shg_pg_tx(s, "SELECT coalesce(current, '') FROM shigusa_pointer FOR UPDATE",
                                 0, NULL, NULL, NULL, 0, err)))
        st = SHG_EIO;
    if (!st && base && !PQgetvalue(cur, 0, 0)[0]) {
        /* the first model made current: the one served until now becomes
         * previous, for rollback */
        st = tx_insert_model(s, bpath, bversion, err);
        const char *v[1] = {bversion};
        if (!st && !shg_pg_tx_ok(s, "UPDATE shigusa_pointer SET current = $1", 1, v, err))
            st = SHG_EIO;
    }
    PQclear(cur);
    st = tx_point(s, st,
                  MAKE_CURRENT,
                  version, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

shg_status shg_pg_set_current(shg_store *b, const char *path, shg_err *err)
{
    return shg_pg_commit_model(b, path, NULL, NULL, NULL, err);
}

shg_status shg_pg_rollback(shg_store *b, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    pthread_mutex_lock(&s->mu);
    shg_status st = shg_pg_tx_begin(s, err);
    PGresult *r = NULL;
    if (!st && !(r = shg_pg_tx(s,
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

shg_status shg_pg_models(shg_store *b, shg_store_model **list, int *n, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    *list = NULL;
    *n = 0;
    pthread_mutex_lock(&s->mu);
    PGresult *r = shg_pg_run(
        s,
        "SELECT m.version, extract(epoch FROM m.created)::float8, m.size, "
        "m.version IS NOT DISTINCT FROM p.current, m.version IS NOT DISTINCT FROM p.previous "
        "FROM shigusa_models m CROSS JOIN shigusa_pointer p ORDER BY m.created DESC",
        0, NULL, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int cnt = PQntuples(r);
    shg_store_model *m = cnt ? calloc((size_t)cnt, sizeof *m) : NULL;
    if (cnt && !m) {
        PQclear(r);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    int k = 0;
    for (int i = 0; i < cnt; i++) {
        if (!shg_store_valid_version(PQgetvalue(r, i, 0)))
            continue;
        snprintf(m[k].version, sizeof m[k].version, "%s", PQgetvalue(r, i, 0));
        m[k].created = atof(PQgetvalue(r, i, 1));
        m[k].size = atoll(PQgetvalue(r, i, 2));
        m[k].current = PQgetvalue(r, i, 3)[0] == 't';
        m[k].previous = PQgetvalue(r, i, 4)[0] == 't';
        k++;
    }
    PQclear(r);
    *list = m;
    *n = k;
    return SHG_OK;
}

shg_status shg_pg_model_file(shg_store *b, const char *version, char *path, size_t cap,
                             shg_err *err)
{
    pg_store *s = (pg_store *)b;
    if (!shg_store_valid_version(version))
        return shg_errf(err, SHG_ENOTFOUND, "no model '%.40s' in the store", version);
    pthread_mutex_lock(&s->mu);
    shg_status st = fetch_model(s, version, path, cap, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

/* One transaction: the model must be stored; the pointer moves and every
 * replica is told (tx_point). */
shg_status shg_pg_activate(shg_store *b, const char *version, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    if (!shg_store_valid_version(version))
        return shg_errf(err, SHG_ENOTFOUND, "no model '%.40s' in the store", version);
    pthread_mutex_lock(&s->mu);
    shg_status st = shg_pg_tx_begin(s, err);
    const char *v[1] = {version};
    PGresult *r = NULL;
    /* FOR SHARE: no prune deletes it before the pointer names it */
    if (!st && !(r = shg_pg_tx(s, "SELECT 1 FROM shigusa_models WHERE version = $1 FOR SHARE", 1,
                               v, NULL, NULL, 0, err)))
        st = SHG_EIO;
    if (!st && PQntuples(r) != 1)
        st = shg_errf(err, SHG_ENOTFOUND, "no model %s in the store", version);
    PQclear(r);
    PGresult *lock = NULL;
    if (!st && !(lock = shg_pg_tx(s, "SELECT 1 FROM shigusa_pointer FOR UPDATE", 0, NULL, NULL,
                                  NULL, 0, err)))
        st = SHG_EIO;
    PQclear(lock);
    st = tx_point(s, st,
                  MAKE_CURRENT,
                  version, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

/* The models beyond the `keep` newest besides current and previous leave
 * the store; the local cache keeps only what the store still has (another
 * replica's prune removed rows this one has files of), but for files of
 * the last 10 minutes. */
int shg_pg_prune(shg_store *b, int keep)
{
    pg_store *s = (pg_store *)b;
    char k[16];
    snprintf(k, sizeof k, "%d", keep);
    const char *v[1] = {k};
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        shg_pg_run(s,
                   "DELETE FROM shigusa_models WHERE version IN (SELECT version FROM "
                   "shigusa_models WHERE version NOT IN (SELECT current FROM shigusa_pointer "
                   "WHERE current IS NOT NULL UNION SELECT previous FROM shigusa_pointer WHERE "
                   "previous IS NOT NULL) ORDER BY created DESC OFFSET $1::integer) RETURNING "
                   "version",
                   1, v, NULL, NULL, 0, &e);
    int removed = r ? PQntuples(r) : 0;
    for (int i = 0; i < removed; i++) {
        char path[1400];
        if (!shg_store_valid_version(PQgetvalue(r, i, 0)))
            continue;
        model_path(s, PQgetvalue(r, i, 0), path, sizeof path);
        unlink(path);
    }
    PQclear(r);
    PGresult *have =
        r ? shg_pg_run(s, "SELECT version FROM shigusa_models", 0, NULL, NULL, NULL, 0, &e) : NULL;
    DIR *d = have ? opendir(s->models) : NULL;
    struct dirent *de;
    while (d && (de = readdir(d))) {
        char ver[17];
        if (!shg_store_version_of(de->d_name, ver))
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
