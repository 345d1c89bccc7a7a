/* test_format.c - the number writer of the JSON/CSV/BVH output
 * (shg_dbuf_num, core/dbuf.c) against printf("%.*f"): on 10^7 random and
 * edge values, byte for byte the same text as printf gives once its
 * trailing zeros (and a bare trailing '.') are cut and "-0" is written 0,
 * the form the writer documents. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "cpu.h"
#include "dbuf.h"
#include "rng.h"

/* printf, then the writer's documented trimming: the reference */
static void reference(char *out, double v, int d)
{
    int n = snprintf(out, 400, "%.*f", d, v);
    if (memchr(out, '.', (size_t)n)) {
        while (n > 0 && out[n - 1] == '0')
            n--;
        if (n > 0 && out[n - 1] == '.')
            n--;
    }
    out[n] = '\0';
    if (!strcmp(out, "-0"))
        strcpy(out, "0");
}

static long mismatches;

static void one(shg_dbuf *b, double v, int d)
{
    char want[400];
    reference(want, v, d);
    b->len = 0;
    shg_dbuf_num(b, v, d);
    if (b->len != strlen(want) || memcmp(b->data, want, b->len)) {
        if (mismatches++ < 5)
            fprintf(stderr, "  %.17g at %d decimals: wrote '%.*s', printf '%s'\n", v, d,
                    (int)b->len, b->data, want);
    }
}

static double from_bits(uint64_t u)
{
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

static void test_edges(void)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    mismatches = 0;
    const double edge[] = {0.0, -0.0, 0.5, -0.5, 1.5, 2.5, 0.125, 0.375, -0.125, 0.0625, 1e-300,
                           -1e-300, DBL_MIN, -DBL_MIN, DBL_TRUE_MIN, -DBL_TRUE_MIN, 1e9, -1e9,
                           999999999.99999994, -999999999.99999994, 999999999.4999999,
                           1.0049999999999999, 1.005, 0.285, 2.675, 1e-10, 4.35, 180, -180,
                           359.99995, 0.00005, -0.00005, 1e15, 1e22, DBL_MAX, -DBL_MAX, INFINITY,
                           -INFINITY, NAN, 123456789.123456789, 0.1, 0.7, 1.0 / 3, 999, -999,
                           998.99995, 999.00005, 999.5, 99.99995, 9.99995, 0.99995};
    int ne = (int)(sizeof edge / sizeof edge[0]);
    for (int i = 0; i < ne; i++)
        for (int d = 0; d <= 12; d++) {
            one(&b, edge[i], d);
            one(&b, nextafter(edge[i], INFINITY), d);
            one(&b, nextafter(edge[i], -INFINITY), d);
        }
    /* every dyadic half at every precision: k/2^j ties printf breaks to even */
    long n = 0;
    for (int d = 0; d <= 9; d++)
        for (long k = -3000; k <= 3000; k++) {
            double v = (k + 0.5) / pow(10, d); /* near a decimal half */
            one(&b, v, d);
            one(&b, nextafter(v, 0), d);
            one(&b, nextafter(v, INFINITY), d);
            one(&b, ldexp((double)k, -d - 1), d); /* exact binary ties */
            n += 4;
        }
    CHECK(mismatches == 0, "%ld of %ld edge and half values differ from printf", mismatches,
          n + 3L * ne * 13);
    printf("  %ld edge and half values, precisions 0..12: %ld differ from printf\n",
           n + 3L * ne * 13, mismatches);
    shg_dbuf_clear(&b);
}

static void test_ten_million(void)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_rng r;
    shg_rng_seed(&r, 17);
    mismatches = 0;
    const long N = 10000000;
    for (long i = 0; i < N; i++) {
        int d = (int)(shg_rng_u64(&r) % 10);
        double v;
        switch (i % 4) {
        case 0: /* joint angles */
            v = (shg_rng_uniform(&r) - 0.5) * 400;
            break;
        case 1: /* any magnitude below the fast path's limit, and past it */
            v = (shg_rng_uniform(&r) - 0.5) * 2.2e9;
            break;
        case 2: /* any bit pattern that is finite */
            do
                v = from_bits(shg_rng_u64(&r));
            while (!isfinite(v));
            break;
        default: /* short decimals, where ties and near-ties live */
            v = (double)((long long)(shg_rng_u64(&r) % 2000001) - 1000000) /
                (double)(1LL << (shg_rng_u64(&r) % 24));
            break;
        }
        one(&b, v, d);
    }
    CHECK(mismatches == 0, "%ld of %ld random values differ from printf", mismatches, N);
    printf("  %ld random values (angles, |v| < 1.1e9, any finite bits, dyadic decimals), "
           "precisions 0..9: %ld differ from printf\n",
           N, mismatches);
    shg_dbuf_clear(&b);
}

