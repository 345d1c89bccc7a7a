/* synth.c - shigusa synth: the joint angles of a label sequence in any
 * output format. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "labels.h"
#include "model.h"
#include "output.h"
#include "paths.h"
#include "rig.h"
#include "synth.h"

int cli_synth(int argc, char **argv)
{
    static const struct option opts[] = {{"model", required_argument, 0, 'm'},
                                         {"format", required_argument, 0, 'f'},
                                         {"output", required_argument, 0, 'o'},
                                         {"speed", required_argument, 0, 's'},
                                         {"gv", no_argument, 0, 'g'},
                                         {"gv-weight", required_argument, 0, 'w'},
                                         {"precision", required_argument, 0, 'p'},
                                         {"mode", required_argument, 0, 'M'},
                                         {"max-frames", required_argument, 0, 'x'},
                                         {"variation", required_argument, 0, 'V'},
                                         {"seed", required_argument, 0, 'S'},
                                         {"start-pose", required_argument, 0, 'P'},
                                         {"start-velocity", required_argument, 0, 'Y'},
                                         {"continue", required_argument, 0, 'C'},
                                         {"no-hold-edges", no_argument, 0, 'E'},
                                         {"allow-penetration", no_argument, 0, 'N'},
                                         {"rig", required_argument, 0, 'R'},
                                         {"hand", required_argument, 0, 'L'},
                                         {"units", required_argument, 0, 'U'},
                                         {"left-labels", required_argument, 0, 'B'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *model = NULL, *outp = NULL, *cont = NULL, *rigname = NULL, *left_text = NULL;
    int both = 0;
    long seed = 0;
    shg_output_opts oo;
    shg_output_default(&oo);
    shg_rig rig;
    shg_format fmt = SHG_FMT_JSON;
    shg_synth_opts so;
    shg_synth_default_opts(&so);
    long prec = 4, maxf = 108000; /* an hour at 30 fps, as the daemon's max_frames */
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "m:f:o:s:gw:p:M:x:h", opts, NULL)) != -1) {
        switch (c) {
        case 'm':
            model = optarg;
            break;
        case 'f':
            if (!shg_format_parse(optarg, &fmt))
                return cli_bad_usage("synth", "--format must be json, csv, bvh, f32, pdf, recording, lab, glb, quat or quat-f32");
            break;
        case 'o':
            outp = optarg;
            break;
        case 's':
            if (!cli_parse_double_arg(optarg, 0.1, 10, &so.speed))
                return cli_bad_usage("synth", "--speed needs a factor in [0.1, 10]");
            break;
        case 'g':
            so.gv = 1;
            break;
        case 'w':
            if (!cli_parse_double_arg(optarg, 0, 10, &so.gv_weight))
                return cli_bad_usage("synth", "--gv-weight needs a number in [0, 10]");
            break;
        case 'p':
            if (!cli_parse_long(optarg, 0, 9, &prec))
                return cli_bad_usage("synth", "--precision needs an integer in [0, 9]");
            break;
        case 'M':
            if (!strcmp(optarg, "mlpg"))
                so.mode = SHG_SYNTH_MLPG;
            else if (!strcmp(optarg, "means"))
                so.mode = SHG_SYNTH_MEANS;
            else if (!strcmp(optarg, "keypose"))
                so.mode = SHG_SYNTH_KEYPOSE;
            else if (!strcmp(optarg, "paper"))
                so.mode = SHG_SYNTH_PAPER;
            else
                return cli_bad_usage("synth", "--mode must be mlpg, means, keypose or paper");
            break;
        case 'x':
            if (!cli_parse_long(optarg, 1, 100000000L, &maxf))
                return cli_bad_usage("synth", "--max-frames needs a positive integer");
            break;
        case 'V':
            if (!cli_parse_double_arg(optarg, 0, 2, &so.variation))
                return cli_bad_usage("synth", "--variation needs a number in [0, 2]");
            break;
        case 'S':
            if (!cli_parse_long(optarg, 0, 2147483647L, &seed))
                return cli_bad_usage("synth", "--seed needs a non-negative integer");
            so.seed = (uint64_t)seed;
            break;
        case 'P':
            if (!cli_parse_angles(optarg, so.start_pose))
                return cli_bad_usage("synth", "--start-pose needs 45 comma-separated angles");
            so.has_start_pose = 1;
            break;
        case 'Y':
            if (!cli_parse_angles(optarg, so.start_velocity))
                return cli_bad_usage("synth", "--start-velocity needs 45 comma-separated numbers");
            so.has_start_velocity = 1;
            break;
        case 'C':
            cont = optarg;
            break;
        case 'E':
            so.hold_edges = 0;
            break;
        case 'N':
            so.allow_penetration = 1;
            break;
        case 'R':
            rigname = optarg;
            break;
        case 'L':
            if (strcmp(optarg, "right") && strcmp(optarg, "left") && strcmp(optarg, "both"))
                return cli_bad_usage("synth", "--hand must be right, left or both");
            oo.hand = !strcmp(optarg, "left") ? SHG_HAND_LEFT : SHG_HAND_RIGHT;
            both = !strcmp(optarg, "both");
            break;
        case 'B':
            left_text = optarg;
            break;
        case 'U':
            if (!strcmp(optarg, "m"))
                oo.bvh_scale = 0.001;
            else if (!strcmp(optarg, "cm"))
                oo.bvh_scale = 0.1;
            else if (!strcmp(optarg, "mm"))
                oo.bvh_scale = 1;
            else
                return cli_bad_usage("synth", "--units must be m, cm or mm");
            break;
        case 'h':
            printf("usage: shigusa synth -m MODEL [OPTIONS] LABELS...\n\n"
                   "Generate the 45 joint angles of a label sequence, e.g.\n"
                   "  shigusa synth -m build/default.shg g 1 c 3 4 p\n"
                   "A label may carry a target length in seconds: g:0.8 (spread over its\n"
                   "states as hts_engine_API does). Labels may also be given as one argument.\n\n"
                   "  -m, --model FILE     trained model (shigusa train)\n"
                   "  -f, --format F       json (default), csv, bvh, f32 (float32 angles),\n"
                   "                       pdf (float32 means and variances the solver used),\n"
                   "                       recording (the corpus format, segments as labels),\n"
                   "                       lab (HTS full-context labels for an exported voice),\n"
                   "                       glb (glTF 2.0: skinned hand mesh and its animation),\n"
                   "                       quat, quat-f32 (joint rotations as quaternions)\n"
                   "  -o, --output FILE    write here atomically (default: standard output)\n"
                   "  -s, --speed S        speed factor for labels without a target (default 1)\n"
                   "  -g, --gv             global-variance generation\n"
                   "      --gv-weight W    GV mean weight (default 1)\n"
                   "  -p, --precision N    decimals in text formats (default 4)\n"
                   "      --mode M         mlpg (default); means, keypose or paper (baselines;\n"
                   "                       paper: the method as the paper states it)\n"
                   "      --max-frames N   refuse requests longer than N frames (default 108000,\n"
                   "                       an hour at 30 fps)\n"
                   "      --variation V    natural variation: 0 the mean trajectory (default),\n"
                   "                       1 the model's own spread (durations, pose, motion)\n"
                   "      --seed N         seed of the variation (default 0; same seed, same bytes)\n"
                   "      --start-pose LIST      start exactly at these 45 angles (comma-separated,\n"
                   "                             channel order), e.g. the last frame played\n"
                   "      --start-velocity LIST  and with these 45 velocities (degrees/second)\n"
                   "      --continue FILE  start from the last frame of FILE (a recording, e.g. the\n"
                   "                       previous -f recording output) with its velocity\n"
                   "      --no-hold-edges  do not start and end at rest in the first/last pose\n"
                   "      --allow-penetration  skip the non-interpenetration constraints (for\n"
                   "                       comparison; by default no frame has fingers inside\n"
                   "                       each other, docs/hand-volume.md)\n"
                   "      --rig NAME|FILE  bone names and rest axes for bvh, glb, quat: shigusa\n"
                   "                       (default), vrm, mixamo, unity, webxr, or a .rig file\n"
                   "      --hand SIDE      right (default), left (the mirrored hand), or both\n"
                   "                       (-f glb: LABELS for the right hand, --left-labels)\n"
                   "      --left-labels L  the left hand's labels with --hand both\n"
                   "      --units U        BVH offsets in m (default), cm or mm\n");
            return 0;
        default:
            return cli_bad_usage("synth", "unknown option");
        }
    }
    if (!model)
        return cli_bad_usage("synth", "--model is required");
    if (optind >= argc)
        return cli_bad_usage("synth", "no labels given (e.g. g 1 c 3 4 p)");
    so.max_frames = (int)maxf;
    so.keep_pdf = fmt == SHG_FMT_PDF;
    if (both != (left_text != NULL))
        return cli_bad_usage("synth", "--hand both and --left-labels go together");
    if (both && fmt != SHG_FMT_GLB)
        return cli_bad_usage("synth", "--hand both needs -f glb (two hands in one file)");
    if (cont) {
        shg_recording *pr = NULL;
        shg_err ce;
        shg_err_clear(&ce);
        if (cli_load_any(cont, 30, &pr, &ce))
            return cli_fail("synth", &ce);
        if (pr->nframes < 1) {
            shg_recording_free(pr);
            fprintf(stderr, "%s synth: %s has no frames to continue from\n", cli_prog, cont);
            return 1;
        }
        shg_synth_continue_from(&so, pr->frames, pr->nframes, pr->fps);
        shg_recording_free(pr);
    }
    shg_dbuf text;
    shg_dbuf_init(&text, 1 << 24);
    for (int i = optind; i < argc; i++)
        shg_dbuf_printf(&text, "%s%s", i > optind ? " " : "", argv[i]);
    shg_err e;
    shg_err_clear(&e);
    int rc = 1;
    shg_model *m = NULL;
    shg_synth_label *labels = NULL;
    shg_synth_ws *ws = NULL;
    shg_synth_result *res = NULL;
    shg_dbuf out;
    shg_dbuf_init(&out, (size_t)4 << 30);
    int n = 0;
    if (text.status) {
        fprintf(stderr, "%s synth: the label list is too long\n", cli_prog);
        goto done;
    }
    if (shg_labels_parse(text.data, 1000000, &labels, &n, &e)) {
        rc = cli_fail("synth", &e);
        goto done;
    }
    if (shg_model_load(model, &m, &e) || shg_synth_ws_new(&ws) ||
        shg_synthesize(m, labels, n, &so, ws, &res, &e)) {
        if (e.code == SHG_ELIMIT) /* say which knob it is */
            snprintf(e.msg + strlen(e.msg), sizeof e.msg - strlen(e.msg),
                     " (--max-frames N raises it)");
        rc = cli_fail("synth", &e);
        goto done;
    }
    if (rigname) {
        if (shg_paths_rig(rigname, &rig, &e)) {
            rc = cli_fail("synth", &e);
            goto done;
        }
        oo.rig = &rig;
    }
    shg_synth_result *lres = NULL;
    if (both) {
        shg_synth_label *ll = NULL;
        int nl = 0;
        if (shg_labels_parse(left_text, 1000000, &ll, &nl, &e) ||
            shg_synthesize(m, ll, nl, &so, ws, &lres, &e)) {
            free(ll);
            shg_err_prefix(&e, "--left-labels");
            rc = cli_fail("synth", &e);
            goto done;
        }
        free(ll);
    }
    shg_status wst = lres ? shg_result_write_both(res, lres, fmt, &oo, &out)
                          : shg_result_write_ex(res, shg_model_version(m), fmt, (int)prec, &oo, &out);
    shg_synth_result_free(lres);
    if (wst) {
        fprintf(stderr, "%s synth: cannot format the result: %s\n", cli_prog,
                shg_strerror(out.status ? out.status : SHG_EINVAL));
        goto done;
    }
    rc = cli_write_out(outp, &out);
    if (!rc)
        fprintf(stderr, "synth: %d labels, %d frames (%.2f s at %g fps)\n", n, res->nframes,
                res->nframes / res->fps, res->fps);
done:
    shg_dbuf_free(&out);
    shg_dbuf_free(&text);
    shg_synth_result_free(res);
    shg_synth_ws_free(ws);
    free(labels);
    shg_model_free(m);
    return rc;
}
