/* test_daemon.c - integration tests of the real shigusad on an ephemeral
 * loopback port: every endpoint, a table of bad requests each followed by
 * proof that the server still serves, systemd notification through a fake
 * NOTIFY_SOCKET, socket activation, and SIGTERM under load. */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <sys/un.h>

#include "check.h"
#include "daemon_util.h"
#include "dbuf.h"
#include "shapes.h"

static du_daemon D;
static int started;

static void test_start(void)
{
    static const char *const args[] = {"--set", "max_frames=3000", "--set", "connection_timeout_s=2",
                                       "--set", "cors_origins=http://app.example", NULL};
    started = du_start(&D, args, NULL, NULL, NULL);
    CHECK(started, "daemon answers on port %d (log %s)", D.port, D.log);
}

static void test_endpoints(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    du_resp r;
    du_request(D.port, "GET", "/healthz", NULL, NULL, 0, &r);
    CHECK(r.status == 200 && strstr(r.body, "ok"), "healthz %d", r.status);
    du_resp_free(&r);
    du_request(D.port, "GET", "/readyz", NULL, NULL, 0, &r);
    CHECK(r.status == 200 && strstr(r.body, "true"), "readyz %d", r.status);
    du_resp_free(&r);
    du_request(D.port, "GET", "/v1/model", NULL, NULL, 0, &r);
    CHECK(r.status == 200, "model %d", r.status);
    json_t *m = json_loads(r.body ? r.body : "", 0, NULL);
    CHECK(m && strlen(json_string_value(json_object_get(m, "version"))) == 16, "model version");
    /* the default model knows every shape of the table (config/shapes.txt) */
    shg_shapes *tab = NULL;
    shg_err te = {0};
    shg_shapes_builtin(&tab, &te);
    CHECK(m && tab && tab->n >= 30 &&
              json_array_size(json_object_get(json_object_get(m, "model"), "labels_known")) ==
                  (size_t)tab->n,
          "known labels: the table's %d shapes", tab ? tab->n : -1);
    shg_shapes_free(tab);
    char version[32] = "";
    if (m)
        snprintf(version, sizeof version, "%s", json_string_value(json_object_get(m, "version")));
    json_decref(m);
    du_resp_free(&r);

    du_post_json(D.port, "{\"labels\": \"g 1 c 3 4 p\"}", &r);
    CHECK(r.status == 200, "synthesize %d: %s", r.status, r.body);
    const char *h = du_header(&r, "X-Model-Version");
    CHECK(h && !strcmp(h, version), "response names the model version (%s)", h ? h : "none");
    json_t *j = json_loads(r.body ? r.body : "", 0, NULL);
    int frames = j ? (int)json_integer_value(json_object_get(j, "frames")) : 0;
    CHECK(frames > 300 && frames < 440, "frames %d", frames);
    CHECK(j && json_array_size(json_object_get(j, "angles")) == (size_t)frames, "angles");
    CHECK(j && json_array_size(json_object_get(j, "segments")) == 6, "segments");
    json_decref(j);
    du_resp_free(&r);

    /* the same request again: the cached response, same bytes */
    du_resp r2, r3;
    du_post_json(D.port, "{\"labels\": [\"g\", {\"label\": \"c\", \"duration\": 1.5}, \"p\"]}", &r2);
    du_post_json(D.port, "{\"labels\": [\"g\", {\"label\": \"c\", \"duration\": 1.5}, \"p\"]}", &r3);
    CHECK(r2.status == 200 && r3.status == 200 && r2.body_len == r3.body_len &&
              !memcmp(r2.body, r3.body, r2.body_len),
          "identical answers");
    j = json_loads(r2.body ? r2.body : "", 0, NULL);
    json_t *s1 = j ? json_array_get(json_object_get(j, "segments"), 1) : NULL;
    CHECK(s1 && json_integer_value(json_object_get(s1, "last")) -
                        json_integer_value(json_object_get(s1, "first")) + 1 == 45,
          "c lasts 1.5 s");
    json_decref(j);
    du_resp_free(&r2);
    du_resp_free(&r3);

    /* formats by field and by Accept */
    static const struct {
        const char *body, *accept, *ctype;
        int kind;
    } fm[] = {
        {"{\"labels\":\"g 1 c 3 4 p\",\"format\":\"csv\"}", NULL, "text/csv", 0},
        {"{\"labels\":\"g 1 c 3 4 p\"}", "Accept: text/csv\r\n", "text/csv", 0},
        {"{\"labels\":\"g 1 c 3 4 p\",\"format\":\"bvh\"}", NULL, "application/x-bvh", 1},
        {"{\"labels\":\"g 1 c 3 4 p\"}", "Accept: application/octet-stream\r\n",
         "application/octet-stream", 2},
        {"{\"labels\":\"g 1 c 3 4 p\",\"format\":\"pdf\"}", NULL, "application/octet-stream", 3},
        {"{\"labels\":\"g 1 c 3 4 p\",\"format\":\"recording\"}", NULL, "application/json", 4},
    };
    for (size_t i = 0; i < sizeof fm / sizeof fm[0]; i++) {
        char extra[256];
        snprintf(extra, sizeof extra, "Content-Type: application/json\r\n%s",
                 fm[i].accept ? fm[i].accept : "");
        du_request(D.port, "POST", "/v1/synthesize", extra, fm[i].body, strlen(fm[i].body), &r);
        const char *ct = du_header(&r, "Content-Type");
        CHECK(r.status == 200 && ct && !strcmp(ct, fm[i].ctype), "format %zu: %d %s", i, r.status,
              ct ? ct : "");
        if (fm[i].kind == 0)
            CHECK(r.body && !strncmp(r.body, "thumb_cmc_z,", 12), "csv header");
        if (fm[i].kind == 1)
            CHECK(r.body && !strncmp(r.body, "HIERARCHY", 9), "bvh");
        if (fm[i].kind == 2)
            CHECK(r.body_len == (size_t)frames * 45 * 4, "f32 length %zu", r.body_len);
        if (fm[i].kind == 3)
            CHECK(r.body_len == (size_t)frames * 270 * 4, "pdf length %zu", r.body_len);
        if (fm[i].kind == 4)
            CHECK(r.body && strstr(r.body, "shigusa-recording-1"), "recording");
        du_resp_free(&r);
    }
    /* GET with the query: the same answer as the POST */
    du_resp a, b;
    du_request(D.port, "GET", "/v1/synthesize?labels=g+1+c&format=csv&precision=2", NULL, NULL, 0, &a);
    du_post_json(D.port, "{\"labels\":\"g 1 c\",\"format\":\"csv\",\"precision\":2}", &b);
    CHECK(a.status == 200 && b.status == 200 && a.body_len == b.body_len &&
              !memcmp(a.body, b.body, a.body_len),
          "GET query = POST body (%d, %d)", a.status, b.status);
    du_resp_free(&a);
    du_resp_free(&b);
    /* CORS for an allowed origin, not for another */
    du_request(D.port, "GET", "/healthz", "Origin: http://app.example\r\n", NULL, 0, &r);
    h = du_header(&r, "Access-Control-Allow-Origin");
    CHECK(h && !strcmp(h, "http://app.example"), "CORS allowed origin");
    du_resp_free(&r);
    du_request(D.port, "GET", "/healthz", "Origin: http://evil.example\r\n", NULL, 0, &r);
    CHECK(!du_header(&r, "Access-Control-Allow-Origin"), "CORS other origin");
    du_resp_free(&r);
    du_request(D.port, "OPTIONS", "/v1/synthesize", "Origin: http://app.example\r\n", NULL, 0, &r);
    CHECK(r.status == 204 && du_header(&r, "Access-Control-Allow-Methods"), "preflight %d",
          r.status);
    du_resp_free(&r);
    /* the viewer page (run in a browser by tests/test_viewer.sh): HTML with
     * the canvas and its scripts, or, without libjs-three, the page that
     * says so */
    du_request(D.port, "GET", "/", NULL, NULL, 0, &r);
    {
        const char *ct = du_header(&r, "Content-Type");
        CHECK((r.status == 200 || r.status == 503) && ct && !strncmp(ct, "text/html", 9),
              "viewer %d %s", r.status, ct ? ct : "none");
        CHECK(r.body && strstr(r.body, "</html>") &&
                  (r.status == 200 ? strstr(r.body, "<canvas") &&
                                         strstr(r.body, "src=\"/static/viewer.js\"")
                                   : strstr(r.body, "libjs-three") != NULL),
              "viewer page content");
    }
    du_resp_free(&r);
    du_request(D.port, "GET", "/static/viewer.js", NULL, NULL, 0, &r);
    CHECK(r.status == 200 && r.body && strstr(r.body, "fetch('/v1/synthesize'"),
          "the viewer's script %d", r.status);
    du_resp_free(&r);
    /* metrics after all that */
    du_request(D.port, "GET", "/metrics", NULL, NULL, 0, &r);
    CHECK(r.status == 200 && r.body &&
              strstr(r.body, "shigusa_requests_total{route=\"/v1/synthesize\",status=\"200\"}") &&
              strstr(r.body, "shigusa_request_duration_seconds_bucket") &&
              strstr(r.body, "shigusa_queue_depth") && strstr(r.body, "shigusa_in_flight") &&
              strstr(r.body, "shigusa_frames_generated_total") &&
              strstr(r.body, "shigusa_model_info{version=") &&
              strstr(r.body, "shigusa_model_load_seconds"),
          "metrics");
    du_resp_free(&r);
}

