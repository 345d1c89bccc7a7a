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

/* A parser of len bytes, as shg_file_parse calls it (out is the parser's
 * own result pointer). */
typedef shg_status (*shg_parse_fn)(const char *data, size_t len, void *out, shg_err *err);

/* Read path (at most cap bytes) and parse it; every loader of a file
 * (BVH, question sets, models, recordings) goes through here, so an error
 * names its place one way (shg_err_in_file). */
shg_status shg_file_parse(const char *path, size_t cap, shg_parse_fn parse, void *out,
                          shg_err *err);

/* Name the file of an error the one way, as compilers do: "path:LINE:COL:
 * message" when the parser set err->line (and err->column), else "path:
 * message".  A message's own leading "line N: " or "at line N, column C"
 * is dropped, being said by the prefix. */
void shg_err_in_file(shg_err *err, const char *path);

/* Atomically replace path with len bytes of data (mode 0644). */
shg_status shg_file_write_atomic(const char *path, const void *data, size_t len, shg_err *err);

/* Create directory path and its missing parents (mode 0755). */
shg_status shg_mkdirs(const char *path, shg_err *err);

/* Remove leftover temporaries (".*.tmp") of shg_file_write_atomic in dir;
 * returns how many were removed, or -1 when dir cannot be read. */
int shg_dir_clean_tmp(const char *dir);

#endif
