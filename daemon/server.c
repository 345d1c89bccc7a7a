/* server.c - the HTTP server: libmicrohttpd's start, stop and reload, and
 * the request handler that routes every request through the route table
 * (routes.c), checks method, framing, token and body size, and dispatches
 * (threading rules in server.h, what the files share in server_impl.h). */
#include "server.h"

#include <arpa/inet.h>
#include <errno.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>
#include <math.h>

#include "fileio.h"
#include "log.h"
#include "metrics.h"
#include "paths.h"
#include "server_impl.h"

_Static_assert(SHG_REQ_ID_MAX == SHG_ID_MAX, "request and store agree on the id size");

/* What the head says about the body's framing (RFC 9112 section 6). */
typedef struct {
    int content_length, transfer_encoding; /* how many of each field */
    char odd[48]; /* a field name with whitespace or a control byte, or "" */
} framing;

static enum MHD_Result scan_framing(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value)
{
    (void)kind;
    (void)value;
    framing *f = cls;
    if (!strcasecmp(key, "Content-Length"))
        f->content_length++;
    if (!strcasecmp(key, "Transfer-Encoding"))
        f->transfer_encoding++;
    /* "Content-Length : 5" arrives as the name "Content-Length ": not the
     * length to this server, perhaps the length to a proxy in front */
    for (const unsigned char *k = (const unsigned char *)key; *k && !f->odd[0]; k++)
        if (*k <= ' ' || *k == 0x7f) {
            size_t n = 0;
            for (const unsigned char *c = (const unsigned char *)key; *c && n < 40; c++)
                f->odd[n++] = *c >= ' ' && *c < 0x7f ? (char)*c : '?';
            f->odd[n] = '\0';
        }
    return MHD_YES;
}

/* Does a request body follow the head (a length above 0, or chunked)? */
static int body_follows(struct MHD_Connection *conn)
{
    const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
    const char *te = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Transfer-Encoding");
    return (cl && strtoull(cl, NULL, 10) > 0) || (te && *te);
}

static int expects_continue(struct MHD_Connection *conn)
{
    const char *ex = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Expect");
    return ex && !strcasecmp(ex, "100-continue");
}

/* The answer to a request whose head and body are in (or the worker's,
 * when a suspended synthesis is resumed). */
static enum MHD_Result answer(reqctx *c, struct MHD_Connection *conn, const char *method)
{
    if (c->rejected)
        return srv_respond_problem(c, &c->reject, c->reject_hname, c->reject_hval);
    if (c->suspended) {
        /* resumed by the worker: queue what it built */
        c->suspended = 0;
        if (!c->resp)
            return srv_overloaded(c, "the response could not be built");
        c->status = c->resp_status;
        srv_common_headers(c, c->resp);
        enum MHD_Result r = MHD_queue_response(conn, (unsigned)c->resp_status, c->resp);
        /* only now, with the connection holding its own reference, may the
         * cache take over ours: a srv_cache_clear (model swap) cannot free a
         * response that is about to be queued */
        if (!(r == MHD_YES && c->resp_status == 200 && !c->cors[0] && c->cache_key[0] &&
              srv_cache_put(&c->srv->cache, c->cache_key, c->resp, c->blob, c->frames,
                            c->resp_len)))
            MHD_destroy_response(c->resp);
        c->resp = NULL;
        return r;
    }
    if (c->too_large)
        return srv_respond_too_large(c);
    if (!strcmp(method, "OPTIONS")) {
        struct MHD_Response *r = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
        if (!r)
            return MHD_NO;
        MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, c->rt->methods);
        if (c->cors[0]) {
            MHD_add_response_header(r, "Access-Control-Allow-Methods",
                                    c->rt->methods);
            MHD_add_response_header(r, "Access-Control-Allow-Headers",
                                    "Content-Type, Accept, Authorization, X-Request-Id");
            MHD_add_response_header(r, "Access-Control-Max-Age", "600");
        }
        srv_common_headers(c, r);
        c->status = 204;
        enum MHD_Result ret = MHD_queue_response(conn, 204, r);
        MHD_destroy_response(r);
        return ret;
    }
    return c->rt->fn(c);
}

