/* test_hand.c - channel table, limits and forward kinematics against
 * positions worked out by hand. */
#include "check.h"
#include "cpu.h"
#include "hand.h"
#include "hand_separate.h"
#include "hand_volume.h"
#include "rng.h"
#include "sim.h"

static void test_channel_table(void)
{
    CHECK(shg_channel_name(45) == NULL && shg_channel_name(-1) == NULL, "out of range");
    CHECK(!strcmp(shg_channel_name(0), "thumb_cmc_z"), "first channel");
    CHECK(!strcmp(shg_channel_name(22), "middle_pip_x"), "middle_pip_x is 22");
    CHECK(!strcmp(shg_channel_name(44), "little_dip_y"), "last channel");
    for (int c = 0; c < SHG_NCHAN; c++) {
        CHECK(shg_channel_find(shg_channel_name(c)) == c, "find(%d)", c);
        char expect[64];
        static const char axes[3] = {'z', 'x', 'y'};
        snprintf(expect, sizeof expect, "%s_%s_%c", shg_finger_name(c / 9),
                 strchr(shg_joint_name(c / 3), '_') + 1, axes[c % 3]);
        CHECK(!strcmp(expect, shg_channel_name(c)), "channel %d named %s, expected %s", c,
              shg_channel_name(c), expect);
        CHECK(shg_channel_finger(c) == c / 9, "finger of %d", c);
    }
    CHECK(shg_channel_find("index_pip_w") == -1, "unknown name");
}

static void test_limits(void)
{
    for (int c = 0; c < SHG_NCHAN; c++) {
        double lo, hi;
        shg_channel_limits(c, &lo, &hi);
        CHECK(lo < 0 && hi > 0, "channel %s range [%g, %g] must contain 0", shg_channel_name(c),
              lo, hi);
        if (c % 3 == SHG_AXIS_X && c >= 9)
            CHECK(hi >= 90, "finger flexion of %s must reach 90 degrees", shg_channel_name(c));
    }
}

