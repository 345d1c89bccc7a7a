/* synth_timed.c - a timed request's plan in synthesis (synth.h,
 * timeline.h): the labels with their gaps, the state durations of the
 * plan, states of no frames dropped, labels too short for their shapes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "duration.h"
#include "shapes.h"
#include "synth_impl.h"

/* A timed request (timeline.h): the model lengths of its labels (with
 * variation, drawn), the plan, and the labels synthesised (*seq: the
 * request's and its gaps', *nseq of them; *natural: each one's model
 * length in frames, 0 for a gap). */
shg_status shg_sy_timeline(const shg_model *m, const shg_synth_label *labels, int n,
                           const char *prev0, const shg_synth_opts *o, shg_rng *rng,
                           shg_synth_label **seq, shg_tl_seg **plan, double **natural, int *nseq,
                           shg_err *err)
{
    shg_synth_segment *sg = calloc((size_t)n, sizeof *sg);
    double *dm = malloc((size_t)n * NS * sizeof *dm), *dv = malloc((size_t)n * NS * sizeof *dv);
    shg_tl_len *len = malloc((size_t)n * sizeof *len);
    *plan = malloc((size_t)2 * n * sizeof **plan);
    *seq = calloc((size_t)2 * n, sizeof **seq);
    *natural = calloc((size_t)2 * n, sizeof **natural);
    shg_status st = SHG_OK;
    if (!sg || !dm || !dv || !len || !*plan || !*seq || !*natural) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto done;
    }
    shg_sy_contexts(m, labels, n, prev0, o, 1, rng, sg, dm, dv);
    for (int k = 0; k < n; k++) {
        /* at speed 1 the frames an untimed request gives the label (its
         * states rounded as hts_engine_API rounds them) */
        const double *q = dm + (size_t)k * NS;
        int dd[NS];
        len[k].natural = o->speed == 1.0 ? shg_dur_default(q, NS, dd)
                                         : (q[0] + q[1] + q[2] + q[3] + q[4]) / o->speed;
        len[k].arrive = (q[0] + q[1]) / o->speed;
    }
    /* a rest's own length, when the model knows rest */
    double rest = 0;
    char ctx[SHG_CONTEXT_MAX];
    if ((shg_model_label_known(m, "rest") ||
         (shg_model_shapes(m) && shg_shapes_find(o->shapes, "rest"))) &&
        !shg_model_context(m, o->shapes, NULL, "rest", NULL, ctx)) {
        const double *mu, *var;
        shg_model_dur_pdf(m, ctx, &mu, &var);
        for (int i = 0; i < NS; i++)
            rest += mu[i] / o->speed;
    }
    st = shg_timeline_plan(labels, n, len, shg_model_fps(m), rest, o->hold_gaps, *plan, nseq, err);
    for (int i = 0; !st && i < *nseq; i++) {
        const shg_tl_seg *p = &(*plan)[i];
        const char *lab = p->kind == SHG_TL_LABEL  ? labels[p->src].label
                          : p->kind == SHG_TL_REST ? "rest"
                          : i > 0                  ? (*seq)[i - 1].label
                                                   : labels[p->src].label;
        snprintf((*seq)[i].label, SHG_LABEL_MAX, "%s", lab);
        (*natural)[i] = p->kind == SHG_TL_LABEL ? len[p->src].natural : 0;
    }
done:
    free(sg);
    free(dm);
    free(dv);
    free(len);
    return st;
}

/* The state durations d of a plan: a stroke splits the label at its hold
 * (the arrival's states before it, the hold's and the release's after);
 * a part shorter than its states keeps the hold, then the states next to
 * it (shg_dur_fit). */
void shg_sy_planned_durations(const shg_tl_seg *plan, int n, const double *dm, const double *dv,
                              int *d)
{
    _Static_assert(NS == 5 && HOLD == 2, "the orders below are the 5-state topology's");
    static const int all[NS] = {2, 1, 3, 0, 4}, arrive[HOLD] = {1, 0}, leave[NS - HOLD] = {0, 1, 2};
    for (int k = 0; k < n; k++) {
        size_t o = (size_t)k * NS;
        int L = plan[k].end - plan[k].first;
        if (plan[k].stroke >= 0) {
            int a = plan[k].stroke - plan[k].first;
            shg_dur_fit(dm + o, dv + o, HOLD, a, arrive, d + o);
            shg_dur_fit(dm + o + HOLD, dv + o + HOLD, NS - HOLD, L - a, leave, d + o + HOLD);
        } else if (plan[k].given || shg_dur_default(dm + o, NS, d + o) != L) {
            shg_dur_fit(dm + o, dv + o, NS, L, all, d + o);
        } /* else an untimed label at its model length: hts_engine_API's rule */
    }
}

/* Drop the states of no frames (a label shorter than its states) from the
 * pdfs in ws and from d: the solver takes states of one frame or more.
 * Returns the states left. */
int shg_sy_drop_empty_states(shg_synth_ws *ws, int S, int *d)
{
    int j = 0;
    size_t row = (size_t)SHG_NWIN * M;
    for (int q = 0; q < S; q++) {
        if (!d[q])
            continue;
        if (j != q) {
            memcpy(ws->mean + (size_t)j * row, ws->mean + (size_t)q * row, row * sizeof *ws->mean);
            memcpy(ws->ivar + (size_t)j * row, ws->ivar + (size_t)q * row, row * sizeof *ws->ivar);
        }
        d[j++] = d[q];
    }
    return j;
}

/* A label shortened below its model length (natural): its hold's middle
 * frame, which the judgement reads; -1 for a label not shortened. */
int shg_sy_short_frame(const shg_synth_segment *g, double natural)
{
    if (!(g->last + 1 - g->first + 0.5 < natural))
        return -1;
    int t = g->first + g->dur[0] + g->dur[1] + (g->dur[HOLD] - 1) / 2;
    return t > g->last ? g->last : t;
}

void shg_sy_judge_short(shg_synth_segment *g, const double *x, const double *hold)
{
    double miss = 0;
    for (int c = 0; c < M; c++)
        miss = fmax(miss, fabs(x[c] - hold[c]));
    g->miss = miss;
    if (miss > SHG_SYNTH_SHORT_DEG)
        g->flags |= SHG_SEG_SHORT;
}

/* SHG_SEG_SHORT: a label shortened below its model length whose hold's
 * middle frame misses the hold's static means (hold: n x 45, taken before
 * the states were dropped) by more than SHG_SYNTH_SHORT_DEG. */
void shg_sy_mark_short(shg_synth_result *r, const double *natural, const double *hold)
{
    for (int k = 0; k < r->nseg; k++) {
        int t = shg_sy_short_frame(&r->seg[k], natural[k]);
        if (t >= 0)
            shg_sy_judge_short(&r->seg[k], r->angles + (size_t)t * M, hold + (size_t)k * M);
    }
}
