/*
 * metrics.h - request counters, latency histograms (by route, queue wait,
 * training) and gauges, written in
 * the Prometheus text exposition format for GET /metrics.
 * One mutex guards the counters; recording a request takes it once.
 */
#ifndef SHG_METRICS_H
#define SHG_METRICS_H

#include "dbuf.h"

/* Routes are counted by label index: the labels are registered once by
 * the server from its route table (shg_metrics_init); the index after
 * the last one counts requests that matched no route ("other"). */
#define SHG_METRICS_MAX_ROUTES 31

typedef struct {
    int queue_depth, queue_capacity, in_flight, workers;
    int heavy_queued, heavy_running, heavy_max;
    unsigned long long jobs_expired; /* answered 503 from the queue at their deadline */
    double stalled_seconds; /* how long the oldest running job is past its deadline, or 0 */
    unsigned long long answer_bytes, buffered_bytes; /* held now: unread answers, bodies */
    const char *model_version;
    double model_load_seconds, model_loaded_unix;
    unsigned long long reloads_failed;
    const char *store_kind; /* "directory", "postgresql" */
    int store_up;
    unsigned long long store_reconnects;
} shg_gauges;

/* Reset the counters and register the route labels (borrowed: they must
 * outlive the metrics, e.g. the route table's static strings). */
void shg_metrics_init(const char *const *labels, int n);
void shg_metrics_request(int route, int status, double seconds, int frames);
void shg_metrics_cache(int hit);
/* A job's time in the pool's queue, taken when a worker starts it. */
void shg_metrics_queue_wait(double seconds);
/* A training job's end: ok, how long it ran (< 0: unknown), when it ended. */
void shg_metrics_training(int ok, double seconds, double finished_unix);
/* A client-error log line left out by the limiter. */
void shg_metrics_log_suppressed(void);
/* Connections cut: request_timeout_s passed while the request arrived
 * (receiving) or while its client read too slowly (sending). */
void shg_metrics_timeouts(int receiving, int sending);
/* A running synthesis stopped at its deadline. */
void shg_metrics_past_deadline(void);
void shg_metrics_write(const shg_gauges *g, shg_dbuf *out);

#endif
