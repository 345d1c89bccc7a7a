/* shapes.c - finger states, shape tables, full contexts and the questions
 * generated from the states (shapes.h, docs/hand-shapes.md). */
#include "shapes.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fileio.h"

typedef struct {
    const char *name;
    char code;
    double a[9]; /* thumb: CMC, MCP, IP x (Z, X, Y); fingers: MCP, PIP, DIP x (Z, X, Y) */
    double sd;   /* per-instance flexion offset, degrees */
} state_def;

/* The thumb's states: placed with the hand's volumes (docs/hand-volume.md,
 * docs/hand-shapes.md): side and over and palm are the paper's; along lies
 * beside the index (1.0 mm clear of the extended, bent or folded index);
 * opposed stands in front of the palm, its tip 93 mm above it and clear
 * of every finger state; pinch touches the curved index's tip (0.4 mm). */
static const state_def thumb_states[] = {
    {"side", 'S', {-20, -5, 0, 0, 8, 0, 0, 5, 0}, 4},
    {"along", 'A', {5, 0, 0, 0, 8, 0, 0, 5, 0}, 4},
    {"over", 'O', {48, 39, 5, 6, 25, 6, 2, 30, 1}, 4},
    {"palm", 'P', {43, 8, 2, 12, -13, 2, 8, -2, 0}, 4},
    {"opposed", 'T', {35, 45, 0, 0, 20, 0, 0, 20, 0}, 4},
    {"pinch", 'K', {49, 10, 10, 0, 40, 0, 0, 57, 0}, 3},
};
/* The other fingers' states: MCP, PIP, DIP flexion (the MCP's Z comes from
 * the spread; folded ring and little fingers roll outward 2 and 4 deg). */
static const state_def finger_states[] = {
    {"ext", 'E', {0, 5, 0, 0, 6, 0, 0, 4, 0}, 4},
    {"bent", 'B', {0, 85, 0, 0, 8, 0, 0, 5, 0}, 4},
    {"hooked", 'H', {0, 5, 0, 0, 95, 0, 0, 65, 0}, 4},
    {"curved", 'C', {0, 50, 0, 0, 65, 0, 0, 45, 0}, 4},
    {"relaxed", 'R', {0, 22, 0, 0, 35, 0, 0, 18, 0}, 6},
    {"folded", 'F', {0, 82, 0, 0, 98, 0, 0, 62, 0}, 4},
};
static const state_def spread_states[] = {
    {"spread", 'S', {0}, 0},
    {"together", 'T', {0}, 0},
};
#define NTHUMB ((int)(sizeof thumb_states / sizeof thumb_states[0]))
#define NFINGER ((int)(sizeof finger_states / sizeof finger_states[0]))
#define NSPREAD ((int)(sizeof spread_states / sizeof spread_states[0]))
#define FOLDED 5

/* MCP abduction (index..little) by spread, for fingers not folded; folded
 * fingers converge as in the fist whatever the spread. */
static const double z_spread[4] = {-12, 0, 8, 18};
static const double z_together[4] = {-1, 0, 1, 2};
static const double z_folded[4] = {2, 0, -2, -4};

static const char *const slot_names[SHG_SHAPE_SLOTS] = {"thumb", "index", "middle",
                                                         "ring",  "little", "spread"};

static const state_def *slot_table(int slot, int *n)
{
    if (slot == SHG_THUMB) {
        *n = NTHUMB;
        return thumb_states;
    }
    if (slot > 0 && slot < SHG_NFINGERS) {
        *n = NFINGER;
        return finger_states;
    }
    if (slot == SHG_SHAPE_SPREAD) {
        *n = NSPREAD;
        return spread_states;
    }
    *n = 0;
    return NULL;
}

int shg_state_count(int slot)
{
    int n;
    slot_table(slot, &n);
    return n;
}

const char *shg_slot_name(int slot)
{
    return slot >= 0 && slot < SHG_SHAPE_SLOTS ? slot_names[slot] : NULL;
}

const char *shg_state_name(int slot, int state)
{
    int n;
    const state_def *t = slot_table(slot, &n);
    return state >= 0 && state < n ? t[state].name : NULL;
}

char shg_state_code(int slot, int state)
{
    int n;
    const state_def *t = slot_table(slot, &n);
    return state >= 0 && state < n ? t[state].code : '\0';
}

