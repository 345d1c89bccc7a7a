/* fileio.c - capped whole-file reads and crash-safe file replacement. */
#include "fileio.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

shg_status shg_file_read(const char *path, size_t cap, char **data, size_t *len, shg_err *err)
{
    *data = NULL;
    if (len)
        *len = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return shg_errf(err, errno == ENOENT ? SHG_ENOTFOUND : SHG_EIO, "cannot open %s: %s",
                        path, strerror(errno));
    shg_status st = SHG_OK;
    size_t alloc = 4096, n = 0;
    char *buf = malloc(alloc + 1);
    if (!buf) {
        st = shg_errf(err, SHG_ENOMEM, "out of memory reading %s", path);
        goto out;
    }
    for (;;) {
        if (n == alloc) {
            if (alloc > cap) {
                st = shg_errf(err, SHG_ELIMIT, "%s is larger than the limit of %zu bytes", path,
                              cap);
                goto out;
            }
            size_t na = alloc * 2;
            char *p = realloc(buf, na + 1);
            if (!p) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory reading %s", path);
                goto out;
            }
            buf = p;
            alloc = na;
        }
        ssize_t r = read(fd, buf + n, alloc - n);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            st = shg_errf(err, SHG_EIO, "cannot read %s: %s", path, strerror(errno));
            goto out;
        }
        if (r == 0)
            break;
        n += (size_t)r;
    }
    if (n > cap) {
        st = shg_errf(err, SHG_ELIMIT, "%s is larger than the limit of %zu bytes", path, cap);
        goto out;
    }
    buf[n] = '\0';
    *data = buf;
    buf = NULL;
    if (len)
        *len = n;
out:
    free(buf);
    close(fd);
    return st;
}

static void split_path(const char *path, char *dir, size_t dsz, const char **base)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        snprintf(dir, dsz, ".");
        *base = path;
    } else if (slash == path) {
        snprintf(dir, dsz, "/");
        *base = slash + 1;
    } else {
        snprintf(dir, dsz, "%.*s", (int)(slash - path), path);
        *base = slash + 1;
    }
}

/* A failed write: a full disk (the daemon answers 507) and a refused
 * write (read-only, no permission: 500, not worth a retry) are their own
 * statuses. */
static shg_status write_status(int e)
{
    if (e == ENOSPC || e == EDQUOT)
        return SHG_ENOSPC;
    if (e == EROFS || e == EACCES || e == EPERM)
        return SHG_EROFS;
    return SHG_EIO;
}

/* All len bytes to fd (a write interrupted by a signal is retried): 0, or
 * the errno of the write that failed. */
static int write_all(int fd, const void *data, size_t len)
{
    const char *p = data;
    while (len) {
        ssize_t w = write(fd, p, len);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return w < 0 ? errno : EIO;
        p += w;
        len -= (size_t)w;
    }
    return 0;
}

/* Write into what is already there (a device, a FIFO): no temporary, no
 * rename, which would put a regular file in its place. */
static shg_status write_in_place(const char *path, const void *data, size_t len, shg_err *err)
{
    int fd = open(path, O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (fd < 0)
        return shg_errf(err, write_status(errno), "cannot open %s: %s", path, strerror(errno));
    int e = write_all(fd, data, len);
    if (e) {
        close(fd);
        return shg_errf(err, write_status(e), "cannot write %s: %s", path, strerror(e));
    }
    if (close(fd) != 0)
        return shg_errf(err, write_status(errno), "cannot close %s: %s", path, strerror(errno));
    return SHG_OK;
}

shg_status shg_file_write_atomic(const char *path, const void *data, size_t len, shg_err *err)
{
    char dir[4096], tmp[4096 + 64];
    const char *base;
    split_path(path, dir, sizeof dir, &base);
    if (!*base)
        return shg_errf(err, SHG_EINVAL, "'%s' names a directory, not a file", path);
    struct stat sb;
    if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
        if (S_ISDIR(sb.st_mode))
            return shg_errf(err, SHG_EINVAL, "'%s' is a directory, not a file", path);
        return write_in_place(path, data, len, err);
    }
    snprintf(tmp, sizeof tmp, "%s/.%s.%ld.XXXXXX", dir, base, (long)getpid());
    /* ".<name>.<pid>.XXXXXX.tmp": hidden, unique, recognisable as ours. */
    size_t tl = strlen(tmp);
    if (tl + 4 >= sizeof tmp)
        return shg_errf(err, SHG_EINVAL, "path too long: %s", path);
    memcpy(tmp + tl, ".tmp", 5);
    int fd = mkstemps(tmp, 4);
    if (fd < 0)
        return shg_errf(err, write_status(errno), "cannot create a temporary file in %s: %s",
                        dir, strerror(errno));
    shg_status st = SHG_OK;
    int we = write_all(fd, data, len);
    if (we) {
        st = shg_errf(err, write_status(we), "cannot write %s: %s", tmp, strerror(we));
        goto fail;
    }
    if (fchmod(fd, 0644) != 0 || fsync(fd) != 0) {
        st = shg_errf(err, write_status(errno), "cannot sync %s: %s", tmp, strerror(errno));
        goto fail;
    }
    if (close(fd) != 0) {
        fd = -1;
        st = shg_errf(err, write_status(errno), "cannot close %s: %s", tmp, strerror(errno));
        goto fail;
    }
    fd = -1;
    if (rename(tmp, path) != 0) {
        st = shg_errf(err, write_status(errno), "cannot rename %s to %s: %s", tmp, path,
                      strerror(errno));
        goto fail;
    }
    int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        int rc = fsync(dfd);
        int e = errno;
        close(dfd);
        if (rc != 0 && e != EINVAL)
            return shg_errf(err, SHG_EIO, "cannot sync directory %s: %s", dir, strerror(e));
    }
    return SHG_OK;
