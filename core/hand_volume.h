/*
 * hand_volume.h - the hand's volume: capsules, the palm, clearances and
 * their gradients, and the scan of a sequence for penetration.
 *
 * Each of the 15 moving segments is a capsule (a segment of the bone axis
 * swept by a sphere): segment s = 3 f + k of finger f runs from joint
 * 3 f + k to the next joint (k = 0, 1) or toward the fingertip (k = 2, its
 * end pulled back by the radius so that the rounded end is the tip).  For
 * the thumb k = 0 is the metacarpal (CMC to MCP); for the other fingers
 * k = 0 is the proximal phalanx, their metacarpals being the palm.  The
 * palm is a convex polygon in the plane z = 0 of the wrist frame (through
 * the metacarpal heads and the carpus) thickened by a radius: the points
 * within that distance of it.  Radii (mm) are anthropometric, scaled to
 * this skeleton (docs/hand-volume.md gives the sources).
 *
 * Clearance of two volumes is the distance between their surfaces:
 * positive apart, 0 touching, negative interpenetrating (by that depth,
 * measured along the line of the closest axis points).  Checked pairs
 * (shg_contact_pairs) are every pair of segments of different fingers,
 * a finger's proximal and distal segment, and each segment against the
 * palm except those attached to it (the thumb metacarpal and the four
 * proximal phalanges, whose bases sit in the palm).
 *
 * Constant data and pure functions over a skeleton (hand.h): thread-safe.
 */
#ifndef SHG_HAND_VOLUME_H
#define SHG_HAND_VOLUME_H

#include "hand.h"

#define SHG_NSEGS 15
#define SHG_SEG_PALM 15 /* the palm's index in a pair */
#define SHG_NPAIRS 105

typedef struct {
    double a[3], b[3]; /* axis end points, mm */
    double r;          /* radius, mm */
} shg_capsule;

typedef struct {
    signed char a, b; /* segments; b may be SHG_SEG_PALM */
} shg_seg_pair;

/* Radius of segment s (mm); for SHG_SEG_PALM the palm's half thickness. */
double shg_segment_radius(int s);
/* "thumb_metacarpal", "index_proximal", ..., "palm"; NULL out of range. */
const char *shg_segment_name(int s);
/* The palm polygon: n corners (x, y) in the plane z = 0, counter-clockwise
 * seen from +Z; returns n. */
int shg_palm_polygon(const double (**xy)[2]);
/* The SHG_NPAIRS checked pairs (static storage). */
const shg_seg_pair *shg_contact_pairs(void);

/* Capsules of the 15 segments from positions of shg_fk. */
void shg_hand_capsules(const double pos[SHG_NPOINTS][3], shg_capsule caps[SHG_NSEGS]);

/* Clearance (mm) between two capsules; pa and pb (may be NULL) receive the
 * closest points of their axes. */
double shg_capsule_clearance(const shg_capsule *a, const shg_capsule *b, double pa[3],
                             double pb[3]);
/* Clearance (mm) between a capsule and the palm; pa, pb as above (pb on
 * the palm polygon). */
double shg_palm_clearance(const shg_capsule *a, double pa[3], double pb[3]);

/* Clearances of every checked pair for one frame of angles (clear may be
 * NULL).  Returns the smallest; *worst (may be NULL) its pair index.
 * Pairs whose bounding spheres are farther apart than `skip` mm are not
 * measured exactly: their entry is a lower bound above skip. */
double shg_hand_clearances(const shg_skeleton *sk, const double angles[SHG_NCHAN], double skip,
                           double *clear, int *worst);

/* The same over the pairs of the classes in class_mask only (bit k: class
 * k of shg_pair_classes), the FK of their fingers only; INFINITY when the
 * mask is empty. */
double shg_hand_clearances_in(const shg_skeleton *sk, const double angles[SHG_NCHAN],
                              double skip, unsigned class_mask);

/* How far a change of angle c can move a point of its finger, mm per
 * degree: a change of (dz, dx, dy) degrees at joint j turns everything
 * beyond it by at most |dz| + |dx| + |dy| (the angle of a product of
 * rotations is at most the sum of theirs), so moves a point by at most
 * that times the chain's length from joint j to the fingertip.  A
 * clearance between fingers a and b falls by at most the sum over both
 * fingers' angles of lever times change (twice one finger's for two of
 * its own segments; the palm does not move). */
