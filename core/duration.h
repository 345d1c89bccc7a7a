/*
 * duration.h - state durations from Gaussian duration models (paper eqs.
 * 4-5; SPEC 2.5, 3), computed exactly as hts_engine_API 1.10 does:
 *
 *  default      d_i = max(1, floor(m_i + 1/2))                      (eq. 5)
 *  target L     rho = (L - sum m) / sum s^2; d_i = max(1, floor(m_i + rho s_i^2 + 1/2));
 *               then one frame at a time is added (removed, only where
 *               d_i > 1) to the state whose |rho - (d_i +/- 1 - m_i)/s_i^2|
 *               is least, ties to the earliest state, until sum d = L.
 *               A target below the number of states gives every state 1.
 *  speed s      the target L = sum m / s over the states concerned.
 *  fit L       as target when L >= n; below, the states in the order prio
 *               get one frame each until L are given, the others none
 *               (synthesis drops states of no frames: a label too short for
 *               its states, docs/synthesis.md "Timelines").
 * Pure functions; thread-safe.
 */
#ifndef SHG_DURATION_H
#define SHG_DURATION_H

/* Default durations of n states; returns the total. */
int shg_dur_default(const double *mean, int n, int *d);

/* Durations of n states summing to round(frames) (HTS: (size_t)(frames +
 * 0.5), at least 1); returns the total actually used (n when the target is
 * shorter than one frame per state). */
int shg_dur_target(const double *mean, const double *var, int n, double frames, int *d);

/* Durations of n states summing to exactly L >= 0 frames (above). */
void shg_dur_fit(const double *mean, const double *var, int n, int L, const int *prio, int *d);

#endif
