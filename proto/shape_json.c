/* shape_json.c - hand shapes as JSON (shape_json.h). */
#include "shape_json.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim.h"

static int bad_shape(shg_problem *p, const char *name, const char *what, const char *fmt,
                     const char *arg)
{
    char ptr[96], msg[600];
    snprintf(ptr, sizeof ptr, "/shapes/%.40s%s", name, what);
    snprintf(msg, sizeof msg, fmt, arg);
    return shg_problem_set(p, 422, "invalid-shape", "A shape cannot be read", ptr, "shape '%.40s': %s",
                           name, msg);
}

int shg_shapes_from_json(const json_t *v, shg_shapes **out, shg_problem *p)
{
    *out = NULL;
    if (!json_is_object(v))
        return shg_problem_set(p, 422, "invalid-shape", "A shape cannot be read", "/shapes",
                               "shapes must be an object of named shapes, e.g. {\"mine\": "
                               "{\"fingers\": {\"thumb\": \"side\", \"index\": \"ext\", "
                               "\"middle\": \"folded\", \"ring\": \"folded\", \"little\": "
                               "\"ext\"}, \"spread\": \"spread\"}}");
    if (json_object_size(v) > SHG_REQ_SHAPES_MAX)
        return shg_problem_set(p, 413, "too-many-shapes", "Too many shapes", "/shapes",
                               "%zu shapes is more than the %d one request may define",
                               json_object_size(v), SHG_REQ_SHAPES_MAX);
    shg_shapes *t = NULL;
    if (shg_shapes_copy(NULL, &t))
        return shg_problem_set(p, 503, "out-of-memory", "Out of memory", "", "out of memory");
    const char *name;
    json_t *s;
    int rc = 0;
    json_object_foreach((json_t *)v, name, s)
    {
        char nm[48];
        snprintf(nm, sizeof nm, "%.40s", name);
        for (char *q = nm; *q; q++)
            if ((unsigned char)*q < 0x20 || *q == '"' || *q == '\\' || (unsigned char)*q >= 0x7f)
                *q = '?';
        if (!shg_label_valid(name) || strlen(name) >= SHG_LABEL_MAX) {
            rc = bad_shape(p, nm, "", "%s", "a shape's name is 1..31 characters of [A-Za-z0-9_] "
                                            "(it is the label requests use)");
            break;
        }
        json_t *fingers = json_object_get(s, "fingers");
        if (!json_is_object(s) || !json_is_object(fingers)) {
            rc = bad_shape(p, nm, "/fingers", "%s",
                           "a shape is {\"fingers\": {\"thumb\": S, \"index\": S, \"middle\": S, "
                           "\"ring\": S, \"little\": S}, \"spread\": S}");
            break;
        }
        const char *k;
        json_t *x;
        json_object_foreach(s, k, x)
        {
            if (strcmp(k, "fingers") && strcmp(k, "spread") && strcmp(k, "abduction")) {
                rc = bad_shape(p, nm, "", "%s",
                               "unknown member (a shape has fingers, spread and abduction)");
                break;
            }
        }
        json_object_foreach(fingers, k, x)
        {
            int known = 0;
            for (int f = 0; f < SHG_NFINGERS; f++)
                known |= !strcmp(k, shg_slot_name(f));
            if (!known) {
                rc = bad_shape(p, nm, "/fingers", "%s",
                               "unknown finger (the fingers are thumb, index, middle, ring, "
                               "little)");
                break;
            }
        }
        if (rc)
            break;
        const char *states[SHG_SHAPE_SLOTS];
        for (int f = 0; f < SHG_SHAPE_SLOTS && !rc; f++) {
            json_t *sv = f < SHG_NFINGERS ? json_object_get(fingers, shg_slot_name(f))
                                          : json_object_get(s, "spread");
            states[f] = json_string_value(sv);
            if (!states[f] || shg_state_find(f, states[f]) < 0) {
                char what[40], l[160], msg[240];
                snprintf(what, sizeof what, f < SHG_NFINGERS ? "/fingers/%s" : "/%s",
                         shg_slot_name(f));
                shg_state_list(f, l, sizeof l);
                snprintf(msg, sizeof msg, "the %s's state must be one of %s", shg_slot_name(f),
                         l);
                rc = bad_shape(p, nm, what, "%s", msg);
            }
        }
        if (rc)
            break;
        double z[4];
        json_t *ab = json_object_get(s, "abduction");
        if (ab) {
            int ok = json_is_array(ab) && json_array_size(ab) == 4;
            for (int f = 0; ok && f < 4; f++) {
                json_t *e = json_array_get(ab, (size_t)f);
                ok = json_is_number(e);
                z[f] = ok ? json_number_value(e) : 0;
            }
            if (!ok) {
                rc = bad_shape(p, nm, "/abduction", "%s",
                               "abduction is 4 numbers: the MCP abduction of index, middle, "
                               "ring and little in degrees");
                break;
            }
        }
        shg_shape sh;
        shg_err e = {0};
        if (shg_shape_make(name, states, ab ? z : NULL, &sh, &e)) {
            rc = bad_shape(p, nm, ab ? "/abduction" : "", "%s", e.msg);
            break;
        }
        if (shg_shapes_put(t, &sh)) {
            rc = shg_problem_set(p, 503, "out-of-memory", "Out of memory", "", "out of memory");
            break;
        }
    }
    if (rc) {
        shg_shapes_free(t);
        return rc;
    }
    *out = t;
    return 0;
}

