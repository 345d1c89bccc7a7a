/* test_stream.c - streamed synthesis (synth.h shg_synth_stream_*,
 * docs/synthesis.md "Streaming"): on the protocol's model, streamed frames
 * against the whole request's (the trajectory and the limits within
 * SHG_STREAM_TOLERANCE; with the contact check the hand's volume kept and
 * no stop at a chunk's join), the same frames every time, the same plan
 * and warnings as the whole request; the stream formats' parts. */
#include <jansson.h>
#include <math.h>

#include "check.h"
#include "hand.h"
#include "labels.h"
#include "motion.h"
#include "output.h"
#include "rng.h"
#include "synth.h"
#include "train_util.h"

static shg_model *model;
static shg_synth_ws *ws;

static void setup(void)
{
    shg_err e = {0};
    CHECK(shg_synth_ws_new(&ws) == SHG_OK, "workspace");
    model = util_train_protocol(&e);
    CHECK(model != NULL, "the protocol's model: %s", e.msg);
}

static shg_synth_label *random_labels(int n, uint64_t seed, int timed)
{
    static const char *const L[] = {"g", "c", "p", "1", "3", "4", "point", "ok", "rest", "v"};
    shg_rng rng;
    shg_rng_seed(&rng, seed);
    shg_synth_label *l = calloc((size_t)n, sizeof *l);
    double t = 0.5;
    for (int i = 0; l && i < n; i++) {
        snprintf(l[i].label, sizeof l[i].label, "%s", L[shg_rng_int(&rng, 10)]);
        if (timed && i % 3 == 0) { /* a stroke every third label, some short ones */
            l[i].times = SHG_TIME_STROKE;
            l[i].stroke = t;
            l[i].seconds = i % 9 == 0 ? 0.2 : 0;
        }
        t += 1.2;
    }
    return l;
}

/* Stream to the end into one array (nframes x 45, new); chunk sizes
 * checked. */
static double *stream_all(const shg_synth_label *l, int n, const shg_synth_opts *o,
                          shg_synth_result *plan_copy, shg_err *e)
{
    shg_synth_stream *s = NULL;
    if (shg_synth_stream_open(model, l, n, o, 0, 0, &s, e))
        return NULL;
    const shg_synth_result *p = shg_synth_stream_plan(s);
    double *all = malloc((size_t)p->nframes * SHG_NCHAN * sizeof *all);
    long at = 0;
    int got = 0, bad_chunk = 0;
    do {
        const double *x;
        if (shg_synth_stream_next(s, &x, &got, e)) {
            free(all);
            shg_synth_stream_free(s);
            return NULL;
        }
        bad_chunk += got > SHG_STREAM_CHUNK || at + got > p->nframes;
        if (got > 0 && at + got <= p->nframes)
            memcpy(all + at * SHG_NCHAN, x, (size_t)got * SHG_NCHAN * sizeof *all);
        at += got;
    } while (got > 0);
    CHECK(bad_chunk == 0 && at == p->nframes, "chunks of at most %d frames cover %d: %ld",
          SHG_STREAM_CHUNK, p->nframes, at);
    if (plan_copy) { /* the segments after the stream (warnings known) */
        plan_copy->nseg = p->nseg;
        plan_copy->nframes = p->nframes;
        plan_copy->fps = p->fps;
        plan_copy->seg = malloc((size_t)p->nseg * sizeof *p->seg);
        memcpy(plan_copy->seg, p->seg, (size_t)p->nseg * sizeof *p->seg);
    }
    shg_synth_stream_free(s);
    return all;
}

