/*
 * contact.h - the non-penetration solver: the MLPG optimum under the
 * constraint that no frame's hand volumes interpenetrate (hand_volume.h),
 * contact allowed (docs/hand-volume.md).
 *
 * Given a trajectory x0 (the plain MLPG optimum under its held values, a
 * GV trajectory or a posterior draw) and the per-state pdfs it came from,
 * minimise (x - x0)' A (x - x0), A = W'U^-1W, with the held entries kept
 * and every frame's clearances >= 0.02 mm, inside the joint limits.
 * ADMM on the banded solver, in windows around the penetrating frames
 * (contact.c says how); when no frame penetrates, nothing runs but the
 * check.
 *
 * The workspace holds the solver's per-frame arrays, grows to the longest
 * sequence seen and is reused; it belongs to one thread at a time.
 */
#ifndef SHG_CONTACT_H
#define SHG_CONTACT_H

#include <stdatomic.h>

#include "deltas.h"
#include "mlpg.h"
#include "shg_status.h"

typedef struct shg_contact_ws shg_contact_ws;

typedef struct {
    const shg_windows *win;
    int S;          /* states */
    const int *d;   /* S durations (frames), summing to T */
    long T;         /* frames */
    /* S x SHG_NWIN x 45 (window, angle) per state: the static and dynamic
     * means and precisions the trajectory was generated from (borrowed) */
    const double *mean, *ivar;
    /* the first nheld frames carry held values: held[t * 45 + c], NAN
     * where free (borrowed; read only for t < nheld); held = NULL: none */
    const double *held;
    int nheld;
    int start_pose; /* the held frames are a start pose (named in errors) */
    double deadline; /* deadline.h: past it SHG_ETIMEDOUT, x unspecified (0: none) */
    /* when *cancel becomes nonzero (another thread may set it), SHG_ECANCELED
     * (NULL: never); tested where the deadline is */
    const atomic_int *cancel;
    /* the most work its projections may take (shg_separate_opts.work:
     * forward kinematics and QP rows; a shallow z-step takes a few units,
     * a deep projection hundreds), SHG_ELIMIT past it, x unspecified (0: no
     * bound); a bound that does not depend on the machine, for work that
     * must give the same answer everywhere */
    long budget;
    /* a span of a longer sequence (shg_contact_span): x's frame 0 is the
     * sequence's frame `first`, of `total` frames (0, 0: the whole) */
    long first, total;
    /* shg_contact_span: the trajectory before the check of its final
     * frames [0, from) (NULL: x's own, they were never moved) */
    const double *plain;
    /* 45: the mean static precision of the sequence's states, per angle,
     * which scales the solver's penalty (NULL: of the S states here; a
     * span gives the sequence's, so that it solves as the whole does) */
    const double *prec;
} shg_contact_problem;

typedef struct {
    int iters;  /* ADMM iterations of the window that took most (0: nothing penetrated) */
    int frames; /* frames that were constrained */
    long work;  /* its projections' work (shg_separate_opts.work; the budget counts it) */
} shg_contact_stats;

shg_status shg_contact_ws_new(shg_contact_ws **out);
void shg_contact_ws_free(shg_contact_ws *ws);

/* Make x (p->T x 45, the trajectory) free of interpenetration, in place.
 * mlpg is the caller's solver workspace (its kept factorisation is
 * overwritten).  stats (may be NULL) is written on success.  A frame that
 * cannot be freed (a held start pose inside itself) is SHG_EINVAL naming
 * the frame and the pair; out of memory SHG_ENOMEM; past p->deadline
 * SHG_ETIMEDOUT. */
shg_status shg_contact_free(shg_contact_ws *ws, shg_mlpg_ws *mlpg, const shg_contact_problem *p,
                            double *x, shg_contact_stats *stats, shg_err *err);

/* The same on a span of the sequence, as it becomes known (a stream):
 * frames [0, from) of x are final and not moved (frame from - 1 is read);
 * the windows that frames [from, p->T) decide are solved, and *done is
 * the span frame up to which x is now final (the whole sequence's answer
 * there, frames beyond the span could not change it); *need (may be NULL)
 * the sequence frame the span must reach for more.  The held start pose
 * is read when the span begins the sequence. */
shg_status shg_contact_span(shg_contact_ws *ws, shg_mlpg_ws *mlpg, const shg_contact_problem *p,
                            double *x, long from, long *done, long *need,
                            shg_contact_stats *stats, shg_err *err);

#endif
