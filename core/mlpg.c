/* mlpg.c - banded LDL' solution of W'U^-1W x = W'U^-1 mu, all dimensions at once.
 *
 * One streaming pass over the frames: row t of W'U^-1W and of W'U^-1 mu is
 * gathered from the pdfs of frames t-Lmax..t+Lmax (held in registers), then
 * factored and forward-substituted at once; only the multipliers L and
 * g/D are kept per frame for the backward pass.  Dimensions are processed
 * four at a time (GCC vector extensions: AVX2 in the x86-64-v3 clone, two
 * SSE2 halves otherwise); they are padded internally to a multiple of 4,
 * the padding lanes carrying a unit static precision and zero mean.  The
 * pdfs are read per state, so the input stays in the cache: from padded
 * copies when states last a few frames, else (a pdf per frame) where the
 * caller keeps them.  For the default windows the rows are summed from
 * their 16 nonzero terms only, in the general code's order (same bits).
 *
 * long-file: the kernels and the helpers they inline must share one
 * translation unit (static, always inlined into each target clone, so no
 * call crosses the default clone's ABI); the setup around them is small. */
#include "mlpg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* (not under ThreadSanitizer: the ifunc resolver of target_clones runs at
 * load time, before TSan's runtime is up, and crashes instrumented) */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && \
    !defined(__SANITIZE_THREAD__)
#define HOT __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define HOT
#endif

/* Helpers that take or return vectors are static and always inlined into
 * the clones, so no call ever crosses the default clone's ABI; GCC's note
 * that such a call would pass AVX vectors differently is silenced. */
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

#define RMAX (2 * SHG_WIN_MAXL + 1)
#define LANES 4
typedef double vd __attribute__((vector_size(LANES * sizeof(double))));
/* lane masks of comparisons */
typedef long long vl __attribute__((vector_size(LANES * sizeof(long long))));
/* the same, at any double's alignment (the caller's unpadded rows) */
typedef double vdu __attribute__((vector_size(LANES * sizeof(double)), aligned(sizeof(double))));

struct shg_mlpg_ws {
    size_t capT, capS;
    int capP, capB;
    double *L;   /* T x B x P: multipliers L(t, t+j), j = 1..B */
    double *y;   /* T x P: g_t / D_t, then the solution */
    double *A0;  /* T x (B+1) x P: W'U^-1W, kept only for GV */
    double *b;   /* T x P: W'U^-1 mu, kept only for GV */
    double *gs;  /* T x P: GV scratch */
    double *D;   /* RMAX x 2P: recent pivots and forward-substitution values
                  * (ring_D, ring_g; side by side, for fewer live pointers) */
    double *pp;  /* S x SHG_NWIN x P: precisions, padded */
    double *pm;  /* S x SHG_NWIN x P: precision x mean, padded */
    double *rowc; /* S x (B+2) x P: the row of an interior frame of each state */
    unsigned char *have_rowc; /* S */
    int *state;  /* T: state of each frame */
    unsigned char *valid; /* T: observed windows of each frame */
    unsigned char *fixrow; /* T: frame has a held dimension (extras) */
    double *tmp; /* (2 Lmax + 2) x 64: a row being gathered, GV scratch */
    const double *mean, *ivar; /* the caller's pdfs (mean NULL: homogeneous) */
    int M, padded; /* padded: gather_row1s reads pp and pm (else M >= LANES) */
    double *Di;  /* T x P: 1 / pivot of every frame, when the factorisation is kept */
    size_t capDi;
    int kept_T, kept_M, kept_P, kept_B; /* the kept factorisation (kept_T 0: none) */
};

shg_status shg_mlpg_ws_new(shg_mlpg_ws **out)
{
    *out = calloc(1, sizeof **out);
    return *out ? SHG_OK : SHG_ENOMEM;
}

void shg_mlpg_ws_free(shg_mlpg_ws *ws)
{
    if (!ws)
        return;
    free(ws->L);
    free(ws->y);
    free(ws->A0);
    free(ws->b);
    free(ws->gs);
    free(ws->D);
    free(ws->pp);
    free(ws->pm);
    free(ws->rowc);
    free(ws->have_rowc);
    free(ws->state);
    free(ws->valid);
    free(ws->fixrow);
    free(ws->tmp);
    free(ws->Di);
    free(ws);
}

/* 32-byte aligned (re)allocation; contents are not kept. */
static int agrow(double **p, size_t n)
{
    void *q = NULL;
    if (posix_memalign(&q, 32, (n ? n : 1) * sizeof(double)))
        return 0;
    free(*p);
    *p = q;
    return 1;
}

static int reserve(shg_mlpg_ws *ws, size_t T, size_t S, int P, int B, int gv)
{
    int grow_t = T > ws->capT || P > ws->capP || B > ws->capB;
    size_t nt = T > ws->capT ? T : ws->capT, ns = S > ws->capS ? S : ws->capS;
    int np = P > ws->capP ? P : ws->capP, nbb = B > ws->capB ? B : ws->capB;
    if (grow_t) {
        if (!agrow(&ws->L, nt * (size_t)nbb * (size_t)np) || !agrow(&ws->y, nt * (size_t)np) ||
            !agrow(&ws->tmp, (size_t)(2 * SHG_WIN_MAXL + 2) * 64) ||
            !agrow(&ws->D, RMAX * 2 * (size_t)np))
            return 0;
        int *st = realloc(ws->state, nt * sizeof *st);
        if (!st)
            return 0;
        ws->state = st;
        unsigned char *v = realloc(ws->valid, nt);
        if (!v)
            return 0;
        ws->valid = v;
        unsigned char *fr = realloc(ws->fixrow, nt);
        if (!fr)
            return 0;
        ws->fixrow = fr;
        free(ws->A0), free(ws->b), free(ws->gs);
        ws->A0 = ws->b = ws->gs = NULL;
    }
    if (grow_t || S > ws->capS) {
        if (!agrow(&ws->pp, ns * SHG_NWIN * (size_t)np) || !agrow(&ws->pm, ns * SHG_NWIN * (size_t)np) ||
            !agrow(&ws->rowc, ns * (size_t)(nbb + 2) * (size_t)np))
            return 0;
        unsigned char *h = realloc(ws->have_rowc, ns);
        if (!h)
            return 0;
        ws->have_rowc = h;
    }
    ws->capT = nt;
    ws->capS = ns;
    ws->capP = np;
    ws->capB = nbb;
    if (gv && !ws->A0) {
        if (!agrow(&ws->A0, nt * (size_t)(nbb + 1) * (size_t)np) || !agrow(&ws->b, nt * (size_t)np) ||
            !agrow(&ws->gs, nt * (size_t)np))
            return 0;
    }
    return 1;
}

