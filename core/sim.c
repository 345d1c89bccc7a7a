/* sim.c - the recording-protocol simulator (see sim.h for the model). */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"
#include "hand_separate.h"
#include "hand_volume.h"
#include "pinch.h"
#include "rng.h"
#include "shapes.h"

void shg_sim_default_params(shg_sim_params *p)
{
    /* Calibrated against the real recordings: docs/calibration.md. */
    *p = (shg_sim_params){
        .fps = 30,
        .hold_mean = 1.65, .hold_sd = 0.35, .hold_min = 0.90, .hold_max = 2.60,
        .trans_mean = 0.42, .trans_sd = 0.10, .trans_min = 0.25, .trans_max = 0.75,
        .anticip_min = 0.04, .anticip_max = 0.14,
        .finger_onset_sd = 0.035,
        .finger_speed_sd = 0.12,
        .distal_lag = 0.020,
        .pose_sd_finger = 4.0, .pose_sd_joint = 1.5, .pose_sd_spread = 2.0,
        .coupling = {0.06, 0.12, 0.16},
        .drift_sd = 0.8, .drift_tau = 1.2,
        .tremor_amp = 0.10, .tremor_fmin = 8.0, .tremor_fmax = 11.0,
        .noise_sd = 0.08,
        .label_pos_mean = 0.45, .label_pos_sd = 0.12,
        .label_jitter = 1.5,
    };
}

/* The shapes come from the built-in table (config/shapes.txt, shapes.h):
 * each is a state per finger, whose angles and per-instance spread are the
 * table of shapes.c. */
static shg_shapes *table_get(void)
{
    shg_shapes *t = NULL;
    shg_err e = {0};
    shg_shapes_builtin(&t, &e);
    return t;
}

int shg_sim_label_known(const char *label)
{
    shg_shapes *t = table_get();
    int ok = shg_shapes_find(t, label) != NULL;
    shg_shapes_free(t);
    return ok;
}

