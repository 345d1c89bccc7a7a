/* recordings.c - the /v1/recordings resource: the corpus listed, a
 * recording read or deleted by id, and added, as JSON (the corpus format)
 * or as a capture: multipart/form-data with a BVH (or glove rows and their
 * map) and a label track, imported by core's shg_import (docs/import.md)
 * and stored like a JSON recording.  The body is already buffered (and
 * bounded by max_upload_bytes) when this runs; libmicrohttpd's post
 * processor splits a form into parts. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "server_impl.h"

#include "import.h"
#include "log.h"

static enum MHD_Result store_recording(reqctx *c, const shg_recording *r,
                                       const char *import_json);
static void upload_job(reqctx *c);
static enum MHD_Result post_recording(reqctx *c);

/* An upload this large (bytes) parses in the heavy lane (pool.h): about
 * 20 ms of parsing. */
#define UPLOAD_HEAVY (1 << 20)

/* the parts a request may carry */
static const char *const part_names[] = {"bvh",  "glove", "glove_map",    "map", "labels",
                                         "hand", "fps",   "label_format", "tier"};
#define NPARTS ((int)(sizeof part_names / sizeof part_names[0]))

typedef struct {
    shg_dbuf part[NPARTS];
    char filename[NPARTS][128];
    int seen[NPARTS];
    char bad[160]; /* the first problem met, for the 400 */
} form;

static enum MHD_Result on_part(void *cls, enum MHD_ValueKind kind, const char *key,
                               const char *filename, const char *content_type,
                               const char *transfer_encoding, const char *data, uint64_t off,
                               size_t size)
{
    (void)kind, (void)content_type;
    form *f = cls;
    int k = -1;
    for (int i = 0; i < NPARTS && k < 0; i++)
        if (key && !strcmp(key, part_names[i]))
            k = i;
    if (k < 0) {
        snprintf(f->bad, sizeof f->bad, "unknown part '%.60s' (the parts are bvh or glove and "
                 "glove_map, labels, and optionally map, hand, fps, label_format, tier)",
                 key ? key : "");
        return MHD_NO;
    }
    if (transfer_encoding && strcasecmp(transfer_encoding, "binary") &&
        strcasecmp(transfer_encoding, "7bit") && strcasecmp(transfer_encoding, "8bit")) {
        snprintf(f->bad, sizeof f->bad, "part '%s' has Content-Transfer-Encoding %.40s; send it "
                 "as it is (binary)",
                 key, transfer_encoding);
        return MHD_NO;
    }
    if (off == 0 && f->seen[k]++) {
        snprintf(f->bad, sizeof f->bad, "part '%s' is given twice", key);
        return MHD_NO;
    }
    if (off == 0 && filename)
        snprintf(f->filename[k], sizeof f->filename[k], "%s", filename);
    if (size && shg_dbuf_add(&f->part[k], data, size) != SHG_OK) {
        snprintf(f->bad, sizeof f->bad, "part '%s' is too large", key);
        return MHD_NO;
    }
    return MHD_YES;
}

static enum MHD_Result bad_form(reqctx *c, int status, const char *type, const char *title,
                                const char *detail)
{
    return srv_respond_detail(c, status, type, title, detail);
}

/* a part's text, NUL-terminated (the dbuf may be empty) */
static const char *text_of(shg_dbuf *b)
{
    shg_dbuf_add(b, "", 1);
    b->len--;
    return b->data;
}

