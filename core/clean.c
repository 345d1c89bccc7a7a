/* clean.c - a recording moved out of interpenetration (see clean.h). */
#include "clean.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "contact.h"
#include "hand.h"
#include "hand_volume.h"
#include "mlpg.h"

#define M SHG_NCHAN
#define CLEAN_MARGIN 192  /* frames a span first reaches beyond its penetrating frames */
#define CLEAN_CHUNK 8192  /* frames the solver takes at once (solve_span) */
#define CLEAN_OVERLAP 192 /* frames a chunk solves again of the one before */
#define CLEAN_WORK 1000   /* work units a span's solver may take per frame (clean.h) */
#define CLEAN_SPREAD 4.0  /* frames: how far a correction spreads (below; measured) */

/* The metric of the correction d = cleaned - recording: d'Ad with A =
 * W'PW, P the same for every frame and angle: 1 on the static term,
 * CLEAN_SPREAD^2 on the delta and CLEAN_SPREAD^4 on the delta-delta, so
 * that a correction spreads over about CLEAN_SPREAD frames either side
 * of where it is needed and has no step: a jump in a hold costs more than
 * moving the whole hold. */
static const double clean_prec[SHG_NWIN] = {1, CLEAN_SPREAD *CLEAN_SPREAD,
                                            CLEAN_SPREAD *CLEAN_SPREAD *CLEAN_SPREAD *CLEAN_SPREAD};

typedef struct {
    const shg_windows *win;
    shg_contact_ws *cws;
    shg_mlpg_ws *mws;
    double *mean, *ivar, *orig, *feat; /* feat: a chunk's features (deltas.h) */
    unsigned char *valid;
    int *dur;
    long cap, cap_orig, chunk;
    const atomic_int *cancel;
    long work;
} cleaner;

static int reserve(cleaner *k, long T)
{
    if (T <= k->cap)
        return 1;
    free(k->mean), free(k->ivar), free(k->feat), free(k->valid), free(k->dur);
    k->mean = malloc((size_t)T * SHG_NWIN * M * sizeof(double));
    k->ivar = malloc((size_t)T * SHG_NWIN * M * sizeof(double));
    k->feat = malloc((size_t)T * SHG_NFEAT * sizeof(double));
    k->valid = malloc((size_t)T);
    k->dur = malloc((size_t)T * sizeof(int));
    k->cap = k->mean && k->ivar && k->feat && k->valid && k->dur ? T : 0;
    return k->cap != 0;
}

static int reserve_orig(cleaner *k, long T)
{
    if (T <= k->cap_orig)
        return 1;
    free(k->orig);
    k->orig = malloc((size_t)T * M * sizeof(double));
    k->cap_orig = k->orig ? T : 0;
    return k->orig != NULL;
}

/* Solve frames [a, b) of x as a sequence of its own: one state a frame,
 * its means the chunk's own features (so that the recording is the
 * unconstrained optimum), its precisions the metric's; its first nheld
 * frames keep their values (the previous chunk's answer). */
static shg_status solve_chunk(cleaner *k, double *x, long a, long b, int nheld, shg_err *err)
{
    long T = b - a;
    if (!reserve(k, T))
        return shg_errf(err, SHG_ENOMEM, "out of memory cleaning %ld frames", T);
    /* the chunk's own features, its boundary rule included: an unobserved
     * delta gets precision 0 */
    shg_features(k->win, x + a * M, (int)T, k->feat, k->valid);
    for (long t = 0; t < T; t++) {
        k->dur[t] = 1;
        for (int n = 0; n < SHG_NWIN; n++)
            for (int c = 0; c < M; c++) {
                size_t i = ((size_t)t * SHG_NWIN + (size_t)n) * M + (size_t)c;
                k->mean[i] = k->feat[(size_t)t * SHG_NFEAT + (size_t)shg_feat_of_channel(c, n)];
                k->ivar[i] = k->valid[t] >> n & 1 ? clean_prec[n] : 0;
            }
    }
    static const double zeros[2 * SHG_WIN_MAXL * M]; /* held: any number, not NAN */
    shg_contact_problem p = {.win = k->win,
                             .S = (int)T,
                             .d = k->dur,
                             .T = T,
                             .mean = k->mean,
                             .ivar = k->ivar,
                             .held = nheld ? zeros : NULL,
                             .nheld = nheld,
                             .cancel = k->cancel,
                             .budget = CLEAN_WORK * T};
    shg_err e2;
    shg_err_clear(&e2);
    shg_contact_stats cs;
    shg_status st = shg_contact_free(k->cws, k->mws, &p, x + a * M, &cs, &e2);
    k->work += st ? p.budget : cs.work;
    if (st)
        return shg_errf(err, st, "frames %ld-%ld: %s", a, b - 1, e2.msg);
    return SHG_OK;
}

/* Solve the span [s, e) (its angles first kept in orig), in chunks of at
 * most k->chunk frames: each after the first starts CLEAN_OVERLAP frames
 * before the last one's end, its first edge frames held at that one's
 * answer (so the join is continuous in angle, velocity and acceleration)
 * and the rest solved again with what follows.  The solver's memory is
 * then a chunk's, not the span's. */
