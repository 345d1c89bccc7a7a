/* session.c - live sessions (docs/daemon.md "Live sessions"): one
 * continuous stream of frames, played on the clock, to which a client
 * appends labels or whose unplayed part it replaces (an interruption).
 *
 *   POST   /v1/sessions        {labels?, options as /v1/synthesize}  201 {id, stream, ...}
 *   GET    /v1/sessions/{id}   the stream (ndjson, or sse by Accept or ?format=sse)
 *   POST   /v1/sessions/{id}   {labels} append; ?replace=true: replace what is not played
 *   DELETE /v1/sessions/{id}   end it (the stream gets its end line)
 *
 * A session holds the model it started with and the options it was made
 * with, and plays one plan at a time (a streamed synthesis, synth.h).  New
 * labels start a new plan from the last two frames made (the start pose
 * and velocity: angle and velocity continue, and the first frame after is
 * solved with the acceleration window across the join), skipping the new
 * plan's first frame (the frame already played):
 *  - the new plan starts after the frames already made (at most
 *    SESSION_LEAD frames ahead of the clock, and a chunk) with the shape
 *    being played (or the one the hand rests in): for what is left of it
 *    when appending, for 0.4 s when replacing, so that its release and the
 *    next label's arrival make the move as within one request (the arrival
 *    alone made it at 19-22 degrees/frame^2);
 *  - appended labels follow the rest of the current plan, as planned
 *    (their lengths carried over); replacing labels follow the 0.4 s.
 * With nothing left to play the hand rests (the plan's last edge) and the
 * stream sends a heartbeat each second.  Frames are made on the clock,
 * SESSION_LEAD frames ahead of it: a ticker thread (every 10 ms) queues the
 * reader's next job when the clock allows, ends sessions nobody has used
 * for session_timeout_s, and beats.  Reading needs no token (it is
 * synthesis); sessions are bounded by max_sessions.
 *
 * Locks: the table's (sess_mu), then a session's own (mu); a stream's
 * (stream.c) is taken with neither held.  The plan is touched by the
 * reader's jobs only, one at a time. */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>

#include <jansson.h>

#include "log.h"
#include "server_impl.h"

#define SESSION_CHUNK 6 /* frames a step makes: 0.2 s at 30 fps */
#define SESSION_AHEAD 120
#define SESSION_LEAD 9 /* frames made ahead of the clock: 0.3 s */
#define SESSION_LEADOUT 0.4 /* s of the interrupted shape before a replacement */

typedef struct srv_session srv_session;
struct srv_session {
    char id[33];
    atomic_int refs;
    pthread_mutex_t mu;
    modelref *model;
    shg_synth_request tmpl; /* the options; its labels are the first plan's */
    shg_format format;      /* of its stream: ndjson or sse */
    double fps;
    /* the plan played (the reader's jobs only) */
    shg_synth_stream *cur;
    shg_synth_label *cur_labels;
    int ncur;
    int skip;     /* frames of cur's beginning not to send (its start pose) */
    long cur_pos; /* cur's frames consumed */
    double last[2][SHG_NCHAN];
    long made; /* frames made, all plans */
    char last_label[SHG_LABEL_MAX]; /* the last plan's last shape, once played out */
    double out[SESSION_CHUNK * SHG_NCHAN];
    /* guarded by mu */
    shg_synth_label *pending; /* labels sent, not yet planned */
    int npending, replace;
    double t0;      /* the clock: frame f is due at t0 + f / fps */
    int idle;
    double touched;
    srv_stream *reader; /* the stream being read, or NULL */
    int ended;
};

static void session_release(srv_session *ss)
{
    if (!ss || atomic_fetch_sub(&ss->refs, 1) != 1)
        return;
    shg_synth_stream_free(ss->cur);
    free(ss->cur_labels);
    free(ss->pending);
    shg_synth_request_clear(&ss->tmpl);
    srv_model_release(ss->model);
    pthread_mutex_destroy(&ss->mu);
    free(ss);
}

static double session_fps(const void *ctx)
{
    const srv_session *ss = ctx;
    return ss->fps;
}

static long session_due(void *ctx)
{
    srv_session *ss = ctx;
    pthread_mutex_lock(&ss->mu);
    long due = (long)floor((shg_now() - ss->t0) * ss->fps) + SESSION_LEAD;
    pthread_mutex_unlock(&ss->mu);
    return due;
}

