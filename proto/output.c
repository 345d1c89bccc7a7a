/* output.c - synthesis results in the formats users' tools read. */
#include "output.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "gltf.h"
#include "recording.h"

static const struct {
    const char *name, *mime;
} formats[] = {
    [SHG_FMT_JSON] = {"json", "application/json"},
    [SHG_FMT_CSV] = {"csv", "text/csv"},
    [SHG_FMT_BVH] = {"bvh", "application/x-bvh"},
    [SHG_FMT_F32] = {"f32", "application/octet-stream"},
    [SHG_FMT_PDF] = {"pdf", "application/octet-stream"},
    [SHG_FMT_RECORDING] = {"recording", "application/json"},
    [SHG_FMT_LAB] = {"lab", "text/plain"},
    [SHG_FMT_GLB] = {"glb", "model/gltf-binary"},
    [SHG_FMT_QUAT] = {"quat", "application/json"},
    [SHG_FMT_QUAT_F32] = {"quat-f32", "application/octet-stream"},
    [SHG_FMT_NDJSON] = {"ndjson", "application/x-ndjson"},
    [SHG_FMT_SSE] = {"sse", "text/event-stream"},
    [SHG_FMT_F32_STREAM] = {"f32-stream", "application/vnd.shigusa.f32-stream"},
    [SHG_FMT_VRMA] = {"vrma", "model/gltf-binary"}, /* a GLB; VRMA has no media type of its own */
};

int shg_format_streams(shg_format f)
{
    return f == SHG_FMT_NDJSON || f == SHG_FMT_SSE || f == SHG_FMT_F32_STREAM;
}

int shg_format_rotations(shg_format f)
{
    return f == SHG_FMT_GLB || f == SHG_FMT_VRMA || f == SHG_FMT_QUAT || f == SHG_FMT_QUAT_F32;
}

int shg_format_parse(const char *name, shg_format *f)
{
    for (int i = 0; i < (int)(sizeof formats / sizeof formats[0]); i++)
        if (!strcmp(name, formats[i].name)) {
            *f = (shg_format)i;
            return 1;
        }
    return 0;
}

const char *shg_format_name(int f)
{
    return f >= 0 && f < (int)(sizeof formats / sizeof formats[0]) ? formats[f].name : NULL;
}

const char *shg_format_mime(shg_format f)
{
    return formats[f].mime;
}

/* Append n values as little-endian float32, in one reservation. */
static shg_status put_f32s(shg_dbuf *o, const double *v, size_t n)
{
    size_t at = o->len;
    /* grow once (zero bytes written), then fill in place */
    if (shg_dbuf_reserve(o, n * 4))
        return o->status;
    unsigned char *p = (unsigned char *)o->data + at;
    for (size_t i = 0; i < n; i++) {
        float x = (float)v[i];
        uint32_t u;
        memcpy(&u, &x, 4);
        p[4 * i] = (unsigned char)u;
        p[4 * i + 1] = (unsigned char)(u >> 8);
        p[4 * i + 2] = (unsigned char)(u >> 16);
        p[4 * i + 3] = (unsigned char)(u >> 24);
    }
    o->len = at + n * 4;
    o->data[o->len] = '\0';
    return SHG_OK;
}

char *shg_result_warnings(const shg_synth_result *r, const char *also)
{
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 20);
    shg_dbuf_add(&b, "[", 1);
    int any = 0;
    if (also && strlen(also) > 2) { /* a JSON array: its items */
        shg_dbuf_add(&b, also + 1, strlen(also) - 2);
        any = 1;
    }
    for (int k = 0; k < r->nseg; k++) {
        const shg_synth_segment *g = &r->seg[k];
        if (!(g->flags & SHG_SEG_SHORT))
            continue;
        int f = g->last + 1 - g->first;
        shg_dbuf_printf(&b,
                        "%s\"labels[%d] '%s' lasts %.3f s (%d frame%s), too short to reach its "
                        "shape: its hold misses it by up to %.0f degrees; generated as best it "
                        "can (give it more time to reach it)\"",
                        any ? "," : "", g->src, g->label, f / r->fps, f, f == 1 ? "" : "s",
                        g->miss);
        any = 1;
    }
    shg_dbuf_add(&b, "]", 1);
    if (!any || b.status) {
        shg_dbuf_clear(&b);
        return NULL;
    }
    return shg_dbuf_take(&b, NULL);
}

