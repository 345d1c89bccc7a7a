/*
 * shigusad.c - the shigusa daemon: configuration, systemd integration,
 * signals and lifecycle around the HTTP server (server.h).
 *
 * Signals are blocked in every thread and taken synchronously by the main
 * thread with sigtimedwait: SIGTERM/SIGINT drain and exit 0, SIGHUP
 * reloads (configuration and model, build-then-swap).  Between signals the
 * main thread runs the timers: it feeds the systemd watchdog (the loop
 * runs), answers the jobs queued past their deadline, cuts requests past
 * request_timeout_s, and logs a stalled worker (reported by /readyz, not
 * by starving the watchdog).
 *
 *   shigusad [-c FILE] [-t] [--print-config] [-p PORT] [-l ADDR] [-m MODEL]
 *            [-w WORKERS] [--set KEY=VALUE]...
 * Exit status: 0 clean stop or config OK, 1 failure, 2 usage.
 */
#include <arpa/inet.h>
#include <dirent.h>
#include <errno.h>
#include <getopt.h>
#include <malloc.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <systemd/sd-daemon.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "config.h"
#include "log.h"
#include "model.h"
#include "paths.h"
#include "server.h"
#include "store.h"

#include "version.h"

#define VERSION SHG_VERSION
#define RELEASE_DATE "2026-12-16" /* of VERSION; also in docs/man/ */

static void usage(FILE *o)
{
    fprintf(o,
            "usage: shigusad [OPTIONS]\n\n"
            "HTTP/JSON hand-gesture synthesis daemon (docs/daemon.md).\n\n"
            "  -c, --config FILE     configuration file (default: none, built-in defaults)\n"
            "  -t, --test            check the configuration, the model file it names, the\n"
            "                        token file and the store's settings (no connection),\n"
            "                        warn where the installed unit disagrees\n"
            "                        (IPAddressAllow= against listen_address), and exit\n"
            "      --print-config[=man]  print every key with its current value and help\n"
            "                        (=man: the shigusad.conf(5) page)\n"
            "      --print-routes    print the HTTP routes: path, methods, methods needing the token,\n"
            "                        reads needing it when one is set (unless public_recordings)\n"
            "  -p, --port N          override the 'port' key\n"
            "  -l, --listen ADDR     override the 'listen_address' key\n"
            "  -m, --model FILE      override the 'model' key\n"
            "  -w, --workers N       override the 'workers' key\n"
            "      --set KEY=VALUE   override any key\n"
            "  -h, --help            this text\n"
            "      --version         print the version\n\n"
            "Signals: SIGHUP reloads the configuration and the model; SIGTERM stops after\n"
            "the accepted requests are answered. Under systemd it notifies READY, RELOADING,\n"
            "STOPPING and STATUS, feeds the watchdog, and accepts a socket by activation.\n");
}

typedef struct {
    const char *key, *value;
} override;

static int apply_overrides(shg_config *c, const override *ov, int n, shg_err *e)
{
    for (int i = 0; i < n; i++)
        if (shg_config_set(c, ov[i].key, ov[i].value, "command line", 0, e))
            return -1;
    return 0;
}

static int build_config(shg_config *c, const char *path, const override *ov, int n, shg_err *e)
{
    shg_config_defaults(c);
    if (path && shg_config_load(c, path, e))
        return -1;
    return apply_overrides(c, ov, n, e);
}

/* ---- -t: check and exit ---------------------------------------------- */

static int is_loopback(const char *addr)
{
    struct in_addr a4;
    struct in6_addr a6;
    if (inet_pton(AF_INET, addr, &a4) == 1)
        return (ntohl(a4.s_addr) >> 24) == 127;
    return inet_pton(AF_INET6, addr, &a6) == 1 && IN6_IS_ADDR_LOOPBACK(&a6);
}

/* Read IPAddressAllow=/IPAddressDeny= of one unit file or drop-in, in
 * order (an empty assignment resets the list, as systemd does). */
static void unit_ip_lines(const char *path, char *allow, char *deny, size_t cap)
{
    FILE *f = fopen(path, "r");
    char line[1024];
    while (f && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        char *dst = !strncmp(line, "IPAddressAllow=", 15) ? allow
                    : !strncmp(line, "IPAddressDeny=", 14) ? deny
                                                           : NULL;
        if (!dst)
            continue;
        const char *v = strchr(line, '=') + 1;
        if (!*v)
            dst[0] = '\0';
        else
            snprintf(dst + strlen(dst), cap - strlen(dst), " %s", v);
    }
    if (f)
        fclose(f);
}