static enum MHD_Result handle(shg_server *s, reqctx *c, int first, struct MHD_Connection *conn,
                              const char *url, const char *method, const char *upload,
                              size_t *upload_size)
{
    if (first) { /* the first call for this request */
        snprintf(c->method, sizeof c->method, "%s", method);
        /* the path is logged: keep printable ASCII only */
        size_t k = 0;
        for (const char *q = url; *q && k + 1 < sizeof c->path; q++)
            c->path[k++] = ((unsigned char)*q > 0x20 && (unsigned char)*q < 0x7f) ? *q : '?';
        c->path[k] = '\0';
        c->rt = srv_route_find(url, c->item);
        c->route = srv_route_label_index(c->rt);
        c->is_item = c->rt && c->rt->items;
        c->model = srv_take_model(s);
        c->cfg = srv_take_cfg(s);
        shg_dbuf_init(&c->body, (size_t)c->cfg->c.max_body_bytes);
        srv_cors_check(c, MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Origin"));
        /* framing a proxy and this server could read differently is refused
         * before anything else is answered (after a 404 too, what follows on
         * the connection would run as the next request; RFC 9112 sections
         * 5.1 and 6.3): several Content-Length or Transfer-Encoding fields,
         * both at once, a field name with whitespace before its colon, or a
         * transfer coding other than chunked */
        framing fr = {0};
        MHD_get_connection_values(conn, MHD_HEADER_KIND, scan_framing, &fr);
        int ncl = fr.content_length;
        const char *te = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Transfer-Encoding");
        if (ncl > 1 || fr.transfer_encoding > 1 || (ncl && fr.transfer_encoding) || fr.odd[0] ||
            (te && strcasecmp(te, "chunked"))) {
            shg_problem p;
            if (ncl > 1)
                shg_problem_set(&p, 400, "bad-request", "Ambiguous request framing", "",
                                "the request has %d Content-Length headers; send exactly one",
                                ncl);
            else if (fr.transfer_encoding > 1)
                shg_problem_set(&p, 400, "bad-request", "Ambiguous request framing", "",
                                "the request has %d Transfer-Encoding headers; send at most one",
                                fr.transfer_encoding);
            else if (ncl && fr.transfer_encoding)
                shg_problem_set(&p, 400, "bad-request", "Ambiguous request framing", "",
                                "the request has both Content-Length and Transfer-Encoding; send "
                                "one of them");
            else if (fr.odd[0])
                shg_problem_set(&p, 400, "bad-request", "Malformed header", "",
                                "the header field name '%s' has whitespace or a control "
                                "character in it (no space before the colon)",
                                fr.odd);
            else
                shg_problem_set(&p, 501, "not-implemented", "Unsupported transfer coding", "",
                                "Transfer-Encoding '%.40s' is not supported: send the body "
                                "as is, or chunked",
                                te);
            return srv_respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
        }
        if (!c->rt) {
            shg_problem p;
            shg_problem_set(&p, 404, "not-found", "No such resource", "",
                            "no resource at this path; see GET / (the viewer), POST "
                            "/v1/synthesize, GET /v1/model, /v1/recordings, /v1/train, /healthz, "
                            "/readyz, /metrics; every route is in GET /v1/openapi.json");
            return srv_respond_problem(c, &p, NULL, NULL);
        }
        const char *allow = c->rt->methods;
        if (!srv_method_in(allow, method)) {
            shg_problem p;
            shg_problem_set(&p, 405, "method-not-allowed", "Method not allowed", "",
                            "use %s on this resource", allow);
            return srv_respond_problem(c, &p, MHD_HTTP_HEADER_ALLOW, allow);
        }
        /* the token: for every state change, and for reading the corpus when
         * a token is configured (unless public_recordings) */
        int changes = srv_method_in(c->rt->token, method);
        int private_read = !changes && c->rt->reads[0] && srv_method_in(c->rt->reads, method) &&
                           c->cfg->token_set && !c->cfg->c.public_recordings;
        if (changes || private_read) {
            const char *authz = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
            if (!c->cfg->token_set) {
                shg_problem_set(&c->reject, 403, "forbidden", "State changes are disabled", "",
                                "this server has no token configured, so it accepts no uploads, "
                                "training or rollback; set 'token_file' in its configuration");
                c->rejected = 1;
            } else if (!srv_token_ok(c->cfg, authz)) {
                /* a guess (a wrong token, not a missing one) past the limit: 429 */
                if (authz && !srv_auth_failure_allowed(s, c->cfg->c.auth_failures_per_s)) {
                    shg_problem_set(&c->reject, 429, "too-many-requests",
                                    "Too many requests with a wrong token", "",
                                    "more than %d requests with a wrong token arrived in the last "
                                    "second; retry in a second with the right one",
                                    c->cfg->c.auth_failures_per_s);
                    c->reject_hname = MHD_HTTP_HEADER_RETRY_AFTER;
                    c->reject_hval = "1";
                } else {
                    shg_problem_set(&c->reject, 401, "unauthorized", "Authorization required", "",
                                    "send 'Authorization: Bearer TOKEN' with the server's token");
                    c->reject_hname = MHD_HTTP_HEADER_WWW_AUTHENTICATE;
                    c->reject_hval = "Bearer realm=\"shigusa\"";
                }
                c->rejected = 1;
            }
            /* answer now when no body follows or the client waits for a
             * 100 Continue (it then sends none); else after the body */
            if (c->rejected && (!body_follows(conn) || expects_continue(conn)))
                return srv_respond_problem(c, &c->reject, c->reject_hname, c->reject_hval);
        }
        if (srv_method_in(c->rt->upload, method)) { /* a recording, not a request */
            c->upload = 1;
            shg_dbuf_clear(&c->body);
            shg_dbuf_init(&c->body, (size_t)c->cfg->c.max_upload_bytes);
        }
        const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
        if (cl) {
            char *end;
            errno = 0;
            unsigned long long v = strtoull(cl, &end, 10);
            if (end == cl || errno || v > (unsigned long long)c->body.cap) {
                if (c->rejected) /* too much to throw away: answer and close */
                    return srv_respond_problem(c, &c->reject, c->reject_hname, c->reject_hval);
                return srv_respond_too_large(c);
            }
            /* the body's bytes, reserved against the budget of all bodies
             * held at once (4096 connections x 1 MB would be 4 GB) */
            if (!c->rejected && v > 0 && !srv_reserve_body(c, (size_t)v))
                return srv_overloaded(c, "the server holds too many request bodies at once");
        }
        return MHD_YES;
    }
    if (*upload_size) {
        /* a chunked body reserves as it arrives; past the budget the
         * connection is cut (no answer can be queued mid-body) */
        if (!c->rejected && !MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length") &&
            !srv_reserve_body(c, *upload_size)) {
            c->status = 503;
            return MHD_NO;
        }
        if (c->rejected) {
            /* thrown away, but counted against the same cap */
            c->discarded += *upload_size;
            if (c->discarded > c->body.cap)
                c->too_large = 1;
        } else if (!c->too_large && shg_dbuf_add(&c->body, upload, *upload_size) != SHG_OK) {
            c->too_large = 1;
        }
        *upload_size = 0;
        /* a chunked body past the cap: do not read 1 GiB to refuse it.
         * libmicrohttpd 0.9.75 cannot queue an answer while the body is
         * arriving, so the connection is closed (a body announced by
         * Content-Length gets its 413 before it is sent) */
        if (c->too_large) {
            c->status = 413;
            return MHD_NO;
        }
        return MHD_YES;
    }
    /* the whole request is in: no deadline while it is worked on; once
     * its answer is queued, its client's reading is watched */
    srv_track_mark(s, conn, TRACK_WORKING);
    enum MHD_Result r = answer(c, conn, method);
    if (!c->suspended)
        srv_track_mark(s, conn, TRACK_SENDING);
    return r;
}

/* libmicrohttpd's access handler: every line logged while this request is
 * handled carries its id. */
static enum MHD_Result handler(void *cls, struct MHD_Connection *conn, const char *url,
                               const char *method, const char *version, const char *upload,
                               size_t *upload_size, void **con_cls)
{
    (void)version;
    shg_server *s = cls;
    reqctx *c = *con_cls;
    int first = !c;
    if (first) {
        c = calloc(1, sizeof *c);
        if (!c)
            return MHD_NO;
        *con_cls = c;
        atomic_fetch_add(&s->in_flight, 1);
        c->srv = s;
        c->conn = conn;
        c->t0 = shg_now();
        srv_request_id(c, MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "X-Request-Id"));
    }
    shg_log_request(c->reqid);
    enum MHD_Result r = handle(s, c, first, conn, url, method, upload, upload_size);
    shg_log_request(NULL);
    return r;
}

