/* test_mlpg.c - the MLPG solver against two independent references: a dense
 * LAPACKE Cholesky solve of W'U^-1W x = W'U^-1 mu (short sequences) and
 * hts_engine_API 1.10's own HTS_PStreamSet_create (with and without GV). */
#include <lapacke.h>

#include "mlpg_lapack.h"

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

/* Dense W'U^-1W (T x T, row-major) and W'U^-1 mu of dimension d. */
static void dense_system(const shg_windows *w, int T, int M, int d, const double *mean,
                         const double *ivar, double *A, double *b)
{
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
}

/* The dense solution; with fix (T x M, NAN = free) the held entries are
 * eliminated: A_ff x_f = b_f - A_fh x_h over the free rows f. */
static void dense_solve_fixed(const shg_windows *w, int T, int M, const double *mean,
                              const double *ivar, const double *fix, double *x)
{
    double *A = calloc((size_t)T * T, sizeof *A), *b = calloc((size_t)T, sizeof *b);
    double *Af = calloc((size_t)T * T, sizeof *Af), *bf = calloc((size_t)T, sizeof *bf);
    int *fr = malloc((size_t)T * sizeof *fr);
    for (int d = 0; d < M; d++) {
        dense_system(w, T, M, d, mean, ivar, A, b);
        int nf = 0;
        for (int t = 0; t < T; t++)
            if (!fix || isnan(fix[(size_t)t * M + d]))
                fr[nf++] = t;
        for (int i = 0; i < nf; i++) {
            bf[i] = b[fr[i]];
            for (int t = 0; t < T; t++)
                if (fix && !isnan(fix[(size_t)t * M + d]))
                    bf[i] -= A[(size_t)fr[i] * T + t] * fix[(size_t)t * M + d];
            for (int j = 0; j < nf; j++)
                Af[(size_t)i * nf + j] = A[(size_t)fr[i] * T + fr[j]];
        }
        if (nf > 0) {
            lapack_int info = LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', nf, 1, Af, nf, bf, 1);
            CHECK(info == 0, "dposv info %d", (int)info);
        }
        for (int t = 0; t < T; t++)
            x[(size_t)t * M + d] = fix && !isnan(fix[(size_t)t * M + d]) ? fix[(size_t)t * M + d] : 0;
        for (int i = 0; i < nf; i++)
            x[(size_t)fr[i] * M + d] = bf[i];
    }
    free(A), free(b), free(Af), free(bf), free(fr);
}

static void dense_solve(const shg_windows *w, int T, int M, const double *mean, const double *ivar,
                        double *x)
{
    dense_solve_fixed(w, T, M, mean, ivar, NULL, x);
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
    /* every remainder of M by the 4 lanes (the solver's last group of
     * lanes is read from inside the rows, or from padded copies below 4) */
    int Ms[7] = {1, 3, 4, 5, 6, 7, 45};
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    for (int wi = 0; wi < 2; wi++)
        for (int k = 0; k < 4 * 7; k++) {
            int T = Ts[k % 4], M = Ms[k / 4];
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
            CHECK(re < 1e-10, "windows %d, T = %d, M = %d: relative error %.3g vs dense", wi, T,
                  M, re);
            free(mean), free(var), free(ivar), free(x), free(xr);
        }
    shg_mlpg_ws_free(ws);
}

/* Per-state pdfs with durations (as synthesis calls the solver): the
 * solver reads them through the states (short states: in place; longer
 * ones: padded copies and one cached row per state) against the dense
 * solve of the same pdfs repeated frame by frame. */