static void json_segments(const shg_synth_result *r, shg_dbuf *o);

/* "model", "fps", "frames", "seconds" (with a comma before each after the
 * first), then "warnings" when there are any, "channels" and "segments". */
static void json_head(const shg_synth_result *r, const char *ver, const char *warnings,
                      shg_dbuf *o)
{
    shg_dbuf_printf(o, "\"model\":\"%s\",\"fps\":", ver ? ver : "");
    shg_dbuf_num(o, r->fps, 6);
    shg_dbuf_printf(o, ",\"frames\":%d,\"seconds\":", r->nframes);
    shg_dbuf_num(o, r->nframes / r->fps, 3);
    /* shigusa's own messages (shape_json.h, the timeline's): no client bytes */
    char *all = warnings ? shg_result_warnings(r, warnings) : NULL;
    if (all)
        shg_dbuf_printf(o, ",\"warnings\":%s", all);
    free(all);
    shg_dbuf_puts(o, ",\"channels\":[");
    for (int c = 0; c < SHG_NCHAN; c++)
        shg_dbuf_printf(o, "%s\"%s\"", c ? "," : "", shg_channel_name(c));
    shg_dbuf_puts(o, "],");
    json_segments(r, o);
}

/* "segments": [...] of r. */
static void json_segments(const shg_synth_result *r, shg_dbuf *o)
{
    shg_dbuf_puts(o, "\"segments\":[");
    /* labels are [A-Za-z0-9_] and contexts add only - + / : no escaping;
     * a full context (shapes.h) is "context" (the labels) and "states" */
    for (int k = 0; k < r->nseg; k++) {
        const char *c = r->seg[k].context, *slash = strchr(c, '/');
        int cl = slash ? (int)(slash - c) : (int)strlen(c);
        shg_dbuf_printf(o, "%s{\"label\":\"%s\",\"context\":\"%.*s\",", k ? "," : "",
                        r->seg[k].label, cl, c);
        if (slash)
            shg_dbuf_printf(o, "\"states\":\"%s\",", slash + 1);
        const shg_synth_segment *g = &r->seg[k];
        shg_dbuf_printf(o, "\"first\":%d,\"last\":%d,", g->first, g->last);
        if (g->flags & (SHG_SEG_REST | SHG_SEG_HOLD))
            shg_dbuf_printf(o, "\"gap\":\"%s\",", g->flags & SHG_SEG_REST ? "rest" : "hold");
        else
            shg_dbuf_printf(o, "\"index\":%d,", g->src);
        /* seconds: the first frame, the hold's first frame, the frame after the last */
        shg_dbuf_puts(o, "\"start\":");
        shg_dbuf_num(o, g->first / r->fps, 4);
        shg_dbuf_puts(o, ",\"stroke\":");
        shg_dbuf_num(o, (g->first + g->dur[0] + g->dur[1]) / r->fps, 4);
        shg_dbuf_puts(o, ",\"end\":");
        shg_dbuf_num(o, (g->last + 1) / r->fps, 4);
        shg_dbuf_add(o, "}", 1);
    }
    shg_dbuf_add(o, "]", 1);
}

static shg_status write_json(const shg_synth_result *r, const char *ver, int prec,
                             const char *warnings, shg_dbuf *o)
{
    /* about 7 + prec bytes a number: one growth instead of a dozen */
    shg_dbuf_reserve(o, (size_t)r->nframes * SHG_NCHAN * (size_t)(8 + prec) + 4096);
    shg_dbuf_add(o, "{", 1);
    json_head(r, ver, warnings ? warnings : "[]", o);
    shg_dbuf_puts(o, ",\"angles\":[");
    for (int t = 0; t < r->nframes; t++) {
        shg_dbuf_puts(o, t ? ",[" : "[");
        shg_dbuf_nums(o, r->angles + (size_t)t * SHG_NCHAN, SHG_NCHAN, prec, ',');
        shg_dbuf_add(o, "]", 1);
    }
    return shg_dbuf_puts(o, "]}\n");
}

static void put_u32(shg_dbuf *o, uint32_t v)
{
    unsigned char b[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16),
                          (unsigned char)(v >> 24)};
    shg_dbuf_add(o, b, 4);
}

