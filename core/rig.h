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
 *   rest.right POINT X Y Z W                 optional: the bone's rotation at
 *   rest.left POINT X Y Z W                  rest in the rig's model axes (a
 *                                            quaternion, normalised on read)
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
 *
 * Rest rotations (docs/avatar.md, "Any rig's rest pose"): most rigs give
 * each bone local axes of its own, so a bone's local rotation at rest is
 * not the identity.  With G_b the rest rotation of bone b in the model's
 * axes (what a rig file's rest lines or the user's own glTF skeleton give,
 * shg_rig_apply_avatar) and q_b = F R_b F' the motion's local rotation,
 * the track that reproduces the motion when applied by name is
 *   L_b = G_parent' q_b G_b,
 * so that the world rotation becomes (shigusa's world delta) G_b and each
 * bone's rest translation t_b = G_parent' (F o_b) lands where shigusa's
 * forward kinematics puts it.  A point without a given rest keeps its
 * parent's (local rest identity); a side without any keeps the identity
 * everywhere, the behaviour before rest rotations existed.
 */
#ifndef SHG_RIG_H
#define SHG_RIG_H

#include <stddef.h>

#include "hand.h"
#include "shg_status.h"

#define SHG_RIG_NAME_MAX 64
#define SHG_RIG_PREFIX_MAX 32

typedef struct {
    char name[32];
    char bone[2][SHG_NPOINTS][SHG_RIG_NAME_MAX]; /* [0 right, 1 left][point] */
    double frame[2][9];                          /* F per side, row-major */
    int has_rest[2];                             /* rest[side] holds rotations */
    double rest[2][SHG_NPOINTS][4];              /* G per side and point: x y z w */
    /* the rest rotation of the node a point's bone hangs from in the user's
     * rig: its parent point's, unless nodes of the rig's own lie between
     * (a metacarpal bone the motion does not move) */
    double rest_parent[2][SHG_NPOINTS][4];
    char prefix[SHG_RIG_PREFIX_MAX];             /* put before every bone name */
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
/* The bone name of point p on side `hand` (never empty), with the prefix. */
const char *shg_rig_bone(const shg_rig *r, int hand, int p, char buf[SHG_RIG_NAME_MAX]);

/* Joint j's track on side `hand`: L = P' q G (q as shg_rig_joint's, P the
 * rest of the node it hangs from: rest_parent, or with own_tree the parent
 * point's, as in shigusa's own GLB) with rest rotations, shg_rig_joint's q
 * without (the same bits). */
void shg_rig_local(const shg_rig *r, int hand, int j, const double zxy[3], int own_tree,
                   double q[4]);
/* Point p's local rotation at rest, G_parent' G_p (the wrist: G_0). */
void shg_rig_rest_local(const shg_rig *r, int hand, int p, double q[4]);
/* Point p's offset from its parent (in, shigusa's hand frame) as a
 * translation in the parent's local axes: G_parent' F in. */
void shg_rig_offset(const shg_rig *r, int hand, int p, const double in[3], double out[3]);
/* Point p's rotation at rest in the model's axes (identity without rest). */
void shg_rig_rest_world(const shg_rig *r, int hand, int p, double q[4]);

/* Put prefix ("mixamorig:") before every bone name: 1..31 printable
 * characters without spaces, quotes or backslashes; the names then fit in
 * SHG_RIG_NAME_MAX or an error says which does not. */
shg_status shg_rig_set_prefix(shg_rig *r, const char *prefix, shg_err *err);
/* The VRM 1.0 humanoid bone name of point p on side `hand` (rightHand,
 * rightThumbMetacarpal ... leftLittleDistal), or "" for a fingertip (VRM
 * has none); version0: VRM 0.x's names (its thumb is Proximal,
 * Intermediate, Distal). */
void shg_vrm_bone_name(int version0, int hand, int p, char *buf, size_t cap);
/* The VRM 1.0 convention built in (config/rigs/vrm.rig's names and axes:
 * the T-pose facing +Z, the right hand's fingers along -X, palms down). */
void shg_rig_vrm(shg_rig *r);
/* Does r have VRM's rest axes (the frames of shg_rig_vrm)? */
int shg_rig_vrm_axes(const shg_rig *r);

/* Points not given[side][p] take their parent's rest rotation (the wrist
 * the identity), and rest_parent not parent_given (NULL: none) their
 * parent point's: after setting some of r->rest and r->rest_parent. */
void shg_rig_fill_rest(shg_rig *r, int given[2][SHG_NPOINTS], int parent_given[2][SHG_NPOINTS]);

/* Is s a valid prefix (as above)? */
int shg_rig_prefix_valid(const char *s);

#endif