/* The request's line in the log: each at info when log_requests, client
 * errors at notice with their reason (at most log_client_errors_per_s a
 * second), server errors at warning always. */
static void log_request(shg_server *s, const reqctx *c, int status, double dt, int cut)
{
    int client_error = status >= 400 && status < 500;
    if (!c->cfg->c.log_requests && status < 400)
        return;
    unsigned long long suppressed = 0;
    if (client_error && !srv_client_error_loggable(s, c->cfg->c.log_client_errors_per_s,
                                                   &suppressed))
        return;
    int prio = status >= 500 ? 4 : client_error ? 5 : 6;
    char more[96] = "";
    if (suppressed)
        snprintf(more, sizeof more, " (%llu client-error lines left out before this one)",
                 suppressed);
    char f_status[32], f_route[64], f_ms[48], f_method[40], f_frames[32];
    snprintf(f_status, sizeof f_status, "HTTP_STATUS=%d", status);
    snprintf(f_route, sizeof f_route, "ROUTE=%s", srv_route_label(c->route));
    snprintf(f_ms, sizeof f_ms, "DURATION_MS=%.3f", dt * 1e3);
    snprintf(f_method, sizeof f_method, "HTTP_METHOD=%s", c->method);
    snprintf(f_frames, sizeof f_frames, "FRAMES=%d", c->frames);
    char f_path[160], f_reason[720];
    snprintf(f_path, sizeof f_path, "HTTP_PATH=%s", c->path);
    snprintf(f_reason, sizeof f_reason, "REASON=%s", c->reason);
    const char *fields[] = {f_status, f_route, f_ms, f_method, f_path, f_frames,
                            c->reason[0] && status >= 400 ? f_reason : NULL, NULL};
    shg_log_fields(prio, fields, "%s %s %d %.3fms frames=%d%s%s%s%s", c->method, c->path, status,
                   dt * 1e3, c->frames, cut ? " (connection closed early)" : "",
                   c->reason[0] && status >= 400 ? " - " : "",
                   status >= 400 ? c->reason : "", more);
}

