/* openapi.c - the OpenAPI 3.1 description served at /v1/openapi.json,
 * made from the route table (paths, methods, which need the token) and
 * the options table (the synthesis request, through proto/schema.c), with
 * this file's table of what each operation takes and answers.  A route
 * method without a row here, or a row without its route, fails the
 * description (and test_openapi.sh): the two cannot drift apart. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "log.h"
#include "openapi.h"
#include "output.h"
#include "schema.h"
#include "server_impl.h"
#include "version.h"

/* What one operation takes and answers.  body and ok_schema name a
 * component schema ("" for none); ok_types lists the media types of its
 * success answer ("synthesis": every format's); errors the problem
 * statuses it may answer besides the ones every operation may (400 for
 * framing, 404, 405, 503). */
typedef struct {
    const char *path;
    int items;
    const char *method;
    const char *id;
    const char *summary;
    const char *body;
    const char *ok;
    const char *ok_types;
    const char *ok_schema;
    const char *errors;
} op;

/* clang-format off */
static const op ops[] = {
    {"/v1/synthesize", 0, "GET", "synthesizeGet", "Synthesize from query arguments (labels, speed, gv, format, precision)",
     "", "200", "synthesis", "SynthesisResult", "406 413 422"},
    {"/v1/synthesize", 0, "POST", "synthesize", "Synthesize gesture motion from labels",
     "SynthesizeRequest", "200", "synthesis", "SynthesisResult", "406 413 415 422"},
    {"/v1/model", 0, "GET", "getModel", "The model being served", "", "200", "application/json", "ModelInfo", ""},
    {"/v1/shapes", 0, "GET", "getShapes", "The hand shapes the model can generate", "", "200", "application/json", "ShapeList", ""},
    {"/v1/model/rollback", 0, "POST", "rollback", "Serve the model trained before the current one",
     "", "200", "application/json", "Rollback", "401 403 409 429 500 507"},
    {"/v1/models", 0, "GET", "listModels", "The models kept, and which one is served", "", "200", "application/json", "ModelList", ""},
    {"/v1/models", 1, "POST", "activateModel", "Serve a kept model version (every replica of a shared store)",
     "", "200", "application/json", "Activation", "401 403 409 429 500 507"},
    {"/v1/recordings", 0, "GET", "listRecordings", "The corpus", "", "200", "application/json", "RecordingList", "401 403 429"},
    {"/v1/recordings", 0, "POST", "addRecording", "Add a recording to the corpus",
     "RecordingUpload", "201", "application/json", "RecordingCreated", "401 403 413 415 422 429 500 507"},
    {"/v1/recordings", 1, "GET", "getRecording", "One recording, in the corpus format", "", "200", "application/json", "RecordingUpload", "401 403 429"},
    {"/v1/recordings", 1, "DELETE", "deleteRecording", "Remove a recording from the corpus", "", "204", "", "", "401 403 429 500 507"},
    {"/v1/sessions", 0, "POST", "createSession", "Start a live session (labels optional)",
     "SessionRequest", "201", "application/json", "SessionCreated", "413 415 422"},
    {"/v1/sessions", 1, "GET", "readSession", "The session's stream (NDJSON, or SSE)", "", "200",
     "application/x-ndjson text/event-stream", "", "409"},
    {"/v1/sessions", 1, "POST", "appendToSession", "Append labels, or replace what has not played (?replace=true)",
     "SessionLabels", "202", "application/json", "", "413 415 422"},
    {"/v1/sessions", 1, "DELETE", "endSession", "End a session", "", "204", "", "", ""},
    {"/v1/train", 0, "POST", "train", "Start a training job on the corpus",
     "TrainRequest", "202", "application/json", "TrainJob", "401 403 409 415 422 429"},
    {"/v1/train", 1, "GET", "getTrainJob", "A training job's state", "", "200", "application/json", "TrainJob", ""},
    {"/v1/openapi.json", 0, "GET", "getOpenApi", "This description", "", "200", "application/json", "", ""},
    {"/healthz", 0, "GET", "health", "Liveness", "", "200", "application/json", "Health", ""},
    {"/readyz", 0, "GET", "ready", "Readiness (a model is loaded, no worker stalled, the store reachable)",
     "", "200", "application/json", "Ready", ""},
    {"/metrics", 0, "GET", "metrics", "Prometheus metrics", "", "200", "text/plain", "", ""},
    {"/static", 1, "GET", "static", "The viewer's files", "", "200", "application/javascript text/css", "", ""},
    {"/", 0, "GET", "viewer", "The viewer (a web page)", "", "200", "text/html", "", ""},
};
/* clang-format on */
#define NOPS ((int)(sizeof ops / sizeof ops[0]))