static int session_wants(void *ctx)
{
    srv_session *ss = ctx;
    pthread_mutex_lock(&ss->mu);
    int w = !ss->idle || ss->pending;
    pthread_mutex_unlock(&ss->mu);
    return w;
}

static void session_detach(void *ctx, srv_stream *s)
{
    srv_session *ss = ctx;
    pthread_mutex_lock(&ss->mu);
    if (ss->reader == s)
        ss->reader = NULL;
    ss->touched = shg_now();
    pthread_mutex_unlock(&ss->mu);
}

/* Start plan labels (n of them; taken) from the last two frames made
 * (none at the session's start). */
static shg_status start_plan(srv_session *ss, shg_synth_label *labels, int n, shg_err *e)
{
    shg_synth_opts o = ss->tmpl.opts;
    o.deadline = 0;
    if (ss->made > 0) {
        o.has_start_pose = o.has_start_velocity = 1;
        for (int c = 0; c < SHG_NCHAN; c++) {
            o.start_pose[c] = ss->last[1][c];
            o.start_velocity[c] = (ss->last[1][c] - ss->last[0][c]) * ss->fps;
        }
        if (ss->made == 1)
            o.has_start_velocity = 0;
    }
    shg_synth_stream *st = NULL;
    shg_status rc = shg_synth_stream_open(ss->model->m, labels, n, &o, SESSION_CHUNK,
                                          SESSION_AHEAD, &st, e);
    if (rc) {
        free(labels);
        return rc;
    }
    shg_synth_stream_free(ss->cur);
    free(ss->cur_labels);
    ss->cur = st;
    ss->cur_labels = labels;
    ss->ncur = n;
    ss->skip = 0; /* the stream leaves out its start pose itself */
    ss->cur_pos = 0;
    return SHG_OK;
}

/* The labels of the next plan: the shape being played (or the last one,
 * the hand resting in it) for what is left of it, at least
 * SESSION_LEADOUT s; with an append, the rest of the plan as planned; then
 * add (taken).  The shape's release and the next label's arrival make the
 * move, as within one request: the arrival alone made it at 19-22
 * degrees/frame^2. */
static shg_synth_label *next_labels(srv_session *ss, shg_synth_label *add, int nadd, int replace,
                                    int *n)
{
    const shg_synth_result *p = ss->cur ? shg_synth_stream_plan(ss->cur) : NULL;
    int k = 0, rest = 0;
    double lead = SESSION_LEADOUT;
    if (p) {
        while (k + 1 < p->nseg && p->seg[k].last < ss->cur_pos)
            k++;
        if (!replace) {
            lead = fmax(lead, (p->seg[k].last + 1 - ss->cur_pos) / p->fps);
            rest = p->nseg - k - 1;
        }
    }
    int lead_n = p || ss->last_label[0];
    shg_synth_label *l = calloc((size_t)(lead_n + rest + nadd), sizeof *l);
    if (!l) {
        free(add);
        return NULL;
    }
    if (lead_n) {
        snprintf(l[0].label, sizeof l[0].label, "%s", p ? p->seg[k].label : ss->last_label);
        l[0].seconds = lead;
    }
    for (int i = 0; i < rest; i++) {
        const shg_synth_segment *g = &p->seg[k + 1 + i];
        snprintf(l[lead_n + i].label, sizeof l[0].label, "%s", g->label);
        l[lead_n + i].seconds = (g->last + 1 - g->first) / p->fps;
    }
    memcpy(l + lead_n + rest, add, (size_t)nadd * sizeof *l);
    free(add);
    *n = lead_n + rest + nadd;
    return l;
}

