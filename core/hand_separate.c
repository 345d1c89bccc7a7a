/* hand_separate.c - the nearest pose without interpenetration
 * (hand_separate.h): sequential quadratic programming over the
 * linearised clearances (hand_volume_impl.h), each step's QP by nnqp.h. */
#include "hand_separate.h"

#include <math.h>
#include <string.h>

#include "hand_volume_impl.h"
#include "nnqp.h"

#define SEP_MAXROWS SHG_NNQP_MAXROWS
#define SEP_STEP 10.0 /* degrees: the largest change of a channel per step */
#define SEP_ITERS 200

/* Exact-penalty merit of a pose: violated clearance (mm) weighted far above
 * the distance (degrees^2) from the pose asked for; from x's clearances
 * (exact below margin: measured with any skip above it). */
static double merit_of(const double *clear, const double *x, const double *v, const double *wi,
                       double margin)
{
    double phi = 0;
    for (int p = 0; p < SHG_NPAIRS; p++)
        if (clear[p] < margin)
            phi += 1e4 * (margin - clear[p]);
    for (int c = 0; c < SHG_NCHAN; c++)
        if (wi[c] > 0)
            phi += 0.5 * (x[c] - v[c]) * (x[c] - v[c]) / wi[c];
    return phi;
}

/* shg_geo_make, counted in o->work. */
static void geo(const shg_skeleton *sk, const double *x, unsigned what, unsigned fingers,
                shg_geo *g, const shg_separate_opts *o)
{
    if (o->work)
        ++*o->work;
    shg_geo_make(sk, x, what, fingers, g);
}

static double merit(const shg_skeleton *sk, const double *x, const double *v, const double *wi,
                    double margin, unsigned fingers, const unsigned char *mask,
                    const shg_separate_opts *o)
{
    double clear[SHG_NPAIRS];
    shg_geo g;
    geo(sk, x, GEO_SPHERES, fingers, &g, o);
    shg_geo_clearances(&g, margin + 1.0, mask, clear, NULL);
    return merit_of(clear, x, v, wi, margin);
}

#define SEP_NEAR 2.0 /* mm: pairs this close to the margin enter the QP */
#define SEP_QP_WORK 64 /* a QP of n rows is counted as n^2 / this forward kinematics */

static double separate(const shg_skeleton *sk, double angles[SHG_NCHAN], double margin,
                       const shg_separate_opts *o, int *worst_out);

double shg_hand_separate(const shg_skeleton *sk, double angles[SHG_NCHAN], double margin,
                         const shg_separate_opts *o)
{
    double v[SHG_NCHAN];
    memcpy(v, angles, sizeof v);
    int worst = -1;
    double best = separate(sk, angles, margin, o, &worst);
    if (best >= margin - 1e-6 || worst < 0 || (o && o->max_steps == 1))
        return best;
    /* stalled inside (a plateau of the distance, its way out past a joint
     * limit): once more from v with the two fingers of the worst pair at
     * rest, which lies outside every other volume */
    double start[SHG_NCHAN], got[SHG_NCHAN];
    memcpy(start, v, sizeof start);
    const shg_seg_pair *pr = &shg_contact_pairs()[worst];
    for (int k = 0; k < 9; k++) {
        start[9 * (pr->a / 3) + k] = 0;
        if (pr->b != SHG_SEG_PALM)
            start[9 * (pr->b / 3) + k] = 0;
    }
    shg_separate_opts o2 = o ? *o : (shg_separate_opts){0};
    o2.start = start;
    o2.memo = NULL;
    memcpy(got, v, sizeof got);
    double b2 = separate(sk, got, margin, &o2, NULL);
    if (b2 > best) {
        memcpy(angles, got, sizeof got);
        best = b2;
    }
    return best;
}

/* The memo's lower bound on the smallest clearance of the pairs in mask
 * at angles. */
static double memo_bound(const shg_separate_memo *m, const double *angles,
                         const unsigned char *mask)
{
    const shg_seg_pair *pairs = shg_contact_pairs();
    double mv[SHG_NSEGS + 1];
    shg_segment_moves(m->reach, angles, m->pose, mv);
    double lo = INFINITY;
    for (int p = 0; p < SHG_NPAIRS; p++)
        if (mask[p]) {
            double c = m->clear[p] - mv[pairs[p].a] - mv[pairs[p].b];
            lo = c < lo ? c : lo;
        }
    return lo;
}

