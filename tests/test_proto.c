/* test_proto.c - request parsing and problem documents, without a server. */
#include <jansson.h>

#include "check.h"
#include "request.h"

static const shg_request_limits lim = {10, 30, 5000, 4};

static int parse(const char *body, const char *ct, const char *accept, shg_synth_request *r,
                 shg_problem *p)
{
    return shg_request_parse_synth(body, strlen(body), ct, accept, &lim, NULL, r, p);
}

static void test_good(void)
{
    shg_synth_request r;
    shg_problem p;
    CHECK(parse("{\"labels\":\"g 1 c:0.5\",\"speed\":2,\"gv\":true,\"precision\":2}",
                "application/json; charset=utf-8", NULL, &r, &p) == 0,
          "%s", p.detail);
    CHECK(r.n == 3 && r.labels[2].seconds == 0.5 && r.opts.speed == 2 && r.opts.gv &&
              r.precision == 2 && r.format == SHG_FMT_JSON && r.opts.max_frames == 5000,
          "fields");
    shg_synth_request_clear(&r);
    CHECK(parse("{\"labels\":[\"g\",{\"label\":\"p\",\"duration\":1}],\"format\":\"f32\"}",
                "application/json", "text/csv", &r, &p) == 0,
          "%s", p.detail);
    CHECK(r.n == 2 && r.labels[1].seconds == 1 && r.format == SHG_FMT_F32, "format field wins");
    shg_synth_request_clear(&r);
    CHECK(parse("{\"labels\":\"g\"}", "application/json", "text/html, text/csv;q=0.9", &r, &p) == 0 &&
              r.format == SHG_FMT_CSV,
          "Accept picks csv");
    shg_synth_request_clear(&r);
    CHECK(parse("{\"labels\":\"g\",\"format\":\"pdf\"}", "application/json", NULL, &r, &p) == 0 &&
              r.opts.keep_pdf,
          "pdf keeps the pdfs");
    shg_synth_request_clear(&r);
    /* motion fields (#10): variation, seed, start pose and velocity, edges */
    char body[4096];
    int n = snprintf(body, sizeof body, "{\"labels\":\"g\",\"variation\":1,\"seed\":77,"
                                        "\"hold_edges\":false,\"start_pose\":[");
    for (int c = 0; c < 45; c++)
        n += snprintf(body + n, sizeof body - (size_t)n, "%s%d", c ? "," : "", c == 13 ? 90 : 0);
    n += snprintf(body + n, sizeof body - (size_t)n, "],\"start_velocity\":[");
    for (int c = 0; c < 45; c++)
        n += snprintf(body + n, sizeof body - (size_t)n, "%s%d", c ? "," : "", c == 13 ? -30 : 0);
    snprintf(body + n, sizeof body - (size_t)n, "]}");
    CHECK(parse(body, "application/json", NULL, &r, &p) == 0, "%s", p.detail);
    CHECK(r.opts.variation == 1 && r.opts.seed == 77 && !r.opts.hold_edges &&
              r.opts.has_start_pose && r.opts.start_pose[13] == 90 && r.opts.start_pose[0] == 0 &&
              r.opts.has_start_velocity && r.opts.start_velocity[13] == -30,
          "motion fields");
    shg_synth_request_clear(&r);
    CHECK(parse("{\"labels\":\"g\"}", "application/json", NULL, &r, &p) == 0 &&
              r.opts.variation == 0 && r.opts.hold_edges && r.opts.posture_hold &&
              !r.opts.has_start_pose && !r.opts.hold_gaps,
          "defaults");
    shg_synth_request_clear(&r);
    /* times (timeline.h) */
    CHECK(parse("{\"labels\":[{\"label\":\"g\",\"start\":0.5,\"end\":1.25},{\"label\":\"p\","
                "\"stroke\":2},{\"label\":\"c\",\"start\":3,\"duration\":0.4}],\"gaps\":\"hold\"}",
                "application/json", NULL, &r, &p) == 0,
          "%s", p.detail);
    CHECK(r.n == 3 && r.labels[0].times == (SHG_TIME_START | SHG_TIME_END) &&
              r.labels[0].start == 0.5 && r.labels[0].end == 1.25 &&
              r.labels[1].times == SHG_TIME_STROKE && r.labels[1].stroke == 2 &&
              r.labels[2].times == SHG_TIME_START && r.labels[2].seconds == 0.4 && r.opts.hold_gaps,
          "times and gaps");
    shg_synth_request_clear(&r);
    CHECK(parse("{\"labels\":\"g p:0.5@1.5\"}", "application/json", NULL, &r, &p) == 0 &&
              r.n == 2 && r.labels[1].times == SHG_TIME_STROKE && r.labels[1].stroke == 1.5 &&
              r.labels[1].seconds == 0.5 && !r.labels[0].times,
          "a stroke in the label text: %s", p.detail);
    shg_synth_request_clear(&r);
}

