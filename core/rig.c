/* rig.c - avatar conventions for the output (see rig.h). */
#include "rig.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fileio.h"

const char *shg_point_name(int p)
{
    static const char *const tips[SHG_NFINGERS] = {"thumb_tip", "index_tip", "middle_tip",
                                                  "ring_tip", "little_tip"};
    if (p == 0)
        return "wrist";
    if (p < 0 || p >= SHG_NPOINTS)
        return NULL;
    int f = (p - 1) / 4, k = (p - 1) % 4;
    return k == 3 ? tips[f] : shg_joint_name(3 * f + k);
}

int shg_rig_name_valid(const char *s)
{
    size_t n = strlen(s);
    int ok = n > 0 && n < 32;
    for (size_t i = 0; ok && i < n; i++)
        ok = (s[i] >= 'a' && s[i] <= 'z') || (s[i] >= '0' && s[i] <= '9') || s[i] == '_' ||
             s[i] == '-';
    return ok;
}

static int axis_vec(const char *s, double v[3])
{
    if (strlen(s) != 2 || (s[0] != '+' && s[0] != '-') || s[1] < 'x' || s[1] > 'z')
        return 0;
    v[0] = v[1] = v[2] = 0;
    v[s[1] - 'x'] = s[0] == '+' ? 1 : -1;
    return 1;
}

/* F: +X -> fingers x palm, +Y -> fingers, +Z -> palm (columns) */
static int make_frame(const double f[3], const double p[3], double F[9])
{
    double x[3] = {f[1] * p[2] - f[2] * p[1], f[2] * p[0] - f[0] * p[2], f[0] * p[1] - f[1] * p[0]};
    if (fabs(x[0]) + fabs(x[1]) + fabs(x[2]) < 0.5)
        return 0; /* parallel axes */
    for (int i = 0; i < 3; i++) {
        F[3 * i] = x[i];
        F[3 * i + 1] = f[i];
        F[3 * i + 2] = p[i];
    }
    return 1;
}

static int point_index(const char *s)
{
    for (int q = 0; q < SHG_NPOINTS; q++)
        if (!strcmp(s, shg_point_name(q)))
            return q;
    return -1;
}

/* q = v normalised: 0 for a non-finite or (near) zero v */
static int quat_set(double q[4], const double v[4])
{
    double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (!isfinite(n) || n < 1e-9)
        return 0;
    for (int i = 0; i < 4; i++)
        q[i] = v[i] / n;
    return 1;
}