static const struct {
    const char *status, *text;
} statuses[] = {
    {"200", "OK"},
    {"201", "Created (Location names it)"},
    {"202", "Accepted"},
    {"204", "Done, no body"},
    {"400", "Malformed JSON, query or framing"},
    {"401", "No token, or a wrong one (WWW-Authenticate)"},
    {"403", "State changes are disabled: the server has no token"},
    {"404", "No such resource"},
    {"405", "Method not allowed (Allow)"},
    {"406", "Accept allows no format shigusa produces"},
    {"409", "Conflict (a training running, no previous model, a reader already)"},
    {"413", "Too large, too long or too costly"},
    {"415", "Content-Type is not application/json"},
    {"422", "A field has the wrong type or value; an unknown label"},
    {"429", "Too many wrong tokens (Retry-After)"},
    {"500", "The server cannot write its state"},
    {"503", "Busy, or past its deadline (Retry-After)"},
    {"507", "The state directory's disk is full; nothing was changed"},
};

static const char *status_text(const char *s)
{
    for (size_t i = 0; i < sizeof statuses / sizeof statuses[0]; i++)
        if (!strcmp(statuses[i].status, s))
            return statuses[i].text;
    return "";
}

static json_t *ref(const char *kind, const char *name)
{
    char b[128];
    snprintf(b, sizeof b, "#/components/%s/%s", kind, name);
    return json_pack("{s:s}", "$ref", b);
}

