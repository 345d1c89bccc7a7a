/* synth.c - from labels to angles (see synth.h). */
#include "synth.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "duration.h"
#include "mlpg.h"

#define NS SHG_NSTATE
#define M SHG_NCHAN

struct shg_synth_ws {
    shg_mlpg_ws *mlpg;
    size_t cap;   /* states */
    double *mean; /* states x 3 x 45 */
    double *ivar;
};

void shg_synth_default_opts(shg_synth_opts *o)
{
    *o = (shg_synth_opts){1.0, 0, 1.0, 0, 0, SHG_SYNTH_MLPG};
}

shg_status shg_synth_ws_new(shg_synth_ws **out)
{
    shg_synth_ws *ws = calloc(1, sizeof *ws);
    if (!ws || shg_mlpg_ws_new(&ws->mlpg)) {
        free(ws);
        *out = NULL;
        return SHG_ENOMEM;
    }
    *out = ws;
    return SHG_OK;
}

void shg_synth_ws_free(shg_synth_ws *ws)
{
    if (!ws)
        return;
    shg_mlpg_ws_free(ws->mlpg);
    free(ws->mean);
    free(ws->ivar);
    free(ws);
}

void shg_synth_result_free(shg_synth_result *r)
{
    if (!r)
        return;
    free(r->seg);
    free(r->angles);
    free(r->pdf);
    free(r);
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

static int ws_reserve(shg_synth_ws *ws, size_t S)
{
    if (S <= ws->cap)
        return 1;
    double *a = realloc(ws->mean, S * SHG_NWIN * M * sizeof *a);
    if (a)
        ws->mean = a;
    double *b = a ? realloc(ws->ivar, S * SHG_NWIN * M * sizeof *b) : NULL;
    if (!b)
        return 0;
    ws->ivar = b;
    ws->cap = S;
    return 1;
}

shg_status shg_synthesize(const shg_model *m, const shg_synth_label *labels, int n,
                          const shg_synth_opts *o, shg_synth_ws *ws, shg_synth_result **out,
                          shg_err *err)
{
    *out = NULL;
    if (n < 1)
        return shg_errf(err, SHG_EINVAL, "no labels to synthesise");
    if (!(o->speed > 0 && isfinite(o->speed)))
        return shg_errf(err, SHG_EINVAL, "speed must be a positive number, got %g", o->speed);
    for (int k = 0; k < n; k++)
        if (!shg_model_label_known(m, labels[k].label))
            return shg_errf(err, SHG_ENOTFOUND,
                            "label %d ('%s') is not known to this model; known labels: %s", k + 1,
                            labels[k].label, shg_model_labels_text(m));
    shg_status st = SHG_OK;
    shg_synth_result *r = calloc(1, sizeof *r);
    double *dm = malloc((size_t)n * NS * sizeof *dm), *dv = malloc((size_t)n * NS * sizeof *dv);
    int *d = malloc((size_t)n * NS * sizeof *d);
    if (!r || !dm || !dv || !d)
        goto nomem;
    r->fps = shg_model_fps(m);
    r->nseg = n;
    r->seg = calloc((size_t)n, sizeof *r->seg);
    if (!r->seg)
        goto nomem;
    /* 1-2. contexts and duration pdfs */
    for (int k = 0; k < n; k++) {
        shg_synth_segment *s = &r->seg[k];
        snprintf(s->label, SHG_LABEL_MAX, "%s", labels[k].label);
        shg_context_make(k > 0 ? labels[k - 1].label : NULL, labels[k].label,
                         k + 1 < n ? labels[k + 1].label : NULL, s->context);
        const double *mu, *var;
        shg_model_dur_pdf(m, s->context, &mu, &var);
        memcpy(dm + (size_t)k * NS, mu, NS * sizeof *dm);
        memcpy(dv + (size_t)k * NS, var, NS * sizeof *dv);
    }
    /* durations: targets per label, speed over each run of labels without */
    for (int k = 0; k < n;) {
        if (labels[k].seconds > 0) {
            shg_dur_target(dm + (size_t)k * NS, dv + (size_t)k * NS, NS,
                           labels[k].seconds * r->fps, d + (size_t)k * NS);
            k++;
            continue;
        }
        int e = k;
        while (e < n && labels[e].seconds <= 0)
            e++;
        int ns = (e - k) * NS;
        if (o->speed == 1.0) {
            shg_dur_default(dm + (size_t)k * NS, ns, d + (size_t)k * NS);
        } else {
            double sm = 0;
            for (int i = 0; i < ns; i++)
                sm += dm[(size_t)k * NS + (size_t)i];
            shg_dur_target(dm + (size_t)k * NS, dv + (size_t)k * NS, ns, sm / o->speed,
                           d + (size_t)k * NS);
        }
        k = e;
    }
    long T = 0;
    for (int k = 0; k < n; k++) {
        r->seg[k].first = (int)T;
        for (int i = 0; i < NS; i++) {
            r->seg[k].dur[i] = d[k * NS + i];
            T += d[k * NS + i];
        }
        r->seg[k].last = (int)T - 1;
        if (T > 100000000L) {
            st = shg_errf(err, SHG_ELIMIT, "the request is too long");
            goto fail;
        }
    }
    if (o->max_frames > 0 && T > o->max_frames) {
        st = shg_errf(err, SHG_ELIMIT,
                      "the request would generate %ld frames (%.1f s), over the limit of %d "
                      "frames",
                      T, T / r->fps, o->max_frames);
        goto fail;
    }
    r->nframes = (int)T;
    r->angles = malloc((size_t)T * M * sizeof *r->angles);
    int S = n * NS;
    if (!r->angles || !ws_reserve(ws, (size_t)S))
        goto nomem;
    /* 3. per-state means and precisions (the solver applies the boundary rule) */
    const shg_windows *win = shg_model_windows(m);
    for (int k = 0; k < n; k++)
        for (int i = 0; i < NS; i++) {
            double *ms = ws->mean + (size_t)(k * NS + i) * SHG_NWIN * M;
            double *ps = ws->ivar + (size_t)(k * NS + i) * SHG_NWIN * M;
            for (int s = 0; s < SHG_NSTREAM; s++) {
                const double *mu, *var;
                shg_model_stream_pdf(m, r->seg[k].context, i, s, &mu, &var);
                for (int w = 0; w < SHG_NWIN; w++)
                    for (int c = 0; c < SHG_STREAM_STATIC; c++) {
                        ms[w * M + s * 9 + c] = mu[w * 9 + c];
                        ps[w * M + s * 9 + c] = 1.0 / var[w * 9 + c];
                    }
            }
        }
    if (o->keep_pdf) {
        r->pdf = malloc((size_t)T * 2 * SHG_NWIN * M * sizeof *r->pdf);
        if (!r->pdf)
            goto nomem;
        long t = 0;
        for (int q0 = 0; q0 < S; q0++)
            for (int j = 0; j < d[q0]; j++, t++) {
                double *q = r->pdf + (size_t)t * 2 * SHG_NWIN * M;
                const double *ms = ws->mean + (size_t)q0 * SHG_NWIN * M;
                const double *ps = ws->ivar + (size_t)q0 * SHG_NWIN * M;
                for (int w = 0; w < SHG_NWIN; w++) {
                    int out_of = t - win->L[w] < 0 || t + win->L[w] >= T;
                    for (int c = 0; c < M; c++) {
                        q[w * M + c] = ms[w * M + c];
                        q[SHG_NWIN * M + w * M + c] =
                            (w > 0 && out_of) ? INFINITY : 1.0 / ps[w * M + c];
                    }
                }
            }
    }
    /* 4. generation */
    if (o->mode == SHG_SYNTH_MEANS) {
        long t = 0;
        for (int q0 = 0; q0 < S; q0++)
            for (int j = 0; j < d[q0]; j++, t++)
                memcpy(r->angles + (size_t)t * M, ws->mean + (size_t)q0 * SHG_NWIN * M,
                       M * sizeof(double));
    } else if (o->mode == SHG_SYNTH_KEYPOSE) {
        /* key pose of label k: its middle state's static means, at the
         * label's middle frame; linear in between, constant outside */
        int k = 0;
        for (long t = 0; t < T; t++) {
            while (k + 1 < n && t >= (r->seg[k + 1].first + r->seg[k + 1].last) / 2)
                k++;
            int c0 = (r->seg[k].first + r->seg[k].last) / 2;
            const double *p0 = ws->mean + (size_t)(k * NS + NS / 2) * SHG_NWIN * M;
            const double *p1 = p0;
            double u = 0;
            if (t > c0 && k + 1 < n) {
                int c1 = (r->seg[k + 1].first + r->seg[k + 1].last) / 2;
                p1 = ws->mean + (size_t)((k + 1) * NS + NS / 2) * SHG_NWIN * M;
                u = (double)(t - c0) / (c1 - c0);
            }
            for (int c = 0; c < M; c++)
                r->angles[(size_t)t * M + c] = (1 - u) * p0[c] + u * p1[c];
        }
    } else {
        const double *gvm = NULL, *gvv = NULL;
        double gm[M], gp[M];
        if (o->gv) {
            shg_model_gv(m, &gvm, &gvv);
            for (int c = 0; c < M; c++) {
                gm[c] = gvm[c] * o->gv_weight;
                gp[c] = 1.0 / gvv[c];
            }
        }
        st = shg_mlpg_states(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, o->gv ? gm : NULL,
                             o->gv ? gp : NULL, r->angles, err);
        if (st)
            goto fail;
    }
    free(dm);
    free(dv);
    free(d);
    *out = r;
    return SHG_OK;
nomem:
    st = shg_errf(err, SHG_ENOMEM, "out of memory");
fail:
    free(dm);
    free(dv);
    free(d);
    shg_synth_result_free(r);
    return st;
}