static void completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    shg_server *s = cls;
    srv_track_mark(s, conn, TRACK_RECEIVING); /* the next request on it starts its deadline */
    reqctx *c = *con_cls;
    if (!c)
        return;
    double dt = shg_now() - c->t0;
    int status = c->status ? c->status : 500;
    shg_metrics_request(c->route, status, dt, c->frames);
    atomic_fetch_sub(&s->answers, c->answer_held);
    shg_log_request(c->reqid);
    log_request(s, c, status, dt, toe != MHD_REQUEST_TERMINATED_COMPLETED_OK);
    shg_log_request(NULL);
    if (c->resp)
        MHD_destroy_response(c->resp);
    shg_synth_request_clear(&c->req);
    srv_stream_drop(c->stream);
    shg_dbuf_clear(&c->body);
    atomic_fetch_sub(&s->buffered, c->reserved);
    srv_model_release(c->model);
    srv_cfg_release(c->cfg);
    free(c);
    *con_cls = NULL;
    atomic_fetch_sub(&s->in_flight, 1);
}

static void mhd_log(void *cls, const char *fmt, va_list ap)
{
    (void)cls;
    char m[1024];
    vsnprintf(m, sizeof m, fmt, ap);
    size_t n = strlen(m);
    while (n && (m[n - 1] == '\n' || m[n - 1] == '\r'))
        m[--n] = '\0';
    shg_log(4, "libmicrohttpd: %s", m);
}

