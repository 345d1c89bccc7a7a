/* hand.c - channel names, joint limits, the default skeleton and forward kinematics. */
#include "hand.h"

#include <math.h>
#include <string.h>

#include "cpu.h"

static const char *const finger_names[SHG_NFINGERS] = {"thumb", "index", "middle", "ring",
                                                       "little"};

static const char *const joint_names[SHG_NJOINTS] = {
    "thumb_cmc",  "thumb_mcp",  "thumb_ip",  "index_mcp", "index_pip",
    "index_dip",  "middle_mcp", "middle_pip", "middle_dip", "ring_mcp",
    "ring_pip",   "ring_dip",   "little_mcp", "little_pip", "little_dip"};

static const char *const channel_names[SHG_NCHAN] = {
    "thumb_cmc_z",  "thumb_cmc_x",  "thumb_cmc_y",  "thumb_mcp_z",  "thumb_mcp_x",
    "thumb_mcp_y",  "thumb_ip_z",   "thumb_ip_x",   "thumb_ip_y",   "index_mcp_z",
    "index_mcp_x",  "index_mcp_y",  "index_pip_z",  "index_pip_x",  "index_pip_y",
    "index_dip_z",  "index_dip_x",  "index_dip_y",  "middle_mcp_z", "middle_mcp_x",
    "middle_mcp_y", "middle_pip_z", "middle_pip_x", "middle_pip_y", "middle_dip_z",
    "middle_dip_x", "middle_dip_y", "ring_mcp_z",   "ring_mcp_x",   "ring_mcp_y",
    "ring_pip_z",   "ring_pip_x",   "ring_pip_y",   "ring_dip_z",   "ring_dip_x",
    "ring_dip_y",   "little_mcp_z", "little_mcp_x", "little_mcp_y", "little_pip_z",
    "little_pip_x", "little_pip_y", "little_dip_z", "little_dip_x", "little_dip_y"};

/* Ranges per joint kind and axis (Z, X, Y), degrees: active range of
 * motion of an adult hand, slightly widened for glove noise. */
static const double lim_thumb[3][3][2] = {
    {{-40, 60}, {-30, 70}, {-30, 30}}, /* CMC */
    {{-15, 15}, {-15, 75}, {-15, 15}}, /* MCP */
    {{-8, 8}, {-20, 90}, {-8, 8}},     /* IP */
};
static const double lim_finger[3][3][2] = {
    {{-25, 25}, {-30, 100}, {-15, 15}}, /* MCP */
    {{-6, 6}, {-8, 120}, {-6, 6}},      /* PIP */
    {{-6, 6}, {-15, 95}, {-6, 6}},      /* DIP */
};

/* Adult right hand (about 19 cm wrist crease to middle tip), mm. */
static const shg_skeleton default_skeleton = {
    .joint_offset =
        {
            {22, 18, 10}, {20, 35, 8}, {11, 30, 3},  /* thumb CMC, MCP, IP */
            {23, 88, 0},  {2, 42, 0},  {1, 25, 0},   /* index */
            {5, 92, 0},   {0, 46, 0},  {0, 28, 0},   /* middle */
            {-13, 86, 0}, {-1, 43, 0}, {-1, 27, 0},  /* ring */
            {-29, 77, 0}, {-3, 34, 0}, {-2, 20, 0},  /* little */
        },
    .tip_offset = {{7, 24, 2}, {1, 21, 0}, {0, 22, 0}, {-1, 21, 0}, {-2, 18, 0}},
};

const char *shg_channel_name(int c)
{
    return (c >= 0 && c < SHG_NCHAN) ? channel_names[c] : NULL;
}

int shg_channel_find(const char *name)
{
    if (!name)
        return -1;
    for (int c = 0; c < SHG_NCHAN; c++)
        if (strcmp(channel_names[c], name) == 0)
            return c;
    return -1;
}

const char *shg_joint_name(int j)
{
    return (j >= 0 && j < SHG_NJOINTS) ? joint_names[j] : NULL;
}

const char *shg_finger_name(int f)
{
    return (f >= 0 && f < SHG_NFINGERS) ? finger_names[f] : NULL;
}

void shg_channel_limits(int c, double *lo, double *hi)
{
    if (c < 0 || c >= SHG_NCHAN) {
        *lo = *hi = 0;
        return;
    }
    int j = c / 3, axis = c % 3, k = j % 3;
    const double(*t)[3][2] = (j < 3) ? lim_thumb : lim_finger;
    *lo = t[k][axis][0];
    *hi = t[k][axis][1];
}

