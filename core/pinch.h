/*
 * pinch.h - a thumb-to-fingertip contact held (the thumb state pinch of
 * shapes.h: OK, pinch, the O): the thumb's angles moved, least-norm, onto
 * the contact of its distal phalanx with the index's, so that a pinch
 * touches however the fingers drifted.  The non-penetration check keeps
 * surfaces from overlapping; this keeps them on each other.
 */
#ifndef SHG_PINCH_H
#define SHG_PINCH_H

#include "hand.h"
#include "synth.h"

#define SHG_PINCH_GAP 0.05  /* mm kept between the two distal phalanges */
#define SHG_PINCH_REACH 15.0 /* mm: a pose farther apart is no pinch to hold (a
                              * thumb that pinches by an extended index, as a
                              * request may compose, is left where it is) */

/* The pair index (hand_volume.h) of thumb distal - index distal. */
int shg_pinch_pair(void);

/* Move the thumb's 9 angles of x onto clearance SHG_PINCH_GAP of that
 * pair (the linearised pair, a few least-norm steps, within the joint
 * limits), then keep the fraction w in [0, 1] of the move; nothing when the
 * two are more than SHG_PINCH_REACH apart. */
void shg_pinch_hold(const shg_skeleton *sk, double *x, double w);

/* In a synthesis result, the holds of the labels whose thumb pinches
 * (their longest state, ramped in and out over three frames) put on the
 * contact, each moved frame kept free of interpenetration; the labels'
 * shapes from extra (may be NULL), then the model's table.  Returns the
 * frames moved. */
int shg_pinch_hold_result(const shg_model *m, const shg_shapes *extra, shg_synth_result *r);
/* The same on frames t0..t1-1 of r's segments, held in x (t1 - t0 frames;
 * r's angles are not used): a stream's chunk. */
int shg_pinch_hold_frames(const shg_model *m, const shg_shapes *extra, const shg_synth_result *r,
                          int t0, int t1, double *x);

#endif
