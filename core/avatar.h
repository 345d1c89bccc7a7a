/*
 * avatar.h - the rest pose of a user's own skeleton, read from its glTF,
 * GLB or VRM file, so that the quaternion, glTF and VRMA outputs are
 * expressed in that rig's bone axes (rig.h, docs/avatar.md "Any rig's rest
 * pose").
 *
 * Only the node hierarchy is read: each node's name and its transform at
 * rest (matrix, or translation, rotation and scale), composed from the
 * scene roots into world (model-space) rotations and positions.  Meshes,
 * buffers and images are not looked at.  A VRM file's humanoid map
 * (VRMC_vrm 1.0 `humanoid.humanBones`, VRM 0.x `humanoid.humanBones[]`)
 * finds bones whose node names are not the rig's.
 *
 * Untrusted input: the file is bounded (SHG_AVATAR_MAX_BYTES, its JSON
 * SHG_AVATAR_MAX_JSON, SHG_AVATAR_MAX_NODES nodes), a node with two
 * parents or in a cycle, a non-finite number, a scale of 0 or a shear in a
 * bone's chain is refused with the node named.  Pure; thread-safe.
 */
#ifndef SHG_AVATAR_H
#define SHG_AVATAR_H

#include <stddef.h>

#include "dbuf.h"
#include "rig.h"
#include "shg_status.h"

#define SHG_AVATAR_MAX_BYTES ((size_t)256 << 20) /* a whole .vrm with its textures */
#define SHG_AVATAR_MAX_JSON ((size_t)16 << 20)
#define SHG_AVATAR_MAX_NODES 65536

typedef struct {
    char name[SHG_RIG_NAME_MAX]; /* "" when absent or too long to be a bone's */
    int parent;                  /* node index, -1 for a root */
    double rot[4];               /* world rotation at rest: x y z w */
    double pos[3];               /* world position at rest (the file's unit) */
} shg_avatar_node;

typedef struct {
    int n;
    shg_avatar_node *v;
    /* node of each point by the file's VRM humanoid map, -1 where none */
    int humanoid[2][SHG_NPOINTS];
} shg_avatar;

/* Read a .glb / .vrm (binary glTF) or .gltf (JSON) of len bytes. */
shg_status shg_avatar_parse(const void *data, size_t len, shg_avatar *a, shg_err *err);
void shg_avatar_free(shg_avatar *a);

/* What the daemon's "skeleton" field wants of a .glb / .vrm / .gltf: its
 * nodes (name, children and rest transform only) and its VRM humanoid
 * maps, as compact JSON appended to out (a whole VRM's textures and meshes
 * left out: a few kB where the file has megabytes).  The file must read
 * as shg_avatar_parse reads it. */
shg_status shg_avatar_skeleton_json(const void *data, size_t len, shg_dbuf *out, shg_err *err);

/* Set r's rest rotations from a: for each side whose wrist is found (by
 * the rig's bone name with its prefix, else the humanoid map) every joint
 * must be found too; sides in `want` (bit 0 right, bit 1 left) must be.
 * The skeleton's finger direction (wrist to middle MCP) must agree with
 * the rig's within 45 degrees, or the error says which rig axes it has. */
shg_status shg_rig_apply_avatar(shg_rig *r, const shg_avatar *a, int want, shg_err *err);

#endif
