/* synth.c - shigusa synth: the joint angles of a label sequence in any
 * output format. */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avatar.h"
#include "cli.h"
#include "fileio.h"
#include "labels.h"
#include "model.h"
#include "options.h"
#include "output.h"
#include "paths.h"
#include "request.h"
#include "rig.h"
#include "synth.h"

/* "synth", or "play" (shigusa play: the same options, the frames sent
 * live instead of written, vmc_play.c) */
static const char *cmd = "synth";

/* The command line's own options (the synthesis options are options.h's
 * table): getopt values past the table's. */
enum {
    OPT_MODEL = 'm',
    OPT_OUTPUT = 'o',
    OPT_HELP = 'h',
    OPT_CONTINUE = 1000,
    OPT_STREAM,
    OPT_VMC,
    OPT_FROM,
    OPT_ROW = 2000
};

static void help_line(const char *left, const char *text)
{
    /* the text at column 23, or two spaces after a longer left side;
     * its further lines under its first */
    int col = printf("  %s", left);
    printf("%*s", col < 21 ? 23 - col : 2, "");
    for (const char *s = text; *s; s++) {
        putchar(*s);
        if (*s == '\n')
            printf("%23s", "");
    }
    putchar('\n');
}

static void help(void)
{
    if (!strcmp(cmd, "play")) {
        printf("usage: shigusa play --vmc HOST:PORT -m MODEL [OPTIONS] LABELS...\n\n"
               "Send the gesture live to a VMC-protocol receiver (VSeeFace, VMC receivers,\n"
               "UDP port 39539 by convention): one OSC bundle a frame in real time, the\n"
               "finger bones as /VMC/Ext/Bone/Pos with Unity's HumanBodyBones names in\n"
               "Unity's axes, then /VMC/Ext/OK and /VMC/Ext/T (docs/avatar.md), e.g.\n"
               "  shigusa play --vmc 127.0.0.1:39539 -m build/default.shg g 1 c 3 4 p\n"
               "The synthesis options are synth's; --rig defaults to unity.\n\n");
        help_line("    --vmc HOST:PORT", "the receiver (an IPv4/IPv6 address or a name)");
        help_line("-m, --model FILE", "trained model (shigusa train)");
        help_line("    --from FILE", "play the frames of an ndjson stream instead (- for\n"
                                     "standard input: a live session's, curl -N ...\n"
                                     "/v1/sessions/ID | shigusa play --vmc ... --from -),\n"
                                     "each at its frame's time; no labels, no model");
    } else {
        printf("usage: shigusa synth -m MODEL [OPTIONS] LABELS...\n\n"
           "Generate the 45 joint angles of a label sequence, e.g.\n"
           "  shigusa synth -m build/default.shg g 1 c 3 4 p\n"
           "A label may carry a target length in seconds: g:0.8 (spread over its\n"
           "states as hts_engine_API does), and the time its hold begins, in seconds\n"
           "from the first frame: p@2.4 or p:0.8@2.4 (docs/synthesis.md, Timelines).\n"
           "Labels may also be given as one argument.\n\n");
        help_line("-m, --model FILE", "trained model (shigusa train)");
        help_line("-o, --output FILE", "write here atomically (default: standard output)");
        help_line("    --stream", "write each chunk of frames as it is made (-f ndjson,\n"
                                  "sse or f32-stream; docs/synthesis.md, Streaming)");
    }
    help_line("    --continue FILE", "start from the last frame of FILE (a recording, e.g. the\n"
                                     "previous -f recording output) with its velocity");
    int n;
    const shg_synth_option *t = shg_synth_options(&n);
    for (int i = 0; i < n; i++) {
        if (!t[i].flag)
            continue;
        char left[64];
        snprintf(left, sizeof left, "%c%c%c --%s%s%s", t[i].short_flag ? '-' : ' ',
                 t[i].short_flag ? t[i].short_flag : ' ', t[i].short_flag ? ',' : ' ', t[i].flag,
                 t[i].arg ? " " : "", t[i].arg ? t[i].arg : "");
        help_line(left, t[i].help);
    }
}