const shg_skeleton *shg_skeleton_default(void)
{
    return &default_skeleton;
}

int shg_point_parent(int p)
{
    if (p <= 0 || p >= SHG_NPOINTS)
        return -1;
    int k = (p - 1) % 4;
    return k == 0 ? 0 : p - 1;
}

/* sin and cos of deg degrees, without libm's call (its sincos saves and
 * restores the rounding mode on every call: a sixth of the contact check's
 * time went there).  The angle is reduced in degrees, exactly, to r in
 * [-45, 45] and quadrant k; sin and cos of r pi/180 by their Taylor series
 * to the terms in r^15 and r^16 (truncation below 5e-17 at pi/4).  Within
 * 3e-16 of the exact values (tests/test_hand.c checks 3 10^6 angles
 * against long double); past |deg| 2^40 (and for NaN) libm's. */
static inline void sincos_deg(double deg, double *s, double *c)
{
    if (!(fabs(deg) < 0x1p40)) { /* not a joint angle (also NaN): libm's */
        *s = sin(deg * (M_PI / 180.0));
        *c = cos(deg * (M_PI / 180.0));
        return;
    }
    const double shift = 0x1.8p52; /* adding it rounds to an integer */
    double k = (deg * (1.0 / 90.0) + shift) - shift;
    double r = (deg - 90.0 * k) * (M_PI / 180.0), r2 = r * r;
    /* 1/n! with the signs of the series */
    const double s3 = -1.0 / 6, s5 = 1.0 / 120, s7 = -1.0 / 5040, s9 = 1.0 / 362880,
                 s11 = -1.0 / 39916800, s13 = 1.0 / 6227020800.0, s15 = -1.0 / 1307674368000.0;
    const double c2 = -0.5, c4 = 1.0 / 24, c6 = -1.0 / 720, c8 = 1.0 / 40320,
                 c10 = -1.0 / 3628800, c12 = 1.0 / 479001600, c14 = -1.0 / 87178291200.0,
                 c16 = 1.0 / 20922789888000.0;
    double sp = s11 + r2 * (s13 + r2 * s15);
    sp = s3 + r2 * (s5 + r2 * (s7 + r2 * (s9 + r2 * sp)));
    sp = r + r * r2 * sp;
    double cp = c10 + r2 * (c12 + r2 * (c14 + r2 * c16));
    cp = 1.0 + r2 * (c2 + r2 * (c4 + r2 * (c6 + r2 * (c8 + r2 * cp))));
    long q = (long)k & 3;
    double ss = q & 1 ? cp : sp, cc = q & 1 ? sp : cp;
    *s = q & 2 ? -ss : ss;
    *c = (q + 1) & 2 ? -cc : cc;
}

void shg_sincos_deg(double deg, double *s, double *c)
{
    sincos_deg(deg, s, c);
}

/* Rz * Rx * Ry with Rz = [cz -sz 0; sz cz 0; 0 0 1],
 * Rx = [1 0 0; 0 cx -sx; 0 sx cx], Ry = [cy 0 sy; 0 1 0; -sy 0 cy]. */
static inline void rot_zxy(double z, double x, double y, double m[9])
{
    double cz, sz, cx, sx, cy, sy; /* (inlined: the three overlap) */
    sincos_deg(z, &sz, &cz);
    sincos_deg(x, &sx, &cx);
    sincos_deg(y, &sy, &cy);
    m[0] = cz * cy - sz * sx * sy;
    m[1] = -sz * cx;
    m[2] = cz * sy + sz * sx * cy;
    m[3] = sz * cy + cz * sx * sy;
    m[4] = cz * cx;
    m[5] = sz * sy - cz * sx * cy;
    m[6] = -cx * sy;
    m[7] = sx;
    m[8] = cx * cy;
}

void shg_rot_zxy(double z, double x, double y, double m[9])
{
    rot_zxy(z, x, y, m);
}

void shg_mat3_quat(const double m[9], double q[4])
{
    double tr = m[0] + m[4] + m[8];
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        q[3] = 0.25 * s, q[0] = (m[7] - m[5]) / s, q[1] = (m[2] - m[6]) / s, q[2] = (m[3] - m[1]) / s;
    } else if (m[0] > m[4] && m[0] > m[8]) {
        double s = sqrt(1.0 + m[0] - m[4] - m[8]) * 2;
        q[3] = (m[7] - m[5]) / s, q[0] = 0.25 * s, q[1] = (m[1] + m[3]) / s, q[2] = (m[2] + m[6]) / s;
    } else if (m[4] > m[8]) {
        double s = sqrt(1.0 + m[4] - m[0] - m[8]) * 2;
        q[3] = (m[2] - m[6]) / s, q[0] = (m[1] + m[3]) / s, q[1] = 0.25 * s, q[2] = (m[5] + m[7]) / s;
    } else {
        double s = sqrt(1.0 + m[8] - m[0] - m[4]) * 2;
        q[3] = (m[3] - m[1]) / s, q[0] = (m[2] + m[6]) / s, q[1] = (m[5] + m[7]) / s, q[2] = 0.25 * s;
    }
}

