/* contact.c - the MLPG optimum without interpenetration (see contact.h):
 * the scan and the windows; the work on one window (ADMM, the last pass)
 * is in contact_admm.c, its x-step in contact_xstep.c. */
#include "contact_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "deadline.h"
#include "hand.h"
#include "hand_separate.h"
#include "hand_volume.h"

shg_status shg_contact_ws_new(shg_contact_ws **out)
{
    *out = calloc(1, sizeof **out);
    return *out ? SHG_OK : SHG_ENOMEM;
}

static void free_frames(shg_contact_ws *ws)
{
    free(ws->x0), free(ws->sol), free(ws->sub);
    free(ws->crel), free(ws->cz), free(ws->cu), free(ws->ctg), free(ws->con), free(ws->cpair);
    free(ws->cslot);
    free(ws->cfix), free(ws->ch);
    ws->cfix = ws->ch = NULL;
    ws->x0 = ws->sol = ws->sub = NULL;
    ws->crel = ws->cz = ws->cu = ws->ctg = NULL;
    ws->con = ws->cpair = NULL;
    ws->cslot = NULL;
    ws->capC = 0;
}

void shg_contact_ws_free(shg_contact_ws *ws)
{
    if (!ws)
        return;
    free_frames(ws);
    free(ws->cmemo);
    free(ws->smean);
    free(ws->sivar);
    free(ws->wd);
    free(ws->win);
    free(ws->cbound);
    free(ws);
}

static int ws_reserve_contact(shg_contact_ws *ws, size_t T)
{
    if (T <= ws->capC)
        return 1;
    free_frames(ws);
    ws->x0 = malloc(T * M * sizeof(double));
    ws->sol = malloc(T * M * sizeof(double));
    ws->sub = malloc(T * M * sizeof(double));
    ws->cslot = malloc(T * sizeof *ws->cslot);
    ws->cfix = malloc(T * M * sizeof(double));
    ws->ch = malloc(T * M * sizeof(double));
    ws->cpair = malloc(T * SHG_NPAIRS);
    ws->crel = malloc(T * M * sizeof(double));
    ws->cz = malloc(T * M * sizeof(double));
    ws->cu = malloc(T * M * sizeof(double));
    ws->ctg = malloc(T * M * sizeof(double));
    ws->con = malloc(T);
    ws->capC = T;
    if (!ws->x0 || !ws->sol || !ws->sub || !ws->crel || !ws->cz || !ws->cu || !ws->ctg ||
        !ws->con || !ws->cpair || !ws->cslot || !ws->cfix || !ws->ch) {
        free_frames(ws);
        return 0;
    }
    return 1;
}

static int ws_reserve_sub(shg_contact_ws *ws, size_t S)
{
    if (S <= ws->capS)
        return 1;
    free(ws->smean), free(ws->sivar), free(ws->wd);
    ws->smean = malloc(S * SHG_NWIN * M * sizeof(double));
    ws->sivar = malloc(S * SHG_NWIN * M * sizeof(double));
    ws->wd = malloc(S * sizeof *ws->wd);
    ws->capS = ws->smean && ws->sivar && ws->wd ? S : 0;
    return ws->capS != 0;
}


static int ws_reserve_bounds(shg_contact_ws *ws, size_t T)
{
    if (T <= ws->capB)
        return 1;
    double *b = malloc(T * SHG_NCLASSES * sizeof *b);
    if (!b)
        return 0;
    free(ws->cbound);
    ws->cbound = b;
    ws->capB = T;
    return 1;
}

/* The scan of frames [t0, t1) of x (shg_clear_scan: in a hold one pair
 * in many is measured), each frame's class bounds kept in ws->cbound;
 * returns the first frame whose clearance is below 0 (exact there), or
 * t1; -1 past the deadline. */
static long scan_record(shg_contact_ws *ws, const double *x, long t0, long t1, double deadline)
{
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    long first = t1;
    for (long t = t0; t < t1; t++) {
        if (shg_deadline_passed_at(t - t0, deadline))
            return -1;
        double c = shg_clear_scan_next(&sc, shg_skeleton_default(), x + t * M, CONTACT_SCAN, NULL);
        if (c < 0 && first == t1)
            first = t;
        double *b = ws->cbound + t * SHG_NCLASSES;
        for (int k = 0; k < SHG_NCLASSES; k++)
            b[k] = shg_clear_scan_class(&sc, k);
    }
    return first;
}

