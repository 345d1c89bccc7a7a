/* train.c - the training pipeline: monomotion -> trimotion -> clustered
 * model (see train.h); the EM engine it runs is em.c.  long-file:
 * the stages (a screen or two each) and shg_train, which holds the
 * model sets they hand on, read best in order in one file. */
#include "train.h"
#include "hand.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "digest.h"
#include "em.h"
#include "model_impl.h"
#include "synth.h"

#define NS SHG_NSTATE
#define NSTR SHG_NSTREAM
#define SD SHG_STREAM_DIM
#define SS SHG_STREAM_STATIC

#define GV_RUN 6 /* segments per global-variance run */
#define SPLIT_MAX 600 /* longer segments are split uniformly (the search is O(n^2)) */

void shg_train_default_opts(shg_train_opts *o)
{
    memset(o, 0, sizeof *o);
    shg_windows_default(&o->win);
    o->var_floor = 0.01;
    o->dur_floor = 1.0;
    o->mdl_alpha = 1.0;
    o->min_occ = 10;
    o->min_occ_dur = 5;
    o->band = 20;
    o->kmeans_iter = 10;
    o->bw_iter = 10;
    o->embed_iter = 5;
    o->tri_iter = 2;
    o->tied_iter = 2;
    o->tol = 1e-4;
}

shg_status shg_train_setup(const char *qdir, const char *delta, const char *accel,
                           shg_train_opts *o, shg_qset *qs[SHG_NSTREAM + 1], shg_err *err)
{
    shg_status st = shg_windows_load(&o->win, delta, accel, err);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        qs[s] = NULL;
    if (!st && qdir)
        st = shg_train_load_questions(qdir, qs, err);
    else if (!st && !o->shapes)
        st = shg_errf(err, SHG_EINVAL, "training needs question sets or a shape table");
    for (int s = 0; !st && !qdir && s <= SHG_NSTREAM; s++)
        st = shg_shapes_questions(s, &qs[s], err);
    for (int s = 0; !st && s <= SHG_NSTREAM; s++)
        o->qs[s] = qs[s];
    return st;
}

shg_status shg_train_load_questions(const char *dir, shg_qset *qs[SHG_NSTREAM + 1], shg_err *err)
{
    for (int s = 0; s <= SHG_NSTREAM; s++)
        qs[s] = NULL;
    for (int s = 0; s <= SHG_NSTREAM; s++) { /* a file per finger stream, then durations */
        char path[4096];
        snprintf(path, sizeof path, "%s/%s.hed", dir, s < SHG_NSTREAM ? shg_finger_name(s) : "dur");
        shg_status st = shg_qset_load(path, &qs[s], err);
        if (st) {
            for (int k = 0; k < s; k++) {
                shg_qset_free(qs[k]);
                qs[k] = NULL;
            }
            return st;
        }
    }
    return SHG_OK;
}

void shg_corpus_digest(shg_recording *const *recs, int n, char out[17])
{
    uint64_t h = SHG_FNV1A64_INIT;
    for (int r = 0; r < n; r++) {
        const shg_recording *x = recs[r];
        int32_t hdr[2] = {x->nframes, x->nseg};
        h = shg_fnv1a64(h, hdr, sizeof hdr);
        h = shg_fnv1a64(h, &x->fps, sizeof x->fps);
        h = shg_fnv1a64(h, x->frames, (size_t)x->nframes * SHG_NCHAN * sizeof(double));
        for (int i = 0; i < x->nseg; i++) {
            h = shg_fnv1a64(h, x->seg[i].label, strlen(x->seg[i].label) + 1);
            int32_t se[2] = {x->seg[i].start, x->seg[i].end};
            h = shg_fnv1a64(h, se, sizeof se);
        }
    }
    snprintf(out, 17, "%016llx", (unsigned long long)h);
}


/* ---- stages ------------------------------------------------------------ */

typedef struct {
    const shg_train_opts *o;
    shg_train_report *rep;
    shg_em_seq *seq;
    int nseq;
    double *floor;
    double *gvar; /* global variance per feature */
    shg_em_ws ws;
} trainer;

static int cancelled(const trainer *tr)
{
    return tr->o->cancel && atomic_load(tr->o->cancel);
}

static void report(trainer *tr, const char *stage, int iter, double llpf)
{
    shg_train_report *rp = tr->rep;
    if (rp->nsteps < (int)(sizeof rp->step / sizeof rp->step[0])) {
        shg_train_step *st = &rp->step[rp->nsteps++];
        snprintf(st->stage, sizeof st->stage, "%s", stage);
        st->iter = iter;
        st->ll_per_frame = llpf;
    }
    if (tr->o->progress)
        tr->o->progress(tr->o->progress_ctx, stage, iter, llpf);
}

/* Isolated Viterbi of one segment through the 5 states of its unit; the
 * state of each frame goes to q.  Returns 0 if the segment is too short. */
static int viterbi_segment(const shg_em_mset *M, const shg_em_seq *S, int k, int *q, double *delta,
                           int *bp)
{
    int t0 = S->start[k], n = S->end[k] - t0, u = S->unit[k];
    if (n < NS)
        return 0;
    for (int t = 0; t < n; t++) {
        const double *o = S->o + (size_t)(t0 + t) * SHG_NFEAT;
        unsigned v = S->valid[t0 + t];
        for (int i = 0; i < NS; i++) {
            double best = -INFINITY;
            int arg = -1;
            if (t == 0) {
                if (i == 0)
                    best = 0, arg = 0;
            } else {
                double a1 = delta[(t - 1) * NS + i] + log(M->aself[u * NS + i]);
                double a2 = i > 0 ? delta[(t - 1) * NS + i - 1] + log(1 - M->aself[u * NS + i - 1])
                                  : -INFINITY;
                if (a1 >= a2)
                    best = a1, arg = i;
                else
                    best = a2, arg = i - 1;
            }
            /* a state can only be reached if the remaining frames fit the rest */
            if (best != -INFINITY && i <= t && NS - 1 - i <= n - 1 - t)
                delta[t * NS + i] = best + shg_em_state_ll(M, u, i, o, v);
            else
                delta[t * NS + i] = -INFINITY;
            bp[t * NS + i] = arg;
        }
    }
    int i = NS - 1;
    for (int t = n - 1; t >= 0; t--) {
        q[t] = i;
        i = bp[t * NS + i];
    }
    return 1;
}

