/* test_train.c - training: EM monotonicity, parameter recovery from a
 * known HMM, and where the unseen labels land on the simulated corpus. */
#include "check.h"
#include "model.h"
#include "rng.h"
#include "train_util.h"

static void test_ll_never_decreases(void)
{
    shg_train_report rep;
    shg_model *m = util_train_default(&rep);
    CHECK_NEED(m, "a model (training succeeds)");
    static const char *const em[] = {"mono-bw", "mono-embedded", "tri-embedded", "tied-embedded"};
    for (size_t s = 0; s < 4; s++) {
        double prev = -INFINITY;
        int n = 0;
        for (int k = 0; k < rep.nsteps; k++) {
            if (strcmp(rep.step[k].stage, em[s]))
                continue;
            double ll = rep.step[k].ll_per_frame;
            CHECK(isfinite(ll), "%s iteration %d: finite", em[s], rep.step[k].iter);
            CHECK(ll >= prev - 1e-9 * fabs(ll), "%s iteration %d: %.10f after %.10f", em[s],
                  rep.step[k].iter, ll, prev);
            prev = ll;
            n++;
        }
        CHECK(n >= 2, "%s ran %d iterations", em[s], n);
    }
    CHECK(rep.frames == 6244 || rep.frames > 5900, "frames %d", rep.frames);
    CHECK(rep.skipped == 0, "no recording skipped");
    shg_model_free(m);
}

/* A known 2-label HMM: states with fixed 45-dim poses and Gaussian
 * durations; observations are the state pose plus white noise (sd 1). */
static const double dur_mean[2][5] = {{4, 8, 12, 6, 10}, {6, 5, 9, 14, 7}};
static double state_pose(int label, int state, int c)
{
    return 20.0 * sin(0.7 * c + 1.3 * state + 2.1 * label) + 5.0 * (state - 2);
}

static shg_recording *known_hmm_recording(uint64_t seed, int gestures)
{
    shg_rng rng;
    shg_rng_seed(&rng, seed);
    int *d = malloc((size_t)gestures * 5 * sizeof *d), T = 0;
    for (int g = 0; g < gestures; g++)
        for (int i = 0; i < 5; i++) {
            int v = (int)lround(dur_mean[g % 2][i] + 1.0 * shg_rng_normal(&rng));
            d[g * 5 + i] = v < 1 ? 1 : v;
            T += d[g * 5 + i];
        }
    shg_recording *r = NULL;
    shg_recording_new(T, gestures, 30, &r);
    int t = 0;
    for (int g = 0; g < gestures; g++) {
        snprintf(r->seg[g].label, SHG_LABEL_MAX, "%s", g % 2 ? "b" : "a");
        r->seg[g].start = t;
        for (int i = 0; i < 5; i++)
            for (int k = 0; k < d[g * 5 + i]; k++, t++)
                for (int c = 0; c < SHG_NCHAN; c++)
                    r->frames[(size_t)t * SHG_NCHAN + c] =
                        state_pose(g % 2, i, c) + shg_rng_normal(&rng);
        r->seg[g].end = t;
    }
    free(d);
    return r;
}

static void test_parameter_recovery(void)
{
    const char *q = "QS \"C-a\" {*-a+*}\n";
    shg_qset *qs = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_qset_parse(q, strlen(q), &qs, &e);
    shg_recording *r = known_hmm_recording(5, 400);
    shg_train_opts o;
    shg_train_default_opts(&o);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        o.qs[s] = qs;
    /* the noise variance (1) is below the default floor (1 % of the global
     * variance of these poses, about 1.7): lower the floor to see it */
    o.var_floor = 0.001;
    /* the known poses are numbers, not a hand (some pass through it):
     * recovered as given, not cleaned first */
    o.keep_penetration = 1;
    shg_model *m = NULL;
    shg_train_report rep, rep_u;
    CHECK(shg_train(&r, 1, &o, &m, &rep, &e) == SHG_OK, "train: %s", e.msg);
    if (m) {
        double worst_mean = 0, worst_var = 0, worst_dur = 0;
        for (int l = 0; l < 2; l++) {
            const char *ctx = l ? "a-b+a" : "b-a+b";
            for (int i = 0; i < 5; i++) {
                for (int s = 0; s < SHG_NSTREAM; s++) {
                    const double *mu, *var;
                    shg_model_stream_pdf(m, ctx, i, s, &mu, &var);
                    for (int k = 0; k < 9; k++) {
                        double err = fabs(mu[k] - state_pose(l, i, s * 9 + k));
                        worst_mean = err > worst_mean ? err : worst_mean;
                        /* static variance: the noise (1) */
                        double ve = fabs(var[k] - 1.0);
                        worst_var = ve > worst_var ? ve : worst_var;
                    }
                }
                const double *dm, *dv;
                shg_model_dur_pdf(m, ctx, &dm, &dv);
                double de = fabs(dm[i] - dur_mean[l][i]) / dur_mean[l][i];
                worst_dur = de > worst_dur ? de : worst_dur;
            }
        }
        /* tolerances: means within 0.3 deg (noise sd 1, >= 800 frames a
         * state), variances within 30 %, durations within 10 % */
        CHECK(worst_mean < 0.3, "worst static mean error %.3f deg", worst_mean);
        CHECK(worst_var < 0.3, "worst static variance error %.3f", worst_var);
        CHECK(worst_dur < 0.10, "worst duration error %.1f %%", 100 * worst_dur);
        shg_model_free(m);
        /* a uniform initial split (state lengths 4..14 frames here) ends in a
         * local optimum with two poses in one state: far lower likelihood */
        o.init_uniform = 1;
        m = NULL;
        CHECK(shg_train(&r, 1, &o, &m, &rep_u, &e) == SHG_OK, "train: %s", e.msg);
        double ll = rep.step[rep.nsteps - 1].ll_per_frame;
        double llu = rep_u.step[rep_u.nsteps - 1].ll_per_frame;
        CHECK(ll > llu + 5, "least-squares init %.3f vs uniform %.3f per frame", ll, llu);
        shg_model_free(m);
    }
    shg_recording_free(r);
    shg_qset_free(qs);
}