/* The local formulation.  A constraint acts on one frame, and the
 * correction it causes, (A + the targets)^-1 applied to a force at that
 * frame, decays geometrically away from it (A is banded and dominated by
 * its static precisions).  So the problem is solved in windows around the
 * constrained frames, each [s, e) holding the correction at 0 in its
 * first and last CONTACT_EDGE(win) frames where it ends inside the
 * sequence: with the rows of W that reach outside it dropped (deltas.h's
 * boundary rule), that is exactly the global objective restricted to
 * corrections that vanish outside the window, so a window's answer is the
 * global one whenever the correction has died out before its edges.  That
 * is checked: where it moves a frame next to a held edge by more than
 * CONTACT_DECAY degrees the window grows (by half its length, at least
 * CONTACT_PAD), takes in the windows it reaches ahead of it, and is
 * solved again from the start (window_restart).  Frames outside every
 * window keep x0, which the scan found clear.  The x-steps then cost the
 * constrained neighbourhoods, not the sequence, and each window stops
 * when its own constraints hold.  The windows are solved in order, none
 * reaches below the last one's end, and none is longer than
 * CONTACT_WINDOW_MAX (a longer run is cut and continued:
 * shg_contact_span): so each is decided by the frames around it, and a
 * stream, which knows a span at a time, solves the same windows.
 *
 * CONTACT_PAD is measured (docs/hand-volume.md): the problem is not
 * convex: a grown window that went on from where the smaller one stopped
 * ended in another local optimum than the whole sequence's ADMM (pads of
 * 24 and 48 frames: up to 10 degrees away, a largest step of 25 degrees
 * where the global answer has 12.6), and solving it again from the start
 * pays for the wasted solve; with 96 windows rarely grow, and every
 * request of scripts/same-motion.py's set stays within 0.4 degrees of the
 * global answer. */
#define CONTACT_PAD 96    /* frames a window reaches beyond its constrained frames */
#define CONTACT_PROBE 4   /* frames next to a held edge whose move is checked */
#define CONTACT_DECAY 0.01 /* degrees: the most such a frame may move */
#define CONTACT_WINDOW_MAX 512 /* frames: the longest window (a stream holds one) */
#define CONTACT_CUT CONTACT_PAD /* frames a cut window gives back to the next */

static int contact_edge(const shg_windows *win)
{
    int h = 0;
    for (int k = 0; k < SHG_NWIN; k++)
        h = win->L[k] > h ? win->L[k] : h;
    return 2 * h; /* rows centred there reach only frames held at 0 */
}

/* The view of frames [s, e) (ws->wd receives the clipped durations). */
static void window_view(const shg_contact_problem *p, shg_contact_ws *ws, long s, long e,
                        int edge, cwin *w)
{
    long cum = 0;
    int q = 0;
    while (q < p->S - 1 && cum + p->d[q] <= s)
        cum += p->d[q++];
    int q0 = q, n = 0;
    for (long t = s; t < e && q < p->S; q++) {
        long end = cum + p->d[q], take = (end < e ? end : e) - t;
        ws->wd[n++] = (int)take;
        t += take;
        cum = end;
    }
    w->t0 = s;
    w->T = e - s;
    w->S = n;
    w->d = ws->wd;
    w->mean = p->mean + (size_t)q0 * SHG_NWIN * M;
    w->ivar = p->ivar + (size_t)q0 * SHG_NWIN * M;
    w->fix_lo = s > 0 ? edge : 0;
    w->fix_hi = e < p->T ? edge : 0;
    if (w->fix_lo + w->fix_hi >= w->T) /* (too short to hold both: whole) */
        w->fix_lo = w->fix_hi = 0;
}

/* Hold (on) or release (off) the correction at a window's edges. */
static void window_edges(shg_contact_ws *ws, const shg_contact_problem *p, const cwin *w, int on)
{
    long held = p->held ? p->nheld : 0;
    for (int side = 0; side < 2; side++) {
        long a = side ? w->t0 + w->T - w->fix_hi : w->t0;
        long b = side ? w->t0 + w->T : w->t0 + w->fix_lo;
        for (long t = a; t < b; t++)
            for (int c = 0; c < M; c++)
                ws->crel[t * M + c] =
                    on || (t < held && !isnan(p->held[t * M + c])) ? 0.0 : NAN;
    }
}

/* The largest move of the CONTACT_PROBE frames next to the held edge at
 * frame a (going up: dir 1, down: -1). */
static double edge_move(const shg_contact_ws *ws, const double *x, long a, int dir)
{
    double mv = 0;
    for (int k = 0; k < CONTACT_PROBE; k++) {
        long t = a + dir * k;
        for (int c = 0; c < M; c++)
            mv = fmax(mv, fabs(x[t * M + c] - ws->x0[t * M + c]));
    }
    return mv;
}




