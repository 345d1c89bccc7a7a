/*
 * daemon_util.h - for the integration tests: build a model with the CLI,
 * start the real shigusad on a free loopback port, and talk raw HTTP/1.1 to
 * it (so that malformed, chunked, oversized and slow requests can be sent
 * byte for byte).
 */
#ifndef SHG_DAEMON_UTIL_H
#define SHG_DAEMON_UTIL_H

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char du_build[256] = "build";
static char du_tmp[64];
static char du_model[128];

static inline double du_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static inline int du_run(const char *cmd)
{
    int rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/* A temporary directory with a trained model (simulated corpus, seed 1). */
static inline int du_setup(void)
{
    const char *b = getenv("SHG_BUILD");
    if (b)
        snprintf(du_build, sizeof du_build, "%s", b);
    snprintf(du_tmp, sizeof du_tmp, "/tmp/shg-daemon-XXXXXX");
    if (!mkdtemp(du_tmp))
        return 0;
    char cmd[4096];
    snprintf(du_model, sizeof du_model, "%s/model.shg", du_tmp);
    snprintf(cmd, sizeof cmd,
             "%s/shigusa simulate --seed 1 %s/corpus 2>/dev/null && "
             "%s/shigusa train --quiet --corpus %s/corpus/train -o %s",
             du_build, du_tmp, du_build, du_tmp, du_model);
    return du_run(cmd) == 0;
}

static inline void du_teardown(void)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf %s", du_tmp);
    du_run(cmd);
}

static inline int du_free_port(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    socklen_t l = sizeof a;
    if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) || getsockname(fd, (struct sockaddr *)&a, &l)) {
        if (fd >= 0)
            close(fd);
        return -1;
    }
    int port = ntohs(a.sin_port);
    close(fd);
    return port;
}

typedef struct {
    pid_t pid;
    int port;
    char log[600];
} du_daemon;

static inline int du_connect(int port)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0)
        return -1;
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port),
                            .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    if (connect(fd, (struct sockaddr *)&a, sizeof a)) {
        close(fd);
        return -1;
    }
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return fd;
}

/* argv_extra: NULL-terminated extra arguments; env_extra: "K=V" or NULL.
 * prefix: a wrapper command and its arguments before shigusad, or NULL. */
static inline void du_show_log(const du_daemon *d)
{
    FILE *f = fopen(d->log, "r");
    char line[1024];
    fprintf(stderr, "  --- %s\n", d->log);
    while (f && fgets(line, sizeof line, f))
        fprintf(stderr, "  | %s", line);
    if (f)
        fclose(f);
}

static inline int du_start(du_daemon *d, const char *const *argv_extra, const char *env1,
                           const char *env2, const char *const *prefix)
{
    memset(d, 0, sizeof *d);
    if (!du_model[0] && !du_setup())
        return 0;
    d->port = du_free_port();
    snprintf(d->log, sizeof d->log, "%s/daemon-%d.log", du_tmp, d->port);
    char port[16], exe[600];
    snprintf(port, sizeof port, "%d", d->port);
    snprintf(exe, sizeof exe, "%s/shigusad", du_build);
    const char *argv[64];
    int n = 0;
    char listen[64];
    snprintf(listen, sizeof listen, "127.0.0.1:%d", d->port);
    if (prefix)
        for (int i = 0; prefix[i]; i++)
            argv[n++] = !strcmp(prefix[i], "@LISTEN@") ? listen : prefix[i];
    argv[n++] = exe;
    argv[n++] = "-m";
    argv[n++] = du_model;
    argv[n++] = "-p";
    argv[n++] = port;
    static char state[200];
    snprintf(state, sizeof state, "state_dir=%s/state", du_tmp);
    argv[n++] = "--set";
    argv[n++] = state; /* never the machine's /var/lib/shigusa; argv_extra may override */
    for (int i = 0; argv_extra && argv_extra[i] && n < 60; i++)
        argv[n++] = argv_extra[i];
    argv[n] = NULL;
    pid_t pid = fork();
    if (pid < 0)
        return 0;
    if (pid == 0) {
        int fd = open(d->log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, 2);
            dup2(fd, 1);
            close(fd);
        }
        if (env1)
            putenv((char *)env1);
        if (env2)
            putenv((char *)env2);
        execvp(argv[0], (char *const *)argv);
        _exit(127);
    }
    d->pid = pid;
    /* ready when it answers (socket activation starts it on the first connection) */
    for (double t0 = du_now(); du_now() - t0 < 20;) {
        int fd = du_connect(d->port);
        if (fd >= 0) {
            const char *req = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
            ssize_t w = write(fd, req, strlen(req));
            char buf[256];
            ssize_t r = w > 0 ? read(fd, buf, sizeof buf - 1) : -1;
            close(fd);
            if (r > 12 && !memcmp(buf, "HTTP/1.1 200", 12))
                return 1;
        }
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            d->pid = 0;
            fprintf(stderr, "  daemon exited: status %d, signal %d\n",
                    WIFEXITED(st) ? WEXITSTATUS(st) : -1, WIFSIGNALED(st) ? WTERMSIG(st) : 0);
            du_show_log(d);
            return 0;
        }
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    return 0;
}

