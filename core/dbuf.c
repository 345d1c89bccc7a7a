/* dbuf.c - growable, capped byte buffer. */
#include "dbuf.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cpu.h"

void shg_dbuf_init(shg_dbuf *b, size_t cap)
{
    memset(b, 0, sizeof *b);
    b->cap = cap;
}

void shg_dbuf_clear(shg_dbuf *b)
{
    if (!b)
        return;
    free(b->data);
    size_t cap = b->cap;
    shg_dbuf_init(b, cap);
}

static shg_status reserve(shg_dbuf *b, size_t n)
{
    if (b->status)
        return b->status;
    if (n > b->cap - b->len)
        return b->status = SHG_ELIMIT;
    size_t need = b->len + n + 1;
    if (need <= b->alloc)
        return SHG_OK;
    size_t a = b->alloc ? b->alloc : 256;
    while (a < need)
        a = a > ((size_t)-1) / 2 ? need : a * 2;
    char *p = realloc(b->data, a);
    if (!p)
        return b->status = SHG_ENOMEM;
    b->data = p;
    b->alloc = a;
    return SHG_OK;
}

shg_status shg_dbuf_reserve(shg_dbuf *b, size_t n)
{
    return reserve(b, n);
}

shg_status shg_dbuf_add(shg_dbuf *b, const void *p, size_t n)
{
    shg_status s = reserve(b, n);
    if (s)
        return s;
    if (n)
        memcpy(b->data + b->len, p, n);
    b->len += n;
    b->data[b->len] = '\0';
    return SHG_OK;
}

shg_status shg_dbuf_puts(shg_dbuf *b, const char *s)
{
    return shg_dbuf_add(b, s, strlen(s));
}

shg_status shg_dbuf_printf(shg_dbuf *b, const char *fmt, ...)
{
    char small[256];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(small, sizeof small, fmt, ap);
    va_end(ap);
    if (n < 0)
        return b->status ? b->status : (b->status = SHG_EINVAL);
    if ((size_t)n < sizeof small)
        return shg_dbuf_add(b, small, (size_t)n);
    shg_status s = reserve(b, (size_t)n);
    if (s)
        return s;
    va_start(ap, fmt);
    vsnprintf(b->data + b->len, (size_t)n + 1, fmt, ap);
    va_end(ap);
    b->len += (size_t)n;
    return SHG_OK;
}

static const char digit_pairs[201] = "00010203040506070809101112131415161718192021222324"
                                     "25262728293031323334353637383940414243444546474849"
                                     "50515253545556575859606162636465666768697071727374"
                                     "75767778798081828384858687888990919293949596979899";

/* Write the decimal digits of u (no sign) ending at end; returns the start. */
static char *write_uint(char *end, unsigned long long u)
{
    while (u >= 100) {
        unsigned d = (unsigned)(u % 100);
        u /= 100;
        end -= 2;
        end[0] = digit_pairs[2 * d];
        end[1] = digit_pairs[2 * d + 1];
    }
    if (u >= 10) {
        end -= 2;
        end[0] = digit_pairs[2 * u];
        end[1] = digit_pairs[2 * u + 1];
    } else {
        *--end = (char)('0' + u);
    }
    return end;
}

static const unsigned long long pow10_u[10] = {1,      10,      100,      1000,      10000,
                                               100000, 1000000, 10000000, 100000000, 1000000000};

/* round(|v| * 10^d) exactly as printf("%.*f") rounds: the binary value
 * v = m 2^-s taken exactly (m < 2^53), times 10^d (< 2^30) in 128-bit
 * integers, then the quotient by 2^s rounded to nearest, ties to even.
 * |v| < 1e9 and d <= 9, so the result is below 10^18. */
