/*
 * options.h - the synthesis options, one table: each knob's JSON field in
 * POST /v1/synthesize, its flag of `shigusa synth`, its type, its bounds,
 * what an error says it accepts, and its help.  The request parser
 * (request.c) and the command line (daemon/cli/synth.c) both check and
 * store a value through it, so a bound is written once.
 *
 * Setting a value: shg_synth_option_number / _bool / _text check it
 * against the row and store it in a shg_synth_request (request.h); they
 * return 1, or 0 for a value outside the row's range (nothing stored).
 * The caller words the error from shg_synth_option_what: the parser as
 * "FIELD must be WHAT", the command line as "--FLAG needs WHAT".
 */
#ifndef SHG_OPTIONS_H
#define SHG_OPTIONS_H

#include <stddef.h>

typedef enum {
    SHG_OPT_NUMBER,  /* a number in [lo, hi] */
    SHG_OPT_INTEGER, /* an integer in [lo, hi] */
    SHG_OPT_BOOL,    /* true or false (a flag on the command line) */
    SHG_OPT_CHOICE,  /* one of the names in what */
    SHG_OPT_ANGLES,  /* 45 numbers in channel order */
    SHG_OPT_LABELS,  /* label text ("g 1 c:0.8 p") */
    SHG_OPT_SHAPES,  /* named hand shapes (shape_json.h; a table file on the command line) */
    SHG_OPT_SKELETON, /* a glTF JSON object (a .gltf, .glb or .vrm file on the command line) */
} shg_opt_type;

typedef enum {
    SHG_SO_LABELS,
    SHG_SO_SPEED,
    SHG_SO_GV,
    SHG_SO_GV_WEIGHT,
    SHG_SO_FORMAT,
    SHG_SO_PRECISION,
    SHG_SO_VARIATION,
    SHG_SO_SEED,
    SHG_SO_START_POSE,
    SHG_SO_START_VELOCITY,
    SHG_SO_HOLD_EDGES,
    SHG_SO_RIG,
    SHG_SO_HAND,
    SHG_SO_UNITS,
    SHG_SO_LEFT_LABELS,
    SHG_SO_LEFT_START_POSE,
    SHG_SO_LEFT_START_VELOCITY,
    SHG_SO_SHAPES,
    SHG_SO_STRICT,
    SHG_SO_GAPS,
    SHG_SO_BONE_PREFIX,
    SHG_SO_SKELETON,
    SHG_SO_MODE,              /* the command line only: the baselines */
    SHG_SO_MAX_FRAMES,        /* the command line only (the daemon's is max_frames) */
    SHG_SO_ALLOW_PENETRATION, /* the command line only */
    SHG_SO_COUNT
} shg_synth_opt_id;

typedef struct {
    shg_synth_opt_id id;
    const char *field; /* JSON field; NULL: the command line only */
    const char *flag;  /* long option of shigusa synth; NULL: the API only */
    char short_flag;   /* its one-letter form, or 0 */
    const char *arg;   /* the argument's name in --help, NULL for a flag */
    shg_opt_type type;
    double lo, hi;     /* NUMBER, INTEGER, ANGLES: the bounds; BOOL: lo is the
                        * value the command line's flag stores */
    const char *what;  /* what is accepted (NULL: "a number in [lo, hi]") */
    const char *help;  /* --help's text; lines after the first continue it */
} shg_synth_option;

/* The table, in the order of the JSON fields (then the command line's
 * own); n receives its length. */
const shg_synth_option *shg_synth_options(int *n);
const shg_synth_option *shg_synth_option_get(shg_synth_opt_id id);
/* The row of a JSON field, or NULL. */
const shg_synth_option *shg_synth_option_field(const char *field);

/* What o accepts, as errors say it ("a number in [0.1, 10]"). */
const char *shg_synth_option_what(const shg_synth_option *o, char *buf, size_t cap);

struct shg_synth_request_s;
typedef struct shg_synth_request_s shg_synth_request;

/* Check v against o (NUMBER: in range; INTEGER: also integral) and store. */
int shg_synth_option_number(const shg_synth_option *o, double v, shg_synth_request *r);
int shg_synth_option_bool(const shg_synth_option *o, int v, shg_synth_request *r);
/* CHOICE: one of its names (format, hand, units, mode; rig: a rig name). */
int shg_synth_option_text(const shg_synth_option *o, const char *v, shg_synth_request *r);

/* The names a CHOICE option accepts, NULL-terminated (format, hand,
 * units, gaps, mode), or NULL for an open set checked by a rule (rig: a
 * rig name or file; bone_prefix): what shg_synth_option_text accepts. */
const char *const *shg_synth_option_choices(const shg_synth_option *o);

/* The JSON fields, comma-separated in table order ("labels, speed, ..."),
 * into buf (cut at cap). */
void shg_synth_option_fields(char *buf, size_t cap);

#endif