static void test_rotation_order(void)
{
    /* shg_rot_zxy must equal Rz * Rx * Ry built from single-axis matrices */
    double z = 31, x = -47, y = 12;
    double rz[9], rx[9], ry[9], m[9];
    shg_rot_zxy(z, 0, 0, rz);
    shg_rot_zxy(0, x, 0, rx);
    shg_rot_zxy(0, 0, y, ry);
    shg_rot_zxy(z, x, y, m);
    double t[9], u[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            t[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                t[3 * i + j] += rz[3 * i + k] * rx[3 * k + j];
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            u[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                u[3 * i + j] += t[3 * i + k] * ry[3 * k + j];
        }
    for (int i = 0; i < 9; i++)
        CHECK_NEAR(m[i], u[i], 1e-12);
    /* single axes by hand: Rx(90) takes +Y to +Z, Rz(90) takes +Y to -X */
    shg_rot_zxy(0, 90, 0, m);
    CHECK_NEAR(m[1], 0, 1e-12);
    CHECK_NEAR(m[4], 0, 1e-12);
    CHECK_NEAR(m[7], 1, 1e-12);
    shg_rot_zxy(90, 0, 0, m);
    CHECK_NEAR(m[1], -1, 1e-12);
    CHECK_NEAR(m[4], 0, 1e-12);
}

/* The FK's sin and cos of degrees against long double on 3 10^6 angles in
 * the joints' range and beyond (and the quadrant edges); libm's own
 * sin(deg * pi / 180) is measured beside it for the record. */
static void test_sincos_deg(void)
{
    shg_rng r;
    shg_rng_seed(&r, 77);
    const long double kd = 3.14159265358979323846264338327950288L / 180;
    double worst = 0, worst_libm = 0, worst_at = 0;
    long n = 3000000;
    for (long i = 0; i < n + 4000; i++) {
        double deg;
        if (i < n)
            deg = i % 2 ? 720 * (2 * shg_rng_uniform(&r) - 1) : 180 * (2 * shg_rng_uniform(&r) - 1);
        else { /* multiples of 45 and their neighbours, +-0 */
            long j = i - n;
            deg = 45.0 * (double)(j / 4 - 500);
            deg = j % 4 == 1 ? nextafter(deg, INFINITY) : j % 4 == 2 ? nextafter(deg, -INFINITY)
                  : j % 4 == 3 ? -deg : deg;
        }
        double s, c;
        shg_sincos_deg(deg, &s, &c);
        long double rs = sinl(deg * kd), rc = cosl(deg * kd);
        double e = (double)fmaxl(fabsl(s - rs), fabsl(c - rc));
        double el = (double)fmaxl(fabsl(sin(deg * (M_PI / 180)) - rs), fabsl(cos(deg * (M_PI / 180)) - rc));
        if (e > worst)
            worst = e, worst_at = deg;
        worst_libm = el > worst_libm ? el : worst_libm;
    }
    CHECK(worst <= 3e-16, "worst error %.3g at %.17g deg", worst, worst_at);
    printf("     sin/cos of degrees: worst %.2g (libm's sin(deg pi/180): %.2g)\n", worst, worst_libm);
    double s, c;
    shg_sincos_deg(90, &s, &c);
    CHECK(s == 1 && c == 0, "90 deg: %g %g", s, c);
    shg_sincos_deg(-180, &s, &c);
    CHECK(s == 0 && c == -1, "-180 deg: %g %g", s, c);
    shg_sincos_deg(NAN, &s, &c);
    CHECK(isnan(s) && isnan(c), "NaN in, NaN out");
    shg_sincos_deg(1e300, &s, &c);
    CHECK(fabs(s) <= 1 && fabs(c) <= 1, "huge: %g %g", s, c);
}

static void test_fk_rest(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    double a[SHG_NCHAN] = {0}, pos[SHG_NPOINTS][3];
    shg_fk(sk, a, pos, NULL);
    CHECK_NEAR(pos[0][0], 0, 0);
    /* index: MCP (23,88,0) + (2,42,0) + (1,25,0) + tip (1,21,0) */
    int tip = shg_point_of_tip(SHG_INDEX);
    CHECK_NEAR(pos[tip][0], 27, 1e-12);
    CHECK_NEAR(pos[tip][1], 176, 1e-12);
    CHECK_NEAR(pos[tip][2], 0, 1e-12);
    /* middle finger length: wrist to tip 92 + 46 + 28 + 22 = 188 mm */
    tip = shg_point_of_tip(SHG_MIDDLE);
    CHECK_NEAR(pos[tip][1], 188, 1e-12);
    /* parents */
    CHECK(shg_point_parent(0) == -1, "wrist has no parent");
    CHECK(shg_point_parent(shg_point_of_joint(3)) == 0, "index MCP hangs off the wrist");
    CHECK(shg_point_parent(shg_point_of_tip(SHG_INDEX)) == shg_point_of_joint(5), "index tip");
}

static void test_fk_flexion_by_hand(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    double a[SHG_NCHAN] = {0}, pos[SHG_NPOINTS][3];
    /* index MCP flexed 90 degrees: the finger points along +Z (palm side) */
    a[shg_channel_find("index_mcp_x")] = 90;
    shg_fk(sk, a, pos, NULL);
    int pip = shg_point_of_joint(4), dip = shg_point_of_joint(5), tip = shg_point_of_tip(1);
    CHECK_NEAR(pos[pip][0], 25, 1e-9);
    CHECK_NEAR(pos[pip][1], 88, 1e-9);
    CHECK_NEAR(pos[pip][2], 42, 1e-9);
    CHECK_NEAR(pos[tip][0], 27, 1e-9);
    CHECK_NEAR(pos[tip][1], 88, 1e-9);
    CHECK_NEAR(pos[tip][2], 88, 1e-9);
    /* and the PIP another 90: the distal bones point back toward the wrist */
    a[shg_channel_find("index_pip_x")] = 90;
    shg_fk(sk, a, pos, NULL);
    CHECK_NEAR(pos[dip][0], 26, 1e-9);
    CHECK_NEAR(pos[dip][1], 63, 1e-9);
    CHECK_NEAR(pos[dip][2], 42, 1e-9);
    CHECK_NEAR(pos[tip][1], 42, 1e-9);
    CHECK_NEAR(pos[tip][2], 42, 1e-9);
    /* middle MCP abducted 90 degrees about Z: the finger points along -X */
    double b[SHG_NCHAN] = {0};
    b[shg_channel_find("middle_mcp_z")] = 90;
    shg_fk(sk, b, pos, NULL);
    int mpip = shg_point_of_joint(7);
    CHECK_NEAR(pos[mpip][0], 5 - 46, 1e-9);
    CHECK_NEAR(pos[mpip][1], 92, 1e-9);
    /* twist (Y) at the ring MCP turns the finger about the +Y axis through the
     * MCP: y is kept, the x offsets (-1, -1, -1 mm) rotate into z */
    double c[SHG_NCHAN] = {0};
    c[shg_channel_find("ring_mcp_y")] = 90;
    shg_fk(sk, c, pos, NULL);
    int rtip = shg_point_of_tip(SHG_RING);
    CHECK_NEAR(pos[rtip][0], -13, 1e-9);
    CHECK_NEAR(pos[rtip][1], 86 + 43 + 27 + 21, 1e-9);
    CHECK_NEAR(pos[rtip][2], 3, 1e-9); /* Ry(90) maps (-3, ., 0) to (0, ., 3) */
    /* bone lengths are preserved under any rotation */
    double d[SHG_NCHAN];
    for (int i = 0; i < SHG_NCHAN; i++)
        d[i] = 17.0 * ((i * 7) % 11) - 60;
    shg_fk(sk, d, pos, NULL);
    for (int p = 1; p < SHG_NPOINTS; p++) {
        int q = shg_point_parent(p);
        const double *off = (p - 1) % 4 == 3 ? sk->tip_offset[(p - 1) / 4]
                                             : sk->joint_offset[3 * ((p - 1) / 4) + (p - 1) % 4];
        double l0 = sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]);
        double dx = pos[p][0] - pos[q][0], dy = pos[p][1] - pos[q][1], dz = pos[p][2] - pos[q][2];
        CHECK_NEAR(sqrt(dx * dx + dy * dy + dz * dz), l0, 1e-9);
    }
}

