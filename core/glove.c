/* glove.c - data-glove CSV through a map file (see glove.h). */
#include "glove.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"

static int num(const char *s, double *v)
{
    char *e;
    errno = 0;
    *v = strtod(s, &e);
    return e != s && !*e && !errno && isfinite(*v);
}

shg_status shg_glove_map_parse(const char *text, size_t len, shg_glove_map *m, shg_err *err)
{
    memset(m, 0, sizeof *m);
    m->decimal = '.';
    for (int c = 0; c < SHG_NCHAN; c++)
        m->column[c] = -1, m->scale[c] = 1;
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
        char key[64], a[64], b[64], c[64], extra[8];
        int k = sscanf(buf, "%63s %63s %63s %63s %7s", key, a, b, c, extra);
        if (k <= 0)
            continue;
        double v;
        if (!strcmp(key, "fps")) {
            if (k != 2 || !num(a, &v) || v < SHG_FPS_MIN || v > SHG_FPS_MAX)
                return shg_errf_line(err, line, SHG_EPARSE, "expected: fps RATE (1 to 1000)");
            m->fps = v;
        } else if (!strcmp(key, "columns")) {
            if (k != 2 || !num(a, &v) || v < 1 || v > SHG_GLOVE_MAX_COLUMNS || v != floor(v))
                return shg_errf_line(err, line, SHG_EPARSE, "expected: columns N (1 to 256)");
            m->columns = (int)v;
        } else if (!strcmp(key, "skip")) {
            if (k != 2 || !num(a, &v) || v < 0 || v > 1000 || v != floor(v))
                return shg_errf_line(err, line, SHG_EPARSE, "expected: skip N (0 to 1000 lines)");
            m->skip = (int)v;
        } else if (!strcmp(key, "separator")) {
            if (k != 2)
                return shg_errf_line(err, line, SHG_EPARSE,
                                     "expected: separator , ; : tab space or auto");
            if (!strcmp(a, "auto"))
                m->separator = 0;
            else if (!strcmp(a, "tab") || !strcmp(a, "space"))
                m->separator = ' ';
            else if (strlen(a) == 1 && strchr(",;:", a[0]))
                m->separator = a[0];
            else
                return shg_errf_line(err, line, SHG_EPARSE,
                                     "expected: separator , ; : tab space or auto");
        } else if (!strcmp(key, "decimal")) {
            if (k != 2 || (strcmp(a, ".") && strcmp(a, ",")))
                return shg_errf_line(err, line, SHG_EPARSE, "expected: decimal . or decimal ,");
            m->decimal = a[0];
        } else {
            int ch = shg_channel_find(key);
            if (ch < 0)
                return shg_errf_line(
                    err, line, SHG_EPARSE,
                    "unknown setting or channel (fps, columns, separator, decimal, "
                    "skip, or a channel such as index_mcp_x)");
            double col, sc, off = 0;
            if (k < 3 || k > 4 || !num(a, &col) || col < 0 || col >= SHG_GLOVE_MAX_COLUMNS ||
                col != floor(col) || !num(b, &sc) || (k == 4 && !num(c, &off)))
                return shg_errf_line(err, line, SHG_EPARSE,
                                     "expected: CHANNEL COLUMN SCALE [OFFSET] (numbers)");
            if (m->column[ch] >= 0)
                return shg_errf_line(err, line, SHG_EPARSE, "channel given twice");
            m->column[ch] = (int)col;
            m->scale[ch] = sc;
            m->offset[ch] = off;
        }
    }
    if (!(m->fps > 0))
        return shg_errf(err, SHG_EINVAL, "the map needs 'fps RATE'");
    if (m->columns < 1)
        return shg_errf(err, SHG_EINVAL, "the map needs 'columns N'");
    if (m->decimal == ',' && m->separator == ',')
        return shg_errf(err, SHG_EINVAL, "a decimal comma cannot also separate columns");
    int any = 0;
    for (int c = 0; c < SHG_NCHAN; c++) {
        if (m->column[c] >= m->columns)
            return shg_errf(err, SHG_EINVAL, "channel %s reads column %d of %d",
                            shg_channel_name(c), m->column[c], m->columns);
        any |= m->column[c] >= 0;
    }
    if (!any)
        return shg_errf(err, SHG_EINVAL, "the map names no channel");
    return SHG_OK;
}