void shg_quat_mat(const double q[4], double m[9])
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    m[0] = 1 - 2 * (y * y + z * z), m[1] = 2 * (x * y - w * z), m[2] = 2 * (x * z + w * y);
    m[3] = 2 * (x * y + w * z), m[4] = 1 - 2 * (x * x + z * z), m[5] = 2 * (y * z - w * x);
    m[6] = 2 * (x * z - w * y), m[7] = 2 * (y * z + w * x), m[8] = 1 - 2 * (x * x + y * y);
}

void shg_mat3_zxy(const double m[9], double zxy[3])
{
    const double r2d = 180.0 / M_PI;
    double sx = m[7] > 1 ? 1 : m[7] < -1 ? -1 : m[7];
    double x = asin(sx), cx = cos(x);
    double z, y;
    if (cx > 1e-9) {
        z = atan2(-m[1], m[4]);
        y = atan2(-m[6], m[8]);
    } else { /* x = +-90 degrees: only z + y (or z - y) is defined; put it in z */
        z = atan2(m[3], m[0]);
        y = 0;
    }
    /* the other solution: x' = 180 - x, z' = z + 180, y' = y + 180; keep
     * the one whose twist and spread are smaller (a finger flexed past 90
     * degrees is x > 90, not a half turn about z and y) */
    double x2 = (x >= 0 ? M_PI : -M_PI) - x;
    double z2 = z > 0 ? z - M_PI : z + M_PI, y2 = y > 0 ? y - M_PI : y + M_PI;
    if (fabs(z2) + fabs(y2) < fabs(z) + fabs(y) - 1e-12) {
        x = x2;
        z = z2;
        y = y2;
    }
    zxy[0] = z * r2d;
    zxy[1] = x * r2d;
    zxy[2] = y * r2d;
}

