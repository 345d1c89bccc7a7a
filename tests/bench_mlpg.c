/* bench_mlpg.c - shigusa's MLPG against hts_engine_API's, in one process,
 * on the same input: the states of "g 1 c 3 4 p" (repeated k times) from
 * the default model, with their durations, as synthesis hands them to the
 * solver (and as hts_engine_API's own synthesis does); then the same with
 * one pdf per frame.  Prints Markdown tables; `make bench` runs it.
 * BENCH_MLPG_LOOP="states N" (or "frames N") times only shigusa's solve of
 * the paper request, N times over, for a profiler. */
#include <time.h>

#include "bench_util.h"
#include "check.h"
#include "hts_oracle.h"
#include "mlpg.h"
#include "mlpg_lapack.h"
#include "synth.h"
#include "train_util.h"

/* Per-state pdfs of a synthesis result, as core/synth.c builds them. */
static void state_pdfs(const shg_model *m, const shg_synth_result *r, double *mean, double *var,
                       double *ivar, int *dur)
{
    const int M = SHG_NCHAN;
    for (int k = 0; k < r->nseg; k++)
        for (int i = 0; i < SHG_NSTATE; i++) {
            size_t base = (size_t)(k * SHG_NSTATE + i) * 3 * M;
            dur[k * SHG_NSTATE + i] = r->seg[k].dur[i];
            for (int s = 0; s < SHG_NSTREAM; s++) {
                const double *mu, *v;
                shg_model_stream_pdf(m, r->seg[k].context, i, s, &mu, &v);
                for (int w = 0; w < 3; w++)
                    for (int c = 0; c < 9; c++) {
                        mean[base + (size_t)(w * M + s * 9 + c)] = mu[w * 9 + c];
                        var[base + (size_t)(w * M + s * 9 + c)] = v[w * 9 + c];
                        ivar[base + (size_t)(w * M + s * 9 + c)] = 1 / v[w * 9 + c];
                    }
            }
        }
}

/* One pdf per frame (the input of `--format pdf`) from a synthesis result
 * kept with keep_pdf: means, variances and precisions (0 where the
 * variance is infinite), T x 3 x M each. */
static void frame_pdfs(const shg_synth_result *r, int T, int M, double *mean, double *var,
                       double *ivar)
{
    for (size_t j = 0; j < (size_t)T * 3 * M; j++) {
        size_t t = j / (3 * (size_t)M), q = j % (3 * (size_t)M);
        mean[j] = r->pdf[t * 6 * M + q];
        var[j] = r->pdf[t * 6 * M + 3 * M + q];
        ivar[j] = isinf(var[j]) ? 0 : 1 / var[j];
    }
}

