/*
 * model_impl.h - the layout of shg_model, shared by model.c (lookup, I/O)
 * and train.c (which builds one).  Private to core: nothing outside core
 * includes it.
 */
#ifndef SHG_MODEL_IMPL_H
#define SHG_MODEL_IMPL_H

#include "model.h"

struct shg_model {
    char version[17];
    double fps; /* frame rate of the training recordings */
    char *meta_json;
    shg_windows win;
    int nseen;
    char (*seen)[SHG_LABEL_MAX];
    int nknown;
    char (*known)[SHG_LABEL_MAX];
    char *known_text;
    shg_qset *qs[SHG_NSTREAM + 1];                   /* last: durations */
    shg_tree *tree[SHG_NSTREAM][SHG_NSTATE];         /* [stream][state] */
    double *mean[SHG_NSTREAM][SHG_NSTATE];           /* nleaves x 27 */
    double *var[SHG_NSTREAM][SHG_NSTATE];
    shg_tree *dtree;
    double *dmean, *dvar;                            /* nleaves x 5 */
    double *dtot;  /* nleaves: variance of a label's whole duration (v3); NULL in v2 files */
    double gv_mean[SHG_NCHAN], gv_var[SHG_NCHAN];    /* global variance pdf per angle */
    shg_shapes *shapes; /* the shape table (v4), NULL: hand-written question sets */
    double contact_work; /* from the training record (shg_model_contact_work), -1: none */
};

/* Fill version (digest of the serialised content), the known-label list
 * from seen + questions and contact_work from the training record.  Called
 * by the trainer and the loader. */
shg_status shg_model_finish(shg_model *m);

#endif