/* Within-run squared error of the statics over frames [a, b), from prefix
 * sums c1 (per channel) and c2 (of squares). */
static double run_sse(const double *c1, const double *c2, int a, int b)
{
    double m2 = 0;
    for (int c = 0; c < SHG_NCHAN; c++) {
        double d = c1[(size_t)b * SHG_NCHAN + c] - c1[(size_t)a * SHG_NCHAN + c];
        m2 += d * d;
    }
    return c2[b] - c2[a] - m2 / (b - a);
}

/* A forward-backward pass returned NAN: memory ran out, or the numbers
 * did (a likelihood that is not a number). */
static shg_status fb_failed(shg_em_ws *ws, const char *stage, shg_err *err)
{
    if (ws->oom) {
        ws->oom = 0;
        return shg_errf(err, SHG_ENOMEM, "out of memory in %s", stage);
    }
    return shg_errf(err, SHG_EINVAL,
                    "%s: the likelihood is not a number; the recordings hold values the "
                    "models cannot represent (check that the angles are in degrees)",
                    stage);
}

/* Optimal split of frames [t0, t0+n) into NS contiguous runs (each >= 1
 * frame) minimising the total within-run squared error of the static
 * features, by dynamic programming over run ends: O(n^2 NS) per segment.
 * q receives the run of each frame; cost and arg are n x NS scratch. */
static int split_segment(const shg_em_seq *S, int t0, int n, int *q, double *cost, int *arg)
{
    /* prefix sums of the statics and of their squares */
    double *c1 = malloc((size_t)(n + 1) * SHG_NCHAN * sizeof *c1);
    double *c2 = malloc((size_t)(n + 1) * sizeof *c2);
    if (!c1 || !c2) {
        free(c1);
        free(c2);
        return 0;
    }
    memset(c1, 0, SHG_NCHAN * sizeof *c1);
    c2[0] = 0;
    for (int t = 0; t < n; t++) {
        const double *o = S->o + (size_t)(t0 + t) * SHG_NFEAT;
        double sq = 0;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double v = o[shg_feat_of_channel(c, 0)];
            c1[(size_t)(t + 1) * SHG_NCHAN + c] = c1[(size_t)t * SHG_NCHAN + c] + v;
            sq += v * v;
        }
        c2[t + 1] = c2[t] + sq;
    }
    /* cost[e*NS + j]: best cost of frames [0, e+1) in runs 0..j, run j ending at e */
    for (int e = 0; e < n; e++)
        for (int j = 0; j < NS; j++) {
            double best = INFINITY;
            int ba = -1;
            if (j == 0) {
                best = run_sse(c1, c2, 0, e + 1);
                ba = -1;
            } else {
                for (int b = j - 1; b < e; b++) { /* run j-1 ends at b */
                    double cb = cost[b * NS + j - 1];
                    if (cb == INFINITY)
                        continue;
                    double v = cb + run_sse(c1, c2, b + 1, e + 1);
                    if (v < best)
                        best = v, ba = b;
                }
            }
            if (e < j)
                best = INFINITY;
            cost[e * NS + j] = best;
            arg[e * NS + j] = ba;
        }
    /* the chain of run ends must be a valid split (costs that are not
     * finite leave it broken); else fall back to the uniform split */
    int ok = isfinite(cost[(n - 1) * NS + NS - 1]);
    for (int e = n - 1, j = NS - 1; ok && j > 0; j--) {
        int b = arg[e * NS + j];
        ok = b >= j - 1 && b < e;
        e = b;
    }
    if (ok) {
        int e = n - 1;
        for (int j = NS - 1; j >= 0; j--) {
            int b = j ? arg[e * NS + j] : -1;
            for (int t = b + 1; t <= e; t++)
                q[t] = j;
            e = b;
        }
    } else {
        for (int t = 0; t < n; t++)
            q[t] = (int)((long)t * NS / n);
    }
    free(c1);
    free(c2);
    return 1;
}

/* Accumulate segment k aligned hard to states q[0..n): each frame with
 * weight 1, each step a self-loop or an exit. */
static void add_alignment(shg_em_accum *A, const shg_em_mset *M, const shg_em_seq *S, int k, const int *q)
{
    int t0 = S->start[k], n = S->end[k] - t0, u = S->unit[k];
    for (int t = 0; t < n; t++) {
        shg_em_add_frame(A, M, u, q[t], S->o + (size_t)(t0 + t) * SHG_NFEAT, S->valid[t0 + t], 1.0);
        if (t + 1 < n) {
            if (q[t + 1] == q[t])
                A->self[u * NS + q[t]] += 1;
            else
                A->exit[u * NS + q[t]] += 1;
        }
    }
}