static int still_serves(void)
{
    du_resp r;
    du_post_json(D.port, "{\"labels\": \"g p\"}", &r);
    int ok = r.status == 200;
    du_resp_free(&r);
    return ok;
}

static char *repeat(const char *unit, int n, const char *pre, const char *post)
{
    size_t ul = strlen(unit), len = strlen(pre) + ul * (size_t)n + strlen(post) + 1;
    char *s = malloc(len);
    char *p = s + sprintf(s, "%s", pre);
    for (int i = 0; i < n; i++) {
        memcpy(p, unit, ul);
        p += ul;
    }
    strcpy(p, post);
    return s;
}

/* GET /v1/shapes, and shapes of one's own and strict over HTTP
 * (docs/hand-shapes.md) */
static void test_shapes_endpoint(void)
{
    CHECK_NEED(started, "a running daemon (test_start)");
    du_resp r;
    du_request(D.port, "GET", "/v1/shapes", NULL, NULL, 0, &r);
    json_t *j = json_loadb(r.body ? r.body : "", r.body_len, 0, NULL);
    json_t *arr = json_object_get(j, "shapes");
    CHECK(r.status == 200 && json_array_size(arr) >= 30 &&
              json_is_true(json_object_get(j, "model_has_shapes")),
          "GET /v1/shapes: %d, %zu shapes", r.status, json_array_size(arr));
    size_t i, trained = 0, unseen = 0;
    json_t *s;
    json_array_foreach(arr, i, s)
    {
        json_t *f = json_object_get(s, "fingers");
        CHECK(json_is_string(json_object_get(s, "name")) && json_is_string(json_object_get(f, "thumb")) &&
                  json_is_string(json_object_get(f, "little")) &&
                  json_is_string(json_object_get(s, "spread")) &&
                  json_is_boolean(json_object_get(json_object_get(s, "seen"), "ring")),
              "shape %zu has name, fingers, spread, seen", i);
        trained += json_is_true(json_object_get(s, "trained"));
        unseen += !json_is_true(json_object_get(s, "all_seen"));
    }
    /* the daemon serves the test's model of g, c, p (daemon_util.h): the
     * states of the other shapes' thumbs and fingers partly unseen */
    CHECK(trained == 3 && unseen > 10,
          "the g c p model: %zu shapes trained, %zu with an unseen state", trained, unseen);
    json_decref(j);
    du_resp_free(&r);
    /* a shape of one's own, as a label */
    du_post_json(D.port,
                 "{\"labels\":\"rest mine rest\",\"shapes\":{\"mine\":{\"fingers\":{\"thumb\":"
                 "\"side\",\"index\":\"ext\",\"middle\":\"folded\",\"ring\":\"folded\","
                 "\"little\":\"ext\"},\"spread\":\"spread\"}}}",
                 &r);
    j = json_loadb(r.body ? r.body : "", r.body_len, 0, NULL);
    CHECK(r.status == 200 && json_array_size(json_object_get(j, "segments")) == 3 &&
              !strcmp(json_string_value(json_object_get(json_array_get(json_object_get(j, "segments"), 1),
                                                        "states")),
                      "L:ARRRRT/C:SEFFES/R:ARRRRT"),
          "own shape: %d", r.status);
    json_decref(j);
    du_resp_free(&r);
    /* the same name, other states: another answer (the cache keys on the
     * states, not on the name) */
    du_resp a, b;
    du_post_json(D.port,
                 "{\"labels\":\"mine\",\"format\":\"csv\",\"shapes\":{\"mine\":{\"fingers\":{"
                 "\"thumb\":\"side\",\"index\":\"ext\",\"middle\":\"ext\",\"ring\":\"ext\","
                 "\"little\":\"ext\"},\"spread\":\"spread\"}}}",
                 &a);
    du_post_json(D.port,
                 "{\"labels\":\"mine\",\"format\":\"csv\",\"shapes\":{\"mine\":{\"fingers\":{"
                 "\"thumb\":\"over\",\"index\":\"folded\",\"middle\":\"folded\",\"ring\":"
                 "\"folded\",\"little\":\"folded\"},\"spread\":\"together\"}}}",
                 &b);
    CHECK(a.status == 200 && b.status == 200 && a.body_len && b.body_len &&
              (a.body_len != b.body_len || memcmp(a.body, b.body, a.body_len)),
          "two shapes named alike answer differently");
    du_resp_free(&a);
    du_resp_free(&b);
    /* a bad shape: 422 with a pointer into it */
    du_post_json(D.port,
                 "{\"labels\":\"mine\",\"shapes\":{\"mine\":{\"fingers\":{\"thumb\":\"sideways\"}}}}",
                 &r);
    CHECK(r.status == 422 && r.body && strstr(r.body, "/shapes/mine/fingers/thumb") &&
              strstr(r.body, "one of side, along"),
          "bad shape: %d %s", r.status, r.body ? r.body : "");
    du_resp_free(&r);
}