/* ---- the hand's volume -------------------------------------------------- */

static shg_capsule cap(double ax, double ay, double az, double bx, double by, double bz, double r)
{
    return (shg_capsule){{ax, ay, az}, {bx, by, bz}, r};
}

static void test_capsule_clearance_by_hand(void)
{
    /* parallel axes 20 mm apart, radii 8 and 7: 5 mm of air */
    shg_capsule a = cap(0, 0, 0, 0, 40, 0, 8), b = cap(20, 5, 0, 20, 30, 0, 7);
    double pa[3], pb[3];
    CHECK_NEAR(shg_capsule_clearance(&a, &b, pa, pb), 5.0, 1e-12);
    CHECK_NEAR(pa[0], 0, 1e-12);
    CHECK_NEAR(pb[0], 20, 1e-12);
    /* crossing at right angles, 10 mm apart in z: 10 - 4 - 3 */
    a = cap(-10, 0, 0, 10, 0, 0, 4), b = cap(0, -10, 10, 0, 10, 10, 3);
    CHECK_NEAR(shg_capsule_clearance(&a, &b, pa, pb), 3.0, 1e-12);
    CHECK_NEAR(pa[0], 0, 1e-12);
    CHECK_NEAR(pb[1], 0, 1e-12);
    /* end to end: (10,0,0) to (15,3,0), sqrt(34) */
    a = cap(0, 0, 0, 10, 0, 0, 1), b = cap(15, 3, 0, 15, 10, 0, 1);
    CHECK_NEAR(shg_capsule_clearance(&a, &b, NULL, NULL), sqrt(34.0) - 2, 1e-12);
    /* one axis through the other: penetration by both radii */
    a = cap(0, 0, 0, 0, 40, 0, 8), b = cap(-20, 20, 0, 20, 20, 0, 7);
    CHECK_NEAR(shg_capsule_clearance(&a, &b, NULL, NULL), -15.0, 1e-12);
    /* a point capsule (a sphere) against a segment's middle */
    a = cap(3, 4, 0, 3, 4, 0, 1), b = cap(0, -50, 0, 0, 50, 0, 1);
    CHECK_NEAR(shg_capsule_clearance(&a, &b, NULL, NULL), 1.0, 1e-12);
}

static void test_palm_clearance_by_hand(void)
{
    const double(*xy)[2];
    int n = shg_palm_polygon(&xy);
    CHECK(n >= 3, "palm polygon has %d corners", n);
    for (int i = 0; i < n; i++) { /* convex, counter-clockwise */
        const double *a = xy[i], *b = xy[(i + 1) % n], *c = xy[(i + 2) % n];
        double cr = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        CHECK(cr > 0, "palm corner %d turns left (%g)", (i + 1) % n, cr);
    }
    double R = shg_segment_radius(SHG_SEG_PALM);
    CHECK(R > 5 && R < 20, "palm half thickness %g mm", R);
    /* 30 mm above the palm's middle, lying flat */
    shg_capsule a = cap(-5, 50, 30, 5, 50, 30, 6);
    double pa[3], pb[3];
    CHECK_NEAR(shg_palm_clearance(&a, pa, pb), 30 - 6 - R, 1e-12);
    CHECK_NEAR(pb[2], 0, 1e-12);
    /* beyond the corner (5, 90): 20 mm from it */
    a = cap(5, 110, 0, 5, 110, 0, 6);
    CHECK_NEAR(shg_palm_clearance(&a, pa, pb), 20 - 6 - R, 1e-12);
    CHECK_NEAR(pb[0], 5, 1e-12);
    CHECK_NEAR(pb[1], 90, 1e-12);
    /* through the palm: minus the way out for its nearer end (12 mm) */
    a = cap(0, 50, -12, 0, 50, 20, 6);
    CHECK_NEAR(shg_palm_clearance(&a, pa, pb), -12 - 6 - R, 1e-12);
    CHECK_NEAR(pa[2], -12, 1e-12);
    CHECK_NEAR(pb[2], 0, 1e-12);
    /* tilted, over the palm: its lower end */
    a = cap(-5, 40, 10, 5, 60, 30, 6);
    CHECK_NEAR(shg_palm_clearance(&a, pa, pb), 10 - 6 - R, 1e-12);
    CHECK_NEAR(pa[1], 40, 1e-12);
    /* against sampled points: random segments on one side of the plane,
     * over, beside and beyond the polygon */
    shg_rng r;
    shg_rng_seed(&r, 5);
    double worst = 0;
    for (int k = 0; k < 3000; k++) {
        double e[2][3];
        double side = k % 2 ? 1 : -1;
        for (int m = 0; m < 2; m++) {
            e[m][0] = -60 + 110 * shg_rng_uniform(&r);
            e[m][1] = -30 + 150 * shg_rng_uniform(&r);
            e[m][2] = side * (0.5 + 40 * shg_rng_uniform(&r));
        }
        a = cap(e[0][0], e[0][1], e[0][2], e[1][0], e[1][1], e[1][2], 6);
        double got = shg_palm_clearance(&a, pa, pb) + 6 + R, brute = INFINITY;
        for (int i = 0; i <= 2000; i++) {
            double u = i / 2000.0, q[3];
            for (int c = 0; c < 3; c++)
                q[c] = e[0][c] + u * (e[1][c] - e[0][c]);
            int in = 1;
            double d2 = INFINITY;
            for (int j = 0; j < n; j++) {
                const double *p0 = xy[j], *p1 = xy[(j + 1) % n];
                double dx = p1[0] - p0[0], dy = p1[1] - p0[1];
                if (dx * (q[1] - p0[1]) - dy * (q[0] - p0[0]) < 0)
                    in = 0;
                double t = ((q[0] - p0[0]) * dx + (q[1] - p0[1]) * dy) / (dx * dx + dy * dy);
                t = t < 0 ? 0 : t > 1 ? 1 : t;
                double ex = p0[0] + t * dx - q[0], ey = p0[1] + t * dy - q[1];
                d2 = fmin(d2, ex * ex + ey * ey);
            }
            brute = fmin(brute, in ? fabs(q[2]) : sqrt(d2 + q[2] * q[2]));
        }
        double len = sqrt(pow(e[1][0] - e[0][0], 2) + pow(e[1][1] - e[0][1], 2) +
                          pow(e[1][2] - e[0][2], 2));
        CHECK(got <= brute + 1e-9 && brute - got <= len / 2000 + 1e-9,
              "segment %d: %.6f mm, sampled %.6f", k, got, brute);
        worst = fmax(worst, brute - got);
    }
    printf("     palm distance vs 2001 samples on 3000 segments: within %.2g mm\n", worst);
}

