/* synth_cost.c - what a synthesis costs before it runs (synth.h,
 * shg_synth_cost; docs/daemon.md "What a request costs"). */
#include <math.h>
#include <stdlib.h>

#include "dbuf.h"
#include "duration.h"
#include "labels.h"
#include "question.h"
#include "rng.h"
#include "synth.h"
#include "timeline.h"

#define NS SHG_NSTATE

/* The model's contact share against the default model's: (CONTACT_BASE
 * + w) / (CONTACT_BASE + CONTACT_REF), w its probe's work per frame
 * (shg_synth_contact_probe, in the training record), CONTACT_BASE the
 * scan's and the x-steps' share, which the work does not count; never
 * below 1, and 1 for a model without the record.  Checked against measured
 * contact times in docs/daemon.md, "What a request costs". */
#define CONTACT_BASE 4.8
#define CONTACT_REF 4.130 /* the shipped default model's (make model), so its factor is 1 */
static double model_contact(const shg_model *m)
{
    double w = shg_model_contact_work(m);
    return w < 0 ? 1.0 : fmax(1.0, (CONTACT_BASE + w) / (CONTACT_BASE + CONTACT_REF));
}

/* The cost of one frame in frame-equivalents (synth.h), fitted to the CPU
 * times of 108 000 frames of 1 000 random labels on the default model
 * (tests/bench_cost.c, docs/daemon.md): the solves (MLPG and the limits
 * 0.12 of a default frame, GV's bisection 1.07 more, a draw 0.1) and the
 * contact check (0.88, times model_contact; the wider motion of GV or of a draw makes more
 * frames touch: about 2 times with GV up to weight 2, 4.8 from weight 5,
 * 1 + variation times with a draw); keeping the pdfs 0.38. */
static double frame_cost(const shg_synth_opts *o, double model)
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
    double contact = o->allow_penetration ? 0.0 : 0.88 * touch * model;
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
    return T * frame_cost(o, model_contact(m));
}

#define PROBE_LABELS 100
#define PROBE_SEED 1

double shg_synth_contact_probe(const shg_model *m)
{
    /* the labels it was trained on: what requests mostly ask for (shapes
     * composed from their states press together more, and a model trained
     * on three labels would be charged for the 31 it only composes) */
    int nk = shg_model_nlabels(m), n = 0;
    const char **trained = malloc((size_t)(nk > 0 ? nk : 1) * sizeof *trained);
    if (!trained)
        return -1;
    for (int i = 0; i < nk; i++)
        if (shg_model_label_trained(m, shg_model_label(m, i)))
            trained[n++] = shg_model_label(m, i);
    if (n < 1) {
        free(trained);
        return -1;
    }
    shg_rng rng;
    shg_rng_seed(&rng, PROBE_SEED);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    for (int i = 0; i < PROBE_LABELS; i++)
        shg_dbuf_printf(&b, "%s%s", i ? " " : "", trained[shg_rng_int(&rng, n)]);
    free(trained);
    shg_synth_label *l = NULL;
    int nl = 0;
    shg_synth_ws *ws = NULL;
    shg_synth_result *r = NULL;
    shg_err e;
    double w = -1;
    long work = 0;
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.contact_work = &work;
    if (!b.status && !shg_labels_parse(b.data, PROBE_LABELS, &l, &nl, &e) &&
        !shg_synth_ws_new(&ws) && !shg_synthesize(m, l, nl, &o, ws, &r, &e) && r->nframes > 0)
        w = (double)work / r->nframes;
    shg_synth_result_free(r);
    shg_synth_ws_free(ws);
    free(l);
    shg_dbuf_clear(&b);
    return w;
}
