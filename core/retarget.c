/* retarget.c - any BVH hand onto the 45 channels (see retarget.h). */
#include "retarget.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"
#include "rig.h"

enum { ROLE_JOINT, ROLE_METACARPAL, ROLE_TIP };

typedef struct {
    int side;   /* -1 none, SHG_HAND_RIGHT, SHG_HAND_LEFT */
    int finger; /* -1 none, 0 thumb .. 4 little */
    int role;
} name_class;

static int has_word(const char *lower, const char *w)
{
    return strstr(lower, w) != NULL;
}

/* side, finger and role of a joint name (see retarget.h) */
static name_class classify(const char *name)
{
    name_class c = {-1, -1, ROLE_JOINT};
    const char *base = name;
    for (const char *p = name; *p; p++)
        if (*p == ':' || *p == '|')
            base = p + 1;
    char low[SHG_BVH_NAME_MAX];
    size_t n = strlen(base);
    if (n >= sizeof low)
        n = sizeof low - 1;
    for (size_t i = 0; i < n; i++)
        low[i] = (char)tolower((unsigned char)base[i]);
    low[n] = '\0';
    const char *rest = low;
    if (!strncmp(low, "right", 5))
        c.side = SHG_HAND_RIGHT, rest = low + 5;
    else if (!strncmp(low, "left", 4))
        c.side = SHG_HAND_LEFT, rest = low + 4;
    else if ((base[0] == 'R' || base[0] == 'L') &&
             (isupper((unsigned char)base[1]) || base[1] == '_' || base[1] == ' ' ||
              base[1] == '.'))
        c.side = base[0] == 'R' ? SHG_HAND_RIGHT : SHG_HAND_LEFT, rest = low + 1;
    else if (n > 2 && (low[n - 2] == '_' || low[n - 2] == '.' || low[n - 2] == ' ') &&
             (low[n - 1] == 'r' || low[n - 1] == 'l'))
        c.side = low[n - 1] == 'r' ? SHG_HAND_RIGHT : SHG_HAND_LEFT;
    static const char *const fingers[][2] = {
        {"thumb", NULL}, {"index", NULL}, {"middle", NULL}, {"ring", NULL}, {"pinky", "little"}};
    for (int f = 0; f < SHG_NFINGERS && c.finger < 0; f++)
        if (has_word(rest, fingers[f][0]) || (fingers[f][1] && has_word(rest, fingers[f][1])))
            c.finger = f;
    if (has_word(rest, "metacarpal") || has_word(rest, "inhand"))
        c.role = ROLE_METACARPAL;
    else if (has_word(rest, "tip") || has_word(rest, "nub") || has_word(rest, "_end") ||
             has_word(rest, "end_") || has_word(rest, "end site"))
        c.role = ROLE_TIP;
    return c;
}

static int depth(const shg_bvh *b, int j)
{
    int d = 0;
    for (; j >= 0; j = b->joint[j].parent)
        d++;
    return d;
}

static int is_ancestor(const shg_bvh *b, int a, int j)
{
    for (j = b->joint[j].parent; j >= 0; j = b->joint[j].parent)
        if (j == a)
            return 1;
    return 0;
}

/* the End Site child of joint j, or -1 */
static int end_site_of(const shg_bvh *b, int j)
{
    for (int i = j + 1; i < b->njoints; i++)
        if (b->joint[i].parent == j && b->joint[i].end_site)
            return i;
    return -1;
}

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static void drop(shg_retarget_map *m, int j)
{
    if (m->ndropped < (int)(sizeof m->dropped / sizeof m->dropped[0]))
        m->dropped[m->ndropped++] = j;
}

/* The chain of finger f on side s: its joints in order, the tip; errors
 * name the joints found. */
