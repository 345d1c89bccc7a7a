/* test_timeline.c - timed labels (timeline.h, docs/synthesis.md
 * "Timelines"): the plan's rounding, gaps, strokes and refusals, then
 * syntheses on the protocol's model whose given times land within a frame,
 * whose short labels are said to be short (never stretched), and whose
 * motion keeps the limits and the hand's volume. */
#include <math.h>

#include "check.h"
#include "hand.h"
#include "labels.h"
#include "motion.h"
#include "output.h"
#include "request.h"
#include "rng.h"
#include "synth.h"
#include "timeline.h"
#include "train_util.h"

static shg_model *model;  /* the protocol's (as build/default.shg): it has rest */
static shg_model *norest; /* the first versions' six labels: no rest */
static shg_synth_ws *ws;

static shg_synth_label lab(const char *name, double seconds)
{
    shg_synth_label l = {0};
    snprintf(l.label, sizeof l.label, "%s", name);
    l.seconds = seconds;
    return l;
}

static shg_synth_label at(const char *name, unsigned times, double start, double end, double stroke)
{
    shg_synth_label l = lab(name, 0);
    l.times = times;
    l.start = start;
    l.end = end;
    l.stroke = stroke;
    return l;
}

static void lens(shg_tl_len *len, int n, double natural, double arrive)
{
    for (int i = 0; i < n; i++)
        len[i] = (shg_tl_len){natural, arrive};
}

/* Lengths are rounded once: 20 labels of 0.35 s (10.5 frames) end where
 * 20 x 0.35 s does, each boundary within half a frame; 20 of 0.1 s keep 3
 * frames each. */
