/* train_util.h - shared by the training and model tests: load the shipped
 * question sets and train a model on a corpus simulated in memory. */
#ifndef SHG_TRAIN_UTIL_H
#define SHG_TRAIN_UTIL_H

#include "sim.h"
#include "train.h"

static shg_qset *util_qs[SHG_NSTREAM + 1];

static inline int util_load_questions(void)
{
    if (util_qs[0])
        return 1;
    shg_err e;
    shg_err_clear(&e);
    if (shg_train_load_questions("config/questions", util_qs, &e) != SHG_OK) {
        fprintf(stderr, "cannot load config/questions: %s\n", e.msg);
        return 0;
    }
    return 1;
}

static inline void util_opts(shg_train_opts *o)
{
    shg_train_default_opts(o);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        o->qs[s] = util_qs[s];
}

/* The protocol's training recording for a seed. */
static inline shg_recording *util_train_recording(uint64_t seed, int gestures)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    const char **seq = malloc((size_t)gestures * sizeof *seq);
    shg_sim_train_sequence(seed, gestures, seq);
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_sim_perform(&p, seed * 1000003ULL + 1, seq, gestures, &r, &e);
    free(seq);
    return r;
}

static inline shg_model *util_train_default(shg_train_report *rep)
{
    if (!util_load_questions())
        return NULL;
    shg_recording *r = util_train_recording(1, 100);
    shg_train_opts o;
    util_opts(&o);
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    if (shg_train(&r, 1, &o, &m, rep, &e) != SHG_OK)
        fprintf(stderr, "train: %s\n", e.msg);
    shg_recording_free(r);
    return m;
}

#endif
