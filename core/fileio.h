/*
 * fileio.h - whole-file reads with a cap, and atomic file replacement.
 *
 * shg_file_write_atomic never leaves a partial file under the final name:
 * it writes a temporary file in the same directory (name starts with '.'
 * and ends in ".tmp"), fsyncs it, renames it over the target and fsyncs the
 * directory.  A crash at any point leaves either the old file or the new
 * one, plus at most a stray temporary that shg_dir_clean_tmp removes.
 * Only a regular file (or a new path) is replaced so: what exists and is
 * not one (/dev/null, a FIFO, a terminal) is written into in place, never
 * renamed over; a directory is an error.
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

/* The lines of a text that need not be NUL-terminated, one copy at a
 * time: shg_lines_next copies the next line (without its '\n'; a '\r'
 * before it is dropped too) into buf, NUL-terminated, and counts it in
 * it->line.  1: a line; 0: the end; -1: the line has cap bytes or more,
 * -2: it holds a NUL byte (not copied either way; it->line is its number,
 * and the next call goes on after it). */
typedef struct {
    const char *p, *end;
    int line;
} shg_lines;
void shg_lines_init(shg_lines *it, const char *text, size_t len);
int shg_lines_next(shg_lines *it, char *buf, size_t cap);

/* Atomically replace path with len bytes of data (mode 0644); into a
 * device or FIFO in place (above). */
shg_status shg_file_write_atomic(const char *path, const void *data, size_t len, shg_err *err);

/* Create directory path and its missing parents (mode 0755). */
shg_status shg_mkdirs(const char *path, shg_err *err);

/* Remove leftover temporaries (".*.tmp") of shg_file_write_atomic in dir;
 * returns how many were removed, or -1 when dir cannot be read. */
int shg_dir_clean_tmp(const char *dir);

#endif