static void test_bad_requests(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    char *many_str = repeat("g ", 100000, "{\"labels\":\"", "\"}");
    char *many_arr = repeat("\"g\",", 99999, "{\"labels\":[", "\"p\"]}");
    char *huge = repeat(" ", 2 * 1024 * 1024, "{\"labels\":\"g\"", "}");
    char *long_label = repeat("a", 100, "{\"labels\":\"", "\"}");
    static const char *json = "Content-Type: application/json\r\n";
    struct {
        const char *name, *method, *path, *headers, *body;
        int status;
        const char *type;
    } cases[] = {
        {"truncated JSON", "POST", "/v1/synthesize", json, "{", 400, "invalid-json"},
        {"unterminated array", "POST", "/v1/synthesize", json, "{\"labels\":[1,", 400, "invalid-json"},
        {"bare word", "POST", "/v1/synthesize", json, "nul", 400, "invalid-json"},
        {"trailing garbage", "POST", "/v1/synthesize", json, "{\"labels\":\"g\"}x", 400, "invalid-json"},
        {"empty body", "POST", "/v1/synthesize", json, "", 400, "invalid-json"},
        {"duplicate key", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"labels\":\"p\"}", 400, "invalid-json"},
        {"invalid UTF-8", "POST", "/v1/synthesize", json, "{\"labels\":\"g\xff\xfe\"}", 400, "invalid-json"},
        {"number overflow", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"speed\":1e999}", 400, "invalid-json"},
        {"array body", "POST", "/v1/synthesize", json, "[]", 422, "invalid-field"},
        {"string body", "POST", "/v1/synthesize", json, "\"g 1\"", 422, "invalid-field"},
        {"labels missing", "POST", "/v1/synthesize", json, "{\"speed\":1}", 422, "invalid-labels"},
        {"labels a number", "POST", "/v1/synthesize", json, "{\"labels\":5}", 422, "invalid-field"},
        {"labels empty string", "POST", "/v1/synthesize", json, "{\"labels\":\"\"}", 422, "invalid-labels"},
        {"labels only spaces", "POST", "/v1/synthesize", json, "{\"labels\":\"   \"}", 422, "invalid-labels"},
        {"labels empty array", "POST", "/v1/synthesize", json, "{\"labels\":[]}", 422, "invalid-labels"},
        {"nested array", "POST", "/v1/synthesize", json, "{\"labels\":[[\"g\"]]}", 422, "invalid-field"},
        {"unknown label", "POST", "/v1/synthesize", json, "{\"labels\":\"g wave p\"}", 422, "unknown-label"},
        {"unknown label in array", "POST", "/v1/synthesize", json, "{\"labels\":[\"g\",\"zz\"]}", 422, "unknown-label"},
        {"label characters", "POST", "/v1/synthesize", json, "{\"labels\":\"g a-b\"}", 422, "invalid-labels"},
        {"label too long", "POST", "/v1/synthesize", json, long_label, 422, "invalid-labels"},
        {"100 000 labels (string)", "POST", "/v1/synthesize", json, many_str, 413, "too-many-labels"},
        {"100 000 labels (array)", "POST", "/v1/synthesize", json, many_arr, 413, "too-many-labels"},
        {"negative duration", "POST", "/v1/synthesize", json, "{\"labels\":[{\"label\":\"g\",\"duration\":-1}]}", 422, "invalid-duration"},
        {"huge duration", "POST", "/v1/synthesize", json, "{\"labels\":[{\"label\":\"g\",\"duration\":1e9}]}", 422, "invalid-duration"},
        {"duration a string", "POST", "/v1/synthesize", json, "{\"labels\":[{\"label\":\"g\",\"duration\":\"x\"}]}", 422, "invalid-duration"},
        {"label object without label", "POST", "/v1/synthesize", json, "{\"labels\":[{\"duration\":1}]}", 422, "invalid-labels"},
        {"label object extra field", "POST", "/v1/synthesize", json, "{\"labels\":[{\"label\":\"g\",\"x\":1}]}", 422, "unknown-field"},
        {"unknown field", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"foo\":1}", 422, "unknown-field"},
        {"speed a string", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"speed\":\"fast\"}", 422, "invalid-field"},
        {"speed zero", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"speed\":0}", 422, "invalid-field"},
        {"speed 100", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"speed\":100}", 422, "invalid-field"},
        {"gv a string", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"gv\":\"yes\"}", 422, "invalid-field"},
        {"precision fractional", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"precision\":2.5}", 422, "invalid-field"},
        {"precision 12", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"precision\":12}", 422, "invalid-field"},
        {"format unknown", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"format\":\"wav\"}", 422, "invalid-field"},
        {"format a number", "POST", "/v1/synthesize", json, "{\"labels\":\"g\",\"format\":3}", 422, "invalid-field"},
        {"too many frames", "POST", "/v1/synthesize", json, "{\"labels\":\"g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p g c p\"}", 413, "too-many-frames"},
        {"body over the limit", "POST", "/v1/synthesize", json, huge, 413, "body-too-large"},
        {"text/plain body", "POST", "/v1/synthesize", "Content-Type: text/plain\r\n", "{\"labels\":\"g\"}", 415, "unsupported-media-type"},
        {"no Content-Type", "POST", "/v1/synthesize", "", "{\"labels\":\"g\"}", 415, "unsupported-media-type"},
        {"bad Accept", "POST", "/v1/synthesize", "Content-Type: application/json\r\nAccept: image/png\r\n", "{\"labels\":\"g\"}", 406, "not-acceptable"},
        {"PATCH synthesize", "PATCH", "/v1/synthesize", NULL, NULL, 405, "method-not-allowed"},
        {"GET without labels", "GET", "/v1/synthesize", NULL, NULL, 422, "invalid-labels"},
        {"GET unknown label", "GET", "/v1/synthesize?labels=g+wave", NULL, NULL, 422, "unknown-label"},
        {"GET bad speed", "GET", "/v1/synthesize?labels=g&speed=fast", NULL, NULL, 422, "invalid-field"},
        {"DELETE healthz", "DELETE", "/healthz", NULL, NULL, 405, "method-not-allowed"},
        {"PUT model", "PUT", "/v1/model", json, "{}", 405, "method-not-allowed"},
        {"unknown path", "GET", "/nope", NULL, NULL, 404, "not-found"},
        {"path below a route", "POST", "/v1/synthesize/x", json, "{}", 404, "not-found"},
    };
    int n = (int)(sizeof cases / sizeof cases[0]);
    CHECK(n >= 30, "at least 30 cases (%d)", n);
    for (int i = 0; i < n; i++) {
        du_resp r;
        du_request(D.port, cases[i].method, cases[i].path, cases[i].headers, cases[i].body,
                   cases[i].body ? strlen(cases[i].body) : 0, &r);
        CHECK(r.status == cases[i].status, "%s: status %d, expected %d (%.200s)", cases[i].name,
              r.status, cases[i].status, r.body ? r.body : "");
        const char *ct = du_header(&r, "Content-Type");
        CHECK(ct && !strcmp(ct, "application/problem+json"), "%s: problem+json (%s)",
              cases[i].name, ct ? ct : "none");
        json_t *p = json_loadb(r.body ? r.body : "", r.body_len, 0, NULL);
        char want[128];
        snprintf(want, sizeof want, "urn:shigusa:problem:%s", cases[i].type);
        CHECK(p && json_is_string(json_object_get(p, "type")) &&
                  !strcmp(json_string_value(json_object_get(p, "type")), want),
              "%s: type %s", cases[i].name, r.body ? r.body : "");
        CHECK(p && json_integer_value(json_object_get(p, "status")) == cases[i].status &&
                  json_is_string(json_object_get(p, "title")) &&
                  strlen(json_string_value(json_object_get(p, "detail"))) > 10,
              "%s: title, status, detail", cases[i].name);
        /* nothing but printable ASCII is echoed */
        for (size_t k = 0; k < r.body_len; k++)
            if ((unsigned char)r.body[k] >= 0x80 || (r.body[k] < 0x20 && r.body[k] != '\n')) {
                CHECK(0, "%s: byte 0x%02x in the response", cases[i].name, (unsigned char)r.body[k]);
                break;
            }
        if (cases[i].status == 405)
            CHECK(du_header(&r, "Allow") != NULL, "%s: Allow header", cases[i].name);
        if (!strcmp(cases[i].type, "unknown-label"))
            CHECK(strstr(r.body, "known labels:") != NULL, "%s: lists the known labels",
                  cases[i].name);
        json_decref(p);
        du_resp_free(&r);
        CHECK(still_serves(), "%s: the server still serves", cases[i].name);
    }
    free(many_str);
    free(many_arr);
    free(huge);
    free(long_label);
}