int shg_state_find(int slot, const char *name)
{
    int n;
    const state_def *t = slot_table(slot, &n);
    for (int i = 0; i < n; i++)
        if (!strcmp(t[i].name, name))
            return i;
    return -1;
}

int shg_state_of_code(int slot, char code)
{
    int n;
    const state_def *t = slot_table(slot, &n);
    for (int i = 0; i < n; i++)
        if (t[i].code == code)
            return i;
    return -1;
}

const double *shg_state_angles(int slot, int state, double *sd)
{
    int n;
    const state_def *t = slot_table(slot, &n);
    if (slot == SHG_SHAPE_SPREAD || state < 0 || state >= n)
        return NULL;
    if (sd)
        *sd = t[state].sd;
    return t[state].a;
}

void shg_shape_pose(const shg_shape *s, double pose[SHG_NCHAN])
{
    memset(pose, 0, SHG_NCHAN * sizeof *pose);
    int spread = shg_state_of_code(SHG_SHAPE_SPREAD, s->code[SHG_SHAPE_SPREAD]);
    for (int f = 0; f < SHG_NFINGERS; f++) {
        int st = shg_state_of_code(f, s->code[f]);
        const double *a = shg_state_angles(f, st < 0 ? 0 : st, NULL);
        memcpy(pose + 9 * f, a, 9 * sizeof *pose);
        if (f == SHG_THUMB)
            continue;
        if (st == FOLDED && f >= SHG_RING)
            for (int k = 0; k < 3; k++)
                pose[9 * f + 3 * k + SHG_AXIS_Y] = 2.0 * (f - 2);
        pose[9 * f + SHG_AXIS_Z] = s->has_abduction ? s->abduction[f - 1]
                                   : st == FOLDED   ? z_folded[f - 1]
                                   : spread == 1    ? z_together[f - 1]
                                                    : z_spread[f - 1];
    }
}

/* ---- tables ------------------------------------------------------------- */

void shg_shapes_free(shg_shapes *t)
{
    if (!t)
        return;
    free(t->v);
    free(t);
}

const shg_shape *shg_shapes_find(const shg_shapes *t, const char *name)
{
    if (!t)
        return NULL;
    for (int i = 0; i < t->n; i++)
        if (!strcmp(t->v[i].name, name))
            return &t->v[i];
    return NULL;
}

shg_status shg_shapes_put(shg_shapes *t, const shg_shape *s)
{
    for (int i = 0; i < t->n; i++)
        if (!strcmp(t->v[i].name, s->name)) {
            t->v[i] = *s;
            return SHG_OK;
        }
    if (t->n >= SHG_SHAPES_MAX)
        return SHG_ELIMIT;
    shg_shape *nv = realloc(t->v, (size_t)(t->n + 1) * sizeof *nv);
    if (!nv)
        return SHG_ENOMEM;
    t->v = nv;
    t->v[t->n++] = *s;
    return SHG_OK;
}

shg_status shg_shapes_copy(const shg_shapes *t, shg_shapes **out)
{
    *out = calloc(1, sizeof **out);
    if (!*out)
        return SHG_ENOMEM;
    if (!t || !t->n)
        return SHG_OK;
    (*out)->v = malloc((size_t)t->n * sizeof *t->v);
    if (!(*out)->v) {
        free(*out);
        *out = NULL;
        return SHG_ENOMEM;
    }
    memcpy((*out)->v, t->v, (size_t)t->n * sizeof *t->v);
    (*out)->n = t->n;
    return SHG_OK;
}

void shg_state_list(int slot, char *buf, size_t cap)
{
    size_t o = 0;
    buf[0] = '\0';
    for (int i = 0; i < shg_state_count(slot) && o < cap; i++)
        o += (size_t)snprintf(buf + o, cap - o, "%s%s", i ? ", " : "", shg_state_name(slot, i));
}

