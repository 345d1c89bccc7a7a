/* bvh.c - BVH hierarchy/motion parser, mapping to the hand, and writer. */
#include "bvh.h"

#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "fileio.h"

#define MAX_DEPTH 64
#define MAX_FRAMES 10000000

typedef struct {
    const char *p, *end;
    int line;
    char tok[128];
    int tok_line;
} lexer;

/* Next whitespace-separated token; returns 0 at end of input. */
static int next_tok(lexer *lx)
{
    while (lx->p < lx->end && (*lx->p == ' ' || *lx->p == '\t' || *lx->p == '\r' ||
                               *lx->p == '\n')) {
        if (*lx->p == '\n')
            lx->line++;
        lx->p++;
    }
    if (lx->p >= lx->end)
        return 0;
    size_t n = 0;
    lx->tok_line = lx->line;
    while (lx->p < lx->end && !(*lx->p == ' ' || *lx->p == '\t' || *lx->p == '\r' ||
                                *lx->p == '\n')) {
        if (n + 1 < sizeof lx->tok)
            lx->tok[n++] = *lx->p;
        lx->p++;
    }
    lx->tok[n] = '\0';
    return 1;
}

static shg_status perr(shg_err *err, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static shg_status perr(shg_err *err, int line, const char *fmt, ...)
{
    char m[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m, sizeof m, fmt, ap);
    va_end(ap);
    if (err)
        err->line = line;
    return shg_errf(err, SHG_EPARSE, "line %d: %s", line, m);
}

static int parse_double(const char *s, double *v)
{
    char *e;
    errno = 0;
    *v = strtod(s, &e);
    return e != s && *e == '\0' && errno != ERANGE && isfinite(*v);
}

static int channel_kind(const char *s)
{
    static const char *const names[6] = {"Xposition", "Yposition", "Zposition",
                                         "Xrotation", "Yrotation", "Zrotation"};
    for (int i = 0; i < 6; i++)
        if (strcasecmp(s, names[i]) == 0)
            return i;
    return -1;
}

void shg_bvh_free(shg_bvh *b)
{
    if (!b)
        return;
    free(b->joint);
    free(b->data);
    free(b);
}

static shg_status add_joint(shg_bvh *b, int *cap, const char *name, int parent, int end_site,
                            int line, shg_err *err)
{
    if (b->njoints >= SHG_BVH_MAX_JOINTS)
        return perr(err, line, "more than %d joints", SHG_BVH_MAX_JOINTS);
    if (b->njoints == *cap) {
        int nc = *cap ? *cap * 2 : 32;
        shg_bvh_joint *nj = realloc(b->joint, (size_t)nc * sizeof *nj);
        if (!nj)
            return shg_errf(err, SHG_ENOMEM, "out of memory");
        b->joint = nj;
        *cap = nc;
    }
    shg_bvh_joint *j = &b->joint[b->njoints++];
    memset(j, 0, sizeof *j);
    snprintf(j->name, sizeof j->name, "%s", name);
    j->parent = parent;
    j->end_site = end_site;
    j->first_col = b->ncols;
    return SHG_OK;
}

/* Parses "{ OFFSET x y z [CHANNELS n ...] (JOINT ...|End Site {...})* }"
 * for the joint just added (index self). */
static shg_status parse_body(lexer *lx, shg_bvh *b, int *cap, int self, int depth, shg_err *err)
{
    if (depth > MAX_DEPTH)
        return perr(err, lx->line, "hierarchy deeper than %d levels", MAX_DEPTH);
    if (!next_tok(lx) || strcmp(lx->tok, "{"))
        return perr(err, lx->line, "expected '{' after the joint name, found '%s'", lx->tok);
    if (!next_tok(lx) || strcasecmp(lx->tok, "OFFSET"))
        return perr(err, lx->tok_line, "expected OFFSET, found '%s'", lx->tok);
    for (int k = 0; k < 3; k++) {
        double v;
        if (!next_tok(lx) || !parse_double(lx->tok, &v))
            return perr(err, lx->tok_line, "OFFSET needs three numbers, found '%s'", lx->tok);
        b->joint[self].offset[k] = v;
    }
    if (!next_tok(lx))
        return perr(err, lx->line, "unexpected end of file inside joint %s", b->joint[self].name);
    if (strcasecmp(lx->tok, "CHANNELS") == 0) {
        if (b->joint[self].end_site)
            return perr(err, lx->tok_line, "an End Site cannot have CHANNELS");
        double v;
        if (!next_tok(lx) || !parse_double(lx->tok, &v) || (v != 3 && v != 6))
            return perr(err, lx->tok_line, "CHANNELS count must be 3 or 6, found '%s'", lx->tok);
        int n = (int)v;
        b->joint[self].nch = n;
        b->joint[self].first_col = b->ncols;
        for (int k = 0; k < n; k++) {
            int kind;
            if (!next_tok(lx) || (kind = channel_kind(lx->tok)) < 0)
                return perr(err, lx->tok_line, "unknown channel '%s'", lx->tok);
            b->joint[self].ch[k] = kind;
        }
        b->ncols += n;
        if (!next_tok(lx))
            return perr(err, lx->line, "unexpected end of file inside joint %s",
                        b->joint[self].name);
    }
    for (;;) {
        if (strcmp(lx->tok, "}") == 0)
            return SHG_OK;
        if (b->joint[self].end_site)
            return perr(err, lx->tok_line, "expected '}' to close End Site, found '%s'", lx->tok);
        int child_end = 0;
        char name[SHG_BVH_NAME_MAX];
        if (strcasecmp(lx->tok, "JOINT") == 0) {
            if (!next_tok(lx))
                return perr(err, lx->line, "JOINT needs a name");
            snprintf(name, sizeof name, "%.63s", lx->tok);
        } else if (strcasecmp(lx->tok, "End") == 0) {
            if (!next_tok(lx) || strcasecmp(lx->tok, "Site"))
                return perr(err, lx->tok_line, "expected 'End Site', found 'End %s'", lx->tok);
            snprintf(name, sizeof name, "End Site");
            child_end = 1;
        } else {
            return perr(err, lx->tok_line, "expected JOINT, End Site or '}', found '%s'",
                        lx->tok);
        }
        int line = lx->tok_line;
        shg_status st = add_joint(b, cap, name, self, child_end, line, err);
        if (st)
            return st;
        st = parse_body(lx, b, cap, b->njoints - 1, depth + 1, err);
        if (st)
            return st;
        if (!next_tok(lx))
            return perr(err, lx->line, "unexpected end of file inside joint %s",
                        b->joint[self].name);
    }
}

shg_status shg_bvh_parse(const char *text, size_t len, shg_bvh **out, shg_err *err)
{
    *out = NULL;
    lexer lx = {text, text + len, 1, "", 1};
    shg_status st = SHG_OK;
    int cap = 0;
    shg_bvh *b = calloc(1, sizeof *b);
    if (!b)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    if (!next_tok(&lx) || strcasecmp(lx.tok, "HIERARCHY")) {
        st = perr(err, lx.tok_line, "expected HIERARCHY at the start, found '%s'", lx.tok);
        goto fail;
    }
    if (!next_tok(&lx) || strcasecmp(lx.tok, "ROOT")) {
        st = perr(err, lx.tok_line, "expected ROOT, found '%s'", lx.tok);
        goto fail;
    }
    while (strcasecmp(lx.tok, "ROOT") == 0) {
        if (!next_tok(&lx)) {
            st = perr(err, lx.line, "ROOT needs a name");
            goto fail;
        }
        st = add_joint(b, &cap, lx.tok, -1, 0, lx.tok_line, err);
        if (st)
            goto fail;
        st = parse_body(&lx, b, &cap, b->njoints - 1, 0, err);
        if (st)
            goto fail;
        if (!next_tok(&lx)) {
            st = perr(err, lx.line, "missing MOTION section");
            goto fail;
        }
    }
    if (strcasecmp(lx.tok, "MOTION")) {
        st = perr(err, lx.tok_line, "expected MOTION or ROOT, found '%s'", lx.tok);
        goto fail;
    }
    double v;
    if (!next_tok(&lx) || strcasecmp(lx.tok, "Frames:") || !next_tok(&lx) ||
        !parse_double(lx.tok, &v) || v < 0 || v > MAX_FRAMES || v != floor(v)) {
        st = perr(err, lx.tok_line, "expected 'Frames: N' (0 <= N <= 10000000), found '%s'",
                  lx.tok);
        goto fail;
    }
    b->nframes = (int)v;
    if (!next_tok(&lx) || strcasecmp(lx.tok, "Frame") || !next_tok(&lx) ||
        strcasecmp(lx.tok, "Time:") || !next_tok(&lx) || !parse_double(lx.tok, &v) || v <= 0) {
        st = perr(err, lx.tok_line, "expected 'Frame Time: SECONDS' (> 0), found '%s'", lx.tok);
        goto fail;
    }
    b->frame_time = v;
    if (b->ncols == 0) {
        st = perr(err, lx.tok_line, "the hierarchy declares no CHANNELS");
        goto fail;
    }
    b->data = malloc((size_t)(b->nframes ? b->nframes : 1) * (size_t)b->ncols * sizeof(double));
    if (!b->data) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory for %d frames", b->nframes);
        goto fail;
    }
    /* Motion: one frame per line, exactly ncols numbers. */
    while (lx.p < lx.end && *lx.p != '\n')
        lx.p++;
    for (int t = 0; t < b->nframes; t++) {
        /* skip to the next non-blank line */
        for (;;) {
            if (lx.p >= lx.end) {
                st = perr(err, lx.line, "the file ends after %d frames but 'Frames:' says %d", t,
                          b->nframes);
                goto fail;
            }
            if (*lx.p == '\n') {
                lx.line++;
                lx.p++;
                const char *q = lx.p;
                while (q < lx.end && (*q == ' ' || *q == '\t' || *q == '\r'))
                    q++;
                if (q < lx.end && *q != '\n')
                    break;
                lx.p = q;
            } else {
                lx.p++;
            }
        }
        const char *eol = memchr(lx.p, '\n', (size_t)(lx.end - lx.p));
        if (!eol)
            eol = lx.end;
        int n = 0;
        const char *q = lx.p;
        while (q < eol) {
            while (q < eol && (*q == ' ' || *q == '\t' || *q == '\r'))
                q++;
            if (q >= eol)
                break;
            char num[64];
            size_t k = 0;
            while (q < eol && !(*q == ' ' || *q == '\t' || *q == '\r')) {
                if (k + 1 < sizeof num)
                    num[k++] = *q;
                q++;
            }
            num[k] = '\0';
            if (n >= b->ncols) {
                n++;
                continue;
            }
            if (!parse_double(num, &v)) {
                st = perr(err, lx.line, "'%s' is not a number in the motion data", num);
                goto fail;
            }
            b->data[(size_t)t * (size_t)b->ncols + (size_t)n++] = v;
        }
        if (n != b->ncols) {
            st = perr(err, lx.line, "frame %d has %d values but the hierarchy declares %d channels",
                      t, n, b->ncols);
            goto fail;
        }
        lx.p = eol;
    }
    *out = b;
    return SHG_OK;
fail:
    shg_bvh_free(b);
    return st;
}

