/* http.c - what every route answers with: problem+json, CORS and common
 * headers, the bearer-token check and its limiter, the budget of buffered
 * bodies, the per-connection request deadline, and the log.  Functions
 * run on libmicrohttpd's I/O threads; shared state is atomic or behind
 * shg_server.mu / conn_mu. */
#include <errno.h>
#include <linux/sockios.h> /* SIOCOUTQ */
#include <linux/tcp.h> /* struct tcp_info with tcpi_bytes_acked (glibc's netinet/tcp.h has none) */
#include <math.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "log.h"
#include "server_impl.h"

#include "metrics.h"

/* Constant-time comparison of the presented token with the configured one. */
int srv_token_ok(const cfgref *s, const char *auth)
{
    if (!auth || strncasecmp(auth, "Bearer ", 7)) /* the scheme is case-insensitive */
        return 0;
    const char *t = auth + 7;
    size_t n = strlen(t);
    unsigned char diff = (unsigned char)(n != s->token_len);
    for (size_t i = 0; i < s->token_len; i++)
        diff |= (unsigned char)(s->token[i] ^ (i < n ? t[i] : 0));
    return diff == 0;
}

/* One more event of limiter w this second?  1 (then *refused, may be
 * NULL, receives how many it refused since the last one it let through,
 * and starts again from 0), or 0 (counted). */
static int per_second_take(shg_server *s, srv_per_second *w, int per_s,
                           unsigned long long *refused)
{
    time_t now = time(NULL);
    pthread_mutex_lock(&s->mu);
    if (now != w->window) {
        w->window = now;
        w->count = 0;
    }
    int ok = w->count < per_s;
    if (ok) {
        w->count++;
        if (refused)
            *refused = w->refused;
        w->refused = 0;
    } else {
        w->refused++;
    }
    pthread_mutex_unlock(&s->mu);
    return ok;
}

/* A wrong token: may it be answered 401 (else 429)?  A one-second window
 * shared by all clients bounds how fast a token can be guessed. */
int srv_auth_failure_allowed(shg_server *s, int per_s)
{
    return per_second_take(s, &s->auth_limit, per_s, NULL);
}

/* The client-error log limiter: 1 when one more 4xx line may be written
 * this second (then *suppressed is how many were left out before it), else
 * 0 (counted). */
int srv_client_error_loggable(shg_server *s, int per_s, unsigned long long *suppressed)
{
    int ok = per_second_take(s, &s->log4xx_limit, per_s, suppressed);
    if (!ok)
        shg_metrics_log_suppressed();
    return ok;
}

/* An id a client may give: 1 to SRV_REQID_MAX visible ASCII characters,
 * none of them a quote or a backslash (it goes into headers, log lines
 * and journal fields as it is). */
static int reqid_ok(const char *id)
{
    size_t n = 0;
    for (; id[n]; n++)
        if (n >= SRV_REQID_MAX || (unsigned char)id[n] < 0x21 || (unsigned char)id[n] > 0x7e ||
            id[n] == '"' || id[n] == '\\')
            return 0;
    return n > 0;
}

/* splitmix64's finaliser: distinct counters give distinct, unguessable-
 * looking ids under a per-process key. */
static uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

/* The request's id: the client's X-Request-Id when it is one we can
 * repeat safely, else 16 hex digits made here. */
void srv_request_id(reqctx *c, const char *given)
{
    if (given && reqid_ok(given)) {
        snprintf(c->reqid, sizeof c->reqid, "%s", given);
        return;
    }
    uint64_t n = atomic_fetch_add(&c->srv->reqid_seq, 1);
    snprintf(c->reqid, sizeof c->reqid, "%016llx",
             (unsigned long long)mix64(c->srv->reqid_key + n * 0x9e3779b97f4a7c15ULL));
}

/* Keep what a problem answer says for the request's log line: its type,
 * detail and pointer, control characters and quotes made harmless. */
void srv_note_problem(reqctx *c, const shg_problem *p)
{
    char raw[sizeof c->reason];
    snprintf(raw, sizeof raw, "%.32s: %.511s%s%.127s", p->type ? p->type : "error", p->detail,
             p->pointer[0] ? " at " : "", p->pointer);
    size_t i = 0;
    for (; raw[i]; i++)
        c->reason[i] = ((unsigned char)raw[i] < 0x20 || raw[i] == 0x7f) ? '?' : raw[i];
    c->reason[i] = '\0';
}

