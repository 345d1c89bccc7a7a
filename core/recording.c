/* recording.c - recording validation, JSON corpus reader/writer, CSV and
 * text-matrix I/O.  long-file: the corpus format's reader (with the
 * scan that reads the frames without a jansson tree), writer and validator
 * belong together; CSV and matrices are small. */
#include "recording.h"

#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"

#define FILE_CAP ((size_t)1 << 30) /* a recording file larger than 1 GiB is refused */

shg_status shg_recording_new(int nframes, int nseg, double fps, shg_recording **out)
{
    *out = NULL;
    if (nframes < 0 || nseg < 0)
        return SHG_EINVAL;
    shg_recording *r = calloc(1, sizeof *r);
    if (!r)
        return SHG_ENOMEM;
    r->fps = fps;
    r->nframes = nframes;
    r->nseg = nseg;
    r->frames = calloc((size_t)(nframes ? nframes : 1) * SHG_NCHAN, sizeof(double));
    r->seg = calloc((size_t)(nseg ? nseg : 1), sizeof(shg_segment));
    if (!r->frames || !r->seg) {
        shg_recording_free(r);
        return SHG_ENOMEM;
    }
    *out = r;
    return SHG_OK;
}

void shg_recording_free(shg_recording *r)
{
    if (!r)
        return;
    free(r->frames);
    free(r->seg);
    free(r->meta_json);
    free(r);
}

int shg_label_valid(const char *s)
{
    size_t n = 0;
    for (; s[n]; n++) {
        char c = s[n];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_'))
            return 0;
        if (n + 1 >= SHG_LABEL_MAX)
            return 0;
    }
    return n > 0;
}

shg_status shg_recording_check(const shg_recording *r, shg_err *err)
{
    if (!(r->fps >= SHG_FPS_MIN && r->fps <= SHG_FPS_MAX)) {
        shg_err_pointer(err, "/fps");
        return shg_errf(err, SHG_EINVAL, "fps must be a number in [%g, %g], got %g", SHG_FPS_MIN,
                        SHG_FPS_MAX, r->fps);
    }
    if (r->nframes < 1) {
        shg_err_pointer(err, "/frames");
        return shg_errf(err, SHG_EINVAL, "a recording needs at least one frame");
    }
    for (int t = 0; t < r->nframes; t++)
        for (int c = 0; c < SHG_NCHAN; c++)
            if (!isfinite(r->frames[(size_t)t * SHG_NCHAN + c])) {
                shg_err_pointer(err, "/frames/%d/%d", t, c);
                return shg_errf(err, SHG_EINVAL, "frame %d, channel %d (%s): not a finite number",
                                t, c, shg_channel_name(c));
            } else if (fabs(r->frames[(size_t)t * SHG_NCHAN + c]) > SHG_ANGLE_ABS_MAX) {
                shg_err_pointer(err, "/frames/%d/%d", t, c);
                return shg_errf(err, SHG_EINVAL,
                                "frame %d, channel %d (%s): %g is not a joint angle in degrees "
                                "(allowed: -%g to %g)",
                                t, c, shg_channel_name(c), r->frames[(size_t)t * SHG_NCHAN + c],
                                SHG_ANGLE_ABS_MAX, SHG_ANGLE_ABS_MAX);
            }
    if (r->nseg == 0)
        return SHG_OK;
    int expect = 0;
    for (int i = 0; i < r->nseg; i++) {
        const shg_segment *s = &r->seg[i];
        if (!shg_label_valid(s->label)) {
            shg_err_pointer(err, "/labels/%d/label", i);
            return shg_errf(err, SHG_EINVAL,
                            "segment %d: label '%s' is not 1..31 characters of [A-Za-z0-9_]", i,
                            s->label);
        }
        if (s->start != expect) {
            shg_err_pointer(err, "/labels/%d/start", i);
            return shg_errf(err, SHG_EINVAL,
                            "segment %d ('%s'): start is %d but must be %d (segments must be "
                            "contiguous and begin at frame 0)",
                            i, s->label, s->start, expect);
        }
        if (s->end <= s->start) {
            shg_err_pointer(err, "/labels/%d/end", i);
            return shg_errf(err, SHG_EINVAL,
                            "segment %d ('%s'): end %d must be greater than start %d", i,
                            s->label, s->end, s->start);
        }
        if (s->end > r->nframes) {
            shg_err_pointer(err, "/labels/%d/end", i);
            return shg_errf(err, SHG_EINVAL,
                            "segment %d ('%s'): end %d is past the last frame (%d frames)", i,
                            s->label, s->end, r->nframes);
        }
        expect = s->end;
    }
    if (expect != r->nframes) {
        shg_err_pointer(err, "/labels/%d/end", r->nseg - 1);
        return shg_errf(err, SHG_EINVAL,
                        "the labels cover frames 0..%d but the recording has %d frames; the last "
                        "segment must end at %d",
                        expect, r->nframes, r->nframes);
    }
    return SHG_OK;
}