/* ---- lifecycle --------------------------------------------------------- */

/* The listening address as a socket address (port set); 0 for a name
 * that is not an address literal. */
static int listen_addr(const shg_config *cfg, struct sockaddr_in *sa4, struct sockaddr_in6 *sa6,
                       struct sockaddr **sa)
{
    memset(sa4, 0, sizeof *sa4);
    memset(sa6, 0, sizeof *sa6);
    if (inet_pton(AF_INET, cfg->listen_address, &sa4->sin_addr) == 1) {
        sa4->sin_family = AF_INET;
        sa4->sin_port = htons((uint16_t)cfg->port);
        *sa = (struct sockaddr *)sa4;
        return 1;
    }
    if (inet_pton(AF_INET6, cfg->listen_address, &sa6->sin6_addr) == 1) {
        sa6->sin6_family = AF_INET6;
        sa6->sin6_port = htons((uint16_t)cfg->port);
        *sa = (struct sockaddr *)sa6;
        return 1;
    }
    return 0;
}

shg_status shg_server_check(const shg_config *cfg, int listen_fd, shg_err *err)
{
    char tok[sizeof ((cfgref *)0)->token];
    size_t tlen;
    int tset;
    shg_status st = srv_read_token(cfg, tok, sizeof tok, &tlen, &tset, err);
    memset(tok, 0, sizeof tok);
    if (st)
        return st;
    struct sockaddr_in sa4;
    struct sockaddr_in6 sa6;
    struct sockaddr *sa;
    if (listen_fd < 0 && !listen_addr(cfg, &sa4, &sa6, &sa))
        return shg_errf(err, SHG_EINVAL,
                        "listen_address '%s' is not an IPv4 or IPv6 address literal",
                        cfg->listen_address);
    return SHG_OK;
}

/* seed_corpus: the recordings of dir into an empty directory store, once:
 * STATE/seeded records that it was done (a corpus emptied later by its
 * user stays empty), and a corpus with recordings is left as it is. */
static shg_status seed_corpus(shg_store *st, const char *dir, const char *state, shg_err *err)
{
    if (shg_store_shared(st))
        return shg_errf(err, SHG_EINVAL,
                        "seed_corpus works with the directory store only: replicas starting "
                        "together would each add it to a shared one; upload the recordings "
                        "through one replica (POST /v1/recordings) instead");
    char mark[SHG_CFG_STR_MAX + 16];
    snprintf(mark, sizeof mark, "%s/seeded", state);
    if (shg_store_count(st) > 0 || access(mark, F_OK) == 0)
        return SHG_OK;
    shg_rec_limits lim = {SHG_DEFAULT_MAX_FRAMES, SHG_DEFAULT_MAX_SEGMENTS};
    shg_corpus *c = NULL;
    shg_status rc = shg_corpus_load(dir, &lim, &c, err);
    if (rc)
        return shg_errf(err, rc, "seed_corpus %s: %s", dir, err->msg);
    for (int i = 0; i < c->n && !rc; i++) {
        char id[SHG_ID_MAX];
        size_t size;
        rc = shg_store_add(st, c->rec[i], id, &size, err);
        if (!rc)
            shg_log(6, "corpus: %s from seed_corpus %s is recording %s", c->name[i], dir, id);
    }
    shg_corpus_free(c);
    char line[SHG_CFG_STR_MAX + 2];
    int n = snprintf(line, sizeof line, "%s\n", dir);
    if (!rc)
        rc = shg_file_write_atomic(mark, line, (size_t)n < sizeof line ? (size_t)n : sizeof line - 1,
                                   err);
    return rc;
}

