/* metrics.c - Prometheus counters and histogram of the daemon. */
#include "metrics.h"

#include <pthread.h>
#include <stdio.h>
#include <string.h>

static const char *route_names[SHG_METRICS_MAX_ROUTES + 1] = {"other"};
static int nroutes; /* registered labels; index nroutes is "other" */

static const double buckets[] = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                 0.05,   0.1,   0.25,   0.5,   1,    2.5};
#define NB ((int)(sizeof buckets / sizeof buckets[0]))

/* a training takes seconds to hours */
static const double train_buckets[] = {1, 5, 10, 30, 60, 120, 300, 600, 1800, 3600, 7200};
#define NTB ((int)(sizeof train_buckets / sizeof train_buckets[0]))
_Static_assert(sizeof train_buckets <= sizeof buckets, "a hist holds the training buckets too");

typedef struct {
    unsigned long long b[NB + 1];
    double sum;
    unsigned long long n;
} hist;

static void hist_add(hist *h, const double *edges, int nb, double v)
{
    int b = 0;
    while (b < nb && v > edges[b])
        b++;
    h->b[b]++;
    h->sum += v;
    h->n++;
}

/* One histogram's series: NAME_bucket{LABELS,le=...}, _sum, _count. */
static void hist_write(shg_dbuf *o, const char *name, const char *labels, const hist *h,
                       const double *edges, int nb)
{
    unsigned long long cum = 0;
    const char *sep = labels[0] ? "," : "";
    for (int b = 0; b < nb; b++) {
        cum += h->b[b];
        shg_dbuf_printf(o, "%s_bucket{%s%sle=\"%g\"} %llu\n", name, labels, sep, edges[b], cum);
    }
    cum += h->b[nb];
    const char *open = labels[0] ? "{" : "", *close = labels[0] ? "}" : "";
    shg_dbuf_printf(o,
                    "%s_bucket{%s%sle=\"+Inf\"} %llu\n%s_sum%s%s%s %.6f\n%s_count%s%s%s %llu\n",
                    name, labels, sep, cum, name, open, labels, close, h->sum, name, open, labels,
                    close, h->n);
}

static struct {
    pthread_mutex_t mu;
    unsigned long long count[SHG_METRICS_MAX_ROUTES + 1][600];
    hist duration[SHG_METRICS_MAX_ROUTES + 1]; /* by route */
    hist queue_wait;
    hist training;
    unsigned long long frames;
    unsigned long long cache_hit, cache_miss, timeouts, send_timeouts, past_deadline;
    unsigned long long log_suppressed;
    unsigned long long train_ok, train_failed;
    double train_last_success; /* Unix seconds, 0: never */
} M = {.mu = PTHREAD_MUTEX_INITIALIZER};