/* Pivot and forward-substitution value of frame t in the ring. */
static inline double *ring_D(const shg_mlpg_ws *ws, int t, int P)
{
    return ws->D + (size_t)(t % RMAX) * 2 * (size_t)P;
}

static inline double *ring_g(const shg_mlpg_ws *ws, int t, int P)
{
    return ring_D(ws, t, P) + P;
}

/* Nonzero window terms merged by target: frame tau = t + Lmax - r adds
 * a[r][j][n] p_n to band j of row t and c[r][n] p_n mu_n to its right side. */
typedef struct {
    int j, n; /* band (A terms), window */
    double w;
} term;

typedef struct {
    int Lm, B;
    int L[SHG_NWIN];
    int na[RMAX], nc[RMAX];            /* terms per row offset r */
    term ta[RMAX][RMAX * SHG_NWIN];    /* [r]: band j += w p_n */
    term tc[RMAX][SHG_NWIN];           /* [r]: right side += w p_n mu_n */
    double a[RMAX][RMAX][SHG_NWIN];    /* the same weights, dense: [r][j][n] */
    double c[RMAX][SHG_NWIN];          /* [r][n] */
    int sparse1;                       /* Lm 1, nonzeros only where gather_row1s adds */
    int dflt;                          /* sparse1 with the default windows' weights */
} stencil;

static void stencil_make(const shg_windows *w, stencil *st)
{
    double a[RMAX][RMAX][SHG_NWIN], c[RMAX][SHG_NWIN];
    memset(st, 0, sizeof *st);
    memset(a, 0, sizeof a);
    memset(c, 0, sizeof c);
    for (int n = 0; n < SHG_NWIN; n++) {
        st->L[n] = w->L[n];
        st->Lm = w->L[n] > st->Lm ? w->L[n] : st->Lm;
    }
    st->B = 2 * st->Lm;
    for (int n = 0; n < SHG_NWIN; n++) {
        int L = w->L[n];
        for (int i = -L; i <= L; i++) {
            double wi = w->w[n][i + L];
            c[i + st->Lm][n] += wi;
            for (int k = i; k <= L; k++)
                a[i + st->Lm][k - i][n] += wi * w->w[n][k + L];
        }
    }
    memcpy(st->a, a, sizeof a);
    memcpy(st->c, c, sizeof c);
    /* the terms of the default kind of windows, [r][j][n] and [r][n] */
    static const unsigned char ka[3][3][SHG_NWIN] = {
        {{0, 1, 1}, {0, 0, 1}, {0, 1, 1}}, {{1, 0, 1}, {0, 0, 1}, {0, 0, 0}}, {{0, 1, 1}, {0, 0, 0}, {0, 0, 0}}};
    static const unsigned char kc[3][SHG_NWIN] = {{0, 1, 1}, {1, 0, 1}, {0, 1, 1}};
    st->sparse1 = st->Lm == 1;
    for (int r = 0; r < 3 && st->sparse1; r++)
        for (int n = 0; n < SHG_NWIN; n++) {
            if (c[r][n] != 0 && !kc[r][n])
                st->sparse1 = 0;
            for (int j = 0; j < 3; j++)
                if (a[r][j][n] != 0 && !ka[r][j][n])
                    st->sparse1 = 0;
        }
    /* the weights row1d has as constants: static 1, delta
     * (-0.5, 0, 0.5), acceleration (1, -2, 1) */
    st->dflt = st->sparse1 && a[0][0][1] == 0.25 && a[0][0][2] == 1 && a[0][1][2] == -2 &&
               a[0][2][1] == -0.25 && a[0][2][2] == 1 && a[1][0][0] == 1 && a[1][0][2] == 4 &&
               a[1][1][2] == -2 && a[2][0][1] == 0.25 && a[2][0][2] == 1 && c[0][1] == -0.5 &&
               c[0][2] == 1 && c[1][0] == 1 && c[1][2] == -2 && c[2][1] == 0.5 && c[2][2] == 1;
    for (int r = 0; r <= 2 * st->Lm; r++)
        for (int n = 0; n < SHG_NWIN; n++) {
            if (c[r][n] != 0)
                st->tc[r][st->nc[r]++] = (term){0, n, c[r][n]};
            for (int j = 0; j <= st->B; j++)
                if (a[r][j][n] != 0)
                    st->ta[r][st->na[r]++] = (term){j, n, a[r][j][n]};
        }
}

/* Gather row t of W'U^-1W (bands 0..B) and of W'U^-1 mu (slot B+1) into
 * row, P lanes, from the pdfs of frames t + Lm - r. */
HOT static void gather_row(const shg_mlpg_ws *ws, const stencil *sc, int t, int T, int P,
                           double *restrict row)
{
    const int B = sc->B, Lm = sc->Lm;
    memset(row, 0, (size_t)(B + 2) * (size_t)P * sizeof *row);
    for (int r = 0; r <= 2 * Lm; r++) {
        int tau = t + Lm - r;
        if (tau < 0 || tau >= T)
            continue;
        unsigned v = ws->valid[tau];
        const double *pp = ws->pp + (size_t)ws->state[tau] * SHG_NWIN * (size_t)P;
        const double *pm = ws->pm + (size_t)ws->state[tau] * SHG_NWIN * (size_t)P;
        for (int q = 0; q < sc->na[r]; q++) {
            const term *tq = &sc->ta[r][q];
            if (t + tq->j >= T || !(v >> tq->n & 1))
                continue;
            double w = tq->w;
            const double *restrict src = pp + (size_t)tq->n * (size_t)P;
            double *restrict dst = row + (size_t)tq->j * (size_t)P;
            for (int d = 0; d < P; d++)
                dst[d] += w * src[d];
        }
        for (int q = 0; q < sc->nc[r]; q++) {
            if (!(v >> sc->tc[r][q].n & 1))
                continue;
            double w = sc->tc[r][q].w;
            const double *restrict src = pm + (size_t)sc->tc[r][q].n * (size_t)P;
            double *restrict dst = row + (size_t)(B + 1) * (size_t)P;
            for (int d = 0; d < P; d++)
                dst[d] += w * src[d];
        }
    }
}