shg_status shg_sim_base_pose(const char *label, double pose[SHG_NCHAN])
{
    shg_shapes *t = table_get();
    const shg_shape *s = shg_shapes_find(t, label);
    if (s)
        shg_shape_pose(s, pose);
    shg_shapes_free(t);
    return s ? SHG_OK : SHG_ENOTFOUND;
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static double draw(shg_rng *r, double mean, double sd, double lo, double hi)
{
    return clampd(mean + sd * shg_rng_normal(r), lo, hi);
}

/* Minimum-jerk position profile on [0, 1]. */
static double minjerk(double u)
{
    if (u <= 0)
        return 0;
    if (u >= 1)
        return 1;
    return u * u * u * (10 - 15 * u + 6 * u * u);
}

/* A pinch holds (pinch.h): in the hold of a shape whose thumb pinches,
 * the thumb's tip stays on the index's, whatever the instance's offsets,
 * drift and tremor did to the two fingers; ramped in and out over
 * PINCH_RAMP so the hold starts and ends smoothly. */
#define PINCH_RAMP 0.15 /* s */

/* How much of the pinch to hold at time tt: 1 inside the hold of a label
 * whose thumb pinches (from its arrival, the thumb settling last, to the
 * next label's pre-shaping), ramped over PINCH_RAMP at both ends; 0
 * elsewhere. */
static double pinch_weight(const shg_shape *const *shape, int n, const double *onset,
                           const double *trans, const double *lead, double tt, double end)
{
    for (int k = 0; k < n; k++) {
        if (shape[k]->code[SHG_THUMB] != 'K')
            continue;
        /* a run of pinches holds on through its transitions */
        int k1 = k;
        while (k1 + 1 < n && shape[k1 + 1]->code[SHG_THUMB] == 'K')
            k1++;
        double a = k ? onset[k] + trans[k] + 0.08 : 0, b = end;
        if (k1 + 1 < n)
            b = onset[k1 + 1] - lead[k1 + 1];
        if (tt >= a && tt <= b && b - a >= 2 * PINCH_RAMP)
            return fmin(1, fmin(k ? (tt - a) / PINCH_RAMP : 1,
                                k1 + 1 < n ? (b - tt) / PINCH_RAMP : 1));
        k = k1;
    }
    return 0;
}

typedef struct {
    double onset, dur, amount;
} submove;

#define THUMB_LEAD 0.08 /* s */
#define CONTACT_MARGIN 0.02 /* mm kept between surfaces that touch */

shg_status shg_sim_perform(const shg_sim_params *p, uint64_t seed, const char *const *labels,
                           int n, shg_recording **out, shg_err *err)
{
    *out = NULL;
    if (n < 1)
        return shg_errf(err, SHG_EINVAL, "nothing to perform: the label sequence is empty");
    shg_shapes *table = NULL;
    shg_status st = shg_shapes_builtin(&table, err);
    if (st)
        return st;
    const shg_shape **shape = malloc((size_t)n * sizeof *shape);
    if (!shape) {
        shg_shapes_free(table);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    for (int k = 0; k < n; k++)
        if (!(shape[k] = shg_shapes_find(table, labels[k]))) {
            shg_errf(err, SHG_ENOTFOUND,
                     "the simulator has no shape '%.40s' (the shapes of config/shapes.txt: "
                     "docs/hand-shapes.md)",
                     labels[k]);
            free(shape);
            shg_shapes_free(table);
            return SHG_ENOTFOUND;
        }
    shg_rng rng;
    shg_rng_seed(&rng, seed);
    const shg_skeleton *sk = shg_skeleton_default();
    double *target = malloc((size_t)n * SHG_NCHAN * sizeof *target);
    double *hold = malloc((size_t)n * sizeof *hold);
    double *trans = malloc((size_t)n * sizeof *trans);
    double *onset = malloc((size_t)n * sizeof *onset);
    double *antic = malloc((size_t)n * sizeof *antic);
    double *lead = malloc((size_t)n * sizeof *lead);
    /* per transition and finger: onset offset and duration scale */
    double *f_on = malloc((size_t)n * SHG_NFINGERS * sizeof *f_on);
    double *f_sc = malloc((size_t)n * SHG_NFINGERS * sizeof *f_sc);
    double *clean = NULL;
    shg_recording *r = NULL;
    if (!target || !hold || !trans || !onset || !antic || !lead || !f_on || !f_sc) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto out;
    }

    /* 1. Targets with per-instance variation. */
    for (int k = 0; k < n; k++) {
        double *P = target + (size_t)k * SHG_NCHAN;
        shg_shape_pose(shape[k], P);
        for (int f = 0; f < SHG_NFINGERS; f++) {
            /* the table's sd of the finger's state, relative to 4 degrees
             * (pose_sd_finger's default) */
            double sd;
            shg_state_angles(f, shg_state_of_code(f, shape[k]->code[f]), &sd);
            double df = p->pose_sd_finger * (sd / 4.0) * shg_rng_normal(&rng);
            double ds = p->pose_sd_spread * shg_rng_normal(&rng);
            for (int kk = 0; kk < 3; kk++) {
                int j = 3 * f + kk;
                for (int a = 0; a < 3; a++) {
                    double v = p->pose_sd_joint * shg_rng_normal(&rng);
                    if (a == SHG_AXIS_X)
                        v += df * (kk == 0 ? 1.0 : 0.8);
                    if (a == SHG_AXIS_Z && kk == 0)
                        v += ds;
                    if (a == SHG_AXIS_Y)
                        v *= 0.5;
                    P[3 * j + a] += v;
                }
            }
        }
    }
    /* 2. Timing. */
    double tcur = 0;
    for (int k = 0; k < n; k++) {
        hold[k] = draw(&rng, p->hold_mean, p->hold_sd, p->hold_min, p->hold_max);
        trans[k] = draw(&rng, p->trans_mean, p->trans_sd, p->trans_min, p->trans_max);
        antic[k] = p->anticip_min + (p->anticip_max - p->anticip_min) * shg_rng_uniform(&rng);
        lead[k] = 0.25 + 0.2 * shg_rng_uniform(&rng);
        for (int f = 0; f < SHG_NFINGERS; f++) {
            f_on[k * SHG_NFINGERS + f] = p->finger_onset_sd * shg_rng_normal(&rng);
            f_sc[k * SHG_NFINGERS + f] =
                clampd(1 + p->finger_speed_sd * shg_rng_normal(&rng), 0.6, 1.5);
        }
        /* the thumb's path around the fingers: it opens, and leaves the
         * palm, before the fingers move; it settles over folded fingers,
         * or into the palm, after them */
        if (k > 0) {
            char from = shape[k - 1]->code[SHG_THUMB], to = shape[k]->code[SHG_THUMB];
            if (from != to)
                f_on[k * SHG_NFINGERS + SHG_THUMB] +=
                    (to == 'S' || to == 'A' || from == 'P' || from == 'K') ? -THUMB_LEAD
                                                                           : THUMB_LEAD;
        }
        if (k == 0) {
            onset[0] = 0;
            tcur = hold[0];
        } else {
            onset[k] = tcur;
            tcur += trans[k] + hold[k];
        }
    }
    int T = (int)lround(tcur * p->fps);
    if (T < n * 8) {
        st = shg_errf(err, SHG_EINVAL, "simulated recording too short");
        goto out;
    }
    st = shg_recording_new(T, n, p->fps, &r);
    if (st) {
        shg_errf(err, st, "out of memory for %d frames", T);
        goto out;
    }
    clean = malloc((size_t)T * SHG_NCHAN * sizeof *clean);
    if (!clean) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto out;
    }

    /* 3. Clean trajectory: superposed minimum-jerk submovements. */
    for (int c = 0; c < SHG_NCHAN; c++) {
        int f = c / 9, level = (c / 3) % 3;
        for (int t = 0; t < T; t++)
            clean[(size_t)t * SHG_NCHAN + c] = target[c];
        for (int k = 1; k < n; k++) {
            double delta = target[(size_t)k * SHG_NCHAN + c] - target[(size_t)(k - 1) * SHG_NCHAN + c];
            double prev_end = onset[k - 1] + (k > 1 ? trans[k - 1] : 0);
            double pre_on = onset[k] - lead[k];
            if (pre_on < prev_end)
                pre_on = prev_end;
            submove sm[2] = {
                {pre_on, onset[k] - pre_on + 0.5 * trans[k], antic[k] * delta},
                {onset[k] + f_on[k * SHG_NFINGERS + f] + level * p->distal_lag,
                 trans[k] * f_sc[k * SHG_NFINGERS + f] * (1 + 0.08 * level),
                 (1 - antic[k]) * delta},
            };
            for (int s = 0; s < 2; s++) {
                if (sm[s].dur <= 0)
                    continue;
                int t0 = (int)floor(sm[s].onset * p->fps);
                if (t0 < 0)
                    t0 = 0;
                for (int t = t0; t < T; t++) {
                    double u = (t / p->fps - sm[s].onset) / sm[s].dur;
                    clean[(size_t)t * SHG_NCHAN + c] += sm[s].amount * minjerk(u);
                }
            }
        }
    }
    /* 4. Flexion coupling between neighbouring fingers (index..little). */
    for (int t = 0; t < T; t++) {
        double *x = clean + (size_t)t * SHG_NCHAN;
        for (int level = 0; level < 3; level++) {
            double v[4], w[4];
            for (int i = 0; i < 4; i++)
                v[i] = x[3 * (3 * (i + 1) + level) + SHG_AXIS_X];
            for (int i = 0; i < 4; i++) {
                w[i] = v[i];
                if (i > 0)
                    w[i] += p->coupling[i - 1] * (v[i - 1] - v[i]);
                if (i < 3)
                    w[i] += p->coupling[i] * (v[i + 1] - v[i]);
            }
            for (int i = 0; i < 4; i++)
                x[3 * (3 * (i + 1) + level) + SHG_AXIS_X] = w[i];
        }
    }
    /* 5. Drift, tremor, sensor noise, joint limits. */
    {
        /* Drift: AR(1) x smoothed by a second AR(1) stage y (two equal poles),
         * so it wanders slowly without frame-to-frame roughness.  The gain
         * that gives y the standard deviation drift_sd comes from the
         * stationary covariance of (x, y), found by iterating its recursion. */
        double a = exp(-1.0 / (p->drift_tau * p->fps));
        double vxx = 0, vxy = 0, vyy = 0;
        for (int i = 0; i < 20000; i++) {
            double nxx = a * a * vxx + 1;
            double nxy = a * (a * vxy) + (1 - a) * nxx; /* cov(x_t, y_t), y_t = a y + (1-a) x_t */
            double nyy = a * a * vyy + 2 * a * (1 - a) * (a * vxy) + (1 - a) * (1 - a) * nxx;
            vxx = nxx, vxy = nxy, vyy = nyy;
        }
        double gain = p->drift_sd / sqrt(vyy);
        double dx[SHG_NCHAN], dy[SHG_NCHAN];
        double phase[SHG_NFINGERS], freq[SHG_NFINGERS], amp[SHG_NFINGERS];
        for (int f = 0; f < SHG_NFINGERS; f++) {
            phase[f] = 2 * M_PI * shg_rng_uniform(&rng);
            freq[f] = p->tremor_fmin + (p->tremor_fmax - p->tremor_fmin) * shg_rng_uniform(&rng);
            amp[f] = 1.0;
        }
        for (int c = 0; c < SHG_NCHAN; c++) {
            dx[c] = sqrt(vxx) * shg_rng_normal(&rng);
            dy[c] = vxy / sqrt(vxx) * (dx[c] / sqrt(vxx)) +
                    sqrt(fmax(vyy - vxy * vxy / vxx, 0)) * shg_rng_normal(&rng);
        }
        for (int t = 0; t < T; t++) {
            for (int f = 0; f < SHG_NFINGERS; f++) {
                /* tremor frequency and amplitude wander slowly */
                freq[f] = clampd(freq[f] + 0.05 * shg_rng_normal(&rng), p->tremor_fmin,
                                 p->tremor_fmax);
                amp[f] = clampd(amp[f] + 0.05 * shg_rng_normal(&rng), 0.4, 1.6);
                phase[f] += 2 * M_PI * freq[f] / p->fps;
            }
            for (int c = 0; c < SHG_NCHAN; c++) {
                int f = c / 9, axis = c % 3, level = (c / 3) % 3;
                dx[c] = a * dx[c] + shg_rng_normal(&rng);
                dy[c] = a * dy[c] + (1 - a) * dx[c];
                double drift = gain * dy[c];
                double trem = p->tremor_amp * amp[f] * (axis == SHG_AXIS_X ? 1.0 : 0.4) *
                              (1 + 0.3 * level) * sin(phase[f] + 0.7 * level);
                double v = clean[(size_t)t * SHG_NCHAN + c] + drift * (axis == SHG_AXIS_X ? 1 : 0.5) +
                           trem + p->noise_sd * shg_rng_normal(&rng);
                double lo, hi;
                shg_channel_limits(c, &lo, &hi);
                r->frames[(size_t)t * SHG_NCHAN + c] = clampd(v, lo, hi);
            }
            /* contact: fingers that meet stop at each other's surface
             * (the nearest pose, in degrees, with every clearance >= 0) */
            double *fr = r->frames + (size_t)t * SHG_NCHAN;
            double w = pinch_weight(shape, n, onset, trans, lead, t / p->fps, T / p->fps);
            if (w > 0)
                shg_pinch_hold(sk, fr, w);
            if (shg_hand_separate(sk, fr, CONTACT_MARGIN, NULL) < 0.5 * CONTACT_MARGIN) {
                st = shg_errf(err, SHG_EINVAL,
                              "simulated frame %d cannot be made free of interpenetration", t);
                goto out;
            }
        }
    }
    /* 6. Labels placed by eye: part-way through each transition, jittered. */
    {
        int prev = 0;
        for (int k = 0; k < n; k++) {
            snprintf(r->seg[k].label, SHG_LABEL_MAX, "%s", labels[k]);
            r->seg[k].start = prev;
            int b = T;
            if (k + 1 < n) {
                double u = clampd(p->label_pos_mean + p->label_pos_sd * shg_rng_normal(&rng), 0.15,
                                  0.85);
                double tb = onset[k + 1] + u * trans[k + 1];
                b = (int)lround(tb * p->fps + p->label_jitter * shg_rng_normal(&rng));
                int remaining = n - k - 1;
                if (b < prev + 8)
                    b = prev + 8;
                if (b > T - 8 * remaining)
                    b = T - 8 * remaining;
            }
            r->seg[k].end = b;
            prev = b;
        }
    }
    st = shg_recording_check(r, err);
    if (st)
        goto out;
    *out = r;
    r = NULL;
out:
    shg_recording_free(r);
    free(shape);
    shg_shapes_free(table);
    free(clean);
    free(f_sc);
    free(f_on);
    free(lead);
    free(antic);
    free(onset);
    free(trans);
    free(hold);
    free(target);
    return st;
}