static shg_status stage_mono(trainer *tr, shg_em_mset *M, shg_em_accum *A, shg_err *err)
{
    const shg_train_opts *o = tr->o;
    shg_status st = SHG_OK;
    int maxn = 0;
    for (int r = 0; r < tr->nseq; r++)
        for (int k = 0; k < tr->seq[r].nseg; k++) {
            int n = tr->seq[r].end[k] - tr->seq[r].start[k];
            maxn = n > maxn ? n : maxn;
        }
    int *q = malloc((size_t)maxn * sizeof *q), *qold = NULL;
    double *delta = malloc((size_t)maxn * NS * sizeof *delta);
    int *bp = malloc((size_t)maxn * NS * sizeof *bp);
    size_t nal = 0;
    for (int r = 0; r < tr->nseq; r++)
        nal += (size_t)tr->seq[r].T;
    qold = malloc(nal * sizeof *qold);
    if (!q || !delta || !bp || !qold) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto out;
    }
    /* initial segmentation of every labelled segment into 5 runs */
    shg_em_accum_zero(A, M);
    double frames = 0;
    for (int r = 0; r < tr->nseq; r++) {
        shg_em_seq *S = &tr->seq[r];
        for (int k = 0; k < S->nseg; k++) {
            int t0 = S->start[k], n = S->end[k] - t0;
            if (n < NS)
                continue;
            if (o->init_uniform || n > SPLIT_MAX) {
                for (int t = 0; t < n; t++)
                    q[t] = t * NS / n;
            } else if (!split_segment(S, t0, n, q, delta, bp)) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                goto out;
            }
            add_alignment(A, M, S, k, q);
            frames += n;
        }
    }
    /* every unit must have data */
    for (int u = 0; u < M->nunit; u++)
        for (int i = 0; i < NS; i++) {
            int id = M->pdf[((size_t)u * NS + (size_t)i) * NSTR];
            if (A->a[0].occ[(size_t)id * 3] < 1) {
                st = shg_errf(err, SHG_EINVAL,
                              "a label has no segment of %d frames or more; every label needs at "
                              "least one to initialise its 5 states",
                              NS);
                goto out;
            }
        }
    shg_em_mstep(M, A, tr->floor, 1);
    /* flat-start variances: with one shared (global) variance the first
     * Viterbi pass assigns frames to the nearest state mean, so a state that
     * straddles two poses in the uniform split cannot keep them by growing
     * its variance (a k-means local optimum otherwise) */
    for (int s = 0; s < NSTR; s++)
        for (int id = 0; id < M->p[s].n; id++) {
            memcpy(M->p[s].var + (size_t)id * SD, tr->gvar + s * SD, SD * sizeof(double));
            shg_em_pool_refresh(&M->p[s], id);
        }
    report(tr, "mono-init", 0, NAN);
    /* segmental k-means */
    for (size_t x = 0; x < nal; x++)
        qold[x] = -1;
    for (int it = 1; it <= o->kmeans_iter; it++) {
        if (cancelled(tr)) {
            st = shg_errf(err, SHG_ECANCELED, "training cancelled");
            goto out;
        }
        shg_em_accum_zero(A, M);
        int changed = 0;
        size_t base = 0;
        double ll = 0;
        frames = 0;
        for (int r = 0; r < tr->nseq; r++) {
            shg_em_seq *S = &tr->seq[r];
            for (int k = 0; k < S->nseg; k++) {
                if (!viterbi_segment(M, S, k, q, delta, bp))
                    continue;
                int t0 = S->start[k], n = S->end[k] - t0;
                ll += delta[(n - 1) * NS + NS - 1];
                frames += n;
                for (int t = 0; t < n; t++) {
                    size_t at = base + (size_t)(t0 + t);
                    if (qold[at] != q[t])
                        changed++;
                    qold[at] = q[t];
                }
                add_alignment(A, M, S, k, q);
            }
            base += (size_t)S->T;
        }
        shg_em_mstep(M, A, tr->floor, 1);
        report(tr, "mono-kmeans", it, ll / frames);
        if (!changed)
            break;
    }
    /* isolated Baum-Welch */
    double prev = -INFINITY;
    for (int it = 1; it <= o->bw_iter; it++) {
        if (cancelled(tr)) {
            st = shg_errf(err, SHG_ECANCELED, "training cancelled");
            goto out;
        }
        shg_em_accum_zero(A, M);
        for (int r = 0; r < tr->nseq; r++) {
            shg_em_seq *S = &tr->seq[r];
            double *keep = S->dur;
            S->dur = NULL;
            for (int k = 0; k < S->nseg; k++) {
                if (S->end[k] - S->start[k] < NS)
                    continue;
                double ll = shg_em_fb(M, S, k, k + 1, S->start[k], S->end[k], 0, A, &tr->ws);
                if (isnan(ll)) {
                    S->dur = keep;
                    st = fb_failed(&tr->ws, "mono-bw", err);
                    goto out;
                }
            }
            S->dur = keep;
        }
        double llpf = A->ll / A->frames;
        shg_em_mstep(M, A, tr->floor, 1);
        report(tr, "mono-bw", it, llpf);
        if (llpf - prev < o->tol)
            break;
        prev = llpf;
    }
out:
    free(q);
    free(qold);
    free(delta);
    free(bp);
    return st;
}

/* Embedded re-estimation over whole recordings. */
static shg_status stage_embedded(trainer *tr, shg_em_mset *M, shg_em_accum *A, const char *name, int iters,
                                 int final_estep, shg_err *err)
{
    double prev = -INFINITY;
    for (int it = 1; it <= iters + (final_estep ? 1 : 0); it++) {
        if (cancelled(tr))
            return shg_errf(err, SHG_ECANCELED, "training cancelled");
        shg_em_accum_zero(A, M);
        tr->rep->skipped = 0;
        for (int r = 0; r < tr->nseq; r++) {
            shg_em_seq *S = &tr->seq[r];
            double ll = shg_em_fb(M, S, 0, S->nseg, 0, S->T, tr->o->band, A, &tr->ws);
            if (isnan(ll))
                return fb_failed(&tr->ws, name, err);
            S->ok = ll != -INFINITY;
            if (!S->ok)
                tr->rep->skipped++;
        }
        if (A->frames <= 0)
            return shg_errf(err, SHG_EINVAL,
                            "no recording can be aligned with its labels (each segment needs at "
                            "least %d frames within the band)",
                            NS);
        double llpf = A->ll / A->frames;
        if (final_estep && it == iters + 1) /* statistics only, parameters kept */
            break;
        shg_em_mstep(M, A, tr->floor, 1);
        report(tr, name, it, llpf);
        if (llpf - prev < tr->o->tol && !final_estep)
            break;
        prev = llpf;
    }
    return SHG_OK;
}

/* ---- labels and contexts ----------------------------------------------- */

typedef struct {
    int n, cap;
    char (*s)[SHG_CONTEXT_MAX];
} strtab;

static int strtab_find_add(strtab *t, const char *s)
{
    for (int i = 0; i < t->n; i++)
        if (!strcmp(t->s[i], s))
            return i;
    if (t->n == t->cap) {
        int nc = t->cap ? t->cap * 2 : 64;
        void *p = realloc(t->s, (size_t)nc * sizeof *t->s);
        if (!p)
            return -1;
        t->s = p;
        t->cap = nc;
    }
    snprintf(t->s[t->n], SHG_CONTEXT_MAX, "%s", s);
    return t->n++;
}

static shg_qset *qset_copy(const shg_qset *q)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 24);
    shg_qset *out = NULL;
    if (shg_qset_write(q, &b) == SHG_OK)
        shg_qset_parse(b.data, b.len, &out, NULL);
    shg_dbuf_clear(&b);
    return out;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ---- the pipeline ------------------------------------------------------ */

/* With a shape table every label must be one of its shapes: the trees
 * answer their questions from the shapes' states. */
