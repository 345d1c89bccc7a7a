/* contact_xstep.c - the contact solver's x-step: the banded MLPG solve of
 * the correction with the ADMM targets, over one window (contact_impl.h). */
#include <math.h>
#include <string.h>

#include "contact_impl.h"

static int same_angles(int na0, const int *act0, int na, const int *act)
{
    return na0 == na && !memcmp(act0, act, (size_t)na * sizeof *act);
}

static int x_reuse(const x_kept *kp, const int *act, int na)
{
    return kp->valid && same_angles(kp->na, kp->act, na, act);
}

/* The solve of m angles (act, na of them, as kp knows them): again over
 * the kept factorisation, else afresh from mean and ivar (not read when
 * the factorisation is reused). */
static shg_status x_solve(shg_contact_ws *ws, const shg_windows *win, const cwin *w, int m,
                          const double *mean, const double *ivar, const shg_mlpg_extra *ex,
                          x_kept *kp, const int *act, int na, double *out, shg_err *err)
{
    if (x_reuse(kp, act, na))
        return shg_mlpg_resolve(ws->mlpg, m, ex, out, err);
    shg_mlpg_extra kx = *ex;
    kx.keep = w->T <= X_KEEP_FRAMES;
    shg_status st =
        shg_mlpg_states_ex(ws->mlpg, win, w->S, m, w->d, mean, ivar, NULL, NULL, &kx, out, err);
    kp->valid = !st && kx.keep;
    kp->na = na;
    memcpy(kp->act, act, (size_t)na * sizeof *act);
    return st;
}

/* The x-step over window w: x = x0 + the correction whose held entries
 * (rel) are 0 and whose static features are pulled toward the targets tg
 * with precision rho.  The angles are independent: one none of whose
 * targets differs from 0 has the correction 0 exactly (the minimum of a
 * positive definite quadratic with no linear term), so only the others
 * are solved, gathered into the scratch when they are at most half of
 * the 45 (a thumb pressing on the index finger: 18).  The same solution
 * as the solve over all 45. */
shg_status shg_cx_step(const shg_windows *win, const cwin *w, shg_contact_ws *ws,
                         const double *rho, x_kept *kp, double *x, shg_err *err)
{
    long T = w->T;
    const double *x0 = ws->x0 + w->t0 * M, *rel = ws->crel + w->t0 * M,
                 *tg = ws->ctg + w->t0 * M;
    const unsigned char *con = ws->con + w->t0;
    x += w->t0 * M;
    size_t n = (size_t)T * M;
    unsigned char used[M] = {0};
    for (long t = 0; t < T; t++)
        if (con[t])
            for (int c = 0; c < M; c++)
                used[c] |= tg[t * M + c] != 0 && !isnan(tg[t * M + c]);
    int act[M], na = 0;
    for (int c = 0; c < M; c++)
        if (used[c])
            act[na++] = c;
    if (2 * na > M) {
        kp->gathered = kp->stale = 0;
        shg_mlpg_extra ex = {.fix = rel, .homogeneous = 1, .target = tg, .target_w = rho};
        int all[M];
        for (int c = 0; c < M; c++)
            all[c] = c;
        shg_status st = x_solve(ws, win, w, M, w->mean, w->ivar, &ex, kp, all, M, x, err);
        if (st)
            return st;
        for (size_t i = 0; i < n; i++)
            x[i] += x0[i];
        return SHG_OK;
    }
    double *xs = ws->sol, *rs = ws->sol + (size_t)T * na, *ts = ws->sub, rho_s[M];
    int same = kp->gathered && same_angles(kp->gna, kp->gact, na, act);
    if (!same) {
        memcpy(x, x0, n * sizeof *x);
        kp->gathered = kp->stale = 0;
    }
    if (na == 0)
        return SHG_OK;
    if (!x_reuse(kp, act, na)) /* the pdfs of the solved angles, for a new factorisation */
        for (int q = 0; q < w->S * SHG_NWIN; q++)
            for (int i = 0; i < na; i++) {
                ws->smean[(size_t)q * na + i] = w->mean[(size_t)q * M + act[i]];
                ws->sivar[(size_t)q * na + i] = w->ivar[(size_t)q * M + act[i]];
            }
    /* the held entries and targets of the solved angles: in full for a new
     * set of angles, else only the constrained frames' targets */
    for (long t = 0; t < T; t++) {
        if (same && !con[t])
            continue;
        for (int i = 0; i < na; i++) {
            rs[t * na + i] = rel[t * M + act[i]];
            ts[t * na + i] = tg[t * M + act[i]];
        }
    }
    kp->gathered = 1;
    kp->gna = na;
    memcpy(kp->gact, act, (size_t)na * sizeof *act);
    for (int i = 0; i < na; i++)
        rho_s[i] = rho[act[i]];
    shg_mlpg_extra ex = {.fix = rs, .homogeneous = 1, .target = ts, .target_w = rho_s};
    shg_status st = x_solve(ws, win, w, na, ws->smean, ws->sivar, &ex, kp, act, na, xs, err);
    if (st)
        return st;
    /* the iterations read the constrained frames; the others are written
     * when the set is checked (x_rest) */
    for (long t = 0; t < T; t++)
        if (con[t])
            for (int i = 0; i < na; i++)
                x[t * M + act[i]] = xs[t * na + i] + x0[t * M + act[i]];
    kp->stale = 1;
    return SHG_OK;
}

/* The last x-step's solution in the window's frames outside the
 * constrained set. */
void shg_cx_rest(shg_contact_ws *ws, const cwin *w, x_kept *kp, double *x)
{
    if (!kp->stale)
        return;
    const double *xs = ws->sol, *x0 = ws->x0 + w->t0 * M;
    const unsigned char *con = ws->con + w->t0;
    x += w->t0 * M;
    int na = kp->gna;
    const int *act = kp->gact;
    for (long t = 0; t < w->T; t++)
        if (!con[t])
            for (int i = 0; i < na; i++)
                x[t * M + act[i]] = xs[t * na + i] + x0[t * M + act[i]];
    kp->stale = 0;
}

