/* inspect.c - shigusa inspect: a JSON summary of a recording or BVH file. */
#include <stdio.h>
#include <string.h>

#include "bvh.h"
#include "cli.h"

int cli_inspect(int argc, char **argv)
{
    if (argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        printf("usage: shigusa inspect FILE\n\n"
               "Print a JSON summary of a recording (.json, .txt) or any BVH file:\n"
               "frames, rate, segments and labels, or the BVH joints and channels.\n");
        return 0;
    }
    if (argc != 2)
        return cli_bad_usage("inspect", "expected exactly one file");
    const char *path = argv[1];
    shg_err e;
    shg_err_clear(&e);
    if (cli_ends_with(path, ".bvh")) {
        shg_bvh *b = NULL;
        if (shg_bvh_load(path, &b, &e))
            return cli_fail("inspect", &e);
        int njoint = 0, nend = 0;
        for (int i = 0; i < b->njoints; i++)
            b->joint[i].end_site ? nend++ : njoint++;
        int hand = 1;
        for (int j = 0; j < SHG_NJOINTS; j++)
            hand &= shg_bvh_find(b, shg_joint_name(j)) >= 0;
        printf("{\"kind\":\"bvh\",\"frames\":%d,\"frame_time\":%.8g,\"fps\":%.6g,"
               "\"joints\":%d,\"end_sites\":%d,\"channels\":%d,\"shigusa_hand\":%s,"
               "\"joint_names\":[",
               b->nframes, b->frame_time, 1.0 / b->frame_time, njoint, nend, b->ncols,
               hand ? "true" : "false");
        int first = 1;
        for (int i = 0; i < b->njoints; i++) {
            if (b->joint[i].end_site)
                continue;
            printf("%s\"", first ? "" : ",");
            for (const char *q = b->joint[i].name; *q; q++)
                if ((unsigned char)*q >= 0x20 && *q != '"' && *q != '\\')
                    putchar(*q);
            putchar('"');
            first = 0;
        }
        printf("]}\n");
        shg_bvh_free(b);
        return 0;
    }
    shg_recording *r = NULL;
    if (cli_load_any(path, 30, &r, &e))
        return cli_fail("inspect", &e);
    printf("{\"kind\":\"recording\",\"frames\":%d,\"fps\":%.6g,\"seconds\":%.3f,\"segments\":%d,"
           "\"labels\":{",
           r->nframes, r->fps, r->nframes / r->fps, r->nseg);
    /* count per label, in order of first appearance */
    int printed = 0;
    for (int i = 0; i < r->nseg; i++) {
        int seen = 0, cnt = 0;
        for (int k = 0; k < i; k++)
            seen |= !strcmp(r->seg[k].label, r->seg[i].label);
        if (seen)
            continue;
        for (int k = i; k < r->nseg; k++)
            cnt += !strcmp(r->seg[k].label, r->seg[i].label);
        printf("%s\"%s\":%d", printed++ ? "," : "", r->seg[i].label, cnt);
    }
    printf("}}\n");
    shg_recording_free(r);
    return 0;
}
