/* mlpg.c - banded LDL' solution of W'U^-1W x = W'U^-1 mu, all dimensions at once. */
#include "mlpg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BMAX (2 * SHG_WIN_MAXL)

struct shg_mlpg_ws {
    size_t cap; /* T * M elements the arrays hold */
    int capB;
    double *A;   /* T x (B+1) x M: W'U^-1W, then L (j >= 1) and D (j = 0) */
    double *A0;  /* copy of W'U^-1W for GV */
    double *b;   /* T x M: W'U^-1 mu */
    double *g;   /* T x M: forward substitution, GV gradient */
    double *dinv;
};

shg_status shg_mlpg_ws_new(shg_mlpg_ws **out)
{
    *out = calloc(1, sizeof **out);
    return *out ? SHG_OK : SHG_ENOMEM;
}

void shg_mlpg_ws_free(shg_mlpg_ws *ws)
{
    if (!ws)
        return;
    free(ws->A);
    free(ws->A0);
    free(ws->b);
    free(ws->g);
    free(ws->dinv);
    free(ws);
}

static int reserve(shg_mlpg_ws *ws, size_t n, int B)
{
    if (n <= ws->cap && B <= ws->capB)
        return 1;
    size_t nb = n > ws->cap ? n : ws->cap;
    int bb = B > ws->capB ? B : ws->capB;
    double *A = realloc(ws->A, nb * (size_t)(bb + 1) * sizeof *A);
    if (A)
        ws->A = A;
    double *A0 = A ? realloc(ws->A0, nb * (size_t)(bb + 1) * sizeof *A0) : NULL;
    if (A0)
        ws->A0 = A0;
    double *b = A0 ? realloc(ws->b, nb * sizeof *b) : NULL;
    if (b)
        ws->b = b;
    double *g = b ? realloc(ws->g, nb * sizeof *g) : NULL;
    if (g)
        ws->g = g;
    double *di = g ? realloc(ws->dinv, nb * sizeof *di) : NULL;
    if (!di)
        return 0;
    ws->dinv = di;
    ws->cap = nb;
    ws->capB = bb;
    return 1;
}

/* Build W'U^-1W (upper band, A[t][j] = element (t, t+j)) and W'U^-1 mu by
 * scattering each frame's window rows. */
static void build(const shg_windows *win, int T, int M, int B, const double *restrict mean,
                  const double *restrict ivar, double *restrict A, double *restrict b)
{
    size_t row = (size_t)(B + 1) * (size_t)M;
    memset(A, 0, (size_t)T * row * sizeof *A);
    memset(b, 0, (size_t)T * (size_t)M * sizeof *b);
    for (int tau = 0; tau < T; tau++) {
        for (int n = 0; n < SHG_NWIN; n++) {
            const double *restrict p = ivar + ((size_t)tau * SHG_NWIN + (size_t)n) * (size_t)M;
            const double *restrict mu = mean + ((size_t)tau * SHG_NWIN + (size_t)n) * (size_t)M;
            int L = win->L[n];
            for (int i = -L; i <= L; i++) {
                double wi = win->w[n][i + L];
                int t1 = tau + i;
                if (wi == 0.0 || t1 < 0 || t1 >= T)
                    continue;
                double *restrict bt = b + (size_t)t1 * (size_t)M;
                for (int d = 0; d < M; d++)
                    bt[d] += wi * p[d] * mu[d];
                for (int k = i; k <= L; k++) {
                    double wk = win->w[n][k + L];
                    if (wk == 0.0 || tau + k >= T)
                        continue;
                    double c = wi * wk;
                    double *restrict a = A + (size_t)t1 * row + (size_t)(k - i) * (size_t)M;
                    for (int d = 0; d < M; d++)
                        a[d] += c * p[d];
                }
            }
        }
    }
}