static void test_poses_without_penetration(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    double rest[SHG_NCHAN] = {0};
    CHECK(shg_hand_clearances(sk, rest, 1e9, NULL, NULL) > 0, "the rest pose");
    static const char *const labels[] = {"g", "c", "p", "1", "3", "4"};
    for (int i = 0; i < 6; i++) {
        double pose[SHG_NCHAN];
        shg_sim_base_pose(labels[i], pose);
        int w;
        double c = shg_hand_clearances(sk, pose, 1e9, NULL, &w);
        CHECK(c >= 0, "pose %s: %s inside %s by %.2f mm", labels[i],
              shg_segment_name(shg_contact_pairs()[w].a), shg_segment_name(shg_contact_pairs()[w].b),
              -c);
    }
    /* the fist of the earlier simulator (thumb CMC 45,-15,10, MCP x 30,
     * IP x 50): its thumb lay inside the middle finger (issue 13) */
    double old[SHG_NCHAN];
    shg_sim_base_pose("g", old);
    static const double thumb_then[9] = {45, -15, 10, 0, 30, 0, 0, 50, 0};
    memcpy(old, thumb_then, sizeof thumb_then);
    CHECK(shg_hand_clearances(sk, old, 1e9, NULL, NULL) < -10, "the old fist penetrates");
}

static void random_pose(shg_rng *r, double *x)
{
    for (int c = 0; c < SHG_NCHAN; c++) {
        double lo, hi;
        shg_channel_limits(c, &lo, &hi);
        x[c] = lo + (hi - lo) * shg_rng_uniform(r);
    }
}

static void test_clearance_gradient(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    shg_rng r;
    shg_rng_seed(&r, 5);
    int checked = 0;
    double worst = 0;
    for (int k = 0; k < 300; k++) {
        double x[SHG_NCHAN], clear[SHG_NPAIRS];
        random_pose(&r, x);
        shg_hand_clearances(sk, x, 1e9, clear, NULL);
        for (int p = 0; p < SHG_NPAIRS; p++) {
            if (clear[p] > 20 || clear[p] < -5)
                continue;
            double g[SHG_NCHAN];
            double c0 = shg_pair_clearance_grad(sk, x, p, g);
            CHECK_NEAR(c0, clear[p], 1e-12);
            for (int c = 0; c < SHG_NCHAN; c++) {
                const double h = 1e-5;
                double xp[SHG_NCHAN], xm[SHG_NCHAN], cp[SHG_NPAIRS], cm[SHG_NPAIRS];
                memcpy(xp, x, sizeof xp);
                memcpy(xm, x, sizeof xm);
                xp[c] += h, xm[c] -= h;
                shg_hand_clearances(sk, xp, 1e9, cp, NULL);
                shg_hand_clearances(sk, xm, 1e9, cm, NULL);
                double fd = (cp[p] - cm[p]) / (2 * h);
                /* where the closest points jump (a kink) the difference
                 * quotient is not a derivative: skip those */
                if (fabs((cp[p] - c0) / h - (c0 - cm[p]) / h) > 1e-3)
                    continue;
                double e = fabs(fd - g[c]) / (1e-3 + fabs(fd));
                if (e > worst)
                    worst = e;
                checked++;
            }
        }
    }
    CHECK(checked > 5000, "%d derivatives checked", checked);
    CHECK(worst < 1e-4, "analytic vs central differences: worst relative error %.2g", worst);
}

