/* synth_stages.c - the stages of a synthesis (synth.h; private header
 * synth_impl.h): the workspace, contexts and durations, the state pdfs and
 * what this project adds to them, and the generation under the joint
 * limits and the contact check.  synth.c runs them over a whole request,
 * synth_stream.c over windows of it. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "contact.h"
#include "deadline.h"
#include "duration.h"
#include "hand.h"
#include "mlpg.h"
#include "synth_impl.h"

shg_status shg_synth_ws_new(shg_synth_ws **out)
{
    shg_synth_ws *ws = calloc(1, sizeof *ws);
    if (!ws || shg_mlpg_ws_new(&ws->mlpg) || shg_contact_ws_new(&ws->contact)) {
        if (ws)
            shg_mlpg_ws_free(ws->mlpg);
        free(ws);
        *out = NULL;
        return SHG_ENOMEM;
    }
    *out = ws;
    return SHG_OK;
}

void shg_synth_ws_free(shg_synth_ws *ws)
{
    if (!ws)
        return;
    shg_mlpg_ws_free(ws->mlpg);
    shg_contact_ws_free(ws->contact);
    free(ws->mean);
    free(ws->ivar);
    free(ws->fix);
    free(ws->aux);
    free(ws->aux2);
    free(ws);
}

int shg_sy_reserve(shg_synth_ws *ws, size_t S)
{
    if (S <= ws->cap)
        return 1;
    double *a = realloc(ws->mean, S * SHG_NWIN * M * sizeof *a);
    if (a)
        ws->mean = a;
    double *b = a ? realloc(ws->ivar, S * SHG_NWIN * M * sizeof *b) : NULL;
    if (!b)
        return 0;
    ws->ivar = b;
    ws->cap = S;
    return 1;
}

int shg_sy_reserve_frames(shg_synth_ws *ws, size_t T)
{
    if (T <= ws->capT)
        return 1;
    double *f = malloc(T * M * sizeof *f), *a = malloc(T * M * sizeof *a),
           *a2 = malloc(T * M * sizeof *a2);
    if (!f || !a || !a2) {
        free(f), free(a), free(a2);
        return 0;
    }
    free(ws->fix), free(ws->aux), free(ws->aux2);
    ws->fix = f;
    ws->aux = a;
    ws->aux2 = a2;
    ws->capT = T;
    return 1;
}

/* ---- posture continuity ------------------------------------------------ */

/* Give finger stream s of state dst the pdf of state src (all windows). */
static void copy_stream(shg_synth_ws *ws, int dst, int src, int s)
{
    for (int w = 0; w < SHG_NWIN; w++) {
        memcpy(st_mean(ws, dst, w) + s * NF, st_mean(ws, src, w) + s * NF, NF * sizeof(double));
        memcpy(st_ivar(ws, dst, w) + s * NF, st_ivar(ws, src, w) + s * NF, NF * sizeof(double));
    }
}

/* Does any static mean of stream s in states [s0, s1) leave [lo, hi]? */
static int leaves(shg_synth_ws *ws, int s0, int s1, int s, const double *lo, const double *hi)
{
    for (int q = s0; q < s1; q++)
        for (int c = 0; c < NF; c++) {
            double v = st_mean(ws, q, 0)[s * NF + c];
            if (v < lo[c] || v > hi[c])
                return 1;
        }
    return 0;
}

/* The boundary between label a (its leaving states) and label b (its
 * arriving states), either of them -1 at an edge, for finger stream s
 * whose posture they share: where the transition pdfs leave the range of
 * the two holds (widened by twice the larger hold standard deviation,
 * the data's own spread), the hold pdf takes their place.  At an edge it
 * always does, with its velocity and acceleration means 0 (at rest). */
