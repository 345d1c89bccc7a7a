/* timeline.c - a request's times to frames (timeline.h). */
#include "timeline.h"

#include <math.h>
#include <stdlib.h>

int shg_timeline_timed(const shg_synth_label *lab, int n)
{
    for (int k = 0; k < n; k++)
        if (lab[k].times || lab[k].seconds > 0)
            return 1;
    return 0;
}

/* a segment before rounding: a label's end may still move */
typedef struct {
    int kind, src, given;
    int flex;   /* its end was not given: it may be cut short */
    int anchor; /* its start or stroke was given: nothing before it moves */
    double s, e, stroke; /* frames; stroke < 0: none */
} pending;

/* Round each segment's end onto the frames after the one before (at
 * least one frame). */
static void emit_all(const pending *p, int ns, shg_tl_seg *out)
{
    int F = 0;
    for (int i = 0; i < ns; i++) {
        shg_tl_seg *o = &out[i];
        o->kind = p[i].kind;
        o->src = p[i].src;
        o->given = p[i].given;
        o->first = F;
        long e = lround(p[i].e);
        o->end = e > F ? (int)e : F + 1;
        o->stroke = -1;
        if (p[i].stroke >= 0) {
            long k = lround(p[i].stroke);
            o->stroke = k < o->first ? o->first : k >= o->end ? o->end - 1 : (int)k;
        }
        F = o->end;
    }
}

/* The untimed labels at the end of p (back to the last one with a start
 * or a stroke, or to anything else): the first of them, or ns. */
static int cuttable_from(const pending *p, int ns)
{
    int j = ns;
    while (j > 0 && p[j - 1].kind == SHG_TL_LABEL && p[j - 1].flex) {
        j--;
        if (p[j].anchor)
            break;
    }
    return j;
}

/* The frames segment i keeps at least: one, or up to just after its stroke. */
static double min_len(const pending *q)
{
    return q->stroke >= 0 ? fmax(1.0, q->stroke + 1 - q->s) : 1.0;
}

/* The earliest the segments can end, cutting those cuttable. */
static double earliest_end(const pending *p, int ns)
{
    int j = cuttable_from(p, ns);
    if (j == ns)
        return ns ? p[ns - 1].e : 0;
    double t = p[j].s;
    for (int i = j; i < ns; i++)
        t += min_len(&p[i]);
    return t;
}

/* End the segments at s (>= earliest_end): the cuttable ones shrink, the
 * last one first, each keeping its least; then laid end to end again. */
static void cut_to(pending *p, int ns, double s)
{
    int j = cuttable_from(p, ns);
    double over = p[ns - 1].e - s;
    for (int i = ns - 1; i >= j && over > 0; i--) {
        double give = fmin(over, p[i].e - p[i].s - min_len(&p[i]));
        if (give > 0) {
            p[i].e -= give;
            over -= give;
        }
    }
    for (int i = j + 1; i < ns; i++) { /* end to end */
        double len = p[i].e - p[i].s;
        p[i].s = p[i - 1].e;
        p[i].e = p[i].s + len;
    }
}