/* Integer-valued JSON number in [lo, hi]. */
static int get_int(const json_t *v, long lo, long hi, long *out)
{
    if (json_is_integer(v)) {
        json_int_t x = json_integer_value(v);
        if (x < lo || x > hi)
            return 0;
        *out = (long)x;
        return 1;
    }
    return 0;
}

/* frames parsed beside jansson (fast_frames below), or none */
typedef struct {
    int found;
    double *v; /* T x SHG_NCHAN */
    size_t T;
} pre_frames;

/* ---- the frames without a jansson tree ---------------------------------- */

typedef struct {
    const char *s;
    size_t n, i;
} scan;

static void sc_ws(scan *c)
{
    while (c->i < c->n && (c->s[c->i] == ' ' || c->s[c->i] == '\t' || c->s[c->i] == '\n' ||
                           c->s[c->i] == '\r'))
        c->i++;
}

/* Past a string starting at '"'; *esc set when it holds an escape. */
static int sc_string(scan *c, int *esc)
{
    if (c->i >= c->n || c->s[c->i] != '"')
        return 0;
    for (c->i++; c->i < c->n; c->i++) {
        if (c->s[c->i] == '\\') {
            *esc = 1;
            c->i++;
        } else if (c->s[c->i] == '"') {
            c->i++;
            return 1;
        }
    }
    return 0;
}

/* Past any value (structure only; jansson checks the rest). */
static int sc_value(scan *c, int depth)
{
    sc_ws(c);
    if (c->i >= c->n || depth > 64)
        return 0;
    char ch = c->s[c->i];
    int esc = 0;
    if (ch == '"')
        return sc_string(c, &esc);
    if (ch == '{' || ch == '[') {
        char close = ch == '{' ? '}' : ']';
        c->i++;
        sc_ws(c);
        if (c->i < c->n && c->s[c->i] == close) {
            c->i++;
            return 1;
        }
        for (;;) {
            if (ch == '{') {
                sc_ws(c);
                if (!sc_string(c, &esc))
                    return 0;
                sc_ws(c);
                if (c->i >= c->n || c->s[c->i++] != ':')
                    return 0;
            }
            if (!sc_value(c, depth + 1))
                return 0;
            sc_ws(c);
            if (c->i >= c->n)
                return 0;
            if (c->s[c->i] == ',') {
                c->i++;
                continue;
            }
            if (c->s[c->i] == close) {
                c->i++;
                return 1;
            }
            return 0;
        }
    }
    while (c->i < c->n && !strchr(" \t\r\n,]}", c->s[c->i]))
        c->i++;
    return 1;
}

/* Does the input continue with word (bounded by the length)? */
static int sc_is(const scan *c, const char *word)
{
    size_t w = strlen(word);
    return c->n - c->i >= w && !memcmp(c->s + c->i, word, w);
}

/* Line and column (1-based) of byte i, as jansson counts them. */
static void sc_where(const scan *c, size_t i, int *line, int *col)
{
    *line = 1;
    *col = 1;
    for (size_t k = 0; k < i && k < c->n; k++) {
        if (c->s[k] == '\n') {
            (*line)++;
            *col = 1;
        } else {
            (*col)++;
        }
    }
}

static shg_status sc_syntax(const scan *c, const char *what, shg_err *err)
{
    int line, col;
    sc_where(c, c->i, &line, &col);
    shg_err_pointer(err, "%s", "");
    shg_errf(err, SHG_EPARSE, "invalid JSON at line %d, column %d: %s", line, col, what);
    if (err) {
        err->line = line;
        err->column = col;
    }
    return SHG_EPARSE;
}

/* After an array element: 1 past a ',', 0 past the closing ']', -1 when
 * neither follows. */
static int sc_next(scan *c)
{
    sc_ws(c);
    if (c->i < c->n && (c->s[c->i] == ',' || c->s[c->i] == ']'))
        return c->s[c->i++] == ',';
    return -1;
}

