/* log.c - the log line and the clock (log.h). */
#define _GNU_SOURCE /* program_invocation_short_name */
#include "log.h"

#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <time.h>

#include <systemd/sd-journal.h>

#define MAX_FIELDS 16

static pthread_mutex_t log_mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_once_t journal_once = PTHREAD_ONCE_INIT;
static int journal; /* stderr is the journal's stream: send fields */
static __thread const char *cur_request;

/* systemd.exec(5): $JOURNAL_STREAM is "DEVICE:INODE" of the stream that
 * systemd connected to the journal; it is stderr's only if both match
 * (a shell redirect in between makes it something else). */
static void journal_detect(void)
{
    const char *js = getenv("JOURNAL_STREAM");
    struct stat st;
    unsigned long long dev, ino;
    char tail;
    if (js && sscanf(js, "%llu:%llu%c", &dev, &ino, &tail) == 2 && fstat(2, &st) == 0 &&
        (unsigned long long)st.st_dev == dev && (unsigned long long)st.st_ino == ino)
        journal = 1;
}

int shg_log_to_journal(void)
{
    pthread_once(&journal_once, journal_detect);
    return journal;
}

void shg_log_request(const char *id)
{
    cur_request = id;
}

/* Send the line as fields; 0 when the journal took it. */
static int journal_send(int prio, const char *msg, const char *const *fields)
{
    char pf[16], mf[2100], rf[160];
    struct iovec iov[MAX_FIELDS + 4];
    int n = 0;
    snprintf(mf, sizeof mf, "MESSAGE=%s", msg);
    snprintf(pf, sizeof pf, "PRIORITY=%d", prio);
    iov[n++] = (struct iovec){mf, strlen(mf)};
    iov[n++] = (struct iovec){pf, strlen(pf)};
    char idf[96];
    snprintf(idf, sizeof idf, "SYSLOG_IDENTIFIER=%s", program_invocation_short_name);
    iov[n++] = (struct iovec){idf, strlen(idf)};
    if (cur_request) {
        snprintf(rf, sizeof rf, "REQUEST_ID=%s", cur_request);
        iov[n++] = (struct iovec){rf, strlen(rf)};
    }
    for (int i = 0; fields && fields[i] && i < MAX_FIELDS; i++)
        iov[n++] = (struct iovec){(void *)fields[i], strlen(fields[i])};
    return sd_journal_sendv(iov, n) < 0;
}

static void log_line(int prio, const char *const *fields, const char *fmt, va_list ap)
{
    char line[2048];
    int saved = errno; /* a caller may log between a call and its errno check */
    vsnprintf(line, sizeof line, fmt, ap);
    if (shg_log_to_journal() && journal_send(prio, line, fields) == 0) {
        errno = saved;
        return;
    }
    pthread_mutex_lock(&log_mu);
    if (cur_request)
        fprintf(stderr, "<%d>%s request=%s\n", prio, line, cur_request);
    else
        fprintf(stderr, "<%d>%s\n", prio, line);
    fflush(stderr);
    pthread_mutex_unlock(&log_mu);
    errno = saved;
}

void shg_log(int prio, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    log_line(prio, NULL, fmt, ap);
    va_end(ap);
}

void shg_log_fields(int prio, const char *const *fields, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    log_line(prio, fields, fmt, ap);
    va_end(ap);
}

double shg_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}