static shg_status finger_chain(const shg_bvh *b, int s, int f, int sided, shg_retarget_map *m,
                               shg_err *err)
{
    int list[64], n = 0, tip = -1;
    for (int i = 0; i < b->njoints && n < 64; i++) {
        if (b->joint[i].end_site)
            continue;
        name_class c = classify(b->joint[i].name);
        if (c.finger != f || (sided && c.side != s))
            continue;
        list[n++] = i;
    }
    /* by depth; they must be one chain */
    for (int a = 1; a < n; a++)
        for (int k = a; k > 0 && depth(b, list[k]) < depth(b, list[k - 1]); k--) {
            int t = list[k];
            list[k] = list[k - 1];
            list[k - 1] = t;
        }
    for (int a = 1; a < n; a++)
        if (!is_ancestor(b, list[a - 1], list[a]))
            return shg_errf(err, SHG_EINVAL,
                            "the %s finger's joints '%s' and '%s' are not one chain (give a "
                            "--map file)",
                            shg_finger_name(f), b->joint[list[a - 1]].name, b->joint[list[a]].name);
    int keep[64], nk = 0;
    for (int a = 0; a < n; a++) {
        name_class c = classify(b->joint[list[a]].name);
        if (c.role == ROLE_TIP && tip < 0)
            tip = list[a];
        else if (c.role == ROLE_METACARPAL && f != 0)
            drop(m, list[a]);
        else if (c.role != ROLE_TIP)
            keep[nk++] = list[a];
    }
    if (tip < 0 && nk >= 4)
        tip = keep[--nk];
    if (nk < 3) {
        char found[400] = "";
        for (int a = 0; a < n; a++) {
            size_t L = strlen(found);
            snprintf(found + L, sizeof found - L, "%s'%s'", a ? ", " : "", b->joint[list[a]].name);
        }
        return shg_errf(err, SHG_ENOTFOUND,
                        "the %s%s finger has %d joint%s (%s); 3 are needed (give a --map file)",
                        sided ? (s ? "left " : "right ") : "", shg_finger_name(f), nk,
                        nk == 1 ? "" : "s", n ? found : "none named so");
    }
    for (int a = 0; a < nk - 3; a++)
        drop(m, keep[a]);
    for (int k = 0; k < 3; k++)
        m->joint[3 * f + k] = keep[nk - 3 + k];
    if (tip < 0)
        tip = end_site_of(b, keep[nk - 1]);
    m->tip[f] = tip;
    return SHG_OK;
}

/* the hand: the lowest common ancestor of the fingers' first joints */
static int common_ancestor(const shg_bvh *b, const shg_retarget_map *m)
{
    for (int a = b->joint[m->joint[0]].parent; a >= 0; a = b->joint[a].parent) {
        int all = 1;
        for (int f = 1; f < SHG_NFINGERS && all; f++)
            all = is_ancestor(b, a, m->joint[3 * f]);
        if (all)
            return a;
    }
    return -1;
}

static shg_status check_map(const shg_bvh *b, shg_retarget_map *m, shg_err *err)
{
    if (m->hand < 0)
        m->hand = common_ancestor(b, m);
    if (m->hand < 0)
        return shg_errf(err, SHG_EINVAL, "the five fingers have no common parent joint (the hand)");
    for (int j = 0; j < SHG_NJOINTS; j++) {
        int prev = j % 3 ? m->joint[j - 1] : m->hand;
        if (!is_ancestor(b, prev, m->joint[j]))
            return shg_errf(err, SHG_EINVAL, "joint '%s' (%s) is not below '%s'",
                            b->joint[m->joint[j]].name, shg_joint_name(j), b->joint[prev].name);
    }
    for (int f = 0; f < SHG_NFINGERS; f++)
        if (m->tip[f] >= 0 && !is_ancestor(b, m->joint[3 * f + 2], m->tip[f]))
            return shg_errf(err, SHG_EINVAL, "the %s tip '%s' is not below '%s'",
                            shg_finger_name(f), b->joint[m->tip[f]].name,
                            b->joint[m->joint[3 * f + 2]].name);
    return SHG_OK;
}

static void map_init(shg_retarget_map *m)
{
    memset(m, 0, sizeof *m);
    m->hand = -1;
    for (int j = 0; j < SHG_NJOINTS; j++)
        m->joint[j] = -1;
    for (int f = 0; f < SHG_NFINGERS; f++)
        m->tip[f] = -1;
}

