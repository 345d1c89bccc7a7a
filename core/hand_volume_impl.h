/*
 * hand_volume_impl.h - what hand_volume.c (the geometry) shares with
 * hand_separate.c (the nearest pose): one frame's measured geometry and
 * the functions over it.  Private to those two files.
 */
#ifndef SHG_HAND_VOLUME_IMPL_H
#define SHG_HAND_VOLUME_IMPL_H

#include "hand_volume.h"

/* One frame's geometry: points, capsules and, when asked, the bounding
 * spheres (GEO_SPHERES: geo_pair's skip) and the axis of every angle in the
 * wrist frame (GEO_AXES: gradients). */
#define GEO_AXES 1u
#define GEO_SPHERES 2u
#define ALL_FINGERS ((1u << SHG_NFINGERS) - 1)

typedef struct {
    double pos[SHG_NPOINTS][3];
    shg_capsule caps[SHG_NSEGS];
    double ctr[SHG_NSEGS + 1][3], rad[SHG_NSEGS + 1];
    double axis[SHG_NCHAN][3];
} shg_geo;

/* The geometry of angles for the fingers in mask `fingers` (what: GEO_*).
 * d(clearance) = n . (dpa - dpb); a point attached to segment s moves,
 * per degree of channel c of joint j (j up the chain of s), by
 * omega_c x (point - joint_j) * pi / 180, omega_c the axis of that angle
 * in the wrist frame (GEO_AXES). */
void shg_geo_make(const shg_skeleton *sk, const double angles[SHG_NCHAN], unsigned what,
                  unsigned fingers, shg_geo *g);
/* The clearances of the pairs in mask (NULL: all; the others INFINITY in
 * clear, which may be NULL); pairs whose bounding spheres are more than
 * skip apart get that lower bound.  Returns the smallest, its pair in
 * *worst (may be NULL). */
double shg_geo_clearances(const shg_geo *g, double skip, const unsigned char *mask,
                          double *clear, int *worst);
/* Pair p's clearance and its gradient over the 45 angles (GEO_AXES). */
double shg_geo_grad(const shg_geo *g, int p, double grad[SHG_NCHAN]);
/* How far each segment can have moved between poses a and b (mm, by
 * reach), mv[SHG_SEG_PALM] = 0. */
void shg_segment_moves(const double (*reach)[3], const double *a, const double *b,
                       double mv[SHG_NSEGS + 1]);

#endif
