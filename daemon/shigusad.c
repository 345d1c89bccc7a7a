/*
 * shigusad.c - the shigusa daemon: configuration, systemd integration,
 * signals and lifecycle around the HTTP server (server.h).
 *
 * Signals are blocked in every thread and taken synchronously by the main
 * thread with sigtimedwait: SIGTERM/SIGINT drain and exit 0, SIGHUP
 * reloads (configuration and model, build-then-swap).  Between signals the
 * main thread feeds the systemd watchdog, but only while the worker pool
 * makes progress.
 *
 *   shigusad [-c FILE] [-t] [--print-config] [-p PORT] [-l ADDR] [-m MODEL]
 *            [-w WORKERS] [--set KEY=VALUE]...
 * Exit status: 0 clean stop or config OK, 1 failure, 2 usage.
 */
#include <errno.h>
#include <getopt.h>
#include <malloc.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <systemd/sd-daemon.h>
#include <time.h>

#include "config.h"
#include "server.h"

#define VERSION "0.1.0"

static void usage(FILE *o)
{
    fprintf(o,
            "usage: shigusad [OPTIONS]\n\n"
            "HTTP/JSON hand-gesture synthesis daemon (docs/daemon.md).\n\n"
            "  -c, --config FILE     configuration file (default: none, built-in defaults)\n"
            "  -t, --test            check the configuration (and the model file) and exit\n"
            "      --print-config    print every key with its current value and help\n"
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

int main(int argc, char **argv)
{
    static const struct option opts[] = {{"config", required_argument, 0, 'c'},
                                         {"test", no_argument, 0, 't'},
                                         {"print-config", no_argument, 0, 'P'},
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
        case 'P':
            print = 1;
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
        return test ? 1 : 1;
    }
    if (print) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 20);
        shg_config_print(&cfg, &b);
        fwrite(b.data, 1, b.len, stdout);
        shg_dbuf_free(&b);
        return 0;
    }
    if (test) {
        printf("shigusad: configuration %s is valid\n", cfgpath ? cfgpath : "(defaults)");
        return 0;
    }

    /* responses are 50 kB - 1 MB: keep them on the heap instead of a fresh
     * mmap per request, and keep up to 8 MB of freed heap instead of giving
     * it back and faulting it in again for the next response.  Uncached f32
     * 5200 -> 9400 req/s; RSS settles about 6 MB higher and stays flat
     * (scripts/bench-http.sh prints it after every round). */
    mallopt(M_MMAP_THRESHOLD, 4 << 20);
    mallopt(M_TRIM_THRESHOLD, 8 << 20);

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
    for (;;) {
        struct timespec ts = {(time_t)tick, (long)((tick - (double)(time_t)tick) * 1e9)};
        int sig = sigtimedwait(&set, NULL, &ts);
        if (sig < 0) {
            if (errno != EAGAIN && errno != EINTR)
                shg_log(4, "sigtimedwait: %s", strerror(errno));
            if (wd && shg_server_progressing(srv, (double)wd_usec / 2e6))
                sd_notify(0, "WATCHDOG=1");
            continue;
        }
        if (sig == SIGHUP) {
            sd_notify(0, "RELOADING=1");
            shg_config next;
            shg_err re;
            shg_err_clear(&re);
            if (build_config(&next, cfgpath, ov, nov, &re)) {
                shg_log(3, "reload refused, configuration unchanged: %s", re.msg);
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
