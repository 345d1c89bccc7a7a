/* test_hardening.c - the attacks of issue #11 against the real daemon,
 * each bounded in time and memory, each failing on the code before the fix:
 * poisoned uploads and training, the response cache grown by distinct large
 * answers, a 5000-fold training selection, ambiguous framing, a chunked
 * body past the cap, the bearer scheme's case, ?speed=1e23, token guessing,
 * a full disk (507), orphaned and unpruned models, server paths in public
 * job errors, and ~1100 slow connections. */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <sys/mount.h>
#include <sys/resource.h>

#include "check.h"
#include "daemon_util.h"
#include "dbuf.h"

static du_daemon D;
static int started;
static char token[64] = "hardening-test-token-0123456789";
static char auth[128];

static void test_start(void)
{
    char tf[200];
    snprintf(auth, sizeof auth, "Authorization: Bearer %s\r\n", token);
    if (!du_model[0] && !du_setup())
        return;
    snprintf(tf, sizeof tf, "%s/token", du_tmp);
    FILE *f = fopen(tf, "w");
    if (f) {
        fputs(token, f);
        fclose(f);
    }
    static char tok[260];
    snprintf(tok, sizeof tok, "token_file=%s", tf);
    static const char *args[] = {"--set", NULL, "--set", "cache_bytes=16000000", "--set",
                                 "log_requests=false", "--set", "max_frames=200000",
                                 "--set", "keep_models=1", "--set", "request_timeout_s=3", NULL};
    args[1] = tok;
    started = du_start(&D, args, NULL, NULL, NULL);
    CHECK(started, "daemon starts (log %s)", D.log);
}

/* Under AddressSanitizer freed memory sits in its quarantine, and
 * ThreadSanitizer adds shadow memory and slows everything several times:
 * RSS and time say nothing about a bound there, so those checks run in
 * the plain build (the attacks themselves run in every build). */
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define RSS_MEANINGFUL 0
#else
#define RSS_MEANINGFUL 1
#endif
#define TIME_MEANINGFUL RSS_MEANINGFUL

/* A field of /proc/PID/status in kB ("VmRSS:" now, "VmHWM:" the peak). */
static long status_kb(pid_t pid, const char *field)
{
    char p[64], line[256];
    snprintf(p, sizeof p, "/proc/%d/status", (int)pid);
    FILE *f = fopen(p, "r");
    long kb = -1;
    size_t n = strlen(field);
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, field, n))
            kb = atol(line + n);
    if (f)
        fclose(f);
    return kb;
}

static long rss_kb(pid_t pid)
{
    return status_kb(pid, "VmRSS:");
}

/* A recording of 60 frames in two segments (g, p), value v at frame 5
 * channel 7 and rate fps. */
static int rec_frames = 60;

static char *recording(const char *v, const char *fps)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 26);
    shg_dbuf_printf(&b, "{\"format\":\"shigusa-recording-1\",\"fps\":%s,\"frames\":[", fps);
    for (int t = 0; t < rec_frames; t++) {
        shg_dbuf_puts(&b, t ? ",[" : "[");
        for (int c = 0; c < 45; c++)
            shg_dbuf_printf(&b, "%s%s", c ? "," : "", t == 5 && c == 7 ? v : "10");
        shg_dbuf_puts(&b, "]");
    }
    shg_dbuf_printf(&b, "],\"labels\":[{\"label\":\"g\",\"start\":0,\"end\":%d},"
                        "{\"label\":\"p\",\"start\":%d,\"end\":%d}]}",
                    rec_frames / 2, rec_frames / 2, rec_frames);
    return shg_dbuf_take(&b, NULL);
}

static int upload(const char *body, du_resp *r)
{
    char h[256];
    snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
    return du_request(D.port, "POST", "/v1/recordings", h, body, strlen(body), r);
}

/* 1. one bad number in an upload no longer reaches training */
static void test_poisoned_upload(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    static const struct {
        const char *v, *fps, *why;
    } bad[] = {{"1e155", "30", "not a joint angle"}, {"1e308", "30", "not a joint angle"},
               {"-400", "30", "not a joint angle"}, {"10", "1e-300", "[1, 1000]"},
               {"10", "5000", "[1, 1000]"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char *body = recording(bad[i].v, bad[i].fps);
        du_resp r;
        upload(body, &r);
        CHECK(r.status == 422 && r.body && strstr(r.body, bad[i].why), "value %s fps %s: %d %s",
              bad[i].v, bad[i].fps, r.status, r.body ? r.body : "");
        du_resp_free(&r);
        free(body);
    }
    /* a good recording, then one at another rate: refused with the reason */
    char *good = recording("20", "30"), *other = recording("20", "60");
    du_resp r;
    upload(good, &r);
    CHECK(r.status == 201, "good upload %d %s", r.status, r.body ? r.body : "");
    du_resp_free(&r);
    upload(other, &r);
    CHECK(r.status == 422 && r.body && strstr(r.body, "the corpus is at 30 fps"),
          "other rate %d %s", r.status, r.body ? r.body : "");
    du_resp_free(&r);
    free(good);
    free(other);
}

/* 5. a large upload costs a few times its size, not 27 times; 50 000
 * labels are indexed without a quadratic pass under the store's lock */
static void test_large_uploads(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    /* 20 MB: 80 000 frames of 45 angles */
    int T = 80000;
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 26);
    shg_dbuf_puts(&b, "{\"format\":\"shigusa-recording-1\",\"fps\":30,\"frames\":[");
    for (int t = 0; t < T; t++) {
        shg_dbuf_puts(&b, t ? ",[" : "[");
        for (int c = 0; c < 45; c++)
            shg_dbuf_printf(&b, "%s%.2f", c ? "," : "", 10 + (t * 7 + c) % 50 * 0.37);
        shg_dbuf_puts(&b, "]");
    }
    shg_dbuf_printf(&b, "],\"labels\":[{\"label\":\"g\",\"start\":0,\"end\":%d}]}", T);
    long before = rss_kb(D.pid);
    du_resp r;
    upload(b.data, &r);
    CHECK(r.status == 201, "20 MB upload: %d", r.status);
    du_resp_free(&r);
    long hwm = status_kb(D.pid, "VmHWM:");
    printf("  %zu-byte upload: peak RSS %ld kB (before %ld kB)\n", b.len, hwm, before);
    /* a jansson tree of it needs about 8x its size; reading it takes ~3x */
    CHECK(!RSS_MEANINGFUL || hwm - before < 5 * (long)(b.len / 1024), "peak grew by %ld kB",
          hwm - before);
    shg_dbuf_clear(&b);
    /* 50 000 one-frame labels: indexed in well under a second */
    int S = 50000;
    shg_dbuf_init(&b, 1 << 26);
    shg_dbuf_puts(&b, "{\"format\":\"shigusa-recording-1\",\"fps\":30,\"frames\":[");
    for (int t = 0; t < S; t++)
        shg_dbuf_puts(&b, t ? ",[1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,"
                              "1,1,1,1,1,1,1,1,1,1,1,1,1]"
                            : "[1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,"
                              "1,1,1,1,1,1,1,1,1,1,1,1,1]");
    shg_dbuf_puts(&b, "],\"labels\":[");
    for (int i = 0; i < S; i++)
        shg_dbuf_printf(&b, "%s{\"label\":\"l%d\",\"start\":%d,\"end\":%d}", i ? "," : "",
                        i % 997, i, i + 1);
    shg_dbuf_puts(&b, "]}");
    double t0 = du_now();
    upload(b.data, &r);
    double dt = du_now() - t0;
    CHECK(r.status == 201, "50 000 labels: %d %s", r.status, r.body ? r.body : "");
    du_resp_free(&r);
    t0 = du_now();
    du_request(D.port, "GET", "/v1/recordings", auth, NULL, 0, &r);
    double dl = du_now() - t0;
    CHECK(r.status == 200 && r.body && strstr(r.body, "\"l996\":50"), "listed: %d", r.status);
    du_resp_free(&r);
    printf("  50 000 labels: upload %.2f s, list %.3f s (the quadratic index took 8.8 s)\n", dt, dl);
    CHECK(!TIME_MEANINGFUL || (dt < 3 && dl < 1), "upload %.2f s, list %.2f s", dt, dl);
    shg_dbuf_clear(&b);
}

