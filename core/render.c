/* render.c - perspective SVG rendering of the hand skeleton. */
#include "render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hand_volume.h"

void shg_render_default_opts(shg_render_opts *o)
{
    *o = (shg_render_opts){240, 280, 0, 25, -20, 420, NULL, 0};
}

typedef struct {
    double depth;
    int kind; /* 0 bone, 1 sphere */
    double x0, y0, x1, y1, r0, r1;
    int finger;
} prim;

static const char *const finger_color[SHG_NFINGERS] = {"#c8553d", "#2e86ab", "#3c9d5d",
                                                       "#8e5ea2", "#d4a017"};

/* Append text with XML special characters escaped. */

static int cmp_prim(const void *a, const void *b)
{
    const prim *p = a, *q = b;
    /* larger depth (farther) first; spheres after bones at equal depth */
    if (p->depth > q->depth)
        return -1;
    if (p->depth < q->depth)
        return 1;
    return p->kind - q->kind;
}

/* Camera space: rotate by yaw about Y, pitch about X; the camera sits on
 * +Z at `distance` looking toward -Z (the palm side), Y up. */
static void project(const shg_render_opts *o, const double p[3], double cx, double cy,
                    double focal, double out[3])
{
    double yw = o->yaw * M_PI / 180, pt = o->pitch * M_PI / 180;
    /* centre the hand roughly at its middle (y = 95 mm) */
    double x = p[0], y = p[1] - 95, z = p[2];
    double x1 = cos(yw) * x + sin(yw) * z, z1 = -sin(yw) * x + cos(yw) * z;
    double y2 = cos(pt) * y - sin(pt) * z1, z2 = sin(pt) * y + cos(pt) * z1;
    double d = o->distance - z2; /* distance from camera */
    if (d < 1)
        d = 1;
    out[0] = cx + focal * x1 / d;
    out[1] = cy - focal * y2 / d;
    out[2] = d;
}

static const char *label_at(const shg_recording *r, int t)
{
    for (int i = 0; i < r->nseg; i++)
        if (t >= r->seg[i].start && t < r->seg[i].end)
            return r->seg[i].label;
    return "";
}

