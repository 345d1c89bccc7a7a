/*
 * config.h - the daemon's configuration: one table declares every key once
 * (type, bounds, default, whether SIGHUP may change it, help text); the
 * file parser, the command-line overrides, `shigusad -t`, the reload logic
 * and `shigusad --print-config` all read that table.
 *
 * File syntax: `key = value` per line, `#` starts a comment, values may be
 * double-quoted; blank lines are ignored.  An unknown key, a repeated key,
 * a malformed line or a value of the wrong type or out of bounds is an
 * error naming file, line and key.
 */
#ifndef SHG_CONFIG_H
#define SHG_CONFIG_H

#include <stddef.h>

#include "dbuf.h"
#include "shg_status.h"

#define SHG_CFG_STR_MAX 1024
#define SHG_MAX_SESSIONS 1024 /* the largest max_sessions */

typedef struct {
    char listen_address[64];
    int port;
    char model[SHG_CFG_STR_MAX];
    int workers;
    int io_threads;
    int queue_size;
    int job_timeout_ms;
    int connection_timeout_s;
    int request_timeout_s;
    int retry_after_s;
    int max_body_bytes;
    int max_upload_bytes;
    int max_buffered_bytes;
    int max_answer_bytes;
    int max_labels;
    int max_frames;
    int max_request_cost;
    double max_label_seconds;
    int precision;
    char cors_origins[SHG_CFG_STR_MAX];
    int cache_entries;
    int cache_bytes;
    int connection_limit;
    int per_ip_connections;
    int keep_models;
    int auth_failures_per_s;
    int max_sessions;
    int session_timeout_s;
    int log_requests;
    int log_client_errors_per_s;
    char state_dir[SHG_CFG_STR_MAX];
    char seed_corpus[SHG_CFG_STR_MAX];
    char token_file[SHG_CFG_STR_MAX];
    int public_recordings;
    int train_nice;
    char questions_dir[SHG_CFG_STR_MAX];
    char viewer_three_dir[SHG_CFG_STR_MAX];
    char store[SHG_CFG_STR_MAX];
    char store_password_file[SHG_CFG_STR_MAX];
    int store_down_ready;
    int job_lease_s;
    char replica_name[128];
} shg_config;

/* Defaults of every key. */
void shg_config_defaults(shg_config *c);

/* Parse a configuration file over c (keys not in the file keep their
 * values).  Errors: "FILE:LINE: ..." in err->msg, err->line set. */
shg_status shg_config_load(shg_config *c, const char *path, shg_err *err);

/* Parse text (for tests); name is used in messages. */
shg_status shg_config_parse(shg_config *c, const char *text, size_t len, const char *name,
                            shg_err *err);

/* Set one key from a string (command-line overrides); src names the origin
 * in messages (e.g. "--set"). */
shg_status shg_config_set(shg_config *c, const char *key, const char *value, const char *src,
                          int line, shg_err *err);

/* Does key exist, and may SIGHUP change it? (-1 unknown, 0 no, 1 yes) */
int shg_config_reloadable(const char *key);

/* Copy the reloadable keys of next into cur; for every non-reloadable key
 * whose value differs, append its name to changed (space-separated) and
 * keep cur's value.  Returns how many such keys there were. */
int shg_config_apply_reload(shg_config *cur, const shg_config *next, shg_dbuf *changed);

/* The documented default configuration file (every key, its help,
 * bounds, default and reloadability). */
shg_status shg_config_print(const shg_config *c, shg_dbuf *out);

/* shigusad.conf(5) as a roff man page, every key from the same table with
 * its type, bounds, default and reloadability. */
shg_status shg_config_print_man(const char *version, const char *date, shg_dbuf *out);

#endif