static void hold_boundary(shg_synth_ws *ws, int a, int b, int s)
{
    if (a < 0 || b < 0) { /* an edge is not a transition: at rest in the pose, still */
        int k = a < 0 ? b : a, q0 = a < 0 ? k * NS : k * NS + HOLD + 1;
        for (int q = q0; q < q0 + HOLD; q++) {
            copy_stream(ws, q, k * NS + HOLD, s);
            for (int w = 1; w < SHG_NWIN; w++)
                memset(st_mean(ws, q, w) + s * NF, 0, NF * sizeof(double));
        }
        return;
    }
    double lo[NF], hi[NF];
    int ha = a * NS + HOLD, hb = b * NS + HOLD;
    for (int c = 0; c < NF; c++) {
        double va = st_mean(ws, ha, 0)[s * NF + c], vb = st_mean(ws, hb, 0)[s * NF + c];
        double sa = 1.0 / sqrt(st_ivar(ws, ha, 0)[s * NF + c]),
               sb = 1.0 / sqrt(st_ivar(ws, hb, 0)[s * NF + c]);
        double tol = 2.0 * fmax(sa, sb);
        lo[c] = fmin(va, vb) - tol;
        hi[c] = fmax(va, vb) + tol;
    }
    if (leaves(ws, a * NS + HOLD + 1, (a + 1) * NS, s, lo, hi))
        for (int q = a * NS + HOLD + 1; q < (a + 1) * NS; q++)
            copy_stream(ws, q, ha, s);
    if (leaves(ws, b * NS, b * NS + HOLD, s, lo, hi))
        for (int q = b * NS; q < b * NS + HOLD; q++)
            copy_stream(ws, q, hb, s);
}

/* The known label whose hold (state HOLD of the context L-L+L) is nearest
 * to pose, in precision-weighted squared distance. */
void shg_sy_nearest_hold(const shg_model *m, const double *pose, char out[SHG_LABEL_MAX])
{
    double best = INFINITY;
    for (int i = 0; i < shg_model_nlabels(m); i++) {
        const char *lab = shg_model_label(m, i);
        char ctx[SHG_CONTEXT_MAX];
        /* with a shape table, a trained shape: its transitions were seen */
        if ((shg_model_shapes(m) && !shg_model_label_trained(m, lab)) ||
            shg_model_context(m, NULL, lab, lab, lab, ctx))
            continue;
        double dist = 0;
        for (int s = 0; s < SHG_NSTREAM; s++) {
            const double *mu, *var;
            shg_model_stream_pdf(m, ctx, HOLD, s, &mu, &var);
            for (int c = 0; c < NF; c++) {
                double dd = pose[s * NF + c] - mu[c];
                dist += dd * dd / var[c];
            }
        }
        if (dist < best) {
            best = dist;
            snprintf(out, SHG_LABEL_MAX, "%s", lab);
        }
    }
}

/* ---- generation under constraints -------------------------------------- */

static void variances(long T, const double *x, double *var)
{
    double mean[M] = {0};
    for (int c = 0; c < M; c++)
        var[c] = 0;
    for (long t = 0; t < T; t++)
        for (int c = 0; c < M; c++)
            mean[c] += x[t * M + c];
    for (int c = 0; c < M; c++)
        mean[c] /= (double)T;
    for (long t = 0; t < T; t++)
        for (int c = 0; c < M; c++) {
            double e = x[t * M + c] - mean[c];
            var[c] += e * e;
        }
    for (int c = 0; c < M; c++)
        var[c] /= (double)T;
}

/* Dimensions with a frame outside the joint limits (flags in bad). */
static int out_of_limits(long T, const double *x, const double *lo, const double *hi,
                         unsigned char *bad)
{
    int n = 0;
    memset(bad, 0, M);
    for (long t = 0; t < T; t++)
        for (int c = 0; c < M; c++) {
            double v = x[t * M + c];
            if ((v < lo[c] || v > hi[c]) && !bad[c]) {
                bad[c] = 1;
                n++;
            }
        }
    return n;
}

/* GV generation with a bounded target: w * min(GV mean, GV_MAX_GAIN x the
 * MLPG variance) per angle.  GV restores the variance MLPG's smoothing
 * takes away, about half of it (0.56 of the recordings' here, docs/
 * experiment.md; similar in speech); the trained GV mean is the variance
 * of a whole corpus recording, and on a short request, or one that mostly
 * holds, scaling to it blows small motions up (-76..172 degrees for a lone
 * p).  Then per angle the largest fraction of the step from the MLPG
 * variance to that target (bisection, 7 halvings) whose GV trajectory
 * keeps the joint limits. */
