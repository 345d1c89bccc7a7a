/*
 * synth_impl.h - what the synthesis's files share: the workspace and the
 * stages (synth_stages.c), a timed request's plan (synth_timed.c), run
 * over a whole request by synth.c and over windows by synth_stream.c.
 * Private to those files.
 *
 * States are laid out label after label, NS a label; a stage over labels
 * k0..k1 keeps label k at states (k - k0) * NS of the workspace.
 */
#ifndef SHG_SYNTH_IMPL_H
#define SHG_SYNTH_IMPL_H

#include <stddef.h>

#include "contact.h"
#include "mlpg.h"
#include "rng.h"
#include "synth.h"
#include "timeline.h"

#define NS SHG_NSTATE
#define M SHG_NCHAN
#define NF 9          /* channels of a finger stream */
#define HOLD (NS / 2) /* the hold state of the 5-state topology: 2 arrive, hold, 2 leave */

struct shg_synth_ws {
    shg_mlpg_ws *mlpg;
    shg_contact_ws *contact; /* the non-penetration solver's own arrays */
    size_t cap;              /* states */
    double *mean;            /* states x 3 x 45 */
    double *ivar;
    size_t capT;  /* frames */
    double *fix;  /* T x 45 held values (NAN free) */
    double *aux;  /* T x 45: noise, corrections, the plain solution */
    double *aux2; /* T x 45 */
};

static inline double *st_mean(shg_synth_ws *ws, int state, int w)
{
    return ws->mean + ((size_t)state * SHG_NWIN + (size_t)w) * M;
}
static inline double *st_ivar(shg_synth_ws *ws, int state, int w)
{
    return ws->ivar + ((size_t)state * SHG_NWIN + (size_t)w) * M;
}

/* Room for S states' pdfs; for T frames of held values and scratch
 * (1, or 0 out of memory). */
int shg_sy_reserve(shg_synth_ws *ws, size_t S);
int shg_sy_reserve_frames(shg_synth_ws *ws, size_t T);

/* The options a request may not combine or exceed. */
shg_status shg_sy_check_opts(int n, const shg_synth_opts *o, shg_err *err);
/* The known label whose hold is nearest to pose (a start pose's label). */
void shg_sy_nearest_hold(const shg_model *m, const double *pose, char out[SHG_LABEL_MAX]);

/* 1-2. Each label's context into seg (prev0: the label a start pose comes
 * from, or "") and its state duration pdfs (dm, dv: n x NS); with vary,
 * a drawn length with variation. */
void shg_sy_contexts(const shg_model *m, const shg_synth_label *labels, int n, const char *prev0,
                     const shg_synth_opts *o, int vary, shg_rng *rng, shg_synth_segment *seg,
                     double *dm, double *dv);
/* The state durations d (n x NS frames): targets per label, speed over
 * each run of labels without (an untimed request). */
void shg_sy_durations(const shg_synth_label *labels, int n, double speed, double fps,
                      const double *dm, const double *dv, int *d);

/* 3. The pdfs of labels k0..k1, then an instance's own pose (the n labels
 * in ws), then posture continuity, the edges and a start pose's arrival
 * over labels k0..k1 of the n. */
void shg_sy_state_pdfs(const shg_model *m, const shg_synth_segment *seg, int k0, int k1,
                       shg_synth_ws *ws);
void shg_sy_vary_poses(int n, double variation, shg_rng *rng, shg_synth_ws *ws);
void shg_sy_hold_postures(const shg_model *m, const shg_synth_label *labels, int n, int k0, int k1,
                          const char *prev0, const shg_synth_opts *o, shg_synth_ws *ws);
/* The per-frame pdfs the solver uses (format "pdf"), T x 270. */
void shg_sy_frame_pdfs(const shg_windows *win, int S, const int *d, long T, const shg_synth_ws *ws,
                       double *pdf);

/* 4. Generation: MLPG (or GV, a posterior draw), held values (a start
 * pose and velocity: frames 0 and 1), the joint limits, the contact
 * check; and the baselines. */