static void memo_store(shg_separate_memo *m, const double *angles, const double *clear)
{
    if (!m)
        return;
    memcpy(m->pose, angles, sizeof m->pose);
    memcpy(m->clear, clear, sizeof m->clear);
    m->valid = 1;
}

static double separate(const shg_skeleton *sk, double angles[SHG_NCHAN], double margin,
                       const shg_separate_opts *o, int *worst_out)
{
    static const shg_separate_opts none = {0};
    if (!o)
        o = &none;
    const double *w = o->w, *start = o->start;
    const unsigned char *free = o->free, *mask = o->pairs;
    const shg_seg_pair *pairs = shg_contact_pairs();
    unsigned fingers = ALL_FINGERS;
    if (mask) { /* only the fingers of the pairs asked for */
        fingers = 0;
        for (int p = 0; p < SHG_NPAIRS; p++)
            if (mask[p])
                fingers |= 1u << (pairs[p].a / 3) |
                           (pairs[p].b == SHG_SEG_PALM ? 0 : 1u << (pairs[p].b / 3));
    }
    shg_geo gm;
    double v[SHG_NCHAN], lo[SHG_NCHAN], hi[SHG_NCHAN], wi[SHG_NCHAN];
    memcpy(v, angles, sizeof v);
    for (int c = 0; c < SHG_NCHAN; c++) {
        shg_channel_limits(c, &lo[c], &hi[c]);
        wi[c] = (free && !free[c]) ? 0 : 1.0 / (w ? w[c] : 1.0);
    }
    int inside = 1;
    for (int c = 0; c < SHG_NCHAN; c++)
        inside &= wi[c] == 0 || (angles[c] >= lo[c] && angles[c] <= hi[c]);
    /* angles as they are, if valid (measured, unless the memo proves it
     * valid or the limits make it invalid) */
    shg_separate_memo *memo = mask && o->max_steps == 1 ? o->memo : NULL;
    if (inside && memo && memo->valid) {
        double lb = memo_bound(memo, angles, mask);
        if (lb >= margin)
            return lb;
    }
    double clear[SHG_NPAIRS], best;
    if (inside) {
        geo(sk, angles, GEO_SPHERES, fingers, &gm, o);
        best = shg_geo_clearances(&gm, margin + SEP_NEAR, mask, clear, NULL);
        memo_store(memo, angles, clear);
        if (best >= margin)
            return best;
    }
    if (start) /* linearise first at start (the last solution, when near) */
        for (int c = 0; c < SHG_NCHAN; c++)
            angles[c] = wi[c] == 0 ? v[c] : start[c];
    /* into the limits first (the nearest point of the box); every step
     * then stays inside: the QP keeps the limits near which it moves, and
     * a step is a convex combination of points inside */
    for (int c = 0; c < SHG_NCHAN; c++)
        if (wi[c] > 0)
            angles[c] = angles[c] < lo[c] ? lo[c] : angles[c] > hi[c] ? hi[c] : angles[c];
    /* with the axes: the first step's */
    geo(sk, angles, GEO_AXES | GEO_SPHERES, fingers, &gm, o);
    int gm_axes = 1; /* gm is of angles, with the axes */
    best = shg_geo_clearances(&gm, margin + SEP_NEAR, mask, clear, NULL);
    /* rows: r' z >= b, r a pair's gradient (free channels) or +-e_c */
    double A[SEP_MAXROWS][SHG_NCHAN];
    double feas[SHG_NCHAN], feas_clear = -INFINITY;
    double b[SEP_MAXROWS], lam[SEP_MAXROWS], G[SEP_MAXROWS][SEP_MAXROWS], h[SEP_MAXROWS];
    int restore = 0;
    int iters = o->max_steps > 0 ? o->max_steps : SEP_ITERS;
    for (int it = 0; it < iters; it++) {
        int nr = 0;
        double centre[SHG_NCHAN]; /* the QP's centre: the pose asked for, or here */
        memcpy(centre, restore ? angles : v, sizeof centre);
        if (!gm_axes)
            geo(sk, angles, GEO_AXES | GEO_SPHERES, fingers, &gm, o);
        for (int p = 0; p < SHG_NPAIRS && nr < SEP_MAXROWS - 2 * SHG_NCHAN / 3; p++) {
            if (clear[p] >= margin + SEP_NEAR)
                continue;
            double g[SHG_NCHAN];
            double cl = shg_geo_grad(&gm, p, g);
            double az = 0;
            for (int c = 0; c < SHG_NCHAN; c++) {
                A[nr][c] = wi[c] > 0 ? g[c] : 0;
                az += A[nr][c] * angles[c];
            }
            b[nr] = margin + 1e-4 - cl + az;
            nr++;
        }
        /* the limits of channels at or near them */
        for (int c = 0; c < SHG_NCHAN && nr < SEP_MAXROWS; c++) {
            if (wi[c] == 0)
                continue;
            int low = angles[c] < lo[c] + 0.5, high = angles[c] > hi[c] - 0.5;
            if (!low && !high)
                continue;
            memset(A[nr], 0, sizeof A[nr]);
            A[nr][c] = low ? 1 : -1;
            b[nr] = low ? lo[c] : -hi[c];
            nr++;
        }
        /* dual: z = v + Wi A' lam, lam >= 0 maximising lam'(b - A v) - lam' G lam / 2 */
        for (int i = 0; i < nr; i++) {
            double av = 0;
            for (int c = 0; c < SHG_NCHAN; c++)
                av += A[i][c] * centre[c];
            h[i] = b[i] - av;
            lam[i] = 0;
            for (int j = 0; j <= i; j++) {
                double s = 0;
                for (int c = 0; c < SHG_NCHAN; c++)
                    s += A[i][c] * wi[c] * A[j][c];
                G[i][j] = G[j][i] = s;
            }
        }
        shg_nnqp(nr, G, h, lam);
        if (o->work) /* measured: about what its rows cost (docs/hand-volume.md) */
            *o->work += nr * nr / SEP_QP_WORK;
        /* the step toward the QP's solution, at most SEP_STEP degrees per
         * channel, then halved until the merit falls (the linearisation
         * overshoots when segments are deep inside each other) */
        double z[SHG_NCHAN], dmax = 0;
        for (int c = 0; c < SHG_NCHAN; c++) {
            z[c] = centre[c];
            for (int i = 0; i < nr; i++)
                z[c] += wi[c] * A[i][c] * lam[i];
            z[c] = z[c] < lo[c] ? lo[c] : z[c] > hi[c] ? hi[c] : z[c];
            if (wi[c] == 0)
                z[c] = angles[c];
            dmax = fmax(dmax, fabs(z[c] - angles[c]));
        }
        if (dmax < 1e-4 && best >= margin - 1e-6)
            break; /* feasible and the QP does not move it: converged */
        double alpha = dmax > SEP_STEP ? SEP_STEP / dmax : 1.0;
        if (o->max_steps == 1) { /* one linearised step, taken whole */
            for (int c = 0; c < SHG_NCHAN; c++)
                angles[c] += alpha * (z[c] - angles[c]);
            geo(sk, angles, GEO_SPHERES, fingers, &gm, o);
            double c = shg_geo_clearances(&gm, margin + SEP_NEAR, mask, clear, NULL);
            memo_store(memo, angles, clear);
            return c;
        }
        /* (clear is of angles: gm's) */
        double phi0 = merit_of(clear, angles, v, wi, margin), trial[SHG_NCHAN];
        int descended = restore;
        for (int half = 0; half < 12 && !restore; half++, alpha *= 0.5) {
            for (int c = 0; c < SHG_NCHAN; c++)
                trial[c] = angles[c] + alpha * (z[c] - angles[c]);
            if (merit(sk, trial, v, wi, margin, fingers, mask, o) <= phi0 + 1e-12 * fabs(phi0)) {
                descended = 1;
                break;
            }
        }
        if (restore)
            for (int c = 0; c < SHG_NCHAN; c++)
                trial[c] = angles[c] + alpha * (z[c] - angles[c]);
        /* no descent (a corner of the merit): the next step is a
         * restoration step, the nearest point to the current pose that
         * satisfies the linearised constraints, taken as it is */
        restore = !descended;
        memcpy(angles, trial, sizeof trial);
        geo(sk, angles, GEO_SPHERES, fingers, &gm, o);
        gm_axes = 0;
        best = shg_geo_clearances(&gm, margin + SEP_NEAR, mask, clear, NULL);
        if (best >= margin - 1e-6) {
            memcpy(feas, angles, sizeof feas);
            feas_clear = best;
            if (alpha * dmax < 1e-4)
                break; /* feasible and no longer moving: the nearest pose */
        }
    }
    if (best < margin - 1e-6 && feas_clear >= margin - 1e-6) {
        memcpy(angles, feas, sizeof feas); /* the last feasible iterate */
        best = feas_clear;
    }
    if (worst_out && best < margin - 1e-6)
        shg_geo_clearances(&gm, margin + SEP_NEAR, mask, clear, worst_out);
    return best;
}