static shg_status session_next(void *ctx, double deadline, const double **x, int *got,
                               int *idle, shg_err *e)
{
    srv_session *ss = ctx;
    *got = 0;
    *idle = 0;
    *x = ss->out;
    pthread_mutex_lock(&ss->mu);
    shg_synth_label *pl = ss->pending;
    int np = ss->npending, rep = ss->replace, was_idle = ss->idle;
    ss->pending = NULL;
    ss->npending = 0;
    pthread_mutex_unlock(&ss->mu);
    if (pl) { /* a new plan from what is made */
        int n = np;
        shg_synth_label *l = ss->made > 0 ? next_labels(ss, pl, np, rep, &n) : pl;
        if (!l)
            return shg_errf(e, SHG_ENOMEM, "out of memory");
        shg_status rc = start_plan(ss, l, n, e);
        if (rc == SHG_ENOMEM || rc == SHG_ETIMEDOUT)
            return rc;
        if (rc) { /* times that contradict: the labels are dropped, the play goes on */
            shg_log(4, "session %s: labels dropped: %s", ss->id, e->msg);
            shg_err_clear(e);
        }
    }
    while (ss->cur) {
        shg_synth_stream_deadline(ss->cur, deadline);
        const double *cx;
        int cg = 0;
        shg_status rc = shg_synth_stream_next(ss->cur, &cx, &cg, e);
        if (rc)
            return rc;
        if (cg == 0) { /* played out: the hand rests in its last shape */
            const shg_synth_result *p = shg_synth_stream_plan(ss->cur);
            snprintf(ss->last_label, sizeof ss->last_label, "%s", p->seg[p->nseg - 1].label);
            shg_synth_stream_free(ss->cur);
            ss->cur = NULL;
            break;
        }
        long from = ss->cur_pos;
        ss->cur_pos += cg;
        int lo = from < ss->skip ? (int)(ss->skip - from) : 0;
        if (cg <= lo) /* only the start pose, played already */
            continue;
        *got = cg - lo;
        memcpy(ss->out, cx + (size_t)lo * SHG_NCHAN, (size_t)*got * SHG_NCHAN * sizeof *ss->out);
        if (*got >= 2)
            memcpy(ss->last[0], ss->out + (size_t)(*got - 2) * SHG_NCHAN, sizeof ss->last[0]);
        else
            memcpy(ss->last[0], ss->last[1], sizeof ss->last[0]);
        memcpy(ss->last[1], ss->out + (size_t)(*got - 1) * SHG_NCHAN, sizeof ss->last[1]);
        ss->made += *got;
        pthread_mutex_lock(&ss->mu);
        if (was_idle) /* the clock starts again where the hand rested */
            ss->t0 = shg_now() - (ss->made - *got) / ss->fps;
        ss->idle = 0;
        pthread_mutex_unlock(&ss->mu);
        return SHG_OK;
    }
    pthread_mutex_lock(&ss->mu);
    ss->idle = 1;
    pthread_mutex_unlock(&ss->mu);
    *idle = 1;
    return SHG_OK;
}

static void session_release_cb(void *ctx)
{
    session_release(ctx);
}

/* what the reader's stream asks of its session (stream.c) */
static const srv_stream_source session_source = {session_due,    session_wants, session_next,
                                                 session_fps,    session_detach,
                                                 session_release_cb};

/* ---- the table and the ticker ------------------------------------------ */

static srv_session *find(shg_server *s, const char *id)
{
    srv_session *ss = NULL;
    pthread_mutex_lock(&s->sess_mu);
    for (int i = 0; i < s->nsessions && !ss; i++)
        if (!strcmp(s->sessions[i]->id, id)) {
            ss = s->sessions[i];
            atomic_fetch_add(&ss->refs, 1);
        }
    pthread_mutex_unlock(&s->sess_mu);
    return ss;
}

/* Take ss out of the table (1 if it was there: the table's reference is
 * the caller's now). */
static int unlist(shg_server *s, srv_session *ss)
{
    int was = 0;
    pthread_mutex_lock(&s->sess_mu);
    for (int i = 0; i < s->nsessions; i++)
        if (s->sessions[i] == ss) {
            s->sessions[i] = s->sessions[--s->nsessions];
            was = 1;
            break;
        }
    pthread_mutex_unlock(&s->sess_mu);
    return was;
}

/* End a session taken out of the table: its stream sends its end. */
static void end_session(srv_session *ss)
{
    pthread_mutex_lock(&ss->mu);
    ss->ended = 1;
    srv_stream *r = ss->reader;
    if (r)
        srv_stream_hold(r);
    pthread_mutex_unlock(&ss->mu);
    if (r) {
        srv_stream_tick(r, shg_now(), NULL, 1);
        srv_stream_drop(r);
    }
    session_release(ss); /* the table's */
}

