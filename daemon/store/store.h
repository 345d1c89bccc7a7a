/*
 * store.h - where the daemon keeps its corpus, its models, the pointer to
 * the served model and (when shared) the training jobs.  One interface, two
 * stores (docs/scale-out.md):
 *
 * The directory store (the default, store = ""): the state directory.
 *   STATE/corpus/<id>.json       recordings, each written atomically
 *   STATE/models/<version>.shg   models, each written atomically, never changed
 *   STATE/index                  what opening would compute from the corpus, kept
 *                                so that a start does not parse it all again
 *   STATE/current, STATE/previous   the served model's file name and the one
 *                                before it (rollback), each replaced atomically
 * Every file appears complete or not at all (temporary, fsync, rename,
 * fsync of the directory); leftover temporaries of a crash are removed when
 * the store opens.  A model becomes current only after its file is durable,
 * so after a crash at any moment `current` names a complete model.
 *
 * The PostgreSQL store (store = "postgresql://..." or a libpq connection
 * string; store_pg.c): the same things as tables shared by every replica,
 * plus the training jobs (one active job cluster-wide, claimed under a
 * lease).  Models are fetched into STATE/models as files, so that a model
 * is always served from a local file whatever the store.  A model becomes
 * current in the transaction that stores it and ends its job, followed by
 * NOTIFY shigusa.
 *
 * Every function is thread-safe.
 */
#ifndef SHG_STORE_H
#define SHG_STORE_H

#include <stdatomic.h>
#include <stddef.h>

#include "dbuf.h"
#include "model.h"
#include "recording.h"
#include "shg_status.h"

#define SHG_ID_MAX 32

typedef struct shg_store shg_store;

/* Open the store of spec: "" the directory store in dir (created,
 * temporaries cleaned, corpus indexed); otherwise a PostgreSQL connection
 * string or URI, its password read from password_file (may be NULL or "";
 * a password in spec itself is refused), its schema created or migrated,
 * dir its local model cache.  A database that cannot be reached does not
 * fail the open: the store starts down and reconnects (shg_store_up). */
shg_status shg_store_open(const char *spec, const char *password_file, const char *dir,
                          shg_store **out, shg_err *err);
void shg_store_close(shg_store *s);
/* What shigusad -t checks of a store without opening it: a PostgreSQL
 * connection string parses and holds no password, the password file is
 * readable.  "" (the directory store) is always fine. */
shg_status shg_store_check(const char *spec, const char *password_file, shg_err *err);
/* The local directory (the state directory, or the PostgreSQL store's cache). */
const char *shg_store_dir(const shg_store *s);
/* "directory" or "postgresql". */
const char *shg_store_kind(const shg_store *s);
/* Does the store hold the training jobs (shared between replicas)? */
int shg_store_shared(const shg_store *s);
/* Was the last operation able to reach the store (always 1 for a directory)? */
int shg_store_up(const shg_store *s);
/* Times the store lost and regained its database. */
unsigned long long shg_store_reconnects(const shg_store *s);
/* How many stored recordings failed validation when the store opened
 * (moved to STATE/quarantine/, never trained on). */
int shg_store_quarantined(const shg_store *s);
/* How many recordings the open parsed (the others came from STATE/index). */
int shg_store_reparsed(const shg_store *s);

/* Store a validated recording under a new id. */
shg_status shg_store_add(shg_store *s, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                         shg_err *err);
/* The corpus as a JSON object {"count": N, "recordings": [{id, frames,
 * seconds, labels: {label: count}, size}, ...]} (GET /v1/recordings). */
shg_status shg_store_list(shg_store *s, shg_dbuf *out);
/* The stored bytes of a recording (caller frees); SHG_ENOTFOUND. */
shg_status shg_store_get(shg_store *s, const char *id, char **data, size_t *len, shg_err *err);
/* The stored bytes of a recording as an open file (*fd, read-only,
 * close-on-exec; the caller closes it) of *size bytes, to be sent from
 * the file rather than read whole; SHG_ENOTFOUND, or SHG_EINVAL when the
 * store keeps no files (PostgreSQL: shg_store_get). */
shg_status shg_store_open_file(shg_store *s, const char *id, int *fd, uint64_t *size,
                               shg_err *err);
shg_status shg_store_delete(shg_store *s, const char *id, shg_err *err);
/* Load recordings (all when n == 0) for training; *recs is new.  Stops
 * with SHG_ECANCELED as soon as *cancel (may be NULL) is set. */
shg_status shg_store_load(shg_store *s, const char *const *ids, int n, const atomic_int *cancel,
                          shg_recording ***recs, int *count, shg_err *err);
/* Is id a recording of the corpus? */
int shg_store_has(shg_store *s, const char *id);
int shg_store_count(shg_store *s);