shg_status shg_stream_head(const shg_synth_result *r, const char *model_version, shg_format f,
                           shg_dbuf *out)
{
    if (f == SHG_FMT_F32_STREAM) {
        shg_dbuf_add(out, "SHGF", 4);
        put_u32(out, 1);
        put_u32(out, (uint32_t)r->nframes);
        put_u32(out, SHG_NCHAN);
        double fps = r->fps;
        return put_f32s(out, &fps, 1);
    }
    shg_dbuf_puts(out, f == SHG_FMT_SSE ? "event: meta\ndata: {" : "{");
    json_head(r, model_version, NULL, out);
    return shg_dbuf_puts(out, f == SHG_FMT_SSE ? "}\n\n" : "}\n");
}

shg_status shg_stream_frames(const double *x, int n, long first, double fps, shg_format f,
                             int precision, int hand, shg_dbuf *out)
{
    double m[SHG_NCHAN];
    for (int t = 0; t < n; t++) {
        const double *a = x + (size_t)t * SHG_NCHAN;
        if (hand == SHG_HAND_LEFT) { /* the left hand's own angles */
            shg_mirror_angles(a, m, 1);
            a = m;
        }
        if (f == SHG_FMT_F32_STREAM) {
            put_f32s(out, a, SHG_NCHAN);
            continue;
        }
        shg_dbuf_printf(out, "%s{\"frame\":%ld,\"t\":", f == SHG_FMT_SSE ? "data: " : "",
                        first + t);
        shg_dbuf_num(out, (first + t) / fps, 4);
        shg_dbuf_puts(out, ",\"angles\":[");
        shg_dbuf_nums(out, a, SHG_NCHAN, precision, ',');
        shg_dbuf_puts(out, f == SHG_FMT_SSE ? "]}\n\n" : "]}\n");
    }
    return out->status;
}

shg_status shg_stream_tail(const shg_synth_result *r, const char *also, shg_format f,
                           shg_dbuf *out)
{
    if (f == SHG_FMT_F32_STREAM)
        return out->status;
    char *w = shg_result_warnings(r, also);
    shg_dbuf_printf(out, "%s{\"end\":true,\"frames\":%d", f == SHG_FMT_SSE ? "event: end\ndata: " : "",
                    r->nframes);
    if (w)
        shg_dbuf_printf(out, ",\"warnings\":%s", w);
    free(w);
    return shg_dbuf_puts(out, f == SHG_FMT_SSE ? "}\n\n" : "}\n");
}

void shg_output_default(shg_output_opts *o)
{
    o->rig = NULL;
    o->hand = SHG_HAND_RIGHT;
    o->bvh_scale = 0.001; /* metres: what Blender and most tools take a BVH unit for */
    o->warnings = NULL;
}

/* The rig of oo, or shigusa's own in own. */
static const shg_rig *rig_of(const shg_output_opts *oo, shg_rig *own)
{
    if (oo->rig)
        return oo->rig;
    shg_rig_default(own);
    return own;
}

/* The 15 joints' rotations of one frame (angles: 45) on rig's hand, each
 * in the hemisphere of the frame before (prev; t = 0: none), so that
 * blends take the short way; prev becomes q. */
static void frame_quats(const shg_rig *rig, int hand, const double *angles, int t, double *q,
                        double *prev)
{
    for (int j = 0; j < SHG_NJOINTS; j++) {
        double *qj = q + 4 * j;
        shg_rig_local(rig, hand, j, angles + 3 * j, 0, qj);
        if (t && qj[0] * prev[4 * j] + qj[1] * prev[4 * j + 1] + qj[2] * prev[4 * j + 2] +
                         qj[3] * prev[4 * j + 3] <
                     0)
            for (int i = 0; i < 4; i++)
                qj[i] = -qj[i];
    }
    memcpy(prev, q, SHG_NJOINTS * 4 * sizeof *q);
}