/* In-place banded LDL'; returns the first bad (t, d) through *bt, *bd. */
static int factor(int T, int M, int B, double *restrict A, double *restrict dinv, int *bt, int *bd)
{
    size_t row = (size_t)(B + 1) * (size_t)M;
    for (int t = 0; t < T; t++) {
        double *restrict at = A + (size_t)t * row;
        /* D_t = a_t0 - sum_k L(t-k,k)^2 D(t-k) */
        for (int k = 1; k <= B && t - k >= 0; k++) {
            const double *restrict ak = A + (size_t)(t - k) * row;
            const double *restrict lk = ak + (size_t)k * (size_t)M;
            for (int d = 0; d < M; d++)
                at[d] -= lk[d] * lk[d] * ak[d];
        }
        double *restrict di = dinv + (size_t)t * (size_t)M;
        for (int d = 0; d < M; d++) {
            double D = at[d];
            if (!(D > 0.0) || D == INFINITY) {
                *bt = t;
                *bd = d;
                return 0;
            }
            di[d] = 1.0 / D;
        }
        /* L(t,j) = (a_tj - sum_k L(t-k,k) L(t-k,j+k) D(t-k)) / D_t */
        for (int j = 1; j <= B; j++) {
            double *restrict aj = at + (size_t)j * (size_t)M;
            for (int k = 1; j + k <= B && t - k >= 0; k++) {
                const double *restrict ak = A + (size_t)(t - k) * row;
                const double *restrict lk = ak + (size_t)k * (size_t)M;
                const double *restrict ljk = ak + (size_t)(j + k) * (size_t)M;
                for (int d = 0; d < M; d++)
                    aj[d] -= lk[d] * ljk[d] * ak[d];
            }
            for (int d = 0; d < M; d++)
                aj[d] *= di[d];
        }
    }
    return 1;
}

static void substitute(int T, int M, int B, const double *restrict A, const double *restrict dinv,
                       const double *restrict b, double *restrict g, double *restrict x)
{
    size_t row = (size_t)(B + 1) * (size_t)M;
    for (int t = 0; t < T; t++) {
        double *restrict gt = g + (size_t)t * (size_t)M;
        memcpy(gt, b + (size_t)t * (size_t)M, (size_t)M * sizeof *gt);
        for (int k = 1; k <= B && t - k >= 0; k++) {
            const double *restrict lk = A + (size_t)(t - k) * row + (size_t)k * (size_t)M;
            const double *restrict gk = g + (size_t)(t - k) * (size_t)M;
            for (int d = 0; d < M; d++)
                gt[d] -= lk[d] * gk[d];
        }
    }
    for (int t = T - 1; t >= 0; t--) {
        double *restrict xt = x + (size_t)t * (size_t)M;
        const double *restrict gt = g + (size_t)t * (size_t)M;
        const double *restrict di = dinv + (size_t)t * (size_t)M;
        for (int d = 0; d < M; d++)
            xt[d] = gt[d] * di[d];
        for (int k = 1; k <= B && t + k < T; k++) {
            const double *restrict lk = A + (size_t)t * row + (size_t)k * (size_t)M;
            const double *restrict xk = x + (size_t)(t + k) * (size_t)M;
            for (int d = 0; d < M; d++)
                xt[d] -= lk[d] * xk[d];
        }
    }
}

/* hts_engine_API 1.10's GV parameter generation (HTS_PStream_gv_parmgen),
 * for all dimensions at once.  A0 and b hold the unfactored W'U^-1W and
 * W'U^-1 mu; g is scratch; x is the MLPG solution on entry. */
enum { GV_ITER = 5 };
#define GV_STEPINIT 0.1
#define GV_STEPDEC 0.5
#define GV_STEPINC 1.2

static void gv_stats(int T, int M, const double *x, double *mean, double *var)
{
    for (int d = 0; d < M; d++)
        mean[d] = var[d] = 0;
    for (int t = 0; t < T; t++)
        for (int d = 0; d < M; d++)
            mean[d] += x[(size_t)t * M + d];
    for (int d = 0; d < M; d++)
        mean[d] /= T;
    for (int t = 0; t < T; t++)
        for (int d = 0; d < M; d++) {
            double e = x[(size_t)t * M + d] - mean[d];
            var[d] += e * e;
        }
    for (int d = 0; d < M; d++)
        var[d] /= T;
}

