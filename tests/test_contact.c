/* test_contact.c - a hand that never passes through itself (#13): the
 * simulated corpus has no penetrating frame; generation on the default
 * model has none for every label pair and 200 random labels, plain, GV
 * and with variation; a model trained on a corpus whose thumb lies inside
 * the middle finger still generates none; where no constraint binds the
 * result is plain MLPG to the bit; where they bind it is no worse in the
 * MLPG objective than projecting each frame on its own; a start pose
 * inside itself is refused with the pair named.  Training cleans a
 * penetrating recording (clean.h): no frame penetrates after, frames far
 * from every penetrating one are the recording's bits, a clean recording
 * is left as it is, and the cleaned model constrains fewer frames. */
#include "check.h"
#include "clean.h"
#include "hand.h"
#include "hand_separate.h"
#include "hand_volume.h"
#include "labels.h"
#include "motion.h"
#include "rng.h"
#include "synth.h"
#include "synth_util.h"
#include "train_util.h"

static shg_model *model, *bad_model, *cleaned_model;
static shg_train_report cleaned_rep;
static shg_synth_ws *ws;
static const char *const LABELS[6] = {"g", "c", "p", "1", "3", "4"};

static shg_synth_result *run(const shg_model *m, const char *text, const shg_synth_opts *o,
                             shg_err *e)
{
    return util_synth(m, ws, text, o, e);
}

static long penetrating(const shg_synth_result *r, double *depth)
{
    shg_contact_stats c;
    shg_contact_stats_of(r->angles, r->nframes, &c);
    *depth = c.depth_max;
    return c.pen_frames;
}

static void test_corpus(void)
{
    shg_recording *r = util_train_recording(1, 100);
    CHECK(r != NULL, "simulated");
    if (!r)
        return;
    shg_contact_stats c;
    shg_contact_stats_of(r->frames, r->nframes, &c);
    CHECK(c.pen_frames == 0, "%ld of %ld simulated frames penetrate (%.3f mm)", c.pen_frames,
          c.frames, c.depth_max);
    /* and the fingers do meet: the thumb rests on the folded fingers */
    CHECK(c.pair_near[SHG_THUMB][SHG_MIDDLE] > 100, "thumb on the middle finger in %ld frames",
          c.pair_near[SHG_THUMB][SHG_MIDDLE]);
    shg_recording_free(r);
    /* other seeds, the held-out protocol included */
    for (uint64_t seed = 2; seed < 6; seed++) {
        shg_sim_params p;
        shg_sim_default_params(&p);
        static const char *const seq[21] = {"g", "4", "c", "1", "p", "3", "g", "4", "p", "4", "g",
                                            "3", "1", "g", "c", "4", "1", "p", "g", "3", "4"};
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_sim_perform(&p, seed, seq, 21, &r, &e) == SHG_OK, "%s", e.msg);
        if (!r)
            continue;
        shg_contact_stats_of(r->frames, r->nframes, &c);
        CHECK(c.pen_frames == 0, "seed %llu: %ld frames penetrate", (unsigned long long)seed,
              c.pen_frames);
        shg_recording_free(r);
        r = NULL;
    }
}

/* A model trained on the corpus whose fists have the thumb inside. */
static shg_model *train_penetrating(void)
{
    shg_recording *r = util_penetrating_recording();
    if (!r)
        return NULL;
    shg_contact_stats c;
    shg_contact_stats_of(r->frames, r->nframes, &c);
    CHECK(c.pen_frames > 1000 && c.depth_max > 10, "the corpus penetrates: %ld frames, %.1f mm",
          c.pen_frames, c.depth_max);
    return util_train_on_kept(r, NULL, 1); /* the solver's worst case: trained as it is */
}

static void setup(void)
{
    model = util_train_default(NULL);
    bad_model = train_penetrating();
    cleaned_model = util_train_on(util_penetrating_recording(), &cleaned_rep);
    shg_synth_ws_new(&ws);
    CHECK(model && bad_model && cleaned_model && ws, "models trained");
}

typedef struct {
    const char *name;
    int gv;
    double variation;
} mode;
static const mode MODES[] = {{"plain", 0, 0}, {"gv", 1, 0}, {"variation", 0, 1}, {"gv+variation", 1, 1}};