static void test_chunked_and_slow(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    /* a chunked body over max_body_bytes: 413, counted chunk by chunk */
    size_t chunks = 40, csz = 32768;
    size_t cap = chunks * (csz + 16) + 512;
    char *req = malloc(cap);
    int h = sprintf(req, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
                         "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n");
    for (size_t i = 0; i < chunks; i++) {
        h += sprintf(req + h, "%zx\r\n", csz);
        memset(req + h, ' ', csz);
        h += (int)csz;
        h += sprintf(req + h, "\r\n");
    }
    h += sprintf(req + h, "0\r\n\r\n");
    du_resp r;
    du_exchange(D.port, req, (size_t)h, 30, &r);
    /* the connection is closed once the cap is passed (libmicrohttpd cannot
     * answer while a body arrives; issue #11: not read to its end) */
    CHECK(r.status == 0 || (r.status == 413 && r.body && strstr(r.body, "body-too-large")),
          "chunked over the limit: %d", r.status);
    du_resp_free(&r);
    /* a small chunked body is fine */
    const char *small = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
                        "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"
                        "8\r\n{\"labels\r\n9\r\n\":\"g p\"}\r\n0\r\n\r\n";
    du_exchange(D.port, small, strlen(small), 30, &r);
    CHECK(r.status == 200, "small chunked body: %d", r.status);
    du_resp_free(&r);
    free(req);
    /* a slow client that never finishes its headers is dropped after the
     * connection timeout (2 s here) while others are served */
    int fd = du_connect(D.port);
    CHECK(fd >= 0, "connect");
    const char *partial = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Le";
    CHECK(write(fd, partial, strlen(partial)) > 0, "write");
    CHECK(still_serves(), "others are served meanwhile");
    double t0 = du_now();
    char buf[64];
    struct pollfd pf = {fd, POLLIN, 0};
    int pr = poll(&pf, 1, 10000);
    ssize_t k = pr > 0 ? read(fd, buf, sizeof buf) : 1;
    double waited = du_now() - t0;
    CHECK(pr > 0 && k <= 0, "the slow connection is closed (poll %d, read %zd)", pr, k);
    CHECK(waited < 8, "within the timeout (%.1f s)", waited);
    close(fd);
    CHECK(still_serves(), "still serves after the slow client");
}

