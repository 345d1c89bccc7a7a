/* test_harness.c - the harness's own rules (check.h): a test with no check
 * fails, a skipped one is not counted as passed, CHECK_NEED fails a test
 * whose fixture is missing, a FIXTURE runs under CHECK_ONLY, and the
 * binaries work from any directory.  Each inner suite runs in a child
 * process, its output read back. */
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"

static int have;

static void inner_checks(void)
{
    CHECK(1 + 1 == 2, "arithmetic");
    CHECK(have >= 0, "a second check");
}
static void inner_nothing(void)
{
}
static void inner_skip(void)
{
    CHECK_SKIP("not here");
}
static void inner_fixture(void)
{
    have = 1;
    CHECK(have, "made");
}
static void inner_needs(void)
{
    CHECK_NEED(have, "the fixture (inner_fixture)");
    CHECK(have == 1, "the fixture's value");
}
static void inner_fails(void)
{
    CHECK(0, "on purpose");
}

/* Run tests[0..n) as suite "inner" in a child (CHECK_ONLY=only, NULL:
 * unset) from directory dir; its output into out, the exit status back. */
static int run_inner(const check_test *tests, int n, const char *only, const char *dir, char *out,
                     size_t cap)
{
    int fd[2];
    if (pipe(fd))
        return -1;
    fflush(stdout);
    pid_t pid = fork();
    if (pid == 0) {
        dup2(fd[1], 1);
        dup2(fd[1], 2); /* the inner failures' messages too, not in this suite's output */
        close(fd[0]);
        if (only)
            setenv("CHECK_ONLY", only, 1);
        else
            unsetenv("CHECK_ONLY");
        if (dir && chdir(dir))
            _exit(99);
        have = 0;
        int rc = check_run("inner", tests, n);
        fflush(stdout);
        _exit(rc);
    }
    close(fd[1]);
    size_t len = 0;
    ssize_t r;
    while (len + 1 < cap && (r = read(fd[0], out + len, cap - 1 - len)) > 0)
        len += (size_t)r;
    out[len] = 0;
    close(fd[0]);
    int st;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void test_zero_checks_fail(void)
{
    static const check_test t[] = {T(inner_checks), T(inner_nothing), T(inner_skip)};
    char out[4096];
    int rc = run_inner(t, 3, NULL, NULL, out, sizeof out);
    CHECK(rc == 1, "exit %d", rc);
    CHECK(strstr(out, "ok   inner.inner_checks (2 checks)\n") != NULL, "%s", out);
    CHECK(strstr(out, "FAIL inner.inner_nothing (0 checks: it tested nothing)\n") != NULL, "%s",
          out);
    CHECK(strstr(out, "skip inner.inner_skip\n") != NULL, "%s", out);
    CHECK(strstr(out, "\n1 passed, 1 failed, 1 skipped\n") != NULL, "%s", out);
}

static void test_failures_counted(void)
{
    static const check_test t[] = {T(inner_fails), T(inner_checks)};
    char out[4096];
    int rc = run_inner(t, 2, NULL, NULL, out, sizeof out);
    CHECK(rc == 1, "exit %d", rc);
    CHECK(strstr(out, "FAIL inner.inner_fails (1 of 1 checks failed)\n") != NULL, "%s", out);
    CHECK(strstr(out, "\n1 passed, 1 failed\n") != NULL, "%s", out);
}

static void test_fixture_under_check_only(void)
{
    static const check_test with[] = {FIXTURE(inner_fixture), T(inner_checks), T(inner_needs)};
    char out[4096];
    int rc = run_inner(with, 3, "needs", NULL, out, sizeof out);
    CHECK(rc == 0, "exit %d: %s", rc, out);
    CHECK(strstr(out, "ok   inner.inner_fixture (1 checks)\n") != NULL, "the fixture ran: %s",
          out);
    CHECK(strstr(out, "inner.inner_checks") == NULL, "the unselected test did not run: %s", out);
    CHECK(strstr(out, "ok   inner.inner_needs (2 checks)\n") != NULL, "%s", out);
    /* the same fixture as an ordinary test is not run: the dependant fails, saying why */
    static const check_test without[] = {T(inner_fixture), T(inner_needs)};
    rc = run_inner(without, 2, "needs", NULL, out, sizeof out);
    CHECK(rc == 1, "exit %d: %s", rc, out);
    CHECK(strstr(out, "FAIL inner.inner_needs (1 of 1 checks failed)\n") != NULL, "%s", out);
}

/* From / the harness changes to the checkout: a file of the tree opens. */
static void inner_tree_file(void)
{
    FILE *f = fopen("config/shigusad.conf", "r");
    CHECK(f != NULL, "config/shigusad.conf from the checkout");
    if (f)
        fclose(f);
    const char *b = getenv("SHG_BUILD");
    CHECK(b && b[0] == '/', "SHG_BUILD absolute: %s", b ? b : "(unset)");
}

static void test_any_directory(void)
{
    static const check_test t[] = {T(inner_tree_file)};
    char out[4096];
    int rc = run_inner(t, 1, NULL, "/", out, sizeof out);
    CHECK(rc == 0, "exit %d: %s", rc, out);
    CHECK(strstr(out, "ok   inner.inner_tree_file (2 checks)\n") != NULL, "%s", out);
}

CHECK_MAIN("harness", T(test_zero_checks_fail), T(test_failures_counted),
           T(test_fixture_under_check_only), T(test_any_directory))
