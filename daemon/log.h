/*
 * log.h - the daemon's log line and clock, for every part of it (the
 * server, the workers, the stores): no other dependency.
 */
#ifndef SHG_LOG_H
#define SHG_LOG_H

/* One log line to stderr with a journald priority prefix (<3> err, <4>
 * warning, <6> info); lines from different threads do not mix. */
void shg_log(int prio, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Seconds on the monotonic clock. */
double shg_now(void);

#endif