/* A JSON number at c->i (RFC 8259 grammar) as a double. */
static shg_status sc_number(scan *c, double *v, shg_err *err)
{
    size_t a = c->i, i = a;
    if (i < c->n && c->s[i] == '-')
        i++;
    if (i < c->n && c->s[i] == '0')
        i++;
    else if (i < c->n && c->s[i] >= '1' && c->s[i] <= '9')
        while (i < c->n && c->s[i] >= '0' && c->s[i] <= '9')
            i++;
    else
        return sc_syntax(c, "invalid token", err);
    if (i < c->n && c->s[i] == '.') {
        i++;
        if (!(i < c->n && c->s[i] >= '0' && c->s[i] <= '9'))
            return sc_syntax(c, "invalid token", err);
        while (i < c->n && c->s[i] >= '0' && c->s[i] <= '9')
            i++;
    }
    if (i < c->n && (c->s[i] == 'e' || c->s[i] == 'E')) {
        i++;
        if (i < c->n && (c->s[i] == '+' || c->s[i] == '-'))
            i++;
        if (!(i < c->n && c->s[i] >= '0' && c->s[i] <= '9'))
            return sc_syntax(c, "invalid token", err);
        while (i < c->n && c->s[i] >= '0' && c->s[i] <= '9')
            i++;
    }
    char buf[80];
    if (i - a >= sizeof buf) /* 80 digits hold any double; longer is not an angle */
        return sc_syntax(c, "number too long", err);
    memcpy(buf, c->s + a, i - a);
    buf[i - a] = '\0';
    errno = 0;
    *v = strtod(buf, NULL);
    if (!isfinite(*v) || (errno == ERANGE && fabs(*v) > 1))
        return sc_syntax(c, "real number overflow", err);
    c->i = i;
    return SHG_OK;
}

/* The value at c->i is the "frames" array: read it into pf.  Errors as
 * parse_doc words them (JSON pointers /frames/t/c). */
static shg_status sc_frames(scan *c, int max_frames, pre_frames *pf, shg_err *err)
{
    sc_ws(c);
    if (c->i >= c->n || c->s[c->i] != '[') {
        shg_err_pointer(err, "/frames");
        return shg_errf(err, SHG_EINVAL, "frames must be an array of frames");
    }
    c->i++;
    size_t cap = 0, T = 0;
    sc_ws(c);
    if (c->i < c->n && c->s[c->i] == ']') {
        c->i++;
        pf->found = 1;
        return SHG_OK;
    }
    for (;;) {
        sc_ws(c);
        if (c->i >= c->n)
            return sc_syntax(c, "unexpected end of input", err);
        if (T >= (size_t)max_frames) {
            shg_err_pointer(err, "/frames");
            return shg_errf(err, SHG_ELIMIT, "more than %d frames: over the limit of %d",
                            max_frames, max_frames);
        }
        if (c->s[c->i] != '[') {
            shg_err_pointer(err, "/frames/%zu", T);
            return shg_errf(err, SHG_EINVAL, "frame %zu must be an array of %d numbers", T,
                            SHG_NCHAN);
        }
        c->i++;
        if (T == cap) {
            size_t nc = cap ? 2 * cap : 16;
            double *nv = realloc(pf->v, nc * SHG_NCHAN * sizeof *nv);
            if (!nv)
                return shg_errf(err, SHG_ENOMEM, "out of memory for %zu frames", nc);
            pf->v = nv;
            cap = nc;
        }
        size_t k = 0;
        sc_ws(c);
        if (c->i < c->n && c->s[c->i] == ']') {
            c->i++;
        } else {
            for (;;) {
                sc_ws(c);
                if (c->i >= c->n)
                    return sc_syntax(c, "unexpected end of input", err);
                char ch = c->s[c->i];
                if (ch == '-' || (ch >= '0' && ch <= '9')) {
                    double v = 0;
                    shg_status st = sc_number(c, &v, err);
                    if (st)
                        return st;
                    if (k < SHG_NCHAN)
                        pf->v[T * SHG_NCHAN + k] = v;
                } else if (ch == '"' || ch == '{' || ch == '[' || sc_is(c, "null") ||
                           sc_is(c, "true") || sc_is(c, "false")) {
                    if (k >= SHG_NCHAN) {
                        shg_err_pointer(err, "/frames/%zu", T);
                        return shg_errf(err, SHG_EINVAL,
                                        "frame %zu has more than %d values; it must have %d "
                                        "(one per channel)",
                                        T, SHG_NCHAN, SHG_NCHAN);
                    }
                    shg_err_pointer(err, "/frames/%zu/%zu", T, k);
                    return shg_errf(err, SHG_EINVAL, "frame %zu, channel %zu (%s): not a number",
                                    T, k, shg_channel_name((int)k));
                } else {
                    return sc_syntax(c, "invalid token", err);
                }
                k++;
                int more = sc_next(c);
                if (more < 0)
                    return sc_syntax(c, "']' or ',' expected", err);
                if (!more)
                    break;
            }
        }
        if (k != SHG_NCHAN) {
            shg_err_pointer(err, "/frames/%zu", T);
            return shg_errf(err, SHG_EINVAL,
                            "frame %zu has %zu values; it must have %d (one per channel)", T, k,
                            SHG_NCHAN);
        }
        T++;
        int more = sc_next(c);
        if (more < 0)
            return sc_syntax(c, "']' or ',' expected", err);
        if (!more)
            break;
    }
    pf->found = 1;
    pf->T = T;
    return SHG_OK;
}

