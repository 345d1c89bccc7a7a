/* inspect.c - shigusa inspect: a JSON summary of a recording or BVH file,
 * or an avatar's skeleton as the daemon's "skeleton" field wants it. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avatar.h"
#include "bvh.h"
#include "fileio.h"
#include "cli.h"

int cli_inspect(int argc, char **argv)
{
    if (argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        printf("usage: shigusa inspect FILE\n"
               "       shigusa inspect --skeleton AVATAR\n\n"
               "Print a JSON summary of a recording (.json, .txt) or any BVH file:\n"
               "frames, rate, segments and labels, or the BVH joints and channels.\n"
               "With --skeleton, print an avatar's skeleton (.glb, .vrm, .gltf) as the\n"
               "\"skeleton\" field of POST /v1/synthesize wants it: its nodes and VRM\n"
               "humanoid map, without meshes or textures (docs/avatar.md).\n");
        return 0;
    }
    if (argc == 3 && !strcmp(argv[1], "--skeleton")) {
        char *data = NULL;
        size_t len = 0;
        shg_err e;
        shg_err_clear(&e);
        shg_dbuf out;
        shg_dbuf_init(&out, SHG_AVATAR_MAX_JSON);
        int rc = 0;
        if (shg_file_read(argv[2], SHG_AVATAR_MAX_BYTES, &data, &len, &e) ||
            shg_avatar_skeleton_json(data, len, &out, &e)) {
            shg_err_prefix(&e, argv[2]);
            rc = cli_fail("inspect", &e);
        } else {
            fwrite(out.data, 1, out.len, stdout);
            putchar('\n');
        }
        free(data);
        shg_dbuf_clear(&out);
        return rc;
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