static double largest_difference(const double *a, const double *b, long T)
{
    double d = 0;
    for (long i = 0; i < T * SHG_NCHAN; i++)
        d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

/* The trajectory and the limits: every streamed frame within
 * SHG_STREAM_TOLERANCE of the whole request's, untimed and timed. */
static void test_plain_equals_whole(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    for (int timed = 0; timed < 2; timed++) {
        shg_synth_label *l = random_labels(300, 11 + (uint64_t)timed, timed);
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        o.allow_penetration = 1;
        shg_synth_result *r = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_synthesize(model, l, 300, &o, ws, &r, &e) == SHG_OK, "whole: %s", e.msg);
        double *x = stream_all(l, 300, &o, NULL, &e);
        CHECK(x != NULL, "stream: %s", e.msg);
        if (r && x) {
            double d = largest_difference(x, r->angles, r->nframes);
            CHECK(d <= SHG_STREAM_TOLERANCE, "%s, %d frames: streamed within %.4f deg (%g allowed)",
                  timed ? "timed" : "untimed", r->nframes, d, SHG_STREAM_TOLERANCE);
        }
        free(x);
        shg_synth_result_free(r);
        free(l);
    }
}

/* With the contact check: no frame penetrates, the limits hold, the plan
 * and the warnings are the whole request's, every frame within
 * SHG_STREAM_TOLERANCE of it (the stream's contact check solves the
 * whole request's windows: contact.h shg_contact_span), and a chunk's
 * join is no stop: no joint's second difference there above 15
 * degrees/frame^2 where the whole request has none. */
static void test_contact_stream(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    shg_synth_label *l = random_labels(200, 5, 1);
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_synth_result *r = NULL, plan = {0};
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_synthesize(model, l, 200, &o, ws, &r, &e) == SHG_OK, "whole: %s", e.msg);
    double *x = stream_all(l, 200, &o, &plan, &e);
    CHECK(x != NULL, "stream: %s", e.msg);
    if (r && x) {
        shg_contact_stats cs;
        shg_contact_stats_of(x, r->nframes, &cs);
        CHECK(cs.pen_frames == 0, "%ld streamed frames penetrate (%.3f mm)", cs.pen_frames,
              cs.depth_max);
        int outside = 0, same_plan = plan.nseg == r->nseg, shorts = 0;
        for (long i = 0; i < (long)r->nframes * SHG_NCHAN; i++) {
            double lo, hi;
            shg_channel_limits((int)(i % SHG_NCHAN), &lo, &hi);
            outside += !(x[i] >= lo - 1e-9 && x[i] <= hi + 1e-9);
        }
        for (int k = 0; same_plan && k < r->nseg; k++) {
            same_plan = !strcmp(plan.seg[k].label, r->seg[k].label) &&
                        plan.seg[k].first == r->seg[k].first &&
                        plan.seg[k].last == r->seg[k].last &&
                        !memcmp(plan.seg[k].dur, r->seg[k].dur, sizeof r->seg[k].dur);
            shorts += (plan.seg[k].flags & SHG_SEG_SHORT) != 0;
            if ((plan.seg[k].flags & SHG_SEG_SHORT) != (r->seg[k].flags & SHG_SEG_SHORT))
                CHECK(fabs(plan.seg[k].miss - SHG_SYNTH_SHORT_DEG) < 3 ||
                          fabs(r->seg[k].miss - SHG_SYNTH_SHORT_DEG) < 3,
                      "segment %d: short in one and not the other, far from the threshold "
                      "(%.1f vs %.1f deg)",
                      k, plan.seg[k].miss, r->seg[k].miss);
        }
        CHECK(outside == 0, "%d streamed angles outside the limits", outside);
        CHECK(same_plan, "the stream's segments are the whole request's");
        CHECK(shorts > 0, "the short labels are said to be short in the stream too (%d)", shorts);
        double d = largest_difference(x, r->angles, r->nframes);
        CHECK(d <= SHG_STREAM_TOLERANCE, "%d frames with the contact check: streamed within "
              "%.4f deg of the whole request (%g allowed)", r->nframes, d, SHG_STREAM_TOLERANCE);
        int joins = 0, stops = 0;
        double worst = 0;
        for (long t = SHG_STREAM_CHUNK; t + 1 < r->nframes; t += SHG_STREAM_CHUNK)
            for (long u = t - 1; u <= t; u++) { /* the second differences across the join */
                joins++;
                for (int c = 0; c < SHG_NCHAN; c++) {
                    double a = x[(u + 1) * SHG_NCHAN + c] - 2 * x[u * SHG_NCHAN + c] +
                               x[(u - 1) * SHG_NCHAN + c];
                    double w = r->angles[(u + 1) * SHG_NCHAN + c] -
                               2 * r->angles[u * SHG_NCHAN + c] +
                               r->angles[(u - 1) * SHG_NCHAN + c];
                    worst = fmax(worst, fabs(a));
                    stops += fabs(a) > 15 && fabs(w) <= 15;
                }
            }
        CHECK(joins > 100 && stops == 0,
              "%d joins: %d second differences over 15 deg/frame^2 the whole request has not "
              "(largest %.1f)",
              joins, stops, worst);
    }
    free(plan.seg);
    free(x);
    shg_synth_result_free(r);
    free(l);
}

