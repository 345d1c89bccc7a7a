/* test_fuzz_parsers.c - every parser under hostile bytes (issue #11).
 *
 * One target per parser: the synthesis request body, the recording JSON,
 * BVH, the model file, the config file, question sets, windows, text
 * matrices, label strings, the synthesis query, the Accept header and the
 * /v1/train body.  The contract of each:
 * it returns success with an object that passes its own invariants, or an
 * error with a message; it never crashes, leaks or reads out of bounds.
 *
 * Built with clang -fsanitize=fuzzer -DSHG_FUZZ_TARGET=NAME (make fuzz),
 * one libFuzzer binary per target, seeds in tests/fuzz/NAME/.  In make
 * check it replays every target's seeds and 3000 deterministic mutations
 * of them (byte flips, token insertions, deletions, splices), under ASan
 * and UBSan in make asan. */
#include <dirent.h>
#include <jansson.h>

#include "bvh.h"
#include "check.h"
#include "avatar.h"
#include "rig.h"
#include "glove.h"
#include "import.h"
#include "labeltrack.h"
#include "retarget.h"
#include "config.h"
#include "deltas.h"
#include "model.h"
#include "question.h"
#include "recording.h"
#include "request.h"
#include "shape_json.h"
#include "shapes.h"
#include "rng.h"
#include "synth.h"
#include "timeline.h"

/* A NUL-terminated copy (for the parsers that take C strings). */
static char *cstr(const unsigned char *d, size_t n)
{
    char *s = malloc(n + 1);
    if (s) {
        memcpy(s, d, n);
        s[n] = '\0';
    }
    return s;
}

static int err_ok(shg_status st, const shg_err *e)
{
    return st == SHG_OK || e->msg[0] != '\0';
}

static int f_recording(const unsigned char *d, size_t n)
{
    shg_rec_limits lim = {5000, 500};
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_recording_parse((const char *)d, n, &lim, &r, &e);
    int ok = err_ok(st, &e);
    if (st == SHG_OK) {
        ok &= shg_recording_check(r, &e) == SHG_OK && r->nframes <= 5000;
        shg_dbuf b; /* what it parsed writes back and parses again */
        shg_dbuf_init(&b, 1 << 24);
        shg_recording *r2 = NULL;
        ok &= shg_recording_to_json(r, 6, &b) == SHG_OK &&
              shg_recording_parse(b.data, b.len, &lim, &r2, &e) == SHG_OK &&
              r2->nframes == r->nframes && r2->nseg == r->nseg;
        shg_recording_free(r2);
        shg_dbuf_clear(&b);
    }
    shg_recording_free(r);
    return ok;
}

static int f_bvh(const unsigned char *d, size_t n)
{
    shg_bvh *b = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_bvh_parse((const char *)d, n, &b, &e);
    shg_bvh_free(b);
    return err_ok(st, &e);
}

static int f_model(const unsigned char *d, size_t n)
{
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_model_parse(d, n, &m, &e);
    int ok = err_ok(st, &e);
    if (st == SHG_OK) { /* a model that loads can describe itself */
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 24);
        ok &= shg_model_info_json(m, &b) == SHG_OK && b.len > 0;
        shg_dbuf_clear(&b);
    }
    shg_model_free(m);
    return ok;
}

static int f_config(const unsigned char *d, size_t n)
{
    shg_config c;
    shg_config_defaults(&c);
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_config_parse(&c, (const char *)d, n, "fuzz.conf", &e);
    int ok = err_ok(st, &e) && c.port >= 0 && c.port <= 65535;
    shg_dbuf b; /* a valid configuration prints */
    shg_dbuf_init(&b, 1 << 20);
    ok &= shg_config_print(&c, &b) == SHG_OK;
    shg_dbuf_clear(&b);
    return ok;
}

static int f_questions(const unsigned char *d, size_t n)
{
    shg_qset *q = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_qset_parse((const char *)d, n, &q, &e);
    shg_qset_free(q);
    return err_ok(st, &e);
}

