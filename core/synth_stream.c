/* synth_stream.c - a synthesis in windows, frames out as they are made
 * (synth.h: shg_synth_stream_*; docs/synthesis.md "Streaming").
 *
 * Two stages.  The plain trajectory (MLPG and the joint limits) is made a
 * step at a time, each step solved in a window from two frames before it
 * to a look-ahead beyond it: the two frames before are held at what the
 * last step made (with the banded system of the default windows, x[t]
 * given x[t-2], x[t-1] does not depend on anything earlier, so holding
 * them carries the whole past exactly: the start pose and velocity
 * mechanism of generate), the states overlapping the window with their
 * durations cut to it, the pdfs of the labels overlapping it (and one on
 * either side, for the posture holds at their boundaries).  What is left
 * out is the future beyond the look-ahead, whose pull decays within tens
 * of frames.  Then the contact check runs on the span of plain frames
 * made and not yet final (shg_contact_span): its windows are decided by
 * the frames around them, so it solves them as the whole request does,
 * and says which frames are final; those are given out, a pinch held on
 * them.  Memory: the plan (labels) and the span (at most a contact
 * window, 512 frames, and its margins). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "contact.h"
#include "pinch.h"
#include "synth_impl.h"

#define STREAM_STEP 128 /* plain frames a step makes (at least the chunk) */
#define STREAM_KEEP 16 /* final frames the span keeps before the first not final */

struct shg_synth_stream {
    const shg_model *m;
    shg_synth_opts o;
    shg_sy_prep p;
    int chunk, step, ahead;
    long *sf;          /* S + 1: each state's first frame */
    double last[2][M]; /* the last two plain frames made */
    long made;         /* plain frames made (frames of the solve: the hidden start frame counted) */
    long emitted;      /* frames given out (the same count) */
    long T;            /* frames of the solve */
    unsigned window;   /* plain windows solved, for the draws' seeds */
    shg_synth_ws *ws;  /* a plain window's pdfs and solvers */
    double *x;         /* a plain window's frames */
    double *out;       /* a chunk */
    double *hold;      /* n x 45: each label's hold target, once seen (timed requests) */
    /* the span of the contact check: frames [A, Z) of the solve, plain and
     * as checked (final below F) */
    long A, Z, F;
    size_t cap;
    double *px, *fx;
    int *sd;           /* its states' durations, cut to it */
    size_t capS;
    shg_synth_ws *cws; /* its pdfs and solvers */
    double prec[M];    /* the mean static precision of the request's states */
    double held[2 * M]; /* the start pose's held frames */
    int nheld;
};

const shg_synth_result *shg_synth_stream_plan(const shg_synth_stream *s)
{
    return s->p.r;
}

void shg_synth_stream_deadline(shg_synth_stream *s, double deadline)
{
    s->o.deadline = deadline;
}

void shg_synth_stream_free(shg_synth_stream *s)
{
    if (!s)
        return;
    shg_sy_prep_free(&s->p);
    shg_synth_ws_free(s->ws);
    shg_synth_ws_free(s->cws);
    free(s->sf);
    free(s->x);
    free(s->out);
    free(s->hold);
    free(s->px);
    free(s->fx);
    free(s->sd);
    free(s);
}

/* The pdfs of labels p0..p1 into ws, as the whole request has them:
 * variation's offsets (a stream's own: label k's drawn from a generator
 * seeded by the seed and k, so that every window that holds it gives it
 * the same) and the posture holds. */
static void label_pdfs(const shg_synth_stream *s, int p0, int p1, shg_synth_ws *ws)
{
    shg_sy_state_pdfs(s->m, s->p.r->seg, p0, p1, ws);
    for (int k = p0; s->o.variation > 0 && k <= p1; k++) {
        shg_rng rng;
        shg_rng_seed(&rng, s->o.seed * 0x9E3779B97F4A7C15ULL + (uint64_t)k + 1);
        for (int c = 0; c < M; c++) {
            int hq = (k - p0) * NS + HOLD;
            double off = s->o.variation * shg_rng_normal(&rng) / sqrt(st_ivar(ws, hq, 0)[c]);
            for (int i = 0; i < NS; i++)
                st_mean(ws, (k - p0) * NS + i, 0)[c] += off;
        }
    }
    shg_sy_hold_postures(s->m, s->p.labels, s->p.n, p0, p1, s->p.prev0, &s->o, ws);
}

