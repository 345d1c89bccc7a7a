/* model.c - model lookup, description, and the versioned binary file
 * format.  long-file: the writer and the validating reader of the
 * format mirror each other and change together. */
#include "model_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "digest.h"
#include "fileio.h"

#define MAGIC "SHGMODEL"
#define HEADER_BYTES 32
#define FILE_CAP ((size_t)1 << 30)

enum { SEC_META = 0x4154454d, SEC_WIND = 0x444e4957, SEC_LABL = 0x4c42414c,
       SEC_QSET = 0x54455351, SEC_TREE = 0x45455254, SEC_GVAR = 0x52415647,
       SEC_RATE = 0x45544152, SEC_DTOT = 0x544f5444, SEC_SHAP = 0x50414853 };
/* "META" "WIND" "LABL" "QSET" "TREE" "GVAR" "RATE" "DTOT" "SHAP", little-endian */

/* ---- lookup ------------------------------------------------------------ */

void shg_model_free(shg_model *m)
{
    if (!m)
        return;
    free(m->meta_json);
    free(m->seen);
    free(m->known);
    free(m->known_text);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(m->qs[s]);
    for (int s = 0; s < SHG_NSTREAM; s++)
        for (int i = 0; i < SHG_NSTATE; i++) {
            shg_tree_free(m->tree[s][i]);
            free(m->mean[s][i]);
            free(m->var[s][i]);
        }
    shg_tree_free(m->dtree);
    free(m->dmean);
    free(m->dvar);
    free(m->dtot);
    shg_shapes_free(m->shapes);
    free(m);
}

const char *shg_model_version(const shg_model *m)
{
    return m->version;
}
const char *shg_model_meta(const shg_model *m)
{
    return m->meta_json ? m->meta_json : "{}";
}
const shg_windows *shg_model_windows(const shg_model *m)
{
    return &m->win;
}
double shg_model_fps(const shg_model *m)
{
    return m->fps;
}
int shg_model_nlabels(const shg_model *m)
{
    return m->nknown;
}

const char *shg_model_label(const shg_model *m, int i)
{
    return i >= 0 && i < m->nknown ? m->known[i] : NULL;
}

const char *shg_model_labels_text(const shg_model *m)
{
    return m->known_text ? m->known_text : "";
}

int shg_model_label_trained(const shg_model *m, const char *label)
{
    for (int i = 0; i < m->nseen; i++)
        if (!strcmp(m->seen[i], label))
            return 1;
    return 0;
}

int shg_model_label_known(const shg_model *m, const char *label)
{
    for (int i = 0; i < m->nknown; i++)
        if (!strcmp(m->known[i], label))
            return 1;
    return 0;
}

const shg_shapes *shg_model_shapes(const shg_model *m)
{
    return m->shapes;
}

const shg_shape *shg_model_shape(const shg_model *m, const shg_shapes *extra, const char *label)
{
    if (!m->shapes)
        return NULL;
    const shg_shape *s = shg_shapes_find(extra, label);
    return s ? s : shg_shapes_find(m->shapes, label);
}

shg_status shg_model_context(const shg_model *m, const shg_shapes *extra, const char *prev,
                             const char *cur, const char *next, char out[SHG_CONTEXT_MAX])
{
    if (!m->shapes) {
        shg_context_make(prev, cur, next, out);
        return SHG_OK;
    }
    const shg_shape *sh[3] = {NULL, NULL, NULL};
    const char *lab[3] = {prev, cur, next};
    for (int k = 0; k < 3; k++) {
        if (!lab[k])
            continue;
        if (!(sh[k] = shg_model_shape(m, extra, lab[k])))
            return SHG_ENOTFOUND;
    }
    shg_shape_context(sh[0], sh[1], sh[2], out);
    return SHG_OK;
}

int shg_model_state_seen(const shg_model *m, int slot, char code)
{
    if (!m->shapes)
        return 1;
    for (int i = 0; i < m->nseen; i++) {
        const shg_shape *s = shg_shapes_find(m->shapes, m->seen[i]);
        if (s && s->code[slot] == code)
            return 1;
    }
    return 0;
}