/* 2. distinct large answers do not grow the cache past cache_bytes */
static void test_cache_bytes(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    long before = rss_kb(D.pid);
    for (int i = 0; i < 24; i++) {
        char body[200];
        /* about 3.3 MB of pdf each, distinct by duration */
        snprintf(body, sizeof body, "{\"labels\":\"g:%d.%02d p:50\",\"format\":\"pdf\"}", 50, i);
        du_resp r;
        du_post_json(D.port, body, &r);
        CHECK(r.status == 200 && r.body_len > 1000000, "request %d: %d (%zu bytes)", i, r.status,
              r.body_len);
        du_resp_free(&r);
    }
    long after = rss_kb(D.pid);
    printf("  RSS %ld kB -> %ld kB after 24 distinct ~3.3 MB answers (cache_bytes 16 MB)\n", before,
           after);
    /* without the byte bound the cache keeps all 24 (~80 MB, ~105 MB RSS) */
    CHECK(!RSS_MEANINGFUL || after - before < 70000, "RSS grew by %ld kB", after - before);
}

/* 4. a selection of one id 5000 times trains on it once; unknown ids 422 */
static void test_train_selection(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    du_resp r;
    du_request(D.port, "GET", "/v1/recordings", auth, NULL, 0, &r);
    json_t *j = json_loads(r.body ? r.body : "", 0, NULL);
    const char *id = json_string_value(
        json_object_get(json_array_get(json_object_get(j, "recordings"), 0), "id"));
    char idc[64] = "";
    if (id)
        snprintf(idc, sizeof idc, "%s", id);
    json_decref(j);
    du_resp_free(&r);
    CHECK(idc[0], "a stored recording");
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 22);
    shg_dbuf_puts(&b, "{\"recordings\":[");
    for (int i = 0; i < 5000; i++)
        shg_dbuf_printf(&b, "%s\"%s\"", i ? "," : "", idc);
    shg_dbuf_puts(&b, "]}");
    char h[256];
    snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
    long before = rss_kb(D.pid);
    du_request(D.port, "POST", "/v1/train", h, b.data, b.len, &r);
    CHECK(r.status == 202, "train %d %s", r.status, r.body ? r.body : "");
    j = json_loads(r.body ? r.body : "", 0, NULL);
    CHECK(json_integer_value(json_object_get(j, "recordings")) == 1, "one recording selected: %s",
          r.body ? r.body : "");
    char loc[128];
    snprintf(loc, sizeof loc, "/v1/train/%s", json_string_value(json_object_get(j, "id")));
    json_decref(j);
    du_resp_free(&r);
    /* it fails (two 30-frame segments are too few for the questions' leaves
     * or succeeds); either way it ends, and memory stays bounded */
    char state[32] = "";
    for (double t0 = du_now(); du_now() - t0 < 60;) {
        du_request(D.port, "GET", loc, NULL, NULL, 0, &r);
        j = json_loads(r.body ? r.body : "", 0, NULL);
        snprintf(state, sizeof state, "%s", json_string_value(json_object_get(j, "state")));
        const char *err = json_string_value(json_object_get(j, "error"));
        if (err)
            CHECK(!strstr(err, du_tmp), "no server path in a public error: %s", err);
        json_decref(j);
        du_resp_free(&r);
        if (!strcmp(state, "succeeded") || !strcmp(state, "failed"))
            break;
        usleep(50000);
    }
    CHECK(!strcmp(state, "succeeded") || !strcmp(state, "failed"), "job ended: %s", state);
    long after = rss_kb(D.pid);
    CHECK(!RSS_MEANINGFUL || after - before < 200000, "RSS grew by %ld kB", after - before);
    /* an unknown id is refused now, with its place */
    const char *unk = "{\"recordings\":[\"nope-0000\"]}";
    du_request(D.port, "POST", "/v1/train", h, unk, strlen(unk), &r);
    CHECK(r.status == 422 && strstr(r.body, "/recordings/0"), "unknown id %d %s", r.status,
          r.body ? r.body : "");
    du_resp_free(&r);
    shg_dbuf_clear(&b);
    /* no model file left behind by a failed job, at most keep_models + 2 */
    char cmd[400];
    snprintf(cmd, sizeof cmd, "test $(ls %s/state/models | wc -l) -le 3", du_tmp);
    CHECK(du_run(cmd) == 0, "models pruned / no orphans");
}

