/* util.c - the helpers the commands share (cli.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "cli.h"
#include "fileio.h"

const char *const cli_prog = "shigusa";

int cli_fail(const char *what, const shg_err *e)
{
    fprintf(stderr, "%s: %s: %s\n", cli_prog, what, e->msg[0] ? e->msg : shg_strerror(e->code));
    return 1;
}

int cli_bad_usage(const char *cmd, const char *msg)
{
    fprintf(stderr, "%s %s: %s\nTry '%s %s --help'.\n", cli_prog, cmd, msg, cli_prog, cmd);
    return 2;
}

int cli_parse_long(const char *s, long lo, long hi, long *out)
{
    char *e;
    errno = 0;
    long v = strtol(s, &e, 10);
    if (e == s || *e || errno || v < lo || v > hi)
        return 0;
    *out = v;
    return 1;
}

int cli_ends_with(const char *s, const char *suf)
{
    size_t n = strlen(s), m = strlen(suf);
    return n >= m && strcmp(s + n - m, suf) == 0;
}

shg_status cli_load_any(const char *path, double txt_fps, shg_recording **r, shg_err *e)
{
    if (cli_ends_with(path, ".bvh")) {
        shg_bvh *b = NULL;
        shg_status st = shg_bvh_load(path, &b, e);
        if (st)
            return st;
        st = shg_bvh_to_recording(b, r, e);
        shg_bvh_free(b);
        if (st)
            shg_err_prefix(e, path);
        return st;
    }
    if (cli_ends_with(path, ".txt"))
        return shg_recording_load_matrix(path, txt_fps, r, e);
    return shg_recording_load(path, NULL, r, e);
}

int cli_parse_angles(const char *s, double out[SHG_NCHAN])
{
    const char *p = s;
    for (int c = 0; c < SHG_NCHAN; c++) {
        char *e;
        errno = 0;
        double v = strtod(p, &e);
        if (e == p || errno || !isfinite(v))
            return 0;
        out[c] = v;
        p = e;
        while (*p == ' ')
            p++;
        if (c + 1 < SHG_NCHAN) {
            if (*p != ',')
                return 0;
            p++;
        }
    }
    return *p == '\0';
}

int cli_write_out(const char *path, shg_dbuf *b)
{
    if (b->status) {
        fprintf(stderr, "%s: cannot format output: %s\n", cli_prog, shg_strerror(b->status));
        return 1;
    }
    if (!path || strcmp(path, "-") == 0) {
        if (fwrite(b->data, 1, b->len, stdout) != b->len || fflush(stdout) != 0) {
            fprintf(stderr, "%s: cannot write to standard output: %s\n", cli_prog, strerror(errno));
            return 1;
        }
        return 0;
    }
    shg_err e;
    shg_err_clear(&e);
    if (shg_file_write_atomic(path, b->data, b->len, &e))
        return cli_fail("write", &e);
    return 0;
}

int cli_parse_double_arg(const char *s, double lo, double hi, double *out)
{
    char *e;
    errno = 0;
    double v = strtod(s, &e);
    if (e == s || *e || errno || !(v >= lo && v <= hi))
        return 0;
    *out = v;
    return 1;
}