shg_status shg_retarget_parse_map(const shg_bvh *b, const char *text, size_t len,
                                  shg_retarget_map *m, shg_err *err)
{
    map_init(m);
    m->by_map = 1;
    m->side = SHG_HAND_RIGHT;
    shg_lines it;
    shg_lines_init(&it, text, len);
    char buf[256];
    int got;
    while ((got = shg_lines_next(&it, buf, sizeof buf))) {
        int line = it.line;
        if (got < 0)
            return shg_errf_line(err, line, SHG_EPARSE, "%s",
                                 got == -1 ? "longer than 255 characters" : "a NUL byte");
        char *hash = strchr(buf, '#');
        if (hash)
            *hash = '\0';
        char key[64], val[SHG_BVH_NAME_MAX + 64], extra[8];
        int k = sscanf(buf, "%63s %127s %7s", key, val, extra);
        if (k <= 0)
            continue;
        shg_status st = SHG_OK;
        if (k != 2)
            st = shg_errf_line(err, line, SHG_EPARSE, "expected 'POINT BONE' (two words)");
        else if (!strcmp(key, "side")) {
            if (!strcmp(val, "right") || !strcmp(val, "left"))
                m->side = strcmp(val, "right") ? SHG_HAND_LEFT : SHG_HAND_RIGHT;
            else
                st = shg_errf_line(err, line, SHG_EPARSE, "side is right or left");
        } else {
            int bj = shg_bvh_find(b, val);
            int pt = -1;
            if (!strcmp(key, "hand") || !strcmp(key, "wrist"))
                pt = 0;
            for (int q = 1; q < SHG_NPOINTS && pt < 0; q++)
                if (!strcmp(key, shg_point_name(q)))
                    pt = q;
            if (pt < 0)
                st = shg_errf_line(err, line, SHG_EPARSE,
                                   "unknown point '%s' (hand, thumb_cmc ... little_dip, "
                                   "thumb_tip ... little_tip)",
                                   key);
            else if (bj < 0 || b->joint[bj].end_site)
                st = shg_errf_line(err, line, SHG_ENOTFOUND, "the file has no joint '%s'", val);
            else if (pt == 0)
                m->hand = bj;
            else if ((pt - 1) % 4 == 3)
                m->tip[(pt - 1) / 4] = bj;
            else
                m->joint[3 * ((pt - 1) / 4) + (pt - 1) % 4] = bj;
        }
        if (st)
            return st;
    }
    for (int j = 0; j < SHG_NJOINTS; j++)
        if (m->joint[j] < 0)
            return shg_errf(err, SHG_EINVAL, "the map names no joint for %s (all 15 are needed)",
                            shg_point_name(shg_point_of_joint(j)));
    for (int f = 0; f < SHG_NFINGERS; f++)
        if (m->tip[f] < 0)
            m->tip[f] = end_site_of(b, m->joint[3 * f + 2]);
    return SHG_OK;
}

shg_status shg_retarget_find(const shg_bvh *b, const char *map, size_t len, int want,
                             shg_retarget_map *m, shg_err *err)
{
    shg_status st;
    if (map) {
        if ((st = shg_retarget_parse_map(b, map, len, m, err)))
            return st;
        if (want >= 0)
            m->side = want;
        return check_map(b, m, err);
    }
    map_init(m);
    /* which sides have finger joints */
    int seen[2] = {0, 0}, unsided = 0;
    for (int i = 0; i < b->njoints; i++) {
        if (b->joint[i].end_site)
            continue;
        name_class c = classify(b->joint[i].name);
        if (c.finger >= 0) {
            if (c.side >= 0)
                seen[c.side] = 1;
            else
                unsided = 1;
        }
    }
    int sided = seen[0] || seen[1];
    if (!sided && !unsided)
        return shg_errf(err, SHG_ENOTFOUND,
                        "no joint is named after a finger (thumb, index, middle, ring, pinky or "
                        "little); give a --map file");
    m->both_sides = seen[0] && seen[1];
    int side = want >= 0 ? want : (seen[0] || !sided) ? SHG_HAND_RIGHT : SHG_HAND_LEFT;
    if (sided && !seen[side])
        return shg_errf(err, SHG_ENOTFOUND, "the file has no %s hand (its fingers are %s)",
                        side ? "left" : "right", side ? "right" : "left");
    m->side = side;
    for (int f = 0; f < SHG_NFINGERS; f++)
        if ((st = finger_chain(b, side, f, sided, m, err)))
            return st;
    return check_map(b, m, err);
}

/* ---- rotations ----------------------------------------------------------- */

static void mat_t(const double a[9], double t[9])
{
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            t[3 * i + k] = a[3 * k + i];
}

static void mat_vec(const double a[9], const double v[3], double o[3])
{
    for (int i = 0; i < 3; i++)
        o[i] = a[3 * i] * v[0] + a[3 * i + 1] * v[1] + a[3 * i + 2] * v[2];
}

static void axis_rot(int kind, double deg, double m[9])
{
    double c = cos(deg * M_PI / 180), s = sin(deg * M_PI / 180);
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(m, I, sizeof I);
    if (kind == SHG_BVH_XROT)
        m[4] = c, m[5] = -s, m[7] = s, m[8] = c;
    else if (kind == SHG_BVH_YROT)
        m[0] = c, m[2] = s, m[6] = -s, m[8] = c;
    else
        m[0] = c, m[1] = -s, m[3] = s, m[4] = c;
}