/* 6. framing and protocol edges */
static void test_http_edges(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    du_resp r;
    const char *two = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
                      "Content-Type: application/json\r\nContent-Length: 16\r\n"
                      "Content-Length: 5\r\n\r\n{\"labels\":\"g\"}  ";
    du_exchange(D.port, two, strlen(two), 5, &r);
    CHECK(r.status == 400 && r.body && strstr(r.body, "Content-Length"), "two lengths: %d",
          r.status);
    du_resp_free(&r);
    const char *gz = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
                     "Content-Type: application/json\r\nTransfer-Encoding: gzip\r\n\r\nabcdef";
    du_exchange(D.port, gz, strlen(gz), 5, &r);
    CHECK(r.status == 501, "gzip transfer coding answered: %d", r.status);
    du_resp_free(&r);
    /* #31.3 and #31.8: framing a proxy could read otherwise is 400, and
     * nothing after it on the connection runs as a request of its own */
    static const char *const smuggle = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\n"
                                       "Content-Type: application/json\r\nContent-Length: 16\r\n\r\n"
                                       "{\"labels\":\"g\"}";
    static const struct {
        const char *name, *head, *says;
    } framings[] = {
        {"Content-Length and chunked", "Content-Length: 1\r\nTransfer-Encoding: chunked\r\n",
         "both Content-Length and Transfer-Encoding"},
        {"space before the colon", "Content-Length : 107\r\n", "whitespace"},
        {"two Transfer-Encoding", "Transfer-Encoding: chunked\r\nTransfer-Encoding: gzip\r\n",
         "2 Transfer-Encoding"},
        {"a tab in a name", "X-A\tB: 1\r\nContent-Length: 107\r\n", "whitespace"},
    };
    /* and on a path that is no route (it used to answer 404 first) */
    static const char *const paths[] = {"/v1/synthesize", "/nothing-here"};
    for (size_t k = 0; k < 2 * sizeof framings / sizeof framings[0]; k++) {
        size_t i = k % (sizeof framings / sizeof framings[0]);
        char req[1024];
        /* the "body" is a whole second request (107 bytes) */
        int n = snprintf(req, sizeof req,
                         "POST %s HTTP/1.1\r\nHost: x\r\n"
                         "Content-Type: application/json\r\n%s\r\n%s",
                         paths[k / (sizeof framings / sizeof framings[0])], framings[i].head,
                         smuggle);
        du_exchange(D.port, req, (size_t)n, 3, &r);
        int responses = 1;
        for (const char *q = r.body; q && (q = strstr(q, "HTTP/1.1 ")); q++)
            responses++;
        const char *path = paths[k / (sizeof framings / sizeof framings[0])];
        CHECK(r.status == 400 && r.body && strstr(r.body, framings[i].says),
              "%s to %s: %d %.200s", framings[i].name, path, r.status, r.body ? r.body : "");
        CHECK(responses == 1, "%s to %s: %d responses (a smuggled request ran)", framings[i].name,
              path, responses);
        du_resp_free(&r);
    }
    /* a chunked body past max_body_bytes (1 MB): the server stops reading
     * it and closes, instead of reading 1 GiB first */
    int fd = du_connect(D.port);
    const char *h = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                    "Transfer-Encoding: chunked\r\n\r\n";
    ssize_t w = write(fd, h, strlen(h));
    static char chunk[70000];
    int n = snprintf(chunk, sizeof chunk, "10000\r\n");
    memset(chunk + n, ' ', 65536);
    memcpy(chunk + n + 65536, "\r\n", 2);
    size_t clen = (size_t)n + 65538, sent = 0;
    struct timeval tv = {2, 0};
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    for (int i = 0; i < 1600 && w > 0; i++) { /* up to 100 MB */
        w = write(fd, chunk, clen);
        if (w > 0)
            sent += (size_t)w;
    }
    close(fd);
    printf("  chunked body past the cap: connection closed after %zu bytes\n", sent);
    CHECK(w <= 0 && sent < 16u << 20, "closed early: %zu bytes sent", sent);
    du_request(D.port, "GET", "/healthz", NULL, NULL, 0, &r);
    CHECK(r.status == 200, "serves after: %d", r.status);
    du_resp_free(&r);
    /* heads libmicrohttpd refuses before any handler runs: the right status
     * (its own short HTML, which carries nothing of the request), and the
     * daemon goes on */
    static const struct {
        const char *what;
        int status;
    } heads[] = {{"bad length", 400}, {"long URL", 414}, {"many headers", 431}};
    for (int k = 0; k < 3; k++) {
        shg_dbuf q;
        shg_dbuf_init(&q, 1 << 20);
        if (k == 0)
            shg_dbuf_puts(&q, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n");
        else if (k == 1) {
            shg_dbuf_puts(&q, "GET /");
            for (int i = 0; i < 70000; i++)
                shg_dbuf_puts(&q, "a");
            shg_dbuf_puts(&q, " HTTP/1.1\r\nHost: x\r\n\r\n");
        } else {
            shg_dbuf_puts(&q, "GET /healthz HTTP/1.1\r\nHost: x\r\n");
            for (int i = 0; i < 5000; i++)
                shg_dbuf_printf(&q, "X-H%d: v\r\n", i);
            shg_dbuf_puts(&q, "\r\n");
        }
        du_exchange(D.port, q.data, q.len, 5, &r);
        CHECK(r.status == heads[k].status, "%s: %d", heads[k].what, r.status);
        CHECK(!r.body || !strstr(r.body, "aaaa"), "%s: nothing echoed", heads[k].what);
        du_resp_free(&r);
        shg_dbuf_clear(&q);
    }
    du_request(D.port, "GET", "/healthz", NULL, NULL, 0, &r);
    CHECK(r.status == 200, "serves after refused heads: %d", r.status);
    du_resp_free(&r);
    /* the bearer scheme is case-insensitive */
    char lower[128];
    snprintf(lower, sizeof lower, "Authorization: bearer %s\r\n", token);
    du_request(D.port, "POST", "/v1/model/rollback", lower, NULL, 0, &r);
    CHECK(r.status != 401, "lower-case bearer accepted: %d", r.status);
    du_resp_free(&r);
    /* ?speed=1e23 (UBSan: a double out of long long's range) */
    du_request(D.port, "GET", "/v1/synthesize?labels=g&speed=100000000000000000000000", NULL,
               NULL, 0, &r);
    CHECK(r.status == 422, "speed 1e23: %d", r.status);
    du_resp_free(&r);
}

/* 7. token guessing is slowed: 429 past auth_failures_per_s */
static void test_token_guessing(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    int s401 = 0, s429 = 0;
    for (int i = 0; i < 40; i++) {
        du_resp r;
        du_request(D.port, "POST", "/v1/model/rollback", "Authorization: Bearer wrong-token-xx\r\n",
                   NULL, 0, &r);
        s401 += r.status == 401;
        s429 += r.status == 429;
        du_resp_free(&r);
    }
    CHECK(s429 > 0 && s401 <= 20, "40 wrong tokens at once: %d x 401, %d x 429", s401, s429);
    sleep(1);
    du_resp r;
    du_request(D.port, "POST", "/v1/model/rollback", auth, NULL, 0, &r);
    CHECK(r.status != 401 && r.status != 429, "the right token still works: %d", r.status);
    du_resp_free(&r);
}

/* 7. a full disk: 507 with the reason, nothing stored half */
static void test_full_disk(void)
{
    if (geteuid() != 0) {
        CHECK_SKIP("needs root to mount a small tmpfs");
        return;
    }
    char dir[200];
    snprintf(dir, sizeof dir, "%s/small", du_tmp);
    mkdir(dir, 0755);
    if (mount("tmpfs", dir, "tmpfs", 0, "size=256k")) {
        CHECK_SKIP("cannot mount a tmpfs here");
        return;
    }
    /* two models and their pointers, so that a rollback has one to go to */
    char cmd[4096];
    snprintf(cmd, sizeof cmd,
             "mkdir -p %s/state/models && cp %s %s/state/models/a.shg && cp %s "
             "%s/state/models/b.shg && echo a.shg > %s/state/current && echo b.shg > "
             "%s/state/previous",
             dir, du_model, dir, du_model, dir, dir, dir);
    CHECK(du_run(cmd) == 0, "a state directory with two models: %s", cmd);
    du_daemon d2;
    char st[260], tf[200], tok[260];
    snprintf(st, sizeof st, "state_dir=%s/state", dir);
    snprintf(tf, sizeof tf, "%s/token", du_tmp);
    snprintf(tok, sizeof tok, "token_file=%s", tf);
    const char *args[] = {"--set", st, "--set", tok, NULL};
    if (du_start(&d2, args, NULL, NULL, NULL)) {
        int s507 = 0, others = 0;
        rec_frames = 600; /* ~100 kB stored each: 256 kB are full after 2 or 3 */
        char *body = recording("20", "30");
        rec_frames = 60;
        for (int i = 0; i < 8; i++) {
            char h[256];
            snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
            du_resp r;
            du_request(d2.port, "POST", "/v1/recordings", h, body, strlen(body), &r);
            s507 += r.status == 507;
            others += r.status != 201 && r.status != 507;
            if (r.status == 507)
                CHECK(strstr(r.body, "disk") != NULL, "507 says why: %s", r.body);
            du_resp_free(&r);
        }
        free(body);
        CHECK(s507 > 0 && others == 0, "full disk: %d x 507, %d other errors", s507, others);
        du_resp r;
        du_request(d2.port, "GET", "/healthz", NULL, NULL, 0, &r);
        CHECK(r.status == 200, "serves on a full disk");
        du_resp_free(&r);
        /* #31.9: a rollback on the full disk is 507 as well (was 503, "retry");
         * the last bytes a recording left taken too, so a pointer file cannot
         * be written either */
        snprintf(cmd, sizeof cmd, "head -c 1000000 /dev/zero > %s/fill 2>/dev/null", dir);
        du_run(cmd);
        du_request(d2.port, "POST", "/v1/model/rollback", auth, NULL, 0, &r);
        CHECK(r.status == 507 && r.body && strstr(r.body, "disk"), "rollback on a full disk: %d %s",
              r.status, r.body ? r.body : "");
        CHECK(!du_header(&r, "Retry-After"), "no Retry-After on 507");
        du_resp_free(&r);
        /* a read-only state directory: 500 that says so, not "503 overloaded,
         * retry after 1 s" */
        if (mount(NULL, dir, NULL, MS_REMOUNT | MS_RDONLY, NULL) == 0) {
            char h[256];
            snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
            char *small = recording("20", "30");
            du_request(d2.port, "POST", "/v1/recordings", h, small, strlen(small), &r);
            free(small);
            CHECK(r.status == 500 && r.body && strstr(r.body, "state-not-writable") &&
                      !du_header(&r, "Retry-After"),
                  "upload to a read-only state: %d %s", r.status, r.body ? r.body : "");
            du_resp_free(&r);
            du_request(d2.port, "POST", "/v1/model/rollback", auth, NULL, 0, &r);
            CHECK(r.status == 500 && r.body && strstr(r.body, "read-only"),
                  "rollback on a read-only state: %d %s", r.status, r.body ? r.body : "");
            du_resp_free(&r);
            du_request(d2.port, "GET", "/healthz", NULL, NULL, 0, &r);
            CHECK(r.status == 200, "serves on a read-only state directory");
            du_resp_free(&r);
        } else {
            CHECK(0, "remount the tmpfs read-only: %s", strerror(errno));
        }
        du_stop(&d2);
    } else {
        CHECK(0, "daemon on the small state dir starts");
    }
    umount2(dir, MNT_DETACH);
}

/* #31.10: with a token configured the corpus (recordings of a person's
 * hands) is not public: listing and reading it need the token, unless
 * public_recordings; a server without a token keeps it readable. */
static void test_recordings_private(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    du_resp r;
    du_request(D.port, "GET", "/v1/recordings", auth, NULL, 0, &r);
    CHECK(r.status == 200, "the list with the token: %d", r.status);
    char id[64] = "";
    const char *p = r.body ? strstr(r.body, "\"id\":\"") : NULL;
    if (p)
        snprintf(id, sizeof id, "%.20s", p + 6);
    du_resp_free(&r);
    CHECK_NEED(id[0], "a stored recording (test_poisoned_upload stores one)");
    char item[128];
    snprintf(item, sizeof item, "/v1/recordings/%s", id);
    static const char *const methods[] = {"GET", "HEAD"};
    for (int m = 0; m < 2; m++) {
        du_request(D.port, methods[m], "/v1/recordings", NULL, NULL, 0, &r);
        CHECK(r.status == 401 && du_header(&r, "WWW-Authenticate"), "%s the list without: %d",
              methods[m], r.status);
        du_resp_free(&r);
        du_request(D.port, methods[m], item, NULL, NULL, 0, &r);
        CHECK(r.status == 401, "%s %s without the token: %d", methods[m], item, r.status);
        du_resp_free(&r);
        du_request(D.port, methods[m], item, auth, NULL, 0, &r);
        CHECK(r.status == 200, "%s %s with it: %d", methods[m], item, r.status);
        du_resp_free(&r);
    }
    /* the key opens it; no token at all leaves it open (nothing can be uploaded) */
    char tf[200], tok[260], st2[260];
    snprintf(tf, sizeof tf, "%s/token", du_tmp);
    snprintf(tok, sizeof tok, "token_file=%s", tf);
    snprintf(st2, sizeof st2, "state_dir=%s/state-open", du_tmp); /* not D's */
    const char *open_args[] = {"--set", tok, "--set", "public_recordings=true", "--set", st2, NULL};
    const char *none_args[] = {"--set", "token_file=", "--set", st2, NULL};
    const char *const *variants[] = {open_args, none_args};
    for (int v = 0; v < 2; v++) {
        du_daemon d2;
        CHECK(du_start(&d2, variants[v], NULL, NULL, NULL), "a second daemon");
        du_request(d2.port, "GET", "/v1/recordings", NULL, NULL, 0, &r);
        CHECK(r.status == 200, "%s: the list without a token: %d",
              v ? "no token_file" : "public_recordings", r.status);
        du_resp_free(&r);
        du_stop(&d2);
    }
}

/* 3. ~1100 slow connections leave a normal request answered in 100 ms */
static void test_slowloris(void)
{
    CHECK_NEED(started, "the daemon (test_start)");
    struct rlimit rl;
    getrlimit(RLIMIT_NOFILE, &rl);
    if (rl.rlim_cur < 1300 && rl.rlim_max >= 1300) {
        rl.rlim_cur = 1300;
        setrlimit(RLIMIT_NOFILE, &rl);
    }
    enum { N = 1100 };
    static int fds[N];
    int open_n = 0;
    for (int i = 0; i < N; i++) {
        fds[i] = du_connect(D.port);
        if (fds[i] < 0)
            break;
        open_n++;
        ssize_t w = write(fds[i], "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ", 40);
        (void)w;
    }
    CHECK(open_n == N, "opened %d slow connections", open_n);
    usleep(200000);
    double worst = 0;
    int okc = 0;
    for (int k = 0; k < 5; k++) {
        double t0 = du_now();
        du_resp r;
        du_request(D.port, "GET", "/healthz", NULL, NULL, 0, &r);
        double dt = du_now() - t0;
        worst = dt > worst ? dt : worst;
        okc += r.status == 200;
        du_resp_free(&r);
        for (int i = 0; i < open_n; i++) { /* one more byte each: still "active" */
            ssize_t w = write(fds[i], "a", 1);
            (void)w;
        }
    }
    printf("  %d slow connections: 5 normal requests, slowest %.1f ms\n", open_n, worst * 1e3);
    CHECK(okc == 5 && worst < 0.1, "normal requests %d/5, slowest %.1f ms", okc, worst * 1e3);
    /* and the trickling ones are cut at request_timeout_s (3 s here), however
     * steadily they send: every one sees the end within 3 + 2 s */
    double t0 = du_now();
    int cut = 0;
    static char gone[N];
    memset(gone, 0, sizeof gone);
    while (du_now() - t0 < 6 && cut < open_n) {
        for (int i = 0; i < open_n; i++) {
            if (gone[i])
                continue;
            ssize_t w = write(fds[i], "a", 1);
            char b[256];
            struct pollfd pf = {fds[i], POLLIN, 0};
            if (w < 0 || (poll(&pf, 1, 0) > 0 && read(fds[i], b, sizeof b) <= 0)) {
                gone[i] = 1;
                cut++;
            }
        }
        usleep(300000);
    }
    double dt = du_now() - t0;
    printf("  the %d trickling connections were cut after %.1f s\n", cut, dt);
    CHECK(cut == open_n && dt < 5.5, "cut %d of %d within %.1f s", cut, open_n, dt);
    for (int i = 0; i < open_n; i++)
        close(fds[i]);
}

/* 5/7. the bodies of all connections together stay within
 * max_buffered_bytes: slow uploads holding their bodies open cannot take
 * the daemon's memory (4096 connections x 1 MB would be 4 GB) */
static void test_body_budget(void)
{
    du_daemon d2;
    char st[260], tf[200], tok[260];
    snprintf(st, sizeof st, "state_dir=%s/budget", du_tmp);
    snprintf(tf, sizeof tf, "%s/token", du_tmp);
    snprintf(tok, sizeof tok, "token_file=%s", tf);
    const char *args[] = {"--set", st, "--set", tok, "--set", "max_buffered_bytes=3000000", NULL};
    if (!du_start(&d2, args, NULL, NULL, NULL)) {
        CHECK(0, "start");
        return;
    }
    int fds[3];
    char head[512];
    snprintf(head, sizeof head,
             "POST /v1/recordings HTTP/1.1\r\nHost: x\r\n%sContent-Type: application/json\r\n"
             "Content-Length: 1499000\r\n\r\n{\"fps\":30,",
             auth);
    for (int i = 0; i < 2; i++) { /* two bodies of 1.499 MB on their way: 2.998 of 3 MB */
        fds[i] = du_connect(d2.port);
        ssize_t w = write(fds[i], head, strlen(head));
        (void)w;
    }
    usleep(500000);
    du_resp r;
    char *body = recording("20", "30");
    char h[256];
    snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
    du_request(d2.port, "POST", "/v1/recordings", h, body, strlen(body), &r);
    CHECK(r.status == 503 && du_header(&r, "Retry-After"), "a third body over the budget: %d",
          r.status);
    du_resp_free(&r);
    close(fds[0]);
    close(fds[1]);
    usleep(300000); /* their reservations go with them */
    du_request(d2.port, "POST", "/v1/recordings", h, body, strlen(body), &r);
    CHECK(r.status == 201, "within the budget again: %d", r.status);
    du_resp_free(&r);
    free(body);
    du_stop(&d2);
}

/* 3. per_ip_connections: one address cannot take every connection */
static void test_per_ip(void)
{
    du_daemon d2;
    char st[260];
    snprintf(st, sizeof st, "state_dir=%s/perip", du_tmp);
    const char *args[] = {"--set", st, "--set", "per_ip_connections=20", NULL};
    if (!du_start(&d2, args, NULL, NULL, NULL)) {
        CHECK(0, "start");
        return;
    }
    usleep(300000); /* du_start's own probe connection is gone */
    int fds[20], open_n = 0;
    for (int i = 0; i < 20; i++)
        if ((fds[i] = du_connect(d2.port)) >= 0)
            open_n++;
    usleep(200000);
    du_resp r;
    du_request(d2.port, "GET", "/healthz", NULL, NULL, 0, &r);
    CHECK(open_n == 20 && r.status == 0, "the 21st connection from one address is refused: %d",
          r.status);
    du_resp_free(&r);
    for (int i = 0; i < open_n; i++)
        close(fds[i]);
    usleep(300000);
    du_request(d2.port, "GET", "/healthz", NULL, NULL, 0, &r);
    CHECK(r.status == 200, "served again once they close: %d", r.status);
    du_resp_free(&r);
    du_stop(&d2);
}

static int grep_log(const du_daemon *d, const char *text)
{
    char cmd[900];
    snprintf(cmd, sizeof cmd, "grep -q '%s' %s", text, d->log);
    return du_run(cmd) == 0;
}

/* 7. a start takes the corpus from STATE/index, and the index never lies:
 * a missing file drops its entry, a damaged index means parsing again, a
 * poisoned file written by an older version is quarantined */
static void test_index(void)
{
    du_daemon d2;
    char st[260], tf[200], tok[260], dir[200];
    snprintf(dir, sizeof dir, "%s/idx", du_tmp);
    snprintf(st, sizeof st, "state_dir=%s", dir);
    snprintf(tf, sizeof tf, "%s/token", du_tmp);
    snprintf(tok, sizeof tok, "token_file=%s", tf);
    const char *args[] = {"--set", st, "--set", tok, NULL};
    if (!du_start(&d2, args, NULL, NULL, NULL)) {
        CHECK(0, "start");
        return;
    }
    char *body = recording("20", "30");
    for (int i = 0; i < 12; i++) {
        char h[256];
        snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
        du_resp r;
        du_request(d2.port, "POST", "/v1/recordings", h, body, strlen(body), &r);
        CHECK(r.status == 201, "upload %d: %d", i, r.status);
        du_resp_free(&r);
    }
    free(body);
    du_resp before;
    du_request(d2.port, "GET", "/v1/recordings", auth, NULL, 0, &before);
    du_stop(&d2);
    CHECK(du_start(&d2, args, NULL, NULL, NULL), "restart");
    CHECK(grep_log(&d2, "corpus: 12 recordings in .* (0 parsed"), "started from the index");
    du_resp after;
    du_request(d2.port, "GET", "/v1/recordings", auth, NULL, 0, &after);
    CHECK(before.body && after.body && !strcmp(before.body, after.body),
          "the same list from the index");
    du_resp_free(&after);
    du_stop(&d2);
    /* a damaged index: everything parsed again, the same list */
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "head -c 200 %s/index > %s/i2 && mv %s/i2 %s/index", dir, dir, dir,
             dir);
    du_run(cmd);
    CHECK(du_start(&d2, args, NULL, NULL, NULL), "restart on a damaged index");
    CHECK(grep_log(&d2, "corpus: 12 recordings"), "all 12 found");
    du_request(d2.port, "GET", "/v1/recordings", auth, NULL, 0, &after);
    CHECK(before.body && after.body && !strcmp(before.body, after.body), "the same list, parsed");
    du_resp_free(&after);
    du_stop(&d2);
    /* a file gone behind the daemon's back, and one poisoned by an older
     * version (an angle of 1e155): 10 left, one quarantined */
    snprintf(cmd, sizeof cmd,
             "cd %s/corpus && ls *.json | head -1 | xargs rm && f=$(ls *.json | head -1) && "
             "sed -i 's/20/1e155/' $f",
             dir);
    CHECK(du_run(cmd) == 0, "damage the corpus");
    CHECK(du_start(&d2, args, NULL, NULL, NULL), "restart on a damaged corpus");
    CHECK(grep_log(&d2, "corpus: 10 recordings"), "10 left");
    CHECK(grep_log(&d2, "1 stored recordings fail validation"), "one quarantined");
    du_request(d2.port, "GET", "/v1/recordings", auth, NULL, 0, &after);
    CHECK(after.body && strstr(after.body, "\"count\":10"), "the list says 10");
    du_resp_free(&after);
    du_resp_free(&before);
    du_stop(&d2);
}