/* Find the top-level "frames" and read it; *blank is a copy of the text
 * with that value replaced by "[]" and spaces (newlines kept), or NULL
 * when the text is not an object whose structure this scan follows (then
 * jansson alone parses it, as before, and reports what is wrong). */
static shg_status fast_frames(const char *text, size_t len, int max_frames, pre_frames *pf,
                              char **blank, shg_err *err)
{
    *blank = NULL;
    scan c = {text, len, 0};
    sc_ws(&c);
    if (c.i >= c.n || text[c.i] != '{')
        return SHG_OK;
    c.i++;
    size_t a = 0, b = 0;
    for (;;) {
        sc_ws(&c);
        if (c.i < c.n && text[c.i] == '}')
            break;
        size_t k0 = c.i;
        int esc = 0;
        if (!sc_string(&c, &esc))
            return SHG_OK;
        if (esc) { /* "fr\u0061mes" would slip past this scan into jansson */
            shg_err_pointer(err, "%s", "");
            return shg_errf(err, SHG_EINVAL,
                            "field names must be written without escapes (allowed: format, fps, "
                            "channels, frames, labels, meta)");
        }
        int is_frames = c.i - k0 == 8 && !memcmp(text + k0, "\"frames\"", 8);
        sc_ws(&c);
        if (c.i >= c.n || text[c.i] != ':')
            return SHG_OK;
        c.i++;
        sc_ws(&c);
        if (is_frames && !pf->found) {
            a = c.i;
            shg_status st = sc_frames(&c, max_frames, pf, err);
            if (st)
                return st;
            b = c.i;
        } else if (!sc_value(&c, 0)) {
            break; /* jansson (on the blanked copy) reports it */
        }
        sc_ws(&c);
        if (c.i < c.n && text[c.i] == ',') {
            c.i++;
            continue;
        }
        break;
    }
    if (!pf->found)
        return SHG_OK;
    char *cp = malloc(len + 1);
    if (!cp)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    memcpy(cp, text, a);
    for (size_t i = a; i < b; i++) /* every newline stays where it was */
        cp[i] = text[i] == '\n' ? '\n' : ' ';
    cp[a] = '[';     /* text[a] is the '[' ... */
    cp[b - 1] = ']'; /* ... and text[b - 1] the ']' of the frames */
    memcpy(cp + b, text + b, len - b);
    cp[len] = '\0';
    *blank = cp;
    return SHG_OK;
}