/* the 36 ordered pairs and nrandom random labels, in four modes */
static void sweep(const shg_model *m, const char *which, int nrandom)
{
    shg_rng rng;
    shg_rng_seed(&rng, 13);
    char text[2400];
    int pos = 0;
    for (int i = 0; i < nrandom; i++)
        pos += snprintf(text + pos, sizeof text - (size_t)pos, "%s ", LABELS[shg_rng_int(&rng, 6)]);
    for (size_t md = 0; md < sizeof MODES / sizeof MODES[0]; md++) {
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        o.gv = MODES[md].gv;
        o.variation = MODES[md].variation;
        o.seed = 3;
        long worst = 0, plain_pen = 0;
        double depth = 0, d;
        for (int a = 0; a < 6; a++)
            for (int b = 0; b < 6; b++) {
                char pair[8];
                snprintf(pair, sizeof pair, "%s %s", LABELS[a], LABELS[b]);
                shg_err e;
                shg_synth_result *r = run(m, pair, &o, &e);
                CHECK(r != NULL, "%s %s '%s': %s", which, MODES[md].name, pair, e.msg);
                if (!r)
                    continue;
                long p = penetrating(r, &d);
                worst += p;
                depth = fmax(depth, d);
                CHECK(shg_motion_outside(r->angles, r->nframes) == 0, "'%s' outside the limits",
                      pair);
                shg_synth_result_free(r);
                shg_synth_opts u = o;
                u.allow_penetration = 1;
                r = run(m, pair, &u, &e);
                if (r)
                    plain_pen += penetrating(r, &d);
                shg_synth_result_free(r);
            }
        CHECK(worst == 0, "%s %s: %ld penetrating frames over the 36 pairs (%.3f mm)", which,
              MODES[md].name, worst, depth);
        if (m == bad_model)
            CHECK(plain_pen > 500, "%s %s: unconstrained, %ld frames penetrate", which,
                  MODES[md].name, plain_pen);
        shg_err e;
        shg_synth_result *r = run(m, text, &o, &e);
        CHECK(r != NULL, "%s %s %d labels: %s", which, MODES[md].name, nrandom, e.msg);
        if (r) {
            long p = penetrating(r, &d);
            CHECK(p == 0, "%s %s %d labels: %ld of %d frames penetrate (%.3f mm)", which,
                  MODES[md].name, nrandom, p, r->nframes, d);
            CHECK(shg_motion_outside(r->angles, r->nframes) == 0, "random labels outside the limits");
        }
        shg_synth_result_free(r);
    }
}

static void test_default_model(void)
{
    CHECK_NEED(model && ws, "the default model (setup)");
    sweep(model, "default", 200);
}

static void test_penetrating_model(void)
{
    CHECK_NEED(bad_model && ws, "the penetrating corpus's model (setup)");
    sweep(bad_model, "penetrating-corpus", 40); /* its every g is 10-16 mm deep: slower */
}

static void test_inactive_is_plain(void)
{
    CHECK_NEED(model && ws, "the default model (setup)");
    /* p, c and 3 hold the fingers apart: no constraint binds */
    static const char *const free_texts[] = {"p", "c p c", "p 3 p", "3 c"};
    for (int i = 0; i < 4; i++) {
        shg_synth_opts o, u;
        shg_synth_default_opts(&o);
        u = o;
        u.allow_penetration = 1;
        int iters = -1, frames = -1;
        o.contact_iters = &iters;
        o.contact_frames = &frames;
        shg_err e;
        shg_synth_result *a = run(model, free_texts[i], &o, &e), *b = run(model, free_texts[i], &u, &e);
        CHECK(a && b, "%s", e.msg);
        if (a && b) {
            CHECK(frames == 0 && iters == 0, "'%s': %d frames constrained", free_texts[i], frames);
            CHECK(a->nframes == b->nframes &&
                      !memcmp(a->angles, b->angles, (size_t)a->nframes * SHG_NCHAN * sizeof(double)),
                  "'%s': not plain MLPG to the bit", free_texts[i]);
        }
        shg_synth_result_free(a);
        shg_synth_result_free(b);
    }
}