static shg_status check_labels(const shg_shapes *sh, shg_recording *const *recs, int n,
                               shg_err *err)
{
    if (!sh)
        return SHG_OK;
    enum { SHOW = 8 };
    char bad[SHOW][SHG_LABEL_MAX];
    int nbad = 0, more = 0;
    for (int r = 0; r < n; r++)
        for (int k = 0; k < recs[r]->nseg; k++) {
            const char *l = recs[r]->seg[k].label;
            int dup = 0;
            for (int i = 0; i < nbad; i++)
                dup |= !strcmp(bad[i], l);
            if (shg_shapes_find(sh, l) || dup)
                continue;
            if (nbad < SHOW)
                snprintf(bad[nbad++], SHG_LABEL_MAX, "%s", l);
            else
                more = 1;
        }
    if (!nbad)
        return SHG_OK;
    char list[SHOW * (SHG_LABEL_MAX + 3) + 8];
    size_t o = 0;
    for (int i = 0; i < nbad; i++)
        o += (size_t)snprintf(list + o, sizeof list - o, "%s'%s'", i ? " " : "", bad[i]);
    return shg_errf(err, SHG_EINVAL,
                    "label%s %s%s %s not in the shape table; name each recorded shape after a "
                    "shape of the table (GET /v1/shapes, docs/hand-shapes.md) or add it to the "
                    "table (config/shapes.txt)",
                    nbad > 1 ? "s" : "", list, more ? " and more" : "", nbad > 1 ? "are" : "is");
}

/* shg_recording_check, the error naming recording r. */
static shg_status check_recording(const shg_recording *x, int r, shg_err *err)
{
    shg_status st = shg_recording_check(x, err);
    if (st) {
        char what[32];
        snprintf(what, sizeof what, "recording %d", r);
        shg_err_prefix(err, what);
    }
    return st;
}

/* The clean stage (clean.h): *use[r] is recs[r], or a cleaned copy where
 * recs[r] penetrates (*use NULL: nothing did, recs is used).  Recordings
 * are checked first (the solver runs forward kinematics on their angles). */
static shg_status stage_clean(trainer *tr, shg_recording *const *recs, int n,
                              shg_recording ***use, shg_err *err)
{
    *use = NULL;
    if (tr->o->keep_penetration)
        return SHG_OK;
    shg_recording **u = calloc((size_t)n, sizeof *u);
    if (!u)
        return shg_errf(err, SHG_ENOMEM, "out of memory during training");
    shg_status st = SHG_OK;
    int any = 0;
    for (int r = 0; r < n && !st; r++) {
        const shg_recording *x = recs[r];
        if ((st = check_recording(x, r, err)))
            break;
        shg_recording *c = NULL;
        if ((st = shg_recording_new(x->nframes, x->nseg, x->fps, &c))) {
            st = shg_errf(err, st, "out of memory during training");
            break;
        }
        memcpy(c->frames, x->frames, (size_t)x->nframes * SHG_NCHAN * sizeof *c->frames);
        if (x->nseg)
            memcpy(c->seg, x->seg, (size_t)x->nseg * sizeof *c->seg);
        shg_clean_stats cs = {0};
        st = shg_recording_clean(c, &tr->o->win, tr->o->cancel, &cs, err);
        if (st == SHG_ELIMIT) { /* not a hand's motion: trained on as it is */
            cs = (shg_clean_stats){.not_cleaned = 1};
            shg_err_clear(err);
            st = SHG_OK;
        } else if (st) {
            char what[32];
            snprintf(what, sizeof what, "cleaning recording %d", r);
            shg_err_prefix(err, what);
            shg_recording_free(c);
            break;
        }
        shg_recording_clean_add(&tr->rep->clean, &cs);
        if (cs.penetrating && !cs.not_cleaned) {
            u[r] = c;
            any = 1;
        } else {
            shg_recording_free(c);
            u[r] = recs[r];
        }
    }
    if (st || !any) {
        for (int r = 0; r < n; r++)
            if (u[r] != recs[r])
                shg_recording_free(u[r]);
        free(u);
        return st;
    }
    report(tr, "clean", 0, NAN);
    *use = u;
    return SHG_OK;
}

/* Features, labels and contexts of every recording, checked. */
static shg_status stage_sequences(trainer *tr, shg_recording *const *recs, int n, strtab *labels,
                                  strtab *ctxs, shg_err *err)
{
    shg_status st = SHG_OK;
    if ((st = check_labels(tr->o->shapes, recs, n, err)))
        return st;
    for (int r = 0; r < n; r++) {
        const shg_recording *x = recs[r];
        shg_em_seq *S = &tr->seq[r];
        if (x->nseg < 1) {
            st = shg_errf(err, SHG_EINVAL, "recording %d has no labels", r);
            return st;
        }
        if ((st = check_recording(x, r, err)))
            return st;
        if (x->fps != recs[0]->fps) {
            st = shg_errf(err, SHG_EINVAL,
                          "recording %d is at %g fps but recording 0 at %g; a model is trained "
                          "at one frame rate",
                          r, x->fps, recs[0]->fps);
            return st;
        }
        S->T = x->nframes;
        S->nseg = x->nseg;
        S->o = malloc((size_t)S->T * SHG_NFEAT * sizeof *S->o);
        S->valid = malloc((size_t)S->T);
        S->start = malloc((size_t)S->nseg * sizeof(int));
        S->end = malloc((size_t)S->nseg * sizeof(int));
        S->label = malloc((size_t)S->nseg * sizeof(int));
        S->ctx = malloc((size_t)S->nseg * sizeof(int));
        S->unit = malloc((size_t)S->nseg * sizeof(int));
        S->dur = malloc((size_t)S->nseg * NS * sizeof(double));
        if (!S->o || !S->valid || !S->start || !S->end || !S->label || !S->ctx || !S->unit ||
            !S->dur)
            return shg_errf(err, SHG_ENOMEM, "out of memory during training");
        shg_features(&tr->o->win, x->frames, S->T, S->o, S->valid);
        for (int k = 0; k < S->nseg; k++) {
            S->start[k] = x->seg[k].start;
            S->end[k] = x->seg[k].end;
            if ((S->label[k] = strtab_find_add(labels, x->seg[k].label)) < 0)
                return shg_errf(err, SHG_ENOMEM, "out of memory during training");
            char ctx[SHG_CONTEXT_MAX];
            const shg_shapes *sh = tr->o->shapes;
            if (sh)
                shg_shape_context(k > 0 ? shg_shapes_find(sh, x->seg[k - 1].label) : NULL,
                                  shg_shapes_find(sh, x->seg[k].label),
                                  k + 1 < S->nseg ? shg_shapes_find(sh, x->seg[k + 1].label) : NULL,
                                  ctx);
            else
                shg_context_make(k > 0 ? x->seg[k - 1].label : NULL, x->seg[k].label,
                                 k + 1 < S->nseg ? x->seg[k + 1].label : NULL, ctx);
            if ((S->ctx[k] = strtab_find_add(ctxs, ctx)) < 0)
                return shg_errf(err, SHG_ENOMEM, "out of memory during training");
        }
        tr->rep->frames += S->T;
        tr->rep->segments += S->nseg;
    }
    return SHG_OK;
}