static unsigned long long scaled_round(double v, int d)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    int be = (int)((bits >> 52) & 0x7ff);
    uint64_t m = bits & ((1ull << 52) - 1);
    if (be == 0 && m == 0)
        return 0;
    int s; /* v = m 2^-s */
    if (be == 0) {
        s = 1074; /* subnormal */
    } else {
        m |= 1ull << 52;
        s = 1075 - be;
    }
    if (s <= 0) /* not reached for |v| < 1e9; kept exact anyway */
        return (unsigned long long)(m << -s) * pow10_u[d];
    if (s >= 120) /* m 10^d < 2^83: below half a unit */
        return 0;
    unsigned __int128 n = (unsigned __int128)m * pow10_u[d];
    unsigned long long q = (unsigned long long)(n >> s);
    unsigned __int128 r = n - ((unsigned __int128)q << s), half = (unsigned __int128)1 << (s - 1);
    if (r > half || (r == half && (q & 1)))
        q++;
    return q;
}

/* Format one value into p (at least 40 bytes); returns the length. */
static int format_fast(char *p, double v, int decimals)
{
    int neg = signbit(v) != 0;
    unsigned long long u = scaled_round(v, decimals);
    unsigned long long ip, fp;
    /* a constant divisor per case: the compiler multiplies instead of
     * dividing (a 64-bit division is some 40 cycles) */
    switch (decimals) {
#define SPLIT(k)                                                                                   \
    case k:                                                                                        \
        ip = u / pow10_u[k];                                                                      \
        fp = u - ip * pow10_u[k];                                                                 \
        break;
        SPLIT(0) SPLIT(1) SPLIT(2) SPLIT(3) SPLIT(4) SPLIT(5) SPLIT(6) SPLIT(7) SPLIT(8)
        default : SPLIT(9)
#undef SPLIT
    }
    /* straight into p: the sign, the integer digits (their count by
     * comparisons), the fraction at its full width, then the trailing zeros
     * cut by looking back at the characters just written (no division, and
     * no copy: a wide load of bytes just stored stalls the store buffer) */
    char *q = p;
    if (neg && u) /* printf's "-0.00" is written 0, as the slow path does */
        *q++ = '-';
    int ni = ip < 10 ? 1 : ip < 100 ? 2 : ip < 1000 ? 3 : ip < 10000 ? 4 : ip < 100000 ? 5
           : ip < 1000000 ? 6 : ip < 10000000 ? 7 : ip < 100000000 ? 8 : ip < 1000000000 ? 9 : 10;
    q += ni;
    write_uint(q, ip);
    if (!decimals)
        return (int)(q - p);
    *q = '.';
    char *e = q + 1 + decimals, *f = e;
    for (int k = 0; k + 1 < decimals; k += 2) {
        unsigned t = (unsigned)(fp % 100);
        fp /= 100;
        f -= 2;
        f[0] = digit_pairs[2 * t];
        f[1] = digit_pairs[2 * t + 1];
    }
    if (decimals & 1)
        f[-1] = (char)('0' + fp % 10);
    while (e[-1] == '0')
        e--;
    if (e[-1] == '.')
        e--;
    return (int)(e - p);
}

/* The common case of a response, a joint angle under 999 degrees at 1 to
 * 4 decimals, without a branch on the data: |v| 10^d rounded in double
 * arithmetic when the product is certainly not within its rounding error
 * of a half (else format_fast's exact path), the integer part as the last
 * of its three zero-padded digits, the fraction as two digit pairs, the
 * trailing zeros counted by table.  Twice as fast as format_fast on random
 * angles (tests/bench_format.c), which pays for the sign, the number of
 * digits and the trailing zeros in mispredicted branches. */
#define D10(a) a "0" a "1" a "2" a "3" a "4" a "5" a "6" a "7" a "8" a "9"
#define D100(a) D10(a "0") D10(a "1") D10(a "2") D10(a "3") D10(a "4") D10(a "5") \
    D10(a "6") D10(a "7") D10(a "8") D10(a "9")
/* "000" "001" ... "999", and room to read 4 bytes at the last */
static const char three_digits[3000 + 4] = D100("0") D100("1") D100("2") D100("3") D100("4")
    D100("5") D100("6") D100("7") D100("8") D100("9");
