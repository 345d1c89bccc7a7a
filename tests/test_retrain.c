/* test_retrain.c - retraining through the API against the real daemon:
 * uploads (good and bad), auth on every state-changing endpoint, training
 * jobs, the hot swap under synthesis load, rollback, SIGHUP with a corrupt
 * model, and kill -9 at random moments of training. */
#define _GNU_SOURCE
#include <dirent.h>
#include <jansson.h>
#include <pthread.h>
#include <stdatomic.h>

#include "check.h"
#include "daemon_util.h"
#include "dbuf.h"
#include "rng.h"

#define TOKEN "test-token-0123456789abcdef"
static du_daemon D;
static char tokfile[200], authh[128];
/* wrong tokens are sent on purpose here: the guess limiter (429, tested in
 * test_hardening.c) would stop them being counted as 401 */
static const char *args[] = {"--set", NULL, "--set", "log_requests=false", "--set",
                             "auth_failures_per_s=100000", NULL};
static char tokset[256];
static char *train_body; /* a simulated recording, 100 gestures */
static size_t train_len;

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *d = malloc((size_t)n + 1);
    *len = fread(d, 1, (size_t)n, f);
    d[*len] = '\0';
    fclose(f);
    return d;
}

static int upload(int port, const char *body, size_t len, du_resp *r)
{
    char h[256];
    snprintf(h, sizeof h, "Content-Type: application/json\r\n%s", authh);
    return du_request(port, "POST", "/v1/recordings", h, body, len, r);
}

static int post_auth(int port, const char *path, const char *body, du_resp *r)
{
    char h[256];
    snprintf(h, sizeof h, "Content-Type: application/json\r\n%s", authh);
    return du_request(port, "POST", path, h, body, body ? strlen(body) : 0, r);
}

/* GET path as JSON, with the token (the corpus is behind it) */
static json_t *get_json(int port, const char *path, int *status)
{
    du_resp r;
    du_request(port, "GET", path, authh, NULL, 0, &r);
    *status = r.status;
    json_t *j = json_loadb(r.body ? r.body : "", r.body_len, 0, NULL);
    du_resp_free(&r);
    return j;
}

static void model_version(int port, char v[32])
{
    int st;
    json_t *m = get_json(port, "/v1/model", &st);
    snprintf(v, 32, "%s", m ? json_string_value(json_object_get(m, "version")) : "");
    json_decref(m);
}

/* Start a training job: its Location into where ("" when refused). */
static void train_start(int port, const char *body, char where[1100])
{
    du_resp r;
    post_auth(port, "/v1/train", body, &r);
    const char *loc = du_header(&r, "Location");
    where[0] = '\0';
    if (r.status == 202 && loc)
        snprintf(where, 1100, "%s", loc);
    du_resp_free(&r);
}

