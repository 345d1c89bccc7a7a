/* shg_status.c - status strings and error-record helpers. */
#include "shg_status.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *shg_strerror(shg_status s)
{
    switch (s) {
    case SHG_OK:
        return "success";
    case SHG_ENOMEM:
        return "out of memory";
    case SHG_EIO:
        return "input/output error";
    case SHG_EPARSE:
        return "parse error";
    case SHG_EINVAL:
        return "invalid content";
    case SHG_ELIMIT:
        return "size limit exceeded";
    case SHG_ENOTFOUND:
        return "not found";
    case SHG_ENOSPC:
        return "no space left";
    case SHG_ECANCELED:
        return "cancelled";
    case SHG_EROFS:
        return "write refused (read-only file system or no permission)";
    case SHG_ETIMEDOUT:
        return "deadline passed";
    }
    return "unknown status";
}

void shg_err_clear(shg_err *e)
{
    if (!e)
        return;
    memset(e, 0, sizeof *e);
}

shg_status shg_errf(shg_err *e, shg_status code, const char *fmt, ...)
{
    if (!e)
        return code;
    e->code = code;
    va_list ap;
    char tmp[sizeof e->msg * 4];
    va_start(ap, fmt);
    vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    snprintf(e->msg, sizeof e->msg, "%.*s", (int)sizeof e->msg - 1, tmp);
    return code;
}

void shg_err_pointer(shg_err *e, const char *fmt, ...)
{
    if (!e)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e->pointer, sizeof e->pointer, fmt, ap);
    va_end(ap);
}

shg_status shg_errf_line(shg_err *e, int line, shg_status code, const char *fmt, ...)
{
    if (!e)
        return code;
    char tmp[sizeof e->msg * 4];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    shg_errf(e, code, "line %d: %s", line, tmp);
    e->line = line;
    return code;
}

void shg_err_prefix(shg_err *e, const char *prefix)
{
    if (!e || !prefix)
        return;
    char old[sizeof e->msg];
    memcpy(old, e->msg, sizeof old);
    shg_errf(e, e->code, "%s: %s", prefix, old);
}
