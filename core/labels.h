/*
 * labels.h - a request's label text: whitespace-separated labels, each
 * with an optional ":SECONDS" target length and an optional "@SECONDS"
 * stroke time ("g 1 c:0.8 p@2.4"), and the times a label may carry
 * (timeline.h).
 */
#ifndef SHG_LABELS_H
#define SHG_LABELS_H

#include "recording.h"
#include "shg_status.h"

/* which of a label's times are given (timeline.h) */
enum { SHG_TIME_START = 1, SHG_TIME_END = 2, SHG_TIME_STROKE = 4 };

typedef struct {
    char label[SHG_LABEL_MAX];
    double seconds; /* target length; <= 0: from the duration model */
    /* seconds from the first frame, those named by times (SHG_TIME_*):
     * start the label's first frame, end the frame after its last,
     * stroke the first frame of its hold */
    unsigned times;
    double start, end, stroke;
} shg_synth_label;

/* Parse "g 1 c:0.8 p@2.4" (whitespace-separated labels, each with an
 * optional ":SECONDS" target length, then an optional "@SECONDS" stroke
 * time) into a new array.  Errors name the token. */
shg_status shg_labels_parse(const char *text, int max_labels, shg_synth_label **out, int *n,
                            shg_err *err);

#endif
