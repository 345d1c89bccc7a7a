/* test_train_robust.c - training on hostile but finite recordings (issue
 * #11): extreme magnitudes, constant channels, duplicated data, one frame
 * per label, random labels.  Each must train or fail with a clear error;
 * never crash, never report a numerical failure as "out of memory".  Run
 * under ASan+UBSan by `make asan`. */
#include <float.h>

#include "check.h"
#include "rng.h"
#include "train_util.h"

/* A recording of nseg segments of len frames each, labels from set. */
static shg_recording *make(shg_rng *g, int nseg, int minlen, int maxlen, double scale,
                           int constant, const char *set)
{
    int lens[64], total = 0;
    for (int i = 0; i < nseg; i++) {
        lens[i] = minlen + (int)(shg_rng_uniform(g) * (maxlen - minlen + 1));
        if (lens[i] > maxlen)
            lens[i] = maxlen;
        total += lens[i];
    }
    shg_recording *r = NULL;
    if (shg_recording_new(total, nseg, 30, &r))
        return NULL;
    int t0 = 0;
    size_t nl = strlen(set);
    for (int i = 0; i < nseg; i++) {
        char lab[2] = {set[(size_t)(shg_rng_uniform(g) * (double)nl) % nl], 0};
        snprintf(r->seg[i].label, sizeof r->seg[i].label, "%s", lab);
        r->seg[i].start = t0;
        r->seg[i].end = t0 + lens[i];
        t0 += lens[i];
    }
    for (int t = 0; t < total; t++)
        for (int c = 0; c < SHG_NCHAN; c++)
            r->frames[(size_t)t * SHG_NCHAN + c] =
                constant ? scale : scale * (2 * shg_rng_uniform(g) - 1);
    return r;
}

static shg_status try_train_err(const char *what, shg_recording **recs, int n, shg_err *ep)
{
    shg_train_opts o;
    util_opts(&o);
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_train(recs, n, &o, &m, NULL, &e);
    CHECK(st == SHG_OK || (e.msg[0] && st != SHG_ENOMEM), "%s: status %d (%s) '%s'", what, st,
          shg_strerror(st), e.msg);
    /* input within the physical ranges never makes the numbers fail */
    CHECK(!strstr(e.msg, "not a number"), "%s: %s", what, e.msg);
    printf("  %-34s %s%s\n", what, st ? "refused: " : "trained", st ? e.msg : "");
    shg_model_free(m);
    *ep = e;
    return st;
}

static shg_status try_train(const char *what, shg_recording **recs, int n)
{
    shg_err e;
    return try_train_err(what, recs, n, &e);
}

static void test_hostile_corpora(void)
{
    if (!util_load_questions())
        return;
    shg_rng g;
    shg_rng_seed(&g, 11);
    static const struct {
        const char *name;
        int nseg, minlen, maxlen;
        double scale;
        int constant;
        int trains; /* 1: must train; 0: must be refused (with a message) */
    } cases[] = {
        {"angles of 1e155", 12, 20, 40, 1e155, 0, 0},
        {"angles of 1e308", 12, 20, 40, 1e308, 0, 0},
        {"constant 1e308", 12, 20, 40, 1e308, 1, 0},
        /* numbers a model can be fitted to, but with no difference
         * between the labels: the trees cannot tell them apart, and such a
         * model (every label the same pose) is refused, never served */
        {"angles of 1e-300", 12, 20, 40, 1e-300, 0, 0},
        {"all zero", 12, 20, 40, 0, 1, 0},
        {"constant channels", 12, 20, 40, 45, 1, 0},
        {"one frame per label", 30, 1, 1, 90, 0, 0},
        {"two frames per label", 30, 2, 2, 90, 0, 0},
        {"one label, one frame", 1, 1, 1, 10, 0, 0},
        {"normal noise", 20, 20, 60, 90, 0, 0},
        {"at the angle limits", 20, 20, 60, 360, 0, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        shg_recording *r = make(&g, cases[i].nseg, cases[i].minlen, cases[i].maxlen,
                                cases[i].scale, cases[i].constant, "gcp");
        CHECK(r, "recording");
        if (!r)
            continue;
        shg_err e;
        shg_status st = try_train_err(cases[i].name, &r, 1, &e);
        CHECK((st == SHG_OK) == cases[i].trains, "%s: %s", cases[i].name,
              st ? "refused" : "trained");
        if (cases[i].scale < 1e100 && cases[i].minlen >= 5)
            CHECK(strstr(e.msg, "cannot tell") != NULL, "%s: says the labels look alike (%s)",
                  cases[i].name, e.msg);
        shg_recording_free(r);
    }
    /* duplicated data: ten identical copies of a real recording */
    shg_recording *base = util_train_recording(1, 30);
    shg_recording *copies[10];
    for (int i = 0; i < 10; i++)
        copies[i] = base;
    CHECK(try_train("10 identical copies", copies, 10) == SHG_OK, "identical copies train");
    shg_recording_free(base);
    /* one huge value in an otherwise good recording */
    shg_recording *one = util_train_recording(2, 30);
    one->frames[500 * SHG_NCHAN + 7] = 1e155;
    CHECK(try_train("one value of 1e155", &one, 1) == SHG_EINVAL, "1e155 refused");
    shg_recording_free(one);
}

/* Random small corpora: many seeds, random shapes. */
static void test_random_corpora(void)
{
    if (!util_load_questions())
        return;
    shg_rng g;
    shg_rng_seed(&g, 12);
    for (int k = 0; k < 40; k++) {
        int nseg = 1 + (int)(shg_rng_uniform(&g) * 20);
        int minlen = 1 + (int)(shg_rng_uniform(&g) * 10);
        int maxlen = minlen + (int)(shg_rng_uniform(&g) * 30);
        double scale = pow(10, -3 + shg_rng_uniform(&g) * 8);
        shg_recording *r = make(&g, nseg, minlen, maxlen, scale, shg_rng_uniform(&g) < 0.2,
                                "gcp134");
        char what[96];
        snprintf(what, sizeof what, "random %d: %d segs %d-%d fr x%.3g", k, nseg, minlen, maxlen,
                 scale);
        if (r)
            try_train(what, &r, 1);
        shg_recording_free(r);
    }
}

int main(void)
{
    static const check_test tests[] = {T(test_hostile_corpora), T(test_random_corpora)};
    int rc = check_run("train_robust", tests, (int)(sizeof tests / sizeof tests[0]));
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return rc;
}
