/* request.c - synthesis and training requests from JSON (request.h). */
#include "request.h"

#include "hand.h"
#include "options.h"
#include "shape_json.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* Copy at most n bytes of s, printable ASCII only (others become '?'). */
static void safe_copy(char *dst, size_t cap, const char *s, size_t n)
{
    size_t k = 0;
    for (size_t i = 0; i < n && s[i] && k + 1 < cap; i++)
        dst[k++] = ((unsigned char)s[i] >= 0x20 && (unsigned char)s[i] < 0x7f) ? s[i] : '?';
    dst[k] = '\0';
}

int shg_content_type_json(const char *ct)
{
    if (!ct)
        return 0;
    while (*ct == ' ')
        ct++;
    size_t n = strcspn(ct, "; ");
    return n == 16 && !strncasecmp(ct, "application/json", 16);
}

int shg_accept_format(const char *accept, shg_format *f)
{
    if (!accept || !*accept) {
        *f = SHG_FMT_JSON;
        return 1;
    }
    static const struct {
        const char *mime;
        shg_format f;
    } map[] = {{"application/json", SHG_FMT_JSON},  {"*/*", SHG_FMT_JSON},
               {"application/*", SHG_FMT_JSON},     {"text/csv", SHG_FMT_CSV},
               {"application/x-bvh", SHG_FMT_BVH},  {"text/x-bvh", SHG_FMT_BVH},
               {"application/octet-stream", SHG_FMT_F32}, {"text/*", SHG_FMT_CSV},
               {"model/gltf-binary", SHG_FMT_GLB},  {"application/x-ndjson", SHG_FMT_NDJSON},
               {"text/event-stream", SHG_FMT_SSE},
               {"application/vnd.shigusa.f32-stream", SHG_FMT_F32_STREAM}};
    const char *p = accept;
    while (*p) {
        while (*p == ' ' || *p == ',')
            p++;
        size_t n = strcspn(p, ",;");
        size_t m = n;
        while (m > 0 && p[m - 1] == ' ')
            m--;
        /* a media range with q=0 is refused: skip it */
        const char *params = p + n;
        int q0 = 0;
        if (*params == ';') {
            size_t pl = strcspn(params, ",");
            const char *qp = params;
            while ((qp = strstr(qp, "q=")) && qp < params + pl) {
                q0 = strtod(qp + 2, NULL) == 0.0;
                qp += 2;
            }
            n += pl;
        }
        for (size_t i = 0; !q0 && i < sizeof map / sizeof map[0]; i++)
            if (strlen(map[i].mime) == m && !strncasecmp(p, map[i].mime, m)) {
                *f = map[i].f;
                return 1;
            }
        p += n;
    }
    return 0;
}

double shg_request_cost(const shg_synth_request *r, const shg_model *m, long *frames)
{
    long fr = 0, fl = 0;
    double skin = r->format == SHG_FMT_GLB ? 0.1 : 0.0;
    double cost = shg_synth_cost(m, r->labels, r->n, &r->opts, &fr);
    cost += skin * (double)fr;
    if (r->both) {
        cost += shg_synth_cost(m, r->left, r->nleft, &r->opts, &fl);
        cost += skin * (double)fl;
    }
    if (frames)
        *frames = fr + fl;
    return cost;
}