/* gather_row for windows of half-width at most 1 (B = 2, the default
 * ones): every weight of the dense stencil applied per group of lanes with
 * the four sums in registers (a weight 0, or a window not observed or a
 * frame outside, adds 0 exactly), the sums in gather_row's order: the same
 * bits, without its memset and its load and store per term. */
HOT static void gather_row1(const shg_mlpg_ws *ws, const stencil *sc, int t, int T, int P,
                            double *restrict row)
{
    static const double zero[64] __attribute__((aligned(32)));
    const double *pp[3][SHG_NWIN], *pm[3][SHG_NWIN];
    for (int r = 0; r < 3; r++) {
        int tau = t + 1 - r;
        unsigned v = tau >= 0 && tau < T ? ws->valid[tau] : 0;
        size_t base = tau >= 0 && tau < T ? (size_t)ws->state[tau] * SHG_NWIN * (size_t)P : 0;
        for (int n = 0; n < SHG_NWIN; n++) {
            int on = v >> n & 1;
            pp[r][n] = on ? ws->pp + base + (size_t)n * (size_t)P : zero;
            pm[r][n] = on ? ws->pm + base + (size_t)n * (size_t)P : zero;
        }
    }
    double keep1 = t + 1 < T, keep2 = t + 2 < T;
    for (int d = 0; d < P; d += LANES) {
        vd a0 = {0}, a1 = {0}, a2 = {0}, b = {0};
        for (int r = 0; r < 3; r++)
            for (int n = 0; n < SHG_NWIN; n++) {
                vd p = *(const vd *)(pp[r][n] + d);
                a0 += sc->a[r][0][n] * p;
                a1 += sc->a[r][1][n] * p;
                a2 += sc->a[r][2][n] * p;
                b += sc->c[r][n] * *(const vd *)(pm[r][n] + d);
            }
        *(vd *)(row + d) = a0;
        *(vd *)(row + (size_t)P + d) = keep1 ? a1 : (vd){0};
        *(vd *)(row + 2 * (size_t)P + d) = keep2 ? a2 : (vd){0};
        *(vd *)(row + 3 * (size_t)P + d) = b;
    }
}

/* Lanes d.. of a row of M values; in the last group, when M is not a
 * multiple of LANES, the lanes past the row hold pad (the padding lanes'
 * value). */
static inline __attribute__((always_inline)) vd lanes_at(const double *p, int d, int M,
                                                          double pad)
{
    if (d + LANES <= M)
        return *(const vdu *)(p + d);
    vd v;
    for (int l = 0; l < LANES; l++)
        v[l] = d + l < M ? p[d + l] : pad;
    return v;
}

/* gather_row1 for the windows of the default kind (static, a 3-tap delta
 * with a zero centre, a 3-tap acceleration: the stencil's nonzero weights
 * are at most the 16 below): only those terms, in gather_row1's order.
 * A term gather_row1 adds besides them has weight 0 and adds 0 exactly,
 * so the sums are the same bits.  The pdfs are read from the padded
 * copies (ws->padded) or where the caller keeps them, rows of M values,
 * the precision-weighted mean then formed here as pad_pdfs forms it. */
typedef struct {
    const double *iv[3][SHG_NWIN], *mu[3][SHG_NWIN]; /* [r][n]: pdf of frame t+1-r */
} src1;

static inline __attribute__((always_inline)) void
row1s_lanes(const stencil *sc, const src1 *restrict s, int padded, int d, int M, int P,
            double keep1, double keep2, double *restrict row)
{
#define IV(r, n) lanes_at(s->iv[r][n], d, M, (n) == 0)
#define PM(r, n) (padded ? *(const vd *)(s->mu[r][n] + d) : IV(r, n) * lanes_at(s->mu[r][n], d, M, 0))
    vd a0 = {0}, a1 = {0}, a2 = {0}, b = {0};
    vd p01 = IV(0, 1), p02 = IV(0, 2), p10 = IV(1, 0), p12 = IV(1, 2), p21 = IV(2, 1), p22 = IV(2, 2);
    a0 += sc->a[0][0][1] * p01;
    a2 += sc->a[0][2][1] * p01;
    b += sc->c[0][1] * PM(0, 1);
    a0 += sc->a[0][0][2] * p02;
    a1 += sc->a[0][1][2] * p02;
    a2 += sc->a[0][2][2] * p02;
    b += sc->c[0][2] * PM(0, 2);
    a0 += sc->a[1][0][0] * p10;
    b += sc->c[1][0] * PM(1, 0);
    a0 += sc->a[1][0][2] * p12;
    a1 += sc->a[1][1][2] * p12;
    b += sc->c[1][2] * PM(1, 2);
    a0 += sc->a[2][0][1] * p21;
    b += sc->c[2][1] * PM(2, 1);
    a0 += sc->a[2][0][2] * p22;
    b += sc->c[2][2] * PM(2, 2);
#undef IV
#undef PM
    *(vd *)(row + d) = a0;
    *(vd *)(row + (size_t)P + d) = keep1 ? a1 : (vd){0};
    *(vd *)(row + 2 * (size_t)P + d) = keep2 ? a2 : (vd){0};
    *(vd *)(row + 3 * (size_t)P + d) = b;
}

/* row1s_lanes for the default windows on three consecutive states with
 * every window observed, the pdfs of frames t-1, t, t+1 one after another
 * from iv and mu, M a constant: the same products (each a power of two
 * times a value, exact) summed in the same order, so the same bits, with
 * no pointers or weights to hold. */