/* Stop with SIGTERM; returns the exit status (or -1). */
static inline int du_stop(du_daemon *d)
{
    if (d->pid <= 0) /* never kill(0, ...): that is our own process group */
        return -1;
    kill(d->pid, SIGTERM);
    int st = 0;
    for (double t0 = du_now(); du_now() - t0 < 40;) {
        if (waitpid(d->pid, &st, WNOHANG) == d->pid) {
            d->pid = 0;
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        }
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    kill(d->pid, SIGKILL);
    waitpid(d->pid, &st, 0);
    d->pid = 0;
    return -1;
}

typedef struct {
    int status;     /* 0: no HTTP response */
    char head[8192];
    char *body;
    size_t body_len;
    size_t total;   /* bytes received */
    int reset;      /* connection reset */
} du_resp;

static inline void du_resp_free(du_resp *r)
{
    free(r->body);
    r->body = NULL;
}

/* Header value (case-insensitive name) or NULL; points into a per-thread copy. */
static inline const char *du_header(const du_resp *r, const char *name)
{
    static _Thread_local char val[1024]; /* one per thread: load tests call it at once */
    size_t nl = strlen(name);
    const char *p = r->head;
    while ((p = strchr(p, '\n'))) {
        p++;
        if (!strncasecmp(p, name, nl) && p[nl] == ':') {
            const char *v = p + nl + 1;
            while (*v == ' ')
                v++;
            size_t n = strcspn(v, "\r\n");
            if (n >= sizeof val)
                n = sizeof val - 1;
            memcpy(val, v, n);
            val[n] = '\0';
            return val;
        }
    }
    return NULL;
}

/* Send raw bytes (optionally in pieces with pauses) and read until EOF. */
static inline int du_exchange(int port, const char *data, size_t len, double timeout, du_resp *r)
{
    memset(r, 0, sizeof *r);
    int fd = du_connect(port);
    if (fd < 0)
        return -1;
    size_t off = 0;
    while (off < len) {
        ssize_t w = write(fd, data + off, len - off);
        if (w <= 0)
            break; /* the server may answer (413) and close before the body is sent */
        off += (size_t)w;
    }
    /* no shutdown(SHUT_WR): libmicrohttpd may drop a half-closed connection
     * whose request is still being processed; real clients keep it open */
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    double t0 = du_now();
    for (;;) {
        struct pollfd pf = {fd, POLLIN, 0};
        int left = (int)((timeout - (du_now() - t0)) * 1000);
        if (left <= 0 || poll(&pf, 1, left) <= 0)
            break;
        if (n == cap) {
            cap *= 2;
            buf = realloc(buf, cap);
        }
        ssize_t k = read(fd, buf + n, cap - n);
        if (k < 0 && errno == ECONNRESET) {
            r->reset = 1;
            break;
        }
        if (k <= 0)
            break;
        n += (size_t)k;
    }
    close(fd);
    r->total = n;
    char *sep = n ? memmem(buf, n, "\r\n\r\n", 4) : NULL;
    if (!sep || n < 12) {
        free(buf);
        return 0;
    }
    size_t hl = (size_t)(sep - buf);
    if (hl >= sizeof r->head)
        hl = sizeof r->head - 1;
    memcpy(r->head, buf, hl);
    r->head[hl] = '\0';
    r->status = atoi(buf + 9);
    r->body_len = n - (size_t)(sep + 4 - buf);
    r->body = malloc(r->body_len + 1);
    memcpy(r->body, sep + 4, r->body_len);
    r->body[r->body_len] = '\0';
    free(buf);
    return 1;
}

/* A request with the usual headers; body may be NULL. */
static inline int du_request(int port, const char *method, const char *path, const char *extra,
                             const char *body, size_t blen, du_resp *r)
{
    size_t cap = blen + 4096;
    char *req = malloc(cap);
    int h = snprintf(req, cap, "%s %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n%s",
                     method, path, extra ? extra : "");
    if (body)
        h += snprintf(req + h, cap - (size_t)h, "Content-Length: %zu\r\n", blen);
    h += snprintf(req + h, cap - (size_t)h, "\r\n");
    if (body) {
        memcpy(req + h, body, blen);
        h += (int)blen;
    }
    int rc = du_exchange(port, req, (size_t)h, 30, r);
    free(req);
    return rc;
}

static inline int du_post_json(int port, const char *body, du_resp *r)
{
    return du_request(port, "POST", "/v1/synthesize", "Content-Type: application/json\r\n", body,
                      strlen(body), r);
}

/* A request made on a thread of its own, for what a test does meanwhile:
 * status is 0 until the answer is in (-1: none came), seconds how long it
 * took (read it after du_call_join). */
typedef struct {
    int port;
    const char *method, *path, *extra, *body;
    atomic_int status;
    double seconds;
    pthread_t thread;
} du_call;

static inline void *du_call_run(void *arg)
{
    du_call *c = arg;
    du_resp r;
    double t0 = du_now();
    du_request(c->port, c->method, c->path, c->extra, c->body, strlen(c->body), &r);
    c->seconds = du_now() - t0;
    atomic_store(&c->status, r.status ? r.status : -1);
    du_resp_free(&r);
    return NULL;
}

/* Start c: body to path (extra: header lines, or NULL). */
static inline void du_call_start(du_call *c, int port, const char *method, const char *path,
                                 const char *extra, const char *body)
{
    c->port = port;
    c->method = method;
    c->path = path;
    c->extra = extra;
    c->body = body;
    c->seconds = 0;
    atomic_init(&c->status, 0);
    pthread_create(&c->thread, NULL, du_call_run, c);
}

/* A synthesis request (POST /v1/synthesize, JSON) on its own thread. */
static inline void du_call_synth(du_call *c, int port, const char *body)
{
    du_call_start(c, port, "POST", "/v1/synthesize", "Content-Type: application/json\r\n", body);
}

/* Wait for c; its status. */
static inline int du_call_join(du_call *c)
{
    pthread_join(c->thread, NULL);
    return atomic_load(&c->status);
}

#endif
