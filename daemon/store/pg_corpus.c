/* pg_corpus.c - the PostgreSQL store (pg.h): the recordings: add, list,
 * get, delete, load for training. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log.h"
#include "pg.h"

/* ---- recordings --------------------------------------------------------- */

shg_status shg_pg_add(shg_store *b, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                      shg_err *err)
{
    shg_status vst = shg_store_check_recording(r, err);
    if (vst)
        return vst;
    pg_store *s = (pg_store *)b;
    shg_dbuf d;
    shg_dbuf_init(&d, RECORDING_CAP);
    char *labels = shg_store_labels_json(r);
    if (shg_recording_to_json(r, 6, &d) || !labels) {
        shg_dbuf_clear(&d);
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
    shg_status st = shg_pg_tx_begin(s, err);
    PGresult *q = NULL;
    const char *lv[1] = {lock};
    if (!st && (!shg_pg_tx_ok(s, "SELECT pg_advisory_xact_lock($1::bigint)", 1, lv, err) ||
                !(q = shg_pg_tx(s, "SELECT fps FROM shigusa_recordings LIMIT 1", 0, NULL, NULL,
                                NULL, 0, err))))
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
        PGresult *ins =
            shg_pg_tx(s,
                      "INSERT INTO shigusa_recordings (id, body, frames, fps, seconds, labels, "
                      "size) VALUES ($1, $2, $3::integer, $4::float8, $5::float8, $6, "
                      "$7::bigint)",
                      7, v, lens, fmts, 0, err);
        st = ins ? SHG_OK : SHG_EIO;
        PQclear(ins);
    }
    if (!st)
        st = shg_pg_tx_commit(s, err);
    else
        shg_pg_tx_rollback(s);
    pthread_mutex_unlock(&s->mu);
    shg_dbuf_clear(&d);
    free(labels);
    return st;
}

shg_status shg_pg_list(shg_store *b, shg_dbuf *out)
{
    pg_store *s = (pg_store *)b;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        shg_pg_run(s,
                   "SELECT id, frames, seconds, labels, size FROM shigusa_recordings ORDER BY "
                   "id COLLATE \"C\"",
                   0, NULL, NULL, NULL, 0, &e);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int n = PQntuples(r);
    shg_dbuf_printf(out, "{\"count\":%d,\"recordings\":[", n);
    for (int i = 0; i < n; i++)
        shg_dbuf_printf(
            out, "%s{\"id\":\"%s\",\"frames\":%s,\"seconds\":%.3f,\"labels\":%s,\"size\":%s}",
            i ? "," : "", PQgetvalue(r, i, 0), PQgetvalue(r, i, 1),
            strtod(PQgetvalue(r, i, 2), NULL), PQgetvalue(r, i, 3), PQgetvalue(r, i, 4));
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
    PGresult *r = shg_pg_run(s, "SELECT body FROM shigusa_recordings WHERE id = $1", 1, v, NULL,
                             NULL, 1, err);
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

shg_status shg_pg_get(shg_store *b, const char *id, char **data, size_t *len, shg_err *err)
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

shg_status shg_pg_delete(shg_store *b, const char *id, shg_err *err)
{
    pg_store *s = (pg_store *)b;
    if (!shg_store_valid_id(id))
        return shg_errf(err, SHG_ENOTFOUND, "no recording with that id");
    const char *v[1] = {id};
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        shg_pg_run(s, "DELETE FROM shigusa_recordings WHERE id = $1", 1, v, NULL, NULL, 0, err);
    pthread_mutex_unlock(&s->mu);
    if (!r)
        return SHG_EIO;
    int gone = atoi(PQcmdTuples(r));
    PQclear(r);
    return gone ? SHG_OK : shg_errf(err, SHG_ENOTFOUND, "no recording '%s'", id);
}

shg_status shg_pg_load(shg_store *b, const char *const *ids, int n, const atomic_int *cancel,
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
        list = shg_pg_run(s, "SELECT id FROM shigusa_recordings ORDER BY id COLLATE \"C\"", 0, NULL,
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

int shg_pg_has(shg_store *b, const char *id)
{
    pg_store *s = (pg_store *)b;
    if (!shg_store_valid_id(id))
        return 0;
    const char *v[1] = {id};
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        shg_pg_run(s, "SELECT 1 FROM shigusa_recordings WHERE id = $1", 1, v, NULL, NULL, 0, &e);
    pthread_mutex_unlock(&s->mu);
    int has = r && PQntuples(r) == 1;
    PQclear(r);
    return has;
}

int shg_pg_count(shg_store *b)
{
    pg_store *s = (pg_store *)b;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    PGresult *r =
        shg_pg_run(s, "SELECT count(*) FROM shigusa_recordings", 0, NULL, NULL, NULL, 0, &e);
    pthread_mutex_unlock(&s->mu);
    int n = r ? atoi(PQgetvalue(r, 0, 0)) : -1;
    PQclear(r);
    return n;
}