static shg_status parse_doc(const json_t *doc, const shg_rec_limits *lim, const pre_frames *pf,
                            shg_recording **out, shg_err *err)
{
    shg_recording *r = NULL;
    shg_status st;
    if (!json_is_object(doc)) {
        shg_err_pointer(err, "%s", "");
        return shg_errf(err, SHG_EINVAL, "a recording must be a JSON object");
    }
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)doc, key, val)
    {
        if (strcmp(key, "format") && strcmp(key, "fps") && strcmp(key, "channels") &&
            strcmp(key, "frames") && strcmp(key, "labels") && strcmp(key, "meta")) {
            shg_err_pointer(err, "/%s", key);
            return shg_errf(err, SHG_EINVAL,
                            "unknown field '%.64s' (allowed: format, fps, channels, frames, "
                            "labels, meta)",
                            key);
        }
    }
    const json_t *fmt = json_object_get(doc, "format");
    if (fmt && (!json_is_string(fmt) || strcmp(json_string_value(fmt), SHG_RECORDING_FORMAT))) {
        shg_err_pointer(err, "/format");
        return shg_errf(err, SHG_EINVAL, "format must be \"%s\"", SHG_RECORDING_FORMAT);
    }
    const json_t *fps = json_object_get(doc, "fps");
    if (!fps) {
        shg_err_pointer(err, "/fps");
        return shg_errf(err, SHG_EINVAL, "missing field 'fps' (frames per second, e.g. 30)");
    }
    if (!json_is_number(fps)) {
        shg_err_pointer(err, "/fps");
        return shg_errf(err, SHG_EINVAL, "fps must be a number");
    }
    const json_t *ch = json_object_get(doc, "channels");
    if (ch) {
        if (!json_is_array(ch) || json_array_size(ch) != SHG_NCHAN) {
            shg_err_pointer(err, "/channels");
            return shg_errf(err, SHG_EINVAL, "channels must be an array of the %d channel names",
                            SHG_NCHAN);
        }
        for (int c = 0; c < SHG_NCHAN; c++) {
            const json_t *n = json_array_get(ch, (size_t)c);
            if (!json_is_string(n) || strcmp(json_string_value(n), shg_channel_name(c))) {
                shg_err_pointer(err, "/channels/%d", c);
                return shg_errf(err, SHG_EINVAL, "channel %d must be named \"%s\"", c,
                                shg_channel_name(c));
            }
        }
    }
    const json_t *frames = json_object_get(doc, "frames");
    /* with pf->found, "frames" in doc is the blanked "[]" (a second key of
     * that name made jansson refuse the document as a duplicate) */
    if (!pf->found && (!frames || !json_is_array(frames))) {
        shg_err_pointer(err, "/frames");
        return shg_errf(err, SHG_EINVAL,
                        frames ? "frames must be an array of frames"
                               : "missing field 'frames' (an array of %d-number arrays)",
                        SHG_NCHAN);
    }
    size_t T = pf->found ? pf->T : json_array_size(frames);
    if (T == 0) {
        shg_err_pointer(err, "/frames");
        return shg_errf(err, SHG_EINVAL, "frames is empty; a recording needs at least one frame");
    }
    if (T > (size_t)lim->max_frames) {
        shg_err_pointer(err, "/frames");
        return shg_errf(err, SHG_ELIMIT, "%zu frames is over the limit of %d", T,
                        lim->max_frames);
    }
    const json_t *labels = json_object_get(doc, "labels");
    if (!labels || !json_is_array(labels)) {
        shg_err_pointer(err, "/labels");
        return shg_errf(err, SHG_EINVAL,
                        labels ? "labels must be an array of {label, start, end} objects"
                               : "missing field 'labels' (segments {label, start, end})");
    }
    size_t S = json_array_size(labels);
    if (S == 0) {
        shg_err_pointer(err, "/labels");
        return shg_errf(err, SHG_EINVAL, "labels is empty; every frame needs a label");
    }
    if (S > (size_t)lim->max_segments) {
        shg_err_pointer(err, "/labels");
        return shg_errf(err, SHG_ELIMIT, "%zu segments is over the limit of %d", S,
                        lim->max_segments);
    }
    const json_t *meta = json_object_get(doc, "meta");
    if (meta && !json_is_object(meta)) {
        shg_err_pointer(err, "/meta");
        return shg_errf(err, SHG_EINVAL, "meta must be an object");
    }
    st = shg_recording_new((int)T, (int)S, json_number_value(fps), &r);
    if (st)
        return shg_errf(err, st, "out of memory for %zu frames", T);
    if (pf->found)
        memcpy(r->frames, pf->v, T * SHG_NCHAN * sizeof *r->frames);
    for (size_t t = 0; !pf->found && t < T; t++) {
        const json_t *fr = json_array_get(frames, t);
        if (!json_is_array(fr) || json_array_size(fr) != SHG_NCHAN) {
            shg_err_pointer(err, "/frames/%zu", t);
            if (json_is_array(fr))
                st = shg_errf(err, SHG_EINVAL,
                              "frame %zu has %zu values; it must have %d (one per channel)", t,
                              json_array_size(fr), SHG_NCHAN);
            else
                st = shg_errf(err, SHG_EINVAL, "frame %zu must be an array of %d numbers", t,
                              SHG_NCHAN);
            goto fail;
        }
        for (int c = 0; c < SHG_NCHAN; c++) {
            const json_t *x = json_array_get(fr, (size_t)c);
            if (!json_is_number(x)) {
                shg_err_pointer(err, "/frames/%zu/%d", t, c);
                st = shg_errf(err, SHG_EINVAL, "frame %zu, channel %d (%s): not a number", t, c,
                              shg_channel_name(c));
                goto fail;
            }
            r->frames[t * SHG_NCHAN + (size_t)c] = json_number_value(x);
        }
    }
    for (size_t i = 0; i < S; i++) {
        const json_t *sg = json_array_get(labels, i);
        if (!json_is_object(sg)) {
            shg_err_pointer(err, "/labels/%zu", i);
            st = shg_errf(err, SHG_EINVAL, "segment %zu must be an object {label, start, end}", i);
            goto fail;
        }
        json_object_foreach((json_t *)sg, key, val)
        {
            if (strcmp(key, "label") && strcmp(key, "start") && strcmp(key, "end")) {
                shg_err_pointer(err, "/labels/%zu/%s", i, key);
                st = shg_errf(err, SHG_EINVAL,
                              "segment %zu: unknown field '%.64s' (allowed: label, start, end)", i,
                              key);
                goto fail;
            }
        }
        const json_t *lb = json_object_get(sg, "label");
        if (!json_is_string(lb) || !shg_label_valid(json_string_value(lb))) {
            shg_err_pointer(err, "/labels/%zu/label", i);
            st = shg_errf(err, SHG_EINVAL,
                          "segment %zu: label must be a string of 1..31 characters of "
                          "[A-Za-z0-9_]",
                          i);
            goto fail;
        }
        snprintf(r->seg[i].label, SHG_LABEL_MAX, "%s", json_string_value(lb));
        long v;
        static const char *const which[2] = {"start", "end"};
        for (int k = 0; k < 2; k++) {
            if (!get_int(json_object_get(sg, which[k]), 0, (long)T, &v)) {
                shg_err_pointer(err, "/labels/%zu/%s", i, which[k]);
                st = shg_errf(err, SHG_EINVAL,
                              "segment %zu: %s must be an integer frame index in [0, %zu]", i,
                              which[k], T);
                goto fail;
            }
            if (k == 0)
                r->seg[i].start = (int)v;
            else
                r->seg[i].end = (int)v;
        }
    }
    if (meta) {
        r->meta_json = json_dumps(meta, JSON_COMPACT | JSON_SORT_KEYS);
        if (!r->meta_json) {
            shg_err_pointer(err, "/meta");
            st = shg_errf(err, SHG_EINVAL, "meta cannot be serialised");
            goto fail;
        }
    }
    st = shg_recording_check(r, err);
    if (st)
        goto fail;
    *out = r;
    return SHG_OK;