#define GV_MAX_GAIN 2.0
static shg_status past_deadline(shg_err *err, const char *stage)
{
    return shg_errf(err, SHG_ETIMEDOUT, "the synthesis passed its deadline (in %s)", stage);
}

static shg_status gv_bounded(const shg_model *m, const shg_windows *win, int S, const int *d,
                             long T, const shg_synth_opts *o, shg_synth_ws *ws, const double *lo,
                             const double *hi, double *x, shg_err *err)
{
    const double *gvm, *gvv;
    shg_model_gv(m, &gvm, &gvv);
    double vmlpg[M], target[M], tg[M], gp[M], flo[M], fhi[M], f[M];
    shg_status st = shg_mlpg_states(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL, x, err);
    if (st)
        return st;
    variances(T, x, vmlpg);
    for (int c = 0; c < M; c++) {
        target[c] = o->gv_weight * fmin(gvm[c], GV_MAX_GAIN * vmlpg[c]);
        gp[c] = 1.0 / gvv[c];
        flo[c] = 0;
        fhi[c] = 1;
        f[c] = 1;
    }
    unsigned char bad[M], ever[M] = {0};
    for (int it = 0; it <= 8; it++) {
        if (shg_deadline_passed(o->deadline))
            return past_deadline(err, "GV");
        for (int c = 0; c < M; c++)
            tg[c] = fmax(1e-9, vmlpg[c] + f[c] * (target[c] - vmlpg[c]));
        st = shg_mlpg_states(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, tg, gp, x, err);
        if (st)
            return st;
        int nb = out_of_limits(T, x, lo, hi, bad);
        if (it == 8 || (nb == 0 && it == 0))
            break;
        int any_ever = 0;
        for (int c = 0; c < M; c++) {
            if (bad[c]) {
                ever[c] = 1;
                fhi[c] = f[c];
            } else if (ever[c]) {
                flo[c] = f[c];
            }
            any_ever |= ever[c];
        }
        if (!any_ever)
            break;
        for (int c = 0; c < M; c++)
            if (ever[c])
                f[c] = it == 7 ? flo[c] : 0.5 * (flo[c] + fhi[c]); /* last: the feasible end */
    }
    return SHG_OK;
}


/* Hold the entries of fix (NAN free) and keep the joint limits: x is the
 * unconstrained trajectory on entry (kept in plain); each round solves the
 * minimum-energy correction for the held values (the constrained optimum
 * is the plain one plus it; for a posterior draw it is the draw
 * conditioned on them), then holds at its limit every entry still
 * outside.  The set only grows; a final clamp removes what rounding
 * leaves (below 1e-9 degrees). */
static shg_status constrain(const shg_windows *win, int S, const int *d, long T, int nfix,
                            double deadline, shg_synth_ws *ws, const double *lo, const double *hi,
                            double *x, shg_err *err)
{
    double *fix = ws->fix, *plain = ws->aux2, *rel = ws->aux;
    size_t n = (size_t)T * M;
    memcpy(plain, x, n * sizeof *x);
    for (int round = 0; round < 16; round++) {
        if (shg_deadline_passed(deadline))
            return past_deadline(err, "the joint limits");
        int added = 0;
        for (size_t i = 0; i < n; i++) {
            int c = (int)(i % M);
            if (isnan(fix[i]) && (x[i] < lo[c] || x[i] > hi[c])) {
                fix[i] = x[i] < lo[c] ? lo[c] : hi[c];
                added++;
            }
        }
        if (!added && (round > 0 || nfix == 0))
            break;
        for (size_t i = 0; i < n; i++)
            rel[i] = isnan(fix[i]) ? NAN : fix[i] - plain[i];
        shg_mlpg_extra ex = {.fix = rel, .homogeneous = 1};
        shg_status st = shg_mlpg_states_ex(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL,
                                           &ex, x, err);
        if (st)
            return st;
        for (size_t i = 0; i < n; i++)
            x[i] += plain[i];
    }
    for (size_t i = 0; i < n; i++) {
        int c = (int)(i % M);
        x[i] = x[i] < lo[c] ? lo[c] : x[i] > hi[c] ? hi[c] : x[i];
    }
    return SHG_OK;
}

