/* test_import.c - a user's own capture: BVH of other skeletons (names,
 * channel orders, rest poses, frame rates, left hands, extra joints) onto
 * the 45 channels; label tracks; glove rows; the import as a whole; the
 * real recordings of ../shared/data/real when present. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bvh.h"
#include "check.h"
#include "dbuf.h"
#include "glove.h"
#include "hand.h"
#include "import.h"
#include "labeltrack.h"
#include "retarget.h"
#include "rig.h"

#define T_SRC 60 /* source frames at 30 fps */

/* smooth motion inside the joint limits: every channel moves */
static void source_motion(double *a, int T)
{
    for (int t = 0; t < T; t++)
        for (int c = 0; c < SHG_NCHAN; c++) {
            double lo, hi;
            shg_channel_limits(c, &lo, &hi);
            double mid = 0.5 * (lo + hi), amp = 0.42 * (hi - lo);
            a[t * SHG_NCHAN + c] = mid + amp * sin(0.11 * t * (1 + c % 7) + 0.7 * c);
        }
}

/* ---- a BVH writer for other conventions ------------------------------- */

typedef struct {
    const char *hand;           /* the hand joint's name */
    const char *fmt;            /* finger joint name: printf(fmt, side, finger, k) */
    const char *const *fingers; /* 5 finger words */
    int first;                  /* number of the first joint written */
    int metacarpal;             /* a metacarpal joint before the MCP (Leap) */
    int tip_joint;              /* the tip as a joint (Mixamo 4, Leap 5) */
    const char *order;          /* "ZXY", "XYZ", "YXZ" */
    const char *meta_fmt;       /* the metacarpal's name: printf(meta_fmt, side, finger);
                                   NULL: fmt with the next number */
    double fps;
    int left;
    double F[9]; /* rest-pose axes: file = F * shigusa's */
} conv;

static const char *const FINGERS_CAP[5] = {"Thumb", "Index", "Middle", "Ring", "Pinky"};
static const char *const FINGERS_LOW[5] = {"thumb", "index", "middle", "ring", "pinky"};

static void rot_axis(char ax, double deg, double m[9])
{
    double c = cos(deg * M_PI / 180), s = sin(deg * M_PI / 180);
    double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(m, I, sizeof I);
    if (ax == 'X')
        m[4] = c, m[5] = -s, m[7] = s, m[8] = c;
    else if (ax == 'Y')
        m[0] = c, m[2] = s, m[6] = -s, m[8] = c;
    else
        m[0] = c, m[1] = -s, m[3] = s, m[4] = c;
}

/* angles in the order o with R = R_o0 R_o1 R_o2 */
static void decompose(const char *o, const double M[9], double out[3])
{
    const double r = 180 / M_PI;
    if (!strcmp(o, "ZXY")) {
        out[0] = atan2(-M[1], M[4]) * r, out[1] = asin(M[7]) * r, out[2] = atan2(-M[6], M[8]) * r;
    } else if (!strcmp(o, "XYZ")) {
        out[0] = atan2(-M[5], M[8]) * r, out[1] = asin(M[2]) * r, out[2] = atan2(-M[1], M[0]) * r;
    } else { /* YXZ */
        out[0] = atan2(M[2], M[8]) * r, out[1] = -asin(M[5]) * r, out[2] = atan2(M[3], M[4]) * r;
    }
}

static void mt(const double a[9], double t[9])
{
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            t[3 * i + k] = a[3 * k + i];
}

static void mv(const double a[9], const double v[3], double o[3])
{
    for (int i = 0; i < 3; i++)
        o[i] = a[3 * i] * v[0] + a[3 * i + 1] * v[1] + a[3 * i + 2] * v[2];
}

/* file axes: F, and for a left hand F S with S = diag(-1, 1, 1) */
static void file_axes(const conv *cv, double A[9])
{
    memcpy(A, cv->F, sizeof cv->F);
    if (cv->left)
        for (int i = 0; i < 3; i++)
            A[3 * i] = -A[3 * i];
}

static void put_rot(shg_dbuf *o, const conv *cv, const double R[9])
{
    double A[9], At[9], M[9], ang[3];
    file_axes(cv, A);
    mt(A, At);
    shg_mat3_mul(A, R, M);
    shg_mat3_mul(M, At, M);
    decompose(cv->order, M, ang);
    shg_dbuf_printf(o, " %.6f %.6f %.6f", ang[0], ang[1], ang[2]);
}

static void chan_line(shg_dbuf *o, const conv *cv)
{
    shg_dbuf_printf(o, "CHANNELS 3 %crotation %crotation %crotation\n", cv->order[0], cv->order[1],
                    cv->order[2]);
}

static void off_line(shg_dbuf *o, const conv *cv, const double v[3], double scale)
{
    double A[9], w[3];
    file_axes(cv, A);
    mv(A, v, w);
    shg_dbuf_printf(o, "OFFSET %.6f %.6f %.6f\n", w[0] * scale, w[1] * scale, w[2] * scale);
}