static void *ticker(void *arg)
{
    shg_server *s = arg;
    srv_session **live = malloc(SHG_MAX_SESSIONS * sizeof *live);
    while (live && !atomic_load(&s->sess_stop)) {
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
        double now = shg_now();
        int n = 0;
        cfgref *cf = srv_take_cfg(s);
        int timeout = cf ? cf->c.session_timeout_s : 60;
        srv_cfg_release(cf);
        pthread_mutex_lock(&s->sess_mu);
        for (int i = 0; i < s->nsessions && n < SHG_MAX_SESSIONS; i++) {
            live[n++] = s->sessions[i];
            atomic_fetch_add(&s->sessions[i]->refs, 1);
        }
        pthread_mutex_unlock(&s->sess_mu);
        for (int i = 0; i < n; i++) {
            srv_session *ss = live[i];
            pthread_mutex_lock(&ss->mu);
            srv_stream *r = ss->reader;
            if (r)
                srv_stream_hold(r);
            int stale = !r && now - ss->touched > timeout;
            int idle = ss->idle;
            pthread_mutex_unlock(&ss->mu);
            if (r) {
                srv_stream_tick(r, now,
                                idle ? (ss->format == SHG_FMT_SSE ? ": idle\n\n" : "{\"idle\":true}\n")
                                     : NULL,
                                0);
                srv_stream_drop(r);
            }
            if (stale && unlist(s, ss)) {
                shg_log(6, "session %s: unused for %d s, ended", ss->id, timeout);
                end_session(ss);
            }
            session_release(ss);
        }
    }
    free(live);
    return NULL;
}

int srv_sessions_start(shg_server *s)
{
    pthread_mutex_init(&s->sess_mu, NULL);
    atomic_init(&s->sess_stop, 0);
    s->sessions = calloc(SHG_MAX_SESSIONS, sizeof *s->sessions);
    if (!s->sessions || pthread_create(&s->sess_thread, NULL, ticker, s))
        return 0;
    s->sess_live = 1;
    return 1;
}

void srv_sessions_stop(shg_server *s)
{
    if (!s->sess_live)
        return;
    atomic_store(&s->sess_stop, 1);
    pthread_join(s->sess_thread, NULL);
    s->sess_live = 0;
    for (;;) {
        pthread_mutex_lock(&s->sess_mu);
        srv_session *ss = s->nsessions ? s->sessions[--s->nsessions] : NULL;
        pthread_mutex_unlock(&s->sess_mu);
        if (!ss)
            break;
        end_session(ss);
    }
    free(s->sessions);
    s->sessions = NULL;
}

int srv_sessions_count(shg_server *s)
{
    pthread_mutex_lock(&s->sess_mu);
    int n = s->nsessions;
    pthread_mutex_unlock(&s->sess_mu);
    return n;
}

/* ---- the routes ---------------------------------------------------------- */

/* The body's labels (and, at creation, its options) checked against the
 * session's model: 0, or the problem answered. */
static int parse_body(reqctx *c, const shg_model *m, shg_synth_request *rq, enum MHD_Result *res)
{
    shg_request_limits lim = {c->cfg->c.max_labels, c->cfg->c.max_label_seconds,
                              c->cfg->c.max_frames, c->cfg->c.precision};
    const char *ct = MHD_lookup_connection_value(c->conn, MHD_HEADER_KIND, "Content-Type");
    const char *body = c->body.len ? c->body.data : "{}";
    size_t len = c->body.len ? c->body.len : 2;
    /* no labels: the session starts at rest */
    char *with = NULL;
    json_t *doc = json_loadb(body, len, JSON_REJECT_DUPLICATES, NULL);
    if (json_is_object(doc) && !json_object_get(doc, "labels")) {
        json_object_set_new(doc, "labels", json_string("rest"));
        with = json_dumps(doc, JSON_COMPACT);
        if (with) {
            body = with;
            len = strlen(with);
            ct = "application/json";
        }
    }
    json_decref(doc);
    shg_problem p;
    int rc = shg_request_parse_synth(body, len, c->body.len ? ct : "application/json", NULL, &lim,
                                     m, rq, &p);
    free(with);
    if (!rc && (rq->both || rq->opts.has_start_pose || rq->opts.mode != SHG_SYNTH_MLPG))
        rc = shg_problem_set(&p, 422, "invalid-field", "A field has the wrong type or value", "",
                             "a session is one hand, starts at rest and continues itself: no "
                             "hand \"both\", no start_pose");
    if (rc)
        *res = srv_respond_problem(c, &p, NULL, NULL);
    return rc;
}

