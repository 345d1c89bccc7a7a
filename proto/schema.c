/* schema.c - JSON Schemas of the protocol from its tables (schema.h). */
#include "schema.h"

#include <string.h>

#include "options.h"
#include "request.h"

/* the help text as one line: the table's lines continue each other */
static json_t *help_text(const char *help)
{
    char b[1024];
    size_t n = 0;
    for (const char *p = help; *p && n + 1 < sizeof b; p++)
        b[n++] = *p == '\n' ? ' ' : *p;
    b[n] = '\0';
    return json_string(b);
}

/* one label: a name, or an object with its length or times */
static json_t *label_item(void)
{
    json_t *name = json_pack("{s:s, s:s}", "type", "string", "pattern", "^[A-Za-z0-9_]{1,31}$");
    json_t *secs = json_pack("{s:s, s:f, s:f}", "type", "number", "minimum", 0.0, "maximum",
                             (double)SHG_REQUEST_MAX_TIME);
    json_t *obj = json_pack(
        "{s:s, s:[s], s:b, s:{s:o, s:{s:s, s:f, s:s}, s:O, s:O, s:O}}", "type", "object",
        "required", "label", "additionalProperties", 0, "properties", "label", json_deep_copy(name),
        "duration", "type", "number", "exclusiveMinimum", 0.0, "description",
        "its length in seconds (or give end)", "start", secs, "end", secs, "stroke", secs);
    json_decref(secs);
    json_t *item = json_pack("{s:[o, o]}", "oneOf", name, obj);
    return item;
}

static json_t *labels_schema(void)
{
    return json_pack("{s:[{s:s, s:s}, {s:s, s:i, s:o}]}", "oneOf", "type", "string",
                     "description",
                     "labels separated by spaces: NAME, NAME:SECONDS (its length), "
                     "NAME@SECONDS (when its hold begins)",
                     "type", "array", "minItems", 1, "items", label_item());
}

static json_t *option_schema(const shg_synth_option *o)
{
    json_t *s = NULL;
    switch (o->type) {
    case SHG_OPT_NUMBER:
    case SHG_OPT_INTEGER:
        s = json_pack("{s:s, s:f, s:f}", "type", o->type == SHG_OPT_INTEGER ? "integer" : "number",
                      "minimum", o->lo, "maximum", o->hi);
        break;
    case SHG_OPT_BOOL:
        s = json_pack("{s:s}", "type", "boolean");
        break;
    case SHG_OPT_CHOICE: {
        const char *const *names = shg_synth_option_choices(o);
        s = json_pack("{s:s}", "type", "string");
        if (names) {
            json_t *e = json_array();
            for (int i = 0; names[i]; i++)
                json_array_append_new(e, json_string(names[i]));
            json_object_set_new(s, "enum", e);
        } else if (o->id == SHG_SO_RIG) {
            json_object_set_new(s, "pattern", json_string("^[a-z0-9_-]{1,31}$"));
        } else if (o->id == SHG_SO_BONE_PREFIX) {
            json_object_set_new(s, "pattern", json_string("^[!#-\\[\\]-~]{1,31}$"));
        }
        break;
    }
    case SHG_OPT_ANGLES: {
        json_t *it = json_pack("{s:s}", "type", "number");
        if (o->lo < o->hi) {
            json_object_set_new(it, "minimum", json_real(o->lo));
            json_object_set_new(it, "maximum", json_real(o->hi));
        }
        s = json_pack("{s:s, s:i, s:i, s:o}", "type", "array", "minItems", 45, "maxItems", 45,
                      "items", it);
        break;
    }
    case SHG_OPT_LABELS:
        s = labels_schema();
        break;
    case SHG_OPT_SHAPES:
    case SHG_OPT_SKELETON:
        s = json_pack("{s:s}", "type", "object");
        break;
    }
    if (!s)
        return NULL;
    json_object_set_new(s, "description", help_text(o->help));
    return s;
}

json_t *shg_schema_synth_option(const char *field)
{
    const shg_synth_option *o = shg_synth_option_field(field);
    return o ? option_schema(o) : NULL;
}

json_t *shg_schema_synth_request(void)
{
    int n;
    const shg_synth_option *t = shg_synth_options(&n);
    json_t *props = json_object();
    for (int i = 0; i < n; i++)
        if (t[i].field)
            json_object_set_new(props, t[i].field, option_schema(&t[i]));
    return json_pack("{s:s, s:[s], s:b, s:o}", "type", "object", "required", "labels",
                     "additionalProperties", 0, "properties", props);
}

json_t *shg_schema_problem(void)
{
    return json_pack(
        "{s:s, s:[s, s, s, s], s:{s:{s:s, s:s}, s:{s:s}, s:{s:s, s:i, s:i}, s:{s:s},"
        " s:{s:s, s:{s:s, s:[s, s], s:{s:{s:s}, s:{s:s}}}}}}",
        "type", "object", "required", "type", "title", "status", "detail", "properties", "type",
        "type", "string", "pattern", "^urn:shigusa:problem:[a-z0-9-]+$", "title", "type", "string",
        "status", "type", "integer", "minimum", 400, "maximum", 599, "detail", "type", "string",
        "errors", "type", "array", "items", "type", "object", "required", "pointer", "detail",
        "properties", "pointer", "type", "string", "detail", "type", "string");
}
