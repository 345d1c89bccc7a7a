/* contact.c - the MLPG optimum without interpenetration (see contact.h):
 * the scan, the windows, the z-steps and the checks; the x-step is in
 * contact_xstep.c. */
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
    ws->cpair = malloc(T * SHG_NPAIRS);
    ws->crel = malloc(T * M * sizeof(double));
    ws->cz = malloc(T * M * sizeof(double));
    ws->cu = malloc(T * M * sizeof(double));
    ws->ctg = malloc(T * M * sizeof(double));
    ws->con = malloc(T);
    ws->capC = T;
    if (!ws->x0 || !ws->sol || !ws->sub || !ws->crel || !ws->cz || !ws->cu || !ws->ctg ||
        !ws->con || !ws->cpair || !ws->cslot) {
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

/* The MLPG optimum under non-penetration constraints: minimise
 * (x - x0)' A (x - x0), A = W'U^-1W (x0 the trajectory so far: the plain
 * optimum under its held values, a GV trajectory or a posterior draw), with
 * the held entries kept and every frame's clearances >= CONTACT_MARGIN.
 * The constraints couple the angles of one frame, A couples the frames of
 * one angle; ADMM splits the two (Boyd et al. 2011, section 5 and 9): the
 * constrained frames get a copy z_t that carries the constraints, and
 *   x-step  the banded MLPG solve with an extra static term rho/2 |x_t -
 *           (z_t - u_t)|^2 at those frames (shg_mlpg_extra.target: the
 *           banded structure is kept);
 *   z-step  per frame, the nearest pose to x_t + u_t in the rho metric
 *           without interpenetration, inside the limits (shg_hand_separate);
 *   u-step  u_t += x_t - z_t;
 * until x and z agree to CONTACT_TOL degrees.  A frame that penetrates
 * joins the constrained set when found.  Last, a frame whose clearance
 * is still below 0 (by at most what the tolerance leaves) or an angle
 * outside its limits is moved to its nearest valid pose; if that fails
 * (a held start pose inside itself) the request fails, naming the frame
 * and the pair.  When no frame penetrates, nothing runs but the check.
 * All of it runs window by window around the penetrating frames (the
 * local formulation, below). */
#define CONTACT_MARGIN 0.02 /* mm */
#define CONTACT_TOL 0.03    /* degrees */
#define CONTACT_RELAX 1.6
#define CONTACT_GROW 10
#define CONTACT_NEAR 6.0 /* mm */
#define CONTACT_DEEP 0.5 /* mm */
#define CONTACT_MAXIT 400
#define CONTACT_RHO 30.0     /* rho per angle: this times its mean static precision */

#define CONTACT_SCAN 0.01 /* mm: pairs whose bound falls below this are measured */
#define CONTACT_MEMOS 8192 /* constrained frames with a z-step memo (10 MB) */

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

/* The scan of x (shg_clear_scan: in a hold one pair in many is measured),
 * each frame's class bounds kept in ws->cbound; returns the first frame
 * whose clearance is below 0 (exact there), or T; -1 past the deadline. */
static long scan_record(shg_contact_ws *ws, const double *x, long T, double deadline)
{
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    long first = T;
    for (long t = 0; t < T; t++) {
        if (shg_deadline_passed_at(t, deadline))
            return -1;
        double c = shg_clear_scan_next(&sc, shg_skeleton_default(), x + t * M, CONTACT_SCAN, NULL);
        if (c < 0 && first == T)
            first = t;
        double *b = ws->cbound + t * SHG_NCLASSES;
        for (int k = 0; k < SHG_NCLASSES; k++)
            b[k] = shg_clear_scan_class(&sc, k);
    }
    return first;
}

/* The classes of frame t of x, moved from the scanned x0, that are not
 * certainly clear by CONTACT_SCAN (those are measured): a bit mask. */
static unsigned scan_unclear(const shg_contact_ws *ws, const double *lever, const double *x,
                             const double *x0, long t)
{
    double D[SHG_NFINGERS + 1]; /* the palm's 0 */
    shg_hand_moved(lever, x + t * M, x0 + t * M, D);
    const double *b = ws->cbound + t * SHG_NCLASSES;
    const shg_pair_class *cl = shg_pair_classes();
    unsigned m = 0;
    for (int k = 0; k < SHG_NCLASSES; k++)
        if (b[k] - D[cl[k].a] - D[cl[k].b] < CONTACT_SCAN)
            m |= 1u << k;
    return m;
}

static int frame_outside(const double *x, const double *lo, const double *hi)
{
    for (int c = 0; c < M; c++)
        if (x[c] < lo[c] || x[c] > hi[c])
            return 1;
    return 0;
}

/* Frame t joins the constrained set: its copy starts at x_t, its dual at
 * 0, and the pairs it keeps apart are those within CONTACT_NEAR mm now
 * (the others are checked in the last pass). */
static void contact_join(shg_contact_ws *ws, long t, const double *x, const double (*reach)[3])
{
    double clear[SHG_NPAIRS];
    shg_hand_clearances(shg_skeleton_default(), x + t * M, CONTACT_NEAR, clear, NULL);
    for (int p = 0; p < SHG_NPAIRS; p++)
        ws->cpair[t * SHG_NPAIRS + p] = clear[p] < CONTACT_NEAR;
    ws->con[t] = 1;
    /* its z-steps' memo (a frame joining again, in a window solved again,
     * keeps its slot), while there are at most CONTACT_MEMOS (1.2 kB
     * each); without one (or memory) a z-step measures every time */
    if (ws->cslot[t] < 0) {
        if (ws->nmemo == ws->capM && ws->capM < CONTACT_MEMOS) {
            int cap = ws->capM ? 2 * ws->capM : 64;
            cap = cap < CONTACT_MEMOS ? cap : CONTACT_MEMOS;
            shg_separate_memo *m = realloc(ws->cmemo, (size_t)cap * sizeof *m);
            if (m)
                ws->cmemo = m, ws->capM = cap;
        }
        if (ws->nmemo < ws->capM) {
            ws->cmemo[ws->nmemo].reach = reach;
            ws->cslot[t] = ws->nmemo++;
        }
    }
    if (ws->cslot[t] >= 0)
        ws->cmemo[ws->cslot[t]].valid = 0;
    for (int c = 0; c < M; c++)
        ws->cu[t * M + c] = 0, ws->cz[t * M + c] = x[t * M + c];
}

/* The nearest valid pose to v: the local search from v (or so->start)
 * and, given a neighbouring frame's valid pose, again from there (where the
 * search from v stalls deep inside, on a plateau whose way out is
 * sideways, that one lies on the right side).  Of two valid answers the
 * nearer, the projection's own objective: so neighbouring frames stay on
 * one side of an obstacle, where taking the first made two frames of a
 * thumb jump 20 degrees to the other side and back. */
static double separate_near(const shg_skeleton *sk, double *v, shg_separate_opts *so,
                            const double *neighbour)
{
    double v0[M];
    memcpy(v0, v, sizeof v0);
    double c = shg_hand_separate(sk, v, CONTACT_MARGIN, so);
    if (!neighbour)
        return c;
    double v1[M];
    memcpy(v1, v, sizeof v1);
    memcpy(v, v0, sizeof v0);
    const double *keep = so->start;
    so->start = neighbour;
    double c2 = shg_hand_separate(sk, v, CONTACT_MARGIN, so);
    so->start = keep;
    if (c2 >= 0 && c >= 0) {
        double d1 = 0, d2 = 0;
        for (int k = 0; k < M; k++) {
            double w = so->w ? so->w[k] : 1;
            d1 += w * (v1[k] - v0[k]) * (v1[k] - v0[k]);
            d2 += w * (v[k] - v0[k]) * (v[k] - v0[k]);
        }
        if (d2 < d1)
            return c2;
    } else if (c2 >= 0) {
        return c2;
    }
    memcpy(v, v1, sizeof v1);
    return c;
}

static shg_status past_deadline(shg_err *err)
{
    return shg_errf(err, SHG_ETIMEDOUT, "the contact check passed the deadline");
}

/* Past the deadline or canceled (tested at every SHG_DEADLINE_FRAMES-th t;
 * t < 0: now): the status to stop with, else SHG_OK. */
static shg_status stopped(const shg_contact_problem *p, long t, shg_err *err)
{
    if (t >= 0 && t % SHG_DEADLINE_FRAMES)
        return SHG_OK;
    if (shg_deadline_passed(p->deadline))
        return past_deadline(err);
    if (p->cancel && atomic_load(p->cancel))
        return shg_errf(err, SHG_ECANCELED, "the contact check was canceled");
    return SHG_OK;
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
 * CONTACT_PAD), merges with any window it reaches, and is solved again
 * from the start (window_restart).  Frames outside every
 * window keep x0, which the scan found clear.  The x-steps then cost the
 * constrained neighbourhoods, not the sequence, and each window stops
 * when its own constraints hold.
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

typedef struct {
    const shg_skeleton *sk;
    double lo[M], hi[M], lever[M], reach[SHG_NSEGS][3];
    double rho0[M];
} cctx;

/* ADMM over one window (the comment above shg_contact_free says how);
 * *iters and *verified (every frame outside the set checked after the
 * last iteration) are written. */
static shg_status admm_window(shg_contact_ws *ws, const shg_contact_problem *p, cctx *cx,
                              const cwin *w, double *x, int *iters, int *verified, shg_err *err)
{
    const shg_skeleton *sk = cx->sk;
    double *x0 = ws->x0, *rel = ws->crel, *z = ws->cz, *u = ws->cu, *tg = ws->ctg;
    unsigned char *on = ws->con;
    long s = w->t0, e = w->t0 + w->T;
    double rho[M]; /* also the z-step's metric */
    memcpy(rho, cx->rho0, sizeof rho);
    x_kept kept = {0}; /* the x-step's factorisation: kept while the set and rho stay */
    int it;
    *verified = 0;
    shg_status st;
    for (it = 0; it < CONTACT_MAXIT; it++) {
        if ((st = stopped(p, -1, err)))
            return st;
        /* z-step */
        double rmax = 0, smax = 0;
        for (long t = s; t < e; t++) {
            if ((st = stopped(p, t, err)))
                return st;
            if (!on[t])
                continue;
            if (p->budget && ws->work > p->budget)
                return shg_errf(err, SHG_ELIMIT,
                                "the contact check ran out of its work budget (%ld units)",
                                p->budget);
            double v[M];
            unsigned char fr[M];
            double xh[M]; /* over-relaxed (Boyd et al. 3.4.3) */
            for (int c = 0; c < M; c++) {
                /* written so that x_t = z_t gives x_t exactly: an angle
                 * no constraint moves keeps u = 0 and target 0 to the
                 * bit, and the x-step leaves it out */
                xh[c] = x[t * M + c] + (CONTACT_RELAX - 1) * (x[t * M + c] - z[t * M + c]);
                v[c] = xh[c] + u[t * M + c];
                fr[c] = isnan(rel[t * M + c]);
            }
            /* one linearised step from the last z_t; where that leaves the
             * frame deep inside itself (far from the last z_t), the exact
             * projection; what the inexact steps leave is removed by the
             * last pass */
            double v0[M];
            memcpy(v0, v, sizeof v0);
            shg_separate_memo *mm = ws->cslot[t] >= 0 ? &ws->cmemo[ws->cslot[t]] : NULL;
            shg_separate_opts so = {rho, fr, z + t * M, ws->cpair + t * SHG_NPAIRS, 1, mm, &ws->work};
            if (shg_hand_separate(sk, v, CONTACT_MARGIN, &so) < -CONTACT_DEEP) {
                memcpy(v, v0, sizeof v0);
                so.max_steps = 0;
                separate_near(sk, v, &so, t > 0 && on[t - 1] ? z + (t - 1) * M : NULL);
            }
            for (int c = 0; c < M; c++) {
                smax = fmax(smax, fabs(v[c] - z[t * M + c]));
                z[t * M + c] = v[c];
                /* u-step */
                u[t * M + c] += xh[c] - z[t * M + c];
                tg[t * M + c] = fr[c] ? z[t * M + c] - u[t * M + c] - x0[t * M + c] : NAN;
            }
        }
        /* x-step: the correction to x0 */
        st = shg_cx_step(p->win, w, ws, rho, &kept, x, err);
        if (st)
            return st;
        for (long t = s; t < e; t++)
            if (on[t])
                for (int c = 0; c < M; c++)
                    rmax = fmax(rmax, fabs(x[t * M + c] - z[t * M + c]));
        /* frames the correction pushed into each other join (those held
         * at the edges keep x0, which is clear) */
        int joined = 0;
        if (rmax < CONTACT_TOL && smax < CONTACT_TOL) {
            shg_cx_rest(ws, w, &kept, x);
            /* a class of pairs the correction cannot have brought near is
             * not measured (scan_unclear); the others are */
            for (long t = s + w->fix_lo; t < e - w->fix_hi; t++) {
                if (on[t])
                    continue;
                int out = frame_outside(x + t * M, cx->lo, cx->hi);
                unsigned near = out ? 0 : scan_unclear(ws, cx->lever, x, x0, t);
                if (out || (near && shg_hand_clearances_in(sk, x + t * M, 0.0, near) < 0)) {
                    contact_join(ws, t, x, (const double(*)[3])cx->reach);
                    joined = 1;
                    kept.valid = 0;
                }
            }
        }
        /* past CONTACT_GROW iterations rho grows (and u shrinks with it):
         * with non-convex constraints ADMM can cycle between nearby
         * projections; a growing penalty ends that (the x-step then
         * follows z) */
        if (it >= CONTACT_GROW) {
            for (int c = 0; c < M; c++)
                rho[c] *= 1.15;
            kept.valid = 0;
            for (long t = s; t < e; t++)
                if (on[t])
                    for (int c = 0; c < M; c++)
                        u[t * M + c] /= 1.15;
        }
        if (!joined && rmax < CONTACT_TOL && smax < CONTACT_TOL) {
            *verified = 1; /* every frame outside the set just checked */
            break;
        }
    }
    shg_cx_rest(ws, w, &kept, x);
    *iters = it + 1;
    return SHG_OK;
}

/* What the tolerance leaves in window w: each such frame to its nearest
 * valid pose. */
static shg_status window_last_pass(shg_contact_ws *ws, const shg_contact_problem *p, cctx *cx,
                                   const cwin *w, int verified, double *x, shg_err *err)
{
    const shg_skeleton *sk = cx->sk;
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    for (long t = w->t0; t < w->t0 + w->T; t++) {
        shg_status st = stopped(p, t, err);
        if (st)
            return st;
        double *xt = x + t * M;
        if (verified) { /* only the constrained frames can be left */
            if (!ws->con[t] || (shg_hand_clearances(sk, xt, 0.0, NULL, NULL) >= 0 &&
                                !frame_outside(xt, cx->lo, cx->hi)))
                continue;
        } else if (shg_clear_scan_next(&sc, sk, xt, CONTACT_SCAN, NULL) >= 0 &&
                   !frame_outside(xt, cx->lo, cx->hi)) {
            continue;
        }
        shg_clear_scan_reset(&sc); /* this frame moves: measure the next in full */
        unsigned char fr[M];
        for (int c = 0; c < M; c++)
            fr[c] = isnan(ws->crel[t * M + c]);
        shg_separate_opts so = {cx->rho0, fr, NULL, NULL, 0, NULL, &ws->work};
        double got = separate_near(sk, xt, &so, t > 0 ? xt - M : NULL);
        if (got < 0) {
            int wst;
            double cl = shg_hand_clearances(sk, xt, 1e9, NULL, &wst);
            const shg_seg_pair *pr = &shg_contact_pairs()[wst];
            return shg_errf(err, SHG_EINVAL,
                            "frame %ld cannot be made free of interpenetration: %s is %.2f mm "
                            "inside %s%s",
                            t, shg_segment_name(pr->a), -cl, shg_segment_name(pr->b),
                            t <= 1 && p->start_pose ? " (the start pose is held there)" : "");
        }
    }
    return SHG_OK;
}

/* Room for n windows. */
static int ws_reserve_windows(shg_contact_ws *ws, size_t n)
{
    if (n <= ws->capW)
        return 1;
    size_t cap = ws->capW ? 2 * ws->capW : 16;
    cap = cap < n ? n : cap;
    long(*wn)[2] = realloc(ws->win, cap * sizeof *wn);
    if (!wn)
        return 0;
    ws->win = wn;
    ws->capW = cap;
    return 1;
}

static void remove_window(shg_contact_ws *ws, long *nw, long i)
{
    memmove(ws->win + i, ws->win + i + 1, (size_t)(*nw - i - 1) * sizeof *ws->win);
    (*nw)--;
}

/* Is frame t penetrating in the first scan (its class bounds below 0 are
 * measured clearances)? */
static int first_bad_at(const shg_contact_ws *ws, long t)
{
    const double *b = ws->cbound + t * SHG_NCLASSES;
    for (int k = 0; k < SHG_NCLASSES; k++)
        if (b[k] < 0)
            return 1;
    return 0;
}

/* Frames [s, e) as before any window was solved: x0, the frames the scan
 * found penetrating constrained (copies at x0, duals 0), no other. */
static void window_restart(shg_contact_ws *ws, const cctx *cx, long s, long e, double *x)
{
    memcpy(x + s * M, ws->x0 + s * M, (size_t)(e - s) * M * sizeof *x);
    for (long t = s; t < e; t++) {
        ws->con[t] = 0;
        if (first_bad_at(ws, t))
            contact_join(ws, t, x, cx->reach);
    }
}

shg_status shg_contact_free(shg_contact_ws *ws, shg_mlpg_ws *mlpg, const shg_contact_problem *p,
                            double *x, shg_contact_stats *stats, shg_err *err)
{
    int held = p->held ? p->nheld : 0;
    long T = p->T;
    cctx cx;
    cx.sk = shg_skeleton_default();
    for (int c = 0; c < M; c++)
        shg_channel_limits(c, &cx.lo[c], &cx.hi[c]);
    if (stats)
        *stats = (shg_contact_stats){0};
    if (!ws_reserve_bounds(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    long first_bad = scan_record(ws, x, T, p->deadline);
    if (first_bad < 0)
        return past_deadline(err);
    ws->work = 0;
    if (first_bad == T)
        return SHG_OK;
    if (!ws_reserve_contact(ws, (size_t)T) || !ws_reserve_sub(ws, (size_t)p->S))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    ws->mlpg = mlpg;
    shg_hand_levers(cx.sk, cx.lever);
    shg_hand_reach(cx.sk, cx.reach);
    ws->nmemo = 0;
    size_t n = (size_t)T * M;
    memcpy(ws->x0, x, n * sizeof *x);
    for (size_t i = 0; i < n; i++)
        ws->crel[i] = ws->ctg[i] = NAN;
    for (size_t i = 0; i < (size_t)held * M; i++)
        ws->crel[i] = isnan(p->held[i]) ? NAN : 0.0;
    memset(ws->con, 0, (size_t)T);
    for (long t = 0; t < T; t++)
        ws->cslot[t] = -1;
    /* rho: per angle, from the mean static precision of the states */
    for (int c = 0; c < M; c++) {
        double sum = 0;
        for (int q = 0; q < p->S; q++)
            sum += p->ivar[(size_t)q * SHG_NWIN * M + (size_t)c];
        cx.rho0[c] = CONTACT_RHO * sum / p->S;
    }
    /* the penetrating frames join; the windows around them, merged where
     * they meet */
    long nw = 0;
    for (long t = first_bad; t < T; t++) {
        if (!first_bad_at(ws, t)) /* below CONTACT_SCAN the bound is the measured clearance */
            continue;
        contact_join(ws, t, x, (const double(*)[3])cx.reach);
        long s = t - CONTACT_PAD > 0 ? t - CONTACT_PAD : 0;
        long e = t + 1 + CONTACT_PAD < T ? t + 1 + CONTACT_PAD : T;
        if (nw && s <= ws->win[nw - 1][1]) {
            ws->win[nw - 1][1] = e;
            continue;
        }
        if (!ws_reserve_windows(ws, (size_t)nw + 1))
            return shg_errf(err, SHG_ENOMEM, "out of memory");
        ws->win[nw][0] = s;
        ws->win[nw][1] = e;
        nw++;
    }
    int edge = contact_edge(p->win), maxit = 0;
    for (long i = 0; i < nw;) {
        long s = ws->win[i][0], e = ws->win[i][1];
        cwin w;
        window_view(p, ws, s, e, edge, &w);
        window_edges(ws, p, &w, 1);
        int it = 0, verified = 0;
        shg_status st = admm_window(ws, p, &cx, &w, x, &it, &verified, err);
        window_edges(ws, p, &w, 0);
        if (st)
            return st;
        maxit = it > maxit ? it : maxit;
        /* has the correction died out before the held edges? */
        int grow_lo = w.fix_lo && edge_move(ws, x, s + w.fix_lo, 1) > CONTACT_DECAY;
        int grow_hi = w.fix_hi && edge_move(ws, x, e - w.fix_hi - 1, -1) > CONTACT_DECAY;
        if (grow_lo || grow_hi) {
            long g = (e - s) / 2 > CONTACT_PAD ? (e - s) / 2 : CONTACT_PAD;
            if (grow_lo)
                s = s - g > 0 ? s - g : 0;
            if (grow_hi)
                e = e + g < T ? e + g : T;
            while (i + 1 < nw && ws->win[i + 1][0] <= e) {
                e = ws->win[i + 1][1] > e ? ws->win[i + 1][1] : e;
                remove_window(ws, &nw, i + 1);
            }
            while (i > 0 && ws->win[i - 1][1] >= s) {
                s = ws->win[i - 1][0] < s ? ws->win[i - 1][0] : s;
                remove_window(ws, &nw, i - 1);
                i--;
            }
            /* solved again from the start over the larger window (going
             * on from where the smaller one ended takes another path of
             * this non-convex problem: docs/hand-volume.md) */
            ws->win[i][0] = s;
            ws->win[i][1] = e;
            window_restart(ws, &cx, s, e, x);
            continue;
        }
        st = window_last_pass(ws, p, &cx, &w, verified, x, err);
        if (st)
            return st;
        i++;
    }
    if (stats) {
        stats->iters = maxit;
        stats->work = ws->work;
        for (long t = 0; t < T; t++)
            stats->frames += ws->con[t];
    }
    return SHG_OK;
}
