/*
 * clean.h - a recording moved out of interpenetration before training
 * (docs/hand-volume.md, "Training on recordings that penetrate").
 *
 * Real capture passes fingers through each other (30-67 % of the frames
 * of the ManipNet clips, docs/calibration.md); a model trained on such
 * frames has state means inside the hand, and every request on it then
 * pays the contact solver's deep projections (hundreds of times plain
 * MLPG).  Cleaning moves the recording itself: the trajectory nearest to
 * it without interpenetration (a frame the solver constrains also inside
 * the joint limits), nearest in d'W'PWd, d the correction, P = 1, l^2, l^4
 * on the static, delta and delta-delta terms of every angle (l = 4
 * frames): the contact solver (contact.h) with one state per frame whose
 * means are the recording's own features, so that the unconstrained
 * optimum is the recording exactly.  A correction spreads over about l
 * frames either side of where it is needed and adds no step of its own (the
 * recording's own inverse variances as P let a held fist jump 50 degrees
 * between two poses: docs/hand-volume.md).  A recording with no
 * penetrating frame is left as it is, to the bit.
 *
 * Each span (the penetrating frames with CLEAN_MARGIN frames either side,
 * merged) is solved on its own, widened until the frames at its ends are
 * unchanged, in chunks of 8192 frames (each holding its first frames at
 * the last one's answer): the solver's memory is a chunk's, about 50 MB,
 * plus two copies of the angles.  Pure computation over its inputs:
 * thread-safe.
 */
#ifndef SHG_CLEAN_H
#define SHG_CLEAN_H

#include <stdatomic.h>

#include "deltas.h"
#include "recording.h"
#include "shg_status.h"

typedef struct {
    long penetrating; /* frames that penetrated before */
    long moved;       /* frames whose angles changed */
    double deepest;   /* deepest interpenetration before, mm (0: none) */
    double largest;   /* largest change of one angle, degrees */
    int spans;        /* spans solved */
    long work;        /* the contact solver's work (shg_contact_stats) */
    int not_cleaned;  /* recordings left as they were (shg_train: over the budget) */
} shg_clean_stats;

/* Clean r in place (see above); stats (may be NULL) is written on
 * success.  The work is bounded: each span's solver may take CLEAN_WORK
 * = 1000 units of work per frame (contact.h's budget: forward kinematics
 * and QP rows, 2-3 microseconds each here; the fixtures of test_contact
 * take 163-173 a frame, the ManipNet clips 87-765, white noise over the
 * joint ranges 5 600), a bound that does not depend on the machine, so
 * that a corpus cleans the same everywhere; past it SHG_ELIMIT and r is
 * left as it was.  cancel (may be NULL): when it becomes nonzero,
 * SHG_ECANCELED.  A frame that cannot be freed is SHG_EINVAL naming it;
 * out of memory SHG_ENOMEM; on any error r is left as it was. */
shg_status shg_recording_clean(shg_recording *r, const shg_windows *win, const atomic_int *cancel,
                               shg_clean_stats *stats, shg_err *err);

/* The same with chunks of `chunk` frames (at least 385) instead of 8192
 * (tests). */
shg_status shg_recording_clean_chunked(shg_recording *r, const shg_windows *win,
                                       const atomic_int *cancel, long chunk, shg_clean_stats *stats,
                                       shg_err *err);

/* Add b to a (a corpus's sum: counts added, the largest kept). */
void shg_recording_clean_add(shg_clean_stats *a, const shg_clean_stats *b);

#endif