/* One option of the table from the command line: 0, or the usage error. */
static int set_option(const shg_synth_option *o, const char *arg, shg_synth_request *rq,
                      const char **rigname, const char **left_text, const char **skeleton)
{
    char *e;
    char what[64], msg[160];
    int ok = 0;
    switch (o->type) {
    case SHG_OPT_NUMBER:
    case SHG_OPT_INTEGER: {
        errno = 0;
        double v = o->type == SHG_OPT_NUMBER ? strtod(arg, &e) : (double)strtoll(arg, &e, 10);
        ok = e != arg && !*e && !errno && shg_synth_option_number(o, v, rq);
        break;
    }
    case SHG_OPT_BOOL:
        ok = shg_synth_option_bool(o, o->lo != 0, rq);
        break;
    case SHG_OPT_CHOICE:
        if (o->id == SHG_SO_RIG) { /* a name or a .rig file: resolved after the model loads */
            *rigname = arg;
            ok = 1;
        } else {
            ok = shg_synth_option_text(o, arg, rq);
        }
        break;
    case SHG_OPT_ANGLES:
        if (o->id == SHG_SO_START_POSE) {
            ok = rq->opts.has_start_pose = cli_parse_angles(arg, rq->opts.start_pose);
        } else if (o->id == SHG_SO_START_VELOCITY) {
            ok = rq->opts.has_start_velocity = cli_parse_angles(arg, rq->opts.start_velocity);
        } else { /* the left hand's own angles: kept as the right hand's it starts from */
            double *v = o->id == SHG_SO_LEFT_START_POSE ? rq->left_start_pose
                                                         : rq->left_start_velocity;
            ok = cli_parse_angles(arg, v);
            if (ok)
                shg_mirror_angles(v, v, 1);
            if (o->id == SHG_SO_LEFT_START_POSE)
                rq->left_pose = ok;
            else
                rq->left_velocity = ok;
        }
        break;
    case SHG_OPT_LABELS:
        *left_text = arg;
        ok = 1;
        break;
    case SHG_OPT_SKELETON: /* read with the rig, after the model loads */
        *skeleton = arg;
        ok = 1;
        break;
    case SHG_OPT_SHAPES: {
        shg_err se;
        shg_err_clear(&se);
        shg_shapes_free(rq->shapes);
        rq->shapes = NULL;
        if (shg_shapes_load(arg, &rq->shapes, &se)) {
            shg_err_prefix(&se, "--shapes");
            return cli_fail(cmd, &se);
        }
        ok = 1;
        break;
    }
    }
    if (ok)
        return 0;
    snprintf(msg, sizeof msg, "--%s needs %s", o->flag,
             o->id == SHG_SO_START_POSE       ? "45 comma-separated angles" /* not a JSON array */
             : o->id == SHG_SO_START_VELOCITY ? "45 comma-separated numbers"
                                              : shg_synth_option_what(o, what, sizeof what));
    return cli_bad_usage(cmd, msg);
}

/* --stream: the head, then each chunk on standard output as it is made
 * (flushed), then the tail. */