/* a shape table: parsed or refused with a message; a parsed one writes
 * back to the same table and every shape's pose is finite */
static int f_shapes(const unsigned char *d, size_t n)
{
    shg_shapes *t = NULL, *t2 = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_shapes_parse((const char *)d, n, &t, &e);
    int ok = err_ok(st, &e);
    if (!st) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 22);
        ok &= shg_shapes_write(t, &b) == SHG_OK &&
              shg_shapes_parse(b.data, b.len, &t2, &e) == SHG_OK && t2->n == t->n;
        for (int i = 0; ok && i < t->n; i++) {
            ok &= !strcmp(t->v[i].code, t2->v[i].code);
            double pose[SHG_NCHAN];
            shg_shape_pose(&t->v[i], pose);
            for (int c = 0; c < SHG_NCHAN; c++)
                ok &= isfinite(pose[c]);
        }
        shg_dbuf_clear(&b);
    }
    shg_shapes_free(t);
    shg_shapes_free(t2);
    return ok;
}

/* a request's "shapes": a table, or a problem with a status and a pointer
 * under /shapes */
static int f_shapesjson(const unsigned char *d, size_t n)
{
    json_t *v = json_loadb((const char *)d, n, JSON_DECODE_ANY, NULL);
    if (!v)
        return 1;
    shg_shapes *t = NULL;
    shg_problem p;
    int rc = shg_shapes_from_json(v, &t, &p);
    int ok = rc ? (rc >= 400 && rc < 600 && !t && !strncmp(p.pointer, "/shapes", 7))
                : (t != NULL && t->n <= SHG_REQ_SHAPES_MAX);
    for (int i = 0; ok && t && i < t->n; i++)
        ok &= strlen(t->v[i].code) == SHG_SHAPE_SLOTS;
    shg_shapes_free(t);
    json_decref(v);
    return ok;
}

/* a rig file: parsed or refused with a message; a parsed one gives every
 * point a bone name and proper rotation frames */
static int f_rig(const unsigned char *d, size_t n)
{
    shg_rig r;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_rig_parse((const char *)d, n, &r, &e);
    if (st == SHG_OK) {
        char nb[SHG_RIG_NAME_MAX];
        for (int h = 0; h < 2; h++) {
            for (int p = 0; p < SHG_NPOINTS; p++)
                if (!shg_rig_bone(&r, h, p, nb)[0])
                    return 0;
            double q[4], z[3] = {10, 20, 30};
            shg_rig_joint(&r, h, z, q, NULL);
            if (!(fabs(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1) < 1e-9))
                return 0;
        }
    }
    return err_ok(st, &e);
}

/* an avatar's glTF skeleton (.gltf JSON or a GLB): read or refused with a
 * message; one read is applied to the vrm rig's names (found or refused
 * with a message), and every rest rotation it sets is a unit quaternion */