shg_status shg_sy_generate(const shg_model *m, const shg_windows *win, int S, const int *d, long T,
                           double fps, const shg_synth_opts *o, shg_synth_ws *ws, shg_rng *rng,
                           double *x, shg_err *err);
/* The contact check alone on x (T frames of states S, d; the first nheld
 * frames held at ws->fix's values); its statistics into o's counters. */
shg_status shg_sy_contact(const shg_windows *win, int S, const int *d, long T, int nheld,
                          const shg_synth_opts *o, shg_synth_ws *ws, double *x, shg_err *err);
/* The frames a start pose holds: frame 0 at the pose and, with a start
 * velocity and T > 1, frame 1 at pose + velocity / fps inside the limits,
 * written to fix (45 values a frame, only those frames); returns how many
 * (0, 1 or 2).  shg_sy_generate's, and a stream's contact check's. */
int shg_sy_start_frames(const shg_synth_opts *o, long T, double fps, double *fix);
void shg_sy_gen_means(int S, const int *d, const shg_synth_ws *ws, double *x);
void shg_sy_gen_keypose(const shg_synth_result *r, long T, const shg_synth_ws *ws, double *x);
shg_status shg_sy_gen_paper(const shg_model *m, const shg_windows *win, int S, const int *d,
                            const shg_synth_opts *o, shg_synth_ws *ws, double *x, shg_err *err);

/* A synthesis prepared: checked, planned, the contexts and durations of
 * the labels synthesised, the answer's segments and length (r: angles
 * not yet made). */
typedef struct {
    shg_synth_result *r;
    const shg_synth_label *labels; /* the labels synthesised: the request's or seq */
    int n;
    shg_synth_label *seq; /* a timed request's labels and gaps, or NULL */
    shg_tl_seg *plan;     /* its plan, or NULL */
    double *natural;      /* its labels' model lengths (frames) */
    double *dm, *dv;      /* n x NS duration pdfs */
    int *d;               /* n x NS state durations */
    char prev0[SHG_LABEL_MAX];
    shg_rng rng;
    /* 1 with a start pose: the solve holds it as a hidden frame 0, the
     * answer begins after it (r's segments and frames count it until
     * shg_sy_drop_lead) */
    int lead;
} shg_sy_prep;
shg_status shg_sy_prepare(const shg_model *m, const shg_synth_label *labels, int n,
                          const shg_synth_opts *o, shg_sy_prep *p, shg_err *err);
void shg_sy_prep_free(shg_sy_prep *p);
/* The hidden frame 0 out of r: its segments, frames and (when made) angles
 * and pdfs. */
void shg_sy_drop_lead(shg_synth_result *r);

/* A timed request (timeline.h): its plan and the labels synthesised
 * (*seq: the request's and its gaps', *nseq of them; *natural: each
 * one's model length in frames, 0 for a gap). */
shg_status shg_sy_timeline(const shg_model *m, const shg_synth_label *labels, int n,
                           const char *prev0, const shg_synth_opts *o, shg_rng *rng,
                           shg_synth_label **seq, shg_tl_seg **plan, double **natural, int *nseq,
                           shg_err *err);
/* The state durations d of a plan (dm, dv: the labels' duration pdfs). */
void shg_sy_planned_durations(const shg_tl_seg *plan, int n, const double *dm, const double *dv,
                              int *d);
/* Drop the states of no frames from ws's pdfs and from d; the states left. */
int shg_sy_drop_empty_states(shg_synth_ws *ws, int S, int *d);
/* SHG_SEG_SHORT on r's segments (hold: each one's hold target, n x 45). */
void shg_sy_mark_short(shg_synth_result *r, const double *natural, const double *hold);
/* Its parts, for a stream that sees its frames a chunk at a time: the
 * frame of g's hold middle, when g was cut below natural (its model
 * length), else -1; then g judged from that frame x (45) and its hold's
 * target. */
int shg_sy_short_frame(const shg_synth_segment *g, double natural);
void shg_sy_judge_short(shg_synth_segment *g, const double *x, const double *hold);

#endif
