/* htsvoice.c - the HTS voice writer (see htsvoice.h, docs/htsvoice.md).
 *
 * Layout read from hts_engine_API 1.10's HTS_ModelSet_load: a text header
 * ([GLOBAL], [STREAM], [POSITION]) whose POSITION entries are inclusive
 * byte ranges "s-e" into the bytes after the "[DATA]" line.  A pdf block
 * is one uint32 count per tree, then per tree and leaf the means and the
 * variances as little-endian float32; a tree file is QS lines then one
 * tree per state, `{*}[N]`, node lines `id "question" no yes` (children:
 * a node id, negative below the root 0, or a quoted leaf name whose
 * trailing number is the 1-based pdf index).  Its tokenizer splits on
 * spaces and newlines only. */
#include "htsvoice.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "hand.h"
#include "model.h"

static const char *const STREAM[SHG_NSTREAM] = {"THUMB", "INDEX", "MIDDLE", "RING", "LITTLE"};

static void put_u32le(shg_dbuf *b, uint32_t v)
{
    unsigned char c[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16),
                          (unsigned char)(v >> 24)};
    shg_dbuf_add(b, c, 4);
}

static void put_f32le(shg_dbuf *b, double v)
{
    float f = (float)v;
    uint32_t u;
    memcpy(&u, &f, 4);
    put_u32le(b, u);
}

/* one data part: its inclusive byte range in the [DATA] block */
typedef struct {
    size_t s, e;
} range;

static range part_end(const shg_dbuf *d, size_t start)
{
    return (range){start, d->len - 1};
}

static void put_qs(shg_dbuf *b, const shg_qset *q)
{
    for (int i = 0; i < q->n; i++) {
        shg_dbuf_printf(b, "QS \"%s\" {", q->q[i].name);
        for (int k = 0; k < q->q[i].npat; k++)
            shg_dbuf_printf(b, "%s\"%s\"", k ? "," : " ", q->q[i].pat[k]);
        shg_dbuf_puts(b, " }\n");
    }
}

static void put_child(shg_dbuf *b, const shg_tree *t, int c, const char *name, int hstate)
{
    if (t->node[c].question < 0)
        shg_dbuf_printf(b, " \"%s_s%d_%d\"", name, hstate, t->node[c].leaf + 1);
    else
        shg_dbuf_printf(b, " %d", -c);
}

/* One tree in HTS syntax for HMM state hstate (2..6); nodes in preorder,
 * so that every node line follows its parent's. */
static shg_status put_tree(shg_dbuf *b, const shg_tree *t, const shg_qset *q, int hstate,
                           const char *name)
{
    shg_dbuf_printf(b, "{*}[%d]\n", hstate);
    if (t->node[0].question < 0) {
        shg_dbuf_printf(b, "\"%s_s%d_%d\"\n", name, hstate, t->node[0].leaf + 1);
        return SHG_OK;
    }
    int *stack = malloc((size_t)t->nnodes * sizeof *stack), n = 0;
    if (!stack)
        return SHG_ENOMEM;
    shg_dbuf_puts(b, "{\n");
    stack[n++] = 0;
    while (n > 0) {
        int k = stack[--n];
        const shg_tree_node *nd = &t->node[k];
        shg_dbuf_printf(b, "%d \"%s\"", -k, q->q[nd->question].name);
        put_child(b, t, nd->no, name, hstate);
        put_child(b, t, nd->yes, name, hstate);
        shg_dbuf_puts(b, "\n");
        if (t->node[nd->yes].question >= 0 && n < t->nnodes)
            stack[n++] = nd->yes;
        if (t->node[nd->no].question >= 0 && n < t->nnodes)
            stack[n++] = nd->no;
    }
    shg_dbuf_puts(b, "}\n");
    free(stack);
    return SHG_OK;
}

