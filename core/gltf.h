/*
 * gltf.h - joint angles as a glTF 2.0 binary (.glb) an avatar engine plays
 * (docs/avatar.md).
 *
 * The file holds: a node per joint (the wrist, the 15 finger joints, the 5
 * fingertips) with the skeleton's offsets as translations, in metres; a
 * skinned hand mesh generated from the skeleton (a capsule per finger
 * segment, a rounded palm; positions, normals, each vertex bound rigidly to
 * the joint that moves it); the skin (the wrist and the 15 joints, inverse
 * bind matrices of the rest pose); and one animation with a rotation
 * channel per finger joint: unit quaternions of R = Rz(z) Rx(x) Ry(y)
 * (hand.h), LINEAR, at the frame times t / fps.  Axes as the skeleton's:
 * fingers along +Y (glTF's up), palm toward +Z, a right hand.
 *
 * Written by this small writer; the Khronos glTF-Validator reports no error
 * and no warning on it (tests/test_gltf.sh), Blender imports it.  Pure
 * function; thread-safe.
 */
#ifndef SHG_GLTF_H
#define SHG_GLTF_H

#include "dbuf.h"
#include "hand.h"
#include "rig.h"
#include "shg_status.h"

/* Append the GLB of T frames (45 angles each) at fps, for rig (NULL:
 * shigusa's own, rig.h) and hand (SHG_HAND_RIGHT or SHG_HAND_LEFT). */
shg_status shg_gltf_write(const double *angles, int T, double fps, const shg_skeleton *sk,
                          const shg_rig *rig, int hand, shg_dbuf *out);

/* A labelled span of frames (inclusive), written to the animation's
 * extras so that a player can show which gesture is playing. */
typedef struct {
    const char *label;
    int first, last;
} shg_gltf_mark;

/* Several hands in one file (hand = both): each its own skeleton, mesh
 * and skin, all in one animation; origin (mm, the file's axes) places its
 * wrist.  marks (may be NULL) go to the animation's extras:
 *   "extras":{"fps":F,"hands":[{"side":"right","frames":T,
 *             "segments":[{"label":"g","first":0,"last":41},...]},...]} */
typedef struct {
    const double *angles;
    int T;
    double fps;
    const shg_rig *rig; /* NULL: shigusa's own */
    int side;           /* SHG_HAND_RIGHT / SHG_HAND_LEFT */
    double origin[3];
    const shg_gltf_mark *marks;
    int nmarks;
} shg_gltf_hand;
shg_status shg_gltf_write_hands(const shg_gltf_hand *hands, int nh, const shg_skeleton *sk,
                                shg_dbuf *out);

/* A VRM Animation (.vrma, VRMC_vrm_animation 1.0): a GLB of the hands'
 * nodes at rest (no mesh) under a hips node, one animation with a rotation
 * channel per finger joint, and the extension's humanoid map naming the
 * node of hips, each wrist (rightHand, leftHand) and every finger bone.
 * The nodes carry the rig's rest rotations (identity for VRM's normalized
 * bones) and the tracks are relative to them, as the format wants: a
 * loader (three-vrm's VRMAnimationLoaderPlugin) turns them into normalized
 * bone rotations with the rest it reads from the nodes.  The rig must have
 * VRM's axes (shg_rig_vrm_axes; NULL: shg_rig_vrm): SHG_EINVAL else. */
shg_status shg_vrma_write_hands(const shg_gltf_hand *hands, int nh, const shg_skeleton *sk,
                                shg_dbuf *out);

#endif