/* the pose on the segment from v to feasible f nearest to v with every
 * clearance >= margin (bisection) */
static double line_bound(const shg_skeleton *sk, const double *v, const double *f, double margin)
{
    double lo = 0, hi = 1; /* v + hi (f - v) is feasible */
    for (int i = 0; i < 50; i++) {
        double mid = 0.5 * (lo + hi), x[SHG_NCHAN];
        for (int c = 0; c < SHG_NCHAN; c++)
            x[c] = v[c] + mid * (f[c] - v[c]);
        if (shg_hand_clearances(sk, x, 1e9, NULL, NULL) >= margin)
            hi = mid;
        else
            lo = mid;
    }
    double d = 0;
    for (int c = 0; c < SHG_NCHAN; c++)
        d += (hi * (f[c] - v[c])) * (hi * (f[c] - v[c]));
    return sqrt(d);
}

static void test_separate(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    double rest[SHG_NCHAN] = {0};
    /* a feasible pose comes back as it is */
    double x[SHG_NCHAN];
    shg_sim_base_pose("p", x);
    double x0[SHG_NCHAN];
    memcpy(x0, x, sizeof x);
    CHECK(shg_hand_separate(sk, x, 0.02, NULL) >= 0.02 && !memcmp(x, x0, sizeof x),
          "feasible pose unchanged");
    /* the old fist, and random poses: feasible after, within the limits,
     * no farther than the nearest feasible pose on the line to the rest
     * pose, and frozen channels untouched */
    shg_rng r;
    shg_rng_seed(&r, 9);
    int tried = 0;
    for (int k = 0; k < 400 && tried < 60; k++) {
        double v[SHG_NCHAN];
        random_pose(&r, v);
        for (int c = 9; c < SHG_NCHAN; c++) /* fingers nearer their middle range */
            v[c] *= 0.6;
        if (shg_hand_clearances(sk, v, 1e9, NULL, NULL) >= 0)
            continue;
        tried++;
        memcpy(x, v, sizeof x);
        unsigned char fr[SHG_NCHAN];
        for (int c = 0; c < SHG_NCHAN; c++)
            fr[c] = c != 10; /* index MCP flexion held */
        shg_separate_opts so = {NULL, fr, NULL, NULL, 0, NULL, NULL};
        double got = shg_hand_separate(sk, x, 0.02, &so);
        CHECK(got >= 0.02 - 1e-6, "pose %d: clearance %.4f after", k, got);
        CHECK(x[10] == v[10], "held channel moved");
        int inside = 1;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double lo, hi;
            shg_channel_limits(c, &lo, &hi);
            inside &= x[c] >= lo && x[c] <= hi;
        }
        CHECK(inside, "pose %d inside the limits", k);
        double d = 0;
        for (int c = 0; c < SHG_NCHAN; c++)
            d += (x[c] - v[c]) * (x[c] - v[c]);
        double f[SHG_NCHAN];
        memcpy(f, rest, sizeof f);
        f[10] = v[10];
        if (shg_hand_clearances(sk, f, 1e9, NULL, NULL) >= 0.02) {
            double lb = line_bound(sk, v, f, 0.02);
            CHECK(sqrt(d) <= lb + 1e-6, "pose %d: moved %.3f deg, the line to rest needs %.3f", k,
                  sqrt(d), lb);
        }
    }
    CHECK(tried >= 30, "%d penetrating poses tried", tried);
}