fail:
    shg_recording_free(r);
    return st;
}

shg_status shg_recording_parse(const char *text, size_t len, const shg_rec_limits *limits,
                               shg_recording **out, shg_err *err)
{
    shg_rec_limits lim = {SHG_DEFAULT_MAX_FRAMES, SHG_DEFAULT_MAX_SEGMENTS};
    if (limits)
        lim = *limits;
    *out = NULL;
    /* the frames (nearly all of a recording's bytes) are read straight into
     * doubles; jansson parses the rest, with the frames blanked out in a
     * copy so that its line and column numbers stay right.  A jansson tree
     * of 55 MB of numbers took 1.5 GB; this takes the copy and 8 bytes a
     * number. */
    pre_frames pf = {0};
    char *blank = NULL;
    shg_status fst = fast_frames(text, len, lim.max_frames, &pf, &blank, err);
    if (fst) {
        free(pf.v);
        return fst;
    }
    json_error_t je;
    json_t *doc = json_loadb(blank ? blank : text, len, JSON_REJECT_DUPLICATES, &je);
    free(blank);
    if (!doc) {
        free(pf.v);
        shg_err_pointer(err, "%s", "");
        shg_errf(err, SHG_EPARSE, "invalid JSON at line %d, column %d: %s", je.line, je.column,
                 je.text);
        if (err) {
            err->line = je.line;
            err->column = je.column;
        }
        return SHG_EPARSE;
    }
    shg_status st = parse_doc(doc, &lim, &pf, out, err);
    json_decref(doc);
    free(pf.v);
    return st;
}

typedef struct {
    const shg_rec_limits *limits;
    shg_recording **out;
} rec_target;

static shg_status parse_cb(const char *d, size_t n, void *out, shg_err *e)
{
    rec_target *t = out;
    return shg_recording_parse(d, n, t->limits, t->out, e);
}

shg_status shg_recording_load(const char *path, const shg_rec_limits *limits,
                              shg_recording **out, shg_err *err)
{
    *out = NULL;
    rec_target t = {limits, out};
    return shg_file_parse(path, FILE_CAP, parse_cb, &t, err);
}

static void put_json_string(shg_dbuf *b, const char *s)
{
    /* Labels and channel names are [A-Za-z0-9_]: no escaping needed. */
    shg_dbuf_add(b, "\"", 1);
    shg_dbuf_puts(b, s);
    shg_dbuf_add(b, "\"", 1);
}