/* the BVH of angles a (T frames at 30 fps) in convention cv; frames
 * between source frames slerped (a source frame every 30/fps) */
static void write_conv(const conv *cv, const double *a, int T, shg_dbuf *o)
{
    const shg_skeleton *sk = shg_skeleton_default();
    const char *side = cv->left ? "Left" : "Right";
    shg_dbuf_printf(o, "HIERARCHY\nROOT %s\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition "
                       "Zposition Zrotation Xrotation Yrotation\n",
                    cv->hand);
    char name[96];
    for (int f = 0; f < 5; f++) {
        int depth = 0;
        int num = cv->first;
        if (cv->metacarpal && f > 0) {
            if (cv->meta_fmt)
                snprintf(name, sizeof name, cv->meta_fmt, side, cv->fingers[f]);
            else
                snprintf(name, sizeof name, cv->fmt, side, cv->fingers[f], num++);
            double part[3];
            for (int i = 0; i < 3; i++)
                part[i] = 0.35 * sk->joint_offset[3 * f][i];
            shg_dbuf_printf(o, "JOINT %s\n{\n", name);
            off_line(o, cv, part, 1);
            chan_line(o, cv);
            depth++;
        }
        for (int k = 0; k < 3; k++) {
            snprintf(name, sizeof name, cv->fmt, side, cv->fingers[f], num++);
            shg_dbuf_printf(o, "JOINT %s\n{\n", name);
            double v[3];
            for (int i = 0; i < 3; i++)
                v[i] = sk->joint_offset[3 * f + k][i] * (k == 0 && cv->metacarpal && f ? 0.65 : 1);
            off_line(o, cv, v, 1);
            chan_line(o, cv);
            depth++;
        }
        if (cv->tip_joint) {
            snprintf(name, sizeof name, cv->fmt, side, cv->fingers[f], num++);
            shg_dbuf_printf(o, "JOINT %s\n{\n", name);
            off_line(o, cv, sk->tip_offset[f], 1);
            chan_line(o, cv);
            shg_dbuf_puts(o, "End Site\n{\nOFFSET 0 0 0\n}\n");
            depth++;
        } else {
            shg_dbuf_puts(o, "End Site\n{\n");
            off_line(o, cv, sk->tip_offset[f], 1);
            shg_dbuf_puts(o, "}\n");
        }
        for (int d = 0; d < depth; d++)
            shg_dbuf_puts(o, "}\n");
    }
    int per = (int)lround(cv->fps / 30);
    int N = (T - 1) * per + 1;
    shg_dbuf_printf(o, "}\nMOTION\nFrames: %d\nFrame Time: %.17g\n", N, 1.0 / cv->fps);
    for (int n = 0; n < N; n++) {
        int t = n / per;
        double u = (double)(n % per) / per;
        shg_dbuf_puts(o, "1 2 3 10 20 30"); /* the wrist moves: it must not matter */
        for (int f = 0; f < 5; f++) {
            if (cv->metacarpal && f > 0)
                shg_dbuf_puts(o, " 0 0 0");
            for (int k = 0; k < 3; k++) {
                int j = 3 * f + k;
                double R[9];
                shg_rot_zxy(a[t * SHG_NCHAN + 3 * j], a[t * SHG_NCHAN + 3 * j + 1],
                            a[t * SHG_NCHAN + 3 * j + 2], R);
                if (u > 0) { /* an in-between frame: slerp to the next */
                    double R2[9], q0[4], q1[4], q[4];
                    shg_rot_zxy(a[(t + 1) * SHG_NCHAN + 3 * j], a[(t + 1) * SHG_NCHAN + 3 * j + 1],
                                a[(t + 1) * SHG_NCHAN + 3 * j + 2], R2);
                    shg_mat3_quat(R, q0);
                    shg_mat3_quat(R2, q1);
                    double d = 0;
                    for (int i = 0; i < 4; i++)
                        d += q0[i] * q1[i];
                    double n2 = 0;
                    for (int i = 0; i < 4; i++)
                        q[i] = (1 - u) * q0[i] + u * (d < 0 ? -q1[i] : q1[i]), n2 += q[i] * q[i];
                    for (int i = 0; i < 4; i++)
                        q[i] /= sqrt(n2);
                    double x = q[0], y = q[1], z = q[2], w = q[3];
                    double Q[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                                   2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                                   2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
                    memcpy(R, Q, sizeof Q);
                }
                put_rot(o, cv, R);
            }
            if (cv->tip_joint)
                shg_dbuf_puts(o, " 0 0 0");
        }
        shg_dbuf_puts(o, "\n");
    }
}

static double max_diff(const double *a, const double *b, int T)
{
    double d = 0;
    for (int i = 0; i < T * SHG_NCHAN; i++)
        d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

static shg_recording *import_text(const char *text, size_t len, const char *map, int hand,
                                  shg_dbuf *report, shg_err *e)
{
    shg_import_opts o;
    shg_import_default(&o);
    o.input_name = "fixture.bvh";
    o.map = map;
    o.map_len = map ? strlen(map) : 0;
    o.hand = hand;
    shg_recording *r = NULL;
    shg_err_clear(e);
    shg_import(text, len, &o, &r, report, e);
    return r;
}

/* every convention, order, rest pose, rate and side: the source again */
static void test_conventions(void)
{
    static double a[T_SRC * SHG_NCHAN];
    source_motion(a, T_SRC);
    double Tpose[9], tilt[9];
    rot_axis('Z', -90, Tpose); /* fingers along +X */
    double t1[9], t2[9];
    rot_axis('X', 90, t1);
    rot_axis('Y', 35, t2);
    shg_mat3_mul(t1, t2, tilt); /* palm down, turned: fingers along -Z */
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const conv cases[] = {
        {"RightHand", "mixamorig:%sHand%s%d", FINGERS_CAP, 1, 0, 1, "XYZ", NULL, 60, 0, {0}},
        {"LeftHand", "mixamorig:%sHand%s%d", FINGERS_CAP, 1, 0, 1, "ZXY", NULL, 30, 1, {0}},
        {"RightHand", "%sHand%s%d", FINGERS_CAP, 1, 1, 1, "YXZ", NULL, 120, 0, {0}}, /* Leap */
        {"hand_r", "%.0s%s_0%d_r", FINGERS_LOW, 1, 0, 0, "ZXY", NULL, 30, 0, {0}},  /* Unreal */
        {"LHand", "L%.0s%s%d", FINGERS_CAP, 1, 0, 0, "XYZ", NULL, 30, 1, {0}},       /* Vicon */
        {"Wrist", "%.0s%s%d", FINGERS_CAP, 1, 0, 0, "YXZ", NULL, 60, 0, {0}},        /* no side */
        {"LeftHand", "%sHand%s%d", FINGERS_CAP, 1, 1, 0, "YXZ", "%sInHand%s", 60, 1, {0}}, /* Neuron */
    };
    const char *label[] = {"mixamo XYZ 60 fps T-pose", "mixamo left ZXY", "leap YXZ 120 fps",
                           "unreal tilted", "vicon left XYZ", "unsided YXZ 60 fps",
                           "neuron left InHand YXZ"};
    const double *axes[] = {Tpose, Tpose, tilt, tilt, I, tilt, Tpose};
    for (int i = 0; i < 7; i++) {
        conv cv = cases[i];
        memcpy(cv.F, axes[i], sizeof cv.F);
        shg_dbuf b, rep;
        shg_dbuf_init(&b, (size_t)1 << 26);
        shg_dbuf_init(&rep, 1 << 20);
        write_conv(&cv, a, T_SRC, &b);
        shg_err e;
        shg_recording *r = import_text(b.data, b.len, NULL, -1, &rep, &e);
        CHECK(r != NULL, "%s: %s", label[i], e.msg);
        if (r) {
            CHECK(r->nframes == T_SRC && fabs(r->fps - 30) < 1e-12, "%s: %d frames", label[i],
                  r->nframes);
            double d = r->nframes == T_SRC ? max_diff(r->frames, a, T_SRC) : 1e9;
            CHECK(d <= 0.01, "%s: largest angle difference %.2g degrees", label[i], d);
            printf("  %-26s imported to within %.1e degrees\n", label[i], d);
            CHECK(strstr(rep.data, cv.left ? "\"hand\":\"left\"" : "\"hand\":\"right\"") != NULL,
                  "%s: side in %s", label[i], rep.data);
            if (cv.metacarpal)
                CHECK(strstr(rep.data, cv.meta_fmt ? "\"dropped\":[\"LeftInHandIndex\""
                                                   : "\"dropped\":[\"RightHandIndex1\"") != NULL,
                      "%s: the metacarpals are dropped: %s", label[i], rep.data);
            if (cv.tip_joint)
                CHECK(strstr(rep.data, cv.metacarpal ? "\"index_tip\":\"RightHandIndex5\""
                                                     : "HandIndex4\"") != NULL,
                      "%s: the tip joint is the tip: %s", label[i], rep.data);
        }
        shg_recording_free(r);
        shg_dbuf_clear(&b);
        shg_dbuf_clear(&rep);
    }
}

/* the project's own writer, every shipped rig, both hands */
static void test_own_rigs(void)
{
    static double a[T_SRC * SHG_NCHAN];
    source_motion(a, T_SRC);
    const char *rigs[] = {"shigusa", "vrm", "mixamo", "unity", "webxr"};
    for (int i = 0; i < 5; i++)
        for (int hand = 0; hand < 2; hand++) {
            shg_rig rig;
            shg_err e;
            char path[64];
            snprintf(path, sizeof path, "config/rigs/%s.rig", rigs[i]);
            CHECK(shg_rig_load(path, &rig, &e) == SHG_OK, "%s", e.msg);
            shg_dbuf b;
            shg_dbuf_init(&b, (size_t)1 << 26);
            shg_bvh_write_rig(a, T_SRC, 30, shg_skeleton_default(), &rig, hand, 0.01, 6, &b);
            /* webxr names have no side: say which hand it is */
            shg_recording *r = import_text(b.data, b.len, NULL, hand, NULL, &e);
            CHECK(r != NULL, "%s %s: %s", rigs[i], hand ? "left" : "right", e.msg);
            double d = r && r->nframes == T_SRC ? max_diff(r->frames, a, T_SRC) : 1e9;
            CHECK(d <= 0.01, "%s %s: %.2g degrees", rigs[i], hand ? "left" : "right", d);
            printf("  rig %-8s %-5s imported to within %.1e degrees\n", rigs[i],
                   hand ? "left" : "right", d);
            shg_recording_free(r);
            shg_dbuf_clear(&b);
        }
}

/* a map file for names no convention knows, and its errors */
static void test_map_file(void)
{
    static double a[T_SRC * SHG_NCHAN];
    source_motion(a, T_SRC);
    const char *fingers[5] = {"A", "B", "C", "D", "E"};
    conv cv = {"Base", "%.0sJ%s%d", fingers, 1, 0, 0, "ZXY", NULL, 30, 0, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 26);
    write_conv(&cv, a, T_SRC, &b);
    shg_err e;
    shg_recording *r = import_text(b.data, b.len, NULL, -1, NULL, &e);
    CHECK(r == NULL && strstr(e.msg, "no joint is named after a finger") &&
              strstr(e.msg, "--map"),
          "unknown names: %s", e.msg);
    shg_dbuf map;
    shg_dbuf_init(&map, 1 << 16);
    shg_dbuf_puts(&map, "# fixture\nhand Base\n");
    for (int j = 0; j < SHG_NJOINTS; j++)
        shg_dbuf_printf(&map, "%s J%s%d\n", shg_point_name(shg_point_of_joint(j)),
                        fingers[j / 3], 1 + j % 3);
    shg_dbuf_add(&map, "", 1);
    r = import_text(b.data, b.len, map.data, -1, NULL, &e);
    double d = r ? max_diff(r->frames, a, T_SRC) : 1e9;
    CHECK(r && d <= 0.01, "by the map: %.2g degrees (%s)", d, e.msg);
    shg_recording_free(r);
    struct {
        const char *map, *want;
        int line;
    } bad[] = {
        {"hand Base\nknuckle JA1\n", "unknown point 'knuckle'", 2},
        {"thumb_cmc NoSuchJoint\n", "no joint 'NoSuchJoint'", 1},
        {"thumb_cmc JA1 extra\n", "two words", 1},
        {"thumb_cmc JA1\n", "no joint for thumb_mcp", 0},
        {"thumb_cmc JA2\nthumb_mcp JA1\nthumb_ip JA3\nindex_mcp JB1\nindex_pip JB2\nindex_dip "
         "JB3\nmiddle_mcp JC1\nmiddle_pip JC2\nmiddle_dip JC3\nring_mcp JD1\nring_pip "
         "JD2\nring_dip JD3\nlittle_mcp JE1\nlittle_pip JE2\nlittle_dip JE3\n",
         "is not below", 0},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        r = import_text(b.data, b.len, bad[i].map, -1, NULL, &e);
        CHECK(r == NULL && strstr(e.msg, bad[i].want) && (!bad[i].line || e.line == bad[i].line),
              "map %zu: %s (line %d)", i, e.msg, e.line);
        shg_recording_free(r);
    }
    shg_dbuf_clear(&map);
    shg_dbuf_clear(&b);
}

/* a finger missing, two hands in a file, a hand the file lacks */
static void test_find_errors(void)
{
    static double a[T_SRC * SHG_NCHAN];
    source_motion(a, T_SRC);
    conv cv = {"RightHand", "%sHand%s%d", FINGERS_CAP, 1, 0, 0, "ZXY", NULL, 30, 0,
               {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 26);
    write_conv(&cv, a, T_SRC, &b);
    /* rename the ring finger away */
    char *text = strdup(b.data);
    for (char *p = text; (p = strstr(p, "Ring"));)
        memcpy(p, "Rink", 4);
    shg_err e;
    shg_recording *r = import_text(text, strlen(text), NULL, -1, NULL, &e);
    CHECK(r == NULL && strstr(e.msg, "right ring finger has 0 joints"), "%s", e.msg);
    r = import_text(b.data, b.len, NULL, SHG_HAND_LEFT, NULL, &e);
    CHECK(r == NULL && strstr(e.msg, "no left hand"), "%s", e.msg);
    free(text);
    shg_dbuf_clear(&b);
}

/* ---- label tracks ---------------------------------------------------- */

static shg_recording *blank(int T)
{
    shg_recording *r = NULL;
    shg_recording_new(T, 0, 30, &r);
    return r;
}

static int apply_text(const char *text, shg_lt_format f, const char *tier, shg_recording *r,
                      shg_err *e)
{
    shg_label_span *s = NULL;
    int n = 0;
    shg_err_clear(e);
    shg_status st = shg_labeltrack_parse(text, strlen(text), f, tier, &s, &n, e);
    if (!st)
        st = shg_labeltrack_apply(s, n, r, e);
    free(s);
    return st;
}

static void test_label_formats(void)
{
    shg_err e;
    shg_recording *r = blank(90);
    /* Audacity: tabs, seconds, a spectral line, CR LF */
    const char *aud = "0.000000\t1.000000\tg\r\n\\\t100.0\t2000.0\r\n1.000000\t2.016\tc\r\n"
                      "2.016\t3.0\tp\r\n";
    CHECK(apply_text(aud, SHG_LT_AUDACITY, NULL, r, &e) == SHG_OK, "%s", e.msg);
    CHECK(r->nseg == 3 && r->seg[0].end == 30 && r->seg[1].start == 30 && r->seg[1].end == 60 &&
              r->seg[2].end == 90 && !strcmp(r->seg[2].label, "p"),
          "audacity segments");
    /* HTK: 100 ns */
    const char *htk = "0 10000000 g\n10000000 20000000 c\n20000000 30000000 p\n";
    CHECK(apply_text(htk, SHG_LT_HTK, NULL, r, &e) == SHG_OK, "%s", e.msg);
    CHECK(r->nseg == 3 && r->seg[1].start == 30 && r->seg[2].start == 60, "htk segments");
    /* ELAN: two tiers, one chosen */
    const char *eaf =
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        "<ANNOTATION_DOCUMENT><HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\"/>\n"
        "<TIME_ORDER><TIME_SLOT TIME_SLOT_ID=\"ts1\" TIME_VALUE=\"0\"/>"
        "<TIME_SLOT TIME_SLOT_ID=\"ts2\" TIME_VALUE=\"1500\"/>"
        "<TIME_SLOT TIME_SLOT_ID=\"ts3\" TIME_VALUE=\"3000\"/></TIME_ORDER>\n"
        "<TIER TIER_ID=\"speech\"><ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID=\"a1\" "
        "TIME_SLOT_REF1=\"ts1\" TIME_SLOT_REF2=\"ts3\"><ANNOTATION_VALUE>hello</ANNOTATION_VALUE>"
        "</ALIGNABLE_ANNOTATION></ANNOTATION></TIER>\n"
        "<!-- the gestures -->\n"
        "<TIER TIER_ID=\"gesture\"><ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID=\"a2\" "
        "TIME_SLOT_REF1=\"ts1\" TIME_SLOT_REF2=\"ts2\"><ANNOTATION_VALUE> g </ANNOTATION_VALUE>"
        "</ALIGNABLE_ANNOTATION></ANNOTATION>\n<ANNOTATION><ALIGNABLE_ANNOTATION "
        "ANNOTATION_ID=\"a3\" TIME_SLOT_REF1=\"ts2\" TIME_SLOT_REF2=\"ts3\">"
        "<ANNOTATION_VALUE>p</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION></TIER>\n"
        "</ANNOTATION_DOCUMENT>\n";
    CHECK(apply_text(eaf, SHG_LT_ELAN, "gesture", r, &e) == SHG_OK, "%s", e.msg);
    CHECK(r->nseg == 2 && r->seg[0].end == 45 && !strcmp(r->seg[0].label, "g") &&
              !strcmp(r->seg[1].label, "p"),
          "elan segments");
    CHECK(apply_text(eaf, SHG_LT_ELAN, NULL, r, &e) == SHG_EINVAL &&
              strstr(e.msg, "'speech', 'gesture'"),
          "two tiers need a name: %s", e.msg);
    CHECK(apply_text(eaf, SHG_LT_ELAN, "words", r, &e) == SHG_ENOTFOUND &&
              strstr(e.msg, "no time-aligned tier 'words'"),
          "%s", e.msg);
    CHECK(shg_labeltrack_guess("x.eaf", "", 0) == SHG_LT_ELAN &&
              shg_labeltrack_guess(NULL, htk, strlen(htk)) == SHG_LT_HTK &&
              shg_labeltrack_guess(NULL, aud, strlen(aud)) == SHG_LT_AUDACITY &&
              shg_labeltrack_guess(NULL, eaf, strlen(eaf)) == SHG_LT_ELAN,
          "format guesses");
    shg_recording_free(r);
}

static void test_label_errors(void)
{
    struct {
        shg_lt_format f;
        const char *text, *want;
        int line;
    } bad[] = {
        {SHG_LT_AUDACITY, "0\t1\tg\n1.5\t3\tp\n", "a gap", 2},
        {SHG_LT_AUDACITY, "0\t1.5\tg\n1\t3\tp\n", "an overlap", 2},
        {SHG_LT_AUDACITY, "0\t1\tg\n1\t1\tc\n1\t3\tp\n", "a point label", 2},
        {SHG_LT_AUDACITY, "0\t3\tg-1\n", "is not 1 to 31 characters", 1},
        {SHG_LT_AUDACITY, "0\tone\tg\n", "must be numbers", 1},
        {SHG_LT_AUDACITY, "0 1 g\n", "START<TAB>END<TAB>LABEL", 1},
        {SHG_LT_AUDACITY, "0.5\t3\tg\n", "starts at 0.500", 1},
        {SHG_LT_AUDACITY, "0\t2\tg\n", "the motion lasts 3.000 s", 1},
        {SHG_LT_HTK, "0 1.5e7 g\n", "whole numbers of 100 ns", 1},
        {SHG_LT_HTK, "g\n", "START END LABEL", 1},
        {SHG_LT_HTK, "", "no labels", 0},
        {SHG_LT_ELAN, "<ANNOTATION_DOCUMENT><TIME_ORDER><TIME_SLOT TIME_SLOT_ID=\"t1\"/>"
                      "<TIME_SLOT TIME_SLOT_ID=\"t2\" TIME_VALUE=\"3000\"/></TIME_ORDER>\n<TIER "
                      "TIER_ID=\"g\"><ANNOTATION><ALIGNABLE_ANNOTATION TIME_SLOT_REF1=\"t1\" "
                      "TIME_SLOT_REF2=\"t2\"><ANNOTATION_VALUE>g</ANNOTATION_VALUE>"
                      "</ALIGNABLE_ANNOTATION></ANNOTATION></TIER></ANNOTATION_DOCUMENT>",
         "no TIME_VALUE", 2},
        {SHG_LT_ELAN, "<ANNOTATION_DOCUMENT><TIER TIER_ID=\"r\"><ANNOTATION><REF_ANNOTATION "
                      "ANNOTATION_REF=\"a1\"><ANNOTATION_VALUE>g</ANNOTATION_VALUE>"
                      "</REF_ANNOTATION></ANNOTATION></TIER></ANNOTATION_DOCUMENT>",
         "reference tier", 1},
        {SHG_LT_ELAN, "<ANNOTATION_DOCUMENT><TIER TIER_ID=\"g\"", "unterminated tag", 1},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        shg_recording *r = blank(90);
        shg_err e;
        int st = apply_text(bad[i].text, bad[i].f, bad[i].f == SHG_LT_ELAN && i == 12 ? "r" : NULL,
                            r, &e);
        CHECK(st != SHG_OK && strstr(e.msg, bad[i].want) &&
                  (!bad[i].line || e.line == bad[i].line),
              "label case %zu: '%s' (line %d), want '%s' on line %d", i, e.msg, e.line,
              bad[i].want, bad[i].line);
        CHECK(r->nseg == 0, "nothing applied on error");
        shg_recording_free(r);
    }
}

/* ---- glove rows -------------------------------------------------------- */

/* An ELAN file of n annotations, each after its own TIME_SLOT (the layout
 * that made the parser sort the slots once per annotation, #31.5), padded
 * with a comment to at least pad bytes. */
static char *elan_interleaved(int n, size_t pad, size_t *len)
{
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 28);
    shg_dbuf_puts(&b, "<ANNOTATION_DOCUMENT><HEADER TIME_UNITS=\"milliseconds\"/><TIME_ORDER>"
                      "<TIME_SLOT TIME_SLOT_ID=\"ts1\" TIME_VALUE=\"0\"/></TIME_ORDER>"
                      "<TIER TIER_ID=\"gesture\">\n");
    for (int i = 0; i < n; i++)
        shg_dbuf_printf(&b,
                        "<TIME_SLOT TIME_SLOT_ID=\"ts%d\" TIME_VALUE=\"%d\"/>\n<ANNOTATION>"
                        "<ALIGNABLE_ANNOTATION ANNOTATION_ID=\"a%d\" TIME_SLOT_REF1=\"ts%d\" "
                        "TIME_SLOT_REF2=\"ts%d\"><ANNOTATION_VALUE>%c</ANNOTATION_VALUE>"
                        "</ALIGNABLE_ANNOTATION></ANNOTATION>\n",
                        i + 2, (i + 1) * 100, i + 1, i + 1, i + 2, "gcp"[i % 3]);
    shg_dbuf_puts(&b, "</TIER><!--");
    while (b.len + 4 < pad)
        shg_dbuf_puts(&b, " ");
    shg_dbuf_puts(&b, "--></ANNOTATION_DOCUMENT>\n");
    return shg_dbuf_take(&b, len);
}

static double elan_seconds(const char *text, size_t len, int want)
{
    double best = INFINITY;
    for (int rep = 0; rep < 3; rep++) {
        struct timespec a, z;
        clock_gettime(CLOCK_MONOTONIC, &a);
        shg_label_span *s = NULL;
        int n = 0;
        shg_err e;
        shg_err_clear(&e);
        shg_status st = shg_labeltrack_parse(text, len, SHG_LT_ELAN, NULL, &s, &n, &e);
        clock_gettime(CLOCK_MONOTONIC, &z);
        CHECK(st == SHG_OK && n == want, "%d annotations: %d read, %s", want, n, e.msg);
        if (n == want && s && s[want - 1].start > 0)
            CHECK_NEAR(s[want - 1].end, want * 0.1, 1e-9);
        free(s);
        best = fmin(best, (double)(z.tv_sec - a.tv_sec) + (z.tv_nsec - a.tv_nsec) * 1e-9);
    }
    return best;
}

/* #31.5: ELAN parsing is linear in the annotations, whatever their layout
 * (the slots were re-sorted for each annotation after a slot: 2 000 /
 * 16 000 annotations took 0.05 / 3.8 s, a ratio of 70).  The file of
 * 2 000 is padded to the size of the other: unpadded, 0.46 MB stay in the
 * caches and 3.8 MB do not, which alone makes the ratio of a linear parse
 * about 9 on this machine. */
static void test_elan_linear(void)
{
    size_t l1, l2;
    char *big = elan_interleaved(16000, 0, &l2), *small = elan_interleaved(2000, l2, &l1);
    double t1 = elan_seconds(small, l1, 2000), t2 = elan_seconds(big, l2, 16000);
    printf("  ELAN, a slot before each annotation, %zu and %zu bytes: 2000 in %.4f s, 16000 in "
           "%.4f s (x%.1f)\n",
           l1, l2, t1, t2, t2 / t1);
    CHECK(t2 / t1 <= 10, "16 000 annotations cost %.1f times 2 000 (at most 10: linear is 8)",
          t2 / t1);
    free(small);
    free(big);
}

static void test_glove(void)
{
    const char *map = "# fixture\nfps 24\ncolumns 4\ndecimal ,\nseparator auto\n"
                      "index_mcp_x 1 -57.29577951308232\nmiddle_pip_x 2 -57.29577951308232 5\n"
                      "thumb_cmc_z 3 10\n";
    shg_glove_map m;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_glove_map_parse(map, strlen(map), &m, &e) == SHG_OK, "%s", e.msg);
    const char *rows = "0 : -0,5 : -1 : 0,25\r\n1 : -0,6 : -1,2 : 0,5\r\n";
    shg_recording *r = NULL;
    CHECK(shg_glove_read(rows, strlen(rows), &m, &r, &e) == SHG_OK, "%s", e.msg);
    if (r) {
        int ix = shg_channel_find("index_mcp_x"), mp = shg_channel_find("middle_pip_x"),
            tz = shg_channel_find("thumb_cmc_z");
        CHECK(r->nframes == 2 && fabs(r->fps - 24) < 1e-12, "2 rows at 24 fps");
        CHECK_NEAR(r->frames[ix], 28.64788975654116, 1e-9);
        CHECK_NEAR(r->frames[SHG_NCHAN + mp], 1.2 * 57.29577951308232 + 5, 1e-9);
        CHECK_NEAR(r->frames[tz], 2.5, 1e-12);
        CHECK(r->frames[shg_channel_find("ring_mcp_x")] == 0, "unmapped channels rest at 0");
    }
    shg_recording_free(r);
    struct {
        const char *rows, *want;
        int line;
    } bad[] = {
        {"0 : 1 : 2\n", "3 values, the map says 4", 1},
        {"0 : 1 : 2 : 3\n0 : * : 2 : 3\n", "column 1: '*' is not a number", 2},
        {"0 : 1 : 2 : 3 : 4\n", "more than 4 values", 1},
        {"0 : 1 : 20000 : 3\n", "beyond one turn", 1},
        {"", "no rows", 0},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        r = NULL;
        shg_err_clear(&e);
        CHECK(shg_glove_read(bad[i].rows, strlen(bad[i].rows), &m, &r, &e) != SHG_OK &&
                  strstr(e.msg, bad[i].want) && (!bad[i].line || e.line == bad[i].line),
              "glove rows %zu: %s", i, e.msg);
        shg_recording_free(r);
    }
    const char *bad_maps[][2] = {{"columns 4\nindex_mcp_x 0 1\n", "needs 'fps RATE'"},
                                 {"fps 24\ncolumns 4\nindex_mcp_x 9 1\n", "reads column 9 of 4"},
                                 {"fps 24\ncolumns 4\nknuckle 0 1\n", "unknown setting"},
                                 {"fps 24\ncolumns 4\ndecimal ,\nseparator ,\nindex_mcp_x 0 1\n",
                                  "decimal comma"},
                                 {"fps 24\ncolumns 4\n", "names no channel"}};
    for (int i = 0; i < 5; i++) {
        shg_err_clear(&e);
        CHECK(shg_glove_map_parse(bad_maps[i][0], strlen(bad_maps[i][0]), &m, &e) != SHG_OK &&
                  strstr(e.msg, bad_maps[i][1]),
              "glove map %d: %s", i, e.msg);
    }
    /* the shipped CyberGlove map parses */
    FILE *f = fopen("config/import/cyberglove22.glove", "rb");
    CHECK(f != NULL, "config/import/cyberglove22.glove");
    if (f) {
        char buf[8192];
        size_t n = fread(buf, 1, sizeof buf, f);
        fclose(f);
        CHECK(shg_glove_map_parse(buf, n, &m, &e) == SHG_OK && m.columns == 22, "%s", e.msg);
    }
}

/* the whole import with labels; a label error names the label file */
static void test_import_with_labels(void)
{
    static double a[T_SRC * SHG_NCHAN];
    source_motion(a, T_SRC);
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 26);
    shg_bvh_write_frames(a, T_SRC, 30, shg_skeleton_default(), 6, &b);
    shg_import_opts o;
    shg_import_default(&o);
    o.labels = "0\t1\tg\n1\t2\tp\n";
    o.labels_len = strlen(o.labels);
    o.labels_name = "take1.txt";
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_import(b.data, b.len, &o, &r, NULL, &e) == SHG_OK, "%s", e.msg);
    CHECK(r && r->nseg == 2 && r->seg[1].end == T_SRC && shg_recording_check(r, &e) == SHG_OK,
          "a valid labelled recording: %s", e.msg);
    shg_recording_free(r);
    o.labels = "0\t1\tg\n1.5\t2\tp\n";
    o.labels_len = strlen(o.labels);
    r = NULL;
    CHECK(shg_import(b.data, b.len, &o, &r, NULL, &e) != SHG_OK &&
              !strncmp(e.msg, "take1.txt: line 2: a gap", 24),
          "%s", e.msg);
    /* bounded: the output frames (a daemon's max_frames), the source rate */
    o.labels = NULL;
    o.max_frames = 59;
    shg_err_clear(&e);
    CHECK(shg_import(b.data, b.len, &o, &r, NULL, &e) == SHG_ELIMIT &&
              strstr(e.msg, "60 frames at 30 fps are more than 59"),
          "%s", e.msg);
    o.max_frames = 0;
    char *slow = strdup(b.data);
    char *ft = strstr(slow, "Frame Time: ");
    CHECK(ft != NULL, "frame time line");
    if (ft) {
        memcpy(ft, "Frame Time: 9999", 16); /* the first digits: about 10^4 s a frame */
        shg_err_clear(&e);
        CHECK(shg_import(slow, strlen(slow), &o, &r, NULL, &e) == SHG_EINVAL &&
                  strstr(e.msg, "is not a capture rate"),
              "%s", e.msg);
    }
    free(slow);
    shg_dbuf_clear(&b);
}