/* the hand-written schemas of the bodies that have no table */
static json_t *schemas(void)
{
    json_t *angles = json_pack("{s:s, s:{s:s}, s:i, s:i}", "type", "array", "items", "type",
                               "number", "minItems", 45, "maxItems", 45);
    json_t *segment = json_pack(
        "{s:s, s:[s, s, s], s:{s:{s:s}, s:{s:s, s:i}, s:{s:s, s:i}, s:{s:s}, s:{s:s}}}", "type",
        "object", "required", "label", "first", "last", "properties", "label", "type", "string",
        "first", "type", "integer", "minimum", 0, "last", "type", "integer", "minimum", 0,
        "context", "type", "string", "states", "type", "string");
    json_t *s = json_object();
    json_object_set_new(s, "SynthesizeRequest", shg_schema_synth_request());
    json_object_set_new(s, "Problem", shg_schema_problem());
    json_object_set_new(
        s, "SynthesisResult",
        json_pack("{s:s, s:[s, s, s, s, s], s:{s:{s:s}, s:{s:s}, s:{s:s, s:i}, s:{s:s}, s:{s:s, "
                  "s:{s:s}, s:i, s:i}, s:{s:s, s:o}, s:{s:s, s:O}, s:{s:s}}}",
                  "type", "object", "required", "model", "fps", "frames", "channels", "angles",
                  "properties", "model", "type", "string", "fps", "type", "number", "frames",
                  "type", "integer", "minimum", 0, "seconds", "type", "number", "channels", "type",
                  "array", "items", "type", "string", "minItems", 45, "maxItems", 90, "segments",
                  "type", "array", "items", segment, "angles", "type", "array", "items", angles,
                  "warnings", "type", "array"));
    json_decref(angles);
    json_object_set_new(s, "ModelInfo",
                        json_pack("{s:s, s:[s, s], s:{s:{s:s}, s:{s:s}, s:{s:s}}}", "type",
                                  "object", "required", "version", "model", "properties",
                                  "version", "type", "string", "path", "type", "string", "model",
                                  "type", "object"));
    json_object_set_new(s, "ShapeList",
                        json_pack("{s:s, s:[s, s], s:{s:{s:s}, s:{s:s, s:{s:s}}}}", "type",
                                  "object", "required", "model", "shapes", "properties", "model",
                                  "type", "string", "shapes", "type", "array", "items", "type",
                                  "object"));
    json_object_set_new(
        s, "ModelList",
        json_pack("{s:s, s:[s, s], s:{s:{s:s}, s:{s:s}, s:{s:s, s:{s:s, s:[s, s, s, s, s], "
                  "s:{s:{s:s}, s:{s:s}, s:{s:s}, s:{s:s}, s:{s:s}, s:{s:s}, s:{s:[s, s]}}}}}}",
                  "type", "object", "required", "serving", "models", "properties", "serving",
                  "type", "string", "keep_models", "type", "integer", "models", "type", "array",
                  "items", "type", "object", "required", "version", "created_unix", "size",
                  "current", "training", "properties", "version", "type", "string",
                  "created_unix", "type", "number", "size", "type", "integer", "current", "type",
                  "boolean", "previous", "type", "boolean", "stored", "type", "boolean",
                  "training", "type", "object", "null"));
    json_object_set_new(s, "Activation",
                        json_pack("{s:s, s:[s, s], s:{s:{s:s}, s:{s:s}, s:{s:s}}}", "type",
                                  "object", "required", "version", "changed", "properties",
                                  "version", "type", "string", "previous", "type", "string",
                                  "changed", "type", "boolean"));
    json_object_set_new(s, "Rollback",
                        json_pack("{s:s, s:[s], s:{s:{s:s}}}", "type", "object", "required",
                                  "version", "properties", "version", "type", "string"));
    json_object_set_new(
        s, "RecordingList",
        json_pack("{s:s, s:[s, s], s:{s:{s:s, s:i}, s:{s:s, s:{s:s, s:[s, s, s]}}}}", "type",
                  "object", "required", "count", "recordings", "properties", "count", "type",
                  "integer", "minimum", 0, "recordings", "type", "array", "items", "type",
                  "object", "required", "id", "frames", "size"));
    json_object_set_new(s, "RecordingUpload",
                        json_pack("{s:s, s:s}", "type", "object", "description",
                                  "a recording in the corpus format (docs/corpus-format.md)"));
    json_object_set_new(
        s, "RecordingCreated",
        json_pack("{s:s, s:[s, s], s:{s:{s:s}, s:{s:s, s:i}, s:{s:s}, s:{s:s}, s:{s:s}}}",
                  "type", "object", "required", "id", "frames", "properties", "id", "type",
                  "string", "frames", "type", "integer", "minimum", 1, "seconds", "type", "number",
                  "segments", "type", "integer", "size", "type", "integer"));
    json_t *sr = shg_schema_synth_request();
    json_t *req = json_object_get(sr, "required");
    json_array_clear(req); /* labels optional: the hand starts at rest */
    json_object_set_new(s, "SessionRequest", sr);
    json_object_set_new(
        s, "SessionLabels",
        json_pack("{s:s, s:[s], s:b, s:{s:o}}", "type", "object", "required", "labels",
                  "additionalProperties", 0, "properties", "labels",
                  shg_schema_synth_option("labels")));
    json_object_set_new(
        s, "SessionCreated",
        json_pack("{s:s, s:[s, s, s, s], s:{s:{s:s}, s:{s:s}, s:{s:s}, s:{s:s}, s:{s:s}, "
                  "s:{s:s}}}",
                  "type", "object", "required", "id", "stream", "model", "fps", "properties", "id",
                  "type", "string", "stream", "type", "string", "model", "type", "string", "fps",
                  "type", "number", "format", "type", "string", "timeout_s", "type", "integer"));
    json_object_set_new(
        s, "TrainRequest",
        json_pack("{s:s, s:b, s:{s:{s:s, s:i, s:i, s:{s:s, s:i, s:i}}, s:{s:s, s:s}, "
                  "s:{s:s, s:f, s:f}, s:{s:s}}}",
                  "type", "object", "additionalProperties", 0, "properties", "recordings", "type",
                  "array", "minItems", 1, "maxItems", SHG_TRAIN_IDS_MAX, "items", "type", "string",
                  "minLength", 1, "maxLength", SHG_REQ_ID_MAX - 1, "questions", "type", "string",
                  "pattern", "^[A-Za-z0-9_-]{1,63}$", "mdl", "type", "number", "minimum", 0.0,
                  "maximum", 1000.0, "keep_penetration", "type", "boolean"));
    json_object_set_new(
        s, "TrainJob",
        json_pack("{s:s, s:[s, s], s:{s:{s:s}, s:{s:s, s:[s, s, s, s]}, s:{s:s}, s:{s:s}, "
                  "s:{s:[s, s]}, s:{s:[s, s]}}}",
                  "type", "object", "required", "id", "state", "properties", "id", "type",
                  "string", "state", "type", "string", "enum", "queued", "running", "succeeded",
                  "failed", "stage", "type", "string", "progress", "type", "number",
                  "model_version", "type", "string", "null", "error", "type", "string", "null"));
    json_object_set_new(s, "Health",
                        json_pack("{s:s, s:[s], s:{s:{s:s}}}", "type", "object", "required",
                                  "status", "properties", "status", "type", "string"));
    json_object_set_new(s, "Ready",
                        json_pack("{s:s, s:[s], s:{s:{s:s}}}", "type", "object", "required",
                                  "ready", "properties", "ready", "type", "boolean"));
    return s;
}