/* The frames made so far: they grow by doubling. */
typedef struct {
    double *f;
    long n, cap, max;
} frames_out;

/* Room for one more frame: its 45 values, or NULL (SHG_ELIMIT past max,
 * SHG_ENOMEM in *st). */
static double *frame_add(frames_out *o, shg_status *st)
{
    if (o->n >= o->max) {
        *st = SHG_ELIMIT;
        return NULL;
    }
    if (o->n == o->cap) {
        long cap = o->cap ? o->cap * 2 : 1024;
        double *f = realloc(o->f, (size_t)cap * SHG_NCHAN * sizeof *f);
        if (!f) {
            *st = SHG_ENOMEM;
            return NULL;
        }
        o->f = f;
        o->cap = cap;
    }
    return o->f + (size_t)o->n++ * SHG_NCHAN;
}

/* Frame k at fps from rows a (row i) and b (row i + 1, or NULL: a is the
 * last row) at src fps: linear between them, as shg_recording_resample. */
static void frame_at(long k, double src, double fps, const double *a, const double *b,
                     double *d)
{
    double s = k * src / fps, u = s - floor(s + 1e-6);
    for (int c = 0; c < SHG_NCHAN; c++)
        d[c] = (!b || u < 1e-6) ? a[c] : (1 - u) * a[c] + u * b[c];
}

/* The frame index of output frame k in the rows: floor(k * src / fps). */
static long row_of(long k, double src, double fps)
{
    return (long)floor(k * src / fps + 1e-6);
}

shg_status shg_glove_read(const char *text, size_t len, const shg_glove_map *m, shg_recording **out,
                          shg_err *err)
{
    return shg_glove_read_at(text, len, m, 0, SHG_DEFAULT_MAX_FRAMES, out, NULL, err);
}

