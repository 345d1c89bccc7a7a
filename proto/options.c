/* options.c - the synthesis options' table and their setters (options.h). */
#include "options.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "request.h"
#include "rig.h"

#define SEED_MAX 9007199254740991.0 /* 2^53 - 1: every such integer is exact in JSON */

/* clang-format off */
static const shg_synth_option table[] = {
    {SHG_SO_LABELS, "labels", NULL, 0, NULL, SHG_OPT_LABELS, 0, 0,
     "a string (\"g 1 c:0.8 p@2.4\") or an array of labels or {label, duration, start, end, "
     "stroke} objects",
     "the labels: \"g 1 c:0.8 p@2.4\" (a target length in seconds\n"
     "after ':', the time of the hold's start after '@')"},
    {SHG_SO_SPEED, "speed", "speed", 's', "S", SHG_OPT_NUMBER, 0.1, 10, NULL,
     "speed factor for labels without a target (default 1)"},
    {SHG_SO_GV, "gv", "gv", 'g', NULL, SHG_OPT_BOOL, 1, 1, "true or false",
     "global-variance generation"},
    {SHG_SO_GV_WEIGHT, "gv_weight", "gv-weight", 0, "W", SHG_OPT_NUMBER, 0, 10, NULL,
     "GV mean weight (default 1)"},
    {SHG_SO_FORMAT, "format", "format", 'f', "F", SHG_OPT_CHOICE, 0, 0,
     "one of json, csv, bvh, f32, pdf, recording, lab, glb, vrma, quat, quat-f32, ndjson, sse, "
     "f32-stream",
     "json (default), csv, bvh, f32 (float32 angles),\n"
     "pdf (float32 means and variances the solver used),\n"
     "recording (the corpus format, segments as labels),\n"
     "lab (HTS full-context labels for an exported voice),\n"
     "glb (glTF 2.0: skinned hand mesh and its animation),\n"
     "vrma (VRM Animation: the finger bones' tracks),\n"
     "quat, quat-f32 (joint rotations as quaternions),\n"
     "ndjson, sse, f32-stream (streams: a frame at a time,\n"
     "sent as made with --stream and over HTTP)"},
    {SHG_SO_PRECISION, "precision", "precision", 'p', "N", SHG_OPT_INTEGER, 0, 9,
     "an integer from 0 to 9", "decimals in text formats (default 4)"},
    {SHG_SO_VARIATION, "variation", "variation", 0, "V", SHG_OPT_NUMBER, 0, SHG_SYNTH_VARIATION_MAX, NULL,
     "natural variation: 0 the mean trajectory (default),\n"
     "1 the model's own spread (durations, pose, motion)"},
    {SHG_SO_SEED, "seed", "seed", 0, "N", SHG_OPT_INTEGER, 0, SEED_MAX,
     "an integer from 0 to 2^53 - 1",
     "seed of the variation (default 0; same seed, same bytes)"},
    {SHG_SO_START_POSE, "start_pose", "start-pose", 0, "LIST", SHG_OPT_ANGLES, 0, 0,
     "an array of the 45 joint angles in channel order",
     "continue from these 45 angles (comma-separated,\n"
     "channel order): the last frame played, not repeated"},
    {SHG_SO_START_VELOCITY, "start_velocity", "start-velocity", 0, "LIST", SHG_OPT_ANGLES,
     -SHG_SYNTH_START_VELOCITY_MAX, SHG_SYNTH_START_VELOCITY_MAX,
     "an array of 45 angular velocities (degrees per second)",
     "and with these 45 velocities (degrees/second)"},
    /* the command line's flag stores 0: --no-hold-edges */
    {SHG_SO_HOLD_EDGES, "hold_edges", "no-hold-edges", 0, NULL, SHG_OPT_BOOL, 0, 0,
     "true or false", "do not start and end at rest in the first/last pose"},
    {SHG_SO_RIG, "rig", "rig", 0, "NAME|FILE", SHG_OPT_CHOICE, 0, 0,
     "a rig name: shigusa, vrm, vrm0, mixamo, unity or webxr",
     "bone names and rest axes for bvh, glb, quat: shigusa\n"
     "(default), vrm, vrm0, mixamo, unity, webxr, or a\n"
     ".rig file"},
    {SHG_SO_HAND, "hand", "hand", 0, "SIDE", SHG_OPT_CHOICE, 0, 0,
     "\"right\", \"left\" or \"both\"",
     "right (default), left (the mirrored hand), or both\n"
     "(-f glb, vrma, json, csv, f32, quat, quat-f32: LABELS for\n"
     "the right hand, --left-labels for the left)"},
    {SHG_SO_UNITS, "units", "units", 0, "U", SHG_OPT_CHOICE, 0, 0,
     "\"m\", \"cm\" or \"mm\" (the BVH offsets' unit)", "BVH offsets in m (default), cm or mm"},
    {SHG_SO_LEFT_LABELS, "left_labels", "left-labels", 0, "L", SHG_OPT_LABELS, 0, 0,
     "labels, as labels", "the left hand's labels with --hand both"},
    {SHG_SO_LEFT_START_POSE, "left_start_pose", "left-start-pose", 0, "LIST", SHG_OPT_ANGLES, 0, 0,
     "an array of the left hand's 45 joint angles in channel order",
     "with --hand both: the left hand's last frame played\n"
     "(its own angles, as the answer gives them)"},
    {SHG_SO_LEFT_START_VELOCITY, "left_start_velocity", "left-start-velocity", 0, "LIST",
     SHG_OPT_ANGLES, -SHG_SYNTH_START_VELOCITY_MAX, SHG_SYNTH_START_VELOCITY_MAX,
     "an array of the left hand's 45 angular velocities (degrees per second)",
     "and its velocities (degrees/second)"},
    {SHG_SO_SHAPES, "shapes", "shapes", 0, "FILE", SHG_OPT_SHAPES, 0, 0,
     "an object of named shapes (docs/hand-shapes.md)",
     "shapes of one's own, by finger state, usable as labels\n"
     "(a table in config/shapes.txt's syntax; over HTTP an\n"
     "object, docs/hand-shapes.md)"},
    {SHG_SO_STRICT, "strict", "strict", 0, NULL, SHG_OPT_BOOL, 1, 1, "true or false",
     "refuse labels with a finger state the model never\n"
     "trained on (by default they are generated, with a\n"
     "warning)"},
    {SHG_SO_GAPS, "gaps", "gaps", 0, "G", SHG_OPT_CHOICE, 0, 0, "\"rest\" or \"hold\"",
     "what fills a gap between timed labels: rest (the\n"
     "relaxed hand, the default; a gap shorter than a rest\n"
     "holds) or hold (the shape before)"},
    {SHG_SO_BONE_PREFIX, "bone_prefix", "bone-prefix", 0, "P", SHG_OPT_CHOICE, 0, 0,
     "1 to 31 printable characters without spaces, quotes or backslashes (\"mixamorig:\")",
     "put P before every bone name (bvh, glb, quat):\n"
     "mixamorig: for Mixamo FBX skeletons"},
    {SHG_SO_SKELETON, "skeleton", "target-skeleton", 0, "FILE", SHG_OPT_SKELETON, 0, 0,
     "a glTF JSON object: the avatar's skeleton (a .gltf file's JSON, or the JSON chunk of a "
     ".glb or .vrm)",
     "the avatar's own skeleton (.gltf, .glb, .vrm): glb,\n"
     "vrma and quat in its bones' rest axes, so that\n"
     "tracks applied by name put the fingertips where\n"
     "shigusa does (docs/avatar.md; over HTTP the glTF's\n"
     "JSON)"},
    {SHG_SO_MODE, NULL, "mode", 0, "M", SHG_OPT_CHOICE, 0, 0, "mlpg, means, keypose or paper",
     "mlpg (default); means, keypose or paper (baselines;\n"
     "paper: the method as the paper states it)"},
    {SHG_SO_MAX_FRAMES, NULL, "max-frames", 0, "N", SHG_OPT_INTEGER, 1, 100000000,
     "a positive integer",
     "refuse requests longer than N frames (default 108000,\n"
     "an hour at 30 fps)"},
    {SHG_SO_ALLOW_PENETRATION, NULL, "allow-penetration", 0, NULL, SHG_OPT_BOOL, 1, 1,
     "true or false",
     "skip the non-interpenetration constraints (for\n"
     "comparison; by default no frame has fingers inside\n"
     "each other, docs/hand-volume.md)"},
};
/* clang-format on */
#define NOPTS ((int)(sizeof table / sizeof table[0]))
_Static_assert(NOPTS == SHG_SO_COUNT, "a row for every option");

