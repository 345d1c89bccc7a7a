/* config.c - the table-driven configuration of shigusad. */
#include "config.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"

typedef enum { T_INT, T_DOUBLE, T_BOOL, T_STRING } ktype;

typedef struct {
    const char *key;
    ktype type;
    size_t off, size;
    double min, max;
    const char *def;
    int reloadable;
    const char *help;
} keydef;

#define F(field) offsetof(shg_config, field), sizeof(((shg_config *)0)->field)

static const keydef keys[] = {
    {"listen_address", T_STRING, F(listen_address), 0, 0, "127.0.0.1", 0,
     "Address to listen on when not socket-activated (IPv4 or IPv6 literal). The shipped "
     "systemd unit also has IPAddressAllow=localhost: to serve the network, change both "
     "(shigusad -t warns when they disagree)."},
    {"port", T_INT, F(port), 0, 65535, "8080", 0,
     "TCP port when not socket-activated; 0 picks a free one (logged)."},
    {"model", T_STRING, F(model), 0, 0, "", 1,
     "Model file to serve (shigusa train -o); empty: the shipped default model (default.shg "
     "in the data directory). A model trained through the API takes precedence. SIGHUP "
     "reloads it."},
    {"workers", T_INT, F(workers), 0, 256, "0", 0,
     "Synthesis worker threads; 0 means one per CPU core."},
    {"io_threads", T_INT, F(io_threads), 1, 64, "2", 0, "HTTP I/O threads (epoll)."},
    {"queue_size", T_INT, F(queue_size), 1, 1000000, "64", 0,
     "Synthesis jobs that may wait for a worker; beyond it requests get 503 with Retry-After."},
    {"job_timeout_ms", T_INT, F(job_timeout_ms), 10, 3600000, "10000", 1,
     "Deadline of a synthesis from its arrival: a job still waiting for a worker then gets "
     "503 at once, and a running one stops at it (its long loops check it) with a 503 "
     "problem naming the deadline."},
    {"connection_timeout_s", T_INT, F(connection_timeout_s), 1, 3600, "30", 0,
     "Idle connections (slow clients) are closed after this many seconds."},
    {"request_timeout_s", T_INT, F(request_timeout_s), 1, 3600, "30", 0,
     "Deadline of a request's head and body from its first byte: a client still sending "
     "then is disconnected, however steadily it trickles (slowloris). An answer whose client "
     "reads less than 64 KiB of it in this time, while more waits for it, is cut too (slow "
     "reading)."},
    {"retry_after_s", T_INT, F(retry_after_s), 1, 3600, "1", 1,
     "Retry-After seconds sent with 503 responses."},
    {"max_body_bytes", T_INT, F(max_body_bytes), 64, 1073741824, "1048576", 1,
     "Largest request body; larger ones get 413."},
    {"max_upload_bytes", T_INT, F(max_upload_bytes), 1024, 1073741824, "67108864", 1,
     "Largest recording upload (POST /v1/recordings); larger ones get 413."},
    {"max_buffered_bytes", T_INT, F(max_buffered_bytes), 65536, 2147483647, "268435456", 1,
     "Most request-body bytes all connections together may hold; beyond it a request gets "
     "503 with Retry-After (a chunked one is cut)."},
    {"max_answer_bytes", T_INT, F(max_answer_bytes), 1048576, 2147483647, "536870912", 1,
     "Most bytes of answers built in memory (syntheses, a recording from PostgreSQL) that "
     "all connections together may hold while their clients read them; beyond it a request "
     "gets 503 with Retry-After. Cached answers and recordings sent from their files are "
     "not counted."},
    {"max_labels", T_INT, F(max_labels), 1, 1000000, "1000", 1,
     "Most labels in one synthesis request (413 beyond)."},
    {"max_frames", T_INT, F(max_frames), 1, 100000000, "108000", 1,
     "Most frames one request may generate, or one uploaded capture may import to (413 "
     "beyond; 108000 = 1 hour at 30 fps)."},
    {"max_request_cost", T_INT, F(max_request_cost), 1, 2000000000, "120000", 1,
     "Most a synthesis request may cost, estimated before it runs, in frame-equivalents "
     "(one frame of the default mode; GV, variation, glb and both hands cost more, "
     "docs/daemon.md). Over it: 413 naming the cost and the limit. The default admits about "
     "2 CPU-s of synthesis on the machine make bench ran on."},
    {"max_label_seconds", T_DOUBLE, F(max_label_seconds), 0.001, 86400, "60", 1,
     "Longest target duration of one label, seconds (422 beyond)."},
    {"precision", T_INT, F(precision), 0, 9, "4", 1,
     "Default decimals of angles in text formats (a request's precision overrides it)."},
    {"cors_origins", T_STRING, F(cors_origins), 0, 0, "", 1,
     "Space-separated origins allowed by CORS (exact match, or * for any); empty: no CORS."},
    {"cache_entries", T_INT, F(cache_entries), 0, 1000000, "256", 0,
     "Synthesis responses kept for identical requests (0 disables the cache)."},
    {"cache_bytes", T_INT, F(cache_bytes), 0, 2147483647, "67108864", 0,
     "Most bytes the response cache holds (LRU); a response larger than a quarter of it is "
     "not cached."},
    {"connection_limit", T_INT, F(connection_limit), 16, 1000000, "4096", 0,
     "Most simultaneous client connections; the daemon raises its open-file limit to fit. "
     "Beyond it new connections wait in the kernel's backlog."},
    {"per_ip_connections", T_INT, F(per_ip_connections), 0, 1000000, "0", 0,
     "Most simultaneous connections from one IP address; beyond it a new one is closed at "
     "once, without an answer. 0: no limit (the default: behind a proxy every client has the "
     "proxy's address)."},
    {"keep_models", T_INT, F(keep_models), 1, 1000, "5", 1,
     "Trained models kept in STATE/models besides the current and the previous one; older "
     "ones are deleted after each training."},
    {"auth_failures_per_s", T_INT, F(auth_failures_per_s), 1, 100000, "10", 1,
     "Requests with a wrong token answered 401 per second; beyond it 429 (slows guessing)."},
    {"max_sessions", T_INT, F(max_sessions), 0, SHG_MAX_SESSIONS, "32", 1,
     "Most live sessions (POST /v1/sessions) at once; beyond it 503 with Retry-After. 0 "
     "disables them."},
    {"session_timeout_s", T_INT, F(session_timeout_s), 1, 86400, "60", 1,
     "A live session nobody reads or sends labels to for this many seconds ends."},
    {"log_requests", T_BOOL, F(log_requests), 0, 1, "true", 1,
     "Log one line per request (method, path, status, latency, frames, request id) at info; "
     "client errors (4xx) are logged at notice with their reason even when this is off, "
     "server errors (5xx) at warning."},
    {"log_client_errors_per_s", T_INT, F(log_client_errors_per_s), 0, 100000, "20", 1,
     "Most client-error (4xx) lines logged per second; beyond it they are counted "
     "(shigusa_log_suppressed_total) and the next line says how many were left out, so that "
     "unauthenticated clients cannot flood the journal. 0: none are logged."},
    {"seed_corpus", T_STRING, F(seed_corpus), 0, 0, "", 0,
     "A corpus directory (*.json recordings, e.g. the shipped one the default model was "
     "trained on) added to an empty directory store at start, so that recordings uploaded "
     "later extend it and a training over the API extends the default model instead of "
     "replacing it. Only the first start with an empty corpus adds it; refused with a "
     "PostgreSQL store (upload through one replica instead). Empty: start with an empty "
     "corpus."},
    {"state_dir", T_STRING, F(state_dir), 0, 0, "", 0,
     "Directory of the uploaded corpus and trained models (with a PostgreSQL store: its local "
     "cache of the models); empty: $STATE_DIRECTORY (systemd "
     "StateDirectory=), else build/state when run from a build tree, else /var/lib/shigusa."},
    {"token_file", T_STRING, F(token_file), 0, 0, "", 1,
     "File holding the bearer token for state-changing endpoints; empty: they answer 403."},
    {"public_recordings", T_BOOL, F(public_recordings), 0, 1, "false", 1,
     "With a token_file: let anyone read the corpus (GET /v1/recordings and each recording); "
     "false: reading it needs the token too (they are recordings of a person's hands). "
     "Without a token_file the corpus is readable (nothing can be uploaded to it)."},
    {"train_nice", T_INT, F(train_nice), 0, 19, "10", 1,
     "Nice increment of the background training thread."},
    {"questions_dir", T_STRING, F(questions_dir), 0, 0, "", 1,
     "Directory of the default question sets for training; empty: the shipped ones (windows "
     "from DIR/../windows when there, else the shipped ones)."},
    {"viewer_three_dir", T_STRING, F(viewer_three_dir), 0, 0, "/usr/share/javascript/three", 1,
     "Where the viewer (GET /) finds three.js: Debian's libjs-three (three.min.js, "
     "examples/js/loaders/GLTFLoader.js, examples/js/controls/OrbitControls.js)."},
    {"store", T_STRING, F(store), 0, 0, "", 0,
     "Where the corpus, the models and the training jobs live: empty for the state directory "
     "(one daemon); a PostgreSQL URI (postgresql://user@host/db) or libpq connection string "
     "shared by every replica (docs/scale-out.md). Never a password here: see "
     "store_password_file."},
    {"store_password_file", T_STRING, F(store_password_file), 0, 0, "", 0,
     "File holding the PostgreSQL password (its first line); empty: none, or libpq's own "
     "~/.pgpass and PGPASSFILE."},
    {"store_down_ready", T_BOOL, F(store_down_ready), 0, 1, "true", 1,
     "When the PostgreSQL store cannot be reached, GET /readyz answers 200 with "
     "\"degraded\":true (true: the replica keeps serving its last model) or 503 (false: the "
     "load balancer takes it out)."},
    {"job_lease_s", T_INT, F(job_lease_s), 2, 3600, "15", 0,
     "Seconds a replica holds a training job of the PostgreSQL store without a heartbeat "
     "(sent every third of it); a replica that dies loses the job after this long and "
     "another one trains it."},
    {"replica_name", T_STRING, F(replica_name), 0, 0, "", 0,
     "This replica's name in the PostgreSQL store's jobs and in X-Replica, unique in the "
     "cluster; empty: HOSTNAME:PORT (HOSTNAME:pidPID on port 0 or a systemd socket)."},
};
#define NKEYS ((int)(sizeof keys / sizeof keys[0]))

