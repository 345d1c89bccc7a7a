/* test_synth.c - durations (eqs. 4-5 and hts_engine_API's rho method),
 * label parsing, synthesis end to end and the output formats; the
 * synthesised angles agree with hts_engine_API on the pdfs synth used. */
#include <jansson.h>

#include "check.h"
#include "duration.h"
#include "bvh.h"
#include "hts_oracle.h"
#include "output.h"
#include "synth.h"
#include "train_util.h"

static void test_default_durations(void)
{
    double m[5] = {0.2, 1.49, 1.5, 7.7, 12.0};
    int d[5];
    CHECK(shg_dur_default(m, 5, d) == 1 + 1 + 2 + 8 + 12, "total");
    CHECK(d[0] == 1 && d[1] == 1 && d[2] == 2 && d[3] == 8 && d[4] == 12, "eq. 5: %d %d %d %d %d",
          d[0], d[1], d[2], d[3], d[4]);
}

static void test_target_durations(void)
{
    /* worked by hand: m = (4, 8, 12), s^2 = (1, 4, 1), L = 30:
     * rho = (30 - 24) / 6 = 1; d = floor(m + rho s^2 + .5) = (5, 12, 13): 30 */
    double m[3] = {4, 8, 12}, v[3] = {1, 4, 1};
    int d[3];
    CHECK(shg_dur_target(m, v, 3, 30, d) == 30, "total 30");
    CHECK(d[0] == 5 && d[1] == 12 && d[2] == 13, "rho = 1: %d %d %d", d[0], d[1], d[2]);
    /* L = 26: rho = 1/3, first estimate (4, 9, 12) = 25, one frame to add
     * where |rho - (d+1-m)/s^2| is least: state 0 |1/3 - 1| = 2/3, state 1
     * |1/3 - 2/4| = 1/6, state 2 |1/3 - 1| = 2/3 -> state 1 */
    CHECK(shg_dur_target(m, v, 3, 26, d) == 26, "total 26");
    CHECK(d[0] == 4 && d[1] == 10 && d[2] == 12, "one added to the flexible state: %d %d %d",
          d[0], d[1], d[2]);
    /* L = 20: rho = -2/3: floor(4 - .67 + .5) = 3, floor(8 - 2.67 + .5) = 5,
     * floor(12 - .67 + .5) = 11: 19; add one: candidates |-2/3 - 0| = 2/3,
     * |-2/3 - (-2/4)| = 1/6, |-2/3 - 0| = 2/3 -> state 1 */
    CHECK(shg_dur_target(m, v, 3, 20, d) == 20, "total 20");
    CHECK(d[0] == 3 && d[1] == 6 && d[2] == 11, "shortened: %d %d %d", d[0], d[1], d[2]);
    /* ties go to the earliest state: equal models, L = 3*5 + 1 */
    double me[3] = {5, 5, 5}, ve[3] = {2, 2, 2};
    CHECK(shg_dur_target(me, ve, 3, 16, d) == 16 && d[0] == 6 && d[1] == 5 && d[2] == 5,
          "tie: %d %d %d", d[0], d[1], d[2]);
    /* removal only where d > 1; a target under one frame a state gives 1 each */
    double ms[3] = {1, 1, 30}, vs[3] = {1, 1, 1};
    CHECK(shg_dur_target(ms, vs, 3, 3.4, d) == 3 && d[0] == 1 && d[1] == 1 && d[2] == 1, "min");
    CHECK(shg_dur_target(ms, vs, 3, 1, d) == 3, "below one a state");
    CHECK(shg_dur_target(ms, vs, 3, 5, d) == 5 && d[0] >= 1 && d[1] >= 1, "%d %d %d", d[0], d[1],
          d[2]);
    /* rounding of the target: 29.5 -> 30, 29.49 -> 29 */
    CHECK(shg_dur_target(m, v, 3, 29.5, d) == 30, "29.5 rounds up");
    CHECK(shg_dur_target(m, v, 3, 29.49, d) == 29, "29.49 rounds down");
}

