/* simulate.c - shigusa simulate: write the simulated protocol corpus
 * (docs/simulator.md). */
#include <getopt.h>
#include <stdio.h>

#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "labels.h"
#include "sim.h"

int cli_simulate(int argc, char **argv)
{
    static const struct option opts[] = {
        {"seed", required_argument, 0, 's'}, {"perform", required_argument, 0, 'p'},
        {"output", required_argument, 0, 'o'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    long seed = 1;
    const char *perform = NULL, *outp = NULL;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "s:p:o:h", opts, NULL)) != -1) {
        switch (c) {
        case 's':
            if (!cli_parse_long(optarg, 0, 2147483647L, &seed))
                return cli_bad_usage("simulate", "--seed needs an integer in [0, 2147483647]");
            break;
        case 'p':
            perform = optarg;
            break;
        case 'o':
            outp = optarg;
            break;
        case 'h':
            printf("usage: shigusa simulate [--seed N] DIR\n"
                   "       shigusa simulate [--seed N] --perform LABELS -o FILE\n\n"
                   "Write the simulated recording protocol (SPEC 2.6) under DIR:\n"
                   "  DIR/train/train.json              g, c, p in random order, 100 gestures\n"
                   "  DIR/heldout/heldout-{1,3,4}.json  each unseen pattern 10 times\n"
                   "  DIR/heldout/heldout-g1c34p.json   the sequence g 1 c 3 4 p once\n"
                   "  DIR/protocol/protocol.json        the shape protocol: its ten shapes,\n"
                   "                                    200 gestures (docs/hand-shapes.md)\n"
                   "With --perform, one performance of LABELS (shapes of config/shapes.txt,\n"
                   "whitespace-separated) is written to FILE as a labelled recording.\n"
                   "The same seed (default 1) gives the same bytes.\n");
            return 0;
        default:
            return cli_bad_usage("simulate", "unknown option");
        }
    }
    shg_err e;
    shg_err_clear(&e);
    if (perform) {
        if (!outp || optind != argc)
            return cli_bad_usage("simulate", "--perform needs -o FILE and no directory");
        shg_synth_label *lab = NULL;
        int n = 0;
        if (shg_labels_parse(perform, 100000, &lab, &n, &e))
            return cli_fail("simulate", &e);
        const char **names = malloc((size_t)n * sizeof *names);
        shg_recording *r = NULL;
        shg_sim_params p;
        shg_sim_default_params(&p);
        int rc = 1;
        if (!names)
            shg_errf(&e, SHG_ENOMEM, "out of memory");
        for (int k = 0; names && k < n; k++)
            names[k] = lab[k].label;
        if (names && !shg_sim_perform(&p, (uint64_t)seed, names, n, &r, &e) &&
            !shg_recording_save(r, outp, 4, &e))
            rc = 0;
        shg_recording_free(r);
        free(names);
        free(lab);
        return rc ? cli_fail("simulate", &e) : 0;
    }
    if (outp || optind != argc - 1)
        return cli_bad_usage("simulate", "expected exactly one output directory");
    if (shg_sim_write_corpus(argv[optind], (uint64_t)seed, &e))
        return cli_fail("simulate", &e);
    fprintf(stderr, "simulate: corpus written to %s (seed %ld)\n", argv[optind], seed);
    return 0;
}
