/* convert.c - shigusa convert: a recording, BVH or text matrix to json,
 * csv or bvh. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "clean.h"
#include "cli.h"
#include "paths.h"

/* --clean: r moved out of the hand's volumes with the training's windows
 * (the shipped ones), what moved to standard error. */
static shg_status clean_recording(shg_recording *r, shg_err *e)
{
    char q[16], dw[4096], aw[4096];
    shg_windows w;
    shg_windows_default(&w);
    shg_clean_stats cs;
    shg_status st = shg_paths_training(NULL, NULL, q, sizeof q, dw, aw, sizeof dw, e);
    if (!st)
        st = shg_windows_load(&w, dw, aw, e);
    if (!st)
        st = shg_recording_check(r, e);
    if (!st)
        st = shg_recording_clean(r, &w, NULL, &cs, e);
    if (st)
        return st;
    fprintf(stderr,
            "{\"frames\":%d,\"penetrating_frames\":%ld,\"deepest_mm\":%.3f,"
            "\"moved_frames\":%ld,\"largest_change_deg\":%.3f}\n",
            r->nframes, cs.penetrating, cs.deepest, cs.moved, cs.largest);
    return SHG_OK;
}

int cli_convert(int argc, char **argv)
{
    static const struct option opts[] = {{"format", required_argument, 0, 'f'},
                                         {"output", required_argument, 0, 'o'},
                                         {"fps", required_argument, 0, 'r'},
                                         {"precision", required_argument, 0, 'p'},
                                         {"clean", no_argument, 0, 'c'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *fmt = NULL, *outp = NULL;
    long fps = 30, prec = 4;
    int c, clean = 0;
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
        case 'c':
            clean = 1;
            break;
        case 'h':
            printf("usage: shigusa convert --format json|csv|bvh [OPTIONS] FILE\n\n"
                   "Convert a recording (.json corpus format, .bvh with shigusa's hierarchy,\n"
                   ".txt matrix of 45 numbers a line) to another format.\n\n"
                   "  -f, --format F      json (corpus format), csv (header of channel names),\n"
                   "                      bvh (shigusa's hand hierarchy)\n"
                   "  -o, --output FILE   write here atomically (default: standard output)\n"
                   "      --fps N         frame rate of a .txt input (default 30)\n"
                   "      --precision N   decimals of the angles (default 4)\n"
                   "      --clean         move frames whose fingers interpenetrate out of the\n"
                   "                      hand's volumes, as training does (what moved goes to\n"
                   "                      standard error as JSON; docs/hand-volume.md)\n");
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
    if (clean && clean_recording(r, &e)) {
        shg_recording_free(r);
        return cli_fail("convert", &e);
    }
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
