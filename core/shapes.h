/*
 * shapes.h - hand shapes described finger by finger (docs/hand-shapes.md).
 *
 * A shape is a state per finger plus the fingers' spread:
 *   thumb   side (extended sideways), along (extended beside the index),
 *           over (across the folded fingers), palm (across the palm),
 *           opposed (in front of the palm, tip towards the fingertips),
 *           pinch (its tip on the index fingertip: OK, pinch)
 *   index, middle, ring, little
 *           ext (extended), bent (bent at the knuckle, straight beyond),
 *           hooked (knuckle straight, PIP and DIP curled), curved (every
 *           joint half bent: round, relaxed), folded (into the fist)
 *   spread  spread or together
 * Each state has target angles and a per-instance spread (sd) in one
 * table (shg_state_angles); a shape's pose is its states' angles, the
 * abduction from the spread, or the shape's own abduction angles.
 *
 * The shape table (config/shapes.txt) is lines
 *     NAME THUMB INDEX MIDDLE RING LITTLE SPREAD [Z_INDEX,Z_MIDDLE,Z_RING,Z_LITTLE]
 * ('#' comments and blank lines skipped): the optional last field gives
 * the MCP abduction in degrees instead of the spread's defaults.
 *
 * Contexts for the trees: a shape's code is one letter per finger and one
 * for the spread ("OFFFFT" for the fist), and the full context of a label
 * is "prev-cur+next/L:CODE/C:CODE/R:CODE", so that questions generated from
 * the states (shg_shapes_questions) are plain HTS globs over it: the trees
 * answer for any composition of states, named in the table or not.
 *
 * Tables are immutable once built; thread-safe for readers.
 */
#ifndef SHG_SHAPES_H
#define SHG_SHAPES_H

#include <stddef.h>

#include "dbuf.h"
#include "hand.h"
#include "question.h"
#include "recording.h"
#include "shg_status.h"

#define SHG_SHAPE_SLOTS 6    /* thumb, index, middle, ring, little, spread */
#define SHG_SHAPE_SPREAD 5   /* the spread's slot */
#define SHG_SHAPE_CODE (SHG_SHAPE_SLOTS + 1)
#define SHG_SHAPES_MAX 512
#define SHG_SHAPES_FILE_MAX (1 << 20)

typedef struct {
    char name[SHG_LABEL_MAX];
    char code[SHG_SHAPE_CODE];
    int has_abduction;
    double abduction[4]; /* Z of the index..little MCP, degrees */
} shg_shape;

typedef struct {
    int n;
    shg_shape *v;
} shg_shapes;

/* States of slot (0..4 fingers, SHG_SHAPE_SPREAD the spread). */
int shg_state_count(int slot);
const char *shg_state_name(int slot, int state);
char shg_state_code(int slot, int state);
/* State index of a name or a code letter in slot, -1 when there is none. */
int shg_state_find(int slot, const char *name);
int shg_state_of_code(int slot, char code);
/* The states of slot as "a, b, c" (for messages), in buf. */
void shg_state_list(int slot, char *buf, size_t cap);
/* Name of slot: "thumb" .. "little", "spread". */
const char *shg_slot_name(int slot);

/* The state table: finger slot, state -> 9 angles (the finger's 3 joints x
 * Z, X, Y; the MCP's Z is the abduction, set from the spread) and the sd
 * of a per-instance flexion offset.  NULL for a bad slot or state. */
const double *shg_state_angles(int slot, int state, double *sd);

/* The base pose (45 angles) of a shape. */
void shg_shape_pose(const shg_shape *s, double pose[SHG_NCHAN]);

/* The built-in table: config/shapes.txt as it was built (a new copy). */
shg_status shg_shapes_builtin(shg_shapes **out, shg_err *err);

/* Parse / load a table; errors give the line and what to write.  *out is
 * new.  Names are unique; codes need not be (aliases). */
shg_status shg_shapes_parse(const char *text, size_t len, shg_shapes **out, shg_err *err);
shg_status shg_shapes_load(const char *path, shg_shapes **out, shg_err *err);
void shg_shapes_free(shg_shapes *t);
/* A copy (NULL t: an empty table). */
shg_status shg_shapes_copy(const shg_shapes *t, shg_shapes **out);
/* Write in the table syntax (parseable by shg_shapes_parse). */
shg_status shg_shapes_write(const shg_shapes *t, shg_dbuf *b);
/* The shape named name, or NULL. */
const shg_shape *shg_shapes_find(const shg_shapes *t, const char *name);
/* Add (or replace) a shape; SHG_ELIMIT past SHG_SHAPES_MAX. */
shg_status shg_shapes_put(shg_shapes *t, const shg_shape *s);

/* Build a shape from state names (abduction NULL: the spread's defaults);
 * errors name the slot and list its states. */
shg_status shg_shape_make(const char *name, const char *const states[SHG_SHAPE_SLOTS],
                          const double *abduction, shg_shape *out, shg_err *err);

/* The full context of cur between prev and next (NULL at an edge: cur
 * itself), from their codes. */
void shg_shape_context(const shg_shape *prev, const shg_shape *cur, const shg_shape *next,
                       char out[SHG_CONTEXT_MAX]);

/* The generated question set of a finger stream (0..4) or, for
 * SHG_NFINGERS, the durations.  *out is new. */
shg_status shg_shapes_questions(int stream, shg_qset **out, shg_err *err);

#endif
