/* test_shapes.c - hand shapes (docs/hand-shapes.md): the notation and the
 * table, the questions generated from the states, the protocol, the
 * default model generating every shape and compositions of them, warnings
 * and strict for states a model never trained on, and the trainer's
 * refusals. */
#include <jansson.h>
#include <math.h>

#include "check.h"
#include "hand_volume.h"
#include "labels.h"
#include "motion.h"
#include "pinch.h"
#include "request.h"
#include "shape_json.h"
#include "shapes.h"
#include "sim.h"
#include "synth.h"
#include "synth_util.h"
#include "train.h"
#include "train_util.h"

static shg_model *model; /* the protocol's model (as build/default.shg) */
static shg_model *gcp;   /* trained on g, c, p only, with the shape table */
static shg_synth_ws *ws;

static shg_synth_result *run(const shg_model *m, const char *text, const shg_synth_opts *o,
                             shg_err *e)
{
    return util_synth(m, ws, text, o, e);
}

static void test_table(void)
{
    shg_shapes *t = NULL;
    shg_err e = {0};
    CHECK(shg_shapes_builtin(&t, &e) == SHG_OK, "built-in table: %s", e.msg);
    if (!t)
        return;
    CHECK(t->n >= 30, "%d shapes", t->n);
    /* the paper's six, with their states */
    static const struct {
        const char *name, *code;
    } six[] = {{"g", "OFFFFT"}, {"c", "OEEFFS"}, {"p", "SEEEES"},
               {"1", "OEFFFT"}, {"3", "OEEEFS"}, {"4", "PEEEES"}};
    for (int i = 0; i < 6; i++) {
        const shg_shape *s = shg_shapes_find(t, six[i].name);
        CHECK(s && !strcmp(s->code, six[i].code), "%s is %s", six[i].name, s ? s->code : "absent");
    }
    /* what a dialogue agent asks for */
    static const char *const want[] = {"rest", "point", "thumbs_up", "ok", "pinch", "v",   "flat",
                                       "fist", "claw",  "0",         "5",  "9",     "open"};
    for (size_t i = 0; i < sizeof want / sizeof *want; i++)
        CHECK(shg_shapes_find(t, want[i]) != NULL, "shape %s", want[i]);
    /* every base pose is free of interpenetration */
    for (int i = 0; i < t->n; i++) {
        double pose[SHG_NCHAN];
        shg_shape_pose(&t->v[i], pose);
        double cl = shg_hand_clearances(shg_skeleton_default(), pose, 1e9, NULL, NULL);
        CHECK(cl >= -0.3, "%s: base pose %.2f mm inside itself", t->v[i].name, -cl);
    }
    /* the protocol: at most ten shapes of the table, every state of every
     * slot at least once, without 4 (the paper's held-out pattern) */
    CHECK(SHG_SIM_PROTOCOL_N <= 10, "%d protocol shapes", SHG_SIM_PROTOCOL_N);
    for (int slot = 0; slot < SHG_SHAPE_SLOTS; slot++)
        for (int st = 0; st < shg_state_count(slot); st++) {
            int shown = 0;
            for (int k = 0; k < SHG_SIM_PROTOCOL_N; k++) {
                const shg_shape *s = shg_shapes_find(t, shg_sim_protocol[k]);
                shown |= s && s->code[slot] == shg_state_code(slot, st);
            }
            CHECK(shown, "the protocol shows the %s state %s", shg_slot_name(slot),
                  shg_state_name(slot, st));
        }
    for (int k = 0; k < SHG_SIM_PROTOCOL_N; k++)
        CHECK(strcmp(shg_sim_protocol[k], "4") && shg_shapes_find(t, shg_sim_protocol[k]),
              "protocol shape %s", shg_sim_protocol[k]);
    /* written and read back: the same table */
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_shapes *t2 = NULL;
    CHECK(shg_shapes_write(t, &b) == SHG_OK && shg_shapes_parse(b.data, b.len, &t2, &e) == SHG_OK,
          "round trip: %s", e.msg);
    for (int i = 0; t2 && i < t->n; i++) {
        double a[SHG_NCHAN], c[SHG_NCHAN];
        shg_shape_pose(&t->v[i], a);
        shg_shape_pose(&t2->v[i], c);
        CHECK(!strcmp(t->v[i].name, t2->v[i].name) && !memcmp(a, c, sizeof a), "shape %d", i);
    }
    shg_dbuf_clear(&b);
    shg_shapes_free(t2);
    shg_shapes_free(t);
}