static shg_status write_quat(const shg_synth_result *r, const char *ver, const shg_output_opts *oo,
                             int prec, int binary, shg_dbuf *o)
{
    shg_rig own;
    const shg_rig *rig = rig_of(oo, &own);
    char nb[SHG_RIG_NAME_MAX];
    if (!binary) {
        shg_dbuf_printf(o,
                        "{\"model\":\"%s\",\"rig\":\"%s\",\"hand\":\"%s\",\"fps\":", ver ? ver : "",
                        rig->name, oo->hand ? "left" : "right");
        shg_dbuf_num(o, r->fps, 6);
        shg_dbuf_printf(o, ",\"frames\":%d,\"joints\":[", r->nframes);
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(o, "%s\"%s\"", j ? "," : "",
                            shg_rig_bone(rig, oo->hand, shg_point_of_joint(j), nb));
        shg_dbuf_puts(o, "],");
        json_segments(r, o);
        shg_dbuf_puts(o, ",\"quaternions\":[");
    }
    double q[SHG_NJOINTS * 4], prev[SHG_NJOINTS * 4];
    for (int t = 0; t < r->nframes; t++) {
        frame_quats(rig, oo->hand, r->angles + (size_t)t * SHG_NCHAN, t, q, prev);
        if (binary) {
            put_f32s(o, q, SHG_NJOINTS * 4);
        } else {
            shg_dbuf_puts(o, t ? ",[" : "[");
            shg_dbuf_nums(o, q, SHG_NJOINTS * 4, prec, ',');
            shg_dbuf_add(o, "]", 1);
        }
    }
    if (!binary)
        shg_dbuf_puts(o, "]}\n");
    return o->status;
}

shg_status shg_result_write(const shg_synth_result *r, const char *model_version, shg_format f,
                            int precision, shg_dbuf *out)
{
    shg_output_opts oo;
    shg_output_default(&oo);
    return shg_result_write_ex(r, model_version, f, precision, &oo, out);
}

/* The GLB of one hand (left NULL: oo->hand) or of both, each hand's
 * segments as the animation's marks. */
static shg_status write_glb(const shg_synth_result *right, const shg_synth_result *left,
                            const shg_output_opts *oo, int vrma, shg_dbuf *out)
{
    const shg_synth_result *res[2] = {right, left};
    shg_gltf_hand h[2];
    shg_gltf_mark *marks[2] = {NULL, NULL};
    int nh = left ? 2 : 1;
    shg_status st = SHG_OK;
    for (int k = 0; k < nh; k++) {
        const shg_synth_result *r = res[k];
        marks[k] = calloc((size_t)(r->nseg ? r->nseg : 1), sizeof *marks[k]);
        if (!marks[k]) {
            st = SHG_ENOMEM;
            break;
        }
        for (int i = 0; i < r->nseg; i++)
            marks[k][i] = (shg_gltf_mark){r->seg[i].label, r->seg[i].first, r->seg[i].last};
        h[k] = (shg_gltf_hand){r->angles,
                               r->nframes,
                               r->fps,
                               oo->rig,
                               left ? (k ? SHG_HAND_LEFT : SHG_HAND_RIGHT) : oo->hand,
                               {left ? (k ? 100 : -100) : 0, 0, 0},
                               marks[k],
                               r->nseg};
    }
    if (!st)
        st = vrma ? shg_vrma_write_hands(h, nh, shg_skeleton_default(), out)
                  : shg_gltf_write_hands(h, nh, shg_skeleton_default(), out);
    free(marks[0]);
    free(marks[1]);
    return st;
}