static enum MHD_Result create(reqctx *c)
{
    shg_server *s = c->srv;
    if (c->cfg->c.max_sessions == 0)
        return srv_respond_detail(c, 404, "not-found", "Not found",
                                  "live sessions are off (max_sessions = 0)");
    srv_session *ss = calloc(1, sizeof *ss);
    if (!ss)
        return srv_overloaded(c, "out of memory");
    enum MHD_Result res;
    if (parse_body(c, c->model->m, &ss->tmpl, &res)) {
        free(ss);
        return res;
    }
    atomic_init(&ss->refs, 1); /* the table's */
    pthread_mutex_init(&ss->mu, NULL);
    ss->model = c->model;
    atomic_fetch_add(&c->model->refs, 1);
    ss->format = ss->tmpl.format == SHG_FMT_SSE ? SHG_FMT_SSE : SHG_FMT_NDJSON;
    ss->fps = shg_model_fps(c->model->m);
    ss->tmpl.opts.shapes = ss->tmpl.shapes;
    ss->pending = ss->tmpl.labels; /* the first plan, made by the first job */
    ss->npending = ss->tmpl.n;
    ss->tmpl.labels = NULL;
    ss->tmpl.n = 0;
    ss->touched = shg_now();
    unsigned char rnd[16];
    if (getrandom(rnd, sizeof rnd, 0) != sizeof rnd) {
        session_release(ss);
        return srv_overloaded(c, "no random bytes for a session id");
    }
    for (int i = 0; i < 16; i++)
        snprintf(ss->id + 2 * i, 3, "%02x", rnd[i]);
    pthread_mutex_lock(&s->sess_mu);
    int full = s->nsessions >= c->cfg->c.max_sessions;
    if (!full)
        s->sessions[s->nsessions++] = ss;
    pthread_mutex_unlock(&s->sess_mu);
    if (full) {
        session_release(ss);
        return srv_overloaded(c, "the server has its max_sessions live sessions");
    }
    char loc[64], *body = NULL;
    snprintf(loc, sizeof loc, "/v1/sessions/%s", ss->id);
    shg_dbuf b;
    shg_dbuf_init(&b, 4096);
    shg_dbuf_printf(&b,
                    "{\"id\":\"%s\",\"stream\":\"%s\",\"model\":\"%s\",\"fps\":%g,"
                    "\"format\":\"%s\",\"timeout_s\":%d}\n",
                    ss->id, loc, ss->model->version, ss->fps,
                    ss->format == SHG_FMT_SSE ? "sse" : "ndjson", c->cfg->c.session_timeout_s);
    size_t len = 0;
    body = shg_dbuf_take(&b, &len);
    if (!body)
        return srv_overloaded(c, "out of memory");
    return srv_respond(c, 201, "application/json", body, len, 1, "Location", loc);
}