const char *const shg_sim_protocol[SHG_SIM_PROTOCOL_N] = {
    "p", "g", "c", "claw", "0", "bent_flat", "rest", "b", "3", "ily"};

void shg_sim_protocol_sequence(uint64_t seed, int n, const char **labels)
{
    shg_rng rng;
    shg_rng_seed(&rng, seed ^ 0x70726f746fULL);
    int prev = -1;
    for (int k = 0; k < n; k++) {
        int i;
        do
            i = shg_rng_int(&rng, SHG_SIM_PROTOCOL_N);
        while (i == prev);
        labels[k] = shg_sim_protocol[i];
        prev = i;
    }
    /* begin and end at rest */
    labels[0] = labels[1] == shg_sim_protocol[6] ? labels[0] : shg_sim_protocol[6];
    if (labels[n - 2] != shg_sim_protocol[6])
        labels[n - 1] = shg_sim_protocol[6];
}

void shg_sim_train_sequence(uint64_t seed, int n, const char **labels)
{
    static const char *const gcp[3] = {"g", "c", "p"};
    shg_rng rng;
    shg_rng_seed(&rng, seed ^ 0x7472616e73ULL);
    int prev = -1;
    for (int k = 0; k < n; k++) {
        int i;
        do
            i = shg_rng_int(&rng, 3);
        while (i == prev);
        labels[k] = gcp[i];
        prev = i;
    }
}

