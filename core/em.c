/* em.c - the EM engine of training (em.h): pools, accumulators, the
 * banded forward-backward pass and the M-step. */
#include "em.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NS SHG_NSTATE
#define NSTR SHG_NSTREAM
#define SD SHG_STREAM_DIM
#define SS SHG_STREAM_STATIC

void shg_em_pool_clear(shg_em_pool *p)
{
    free(p->mean);
    free(p->var);
    free(p->ivar);
    free(p->ldet);
    memset(p, 0, sizeof *p);
}

int shg_em_pool_alloc(shg_em_pool *p, int n)
{
    p->n = n;
    p->mean = calloc((size_t)n * SD, sizeof(double));
    p->var = calloc((size_t)n * SD, sizeof(double));
    p->ivar = calloc((size_t)n * SD, sizeof(double));
    p->ldet = calloc((size_t)n * 3, sizeof(double));
    return p->mean && p->var && p->ivar && p->ldet;
}

void shg_em_pool_refresh(shg_em_pool *p, int id)
{
    for (int w = 0; w < 3; w++) {
        double ld = 0;
        for (int k = 0; k < SS; k++) {
            int d = id * SD + w * SS + k;
            p->ivar[d] = 1.0 / p->var[d];
            ld += log(2 * M_PI * p->var[d]);
        }
        p->ldet[id * 3 + w] = ld;
    }
}

void shg_em_mset_clear(shg_em_mset *m)
{
    free(m->pdf);
    free(m->aself);
    for (int s = 0; s < NSTR; s++)
        shg_em_pool_clear(&m->p[s]);
    memset(m, 0, sizeof *m);
}

int shg_em_mset_alloc(shg_em_mset *m, int nunit, const int npdf[NSTR])
{
    memset(m, 0, sizeof *m);
    m->nunit = nunit;
    m->pdf = calloc((size_t)nunit * NS * NSTR, sizeof *m->pdf);
    m->aself = calloc((size_t)nunit * NS, sizeof *m->aself);
    if (!m->pdf || !m->aself)
        return 0;
    for (int s = 0; s < NSTR; s++)
        if (!shg_em_pool_alloc(&m->p[s], npdf[s]))
            return 0;
    return 1;
}

void shg_em_accum_clear(shg_em_accum *a)
{
    for (int s = 0; s < NSTR; s++) {
        free(a->a[s].occ);
        free(a->a[s].sum);
        free(a->a[s].sq);
    }
    free(a->self);
    free(a->exit);
    memset(a, 0, sizeof *a);
}

int shg_em_accum_alloc(shg_em_accum *a, const shg_em_mset *m)
{
    memset(a, 0, sizeof *a);
    for (int s = 0; s < NSTR; s++) {
        int n = m->p[s].n;
        a->a[s].occ = calloc((size_t)n * 3, sizeof(double));
        a->a[s].sum = calloc((size_t)n * SD, sizeof(double));
        a->a[s].sq = calloc((size_t)n * SD, sizeof(double));
        if (!a->a[s].occ || !a->a[s].sum || !a->a[s].sq)
            return 0;
    }
    a->self = calloc((size_t)m->nunit * NS, sizeof(double));
    a->exit = calloc((size_t)m->nunit * NS, sizeof(double));
    return a->self && a->exit;
}

void shg_em_accum_zero(shg_em_accum *a, const shg_em_mset *m)
{
    for (int s = 0; s < NSTR; s++) {
        int n = m->p[s].n;
        memset(a->a[s].occ, 0, (size_t)n * 3 * sizeof(double));
        memset(a->a[s].sum, 0, (size_t)n * SD * sizeof(double));
        memset(a->a[s].sq, 0, (size_t)n * SD * sizeof(double));
    }
    memset(a->self, 0, (size_t)m->nunit * NS * sizeof(double));
    memset(a->exit, 0, (size_t)m->nunit * NS * sizeof(double));
    a->ll = 0;
    a->frames = 0;
}

/* ---- emission ---------------------------------------------------------- */

double shg_em_stream_ll(const shg_em_pool *p, int id, const double *o, unsigned valid)
{
    const double *m = p->mean + (size_t)id * SD, *iv = p->ivar + (size_t)id * SD;
    const double *ld = p->ldet + (size_t)id * 3;
    double q = 0;
    for (int w = 0; w < 3; w++) {
        if (!(valid & (1u << w)))
            continue;
        q += ld[w];
        for (int k = 0; k < SS; k++) {
            double d = o[w * SS + k] - m[w * SS + k];
            q += d * d * iv[w * SS + k];
        }
    }
    return -0.5 * q;
}

double shg_em_state_ll(const shg_em_mset *M, int unit, int i, const double *o, unsigned valid)
{
    const int *pd = M->pdf + ((size_t)unit * NS + (size_t)i) * NSTR;
    double ll = 0;
    for (int s = 0; s < NSTR; s++)
        ll += shg_em_stream_ll(&M->p[s], pd[s], o + s * SD, valid);
    return ll;
}