shg_status shg_model_check_distinct(const shg_model *m, shg_err *err)
{
    /* every pair of trained labels (of different states) must reach a
     * different pdf of the hold (the state a label spends the most frames
     * in) in at least one finger's tree */
    for (int a = 0; a < m->nseen; a++)
        for (int b = a + 1; b < m->nseen; b++) {
            if (m->shapes) {
                const shg_shape *x = shg_shapes_find(m->shapes, m->seen[a]),
                                *y = shg_shapes_find(m->shapes, m->seen[b]);
                if (x && y && !strcmp(x->code, y->code))
                    continue; /* aliases: the same states */
            }
            char ca[SHG_CONTEXT_MAX], cb[SHG_CONTEXT_MAX];
            if (shg_model_context(m, NULL, m->seen[a], m->seen[a], m->seen[a], ca) ||
                shg_model_context(m, NULL, m->seen[b], m->seen[b], m->seen[b], cb))
                continue;
            /* the hold of each: the state it spends the most frames in */
            int hold[2] = {SHG_NSTATE / 2, SHG_NSTATE / 2};
            const char *cx[2] = {ca, cb};
            for (int k = 0; k < 2; k++) {
                const double *dm, *dv;
                if (shg_model_dur_pdf(m, cx[k], &dm, &dv) < 0)
                    continue;
                for (int i = 0; i < SHG_NSTATE; i++)
                    if (dm[i] > dm[hold[k]])
                        hold[k] = i;
            }
            int differ = 0;
            for (int s = 0; s < SHG_NSTREAM && !differ; s++)
                for (int k = 0; k < 2 && !differ; k++) {
                    const double *mu, *var;
                    differ = shg_model_stream_pdf(m, ca, hold[k], s, &mu, &var) !=
                             shg_model_stream_pdf(m, cb, hold[k], s, &mu, &var);
                }
            if (!differ)
                return shg_errf(err, SHG_EINVAL,
                                "the trained trees cannot tell '%s' from '%s': every finger's "
                                "tree gives both the same pose, so the model would play one for "
                                "the other: the recordings show too little difference between "
                                "them (too few instances, or none), or no question separates "
                                "them (name each recorded shape after a shape of the table, "
                                "docs/hand-shapes.md, or give question sets that ask about these "
                                "labels)",
                                m->seen[a], m->seen[b]);
        }
    return SHG_OK;
}

int shg_model_stream_pdf(const shg_model *m, const char *ctx, int state, int stream,
                         const double **mean, const double **var)
{
    int leaf = shg_tree_find(m->tree[stream][state], m->qs[stream], ctx);
    if (leaf < 0)
        return -1;
    *mean = m->mean[stream][state] + (size_t)leaf * SHG_STREAM_DIM;
    *var = m->var[stream][state] + (size_t)leaf * SHG_STREAM_DIM;
    return leaf;
}

int shg_model_dur_pdf(const shg_model *m, const char *ctx, const double **mean,
                      const double **var)
{
    int leaf = shg_tree_find(m->dtree, m->qs[SHG_NSTREAM], ctx);
    if (leaf < 0)
        return -1;
    *mean = m->dmean + (size_t)leaf * SHG_NSTATE;
    *var = m->dvar + (size_t)leaf * SHG_NSTATE;
    return leaf;
}

double shg_model_dur_total_var(const shg_model *m, const char *ctx)
{
    int leaf = shg_tree_find(m->dtree, m->qs[SHG_NSTREAM], ctx);
    if (leaf < 0)
        return 0;
    if (m->dtot)
        return m->dtot[leaf];
    double v = 0;
    for (int i = 0; i < SHG_NSTATE; i++)
        v += m->dvar[(size_t)leaf * SHG_NSTATE + (size_t)i];
    return v;
}

void shg_model_gv(const shg_model *m, const double **mean, const double **var)
{
    *mean = m->gv_mean;
    *var = m->gv_var;
}

const shg_tree *shg_model_tree(const shg_model *m, int stream, int state)
{
    if (stream == SHG_NSTREAM)
        return m->dtree;
    if (stream < 0 || stream > SHG_NSTREAM || state < 0 || state >= SHG_NSTATE)
        return NULL;
    return m->tree[stream][state];
}

const shg_qset *shg_model_qset(const shg_model *m, int stream)
{
    return stream >= 0 && stream <= SHG_NSTREAM ? m->qs[stream] : NULL;
}