static void test_states_against_dense(void)
{
    shg_windows w;
    shg_windows_default(&w);
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    shg_err e;
    shg_err_clear(&e);
    static const int durs[3][6] = {{1, 1, 1, 1, 1, 1}, {1, 2, 1, 3, 1, 1}, {4, 7, 2, 9, 3, 5}};
    int Ms[3] = {2, 5, 45};
    for (int di = 0; di < 3; di++)
        for (int mi = 0; mi < 3; mi++) {
            int S = 24, M = Ms[mi], dur[24], T = 0;
            for (int s = 0; s < S; s++)
                T += dur[s] = durs[di][s % 6];
            size_t ns = (size_t)S * SHG_NWIN * M, nf = (size_t)T * SHG_NWIN * M;
            size_t nr = (size_t)(S + 2) * SHG_NWIN * M;
            double *smean = malloc(nr * sizeof *smean), *svar = malloc(nr * sizeof *svar),
                   *sivar = malloc(nr * sizeof *sivar);
            /* S "frames" of random pdfs, all windows observed (the first
             * and last of S + 2 have the boundary's unobserved ones) */
            random_pdfs(&w, S + 2, M, 300 + (uint64_t)(di * 3 + mi), smean, svar, sivar);
            memmove(smean, smean + SHG_NWIN * M, ns * sizeof *smean);
            memmove(sivar, sivar + SHG_NWIN * M, ns * sizeof *sivar);
            double *mean = malloc(nf * sizeof *mean), *ivar = malloc(nf * sizeof *ivar);
            for (int s = 0, t = 0; s < S; s++)
                for (int k = 0; k < dur[s]; k++, t++)
                    for (int n = 0; n < SHG_NWIN; n++)
                        for (int d = 0; d < M; d++) {
                            size_t src = ((size_t)s * SHG_NWIN + n) * M + d,
                                   dst = ((size_t)t * SHG_NWIN + n) * M + d;
                            int out = n > 0 && (t - w.L[n] < 0 || t + w.L[n] >= T);
                            mean[dst] = smean[src];
                            ivar[dst] = out ? 0 : sivar[src];
                        }
            double *x = malloc((size_t)T * M * sizeof *x), *xr = malloc((size_t)T * M * sizeof *xr);
            CHECK(shg_mlpg_states(ws, &w, S, M, dur, smean, sivar, NULL, NULL, x, &e) == SHG_OK,
                  "%s", e.msg);
            dense_solve(&w, T, M, mean, ivar, xr);
            double re = check_max_rel(x, xr, (size_t)T * M);
            CHECK(re < 1e-10, "durations %d, M = %d: relative error %.3g vs dense", di, M, re);
            free(smean), free(svar), free(sivar), free(mean), free(ivar), free(x), free(xr);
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
        /* the LAPACK banded backend (#17) agrees with both */
        lp_ws lw = {0};
        double *xl = malloc((size_t)T * M * sizeof *xl);
        CHECK(lp_mlpg_states(&lw, &w, T, M, NULL, mean, ivar, xl) == 0, "LAPACKE_dpbsv");
        double rl = check_max_rel(xl, xh, (size_t)T * M);
        CHECK(rl < 1e-9, "T = %d: LAPACKE_dpbsv relative error %.3g vs hts_engine_API", T, rl);
        printf("  T = %d: shigusa %.1e, LAPACKE_dpbsv %.1e relative to hts_engine_API\n", T, re,
               rl);
        free(xl);
        lp_free(&lw);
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
    /* 45 dimensions: the one without precision named, also when it is in
     * the last group of lanes (44); from frame 5 on, so that the failing
     * rows are interior ones (t >= 2, the B = 2 kernel's test) */
    int bads[3] = {0, 21, 44};
    enum { T45 = 12, M45 = 45 };
    static double m45[T45 * 3 * M45], v45[T45 * 3 * M45], x45[T45 * M45];
    for (int b = 0; b < 3; b++) {
        for (int k = 0; k < T45 * 3 * M45; k++)
            v45[k] = 1;
        for (int t = 5; t < T45; t++)
            for (int n = 0; n < 3; n++)
                v45[(t * 3 + n) * M45 + bads[b]] = 0;
        char want[32];
        snprintf(want, sizeof want, "dimension %d ", bads[b]);
        CHECK(shg_mlpg(ws, &w, T45, M45, m45, v45, NULL, NULL, x45, &e) == SHG_EINVAL, "refused");
        CHECK(strstr(e.msg, want) != NULL, "want %s: %s", want, e.msg);
    }
    shg_mlpg_ws_free(ws);
}


/* Held values (start pose, joint limits): the solver's constrained optimum
 * against the dense elimination; the homogeneous correction is the
 * difference of the constrained and the plain optimum (linearity). */
static void test_fixed_values(void)
{
    shg_windows w;
    shg_windows_default(&w);
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    int Ts[3] = {2, 9, 80};
    for (int k = 0; k < 3; k++) {
        int T = Ts[k], M = 6;
        size_t n = (size_t)T * SHG_NWIN * M, nx = (size_t)T * M;
        double *mean = malloc(n * sizeof *mean), *var = malloc(n * sizeof *var),
               *ivar = malloc(n * sizeof *ivar), *fix = malloc(nx * sizeof *fix),
               *x = malloc(nx * sizeof *x), *xr = malloc(nx * sizeof *xr),
               *x0 = malloc(nx * sizeof *x0), *dx = malloc(nx * sizeof *dx),
               *rel = malloc(nx * sizeof *rel);
        random_pdfs(&w, T, M, 300 + (uint64_t)k, mean, var, ivar);
        shg_rng r;
        shg_rng_seed(&r, 9 + (uint64_t)k);
        for (size_t i = 0; i < nx; i++)
            fix[i] = NAN;
        for (int d = 0; d < M; d++) {
            fix[d] = 20.0 * d - 50; /* frame 0 held in every dimension (a start pose) */
            if (T > 2)
                fix[(size_t)M + d] = fix[d] + 1.5; /* and frame 1 (a start velocity) */
        }
        for (int j = 0; j < T / 4; j++) /* scattered held entries (active limits) */
            fix[(size_t)shg_rng_int(&r, T) * M + (size_t)shg_rng_int(&r, M)] = 90;
        shg_err e;
        shg_err_clear(&e);
        shg_mlpg_extra ex = {.fix = fix, .homogeneous = 0};
        CHECK(shg_mlpg_states_ex(ws, &w, T, M, NULL, mean, ivar, NULL, NULL, &ex, x, &e) == SHG_OK,
              "%s", e.msg);
        dense_solve_fixed(&w, T, M, mean, ivar, fix, xr);
        double re = check_max_rel(x, xr, nx);
        /* the penalty leaves ~1e-10 relative on the neighbours of a held entry */
        CHECK(re < 1e-8, "T = %d: held values, relative error %.3g vs dense elimination", T, re);
        int exact = 1;
        for (size_t i = 0; i < nx; i++)
            if (!isnan(fix[i]) && x[i] != fix[i])
                exact = 0;
        CHECK(exact, "T = %d: held entries are exact", T);
        /* homogeneous: constrained = plain + correction with (held - plain) */
        CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, NULL, NULL, x0, &e) == SHG_OK, "%s", e.msg);
        for (size_t i = 0; i < nx; i++)
            rel[i] = isnan(fix[i]) ? NAN : fix[i] - x0[i];
        shg_mlpg_extra hx = {.fix = rel, .homogeneous = 1};
        CHECK(shg_mlpg_states_ex(ws, &w, T, M, NULL, mean, ivar, NULL, NULL, &hx, dx, &e) == SHG_OK,
              "%s", e.msg);
        for (size_t i = 0; i < nx; i++)
            dx[i] += x0[i];
        re = check_max_rel(dx, xr, nx);
        CHECK(re < 1e-8, "T = %d: plain + homogeneous correction, relative error %.3g", T, re);
        free(mean), free(var), free(ivar), free(fix), free(x), free(xr), free(x0), free(dx),
            free(rel);
    }
    /* GV with held values is refused */
    double mean[9] = {0}, ivar[9] = {1, 1, 1, 1, 1, 1, 1, 1, 1}, fx[3] = {1, NAN, NAN}, x[3], g = 1;
    shg_mlpg_extra ex = {.fix = fx, .homogeneous = 0};
    shg_err e;
    CHECK(shg_mlpg_states_ex(ws, &w, 3, 1, NULL, mean, ivar, &g, &g, &ex, x, &e) == SHG_EINVAL,
          "GV + held refused");
    shg_mlpg_ws_free(ws);
}