static inline __attribute__((always_inline)) void
row1d(const double *restrict iv, const double *restrict mu, const int M, int P, double keep1,
      double keep2, double *restrict row)
{
    for (int d = 0; d < P; d += LANES) {
        /* [r][n] at (2 - r) 3M + n M: frame t+1 is r = 0 */
#define IV(r, n) lanes_at(iv + (2 - (r)) * 3 * M + (n) * M, d, M, (n) == 0)
#define PM(r, n) (IV(r, n) * lanes_at(mu + (2 - (r)) * 3 * M + (n) * M, d, M, 0))
        vd a0 = {0}, a1 = {0}, a2 = {0}, b = {0};
        vd p01 = IV(0, 1), p02 = IV(0, 2), p12 = IV(1, 2), p22 = IV(2, 2);
        a0 += 0.25 * p01;
        a2 += -0.25 * p01;
        b += -0.5 * PM(0, 1);
        a0 += p02;
        a1 += -2.0 * p02;
        a2 += p02;
        b += PM(0, 2);
        a0 += IV(1, 0);
        b += PM(1, 0);
        a0 += 4.0 * p12;
        a1 += -2.0 * p12;
        b += -2.0 * PM(1, 2);
        a0 += 0.25 * IV(2, 1);
        b += 0.5 * PM(2, 1);
        a0 += p22;
        b += PM(2, 2);
#undef IV
#undef PM
        *(vd *)(row + d) = a0;
        *(vd *)(row + (size_t)P + d) = keep1 ? a1 : (vd){0};
        *(vd *)(row + 2 * (size_t)P + d) = keep2 ? a2 : (vd){0};
        *(vd *)(row + 3 * (size_t)P + d) = b;
    }
}

HOT static void gather_row1s(const shg_mlpg_ws *ws, const stencil *sc, int t, int T, int P,
                             double *restrict row)
{
    static const double zero[64] __attribute__((aligned(32)));
    const int M = ws->M, padded = ws->padded;
    double keep1 = t + 1 < T, keep2 = t + 2 < T;
    const unsigned all = (1u << SHG_NWIN) - 1;
    if (sc->dflt && !padded && ws->mean && t >= 1 && t + 1 < T && ws->valid[t - 1] == all &&
        ws->valid[t] == all && ws->valid[t + 1] == all && ws->state[t] == ws->state[t - 1] + 1 &&
        ws->state[t + 1] == ws->state[t] + 1) {
        size_t at = (size_t)ws->state[t - 1] * SHG_NWIN * (size_t)M;
        if (M == 45)
            row1d(ws->ivar + at, ws->mean + at, 45, P, keep1, keep2, row);
        else
            row1d(ws->ivar + at, ws->mean + at, M, P, keep1, keep2, row);
        return;
    }
    const int stride = padded ? P : M;
    const double *iv = padded ? ws->pp : ws->ivar, *mu = padded ? ws->pm : ws->mean;
    src1 s;
    for (int r = 0; r < 3; r++) {
        int tau = t + 1 - r;
        unsigned v = tau >= 0 && tau < T ? ws->valid[tau] : 0;
        size_t st0 = tau >= 0 && tau < T ? (size_t)ws->state[tau] * SHG_NWIN : 0;
        for (int n = 0; n < SHG_NWIN; n++) {
            int on = v >> n & 1;
            size_t at = (st0 + (size_t)n) * (size_t)stride;
            s.iv[r][n] = on ? iv + at : zero;
            s.mu[r][n] = on && mu ? mu + at : zero;
        }
    }
    for (int d = 0; d < P; d += LANES)
        row1s_lanes(sc, &s, padded, d, stride, P, keep1, keep2, row);
}

/* The padded per-state precisions and precision-weighted means (0 for
 * the homogeneous system); the padding lanes have a unit static precision
 * and mean 0. */
HOT static void pad_pdfs(shg_mlpg_ws *ws, int S, int M, int P, const double *restrict mean,
                         const double *restrict ivar, int homog)
{
    for (int s = 0; s < S; s++)
        for (int n = 0; n < SHG_NWIN; n++) {
            const double *restrict iv = ivar + ((size_t)s * SHG_NWIN + (size_t)n) * (size_t)M;
            const double *restrict mu = mean + ((size_t)s * SHG_NWIN + (size_t)n) * (size_t)M;
            double *restrict pp = ws->pp + ((size_t)s * SHG_NWIN + (size_t)n) * (size_t)P;
            double *restrict pm = ws->pm + ((size_t)s * SHG_NWIN + (size_t)n) * (size_t)P;
            memcpy(pp, iv, (size_t)M * sizeof *pp);
            if (homog)
                memset(pm, 0, (size_t)M * sizeof *pm);
            else
                for (int d = 0; d < M; d++)
                    pm[d] = iv[d] * mu[d];
            for (int d = M; d < P; d++) {
                pp[d] = n == 0 ? 1.0 : 0.0;
                pm[d] = 0.0;
            }
        }
}

/* Is frame t interior to its state: frames t-Lm..t+Lm in the same state,
 * every window observed?  Then its row depends on the state only. */
static int interior(const shg_mlpg_ws *ws, int t, int T, int Lm)
{
    if (t - Lm < 0 || t + Lm >= T || ws->valid[t - Lm] != ws->valid[t + Lm])
        return 0;
    int s = ws->state[t];
    return ws->state[t - Lm] == s && ws->state[t + Lm] == s &&
           ws->valid[t - Lm] == (1u << SHG_NWIN) - 1 && ws->valid[t + Lm] == (1u << SHG_NWIN) - 1;
}

/* Row t gathered into row, by the kernel the stencil allows. */
static inline void gather(const shg_mlpg_ws *ws, const stencil *sc, int t, int T, int P,
                          double *row)
{
    (sc->sparse1 ? gather_row1s : sc->Lm == 1 ? gather_row1 : gather_row)(ws, sc, t, T, P, row);
}

/* Row t of the system (bands 0..B, right side in slot B+1): an interior
 * frame's from its state's cache, else gathered; with the extras' targets
 * and held values added (in scratch); kept for GV when asked. */