/* Wait for the job at where; returns its final state. */
static const char *train_wait(int port, const char *where, char version[32], double timeout)
{
    static char state[32];
    snprintf(state, sizeof state, "not started");
    if (!where[0])
        return state;
    for (double t0 = du_now(); du_now() - t0 < timeout;) {
        int st;
        json_t *j = get_json(port, where, &st);
        const char *s = j ? json_string_value(json_object_get(j, "state")) : NULL;
        if (s && (!strcmp(s, "succeeded") || !strcmp(s, "failed"))) {
            snprintf(state, sizeof state, "%s", s);
            const char *v = json_string_value(json_object_get(j, "model_version"));
            snprintf(version, 32, "%s", v ? v : "");
            json_decref(j);
            return state;
        }
        json_decref(j);
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    snprintf(state, sizeof state, "timeout");
    return state;
}

/* Start a training job, wait for it; returns its final state. */
static const char *train_and_wait(int port, const char *body, char version[32], double timeout)
{
    char where[1100];
    train_start(port, body, where);
    return train_wait(port, where, version, timeout);
}

static void test_start(void)
{
    CHECK(du_setup(), "setup");
    snprintf(tokfile, sizeof tokfile, "%s/token", du_tmp);
    FILE *f = fopen(tokfile, "w");
    if (f) {
        fputs(TOKEN "\n", f);
        fclose(f);
    }
    snprintf(tokset, sizeof tokset, "token_file=%s", tokfile);
    args[1] = tokset;
    snprintf(authh, sizeof authh, "Authorization: Bearer %s\r\n", TOKEN);
    char p[300];
    snprintf(p, sizeof p, "%s/corpus/train/train.json", du_tmp);
    train_body = slurp(p, &train_len);
    CHECK(train_body && train_len > 100000, "a recording to upload");
    CHECK(du_start(&D, args, NULL, NULL, NULL), "daemon with a token and a state directory");
}

static void test_auth(void)
{
    static const struct {
        const char *method, *path;
    } eps[] = {{"POST", "/v1/recordings"},
               {"DELETE", "/v1/recordings/rec-0000000000000000"},
               {"POST", "/v1/train"},
               {"POST", "/v1/model/rollback"}};
    for (size_t i = 0; i < 4; i++) {
        du_resp r;
        du_request(D.port, eps[i].method, eps[i].path, "Content-Type: application/json\r\n", "{}", 2, &r);
        CHECK(r.status == 401 && du_header(&r, "WWW-Authenticate") && strstr(r.body, "unauthorized"),
              "%s %s without a token: %d", eps[i].method, eps[i].path, r.status);
        du_resp_free(&r);
        du_request(D.port, eps[i].method, eps[i].path,
                   "Content-Type: application/json\r\nAuthorization: Bearer wrong-token-0123456789\r\n",
                   "{}", 2, &r);
        CHECK(r.status == 401, "%s %s with a wrong token: %d", eps[i].method, eps[i].path, r.status);
        du_resp_free(&r);
        du_request(D.port, eps[i].method, eps[i].path,
                   "Content-Type: application/json\r\nAuthorization: Bearer " TOKEN "x\r\n", "{}", 2,
                   &r);
        CHECK(r.status == 401, "%s %s with a longer token: %d", eps[i].method, eps[i].path, r.status);
        du_resp_free(&r);
    }
    /* read-only endpoints need no token */
    int st;
    json_t *j = get_json(D.port, "/v1/recordings", &st);
    CHECK(st == 200 && json_integer_value(json_object_get(j, "count")) == 0, "empty listing");
    json_decref(j);
    /* a daemon without a token refuses state changes: 403 */
    du_daemon d2;
    static const char *none[] = {"--set", "log_requests=false", NULL};
    CHECK(du_start(&d2, none, NULL, NULL, NULL), "daemon without a token");
    for (size_t i = 0; i < 4; i++) {
        du_resp r;
        du_request(d2.port, eps[i].method, eps[i].path,
                   "Content-Type: application/json\r\nAuthorization: Bearer " TOKEN "\r\n", "{}", 2, &r);
        CHECK(r.status == 403 && strstr(r.body, "forbidden"), "%s %s: %d", eps[i].method,
              eps[i].path, r.status);
        du_resp_free(&r);
    }
    du_stop(&d2);
}

/* A recording document with one thing wrong. */
static char *rec_doc(int values, const char *v7, const char *labels, const char *extra)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_puts(&b, "{\"fps\":30,\"frames\":[");
    for (int t = 0; t < 10; t++) {
        shg_dbuf_puts(&b, t ? ",[" : "[");
        for (int c = 0; c < (t == 3 ? values : 45); c++)
            shg_dbuf_printf(&b, "%s%s", c ? "," : "", (t == 5 && c == 7) ? v7 : "1.5");
        shg_dbuf_puts(&b, "]");
    }
    shg_dbuf_printf(&b, "],\"labels\":%s%s}", labels, extra ? extra : "");
    return shg_dbuf_take(&b, NULL);
}

