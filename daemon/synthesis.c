/* synthesis.c - POST/GET /v1/synthesize: parse and validate on the I/O
 * thread (no disk there), answer from the cache or hand the job to the
 * worker pool (the connection is suspended first; the worker reads the
 * rig file a request names, synthesises, builds the response and resumes
 * it; the handler queues it). */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "log.h"
#include "paths.h"
#include "server_impl.h"

#include "metrics.h"

/* ---- synthesis on a worker --------------------------------------------- */

/* What a client can do about a request too costly for this server. */
#define SPLIT_ADVICE                                                                              \
    "send fewer or shorter labels, or split them into requests that continue each other "         \
    "(start_pose)"

void *srv_worker_init(int i)
{
    (void)i;
    workerctx *w = calloc(1, sizeof *w);
    if (!w || shg_synth_ws_new(&w->ws)) {
        free(w);
        return NULL;
    }
    return w;
}

void srv_worker_fini(void *p)
{
    workerctx *w = p;
    if (!w)
        return;
    shg_synth_ws_free(w->ws);
    free(w);
}

static void job_problem_at(reqctx *c, int status, const char *type, const char *title,
                           const char *pointer, const char *detail)
{
    shg_problem p;
    shg_problem_set(&p, status, type, title, pointer, "%s", detail);
    srv_note_problem(c, &p);
    c->resp = srv_problem_response(&p);
    c->resp_status = status;
    if (c->resp && status == 503) {
        char ra[16];
        snprintf(ra, sizeof ra, "%d", c->cfg->c.retry_after_s);
        MHD_add_response_header(c->resp, MHD_HTTP_HEADER_RETRY_AFTER, ra);
    }
}

static void job_problem(reqctx *c, int status, const char *type, const char *title,
                        const char *detail)
{
    job_problem_at(c, status, type, title, "", detail);
}

/* The request's rig, read from its file here on the worker (the I/O
 * thread does not touch the disk): 1, or 0 with the 422 built. */
static int load_rig(reqctx *c)
{
    if (!c->req.rig[0] && !c->req.bone_prefix[0] && !c->req.skeleton)
        return 1;
    shg_err e;
    shg_err_clear(&e);
    const char *skel = c->req.skeleton;
    switch (shg_paths_output_rig(c->req.rig[0] ? c->req.rig : NULL,
                                 c->req.format == SHG_FMT_VRMA, c->req.bone_prefix, skel,
                                 skel ? strlen(skel) : 0, c->req.out.hand, c->req.both, &c->rig,
                                 &e)) {
    case SHG_RIG_OK:
        c->req.out.rig = &c->rig;
        return 1;
    case SHG_RIG_BAD_NAME:
        job_problem_at(c, 422, "unknown-rig", "Unknown rig", "/rig", e.msg);
        return 0;
    case SHG_RIG_BAD_AXES:
        job_problem_at(c, 422, "invalid-field", "A field has the wrong type or value", "/rig",
                       e.msg);
        return 0;
    case SHG_RIG_BAD_PREFIX:
        job_problem_at(c, 422, "invalid-field", "A field has the wrong type or value",
                       "/bone_prefix", e.msg);
        return 0;
    case SHG_RIG_BAD_SKELETON:
        job_problem_at(c, 422, "invalid-skeleton", "The skeleton cannot be used", "/skeleton",
                       e.msg);
        return 0;
    }
    return 0;
}

static void waited_too_long(reqctx *c)
{
    job_problem(c, 503, "timeout", "The request waited too long",
                "the request waited longer than the server's job_timeout_ms for a worker; "
                "retry later");
}

void srv_job_expired(void *job)
{
    if (*(int *)job == SRV_JOB_STREAM) {
        srv_stream_expired(job);
        return;
    }
    reqctx *c = job;
    shg_metrics_queue_wait(shg_now() - c->queued_at);
    waited_too_long(c);
    MHD_resume_connection(c->conn);
}

