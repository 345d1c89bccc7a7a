/* stream.c - streamed synthesis answers (formats ndjson, sse, f32-stream;
 * docs/daemon.md "Streams"): frames sent with chunked encoding as they
 * are made (core/synth_stream.c).
 *
 * A stream is made by jobs of the worker pool, a few chunks each, and
 * sent by libmicrohttpd's content reader on an I/O thread:
 *  - the request's first job (an ordinary one, srv_run_job) opens the
 *    stream, makes its head and first chunk and builds the response; the
 *    handler queues it when the connection resumes;
 *  - the reader hands out what is made; when what is left falls below
 *    STREAM_LOW it queues the next job (one at a time); when nothing is
 *    left it suspends the connection and returns 0, the pattern
 *    libmicrohttpd prescribes for "no data yet", and the job that makes
 *    the next bytes resumes it.  A suspended stream always has a job in
 *    flight, so that every suspended connection is resumed before the
 *    server stops (the pool drains first; a job the pool refuses ends the
 *    stream);
 *  - a job makes chunks until STREAM_HIGH bytes wait or the stream ends,
 *    each chunk under its own deadline (job_timeout_ms from the job's
 *    start): the bytes held are bounded by STREAM_HIGH and a chunk, the
 *    synthesis by one window, whatever the length;
 *  - a failure after the head (a deadline, memory) ends the text streams
 *    with an "error" line or event holding the problem, then the chunked
 *    body without its last chunk: the client sees it cut;
 *  - the stream is reference-counted: the response holds one reference
 *    (dropped when libmicrohttpd frees it: the answer sent or the client
 *    gone), a job in flight another.
 * One mutex per stream guards the bytes and the flags; the synthesis
 * state is touched by one job at a time (the flag `producing`). */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log.h"
#include "server_impl.h"

#define STREAM_LOW (64 * 1024)   /* queue the next job below this */
#define STREAM_HIGH (256 * 1024) /* a job stops making above this */

struct srv_stream {
    int job_kind; /* SRV_JOB_STREAM: a pool job as a reqctx is (server_impl.h) */
    pthread_mutex_t mu;
    atomic_int refs;
    shg_server *srv;
    struct MHD_Connection *conn;
    modelref *model;
    shg_synth_request req; /* the request's, moved here: labels, shapes, options, format */
    int job_timeout_ms;
    char reqid[SRV_REQID_MAX + 1]; /* the request's id, for the log lines of its jobs */
    shg_synth_stream *st; /* one job at a time */
    const srv_stream_source *src; /* a paced source (a live session) instead, or NULL */
    void *sess;
    double last_write;    /* when bytes were last made (a session's heartbeat) */
    long frame;           /* frames made */
    shg_dbuf out;         /* made, not yet handed to libmicrohttpd */
    size_t off;
    int producing, suspended, done, failed, closed;
};

static void stream_unref(srv_stream *s)
{
    if (atomic_fetch_sub(&s->refs, 1) != 1)
        return;
    if (s->src)
        s->src->release(s->sess);
    shg_synth_stream_free(s->st);
    shg_synth_request_clear(&s->req);
    srv_model_release(s->model);
    shg_dbuf_clear(&s->out);
    pthread_mutex_destroy(&s->mu);
    free(s);
}

srv_stream *srv_stream_new(reqctx *c)
{
    srv_stream *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->job_kind = SRV_JOB_STREAM;
    pthread_mutex_init(&s->mu, NULL);
    atomic_init(&s->refs, 1); /* the request's, until the response takes it */
    s->srv = c->srv;
    s->conn = c->conn;
    memcpy(s->reqid, c->reqid, sizeof s->reqid);
    s->model = c->model;
    atomic_fetch_add(&c->model->refs, 1);
    s->req = c->req; /* moved: the reqctx no longer frees it */
    s->req.opts.shapes = s->req.shapes;
    memset(&c->req, 0, sizeof c->req);
    s->job_timeout_ms = c->cfg->c.job_timeout_ms;
    shg_dbuf_init(&s->out, (size_t)STREAM_HIGH * 4);
    return s;
}