int shg_request_check_model(shg_synth_request *r, const shg_model *m, int labels_array,
                            shg_problem *p)
{
    if (r->shapes && !shg_model_shapes(m))
        return shg_problem_set(p, 422, "invalid-shape", "A shape cannot be read", "/shapes",
                               "model %s was trained with hand-written question sets over label "
                               "names: it generates its own labels only (%.200s), not shapes "
                               "described by finger states; train it with the shape table "
                               "(docs/hand-shapes.md)",
                               shg_model_version(m), shg_model_labels_text(m));
    r->opts.shapes = r->shapes;
    for (int side = 0; side < 2; side++) {
        const shg_synth_label *l = side ? r->left : r->labels;
        int n = side ? r->nleft : r->n;
        for (int i = 0; i < n; i++) {
            if (shg_model_label_known(m, l[i].label) ||
                (shg_model_shapes(m) && shg_shapes_find(r->shapes, l[i].label)))
                continue;
            char ptr[48];
            snprintf(ptr, sizeof ptr, side ? "/left_labels" : labels_array ? "/labels/%d" : "/labels",
                     i);
            return shg_problem_set(p, 422, "unknown-label", "Unknown label", ptr,
                                   "%s[%d] '%s' is not known to the model%s; known labels: "
                                   "%s",
                                   side ? "left_labels" : "labels", i, l[i].label,
                                   shg_model_shapes(m) ? " (nor a shape of the request's \"shapes\")"
                                                       : "",
                                   shg_model_labels_text(m));
        }
    }
    char *w[2] = {NULL, NULL};
    int nw = shg_shapes_unseen(m, r->shapes, r->labels, r->n, "labels", &w[0]) +
             shg_shapes_unseen(m, r->shapes, r->left, r->nleft, "left_labels", &w[1]);
    if (nw && r->strict) {
        char d[400];
        snprintf(d, sizeof d, "%s", w[0] ? w[0] : w[1]);
        free(w[0]);
        free(w[1]);
        return shg_problem_set(p, 422, "unseen-state", "A finger state the model never trained on",
                               r->labels && w[0] ? "/labels" : "/left_labels",
                               "with strict, every finger state must have been in the model's "
                               "training (GET /v1/shapes says which were): %.300s",
                               d);
    }
    if (w[0] && w[1]) { /* one array: join them */
        size_t a = strlen(w[0]), b = strlen(w[1]);
        char *j = realloc(w[0], a + b + 1);
        if (j) {
            j[a - 1] = ',';
            memcpy(j + a, w[1] + 1, b);
            w[0] = j;
        }
        free(w[1]);
        w[1] = NULL;
    }
    free(r->warnings);
    r->warnings = w[0] ? w[0] : w[1];
    return 0;
}

void shg_synth_request_clear(shg_synth_request *r)
{
    if (!r)
        return;
    free(r->labels);
    free(r->left);
    shg_shapes_free(r->shapes);
    free(r->warnings);
    free(r->skeleton);
    r->skeleton = NULL;
    r->shapes = NULL;
    r->warnings = NULL;
    r->opts.shapes = NULL;
    r->labels = r->left = NULL;
    r->n = r->nleft = 0;
}

static int bad_type(shg_problem *p, const char *ptr, const char *what)
{
    return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value", ptr,
                           "%s must be %s", ptr + 1, what);
}

/* Field `id` of options.h's table, optional: stored in out when present
 * and valid (a number, an integer, a boolean or one of its names, as the
 * row says); 0, or the problem's status with p filled in. */
static int option_field(const json_t *doc, shg_synth_opt_id id, shg_synth_request *out,
                        shg_problem *p)
{
    const shg_synth_option *o = shg_synth_option_get(id);
    const json_t *v = json_object_get(doc, o->field);
    if (!v)
        return 0;
    int ok;
    switch (o->type) {
    case SHG_OPT_NUMBER:
        ok = shg_synth_option_number(o, json_is_number(v) ? json_number_value(v) : NAN, out);
        break;
    case SHG_OPT_INTEGER:
        ok = json_is_integer(v) && shg_synth_option_number(o, (double)json_integer_value(v), out);
        break;
    case SHG_OPT_BOOL:
        ok = json_is_boolean(v) && shg_synth_option_bool(o, json_is_true(v), out);
        break;
    default:
        ok = shg_synth_option_text(o, json_is_string(v) ? json_string_value(v) : "", out);
        break;
    }
    if (ok)
        return 0;
    char ptr[32], what[64];
    snprintf(ptr, sizeof ptr, "/%s", o->field);
    return bad_type(p, ptr, shg_synth_option_what(o, what, sizeof what));
}

/* "skeleton": a glTF JSON object, kept as text for the worker (the rig it
 * applies to is read there); only for the outputs with bone rotations */
static int skeleton_field(const json_t *v, shg_synth_request *out, shg_problem *p)
{
    if (!json_is_object(v))
        return bad_type(p, "/skeleton", shg_synth_option_get(SHG_SO_SKELETON)->what);
    if (!shg_format_rotations(out->format))
        return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                               "/skeleton",
                               "skeleton is for formats glb, vrma, quat and quat-f32 (the outputs "
                               "with bone rotations; BVH has no rest rotations)");
    out->skeleton = json_dumps(v, JSON_COMPACT);
    if (!out->skeleton)
        return shg_problem_set(p, 503, "overloaded", "The server is out of memory", "",
                               "out of memory; retry later");
    return 0;
}