/* The global variance of every feature, and the variance floors from it. */
static void stage_floors(trainer *tr, int n)
{
    double cnt[SHG_NFEAT] = {0}, s1[SHG_NFEAT] = {0}, s2[SHG_NFEAT] = {0};
    for (int r = 0; r < n; r++) {
        shg_em_seq *S = &tr->seq[r];
        for (int t = 0; t < S->T; t++)
            for (int d = 0; d < SHG_NFEAT; d++) {
                int w = (d % SD) / SS;
                if (!(S->valid[t] & (1u << w)))
                    continue;
                double v = S->o[(size_t)t * SHG_NFEAT + d];
                cnt[d]++;
                s1[d] += v;
                s2[d] += v * v;
            }
    }
    for (int d = 0; d < SHG_NFEAT; d++) {
        double gv = cnt[d] > 1 ? s2[d] / cnt[d] - (s1[d] / cnt[d]) * (s1[d] / cnt[d]) : 1;
        double f = tr->o->var_floor * gv;
        tr->floor[d] = f > 1e-6 ? f : 1e-6;
        tr->gvar[d] = gv > tr->floor[d] ? gv : tr->floor[d];
    }
}

/* Per-angle variance within every run of GV_RUN consecutive labelled
 * segments (the paper's request is 6 gestures), its mean and variance over
 * all runs: the model's global-variance pdf. */
static void stage_gv(shg_recording *const *recs, int n, shg_model *m)
{
    double s1[SHG_NCHAN] = {0}, s2[SHG_NCHAN] = {0};
    int runs = 0;
    for (int r = 0; r < n; r++) {
        const shg_recording *x = recs[r];
        int nrun = x->nseg > GV_RUN ? x->nseg - GV_RUN + 1 : 1;
        for (int k = 0; k < nrun; k++) {
            int a = x->seg[k].start;
            int b = x->seg[k + GV_RUN <= x->nseg ? k + GV_RUN - 1 : x->nseg - 1].end;
            for (int c = 0; c < SHG_NCHAN; c++) {
                double m1 = 0, m2 = 0;
                for (int t = a; t < b; t++)
                    m1 += x->frames[(size_t)t * SHG_NCHAN + c];
                m1 /= b - a;
                for (int t = a; t < b; t++) {
                    double e = x->frames[(size_t)t * SHG_NCHAN + c] - m1;
                    m2 += e * e;
                }
                m2 /= b - a;
                s1[c] += m2;
                s2[c] += m2 * m2;
            }
            runs++;
        }
    }
    for (int c = 0; c < SHG_NCHAN; c++) {
        double mu = s1[c] / runs, v = s2[c] / runs - mu * mu;
        mu = mu > 1e-6 ? mu : 1e-6;
        double fl = 0.01 * mu * mu + 1e-9;
        m->gv_mean[c] = mu;
        m->gv_var[c] = v > fl ? v : fl;
    }
}

/* s into a JSON string: printable ASCII only, no quote or backslash */
static void put_plain(shg_dbuf *b, const char *s)
{
    for (const char *c = s; *c; c++)
        if ((unsigned char)*c >= 0x20 && *c != '"' && *c != '\\' && (unsigned char)*c < 0x7f)
            shg_dbuf_add(b, c, 1);
}

/* The training record stored in the model (corpus, options, the
 * log-likelihood of every step), as a new JSON string; NULL when memory
 * ran out. */
static char *training_record(const trainer *tr, shg_recording *const *recs, int n,
                             const strtab *labels, const strtab *ctxs)
{
    char digest[17], when[32];
    shg_corpus_digest(recs, n, digest);
    time_t now = time(NULL);
    struct tm tmv;
    gmtime_r(&now, &tmv);
    strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tmv);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_printf(&b, "{\"trained_at\":\"%s\",\"corpus\":\"", when);
    put_plain(&b, tr->o->corpus_name ? tr->o->corpus_name : "");
    shg_dbuf_puts(&b, "\"");
    if (tr->o->job) {
        shg_dbuf_puts(&b, ",\"job\":\"");
        put_plain(&b, tr->o->job);
        shg_dbuf_puts(&b, "\"");
    }
    if (tr->o->recording_ids) {
        shg_dbuf_puts(&b, ",\"recording_ids\":[");
        for (int i = 0; i < tr->o->nrecording_ids; i++) {
            shg_dbuf_puts(&b, i ? ",\"" : "\"");
            put_plain(&b, tr->o->recording_ids[i]);
            shg_dbuf_puts(&b, "\"");
        }
        shg_dbuf_puts(&b, "]");
    }
    shg_dbuf_printf(&b,
                    ",\"corpus_digest\":\"%s\",\"recordings\":%d,\"frames\":%d,"
                    "\"segments\":%d,\"contexts\":%d,\"skipped_recordings\":%d,\"labels\":{",
                    digest, n, tr->rep->frames, tr->rep->segments, ctxs->n, tr->rep->skipped);
    for (int l = 0; l < labels->n; l++) {
        int cnt = 0;
        for (int r = 0; r < n; r++)
            for (int k = 0; k < tr->seq[r].nseg; k++)
                cnt += tr->seq[r].label[k] == l;
        shg_dbuf_printf(&b, "%s\"%s\":%d", l ? "," : "", labels->s[l], cnt);
    }
    shg_dbuf_printf(&b,
                    "},\"options\":{\"windows\":[[1],[%g,%g,%g],[%g,%g,%g]],"
                    "\"var_floor\":%g,\"dur_floor\":%g,\"mdl_alpha\":%g,\"min_occ\":%g,"
                    "\"min_occ_dur\":%g,\"band\":%d,\"keep_penetration\":%s},"
                    "\"cleaned\":{\"penetrating_frames\":%ld,\"moved_frames\":%ld,"
                    "\"deepest_mm\":%.3f,\"largest_change_deg\":%.3f,"
                    "\"recordings_not_cleaned\":%d},\"contact_work_per_frame\":%.3f,"
                    "\"seconds\":%.3f,"
                    "\"steps\":[",
                    tr->o->win.w[1][0], tr->o->win.w[1][1], tr->o->win.w[1][2], tr->o->win.w[2][0],
                    tr->o->win.w[2][1], tr->o->win.w[2][2], tr->o->var_floor, tr->o->dur_floor, tr->o->mdl_alpha,
                    tr->o->min_occ, tr->o->min_occ_dur, tr->o->band,
                    tr->o->keep_penetration ? "true" : "false", tr->rep->clean.penetrating,
                    tr->rep->clean.moved, tr->rep->clean.deepest, tr->rep->clean.largest,
                    tr->rep->clean.not_cleaned, tr->rep->contact_work, tr->rep->seconds);
    int first = 1;
    for (int k = 0; k < tr->rep->nsteps; k++) {
        if (isnan(tr->rep->step[k].ll_per_frame))
            continue;
        shg_dbuf_printf(&b, "%s{\"stage\":\"%s\",\"iter\":%d,\"ll_per_frame\":%.6f}",
                        first ? "" : ",", tr->rep->step[k].stage, tr->rep->step[k].iter,
                        tr->rep->step[k].ll_per_frame);
        first = 0;
    }
    shg_dbuf_puts(&b, "]}");
    if (b.status) {
        shg_dbuf_clear(&b);
        return NULL;
    }
    return shg_dbuf_take(&b, NULL);
}