shg_status shg_server_start(const shg_config *cfg, int listen_fd, shg_server **out, shg_err *err)
{
    *out = NULL;
    shg_server *s = calloc(1, sizeof *s);
    if (!s)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    pthread_mutex_init(&s->mu, NULL);
    pthread_mutex_init(&s->cache.mu, NULL);
    pthread_mutex_init(&s->conn_mu, NULL);
    pthread_mutex_init(&s->train_mu, NULL);
    s->cache.cap = cfg->cache_entries;
    s->cache.cap_bytes = (size_t)cfg->cache_bytes;
    /* the key of the request ids this process makes (not a secret: ids
     * only need to differ between processes and restarts) */
    if (getrandom(&s->reqid_key, sizeof s->reqid_key, GRND_NONBLOCK) != sizeof s->reqid_key)
        s->reqid_key = (uint64_t)time(NULL) * 0x9e3779b97f4a7c15ULL ^ (uint64_t)getpid();
    int nl;
    const char *const *labels = srv_route_labels(&nl);
    shg_metrics_init(labels, nl);
    shg_status st = SHG_OK;
    s->cfg = calloc(1, sizeof *s->cfg);
    if (!s->cfg) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto fail;
    }
    atomic_init(&s->cfg->refs, 1);
    s->cfg->c = *cfg;
    st = srv_read_token(cfg, s->cfg->token, sizeof s->cfg->token, &s->cfg->token_len,
                        &s->cfg->token_set, err);
    if (st)
        goto fail;
    char state[SHG_CFG_STR_MAX];
    shg_paths_state(cfg->state_dir, state, sizeof state);
    if ((st = shg_store_open(cfg->store, cfg->store_password_file, state, &s->store, err)))
        goto fail;
    if (shg_store_shared(s->store))
        shg_log(6, "store: PostgreSQL (%s), %d recordings; models cached in %s/models",
                shg_store_up(s->store) ? "reachable" : "not reachable yet",
                shg_store_count(s->store), state);
    else
        shg_log(6, "corpus: %d recordings in %s (%d parsed, the others from its index)",
                shg_store_count(s->store), state, shg_store_reparsed(s->store));
    if (cfg->seed_corpus[0] && (st = seed_corpus(s->store, cfg->seed_corpus, state, err)))
        goto fail;
    if (shg_store_quarantined(s->store))
        shg_log(4, "corpus: %d stored recordings fail validation and were moved to "
                   "%s/quarantine (never trained on)",
                shg_store_quarantined(s->store), state);
    /* the last model made current (trained through the API), else the
     * configured one */
    char path[1400], configured[1400];
    st = srv_model_source(s, cfg, path, sizeof path, err);
    if (!st)
        st = srv_load_model(path, &s->model, err);
    if (st && shg_paths_model(cfg->model, configured, sizeof configured, NULL) == SHG_OK &&
        strcmp(path, configured)) {
        shg_log(4, "the current trained model is unusable (%s); serving %s", err->msg,
                configured);
        st = srv_load_model(configured, &s->model, err);
    }
    if (st)
        goto fail;
    long nc = sysconf(_SC_NPROCESSORS_ONLN);
    int want = cfg->workers > 0 ? cfg->workers : (nc > 0 ? (int)nc : 1);
    /* costly jobs run on all workers but one (docs/daemon.md) */
    s->pool = shg_pool_new(want, (size_t)cfg->queue_size, want > 1 ? want - 1 : 1, srv_run_job,
                           srv_worker_init, srv_worker_fini);
    if (!s->pool) {
        st = shg_errf(err, SHG_ENOMEM, "cannot start %d worker threads", want);
        goto fail;
    }
    s->workers = shg_pool_workers(s->pool);
    if (s->workers < want)
        shg_log(4, "only %d of %d worker threads started", s->workers, want);
    if (!srv_sessions_start(s)) {
        st = shg_errf(err, SHG_ENOMEM, "cannot start the live sessions' ticker thread");
        goto fail;
    }
    /* the replica's name in a shared store, fixed before any request reads
     * it (X-Replica): unique per replica, as job leases need */
    if (shg_store_shared(s->store)) {
        char host[128] = "localhost";
        gethostname(host, sizeof host - 1);
        if (cfg->replica_name[0])
            snprintf(s->owner, sizeof s->owner, "%.127s", cfg->replica_name);
        else if (listen_fd < 0 && cfg->port > 0)
            snprintf(s->owner, sizeof s->owner, "%.100s:%d", host, cfg->port);
        else /* any port, or systemd's socket: the pid tells replicas apart */
            snprintf(s->owner, sizeof s->owner, "%.100s:pid%ld", host, (long)getpid());
    }
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME |
                     MHD_USE_ERROR_LOG | MHD_USE_ITC;
    struct sockaddr_in sa4;
    struct sockaddr_in6 sa6;
    struct sockaddr *sa = NULL;
    if (listen_fd < 0) {
        if (!listen_addr(cfg, &sa4, &sa6, &sa)) {
            st = shg_errf(err, SHG_EINVAL,
                          "listen_address '%s' is not an IPv4 or IPv6 address literal",
                          cfg->listen_address);
            goto fail;
        }
        if (sa->sa_family == AF_INET6)
            flags |= MHD_USE_IPv6;
    }
    s->mhd = MHD_start_daemon(
        flags, (uint16_t)cfg->port, NULL, NULL, handler, s, MHD_OPTION_EXTERNAL_LOGGER, mhd_log,
        NULL, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)cfg->io_threads,
        MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)cfg->connection_timeout_s,
        MHD_OPTION_CONNECTION_LIMIT, (unsigned)cfg->connection_limit,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)cfg->per_ip_connections,
        MHD_OPTION_NOTIFY_CONNECTION, srv_notify_connection, s,
        MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)65536, listen_fd >= 0 ? MHD_OPTION_LISTEN_SOCKET : MHD_OPTION_SOCK_ADDR,
        listen_fd >= 0 ? (void *)(intptr_t)listen_fd : (void *)sa, MHD_OPTION_END);
    if (!s->mhd) {
        int e = errno;
        if (listen_fd >= 0)
            st = shg_errf(err, SHG_EIO, "cannot serve on the socket passed by systemd: %s",
                          strerror(e));
        else if (e == EADDRINUSE)
            st = shg_errf(err, SHG_EIO,
                          "cannot listen on %s port %d: %s; another program has this port: "
                          "pick another one with -p PORT (make run RUN_PORT=PORT), or 0 for "
                          "any free port",
                          cfg->listen_address, cfg->port, strerror(e));
        else
            st = shg_errf(err, SHG_EIO, "cannot listen on %s port %d: %s", cfg->listen_address,
                          cfg->port, strerror(e));
        goto fail;
    }
    const union MHD_DaemonInfo *di = MHD_get_daemon_info(s->mhd, MHD_DAEMON_INFO_BIND_PORT);
    s->port = di ? (int)di->port : cfg->port;
    if (shg_store_shared(s->store))
        srv_cluster_start(s);
    *out = s;
    return SHG_OK;
