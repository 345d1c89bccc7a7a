/*
 * synth.h - synthesis: labels -> contexts -> durations -> pdf sequence ->
 * MLPG angles (SPEC 2.5, paper section 3.2).
 *
 *  1. Each label becomes the context prev-cur+next (at an edge the pattern
 *     itself, question.h).
 *  2. The trees give per state and finger stream a Gaussian, and the
 *     duration tree the 5 state durations (duration.h: eqs. 4-5 by
 *     default; a label with a target length in seconds has it spread over
 *     its states by the rho method; the speed factor s sets, for every run
 *     of labels without a target, the length sum(m)/s, as hts_engine_API).
 *     A request whose labels carry times or lengths is planned on one
 *     clock instead (timeline.h): gaps become segments of rest or of a
 *     held shape, boundaries are rounded once, a stroke time splits the
 *     label at its hold, and a label too short for its five states drops
 *     the outer ones (SHG_SEG_SHORT says when its hold missed its shape).
 *  3. Every frame gets its state's means and precisions, the boundary rule
 *     of deltas.h applied (dynamic windows reaching outside the sequence
 *     have precision 0).
 *  4. MLPG (mlpg.h) solves eq. 13 for the 45 angles; with gv, the global
 *     variance generation of hts_engine_API follows, its target bounded
 *     (below).
 * What this project adds to the paper's method (docs/synthesis.md,
 * "Motion an animator accepts"):
 *  - posture continuity: at a boundary where a finger's posture class
 *    (the answers of that finger's questions) is the same on both sides,
 *    and the trees' transition pdfs would take it out of the range
 *    between its two hold values by more than twice the hold's standard
 *    deviation, the transition states of that finger take its hold
 *    state's pdf.  The edges are such boundaries (the pattern held);
 *  - a start pose: the first label's arrival states keep only the hold's
 *    dynamics, frame 0 (and 1, with a velocity) is held: the constrained
 *    MLPG optimum;
 *  - joint limits: an active set of held values at the limits, solved as
 *    the constrained optimum (plain + the minimum-energy correction);
 *  - GV: the target variance of each angle is min(GV mean, twice the MLPG
 *    variance) times the weight, lowered by bisection per angle until the
 *    GV trajectory keeps the limits;
 *  - variation: durations and a posterior draw;
 *  - a pinching thumb touches the index in the hold (pinch.h).
 * Baselines for the evaluation (docs/experiment.md) use the same pdfs:
 * SHG_SYNTH_MEANS outputs each state's static means (no MLPG),
 * SHG_SYNTH_KEYPOSE interpolates linearly between each label's middle-state
 * means placed at the label's middle frame.
 *
 * The model is read-only here; a workspace belongs to one thread at a time
 * and is reused between requests (no allocation per frame).
 */
#ifndef SHG_SYNTH_H
#define SHG_SYNTH_H

#include <stdint.h>

#include "hand.h"
#include "labels.h"
#include "model.h"
#include "question.h"
#include "shg_status.h"

/* SHG_SYNTH_PAPER: the paper's method as stated, for comparison: the
 * trees' pdfs unchanged, hts_engine_API's GV, no limits (no start pose,
 * no variation) */
enum { SHG_SYNTH_MLPG = 0, SHG_SYNTH_MEANS, SHG_SYNTH_KEYPOSE, SHG_SYNTH_PAPER };

/* The bounds shg_synthesize checks (proto/options.c's table states them to
 * clients from here) */
#define SHG_SYNTH_VARIATION_MAX 2.0          /* variation in [0, this] */
#define SHG_SYNTH_START_VELOCITY_MAX 10000.0 /* |start velocity|, degrees per second */