/* The contact solver (contact.h) on x; its statistics into o's counters. */
shg_status shg_sy_contact(const shg_windows *win, int S, const int *d, long T, int nheld,
                          const shg_synth_opts *o, shg_synth_ws *ws, double *x, shg_err *err)
{
    shg_contact_problem p = {.win = win,
                             .S = S,
                             .d = d,
                             .T = T,
                             .mean = ws->mean,
                             .ivar = ws->ivar,
                             .held = nheld ? ws->fix : NULL,
                             .nheld = nheld,
                             .start_pose = o->has_start_pose,
                             .deadline = o->deadline};
    shg_contact_stats cs;
    shg_status st = shg_contact_free(ws->contact, ws->mlpg, &p, x, &cs, err);
    if (!st && o->contact_iters)
        *o->contact_iters = cs.iters;
    if (!st && o->contact_frames)
        *o->contact_frames = cs.frames;
    if (!st && o->contact_work)
        *o->contact_work = cs.work;
    return st;
}

shg_status shg_sy_generate(const shg_model *m, const shg_windows *win, int S, const int *d,
                           long T, double fps, const shg_synth_opts *o, shg_synth_ws *ws,
                           shg_rng *rng, double *x, shg_err *err)
{
    double lo[M], hi[M];
    for (int c = 0; c < M; c++)
        shg_channel_limits(c, &lo[c], &hi[c]);
    size_t n = (size_t)T * M;
    /* the scratch of draws and held values (3 x 360 bytes a frame) only
     * when they are needed */
    if ((o->variation > 0 || o->has_start_pose) && !shg_sy_reserve_frames(ws, (size_t)T))
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    double *noise = NULL;
    if (o->variation > 0) {
        noise = ws->aux;
        for (size_t i = 0; i < n; i++)
            noise[i] = o->variation * shg_rng_normal(rng);
    }
    shg_status st;
    /* 1. the unconstrained trajectory: MLPG (+ a posterior draw) or GV */
    if (o->gv) {
        st = gv_bounded(m, win, S, d, T, o, ws, lo, hi, x, err);
        if (!st && noise) {
            shg_mlpg_extra ex = {.noise = noise, .homogeneous = 1};
            st = shg_mlpg_states_ex(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL, &ex,
                                    ws->aux2, err);
            for (size_t i = 0; !st && i < n; i++)
                x[i] += ws->aux2[i];
        }
    } else {
        shg_mlpg_extra ex = {.noise = noise, .homogeneous = 0};
        st = shg_mlpg_states_ex(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, NULL, NULL, &ex, x,
                                err);
    }
    if (st)
        return st;
    if (o->contact_iters)
        *o->contact_iters = 0;
    if (o->contact_frames)
        *o->contact_frames = 0;
    if (o->contact_work)
        *o->contact_work = 0;
    /* 2. held values: the start pose (and velocity), then the limits */
    if (!o->has_start_pose) {
        unsigned char bad[M];
        if (!out_of_limits(T, x, lo, hi, bad))
            return o->allow_penetration ? SHG_OK : shg_sy_contact(win, S, d, T, 0, o, ws, x, err);
        if (!shg_sy_reserve_frames(ws, (size_t)T))
            return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < n; i++)
        ws->fix[i] = NAN;
    int held = shg_sy_start_frames(o, T, fps, ws->fix);
    st = constrain(win, S, d, T, held * M, o->deadline, ws, lo, hi, x, err);
    if (st || o->allow_penetration)
        return st;
    /* 3. no interpenetration */
    return shg_sy_contact(win, S, d, T, held, o, ws, x, err);
}

