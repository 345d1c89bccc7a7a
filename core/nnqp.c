/* nnqp.c - a small non-negative quadratic programme, exactly (nnqp.h). */
#include "nnqp.h"

#include <math.h>

/* Solve G_PP s = h_P (Cholesky of the rows in set P, n of them, with a
 * tiny ridge for redundant rows); 0 when not positive definite. */
static int solve_set(int n, const int *set, double G[][SHG_NNQP_MAXROWS], const double *h, double *s)
{
    double L[SHG_NNQP_MAXROWS][SHG_NNQP_MAXROWS];
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) {
            double v = G[set[i]][set[j]];
            if (i == j)
                v += 1e-12 * (1.0 + G[set[i]][set[i]]);
            for (int k = 0; k < j; k++)
                v -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(v > 0))
                    return 0;
                L[i][i] = sqrt(v);
            } else {
                L[i][j] = v / L[j][j];
            }
        }
    for (int i = 0; i < n; i++) {
        double v = h[set[i]];
        for (int k = 0; k < i; k++)
            v -= L[i][k] * s[k];
        s[i] = v / L[i][i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double v = s[i];
        for (int k = i + 1; k < n; k++)
            v -= L[k][i] * s[k];
        s[i] = v / L[i][i];
    }
    return 1;
}

/* min lam'G lam / 2 - h'lam over lam >= 0 (G positive semidefinite,
 * n <= SHG_NNQP_MAXROWS): the active-set method of Lawson and Hanson's NNLS
 * applied to the quadratic (their algorithm NNLS, ch. 23, with G and h in
 * place of E'E and E'f), exact in finitely many steps. */
void shg_nnqp(int n, double G[][SHG_NNQP_MAXROWS], const double *h, double *lam)
{
    int inset[SHG_NNQP_MAXROWS] = {0}, set[SHG_NNQP_MAXROWS], ns = 0;
    double s[SHG_NNQP_MAXROWS];
    for (int i = 0; i < n; i++)
        lam[i] = 0;
    for (int outer = 0; outer < 3 * n + 10; outer++) {
        int j = -1;
        double best = 1e-10;
        for (int i = 0; i < n; i++) {
            if (inset[i])
                continue;
            double wv = h[i];
            for (int k = 0; k < n; k++)
                wv -= G[i][k] * lam[k];
            if (wv > best * (1.0 + fabs(h[i])) && G[i][i] > 1e-15)
                best = wv, j = i;
        }
        if (j < 0)
            return;
        inset[j] = 1;
        set[ns++] = j;
        for (int inner = 0; inner < 3 * n + 10; inner++) {
            if (!solve_set(ns, set, G, h, s)) { /* dependent: drop the row just added */
                inset[set[--ns]] = 0;
                return;
            }
            int allpos = 1;
            for (int i = 0; i < ns; i++)
                allpos &= s[i] > 0;
            if (allpos) {
                for (int i = 0; i < ns; i++)
                    lam[set[i]] = s[i];
                break;
            }
            double alpha = 1;
            for (int i = 0; i < ns; i++)
                if (s[i] <= 0) {
                    double l = lam[set[i]], a = l / (l - s[i]);
                    if (a < alpha)
                        alpha = a;
                }
            int keep = 0;
            for (int i = 0; i < ns; i++) {
                int r = set[i];
                lam[r] += alpha * (s[i] - lam[r]);
                if (lam[r] > 1e-14)
                    set[keep++] = r;
                else
                    lam[r] = 0, inset[r] = 0;
            }
            ns = keep;
        }
    }
}