/* A hand constrained in every frame (a pinch held for 60 labels, 3 720
 * frames): the contact check's windows are cut at their longest (512
 * frames) among constrained frames, and the next goes on from the frames
 * the last one kept; the stream does the same: every frame within
 * SHG_STREAM_TOLERANCE of the whole request (0.033 deg: each window
 * passes the solver's tolerance, 0.03 deg, to the next), none
 * penetrating, no pop where the windows meet. */
static void test_contact_cut(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    enum { N = 60 };
    shg_synth_label l[N];
    memset(l, 0, sizeof l);
    for (int i = 0; i < N; i++)
        snprintf(l[i].label, sizeof l[i].label, "%s", "pinch");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    int frames = 0;
    o.contact_frames = &frames;
    shg_synth_result *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_synthesize(model, l, N, &o, ws, &r, &e) == SHG_OK, "whole: %s", e.msg);
    o.contact_frames = NULL;
    double *x = stream_all(l, N, &o, NULL, &e);
    CHECK(x != NULL, "stream: %s", e.msg);
    if (r && x) {
        CHECK(r->nframes > 3000 && frames > r->nframes * 9 / 10,
              "%d of %d frames constrained (the windows must be cut)", frames, r->nframes);
        double d = largest_difference(x, r->angles, r->nframes), pop = 0;
        CHECK(d <= SHG_STREAM_TOLERANCE, "streamed within %.4f deg of the whole request", d);
        shg_contact_stats cs;
        shg_contact_stats_of(x, r->nframes, &cs);
        CHECK(cs.pen_frames == 0, "%ld streamed frames penetrate", cs.pen_frames);
        shg_contact_stats_of(r->angles, r->nframes, &cs);
        CHECK(cs.pen_frames == 0, "%ld frames of the whole request penetrate", cs.pen_frames);
        for (long t = 1; t + 1 < r->nframes; t++)
            for (int c = 0; c < SHG_NCHAN; c++) {
                const double *a = r->angles + t * SHG_NCHAN + c;
                pop = fmax(pop, fabs(a[SHG_NCHAN] - 2 * a[0] + a[-SHG_NCHAN]));
            }
        CHECK(pop < 2, "largest second difference %.3f deg/frame^2 (a held pinch)", pop);
    }
    free(x);
    shg_synth_result_free(r);
}

/* The same request streams the same frames, with variation and GV too. */
static void test_deterministic(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    shg_synth_label *l = random_labels(40, 3, 0);
    for (int v = 0; v < 3; v++) {
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        o.variation = v == 1 ? 1.0 : 0;
        o.gv = v == 2;
        o.seed = 9;
        shg_err e;
        shg_err_clear(&e);
        double *a = stream_all(l, 40, &o, NULL, &e), *b = stream_all(l, 40, &o, NULL, &e);
        shg_synth_stream *s = NULL;
        long T = 0;
        if (!shg_synth_stream_open(model, l, 40, &o, 0, 0, &s, &e))
            T = shg_synth_stream_plan(s)->nframes;
        shg_synth_stream_free(s);
        CHECK(a && b && T > 0 && !memcmp(a, b, (size_t)T * SHG_NCHAN * sizeof *a),
              "%s: the same frames twice", v == 0 ? "mean" : v == 1 ? "variation 1" : "gv");
        if (a && T > 0) {
            shg_contact_stats cs;
            shg_contact_stats_of(a, T, &cs);
            CHECK(cs.pen_frames == 0, "%s: %ld frames penetrate", v == 1 ? "variation" : "gv",
                  cs.pen_frames);
        }
        free(a);
        free(b);
    }
    free(l);
    /* what a stream refuses */
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.mode = SHG_SYNTH_MEANS;
    shg_synth_stream *s = NULL;
    shg_err e;
    shg_synth_label g = {.label = "g"};
    CHECK(shg_synth_stream_open(model, &g, 1, &o, 0, 0, &s, &e) == SHG_EINVAL && !s,
          "a baseline is not streamed: %s", e.msg);
}