/* Is method m in list ("GET, HEAD, OPTIONS")? */
int srv_method_in(const char *list, const char *m)
{
    size_t n = strlen(m);
    for (const char *p = list; *p;) {
        size_t k = strcspn(p, ",");
        if (k == n && !strncmp(p, m, n))
            return 1;
        p += k;
        while (*p == ',' || *p == ' ')
            p++;
    }
    return 0;
}

/* CORS: the request's Origin if the configuration allows it. */
void srv_cors_check(reqctx *c, const char *origin)
{
    c->cors[0] = '\0';
    if (!origin || !*origin || !c->cfg->c.cors_origins[0])
        return;
    const char *list = c->cfg->c.cors_origins;
    size_t ol = strlen(origin);
    if (ol >= sizeof c->cors)
        return;
    for (const char *p = list; *p;) {
        while (*p == ' ')
            p++;
        size_t n = strcspn(p, " ");
        if ((n == 1 && *p == '*') || (n == ol && !strncmp(p, origin, n))) {
            /* only printable ASCII is ever echoed */
            for (size_t i = 0; i < ol; i++)
                if ((unsigned char)origin[i] < 0x21 || (unsigned char)origin[i] > 0x7e)
                    return;
            memcpy(c->cors, origin, ol + 1);
            return;
        }
        p += n;
    }
}

void srv_common_headers(reqctx *c, struct MHD_Response *r)
{
    if (c->model)
        MHD_add_response_header(r, "X-Model-Version", c->model->version);
    if (c->srv->owner[0])
        MHD_add_response_header(r, "X-Replica", c->srv->owner);
    if (c->reqid[0])
        MHD_add_response_header(r, "X-Request-Id", c->reqid);
    if (c->cors[0]) {
        MHD_add_response_header(r, "Access-Control-Allow-Origin", c->cors);
        MHD_add_response_header(r, "Access-Control-Expose-Headers",
                                "X-Model-Version, X-Replica, X-Request-Id, Location, Retry-After, "
                                "X-Frames, X-Frame-Rate, X-Channels");
        MHD_add_response_header(r, "Vary", "Origin");
    }
}

void srv_frame_headers(struct MHD_Response *r, int frames, double fps, int channels)
{
    char v[32];
    snprintf(v, sizeof v, "%d", frames);
    MHD_add_response_header(r, "X-Frames", v);
    snprintf(v, sizeof v, "%g", fps);
    MHD_add_response_header(r, "X-Frame-Rate", v);
    snprintf(v, sizeof v, "%d", channels);
    MHD_add_response_header(r, "X-Channels", v);
}

/* Queue r with its status on c; for a request a worker answers
 * (c->deferred), keep it in c->resp for the handler to queue when the
 * connection resumes (it adds the common headers then). */
static enum MHD_Result send_or_keep(reqctx *c, int status, struct MHD_Response *r)
{
    c->status = status;
    if (c->deferred) {
        c->resp = r;
        c->resp_status = status;
        return MHD_YES;
    }
    srv_common_headers(c, r);
    enum MHD_Result ret = MHD_queue_response(c->conn, (unsigned)status, r);
    MHD_destroy_response(r);
    return ret;
}

/* Add the headers to r, queue it with status, release our reference. */
static enum MHD_Result queue(reqctx *c, int status, struct MHD_Response *r, const char *ctype,
                             const char *hname, const char *hval)
{
    if (ctype)
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, ctype);
    if (hname)
        MHD_add_response_header(r, hname, hval);
    return send_or_keep(c, status, r);
}

enum MHD_Result srv_respond_detail(reqctx *c, int status, const char *type, const char *title,
                                   const char *detail)
{
    shg_problem p;
    shg_problem_set(&p, status, type, title, "", "%s", detail);
    return srv_respond_problem(c, &p, NULL, NULL);
}

/* Queue a response made of data (copied unless must_free: then owned). */
enum MHD_Result srv_respond(reqctx *c, int status, const char *ctype, void *data, size_t len,
                            int must_free, const char *hname, const char *hval)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(
        len, data, must_free ? MHD_RESPMEM_MUST_FREE : MHD_RESPMEM_MUST_COPY);
    if (!r) {
        if (must_free)
            free(data);
        return MHD_NO;
    }
    return queue(c, status, r, ctype, hname, hval);
}

