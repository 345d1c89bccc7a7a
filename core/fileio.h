/*
 * fileio.h - whole-file reads with a cap, and atomic file replacement.
 *
 * shg_file_write_atomic never leaves a partial file under the final name:
 * it writes a temporary file in the same directory (name starts with '.'
 * and ends in ".tmp"), fsyncs it, renames it over the target and fsyncs the
 * directory.  A crash at any point leaves either the old file or the new
 * one, plus at most a stray temporary that shg_dir_clean_tmp removes.
 * Thread-safe (no shared state).
 */
#ifndef SHG_FILEIO_H
#define SHG_FILEIO_H

#include <stddef.h>

#include "shg_status.h"

/* Read all of path into a new NUL-terminated buffer (caller frees).
 * More than cap bytes is SHG_ELIMIT. */
shg_status shg_file_read(const char *path, size_t cap, char **data, size_t *len, shg_err *err);

/* Atomically replace path with len bytes of data (mode 0644). */
shg_status shg_file_write_atomic(const char *path, const void *data, size_t len, shg_err *err);

/* Create directory path and its missing parents (mode 0755). */
shg_status shg_mkdirs(const char *path, shg_err *err);

/* Remove leftover temporaries (".*.tmp") of shg_file_write_atomic in dir;
 * returns how many were removed, or -1 when dir cannot be read. */
int shg_dir_clean_tmp(const char *dir);

#endif
