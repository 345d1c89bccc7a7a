/* tree.c - best-first decision-tree growth with the MDL stopping rule. */
#include "tree.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

shg_status shg_tree_new(int nnodes, shg_tree **out)
{
    *out = NULL;
    if (nnodes < 1 || nnodes > SHG_TREE_MAX_NODES)
        return SHG_ELIMIT;
    shg_tree *t = calloc(1, sizeof *t);
    if (!t)
        return SHG_ENOMEM;
    t->node = calloc((size_t)nnodes, sizeof *t->node);
    if (!t->node) {
        free(t);
        return SHG_ENOMEM;
    }
    t->nnodes = nnodes;
    *out = t;
    return SHG_OK;
}

void shg_tree_free(shg_tree *t)
{
    if (!t)
        return;
    free(t->node);
    free(t);
}

double shg_node_ll(int dim, const double *occ, const double *sum, const double *sumsq,
                   const double *floor)
{
    double ll = 0;
    for (int k = 0; k < dim; k++) {
        double g = occ[k];
        if (g <= 0)
            continue;
        double m = sum[k] / g, v = sumsq[k] / g - m * m;
        if (v < floor[k])
            v = floor[k];
        ll += -0.5 * g * (1 + log(2 * M_PI * v));
    }
    return ll;
}

/* Work state of one leaf during growth. */
typedef struct {
    int node;         /* index in the node array */
    int *items;       /* items in this leaf */
    int nitems;
    double ll;        /* its log-likelihood */
    int best_q;       /* best question, -1 if none allowed */
    double best_gain;
} leaf_work;

typedef struct {
    const shg_cluster_data *d;
    const shg_qset *qs;
    const shg_cluster_opts *o;
    unsigned char *match; /* nitems x nq: item matches question */
    double *acc;          /* scratch: 3 x 2 x dim */
} grow_ctx;

static void pool(const shg_cluster_data *d, const int *items, int n, const unsigned char *sel,
                 int nq, int q, int want, double *occ, double *sum, double *sq)
{
    int D = d->dim;
    memset(occ, 0, (size_t)D * sizeof *occ);
    memset(sum, 0, (size_t)D * sizeof *sum);
    memset(sq, 0, (size_t)D * sizeof *sq);
    for (int i = 0; i < n; i++) {
        int it = items[i];
        if (sel && sel[(size_t)it * (size_t)nq + (size_t)q] != want)
            continue;
        const double *a = d->occ + (size_t)it * D, *b = d->sum + (size_t)it * D,
                     *c = d->sumsq + (size_t)it * D;
        for (int k = 0; k < D; k++) {
            occ[k] += a[k];
            sum[k] += b[k];
            sq[k] += c[k];
        }
    }
}

static void best_split(grow_ctx *g, leaf_work *lw)
{
    const shg_cluster_data *d = g->d;
    int D = d->dim, nq = g->qs->n;
    double *oy = g->acc, *sy = oy + D, *qy = sy + D, *on = qy + D, *sn = on + D, *qn = sn + D;
    lw->best_q = -1;
    lw->best_gain = -INFINITY;
    for (int q = 0; q < nq; q++) {
        pool(d, lw->items, lw->nitems, g->match, nq, q, 1, oy, sy, qy);
        pool(d, lw->items, lw->nitems, g->match, nq, q, 0, on, sn, qn);
        if (oy[0] < g->o->min_occ || on[0] < g->o->min_occ)
            continue;
        double gain = shg_node_ll(D, oy, sy, qy, d->floor) + shg_node_ll(D, on, sn, qn, d->floor) -
                      lw->ll;
        if (gain > lw->best_gain) {
            lw->best_gain = gain;
            lw->best_q = q;
        }
    }
}

