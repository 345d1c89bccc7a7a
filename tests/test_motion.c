/* test_motion.c - motion an animator accepts (#10), on the default model
 * (trained here as `make run` trains it): no dips where a finger keeps its
 * posture, edges at rest in the pose, joint limits in every mode, a
 * continued request that starts exactly at the given pose, variation
 * reproducible by seed; and the measures of core/motion.h on hand-made
 * trajectories. */
#include "check.h"
#include "hand.h"
#include "motion.h"
#include "synth.h"
#include "synth_util.h"
#include "train_util.h"

static shg_model *model;
static shg_synth_ws *ws;
static const char *const LABELS[6] = {"g", "c", "p", "1", "3", "4"};

static shg_synth_result *run(const char *text, const shg_synth_opts *o, shg_err *e)
{
    return util_synth(model, ws, text, o, e);
}

/* The measures on trajectories whose answer is known by hand. */
static void test_measures(void)
{
    shg_synth_result r = {0};
    shg_synth_segment seg[2] = {{.first = 0, .last = 9, .dur = {2, 2, 2, 2, 2}},
                                {.first = 10, .last = 19, .dur = {2, 2, 2, 2, 2}}};
    double a[20 * SHG_NCHAN] = {0};
    r.fps = 30;
    r.nframes = 20;
    r.nseg = 2;
    r.seg = seg;
    r.angles = a;
    CHECK(shg_motion_hold_frame(&r, 0) == 5 && shg_motion_hold_frame(&r, 1) == 15, "hold frames");
    /* index PIP x (channel 13): hold 90 at frame 5 and 80 at frame 15, a
     * dip to 60 at frame 10 -> 20 below the range [80, 90] */
    for (int t = 0; t < 20; t++)
        a[t * SHG_NCHAN + 13] = t <= 5 ? 90 : t >= 15 ? 80 : t == 10 ? 60 : 85;
    int c = -1;
    CHECK(fabs(shg_motion_dip(&r, 0, SHG_INDEX, &c) - 20) < 1e-12 && c == 13, "dip 20 at 13");
    CHECK(shg_motion_dip(&r, 0, SHG_RING, NULL) == 0, "a still finger has no dip");
    CHECK(fabs(shg_motion_edge(&r, 0)) < 1e-12 && fabs(shg_motion_edge(&r, 1)) < 1e-12, "edges 0");
    a[13] = 70; /* first frame 20 off its hold */
    CHECK(fabs(shg_motion_edge(&r, 0) - 20) < 1e-12, "edge 20");
    CHECK(fabs(shg_motion_max_step(a, 20) - 25) < 1e-12, "largest step 85 -> 60");
    double lo, hi;
    shg_channel_limits(13, &lo, &hi);
    CHECK(shg_motion_outside(a, 20) == 0, "inside");
    a[3 * SHG_NCHAN + 13] = hi + 0.5;
    a[4 * SHG_NCHAN + 2] = -1000;
    CHECK(shg_motion_outside(a, 20) == 2, "two frames outside");
}

/* Posture classes come from the finger's questions. */
static void test_posture_classes(void)
{
    model = util_train_default(NULL);
    shg_synth_ws_new(&ws);
    CHECK(model != NULL, "default model trained");
    CHECK_NEED(model && ws, "the default model (test_posture_classes)");
    /* index: folded only in g (tests/fixtures/questions/index.hed) */
    CHECK(shg_synth_same_posture(model, SHG_INDEX, "c", "p"), "index up in c and p");
    CHECK(!shg_synth_same_posture(model, SHG_INDEX, "g", "c"), "index folded in g only");
    CHECK(shg_synth_same_posture(model, SHG_INDEX, "g", "g"), "a label shares its own posture");
    /* thumb: open only in p */
    CHECK(shg_synth_same_posture(model, SHG_THUMB, "g", "4"), "thumb folded in g and 4");
    CHECK(!shg_synth_same_posture(model, SHG_THUMB, "p", "4"), "thumb open in p");
}

/* Worst dip over the 36 ordered pairs (repeats included) <= 5 degrees; the
 * paper's method as stated shows the dips (the check can fail). */
static void test_no_dips(void)
{
    CHECK_NEED(model && ws, "the default model (test_posture_classes)");
    shg_synth_opts o, paper;
    shg_synth_default_opts(&o);
    shg_synth_default_opts(&paper);
    paper.mode = SHG_SYNTH_PAPER;
    double worst = 0, worst_paper = 0;
    char at[64] = "";
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < 6; b++) {
            char text[16];
            snprintf(text, sizeof text, "%s %s", LABELS[a], LABELS[b]);
            shg_err e;
            shg_synth_result *r = run(text, &o, &e), *rp = run(text, &paper, &e);
            CHECK(r && rp, "%s: %s", text, e.msg);
            for (int f = 0; r && rp && f < SHG_NFINGERS; f++) {
                if (!shg_synth_same_posture(model, f, LABELS[a], LABELS[b]))
                    continue;
                double d = shg_motion_dip(r, 0, f, NULL);
                if (d > worst) {
                    worst = d;
                    snprintf(at, sizeof at, "%s, %s", text, shg_finger_name(f));
                }
                worst_paper = fmax(worst_paper, shg_motion_dip(rp, 0, f, NULL));
            }
            shg_synth_result_free(r);
            shg_synth_result_free(rp);
        }
    CHECK(worst <= 5, "worst dip %.2f deg (%s)", worst, at);
    CHECK(worst_paper > 10, "the paper's method dips (%.2f deg): the measure sees dips",
          worst_paper);
}

