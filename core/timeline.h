/*
 * timeline.h - a request's times to frames (synth.h; docs/synthesis.md,
 * "Timelines").
 *
 * A label may carry a start and an end (seconds from the first frame), a
 * target length, and a stroke time: the moment its hold begins.  A plan
 * places every label on one clock:
 *  - a label starts at its start; with a stroke and no start, at the
 *    stroke less its model arrival (or when the one before ends, if that
 *    is later: the arrival is shortened); else when the one before ends;
 *  - it ends at its end, or its start plus its length, or (with a stroke)
 *    the stroke plus its model hold and release, or its start plus its
 *    model length;
 *  - labels whose end was not given end early where the next label must
 *    start, the last first, back to the last label with a start or a
 *    stroke, each keeping a frame; a label whose end was given cannot be
 *    cut (an error names both);
 *  - a gap before a label is filled by a segment of its own: the relaxed
 *    hand (rest) at the start, or when the gap is at least a rest's model
 *    length (a shorter relaxing would be a twitch), unless the request
 *    asked for holds; else a hold of the shape before (of the first label
 *    when the model has no rest);
 *  - times become frames by rounding each boundary once (cumulatively), so
 *    that every given time lands within half a frame and the total within
 *    one frame of what was asked; a label keeps at least one frame.
 * Pure (no model); fuzzed with the label parser.
 */
#ifndef SHG_TIMELINE_H
#define SHG_TIMELINE_H

#include "labels.h"
#include "shg_status.h"

/* a label's length from the model, in frames (the speed applied) */
typedef struct {
    double natural; /* the whole label */
    double arrive;  /* of it, the states before the hold */
} shg_tl_len;

/* times beyond this many frames are SHG_ELIMIT (synthesis caps far lower) */
#define SHG_TL_MAX_FRAMES 1e8

enum { SHG_TL_LABEL = 0, SHG_TL_REST, SHG_TL_HOLD };

typedef struct {
    int kind;   /* SHG_TL_*: a request's label, a rest gap, a held gap */
    int src;    /* the request's label (a gap: the label it precedes) */
    int first;  /* first frame */
    int end;    /* the frame after the last */
    int stroke; /* the first frame of the hold when a stroke was given, else -1 */
    int given;  /* the label's length came from the request (times or a duration) */
} shg_tl_seg;

/* Does any label carry a time or a target length? */
int shg_timeline_timed(const shg_synth_label *lab, int n);

/* Plan n labels (lab: their times; len: their model lengths) at fps;
 * rest: a rest's model length in frames (0: the model has no rest, gaps
 * are held); hold_gaps: fill every gap with a hold.  out has room for
 * 2n segments; *nout receives their number.  A time that contradicts
 * another (a start before the label before must end, an end before its
 * start or stroke) is SHG_EINVAL naming the labels as labels[K]. */
shg_status shg_timeline_plan(const shg_synth_label *lab, int n, const shg_tl_len *len, double fps,
                             double rest, int hold_gaps, shg_tl_seg *out, int *nout, shg_err *err);

#endif
