/*
 * deadline.h - a point in time long work stops at.
 *
 * A deadline is CLOCK_MONOTONIC seconds (the daemon's shg_now()); 0 means
 * none.  The loops whose length the caller cannot bound in advance (the
 * contact solver's scan and iterations, GV's bisection, the limits'
 * rounds) test it every so often and return SHG_ETIMEDOUT past it: the
 * caller's work is then abandoned, its workspace still reusable.
 */
#ifndef SHG_DEADLINE_H
#define SHG_DEADLINE_H

#include <time.h>

/* 1 when deadline (> 0) has passed. */
static inline int shg_deadline_passed(double deadline)
{
    if (deadline <= 0)
        return 0;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9 > deadline;
}

/* How often (in frames) a per-frame loop tests it: about a millisecond
 * of the costliest per-frame work. */
#define SHG_DEADLINE_FRAMES 256

/* In a loop over frames: 1 when frame t is one the deadline is tested at
 * and it has passed. */
static inline int shg_deadline_passed_at(long t, double deadline)
{
    return t % SHG_DEADLINE_FRAMES == 0 && shg_deadline_passed(deadline);
}

#endif
