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
};

int shg_format_parse(const char *name, shg_format *f)
{
    for (int i = 0; i < (int)(sizeof formats / sizeof formats[0]); i++)
        if (!strcmp(name, formats[i].name)) {
            *f = (shg_format)i;
            return 1;
        }
    return 0;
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

static shg_status write_json(const shg_synth_result *r, const char *ver, int prec, shg_dbuf *o)
{
    /* about 7 + prec bytes a number: one growth instead of a dozen */
    shg_dbuf_reserve(o, (size_t)r->nframes * SHG_NCHAN * (size_t)(8 + prec) + 4096);
    shg_dbuf_printf(o, "{\"model\":\"%s\",\"fps\":", ver ? ver : "");
    shg_dbuf_num(o, r->fps, 6);
    shg_dbuf_printf(o, ",\"frames\":%d,\"seconds\":", r->nframes);
    shg_dbuf_num(o, r->nframes / r->fps, 3);
    shg_dbuf_puts(o, ",\"channels\":[");
    for (int c = 0; c < SHG_NCHAN; c++)
        shg_dbuf_printf(o, "%s\"%s\"", c ? "," : "", shg_channel_name(c));
    shg_dbuf_puts(o, "],\"segments\":[");
    /* labels are [A-Za-z0-9_] and contexts add only - + #: no escaping */
    for (int k = 0; k < r->nseg; k++)
        shg_dbuf_printf(o, "%s{\"label\":\"%s\",\"context\":\"%s\",\"first\":%d,\"last\":%d}",
                        k ? "," : "", r->seg[k].label, r->seg[k].context, r->seg[k].first,
                        r->seg[k].last);
    shg_dbuf_puts(o, "],\"angles\":[");
    for (int t = 0; t < r->nframes; t++) {
        shg_dbuf_puts(o, t ? ",[" : "[");
        shg_dbuf_nums(o, r->angles + (size_t)t * SHG_NCHAN, SHG_NCHAN, prec, ',');
        shg_dbuf_add(o, "]", 1);
    }
    return shg_dbuf_puts(o, "]}\n");
}

shg_status shg_result_write(const shg_synth_result *r, const char *model_version, shg_format f,
                            int precision, shg_dbuf *out)
{
    if (precision < 0 || precision > 9)
        return SHG_EINVAL;
    switch (f) {
    case SHG_FMT_JSON:
        return write_json(r, model_version, precision, out);
    case SHG_FMT_CSV:
        return shg_csv_write(r->angles, r->nframes, precision, out);
    case SHG_FMT_BVH:
        return shg_bvh_write_frames(r->angles, r->nframes, r->fps, shg_skeleton_default(),
                                    precision, out);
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
        return shg_gltf_write(r->angles, r->nframes, r->fps, shg_skeleton_default(), out);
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