static void gv_generate(int T, int M, int B, const double *A0, const double *b,
                        const double *gvm, const double *gvp, double *g, double *x, double *tmp)
{
    double *mean = tmp, *var = tmp + M, *step = tmp + 2 * M, *prev = tmp + 3 * M,
           *hmm = tmp + 4 * M;
    size_t row = (size_t)(B + 1) * (size_t)M;
    gv_stats(T, M, x, mean, var);
    for (int d = 0; d < M; d++) {
        double ratio = sqrt(gvm[d] / var[d]);
        for (int t = 0; t < T; t++) {
            double *v = &x[(size_t)t * M + d];
            *v = ratio * (*v - mean[d]) + mean[d];
        }
        step[d] = GV_STEPINIT;
        prev[d] = 0;
    }
    const double w = 1.0 / ((double)SHG_NWIN * T);
    const double TT = (double)T * (double)T;
    for (int it = 1; it <= GV_ITER; it++) {
        gv_stats(T, M, x, mean, var);
        /* g = (W'U^-1W) x, the symmetric band product */
        for (int t = 0; t < T; t++) {
            double *gt = g + (size_t)t * M;
            const double *a = A0 + (size_t)t * row;
            const double *xt = x + (size_t)t * M;
            for (int d = 0; d < M; d++)
                gt[d] = a[d] * xt[d];
            for (int i = 1; i <= B; i++) {
                if (t + i < T) {
                    const double *ai = a + (size_t)i * M, *xi = x + (size_t)(t + i) * M;
                    for (int d = 0; d < M; d++)
                        gt[d] += ai[d] * xi[d];
                }
                if (t + 1 > i) {
                    const double *ai = A0 + (size_t)(t - i) * row + (size_t)i * M;
                    const double *xi = x + (size_t)(t - i) * M;
                    for (int d = 0; d < M; d++)
                        gt[d] += ai[d] * xi[d];
                }
            }
        }
        for (int d = 0; d < M; d++)
            hmm[d] = 0;
        for (int t = 0; t < T; t++) {
            double *gt = g + (size_t)t * M;
            const double *xt = x + (size_t)t * M, *bt = b + (size_t)t * M;
            const double *a = A0 + (size_t)t * row;
            for (int d = 0; d < M; d++) {
                hmm[d] += w * xt[d] * (bt[d] - 0.5 * gt[d]);
                double e = xt[d] - mean[d];
                double dv = -2.0 * gvp[d] * (var[d] - gvm[d]) / T;
                double h = -w * a[d] - 2.0 / TT * ((T - 1) * gvp[d] * (var[d] - gvm[d]) +
                                                   2.0 * gvp[d] * e * e);
                gt[d] = 1.0 / h * (w * (-gt[d] + bt[d]) + dv * e);
            }
        }
        for (int d = 0; d < M; d++) {
            double gvobj = -0.5 * var[d] * gvp[d] * (var[d] - 2.0 * gvm[d]);
            double obj = -(hmm[d] + gvobj);
            if (it > 1) {
                if (obj > prev[d])
                    step[d] *= GV_STEPDEC;
                if (obj < prev[d])
                    step[d] *= GV_STEPINC;
            }
            prev[d] = obj;
        }
        for (int t = 0; t < T; t++)
            for (int d = 0; d < M; d++)
                x[(size_t)t * M + d] += step[d] * g[(size_t)t * M + d];
    }
}

shg_status shg_mlpg(shg_mlpg_ws *ws, const shg_windows *win, int T, int M, const double *mean,
                    const double *ivar, const double *gv_mean, const double *gv_prec, double *x,
                    shg_err *err)
{
    if (T < 1 || M < 1)
        return shg_errf(err, SHG_EINVAL, "MLPG needs at least one frame and one dimension");
    int Lmax = 0;
    for (int n = 0; n < SHG_NWIN; n++)
        Lmax = win->L[n] > Lmax ? win->L[n] : Lmax;
    int B = 2 * Lmax;
    size_t n = (size_t)T * (size_t)M;
    if (!reserve(ws, n + (size_t)5 * (size_t)M, B))
        return shg_errf(err, SHG_ENOMEM, "out of memory for MLPG of %d frames", T);
    build(win, T, M, B, mean, ivar, ws->A, ws->b);
    int gv = gv_mean && gv_prec;
    if (gv)
        memcpy(ws->A0, ws->A, (size_t)T * (size_t)(B + 1) * (size_t)M * sizeof *ws->A0);
    int bt = 0, bd = 0;
    if (!factor(T, M, B, ws->A, ws->dinv, &bt, &bd))
        return shg_errf(err, SHG_EINVAL,
                        "MLPG: pivot %d of dimension %d is not positive (no observed static "
                        "precision near frame %d)",
                        bt, bd, bt);
    substitute(T, M, B, ws->A, ws->dinv, ws->b, ws->g, x);
    if (gv)
        gv_generate(T, M, B, ws->A0, ws->b, gv_mean, gv_prec, ws->g, x, ws->dinv);
    return SHG_OK;
}