static int f_avatar(const unsigned char *d, size_t n)
{
    shg_avatar a;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_avatar_parse(d, n, &a, &e);
    if (st != SHG_OK) { /* inspect --skeleton refuses it too, with a message */
        shg_dbuf j;
        shg_dbuf_init(&j, SHG_AVATAR_MAX_JSON);
        shg_err e2;
        shg_err_clear(&e2);
        shg_status st2 = shg_avatar_skeleton_json(d, n, &j, &e2);
        int refused = st2 != SHG_OK && err_ok(st2, &e2) && j.len == 0;
        shg_dbuf_clear(&j);
        return err_ok(st, &e) && refused;
    }
    int ok = a.n > 0;
    /* what inspect --skeleton prints reads back to the same world rest pose */
    shg_dbuf j;
    shg_dbuf_init(&j, SHG_AVATAR_MAX_JSON);
    shg_avatar b;
    ok &= shg_avatar_skeleton_json(d, n, &j, &e) == SHG_OK &&
          shg_avatar_parse(j.data, j.len, &b, &e) == SHG_OK;
    if (ok) {
        ok = b.n == a.n;
        for (int k = 0; ok && k < a.n; k++)
            ok = !strcmp(a.v[k].name, b.v[k].name) && a.v[k].parent == b.v[k].parent &&
                 (isnan(a.v[k].rot[0]) ? isnan(b.v[k].rot[0])
                                       : !memcmp(a.v[k].rot, b.v[k].rot, sizeof a.v[k].rot)) &&
                 !memcmp(a.v[k].pos, b.v[k].pos, sizeof a.v[k].pos);
        ok &= !memcmp(a.humanoid, b.humanoid, sizeof a.humanoid);
        shg_avatar_free(&b);
    }
    shg_dbuf_clear(&j);
    shg_rig r;
    shg_err e2;
    shg_err_clear(&e2);
    if (ok && shg_rig_load("config/rigs/vrm.rig", &r, &e2) == SHG_OK) {
        st = shg_rig_apply_avatar(&r, &a, 0, &e2);
        ok = err_ok(st, &e2);
        for (int h = 0; ok && st == SHG_OK && h < 2; h++)
            for (int p = 0; p < SHG_NPOINTS; p++) {
                const double *q = r.rest[h][p];
                ok &= fabs(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1) < 1e-9;
            }
    }
    shg_avatar_free(&a);
    return ok;
}

static int f_windows(const unsigned char *d, size_t n)
{
    char *s = cstr(d, n);
    if (!s)
        return 1;
    shg_windows w;
    shg_windows_default(&w);
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_windows_parse(&w, 1 + (n & 1), s, &e);
    free(s);
    return err_ok(st, &e);
}

static int f_matrix(const unsigned char *d, size_t n)
{
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_recording_parse_matrix((const char *)d, n, 30, &r, &e);
    int ok = err_ok(st, &e) && (st != SHG_OK || r->nframes >= 1);
    shg_recording_free(r);
    return ok;
}

/* The timeline of parsed labels (lengths from their names): contiguous
 * segments of a frame or more from frame 0, at most two a label, the
 * labels in order, strokes inside their segments; or a message. */
static int timeline_ok(const shg_synth_label *l, int k)
{
    shg_tl_len len[100];
    shg_tl_seg seg[200];
    for (int i = 0; i < k; i++) {
        len[i].natural = 1 + (unsigned char)l[i].label[0] % 40;
        len[i].arrive = len[i].natural / 3;
    }
    int ns = 0;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_timeline_plan(l, k, len, 30, 12, l[0].label[0] & 1, seg, &ns, &e);
    if (st)
        return err_ok(st, &e);
    int ok = ns >= k && ns <= 2 * k, next = 0, at = 0;
    for (int i = 0; ok && i < ns; i++) {
        ok = seg[i].first == at && seg[i].end > seg[i].first &&
             (seg[i].stroke < 0 || (seg[i].stroke >= seg[i].first && seg[i].stroke < seg[i].end));
        if (seg[i].kind == SHG_TL_LABEL)
            ok = ok && seg[i].src == next++;
        at = seg[i].end;
    }
    return ok && next == k;
}

static int f_labels(const unsigned char *d, size_t n)
{
    char *s = cstr(d, n);
    if (!s)
        return 1;
    shg_synth_label *l = NULL;
    int k = 0;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_labels_parse(s, 100, &l, &k, &e);
    int ok = err_ok(st, &e) && (st != SHG_OK || (k >= 1 && k <= 100));
    for (int i = 0; st == SHG_OK && i < k; i++)
        ok &= shg_label_valid(l[i].label);
    if (st == SHG_OK)
        ok &= timeline_ok(l, k);
    free(l);
    free(s);
    return ok;
}

