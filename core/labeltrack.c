/* labeltrack.c - Audacity, HTK and ELAN label tracks (see labeltrack.h). */
#include "labeltrack.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "digest.h"
#include "fileio.h"

#define MAX_SPANS 100000

static int ends_with(const char *s, const char *suf)
{
    size_t n = strlen(s), m = strlen(suf);
    return n >= m && !strcmp(s + n - m, suf);
}

shg_lt_format shg_labeltrack_guess(const char *name, const char *text, size_t len)
{
    if (name && ends_with(name, ".eaf"))
        return SHG_LT_ELAN;
    if (name && ends_with(name, ".lab"))
        return SHG_LT_HTK;
    if (name && ends_with(name, ".txt"))
        return SHG_LT_AUDACITY;
    size_t i = 0;
    while (i < len && isspace((unsigned char)text[i]))
        i++;
    if (i < len && text[i] == '<')
        return SHG_LT_ELAN;
    /* HTK: the first line's two times are integers (no '.') */
    size_t e = i;
    while (e < len && text[e] != '\n')
        e++;
    return memchr(text + i, '.', e - i) ? SHG_LT_AUDACITY : SHG_LT_HTK;
}

int shg_labeltrack_format_named(const char *s, shg_lt_format *f)
{
    if (!strcmp(s, "audacity"))
        *f = SHG_LT_AUDACITY;
    else if (!strcmp(s, "htk") || !strcmp(s, "lab"))
        *f = SHG_LT_HTK;
    else if (!strcmp(s, "elan") || !strcmp(s, "eaf"))
        *f = SHG_LT_ELAN;
    else
        return 0;
    return 1;
}

typedef struct {
    shg_label_span *v;
    int n, cap;
} spans;

static shg_status push(spans *s, double a, double b, const char *label, int line, shg_err *err)
{
    if (s->n >= MAX_SPANS)
        return shg_errf_line(err, line, SHG_ELIMIT, "more than 100000 labels");
    if (!shg_label_valid(label))
        return shg_errf_line(err, line, SHG_EINVAL,
                             "label '%s' is not 1 to 31 characters of A-Z a-z 0-9 _", label);
    if (!(isfinite(a) && isfinite(b)) || a < 0)
        return shg_errf_line(err, line, SHG_EINVAL, "times must be finite and not negative");
    if (!(b > a))
        return shg_errf_line(err, line, SHG_EINVAL,
                             "the span of '%s' ends where it starts or before (a point label?)",
                             label);
    if (s->n == s->cap) {
        int cap = s->cap ? 2 * s->cap : 64;
        shg_label_span *v = realloc(s->v, (size_t)cap * sizeof *v);
        if (!v)
            return shg_errf(err, SHG_ENOMEM, "out of memory");
        s->v = v;
        s->cap = cap;
    }
    shg_label_span *p = &s->v[s->n++];
    p->start = a;
    p->end = b;
    p->line = line;
    snprintf(p->label, sizeof p->label, "%s", label);
    return SHG_OK;
}

static int parse_num(const char *s, double *v)
{
    char *e;
    errno = 0;
    *v = strtod(s, &e);
    return e != s && !*e && !errno && isfinite(*v);
}

static int parse_int100ns(const char *s, double *v)
{
    char *e;
    errno = 0;
    long long x = strtoll(s, &e, 10);
    if (e == s || *e || errno || x < 0)
        return 0;
    *v = (double)x * 1e-7;
    return 1;
}