static void test_parse_errors(void)
{
    static const struct {
        const char *text, *says;
    } cases[] = {
        {"g over folded folded folded folded\n", "line 1: a shape is NAME"},
        {"# c\n\ng over folded folded folded fist together\n", "line 3: shape 'g': little state 'fist' is unknown (one of ext, bent"},
        {"g up folded folded folded folded together\n", "thumb state 'up' is unknown (one of side, along"},
        {"g over folded folded folded folded wide\n", "spread state 'wide' is unknown (one of spread, together)"},
        {"g over folded folded folded folded together 1,2,3\n", "line 1: the abduction '1,2,3' is not four numbers"},
        {"g over folded folded folded folded together 1,2,3,90\n", "little's abduction 90 is outside"},
        {"g over folded folded folded folded together\ng side ext ext ext ext spread\n", "line 2: shape 'g' is defined twice"},
        {"g-1 over folded folded folded folded together\n", "is not 1..31 characters"},
        {"# nothing\n", "no shapes in the table"},
        {"g over folded\0 folded folded folded together\n", "line 1: a NUL byte"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        shg_shapes *t = NULL;
        shg_err e = {0};
        size_t len = strlen(cases[i].text);
        if (i == sizeof cases / sizeof *cases - 1)
            len = 46;
        shg_status st = shg_shapes_parse(cases[i].text, len, &t, &e);
        CHECK(st == SHG_EINVAL && !t && strstr(e.msg, cases[i].says), "case %zu: '%s' lacks '%s'", i,
              e.msg, cases[i].says);
        shg_shapes_free(t);
    }
}

/* The questions are globs over the full context; each state's question
 * answers from the states alone, for shapes of the table and of no table. */
static void test_questions(void)
{
    shg_shapes *t = NULL;
    shg_err e = {0};
    shg_shapes_builtin(&t, &e);
    CHECK_NEED(t, "the table");
    for (int s = 0; s <= SHG_NFINGERS; s++) {
        shg_qset *q = NULL;
        CHECK(shg_shapes_questions(s, &q, &e) == SHG_OK && q && q->n > 10, "stream %d: %s", s,
              e.msg);
        if (!q)
            continue;
        /* they print as HTS question sets and read back */
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 20);
        shg_qset *q2 = NULL;
        CHECK(shg_qset_write(q, &b) == SHG_OK && shg_qset_parse(b.data, b.len, &q2, &e) == SHG_OK &&
                  q2->n == q->n,
              "stream %d in HTS syntax: %s", s, e.msg);
        shg_qset_free(q2);
        shg_dbuf_clear(&b);
        if (s == SHG_NFINGERS) {
            shg_qset_free(q);
            continue;
        }
        /* "C-Index_Hooked" matches exactly the contexts whose current
         * index is hooked, "L-..." the previous shape's */
        for (int st = 0; st < shg_state_count(s); st++) {
            const char *sn = shg_state_name(s, st), *fn = shg_slot_name(s);
            char cname[64], lname[64];
            snprintf(cname, sizeof cname, "C-%c%s_%c%s", fn[0] - 32, fn + 1, sn[0] - 32, sn + 1);
            snprintf(lname, sizeof lname, "L-%c%s_%c%s", fn[0] - 32, fn + 1, sn[0] - 32, sn + 1);
            const shg_question *qc = NULL, *ql = NULL;
            for (int k = 0; k < q->n; k++) {
                if (!strcmp(q->q[k].name, cname))
                    qc = &q->q[k];
                if (!strcmp(q->q[k].name, lname))
                    ql = &q->q[k];
            }
            CHECK(qc && ql, "questions %s and %s", cname, lname);
            if (!qc || !ql)
                continue;
            for (int i = 0; i < t->n; i++) {
                const shg_shape *a = &t->v[i], *b2 = &t->v[(i + 7) % t->n];
                char ctx[SHG_CONTEXT_MAX];
                shg_shape_context(b2, a, NULL, ctx);
                int want = a->code[s] == shg_state_code(s, st);
                int wantl = b2->code[s] == shg_state_code(s, st);
                CHECK(shg_question_match(qc, ctx) == want && shg_question_match(ql, ctx) == wantl,
                      "%s / %s on %s", cname, lname, ctx);
            }
        }
        shg_qset_free(q);
    }
    /* a context: labels, then the codes (the edge: the shape itself) */
    char ctx[SHG_CONTEXT_MAX];
    shg_shape_context(NULL, shg_shapes_find(t, "g"), shg_shapes_find(t, "1"), ctx);
    CHECK(!strcmp(ctx, "g-g+1/L:OFFFFT/C:OFFFFT/R:OEFFFT"), "context %s", ctx);
    char p[SHG_LABEL_MAX], c[SHG_LABEL_MAX], n[SHG_LABEL_MAX];
    CHECK(shg_context_split(ctx, p, c, n) == SHG_OK && !strcmp(p, "g") && !strcmp(c, "g") &&
              !strcmp(n, "1"),
          "split of a full context: %s %s %s", p, c, n);
    shg_shapes_free(t);
}