static void test_label_parsing(void)
{
    shg_synth_label *l = NULL;
    int n = 0;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_labels_parse("  g 1\tc:0.8 3 4 p \n", 100, &l, &n, &e) == SHG_OK, "%s", e.msg);
    CHECK(n == 6 && !strcmp(l[2].label, "c") && l[2].seconds == 0.8 && l[0].seconds == 0, "parsed");
    free(l);
    static const struct {
        const char *text, *msg;
        shg_status st;
    } bad[] = {
        {"", "no labels", SHG_EINVAL},
        {"   ", "no labels", SHG_EINVAL},
        {"g a-b", "labels[1] 'a-b'", SHG_EINVAL},
        {"g c:", "positive number of seconds", SHG_EINVAL},
        {"g c:-1", "positive number", SHG_EINVAL},
        {"g c:1x", "'1x'", SHG_EINVAL},
        {"g c:nan", "positive number", SHG_EINVAL},
        {"g c:inf", "positive number", SHG_EINVAL},
        {"g c p 1", "more than 3", SHG_ELIMIT},
        {"abcdefghijabcdefghijabcdefghijabc", "labels[0] 'abcdefghij", SHG_EINVAL},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        shg_err_clear(&e);
        shg_status st = shg_labels_parse(bad[i].text, 3, &l, &n, &e);
        CHECK(st == bad[i].st, "'%s': status %d", bad[i].text, st);
        CHECK(strstr(e.msg, bad[i].msg) != NULL, "'%s': '%s' lacks '%s'", bad[i].text, e.msg,
              bad[i].msg);
        CHECK(l == NULL, "no result");
    }
}

static shg_model *model;
static shg_synth_ws *ws;

static shg_synth_result *run(const char *text, const shg_synth_opts *o, shg_err *e)
{
    shg_synth_label *l = NULL;
    int n = 0;
    shg_synth_result *r = NULL;
    if (shg_labels_parse(text, 1000, &l, &n, e) == SHG_OK)
        shg_synthesize(model, l, n, o, ws, &r, e);
    free(l);
    return r;
}