void srv_stream_drop(srv_stream *s)
{
    if (s)
        stream_unref(s);
}

/* Make chunks (no lock held while solving) until `high` bytes wait or
 * the stream ends; resume a suspended connection as bytes arrive.  The
 * caller holds a reference and has set producing. */
static double srv_fps(const srv_stream *s)
{
    return s->src ? s->src->fps(s->sess) : shg_synth_stream_plan(s->st)->fps;
}

static void make(srv_stream *s, size_t high, shg_dbuf *scratch)
{
    const shg_synth_result *plan = s->st ? shg_synth_stream_plan(s->st) : NULL;
    shg_dbuf_init(scratch, (size_t)STREAM_HIGH); /* a chunk's bytes, or its problem */
    for (;;) {
        pthread_mutex_lock(&s->mu);
        int stop = s->closed;
        pthread_mutex_unlock(&s->mu);
        if (stop)
            break;
        shg_err e;
        shg_err_clear(&e);
        const double *x;
        int got = 0, idle = 0;
        double deadline = shg_now() + s->job_timeout_ms / 1000.0;
        shg_status st;
        if (s->src) { /* paced: no more than the source's clock allows */
            if (s->src->due(s->sess) <= s->frame)
                break;
            st = s->src->next(s->sess, deadline, &x, &got, &idle, &e);
        } else {
            shg_synth_stream_deadline(s->st, deadline);
            st = shg_synth_stream_next(s->st, &x, &got, &e);
        }
        scratch->len = 0;
        scratch->status = SHG_OK;
        if (!st && idle) {
            break; /* a session with nothing to play: the ticker beats */
        } else if (!st) {
            shg_stream_frames(x, got, s->frame, srv_fps(s), s->req.format, s->req.precision,
                              s->req.out.hand, scratch);
            if (!got && plan)
                shg_stream_tail(plan, s->req.warnings, s->req.format, scratch);
        } else if (s->req.format != SHG_FMT_F32_STREAM) {
            /* the problem, as the stream's last line or event */
            shg_problem p;
            shg_problem_set(&p, st == SHG_ETIMEDOUT ? 503 : st == SHG_ENOMEM ? 503 : 422,
                            st == SHG_ETIMEDOUT ? "deadline-exceeded" : "stream-failed",
                            "The stream stopped", "",
                            "the stream stopped at frame %ld: %.400s", s->frame, e.msg);
            shg_dbuf_puts(scratch, s->req.format == SHG_FMT_SSE ? "event: error\ndata: {\"error\":"
                                                                 : "{\"error\":");
            shg_problem_write(&p, scratch);
            while (scratch->len && scratch->data[scratch->len - 1] == '\n')
                scratch->len--;
            shg_dbuf_puts(scratch, s->req.format == SHG_FMT_SSE ? "}\n\n" : "}\n");
            shg_log(4, "stream: stopped at frame %ld: %s", s->frame, e.msg);
        }
        pthread_mutex_lock(&s->mu);
        if (scratch->status || (scratch->len && shg_dbuf_add(&s->out, scratch->data, scratch->len)))
            st = st ? st : SHG_ENOMEM;
        s->frame += got;
        s->last_write = shg_now();
        if (st)
            s->failed = 1;
        else if (!got)
            s->done = 1;
        int full = s->out.len - s->off >= high;
        if (s->suspended && (s->out.len > s->off || s->done || s->failed)) {
            s->suspended = 0;
            MHD_resume_connection(s->conn);
        }
        int end = s->done || s->failed || full || s->closed;
        if (end)
            s->producing = 0;
        pthread_mutex_unlock(&s->mu);
        if (end)
            return;
    }
    pthread_mutex_lock(&s->mu);
    s->producing = 0;
    pthread_mutex_unlock(&s->mu);
}