static inline void mat3_mul(const double a[9], const double b[9], double out[9])
{
    double r[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    memcpy(out, r, sizeof r);
}

void shg_mat3_mul(const double a[9], const double b[9], double out[9])
{
    mat3_mul(a, b, out);
}

static inline void mat_vec_add(const double m[9], const double v[3], const double base[3],
                               double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = base[i] + m[3 * i] * v[0] + m[3 * i + 1] * v[1] + m[3 * i + 2] * v[2];
}

void shg_fk(const shg_skeleton *sk, const double angles[SHG_NCHAN], double pos[SHG_NPOINTS][3],
            double rot[SHG_NJOINTS][9])
{
    shg_fk_fingers(sk, angles, (1u << SHG_NFINGERS) - 1, pos, rot);
}

/* One finger's joints and tip, from the wrist (identity, origin). */
static void fk_finger(const shg_skeleton *sk, const double angles[SHG_NCHAN], int f,
                      double pos[SHG_NPOINTS][3], double rot[SHG_NJOINTS][9])
{
    int j = 3 * f, p = shg_point_of_joint(j);
    memcpy(pos[p], sk->joint_offset[j], sizeof pos[p]);
    double r[9];
    rot_zxy(angles[3 * j], angles[3 * j + 1], angles[3 * j + 2], r);
    if (rot)
        memcpy(rot[j], r, sizeof r);
    for (int k = 1; k < 3; k++) {
        j = 3 * f + k;
        int q = shg_point_of_joint(j);
        mat_vec_add(r, sk->joint_offset[j], pos[p], pos[q]);
        double local[9];
        rot_zxy(angles[3 * j], angles[3 * j + 1], angles[3 * j + 2], local);
        mat3_mul(r, local, r);
        if (rot)
            memcpy(rot[j], r, sizeof r);
        p = q;
    }
    mat_vec_add(r, sk->tip_offset[f], pos[p], pos[shg_point_of_tip(f)]);
}

/* shg_fk_fingers for up to four fingers at once, one per lane of AVX2
 * vectors (x86-64, where shg_cpu_avx2()): sincos_deg, rot_zxy, mat_vec_add
 * and mat3_mul with the same operations in the same order per lane, no
 * fused multiply-add, so the same bits as the scalar code (tests/test_hand.c
 * compares them bit for bit).  An angle past sincos_deg's range (or NaN)
 * is left to the scalar code. */
#ifdef SHG_X86_AVX2
#include <immintrin.h>

typedef __m256d v4;

__attribute__((target("avx2"))) static inline void sincos4(v4 deg, v4 *s, v4 *c)
{
    const v4 shift = _mm256_set1_pd(0x1.8p52), sgn = _mm256_set1_pd(-0.0);
#define K(x) _mm256_set1_pd(x)
#define MUL _mm256_mul_pd
#define ADD _mm256_add_pd
    v4 k = _mm256_sub_pd(ADD(MUL(deg, K(1.0 / 90.0)), shift), shift);
    v4 r = MUL(_mm256_sub_pd(deg, MUL(K(90.0), k)), K(M_PI / 180.0)), r2 = MUL(r, r);
    v4 sp = ADD(K(-1.0 / 39916800),
                MUL(r2, ADD(K(1.0 / 6227020800.0), MUL(r2, K(-1.0 / 1307674368000.0)))));
    sp =
        ADD(K(-1.0 / 6),
            MUL(r2, ADD(K(1.0 / 120),
                        MUL(r2, ADD(K(-1.0 / 5040), MUL(r2, ADD(K(1.0 / 362880), MUL(r2, sp))))))));
    sp = ADD(r, MUL(MUL(r, r2), sp));
    v4 cp = ADD(K(-1.0 / 3628800),
                MUL(r2, ADD(K(1.0 / 479001600), MUL(r2, ADD(K(-1.0 / 87178291200.0),
                                                            MUL(r2, K(1.0 / 20922789888000.0)))))));
    cp = ADD(K(1.0),
             MUL(r2, ADD(K(-0.5),
                         MUL(r2, ADD(K(1.0 / 24),
                                     MUL(r2, ADD(K(-1.0 / 720),
                                                 MUL(r2, ADD(K(1.0 / 40320), MUL(r2, cp))))))))));
    /* the quadrant k mod 4 (k an integer, exactly: |k| < 2^53) */
    v4 q = _mm256_sub_pd(k, MUL(K(4.0), _mm256_floor_pd(MUL(k, K(0.25)))));
    v4 odd =
        _mm256_or_pd(_mm256_cmp_pd(q, K(1.0), _CMP_EQ_OQ), _mm256_cmp_pd(q, K(3.0), _CMP_EQ_OQ));
    v4 ss = _mm256_blendv_pd(sp, cp, odd), cc = _mm256_blendv_pd(cp, sp, odd);
    v4 neg_s = _mm256_cmp_pd(q, K(2.0), _CMP_GE_OQ);
    v4 neg_c =
        _mm256_or_pd(_mm256_cmp_pd(q, K(1.0), _CMP_EQ_OQ), _mm256_cmp_pd(q, K(2.0), _CMP_EQ_OQ));
    *s = _mm256_xor_pd(ss, _mm256_and_pd(neg_s, sgn));
    *c = _mm256_xor_pd(cc, _mm256_and_pd(neg_c, sgn));
}

__attribute__((target("avx2"))) static inline void rot4(v4 z, v4 x, v4 y, v4 m[9])
{
    v4 cz, sz, cx, sx, cy, sy;
    const v4 sgn = _mm256_set1_pd(-0.0);
    sincos4(z, &sz, &cz);
    sincos4(x, &sx, &cx);
    sincos4(y, &sy, &cy);
    m[0] = _mm256_sub_pd(MUL(cz, cy), MUL(MUL(sz, sx), sy));
    m[1] = MUL(_mm256_xor_pd(sz, sgn), cx);
    m[2] = ADD(MUL(cz, sy), MUL(MUL(sz, sx), cy));
    m[3] = ADD(MUL(sz, cy), MUL(MUL(cz, sx), sy));
    m[4] = MUL(cz, cx);
    m[5] = _mm256_sub_pd(MUL(sz, sy), MUL(MUL(cz, sx), cy));
    m[6] = MUL(_mm256_xor_pd(cx, sgn), sy);
    m[7] = sx;
    m[8] = MUL(cx, cy);
}

/* out = base + m v, per lane as mat_vec_add */
__attribute__((target("avx2"))) static inline void mv4(const v4 m[9], const v4 v[3], const v4 b[3],
                                                       v4 out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = ADD(ADD(ADD(b[i], MUL(m[3 * i], v[0])), MUL(m[3 * i + 1], v[1])),
                     MUL(m[3 * i + 2], v[2]));
}

/* Lane l: base[stride g[l] + i] (finger g[l]'s value). */
__attribute__((target("avx2"))) static inline v4 pick4(const double *base, const int g[4],
                                                       int stride, int i)
{
    return _mm256_set_pd(base[stride * g[3] + i], base[stride * g[2] + i], base[stride * g[1] + i],
                         base[stride * g[0] + i]);
}

/* v[0..m-1] into out[l][0..m-1] for the first n lanes. */
__attribute__((target("avx2"))) static inline void put4(const v4 *v, int m, int n,
                                                        double *const out[4])
{
    double st[9][4] __attribute__((aligned(32)));
    for (int i = 0; i < m; i++)
        _mm256_store_pd(st[i], v[i]);
    for (int l = 0; l < n; l++)
        for (int i = 0; i < m; i++)
            out[l][i] = st[i][l];
}

/* Fingers f[0..n-1] (n 2 to 4; the lanes past n repeat f[0], not stored),
 * as fk_finger computes each.  0 when an angle is out of sincos_deg's
 * range: nothing written then. */
__attribute__((target("avx2"))) static int fk4(const shg_skeleton *sk, const double *angles,
                                               const int *f, int n, double pos[SHG_NPOINTS][3],
                                               double rot[SHG_NJOINTS][9])
{
    int g[4];
    for (int l = 0; l < 4; l++)
        g[l] = f[l < n ? l : 0];
    v4 a[9], far = _mm256_setzero_pd();
    for (int i = 0; i < 9; i++) {
        a[i] = pick4(angles, g, 9, i);
        far = _mm256_or_pd(far, _mm256_cmp_pd(_mm256_andnot_pd(_mm256_set1_pd(-0.0), a[i]),
                                              _mm256_set1_pd(0x1p40), _CMP_NLT_UQ));
    }
    if (_mm256_movemask_pd(far))
        return 0;
    const double *offs = &sk->joint_offset[0][0]; /* finger g, joint k: offs + 9 g + 3 k */
    double *out[4];
    v4 p[3], r[9];
    for (int i = 0; i < 3; i++)
        p[i] = pick4(offs, g, 9, i);
    rot4(a[0], a[1], a[2], r);
    for (int k = 0; k < 3; k++) {
        if (k > 0) { /* joint k hangs from joint k-1 */
            v4 off[3], local[9], nr[9];
            for (int i = 0; i < 3; i++)
                off[i] = pick4(offs + 3 * k, g, 9, i);
            mv4(r, off, p, p);
            rot4(a[3 * k], a[3 * k + 1], a[3 * k + 2], local);
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    nr[3 * i + j] =
                        ADD(ADD(MUL(r[3 * i], local[j]), MUL(r[3 * i + 1], local[3 + j])),
                            MUL(r[3 * i + 2], local[6 + j]));
            memcpy(r, nr, sizeof r);
        }
        for (int l = 0; l < n; l++)
            out[l] = pos[shg_point_of_joint(3 * g[l] + k)];
        put4(p, 3, n, out);
        if (rot) {
            for (int l = 0; l < n; l++)
                out[l] = rot[3 * g[l] + k];
            put4(r, 9, n, out);
        }
    }
    v4 tip[3];
    for (int i = 0; i < 3; i++)
        tip[i] = pick4(&sk->tip_offset[0][0], g, 3, i);
    mv4(r, tip, p, p);
    for (int l = 0; l < n; l++)
        out[l] = pos[shg_point_of_tip(g[l])];
    put4(p, 3, n, out);
    return 1;
}
#undef K
#undef MUL
#undef ADD
#endif

void shg_fk_fingers(const shg_skeleton *sk, const double angles[SHG_NCHAN], unsigned mask,
                    double pos[SHG_NPOINTS][3], double rot[SHG_NJOINTS][9])
{
    pos[0][0] = pos[0][1] = pos[0][2] = 0;
    int f[SHG_NFINGERS], n = 0, done = 0;
    for (int i = 0; i < SHG_NFINGERS; i++)
        if (mask >> i & 1)
            f[n++] = i;
#ifdef SHG_X86_AVX2
    /* two to four fingers in one pass of the vectors, a fifth alone */
    int m = n > 4 ? 4 : n;
    if (m >= 2 && shg_cpu_avx2() && fk4(sk, angles, f, m, pos, rot))
        done = m;
#endif
    for (int i = done; i < n; i++)
        fk_finger(sk, angles, f[i], pos, rot);
}
