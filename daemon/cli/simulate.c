/* simulate.c - shigusa simulate: write the simulated protocol corpus
 * (docs/simulator.md). */
#include <getopt.h>
#include <stdio.h>

#include "cli.h"
#include "sim.h"

int cli_simulate(int argc, char **argv)
{
    static const struct option opts[] = {
        {"seed", required_argument, 0, 's'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    long seed = 1;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "s:h", opts, NULL)) != -1) {
        switch (c) {
        case 's':
            if (!cli_parse_long(optarg, 0, 2147483647L, &seed))
                return cli_bad_usage("simulate", "--seed needs an integer in [0, 2147483647]");
            break;
        case 'h':
            printf("usage: shigusa simulate [--seed N] DIR\n\n"
                   "Write the simulated recording protocol (SPEC 2.6) under DIR:\n"
                   "  DIR/train/train.json              g, c, p in random order, 100 gestures\n"
                   "  DIR/heldout/heldout-{1,3,4}.json  each unseen pattern 10 times\n"
                   "  DIR/heldout/heldout-g1c34p.json   the sequence g 1 c 3 4 p once\n"
                   "The same seed (default 1) gives the same bytes.\n");
            return 0;
        default:
            return cli_bad_usage("simulate", "unknown option");
        }
    }
    if (optind != argc - 1)
        return cli_bad_usage("simulate", "expected exactly one output directory");
    shg_err e;
    shg_err_clear(&e);
    if (shg_sim_write_corpus(argv[optind], (uint64_t)seed, &e))
        return cli_fail("simulate", &e);
    fprintf(stderr, "simulate: corpus written to %s (seed %ld)\n", argv[optind], seed);
    return 0;
}
