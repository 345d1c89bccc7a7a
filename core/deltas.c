/* deltas.c - dynamic-feature windows and the observation vectors. */
#include "deltas.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"

void shg_windows_default(shg_windows *w)
{
    memset(w, 0, sizeof *w);
    w->L[0] = 0;
    w->w[0][0] = 1;
    w->L[1] = 1;
    w->w[1][0] = -0.5, w->w[1][1] = 0, w->w[1][2] = 0.5;
    w->L[2] = 1;
    w->w[2][0] = 1, w->w[2][1] = -2, w->w[2][2] = 1;
}

shg_status shg_windows_parse(shg_windows *w, int n, const char *text, shg_err *err)
{
    if (n < 1 || n >= SHG_NWIN)
        return shg_errf(err, SHG_EINVAL, "window index %d out of range", n);
    const char *p = text;
    char *end;
    errno = 0;
    long cnt = strtol(p, &end, 10);
    if (end == p || errno || cnt < 1 || cnt > 2 * SHG_WIN_MAXL + 1 || cnt % 2 == 0)
        return shg_errf(err, SHG_EPARSE,
                        "a window starts with its odd coefficient count (1..%d), e.g. \"3 -0.5 0 0.5\"",
                        2 * SHG_WIN_MAXL + 1);
    double c[2 * SHG_WIN_MAXL + 1];
    p = end;
    for (long i = 0; i < cnt; i++) {
        errno = 0;
        c[i] = strtod(p, &end);
        if (end == p || errno || !isfinite(c[i]))
            return shg_errf(err, SHG_EPARSE, "window coefficient %ld is missing or not a number",
                            i + 1);
        p = end;
    }
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')
        p++;
    if (*p)
        return shg_errf(err, SHG_EPARSE, "more numbers than the count %ld in the window", cnt);
    int L = (int)(cnt / 2), nz = 0;
    for (long i = 0; i < cnt; i++)
        nz += c[i] != 0;
    if (!nz)
        return shg_errf(err, SHG_EINVAL, "a window of zeros carries no information");
    w->L[n] = L;
    memset(w->w[n], 0, sizeof w->w[n]);
    memcpy(w->w[n], c, (size_t)cnt * sizeof *c);
    return SHG_OK;
}

typedef struct {
    shg_windows *w;
    int n;
} win_target;

static shg_status win_cb(const char *d, size_t len, void *out, shg_err *e)
{
    win_target *t = out;
    (void)len; /* shg_file_read ends the text with a NUL */
    return shg_windows_parse(t->w, t->n, d, e);
}

shg_status shg_windows_load(shg_windows *w, const char *delta_path, const char *accel_path,
                            shg_err *err)
{
    const char *paths[2] = {delta_path, accel_path};
    for (int k = 0; k < 2; k++) {
        win_target t = {w, k + 1};
        shg_status st = paths[k] ? shg_file_parse(paths[k], 4096, win_cb, &t, err) : SHG_OK;
        if (st)
            return st;
    }
    return SHG_OK;
}

void shg_features(const shg_windows *w, const double *x, int T, double *o, unsigned char *valid)
{
    for (int t = 0; t < T; t++) {
        double *ot = o + (size_t)t * SHG_NFEAT;
        unsigned char mask = 1;
        for (int n = 0; n < SHG_NWIN; n++) {
            int L = w->L[n];
            int ok = t - L >= 0 && t + L < T;
            if (ok)
                mask |= (unsigned char)(1u << n);
            for (int c = 0; c < SHG_NCHAN; c++) {
                double v = 0;
                if (ok)
                    for (int i = -L; i <= L; i++)
                        v += w->w[n][i + L] * x[(size_t)(t + i) * SHG_NCHAN + c];
                ot[shg_feat_of_channel(c, n)] = v;
            }
        }
        if (valid)
            valid[t] = mask;
    }
}