#undef D100
#undef D10
static const unsigned char pair_tz[100] = { /* trailing zeros of a digit pair (00: 2) */
    2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    1, 0, 0, 0, 0, 0, 0, 0, 0, 0};

/* round(a 10^d) for a >= 0 when it is certainly the exact rounding; 0 = no */
static inline int round_quick(double a, int d, unsigned long long *out)
{
    double y = a * (double)pow10_u[d]; /* exact: 10^d < 2^53 */
    if (!(y < 4503599627370496.0)) /* 2^52: then y - floor(y) is exact */
        return 0;
    double fl = floor(y), fr = y - fl;
    if (fabs(fr - 0.5) <= y * 0x1p-52) /* a half within the product's error */
        return 0;
    *out = (unsigned long long)fl + (fr > 0.5);
    return 1;
}

static inline int format_quick(char *p, double v, int decimals)
{
    unsigned long long u;
    double a = fabs(v);
    if (decimals < 1 || decimals > 4 || !(a < 999.0) || !round_quick(a, decimals, &u))
        return -1;
    unsigned long long ip, fp;
    switch (decimals) {
    case 1: ip = u / 10; fp = u - ip * 10; fp *= 1000; break;
    case 2: ip = u / 100; fp = u - ip * 100; fp *= 100; break;
    case 3: ip = u / 1000; fp = u - ip * 1000; fp *= 10; break;
    default: ip = u / 10000; fp = u - ip * 10000; break;
    }
    /* fp: the fraction as 4 digits */
    char *q = p; /* the sign written always, kept when negative and not "-0" */
    *q = '-';
    q += (v < 0) & (u != 0);
    /* the integer part (< 1000): its n digits are the last n of its
     * zero-padded three */
    unsigned i3 = (unsigned)ip;
    int n = 1 + (i3 >= 10) + (i3 >= 100);
    memcpy(q, three_digits + 3 * i3 + (3 - n), 4);
    q += n;
    unsigned hi = (unsigned)(fp / 100), lo = (unsigned)(fp - hi * 100);
    q[0] = '.';
    memcpy(q + 1, digit_pairs + 2 * hi, 2);
    memcpy(q + 3, digit_pairs + 2 * lo, 2);
    /* digits kept: 4 minus trailing zeros; none -> no point either */
    int tz = lo ? pair_tz[lo] : 2 + pair_tz[hi];
    int keep = 4 - tz;
    return (int)(q - p) + (keep ? 1 + keep : 0);
}

/* format_quick for eight (or cnt = 4) numbers at once, each followed by
 * sep, in AVX2 (x86-64, where shg_cpu_avx2()): the same rounding test and
 * the same integer u = round(|v| 10^d) per lane; then the digits by
 * multiplying (u / 100 = u 5243 >> 19 below 43 699, u / 10 = u 103 >> 10
 * below 179: exact over the ranges they get, every digit string being
 * among the values of tests/test_format.c), and each number's characters
 * in a 64-bit word: its 1 to 3 integer digits (as many as format_quick
 * writes) and '.', the four decimals after them, and its length without
 * the trailing zeros.  NULL when a lane leaves the quick case (|v| >= 999,
 * NaN, a product within its rounding error of a half): nothing that
 * counts has been written then. */
#ifdef SHG_X86_AVX2
#include <immintrin.h>

/* round(|v| 10^d) of four lanes as doubles, the lanes' "certainly the
 * exact rounding" (all four or not) and their signs as written */