static void test_stop_clean(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    CHECK(du_stop(&D) == 0, "SIGTERM: exit 0");
    FILE *f = fopen(D.log, "r");
    int lines = 0, synth = 0, prio = 1;
    char line[4096];
    while (f && fgets(line, sizeof line, f)) {
        lines++;
        synth += strstr(line, "POST /v1/synthesize 200") != NULL;
        prio &= line[0] == '<' && line[2] == '>';
    }
    if (f)
        fclose(f);
    CHECK(lines > 50 && synth > 50, "one log line per request (%d lines, %d synth)", lines, synth);
    CHECK(prio, "every line has a journald <N> priority");
}

/* ---- systemd: notification and watchdog through a fake NOTIFY_SOCKET --- */

/* One datagram from the notify socket into msg (NUL-terminated), waiting at
 * most 200 ms; 0 when none came. */
static int notify_recv(int fd, char *msg, size_t size)
{
    struct pollfd pf = {fd, POLLIN, 0};
    if (poll(&pf, 1, 200) <= 0)
        return 0;
    ssize_t n = recv(fd, msg, size - 1, 0);
    if (n <= 0)
        return 0;
    msg[n] = '\0';
    return 1;
}

/* A datagram socket DIR/name standing in for systemd's notify socket, and
 * the environment that points a daemon at it with a 400 ms watchdog. */