/* (x - x0)' W'U^-1W (x - x0) from the per-frame pdfs (keep_pdf). */
static double mlpg_energy(const shg_synth_result *r, const double *x, const double *x0)
{
    static const double w[3][3] = {{0, 1, 0}, {-0.5, 0, 0.5}, {1, -2, 1}};
    double J = 0;
    for (int t = 0; t < r->nframes; t++)
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < SHG_NCHAN; c++) {
                double var = r->pdf[(size_t)t * 6 * SHG_NCHAN + (size_t)(3 + k) * SHG_NCHAN + c];
                if (!isfinite(var))
                    continue;
                double v = 0;
                for (int j = -1; j <= 1; j++) {
                    int tt = t + j;
                    if (tt < 0 || tt >= r->nframes)
                        continue;
                    size_t i = (size_t)tt * SHG_NCHAN + c;
                    v += w[k][j + 1] * (x[i] - x0[i]);
                }
                J += v * v / var;
            }
    return J;
}

static void test_better_than_per_frame(void)
{
    CHECK_NEED(bad_model && ws, "the penetrating corpus's model (setup)");
    shg_synth_opts o, u;
    shg_synth_default_opts(&o);
    o.keep_pdf = 1;
    u = o;
    u.allow_penetration = 1;
    shg_err e;
    shg_synth_result *a = run(bad_model, "g 1 c 3 4 p", &o, &e), *b = run(bad_model, "g 1 c 3 4 p", &u, &e);
    CHECK(a && b && a->nframes == b->nframes, "%s", e.msg);
    if (a && b && a->nframes == b->nframes) {
        size_t n = (size_t)b->nframes * SHG_NCHAN;
        double *proj = malloc(n * sizeof *proj);
        memcpy(proj, b->angles, n * sizeof *proj);
        for (int t = 0; t < b->nframes; t++)
            shg_hand_separate(shg_skeleton_default(), proj + (size_t)t * SHG_NCHAN, 0.02, NULL);
        double Jc = mlpg_energy(b, a->angles, b->angles), Jp = mlpg_energy(b, proj, b->angles);
        CHECK(Jc > 0 && Jc < Jp, "MLPG energy of the correction: trajectory %.4g, per frame %.4g",
              Jc, Jp);
        /* and smoother: its largest step is no larger than the plain one's
         * by more than the per-frame projection's */
        double sc = shg_motion_max_step(a->angles, a->nframes),
               sp = shg_motion_max_step(proj, b->nframes);
        CHECK(sc <= sp + 1e-9, "largest step: trajectory %.2f, per frame %.2f", sc, sp);
        free(proj);
    }
    shg_synth_result_free(a);
    shg_synth_result_free(b);
}

/* The largest change of one angle between neighbouring frames. */
static double largest_step(const double *x, long T)
{
    double s = 0;
    for (long t = 1; t < T; t++)
        for (int c = 0; c < SHG_NCHAN; c++)
            s = fmax(s, fabs(x[t * SHG_NCHAN + c] - x[(t - 1) * SHG_NCHAN + c]));
    return s;
}

/* util_penetrating_recording with each fist's thumb blended from the
 * recording's into the old fist over its first 8 frames and back over its
 * last 8. */
static shg_recording *smooth_penetrating(void)
{
    shg_recording *r = util_train_recording(1, 100);
    for (int k = 0; r && k < r->nseg; k++) {
        if (strcmp(r->seg[k].label, "g"))
            continue;
        int s = r->seg[k].start, e = r->seg[k].end;
        for (int t = s; t < e; t++) {
            double a = fmin(1.0, fmin(t - s + 1, e - t) / 8.0);
            a = a * a * (3 - 2 * a);
            for (int c = 0; c < 9; c++) {
                double *v = r->frames + (size_t)t * SHG_NCHAN + c;
                *v += a * (util_old_fist_thumb[c] - *v);
            }
        }
    }
    return r;
}

