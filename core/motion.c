/* motion.c - motion measures (see motion.h). */
#include "motion.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hand.h"
#include "hand_volume.h"
#include "rng.h"

int shg_motion_hold_frame(const shg_synth_result *r, int k)
{
    const shg_synth_segment *s = &r->seg[k];
    int f = s->first;
    for (int i = 0; i < SHG_NSTATE / 2; i++)
        f += s->dur[i];
    return f + s->dur[SHG_NSTATE / 2] / 2;
}

double shg_motion_dip(const shg_synth_result *r, int k, int finger, int *channel)
{
    int a = shg_motion_hold_frame(r, k), b = shg_motion_hold_frame(r, k + 1);
    double worst = 0;
    int wc = finger * 9;
    for (int c = finger * 9; c < finger * 9 + 9; c++) {
        double ha = r->angles[(size_t)a * SHG_NCHAN + (size_t)c];
        double hb = r->angles[(size_t)b * SHG_NCHAN + (size_t)c];
        double lo = fmin(ha, hb), hi = fmax(ha, hb);
        for (int t = a; t <= b; t++) {
            double v = r->angles[(size_t)t * SHG_NCHAN + (size_t)c];
            double e = v < lo ? lo - v : v > hi ? v - hi : 0;
            if (e > worst) {
                worst = e;
                wc = c;
            }
        }
    }
    if (channel)
        *channel = wc;
    return worst;
}

double shg_motion_edge(const shg_synth_result *r, int last)
{
    int k = last ? r->nseg - 1 : 0, h = shg_motion_hold_frame(r, k);
    int t = last ? r->nframes - 1 : 0;
    double worst = 0;
    for (int c = 0; c < SHG_NCHAN; c++)
        worst = fmax(worst, fabs(r->angles[(size_t)t * SHG_NCHAN + (size_t)c] -
                                 r->angles[(size_t)h * SHG_NCHAN + (size_t)c]));
    return worst;
}

long shg_motion_outside(const double *frames, long T)
{
    double lo[SHG_NCHAN], hi[SHG_NCHAN];
    for (int c = 0; c < SHG_NCHAN; c++)
        shg_channel_limits(c, &lo[c], &hi[c]);
    long n = 0;
    for (long t = 0; t < T; t++) {
        int out = 0;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double v = frames[t * SHG_NCHAN + c];
            out |= !(v >= lo[c] && v <= hi[c]);
        }
        n += out;
    }
    return n;
}

double shg_motion_max_step(const double *frames, long T)
{
    double worst = 0;
    for (long t = 0; t + 1 < T; t++)
        for (int c = 0; c < SHG_NCHAN; c++)
            worst = fmax(worst, fabs(frames[(t + 1) * SHG_NCHAN + c] - frames[t * SHG_NCHAN + c]));
    return worst;
}

void shg_contact_stats_of(const double *frames, long T, shg_contact_stats *out)
{
    memset(out, 0, sizeof *out);
    out->frames = T;
    out->min_clear = INFINITY;
    const shg_seg_pair *pairs = shg_contact_pairs();
    const shg_skeleton *sk = shg_skeleton_default();
    for (long t = 0; t < T; t++) {
        double clear[SHG_NPAIRS];
        double m = shg_hand_clearances(sk, frames + (size_t)t * SHG_NCHAN, 1.0, clear, NULL);
        if (m < out->min_clear)
            out->min_clear = m;
        if (m >= 1.0)
            continue;
        double gmin[SHG_CONTACT_GROUPS][SHG_CONTACT_GROUPS];
        for (int g = 0; g < SHG_CONTACT_GROUPS; g++)
            for (int h = 0; h < SHG_CONTACT_GROUPS; h++)
                gmin[g][h] = INFINITY;
        for (int p = 0; p < SHG_NPAIRS; p++) {
            int g = pairs[p].a / 3, h = pairs[p].b == SHG_SEG_PALM ? 5 : pairs[p].b / 3;
            if (clear[p] < gmin[g][h])
                gmin[g][h] = clear[p];
        }
        int pen = 0;
        for (int g = 0; g < SHG_CONTACT_GROUPS; g++)
            for (int h = g; h < SHG_CONTACT_GROUPS; h++) {
                double c = gmin[g][h];
                if (c < 1.0)
                    out->pair_near[g][h]++;
                if (c < 0) {
                    pen = 1;
                    out->pair_frames[g][h]++;
                    if (-c > out->pair_depth[g][h])
                        out->pair_depth[g][h] = -c;
                    if (-c > out->depth_max)
                        out->depth_max = -c;
                }
            }
        out->pen_frames += pen;
    }
    if (T == 0)
        out->min_clear = 0;
}