/* docs/hand-shapes.md's table of state angles is the code's. */
static void test_docs_agree(void)
{
    FILE *f = fopen("docs/hand-shapes.md", "r");
    CHECK_NEED(f, "docs/hand-shapes.md");
    char line[512];
    int rows = 0;
    while (fgets(line, sizeof line, f)) {
        char slot[16], state[16];
        double a[9], sd;
        int nr;
        if (sscanf(line, "| %15[a-z] | %15[a-z] | %n", slot, state, &nr) != 2)
            continue;
        int s = !strcmp(slot, "thumb") ? SHG_THUMB : !strcmp(slot, "finger") ? SHG_INDEX : -1;
        if (s < 0)
            continue;
        const char *q = line + nr;
        int got;
        if (s == SHG_THUMB)
            got = sscanf(q, "%lf, %lf, %lf | %lf, %lf, %lf | %lf, %lf, %lf | %lf", &a[0], &a[1],
                         &a[2], &a[3], &a[4], &a[5], &a[6], &a[7], &a[8], &sd);
        else
            got = sscanf(q, "spread, %lf, %lf | %lf, %lf, %lf | %lf, %lf, %lf | %lf", &a[1], &a[2],
                         &a[3], &a[4], &a[5], &a[6], &a[7], &a[8], &sd) + 1;
        if (got != 10)
            continue; /* the notation table's rows */
        int st = shg_state_find(s, state);
        double csd;
        const double *ca = st >= 0 ? shg_state_angles(s, st, &csd) : NULL;
        CHECK(ca, "the doc's state %s %s exists", slot, state);
        if (!ca)
            continue;
        int same = csd == sd;
        for (int k = s == SHG_THUMB ? 0 : 1; k < 9; k++)
            same &= ca[k] == a[k];
        CHECK(same, "docs/hand-shapes.md: %s %s has the code's angles", slot, state);
        rows++;
    }
    fclose(f);
    CHECK(rows == shg_state_count(SHG_THUMB) + shg_state_count(SHG_INDEX), "%d state rows", rows);
}

static void setup(void)
{
    shg_err e = {0};
    CHECK(shg_synth_ws_new(&ws) == SHG_OK, "workspace");
    /* the default model: the shape protocol as `shigusa simulate --seed 1`
     * records it (sim.c: seed 1 * 1000003 + 11) */
    model = util_train_protocol(&e);
    CHECK(model != NULL, "the protocol's model: %s", e.msg);
    /* g, c, p only, with the shape table (the paper's experiment) */
    const char *gcp_seq[100];
    shg_sim_train_sequence(1, 100, gcp_seq);
    gcp = util_train_shapes(gcp_seq, 100, 1000004, &e);
    CHECK(gcp != NULL, "g c p model: %s", e.msg);
}

/* Hold pose of label lab in "rest LAB rest": the mean over the central
 * half of its segment. */