shg_status shg_timeline_plan(const shg_synth_label *lab, int n, const shg_tl_len *len, double fps,
                             double rest, int hold_gaps, shg_tl_seg *out, int *nout, shg_err *err)
{
    *nout = 0;
    pending *p = malloc((size_t)(2 * n > 0 ? 2 * n : 1) * sizeof *p);
    if (!p)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    int ns = 0;
    shg_status st = SHG_OK;
    double t = 0; /* where the label before ends, in frames */
    for (int k = 0; k < n; k++) {
        const shg_synth_label *l = &lab[k];
        int hs = !!(l->times & SHG_TIME_START), he = !!(l->times & SHG_TIME_END);
        int hk = !!(l->times & SHG_TIME_STROKE), hd = l->seconds > 0;
        double S = l->start * fps, E = l->end * fps, K = l->stroke * fps;
        double nat = fmax(1.0, len[k].natural), arr = fmin(fmax(0.0, len[k].arrive), nat - 1);
        if ((hs && !(S <= SHG_TL_MAX_FRAMES)) || (he && !(E <= SHG_TL_MAX_FRAMES)) ||
            (hk && !(K <= SHG_TL_MAX_FRAMES)) || (hd && !(l->seconds * fps <= SHG_TL_MAX_FRAMES)) ||
            !(nat <= SHG_TL_MAX_FRAMES) || !(t <= SHG_TL_MAX_FRAMES)) {
            st = shg_errf(err, SHG_ELIMIT, "labels[%d] '%s' lies beyond %.0f frames", k, l->label,
                          SHG_TL_MAX_FRAMES);
            goto done;
        }
        if ((hs && S < 0) || (he && E < 0) || (hk && K < 0)) {
            st = shg_errf(err, SHG_EINVAL, "labels[%d] '%s' has a negative time", k, l->label);
            goto done;
        }
        if (he && hd) {
            st = shg_errf(err, SHG_EINVAL,
                          "labels[%d] '%s' has both an end and a duration; give one of them", k,
                          l->label);
            goto done;
        }
        if (hs && hk && l->stroke < l->start) {
            st = shg_errf(err, SHG_EINVAL,
                          "labels[%d] '%s': its stroke (%g s) is before its start (%g s)", k,
                          l->label, l->stroke, l->start);
            goto done;
        }
        double s = hs ? S : hk ? K - arr : t;
        if ((hs || hk) && s < t - 0.5) {
            /* earlier than the labels before end: cut those whose end was
             * not given (back to the last anchored one; each keeps a
             * frame), else shorten this one's arrival (a stroke), else
             * the times contradict */
            double floor_ = fmin(t, earliest_end(p, ns));
            if (hs && S < floor_ - 0.5) {
                st = shg_errf(err, SHG_EINVAL,
                              "labels[%d] '%s' starts at %g s, before labels[%d] '%s' can end "
                              "(%.3f s); move it later or shorten the labels before",
                              k, l->label, l->start, k - 1, lab[k - 1].label, floor_ / fps);
                goto done;
            }
            if (!hs) {
                s = fmax(s, floor_);
                if (K < s - 0.5) {
                    st = shg_errf(err, SHG_EINVAL,
                                  "labels[%d] '%s' has its stroke at %g s, before labels[%d] "
                                  "'%s' can end (%.3f s); move it later or shorten the labels "
                                  "before",
                                  k, l->label, l->stroke, k - 1, lab[k - 1].label, floor_ / fps);
                    goto done;
                }
            }
            if (s < t)
                cut_to(p, ns, s);
            t = ns ? p[ns - 1].e : 0;
            s = fmax(s, t);
        }
        if (s > t + 0.5) {
            /* a gap: rest, or a hold of the shape before (of this one,
             * before the first) */
            int relax = !hold_gaps && rest > 0 && (!ns || s - t >= rest);
            p[ns++] = (pending){.kind = relax ? SHG_TL_REST : SHG_TL_HOLD,
                                .src = k,
                                .s = t,
                                .e = s,
                                .stroke = -1};
            t = s;
        }
        s = t;
        double e;
        if (he) {
            e = E;
            if (E < s + 0.5 || (hk && l->end <= l->stroke)) {
                st = shg_errf(err, SHG_EINVAL,
                              "labels[%d] '%s' ends at %g s, not after its %s (%.3f s)", k,
                              l->label, l->end, hk ? "stroke" : "start",
                              (hk ? fmax(K, s) : s) / fps);
                goto done;
            }
        } else if (hd) {
            e = s + l->seconds * fps;
        } else if (hk) {
            e = fmax(K, s) + (nat - arr);
        } else {
            e = s + nat;
        }
        p[ns++] = (pending){.kind = SHG_TL_LABEL,
                            .src = k,
                            .given = hs || he || hk || hd,
                            .flex = !(he || hd),
                            .anchor = hs || hk,
                            .s = s,
                            .e = e,
                            .stroke = hk ? fmax(K, s) : -1};
        t = e;
    }
    emit_all(p, ns, out);
    *nout = ns;
done:
    free(p);
    return st;
}