/* Write a model file; path receives it. */
shg_status shg_store_save_model(shg_store *s, const shg_model *m, char *path, size_t cap,
                                shg_err *err);
/* Make file (a path in models/) current; the old current becomes previous. */
shg_status shg_store_set_current(shg_store *s, const char *path, shg_err *err);
/* Paths of the current and previous models, or 0 when there is none. */
int shg_store_current(shg_store *s, char *path, size_t cap);
int shg_store_previous(shg_store *s, char *path, size_t cap);
/* Delete the model files of models/ beyond the `keep` newest, never the
 * current or the previous one; returns how many were deleted. */
int shg_store_prune(shg_store *s, int keep);
/* Swap current and previous (rollback). */
shg_status shg_store_rollback(shg_store *s, shg_err *err);

/* One stored model (GET /v1/models). */
typedef struct {
    char version[17];
    double created; /* unix seconds: when it was stored */
    long long size; /* bytes */
    int current, previous;
} shg_store_model;
/* The stored models, newest first (*list is new: free it; n may be 0). */
shg_status shg_store_models(shg_store *s, shg_store_model **list, int *n, shg_err *err);
/* The local file of stored model version (PostgreSQL: fetched into the
 * cache); SHG_ENOTFOUND when the store has no such model. */
shg_status shg_store_model_file(shg_store *s, const char *version, char *path, size_t cap,
                                shg_err *err);
/* Make stored model version current; the old current becomes previous.
 * A shared store tells every replica (NOTIFY 'model VERSION') in the same
 * transaction.  SHG_ENOTFOUND when the store has no such model. */
shg_status shg_store_activate(shg_store *s, const char *version, shg_err *err);

/* Make the model saved at path (by shg_store_save_model) current as one
 * step (PostgreSQL: one transaction that stores its bytes, moves the
 * pointers and ends the job `job` as succeeded when it is still leased to
 * `owner`, then NOTIFY; the directory store ignores job and owner).  When
 * there is no current model yet, base (the model served until now; may be
 * NULL) is stored first and becomes previous, so that rollback can return
 * to it.  SHG_ENOTFOUND: the job's lease was lost to another replica
 * (nothing was changed). */
shg_status shg_store_commit_model(shg_store *s, const char *path, const shg_model *base,
                                  const char *job, const char *owner, shg_err *err);

/* ---- training jobs of a shared store (SHG_EINVAL on a directory) ------- */

typedef struct {
    char id[40];
    char state[12]; /* queued, running, succeeded, failed */
    char stage[16];
    char owner[128];
    char version[17];
    char error[512];
    int iteration, recordings, attempts;
    double progress, ll_per_frame; /* ll: NAN when none yet */
    double created, started, finished; /* unix seconds, 0 when not yet */
    char *options;                     /* the request body (malloc'd, claim only) */
} shg_store_job;

/* Queue a job (options: the validated POST /v1/train body).  When one is
 * queued or running already nothing is queued and SHG_ELIMIT is returned
 * with its id in active. */
shg_status shg_store_job_enqueue(shg_store *s, const char *id, const char *options,
                                 char active[40], shg_err *err);
/* Claim a queued job, or a running one whose lease has expired, for owner
 * for lease_s seconds.  SHG_ENOTFOUND: none to claim.  j->options is new. */
shg_status shg_store_job_claim(shg_store *s, const char *owner, int lease_s, shg_store_job *j,
                               shg_err *err);
/* Extend the lease and record the progress of j (its id, owner and
 * progress fields).  SHG_ENOTFOUND: the lease is lost (stop the job). */
shg_status shg_store_job_heartbeat(shg_store *s, const shg_store_job *j, int lease_s,
                                   shg_err *err);
/* End j as failed with error, or (error NULL) hand it back to the queue
 * for another replica (a shutdown).  Only while owner holds it. */
shg_status shg_store_job_finish(shg_store *s, const char *id, const char *owner,
                                const char *error, shg_err *err);
/* The job id (SHG_ENOTFOUND when there is no such job). */
shg_status shg_store_job_get(shg_store *s, const char *id, shg_store_job *j, shg_err *err);
void shg_store_job_clear(shg_store_job *j);

/* ---- change notifications of a shared store ---------------------------- */

/* Wait up to timeout_ms for a notification on the store's listening
 * connection (opened, and reopened with backoff, as needed).  Returns 1
 * when one arrived (what: "model VERSION", "job ID"), 0 on timeout, -1
 * when the database cannot be reached (after waiting the backoff). */
int shg_store_wait(shg_store *s, int timeout_ms, char *what, size_t cap);
/* The version of the current model in the store ("" when none), or -1 when
 * it cannot be reached. */
int shg_store_current_version(shg_store *s, char version[17]);

#endif