typedef struct {
    double speed;     /* 1: model durations; 2: twice as fast */
    int gv;           /* global variance generation */
    double gv_weight; /* scales the GV mean (hts_engine_API's gv weight), 1 */
    int max_frames;   /* cap on the generated length, 0 = none */
    int keep_pdf;     /* keep the per-frame pdfs the solver used (format "pdf") */
    int mode;         /* SHG_SYNTH_* */
    /* posture continuity (1): a finger whose posture two adjacent labels
     * share holds still across their boundary; 0 is the paper's method
     * as stated (the trees' pdfs unchanged) */
    int posture_hold;
    /* edges (1): the sequence starts and ends at rest in its first and
     * last label's pose; 0 leaves the edge states as trained */
    int hold_edges;
    /* natural variation: 0 the mean trajectory; 1 the model's own spread
     * (durations drawn from the state duration pdfs, the trajectory from
     * the generation's posterior); same seed, same result */
    double variation;
    uint64_t seed;
    /* continue from a pose (the last frame the client played): the solve
     * holds start_pose as a hidden frame 0 and, with has_start_velocity,
     * its next frame at start_pose + start_velocity / fps; the answer
     * begins after the hidden frame (it is not sent again)
     * (degrees per second) */
    int has_start_pose, has_start_velocity;
    double start_pose[SHG_NCHAN];
    double start_velocity[SHG_NCHAN];
    /* 1: no frame of the hand's volumes interpenetrates (hand.h; contact
     * is allowed); the trajectory is the MLPG optimum under those
     * constraints (synth.c, docs/hand-volume.md).  0 (allow_penetration)
     * skips it, for comparison.  Modes other than mlpg are unconstrained. */
    int allow_penetration;
    /* a deadline (deadline.h, CLOCK_MONOTONIC seconds; 0: none): past it
     * shg_synthesize stops with SHG_ETIMEDOUT; tested in the loops whose
     * length depends on the model (contact, GV, limits), so that a request
     * stops about a millisecond after it (the stages before are bounded by
     * the labels and frames) */
    double deadline;
    /* filled by shg_synthesize when not NULL: the ADMM iterations of the
     * contact solver's window that took most, and the frames it
     * constrained (0, 0 when nothing touched) */
    int *contact_iters, *contact_frames;
    long *contact_work; /* and its projections' work (contact.h), when not NULL */
    /* a request's own shapes (shapes.h), looked up before the model's
     * table; NULL: none (ignored by a model without a table) */
    const shg_shapes *shapes;
    /* timed labels (timeline.h): fill every gap with a hold of the shape
     * before, never with rest */
    int hold_gaps;
} shg_synth_opts;

/* a segment's flags: a gap of a timed request (timeline.h) filled with
 * rest or with a hold of the shape before; a label whose time came from
 * the request; one too short to reach its shape (its hold misses the
 * hold's target by more than SHG_SYNTH_SHORT_DEG somewhere) */
enum { SHG_SEG_REST = 1, SHG_SEG_HOLD = 2, SHG_SEG_GIVEN = 4, SHG_SEG_SHORT = 8 };
#define SHG_SYNTH_SHORT_DEG 10.0

typedef struct {
    char label[SHG_LABEL_MAX];
    char context[SHG_CONTEXT_MAX];
    int first, last; /* frames, inclusive; the hold begins at first + dur[0] + dur[1] */
    int dur[SHG_NSTATE]; /* a label shorter than its states has states of 0 frames */
    int src;             /* the request's label (a gap: the one it precedes) */
    unsigned flags;      /* SHG_SEG_* */
    double miss;         /* SHG_SEG_SHORT: the largest angle (degrees) its hold misses by */
} shg_synth_segment;

typedef struct {
    double fps;
    int nframes;
    int nseg;
    shg_synth_segment *seg;
    double *angles; /* nframes x 45 */
    /* with keep_pdf: nframes x 270, per frame the means [45 static | 45 Δ |
     * 45 Δ²] then the variances in the same order (SPTK mlpg -i 0 layout;
     * an unobserved component has variance +inf) */
    double *pdf;
} shg_synth_result;

typedef struct shg_synth_ws shg_synth_ws;

void shg_synth_default_opts(shg_synth_opts *o);
shg_status shg_synth_ws_new(shg_synth_ws **out);
void shg_synth_ws_free(shg_synth_ws *ws);
void shg_synth_result_free(shg_synth_result *r);

/* Synthesise.  A label the model does not know is SHG_ENOTFOUND with the
 * known labels in the message; a result over max_frames is SHG_ELIMIT. */