/* A gauge or counter of /metrics, or -1. */
static double metric(int port, const char *name)
{
    du_resp r;
    du_request(port, "GET", "/metrics", NULL, NULL, 0, &r);
    double v = -1;
    char key[128];
    snprintf(key, sizeof key, "\n%s ", name);
    const char *p = r.body ? strstr(r.body, key) : NULL;
    if (p)
        v = atof(p + strlen(key));
    du_resp_free(&r);
    return v;
}

/* ---- #31.1: what one request may cost ---------------------------------- */

/* A synthesis body of n random labels of secs seconds each, with extra
 * JSON members (",\"gv\":true"); left: the same labels for the left hand. */
static char *long_request(int n, double secs, const char *extra, int left)
{
    static const char *const L[6] = {"g", "c", "p", "1", "3", "4"};
    shg_dbuf l;
    shg_dbuf_init(&l, 1 << 20);
    for (int i = 0; i < n; i++)
        shg_dbuf_printf(&l, "%s%s:%g", i ? " " : "", L[(i * 7 + i / 3) % 6], secs);
    shg_dbuf_add(&l, "", 1);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 21);
    shg_dbuf_printf(&b, "{\"labels\":\"%s\"%s", l.data, extra);
    if (left)
        shg_dbuf_printf(&b, ",\"hand\":\"both\",\"left_labels\":\"%s\"", l.data);
    shg_dbuf_puts(&b, "}");
    shg_dbuf_clear(&l);
    return shg_dbuf_take(&b, NULL);
}

