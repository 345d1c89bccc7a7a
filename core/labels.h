/*
 * labels.h - a request's label text: whitespace-separated labels, each
 * with an optional ":SECONDS" target length ("g 1 c:0.8 p").
 */
#ifndef SHG_LABELS_H
#define SHG_LABELS_H

#include "recording.h"
#include "shg_status.h"

typedef struct {
    char label[SHG_LABEL_MAX];
    double seconds; /* target length; <= 0: from the duration model */
} shg_synth_label;

/* Parse "g 1 c:0.8 p" (whitespace-separated labels, an optional ":SECONDS"
 * target length each) into a new array.  Errors name the token. */
shg_status shg_labels_parse(const char *text, int max_labels, shg_synth_label **out, int *n,
                            shg_err *err);

#endif