static const keydef *find(const char *key)
{
    for (int i = 0; i < NKEYS; i++)
        if (!strcmp(keys[i].key, key))
            return &keys[i];
    return NULL;
}

int shg_config_reloadable(const char *key)
{
    const keydef *k = find(key);
    return k ? k->reloadable : -1;
}

static shg_status lerr(shg_err *err, const char *src, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static shg_status lerr(shg_err *err, const char *src, int line, const char *fmt, ...)
{
    char m[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m, sizeof m, fmt, ap);
    va_end(ap);
    if (err)
        err->line = line;
    if (line > 0)
        return shg_errf(err, SHG_EINVAL, "%s:%d: %s", src, line, m);
    return shg_errf(err, SHG_EINVAL, "%s: %s", src, m);
}

shg_status shg_config_set(shg_config *c, const char *key, const char *value, const char *src,
                          int line, shg_err *err)
{
    const keydef *k = find(key);
    if (!k)
        return lerr(err, src, line, "unknown key '%.64s' (shigusad --print-config lists every key)",
                    key);
    char *dst = (char *)c + k->off;
    char *end;
    switch (k->type) {
    case T_INT: {
        errno = 0;
        long v = strtol(value, &end, 10);
        if (end == value || *end || errno)
            return lerr(err, src, line, "key '%s': '%.64s' is not an integer", k->key, value);
        if (v < (long)k->min || v > (long)k->max)
            return lerr(err, src, line, "key '%s': '%.32s' is outside [%g, %g]", k->key, value,
                        k->min, k->max);
        *(int *)dst = (int)v;
        break;
    }
    case T_DOUBLE: {
        errno = 0;
        double v = strtod(value, &end);
        if (end == value || *end || errno || !isfinite(v))
            return lerr(err, src, line, "key '%s': '%.64s' is not a number", k->key, value);
        if (v < k->min || v > k->max)
            return lerr(err, src, line, "key '%s': '%.32s' is outside [%g, %g]", k->key, value,
                        k->min, k->max);
        *(double *)dst = v;
        break;
    }
    case T_BOOL:
        if (!strcmp(value, "true") || !strcmp(value, "yes") || !strcmp(value, "1"))
            *(int *)dst = 1;
        else if (!strcmp(value, "false") || !strcmp(value, "no") || !strcmp(value, "0"))
            *(int *)dst = 0;
        else
            return lerr(err, src, line, "key '%s': '%.64s' is not true or false", k->key, value);
        break;
    case T_STRING:
        if (strlen(value) >= k->size)
            return lerr(err, src, line, "key '%s': value longer than %zu bytes", k->key,
                        k->size - 1);
        for (const char *p = value; *p; p++)
            if ((unsigned char)*p < 0x20)
                return lerr(err, src, line, "key '%s': control character in the value", k->key);
        memcpy(dst, value, strlen(value) + 1);
        break;
    }
    return SHG_OK;
}

void shg_config_defaults(shg_config *c)
{
    memset(c, 0, sizeof *c);
    for (int i = 0; i < NKEYS; i++)
        shg_config_set(c, keys[i].key, keys[i].def, "defaults", 0, NULL);
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    char *e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r'))
        *--e = '\0';
    return s;
}

shg_status shg_config_parse(shg_config *c, const char *text, size_t len, const char *name,
                            shg_err *err)
{
    unsigned char seen[NKEYS] = {0};
    int line = 0;
    shg_lines it;
    shg_lines_init(&it, text, len);
    char buf[4001];
    int got;
    while ((got = shg_lines_next(&it, buf, sizeof buf))) {
        line = it.line;
        if (got == -1)
            return lerr(err, name, line, "line longer than 4000 bytes");
        if (got == -2)
            return lerr(err, name, line, "NUL byte in the line");
        /* comments: '#' outside quotes */
        int inq = 0;
        for (char *q = buf; *q; q++) {
            if (*q == '"')
                inq = !inq;
            else if (*q == '#' && !inq) {
                *q = '\0';
                break;
            }
        }
        char *s = trim(buf);
        if (!*s)
            continue;
        char *eq = strchr(s, '=');
        if (!eq)
            return lerr(err, name, line, "expected 'key = value', got '%.64s'", s);
        *eq = '\0';
        char *key = trim(s), *val = trim(eq + 1);
        if (!*key)
            return lerr(err, name, line, "missing key before '='");
        size_t vl = strlen(val);
        if (vl >= 2 && val[0] == '"' && val[vl - 1] == '"') {
            val[vl - 1] = '\0';
            val++;
        } else if (strchr(val, '"')) {
            return lerr(err, name, line, "key '%.64s': unbalanced quote", key);
        }
        const keydef *k = find(key);
        if (k) {
            int idx = (int)(k - keys);
            if (seen[idx])
                return lerr(err, name, line, "key '%s' is set twice", key);
            seen[idx] = 1;
        }
        shg_status st = shg_config_set(c, key, val, name, line, err);
        if (st)
            return st;
    }
    return SHG_OK;
}

shg_status shg_config_load(shg_config *c, const char *path, shg_err *err)
{
    char *text = NULL;
    size_t len = 0;
    shg_status st = shg_file_read(path, 1 << 20, &text, &len, err);
    if (st)
        return st;
    st = shg_config_parse(c, text, len, path, err);
    free(text);
    return st;
}

static int equal(const keydef *k, const shg_config *a, const shg_config *b)
{
    const char *x = (const char *)a + k->off, *y = (const char *)b + k->off;
    if (k->type == T_STRING) /* the bytes after the terminator are not the value */
        return !strcmp(x, y);
    return !memcmp(x, y, k->size);
}

int shg_config_apply_reload(shg_config *cur, const shg_config *next, shg_dbuf *changed)
{
    int n = 0;
    for (int i = 0; i < NKEYS; i++) {
        const keydef *k = &keys[i];
        if (k->reloadable)
            memcpy((char *)cur + k->off, (const char *)next + k->off, k->size);
        else if (!equal(k, cur, next)) {
            if (changed)
                shg_dbuf_printf(changed, "%s%s", n ? " " : "", k->key);
            n++;
        }
    }
    return n;
}

shg_status shg_config_print(const shg_config *c, shg_dbuf *out)
{
    shg_dbuf_puts(out, "# shigusad configuration.  Every key, with its default; `key = value`,\n"
                       "# '#' comments.  Keys marked (reload) take effect on SIGHUP, the others\n"
                       "# need a restart.  Command-line flags override this file.\n");
    for (int i = 0; i < NKEYS; i++) {
        const keydef *k = &keys[i];
        char text[1200];
        int n = snprintf(text, sizeof text, "%s", k->help);
        if (k->type == T_INT)
            n += snprintf(text + n, sizeof text - (size_t)n, " Range %.0f..%.0f.", k->min, k->max);
        else if (k->type == T_DOUBLE)
            n += snprintf(text + n, sizeof text - (size_t)n, " Range %g..%g.", k->min, k->max);
        snprintf(text + n, sizeof text - (size_t)n, "%s", k->reloadable ? " (reload)" : "");
        /* comment lines of at most ~78 columns, broken at spaces */
        shg_dbuf_puts(out, "\n#");
        for (const char *p = text; *p;) {
            size_t w = strcspn(p, " ");
            shg_dbuf_printf(out, " %.*s", (int)w, p);
            p += w;
            while (*p == ' ')
                p++;
            size_t col = 0; /* length of the line so far */
            for (size_t j = out->len; j > 0 && out->data[j - 1] != '\n'; j--)
                col++;
            if (*p && col + strcspn(p, " ") + 1 > 78)
                shg_dbuf_puts(out, "\n#");
        }
        shg_dbuf_puts(out, "\n");
        const char *v = (const char *)c + k->off;
        switch (k->type) {
        case T_INT:
            shg_dbuf_printf(out, "%s = %d\n", k->key, *(const int *)v);
            break;
        case T_DOUBLE:
            shg_dbuf_printf(out, "%s = %g\n", k->key, *(const double *)v);
            break;
        case T_BOOL:
            shg_dbuf_printf(out, "%s = %s\n", k->key, *(const int *)v ? "true" : "false");
            break;
        case T_STRING:
            shg_dbuf_printf(out, "%s = \"%s\"\n", k->key, v);
            break;
        }
    }
    return out->status;
}

/* Text for roff: backslashes escaped, an option-like '-' as \-, and a
 * line never starting with a control character. */
static void roff_text(shg_dbuf *out, const char *t)
{
    if (*t == '.' || *t == '\'')
        shg_dbuf_puts(out, "\\&");
    int col = 0;
    for (const char *p = t; *p; p++, col++) {
        /* keep source lines within about 78 columns (mandoc warns past
         * 80): break at the space before a word that would pass them */
        if (*p == ' ' && col + 1 + (int)strcspn(p + 1, " ") > 78 && p[1] && p[1] != '.' &&
            p[1] != '\'') {
            shg_dbuf_puts(out, "\n");
            col = -1;
        } else if (*p == '\\')
            shg_dbuf_puts(out, "\\e");
        else if (*p == '-' && (p == t || p[-1] == ' ' || p[-1] == '(' || p[-1] == '-'))
            shg_dbuf_puts(out, "\\-");
        else
            shg_dbuf_printf(out, "%c", *p);
    }
}

shg_status shg_config_print_man(const char *version, const char *date, shg_dbuf *out)
{
    shg_config d;
    shg_config_defaults(&d);
    shg_dbuf_printf(out,
                    ".\\\" shigusad.conf(5), generated by 'shigusad --print-config=man' from the key\n"
                    ".\\\" table in config/config.c: do not edit.\n"
                    ".TH SHIGUSAD.CONF 5 \"%s\" \"shigusa %s\" \"File Formats\"\n"
                    ".SH NAME\n"
                    "shigusad.conf \\- configuration of the shigusa synthesis daemon\n"
                    ".SH SYNOPSIS\n"
                    ".I /etc/shigusa/shigusad.conf\n"
                    ".SH DESCRIPTION\n"
                    ".BR shigusad (8)\n"
                    "reads this file when started with\n"
                    ".BR \\-c \" FILE\",\n"
                    "and again on\n"
                    ".BR SIGHUP .\n"
                    "Each line is\n"
                    ".IB key \" = \" value\n"
                    "with optional spaces; a value may be written in double quotes;\n"
                    ".B #\n"
                    "outside quotes starts a comment; blank lines are ignored.\n"
                    "An unknown key, a key set twice, a malformed line, or a value of the wrong\n"
                    "type or out of its range is an error naming the file, the line and the key,\n"
                    "and the daemon does not start (or, on a reload, keeps its configuration).\n"
                    "Command-line flags\n"
                    ".RB ( \\-p ,\n"
                    ".BR \\-l ,\n"
                    ".BR \\-m ,\n"
                    ".BR \\-w ,\n"
                    ".BR \\-\\-set )\n"
                    "override the file.\n"
                    ".PP\n"
                    "Keys marked\n"
                    ".I reload\n"
                    "take effect on\n"
                    ".BR SIGHUP ;\n"
                    "a changed key without the mark is logged and keeps its running value until\n"
                    "the daemon is restarted.\n"
                    ".SH KEYS\n",
                    date, version);
    for (int i = 0; i < NKEYS; i++) {
        const keydef *k = &keys[i];
        shg_dbuf_printf(out, ".TP\n.B %s\n", k->key);
        static const char *const tname[] = {"integer", "number", "boolean", "string"};
        shg_dbuf_printf(out, "(%s", tname[k->type]);
        if (k->type == T_INT)
            shg_dbuf_printf(out, ", %.0f to %.0f", k->min, k->max);
        else if (k->type == T_DOUBLE)
            shg_dbuf_printf(out, ", %g to %g", k->min, k->max);
        shg_dbuf_puts(out, ", default ");
        const char *v = (const char *)&d + k->off;
        if (k->type == T_STRING)
            shg_dbuf_puts(out, *v ? "" : "empty");
        if (k->type == T_STRING && *v) {
            shg_dbuf_puts(out, "\"");
            roff_text(out, v);
            shg_dbuf_puts(out, "\"");
        } else if (k->type == T_INT)
            shg_dbuf_printf(out, "%d", *(const int *)v);
        else if (k->type == T_DOUBLE)
            shg_dbuf_printf(out, "%g", *(const double *)v);
        else if (k->type == T_BOOL)
            shg_dbuf_puts(out, *(const int *)v ? "true" : "false");
        shg_dbuf_printf(out, "%s)\n", k->reloadable ? ", reload" : "");
        roff_text(out, k->help);
        shg_dbuf_puts(out, "\n");
    }
    shg_dbuf_puts(out, ".SH FILES\n"
                       ".TP\n.I /etc/shigusa/shigusad.conf\n"
                       "the file the systemd unit passes with\n.BR \\-c .\n"
                       ".TP\n.I /var/lib/shigusa\n"
                       "the state directory under systemd\n(\n.BR StateDirectory= ).\n"
                       ".SH EXAMPLES\n"
                       "Print every key with its default, bounds and help, as a file to start from:\n"
                       ".PP\n.EX\nshigusad \\-\\-print\\-config > shigusad.conf\n.EE\n"
                       ".PP\nCheck a file, and the model it names, without starting:\n"
                       ".PP\n.EX\nshigusad \\-t \\-c /etc/shigusa/shigusad.conf\n.EE\n"
                       ".SH SEE ALSO\n"
                       ".BR shigusad (8),\n"
                       ".BR shigusa (1),\n"
                       ".BR systemd.exec (5)\n");
    return out->status;
}