static shg_status solve_span(cleaner *k, double *x, long s, long e, int edge, shg_err *err)
{
    if (!reserve_orig(k, e - s))
        return shg_errf(err, SHG_ENOMEM, "out of memory cleaning %ld frames", e - s);
    memcpy(k->orig, x + s * M, (size_t)(e - s) * M * sizeof(double));
    for (long a = s;;) {
        long b = e - a > k->chunk ? a + k->chunk : e;
        shg_status st = solve_chunk(k, x, a, b, a > s ? edge : 0, err);
        if (st || b == e)
            return st;
        a = b - CLEAN_OVERLAP;
    }
}

/* Frames [a, b) of x unchanged from orig (span-relative from s)? */
static int unchanged(const cleaner *k, const double *x, long s, long a, long b)
{
    return !memcmp(x + a * M, k->orig + (a - s) * M, (size_t)(b - a) * M * sizeof(double));
}

static long next_penetrating(const unsigned char *pen, long t, long T)
{
    while (t < T && !pen[t])
        t++;
    return t;
}

void shg_recording_clean_add(shg_clean_stats *a, const shg_clean_stats *b)
{
    a->penetrating += b->penetrating;
    a->moved += b->moved;
    a->deepest = b->deepest > a->deepest ? b->deepest : a->deepest;
    a->largest = b->largest > a->largest ? b->largest : a->largest;
    a->spans += b->spans;
    a->work += b->work;
    a->not_cleaned += b->not_cleaned;
}

shg_status shg_recording_clean(shg_recording *r, const shg_windows *win, const atomic_int *cancel,
                               shg_clean_stats *stats, shg_err *err)
{
    return shg_recording_clean_chunked(r, win, cancel, CLEAN_CHUNK, stats, err);
}

shg_status shg_recording_clean_chunked(shg_recording *r, const shg_windows *win,
                                       const atomic_int *cancel, long chunk, shg_clean_stats *stats,
                                       shg_err *err)
{
    long T = r->nframes;
    double *x = r->frames;
    unsigned char *pen = malloc(T > 0 ? (size_t)T : 1);
    if (!pen)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    shg_clean_stats sum = {0};
    for (long t = 0; t < T; t++) {
        double c = shg_hand_clearances(shg_skeleton_default(), x + t * M, 0, NULL, NULL);
        pen[t] = c < 0;
        sum.penetrating += pen[t];
        if (c < 0 && -c > sum.deepest)
            sum.deepest = -c;
    }
    shg_status st = SHG_OK;
    cleaner k = {.win = win,
                 .cancel = cancel,
                 .chunk = chunk > 2 * CLEAN_OVERLAP ? chunk : 2 * CLEAN_OVERLAP + 1};
    double *before = NULL;
    if (!sum.penetrating)
        goto done;
    before = malloc((size_t)T * M * sizeof(double));
    if (!before || shg_contact_ws_new(&k.cws) || shg_mlpg_ws_new(&k.mws)) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
        goto done;
    }
    memcpy(before, x, (size_t)T * M * sizeof(double));
    int edge = 0;
    for (int n = 0; n < SHG_NWIN; n++)
        edge = win->L[n] > edge ? win->L[n] : edge;
    edge *= 2;
    long t = next_penetrating(pen, 0, T);
    while (t < T) {
        if (cancel && atomic_load(cancel)) {
            st = shg_errf(err, SHG_ECANCELED, "cleaning canceled");
            goto done;
        }
        /* the span from t: penetrating frames closer than two margins
         * apart share it; widened until its ends did not move */
        for (long margin = CLEAN_MARGIN;; margin *= 2) {
            long s = t - margin > 0 ? t - margin : 0, last = t, n;
            while ((n = next_penetrating(pen, last + 1, T)) < T && n - last <= 2 * margin)
                last = n;
            long e = last + margin + 1 < T ? last + margin + 1 : T;
            if ((st = solve_span(&k, x, s, e, edge, err)))
                goto done;
            int ok = (s == 0 || unchanged(&k, x, s, s, s + edge)) &&
                     (e == T || unchanged(&k, x, s, e - edge, e));
            if (ok || (s == 0 && e == T)) {
                sum.spans++;
                t = next_penetrating(pen, e, T);
                break;
            }
            memcpy(x + s * M, k.orig, (size_t)(e - s) * M * sizeof(double));
        }
    }
    for (long f = 0; f < T; f++) {
        int moved = 0;
        for (int c = 0; c < M; c++) {
            double d = fabs(x[f * M + c] - before[f * M + c]);
            moved |= d > 0;
            sum.largest = d > sum.largest ? d : sum.largest;
        }
        sum.moved += moved;
    }
done:
    sum.work = k.work;
    if (st == SHG_OK && stats)
        *stats = sum;
    if (st && before)
        memcpy(x, before, (size_t)T * M * sizeof(double));
    free(pen);
    free(before);
    free(k.mean), free(k.ivar), free(k.orig), free(k.feat), free(k.valid), free(k.dur);
    shg_contact_ws_free(k.cws);
    shg_mlpg_ws_free(k.mws);
    return st;
}