static void test_paper_request(void)
{
    model = util_train_default(NULL);
    shg_synth_ws_new(&ws);
    CHECK_NEED(model && ws, "the default model (test_paper_request)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_err e;
    shg_err_clear(&e);
    shg_synth_result *r = run("g 1 c 3 4 p", &o, &e);
    CHECK(r != NULL, "%s", e.msg);
    if (!r)
        return;
    /* the paper: 366 frames, about 12 s */
    CHECK(r->nframes > 300 && r->nframes < 440, "%d frames", r->nframes);
    CHECK(r->nseg == 6 && !strcmp(r->seg[0].context, "g-g+1") && !strcmp(r->seg[3].context, "c-3+4") &&
              !strcmp(r->seg[5].context, "4-p+p"),
          "contexts %s %s %s", r->seg[0].context, r->seg[3].context, r->seg[5].context);
    int sum = 0;
    for (int k = 0; k < 6; k++) {
        CHECK(r->seg[k].first == sum, "segment %d starts at %d", k, r->seg[k].first);
        for (int i = 0; i < 5; i++)
            sum += r->seg[k].dur[i];
        CHECK(r->seg[k].last == sum - 1, "segment %d ends at %d", k, r->seg[k].last);
    }
    CHECK(sum == r->nframes, "durations cover the frames");
    /* the unseen gestures look like what they are, at their middle frames */
    int mid3 = (r->seg[3].first + r->seg[3].last) / 2, mid1 = (r->seg[1].first + r->seg[1].last) / 2;
    const double *x3 = r->angles + (size_t)mid3 * SHG_NCHAN, *x1 = r->angles + (size_t)mid1 * SHG_NCHAN;
    CHECK(x3[shg_channel_find("middle_pip_x")] < 30 && x3[shg_channel_find("ring_pip_x")] < 35 &&
              x3[shg_channel_find("little_pip_x")] > 60,
          "3: middle and ring up, little folded (%.0f %.0f %.0f)", x3[22], x3[31], x3[40]);
    CHECK(x1[shg_channel_find("index_pip_x")] < 30 && x1[shg_channel_find("middle_pip_x")] > 60,
          "1: index up, middle folded (%.0f %.0f)", x1[13], x1[22]);
    /* smooth: no frame-to-frame jump above 25 degrees on any channel */
    double maxstep = 0;
    for (int t = 1; t < r->nframes; t++)
        for (int c = 0; c < SHG_NCHAN; c++) {
            double s = fabs(r->angles[(size_t)t * SHG_NCHAN + c] - r->angles[(size_t)(t - 1) * SHG_NCHAN + c]);
            maxstep = s > maxstep ? s : maxstep;
        }
    CHECK(maxstep < 25, "largest step %.1f deg", maxstep);
    shg_synth_result_free(r);
}

static void test_durations_and_speed(void)
{
    CHECK_NEED(model && ws, "the default model (test_paper_request)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_err e;
    shg_synth_result *a = run("g c p", &o, &e);
    o.speed = 2;
    shg_synth_result *b = run("g c p", &o, &e);
    o.speed = 1;
    shg_synth_result *c = run("g c:1.5 p", &o, &e);
    CHECK(a && b && c, "%s", e.msg);
    if (a && b && c) {
        CHECK(abs(b->nframes * 2 - a->nframes) <= 2, "speed 2: %d vs %d frames", b->nframes,
              a->nframes);
        CHECK(c->seg[1].last - c->seg[1].first + 1 == 45, "c lasts 1.5 s = 45 frames: %d",
              c->seg[1].last - c->seg[1].first + 1);
        CHECK(c->seg[0].last == a->seg[0].last, "g keeps its model duration");
    }
    shg_synth_result_free(a);
    shg_synth_result_free(b);
    shg_synth_result_free(c);
    /* limits and errors */
    o.max_frames = 50;
    CHECK(run("g c p", &o, &e) == NULL, "max frames");
    CHECK(strstr(e.msg, "over the limit of 50") != NULL, "%s", e.msg);
    o.max_frames = 0;
    CHECK(run("g 7 p", &o, &e) == NULL, "unknown label");
    CHECK(strstr(e.msg, "'7'") && strstr(e.msg, "g c p 1 3 4"), "lists the labels: %s", e.msg);
    o.speed = 0;
    CHECK(run("g", &o, &e) == NULL && strstr(e.msg, "speed"), "speed 0");
}

static void test_agrees_with_hts_on_its_pdfs(void)
{
    CHECK_NEED(model && ws, "the default model (test_paper_request)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.keep_pdf = 1;
    /* the MLPG solution itself: the contact constraints (which move the
     * thumb where it rests on the fingers) are tested in test_contact */
    o.allow_penetration = 1;
    shg_err e;
    for (int gv = 0; gv < 2; gv++) {
        /* plain MLPG on the pdfs it used (posture continuity included; no
         * limit is active here); GV as hts_engine_API does it is the
         * paper's method (the default bounds its target, synth.h) */
        o.gv = gv;
        o.mode = gv ? SHG_SYNTH_PAPER : SHG_SYNTH_MLPG;
        shg_synth_result *r = run("g 1 c 3 4 p", &o, &e);
        CHECK(r && r->pdf, "%s", e.msg);
        if (!r || !r->pdf) {
            shg_synth_result_free(r);
            continue;
        }
        int T = r->nframes, M = SHG_NCHAN;
        double *mean = malloc((size_t)T * 3 * M * sizeof *mean), *var = malloc((size_t)T * 3 * M * sizeof *var);
        for (int t = 0; t < T; t++)
            for (int k = 0; k < 3 * M; k++) {
                mean[(size_t)t * 3 * M + k] = r->pdf[(size_t)t * 6 * M + k];
                var[(size_t)t * 3 * M + k] = r->pdf[(size_t)t * 6 * M + 3 * M + k];
            }
        double *xh = malloc((size_t)T * M * sizeof *xh);
        const double *gvm, *gvv;
        shg_model_gv(model, &gvm, &gvv);
        double gp[45];
        for (int c = 0; c < M; c++)
            gp[c] = 1 / gvv[c];
        hts_input h;
        CHECK(hts_input_build(&h, shg_model_windows(model), T, M, mean, var, gv ? gvm : NULL,
                              gv ? gp : NULL),
              "build");
        CHECK(hts_run(&h, T, M, xh), "run");
        double rel = check_max_rel(r->angles, xh, (size_t)T * M);
        CHECK(rel < 1e-9, "gv %d: relative difference to hts_engine_API %.3g", gv, rel);
        hts_input_free(&h);
        free(mean), free(var), free(xh);
        shg_synth_result_free(r);
    }
}

static void test_formats(void)
{
    CHECK_NEED(model && ws, "the default model (test_paper_request)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.keep_pdf = 1;
    shg_err e;
    shg_synth_result *r = run("g 3 p", &o, &e);
    if (!r)
        return;
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 26);
    CHECK(shg_result_write(r, "v1", SHG_FMT_JSON, 3, &b) == SHG_OK, "json");
    json_error_t je;
    json_t *doc = json_loadb(b.data, b.len, 0, &je);
    CHECK(doc != NULL, "valid JSON: %s", je.text);
    if (doc) {
        CHECK(json_integer_value(json_object_get(doc, "frames")) == r->nframes, "frames");
        CHECK(json_array_size(json_object_get(doc, "angles")) == (size_t)r->nframes, "angles");
        CHECK(json_array_size(json_array_get(json_object_get(doc, "angles"), 0)) == 45, "45");
        CHECK(json_array_size(json_object_get(doc, "channels")) == 45, "channels");
        json_t *s1 = json_array_get(json_object_get(doc, "segments"), 1);
        CHECK(!strcmp(json_string_value(json_object_get(s1, "context")), "g-3+p"), "context");
        CHECK(!strcmp(json_string_value(json_object_get(doc, "model")), "v1"), "model version");
        double a0 = json_number_value(json_array_get(json_array_get(json_object_get(doc, "angles"), 5), 13));
        CHECK(fabs(a0 - r->angles[5 * 45 + 13]) <= 0.0005 + 1e-12, "value %g vs %g", a0,
              r->angles[5 * 45 + 13]);
        json_decref(doc);
    }
    shg_dbuf_clear(&b);
    shg_dbuf_init(&b, 1 << 26);
    CHECK(shg_result_write(r, "v1", SHG_FMT_F32, 3, &b) == SHG_OK, "f32");
    CHECK(b.len == (size_t)r->nframes * 45 * 4, "f32 size %zu", b.len);
    float f;
    memcpy(&f, b.data + 4 * (7 * 45 + 20), 4);
    CHECK(fabs(f - r->angles[7 * 45 + 20]) < 1e-4 * (1 + fabs(f)), "f32 value");
    shg_dbuf_clear(&b);
    shg_dbuf_init(&b, 1 << 26);
    CHECK(shg_result_write(r, "v1", SHG_FMT_PDF, 3, &b) == SHG_OK, "pdf");
    CHECK(b.len == (size_t)r->nframes * 270 * 4, "pdf size %zu", b.len);
    /* frame 0: delta variances unobserved (+inf), static variances finite */
    memcpy(&f, b.data + 4 * (135 + 45), 4);
    CHECK(isinf(f), "frame 0 delta variance is +inf");
    memcpy(&f, b.data + 4 * (270 * 3 + 135 + 45), 4);
    CHECK(isfinite(f) && f > 0, "frame 3 delta variance finite");
    shg_dbuf_clear(&b);
    shg_dbuf_init(&b, 1 << 26);
    CHECK(shg_result_write(r, "v1", SHG_FMT_CSV, 2, &b) == SHG_OK, "csv");
    int lines = 0;
    for (size_t i = 0; i < b.len; i++)
        lines += b.data[i] == '\n';
    CHECK(lines == r->nframes + 1, "csv lines");
    shg_dbuf_clear(&b);
    shg_dbuf_init(&b, 1 << 26);
    CHECK(shg_result_write(r, "v1", SHG_FMT_BVH, 4, &b) == SHG_OK, "bvh");
    shg_bvh *bv = NULL;
    CHECK(shg_bvh_parse(b.data, b.len, &bv, &e) == SHG_OK && bv->nframes == r->nframes, "bvh parses");
    shg_bvh_free(bv);
    shg_dbuf_clear(&b);
    shg_format fm;
    CHECK(shg_format_parse("f32", &fm) && fm == SHG_FMT_F32 && !shg_format_parse("wav", &fm), "names");
    shg_synth_result_free(r);
}

static void test_baselines(void)
{
    CHECK_NEED(model && ws, "the default model (test_paper_request)");
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    shg_err e;
    o.mode = SHG_SYNTH_MEANS;
    shg_synth_result *m = run("g 1 c", &o, &e);
    o.mode = SHG_SYNTH_KEYPOSE;
    shg_synth_result *k = run("g 1 c", &o, &e);
    CHECK(m && k, "%s", e.msg);
    if (m && k) {
        /* state means are piecewise constant: some frame-to-frame step is large */
        double big = 0;
        for (int t = 1; t < m->nframes; t++) {
            double s = fabs(m->angles[t * 45 + 13] - m->angles[(t - 1) * 45 + 13]);
            big = s > big ? s : big;
        }
        CHECK(big > 10, "means jump (%.1f)", big);
        int c1 = (k->seg[1].first + k->seg[1].last) / 2;
        CHECK(k->angles[c1 * 45 + 13] < 30, "key pose of 1 at its middle frame");
    }
    shg_synth_result_free(m);
    shg_synth_result_free(k);
}

int main(void)
{
    static const check_test tests[] = {T(test_default_durations), T(test_target_durations),
                                       T(test_label_parsing),     FIXTURE(test_paper_request),
                                       T(test_durations_and_speed), T(test_agrees_with_hts_on_its_pdfs),
                                       T(test_formats),           T(test_baselines)};
    int rc = check_run("synth", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_synth_ws_free(ws);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return rc;
}