static void test_cumulative_rounding(void)
{
    shg_synth_label l[20];
    shg_tl_len len[20];
    shg_tl_seg seg[40];
    int ns = 0;
    shg_err e;
    lens(len, 20, 40, 12);
    for (int i = 0; i < 20; i++)
        l[i] = lab(i % 2 ? "p" : "g", 0.35);
    CHECK(shg_timeline_plan(l, 20, len, 30, 50, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    CHECK(ns == 20, "no gaps: %d segments", ns);
    CHECK(seg[ns - 1].end == 210, "7.00 s asked, %d frames", seg[ns - 1].end);
    for (int i = 0; i < ns; i++)
        CHECK(fabs(seg[i].end - (i + 1) * 10.5) <= 0.5, "label %d ends at frame %d", i, seg[i].end);
    for (int i = 0; i < 20; i++)
        l[i].seconds = 0.1;
    CHECK(shg_timeline_plan(l, 20, len, 30, 50, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    CHECK(seg[ns - 1].end == 60, "2.00 s asked, %d frames", seg[ns - 1].end);
    for (int i = 0; i < ns; i++)
        CHECK(seg[i].end - seg[i].first == 3, "label %d: %d frames", i, seg[i].end - seg[i].first);
}

/* Starts with gaps between them: a gap at the start is rest, one as long
 * as a rest is rest, a shorter one a hold; with hold_gaps every gap holds;
 * without a rest in the model every gap holds. */
static void test_gaps(void)
{
    shg_synth_label l[3] = {at("g", SHG_TIME_START, 1.0, 0, 0), at("p", SHG_TIME_START, 3.5, 0, 0),
                            at("c", SHG_TIME_START, 5.0, 0, 0)};
    shg_tl_len len[3];
    shg_tl_seg seg[6];
    int ns = 0;
    shg_err e;
    lens(len, 3, 30, 10); /* 1 s each; a rest is 1 s (30 frames) */
    CHECK(shg_timeline_plan(l, 3, len, 30, 30, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    /* rest [0,30) g [30,60) rest [60,105) p [105,135) hold [135,150) c */
    CHECK(ns == 6, "%d segments", ns);
    if (ns == 6) {
        CHECK(seg[0].kind == SHG_TL_REST && seg[0].end == 30, "rest before g: kind %d end %d",
              seg[0].kind, seg[0].end);
        CHECK(seg[1].kind == SHG_TL_LABEL && seg[1].first == 30 && seg[1].end == 60, "g [%d,%d)",
              seg[1].first, seg[1].end);
        CHECK(seg[2].kind == SHG_TL_REST && seg[2].end == 105, "1.5 s gap rests: kind %d",
              seg[2].kind);
        CHECK(seg[3].first == 105 && seg[3].src == 1, "p at 3.5 s: frame %d", seg[3].first);
        CHECK(seg[4].kind == SHG_TL_HOLD && seg[4].src == 2, "0.5 s gap holds: kind %d",
              seg[4].kind);
        CHECK(seg[5].first == 150, "c at 5 s: frame %d", seg[5].first);
    }
    CHECK(shg_timeline_plan(l, 3, len, 30, 30, 1, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    int holds = 0;
    for (int i = 0; i < ns; i++)
        holds += seg[i].kind == SHG_TL_HOLD;
    CHECK(ns == 6 && holds == 3, "hold_gaps: %d of %d segments hold", holds, ns);
    CHECK(shg_timeline_plan(l, 3, len, 30, 0, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    holds = 0;
    for (int i = 0; i < ns; i++)
        holds += seg[i].kind == SHG_TL_HOLD;
    CHECK(ns == 6 && holds == 3, "no rest in the model: %d of %d segments hold", holds, ns);
}

/* A stroke: the label starts its model arrival before it; an untimed
 * label before it is cut short; an arrival with no room is shortened; a
 * stroke and an end split the label at the stroke. */
static void test_strokes(void)
{
    shg_tl_len len[3];
    shg_tl_seg seg[6];
    int ns = 0;
    shg_err e;
    lens(len, 3, 60, 12);
    shg_synth_label l[3] = {lab("g", 0), at("p", SHG_TIME_STROKE, 0, 0, 1.5),
                            at("c", SHG_TIME_STROKE | SHG_TIME_END, 0, 3.4, 3.0)};
    CHECK(shg_timeline_plan(l, 3, len, 30, 30, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    CHECK(ns == 3, "no gap: %d segments", ns);
    if (ns == 3) {
        CHECK(seg[0].end == 33, "g (2 s of model) cut at p's start, 45 - 12: %d", seg[0].end);
        CHECK(seg[1].stroke == 45 && seg[1].first == 33, "p: stroke %d, first %d", seg[1].stroke,
              seg[1].first);
        CHECK(seg[2].stroke == 90 && seg[2].end == 102 && seg[2].first == 78,
              "c: first %d stroke %d end %d (p cut at c's arrival)", seg[2].first, seg[2].stroke,
              seg[2].end);
    }
    /* two untimed labels before a stroke: the last one is cut first */
    shg_synth_label q[3] = {lab("g", 0), lab("p", 0), at("ok", SHG_TIME_STROKE, 0, 0, 1.5)};
    CHECK(shg_timeline_plan(q, 3, len, 30, 30, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    CHECK(ns == 3 && seg[0].end == 32 && seg[1].first == 32 && seg[1].end == 33 &&
              seg[2].first == 33 && seg[2].stroke == 45,
          "cascade: g [0,%d) p [%d,%d) ok from %d, stroke %d", seg[0].end, seg[1].first,
          seg[1].end, seg[2].first, seg[2].stroke);
    /* no room: the stroke of a label right after a fixed one */
    shg_synth_label m[2] = {lab("g", 1.0), at("p", SHG_TIME_STROKE, 0, 0, 1.1)};
    CHECK(shg_timeline_plan(m, 2, len, 30, 30, 0, seg, &ns, &e) == SHG_OK, "%s", e.msg);
    CHECK(ns == 2 && seg[1].first == 30 && seg[1].stroke == 33,
          "arrival shortened: [%d, stroke %d]", seg[1].first, seg[1].stroke);
}

/* Times that contradict each other are refused, naming the labels. */
static void test_refusals(void)
{
    shg_tl_len len[2];
    shg_tl_seg seg[4];
    int ns = 0;
    shg_err e;
    lens(len, 2, 30, 10);
    struct {
        shg_synth_label a, b;
        const char *says;
    } bad[] = {
        {lab("g", 2.0), at("p", SHG_TIME_START, 1.0, 0, 0), "labels[1] 'p' starts at 1 s"},
        {lab("g", 2.0), at("p", SHG_TIME_STROKE, 0, 0, 1.0), "labels[1] 'p' has its stroke at 1 s"},
        {lab("g", 0), at("p", SHG_TIME_START | SHG_TIME_END, 2.0, 1.5, 0), "labels[1] 'p' ends"},
        {lab("g", 0), at("p", SHG_TIME_START | SHG_TIME_STROKE, 2.0, 0, 1.5), "before its start"},
        {at("g", SHG_TIME_END, 0, 3, 0), lab("p", 0), "both an end and a duration"},
    };
    bad[4].a.seconds = 1;
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        shg_synth_label l[2] = {bad[i].a, bad[i].b};
        shg_err_clear(&e);
        shg_status st = shg_timeline_plan(l, 2, len, 30, 30, 0, seg, &ns, &e);
        CHECK(st == SHG_EINVAL && strstr(e.msg, bad[i].says), "case %zu: %d '%s'", i, st, e.msg);
    }
    shg_synth_label far[1] = {at("g", SHG_TIME_START, 1e9, 0, 0)};
    CHECK(shg_timeline_plan(far, 1, len, 30, 30, 0, seg, &ns, &e) == SHG_ELIMIT, "1e9 s: %s",
          e.msg);
}

static void setup(void)
{
    shg_err e = {0};
    CHECK(shg_synth_ws_new(&ws) == SHG_OK, "workspace");
    model = util_train_protocol(&e);
    CHECK(model != NULL, "the protocol's model: %s", e.msg);
    norest = util_train_default(NULL);
    CHECK(norest != NULL, "the six labels' model");
}

/* Every frame within the joint limits and no interpenetration. */
static void check_motion(const shg_synth_result *r, const char *what)
{
    int outside = 0;
    for (int t = 0; t < r->nframes; t++) {
        const double *x = r->angles + (size_t)t * SHG_NCHAN;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double lo, hi;
            shg_channel_limits(c, &lo, &hi);
            outside += !(x[c] >= lo - 1e-6 && x[c] <= hi + 1e-6);
        }
    }
    shg_contact_stats cs;
    shg_contact_stats_of(r->angles, r->nframes, &cs);
    CHECK(outside == 0 && cs.pen_frames == 0,
          "%s: %d angles outside the limits, %ld frames penetrate (%.3f mm)", what, outside,
          cs.pen_frames, cs.depth_max);
}

/* 20 labels at random times (starts, ends, strokes, lengths, gaps between
 * them): each given time lands within a frame, the total within a frame. */
static void test_timed_synthesis(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    static const char *const names[] = {"g", "p", "c", "1", "point", "ok", "rest", "3"};
    shg_rng rng;
    shg_rng_seed(&rng, 7);
    for (int round = 0; round < 4; round++) {
        shg_synth_label l[20];
        double t = 0.3 * round;
        for (int k = 0; k < 20; k++) {
            const char *nm = names[(k * 5 + round) % 8];
            double len = 0.4 + 0.8 * shg_rng_uniform(&rng),
                   gap = round == 3 ? 0 : 0.6 * shg_rng_uniform(&rng);
            switch ((k + round) % 4) {
            case 0:
                l[k] = at(nm, SHG_TIME_START | SHG_TIME_END, t + gap, t + gap + len, 0);
                break;
            case 1:
                l[k] = at(nm, SHG_TIME_STROKE, 0, 0, t + gap + 0.4);
                break;
            case 2:
                l[k] = at(nm, SHG_TIME_START, t + gap, 0, 0);
                l[k].seconds = len;
                break;
            default:
                l[k] =
                    at(nm, SHG_TIME_STROKE | SHG_TIME_END, 0, t + gap + 0.3 + len, t + gap + 0.3);
            }
            t = (l[k].times & SHG_TIME_END) ? l[k].end
                : l[k].seconds > 0          ? l[k].start + l[k].seconds
                                            : l[k].stroke + 0.6;
        }
        /* the stroke-only labels end by the model: give the next a start */
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        o.hold_gaps = round == 2;
        shg_synth_result *r = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_synthesize(model, l, 20, &o, ws, &r, &e) == SHG_OK, "round %d: %s", round, e.msg);
        if (!r)
            continue;
        double fps = r->fps;
        int landed = 0, given = 0;
        for (int s = 0; s < r->nseg; s++) {
            const shg_synth_segment *g = &r->seg[s];
            if (g->flags & (SHG_SEG_REST | SHG_SEG_HOLD))
                continue;
            const shg_synth_label *q = &l[g->src];
            CHECK(!strcmp(g->label, q->label) && (g->flags & SHG_SEG_GIVEN),
                  "segment %d is labels[%d]", s, g->src);
            int stroke = g->first + g->dur[0] + g->dur[1];
            if (q->times & SHG_TIME_START)
                given++, landed += fabs(g->first - q->start * fps) <= 1.0;
            if (q->times & SHG_TIME_END)
                given++, landed += fabs(g->last + 1 - q->end * fps) <= 1.0;
            if (q->times & SHG_TIME_STROKE)
                given++, landed += fabs(stroke - q->stroke * fps) <= 1.0;
            if (q->seconds > 0)
                given++, landed += abs(g->last + 1 - g->first - (int)lround(q->seconds * fps)) <= 1;
        }
        CHECK(given >= 20 && landed == given, "round %d: %d of %d given times within a frame",
              round, landed, given);
        check_motion(r, "timed labels");
        shg_synth_result_free(r);
    }
}

/* 20 labels of 0.5 s: 10.00 s, all reach g and p; of 0.35 s: 7.00 s (the
 * fist is missed by about 14 degrees, and said so); of 0.1 s: 2.00 s, each
 * 3 frames, and they are said to be short in the answer's warnings. */
static void test_short_labels(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    shg_synth_label l[20];
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    static const double lens_s[3] = {0.5, 0.35, 0.1};
    static const int frames[3] = {300, 210, 60};
    for (int pass = 0; pass < 3; pass++) {
        double len = lens_s[pass];
        for (int k = 0; k < 20; k++)
            l[k] = lab(k % 2 ? "p" : "g", len);
        shg_synth_result *r = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_synthesize(model, l, 20, &o, ws, &r, &e) == SHG_OK, "%s", e.msg);
        if (!r)
            continue;
        CHECK(r->nframes == frames[pass], "20 x %g s: %d frames", len, r->nframes);
        int shorts = 0, three = 0;
        double worst = 0;
        for (int s = 0; s < r->nseg; s++) {
            shorts += !!(r->seg[s].flags & SHG_SEG_SHORT);
            three += r->seg[s].last + 1 - r->seg[s].first == 3;
            worst = fmax(worst, r->seg[s].miss);
        }
        char *w = shg_result_warnings(r, NULL);
        if (pass == 2) {
            CHECK(three == 20, "%d of 20 labels of 0.1 s keep 3 frames", three);
            CHECK(shorts >= 18, "%d of 20 labels of 0.1 s are too short to reach g or p", shorts);
            CHECK(w && strstr(w, "labels[1] 'p' lasts 0.100 s (3 frames), too short"),
                  "the warning names the label: %s", w ? w : "none");
        } else if (pass == 1) {
            CHECK(shorts >= 1 && w && worst < 20, "0.35 s misses the fist (by %.1f deg): %d short",
                  worst, shorts);
        } else {
            CHECK(shorts == 0 && !w && worst <= SHG_SYNTH_SHORT_DEG,
                  "0.5 s reaches g and p: %d short (worst %.1f deg)", shorts, worst);
        }
        free(w);
        check_motion(r, "short labels");
        shg_synth_result_free(r);
    }
}

/* A stroke time on the protocol's model: the hold of p begins on it; a
 * model without rest holds the gaps; untimed requests keep hts_engine's
 * rule (the oracle tests check them). */
static void test_strokes_synthesis(void)
{
    CHECK_NEED(model && norest && ws, "the models (setup)");
    shg_synth_label l[3] = {lab("g", 0), at("p", SHG_TIME_STROKE, 0, 0, 3.0),
                            at("c", SHG_TIME_START, 6.0, 0, 0)};
    const shg_model *ms[2] = {model, norest};
    for (int i = 0; i < 2; i++) {
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        shg_synth_result *r = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_synthesize(ms[i], l, 3, &o, ws, &r, &e) == SHG_OK, "%s", e.msg);
        if (!r)
            continue;
        int found = 0, gap = 0;
        for (int s = 0; s < r->nseg; s++) {
            const shg_synth_segment *g = &r->seg[s];
            if (!strcmp(g->label, "p") && !(g->flags & (SHG_SEG_REST | SHG_SEG_HOLD)))
                found = g->first + g->dur[0] + g->dur[1] == 90;
            if (!strcmp(g->label, "c") && !(g->flags & (SHG_SEG_REST | SHG_SEG_HOLD)))
                CHECK(g->first == 180, "c starts at frame %d", g->first);
            gap |= g->flags & (SHG_SEG_REST | SHG_SEG_HOLD);
        }
        CHECK(found, "%s: p's hold begins at 3.0 s (frame 90)", i ? "six labels" : "protocol");
        CHECK(gap == (i ? SHG_SEG_HOLD : SHG_SEG_REST) || (!i && gap),
              "%s: the gap before c is %s (flags %u)", i ? "six labels" : "protocol",
              i ? "held" : "rest or held", gap);
        check_motion(r, "strokes");
        shg_synth_result_free(r);
    }
}

int main(void)
{
    static const check_test tests[] = {T(test_cumulative_rounding),
                                       T(test_gaps),
                                       T(test_strokes),
                                       T(test_refusals),
                                       FIXTURE(setup),
                                       T(test_timed_synthesis),
                                       T(test_short_labels),
                                       T(test_strokes_synthesis)};
    int rc = check_run("timeline", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_model_free(norest);
    shg_synth_ws_free(ws);
    return rc;
}
