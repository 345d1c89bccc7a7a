/*
 * tree.h - decision-tree context clustering (SPEC 2.4; HTS/HTK style).
 *
 * Items are contexts with the sufficient statistics of a diagonal Gaussian
 * (per-dimension occupancy γ_d, Σγo, Σγo²).  A node's log-likelihood is
 *   L = Σ_d -½ γ_d (1 + log(2π σ_d²)),  σ_d² = max(Σγo²/γ - μ², floor_d),
 * a split's gain is L_yes + L_no - L_node.  Growth is best-first: the leaf
 * with the largest gain is split next, as long as
 *   gain >= α · ½ · K · log Γ_root     (MDL, K = 2·dim parameters per leaf)
 * and both children keep at least min_occ occupancy (dimension 0).  Ties
 * go to the question that comes first in the file.
 *
 * A tree is a binary tree over questions: every context, seen in training
 * or not, follows exactly one path and reaches exactly one leaf.  Trees
 * are immutable after building; thread-safe for readers.
 */
#ifndef SHG_TREE_H
#define SHG_TREE_H

#include "question.h"
#include "shg_status.h"

#define SHG_TREE_MAX_NODES 65535

typedef struct {
    int question; /* index into the question set, -1 for a leaf */
    int yes, no;  /* child node indices (internal nodes) */
    int leaf;     /* leaf index 0..nleaves-1 (leaves), -1 otherwise */
} shg_tree_node;

typedef struct {
    int nnodes;
    int nleaves;
    shg_tree_node *node; /* node 0 is the root */
} shg_tree;

typedef struct {
    int nitems, dim;
    const char *const *ctx; /* item contexts */
    const double *occ;      /* nitems x dim */
    const double *sum;      /* nitems x dim */
    const double *sumsq;    /* nitems x dim */
    const double *floor;    /* dim variance floors (> 0) */
} shg_cluster_data;

typedef struct {
    double mdl_alpha; /* 1 */
    double min_occ;   /* 10 for streams, 5 for durations */
} shg_cluster_opts;

typedef struct {
    double root_occ, root_ll, final_ll, threshold;
    int splits;
} shg_cluster_report;

/* Log-likelihood of a node with the given pooled statistics. */
double shg_node_ll(int dim, const double *occ, const double *sum, const double *sumsq,
                   const double *floor);

/* Build a tree.  item_leaf (nitems, may be NULL) receives each item's leaf. */
shg_status shg_tree_build(const shg_cluster_data *d, const shg_qset *qs,
                          const shg_cluster_opts *o, shg_tree **out, int *item_leaf,
                          shg_cluster_report *rep, shg_err *err);

/* Leaf reached by ctx (always one; -1 only for a malformed tree). */
int shg_tree_find(const shg_tree *t, const shg_qset *qs, const char *ctx);

/* Check structure: indices in range, every node reached once from the
 * root, leaves numbered 0..nleaves-1 exactly once, questions < nq. */
shg_status shg_tree_validate(const shg_tree *t, int nq, shg_err *err);

shg_status shg_tree_new(int nnodes, shg_tree **out);
void shg_tree_free(shg_tree *t);

#endif