void srv_run_job(void *job, void *wctx)
{
    if (*(int *)job == SRV_JOB_STREAM) { /* a streamed answer's next chunks */
        srv_stream_run(job, wctx);
        return;
    }
    reqctx *c = job;
    workerctx *w = wctx;
    shg_log_request(c->reqid);
    shg_metrics_queue_wait(shg_now() - c->queued_at);
    if (!w) {
        job_problem(c, 503, "overloaded", "The server is busy", "worker unavailable; retry");
    } else if (shg_now() > c->deadline) {
        waited_too_long(c);
    } else if (c->work) {
        c->deferred = 1;
        c->work(c);
        c->deferred = 0;
    } else if (c->stream || load_rig(c)) {
        shg_err e;
        shg_err_clear(&e);
        shg_synth_result *r = NULL, *rl = NULL;
        shg_status st =
            c->stream ? (shg_status)srv_stream_first(c, w, &e)
                      : shg_synthesize(c->model->m, c->req.labels, c->req.n, &c->req.opts, w->ws,
                                       &r, &e);
        if (!st && c->req.both) { /* the left hand's labels, its start pose */
            shg_synth_opts lo;
            shg_request_left_opts(&c->req, &c->req.opts, &lo);
            st = shg_synthesize(c->model->m, c->req.left, c->req.nleft, &lo, w->ws, &rl, &e);
        }
        if (st == SHG_ETIMEDOUT) {
            char d[512];
            snprintf(d, sizeof d,
                     "the synthesis ran past the server's job_timeout_ms (%d ms from the "
                     "request's arrival) and was stopped: on this model it costs more than its "
                     "estimate (%.0f frame-equivalents); " SPLIT_ADVICE,
                     c->cfg->c.job_timeout_ms, c->cost);
            job_problem(c, 503, "deadline-exceeded", "The synthesis ran past its deadline", d);
            shg_metrics_past_deadline();
        } else if (st == SHG_ENOTFOUND)
            job_problem(c, 422, "unknown-label", "Unknown label", e.msg);
        else if (st == SHG_ELIMIT)
            job_problem(c, 413, "too-many-frames", "The result would be too long", e.msg);
        else if (st == SHG_ENOMEM)
            job_problem(c, 503, "overloaded", "The server is out of memory", "retry later");
        else if (st)
            job_problem(c, 422, "invalid-request", "The request cannot be synthesised", e.msg);
        else if (c->stream) {
            /* srv_stream_first built the response */
        } else {
            shg_dbuf_init(&w->out, (size_t)2 << 30);
            if (rl ? shg_result_write_both_ex(r, rl, c->model->version, c->req.format,
                                              c->req.precision, &c->req.out, &w->out)
                   : shg_result_write_ex(r, c->model->version, c->req.format, c->req.precision,
                                         &c->req.out, &w->out)) {
                shg_dbuf_clear(&w->out);
                job_problem(c, 503, "overloaded", "The response cannot be built",
                            "the response is too large or memory ran out");
            } else if (!srv_hold_answer(c, w->out.len)) {
                shg_dbuf_clear(&w->out);
                job_problem(c, 503, "overloaded", "The server holds too many unread answers",
                            SRV_ANSWERS_FULL "; retry later");
            } else {
                size_t len;
                char *data = shg_dbuf_take(&w->out, &len);
                c->resp = srv_blob_response(data, len, &c->blob);
                c->resp_len = len;
                if (c->resp) {
                    MHD_add_response_header(c->resp, MHD_HTTP_HEADER_CONTENT_TYPE,
                                            shg_format_mime(c->req.format));
                    int rows = rl && rl->nframes > r->nframes ? rl->nframes : r->nframes;
                    srv_frame_headers(c->resp, rows, r->fps, rl ? 2 * SHG_NCHAN : SHG_NCHAN);
                    c->resp_status = 200;
                    c->frames = r->nframes;
                }
            }
        }
        shg_synth_result_free(r);
        shg_synth_result_free(rl);
    }
    shg_log_request(NULL); /* c may be freed once resumed */
    MHD_resume_connection(c->conn);
}

/* a request's labels in its cache key: names, lengths and times */
static void key_labels(shg_dbuf *k, const shg_synth_label *l, int n)
{
    for (int i = 0; i < n; i++) {
        shg_dbuf_printf(k, "%s:%.17g", l[i].label, l[i].seconds);
        if (l[i].times)
            shg_dbuf_printf(k, "@%u,%.17g,%.17g,%.17g", l[i].times, l[i].start, l[i].end,
                            l[i].stroke);
        shg_dbuf_add(k, " ", 1);
    }
}

static void make_cache_key(reqctx *c)
{
    c->cache_key[0] = '\0';
    /* a continuation: its start pose is the client's own; a skeleton: the
     * client's own rig */
    if (c->req.opts.has_start_pose || c->req.left_pose || c->req.skeleton)
        return;
    shg_dbuf k;
    shg_dbuf_init(&k, sizeof c->cache_key - 1);
    shg_dbuf_printf(&k, "%s|%d|%d|%.17g|%d|%.17g|%.17g|%llu|%d|%s|%d|%.17g|%d|",
                    c->model->version, (int)c->req.format, c->req.precision, c->req.opts.speed,
                    c->req.opts.gv, c->req.opts.gv_weight, c->req.opts.variation,
                    (unsigned long long)c->req.opts.seed, c->req.opts.hold_edges, c->req.rig,
                    c->req.out.hand, c->req.out.bvh_scale, c->req.opts.hold_gaps);
    shg_dbuf_printf(&k, "%zu:%s|", strlen(c->req.bone_prefix), c->req.bone_prefix);
    key_labels(&k, c->req.labels, c->req.n);
    /* the request's own shapes: a name means what the request says */
    for (int i = 0; c->req.shapes && i < c->req.shapes->n; i++) {
        const shg_shape *sh = &c->req.shapes->v[i];
        shg_dbuf_printf(&k, "|%s=%s", sh->name, sh->code);
        if (sh->has_abduction)
            shg_dbuf_printf(&k, ":%.17g,%.17g,%.17g,%.17g", sh->abduction[0], sh->abduction[1],
                            sh->abduction[2], sh->abduction[3]);
    }
    if (c->req.both) {
        shg_dbuf_puts(&k, "|left ");
        key_labels(&k, c->req.left, c->req.nleft);
    }
    c->cache_key[0] = '\0';
    if (!k.status && k.len < sizeof c->cache_key)
        memcpy(c->cache_key, k.data, k.len + 1);
    shg_dbuf_clear(&k);
}