int shg_model_leaf_pdf(const shg_model *m, int stream, int state, int leaf, const double **mean,
                       const double **var)
{
    const shg_tree *t = shg_model_tree(m, stream, state);
    *mean = *var = NULL;
    if (!t || leaf < 0 || leaf >= t->nleaves)
        return 0;
    if (stream == SHG_NSTREAM) {
        *mean = m->dmean + (size_t)leaf * SHG_NSTATE;
        *var = m->dvar + (size_t)leaf * SHG_NSTATE;
    } else {
        *mean = m->mean[stream][state] + (size_t)leaf * SHG_STREAM_DIM;
        *var = m->var[stream][state] + (size_t)leaf * SHG_STREAM_DIM;
    }
    return 1;
}

/* ---- serialisation ----------------------------------------------------- */

static void put_u32(shg_dbuf *b, uint32_t v)
{
    unsigned char c[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16),
                          (unsigned char)(v >> 24)};
    shg_dbuf_add(b, c, 4);
}
static void put_u64(shg_dbuf *b, uint64_t v)
{
    put_u32(b, (uint32_t)v);
    put_u32(b, (uint32_t)(v >> 32));
}
static void put_f64(shg_dbuf *b, double d)
{
    uint64_t v;
    memcpy(&v, &d, 8);
    put_u64(b, v);
}

/* Begin a section: tag, reserved, length placeholder; returns its offset. */
static size_t sec_begin(shg_dbuf *b, uint32_t tag)
{
    put_u32(b, tag);
    put_u32(b, 0);
    size_t at = b->len;
    put_u64(b, 0);
    return at;
}
static void sec_end(shg_dbuf *b, size_t at)
{
    if (b->status)
        return;
    uint64_t len = b->len - at - 8;
    for (int k = 0; k < 8; k++)
        b->data[at + (size_t)k] = (char)(len >> (8 * k));
}

static void put_tree(shg_dbuf *b, uint32_t stream, uint32_t state, const shg_tree *t,
                     const double *mean, const double *var, int dim)
{
    size_t at = sec_begin(b, SEC_TREE);
    put_u32(b, stream);
    put_u32(b, state);
    put_u32(b, (uint32_t)t->nnodes);
    put_u32(b, (uint32_t)t->nleaves);
    for (int k = 0; k < t->nnodes; k++) {
        put_u32(b, (uint32_t)t->node[k].question);
        put_u32(b, (uint32_t)t->node[k].yes);
        put_u32(b, (uint32_t)t->node[k].no);
        put_u32(b, (uint32_t)t->node[k].leaf);
    }
    for (size_t k = 0; k < (size_t)t->nleaves * (size_t)dim; k++)
        put_f64(b, mean[k]);
    for (size_t k = 0; k < (size_t)t->nleaves * (size_t)dim; k++)
        put_f64(b, var[k]);
    sec_end(b, at);
}

static shg_status payload(const shg_model *m, shg_dbuf *b)
{
    size_t at = sec_begin(b, SEC_META);
    shg_dbuf_puts(b, shg_model_meta(m));
    sec_end(b, at);
    at = sec_begin(b, SEC_RATE);
    put_f64(b, m->fps);
    sec_end(b, at);
    at = sec_begin(b, SEC_WIND);
    for (int n = 0; n < SHG_NWIN; n++) {
        put_u32(b, (uint32_t)m->win.L[n]);
        for (int i = 0; i < 2 * m->win.L[n] + 1; i++)
            put_f64(b, m->win.w[n][i]);
    }
    sec_end(b, at);
    at = sec_begin(b, SEC_LABL);
    put_u32(b, (uint32_t)m->nseen);
    for (int i = 0; i < m->nseen; i++)
        shg_dbuf_add(b, m->seen[i], SHG_LABEL_MAX);
    sec_end(b, at);
    for (int s = 0; s <= SHG_NSTREAM; s++) {
        at = sec_begin(b, SEC_QSET);
        put_u32(b, (uint32_t)s);
        shg_qset_write(m->qs[s], b);
        sec_end(b, at);
    }
    for (int s = 0; s < SHG_NSTREAM; s++)
        for (int i = 0; i < SHG_NSTATE; i++)
            put_tree(b, (uint32_t)s, (uint32_t)i, m->tree[s][i], m->mean[s][i], m->var[s][i],
                     SHG_STREAM_DIM);
    put_tree(b, SHG_NSTREAM, 0, m->dtree, m->dmean, m->dvar, SHG_NSTATE);
    if (m->dtot) {
        at = sec_begin(b, SEC_DTOT);
        put_u32(b, (uint32_t)m->dtree->nleaves);
        for (int k = 0; k < m->dtree->nleaves; k++)
            put_f64(b, m->dtot[k]);
        sec_end(b, at);
    }
    if (m->shapes) {
        at = sec_begin(b, SEC_SHAP);
        shg_shapes_write(m->shapes, b);
        sec_end(b, at);
    }
    at = sec_begin(b, SEC_GVAR);
    put_u32(b, SHG_NCHAN);
    for (int c = 0; c < SHG_NCHAN; c++)
        put_f64(b, m->gv_mean[c]);
    for (int c = 0; c < SHG_NCHAN; c++)
        put_f64(b, m->gv_var[c]);
    sec_end(b, at);
    return b->status;
}