static int parse_labels(const json_t *v, const shg_request_limits *lim, shg_synth_request *out,
                        shg_problem *p)
{
    if (json_is_string(v)) {
        shg_err e;
        shg_err_clear(&e);
        shg_status st = shg_labels_parse(json_string_value(v), lim->max_labels, &out->labels,
                                         &out->n, &e);
        if (st == SHG_ELIMIT)
            return shg_problem_set(p, 413, "too-many-labels", "Too many labels", "/labels",
                                   "more than %d labels in one request (the server's max_labels)",
                                   lim->max_labels);
        if (st == SHG_ENOMEM) /* the server's trouble, not the request's: retry */
            return shg_problem_set(p, 503, "overloaded", "The server is out of memory", "",
                                   "out of memory; retry later");
        if (st) {
            char d[400];
            safe_copy(d, sizeof d, e.msg, sizeof e.msg);
            return shg_problem_set(p, 422, "invalid-labels", "The labels cannot be read",
                                   "/labels", "%s", d);
        }
        for (int i = 0; i < out->n; i++)
            if (out->labels[i].seconds > lim->max_label_seconds)
                return shg_problem_set(p, 422, "invalid-duration", "A duration is out of range",
                                       "/labels", "labels[%d] '%s' lasts %g s, longer than the limit of %g s",
                                       i, out->labels[i].label, out->labels[i].seconds,
                                       lim->max_label_seconds);
        return 0;
    }
    if (!json_is_array(v))
        return bad_type(p, "/labels",
                        "a string (\"g 1 c 3 4 p\") or an array of labels or {label, duration} "
                        "objects");
    size_t n = json_array_size(v);
    if (n == 0)
        return shg_problem_set(p, 422, "invalid-labels", "The labels cannot be read", "/labels",
                               "labels is empty; give at least one label, e.g. [\"g\", \"p\"]");
    if (n > (size_t)lim->max_labels)
        return shg_problem_set(p, 413, "too-many-labels", "Too many labels", "/labels",
                               "%zu labels is more than the limit of %d (the server's max_labels)",
                               n, lim->max_labels);
    out->labels = calloc(n, sizeof *out->labels);
    if (!out->labels)
        return shg_problem_set(p, 503, "overloaded", "The server is out of memory", "",
                               "out of memory; retry later");
    out->n = (int)n;
    for (size_t i = 0; i < n; i++) {
        const json_t *it = json_array_get(v, i);
        char ptr[64];
        const json_t *lab = it;
        double dur = 0;
        snprintf(ptr, sizeof ptr, "/labels/%zu", i);
        if (json_is_object(it)) {
            const char *k;
            json_t *x;
            json_object_foreach((json_t *)it, k, x)
            {
                if (strcmp(k, "label") && strcmp(k, "duration") && strcmp(k, "start") &&
                    strcmp(k, "end") && strcmp(k, "stroke")) {
                    char kk[48];
                    safe_copy(kk, sizeof kk, k, 40);
                    snprintf(ptr + strlen(ptr), sizeof ptr - strlen(ptr), "/%s", kk);
                    return shg_problem_set(p, 422, "unknown-field", "Unknown field", ptr,
                                           "unknown field '%s' in labels[%zu] (allowed: label, "
                                           "duration, start, end, stroke)",
                                           kk, i);
                }
            }
            /* times (seconds from the first frame, timeline.h) */
            static const char *const tname[] = {"start", "end", "stroke"};
            static const unsigned tbit[] = {SHG_TIME_START, SHG_TIME_END, SHG_TIME_STROKE};
            double tv[3] = {0, 0, 0};
            for (int j = 0; j < 3; j++) {
                const json_t *tj = json_object_get(it, tname[j]);
                if (!tj)
                    continue;
                if (!json_is_number(tj) || !(json_number_value(tj) >= 0) ||
                    json_number_value(tj) > SHG_REQUEST_MAX_TIME) {
                    snprintf(ptr + strlen(ptr), sizeof ptr - strlen(ptr), "/%s", tname[j]);
                    return shg_problem_set(p, 422, "invalid-time", "A time is out of range", ptr,
                                           "%s must be a number of seconds from the first frame "
                                           "in [0, %d]",
                                           tname[j], SHG_REQUEST_MAX_TIME);
                }
                tv[j] = json_number_value(tj);
                out->labels[i].times |= tbit[j];
            }
            out->labels[i].start = tv[0];
            out->labels[i].end = tv[1];
            out->labels[i].stroke = tv[2];
            if (json_object_get(it, "end") && json_object_get(it, "duration")) {
                snprintf(ptr + strlen(ptr), sizeof ptr - strlen(ptr), "/end");
                return shg_problem_set(p, 422, "invalid-time", "A time is out of range", ptr,
                                       "labels[%zu] has both an end and a duration; give one of "
                                       "them",
                                       i);
            }
            lab = json_object_get(it, "label");
            const json_t *d = json_object_get(it, "duration");
            if (d) {
                if (!json_is_number(d) || !(json_number_value(d) > 0) ||
                    json_number_value(d) > lim->max_label_seconds) {
                    snprintf(ptr + strlen(ptr), sizeof ptr - strlen(ptr), "/duration");
                    return shg_problem_set(p, 422, "invalid-duration",
                                           "A duration is out of range", ptr,
                                           "duration must be a number of seconds in (0, %g]",
                                           lim->max_label_seconds);
                }
                dur = json_number_value(d);
            }
            if (!lab) {
                snprintf(ptr + strlen(ptr), sizeof ptr - strlen(ptr), "/label");
                return shg_problem_set(p, 422, "invalid-labels", "The labels cannot be read",
                                       ptr, "label %zu has no 'label' field", i);
            }
            snprintf(ptr + strlen(ptr), sizeof ptr - strlen(ptr), "/label");
        }
        if (!json_is_string(lab))
            return bad_type(p, ptr, "a label string");
        const char *s = json_string_value(lab);
        if (!shg_label_valid(s)) {
            char shown[48];
            safe_copy(shown, sizeof shown, s, 40);
            return shg_problem_set(p, 422, "invalid-labels", "The labels cannot be read", ptr,
                                   "label '%s' is not 1..31 characters of [A-Za-z0-9_]", shown);
        }
        snprintf(out->labels[i].label, SHG_LABEL_MAX, "%s", s);
        out->labels[i].seconds = dur;
    }
    return 0;
}

