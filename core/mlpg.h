/*
 * mlpg.h - maximum-likelihood parameter generation (paper eq. 13):
 *
 *     W' U^-1 W x = W' U^-1 mu
 *
 * for T frames of M independent dimensions sharing one set of windows
 * (deltas.h).  U is diagonal, so each dimension is a symmetric banded
 * positive-definite system of bandwidth B = 2 max_n L_n; it is solved
 * exactly by banded LDL' factorisation, forward and backward substitution,
 * O(T M B^2), with all M dimensions processed together (the inner loops run
 * over contiguous dimensions and vectorise).  No dense matrix, no
 * approximation, no allocation per frame: the workspace grows to the
 * largest T seen and is reused.
 *
 * Input layout: mean and ivar are SHG_NWIN x M (window, dim) per state or
 * per frame; ivar is the precision 1/variance, 0 for a component that is
 * not observed.  The boundary rule of deltas.h is applied here, as
 * hts_engine_API applies it: at a frame where a dynamic window reaches
 * outside [0, T) that window has precision 0.
 *
 * A non-positive or non-finite pivot (a dimension with no observed static
 * precision anywhere near a frame) is SHG_EINVAL naming frame and
 * dimension; nothing is written to x then.
 *
 * Global variance (GV) generation follows hts_engine_API 1.10 exactly: the
 * MLPG solution is scaled to the GV mean, then 5 Newton-like steps on the
 * HMM + GV objective with the same step-size rule.
 *
 * A workspace belongs to one thread at a time.
 */
#ifndef SHG_MLPG_H
#define SHG_MLPG_H

#include "deltas.h"
#include "shg_status.h"

typedef struct shg_mlpg_ws shg_mlpg_ws;

shg_status shg_mlpg_ws_new(shg_mlpg_ws **out);
void shg_mlpg_ws_free(shg_mlpg_ws *ws);

/* Solve for x (T x M, T = sum of dur) from S states that last dur[s]
 * frames each (dur NULL: one frame each); mean and ivar hold S x SHG_NWIN
 * x M.  gv_mean/gv_prec (M each) may be NULL for plain MLPG; with them,
 * GV generation (gv_mean already weighted).  x must not overlap the input. */
shg_status shg_mlpg_states(shg_mlpg_ws *ws, const shg_windows *win, int S, int M, const int *dur,
                           const double *mean, const double *ivar, const double *gv_mean,
                           const double *gv_prec, double *x, shg_err *err);

/* Extras (all optional, not with GV):
 *  fix    T x M: the value a frame's dimension is held at, NAN where free.
 *         The solution is the MLPG optimum under those equality
 *         constraints (a penalty of 1e10 times the row's diagonal on the
 *         static term; the held entries are then written exactly).  Used
 *         for a given start pose and for joint limits (synth.c).
 *  noise  T x M independent standard normal numbers (already scaled):
 *         adds L'^-1 D^-1/2 e to the solution, a draw from the Gaussian
 *         whose precision is W'U^-1W (A = L D L'), at no extra solve.
 *  homogeneous  the right side W'U^-1 mu is taken as 0: with fix, the
 *         minimum-energy correction d (d'W'U^-1Wd smallest) with the held
 *         values; the constrained optimum is the plain one plus it.
 *  target, target_w  T x M values (NAN where none) that a frame's static
 *         feature is pulled toward with precision target_w[d] (M): an extra
 *         term target_w/2 (x - target)^2 in the objective, exact (no
 *         penalty scaling); the x-step of the contact solver (synth.c).
 *  keep   keep the factorisation (L and every pivot) for shg_mlpg_resolve. */
typedef struct {
    const double *fix;
    const double *noise;
    int homogeneous;
    const double *target;
    const double *target_w;
    int keep;
} shg_mlpg_extra;

shg_status shg_mlpg_states_ex(shg_mlpg_ws *ws, const shg_windows *win, int S, int M,
                              const int *dur, const double *mean, const double *ivar,
                              const double *gv_mean, const double *gv_prec,
                              const shg_mlpg_extra *ex, double *x, shg_err *err);

/* The system of the last shg_mlpg_states_ex call, which had keep set and
 * homogeneous, solved again for new target values: ex->target with NAN
 * at the same entries (new values elsewhere), ex->target_w, ex->fix and
 * M as in that call, the held values 0.  The same bits as solving it
 * again, without gathering and factoring the rows (the contact solver's
 * iterations while its constrained set and rho stay).  SHG_EINVAL when
 * no such factorisation is kept (another call came between). */
shg_status shg_mlpg_resolve(shg_mlpg_ws *ws, int M, const shg_mlpg_extra *ex, double *x,
                            shg_err *err);

/* The same with one pdf per frame (T x SHG_NWIN x M). */
shg_status shg_mlpg(shg_mlpg_ws *ws, const shg_windows *win, int T, int M, const double *mean,
                    const double *ivar, const double *gv_mean, const double *gv_prec, double *x,
                    shg_err *err);

#endif