shg_status shg_shape_make(const char *name, const char *const states[SHG_SHAPE_SLOTS],
                          const double *abduction, shg_shape *out, shg_err *err)
{
    memset(out, 0, sizeof *out);
    if (!name || strlen(name) >= SHG_LABEL_MAX || !shg_label_valid(name))
        return shg_errf(err, SHG_EINVAL, "shape name '%.40s' is not 1..31 characters of [A-Za-z0-9_]",
                        name ? name : "");
    memcpy(out->name, name, strlen(name) + 1);
    for (int k = 0; k < SHG_SHAPE_SLOTS; k++) {
        int st = states[k] ? shg_state_find(k, states[k]) : -1;
        if (st < 0) {
            char l[128];
            shg_state_list(k, l, sizeof l);
            return shg_errf(err, SHG_EINVAL, "shape '%s': %s %s'%.40s'%s (one of %s)", name,
                            shg_slot_name(k), states[k] ? "state " : "", states[k] ? states[k] : "",
                            states[k] ? " is unknown" : "is missing", l);
        }
        out->code[k] = shg_state_code(k, st);
    }
    if (abduction) {
        for (int f = 0; f < 4; f++) {
            double lo, hi;
            shg_channel_limits(9 * (f + 1) + SHG_AXIS_Z, &lo, &hi);
            if (!isfinite(abduction[f]) || abduction[f] < lo || abduction[f] > hi)
                return shg_errf(err, SHG_EINVAL,
                                "shape '%s': the %s's abduction %g is outside %g..%g degrees",
                                name, shg_slot_name(f + 1), abduction[f], lo, hi);
            out->abduction[f] = abduction[f];
        }
        out->has_abduction = 1;
    }
    return SHG_OK;
}

static int parse_abduction(const char *s, double z[4])
{
    for (int f = 0; f < 4; f++) {
        char *e;
        errno = 0;
        z[f] = strtod(s, &e);
        if (e == s || errno)
            return -1;
        s = e;
        if (f < 3) {
            if (*s != ',')
                return -1;
            s++;
        }
    }
    return *s ? -1 : 0;
}

shg_status shg_shapes_parse(const char *text, size_t len, shg_shapes **out, shg_err *err)
{
    *out = NULL;
    shg_shapes *t = calloc(1, sizeof *t);
    if (!t)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    size_t pos = 0;
    int line = 0;
    shg_status st = SHG_OK;
    while (pos < len) {
        size_t e = pos;
        while (e < len && text[e] != '\n')
            e++;
        line++;
        char buf[512];
        size_t ll = e - pos;
        if (ll >= sizeof buf) {
            st = shg_errf(err, SHG_EINVAL, "line %d: longer than %zu bytes", line, sizeof buf - 1);
            break;
        }
        if (memchr(text + pos, '\0', ll)) {
            st = shg_errf(err, SHG_EINVAL, "line %d: a NUL byte (not a text file?)", line);
            break;
        }
        memcpy(buf, text + pos, ll);
        buf[ll] = '\0';
        pos = e + 1;
        char *hash = strchr(buf, '#');
        if (hash)
            *hash = '\0';
        char *f[9];
        int nf = 0;
        char *save = NULL;
        for (char *p = strtok_r(buf, " \t\r", &save); p; p = strtok_r(NULL, " \t\r", &save)) {
            if (nf == 8) {
                nf = 9;
                break;
            }
            f[nf++] = p;
        }
        if (nf == 0)
            continue;
        if (nf < 7 || nf > 8) {
            st = shg_errf(err, SHG_EINVAL,
                          "line %d: a shape is NAME THUMB INDEX MIDDLE RING LITTLE SPREAD "
                          "[Z,Z,Z,Z], %d fields given",
                          line, nf);
            break;
        }
        double z[4];
        if (nf == 8 && parse_abduction(f[7], z)) {
            st = shg_errf(err, SHG_EINVAL,
                          "line %d: the abduction '%.40s' is not four numbers (degrees) "
                          "separated by commas, e.g. -10,8,0,2",
                          line, f[7]);
            break;
        }
        shg_shape s;
        shg_err e2 = {0};
        if ((st = shg_shape_make(f[0], (const char *const *)f + 1, nf == 8 ? z : NULL, &s, &e2))) {
            shg_errf(err, st, "line %d: %s", line, e2.msg);
            break;
        }
        if (shg_shapes_find(t, s.name)) {
            st = shg_errf(err, SHG_EINVAL, "line %d: shape '%s' is defined twice", line, s.name);
            break;
        }
        if ((st = shg_shapes_put(t, &s))) {
            shg_errf(err, st, "line %d: more than %d shapes", line, SHG_SHAPES_MAX);
            break;
        }
    }
    if (!st && t->n == 0)
        st = shg_errf(err, SHG_EINVAL, "no shapes in the table");
    if (st) {
        shg_shapes_free(t);
        return st;
    }
    *out = t;
    return SHG_OK;
}