static void make_and_clear(srv_stream *s, shg_dbuf *scratch)
{
    make(s, STREAM_HIGH, scratch);
    shg_dbuf_clear(scratch);
}

/* Queue the next job when little is left to send (s->mu held). */
static void kick(srv_stream *s)
{
    if (s->producing || s->done || s->failed || s->closed || s->out.len - s->off >= STREAM_LOW)
        return;
    if (s->src && (s->src->due(s->sess) <= s->frame || !s->src->wants(s->sess)))
        return; /* not yet: the ticker kicks it when the clock says, or labels arrive */
    s->producing = 1;
    atomic_fetch_add(&s->refs, 1);
    if (!shg_pool_submit(s->srv->pool, s, 0, shg_now() + s->job_timeout_ms / 1000.0)) {
        /* the queue is full or the server stops: the stream ends here */
        s->producing = 0;
        s->failed = 1;
        atomic_fetch_sub(&s->refs, 1); /* not the last: the caller holds one */
        shg_log(4, "stream: the work queue refused its next job at frame %ld", s->frame);
    }
}

static ssize_t reader(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)pos;
    srv_stream *s = cls;
    pthread_mutex_lock(&s->mu);
    ssize_t n;
    if (s->out.len > s->off) {
        size_t k = s->out.len - s->off < max ? s->out.len - s->off : max;
        memcpy(buf, s->out.data + s->off, k);
        s->off += k;
        if (s->off == s->out.len)
            s->off = s->out.len = 0;
        else if (s->off > STREAM_HIGH) { /* keep the buffer from creeping */
            memmove(s->out.data, s->out.data + s->off, s->out.len - s->off);
            s->out.len -= s->off;
            s->off = 0;
        }
        kick(s);
        n = (ssize_t)k;
    } else if (s->done) {
        n = MHD_CONTENT_READER_END_OF_STREAM;
    } else {
        kick(s);
        if (s->failed) {
            n = MHD_CONTENT_READER_END_WITH_ERROR;
        } else { /* a job is making the next bytes: it resumes us */
            s->suspended = 1;
            MHD_suspend_connection(s->conn);
            n = 0;
        }
    }
    pthread_mutex_unlock(&s->mu);
    return n;
}

static void reader_free(void *cls)
{
    srv_stream *s = cls;
    pthread_mutex_lock(&s->mu);
    s->closed = 1;
    pthread_mutex_unlock(&s->mu);
    if (s->src) /* the session is not read any more */
        s->src->detach(s->sess, s);
    stream_unref(s);
}

/* A job that cannot run (no worker context, its deadline passed in the
 * queue): the stream ends here, its reader resumed to see it. */
static void fail_job(srv_stream *s)
{
    pthread_mutex_lock(&s->mu);
    s->producing = 0;
    s->failed = 1;
    if (s->suspended) {
        s->suspended = 0;
        MHD_resume_connection(s->conn);
    }
    pthread_mutex_unlock(&s->mu);
}

void srv_stream_run(srv_stream *s, void *wctx)
{
    workerctx *w = wctx;
    shg_log_request(s->reqid);
    if (w)
        make_and_clear(s, &w->out);
    else
        fail_job(s);
    shg_log_request(NULL);
    stream_unref(s);
}

void srv_stream_expired(srv_stream *s)
{
    fail_job(s);
    shg_log_request(s->reqid);
    shg_log(4, "stream: its next job waited past job_timeout_ms at frame %ld", s->frame);
    shg_log_request(NULL);
    stream_unref(s);
}

/* The chunked response that reads s, with its type; a proxy (nginx)
 * passes it on unbuffered, nothing caches it. */
static struct MHD_Response *stream_response(srv_stream *s)
{
    struct MHD_Response *r =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 32 * 1024, reader, s, reader_free);
    if (!r)
        return NULL;
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, shg_format_mime(s->req.format));
    MHD_add_response_header(r, "X-Accel-Buffering", "no");
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    return r;
}