void shg_hand_levers(const shg_skeleton *sk, double lever[SHG_NCHAN]);
/* The same per segment: reach[s][k] (mm per degree) is the length of the
 * chain from joint k of segment s's finger to the end of s (its tip for a
 * distal segment), 0 for a joint beyond s.  A change of (dz, dx, dy) at
 * those joints moves segment s by at most the sum over k of reach[s][k]
 * times |dz| + |dx| + |dy|; a pair's clearance falls by at most its two
 * segments' (the palm's 0). */
void shg_hand_reach(const shg_skeleton *sk, double reach[SHG_NSEGS][3]);
/* That bound between poses a and b: moved[f] = the sum over finger f's
 * angles of lever times |a - b| (mm), moved[SHG_NFINGERS] = 0 (the palm). */
void shg_hand_moved(const double lever[SHG_NCHAN], const double a[SHG_NCHAN],
                    const double b[SHG_NCHAN], double moved[SHG_NFINGERS + 1]);

/* The checked pairs by what moves them, each class a run of
 * shg_contact_pairs: the 10 pairs of fingers (thumb-index, thumb-middle,
 * .., ring-little; 9 pairs each), then each finger's proximal against its
 * distal segment (classes 10..14), then each finger against the palm
 * (15..19, 2 pairs each).  A correction that moves finger f by at most
 * D_f mm takes at most D_a + D_b from the clearances of a class of
 * movers a and b (b = SHG_NFINGERS: the palm, D = 0; a = b: 2 D_a). */
#define SHG_NCLASSES 20
typedef struct {
    unsigned char first, end; /* its pairs: first .. end - 1 */
    unsigned char a, b;       /* its movers: fingers, b may be SHG_NFINGERS */
} shg_pair_class;
/* The SHG_NCLASSES classes (static storage). */
const shg_pair_class *shg_pair_classes(void);

/* Scanning a sequence of frames for penetration, measuring only what may
 * have come near: per pair a lower bound on its clearance, lowered per
 * frame by how far its two segments can have moved (a change of (dz, dx,
 * dy) at a joint up the segment's chain moves it by at most |dz| + |dx| +
 * |dy| times the chain's length from that joint to the segment's end);
 * pairs whose bound falls below thresh are measured exactly (FK of their
 * fingers only).  A class's pairs are looked at only when its own bound,
 * lowered by the whole fingers' moves (a segment's move is at most its
 * finger's distal segment's), falls below thresh: where nothing comes
 * near a frame costs 20 comparisons.  The moves are kept as sums since
 * the first frame (cum). */
typedef struct {
    double base[SHG_NPAIRS];        /* a pair's bound plus its segments' cum */
    double cum[SHG_NSEGS + 1];      /* mm a segment can have moved (the palm 0) */
    double low[SHG_NCLASSES];       /* the class's bound plus its fingers' distal cum */
    double cur[SHG_NCLASSES];       /* the class's bound at the last frame */
    double prev[SHG_NCHAN];
    double reach[SHG_NSEGS][3];     /* shg_hand_reach (set on the first frame) */
    int have;
} shg_clear_scan;

/* Start a scan (the next frame is measured in full). */
void shg_clear_scan_reset(shg_clear_scan *s);
/* The next frame: returns the smallest lower bound over the pairs; a
 * value below thresh is exact (that pair was measured at this frame);
 * *worst (may be NULL) receives its pair. */
double shg_clear_scan_next(shg_clear_scan *s, const shg_skeleton *sk,
                           const double angles[SHG_NCHAN], double thresh, int *worst);
/* Class k's bound at the last frame (the smallest of its pairs'; exact
 * below thresh, as above). */
static inline double shg_clear_scan_class(const shg_clear_scan *s, int k)
{
    return s->cur[k];
}

/* Clearance of pair p at angles and its gradient (mm per degree) with
 * respect to the 45 angles (grad zero where the pair does not depend). */
double shg_pair_clearance_grad(const shg_skeleton *sk, const double angles[SHG_NCHAN], int p,
                               double grad[SHG_NCHAN]);

#endif
