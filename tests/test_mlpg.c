/* test_mlpg.c - the MLPG solver against two independent references: a dense
 * LAPACKE Cholesky solve of W'U^-1W x = W'U^-1 mu (short sequences) and
 * hts_engine_API 1.10's own HTS_PStreamSet_create (with and without GV). */
#include <lapacke.h>

#include "check.h"
#include "hts_oracle.h"
#include "mlpg.h"
#include "rng.h"

/* Random per-frame pdfs with the boundary rule applied: var = INFINITY
 * (precision 0) where a window reaches outside [0, T). */
static void random_pdfs(const shg_windows *w, int T, int M, uint64_t seed, double *mean,
                        double *var, double *ivar)
{
    shg_rng r;
    shg_rng_seed(&r, seed);
    for (int t = 0; t < T; t++)
        for (int n = 0; n < SHG_NWIN; n++)
            for (int d = 0; d < M; d++) {
                size_t k = ((size_t)t * SHG_NWIN + (size_t)n) * (size_t)M + (size_t)d;
                double scale = n == 0 ? 30 : n == 1 ? 3 : 1;
                mean[k] = scale * shg_rng_normal(&r) + (n == 0 ? 10 * sin(0.05 * t + d) : 0);
                var[k] = (0.2 + 4 * shg_rng_uniform(&r)) * (n == 0 ? 10 : 1);
                int out = t - w->L[n] < 0 || t + w->L[n] >= T;
                if (out && n > 0)
                    var[k] = INFINITY;
                ivar[k] = var[k] == INFINITY ? 0 : 1 / var[k];
            }
}

static void dense_solve(const shg_windows *w, int T, int M, const double *mean, const double *ivar,
                        double *x)
{
    double *A = calloc((size_t)T * T, sizeof *A), *b = calloc((size_t)T, sizeof *b);
    for (int d = 0; d < M; d++) {
        memset(A, 0, (size_t)T * T * sizeof *A);
        memset(b, 0, (size_t)T * sizeof *b);
        /* row (tau, n) of W: w_n(i) at column tau + i */
        for (int tau = 0; tau < T; tau++)
            for (int n = 0; n < SHG_NWIN; n++) {
                size_t k = ((size_t)tau * SHG_NWIN + (size_t)n) * (size_t)M + (size_t)d;
                double p = ivar[k], mu = mean[k];
                int L = w->L[n];
                for (int i = -L; i <= L; i++) {
                    int ci = tau + i;
                    if (ci < 0 || ci >= T)
                        continue;
                    b[ci] += w->w[n][i + L] * p * mu;
                    for (int j = -L; j <= L; j++) {
                        int cj = tau + j;
                        if (cj < 0 || cj >= T)
                            continue;
                        A[(size_t)ci * T + cj] += w->w[n][i + L] * p * w->w[n][j + L];
                    }
                }
            }
        lapack_int info = LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', T, 1, A, T, b, 1);
        CHECK(info == 0, "dposv info %d", (int)info);
        for (int t = 0; t < T; t++)
            x[(size_t)t * M + d] = b[t];
    }
    free(A);
    free(b);
}

static void test_against_dense(void)
{
    shg_windows w;
    shg_windows_default(&w);
    /* also a wider window pair: Δ over 5 frames, Δ² over 3 */
    shg_windows w5 = w;
    shg_err e;
    shg_err_clear(&e);
    shg_windows_parse(&w5, 1, "5 -0.2 -0.1 0 0.1 0.2", &e);
    const shg_windows *ws_list[2] = {&w, &w5};
    int Ts[4] = {1, 2, 7, 60};
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    for (int wi = 0; wi < 2; wi++)
        for (int k = 0; k < 4; k++) {
            int T = Ts[k], M = 5;
            size_t n = (size_t)T * SHG_NWIN * M;
            double *mean = malloc(n * sizeof *mean), *var = malloc(n * sizeof *var),
                   *ivar = malloc(n * sizeof *ivar);
            double *x = malloc((size_t)T * M * sizeof *x), *xr = malloc((size_t)T * M * sizeof *xr);
            random_pdfs(ws_list[wi], T, M, 100 + (uint64_t)k, mean, var, ivar);
            CHECK(shg_mlpg(ws, ws_list[wi], T, M, mean, ivar, NULL, NULL, x, &e) == SHG_OK, "%s",
                  e.msg);
            dense_solve(ws_list[wi], T, M, mean, ivar, xr);
            double re = check_max_rel(x, xr, (size_t)T * M);
            /* tolerance: 1e-10 of the largest value (both are exact solvers;
             * only the rounding order differs) */
            CHECK(re < 1e-10, "windows %d, T = %d: relative error %.3g vs dense", wi, T, re);
            free(mean), free(var), free(ivar), free(x), free(xr);
        }
    shg_mlpg_ws_free(ws);
}