/* Is frame t penetrating in the scan (its class bounds below 0 are
 * measured clearances)? */
static int first_bad_at(const shg_contact_ws *ws, long t)
{
    const double *b = ws->cbound + t * SHG_NCLASSES;
    for (int k = 0; k < SHG_NCLASSES; k++)
        if (b[k] < 0)
            return 1;
    return 0;
}

/* Frames [s, e) as before the window was solved: x0, the frames the scan
 * found penetrating and the window may move constrained (copies at x0,
 * duals 0), no other. */
static void window_restart(shg_contact_ws *ws, const cctx *cx, const cwin *w, double *x)
{
    long s = w->t0, e = w->t0 + w->T;
    memcpy(x + s * M, ws->x0 + s * M, (size_t)(e - s) * M * sizeof *x);
    memset(ws->con + s, 0, (size_t)(e - s));
    for (long t = s + w->fix_lo; t < e - w->fix_hi; t++)
        if (first_bad_at(ws, t))
            shg_cx_join(ws, t, x, cx->reach);
}

/* The first penetrating frame of [t, e), or e. */
static long next_bad(const shg_contact_ws *ws, long t, long e)
{
    while (t < e && !first_bad_at(ws, t))
        t++;
    return t;
}

/* The end of a window reaching to e (exclusive), its penetrating frames
 * from k on not yet looked at: every penetrating frame within CONTACT_PAD
 * of the end pulls it CONTACT_PAD beyond that frame, at most to cap (n:
 * the frames scanned). */
static long window_reach(const shg_contact_ws *ws, long k, long e, long cap, long n)
{
    while (e < cap) {
        long look = e + CONTACT_PAD + 1 < n ? e + CONTACT_PAD + 1 : n;
        long t = next_bad(ws, k, look);
        if (t >= look)
            return e;
        e = t + 1 + CONTACT_PAD < cap ? t + 1 + CONTACT_PAD : cap;
        k = t + 1;
    }
    return cap;
}

/* Where a window [s, e) cut at its longest gives its frames back to the
 * next: the middle of the longest run of frames the scan found clear in
 * its second half, CONTACT_CUT frames or more before its end (there the
 * correction is smallest and the next window begins free of
 * constraints: cutting among constrained frames made the next window's
 * answer turn on the last digits of its first frames, 0.5 degrees between
 * a stream and the whole request); e - CONTACT_CUT when none is clear. */
static long window_cut(const shg_contact_ws *ws, long s, long e)
{
    long best = -1, longest = 0, run = 0;
    for (long k = s + (e - s) / 2; k < e - CONTACT_CUT; k++) {
        run = first_bad_at(ws, k) ? 0 : run + 1;
        if (run > longest)
            longest = run, best = k - run / 2;
    }
    return best >= 0 ? best : e - CONTACT_CUT;
}

/* A continuation's base (shg_contact_span): its first frames
 * are held where the last window left them, not at x0.  With h the
 * smallest correction (h'Ah least) taking those values and 0 at the other
 * held edge, every correction with those values is h + d, d vanishing at
 * the held entries, and (h + d)'A(h + d) = h'Ah + d'Ad (A h is 0 at the
 * free entries): so the window is solved as any other from x0 + h.  The
 * scan's bounds of its free frames are made again from there.  *based: h
 * is not 0 (window_unbase takes it back). */
static shg_status window_base(shg_contact_ws *ws, const shg_contact_problem *p, const cwin *w,
                              const double *x, int *based, shg_err *err)
{
    long s = w->t0, e = w->t0 + w->T;
    double *fix = ws->cfix, *h = ws->ch;
    int any = 0;
    for (long t = s; t < e; t++)
        for (int c = 0; c < M; c++) {
            double v = NAN;
            if (t < s + w->fix_lo)
                v = x[t * M + c] - ws->x0[t * M + c], any |= v != 0;
            else if (t >= e - w->fix_hi)
                v = 0;
            fix[(t - s) * M + c] = v;
        }
    *based = 0;
    if (!any)
        return SHG_OK;
    shg_mlpg_extra ex = {.fix = fix, .homogeneous = 1};
    shg_status st = shg_mlpg_states_ex(ws->mlpg, p->win, w->S, M, w->d, w->mean, w->ivar, NULL,
                                       NULL, &ex, h, err);
    if (st)
        return st;
    /* (x0 kept in h's place: taken back to the bit) */
    for (size_t i = 0; i < (size_t)w->T * M; i++) {
        double v = ws->x0[s * M + i];
        ws->x0[s * M + i] = v + h[i];
        h[i] = v;
    }
    *based = 1;
    if (scan_record(ws, ws->x0, s + w->fix_lo, e, p->deadline) < 0)
        return shg_cx_past_deadline(err);
    return SHG_OK;
}