static int notify_socket(const char *name, char path[100], char env1[400], char env2[64])
{
    snprintf(path, 100, "%s/%s", du_tmp, name);
    unlink(path);
    int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    struct sockaddr_un a = {.sun_family = AF_UNIX};
    snprintf(a.sun_path, sizeof a.sun_path, "%s", path);
    CHECK(fd >= 0 && bind(fd, (struct sockaddr *)&a, sizeof a) == 0, "bind notify socket");
    snprintf(env1, 400, "NOTIFY_SOCKET=%s", path);
    snprintf(env2, 64, "WATCHDOG_USEC=400000");
    return fd;
}

static void test_notify_and_watchdog(void)
{
    char path[100];
    static char env1[400], env2[64];
    int fd = notify_socket("notify.sock", path, env1, env2);
    du_daemon d;
    int ok = du_start(&d, NULL, env1, env2, NULL);
    CHECK(ok, "daemon started with NOTIFY_SOCKET");
    int ready = 0, status = 0, watchdog = 0, stopping = 0;
    double t0 = du_now();
    char msg[4096];
    while (du_now() - t0 < 3) {
        if (!notify_recv(fd, msg, sizeof msg))
            continue;
        ready |= strstr(msg, "READY=1") != NULL;
        status |= strstr(msg, "STATUS=serving model") != NULL;
        watchdog += strstr(msg, "WATCHDOG=1") != NULL;
    }
    CHECK(ready, "READY=1");
    CHECK(status, "STATUS names the model");
    CHECK(watchdog >= 3, "watchdog pings while idle: %d in 3 s", watchdog);
    /* SIGHUP: RELOADING then READY again */
    int reloading = 0, ready2 = 0;
    if (d.pid > 0)
        kill(d.pid, SIGHUP);
    t0 = du_now();
    while (du_now() - t0 < 3 && !(reloading && ready2)) {
        if (!notify_recv(fd, msg, sizeof msg))
            continue;
        reloading |= strstr(msg, "RELOADING=1") != NULL;
        if (reloading)
            ready2 |= strstr(msg, "READY=1") != NULL;
    }
    CHECK(reloading && ready2, "SIGHUP: RELOADING=1 then READY=1");
    if (d.pid > 0)
        kill(d.pid, SIGTERM);
    t0 = du_now();
    while (du_now() - t0 < 5 && !stopping) {
        if (notify_recv(fd, msg, sizeof msg))
            stopping |= strstr(msg, "STOPPING=1") != NULL;
    }
    CHECK(stopping, "STOPPING=1 on SIGTERM");
    CHECK(du_stop(&d) == 0 || d.pid == 0, "exit");
    close(fd);
    unlink(path);
}

/* #31.7: a storm of SIGHUPs (one every 80 ms, shorter than the 200 ms
 * tick of a 400 ms watchdog) does not stop the timers: the watchdog is
 * fed, and a request trickling in is still cut at request_timeout_s. */
