/* synth.c - from labels to angles (see synth.h): the stages of
 * synth_stages.c over a whole request. */
#include "synth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pinch.h"
#include "rng.h"
#include "shapes.h"
#include "synth_impl.h"
#include "timeline.h"

void shg_synth_default_opts(shg_synth_opts *o)
{
    memset(o, 0, sizeof *o);
    o->speed = 1.0;
    o->gv_weight = 1.0;
    o->mode = SHG_SYNTH_MLPG;
    o->posture_hold = 1;
    o->hold_edges = 1;
}

void shg_synth_result_free(shg_synth_result *r)
{
    if (!r)
        return;
    free(r->seg);
    free(r->angles);
    free(r->pdf);
    free(r);
}

void shg_synth_continue_from(shg_synth_opts *o, const double *frames, int T, double fps)
{
    const double *last = frames + (size_t)(T - 1) * M;
    memcpy(o->start_pose, last, sizeof o->start_pose);
    o->has_start_pose = 1;
    o->has_start_velocity = T > 1;
    for (int c = 0; c < M && T > 1; c++)
        o->start_velocity[c] = (last[c] - last[c - M]) * fps;
}

void shg_sy_drop_lead(shg_synth_result *r)
{
    if (r->nframes < 1)
        return;
    r->nframes--;
    if (r->angles)
        memmove(r->angles, r->angles + M, (size_t)r->nframes * M * sizeof *r->angles);
    if (r->pdf)
        memmove(r->pdf, r->pdf + 2 * SHG_NWIN * M,
                (size_t)r->nframes * 2 * SHG_NWIN * M * sizeof *r->pdf);
    for (int k = 0; k < r->nseg; k++) {
        shg_synth_segment *g = &r->seg[k];
        if (k == 0) {
            for (int i = 0; i < NS; i++)
                if (g->dur[i] > 0) { /* the first state that has frames held it */
                    g->dur[i]--;
                    break;
                }
        } else {
            g->first--;
        }
        g->last--;
    }
}

void shg_sy_prep_free(shg_sy_prep *p)
{
    shg_synth_result_free(p->r);
    free(p->seq);
    free(p->plan);
    free(p->natural);
    free(p->dm);
    free(p->dv);
    free(p->d);
    memset(p, 0, sizeof *p);
}

shg_status shg_sy_prepare(const shg_model *m, const shg_synth_label *labels, int n,
                          const shg_synth_opts *o, shg_sy_prep *p, shg_err *err)
{
    memset(p, 0, sizeof *p);
    shg_status st = shg_sy_check_opts(n, o, err);
    if (st)
        return st;
    shg_rng_seed(&p->rng, o->seed);
    /* a start pose: the label the hand is coming from is the one whose
     * hold it is nearest (so the first label arrives by its trained
     * transition) */
    if (o->has_start_pose && o->mode == SHG_SYNTH_MLPG)
        shg_sy_nearest_hold(m, o->start_pose, p->prev0);
    for (int k = 0; k < n; k++)
        if (!shg_model_label_known(m, labels[k].label) &&
            !(shg_model_shapes(m) && shg_shapes_find(o->shapes, labels[k].label)))
            return shg_errf(err, SHG_ENOTFOUND,
                            "labels[%d] '%s' is not known to this model; known labels: %s", k,
                            labels[k].label, shg_model_labels_text(m));
    /* a timed request: its plan, and the labels synthesised with its gaps */
    p->r = calloc(1, sizeof *p->r);
    if (!p->r)
        goto nomem;
    if (shg_timeline_timed(labels, n)) {
        int nseq = 0;
        st = shg_sy_timeline(m, labels, n, p->prev0, o, &p->rng, &p->seq, &p->plan, &p->natural,
                             &nseq, err);
        if (st)
            goto fail;
        labels = p->seq;
        n = nseq;
    }
    p->labels = labels;
    p->n = n;
    p->dm = malloc((size_t)n * NS * sizeof *p->dm);
    p->dv = malloc((size_t)n * NS * sizeof *p->dv);
    p->d = malloc((size_t)n * NS * sizeof *p->d);
    if (!p->dm || !p->dv || !p->d)
        goto nomem;
    shg_synth_result *r = p->r;
    r->fps = shg_model_fps(m);
    r->nseg = n;
    r->seg = calloc((size_t)n, sizeof *r->seg);
    if (!r->seg)
        goto nomem;
    /* 1-2. contexts and durations (a plan's lengths drawn already) */
    const shg_tl_seg *plan = p->plan;
    int *d = p->d;
    shg_sy_contexts(m, labels, n, p->prev0, o, !plan, &p->rng, r->seg, p->dm, p->dv);
    if (plan)
        shg_sy_planned_durations(plan, n, p->dm, p->dv, d);
    else
        shg_sy_durations(labels, n, o->speed, r->fps, p->dm, p->dv, d);
    /* a start pose is the frame the client played last: held as a hidden
     * frame 0 of the solve, not sent again */
    p->lead = o->has_start_pose && o->mode == SHG_SYNTH_MLPG;
    d[0] += p->lead;
    long T = 0;
    for (int k = 0; k < n; k++) {
        r->seg[k].src = plan ? plan[k].src : k;
        if (plan)
            r->seg[k].flags = (plan[k].kind == SHG_TL_REST   ? SHG_SEG_REST
                               : plan[k].kind == SHG_TL_HOLD ? SHG_SEG_HOLD
                                                             : 0) |
                              (plan[k].given ? SHG_SEG_GIVEN : 0);
        r->seg[k].first = (int)T;
        for (int i = 0; i < NS; i++) {
            r->seg[k].dur[i] = d[k * NS + i];
            T += d[k * NS + i];
        }
        r->seg[k].last = (int)T - 1;
        if (T > 100000000L) {
            st = shg_errf(err, SHG_ELIMIT, "the request is too long");
            goto fail;
        }
    }
    if (o->max_frames > 0 && T > o->max_frames) {
        st = shg_errf(err, SHG_ELIMIT,
                      "the request would generate %ld frames (%.1f s), over the limit of %d "
                      "frames",
                      T, T / r->fps, o->max_frames);
        goto fail;
    }
    r->nframes = (int)T;
    return SHG_OK;
nomem:
    st = shg_errf(err, SHG_ENOMEM, "out of memory");
fail:
    shg_sy_prep_free(p);
    return st;
}