static shg_status save(shg_recording *r, const char *dir, const char *name, uint64_t seed,
                       const char *protocol, shg_err *err)
{
    char path[4096], meta[512];
    snprintf(meta, sizeof meta,
             "{\"generator\":\"shigusa simulate\",\"protocol\":\"%s\",\"seed\":%llu}", protocol,
             (unsigned long long)seed);
    free(r->meta_json);
    r->meta_json = strdup(meta);
    if (!r->meta_json)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    snprintf(path, sizeof path, "%s/%s", dir, name);
    return shg_recording_save(r, path, 4, err);
}

shg_status shg_sim_write_corpus(const char *dir, uint64_t seed, shg_err *err)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    char train_dir[4096], held_dir[4096];
    snprintf(train_dir, sizeof train_dir, "%s/train", dir);
    snprintf(held_dir, sizeof held_dir, "%s/heldout", dir);
    shg_status st = shg_mkdirs(train_dir, err);
    if (!st)
        st = shg_mkdirs(held_dir, err);
    if (st)
        return st;

    const char *seq[100];
    shg_sim_train_sequence(seed, 100, seq);
    shg_recording *r = NULL;
    st = shg_sim_perform(&p, seed * 1000003ULL + 1, seq, 100, &r, err);
    if (!st)
        st = save(r, train_dir, "train.json", seed, "train: g c p in random order, 100 gestures",
                  err);
    shg_recording_free(r);
    if (st)
        return st;

    /* Held-out: each unseen pattern 10 times, each time between other poses. */
    static const char *const unseen[3] = {"1", "3", "4"};
    static const char *const gcp[3] = {"g", "c", "p"};
    for (int u = 0; u < 3; u++) {
        shg_rng rng;
        shg_rng_seed(&rng, seed * 7919ULL + (uint64_t)u + 17);
        const char *hs[21];
        for (int i = 0; i < 21; i++)
            hs[i] = (i % 2) ? unseen[u] : gcp[shg_rng_int(&rng, 3)];
        char name[64], proto[128];
        snprintf(name, sizeof name, "heldout-%s.json", unseen[u]);
        snprintf(proto, sizeof proto, "held-out: %s performed 10 times between other poses",
                 unseen[u]);
        st = shg_sim_perform(&p, seed * 1000003ULL + 2 + (uint64_t)u, hs, 21, &r, err);
        if (!st)
            st = save(r, held_dir, name, seed, proto, err);
        shg_recording_free(r);
        r = NULL;
        if (st)
            return st;
    }
    /* The shape protocol (docs/hand-shapes.md): its ten shapes, 200
     * gestures in random order, beginning and ending at rest. */
    {
        char pdir[4096];
        snprintf(pdir, sizeof pdir, "%s/protocol", dir);
        if ((st = shg_mkdirs(pdir, err)))
            return st;
        const char *ps[SHG_SIM_PROTOCOL_GESTURES];
        shg_sim_protocol_sequence(seed, SHG_SIM_PROTOCOL_GESTURES, ps);
        st = shg_sim_perform(&p, seed * 1000003ULL + 11, ps, SHG_SIM_PROTOCOL_GESTURES, &r, err);
        if (!st)
            st = save(r, pdir, "protocol.json", seed,
                      "protocol: the ten shapes of the shape protocol, 200 gestures", err);
        shg_recording_free(r);
        r = NULL;
        if (st)
            return st;
    }
    static const char *const g1c34p[6] = {"g", "1", "c", "3", "4", "p"};
    st = shg_sim_perform(&p, seed * 1000003ULL + 9, g1c34p, 6, &r, err);
    if (!st)
        st = save(r, held_dir, "heldout-g1c34p.json", seed, "held-out: g 1 c 3 4 p once", err);
    shg_recording_free(r);
    return st;
}