static int stream_out(const shg_model *m, const shg_synth_label *labels, int n,
                      const shg_synth_opts *so, shg_format fmt, int prec, int hand,
                      const char *warnings, shg_err *e)
{
    shg_synth_stream *st = NULL;
    if (shg_synth_stream_open(m, labels, n, so, 0, 0, &st, e))
        return 1;
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 26);
    const shg_synth_result *plan = shg_synth_stream_plan(st);
    shg_stream_head(plan, shg_model_version(m), fmt, &b);
    long at = 0;
    int got = 0, rc = 0;
    do {
        const double *x;
        if (shg_synth_stream_next(st, &x, &got, e)) {
            rc = 1;
            break;
        }
        shg_stream_frames(x, got, at, plan->fps, fmt, prec, hand, &b);
        at += got;
        if (!got)
            shg_stream_tail(plan, warnings, fmt, &b);
        if (b.status || fwrite(b.data, 1, b.len, stdout) != b.len || fflush(stdout)) {
            shg_errf(e, SHG_EIO, "cannot write the stream to standard output");
            rc = 1;
            break;
        }
        b.len = 0;
    } while (got > 0);
    if (!rc) {
        char *w = shg_result_warnings(plan, warnings);
        if (w)
            fprintf(stderr, "%s %s: warning: %s\n", cli_prog, cmd, w);
        free(w);
        fprintf(stderr, "synth: %d labels, %d frames streamed (%.2f s at %g fps)\n", n,
                plan->nframes, plan->nframes / plan->fps, plan->fps);
    }
    shg_dbuf_clear(&b);
    shg_synth_stream_free(st);
    return rc;
}

/* The rig of the output: rigname (a name or a .rig file; NULL: shigusa's
 * own, VRM's for vrma), the bone prefix, the avatar's skeleton (want: the
 * hands it must have).  0, or the exit status with the error printed. */
static int resolve_rig(const char *rigname, const char *prefix, const char *skeleton,
                       shg_format fmt, int hand, int both, shg_rig *rig)
{
    shg_err e;
    shg_err_clear(&e);
    char *skel = NULL;
    size_t len = 0;
    if (skeleton && shg_file_read(skeleton, SHG_AVATAR_MAX_BYTES, &skel, &len, &e))
        return cli_fail(cmd, &e);
    shg_rig_fault f = shg_paths_output_rig(rigname, fmt == SHG_FMT_VRMA, prefix, skel, len, hand,
                                           both, rig, &e);
    free(skel);
    if (f == SHG_RIG_OK)
        return 0;
    if (f == SHG_RIG_BAD_PREFIX)
        shg_err_prefix(&e, "--bone-prefix");
    else if (f == SHG_RIG_BAD_SKELETON)
        shg_err_prefix(&e, skeleton);
    return cli_fail(cmd, &e);
}