fail:
    if (fd >= 0)
        close(fd);
    unlink(tmp);
    return st;
}

shg_status shg_mkdirs(const char *path, shg_err *err)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf)
        return shg_errf(err, SHG_EINVAL, "bad directory name '%s'", path);
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0755) != 0 && errno != EEXIST)
                return shg_errf(err, SHG_EIO, "cannot create directory %s: %s", buf,
                                strerror(errno));
            buf[i] = c;
        }
    }
    struct stat sb;
    if (stat(path, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return shg_errf(err, SHG_EIO, "%s exists and is not a directory", path);
    return SHG_OK;
}

int shg_dir_clean_tmp(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    int removed = 0;
    struct dirent *de;
    while ((de = readdir(d))) {
        size_t n = strlen(de->d_name);
        if (de->d_name[0] == '.' && n > 5 && strcmp(de->d_name + n - 4, ".tmp") == 0) {
            char p[4096];
            snprintf(p, sizeof p, "%s/%s", dir, de->d_name);
            if (unlink(p) == 0)
                removed++;
        }
    }
    closedir(d);
    return removed;
}

void shg_err_in_file(shg_err *err, const char *path)
{
    if (!err)
        return;
    char msg[sizeof err->msg];
    snprintf(msg, sizeof msg, "%s", err->msg);
    if (err->line <= 0) {
        shg_errf(err, err->code, "%s: %s", path, msg);
        return;
    }
    const char *m = msg;
    char rest[sizeof err->msg];
    int n = 0;
    if (sscanf(m, "line %*d: %n", &n) == 0 && n > 0) { /* "line 3: expected QS" */
        m += n;
    } else {
        const char *at = strstr(m, " at line ");
        int k = 0;
        if (at && sscanf(at, " at line %*d, column %*d%n", &k) == 0 && k > 0) {
            /* "invalid JSON at line 3, column 2: x" -> "invalid JSON: x" */
            snprintf(rest, sizeof rest, "%.*s%s", (int)(at - m), m, at + k);
            m = rest;
        }
    }
    int line = err->line, col = err->column;
    if (col > 0)
        shg_errf(err, err->code, "%s:%d:%d: %s", path, line, col, m);
    else
        shg_errf(err, err->code, "%s:%d: %s", path, line, m);
    err->line = line;
    err->column = col;
}

shg_status shg_file_parse(const char *path, size_t cap, shg_parse_fn parse, void *out,
                          shg_err *err)
{
    char *data = NULL;
    size_t len = 0;
    shg_status st = shg_file_read(path, cap, &data, &len, err);
    if (st)
        return st;
    if (err)
        err->line = err->column = 0;
    st = parse(data, len, out, err);
    free(data);
    if (st)
        shg_err_in_file(err, path);
    return st;
}

void shg_lines_init(shg_lines *it, const char *text, size_t len)
{
    it->p = text;
    it->end = text + len;
    it->line = 0;
}

int shg_lines_next(shg_lines *it, char *buf, size_t cap)
{
    if (it->p >= it->end)
        return 0;
    const char *eol = memchr(it->p, '\n', (size_t)(it->end - it->p));
    if (!eol)
        eol = it->end;
    size_t n = (size_t)(eol - it->p);
    const char *start = it->p;
    it->p = eol + 1;
    it->line++;
    if (n && start[n - 1] == '\r')
        n--;
    if (n >= cap)
        return -1;
    if (memchr(start, '\0', n))
        return -2;
    memcpy(buf, start, n);
    buf[n] = '\0';
    return 1;
}