static const char *paper_request = "{\"labels\":\"g 1 c 3 4 p\"}";

/* A number member of a JSON body, or -1. */
static double json_number(const char *body, const char *key)
{
    json_t *j = body ? json_loads(body, 0, NULL) : NULL;
    double v = j && json_is_number(json_object_get(j, key)) ? json_number_value(json_object_get(j, key)) : -1;
    json_decref(j);
    return v;
}

/* The attack's request (1 000 labels x 3.6 s, gv_weight 10, both hands,
 * glb: ~20 CPU-s) is refused before it runs, naming its cost and the
 * limit; the default limit admits the longest plain request. */
static void test_request_cost(void)
{
    CHECK_NEED(started, "the daemon");
    char *body = long_request(1000, 3.6, ",\"gv\":true,\"gv_weight\":10,\"format\":\"glb\"", 1);
    du_resp r;
    double t0 = du_now();
    du_post_json(D.port, body, &r);
    double dt = du_now() - t0;
    CHECK(r.status == 413 && r.body && strstr(r.body, "urn:shigusa:problem:too-costly"),
          "the costliest request: 413 too-costly (got %d %s)", r.status, r.body ? r.body : "");
    double cost = json_number(r.body, "cost"), limit = json_number(r.body, "limit");
    CHECK(limit == 120000 && cost > 5 * limit,
          "the problem names the cost (%.0f) and the default limit (%.0f)", cost, limit);
    CHECK(json_number(r.body, "frames") == 216000, "and the frames of both hands (%.0f)",
          json_number(r.body, "frames"));
    CHECK(dt < 2.0, "refused before it runs (%.2f s)", dt);
    du_resp_free(&r);
    free(body);
    du_post_json(D.port, paper_request, &r);
    CHECK(r.status == 200, "the paper request still answers 200");
    du_resp_free(&r);
}