shg_status shg_synthesize(const shg_model *m, const shg_synth_label *labels, int n,
                          const shg_synth_opts *o, shg_synth_ws *ws, shg_synth_result **out,
                          shg_err *err);

/* What synthesising labels with o costs, known before it runs, in
 * frame-equivalents: the frames the duration means give (a drawn length
 * varies around them; *frames receives them when not NULL) times the
 * mode's factor, one frame of the default mode (MLPG, the joint limits and
 * the contact check on the default model) being 1.  The factors were
 * measured on 108 000 frames (docs/daemon.md, "What a request costs";
 * tests/bench_cost.c measures them again).  The contact check's share is
 * scaled by what the model's own probe measured when it was trained
 * (shg_model_contact_work: a model whose hands press together costs far
 * more per frame); the deadline bounds what the estimate still misses. */
double shg_synth_cost(const shg_model *m, const shg_synth_label *labels, int n,
                      const shg_synth_opts *o, long *frames);

/* The contact solver's work (contact.h) per frame on a fixed probe: 100
 * labels drawn from those the model was trained on (seed 1), default
 * options.
 * Deterministic (a count, not a time); -1 when it cannot run.  Training
 * records it (shg_model_contact_work). */
double shg_synth_contact_probe(const shg_model *m);

/* Continue from the end of frames already played (T >= 1, 45 angles each,
 * at fps): the start pose is the last frame and, with two or more frames,
 * the start velocity (last - previous) * fps. */
void shg_synth_continue_from(shg_synth_opts *o, const double *frames, int T, double fps);

/* A synthesis streamed (synth_stream.c, docs/synthesis.md "Streaming"):
 * frames in chunks as they are made.  The plain trajectory is solved a
 * step at a time in a window from the two frames before it (held as made)
 * to `ahead` frames beyond it; the contact check runs on the frames made
 * and not yet final and solves the whole request's windows
 * (shg_contact_span).  The same request gives the same frames, within
 * SHG_STREAM_TOLERANCE degrees of the whole request's (measured:
 * tests/test_stream.c), contact check or not; with GV or variation a
 * window's are its own.  MLPG mode only.  shg_synth_stream_plan is the
 * answer without its angles: segments (their warnings known once their
 * holds have passed), fps, frames.  shg_synth_stream_next gives the next
 * chunk (at most `chunk` frames, *got, 0 at the end; valid until the next
 * call).  The options' shapes must outlive the stream.  Memory: the plan
 * (O(labels)) and the span of one contact window and its margins. */
#define SHG_STREAM_CHUNK 30     /* frames a chunk, by default */
#define SHG_STREAM_AHEAD 480    /* frames solved beyond a step, by default */
#define SHG_STREAM_TOLERANCE 0.05
typedef struct shg_synth_stream shg_synth_stream;
shg_status shg_synth_stream_open(const shg_model *m, const shg_synth_label *labels, int n,
                                 const shg_synth_opts *o, int chunk, int ahead,
                                 shg_synth_stream **out, shg_err *err);
const shg_synth_result *shg_synth_stream_plan(const shg_synth_stream *s);
shg_status shg_synth_stream_next(shg_synth_stream *s, const double **frames, int *got,
                                 shg_err *err);
/* the deadline of the chunks still to come (synth opts' deadline) */
void shg_synth_stream_deadline(shg_synth_stream *s, double deadline);
void shg_synth_stream_free(shg_synth_stream *s);

/* Do labels a and b put finger s (stream, 0..4) in the same posture?  The
 * finger's questions define its postures: the same answer to every one of
 * them for the contexts a-a+a and b-b+b (so L-, C- and R- questions all see
 * the label), and at least one question names them; a label is always in
 * its own posture. */
int shg_synth_same_posture(const shg_model *m, int s, const char *a, const char *b);
/* The same with a request's own shapes (may be NULL); with a shape table
 * the finger's state is the posture. */
int shg_synth_same_posture_in(const shg_model *m, const shg_shapes *extra, int s, const char *a,
                              const char *b);

#endif
