/*
 * backend.h - what a store (dir.c: the state directory; pg_*.c:
 * PostgreSQL) gives the dispatcher (store.c): its operations table and
 * its open function.  The helpers both stores use are common.h.  Nothing
 * outside daemon/store/ includes it.
 */
#ifndef SHG_STORE_BACKEND_H
#define SHG_STORE_BACKEND_H

#include "store.h"

/* One row of function pointers per store; NULL where a store has no such
 * operation (the directory store holds no jobs and sends no notifications). */
typedef struct {
    const char *kind;
    int shared;
    void (*close)(shg_store *s);
    const char *(*dir)(const shg_store *s);
    int (*quarantined)(const shg_store *s);
    int (*reparsed)(const shg_store *s);
    int (*up)(const shg_store *s);
    unsigned long long (*reconnects)(const shg_store *s);
    shg_status (*add)(shg_store *s, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                      shg_err *err);
    shg_status (*list)(shg_store *s, shg_dbuf *out);
    shg_status (*get)(shg_store *s, const char *id, char **data, size_t *len, shg_err *err);
    shg_status (*open_file)(shg_store *s, const char *id, int *fd, uint64_t *size, shg_err *err);
    shg_status (*del)(shg_store *s, const char *id, shg_err *err);
    shg_status (*load)(shg_store *s, const char *const *ids, int n, const atomic_int *cancel,
                       shg_recording ***recs, int *count, shg_err *err);
    int (*has)(shg_store *s, const char *id);
    int (*count)(shg_store *s);
    shg_status (*save_model)(shg_store *s, const shg_model *m, char *path, size_t cap,
                             shg_err *err);
    shg_status (*set_current)(shg_store *s, const char *path, shg_err *err);
    int (*current)(shg_store *s, char *path, size_t cap);
    int (*previous)(shg_store *s, char *path, size_t cap);
    int (*prune)(shg_store *s, int keep);
    shg_status (*rollback)(shg_store *s, shg_err *err);
    shg_status (*models)(shg_store *s, shg_store_model **list, int *n, shg_err *err);
    shg_status (*model_file)(shg_store *s, const char *version, char *path, size_t cap,
                             shg_err *err);
    shg_status (*activate)(shg_store *s, const char *version, shg_err *err);
    shg_status (*commit_model)(shg_store *s, const char *path, const shg_model *base,
                               const char *job, const char *owner, shg_err *err);
    shg_status (*job_enqueue)(shg_store *s, const char *id, const char *options,
                              char active[40], shg_err *err);
    shg_status (*job_claim)(shg_store *s, const char *owner, int lease_s, shg_store_job *j,
                            shg_err *err);
    shg_status (*job_heartbeat)(shg_store *s, const shg_store_job *j, int lease_s,
                                shg_err *err);
    shg_status (*job_finish)(shg_store *s, const char *id, const char *owner, const char *error,
                             shg_err *err);
    shg_status (*job_get)(shg_store *s, const char *id, shg_store_job *j, shg_err *err);
    int (*wait)(shg_store *s, int timeout_ms, char *what, size_t cap);
    int (*current_version)(shg_store *s, char version[17]);
} shg_store_ops;

/* The head of every store's own struct. */
struct shg_store {
    const shg_store_ops *ops;
};

shg_status shg_store_dir_open(const char *dir, shg_store **out, shg_err *err);
shg_status shg_store_pg_check(const char *conninfo, const char *password_file, shg_err *err);
shg_status shg_store_pg_open(const char *conninfo, const char *password_file, const char *dir,
                             shg_store **out, shg_err *err);

#endif