/* version 2: no DTOT section */
#define NSECTIONS_V2 (4 + (SHG_NSTREAM + 1) + SHG_NSTREAM * SHG_NSTATE + 1 + 1)

shg_status shg_model_serialise(const shg_model *m, shg_dbuf *out)
{
    shg_dbuf p;
    shg_dbuf_init(&p, FILE_CAP);
    shg_status st = payload(m, &p);
    if (st) {
        shg_dbuf_clear(&p);
        return st;
    }
    shg_dbuf_add(out, MAGIC, 8);
    put_u32(out, m->shapes ? SHG_MODEL_FORMAT_VERSION : m->dtot ? 3 : 2);
    put_u32(out, NSECTIONS_V2 + (m->dtot ? 1 : 0) + (m->shapes ? 1 : 0));
    put_u64(out, p.len);
    put_u32(out, shg_crc32(p.data, p.len));
    put_u32(out, 0);
    shg_dbuf_add(out, p.data, p.len);
    shg_dbuf_clear(&p);
    return out->status;
}

shg_status shg_model_save(const shg_model *m, const char *path, shg_err *err)
{
    shg_dbuf b;
    shg_dbuf_init(&b, FILE_CAP);
    shg_status st = shg_model_serialise(m, &b);
    if (st) {
        shg_dbuf_clear(&b);
        return shg_errf(err, st, "cannot serialise the model: %s", shg_strerror(st));
    }
    st = shg_file_write_atomic(path, b.data, b.len, err);
    shg_dbuf_clear(&b);
    return st;
}

/* ---- parsing ----------------------------------------------------------- */

typedef struct {
    const unsigned char *p;
    size_t n, off;
} cursor;

static int get_u32(cursor *c, uint32_t *v)
{
    if (c->n - c->off < 4)
        return 0;
    const unsigned char *q = c->p + c->off;
    *v = (uint32_t)q[0] | (uint32_t)q[1] << 8 | (uint32_t)q[2] << 16 | (uint32_t)q[3] << 24;
    c->off += 4;
    return 1;
}
static int get_u64(cursor *c, uint64_t *v)
{
    uint32_t lo, hi;
    if (!get_u32(c, &lo) || !get_u32(c, &hi))
        return 0;
    *v = (uint64_t)lo | (uint64_t)hi << 32;
    return 1;
}
static int get_f64(cursor *c, double *d)
{
    uint64_t v;
    if (!get_u64(c, &v))
        return 0;
    memcpy(d, &v, 8);
    return 1;
}

static shg_status bad(shg_err *err, const char *what)
{
    return shg_errf(err, SHG_EINVAL, "corrupt model: %s", what);
}

