/*
 * metrics.h - request counters, latency histogram and gauges, written in
 * the Prometheus text exposition format for GET /metrics.
 * One mutex guards the counters; recording a request takes it once.
 */
#ifndef SHG_METRICS_H
#define SHG_METRICS_H

#include "dbuf.h"

enum {
    SHG_ROUTE_SYNTH,
    SHG_ROUTE_MODEL,
    SHG_ROUTE_ROLLBACK,
    SHG_ROUTE_HEALTHZ,
    SHG_ROUTE_READYZ,
    SHG_ROUTE_METRICS,
    SHG_ROUTE_RECORDINGS,
    SHG_ROUTE_TRAIN,
    SHG_ROUTE_ROOT,
    SHG_ROUTE_OTHER,
    SHG_NROUTES
};

typedef struct {
    int queue_depth, queue_capacity, in_flight, workers;
    const char *model_version;
    double model_load_seconds, model_loaded_unix;
    unsigned long long reloads_failed;
} shg_gauges;

void shg_metrics_init(void);
const char *shg_route_name(int route);
void shg_metrics_request(int route, int status, double seconds, int frames);
void shg_metrics_cache(int hit);
/* n connections cut by the request deadline. */
void shg_metrics_timeouts(int n);
void shg_metrics_write(const shg_gauges *g, shg_dbuf *out);

#endif