int main(void)
{
    shg_model *m = util_train_default(NULL);
    if (!m)
        return 1;
    shg_synth_ws *sws = NULL;
    shg_synth_ws_new(&sws);
    shg_mlpg_ws *ws = NULL;
    shg_mlpg_ws_new(&ws);
    static const int reps[4] = {1, 10, 100, 1000};
    static const int runs[4] = {501, 61, 9, 3};
    char table2[4096];
    size_t t2 = 0;
    t2 += (size_t)snprintf(table2 + t2, sizeof table2 - t2,
                           "| frames T | shigusa ms | hts_engine_API ms | ratio HTS/shigusa | max rel. difference |\n|---:|---:|---:|---:|---:|\n");
    printf("| frames T | states | shigusa MLPG ms (median) | hts_engine_API ms | ratio HTS/shigusa | LAPACKE_dpbsv ms | ratio dpbsv/shigusa | shigusa ns per frame x dim | max rel. difference (HTS, dpbsv) |\n");
    printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    lp_ws lw = {0};
    double synth_ms = 0, ratio_states = 0, ratio_frames = 0;
    int synth_T = 0;
    for (int k = 0; k < 4; k++) {
        shg_dbuf text;
        shg_dbuf_init(&text, 1 << 20);
        for (int i = 0; i < reps[k]; i++)
            shg_dbuf_puts(&text, "g 1 c 3 4 p ");
        shg_synth_label *l = NULL;
        int n = 0;
        shg_err e;
        shg_labels_parse(text.data, 100000, &l, &n, &e);
        shg_synth_opts o;
        shg_synth_default_opts(&o);
        o.keep_pdf = 1;
        shg_synth_result *r = NULL;
        if (shg_synthesize(m, l, n, &o, sws, &r, &e)) {
            fprintf(stderr, "synth: %s\n", e.msg);
            return 1;
        }
        int T = r->nframes, M = SHG_NCHAN, S = n * SHG_NSTATE;
        size_t SV = (size_t)S * 3 * M;
        double *smean = malloc(SV * sizeof *smean), *svar = malloc(SV * sizeof *svar),
               *sivar = malloc(SV * sizeof *sivar);
        int *dur = malloc((size_t)S * sizeof *dur);
        state_pdfs(m, r, smean, svar, sivar, dur);
        double *x = malloc((size_t)T * M * sizeof *x), *xh = malloc((size_t)T * M * sizeof *xh);
        const char *loop = getenv("BENCH_MLPG_LOOP");
        if (loop && k == 0) {
            /* for a profiler: only shigusa's solve of the paper request,
             * N times, on the states ("states N") or one pdf per frame
             * ("frames N"), e.g. perf record -e cpu-clock */
            int frames = !strncmp(loop, "frames", 6), N = atoi(loop + strcspn(loop, "0123456789"));
            size_t V = (size_t)T * 3 * M;
            double *pm = malloc(V * sizeof *pm), *pv = malloc(V * sizeof *pv),
                   *pvar = malloc(V * sizeof *pvar);
            frame_pdfs(r, T, M, pm, pvar, pv);
            double t0 = bench_now();
            for (int i = 0; i < N; i++)
                if (frames)
                    shg_mlpg(ws, shg_model_windows(m), T, M, pm, pv, NULL, NULL, x, &e);
                else
                    shg_mlpg_states(ws, shg_model_windows(m), S, M, dur, smean, sivar, NULL, NULL, x, &e);
            printf("%d solves of %d x %d (%s): %.2f us each\n", N, T, M, frames ? "a pdf per frame" : "states",
                   (bench_now() - t0) / (N > 0 ? N : 1) * 1e6);
            return 0;
        }
        hts_input h;
        hts_input_build_states(&h, shg_model_windows(m), S, M, dur, smean, svar, NULL, NULL);
        double *ts = malloc((size_t)runs[k] * sizeof *ts), *th = malloc((size_t)runs[k] * sizeof *th),
               *tl = malloc((size_t)runs[k] * sizeof *tl), *xl = malloc((size_t)T * M * sizeof *xl);
        /* interleaved, so that machine noise hits all alike */
        for (int i = 0; i < runs[k]; i++) {
            double t0 = bench_now();
            shg_mlpg_states(ws, shg_model_windows(m), S, M, dur, smean, sivar, NULL, NULL, x, &e);
            double t1 = bench_now();
            hts_run(&h, T, M, xh);
            double t2b = bench_now();
            lp_mlpg_states(&lw, shg_model_windows(m), S, M, dur, smean, sivar, xl);
            double t3 = bench_now();
            ts[i] = t1 - t0;
            th[i] = t2b - t1;
            tl[i] = t3 - t2b;
        }
        double ms = bench_median(ts, runs[k]) * 1e3, mh = bench_median(th, runs[k]) * 1e3,
               ml = bench_median(tl, runs[k]) * 1e3;
        printf("| %d | %d | %.3f | %.3f | %.1f | %.3f | %.1f | %.2f | %.1e, %.1e |\n", T, S, ms, mh,
               mh / ms, ml, ml / ms, ms * 1e6 / ((double)T * M), check_max_rel(x, xh, (size_t)T * M),
               check_max_rel(xl, xh, (size_t)T * M));
        free(tl), free(xl);
        if (k == 0)
            ratio_states = mh / ms;
        hts_input_free(&h);
        /* one pdf per frame (the input of `--format pdf`) */
        size_t V = (size_t)T * 3 * M;
        double *mean = malloc(V * sizeof *mean), *var = malloc(V * sizeof *var),
               *ivar = malloc(V * sizeof *ivar);
        frame_pdfs(r, T, M, mean, var, ivar);
        hts_input_build(&h, shg_model_windows(m), T, M, mean, var, NULL, NULL);
        for (int i = 0; i < runs[k]; i++) {
            double t0 = bench_now();
            shg_mlpg(ws, shg_model_windows(m), T, M, mean, ivar, NULL, NULL, x, &e);
            double t1 = bench_now();
            hts_run(&h, T, M, xh);
            double t2b = bench_now();
            ts[i] = t1 - t0;
            th[i] = t2b - t1;
        }
        ms = bench_median(ts, runs[k]) * 1e3, mh = bench_median(th, runs[k]) * 1e3;
        if (k == 0)
            ratio_frames = mh / ms;
        t2 += (size_t)snprintf(table2 + t2, sizeof table2 - t2, "| %d | %.3f | %.3f | %.1f | %.1e |\n", T,
                               ms, mh, mh / ms, check_max_rel(x, xh, (size_t)T * M));
        hts_input_free(&h);
        if (k == 0) {
            /* whole request: durations, pdf lookup, MLPG (no output formatting) */
            o.keep_pdf = 0;
            double tt[301];
            for (int i = 0; i < 301; i++) {
                shg_synth_result *r2 = NULL;
                double t0 = bench_now();
                shg_synthesize(m, l, n, &o, sws, &r2, &e);
                tt[i] = bench_now() - t0;
                shg_synth_result_free(r2);
            }
            synth_ms = bench_median(tt, 301) * 1e3;
            synth_T = T;
        }
        free(ts), free(th), free(mean), free(var), free(ivar), free(x), free(xh), free(l);
        free(smean), free(svar), free(sivar), free(dur);
        shg_dbuf_clear(&text);
        shg_synth_result_free(r);
    }
    lp_free(&lw);
    printf("\nOne pdf per frame (each frame its own state):\n\n%s", table2);
    printf("\nWhole synthesis of g 1 c 3 4 p (%d frames: contexts, trees, durations, pdfs, MLPG): "
           "%.3f ms median of 301.\n",
           synth_T, synth_ms);
    printf("\n| target (#17) | this run | met |\n|---|---:|---|\n");
    printf("| MLPG of g 1 c 3 4 p (%d x 45) vs hts_engine_API >= 30x | %.1fx | %s |\n", synth_T,
           ratio_states, ratio_states >= 30 ? "yes" : "no");
    printf("| MLPG, one pdf per frame, vs hts_engine_API >= 20x | %.1fx | %s |\n", ratio_frames,
           ratio_frames >= 20 ? "yes" : "no");
    shg_mlpg_ws_free(ws);
    shg_synth_ws_free(sws);
    shg_model_free(m);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return 0;
}
