/* pinch.c - holding a thumb-to-fingertip contact (pinch.h). */
#include "pinch.h"

#include <math.h>
#include <string.h>

#include "hand_separate.h"
#include "hand_volume.h"

#define CONTACT_MARGIN 0.02 /* mm: the non-penetration check's */
#define RAMP 3              /* frames at each end of a synthesised hold */

int shg_pinch_pair(void)
{
    const shg_seg_pair *pr = shg_contact_pairs();
    for (int i = 0; i < SHG_NPAIRS; i++)
        if ((pr[i].a == 2 && pr[i].b == 5) || (pr[i].a == 5 && pr[i].b == 2))
            return i;
    return -1;
}

void shg_pinch_hold(const shg_skeleton *sk, double *x, double w)
{
    int pair = shg_pinch_pair();
    if (pair < 0 || w <= 0)
        return;
    double x0[9];
    memcpy(x0, x, sizeof x0);
    double g0[SHG_NCHAN];
    if (shg_pair_clearance_grad(sk, x, pair, g0) > SHG_PINCH_REACH)
        return;
    for (int it = 0; it < 20; it++) {
        double g[SHG_NCHAN];
        double c = shg_pair_clearance_grad(sk, x, pair, g);
        double gg = 0;
        for (int k = 0; k < 9; k++)
            gg += g[k] * g[k];
        if (fabs(c - SHG_PINCH_GAP) < 0.005 || gg < 1e-12)
            break;
        for (int k = 0; k < 9; k++) {
            double lo, hi, v = x[k] - g[k] * (c - SHG_PINCH_GAP) / gg;
            shg_channel_limits(k, &lo, &hi);
            x[k] = v < lo ? lo : v > hi ? hi : v;
        }
    }
    if (w < 1)
        for (int k = 0; k < 9; k++)
            x[k] = x0[k] + w * (x[k] - x0[k]);
}

/* Is segment k a pinch (its thumb's state)? */
static int is_pinch(const shg_model *m, const shg_shapes *extra, const shg_synth_segment *s)
{
    const shg_shape *sh = shg_model_shape(m, extra, s->label);
    return sh && sh->code[SHG_THUMB] == 'K';
}

/* First and last frame of segment s's hold: its longest state. */
static void hold_of(const shg_synth_segment *s, int *a, int *b)
{
    int h = 0;
    *a = s->first;
    for (int i = 1; i < SHG_NSTATE; i++)
        if (s->dur[i] > s->dur[h])
            h = i;
    for (int i = 0; i < h; i++)
        *a += s->dur[i];
    *b = *a + s->dur[h] - 1;
    if (*b > s->last)
        *b = s->last;
}

int shg_pinch_hold_frames(const shg_model *m, const shg_shapes *extra, const shg_synth_result *r,
                          int t0, int t1, double *x)
{
    const shg_skeleton *sk = shg_skeleton_default();
    int moved = 0;
    for (int k = 0; k < r->nseg; k++) {
        if (!is_pinch(m, extra, &r->seg[k]))
            continue;
        /* a run of pinches holds on through its transitions */
        int k1 = k;
        while (k1 + 1 < r->nseg && is_pinch(m, extra, &r->seg[k1 + 1]))
            k1++;
        int a, b, a1, b1;
        hold_of(&r->seg[k], &a, &b);
        hold_of(&r->seg[k1], &a1, &b1);
        b = b1;
        for (int t = a < t0 ? t0 : a; t <= b && t < t1; t++) {
            int in = t - a + 1, out = b - t + 1;
            double w = fmin(1.0, fmin(in, out) / (double)(RAMP + 1));
            double *xt = x + (size_t)(t - t0) * SHG_NCHAN;
            shg_pinch_hold(sk, xt, w);
            shg_hand_separate(sk, xt, CONTACT_MARGIN, NULL);
            moved++;
        }
        k = k1;
    }
    return moved;
}

int shg_pinch_hold_result(const shg_model *m, const shg_shapes *extra, shg_synth_result *r)
{
    return shg_pinch_hold_frames(m, extra, r, 0, r->nframes, r->angles);
}
