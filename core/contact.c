/* contact.c - the MLPG optimum without interpenetration (see contact.h). */
#include "contact.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "deadline.h"
#include "hand.h"
#include "hand_separate.h"
#include "hand_volume.h"

#define M SHG_NCHAN

struct shg_contact_ws {
    /* borrowed for one call of shg_contact_free */
    shg_mlpg_ws *mlpg;
    const double *mean, *ivar; /* the problem's pdfs: states x 3 x 45 */
    size_t capC;  /* frames of the per-frame arrays below */
    double *x0;   /* T x 45: the trajectory before the check */
    double *sol;  /* T x 45: the x-step's gathered solution, then its held entries */
    double *sub;  /* T x 45: the x-step's gathered targets */
    double *crel; /* T x 45: held entries of the correction (0), NAN free */
    double *cz, *cu, *ctg; /* T x 45: ADMM copies, scaled duals, x-step targets */
    unsigned char *con;    /* T: frame constrained */
    unsigned char *cpair;  /* T x SHG_NPAIRS: pairs kept apart at a constrained frame */
    int *cslot;            /* T: a constrained frame's memo in cmemo, or -1 */
    shg_separate_memo *cmemo; /* the z-steps' memos (shg_separate_memo), nmemo used */
    int capM, nmemo;
    size_t capB;           /* frames of cbound */
    double *cbound;        /* T x SHG_NCLASSES: the first scan's clearance bounds (scan_record) */
    size_t capS;           /* states of the x-step's own pdfs */
    double *smean, *sivar; /* states x 3 x (the angles the x-step solves) */
};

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
    free(ws->smean), free(ws->sivar);
    ws->smean = malloc(S * SHG_NWIN * M * sizeof(double));
    ws->sivar = malloc(S * SHG_NWIN * M * sizeof(double));
    ws->capS = ws->smean && ws->sivar ? S : 0;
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
 * and the pair.  When no frame penetrates, nothing runs but the check. */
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
    /* its z-steps' memo, while there are at most CONTACT_MEMOS (1.2 kB
     * each); without one (or memory) a z-step measures every time */
    ws->cslot[t] = -1;
    if (ws->nmemo == ws->capM && ws->capM < CONTACT_MEMOS) {
        int cap = ws->capM ? 2 * ws->capM : 64;
        cap = cap < CONTACT_MEMOS ? cap : CONTACT_MEMOS;
        shg_separate_memo *m = realloc(ws->cmemo, (size_t)cap * sizeof *m);
        if (m)
            ws->cmemo = m, ws->capM = cap;
    }
    if (ws->nmemo < ws->capM) {
        shg_separate_memo *m = &ws->cmemo[ws->nmemo];
        m->reach = reach;
        m->valid = 0;
        ws->cslot[t] = ws->nmemo++;
    }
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

/* The x-step's kept factorisation: valid while the constrained set and
 * rho stay (contact_free clears it when a frame joins or rho grows) and
 * the same angles are solved.  Kept only up to X_KEEP_FRAMES: the pivots
 * cost 8 bytes a frame and angle (48 padded), some 7 MB there, and on long
 * requests the re-solves save less (rho grows after CONTACT_GROW
 * iterations, and every change of it needs a new factorisation). */
#define X_KEEP_FRAMES 20000
typedef struct {
    int valid, na, act[M];
    /* x_step's gathered columns (held entries and targets of the angles
     * gna, gact; the targets change only in constrained frames, which
     * never leave the set) and x's other columns already x0 */
    int gathered, gna, gact[M];
    /* the solved angles of the frames outside the set not yet written to
     * x (x_rest writes them from the solution, still in ws->sol) */
    int stale;
} x_kept;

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
static shg_status x_solve(shg_contact_ws *ws, const shg_windows *win, int S, const int *d, long T,
                          int m, const double *mean, const double *ivar, const shg_mlpg_extra *ex,
                          x_kept *kp, const int *act, int na, double *out, shg_err *err)
{
    if (x_reuse(kp, act, na))
        return shg_mlpg_resolve(ws->mlpg, m, ex, out, err);
    shg_mlpg_extra kx = *ex;
    kx.keep = T <= X_KEEP_FRAMES;
    shg_status st = shg_mlpg_states_ex(ws->mlpg, win, S, m, d, mean, ivar, NULL, NULL, &kx, out, err);
    kp->valid = !st && kx.keep;
    kp->na = na;
    memcpy(kp->act, act, (size_t)na * sizeof *act);
    return st;
}