/* A request whose cost the estimate misjudges (here: admitted by a limit
 * raised to 2e9) stops at its deadline with problem+json; the worker
 * lives on. */
static void test_request_deadline(void)
{
    du_daemon d;
    static const char *const args[] = {"--set", "max_request_cost=2000000000", "--set",
                                       "job_timeout_ms=1500", "--set", "log_requests=false",
                                       NULL};
    CHECK_NEED(du_start(&d, args, NULL, NULL, NULL), "a daemon with job_timeout_ms=1500");
    char *body = long_request(1000, 3.6, ",\"gv\":true,\"gv_weight\":10", 0);
    du_resp r;
    double t0 = du_now();
    du_post_json(d.port, body, &r);
    double dt = du_now() - t0;
    CHECK(r.status == 503 && r.body && strstr(r.body, "urn:shigusa:problem:deadline-exceeded") &&
              strstr(r.body, "job_timeout_ms"),
          "a synthesis of ~10 CPU-s stops at the deadline: 503 deadline-exceeded (got %d %s)",
          r.status, r.body ? r.body : "");
    CHECK(dt < (TIME_MEANINGFUL ? 2.5 : 8.0), "answered %.2f s after it was sent (deadline 1.5 s)",
          dt);
    du_resp_free(&r);
    free(body);
    du_post_json(d.port, paper_request, &r);
    CHECK(r.status == 200, "the worker serves the next request");
    du_resp_free(&r);
    du_request(d.port, "GET", "/metrics", NULL, NULL, 0, &r);
    CHECK(r.body && strstr(r.body, "shigusa_jobs_past_deadline_total 1\n"),
          "/metrics counts the job stopped at its deadline");
    du_resp_free(&r);
    du_stop(&d);
}

/* While two of the costliest allowed requests run on a 2-worker daemon,
 * the paper request answers at once (the heavy lane keeps a worker for
 * light jobs), and both costly ones still answer 200. */
static void test_request_lanes(void)
{
    /* the costliest allowed: 1 000 labels of 3.6 s (108 000 frames, ~1.8
     * CPU-s) at the default limit; a sanitizer build, 5-15 times slower,
     * runs a tenth of it under a limit that makes it the costliest */
    int n = TIME_MEANINGFUL ? 1000 : 300;
    static char lim[64], tmo[64];
    snprintf(lim, sizeof lim, "max_request_cost=%d", TIME_MEANINGFUL ? 120000 : 36000);
    snprintf(tmo, sizeof tmo, "job_timeout_ms=%d", TIME_MEANINGFUL ? 10000 : 60000);
    static const char *args[] = {"--set", "workers=2", "--set", NULL, "--set", NULL,
                                 "--set", "log_requests=false", "--set", "cache_entries=0", NULL};
    args[3] = lim;
    args[5] = tmo;
    du_daemon d;
    CHECK_NEED(du_start(&d, args, NULL, NULL, NULL), "a daemon with 2 workers");
    char *b1 = long_request(n, 3.6, "", 0), *b2 = long_request(n, 3.6, ",\"seed\":1", 0);
    du_call c1, c2;
    du_call_synth(&c1, d.port, b1);
    du_call_synth(&c2, d.port, b2);
    /* until one runs and the other waits for the heavy lane */
    int seen = 0;
    for (double t0 = du_now(); !seen && du_now() - t0 < 10;) {
        seen = metric(d.port, "shigusa_heavy_running") == 1 &&
               metric(d.port, "shigusa_queue_heavy") == 1;
        if (!seen)
            nanosleep(&(struct timespec){0, 5 * 1000 * 1000}, NULL);
    }
    CHECK(seen, "one costly job runs, the other waits for the heavy lane");
    du_resp r;
    double worst = 0;
    int ok = 1;
    for (int i = 0; i < 5; i++) {
        double t0 = du_now();
        du_post_json(d.port, paper_request, &r);
        worst = fmax(worst, du_now() - t0);
        ok &= r.status == 200;
        du_resp_free(&r);
    }
    int s1 = du_call_join(&c1), s2 = du_call_join(&c2);
    CHECK(ok, "the paper request answers 200 while the costly ones run");
    CHECK(worst < (TIME_MEANINGFUL ? 0.1 : fmin(c1.seconds, c2.seconds) / 2),
          "at most %.3f s each (the costly ones took %.2f and %.2f s)", worst, c1.seconds,
          c2.seconds);
    CHECK(s1 == 200 && s2 == 200, "both costly requests answer 200 (%d, %d)", s1, s2);
    free(b1);
    free(b2);
    du_stop(&d);
}