static void test_accept(void)
{
    shg_format f;
    CHECK(shg_accept_format(NULL, &f) && f == SHG_FMT_JSON, "none");
    CHECK(shg_accept_format("*/*", &f) && f == SHG_FMT_JSON, "any");
    CHECK(shg_accept_format("application/octet-stream", &f) && f == SHG_FMT_F32, "f32");
    CHECK(shg_accept_format("application/x-bvh;q=1", &f) && f == SHG_FMT_BVH, "bvh");
    CHECK(!shg_accept_format("image/png, audio/*", &f), "nothing acceptable");
    CHECK(!shg_accept_format("application/json;q=0", &f), "q=0 refuses");
    CHECK(shg_content_type_json("Application/JSON") && !shg_content_type_json("application/jsonx") &&
              !shg_content_type_json(NULL),
          "content type");
}

static void test_problems(void)
{
    static const struct {
        const char *body, *ct, *accept;
        int status;
        const char *type, *pointer;
    } bad[] = {
        {"{\"labels\":\"g\"}", "text/plain", NULL, 415, "unsupported-media-type", ""},
        {"{", "application/json", NULL, 400, "invalid-json", ""},
        {"\"g\"", "application/json", NULL, 422, "invalid-field", ""},
        {"{\"labels\":\"g\"}", "application/json", "image/png", 406, "not-acceptable", ""},
        {"{\"labels\":[\"g\",\"x-y\"]}", "application/json", NULL, 422, "invalid-labels", "/labels/1"},
        {"{\"labels\":[{\"label\":\"g\",\"duration\":31}]}", "application/json", NULL, 422,
         "invalid-duration", "/labels/0/duration"},
        {"{\"labels\":\"g:31\"}", "application/json", NULL, 422, "invalid-duration", "/labels"},
        {"{\"labels\":[{\"label\":\"g\",\"start\":-1}]}", "application/json", NULL, 422,
         "invalid-time", "/labels/0/start"},
        {"{\"labels\":[\"p\",{\"label\":\"g\",\"stroke\":\"1\"}]}", "application/json", NULL, 422,
         "invalid-time", "/labels/1/stroke"},
        {"{\"labels\":[{\"label\":\"g\",\"end\":1e9}]}", "application/json", NULL, 422,
         "invalid-time", "/labels/0/end"},
        {"{\"labels\":[{\"label\":\"g\",\"end\":2,\"duration\":1}]}", "application/json", NULL,
         422, "invalid-time", "/labels/0/end"},
        {"{\"labels\":\"g p@x\"}", "application/json", NULL, 422, "invalid-labels", "/labels"},
        {"{\"labels\":\"g\",\"gaps\":\"none\"}", "application/json", NULL, 422, "invalid-field",
         "/gaps"},
        {"{\"labels\":\"g g g g g g g g g g g\"}", "application/json", NULL, 413, "too-many-labels",
         "/labels"},
        {"{\"labels\":[\"g\",\"g\",\"g\",\"g\",\"g\",\"g\",\"g\",\"g\",\"g\",\"g\",\"g\"]}",
         "application/json", NULL, 413, "too-many-labels", "/labels"},
        {"{\"labels\":\"g\",\"x\":1}", "application/json", NULL, 422, "unknown-field", "/x"},
        {"{\"labels\":[{\"label\":\"g\",\"y\":1}]}", "application/json", NULL, 422, "unknown-field",
         "/labels/0/y"},
        {"{\"labels\":[5]}", "application/json", NULL, 422, "invalid-field", "/labels/0"},
        {"{\"labels\":\"g\",\"gv_weight\":-1}", "application/json", NULL, 422, "invalid-field",
         "/gv_weight"},
        {"{\"labels\":\"g\",\"variation\":3}", "application/json", NULL, 422, "invalid-field",
         "/variation"},
        {"{\"labels\":\"g\",\"hand\":\"both\",\"format\":\"glb\"}", "application/json", NULL, 422,
         "invalid-field", "/hand"},
        {"{\"labels\":\"g\",\"left_labels\":\"g\"}", "application/json", NULL, 422, "invalid-field",
         "/left_labels"},
        {"{\"labels\":\"g\",\"hand\":\"both\",\"left_labels\":\"g\",\"format\":\"bvh\"}",
         "application/json", NULL, 422, "invalid-field", "/hand"},
        {"{\"labels\":\"g\",\"hand\":\"both\",\"left_labels\":[\"g\",\"a-b\"],\"format\":\"glb\"}",
         "application/json", NULL, 422, "invalid-labels", "/left_labels/1"},
        {"{\"labels\":\"g\",\"hand\":\"middle\"}", "application/json", NULL, 422, "invalid-field",
         "/hand"},
        {"{\"labels\":\"g\",\"units\":\"in\"}", "application/json", NULL, 422, "invalid-field",
         "/units"},
        {"{\"labels\":\"g\",\"rig\":\"../x\"}", "application/json", NULL, 422, "invalid-field",
         "/rig"},
        {"{\"labels\":\"g\",\"seed\":-1}", "application/json", NULL, 422, "invalid-field",
         "/seed"},
        {"{\"labels\":\"g\",\"seed\":1.5}", "application/json", NULL, 422, "invalid-field",
         "/seed"},
        {"{\"labels\":\"g\",\"hold_edges\":1}", "application/json", NULL, 422, "invalid-field",
         "/hold_edges"},
        {"{\"labels\":\"g\",\"start_pose\":[1,2,3]}", "application/json", NULL, 422,
         "invalid-field", "/start_pose"},
        {"{\"labels\":\"g\",\"start_pose\":[0,0,0,0,0,0,0,0,0,0,0,0,0,900,0,0,0,0,0,0,0,0,0,0,0,"
         "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}",
         "application/json", NULL, 422, "invalid-field", "/start_pose/13"},
        {"{\"labels\":\"g\",\"start_pose\":[0,0,0,0,0,0,0,0,0,0,0,0,0,\"a\",0,0,0,0,0,0,0,0,0,0,0,"
         "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}",
         "application/json", NULL, 422, "invalid-field", "/start_pose/13"},
        {"{\"labels\":\"g\",\"start_velocity\":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,"
         "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}",
         "application/json", NULL, 422, "invalid-field", "/start_velocity"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        shg_synth_request r;
        shg_problem p;
        int st = parse(bad[i].body, bad[i].ct, bad[i].accept, &r, &p);
        CHECK(st == bad[i].status, "case %zu: %d, expected %d (%s)", i, st, bad[i].status, p.detail);
        CHECK(!strcmp(p.type, bad[i].type), "case %zu: type %s", i, p.type);
        CHECK(!strcmp(p.pointer, bad[i].pointer), "case %zu: pointer '%s'", i, p.pointer);
        CHECK(r.labels == NULL, "case %zu: nothing left allocated", i);
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 16);
        shg_problem_write(&p, &b);
        json_t *j = json_loadb(b.data, b.len, 0, NULL);
        CHECK(j && json_integer_value(json_object_get(j, "status")) == st, "case %zu: valid JSON", i);
        if (p.pointer[0])
            CHECK(j && json_array_size(json_object_get(j, "errors")) == 1, "errors[] with pointer");
        json_decref(j);
        shg_dbuf_clear(&b);
    }
    /* invalid UTF-8 and control bytes never reach the output */
    shg_problem p;
    shg_problem_set(&p, 422, "x", "t\x01itle", "/a\xff", "bad \xc3\x28 byte \"q\"");
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    shg_problem_write(&p, &b);
    int clean = 1;
    for (size_t k = 0; k < b.len; k++)
        clean &= (unsigned char)b.data[k] < 0x80 && ((unsigned char)b.data[k] >= 0x20 || b.data[k] == '\n');
    CHECK(clean, "only printable ASCII: %s", b.data);
    json_t *j = json_loadb(b.data, b.len, 0, NULL);
    CHECK(j != NULL, "still valid JSON");
    json_decref(j);
    shg_dbuf_clear(&b);
}

CHECK_MAIN("proto", T(test_good), T(test_accept), T(test_problems))
