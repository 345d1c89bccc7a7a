/* question.c - context strings, glob matching and HTS question files. */
#include "question.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"

void shg_context_make(const char *prev, const char *cur, const char *next,
                      char out[SHG_CONTEXT_MAX])
{
    snprintf(out, SHG_CONTEXT_MAX, "%s-%s+%s", prev ? prev : cur, cur, next ? next : cur);
}

shg_status shg_context_split(const char *ctx, char prev[SHG_LABEL_MAX], char cur[SHG_LABEL_MAX],
                             char next[SHG_LABEL_MAX])
{
    /* a full context (shapes.h) has its states after a '/' */
    const char *m = strchr(ctx, '-'), *p = m ? strchr(m + 1, '+') : NULL;
    const char *slash = p ? strchr(p + 1, '/') : NULL;
    size_t nl = p ? (slash ? (size_t)(slash - p - 1) : strlen(p + 1)) : 0;
    if (!m || !p || m - ctx >= SHG_LABEL_MAX || p - m - 1 >= SHG_LABEL_MAX ||
        nl >= SHG_LABEL_MAX || p == m + 1)
        return SHG_EINVAL;
    snprintf(prev, SHG_LABEL_MAX, "%.*s", (int)(m - ctx), ctx);
    snprintf(cur, SHG_LABEL_MAX, "%.*s", (int)(p - m - 1), m + 1);
    snprintf(next, SHG_LABEL_MAX, "%.*s", (int)nl, p + 1);
    return SHG_OK;
}

int shg_glob(const char *pat, const char *s)
{
    /* iterative matcher with single-star backtracking: linear for one '*'
     * at a time, never exponential */
    const char *star = NULL, *resume = NULL;
    while (*s) {
        if (*pat == '?' || (*pat && *pat != '*' && *pat == *s)) {
            pat++;
            s++;
        } else if (*pat == '*') {
            star = pat++;
            resume = s;
        } else if (star) {
            pat = star + 1;
            s = ++resume;
        } else {
            return 0;
        }
    }
    while (*pat == '*')
        pat++;
    return *pat == '\0';
}

void shg_qset_free(shg_qset *q)
{
    if (!q)
        return;
    for (int i = 0; i < q->n; i++) {
        for (int k = 0; k < q->q[i].npat; k++)
            free(q->q[i].pat[k]);
        free(q->q[i].pat);
    }
    free(q->q);
    free(q);
}

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r';
}

static shg_status line_err(shg_err *err, int line, const char *msg)
{
    return shg_errf_line(err, line, SHG_EPARSE, "%s", msg);
}

