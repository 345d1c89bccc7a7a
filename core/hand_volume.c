/* hand_volume.c - the hand as capsules and a palm: clearances, their
 * gradients and the scan (hand_volume.h). */
#include <math.h>
#include <stdatomic.h>
#include <string.h>

#include "hand.h"
#include "hand_volume.h"
#include "hand_volume_impl.h"

/* Radii, mm: half the mean of breadth and depth of each segment
 * (docs/hand-volume.md), scaled to this skeleton.  Rows: thumb (metacarpal
 * with the thenar, proximal, distal), then index .. little (proximal,
 * middle, distal). */
static const double seg_radius[SHG_NSEGS] = {
    10.0, 9.0, 8.0, /* thumb */
    8.5,  7.8, 7.0, /* index */
    8.7,  8.0, 7.2, /* middle */
    8.3,  7.6, 6.8, /* ring */
    7.5,  6.8, 6.2, /* little */
};
#define PALM_RADIUS 11.0

/* Through the metacarpal heads (the proximal phalanges start at them) and
 * the carpus, counter-clockwise seen from +Z. */
static const double palm_xy[][2] = {
    {16, 4}, {28, 24}, {25, 86}, {5, 90}, {-13, 84}, {-29, 75}, {-27, 8},
};
#define NPALM ((int)(sizeof palm_xy / sizeof palm_xy[0]))

static const char *const seg_names[SHG_NSEGS + 1] = {
    "thumb_metacarpal", "thumb_proximal",  "thumb_distal",  "index_proximal",
    "index_middle",     "index_distal",    "middle_proximal", "middle_middle",
    "middle_distal",    "ring_proximal",   "ring_middle",   "ring_distal",
    "little_proximal",  "little_middle",   "little_distal", "palm",
};

/* Every pair of segments of different fingers (thumb-index .. ring-little,
 * 9 each), each finger's proximal and distal segment, then the middle and
 * distal segments of each finger against the palm. */
static const shg_seg_pair pairs[SHG_NPAIRS] = {
    {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4}, {1, 5}, {2, 3}, {2, 4}, {2, 5}, {0, 6}, {0, 7},
    {0, 8}, {1, 6}, {1, 7}, {1, 8}, {2, 6}, {2, 7}, {2, 8}, {0, 9}, {0, 10}, {0, 11}, {1, 9},
    {1, 10}, {1, 11}, {2, 9}, {2, 10}, {2, 11}, {0, 12}, {0, 13}, {0, 14}, {1, 12}, {1, 13},
    {1, 14}, {2, 12}, {2, 13}, {2, 14}, {3, 6}, {3, 7}, {3, 8}, {4, 6}, {4, 7}, {4, 8}, {5, 6},
    {5, 7}, {5, 8}, {3, 9}, {3, 10}, {3, 11}, {4, 9}, {4, 10}, {4, 11}, {5, 9}, {5, 10}, {5, 11},
    {3, 12}, {3, 13}, {3, 14}, {4, 12}, {4, 13}, {4, 14}, {5, 12}, {5, 13}, {5, 14}, {6, 9},
    {6, 10}, {6, 11}, {7, 9}, {7, 10}, {7, 11}, {8, 9}, {8, 10}, {8, 11}, {6, 12}, {6, 13},
    {6, 14}, {7, 12}, {7, 13}, {7, 14}, {8, 12}, {8, 13}, {8, 14}, {9, 12}, {9, 13}, {9, 14},
    {10, 12}, {10, 13}, {10, 14}, {11, 12}, {11, 13}, {11, 14}, {0, 2}, {3, 5}, {6, 8}, {9, 11},
    {12, 14}, {1, SHG_SEG_PALM}, {2, SHG_SEG_PALM}, {4, SHG_SEG_PALM}, {5, SHG_SEG_PALM},
    {7, SHG_SEG_PALM}, {8, SHG_SEG_PALM}, {10, SHG_SEG_PALM}, {11, SHG_SEG_PALM},
    {13, SHG_SEG_PALM}, {14, SHG_SEG_PALM},
};

const shg_seg_pair *shg_contact_pairs(void)
{
    return pairs;
}