static enum MHD_Result import_capture(reqctx *c)
{
    form f;
    memset(&f, 0, sizeof f);
    for (int i = 0; i < NPARTS; i++)
        shg_dbuf_init(&f.part[i], (size_t)c->cfg->c.max_upload_bytes);
    enum MHD_Result ret;
    struct MHD_PostProcessor *pp = MHD_create_post_processor(c->conn, 65536, on_part, &f);
    if (!pp) {
        ret = bad_form(c, 400, "bad-multipart", "The form cannot be read",
                       "multipart/form-data needs its boundary parameter in Content-Type (curl "
                       "-F bvh=@take.bvh -F labels=@take.txt sets it)");
        goto done;
    }
    int ok = MHD_post_process(pp, c->body.data ? c->body.data : "", c->body.len) == MHD_YES;
    ok &= MHD_destroy_post_processor(pp) == MHD_YES;
    if (!ok || f.bad[0]) {
        ret = bad_form(c, 400, "bad-multipart", "The form cannot be read",
                       f.bad[0] ? f.bad : "the multipart body is malformed or cut short");
        goto done;
    }
    enum { BVH, GLOVE, GLOVE_MAP, MAP, LABELS, HAND, FPS, LABEL_FORMAT, TIER };
    if (f.seen[BVH] == f.seen[GLOVE] || (f.seen[GLOVE] && !f.seen[GLOVE_MAP]) ||
        (f.seen[GLOVE_MAP] && !f.seen[GLOVE]) || (f.seen[MAP] && !f.seen[BVH])) {
        ret = bad_form(c, 422, "invalid-capture", "The capture is missing",
                       "send one 'bvh' part (with an optional 'map'), or a 'glove' part with its "
                       "'glove_map'");
        goto done;
    }
    if (!f.seen[LABELS]) {
        ret = bad_form(c, 422, "invalid-capture", "The labels are missing",
                       "a corpus recording needs labels: add a 'labels' part (Audacity labels, "
                       "HTK .lab or ELAN .eaf)");
        goto done;
    }
    shg_import_opts o;
    shg_import_default(&o);
    o.max_frames = c->cfg->c.max_frames;
    int in = f.seen[BVH] ? BVH : GLOVE;
    o.input_name = f.filename[in][0] ? f.filename[in] : part_names[in];
    if (f.seen[MAP]) {
        o.map = text_of(&f.part[MAP]);
        o.map_len = f.part[MAP].len;
        o.map_name = f.filename[MAP][0] ? f.filename[MAP] : "map";
    }
    if (f.seen[GLOVE]) {
        o.glove = text_of(&f.part[GLOVE_MAP]);
        o.glove_len = f.part[GLOVE_MAP].len;
        o.glove_name = f.filename[GLOVE_MAP][0] ? f.filename[GLOVE_MAP] : "glove_map";
    }
    o.labels = text_of(&f.part[LABELS]);
    o.labels_len = f.part[LABELS].len;
    o.labels_name = f.filename[LABELS][0] ? f.filename[LABELS] : "labels";
    if (f.seen[HAND]) {
        const char *h = text_of(&f.part[HAND]);
        if (strcmp(h, "right") && strcmp(h, "left")) {
            ret = bad_form(c, 422, "invalid-capture", "Bad field", "hand is right or left");
            goto done;
        }
        o.hand = strcmp(h, "right") ? SHG_HAND_LEFT : SHG_HAND_RIGHT;
    }
    if (f.seen[FPS]) {
        char *end;
        double v = strtod(text_of(&f.part[FPS]), &end);
        if (*end || !(v >= 1 && v <= 1000)) {
            ret = bad_form(c, 422, "invalid-capture", "Bad field", "fps is a number from 1 to 1000");
            goto done;
        }
        o.fps = v;
    }
    if (f.seen[LABEL_FORMAT]) {
        shg_lt_format lf;
        if (!shg_labeltrack_format_named(text_of(&f.part[LABEL_FORMAT]), &lf)) {
            ret = bad_form(c, 422, "invalid-capture", "Bad field",
                           "label_format is audacity, htk or elan");
            goto done;
        }
        o.label_format = (int)lf;
    }
    if (f.seen[TIER])
        o.tier = text_of(&f.part[TIER]);
    shg_err e;
    shg_err_clear(&e);
    shg_recording *r = NULL;
    shg_dbuf rep;
    shg_dbuf_init(&rep, 1 << 20);
    shg_status st =
        shg_import(text_of(&f.part[in]), f.part[in].len, &o, &r, &rep, &e);
    if (st) { /* (the problem writer makes the detail printable ASCII) */
        ret = st == SHG_ELIMIT ? bad_form(c, 413, "recording-too-large",
                                          "The recording is too large", e.msg)
                               : bad_form(c, 422, "invalid-capture", "The capture cannot be "
                                                                     "imported", e.msg);
    } else {
        shg_dbuf_add(&rep, "", 1);
        ret = store_recording(c, r, rep.data);
    }
    shg_dbuf_clear(&rep);
    shg_recording_free(r);
done:
    for (int i = 0; i < NPARTS; i++)
        shg_dbuf_clear(&f.part[i]);
    return ret;
}