/* ---- #31.2: slow readers ---------------------------------------------- */

/* A connection with a 4 kB receive buffer that sends req and reads
 * nothing: the server's answer stalls in the sockets. */
static int slow_reader(int port, const char *req, size_t len)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    int small = 4096;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd < 0 || connect(fd, (struct sockaddr *)&a, sizeof a) != 0 ||
        write(fd, req, len) != (ssize_t)len) {
        if (fd >= 0)
            close(fd);
        return -1;
    }
    return fd;
}

/* Read fd to its end (up to timeout s): 1 when the server closed it. */
static int drained_to_end(int fd, double timeout)
{
    char buf[65536];
    for (double t0 = du_now(); du_now() - t0 < timeout;) {
        struct pollfd pf = {fd, POLLIN, 0};
        if (poll(&pf, 1, 200) <= 0)
            continue;
        ssize_t n = read(fd, buf, sizeof buf);
        if (n <= 0)
            return 1;
    }
    return 0;
}

static char *synth_http(const char *body)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_printf(&b,
                    "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                    "Content-Length: %zu\r\n\r\n%s",
                    strlen(body), body);
    return shg_dbuf_take(&b, NULL);
}

/* Unread pdf answers are bounded together (max_answer_bytes: the third
 * gets 503 while two are held), a client that reads nothing is cut after
 * request_timeout_s (before: the answers stayed as long as one byte every
 * 10 s was read), and the bytes are released. */
static void test_slow_readers(void)
{
    /* a sanitizer build makes each answer in seconds: the first would be
     * cut before the second is held */
    int timeout = TIME_MEANINGFUL ? 2 : 30;
    /* and answers a third the size, within their deadline: a budget just
     * over two of them */
    int labels = TIME_MEANINGFUL ? 200 : 60;
    double budget = TIME_MEANINGFUL ? 50e6 : 15e6;
    static char tmo[64], bud[64];
    snprintf(tmo, sizeof tmo, "request_timeout_s=%d", timeout);
    snprintf(bud, sizeof bud, "max_answer_bytes=%.0f", budget);
    /* libmicrohttpd's own idle timeout (connection_timeout_s) would close
     * a connection that reads nothing first: set far beyond */
    static const char *args[] = {"--set", NULL, "--set", NULL, "--set", "cache_entries=0",
                                 "--set", "log_requests=false", "--set", "connection_timeout_s=600",
                                 "--set", "job_timeout_ms=120000", NULL};
    args[1] = tmo;
    args[3] = bud;
    du_daemon d;
    CHECK_NEED(du_start(&d, args, NULL, NULL, NULL), "a daemon with a small max_answer_bytes");
    /* 200 labels of 3.6 s as pdf: 21 600 frames, a 23 MB answer */
    char *body = long_request(labels, 3.6, ",\"format\":\"pdf\"", 0);
    char *req = synth_http(body);
    int fds[3];
    for (int i = 0; i < 2; i++)
        fds[i] = slow_reader(d.port, req, strlen(req));
    CHECK(fds[0] >= 0 && fds[1] >= 0, "two slow readers");
    double held = 0;
    for (double t0 = du_now(); du_now() - t0 < 60 && held < 0.8 * budget;)
        held = metric(d.port, "shigusa_answer_bytes");
    CHECK(held > 0.8 * budget && held <= budget, "two unread answers held: %.0f bytes", held);
    du_resp r;
    du_post_json(d.port, body, &r);
    CHECK(r.status == 503 && r.body && strstr(r.body, "max_answer_bytes"),
          "a third answer that would pass max_answer_bytes: 503 (got %d)", r.status);
    du_resp_free(&r);
    du_post_json(d.port, paper_request, &r);
    CHECK(r.status == 200, "a small answer still fits");
    du_resp_free(&r);
    /* request_timeout_s without reading: cut, and the bytes released */
    double t0 = du_now(), sent = 0;
    while (du_now() - t0 < timeout + 10 && metric(d.port, "shigusa_send_timeouts_total") < 2)
        nanosleep(&(struct timespec){0, 100 * 1000 * 1000}, NULL);
    sent = du_now() - t0;
    CHECK(metric(d.port, "shigusa_send_timeouts_total") == 2,
          "both slow readers cut (%.1f s after the first answer was in)", sent);
    CHECK(drained_to_end(fds[0], 5) && drained_to_end(fds[1], 5),
          "their connections end (the rest of the answer is not sent)");
    CHECK(metric(d.port, "shigusa_answer_bytes") == 0, "the answers' bytes are released");
    for (int i = 0; i < 2; i++)
        if (fds[i] >= 0)
            close(fds[i]);
    /* a client that reads steadily is not cut, however long it takes */
    int fd = slow_reader(d.port, req, strlen(req));
    size_t got = 0;
    char buf[65536];
    int ended = 0;
    for (double t1 = du_now(); du_now() - t1 < 60 && !ended;) {
        struct pollfd pf = {fd, POLLIN, 0};
        if (poll(&pf, 1, 200) <= 0)
            continue;
        ssize_t n = read(fd, buf, got < 1000000 ? 4096 : sizeof buf); /* slowly at first */
        if (n <= 0)
            ended = 1;
        else
            got += (size_t)n;
        if (got < 1000000)
            nanosleep(&(struct timespec){0, 20 * 1000 * 1000}, NULL); /* ~200 kB/s */
    }
    CHECK(got > (size_t)(0.4 * budget), "a client reading its first MB at ~200 kB/s gets the whole answer (%zu "
                          "bytes)",
          got);
    if (fd >= 0)
        close(fd);
    free(req);
    free(body);
    du_stop(&d);
}

/* 30 unread downloads of a 5 MB recording are sent from its file: the
 * daemon does not hold 30 copies (before: 1.26 GB for 30 x 42.5 MB). */
static void test_recording_downloads(void)
{
    CHECK_NEED(started, "the daemon");
    int keep = rec_frames;
    rec_frames = 40000;
    char *body = recording("10", "30");
    rec_frames = keep;
    du_resp r;
    upload(body, &r);
    CHECK(r.status == 201, "a %zu-byte recording uploaded (%d)", strlen(body), r.status);
    json_t *j = r.body ? json_loads(r.body, 0, NULL) : NULL;
    char id[64] = "";
    if (j && json_is_string(json_object_get(j, "id")))
        snprintf(id, sizeof id, "%s", json_string_value(json_object_get(j, "id")));
    json_decref(j);
    du_resp_free(&r);
    CHECK_NEED(id[0], "the recording's id");
    char req[512];
    snprintf(req, sizeof req, "GET /v1/recordings/%s HTTP/1.1\r\nHost: x\r\n%s\r\n", id, auth);
    long before = rss_kb(D.pid);
    int fds[30];
    for (int i = 0; i < 30; i++)
        fds[i] = slow_reader(D.port, req, strlen(req));
    nanosleep(&(struct timespec){1, 0}, NULL);
    long during = rss_kb(D.pid);
    double held = metric(D.port, "shigusa_answer_bytes");
    CHECK(held == 0, "no download is held in memory (%.0f bytes)", held);
    if (RSS_MEANINGFUL)
        CHECK(during - before < 40000, "30 unread downloads of %zu bytes: RSS +%ld kB",
              strlen(body), during - before);
    /* and one read to its end is the stored bytes */
    int fd = du_connect(D.port);
    size_t got = 0;
    if (fd >= 0 && write(fd, req, strlen(req)) > 0) {
        char buf[65536];
        ssize_t n;
        shutdown(fd, SHUT_WR);
        while ((n = read(fd, buf, sizeof buf)) > 0)
            got += (size_t)n;
        close(fd);
    }
    CHECK(got > strlen(body), "a download read to its end: %zu bytes (head and body)", got);
    for (int i = 0; i < 30; i++)
        if (fds[i] >= 0)
            close(fds[i]);
    free(body);
}