extern const unsigned char shg_shapes_builtin_text[];
extern const size_t shg_shapes_builtin_len;

shg_status shg_shapes_builtin(shg_shapes **out, shg_err *err)
{
    return shg_shapes_parse((const char *)shg_shapes_builtin_text, shg_shapes_builtin_len, out,
                            err);
}

static shg_status parse_cb(const char *d, size_t n, void *out, shg_err *e)
{
    return shg_shapes_parse(d, n, out, e);
}

shg_status shg_shapes_load(const char *path, shg_shapes **out, shg_err *err)
{
    *out = NULL;
    return shg_file_parse(path, SHG_SHAPES_FILE_MAX, parse_cb, out, err);
}

shg_status shg_shapes_write(const shg_shapes *t, shg_dbuf *b)
{
    for (int i = 0; t && i < t->n; i++) {
        const shg_shape *s = &t->v[i];
        shg_dbuf_printf(b, "%s", s->name);
        for (int k = 0; k < SHG_SHAPE_SLOTS; k++) {
            const char *n = shg_state_name(k, shg_state_of_code(k, s->code[k]));
            shg_dbuf_printf(b, " %s", n ? n : "?");
        }
        if (s->has_abduction)
            shg_dbuf_printf(b, " %.17g,%.17g,%.17g,%.17g", s->abduction[0], s->abduction[1],
                            s->abduction[2], s->abduction[3]);
        shg_dbuf_puts(b, "\n");
    }
    return b->status;
}

/* ---- contexts and questions ---------------------------------------------- */

void shg_shape_context(const shg_shape *prev, const shg_shape *cur, const shg_shape *next,
                       char out[SHG_CONTEXT_MAX])
{
    if (!prev)
        prev = cur;
    if (!next)
        next = cur;
    snprintf(out, SHG_CONTEXT_MAX, "%s-%s+%s/L:%s/C:%s/R:%s", prev->name, cur->name, next->name,
             prev->code, cur->code, next->code);
}

/* Groups of a finger's states that share a feature, asked before the
 * states one by one: on a tie the tree takes the first question, so a
 * state the training never showed follows the states it resembles. */
typedef struct {
    const char *name;
    const char *codes;
} group;

static const group thumb_groups[] = {
    {"Extended", "SA"},      /* out of the palm's way */
    {"Across", "OP"},        /* lying over the fingers or the palm */
    {"Front", "TK"},         /* in front of the palm, towards the fingertips */
};
static const group finger_groups[] = {
    {"Straight", "E"},       /* (ext alone, under a feature's name) */
    {"Mcp_Flexed", "BCF"},   /* the knuckle bent */
    {"Pip_Flexed", "HCRF"},  /* the middle joint bent */
    {"Curled", "HF"},        /* the tip towards the palm */
    {"Partial", "CR"},       /* round: every joint part-way */
};

typedef struct {
    shg_qset *q;
    shg_status st;
} qbuild;

/* Add the question "POS-Slot_name" with patterns pat[0..np). */
static void add_pats(qbuild *b, char pos, int slot, const char *name, char pat[][32], int np)
{
    if (b->st)
        return;
    if (b->q->n >= SHG_QS_MAX_QUESTIONS) {
        b->st = SHG_ELIMIT;
        return;
    }
    shg_question *nq = realloc(b->q->q, (size_t)(b->q->n + 1) * sizeof *nq);
    if (!nq) {
        b->st = SHG_ENOMEM;
        return;
    }
    b->q->q = nq;
    shg_question *q = &b->q->q[b->q->n];
    memset(q, 0, sizeof *q);
    const char *sn = shg_slot_name(slot);
    snprintf(q->name, sizeof q->name, "%c-%c%s_%s", pos, sn[0] - 'a' + 'A', sn + 1, name);
    q->pat = calloc((size_t)np, sizeof *q->pat);
    if (!q->pat) {
        b->st = SHG_ENOMEM;
        return;
    }
    b->q->n++;
    for (int i = 0; i < np; i++) {
        if (!(q->pat[i] = strdup(pat[i]))) {
            b->st = SHG_ENOMEM;
            return;
        }
        q->npat++;
    }
}

