/*
 * nnqp.h - min lam' G lam / 2 - h' lam over lam >= 0, G positive
 * semidefinite and small (n <= SHG_NNQP_MAXROWS): the dual of the nearest
 * pose's linearised step (hand_separate.c).  Exact in finitely many
 * steps (Lawson and Hanson's active-set NNLS applied to the quadratic).
 */
#ifndef SHG_NNQP_H
#define SHG_NNQP_H

#define SHG_NNQP_MAXROWS 64

/* lam (n) receives the minimiser; G is read as G[i][j], i, j < n. */
void shg_nnqp(int n, double G[][SHG_NNQP_MAXROWS], const double *h, double *lam);

#endif
