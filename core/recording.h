/*
 * recording.h - labelled hand-motion recordings and the corpus format.
 *
 * A recording is T frames of SHG_NCHAN angles at fps frames per second,
 * with labelled segments that are contiguous and cover every frame.  Its
 * JSON form (docs/corpus-format.md) is the same body the REST API accepts:
 *
 *   {"format": "shigusa-recording-1",          optional, must match
 *    "fps": 30,                                 0 < fps <= 1000
 *    "channels": ["thumb_cmc_z", ...],          optional, must be the 45 names in order
 *    "frames": [[45 finite numbers], ...],      1 <= T <= limits.max_frames
 *    "labels": [{"label": "g", "start": 0, "end": 62}, ...],
 *    "meta": {...}}                             optional, free-form object
 *
 * Segment ends are exclusive; the first starts at 0, each starts where the
 * previous ended, the last ends at T.  A label is 1..31 characters of
 * [A-Za-z0-9_] (HTS context syntax reserves - + * ? and spaces).  No other
 * top-level key is accepted.  Every error names the field by JSON pointer
 * and, for syntax errors, by line and column.
 *
 * A recording is owned by its creator and freed with shg_recording_free.
 * Functions here are thread-safe on distinct objects.
 */
#ifndef SHG_RECORDING_H
#define SHG_RECORDING_H

#include <stddef.h>

#include "dbuf.h"
#include "hand.h"
#include "shg_status.h"

#define SHG_LABEL_MAX 32 /* bytes including the NUL */
#define SHG_RECORDING_FORMAT "shigusa-recording-1"

typedef struct {
    char label[SHG_LABEL_MAX];
    int start, end; /* frames, end exclusive */
} shg_segment;

typedef struct {
    double fps;
    int nframes;
    double *frames; /* nframes * SHG_NCHAN, row-major, degrees */
    int nseg;
    shg_segment *seg; /* may be 0 segments for unlabelled motion (BVH, CSV) */
    char *meta_json;  /* compact JSON object text, or NULL */
} shg_recording;

typedef struct {
    int max_frames;   /* default SHG_DEFAULT_MAX_FRAMES */
    int max_segments; /* default SHG_DEFAULT_MAX_SEGMENTS */
} shg_rec_limits;

/* Physical ranges every recording must respect: a joint angle within one
 * turn either way (degrees), a frame rate a capture device can have. */
#define SHG_ANGLE_ABS_MAX 360.0
#define SHG_FPS_MIN 1.0
#define SHG_FPS_MAX 1000.0

#define SHG_DEFAULT_MAX_FRAMES 1000000
#define SHG_DEFAULT_MAX_SEGMENTS 100000

/* How many frames n frames at src_fps become at fps: the source's span
 * (n - 1 frame times) in output frame times, plus the first frame.  The
 * one count for shg_recording_resample, the BVH importer and their limits. */
long shg_resample_count(int n, double src_fps, double fps);

/* r's frames at another rate, each channel interpolated linearly between
 * the two nearest frames (the frame itself where the times coincide); no
 * segments.  SHG_EINVAL for a bad rate, SHG_ELIMIT past
 * SHG_DEFAULT_MAX_FRAMES. */
shg_status shg_recording_resample(const shg_recording *r, double fps, shg_recording **out);

/* Allocate a recording of nframes zeroed frames and nseg zeroed segments. */
shg_status shg_recording_new(int nframes, int nseg, double fps, shg_recording **out);
/* Free a recording (NULL ok). */
void shg_recording_free(shg_recording *r);

/* Is s a valid label (1..31 of [A-Za-z0-9_])? */
int shg_label_valid(const char *s);

/* Check the invariants of an in-memory recording: fps in [SHG_FPS_MIN,
 * SHG_FPS_MAX], every angle finite and within +-SHG_ANGLE_ABS_MAX
 * degrees, segments contiguous and covering [0, nframes) when nseg > 0. */
shg_status shg_recording_check(const shg_recording *r, shg_err *err);

/* Parse and validate a recording from JSON text (len bytes, need not be
 * NUL-terminated).  limits may be NULL for the defaults.  On success *out
 * is a new recording owned by the caller. */
shg_status shg_recording_parse(const char *text, size_t len, const shg_rec_limits *limits,
                               shg_recording **out, shg_err *err);

/* Read and parse a recording file; errors are prefixed with the path. */
shg_status shg_recording_load(const char *path, const shg_rec_limits *limits,
                              shg_recording **out, shg_err *err);

/* Append the JSON form (deterministic bytes for equal input; angles with
 * `decimals` digits after the point) to b. */
shg_status shg_recording_to_json(const shg_recording *r, int decimals, shg_dbuf *b);

/* Write the JSON form to path atomically. */
shg_status shg_recording_save(const shg_recording *r, const char *path, int decimals,
                              shg_err *err);

/* Append a CSV form (header row of the 45 channel names, one row per frame). */
shg_status shg_recording_to_csv(const shg_recording *r, int decimals, shg_dbuf *b);
/* The same for any nframes x 45 angle array. */
shg_status shg_csv_write(const double *frames, int nframes, int decimals, shg_dbuf *b);

/* Read a whitespace-separated text matrix of 45 numbers per line (e.g. the
 * ManipNet clips).  Lines starting with '#' and blank lines are skipped. */
shg_status shg_recording_load_matrix(const char *path, double fps, shg_recording **out,
                                     shg_err *err);
/* The same from len bytes of text (errors carry err->line). */
shg_status shg_recording_parse_matrix(const char *text, size_t len, double fps,
                                      shg_recording **out, shg_err *err);

/* A corpus: every "*.json" recording in a directory, in name order. */
typedef struct {
    int n;
    shg_recording **rec;
    char **name; /* file names (without directory) */
} shg_corpus;

shg_status shg_corpus_load(const char *dir, const shg_rec_limits *limits, shg_corpus **out,
                           shg_err *err);
void shg_corpus_free(shg_corpus *c);

#endif