/* C. One tree per finger stream and state, from the per-context statistics
 * of the last E-step (A), and the duration tree from the state occupancies
 * of each context's instances; *leaf_of / *dleaf map contexts to leaves.
 * Everything made is the caller's to free, also on failure. */
static shg_status stage_cluster(trainer *tr, const strtab *ctxs, const shg_em_accum *A,
                                shg_tree *trees[NSTR][NS], int *leaf_of[NSTR][NS],
                                shg_tree **dtree, int **dleaf, double **dstat, shg_err *err)
{
    shg_status st = SHG_OK;
    int nc = ctxs->n;
    const char **cn = malloc((size_t)nc * sizeof *cn);
    double *occ = malloc((size_t)nc * SD * sizeof *occ);
    if (!cn || !occ) {
        free(cn);
        free(occ);
        return shg_errf(err, SHG_ENOMEM, "out of memory during training");
    }
    for (int c = 0; c < nc; c++)
        cn[c] = ctxs->s[c];
    double *sum = malloc((size_t)nc * SD * sizeof *sum), *sq = malloc((size_t)nc * SD * sizeof *sq);
    if (!sum || !sq) {
        free(cn), free(occ), free(sum), free(sq);
        return shg_errf(err, SHG_ENOMEM, "out of memory during training");
    }
    shg_cluster_opts co = {tr->o->mdl_alpha, tr->o->min_occ};
    for (int s = 0; s < NSTR && !st; s++)
        for (int i = 0; i < NS && !st; i++) {
            for (int c = 0; c < nc; c++) {
                int id = c * NS + i;
                for (int d = 0; d < SD; d++) {
                    occ[(size_t)c * SD + d] = A->a[s].occ[(size_t)id * 3 + d / SS];
                    sum[(size_t)c * SD + d] = A->a[s].sum[(size_t)id * SD + d];
                    sq[(size_t)c * SD + d] = A->a[s].sq[(size_t)id * SD + d];
                }
            }
            shg_cluster_data cd = {nc, SD, cn, occ, sum, sq, tr->floor + s * SD};
            leaf_of[s][i] = malloc((size_t)nc * sizeof(int));
            if (!leaf_of[s][i]) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                break;
            }
            shg_cluster_report cr;
            st = shg_tree_build(&cd, tr->o->qs[s], &co, &trees[s][i], leaf_of[s][i], &cr, err);
        }
    /* duration statistics: per context, per state, instances */
    (*dstat) = calloc((size_t)nc * NS * 3, sizeof *(*dstat)); /* n, sum, sumsq */
    if (!st && !(*dstat))
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
    if (!st) {
        for (int r = 0; r < tr->nseq; r++) {
            shg_em_seq *S = &tr->seq[r];
            if (!S->ok)
                continue;
            for (int k = 0; k < S->nseg; k++)
                for (int i = 0; i < NS; i++) {
                    double d = S->dur[(size_t)k * NS + i];
                    double *x = (*dstat) + ((size_t)S->ctx[k] * NS + (size_t)i) * 3;
                    x[0] += 1, x[1] += d, x[2] += d * d;
                }
        }
        double dfl[SHG_NSTATE];
        for (int i = 0; i < NS; i++)
            dfl[i] = tr->o->dur_floor;
        for (int c = 0; c < nc; c++)
            for (int i = 0; i < NS; i++) {
                const double *x = (*dstat) + ((size_t)c * NS + (size_t)i) * 3;
                occ[(size_t)c * NS + i] = x[0];
                sum[(size_t)c * NS + i] = x[1];
                sq[(size_t)c * NS + i] = x[2];
            }
        shg_cluster_data cd = {nc, NS, cn, occ, sum, sq, dfl};
        shg_cluster_opts dco = {tr->o->mdl_alpha, tr->o->min_occ_dur};
        (*dleaf) = malloc((size_t)nc * sizeof *(*dleaf));
        if (!(*dleaf))
            st = shg_errf(err, SHG_ENOMEM, "out of memory");
        else
            st = shg_tree_build(&cd, tr->o->qs[NSTR], &dco, dtree, (*dleaf), NULL, err);
    }
    free(cn);
    free(occ);
    free(sum);
    free(sq);
    if (st)
        return st;
    report(tr, "cluster", 0, NAN);
    return SHG_OK;
}

/* The duration pdfs of the model: each state's occupancy in the final
 * E-step, pooled per leaf of the duration tree (taken over into m). */