int shg_format_both(shg_format f)
{
    return f == SHG_FMT_GLB || f == SHG_FMT_JSON || f == SHG_FMT_CSV || f == SHG_FMT_F32 ||
           f == SHG_FMT_QUAT || f == SHG_FMT_QUAT_F32 || f == SHG_FMT_VRMA;
}

void shg_request_left_opts(const shg_synth_request *r, const shg_synth_opts *base,
                           shg_synth_opts *o)
{
    *o = *base;
    o->has_start_pose = r->left_pose;
    o->has_start_velocity = r->left_velocity;
    memcpy(o->start_pose, r->left_start_pose, sizeof o->start_pose);
    memcpy(o->start_velocity, r->left_start_velocity, sizeof o->start_velocity);
}

static int angles_field(const json_t *doc, const char *name, int pose, double *out, int *have,
                        shg_problem *p);

/* left_start_pose / left_start_velocity: the left hand's own angles (the
 * mirror of the right hand's: z and y turn), kept as the right hand's
 * angles its synthesis starts from; the pose within the limits there. */
static int left_pose_fields(const json_t *doc, shg_synth_request *r, shg_problem *p)
{
    int rc = angles_field(doc, "left_start_pose", 0, r->left_start_pose, &r->left_pose, p);
    if (!rc)
        rc = angles_field(doc, "left_start_velocity", 0, r->left_start_velocity,
                          &r->left_velocity, p);
    if (rc)
        return rc;
    if (r->left_velocity && !r->left_pose)
        return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                               "/left_start_velocity",
                               "left_start_velocity needs left_start_pose (the pose it is the "
                               "velocity of)");
    for (int c = 0; c < SHG_NCHAN; c++) {
        double sign = c % 3 == 1 ? 1.0 : -1.0, lo, hi;
        r->left_start_pose[c] *= sign;
        r->left_start_velocity[c] *= sign;
        shg_channel_limits(c, &lo, &hi);
        if (r->left_pose && !(r->left_start_pose[c] >= lo && r->left_start_pose[c] <= hi)) {
            char ptr[48];
            snprintf(ptr, sizeof ptr, "/left_start_pose/%d", c);
            return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                                   ptr,
                                   "left_start_pose[%d] (%s) is %g degrees, outside the left "
                                   "hand's joint limits [%g, %g]",
                                   c, shg_channel_name(c), sign * r->left_start_pose[c],
                                   sign > 0 ? lo : -hi, sign > 0 ? hi : -lo);
        }
    }
    return 0;
}

