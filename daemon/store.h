/*
 * store.h - the daemon's state directory: the uploaded corpus and the
 * trained models, crash-safe.
 *
 *   STATE/corpus/<id>.json       recordings, each written atomically
 *   STATE/models/<version>.shg   models, each written atomically, never changed
 *   STATE/index                  what opening would compute from the corpus, kept
 *                                so that a start does not parse it all again
 *   STATE/current, STATE/previous   the served model's file name and the one
 *                                before it (rollback), each replaced atomically
 *
 * Every file appears complete or not at all (temporary, fsync, rename,
 * fsync of the directory); leftover temporaries of a crash are removed when
 * the store opens.  A model becomes current only after its file is durable,
 * so after a crash at any moment `current` names a complete model.
 * One mutex guards the in-memory index; functions are thread-safe.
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

/* Open (create) the state directory, clean temporaries, index the corpus. */
shg_status shg_store_open(const char *dir, shg_store **out, shg_err *err);
void shg_store_close(shg_store *s);
const char *shg_store_dir(const shg_store *s);
/* How many stored recordings failed validation when the store opened
 * (moved to STATE/quarantine/, never trained on). */
int shg_store_quarantined(const shg_store *s);
/* How many recordings the open parsed (the others came from STATE/index). */
int shg_store_reparsed(const shg_store *s);

/* Store a validated recording under a new id. */
shg_status shg_store_add(shg_store *s, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                         shg_err *err);
/* JSON array of {id, frames, seconds, labels: {label: count}, size}. */
shg_status shg_store_list(shg_store *s, shg_dbuf *out);
/* The stored bytes of a recording (caller frees); SHG_ENOTFOUND. */
shg_status shg_store_get(shg_store *s, const char *id, char **data, size_t *len, shg_err *err);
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

#endif
