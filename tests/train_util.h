/* train_util.h - shared by the training and model tests: load the
 * hand-written question sets of the first versions (tests/fixtures/
 * questions: label-name lists over plain contexts, the path of
 * `shigusa train --questions`) and train a model on a corpus simulated in
 * memory, with those question sets or with the shape table's. */
#ifndef SHG_TRAIN_UTIL_H
#define SHG_TRAIN_UTIL_H

#include "shapes.h"
#include "sim.h"
#include "train.h"

static shg_qset *util_qs[SHG_NSTREAM + 1];

static inline int util_load_questions(void)
{
    if (util_qs[0])
        return 1;
    shg_err e;
    shg_err_clear(&e);
    if (shg_train_load_questions("tests/fixtures/questions", util_qs, &e) != SHG_OK) {
        fprintf(stderr, "cannot load tests/fixtures/questions: %s\n", e.msg);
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

/* A model trained on r (freed here). */
/* A model trained on r (freed); keep_penetration as shg_train_opts has it. */
static inline shg_model *util_train_on_kept(shg_recording *r, shg_train_report *rep,
                                            int keep_penetration)
{
    if (!r || !util_load_questions()) {
        shg_recording_free(r);
        return NULL;
    }
    shg_train_opts o;
    util_opts(&o);
    o.keep_penetration = keep_penetration;
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    if (shg_train(&r, 1, &o, &m, rep, &e) != SHG_OK)
        fprintf(stderr, "train: %s\n", e.msg);
    shg_recording_free(r);
    return m;
}

static inline shg_model *util_train_on(shg_recording *r, shg_train_report *rep)
{
    return util_train_on_kept(r, rep, 0);
}

static inline shg_model *util_train_default(shg_train_report *rep)
{
    if (!util_load_questions())
        return NULL;
    return util_train_on(util_train_recording(1, 100), rep);
}

/* Training options with the built-in shape table and its generated
 * questions (as `shigusa train` without --questions); *t and qs[] are new. */
static inline shg_status util_shape_training(shg_train_opts *o, shg_shapes **t, shg_qset *qs[SHG_NSTREAM + 1],
                                 shg_err *e)
{
    shg_train_default_opts(o);
    shg_status st = shg_shapes_builtin(t, e);
    o->shapes = *t;
    return st ? st
              : shg_train_setup(NULL, "config/windows/delta.win", "config/windows/accel.win", o,
                                qs, e);
}

/* A model trained with the shape table on a simulated recording of seq. */
static inline shg_model *util_train_shapes(const char *const *seq, int n, uint64_t seed, shg_err *e)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    shg_recording *r = NULL;
    shg_shapes *t = NULL;
    shg_qset *qs[SHG_NSTREAM + 1] = {0};
    shg_train_opts o;
    shg_model *m = NULL;
    if (util_shape_training(&o, &t, qs, e) == SHG_OK && shg_sim_perform(&p, seed, seq, n, &r, e) == SHG_OK)
        shg_train(&r, 1, &o, &m, NULL, e);
    shg_recording_free(r);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(qs[s]);
    shg_shapes_free(t);
    return m;
}

/* The default model: the shape protocol as `shigusa simulate --seed 1`
 * records it (sim.c: seed 1 * 1000003 + 11), as build/default.shg. */
static inline shg_model *util_train_protocol(shg_err *e)
{
    const char *seq[SHG_SIM_PROTOCOL_GESTURES];
    shg_sim_protocol_sequence(1, SHG_SIM_PROTOCOL_GESTURES, seq);
    return util_train_shapes(seq, SHG_SIM_PROTOCOL_GESTURES, 1000003ULL + 11, e);
}

/* The fist of the simulator before issue 13: thumb CMC, MCP, IP (z, x, y),
 * inside the middle finger and the palm. */
static const double util_old_fist_thumb[9] = {45, -15, 10, 0, 30, 0, 0, 50, 0};

/* The protocol's training recording (seed 1) with the thumb of every g
 * put back at that fist: a corpus that penetrates. */
static inline shg_recording *util_penetrating_recording(void)
{
    shg_recording *r = util_train_recording(1, 100);
    for (int k = 0; r && k < r->nseg; k++)
        if (!strcmp(r->seg[k].label, "g"))
            for (int t = r->seg[k].start; t < r->seg[k].end; t++)
                memcpy(r->frames + (size_t)t * SHG_NCHAN, util_old_fist_thumb,
                       sizeof util_old_fist_thumb);
    return r;
}

#endif
