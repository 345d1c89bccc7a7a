/* export.c - shigusa export: the model as an HTS voice for hts_engine_API
 * (docs/htsvoice.md). */
#include <getopt.h>
#include <stdio.h>

#include "cli.h"
#include "htsvoice.h"
#include "model.h"

int cli_export(int argc, char **argv)
{
    static const struct option opts[] = {{"htsvoice", no_argument, 0, 'H'},
                                         {"output", required_argument, 0, 'o'},
                                         {"no-gv", no_argument, 0, 'G'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *outp = NULL;
    int hts = 0, gv = 1, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "Ho:h", opts, NULL)) != -1) {
        switch (c) {
        case 'H':
            hts = 1;
            break;
        case 'o':
            outp = optarg;
            break;
        case 'G':
            gv = 0;
            break;
        case 'h':
            printf("usage: shigusa export --htsvoice -o VOICE MODEL\n\n"
                   "Write a trained model as an HTS voice (format 1.0) that hts_engine_API 1.10\n"
                   "loads: five finger streams of 9 angles, their trees and pdfs, the duration\n"
                   "tree, the windows and the GV pdfs (docs/htsvoice.md). Label files for it:\n"
                   "shigusa synth -f lab.\n\n"
                   "      --htsvoice       the HTS voice format (the only one)\n"
                   "  -o, --output FILE    write here atomically (default: standard output)\n"
                   "      --no-gv          leave the GV pdfs out (USE_GV 0)\n");
            return 0;
        default:
            return cli_bad_usage("export", "unknown option");
        }
    }
    if (!hts)
        return cli_bad_usage("export", "say the format: --htsvoice");
    if (optind + 1 != argc)
        return cli_bad_usage("export", "expected exactly one model file");
    shg_err e;
    shg_err_clear(&e);
    shg_model *m = NULL;
    if (shg_model_load(argv[optind], &m, &e))
        return cli_fail("export", &e);
    shg_dbuf out;
    shg_dbuf_init(&out, (size_t)1 << 30);
    int rc = shg_htsvoice_write(m, gv, &out, &e) ? cli_fail("export", &e) : cli_write_out(outp, &out);
    shg_dbuf_clear(&out);
    shg_model_free(m);
    return rc;
}