static int leaf(const shg_model *m, int stream, int state, const char *ctx)
{
    const double *mu, *var;
    return shg_model_stream_pdf(m, ctx, state, stream, &mu, &var);
}

static void test_unseen_labels_land_by_questions(void)
{
    shg_model *m = util_train_default(NULL);
    CHECK_NEED(m, "the default model (util_train_default)");
    static const char *const nb[4] = {"4", "g", "c", "p"};
    int middle_split = 0;
    for (int i = 0; i < SHG_NSTATE; i++) {
        middle_split += shg_model_tree(m, SHG_MIDDLE, i)->nleaves > 1;
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++) {
                char c3[40], cp[40], c1[40], cg[40], cc[40], c4[40];
                snprintf(c3, sizeof c3, "%s-3+%s", nb[a], nb[b]);
                snprintf(cp, sizeof cp, "%s-p+%s", nb[a], nb[b]);
                snprintf(c1, sizeof c1, "%s-1+%s", nb[a], nb[b]);
                snprintf(cg, sizeof cg, "%s-g+%s", nb[a], nb[b]);
                snprintf(cc, sizeof cc, "%s-c+%s", nb[a], nb[b]);
                snprintf(c4, sizeof c4, "%s-4+%s", nb[a], nb[b]);
                CHECK(leaf(m, SHG_MIDDLE, i, c3) == leaf(m, SHG_MIDDLE, i, cp),
                      "middle finger of %s shares its leaf with %s (state %d)", c3, cp, i);
                CHECK(leaf(m, SHG_RING, i, c1) == leaf(m, SHG_RING, i, cg) &&
                          leaf(m, SHG_RING, i, c1) == leaf(m, SHG_RING, i, cc),
                      "ring finger of %s shares its leaf with g/c (state %d)", c1, i);
                CHECK(leaf(m, SHG_LITTLE, i, c4) == leaf(m, SHG_LITTLE, i, cp),
                      "little finger of %s is p's", c4);
                CHECK(leaf(m, SHG_INDEX, i, c1) == leaf(m, SHG_INDEX, i, cc) ||
                          leaf(m, SHG_INDEX, i, c1) == leaf(m, SHG_INDEX, i, cp),
                      "index finger of %s is up like c or p", c1);
                CHECK(leaf(m, SHG_THUMB, i, c3) == leaf(m, SHG_THUMB, i, cg) ||
                          leaf(m, SHG_THUMB, i, c3) == leaf(m, SHG_THUMB, i, cc),
                      "thumb of %s is folded like g or c", c3);
            }
    }
    CHECK(middle_split == SHG_NSTATE, "every middle-finger tree has real splits (%d of 5)",
          middle_split);
    /* the middle finger of 3 is up: its state-2 mean flexion is p's, far from g's */
    const double *mu3, *mug, *var;
    shg_model_stream_pdf(m, "c-3+4", 2, SHG_MIDDLE, &mu3, &var);
    shg_model_stream_pdf(m, "c-g+p", 2, SHG_MIDDLE, &mug, &var);
    CHECK(mu3[4] < 30 && mug[4] > 60, "middle PIP flexion: 3 %.1f, g %.1f", mu3[4], mug[4]);
    CHECK(shg_model_label_known(m, "4") && shg_model_label_known(m, "g") &&
              !shg_model_label_known(m, "7"),
          "labels known: %s", shg_model_labels_text(m));
    shg_model_free(m);
}

static void test_bad_input(void)
{
    if (!util_load_questions())
        return;
    shg_train_opts o;
    util_opts(&o);
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_train(NULL, 0, &o, &m, NULL, &e) == SHG_EINVAL, "no recordings");
    /* a label whose only segment is shorter than 5 frames */
    shg_recording *r = NULL;
    shg_recording_new(40, 2, 30, &r);
    snprintf(r->seg[0].label, SHG_LABEL_MAX, "a");
    snprintf(r->seg[1].label, SHG_LABEL_MAX, "b");
    r->seg[0] = (shg_segment){"a", 0, 37};
    r->seg[1] = (shg_segment){"b", 37, 40};
    CHECK(shg_train(&r, 1, &o, &m, NULL, &e) == SHG_EINVAL, "short label refused");
    CHECK(strstr(e.msg, "5 frames") != NULL, "message: %s", e.msg);
    CHECK(m == NULL, "no model");
    shg_recording_free(r);
    o.qs[2] = NULL;
    CHECK(shg_train(NULL, 1, &o, &m, NULL, &e) == SHG_EINVAL, "missing question set");
}

static void test_digest(void)
{
    shg_recording *a = util_train_recording(1, 20), *b = util_train_recording(1, 20);
    char da[17], db[17];
    shg_corpus_digest(&a, 1, da);
    shg_corpus_digest(&b, 1, db);
    CHECK(!strcmp(da, db), "same corpus, same digest");
    b->frames[100] += 1e-9;
    shg_corpus_digest(&b, 1, db);
    CHECK(strcmp(da, db), "one value changed, other digest");
    shg_recording_free(a);
    shg_recording_free(b);
}

int main(void)
{
    static const check_test tests[] = {T(test_ll_never_decreases), T(test_parameter_recovery),
                                       T(test_unseen_labels_land_by_questions), T(test_bad_input),
                                       T(test_digest)};
    int rc = check_run("train", tests, (int)(sizeof tests / sizeof tests[0]));
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return rc;
}
