/*
 * bvh.h - BVH (Biovision Hierarchy) motion files: a general reader and the
 * writer for shigusa's hand.
 *
 * The reader accepts any well-formed hierarchy (any joint names, 3 or 6
 * channels per joint in any order, End Sites) and keeps the motion block
 * as a matrix; shg_bvh_to_recording then maps a file whose joints carry
 * shigusa's names (hand.h) and `Zrotation Xrotation Yrotation` onto the 45
 * channels.  Malformed input is SHG_EPARSE with the 1-based line in
 * err->line and in the message; nothing is guessed.
 *
 * The writer emits ROOT wrist (6 channels, always zero) and the 15 joints
 * with `CHANNELS 3 Zrotation Xrotation Yrotation`, fingertips as End Sites,
 * offsets from the skeleton in millimetres, MOTION at the recording's fps
 * (Frame Time to 17 digits).
 */
#ifndef SHG_BVH_H
#define SHG_BVH_H

#include <stddef.h>

#include "dbuf.h"
#include "hand.h"
#include "recording.h"
#include "shg_status.h"

#define SHG_BVH_MAX_JOINTS 1024
#define SHG_BVH_NAME_MAX 64

enum { SHG_BVH_XPOS, SHG_BVH_YPOS, SHG_BVH_ZPOS, SHG_BVH_XROT, SHG_BVH_YROT, SHG_BVH_ZROT };

typedef struct {
    char name[SHG_BVH_NAME_MAX]; /* "End Site" for end sites */
    int parent;                  /* index, -1 for a root */
    int end_site;
    double offset[3];
    int nch;
    int ch[6];     /* SHG_BVH_* in file order */
    int first_col; /* column of its first channel in a motion row */
} shg_bvh_joint;

typedef struct {
    int njoints;
    shg_bvh_joint *joint;
    int ncols;
    int nframes;
    double frame_time; /* seconds */
    double *data;      /* nframes * ncols */
} shg_bvh;

/* Parse BVH text (len bytes).  *out is new and owned by the caller. */
shg_status shg_bvh_parse(const char *text, size_t len, shg_bvh **out, shg_err *err);
/* Read and parse a file; messages start with "path:line:". */
shg_status shg_bvh_load(const char *path, shg_bvh **out, shg_err *err);
void shg_bvh_free(shg_bvh *b);
/* Index of the joint named name (case-insensitive), or -1. */
int shg_bvh_find(const shg_bvh *b, const char *name);

/* Map a parsed file onto the 45 hand channels (see above). */
shg_status shg_bvh_to_recording(const shg_bvh *b, shg_recording **out, shg_err *err);

/* Append a BVH file of r's frames on skeleton sk to out. */
shg_status shg_bvh_write(const shg_recording *r, const shg_skeleton *sk, int decimals,
                         shg_dbuf *out);
/* The same for any nframes x 45 angle array at fps. */
shg_status shg_bvh_write_frames(const double *frames, int nframes, double fps,
                                const shg_skeleton *sk, int decimals, shg_dbuf *out);

/* The writer for an avatar rig (rig.h) and side: the rig's bone names,
 * offsets in its axes times scale (1 mm, 0.1 cm, 0.001 m), each joint's
 * rotation F R F' as Zrotation Xrotation Yrotation, the frame time to 17
 * digits.  rig NULL is shigusa's own. */
#include "rig.h"
shg_status shg_bvh_write_rig(const double *frames, int nframes, double fps, const shg_skeleton *sk,
                             const shg_rig *rig, int hand, double scale, int decimals, shg_dbuf *o);

#endif
