/* test_sim.c - the simulator: determinism to the byte and the recording
 * protocol's statistics (SPEC 2.6, 4). */
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "fileio.h"
#include "sim.h"

static char *slurp(const char *dir, const char *name, size_t *len)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    char *d = NULL;
    shg_err e;
    if (shg_file_read(path, (size_t)1 << 28, &d, len, &e) != SHG_OK)
        return NULL;
    return d;
}

static const char *const files[] = {"train/train.json", "heldout/heldout-1.json",
                                    "heldout/heldout-3.json", "heldout/heldout-4.json",
                                    "heldout/heldout-g1c34p.json"};

static void rmtree(const char *dir)
{
    char p[512];
    for (size_t i = 0; i < 5; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, files[i]);
        unlink(p);
    }
    snprintf(p, sizeof p, "%s/train", dir);
    rmdir(p);
    snprintf(p, sizeof p, "%s/heldout", dir);
    rmdir(p);
    rmdir(dir);
}

static void test_determinism(void)
{
    char a[] = "/tmp/shg-sim-a-XXXXXX", b[] = "/tmp/shg-sim-b-XXXXXX", c[] = "/tmp/shg-sim-c-XXXXXX";
    CHECK(mkdtemp(a) && mkdtemp(b) && mkdtemp(c), "mkdtemp");
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_sim_write_corpus(a, 7, &e) == SHG_OK, "%s", e.msg);
    CHECK(shg_sim_write_corpus(b, 7, &e) == SHG_OK, "%s", e.msg);
    CHECK(shg_sim_write_corpus(c, 8, &e) == SHG_OK, "%s", e.msg);
    for (size_t i = 0; i < 5; i++) {
        size_t la = 0, lb = 0, lc = 0;
        char *da = slurp(a, files[i], &la), *db = slurp(b, files[i], &lb),
             *dc = slurp(c, files[i], &lc);
        CHECK(da && db && dc, "%s written", files[i]);
        if (da && db)
            CHECK(la == lb && !memcmp(da, db, la), "%s: same seed, same bytes", files[i]);
        if (da && dc)
            CHECK(la != lc || memcmp(da, dc, la), "%s: another seed, other bytes", files[i]);
        free(da);
        free(db);
        free(dc);
    }
    rmtree(a);
    rmtree(b);
    rmtree(c);
}

static shg_recording *train(uint64_t seed)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    const char *seq[100];
    shg_sim_train_sequence(seed, 100, seq);
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_sim_perform(&p, seed, seq, 100, &r, &e) == SHG_OK, "%s", e.msg);
    return r;
}

static double at(const shg_recording *r, int t, const char *ch)
{
    return r->frames[(size_t)t * SHG_NCHAN + shg_channel_find(ch)];
}

static void test_protocol_counts(void)
{
    for (uint64_t seed = 1; seed <= 6; seed++) {
        shg_recording *r = train(seed);
        if (!r)
            return;
        CHECK(r->nseg == 100, "seed %llu: %d gestures", (unsigned long long)seed, r->nseg);
        CHECK(fabs(r->nframes - 6214.0) <= 0.05 * 6214, "seed %llu: %d frames, not within 5%% of 6214",
              (unsigned long long)seed, r->nframes);
        CHECK_NEAR(r->fps, 30, 0);
        int count[3] = {0};
        for (int i = 0; i < r->nseg; i++) {
            const char *l = r->seg[i].label;
            int k = !strcmp(l, "g") ? 0 : !strcmp(l, "c") ? 1 : !strcmp(l, "p") ? 2 : -1;
            CHECK(k >= 0, "training label '%s' is not g, c or p", l);
            if (k >= 0)
                count[k]++;
            if (i)
                CHECK(strcmp(l, r->seg[i - 1].label), "segment %d repeats its predecessor", i);
            int len = r->seg[i].end - r->seg[i].start;
            CHECK(len >= 20 && len <= 120, "segment %d lasts %d frames", i, len);
        }
        for (int k = 0; k < 3; k++)
            CHECK(count[k] >= 20, "each of g, c, p appears often (%d)", count[k]);
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_recording_check(r, &e) == SHG_OK, "invariants: %s", e.msg);
        /* no NaN and joint limits respected */
        for (int t = 0; t < r->nframes; t++)
            for (int c = 0; c < SHG_NCHAN; c++) {
                double v = r->frames[(size_t)t * SHG_NCHAN + c], lo, hi;
                shg_channel_limits(c, &lo, &hi);
                if (!(isfinite(v) && v >= lo && v <= hi)) {
                    CHECK(0, "frame %d %s = %g outside [%g, %g]", t, shg_channel_name(c), v, lo,
                          hi);
                    t = r->nframes;
                    break;
                }
            }
        shg_recording_free(r);
    }
}

