/*
 * em.h - the EM engine of training (core/train.c's pipeline runs it):
 * Gaussian pools with diagonal covariances, per-stream state pdfs, the
 * forward-backward pass over segments with a band, the accumulators of
 * occupancy and first/second-order sums, and the M-step.  Internal to
 * core/train*.c: not a public header.  Pure computation; a shg_em_ws is
 * owned by one caller.
 */
#ifndef SHG_EM_H
#define SHG_EM_H

#include <stddef.h>

#include "deltas.h"
#include "model.h"

#define SHG_EM_MIN_OCC 1e-6
#define SHG_EM_GAMMA_MIN 1e-8

typedef struct {
    int T;
    double *o;            /* T x SHG_NFEAT */
    unsigned char *valid; /* T */
    int nseg;
    int *start, *end, *label, *ctx, *unit;
    double *dur; /* nseg x SHG_NSTATE: expected state occupancy of the last pass */
    int ok;      /* last pass was feasible */
} shg_em_seq;

typedef struct {
    int n;
    double *mean, *var, *ivar, *ldet; /* n x SHG_STREAM_DIM, n x SHG_STREAM_DIM, n x SHG_STREAM_DIM, n x 3 */
} shg_em_pool;

typedef struct {
    int nunit;
    int *pdf;      /* nunit x SHG_NSTATE x SHG_NSTREAM */
    double *aself; /* nunit x SHG_NSTATE */
    shg_em_pool p[SHG_NSTREAM];
} shg_em_mset;

typedef struct {
    double *occ; /* n x 3 */
    double *sum, *sq;
} shg_em_pacc;

typedef struct {
    shg_em_pacc a[SHG_NSTREAM];
    double *self, *exit; /* nunit x SHG_NSTATE */
    double ll, frames;
} shg_em_accum;

/* Scratch for one forward-backward pass. */
typedef struct {
    size_t cap;
    double *alpha, *beta, *b;
    int *jlo, *width;
    size_t *off;
    int capT;
    int oom; /* set when a pass returned NAN because memory ran out */
} shg_em_ws;


void shg_em_pool_clear(shg_em_pool *p);
int shg_em_pool_alloc(shg_em_pool *p, int n);
void shg_em_pool_refresh(shg_em_pool *p, int id);
void shg_em_mset_clear(shg_em_mset *m);
int shg_em_mset_alloc(shg_em_mset *m, int nunit, const int npdf[SHG_NSTREAM]);
void shg_em_accum_clear(shg_em_accum *a);
int shg_em_accum_alloc(shg_em_accum *a, const shg_em_mset *m);
void shg_em_accum_zero(shg_em_accum *a, const shg_em_mset *m);
double shg_em_stream_ll(const shg_em_pool *p, int id, const double *o, unsigned valid);
double shg_em_state_ll(const shg_em_mset *M, int unit, int i, const double *o, unsigned valid);
void shg_em_add_frame(shg_em_accum *A, const shg_em_mset *M, int unit, int i, const double *o, unsigned valid, double g);
double shg_em_logadd(double a, double b);
int shg_em_ws_reserve(shg_em_ws *w, int R, size_t total);
void shg_em_ws_clear(shg_em_ws *w);
double shg_em_fb(const shg_em_mset *M, shg_em_seq *S, int k0, int k1, int t0, int t1, int W, shg_em_accum *A, shg_em_ws *ws);
void shg_em_mstep(shg_em_mset *M, const shg_em_accum *A, const double *floor, int update_trans);

#endif
