/*
 * deltas.h - static + dynamic features (SPEC 2.2, paper eq. 1).
 *
 * o_t = [x_t, Δx_t, Δ²x_t] with Δ^(n) x_t = Σ_{i=-L_n..L_n} w^(n)(i) x_{t+i};
 * window 0 is the identity.  Defaults are the HTS windows Δ = (-0.5, 0, 0.5)
 * and Δ² = (1, -2, 1); config/windows/ holds them in HTS's text format
 * "N c_1 ... c_N".
 *
 * Boundary rule (shared by training and generation, and the same as
 * hts_engine_API): a dynamic feature whose window reaches outside [0, T) is
 * *not observed* at that frame.  Training leaves those components out of
 * the likelihood and the statistics; generation gives them precision 0.
 * The static feature is always observed.
 *
 * Feature layout per frame (SHG_NFEAT = 135): window-major within each
 * finger stream, streams in finger order, so stream s occupies
 * [27 s, 27 s + 27): its 9 statics, then their 9 Δ, then their 9 Δ².
 * Thread-safe (pure functions).
 */
#ifndef SHG_DELTAS_H
#define SHG_DELTAS_H

#include "hand.h"
#include "shg_status.h"

#define SHG_NWIN 3                 /* static, Δ, Δ² */
#define SHG_WIN_MAXL 4             /* half-width cap of a window */
#define SHG_STREAM_STATIC 9        /* angles per finger */
#define SHG_STREAM_DIM 27          /* 9 angles x 3 windows */
#define SHG_NSTREAM SHG_NFINGERS   /* one stream per finger */
#define SHG_NFEAT (SHG_NSTREAM * SHG_STREAM_DIM)

typedef struct {
    int L[SHG_NWIN];                        /* half-widths; L[0] = 0 */
    double w[SHG_NWIN][2 * SHG_WIN_MAXL + 1]; /* w[n][i + L[n]] = w^(n)(i) */
} shg_windows;

/* The HTS default windows. */
void shg_windows_default(shg_windows *w);

/* Parse one window in HTS text form ("3 -0.5 0 0.5": count, then an odd
 * number of coefficients, centre in the middle) into window n (1 or 2). */
shg_status shg_windows_parse(shg_windows *w, int n, const char *text, shg_err *err);

/* Load config/windows-style files for Δ and Δ² (either may be NULL to keep
 * the current one). */
shg_status shg_windows_load(shg_windows *w, const char *delta_path, const char *accel_path,
                            shg_err *err);

/* Feature index of (stream s, window n, static component k in 0..8). */
static inline int shg_feat_index(int s, int n, int k)
{
    return s * SHG_STREAM_DIM + n * SHG_STREAM_STATIC + k;
}
/* Feature index of channel c under window n. */
static inline int shg_feat_of_channel(int c, int n)
{
    return shg_feat_index(c / 9, n, c % 9);
}

/* Compute o (T x SHG_NFEAT) from x (T x SHG_NCHAN).  valid (T entries, may
 * be NULL) receives a bit mask per frame: bit n set when window n is
 * observed at that frame (bit 0 always). */
void shg_features(const shg_windows *w, const double *x, int T, double *o, unsigned char *valid);

#endif