int shg_sy_start_frames(const shg_synth_opts *o, long T, double fps, double *fix)
{
    if (!o->has_start_pose)
        return 0;
    for (int c = 0; c < M; c++)
        fix[c] = o->start_pose[c];
    if (!o->has_start_velocity || T < 2)
        return 1;
    for (int c = 0; c < M; c++) {
        double lo, hi, v = o->start_pose[c] + o->start_velocity[c] / fps;
        shg_channel_limits(c, &lo, &hi);
        fix[M + c] = v < lo ? lo : v > hi ? hi : v;
    }
    return 2;
}

/* The options a request may not combine or exceed. */
shg_status shg_sy_check_opts(int n, const shg_synth_opts *o, shg_err *err)
{
    if (n < 1)
        return shg_errf(err, SHG_EINVAL, "no labels to synthesise");
    if (!(o->speed > 0 && isfinite(o->speed)))
        return shg_errf(err, SHG_EINVAL, "speed must be a positive number, got %g", o->speed);
    if (o->mode == SHG_SYNTH_PAPER && (o->variation > 0 || o->has_start_pose))
        return shg_errf(err, SHG_EINVAL,
                        "the paper's method takes no variation and no start pose");
    if (!(o->variation >= 0 && o->variation <= SHG_SYNTH_VARIATION_MAX))
        return shg_errf(err, SHG_EINVAL, "variation must be in [0, %g], got %g",
                        SHG_SYNTH_VARIATION_MAX, o->variation);
    if (o->has_start_pose)
        for (int c = 0; c < M; c++) {
            double lo, hi, v = o->start_pose[c];
            shg_channel_limits(c, &lo, &hi);
            if (!(v >= lo && v <= hi))
                return shg_errf(err, SHG_EINVAL,
                                "start pose angle %d (%s) is %g, outside its joint limits [%g, %g]",
                                c, shg_channel_name(c), v, lo, hi);
        }
    if (o->has_start_velocity) {
        if (!o->has_start_pose)
            return shg_errf(err, SHG_EINVAL, "a start velocity needs a start pose");
        for (int c = 0; c < M; c++)
            if (!(fabs(o->start_velocity[c]) <= SHG_SYNTH_START_VELOCITY_MAX))
                return shg_errf(err, SHG_EINVAL,
                                "start velocity %d (%s) is %g; at most %g degrees per second", c,
                                shg_channel_name(c), o->start_velocity[c],
                                SHG_SYNTH_START_VELOCITY_MAX);
    }
    return SHG_OK;
}

/* 1-2. Each label's context (prev0: the label a start pose comes from, or
 * "") and its state duration pdfs (dm, dv: n x NS), a drawn length with
 * variation. */
void shg_sy_contexts(const shg_model *m, const shg_synth_label *labels, int n,
                                   const char *prev0, const shg_synth_opts *o, int vary,
                                   shg_rng *rng, shg_synth_segment *seg, double *dm, double *dv)
{
    for (int k = 0; k < n; k++) {
        shg_synth_segment *s = &seg[k];
        snprintf(s->label, SHG_LABEL_MAX, "%s", labels[k].label);
        shg_model_context(m, o->shapes,
                          k > 0 ? labels[k - 1].label : k == 0 && prev0[0] ? prev0 : NULL,
                          labels[k].label, k + 1 < n ? labels[k + 1].label : NULL, s->context);
        const double *mu, *var;
        shg_model_dur_pdf(m, s->context, &mu, &var);
        memcpy(dm + (size_t)k * NS, mu, NS * sizeof *dm);
        memcpy(dv + (size_t)k * NS, var, NS * sizeof *dv);
        if (vary && o->variation > 0) {
            /* a draw of the label's whole duration from its own variance,
             * spread over the states as hts_engine_API spreads a target
             * (rho: each state moves by rho times its variance) */
            double sm = 0, sv = 0;
            for (int i = 0; i < NS; i++)
                sm += mu[i], sv += var[i];
            double L = sm + o->variation * sqrt(shg_model_dur_total_var(m, s->context)) *
                                shg_rng_normal(rng);
            double rho = (fmax(L, NS) - sm) / sv;
            for (int i = 0; i < NS; i++)
                dm[(size_t)k * NS + i] = fmax(1.0, mu[i] + rho * var[i]);
        }
    }
}