/* Audacity and HTK: one span a line */
static shg_status parse_lines(const char *text, size_t len, int htk, spans *s, shg_err *err)
{
    shg_lines it;
    shg_lines_init(&it, text, len);
    char buf[1024];
    int got;
    while ((got = shg_lines_next(&it, buf, sizeof buf))) {
        int line = it.line;
        if (got < 0)
            return shg_errf_line(err, line, SHG_EPARSE, "%s",
                                 got == -1 ? "longer than 1023 characters" : "a NUL byte");
        size_t n = strlen(buf);
        if (!htk && buf[0] == '\\')
            continue; /* Audacity's spectral selection line */
        char a[64], b[64], label[64], rest[8];
        const char *fmt = htk ? "%63s %63s %63s %7s" : "%63[^\t]\t%63[^\t]\t%63[^\t]%7s";
        int k = sscanf(buf, fmt, a, b, label, rest);
        int blank = 1;
        for (size_t i = 0; i < n; i++)
            blank &= isspace((unsigned char)buf[i]) != 0;
        if (blank)
            continue;
        if (k < 3)
            return shg_errf_line(err, line, SHG_EPARSE, "%s",
                                 htk ? "expected 'START END LABEL' (times in 100 ns units)"
                                     : "expected 'START<TAB>END<TAB>LABEL' (seconds)");
        double t0, t1;
        int ok = htk ? parse_int100ns(a, &t0) && parse_int100ns(b, &t1)
                     : parse_num(a, &t0) && parse_num(b, &t1);
        if (!ok)
            return shg_errf_line(err, line, SHG_EPARSE, "times '%s' and '%s' must be %s", a, b,
                                 htk ? "whole numbers of 100 ns" : "numbers of seconds");
        /* Audacity: the label is the rest of the line, spaces and all */
        char *lab = label;
        while (isspace((unsigned char)*lab))
            lab++;
        size_t L = strlen(lab);
        while (L && isspace((unsigned char)lab[L - 1]))
            lab[--L] = '\0';
        shg_status st = push(s, t0, t1, lab, line, err);
        if (st)
            return st;
    }
    return SHG_OK;
}

/* ---- ELAN ----------------------------------------------------------------- */

typedef struct {
    char id[64];
    double ms;
    int has;
} slot;

/* The slots by id: open addressing over a power-of-two table of slot
 * indices (-1 empty), FNV-1a of the id; at most half full.  A repeated id
 * keeps its first slot, as the sorted search before found one of them. */
typedef struct {
    int *at;
    unsigned mask;
} slot_index;

static unsigned id_hash(const char *id)
{
    return (unsigned)shg_fnv1a64(SHG_FNV1A64_INIT, id, strlen(id));
}

static int index_slots(const slot *slots, int ns, slot_index *ix)
{
    unsigned cap = 16;
    while (cap < 2u * (unsigned)ns)
        cap *= 2;
    ix->at = malloc(cap * sizeof *ix->at);
    if (!ix->at)
        return 0;
    ix->mask = cap - 1;
    for (unsigned i = 0; i < cap; i++)
        ix->at[i] = -1;
    for (int k = 0; k < ns; k++) {
        unsigned h = id_hash(slots[k].id) & ix->mask;
        while (ix->at[h] >= 0 && strcmp(slots[ix->at[h]].id, slots[k].id))
            h = (h + 1) & ix->mask;
        if (ix->at[h] < 0)
            ix->at[h] = k;
    }
    return 1;
}

/* the time slot called id, or NULL */
static const slot *find_slot(const slot *slots, const slot_index *ix, const char *id)
{
    for (unsigned h = id_hash(id) & ix->mask; ix->at[h] >= 0; h = (h + 1) & ix->mask)
        if (!strcmp(slots[ix->at[h]].id, id))
            return &slots[ix->at[h]];
    return NULL;
}

/* the line of p; p only moves forward, so the count goes on from the
 * last call (linear in the file, not quadratic) */
typedef struct {
    const char *at;
    int line;
} line_cursor;

static int line_of(line_cursor *lc, const char *p)
{
    for (; lc->at < p; lc->at++)
        lc->line += *lc->at == '\n';
    return lc->line;
}

/* the value of attribute name in the tag [p, gt) into out */
static int attr(const char *p, const char *gt, const char *name, char *out, size_t cap)
{
    size_t nl = strlen(name);
    for (const char *q = p; q + nl + 2 < gt; q++) {
        if (strncmp(q, name, nl) || (q > p && !isspace((unsigned char)q[-1])))
            continue;
        const char *v = q + nl;
        while (v < gt && isspace((unsigned char)*v))
            v++;
        if (v >= gt || *v != '=')
            continue;
        v++;
        while (v < gt && isspace((unsigned char)*v))
            v++;
        if (v >= gt || (*v != '"' && *v != '\''))
            return 0;
        char quote = *v++;
        const char *e = memchr(v, quote, (size_t)(gt - v));
        if (!e || (size_t)(e - v) >= cap)
            return 0;
        memcpy(out, v, (size_t)(e - v));
        out[e - v] = '\0';
        return 1;
    }
    return 0;
}