shg_status shg_qset_parse(const char *text, size_t len, shg_qset **out, shg_err *err)
{
    *out = NULL;
    shg_qset *qs = calloc(1, sizeof *qs);
    if (!qs)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    shg_status st = SHG_OK;
    int cap = 0, line = 0;
    const char *p = text, *end = text + len;
    while (p < end) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (!eol)
            eol = end;
        line++;
        const char *q = p;
        while (q < eol && is_space(*q))
            q++;
        if (q == eol || *q == '#') {
            p = eol + 1;
            continue;
        }
        if (eol - q < 3 || strncmp(q, "QS", 2) || !is_space(q[2])) { /* q[2] inside the line */
            st = line_err(err, line, "expected QS \"name\" {pattern,...}");
            goto fail;
        }
        q += 2;
        while (q < eol && is_space(*q))
            q++;
        if (q >= eol || *q != '"') {
            st = line_err(err, line, "the question name must be in double quotes");
            goto fail;
        }
        const char *nb = ++q;
        while (q < eol && *q != '"')
            q++;
        if (q >= eol || q == nb || q - nb >= SHG_QS_NAME_MAX) {
            st = line_err(err, line, "question name missing, unterminated or longer than 63");
            goto fail;
        }
        if (qs->n >= SHG_QS_MAX_QUESTIONS) {
            st = line_err(err, line, "more than 1024 questions");
            goto fail;
        }
        if (qs->n == cap) {
            cap = cap ? 2 * cap : 32;
            shg_question *nq = realloc(qs->q, (size_t)cap * sizeof *nq);
            if (!nq) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                goto fail;
            }
            qs->q = nq;
        }
        shg_question *cq = &qs->q[qs->n++];
        memset(cq, 0, sizeof *cq);
        snprintf(cq->name, sizeof cq->name, "%.*s", (int)(q - nb), nb);
        for (int i = 0; i < qs->n - 1; i++)
            if (!strcmp(qs->q[i].name, cq->name)) {
                st = line_err(err, line, "duplicate question name");
                goto fail;
            }
        q++;
        while (q < eol && is_space(*q))
            q++;
        if (q >= eol || *q != '{') {
            st = line_err(err, line, "expected '{' before the patterns");
            goto fail;
        }
        q++;
        cq->pat = calloc(SHG_QS_MAX_PATTERNS, sizeof *cq->pat);
        if (!cq->pat) {
            st = shg_errf(err, SHG_ENOMEM, "out of memory");
            goto fail;
        }
        int closed = 0;
        while (q < eol) {
            while (q < eol && is_space(*q))
                q++;
            if (q < eol && *q == '}') {
                closed = 1;
                q++;
                break;
            }
            const char *pb = q;
            while (q < eol && *q != ',' && *q != '}' && !is_space(*q))
                q++;
            size_t pl = (size_t)(q - pb);
            /* HTS writes patterns in double quotes inside the braces */
            if (pl >= 2 && pb[0] == '"' && pb[pl - 1] == '"')
                pb++, pl -= 2;
            if (pl == 0 || pl >= SHG_CONTEXT_MAX) {
                st = line_err(err, line, "empty or overlong pattern");
                goto fail;
            }
            if (cq->npat >= SHG_QS_MAX_PATTERNS) {
                st = line_err(err, line, "more than 256 patterns in one question");
                goto fail;
            }
            if (!(cq->pat[cq->npat] = malloc(pl + 1))) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                goto fail;
            }
            memcpy(cq->pat[cq->npat], pb, pl);
            cq->pat[cq->npat++][pl] = '\0';
            while (q < eol && is_space(*q))
                q++;
            if (q < eol && *q == ',')
                q++;
        }
        if (!closed || cq->npat == 0) {
            st = line_err(err, line, "patterns must be a non-empty list closed by '}'");
            goto fail;
        }
        while (q < eol && is_space(*q))
            q++;
        if (q < eol) {
            st = line_err(err, line, "unexpected text after '}'");
            goto fail;
        }
        p = eol + 1;
    }
    if (qs->n == 0) {
        st = shg_errf(err, SHG_EINVAL, "the question set is empty");
        goto fail;
    }
    *out = qs;
    return SHG_OK;
fail:
    shg_qset_free(qs);
    return st;
}

static shg_status parse_cb(const char *d, size_t n, void *out, shg_err *e)
{
    return shg_qset_parse(d, n, out, e);
}

shg_status shg_qset_load(const char *path, shg_qset **out, shg_err *err)
{
    *out = NULL;
    return shg_file_parse(path, (size_t)1 << 22, parse_cb, out, err);
}

int shg_question_match(const shg_question *q, const char *ctx)
{
    for (int k = 0; k < q->npat; k++)
        if (shg_glob(q->pat[k], ctx))
            return 1;
    return 0;
}

shg_status shg_qset_write(const shg_qset *q, shg_dbuf *b)
{
    for (int i = 0; i < q->n; i++) {
        shg_dbuf_printf(b, "QS \"%s\" {", q->q[i].name);
        for (int k = 0; k < q->q[i].npat; k++)
            shg_dbuf_printf(b, "%s%s", k ? "," : "", q->q[i].pat[k]);
        shg_dbuf_puts(b, "}\n");
    }
    return b->status;
}

static int label_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_';
}

void shg_qset_labels(const shg_qset *q, char (*labels)[SHG_LABEL_MAX], int *n, int cap)
{
    for (int i = 0; i < q->n; i++)
        for (int k = 0; k < q->q[i].npat; k++) {
            const char *s = q->q[i].pat[k];
            while (*s) {
                if (!label_char(*s)) {
                    s++;
                    continue;
                }
                const char *b = s;
                while (label_char(*s))
                    s++;
                if (s - b >= SHG_LABEL_MAX)
                    continue;
                char tmp[SHG_LABEL_MAX];
                snprintf(tmp, sizeof tmp, "%.*s", (int)(s - b), b);
                int dup = 0;
                for (int j = 0; j < *n && !dup; j++)
                    dup = !strcmp(labels[j], tmp);
                if (!dup && *n < cap)
                    memcpy(labels[(*n)++], tmp, SHG_LABEL_MAX);
            }
        }
}