static void test_clean_recording(void)
{
    shg_windows w;
    shg_windows_default(&w);
    shg_recording *r = util_penetrating_recording(), *orig = util_penetrating_recording();
    CHECK_NEED(r && orig, "the penetrating recording");
    shg_contact_stats before, after;
    shg_contact_stats_of(r->frames, r->nframes, &before);
    shg_clean_stats cs;
    shg_err e;
    shg_status st = shg_recording_clean(r, &w, NULL, &cs, &e);
    CHECK(st == SHG_OK, "cleaned: %s", e.msg);
    if (st) {
        shg_recording_free(r);
        shg_recording_free(orig);
        return;
    }
    shg_contact_stats_of(r->frames, r->nframes, &after);
    CHECK(after.pen_frames == 0, "%ld of %d frames still penetrate (%.3f mm)", after.pen_frames,
          r->nframes, after.depth_max);
    CHECK(cs.penetrating == before.pen_frames && fabs(cs.deepest - before.depth_max) < 1e-9,
          "stats: %ld frames, %.2f mm (the scan: %ld, %.2f)", cs.penetrating, cs.deepest,
          before.pen_frames, before.depth_max);
    CHECK(cs.moved >= cs.penetrating && cs.largest > 1, "moved %ld frames, at most %.2f deg",
          cs.moved, cs.largest);
    printf("# cleaned: %ld of %d frames penetrated (%.1f mm), %ld moved by at most %.1f deg, "
           "%d spans\n", cs.penetrating, r->nframes, cs.deepest, cs.moved, cs.largest, cs.spans);
    /* frames farther than the spans' first margin from any penetrating
     * frame are the recording's own bits */
    long far = 0, same = 0;
    for (long t = 0; t < r->nframes; t++) {
        int near = 0;
        for (long u = t - 400; u <= t + 400 && !near; u++)
            if (u >= 0 && u < r->nframes &&
                shg_hand_clearances(shg_skeleton_default(), orig->frames + u * SHG_NCHAN, 0, NULL,
                                    NULL) < 0)
                near = 1;
        if (near)
            continue;
        far++;
        same += !memcmp(r->frames + t * SHG_NCHAN, orig->frames + t * SHG_NCHAN,
                        SHG_NCHAN * sizeof(double));
    }
    CHECK(far == same, "%ld of %ld frames far from every penetrating one changed", far - same, far);
    shg_recording_free(r);
    shg_recording_free(orig);
    /* a recording without penetration: left as it is, to the bit */
    r = util_train_recording(1, 100);
    orig = util_train_recording(1, 100);
    CHECK_NEED(r && orig, "the simulated recording");
    CHECK(shg_recording_clean(r, &w, NULL, &cs, &e) == SHG_OK, "clean: %s", e.msg);
    CHECK(cs.penetrating == 0 && cs.moved == 0 &&
              !memcmp(r->frames, orig->frames, (size_t)r->nframes * SHG_NCHAN * sizeof(double)),
          "a clean recording is unchanged (%ld moved)", cs.moved);
    shg_recording_free(r);
    shg_recording_free(orig);
    /* a smooth recording stays smooth: the fists' thumbs blended into the
     * old fist over 8 frames (the fixture above puts them in from one
     * frame to the next, and cleaning does not smooth a recording's own
     * jumps) */
    r = smooth_penetrating();
    orig = smooth_penetrating();
    CHECK_NEED(r && orig, "the smooth penetrating recording");
    shg_contact_stats_of(r->frames, r->nframes, &before);
    CHECK(shg_recording_clean(r, &w, NULL, &cs, &e) == SHG_OK, "clean: %s", e.msg);
    shg_contact_stats_of(r->frames, r->nframes, &after);
    double s0 = largest_step(orig->frames, orig->nframes), s1 = largest_step(r->frames, r->nframes);
    CHECK(before.pen_frames > 1000 && after.pen_frames == 0, "%ld penetrating frames, %ld after",
          before.pen_frames, after.pen_frames);
    CHECK(s1 <= 1.5 * s0, "largest step %.2f deg, the recording's %.2f", s1, s0);
    /* in chunks of 1000 frames (the default is 8192): as clean, as
     * smooth, joined where the chunks overlap */
    shg_recording *ch = smooth_penetrating();
    CHECK_NEED(ch, "the smooth penetrating recording");
    shg_clean_stats cc;
    CHECK(shg_recording_clean_chunked(ch, &w, NULL, 1000, &cc, &e) == SHG_OK, "chunked: %s", e.msg);
    shg_contact_stats_of(ch->frames, ch->nframes, &after);
    double s2 = largest_step(ch->frames, ch->nframes), diff = 0;
    for (long i = 0; i < (long)ch->nframes * SHG_NCHAN; i++)
        diff = fmax(diff, fabs(ch->frames[i] - r->frames[i]));
    CHECK(after.pen_frames == 0 && s2 <= 1.5 * s0, "chunked: %ld penetrating frames, largest step "
          "%.2f deg", after.pen_frames, s2);
    printf("# chunks of 1000: largest step %.2f deg, at most %.2f deg from the whole span's\n", s2,
           diff);
    shg_recording_free(ch);
    printf("# smooth: %ld frames penetrated (%.1f mm), %ld moved by at most %.1f deg; largest "
           "step %.2f -> %.2f deg, work %.0f a frame\n", cs.penetrating, cs.deepest, cs.moved,
           cs.largest, s0, s1, (double)cs.work / r->nframes);
    shg_recording_free(r);
    shg_recording_free(orig);
    /* white noise over +-90 deg is no hand's motion: its cleaning runs out
     * of its budget and leaves it as it was */
    shg_rng g;
    shg_rng_seed(&g, 11);
    CHECK_NEED(shg_recording_new(200, 1, 30, &r) == SHG_OK &&
                   shg_recording_new(200, 1, 30, &orig) == SHG_OK,
               "memory");
    for (int i = 0; i < 200 * SHG_NCHAN; i++)
        r->frames[i] = orig->frames[i] = 90 * (2 * shg_rng_uniform(&g) - 1);
    st = shg_recording_clean(r, &w, NULL, &cs, &e);
    CHECK(st == SHG_ELIMIT && strstr(e.msg, "budget"), "noise: %d %s", st, e.msg);
    CHECK(!memcmp(r->frames, orig->frames, 200 * SHG_NCHAN * sizeof(double)),
          "noise is left as it was");
    shg_recording_free(r);
    shg_recording_free(orig);
}