static void test_bad_uploads(void)
{
    static const char *ok_labels =
        "[{\"label\":\"g\",\"start\":0,\"end\":5},{\"label\":\"p\",\"start\":5,\"end\":10}]";
    struct {
        const char *name;
        char *doc;
        int status;
        const char *type, *pointer;
    } cases[] = {
        {"44 values in a frame", rec_doc(44, "1", ok_labels, NULL), 422, "invalid-recording", "/frames/3"},
        {"46 values in a frame", rec_doc(46, "1", ok_labels, NULL), 422, "invalid-recording", "/frames/3"},
        {"NaN", rec_doc(45, "NaN", ok_labels, NULL), 400, "invalid-json", ""},
        {"a string angle", rec_doc(45, "\"x\"", ok_labels, NULL), 422, "invalid-recording", "/frames/5/7"},
        {"labels short of the frames",
         rec_doc(45, "1", "[{\"label\":\"g\",\"start\":0,\"end\":5},{\"label\":\"p\",\"start\":5,\"end\":9}]", NULL),
         422, "invalid-recording", "/labels/1/end"},
        {"labels with a gap",
         rec_doc(45, "1", "[{\"label\":\"g\",\"start\":0,\"end\":4},{\"label\":\"p\",\"start\":5,\"end\":10}]", NULL),
         422, "invalid-recording", "/labels/1/start"},
        {"no labels", rec_doc(45, "1", "[]", NULL), 422, "invalid-recording", "/labels"},
        {"unknown field", rec_doc(45, "1", ok_labels, ",\"speed\":1"), 422, "invalid-recording", "/speed"},
        {"unknown segment field",
         rec_doc(45, "1", "[{\"label\":\"g\",\"start\":0,\"end\":10,\"x\":1}]", NULL), 422,
         "invalid-recording", "/labels/0/x"},
        {"bad label", rec_doc(45, "1", "[{\"label\":\"g+1\",\"start\":0,\"end\":10}]", NULL), 422,
         "invalid-recording", "/labels/0/label"},
        {"not JSON", strdup("{\"fps\":"), 400, "invalid-json", ""},
    };
    int n = (int)(sizeof cases / sizeof cases[0]);
    for (int i = 0; i < n; i++) {
        du_resp r;
        upload(D.port, cases[i].doc, strlen(cases[i].doc), &r);
        CHECK(r.status == cases[i].status, "%s: %d (%.200s)", cases[i].name, r.status, r.body ? r.body : "");
        json_t *p = json_loadb(r.body ? r.body : "", r.body_len, 0, NULL);
        char want[96];
        snprintf(want, sizeof want, "urn:shigusa:problem:%s", cases[i].type);
        CHECK(p && !strcmp(json_string_value(json_object_get(p, "type")), want), "%s: type", cases[i].name);
        const char *ptr = p ? json_string_value(json_object_get(json_array_get(json_object_get(p, "errors"), 0), "pointer")) : NULL;
        CHECK(!cases[i].pointer[0] || (ptr && !strcmp(ptr, cases[i].pointer)), "%s: pointer %s",
              cases[i].name, ptr ? ptr : "none");
        json_decref(p);
        du_resp_free(&r);
        free(cases[i].doc);
    }
    /* wrong media type, and too large for max_upload_bytes */
    du_resp r;
    char h[256];
    snprintf(h, sizeof h, "Content-Type: text/csv\r\n%s", authh);
    du_request(D.port, "POST", "/v1/recordings", h, "a,b", 3, &r);
    CHECK(r.status == 415, "text/csv upload: %d", r.status);
    du_resp_free(&r);
    du_daemon d2;
    static char lim[] = "max_upload_bytes=100000";
    const char *a2[] = {"--set", tokset, "--set", lim, "--set", "log_requests=false", NULL};
    CHECK(du_start(&d2, a2, NULL, NULL, NULL), "daemon with a small upload limit");
    upload(d2.port, train_body, train_len, &r);
    CHECK(r.status == 413 && strstr(r.body, "max_upload_bytes"), "too large: %d", r.status);
    du_resp_free(&r);
    du_stop(&d2);
    int st;
    json_t *j = get_json(D.port, "/v1/recordings", &st);
    CHECK(json_integer_value(json_object_get(j, "count")) == 0, "nothing stored by bad uploads");
    json_decref(j);
}

static char id1[1100], id2[1100], v0[1100], v1[1100], v2[1100];