static json_t *headers(void)
{
    return json_pack("{s:{s:s, s:{s:s}}, s:{s:s, s:{s:s}}}", "X-Request-Id", "description",
                     "the request's id: the client's X-Request-Id, or one made by the server",
                     "schema", "type", "string", "X-Model-Version", "description",
                     "the version of the model that answered", "schema", "type", "string");
}

static json_t *answer_headers(void)
{
    return json_pack("{s:o, s:o}", "X-Request-Id", ref("headers", "X-Request-Id"),
                     "X-Model-Version", ref("headers", "X-Model-Version"));
}

static json_t *problem_response(const char *status)
{
    return json_pack("{s:s, s:o, s:{s:{s:o}}}", "description", status_text(status), "headers",
                     answer_headers(), "content", "application/problem+json", "schema",
                     ref("schemas", "Problem"));
}

/* the success answer's content: by media type, its schema when JSON */
static json_t *ok_content(const op *o)
{
    json_t *c = json_object();
    if (!strcmp(o->ok_types, "synthesis")) {
        for (int f = 0; shg_format_name(f); f++) {
            const char *mime = shg_format_mime((shg_format)f);
            if (json_object_get(c, mime))
                continue;
            json_t *sch = !strcmp(mime, "application/json")
                              ? json_pack("{s:[o, {s:s}]}", "anyOf", ref("schemas", o->ok_schema),
                                          "type", "object")
                              : json_pack("{s:s}", "type", "string");
            json_object_set_new(c, mime, json_pack("{s:o}", "schema", sch));
        }
        return c;
    }
    char types[128];
    snprintf(types, sizeof types, "%s", o->ok_types);
    for (char *save, *t = strtok_r(types, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
        json_t *sch = o->ok_schema[0] && !strcmp(t, "application/json")
                          ? ref("schemas", o->ok_schema)
                          : json_pack("{s:s}", "type", !strcmp(t, "application/json") ? "object"
                                                                                      : "string");
        json_object_set_new(c, t, json_pack("{s:o}", "schema", sch));
    }
    return c;
}

static json_t *operation(const op *o, const srv_route *rt)
{
    json_t *x = json_pack("{s:s, s:s, s:{}}", "operationId", o->id, "summary", o->summary,
                          "responses");
    json_t *rs = json_object_get(x, "responses");
    json_t *okr = json_pack("{s:s, s:o}", "description", status_text(o->ok), "headers",
                            answer_headers());
    if (o->ok_types[0])
        json_object_set_new(okr, "content", ok_content(o));
    json_object_set_new(rs, o->ok, okr);
    char errs[96];
    snprintf(errs, sizeof errs, "400 404 405 503 %s", o->errors);
    for (char *save, *t = strtok_r(errs, " ", &save); t; t = strtok_r(NULL, " ", &save))
        if (!json_object_get(rs, t))
            json_object_set_new(rs, t, problem_response(t));
    if (o->body[0]) {
        json_t *ex = !strcmp(o->body, "SynthesizeRequest") || !strcmp(o->body, "SessionLabels")
                         ? json_pack("{s:s}", "labels", "g 1 c 3 4 p")
                         : NULL;
        json_t *media = json_pack("{s:o}", "schema", ref("schemas", o->body));
        if (ex)
            json_object_set_new(media, "example", ex);
        json_object_set_new(x, "requestBody",
                            json_pack("{s:b, s:{s:o}}", "required", strcmp(o->body, "SessionRequest") != 0,
                                      "content", "application/json", media));
    }
    if (!strcmp(o->id, "synthesizeGet")) {
        static const char *const q[] = {"labels", "speed", "gv", "format", "precision"};
        json_t *ps = json_array();
        for (int i = 0; i < 5; i++) {
            json_t *sch = i == 0 ? json_pack("{s:s}", "type", "string")
                                 : shg_schema_synth_option(q[i]);
            json_array_append_new(ps, json_pack("{s:s, s:s, s:b, s:o}", "name", q[i], "in",
                                                "query", "required", i == 0, "schema", sch));
        }
        json_object_set_new(x, "parameters", ps);
    }
    if (rt->items) {
        json_t *ps = json_object_get(x, "parameters");
        if (!ps) {
            ps = json_array();
            json_object_set_new(x, "parameters", ps);
        }
        json_array_append_new(ps, json_pack("{s:s, s:s, s:b, s:{s:s}}", "name", "id", "in",
                                            "path", "required", 1, "schema", "type", "string"));
    }
    /* the token: state changes always; private reads when one is set
     * (unless public_recordings), so optional in the description */
    if (srv_method_in(rt->token, o->method))
        json_object_set_new(x, "security", json_pack("[{s:[]}]", "bearer"));
    else if (rt->reads[0] && srv_method_in(rt->reads, o->method))
        json_object_set_new(x, "security", json_pack("[{s:[]}, {}]", "bearer"));
    return x;
}

static char *document;
static char problem[256];

static const srv_route *routes;
static int nr;

static void build(void)
{
    json_t *paths = json_object();
    int used[NOPS] = {0};
    for (int i = 0; i < nr && !problem[0]; i++) {
        const srv_route *rt = &routes[i];
        char path[128];
        snprintf(path, sizeof path, "%s%s%s%s", rt->path, rt->items ? "/{id}" : "",
                 rt->action ? "/" : "", rt->action ? rt->action : "");
        json_t *item = json_object_get(paths, path);
        if (!item) {
            item = json_object();
            json_object_set_new(paths, path, item);
        }
        char methods[64];
        snprintf(methods, sizeof methods, "%s", rt->methods);
        for (char *save, *m = strtok_r(methods, ", ", &save); m; m = strtok_r(NULL, ", ", &save)) {
            if (!strcmp(m, "HEAD") || !strcmp(m, "OPTIONS"))
                continue; /* HEAD: as GET without the body; OPTIONS: CORS */
            int k = 0;
            while (k < NOPS && (strcmp(ops[k].path, rt->path) || ops[k].items != rt->items ||
                                strcmp(ops[k].method, m)))
                k++;
            if (k == NOPS) {
                snprintf(problem, sizeof problem, "%s %s has no row in daemon/openapi.c", m,
                         path);
                break;
            }
            used[k] = 1;
            char lower[8];
            size_t j = 0;
            for (; m[j] && j + 1 < sizeof lower; j++)
                lower[j] = (char)(m[j] | 0x20);
            lower[j] = '\0';
            json_object_set_new(item, lower, operation(&ops[k], rt));
        }
    }
    for (int k = 0; k < NOPS && !problem[0]; k++)
        if (!used[k])
            snprintf(problem, sizeof problem, "daemon/openapi.c describes %s %s%s, which no route has",
                     ops[k].method, ops[k].path, ops[k].items ? "/{id}" : "");
    json_t *doc = json_pack(
        "{s:s, s:{s:s, s:s, s:s}, s:[{s:s}], s:o, s:{s:o, s:o, s:{s:{s:s, s:s}}}}", "openapi",
        "3.1.0", "info", "title", "shigusa", "version", SHG_VERSION, "description",
        "Hand-gesture synthesis from labels with hidden Markov models (docs/daemon.md). "
        "Errors are application/problem+json (RFC 9457) with RFC 6901 pointers; messages name "
        "labels from 0, as the pointers do (labels[1] 'wave').",
        "servers", "url", "/", "paths", paths, "components", "schemas", schemas(), "headers",
        headers(), "securitySchemes", "bearer", "type", "http", "scheme", "bearer");
    if (!problem[0] && doc)
        document = json_dumps(doc, JSON_INDENT(1) | JSON_SORT_KEYS);
    if (!document && !problem[0])
        snprintf(problem, sizeof problem, "out of memory");
    json_decref(doc);
}

const char *srv_openapi(const srv_route *table, int n, const char **why)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    routes = table; /* the same constant table on every call */
    nr = n;
    pthread_once(&once, build);
    *why = problem;
    return document;
}