static void put_shape(shg_dbuf *b, const shg_model *m, const shg_shape *s, int trained)
{
    shg_dbuf_printf(b, "{\"name\":\"%s\",\"fingers\":{", s->name);
    for (int f = 0; f < SHG_NFINGERS; f++)
        shg_dbuf_printf(b, "%s\"%s\":\"%s\"", f ? "," : "", shg_slot_name(f),
                        shg_state_name(f, shg_state_of_code(f, s->code[f])));
    shg_dbuf_printf(b, "},\"spread\":\"%s\"",
                    shg_state_name(SHG_SHAPE_SPREAD,
                                   shg_state_of_code(SHG_SHAPE_SPREAD, s->code[SHG_SHAPE_SPREAD])));
    if (s->has_abduction)
        shg_dbuf_printf(b, ",\"abduction\":[%.17g,%.17g,%.17g,%.17g]", s->abduction[0],
                        s->abduction[1], s->abduction[2], s->abduction[3]);
    shg_dbuf_puts(b, ",\"seen\":{");
    int all = 1;
    for (int f = 0; f < SHG_SHAPE_SLOTS; f++) {
        int seen = shg_model_shapes(m) && shg_model_state_seen(m, f, s->code[f]);
        all &= seen;
        shg_dbuf_printf(b, "%s\"%s\":%s", f ? "," : "", shg_slot_name(f), seen ? "true" : "false");
    }
    shg_dbuf_printf(b, "},\"all_seen\":%s,\"trained\":%s}", all ? "true" : "false",
                    trained ? "true" : "false");
}

shg_status shg_shapes_list_json(const shg_model *m, shg_dbuf *b)
{
    shg_shapes *own = NULL;
    const shg_shapes *t = shg_model_shapes(m);
    if (!t) {
        shg_err e = {0};
        if (shg_shapes_builtin(&own, &e))
            return SHG_ENOMEM;
        t = own;
    }
    shg_dbuf_printf(b, "{\"model\":\"%s\",\"model_has_shapes\":%s,\"shapes\":[",
                    shg_model_version(m), shg_model_shapes(m) ? "true" : "false");
    for (int i = 0; i < t->n; i++) {
        int trained = shg_model_label_trained(m, t->v[i].name);
        if (i)
            shg_dbuf_puts(b, ",");
        put_shape(b, m, &t->v[i], trained);
    }
    shg_dbuf_puts(b, "],\"states\":{");
    for (int f = 0; f < SHG_SHAPE_SLOTS; f++) {
        shg_dbuf_printf(b, "%s\"%s\":[", f ? "," : "", shg_slot_name(f));
        for (int i = 0; i < shg_state_count(f); i++)
            shg_dbuf_printf(b, "%s\"%s\"", i ? "," : "", shg_state_name(f, i));
        shg_dbuf_puts(b, "]");
    }
    shg_dbuf_puts(b, "},\"protocol\":[");
    for (int i = 0; i < SHG_SIM_PROTOCOL_N; i++)
        shg_dbuf_printf(b, "%s\"%s\"", i ? "," : "", shg_sim_protocol[i]);
    shg_dbuf_puts(b, "]}\n");
    shg_shapes_free(own);
    return b->status;
}

int shg_shapes_unseen(const shg_model *m, const shg_shapes *extra, const shg_synth_label *labels,
                      int n, const char *field, char **warnings)
{
    *warnings = NULL;
    if (!shg_model_shapes(m))
        return 0;
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 16);
    int count = 0;
    enum { SHOWN = 16 };
    for (int i = 0; i < n; i++) {
        const shg_shape *s = shg_model_shape(m, extra, labels[i].label);
        if (!s)
            continue;
        int dup = 0; /* once per label */
        for (int k = 0; k < i && !dup; k++)
            dup = !strcmp(labels[k].label, labels[i].label);
        for (int f = 0; !dup && f < SHG_SHAPE_SLOTS; f++) {
            if (shg_model_state_seen(m, f, s->code[f]))
                continue;
            if (count++ >= SHOWN)
                continue;
            char msg[320];
            snprintf(msg, sizeof msg,
                     "%s[%d] '%s': the %s state '%s' was never in this model's training; it is "
                     "generated from the trees' answers for its other features (train on a "
                     "shape with it for its own pose)",
                     field, i, labels[i].label, shg_slot_name(f),
                     shg_state_name(f, shg_state_of_code(f, s->code[f])));
            shg_dbuf_puts(&b, count > 1 ? ",\"" : "[\"");
            shg_dbuf_puts(&b, msg);
            shg_dbuf_puts(&b, "\"");
        }
    }
    if (count > SHOWN)
        shg_dbuf_printf(&b, ",\"... %d more\"", count - SHOWN);
    if (count)
        shg_dbuf_puts(&b, "]");
    if (!count || b.status) {
        shg_dbuf_clear(&b);
        return b.status ? 0 : count;
    }
    *warnings = shg_dbuf_take(&b, NULL);
    return count;
}