/* Queue the open file fd (size bytes, sent by MHD, closed when done). */
enum MHD_Result srv_respond_fd(reqctx *c, int status, const char *ctype, int fd, uint64_t size,
                               const char *hname, const char *hval)
{
    struct MHD_Response *r = MHD_create_response_from_fd(size, fd);
    if (!r) {
        close(fd);
        return MHD_NO;
    }
    return queue(c, status, r, ctype, hname, hval);
}

enum MHD_Result srv_respond_text(reqctx *c, int status, const char *ctype, const char *text)
{
    return srv_respond(c, status, ctype, (void *)text, strlen(text), 0, NULL, NULL);
}

struct MHD_Response *srv_problem_response(const shg_problem *p)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    shg_problem_write(p, &b);
    size_t len;
    char *data = shg_dbuf_take(&b, &len);
    struct MHD_Response *r = MHD_create_response_from_buffer(len, data, MHD_RESPMEM_MUST_FREE);
    if (!r) {
        free(data);
        return NULL;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/problem+json");
    return r;
}

enum MHD_Result srv_respond_problem(reqctx *c, const shg_problem *p, const char *hname,
                                    const char *hval)
{
    srv_note_problem(c, p);
    struct MHD_Response *r = srv_problem_response(p);
    if (!r)
        return MHD_NO;
    if (hname)
        MHD_add_response_header(r, hname, hval);
    return send_or_keep(c, p->status, r);
}

enum MHD_Result srv_overloaded(reqctx *c, const char *why)
{
    shg_problem p;
    char ra[16];
    snprintf(ra, sizeof ra, "%d", c->cfg->c.retry_after_s);
    shg_problem_set(&p, 503, "overloaded", "The server is busy", "", "%s; retry after %s s", why,
                    ra);
    return srv_respond_problem(c, &p, MHD_HTTP_HEADER_RETRY_AFTER, ra);
}

/* 507: the state directory's disk is full; nothing was written. */
enum MHD_Result srv_insufficient_storage(reqctx *c, const char *what)
{
    shg_problem p;
    shg_problem_set(&p, 507, "insufficient-storage", "The server's disk is full", "",
                    "%s: the disk of the server's state directory is full; nothing was "
                    "changed. Free space there (or delete recordings), then retry",
                    what);
    return srv_respond_problem(c, &p, NULL, NULL);
}

enum MHD_Result srv_store_failed(reqctx *c, shg_status st, const char *what)
{
    if (st == SHG_ENOSPC)
        return srv_insufficient_storage(c, what);
    if (st == SHG_EROFS) {
        shg_problem p;
        shg_problem_set(&p, 500, "state-not-writable", "The server cannot write its state", "",
                        "%s: the server's state directory refuses writes (a read-only file "
                        "system, or no permission); nothing was changed. This does not pass by "
                        "itself: its operator has to make the directory writable",
                        what);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    return srv_overloaded(c, what);
}

/* ---- recordings ---------------------------------------------------------- */

enum MHD_Result srv_respond_json(reqctx *c, int status, shg_dbuf *b, const char *hname,
                                 const char *hval)
{
    if (b->status) {
        shg_dbuf_clear(b);
        return srv_overloaded(c, "the response could not be built");
    }
    size_t len;
    char *d = shg_dbuf_take(b, &len);
    return srv_respond(c, status, "application/json", d, len, 1, hname, hval);
}

/* Count n more bytes in the server-wide *used, within cap, and in the
 * request's own *mine (what completed() gives back): 1, or 0 when over
 * (nothing counted). */
static int reserve(atomic_size_t *used, size_t cap, size_t *mine, size_t n)
{
    size_t was = atomic_fetch_add(used, n);
    if (was + n > cap) {
        atomic_fetch_sub(used, n);
        return 0;
    }
    *mine += n;
    return 1;
}

/* Reserve n more body bytes against max_buffered_bytes; 0 when over. */
int srv_reserve_body(reqctx *c, size_t n)
{
    return reserve(&c->srv->buffered, (size_t)c->cfg->c.max_buffered_bytes, &c->reserved, n);
}

int srv_hold_answer(reqctx *c, size_t n)
{
    return reserve(&c->srv->answers, (size_t)c->cfg->c.max_answer_bytes, &c->answer_held, n);
}

int srv_answers_full(reqctx *c)
{
    return atomic_load(&c->srv->answers) >= (size_t)c->cfg->c.max_answer_bytes;
}

enum MHD_Result srv_respond_too_large(reqctx *c)
{
    if (c->status) /* already answered while the body arrived */
        return MHD_YES;
    shg_problem p;
    shg_problem_set(&p, 413, "body-too-large", "The body is too large", "",
                    "the body may be at most %zu bytes (the server's %s)", c->body.cap,
                    c->upload ? "max_upload_bytes" : "max_body_bytes");
    return srv_respond_problem(c, &p, MHD_HTTP_HEADER_CONNECTION, "close");
}

void srv_notify_connection(void *cls, struct MHD_Connection *conn, void **socket_context,
                           enum MHD_ConnectionNotificationCode code)
{
    shg_server *s = cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        conn_track *t = calloc(1, sizeof *t);
        const union MHD_ConnectionInfo *ci =
            MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (!t || !ci) {
            free(t);
            return;
        }
        t->fd = ci->connect_fd;
        t->since = shg_now();
        pthread_mutex_lock(&s->conn_mu);
        t->next = s->conns;
        if (s->conns)
            s->conns->prev = t;
        s->conns = t;
        pthread_mutex_unlock(&s->conn_mu);
        *socket_context = t;
    } else if (code == MHD_CONNECTION_NOTIFY_CLOSED && *socket_context) {
        conn_track *t = *socket_context;
        pthread_mutex_lock(&s->conn_mu);
        if (t->prev)
            t->prev->next = t->next;
        else
            s->conns = t->next;
        if (t->next)
            t->next->prev = t->prev;
        pthread_mutex_unlock(&s->conn_mu);
        free(t);
        *socket_context = NULL;
    }
}