shg_status shg_result_write_ex(const shg_synth_result *r, const char *model_version, shg_format f,
                               int precision, const shg_output_opts *oo, shg_dbuf *out)
{
    if (precision < 0 || precision > 9)
        return SHG_EINVAL;
    if (oo->hand == SHG_HAND_LEFT &&
        (f == SHG_FMT_JSON || f == SHG_FMT_CSV || f == SHG_FMT_F32 || f == SHG_FMT_RECORDING)) {
        /* the left hand's own angles */
        shg_synth_result m = *r;
        size_t n = (size_t)r->nframes * SHG_NCHAN;
        double *a = malloc((n ? n : 1) * sizeof *a);
        if (!a)
            return SHG_ENOMEM;
        shg_mirror_angles(r->angles, a, (size_t)r->nframes);
        m.angles = a;
        shg_output_opts right = *oo;
        right.hand = SHG_HAND_RIGHT;
        shg_status st = shg_result_write_ex(&m, model_version, f, precision, &right, out);
        free(a);
        return st;
    }
    switch (f) {
    case SHG_FMT_QUAT:
        return write_quat(r, model_version, oo, precision, 0, out);
    case SHG_FMT_QUAT_F32:
        return write_quat(r, model_version, oo, precision, 1, out);
    case SHG_FMT_JSON:
        return write_json(r, model_version, precision, oo ? oo->warnings : NULL, out);
    case SHG_FMT_NDJSON:
    case SHG_FMT_SSE:
    case SHG_FMT_F32_STREAM:
        shg_stream_head(r, model_version, f, out);
        shg_stream_frames(r->angles, r->nframes, 0, r->fps, f, precision, oo->hand, out);
        return shg_stream_tail(r, oo ? oo->warnings : NULL, f, out);
    case SHG_FMT_CSV:
        return shg_csv_write(r->angles, r->nframes, precision, out);
    case SHG_FMT_BVH:
        return shg_bvh_write_rig(r->angles, r->nframes, r->fps, shg_skeleton_default(), oo->rig,
                                 oo->hand, oo->bvh_scale, precision, out);
    case SHG_FMT_F32:
        return put_f32s(out, r->angles, (size_t)r->nframes * SHG_NCHAN);
    case SHG_FMT_RECORDING: {
        shg_recording rec = {r->fps, r->nframes, r->angles, r->nseg, NULL, NULL};
        shg_segment *seg = calloc((size_t)(r->nseg ? r->nseg : 1), sizeof *seg);
        char meta[128];
        if (!seg)
            return SHG_ENOMEM;
        for (int k = 0; k < r->nseg; k++) {
            memcpy(seg[k].label, r->seg[k].label, SHG_LABEL_MAX);
            seg[k].start = r->seg[k].first;
            seg[k].end = r->seg[k].last + 1;
        }
        snprintf(meta, sizeof meta, "{\"generator\":\"shigusa synth\",\"model\":\"%s\"}",
                 model_version ? model_version : "");
        rec.seg = seg;
        rec.meta_json = meta;
        shg_status st = shg_recording_to_json(&rec, precision, out);
        free(seg);
        return st;
    }
    case SHG_FMT_GLB:
    case SHG_FMT_VRMA:
        return write_glb(r, NULL, oo, f == SHG_FMT_VRMA, out);
    case SHG_FMT_LAB:
        for (int k = 0; k < r->nseg; k++)
            shg_dbuf_printf(out, "%lld %lld %s\n", llround(r->seg[k].first * 1e7 / r->fps),
                            llround((r->seg[k].last + 1) * 1e7 / r->fps), r->seg[k].context);
        return out->status;
    case SHG_FMT_PDF:
        if (!r->pdf)
            return SHG_EINVAL;
        return put_f32s(out, r->pdf, (size_t)r->nframes * 2 * SHG_NWIN * SHG_NCHAN);
    }
    return SHG_EINVAL;
}

/* Frame t of r, held at its last frame past its end (the shorter hand of
 * two waits in its last pose); the left hand's own angles when mirror. */
static const double *frame_at(const shg_synth_result *r, int t, int mirror, double *buf)
{
    const double *a = r->angles + (size_t)(t < r->nframes ? t : r->nframes - 1) * SHG_NCHAN;
    if (!mirror)
        return a;
    shg_mirror_angles(a, buf, 1);
    return buf;
}

/* Both hands, frame by frame (as long as the longer): csv, f32, quat,
 * quat-f32 (the right hand's 45 angles or 15 joints, then the left's). */
