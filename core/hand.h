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
 * Everything here is constant data or a pure function: thread-safe.
 */
#ifndef SHG_HAND_H
#define SHG_HAND_H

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

/* ---- the hand's volume --------------------------------------------------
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
 * proximal phalanges, whose bases sit in the palm). */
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

/* The nearest pose (Euclidean distance in degrees, channel c weighted by
 * w[c]) to angles whose clearances are all at least margin mm and whose
 * angles are within the joint limits; angles is replaced by it.
 * Sequential quadratic programming: the clearances of the pairs within
 * margin + 2 mm linearised, each step an exact small QP (its dual by
 * Lawson and Hanson's active-set method), the step bounded and halved
 * until an exact-penalty merit falls.  Returns the smallest clearance
 * reached (>= margin - 1e-6 when it succeeded). */
typedef struct {
    const double *w;            /* SHG_NCHAN weights; NULL: all 1 */
    const unsigned char *free;  /* SHG_NCHAN: 0 = not moved; NULL: all free */
    const double *start;        /* where to linearise first (e.g. the answer
                                 * for a nearby pose); NULL: angles */
    const unsigned char *pairs; /* SHG_NPAIRS: the pairs kept apart (and
                                 * measured); NULL: all */
    int max_steps;              /* 0: until converged (at most 200); 1: one
                                 * linearised step from start, taken whole
                                 * (inexact: an ADMM z-step, synth.c) */
    struct shg_separate_memo *memo; /* NULL, or (with pairs and max_steps 1)
                                     * what the last call for this frame
                                     * measured: below */
} shg_separate_opts;

/* A frame's last measure, kept between the calls for it (the ADMM
 * z-steps of one frame, at nearby poses): where angles is within the
 * limits and the memo's clearances, lowered by shg_hand_reach's bound on
 * the move from its pose, are all at least margin, angles is returned as
 * it is (it would have been: it is valid) without being measured, and the
 * return value is that lower bound.  The measures of angles as given and
 * after the step store the pose and its clearances (lower bounds beyond
 * margin + 2 mm) there.  The caller sets reach (shg_hand_reach) and
 * valid = 0 first, and keeps pairs the same for the frame. */
typedef struct shg_separate_memo {
    double pose[SHG_NCHAN];
    double clear[SHG_NPAIRS];
    const double (*reach)[3];
    int valid;
} shg_separate_memo;

double shg_hand_separate(const shg_skeleton *sk, double angles[SHG_NCHAN], double margin,
                         const shg_separate_opts *o);

#endif