/* Single labels start and end at rest in their pose (<= 5 degrees). */
static void test_edges(void)
{
    CHECK_NEED(model && ws, "the default model (test_posture_classes)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    for (int a = 0; a < 6; a++) {
        shg_err e;
        shg_synth_result *r = run(LABELS[a], &o, &e);
        CHECK(r != NULL, "%s", e.msg);
        if (!r)
            continue;
        double f = shg_motion_edge(r, 0), l = shg_motion_edge(r, 1);
        CHECK(f <= 5 && l <= 5, "'%s': first frame %.2f, last %.2f deg from the pose", LABELS[a],
              f, l);
        shg_synth_result_free(r);
    }
}

/* No frame outside the joint limits, plain and GV, any speed, with and
 * without variation, over every single label and pair; the paper's GV
 * leaves them (the check can fail). */
static void test_limits_every_mode(void)
{
    CHECK_NEED(model && ws, "the default model (test_posture_classes)");
    static const struct {
        int gv;
        double speed, variation;
    } modes[] = {{0, 1, 0}, {1, 1, 0}, {0, 0.5, 0}, {1, 3, 0}, {0, 1, 1}, {1, 1, 1}, {1, 0.3, 2}};
    for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++) {
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        o.gv = modes[i].gv;
        o.speed = modes[i].speed;
        o.variation = modes[i].variation;
        long outside = 0, frames = 0;
        for (int a = 0; a < 6; a++)
            for (int b = -1; b < 6; b++) {
                char text[16];
                snprintf(text, sizeof text, "%s %s", LABELS[a], b < 0 ? "" : LABELS[b]);
                o.seed = (uint64_t)(a * 7 + b + 1);
                shg_err e;
                shg_synth_result *r = run(text, &o, &e);
                CHECK(r != NULL, "%s: %s", text, e.msg);
                if (!r)
                    continue;
                outside += shg_motion_outside(r->angles, r->nframes);
                frames += r->nframes;
                shg_synth_result_free(r);
            }
        CHECK(outside == 0, "gv %d, speed %g, variation %g: %ld of %ld frames outside the limits",
              modes[i].gv, modes[i].speed, modes[i].variation, outside, frames);
    }
    shg_synth_opts p;
    shg_synth_default_opts(&p);
    p.mode = SHG_SYNTH_PAPER;
    p.gv = 1;
    shg_err e;
    shg_synth_result *r = run("p", &p, &e);
    CHECK(r && shg_motion_outside(r->angles, r->nframes) > 0,
          "the paper's GV on 'p' leaves the limits (the measure sees it)");
    shg_synth_result_free(r);
    /* and the bounded GV is smooth: no step over 15 degrees a frame */
    shg_synth_default_opts(&p);
    p.gv = 1;
    r = run("p", &p, &e);
    CHECK(r && shg_motion_max_step(r->angles, r->nframes) < 15, "GV 'p': largest step %.2f",
          r ? shg_motion_max_step(r->angles, r->nframes) : -1);
    shg_synth_result_free(r);
}

/* A continued request continues from the given pose without repeating it:
 * its first frame is the pose plus velocity / fps (1e-6 degrees) with a
 * velocity, and near the pose without one (the solve holds it as a hidden
 * frame before the first); as long as the same labels fresh; it then
 * reaches the first label's pose like a request that holds it. */