static shg_status model_durations(const trainer *tr, shg_model *m, shg_tree **dtree,
                                  const int *dleaf)
{
    int DL = (*dtree)->nleaves;
    m->dtree = *dtree; /* taken over */
    *dtree = NULL;
    m->dmean = calloc((size_t)DL * NS, sizeof(double));
    m->dvar = calloc((size_t)DL * NS, sizeof(double));
    m->dtot = calloc((size_t)DL, sizeof(double));
    double *cnt = calloc((size_t)DL * NS, sizeof(double));
    double *tsum = calloc((size_t)DL, sizeof(double));
    if (!m->dmean || !m->dvar || !m->dtot || !cnt || !tsum) {
        free(cnt);
        free(tsum);
        return SHG_ENOMEM;
    }
    for (int r = 0; r < tr->nseq; r++) {
        shg_em_seq *S = &tr->seq[r];
        if (!S->ok)
            continue;
        for (int k = 0; k < S->nseg; k++) {
            int leaf = dleaf[S->ctx[k]];
            double tot = 0;
            for (int i = 0; i < NS; i++) {
                double d = S->dur[(size_t)k * NS + i];
                cnt[leaf * NS + i] += 1;
                m->dmean[leaf * NS + i] += d;
                m->dvar[leaf * NS + i] += d * d;
                tot += d;
            }
            tsum[leaf] += tot;
            m->dtot[leaf] += tot * tot;
        }
    }
    /* the label's whole duration: its own variance (the states trade
     * frames, so it is below the sum of theirs) */
    for (int l = 0; l < DL; l++) {
        double c = cnt[l * NS] > 0 ? cnt[l * NS] : 1;
        double mu = tsum[l] / c, v = m->dtot[l] / c - mu * mu;
        m->dtot[l] = v > tr->o->dur_floor ? v : tr->o->dur_floor;
    }
    free(tsum);
    for (int x = 0; x < DL * NS; x++) {
        double c = cnt[x] > 0 ? cnt[x] : 1;
        double mu = m->dmean[x] / c, v = m->dvar[x] / c - mu * mu;
        m->dmean[x] = mu > 1 ? mu : 1;
        m->dvar[x] = v > tr->o->dur_floor ? v : tr->o->dur_floor;
    }
    free(cnt);
    return SHG_OK;
}