__attribute__((target("avx2"))) static inline int quick_round4(__m256d x, __m256d s, __m256d *u,
                                                               int *neg)
{
    const __m256d sgn = _mm256_set1_pd(-0.0), half = _mm256_set1_pd(0.5);
    __m256d a = _mm256_andnot_pd(sgn, x);
    __m256d y = _mm256_mul_pd(a, s); /* exact: 10^d < 2^53 */
    __m256d fl = _mm256_floor_pd(y), fr = _mm256_sub_pd(y, fl);
    __m256d ok =
        _mm256_and_pd(_mm256_cmp_pd(a, _mm256_set1_pd(999.0), _CMP_LT_OQ),
                      _mm256_cmp_pd(_mm256_andnot_pd(sgn, _mm256_sub_pd(fr, half)),
                                    _mm256_mul_pd(y, _mm256_set1_pd(0x1p-52)), _CMP_GT_OQ));
    *u = _mm256_add_pd(fl, _mm256_and_pd(_mm256_cmp_pd(fr, half, _CMP_GT_OQ), _mm256_set1_pd(1.0)));
    *neg = _mm256_movemask_pd(_mm256_and_pd(_mm256_cmp_pd(x, _mm256_setzero_pd(), _CMP_LT_OQ),
                                            _mm256_cmp_pd(*u, _mm256_setzero_pd(), _CMP_NEQ_OQ)));
    return _mm256_movemask_pd(ok) == 15;
}

__attribute__((target("avx2"))) static char *quick8(char *p, const double *v, int cnt, int decimals,
                                                    char sep)
{
    static const double scale[5] = {1, 10, 100, 1000, 10000};
    const __m256d s = _mm256_set1_pd(scale[decimals]), half = _mm256_set1_pd(0.5);
    const __m256d inv = _mm256_set1_pd(1.0 / scale[decimals]),
                  f4s = _mm256_set1_pd(scale[4 - decimals]);
    __m256d u0, u1;
    int n0, n1;
    /* cnt 8, or 4: the first four again in the upper lanes, not written */
    if (!quick_round4(_mm256_loadu_pd(v), s, &u0, &n0) ||
        !quick_round4(_mm256_loadu_pd(v + (cnt == 8 ? 4 : 0)), s, &u1, &n1))
        return NULL;
    int neg = n0 | n1 << 4;
    /* integer part: (u + 1/2) / 10^d is at least 1/(2 10^d) from an
     * integer, far more than the product's rounding error */
    __m256d i0 = _mm256_floor_pd(_mm256_mul_pd(_mm256_add_pd(u0, half), inv));
    __m256d i1 = _mm256_floor_pd(_mm256_mul_pd(_mm256_add_pd(u1, half), inv));
    __m256d g0 = _mm256_mul_pd(_mm256_sub_pd(u0, _mm256_mul_pd(i0, s)), f4s); /* 4 digits */
    __m256d g1 = _mm256_mul_pd(_mm256_sub_pd(u1, _mm256_mul_pd(i1, s)), f4s);
    __m256i ip = _mm256_set_m128i(_mm256_cvttpd_epi32(i1), _mm256_cvttpd_epi32(i0));
    __m256i fp = _mm256_set_m128i(_mm256_cvttpd_epi32(g1), _mm256_cvttpd_epi32(g0));
    const __m256i c5243 = _mm256_set1_epi32(5243), c100 = _mm256_set1_epi32(100),
                  c103 = _mm256_set1_epi32(103), c10 = _mm256_set1_epi32(10),
                  zero = _mm256_setzero_si256();
#define DIV100(q) _mm256_srli_epi32(_mm256_mullo_epi32(q, c5243), 19)
#define DIV10(q) _mm256_srli_epi32(_mm256_mullo_epi32(q, c103), 10)
    __m256i h = DIV100(ip), r = _mm256_sub_epi32(ip, _mm256_mullo_epi32(h, c100));
    __m256i t = DIV10(r), o = _mm256_sub_epi32(r, _mm256_mullo_epi32(t, c10));
    __m256i q = DIV100(fp), lo = _mm256_sub_epi32(fp, _mm256_mullo_epi32(q, c100));
    __m256i f1 = DIV10(q), f2 = _mm256_sub_epi32(q, _mm256_mullo_epi32(f1, c10));
    __m256i f3 = DIV10(lo), f4 = _mm256_sub_epi32(lo, _mm256_mullo_epi32(f3, c10));
#undef DIV100
#undef DIV10
    __m256i n = _mm256_sub_epi32(
        _mm256_sub_epi32(_mm256_set1_epi32(1), _mm256_cmpgt_epi32(ip, _mm256_set1_epi32(9))),
        _mm256_cmpgt_epi32(ip, _mm256_set1_epi32(99)));
    __m256i wi =
        _mm256_or_si256(_mm256_or_si256(h, _mm256_slli_epi32(t, 8)), _mm256_slli_epi32(o, 16));
    wi = _mm256_add_epi32(wi, _mm256_set1_epi32(0x2E303030));
    wi = _mm256_srlv_epi32(wi, _mm256_slli_epi32(_mm256_sub_epi32(_mm256_set1_epi32(3), n), 3));
    __m256i wf =
        _mm256_or_si256(_mm256_or_si256(f1, _mm256_slli_epi32(f2, 8)),
                        _mm256_or_si256(_mm256_slli_epi32(f3, 16), _mm256_slli_epi32(f4, 24)));
    wf = _mm256_add_epi32(wf, _mm256_set1_epi32(0x30303030));
    __m256i keep = _mm256_max_epi32(
        _mm256_max_epi32(_mm256_and_si256(_mm256_cmpgt_epi32(f1, zero), _mm256_set1_epi32(1)),
                         _mm256_and_si256(_mm256_cmpgt_epi32(f2, zero), _mm256_set1_epi32(2))),
        _mm256_max_epi32(_mm256_and_si256(_mm256_cmpgt_epi32(f3, zero), _mm256_set1_epi32(3)),
                         _mm256_and_si256(_mm256_cmpgt_epi32(f4, zero), _mm256_set1_epi32(4))));
    __m256i len = _mm256_sub_epi32(_mm256_add_epi32(n, keep), _mm256_cmpgt_epi32(keep, zero));
    uint32_t WI[8], WF[8], N[8], LEN[8];
    _mm256_storeu_si256((__m256i *)WI, wi);
    _mm256_storeu_si256((__m256i *)WF, wf);
    _mm256_storeu_si256((__m256i *)N, n);
    _mm256_storeu_si256((__m256i *)LEN, len);
    for (int l = 0; l < cnt; l++) {
        *p = '-';
        p += neg >> l & 1;
        uint64_t w = WI[l] | (uint64_t)WF[l] << (8 * (N[l] + 1));
        memcpy(p, &w, 8);
        p += LEN[l];
        *p++ = sep;
    }
    return p;
}
#endif

