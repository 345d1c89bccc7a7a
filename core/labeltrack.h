/*
 * labeltrack.h - label tracks from annotation tools, aligned to frames
 * (docs/import.md).
 *
 *   Audacity   "START<TAB>END<TAB>LABEL" a line, seconds (File > Export >
 *              Labels); its "\t..." frequency lines are skipped
 *   HTK / HTS  "START END LABEL [...]" a line, in 100 ns units (.lab)
 *   ELAN       .eaf XML: the ALIGNABLE_ANNOTATIONs of one tier (chosen by
 *              TIER_ID; without a name, the only tier that has any), times
 *              from TIME_ORDER in milliseconds
 *
 * Every span needs an end after its start and a label of 1..31 characters
 * of [A-Za-z0-9_] (recording.h).  Applied to a recording of T frames at
 * fps, spans must follow each other with no gap and no overlap (to within
 * half a frame), start at 0 and end at the motion's end (to within one
 * frame); each becomes the segment [round(start fps), round(end fps)).
 * Errors name the line (of the label file).
 */
#ifndef SHG_LABELTRACK_H
#define SHG_LABELTRACK_H

#include <stddef.h>

#include "recording.h"
#include "shg_status.h"

typedef enum { SHG_LT_AUDACITY, SHG_LT_HTK, SHG_LT_ELAN } shg_lt_format;

typedef struct {
    double start, end; /* seconds */
    char label[SHG_LABEL_MAX];
    int line;
} shg_label_span;

/* The format named by a file name's extension (.txt Audacity, .lab HTK,
 * .eaf ELAN), or by the text itself (XML: ELAN; integer times: HTK;
 * else Audacity). */
shg_lt_format shg_labeltrack_guess(const char *name, const char *text, size_t len);
/* "audacity", "htk" or "elan" (and "lab", "eaf"): 1 with *f set; else 0. */
int shg_labeltrack_format_named(const char *s, shg_lt_format *f);

/* Parse a label file; *out (n spans, in file order) is the caller's to
 * free().  tier: ELAN's TIER_ID, or NULL. */
shg_status shg_labeltrack_parse(const char *text, size_t len, shg_lt_format f, const char *tier,
                                shg_label_span **out, int *n, shg_err *err);

/* Replace r's segments by the spans (see above). */
shg_status shg_labeltrack_apply(const shg_label_span *s, int n, shg_recording *r, shg_err *err);

#endif