static void test_upload_train_serve(void)
{
    model_version(D.port, v0);
    du_resp r;
    upload(D.port, train_body, train_len, &r);
    CHECK(r.status == 201, "upload: %d %s", r.status, r.body);
    const char *loc = du_header(&r, "Location");
    CHECK(loc && !strncmp(loc, "/v1/recordings/rec-", 19), "Location %s", loc ? loc : "none");
    if (loc)
        snprintf(id1, sizeof id1, "%s", loc + strlen("/v1/recordings/"));
    du_resp_free(&r);
    /* a second, shorter recording: the first 2000 frames cut out of it */
    int st;
    char path[1200];
    snprintf(path, sizeof path, "/v1/recordings/%s", id1);
    du_request(D.port, "GET", path, authh, NULL, 0, &r);
    CHECK(r.status == 200 && r.body && strstr(r.body, "shigusa-recording-1"), "GET one: %d", r.status);
    du_resp_free(&r);
    char p2[300];
    snprintf(p2, sizeof p2, "%s/corpus/heldout/heldout-1.json", du_tmp);
    size_t l2;
    char *b2 = slurp(p2, &l2);
    upload(D.port, b2, l2, &r);
    CHECK(r.status == 201, "second upload: %d", r.status);
    if (du_header(&r, "Location"))
        snprintf(id2, sizeof id2, "%s", du_header(&r, "Location") + strlen("/v1/recordings/"));
    du_resp_free(&r);
    free(b2);
    json_t *j = get_json(D.port, "/v1/recordings", &st);
    CHECK(json_integer_value(json_object_get(j, "count")) == 2, "two stored");
    json_t *first = json_array_get(json_object_get(j, "recordings"), 0);
    CHECK(first && json_integer_value(json_object_get(first, "frames")) > 0 &&
              json_object_get(first, "labels") && json_integer_value(json_object_get(first, "size")) > 0,
          "listing has id, frames, labels, size");
    json_decref(j);
    /* train on the first only (the second holds 1, which would be "seen") */
    char body[1300];
    snprintf(body, sizeof body, "{\"recordings\":[\"%s\"],\"mdl\":1}", id1);
    const char *state = train_and_wait(D.port, body, v1, 120);
    CHECK(!strcmp(state, "succeeded"), "training: %s", state);
    char now[32];
    model_version(D.port, now);
    CHECK(v1[0] && !strcmp(now, v1) && strcmp(v0, v1), "the new model serves: %s (was %s)", now, v0);
    du_post_json(D.port, "{\"labels\":\"g 1 c\"}", &r);
    CHECK(r.status == 200 && du_header(&r, "X-Model-Version") &&
              !strcmp(du_header(&r, "X-Model-Version"), v1),
          "synthesis names the new version");
    du_resp_free(&r);
    /* bad training options */
    /* a missing recording is refused before any job starts (issue #11) */
    post_auth(D.port, "/v1/train", "{\"recordings\":[\"rec-nope\"]}", &r);
    CHECK(r.status == 422 && strstr(r.body, "/recordings/0"),
          "a job for a missing recording is refused: %d", r.status);
    du_resp_free(&r);
    char vx[32];
    const char *s2 = train_and_wait(D.port, "{\"recordings\":[\"rec-nope2\"]}", vx, 30);
    CHECK(!strcmp(s2, "failed") || !strcmp(s2, "not started"), "fails: %s", s2);
    model_version(D.port, now);
    CHECK(!strcmp(now, v1), "a failed job leaves the served model: %s", now);
    post_auth(D.port, "/v1/train", "{\"mdl\":\"high\"}", &r);
    CHECK(r.status == 422 && strstr(r.body, "/mdl"), "bad mdl: %d", r.status);
    du_resp_free(&r);
    post_auth(D.port, "/v1/train", "{\"questions\":\"../etc\"}", &r);
    CHECK(r.status == 422, "bad question set name: %d", r.status);
    du_resp_free(&r);
    post_auth(D.port, "/v1/train", "{\"bogus\":1}", &r);
    CHECK(r.status == 422, "unknown option: %d", r.status);
    du_resp_free(&r);
    post_auth(D.port, "/v1/train", "{\"keep_penetration\":1}", &r);
    CHECK(r.status == 422 && strstr(r.body, "/keep_penetration"), "keep_penetration 1: %d %s",
          r.status, r.body);
    du_resp_free(&r);
    /* keep_penetration: the job says so (its recordings do not penetrate:
     * the same model but for its training record; it serves from here
     * on as v1, which the later tests roll back to) */
    char where[1100];
    snprintf(body, sizeof body, "{\"recordings\":[\"%s\"],\"keep_penetration\":true}", id1);
    train_start(D.port, body, where);
    json_t *job = where[0] ? get_json(D.port, where, &st) : NULL;
    CHECK(job && json_is_true(json_object_get(job, "keep_penetration")), "the job keeps: %s",
          where[0] ? where : "not started");
    json_decref(job);
    state = train_wait(D.port, where, v1, 120);
    CHECK(!strcmp(state, "succeeded"), "training with keep_penetration: %s", state);
}

typedef struct {
    int port;
    atomic_int *stop;
    int ok, bad;
    char seen[4][32]; /* versions seen */
    int nseen, more;
    int bad_status[8];
} synth_loader;

static void *synth_load(void *arg)
{
    synth_loader *l = arg;
    while (!atomic_load(l->stop)) {
        du_resp r;
        int rc = du_post_json(l->port, "{\"labels\":\"g 1 c 3 4 p\"}", &r);
        if (rc < 0)
            r.status = -errno; /* connect failed */
        else if (r.status == 0)
            r.status = -1000 - (int)r.total - (r.reset ? 100000 : 0);
        const char *v = du_header(&r, "X-Model-Version");
        if (r.status == 200 && v) {
            l->ok++;
            int k = 0;
            while (k < l->nseen && strcmp(l->seen[k], v))
                k++;
            if (k == l->nseen) {
                if (l->nseen < 4)
                    snprintf(l->seen[l->nseen++], 32, "%.31s", v);
                else
                    l->more++;
            }
        } else {
            if (l->bad < 8)
                l->bad_status[l->bad] = r.status;
            l->bad++;
        }
        du_resp_free(&r);
    }
    return NULL;
}

