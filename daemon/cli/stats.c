/* stats.c - shigusa stats: motion statistics, or interpenetration with
 * --contact (docs/calibration.md, docs/hand-volume.md). */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "hand_volume.h"
#include "motion.h"

/* Statistics over the flexion (X) channels of the finger MCP and PIP joints
 * (core/motion.h, docs/calibration.md). */
static void print_stats(const char *path, const shg_recording *r)
{
    shg_motion_stats m;
    if (shg_motion_stats_of(r->frames, r->nframes, r->fps, &m))
        return;
    printf("{\"file\":\"%s\",\"frames\":%d,\"fps\":%.4g,"
           "\"speed_p50\":%.2f,\"speed_p95\":%.2f,\"speed_p99\":%.2f,\"speed_max\":%.2f,"
           "\"jerk_p50\":%.0f,\"jerk_p95\":%.0f,\"hf_rms\":%.4f,\"hf_rms_still\":%.4f,"
           "\"range_mean\":%.2f}\n",
           path, r->nframes, r->fps, m.speed_p50, m.speed_p95, m.speed_p99, m.speed_max,
           m.jerk_p50, m.jerk_p95, m.hf_rms, m.hf_rms_still, m.range_mean);
}

/* Interpenetration by finger pair (core/motion.h): one JSON line. */
static void print_contact(const char *path, const shg_recording *r)
{
    shg_contact_stats c;
    shg_contact_stats_of(r->frames, r->nframes, &c);
    printf("{\"file\":\"%s\",\"frames\":%ld,\"penetrating_frames\":%ld,\"depth_max_mm\":%.3f,"
           "\"min_clearance_mm\":%.3f,\"pairs\":[",
           path, c.frames, c.pen_frames, c.depth_max, c.min_clear);
    int first = 1;
    for (int g = 0; g < SHG_CONTACT_GROUPS; g++)
        for (int h = g; h < SHG_CONTACT_GROUPS; h++) {
            if (!c.pair_near[g][h] && !c.pair_frames[g][h])
                continue;
            char name[32];
            printf("%s{\"pair\":\"%s\",\"penetrating_frames\":%ld,\"depth_max_mm\":%.3f,"
                   "\"contact_frames\":%ld}",
                   first ? "" : ",", shg_contact_group_name(g, h, name, sizeof name),
                   c.pair_frames[g][h], c.pair_depth[g][h], c.pair_near[g][h]);
            first = 0;
        }
    printf("]}\n");
}

int cli_stats(int argc, char **argv)
{
    int contact = argc >= 2 && !strcmp(argv[1], "--contact");
    if (contact) {
        argc--;
        argv++;
    }
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        if (argc < 2)
            return cli_bad_usage("stats", "expected one or more files");
        printf("usage: shigusa stats [--contact] FILE...\n\n"
               "One JSON line per file with motion statistics of the finger MCP/PIP flexion\n"
               "channels: speed percentiles (deg/s), jerk percentiles (deg/s^3), the RMS of\n"
               "the high-frequency residual x_t - (x_{t-1}+x_{t+1})/2 overall and where the\n"
               "hand is nearly still (tremor + noise), and the mean range of motion.\n"
               "--contact: instead, interpenetration of the hand's volumes (capsules and\n"
               "palm, docs/hand-volume.md): frames with any clearance below 0, the deepest\n"
               "penetration in mm, and per finger pair (thumb-index ... finger-palm) the\n"
               "penetrating frames, their depth and the frames within 1 mm (contact).\n"
               "Files: .json recordings, .bvh (shigusa hierarchy), .txt matrices at 30 fps.\n");
        return 0;
    }
    int rc = 0;
    for (int i = 1; i < argc; i++) {
        shg_err e;
        shg_err_clear(&e);
        shg_recording *r = NULL;
        if (cli_load_any(argv[i], 30, &r, &e)) {
            rc = cli_fail("stats", &e);
            continue;
        }
        if (contact)
            print_contact(argv[i], r);
        else
            print_stats(argv[i], r);
        shg_recording_free(r);
    }
    return rc;
}