/* joint j's rotation in frame t: the rotation channels in file order */
static void local_rot(const shg_bvh *b, int j, int t, double m[9])
{
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(m, I, sizeof I);
    const shg_bvh_joint *bj = &b->joint[j];
    const double *row = b->data + (size_t)t * (size_t)b->ncols + bj->first_col;
    for (int k = 0; k < bj->nch; k++)
        if (bj->ch[k] >= SHG_BVH_XROT) {
            double r[9];
            axis_rot(bj->ch[k], row[k], r);
            shg_mat3_mul(m, r, m);
        }
}

/* the rotation of the path below a (exclusive) down to j (inclusive) */
static void path_rot(const shg_bvh *b, int a, int j, int t, double m[9])
{
    int path[SHG_BVH_MAX_JOINTS], n = 0;
    for (int i = j; i >= 0 && i != a; i = b->joint[i].parent)
        path[n++] = i;
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(m, I, sizeof I);
    for (int k = n - 1; k >= 0; k--) {
        double r[9];
        local_rot(b, path[k], t, r);
        shg_mat3_mul(m, r, m);
    }
}

/* rest position of joint j relative to joint a (a ancestor of j) */
static void rest_pos(const shg_bvh *b, int a, int j, double p[3])
{
    p[0] = p[1] = p[2] = 0;
    for (int i = j; i >= 0 && i != a; i = b->joint[i].parent)
        for (int k = 0; k < 3; k++)
            p[k] += b->joint[i].offset[k];
}

/* Horn: the rotation R minimising sum |R x_i - y_i|^2 (centred points) */
static void fit_rotation(const double (*x)[3], const double (*y)[3], int n, double R[9])
{
    double cx[3] = {0}, cy[3] = {0};
    for (int i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            cx[k] += x[i][k] / n, cy[k] += y[i][k] / n;
    double S[3][3] = {{0}};
    for (int i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++)
                S[a][c] += (x[i][a] - cx[a]) * (y[i][c] - cy[c]);
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]}};
    /* Jacobi eigenvalues of the symmetric 4x4 */
    double V[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 60; sweep++) {
        double off = 0;
        for (int p = 0; p < 4; p++)
            for (int q = p + 1; q < 4; q++)
                off += N[p][q] * N[p][q];
        if (off < 1e-30)
            break;
        for (int p = 0; p < 4; p++)
            for (int q = p + 1; q < 4; q++) {
                if (fabs(N[p][q]) < 1e-300)
                    continue;
                double th = (N[q][q] - N[p][p]) / (2 * N[p][q]);
                double t = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 4; k++) {
                    double a = N[k][p], d = N[k][q];
                    N[k][p] = c * a - s * d;
                    N[k][q] = s * a + c * d;
                }
                for (int k = 0; k < 4; k++) {
                    double a = N[p][k], d = N[q][k];
                    N[p][k] = c * a - s * d;
                    N[q][k] = s * a + c * d;
                }
                for (int k = 0; k < 4; k++) {
                    double a = V[k][p], d = V[k][q];
                    V[k][p] = c * a - s * d;
                    V[k][q] = s * a + c * d;
                }
            }
    }
    int best = 0;
    for (int k = 1; k < 4; k++)
        if (N[k][k] > N[best][best])
            best = k;
    double w = V[0][best], qx = V[1][best], qy = V[2][best], qz = V[3][best];
    double nq = sqrt(w * w + qx * qx + qy * qy + qz * qz);
    w /= nq, qx /= nq, qy /= nq, qz /= nq;
    R[0] = 1 - 2 * (qy * qy + qz * qz), R[1] = 2 * (qx * qy - w * qz),
    R[2] = 2 * (qx * qz + w * qy);
    R[3] = 2 * (qx * qy + w * qz), R[4] = 1 - 2 * (qx * qx + qz * qz),
    R[5] = 2 * (qy * qz - w * qx);
    R[6] = 2 * (qx * qz - w * qy), R[7] = 2 * (qy * qz + w * qx),
    R[8] = 1 - 2 * (qx * qx + qy * qy);
}

