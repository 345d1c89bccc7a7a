/*
 * shg_status.h - status codes and the error record shared by every core module.
 *
 * Library code never prints, exits or aborts: a function returns a
 * shg_status and, where a person needs to know where the fault is, fills a
 * caller-owned shg_err with a message and a location (file line/column and
 * a JSON pointer into the offending document).  The caller (CLI, daemon)
 * decides what to log or answer.
 */
#ifndef SHG_STATUS_H
#define SHG_STATUS_H

#include <stddef.h>

typedef enum {
    SHG_OK = 0,
    SHG_ENOMEM,   /* allocation failed */
    SHG_EIO,      /* read/write/fsync/rename failed (errno kept in shg_err) */
    SHG_EPARSE,   /* malformed text (JSON, BVH, numbers) */
    SHG_EINVAL,   /* well-formed but invalid content or argument */
    SHG_ELIMIT,   /* a size cap was exceeded (frames, labels, bytes) */
    SHG_ENOTFOUND, /* a named thing (file, joint, label) does not exist */
    SHG_ENOSPC,    /* a write failed because the disk (or quota) is full */
    SHG_ECANCELED, /* the caller asked the work to stop */
    SHG_EROFS,     /* a write was refused: a read-only file system, or no permission */
    SHG_ETIMEDOUT  /* the work passed its deadline and stopped (shg_deadline.h) */
} shg_status;

/* Caller-owned error record.  All fields are always NUL-terminated. */
typedef struct {
    shg_status code;
    int line;          /* 1-based line in a text file, 0 when not applicable */
    int column;        /* 1-based column, 0 when not applicable */
    char pointer[128]; /* RFC 6901 JSON pointer to the faulty field, or "" */
    char msg[512];     /* one sentence a person can act on */
} shg_err;

/* Short, static description of a status code (like strerror). */
const char *shg_strerror(shg_status s);

/* Reset an error record (NULL is accepted and ignored). */
void shg_err_clear(shg_err *e);

/* Fill e (may be NULL) with code and a printf-style message; returns code so
 * that callers can write `return shg_errf(e, SHG_EINVAL, "...")`. */
shg_status shg_errf(shg_err *e, shg_status code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* shg_errf for a text file's line: the message is "line LINE: ..." and
 * e->line is set (shg_err_in_file then names it "path:LINE: ..."). */
shg_status shg_errf_line(shg_err *e, int line, shg_status code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Set the JSON pointer of e (printf-style); does nothing when e is NULL. */
void shg_err_pointer(shg_err *e, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Prefix the message of e with "prefix: " (e.g. a file name). */
void shg_err_prefix(shg_err *e, const char *prefix);

#endif
