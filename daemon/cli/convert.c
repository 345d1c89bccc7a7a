/* convert.c - shigusa convert: a recording, BVH or text matrix to json,
 * csv or bvh. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "cli.h"

int cli_convert(int argc, char **argv)
{
    static const struct option opts[] = {{"format", required_argument, 0, 'f'},
                                         {"output", required_argument, 0, 'o'},
                                         {"fps", required_argument, 0, 'r'},
                                         {"precision", required_argument, 0, 'p'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *fmt = NULL, *outp = NULL;
    long fps = 30, prec = 4;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "f:o:r:p:h", opts, NULL)) != -1) {
        switch (c) {
        case 'f':
            fmt = optarg;
            break;
        case 'o':
            outp = optarg;
            break;
        case 'r':
            if (!cli_parse_long(optarg, 1, 1000, &fps))
                return cli_bad_usage("convert", "--fps needs an integer in [1, 1000]");
            break;
        case 'p':
            if (!cli_parse_long(optarg, 0, 9, &prec))
                return cli_bad_usage("convert", "--precision needs an integer in [0, 9]");
            break;
        case 'h':
            printf("usage: shigusa convert --format json|csv|bvh [OPTIONS] FILE\n\n"
                   "Convert a recording (.json corpus format, .bvh with shigusa's hierarchy,\n"
                   ".txt matrix of 45 numbers a line) to another format.\n\n"
                   "  -f, --format F      json (corpus format), csv (header of channel names),\n"
                   "                      bvh (shigusa's hand hierarchy)\n"
                   "  -o, --output FILE   write here atomically (default: standard output)\n"
                   "      --fps N         frame rate of a .txt input (default 30)\n"
                   "      --precision N   decimals of the angles (default 4)\n");
            return 0;
        default:
            return cli_bad_usage("convert", "unknown option");
        }
    }
    if (!fmt)
        return cli_bad_usage("convert", "--format is required (json, csv or bvh)");
    if (strcmp(fmt, "json") && strcmp(fmt, "csv") && strcmp(fmt, "bvh"))
        return cli_bad_usage("convert", "--format must be json, csv or bvh");
    if (optind != argc - 1)
        return cli_bad_usage("convert", "expected exactly one input file");
    shg_err e;
    shg_err_clear(&e);
    shg_recording *r = NULL;
    if (cli_load_any(argv[optind], (double)fps, &r, &e))
        return cli_fail("convert", &e);
    if (!strcmp(fmt, "json") && r->nseg == 0) {
        /* an unlabelled input becomes one segment labelled "unlabelled" */
        shg_segment *s = realloc(r->seg, sizeof *s);
        if (!s) {
            shg_recording_free(r);
            fprintf(stderr, "%s: out of memory\n", cli_prog);
            return 1;
        }
        r->seg = s;
        r->nseg = 1;
        snprintf(s->label, SHG_LABEL_MAX, "unlabelled");
        s->start = 0;
        s->end = r->nframes;
    }
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)2 << 30);
    if (!strcmp(fmt, "json"))
        shg_recording_to_json(r, (int)prec, &b);
    else if (!strcmp(fmt, "csv"))
        shg_recording_to_csv(r, (int)prec, &b);
    else
        shg_bvh_write(r, shg_skeleton_default(), (int)prec, &b);
    int rc = cli_write_out(outp, &b);
    shg_dbuf_clear(&b);
    shg_recording_free(r);
    return rc;
}