/* The state durations d (n x NS frames): targets per label, speed over
 * each run of labels without. */
void shg_sy_durations(const shg_synth_label *labels, int n, double speed, double fps,
                            const double *dm, const double *dv, int *d)
{
    for (int k = 0; k < n;) {
        if (labels[k].seconds > 0) {
            shg_dur_target(dm + (size_t)k * NS, dv + (size_t)k * NS, NS, labels[k].seconds * fps,
                           d + (size_t)k * NS);
            k++;
            continue;
        }
        int e = k;
        while (e < n && labels[e].seconds <= 0)
            e++;
        int ns = (e - k) * NS;
        if (speed == 1.0) {
            shg_dur_default(dm + (size_t)k * NS, ns, d + (size_t)k * NS);
        } else {
            double sm = 0;
            for (int i = 0; i < ns; i++)
                sm += dm[(size_t)k * NS + (size_t)i];
            shg_dur_target(dm + (size_t)k * NS, dv + (size_t)k * NS, ns, sm / speed,
                           d + (size_t)k * NS);
        }
        k = e;
    }
}

/* 3. Per-state means and precisions of labels k0..k1 (seg: their
 * contexts) into ws, label k at states (k - k0) * NS (the solver applies
 * the boundary rule). */
void shg_sy_state_pdfs(const shg_model *m, const shg_synth_segment *seg, int k0, int k1,
                       shg_synth_ws *ws)
{
    for (int k = k0; k <= k1; k++)
        for (int i = 0; i < NS; i++) {
            double *ms = ws->mean + (size_t)((k - k0) * NS + i) * SHG_NWIN * M;
            double *ps = ws->ivar + (size_t)((k - k0) * NS + i) * SHG_NWIN * M;
            for (int s = 0; s < SHG_NSTREAM; s++) {
                const double *mu, *var;
                shg_model_stream_pdf(m, seg[k].context, i, s, &mu, &var);
                for (int w = 0; w < SHG_NWIN; w++)
                    for (int c = 0; c < SHG_STREAM_STATIC; c++) {
                        ms[w * M + s * 9 + c] = mu[w * 9 + c];
                        ps[w * M + s * 9 + c] = 1.0 / var[w * 9 + c];
                    }
            }
        }
}

/* An instance's own pose: each label's states shifted together by an
 * offset of the hold state's static spread (the HMM's frames are
 * independent given the state, so a posterior draw alone varies the pose
 * of a hold by a fraction of it). */
void shg_sy_vary_poses(int n, double variation, shg_rng *rng, shg_synth_ws *ws)
{
    for (int k = 0; k < n; k++) /* the labels in ws */
        for (int c = 0; c < M; c++) {
            double off =
                variation * shg_rng_normal(rng) / sqrt(st_ivar(ws, k * NS + HOLD, 0)[c]);
            for (int i = 0; i < NS; i++)
                st_mean(ws, k * NS + i, 0)[c] += off;
        }
}

/* Posture continuity, the edges at rest, and the arrival from a start
 * pose (prev0: the label it comes from) on the state pdfs of labels
 * k0..k1 of the n (in ws as shg_sy_state_pdfs puts them): the boundaries
 * between them, and the edges among them. */
void shg_sy_hold_postures(const shg_model *m, const shg_synth_label *labels, int n, int k0,
                          int k1, const char *prev0, const shg_synth_opts *o, shg_synth_ws *ws)
{
    for (int s = 0; s < SHG_NSTREAM; s++) {
        for (int k = k0 + 1; k <= k1 && o->posture_hold; k++)
            if (shg_synth_same_posture_in(m, o->shapes, s, labels[k - 1].label, labels[k].label))
                hold_boundary(ws, k - 1 - k0, k - k0, s);
        if (o->hold_edges && !o->has_start_pose && k0 == 0)
            hold_boundary(ws, -1, 0, s);
        if (o->hold_edges && k1 == n - 1)
            hold_boundary(ws, k1 - k0, -1, s);
    }
    /* from a start pose, a finger whose posture the label it comes
     * from shares goes straight to the hold (the constraint bends the
     * start); the others arrive by the trained transition */
    for (int s = 0; s < SHG_NSTREAM && prev0[0] && o->posture_hold && k0 == 0; s++)
        if (shg_synth_same_posture_in(m, o->shapes, s, prev0, labels[0].label))
            for (int q = 0; q < HOLD; q++)
                copy_stream(ws, q, HOLD, s);
}