shg_status shg_tree_build(const shg_cluster_data *d, const shg_qset *qs,
                          const shg_cluster_opts *o, shg_tree **out, int *item_leaf,
                          shg_cluster_report *rep, shg_err *err)
{
    *out = NULL;
    if (d->nitems < 1 || d->dim < 1)
        return shg_errf(err, SHG_EINVAL, "nothing to cluster");
    int N = d->nitems, D = d->dim, nq = qs->n;
    shg_status st = SHG_OK;
    grow_ctx g = {d, qs, o, NULL, NULL};
    leaf_work *leaves = NULL;
    shg_tree_node *nodes = NULL;
    int nleaves = 0, nnodes = 0, cap_nodes = 2 * N + 1;
    double *tmp = malloc(3 * (size_t)D * sizeof *tmp);
    g.match = malloc((size_t)N * (size_t)nq);
    g.acc = malloc(6 * (size_t)D * sizeof *g.acc);
    leaves = calloc((size_t)N, sizeof *leaves);
    nodes = calloc((size_t)cap_nodes, sizeof *nodes);
    int *pool_items = malloc((size_t)N * sizeof *pool_items);
    if (!tmp || !g.match || !g.acc || !leaves || !nodes || !pool_items) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto out;
    }
    for (int i = 0; i < N; i++)
        for (int q = 0; q < nq; q++)
            g.match[(size_t)i * nq + q] = (unsigned char)shg_question_match(&qs->q[q], d->ctx[i]);

    /* root */
    for (int i = 0; i < N; i++)
        pool_items[i] = i;
    leaves[0].node = 0;
    leaves[0].items = pool_items; /* leaves share one permuted item array */
    leaves[0].nitems = N;
    pool(d, pool_items, N, NULL, 0, 0, 0, tmp, tmp + D, tmp + 2 * D);
    leaves[0].ll = shg_node_ll(D, tmp, tmp + D, tmp + 2 * D, d->floor);
    double root_occ = tmp[0];
    nodes[0] = (shg_tree_node){-1, 0, 0, -1};
    nnodes = 1;
    nleaves = 1;
    best_split(&g, &leaves[0]);
    double thr = o->mdl_alpha * 0.5 * 2.0 * D * log(root_occ > 1 ? root_occ : 1);
    double total_ll = leaves[0].ll;
    int splits = 0;
    for (;;) {
        int b = -1;
        for (int i = 0; i < nleaves; i++)
            if (leaves[i].best_q >= 0 && (b < 0 || leaves[i].best_gain > leaves[b].best_gain))
                b = i;
        if (b < 0 || leaves[b].best_gain < thr)
            break;
        if (nnodes + 2 > cap_nodes || nleaves >= N) {
            st = shg_errf(err, SHG_ELIMIT, "tree grew past its node cap");
            goto out;
        }
        leaf_work *lw = &leaves[b];
        int q = lw->best_q;
        /* partition items in place: yes first, then no */
        int *it = lw->items, n = lw->nitems, ny = 0;
        for (int i = 0; i < n; i++)
            if (g.match[(size_t)it[i] * nq + q]) {
                int t = it[ny];
                it[ny++] = it[i];
                it[i] = t;
            }
        int yes = nnodes++, no = nnodes++;
        nodes[lw->node].question = q;
        nodes[lw->node].yes = yes;
        nodes[lw->node].no = no;
        nodes[yes] = (shg_tree_node){-1, 0, 0, -1};
        nodes[no] = (shg_tree_node){-1, 0, 0, -1};
        leaf_work ly = {yes, it, ny, 0, -1, 0}, ln = {no, it + ny, n - ny, 0, -1, 0};
        pool(d, ly.items, ly.nitems, NULL, 0, 0, 0, tmp, tmp + D, tmp + 2 * D);
        ly.ll = shg_node_ll(D, tmp, tmp + D, tmp + 2 * D, d->floor);
        pool(d, ln.items, ln.nitems, NULL, 0, 0, 0, tmp, tmp + D, tmp + 2 * D);
        ln.ll = shg_node_ll(D, tmp, tmp + D, tmp + 2 * D, d->floor);
        total_ll += ly.ll + ln.ll - lw->ll;
        best_split(&g, &ly);
        best_split(&g, &ln);
        leaves[b] = ly;
        leaves[nleaves++] = ln;
        splits++;
    }
    /* number the leaves in node order (deterministic) and record items */
    {
        shg_tree *t = NULL;
        st = shg_tree_new(nnodes, &t);
        if (st) {
            shg_errf(err, st, "cannot allocate the tree");
            goto out;
        }
        memcpy(t->node, nodes, (size_t)nnodes * sizeof *nodes);
        int next = 0;
        for (int k = 0; k < nnodes; k++)
            if (t->node[k].question < 0)
                t->node[k].leaf = next++;
        t->nleaves = next;
        if (item_leaf)
            for (int i = 0; i < nleaves; i++)
                for (int k = 0; k < leaves[i].nitems; k++)
                    item_leaf[leaves[i].items[k]] = t->node[leaves[i].node].leaf;
        if (rep)
            *rep = (shg_cluster_report){root_occ, 0, total_ll, thr, splits};
        if (rep) {
            pool(d, pool_items, N, NULL, 0, 0, 0, tmp, tmp + D, tmp + 2 * D);
            rep->root_ll = shg_node_ll(D, tmp, tmp + D, tmp + 2 * D, d->floor);
        }
        *out = t;
    }