void shg_em_add_frame(shg_em_accum *A, const shg_em_mset *M, int unit, int i, const double *o, unsigned valid,
                      double g)
{
    const int *pd = M->pdf + ((size_t)unit * NS + (size_t)i) * NSTR;
    for (int s = 0; s < NSTR; s++) {
        shg_em_pacc *pa = &A->a[s];
        int id = pd[s];
        const double *os = o + s * SD;
        double *sum = pa->sum + (size_t)id * SD, *sq = pa->sq + (size_t)id * SD;
        for (int w = 0; w < 3; w++) {
            if (!(valid & (1u << w)))
                continue;
            pa->occ[(size_t)id * 3 + w] += g;
            for (int k = 0; k < SS; k++) {
                double v = os[w * SS + k];
                sum[w * SS + k] += g * v;
                sq[w * SS + k] += g * v * v;
            }
        }
    }
}

double shg_em_logadd(double a, double b)
{
    if (a == -INFINITY)
        return b;
    if (b == -INFINITY)
        return a;
    return a > b ? a + log1p(exp(b - a)) : b + log1p(exp(a - b));
}

/* ---- forward-backward over a run of segments --------------------------- */

int shg_em_ws_reserve(shg_em_ws *w, int R, size_t total)
{
    if (R > w->capT) {
        int *jl = realloc(w->jlo, (size_t)R * sizeof *jl);
        int *wd = jl ? realloc(w->width, (size_t)R * sizeof *wd) : NULL;
        size_t *of = wd ? realloc(w->off, (size_t)R * sizeof *of) : NULL;
        if (jl)
            w->jlo = jl;
        if (wd)
            w->width = wd;
        if (!of)
            return 0;
        w->off = of;
        w->capT = R;
    }
    if (total > w->cap) {
        double *a = realloc(w->alpha, total * sizeof *a);
        if (a)
            w->alpha = a;
        double *b = a ? realloc(w->beta, total * sizeof *b) : NULL;
        if (b)
            w->beta = b;
        double *e = b ? realloc(w->b, total * sizeof *e) : NULL;
        if (!e)
            return 0;
        w->b = e;
        w->cap = total;
    }
    return 1;
}

void shg_em_ws_clear(shg_em_ws *w)
{
    free(w->alpha);
    free(w->beta);
    free(w->b);
    free(w->jlo);
    free(w->width);
    free(w->off);
    memset(w, 0, sizeof *w);
}

/* Forward-backward for segments [k0, k1) of S over frames [t0, t1); every
 * segment's states may occupy frames within W of its labelled span.
 * Returns the log-likelihood (-INFINITY when no path exists, -NAN on
 * allocation failure).  With A, accumulates statistics; with S->dur,
 * each segment's expected state occupancy. */
