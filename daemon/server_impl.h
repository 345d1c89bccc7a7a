/*
 * server_impl.h - what the files of the server share; nothing outside
 * daemon/server*.c, http.c, cache.c, holder.c, routes.c, synthesis.c,
 * stream.c, session.c and training.c includes it (the rest of the daemon sees
 * server.h).
 *
 *   server.c     libmicrohttpd: start, stop, reload, the request handler
 *   http.c       answers (problem+json, CORS), token, body budget, deadlines, log
 *   routes.c     the route table; viewer, health, metrics, model, rollback, recordings
 *   synthesis.c  /v1/synthesize and the worker pool's job
 *   stream.c     streamed answers (ndjson, sse, f32-stream)
 *   session.c    live sessions: a stream played on the clock, labels appended
 *   training.c   /v1/train: the training thread and its jobs
 *   cluster.c    a shared store's agent: model swaps, job claims, heartbeats
 *   holder.c     the served model and configuration snapshots
 *   cache.c      the response cache
 *
 * LOCKS (never two at once): shg_server.mu (model, cfg, last_error, the
 * token limiter), cache.mu, conn_mu (connection deadlines), train_mu
 * (jobs), and the store's own.  Everything else a request touches is its
 * own reqctx or an immutable snapshot it holds a reference to.
 */
#ifndef SHG_SERVER_IMPL_H
#define SHG_SERVER_IMPL_H

#include <microhttpd.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <time.h>

#include "config.h"
#include "dbuf.h"
#include "model.h"
#include "pool.h"
#include "request.h"
#include "server.h"
#include "store.h"
#include "synth.h"

/* ---- reference-counted holders ----------------------------------------- */

typedef struct {
    atomic_int refs;
    shg_model *m;
    char version[17];
    char path[SHG_CFG_STR_MAX];
    double load_seconds, loaded_unix;
    char *info; /* the body of GET /v1/model (without the live fields) */
} modelref;

/* The configuration and the token read from its token_file: one immutable
 * snapshot, so that a request checks the token of the configuration it
 * started with (a reload builds a new one; nothing is written in place). */
typedef struct {
    atomic_int refs;
    shg_config c;
    char token[512];
    size_t token_len;
    int token_set;
} cfgref;

/* ---- the response cache ------------------------------------------------ */

/* A response body shared by the responses made from it (a cached answer
 * is sent to each client as its own response, with its own X-Request-Id,
 * over the same bytes); freed with its last response. */
typedef struct srv_blob {
    atomic_int refs;
    size_t len;
    char *data;
} srv_blob;

typedef struct centry {
    char *key;
    uint64_t hash;
    struct MHD_Response *resp; /* the first answer: its headers are every hit's */
    srv_blob *blob;            /* resp's body */
    int frames;
    size_t bytes;
    struct centry *prev, *next; /* LRU list, most recent first */
} centry;

/* Bounded twice: entries (cache_entries) and bytes (cache_bytes), so that
 * distinct large requests cannot grow the daemon without limit. */
typedef struct {
    pthread_mutex_t mu;
    int cap, n;
    size_t cap_bytes, bytes;
    centry *head, *tail;
} cache;

/* Every open connection, so that a request whose head and body are not in
 * after request_timeout_s can be cut, however steadily it trickles (the
 * idle timeout of libmicrohttpd is reset by every byte).  shg_server_sweep
 * shuts the socket down (never closes it: libmicrohttpd owns the fd and
 * cleans up when it sees the end). */
enum { TRACK_RECEIVING, TRACK_WORKING, TRACK_SENDING };
/* An answer whose client acknowledges fewer bytes than this within
 * request_timeout_s, while the socket holds bytes it has not, is cut (a
 * slow reader holding it in memory). */
#define SHG_SEND_PROGRESS 65536
typedef struct conn_track {
    int fd;
    int state;    /* TRACK_*: a request arriving, being worked on (not cut), its answer sent */
    double since; /* receiving: the request started (about) then; sending: the last progress */
    uint64_t acked; /* sending: the socket's bytes acknowledged by the client at `since` */
    struct conn_track *prev, *next;
} conn_track;

/* ---- the server -------------------------------------------------------- */

/* A limit of events per wall-clock second (http.c's per_second_take). */
typedef struct {
    time_t window; /* the second counted */
    int count;
    unsigned long long refused; /* since the last event let through */
} srv_per_second;