shg_status shg_recording_to_json(const shg_recording *r, int decimals, shg_dbuf *b)
{
    shg_dbuf_printf(b, "{\"format\":\"%s\",\n\"fps\":", SHG_RECORDING_FORMAT);
    shg_dbuf_printf(b, "%.17g", r->fps); /* exact: the model's rate must match */
    shg_dbuf_puts(b, ",\n\"channels\":[");
    for (int c = 0; c < SHG_NCHAN; c++) {
        if (c)
            shg_dbuf_add(b, ",", 1);
        put_json_string(b, shg_channel_name(c));
    }
    shg_dbuf_puts(b, "],\n\"labels\":[");
    for (int i = 0; i < r->nseg; i++) {
        shg_dbuf_puts(b, i ? ",\n{\"label\":" : "\n{\"label\":");
        put_json_string(b, r->seg[i].label);
        shg_dbuf_printf(b, ",\"start\":%d,\"end\":%d}", r->seg[i].start, r->seg[i].end);
    }
    shg_dbuf_puts(b, "],\n\"frames\":[");
    for (int t = 0; t < r->nframes; t++) {
        shg_dbuf_puts(b, t ? ",\n[" : "\n[");
        shg_dbuf_nums(b, r->frames + (size_t)t * SHG_NCHAN, SHG_NCHAN, decimals, ',');
        shg_dbuf_add(b, "]", 1);
    }
    shg_dbuf_puts(b, "]");
    if (r->meta_json) {
        shg_dbuf_puts(b, ",\n\"meta\":");
        shg_dbuf_puts(b, r->meta_json);
    }
    return shg_dbuf_puts(b, "}\n");
}

shg_status shg_recording_save(const shg_recording *r, const char *path, int decimals,
                              shg_err *err)
{
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 31);
    shg_status st = shg_recording_to_json(r, decimals, &b);
    if (st) {
        shg_dbuf_clear(&b);
        return shg_errf(err, st, "cannot format %s: %s", path, shg_strerror(st));
    }
    st = shg_file_write_atomic(path, b.data, b.len, err);
    shg_dbuf_clear(&b);
    return st;
}

shg_status shg_recording_to_csv(const shg_recording *r, int decimals, shg_dbuf *b)
{
    return shg_csv_write(r->frames, r->nframes, decimals, b);
}

shg_status shg_csv_write(const double *frames, int nframes, int decimals, shg_dbuf *b)
{
    for (int c = 0; c < SHG_NCHAN; c++) {
        if (c)
            shg_dbuf_add(b, ",", 1);
        shg_dbuf_puts(b, shg_channel_name(c));
    }
    shg_dbuf_add(b, "\n", 1);
    for (int t = 0; t < nframes; t++) {
        shg_dbuf_nums(b, frames + (size_t)t * SHG_NCHAN, SHG_NCHAN, decimals, ',');
        shg_dbuf_add(b, "\n", 1);
    }
    return b->status;
}

typedef struct {
    double fps;
    shg_recording **out;
} matrix_target;

static shg_status matrix_cb(const char *d, size_t n, void *out, shg_err *e)
{
    matrix_target *t = out;
    return shg_recording_parse_matrix(d, n, t->fps, t->out, e);
}

shg_status shg_recording_load_matrix(const char *path, double fps, shg_recording **out,
                                     shg_err *err)
{
    *out = NULL;
    matrix_target t = {fps, out};
    return shg_file_parse(path, FILE_CAP, matrix_cb, &t, err);
}

shg_status shg_recording_parse_matrix(const char *bytes, size_t len, double fps,
                                      shg_recording **out, shg_err *err)
{
    *out = NULL;
    if (memchr(bytes, '\0', len))
        return shg_errf(err, SHG_EPARSE, "a NUL byte in the text");
    char *text = malloc(len + 1);
    if (!text)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    memcpy(text, bytes, len);
    text[len] = '\0';
    shg_status st = SHG_OK;
    size_t cap = 16, T = 0; /* doubled as needed */
    double *x = malloc(cap * SHG_NCHAN * sizeof *x);
    shg_recording *r = NULL;
    if (!x) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto out;
    }
    char *line = text;
    int lineno = 0;
    while (line && *line) {
        char *nl = strchr(line, '\n');
        if (nl)
            *nl = '\0';
        lineno++;
        char *p = line;
        while (*p == ' ' || *p == '\t' || *p == '\r')
            p++;
        if (*p && *p != '#') {
            if (T == cap) {
                double *nx = realloc(x, cap * 2 * SHG_NCHAN * sizeof *x);
                if (!nx) {
                    st = shg_errf(err, SHG_ENOMEM, "out of memory");
                    goto out;
                }
                x = nx;
                cap *= 2;
            }
            for (int c = 0; c < SHG_NCHAN; c++) {
                char *end;
                errno = 0;
                double v = strtod(p, &end);
                if (end == p || errno == ERANGE || !isfinite(v)) {
                    err ? (void)(err->line = lineno) : (void)0;
                    st = shg_errf(err, SHG_EPARSE, "value %d is missing or not a number", c + 1);
                    goto out;
                }
                x[T * SHG_NCHAN + (size_t)c] = v;
                p = end;
            }
            while (*p == ' ' || *p == '\t' || *p == '\r')
                p++;
            if (*p) {
                err ? (void)(err->line = lineno) : (void)0;
                st = shg_errf(err, SHG_EPARSE, "more than %d values on the line", SHG_NCHAN);
                goto out;
            }
            T++;
        }
        line = nl ? nl + 1 : NULL;
    }
    if (T == 0) {
        st = shg_errf(err, SHG_EINVAL, "no frames");
        goto out;
    }
    st = shg_recording_new((int)T, 0, fps, &r);
    if (st) {
        shg_errf(err, st, "out of memory");
        goto out;
    }
    memcpy(r->frames, x, T * SHG_NCHAN * sizeof *x);
    *out = r;