/* start_pose / start_velocity: an array of the 45 angles (degrees; a pose
 * within the joint limits of core/hand.c) or velocities (degrees per
 * second, |v| <= SHG_SYNTH_START_VELOCITY_MAX), in channel order. */
static int angles_field(const json_t *doc, const char *name, int pose, double *out, int *have,
                        shg_problem *p)
{
    const json_t *v = json_object_get(doc, name);
    char ptr[64];
    snprintf(ptr, sizeof ptr, "/%s", name);
    if (!v)
        return 0;
    if (!json_is_array(v) || json_array_size(v) != SHG_NCHAN)
        return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value", ptr,
                               "%s must be an array of the 45 joint angles in channel order "
                               "(GET /v1/model lists them), e.g. the last frame played",
                               name);
    for (int c = 0; c < SHG_NCHAN; c++) {
        const json_t *x = json_array_get(v, (size_t)c);
        snprintf(ptr, sizeof ptr, "/%s/%d", name, c);
        if (!json_is_number(x))
            return bad_type(p, ptr, "a number");
        double d = json_number_value(x), lo, hi;
        shg_channel_limits(c, &lo, &hi);
        if (pose && !(d >= lo && d <= hi))
            return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                                   ptr, "%s[%d] (%s) is %g degrees, outside its joint limits "
                                   "[%g, %g]",
                                   name, c, shg_channel_name(c), d, lo, hi);
        double vmax = shg_synth_option_get(SHG_SO_START_VELOCITY)->hi;
        if (!pose && !(fabs(d) <= vmax))
            return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                                   ptr, "%s[%d] (%s) is %g degrees per second; at most %g",
                                   name, c, shg_channel_name(c), d, vmax);
        out[c] = d;
    }
    *have = 1;
    return 0;
}

