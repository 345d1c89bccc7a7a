/* vmc_play.c - shigusa play --vmc: the frames sent live to a VMC-protocol
 * receiver over OSC/UDP with liblo, one bundle a frame at the result's fps
 * (proto/vmc.h says what is in it).
 *
 * Frame k leaves at t0 + k / fps on CLOCK_MONOTONIC (an absolute sleep,
 * so that late wake-ups do not add up: no drift over a long gesture).
 * Each bundle: a /VMC/Ext/Bone/Pos per finger joint (15 a hand, 30 with
 * both), then /VMC/Ext/OK 1 (a model is loaded) and /VMC/Ext/T, the
 * seconds since the first frame (the receivers' clock for the sender). */
#include <errno.h>
#include <jansson.h>
#include <lo/lo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "vmc.h"

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void sleep_until(double t)
{
    struct timespec ts;
    ts.tv_sec = (time_t)t;
    ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
    if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec++;
        ts.tv_nsec -= 1000000000L;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
        ;
}

/* HOST:PORT, [V6]:PORT: 0, or 1 with e set */
static int split_target(const char *target, char *host, size_t cap, char *port, shg_err *e)
{
    const char *colon = strrchr(target, ':');
    const char *h = target;
    size_t hl = colon ? (size_t)(colon - target) : 0;
    if (hl >= 2 && h[0] == '[' && h[hl - 1] == ']') {
        h++;
        hl -= 2;
    }
    long pn = 0;
    char *end = NULL;
    if (colon) {
        errno = 0;
        pn = strtol(colon + 1, &end, 10);
    }
    if (!colon || hl == 0 || hl >= cap || !end || *end || errno || pn < 1 || pn > 65535) {
        shg_errf(e, SHG_EINVAL, "--vmc needs HOST:PORT (e.g. 127.0.0.1:39539), not '%s'", target);
        return 1;
    }
    memcpy(host, h, hl);
    host[hl] = '\0';
    snprintf(port, 8, "%ld", pn);
    return 0;
}

static int add_bones(lo_bundle b, const shg_rig *rig, int side, const double *angles)
{
    shg_vmc_bone bones[SHG_NJOINTS];
    shg_vmc_bones(rig, side, shg_skeleton_default(), angles, bones);
    for (int j = 0; j < SHG_NJOINTS; j++) {
        lo_message m = lo_message_new();
        if (!m)
            return 1;
        lo_message_add_string(m, bones[j].name);
        for (int k = 0; k < 3; k++)
            lo_message_add_float(m, bones[j].pos[k]);
        for (int k = 0; k < 4; k++)
            lo_message_add_float(m, bones[j].rot[k]);
        if (lo_bundle_add_message(b, "/VMC/Ext/Bone/Pos", m)) {
            lo_message_free(m);
            return 1;
        }
    }
    return 0;
}

/* A message of one int32 (is_int) or float32 v at path, into b: 0, or 1
 * (out of memory: the message is freed) */
static int add_scalar(lo_bundle b, const char *path, int is_int, double v)
{
    lo_message m = lo_message_new();
    if (!m)
        return 1;
    if (is_int)
        lo_message_add_int32(m, (int32_t)v);
    else
        lo_message_add_float(m, (float)v);
    if (lo_bundle_add_message(b, path, m)) {
        lo_message_free(m);
        return 1;
    }
    return 0;
}

/* One frame's bundle: nh hands (side[k], 45 angles ang[k]), OK, T = tsec.
 * 0 sent, 1 out of memory (e set), 2 not sent (no receiver yet: UDP). */
static int send_frame(lo_address a, const shg_rig *rig, int nh, const int side[2],
                      const double *ang[2], double tsec, shg_err *e)
{
    lo_bundle b = lo_bundle_new(LO_TT_IMMEDIATE);
    int rc = !b;
    for (int k = 0; k < nh && !rc; k++)
        rc = add_bones(b, rig, side[k], ang[k]);
    rc = rc || add_scalar(b, "/VMC/Ext/OK", 1, 1) || add_scalar(b, "/VMC/Ext/T", 0, tsec);
    if (rc)
        shg_errf(e, SHG_ENOMEM, "out of memory building a frame's bundle");
    else if (lo_send_bundle(a, b) < 0)
        rc = 2;
    if (b)
        lo_bundle_free_recursive(b);
    return rc;
}

static lo_address open_target(const char *target, char host[256], char port[8], shg_err *e)
{
    if (split_target(target, host, 256, port, e))
        return NULL;
    lo_address a = lo_address_new(host, port);
    if (!a)
        shg_errf(e, SHG_EINVAL, "--vmc: cannot make an OSC address of %s port %s", host, port);
    return a;
}