/* 404 for /v1/recordings/{id} when the store has no such id. */
static enum MHD_Result no_such_recording(reqctx *c)
{
    shg_problem p;
    shg_problem_set(&p, 404, "not-found", "No such recording", "", "no recording '%s'",
                    c->path + strlen("/v1/recordings/"));
    return srv_respond_problem(c, &p, NULL, NULL);
}

enum MHD_Result srv_route_recordings(reqctx *c)
{
    shg_server *s = c->srv;
    shg_err e;
    shg_err_clear(&e);
    if (c->is_item) {
        if (!strcmp(c->method, "DELETE")) {
            shg_status st = shg_store_delete(s->store, c->item, &e);
            if (st == SHG_ENOTFOUND)
                return no_such_recording(c);
            if (st)
                return srv_store_failed(c, st, "the recording was not deleted");
            return srv_respond(c, 204, NULL, NULL, 0, 0, NULL, NULL);
        }
        /* from its file when the store keeps files (30 readers of a 42 MB
         * recording held 1.26 GB when each was read whole) */
        int fd;
        uint64_t size;
        shg_status st = shg_store_open_file(s->store, c->item, &fd, &size, &e);
        if (st == SHG_OK)
            return srv_respond_fd(c, 200, "application/json", fd, size, NULL, NULL);
        if (st == SHG_ENOTFOUND)
            return no_such_recording(c);
        if (st != SHG_EINVAL)
            return srv_overloaded(c, "the recording could not be read");
        /* a database's bytes, held until the client has read them */
        char *data = NULL;
        size_t len = 0;
        st = shg_store_get(s->store, c->item, &data, &len, &e);
        if (st == SHG_ENOTFOUND)
            return no_such_recording(c);
        if (st)
            return srv_overloaded(c, "the recording could not be read");
        if (!srv_hold_answer(c, len)) {
            free(data);
            return srv_overloaded(c, SRV_ANSWERS_FULL);
        }
        return srv_respond(c, 200, "application/json", data, len, 1, NULL, NULL);
    }
    if (!strcmp(c->method, "GET") || !strcmp(c->method, "HEAD")) {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 26);
        shg_store_list(s->store, &b);
        return srv_respond_json(c, 200, &b, NULL, NULL);
    }
    /* POST: parsed, validated and stored by a worker (upload_job), not on
     * this I/O thread: four large uploads parsed at once froze /healthz */
    c->work = upload_job;
    /* it may wait request_timeout_s for a worker (parses of 64 MB take
     * seconds each, one heavy lane at a time) */
    c->deadline = shg_now() + c->cfg->c.request_timeout_s;
    return srv_submit(c, c->body.len >= UPLOAD_HEAVY);
}

/* POST /v1/recordings on a worker (the srv_respond* answers are kept for
 * the handler: reqctx.deferred). */
static void upload_job(reqctx *c)
{
    /* what parsing it takes besides the body (a recording's frames and
     * its JSON: about 2.5 times the body, docs/daemon.md#memory) counts
     * against the same budget as the bodies, so that imports parsed at
     * once stay within max_buffered_bytes together */
    if (!srv_reserve_body(c, c->body.len / 2 * 5)) {
        srv_overloaded(c, "the server holds too many uploads being parsed at once");
        return;
    }
    (void)post_recording(c);
}