static shg_status parse_tree(cursor *c, shg_model *m, unsigned char seen_tree[SHG_NSTREAM + 1][SHG_NSTATE],
                             shg_err *err)
{
    uint32_t stream, state, nnodes, nleaves;
    if (!get_u32(c, &stream) || !get_u32(c, &state) || !get_u32(c, &nnodes) ||
        !get_u32(c, &nleaves))
        return bad(err, "truncated tree header");
    if (stream > SHG_NSTREAM || state >= SHG_NSTATE || (stream == SHG_NSTREAM && state != 0))
        return bad(err, "tree for an unknown stream or state");
    if (seen_tree[stream][state])
        return bad(err, "a tree appears twice");
    seen_tree[stream][state] = 1;
    if (nnodes < 1 || nnodes > SHG_TREE_MAX_NODES || nleaves < 1 || nleaves > nnodes)
        return bad(err, "tree size out of range");
    int dim = stream == SHG_NSTREAM ? SHG_NSTATE : SHG_STREAM_DIM;
    if ((c->n - c->off) / 16 < nnodes)
        return bad(err, "truncated tree nodes");
    shg_tree *t = NULL;
    if (shg_tree_new((int)nnodes, &t))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    t->nleaves = (int)nleaves;
    if (stream == SHG_NSTREAM)
        m->dtree = t;
    else
        m->tree[stream][state] = t;
    for (uint32_t k = 0; k < nnodes; k++) {
        uint32_t v[4];
        for (int j = 0; j < 4; j++)
            get_u32(c, &v[j]);
        t->node[k] = (shg_tree_node){(int32_t)v[0], (int32_t)v[1], (int32_t)v[2], (int32_t)v[3]};
    }
    const shg_qset *qs = m->qs[stream];
    if (!qs)
        return bad(err, "tree before its question set");
    shg_status st = shg_tree_validate(t, qs->n, err);
    if (st) {
        shg_err_prefix(err, "corrupt model");
        return st;
    }
    size_t nv = (size_t)nleaves * (size_t)dim;
    if ((c->n - c->off) / 16 < nv)
        return bad(err, "truncated leaf parameters");
    double *mean = malloc(nv * sizeof *mean), *var = malloc(nv * sizeof *var);
    if (!mean || !var) {
        free(mean);
        free(var);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    if (stream == SHG_NSTREAM) {
        m->dmean = mean;
        m->dvar = var;
    } else {
        m->mean[stream][state] = mean;
        m->var[stream][state] = var;
    }
    for (size_t k = 0; k < nv; k++)
        get_f64(c, &mean[k]);
    for (size_t k = 0; k < nv; k++)
        get_f64(c, &var[k]);
    for (size_t k = 0; k < nv; k++)
        if (!isfinite(mean[k]) || !isfinite(var[k]) || !(var[k] > 0))
            return bad(err, "a leaf has a non-finite mean or a non-positive variance");
    return SHG_OK;
}

shg_status shg_model_parse(const void *data, size_t len, shg_model **out, shg_err *err)
{
    *out = NULL;
    const unsigned char *d = data;
    if (len < HEADER_BYTES || memcmp(d, MAGIC, 8))
        return shg_errf(err, SHG_EINVAL, "not a shigusa model (no SHGMODEL header)");
    cursor h = {d, HEADER_BYTES, 8};
    uint32_t ver = 0, nsec = 0, crc = 0, reserved = 0;
    uint64_t plen = 0;
    get_u32(&h, &ver);
    get_u32(&h, &nsec);
    get_u64(&h, &plen);
    get_u32(&h, &crc);
    get_u32(&h, &reserved);
    if (ver < 2 || ver > SHG_MODEL_FORMAT_VERSION)
        return shg_errf(err, SHG_EINVAL,
                        "model format version %u is not supported (this build reads versions 2 "
                        "to %d); retrain the model with this shigusa",
                        ver, SHG_MODEL_FORMAT_VERSION);
    if (plen != len - HEADER_BYTES)
        return shg_errf(err, SHG_EINVAL,
                        "model file is %s: the header announces %llu payload bytes, %zu present",
                        plen > len - HEADER_BYTES ? "truncated" : "too long",
                        (unsigned long long)plen, len - HEADER_BYTES);
    const unsigned char *pl = d + HEADER_BYTES;
    if (shg_crc32(pl, (size_t)plen) != crc)
        return shg_errf(err, SHG_EINVAL, "model file is corrupt: checksum mismatch");
    if (nsec != NSECTIONS_V2 + (ver >= 3 ? 1u : 0u) + (ver >= 4 ? 1u : 0u))
        return bad(err, "unexpected number of sections");
    shg_model *m = calloc(1, sizeof *m);
    if (!m)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    shg_status st = SHG_OK;
    unsigned char seen_tree[SHG_NSTREAM + 1][SHG_NSTATE] = {{0}};
    int have_meta = 0, have_wind = 0, have_labl = 0, have_gv = 0, have_rate = 0, have_dtot = 0;
    uint32_t ndtot = 0;
    cursor c = {pl, (size_t)plen, 0};
    for (uint32_t si = 0; si < nsec; si++) {
        uint32_t tag, rsv;
        uint64_t slen;
        if (!get_u32(&c, &tag) || !get_u32(&c, &rsv) || !get_u64(&c, &slen) ||
            slen > c.n - c.off) {
            st = bad(err, "truncated section");
            goto fail;
        }
        cursor s = {c.p + c.off, (size_t)slen, 0};
        c.off += (size_t)slen;
        switch (tag) {
        case SEC_META:
            if (have_meta++) {
                st = bad(err, "META twice");
                goto fail;
            }
            if (!(m->meta_json = malloc((size_t)slen + 1))) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                goto fail;
            }
            memcpy(m->meta_json, s.p, (size_t)slen);
            m->meta_json[slen] = '\0';
            if (strlen(m->meta_json) != slen) {
                st = bad(err, "META holds a NUL byte");
                goto fail;
            }
            break;
        case SEC_SHAP: {
            if (m->shapes || ver < 4) {
                st = bad(err, "SHAP twice or in a version before 4");
                goto fail;
            }
            shg_err se = {0};
            if ((st = shg_shapes_parse((const char *)s.p, (size_t)slen, &m->shapes, &se))) {
                shg_errf(err, SHG_EINVAL, "model file is corrupt: its shape table: %s", se.msg);
                goto fail;
            }
            break;
        }
        case SEC_WIND:
            if (have_wind++) {
                st = bad(err, "WIND twice");
                goto fail;
            }
            for (int n = 0; n < SHG_NWIN; n++) {
                uint32_t L;
                if (!get_u32(&s, &L) || L > SHG_WIN_MAXL || (n == 0 && L != 0)) {
                    st = bad(err, "window width out of range");
                    goto fail;
                }
                m->win.L[n] = (int)L;
                for (uint32_t i = 0; i < 2 * L + 1; i++)
                    if (!get_f64(&s, &m->win.w[n][i]) || !isfinite(m->win.w[n][i])) {
                        st = bad(err, "window coefficients");
                        goto fail;
                    }
            }
            if (m->win.w[0][0] != 1) {
                st = bad(err, "window 0 must be the identity");
                goto fail;
            }
            break;
        case SEC_LABL: {
            if (have_labl++) {
                st = bad(err, "LABL twice");
                goto fail;
            }
            uint32_t n;
            if (!get_u32(&s, &n) || n < 1 || n > SHG_MODEL_MAX_LABELS ||
                (s.n - s.off) != (size_t)n * SHG_LABEL_MAX) {
                st = bad(err, "label list");
                goto fail;
            }
            if (!(m->seen = calloc(n, SHG_LABEL_MAX))) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                goto fail;
            }
            m->nseen = (int)n;
            for (uint32_t i = 0; i < n; i++) {
                memcpy(m->seen[i], s.p + s.off + (size_t)i * SHG_LABEL_MAX, SHG_LABEL_MAX);
                if (m->seen[i][SHG_LABEL_MAX - 1] != '\0' || !shg_label_valid(m->seen[i])) {
                    st = bad(err, "invalid label");
                    goto fail;
                }
            }
            break;
        }
        case SEC_QSET: {
            uint32_t idx;
            if (!get_u32(&s, &idx) || idx > SHG_NSTREAM || m->qs[idx]) {
                st = bad(err, "question set index");
                goto fail;
            }
            st = shg_qset_parse((const char *)s.p + s.off, s.n - s.off, &m->qs[idx], err);
            if (st) {
                shg_err_prefix(err, "corrupt model: question set");
                goto fail;
            }
            break;
        }
        case SEC_RATE:
            if (have_rate++ || s.n != 8 || !get_f64(&s, &m->fps) || !(m->fps > 0 && m->fps <= 1000)) {
                st = bad(err, "frame rate");
                goto fail;
            }
            break;
        case SEC_GVAR: {
            uint32_t n;
            if (have_gv++ || !get_u32(&s, &n) || n != SHG_NCHAN ||
                s.n - s.off != 2 * SHG_NCHAN * sizeof(double)) {
                st = bad(err, "global-variance section");
                goto fail;
            }
            for (int k = 0; k < SHG_NCHAN; k++)
                get_f64(&s, &m->gv_mean[k]);
            for (int k = 0; k < SHG_NCHAN; k++)
                get_f64(&s, &m->gv_var[k]);
            for (int k = 0; k < SHG_NCHAN; k++)
                if (!isfinite(m->gv_mean[k]) || !(m->gv_mean[k] > 0) || !isfinite(m->gv_var[k]) ||
                    !(m->gv_var[k] > 0)) {
                    st = bad(err, "a global-variance parameter is not positive and finite");
                    goto fail;
                }
            break;
        }
        case SEC_DTOT:
            if (ver < 3 || have_dtot++ || !get_u32(&s, &ndtot) || ndtot < 1 ||
                ndtot > (1u << 20) || s.n - s.off != (size_t)ndtot * sizeof(double)) {
                st = bad(err, "label-duration section");
                goto fail;
            }
            if (!(m->dtot = malloc((size_t)ndtot * sizeof *m->dtot))) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                goto fail;
            }
            for (uint32_t k = 0; k < ndtot; k++) {
                get_f64(&s, &m->dtot[k]);
                if (!isfinite(m->dtot[k]) || !(m->dtot[k] > 0)) {
                    st = bad(err, "a label-duration variance is not positive and finite");
                    goto fail;
                }
            }
            break;
        case SEC_TREE:
            st = parse_tree(&s, m, seen_tree, err);
            if (st)
                goto fail;
            if (s.off != s.n) {
                st = bad(err, "trailing bytes in a tree section");
                goto fail;
            }
            break;
        default:
            st = bad(err, "unknown section");
            goto fail;
        }
    }
    if (c.off != c.n || !have_meta || !have_wind || !have_labl || !have_gv || !have_rate ||
        have_dtot != (ver >= 3) || (ver >= 4) != (m->shapes != NULL)) {
        st = bad(err, "missing sections");
        goto fail;
    }
    for (int i = 0; m->shapes && i < m->nseen; i++)
        if (!shg_shapes_find(m->shapes, m->seen[i])) {
            st = bad(err, "a trained label is not in the model's shape table");
            goto fail;
        }
    for (int s = 0; s < SHG_NSTREAM; s++)
        for (int i = 0; i < SHG_NSTATE; i++)
            if (!seen_tree[s][i]) {
                st = bad(err, "a stream tree is missing");
                goto fail;
            }
    if (!seen_tree[SHG_NSTREAM][0]) {
        st = bad(err, "the duration tree is missing");
        goto fail;
    }
    if (m->dtot && (int)ndtot != m->dtree->nleaves) {
        st = bad(err, "the label-duration section does not match the duration tree");
        goto fail;
    }
    st = shg_model_finish(m);
    if (st) {
        shg_errf(err, st, "out of memory");
        goto fail;
    }
    *out = m;
    return SHG_OK;
