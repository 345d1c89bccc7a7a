/* motion.c - shigusa motion: a model's motion measured (dips, edges,
 * limits, joins; docs/synthesis.md). */
#include <getopt.h>
#include <stdio.h>

#include "cli.h"
#include "model.h"
#include "motion.h"

int cli_motion(int argc, char **argv)
{
    static const struct option opts[] = {{"model", required_argument, 0, 'm'},
                                         {"seed", required_argument, 0, 's'},
                                         {"random", required_argument, 0, 'n'},
                                         {"corpus", required_argument, 0, 'c'},
                                         {"paper", no_argument, 0, 'P'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *model = NULL, *corpus = NULL;
    shg_motion_report_opts ro = {.seed = 1, .nrandom = 200};
    long v;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "m:s:n:c:Ph", opts, NULL)) != -1) {
        switch (c) {
        case 'm':
            model = optarg;
            break;
        case 's':
            if (!cli_parse_long(optarg, 0, 2147483647L, &v))
                return cli_bad_usage("motion", "--seed needs a non-negative integer");
            ro.seed = (uint64_t)v;
            break;
        case 'n':
            if (!cli_parse_long(optarg, 20, 100000, &v))
                return cli_bad_usage("motion", "--random needs an integer in [20, 100000]");
            ro.nrandom = (int)v;
            break;
        case 'c':
            corpus = optarg;
            break;
        case 'P':
            ro.paper = 1;
            break;
        case 'h':
            printf("usage: shigusa motion -m MODEL [OPTIONS]\n\n"
                   "Measure a model's motion as an animator would (docs/synthesis.md) and print\n"
                   "one JSON object: the worst dip over every ordered pair of labels and over\n"
                   "random labels, the first/last-frame error of single labels, frames outside\n"
                   "the joint limits and the largest step in each mode, the join between\n"
                   "consecutive requests, and the spreads of variation.\n\n"
                   "  -m, --model FILE     trained model (shigusa train)\n"
                   "  -s, --seed N         seed of the random labels (default 1)\n"
                   "  -n, --random N       number of random labels (default 200)\n"
                   "  -c, --corpus FILE    a labelled recording to compare the spreads with\n"
                   "      --paper          measure the paper's method as stated (--mode paper)\n");
            return 0;
        default:
            return cli_bad_usage("motion", "unknown option");
        }
    }
    if (!model)
        return cli_bad_usage("motion", "--model is required");
    if (optind < argc)
        return cli_bad_usage("motion", "unexpected argument");
    shg_err e;
    shg_err_clear(&e);
    shg_model *m = NULL;
    shg_recording *rec = NULL;
    shg_dbuf out;
    shg_dbuf_init(&out, (size_t)1 << 24);
    int rc = 1;
    if (shg_model_load(model, &m, &e) || (corpus && cli_load_any(corpus, 30, &rec, &e))) {
        rc = cli_fail("motion", &e);
        goto done;
    }
    ro.corpus = rec;
    if (shg_motion_report(m, &ro, &out, &e)) {
        rc = cli_fail("motion", &e);
        goto done;
    }
    rc = cli_write_out(NULL, &out);
done:
    shg_dbuf_clear(&out);
    shg_recording_free(rec);
    shg_model_free(m);
    return rc;
}