struct shg_server {
    struct MHD_Daemon *mhd;
    shg_pool *pool;
    int workers;
    int port;
    pthread_mutex_t mu; /* guards model, cfg, last_error */
    modelref *model;
    cfgref *cfg;
    char last_error[512];
    unsigned long long reloads_failed;
    pthread_mutex_t conn_mu; /* guards conns */
    conn_track *conns;
    /* guarded by mu: the wrong-token limiter (auth_failures_per_s) and the
     * client-error log limiter (log_client_errors_per_s) */
    srv_per_second auth_limit, log4xx_limit;
    /* request ids made here: a per-process random key and a counter */
    uint64_t reqid_key;
    atomic_ullong reqid_seq;
    atomic_int in_flight;
    atomic_size_t buffered; /* body bytes held by all requests (max_buffered_bytes) */
    atomic_size_t answers;  /* bytes of answers built in memory, not yet sent (max_answer_bytes) */
    atomic_int stopping;
    cache cache;
    shg_store *store;
    /* training: one job at a time, the last few kept for GET /v1/train/{id} */
    pthread_mutex_t train_mu;
    struct train_job *jobs[8];
    int njobs;
    struct train_job *active;
    pthread_t train_thread;
    int train_thread_live;
    atomic_int train_cancel;
    /* a shared store (cluster.c): this replica's name in it (X-Replica, job
     * owner) and the agent thread that follows the store */
    char owner[128];
    pthread_t agent_thread;
    int agent_live;
    /* live sessions (session.c): the table and its ticker thread */
    pthread_mutex_t sess_mu;
    struct srv_session **sessions;
    int nsessions;
    atomic_int sess_stop;
    pthread_t sess_thread;
    int sess_live;
};

/* The longest X-Request-Id taken from a client (longer ones are replaced). */
#define SRV_REQID_MAX 128

typedef struct train_job {
    char id[40];
    char state[12]; /* queued, running, succeeded, failed */
    char stage[16];
    int iter;
    double ll_per_frame;
    double progress;
    char version[17];
    char error[512];
    double created, started, finished;
    double run_t0; /* shg_now() when it began running (shigusa_training_duration_seconds) */
    /* options */
    char (*ids)[SHG_REQ_ID_MAX];
    int nids;  /* requested (0: all), each once */
    int nused; /* loaded */
    char questions[SHG_CFG_STR_MAX];
    double mdl;
    int keep_penetration; /* shg_train_opts'; the recordings are cleaned otherwise */
    shg_server *srv;
    int shared;      /* a job of the shared store, leased to srv->owner */
    char owner[128]; /* the replica running a shared job ("" when none) */
    atomic_int lost; /* its lease went to another replica: stop, change nothing */
    char reqid[SRV_REQID_MAX + 1]; /* the request that started it here ("" for none) */
} train_job;

typedef struct reqctx reqctx;


/* One row per route (routes.c): everything about it that routing, 404,
 * 405 and Allow, the token check, the CORS preflight, the metrics label and
 * the dispatch need.  Adding a route is a row and a handler. */
typedef struct {
    const char *path; /* exact, or the collection of PATH/{id} when items */
    int items;
    const char *label;   /* the metrics label (rows of one resource share it) */
    const char *methods; /* as in Allow: "GET, HEAD, POST, OPTIONS" */
    const char *token;   /* the methods that change state and need the token */
    const char *reads;   /* the methods that read private data: they need the token when one
                          * is configured, unless public_recordings */
    const char *upload;  /* the methods whose body is a recording (max_upload_bytes) */
    enum MHD_Result (*fn)(reqctx *c);
    const char *action; /* with items: PATH/{id}/ACTION (NULL: PATH/{id}) */
} srv_route;

/* A pool job is a reqctx (a request's own job) or a srv_stream (the next
 * chunks of a streamed answer, stream.c): both begin with their kind. */
enum { SRV_JOB_REQUEST = 0, SRV_JOB_STREAM };
typedef struct srv_stream srv_stream;

struct reqctx {
    int job_kind;        /* SRV_JOB_REQUEST (calloc) */
    const srv_route *rt; /* NULL: no such resource */
    shg_server *srv;
    struct MHD_Connection *conn;
    int route;
    int is_item;           /* /v1/recordings/{id}, /v1/train/{id} */
    char item[64];
    char method[16];
    char path[128];
    char reqid[SRV_REQID_MAX + 1]; /* X-Request-Id: the client's, or made (srv_request_id) */
    char reason[700];              /* a problem answer's type and detail, for its log line */
    double t0;
    double queued_at; /* when it went to the pool (shigusa_queue_wait_seconds) */
    shg_dbuf body;
    int too_large;
    int status;
    int frames;
    int suspended;
    struct MHD_Response *resp; /* built by a worker, queued by the handler */
    srv_blob *blob;            /* resp's body when it may be cached, or NULL */
    /* work other than a synthesis for a worker (an upload's parse and
     * store), run with deferred set: the srv_respond* functions then keep
     * their answer in resp instead of queueing it */
    void (*work)(reqctx *c);
    int deferred;
    int resp_status;
    size_t resp_len;
    modelref *model;
    cfgref *cfg;
    shg_synth_request req;
    char cache_key[512];
    shg_rig rig; /* the request's rig, loaded when it names one */
    double deadline;
    double cost;    /* frame-equivalents (shg_request_cost), when it went to a worker */
    char cors[256]; /* Access-Control-Allow-Origin value, or "" */
    /* a request refused before its body arrived (401, 403): the answer is
     * sent once the body has been read and thrown away, so that the client,
     * still sending, does not meet a closed connection instead of it */
    int upload; /* the body is a recording: max_upload_bytes, not max_body_bytes */
    int rejected;
    size_t discarded;
    size_t reserved; /* body bytes counted in srv->buffered */
    size_t answer_held; /* answer bytes counted in srv->answers */
    shg_problem reject;
    const char *reject_hname, *reject_hval;
    srv_stream *stream; /* a streamed answer's (stream.c), or NULL */
};