shg_status shg_htsvoice_write(const shg_model *m, int with_gv, shg_dbuf *out, shg_err *err)
{
    shg_dbuf d;
    shg_dbuf_init(&d, (size_t)1 << 30);
    range dpdf, dtree, win[SHG_NSTREAM][SHG_NWIN], pdf[SHG_NSTREAM], tree[SHG_NSTREAM],
        gv[SHG_NSTREAM];
    shg_status st = SHG_OK;
    const shg_windows *w = shg_model_windows(m);
    const double *gvm, *gvv;
    shg_model_gv(m, &gvm, &gvv);
    /* durations: one tree (state 2), 5 means and 5 variances a leaf */
    const shg_tree *dt = shg_model_tree(m, SHG_NSTREAM, 0);
    size_t at = d.len;
    put_u32le(&d, (uint32_t)dt->nleaves);
    for (int l = 0; l < dt->nleaves; l++) {
        const double *mu, *va;
        shg_model_leaf_pdf(m, SHG_NSTREAM, 0, l, &mu, &va);
        for (int i = 0; i < SHG_NSTATE; i++)
            put_f32le(&d, mu[i]);
        for (int i = 0; i < SHG_NSTATE; i++)
            put_f32le(&d, va[i]);
    }
    dpdf = part_end(&d, at);
    at = d.len;
    put_qs(&d, shg_model_qset(m, SHG_NSTREAM));
    if ((st = put_tree(&d, dt, shg_model_qset(m, SHG_NSTREAM), 2, "dur")))
        goto fail;
    dtree = part_end(&d, at);
    for (int s = 0; s < SHG_NSTREAM; s++) {
        for (int n = 0; n < SHG_NWIN; n++) {
            at = d.len;
            int L = w->L[n];
            shg_dbuf_printf(&d, "%d", 2 * L + 1);
            for (int k = 0; k < 2 * L + 1; k++)
                shg_dbuf_printf(&d, " %.17g", w->w[n][k]);
            shg_dbuf_puts(&d, "\n");
            win[s][n] = part_end(&d, at);
        }
        at = d.len;
        for (int i = 0; i < SHG_NSTATE; i++)
            put_u32le(&d, (uint32_t)shg_model_tree(m, s, i)->nleaves);
        for (int i = 0; i < SHG_NSTATE; i++)
            for (int l = 0; l < shg_model_tree(m, s, i)->nleaves; l++) {
                const double *mu, *va;
                shg_model_leaf_pdf(m, s, i, l, &mu, &va);
                for (int k = 0; k < SHG_STREAM_DIM; k++) /* window-major, as HTS */
                    put_f32le(&d, mu[k]);
                for (int k = 0; k < SHG_STREAM_DIM; k++)
                    put_f32le(&d, va[k]);
            }
        pdf[s] = part_end(&d, at);
        at = d.len;
        put_qs(&d, shg_model_qset(m, s));
        for (int i = 0; i < SHG_NSTATE && !st; i++)
            st = put_tree(&d, shg_model_tree(m, s, i), shg_model_qset(m, s), i + 2, STREAM[s]);
        if (st)
            goto fail;
        tree[s] = part_end(&d, at);
        if (with_gv) {
            /* no tree: one pdf; its second vector is what hts_engine_API
             * multiplies as the GV precision (HTS_PStream), so 1/variance */
            at = d.len;
            put_u32le(&d, 1);
            for (int c = 0; c < SHG_STREAM_STATIC; c++)
                put_f32le(&d, gvm[s * SHG_STREAM_STATIC + c]);
            for (int c = 0; c < SHG_STREAM_STATIC; c++)
                put_f32le(&d, 1.0 / gvv[s * SHG_STREAM_STATIC + c]);
            gv[s] = part_end(&d, at);
        }
    }
    if (d.status) {
        st = d.status;
        goto fail;
    }
    shg_dbuf_printf(out,
                    "[GLOBAL]\nHTS_VOICE_VERSION:1.0\nSAMPLING_FREQUENCY:%ld\nFRAME_PERIOD:1000\n"
                    "NUM_STATES:%d\nNUM_STREAMS:%d\nSTREAM_TYPE:THUMB,INDEX,MIDDLE,RING,LITTLE\n"
                    "FULLCONTEXT_FORMAT:SHIGUSA_TRIMOTION\nFULLCONTEXT_VERSION:1.0\n"
                    "COMMENT:shigusa model %s, %g frames per second (fps x 1000 samples, 1000 a "
                    "frame); 45 joint angles in five finger streams\n[STREAM]\n",
                    lround(shg_model_fps(m) * 1000), SHG_NSTATE, SHG_NSTREAM,
                    shg_model_version(m), shg_model_fps(m));
    for (int s = 0; s < SHG_NSTREAM; s++)
        /* OPTION must be there: HTS_Engine_load reads vocoder settings
         * (GAMMA=, LN_GAIN=, ALPHA=) from it and crashes on none */
        shg_dbuf_printf(out,
                        "VECTOR_LENGTH[%s]:%d\nIS_MSD[%s]:0\nNUM_WINDOWS[%s]:%d\nUSE_GV[%s]:%d\n"
                        "OPTION[%s]:\n",
                        STREAM[s], SHG_STREAM_STATIC, STREAM[s], STREAM[s], SHG_NWIN, STREAM[s],
                        with_gv ? 1 : 0, STREAM[s]);
    shg_dbuf_printf(out, "[POSITION]\nDURATION_PDF:%zu-%zu\nDURATION_TREE:%zu-%zu\n", dpdf.s,
                    dpdf.e, dtree.s, dtree.e);
    for (int s = 0; s < SHG_NSTREAM; s++) {
        shg_dbuf_printf(out, "STREAM_WIN[%s]:", STREAM[s]);
        for (int n = 0; n < SHG_NWIN; n++)
            shg_dbuf_printf(out, "%s%zu-%zu", n ? "," : "", win[s][n].s, win[s][n].e);
        shg_dbuf_printf(out, "\nSTREAM_PDF[%s]:%zu-%zu\nSTREAM_TREE[%s]:%zu-%zu\n", STREAM[s],
                        pdf[s].s, pdf[s].e, STREAM[s], tree[s].s, tree[s].e);
        if (with_gv)
            shg_dbuf_printf(out, "GV_PDF[%s]:%zu-%zu\n", STREAM[s], gv[s].s, gv[s].e);
    }
    shg_dbuf_puts(out, "[DATA]\n");
    shg_dbuf_add(out, d.data, d.len);
    shg_dbuf_clear(&d);
    if (out->status)
        return shg_errf(err, out->status, "the voice does not fit in memory");
    return SHG_OK;
fail:
    shg_dbuf_clear(&d);
    return shg_errf(err, st, "cannot write the voice: %s", shg_strerror(st));
}