fail:
    shg_model_free(m);
    return st;
}

static shg_status parse_cb(const char *d, size_t n, void *out, shg_err *e)
{
    return shg_model_parse(d, n, out, e);
}

shg_status shg_model_load(const char *path, shg_model **out, shg_err *err)
{
    *out = NULL;
    return shg_file_parse(path, FILE_CAP, parse_cb, out, err);
}

/* "contact_work_per_frame" of the training record (our own compact
 * JSON; any other text gives -1). */
static double record_contact_work(const char *meta)
{
    static const char key[] = "\"contact_work_per_frame\":";
    const char *p = meta ? strstr(meta, key) : NULL;
    if (!p)
        return -1;
    char *end;
    double w = strtod(p + sizeof key - 1, &end);
    return end != p + sizeof key - 1 && isfinite(w) && w >= 0 ? w : -1;
}

double shg_model_contact_work(const shg_model *m)
{
    return m->contact_work;
}

shg_status shg_model_finish(shg_model *m)
{
    m->contact_work = record_contact_work(m->meta_json);
    shg_dbuf b;
    shg_dbuf_init(&b, FILE_CAP);
    shg_status st = payload(m, &b);
    if (!st)
        snprintf(m->version, sizeof m->version, "%016llx",
                 (unsigned long long)shg_fnv1a64(SHG_FNV1A64_INIT, b.data, b.len));
    shg_dbuf_clear(&b);
    if (st)
        return st;
    free(m->known);
    free(m->known_text);
    int cap = SHG_MODEL_MAX_LABELS * 2 + SHG_SHAPES_MAX;
    m->known = calloc((size_t)cap, SHG_LABEL_MAX);
    if (!m->known)
        return SHG_ENOMEM;
    m->nknown = 0;
    for (int i = 0; i < m->nseen; i++)
        memcpy(m->known[m->nknown++], m->seen[i], SHG_LABEL_MAX);
    if (m->shapes) {
        /* every shape of the table: the trees answer from its states */
        for (int i = 0; i < m->shapes->n && m->nknown < cap; i++) {
            int dup = 0;
            for (int k = 0; k < m->nseen; k++)
                dup |= !strcmp(m->seen[k], m->shapes->v[i].name);
            if (!dup)
                snprintf(m->known[m->nknown++], SHG_LABEL_MAX, "%s", m->shapes->v[i].name);
        }
    } else
        for (int s = 0; s <= SHG_NSTREAM; s++)
            shg_qset_labels(m->qs[s], m->known, &m->nknown, cap);
    shg_dbuf t;
    shg_dbuf_init(&t, 1 << 20);
    for (int i = 0; i < m->nknown; i++)
        shg_dbuf_printf(&t, "%s%s", i ? " " : "", m->known[i]);
    if (t.status) {
        shg_dbuf_clear(&t);
        return SHG_ENOMEM;
    }
    m->known_text = shg_dbuf_take(&t, NULL);
    return m->known_text ? SHG_OK : SHG_ENOMEM;
}

