/*
 * htsvoice.h - a trained model as an HTS voice (format 1.0, as
 * hts_engine_API 1.10 reads it; docs/htsvoice.md).
 *
 * The voice has five streams, one per finger (THUMB INDEX MIDDLE RING
 * LITTLE), 9 angles each with the model's three windows, no MSD; five
 * emitting states; per stream and state the finger's decision tree (its
 * questions as HTS QS lines, tree `{*}[2]` ... `{*}[6]`) and the leaves'
 * 27 means and variances; the duration tree and its 5-state pdfs; and,
 * unless told otherwise, the global-variance pdf of each stream.
 *
 * A full-context label is shigusa's context string itself: `prev-cur+next`,
 * at an edge the pattern held (`g-g+1`, `3-p+p`), exactly what the trees'
 * questions ask (question.h).  `shigusa synth -f lab` writes the label file
 * of a sequence.  hts_engine_API then generates, from the voice and the
 * label file alone, what `shigusa synth --mode paper` generates (the
 * paper's method: tests/test_htsvoice.c).
 *
 * Numbers in the voice are float32 (the format's); the model's doubles
 * round to them.  Pure function; thread-safe.
 */
#ifndef SHG_HTSVOICE_H
#define SHG_HTSVOICE_H

#include "dbuf.h"
#include "model.h"
#include "shg_status.h"

/* Append the voice to out.  with_gv: include the GV pdfs (USE_GV 1). */
shg_status shg_htsvoice_write(const shg_model *m, int with_gv, shg_dbuf *out, shg_err *err);

#endif