const shg_synth_option *shg_synth_options(int *n)
{
    *n = NOPTS;
    return table;
}

const shg_synth_option *shg_synth_option_get(shg_synth_opt_id id)
{
    return id >= 0 && id < NOPTS ? &table[id] : NULL;
}

const shg_synth_option *shg_synth_option_field(const char *field)
{
    for (int i = 0; i < NOPTS; i++)
        if (table[i].field && !strcmp(table[i].field, field))
            return &table[i];
    return NULL;
}

const char *shg_synth_option_what(const shg_synth_option *o, char *buf, size_t cap)
{
    if (o->what)
        return o->what;
    snprintf(buf, cap, "a number in [%g, %g]", o->lo, o->hi);
    return buf;
}

void shg_synth_option_fields(char *buf, size_t cap)
{
    size_t len = 0;
    buf[0] = 0;
    for (int i = 0; i < NOPTS && len < cap; i++)
        if (table[i].field)
            len += (size_t)snprintf(buf + len, cap - len, "%s%s", len ? ", " : "", table[i].field);
}

int shg_synth_option_number(const shg_synth_option *o, double v, shg_synth_request *r)
{
    if (!(v >= o->lo && v <= o->hi))
        return 0;
    if (o->type == SHG_OPT_INTEGER && v != floor(v))
        return 0;
    switch (o->id) {
    case SHG_SO_SPEED:
        r->opts.speed = v;
        return 1;
    case SHG_SO_GV_WEIGHT:
        r->opts.gv_weight = v;
        return 1;
    case SHG_SO_VARIATION:
        r->opts.variation = v;
        return 1;
    case SHG_SO_PRECISION:
        r->precision = (int)v;
        return 1;
    case SHG_SO_SEED:
        r->opts.seed = (uint64_t)v;
        return 1;
    case SHG_SO_MAX_FRAMES:
        r->opts.max_frames = (int)v;
        return 1;
    default:
        return 0;
    }
}