/* The x-step: x = x0 + the correction whose held entries (rel) are 0 and
 * whose static features are pulled toward the targets tg with precision
 * rho.  The angles are independent: one none of whose targets differs
 * from 0 has the correction 0 exactly (the minimum of a positive definite
 * quadratic with no linear term), so only the others are solved, gathered
 * into the scratch that is free here (aux, fix) when they are at most half
 * of the 45 (a thumb pressing on the index finger: 18).  The same solution
 * as the solve over all 45. */
static shg_status x_step(const shg_windows *win, int S, const int *d, long T, shg_contact_ws *ws,
                         const double *rho, x_kept *kp, double *x, shg_err *err)
{
    const double *x0 = ws->x0, *rel = ws->crel, *tg = ws->ctg;
    size_t n = (size_t)T * M;
    unsigned char used[M] = {0};
    for (long t = 0; t < T; t++)
        if (ws->con[t])
            for (int c = 0; c < M; c++)
                used[c] |= tg[t * M + c] != 0 && !isnan(tg[t * M + c]);
    int act[M], na = 0;
    for (int c = 0; c < M; c++)
        if (used[c])
            act[na++] = c;
    if (2 * na > M || !ws_reserve_sub(ws, (size_t)S)) {
        kp->gathered = kp->stale = 0;
        shg_mlpg_extra ex = {.fix = rel, .homogeneous = 1, .target = tg, .target_w = rho};
        int all[M];
        for (int c = 0; c < M; c++)
            all[c] = c;
        shg_status st = x_solve(ws, win, S, d, T, M, ws->mean, ws->ivar, &ex, kp, all, M, x, err);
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
        for (int q = 0; q < S * SHG_NWIN; q++)
            for (int i = 0; i < na; i++) {
                ws->smean[(size_t)q * na + i] = ws->mean[(size_t)q * M + act[i]];
                ws->sivar[(size_t)q * na + i] = ws->ivar[(size_t)q * M + act[i]];
            }
    /* the held entries and targets of the solved angles: in full for a new
     * set of angles, else only the constrained frames' targets */
    for (long t = 0; t < T; t++) {
        if (same && !ws->con[t])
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
    shg_status st = x_solve(ws, win, S, d, T, na, ws->smean, ws->sivar, &ex, kp, act, na, xs, err);
    if (st)
        return st;
    /* the iterations read the constrained frames; the others are written
     * when the set is checked (x_rest) */
    for (long t = 0; t < T; t++)
        if (ws->con[t])
            for (int i = 0; i < na; i++)
                x[t * M + act[i]] = xs[t * na + i] + x0[t * M + act[i]];
    kp->stale = 1;
    return SHG_OK;
}

/* The last x-step's solution in the frames outside the constrained set. */
static void x_rest(shg_contact_ws *ws, long T, x_kept *kp, double *x)
{
    if (!kp->stale)
        return;
    const double *xs = ws->sol, *x0 = ws->x0;
    int na = kp->gna;
    const int *act = kp->gact;
    for (long t = 0; t < T; t++)
        if (!ws->con[t])
            for (int i = 0; i < na; i++)
                x[t * M + act[i]] = xs[t * na + i] + x0[t * M + act[i]];
    kp->stale = 0;
}

static shg_status past_deadline(shg_err *err)
{
    return shg_errf(err, SHG_ETIMEDOUT, "the contact check passed the deadline");
}

shg_status shg_contact_free(shg_contact_ws *ws, shg_mlpg_ws *mlpg, const shg_contact_problem *p,
                            double *x, shg_contact_stats *stats, shg_err *err)
{
    const shg_windows *win = p->win;
    int S = p->S, held = p->held ? p->nheld : 0;
    const int *d = p->d;
    long T = p->T;
    const shg_skeleton *sk = shg_skeleton_default();
    double lo[M], hi[M];
    for (int c = 0; c < M; c++)
        shg_channel_limits(c, &lo[c], &hi[c]);
    if (stats)
        stats->iters = stats->frames = 0;
    if (!ws_reserve_bounds(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    long first_bad = scan_record(ws, x, T, p->deadline);
    if (first_bad < 0)
        return past_deadline(err);
    if (first_bad == T)
        return SHG_OK;
    if (!ws_reserve_contact(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    ws->mlpg = mlpg;
    ws->mean = p->mean;
    ws->ivar = p->ivar;
    double lever[M], reach[SHG_NSEGS][3];
    shg_hand_levers(sk, lever);
    shg_hand_reach(sk, reach);
    ws->nmemo = 0;
    size_t n = (size_t)T * M;
    double *x0 = ws->x0, *rel = ws->crel, *z = ws->cz, *u = ws->cu, *tg = ws->ctg;
    unsigned char *on = ws->con;
    memcpy(x0, x, n * sizeof *x);
    for (size_t i = 0; i < n; i++)
        rel[i] = tg[i] = NAN;
    for (size_t i = 0; i < (size_t)held * M; i++)
        rel[i] = isnan(p->held[i]) ? NAN : 0.0;
    memset(on, 0, (size_t)T);
    /* rho: per angle, from the mean static precision of the states */
    double rho[M]; /* also the z-step's metric */
    for (int c = 0; c < M; c++) {
        double sum = 0;
        for (int q = 0; q < S; q++)
            sum += ws->ivar[(size_t)q * SHG_NWIN * M + (size_t)c];
        rho[c] = CONTACT_RHO * sum / S;
    }
    long ncon = 0;
    x_kept kept = {0}; /* the x-step's factorisation: kept while the set and rho stay */
    int it = 0, verified = 0;
    for (long t = first_bad; t < T; t++) {
        const double *b = ws->cbound + t * SHG_NCLASSES;
        int bad = 0;
        for (int k = 0; k < SHG_NCLASSES; k++)
            bad |= b[k] < 0;
        if (bad) { /* below CONTACT_SCAN the bound is the measured clearance */
            contact_join(ws, t, x, (const double(*)[3])reach);
            ncon++;
        }
    }
    for (it = 0; it < CONTACT_MAXIT; it++) {
        if (shg_deadline_passed(p->deadline))
            return past_deadline(err);
        /* z-step */
        double rmax = 0, smax = 0;
        for (long t = 0; t < T; t++) {
            if (shg_deadline_passed_at(t, p->deadline))
                return past_deadline(err);
            if (!on[t])
                continue;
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
            shg_separate_opts so = {rho, fr, z + t * M, ws->cpair + t * SHG_NPAIRS, 1, mm};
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
        shg_status st = x_step(win, S, d, T, ws, rho, &kept, x, err);
        if (st)
            return st;
        for (long t = 0; t < T; t++)
            if (on[t])
                for (int c = 0; c < M; c++)
                    rmax = fmax(rmax, fabs(x[t * M + c] - z[t * M + c]));
        /* frames the correction pushed into each other join */
        int joined = 0;
        if (rmax < CONTACT_TOL && smax < CONTACT_TOL) {
            x_rest(ws, T, &kept, x);
            /* a class of pairs the correction cannot have brought near is
             * not measured (scan_unclear); the others are */
            for (long t = 0; t < T; t++) {
                if (on[t])
                    continue;
                int out = frame_outside(x + t * M, lo, hi);
                unsigned near = out ? 0 : scan_unclear(ws, lever, x, x0, t);
                if (out || (near && shg_hand_clearances_in(sk, x + t * M, 0.0, near) < 0)) {
                    contact_join(ws, t, x, (const double(*)[3])reach);
                    ncon++;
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
            for (long t = 0; t < T; t++)
                if (on[t])
                    for (int c = 0; c < M; c++)
                        u[t * M + c] /= 1.15;
        }
        if (!joined && rmax < CONTACT_TOL && smax < CONTACT_TOL) {
            verified = 1; /* every frame outside the set just checked */
            break;
        }
    }
    x_rest(ws, T, &kept, x);
    /* what the tolerance leaves: each such frame to its nearest valid pose */
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    for (long t = 0; t < T; t++) {
        if (shg_deadline_passed_at(t, p->deadline))
            return past_deadline(err);
        double *xt = x + t * M;
        if (verified) { /* only the constrained frames can be left */
            if (!on[t] || (shg_hand_clearances(sk, xt, 0.0, NULL, NULL) >= 0 &&
                           !frame_outside(xt, lo, hi)))
                continue;
        } else if (shg_clear_scan_next(&sc, sk, xt, CONTACT_SCAN, NULL) >= 0 &&
                   !frame_outside(xt, lo, hi)) {
            continue;
        }
        shg_clear_scan_reset(&sc); /* this frame moves: measure the next in full */
        unsigned char fr[M];
        for (int c = 0; c < M; c++)
            fr[c] = isnan(rel[t * M + c]);
        shg_separate_opts so = {rho, fr, NULL, NULL, 0, NULL};
        if (separate_near(sk, xt, &so, t > 0 ? xt - M : NULL) < 0) {
            int w;
            double cl = shg_hand_clearances(sk, xt, 1e9, NULL, &w);
            const shg_seg_pair *pr = &shg_contact_pairs()[w];
            return shg_errf(err, SHG_EINVAL,
                            "frame %ld cannot be made free of interpenetration: %s is %.2f mm "
                            "inside %s%s",
                            t, shg_segment_name(pr->a), -cl, shg_segment_name(pr->b),
                            t <= 1 && p->start_pose ? " (the start pose is held there)"
                                                         : "");
        }
    }
    if (stats) {
        stats->iters = it + 1;
        stats->frames = (int)ncon;
    }
    return SHG_OK;
}
