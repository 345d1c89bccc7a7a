/* dbuf.c - growable, capped byte buffer. */
#include "dbuf.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void shg_dbuf_init(shg_dbuf *b, size_t cap)
{
    memset(b, 0, sizeof *b);
    b->cap = cap;
}

void shg_dbuf_free(shg_dbuf *b)
{
    if (!b)
        return;
    free(b->data);
    size_t cap = b->cap;
    shg_dbuf_init(b, cap);
}

static shg_status reserve(shg_dbuf *b, size_t n)
{
    if (b->status)
        return b->status;
    if (n > b->cap - b->len)
        return b->status = SHG_ELIMIT;
    size_t need = b->len + n + 1;
    if (need <= b->alloc)
        return SHG_OK;
    size_t a = b->alloc ? b->alloc : 256;
    while (a < need)
        a = a > ((size_t)-1) / 2 ? need : a * 2;
    char *p = realloc(b->data, a);
    if (!p)
        return b->status = SHG_ENOMEM;
    b->data = p;
    b->alloc = a;
    return SHG_OK;
}

shg_status shg_dbuf_reserve(shg_dbuf *b, size_t n)
{
    return reserve(b, n);
}

shg_status shg_dbuf_add(shg_dbuf *b, const void *p, size_t n)
{
    shg_status s = reserve(b, n);
    if (s)
        return s;
    if (n)
        memcpy(b->data + b->len, p, n);
    b->len += n;
    b->data[b->len] = '\0';
    return SHG_OK;
}

shg_status shg_dbuf_puts(shg_dbuf *b, const char *s)
{
    return shg_dbuf_add(b, s, strlen(s));
}

shg_status shg_dbuf_printf(shg_dbuf *b, const char *fmt, ...)
{
    char small[256];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(small, sizeof small, fmt, ap);
    va_end(ap);
    if (n < 0)
        return b->status ? b->status : (b->status = SHG_EINVAL);
    if ((size_t)n < sizeof small)
        return shg_dbuf_add(b, small, (size_t)n);
    shg_status s = reserve(b, (size_t)n);
    if (s)
        return s;
    va_start(ap, fmt);
    vsnprintf(b->data + b->len, (size_t)n + 1, fmt, ap);
    va_end(ap);
    b->len += (size_t)n;
    return SHG_OK;
}

static const char digit_pairs[201] = "00010203040506070809101112131415161718192021222324"
                                     "25262728293031323334353637383940414243444546474849"
                                     "50515253545556575859606162636465666768697071727374"
                                     "75767778798081828384858687888990919293949596979899";

/* Write the decimal digits of u (no sign) ending at end; returns the start. */
static char *write_uint(char *end, unsigned long long u)
{
    while (u >= 100) {
        unsigned d = (unsigned)(u % 100);
        u /= 100;
        end -= 2;
        end[0] = digit_pairs[2 * d];
        end[1] = digit_pairs[2 * d + 1];
    }
    if (u >= 10) {
        end -= 2;
        end[0] = digit_pairs[2 * u];
        end[1] = digit_pairs[2 * u + 1];
    } else {
        *--end = (char)('0' + u);
    }
    return end;
}

/* Format one value into p (at least 40 bytes); returns the length. */
static int format_fast(char *p, double v, int decimals, const double *pow10,
                       const unsigned long long *ipow10)
{
    double sc = v * pow10[decimals];
    double r = sc < 0 ? sc - 0.5 : sc + 0.5; /* half away from zero, as llround */
    long long q = (long long)r;
    int neg = q < 0;
    unsigned long long u = neg ? (unsigned long long)(-q) : (unsigned long long)q;
    unsigned long long ip = u / ipow10[decimals], fp = u % ipow10[decimals];
    char tmp[48], *end = tmp + sizeof tmp, *start;
    if (fp) {
        int d = decimals;
        while (fp % 10 == 0) { /* strip trailing zeros */
            fp /= 10;
            d--;
        }
        char *fs = write_uint(end, fp);
        while (end - fs < d)
            *--fs = '0';
        *--fs = '.';
        start = write_uint(fs, ip);
    } else {
        start = write_uint(end, ip);
    }
    if (neg && u)
        *--start = '-';
    int n = (int)(end - start);
    memcpy(p, start, (size_t)n);
    return n;
}

static const double pow10_d[10] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
static const unsigned long long pow10_u[10] = {1,      10,      100,      1000,      10000,
                                               100000, 1000000, 10000000, 100000000, 1000000000};

/* printf for what the fast path does not take (|v| >= 1e9, > 9 decimals),
 * trailing zeros and "-0" removed; p holds at least 64 bytes. */
static int format_slow(char *p, double v, int decimals)
{
    int n = snprintf(p, 64, "%.*f", decimals, v);
    if (n <= 0 || n >= 64)
        n = snprintf(p, 64, "%.17g", v);
    if (memchr(p, '.', (size_t)n)) {
        while (n > 0 && p[n - 1] == '0')
            n--;
        if (n > 0 && p[n - 1] == '.')
            n--;
    }
    p[n] = '\0';
    if (!strcmp(p, "-0"))
        return (int)(memcpy(p, "0", 2), 1);
    return n;
}

static int format_num(char *p, double v, int decimals)
{
    if (decimals < 0)
        decimals = 0;
    if (decimals > 17)
        decimals = 17;
    if (decimals <= 9 && fabs(v) < 1e9)
        return format_fast(p, v, decimals, pow10_d, pow10_u);
    return format_slow(p, v, decimals);
}

shg_status shg_dbuf_num(shg_dbuf *b, double v, int decimals)
{
    char tmp[64];
    int n = format_num(tmp, v, decimals);
    return shg_dbuf_add(b, tmp, (size_t)n);
}

shg_status shg_dbuf_nums(shg_dbuf *b, const double *v, int n, int decimals, char sep)
{
    if (n <= 0 || b->status)
        return b->status;
    if (reserve(b, (size_t)n * 65)) {
        /* near the cap: number by number, so the cap is honoured exactly */
        b->status = b->status == SHG_ELIMIT ? SHG_OK : b->status;
        for (int i = 0; i < n && !b->status; i++) {
            shg_dbuf_num(b, v[i], decimals);
            if (i + 1 < n)
                shg_dbuf_add(b, &sep, 1);
        }
        return b->status;
    }
    char *p = b->data + b->len;
    for (int i = 0; i < n; i++) {
        p += format_num(p, v[i], decimals);
        if (i + 1 < n)
            *p++ = sep;
    }
    b->len = (size_t)(p - b->data);
    b->data[b->len] = '\0';
    return SHG_OK;
}

char *shg_dbuf_take(shg_dbuf *b, size_t *len)
{
    char *p = b->data;
    if (len)
        *len = b->len;
    if (!p) {
        p = malloc(1);
        if (p)
            p[0] = '\0';
    }
    b->data = NULL;
    b->len = b->alloc = 0;
    return p;
}

void shg_json_put_safe_string(shg_dbuf *out, const char *s)
{
    shg_dbuf_add(out, "\"", 1);
    for (const unsigned char *q = (const unsigned char *)s; *q; q++) {
        if (*q == '"' || *q == '\\') {
            char e[2] = {'\\', (char)*q};
            shg_dbuf_add(out, e, 2);
        } else if (*q < 0x20 || *q >= 0x7f) {
            shg_dbuf_add(out, "?", 1);
        } else {
            shg_dbuf_add(out, q, 1);
        }
    }
    shg_dbuf_add(out, "\"", 1);
}
