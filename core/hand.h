/*
 * hand.h - the hand: channel table, joint limits, skeleton, forward kinematics.
 *
 * One frame is SHG_NCHAN = 45 joint angles in degrees (SPEC 2.1): finger
 * (thumb, index, middle, ring, little), then joint (proximal to distal),
 * then axis (Z, X, Y).  Channel c belongs to joint c / 3 and axis c % 3.
 *
 * Coordinate frame of the skeleton (a right hand, millimetres): the wrist
 * is the origin, the fingers point along +Y, the palm faces +Z and the
 * thumb lies on the +X side.  Rotation semantics (degrees):
 *   X  flexion (+) / extension (-): the bone turns from +Y toward the palm (+Z)
 *   Z  ab/adduction in the palm plane: + turns the bone toward -X (little side)
 *   Y  axial twist of the bone
 * A joint's local rotation is R = Rz(z) * Rx(x) * Ry(y), which is how BVH
 * composes `Zrotation Xrotation Yrotation`; its global rotation is its
 * parent's times R, and a child sits at parent_pos + parent_R * offset.
 *
 * The hand's volume (capsules, palm, clearances) is hand_volume.h, the
 * nearest pose without interpenetration hand_separate.h.
 *
 * Everything here is constant data or a pure function: thread-safe.
 */
#ifndef SHG_HAND_H
#define SHG_HAND_H

#include <stddef.h>

#define SHG_NFINGERS 5
#define SHG_NJOINTS 15 /* 3 per finger */
#define SHG_NCHAN 45   /* 3 angles per joint */
#define SHG_NPOINTS 21 /* wrist + 15 joints + 5 fingertips */

enum { SHG_THUMB, SHG_INDEX, SHG_MIDDLE, SHG_RING, SHG_LITTLE };
enum { SHG_AXIS_Z, SHG_AXIS_X, SHG_AXIS_Y };

/* Name of channel c (0..44), e.g. "index_pip_x"; NULL when out of range. */
const char *shg_channel_name(int c);
/* Channel index of a name, or -1. */
int shg_channel_find(const char *name);
/* Joint name (0..14), e.g. "index_pip"; NULL when out of range. */
const char *shg_joint_name(int j);
/* Finger name (0..4): "thumb" ... "little"; NULL when out of range. */
const char *shg_finger_name(int f);
/* Finger of channel c. */
static inline int shg_channel_finger(int c)
{
    return c / 9;
}

/* The mirror image of n frames of angles (n x 45; in and out may be the
 * same): the left hand's own angles from the right hand's and back.  A
 * mirror x -> -x turns Rz(z) Rx(x) Ry(y) into Rz(-z) Rx(x) Ry(-y) (rig.c):
 * z and y change sign, x stays. */
static inline void shg_mirror_angles(const double *in, double *out, size_t n)
{
    for (size_t i = 0; i < n * SHG_NCHAN; i++)
        out[i] = i % 3 == 1 ? in[i] : -in[i];
}

/* Plausible anatomical range of channel c, degrees (lo < hi). */
void shg_channel_limits(int c, double *lo, double *hi);

/* Skeleton of an adult right hand.  joint_offset[j] is joint j relative to
 * its parent (the wrist for the first joint of each finger, else joint
 * j-1), tip_offset[f] the fingertip relative to the finger's last joint. */
typedef struct {
    double joint_offset[SHG_NJOINTS][3];
    double tip_offset[SHG_NFINGERS][3];
} shg_skeleton;

/* The built-in skeleton (static storage, never freed). */
const shg_skeleton *shg_skeleton_default(void);

/* Point index: 0 is the wrist, then per finger f its three joints and its
 * tip at 1 + 4f + k (k = 0, 1, 2 joints; k = 3 tip). */
static inline int shg_point_of_joint(int j)
{
    return 1 + 4 * (j / 3) + j % 3;
}
static inline int shg_point_of_tip(int f)
{
    return 1 + 4 * f + 3;
}
/* Parent point of point p (-1 for the wrist). */
int shg_point_parent(int p);

/* Forward kinematics: angles (45, degrees) -> positions of the 21 points
 * (mm).  rot, when not NULL, receives each joint's global rotation as a
 * row-major 3x3 matrix. */
void shg_fk(const shg_skeleton *sk, const double angles[SHG_NCHAN], double pos[SHG_NPOINTS][3],
            double rot[SHG_NJOINTS][9]);

/* The same for the fingers in mask (bit f for finger f) only: the wrist
 * and those fingers' points and rotations are written, nothing else.
 * Where shg_cpu_avx2() (cpu.h), two to four fingers are computed at once
 * (one per vector lane), to the same bits as one at a time. */
void shg_fk_fingers(const shg_skeleton *sk, const double angles[SHG_NCHAN], unsigned mask,
                    double pos[SHG_NPOINTS][3], double rot[SHG_NJOINTS][9]);

/* The unit quaternion (x, y, z, w) of the rotation matrix m (row-major). */
void shg_mat3_quat(const double m[9], double q[4]);
/* The rotation matrix (row-major) of the unit quaternion q (x, y, z, w). */
void shg_quat_mat(const double q[4], double m[9]);
/* The angles (degrees) with shg_rot_zxy(z, x, y) = m: of the two solutions
 * the one with the smaller |z| + |y|, so that x runs past 90 degrees (a
 * deep flexion) rather than z and y turning half way. */
void shg_mat3_zxy(const double m[9], double zxy[3]);

/* out = a * b, row-major 3x3 (out may alias either). */
void shg_mat3_mul(const double a[9], const double b[9], double out[9]);

/* Local rotation matrix (row-major 3x3) of Rz(z) * Rx(x) * Ry(y), degrees. */
void shg_rot_zxy(double z, double x, double y, double m[9]);
/* sin and cos of an angle in degrees (within 3e-16; shg_rot_zxy's). */
void shg_sincos_deg(double deg, double *s, double *c);

#endif