static shg_status write_rows_both(const shg_synth_result *right, const shg_synth_result *left,
                                  shg_format f, int prec, const shg_output_opts *oo, shg_dbuf *o)
{
    int T = right->nframes > left->nframes ? right->nframes : left->nframes;
    const shg_synth_result *hand[2] = {right, left};
    shg_rig own;
    const shg_rig *rig = rig_of(oo, &own);
    char nb[SHG_RIG_NAME_MAX];
    int quat = f == SHG_FMT_QUAT || f == SHG_FMT_QUAT_F32;
    if (f == SHG_FMT_CSV) {
        for (int h = 0; h < 2; h++)
            for (int c = 0; c < SHG_NCHAN; c++)
                shg_dbuf_printf(o, "%s%s%s", h || c ? "," : "", h ? "left_" : "",
                                shg_channel_name(c));
        shg_dbuf_add(o, "\n", 1);
    } else if (f == SHG_FMT_QUAT) {
        shg_dbuf_printf(o, "{\"rig\":\"%s\",\"hand\":\"both\",\"fps\":", rig->name);
        shg_dbuf_num(o, right->fps, 6);
        shg_dbuf_printf(o, ",\"frames\":%d,\"joints\":[", T);
        char rb[SHG_RIG_NAME_MAX];
        for (int h = 0; h < 2; h++)
            for (int j = 0; j < SHG_NJOINTS; j++) {
                /* a rig whose names do not say the side (shigusa's): left_ */
                const char *n = shg_rig_bone(rig, h ? SHG_HAND_LEFT : SHG_HAND_RIGHT,
                                             shg_point_of_joint(j), nb);
                int same = h && !strcmp(n, shg_rig_bone(rig, SHG_HAND_RIGHT,
                                                        shg_point_of_joint(j), rb));
                shg_dbuf_printf(o, "%s\"%s%s\"", h || j ? "," : "", same ? "left_" : "", n);
            }
        shg_dbuf_puts(o, "],\"quaternions\":[");
    }
    double buf[SHG_NCHAN], q[2][SHG_NJOINTS * 4], prev[2][SHG_NJOINTS * 4];
    for (int t = 0; t < T; t++) {
        for (int h = 0; h < 2; h++) {
            if (!quat) {
                const double *a = frame_at(hand[h], t, h == 1, buf);
                if (f == SHG_FMT_F32) {
                    put_f32s(o, a, SHG_NCHAN);
                } else {
                    if (h)
                        shg_dbuf_add(o, ",", 1);
                    shg_dbuf_nums(o, a, SHG_NCHAN, prec, ',');
                }
                continue;
            }
            /* the rig's left hand from the synthesised (right-handed) angles */
            frame_quats(rig, h ? SHG_HAND_LEFT : SHG_HAND_RIGHT, frame_at(hand[h], t, 0, buf), t,
                        q[h], prev[h]);
        }
        if (f == SHG_FMT_CSV) {
            shg_dbuf_add(o, "\n", 1);
        } else if (f == SHG_FMT_QUAT_F32) {
            put_f32s(o, q[0], SHG_NJOINTS * 8);
        } else if (f == SHG_FMT_QUAT) {
            shg_dbuf_puts(o, t ? ",[" : "[");
            shg_dbuf_nums(o, q[0], SHG_NJOINTS * 8, prec, ',');
            shg_dbuf_add(o, "]", 1);
        }
    }
    if (f == SHG_FMT_QUAT)
        shg_dbuf_puts(o, "]}\n");
    return o->status;
}

shg_status shg_result_write_both(const shg_synth_result *right, const shg_synth_result *left,
                                 shg_format f, const shg_output_opts *oo, shg_dbuf *out)
{
    return shg_result_write_both_ex(right, left, NULL, f, 4, oo, out);
}

shg_status shg_result_write_both_ex(const shg_synth_result *right, const shg_synth_result *left,
                                    const char *model_version, shg_format f, int precision,
                                    const shg_output_opts *oo, shg_dbuf *out)
{
    if (precision < 0 || precision > 9)
        return SHG_EINVAL;
    switch (f) {
    case SHG_FMT_GLB:
    case SHG_FMT_VRMA:
        return write_glb(right, left, oo, f == SHG_FMT_VRMA, out);
    case SHG_FMT_JSON: {
        /* the right hand's answer, with the left hand's own in "left" */
        shg_status st = write_json(right, model_version, precision, oo->warnings, out);
        if (st || out->len < 2)
            return st ? st : SHG_EINVAL;
        out->len -= 2; /* "}\n" */
        shg_dbuf_printf(out, ",\"left\":{\"frames\":%d,\"seconds\":", left->nframes);
        shg_dbuf_num(out, left->nframes / left->fps, 3);
        char *w = shg_result_warnings(left, NULL);
        if (w)
            shg_dbuf_printf(out, ",\"warnings\":%s", w);
        free(w);
        shg_dbuf_add(out, ",", 1);
        json_segments(left, out);
        shg_dbuf_puts(out, ",\"angles\":[");
        double buf[SHG_NCHAN];
        for (int t = 0; t < left->nframes; t++) {
            shg_dbuf_puts(out, t ? ",[" : "[");
            shg_dbuf_nums(out, frame_at(left, t, 1, buf), SHG_NCHAN, precision, ',');
            shg_dbuf_add(out, "]", 1);
        }
        return shg_dbuf_puts(out, "]}}\n");
    }
    case SHG_FMT_CSV:
    case SHG_FMT_F32:
    case SHG_FMT_QUAT:
    case SHG_FMT_QUAT_F32:
        return write_rows_both(right, left, f, precision, oo, out);
    default:
        return SHG_EINVAL;
    }
}