enum MHD_Result srv_route_synth(reqctx *c)
{
    const char *ctype = MHD_lookup_connection_value(c->conn, MHD_HEADER_KIND, "Content-Type");
    const char *accept = MHD_lookup_connection_value(c->conn, MHD_HEADER_KIND, "Accept");
    shg_server *s = c->srv;
    if (!c->model) {
        shg_problem p;
        shg_problem_set(&p, 503, "no-model", "No model is loaded", "",
                        "the server has no model to synthesise with; train one or fix the "
                        "'model' key and reload");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    const shg_config *cfg = &c->cfg->c;
    shg_request_limits lim = {cfg->max_labels, cfg->max_label_seconds, cfg->max_frames,
                              cfg->precision};
    shg_problem p;
    int rc;
    if (!strcmp(c->method, "GET") || !strcmp(c->method, "HEAD")) {
        struct MHD_Connection *k = c->conn;
        rc = shg_request_parse_query(
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "labels"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "speed"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "gv"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "format"),
            MHD_lookup_connection_value(k, MHD_GET_ARGUMENT_KIND, "precision"), accept, &lim,
            c->model->m, &c->req, &p);
    } else {
        rc = shg_request_parse_synth(c->body.data ? c->body.data : "", c->body.len, ctype, accept,
                                     &lim, c->model->m, &c->req, &p);
    }
    if (rc)
        return srv_respond_problem(c, &p, NULL, NULL);
    c->req.out.warnings = c->req.warnings;
    /* a rig is read from its file by the worker (load_rig): a cached
     * answer needs none */
    make_cache_key(c);
    int frames = 0;
    struct MHD_Response *hit;
    if (!c->cors[0] && c->cache_key[0] && (hit = srv_cache_get(&s->cache, c->cache_key, &frames))) {
        shg_metrics_cache(1);
        c->status = 200;
        c->frames = frames;
        srv_common_headers(c, hit);
        enum MHD_Result res = MHD_queue_response(c->conn, MHD_HTTP_OK, hit);
        MHD_destroy_response(hit);
        return res;
    }
    if (s->cache.cap > 0)
        shg_metrics_cache(0);
    /* what it costs, before it runs (docs/daemon.md "What a request costs") */
    long nframes = 0;
    c->cost = shg_request_cost(&c->req, c->model->m, &nframes);
    if (c->cost > cfg->max_request_cost) {
        shg_problem_set(&p, 413, "too-costly", "The request would cost too much", "",
                        "the request would cost %.0f frame-equivalents (%ld frames; GV, "
                        "variation, glb and both hands cost more a frame), over the server's "
                        "max_request_cost of %d; " SPLIT_ADVICE,
                        c->cost, nframes, cfg->max_request_cost);
        shg_problem_ext(&p, "\"cost\":%.0f,\"limit\":%d,\"frames\":%ld", c->cost,
                        cfg->max_request_cost, nframes);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    /* answers built but not yet read fill their budget: none more now */
    if (srv_answers_full(c))
        return srv_overloaded(c, SRV_ANSWERS_FULL);
    c->deadline = c->t0 + cfg->job_timeout_ms / 1000.0;
    c->req.opts.deadline = c->deadline;
    if (shg_format_streams(c->req.format)) {
        /* a streamed answer: its jobs make it a few chunks at a time (stream.c);
         * the bytes it holds at most count against max_answer_bytes */
        if (!srv_hold_answer(c, 2 * 256 * 1024))
            return srv_overloaded(c, SRV_ANSWERS_FULL);
        c->cache_key[0] = '\0';
        c->stream = srv_stream_new(c);
        if (!c->stream)
            return srv_overloaded(c, "out of memory");
    }
    /* the heavy lane: a tenth of the limit or more (pool.h) */
    return srv_submit(c, c->cost * 10 >= cfg->max_request_cost);
}

enum MHD_Result srv_submit(reqctx *c, int heavy)
{
    c->suspended = 1;
    c->queued_at = shg_now();
    MHD_suspend_connection(c->conn);
    if (!shg_pool_submit(c->srv->pool, c, heavy, c->deadline)) {
        MHD_resume_connection(c->conn);
        c->suspended = 0;
        return srv_overloaded(c, "the work queue is full");
    }
    return MHD_YES;
}

/* ---- the workers' health (server.h) ------------------------------------ */

double shg_server_stalled(shg_server *s)
{
    shg_pool_stats ps;
    shg_pool_stats_get(s->pool, &ps);
    if (ps.oldest_start <= 0)
        return 0;
    pthread_mutex_lock(&s->mu);
    double limit = s->cfg->c.job_timeout_ms / 1000.0 + SHG_STALL_GRACE_S;
    pthread_mutex_unlock(&s->mu);
    double past = shg_now() - ps.oldest_start - limit;
    return past > 0 ? past : 0;
}
