/*
 * vmc.h - one frame of a hand as the VMC protocol's bones (docs/avatar.md,
 * "A VMC receiver"): what `shigusa play --vmc` sends as OSC
 * `/VMC/Ext/Bone/Pos (string){name} (float){p.x p.y p.z} (float){q.x q.y q.z q.w}`
 * messages, one bundle a frame.
 *
 * VMC receivers are Unity applications: bone names are Unity's
 * HumanBodyBones (the rig's names: config/rigs/unity.rig), and positions
 * and rotations are in Unity's left-handed frame.  The rig's axes are
 * glTF's (right-handed, the avatar facing +Z, +Y up; the right hand on -X);
 * Unity's turn X over (the right hand on +X), so a local position (x, y, z)
 * becomes (-x, y, z) and a local rotation (x, y, z, w) becomes
 * (x, -y, -z, w).  Rotations are the quat output's tracks for the rig
 * (with its rest rotations, if it has them: rig.h), positions each joint's
 * offset from its parent in metres.  Pure; thread-safe.
 */
#ifndef SHG_VMC_H
#define SHG_VMC_H

#include "hand.h"
#include "rig.h"

typedef struct {
    char name[SHG_RIG_NAME_MAX];
    float pos[3]; /* local position, metres, Unity's axes */
    float rot[4]; /* local rotation x y z w, Unity's axes */
} shg_vmc_bone;

/* The 15 finger joints of one frame (45 angles) of side `hand` on rig. */
void shg_vmc_bones(const shg_rig *rig, int hand, const shg_skeleton *sk, const double *angles,
                   shg_vmc_bone out[SHG_NJOINTS]);

/* A right-handed (glTF) local rotation and position in Unity's axes. */
void shg_vmc_to_unity(const double q[4], const double p[3], float uq[4], float up[3]);

#endif