/* ---- #31.5, #31.6: uploads parsed off the I/O threads, glove memory ---- */

/* Four 16 MB uploads parsed at once no longer hold the I/O threads:
 * /healthz answers at once meanwhile (before: both I/O threads parsed). */
static void test_uploads_off_io_threads(void)
{
    static char st[200], tok[260];
    snprintf(st, sizeof st, "state_dir=%s/offio", du_tmp);
    snprintf(tok, sizeof tok, "token_file=%s/token", du_tmp);
    static const char *const args[] = {"--set", st, "--set", tok, "--set", "max_frames=200000",
                                       "--set", "log_requests=false", NULL};
    du_daemon d;
    CHECK_NEED(du_start(&d, args, NULL, NULL, NULL), "a daemon with a state directory");
    int keep = rec_frames;
    rec_frames = TIME_MEANINGFUL ? 120000 : 20000; /* sanitizers parse ~10 times slower */
    char *body = recording("10", "30");
    rec_frames = keep;
    char h[256];
    snprintf(h, sizeof h, "%sContent-Type: application/json\r\n", auth);
    du_call u[4];
    for (int i = 0; i < 4; i++)
        du_call_start(&u[i], d.port, "POST", "/v1/recordings", h, body);
    double worst = 0, t0 = du_now();
    int polls = 0, done = 0;
    while (!done && du_now() - t0 < 120) {
        double t1 = du_now();
        du_resp r;
        du_request(d.port, "GET", "/healthz", NULL, NULL, 0, &r);
        worst = fmax(worst, du_now() - t1);
        polls += r.status == 200;
        du_resp_free(&r);
        done = 1;
        for (int i = 0; i < 4; i++)
            done &= atomic_load(&u[i].status) != 0;
        nanosleep(&(struct timespec){0, 20 * 1000 * 1000}, NULL);
    }
    double took = du_now() - t0;
    int ok = 1;
    for (int i = 0; i < 4; i++)
        ok &= du_call_join(&u[i]) == 201;
    CHECK(ok, "four %zu-byte uploads stored (201)", strlen(body));
    CHECK(polls > 3, "/healthz polled %d times while they were parsed (%.2f s)", polls, took);
    printf("  4 uploads of %zu bytes: %.2f s; /healthz at worst %.1f ms (%d polls)\n", strlen(body),
           took, worst * 1e3, polls);
    if (TIME_MEANINGFUL)
        CHECK(worst <= 0.1, "/healthz answered within %.3f s each while they were parsed", worst);
    free(body);
    du_stop(&d);
}

/* A multipart body of the named parts (NULL-terminated name, filename,
 * data triples). */
static char *multipart(const char *boundary, const char *const *parts, size_t *len)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 26);
    for (int i = 0; parts[i]; i += 3)
        shg_dbuf_printf(&b,
                        "--%s\r\nContent-Disposition: form-data; name=\"%s\"; filename=\"%s\"\r\n"
                        "Content-Type: application/octet-stream\r\n\r\n%s\r\n",
                        boundary, parts[i], parts[i + 1], parts[i + 2]);
    shg_dbuf_printf(&b, "--%s--\r\n", boundary);
    return shg_dbuf_take(&b, len);
}

/* The glove: 1 column x 10^6 rows of "0" at 1000 fps (2 MB) peaked
 * at 719 MB; now within 3.5 x max_upload_bytes (here 16 MiB). */
static void test_glove_upload_memory(void)
{
    static char st[200], tok[260];
    snprintf(st, sizeof st, "state_dir=%s/glove", du_tmp);
    snprintf(tok, sizeof tok, "token_file=%s/token", du_tmp);
    static const char *const args[] = {"--set", st, "--set", tok, "--set",
                                       "max_upload_bytes=16777216", "--set", "log_requests=false",
                                       NULL};
    du_daemon d;
    CHECK_NEED(du_start(&d, args, NULL, NULL, NULL), "a daemon with max_upload_bytes 16 MiB");
    char *rows = malloc(2000001);
    for (int i = 0; i < 1000000; i++)
        memcpy(rows + 2 * i, "0\n", 2);
    rows[2000000] = '\0';
    const char *parts[] = {"glove", "rows.txt", rows,
                           "glove_map", "one.glove", "fps 1000\ncolumns 1\nindex_mcp_x 0 1 0\n",
                           "labels", "labels.txt", "0\t500\tg\n500\t1000\tp\n", NULL};
    size_t len = 0;
    char *body = multipart("shgb0undary", parts, &len);
    char h[300];
    snprintf(h, sizeof h, "%sContent-Type: multipart/form-data; boundary=shgb0undary\r\n", auth);
    long before = status_kb(d.pid, "VmHWM:");
    du_resp r;
    du_request(d.port, "POST", "/v1/recordings", h, body, len, &r);
    long peak = status_kb(d.pid, "VmHWM:");
    CHECK(r.status == 201 && r.body && strstr(r.body, "\"frames\":30000,"),
          "the glove imports to 30 000 frames at 30 fps (%d %.200s)", r.status,
          r.body ? r.body : "");
    du_resp_free(&r);
    printf("  glove of 10^6 rows (2 MB): VmHWM +%ld kB\n", peak - before);
    if (RSS_MEANINGFUL)
        CHECK(peak - before < 3.5 * 16384, "its import peaks %ld kB above the start (bound: 3.5 x "
                                           "max_upload_bytes = 57344 kB)",
              peak - before);
    free(body);
    free(rows);
    du_stop(&d);
}

int main(void)
{
    static const check_test tests[] = {FIXTURE(test_start),          T(test_poisoned_upload),
                                       T(test_recordings_private),
                                       T(test_cache_bytes),    T(test_train_selection),
                                       T(test_large_uploads),
                                       T(test_http_edges),     T(test_token_guessing),
                                       T(test_full_disk),      T(test_index),
                                       T(test_body_budget),    T(test_per_ip),
                                       T(test_slowloris),      T(test_request_cost),
                                       T(test_request_deadline), T(test_request_lanes),
                                       T(test_slow_readers),   T(test_recording_downloads),
                                       T(test_uploads_off_io_threads),
                                       T(test_glove_upload_memory)};
    signal(SIGPIPE, SIG_IGN);
    int rc = check_run("hardening", tests, (int)(sizeof tests / sizeof tests[0]));
    if (D.pid > 0)
        CHECK(du_stop(&D) == 0, "clean stop");
    du_teardown();
    return rc;
}