/* A problem is valid printable-ASCII JSON with a 4xx/5xx status. */
static int problem_ok(const shg_problem *p)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    shg_problem_write(p, &b);
    int ok = p->status >= 400 && p->status < 600;
    for (size_t k = 0; k < b.len; k++)
        ok &= (unsigned char)b.data[k] < 0x80 &&
              ((unsigned char)b.data[k] >= 0x20 || b.data[k] == '\n');
    json_t *j = json_loadb(b.data, b.len, 0, NULL);
    ok &= j != NULL;
    json_decref(j);
    shg_dbuf_clear(&b);
    return ok;
}

/* The query's six values, separated by NUL bytes in the input. */
static int f_query(const unsigned char *d, size_t n)
{
    char *s = malloc(n + 7);
    if (!s)
        return 1;
    memcpy(s, d, n);
    memset(s + n, 0, 7);
    const char *v[6];
    size_t at = 0;
    for (int i = 0; i < 6; i++) {
        v[i] = at <= n ? s + at : NULL;
        if (v[i] && (d[0] & (1u << i))) /* some absent, as a query may omit them */
            v[i] = NULL;
        at += strlen(s + (at <= n ? at : n)) + 1;
    }
    static const shg_request_limits lim = {50, 10, 10000, 4};
    shg_synth_request r;
    shg_problem p;
    int st = shg_request_parse_query(v[0], v[1], v[2], v[3], v[4], v[5], &lim, NULL, &r, &p);
    int ok = 1;
    if (st == 0) {
        ok = r.n >= 1 && r.n <= 50;
        shg_synth_request_clear(&r);
    } else {
        ok = problem_ok(&p);
    }
    free(s);
    return ok;
}

static int f_accept(const unsigned char *d, size_t n)
{
    char *s = cstr(d, n);
    if (!s)
        return 1;
    shg_format f = SHG_FMT_JSON;
    int r = shg_accept_format(s, &f);
    free(s);
    return r == 0 || r == 1;
}

static int f_train(const unsigned char *d, size_t n)
{
    shg_train_request t;
    shg_problem p;
    int st = shg_request_parse_train((const char *)d, n, &t, &p);
    int ok = 1;
    if (st == 0) {
        ok = t.mdl >= 0 && t.mdl <= 1000 && t.nids >= 0 && t.nids <= SHG_TRAIN_IDS_MAX;
        for (int i = 0; ok && i < t.nids; i++) /* each id once */
            for (int k = i + 1; ok && k < t.nids && k < i + 50; k++)
                ok = strcmp(t.ids[i], t.ids[k]) != 0;
        shg_train_request_clear(&t);
    } else {
        ok = problem_ok(&p);
    }
    return ok;
}

/* The synthesis request body: a job within the limits, or a problem. */
static int f_proto(const unsigned char *d, size_t n)
{
    static const shg_request_limits lim = {50, 10, 10000, 4};
    shg_synth_request r;
    shg_problem p;
    int st = shg_request_parse_synth((const char *)d, n, "application/json", "*/*", &lim, NULL,
                                     &r, &p);
    if (st != 0)
        return problem_ok(&p);
    int ok = r.n >= 1 && r.n <= 50 && r.labels != NULL;
    for (int i = 0; ok && i < r.n; i++)
        ok = shg_label_valid(r.labels[i].label) && r.labels[i].seconds >= 0 &&
             r.labels[i].seconds <= 10;
    shg_synth_request_clear(&r);
    return ok;
}

/* a label track: parsed spans are well-formed; applied to 90 frames they
 * give contiguous segments covering them, or a message */