int shg_request_parse_synth(const char *body, size_t len, const char *content_type,
                            const char *accept, const shg_request_limits *lim,
                            const shg_model *m, shg_synth_request *out, shg_problem *p)
{
    memset(out, 0, sizeof *out);
    shg_synth_default_opts(&out->opts);
    out->opts.max_frames = lim->max_frames;
    out->precision = lim->default_precision;
    if (!shg_content_type_json(content_type))
        return shg_problem_set(p, 415, "unsupported-media-type", "The body must be JSON", "",
                               "send the request body as JSON with 'Content-Type: "
                               "application/json'");
    int have_accept = shg_accept_format(accept, &out->format);
    json_error_t je;
    json_t *doc = json_loadb(body, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, &je);
    int rc = 0;
    if (!doc) {
        char t[200];
        safe_copy(t, sizeof t, je.text, sizeof je.text);
        return shg_problem_set(p, 400, "invalid-json", "The body is not valid JSON", "",
                               "invalid JSON at line %d, column %d: %s", je.line, je.column, t);
    }
    if (!json_is_object(doc)) {
        rc = shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value", "",
                             "the body must be a JSON object such as {\"labels\": \"g 1 c 3 4 p\"}");
        goto out;
    }
    const char *k;
    json_t *v;
    json_object_foreach(doc, k, v)
    {
        if (!shg_synth_option_field(k)) {
            char kk[48], ptr[64], fields[320];
            safe_copy(kk, sizeof kk, k, 40);
            snprintf(ptr, sizeof ptr, "/%s", kk);
            shg_synth_option_fields(fields, sizeof fields);
            rc = shg_problem_set(p, 422, "unknown-field", "Unknown field", ptr,
                                 "unknown field '%s' (allowed: %s)", kk, fields);
            goto out;
        }
    }
    if (json_object_get(doc, "format")) {
        if ((rc = option_field(doc, SHG_SO_FORMAT, out, p)))
            goto out;
    } else if (!have_accept) {
        rc = shg_problem_set(p, 406, "not-acceptable", "No acceptable format", "",
                             "the Accept header allows no format shigusa produces; accept "
                             "application/json, text/csv, application/x-bvh or "
                             "application/octet-stream, or give \"format\" in the body");
        goto out;
    }
    shg_output_default(&out->out);
    /* in this order, so that of two bad fields the same one is named */
    static const shg_synth_opt_id checked[] = {SHG_SO_SPEED,     SHG_SO_GV,   SHG_SO_GV_WEIGHT,
                                               SHG_SO_VARIATION, SHG_SO_SEED, SHG_SO_RIG,
                                               SHG_SO_HAND,      SHG_SO_UNITS, SHG_SO_HOLD_EDGES,
                                               SHG_SO_STRICT,    SHG_SO_GAPS, SHG_SO_BONE_PREFIX};
    for (size_t i = 0; i < sizeof checked / sizeof checked[0]; i++)
        if ((rc = option_field(doc, checked[i], out, p)))
            goto out;
    if ((rc = angles_field(doc, "start_pose", 1, out->opts.start_pose, &out->opts.has_start_pose,
                           p)) ||
        (rc = angles_field(doc, "start_velocity", 0, out->opts.start_velocity,
                           &out->opts.has_start_velocity, p)))
        goto out;
    if (out->opts.has_start_velocity && !out->opts.has_start_pose) {
        rc = shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                             "/start_velocity",
                             "start_velocity needs start_pose (the pose it is the velocity of)");
        goto out;
    }
    if ((rc = option_field(doc, SHG_SO_PRECISION, out, p)))
        goto out;
    v = json_object_get(doc, "labels");
    if (!v) {
        rc = shg_problem_set(p, 422, "invalid-labels", "The labels cannot be read", "/labels",
                             "missing field 'labels', e.g. {\"labels\": \"g 1 c 3 4 p\"}");
        goto out;
    }
    if ((rc = parse_labels(v, lim, out, p)))
        goto out;
    if (!out->both && (json_object_get(doc, "left_start_pose") ||
                       json_object_get(doc, "left_start_velocity"))) {
        rc = shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                             json_object_get(doc, "left_start_pose") ? "/left_start_pose"
                                                                     : "/left_start_velocity",
                             "left_start_pose and left_start_velocity go with hand \"both\" "
                             "(with one hand, start_pose is its pose)");
        goto out;
    }
    if (out->both || json_object_get(doc, "left_labels")) {
        json_t *lv = json_object_get(doc, "left_labels");
        if (!out->both || !lv) {
            rc = shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                                 lv ? "/left_labels" : "/hand",
                                 "hand \"both\" and left_labels go together: the labels are the "
                                 "right hand's, left_labels the left hand's");
            goto out;
        }
        if (!shg_format_both(out->format)) {
            rc = shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value",
                                 "/hand",
                                 "hand \"both\" is for formats glb, vrma, json, csv, f32, quat "
                                 "and quat-f32 (bvh, recording, pdf, lab and the streams are one "
                                 "hand: ask once a hand)");
            goto out;
        }
        if ((rc = left_pose_fields(doc, out, p)))
            goto out;
        shg_synth_request tmp = {0};
        if ((rc = parse_labels(lv, lim, &tmp, p))) {
            shg_synth_request_clear(&tmp);
            if (!strncmp(p->pointer, "/labels", 7)) { /* name the field it came from */
                char ptr[sizeof p->pointer];
                snprintf(ptr, sizeof ptr, "/left_labels%s", p->pointer + 7);
                snprintf(p->pointer, sizeof p->pointer, "%s", ptr);
            }
            goto out;
        }
        out->left = tmp.labels;
        out->nleft = tmp.n;
    }
    if ((v = json_object_get(doc, "shapes")) && (rc = shg_shapes_from_json(v, &out->shapes, p)))
        goto out;
    out->opts.shapes = out->shapes;
    if ((v = json_object_get(doc, "skeleton")) && (rc = skeleton_field(v, out, p)))
        goto out;
    if (m && (rc = shg_request_check_model(out, m, json_is_array(json_object_get(doc, "labels")),
                                           p)))
        goto out;
    out->opts.keep_pdf = out->format == SHG_FMT_PDF;