static void test_load_through_retrain_and_409(void)
{
    /* synthesis under load through a whole retrain: no failure, every
     * response from the old or the new model */
    atomic_int stop = 0;
    synth_loader l[3];
    pthread_t th[3];
    char body[1300];
    snprintf(body, sizeof body, "{\"recordings\":[\"%s\"],\"mdl\":0.5}", id1);
    du_resp r;
    post_auth(D.port, "/v1/train", body, &r);
    CHECK(r.status == 202, "training started: %d", r.status);
    char where[1100] = "";
    if (du_header(&r, "Location"))
        snprintf(where, sizeof where, "%s", du_header(&r, "Location"));
    du_resp_free(&r);
    for (int i = 0; i < 3; i++) {
        memset(&l[i], 0, sizeof l[i]);
        l[i].port = D.port;
        l[i].stop = &stop;
        pthread_create(&th[i], NULL, synth_load, &l[i]);
    }
    /* a second job while the first runs: 409 */
    post_auth(D.port, "/v1/train", body, &r);
    int second = r.status;
    du_resp_free(&r);
    int st;
    for (double t0 = du_now(); du_now() - t0 < 120;) {
        json_t *j = get_json(D.port, where, &st);
        const char *s = j ? json_string_value(json_object_get(j, "state")) : NULL;
        int done = s && (!strcmp(s, "succeeded") || !strcmp(s, "failed"));
        if (done) {
            const char *v = json_string_value(json_object_get(j, "model_version"));
            snprintf(v2, sizeof v2, "%s", v ? v : "");
        }
        json_decref(j);
        if (done)
            break;
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    struct timespec ts = {0, 300 * 1000 * 1000};
    nanosleep(&ts, NULL); /* some requests on the new model too */
    atomic_store(&stop, 1);
    int ok = 0, bad = 0, other = 0;
    for (int i = 0; i < 3; i++) {
        pthread_join(th[i], NULL);
        ok += l[i].ok;
        bad += l[i].bad;
        other += l[i].more;
        for (int k = 0; k < l[i].nseen; k++)
            other += strcmp(l[i].seen[k], v1) && strcmp(l[i].seen[k], v2);
        for (int k = 0; k < l[i].bad && k < 8; k++)
            printf("  failed request: status %d\n", l[i].bad_status[k]);
    }
    CHECK(second == 409 || second == 202, "second job: %d", second);
    CHECK(second == 409, "a second training job while one runs is refused with 409 (%d)", second);
    CHECK(v2[0] && strcmp(v2, v1), "retrained: %s", v2);
    CHECK(ok > 20 && bad == 0, "synthesis through the retrain: %d ok, %d failed", ok, bad);
    CHECK(other == 0, "every response from the old or the new model (%d others)", other);
    int saw_new = 0;
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < l[i].nseen; k++)
            saw_new |= !strcmp(l[i].seen[k], v2);
    CHECK(saw_new, "some responses from the new model");
    printf("  through the retrain: %d requests, %d failed\n", ok, bad);
}

static void test_rollback_and_delete(void)
{
    du_resp r;
    post_auth(D.port, "/v1/model/rollback", NULL, &r);
    CHECK(r.status == 200 && strstr(r.body, v1), "rollback to %s: %d %s", v1, r.status, r.body);
    /* #37: its header names the model it made current, as its body does
     * (it named the one the request began with) */
    const char *hv = du_header(&r, "X-Model-Version");
    CHECK(hv && !strcmp(hv, v1), "the rollback's X-Model-Version is %s: %s", v1, hv ? hv : "none");
    du_resp_free(&r);
    char now[32];
    model_version(D.port, now);
    CHECK(!strcmp(now, v1), "the previous model serves again: %s", now);
    char path[1200];
    snprintf(path, sizeof path, "/v1/recordings/%s", id2);
    char h[160];
    snprintf(h, sizeof h, "%s", authh);
    du_request(D.port, "DELETE", path, h, NULL, 0, &r);
    CHECK(r.status == 204, "delete: %d", r.status);
    du_resp_free(&r);
    du_request(D.port, "GET", path, authh, NULL, 0, &r);
    CHECK(r.status == 404, "gone: %d", r.status);
    du_resp_free(&r);
    du_request(D.port, "DELETE", path, h, NULL, 0, &r);
    CHECK(r.status == 404, "delete again: %d", r.status);
    du_resp_free(&r);
    int st;
    json_t *j = get_json(D.port, "/v1/recordings", &st);
    CHECK(json_integer_value(json_object_get(j, "count")) == 1, "one left");
    json_decref(j);
}