int srv_stream_first(reqctx *c, workerctx *w, shg_err *e)
{
    srv_stream *s = c->stream;
    shg_status st = shg_synth_stream_open(c->model->m, s->req.labels, s->req.n, &s->req.opts, 0,
                                          0, &s->st, e);
    if (st)
        return st;
    const shg_synth_result *plan = shg_synth_stream_plan(s->st);
    /* the first chunk now, so that the head and it leave together, and a
     * failure is still an answer of its own (a 4xx or 5xx) */
    shg_synth_stream_deadline(s->st, c->deadline);
    const double *x;
    int got = 0;
    st = shg_synth_stream_next(s->st, &x, &got, e);
    if (st)
        return st;
    shg_stream_head(plan, c->model->version, s->req.format, &s->out);
    shg_stream_frames(x, got, 0, plan->fps, s->req.format, s->req.precision, s->req.out.hand,
                      &s->out);
    s->frame = got;
    if (!got) {
        shg_stream_tail(plan, s->req.warnings, s->req.format, &s->out);
        s->done = 1;
    }
    if (s->out.status)
        return shg_errf(e, SHG_ENOMEM, "out of memory for the stream");
    (void)w;
    struct MHD_Response *r = stream_response(s);
    if (!r)
        return shg_errf(e, SHG_ENOMEM, "out of memory for the response");
    atomic_fetch_add(&s->refs, 1); /* the response's */
    srv_frame_headers(r, plan->nframes, plan->fps, SHG_NCHAN);
    c->resp = r;
    c->resp_status = 200;
    c->frames = plan->nframes;
    return SHG_OK;
}

/* ---- a paced stream (a live session, session.c) ---------------------------- */

srv_stream *srv_stream_paced(reqctx *c, const srv_stream_source *src, void *ctx,
                             shg_format format, int precision)
{
    srv_stream *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->job_kind = SRV_JOB_STREAM;
    pthread_mutex_init(&s->mu, NULL);
    atomic_init(&s->refs, 1); /* the response's, once it is made */
    s->srv = c->srv;
    s->conn = c->conn;
    memcpy(s->reqid, c->reqid, sizeof s->reqid);
    s->src = src;
    s->sess = ctx;
    s->req.format = format;
    s->req.precision = precision;
    s->req.out.hand = SHG_HAND_RIGHT;
    s->job_timeout_ms = c->cfg->c.job_timeout_ms;
    s->last_write = shg_now();
    shg_dbuf_init(&s->out, (size_t)STREAM_HIGH * 4);
    return s;
}

struct MHD_Response *srv_stream_response(srv_stream *s, const char *head, size_t len)
{
    shg_dbuf_add(&s->out, head, len);
    return stream_response(s);
}

void srv_stream_tick(srv_stream *s, double now, const char *beat, int end)
{
    pthread_mutex_lock(&s->mu);
    if (end && !s->done && !s->closed) {
        /* the session ends: what is made is sent, then its end */
        shg_dbuf_printf(&s->out, "%s{\"end\":true,\"frames\":%ld}\n%s",
                        s->req.format == SHG_FMT_SSE ? "event: end\ndata: " : "", s->frame,
                        s->req.format == SHG_FMT_SSE ? "\n" : "");
        s->done = 1;
    } else if (beat && !s->producing && now - s->last_write >= 1.0 && !s->done) {
        shg_dbuf_puts(&s->out, beat);
        s->last_write = now;
    }
    kick(s);
    if (s->suspended && (s->out.len > s->off || s->done || s->failed)) {
        s->suspended = 0;
        MHD_resume_connection(s->conn);
    }
    pthread_mutex_unlock(&s->mu);
}

long srv_stream_frames(srv_stream *s)
{
    pthread_mutex_lock(&s->mu);
    long f = s->frame;
    pthread_mutex_unlock(&s->mu);
    return f;
}

void srv_stream_hold(srv_stream *s)
{
    atomic_fetch_add(&s->refs, 1);
}