HOT static const double *row_of(shg_mlpg_ws *ws, const stencil *sc, int t, int T, int P, int M,
                                int keep, const shg_mlpg_extra *ex, double *restrict scratch)
{
    const int B = sc->B;
    const double *row;
    if (interior(ws, t, T, sc->Lm)) {
        int s = ws->state[t];
        double *c = ws->rowc + (size_t)s * (size_t)(B + 2) * (size_t)P;
        if (!ws->have_rowc[s]) {
            gather(ws, sc, t, T, P, c);
            ws->have_rowc[s] = 1;
        }
        row = c;
    } else {
        gather(ws, sc, t, T, P, scratch);
        row = scratch;
    }
    if (ex && ex->target && (ws->fixrow[t] & 2)) {
        if (row != scratch)
            memcpy(scratch, row, (size_t)(B + 2) * (size_t)P * sizeof *row);
        const double *v = ex->target + (size_t)t * (size_t)M;
        for (int d = 0; d < M; d++)
            if (!isnan(v[d])) {
                scratch[d] += ex->target_w[d];
                scratch[(size_t)(B + 1) * (size_t)P + d] += ex->target_w[d] * v[d];
            }
        row = scratch;
    }
    if (ex && ex->fix && (ws->fixrow[t] & 1)) {
        /* a held value: a penalty 1e10 times the row's own diagonal on the
         * static term (the big entry sits on the diagonal, so the LDL'
         * factorisation stays exact for the other frames) */
        if (row != scratch)
            memcpy(scratch, row, (size_t)(B + 2) * (size_t)P * sizeof *row);
        const double *f = ex->fix + (size_t)t * (size_t)M;
        for (int d = 0; d < M; d++)
            if (!isnan(f[d])) {
                double pen = 1e10 * (1.0 + fabs(scratch[d]));
                scratch[d] += pen;
                scratch[(size_t)(B + 1) * (size_t)P + d] += pen * f[d];
            }
        row = scratch;
    }
    if (keep) {
        memcpy(ws->A0 + (size_t)t * (size_t)(B + 1) * (size_t)P, row,
               (size_t)(B + 1) * (size_t)P * sizeof *row);
        memcpy(ws->b + (size_t)t * (size_t)P, row + (size_t)(B + 1) * (size_t)P,
               (size_t)P * sizeof *row);
    }
    return row;
}

/* Not a finite positive pivot (also NaN). */
static int bad_pivot(double v)
{
    return !(v > 0.0) || v == INFINITY;
}

/* The first lane of D that is not a finite positive pivot (set to 1 to
 * keep the arithmetic finite: the call fails), or -1. */
static int check_pivots(vd *D, int d)
{
    int bad = -1;
    for (int l = 0; l < LANES; l++)
        if (bad_pivot((*D)[l])) {
            if (bad < 0)
                bad = d + l;
            (*D)[l] = 1.0;
        }
    return bad;
}

/* Row t factored and forward-substituted, any bandwidth B.  Returns -1,
 * or the first dimension whose pivot is not positive. */
HOT static int factor_row(shg_mlpg_ws *ws, int B, int t, int P, const double *restrict row,
                          double *restrict Dk)
{
    double *Lt = ws->L + (size_t)t * (size_t)B * (size_t)P;
    double *Dt = ring_D(ws, t, P);
    double *gt = ring_g(ws, t, P);
    double *yt = ws->y + (size_t)t * (size_t)P;
    const double *Lp[RMAX], *Dp[RMAX], *gp[RMAX];
    for (int k = 1; k <= B && t - k >= 0; k++) {
        Lp[k] = ws->L + (size_t)(t - k) * (size_t)B * (size_t)P;
        Dp[k] = ring_D(ws, t - k, P);
        gp[k] = ring_g(ws, t - k, P);
    }
    int kmax = t < B ? t : B, bad = -1;
    for (int d = 0; d < P; d += LANES) {
        /* D_t = a_0 - sum_k L(t-k,k)^2 D(t-k);  L(t-k, k) is L[t-k][k-1] */
        vd D = *(const vd *)(row + d);
        for (int k = 1; k <= kmax; k++) {
            vd lk = *(const vd *)(Lp[k] + (size_t)(k - 1) * (size_t)P + d);
            D -= lk * lk * *(const vd *)(Dp[k] + d);
        }
        int b = check_pivots(&D, d);
        bad = bad < 0 ? b : bad;
        vd di = 1.0 / D;
        *(vd *)(Dt + d) = D;
        if (Dk)
            *(vd *)(Dk + d) = di;
        /* L(t, j) = (a_j - sum_k L(t-k,k) L(t-k,j+k) D(t-k)) / D_t */
        for (int j = 1; j <= B; j++) {
            vd s = *(const vd *)(row + (size_t)j * (size_t)P + d);
            for (int k = 1; j + k <= B && k <= kmax; k++)
                s -= *(const vd *)(Lp[k] + (size_t)(k - 1) * (size_t)P + d) *
                     *(const vd *)(Lp[k] + (size_t)(j + k - 1) * (size_t)P + d) *
                     *(const vd *)(Dp[k] + d);
            *(vd *)(Lt + (size_t)(j - 1) * (size_t)P + d) = s * di;
        }
        /* g_t = b_t - sum_k L(t-k,k) g_(t-k);  y_t = g_t / D_t */
        vd g = *(const vd *)(row + (size_t)(B + 1) * (size_t)P + d);
        for (int k = 1; k <= kmax; k++)
            g -= *(const vd *)(Lp[k] + (size_t)(k - 1) * (size_t)P + d) * *(const vd *)(gp[k] + d);
        *(vd *)(gt + d) = g;
        *(vd *)(yt + d) = g * di;
    }
    return bad;
}

/* The same for B = 2 (windows of half-width 1, the default ones) and
 * t >= 2, with the bandwidth known to the compiler: the same operations in
 * the same order, so the same bits as factor_row. */
