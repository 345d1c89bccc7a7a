/* train.c - shigusa train: train a clustered trimotion model on a corpus
 * directory (docs/training.md). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>

#include "cli.h"
#include "model.h"
#include "paths.h"
#include "question.h"
#include "shapes.h"
#include "train.h"

static void progress(void *ctx, const char *stage, int iter, double llpf)
{
    (void)ctx;
    if (isnan(llpf))
        fprintf(stderr, "train: %-14s done\n", stage);
    else
        fprintf(stderr, "train: %-14s iteration %2d  log-likelihood/frame %.4f\n", stage, iter,
                llpf);
}


int cli_train(int argc, char **argv)
{
    static const struct option opts[] = {{"corpus", required_argument, 0, 'c'},
                                         {"output", required_argument, 0, 'o'},
                                         {"config", required_argument, 0, 'C'},
                                         {"questions", required_argument, 0, 'q'},
                                         {"shapes", required_argument, 0, 's'},
                                         {"mdl", required_argument, 0, 'm'},
                                         {"var-floor", required_argument, 0, 'v'},
                                         {"min-occ", required_argument, 0, 'n'},
                                         {"keep-penetration", no_argument, 0, 'K'},
                                         {"quiet", no_argument, 0, 'Q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *corpus = NULL, *outp = NULL, *confdir = NULL, *qdir = NULL, *shapes = NULL;
    int quiet = 0;
    shg_train_opts to;
    shg_train_default_opts(&to);
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "c:o:C:q:s:m:v:n:Qh", opts, NULL)) != -1) {
        switch (c) {
        case 'c':
            corpus = optarg;
            break;
        case 'o':
            outp = optarg;
            break;
        case 'C':
            confdir = optarg;
            break;
        case 'q':
            qdir = optarg;
            break;
        case 's':
            shapes = optarg;
            break;
        case 'm':
            if (!cli_parse_double_arg(optarg, 0, 1000, &to.mdl_alpha))
                return cli_bad_usage("train", "--mdl needs a number in [0, 1000]");
            break;
        case 'v':
            if (!cli_parse_double_arg(optarg, 1e-6, 1, &to.var_floor))
                return cli_bad_usage("train", "--var-floor needs a fraction in [1e-6, 1]");
            break;
        case 'n':
            if (!cli_parse_double_arg(optarg, 1, 1e9, &to.min_occ))
                return cli_bad_usage("train", "--min-occ needs a number of frames >= 1");
            break;
        case 'K':
            to.keep_penetration = 1;
            break;
        case 'Q':
            quiet = 1;
            break;
        case 'h':
            printf("usage: shigusa train --corpus DIR -o MODEL [OPTIONS]\n\n"
                   "Train per-finger clustered trimotion HMMs on every *.json recording in DIR\n"
                   "and write the model atomically to MODEL. Progress (stage, iteration,\n"
                   "log-likelihood per frame) goes to standard error.\n\n"
                   "  -c, --corpus DIR      directory of recordings (docs/corpus-format.md)\n"
                   "  -o, --output MODEL    model file to write\n"
                   "  -C, --config DIR      configuration directory with windows/\n"
                   "                        (default: the shipped one, see shigusa(1) FILES)\n"
                   "  -s, --shapes FILE     the shape table (default: shapes.txt of the data search\n"
                   "                        list, see shigusa(1) FILES, else the built-in copy):\n"
                   "                        every label must be a shape of it,\n"
                   "                        the questions are generated from the finger states\n"
                   "                        (docs/hand-shapes.md)\n"
                   "  -q, --questions DIR   hand-written question files {thumb,index,middle,ring,\n"
                   "                        little,dur}.hed over plain label contexts instead of the\n"
                   "                        shape table (windows from DIR/../windows when there,\n"
                   "                        else the shipped ones)\n"
                   "      --mdl ALPHA       MDL factor of the tree stopping rule (default 1)\n"
                   "      --var-floor F     variance floor, fraction of the global variance (0.01)\n"
                   "      --min-occ N       minimum occupancy of a tree leaf in frames (10)\n"
                   "      --keep-penetration  train on frames whose fingers interpenetrate as\n"
                   "                        they are (default: such frames are first moved out of\n"
                   "                        the hand's volumes, docs/hand-volume.md)\n"
                   "      --quiet           no progress output\n");
            return 0;
        default:
            return cli_bad_usage("train", "unknown option");
        }
    }
    if (!corpus || !outp)
        return cli_bad_usage("train", "--corpus and --output are required");
    if (optind != argc)
        return cli_bad_usage("train", "unexpected argument");
    if (qdir && shapes)
        return cli_bad_usage("train", "--questions and --shapes exclude each other");
    char qbuf[4096], dw[4096], aw[4096];
    shg_err e;
    shg_err_clear(&e);
    int rc = 1;
    shg_qset *qs[SHG_NSTREAM + 1] = {0};
    shg_corpus *cp = NULL;
    shg_model *m = NULL;
    shg_shapes *table = NULL;
    if (!qdir && (shapes ? shg_shapes_load(shapes, &table, &e) : shg_paths_shapes(&table, &e))) {
        cli_fail("train", &e);
        goto out;
    }
    to.shapes = table;
    if (shg_paths_training(confdir, qdir, qbuf, sizeof qbuf, dw, aw, sizeof dw, &e) ||
        shg_train_setup(qdir ? qbuf : NULL, dw, aw, &to, qs, &e) ||
        shg_corpus_load(corpus, NULL, &cp, &e)) {
        cli_fail("train", &e);
        goto out;
    }
    to.progress = quiet ? NULL : progress;
    to.corpus_name = corpus;
    shg_train_report rep;
    if (shg_train(cp->rec, cp->n, &to, &m, &rep, &e)) {
        cli_fail("train", &e);
        goto out;
    }
    if (shg_model_save(m, outp, &e)) {
        cli_fail("train", &e);
        goto out;
    }
    if (!quiet && rep.clean.not_cleaned)
        fprintf(stderr,
                "train: %d recordings trained on as they are: moving them out of the hand ran "
                "past its work budget (docs/hand-volume.md)\n",
                rep.clean.not_cleaned);
    if (!quiet && rep.clean.penetrating)
        fprintf(stderr,
                "train: %ld frames interpenetrated (deepest %.1f mm): %ld frames moved out of "
                "the hand, by at most %.1f deg (--keep-penetration keeps them)\n",
                rep.clean.penetrating, rep.clean.deepest, rep.clean.moved, rep.clean.largest);
    if (!quiet)
        fprintf(stderr,
                "train: %d recordings, %d frames, %d segments, %d contexts in %.2f s -> %s "
                "(version %s)\n",
                rep.recordings, rep.frames, rep.segments, rep.contexts, rep.seconds, outp,
                shg_model_version(m));
    rc = 0;
out:
    shg_model_free(m);
    shg_shapes_free(table);
    shg_corpus_free(cp);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(qs[s]);
    return rc;
}