static shg_status parse_cb(const char *d, size_t n, void *out, shg_err *e)
{
    return shg_bvh_parse(d, n, out, e);
}

shg_status shg_bvh_load(const char *path, shg_bvh **out, shg_err *err)
{
    *out = NULL;
    return shg_file_parse(path, (size_t)1 << 30, parse_cb, out, err);
}

int shg_bvh_find(const shg_bvh *b, const char *name)
{
    for (int i = 0; i < b->njoints; i++)
        if (!b->joint[i].end_site && strcasecmp(b->joint[i].name, name) == 0)
            return i;
    return -1;
}

shg_status shg_bvh_to_recording(const shg_bvh *b, shg_recording **out, shg_err *err)
{
    *out = NULL;
    int col[SHG_NCHAN];
    for (int j = 0; j < SHG_NJOINTS; j++) {
        int i = shg_bvh_find(b, shg_joint_name(j));
        if (i < 0)
            return shg_errf(err, SHG_ENOTFOUND,
                            "the file has no joint named '%s'; only files with shigusa's hand "
                            "hierarchy (see 'shigusa synth --format bvh') can be mapped to the 45 "
                            "channels",
                            shg_joint_name(j));
        const shg_bvh_joint *bj = &b->joint[i];
        int zr = -1, xr = -1, yr = -1, nrot = 0;
        for (int k = 0; k < bj->nch; k++) {
            int kind = bj->ch[k];
            if (kind == SHG_BVH_ZROT)
                zr = k, nrot++;
            else if (kind == SHG_BVH_XROT)
                xr = k, nrot++;
            else if (kind == SHG_BVH_YROT)
                yr = k, nrot++;
        }
        if (nrot != 3 || !(zr < xr && xr < yr))
            return shg_errf(err, SHG_EINVAL,
                            "joint '%s' must have the rotation channels in the order Zrotation "
                            "Xrotation Yrotation",
                            bj->name);
        col[3 * j + SHG_AXIS_Z] = bj->first_col + zr;
        col[3 * j + SHG_AXIS_X] = bj->first_col + xr;
        col[3 * j + SHG_AXIS_Y] = bj->first_col + yr;
    }
    if (b->nframes < 1)
        return shg_errf(err, SHG_EINVAL, "the file has no frames");
    shg_recording *r;
    shg_status st = shg_recording_new(b->nframes, 0, 1.0 / b->frame_time, &r);
    if (st)
        return shg_errf(err, st, "out of memory");
    for (int t = 0; t < b->nframes; t++)
        for (int c = 0; c < SHG_NCHAN; c++)
            r->frames[(size_t)t * SHG_NCHAN + c] = b->data[(size_t)t * (size_t)b->ncols + col[c]];
    *out = r;
    return SHG_OK;
}

