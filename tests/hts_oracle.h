/*
 * hts_oracle.h - hts_engine_API 1.10 (Debian libhtsengine-dev) as an
 * independent MLPG reference: one HTS "state" per frame with duration 1
 * turns HTS_PStreamSet_create into MLPG (and GV generation) for any
 * per-frame means and variances (../shared/FIELD-NOTES.md).  Used by the
 * agreement test and the benchmark, never by the product.
 */
#ifndef SHG_HTS_ORACLE_H
#define SHG_HTS_ORACLE_H

#include <HTS_engine.h>
#include <stdlib.h>
#include <string.h>

#include "deltas.h"

/* Exported by libHTSEngine but declared only in its internal header. */
void HTS_PStreamSet_initialize(HTS_PStreamSet *pss);
HTS_Boolean HTS_PStreamSet_create(HTS_PStreamSet *pss, HTS_SStreamSet *sss, double *msd_threshold,
                                  double *gv_weight);
void HTS_PStreamSet_clear(HTS_PStreamSet *pss);

typedef struct {
    HTS_SStreamSet sss;
    HTS_SStream sst;
    double *meanbuf, *varibuf;
    int lw[SHG_NWIN], rw[SHG_NWIN];
    double *coef[SHG_NWIN];
    double coefbuf[SHG_NWIN][2 * SHG_WIN_MAXL + 1];
    size_t *dur;
    double gvm[64], gvv[64];
    HTS_Boolean *gvs;
} hts_input;

/* S states lasting dur[s] frames (dur NULL: one frame each); mean/var:
 * S x SHG_NWIN x M in shigusa's layout; var < 0 or inf means "not
 * observed" (HTS treats variances >= 1e19 as precision 0). */
static inline int hts_input_build_states(hts_input *h, const shg_windows *win, int S, int M,
                                         const int *dur, const double *mean, const double *var,
                                         const double *gv_mean, const double *gv_prec)
{
    int T = S;
    memset(h, 0, sizeof *h);
    size_t V = (size_t)M * SHG_NWIN;
    h->meanbuf = malloc((size_t)T * V * sizeof(double));
    h->varibuf = malloc((size_t)T * V * sizeof(double));
    h->sst.mean = malloc((size_t)T * sizeof(double *));
    h->sst.vari = malloc((size_t)T * sizeof(double *));
    h->dur = malloc((size_t)T * sizeof(size_t));
    h->gvs = malloc((size_t)T);
    if (!h->meanbuf || !h->varibuf || !h->sst.mean || !h->sst.vari || !h->dur || !h->gvs)
        return 0;
    size_t maxw = 0;
    for (int n = 0; n < SHG_NWIN; n++) {
        int L = win->L[n];
        h->lw[n] = -L;
        h->rw[n] = L;
        memcpy(h->coefbuf[n], win->w[n], (size_t)(2 * L + 1) * sizeof(double));
        h->coef[n] = h->coefbuf[n] + L; /* HTS indexes coefficients by shift */
        if ((size_t)L > maxw)
            maxw = (size_t)L;
    }
    for (int t = 0; t < T; t++) {
        h->sst.mean[t] = h->meanbuf + (size_t)t * V;
        h->sst.vari[t] = h->varibuf + (size_t)t * V;
        /* both layouts are window-major: [window][dim] */
        memcpy(h->sst.mean[t], mean + (size_t)t * V, V * sizeof(double));
        for (size_t k = 0; k < V; k++) {
            double v = var[(size_t)t * V + k];
            h->sst.vari[t][k] = (v < 0 || v == INFINITY) ? 1e30 : v;
        }
        h->dur[t] = dur ? (size_t)dur[t] : 1;
        h->gvs[t] = 1;
    }
    size_t frames = 0;
    for (int t = 0; t < T; t++)
        frames += h->dur[t];
    h->sst.vector_length = (size_t)M;
    h->sst.msd = NULL;
    h->sst.win_size = SHG_NWIN;
    h->sst.win_l_width = h->lw;
    h->sst.win_r_width = h->rw;
    h->sst.win_coefficient = h->coef;
    h->sst.win_max_width = maxw;
    if (gv_mean && M <= 64) {
        memcpy(h->gvm, gv_mean, (size_t)M * sizeof(double));
        memcpy(h->gvv, gv_prec, (size_t)M * sizeof(double)); /* HTS keeps GV precisions */
        h->sst.gv_mean = h->gvm;
        h->sst.gv_vari = h->gvv;
        h->sst.gv_switch = h->gvs;
    }
    h->sss.sstream = &h->sst;
    h->sss.nstream = 1;
    h->sss.nstate = 1;
    h->sss.duration = h->dur;
    h->sss.total_state = (size_t)T;
    h->sss.total_frame = frames;
    return 1;
}

/* One pdf per frame. */
static inline int hts_input_build(hts_input *h, const shg_windows *win, int T, int M,
                                  const double *mean, const double *var, const double *gv_mean,
                                  const double *gv_prec)
{
    return hts_input_build_states(h, win, T, M, NULL, mean, var, gv_mean, gv_prec);
}

/* Run HTS's MLPG on the built input; x receives T x M. */
static inline int hts_run(hts_input *h, int T, int M, double *x)
{
    HTS_PStreamSet pss;
    HTS_PStreamSet_initialize(&pss);
    double msd = 0.5, gvw = 1.0;
    if (!HTS_PStreamSet_create(&pss, &h->sss, &msd, &gvw))
        return 0;
    for (int t = 0; t < T; t++)
        for (int d = 0; d < M; d++)
            x[(size_t)t * M + d] = pss.pstream[0].par[t][d];
    HTS_PStreamSet_clear(&pss);
    return 1;
}

static inline void hts_input_free(hts_input *h)
{
    free(h->meanbuf);
    free(h->varibuf);
    free(h->sst.mean);
    free(h->sst.vari);
    free(h->dur);
    free(h->gvs);
}

#endif