const char *shg_contact_group_name(int g, int h, char *buf, size_t n)
{
    snprintf(buf, n, "%s-%s", g < 5 ? shg_finger_name(g) : "palm", h < 5 ? shg_finger_name(h) : "palm");
    return buf;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double pct(const double *sorted, size_t n, double p)
{
    if (n == 0)
        return NAN;
    double k = p * (double)(n - 1);
    size_t i = (size_t)k;
    double f = k - (double)i;
    return i + 1 < n ? sorted[i] * (1 - f) + sorted[i + 1] * f : sorted[n - 1];
}

shg_status shg_motion_stats_of(const double *frames, long T, double fps, shg_motion_stats *out)
{
    /* the flexion (X) angles of the finger MCP and PIP joints, the ones
     * every source measures well (docs/calibration.md) */
    static const int chans[] = {10, 13, 19, 22, 28, 31, 37, 40};
    const int nc = (int)(sizeof chans / sizeof chans[0]);
    size_t nv = (size_t)(T > 1 ? T - 1 : 0) * (size_t)nc;
    double *sp = malloc((nv ? nv : 1) * sizeof *sp);
    double *jk = malloc((nv ? nv : 1) * sizeof *jk);
    if (!sp || !jk) {
        free(sp);
        free(jk);
        return SHG_ENOMEM;
    }
    size_t ns = 0, nj = 0, nhf = 0, nstill = 0;
    double hf = 0, range = 0, still_hf = 0;
    for (int k = 0; k < nc; k++) {
        int c = chans[k];
        double lo = 1e300, hi = -1e300;
        for (long t = 0; t < T; t++) {
            double x = frames[t * SHG_NCHAN + c];
            lo = x < lo ? x : lo;
            hi = x > hi ? x : hi;
            if (t + 1 < T)
                sp[ns++] = fabs(frames[(t + 1) * SHG_NCHAN + c] - x) * fps;
            if (t >= 1 && t + 1 < T) {
                double a = frames[(t - 1) * SHG_NCHAN + c], b = frames[(t + 1) * SHG_NCHAN + c];
                double res = x - 0.5 * (a + b);
                hf += res * res;
                nhf++;
                if (fabs(b - a) * fps / 2 < 15) { /* nearly still */
                    still_hf += res * res;
                    nstill++;
                }
            }
            if (t >= 2 && t + 1 < T) {
                const double *f0 = frames + (t - 2) * SHG_NCHAN;
                double j3 = f0[3 * SHG_NCHAN + c] - 3 * f0[2 * SHG_NCHAN + c] +
                            3 * f0[SHG_NCHAN + c] - f0[c];
                jk[nj++] = fabs(j3) * fps * fps * fps;
            }
        }
        range += hi - lo;
    }
    qsort(sp, ns, sizeof *sp, cmp_double);
    qsort(jk, nj, sizeof *jk, cmp_double);
    out->speed_p50 = pct(sp, ns, 0.5);
    out->speed_p95 = pct(sp, ns, 0.95);
    out->speed_p99 = pct(sp, ns, 0.99);
    out->speed_max = ns ? sp[ns - 1] : NAN;
    out->jerk_p50 = pct(jk, nj, 0.5);
    out->jerk_p95 = pct(jk, nj, 0.95);
    out->hf_rms = nhf ? sqrt(hf / (double)nhf) : NAN;
    out->hf_rms_still = nstill ? sqrt(still_hf / (double)nstill) : NAN;
    out->range_mean = range / nc;
    free(sp);
    free(jk);
    return SHG_OK;
}

/* ---- the report -------------------------------------------------------- */

#define MAXL SHG_MODEL_MAX_LABELS

typedef struct {
    const shg_model *m;
    shg_synth_ws *ws;
    int nl;
    char lab[MAXL][SHG_LABEL_MAX];
} rep;

static shg_status run(rep *R, const char *const *labels, int n, const shg_synth_opts *o,
                      shg_synth_result **res, shg_err *err)
{
    shg_synth_label *v = calloc((size_t)n, sizeof *v);
    if (!v)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    for (int k = 0; k < n; k++)
        snprintf(v[k].label, SHG_LABEL_MAX, "%s", labels[k]);
    shg_status st = shg_synthesize(R->m, v, n, o, R->ws, res, err);
    free(v);
    return st;
}

/* worst dip over the boundaries of res where a finger keeps its posture */
typedef struct {
    double worst;
    char at[96];
    int over5, over10, boundaries;
} dipstat;

static void dips_of(rep *R, const shg_synth_result *res, dipstat *d)
{
    for (int k = 0; k + 1 < res->nseg; k++) {
        double bw = 0;
        for (int f = 0; f < SHG_NFINGERS; f++) {
            if (!shg_synth_same_posture(R->m, f, res->seg[k].label, res->seg[k + 1].label))
                continue;
            int c;
            double x = shg_motion_dip(res, k, f, &c);
            bw = fmax(bw, x);
            if (x > d->worst) {
                d->worst = x;
                snprintf(d->at, sizeof d->at, "%s %s %s", res->seg[k].label,
                         res->seg[k + 1].label, shg_channel_name(c));
            }
        }
        d->boundaries++;
        d->over5 += bw > 5;
        d->over10 += bw > 10;
    }
}

static void dip_json(shg_dbuf *b, const char *name, const dipstat *d)
{
    shg_dbuf_printf(b, "\"%s\":{\"boundaries\":%d,\"worst_dip\":%.2f,\"at\":\"%s\",\"over_5\":%d,"
                       "\"over_10\":%d}",
                    name, d->boundaries, d->worst, d->at, d->over5, d->over10);
}

/* sd over instances of each label's hold values, mean over labels and
 * angles; durations of the instances */
typedef struct {
    double sum[MAXL][SHG_NCHAN], sum2[MAXL][SHG_NCHAN];
    int cnt[MAXL];
    double dsum, dsum2;
    int dmin, dmax, dn;
} spread;

static void spread_add(spread *s, int li, const double *pose, int frames)
{
    for (int c = 0; c < SHG_NCHAN; c++) {
        s->sum[li][c] += pose[c];
        s->sum2[li][c] += pose[c] * pose[c];
    }
    s->cnt[li]++;
    s->dsum += frames;
    s->dsum2 += (double)frames * frames;
    s->dmin = s->dn && s->dmin < frames ? s->dmin : frames;
    s->dmax = s->dn && s->dmax > frames ? s->dmax : frames;
    s->dn++;
}

static double spread_hold(const spread *s, int nl)
{
    double t = 0;
    int n = 0;
    for (int l = 0; l < nl; l++) {
        if (s->cnt[l] < 2)
            continue;
        for (int c = 0; c < SHG_NCHAN; c++) {
            double mu = s->sum[l][c] / s->cnt[l];
            double v = (s->sum2[l][c] - s->cnt[l] * mu * mu) / (s->cnt[l] - 1);
            t += sqrt(fmax(0, v));
            n++;
        }
    }
    return n ? t / n : NAN;
}

static void spread_json(shg_dbuf *b, const char *name, const spread *s, int nl, double rest)
{
    double mu = s->dn ? s->dsum / s->dn : NAN;
    double sd = s->dn > 1 ? sqrt(fmax(0, (s->dsum2 - s->dn * mu * mu) / (s->dn - 1))) : NAN;
    shg_dbuf_printf(b,
                    "\"%s\":{\"hold_spread\":%.3f,\"duration_mean\":%.1f,\"duration_sd\":%.1f,"
                    "\"duration_min\":%d,\"duration_max\":%d,\"rest_residual\":%.4f}",
                    name, spread_hold(s, nl), mu, sd, s->dmin, s->dmax, rest);
}

static int label_index(const rep *R, const char *l)
{
    for (int i = 0; i < R->nl; i++)
        if (!strcmp(R->lab[i], l))
            return i;
    return -1;
}

static void spread_of_result(rep *R, const shg_synth_result *res, spread *s)
{
    for (int k = 0; k < res->nseg; k++) {
        int li = label_index(R, res->seg[k].label);
        if (li >= 0)
            spread_add(s, li, res->angles + (size_t)shg_motion_hold_frame(res, k) * SHG_NCHAN,
                       res->seg[k].last - res->seg[k].first + 1);
    }
}

shg_status shg_motion_report(const shg_model *m, const shg_motion_report_opts *o, shg_dbuf *out,
                             shg_err *err)
{
    rep R = {.m = m};
    const char *text = shg_model_labels_text(m);
    while (R.nl < shg_model_nlabels(m) && R.nl < MAXL) {
        snprintf(R.lab[R.nl], SHG_LABEL_MAX, "%s", shg_model_label(m, R.nl));
        R.nl++;
    }
    if (R.nl == 0)
        return shg_errf(err, SHG_EINVAL, "the model knows no labels");
    int N = o->nrandom > 1 ? o->nrandom : 200;
    const char **rnd = malloc((size_t)N * sizeof *rnd);
    spread *sp0 = calloc(1, sizeof *sp0), *sp1 = calloc(1, sizeof *sp1),
           *spc = calloc(1, sizeof *spc);
    shg_status st = shg_synth_ws_new(&R.ws);
    if (!rnd || !sp0 || !sp1 || !spc || st) {
        free(rnd), free(sp0), free(sp1), free(spc);
        shg_synth_ws_free(R.ws);
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    }
    shg_rng rng;
    shg_rng_seed(&rng, o->seed);
    for (int i = 0; i < N; i++)
        rnd[i] = R.lab[shg_rng_int(&rng, R.nl)];
    shg_synth_opts base;
    shg_synth_default_opts(&base);
    if (o->paper)
        base.mode = SHG_SYNTH_PAPER;
    shg_synth_result *res = NULL;
    shg_dbuf_printf(out, "{\"model\":\"%s\",\"method\":\"%s\",\"labels\":\"%s\",\"seed\":%llu,",
                    shg_model_version(m), o->paper ? "paper" : "shigusa", text,
                    (unsigned long long)o->seed);
    /* dips: pairs and random */
    dipstat dp = {0}, dr = {0};
    for (int a = 0; a < R.nl && !st; a++)
        for (int b = 0; b < R.nl && !st; b++) {
            const char *two[2] = {R.lab[a], R.lab[b]};
            if (!(st = run(&R, two, 2, &base, &res, err)))
                dips_of(&R, res, &dp);
            shg_synth_result_free(res);
            res = NULL;
        }
    if (!st && !(st = run(&R, rnd, N, &base, &res, err))) {
        dips_of(&R, res, &dr);
        shg_motion_stats ms;
        if (!shg_motion_stats_of(res->angles, res->nframes, res->fps, &ms))
            spread_of_result(&R, res, sp0);
        spread_json(out, "variation_0", sp0, R.nl, ms.hf_rms_still);
        shg_dbuf_printf(out, ",");
    }
    shg_synth_result_free(res);
    res = NULL;
    if (st)
        goto done;
    dip_json(out, "pairs", &dp);
    shg_dbuf_printf(out, ",");
    dip_json(out, "random", &dr);
    /* edges of single labels */
    double ef = 0, el = 0;
    char efa[SHG_LABEL_MAX] = "", ela[SHG_LABEL_MAX] = "";
    for (int a = 0; a < R.nl && !st; a++) {
        const char *one[1] = {R.lab[a]};
        if (!(st = run(&R, one, 1, &base, &res, err))) {
            double x = shg_motion_edge(res, 0), y = shg_motion_edge(res, 1);
            if (x >= ef)
                ef = x, snprintf(efa, sizeof efa, "%s", R.lab[a]);
            if (y >= el)
                el = y, snprintf(ela, sizeof ela, "%s", R.lab[a]);
        }
        shg_synth_result_free(res);
        res = NULL;
    }
    if (st)
        goto done;
    shg_dbuf_printf(out, ",\"edges\":{\"first\":%.2f,\"first_at\":\"%s\",\"last\":%.2f,"
                         "\"last_at\":\"%s\"},\"modes\":[",
                    ef, efa, el, ela);
    /* modes: outside the limits, largest step, jerk */
    static const struct {
        const char *name;
        int gv;
        double speed, variation;
    } modes[] = {{"plain", 0, 1, 0},       {"gv", 1, 1, 0},        {"speed 0.5", 0, 0.5, 0},
                 {"speed 2", 0, 2, 0},     {"gv speed 2", 1, 2, 0}, {"variation 1", 0, 1, 1},
                 {"gv variation 1", 1, 1, 1}};
    double rest1 = NAN;
    for (size_t i = 0; i < sizeof modes / sizeof modes[0] && !st; i++) {
        shg_synth_opts so = base;
        so.gv = modes[i].gv;
        so.speed = modes[i].speed;
        so.variation = modes[i].variation;
        so.seed = o->seed + 1;
        if (o->paper && so.variation > 0)
            continue;
        long outside = 0, frames = 0;
        double step = 0, jerk = 0;
        for (int a = 0; a <= R.nl * R.nl + R.nl && !st; a++) {
            /* every single, every pair, then the random sequence */
            const char *two[2];
            const char *const *v = two;
            int n;
            if (a < R.nl) {
                two[0] = R.lab[a];
                n = 1;
            } else if (a < R.nl + R.nl * R.nl) {
                two[0] = R.lab[(a - R.nl) / R.nl];
                two[1] = R.lab[(a - R.nl) % R.nl];
                n = 2;
            } else {
                v = rnd;
                n = N;
            }
            if ((st = run(&R, v, n, &so, &res, err)))
                break;
            outside += shg_motion_outside(res->angles, res->nframes);
            frames += res->nframes;
            step = fmax(step, shg_motion_max_step(res->angles, res->nframes));
            if (n == N) {
                shg_motion_stats ms;
                if (!shg_motion_stats_of(res->angles, res->nframes, res->fps, &ms))
                    jerk = ms.jerk_p95;
                if (!strcmp(modes[i].name, "variation 1")) {
                    spread_of_result(&R, res, sp1);
                    rest1 = ms.hf_rms_still;
                }
            }
            shg_synth_result_free(res);
            res = NULL;
        }
        shg_dbuf_printf(out,
                        "{\"mode\":\"%s\",\"frames\":%ld,\"outside\":%ld,\"max_step\":%.2f,"
                        "\"jerk_p95\":%.0f},",
                        modes[i].name, frames, outside, step, jerk);
    }
    if (st)
        goto done;
    if (out->len && out->data[out->len - 1] == ',')
        out->len--;
    shg_dbuf_printf(out, "]");
    /* joins: the random labels as requests of 10; the next request without
     * and with the start pose (and velocity) of the last frame played: with
     * it, its first frame is that frame plus its velocity (the jump from
     * there), and the second difference across the join */
    double jw = 0, jp = 0, dv = 0;
    int nreq = N / 10;
    shg_synth_result *prev = NULL;
    for (int q = 0; q < nreq && !st; q++) {
        shg_synth_opts so = base;
        shg_synth_result *a = NULL, *b = NULL;
        if ((st = run(&R, rnd + q * 10, 10, &so, &a, err)))
            break;
        if (prev) {
            const double *last = prev->angles + (size_t)(prev->nframes - 1) * SHG_NCHAN;
            const double *pen = last - SHG_NCHAN;
            for (int c = 0; c < SHG_NCHAN; c++)
                jw = fmax(jw, fabs(a->angles[c] - last[c]));
            if (!o->paper) {
                shg_synth_continue_from(&so, prev->angles, prev->nframes, prev->fps);
                if ((st = run(&R, rnd + q * 10, 10, &so, &b, err))) {
                    shg_synth_result_free(a);
                    break;
                }
                for (int c = 0; c < SHG_NCHAN; c++) {
                    double lo, hi, want = 2 * last[c] - pen[c];
                    shg_channel_limits(c, &lo, &hi);
                    want = want < lo ? lo : want > hi ? hi : want;
                    jp = fmax(jp, fabs(b->angles[c] - want));
                    if (b->nframes > 1)
                        dv = fmax(dv, fabs((b->angles[SHG_NCHAN + c] - b->angles[c]) -
                                           (b->angles[c] - last[c])));
                }
                shg_synth_result_free(a);
                a = b; /* the client plays the continued request */
            }
        }
        shg_synth_result_free(prev);
        prev = a;
    }
    shg_synth_result_free(prev);
    if (st)
        goto done;
    shg_dbuf_printf(out, ",\"join\":{\"requests\":%d,\"jump_without_start\":%.2f", nreq, jw);
    if (!o->paper)
        shg_dbuf_printf(out, ",\"jump_with_start\":%.2g,\"step_change_with_start\":%.3f", jp, dv);
    shg_dbuf_printf(out, "}");
    if (sp1->dn) {
        shg_dbuf_printf(out, ",");
        spread_json(out, "variation_1", sp1, R.nl, rest1);
    }
    if (o->corpus) {
        const shg_recording *c = o->corpus;
        for (int k = 0; k < c->nseg; k++) {
            int li = label_index(&R, c->seg[k].label);
            if (li >= 0)
                spread_add(spc, li, c->frames + (size_t)((c->seg[k].start + c->seg[k].end) / 2) * SHG_NCHAN,
                           c->seg[k].end - c->seg[k].start);
        }
        shg_motion_stats ms;
        if (!shg_motion_stats_of(c->frames, c->nframes, c->fps, &ms)) {
            shg_dbuf_printf(out, ",");
            spread_json(out, "corpus", spc, R.nl, ms.hf_rms_still);
        }
    }
    shg_dbuf_printf(out, "}\n");
done:
    shg_synth_result_free(res);
    shg_synth_ws_free(R.ws);
    free(rnd), free(sp0), free(sp1), free(spc);
    return st ? st : out->status;
}