/* The pattern "slot has code c at position pos" of a full context. */
static void pattern(char out[32], char pos, int slot, char c)
{
    snprintf(out, 32, "*/%c:%.*s%c*", pos, slot, "??????", c);
}

/* Add the question "POS-Slot_name" matching slot's codes at position pos. */
static void add_q(qbuild *b, char pos, int slot, const char *name, const char *codes)
{
    char pat[8][32];
    int np = 0;
    for (; codes[np] && np < 8; np++)
        pattern(pat[np], pos, slot, codes[np]);
    add_pats(b, pos, slot, name, pat, np);
}

/* "Is a neighbouring finger extended?": either neighbour's coupling pulls a
 * finger out of its state, whichever neighbour it is. */
static void add_neighbours(qbuild *b, int f)
{
    char pat[2][32];
    int np = 0;
    for (int nb = f - 1; nb <= f + 1; nb += 2)
        if (nb >= SHG_INDEX && nb < SHG_NFINGERS)
            pattern(pat[np++], 'C', nb, 'E');
    add_pats(b, 'C', f, "Neighbour_Ext", pat, np);
}

/* The states of slot at pos: its feature groups, then each state. */
static void add_slot(qbuild *b, char pos, int slot)
{
    if (slot == SHG_THUMB)
        for (size_t g = 0; g < sizeof thumb_groups / sizeof *thumb_groups; g++)
            add_q(b, pos, slot, thumb_groups[g].name, thumb_groups[g].codes);
    else if (slot < SHG_NFINGERS)
        for (size_t g = 0; g < sizeof finger_groups / sizeof *finger_groups; g++)
            add_q(b, pos, slot, finger_groups[g].name, finger_groups[g].codes);
    int n = shg_state_count(slot);
    for (int i = 0; i < n; i++) {
        char c[2] = {shg_state_code(slot, i), '\0'};
        const char *nm = shg_state_name(slot, i);
        char name[32];
        snprintf(name, sizeof name, "%c%s", nm[0] - 'a' + 'A', nm + 1);
        /* spread has two states: one question says both */
        if (slot == SHG_SHAPE_SPREAD && i > 0)
            break;
        add_q(b, pos, slot, name, c);
    }
}

shg_status shg_shapes_questions(int stream, shg_qset **out, shg_err *err)
{
    *out = NULL;
    if (stream < 0 || stream > SHG_NFINGERS)
        return shg_errf(err, SHG_EINVAL, "no stream %d", stream);
    qbuild b = {calloc(1, sizeof(shg_qset)), SHG_OK};
    if (!b.q)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    static const char pos[3] = {'C', 'L', 'R'};
    if (stream < SHG_NFINGERS) {
        /* the finger itself where it is, was and goes; its neighbours
         * among index..little now (flexion coupling); the spread.  Nothing
         * of fingers further away, nor of the thumb for the index and the
         * index for the thumb: in a protocol of ten shapes a finger's state
         * goes with its neighbour's (the thumb along only where the index
         * is bent or relaxed), and a tree asking the neighbour learns that
         * (an independent simulator's thumbs_up got a bent index, 33 deg
         * off; a pinching thumb made a curved little finger) */
        for (int p = 0; p < 3; p++)
            add_slot(&b, pos[p], stream);
        if (stream != SHG_THUMB)
            add_neighbours(&b, stream);
        for (int nb = stream - 1; nb <= stream + 1; nb += 2)
            if (nb >= SHG_INDEX && nb < SHG_NFINGERS && stream != SHG_THUMB)
                add_slot(&b, 'C', nb);
        add_slot(&b, 'C', SHG_SHAPE_SPREAD);
    } else {
        for (int p = 0; p < 3; p++)
            for (int s = 0; s < SHG_SHAPE_SLOTS; s++)
                add_slot(&b, pos[p], s);
    }
    if (b.st) {
        shg_qset_free(b.q);
        return shg_errf(err, b.st, "cannot build the questions: %s", shg_strerror(b.st));
    }
    *out = b.q;
    return SHG_OK;
}
