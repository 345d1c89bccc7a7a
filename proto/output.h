/*
 * output.h - a synthesis result as response bytes: JSON, CSV, BVH, raw
 * float32 angles, or the float32 pdf sequence the solver used.
 *
 *  json  {"model": VERSION, "fps", "frames", "seconds", "channels": [45],
 *         "segments": [{"label", "context", "states", "first", "last",
 *         "index" (the request's label) or "gap" ("rest" | "hold": a timed
 *         request's gap), "start", "stroke", "end" (seconds)}],
 *         "warnings" (when there are any)
 *         "angles": [[45 numbers] per frame]}
 *  csv   header of the 45 channel names, one row per frame
 *  bvh   shigusa's hand hierarchy (core/bvh.h)
 *  f32   little-endian float32, 45 per frame, frame after frame
 *  pdf   little-endian float32, 270 per frame: means [45 static | 45 Δ |
 *        45 Δ²] then the variances in the same order (SPTK `mlpg -i 0`
 *        input; +inf marks an unobserved component)
 *  recording  the corpus format (docs/corpus-format.md), segments as labels:
 *        renderable, measurable, usable as training data
 *  glb   glTF 2.0 binary: a skinned hand mesh and one animation, quaternion
 *        rotation channels (core/gltf.h, docs/avatar.md)
 *  vrma  VRM Animation (VRMC_vrm_animation 1.0): a GLB of the finger bones'
 *        rotation tracks in VRM's T-pose axes with the humanoid map
 *        (core/gltf.h shg_vrma_write_hands)
 *  quat  JSON: per frame the 15 joints' local rotations as unit quaternions
 *        x y z w in the rig's frames ({rig, hand, fps, frames, joints,
 *        segments (as json's), quaternions: [[60 numbers] a frame]});
 *        quat-f32 the same numbers
 *        as little-endian float32, frame after frame
 *  lab   HTS full-context label file: "start end context" a label, times in
 *        100 ns (HTK units), the context as the model's trees ask it
 *        (hts_engine_API reads it with the exported voice, docs/htsvoice.md)
 *  ndjson  one JSON object a line: first {"model", "fps", "frames",
 *        "seconds", "channels", "segments"} as json has them, then one
 *        {"frame": N, "t": SECONDS, "angles": [45]} a frame, last {"end":
 *        true, "frames", "warnings" (when there are any)}
 *  sse   the same objects as server-sent events: "event: meta", then each
 *        frame as an unnamed event (EventSource's onmessage), "event: end"
 *  f32-stream  a 20-byte header (ASCII "SHGF", then little-endian uint32
 *        version 1, uint32 frames, uint32 channels 45, float32 fps), then
 *        the f32 format's frames
 * The streams are written by parts (shg_stream_head / _frames / _tail),
 * so that a streamed synthesis sends each chunk as it is made; the
 * whole-result writer writes the three parts at once.
 * Text formats print `precision` decimals (0..9).  Pure functions.
 */
#ifndef SHG_OUTPUT_H
#define SHG_OUTPUT_H

#include "dbuf.h"
#include "rig.h"
#include "synth.h"

typedef enum {
    SHG_FMT_JSON,
    SHG_FMT_CSV,
    SHG_FMT_BVH,
    SHG_FMT_F32,
    SHG_FMT_PDF,
    SHG_FMT_RECORDING,
    SHG_FMT_LAB,
    SHG_FMT_GLB,
    SHG_FMT_QUAT,
    SHG_FMT_QUAT_F32,
    SHG_FMT_NDJSON,    /* streams (below) */
    SHG_FMT_SSE,
    SHG_FMT_F32_STREAM,
    SHG_FMT_VRMA       /* VRM Animation: gltf.h's shg_vrma_write_hands */
} shg_format;

/* Is f a stream: frames written as they are made, a chunk at a time? */
int shg_format_streams(shg_format f);
/* Does format f carry bone rotations that a rig's rest pose changes
 * (glb, vrma, quat, quat-f32: the formats a target skeleton is for)? */
int shg_format_rotations(shg_format f);

/* Format by name ("json", ...); returns 0 for an unknown name. */
int shg_format_parse(const char *name, shg_format *f);
/* The name of format f ("json"), NULL past the last: for (i = 0;
 * shg_format_name(i); i++) lists them all. */
const char *shg_format_name(int f);
/* The media type of a format, e.g. "application/json". */
const char *shg_format_mime(shg_format f);

/* Output options: the avatar rig (NULL: shigusa's own, core/rig.h), the
 * hand (right, or left: mirrored, the left hand's own angles in the angle
 * formats), the BVH unit as a scale from millimetres. */
typedef struct {
    const shg_rig *rig;
    int hand;
    double bvh_scale; /* 0.001 (m, the default), 0.1 (cm), 1 (mm) */
    const char *warnings; /* JSON array text for the JSON format's "warnings", or NULL */
} shg_output_opts;
void shg_output_default(shg_output_opts *o);

/* The warnings of r (labels too short to reach their shapes) after those
 * of also (a JSON array, or NULL), as a new JSON array; NULL when there
 * are none. */
char *shg_result_warnings(const shg_synth_result *r, const char *also);

/* A stream's parts: the head (r: the plan or the result; its segments),
 * n frames from frame number `first` (x: n x 45; mirrored for the left
 * hand), the tail (r's warnings after also's, as shg_result_warnings). */
shg_status shg_stream_head(const shg_synth_result *r, const char *model_version, shg_format f,
                           shg_dbuf *out);
shg_status shg_stream_frames(const double *x, int n, long first, double fps, shg_format f,
                             int precision, int hand, shg_dbuf *out);
shg_status shg_stream_tail(const shg_synth_result *r, const char *also, shg_format f,
                           shg_dbuf *out);

/* Append r in format f.  SHG_EINVAL for pdf when r has no pdfs. */
shg_status shg_result_write(const shg_synth_result *r, const char *model_version, shg_format f,
                            int precision, shg_dbuf *out);
shg_status shg_result_write_ex(const shg_synth_result *r, const char *model_version, shg_format f,
                               int precision, const shg_output_opts *oo, shg_dbuf *out);
/* Both hands (hand "both"): glb, one file, wrists 0.2 m apart on X (the
 * right at -0.1 m); json, the right hand's answer with the left hand's
 * own ({frames, seconds, warnings, segments, angles} mirrored) in
 * "left"; csv and f32, 90 columns a frame (the right hand's 45, then
 * left_ and the left hand's own 45); quat and quat-f32, 30 joints (the
 * rig's right, then left, bones).  The rows run as long as the longer
 * hand, the shorter held in its last pose.  SHG_EINVAL for another format.
 * _ex with the model version (json) and precision; without, 4. */
shg_status shg_result_write_both_ex(const shg_synth_result *right, const shg_synth_result *left,
                                    const char *model_version, shg_format f, int precision,
                                    const shg_output_opts *oo, shg_dbuf *out);
shg_status shg_result_write_both(const shg_synth_result *right, const shg_synth_result *left,
                                 shg_format f, const shg_output_opts *oo, shg_dbuf *out);

#endif