static enum MHD_Result read_stream(reqctx *c, srv_session *ss)
{
    const char *q = MHD_lookup_connection_value(c->conn, MHD_GET_ARGUMENT_KIND, "format");
    const char *accept = MHD_lookup_connection_value(c->conn, MHD_HEADER_KIND, "Accept");
    shg_format f = ss->format;
    if ((q && !strcmp(q, "sse")) || (!q && accept && strstr(accept, "text/event-stream")))
        f = SHG_FMT_SSE;
    else if (q && strcmp(q, "ndjson"))
        return srv_respond_detail(c, 422, "invalid-field", "A field has the wrong type or value",
                                  "a session streams as ndjson or sse");
    atomic_fetch_add(&ss->refs, 1); /* the stream's (released with it) */
    srv_stream *st = srv_stream_paced(c, &session_source, ss, f, ss->tmpl.precision);
    if (!st) {
        session_release(ss);
        return srv_overloaded(c, "out of memory");
    }
    pthread_mutex_lock(&ss->mu);
    int busy = ss->reader != NULL || ss->ended;
    if (!busy) {
        ss->reader = st;
        ss->t0 = shg_now() - ss->made / ss->fps; /* the clock goes on from here */
        ss->touched = shg_now();
    }
    pthread_mutex_unlock(&ss->mu);
    if (busy) {
        srv_stream_drop(st); /* releases the session reference it was given */
        return srv_respond_detail(
            c, 409, "session-busy", "The session is being read",
            "another connection reads this session's stream; one reader at a time");
    }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    shg_dbuf_printf(&b, "%s{\"session\":\"%s\",\"model\":\"%s\",\"fps\":%g,\"frame\":%ld,\"channels\":[",
                    f == SHG_FMT_SSE ? "event: meta\ndata: " : "", ss->id, ss->model->version,
                    ss->fps, srv_stream_frames(st));
    for (int ch = 0; ch < SHG_NCHAN; ch++)
        shg_dbuf_printf(&b, "%s\"%s\"", ch ? "," : "", shg_channel_name(ch));
    shg_dbuf_puts(&b, f == SHG_FMT_SSE ? "]}\n\n" : "]}\n");
    struct MHD_Response *r = b.status ? NULL : srv_stream_response(st, b.data, b.len);
    shg_dbuf_clear(&b);
    if (!r) {
        session_detach(ss, st);
        srv_stream_drop(st);
        return srv_overloaded(c, "out of memory");
    }
    c->status = 200;
    srv_common_headers(c, r);
    enum MHD_Result res = MHD_queue_response(c->conn, 200, r);
    MHD_destroy_response(r);
    return res;
}

static enum MHD_Result send_labels(reqctx *c, srv_session *ss)
{
    shg_synth_request rq;
    enum MHD_Result res;
    if (parse_body(c, ss->model->m, &rq, &res))
        return res;
    const char *rp = MHD_lookup_connection_value(c->conn, MHD_GET_ARGUMENT_KIND, "replace");
    int replace = rp && (!strcmp(rp, "true") || !strcmp(rp, "1"));
    if (rp && !replace && strcmp(rp, "false") && strcmp(rp, "0")) {
        shg_synth_request_clear(&rq);
        return srv_respond_detail(c, 400, "invalid-query",
                                  "A query parameter has the wrong value",
                                  "replace must be true or false");
    }
    int n = rq.n;
    pthread_mutex_lock(&ss->mu);
    if (replace || !ss->pending) { /* a replacement drops what was waiting */
        free(ss->pending);
        ss->pending = rq.labels;
        ss->npending = rq.n;
        ss->replace = replace;
        rq.labels = NULL;
    } else { /* appended to what waits */
        shg_synth_label *j = realloc(ss->pending, (size_t)(ss->npending + rq.n) * sizeof *j);
        if (j) {
            memcpy(j + ss->npending, rq.labels, (size_t)rq.n * sizeof *j);
            ss->pending = j;
            ss->npending += rq.n;
        }
    }
    ss->touched = shg_now();
    pthread_mutex_unlock(&ss->mu);
    shg_synth_request_clear(&rq);
    char body[160];
    int len = snprintf(body, sizeof body, "{\"session\":\"%s\",\"labels\":%d,\"replace\":%s}\n",
                       ss->id, n, replace ? "true" : "false");
    char *d = malloc((size_t)len + 1);
    if (!d)
        return srv_overloaded(c, "out of memory");
    memcpy(d, body, (size_t)len + 1);
    return srv_respond(c, 202, "application/json", d, (size_t)len, 1, NULL, NULL);
}

enum MHD_Result srv_route_sessions(reqctx *c)
{
    if (!c->is_item)
        return create(c);
    srv_session *ss = find(c->srv, c->item);
    if (!ss)
        return srv_respond_detail(
            c, 404, "not-found", "No such session",
            "no live session has this id (it ended, timed out, or never was)");
    enum MHD_Result res;
    if (!strcmp(c->method, "GET") || !strcmp(c->method, "HEAD")) {
        res = read_stream(c, ss);
    } else if (!strcmp(c->method, "POST")) {
        res = send_labels(c, ss);
    } else { /* DELETE */
        if (unlist(c->srv, ss))
            end_session(ss);
        res = srv_respond(c, 204, "text/plain", NULL, 0, 0, NULL, NULL);
    }
    session_release(ss);
    return res;
}