/* ---- description ------------------------------------------------------- */

static void put_label_array(shg_dbuf *b, char (*l)[SHG_LABEL_MAX], int n)
{
    shg_dbuf_puts(b, "[");
    for (int i = 0; i < n; i++)
        shg_dbuf_printf(b, "%s\"%s\"", i ? "," : "", l[i]);
    shg_dbuf_puts(b, "]");
}

shg_status shg_model_info_json(const shg_model *m, shg_dbuf *b)
{
    shg_dbuf_printf(b, "{\"format_version\":%d,\"version\":\"%s\",\"fps\":%g,\"labels_seen\":",
                    SHG_MODEL_FORMAT_VERSION, m->version, m->fps);
    put_label_array(b, m->seen, m->nseen);
    shg_dbuf_puts(b, ",\"labels_known\":");
    put_label_array(b, m->known, m->nknown);
    /* reachable: named by the questions (whether or not seen) */
    char (*reach)[SHG_LABEL_MAX] = calloc(SHG_MODEL_MAX_LABELS, SHG_LABEL_MAX);
    int nr = 0;
    if (reach && !m->shapes)
        for (int s = 0; s <= SHG_NSTREAM; s++)
            shg_qset_labels(m->qs[s], reach, &nr, SHG_MODEL_MAX_LABELS);
    /* with a shape table every shape is reached by its states */
    shg_dbuf_puts(b, ",\"labels_reachable\":");
    if (m->shapes)
        put_label_array(b, m->known, m->nknown);
    else
        put_label_array(b, reach, nr);
    free(reach);
    shg_dbuf_puts(b, ",\"trees\":{");
    for (int s = 0; s < SHG_NSTREAM; s++) {
        shg_dbuf_printf(b, "%s\"%s\":{\"questions\":%d,\"leaves\":[", s ? "," : "", shg_finger_name(s),
                        m->qs[s]->n);
        for (int i = 0; i < SHG_NSTATE; i++)
            shg_dbuf_printf(b, "%s%d", i ? "," : "", m->tree[s][i]->nleaves);
        shg_dbuf_puts(b, "]}");
    }
    shg_dbuf_printf(b, ",\"duration\":{\"questions\":%d,\"leaves\":%d}}", m->qs[SHG_NSTREAM]->n,
                    m->dtree->nleaves);
    shg_dbuf_puts(b, ",\"durations\":{");
    for (int i = 0; i < m->nknown; i++) {
        char ctx[SHG_CONTEXT_MAX], shown[SHG_CONTEXT_MAX];
        if (shg_model_context(m, NULL, NULL, m->known[i], NULL, ctx))
            continue;
        shg_context_make(NULL, m->known[i], NULL, shown);
        const double *mu = NULL, *var = NULL;
        if (shg_model_dur_pdf(m, ctx, &mu, &var) < 0)
            continue;
        shg_dbuf_printf(b, "%s\"%s\":{\"mean\":[", i ? "," : "", shown);
        double tot = 0;
        for (int k = 0; k < SHG_NSTATE; k++) {
            shg_dbuf_printf(b, "%s%.3f", k ? "," : "", mu[k]);
            tot += mu[k];
        }
        shg_dbuf_puts(b, "],\"sd\":[");
        for (int k = 0; k < SHG_NSTATE; k++)
            shg_dbuf_printf(b, "%s%.3f", k ? "," : "", sqrt(var[k]));
        shg_dbuf_printf(b, "],\"frames\":%.2f}", tot);
    }
    shg_dbuf_printf(b, "},\"training\":%s}\n", shg_model_meta(m));
    return b->status;
}