/* How far m's unconstrained trajectory for text goes into the hand, the
 * depth summed over its frames (mm frames: the solver's work, its deep
 * projections), and whether the constrained one penetrates anywhere
 * (*pen frames). */
static double plain_depth(const shg_model *m, const char *text, long *pen)
{
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_err e;
    shg_synth_result *r = run(m, text, &o, &e);
    CHECK(r != NULL, "'%.20s...': %s", text, e.msg);
    double d = 0;
    *pen = r ? penetrating(r, &d) : -1;
    shg_synth_result_free(r);
    o.allow_penetration = 1;
    r = run(m, text, &o, &e);
    CHECK(r != NULL, "'%.20s...' unconstrained: %s", text, e.msg);
    if (!r)
        return -1;
    double area = 0;
    for (long t = 0; t < r->nframes; t++)
        area += fmax(0, -shg_hand_clearances(shg_skeleton_default(), r->angles + t * SHG_NCHAN, 0,
                                             NULL, NULL));
    shg_synth_result_free(r);
    return area;
}

static void test_cleaned_model(void)
{
    CHECK_NEED(cleaned_model && bad_model && ws, "the models (setup)");
    CHECK(cleaned_rep.clean.penetrating > 1000 && cleaned_rep.clean.moved > 1000,
          "training reports the cleaning: %ld frames penetrated, %ld moved",
          cleaned_rep.clean.penetrating, cleaned_rep.clean.moved);
    const char *meta = shg_model_meta(cleaned_model);
    char want[96];
    snprintf(want, sizeof want, "\"penetrating_frames\":%ld,\"moved_frames\":%ld",
             cleaned_rep.clean.penetrating, cleaned_rep.clean.moved);
    CHECK(meta && strstr(meta, want) && strstr(meta, "\"keep_penetration\":false"),
          "the training record says so: %.300s", meta ? meta : "(none)");
    meta = shg_model_meta(bad_model);
    CHECK(meta && strstr(meta, "\"keep_penetration\":true") &&
              strstr(meta, "\"penetrating_frames\":0,"),
          "kept: %.300s", meta ? meta : "(none)");
    /* the same requests go less deep into the hand before the check, and
     * none penetrates after it */
    shg_rng rng;
    shg_rng_seed(&rng, 13);
    char text[1200];
    int pos = 0;
    for (int i = 0; i < 100; i++)
        pos += snprintf(text + pos, sizeof text - (size_t)pos, "%s ", LABELS[shg_rng_int(&rng, 6)]);
    const char *req[3] = {"g 1 c 3 4 p", "g g g", text};
    for (int k = 0; k < 3; k++) {
        long pb, pc;
        double db = plain_depth(bad_model, req[k], &pb), dc = plain_depth(cleaned_model, req[k], &pc);
        CHECK(pb == 0 && pc == 0, "'%.20s': %ld, %ld frames penetrate", req[k], pb, pc);
        CHECK(dc >= 0 && dc * 2 <= db, "'%.20s': unconstrained, the cleaned model's trajectory "
              "goes %.1f mm frames into the hand, the kept one's %.1f", req[k], dc, db);
        printf("# '%.20s': unconstrained, %.1f mm frames inside the hand kept, %.1f cleaned\n",
               req[k], db, dc);
    }
    /* the training's probe of the contact work, and the request cost
     * estimate that scales by it: the kept model far above the six-shape
     * one, the cleaned one between */
    double wk = shg_model_contact_work(bad_model), wc = shg_model_contact_work(cleaned_model),
           w6 = shg_model_contact_work(model);
    CHECK(w6 >= 0 && wk > 50 * w6 && wc > w6 && wc * 5 < wk,
          "contact work per frame: six-shape %.3f, kept %.3f, cleaned %.3f", w6, wk, wc);
    shg_synth_label *l = NULL;
    int nl = 0;
    shg_err e;
    CHECK_NEED(shg_labels_parse("g 1 c 3 4 p", 100, &l, &nl, &e) == SHG_OK, "labels");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    double c6 = shg_synth_cost(model, l, nl, &o, NULL), ck = shg_synth_cost(bad_model, l, nl, &o, NULL);
    o.allow_penetration = 1;
    double u6 = shg_synth_cost(model, l, nl, &o, NULL), uk = shg_synth_cost(bad_model, l, nl, &o, NULL);
    free(l);
    CHECK(ck > 10 * c6 && fabs(uk / u6 - 1) < 0.2,
          "estimated cost: %.0f kept, %.0f six-shape (unconstrained %.0f, %.0f)", ck, c6, uk, u6);
    printf("# contact work per frame: six-shape %.2f, kept %.2f, cleaned %.2f; paper request "
           "estimated at %.0f and %.0f frame-equivalents\n", w6, wk, wc, c6, ck);
    sweep(cleaned_model, "cleaned-corpus", 40);
}