static void test_continuation(void)
{
    CHECK_NEED(model && ws, "the default model (test_posture_classes)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_err e;
    shg_synth_result *a = run("g 1 c", &o, &e);
    CHECK(a != NULL, "%s", e.msg);
    if (!a)
        return;
    const double *last = a->angles + (size_t)(a->nframes - 1) * SHG_NCHAN;
    const double *pen = last - SHG_NCHAN;
    for (int vel = 0; vel < 2; vel++) {
        shg_synth_opts c = o;
        c.has_start_pose = 1;
        c.has_start_velocity = vel;
        for (int k = 0; k < SHG_NCHAN; k++) {
            c.start_pose[k] = last[k];
            c.start_velocity[k] = (last[k] - pen[k]) * a->fps + (vel ? 40 : 0);
        }
        shg_synth_result *b = run("p 4", &c, &e);
        CHECK(b != NULL, "%s", e.msg);
        if (!b)
            continue;
        double d0 = 0, d1 = 0;
        for (int k = 0; k < SHG_NCHAN; k++) {
            double lo, hi, want = last[k] + c.start_velocity[k] / a->fps;
            shg_channel_limits(k, &lo, &hi);
            want = want < lo ? lo : want > hi ? hi : want;
            d0 = fmax(d0, fabs(b->angles[k] - last[k]));
            d1 = fmax(d1, fabs(b->angles[k] - want));
        }
        if (vel)
            CHECK(d1 < 1e-6, "the first frame is the pose + velocity / fps (%.3g)", d1);
        else
            CHECK(d0 > 1e-9, "velocity 0: the first frame is a step from the pose, not the "
                  "pose (%.3g deg; the largest step is checked below)", d0);
        shg_synth_result *fresh = run("p 4", &o, &e);
        CHECK(fresh && fresh->nframes == b->nframes, "as long as a fresh 'p 4': %d and %d frames",
              b->nframes, fresh ? fresh->nframes : -1);
        shg_synth_result_free(fresh);
        /* no jump: its steps are those of the same transition in one
         * request (c p 4), give or take the extra velocity and the
         * transition's length (continuing, it runs in p's arriving states
         * only, without c's leaving ones): measured 1.38x on the corpus
         * before issue 13, 1.58x after it, whose thumb travels further,
         * 1.72x since the folded thumb bends (#32: its CMC turns 68 degrees
         * from over the fingers to the side, 62 before) */
        shg_synth_result *one = run("c p 4", &o, &e);
        double s1 = one ? shg_motion_max_step(one->angles, one->nframes) : 0;
        CHECK(shg_motion_max_step(b->angles, b->nframes) < 1.8 * s1, "largest step %.2f (%.2f)",
              shg_motion_max_step(b->angles, b->nframes), s1);
        shg_synth_result_free(one);
        /* at the hold of p it is where a fresh 'p 4' is */
        shg_synth_result *f = run("p 4", &o, &e);
        int h = shg_motion_hold_frame(b, 0), hf = shg_motion_hold_frame(f, 0);
        double dh = 0;
        for (int k = 0; k < SHG_NCHAN; k++)
            dh = fmax(dh, fabs(b->angles[(size_t)h * SHG_NCHAN + k] -
                               f->angles[(size_t)hf * SHG_NCHAN + k]));
        CHECK(dh < 5, "in p's pose by its hold (%.2f deg)", dh);
        shg_synth_result_free(f);
        shg_synth_result_free(b);
    }
    /* a pose outside the limits, a velocity without a pose: clear errors */
    shg_synth_opts c = o;
    c.has_start_pose = 1;
    memcpy(c.start_pose, last, sizeof c.start_pose);
    c.start_pose[13] = 500;
    CHECK(run("p", &c, &e) == NULL && e.code == SHG_EINVAL && strstr(e.msg, "index_pip_x"),
          "limits named: %s", e.msg);
    c = o;
    c.has_start_velocity = 1;
    CHECK(run("p", &c, &e) == NULL && strstr(e.msg, "start pose"), "%s", e.msg);
    shg_synth_result_free(a);
}

/* Same seed, same bytes; another seed, another instance; the spread of
 * durations and hold poses is there. */
static void test_variation(void)
{
    CHECK_NEED(model && ws, "the default model (test_posture_classes)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.variation = 1;
    o.seed = 42;
    shg_err e;
    shg_synth_result *a = run("g 1 c 3 4 p", &o, &e), *b = run("g 1 c 3 4 p", &o, &e);
    o.seed = 43;
    shg_synth_result *c = run("g 1 c 3 4 p", &o, &e);
    o.variation = 0;
    shg_synth_result *z = run("g 1 c 3 4 p", &o, &e);
    CHECK(a && b && c && z, "%s", e.msg);
    if (a && b && c && z) {
        CHECK(a->nframes == b->nframes &&
                  !memcmp(a->angles, b->angles, (size_t)a->nframes * SHG_NCHAN * sizeof(double)),
              "same seed, same result");
        int differ = c->nframes != a->nframes;
        for (long i = 0; !differ && i < (long)a->nframes * SHG_NCHAN; i++)
            differ = fabs(a->angles[i] - c->angles[i]) > 0.5;
        CHECK(differ, "another seed differs");
        /* the hold of g differs between instances by degrees, not hundredths */
        double dmax = 0;
        int ha = shg_motion_hold_frame(a, 0), hz = shg_motion_hold_frame(z, 0);
        for (int k = 0; k < SHG_NCHAN; k++)
            dmax = fmax(dmax, fabs(a->angles[(size_t)ha * SHG_NCHAN + k] -
                                   z->angles[(size_t)hz * SHG_NCHAN + k]));
        CHECK(dmax > 1 && dmax < 20, "hold of g %.2f deg from the mean trajectory's", dmax);
    }
    shg_synth_result_free(a);
    shg_synth_result_free(b);
    shg_synth_result_free(c);
    shg_synth_result_free(z);
    o.variation = 3;
    CHECK(run("g", &o, &e) == NULL && strstr(e.msg, "variation"), "%s", e.msg);
    shg_synth_ws_free(ws);
    shg_model_free(model);
}

CHECK_MAIN("motion", T(test_measures), FIXTURE(test_posture_classes), T(test_no_dips), T(test_edges),
           T(test_limits_every_mode), T(test_continuation), T(test_variation))