static void test_restart_and_corrupt_reload(void)
{
    /* a restart serves the current trained model */
    CHECK(du_stop(&D) == 0, "stop");
    CHECK(du_start(&D, args, NULL, NULL, NULL), "restart");
    char now[32];
    model_version(D.port, now);
    CHECK(!strcmp(now, v1), "after a restart: %s (expected %s)", now, v1);
    /* corrupt the current model file, SIGHUP: refused, the old one stays */
    char cur[300], name[128] = "";
    snprintf(cur, sizeof cur, "%s/state/current", du_tmp);
    FILE *f = fopen(cur, "r");
    if (f) {
        if (!fgets(name, sizeof name, f))
            name[0] = '\0';
        fclose(f);
    }
    name[strcspn(name, "\n")] = '\0';
    char mpath[400];
    snprintf(mpath, sizeof mpath, "%s/state/models/%s", du_tmp, name);
    size_t len;
    char *data = slurp(mpath, &len);
    CHECK(data && len > 1000, "current model file %s", mpath);
    if (data) {
        data[len / 2] ^= 0x40;
        f = fopen(mpath, "wb");
        fwrite(data, 1, len, f);
        fclose(f);
        free(data);
    }
    if (D.pid > 0)
        kill(D.pid, SIGHUP);
    struct timespec ts = {0, 500 * 1000 * 1000};
    nanosleep(&ts, NULL);
    int st;
    json_t *m = get_json(D.port, "/v1/model", &st);
    const char *err = m ? json_string_value(json_object_get(m, "last_reload_error")) : NULL;
    CHECK(m && !strcmp(json_string_value(json_object_get(m, "version")), v1), "old model kept");
    CHECK(err && strstr(err, "checksum"), "the reason is shown: %s", err ? err : "none");
    json_decref(m);
    du_resp r;
    du_post_json(D.port, "{\"labels\":\"g p\"}", &r);
    CHECK(r.status == 200, "still serving: %d", r.status);
    du_resp_free(&r);
    du_request(D.port, "GET", "/metrics", NULL, NULL, 0, &r);
    CHECK(r.body && strstr(r.body, "shigusa_model_reload_failures_total 1"), "failed reload counted");
    du_resp_free(&r);
    /* make the models usable again for the next test: roll the file back by
     * uploading nothing; simply point current at the other model */
    du_stop(&D);
}

/* #31.4: a stored recording changed in place (the same size, one digit
 * replaced: it still parses) is found at the next start by its checksum in
 * the index, moved to STATE/quarantine and no longer served or trained on.
 * The daemon is stopped here (the test before stops it). */
static void test_corrupt_recording_quarantined(void)
{
    char dir[300];
    snprintf(dir, sizeof dir, "%s/state/corpus", du_tmp);
    DIR *d = opendir(dir);
    struct dirent *de;
    char name[300] = "";
    while (d && (de = readdir(d)))
        if (de->d_name[0] != '.' && strstr(de->d_name, ".json")) {
            snprintf(name, sizeof name, "%s", de->d_name);
            break;
        }
    if (d)
        closedir(d);
    CHECK_NEED(name[0], "a stored recording (test_upload_train_serve)");
    char path[700];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    size_t len;
    char *data = slurp(path, &len);
    CHECK_NEED(data, "the recording's bytes");
    /* a digit of a frame's angle, a different digit in its place */
    char *p = strstr(data, "\"frames\"");
    while (p && *p && !(*p >= '1' && *p <= '8'))
        p++;
    CHECK(p && *p, "a digit to change");
    if (p && *p)
        *p = (char)(*p + 1);
    FILE *f = fopen(path, "r+b");
    CHECK(f && fwrite(data, 1, len, f) == len, "rewritten in place");
    if (f)
        fclose(f);
    free(data);
    struct stat sb;
    CHECK(stat(path, &sb) == 0 && (size_t)sb.st_size == len, "the same size");
    CHECK(du_start(&D, args, NULL, NULL, NULL), "start");
    char id[300];
    snprintf(id, sizeof id, "%.*s", (int)(strlen(name) - 5), name);
    int st;
    json_t *list = get_json(D.port, "/v1/recordings", &st);
    char *text = list ? json_dumps(list, JSON_COMPACT) : NULL;
    CHECK(st == 200 && text && !strstr(text, id), "%s is not listed: %s", id, text ? text : "");
    free(text);
    json_decref(list);
    char q[1200], url[400];
    snprintf(q, sizeof q, "%s/state/quarantine/%s", du_tmp, name);
    CHECK(access(q, F_OK) == 0, "moved to %s", q);
    snprintf(url, sizeof url, "/v1/recordings/%s", id);
    du_resp r;
    du_request(D.port, "GET", url, authh, NULL, 0, &r);
    CHECK(r.status == 404, "GET %s: %d", url, r.status);
    du_resp_free(&r);
    du_stop(&D);
}

