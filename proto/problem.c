/* problem.c - problems (RFC 9457) and their problem+json bytes (request.h). */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "request.h"

int shg_problem_set(shg_problem *p, int status, const char *type, const char *title,
                    const char *pointer, const char *fmt, ...)
{
    p->status = status;
    p->type = type;
    p->title = title;
    snprintf(p->pointer, sizeof p->pointer, "%s", pointer ? pointer : "");
    p->ext[0] = '\0';
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(p->detail, sizeof p->detail, fmt, ap);
    va_end(ap);
    return status;
}

void shg_problem_ext(shg_problem *p, const char *fmt, ...)
{
    size_t n = strlen(p->ext);
    if (n + 2 >= sizeof p->ext)
        return;
    if (n)
        p->ext[n++] = ',';
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(p->ext + n, sizeof p->ext - n, fmt, ap);
    va_end(ap);
    if (w < 0 || (size_t)w >= sizeof p->ext - n)
        p->ext[n ? n - 1 : 0] = '\0'; /* never a member cut in half */
}

shg_status shg_problem_write(const shg_problem *p, shg_dbuf *out)
{
    shg_dbuf_printf(out, "{\"type\":\"urn:shigusa:problem:%s\",\"title\":", p->type);
    shg_json_put_safe_string(out, p->title);
    shg_dbuf_printf(out, ",\"status\":%d,\"detail\":", p->status);
    shg_json_put_safe_string(out, p->detail);
    if (p->pointer[0]) {
        shg_dbuf_puts(out, ",\"errors\":[{\"pointer\":");
        shg_json_put_safe_string(out, p->pointer);
        shg_dbuf_puts(out, ",\"detail\":");
        shg_json_put_safe_string(out, p->detail);
        shg_dbuf_puts(out, "}]");
    }
    if (p->ext[0])
        shg_dbuf_printf(out, ",%s", p->ext);
    return shg_dbuf_puts(out, "}\n");
}
