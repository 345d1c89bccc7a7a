/*
 * request.h - HTTP request bodies to validated jobs, and problems to
 * application/problem+json (RFC 9457).  No libmicrohttpd here: the
 * functions take bytes and header values and are unit-tested and fuzzed on
 * their own (tests/test_proto.c, tests/fuzz_proto.c).
 *
 * POST /v1/synthesize body (JSON object, UTF-8, no duplicate keys; the
 * fields, their bounds and their errors' wording are options.h's table):
 *   labels     required: "g 1 c:0.8 p@2.4", or an array of "g" strings and
 *              {"label": "g", "duration": 0.8} objects (seconds), which may
 *              also carry "start", "end" and "stroke" (seconds from the
 *              first frame, at most SHG_REQUEST_MAX_TIME; timeline.h)
 *   gaps       "rest" (default) | "hold": what fills a gap between timed
 *              labels
 *   speed      number in [0.1, 10], default 1
 *   gv         boolean, default false
 *   gv_weight  number in [0, 10], default 1
 *   format     "json" | "csv" | "bvh" | "f32" | "pdf" | "recording" | "lab" |
 *              "glb";
 *              else the Accept header decides; JSON by default
 *   precision  integer 0..9 (text formats)
 *   variation  number in [0, 2], default 0 (the mean trajectory; 1: the
 *              model's own spread); seed  integer 0..2^53-1, default 0
 *   start_pose      45 angles (degrees, within the joint limits): the frame
 *                   played last; the answer continues from it
 *   start_velocity  45 angular velocities (deg/s, needs start_pose)
 *   hold_edges boolean, default true: start and end at rest in the pose
 *   rig        "shigusa" (default) | "vrm" | "vrm0" | "mixamo" | "unity" | "webxr":
 *              bone names and rest axes of BVH, GLB and quat output
 *   hand       "right" (default) | "left" (mirrored) | "both" (formats glb,
 *              json, csv, f32, quat, quat-f32: labels for the right hand,
 *              left_labels for the left)
 *   left_labels  as labels, with hand "both"
 *   left_start_pose, left_start_velocity  with hand "both": the left
 *              hand's own angles (as answers give them) and velocities
 *   units      BVH offsets: "m" (default) | "cm" | "mm"
 * Every problem has a stable type slug (urn:shigusa:problem:SLUG), a title,
 * the HTTP status and a detail a person can act on; a field at fault is
 * named by JSON pointer.  Client bytes are never echoed unless they are
 * printable ASCII.  Thread-safe.
 */
#ifndef SHG_REQUEST_H
#define SHG_REQUEST_H

#include <stddef.h>

#include "dbuf.h"
#include "model.h"
#include "output.h"
#include "synth.h"

/* the latest time a label may carry, seconds */
#define SHG_REQUEST_MAX_TIME 86400

typedef struct {
    int status;        /* HTTP status */
    const char *type;  /* slug: invalid-json, unknown-label, ... */
    const char *title; /* short, fixed per type */
    char detail[512];
    char pointer[128]; /* JSON pointer of the field at fault, or "" */
    /* extension members (RFC 9457 3.2) as JSON text shigusa wrote, never
     * client bytes: "\"cost\":123,\"limit\":100", or "" */
    char ext[192];
} shg_problem;

typedef struct {
    int max_labels;
    double max_label_seconds;
    int max_frames;
    int default_precision;
} shg_request_limits;

typedef struct shg_synth_request_s {
    shg_synth_label *labels;
    int n;
    shg_synth_opts opts;
    shg_format format;
    int precision;
    char rig[32];        /* "" or a rig name ([a-z0-9_-]); resolved by the daemon */
    char bone_prefix[SHG_RIG_PREFIX_MAX]; /* "" or put before every bone name */
    char *skeleton;      /* the target skeleton's glTF JSON text, or NULL (avatar.h) */
    int both;            /* hand "both": left_labels are the left hand's */
    shg_synth_label *left;
    int nleft;
    /* the left hand's start pose and velocity (left_start_pose, ..._velocity),
     * as the right hand's angles (unmirrored): its synthesis options */
    int left_pose, left_velocity;
    double left_start_pose[SHG_NCHAN], left_start_velocity[SHG_NCHAN];
    shg_output_opts out; /* hand and BVH unit (out.rig is set by the daemon) */
    shg_shapes *shapes;  /* the request's own shapes (opts.shapes points here), or NULL */
    int strict;          /* refuse finger states the model never trained on */
    char *warnings;      /* JSON array of messages, or NULL (shape_json.h) */
} shg_synth_request;