/* does [p, end) start with lit? (the text is not NUL-terminated) */
static int starts(const char *p, const char *end, const char *lit)
{
    size_t n = strlen(lit);
    return (size_t)(end - p) >= n && !memcmp(p, lit, n);
}

/* Past the comment that starts at p ("<!--"), or NULL when it is not closed. */
static const char *comment_end(const char *p, const char *end)
{
    for (const char *q = p + 4; q < end; q++)
        if (starts(q, end, "-->"))
            return q + 3;
    return NULL;
}

static int tag_is(const char *p, const char *gt, const char *name)
{
    size_t n = strlen(name);
    return (size_t)(gt - p) >= n + 1 && !strncmp(p + 1, name, n) &&
           (p[n + 1] == '>' || p[n + 1] == '/' || isspace((unsigned char)p[n + 1]));
}

/* Every TIME_SLOT of the document (wherever it stands; ELAN writes them
 * in TIME_ORDER, before the tiers), collected once and then looked up by
 * id in a hash table: a file that interleaves slots and annotations cost a
 * sort per annotation before (16 000 annotations: 3.8 s).  Comments are skipped; a tag or comment
 * left open ends the pass (parse_elan reports it). */
static shg_status collect_slots(const char *text, size_t len, slot **out, int *nout, shg_err *err)
{
    const char *end = text + len;
    slot *slots = NULL;
    int ns = 0, cap = 0;
    shg_status st = SHG_OK;
    line_cursor lc = {text, 1};
    for (const char *p = memchr(text, '<', len); p && !st;
         p = p < end ? memchr(p, '<', (size_t)(end - p)) : NULL) {
        if (starts(p, end, "<!--")) {
            if (!(p = comment_end(p, end)))
                break;
            continue;
        }
        const char *gt = memchr(p, '>', (size_t)(end - p));
        if (!gt)
            break;
        if (tag_is(p, gt, "TIME_SLOT")) {
            slot t = {"", 0, 0};
            char v[64];
            if (!attr(p, gt, "TIME_SLOT_ID", t.id, sizeof t.id)) {
                st = shg_errf_line(err, line_of(&lc, p), SHG_EPARSE,
                                   "a TIME_SLOT without TIME_SLOT_ID");
                break;
            }
            if (attr(p, gt, "TIME_VALUE", v, sizeof v)) {
                if (!parse_num(v, &t.ms)) {
                    st = shg_errf_line(err, line_of(&lc, p), SHG_EPARSE,
                                       "TIME_VALUE '%s' is not a number", v);
                    break;
                }
                t.has = 1;
            }
            if (ns == cap) {
                cap = cap ? 2 * cap : 64;
                slot *n2 = cap <= 2 * MAX_SPANS ? realloc(slots, (size_t)cap * sizeof *n2) : NULL;
                if (!n2) {
                    st = shg_errf_line(err, line_of(&lc, p), SHG_ELIMIT, "too many time slots");
                    break;
                }
                slots = n2;
            }
            slots[ns++] = t;
        }
        p = gt + 1;
    }
    if (st) {
        free(slots);
        return st;
    }
    *out = slots;
    *nout = ns;
    return SHG_OK;
}