int shg_synth_option_bool(const shg_synth_option *o, int v, shg_synth_request *r)
{
    switch (o->id) {
    case SHG_SO_GV:
        r->opts.gv = v != 0;
        return 1;
    case SHG_SO_HOLD_EDGES:
        r->opts.hold_edges = v != 0;
        return 1;
    case SHG_SO_ALLOW_PENETRATION:
        r->opts.allow_penetration = v != 0;
        return 1;
    case SHG_SO_STRICT:
        r->strict = v != 0;
        return 1;
    default:
        return 0;
    }
}

static const char *const hands[] = {"right", "left", "both", NULL};
static const char *const units[] = {"m", "cm", "mm", NULL};
static const double unit_scale[] = {0.001, 0.1, 1};
static const char *const gaps[] = {"rest", "hold", NULL};
static const char *const modes[] = {"mlpg", "means", "keypose", "paper", NULL};
static const int mode_ids[] = {SHG_SYNTH_MLPG, SHG_SYNTH_MEANS, SHG_SYNTH_KEYPOSE, SHG_SYNTH_PAPER};

/* the formats' names, from output.c's table, once */
static const char *format_names[32];
static void list_formats(void)
{
    for (int i = 0; i < 31 && shg_format_name(i); i++)
        format_names[i] = shg_format_name(i);
}

const char *const *shg_synth_option_choices(const shg_synth_option *o)
{
    switch (o->id) {
    case SHG_SO_FORMAT: {
        static pthread_once_t once = PTHREAD_ONCE_INIT;
        pthread_once(&once, list_formats);
        return format_names;
    }
    case SHG_SO_HAND:
        return hands;
    case SHG_SO_UNITS:
        return units;
    case SHG_SO_GAPS:
        return gaps;
    case SHG_SO_MODE:
        return modes;
    default:
        return NULL;
    }
}

/* v's index in a NULL-terminated list, or -1 */
static int choice_index(const char *const *list, const char *v)
{
    for (int i = 0; list[i]; i++)
        if (!strcmp(list[i], v))
            return i;
    return -1;
}

int shg_synth_option_text(const shg_synth_option *o, const char *v, shg_synth_request *r)
{
    int k;
    switch (o->id) {
    case SHG_SO_FORMAT:
        return shg_format_parse(v, &r->format);
    case SHG_SO_RIG:
        if (!shg_rig_name_valid(v))
            return 0;
        snprintf(r->rig, sizeof r->rig, "%s", v);
        return 1;
    case SHG_SO_BONE_PREFIX:
        if (!shg_rig_prefix_valid(v))
            return 0;
        snprintf(r->bone_prefix, sizeof r->bone_prefix, "%s", v);
        return 1;
    case SHG_SO_HAND:
        if ((k = choice_index(hands, v)) < 0)
            return 0;
        r->out.hand = k == 1 ? SHG_HAND_LEFT : SHG_HAND_RIGHT;
        r->both = k == 2;
        return 1;
    case SHG_SO_UNITS:
        if ((k = choice_index(units, v)) < 0)
            return 0;
        r->out.bvh_scale = unit_scale[k];
        return 1;
    case SHG_SO_GAPS:
        if ((k = choice_index(gaps, v)) < 0)
            return 0;
        r->opts.hold_gaps = k == 1;
        return 1;
    case SHG_SO_MODE:
        if ((k = choice_index(modes, v)) < 0)
            return 0;
        r->opts.mode = mode_ids[k];
        return 1;
    default:
        return 0;
    }
}
