/* synth.c - from labels to angles (see synth.h). */
#include "synth.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "duration.h"
#include "hand.h"
#include "mlpg.h"
#include "rng.h"

#define NS SHG_NSTATE
#define M SHG_NCHAN
#define NF 9          /* channels of a finger stream */
#define HOLD (NS / 2) /* the hold state of the 5-state topology: 2 arrive, hold, 2 leave */

struct shg_synth_ws {
    shg_mlpg_ws *mlpg;
    size_t cap;   /* states */
    double *mean; /* states x 3 x 45 */
    double *ivar;
    size_t capT;  /* frames */
    double *fix;  /* T x 45 held values (NAN free) */
    double *aux;  /* T x 45: noise, corrections, the plain solution */
    double *aux2; /* T x 45 */
    size_t capC;  /* frames of the contact solver's arrays */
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

void shg_synth_default_opts(shg_synth_opts *o)
{
    memset(o, 0, sizeof *o);
    o->speed = 1.0;
    o->gv_weight = 1.0;
    o->mode = SHG_SYNTH_MLPG;
    o->posture_hold = 1;
    o->hold_edges = 1;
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
    free(ws->fix);
    free(ws->aux);
    free(ws->aux2);
    free(ws->crel);
    free(ws->cz);
    free(ws->cu);
    free(ws->ctg);
    free(ws->con);
    free(ws->cpair);
    free(ws->cslot);
    free(ws->cmemo);
    free(ws->smean);
    free(ws->sivar);
    free(ws->cbound);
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

static int ws_reserve_frames(shg_synth_ws *ws, size_t T)
{
    if (T <= ws->capT)
        return 1;
    double *f = malloc(T * M * sizeof *f), *a = malloc(T * M * sizeof *a),
           *a2 = malloc(T * M * sizeof *a2);
    if (!f || !a || !a2) {
        free(f), free(a), free(a2);
        return 0;
    }
    free(ws->fix), free(ws->aux), free(ws->aux2);
    ws->fix = f;
    ws->aux = a;
    ws->aux2 = a2;
    ws->capT = T;
    return 1;
}

static int ws_reserve_contact(shg_synth_ws *ws, size_t T)
{
    if (T <= ws->capC)
        return 1;
    free(ws->crel), free(ws->cz), free(ws->cu), free(ws->ctg), free(ws->con), free(ws->cpair);
    free(ws->cslot);
    ws->cslot = malloc(T * sizeof *ws->cslot);
    ws->cpair = malloc(T * SHG_NPAIRS);
    ws->crel = malloc(T * M * sizeof(double));
    ws->cz = malloc(T * M * sizeof(double));
    ws->cu = malloc(T * M * sizeof(double));
    ws->ctg = malloc(T * M * sizeof(double));
    ws->con = malloc(T);
    ws->capC = T;
    if (!ws->crel || !ws->cz || !ws->cu || !ws->ctg || !ws->con || !ws->cpair || !ws->cslot) {
        free(ws->crel), free(ws->cz), free(ws->cu), free(ws->ctg), free(ws->con), free(ws->cpair);
        free(ws->cslot);
        ws->crel = ws->cz = ws->cu = ws->ctg = NULL;
        ws->con = ws->cpair = NULL;
        ws->cslot = NULL;
        ws->capC = 0;
        return 0;
    }
    return 1;
}

static int ws_reserve_sub(shg_synth_ws *ws, size_t S)
{
    if (S <= ws->capS)
        return 1;
    free(ws->smean), free(ws->sivar);
    ws->smean = malloc(S * SHG_NWIN * M * sizeof(double));
    ws->sivar = malloc(S * SHG_NWIN * M * sizeof(double));
    ws->capS = ws->smean && ws->sivar ? S : 0;
    return ws->capS != 0;
}

/* ---- posture continuity ------------------------------------------------ */

void shg_synth_continue_from(shg_synth_opts *o, const double *frames, int T, double fps)
{
    const double *last = frames + (size_t)(T - 1) * M;
    memcpy(o->start_pose, last, sizeof o->start_pose);
    o->has_start_pose = 1;
    o->has_start_velocity = T > 1;
    for (int c = 0; c < M && T > 1; c++)
        o->start_velocity[c] = (last[c] - last[c - M]) * fps;
}

int shg_synth_same_posture(const shg_model *m, int s, const char *a, const char *b)
{
    if (!strcmp(a, b))
        return 1;
    const shg_qset *q = shg_model_qset(m, s);
    if (!q)
        return 0;
    char ca[SHG_CONTEXT_MAX], cb[SHG_CONTEXT_MAX];
    shg_context_make(a, a, a, ca);
    shg_context_make(b, b, b, cb);
    int any = 0;
    for (int i = 0; i < q->n; i++) {
        int ma = shg_question_match(&q->q[i], ca), mb = shg_question_match(&q->q[i], cb);
        if (ma != mb)
            return 0;
        any |= ma;
    }
    /* two labels no question names are not known to share anything */
    return any;
}

static double *st_mean(shg_synth_ws *ws, int state, int w)
{
    return ws->mean + ((size_t)state * SHG_NWIN + (size_t)w) * M;
}
static double *st_ivar(shg_synth_ws *ws, int state, int w)
{
    return ws->ivar + ((size_t)state * SHG_NWIN + (size_t)w) * M;
}

/* Give finger stream s of state dst the pdf of state src (all windows). */
static void copy_stream(shg_synth_ws *ws, int dst, int src, int s)
{
    for (int w = 0; w < SHG_NWIN; w++) {
        memcpy(st_mean(ws, dst, w) + s * NF, st_mean(ws, src, w) + s * NF, NF * sizeof(double));
        memcpy(st_ivar(ws, dst, w) + s * NF, st_ivar(ws, src, w) + s * NF, NF * sizeof(double));
    }
}

/* Does any static mean of stream s in states [s0, s1) leave [lo, hi]? */
static int leaves(shg_synth_ws *ws, int s0, int s1, int s, const double *lo, const double *hi)
{
    for (int q = s0; q < s1; q++)
        for (int c = 0; c < NF; c++) {
            double v = st_mean(ws, q, 0)[s * NF + c];
            if (v < lo[c] || v > hi[c])
                return 1;
        }
    return 0;
}

/* The boundary between label a (its leaving states) and label b (its
 * arriving states), either of them -1 at an edge, for finger stream s
 * whose posture they share: where the transition pdfs leave the range of
 * the two holds (widened by twice the larger hold standard deviation,
 * the data's own spread), the hold pdf takes their place.  At an edge it
 * always does, with its velocity and acceleration means 0 (at rest). */
static void hold_boundary(shg_synth_ws *ws, int a, int b, int s)
{
    if (a < 0 || b < 0) { /* an edge is not a transition: at rest in the pose, still */
        int k = a < 0 ? b : a, q0 = a < 0 ? k * NS : k * NS + HOLD + 1;
        for (int q = q0; q < q0 + HOLD; q++) {
            copy_stream(ws, q, k * NS + HOLD, s);
            for (int w = 1; w < SHG_NWIN; w++)
                memset(st_mean(ws, q, w) + s * NF, 0, NF * sizeof(double));
        }
        return;
    }
    double lo[NF], hi[NF];
    int ha = a * NS + HOLD, hb = b * NS + HOLD;
    for (int c = 0; c < NF; c++) {
        double va = st_mean(ws, ha, 0)[s * NF + c], vb = st_mean(ws, hb, 0)[s * NF + c];
        double sa = 1.0 / sqrt(st_ivar(ws, ha, 0)[s * NF + c]),
               sb = 1.0 / sqrt(st_ivar(ws, hb, 0)[s * NF + c]);
        double tol = 2.0 * fmax(sa, sb);
        lo[c] = fmin(va, vb) - tol;
        hi[c] = fmax(va, vb) + tol;
    }
    if (leaves(ws, a * NS + HOLD + 1, (a + 1) * NS, s, lo, hi))
        for (int q = a * NS + HOLD + 1; q < (a + 1) * NS; q++)
            copy_stream(ws, q, ha, s);
    if (leaves(ws, b * NS, b * NS + HOLD, s, lo, hi))
        for (int q = b * NS; q < b * NS + HOLD; q++)
            copy_stream(ws, q, hb, s);
}

/* The known label whose hold (state HOLD of the context L-L+L) is nearest
 * to pose, in precision-weighted squared distance. */
static void nearest_hold(const shg_model *m, const double *pose, char out[SHG_LABEL_MAX])
{
    double best = INFINITY;
    for (int i = 0; i < shg_model_nlabels(m); i++) {
        const char *lab = shg_model_label(m, i);
        char ctx[SHG_CONTEXT_MAX];
        shg_context_make(lab, lab, lab, ctx);
        double dist = 0;
        for (int s = 0; s < SHG_NSTREAM; s++) {
            const double *mu, *var;
            shg_model_stream_pdf(m, ctx, HOLD, s, &mu, &var);
            for (int c = 0; c < NF; c++) {
                double dd = pose[s * NF + c] - mu[c];
                dist += dd * dd / var[c];
            }
        }
        if (dist < best) {
            best = dist;
            snprintf(out, SHG_LABEL_MAX, "%s", lab);
        }
    }
}

/* ---- generation under constraints -------------------------------------- */

static void variances(long T, const double *x, double *var)
{
    double mean[M] = {0};
    for (int c = 0; c < M; c++)
        var[c] = 0;
    for (long t = 0; t < T; t++)
        for (int c = 0; c < M; c++)
            mean[c] += x[t * M + c];
    for (int c = 0; c < M; c++)
        mean[c] /= (double)T;
    for (long t = 0; t < T; t++)
        for (int c = 0; c < M; c++) {
            double e = x[t * M + c] - mean[c];
            var[c] += e * e;
        }
    for (int c = 0; c < M; c++)
        var[c] /= (double)T;
}

/* Dimensions with a frame outside the joint limits (flags in bad). */
static int out_of_limits(long T, const double *x, const double *lo, const double *hi,
                         unsigned char *bad)
{
    int n = 0;
    memset(bad, 0, M);
    for (long t = 0; t < T; t++)
        for (int c = 0; c < M; c++) {
            double v = x[t * M + c];
            if ((v < lo[c] || v > hi[c]) && !bad[c]) {
                bad[c] = 1;
                n++;
            }
        }
    return n;
}

/* GV generation with a bounded target: w * min(GV mean, GV_MAX_GAIN x the
 * MLPG variance) per angle.  GV restores the variance MLPG's smoothing
 * takes away, about half of it (0.56 of the recordings' here, docs/
 * experiment.md; similar in speech); the trained GV mean is the variance
 * of a whole corpus recording, and on a short request, or one that mostly
 * holds, scaling to it blows small motions up (-76..172 degrees for a lone
 * p).  Then per angle the largest fraction of the step from the MLPG
 * variance to that target (bisection, 7 halvings) whose GV trajectory
 * keeps the joint limits. */
#define GV_MAX_GAIN 2.0
static shg_status gv_bounded(const shg_model *m, const shg_windows *win, int S, const int *d,
                             long T, const shg_synth_opts *o, shg_synth_ws *ws, const double *lo,
                             const double *hi, double *x, shg_err *err)
{
    const double *gvm, *gvv;
    shg_model_gv(m, &gvm, &gvv);
    double vmlpg[M], target[M], tg[M], gp[M], flo[M], fhi[M], f[M];
    shg_status st = shg_mlpg_states(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL, x, err);
    if (st)
        return st;
    variances(T, x, vmlpg);
    for (int c = 0; c < M; c++) {
        target[c] = o->gv_weight * fmin(gvm[c], GV_MAX_GAIN * vmlpg[c]);
        gp[c] = 1.0 / gvv[c];
        flo[c] = 0;
        fhi[c] = 1;
        f[c] = 1;
    }
    unsigned char bad[M], ever[M] = {0};
    for (int it = 0; it <= 8; it++) {
        for (int c = 0; c < M; c++)
            tg[c] = fmax(1e-9, vmlpg[c] + f[c] * (target[c] - vmlpg[c]));
        st = shg_mlpg_states(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, tg, gp, x, err);
        if (st)
            return st;
        int nb = out_of_limits(T, x, lo, hi, bad);
        if (it == 8 || (nb == 0 && it == 0))
            break;
        int any_ever = 0;
        for (int c = 0; c < M; c++) {
            if (bad[c]) {
                ever[c] = 1;
                fhi[c] = f[c];
            } else if (ever[c]) {
                flo[c] = f[c];
            }
            any_ever |= ever[c];
        }
        if (!any_ever)
            break;
        for (int c = 0; c < M; c++)
            if (ever[c])
                f[c] = it == 7 ? flo[c] : 0.5 * (flo[c] + fhi[c]); /* last: the feasible end */
    }
    return SHG_OK;
}


/* Hold the entries of fix (NAN free) and keep the joint limits: x is the
 * unconstrained trajectory on entry (kept in plain); each round solves the
 * minimum-energy correction for the held values (the constrained optimum
 * is the plain one plus it; for a posterior draw it is the draw
 * conditioned on them), then holds at its limit every entry still
 * outside.  The set only grows; a final clamp removes what rounding
 * leaves (below 1e-9 degrees). */
static shg_status constrain(const shg_windows *win, int S, const int *d, long T, int nfix,
                            shg_synth_ws *ws, const double *lo, const double *hi, double *x,
                            shg_err *err)
{
    double *fix = ws->fix, *plain = ws->aux2, *rel = ws->aux;
    size_t n = (size_t)T * M;
    memcpy(plain, x, n * sizeof *x);
    for (int round = 0; round < 16; round++) {
        int added = 0;
        for (size_t i = 0; i < n; i++) {
            int c = (int)(i % M);
            if (isnan(fix[i]) && (x[i] < lo[c] || x[i] > hi[c])) {
                fix[i] = x[i] < lo[c] ? lo[c] : hi[c];
                added++;
            }
        }
        if (!added && (round > 0 || nfix == 0))
            break;
        for (size_t i = 0; i < n; i++)
            rel[i] = isnan(fix[i]) ? NAN : fix[i] - plain[i];
        shg_mlpg_extra ex = {.fix = rel, .homogeneous = 1};
        shg_status st = shg_mlpg_states_ex(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL,
                                           &ex, x, err);
        if (st)
            return st;
        for (size_t i = 0; i < n; i++)
            x[i] += plain[i];
    }
    for (size_t i = 0; i < n; i++) {
        int c = (int)(i % M);
        x[i] = x[i] < lo[c] ? lo[c] : x[i] > hi[c] ? hi[c] : x[i];
    }
    return SHG_OK;
}

/* ---- a hand that does not pass through itself ------------------------ */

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

static int ws_reserve_bounds(shg_synth_ws *ws, size_t T)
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
 * whose clearance is below 0 (exact there), or T. */
static long scan_record(shg_synth_ws *ws, const double *x, long T)
{
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    long first = T;
    for (long t = 0; t < T; t++) {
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
static unsigned scan_unclear(const shg_synth_ws *ws, const double *lever, const double *x,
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
static void contact_join(shg_synth_ws *ws, long t, const double *x, const double (*reach)[3])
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

/* The nearest valid pose to v; where the local search from v (or
 * so->start) stalls deep inside (a plateau: the way out is sideways, the
 * way up is past a joint limit), again from the neighbouring frame's
 * valid pose, which lies on the right side. */
static double separate_near(const shg_skeleton *sk, double *v, shg_separate_opts *so,
                            const double *neighbour)
{
    double v0[M];
    memcpy(v0, v, sizeof v0);
    double c = shg_hand_separate(sk, v, CONTACT_MARGIN, so);
    if (c >= 0 || !neighbour)
        return c;
    double v1[M];
    memcpy(v1, v, sizeof v1);
    memcpy(v, v0, sizeof v0);
    const double *keep = so->start;
    so->start = neighbour;
    double c2 = shg_hand_separate(sk, v, CONTACT_MARGIN, so);
    so->start = keep;
    if (c2 >= 0)
        return c2;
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
     * x (x_rest writes them from the solution, still in ws->aux) */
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
static shg_status x_solve(shg_synth_ws *ws, const shg_windows *win, int S, const int *d, long T,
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
static shg_status x_step(const shg_windows *win, int S, const int *d, long T, shg_synth_ws *ws,
                         const double *rho, x_kept *kp, double *x, shg_err *err)
{
    const double *x0 = ws->aux2, *rel = ws->crel, *tg = ws->ctg;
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
    double *xs = ws->aux, *rs = ws->aux + (size_t)T * na, *ts = ws->fix, rho_s[M];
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
static void x_rest(shg_synth_ws *ws, long T, x_kept *kp, double *x)
{
    if (!kp->stale)
        return;
    const double *xs = ws->aux, *x0 = ws->aux2;
    int na = kp->gna;
    const int *act = kp->gact;
    for (long t = 0; t < T; t++)
        if (!ws->con[t])
            for (int i = 0; i < na; i++)
                x[t * M + act[i]] = xs[t * na + i] + x0[t * M + act[i]];
    kp->stale = 0;
}

static shg_status contact_free(const shg_windows *win, int S, const int *d, long T, int held,
                               shg_synth_ws *ws, const double *lo, const double *hi,
                               const shg_synth_opts *o, double *x, shg_err *err)
{
    const shg_skeleton *sk = shg_skeleton_default();
    if (!ws_reserve_bounds(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    long first_bad = scan_record(ws, x, T);
    if (first_bad == T)
        return SHG_OK;
    if (!ws_reserve_frames(ws, (size_t)T) || !ws_reserve_contact(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    double lever[M], reach[SHG_NSEGS][3];
    shg_hand_levers(sk, lever);
    shg_hand_reach(sk, reach);
    ws->nmemo = 0;
    size_t n = (size_t)T * M;
    double *x0 = ws->aux2, *rel = ws->crel, *z = ws->cz, *u = ws->cu, *tg = ws->ctg;
    unsigned char *on = ws->con;
    memcpy(x0, x, n * sizeof *x);
    for (size_t i = 0; i < n; i++)
        rel[i] = tg[i] = NAN;
    for (size_t i = 0; i < (size_t)held * M; i++)
        rel[i] = isnan(ws->fix[i]) ? NAN : 0.0;
    memset(on, 0, (size_t)T);
    /* rho: per angle, from the mean static precision of the states */
    double rho[M]; /* also the z-step's metric */
    for (int c = 0; c < M; c++) {
        double sum = 0;
        for (int q = 0; q < S; q++)
            sum += st_ivar(ws, q, 0)[c];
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
        /* z-step */
        double rmax = 0, smax = 0;
        for (long t = 0; t < T; t++) {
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
                            t <= 1 && o->has_start_pose ? " (the start pose is held there)"
                                                         : "");
        }
    }
    if (o->contact_iters)
        *o->contact_iters = it + 1;
    if (o->contact_frames)
        *o->contact_frames = (int)ncon;
    return SHG_OK;
}

static shg_status generate(const shg_model *m, const shg_windows *win, int S, const int *d,
                           long T, double fps, const shg_synth_opts *o, shg_synth_ws *ws,
                           shg_rng *rng, double *x, shg_err *err)
{
    double lo[M], hi[M];
    for (int c = 0; c < M; c++)
        shg_channel_limits(c, &lo[c], &hi[c]);
    size_t n = (size_t)T * M;
    /* the scratch of draws and held values (3 x 360 bytes a frame) only
     * when they are needed */
    if ((o->variation > 0 || o->has_start_pose) && !ws_reserve_frames(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    double *noise = NULL;
    if (o->variation > 0) {
        noise = ws->aux;
        for (size_t i = 0; i < n; i++)
            noise[i] = o->variation * shg_rng_normal(rng);
    }
    shg_status st;
    /* 1. the unconstrained trajectory: MLPG (+ a posterior draw) or GV */
    if (o->gv) {
        st = gv_bounded(m, win, S, d, T, o, ws, lo, hi, x, err);
        if (!st && noise) {
            shg_mlpg_extra ex = {.noise = noise, .homogeneous = 1};
            st = shg_mlpg_states_ex(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL, &ex,
                                    ws->aux2, err);
            for (size_t i = 0; !st && i < n; i++)
                x[i] += ws->aux2[i];
        }
    } else {
        shg_mlpg_extra ex = {.noise = noise, .homogeneous = 0};
        st = shg_mlpg_states_ex(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL, &ex, x,
                                err);
    }
    if (st)
        return st;
    if (o->contact_iters)
        *o->contact_iters = 0;
    if (o->contact_frames)
        *o->contact_frames = 0;
    /* 2. held values: the start pose (and velocity), then the limits */
    if (!o->has_start_pose) {
        unsigned char bad[M];
        if (!out_of_limits(T, x, lo, hi, bad))
            return o->allow_penetration
                       ? SHG_OK
                       : contact_free(win, S, d, T, 0, ws, lo, hi, o, x, err);
        if (!ws_reserve_frames(ws, (size_t)T))
            return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    int nfix = 0;
    for (size_t i = 0; i < n; i++)
        ws->fix[i] = NAN;
    if (o->has_start_pose) {
        for (int c = 0; c < M; c++)
            ws->fix[c] = o->start_pose[c];
        nfix += M;
        if (o->has_start_velocity && T > 1) {
            for (int c = 0; c < M; c++) {
                double v = o->start_pose[c] + o->start_velocity[c] / fps;
                ws->fix[M + c] = v < lo[c] ? lo[c] : v > hi[c] ? hi[c] : v;
            }
            nfix += M;
        }
    }
    st = constrain(win, S, d, T, nfix, ws, lo, hi, x, err);
    if (st || o->allow_penetration)
        return st;
    /* 3. no interpenetration */
    return contact_free(win, S, d, T, o->has_start_pose ? 1 + (o->has_start_velocity && T > 1) : 0,
                        ws, lo, hi, o, x, err);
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
    if (o->mode == SHG_SYNTH_PAPER && (o->variation > 0 || o->has_start_pose))
        return shg_errf(err, SHG_EINVAL,
                        "the paper's method takes no variation and no start pose");
    if (!(o->variation >= 0 && o->variation <= 2))
        return shg_errf(err, SHG_EINVAL, "variation must be in [0, 2], got %g", o->variation);
    if (o->has_start_pose)
        for (int c = 0; c < M; c++) {
            double lo, hi, v = o->start_pose[c];
            shg_channel_limits(c, &lo, &hi);
            if (!(v >= lo && v <= hi))
                return shg_errf(err, SHG_EINVAL,
                                "start pose angle %d (%s) is %g, outside its joint limits [%g, %g]",
                                c, shg_channel_name(c), v, lo, hi);
        }
    if (o->has_start_velocity) {
        if (!o->has_start_pose)
            return shg_errf(err, SHG_EINVAL, "a start velocity needs a start pose");
        for (int c = 0; c < M; c++)
            if (!(fabs(o->start_velocity[c]) <= 10000))
                return shg_errf(err, SHG_EINVAL,
                                "start velocity %d (%s) is %g; at most 10000 degrees per second",
                                c, shg_channel_name(c), o->start_velocity[c]);
    }
    shg_rng rng;
    shg_rng_seed(&rng, o->seed);
    /* a start pose: the label the hand is coming from is the one whose
     * hold it is nearest (so the first label arrives by its trained
     * transition) */
    char prev0[SHG_LABEL_MAX] = "";
    if (o->has_start_pose && o->mode == SHG_SYNTH_MLPG)
        nearest_hold(m, o->start_pose, prev0);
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
        shg_context_make(k > 0 ? labels[k - 1].label : k == 0 && prev0[0] ? prev0 : NULL,
                         labels[k].label, k + 1 < n ? labels[k + 1].label : NULL, s->context);
        const double *mu, *var;
        shg_model_dur_pdf(m, s->context, &mu, &var);
        memcpy(dm + (size_t)k * NS, mu, NS * sizeof *dm);
        memcpy(dv + (size_t)k * NS, var, NS * sizeof *dv);
        if (o->variation > 0) {
            /* a draw of the label's whole duration from its own variance,
             * spread over the states as hts_engine_API spreads a target
             * (rho: each state moves by rho times its variance) */
            double sm = 0, sv = 0;
            for (int i = 0; i < NS; i++)
                sm += mu[i], sv += var[i];
            double L = sm + o->variation * sqrt(shg_model_dur_total_var(m, s->context)) *
                                shg_rng_normal(&rng);
            double rho = (fmax(L, NS) - sm) / sv;
            for (int i = 0; i < NS; i++)
                dm[(size_t)k * NS + i] = fmax(1.0, mu[i] + rho * var[i]);
        }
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
    if (o->mode == SHG_SYNTH_MLPG && o->variation > 0) {
        /* an instance's own pose: each label's states shifted together by
         * an offset of the hold state's static spread (the HMM's frames are
         * independent given the state, so a posterior draw alone varies
         * the pose of a hold by a fraction of it) */
        for (int k = 0; k < n; k++)
            for (int c = 0; c < M; c++) {
                double off = o->variation * shg_rng_normal(&rng) /
                             sqrt(st_ivar(ws, k * NS + HOLD, 0)[c]);
                for (int i = 0; i < NS; i++)
                    st_mean(ws, k * NS + i, 0)[c] += off;
            }
    }
    if (o->mode == SHG_SYNTH_MLPG) {
        for (int s = 0; s < SHG_NSTREAM; s++) {
            for (int k = 1; k < n && o->posture_hold; k++)
                if (shg_synth_same_posture(m, s, labels[k - 1].label, labels[k].label))
                    hold_boundary(ws, k - 1, k, s);
            if (o->hold_edges && !o->has_start_pose)
                hold_boundary(ws, -1, 0, s);
            if (o->hold_edges)
                hold_boundary(ws, n - 1, -1, s);
        }
        /* from a start pose, a finger whose posture the label it comes
         * from shares goes straight to the hold (the constraint bends the
         * start); the others arrive by the trained transition */
        for (int s = 0; s < SHG_NSTREAM && prev0[0] && o->posture_hold; s++)
            if (shg_synth_same_posture(m, s, prev0, labels[0].label))
                for (int q = 0; q < HOLD; q++)
                    copy_stream(ws, q, HOLD, s);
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
    } else if (o->mode == SHG_SYNTH_PAPER) {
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
    } else {
        st = generate(m, win, S, d, T, r->fps, o, ws, &rng, r->angles, err);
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