out:
    json_decref(doc);
    if (rc)
        shg_synth_request_clear(out);
    return rc;
}

/* A query value as JSON: a number or boolean when it reads as one (so that
 * the body's type checks apply), else a string. */
static json_t *query_value(const char *v, int boolean)
{
    if (boolean && (!strcmp(v, "true") || !strcmp(v, "false")))
        return json_boolean(!strcmp(v, "true"));
    char *end;
    double d = strtod(v, &end);
    if (!boolean && *v && !*end && isfinite(d)) {
        /* an integer only when it is one exactly (a long long cannot hold
         * 1e23: converting it is undefined) */
        if (strchr(v, '.') || strchr(v, 'e') || strchr(v, 'E') || !(fabs(d) < 9007199254740992.0))
            return json_real(d);
        return json_integer((json_int_t)d);
    }
    return json_string(v); /* NULL for invalid UTF-8: treated as malformed */
}

int shg_request_parse_query(const char *labels, const char *speed, const char *gv,
                            const char *format, const char *precision, const char *accept,
                            const shg_request_limits *lim, const shg_model *m,
                            shg_synth_request *out, shg_problem *p)
{
    memset(out, 0, sizeof *out);
    json_t *o = json_object();
    int bad = !o;
    struct {
        const char *k, *v;
        int boolean, text;
    } args[] = {{"labels", labels, 0, 1}, {"speed", speed, 0, 0}, {"gv", gv, 1, 0},
                {"format", format, 0, 1}, {"precision", precision, 0, 0}};
    for (size_t i = 0; !bad && i < sizeof args / sizeof args[0]; i++) {
        if (!args[i].v)
            continue;
        json_t *v = args[i].text ? json_string(args[i].v) : query_value(args[i].v, args[i].boolean);
        if (!v) {
            json_decref(o);
            return shg_problem_set(p, 400, "invalid-query", "The query is not valid UTF-8",
                                   "", "query argument '%s' is not valid UTF-8", args[i].k);
        }
        json_object_set_new(o, args[i].k, v);
    }
    char *text = bad ? NULL : json_dumps(o, JSON_COMPACT);
    json_decref(o);
    if (!text)
        return shg_problem_set(p, 503, "overloaded", "The server is out of memory", "",
                               "out of memory; retry later");
    int rc = shg_request_parse_synth(text, strlen(text), "application/json", accept, lim, m, out,
                                     p);
    free(text);
    return rc;
}

void shg_train_request_clear(shg_train_request *r)
{
    if (r) {
        free(r->ids);
        free(r->index);
        r->ids = NULL;
        r->index = NULL;
        r->nids = 0;
    }
}

typedef struct {
    const char *id;
    int pos;
} id_at;

/* equal ids together, the first-seen one first */
static int by_id_then_pos(const void *a, const void *b)
{
    const id_at *x = a, *y = b;
    int c = strcmp(x->id, y->id);
    return c ? c : (x->pos > y->pos) - (x->pos < y->pos);
}

/* Keep each id once, in first-seen order: O(n log n), so that 100 000 ids
 * cost milliseconds on an I/O thread.  ids[i] stands at position i. */
static int dedupe_ids(shg_train_request *r)
{
    int n = r->nids;
    id_at *v = malloc((size_t)n * sizeof *v);
    unsigned char *keep = calloc((size_t)n, 1);
    if (!v || !keep) {
        free(v);
        free(keep);
        return -1;
    }
    for (int i = 0; i < n; i++)
        v[i] = (id_at){r->ids[i], i};
    qsort(v, (size_t)n, sizeof *v, by_id_then_pos);
    for (int i = 0; i < n; i++)
        keep[v[i].pos] = i == 0 || strcmp(v[i].id, v[i - 1].id) != 0;
    free(v);
    int k = 0;
    for (int i = 0; i < n; i++)
        if (keep[i]) {
            if (k != i)
                memcpy(r->ids[k], r->ids[i], SHG_REQ_ID_MAX);
            r->index[k++] = i;
        }
    r->nids = k;
    free(keep);
    return 0;
}