static inline __attribute__((always_inline)) int
factor_row2_p(shg_mlpg_ws *ws, int t, const int P, const double *restrict row, double *restrict Dk)
{
    double *restrict Lt = ws->L + (size_t)t * 2 * (size_t)P;
    double *restrict Dt = ring_D(ws, t, P); /* g_t at Dt + P */
    double *restrict yt = ws->y + (size_t)t * (size_t)P;
    const double *L1 = Lt - 2 * P;     /* L(t-1, 1), L(t-1, 2) */
    const double *L2 = Lt - 4 * P + P; /* L(t-2, 2) */
    const double *D1 = ring_D(ws, t - 1, P), *D2 = ring_D(ws, t - 2, P);
    vl ok = ~(vl){0};
    for (int d = 0; d < P; d += LANES) {
        vd l11 = *(const vd *)(L1 + d), l12 = *(const vd *)(L1 + P + d);
        vd l22 = *(const vd *)(L2 + d);
        vd d1 = *(const vd *)(D1 + d), d2 = *(const vd *)(D2 + d);
        vd D = *(const vd *)(row + d);
        D -= l11 * l11 * d1;
        D -= l22 * l22 * d2;
        ok &= (D > 0.0) & (D < INFINITY);
        vd di = 1.0 / D;
        *(vd *)(Dt + d) = D;
        if (Dk)
            *(vd *)(Dk + d) = di;
        vd s1 = *(const vd *)(row + P + d);
        s1 -= l11 * l12 * d1;
        *(vd *)(Lt + d) = s1 * di;
        *(vd *)(Lt + P + d) = *(const vd *)(row + 2 * P + d) * di;
        vd g = *(const vd *)(row + 3 * P + d);
        g -= l11 * *(const vd *)(D1 + P + d);
        g -= l22 * *(const vd *)(D2 + P + d);
        *(vd *)(Dt + P + d) = g;
        *(vd *)(yt + d) = g * di;
    }
    /* one test of all the pivots' signs; a row that fails ends the solve,
     * so its other values do not matter */
    for (int l = 0; l < LANES; l++)
        if (!ok[l])
            for (int d = 0; d < P; d++)
                if (bad_pivot(Dt[d]))
                    return d;
    return -1;
}

/* (P = 48, i.e. the 45 angles, compiled with every offset a constant) */
HOT static int factor_row2(shg_mlpg_ws *ws, int t, int P, const double *restrict row,
                           double *restrict Dk)
{
    return P == 48 ? factor_row2_p(ws, t, 48, row, Dk) : factor_row2_p(ws, t, P, row, Dk);
}

/* Row t, factored and forward-substituted.  Returns -1, or the first
 * dimension whose pivot is not positive. */
HOT static int solve_row(shg_mlpg_ws *ws, const stencil *sc, int t, int T, int P, int M, int keep,
                         const shg_mlpg_extra *ex, double *restrict scratch)
{
    const double *row = row_of(ws, sc, t, T, P, M, keep, ex, scratch);
    double *Dk = ex && ex->keep ? ws->Di + (size_t)t * (size_t)P : NULL;
    int bad = sc->B == 2 && t >= 2 ? factor_row2(ws, t, P, row, Dk)
                                   : factor_row(ws, sc->B, t, P, row, Dk);
    if (ex && ex->noise) {
        /* a posterior draw: x = L'^-1 (D^-1 g + D^-1/2 e), covariance
         * L'^-1 D^-1 L^-1 = (W'U^-1W)^-1 */
        const double *e = ex->noise + (size_t)t * (size_t)M;
        double *yt = ws->y + (size_t)t * (size_t)P, *Dt = ring_D(ws, t, P);
        for (int d = 0; d < M; d++)
            yt[d] += e[d] / sqrt(Dt[d]);
    }
    return bad;
}

/* Row t of the solution (P lanes) into out (M values, unpadded). */
static void put_row(double *restrict out, const double *restrict yt, int M)
{
    memcpy(out, yt, (size_t)M * sizeof *out);
}

/* back_substitute for B = 2, T >= 2: x_t = y_t - L(t,1) x_t+1 - L(t,2) x_t+2,
 * each finished row also stored unpadded into out (when not NULL) while
 * it is in registers. */
static inline __attribute__((always_inline)) void back_substitute2(shg_mlpg_ws *ws, int T,
                                                                   const int P, const int M,
                                                                   double *restrict out)
{
    double *restrict y = ws->y;
    const double *restrict L = ws->L;
    double *yl = y + (size_t)(T - 2) * (size_t)P;
    for (int d = 0; d < P; d += LANES) /* frame T-2: one term */
        *(vd *)(yl + d) -= *(const vd *)(L + (size_t)(T - 2) * 2 * (size_t)P + d) *
                           *(const vd *)(yl + P + d);
    if (out) {
        put_row(out + (size_t)(T - 1) * (size_t)M, yl + P, M);
        put_row(out + (size_t)(T - 2) * (size_t)M, yl, M);
    }
    for (int t = T - 3; t >= 0; t--) {
        double *restrict yt = y + (size_t)t * (size_t)P;
        const double *restrict Lt = L + (size_t)t * 2 * (size_t)P;
        double *restrict ot = out ? out + (size_t)t * (size_t)M : NULL;
        for (int d = 0; d < P; d += LANES) {
            vd x = *(vd *)(yt + d);
            x -= *(const vd *)(Lt + d) * *(const vd *)(yt + P + d);
            x -= *(const vd *)(Lt + P + d) * *(const vd *)(yt + 2 * P + d);
            *(vd *)(yt + d) = x;
            if (ot && d + LANES <= M)
                *(vdu *)(ot + d) = x;
            else if (ot)
                for (int l = 0; d + l < M; l++)
                    ot[d + l] = x[l];
        }
    }
}

/* x_t = y_t - sum_k L(t,k) x_t+k, from the last frame back.  With out
 * (not NULL) each finished row is also written there, M values a frame:
 * the copy out of the padded rows while they are in the cache. */
HOT static void back_substitute(shg_mlpg_ws *ws, int T, int P, int M, int B, double *out)
{
    if (B == 2 && T >= 2) { /* the default windows (M = 45 compiled with constant offsets) */
        if (P == 48 && M == 45)
            back_substitute2(ws, T, 48, 45, out);
        else
            back_substitute2(ws, T, P, M, out);
        return;
    }
    for (int t = T - 1; t >= 0; t--) {
        double *yt = ws->y + (size_t)t * (size_t)P;
        for (int d = 0; d < P; d += LANES) {
            vd x = *(vd *)(yt + d);
            for (int k = 1; k <= B && t + k < T; k++) {
                vd lk = *(const vd *)(ws->L + ((size_t)t * (size_t)B + (size_t)(k - 1)) * (size_t)P + d);
                x -= lk * *(const vd *)(ws->y + (size_t)(t + k) * (size_t)P + d);
            }
            *(vd *)(yt + d) = x;
        }
        if (out)
            put_row(out + (size_t)t * (size_t)M, yt, M);
    }
}