shg_status shg_glove_read_at(const char *text, size_t len, const shg_glove_map *m, double fps,
                             long max_frames, shg_recording **out, long *nrows, shg_err *err)
{
    *out = NULL;
    if (nrows)
        *nrows = 0;
    if (memchr(text, '\0', len))
        return shg_errf(err, SHG_EPARSE, "a NUL byte in the glove file");
    double src = m->fps;
    if (!(fps > 0))
        fps = src;
    /* the rows are resampled as they are read (only the last two kept):
     * a million rows of "0" at 1000 fps held 719 MB as rows of 45 doubles */
    frames_out o = {NULL, 0, 0, max_frames};
    double prev[SHG_NCHAN], row[SHG_NCHAN];
    long n = 0;
    double vals[SHG_GLOVE_MAX_COLUMNS];
    char sep = m->separator;
    const char *p = text, *end = text + len;
    int line = 0;
    shg_status st = SHG_OK;
    while (p < end && !st) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (!eol)
            eol = end;
        line++;
        const char *q = p, *qe = eol;
        p = eol + 1;
        if (qe > q && qe[-1] == '\r')
            qe--;
        if (line <= m->skip)
            continue;
        int blank = 1;
        for (const char *r = q; r < qe; r++)
            blank &= isspace((unsigned char)*r) != 0;
        if (blank)
            continue;
        if (!sep) { /* auto: the first of tab ; : , the row holds, else spaces */
            sep = ' ';
            static const char cand[] = {'\t', ';', ':', ','};
            for (int i = 0; i < 4; i++)
                if ((cand[i] != ',' || m->decimal != ',') && memchr(q, cand[i], (size_t)(qe - q))) {
                    sep = cand[i] == '\t' ? ' ' : cand[i];
                    break;
                }
        }
        int nv = 0;
        const char *f = q;
        while (f <= qe && !st) {
            const char *fe = f;
            if (sep == ' ') {
                while (f < qe && isspace((unsigned char)*f))
                    f++;
                if (f >= qe)
                    break;
                fe = f;
                while (fe < qe && !isspace((unsigned char)*fe))
                    fe++;
            } else {
                fe = memchr(f, sep, (size_t)(qe - f));
                if (!fe)
                    fe = qe;
            }
            char tok[64];
            const char *a = f, *b = fe;
            while (a < b && isspace((unsigned char)*a))
                a++;
            while (b > a && isspace((unsigned char)b[-1]))
                b--;
            size_t tl = (size_t)(b - a);
            if (nv >= m->columns) {
                st = shg_errf_line(err, line, SHG_EPARSE, "more than %d values", m->columns);
                break;
            }
            if (tl == 0 || tl >= sizeof tok) {
                st = shg_errf_line(err, line, SHG_EPARSE, "column %d is empty or too long", nv);
                break;
            }
            memcpy(tok, a, tl);
            tok[tl] = '\0';
            if (m->decimal == ',') {
                for (char *c = tok; *c; c++) {
                    if (*c == ',')
                        *c = '.';
                    else if (*c == '.')
                        *c = 'x'; /* a '.' is not a decimal point here */
                }
            }
            if (!num(tok, &vals[nv])) {
                st = shg_errf_line(err, line, SHG_EPARSE, "column %d: '%.*s' is not a number", nv,
                                   (int)tl, a);
                break;
            }
            nv++;
            if (fe >= qe)
                break;
            f = fe + (sep == ' ' ? 0 : 1);
        }
        if (st)
            break;
        if (nv != m->columns) {
            st = shg_errf_line(err, line, SHG_EPARSE, "%d values, the map says %d columns", nv,
                               m->columns);
            break;
        }
        for (int c = 0; c < SHG_NCHAN && !st; c++) {
            row[c] = m->column[c] < 0 ? 0 : vals[m->column[c]] * m->scale[c] + m->offset[c];
            if (!isfinite(row[c]) || fabs(row[c]) > SHG_ANGLE_ABS_MAX) {
                st = shg_errf_line(err, line, SHG_EINVAL,
                                   "%s = %g degrees is beyond one turn (check the scale)",
                                   shg_channel_name(c), row[c]);
            }
        }
        if (st)
            break;
        /* the frames between the previous row and this one */
        while (n > 0 && row_of(o.n, src, fps) <= n - 1) {
            double *d = frame_add(&o, &st);
            if (!d)
                break;
            frame_at(o.n - 1, src, fps, prev, row, d);
        }
        if (st == SHG_ELIMIT)
            shg_errf_line(err, line, st, "the rows at %g fps make more than %ld frames at %g fps",
                          src, max_frames, fps);
        else if (st)
            shg_errf(err, st, "out of memory");
        if (st)
            break;
        memcpy(prev, row, sizeof prev);
        n++;
    }
    if (!st && n == 0)
        st = shg_errf(err, SHG_EINVAL, "the glove file has no rows");
    /* the last row's frames */
    for (long total = st ? 0 : shg_resample_count((int)(n < INT_MAX ? n : INT_MAX), src, fps);
         !st && o.n < total;) {
        double *d = frame_add(&o, &st);
        if (d)
            frame_at(o.n - 1, src, fps, prev, NULL, d);
        else if (st == SHG_ELIMIT)
            shg_errf(err, st, "%ld rows at %g fps are more than %ld frames at %g fps", n, src,
                     max_frames, fps);
        else
            shg_errf(err, st, "out of memory");
    }
    shg_recording *r = NULL;
    if (!st && (st = shg_recording_new(0, 0, fps, &r)))
        shg_errf(err, st, "out of memory");
    if (!st) { /* the frames, trimmed, become the recording's */
        double *f = realloc(o.f, (size_t)o.n * SHG_NCHAN * sizeof *f);
        free(r->frames);
        r->frames = f ? f : o.f;
        r->nframes = (int)o.n;
        o.f = NULL;
        *out = r;
        if (nrows)
            *nrows = n;
    }
    free(o.f);
    return st;
}

void shg_glove_report(const shg_glove_map *m, shg_dbuf *out)
{
    shg_dbuf_printf(out, "{\"fps\":%g,\"columns\":%d,\"channels\":{", m->fps, m->columns);
    int k = 0;
    for (int c = 0; c < SHG_NCHAN; c++)
        if (m->column[c] >= 0)
            shg_dbuf_printf(out, "%s\"%s\":{\"column\":%d,\"scale\":%.17g,\"offset\":%.17g}",
                            k++ ? "," : "", shg_channel_name(c), m->column[c], m->scale[c],
                            m->offset[c]);
    shg_dbuf_puts(out, "},\"unmapped\":[");
    k = 0;
    for (int c = 0; c < SHG_NCHAN; c++)
        if (m->column[c] < 0)
            shg_dbuf_printf(out, "%s\"%s\"", k++ ? "," : "", shg_channel_name(c));
    shg_dbuf_puts(out, "]}");
}