/* The per-frame pdfs the solver uses (format "pdf"), T x 270. */
void shg_sy_frame_pdfs(const shg_windows *win, int S, const int *d, long T,
                       const shg_synth_ws *ws, double *pdf)
{
    long t = 0;
    for (int q0 = 0; q0 < S; q0++)
        for (int j = 0; j < d[q0]; j++, t++) {
            double *q = pdf + (size_t)t * 2 * SHG_NWIN * M;
            const double *ms = ws->mean + (size_t)q0 * SHG_NWIN * M;
            const double *ps = ws->ivar + (size_t)q0 * SHG_NWIN * M;
            for (int w = 0; w < SHG_NWIN; w++) {
                int out_of = t - win->L[w] < 0 || t + win->L[w] >= T;
                for (int c = 0; c < M; c++) {
                    q[w * M + c] = ms[w * M + c];
                    q[SHG_NWIN * M + w * M + c] =
                        (w > 0 && out_of) ? INFINITY : 1.0 / ps[w * M + c];
                }
            }
        }
}

/* Baseline SHG_SYNTH_MEANS: each state's static means, no MLPG. */
void shg_sy_gen_means(int S, const int *d, const shg_synth_ws *ws, double *x)
{
    long t = 0;
    for (int q0 = 0; q0 < S; q0++)
        for (int j = 0; j < d[q0]; j++, t++)
            memcpy(x + (size_t)t * M, ws->mean + (size_t)q0 * SHG_NWIN * M, M * sizeof(double));
}

/* Baseline SHG_SYNTH_KEYPOSE: the key pose of label k is its middle
 * state's static means, at the label's middle frame; linear in between,
 * constant outside. */
void shg_sy_gen_keypose(const shg_synth_result *r, long T, const shg_synth_ws *ws, double *x)
{
    int n = r->nseg, k = 0;
    for (long t = 0; t < T; t++) {
        while (k + 1 < n && t >= (r->seg[k + 1].first + r->seg[k + 1].last) / 2)
            k++;
        int c0 = (r->seg[k].first + r->seg[k].last) / 2;
        const double *p0 = ws->mean + (size_t)(k * NS + NS / 2) * SHG_NWIN * M;
        const double *p1 = p0;
        double u = 0;
        if (t > c0 && k + 1 < n) {
            int c1 = (r->seg[k + 1].first + r->seg[k + 1].last) / 2;
            p1 = ws->mean + (size_t)((k + 1) * NS + NS / 2) * SHG_NWIN * M;
            u = (double)(t - c0) / (c1 - c0);
        }
        for (int c = 0; c < M; c++)
            x[(size_t)t * M + c] = (1 - u) * p0[c] + u * p1[c];
    }
}

/* SHG_SYNTH_PAPER: the trees' pdfs as they are, hts_engine_API's GV. */
shg_status shg_sy_gen_paper(const shg_model *m, const shg_windows *win, int S, const int *d,
                            const shg_synth_opts *o, shg_synth_ws *ws, double *x, shg_err *err)
{
    const double *gvm = NULL, *gvv = NULL;
    double gm[M], gp[M];
    if (o->gv) {
        shg_model_gv(m, &gvm, &gvv);
        for (int c = 0; c < M; c++) {
            gm[c] = gvm[c] * o->gv_weight;
            gp[c] = 1.0 / gvv[c];
        }
    }
    return shg_mlpg_states(ws->mlpg, win, S, M, d, ws->mean, ws->ivar, o->gv ? gm : NULL,
                           o->gv ? gp : NULL, x, err);
}