static int synth_main(int argc, char **argv)
{
    int nt;
    const shg_synth_option *t = shg_synth_options(&nt);
    /* the table's rows, model, output, continue, help, stream, play's vmc
     * and from, the terminator */
    struct option opts[SHG_SO_COUNT + 8];
    char shorts[2 * SHG_SO_COUNT + 8] = "m:o:h";
    int no = 0;
    opts[no++] = (struct option){"model", required_argument, 0, OPT_MODEL};
    opts[no++] = (struct option){"output", required_argument, 0, OPT_OUTPUT};
    opts[no++] = (struct option){"continue", required_argument, 0, OPT_CONTINUE};
    if (!strcmp(cmd, "play")) {
        opts[no++] = (struct option){"vmc", required_argument, 0, OPT_VMC};
        opts[no++] = (struct option){"from", required_argument, 0, OPT_FROM};
    }
    opts[no++] = (struct option){"help", no_argument, 0, OPT_HELP};
    opts[no++] = (struct option){"stream", no_argument, 0, OPT_STREAM};
    for (int i = 0; i < nt; i++) {
        if (!t[i].flag)
            continue;
        opts[no++] = (struct option){t[i].flag, t[i].arg ? required_argument : no_argument, 0,
                                     t[i].short_flag ? t[i].short_flag : OPT_ROW + i};
        if (t[i].short_flag) {
            size_t l = strlen(shorts);
            shorts[l] = t[i].short_flag;
            shorts[l + 1] = t[i].arg ? ':' : '\0';
            shorts[l + 2] = '\0';
        }
    }
    opts[no] = (struct option){0, 0, 0, 0};
    const char *model = NULL, *outp = NULL, *cont = NULL, *rigname = NULL, *left_text = NULL,
               *skeleton = NULL, *vmc = NULL, *from = NULL;
    int play = !strcmp(cmd, "play");
    int streamed = 0;
    shg_synth_request rq;
    memset(&rq, 0, sizeof rq);
    shg_synth_default_opts(&rq.opts);
    shg_output_default(&rq.out);
    rq.format = SHG_FMT_JSON;
    rq.precision = 4;
    rq.opts.max_frames = 108000; /* an hour at 30 fps, as the daemon's max_frames */
    shg_rig rig;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, shorts, opts, NULL)) != -1) {
        const shg_synth_option *row = NULL;
        for (int i = 0; i < nt && !row; i++)
            if (t[i].flag && c == (t[i].short_flag ? t[i].short_flag : OPT_ROW + i))
                row = &t[i];
        if (row) {
            int rc = set_option(row, optarg, &rq, &rigname, &left_text, &skeleton);
            if (rc)
                return rc;
            continue;
        }
        switch (c) {
        case OPT_MODEL:
            model = optarg;
            break;
        case OPT_OUTPUT:
            outp = optarg;
            break;
        case OPT_CONTINUE:
            cont = optarg;
            break;
        case OPT_STREAM:
            streamed = 1;
            break;
        case OPT_VMC:
            vmc = optarg;
            break;
        case OPT_FROM:
            from = optarg;
            break;
        case OPT_HELP:
            help();
            return 0;
        default:
            return cli_bad_usage(cmd, "unknown option");
        }
    }
    shg_synth_opts so = rq.opts;
    shg_output_opts oo = rq.out;
    shg_format fmt = rq.format;
    int prec = rq.precision, both = rq.both;
    if (!model && !(play && from))
        return cli_bad_usage(cmd, "--model is required");
    if (optind >= argc && !(play && from))
        return cli_bad_usage(cmd, "no labels given (e.g. g 1 c 3 4 p)");
    so.keep_pdf = fmt == SHG_FMT_PDF;
    if (streamed && (!shg_format_streams(fmt) || outp || rq.both))
        return cli_bad_usage(cmd, "--stream needs -f ndjson, sse or f32-stream, writes to "
                                      "standard output, one hand");
    if (both != (left_text != NULL))
        return cli_bad_usage(cmd, "--hand both and --left-labels go together");
    if (both && !shg_format_both(fmt))
        return cli_bad_usage(cmd, "--hand both needs -f glb, vrma, json, csv, f32, quat or quat-f32");
    if (!both && (rq.left_pose || rq.left_velocity))
        return cli_bad_usage(cmd, "--left-start-pose and --left-start-velocity go with --hand both");
    if (play) {
        if (!vmc)
            return cli_bad_usage(cmd, "--vmc HOST:PORT is required (the receiver)");
        if (outp || streamed)
            return cli_bad_usage(cmd, "play sends to --vmc: no -o or --stream");
        fmt = SHG_FMT_QUAT; /* what it sends: the rig's tracks */
        if (!rigname)
            rigname = "unity";
    }
    if (skeleton && !shg_format_rotations(fmt))
        return cli_bad_usage(cmd, "--target-skeleton is for -f glb, vrma, quat and quat-f32 (the "
                                  "outputs with bone rotations; BVH has no rest rotations)");
    if (rigname || rq.bone_prefix[0] || skeleton) {
        int rc = resolve_rig(rigname, rq.bone_prefix, skeleton, fmt, oo.hand, both, &rig);
        if (rc) {
            shg_synth_request_clear(&rq);
            return rc;
        }
        oo.rig = &rig;
    }
    if (play && from) { /* frames from a stream (a live session's), not synthesised */
        if (optind < argc || model || both) {
            shg_synth_request_clear(&rq);
            return cli_bad_usage(cmd, "--from plays a stream's frames: no labels, --model or "
                                      "--hand both with it");
        }
        shg_err fe;
        shg_err_clear(&fe);
        int rc = cli_vmc_from(vmc, from, oo.rig, oo.hand, &fe);
        shg_synth_request_clear(&rq);
        return rc ? cli_fail(cmd, &fe) : 0;
    }
    if (cont) {
        shg_recording *pr = NULL;
        shg_err ce;
        shg_err_clear(&ce);
        if (cli_load_any(cont, 30, &pr, &ce))
            return cli_fail(cmd, &ce);
        if (pr->nframes < 1) {
            shg_recording_free(pr);
            fprintf(stderr, "%s %s: %s has no frames to continue from\n", cli_prog, cmd, cont);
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
        rc = cli_fail(cmd, &e);
        goto done;
    }
    if (shg_model_load(model, &m, &e)) {
        rc = cli_fail(cmd, &e);
        goto done;
    }
    {
        /* the request's checks that need the model: labels, shapes, states
         * the model never trained on (warnings; refused with --strict) */
        shg_problem pb;
        rq.labels = labels;
        rq.n = n;
        int bad = shg_request_check_model(&rq, m, 0, &pb);
        rq.labels = NULL;
        rq.n = 0;
        if (bad) {
            fprintf(stderr, "%s %s: %s\n", cli_prog, cmd, pb.detail);
            goto done;
        }
        so.shapes = rq.shapes;
        oo.warnings = rq.warnings;
    }
    if (streamed) {
        rc = stream_out(m, labels, n, &so, fmt, prec, oo.hand, rq.warnings, &e);
        if (rc)
            cli_fail(cmd, &e);
        goto done;
    }
    if (shg_synth_ws_new(&ws) || shg_synthesize(m, labels, n, &so, ws, &res, &e)) {
        if (e.code == SHG_ELIMIT) /* say which knob it is */
            snprintf(e.msg + strlen(e.msg), sizeof e.msg - strlen(e.msg),
                     " (--max-frames N raises it)");
        rc = cli_fail(cmd, &e);
        goto done;
    }
    {
        /* the request's and the synthesis's warnings (JSON has them too) */
        char *w = shg_result_warnings(res, rq.warnings);
        if (w)
            fprintf(stderr, "%s %s: warning: %s\n", cli_prog, cmd, w);
        free(w);
    }
    shg_synth_result *lres = NULL;
    if (both) {
        shg_synth_label *ll = NULL;
        int nl = 0;
        shg_synth_opts lo; /* the left hand's start pose, or none */
        shg_request_left_opts(&rq, &so, &lo);
        if (shg_labels_parse(left_text, 1000000, &ll, &nl, &e) ||
            shg_synthesize(m, ll, nl, &lo, ws, &lres, &e)) {
            free(ll);
            shg_err_prefix(&e, "--left-labels");
            rc = cli_fail(cmd, &e);
            goto done;
        }
        free(ll);
    }
    if (play) {
        rc = cli_vmc_play(vmc, res, lres, oo.rig, oo.hand, &e);
        shg_synth_result_free(lres);
        if (rc)
            cli_fail(cmd, &e);
        goto done;
    }
    shg_status wst = lres ? shg_result_write_both_ex(res, lres, shg_model_version(m), fmt,
                                                     (int)prec, &oo, &out)
                          : shg_result_write_ex(res, shg_model_version(m), fmt, (int)prec, &oo, &out);
    shg_synth_result_free(lres);
    if (wst) {
        fprintf(stderr, "%s %s: cannot format the result: %s\n", cli_prog, cmd,
                shg_strerror(out.status ? out.status : SHG_EINVAL));
        goto done;
    }
    rc = cli_write_out(outp, &out);
    if (!rc)
        fprintf(stderr, "synth: %d labels, %d frames (%.2f s at %g fps)\n", n, res->nframes,
                res->nframes / res->fps, res->fps);
done:
    shg_synth_request_clear(&rq);
    shg_dbuf_clear(&out);
    shg_dbuf_clear(&text);
    shg_synth_result_free(res);
    shg_synth_ws_free(ws);
    free(labels);
    shg_model_free(m);
    return rc;
}

int cli_synth(int argc, char **argv)
{
    cmd = "synth";
    return synth_main(argc, argv);
}

int cli_play(int argc, char **argv)
{
    cmd = "play";
    return synth_main(argc, argv);
}
