/* synth_stream.c - a synthesis in windows, frames out as they are made
 * (synth.h: shg_synth_stream_*; docs/synthesis.md "Streaming").
 *
 * Each step emits the next chunk of frames.  It solves a window from two
 * frames before the chunk to a look-ahead beyond it: the two frames before
 * are held at what was emitted (with the banded system of the default
 * windows, x[t] given x[t-2], x[t-1] does not depend on anything earlier,
 * so holding them carries the whole past exactly: the start pose and
 * velocity mechanism of generate), the states overlapping the window with
 * their durations cut to it, the pdfs of the labels overlapping it (and
 * one on either side, for the posture holds at their boundaries).  What is
 * left out is the future beyond the look-ahead, whose pull on the chunk
 * decays within tens of frames; the limits and the contact check run on
 * the window, a pinch is held on the chunk.  Memory: the plan (labels),
 * and one window's frames. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pinch.h"
#include "synth_impl.h"

struct shg_synth_stream {
    const shg_model *m;
    shg_synth_opts o;
    shg_sy_prep p;
    int chunk, ahead, contact_ahead;
    long *sf;        /* S + 1: each state's first frame */
    double last[2][M]; /* the solver's last two frames emitted (before a pinch) */
    long emitted;    /* frames of the solve made (the hidden start frame counted) */
    long T;          /* frames of the solve */
    unsigned window; /* windows solved, for the draws' seeds */
    shg_synth_ws *ws;
    double *x;     /* a window's frames */
    double *out;   /* a chunk */
    double *hold;  /* n x 45: each label's hold target, once seen (timed requests) */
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
    free(s->sf);
    free(s->x);
    free(s->out);
    free(s->hold);
    free(s);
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
    s->ahead = ahead > 0 ? ahead : SHG_STREAM_AHEAD;
    s->contact_ahead = SHG_STREAM_CONTACT_AHEAD < s->ahead ? SHG_STREAM_CONTACT_AHEAD : s->ahead;
    shg_status st = shg_sy_prepare(m, labels, n, o, &s->p, err);
    if (st) {
        free(s);
        return st;
    }
    int S = s->p.n * NS;
    size_t W = (size_t)s->chunk + (size_t)s->ahead + 2;
    s->sf = malloc((size_t)(S + 1) * sizeof *s->sf);
    s->x = malloc(W * M * sizeof *s->x);
    s->out = malloc((size_t)s->chunk * M * sizeof *s->out);
    s->hold = s->p.plan ? calloc((size_t)s->p.n * M, sizeof *s->hold) : NULL;
    if (!s->sf || !s->x || !s->out || (s->p.plan && !s->hold) || shg_synth_ws_new(&s->ws)) {
        shg_synth_stream_free(s);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    s->sf[0] = 0;
    for (int q = 0; q < S; q++)
        s->sf[q + 1] = s->sf[q] + s->p.d[q];
    /* a start pose: solved as a hidden frame 0, not sent; the plan the
     * caller sees counts from the frame after it */
    s->T = s->p.r->nframes;
    s->emitted = s->p.lead;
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

/* A stream's own poses (variation): label k's offsets drawn from a
 * generator seeded by the seed and k, so that every window that holds it
 * gives it the same. */
static void vary_poses(const shg_synth_stream *s, int k0, int k1)
{
    for (int k = k0; k <= k1; k++) {
        shg_rng rng;
        shg_rng_seed(&rng, s->o.seed * 0x9E3779B97F4A7C15ULL + (uint64_t)k + 1);
        for (int c = 0; c < M; c++) {
            int hq = (k - k0) * NS + HOLD;
            double off = s->o.variation * shg_rng_normal(&rng) / sqrt(st_ivar(s->ws, hq, 0)[c]);
            for (int i = 0; i < NS; i++)
                st_mean(s->ws, (k - k0) * NS + i, 0)[c] += off;
        }
    }
}

shg_status shg_synth_stream_next(shg_synth_stream *s, const double **frames, int *got,
                                 shg_err *err)
{
    *frames = s->out;
    *got = 0;
    const shg_synth_result *r = s->p.r;
    long T = s->T, E = s->emitted, lead = s->p.lead;
    if (E >= T)
        return SHG_OK;
    long e1 = E + s->chunk < T ? E + s->chunk : T;
    long w0 = E >= 2 ? E - 2 : 0, w1 = e1 + s->ahead < T ? e1 + s->ahead : T;
    int qa = state_at(s, w0), qb = state_at(s, w1 - 1);
    int n = s->p.n, ka = qa / NS, kb = qb / NS;
    int p0 = ka > 0 ? ka - 1 : 0, p1 = kb + 1 < n ? kb + 1 : n - 1;
    if (!shg_sy_reserve(s->ws, (size_t)(p1 - p0 + 1) * NS))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    /* the pdfs of the labels around the window, as the whole request has them */
    shg_sy_state_pdfs(s->m, r->seg, p0, p1, s->ws);
    if (s->o.variation > 0)
        vary_poses(s, p0, p1);
    shg_sy_hold_postures(s->m, s->p.labels, n, p0, p1, s->p.prev0, &s->o, s->ws);
    for (int k = p0; s->hold && k <= p1; k++)
        memcpy(s->hold + (size_t)k * M, st_mean(s->ws, (k - p0) * NS + HOLD, 0),
               M * sizeof *s->hold);
    /* the window's states, their durations cut to it */
    int S = qb - qa + 1, off = qa - p0 * NS;
    size_t row = (size_t)SHG_NWIN * M;
    memmove(s->ws->mean, s->ws->mean + (size_t)off * row, (size_t)S * row * sizeof(double));
    memmove(s->ws->ivar, s->ws->ivar + (size_t)off * row, (size_t)S * row * sizeof(double));
    int dw[S];
    for (int i = 0; i < S; i++) {
        long a = s->sf[qa + i] > w0 ? s->sf[qa + i] : w0;
        long b = s->sf[qa + i + 1] < w1 ? s->sf[qa + i + 1] : w1;
        dw[i] = (int)(b - a);
    }
    S = shg_sy_drop_empty_states(s->ws, S, dw);
    /* the past held: the two frames before the chunk, as emitted */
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
    /* the trajectory and the limits over the whole window, then the
     * contact check over its first part (its correction is local) */
    int pen = wo.allow_penetration;
    wo.allow_penetration = 1;
    const shg_windows *win = shg_model_windows(s->m);
    shg_status st = shg_sy_generate(s->m, win, S, dw, w1 - w0, r->fps, &wo, s->ws, &rng, s->x,
                                    err);
    if (st)
        return st;
    if (!pen) {
        long c1 = e1 + s->contact_ahead < w1 ? e1 + s->contact_ahead : w1;
        int Sc = 0;
        long f = 0;
        while (f < c1 - w0) /* the states up to c1, the last one cut */
            f += dw[Sc++];
        int last = dw[Sc - 1];
        dw[Sc - 1] -= (int)(f - (c1 - w0));
        wo.allow_penetration = 0;
        st = shg_sy_contact(win, Sc, dw, c1 - w0, wo.has_start_pose ? 1 + wo.has_start_velocity : 0,
                            &wo, s->ws, s->x, err);
        dw[Sc - 1] = last;
        if (st)
            return st;
    }
    int nc = (int)(e1 - E);
    const double *xc = s->x + (size_t)(E - w0) * M;
    memcpy(s->out, xc, (size_t)nc * M * sizeof *s->out);
    memcpy(s->last[0], xc + (size_t)(nc - 2 >= 0 ? nc - 2 : 0) * M, sizeof s->last[0]);
    memcpy(s->last[1], xc + (size_t)(nc - 1) * M, sizeof s->last[1]);
    if (nc < 2 && E > 0) /* a last chunk of one frame: the one before it too */
        memcpy(s->last[0], xc - M, sizeof s->last[0]);
    if (!s->o.allow_penetration) /* the plan's frames are the caller's */
        shg_pinch_hold_frames(s->m, s->o.shapes, r, (int)(E - lead), (int)(e1 - lead), s->out);
    /* a label too short for its shape: known when its hold's middle passes */
    for (int k = ka; s->hold && k <= kb; k++) {
        shg_synth_segment *g = &s->p.r->seg[k];
        int t = shg_sy_short_frame(g, s->p.natural[k]);
        if (t >= 0 && t >= E - lead && t < e1 - lead)
            shg_sy_judge_short(g, s->out + (size_t)(t - (E - lead)) * M, s->hold + (size_t)k * M);
    }
    s->emitted = e1;
    *got = nc;
    return SHG_OK;
}
