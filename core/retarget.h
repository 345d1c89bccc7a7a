/*
 * retarget.h - a hand from any BVH skeleton onto shigusa's 45 channels
 * (docs/import.md).
 *
 * Finding the hand.  Each joint name is read as side (Right/Left/R/L as a
 * prefix, _r/_l/.R/.L as a suffix, after any "namespace:" prefix), finger
 * (thumb, index, middle, ring, pinky/little) and role (metacarpal, "InHand",
 * tip/end/nub).  A finger's joints must form one chain.  A finger's
 * metacarpal is dropped (its motion folds into the MCP); of the rest, an
 * explicit tip, or else the last joint of a chain of four or more, is the
 * fingertip; the three joints before it are CMC/MCP/IP (thumb) or
 * MCP/PIP/DIP, and anything more proximal is dropped.  This reads Mixamo
 * (RightHandIndex1..4), Rokoko/Perception Neuron (RightInHandIndex,
 * RightHandIndex1..3), Leap/RoSeMotion (RightHandIndex1..5), VRM/Unity
 * (rightIndexProximal, "Right Index Proximal"), Unreal (index_01_r),
 * Vicon/Blade (RIndex1..3) and shigusa's own names.  The hand is the
 * joints' lowest common ancestor.  Anything else: a map file,
 *
 *   # comment
 *   hand RightHand                 the hand's joint (optional)
 *   index_mcp RightHandIndex2      each of the 15 joints (shg_point_name)
 *   index_tip RightHandIndex5      fingertips (optional: else the End Site)
 *
 * Converting.  The file's axes are fitted to shigusa's hand (fingers +Y,
 * palm +Z) by the rotation that best maps the file's rest-pose CMC/MCP
 * and next joints onto shigusa's (Horn's quaternion method); a left hand
 * is first mirrored (x -> -x in the file), so it becomes the right hand
 * making the same gesture.  Each frame, every joint's rotation relative
 * to the hand (all channels, any order, applied as BVH orders them) is
 * carried into those axes, composed with the rotation that takes
 * shigusa's rest bone onto the file's rest bone, and made relative to the
 * parent: R = Rz Rx Ry, decomposed by shg_mat3_zxy.  Resampling to the
 * output rate slerps each joint between the two nearest source frames
 * (exactly the source frame where the times coincide).
 */
#ifndef SHG_RETARGET_H
#define SHG_RETARGET_H

#include <stddef.h>

#include "bvh.h"
#include "dbuf.h"
#include "recording.h"
#include "shg_status.h"

typedef struct {
    int side;                 /* SHG_HAND_RIGHT or SHG_HAND_LEFT */
    int hand;                 /* BVH joint of the hand */
    int joint[SHG_NJOINTS];   /* BVH joint of each of shigusa's 15 joints */
    int tip[SHG_NFINGERS];    /* BVH joint (or End Site) of each fingertip, -1: none */
    int ndropped;
    int dropped[64];          /* BVH joints between the hand and the fingers left out */
    int both_sides;           /* the file has a hand on each side */
    int by_map;               /* from a map file, not from the names */
} shg_retarget_map;

/* Find the hand of side want (SHG_HAND_RIGHT, SHG_HAND_LEFT, or -1: the
 * right one if there is one, else the left, else a hand with no side,
 * taken as a right hand).  map (len bytes, may be NULL) is a map file's
 * text.  Errors name what was found and what was missing. */
shg_status shg_retarget_find(const shg_bvh *b, const char *map, size_t len, int want,
                             shg_retarget_map *m, shg_err *err);

/* Parse a map file only (for its fuzz target and its errors: line
 * numbers).  Fills m->joint/tip/hand by name lookup in b. */
shg_status shg_retarget_parse_map(const shg_bvh *b, const char *text, size_t len,
                                  shg_retarget_map *m, shg_err *err);

/* The recording at fps (frames of the file resampled), no labels. */
shg_status shg_retarget_run(const shg_bvh *b, const shg_retarget_map *m, double fps,
                            shg_recording **out, shg_err *err);

/* What was mapped, as a JSON object: {"hand": "right", "hand_joint":
 * "RightHand", "mirrored": false, "by": "names"|"map", "joints":
 * {"thumb_cmc": "RightHandThumb1", ...}, "tips": {...}, "dropped": [...]}. */
void shg_retarget_report(const shg_bvh *b, const shg_retarget_map *m, shg_dbuf *out);

#endif