static void test_start_pose_inside_itself(void)
{
    CHECK_NEED(model && ws, "the default model (setup)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.has_start_pose = 1;
    shg_sim_base_pose("g", o.start_pose);
    memcpy(o.start_pose, util_old_fist_thumb, sizeof util_old_fist_thumb);
    shg_err e;
    shg_synth_result *r = run(model, "p 4", &o, &e);
    CHECK(r == NULL && e.code == SHG_EINVAL, "refused");
    CHECK(strstr(e.msg, "frame 0") && strstr(e.msg, "thumb_") && strstr(e.msg, "start pose"),
          "names the frame, the pair and the start pose: %s", e.msg);
    shg_synth_result_free(r);
    /* a start pose in contact, not inside: accepted, no frame penetrates */
    shg_sim_base_pose("g", o.start_pose);
    r = run(model, "p 4", &o, &e);
    double d;
    CHECK(r && penetrating(r, &d) == 0, "from the fist: %s", r ? "penetrates" : e.msg);
    shg_synth_result_free(r);
}

int main(void)
{
    static const check_test tests[] = {T(test_corpus), FIXTURE(setup), T(test_default_model),
                                       T(test_penetrating_model), T(test_inactive_is_plain),
                                       T(test_better_than_per_frame),
                                       T(test_start_pose_inside_itself), T(test_clean_recording),
                                       T(test_cleaned_model)};
    int rc = check_run("contact", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_model_free(bad_model);
    shg_model_free(cleaned_model);
    shg_synth_ws_free(ws);
    return rc;
}