/* The longest text: DBL_MAX has 309 digits, then '.', 17 decimals, a sign. */
#define NUM_MAX 400

/* printf for what the fast path does not take (|v| >= 1e9, > 9 decimals,
 * not finite), trailing zeros and "-0" removed; p holds NUM_MAX bytes. */
static int format_slow(char *p, double v, int decimals)
{
    int n = snprintf(p, NUM_MAX, "%.*f", decimals, v);
    if (n <= 0 || n >= NUM_MAX) /* not reached: decimals <= 17 */
        n = snprintf(p, NUM_MAX, "%.17g", v);
    if (isfinite(v) && memchr(p, '.', (size_t)n)) {
        while (n > 0 && p[n - 1] == '0')
            n--;
        if (n > 0 && p[n - 1] == '.')
            n--;
    }
    p[n] = '\0';
    if (!strcmp(p, "-0"))
        return (int)(memcpy(p, "0", 2), 1);
    return n;
}

static int format_num(char *p, double v, int decimals)
{
    if (decimals < 0)
        decimals = 0;
    if (decimals > 17)
        decimals = 17;
    int n = format_quick(p, v, decimals);
    if (n >= 0)
        return n;
    if (decimals <= 9 && fabs(v) < 1e9)
        return format_fast(p, v, decimals);
    return format_slow(p, v, decimals);
}