/* x0 as it was before window_base. */
static void window_unbase(shg_contact_ws *ws, const cwin *w)
{
    memcpy(ws->x0 + w->t0 * M, ws->ch, (size_t)w->T * M * sizeof *ws->ch);
}

/* The local formulation's windows, in order: the first penetrating frame
 * t not yet in a window opens [t - CONTACT_PAD, t + 1 + CONTACT_PAD),
 * which takes in every penetrating frame within CONTACT_PAD of its end,
 * never reaches below the last window's end (the frames before are
 * final) and is at most CONTACT_WINDOW_MAX long; grown, the same.  Each
 * window is decided by the frames up to CONTACT_PAD past its longest
 * reach, so a span that holds those (a stream's) solves it as the whole
 * sequence does. */
shg_status shg_contact_span(shg_contact_ws *ws, shg_mlpg_ws *mlpg, const shg_contact_problem *p,
                            double *x, long from, long *done, long *need,
                            shg_contact_stats *stats, shg_err *err)
{
    long T = p->T, A = p->first, total = p->total ? p->total : p->first + p->T;
    long end = total - A; /* the sequence's end, in the span's frames */
    int last = T >= end;
    int held = p->held && A == 0 ? p->nheld : 0;
    cctx cx;
    cx.sk = shg_skeleton_default();
    for (int c = 0; c < M; c++)
        shg_channel_limits(c, &cx.lo[c], &cx.hi[c]);
    if (stats)
        *stats = (shg_contact_stats){0};
    long d = from, want = from + CONTACT_WINDOW_MAX; /* final frames; frames for more */
    if (from >= T) {
        d = T;
        goto out;
    }
    if (!ws_reserve_bounds(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    ws->work = 0;
    /* the scan of [from, T) (a bound below 0 is a measured clearance:
     * which frames penetrate does not depend on where the scan began) */
    long first_bad = scan_record(ws, x, from, T, p->deadline);
    if (first_bad < 0)
        return shg_cx_past_deadline(err);
    long floor_ = from; /* no window reaches below a final frame */
    if (first_bad < T) {
        if (!ws_reserve_contact(ws, (size_t)T) || !ws_reserve_sub(ws, (size_t)p->S))
            return shg_errf(err, SHG_ENOMEM, "out of memory");
        ws->mlpg = mlpg;
        shg_hand_levers(cx.sk, cx.lever);
        shg_hand_reach(cx.sk, cx.reach);
        ws->nmemo = 0;
        /* rho: per angle, from the mean static precision of the states
         * (of the whole request's: a stream gives it) */
        for (int c = 0; c < M; c++) {
            double sum = 0;
            for (int q = 0; !p->prec && q < p->S; q++)
                sum += p->ivar[(size_t)q * SHG_NWIN * M + (size_t)c];
            cx.rho0[c] = CONTACT_RHO * (p->prec ? p->prec[c] : sum / p->S);
        }
        size_t n = (size_t)T * M;
        memcpy(ws->x0, x, n * sizeof *x);
        if (p->plain) /* the final frames' trajectory before the check */
            memcpy(ws->x0, p->plain, (size_t)from * M * sizeof *x);
        for (size_t i = 0; i < n; i++)
            ws->crel[i] = ws->ctg[i] = NAN;
        for (size_t i = 0; i < (size_t)held * M; i++)
            ws->crel[i] = isnan(p->held[i]) ? NAN : 0.0;
        memset(ws->con, 0, (size_t)T);
        for (long t = 0; t < T; t++)
            ws->cslot[t] = -1;
    }
    int edge = contact_edge(p->win), maxit = 0;
    for (long t = first_bad; t < T; t = next_bad(ws, floor_, T)) {
        long s = t - CONTACT_PAD > floor_ ? t - CONTACT_PAD : floor_;
        long cap = s + CONTACT_WINDOW_MAX < end ? s + CONTACT_WINDOW_MAX : end;
        if (!last && cap + CONTACT_PAD + 1 > T) {
            /* decided by frames past the span: the frames no form of this
             * window can reach are final */
            long lo = t + 1 + CONTACT_PAD - CONTACT_WINDOW_MAX;
            d = lo > floor_ ? lo : floor_;
            want = cap + CONTACT_PAD + 1;
            goto done;
        }
        long e = window_reach(ws, t + 1, t + 1 + CONTACT_PAD < cap ? t + 1 + CONTACT_PAD : cap, cap, T);
        /* a window that meets the last one's end holds that one's last
         * frames as they were made (a continuation, after a cut) */
        int cont = s == floor_ && A + s > 0 && s >= edge;
        long sl = cont ? s - edge : s;
        double keep[edge > 0 ? edge * M : 1];
        if (cont)
            memcpy(keep, x + sl * M, (size_t)edge * M * sizeof *x);
        for (;;) {
            cwin w;
            window_view(p, ws, sl, e, edge, &w);
            w.fix_lo = A + sl > 0 ? edge : 0;
            w.fix_hi = e < end ? edge : 0;
            if (w.fix_lo + w.fix_hi >= w.T) /* (too short to hold both: whole) */
                w.fix_lo = w.fix_hi = 0;
            int based = 0;
            if (cont) {
                shg_status st = window_base(ws, p, &w, x, &based, err);
                if (st)
                    return st;
            }
            window_restart(ws, &cx, &w, x);
            window_edges(ws, p, &w, 1);
            int it = 0, verified = 0;
            shg_status st = shg_cx_admm(ws, p, &cx, &w, x, &it, &verified, err);
            window_edges(ws, p, &w, 0);
            if (st)
                return st;
            maxit = it > maxit ? it : maxit;
            /* has the correction died out before the held edges?  If not,
             * the window grows (half its length, at least CONTACT_PAD, in
             * the bounds above) and is solved again from the start (going
             * on from where the smaller one ended takes another path of
             * this non-convex problem: docs/hand-volume.md) */
            int grow_lo = !cont && w.fix_lo && edge_move(ws, x, sl + w.fix_lo, 1) > CONTACT_DECAY;
            int grow_hi = w.fix_hi && edge_move(ws, x, e - w.fix_hi - 1, -1) > CONTACT_DECAY;
            long g = (e - s) / 2 > CONTACT_PAD ? (e - s) / 2 : CONTACT_PAD, s2 = s, e2 = e;
            if (grow_lo) {
                s2 = s - g > floor_ ? s - g : floor_;
                s2 = e - CONTACT_WINDOW_MAX > s2 ? e - CONTACT_WINDOW_MAX : s2;
            }
            if (grow_hi) {
                long c2 = s2 + CONTACT_WINDOW_MAX < end ? s2 + CONTACT_WINDOW_MAX : end;
                e2 = window_reach(ws, e, e + g < c2 ? e + g : c2, c2, T);
            }
            if (s2 == s && e2 == e) {
                /* a window cut at its longest, with frames to constrain
                 * beyond it, keeps its frames up to a cut (window_cut);
                 * the next one goes on from there */
                long c = e == cap && cap < end ? window_cut(ws, s, e) : e;
                st = shg_cx_last_pass(ws, p, &cx, cont ? s : sl, c, verified, x, err);
                if (st)
                    return st;
                if (cont)
                    memcpy(x + sl * M, keep, (size_t)edge * M * sizeof *x);
                if (based)
                    window_unbase(ws, &w);
                if (c < e) {
                    memcpy(x + c * M, ws->x0 + c * M, (size_t)(e - c) * M * sizeof *x);
                    memset(ws->con + c, 0, (size_t)(e - c));
                    if (scan_record(ws, ws->x0, c, e, p->deadline) < 0)
                        return shg_cx_past_deadline(err);
                }
                for (long k = s; stats && k < c; k++)
                    stats->frames += ws->con[k];
                e = c;
                break;
            }
            if (based)
                window_unbase(ws, &w);
            s = s2, e = e2, sl = cont ? s - edge : s; /* (a continuation grows only ahead) */
        }
        floor_ = e;
    }
    /* no penetrating frame left in the span: the frames a window beyond
     * it cannot reach are final */
    d = last ? T : T + 1 + CONTACT_PAD - CONTACT_WINDOW_MAX;
    d = d > floor_ ? d : floor_;
    want = d + CONTACT_WINDOW_MAX;
done:
    if (stats) {
        stats->iters = maxit;
        stats->work = ws->work;
    }
out:
    *done = d;
    if (need)
        *need = A + (want < end ? want : end);
    return SHG_OK;
}

shg_status shg_contact_free(shg_contact_ws *ws, shg_mlpg_ws *mlpg, const shg_contact_problem *p,
                            double *x, shg_contact_stats *stats, shg_err *err)
{
    shg_contact_problem q = *p;
    q.first = 0;
    q.total = p->T;
    long done;
    return shg_contact_span(ws, mlpg, &q, x, 0, &done, NULL, stats, err);
}
