/*
 * import.h - a user's own capture as a labelled recording: a BVH of any
 * hand skeleton (retarget.h) or data-glove rows (glove.h), resampled, with
 * the labels of a label track (labeltrack.h).  The one path behind
 * `shigusa import` and POST /v1/recordings with BVH (docs/import.md).
 */
#ifndef SHG_IMPORT_H
#define SHG_IMPORT_H

#include <stddef.h>

#include "dbuf.h"
#include "labeltrack.h"
#include "recording.h"
#include "shg_status.h"

typedef struct {
    const char *input_name;  /* for messages: "capture.bvh" */
    const char *map;         /* BVH joint map text, or NULL: by the names */
    size_t map_len;
    const char *map_name;
    const char *glove;       /* glove map text: the input is glove rows */
    size_t glove_len;
    const char *glove_name;
    const char *labels;      /* label track text, or NULL: no labels */
    size_t labels_len;
    const char *labels_name; /* its name also guesses the format */
    int label_format;        /* shg_lt_format, or -1: guess */
    const char *tier;        /* ELAN tier, or NULL */
    int hand;                /* SHG_HAND_RIGHT, SHG_HAND_LEFT, -1: any (BVH) */
    double fps;              /* output rate; 0: 30 */
    int max_frames;          /* output frames at most (SHG_ELIMIT past it); 0:
                                SHG_DEFAULT_MAX_FRAMES */
} shg_import_opts;

void shg_import_default(shg_import_opts *o);

/* input (len bytes) as a recording; report (may be NULL) gets a JSON
 * object: {"input": "bvh"|"glove", "source_fps", "source_frames",
 * "frames", "fps", "mapping": {...retarget or glove report...},
 * "labels": N, "outside_limits": {"ring_pip_x": frames beyond shigusa's
 * joint limits, ...}}.  Error messages start with the name of the file at
 * fault. */
shg_status shg_import(const char *input, size_t len, const shg_import_opts *o, shg_recording **out,
                      shg_dbuf *report, shg_err *err);

#endif
