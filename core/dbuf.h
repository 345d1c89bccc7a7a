/*
 * dbuf.h - growable byte buffer with a hard cap (after curl's dynbuf).
 *
 * Every writer in core (CSV, BVH, JSON, SVG) appends into one of these.
 * Going over the cap is SHG_ELIMIT, running out of memory SHG_ENOMEM; after
 * either the buffer keeps what it had and further appends fail the same way,
 * so a writer can append freely and check the status once at the end.
 * Not thread-safe; one owner at a time.
 */
#ifndef SHG_DBUF_H
#define SHG_DBUF_H

#include <stddef.h>

#include "shg_status.h"

typedef struct {
    char *data;  /* NUL-terminated while len < cap */
    size_t len;
    size_t alloc;
    size_t cap;  /* maximum len */
    shg_status status; /* first failure, sticky */
} shg_dbuf;

/* Initialise an empty buffer that may grow to cap bytes. */
void shg_dbuf_init(shg_dbuf *b, size_t cap);
/* Free the storage; the buffer is empty (and usable) afterwards. NULL ok. */
void shg_dbuf_clear(shg_dbuf *b);
/* Make room for n more bytes without appending (len unchanged). */
shg_status shg_dbuf_reserve(shg_dbuf *b, size_t n);
/* Append n bytes. */
shg_status shg_dbuf_add(shg_dbuf *b, const void *p, size_t n);
/* Append a NUL-terminated string. */
shg_status shg_dbuf_puts(shg_dbuf *b, const char *s);
/* Append printf-style text. */
shg_status shg_dbuf_printf(shg_dbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Append v as printf("%.*f", decimals, v) writes it (the exact binary
 * value rounded to nearest, ties to even), trailing zeros and a bare point
 * then removed, "-0" written as "0" (tests/test_format.c checks 10^7
 * values byte for byte).  Values below 1e9 with up to 9 decimals take an
 * integer fast path (128-bit products, a digit-pair table); the rest go
 * through printf itself. */
shg_status shg_dbuf_num(shg_dbuf *b, double v, int decimals);
/* Append n numbers as shg_dbuf_num would, each followed by sep except the
 * last; the fast way for long rows (one reservation, no per-number call;
 * at 1 to 4 decimals eight numbers at a time where shg_cpu_avx2(), cpu.h). */
shg_status shg_dbuf_nums(shg_dbuf *b, const double *v, int n, int decimals, char sep);

/* Take ownership of the data (caller frees); the buffer becomes empty. */
char *shg_dbuf_take(shg_dbuf *b, size_t *len);

/* Append s as a JSON string (quotes included), escaping as needed and
 * replacing any byte that is not printable ASCII by '?'. */
void shg_json_put_safe_string(shg_dbuf *out, const char *s);

/* Append s as XML or HTML text: & < > " escaped. */
void shg_xml_put_text(shg_dbuf *b, const char *s);

#endif
