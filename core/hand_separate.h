/*
 * hand_separate.h - the nearest pose without interpenetration: the
 * projection of one frame onto the valid poses (clearances >= a margin,
 * angles within the joint limits), and the memo that lets repeated
 * projections of one frame (the contact solver's z-steps) skip measures.
 */
#ifndef SHG_HAND_SEPARATE_H
#define SHG_HAND_SEPARATE_H

#include "hand.h"
#include "hand_volume.h"

/* The nearest pose (Euclidean distance in degrees, channel c weighted by
 * w[c]) to angles whose clearances are all at least margin mm and whose
 * angles are within the joint limits; angles is replaced by it.
 * Sequential quadratic programming: the clearances of the pairs within
 * margin + 2 mm linearised, each step an exact small QP (its dual by
 * Lawson and Hanson's active-set method), the step bounded and halved
 * until an exact-penalty merit falls.  Returns the smallest clearance
 * reached (>= margin - 1e-6 when it succeeded). */
typedef struct {
    const double *w;            /* SHG_NCHAN weights; NULL: all 1 */
    const unsigned char *free;  /* SHG_NCHAN: 0 = not moved; NULL: all free */
    const double *start;        /* where to linearise first (e.g. the answer
                                 * for a nearby pose); NULL: angles */
    const unsigned char *pairs; /* SHG_NPAIRS: the pairs kept apart (and
                                 * measured); NULL: all */
    int max_steps;              /* 0: until converged (at most 200); 1: one
                                 * linearised step from start, taken whole
                                 * (inexact: an ADMM z-step, contact.c) */
    struct shg_separate_memo *memo; /* NULL, or (with pairs and max_steps 1)
                                     * what the last call for this frame
                                     * measured: below */
    long *work; /* NULL, or incremented per forward kinematics of the hand
                 * and by n^2 / 64 per QP of n rows (the search's work, in
                 * units of about 2-3 microseconds here: contact.h's budget) */
} shg_separate_opts;

/* A frame's last measure, kept between the calls for it (the ADMM
 * z-steps of one frame, at nearby poses): where angles is within the
 * limits and the memo's clearances, lowered by shg_hand_reach's bound on
 * the move from its pose, are all at least margin, angles is returned as
 * it is (it would have been: it is valid) without being measured, and the
 * return value is that lower bound.  The measures of angles as given and
 * after the step store the pose and its clearances (lower bounds beyond
 * margin + 2 mm) there.  The caller sets reach (shg_hand_reach) and
 * valid = 0 first, and keeps pairs the same for the frame. */
typedef struct shg_separate_memo {
    double pose[SHG_NCHAN];
    double clear[SHG_NPAIRS];
    const double (*reach)[3];
    int valid;
} shg_separate_memo;

double shg_hand_separate(const shg_skeleton *sk, double angles[SHG_NCHAN], double margin,
                         const shg_separate_opts *o);

#endif
