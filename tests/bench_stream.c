/* bench_stream.c - a streamed synthesis (synth.h shg_synth_stream_*)
 * against the whole request, in this process on the shipped default
 * model: for 60, 300 and 1 000 random labels, the time to the first chunk
 * and to the whole answer, streamed and not, and the largest difference
 * between the two with the contact check on and off; then, on 300 labels
 * without the check, the largest difference for look-aheads of 60 to 480
 * frames (docs/synthesis.md "Streaming" has the figures and the command).
 * Exits 1 when a stream leaves the whole trajectory by more than
 * SHG_STREAM_TOLERANCE, with the contact check or without. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "rng.h"
#include "synth.h"
#include "synth_util.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static shg_synth_label *random_labels(int n, uint64_t seed)
{
    static const char *const L[] = {"g", "c", "p", "1", "3", "4", "point", "ok", "rest", "v"};
    shg_rng rng;
    shg_rng_seed(&rng, seed);
    shg_synth_label *l = calloc((size_t)n, sizeof *l);
    for (int i = 0; l && i < n; i++)
        snprintf(l[i].label, sizeof l[i].label, "%s", L[shg_rng_int(&rng, 10)]);
    return l;
}

/* Stream labels (pen: without the contact check): time to the first
 * chunk, to the end; against whole (NULL: none) the largest difference
 * and the frames more than SHG_STREAM_TOLERANCE off. */
static int stream(const shg_model *m, const shg_synth_label *l, int n, int ahead, int pen,
                  const shg_synth_result *whole, double *first, double *total, double *diff,
                  long *over)
{
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.allow_penetration = pen;
    shg_synth_stream *s = NULL;
    shg_err e;
    double t0 = now();
    if (shg_synth_stream_open(m, l, n, &o, 0, ahead, &s, &e)) {
        fprintf(stderr, "bench_stream: %s\n", e.msg);
        return 0;
    }
    const double *x;
    int got = 0;
    long at = 0;
    *first = -1;
    *diff = 0;
    *over = 0;
    do {
        if (shg_synth_stream_next(s, &x, &got, &e)) {
            fprintf(stderr, "bench_stream: %s\n", e.msg);
            shg_synth_stream_free(s);
            return 0;
        }
        if (*first < 0)
            *first = now() - t0;
        for (long t = 0; whole && t < got; t++) {
            double fr = 0;
            for (int c = 0; c < SHG_NCHAN; c++)
                fr = fmax(fr, fabs(x[t * SHG_NCHAN + c] - whole->angles[(at + t) * SHG_NCHAN + c]));
            *diff = fmax(*diff, fr);
            *over += fr > SHG_STREAM_TOLERANCE;
        }
        at += got;
    } while (got > 0);
    *total = now() - t0;
    shg_synth_stream_free(s);
    return 1;
}

int main(void)
{
    if (!check_find_tree())
        return 1;
    shg_model *m = util_default_model("bench_stream");
    if (!m)
        return 1;
    shg_err e;
    shg_synth_ws *ws = NULL;
    shg_synth_ws_new(&ws);
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    int rc = 0;
    printf("| labels | frames | whole: first frame = all (ms) | streamed: first chunk (ms) | "
           "streamed: all (ms) | first / whole | largest difference, no contact check (deg) | "
           "with it: largest (deg) | frames > %.2f deg |\n"
           "|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
           SHG_STREAM_TOLERANCE);
    static const int sizes[] = {60, 300, 1000};
    for (int i = 0; i < 3; i++) {
        shg_synth_label *l = random_labels(sizes[i], 7 + (uint64_t)i);
        shg_synth_result *r = NULL, *rp = NULL;
        double t0 = now();
        if (shg_synthesize(m, l, sizes[i], &o, ws, &r, &e)) {
            fprintf(stderr, "bench_stream: %s\n", e.msg);
            return 1;
        }
        double whole = now() - t0, first, total, diff, dp, f2, t2;
        long over, op;
        o.allow_penetration = 1;
        int ok = !shg_synthesize(m, l, sizes[i], &o, ws, &rp, &e);
        o.allow_penetration = 0;
        if (!ok || !stream(m, l, sizes[i], 0, 0, r, &first, &total, &diff, &over) ||
            !stream(m, l, sizes[i], 0, 1, rp, &f2, &t2, &dp, &op))
            return 1;
        printf("| %d | %d | %.1f | %.2f | %.1f | %.4f | %.4f | %.4f | %ld (%.1f %%) |\n", sizes[i],
               r->nframes, whole * 1e3, first * 1e3, total * 1e3, first / whole, dp, diff, over,
               100.0 * over / r->nframes);
        if (dp > SHG_STREAM_TOLERANCE || diff > SHG_STREAM_TOLERANCE) {
            printf("the stream leaves the whole trajectory by %.4f deg (%.4f with the contact "
                   "check)\n", dp, diff);
            rc = 1;
        }
        shg_synth_result_free(r);
        shg_synth_result_free(rp);
        free(l);
    }
    printf("\n| look-ahead (frames) | largest difference on 300 labels, no contact check (deg) | "
           "streamed time / whole |\n|---:|---:|---:|\n");
    shg_synth_label *l = random_labels(300, 8);
    shg_synth_result *r = NULL;
    o.allow_penetration = 1;
    double t0 = now();
    shg_synthesize(m, l, 300, &o, ws, &r, &e);
    double whole = now() - t0;
    static const int aheads[] = {60, 120, 180, 240, 300, 360, 480};
    for (int i = 0; r && i < (int)(sizeof aheads / sizeof *aheads); i++) {
        double first, total, diff;
        long over;
        if (!stream(m, l, 300, aheads[i], 1, r, &first, &total, &diff, &over))
            return 1;
        printf("| %d%s | %.4f | %.2f |\n", aheads[i],
               aheads[i] == SHG_STREAM_AHEAD ? " (default)" : "", diff, total / whole);
    }
    shg_synth_result_free(r);
    free(l);
    shg_synth_ws_free(ws);
    shg_model_free(m);
    return rc;
}
