/* labels.c - label text to labels (labels.h). */
#include "labels.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* [b, e) as a number of seconds: positive, or with zero_ok 0 or more */
static int seconds_at(const char *b, const char *e, int zero_ok, double *out)
{
    char num[64], *end;
    if (e - b < 1 || e - b > 63)
        return 0;
    snprintf(num, sizeof num, "%.*s", (int)(e - b), b);
    errno = 0;
    double s = strtod(num, &end);
    if (end == num || *end || errno || !isfinite(s) || s < 0 || (s == 0 && !zero_ok))
        return 0;
    *out = s;
    return 1;
}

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
        const char *at = memchr(b, '@', (size_t)(p - b));
        const char *tend = at ? at : p; /* the label and its length end here */
        const char *colon = memchr(b, ':', (size_t)(tend - b));
        size_t ll = (size_t)((colon ? colon : tend) - b);
        char lab[64];
        snprintf(lab, sizeof lab, "%.*s", (int)(ll < 63 ? ll : 63), b);
        if (ll >= SHG_LABEL_MAX || !shg_label_valid(lab)) {
            free(v);
            return shg_errf(err, SHG_EINVAL,
                            "labels[%d] '%.40s' is not 1..31 characters of [A-Za-z0-9_]", tok - 1,
                            lab);
        }
        memset(&v[cnt], 0, sizeof v[cnt]);
        memcpy(v[cnt].label, lab, ll + 1);
        if (colon && !seconds_at(colon + 1, tend, 0, &v[cnt].seconds)) {
            free(v);
            return shg_errf(err, SHG_EINVAL,
                            "labels[%d] '%s': the duration after ':' must be a positive "
                            "number of seconds, got '%.*s'",
                            tok - 1, lab, (int)(tend - colon - 1 < 40 ? tend - colon - 1 : 40),
                            colon + 1);
        }
        if (at) {
            if (!seconds_at(at + 1, p, 1, &v[cnt].stroke)) {
                free(v);
                return shg_errf(err, SHG_EINVAL,
                                "labels[%d] '%s': the stroke time after '@' must be a number of "
                                "seconds from the start, 0 or more, got '%.*s'",
                                tok - 1, lab, (int)(p - at - 1 < 40 ? p - at - 1 : 40), at + 1);
            }
            v[cnt].times = SHG_TIME_STROKE;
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