static int hold_of(const shg_model *m, const char *lab, const shg_shapes *extra,
                   double pose[SHG_NCHAN])
{
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.shapes = extra;
    char text[128];
    snprintf(text, sizeof text, "rest %s rest", lab);
    shg_err e;
    shg_synth_result *r = run(m, text, &o, &e);
    if (!r)
        return 0;
    const shg_synth_segment *s = &r->seg[1];
    int n = s->last - s->first + 1, lo = s->first + n / 4, hi = s->last - n / 4;
    memset(pose, 0, SHG_NCHAN * sizeof *pose);
    for (int t = lo; t <= hi; t++)
        for (int c = 0; c < SHG_NCHAN; c++)
            pose[c] += r->angles[(size_t)t * SHG_NCHAN + c] / (hi - lo + 1);
    shg_synth_result_free(r);
    return 1;
}

static double finger_rms(const double *a, const double *b, int f)
{
    double s = 0;
    for (int c = 9 * f; c < 9 * f + 9; c++)
        s += (a[c] - b[c]) * (a[c] - b[c]);
    return sqrt(s / 9);
}

/* Every shape of the table synthesizes, begins and ends at rest, without
 * interpenetration; a shape composed in a request from the states of two
 * holds each finger within 6 degrees of its source's hold. */
static void test_every_shape_and_composed(void)
{
    CHECK_NEED(model && ws && shg_model_shapes(model), "the default model with a shape table");
    const shg_shapes *t = shg_model_shapes(model);
    CHECK(t->n >= 30, "%d shapes in the model", t->n);
    int trained = 0;
    for (int i = 0; i < t->n; i++)
        trained += shg_model_label_trained(model, t->v[i].name);
    CHECK(trained <= 10, "trained on %d shapes", trained);
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    for (int i = 0; i < t->n; i++) {
        char text[96];
        snprintf(text, sizeof text, "rest %s rest", t->v[i].name);
        shg_err e;
        shg_synth_result *r = run(model, text, &o, &e);
        CHECK(r && r->nseg == 3, "%s: %s", t->v[i].name, e.msg);
        if (!r)
            continue;
        shg_contact_stats c;
        shg_contact_stats_of(r->angles, r->nframes, &c);
        CHECK(c.pen_frames == 0, "%s: %ld frames penetrate", t->v[i].name, c.pen_frames);
        shg_synth_result_free(r);
    }
    /* compositions: thumb, middle, ring, little and spread of A, the index
     * of B */
    static const char *const pairs[][2] = {{"g", "p"},     {"ily", "claw"}, {"b", "0"},
                                           {"rest", "1"},  {"4", "bent_flat"}, {"3", "9"},
                                           {"horns", "ok"}, {"cup", "c"}, {"ok", "p"}, {"0", "g"}};
    for (size_t k = 0; k < sizeof pairs / sizeof *pairs; k++) {
        const shg_shape *A = shg_shapes_find(t, pairs[k][0]), *B = shg_shapes_find(t, pairs[k][1]);
        CHECK(A && B, "%s and %s", pairs[k][0], pairs[k][1]);
        if (!A || !B)
            continue;
        const char *st[SHG_SHAPE_SLOTS];
        for (int s = 0; s < SHG_SHAPE_SLOTS; s++)
            st[s] = shg_state_name(s, shg_state_of_code(s, (s == SHG_INDEX ? B : A)->code[s]));
        shg_shapes *mine = NULL;
        shg_shapes_copy(NULL, &mine);
        shg_shape x;
        shg_err e = {0};
        CHECK(shg_shape_make("mine", st, NULL, &x, &e) == SHG_OK && shg_shapes_put(mine, &x) == 0,
              "%s", e.msg);
        double pc[SHG_NCHAN], pa[SHG_NCHAN], pb[SHG_NCHAN];
        int ok = hold_of(model, "mine", mine, pc) && hold_of(model, A->name, NULL, pa) &&
                 hold_of(model, B->name, NULL, pb);
        CHECK(ok, "holds of mine, %s, %s", A->name, B->name);
        for (int f = 0; ok && f < SHG_NFINGERS; f++) {
            double d = finger_rms(pc, f == SHG_INDEX ? pb : pa, f);
            CHECK(d < 6, "%s with the index of %s: %s %.1f deg from its source", A->name, B->name,
                  shg_finger_name(f), d);
        }
        shg_shapes_free(mine);
    }
}

/* Clearance (mm) between the thumb's and the index's distal phalanges at
 * frame t. */
