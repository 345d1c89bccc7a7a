/*
 * rig.h - bone names and rest orientation of an avatar convention, and the
 * hand side, for the BVH and glTF output (docs/avatar.md).
 *
 * A rig file (config/rigs/NAME.rig) is text, one entry a line, '#' comments:
 *   name NAME
 *   right.fingers AXIS   right.palm AXIS     where the rig's right hand at
 *   left.fingers AXIS    left.palm AXIS      rest points its fingers and
 *                                            turns its palm: +x -x +y -y +z -z
 *   POINT RIGHT_NAME LEFT_NAME               for each of the 21 points:
 *       wrist, the 15 joints (thumb_cmc ... little_dip) and the 5 tips
 *       (thumb_tip ... little_tip); a name '-' means the rig has no such
 *       bone (the node is then named after the point, with the side)
 * Errors name "line N".
 *
 * Motion means the same on every rig: shigusa's hand frame (fingers +Y,
 * palm +Z, thumb +X for the right hand) is turned by the rotation F that
 * takes +Y to the rig's finger axis and +Z to its palm axis; a joint's
 * local rotation R becomes F R F', an offset o becomes F o.  A left hand
 * is the right hand mirrored through its sagittal plane (x -> -x: the
 * joint angles z and y change sign, x stays) before F, so the file holds a
 * left hand making the same gesture in proper rotations, not a reflected
 * coordinate system.
 */
#ifndef SHG_RIG_H
#define SHG_RIG_H

#include <stddef.h>

#include "hand.h"
#include "shg_status.h"

#define SHG_RIG_NAME_MAX 64

typedef struct {
    char name[32];
    char bone[2][SHG_NPOINTS][SHG_RIG_NAME_MAX]; /* [0 right, 1 left][point] */
    double frame[2][9];                          /* F per side, row-major */
} shg_rig;

enum { SHG_HAND_RIGHT = 0, SHG_HAND_LEFT = 1 };

/* Name of point p (0 wrist, then joints and tips as hand.h numbers them). */
const char *shg_point_name(int p);

/* Is s a rig name: 1..31 characters of [a-z0-9_-]? */
int shg_rig_name_valid(const char *s);

/* shigusa's own rig: hand.h's names, fingers +Y and palm +Z on both sides. */
void shg_rig_default(shg_rig *r);
shg_status shg_rig_parse(const char *text, size_t len, shg_rig *r, shg_err *err);
shg_status shg_rig_load(const char *path, shg_rig *r, shg_err *err);

/* The local rotation of joint j on side `hand` as a unit quaternion (x y z w)
 * and as a row-major matrix, from its three angles (degrees). */
void shg_rig_joint(const shg_rig *r, int hand, const double zxy[3], double q[4], double m[9]);
/* An offset or rest position (any unit) on side `hand`, in the rig's axes. */
void shg_rig_vector(const shg_rig *r, int hand, const double in[3], double out[3]);
/* The bone name of point p on side `hand` (never empty). */
const char *shg_rig_bone(const shg_rig *r, int hand, int p, char buf[SHG_RIG_NAME_MAX]);

#endif