static void put_offset(shg_dbuf *o, const double v[3])
{
    shg_dbuf_printf(o, "OFFSET %.6f %.6f %.6f\n", v[0], v[1], v[2]);
}

static void indent(shg_dbuf *o, int n)
{
    for (int i = 0; i < n; i++)
        shg_dbuf_add(o, "\t", 1);
}

shg_status shg_bvh_write(const shg_recording *r, const shg_skeleton *sk, int decimals,
                         shg_dbuf *o)
{
    return shg_bvh_write_frames(r->frames, r->nframes, r->fps, sk, decimals, o);
}

shg_status shg_bvh_write_frames(const double *frames, int nframes, double fps,
                                const shg_skeleton *sk, int decimals, shg_dbuf *o)
{
    return shg_bvh_write_rig(frames, nframes, fps, sk, NULL, SHG_HAND_RIGHT, 1.0, decimals, o);
}

shg_status shg_bvh_write_rig(const double *frames, int nframes, double fps, const shg_skeleton *sk,
                             const shg_rig *rig, int hand, double scale, int decimals, shg_dbuf *o)
{
    shg_rig own;
    int raw = !rig && hand == SHG_HAND_RIGHT; /* shigusa's own axes: the angles as they are */
    if (!rig) {
        shg_rig_default(&own);
        rig = &own;
    }
    char nb[SHG_RIG_NAME_MAX];
    shg_dbuf_printf(o, "HIERARCHY\nROOT %s\n{\n\tOFFSET 0.000000 0.000000 0.000000\n"
                       "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
                       "Yrotation\n",
                    shg_rig_bone(rig, hand, 0, nb));
    for (int f = 0; f < SHG_NFINGERS; f++) {
        for (int k = 0; k < 3; k++) {
            int j = 3 * f + k;
            double off[3];
            shg_rig_vector(rig, hand, sk->joint_offset[j], off);
            for (int i = 0; i < 3; i++)
                off[i] *= scale;
            indent(o, k + 1);
            shg_dbuf_printf(o, "JOINT %s\n", shg_rig_bone(rig, hand, shg_point_of_joint(j), nb));
            indent(o, k + 1);
            shg_dbuf_puts(o, "{\n");
            indent(o, k + 2);
            put_offset(o, off);
            indent(o, k + 2);
            shg_dbuf_puts(o, "CHANNELS 3 Zrotation Xrotation Yrotation\n");
        }
        double off[3];
        shg_rig_vector(rig, hand, sk->tip_offset[f], off);
        for (int i = 0; i < 3; i++)
            off[i] *= scale;
        indent(o, 4);
        shg_dbuf_puts(o, "End Site\n");
        indent(o, 4);
        shg_dbuf_puts(o, "{\n");
        indent(o, 5);
        put_offset(o, off);
        indent(o, 4);
        shg_dbuf_puts(o, "}\n");
        for (int k = 2; k >= 0; k--) {
            indent(o, k + 1);
            shg_dbuf_puts(o, "}\n");
        }
    }
    shg_dbuf_printf(o, "}\nMOTION\nFrames: %d\nFrame Time: %.17g\n", nframes, 1.0 / fps);
    double row[SHG_NCHAN];
    for (int t = 0; t < nframes; t++) {
        if (raw)
            memcpy(row, frames + (size_t)t * SHG_NCHAN, sizeof row);
        for (int j = 0; j < SHG_NJOINTS && !raw; j++) {
            double m[9];
            shg_rig_joint(rig, hand, frames + (size_t)t * SHG_NCHAN + (size_t)(3 * j), NULL, m);
            /* R = Rz Rx Ry: m[7] = sin x, m[1] = -sin z cos x, m[4] = cos z cos x,
             * m[6] = -cos x sin y, m[8] = cos x cos y (hand.c) */
            const double r2d = 180.0 / M_PI;
            double sx = m[7] > 1 ? 1 : m[7] < -1 ? -1 : m[7];
            row[3 * j] = atan2(-m[1], m[4]) * r2d;
            row[3 * j + 1] = asin(sx) * r2d;
            row[3 * j + 2] = atan2(-m[6], m[8]) * r2d;
        }
        shg_dbuf_puts(o, "0 0 0 0 0 0 ");
        shg_dbuf_nums(o, row, SHG_NCHAN, decimals, ' ');
        shg_dbuf_add(o, "\n", 1);
    }
    return o->status;
}