/* The runs of the table above (test_hand checks each pair's movers). */
#define P SHG_NFINGERS
static const shg_pair_class classes[SHG_NCLASSES] = {
    {0, 9, 0, 1},    {9, 18, 0, 2},   {18, 27, 0, 3},  {27, 36, 0, 4},  {36, 45, 1, 2},
    {45, 54, 1, 3},  {54, 63, 1, 4},  {63, 72, 2, 3},  {72, 81, 2, 4},  {81, 90, 3, 4},
    {90, 91, 0, 0},  {91, 92, 1, 1},  {92, 93, 2, 2},  {93, 94, 3, 3},  {94, 95, 4, 4},
    {95, 97, 0, P},  {97, 99, 1, P},  {99, 101, 2, P}, {101, 103, 3, P}, {103, 105, 4, P},
};
#undef P

const shg_pair_class *shg_pair_classes(void)
{
    return classes;
}

double shg_segment_radius(int s)
{
    if (s == SHG_SEG_PALM)
        return PALM_RADIUS;
    return (s >= 0 && s < SHG_NSEGS) ? seg_radius[s] : 0;
}

const char *shg_segment_name(int s)
{
    return (s >= 0 && s <= SHG_SEG_PALM) ? seg_names[s] : NULL;
}

int shg_palm_polygon(const double (**xy)[2])
{
    *xy = palm_xy;
    return NPALM;
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void sub3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[0] - b[0], o[1] = a[1] - b[1], o[2] = a[2] - b[2];
}