static void test_sighup_storm(void)
{
    char path[100];
    static char env1[400], env2[64];
    int fd = notify_socket("notify2.sock", path, env1, env2);
    static const char *const args[] = {"--set", "request_timeout_s=1", NULL};
    du_daemon d;
    CHECK_NEED(du_start(&d, args, env1, env2, NULL), "a daemon with NOTIFY_SOCKET");
    /* a request whose body trickles in, a byte every 300 ms */
    int c = du_connect(d.port);
    const char *head = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\n"
                       "Content-Type: application/json\r\nContent-Length: 100\r\n\r\n";
    CHECK(c >= 0 && write(c, head, strlen(head)) == (ssize_t)strlen(head), "a slow request");
    int pings = 0;
    double t0 = du_now(), last_hup = 0, last_byte = t0, cut = -1, last_ping = t0, gap = 0;
    char msg[4096];
    while (du_now() - t0 < 3) {
        double now = du_now();
        if (now - last_hup >= 0.08 && d.pid > 0) {
            kill(d.pid, SIGHUP);
            last_hup = now;
        }
        if (cut < 0 && now - last_byte >= 0.3) {
            last_byte = now;
            if (send(c, "{", 1, MSG_NOSIGNAL) != 1)
                cut = now - t0;
        }
        struct pollfd pf[2] = {{fd, POLLIN, 0}, {c, POLLIN, 0}};
        if (poll(pf, 2, 20) <= 0)
            continue;
        if (pf[0].revents & POLLIN) {
            ssize_t n = recv(fd, msg, sizeof msg - 1, 0);
            if (n > 0) {
                msg[n] = '\0';
                if (strstr(msg, "WATCHDOG=1")) {
                    pings++;
                    gap = fmax(gap, du_now() - last_ping);
                    last_ping = du_now();
                }
            }
        }
        if (cut < 0 && (pf[1].revents & (POLLIN | POLLHUP | POLLERR))) {
            char b[512];
            if (read(c, b, sizeof b) <= 0)
                cut = du_now() - t0;
        }
    }
    gap = fmax(gap, du_now() - last_ping);
    CHECK(pings >= 6 && gap < 0.6, "watchdog pings through the storm: %d in 3 s, at most %.2f s "
                                   "apart (tick 0.2 s, watchdog 0.4 s)",
          pings, gap);
    CHECK(cut > 0 && cut < 2.5, "the trickling request cut after %.2f s (request_timeout_s=1)",
          cut);
    if (c >= 0)
        close(c);
    du_resp r;
    du_request(d.port, "GET", "/healthz", NULL, NULL, 0, &r);
    CHECK(r.status == 200, "still serving after the storm");
    du_resp_free(&r);
    du_stop(&d);
    close(fd);
    unlink(path);
}

/* #31.1: the watchdog is fed by the main loop while a worker runs a job of
 * seconds (before, the pings stopped once a job ran half the watchdog
 * interval, and systemd killed the daemon under two costly requests). */
static void test_watchdog_busy_worker(void)
{
    char path[100];
    static char env1[400], env2[64];
    int fd = notify_socket("notify3.sock", path, env1, env2);
    static const char *const args[] = {"--set", "workers=1", "--set", "max_frames=200000",
                                       "--set", "max_request_cost=2000000000", "--set",
                                       "job_timeout_ms=4000", NULL};
    du_daemon d;
    CHECK_NEED(du_start(&d, args, env1, env2, NULL), "a daemon with NOTIFY_SOCKET");
    /* ~5 CPU-s of GV on 54 000 frames, stopped at 4 s at the latest */
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_puts(&b, "{\"gv\":true,\"gv_weight\":10,\"labels\":\"");
    for (int i = 0; i < 500; i++)
        shg_dbuf_printf(&b, "%s%s:3.6", i ? " " : "", (const char *[]){"g", "c", "p", "1"}[i % 4]);
    shg_dbuf_puts(&b, "\"}");
    shg_dbuf_add(&b, "", 1);
    CHECK_NEED(!b.status, "the request body");
    du_call bp;
    du_call_synth(&bp, d.port, b.data);
    int pings = 0;
    double t0 = du_now(), last_ping = t0, gap = 0;
    char msg[4096];
    while (du_now() - t0 < 2.5) {
        if (!notify_recv(fd, msg, sizeof msg))
            continue;
        if (strstr(msg, "WATCHDOG=1")) {
            pings++;
            gap = fmax(gap, du_now() - last_ping);
            last_ping = du_now();
        }
    }
    gap = fmax(gap, du_now() - last_ping);
    CHECK(atomic_load(&bp.status) == 0, "the costly job still runs");
    CHECK(pings >= 6 && gap < 0.6,
          "watchdog pings while the only worker is busy: %d in 2.5 s, at most %.2f s apart", pings,
          gap);
    int st = du_call_join(&bp);
    CHECK(st == 200 || st == 503, "the costly request is answered (%d)", st);
    shg_dbuf_clear(&b);
    du_stop(&d);
    close(fd);
    unlink(path);
}

/* #31.12: a SIGHUP whose configuration file no longer parses is refused
 * and leaves more than a log line: /metrics counts it, /v1/model names it. */
static void test_reload_refused_config(void)
{
    char conf[200];
    snprintf(conf, sizeof conf, "%s/reload.conf", du_tmp);
    FILE *f = fopen(conf, "w");
    CHECK_NEED(f, "a configuration file");
    fprintf(f, "workers = 1\n");
    fclose(f);
    static char cpath[200];
    snprintf(cpath, sizeof cpath, "%s", conf);
    const char *args[] = {"-c", cpath, NULL};
    du_daemon d;
    CHECK_NEED(du_start(&d, args, NULL, NULL, NULL), "a daemon with -c");
    f = fopen(conf, "w");
    if (f) {
        fprintf(f, "workers = lots\n");
        fclose(f);
    }
    if (d.pid > 0)
        kill(d.pid, SIGHUP);
    du_resp r;
    int counted = 0;
    for (int i = 0; i < 50 && !counted; i++) {
        struct timespec ts = {0, 100 * 1000 * 1000};
        nanosleep(&ts, NULL);
        du_request(d.port, "GET", "/metrics", NULL, NULL, 0, &r);
        counted = r.body && strstr(r.body, "shigusa_model_reload_failures_total 1") != NULL;
        du_resp_free(&r);
    }
    CHECK(counted, "the refused reload counted in /metrics");
    du_request(d.port, "GET", "/v1/model", NULL, NULL, 0, &r);
    CHECK(r.status == 200 && r.body && strstr(r.body, "\"last_reload_error\":\"configuration:") &&
              strstr(r.body, "workers"),
          "/v1/model names it: %.300s", r.body ? r.body : "");
    du_resp_free(&r);
    du_post_json(d.port, "{\"labels\":\"g\"}", &r);
    CHECK(r.status == 200, "still serving: %d", r.status);
    du_resp_free(&r);
    du_stop(&d);
}

