/*
 * server.h - the HTTP server of shigusad: libmicrohttpd with a small epoll
 * I/O thread pool, routes, the synthesis worker pool, the model holder and
 * the response cache.  See docs/daemon.md.
 *
 * THREADING RULES
 *  - libmicrohttpd's I/O threads run the request handler.  It parses and
 *    validates (proto/), answers small routes itself, and hands synthesis
 *    to the worker pool: the connection is suspended *before* the job is
 *    queued; the worker builds the response and resumes the connection; the
 *    handler, called again, queues the response (libmicrohttpd refuses a
 *    queue from another thread).
 *  - The served model is an immutable, reference-counted object behind one
 *    mutex held only to take or swap the pointer: a request keeps the model
 *    it started with until its response is built (build-then-swap reload).
 *  - The configuration snapshot is swapped the same way on SIGHUP.
 *  - The response cache has its own mutex; entries are libmicrohttpd
 *    responses, themselves reference-counted and shareable.
 */
#ifndef SHG_SERVER_H
#define SHG_SERVER_H

#include <stdio.h>

#include "config.h"
#include "shg_status.h"

typedef struct shg_server shg_server;

/* What shg_server_start refuses about cfg before it binds or loads
 * anything (the token file, the listen address); shigusad -t runs it, so
 * that a configuration -t passes also starts. */
shg_status shg_server_check(const shg_config *cfg, int listen_fd, shg_err *err);
/* Load the model and start serving.  listen_fd >= 0 is a socket passed by
 * systemd (socket activation); else listen on cfg->listen_address:port. */
shg_status shg_server_start(const shg_config *cfg, int listen_fd, shg_server **out, shg_err *err);

/* The port actually bound (useful with port 0), the model version. */
int shg_server_port(const shg_server *s);
const char *shg_server_model_version(shg_server *s, char out[17]);

/* A reload refused before it reached the server (the configuration does
 * not parse or validate): counted and shown as a refused model is
 * (/metrics, last_reload_error), the running configuration kept. */
void shg_server_reload_refused(shg_server *s, const char *why);
/* SIGHUP: re-read the configuration (reloadable keys) and the model file,
 * build-then-swap.  A bad model is refused and the old one kept; the reason
 * is returned in err and shown by GET /v1/model. */
shg_status shg_server_reload(shg_server *s, const shg_config *next, shg_err *err);

/* How many seconds the longest-running synthesis job is past its deadline
 * (job_timeout_ms) and SHG_STALL_GRACE_S after it: a worker that stopped
 * checking its deadline, i.e. a bug; 0 when none is.  Reported by /readyz
 * and /metrics and logged by the main loop; the systemd watchdog is fed
 * by the main loop whatever the workers do (a busy pool is not a hung
 * daemon). */
#define SHG_STALL_GRACE_S 5.0
double shg_server_stalled(shg_server *s);

/* The timers of the request deadlines, called about once a second by the
 * main loop: cut the connections whose request (head and body) has not
 * arrived within request_timeout_s of its start, and answer 503 to the
 * synthesis jobs still queued at their deadline (job_timeout_ms); returns
 * how many connections were cut. */
int shg_server_sweep(shg_server *s);

/* SIGTERM: stop accepting, let accepted requests finish (up to `grace`
 * seconds), stop everything and free the server. */
void shg_server_stop(shg_server *s, double grace);

/* The route table, a line per route: PATH<TAB>METHODS<TAB>TOKEN-METHODS
 * <TAB>READ-METHODS ("-" for none: the reads that need the token when one
 * is configured, unless public_recordings); shigusad --print-routes
 * (tests/test_routes.sh). */
void shg_server_print_routes(FILE *out);

#endif