static void test_heldout(void)
{
    char dir[] = "/tmp/shg-sim-h-XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_sim_write_corpus(dir, 1, &e) == SHG_OK, "%s", e.msg);
    static const char *const unseen[3] = {"1", "3", "4"};
    for (int u = 0; u < 3; u++) {
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, files[1 + u]);
        shg_recording *r = NULL;
        CHECK(shg_recording_load(path, NULL, &r, &e) == SHG_OK, "%s", e.msg);
        if (!r)
            continue;
        int n = 0;
        for (int i = 0; i < r->nseg; i++) {
            int is = !strcmp(r->seg[i].label, unseen[u]);
            n += is;
            if (is) {
                CHECK(i > 0 && i + 1 < r->nseg, "%s is between other poses", unseen[u]);
                if (i > 0)
                    CHECK(strcmp(r->seg[i - 1].label, unseen[u]), "not twice in a row");
            } else {
                CHECK(strchr("gcp", r->seg[i].label[0]) && !r->seg[i].label[1],
                      "other poses are g, c or p");
            }
        }
        CHECK(n == 10, "%s performed %d times", unseen[u], n);
        shg_recording_free(r);
    }
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, files[4]);
    shg_recording *r = NULL;
    CHECK(shg_recording_load(path, NULL, &r, &e) == SHG_OK, "%s", e.msg);
    if (r) {
        static const char *const seq[6] = {"g", "1", "c", "3", "4", "p"};
        CHECK(r->nseg == 6, "six segments");
        for (int i = 0; i < 6 && i < r->nseg; i++)
            CHECK(!strcmp(r->seg[i].label, seq[i]), "segment %d is %s", i, r->seg[i].label);
        CHECK(r->nframes > 300 && r->nframes < 450, "%d frames (paper: 366)", r->nframes);
    }
    shg_recording_free(r);
    rmtree(dir);
}

/* Middle frame of every segment with label l: mean of channel ch. */
static double mean_in(const shg_recording *r, const char *l, const char *ch)
{
    double s = 0;
    int n = 0;
    for (int i = 0; i < r->nseg; i++)
        if (!strcmp(r->seg[i].label, l)) {
            int t = (r->seg[i].start + r->seg[i].end) / 2;
            s += at(r, t, ch);
            n++;
        }
    return n ? s / n : NAN;
}

static double sd_in(const shg_recording *r, const char *l, const char *ch)
{
    double m = mean_in(r, l, ch), s = 0;
    int n = 0;
    for (int i = 0; i < r->nseg; i++)
        if (!strcmp(r->seg[i].label, l)) {
            double d = at(r, (r->seg[i].start + r->seg[i].end) / 2, ch) - m;
            s += d * d;
            n++;
        }
    return n > 1 ? sqrt(s / (n - 1)) : NAN;
}

