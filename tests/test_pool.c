/* test_pool.c - the worker pool's rules (daemon/pool.h) on jobs that block
 * until the test lets them go: the heavy lane leaves a worker to light
 * jobs, light jobs go first, a queued job past its deadline is handed back
 * at once, a running job's start is reported, and stopping drains. */
#include <pthread.h>
#include <stdatomic.h>
#include <time.h>

#include "check.h"
#include "log.h"
#include "pool.h"

typedef struct {
    atomic_int started, finished;
    atomic_int release; /* the job may finish */
    int order;          /* when it started, among all jobs */
} tjob;

static atomic_int start_order;

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static void run(void *job, void *ctx)
{
    (void)ctx;
    tjob *j = job;
    j->order = atomic_fetch_add(&start_order, 1);
    atomic_store(&j->started, 1);
    while (!atomic_load(&j->release))
        sleep_ms(1);
    atomic_store(&j->finished, 1);
}

/* Wait up to 2 s for *flag. */
static int wait_for(atomic_int *flag)
{
    for (int i = 0; i < 2000 && !atomic_load(flag); i++)
        sleep_ms(1);
    return atomic_load(flag);
}

static void test_heavy_lane(void)
{
    shg_pool *p = shg_pool_new(2, 16, 1, run, NULL, NULL);
    CHECK_NEED(p != NULL, "a pool of 2 workers");
    tjob h1 = {0}, h2 = {0}, l1 = {0};
    double far = shg_now() + 60;
    CHECK(shg_pool_submit(p, &h1, 1, far) && shg_pool_submit(p, &h2, 1, far), "two heavy jobs");
    CHECK(wait_for(&h1.started), "the first heavy job runs");
    sleep_ms(50);
    CHECK(!atomic_load(&h2.started), "the second waits: one heavy job at a time of 2 workers");
    CHECK(shg_pool_submit(p, &l1, 0, far), "a light job");
    CHECK(wait_for(&l1.started), "the light job runs on the free worker while a heavy one waits");
    shg_pool_stats st;
    shg_pool_stats_get(p, &st);
    CHECK(st.running == 2 && st.heavy_running == 1 && st.heavy_queued == 1 && st.queued == 1,
          "stats: 2 running (1 heavy), 1 heavy queued (got %zu, %zu, %zu, %zu)", st.running,
          st.heavy_running, st.heavy_queued, st.queued);
    CHECK(st.oldest_start > 0 && st.oldest_start <= shg_now(), "the oldest job's start is known");
    atomic_store(&l1.release, 1);
    atomic_store(&h1.release, 1);
    CHECK(wait_for(&h2.started), "the second heavy job runs once the first is done");
    atomic_store(&h2.release, 1);
    shg_pool_stop(p);
    CHECK(h1.finished && h2.finished && l1.finished, "stop drains every job");
}

static void test_light_first(void)
{
    shg_pool *p = shg_pool_new(1, 16, 1, run, NULL, NULL);
    CHECK_NEED(p != NULL, "a pool of 1 worker");
    tjob block = {0}, h = {0}, l = {0};
    double far = shg_now() + 60;
    shg_pool_submit(p, &block, 0, far);
    CHECK(wait_for(&block.started), "the worker is busy");
    shg_pool_submit(p, &h, 1, far);
    shg_pool_submit(p, &l, 0, far);
    atomic_store(&block.release, 1);
    CHECK(wait_for(&l.started), "the light job runs");
    atomic_store(&l.release, 1);
    CHECK(wait_for(&h.started), "then the heavy one");
    CHECK(l.order < h.order, "the light job queued after the heavy one ran first (%d < %d)",
          l.order, h.order);
    atomic_store(&h.release, 1);
    shg_pool_stop(p);
}

static tjob *expired_seen[4];
static int nexpired;

static void on_expired(void *job)
{
    if (nexpired < 4)
        expired_seen[nexpired++] = job;
}

static void test_expire(void)
{
    shg_pool *p = shg_pool_new(1, 3, 1, run, NULL, NULL);
    CHECK_NEED(p != NULL, "a pool of 1 worker");
    tjob block = {0}, soon = {0}, later = {0}, heavy = {0};
    double now = shg_now();
    shg_pool_submit(p, &block, 0, now + 60);
    CHECK(wait_for(&block.started), "the worker is busy");
    CHECK(shg_pool_submit(p, &soon, 0, now + 0.05) && shg_pool_submit(p, &heavy, 1, now + 0.05) &&
              shg_pool_submit(p, &later, 0, now + 60),
          "three jobs wait");
    tjob over = {0};
    CHECK(!shg_pool_submit(p, &over, 0, now + 60), "a full queue (3 in both lanes together) refuses");
    CHECK(shg_pool_expire(p, now, on_expired) == 0, "nothing is past its deadline yet");
    sleep_ms(100);
    int n = shg_pool_expire(p, shg_now(), on_expired);
    CHECK(n == 2 && nexpired == 2, "the two jobs past their deadline are handed back (%d)", n);
    CHECK(!soon.started && !heavy.started, "and never run");
    shg_pool_stats st;
    shg_pool_stats_get(p, &st);
    CHECK(st.queued == 1 && st.expired == 2, "one still waits, two counted expired");
    atomic_store(&block.release, 1);
    CHECK(wait_for(&later.started), "the job within its deadline runs");
    atomic_store(&later.release, 1);
    shg_pool_stop(p);
    CHECK(!soon.started, "an expired job never runs, also when the pool stops");
}

int main(void)
{
    static const check_test tests[] = {T(test_heavy_lane), T(test_light_first),
                                       T(test_expire)};
    return check_run("pool", tests, (int)(sizeof tests / sizeof tests[0]));
}