fail: /* in reverse order of the above; each one takes NULL */
    srv_sessions_stop(s);
    shg_pool_stop(s->pool);
    srv_model_release(s->model);
    shg_store_close(s->store);
    srv_cfg_release(s->cfg);
    pthread_mutex_destroy(&s->train_mu);
    pthread_mutex_destroy(&s->conn_mu);
    pthread_mutex_destroy(&s->cache.mu);
    pthread_mutex_destroy(&s->mu);
    free(s);
    return st;
}

int shg_server_port(const shg_server *s)
{
    return s->port;
}

const char *shg_server_model_version(shg_server *s, char out[17])
{
    pthread_mutex_lock(&s->mu);
    snprintf(out, 17, "%s", s->model ? s->model->version : "");
    pthread_mutex_unlock(&s->mu);
    return out;
}

void shg_server_reload_refused(shg_server *s, const char *why)
{
    pthread_mutex_lock(&s->mu);
    snprintf(s->last_error, sizeof s->last_error, "configuration: %s", why);
    s->reloads_failed++;
    pthread_mutex_unlock(&s->mu);
}

shg_status shg_server_reload(shg_server *s, const shg_config *next, shg_err *err)
{
    cfgref *nc = calloc(1, sizeof *nc);
    if (!nc)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    atomic_init(&nc->refs, 1);
    pthread_mutex_lock(&s->mu);
    nc->c = s->cfg->c;
    memcpy(nc->token, s->cfg->token, sizeof nc->token); /* kept if the file cannot be read */
    nc->token_len = s->cfg->token_len;
    nc->token_set = s->cfg->token_set;
    pthread_mutex_unlock(&s->mu);
    shg_dbuf changed;
    shg_dbuf_init(&changed, 4096);
    if (shg_config_apply_reload(&nc->c, next, &changed))
        shg_log(4, "reload: %s changed but needs a restart; the running values are kept",
                changed.data);
    shg_dbuf_clear(&changed);
    char tok[512];
    size_t tlen = 0;
    int tset = 0;
    shg_err te;
    shg_err_clear(&te);
    if (srv_read_token(&nc->c, tok, sizeof tok, &tlen, &tset, &te) == SHG_OK) {
        memcpy(nc->token, tok, sizeof tok); /* nc is not shared yet */
        nc->token_len = tlen;
        nc->token_set = tset;
    } else {
        shg_log(3, "reload: %s; the old token stays", te.msg);
    }
    /* build the new model beside the old one, swap only on success */
    modelref *nm = NULL;
    char path[1400];
    shg_status st = srv_model_source(s, &nc->c, path, sizeof path, err);
    if (!st)
        st = srv_load_model(path, &nm, err);
    pthread_mutex_lock(&s->mu);
    cfgref *oc = s->cfg;
    s->cfg = nc;
    modelref *om = NULL;
    if (st) {
        snprintf(s->last_error, sizeof s->last_error, "%s", err ? err->msg : "reload failed");
        s->reloads_failed++;
    } else {
        om = s->model;
        s->model = nm;
        s->last_error[0] = '\0';
    }
    pthread_mutex_unlock(&s->mu);
    srv_cfg_release(oc);
    if (om) {
        srv_model_release(om);
        srv_cache_clear(&s->cache); /* responses of the old model (also keyed by version) */
    }
    return st;
}