/* The contact solver's penalty scale (contact.h, prec): the mean static
 * precision of the request's states, those the whole request solves (a
 * plan's states of no frames are dropped), summed in the same order, a
 * few labels at a time, from the pdfs the stream's windows have. */
static int request_prec(shg_synth_stream *s)
{
    int n = s->p.n, count = 0;
    double sum[M] = {0};
    for (int k0 = 0; k0 < n; k0 += 64) {
        int k1 = k0 + 63 < n - 1 ? k0 + 63 : n - 1;
        int p0 = k0 > 0 ? k0 - 1 : 0, p1 = k1 + 1 < n ? k1 + 1 : n - 1;
        if (!shg_sy_reserve(s->cws, (size_t)(p1 - p0 + 1) * NS))
            return 0;
        label_pdfs(s, p0, p1, s->cws);
        for (int q = k0 * NS; q < (k1 + 1) * NS; q++) {
            if (s->p.plan && !s->p.d[q])
                continue;
            const double *iv = st_ivar(s->cws, q - p0 * NS, 0);
            for (int c = 0; c < M; c++)
                sum[c] += iv[c];
            count++;
        }
    }
    for (int c = 0; c < M; c++)
        s->prec[c] = sum[c] / count;
    return 1;
}

shg_status shg_synth_stream_open(const shg_model *m, const shg_synth_label *labels, int n,
                                 const shg_synth_opts *o, int chunk, int ahead,
                                 shg_synth_stream **out, shg_err *err)
{
    *out = NULL;
    if (o->mode != SHG_SYNTH_MLPG || o->keep_pdf)
        return shg_errf(err, SHG_EINVAL, "a stream is made by MLPG (mode mlpg, no pdf format)");
    shg_synth_stream *s = calloc(1, sizeof *s);
    if (!s)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    s->m = m;
    s->o = *o;
    s->chunk = chunk > 2 ? chunk : SHG_STREAM_CHUNK;
    s->step = s->chunk > STREAM_STEP ? s->chunk : STREAM_STEP;
    s->ahead = ahead > 0 ? ahead : SHG_STREAM_AHEAD;
    shg_status st = shg_sy_prepare(m, labels, n, o, &s->p, err);
    if (st) {
        free(s);
        return st;
    }
    int S = s->p.n * NS;
    size_t W = (size_t)s->step + (size_t)s->ahead + 2;
    s->sf = malloc((size_t)(S + 1) * sizeof *s->sf);
    s->x = malloc(W * M * sizeof *s->x);
    s->out = malloc((size_t)s->chunk * M * sizeof *s->out);
    s->hold = s->p.plan ? calloc((size_t)s->p.n * M, sizeof *s->hold) : NULL;
    if (!s->sf || !s->x || !s->out || (s->p.plan && !s->hold) || shg_synth_ws_new(&s->ws) ||
        shg_synth_ws_new(&s->cws) || (!o->allow_penetration && !request_prec(s))) {
        shg_synth_stream_free(s);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    s->sf[0] = 0;
    for (int q = 0; q < S; q++)
        s->sf[q + 1] = s->sf[q] + s->p.d[q];
    /* a start pose: solved as a hidden frame 0, not sent; the plan the
     * caller sees counts from the frame after it */
    s->T = s->p.r->nframes;
    s->emitted = s->F = s->p.lead;
    s->nheld = shg_sy_start_frames(o, s->T, s->p.r->fps, s->held);
    if (s->p.lead)
        shg_sy_drop_lead(s->p.r);
    *out = s;
    return SHG_OK;
}

/* The state holding frame t (the last when t is past the end). */
static int state_at(const shg_synth_stream *s, long t)
{
    int lo = 0, hi = s->p.n * NS - 1;
    while (lo < hi) { /* the last state whose first frame is <= t */
        int mid = (lo + hi + 1) / 2;
        if (s->sf[mid] <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

/* The states of frames [w0, w1) into ws (their pdfs from the first one's,
 * their durations cut to it into dw, states of no frames dropped);
 * returns their count, -1 out of memory. */
static int span_states(shg_synth_stream *s, long w0, long w1, shg_synth_ws *ws, int *dw)
{
    int qa = state_at(s, w0), qb = state_at(s, w1 - 1);
    int n = s->p.n, ka = qa / NS, kb = qb / NS;
    int p0 = ka > 0 ? ka - 1 : 0, p1 = kb + 1 < n ? kb + 1 : n - 1;
    if (!shg_sy_reserve(ws, (size_t)(p1 - p0 + 1) * NS))
        return -1;
    label_pdfs(s, p0, p1, ws);
    for (int k = p0; s->hold && k <= p1; k++) /* the holds' targets, as seen */
        memcpy(s->hold + (size_t)k * M, st_mean(ws, (k - p0) * NS + HOLD, 0), M * sizeof *s->hold);
    int S = qb - qa + 1, off = qa - p0 * NS;
    size_t row = (size_t)SHG_NWIN * M;
    memmove(ws->mean, ws->mean + (size_t)off * row, (size_t)S * row * sizeof(double));
    memmove(ws->ivar, ws->ivar + (size_t)off * row, (size_t)S * row * sizeof(double));
    for (int i = 0; i < S; i++) {
        long a = s->sf[qa + i] > w0 ? s->sf[qa + i] : w0;
        long b = s->sf[qa + i + 1] < w1 ? s->sf[qa + i + 1] : w1;
        dw[i] = (int)(b - a);
    }
    return shg_sy_drop_empty_states(ws, S, dw);
}

/* Room in the span for frames up to z. */
static int span_reserve(shg_synth_stream *s, long z)
{
    size_t need = (size_t)(z - s->A);
    if (need <= s->cap)
        return 1;
    size_t cap = need + 4 * STREAM_STEP; /* (it grows to a window and its margins) */
    double *px = realloc(s->px, cap * M * sizeof *px);
    if (px)
        s->px = px;
    double *fx = realloc(s->fx, cap * M * sizeof *fx);
    if (fx)
        s->fx = fx;
    if (!px || !fx)
        return 0;
    s->cap = cap;
    return 1;
}

/* The next plain frames (a step) at the span's end. */
static shg_status plain_step(shg_synth_stream *s, shg_err *err)
{
    const shg_synth_result *r = s->p.r;
    long T = s->T, E = s->made;
    long e1 = E + s->step < T ? E + s->step : T;
    long w0 = E >= 2 ? E - 2 : 0, w1 = e1 + s->ahead < T ? e1 + s->ahead : T;
    if (!span_reserve(s, e1))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    int dw[state_at(s, w1 - 1) - state_at(s, w0) + 1];
    int S = span_states(s, w0, w1, s->ws, dw);
    if (S < 0)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    /* the past held: the two frames before the step, as made */
    shg_synth_opts wo = s->o;
    if (E >= 2) {
        wo.has_start_pose = wo.has_start_velocity = 1;
        for (int c = 0; c < M; c++) {
            wo.start_pose[c] = s->last[0][c];
            wo.start_velocity[c] = (s->last[1][c] - s->last[0][c]) * r->fps;
        }
    }
    shg_rng rng;
    shg_rng_seed(&rng, s->o.seed ^ (0xD1B54A32D192ED03ULL * (s->window + 1)));
    s->window++;
    wo.allow_penetration = 1;
    shg_status st = shg_sy_generate(s->m, shg_model_windows(s->m), S, dw, w1 - w0, r->fps, &wo,
                                    s->ws, &rng, s->x, err);
    if (st)
        return st;
    int nc = (int)(e1 - E);
    const double *xc = s->x + (size_t)(E - w0) * M;
    memcpy(s->px + (size_t)(E - s->A) * M, xc, (size_t)nc * M * sizeof *xc);
    memcpy(s->fx + (size_t)(E - s->A) * M, xc, (size_t)nc * M * sizeof *xc);
    memcpy(s->last[0], xc + (size_t)(nc - 2 >= 0 ? nc - 2 : 0) * M, sizeof s->last[0]);
    memcpy(s->last[1], xc + (size_t)(nc - 1) * M, sizeof s->last[1]);
    if (nc < 2 && E > 0) /* a last step of one frame: the one before it too */
        memcpy(s->last[0], xc - M, sizeof s->last[0]);
    s->made = s->Z = e1;
    return SHG_OK;
}

/* The contact check of the span: F moves to the frames now final; *need
 * the frames the span must reach for more. */
static shg_status span_check(shg_synth_stream *s, long *need, shg_err *err)
{
    long A = s->A, Z = s->Z;
    if (s->o.allow_penetration || Z <= A) {
        s->F = Z > s->F ? Z : s->F;
        *need = Z + s->step < s->T ? Z + s->step : s->T;
        return SHG_OK;
    }
    size_t nS = (size_t)(state_at(s, Z - 1) - state_at(s, A) + 1);
    if (nS > s->capS) {
        int *sd = realloc(s->sd, nS * sizeof *sd);
        if (!sd)
            return shg_errf(err, SHG_ENOMEM, "out of memory");
        s->sd = sd;
        s->capS = nS;
    }
    int S = span_states(s, A, Z, s->cws, s->sd);
    if (S < 0)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    shg_contact_problem p = {.win = shg_model_windows(s->m),
                             .S = S,
                             .d = s->sd,
                             .T = Z - A,
                             .mean = s->cws->mean,
                             .ivar = s->cws->ivar,
                             .held = A == 0 && s->nheld ? s->held : NULL,
                             .nheld = A == 0 ? s->nheld : 0,
                             .start_pose = s->o.has_start_pose,
                             .deadline = s->o.deadline,
                             .first = A,
                             .total = s->T,
                             .plain = s->px,
                             .prec = s->prec};
    long done;
    shg_status st = shg_contact_span(s->cws->contact, s->cws->mlpg, &p, s->fx, s->F - A, &done,
                                     need, NULL, err);
    if (st)
        return st;
    s->F = A + done;
    return SHG_OK;
}

/* The span's frames before those still needed dropped. */
static void span_compact(shg_synth_stream *s)
{
    long k = s->F - STREAM_KEEP < s->emitted ? s->F - STREAM_KEEP : s->emitted;
    if (k - s->A < STREAM_STEP * 4 || k <= s->A)
        return;
    size_t n = (size_t)(s->Z - k) * M;
    memmove(s->px, s->px + (size_t)(k - s->A) * M, n * sizeof *s->px);
    memmove(s->fx, s->fx + (size_t)(k - s->A) * M, n * sizeof *s->fx);
    s->A = k;
}

shg_status shg_synth_stream_next(shg_synth_stream *s, const double **frames, int *got,
                                 shg_err *err)
{
    *frames = s->out;
    *got = 0;
    long E = s->emitted, lead = s->p.lead;
    if (E >= s->T)
        return SHG_OK;
    while (s->F <= E) {
        long need;
        shg_status st = span_check(s, &need, err);
        if (st)
            return st;
        if (s->F > E)
            break;
        need = need > s->Z + 1 ? need : s->Z + 1;
        while (s->Z < need && s->Z < s->T)
            if ((st = plain_step(s, err)))
                return st;
    }
    long e1 = E + s->chunk < s->F ? E + s->chunk : s->F;
    int nc = (int)(e1 - E);
    memcpy(s->out, s->fx + (size_t)(E - s->A) * M, (size_t)nc * M * sizeof *s->out);
    if (!s->o.allow_penetration) /* the plan's frames are the caller's */
        shg_pinch_hold_frames(s->m, s->o.shapes, s->p.r, (int)(E - lead), (int)(e1 - lead),
                              s->out);
    /* a label too short for its shape: known when its hold's middle passes */
    int ka = state_at(s, E) / NS, kb = state_at(s, e1 - 1) / NS;
    for (int k = ka; s->hold && k <= kb; k++) {
        shg_synth_segment *g = &s->p.r->seg[k];
        int t = shg_sy_short_frame(g, s->p.natural[k]);
        if (t >= 0 && t >= E - lead && t < e1 - lead)
            shg_sy_judge_short(g, s->out + (size_t)(t - (E - lead)) * M, s->hold + (size_t)k * M);
    }
    s->emitted = e1;
    span_compact(s);
    *got = nc;
    return SHG_OK;
}
