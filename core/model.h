/*
 * model.h - a trained, clustered gesture model (immutable once built or
 * loaded; share it between threads freely, free it once).
 *
 * Content: the dynamic-feature windows; per finger stream s (5) and HMM
 * state i (5) a decision tree whose leaves hold diagonal Gaussians over
 * the stream's 27 features (9 angles + Δ + Δ²); a duration tree whose
 * leaves hold a Gaussian per state (frames); the question sets the trees
 * ask; the labels seen in training and those named by the questions; and
 * a JSON record of what it was trained from (corpus digest, frames,
 * labels, options) and the training figures.
 *
 * File format (docs/model-format.md): "SHGMODEL", format version, payload
 * length, CRC-32 of the payload, then tagged sections.  Written atomically;
 * the loader checks every length, index, number and the checksum, and
 * rejects a truncated, bit-flipped or wrong-version file with a clear error.
 */
#ifndef SHG_MODEL_H
#define SHG_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "dbuf.h"
#include "deltas.h"
#include "question.h"
#include "shapes.h"
#include "shg_status.h"
#include "tree.h"

#define SHG_NSTATE 5
#define SHG_MODEL_FORMAT_VERSION 4 /* written with a shape table (else 3); 2..4 are read */
#define SHG_MODEL_MAX_LABELS 256

typedef struct shg_model shg_model;

/* Load and verify a model file.  *out is new; free with shg_model_free. */
shg_status shg_model_load(const char *path, shg_model **out, shg_err *err);
/* Parse a model from bytes (same checks as shg_model_load). */
shg_status shg_model_parse(const void *data, size_t len, shg_model **out, shg_err *err);
/* Serialise to bytes / write atomically to path. */
shg_status shg_model_serialise(const shg_model *m, shg_dbuf *out);
shg_status shg_model_save(const shg_model *m, const char *path, shg_err *err);
void shg_model_free(shg_model *m);

/* The model's version: 16 hex digits of a digest of its content. */
const char *shg_model_version(const shg_model *m);
/* The training record (compact JSON object text). */
const char *shg_model_meta(const shg_model *m);
const shg_windows *shg_model_windows(const shg_model *m);
/* Frame rate the model was trained at (frames per second). */
double shg_model_fps(const shg_model *m);

/* The model's shape table (shapes.h), NULL for a model of hand-written
 * question sets. */
const shg_shapes *shg_model_shapes(const shg_model *m);
/* The shape of label: the request's own (extra, may be NULL) first, then
 * the model's table; NULL when neither has it or the model has no table. */
const shg_shape *shg_model_shape(const shg_model *m, const shg_shapes *extra, const char *label);
/* The context the trees are asked with, of cur between prev and next (NULL:
 * a sequence edge): with a shape table the full context of shapes.h, the
 * labels looked up in extra (may be NULL: a request's own shapes) first,
 * then in the model's table (SHG_ENOTFOUND when neither has one); else
 * prev-cur+next. */
shg_status shg_model_context(const shg_model *m, const shg_shapes *extra, const char *prev,
                             const char *cur, const char *next, char out[SHG_CONTEXT_MAX]);
/* Whether a trained label had state code in slot (shapes.h); 1 without a
 * shape table. */
int shg_model_state_seen(const shg_model *m, int slot, char code);
/* SHG_EINVAL, naming them, when two trained labels of different states get
 * the same hold pose from every finger's tree (the trees cannot tell them
 * apart); the trainer refuses such a model. */
shg_status shg_model_check_distinct(const shg_model *m, shg_err *err);

/* Labels the model can generate: seen in training, named by a question, or
 * (with a shape table) every shape of it. */
int shg_model_label_known(const shg_model *m, const char *label);
/* Was label in the training recordings? */
int shg_model_label_trained(const shg_model *m, const char *label);
/* The contact solver's work per frame on the training's probe
 * (shg_synth_contact_probe; "contact_work_per_frame" of the training
 * record), -1 for a model trained before it was recorded. */
double shg_model_contact_work(const shg_model *m);
/* The known labels one by one: i in [0, shg_model_nlabels). */
int shg_model_nlabels(const shg_model *m);
const char *shg_model_label(const shg_model *m, int i);
/* Space-separated list of the known labels (static storage of the model). */
const char *shg_model_labels_text(const shg_model *m);

/* The Gaussian (27 means, 27 variances) of state i, stream s for context
 * ctx ("prev-cur+next"), and its leaf number in that tree. */
int shg_model_stream_pdf(const shg_model *m, const char *ctx, int state, int stream,
                         const double **mean, const double **var);
/* Duration Gaussians (frames) of the 5 states for ctx; returns the leaf. */
int shg_model_dur_pdf(const shg_model *m, const char *ctx, const double **mean,
                      const double **var);

/* Variance (frames^2) of the whole duration of a label in context ctx, as
 * the training alignments showed it: the state durations of one label
 * trade frames between them (negatively correlated), so this is less than
 * the sum of the state variances.  A version-2 model file has no such
 * figure: the sum of the state variances then. */
double shg_model_dur_total_var(const shg_model *m, const char *ctx);

/* Global-variance pdf of the 45 angles (mean and variance of the
 * per-sequence variance, degrees^2 and degrees^4). */
void shg_model_gv(const shg_model *m, const double **mean, const double **var);

/* Tree access (s = 0..4 streams, SHG_NSTREAM for durations; state ignored
 * for durations). */
const shg_tree *shg_model_tree(const shg_model *m, int stream, int state);
const shg_qset *shg_model_qset(const shg_model *m, int stream);
/* Leaf `leaf` of that tree: its Gaussian, SHG_STREAM_DIM means and
 * variances (window-major) for a finger stream, SHG_NSTATE for durations;
 * 0 (mean and var NULL) when there is no such leaf, else 1. */
int shg_model_leaf_pdf(const shg_model *m, int stream, int state, int leaf, const double **mean,
                       const double **var);

/* A JSON description (labels, trees, durations, training figures) in b. */
shg_status shg_model_info_json(const shg_model *m, shg_dbuf *b);

#endif