double shg_em_fb(const shg_em_mset *M, shg_em_seq *S, int k0, int k1, int t0, int t1, int W, shg_em_accum *A,
                 shg_em_ws *ws)
{
    int R = t1 - t0, K = k1 - k0, J = NS * K;
    if (R < J)
        return -INFINITY;
    /* active segment range per frame */
    if (!shg_em_ws_reserve(ws, R, 0)) {
        ws->oom = 1;
        return NAN;
    }
    size_t total = 0;
    int kmin = k0, kmax = k0;
    for (int r = 0; r < R; r++) {
        int t = t0 + r;
        while (kmin < k1 - 1 && S->end[kmin] + W <= t)
            kmin++;
        while (kmax < k1 - 1 && S->start[kmax + 1] - W <= t)
            kmax++;
        ws->jlo[r] = NS * (kmin - k0);
        ws->width[r] = NS * (kmax - kmin + 1);
        ws->off[r] = total;
        total += (size_t)ws->width[r];
    }
    if (!shg_em_ws_reserve(ws, R, total)) {
        ws->oom = 1;
        return NAN;
    }
    double *al = ws->alpha, *be = ws->beta, *bb = ws->b;
    const int *jlo = ws->jlo, *wd = ws->width;
    const size_t *off = ws->off;
#define IN(r, j) ((j) >= jlo[r] && (j) < jlo[r] + wd[r])
#define AT(arr, r, j) arr[off[r] + (size_t)((j)-jlo[r])]
    for (size_t x = 0; x < total; x++)
        al[x] = be[x] = -INFINITY;
    /* forward */
    for (int r = 0; r < R; r++) {
        const double *o = S->o + (size_t)(t0 + r) * SHG_NFEAT;
        unsigned v = S->valid[t0 + r];
        for (int j = jlo[r]; j < jlo[r] + wd[r]; j++) {
            int k = k0 + j / NS, i = j % NS, u = S->unit[k];
            double a;
            if (r == 0) {
                a = j == 0 ? 0 : -INFINITY;
            } else {
                double a1 = -INFINITY, a2 = -INFINITY;
                if (IN(r - 1, j))
                    a1 = AT(al, r - 1, j) + log(M->aself[(size_t)u * NS + i]);
                if (j > 0 && IN(r - 1, j - 1)) {
                    int kp = k0 + (j - 1) / NS, ip = (j - 1) % NS, up = S->unit[kp];
                    a2 = AT(al, r - 1, j - 1) + log(1 - M->aself[(size_t)up * NS + ip]);
                }
                a = shg_em_logadd(a1, a2);
            }
            if (a == -INFINITY)
                continue;
            double e = shg_em_state_ll(M, u, i, o, v);
            AT(bb, r, j) = e;
            AT(al, r, j) = a + e;
        }
    }
    if (!IN(R - 1, J - 1) || AT(al, R - 1, J - 1) == -INFINITY)
        return -INFINITY;
    double LL = AT(al, R - 1, J - 1);
    /* backward */
    AT(be, R - 1, J - 1) = 0;
    for (int r = R - 2; r >= 0; r--) {
        for (int j = jlo[r]; j < jlo[r] + wd[r]; j++) {
            if (AT(al, r, j) == -INFINITY)
                continue;
            int k = k0 + j / NS, i = j % NS, u = S->unit[k];
            double as = M->aself[(size_t)u * NS + i];
            double x1 = -INFINITY, x2 = -INFINITY;
            if (IN(r + 1, j) && AT(al, r + 1, j) != -INFINITY)
                x1 = log(as) + AT(bb, r + 1, j) + AT(be, r + 1, j);
            if (j + 1 < J && IN(r + 1, j + 1) && AT(al, r + 1, j + 1) != -INFINITY)
                x2 = log(1 - as) + AT(bb, r + 1, j + 1) + AT(be, r + 1, j + 1);
            AT(be, r, j) = shg_em_logadd(x1, x2);
        }
    }
    if (S->dur)
        for (int k = k0; k < k1; k++)
            for (int i = 0; i < NS; i++)
                S->dur[(size_t)k * NS + i] = 0;
    if (A || S->dur) {
        for (int r = 0; r < R; r++) {
            const double *o = S->o + (size_t)(t0 + r) * SHG_NFEAT;
            unsigned v = S->valid[t0 + r];
            for (int j = jlo[r]; j < jlo[r] + wd[r]; j++) {
                double a = AT(al, r, j), b = AT(be, r, j);
                if (a == -INFINITY || b == -INFINITY)
                    continue;
                double g = exp(a + b - LL);
                if (g < SHG_EM_GAMMA_MIN)
                    continue;
                int k = k0 + j / NS, i = j % NS, u = S->unit[k];
                if (S->dur)
                    S->dur[(size_t)k * NS + i] += g;
                if (!A)
                    continue;
                shg_em_add_frame(A, M, u, i, o, v, g);
                if (r + 1 < R) {
                    double as = M->aself[(size_t)u * NS + i];
                    if (IN(r + 1, j) && AT(al, r + 1, j) != -INFINITY)
                        A->self[(size_t)u * NS + i] +=
                            exp(a + log(as) + AT(bb, r + 1, j) + AT(be, r + 1, j) - LL);
                    if (j + 1 < J && IN(r + 1, j + 1) && AT(al, r + 1, j + 1) != -INFINITY)
                        A->exit[(size_t)u * NS + i] +=
                            exp(a + log(1 - as) + AT(bb, r + 1, j + 1) + AT(be, r + 1, j + 1) - LL);
                }
            }
        }
        if (A) {
            A->ll += LL;
            A->frames += R;
        }
    }
#undef IN
#undef AT
    return LL;
}

/* ---- M-step ------------------------------------------------------------ */

void shg_em_mstep(shg_em_mset *M, const shg_em_accum *A, const double *floor, int update_trans)
{
    for (int s = 0; s < NSTR; s++) {
        shg_em_pool *p = &M->p[s];
        const shg_em_pacc *pa = &A->a[s];
        for (int id = 0; id < p->n; id++) {
            for (int w = 0; w < 3; w++) {
                double g = pa->occ[(size_t)id * 3 + w];
                if (g < SHG_EM_MIN_OCC) {
                    /* no data for this window: keep the pdf, but never one
                     * that was not set (a zero variance is a NaN later) */
                    for (int k = 0; k < SS; k++) {
                        size_t d = (size_t)id * SD + (size_t)(w * SS + k);
                        double f = floor[s * SD + w * SS + k];
                        if (!(p->var[d] >= f))
                            p->var[d] = f;
                    }
                    continue;
                }
                for (int k = 0; k < SS; k++) {
                    size_t d = (size_t)id * SD + (size_t)(w * SS + k);
                    double m = pa->sum[d] / g, v = pa->sq[d] / g - m * m;
                    double f = floor[s * SD + w * SS + k];
                    p->mean[d] = m;
                    p->var[d] = v > f ? v : f;
                }
            }
            shg_em_pool_refresh(p, id);
        }
    }
    if (update_trans)
        for (int x = 0; x < M->nunit * NS; x++) {
            double n = A->self[x] + A->exit[x];
            if (n < SHG_EM_MIN_OCC)
                continue;
            double a = A->self[x] / n;
            M->aself[x] = a < 0.01 ? 0.01 : a > 0.99 ? 0.99 : a;
        }
}
