/*
 * em.h - the EM engine of training (core/train.c's pipeline runs it):
 * Gaussian pools with diagonal covariances, per-stream state pdfs, the
 * forward-backward pass over segments with a band, the accumulators of
 * occupancy and first/second-order sums, and the M-step.  Internal to
 * core/train*.c: not a public header.  Pure computation; a workspace is
 * owned by one caller.
 */
#ifndef SHG_EM_H
#define SHG_EM_H

#include <stddef.h>

#include "deltas.h"
#include "model_impl.h"

#define NS SHG_NSTATE
#define NSTR SHG_NSTREAM
#define SD SHG_STREAM_DIM
#define SS SHG_STREAM_STATIC
#define MIN_OCC 1e-6
#define GAMMA_MIN 1e-8

typedef struct {
    int T;
    double *o;            /* T x SHG_NFEAT */
    unsigned char *valid; /* T */
    int nseg;
    int *start, *end, *label, *ctx, *unit;
    double *dur; /* nseg x NS: expected state occupancy of the last pass */
    int ok;      /* last pass was feasible */
} seqdata;

typedef struct {
    int n;
    double *mean, *var, *ivar, *ldet; /* n x SD, n x SD, n x SD, n x 3 */
} pool;

typedef struct {
    int nunit;
    int *pdf;      /* nunit x NS x NSTR */
    double *aself; /* nunit x NS */
    pool p[NSTR];
} mset;

typedef struct {
    double *occ; /* n x 3 */
    double *sum, *sq;
} pacc;

typedef struct {
    pacc a[NSTR];
    double *self, *exit; /* nunit x NS */
    double ll, frames;
} accum;

/* Scratch for one forward-backward pass. */
typedef struct {
    size_t cap;
    double *alpha, *beta, *b;
    int *jlo, *width;
    size_t *off;
    int capT;
    int oom; /* set when a pass returned NAN because memory ran out */
} workspace;


void em_pool_free(pool *p);
int em_pool_alloc(pool *p, int n);
void em_pool_refresh(pool *p, int id);
void em_mset_free(mset *m);
int em_mset_alloc(mset *m, int nunit, const int npdf[NSTR]);
void em_accum_free(accum *a);
int em_accum_alloc(accum *a, const mset *m);
void em_accum_zero(accum *a, const mset *m);
double em_stream_ll(const pool *p, int id, const double *o, unsigned valid);
double em_state_ll(const mset *M, int unit, int i, const double *o, unsigned valid);
void em_add_frame(accum *A, const mset *M, int unit, int i, const double *o, unsigned valid, double g);
double em_logadd(double a, double b);
int em_ws_reserve(workspace *w, int R, size_t total);
void em_ws_free(workspace *w);
double em_fb(const mset *M, seqdata *S, int k0, int k1, int t0, int t1, int W, accum *A, workspace *ws);
void em_mstep(mset *M, const accum *A, const double *floor, int update_trans);

#endif
