/*
 * cli.h - what the commands of `shigusa` (daemon/cli/, one file each)
 * share: the program's name, the command functions main.c's table
 * dispatches to, and the helpers in util.c.
 *
 * A command takes its own argv (argv[0] is its name) and returns the exit
 * status: 0 success, 1 the work failed (bad file, I/O), 2 bad usage.
 */
#ifndef SHG_CLI_H
#define SHG_CLI_H

#include <stdio.h>

#include "dbuf.h"
#include "hand.h"
#include "recording.h"
#include "rig.h"
#include "shg_status.h"
#include "synth.h"

extern const char *const cli_prog;

int cli_simulate(int argc, char **argv);
int cli_render(int argc, char **argv);
int cli_convert(int argc, char **argv);
int cli_import(int argc, char **argv);
int cli_inspect(int argc, char **argv);
int cli_stats(int argc, char **argv);
int cli_train(int argc, char **argv);
int cli_info(int argc, char **argv);
int cli_synth(int argc, char **argv);
int cli_play(int argc, char **argv);
/* Send res (and lres, the left hand's, or NULL) to the VMC receiver at
 * target ("HOST:PORT") in real time (vmc_play.c); 0, or 1 with e set. */
int cli_vmc_play(const char *target, const shg_synth_result *res, const shg_synth_result *lres,
                 const shg_rig *rig, int hand, shg_err *e);
/* Send the frames of an ndjson stream read from path ("-": standard input;
 * its head line's fps, then {"frame": N, "angles": [45]} lines) to target,
 * frame N at its time from the first: 0, or 1 with e set. */
int cli_vmc_from(const char *target, const char *path, const shg_rig *rig, int hand, shg_err *e);
int cli_motion(int argc, char **argv);
int cli_export(int argc, char **argv);

/* util.c */
/* Print "shigusa: WHAT: message" and return 1. */
int cli_fail(const char *what, const shg_err *e);
/* Print the usage error with a pointer to --help and return 2. */
int cli_bad_usage(const char *cmd, const char *msg);
/* A decimal integer (or number) in [lo, hi], all of s: 1 and *out, else 0. */
int cli_parse_long(const char *s, long lo, long hi, long *out);
int cli_parse_double_arg(const char *s, double lo, double hi, double *out);
int cli_ends_with(const char *s, const char *suf);
/* Load any motion file: recording JSON, BVH with shigusa's hierarchy, or a
 * text matrix (.txt, 45 numbers a line, at txt_fps). */
shg_status cli_load_any(const char *path, double txt_fps, shg_recording **r, shg_err *e);
/* 45 comma-separated numbers. */
int cli_parse_angles(const char *s, double out[SHG_NCHAN]);
/* b to path atomically, or to standard output for NULL or "-"; 0 or 1. */
int cli_write_out(const char *path, shg_dbuf *b);

#endif