shg_status shg_render_svg(const shg_recording *r, const shg_skeleton *sk, const int *frames,
                          int n, const shg_render_opts *opt, shg_dbuf *out)
{
    shg_render_opts o;
    if (opt)
        o = *opt;
    else
        shg_render_default_opts(&o);
    if (n < 1 || n > 1000)
        return SHG_EINVAL;
    for (int i = 0; i < n; i++)
        if (frames[i] < 0 || frames[i] >= r->nframes)
            return SHG_EINVAL;
    int cols = o.columns > 0 ? o.columns : n;
    int rows = (n + cols - 1) / cols;
    int top = o.title ? 30 : 0;
    int W = cols * o.cell_w, H = rows * o.cell_h + top;
    shg_dbuf_printf(out,
                    "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
                    "viewBox=\"0 0 %d %d\" font-family=\"sans-serif\">\n",
                    W, H, W, H);
    shg_dbuf_puts(out, "<defs>\n");
    for (int f = 0; f < SHG_NFINGERS; f++)
        shg_dbuf_printf(out,
                        "<radialGradient id=\"s%d\" cx=\"35%%\" cy=\"35%%\" r=\"65%%\">"
                        "<stop offset=\"0\" stop-color=\"#ffffff\"/>"
                        "<stop offset=\"1\" stop-color=\"%s\"/></radialGradient>\n",
                        f, finger_color[f]);
    shg_dbuf_puts(out, "<radialGradient id=\"sw\" cx=\"35%\" cy=\"35%\" r=\"65%\">"
                       "<stop offset=\"0\" stop-color=\"#ffffff\"/>"
                       "<stop offset=\"1\" stop-color=\"#555555\"/></radialGradient>\n"
                       "</defs>\n<rect width=\"100%\" height=\"100%\" fill=\"#fbfaf7\"/>\n");
    if (o.title) {
        shg_dbuf_printf(out,
                        "<text x=\"%d\" y=\"21\" font-size=\"16\" text-anchor=\"middle\" "
                        "fill=\"#222\">",
                        W / 2);
        shg_xml_put_text(out, o.title);
        shg_dbuf_puts(out, "</text>\n");
    }
    double focal = 1.9 * o.cell_w;
    for (int i = 0; i < n; i++) {
        int t = frames[i];
        double pos[SHG_NPOINTS][3], scr[SHG_NPOINTS][3];
        shg_fk(sk, r->frames + (size_t)t * SHG_NCHAN, pos, NULL);
        double cx = (i % cols) * o.cell_w + o.cell_w / 2.0;
        double cy = top + (i / cols) * o.cell_h + o.cell_h * 0.45;
        for (int p = 0; p < SHG_NPOINTS; p++)
            project(&o, pos[p], cx, cy, focal, scr[p]);
        prim pr[2 * SHG_NPOINTS + 4];
        int np = 0;
        for (int p = 1; p < SHG_NPOINTS; p++) {
            int q = shg_point_parent(p);
            double k0 = focal / scr[q][2], k1 = focal / scr[p][2], w = 5.5;
            if (o.volumes) /* the capsules of hand.h; metacarpals: the palm */
                w = q == 0 ? (p == 1 ? 6.0 : shg_segment_radius(SHG_SEG_PALM))
                           : shg_segment_radius(3 * ((q - 1) / 4) + (q - 1) % 4);
            pr[np++] = (prim){(scr[p][2] + scr[q][2]) / 2, 0, scr[q][0], scr[q][1], scr[p][0],
                              scr[p][1], w * k0, w * k1, (p - 1) / 4};
        }
        /* transverse line over the knuckles, for the shape of the palm */
        for (int f = 1; f < SHG_NFINGERS - 1; f++) {
            int a = 1 + 4 * f, b = 1 + 4 * (f + 1);
            double k = focal / scr[a][2];
            pr[np++] = (prim){(scr[a][2] + scr[b][2]) / 2 + 2, 0, scr[a][0], scr[a][1],
                              scr[b][0], scr[b][1], 3.5 * k, 3.5 * k, -1};
        }
        for (int p = 0; p < SHG_NPOINTS; p++) {
            int tip = p > 0 && (p - 1) % 4 == 3;
            double k = focal / scr[p][2], rr = tip ? 6.0 : 7.5;
            if (o.volumes && p > 0)
                rr = shg_segment_radius(3 * ((p - 1) / 4) + (tip ? 2 : (p - 1) % 4));
            if (o.volumes && p == 0)
                rr = 6.0;
            pr[np++] = (prim){scr[p][2] - 0.5, 1, scr[p][0], scr[p][1], 0, 0, rr * k, 0,
                              p == 0 ? -1 : (p - 1) / 4};
        }
        qsort(pr, (size_t)np, sizeof pr[0], cmp_prim);
        shg_dbuf_printf(out, "<g id=\"frame%d\">\n", t);
        for (int k = 0; k < np; k++) {
            const prim *q = &pr[k];
            if (q->kind == 0) {
                double w = q->r0 + q->r1;
                if (o.volumes) /* the true width: opaque, outlined */
                    w = w - 1.6;
                shg_dbuf_printf(out,
                                "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" "
                                "stroke=\"#3a3a3a\" stroke-width=\"%.1f\" stroke-linecap=\"round\"/>"
                                "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" "
                                "stroke=\"%s\" stroke-opacity=\"0.55\" stroke-width=\"%.1f\" "
                                "stroke-linecap=\"round\"/>\n",
                                q->x0, q->y0, q->x1, q->y1, w + 1.6, q->x0, q->y0, q->x1, q->y1,
                                q->finger < 0 ? "#e8e2d8" : "#f3efe8", w * 0.55);
            } else {
                shg_dbuf_printf(out,
                                "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"url(#s%s)\" "
                                "stroke=\"#333\" stroke-width=\"0.6\"/>\n",
                                q->x0, q->y0, q->r0,
                                q->finger < 0 ? "w" : (const char[]){(char)('0' + q->finger), 0});
            }
        }
        double ty = top + (i / cols) * o.cell_h + o.cell_h - 14;
        shg_dbuf_printf(out,
                        "<text x=\"%.1f\" y=\"%.1f\" font-size=\"13\" text-anchor=\"middle\" "
                        "fill=\"#333\">frame %d &#183; %.2f s &#183; %s</text>\n</g>\n",
                        cx, ty, t, t / r->fps, label_at(r, t));
    }
    return shg_dbuf_puts(out, "</svg>\n");
}
