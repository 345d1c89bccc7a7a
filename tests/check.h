/*
 * check.h - the test harness: a test is a function; CHECK counts an
 * assertion, records a failed one with file and line and lets the test go
 * on; each binary prints one line per test ("ok   SUITE.NAME (N checks)")
 * and a closing "N passed, N failed" line, which scripts/run-tests.sh adds
 * up.
 *
 * A test that made no check and did not skip itself has failed: it tested
 * nothing.  A test that needs what another made (a trained model, a
 * running daemon) says so with CHECK_NEED, which fails it when that is
 * missing; the test that makes it is listed as FIXTURE(fn), which runs
 * even when CHECK_ONLY=SUBSTRING selects other tests.
 *
 * The binaries find the tree's files from any working directory: before
 * the first test the harness changes to the checkout the binary was built
 * from (SHG_SRCDIR, set by the Makefile) and, when SHG_BUILD is not set,
 * sets it to the build directory the binary lies in (BUILD/tests/NAME).
 */
#ifndef SHG_CHECK_H
#define SHG_CHECK_H

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int check_failures_in_test;
static int check_skipped_in_test;
static long check_count_in_test;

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
        check_count_in_test++;                                                                    \
        if (!(cond)) {                                                                            \
            check_failures_in_test++;                                                             \
            fprintf(stderr, "  %s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond);           \
            fprintf(stderr, __VA_ARGS__);                                                         \
            fputc('\n', stderr);                                                                  \
        }                                                                                         \
    } while (0)

/* What this test needs from a fixture (have: a pointer or flag it set, or
 * the call that makes it, evaluated once): a failed check naming it, and
 * the test returns, when it is missing. */
#define CHECK_NEED(have, what)                                                                    \
    do {                                                                                          \
        int check_have_ = (have) ? 1 : 0; /* once: have may start a daemon */                    \
        CHECK(check_have_, "needs %s, which is missing", what);                                  \
        if (!check_have_)                                                                         \
            return;                                                                               \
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
    int fixture; /* run even when CHECK_ONLY selects other tests */
} check_test;

/* Into the checkout, SHG_BUILD set (see the top); 0 when that fails. */
static inline int check_find_tree(void)
{
#ifdef SHG_SRCDIR
    const char *b = getenv("SHG_BUILD");
    char path[PATH_MAX];
    if (b && b[0] != '/' && realpath(b, path)) /* relative to where we were started */
        setenv("SHG_BUILD", path, 1);
    if (!b) { /* BUILD/tests/NAME -> BUILD */
        ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
        if (n > 0) {
            path[n] = 0;
            for (int up = 0; up < 2; up++) {
                char *slash = strrchr(path, '/');
                if (slash)
                    *slash = 0;
            }
            setenv("SHG_BUILD", path, 1);
        }
    }
    if (chdir(SHG_SRCDIR)) {
        fprintf(stderr, "check: cannot change to the checkout %s (built there): ", SHG_SRCDIR);
        perror(NULL);
        return 0;
    }
#endif
    return 1;
}

static inline int check_run(const char *suite, const check_test *tests, int n)
{
    int passed = 0, failed = 0, skipped = 0;
    const char *only = getenv("CHECK_ONLY");
    if (!check_find_tree()) {
        printf("0 passed, 1 failed\n");
        return 1;
    }
    for (int i = 0; i < n; i++) {
        if (only && !strstr(tests[i].name, only) && !tests[i].fixture)
            continue;
        check_failures_in_test = 0;
        check_skipped_in_test = 0;
        check_count_in_test = 0;
        tests[i].fn();
        if (check_skipped_in_test && !check_failures_in_test) {
            skipped++;
            printf("skip %s.%s\n", suite, tests[i].name);
        } else if (check_failures_in_test) {
            failed++;
            printf("FAIL %s.%s (%d of %ld checks failed)\n", suite, tests[i].name,
                   check_failures_in_test, check_count_in_test);
        } else if (check_count_in_test == 0) {
            failed++;
            printf("FAIL %s.%s (0 checks: it tested nothing)\n", suite, tests[i].name);
        } else {
            passed++;
            printf("ok   %s.%s (%ld checks)\n", suite, tests[i].name, check_count_in_test);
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

#define T(fn) {#fn, fn, 0}
#define FIXTURE(fn) {#fn, fn, 1}

#endif