static double pinch_gap(const double *frames, int t)
{
    double cl[SHG_NPAIRS];
    shg_hand_clearances(shg_skeleton_default(), frames + (size_t)t * SHG_NCHAN, 1e9, cl, NULL);
    return cl[shg_pinch_pair()];
}

/* A pinch touches: the simulator's recording and the generated motion
 * hold the thumb's tip on the index's through the hold (pinch.h), and
 * nothing passes through anything. */
static void test_pinch_holds(void)
{
    CHECK_NEED(model && ws, "the default model (setup)");
    CHECK(shg_pinch_pair() >= 0, "the pair thumb distal - index distal");
    static const char *const pinches[] = {"ok", "0", "pinch", "7"};
    shg_sim_params p;
    shg_sim_default_params(&p);
    for (size_t i = 0; i < sizeof pinches / sizeof *pinches; i++) {
        const char *seq[5] = {"rest", pinches[i], "p", pinches[i], "rest"};
        shg_recording *r = NULL;
        shg_err e = {0};
        CHECK(shg_sim_perform(&p, 9 + i, seq, 5, &r, &e) == SHG_OK, "%s", e.msg);
        for (int k = 1; r && k < 4; k += 2) {
            int mid = (r->seg[k].start + r->seg[k].end) / 2;
            double g = pinch_gap(r->frames, mid);
            CHECK(g >= 0 && g < 0.2, "recorded %s: %.2f mm between thumb and index tips", pinches[i], g);
        }
        shg_recording_free(r);
        char text[64];
        snprintf(text, sizeof text, "rest %s p %s rest", pinches[i], pinches[i]);
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        shg_synth_result *x = run(model, text, &o, &e);
        CHECK(x != NULL, "%s", e.msg);
        for (int k = 1; x && k < 4; k += 2) {
            const shg_synth_segment *s = &x->seg[k];
            int h = 0, a = s->first;
            for (int j = 1; j < SHG_NSTATE; j++)
                if (s->dur[j] > s->dur[h])
                    h = j;
            for (int j = 0; j < h; j++)
                a += s->dur[j];
            double worst = 0;
            for (int t = a + 4; t < a + s->dur[h] - 4; t++)
                worst = fmax(worst, fabs(pinch_gap(x->angles, t) - SHG_PINCH_GAP));
            CHECK(worst < 0.05, "generated %s: the hold's gap within %.3f mm of the contact",
                  pinches[i], worst);
        }
        if (x) {
            shg_contact_stats c;
            shg_contact_stats_of(x->angles, x->nframes, &c);
            CHECK(c.pen_frames == 0, "%s: %ld frames penetrate", pinches[i], c.pen_frames);
            CHECK(shg_motion_max_step(x->angles, x->nframes) < 15, "%s: largest step %.1f deg",
                  pinches[i], shg_motion_max_step(x->angles, x->nframes));
        }
        shg_synth_result_free(x);
        /* unconstrained (allow_penetration): the contact is not held */
        o.allow_penetration = 1;
        x = run(model, text, &o, &e);
        if (x) {
            const shg_synth_segment *s = &x->seg[1];
            double g = pinch_gap(x->angles, (s->first + s->last) / 2);
            CHECK(fabs(g - SHG_PINCH_GAP) > 0.01, "without the contact model the gap is the "
                  "MLPG's own (%.2f mm)", g);
        }
        shg_synth_result_free(x);
    }
}

/* A request's shapes, warnings for states the model never trained on and
 * strict, through the request parser. */