/* real recordings (../shared/data/real), when present */
static void test_real_bvh(void)
{
    const char *dir = getenv("SHG_REAL_DATA") ? getenv("SHG_REAL_DATA") : "../shared/data/real";
    char path[512];
    snprintf(path, sizeof path, "%s/rosemotion_bvh/test_output.bvh", dir);
    FILE *f = fopen(path, "rb");
    if (!f) {
        CHECK_SKIP("%s is absent", path);
        return;
    }
    fclose(f);
    const char *files[] = {"rosemotion_bvh/test_output.bvh", "rosemotion_bvh/test_c3d_output.bvh",
                           "rosemotion_bvh/RobinR0217_10_2018_09_10_20.bvh",
                           "manipnet_zxy30/manipnet_cup1_rightHand_zxy30.bvh"};
    for (int i = 0; i < 4; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        shg_bvh *b = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_bvh_load(path, &b, &e) == SHG_OK, "%s", e.msg);
        if (!b)
            continue;
        shg_retarget_map m;
        CHECK(shg_retarget_find(b, NULL, 0, -1, &m, &e) == SHG_OK, "%s: %s", files[i], e.msg);
        shg_recording *r = NULL;
        CHECK(shg_retarget_run(b, &m, 30, &r, &e) == SHG_OK, "%s: %s", files[i], e.msg);
        if (r) {
            CHECK(shg_recording_check(r, &e) == SHG_OK || r->nseg == 0, "%s", e.msg);
            int outside = 0;
            for (int t = 0; t < r->nframes; t++)
                for (int c = 0; c < SHG_NCHAN; c++)
                    outside += !isfinite(r->frames[t * SHG_NCHAN + c]) ||
                               fabs(r->frames[t * SHG_NCHAN + c]) > 180;
            CHECK(outside == 0, "%s: %d angles not finite or past 180 degrees", files[i], outside);
            printf("  %s: %d frames at %.2f fps -> %d at 30\n", files[i], b->nframes,
                   1 / b->frame_time, r->nframes);
        }
        shg_recording_free(r);
        shg_bvh_free(b);
    }
}

CHECK_MAIN("import", T(test_conventions), T(test_elan_linear), T(test_own_rigs), T(test_map_file), T(test_find_errors),
           T(test_label_formats), T(test_label_errors), T(test_glove), T(test_import_with_labels),
           T(test_real_bvh))