int shg_server_sweep(shg_server *s)
{
    int cut = srv_sweep_connections(s);
    shg_pool_expire(s->pool, shg_now(), srv_job_expired);
    return cut;
}

void shg_server_stop(shg_server *s, double grace)
{
    if (!s)
        return;
    atomic_store(&s->stopping, 1);
    /* stop accepting; the listening socket stays open for systemd */
    MHD_socket lfd = MHD_quiesce_daemon(s->mhd);
    double t0 = shg_now();
    while (atomic_load(&s->in_flight) > 0 && shg_now() - t0 < grace) {
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    int left = atomic_load(&s->in_flight);
    if (left)
        shg_log(4, "shutdown: %d requests still in flight after %.0f s", left, grace);
    /* a shared store's agent first: once it has stopped, nothing claims or
     * starts a job any more (and what it started is seen by this thread) */
    srv_cluster_stop(s);
    /* a training job is cancelled (its model is not half-written: files
     * are atomic); a shared job goes back to the queue */
    atomic_store(&s->train_cancel, 1);
    pthread_mutex_lock(&s->train_mu);
    int live = s->train_thread_live;
    pthread_mutex_unlock(&s->train_mu);
    if (live)
        pthread_join(s->train_thread, NULL);
    for (int i = 0; i < s->njobs; i++)
        srv_job_free(s->jobs[i]);
    /* the live sessions end (their streams get their end lines); every
     * suspended connection is resumed by its worker: drain the pool
     * before stopping libmicrohttpd */
    srv_sessions_stop(s);
    shg_pool_stop(s->pool);
    MHD_stop_daemon(s->mhd);
    if (lfd != MHD_INVALID_SOCKET)
        close(lfd);
    srv_cache_clear(&s->cache);
    srv_model_release(s->model);
    srv_cfg_release(s->cfg);
    shg_store_close(s->store);
    pthread_mutex_destroy(&s->mu);
    pthread_mutex_destroy(&s->cache.mu);
    pthread_mutex_destroy(&s->conn_mu);
    pthread_mutex_destroy(&s->train_mu);
    free(s);
}