/* the smallest rotation taking unit direction a onto unit direction b */
static void align(const double a0[3], const double b0[3], double R[9])
{
    double a[3], b[3], na = norm3(a0), nb = norm3(b0);
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, I, sizeof I);
    if (na < 1e-12 || nb < 1e-12)
        return;
    for (int k = 0; k < 3; k++)
        a[k] = a0[k] / na, b[k] = b0[k] / nb;
    double v[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2], s = norm3(v);
    if (s < 1e-12) {
        if (c > 0)
            return;
        /* opposite: a half turn about any axis perpendicular to a */
        double p[3] = {0, 0, 0};
        p[fabs(a[0]) < 0.9 ? 0 : 1] = 1;
        double u[3] = {a[1] * p[2] - a[2] * p[1], a[2] * p[0] - a[0] * p[2],
                       a[0] * p[1] - a[1] * p[0]};
        double nu = norm3(u);
        for (int k = 0; k < 3; k++)
            u[k] /= nu;
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++)
                R[3 * i + k] = 2 * u[i] * u[k] - (i == k);
        return;
    }
    for (int k = 0; k < 3; k++)
        v[k] /= s;
    double C = 1 - c;
    R[0] = c + v[0] * v[0] * C, R[1] = v[0] * v[1] * C - v[2] * s,
    R[2] = v[0] * v[2] * C + v[1] * s;
    R[3] = v[1] * v[0] * C + v[2] * s, R[4] = c + v[1] * v[1] * C,
    R[5] = v[1] * v[2] * C - v[0] * s;
    R[6] = v[2] * v[0] * C - v[1] * s, R[7] = v[2] * v[1] * C + v[0] * s,
    R[8] = c + v[2] * v[2] * C;
}

static void slerp(const double a[4], const double b0[4], double u, double q[4])
{
    double b[4], d = a[0] * b0[0] + a[1] * b0[1] + a[2] * b0[2] + a[3] * b0[3];
    for (int k = 0; k < 4; k++)
        b[k] = d < 0 ? -b0[k] : b0[k];
    d = fabs(d);
    double wa, wb;
    if (d > 0.9999995) {
        wa = 1 - u, wb = u;
    } else {
        double th = acos(d), s = sin(th);
        wa = sin((1 - u) * th) / s, wb = sin(u * th) / s;
    }
    double n = 0;
    for (int k = 0; k < 4; k++)
        q[k] = wa * a[k] + wb * b[k], n += q[k] * q[k];
    n = sqrt(n);
    for (int k = 0; k < 4; k++)
        q[k] /= n;
}