/* The stream formats: the whole writer is head + frames + tail; ndjson
 * lines are JSON, frames numbered in order; f32-stream's header. */
static void test_formats(void)
{
    CHECK_NEED(model && ws, "the protocol's model (setup)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_err e;
    shg_synth_result *r = NULL;
    shg_synth_label l[2] = {{.label = "g"}, {.label = "p", .seconds = 0.1}};
    CHECK(shg_synthesize(model, l, 2, &o, ws, &r, &e) == SHG_OK, "%s", e.msg);
    if (!r)
        return;
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 24);
    CHECK(shg_result_write(r, "v1", SHG_FMT_NDJSON, 3, &b) == SHG_OK, "ndjson");
    int lines = 0, frames_ok = 1, head = 0, end = 0;
    for (char *p = b.data, *nl; p && *p; p = nl + 1, lines++) {
        nl = strchr(p, '\n');
        if (!nl)
            break;
        json_error_t je;
        json_t *j = json_loadb(p, (size_t)(nl - p), 0, &je);
        if (!j) {
            frames_ok = 0;
            break;
        }
        if (lines == 0)
            head = json_integer_value(json_object_get(j, "frames")) == r->nframes &&
                   json_array_size(json_object_get(j, "segments")) == 2;
        else if (json_object_get(j, "end"))
            end = json_array_size(json_object_get(j, "warnings")) == 1;
        else
            frames_ok &= json_integer_value(json_object_get(j, "frame")) == lines - 1 &&
                         json_array_size(json_object_get(j, "angles")) == SHG_NCHAN;
        json_decref(j);
    }
    CHECK(head && frames_ok && end && lines == r->nframes + 2,
          "ndjson: head %d, %d lines for %d frames, frames in order %d, end with the short "
          "label's warning %d",
          head, lines, r->nframes, frames_ok, end);
    shg_dbuf_clear(&b);
    CHECK(shg_result_write(r, "v1", SHG_FMT_SSE, 3, &b) == SHG_OK &&
              !strncmp(b.data, "event: meta\ndata: {", 19) && strstr(b.data, "\n\ndata: {\"frame\":0,") &&
              strstr(b.data, "event: end\ndata: {\"end\":true"),
          "sse events");
    shg_dbuf_clear(&b);
    CHECK(shg_result_write(r, "v1", SHG_FMT_F32_STREAM, 3, &b) == SHG_OK &&
              b.len == 20 + (size_t)r->nframes * SHG_NCHAN * 4 && !memcmp(b.data, "SHGF", 4),
          "f32-stream: %zu bytes", b.len);
    if (b.len >= 20) {
        const unsigned char *u = (const unsigned char *)b.data;
        unsigned frames = u[8] | u[9] << 8 | u[10] << 16 | (unsigned)u[11] << 24;
        float fps;
        memcpy(&fps, u + 16, 4);
        CHECK(u[4] == 1 && frames == (unsigned)r->nframes && u[12] == SHG_NCHAN && fps == 30.0f,
              "f32-stream header: version %d, %u frames, %d channels, %g fps", u[4], frames,
              u[12], fps);
    }
    shg_dbuf_clear(&b);
    shg_synth_result_free(r);
}

int main(void)
{
    static const check_test tests[] = {FIXTURE(setup), T(test_plain_equals_whole),
                                       T(test_contact_stream), T(test_contact_cut), T(test_deterministic),
                                       T(test_formats)};
    int rc = check_run("stream", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_synth_ws_free(ws);
    return rc;
}
