/*
 * shape_json.h - the JSON forms of hand shapes (docs/hand-shapes.md):
 *
 *   a shape     {"fingers": {"thumb": S, "index": S, "middle": S, "ring": S,
 *                "little": S}, "spread": S, "abduction": [4 numbers]}
 *               ("abduction" optional: the MCP Z of index..little, degrees)
 *   a request's "shapes": {"NAME": shape, ...}
 *   GET /v1/shapes: {"shapes": [{"name": N, "fingers": {...}, "spread": S,
 *               "seen": {"thumb": bool, ..., "spread": bool}, "trained":
 *               bool}, ...], "states": {"thumb": [names], ...},
 *               "model": VERSION, "protocol": [names]}
 */
#ifndef SHG_SHAPE_JSON_H
#define SHG_SHAPE_JSON_H

#include <jansson.h>

#include "dbuf.h"
#include "model.h"
#include "request.h"
#include "shapes.h"

#define SHG_REQ_SHAPES_MAX 64 /* shapes one request may define */

/* Parse a request's "shapes" object into a new table (*out); 0, or an HTTP
 * status with p filled (its pointer under /shapes). */
int shg_shapes_from_json(const json_t *v, shg_shapes **out, shg_problem *p);

/* GET /v1/shapes for model m: its table (or, for a model of hand-written
 * question sets, the built-in one, every state unseen), each shape's
 * states and whether the model's training saw each. */
shg_status shg_shapes_list_json(const shg_model *m, shg_dbuf *b);

/* The states of labels[0..n) that m's training never showed, as a JSON
 * array of messages ("labels[2] '4': the thumb's state 'palm' was never
 * trained ...") in *warnings (new, NULL when there are none); returns how
 * many.  extra: the request's own shapes (may be NULL). */
int shg_shapes_unseen(const shg_model *m, const shg_shapes *extra, const shg_synth_label *labels,
                      int n, const char *field, char **warnings);

#endif