static void test_separate_memo(void)
{
    /* the z-steps' memo changes nothing but the work: a random walk of
     * poses about the fist (valid and penetrating ones), each one linearised
     * step from the last answer, with the memo and without; the same
     * angles, and the same value unless the memo proved the pose valid
     * (then a lower bound, at least the margin) */
    const shg_skeleton *sk = shg_skeleton_default();
    double a[SHG_NCHAN], clear[SHG_NPAIRS], reach[SHG_NSEGS][3];
    shg_sim_base_pose("g", a);
    shg_hand_clearances(sk, a, 6.0, clear, NULL);
    unsigned char mask[SHG_NPAIRS];
    for (int p = 0; p < SHG_NPAIRS; p++)
        mask[p] = clear[p] < 6.0;
    shg_hand_reach(sk, reach);
    shg_separate_memo memo = {.reach = (const double(*)[3])reach, .valid = 0};
    shg_rng r;
    shg_rng_seed(&r, 29);
    /* linearised far from the walk (12 degrees): a valid pose that is
     * not returned as it is would move */
    double v[SHG_NCHAN], z[SHG_NCHAN];
    memcpy(v, a, sizeof v);
    memcpy(z, a, sizeof z);
    z[1] += 12;
    int same = 1, proved = 0, invalid = 0, off = 0;
    double dir[9];
    for (int c = 0; c < 9; c++)
        dir[c] = 2 * shg_rng_uniform(&r) - 1;
    for (int k = 0; k < 600; k++) {
        /* the thumb swings in and out of the fingers along dir, in steps
         * of 0.03-0.6 degrees, with a little noise */
        double s = (k % 120 < 60 ? 4.0 : 1.0) * sin(2 * M_PI * k / (k % 120 < 60 ? 40.0 : 7.0));
        for (int c = 0; c < 9; c++)
            v[c] = a[c] + s * dir[c] + 0.01 * (2 * shg_rng_uniform(&r) - 1);
        double v1[SHG_NCHAN], v2[SHG_NCHAN];
        memcpy(v1, v, sizeof v1);
        memcpy(v2, v, sizeof v2);
        shg_separate_opts with = {NULL, NULL, z, mask, 1, &memo, NULL};
        shg_separate_opts without = {NULL, NULL, z, mask, 1, NULL, NULL};
        double r1 = shg_hand_separate(sk, v1, 0.02, &with);
        double r2 = shg_hand_separate(sk, v2, 0.02, &without);
        if (memcmp(v1, v2, sizeof v1))
            same = 0;
        if (r1 != r2) {
            proved++;
            if (!(r1 >= 0.02 && r1 <= r2 + 1e-12))
                off++;
        }
        double cv[SHG_NPAIRS], mv = INFINITY;
        shg_hand_clearances(sk, v, 1e9, cv, NULL);
        for (int p = 0; p < SHG_NPAIRS; p++)
            if (mask[p])
                mv = fmin(mv, cv[p]);
        invalid += mv < 0.02; /* v itself */
    }
    printf("     memo: %d of 600 proved valid without a measure, %d invalid\n", proved, invalid);
    CHECK(same, "the memo changed an answer");
    CHECK(off == 0, "%d answers whose value is not a lower bound at least the margin", off);
    CHECK(proved > 50 && invalid > 20, "the memo proved %d poses valid, %d were not", proved,
          invalid);
}

static void test_pair_classes(void)
{
    /* the classes are the runs of the pair table, each pair's movers its
     * segments' fingers, one class per pair of movers */
    const shg_pair_class *cl = shg_pair_classes();
    const shg_seg_pair *pr = shg_contact_pairs();
    int next = 0;
    for (int k = 0; k < SHG_NCLASSES; k++) {
        CHECK(cl[k].first == next && cl[k].end > cl[k].first, "class %d: pairs %d..%d after %d", k,
              cl[k].first, cl[k].end, next);
        next = cl[k].end;
        for (int p = cl[k].first; p < cl[k].end && p < SHG_NPAIRS; p++) {
            int a = pr[p].a / 3, b = pr[p].b == SHG_SEG_PALM ? SHG_NFINGERS : pr[p].b / 3;
            CHECK(a == cl[k].a && b == cl[k].b, "pair %d (%s, %s) in class %d of movers %d, %d", p,
                  shg_segment_name(pr[p].a), shg_segment_name(pr[p].b), k, cl[k].a, cl[k].b);
        }
        for (int j = 0; j < k; j++) /* one class per pair of movers */
            CHECK(cl[j].a != cl[k].a || cl[j].b != cl[k].b, "classes %d and %d: movers %d, %d", j,
                  k, cl[k].a, cl[k].b);
    }
    CHECK(next == SHG_NPAIRS, "the classes end at pair %d", next);
    /* the clearances of some classes: the smallest of theirs among all,
     * exactly (skip 1e9), or on the same side of 0 (skip 0) */
    const shg_skeleton *sk = shg_skeleton_default();
    shg_rng r;
    shg_rng_seed(&r, 17);
    int neg = 0;
    for (int i = 0; i < 400; i++) {
        double a[SHG_NCHAN], clear[SHG_NPAIRS];
        for (int c = 0; c < SHG_NCHAN; c++) {
            double lo, hi;
            shg_channel_limits(c, &lo, &hi);
            a[c] = lo + (hi - lo) * shg_rng_uniform(&r);
        }
        shg_hand_clearances(sk, a, 1e9, clear, NULL);
        unsigned mask = (unsigned)(shg_rng_u64(&r) & ((1u << SHG_NCLASSES) - 1));
        double want = INFINITY;
        for (int k = 0; k < SHG_NCLASSES; k++)
            if (mask >> k & 1)
                for (int p = cl[k].first; p < cl[k].end; p++)
                    want = fmin(want, clear[p]);
        double got = shg_hand_clearances_in(sk, a, 1e9, mask);
        CHECK(got == want, "pose %d classes %#x: %.9f, want %.9f", i, mask, got, want);
        double quick = shg_hand_clearances_in(sk, a, 0.0, mask);
        CHECK((quick < 0) == (want < 0) && quick <= want + 1e-12 && (want > 0 || quick == want),
              "pose %d classes %#x, skip 0: %.9f, want %.9f", i, mask, quick, want);
        neg += want < 0;
    }
    CHECK(neg > 40 && neg < 360, "%d of 400 random poses penetrate in the chosen classes", neg);
    CHECK(shg_hand_clearances_in(sk, (double[SHG_NCHAN]){0}, 0.0, 0) == INFINITY, "no class");
}