shg_status shg_train(shg_recording *const *recs, int n, const shg_train_opts *o, shg_model **out,
                     shg_train_report *rep_out, shg_err *err)
{
    *out = NULL;
    shg_status st = SHG_OK;
    double t_start = now_s();
    shg_train_report rep_local;
    shg_train_report *rep = rep_out ? rep_out : &rep_local;
    memset(rep, 0, sizeof *rep);
    trainer tr = {o, rep, NULL, n, NULL, NULL, {0}};
    strtab labels = {0}, ctxs = {0};
    shg_em_mset M = {0}, C = {0}, Tm = {0};
    shg_em_accum A = {0};
    shg_model *m = NULL;
    shg_tree *trees[NSTR][NS] = {{0}}, *dtree = NULL;
    int *leaf_of[NSTR][NS] = {{0}}, *dleaf = NULL;
    double *dstat = NULL;
    shg_recording **cleaned = NULL;
    shg_recording *const *use = recs; /* what is trained on: recs or their cleaned copies */
    for (int s = 0; s <= NSTR; s++)
        if (!o->qs[s])
            return shg_errf(err, SHG_EINVAL, "training needs six question sets");
    if (n < 1)
        return shg_errf(err, SHG_EINVAL, "no recordings to train on");

    tr.seq = calloc((size_t)n, sizeof *tr.seq);
    tr.floor = calloc(SHG_NFEAT, sizeof *tr.floor);
    tr.gvar = calloc(SHG_NFEAT, sizeof *tr.gvar);
    if (!tr.seq || !tr.floor || !tr.gvar)
        goto nomem;
    /* recordings moved out of the hand, then features, labels and
     * contexts; the digest and training record name the caller's */
    if ((st = stage_clean(&tr, recs, n, &cleaned, err)))
        goto out;
    if (cleaned)
        use = cleaned;
    if ((st = stage_sequences(&tr, use, n, &labels, &ctxs, err)))
        goto out;
    rep->recordings = n;
    rep->contexts = ctxs.n;
    if (labels.n > SHG_MODEL_MAX_LABELS) {
        st = shg_errf(err, SHG_ELIMIT, "%d distinct labels is over the limit of %d", labels.n,
                      SHG_MODEL_MAX_LABELS);
        goto out;
    }
    stage_floors(&tr, n);

    /* A. monomotion: one unit per label, own pdfs */
    {
        int npdf[NSTR];
        for (int s = 0; s < NSTR; s++)
            npdf[s] = labels.n * NS;
        if (!shg_em_mset_alloc(&M, labels.n, npdf) || !shg_em_accum_alloc(&A, &M))
            goto nomem;
        for (int u = 0; u < labels.n; u++)
            for (int i = 0; i < NS; i++) {
                for (int s = 0; s < NSTR; s++)
                    M.pdf[((size_t)u * NS + (size_t)i) * NSTR + (size_t)s] = u * NS + i;
                M.aself[u * NS + i] = 0.8;
            }
        for (int r = 0; r < n; r++)
            memcpy(tr.seq[r].unit, tr.seq[r].label, (size_t)tr.seq[r].nseg * sizeof(int));
        st = stage_mono(&tr, &M, &A, err);
        if (st)
            goto out;
        st = stage_embedded(&tr, &M, &A, "mono-embedded", o->embed_iter, 0, err);
        if (st)
            goto out;
    }
    /* B. trimotion: clone per context */
    {
        int npdf[NSTR];
        for (int s = 0; s < NSTR; s++)
            npdf[s] = ctxs.n * NS;
        shg_em_accum_clear(&A);
        if (!shg_em_mset_alloc(&C, ctxs.n, npdf) || !shg_em_accum_alloc(&A, &C))
            goto nomem;
        for (int c = 0; c < ctxs.n; c++) {
            char pv[SHG_LABEL_MAX], cu[SHG_LABEL_MAX], nx[SHG_LABEL_MAX];
            shg_context_split(ctxs.s[c], pv, cu, nx);
            int u = strtab_find_add(&labels, cu);
            for (int i = 0; i < NS; i++) {
                C.aself[c * NS + i] = M.aself[u * NS + i];
                for (int s = 0; s < NSTR; s++) {
                    int dst = c * NS + i, src = M.pdf[((size_t)u * NS + (size_t)i) * NSTR + (size_t)s];
                    C.pdf[((size_t)c * NS + (size_t)i) * NSTR + (size_t)s] = dst;
                    memcpy(C.p[s].mean + (size_t)dst * SD, M.p[s].mean + (size_t)src * SD,
                           SD * sizeof(double));
                    memcpy(C.p[s].var + (size_t)dst * SD, M.p[s].var + (size_t)src * SD,
                           SD * sizeof(double));
                    shg_em_pool_refresh(&C.p[s], dst);
                }
            }
        }
        for (int r = 0; r < n; r++)
            memcpy(tr.seq[r].unit, tr.seq[r].ctx, (size_t)tr.seq[r].nseg * sizeof(int));
        /* tri_iter re-estimations, then one more E-step for the statistics */
        st = stage_embedded(&tr, &C, &A, "tri-embedded", o->tri_iter, 1, err);
        if (st)
            goto out;
    }
    /* C. clustering on the per-context statistics of the last E-step */
    if ((st = stage_cluster(&tr, &ctxs, &A, trees, leaf_of, &dtree, &dleaf, &dstat, err)))
        goto out;
    /* D. tied models: pdf per leaf, initialised from the pooled statistics */
    {
        int npdf[NSTR], base[NSTR][NS];
        for (int s = 0; s < NSTR; s++) {
            npdf[s] = 0;
            for (int i = 0; i < NS; i++) {
                base[s][i] = npdf[s];
                npdf[s] += trees[s][i]->nleaves;
            }
        }
        if (!shg_em_mset_alloc(&Tm, ctxs.n, npdf))
            goto nomem;
        memcpy(Tm.aself, C.aself, (size_t)ctxs.n * NS * sizeof(double));
        for (int c = 0; c < ctxs.n; c++)
            for (int i = 0; i < NS; i++)
                for (int s = 0; s < NSTR; s++)
                    Tm.pdf[((size_t)c * NS + (size_t)i) * NSTR + (size_t)s] =
                        base[s][i] + leaf_of[s][i][c];
        shg_em_accum T0;
        if (!shg_em_accum_alloc(&T0, &Tm))
            goto nomem;
        shg_em_accum_zero(&T0, &Tm);
        for (int s = 0; s < NSTR; s++)
            for (int c = 0; c < ctxs.n; c++)
                for (int i = 0; i < NS; i++) {
                    int src = c * NS + i, dst = base[s][i] + leaf_of[s][i][c];
                    for (int w = 0; w < 3; w++)
                        T0.a[s].occ[(size_t)dst * 3 + w] += A.a[s].occ[(size_t)src * 3 + w];
                    for (int d = 0; d < SD; d++) {
                        T0.a[s].sum[(size_t)dst * SD + d] += A.a[s].sum[(size_t)src * SD + d];
                        T0.a[s].sq[(size_t)dst * SD + d] += A.a[s].sq[(size_t)src * SD + d];
                    }
                }
        shg_em_mstep(&Tm, &T0, tr.floor, 0);
        shg_em_accum_clear(&T0);
        shg_em_accum_clear(&A);
        if (!shg_em_accum_alloc(&A, &Tm))
            goto nomem;
        for (int r = 0; r < n; r++)
            memcpy(tr.seq[r].unit, tr.seq[r].ctx, (size_t)tr.seq[r].nseg * sizeof(int));
        st = stage_embedded(&tr, &Tm, &A, "tied-embedded", o->tied_iter, 1, err);
        if (st)
            goto out;

        /* E. the model */
        m = calloc(1, sizeof *m);
        if (!m)
            goto nomem;
        m->win = o->win;
        m->fps = recs[0]->fps;
        m->nseen = labels.n;
        m->seen = calloc((size_t)labels.n, SHG_LABEL_MAX);
        if (!m->seen)
            goto nomem;
        for (int l = 0; l < labels.n; l++)
            snprintf(m->seen[l], SHG_LABEL_MAX, "%s", labels.s[l]);
        for (int s = 0; s <= NSTR; s++)
            if (!(m->qs[s] = qset_copy(o->qs[s])))
                goto nomem;
        if (o->shapes && shg_shapes_copy(o->shapes, &m->shapes))
            goto nomem;
        for (int s = 0; s < NSTR; s++)
            for (int i = 0; i < NS; i++) {
                int L = trees[s][i]->nleaves;
                m->tree[s][i] = trees[s][i];
                trees[s][i] = NULL;
                m->mean[s][i] = malloc((size_t)L * SD * sizeof(double));
                m->var[s][i] = malloc((size_t)L * SD * sizeof(double));
                if (!m->mean[s][i] || !m->var[s][i])
                    goto nomem;
                memcpy(m->mean[s][i], Tm.p[s].mean + (size_t)base[s][i] * SD,
                       (size_t)L * SD * sizeof(double));
                memcpy(m->var[s][i], Tm.p[s].var + (size_t)base[s][i] * SD,
                       (size_t)L * SD * sizeof(double));
            }
        /* durations from the final E-step's occupancy, pooled per leaf */
        if (model_durations(&tr, m, &dtree, dleaf))
            goto nomem;
    }
    /* F. global variance */
    stage_gv(use, n, m);
    rep->seconds = now_s() - t_start;
    if (shg_model_finish(m))
        goto nomem;
    if ((st = shg_model_check_distinct(m, err)))
        goto out;
    /* what the contact check costs on this model (the request cost
     * estimate scales by it), then the training record */
    rep->contact_work = shg_synth_contact_probe(m);
    if (!(m->meta_json = training_record(&tr, recs, n, &labels, &ctxs)))
        goto nomem;
    if (shg_model_finish(m))
        goto nomem;
    *out = m;
    m = NULL;
    goto out;
nomem:
    st = shg_errf(err, SHG_ENOMEM, "out of memory during training");
out:
    shg_model_free(m);
    for (int s = 0; s < NSTR; s++)
        for (int i = 0; i < NS; i++) {
            shg_tree_free(trees[s][i]);
            free(leaf_of[s][i]);
        }
    shg_tree_free(dtree);
    free(dleaf);
    free(dstat);
    shg_em_accum_clear(&A);
    shg_em_mset_clear(&M);
    shg_em_mset_clear(&C);
    shg_em_mset_clear(&Tm);
    if (tr.seq)
        for (int r = 0; r < n; r++) {
            shg_em_seq *S = &tr.seq[r];
            free(S->o);
            free(S->valid);
            free(S->start);
            free(S->end);
            free(S->label);
            free(S->ctx);
            free(S->unit);
            free(S->dur);
        }
    free(tr.seq);
    free(tr.floor);
    free(tr.gvar);
    free(labels.s);
    free(ctxs.s);
    shg_em_ws_clear(&tr.ws);
    for (int r = 0; cleaned && r < n; r++)
        if (cleaned[r] != recs[r])
            shg_recording_free(cleaned[r]);
    free(cleaned);
    return st;
}