shg_status shg_retarget_run(const shg_bvh *b, const shg_retarget_map *m, double fps,
                            shg_recording **out, shg_err *err)
{
    *out = NULL;
    if (b->nframes < 1)
        return shg_errf(err, SHG_EINVAL, "the file has no frames");
    if (!(b->frame_time > 0) || !(fps >= SHG_FPS_MIN && fps <= SHG_FPS_MAX))
        return shg_errf(err, SHG_EINVAL, "bad frame rate");
    const shg_skeleton *sk = shg_skeleton_default();
    /* the file's axes onto shigusa's: fit the CMC/MCP and next points */
    double mir = m->side == SHG_HAND_LEFT ? -1 : 1;
    double x[10][3], y[10][3];
    for (int f = 0; f < SHG_NFINGERS; f++)
        for (int k = 0; k < 2; k++) {
            rest_pos(b, m->hand, m->joint[3 * f + k], x[2 * f + k]);
            x[2 * f + k][0] *= mir;
            double pos[SHG_NPOINTS][3];
            static const double zero[SHG_NCHAN];
            shg_fk(sk, zero, pos, NULL);
            memcpy(y[2 * f + k], pos[shg_point_of_joint(3 * f + k)], sizeof y[0]);
        }
    double R[9], C[9], Ct[9];
    fit_rotation((const double(*)[3])x, (const double(*)[3])y, 10, R);
    /* C = R * diag(mir, 1, 1): file vectors -> shigusa's */
    memcpy(C, R, sizeof C);
    for (int i = 0; i < 3; i++)
        C[3 * i] *= mir;
    mat_t(C, Ct);
    /* rest alignment of each bone: shigusa's bone onto the file's */
    double A[SHG_NJOINTS][9];
    for (int j = 0; j < SHG_NJOINTS; j++) {
        int f = j / 3, k = j % 3;
        const double *e = k < 2 ? sk->joint_offset[j + 1] : sk->tip_offset[f];
        int next = k < 2 ? m->joint[j + 1] : m->tip[f];
        double d[3], dc[3];
        if (next < 0) {
            memcpy(dc, e, sizeof dc);
        } else {
            rest_pos(b, m->joint[j], next, d);
            if (norm3(d) < 1e-9)
                memcpy(dc, e, sizeof dc);
            else
                mat_vec(C, d, dc);
        }
        align(e, dc, A[j]);
    }
    /* every source frame: each joint's quaternion relative to its parent */
    int T = b->nframes;
    double *q = malloc((size_t)T * SHG_NJOINTS * 4 * sizeof *q);
    if (!q)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    for (int t = 0; t < T; t++) {
        double G[SHG_NJOINTS][9];
        for (int j = 0; j < SHG_NJOINTS; j++) {
            double H[9], Hc[9];
            path_rot(b, m->hand, m->joint[j], t, H);
            shg_mat3_mul(C, H, Hc);
            shg_mat3_mul(Hc, Ct, Hc);
            shg_mat3_mul(Hc, A[j], G[j]);
            double L[9];
            if (j % 3) {
                double Pt[9];
                mat_t(G[j - 1], Pt);
                shg_mat3_mul(Pt, G[j], L);
            } else {
                memcpy(L, G[j], sizeof L);
            }
            shg_mat3_quat(L, q + ((size_t)t * SHG_NJOINTS + (size_t)j) * 4);
        }
    }
    double src_fps = 1.0 / b->frame_time;
    long n_out = shg_resample_count(T, src_fps, fps);
    if (n_out > SHG_DEFAULT_MAX_FRAMES) {
        free(q);
        return shg_errf(err, SHG_ELIMIT, "%ld frames at %g fps is more than %d", n_out, fps,
                        SHG_DEFAULT_MAX_FRAMES);
    }
    shg_recording *r;
    shg_status st = shg_recording_new((int)n_out, 0, fps, &r);
    if (st) {
        free(q);
        return shg_errf(err, st, "out of memory");
    }
    for (long k = 0; k < n_out; k++) {
        double s = k * src_fps / fps;
        long i = (long)floor(s + 1e-6);
        double u = s - i;
        if (i >= T - 1)
            i = T - 1, u = 0;
        if (u < 1e-6)
            u = 0;
        for (int j = 0; j < SHG_NJOINTS; j++) {
            double qq[4], M[9];
            const double *qa = q + ((size_t)i * SHG_NJOINTS + (size_t)j) * 4;
            if (u == 0)
                memcpy(qq, qa, sizeof qq);
            else
                slerp(qa, qa + SHG_NJOINTS * 4, u, qq);
            shg_quat_mat(qq, M);
            shg_mat3_zxy(M, r->frames + (size_t)k * SHG_NCHAN + (size_t)(3 * j));
        }
    }
    free(q);
    *out = r;
    return SHG_OK;
}

void shg_retarget_report(const shg_bvh *b, const shg_retarget_map *m, shg_dbuf *out)
{
    shg_dbuf_printf(out,
                    "{\"hand\":\"%s\",\"mirrored\":%s,\"by\":\"%s\","
                    "\"both_hands_in_file\":%s,\"hand_joint\":",
                    m->side ? "left" : "right", m->side ? "true" : "false",
                    m->by_map ? "map" : "names", m->both_sides ? "true" : "false");
    shg_json_put_safe_string(out, b->joint[m->hand].name);
    shg_dbuf_puts(out, ",\"joints\":{");
    for (int j = 0; j < SHG_NJOINTS; j++) {
        shg_dbuf_printf(out, "%s\"%s\":", j ? "," : "", shg_point_name(shg_point_of_joint(j)));
        shg_json_put_safe_string(out, b->joint[m->joint[j]].name);
    }
    shg_dbuf_puts(out, "},\"tips\":{");
    for (int f = 0; f < SHG_NFINGERS; f++) {
        shg_dbuf_printf(out, "%s\"%s\":", f ? "," : "", shg_point_name(shg_point_of_tip(f)));
        if (m->tip[f] < 0) {
            shg_dbuf_puts(out, "null");
        } else if (b->joint[m->tip[f]].end_site) {
            char t[SHG_BVH_NAME_MAX + 16];
            snprintf(t, sizeof t, "End Site of %s", b->joint[b->joint[m->tip[f]].parent].name);
            shg_json_put_safe_string(out, t);
        } else {
            shg_json_put_safe_string(out, b->joint[m->tip[f]].name);
        }
    }
    shg_dbuf_puts(out, "},\"dropped\":[");
    for (int k = 0; k < m->ndropped; k++) {
        if (k)
            shg_dbuf_puts(out, ",");
        shg_json_put_safe_string(out, b->joint[m->dropped[k]].name);
    }
    shg_dbuf_puts(out, "]}");
}