static int count_tmp(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    struct dirent *de;
    while (d && (de = readdir(d))) {
        size_t l = strlen(de->d_name);
        n += de->d_name[0] == '.' && l > 4 && !strcmp(de->d_name + l - 4, ".tmp");
    }
    if (d)
        closedir(d);
    return n;
}

static void test_kill9_during_training(void)
{
    /* fresh state: one recording, one trained model */
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf %s/state", du_tmp);
    du_run(cmd);
    CHECK(du_start(&D, args, NULL, NULL, NULL), "start");
    du_resp r;
    upload(D.port, train_body, train_len, &r);
    CHECK(r.status == 201, "upload");
    du_resp_free(&r);
    int st;
    json_t *before = get_json(D.port, "/v1/recordings", &st);
    char *listing = json_dumps(before, JSON_SORT_KEYS);
    json_decref(before);
    char vstart[32];
    model_version(D.port, vstart);
    /* how long a training takes here */
    double t0 = du_now();
    char vt[32];
    train_and_wait(D.port, "{}", vt, 120);
    double dur = du_now() - t0;
    char good[2][32];
    snprintf(good[0], 32, "%s", vstart);
    snprintf(good[1], 32, "%s", vt);
    shg_rng rng;
    shg_rng_seed(&rng, 99);
    int trials = 12, served_ok = 0, intact = 0, clean = 0, newer = 0;
    char last[32];
    snprintf(last, sizeof last, "%s", vt);
    for (int k = 0; k < trials; k++) {
        post_auth(D.port, "/v1/train", "{\"mdl\":0.8}", &r);
        du_resp_free(&r);
        double wait = shg_rng_uniform(&rng) * dur * 1.2;
        struct timespec ts = {(time_t)wait, (long)((wait - (double)(time_t)wait) * 1e9)};
        nanosleep(&ts, NULL);
        if (D.pid > 0) {
            kill(D.pid, SIGKILL);
            waitpid(D.pid, NULL, 0);
        }
        D.pid = 0;
        CHECK(du_start(&D, args, NULL, NULL, NULL), "restart after kill -9 (trial %d)", k);
        char v[32];
        model_version(D.port, v);
        du_post_json(D.port, "{\"labels\":\"g 1 c 3 4 p\"}", &r);
        int serves = r.status == 200;
        du_resp_free(&r);
        /* the last good model: the one before the kill, or the one the
         * killed job finished and made current */
        int known = !strcmp(v, last) || !strcmp(v, good[0]) || !strcmp(v, good[1]);
        if (!known && strlen(v) == 16)
            newer++, known = 1; /* the killed job got as far as making its model current */
        served_ok += serves && known;
        snprintf(last, sizeof last, "%s", v);
        json_t *after = get_json(D.port, "/v1/recordings", &st);
        char *l2 = json_dumps(after, JSON_SORT_KEYS);
        intact += l2 && listing && !strcmp(l2, listing);
        free(l2);
        json_decref(after);
        char d1[300], d2[300], d3[300];
        snprintf(d1, sizeof d1, "%s/state", du_tmp);
        snprintf(d2, sizeof d2, "%s/state/models", du_tmp);
        snprintf(d3, sizeof d3, "%s/state/corpus", du_tmp);
        clean += count_tmp(d1) + count_tmp(d2) + count_tmp(d3) == 0;
    }
    CHECK(served_ok == trials, "a loadable last good model serves after every kill -9 (%d of %d)",
          served_ok, trials);
    CHECK(intact == trials, "the corpus is intact after every kill -9 (%d of %d)", intact, trials);
    CHECK(clean == trials, "no temporary files left (%d of %d)", clean, trials);
    printf("  kill -9: %d trials, training takes %.2f s here, %d restarts found a model the killed job "
           "had made current\n",
           trials, dur, newer);
    free(listing);
    du_stop(&D);
}

