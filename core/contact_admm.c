/* contact_admm.c - the contact solver's work on one window (contact.c
 * chooses the windows): ADMM's z-steps and iterations, and the last pass
 * over what its tolerance leaves; the x-step is in contact_xstep.c. */
#include "contact_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "deadline.h"
#include "hand.h"
#include "hand_separate.h"
#include "hand_volume.h"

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
 * local formulation: contact.c). */

#define CONTACT_MARGIN 0.02 /* mm */
#define CONTACT_TOL 0.03    /* degrees */
#define CONTACT_RELAX 1.6
#define CONTACT_GROW 10
#define CONTACT_NEAR 6.0 /* mm */
#define CONTACT_DEEP 0.5 /* mm */
#define CONTACT_MAXIT 400
#define CONTACT_MEMOS 8192 /* constrained frames with a z-step memo (10 MB) */

shg_status shg_cx_past_deadline(shg_err *err)
{
    return shg_errf(err, SHG_ETIMEDOUT, "the contact check passed the deadline");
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
void shg_cx_join(shg_contact_ws *ws, long t, const double *x, const double (*reach)[3])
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

/* Past the deadline or canceled (tested at every SHG_DEADLINE_FRAMES-th t;
 * t < 0: now): the status to stop with, else SHG_OK. */
shg_status shg_cx_stopped(const shg_contact_problem *p, long t, shg_err *err)
{
    if (t >= 0 && t % SHG_DEADLINE_FRAMES)
        return SHG_OK;
    if (shg_deadline_passed(p->deadline))
        return shg_cx_past_deadline(err);
    if (p->cancel && atomic_load(p->cancel))
        return shg_errf(err, SHG_ECANCELED, "the contact check was canceled");
    return SHG_OK;
}

/* ADMM over one window (the comment at the top says how);
 * *iters and *verified (every frame outside the set checked after the
 * last iteration) are written. */
shg_status shg_cx_admm(shg_contact_ws *ws, const shg_contact_problem *p, cctx *cx, const cwin *w,
                       double *x, int *iters, int *verified, shg_err *err)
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
        if ((st = shg_cx_stopped(p, -1, err)))
            return st;
        /* z-step */
        double rmax = 0, smax = 0;
        for (long t = s; t < e; t++) {
            if ((st = shg_cx_stopped(p, t, err)))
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
                    shg_cx_join(ws, t, x, (const double(*)[3])cx->reach);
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

/* What the tolerance leaves in frames [a, b) of a window: each such frame
 * to its nearest valid pose. */
shg_status shg_cx_last_pass(shg_contact_ws *ws, const shg_contact_problem *p, cctx *cx, long a,
                           long b, int verified, double *x, shg_err *err)
{
    const shg_skeleton *sk = cx->sk;
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    for (long t = a; t < b; t++) {
        shg_status st = shg_cx_stopped(p, t, err);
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