static int set_bad(shg_problem *p, const char *ptr, const char *detail)
{
    return shg_problem_set(p, 422, "invalid-field", "A field has the wrong type or value", ptr,
                           "%s", detail);
}

int shg_request_parse_train(const char *body, size_t len, shg_train_request *out, shg_problem *p)
{
    memset(out, 0, sizeof *out);
    out->mdl = 1.0;
    snprintf(out->questions, sizeof out->questions, "default");
    if (len == 0)
        return 0;
    json_error_t je;
    json_t *o = json_loadb(body, len, JSON_REJECT_DUPLICATES, &je);
    if (!o)
        return shg_problem_set(p, 400, "invalid-json", "The body is not valid JSON", "",
                               "invalid JSON at line %d, column %d", je.line, je.column);
    int rc = 0;
    if (!json_is_object(o)) {
        rc = set_bad(p, "", "the body must be a JSON object");
        goto out;
    }
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v)
    {
        if (strcmp(k, "recordings") && strcmp(k, "questions") && strcmp(k, "mdl") &&
            strcmp(k, "keep_penetration")) {
            rc = set_bad(p, "", "unknown field (allowed: recordings, questions, mdl, "
                                "keep_penetration)");
            goto out;
        }
    }
    json_t *rv = json_object_get(o, "recordings"), *qv = json_object_get(o, "questions"),
           *mv = json_object_get(o, "mdl"), *kv = json_object_get(o, "keep_penetration");
    if (rv) {
        size_t n = json_is_array(rv) ? json_array_size(rv) : 0;
        if (n == 0 || n > SHG_TRAIN_IDS_MAX) {
            rc = set_bad(p, "/recordings", "recordings must be a non-empty array of at most "
                                           "100000 recording ids");
            goto out;
        }
        out->ids = calloc(n, sizeof *out->ids);
        out->index = calloc(n, sizeof *out->index);
        if (!out->ids || !out->index) {
            rc = shg_problem_set(p, 503, "overloaded", "The server is busy", "", "out of memory");
            goto out;
        }
        for (size_t i = 0; i < n; i++) {
            const char *id = json_string_value(json_array_get(rv, i));
            if (!id || !*id || strlen(id) >= SHG_REQ_ID_MAX) {
                char ptr[40];
                snprintf(ptr, sizeof ptr, "/recordings/%zu", i);
                rc = set_bad(p, ptr, "recordings must hold recording ids (strings)");
                goto out;
            }
            snprintf(out->ids[i], SHG_REQ_ID_MAX, "%s", id);
            out->index[i] = (int)i;
        }
        out->nids = (int)n;
        if (dedupe_ids(out)) {
            rc = shg_problem_set(p, 503, "overloaded", "The server is busy", "", "out of memory");
            goto out;
        }
    }
    if (qv) {
        const char *q = json_string_value(qv);
        int ok = q && *q && strlen(q) < sizeof out->questions;
        for (const char *x = q; ok && *x; x++)
            ok = (*x >= 'a' && *x <= 'z') || (*x >= 'A' && *x <= 'Z') || (*x >= '0' && *x <= '9') ||
                 *x == '_' || *x == '-';
        if (!ok) {
            rc = set_bad(p, "/questions", "questions must be \"default\" or the name of a "
                                          "directory under STATE/questions ([A-Za-z0-9_-])");
            goto out;
        }
        snprintf(out->questions, sizeof out->questions, "%s", q);
    }
    if (mv) {
        if (!json_is_number(mv) || !(json_number_value(mv) >= 0 && json_number_value(mv) <= 1000)) {
            rc = set_bad(p, "/mdl", "mdl must be a number in [0, 1000]");
            goto out;
        }
        out->mdl = json_number_value(mv);
    }
    if (kv) {
        if (!json_is_boolean(kv)) {
            rc = set_bad(p, "/keep_penetration", "keep_penetration must be true or false");
            goto out;
        }
        out->keep_penetration = json_is_true(kv);
    }
out:
    json_decref(o);
    if (rc)
        shg_train_request_clear(out);
    return rc;
}