static int label_track(const unsigned char *d, size_t n, shg_lt_format f)
{
    shg_label_span *sp = NULL;
    int k = 0;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_labeltrack_parse((const char *)d, n, f, NULL, &sp, &k, &e);
    int ok = err_ok(st, &e);
    for (int i = 0; st == SHG_OK && i < k; i++)
        ok &= sp[i].end > sp[i].start && sp[i].start >= 0 && shg_label_valid(sp[i].label);
    if (st == SHG_OK) {
        shg_recording *r = NULL;
        shg_recording_new(90, 0, 30, &r);
        shg_err_clear(&e);
        st = shg_labeltrack_apply(sp, k, r, &e);
        ok &= err_ok(st, &e);
        if (st == SHG_OK) {
            ok &= r->nseg == k && r->seg[0].start == 0 && r->seg[k - 1].end == 90;
            for (int i = 1; i < r->nseg; i++)
                ok &= r->seg[i].start == r->seg[i - 1].end && r->seg[i].end > r->seg[i].start;
        }
        shg_recording_free(r);
    }
    free(sp);
    return ok;
}
static int f_audacity(const unsigned char *d, size_t n)
{
    return label_track(d, n, SHG_LT_AUDACITY);
}
static int f_htk(const unsigned char *d, size_t n)
{
    return label_track(d, n, SHG_LT_HTK);
}
static int f_elan(const unsigned char *d, size_t n)
{
    return label_track(d, n, SHG_LT_ELAN);
}

/* a BVH joint map against a fixed hand (shigusa's own, 3 frames): found
 * and converted to finite angles, or refused with a message */
static int f_importmap(const unsigned char *d, size_t n)
{
    static shg_bvh *b;
    if (!b) {
        double a[3 * SHG_NCHAN] = {0};
        for (int i = 0; i < 3 * SHG_NCHAN; i++)
            a[i] = (i % 7) * 3.0;
        shg_dbuf t;
        shg_dbuf_init(&t, 1 << 20);
        shg_bvh_write_frames(a, 3, 30, shg_skeleton_default(), 4, &t);
        shg_err e0;
        if (shg_bvh_parse(t.data, t.len, &b, &e0))
            return 0;
        shg_dbuf_clear(&t);
    }
    shg_retarget_map m;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_retarget_find(b, (const char *)d, n, -1, &m, &e);
    int ok = err_ok(st, &e);
    if (st == SHG_OK) {
        shg_recording *r = NULL;
        st = shg_retarget_run(b, &m, 30, &r, &e);
        ok &= st == SHG_OK && r && r->nframes == 3;
        for (int i = 0; r && i < 3 * SHG_NCHAN; i++)
            ok &= isfinite(r->frames[i]);
        shg_recording_free(r);
    }
    return ok;
}

/* a glove map, then (after a line "%%") rows: finite angles within one
 * turn, or a message */
static int f_glove(const unsigned char *d, size_t n)
{
    const char *s = (const char *)d, *cut = NULL;
    for (size_t i = 0; i + 4 <= n && !cut; i++)
        if (!memcmp(s + i, "\n%%\n", 4))
            cut = s + i;
    size_t mlen = cut ? (size_t)(cut - s) : n;
    shg_glove_map m;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_glove_map_parse(s, mlen, &m, &e);
    int ok = err_ok(st, &e);
    if (st == SHG_OK && cut) {
        shg_recording *r = NULL;
        shg_err_clear(&e);
        st = shg_glove_read(cut + 4, n - mlen - 4, &m, &r, &e);
        ok &= err_ok(st, &e);
        for (int i = 0; st == SHG_OK && i < r->nframes * SHG_NCHAN; i++)
            ok &= isfinite(r->frames[i]) && fabs(r->frames[i]) <= SHG_ANGLE_ABS_MAX;
        /* resampled while read (an output rate from the input's length):
         * the frames of reading, then resampling, to the bit, or the
         * frame limit; the same error as reading otherwise */
        double fps = 1 + (double)(n % 240);
        long max_frames = 1 + (long)(n % 997);
        shg_recording *a = NULL, *want = NULL;
        long rows = 0;
        shg_err_clear(&e);
        shg_status sa = shg_glove_read_at(cut + 4, n - mlen - 4, &m, fps, max_frames, &a, &rows, &e);
        ok &= err_ok(sa, &e);
        if (st != SHG_OK) {
            ok &= sa == st || sa == SHG_ELIMIT;
        } else {
            shg_status sw = shg_recording_resample(r, fps, &want);
            long count = shg_resample_count(r->nframes, m.fps, fps);
            if (count > max_frames)
                ok &= sa == SHG_ELIMIT;
            else
                ok &= sw == SHG_OK && sa == SHG_OK && rows == r->nframes &&
                      a->nframes == want->nframes && fabs(a->fps - fps) < 1e-12 &&
                      !memcmp(a->frames, want->frames,
                              (size_t)a->nframes * SHG_NCHAN * sizeof *a->frames);
        }
        shg_recording_free(a);
        shg_recording_free(want);
        shg_recording_free(r);
    }
    return ok;
}

