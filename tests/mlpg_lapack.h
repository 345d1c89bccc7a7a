/* mlpg_lapack.h - MLPG through LAPACK's banded Cholesky solver
 * (LAPACKE_dpbsv), one dimension at a time: the alternative backend that
 * #17 asks to measure against core/mlpg.c (make bench, tests/test_mlpg.c).
 *
 * Same system as core/mlpg.h: W'U^-1W x = W'U^-1 mu with the HTS boundary
 * rule (a dynamic window reaching outside [0, T) has precision 0 there),
 * from per-state pdfs (S x SHG_NWIN x M, dur[s] frames each; dur NULL: one
 * frame each).  The band of each dimension is assembled in LAPACK's
 * column-major lower band storage, kd = 2 max L, and solved in place.  The
 * workspace is the caller's (lp_ws), grown to the largest T seen. */
#ifndef SHG_MLPG_LAPACK_H
#define SHG_MLPG_LAPACK_H

#include <lapacke.h>
#include <stdlib.h>
#include <string.h>

#include "deltas.h"

typedef struct {
    double *ab, *b; /* the band (T x (kd + 1)), the right side (T) */
    int *state;               /* frame -> state */
    size_t cap;
} lp_ws;

static inline void lp_free(lp_ws *w)
{
    free(w->ab), free(w->b), free(w->state);
    memset(w, 0, sizeof *w);
}

/* 0 on success, else LAPACK's info (or -1000 for memory). */
static inline int lp_mlpg_states(lp_ws *w, const shg_windows *win, int S, int M, const int *dur,
                                 const double *mean, const double *ivar, double *x)
{
    int T = 0, Lm = 0;
    for (int s = 0; s < S; s++)
        T += dur ? dur[s] : 1;
    for (int n = 0; n < SHG_NWIN; n++)
        Lm = win->L[n] > Lm ? win->L[n] : Lm;
    int kd = 2 * Lm;
    if ((size_t)T > w->cap) {
        lp_free(w);
        w->ab = malloc((size_t)T * (size_t)(kd + 1) * sizeof *w->ab);
        w->b = malloc((size_t)T * sizeof *w->b);
        w->state = malloc((size_t)T * sizeof *w->state);
        if (!w->ab || !w->b || !w->state)
            return -1000;
        w->cap = (size_t)T;
    }
    for (int s = 0, t = 0; s < S; s++)
        for (int k = 0; k < (dur ? dur[s] : 1); k++)
            w->state[t++] = s;
    for (int m = 0; m < M; m++) {
        memset(w->ab, 0, (size_t)T * (size_t)(kd + 1) * sizeof *w->ab);
        memset(w->b, 0, (size_t)T * sizeof *w->b);
        for (int t = 0; t < T; t++) {
            const double *mu = mean + (size_t)w->state[t] * SHG_NWIN * (size_t)M;
            const double *iv = ivar + (size_t)w->state[t] * SHG_NWIN * (size_t)M;
            for (int n = 0; n < SHG_NWIN; n++) {
                int L = win->L[n];
                if (n > 0 && (t - L < 0 || t + L >= T))
                    continue; /* the boundary rule */
                double p = iv[(size_t)n * (size_t)M + (size_t)m], pm = p * mu[(size_t)n * M + m];
                if (p == 0)
                    continue;
                /* o_t^(n) = sum_i w(i) x_{t+i}: add p w(i) w(j) to A[t+i][t+j] */
                for (int i = -L; i <= L; i++) {
                    double wi = win->w[n][i + L];
                    if (wi == 0)
                        continue;
                    w->b[t + i] += pm * wi;
                    for (int j = i; j <= L; j++) {
                        double wj = win->w[n][j + L];
                        /* A[r][c], c >= r, is A[c][r] of the lower band: in
                         * LAPACK's column-major band storage (ldab = kd + 1)
                         * at ab[r (kd + 1) + (c - r)] */
                        if (wj != 0)
                            w->ab[(size_t)(t + i) * (size_t)(kd + 1) + (size_t)(j - i)] +=
                                p * wi * wj;
                    }
                }
            }
        }
        lapack_int info = LAPACKE_dpbsv(LAPACK_COL_MAJOR, 'L', T, kd, 1, w->ab, kd + 1, w->b, T);
        if (info)
            return (int)info;
        for (int t = 0; t < T; t++)
            x[(size_t)t * (size_t)M + (size_t)m] = w->b[t];
    }
    return 0;
}

#endif
