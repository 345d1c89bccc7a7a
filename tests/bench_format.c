/* bench_format.c - the number writer of the JSON/CSV output (shg_dbuf_nums,
 * exact to printf: tests/test_format.c) against snprintf("%.*f") on the
 * same 10^7 joint angles in this process: ns per number and the ratio.
 * As a response is written: rows of 45, one request's worth (378 frames,
 * the paper request, about 120 kB) into a buffer that is reused, so that
 * the figures are the formatting and not the memory bus.  Precision 4
 * (the daemon's default) and 2. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "dbuf.h"
#include "rng.h"

#define N 10000000
#define ROW 45
#define REQ (378 * ROW)

int main(void)
{
    double *v = malloc(N * sizeof *v);
    char *out = malloc((size_t)REQ * 24);
    if (!v || !out)
        return 1;
    shg_rng r;
    shg_rng_seed(&r, 5);
    for (int i = 0; i < N; i++)
        v[i] = (shg_rng_uniform(&r) - 0.3) * 150; /* -45 .. 105 degrees */
    printf("| 10^7 angles, rows of 45, a request (378 frames) at a time | shigusa ns/number | "
           "snprintf ns/number | ratio |\n|---|---:|---:|---:|\n");
    for (int d = 4; d >= 2; d -= 2) {
        double best_w = 1e9, best_p = 1e9;
        size_t sink = 0;
        shg_dbuf b;
        shg_dbuf_init(&b, (size_t)REQ * 24);
        for (int rep = 0; rep < 4; rep++) { /* the first round warms up, uncounted */
            double t0 = bench_now();
            for (int s = 0; s + REQ <= N; s += REQ) {
                b.len = 0;
                for (int i = s; i < s + REQ; i += ROW)
                    shg_dbuf_nums(&b, v + i, ROW, d, ',');
                sink += b.len;
            }
            double t1 = bench_now();
            for (int s = 0; s + REQ <= N; s += REQ) {
                char *p = out;
                for (int i = s; i < s + REQ; i++) {
                    p += snprintf(p, 24, "%.*f", d, v[i]);
                    *p++ = ',';
                }
                sink += (size_t)(p - out);
            }
            double t2 = bench_now();
            if (rep == 0)
                continue;
            best_w = t1 - t0 < best_w ? t1 - t0 : best_w;
            best_p = t2 - t1 < best_p ? t2 - t1 : best_p;
        }
        shg_dbuf_clear(&b);
        int n = (N / REQ) * REQ;
        printf("| precision %d | %.1f | %.1f | %.1fx |\n", d, best_w * 1e9 / n, best_p * 1e9 / n,
               best_p / best_w);
        if (!sink)
            return 1;
    }
    free(v);
    free(out);
    return 0;
}