static shg_status parse_elan(const char *text, size_t len, const char *want_tier, spans *s,
                             shg_err *err)
{
    const char *end = text + len;
    if (memchr(text, '\0', len))
        return shg_errf(err, SHG_EPARSE, "a NUL byte in the ELAN file");
    slot *slots = NULL;
    int ns = 0;
    shg_status cst = collect_slots(text, len, &slots, &ns, err);
    if (cst)
        return cst;
    slot_index ix;
    if (!index_slots(slots, ns, &ix)) {
        free(slots);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    char tiers[600] = "";
    int ntiers_aligned = 0, in_tier = 0, tier_has = 0, chosen_seen = 0;
    char tier[128] = "", ref1[64] = "", ref2[64] = "";
    int ann_line = 0, in_value = 0;
    const char *value_start = NULL;
    double units = 1e-3; /* milliseconds */
    shg_status st = SHG_OK;
    spans mine = {NULL, 0, 0};
    line_cursor lc = {text, 1};
    for (const char *p = memchr(text, '<', len); p && !st;
         p = p < end ? memchr(p, '<', (size_t)(end - p)) : NULL) {
        if (starts(p, end, "<!--")) {
            const char *e = comment_end(p, end);
            if (!e) {
                st = shg_errf_line(err, line_of(&lc, p), SHG_EPARSE, "unterminated comment");
                break;
            }
            p = e;
            continue;
        }
        const char *gt = memchr(p, '>', (size_t)(end - p));
        if (!gt) {
            st = shg_errf_line(err, line_of(&lc, p), SHG_EPARSE, "unterminated tag");
            break;
        }
        if (tag_is(p, gt, "HEADER")) {
            char u[32];
            if (attr(p, gt, "TIME_UNITS", u, sizeof u) && strcmp(u, "milliseconds")) {
                st = shg_errf_line(err, line_of(&lc, p), SHG_EINVAL,
                                   "TIME_UNITS '%s' (only milliseconds, ELAN's own)", u);
                break;
            }
        } else if (tag_is(p, gt, "TIME_SLOT")) {
            /* collected before (collect_slots) */
        } else if (tag_is(p, gt, "TIER")) {
            if (!attr(p, gt, "TIER_ID", tier, sizeof tier)) {
                st = shg_errf_line(err, line_of(&lc, p), SHG_EPARSE, "a TIER without TIER_ID");
                break;
            }
            in_tier = gt[-1] != '/';
            tier_has = 0;
            mine.n = 0;
        } else if (starts(p, end, "</TIER")) {
            if (tier_has) {
                ntiers_aligned++;
                size_t L = strlen(tiers);
                snprintf(tiers + L, sizeof tiers - L, "%s'%s'", L ? ", " : "", tier);
                int take = want_tier ? !strcmp(tier, want_tier) : 1;
                if (take) {
                    chosen_seen++;
                    if (!want_tier && chosen_seen > 1) {
                        s->n = 0;
                    } else {
                        for (int k = 0; k < mine.n && !st; k++)
                            st = push(s, mine.v[k].start, mine.v[k].end, mine.v[k].label,
                                      mine.v[k].line, err);
                    }
                }
            }
            in_tier = 0;
        } else if (tag_is(p, gt, "ALIGNABLE_ANNOTATION") && in_tier) {
            ann_line = line_of(&lc, p);
            if (!attr(p, gt, "TIME_SLOT_REF1", ref1, sizeof ref1) ||
                !attr(p, gt, "TIME_SLOT_REF2", ref2, sizeof ref2)) {
                st = shg_errf_line(err, ann_line, SHG_EPARSE,
                                   "an ALIGNABLE_ANNOTATION without TIME_SLOT_REF1/2");
                break;
            }
        } else if (tag_is(p, gt, "REF_ANNOTATION") && in_tier &&
                   (!want_tier || !strcmp(tier, want_tier))) {
            if (want_tier) {
                st = shg_errf_line(err, line_of(&lc, p), SHG_EINVAL,
                                   "tier '%s' is a reference tier (no times of its own); choose a "
                                   "time-aligned tier",
                                   tier);
                break;
            }
        } else if (tag_is(p, gt, "ANNOTATION_VALUE") && ann_line) {
            in_value = gt[-1] != '/';
            value_start = gt + 1;
            if (!in_value)
                st = shg_errf_line(err, ann_line, SHG_EINVAL, "an annotation without a value");
        } else if (starts(p, end, "</ANNOTATION_VALUE") && in_value) {
            in_value = 0;
            char lab[64];
            size_t n = (size_t)(p - value_start);
            const char *v = value_start;
            while (n && isspace((unsigned char)*v))
                v++, n--;
            while (n && isspace((unsigned char)v[n - 1]))
                n--;
            if (n >= sizeof lab)
                n = sizeof lab - 1;
            memcpy(lab, v, n);
            lab[n] = '\0';
            double t[2] = {0, 0};
            const char *refs[2] = {ref1, ref2};
            for (int k = 0; k < 2 && !st; k++) {
                const slot *found = find_slot(slots, &ix, refs[k]);
                if (!found)
                    st = shg_errf_line(err, ann_line, SHG_EINVAL,
                                       "time slot '%s' is not in TIME_ORDER", refs[k]);
                else if (!found->has)
                    st = shg_errf_line(err, ann_line, SHG_EINVAL,
                                       "time slot '%s' has no TIME_VALUE (an unaligned annotation)",
                                       refs[k]);
                else
                    t[k] = found->ms * units;
            }
            if (!st)
                st = push(&mine, t[0], t[1], lab, ann_line, err);
            tier_has = 1;
            ann_line = 0;
        }
        p = gt + 1;
    }
    free(ix.at);
    free(slots);
    free(mine.v);
    if (st)
        return st;
    if (want_tier && !chosen_seen)
        return shg_errf(err, SHG_ENOTFOUND, "no time-aligned tier '%s' (the file has: %s)",
                        want_tier, ntiers_aligned ? tiers : "none");
    if (!want_tier && chosen_seen > 1)
        return shg_errf(err, SHG_EINVAL,
                        "the file has %d time-aligned tiers (%s); choose one "
                        "by name",
                        chosen_seen, tiers);
    if (!chosen_seen)
        return shg_errf(err, SHG_EINVAL, "the file has no time-aligned annotations");
    return SHG_OK;
}

shg_status shg_labeltrack_parse(const char *text, size_t len, shg_lt_format f, const char *tier,
                                shg_label_span **out, int *n, shg_err *err)
{
    *out = NULL;
    *n = 0;
    spans s = {NULL, 0, 0};
    shg_status st = f == SHG_LT_ELAN ? parse_elan(text, len, tier, &s, err)
                                     : parse_lines(text, len, f == SHG_LT_HTK, &s, err);
    if (!st && s.n == 0)
        st = shg_errf(err, SHG_EINVAL, "the label file has no labels");
    if (st) {
        free(s.v);
        return st;
    }
    *out = s.v;
    *n = s.n;
    return SHG_OK;
}

shg_status shg_labeltrack_apply(const shg_label_span *s, int n, shg_recording *r, shg_err *err)
{
    double fps = r->fps, half = 0.5 / fps;
    if (n < 1)
        return shg_errf(err, SHG_EINVAL, "no labels");
    if (s[0].start > half)
        return shg_errf_line(err, s[0].line, SHG_EINVAL,
                             "the first label starts at %.3f s; labels must cover the motion "
                             "from 0",
                             s[0].start);
    for (int k = 1; k < n; k++) {
        if (s[k].start > s[k - 1].end + half)
            return shg_errf_line(err, s[k].line, SHG_EINVAL,
                                 "a gap: the previous label ends at %.3f s, this one starts at "
                                 "%.3f s",
                                 s[k - 1].end, s[k].start);
        if (s[k].start < s[k - 1].end - half)
            return shg_errf_line(err, s[k].line, SHG_EINVAL,
                                 "an overlap: the previous label ends at %.3f s, this one starts "
                                 "at %.3f s",
                                 s[k - 1].end, s[k].start);
    }
    double motion = r->nframes / fps;
    if (fabs(s[n - 1].end - motion) > 1.0 / fps + 1e-9)
        return shg_errf_line(err, s[n - 1].line, SHG_EINVAL,
                             "the labels end at %.3f s but the motion lasts %.3f s (%d frames at "
                             "%g fps)",
                             s[n - 1].end, motion, r->nframes, fps);
    shg_segment *seg = calloc((size_t)n, sizeof *seg);
    if (!seg)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    int prev = 0;
    for (int k = 0; k < n; k++) {
        int e = k == n - 1 ? r->nframes : (int)llround(s[k].end * fps);
        if (e > r->nframes)
            e = r->nframes;
        if (e <= prev) {
            free(seg);
            return shg_errf_line(err, s[k].line, SHG_EINVAL,
                                 "label '%s' is shorter than one frame at these times", s[k].label);
        }
        memcpy(seg[k].label, s[k].label, SHG_LABEL_MAX);
        seg[k].start = prev;
        seg[k].end = e;
        prev = e;
    }
    free(r->seg);
    r->seg = seg;
    r->nseg = n;
    return SHG_OK;
}
