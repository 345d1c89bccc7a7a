/* store.c - the store interface (store.h): each call goes to the store's
 * own operation (backend.h: dir.c, pg_*.c), nothing else. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "backend.h"

shg_status shg_store_open(const char *spec, const char *password_file, const char *dir,
                          shg_store **out, shg_err *err)
{
    *out = NULL;
    if (!spec || !spec[0])
        return shg_store_dir_open(dir, out, err);
    return shg_store_pg_open(spec, password_file, dir, out, err);
}

shg_status shg_store_check(const char *spec, const char *password_file, shg_err *err)
{
    if (!spec || !spec[0])
        return SHG_OK;
    return shg_store_pg_check(spec, password_file, err);
}

void shg_store_close(shg_store *s)
{
    if (s)
        s->ops->close(s);
}

const char *shg_store_dir(const shg_store *s)
{
    return s->ops->dir(s);
}

const char *shg_store_kind(const shg_store *s)
{
    return s->ops->kind;
}

int shg_store_shared(const shg_store *s)
{
    return s->ops->shared;
}

int shg_store_up(const shg_store *s)
{
    return s->ops->up ? s->ops->up(s) : 1;
}

unsigned long long shg_store_reconnects(const shg_store *s)
{
    return s->ops->reconnects ? s->ops->reconnects(s) : 0;
}

int shg_store_quarantined(const shg_store *s)
{
    return s->ops->quarantined ? s->ops->quarantined(s) : 0;
}

int shg_store_reparsed(const shg_store *s)
{
    return s->ops->reparsed ? s->ops->reparsed(s) : 0;
}

shg_status shg_store_models(shg_store *s, shg_store_model **list, int *n, shg_err *err)
{
    return s->ops->models(s, list, n, err);
}

shg_status shg_store_model_file(shg_store *s, const char *version, char *path, size_t cap,
                                shg_err *err)
{
    return s->ops->model_file(s, version, path, cap, err);
}

shg_status shg_store_activate(shg_store *s, const char *version, shg_err *err)
{
    return s->ops->activate(s, version, err);
}

shg_status shg_store_add(shg_store *s, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                         shg_err *err)
{
    return s->ops->add(s, r, id, size, err);
}

shg_status shg_store_list(shg_store *s, shg_dbuf *out)
{
    return s->ops->list(s, out);
}

shg_status shg_store_get(shg_store *s, const char *id, char **data, size_t *len, shg_err *err)
{
    return s->ops->get(s, id, data, len, err);
}

shg_status shg_store_open_file(shg_store *s, const char *id, int *fd, uint64_t *size,
                               shg_err *err)
{
    *fd = -1;
    if (!s->ops->open_file)
        return shg_errf(err, SHG_EINVAL, "the %s store keeps no files", s->ops->kind);
    return s->ops->open_file(s, id, fd, size, err);
}

shg_status shg_store_delete(shg_store *s, const char *id, shg_err *err)
{
    return s->ops->del(s, id, err);
}

shg_status shg_store_load(shg_store *s, const char *const *ids, int n, const atomic_int *cancel,
                          shg_recording ***recs, int *count, shg_err *err)
{
    return s->ops->load(s, ids, n, cancel, recs, count, err);
}

int shg_store_has(shg_store *s, const char *id)
{
    return s->ops->has(s, id);
}

int shg_store_count(shg_store *s)
{
    return s->ops->count(s);
}

shg_status shg_store_save_model(shg_store *s, const shg_model *m, char *path, size_t cap,
                                shg_err *err)
{
    return s->ops->save_model(s, m, path, cap, err);
}

shg_status shg_store_set_current(shg_store *s, const char *path, shg_err *err)
{
    return s->ops->set_current(s, path, err);
}

int shg_store_current(shg_store *s, char *path, size_t cap)
{
    return s->ops->current(s, path, cap);
}

int shg_store_previous(shg_store *s, char *path, size_t cap)
{
    return s->ops->previous(s, path, cap);
}

int shg_store_prune(shg_store *s, int keep)
{
    return s->ops->prune(s, keep);
}

shg_status shg_store_rollback(shg_store *s, shg_err *err)
{
    return s->ops->rollback(s, err);
}

shg_status shg_store_commit_model(shg_store *s, const char *path, const shg_model *base,
                                  const char *job, const char *owner, shg_err *err)
{
    return s->ops->commit_model(s, path, base, job, owner, err);
}

static shg_status not_shared(const shg_store *s, shg_err *err)
{
    return shg_errf(err, SHG_EINVAL, "the %s store holds no shared training jobs",
                    s->ops->kind);
}

shg_status shg_store_job_enqueue(shg_store *s, const char *id, const char *options,
                                 char active[40], shg_err *err)
{
    return s->ops->job_enqueue ? s->ops->job_enqueue(s, id, options, active, err)
                               : not_shared(s, err);
}

shg_status shg_store_job_claim(shg_store *s, const char *owner, int lease_s, shg_store_job *j,
                               shg_err *err)
{
    memset(j, 0, sizeof *j);
    return s->ops->job_claim ? s->ops->job_claim(s, owner, lease_s, j, err) : not_shared(s, err);
}

shg_status shg_store_job_heartbeat(shg_store *s, const shg_store_job *j, int lease_s,
                                   shg_err *err)
{
    return s->ops->job_heartbeat ? s->ops->job_heartbeat(s, j, lease_s, err)
                                 : not_shared(s, err);
}

shg_status shg_store_job_finish(shg_store *s, const char *id, const char *owner,
                                const char *error, shg_err *err)
{
    return s->ops->job_finish ? s->ops->job_finish(s, id, owner, error, err)
                              : not_shared(s, err);
}

shg_status shg_store_job_get(shg_store *s, const char *id, shg_store_job *j, shg_err *err)
{
    memset(j, 0, sizeof *j);
    return s->ops->job_get ? s->ops->job_get(s, id, j, err) : not_shared(s, err);
}

void shg_store_job_clear(shg_store_job *j)
{
    free(j->options);
    j->options = NULL;
}

int shg_store_wait(shg_store *s, int timeout_ms, char *what, size_t cap)
{
    if (cap)
        what[0] = '\0';
    if (!s->ops->wait) {
        usleep((useconds_t)timeout_ms * 1000u);
        return 0;
    }
    return s->ops->wait(s, timeout_ms, what, cap);
}

int shg_store_current_version(shg_store *s, char version[17])
{
    version[0] = '\0';
    return s->ops->current_version ? s->ops->current_version(s, version) : 0;
}