static void test_socket_activation(void)
{
    if (access("/usr/bin/systemd-socket-activate", X_OK)) {
        CHECK_SKIP("systemd-socket-activate not installed");
        return;
    }
    static const char *const pre[] = {"/usr/bin/systemd-socket-activate", "-l", "@LISTEN@", NULL};
    du_daemon d;
    CHECK(du_start(&d, NULL, NULL, NULL, pre), "started by socket activation");
    du_resp r;
    du_post_json(d.port, "{\"labels\": \"g 1 c\"}", &r);
    CHECK(r.status == 200, "synthesis over the passed socket: %d", r.status);
    du_resp_free(&r);
    CHECK(du_stop(&d) == 0, "exit 0");
    FILE *f = fopen(d.log, "r");
    char line[1024];
    int passed = 0;
    while (f && fgets(line, sizeof line, f))
        passed |= strstr(line, "socket passed by systemd") != NULL;
    if (f)
        fclose(f);
    CHECK(passed, "the daemon used the passed socket");
}

/* ---- SIGTERM under load ------------------------------------------------- */

typedef struct {
    int port;
    int ok, refused, broken;
    atomic_int *stop, *answered;
} loader;

static void *load_thread(void *arg)
{
    loader *l = arg;
    const char *body = "{\"labels\":\"g 1 c 3 4 p g 1 c 3 4 p\",\"gv\":true}";
    while (!atomic_load(l->stop)) {
        du_resp r;
        int rc = du_post_json(l->port, body, &r);
        if (rc < 0 || (r.status == 0 && r.total == 0))
            l->refused++; /* not accepted: connection refused or reset before any byte */
        else if (r.status == 200 && r.body_len > 1000 && r.body[r.body_len - 1] == '\n')
            l->ok++, atomic_fetch_add(l->answered, 1);
        else if (r.status == 503)
            l->ok++, atomic_fetch_add(l->answered, 1); /* answered: busy */
        else
            l->broken++;
        du_resp_free(&r);
        if (rc < 0) {
            struct timespec ts = {0, 20 * 1000 * 1000};
            nanosleep(&ts, NULL);
        }
    }
    return NULL;
}

static void test_sigterm_under_load(void)
{
    static const char *const args[] = {"--set", "cache_entries=0", "--set", "workers=2",
                                       "--set", "log_requests=false", NULL};
    du_daemon d;
    CHECK(du_start(&d, args, NULL, NULL, NULL), "daemon for the load test");
    atomic_int stop = 0, answered = 0;
    loader l[8];
    pthread_t th[8];
    for (int i = 0; i < 8; i++) {
        l[i] = (loader){d.port, 0, 0, 0, &stop, &answered};
        pthread_create(&th[i], NULL, load_thread, &l[i]);
    }
    /* under load: at least 600 ms and 30 answers (a sanitizer build is slower) */
    for (double t0 = du_now(); du_now() - t0 < 20 && (du_now() - t0 < 0.6 || atomic_load(&answered) < 30);) {
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    int rc = du_stop(&d);
    atomic_store(&stop, 1);
    for (int i = 0; i < 8; i++)
        pthread_join(th[i], NULL);
    int ok = 0, refused = 0, broken = 0;
    for (int i = 0; i < 8; i++) {
        ok += l[i].ok;
        refused += l[i].refused;
        broken += l[i].broken;
    }
    CHECK(rc == 0, "exit 0 after SIGTERM under load (%d)", rc);
    CHECK(ok > 20, "requests answered before the stop: %d", ok);
    CHECK(broken == 0, "no accepted request lost or cut short: %d broken, %d answered, %d refused",
          broken, ok, refused);
    printf("  load: %d answered, %d refused after the stop, %d broken\n", ok, refused, broken);
}

int main(void)
{
    static const check_test tests[] = {FIXTURE(test_start),           T(test_endpoints),
                                       T(test_shapes_endpoint),
                                       T(test_bad_requests),    T(test_chunked_and_slow),
                                       T(test_stop_clean),      T(test_notify_and_watchdog),
                                       T(test_sighup_storm),
                                       T(test_watchdog_busy_worker),
                                       T(test_reload_refused_config),
                                       T(test_socket_activation), T(test_sigterm_under_load)};
    signal(SIGPIPE, SIG_IGN);
    int rc = check_run("daemon", tests, (int)(sizeof tests / sizeof tests[0]));
    if (D.pid > 0)
        du_stop(&D);
    du_teardown();
    return rc;
}
