/* timeline.c - a request's times to frames (timeline.h). */
#include "timeline.h"

#include <math.h>

int shg_timeline_timed(const shg_synth_label *lab, int n)
{
    for (int k = 0; k < n; k++)
        if (lab[k].times || lab[k].seconds > 0)
            return 1;
    return 0;
}

/* a segment not yet emitted: the previous label's end may still move */
typedef struct {
    int kind, src, given, flex;
    double s, e, stroke; /* frames; stroke < 0: none */
} pending;

/* Round [.., p->e) onto the frames after *F (at least one frame). */
static void emit(const pending *p, int *F, shg_tl_seg *out, int *ns)
{
    shg_tl_seg *o = &out[(*ns)++];
    o->kind = p->kind;
    o->src = p->src;
    o->given = p->given;
    o->first = *F;
    long e = lround(p->e);
    o->end = e > *F ? (int)e : *F + 1;
    o->stroke = -1;
    if (p->stroke >= 0) {
        long k = lround(p->stroke);
        o->stroke = k < o->first ? o->first : k >= o->end ? o->end - 1 : (int)k;
    }
    *F = o->end;
}

shg_status shg_timeline_plan(const shg_synth_label *lab, int n, const shg_tl_len *len, double fps,
                             double rest, int hold_gaps, shg_tl_seg *out, int *nout, shg_err *err)
{
    *nout = 0;
    int F = 0, ns = 0, have = 0;
    pending prev = {0};
    double t = 0; /* where the label before ends, in frames */
    for (int k = 0; k < n; k++) {
        const shg_synth_label *l = &lab[k];
        int hs = !!(l->times & SHG_TIME_START), he = !!(l->times & SHG_TIME_END);
        int hk = !!(l->times & SHG_TIME_STROKE), hd = l->seconds > 0;
        double S = l->start * fps, E = l->end * fps, K = l->stroke * fps;
        double nat = fmax(1.0, len[k].natural), arr = fmin(fmax(0.0, len[k].arrive), nat - 1);
        if ((hs && !(S <= SHG_TL_MAX_FRAMES)) || (he && !(E <= SHG_TL_MAX_FRAMES)) ||
            (hk && !(K <= SHG_TL_MAX_FRAMES)) || (hd && !(l->seconds * fps <= SHG_TL_MAX_FRAMES)) ||
            !(nat <= SHG_TL_MAX_FRAMES) || !(t <= SHG_TL_MAX_FRAMES))
            return shg_errf(err, SHG_ELIMIT, "labels[%d] '%s' lies beyond %.0f frames", k, l->label,
                            SHG_TL_MAX_FRAMES);
        if ((hs && S < 0) || (he && E < 0) || (hk && K < 0))
            return shg_errf(err, SHG_EINVAL, "labels[%d] '%s' has a negative time", k, l->label);
        if (he && hd)
            return shg_errf(err, SHG_EINVAL,
                            "labels[%d] '%s' has both an end and a duration; give one of them", k,
                            l->label);
        if (hs && hk && l->stroke < l->start)
            return shg_errf(err, SHG_EINVAL,
                            "labels[%d] '%s': its stroke (%g s) is before its start (%g s)", k,
                            l->label, l->stroke, l->start);
        double s = hs ? S : hk ? K - arr : t;
        if ((hs || hk) && s < t - 0.5) {
            /* earlier than the label before ends: cut that one short if
             * its end was not given (it keeps a frame), else shorten this
             * one's arrival (a stroke), else the times contradict */
            double floor_ = t;
            if (have && prev.flex && prev.kind == SHG_TL_LABEL)
                floor_ = fmin(t, fmax(prev.s + 1, s));
            if (hs && S < floor_ - 0.5)
                return shg_errf(err, SHG_EINVAL,
                                "labels[%d] '%s' starts at %g s, before labels[%d] '%s' can end "
                                "(%.3f s); move it later or shorten the label before",
                                k, l->label, l->start, k - 1, lab[k - 1].label, floor_ / fps);
            if (!hs) {
                s = fmax(s, floor_);
                if (K < s - 0.5)
                    return shg_errf(err, SHG_EINVAL,
                                    "labels[%d] '%s' has its stroke at %g s, before labels[%d] "
                                    "'%s' can end (%.3f s); move it later or shorten the label "
                                    "before",
                                    k, l->label, l->stroke, k - 1, lab[k - 1].label, floor_ / fps);
            }
            if (have && s < prev.e)
                prev.e = s;
            t = s;
        }
        if (s > t + 0.5) {
            /* a gap: rest, or a hold of the shape before (of this one,
             * before the first) */
            if (have)
                emit(&prev, &F, out, &ns);
            int relax = !hold_gaps && rest > 0 && (!have || s - t >= rest);
            prev = (pending){
                .kind = relax ? SHG_TL_REST : SHG_TL_HOLD, .src = k, .s = t, .e = s, .stroke = -1};
            have = 1;
            t = s;
        }
        s = t;
        double e;
        if (he) {
            e = E;
            if (E < s + 0.5 || (hk && l->end <= l->stroke))
                return shg_errf(
                    err, SHG_EINVAL, "labels[%d] '%s' ends at %g s, not after its %s (%.3f s)", k,
                    l->label, l->end, hk ? "stroke" : "start", (hk ? fmax(K, s) : s) / fps);
        } else if (hd) {
            e = s + l->seconds * fps;
        } else if (hk) {
            e = fmax(K, s) + (nat - arr);
        } else {
            e = s + nat;
        }
        if (have)
            emit(&prev, &F, out, &ns);
        prev = (pending){.kind = SHG_TL_LABEL,
                         .src = k,
                         .given = hs || he || hk || hd,
                         .flex = !(he || hd),
                         .s = s,
                         .e = e,
                         .stroke = hk ? fmax(K, s) : -1};
        have = 1;
        t = e;
    }
    if (have)
        emit(&prev, &F, out, &ns);
    *nout = ns;
    return SHG_OK;
}