static void test_against_hts(void)
{
    shg_windows w;
    shg_windows_default(&w);
    int Ts[3] = {3, 366, 2000};
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    for (int k = 0; k < 3; k++) {
        int T = Ts[k], M = 45;
        size_t n = (size_t)T * SHG_NWIN * M;
        double *mean = malloc(n * sizeof *mean), *var = malloc(n * sizeof *var),
               *ivar = malloc(n * sizeof *ivar);
        double *x = malloc((size_t)T * M * sizeof *x), *xh = malloc((size_t)T * M * sizeof *xh);
        random_pdfs(&w, T, M, 7 + (uint64_t)k, mean, var, ivar);
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, NULL, NULL, x, &e) == SHG_OK, "%s", e.msg);
        hts_input h;
        CHECK(hts_input_build(&h, &w, T, M, mean, var, NULL, NULL), "hts input");
        CHECK(hts_run(&h, T, M, xh), "HTS_PStreamSet_create");
        double re = check_max_rel(x, xh, (size_t)T * M);
        CHECK(re < 1e-9, "T = %d: relative error %.3g vs hts_engine_API", T, re);
        /* GV: HTS's algorithm, with a GV mean 1.5x the MLPG variance */
        double gvm[45], gvp[45];
        for (int d = 0; d < M; d++) {
            double m = 0, v = 0;
            for (int t = 0; t < T; t++)
                m += x[(size_t)t * M + d];
            m /= T;
            for (int t = 0; t < T; t++)
                v += (x[(size_t)t * M + d] - m) * (x[(size_t)t * M + d] - m);
            gvm[d] = 1.5 * v / T + 1e-3;
            gvp[d] = 1.0 / (0.1 * gvm[d] * gvm[d] + 1e-6);
        }
        hts_input_free(&h);
        if (T >= 10) {
            CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, gvm, gvp, x, &e) == SHG_OK, "%s", e.msg);
            CHECK(hts_input_build(&h, &w, T, M, mean, var, gvm, gvp), "hts input");
            CHECK(hts_run(&h, T, M, xh), "HTS GV");
            re = check_max_rel(x, xh, (size_t)T * M);
            CHECK(re < 1e-9, "GV, T = %d: relative error %.3g vs hts_engine_API", T, re);
            hts_input_free(&h);
        }
        free(mean), free(var), free(ivar), free(x), free(xh);
    }
    shg_mlpg_ws_free(ws);
}

static void test_smooth_and_exact_on_consistent_input(void)
{
    /* If the means are the exact statics and deltas of a trajectory, MLPG
     * returns that trajectory, whatever the variances. */
    shg_windows w;
    shg_windows_default(&w);
    int T = 50, M = 2;
    double x0[100], o[50 * SHG_NFEAT];
    (void)o;
    double mean[50 * 3 * 2], ivar[50 * 3 * 2], x[100];
    for (int t = 0; t < T; t++)
        for (int d = 0; d < M; d++)
            x0[t * M + d] = 40 * sin(0.1 * t + d) + t;
    for (int t = 0; t < T; t++)
        for (int n = 0; n < 3; n++)
            for (int d = 0; d < M; d++) {
                double v = 0;
                int L = w.L[n], out = t - L < 0 || t + L >= T;
                for (int i = -L; i <= L && !out; i++)
                    v += w.w[n][i + L] * x0[(t + i) * M + d];
                mean[(t * 3 + n) * M + d] = v;
                ivar[(t * 3 + n) * M + d] = out ? 0 : 1.0 / (1 + (t % 7) + n);
            }
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    shg_err e;
    CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, NULL, NULL, x, &e) == SHG_OK, "%s", e.msg);
    CHECK(check_max_rel(x, x0, (size_t)T * M) < 1e-12, "recovers the trajectory: %.3g",
          check_max_rel(x, x0, (size_t)T * M));
    shg_mlpg_ws_free(ws);
}

static void test_bad_pivot(void)
{
    shg_windows w;
    shg_windows_default(&w);
    int T = 5, M = 2;
    double mean[30] = {0}, ivar[30];
    for (int k = 0; k < 30; k++)
        ivar[k] = 1;
    /* dimension 1 has no precision at all */
    for (int t = 0; t < T; t++)
        for (int n = 0; n < 3; n++)
            ivar[(t * 3 + n) * M + 1] = 0;
    double x[10];
    for (int k = 0; k < 10; k++)
        x[k] = 7;
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, NULL, NULL, x, &e) == SHG_EINVAL, "refused");
    CHECK(strstr(e.msg, "dimension 1") != NULL, "message: %s", e.msg);
    CHECK(x[0] == 7 && x[9] == 7, "output untouched");
    /* negative precision: also refused, no crash */
    for (int k = 0; k < 30; k++)
        ivar[k] = -1;
    CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, NULL, NULL, x, &e) == SHG_EINVAL, "negative");
    CHECK(shg_mlpg(ws, &w, 0, M, mean, ivar, NULL, NULL, x, &e) == SHG_EINVAL, "T = 0");
    shg_mlpg_ws_free(ws);
}

CHECK_MAIN("mlpg", T(test_against_dense), T(test_against_hts),
           T(test_smooth_and_exact_on_consistent_input), T(test_bad_pivot))