static void test_scan_bound(void)
{
    /* the scan's bound never misses a penetration and is exact where it
     * reports one: a random smooth trajectory through contact */
    const shg_skeleton *sk = shg_skeleton_default();
    shg_rng r;
    shg_rng_seed(&r, 11);
    double a[SHG_NCHAN], b[SHG_NCHAN];
    shg_sim_base_pose("p", a);
    static const double old_thumb[9] = {45, -15, 10, 0, 30, 0, 0, 50, 0};
    shg_sim_base_pose("g", b);
    memcpy(b, old_thumb, sizeof old_thumb);
    shg_clear_scan sc;
    shg_clear_scan_reset(&sc);
    int pen = 0, measured_bad = 0;
    for (int t = 0; t <= 400; t++) {
        double u = 0.5 - 0.5 * cos(M_PI * t / 100.0), x[SHG_NCHAN];
        for (int c = 0; c < SHG_NCHAN; c++)
            x[c] = a[c] + u * (b[c] - a[c]) + 0.05 * shg_rng_normal(&r);
        int w;
        double clear[SHG_NPAIRS];
        double exact = shg_hand_clearances(sk, x, 1e9, clear, NULL);
        double got = shg_clear_scan_next(&sc, sk, x, 0.01, &w);
        /* each class's bound likewise, against its own pairs */
        const shg_pair_class *cl = shg_pair_classes();
        for (int k = 0; k < SHG_NCLASSES; k++) {
            double e = INFINITY, bd = shg_clear_scan_class(&sc, k);
            for (int p = cl[k].first; p < cl[k].end; p++)
                e = fmin(e, clear[p]);
            CHECK(bd <= e + 1e-9 && (bd >= 0.01 || fabs(bd - e) < 1e-9),
                  "frame %d class %d: bound %.6f, clearance %.6f", t, k, bd, e);
        }
        if (exact < 0) {
            pen++;
            if (!(got < 0 && fabs(got - exact) < 1e-9))
                measured_bad++;
        }
        CHECK(got <= exact + 1e-9 || got > 0.01, "frame %d: bound %.4f above the clearance %.4f",
              t, got, exact);
    }
    CHECK(pen > 50, "%d penetrating frames on the path", pen);
    CHECK(measured_bad == 0, "%d penetrating frames the scan did not measure exactly", measured_bad);
}

static void test_levers_bound_every_pair(void)
{
    /* shg_hand_levers: a clearance falls by at most the two fingers' sum
     * of lever times angle change, for any change (not only small ones):
     * 2000 random pairs of poses, every checked pair */
    const shg_skeleton *sk = shg_skeleton_default();
    const shg_seg_pair *pr = shg_contact_pairs();
    double lever[SHG_NCHAN], reach[SHG_NSEGS][3];
    shg_hand_levers(sk, lever);
    shg_hand_reach(sk, reach);
    shg_rng r;
    shg_rng_seed(&r, 23);
    /* per finger (the levers) and per segment (shg_hand_reach): bounds, and
     * tight ones (the segments' past 0.5, so one half as large fails) */
    int bad = 0, bad_s = 0;
    double worst = 0, worst_s = 0; /* the largest fall / bound seen */
    for (int k = 0; k < 2000; k++) {
        double a[SHG_NCHAN], b[SHG_NCHAN], ca[SHG_NPAIRS], cb[SHG_NPAIRS];
        double step = k % 2 ? 2.0 : 25.0;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double lo, hi;
            shg_channel_limits(c, &lo, &hi);
            a[c] = lo + (hi - lo) * shg_rng_uniform(&r);
            b[c] = a[c] + step * (2 * shg_rng_uniform(&r) - 1);
        }
        shg_hand_clearances(sk, a, 1e9, ca, NULL);
        shg_hand_clearances(sk, b, 1e9, cb, NULL);
        double moved[SHG_NFINGERS + 1] = {0}, mv[SHG_NSEGS + 1] = {0};
        for (int c = 0; c < SHG_NCHAN; c++)
            moved[c / 9] += lever[c] * fabs(b[c] - a[c]);
        for (int s = 0; s < SHG_NSEGS; s++)
            for (int j = 0; j < 3; j++) {
                const double *x = a + 9 * (s / 3) + 3 * j, *y = b + 9 * (s / 3) + 3 * j;
                mv[s] += reach[s][j] * (fabs(x[0] - y[0]) + fabs(x[1] - y[1]) + fabs(x[2] - y[2]));
            }
        for (int p = 0; p < SHG_NPAIRS; p++) {
            int fa = pr[p].a / 3, fb = pr[p].b == SHG_SEG_PALM ? SHG_NFINGERS : pr[p].b / 3;
            double bound = moved[fa] + moved[fb], bound_s = mv[pr[p].a] + mv[pr[p].b];
            double fall = ca[p] - cb[p];
            bad += fall > bound + 1e-9;
            bad_s += fall > bound_s + 1e-9;
            if (bound > 0 && fall / bound > worst)
                worst = fall / bound;
            if (bound_s > 0 && fall / bound_s > worst_s)
                worst_s = fall / bound_s;
        }
    }
    CHECK(bad == 0, "%d clearance changes beyond the levers' bound", bad);
    CHECK(bad_s == 0, "%d clearance changes beyond the segments' bound", bad_s);
    printf("  largest fall / bound: %.3f per finger, %.3f per segment\n", worst, worst_s);
    CHECK(worst > 0.2, "the bound is never within a factor 5 of a real change (%.3f)", worst);
    CHECK(worst_s > 0.5, "the segments' bound is never within a factor 2 of a real change (%.3f)",
          worst_s);
    for (int f = 0; f < SHG_NFINGERS; f++) /* below the finger's lever, 0 beyond the segment */
        for (int k = 0; k < 3; k++)
            for (int j = 0; j < 3; j++)
                CHECK(j > k ? reach[3 * f + k][j] == 0
                            : reach[3 * f + k][j] <= lever[9 * f + 3 * j] + 1e-12 &&
                                  reach[3 * f + k][j] > 0,
                      "finger %d segment %d joint %d: reach %.4f, lever %.4f", f, k, j,
                      reach[3 * f + k][j], lever[9 * f + 3 * j]);
    /* a fingertip joint moves less than the knuckle of its finger */
    for (int f = 0; f < SHG_NFINGERS; f++)
        CHECK(lever[9 * f + 6] < lever[9 * f + 3] && lever[9 * f + 3] < lever[9 * f],
              "finger %d: levers %.3f %.3f %.3f mm/deg", f, lever[9 * f], lever[9 * f + 3],
              lever[9 * f + 6]);
}