/* The left hand's synthesis options of a request with hand "both": base
 * (the right hand's: r's own, or as a caller changed them) with the left
 * hand's start pose (or none). */
void shg_request_left_opts(const shg_synth_request *r, const shg_synth_opts *base,
                           shg_synth_opts *o);
/* Can format f carry both hands (hand "both")? */
int shg_format_both(shg_format f);

/* Fill p (all fields) and return status. */
int shg_problem_set(shg_problem *p, int status, const char *type, const char *title,
                    const char *pointer, const char *fmt, ...) __attribute__((format(printf, 6, 7)));

/* Add the extension members of fmt (JSON text: "\"cost\":%.0f") to p. */
void shg_problem_ext(shg_problem *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* The media types of the Accept header, in order: the first shigusa can
 * produce goes to *f.  NULL or empty accepts JSON.  Returns 0 when none
 * is acceptable. */
int shg_accept_format(const char *accept, shg_format *f);

/* Is the Content-Type JSON (application/json, parameters allowed)? */
int shg_content_type_json(const char *content_type);

/* Parse and validate a synthesis request.  m (may be NULL) checks the
 * labels against the model's (and the request's own shapes), and fills
 * out->warnings with finger states its training never showed (refused with
 * 422 "unseen-state" when strict).  Returns 0 and fills out (its contents freed
 * by shg_synth_request_clear), or an HTTP status with p filled. */
int shg_request_parse_synth(const char *body, size_t len, const char *content_type,
                            const char *accept, const shg_request_limits *lim,
                            const shg_model *m, shg_synth_request *out, shg_problem *p);
void shg_synth_request_clear(shg_synth_request *r);
/* The checks on labels that need the model (known labels, shapes, unseen
 * states), for requests built elsewhere (the command line): 0 or a status
 * with p filled. */
int shg_request_check_model(shg_synth_request *r, const shg_model *m, int labels_array,
                            shg_problem *p);

/* What the request costs before it runs, in frame-equivalents
 * (shg_synth_cost for each hand, and a tenth more per frame for glb's
 * skinning); *frames (may be NULL) receives the frames of both hands. */
double shg_request_cost(const shg_synth_request *r, const shg_model *m, long *frames);

/* GET /v1/synthesize?labels=g+1+c&speed=2&gv=true&format=f32&precision=3:
 * the query arguments (URL-decoded, NULL when absent) as the equivalent
 * JSON body, validated by shg_request_parse_synth like a POST. */
int shg_request_parse_query(const char *labels, const char *speed, const char *gv,
                            const char *format, const char *precision, const char *accept,
                            const shg_request_limits *lim, const shg_model *m,
                            shg_synth_request *out, shg_problem *p);

/* POST /v1/train: {"recordings": [ids], "questions": "default" | NAME,
 * "mdl": number, "keep_penetration": bool}, all optional.  The ids are de-duplicated (each kept once,
 * in first-seen order; index[] is where each stood in the array, for error
 * pointers); their existence is the caller's to check.  Its contents are
 * freed by shg_train_request_clear. */
#define SHG_REQ_ID_MAX 32
#define SHG_TRAIN_IDS_MAX 100000
typedef struct {
    char (*ids)[SHG_REQ_ID_MAX];
    int *index;
    int nids; /* 0: the whole corpus */
    char questions[64];
    double mdl;
    int keep_penetration; /* train on penetrating frames as they are (no cleaning) */
} shg_train_request;
int shg_request_parse_train(const char *body, size_t len, shg_train_request *out, shg_problem *p);
void shg_train_request_clear(shg_train_request *r);

/* The problem as application/problem+json bytes. */
shg_status shg_problem_write(const shg_problem *p, shg_dbuf *out);

#endif