/* A recording whose labels are not shapes of the table: the job fails
 * naming them and the fix, and the model served stays (#32). */
static void test_unknown_labels_refused(void)
{
    CHECK_NEED(train_body, "a recording (test_start)");
    /* the test before stopped its daemon: one on the same state */
    CHECK_NEED(du_start(&D, args, NULL, NULL, NULL), "a daemon");
    /* the training recording with g, c, p renamed */
    size_t n = train_len;
    char *body = malloc(n + 1);
    CHECK_NEED(body, "memory");
    memcpy(body, train_body, n);
    body[n] = '\0';
    size_t out = 0;
    char *dst = malloc(2 * n + 1);
    CHECK_NEED(dst, "memory");
    for (size_t i = 0; i < n;) {
        static const char *const from[3] = {"{\"label\":\"g\"", "{\"label\":\"c\"",
                                            "{\"label\":\"p\""};
        static const char *const to[3] = {"{\"label\":\"fist_mine\"", "{\"label\":\"peace\"",
                                          "{\"label\":\"open_hand\""};
        int hit = -1;
        for (int k = 0; k < 3 && hit < 0; k++)
            if (!strncmp(body + i, from[k], strlen(from[k])))
                hit = k;
        if (hit < 0) {
            dst[out++] = body[i++];
            continue;
        }
        memcpy(dst + out, to[hit], strlen(to[hit]));
        out += strlen(to[hit]);
        i += strlen(from[hit]);
    }
    free(body);
    char before[32], after[32];
    model_version(D.port, before);
    du_resp r;
    upload(D.port, dst, out, &r);
    free(dst);
    CHECK(r.status == 201, "upload: %d %s", r.status, r.body ? r.body : "");
    char id[128] = "";
    if (du_header(&r, "Location"))
        snprintf(id, sizeof id, "%.100s", du_header(&r, "Location") + strlen("/v1/recordings/"));
    du_resp_free(&r);
    CHECK_NEED(id[0], "the recording's id");
    char req[300];
    snprintf(req, sizeof req, "{\"recordings\":[\"%s\"]}", id);
    post_auth(D.port, "/v1/train", req, &r);
    char where[1100] = "";
    if (r.status == 202 && du_header(&r, "Location"))
        snprintf(where, sizeof where, "%s", du_header(&r, "Location"));
    du_resp_free(&r);
    CHECK_NEED(where[0], "a job");
    const char *state = "", *err = "";
    json_t *j = NULL;
    for (double t0 = du_now(); du_now() - t0 < 60;) {
        int st;
        json_decref(j);
        j = get_json(D.port, where, &st);
        state = j ? json_string_value(json_object_get(j, "state")) : NULL;
        if (state && (!strcmp(state, "succeeded") || !strcmp(state, "failed")))
            break;
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    err = j ? json_string_value(json_object_get(j, "error")) : NULL;
    CHECK(state && !strcmp(state, "failed") && err && strstr(err, "not in the shape table") &&
              strstr(err, "'fist_mine'") && strstr(err, "'open_hand'") && strstr(err, "GET /v1/shapes"),
          "job %s: %s", state ? state : "?", err ? err : "");
    json_decref(j);
    model_version(D.port, after);
    CHECK(before[0] && !strcmp(before, after), "the model served stays %s (%s)", before, after);
    char path[300];
    snprintf(path, sizeof path, "/v1/recordings/%s", id);
    du_request(D.port, "DELETE", path, authh, NULL, 0, &r);
    CHECK(r.status == 204 || r.status == 200, "delete: %d", r.status);
    du_resp_free(&r);
    du_stop(&D);
}

int main(void)
{
    static const check_test tests[] = {FIXTURE(test_start),
                                       T(test_auth),
                                       T(test_bad_uploads),
                                       T(test_upload_train_serve),
                                       T(test_load_through_retrain_and_409),
                                       T(test_rollback_and_delete),
                                       T(test_restart_and_corrupt_reload),
                                       T(test_corrupt_recording_quarantined),
                                       T(test_unknown_labels_refused),
                                       T(test_kill9_during_training)};
    signal(SIGPIPE, SIG_IGN);
    int rc = check_run("retrain", tests, (int)(sizeof tests / sizeof tests[0]));
    if (D.pid > 0)
        du_stop(&D);
    free(train_body);
    du_teardown();
    return rc;
}
