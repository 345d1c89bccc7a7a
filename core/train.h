/*
 * train.h - training: labelled recordings -> clustered trimotion model
 * (SPEC 2.2-2.4; the paper's sections 2, 3.3 and 4.1).
 *
 * Stages, in order (each reports progress through the callback):
 *   clean          recordings whose frames interpenetrate are moved out of
 *                  the hand's volumes first (clean.h; a copy: the caller's
 *                  recordings are not changed), unless keep_penetration
 *   mono-init      every labelled segment split into 5 runs, one a state: by
 *                  default the split that minimises the within-run squared
 *                  error of the angles (exact, by dynamic programming), or
 *                  uniformly (init_uniform).  Uniform splits of segments whose
 *                  states last very unequally (a 35-frame hold between 4-frame
 *                  transitions) trap k-means in a local optimum where one
 *                  state spans two poses (tests/test_train.c shows it)
 *   mono-kmeans    Viterbi segmental k-means until the alignment is stable
 *   mono-bw        Baum-Welch on the isolated labelled segments
 *   mono-embedded  embedded re-estimation over whole recordings given the
 *                  label sequence (boundaries free within `band` frames)
 *   tri-embedded   monomotion models cloned to every prev-cur+next context
 *                  present, re-estimated; the last pass gives the
 *                  per-context occupancy and first/second-order statistics
 *   cluster        one tree per finger stream and state (25) and one for
 *                  durations, MDL stop with a minimum leaf occupancy
 *   tied-embedded  re-estimation of the tied (clustered) models
 * then the finished model's contact probe (shg_synth_contact_probe), in
 * the training record for the request cost estimate.
 * Each state has one diagonal Gaussian per finger stream; variances are
 * floored at var_floor x the global variance.  State durations are
 * Gaussians of the per-instance state occupancy (Σ_t γ_t(i) for each
 * instance), floored at dur_floor frames².
 *
 * Baum-Welch and embedded passes are EM: the log-likelihood never
 * decreases across iterations of one stage (tests/test_train.c checks it).
 * Pure computation over its inputs: thread-safe, no globals.
 */
#ifndef SHG_TRAIN_H
#define SHG_TRAIN_H

#include <stdatomic.h>

#include "deltas.h"
#include "model.h"
#include "question.h"
#include "clean.h"
#include "recording.h"
#include "shapes.h"

typedef void (*shg_train_progress)(void *ctx, const char *stage, int iter, double ll_per_frame);

typedef struct {
    shg_windows win;
    const shg_qset *qs[SHG_NSTREAM + 1]; /* per finger stream, then durations */
    double var_floor;   /* fraction of the global variance, default 0.01 */
    double dur_floor;   /* frames^2, default 1.0 */
    double mdl_alpha;   /* default 1 */
    double min_occ;     /* min leaf occupancy (frames), default 10 */
    double min_occ_dur; /* min leaf occupancy (instances), default 5 */
    int band;           /* frames a boundary may move in embedded passes, default 20 */
    int init_uniform;   /* 1: uniform initial split instead of the least-squares one */
    int kmeans_iter, bw_iter, embed_iter, tri_iter, tied_iter; /* caps: 10 10 5 2 2 */
    double tol;         /* stop a stage when the per-frame gain is below this, 1e-4 */
    shg_train_progress progress;
    void *progress_ctx;
    const atomic_int *cancel; /* may be NULL; when it becomes nonzero (another thread may
                                 set it), training stops with SHG_ECANCELED */
    const char *corpus_name; /* recorded in the model's training record */
    /* also recorded when set (the daemon's jobs): the job that trained it
     * and the ids of the recordings it was trained on */
    const char *job;
    const char *const *recording_ids;
    int nrecording_ids;
    int keep_penetration; /* 1: train on frames that interpenetrate as they are (clean.h) */
    /* the shape table (shapes.h), NULL for hand-written question sets:
     * every label must be a shape of it, the contexts are the full ones and
     * the model keeps the table */
    const shg_shapes *shapes;
} shg_train_opts;

/* Defaults; the question sets must still be filled in. */
void shg_train_default_opts(shg_train_opts *o);

/* Load six question files of one's own, {thumb,index,middle,ring,
 * little,dur}.hed from dir.  qs[] receives new sets (free each). */
shg_status shg_train_load_questions(const char *dir, shg_qset *qs[SHG_NSTREAM + 1], shg_err *err);

/* One stage iteration's figures, recorded in the training report. */
typedef struct {
    char stage[16];
    int iter;
    double ll_per_frame;
} shg_train_step;

typedef struct {
    int nsteps;
    shg_train_step step[128];
    int frames, recordings, segments, contexts, skipped;
    shg_clean_stats clean; /* what the clean stage moved (all 0: nothing penetrated) */
    double contact_work;   /* shg_synth_contact_probe of the model (-1: could not run) */
    double seconds;
} shg_train_report;

/* The one training setup of the CLI and the daemon, on options o already
 * set (shg_train_default_opts, then the caller's own): the windows from
 * delta and accel (.win files), the six question sets from qdir (NULL:
 * generated from the finger states, shg_shapes_questions, for o->shapes,
 * which must then be set), and o->qs pointing at them.  qs[] receives new sets (free each,
 * also on failure: the ones loaded are set, the others NULL).  Where the
 * files are is the caller's rule (daemon/paths.c). */
shg_status shg_train_setup(const char *qdir, const char *delta, const char *accel,
                           shg_train_opts *o, shg_qset *qs[SHG_NSTREAM + 1], shg_err *err);

/* Train on recs[0..n-1].  *out is a new model; rep (may be NULL) gets the
 * per-iteration log-likelihoods. */
shg_status shg_train(shg_recording *const *recs, int n, const shg_train_opts *o, shg_model **out,
                     shg_train_report *rep, shg_err *err);

/* Digest (16 hex digits) of recordings' frames and labels, as recorded in
 * the model. */
void shg_corpus_digest(shg_recording *const *recs, int n, char out[17]);

#endif