/* shg_import whole: a capture (a BVH, or glove rows when the input starts
 * with a glove map's "fps"), then after "%%" lines its map (BVH joint map
 * or glove map) and its label track: a recording that passes the corpus
 * check, or a message */
static int f_import(const unsigned char *d, size_t n)
{
    const char *s = (const char *)d, *cut[2] = {NULL, NULL};
    int k = 0;
    for (size_t i = 0; i + 4 <= n && k < 2; i++)
        if (!memcmp(s + i, "\n%%\n", 4)) {
            cut[k++] = s + i;
            i += 3;
        }
    if (k < 2)
        return 1; /* not the shape this target reads */
    size_t l0 = (size_t)(cut[0] - s), l1 = (size_t)(cut[1] - cut[0] - 4);
    const char *map = cut[0] + 4, *labels = cut[1] + 4;
    size_t l2 = n - (size_t)(labels - s);
    shg_import_opts o;
    shg_import_default(&o);
    o.max_frames = 5000;
    int glove = l1 >= 3 && !memcmp(map, "fps", 3);
    if (glove) {
        o.glove = map;
        o.glove_len = l1;
    } else if (l1) {
        o.map = map;
        o.map_len = l1;
    }
    o.labels = labels;
    o.labels_len = l2;
    o.labels_name = "labels.txt";
    o.fps = 1 + (double)(n % 120);
    shg_recording *r = NULL;
    shg_dbuf rep;
    shg_dbuf_init(&rep, 1 << 20);
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_import(s, l0, &o, &r, &rep, &e);
    int ok = err_ok(st, &e);
    if (st == SHG_OK) {
        shg_err e2;
        ok &= r->nframes <= o.max_frames && shg_recording_check(r, &e2) == SHG_OK;
        ok &= rep.len > 0 && rep.data[0] == '{';
    }
    shg_dbuf_clear(&rep);
    shg_recording_free(r);
    return ok;
}

typedef struct {
    const char *name;
    int (*fn)(const unsigned char *, size_t);
} target;

/* The input in a buffer of exactly its size, as libFuzzer gives it, so
 * that ASan sees a read one byte past the end. */
static int run_exact(const target *t, const unsigned char *d, size_t n)
{
    unsigned char *x = malloc(n ? n : 1);
    if (!x)
        return 1;
    memcpy(x, d, n);
    int ok = t->fn(x, n);
    free(x);
    return ok;
}

static const target targets[] = {
    {"proto", f_proto},         {"recording", f_recording}, {"bvh", f_bvh},           {"model", f_model},
    {"config", f_config},       {"questions", f_questions}, {"windows", f_windows},
    {"matrix", f_matrix},       {"labels", f_labels},     {"query", f_query},
    {"accept", f_accept},       {"train", f_train},       {"rig", f_rig},
    {"audacity", f_audacity},   {"htk", f_htk},           {"elan", f_elan},
    {"importmap", f_importmap}, {"glove", f_glove},         {"import", f_import},
    {"shapes", f_shapes},       {"shapesjson", f_shapesjson}, {"avatar", f_avatar},
};
#define NTARGETS ((int)(sizeof targets / sizeof targets[0]))