static void test_rows_as_numbers(void)
{
    /* shg_dbuf_nums (rows, as the JSON and CSV writers call it) writes
     * exactly the per-number texts joined by the separator, whichever of
     * the writer's paths each number takes: angles, long numbers, the
     * non-finite, ties */
    shg_dbuf rows, one_b;
    shg_dbuf_init(&rows, 1 << 22);
    shg_dbuf_init(&one_b, 1 << 22);
    shg_rng r;
    shg_rng_seed(&r, 29);
    long bad = 0, n = 0;
    for (int k = 0; k < 20000; k++) {
        double v[45];
        int d = (int)(shg_rng_u64(&r) % 11);
        for (int c = 0; c < 45; c++) {
            unsigned kind = (unsigned)(shg_rng_u64(&r) % 16);
            v[c] = kind < 12   ? (shg_rng_uniform(&r) - 0.3) * 300
                   : kind == 12 ? (shg_rng_uniform(&r) - 0.5) * 4e9
                   : kind == 13 ? (double)(shg_rng_u64(&r) % 20001) / 8.0 - 1250
                   : kind == 14 ? (shg_rng_u64(&r) & 1 ? NAN : -INFINITY)
                                : ((shg_rng_u64(&r) % 2001) + 0.5) / pow(10, d % 10);
        }
        rows.len = 0;
        one_b.len = 0;
        shg_dbuf_nums(&rows, v, 45, d, ',');
        for (int c = 0; c < 45; c++) {
            shg_dbuf_num(&one_b, v[c], d);
            if (c + 1 < 45)
                shg_dbuf_add(&one_b, ",", 1);
        }
        n += 45;
        if (rows.len != one_b.len || memcmp(rows.data, one_b.data, rows.len)) {
            if (bad++ < 3)
                fprintf(stderr, "  row %d at %d decimals:\n  %.*s\n  %.*s\n", k, d,
                        (int)rows.len, rows.data, (int)one_b.len, one_b.data);
        }
    }
    CHECK(bad == 0, "%ld of 20000 rows differ from their numbers written one by one", bad);
    printf("  %ld numbers in 20000 rows of 45: rows equal to the numbers one by one\n", n);
    shg_dbuf_clear(&rows);
    shg_dbuf_clear(&one_b);
}

static void test_rows_against_printf(void)
{
    /* shg_dbuf_nums against printf itself at 1 to 4 decimals, where it
     * writes eight numbers at a time (AVX2): every integer u below
     * 1001 10^d as +-u / 10^d (every digit string, integer lengths 1-4,
     * trailing zeros 0-4, the quick case's limit 999), then the decimal
     * halves (k + 1/2) / 10^d and their neighbours, where the rounding
     * test decides, what rounds to -0 and what lies near the limit, in
     * rows of every length from 1 to 45 (groups of eight, four and one) */
    shg_dbuf rows;
    shg_dbuf_init(&rows, 1 << 22);
    char want[400];
    long n = 0, bad = 0, nrows = 0;
    for (int d = 1; d <= 4; d++) {
        const double s = pow(10, d);
        const long top = 1001L * (long)s;
        /* first what rounds to zero ("-0" is written 0), and the halves
         * around the quick case's limit 999 and around 1000 (a fourth
         * integer digit), with their neighbours and both signs */
        double special[32] = {-0.0, -1e-300, -DBL_TRUE_MIN, -0.4 / s, -0.49 / s, 0.0, 1e-300,
                              0.4 / s};
        for (int e = 0; e < 24; e++) {
            double c = (e / 6 < 2 ? 999 : 1000) * s + (e / 6 % 2 ? 0.5 : -0.5);
            double h = c / s;
            h = e % 3 == 1 ? nextafter(h, 0) : e % 3 == 2 ? nextafter(h, 1e9) : h;
            special[8 + e] = e % 2 ? -h : h;
        }
        double v[45];
        int k = 0, len = 45;
        for (long u = -32; u < top + 4 * 3000; u++) {
            if (u < 0) {
                v[k++] = special[u + 32];
            } else if (u < top) {
                v[k++] = (u & 1 ? -1.0 : 1.0) * (double)u / s;
            } else { /* halves and their neighbours */
                long j = (u - top) / 3;
                double h = ((double)(j % 4000) + 0.5 + (double)(j % 7) * 111) / s;
                int which = (int)((u - top) % 3);
                v[k++] = which == 0 ? h : which == 1 ? nextafter(h, 0) : -nextafter(h, 1e9);
            }
            if (k < len && u + 1 < top + 4 * 3000)
                continue;
            rows.len = 0;
            shg_dbuf_nums(&rows, v, k, d, ',');
            size_t at = 0;
            int row_bad = 0;
            for (int c = 0; c < k && !row_bad; c++) {
                reference(want, v[c], d);
                size_t w = strlen(want);
                int sep_ok =
                    c + 1 < k ? at + w < rows.len && rows.data[at + w] == ',' : at + w == rows.len;
                if (at + w > rows.len || memcmp(rows.data + at, want, w) || !sep_ok) {
                    if (bad < 3)
                        fprintf(stderr, "  %.17g at %d decimals: printf '%s', row '%.*s'\n", v[c],
                                d, want, (int)(rows.len - at < 12 ? rows.len - at : 12),
                                rows.data + at);
                    row_bad = 1;
                }
                at += w + 1;
            }
            bad += row_bad;
            n += k;
            k = 0;
            len = 1 + (int)(++nrows * 17 % 45); /* 17 and 45 coprime: every length */
        }
    }
    CHECK(bad == 0, "%ld rows differ from printf", bad);
    printf("  %ld numbers at 1-4 decimals in rows of 1-45 (%s): %ld rows differ from printf\n", n,
           shg_cpu_avx2() ? "eight at a time, AVX2" : "one at a time: no AVX2 here", bad);
    shg_dbuf_clear(&rows);
}

CHECK_MAIN("format", T(test_edges), T(test_ten_million), T(test_rows_as_numbers),
           T(test_rows_against_printf))
