/*
 * glove.h - data-glove sensor rows onto the 45 channels, through a map
 * file (docs/import.md; config/import/cyberglove22.glove is the 22-sensor
 * CyberGlove layout).
 *
 * Map file, one setting or channel a line ('#' starts a comment):
 *
 *   fps 24             rows per second (required)
 *   columns 22         numbers a row must have (required)
 *   separator auto     ',' ';' ':' tab space, or auto (the first of
 *                      tab ; : , that the first row holds, else space)
 *   decimal .          '.' or ',' (a decimal comma: then ',' cannot
 *                      separate)
 *   skip 0             header lines before the first row
 *   index_mcp_x 4 -57.29578 0
 *                      CHANNEL COLUMN SCALE [OFFSET]: degrees = value *
 *                      SCALE + OFFSET; COLUMN counts from 0; channels not
 *                      named are 0 (the rest pose)
 *
 * Rows: `columns` numbers split by the separator (spaces around a
 * separator are allowed), CR LF or LF line ends.  A value that is not a
 * number is an error naming its line and column; so is a row with another
 * count.
 */
#ifndef SHG_GLOVE_H
#define SHG_GLOVE_H

#include <stddef.h>

#include "dbuf.h"
#include "hand.h"
#include "recording.h"
#include "shg_status.h"

#define SHG_GLOVE_MAX_COLUMNS 256

typedef struct {
    double fps;
    int columns;
    char separator; /* 0: auto; ' ' any run of spaces/tabs */
    char decimal;
    int skip;
    int column[SHG_NCHAN]; /* -1: not mapped */
    double scale[SHG_NCHAN], offset[SHG_NCHAN];
} shg_glove_map;

shg_status shg_glove_map_parse(const char *text, size_t len, shg_glove_map *m, shg_err *err);

/* The rows of text as a recording at m->fps (no labels), at most
 * 1 000 000 of them. */
shg_status shg_glove_read(const char *text, size_t len, const shg_glove_map *m,
                          shg_recording **out, shg_err *err);
/* The rows of text resampled to fps (0: m->fps) as they are read, linear
 * between rows as shg_recording_resample (the same frames), at most
 * max_frames frames (SHG_ELIMIT past them, at the line that passes them);
 * *nrows (may be NULL) receives the rows.  Only the frames made are held:
 * memory is 360 bytes per output frame, whatever the rows. */
shg_status shg_glove_read_at(const char *text, size_t len, const shg_glove_map *m, double fps,
                             long max_frames, shg_recording **out, long *nrows, shg_err *err);

/* What was mapped, as JSON: {"fps":24,"columns":22,"channels":{"index_mcp_x":
 * {"column":4,"scale":-57.29578,"offset":0},...},"unmapped":[...]} */
void shg_glove_report(const shg_glove_map *m, shg_dbuf *out);

#endif