/* o = a b (Hamilton product, x y z w) */
static void quat_mul(const double a[4], const double b[4], double o[4])
{
    double r[4] = {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
                   a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
                   a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
                   a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
    memcpy(o, r, sizeof r);
}

/* o = a' b */
static void quat_conj_mul(const double a[4], const double b[4], double o[4])
{
    double c[4] = {-a[0], -a[1], -a[2], a[3]};
    quat_mul(c, b, o);
}

/* v rotated by q */
static void quat_rotate(const double q[4], const double v[3], double o[3])
{
    double p[4] = {v[0], v[1], v[2], 0}, t[4], c[4] = {-q[0], -q[1], -q[2], q[3]};
    quat_mul(q, p, t);
    quat_mul(t, c, t);
    memcpy(o, t, 3 * sizeof *o);
}

void shg_rig_fill_rest(shg_rig *r, int given[2][SHG_NPOINTS], int parent_given[2][SHG_NPOINTS])
{
    static const double id[4] = {0, 0, 0, 1};
    for (int s = 0; s < 2; s++)
        for (int p = 0; p < SHG_NPOINTS; p++) { /* parents come first */
            int pp = shg_point_parent(p);
            if (!given[s][p])
                memcpy(r->rest[s][p], pp < 0 ? id : r->rest[s][pp], sizeof r->rest[s][p]);
            if (!parent_given || !parent_given[s][p])
                memcpy(r->rest_parent[s][p], pp < 0 ? id : r->rest[s][pp],
                       sizeof r->rest_parent[s][p]);
        }
}

void shg_rig_default(shg_rig *r)
{
    memset(r, 0, sizeof *r);
    snprintf(r->name, sizeof r->name, "shigusa");
    for (int s = 0; s < 2; s++) {
        for (int p = 0; p < SHG_NPOINTS; p++)
            snprintf(r->bone[s][p], SHG_RIG_NAME_MAX, "%s", shg_point_name(p));
        double f[3] = {0, 1, 0}, pl[3] = {0, 0, 1};
        make_frame(f, pl, r->frame[s]);
    }
    int none[2][SHG_NPOINTS] = {{0}};
    shg_rig_fill_rest(r, none, NULL);
}

/* The caller has checked the length; this copies without the truncation
 * that snprintf would hide (and that -Wformat-truncation cannot see past). */
static void copy_name(char *dst, size_t cap, const char *src)
{
    size_t n = strlen(src);
    if (n >= cap)
        n = cap - 1;
    memcpy(dst, src, n);
    dst[n] = '\0';
}

static shg_status line_err(shg_err *err, int line, const char *msg, const char *what)
{
    return shg_errf_line(err, line, SHG_EPARSE, "%s%s", msg, what ? what : "");
}

shg_status shg_rig_parse(const char *text, size_t len, shg_rig *r, shg_err *err)
{
    memset(r, 0, sizeof *r);
    int seen[SHG_NPOINTS] = {0}, have_axis[2][2] = {{0}}, line = 0;
    int rest_seen[2][SHG_NPOINTS] = {{0}};
    double ax[2][2][3];
    shg_lines it;
    shg_lines_init(&it, text, len);
    char buf[512];
    int got;
    while ((got = shg_lines_next(&it, buf, sizeof buf))) {
        line = it.line;
        if (got < 0)
            return line_err(err, line,
                            got == -1 ? "line longer than 511 characters" : "a NUL byte in the line",
                            NULL);
        char *hash = strchr(buf, '#');
        if (hash)
            *hash = '\0';
        char a[128], b[128], c[128], extra[8];
        int k = sscanf(buf, "%127s %127s %127s %7s", a, b, c, extra);
        if (k <= 0)
            continue;
        if (!strcmp(a, "rest.right") || !strcmp(a, "rest.left")) {
            int sd = a[5] == 'l';
            double q[4];
            char pn[64];
            int n = 0;
            if (sscanf(buf, " %*s %63s %lf %lf %lf %lf %n", pn, &q[0], &q[1], &q[2], &q[3], &n) !=
                    5 ||
                buf[n])
                return line_err(err, line, "expected: rest.right|rest.left POINT X Y Z W", NULL);
            int pt = point_index(pn);
            if (pt < 0)
                return line_err(err, line, "unknown point: ", pn);
            if (!quat_set(r->rest[sd][pt], q))
                return line_err(err, line, "the rest rotation is not a finite, non-zero "
                                           "quaternion",
                                NULL);
            if (rest_seen[sd][pt]++)
                return line_err(err, line, "rest rotation given twice: ", pn);
            r->has_rest[sd] = 1;
            continue;
        }
        if (!strcmp(a, "name")) {
            if (k != 2 || strlen(b) >= sizeof r->name)
                return line_err(err, line, "expected: name NAME (up to 31 characters)", NULL);
            copy_name(r->name, sizeof r->name, b);
            continue;
        }
        int side = !strncmp(a, "right.", 6) ? 0 : !strncmp(a, "left.", 5) ? 1 : -1;
        if (side >= 0) {
            const char *what = a + (side ? 5 : 6);
            int which = !strcmp(what, "fingers") ? 0 : !strcmp(what, "palm") ? 1 : -1;
            if (which < 0 || k != 2 || !axis_vec(b, ax[side][which]))
                return line_err(err, line, "expected: right.fingers|right.palm|left.fingers|"
                                           "left.palm AXIS (+x -x +y -y +z -z)",
                                NULL);
            have_axis[side][which] = 1;
            continue;
        }
        int pt = point_index(a);
        if (pt < 0)
            return line_err(err, line, "unknown point (wrist, thumb_cmc ... little_dip, "
                                       "thumb_tip ... little_tip): ",
                            a);
        if (k != 3)
            return line_err(err, line, "expected: POINT RIGHT_NAME LEFT_NAME", NULL);
        if (seen[pt]++)
            return line_err(err, line, "point given twice: ", a);
        if (strlen(b) >= SHG_RIG_NAME_MAX || strlen(c) >= SHG_RIG_NAME_MAX)
            return line_err(err, line, "bone names are at most 63 characters", NULL);
        copy_name(r->bone[0][pt], SHG_RIG_NAME_MAX, strcmp(b, "-") ? b : "");
        copy_name(r->bone[1][pt], SHG_RIG_NAME_MAX, strcmp(c, "-") ? c : "");
    }
    if (!r->name[0])
        return shg_errf(err, SHG_EPARSE, "no 'name' line");
    for (int s = 0; s < 2; s++) {
        if (!have_axis[s][0] || !have_axis[s][1])
            return shg_errf(err, SHG_EPARSE, "%s.fingers and %s.palm are both needed",
                            s ? "left" : "right", s ? "left" : "right");
        if (!make_frame(ax[s][0], ax[s][1], r->frame[s]))
            return shg_errf(err, SHG_EPARSE, "%s.fingers and %s.palm must be perpendicular",
                            s ? "left" : "right", s ? "left" : "right");
    }
    for (int q = 0; q < SHG_NPOINTS; q++)
        if (!seen[q])
            return shg_errf(err, SHG_EPARSE, "point '%s' is not mapped (write '-' for none)",
                            shg_point_name(q));
    shg_rig_fill_rest(r, rest_seen, NULL);
    return SHG_OK;
}

static shg_status parse_fn(const char *text, size_t len, void *out, shg_err *err)
{
    return shg_rig_parse(text, len, out, err);
}

shg_status shg_rig_load(const char *path, shg_rig *r, shg_err *err)
{
    return shg_file_parse(path, 1 << 20, parse_fn, r, err);
}

void shg_rig_joint(const shg_rig *r, int hand, const double zxy[3], double q[4], double m[9])
{
    /* mirror x -> -x: M Rz(z) Rx(x) Ry(y) M = Rz(-z) Rx(x) Ry(-y) */
    double z = hand ? -zxy[0] : zxy[0], x = zxy[1], y = hand ? -zxy[2] : zxy[2];
    double R[9], F[9], Ft[9], t[9];
    shg_rot_zxy(z, x, y, R);
    memcpy(F, r->frame[hand], sizeof F);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            Ft[3 * i + j] = F[3 * j + i];
    shg_mat3_mul(F, R, t);
    shg_mat3_mul(t, Ft, t);
    if (m)
        memcpy(m, t, sizeof t);
    if (q) {
        shg_mat3_quat(t, q);
        double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (int i = 0; i < 4; i++)
            q[i] /= n;
    }
}

void shg_rig_vector(const shg_rig *r, int hand, const double in[3], double out[3])
{
    double v[3] = {hand ? -in[0] : in[0], in[1], in[2]}, o[3];
    const double *F = r->frame[hand];
    for (int i = 0; i < 3; i++)
        o[i] = F[3 * i] * v[0] + F[3 * i + 1] * v[1] + F[3 * i + 2] * v[2];
    memcpy(out, o, sizeof o);
}

const char *shg_rig_bone(const shg_rig *r, int hand, int p, char buf[SHG_RIG_NAME_MAX])
{
    if (r->bone[hand][p][0] && !r->prefix[0])
        return r->bone[hand][p];
    if (r->bone[hand][p][0])
        snprintf(buf, SHG_RIG_NAME_MAX, "%s%s", r->prefix, r->bone[hand][p]);
    else
        snprintf(buf, SHG_RIG_NAME_MAX, "%s%s_%s", r->prefix, hand ? "left" : "right",
                 shg_point_name(p));
    return buf;
}

void shg_rig_rest_world(const shg_rig *r, int hand, int p, double q[4])
{
    memcpy(q, r->rest[hand][p], 4 * sizeof *q);
}

void shg_rig_local(const shg_rig *r, int hand, int j, const double zxy[3], int own_tree,
                   double q[4])
{
    shg_rig_joint(r, hand, zxy, q, NULL);
    if (!r->has_rest[hand])
        return;
    int p = shg_point_of_joint(j), pp = shg_point_parent(p);
    double t[4], v[4];
    quat_conj_mul(own_tree ? r->rest[hand][pp] : r->rest_parent[hand][p], q, t);
    quat_mul(t, r->rest[hand][p], v);
    quat_set(q, v);
}

void shg_rig_rest_local(const shg_rig *r, int hand, int p, double q[4])
{
    int pp = shg_point_parent(p);
    if (pp < 0) {
        memcpy(q, r->rest[hand][p], 4 * sizeof *q);
        return;
    }
    double v[4];
    quat_conj_mul(r->rest[hand][pp], r->rest[hand][p], v);
    quat_set(q, v);
}

void shg_rig_offset(const shg_rig *r, int hand, int p, const double in[3], double out[3])
{
    double o[3];
    shg_rig_vector(r, hand, in, o);
    int pp = shg_point_parent(p);
    if (!r->has_rest[hand] || pp < 0) {
        memcpy(out, o, sizeof o);
        return;
    }
    const double *g = r->rest[hand][pp];
    double c[4] = {-g[0], -g[1], -g[2], g[3]};
    quat_rotate(c, o, out);
}

int shg_rig_prefix_valid(const char *s)
{
    size_t n = strlen(s);
    if (n < 1 || n >= SHG_RIG_PREFIX_MAX)
        return 0;
    for (size_t i = 0; i < n; i++)
        if (s[i] <= ' ' || s[i] > '~' || s[i] == '"' || s[i] == '\\')
            return 0;
    return 1;
}

shg_status shg_rig_set_prefix(shg_rig *r, const char *prefix, shg_err *err)
{
    if (!shg_rig_prefix_valid(prefix))
        return shg_errf(err, SHG_EINVAL,
                        "a bone prefix is 1 to %d printable characters without spaces, quotes "
                        "or backslashes",
                        SHG_RIG_PREFIX_MAX - 1);
    size_t n = strlen(prefix);
    for (int s = 0; s < 2; s++)
        for (int p = 0; p < SHG_NPOINTS; p++) {
            size_t m = r->bone[s][p][0] ? strlen(r->bone[s][p])
                                        : strlen(shg_point_name(p)) + (s ? 5 : 6);
            if (n + m >= SHG_RIG_NAME_MAX)
                return shg_errf(err, SHG_EINVAL,
                                "bone '%s' with the prefix is longer than %d characters",
                                r->bone[s][p][0] ? r->bone[s][p] : shg_point_name(p),
                                SHG_RIG_NAME_MAX - 1);
        }
    copy_name(r->prefix, sizeof r->prefix, prefix);
    return SHG_OK;
}

void shg_vrm_bone_name(int version0, int hand, int p, char *buf, size_t cap)
{
    static const char *const fingers[5] = {"Thumb", "Index", "Middle", "Ring", "Little"};
    static const char *const bones[2][2][3] = {
        {{"Metacarpal", "Proximal", "Distal"}, {"Proximal", "Intermediate", "Distal"}},
        {{"Proximal", "Intermediate", "Distal"}, {"Proximal", "Intermediate", "Distal"}}};
    const char *sd = hand ? "left" : "right";
    if (p == 0) {
        snprintf(buf, cap, "%sHand", sd);
        return;
    }
    int f = (p - 1) / 4, k = (p - 1) % 4;
    if (k == 3 || p < 0 || p >= SHG_NPOINTS)
        buf[0] = '\0';
    else
        snprintf(buf, cap, "%s%s%s", sd, fingers[f], bones[version0 != 0][f ? 1 : 0][k]);
}

void shg_rig_vrm(shg_rig *r)
{
    shg_rig_default(r);
    snprintf(r->name, sizeof r->name, "vrm");
    for (int s = 0; s < 2; s++) {
        for (int p = 0; p < SHG_NPOINTS; p++)
            shg_vrm_bone_name(0, s, p, r->bone[s][p], SHG_RIG_NAME_MAX);
        double f[3] = {s ? 1 : -1, 0, 0}, pl[3] = {0, -1, 0};
        make_frame(f, pl, r->frame[s]);
    }
}

int shg_rig_vrm_axes(const shg_rig *r)
{
    shg_rig v;
    shg_rig_vrm(&v);
    return !memcmp(v.frame, r->frame, sizeof v.frame);
}