typedef struct {
    shg_synth_ws *ws;
    shg_dbuf out;
} workerctx;

/* ---- shared functions (each file's own comments say more) ---- */

/* cache.c */
struct MHD_Response *srv_blob_response(char *data, size_t len, srv_blob **blob);
struct MHD_Response *srv_cache_get(cache *c, const char *key, int *frames);
int srv_cache_put(cache *c, const char *key, struct MHD_Response *resp, srv_blob *blob, int frames,
                  size_t bytes);
void srv_cache_clear(cache *c);

/* holder.c */
void srv_model_release(modelref *r);
void srv_cfg_release(cfgref *r);
modelref *srv_take_model(shg_server *s);
cfgref *srv_take_cfg(shg_server *s);
shg_status srv_load_model(const char *path, modelref **out, shg_err *err);
void srv_swap_model(shg_server *s, modelref *nm);
void srv_swap_model_for(reqctx *c, modelref *nm);
shg_status srv_model_source(shg_server *s, const shg_config *cfg, char *path, size_t cap, shg_err *err);
shg_status srv_read_token(const shg_config *cfg, char *tok, size_t cap, size_t *len, int *set, shg_err *err);

/* http.c */
int srv_token_ok(const cfgref *cf, const char *auth);
int srv_auth_failure_allowed(shg_server *s, int per_s);
void srv_cors_check(reqctx *c, const char *origin);
void srv_common_headers(reqctx *c, struct MHD_Response *r);
void srv_request_id(reqctx *c, const char *given);
void srv_note_problem(reqctx *c, const shg_problem *p);
int srv_client_error_loggable(shg_server *s, int per_s, unsigned long long *suppressed);
enum MHD_Result srv_respond(reqctx *c, int status, const char *ctype, void *data, size_t len, int must_free, const char *hname, const char *hval);
enum MHD_Result srv_respond_fd(reqctx *c, int status, const char *ctype, int fd, uint64_t size, const char *hname, const char *hval);
enum MHD_Result srv_respond_text(reqctx *c, int status, const char *ctype, const char *text);
struct MHD_Response *srv_problem_response(const shg_problem *p);
enum MHD_Result srv_respond_problem(reqctx *c, const shg_problem *p, const char *hname, const char *hval);
/* a problem of no field: status, type, title and the detail as it is */
enum MHD_Result srv_respond_detail(reqctx *c, int status, const char *type, const char *title,
                                   const char *detail);
enum MHD_Result srv_overloaded(reqctx *c, const char *why);
enum MHD_Result srv_insufficient_storage(reqctx *c, const char *what);
/* A store's write failed with st: 507 for a full disk, 500 for a write the
 * file system refuses (read-only, no permission), else 503 (retry). */
enum MHD_Result srv_store_failed(reqctx *c, shg_status st, const char *what);
enum MHD_Result srv_respond_json(reqctx *c, int status, shg_dbuf *b, const char *hname, const char *hval);
int srv_reserve_body(reqctx *c, size_t n);
enum MHD_Result srv_respond_too_large(reqctx *c);
void srv_notify_connection(void *cls, struct MHD_Connection *conn, void **socket_context, enum MHD_ConnectionNotificationCode code);
/* The connection's request moves to state (TRACK_*): receiving starts its
 * deadline, sending the watch on its client's reading. */
void srv_track_mark(shg_server *s, struct MHD_Connection *conn, int state);
/* Count n bytes of an answer built in memory against max_answer_bytes
 * (released when the request completes): 1, or 0 when over (nothing
 * counted).  srv_answers_full: is the budget spent already? */