/* A posterior draw: x - x_plain = R^-1 e where A = R'R (LAPACK dpotrf, R
 * upper): exactly L'^-1 D^-1/2 e, so its covariance is A^-1. */
static void test_posterior_draw(void)
{
    shg_windows w;
    shg_windows_default(&w);
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    int T = 40, M = 4;
    size_t n = (size_t)T * SHG_NWIN * M, nx = (size_t)T * M;
    double *mean = malloc(n * sizeof *mean), *var = malloc(n * sizeof *var),
           *ivar = malloc(n * sizeof *ivar), *e0 = malloc(nx * sizeof *e0),
           *x = malloc(nx * sizeof *x), *x0 = malloc(nx * sizeof *x0),
           *A = malloc((size_t)T * T * sizeof *A), *b = malloc((size_t)T * sizeof *b),
           *z = malloc((size_t)T * sizeof *z);
    random_pdfs(&w, T, M, 77, mean, var, ivar);
    shg_rng r;
    shg_rng_seed(&r, 5);
    for (size_t i = 0; i < nx; i++)
        e0[i] = shg_rng_normal(&r);
    shg_err e;
    shg_err_clear(&e);
    shg_mlpg_extra ex = {.noise = e0, .homogeneous = 0};
    CHECK(shg_mlpg_states_ex(ws, &w, T, M, NULL, mean, ivar, NULL, NULL, &ex, x, &e) == SHG_OK,
          "%s", e.msg);
    CHECK(shg_mlpg(ws, &w, T, M, mean, ivar, NULL, NULL, x0, &e) == SHG_OK, "%s", e.msg);
    double worst = 0, scale = 0;
    for (int d = 0; d < M; d++) {
        dense_system(&w, T, M, d, mean, ivar, A, b);
        CHECK(LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'U', T, A, T) == 0, "dpotrf");
        for (int t = 0; t < T; t++)
            z[t] = e0[(size_t)t * M + d];
        CHECK(LAPACKE_dtrtrs(LAPACK_ROW_MAJOR, 'U', 'N', 'N', T, 1, A, T, z, 1) == 0, "dtrtrs");
        for (int t = 0; t < T; t++) {
            double got = x[(size_t)t * M + d] - x0[(size_t)t * M + d];
            worst = fmax(worst, fabs(got - z[t]));
            scale = fmax(scale, fabs(z[t]));
        }
    }
    CHECK(scale > 0.1 && worst < 1e-9 * scale, "draw = R^-1 e: error %.3g of %.3g", worst, scale);
    free(mean), free(var), free(ivar), free(e0), free(x), free(x0), free(A), free(b), free(z);
    shg_mlpg_ws_free(ws);
}

