/* import.c - BVH or glove rows plus a label track as a recording (see import.h). */
#include "import.h"

#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "glove.h"
#include "retarget.h"

void shg_import_default(shg_import_opts *o)
{
    memset(o, 0, sizeof *o);
    o->input_name = "input";
    o->map_name = "map";
    o->glove_name = "glove map";
    o->labels_name = "labels";
    o->label_format = -1;
    o->hand = -1;
    o->fps = 30;
}

static shg_status named(shg_err *err, shg_status st, const char *name)
{
    shg_err_prefix(err, name);
    return st;
}

shg_status shg_import(const char *input, size_t len, const shg_import_opts *o, shg_recording **out,
                      shg_dbuf *report, shg_err *err)
{
    *out = NULL;
    double fps = o->fps > 0 ? o->fps : 30;
    int max_frames = o->max_frames > 0 ? o->max_frames : SHG_DEFAULT_MAX_FRAMES;
    shg_recording *r = NULL;
    shg_status st;
    shg_dbuf rep;
    shg_dbuf_init(&rep, 1 << 20);
    double src_fps = 0;
    int src_frames = 0;
    if (o->glove) {
        shg_glove_map gm;
        if ((st = shg_glove_map_parse(o->glove, o->glove_len, &gm, err)))
            return named(err, st, o->glove_name);
        long rows = 0;
        if ((st = shg_glove_read_at(input, len, &gm, fps, max_frames, &r, &rows, err)))
            return named(err, st, o->input_name);
        src_fps = gm.fps;
        src_frames = (int)rows;
        shg_dbuf_puts(&rep, "\"input\":\"glove\",\"mapping\":");
        shg_glove_report(&gm, &rep);
    } else {
        shg_bvh *b = NULL;
        if ((st = shg_bvh_parse(input, len, &b, err)))
            return named(err, st, o->input_name);
        shg_retarget_map m;
        st = shg_retarget_find(b, o->map, o->map_len, o->hand, &m, err);
        if (st) {
            shg_bvh_free(b);
            return named(err, st, o->map && err->line ? o->map_name : o->input_name);
        }
        double sfps = b->frame_time > 0 ? 1.0 / b->frame_time : 0;
        if (!(sfps >= SHG_FPS_MIN && sfps <= SHG_FPS_MAX)) {
            shg_bvh_free(b);
            return named(err, shg_errf(err, SHG_EINVAL, "Frame Time %g s is not a capture rate "
                                                        "(%g to %g fps)",
                                       1.0 / sfps, SHG_FPS_MIN, SHG_FPS_MAX),
                         o->input_name);
        }
        if (shg_resample_count(b->nframes, sfps, fps) > max_frames) {
            int nf = b->nframes;
            shg_bvh_free(b);
            return named(err, shg_errf(err, SHG_ELIMIT, "%d frames at %g fps are more than %d "
                                                        "frames at %g fps", nf, sfps, max_frames,
                                       fps),
                         o->input_name);
        }
        if ((st = shg_retarget_run(b, &m, fps, &r, err))) {
            shg_bvh_free(b);
            return named(err, st, o->input_name);
        }
        src_fps = 1.0 / b->frame_time;
        src_frames = b->nframes;
        shg_dbuf_puts(&rep, "\"input\":\"bvh\",\"mapping\":");
        shg_retarget_report(b, &m, &rep);
        shg_bvh_free(b);
    }
    if (o->labels) {
        shg_lt_format f = o->label_format >= 0
                              ? (shg_lt_format)o->label_format
                              : shg_labeltrack_guess(o->labels_name, o->labels, o->labels_len);
        shg_label_span *sp = NULL;
        int n = 0;
        st = shg_labeltrack_parse(o->labels, o->labels_len, f, o->tier, &sp, &n, err);
        if (!st)
            st = shg_labeltrack_apply(sp, n, r, err);
        free(sp);
        if (st) {
            shg_recording_free(r);
            shg_dbuf_clear(&rep);
            return named(err, st, o->labels_name);
        }
    }
    if (report) {
        shg_dbuf_printf(report, "{\"source_fps\":%.9g,\"source_frames\":%d,\"fps\":%g,\"frames\":%d,"
                                "\"labels\":%d,",
                        src_fps, src_frames, fps, r->nframes, r->nseg);
        shg_dbuf_add(report, rep.data, rep.len);
        /* frames beyond shigusa's joint limits, by channel: a scale or a
         * mapping to check (synthesis keeps to the limits) */
        shg_dbuf_puts(report, ",\"outside_limits\":{");
        int k = 0;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double lo, hi;
            shg_channel_limits(c, &lo, &hi);
            int n = 0;
            for (int t = 0; t < r->nframes; t++) {
                double v = r->frames[(size_t)t * SHG_NCHAN + (size_t)c];
                n += v < lo - 1e-9 || v > hi + 1e-9;
            }
            if (n)
                shg_dbuf_printf(report, "%s\"%s\":%d", k++ ? "," : "", shg_channel_name(c), n);
        }
        shg_dbuf_puts(report, "}}");
    }
    shg_dbuf_clear(&rep);
    /* what comes out is a recording like any other: every angle finite and
     * within bounds (a rotation of 1e308 turns to NaN on the way) */
    if ((st = shg_recording_check(r, err))) {
        shg_recording_free(r);
        return named(err, st, o->input_name);
    }
    *out = r;
    return SHG_OK;
}