static void cross3(const double a[3], const double b[3], double o[3])
{
    double r[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    memcpy(o, r, sizeof r);
}

/* Finger f's three capsules (caps[3f .. 3f+2]). */
static void finger_capsules(const double pos[SHG_NPOINTS][3], int f, shg_capsule caps[SHG_NSEGS])
{
    for (int s = 3 * f; s < 3 * f + 3; s++) {
        int k = s % 3;
        int p = shg_point_of_joint(s), q = k < 2 ? p + 1 : shg_point_of_tip(f);
        shg_capsule *c = &caps[s];
        c->r = seg_radius[s];
        memcpy(c->a, pos[p], sizeof c->a);
        memcpy(c->b, pos[q], sizeof c->b);
        if (k == 2) { /* the rounded end is the fingertip */
            double d[3];
            sub3(c->b, c->a, d);
            double len = sqrt(dot3(d, d));
            double pull = len > 2 * c->r ? c->r : len / 2;
            for (int i = 0; i < 3; i++)
                c->b[i] -= d[i] / (len > 0 ? len : 1) * pull;
        }
    }
}

void shg_hand_capsules(const double pos[SHG_NPOINTS][3], shg_capsule caps[SHG_NSEGS])
{
    for (int f = 0; f < SHG_NFINGERS; f++)
        finger_capsules(pos, f, caps);
}

static double clamp01(double v)
{
    return v < 0 ? 0 : v > 1 ? 1 : v;
}

/* Closest points of segments p1-q1 and p2-q2: minimise |p1 + s d1 - p2 -
 * t d2| over s, t in [0, 1] (the unconstrained optimum, then each
 * parameter clamped with the other re-solved). */
static double seg_seg(const double p1[3], const double q1[3], const double p2[3],
                      const double q2[3], double c1[3], double c2[3])
{
    double d1[3], d2[3], r[3];
    sub3(q1, p1, d1);
    sub3(q2, p2, d2);
    sub3(p1, p2, r);
    double a = dot3(d1, d1), e = dot3(d2, d2), f = dot3(d2, r);
    double s, t;
    const double eps = 1e-12;
    if (a <= eps && e <= eps) {
        s = t = 0;
    } else if (a <= eps) {
        s = 0;
        t = clamp01(f / e);
    } else {
        double c = dot3(d1, r);
        if (e <= eps) {
            t = 0;
            s = clamp01(-c / a);
        } else {
            double b = dot3(d1, d2), den = a * e - b * b;
            s = den > eps * a * e ? clamp01((b * f - c * e) / den) : 0;
            t = (b * s + f) / e;
            if (t < 0) {
                t = 0;
                s = clamp01(-c / a);
            } else if (t > 1) {
                t = 1;
                s = clamp01((b - c) / a);
            }
        }
    }
    double dd[3];
    for (int i = 0; i < 3; i++) {
        c1[i] = p1[i] + s * d1[i];
        c2[i] = p2[i] + t * d2[i];
        dd[i] = c1[i] - c2[i];
    }
    return sqrt(dot3(dd, dd));
}

double shg_capsule_clearance(const shg_capsule *a, const shg_capsule *b, double pa[3],
                             double pb[3])
{
    double ca[3], cb[3];
    double d = seg_seg(a->a, a->b, b->a, b->b, ca, cb);
    if (pa)
        memcpy(pa, ca, sizeof ca);
    if (pb)
        memcpy(pb, cb, sizeof cb);
    return d - a->r - b->r;
}

/* Is (x, y) inside the palm polygon (convex, counter-clockwise)? */
static int in_palm(double x, double y)
{
    for (int i = 0; i < NPALM; i++) {
        const double *u = palm_xy[i], *v = palm_xy[(i + 1) % NPALM];
        if ((v[0] - u[0]) * (y - u[1]) - (v[1] - u[1]) * (x - u[0]) < 0)
            return 0;
    }
    return 1;
}

/* Signed distance from segment p-q to the palm polygon (z = 0), with the
 * closest points: an end point above its inside, or the nearest edge; a
 * segment through the polygon is at minus the distance its nearer end
 * must travel to bring it out on that end's far side (continuous with 0
 * when that end touches the plane; cp is that end, cq below it). */
static double seg_palm(const double p[3], const double q[3], double cp[3], double cq[3])
{
    if ((p[2] <= 0 && q[2] >= 0) || (p[2] >= 0 && q[2] <= 0)) {
        double dz = q[2] - p[2];
        double u = dz != 0 ? -p[2] / dz : 0;
        double x = p[0] + u * (q[0] - p[0]), y = p[1] + u * (q[1] - p[1]);
        if (in_palm(x, y)) {
            const double *e = fabs(p[2]) <= fabs(q[2]) ? p : q;
            memcpy(cp, e, 3 * sizeof *cp);
            cq[0] = e[0], cq[1] = e[1], cq[2] = 0;
            return -fabs(e[2]);
        }
    }
    double best = INFINITY;
    const double *ends[2] = {p, q};
    int inside = 0;
    for (int e = 0; e < 2; e++)
        if (in_palm(ends[e][0], ends[e][1])) {
            inside++;
            if (fabs(ends[e][2]) < best) {
                best = fabs(ends[e][2]);
                memcpy(cp, ends[e], 3 * sizeof *cp);
                cq[0] = ends[e][0], cq[1] = ends[e][1], cq[2] = 0;
            }
        }
    /* both ends over the (convex) polygon, on one side: the whole segment
     * is over it, its height linear, so the nearer end is the nearest
     * point (an edge is never nearer than the height above it) */
    if (inside == 2)
        return best;
    for (int i = 0; i < NPALM; i++) {
        double u[3] = {palm_xy[i][0], palm_xy[i][1], 0};
        double v[3] = {palm_xy[(i + 1) % NPALM][0], palm_xy[(i + 1) % NPALM][1], 0};
        double c1[3], c2[3];
        double d = seg_seg(p, q, u, v, c1, c2);
        if (d < best) {
            best = d;
            memcpy(cp, c1, sizeof c1);
            memcpy(cq, c2, sizeof c2);
        }
    }
    return best;
}

double shg_palm_clearance(const shg_capsule *a, double pa[3], double pb[3])
{
    double ca[3], cb[3];
    double d = seg_palm(a->a, a->b, ca, cb);
    if (pa)
        memcpy(pa, ca, sizeof ca);
    if (pb)
        memcpy(pb, cb, sizeof cb);
    return d - a->r - PALM_RADIUS;
}

/* Bounding sphere of a capsule: centre and radius. */
static double bound(const shg_capsule *c, double ctr[3])
{
    double d[3];
    for (int i = 0; i < 3; i++) {
        ctr[i] = 0.5 * (c->a[i] + c->b[i]);
        d[i] = c->b[i] - c->a[i];
    }
    return 0.5 * sqrt(dot3(d, d)) + c->r;
}

/* The palm's bounding sphere (centre fixed in the wrist frame). */
static double palm_sphere(double ctr[3])
{
    double cx = 0, cy = 0;
    for (int i = 0; i < NPALM; i++)
        cx += palm_xy[i][0], cy += palm_xy[i][1];
    cx /= NPALM, cy /= NPALM;
    double r = 0;
    for (int i = 0; i < NPALM; i++) {
        double dx = palm_xy[i][0] - cx, dy = palm_xy[i][1] - cy;
        double d = sqrt(dx * dx + dy * dy);
        r = d > r ? d : r;
    }
    ctr[0] = cx, ctr[1] = cy, ctr[2] = 0;
    return r + PALM_RADIUS;
}

/* ... computed once: a constant, which threads may race to compute (they
 * store the same bits; atomics keep that free of data races) */
static double palm_bound(double ctr[3])
{
    static _Atomic double c[3], r;
    static _Atomic int have;
    if (!atomic_load_explicit(&have, memory_order_acquire)) {
        double c1[3], r1 = palm_sphere(c1);
        for (int i = 0; i < 3; i++)
            atomic_store_explicit(&c[i], c1[i], memory_order_relaxed);
        atomic_store_explicit(&r, r1, memory_order_relaxed);
        atomic_store_explicit(&have, 1, memory_order_release);
    }
    for (int i = 0; i < 3; i++)
        ctr[i] = atomic_load_explicit(&c[i], memory_order_relaxed);
    return atomic_load_explicit(&r, memory_order_relaxed);
}


/* d(clearance) = n . (dpa - dpb); a point attached to segment s moves,
 * per degree of channel c of joint j (j up the chain of s), by
 * omega_c x (point - joint_j) * pi / 180, omega_c the axis of that angle
 * in the wrist frame: Rp e_z, Rp Rz e_x, Rp Rz Rx e_y for R = Rz Rx Ry
 * under the parent's rotation Rp. */
void shg_geo_make(const shg_skeleton *sk, const double angles[SHG_NCHAN], unsigned what,
                     unsigned fingers, shg_geo *g)
{
    double rot[SHG_NJOINTS][9];
    int axes = what & GEO_AXES;
    shg_fk_fingers(sk, angles, fingers, g->pos, axes ? rot : NULL);
    for (int f = 0; f < SHG_NFINGERS; f++) {
        if (fingers >> f & 1) {
            finger_capsules(g->pos, f, g->caps);
            if (what & GEO_SPHERES)
                for (int s = 3 * f; s < 3 * f + 3; s++)
                    g->rad[s] = bound(&g->caps[s], g->ctr[s]);
            continue;
        }
        /* not measured (no pair of it is read): defined, far apart */
        for (int k = 0; k < 4; k++) {
            double *q = g->pos[1 + 4 * f + k];
            q[0] = q[1] = 1e6;
            q[2] = 1e6 * (f + 1);
        }
        for (int s = 3 * f; s < 3 * f + 3; s++) {
            shg_capsule *c = &g->caps[s];
            c->r = seg_radius[s];
            memcpy(c->a, g->pos[1 + 4 * f], sizeof c->a);
            memcpy(c->b, g->pos[1 + 4 * f], sizeof c->b);
            memcpy(g->ctr[s], c->a, sizeof c->a);
            g->rad[s] = c->r;
        }
    }
    if (what & GEO_SPHERES)
        g->rad[SHG_SEG_PALM] = palm_bound(g->ctr[SHG_SEG_PALM]);
    if (!axes)
        return;
    for (int j = 0; j < SHG_NJOINTS; j++) {
        if (!(fingers >> (j / 3) & 1))
            continue;
        static const double ident[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        const double *rp = j % 3 ? rot[j - 1] : ident;
        /* Rp e_z; Rp Rz e_x = Rp (cz, sz, 0); Rp Rz Rx e_y = Rp (-sz cx, cz cx, sx) */
        double sz, cz, sx, cx;
        shg_sincos_deg(angles[3 * j], &sz, &cz);
        shg_sincos_deg(angles[3 * j + 1], &sx, &cx);
        double vy[3] = {-sz * cx, cz * cx, sx};
        double *az = g->axis[3 * j], *ax = g->axis[3 * j + 1], *ay = g->axis[3 * j + 2];
        for (int i = 0; i < 3; i++) {
            const double *row = rp + 3 * i;
            az[i] = row[2];
            ax[i] = row[0] * cz + row[1] * sz;
            ay[i] = row[0] * vy[0] + row[1] * vy[1] + row[2] * vy[2];
        }
    }
}

/* Pair p's clearance (its closest points in pa, pb when not NULL). */
static double geo_exact(const shg_geo *g, int p, double pa[3], double pb[3])
{
    const shg_seg_pair *pr = &shg_contact_pairs()[p];
    if (pr->b == SHG_SEG_PALM)
        return shg_palm_clearance(&g->caps[pr->a], pa, pb);
    return shg_capsule_clearance(&g->caps[pr->a], &g->caps[pr->b], pa, pb);
}

/* ... or, when the bounding spheres (GEO_SPHERES) are more than skip
 * apart, their distance (a lower bound) */
static double geo_pair(const shg_geo *g, int p, double skip)
{
    const shg_seg_pair *pr = &shg_contact_pairs()[p];
    double d[3];
    sub3(g->ctr[pr->a], g->ctr[pr->b], d);
    double lb = sqrt(dot3(d, d)) - g->rad[pr->a] - g->rad[pr->b];
    if (lb > skip)
        return lb;
    return geo_exact(g, p, NULL, NULL);
}

double shg_geo_clearances(const shg_geo *g, double skip, const unsigned char *mask,
                             double *clear, int *worst)
{
    double best = INFINITY;
    int bi = 0;
    for (int p = 0; p < SHG_NPAIRS; p++) {
        if (mask && !mask[p]) {
            if (clear)
                clear[p] = INFINITY;
            continue;
        }
        double c = geo_pair(g, p, skip);
        if (clear)
            clear[p] = c;
        if (c < best)
            best = c, bi = p;
    }
    if (worst)
        *worst = bi;
    return best;
}

double shg_hand_clearances(const shg_skeleton *sk, const double angles[SHG_NCHAN], double skip,
                           double *clear, int *worst)
{
    shg_geo g;
    shg_geo_make(sk, angles, GEO_SPHERES, ALL_FINGERS, &g);
    return shg_geo_clearances(&g, skip, NULL, clear, worst);
}

_Static_assert(SHG_NCLASSES <= 32, "a class mask is an unsigned");

double shg_hand_clearances_in(const shg_skeleton *sk, const double angles[SHG_NCHAN],
                              double skip, unsigned class_mask)
{
    unsigned fingers = 0;
    for (int k = 0; k < SHG_NCLASSES; k++)
        if (class_mask >> k & 1)
            fingers |= (1u << classes[k].a | 1u << classes[k].b) & ALL_FINGERS;
    if (!fingers)
        return INFINITY;
    shg_geo g;
    shg_geo_make(sk, angles, GEO_SPHERES, fingers, &g);
    double best = INFINITY;
    for (int k = 0; k < SHG_NCLASSES; k++)
        if (class_mask >> k & 1)
            for (int p = classes[k].first; p < classes[k].end; p++) {
                double c = geo_pair(&g, p, skip);
                best = c < best ? c : best;
            }
    return best;
}

static void add_point_grad(const shg_geo *g, int s, const double pt[3], const double n[3],
                           double sign, double grad[SHG_NCHAN])
{
    int f = s / 3, k = s % 3;
    for (int kk = 0; kk <= k; kk++) {
        int j = 3 * f + kk;
        double lever[3], v[3];
        sub3(pt, g->pos[shg_point_of_joint(j)], lever);
        for (int a = 0; a < 3; a++) {
            cross3(g->axis[3 * j + a], lever, v);
            grad[3 * j + a] += sign * dot3(n, v) * (M_PI / 180.0);
        }
    }
}

double shg_geo_grad(const shg_geo *g, int p, double grad[SHG_NCHAN])
{
    memset(grad, 0, SHG_NCHAN * sizeof *grad);
    double pa[3], pb[3];
    const shg_seg_pair *pr = &shg_contact_pairs()[p];
    const shg_capsule *ca = &g->caps[pr->a], *cb = pr->b == SHG_SEG_PALM ? NULL : &g->caps[pr->b];
    double c = geo_exact(g, p, pa, pb);
    double n[3];
    sub3(pa, pb, n);
    double len = sqrt(dot3(n, n));
    /* through the palm the distance is minus |pa - pb|: it grows as pa
     * moves back toward the plane */
    double sgn = !cb && c + ca->r + PALM_RADIUS < 0 ? -1.0 : 1.0;
    if (len > 1e-9) {
        for (int i = 0; i < 3; i++)
            n[i] *= sgn / len;
    } else if (!cb) { /* on the palm plane: out of the palm side */
        n[0] = n[1] = 0, n[2] = 1;
    } else { /* axes cross: apart along their common normal, toward a's side */
        double da[3], db[3], m[3];
        sub3(ca->b, ca->a, da);
        sub3(cb->b, cb->a, db);
        cross3(da, db, n);
        for (int i = 0; i < 3; i++)
            m[i] = 0.5 * (ca->a[i] + ca->b[i] - cb->a[i] - cb->b[i]);
        double l = sqrt(dot3(n, n));
        if (l < 1e-12) {
            memcpy(n, m, sizeof m);
            l = sqrt(dot3(n, n));
        }
        if (l < 1e-12)
            n[0] = 1, n[1] = n[2] = 0, l = 1;
        double sg = dot3(n, m) < 0 ? -1 : 1;
        for (int i = 0; i < 3; i++)
            n[i] *= sg / l;
    }
    add_point_grad(g, pr->a, pa, n, 1.0, grad);
    if (cb)
        add_point_grad(g, pr->b, pb, n, -1.0, grad);
    return c;
}

void shg_clear_scan_reset(shg_clear_scan *s)
{
    s->have = 0;
}

void shg_hand_levers(const shg_skeleton *sk, double lever[SHG_NCHAN])
{
    /* a finger's lever is its distal segment's reach (it ends at the tip) */
    double reach[SHG_NSEGS][3];
    shg_hand_reach(sk, reach);
    for (int f = 0; f < SHG_NFINGERS; f++)
        for (int k = 0; k < 3; k++)
            for (int a = 0; a < 3; a++)
                lever[9 * f + 3 * k + a] = reach[3 * f + 2][k];
}

void shg_hand_moved(const double lever[SHG_NCHAN], const double a[SHG_NCHAN],
                    const double b[SHG_NCHAN], double moved[SHG_NFINGERS + 1])
{
    for (int f = 0; f < SHG_NFINGERS; f++) {
        double m = 0;
        for (int k = 9 * f; k < 9 * f + 9; k++)
            m += lever[k] * fabs(a[k] - b[k]);
        moved[f] = m;
    }
    moved[SHG_NFINGERS] = 0;
}

void shg_hand_reach(const shg_skeleton *sk, double reach[SHG_NSEGS][3])
{
    for (int f = 0; f < SHG_NFINGERS; f++) {
        double bone[3];
        for (int k = 0; k < 3; k++) {
            const double *o = k < 2 ? sk->joint_offset[3 * f + k + 1] : sk->tip_offset[f];
            bone[k] = sqrt(dot3(o, o));
        }
        for (int k = 0; k < 3; k++) /* segment k: joints kk <= k move it */
            for (int kk = 0; kk < 3; kk++) {
                double len = 0; /* from the segment's end back to joint kk */
                for (int i = k; i >= kk; i--)
                    len += bone[i];
                reach[3 * f + k][kk] = kk <= k ? len * (M_PI / 180.0) : 0;
            }
    }
}

/* How far each segment can have moved between poses a and b (mm, by
 * reach), mv[SHG_SEG_PALM] = 0. */
void shg_segment_moves(const double (*reach)[3], const double *a, const double *b,
                          double mv[SHG_NSEGS + 1])
{
    for (int f = 0; f < SHG_NFINGERS; f++) {
        double d[3]; /* each joint's change, degrees */
        for (int k = 0; k < 3; k++) {
            const double *x = a + 9 * f + 3 * k, *y = b + 9 * f + 3 * k;
            d[k] = fabs(x[0] - y[0]) + fabs(x[1] - y[1]) + fabs(x[2] - y[2]);
        }
        for (int k = 0; k < 3; k++) {
            const double *r = reach[3 * f + k];
            mv[3 * f + k] = r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
        }
    }
    mv[SHG_SEG_PALM] = 0;
}

double shg_clear_scan_next(shg_clear_scan *s, const shg_skeleton *sk,
                           const double angles[SHG_NCHAN], double thresh, int *worst)
{
    unsigned char meas[SHG_NPAIRS], near[SHG_NCLASSES];
    unsigned fingers = 0;
    double *cum = s->cum;
    if (!s->have) {
        shg_hand_reach(sk, s->reach);
        for (int i = 0; i <= SHG_NSEGS; i++)
            cum[i] = 0;
    } else {
        double mv[SHG_NSEGS + 1];
        shg_segment_moves((const double(*)[3])s->reach, angles, s->prev, mv);
        for (int i = 0; i < SHG_NSEGS; i++)
            cum[i] += mv[i];
    }
    /* a finger's moves: its distal segment's (the palm's 0) */
    double fcum[SHG_NFINGERS + 1];
    for (int f = 0; f < SHG_NFINGERS; f++)
        fcum[f] = cum[3 * f + 2];
    fcum[SHG_NFINGERS] = 0;
    if (!s->have) { /* the first frame: everything measured */
        memset(meas, 1, sizeof meas);
        memset(near, 1, sizeof near);
        fingers = ALL_FINGERS;
    } else {
        memset(meas, 0, sizeof meas);
        for (int k = 0; k < SHG_NCLASSES; k++) {
            const shg_pair_class *c = &classes[k];
            near[k] = s->low[k] - fcum[c->a] - fcum[c->b] < thresh;
            if (!near[k])
                continue;
            for (int p = c->first; p < c->end; p++)
                if (s->base[p] - cum[pairs[p].a] - cum[pairs[p].b] < thresh) {
                    meas[p] = 1;
                    fingers |= (1u << c->a | 1u << c->b) & ALL_FINGERS;
                }
        }
    }
    shg_geo g;
    if (fingers)
        shg_geo_make(sk, angles, 0, fingers, &g); /* exact measures: no spheres */
    double best = INFINITY;
    int kbest = 0;
    for (int k = 0; k < SHG_NCLASSES; k++) {
        const shg_pair_class *c = &classes[k];
        double da = fcum[c->a], db = fcum[c->b];
        if (near[k]) {
            /* the pairs' bounds now (exact where measured, so below
             * thresh), the class's from them */
            double cur = INFINITY;
            for (int p = c->first; p < c->end; p++) {
                double sc = cum[pairs[p].a] + cum[pairs[p].b], v;
                if (meas[p]) {
                    v = geo_exact(&g, p, NULL, NULL);
                    s->base[p] = v + sc;
                } else {
                    v = s->base[p] - sc;
                }
                cur = v < cur ? v : cur;
            }
            s->cur[k] = cur;
            s->low[k] = cur + da + db;
        } else {
            s->cur[k] = s->low[k] - da - db;
        }
        if (s->cur[k] < best)
            best = s->cur[k], kbest = k;
    }
    memcpy(s->prev, angles, sizeof s->prev);
    s->have = 1;
    if (worst) { /* the pair of the best class with the lowest bound */
        const shg_pair_class *c = &classes[kbest];
        *worst = c->first;
        double b = INFINITY;
        for (int p = c->first; p < c->end; p++) {
            double v = s->base[p] - cum[pairs[p].a] - cum[pairs[p].b];
            if (v < b)
                b = v, *worst = p;
        }
    }
    return best;
}

double shg_pair_clearance_grad(const shg_skeleton *sk, const double angles[SHG_NCHAN], int p,
                               double grad[SHG_NCHAN])
{
    if (p < 0 || p >= SHG_NPAIRS) {
        memset(grad, 0, SHG_NCHAN * sizeof *grad);
        return INFINITY;
    }
    shg_geo g;
    shg_geo_make(sk, angles, GEO_AXES, ALL_FINGERS, &g);
    return shg_geo_grad(&g, p, grad);
}