static void test_request_shapes(void)
{
    CHECK_NEED(model && gcp, "the models (setup)");
    shg_request_limits lim = {1000, 60, 100000, 4};
    static const struct {
        const char *body;
        int status;
        const char *pointer, *says;
    } bad[] = {
        {"{\"labels\":\"m\",\"shapes\":[1]}", 422, "/shapes", "an object of named shapes"},
        {"{\"labels\":\"m\",\"shapes\":{\"m\":{\"fingers\":{\"thumb\":\"side\"}}}}", 422,
         "/shapes/m/fingers/index", "the index's state must be one of ext, bent"},
        {"{\"labels\":\"m\",\"shapes\":{\"m\":{\"fingers\":{\"thumb\":\"side\",\"index\":\"ext\","
         "\"middle\":\"ext\",\"ring\":\"ext\",\"little\":\"ext\"},\"spread\":\"wide\"}}}",
         422, "/shapes/m/spread", "the spread's state must be one of spread, together"},
        {"{\"labels\":\"m\",\"shapes\":{\"m\":{\"fingers\":{\"thumb\":\"side\",\"index\":\"ext\","
         "\"middle\":\"ext\",\"ring\":\"ext\",\"little\":\"ext\",\"toe\":\"ext\"},\"spread\":"
         "\"spread\"}}}",
         422, "/shapes/m/fingers", "unknown finger"},
        {"{\"labels\":\"m\",\"shapes\":{\"a-b\":{}}}", 422, "/shapes/a-b", "1..31 characters"},
        {"{\"labels\":\"m\",\"shapes\":{\"m\":{\"fingers\":{\"thumb\":\"side\",\"index\":\"ext\","
         "\"middle\":\"ext\",\"ring\":\"ext\",\"little\":\"ext\"},\"spread\":\"spread\","
         "\"abduction\":[1,2]}}}",
         422, "/shapes/m/abduction", "4 numbers"},
        {"{\"labels\":\"wave\"}", 422, "/labels", "not known to the model (nor a shape of the request"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        shg_synth_request rq;
        shg_problem p;
        int rc = shg_request_parse_synth(bad[i].body, strlen(bad[i].body), "application/json", NULL,
                                         &lim, model, &rq, &p);
        CHECK(rc == bad[i].status && !strcmp(p.pointer, bad[i].pointer) && strstr(p.detail, bad[i].says),
              "case %zu: %d %s '%s'", i, rc, p.pointer, p.detail);
        if (!rc)
            shg_synth_request_clear(&rq);
    }
    /* a good one: the shape is known for this request only */
    const char *good = "{\"labels\":\"rest mine rest\",\"shapes\":{\"mine\":{\"fingers\":{\"thumb\":"
                       "\"side\",\"index\":\"ext\",\"middle\":\"folded\",\"ring\":\"folded\","
                       "\"little\":\"ext\"},\"spread\":\"spread\"}}}";
    shg_synth_request rq;
    shg_problem p;
    int rc = shg_request_parse_synth(good, strlen(good), "application/json", NULL, &lim, model, &rq,
                                     &p);
    CHECK(rc == 0 && rq.shapes && rq.opts.shapes == rq.shapes && !rq.warnings, "%d %s", rc,
          rc ? p.detail : "");
    if (!rc) {
        shg_err e;
        shg_synth_result *r = NULL;
        CHECK(shg_synthesize(model, rq.labels, rq.n, &rq.opts, ws, &r, &e) == SHG_OK, "%s", e.msg);
        shg_synth_result_free(r);
        shg_synth_request_clear(&rq);
    }
    /* the g c p model never saw a thumb in the palm: 4 has a warning naming
     * the finger and the state; with strict, 422 */
    const char *four = "{\"labels\":\"g 4 p\",\"format\":\"json\"}";
    rc = shg_request_parse_synth(four, strlen(four), "application/json", NULL, &lim, gcp, &rq, &p);
    CHECK(rc == 0 && rq.warnings && strstr(rq.warnings, "labels[1] '4': the thumb state 'palm'"),
          "warning: %s", rc ? p.detail : rq.warnings ? rq.warnings : "none");
    if (!rc) {
        json_t *w = json_loads(rq.warnings, 0, NULL);
        CHECK(json_is_array(w) && json_array_size(w) == 1, "one warning, a JSON array");
        json_decref(w);
        shg_err e;
        shg_synth_result *r = NULL;
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 24);
        rq.out.warnings = rq.warnings;
        CHECK(shg_synthesize(gcp, rq.labels, rq.n, &rq.opts, ws, &r, &e) == SHG_OK &&
                  shg_result_write_ex(r, "v", SHG_FMT_JSON, 3, &rq.out, &b) == SHG_OK,
              "generated anyway: %s", e.msg);
        json_t *doc = json_loadb(b.data, b.len, 0, NULL);
        CHECK(doc && json_array_size(json_object_get(doc, "warnings")) == 1 &&
                  json_array_size(json_object_get(doc, "segments")) == 3,
              "the answer carries the warning");
        json_decref(doc);
        shg_dbuf_clear(&b);
        shg_synth_result_free(r);
        shg_synth_request_clear(&rq);
    }
    const char *strict = "{\"labels\":\"g 4 p\",\"strict\":true}";
    rc = shg_request_parse_synth(strict, strlen(strict), "application/json", NULL, &lim, gcp, &rq, &p);
    CHECK(rc == 422 && !strcmp(p.type, "unseen-state") && strstr(p.detail, "thumb state 'palm'"),
          "strict: %d %s", rc, p.detail);
    if (!rc)
        shg_synth_request_clear(&rq);
    /* GET /v1/shapes' body for the g c p model */
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 22);
    CHECK(shg_shapes_list_json(gcp, &b) == SHG_OK, "list");
    json_t *doc = json_loadb(b.data, b.len, 0, NULL);
    json_t *arr = json_object_get(doc, "shapes");
    CHECK(json_array_size(arr) >= 30, "%zu shapes listed", json_array_size(arr));
    size_t i;
    json_t *s;
    int checked = 0;
    json_array_foreach(arr, i, s)
    {
        const char *nm = json_string_value(json_object_get(s, "name"));
        json_t *seen = json_object_get(s, "seen");
        if (nm && !strcmp(nm, "4")) {
            CHECK(!json_is_true(json_object_get(seen, "thumb")) &&
                      json_is_true(json_object_get(seen, "index")) &&
                      !json_is_true(json_object_get(s, "trained")) &&
                      !strcmp(json_string_value(json_object_get(json_object_get(s, "fingers"), "thumb")), "palm"),
                  "4: thumb unseen, index seen, not trained");
            checked++;
        }
        if (nm && !strcmp(nm, "g")) {
            CHECK(json_is_true(json_object_get(s, "all_seen")) && json_is_true(json_object_get(s, "trained")),
                  "g: trained");
            checked++;
        }
    }
    CHECK(checked == 2, "4 and g listed");
    json_decref(doc);
    shg_dbuf_clear(&b);
}