static conn_track *track_of(struct MHD_Connection *conn)
{
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(conn, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return ci ? ci->socket_context : NULL;
}

/* The bytes of fd's TCP stream its peer has acknowledged (its kernel has
 * them: it reads, or its buffer has room); 0 when fd is not TCP. */
static int bytes_acked(int fd, uint64_t *acked)
{
    struct tcp_info ti;
    socklen_t n = sizeof ti;
    memset(&ti, 0, sizeof ti);
    if (fd < 0 || getsockopt(fd, IPPROTO_TCP, TCP_INFO, &ti, &n) != 0 ||
        n < offsetof(struct tcp_info, tcpi_bytes_acked) + sizeof ti.tcpi_bytes_acked)
        return 0;
    *acked = ti.tcpi_bytes_acked;
    return 1;
}

void srv_track_mark(shg_server *s, struct MHD_Connection *conn, int state)
{
    conn_track *t = track_of(conn);
    if (!t)
        return;
    uint64_t acked = 0;
    if (state == TRACK_SENDING)
        bytes_acked(t->fd, &acked);
    pthread_mutex_lock(&s->conn_mu);
    t->state = state;
    if (state != TRACK_WORKING) {
        t->since = shg_now();
        t->acked = acked;
    }
    pthread_mutex_unlock(&s->conn_mu);
}

int srv_sweep_connections(shg_server *s)
{
    pthread_mutex_lock(&s->mu);
    double limit = s->cfg->c.request_timeout_s;
    pthread_mutex_unlock(&s->mu);
    double now = shg_now();
    int cut = 0, slow = 0;
    pthread_mutex_lock(&s->conn_mu);
    for (conn_track *t = s->conns; t; t = t->next) {
        if (t->fd < 0 || t->state == TRACK_WORKING)
            continue;
        if (t->state == TRACK_SENDING) {
            /* progress: SHG_SEND_PROGRESS more bytes acknowledged, or
             * nothing left unacknowledged in the socket (the client has
             * all that was written: an answer waiting for more to send,
             * as a stream's, is not the client's fault) */
            uint64_t acked;
            int queued = 0;
            if (!bytes_acked(t->fd, &acked))
                continue;
            if (acked >= t->acked + SHG_SEND_PROGRESS ||
                (ioctl(t->fd, SIOCOUTQ, &queued) == 0 && queued == 0)) {
                t->acked = acked;
                t->since = now;
                continue;
            }
        }
        if (now - t->since > limit) {
            shutdown(t->fd, SHUT_RDWR);
            t->fd = -1; /* once */
            if (t->state == TRACK_SENDING)
                slow++;
            else
                cut++;
        }
    }
    pthread_mutex_unlock(&s->conn_mu);
    if (cut || slow)
        shg_metrics_timeouts(cut, slow);
    return cut + slow;
}