void shg_metrics_init(const char *const *labels, int n)
{
    pthread_mutex_lock(&M.mu);
    nroutes = n < SHG_METRICS_MAX_ROUTES ? n : SHG_METRICS_MAX_ROUTES;
    for (int i = 0; i < nroutes; i++)
        route_names[i] = labels[i];
    route_names[nroutes] = "other";
    memset(M.count, 0, sizeof M.count);
    memset(M.duration, 0, sizeof M.duration);
    memset(&M.queue_wait, 0, sizeof M.queue_wait);
    memset(&M.training, 0, sizeof M.training);
    M.frames = M.cache_hit = M.cache_miss = M.timeouts = M.send_timeouts = M.past_deadline = 0;
    M.log_suppressed = M.train_ok = M.train_failed = 0;
    M.train_last_success = 0;
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_request(int route, int status, double seconds, int frames)
{
    if (route < 0 || route > nroutes)
        route = nroutes;
    if (status < 100 || status >= 600)
        status = 500;
    pthread_mutex_lock(&M.mu);
    M.count[route][status]++;
    hist_add(&M.duration[route], buckets, NB, seconds);
    if (frames > 0)
        M.frames += (unsigned long long)frames;
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_queue_wait(double seconds)
{
    pthread_mutex_lock(&M.mu);
    hist_add(&M.queue_wait, buckets, NB, seconds);
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_training(int ok, double seconds, double finished_unix)
{
    pthread_mutex_lock(&M.mu);
    if (seconds >= 0)
        hist_add(&M.training, train_buckets, NTB, seconds);
    if (ok) {
        M.train_ok++;
        M.train_last_success = finished_unix;
    } else {
        M.train_failed++;
    }
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_log_suppressed(void)
{
    pthread_mutex_lock(&M.mu);
    M.log_suppressed++;
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_cache(int hit)
{
    pthread_mutex_lock(&M.mu);
    if (hit)
        M.cache_hit++;
    else
        M.cache_miss++;
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_timeouts(int receiving, int sending)
{
    pthread_mutex_lock(&M.mu);
    M.timeouts += (unsigned long long)receiving;
    M.send_timeouts += (unsigned long long)sending;
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_past_deadline(void)
{
    pthread_mutex_lock(&M.mu);
    M.past_deadline++;
    pthread_mutex_unlock(&M.mu);
}

void shg_metrics_write(const shg_gauges *g, shg_dbuf *o)
{
    pthread_mutex_lock(&M.mu);
    shg_dbuf_puts(o, "# HELP shigusa_requests_total HTTP requests by route and status.\n"
                     "# TYPE shigusa_requests_total counter\n");
    for (int r = 0; r <= nroutes; r++)
        for (int s = 100; s < 600; s++)
            if (M.count[r][s])
                shg_dbuf_printf(o, "shigusa_requests_total{route=\"%s\",status=\"%d\"} %llu\n",
                                route_names[r], s, M.count[r][s]);
    shg_dbuf_puts(o, "# HELP shigusa_request_duration_seconds Time from a request's arrival to "
                     "the end of its answer, by route.\n"
                     "# TYPE shigusa_request_duration_seconds histogram\n");
    for (int r = 0; r <= nroutes; r++)
        if (M.duration[r].n) {
            char l[80];
            snprintf(l, sizeof l, "route=\"%s\"", route_names[r]);
            hist_write(o, "shigusa_request_duration_seconds", l, &M.duration[r], buckets, NB);
        }
    shg_dbuf_puts(o, "# HELP shigusa_queue_wait_seconds Time a synthesis or upload job waited "
                     "for a worker.\n"
                     "# TYPE shigusa_queue_wait_seconds histogram\n");
    hist_write(o, "shigusa_queue_wait_seconds", "", &M.queue_wait, buckets, NB);
    shg_dbuf_puts(o, "# HELP shigusa_training_duration_seconds Time a training job ran, "
                     "succeeded or failed.\n"
                     "# TYPE shigusa_training_duration_seconds histogram\n");
    hist_write(o, "shigusa_training_duration_seconds", "", &M.training, train_buckets, NTB);
    shg_dbuf_printf(o,
                    "# HELP shigusa_trainings_total Training jobs this process finished, by "
                    "result.\n"
                    "# TYPE shigusa_trainings_total counter\n"
                    "shigusa_trainings_total{result=\"succeeded\"} %llu\n"
                    "shigusa_trainings_total{result=\"failed\"} %llu\n"
                    "# HELP shigusa_training_last_success_timestamp_seconds When this process "
                    "last finished a training that served its model (0: never).\n"
                    "# TYPE shigusa_training_last_success_timestamp_seconds gauge\n"
                    "shigusa_training_last_success_timestamp_seconds %.3f\n"
                    "# HELP shigusa_log_suppressed_total Client-error log lines left out "
                    "(log_client_errors_per_s).\n"
                    "# TYPE shigusa_log_suppressed_total counter\n"
                    "shigusa_log_suppressed_total %llu\n",
                    M.train_ok, M.train_failed, M.train_last_success, M.log_suppressed);
    shg_dbuf_printf(o,
                    "# HELP shigusa_frames_generated_total Frames of angles generated.\n"
                    "# TYPE shigusa_frames_generated_total counter\n"
                    "shigusa_frames_generated_total %llu\n"
                    "# HELP shigusa_cache_hits_total Synthesis responses served from the cache.\n"
                    "# TYPE shigusa_cache_hits_total counter\n"
                    "shigusa_cache_hits_total %llu\n"
                    "# HELP shigusa_cache_misses_total Synthesis requests not in the cache.\n"
                    "# TYPE shigusa_cache_misses_total counter\n"
                    "shigusa_cache_misses_total %llu\n"
                    "# HELP shigusa_request_timeouts_total Connections cut because their request "
                    "was not in after request_timeout_s.\n"
                    "# TYPE shigusa_request_timeouts_total counter\n"
                    "shigusa_request_timeouts_total %llu\n"
                    "# HELP shigusa_send_timeouts_total Connections cut because their client read "
                    "less than 64 KiB of the answer in request_timeout_s.\n"
                    "# TYPE shigusa_send_timeouts_total counter\n"
                    "shigusa_send_timeouts_total %llu\n"
                    "# HELP shigusa_jobs_past_deadline_total Syntheses stopped at their deadline "
                    "(job_timeout_ms) while running.\n"
                    "# TYPE shigusa_jobs_past_deadline_total counter\n"
                    "shigusa_jobs_past_deadline_total %llu\n",
                    M.frames, M.cache_hit, M.cache_miss, M.timeouts, M.send_timeouts,
                    M.past_deadline);
    pthread_mutex_unlock(&M.mu);
    shg_dbuf_printf(o,
                    "# HELP shigusa_queue_depth Synthesis jobs waiting for a worker.\n"
                    "# TYPE shigusa_queue_depth gauge\n"
                    "shigusa_queue_depth %d\n"
                    "# HELP shigusa_queue_capacity Jobs that may wait before 503.\n"
                    "# TYPE shigusa_queue_capacity gauge\n"
                    "shigusa_queue_capacity %d\n"
                    "# HELP shigusa_in_flight Requests being processed.\n"
                    "# TYPE shigusa_in_flight gauge\n"
                    "shigusa_in_flight %d\n"
                    "# HELP shigusa_workers Synthesis worker threads.\n"
                    "# TYPE shigusa_workers gauge\n"
                    "shigusa_workers %d\n"
                    "# HELP shigusa_queue_heavy Costly synthesis jobs waiting for the heavy "
                    "lane.\n"
                    "# TYPE shigusa_queue_heavy gauge\n"
                    "shigusa_queue_heavy %d\n"
                    "# HELP shigusa_heavy_running Costly synthesis jobs running.\n"
                    "# TYPE shigusa_heavy_running gauge\n"
                    "shigusa_heavy_running %d\n"
                    "# HELP shigusa_heavy_max Costly jobs that may run at once (workers - 1).\n"
                    "# TYPE shigusa_heavy_max gauge\n"
                    "shigusa_heavy_max %d\n"
                    "# HELP shigusa_jobs_expired_total Jobs answered 503 from the queue at their "
                    "deadline.\n"
                    "# TYPE shigusa_jobs_expired_total counter\n"
                    "shigusa_jobs_expired_total %llu\n"
                    "# HELP shigusa_worker_stalled_seconds How long the oldest running job is past "
                    "its deadline and the grace after it (a stalled worker); 0 when none is.\n"
                    "# TYPE shigusa_worker_stalled_seconds gauge\n"
                    "shigusa_worker_stalled_seconds %.3f\n"
                    "# HELP shigusa_answer_bytes Bytes of answers built in memory that their "
                    "clients have not read yet (max_answer_bytes).\n"
                    "# TYPE shigusa_answer_bytes gauge\n"
                    "shigusa_answer_bytes %llu\n"
                    "# HELP shigusa_buffered_bytes Bytes of request bodies held "
                    "(max_buffered_bytes).\n"
                    "# TYPE shigusa_buffered_bytes gauge\n"
                    "shigusa_buffered_bytes %llu\n"
                    "# HELP shigusa_model_info The model being served.\n"
                    "# TYPE shigusa_model_info gauge\n"
                    "shigusa_model_info{version=\"%s\"} 1\n"
                    "# HELP shigusa_model_load_seconds Time the model took to load.\n"
                    "# TYPE shigusa_model_load_seconds gauge\n"
                    "shigusa_model_load_seconds %.6f\n"
                    "# HELP shigusa_model_loaded_timestamp_seconds When the model was loaded.\n"
                    "# TYPE shigusa_model_loaded_timestamp_seconds gauge\n"
                    "shigusa_model_loaded_timestamp_seconds %.3f\n"
                    "# HELP shigusa_model_reload_failures_total Reloads refused (a bad model or "
                    "configuration).\n"
                    "# TYPE shigusa_model_reload_failures_total counter\n"
                    "shigusa_model_reload_failures_total %llu\n",
                    g->queue_depth, g->queue_capacity, g->in_flight, g->workers,
                    g->heavy_queued, g->heavy_running, g->heavy_max, g->jobs_expired,
                    g->stalled_seconds, g->answer_bytes, g->buffered_bytes, g->model_version ? g->model_version : "", g->model_load_seconds,
                    g->model_loaded_unix, g->reloads_failed);
    shg_dbuf_printf(o,
                    "# HELP shigusa_store_info Where the corpus, models and jobs live.\n"
                    "# TYPE shigusa_store_info gauge\n"
                    "shigusa_store_info{kind=\"%s\"} 1\n"
                    "# HELP shigusa_store_up 1 when the store could be reached by its last "
                    "operation.\n"
                    "# TYPE shigusa_store_up gauge\n"
                    "shigusa_store_up %d\n"
                    "# HELP shigusa_store_reconnects_total Times the store was reached again after "
                    "losing it.\n"
                    "# TYPE shigusa_store_reconnects_total counter\n"
                    "shigusa_store_reconnects_total %llu\n",
                    g->store_kind ? g->store_kind : "", g->store_up, g->store_reconnects);
}