/* The trainer refuses labels that are not shapes, naming them and the fix. */
static void test_training_refusals(void)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    const char *seq[12];
    shg_sim_train_sequence(3, 12, seq);
    shg_recording *r = NULL;
    shg_err e = {0};
    CHECK(shg_sim_perform(&p, 5, seq, 12, &r, &e) == SHG_OK, "%s", e.msg);
    CHECK_NEED(r, "a recording");
    static const char *const rename[3][2] = {{"g", "fist_mine"}, {"c", "peace"}, {"p", "open_hand"}};
    for (int k = 0; k < r->nseg; k++)
        for (int j = 0; j < 3; j++)
            if (!strcmp(r->seg[k].label, rename[j][0])) {
                snprintf(r->seg[k].label, SHG_LABEL_MAX, "%s", rename[j][1]);
                break;
            }
    shg_shapes *t = NULL;
    shg_qset *qs[SHG_NSTREAM + 1] = {0};
    shg_train_opts o;
    CHECK(util_shape_training(&o, &t, qs, &e) == SHG_OK, "setup with generated questions: %s", e.msg);
    shg_model *m = NULL;
    shg_status st = shg_train(&r, 1, &o, &m, NULL, &e);
    CHECK(st == SHG_EINVAL && !m && strstr(e.msg, "not in the shape table") &&
              strstr(e.msg, "'fist_mine'") && strstr(e.msg, "'peace'") &&
              strstr(e.msg, "'open_hand'") && strstr(e.msg, "docs/hand-shapes.md"),
          "refused: %s", e.msg);
    shg_model_free(m);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(qs[s]);
    shg_shapes_free(t);
    shg_recording_free(r);
}

int main(void)
{
    static const check_test tests[] = {T(test_table),     T(test_parse_errors),
                                       T(test_questions), T(test_docs_agree),
                                       FIXTURE(setup),    T(test_every_shape_and_composed),
                                       T(test_pinch_holds),
                                       T(test_request_shapes), T(test_training_refusals)};
    int rc = check_run("shapes", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_model_free(gcp);
    shg_synth_ws_free(ws);
    return rc;
}
