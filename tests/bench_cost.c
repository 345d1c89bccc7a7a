/* bench_cost.c - what a synthesis request costs, measured against what
 * the daemon estimates before it runs it (shg_request_cost, the admission
 * check of max_request_cost; docs/daemon.md "What a request costs").
 *
 * 1 000 random labels of 3.6 s (108 000 frames, the longest request
 * max_frames allows) on the shipped default model, each mode in turn in
 * this process with one reused workspace, as a worker runs them: the CPU
 * time of synthesis and answer, the measured cost of a frame relative to
 * the default mode's, and the table's.  One frame-equivalent's CPU time
 * gives what the default max_request_cost admits at most.  Exits 1 when a
 * mode costs more than 1.5 times what the table says (the estimate would
 * admit requests far over the limit). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "config.h"
#include "labels.h"
#include "output.h"
#include "request.h"
#include "rng.h"
#include "synth.h"
#include "synth_util.h"

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

typedef struct {
    const char *name;
    int gv;
    double gv_weight, variation;
    int allow_penetration, mode;
    shg_format format;
} mode_case;

int main(void)
{
    if (!check_find_tree())
        return 1;
    shg_model *m = util_default_model("bench_cost");
    if (!m)
        return 1;
    shg_err e;
    shg_rng rng;
    shg_rng_seed(&rng, 1);
    static const char *const L[6] = {"g", "c", "p", "1", "3", "4"};
    enum { N = 1000 };
    shg_synth_label *labels = calloc(N, sizeof *labels);
    for (int i = 0; i < N; i++) {
        snprintf(labels[i].label, sizeof labels[i].label, "%s", L[shg_rng_int(&rng, 6)]);
        labels[i].seconds = 3.6;
    }
    static const mode_case cases[] = {
        {"default (MLPG, limits, contact), json", 0, 1, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"f32", 0, 1, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_F32},
        {"glb", 0, 1, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_GLB},
        {"pdf", 0, 1, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_PDF},
        {"gv", 1, 1, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"gv, gv_weight 5", 1, 5, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"gv, gv_weight 10", 1, 10, 0, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"variation 1", 0, 1, 1, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"variation 2", 0, 1, 2, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"gv_weight 10, variation 2", 1, 10, 2, 0, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"allow_penetration", 0, 1, 0, 1, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"gv, allow_penetration", 1, 10, 0, 1, SHG_SYNTH_MLPG, SHG_FMT_JSON},
        {"mode means", 0, 1, 0, 0, SHG_SYNTH_MEANS, SHG_FMT_JSON},
        {"mode paper", 0, 1, 0, 0, SHG_SYNTH_PAPER, SHG_FMT_JSON},
        {"mode paper, gv_weight 10", 1, 10, 0, 0, SHG_SYNTH_PAPER, SHG_FMT_JSON},
    };
    enum { NC = sizeof cases / sizeof cases[0] };
    shg_synth_ws *ws = NULL;
    if (shg_synth_ws_new(&ws))
        return 1;
    shg_dbuf out;
    double base = 0; /* CPU seconds per frame of the default mode */
    int bad = 0;
    printf("| request (108 000 frames) | CPU s | measured cost / frame | table cost / frame | "
           "measured / table |\n|---|---:|---:|---:|---:|\n");
    /* case 0 twice: the first run grows the workspace (page faults) */
    for (int k = -1; k < NC; k++) {
        const mode_case *mc = &cases[k < 0 ? 0 : k];
        shg_synth_request rq = {0};
        rq.labels = labels;
        rq.n = N;
        rq.format = mc->format;
        rq.precision = 4;
        shg_synth_default_opts(&rq.opts);
        rq.opts.gv = mc->gv;
        rq.opts.gv_weight = mc->gv_weight;
        rq.opts.variation = mc->variation;
        rq.opts.allow_penetration = mc->allow_penetration;
        rq.opts.mode = mc->mode;
        rq.opts.keep_pdf = mc->format == SHG_FMT_PDF;
        shg_output_default(&rq.out);
        long frames = 0;
        double est = shg_request_cost(&rq, m, &frames);
        double t0 = cpu_now();
        shg_synth_result *r = NULL;
        if (shg_synthesize(m, labels, N, &rq.opts, ws, &r, &e)) {
            fprintf(stderr, "bench_cost: %s: %s\n", mc->name, e.msg);
            return 1;
        }
        shg_dbuf_init(&out, (size_t)2 << 30);
        if (shg_result_write_ex(r, "bench", mc->format, 4, &rq.out, &out)) {
            fprintf(stderr, "bench_cost: %s: the answer cannot be written\n", mc->name);
            return 1;
        }
        double cpu = cpu_now() - t0;
        shg_dbuf_clear(&out);
        if (k <= 0)
            base = cpu / r->nframes;
        double measured = cpu / r->nframes / base, table = est / (double)frames;
        if (k >= 0)
            printf("| %s | %.2f | %.2f | %.2f | %.2f |\n", mc->name, cpu, measured, table,
               measured / table);
        if (measured > 1.5 * table) {
            fprintf(stderr, "bench_cost: %s costs %.2f frame-equivalents a frame, the table says "
                            "%.2f: update frame_cost() in core/synth.c\n",
                    mc->name, measured, table);
            bad = 1;
        }
        shg_synth_result_free(r);
    }
    shg_config c;
    shg_config_defaults(&c);
    printf("\none frame-equivalent: %.1f us of CPU; the default max_request_cost (%d) admits "
           "requests of at most %.2f CPU-s here\n",
           base * 1e6, c.max_request_cost, base * c.max_request_cost);
    shg_synth_ws_free(ws);
    shg_model_free(m);
    free(labels);
    return bad;
}