out:
    free(x);
    free(text);
    return st;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

void shg_corpus_free(shg_corpus *c)
{
    if (!c)
        return;
    for (int i = 0; i < c->n; i++) {
        shg_recording_free(c->rec ? c->rec[i] : NULL);
        free(c->name ? c->name[i] : NULL);
    }
    free(c->rec);
    free(c->name);
    free(c);
}

shg_status shg_corpus_load(const char *dir, const shg_rec_limits *limits, shg_corpus **out,
                           shg_err *err)
{
    *out = NULL;
    DIR *d = opendir(dir);
    if (!d)
        return shg_errf(err, errno == ENOENT ? SHG_ENOTFOUND : SHG_EIO,
                        "cannot open corpus directory %s: %s", dir, strerror(errno));
    shg_status st = SHG_OK;
    shg_corpus *c = calloc(1, sizeof *c);
    int cap = 0;
    if (!c) {
        st = SHG_ENOMEM;
        goto out;
    }
    struct dirent *de;
    while ((de = readdir(d))) {
        size_t n = strlen(de->d_name);
        if (de->d_name[0] == '.' || n < 6 || strcmp(de->d_name + n - 5, ".json"))
            continue;
        if (c->n == cap) {
            cap = cap ? cap * 2 : 16;
            char **nn = realloc(c->name, (size_t)cap * sizeof *nn);
            if (!nn) {
                st = SHG_ENOMEM;
                goto out;
            }
            c->name = nn;
        }
        if (!(c->name[c->n] = strdup(de->d_name))) {
            st = SHG_ENOMEM;
            goto out;
        }
        c->n++;
    }
    if (c->n == 0) {
        st = shg_errf(err, SHG_ENOTFOUND, "corpus directory %s holds no *.json recordings", dir);
        goto out;
    }
    qsort(c->name, (size_t)c->n, sizeof *c->name, cmp_str);
    c->rec = calloc((size_t)c->n, sizeof *c->rec);
    if (!c->rec) {
        st = SHG_ENOMEM;
        goto out;
    }
    for (int i = 0; i < c->n; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, c->name[i]);
        st = shg_recording_load(path, limits, &c->rec[i], err);
        if (st)
            goto out;
        if (c->rec[i]->nseg == 0) {
            st = shg_errf(err, SHG_EINVAL, "%s: a corpus recording needs labels", path);
            goto out;
        }
    }
out:
    closedir(d);
    if (st == SHG_ENOMEM)
        shg_errf(err, st, "out of memory loading corpus %s", dir);
    if (st) {
        shg_corpus_free(c);
        return st;
    }
    *out = c;
    return SHG_OK;
}

long shg_resample_count(int n, double src_fps, double fps)
{
    return n < 1 ? 0 : (long)floor((n - 1) * fps / src_fps + 1e-6) + 1;
}

shg_status shg_recording_resample(const shg_recording *r, double fps, shg_recording **out)
{
    *out = NULL;
    if (!(fps >= SHG_FPS_MIN && fps <= SHG_FPS_MAX) || r->nframes < 1 || !(r->fps > 0))
        return SHG_EINVAL;
    long n = shg_resample_count(r->nframes, r->fps, fps);
    if (n > SHG_DEFAULT_MAX_FRAMES)
        return SHG_ELIMIT;
    shg_recording *o;
    shg_status st = shg_recording_new((int)n, 0, fps, &o);
    if (st)
        return st;
    for (long k = 0; k < n; k++) {
        double s = k * r->fps / fps;
        long i = (long)floor(s + 1e-6);
        double u = s - i;
        if (i >= r->nframes - 1)
            i = r->nframes - 1, u = 0;
        const double *a = r->frames + (size_t)i * SHG_NCHAN;
        double *d = o->frames + (size_t)k * SHG_NCHAN;
        for (int c = 0; c < SHG_NCHAN; c++)
            d[c] = u < 1e-6 ? a[c] : (1 - u) * a[c] + u * a[c + SHG_NCHAN];
    }
    *out = o;
    return SHG_OK;
}