out:
    free(pool_items);
    free(nodes);
    free(leaves);
    free(g.acc);
    free(g.match);
    free(tmp);
    return st;
}

int shg_tree_find(const shg_tree *t, const shg_qset *qs, const char *ctx)
{
    int k = 0;
    for (int steps = 0; steps <= t->nnodes; steps++) {
        const shg_tree_node *n = &t->node[k];
        if (n->question < 0)
            return n->leaf;
        k = shg_question_match(&qs->q[n->question], ctx) ? n->yes : n->no;
    }
    return -1;
}

shg_status shg_tree_validate(const shg_tree *t, int nq, shg_err *err)
{
    if (t->nnodes < 1 || t->nnodes > SHG_TREE_MAX_NODES)
        return shg_errf(err, SHG_EINVAL, "tree has %d nodes", t->nnodes);
    shg_status st = SHG_OK;
    unsigned char *seen = calloc((size_t)t->nnodes, 1);
    unsigned char *leaf_seen = calloc((size_t)t->nnodes + 1, 1);
    int *stack = malloc((size_t)t->nnodes * sizeof *stack);
    if (!seen || !leaf_seen || !stack) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto out;
    }
    int sp = 0, leaves = 0;
    stack[sp++] = 0;
    while (sp) {
        int k = stack[--sp];
        if (k < 0 || k >= t->nnodes || seen[k]) {
            st = shg_errf(err, SHG_EINVAL, "tree node %d is out of range or reached twice", k);
            goto out;
        }
        seen[k] = 1;
        const shg_tree_node *n = &t->node[k];
        if (n->question < 0) {
            if (n->leaf < 0 || n->leaf >= t->nleaves || leaf_seen[n->leaf]) {
                st = shg_errf(err, SHG_EINVAL, "tree leaf number %d is invalid", n->leaf);
                goto out;
            }
            leaf_seen[n->leaf] = 1;
            leaves++;
        } else {
            if (n->question >= nq) {
                st = shg_errf(err, SHG_EINVAL, "tree node %d asks question %d of %d", k,
                              n->question, nq);
                goto out;
            }
            if (sp + 2 > t->nnodes) {
                st = shg_errf(err, SHG_EINVAL, "tree node %d has too many children", k);
                goto out;
            }
            stack[sp++] = n->yes;
            stack[sp++] = n->no;
        }
    }
    for (int k = 0; k < t->nnodes; k++)
        if (!seen[k]) {
            st = shg_errf(err, SHG_EINVAL, "tree node %d is unreachable", k);
            goto out;
        }
    if (leaves != t->nleaves)
        st = shg_errf(err, SHG_EINVAL, "tree has %d leaves but declares %d", leaves, t->nleaves);
out:
    free(stack);
    free(leaf_seen);
    free(seen);
    return st;
}