shg_status shg_synthesize(const shg_model *m, const shg_synth_label *labels, int n,
                          const shg_synth_opts *o, shg_synth_ws *ws, shg_synth_result **out,
                          shg_err *err)
{
    *out = NULL;
    shg_sy_prep p;
    shg_status st = shg_sy_prepare(m, labels, n, o, &p, err);
    if (st)
        return st;
    double *hold = NULL;
    shg_synth_result *r = p.r;
    int *d = p.d;
    long T = r->nframes;
    n = p.n;
    labels = p.labels;
    r->angles = malloc((size_t)T * M * sizeof *r->angles);
    int S = n * NS;
    if (!r->angles || !shg_sy_reserve(ws, (size_t)S))
        goto nomem;
    /* 3. per-state pdfs, then what this project adds to the paper's */
    const shg_windows *win = shg_model_windows(m);
    shg_sy_state_pdfs(m, r->seg, 0, n - 1, ws);
    if (o->mode == SHG_SYNTH_MLPG && o->variation > 0)
        shg_sy_vary_poses(n, o->variation, &p.rng, ws);
    if (o->mode == SHG_SYNTH_MLPG)
        shg_sy_hold_postures(m, labels, n, 0, n - 1, p.prev0, o, ws);
    if (o->keep_pdf) {
        r->pdf = malloc((size_t)T * 2 * SHG_NWIN * M * sizeof *r->pdf);
        if (!r->pdf)
            goto nomem;
        shg_sy_frame_pdfs(win, S, d, T, ws, r->pdf);
    }
    if (p.plan) { /* the holds' targets, then the states of no frames go */
        hold = malloc((size_t)n * M * sizeof *hold);
        if (!hold)
            goto nomem;
        for (int k = 0; k < n; k++)
            memcpy(hold + (size_t)k * M, st_mean(ws, k * NS + HOLD, 0), M * sizeof *hold);
        if (o->mode == SHG_SYNTH_MLPG || o->mode == SHG_SYNTH_PAPER)
            S = shg_sy_drop_empty_states(ws, S, d);
    }
    /* 4. generation */
    switch (o->mode) {
    case SHG_SYNTH_MEANS:
        shg_sy_gen_means(S, d, ws, r->angles);
        break;
    case SHG_SYNTH_KEYPOSE:
        shg_sy_gen_keypose(r, T, ws, r->angles);
        break;
    case SHG_SYNTH_PAPER:
        st = shg_sy_gen_paper(m, win, S, d, o, ws, r->angles, err);
        break;
    default:
        st = shg_sy_generate(m, win, S, d, T, r->fps, o, ws, &p.rng, r->angles, err);
        /* a thumb that pinches touches the index in its hold (pinch.h) */
        if (!st && !o->allow_penetration)
            shg_pinch_hold_result(m, o->shapes, r);
        break;
    }
    if (st)
        goto fail;
    if (p.plan)
        shg_sy_mark_short(r, p.natural, hold);
    if (p.lead)
        shg_sy_drop_lead(r);
    p.r = NULL; /* the caller's */
    goto done;
nomem:
    st = shg_errf(err, SHG_ENOMEM, "out of memory");
fail:
    r = NULL;
done:
    shg_sy_prep_free(&p);
    free(hold);
    *out = r;
    return st;
}