#ifdef SHG_FUZZ_TARGET
#define STR2(x) #x
#define STR(x) STR2(x)
int LLVMFuzzerTestOneInput(const unsigned char *data, size_t len);
int LLVMFuzzerTestOneInput(const unsigned char *data, size_t len)
{
    static const target *t;
    if (!t)
        for (int i = 0; i < NTARGETS; i++)
            if (!strcmp(targets[i].name, STR(SHG_FUZZ_TARGET)))
                t = &targets[i];
    if (!t || !t->fn(data, len))
        __builtin_trap();
    return 0;
}
#else

#define MAXSEED 8
#define SEEDCAP (1 << 17)

static int load_seeds(const char *name, unsigned char **seeds, size_t *lens)
{
    char dir[256];
    snprintf(dir, sizeof dir, "tests/fuzz/%s", name);
    DIR *d = opendir(dir);
    struct dirent *de;
    int n = 0;
    while (d && (de = readdir(d)) && n < MAXSEED) {
        if (de->d_name[0] == '.')
            continue;
        char path[600];
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        FILE *f = fopen(path, "rb");
        if (!f)
            continue;
        seeds[n] = malloc(SEEDCAP);
        lens[n] = fread(seeds[n], 1, SEEDCAP, f);
        fclose(f);
        n++;
    }
    if (d)
        closedir(d);
    return n;
}

static void test_every_parser(void)
{
    static const char tokens[][8] = {"{", "}", "[", "]", "\"", ":", ",", "null", "1e999", "-0",
                                     "\n", "\\", "\xff", "=", "#", " ", "0", "-", "{*", "1e308"};
    shg_rng rng;
    shg_rng_seed(&rng, 2026);
    unsigned char *buf = malloc(SEEDCAP + 64);
    for (int t = 0; t < NTARGETS; t++) {
        unsigned char *seeds[MAXSEED];
        size_t lens[MAXSEED];
        int ns = load_seeds(targets[t].name, seeds, lens);
        CHECK(ns >= 1, "%s: seeds in tests/fuzz/%s", targets[t].name, targets[t].name);
        int bad = 0;
        for (int i = 0; i < ns; i++)
            bad += !run_exact(&targets[t], seeds[i], lens[i]);
        int iters = !strcmp(targets[t].name, "model")   ? 300
                    : !strcmp(targets[t].name, "proto") ? 20000
                                                        : 3000;
        for (int it = 0; it < iters && ns; it++) {
            int s = shg_rng_int(&rng, ns);
            size_t n = lens[s];
            memcpy(buf, seeds[s], n);
            int edits = 1 + shg_rng_int(&rng, 4);
            for (int e = 0; e < edits; e++) {
                int kind = shg_rng_int(&rng, 4);
                size_t at = n ? (size_t)shg_rng_int(&rng, (int)(n < 2147483647 ? n : 2147483647)) : 0;
                if (kind == 0 && n) {
                    buf[at] = (unsigned char)shg_rng_int(&rng, 256);
                } else if (kind == 1 && n + 8 < SEEDCAP) {
                    const char *tk = tokens[shg_rng_int(&rng, 20)];
                    size_t tl = strlen(tk);
                    memmove(buf + at + tl, buf + at, n - at);
                    memcpy(buf + at, tk, tl);
                    n += tl;
                } else if (kind == 2 && n) {
                    size_t k = 1 + (size_t)shg_rng_int(&rng, 16);
                    if (at + k > n)
                        k = n - at;
                    memmove(buf + at, buf + at + k, n - at - k);
                    n -= k;
                } else if (kind == 3 && n) {
                    n = at; /* truncation */
                }
            }
            bad += !run_exact(&targets[t], buf, n);
        }
        CHECK(bad == 0, "%s: %d inputs broke the contract", targets[t].name, bad);
        printf("  %-10s %d seeds, %d mutations: %d broke the contract\n", targets[t].name, ns,
               iters, bad);
        for (int i = 0; i < ns; i++)
            free(seeds[i]);
    }
    free(buf);
}

CHECK_MAIN("fuzz_parsers", T(test_every_parser))
#endif