static void test_fk_fingers_at_once(void)
{
    /* every set of two or more fingers (the vector path, four lanes)
     * against each finger alone (one at a time): the same bits, points
     * and rotations, on random poses over +-720 degrees, multiples of 90
     * and their neighbours (the quadrant's edges), -0, and angles past
     * the polynomial's range (2^40, NaN: the scalar path's) */
    shg_rng r;
    shg_rng_seed(&r, 41);
    const shg_skeleton *sk = shg_skeleton_default();
    long differ = 0, sets = 0;
    for (int i = 0; i < 20000; i++) {
        double a[SHG_NCHAN];
        for (int c = 0; c < SHG_NCHAN; c++) {
            int kind = (int)(shg_rng_u64(&r) % 8);
            double q = 90.0 * (double)((long)(shg_rng_u64(&r) % 17) - 8);
            a[c] = kind < 4    ? 720 * (2 * shg_rng_uniform(&r) - 1)
                   : kind == 4 ? q
                   : kind == 5 ? nextafter(q, shg_rng_u64(&r) & 1 ? INFINITY : -INFINITY)
                   : kind == 6 ? -0.0
                               : 90 * (2 * shg_rng_uniform(&r) - 1);
        }
        if (i % 500 == 7)
            a[shg_rng_int(&r, SHG_NCHAN)] = i % 1000 == 7 ? NAN : 0x1p41;
        double one[SHG_NPOINTS][3], onerot[SHG_NJOINTS][9];
        memset(one, 0, sizeof one);
        memset(onerot, 0, sizeof onerot);
        for (int f = 0; f < SHG_NFINGERS; f++)
            shg_fk_fingers(sk, a, 1u << f, one, onerot);
        for (unsigned mask = 1; mask < 1u << SHG_NFINGERS; mask++) {
            if (!(mask & (mask - 1)))
                continue; /* one finger: the path compared against */
            double pos[SHG_NPOINTS][3], rot[SHG_NJOINTS][9];
            memset(pos, 0, sizeof pos);
            memset(rot, 0, sizeof rot);
            shg_fk_fingers(sk, a, mask, pos, rot);
            int bad = 0;
            for (int f = 0; f < SHG_NFINGERS; f++) {
                if (!(mask >> f & 1))
                    continue;
                for (int k = 0; k < 4; k++) /* 3 joints and the tip */
                    bad |= memcmp(pos[1 + 4 * f + k], one[1 + 4 * f + k], sizeof pos[0]) != 0;
                for (int k = 0; k < 3; k++)
                    bad |= memcmp(rot[3 * f + k], onerot[3 * f + k], sizeof rot[0]) != 0;
            }
            differ += bad;
            sets++;
        }
    }
    CHECK(differ == 0, "%ld of %ld finger sets differ from their fingers one at a time", differ,
          sets);
    printf("     %ld finger sets of 20000 poses (%s): %ld differ from one finger at a time\n", sets,
           shg_cpu_avx2() ? "up to four at once, AVX2" : "one at a time: no AVX2 here", differ);
}

CHECK_MAIN("hand", T(test_channel_table), T(test_limits), T(test_rotation_order),
           T(test_sincos_deg), T(test_fk_rest), T(test_fk_fingers_at_once),
           T(test_fk_flexion_by_hand), T(test_capsule_clearance_by_hand),
           T(test_palm_clearance_by_hand), T(test_poses_without_penetration),
           T(test_clearance_gradient), T(test_separate), T(test_separate_memo),
           T(test_pair_classes), T(test_scan_bound), T(test_levers_bound_every_pair))
