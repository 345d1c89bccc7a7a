/*
 * log.h - the daemon's log line and clock, for every part of it (the
 * server, the workers, the stores): no other dependency than libsystemd.
 *
 * Where a line goes: when systemd started the daemon with its stderr
 * connected to the journal ($JOURNAL_STREAM names stderr's device and
 * inode, systemd.exec(5)), each line is sent with sd_journal_sendv as
 * structured fields (MESSAGE, PRIORITY, SYSLOG_IDENTIFIER, REQUEST_ID and
 * the caller's own); otherwise, or when the journal cannot be reached, it
 * is one line on stderr with a priority prefix, "<5>message request=ID".
 */
#ifndef SHG_LOG_H
#define SHG_LOG_H

/* One log line (journald priority: 3 err, 4 warning, 5 notice, 6 info);
 * lines from different threads do not mix. */
void shg_log(int prio, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* The same with structured fields for the journal: fields is NULL or a
 * NULL-terminated list of "NAME=value" strings (NAME in [A-Z0-9_], not
 * starting with '_'); on stderr only the message is written, so a caller
 * puts what a reader of plain lines needs into the message too. */
void shg_log_fields(int prio, const char *const *fields, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* The request this thread is working for: its id (borrowed, or NULL for
 * none) is added to every line the thread logs until it is changed. */
void shg_log_request(const char *id);

/* 1 when lines go to the journal as fields (decided at the first line). */
int shg_log_to_journal(void);

/* Seconds on the monotonic clock. */
double shg_now(void);

#endif
