/* test_contact.c - a hand that never passes through itself (#13): the
 * simulated corpus has no penetrating frame; generation on the default
 * model has none for every label pair and 200 random labels, plain, GV
 * and with variation; a model trained on a corpus whose thumb lies inside
 * the middle finger still generates none; where no constraint binds the
 * result is plain MLPG to the bit; where they bind it is no worse in the
 * MLPG objective than projecting each frame on its own; a start pose
 * inside itself is refused with the pair named. */
#include "check.h"
#include "hand.h"
#include "hand_separate.h"
#include "hand_volume.h"
#include "motion.h"
#include "rng.h"
#include "synth.h"
#include "synth_util.h"
#include "train_util.h"

static shg_model *model, *bad_model;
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
    return util_train_on(r, NULL);
}

static void setup(void)
{
    model = util_train_default(NULL);
    bad_model = train_penetrating();
    shg_synth_ws_new(&ws);
    CHECK(model && bad_model && ws, "models trained");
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
                                       T(test_start_pose_inside_itself)};
    int rc = check_run("contact", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_model_free(bad_model);
    shg_synth_ws_free(ws);
    return rc;
}