int cli_vmc_play(const char *target, const shg_synth_result *res, const shg_synth_result *lres,
                 const shg_rig *rig, int hand, shg_err *e)
{
    char host[256], port[8];
    lo_address a = open_target(target, host, port, e);
    if (!a)
        return 1;
    int T = res->nframes;
    if (lres && lres->nframes > T)
        T = lres->nframes;
    double fps = res->fps, t0 = mono() + 0.001;
    int rc = 0, lost = 0;
    fprintf(stderr, "play: %d frames (%.2f s at %g fps) to osc.udp://%s:%s\n", T, T / fps, fps,
            host, port);
    const shg_synth_result *hr[2] = {res, lres};
    int side[2] = {lres ? SHG_HAND_RIGHT : hand, SHG_HAND_LEFT};
    for (int t = 0; t < T && rc != 1; t++) {
        sleep_until(t0 + t / fps);
        const double *ang[2];
        for (int k = 0; k < (lres ? 2 : 1); k++) /* the shorter hand waits in its last pose */
            ang[k] = hr[k]->angles +
                     (size_t)(t < hr[k]->nframes ? t : hr[k]->nframes - 1) * SHG_NCHAN;
        rc = send_frame(a, rig, lres ? 2 : 1, side, ang, mono() - t0, e);
        lost += rc == 2;
    }
    if (rc != 1 && lost == T) {
        shg_errf(e, SHG_EIO, "--vmc: no frame could be sent to %s:%s (%s)", host, port,
                 lo_address_errstr(a));
        rc = 1;
    } else if (rc != 1) {
        fprintf(stderr, "play: sent %d of %d frames in %.2f s\n", T - lost, T, mono() - t0);
        rc = 0;
    }
    lo_address_free(a);
    return rc;
}

int cli_vmc_from(const char *target, const char *path, const shg_rig *rig, int hand, shg_err *e)
{
    FILE *in = strcmp(path, "-") ? fopen(path, "r") : stdin;
    if (!in) {
        shg_errf(e, SHG_EIO, "cannot open %s: %s", path, strerror(errno));
        return 1;
    }
    char host[256], port[8];
    lo_address a = open_target(target, host, port, e);
    if (!a) {
        if (in != stdin)
            fclose(in);
        return 1;
    }
    double fps = 0, t0 = 0;
    long first = -1, sent = 0, lost = 0, line = 0;
    int rc = 0, done = 0;
    char *buf = NULL;
    size_t cap = 0;
    ssize_t n;
    while (!rc && !done && (n = getline(&buf, &cap, in)) > 0) {
        line++;
        if (n > (1 << 20)) {
            rc = 1;
            shg_errf(e, SHG_ELIMIT, "%s line %ld: longer than 1 MiB", path, line);
            break;
        }
        json_error_t je;
        json_t *o = json_loadb(buf, (size_t)n, 0, &je);
        if (!json_is_object(o)) {
            if (buf[0] == '\n' || buf[0] == ':') { /* a blank or a comment line: not a frame */
                json_decref(o);
                continue;
            }
            rc = 1;
            shg_errf(e, SHG_EPARSE, "%s line %ld: not a JSON object (an ndjson stream is expected: "
                                    "-f ndjson, or a session's stream)",
                     path, line);
            json_decref(o);
            break;
        }
        const json_t *fr = json_object_get(o, "frame"), *an = json_object_get(o, "angles");
        if (json_is_number(json_object_get(o, "fps"))) {
            fps = json_number_value(json_object_get(o, "fps"));
        } else if (json_is_true(json_object_get(o, "end"))) {
            done = 1;
        } else if (json_is_integer(fr) && json_is_array(an)) {
            double ang[SHG_NCHAN];
            int ok = fps > 0 && fps <= 1000 && json_array_size(an) == SHG_NCHAN;
            for (int c = 0; ok && c < SHG_NCHAN; c++) {
                const json_t *v = json_array_get(an, (size_t)c);
                ok = json_is_number(v) && isfinite(ang[c] = json_number_value(v));
            }
            if (!ok) {
                rc = 1;
                shg_errf(e, SHG_EPARSE, "%s line %ld: a frame needs the head's fps before it and "
                                        "45 finite angles",
                         path, line);
            } else {
                long k = (long)json_integer_value(fr);
                if (first < 0) {
                    first = k;
                    t0 = mono() + 0.001;
                }
                double due = t0 + (double)(k - first) / fps;
                if (due > mono())
                    sleep_until(due); /* a frame that came late goes at once */
                if (hand == SHG_HAND_LEFT) /* the stream has the left hand's own angles */
                    shg_mirror_angles(ang, ang, 1);
                const double *ap[2] = {ang, NULL};
                int side[2] = {hand, SHG_HAND_LEFT};
                int r = send_frame(a, rig, 1, side, ap, mono() - t0, e);
                rc = r == 1;
                sent += r == 0;
                lost += r == 2;
            }
        }
        json_decref(o);
    }
    free(buf);
    if (in != stdin)
        fclose(in);
    if (!rc)
        fprintf(stderr, "play: sent %ld frames (%ld not delivered) from %s\n", sent, lost, path);
    lo_address_free(a);
    return rc;
}