shg_status shg_dbuf_num(shg_dbuf *b, double v, int decimals)
{
    char tmp[NUM_MAX];
    int n = format_num(tmp, v, decimals);
    return shg_dbuf_add(b, tmp, (size_t)n);
}

shg_status shg_dbuf_nums(shg_dbuf *b, const double *v, int n, int decimals, char sep)
{
    if (n <= 0 || b->status)
        return b->status;
    if (reserve(b, (size_t)n * 65)) {
        /* near the cap: number by number, so the cap is honoured exactly */
        b->status = b->status == SHG_ELIMIT ? SHG_OK : b->status;
        for (int i = 0; i < n && !b->status; i++) {
            shg_dbuf_num(b, v[i], decimals);
            if (i + 1 < n)
                shg_dbuf_add(b, &sep, 1);
        }
        return b->status;
    }
    char *p = b->data + b->len;
    /* each number is followed by sep, the last one's taken back at the
     * end; eight (then four) at a time where the CPU has AVX2, a group
     * with a number outside the quick case one at a time */
#ifdef SHG_X86_AVX2
    const int eight = decimals >= 1 && decimals <= 4 && shg_cpu_avx2();
#endif
    for (int i = 0; i < n;) {
#ifdef SHG_X86_AVX2
        int cnt = eight && i + 8 <= n ? 8 : eight && i + 4 <= n ? 4 : 1;
        if (cnt > 1) {
            char *q = quick8(p, v + i, cnt, decimals, sep);
            if (q) {
                p = q;
                i += cnt;
                continue;
            }
        }
#else
        int cnt = 1;
#endif
        for (int end = i + cnt; i < end; i++) {
            int len = format_quick(p, v[i], decimals);
            if (len >= 0) {
                p += len;
            } else if (decimals <= 9 && decimals >= 0 && fabs(v[i]) < 1e9) {
                p += format_fast(p, v[i], decimals); /* at most 21 of the 65 reserved */
            } else { /* a long number: the rest one by one, each with its own reserve */
                b->len = (size_t)(p - b->data);
                b->data[b->len] = '\0';
                for (int k = i; k < n && !b->status; k++) {
                    shg_dbuf_num(b, v[k], decimals);
                    if (k + 1 < n)
                        shg_dbuf_add(b, &sep, 1);
                }
                return b->status;
            }
            *p++ = sep;
        }
    }
    p--; /* the last number's sep */
    b->len = (size_t)(p - b->data);
    b->data[b->len] = '\0';
    return SHG_OK;
}

char *shg_dbuf_take(shg_dbuf *b, size_t *len)
{
    char *p = b->data;
    if (len)
        *len = b->len;
    if (!p) {
        p = malloc(1);
        if (p)
            p[0] = '\0';
    }
    b->data = NULL;
    b->len = b->alloc = 0;
    return p;
}

void shg_json_put_safe_string(shg_dbuf *out, const char *s)
{
    shg_dbuf_add(out, "\"", 1);
    for (const unsigned char *q = (const unsigned char *)s; *q; q++) {
        if (*q == '"' || *q == '\\') {
            char e[2] = {'\\', (char)*q};
            shg_dbuf_add(out, e, 2);
        } else if (*q < 0x20 || *q >= 0x7f) {
            shg_dbuf_add(out, "?", 1);
        } else {
            shg_dbuf_add(out, q, 1);
        }
    }
    shg_dbuf_add(out, "\"", 1);
}

void shg_xml_put_text(shg_dbuf *b, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<':
            shg_dbuf_puts(b, "&lt;");
            break;
        case '>':
            shg_dbuf_puts(b, "&gt;");
            break;
        case '&':
            shg_dbuf_puts(b, "&amp;");
            break;
        case '"':
            shg_dbuf_puts(b, "&quot;");
            break;
        default:
            shg_dbuf_add(b, s, 1);
        }
    }
}
