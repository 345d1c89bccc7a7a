/*
 * check.h - the test harness: a test is a function; CHECK records a failed
 * assertion with file and line and lets the test go on; each binary prints
 * one line per test and a closing "N passed, N failed" line, which
 * scripts/run-tests.sh adds up.
 */
#ifndef SHG_CHECK_H
#define SHG_CHECK_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int check_failures_in_test;
static int check_skipped_in_test;

/* Mark the running test as skipped (it is then neither passed nor failed). */
#define CHECK_SKIP(...)                                                                           \
    do {                                                                                          \
        check_skipped_in_test = 1;                                                                \
        printf("  skip: ");                                                                       \
        printf(__VA_ARGS__);                                                                      \
        printf("\n");                                                                             \
    } while (0)

#define CHECK(cond, ...)                                                                          \
    do {                                                                                          \
        if (!(cond)) {                                                                            \
            check_failures_in_test++;                                                             \
            fprintf(stderr, "  %s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond);           \
            fprintf(stderr, __VA_ARGS__);                                                         \
            fputc('\n', stderr);                                                                  \
        }                                                                                         \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                                     \
    CHECK(fabs((double)(a) - (double)(b)) <= (tol), "%s = %.12g, %s = %.12g, tolerance %g", #a,  \
          (double)(a), #b, (double)(b), (double)(tol))

/* max |x - ref| / max |ref| (the denominator taken as 1 when ref is all zero):
 * how every numerical comparison against a reference states its tolerance. */
static inline double check_max_rel(const double *x, const double *ref, size_t n)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fabs(x[i] - ref[i]);
        num = d > num ? d : num;
        den = fabs(ref[i]) > den ? fabs(ref[i]) : den;
    }
    return num / (den > 0 ? den : 1);
}

typedef struct {
    const char *name;
    void (*fn)(void);
} check_test;

static inline int check_run(const char *suite, const check_test *tests, int n)
{
    int passed = 0, failed = 0, skipped = 0;
    const char *only = getenv("CHECK_ONLY");
    for (int i = 0; i < n; i++) {
        if (only && !strstr(tests[i].name, only))
            continue;
        check_failures_in_test = 0;
        check_skipped_in_test = 0;
        tests[i].fn();
        if (check_skipped_in_test && !check_failures_in_test) {
            skipped++;
            printf("skip %s.%s\n", suite, tests[i].name);
        } else if (check_failures_in_test) {
            failed++;
            printf("FAIL %s.%s (%d checks failed)\n", suite, tests[i].name,
                   check_failures_in_test);
        } else {
            passed++;
            printf("ok   %s.%s\n", suite, tests[i].name);
        }
        fflush(stdout);
    }
    if (skipped)
        printf("%d passed, %d failed, %d skipped\n", passed, failed, skipped);
    else
        printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}

#define CHECK_MAIN(suite, ...)                                                                    \
    int main(void)                                                                                \
    {                                                                                             \
        static const check_test tests[] = {__VA_ARGS__};                                          \
        return check_run(suite, tests, (int)(sizeof tests / sizeof tests[0]));                    \
    }

#define T(fn) {#fn, fn}

#endif
