/* labels.c - label text to labels (labels.h). */
#include "labels.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

shg_status shg_labels_parse(const char *text, int max_labels, shg_synth_label **out, int *n,
                            shg_err *err)
{
    *out = NULL;
    *n = 0;
    int cap = 16, cnt = 0, tok = 0;
    shg_synth_label *v = malloc((size_t)cap * sizeof *v);
    if (!v)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    const char *p = text;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')
            p++;
        if (!*p)
            break;
        const char *b = p;
        while (*p && *p != ' ' && *p != '\t' && *p != '\n' && *p != '\r')
            p++;
        tok++;
        if (cnt >= max_labels) {
            free(v);
            return shg_errf(err, SHG_ELIMIT, "more than %d labels", max_labels);
        }
        if (cnt == cap) {
            cap *= 2;
            shg_synth_label *nv = realloc(v, (size_t)cap * sizeof *nv);
            if (!nv) {
                free(v);
                return shg_errf(err, SHG_ENOMEM, "out of memory");
            }
            v = nv;
        }
        const char *colon = memchr(b, ':', (size_t)(p - b));
        size_t ll = (size_t)((colon ? colon : p) - b);
        char lab[64];
        snprintf(lab, sizeof lab, "%.*s", (int)(ll < 63 ? ll : 63), b);
        if (ll >= SHG_LABEL_MAX || !shg_label_valid(lab)) {
            free(v);
            return shg_errf(err, SHG_EINVAL,
                            "label %d ('%.40s') is not 1..31 characters of [A-Za-z0-9_]", tok,
                            lab);
        }
        memcpy(v[cnt].label, lab, ll + 1);
        v[cnt].seconds = 0;
        if (colon) {
            char num[64], *e;
            snprintf(num, sizeof num, "%.*s", (int)(p - colon - 1 < 63 ? p - colon - 1 : 63),
                     colon + 1);
            errno = 0;
            double s = strtod(num, &e);
            if (e == num || *e || errno || !isfinite(s) || s <= 0) {
                free(v);
                return shg_errf(err, SHG_EINVAL,
                                "label %d ('%s'): the duration after ':' must be a positive "
                                "number of seconds, got '%s'",
                                tok, lab, num);
            }
            v[cnt].seconds = s;
        }
        cnt++;
    }
    if (cnt == 0) {
        free(v);
        return shg_errf(err, SHG_EINVAL, "no labels given (e.g. \"g 1 c 3 4 p\")");
    }
    *out = v;
    *n = cnt;
    return SHG_OK;
}
