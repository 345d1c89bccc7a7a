/*
 * sim.h - deterministic hand-motion simulator following the paper's
 * recording protocol (SPEC 2.6, 4).
 *
 * A performance of a label sequence is built as a person would move:
 *  - per-instance pose targets: the pattern's base pose plus per-finger and
 *    per-joint variation;
 *  - transitions as superposed minimum-jerk submovements (bell-shaped
 *    velocity): a small anticipatory pre-shaping toward the next pattern
 *    during the hold, then the main movement;
 *  - hold and transition times drawn per gesture; each finger starts a
 *    little early or late and moves a little faster or slower than the
 *    others, distal joints lag the proximal ones;
 *  - flexion coupling between neighbouring fingers (enslaving);
 *  - slow postural drift, 8-11 Hz physiological tremor and sensor noise;
 *  - results kept inside the joint limits of hand.h;
 *  - label boundaries placed part-way through each transition with jitter,
 *    as a person marking segments by eye would.
 * Same parameters and seed give the same bytes.  docs/simulator.md lists
 * every constant and docs/calibration.md compares the output with real
 * recordings.  Thread-safe (no global state).
 */
#ifndef SHG_SIM_H
#define SHG_SIM_H

#include <stdint.h>

#include "recording.h"
#include "shg_status.h"

typedef struct {
    double fps;                 /* 30 */
    double hold_mean, hold_sd;  /* seconds a pose is held */
    double hold_min, hold_max;
    double trans_mean, trans_sd; /* seconds a transition takes */
    double trans_min, trans_max;
    double anticip_min, anticip_max; /* fraction of the change made as pre-shaping */
    double finger_onset_sd;     /* s, per finger and transition */
    double finger_speed_sd;     /* relative duration spread per finger */
    double distal_lag;          /* s added per joint level (MCP -> PIP -> DIP) */
    double pose_sd_finger;      /* deg, per-instance flexion offset of a finger */
    double pose_sd_joint;       /* deg, per-instance offset of one channel */
    double pose_sd_spread;      /* deg, per-instance abduction offset */
    double coupling[3];         /* index-middle, middle-ring, ring-little flexion coupling */
    double drift_sd, drift_tau; /* deg, s: postural drift (AR(1)) */
    double tremor_amp;          /* deg on flexion channels */
    double tremor_fmin, tremor_fmax; /* Hz */
    double noise_sd;            /* deg, sensor noise */
    double label_pos_mean, label_pos_sd; /* boundary position within the transition (0..1) */
    double label_jitter;        /* frames, sd of the labeller's placement error */
} shg_sim_params;

/* Fill p with the calibrated defaults (docs/simulator.md). */
void shg_sim_default_params(shg_sim_params *p);

/* The shapes the simulator knows: those of the built-in table (shapes.h). */
int shg_sim_label_known(const char *label);

/* Base pose (45 angles, degrees) of a known pattern; SHG_ENOTFOUND otherwise. */
shg_status shg_sim_base_pose(const char *label, double pose[SHG_NCHAN]);

/* Perform labels[0..n-1] once: a new labelled recording in *out. */
shg_status shg_sim_perform(const shg_sim_params *p, uint64_t seed, const char *const *labels,
                           int n, shg_recording **out, shg_err *err);

/* Write the protocol corpus under dir (created if needed):
 *   dir/train/train.json           100 gestures of g, c, p in random order
 *   dir/heldout/heldout-1.json     1 performed 10 times between other poses
 *   dir/heldout/heldout-3.json, dir/heldout/heldout-4.json   likewise
 *   dir/heldout/heldout-g1c34p.json  the sequence g 1 c 3 4 p once
 *   dir/protocol/protocol.json     the shape protocol: 200 gestures
 * Files are replaced atomically. */
shg_status shg_sim_write_corpus(const char *dir, uint64_t seed, shg_err *err);

/* The shape protocol (docs/hand-shapes.md): ten shapes that show every
 * state of every finger, and its label sequence (n gestures, no shape twice
 * in a row, beginning and ending at rest). */
#define SHG_SIM_PROTOCOL_N 10
#define SHG_SIM_PROTOCOL_GESTURES 200
extern const char *const shg_sim_protocol[SHG_SIM_PROTOCOL_N];
void shg_sim_protocol_sequence(uint64_t seed, int n, const char **labels);

/* The training label sequence of shg_sim_write_corpus (n = 100 gestures,
 * no pattern twice in a row); labels point to static strings. */
void shg_sim_train_sequence(uint64_t seed, int n, const char **labels);

#endif
