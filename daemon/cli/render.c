/* render.c - shigusa render: frames of a recording as SVG (Fig. 1 pose,
 * Fig. 5 strip). */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

#include "cli.h"
#include "render.h"

int cli_render(int argc, char **argv)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'},
                                         {"frames", required_argument, 0, 'f'},
                                         {"count", required_argument, 0, 'n'},
                                         {"columns", required_argument, 0, 'c'},
                                         {"title", required_argument, 0, 't'},
                                         {"yaw", required_argument, 0, 'y'},
                                         {"pitch", required_argument, 0, 'p'},
                                         {"volumes", no_argument, 0, 'V'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *outp = NULL, *frames_arg = NULL;
    long count = 0, cols = 0;
    shg_render_opts ro;
    shg_render_default_opts(&ro);
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:f:n:c:t:y:p:h", opts, NULL)) != -1) {
        long v;
        switch (c) {
        case 'o':
            outp = optarg;
            break;
        case 'f':
            frames_arg = optarg;
            break;
        case 'n':
            if (!cli_parse_long(optarg, 1, 1000, &count))
                return cli_bad_usage("render", "--count needs an integer in [1, 1000]");
            break;
        case 'c':
            if (!cli_parse_long(optarg, 1, 1000, &cols))
                return cli_bad_usage("render", "--columns needs an integer in [1, 1000]");
            break;
        case 't':
            ro.title = optarg;
            break;
        case 'V':
            ro.volumes = 1;
            break;
        case 'y':
        case 'p':
            if (!cli_parse_long(optarg, -180, 180, &v))
                return cli_bad_usage("render", "--yaw/--pitch need degrees in [-180, 180]");
            if (c == 'y')
                ro.yaw = (double)v;
            else
                ro.pitch = (double)v;
            break;
        case 'h':
            printf("usage: shigusa render [OPTIONS] FILE\n\n"
                   "Draw frames of a recording (.json, .bvh with shigusa's hierarchy, or .txt\n"
                   "matrix) as an SVG: a perspective skeleton, spheres at joints and tips.\n\n"
                   "  -o, --output FILE   write here (default: standard output)\n"
                   "  -f, --frames LIST   comma-separated frame indices (e.g. 0,30,60)\n"
                   "  -n, --count N       N frames evenly spaced (default: one per segment,\n"
                   "                      at its middle; frame 0 when unlabelled)\n"
                   "  -c, --columns N     cells per row (default: all in one row)\n"
                   "  -t, --title TEXT    caption above the drawing\n"
                   "      --yaw DEG, --pitch DEG   camera angles (default 25, -20)\n"
                   "      --volumes       draw bones and joints at the capsule radii the\n"
                   "                      interpenetration measures use (docs/hand-volume.md)\n");
            return 0;
        default:
            return cli_bad_usage("render", "unknown option");
        }
    }
    if (optind != argc - 1)
        return cli_bad_usage("render", "expected exactly one input file");
    ro.columns = (int)cols;
    shg_err e;
    shg_err_clear(&e);
    shg_recording *r = NULL;
    if (cli_load_any(argv[optind], 30, &r, &e))
        return cli_fail("render", &e);
    int idx[1000], n = 0;
    if (frames_arg) {
        const char *p = frames_arg;
        while (*p) {
            char *end;
            errno = 0;
            long v = strtol(p, &end, 10);
            if (end == p || errno || v < 0 || v >= r->nframes || n >= 1000) {
                shg_recording_free(r);
                fprintf(stderr, "%s render: --frames: '%s' is not a list of frame indices in [0, %d)\n",
                        cli_prog, frames_arg, r ? 0 : 0);
                return 2;
            }
            idx[n++] = (int)v;
            p = *end == ',' ? end + 1 : end;
            if (*end && *end != ',') {
                shg_recording_free(r);
                return cli_bad_usage("render", "--frames must be comma-separated integers");
            }
        }
    } else if (count > 0) {
        for (int i = 0; i < count; i++)
            idx[n++] = count == 1 ? 0 : (int)((double)i * (r->nframes - 1) / (count - 1));
    } else if (r->nseg > 0) {
        for (int i = 0; i < r->nseg && n < 1000; i++)
            idx[n++] = (r->seg[i].start + r->seg[i].end) / 2;
    } else {
        idx[n++] = 0;
    }
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)256 << 20);
    shg_status st = shg_render_svg(r, shg_skeleton_default(), idx, n, &ro, &b);
    int rc;
    if (st) {
        fprintf(stderr, "%s render: %s\n", cli_prog, shg_strerror(st));
        rc = 1;
    } else {
        rc = cli_write_out(outp, &b);
    }
    shg_dbuf_clear(&b);
    shg_recording_free(r);
    return rc;
}