static enum MHD_Result post_recording(reqctx *c)
{
    const char *ctype = MHD_lookup_connection_value(c->conn, MHD_HEADER_KIND, "Content-Type");
    shg_problem p;
    shg_err e;
    shg_err_clear(&e);
    if (ctype && !strncasecmp(ctype, "multipart/form-data", 19))
        return import_capture(c); /* a capture and its labels (above) */
    if (ctype && (!strncasecmp(ctype, "model/x-bvh", 11) ||
                  (!strncasecmp(ctype, "application/octet-stream", 24) && strstr(ctype, "bvh")))) {
        shg_problem_set(&p, 422, "invalid-capture", "The labels are missing", "",
                        "a BVH becomes a corpus recording with its labels: send multipart/form-data "
                        "with a 'bvh' part and a 'labels' part (curl -F bvh=@take.bvh -F "
                        "labels=@take.txt), or import it with 'shigusa import' and POST the JSON");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    if (!shg_content_type_json(ctype)) {
        shg_problem_set(&p, 415, "unsupported-media-type", "The body must be JSON", "",
                        "send the recording as JSON (docs/corpus-format.md) with 'Content-Type: "
                        "application/json', or a capture as multipart/form-data (parts bvh and "
                        "labels; docs/import.md)");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    shg_rec_limits lim = {SHG_DEFAULT_MAX_FRAMES, SHG_DEFAULT_MAX_SEGMENTS};
    shg_recording *r = NULL;
    shg_status st =
        shg_recording_parse(c->body.data ? c->body.data : "", c->body.len, &lim, &r, &e);
    if (st) {
        char d[520];
        size_t k = 0;
        for (const char *q = e.msg; *q && k + 1 < sizeof d; q++)
            d[k++] = ((unsigned char)*q >= 0x20 && (unsigned char)*q < 0x7f) ? *q : '?';
        d[k] = '\0';
        if (st == SHG_EPARSE)
            shg_problem_set(&p, 400, "invalid-json", "The body is not valid JSON", "", "%s", d);
        else if (st == SHG_ELIMIT)
            shg_problem_set(&p, 413, "recording-too-large", "The recording is too large", e.pointer,
                            "%s", d);
        else
            shg_problem_set(&p, 422, "invalid-recording", "The recording is not valid", e.pointer,
                            "%s", d);
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    if (r->nseg == 0) {
        shg_recording_free(r);
        shg_problem_set(&p, 422, "invalid-recording", "The recording is not valid", "/labels",
                        "a corpus recording needs labels");
        return srv_respond_problem(c, &p, NULL, NULL);
    }
    enum MHD_Result ret = store_recording(c, r, NULL);
    shg_recording_free(r);
    return ret;
}

/* Store r in the corpus and answer 201 {id, frames, seconds, segments,
 * size[, import]} (import_json: the import report, or NULL), or the
 * problem. */
static enum MHD_Result store_recording(reqctx *c, const shg_recording *r, const char *import_json)
{
    shg_err e;
    shg_err_clear(&e);
    char id[SHG_ID_MAX], loc[96];
    size_t size = 0;
    shg_status st = shg_store_add(c->srv->store, r, id, &size, &e);
    if (st) {
        if (st == SHG_EINVAL) { /* the store's own check (a pointer), or another rate */
            shg_problem p;
            if (e.pointer[0])
                shg_problem_set(&p, 422, "invalid-recording", "The recording is not valid",
                                e.pointer, "%s", e.msg);
            else
                shg_problem_set(&p, 422, "invalid-recording",
                                "The recording does not fit the corpus", "/fps", "%s", e.msg);
            return srv_respond_problem(c, &p, NULL, NULL);
        }
        shg_log(3, "cannot store a recording: %s", e.msg);
        return srv_store_failed(c, st, "the recording was not stored");
    }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 22);
    shg_dbuf_printf(&b, "{\"id\":\"%s\",\"frames\":%d,\"seconds\":%.3f,\"segments\":%d,\"size\":%zu",
                    id, r->nframes, r->nframes / r->fps, r->nseg, size);
    if (import_json)
        shg_dbuf_printf(&b, ",\"import\":%s", import_json);
    shg_dbuf_puts(&b, "}\n");
    snprintf(loc, sizeof loc, "/v1/recordings/%s", id);
    return srv_respond_json(c, 201, &b, MHD_HTTP_HEADER_LOCATION, loc);
}
