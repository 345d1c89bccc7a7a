/* import.c - shigusa import: a capture (a BVH of any hand skeleton or
 * glove rows) and its label track as a corpus recording (docs/import.md). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "cli.h"
#include "fileio.h"
#include "import.h"
#include "labeltrack.h"

static int read_small(const char *path, char **data, size_t *len, shg_err *e)
{
    return shg_file_read(path, (size_t)1 << 30, data, len, e) ? -1 : 0;
}

int cli_import(int argc, char **argv)
{
    static const struct option opts[] = {{"map", required_argument, 0, 'm'},
                                         {"glove", required_argument, 0, 'g'},
                                         {"labels", required_argument, 0, 'l'},
                                         {"label-format", required_argument, 0, 'F'},
                                         {"tier", required_argument, 0, 't'},
                                         {"hand", required_argument, 0, 'H'},
                                         {"fps", required_argument, 0, 'r'},
                                         {"precision", required_argument, 0, 'p'},
                                         {"output", required_argument, 0, 'o'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *mapp = NULL, *glovep = NULL, *labp = NULL, *outp = NULL;
    shg_import_opts io;
    shg_import_default(&io);
    long fps = 30, prec = 4;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "m:g:l:F:t:H:r:p:o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'm':
            mapp = optarg;
            break;
        case 'g':
            glovep = optarg;
            break;
        case 'l':
            labp = optarg;
            break;
        case 'F': {
            shg_lt_format f;
            if (!shg_labeltrack_format_named(optarg, &f))
                return cli_bad_usage("import", "--label-format is audacity, htk or elan");
            io.label_format = (int)f;
            break;
        }
        case 't':
            io.tier = optarg;
            break;
        case 'H':
            if (strcmp(optarg, "right") && strcmp(optarg, "left"))
                return cli_bad_usage("import", "--hand is right or left");
            io.hand = strcmp(optarg, "right") ? SHG_HAND_LEFT : SHG_HAND_RIGHT;
            break;
        case 'r':
            if (!cli_parse_long(optarg, 1, 1000, &fps))
                return cli_bad_usage("import", "--fps needs an integer in [1, 1000]");
            break;
        case 'p':
            if (!cli_parse_long(optarg, 0, 9, &prec))
                return cli_bad_usage("import", "--precision needs an integer in [0, 9]");
            break;
        case 'o':
            outp = optarg;
            break;
        case 'h':
            printf("usage: shigusa import [OPTIONS] INPUT -o RECORDING.json\n\n"
                   "Turn a capture into a recording of the corpus format (docs/import.md):\n"
                   "a BVH of any hand skeleton (Mixamo, Rokoko/Perception Neuron, Leap,\n"
                   "VRM, Unity, Unreal, Vicon names are recognised), or data-glove rows\n"
                   "with --glove; resampled to --fps; labelled from a label track.\n"
                   "What was mapped, missing or dropped is printed (JSON) on stderr.\n\n"
                   "  -m, --map FILE          BVH joint map, for names not recognised\n"
                   "  -g, --glove MAP         INPUT is glove rows read through MAP (e.g.\n"
                   "                          share/shigusa/import/cyberglove22.glove)\n"
                   "  -l, --labels FILE       label track: Audacity .txt, HTK .lab, ELAN .eaf\n"
                   "      --label-format F    audacity, htk or elan (default: by name/content)\n"
                   "      --tier NAME         the ELAN tier (default: the only one)\n"
                   "      --hand right|left   the BVH hand to take (default: right if any);\n"
                   "                          a left hand is mirrored to a right hand\n"
                   "      --fps N             output frame rate (default 30)\n"
                   "  -p, --precision N       decimals of the angles (default 4)\n"
                   "  -o, --output FILE       write here atomically (default: standard output)\n");
            return 0;
        default:
            return cli_bad_usage("import", "unknown option");
        }
    }
    if (optind != argc - 1)
        return cli_bad_usage("import", "expected exactly one input file");
    if (mapp && glovep)
        return cli_bad_usage("import", "--map is for BVH input, --glove for glove rows: not both");
    const char *inp = argv[optind];
    io.input_name = inp;
    io.fps = (double)fps;
    shg_err e;
    shg_err_clear(&e);
    char *in = NULL, *map = NULL, *glove = NULL, *lab = NULL;
    size_t in_len = 0;
    int rc = 1;
    shg_recording *r = NULL;
    shg_dbuf rep, out;
    shg_dbuf_init(&rep, 1 << 20);
    shg_dbuf_init(&out, (size_t)2 << 30);
    if (read_small(inp, &in, &in_len, &e) ||
        (mapp && read_small(mapp, &map, &io.map_len, &e)) ||
        (glovep && read_small(glovep, &glove, &io.glove_len, &e)) ||
        (labp && read_small(labp, &lab, &io.labels_len, &e))) {
        rc = cli_fail("import", &e);
        goto done;
    }
    io.map = map, io.map_name = mapp;
    io.glove = glove, io.glove_name = glovep;
    io.labels = lab, io.labels_name = labp;
    if (shg_import(in, in_len, &io, &r, &rep, &e)) {
        rc = cli_fail("import", &e);
        goto done;
    }
    if (r->nseg == 0) {
        /* the corpus format needs labels: one segment says there are none */
        r->seg[0].start = 0;
        r->seg[0].end = r->nframes;
        snprintf(r->seg[0].label, SHG_LABEL_MAX, "unlabelled");
        r->nseg = 1;
        fprintf(stderr, "%s import: no --labels: one segment labelled 'unlabelled'\n", cli_prog);
    }
    fprintf(stderr, "%s import: %.*s\n", cli_prog, (int)rep.len, rep.data ? rep.data : "");
    shg_recording_to_json(r, (int)prec, &out);
    rc = cli_write_out(outp, &out);
done:
    shg_dbuf_clear(&rep);
    shg_dbuf_clear(&out);
    shg_recording_free(r);
    free(in);
    free(map);
    free(glove);
    free(lab);
    return rc;
}
