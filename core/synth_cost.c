/* synth_cost.c - what a synthesis costs before it runs (synth.h,
 * shg_synth_cost; docs/daemon.md "What a request costs"). */
#include <math.h>
#include <stdlib.h>

#include "duration.h"
#include "question.h"
#include "synth.h"
#include "timeline.h"

#define NS SHG_NSTATE

/* The cost of one frame in frame-equivalents (synth.h), fitted to the CPU
 * times of 108 000 frames of 1 000 random labels on the default model
 * (tests/bench_cost.c, docs/daemon.md): the solves (MLPG and the limits
 * 0.12 of a default frame, GV's bisection 1.07 more, a draw 0.1) and the
 * contact check (0.88; the wider motion of GV or of a draw makes more
 * frames touch: about 2 times with GV up to weight 2, 4.8 from weight 5,
 * 1 + variation times with a draw); keeping the pdfs 0.38. */
static double frame_cost(const shg_synth_opts *o)
{
    switch (o->mode) {
    case SHG_SYNTH_MEANS:
    case SHG_SYNTH_KEYPOSE:
        return 0.1;
    case SHG_SYNTH_PAPER:
        return o->gv ? 0.25 : 0.12;
    default:
        break;
    }
    double solve = 0.12 + (o->gv ? 1.07 : 0.0) + (o->variation > 0 ? 0.1 : 0.0);
    double w = fmin(fmax(o->gv_weight, 2.0), 5.0);
    double touch = fmax(o->gv ? 2.0 + (w - 2.0) / 3.0 * 2.8 : 1.0, 1.0 + o->variation);
    double contact = o->allow_penetration ? 0.0 : 0.88 * touch;
    return solve + contact + (o->keep_pdf ? 0.38 : 0.0);
}

double shg_synth_cost(const shg_model *m, const shg_synth_label *labels, int n,
                      const shg_synth_opts *o, long *frames)
{
    double fps = shg_model_fps(m), speed = o->speed > 0 ? o->speed : 1.0, T = 0;
    int timed = shg_timeline_timed(labels, n);
    shg_tl_len *len = timed ? calloc((size_t)n, sizeof *len) : NULL;
    for (int k = 0; k < n; k++) {
        char ctx[SHG_CONTEXT_MAX];
        double sm = 0, arr = 0;
        if (!shg_model_context(m, o->shapes, k > 0 ? labels[k - 1].label : NULL, labels[k].label,
                               k + 1 < n ? labels[k + 1].label : NULL, ctx)) {
            const double *mu, *var;
            shg_model_dur_pdf(m, ctx, &mu, &var);
            for (int i = 0; i < NS; i++)
                sm += mu[i];
            arr = mu[0] + mu[1];
        } /* else not a label of this model: refused before synthesis */
        if (len) {
            len[k].natural = sm / speed;
            len[k].arrive = arr / speed;
        }
        T += labels[k].seconds > 0 ? fmax(NS, labels[k].seconds * fps) : fmax(NS, sm / speed);
    }
    /* a timed request: the frames its plan has (gaps, given times) */
    shg_tl_seg *plan = len ? malloc((size_t)2 * n * sizeof *plan) : NULL;
    int np = 0;
    shg_err e;
    if (plan && !shg_timeline_plan(labels, n, len, fps, 0, 1, plan, &np, &e) && np > 0)
        T = plan[np - 1].end;
    free(plan);
    free(len);
    if (frames)
        *frames = (long)llround(T);
    return T * frame_cost(o);
}