/* hts_engine_API 1.10's GV parameter generation (HTS_PStream_gv_parmgen),
 * for all dimensions at once.  A0 and b hold the unfactored W'U^-1W and
 * W'U^-1 mu; g is scratch; x is the MLPG solution on entry. */
enum { GV_ITER = 5 };
#define GV_STEPINIT 0.1
#define GV_STEPDEC 0.5
#define GV_STEPINC 1.2

static void gv_stats(int T, int M, int P, const double *x, double *mean, double *var)
{
    for (int d = 0; d < M; d++)
        mean[d] = var[d] = 0;
    for (int t = 0; t < T; t++)
        for (int d = 0; d < M; d++)
            mean[d] += x[(size_t)t * P + d];
    for (int d = 0; d < M; d++)
        mean[d] /= T;
    for (int t = 0; t < T; t++)
        for (int d = 0; d < M; d++) {
            double e = x[(size_t)t * P + d] - mean[d];
            var[d] += e * e;
        }
    for (int d = 0; d < M; d++)
        var[d] /= T;
}

static void gv_generate(int T, int M, int P, int B, const double *A0, const double *b,
                        const double *gvm, const double *gvp, double *g, double *x, double *tmp)
{
    double *mean = tmp, *var = tmp + M, *step = tmp + 2 * M, *prev = tmp + 3 * M,
           *hmm = tmp + 4 * M;
    size_t row = (size_t)(B + 1) * (size_t)P;
    gv_stats(T, M, P, x, mean, var);
    for (int d = 0; d < M; d++) {
        /* a constant dimension has nothing to scale (HTS would divide by 0) */
        double ratio = var[d] > 1e-12 ? sqrt(gvm[d] / var[d]) : 1.0;
        for (int t = 0; t < T; t++) {
            double *v = &x[(size_t)t * P + d];
            *v = ratio * (*v - mean[d]) + mean[d];
        }
        step[d] = GV_STEPINIT;
        prev[d] = 0;
    }
    const double w = 1.0 / ((double)SHG_NWIN * T);
    const double TT = (double)T * (double)T;
    for (int it = 1; it <= GV_ITER; it++) {
        gv_stats(T, M, P, x, mean, var);
        /* g = (W'U^-1W) x, the symmetric band product */
        for (int t = 0; t < T; t++) {
            double *gt = g + (size_t)t * P;
            const double *a = A0 + (size_t)t * row;
            const double *xt = x + (size_t)t * P;
            for (int d = 0; d < M; d++)
                gt[d] = a[d] * xt[d];
            for (int i = 1; i <= B; i++) {
                if (t + i < T) {
                    const double *ai = a + (size_t)i * P, *xi = x + (size_t)(t + i) * P;
                    for (int d = 0; d < M; d++)
                        gt[d] += ai[d] * xi[d];
                }
                if (t + 1 > i) {
                    const double *ai = A0 + (size_t)(t - i) * row + (size_t)i * P;
                    const double *xi = x + (size_t)(t - i) * P;
                    for (int d = 0; d < M; d++)
                        gt[d] += ai[d] * xi[d];
                }
            }
        }
        for (int d = 0; d < M; d++)
            hmm[d] = 0;
        for (int t = 0; t < T; t++) {
            double *gt = g + (size_t)t * P;
            const double *xt = x + (size_t)t * P, *bt = b + (size_t)t * P;
            const double *a = A0 + (size_t)t * row;
            for (int d = 0; d < M; d++) {
                hmm[d] += w * xt[d] * (bt[d] - 0.5 * gt[d]);
                double e = xt[d] - mean[d];
                double dv = -2.0 * gvp[d] * (var[d] - gvm[d]) / T;
                double h = -w * a[d] - 2.0 / TT * ((T - 1) * gvp[d] * (var[d] - gvm[d]) +
                                                   2.0 * gvp[d] * e * e);
                gt[d] = 1.0 / h * (w * (-gt[d] + bt[d]) + dv * e);
            }
        }
        for (int d = 0; d < M; d++) {
            double gvobj = -0.5 * var[d] * gvp[d] * (var[d] - 2.0 * gvm[d]);
            double obj = -(hmm[d] + gvobj);
            if (it > 1) {
                if (obj > prev[d])
                    step[d] *= GV_STEPDEC;
                if (obj < prev[d])
                    step[d] *= GV_STEPINC;
            }
            prev[d] = obj;
        }
        for (int t = 0; t < T; t++)
            for (int d = 0; d < M; d++)
                x[(size_t)t * P + d] += step[d] * g[(size_t)t * P + d];
    }
}

/* Held entries written exactly (the penalty leaves ~1e-10). */
static void hold_fixed(const shg_mlpg_ws *ws, int T, int M, const shg_mlpg_extra *ex, double *x)
{
    for (int t = 0; ex && ex->fix && t < T; t++) {
        if (ws->fixrow[t] & 1)
            for (int d = 0; d < M; d++) {
                double f = ex->fix[(size_t)t * (size_t)M + (size_t)d];
                if (!isnan(f))
                    x[(size_t)t * (size_t)M + (size_t)d] = f;
            }
    }
}

shg_status shg_mlpg_states(shg_mlpg_ws *ws, const shg_windows *win, int S, int M, const int *dur,
                           const double *mean, const double *ivar, const double *gv_mean,
                           const double *gv_prec, double *x, shg_err *err)
{
    return shg_mlpg_states_ex(ws, win, S, M, dur, mean, ivar, gv_mean, gv_prec, NULL, x, err);
}

