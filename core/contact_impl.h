/*
 * contact_impl.h - what the contact solver (contact.c: the windows, the
 * z-steps, the checks) shares with its x-step (contact_xstep.c: the
 * banded solves).  Private to those two files.
 */
#ifndef SHG_CONTACT_IMPL_H
#define SHG_CONTACT_IMPL_H

#include "contact.h"
#include "hand_separate.h"
#include "mlpg.h"

#define M SHG_NCHAN

struct shg_contact_ws {
    /* borrowed for one call of shg_contact_free */
    shg_mlpg_ws *mlpg;
    size_t capC;  /* frames of the per-frame arrays below */
    double *x0;   /* T x 45: the trajectory before the check */
    double *sol;  /* T x 45: the x-step's gathered solution, then its held entries */
    double *sub;  /* T x 45: the x-step's gathered targets */
    double *crel; /* T x 45: held entries of the correction (0), NAN free */
    double *cz, *cu, *ctg; /* T x 45: ADMM copies, scaled duals, x-step targets */
    unsigned char *con;    /* T: frame constrained */
    unsigned char *cpair;  /* T x SHG_NPAIRS: pairs kept apart at a constrained frame */
    int *cslot;            /* T: a constrained frame's memo in cmemo, or -1 */
    double *cfix, *ch;     /* T x 45: a continuation's held values; x0 before its base */
    shg_separate_memo *cmemo; /* the z-steps' memos (shg_separate_memo), nmemo used */
    int capM, nmemo;
    size_t capB;           /* frames of cbound */
    long work;             /* this shg_contact_free's projections' work (its budget) */
    double *cbound;        /* T x SHG_NCLASSES: the first scan's clearance bounds (scan_record) */
    size_t capS;           /* states of the x-step's own pdfs */
    double *smean, *sivar; /* states x 3 x (the angles the x-step solves) */
    int *wd;               /* states: a window's durations (clipped at its ends) */
    long (*win)[2];        /* the windows: frames [s, e) */
    size_t capW;           /* windows of win */
};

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

/* A window of the sequence solved on its own (shg_contact_free): frames
 * [t0, t0 + T), the states that cover them (their durations clipped at
 * its ends, the pdfs from the first one's) and, at an end inside the
 * sequence, fix_lo / fix_hi frames whose correction is held at 0. */
typedef struct {
    long t0, T;
    int S;
    const int *d;
    const double *mean, *ivar;
    int fix_lo, fix_hi;
} cwin;

/* The x-step over window w (contact_xstep.c says how); x is the whole
 * sequence, its window's constrained frames written (the others by
 * shg_cx_rest). */
shg_status shg_cx_step(const shg_windows *win, const cwin *w, shg_contact_ws *ws,
                       const double *rho, x_kept *kp, double *x, shg_err *err);
/* The last x-step's solution in the window's frames outside the
 * constrained set. */
void shg_cx_rest(shg_contact_ws *ws, const cwin *w, x_kept *kp, double *x);

#define CONTACT_RHO 30.0     /* rho per angle: this times its mean static precision */
#define CONTACT_SCAN 0.01 /* mm: pairs whose bound falls below this are measured */

/* What the solver keeps for a call: the skeleton, the joint limits, the
 * levers and reaches of its bounds, the penalty per angle. */
typedef struct {
    const shg_skeleton *sk;
    double lo[M], hi[M], lever[M], reach[SHG_NSEGS][3];
    double rho0[M];
} cctx;


/* contact_admm.c: ADMM over window w (the comment there says how);
 * *iters and *verified (every frame outside the set checked after the
 * last iteration) are written. */
shg_status shg_cx_admm(shg_contact_ws *ws, const shg_contact_problem *p, cctx *cx, const cwin *w,
                       double *x, int *iters, int *verified, shg_err *err);
/* What the tolerance leaves in frames [a, b) of a window: each such frame
 * to its nearest valid pose. */
shg_status shg_cx_last_pass(shg_contact_ws *ws, const shg_contact_problem *p, cctx *cx, long a,
                            long b, int verified, double *x, shg_err *err);
/* Frame t joins the constrained set (copy at x_t, dual 0). */
void shg_cx_join(shg_contact_ws *ws, long t, const double *x, const double (*reach)[3]);
/* Past the deadline or canceled (at every SHG_DEADLINE_FRAMES-th t; t < 0:
 * now): the status to stop with, else SHG_OK. */
shg_status shg_cx_stopped(const shg_contact_problem *p, long t, shg_err *err);
shg_status shg_cx_past_deadline(shg_err *err);

#endif
