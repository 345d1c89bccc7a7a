/* bench_train.c - training time on the simulated corpus at 1x, 4x and 16x
 * the paper's size (100, 400, 1600 gestures).  Prints a Markdown table;
 * `make bench` runs it.  Median of 3 runs at 1x and 4x, 1 run at 16x. */
#include <time.h>

#include "bench_util.h"
#include "check.h"
#include "train_util.h"

int main(void)
{
    if (!util_load_questions())
        return 1;
    static const int scale[3] = {1, 4, 16};
    double base = 0;
    printf("| corpus | gestures | frames | contexts | wall s (median) | s / 1000 frames | time vs 1x | size vs 1x |\n");
    printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
    int frames1 = 0;
    for (int k = 0; k < 3; k++) {
        int g = 100 * scale[k];
        shg_recording *r = util_train_recording(1, g);
        shg_train_opts o;
        util_opts(&o);
        int runs = scale[k] <= 4 ? 3 : 1;
        double t[3];
        shg_train_report rep;
        for (int i = 0; i < runs; i++) {
            shg_model *m = NULL;
            shg_err e;
            shg_err_clear(&e);
            double t0 = bench_now();
            if (shg_train(&r, 1, &o, &m, &rep, &e) != SHG_OK) {
                fprintf(stderr, "train: %s\n", e.msg);
                return 1;
            }
            t[i] = bench_now() - t0;
            shg_model_free(m);
        }
        double med = bench_median(t, runs);
        if (k == 0) {
            base = med;
            frames1 = r->nframes;
        }
        printf("| %dx | %d | %d | %d | %.3f | %.4f | %.2f | %.2f |\n", scale[k], g, r->nframes,
               rep.contexts, med, med / r->nframes * 1000, med / base,
               (double)r->nframes / frames1);
        shg_recording_free(r);
    }
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return 0;
}
