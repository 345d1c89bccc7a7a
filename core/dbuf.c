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

shg_status shg_dbuf_num(shg_dbuf *b, double v, int decimals)
{
    static const double pow10[10] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
    char tmp[64];
    int n;
    if (decimals < 0)
        decimals = 0;
    if (decimals > 17)
        decimals = 17;
    if (decimals <= 9 && fabs(v) < 1e9) {
        /* fast path: scaled integer, rounded half away from zero */
        double sc = v * pow10[decimals];
        long long q = llround(sc);
        int neg = q < 0;
        unsigned long long u = neg ? (unsigned long long)(-q) : (unsigned long long)q;
        char dig[32];
        int nd = 0;
        do {
            dig[nd++] = (char)('0' + u % 10);
            u /= 10;
        } while (u);
        while (nd <= decimals)
            dig[nd++] = '0';
        /* strip trailing zeros of the fraction */
        int fz = 0;
        while (fz < decimals && dig[fz] == '0')
            fz++;
        n = 0;
        if (neg && !(fz == decimals && nd == decimals + 1 && dig[nd - 1] == '0'))
            tmp[n++] = '-';
        for (int i = nd - 1; i >= decimals; i--)
            tmp[n++] = dig[i];
        if (fz < decimals) {
            tmp[n++] = '.';
            for (int i = decimals - 1; i >= fz; i--)
                tmp[n++] = dig[i];
        }
        return shg_dbuf_add(b, tmp, (size_t)n);
    }
    n = snprintf(tmp, sizeof tmp, "%.*f", decimals, v);
    if (n <= 0 || (size_t)n >= sizeof tmp)
        n = snprintf(tmp, sizeof tmp, "%.17g", v);
    if (memchr(tmp, '.', (size_t)n)) {
        while (n > 0 && tmp[n - 1] == '0')
            n--;
        if (n > 0 && tmp[n - 1] == '.')
            n--;
    }
    tmp[n] = '\0';
    if (strcmp(tmp, "-0") == 0)
        return shg_dbuf_add(b, "0", 1);
    return shg_dbuf_add(b, tmp, (size_t)n);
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