int srv_hold_answer(reqctx *c, size_t n);
int srv_answers_full(reqctx *c);
/* Why a request is refused when srv_hold_answer or srv_answers_full says no. */
#define SRV_ANSWERS_FULL                                                                          \
    "the answers built for other clients and not yet read by them fill the server's "             \
    "max_answer_bytes"
/* Cut the connections past request_timeout_s (shg_server_sweep); how many. */
int srv_sweep_connections(shg_server *s);

/* routes.c */
/* The route of url (item receives the {id} of PATH/{id}), or NULL. */
const srv_route *srv_route_find(const char *url, char item[64]);
/* The metrics labels of the table, in order, each once (*n of them), and
 * the label index of route r (requests of no route: *n). */
const char *const *srv_route_labels(int *n);
int srv_route_label_index(const srv_route *r);
/* The metrics label of a label index ("other" past the last). */
const char *srv_route_label(int index);
/* Is method one of list ("GET, HEAD, POST")? */
int srv_method_in(const char *list, const char *method);

/* recordings.c: /v1/recordings and /v1/recordings/{id} */
enum MHD_Result srv_route_recordings(reqctx *c);
enum MHD_Result srv_route_rollback(reqctx *c);
/* models.c */
enum MHD_Result srv_route_models(reqctx *c);

/* synthesis.c */
void *srv_worker_init(int i);
void srv_worker_fini(void *p);
void srv_run_job(void *job, void *wctx);

/* stream.c: a streamed answer.  srv_stream_new moves c->req into it (the
 * reqctx holds one reference, srv_stream_drop releases it); the request's
 * job calls srv_stream_first (the stream opened, its head and first chunk,
 * c->resp built; a failure is the request's own answer); the pool runs
 * the next chunks' jobs (srv_stream_run) or expires them. */
srv_stream *srv_stream_new(reqctx *c);
void srv_stream_drop(srv_stream *s);
int srv_stream_first(reqctx *c, workerctx *w, shg_err *e);
void srv_stream_run(srv_stream *s, void *wctx);
void srv_stream_expired(srv_stream *s);
/* A stream whose frames come from elsewhere (a live session, session.c),
 * paced: due() frames may be made by now, wants() says there is anything
 * to make, next() makes a chunk (*idle: nothing now), fps(), detach() when
 * the reader goes, release() with the stream. */
typedef struct {
    long (*due)(void *src);
    int (*wants)(void *src);
    shg_status (*next)(void *src, double deadline, const double **x, int *got, int *idle,
                       shg_err *e);
    double (*fps)(const void *src);
    void (*detach)(void *src, srv_stream *s);
    void (*release)(void *src);
} srv_stream_source;

/* a paced stream (stream.c): made for reqctx c from src (a reference to
 * it is the stream's), its response with the head bytes, the ticker's
 * beat or end, the frames it made */
srv_stream *srv_stream_paced(reqctx *c, const srv_stream_source *src, void *ctx,
                             shg_format format, int precision);
struct MHD_Response *srv_stream_response(srv_stream *s, const char *head, size_t len);
void srv_stream_tick(srv_stream *s, double now, const char *beat, int end);
long srv_stream_frames(srv_stream *s);
void srv_stream_hold(srv_stream *s);

/* session.c: live sessions.  The ticker thread starts with the server
 * and stops (ending every session) before the pool drains. */
int srv_sessions_start(shg_server *s);
void srv_sessions_stop(shg_server *s);
int srv_sessions_count(shg_server *s);
enum MHD_Result srv_route_sessions(reqctx *c);

/* X-Frames, X-Frame-Rate and X-Channels on a synthesis answer (http.c):
 * the rows, their rate, the angles a row (90 with both hands) */
void srv_frame_headers(struct MHD_Response *r, int frames, double fps, int channels);
/* A job still queued at its deadline (shg_pool_expire): answer 503. */
void srv_job_expired(void *job);
/* Hand c to the worker pool (c->deadline set; heavy: the heavy lane),
 * its connection suspended until the worker has built the answer; the
 * 503 when the queue is full. */
enum MHD_Result srv_submit(reqctx *c, int heavy);
enum MHD_Result srv_route_synth(reqctx *c);

/* training.c */
void srv_job_free(train_job *j);
enum MHD_Result srv_route_train(reqctx *c);
/* Run the job claimed from the shared store on the training thread (the
 * agent calls it when no job runs here): 1 when it started, else 0. */
int srv_train_claimed(shg_server *s, const shg_store_job *sj);
/* The running shared job's progress, for its heartbeat; 0 when none. */
int srv_train_active(shg_server *s, shg_store_job *out);
/* The heartbeat found job id's lease lost: stop it, change nothing. */
void srv_train_lost(shg_server *s, const char *id);

/* cluster.c */
void srv_cluster_start(shg_server *s);
void srv_cluster_stop(shg_server *s);

#endif