shg_status shg_mlpg_states_ex(shg_mlpg_ws *ws, const shg_windows *win, int S, int M,
                              const int *dur, const double *mean, const double *ivar,
                              const double *gv_mean, const double *gv_prec,
                              const shg_mlpg_extra *ex, double *x, shg_err *err)
{
    if (S < 1 || M < 1)
        return shg_errf(err, SHG_EINVAL, "MLPG needs at least one frame and one dimension");
    if (M > 64)
        return shg_errf(err, SHG_EINVAL, "MLPG of more than 64 dimensions at once");
    long Tl = 0;
    for (int s = 0; s < S; s++) {
        int d = dur ? dur[s] : 1;
        if (d < 1)
            return shg_errf(err, SHG_EINVAL, "state %d lasts %d frames; at least 1 is needed", s, d);
        Tl += d;
        if (Tl > 200000000L)
            return shg_errf(err, SHG_ELIMIT, "MLPG of more than 200000000 frames");
    }
    int T = (int)Tl;
    stencil sc;
    stencil_make(win, &sc);
    int B = sc.B, P = (M + LANES - 1) / LANES * LANES;
    int gv = gv_mean && gv_prec;
    if (gv && ex && (ex->fix || ex->noise || ex->homogeneous || ex->target))
        return shg_errf(err, SHG_EINVAL, "MLPG: GV generation takes no held values or draws");
    int homog = ex && ex->homogeneous;
    ws->kept_T = 0;
    if (!reserve(ws, (size_t)T, (size_t)S, P, B, gv))
        return shg_errf(err, SHG_ENOMEM, "out of memory for MLPG of %d frames", T);
    if (ex && ex->keep && (size_t)T * (size_t)P > ws->capDi) {
        if (!agrow(&ws->Di, (size_t)T * (size_t)P))
            return shg_errf(err, SHG_ENOMEM, "out of memory for MLPG of %d frames", T);
        ws->capDi = (size_t)T * (size_t)P;
    }
    ws->M = M;
    ws->ivar = ivar;
    ws->mean = homog ? NULL : mean;
    /* padded copies pay when states last a few frames; with a pdf per
     * frame, gather_row1s reads the caller's arrays */
    ws->padded = !sc.sparse1 || 2 * (long)S <= Tl || M < LANES;
    if (ws->padded)
        pad_pdfs(ws, S, M, P, mean, ivar, homog);
    for (int s = 0, t = 0; s < S; s++)
        for (int k = 0; k < (dur ? dur[s] : 1); k++, t++) {
            ws->state[t] = s;
            unsigned v = 1; /* the static feature is always observed */
            for (int n = 1; n < SHG_NWIN; n++)
                if (t - sc.L[n] >= 0 && t + sc.L[n] < T)
                    v |= 1u << n;
            ws->valid[t] = (unsigned char)v;
            unsigned char fr = 0;
            if (ex && ex->fix)
                for (int d = 0; d < M && !fr; d++)
                    fr = !isnan(ex->fix[(size_t)t * (size_t)M + (size_t)d]);
            if (ex && ex->target)
                for (int d = 0; d < M && !(fr & 2); d++)
                    if (!isnan(ex->target[(size_t)t * (size_t)M + (size_t)d]))
                        fr |= 2;
            ws->fixrow[t] = fr;
        }
    memset(ws->have_rowc, 0, (size_t)S);
    double *scratch = ws->tmp; /* (B+2) x P <= 10 x 64 */
    for (int t = 0; t < T; t++) {
        int bad = solve_row(ws, &sc, t, T, P, M, gv, ex, scratch);
        if (bad >= 0)
            return shg_errf(err, SHG_EINVAL,
                            "MLPG: pivot %d of dimension %d is not positive (no observed static "
                            "precision near frame %d)",
                            t, bad, t);
    }
    back_substitute(ws, T, P, M, B, gv ? NULL : x);
    if (gv) {
        gv_generate(T, M, P, B, ws->A0, ws->b, gv_mean, gv_prec, ws->gs, ws->y, ws->tmp);
        for (int t = 0; t < T; t++)
            put_row(x + (size_t)t * (size_t)M, ws->y + (size_t)t * (size_t)P, M);
    }
    hold_fixed(ws, T, M, ex, x);
    if (ex && ex->keep && homog && !gv && !ex->noise) {
        ws->kept_T = T, ws->kept_M = M, ws->kept_P = P, ws->kept_B = B;
    }
    return SHG_OK;
}

/* g_t = b_t - sum_k L(t-k,k) g_t-k, y_t = g_t / D_t over the kept pivots,
 * in factor_row's order; b_t is the targets' w v (the homogeneous right
 * side is 0, a held value 0 adds 0). */
HOT static void forward_kept(shg_mlpg_ws *ws, int T, int M, int P, int B, const shg_mlpg_extra *ex)
{
    double *restrict b = ws->tmp; /* P */
    for (int t = 0; t < T; t++) {
        memset(b, 0, (size_t)P * sizeof *b);
        if (ws->fixrow[t] & 2) {
            const double *v = ex->target + (size_t)t * (size_t)M;
            for (int d = 0; d < M; d++)
                if (!isnan(v[d]))
                    b[d] += ex->target_w[d] * v[d];
        }
        double *gt = ring_g(ws, t, P);
        double *yt = ws->y + (size_t)t * (size_t)P;
        const double *di = ws->Di + (size_t)t * (size_t)P;
        int kmax = t < B ? t : B;
        for (int d = 0; d < P; d += LANES) {
            vd g = *(const vd *)(b + d);
            for (int k = 1; k <= kmax; k++)
                g -= *(const vd *)(ws->L + ((size_t)(t - k) * (size_t)B + (size_t)(k - 1)) *
                                               (size_t)P + d) *
                     *(const vd *)(ring_g(ws, t - k, P) + d);
            *(vd *)(gt + d) = g;
            *(vd *)(yt + d) = g * *(const vd *)(di + d);
        }
    }
}

shg_status shg_mlpg_resolve(shg_mlpg_ws *ws, int M, const shg_mlpg_extra *ex, double *x,
                            shg_err *err)
{
    if (!ws->kept_T || M != ws->kept_M || !ex || !ex->homogeneous)
        return shg_errf(err, SHG_EINVAL, "MLPG: no kept factorisation for this system");
    int T = ws->kept_T, P = ws->kept_P, B = ws->kept_B;
    forward_kept(ws, T, M, P, B, ex);
    back_substitute(ws, T, P, M, B, x);
    hold_fixed(ws, T, M, ex, x);
    return SHG_OK;
}

shg_status shg_mlpg(shg_mlpg_ws *ws, const shg_windows *win, int T, int M, const double *mean,
                    const double *ivar, const double *gv_mean, const double *gv_prec, double *x,
                    shg_err *err)
{
    return shg_mlpg_states(ws, win, T, M, NULL, mean, ivar, gv_mean, gv_prec, x, err);
}