static void test_realism(void)
{
    shg_recording *r = train(3);
    if (!r)
        return;
    /* poses: fist folds the fingers, open hand extends them */
    CHECK(mean_in(r, "g", "index_pip_x") > 70, "fist folds the index");
    CHECK(mean_in(r, "p", "index_pip_x") < 20, "open hand extends the index");
    CHECK(mean_in(r, "c", "middle_pip_x") < 25 && mean_in(r, "c", "ring_pip_x") > 60,
          "scissors: middle up, ring folded");
    /* instance-to-instance variation, but not chaos */
    double sd = sd_in(r, "g", "index_mcp_x");
    CHECK(sd > 1.5 && sd < 12, "variation of the fist's index MCP: sd %.2f", sd);
    /* coupling: a folded ring finger next to an extended middle (c) folds less
     * than in a fist (g) */
    double dr = mean_in(r, "g", "ring_pip_x") - mean_in(r, "c", "ring_pip_x");
    CHECK(dr > 3, "coupling lowers the ring's flexion in c by %.2f deg", dr);

    /* speeds: holds nearly still, transitions fast with bell-shaped velocity */
    int T = r->nframes, ch = shg_channel_find("index_mcp_x");
    double *sp = malloc((size_t)T * sizeof *sp);
    for (int t = 0; t + 1 < T; t++)
        sp[t] = fabs(r->frames[(size_t)(t + 1) * SHG_NCHAN + ch] -
                     r->frames[(size_t)t * SHG_NCHAN + ch]) * 30;
    int still = 0, fast = 0, bell = 0, moves = 0, lockstep = 0, big = 0;
    for (int t = 0; t + 1 < T; t++) {
        still += sp[t] < 15;
        fast += sp[t] > 200;
    }
    CHECK(still > T / 2, "most frames are holds (%d of %d slow)", still, T);
    CHECK(fast > 30, "transitions reach > 200 deg/s (%d frames)", fast);
    for (int i = 1; i < r->nseg; i++) {
        int b = r->seg[i].start;
        int lo = b - 20 < 0 ? 0 : b - 20, hi = b + 20 > T - 2 ? T - 2 : b + 20;
        double before = at(r, lo, "index_mcp_x"), after = at(r, hi + 1, "index_mcp_x");
        if (fabs(after - before) < 40)
            continue;
        moves++;
        /* the speed peak lies inside the window, with slower frames on both sides */
        int pk = lo;
        for (int t = lo; t <= hi; t++)
            if (sp[t] > sp[pk])
                pk = t;
        if (pk > lo + 2 && pk < hi - 2 && sp[pk - 3] < sp[pk] && sp[pk + 3] < sp[pk])
            bell++;
        /* label placed by eye: inside the movement (10%..90% of the way) */
        double frac = (at(r, b, "index_mcp_x") - before) / (after - before);
        big += frac > 0.02 && frac < 0.98;
        /* index and middle both move: their half-way frames differ sometimes */
        double mb = at(r, lo, "middle_mcp_x"), ma = at(r, hi + 1, "middle_mcp_x");
        if (fabs(ma - mb) > 40) {
            int hi1 = -1, hm = -1;
            for (int t = lo; t <= hi + 1; t++) {
                if (hi1 < 0 && (at(r, t, "index_mcp_x") - before) / (after - before) > 0.5)
                    hi1 = t;
                if (hm < 0 && (at(r, t, "middle_mcp_x") - mb) / (ma - mb) > 0.5)
                    hm = t;
            }
            lockstep += hi1 == hm;
        }
    }
    CHECK(moves > 20, "enough large index movements (%d)", moves);
    CHECK(bell >= moves * 8 / 10, "bell-shaped speed in %d of %d movements", bell, moves);
    CHECK(big >= moves * 8 / 10, "boundaries inside the movement in %d of %d", big, moves);
    CHECK(lockstep < moves * 6 / 10, "index and middle cross half-way on the same frame in %d of "
          "%d movements (lockstep)", lockstep, moves);
    /* tremor and noise: present and small, measured in the middle of holds */
    double hf = 0;
    int nhf = 0;
    for (int i = 0; i < r->nseg; i++) {
        int mid = (r->seg[i].start + r->seg[i].end) / 2;
        for (int t = mid - 4; t <= mid + 4; t++) {
            double x = at(r, t, "index_pip_x");
            double res = x - 0.5 * (at(r, t - 1, "index_pip_x") + at(r, t + 1, "index_pip_x"));
            hf += res * res;
            nhf++;
        }
    }
    hf = sqrt(hf / nhf);
    CHECK(hf > 0.05 && hf < 0.5, "high-frequency residual at rest %.3f deg", hf);
    free(sp);
    shg_recording_free(r);
}

static void test_errors(void)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    const char *bad[] = {"g", "x"};
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_sim_perform(&p, 1, bad, 2, &r, &e) == SHG_ENOTFOUND, "unknown pattern");
    CHECK(strstr(e.msg, "'x'") != NULL, "message %s", e.msg);
    CHECK(shg_sim_perform(&p, 1, bad, 0, &r, &e) == SHG_EINVAL, "empty sequence");
    CHECK(r == NULL, "no result");
    double pose[SHG_NCHAN];
    CHECK(shg_sim_base_pose("q", pose) == SHG_ENOTFOUND, "base pose of unknown");
}

CHECK_MAIN("sim", T(test_determinism), T(test_protocol_counts), T(test_heldout),
           T(test_realism), T(test_errors))