/* Does the installed shigusad.service let clients of listen_address in?
 * Warn when it allows only localhost but the daemon listens elsewhere. */
static void check_unit(const char *listen)
{
    char unit[4200] = "";
    const char *exedir = shg_paths_exedir();
    char cands[4][4200];
    snprintf(cands[0], sizeof cands[0], "/etc/systemd/system/shigusad.service");
    snprintf(cands[1], sizeof cands[1], "%s/../lib/systemd/system/shigusad.service", exedir);
    snprintf(cands[2], sizeof cands[2], "/usr/lib/systemd/system/shigusad.service");
    snprintf(cands[3], sizeof cands[3], "/usr/local/lib/systemd/system/shigusad.service");
    for (int i = 0; i < 4 && !unit[0]; i++)
        if (exedir[0] || i != 1)
            if (access(cands[i], R_OK) == 0)
                snprintf(unit, sizeof unit, "%s", cands[i]);
    if (!unit[0])
        return;
    char allow[2048] = "", deny[2048] = "";
    unit_ip_lines(unit, allow, deny, sizeof allow);
    const char *dropdir = "/etc/systemd/system/shigusad.service.d";
    struct dirent **names = NULL;
    int n = scandir(dropdir, &names, NULL, alphasort); /* drop-ins apply in name order */
    for (int i = 0; i < n; i++) {
        size_t l = strlen(names[i]->d_name);
        if (l > 5 && !strcmp(names[i]->d_name + l - 5, ".conf")) {
            char p[4400];
            snprintf(p, sizeof p, "%s/%s", dropdir, names[i]->d_name);
            unit_ip_lines(p, allow, deny, sizeof allow);
        }
        free(names[i]);
    }
    free(names);
    if (is_loopback(listen) || !strstr(deny, "any"))
        return;
    /* only loopback allowed? */
    int only_local = 1;
    char *save = NULL;
    for (char *t = strtok_r(allow, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
        char a[256];
        snprintf(a, sizeof a, "%s", t);
        a[strcspn(a, "/")] = '\0';
        if (strcmp(t, "localhost") && !is_loopback(a))
            only_local = 0;
    }
    if (only_local)
        printf("shigusad: warning: listen_address is %s, but %s allows only localhost "
               "(IPAddressDeny=any, IPAddressAllow=%s): clients from the network will be "
               "dropped; add their addresses to IPAddressAllow= in a drop-in "
               "(docs/daemon.md#serving-the-network)\n",
               listen, unit, allow[0] ? allow + 1 : "");
}

static int check_only(const shg_config *cfg, const char *cfgpath)
{
    printf("shigusad: configuration %s is valid\n", cfgpath ? cfgpath : "(defaults)");
    shg_err e;
    shg_err_clear(&e);
    char path[SHG_CFG_STR_MAX + 64];
    shg_model *m = NULL;
    if (shg_paths_model(cfg->model, path, sizeof path, &e) || shg_model_load(path, &m, &e)) {
        fprintf(stderr, "shigusad: model: %s\n", e.msg);
        return 1;
    }
    printf("shigusad: model %s is valid: version %s, labels %s\n", path, shg_model_version(m),
           shg_model_labels_text(m));
    shg_model_free(m);
    /* the same checks the start makes (token, listen address) */
    if (shg_server_check(cfg, -1, &e)) {
        fprintf(stderr, "shigusad: %s\n", e.msg);
        return 1;
    }
    char state[SHG_CFG_STR_MAX];
    shg_paths_state(cfg->state_dir, state, sizeof state);
    if (cfg->store[0]) {
        /* the connection string and the password file, without connecting
         * (a check changes nothing, not even the schema) */
        if (shg_store_check(cfg->store, cfg->store_password_file, &e)) {
            fprintf(stderr, "shigusad: %s\n", e.msg);
            return 1;
        }
        printf("shigusad: store: PostgreSQL (%s), models cached in %s\n", cfg->store, state);
    } else {
        printf("shigusad: state directory %s\n", state);
    }
    /* the worst case of docs/daemon.md#memory, from the keys */
    long nc = sysconf(_SC_NPROCESSORS_ONLN);
    double workers = cfg->workers > 0 ? cfg->workers : (nc > 0 ? (double)nc : 1);
    double mb = 16 + cfg->cache_bytes / 1e6 + cfg->max_buffered_bytes / 1e6 +
                cfg->max_answer_bytes / 1e6 + workers * 7.4e-3 * cfg->max_frames +
                3.5 * cfg->max_upload_bytes / 1e6;
    printf("shigusad: memory budget: at most about %.0f MB besides training (%.0f workers x "
           "%d frames, cache %d, bodies %d, unread answers %d, one upload of %d bytes); "
           "training adds about 1.5 kB per corpus frame (docs/daemon.md#memory)\n",
           mb, workers, cfg->max_frames, cfg->cache_bytes, cfg->max_buffered_bytes,
           cfg->max_answer_bytes, cfg->max_upload_bytes);
    check_unit(cfg->listen_address);
    return 0;
}

int main(int argc, char **argv)
{
    static const struct option opts[] = {{"config", required_argument, 0, 'c'},
                                         {"test", no_argument, 0, 't'},
                                         {"print-config", optional_argument, 0, 'P'},
                                         {"print-routes", no_argument, 0, 'R'},
                                         {"port", required_argument, 0, 'p'},
                                         {"listen", required_argument, 0, 'l'},
                                         {"model", required_argument, 0, 'm'},
                                         {"workers", required_argument, 0, 'w'},
                                         {"set", required_argument, 0, 's'},
                                         {"help", no_argument, 0, 'h'},
                                         {"version", no_argument, 0, 'V'},
                                         {0, 0, 0, 0}};
    const char *cfgpath = NULL;
    int test = 0, print = 0, c;
    override ov[64];
    int nov = 0;
    while ((c = getopt_long(argc, argv, "c:tp:l:m:w:h", opts, NULL)) != -1) {
        const char *key = NULL;
        switch (c) {
        case 'c':
            cfgpath = optarg;
            break;
        case 't':
            test = 1;
            break;
        case 'R':
            shg_server_print_routes(stdout);
            return 0;
        case 'P':
            print = 1;
            if (optarg && !strcmp(optarg, "man"))
                print = 2;
            else if (optarg) {
                fprintf(stderr, "shigusad: --print-config takes no value or =man\n");
                return 2;
            }
            break;
        case 'p':
            key = "port";
            break;
        case 'l':
            key = "listen_address";
            break;
        case 'm':
            key = "model";
            break;
        case 'w':
            key = "workers";
            break;
        case 's': {
            char *eq = strchr(optarg, '=');
            if (!eq) {
                fprintf(stderr, "shigusad: --set needs KEY=VALUE\n");
                return 2;
            }
            *eq = '\0';
            if (nov < 64)
                ov[nov++] = (override){optarg, eq + 1};
            break;
        }
        case 'h':
            usage(stdout);
            return 0;
        case 'V':
            printf("shigusad %s\n", VERSION);
            return 0;
        default:
            usage(stderr);
            return 2;
        }
        if (key && nov < 64)
            ov[nov++] = (override){key, optarg};
    }
    if (optind != argc) {
        usage(stderr);
        return 2;
    }
    shg_err e;
    shg_err_clear(&e);
    shg_config cfg;
    if (build_config(&cfg, cfgpath, ov, nov, &e)) {
        shg_log(3, "configuration: %s", e.msg);
        return 1;
    }
    if (print) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 20);
        if (print == 2)
            shg_config_print_man(VERSION, RELEASE_DATE, &b);
        else
            shg_config_print(&cfg, &b);
        fwrite(b.data, 1, b.len, stdout);
        shg_dbuf_clear(&b);
        return 0;
    }
    if (test)
        return check_only(&cfg, cfgpath);

    /* responses are 50 kB - 1 MB: keep them on the heap instead of a fresh
     * mmap per request, and keep up to 8 MB of freed heap instead of giving
     * it back and faulting it in again for the next response.  Uncached f32
     * 5200 -> 9400 req/s; RSS settles about 6 MB higher and stays flat
     * (scripts/bench-http.sh prints it after every round). */
    mallopt(M_MMAP_THRESHOLD, 4 << 20);
    mallopt(M_TRIM_THRESHOLD, 8 << 20);

    /* room for connection_limit sockets plus the files the daemon opens
     * (the usual soft limit of 1024 would cap connections below it) */
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0) {
        rlim_t want = (rlim_t)cfg.connection_limit + 256;
        if (rl.rlim_cur < want) {
            rl.rlim_cur = rl.rlim_max < want ? rl.rlim_max : want;
            setrlimit(RLIMIT_NOFILE, &rl);
        }
        if (rl.rlim_cur < (rlim_t)cfg.connection_limit + 256)
            shg_log(4, "open-file limit %llu is below connection_limit %d + 256: connections "
                       "beyond it wait in the backlog (raise LimitNOFILE=)",
                    (unsigned long long)rl.rlim_cur, cfg.connection_limit);
    }

    /* every thread inherits the blocked signals; only sigtimedwait takes them */
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set, NULL);
    signal(SIGPIPE, SIG_IGN);

    int listen_fd = -1;
    int nfds = sd_listen_fds(1);
    if (nfds > 1) {
        shg_log(3, "systemd passed %d sockets; shigusad takes exactly one", nfds);
        return 1;
    }
    if (nfds == 1)
        listen_fd = SD_LISTEN_FDS_START;

    shg_server *srv = NULL;
    if (shg_server_start(&cfg, listen_fd, &srv, &e)) {
        shg_log(3, "cannot start: %s", e.msg);
        sd_notifyf(0, "STATUS=failed: %s", e.msg);
        return 1;
    }
    char ver[17];
    shg_server_model_version(srv, ver);
    if (listen_fd >= 0)
        shg_log(6, "serving model %s on the socket passed by systemd", ver);
    else
        shg_log(6, "serving model %s on %s port %d", ver, cfg.listen_address,
                shg_server_port(srv));
    sd_notifyf(0, "READY=1\nSTATUS=serving model %s on %s:%d", ver,
               listen_fd >= 0 ? "systemd socket" : cfg.listen_address,
               listen_fd >= 0 ? 0 : shg_server_port(srv));

    uint64_t wd_usec = 0;
    int wd = sd_watchdog_enabled(0, &wd_usec) > 0;
    double tick = wd ? (double)wd_usec / 2e6 : 1.0;
    if (tick > 1.0)
        tick = 1.0;
    /* the timers (watchdog, request deadlines) keep their own schedule:
     * whatever signals arrive (a SIGHUP every 0.9 s would otherwise reset a
     * 1 s wait for ever), each wake-up runs those that are due */
    double next_tick = shg_now() + tick;
    int was_stalled = 0;
    for (;;) {
        double wait = next_tick - shg_now();
        if (wait < 0)
            wait = 0;
        struct timespec ts = {(time_t)wait, (long)((wait - (double)(time_t)wait) * 1e9)};
        int sig = sigtimedwait(&set, NULL, &ts);
        if (sig < 0 && errno != EAGAIN && errno != EINTR)
            shg_log(4, "sigtimedwait: %s", strerror(errno));
        if (shg_now() >= next_tick) {
            /* the watchdog says the main loop runs; a worker past its
             * deadline is a separate fault, reported, not a reason for
             * systemd to kill every request in flight */
            if (wd)
                sd_notify(0, "WATCHDOG=1");
            double stalled = shg_server_stalled(srv);
            if (stalled > 0 && !was_stalled)
                shg_log(3, "a synthesis worker is stalled: its job runs %.0f s past its deadline "
                           "and the grace after it (/readyz answers 503)",
                        stalled);
            was_stalled = stalled > 0;
            shg_server_sweep(srv); /* request deadlines */
            next_tick = shg_now() + tick;
        }
        if (sig < 0)
            continue;
        if (sig == SIGHUP) {
            sd_notify(0, "RELOADING=1");
            shg_config next;
            shg_err re;
            shg_err_clear(&re);
            if (build_config(&next, cfgpath, ov, nov, &re)) {
                shg_log(3, "reload refused, configuration unchanged: %s", re.msg);
                shg_server_reload_refused(srv, re.msg);
            } else if (shg_server_reload(srv, &next, &re)) {
                shg_log(3, "reload: model refused, still serving the old one: %s", re.msg);
            } else {
                shg_log(6, "reloaded: serving model %s", shg_server_model_version(srv, ver));
            }
            sd_notifyf(0, "READY=1\nSTATUS=serving model %s", shg_server_model_version(srv, ver));
            continue;
        }
        shg_log(6, "signal %d: stopping after the accepted requests", sig);
        sd_notify(0, "STOPPING=1\nSTATUS=stopping");
        break;
    }
    shg_server_stop(srv, 30.0);
    shg_log(6, "stopped");
    return 0;
}