static void test_resolve_kept(void)
{
    /* shg_mlpg_resolve: the kept factorisation of a homogeneous system with
     * held values 0 and targets, solved for new target values, gives the
     * same bits as solving that system afresh; for both window sets (the
     * B = 2 kernels and the general code) and for M = 45 and 14 */
    shg_windows w;
    shg_windows_default(&w);
    shg_windows w5 = w;
    shg_err e;
    shg_windows_parse(&w5, 1, "5 -0.2 -0.1 0 0.1 0.2", &e);
    const shg_windows *wl[2] = {&w, &w5};
    const int T = 300, Ms[2] = {45, 14};
    shg_mlpg_ws *ws;
    shg_mlpg_ws_new(&ws);
    shg_rng r;
    shg_rng_seed(&r, 41);
    for (int wi = 0; wi < 2; wi++)
        for (int mi = 0; mi < 2; mi++) {
            int M = Ms[mi];
            size_t n = (size_t)T * SHG_NWIN * (size_t)M, nx = (size_t)T * (size_t)M;
            double *mean = malloc(n * sizeof *mean), *var = malloc(n * sizeof *var),
                   *ivar = malloc(n * sizeof *ivar), *fix = malloc(nx * sizeof *fix),
                   *tg = malloc(nx * sizeof *tg), *x1 = malloc(nx * sizeof *x1),
                   *x2 = malloc(nx * sizeof *x2), tw[64];
            random_pdfs(wl[wi], T, M, 7 + (uint64_t)wi, mean, var, ivar);
            for (int d = 0; d < M; d++)
                tw[d] = 5 + 50 * shg_rng_uniform(&r);
            for (size_t i = 0; i < nx; i++) {
                long t = (long)(i / (size_t)M);
                fix[i] = t < 2 ? 0.0 : NAN;                            /* a held start */
                tg[i] = (t % 37 > 30 && i % 3) ? 10 * shg_rng_normal(&r) : NAN; /* contacts */
            }
            shg_mlpg_extra ex = {.fix = fix, .homogeneous = 1, .target = tg, .target_w = tw,
                                 .keep = 1};
            CHECK(shg_mlpg_states_ex(ws, wl[wi], T, M, NULL, mean, ivar, NULL, NULL, &ex, x1,
                                     &e) == SHG_OK,
                  "%s", e.msg);
            long differ = 0;
            for (int round = 0; round < 3; round++) {
                for (size_t i = 0; i < nx; i++)
                    if (!isnan(tg[i]))
                        tg[i] = 10 * shg_rng_normal(&r);
                CHECK(shg_mlpg_resolve(ws, M, &ex, x1, &e) == SHG_OK, "%s", e.msg);
                shg_mlpg_ws *fresh;
                shg_mlpg_ws_new(&fresh);
                shg_mlpg_extra fx = ex;
                fx.keep = 0;
                shg_mlpg_states_ex(fresh, wl[wi], T, M, NULL, mean, ivar, NULL, NULL, &fx, x2, &e);
                shg_mlpg_ws_free(fresh);
                for (size_t i = 0; i < nx; i++)
                    differ += memcmp(&x1[i], &x2[i], sizeof x1[i]) != 0;
            }
            CHECK(differ == 0, "windows %d, M = %d: %ld values differ from a fresh solve", wi, M,
                  differ);
            /* another solve in between: nothing kept any more */
            shg_mlpg_states(ws, wl[wi], T, M, NULL, mean, ivar, NULL, NULL, x2, &e);
            CHECK(shg_mlpg_resolve(ws, M, &ex, x1, &e) == SHG_EINVAL, "resolve after another solve");
            free(mean), free(var), free(ivar), free(fix), free(tg), free(x1), free(x2);
        }
    shg_mlpg_ws_free(ws);
}

CHECK_MAIN("mlpg", T(test_against_dense), T(test_states_against_dense), T(test_against_hts),
           T(test_smooth_and_exact_on_consistent_input), T(test_bad_pivot),
           T(test_fixed_values), T(test_posterior_draw), T(test_resolve_kept))
