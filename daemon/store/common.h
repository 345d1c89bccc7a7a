/*
 * common.h - helpers both stores (dir.c, pg_*.c) use: recording ids, a
 * recording's label counts, freeing a loaded corpus.
 */
#ifndef SHG_STORE_COMMON_H
#define SHG_STORE_COMMON_H

#include "store.h"

/* Recording ids: "rec-" and 16 lowercase hex digits (any [a-z0-9-] below
 * SHG_ID_MAX is accepted, so that older ids stay valid). */
int shg_store_valid_id(const char *id);
void shg_store_new_id(char id[SHG_ID_MAX]);
/* {"g":3,...}: each label's segment count, labels in byte order (malloc'd,
 * NULL when out of memory). */
char *shg_store_labels_json(const shg_recording *r);
/* What every store checks before it stores a recording, whichever path it
 * came by (a JSON upload, a capture's import): the recording's invariants
 * (shg_recording_check: rate, finite angles within bounds, segments). */
shg_status shg_store_check_recording(const shg_recording *r, shg_err *err);
/* Model versions: 16 lowercase hex digits; a model's file is VERSION.shg
 * in the models directory.  shg_store_version_of takes the version from
 * such a file name (or path): 1, or 0 when it is no model's. */
int shg_store_valid_version(const char *v);
int shg_store_version_of(const char *path, char v[17]);
/* Free the n recordings of r (entries may be NULL) and r. */
void shg_store_free_recordings(shg_recording **r, int n);

#endif
