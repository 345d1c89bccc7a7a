/* dir.c - the directory store: crash-safe corpus and model storage in
 * the state directory (see store.h).  long-file:
 * the corpus, its index, the models and their pointers share one
 * lock and one discipline of atomic writes, so they stay together. */
#include "backend.h"
#include "common.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "digest.h"
#include "fileio.h"

#define UPLOAD_CAP ((size_t)1 << 30)

typedef struct {
    char id[SHG_ID_MAX];
    int frames;
    double fps, seconds;
    size_t size;
    uint64_t digest;   /* FNV-1a 64 of the file's bytes */
    char *labels_json; /* {"g":3,...} */
} entry;

typedef struct dir_store dir_store;
struct dir_store {
    shg_store base; /* first: a shg_store * is a dir_store * */
    pthread_mutex_t mu;
    char dir[1024], corpus[1100], models[1100];
    entry *e;
    int n, cap;
    int quarantined; /* stored files that no longer validate, moved aside at open */
    int reparsed;    /* recordings parsed at open (not taken from the index) */
};

static const char *dir_dir(const shg_store *b_)
{
    const dir_store *s = (const dir_store *)b_;
    return s->dir;
}

static int dir_quarantined(const shg_store *b_)
{
    const dir_store *s = (const dir_store *)b_;
    return s->quarantined;
}

static int dir_reparsed(const shg_store *b_)
{
    const dir_store *s = (const dir_store *)b_;
    return s->reparsed;
}

/* Index a recording; labels is its labels_json (taken over on success). */
static int add_entry(dir_store *s, const char *id, int frames, double fps, size_t size,
                     uint64_t digest, char *labels)
{
    if (!labels)
        return 0;
    if (s->n == s->cap) {
        int nc = s->cap ? 2 * s->cap : 64;
        entry *ne = realloc(s->e, (size_t)nc * sizeof *ne);
        if (!ne)
            return 0;
        s->e = ne;
        s->cap = nc;
    }
    entry *e = &s->e[s->n];
    snprintf(e->id, sizeof e->id, "%s", id);
    e->frames = frames;
    e->fps = fps;
    e->seconds = frames / fps;
    e->size = size;
    e->digest = digest;
    e->labels_json = labels;
    s->n++;
    return 1;
}

static int cmp_entry(const void *a, const void *b)
{
    return strcmp(((const entry *)a)->id, ((const entry *)b)->id);
}

/* ---- the index: STATE/index ---------------------------------------------
 * A cache of what opening the store would compute from the recordings
 * (frames, rate, size, label counts), so that a start does not parse the
 * whole corpus again, and the checksum of each file as it was stored.  An
 * entry is used only when its file exists with the same size and the same
 * checksum (FNV-1a 64 of its bytes); a file whose bytes changed in place
 * (a recording is never rewritten) is corrupt and moved aside, not
 * trusted; a file the index does not know is parsed; the index is
 * rewritten atomically after every change (a crash between a change and
 * the rewrite costs one parse at the next start, nothing else).  The
 * header names the format and the validation rules, so a version with
 * stricter rules parses everything once. */
#define INDEX_HEADER "shigusa-index-2 rules-2\n"

typedef struct {
    entry *e;
    int n;
} idx_list;

static void idx_free(idx_list *x)
{
    for (int i = 0; i < x->n; i++)
        free(x->e[i].labels_json);
    free(x->e);
    x->e = NULL;
    x->n = 0;
}

static int cmp_entry(const void *a, const void *b);

static void idx_read(dir_store *s, idx_list *x)
{
    char p[1200], *data = NULL;
    size_t len = 0;
    snprintf(p, sizeof p, "%s/index", s->dir);
    if (shg_file_read(p, (size_t)1 << 30, &data, &len, NULL))
        return;
    size_t hl = strlen(INDEX_HEADER);
    if (len < hl || memcmp(data, INDEX_HEADER, hl)) {
        free(data);
        return;
    }
    int cap = 0;
    for (char *line = data + hl, *nl; line < data + len && (nl = strchr(line, '\n')); line = nl + 1) {
        *nl = '\0';
        char id[SHG_ID_MAX];
        int frames, off = -1;
        double fps;
        unsigned long long size, digest;
        if (sscanf(line, "%31s %d %lf %llu %16llx %n", id, &frames, &fps, &size, &digest, &off) !=
                5 ||
            off < 0)
            continue;
        const char *labels = line + off; /* the rest of the line: {"g":3,...} */
        size_t ll = strlen(labels);
        if (!shg_store_valid_id(id) || frames < 1 || !(fps >= SHG_FPS_MIN && fps <= SHG_FPS_MAX) ||
            ll < 2 || labels[0] != '{' || labels[ll - 1] != '}' || strchr(labels, ' '))
            continue; /* a line that does not read is as good as absent */
        if (x->n == cap) {
            int nc = cap ? 2 * cap : 64;
            entry *ne = realloc(x->e, (size_t)nc * sizeof *ne);
            if (!ne)
                break;
            x->e = ne;
            cap = nc;
        }
        entry *e = &x->e[x->n];
        snprintf(e->id, sizeof e->id, "%s", id);
        e->frames = frames;
        e->fps = fps;
        e->seconds = frames / fps;
        e->size = (size_t)size;
        e->digest = (uint64_t)digest;
        if (!(e->labels_json = strdup(labels)))
            break;
        x->n++;
    }
    free(data);
    if (x->n > 1)
        qsort(x->e, (size_t)x->n, sizeof *x->e, cmp_entry);
}

static const entry *idx_find(const idx_list *x, const char *id)
{
    entry key;
    snprintf(key.id, sizeof key.id, "%s", id);
    return x->n ? bsearch(&key, x->e, (size_t)x->n, sizeof *x->e, cmp_entry) : NULL;
}

/* Rewrite STATE/index from the in-memory entries (the caller holds the
 * lock, or owns the store alone).  A failure leaves the old index, which
 * the next start corrects. */
static void index_write(dir_store *s)
{
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 30);
    shg_dbuf_puts(&b, INDEX_HEADER);
    for (int i = 0; i < s->n; i++)
        shg_dbuf_printf(&b, "%s %d %.17g %zu %016llx %s\n", s->e[i].id, s->e[i].frames,
                        s->e[i].fps, s->e[i].size, (unsigned long long)s->e[i].digest,
                        s->e[i].labels_json);
    char p[1200];
    snprintf(p, sizeof p, "%s/index", s->dir);
    if (!b.status)
        shg_file_write_atomic(p, b.data, b.len, NULL);
    shg_dbuf_clear(&b);
}

static const shg_store_ops dir_ops;
static void dir_close(shg_store *b_);

shg_status shg_store_dir_open(const char *dir, shg_store **out, shg_err *err)
{
    *out = NULL;
    dir_store *s = calloc(1, sizeof *s);
    if (!s)
        return shg_errf(err, SHG_ENOMEM, "out of memory");
    s->base.ops = &dir_ops;
    pthread_mutex_init(&s->mu, NULL);
    snprintf(s->dir, sizeof s->dir, "%s", dir);
    snprintf(s->corpus, sizeof s->corpus, "%s/corpus", dir);
    snprintf(s->models, sizeof s->models, "%s/models", dir);
    shg_status st = shg_mkdirs(s->corpus, err);
    if (!st)
        st = shg_mkdirs(s->models, err);
    if (st) {
        dir_close(&s->base);
        return st;
    }
    /* temporaries of an interrupted write are garbage */
    shg_dir_clean_tmp(s->dir);
    shg_dir_clean_tmp(s->corpus);
    shg_dir_clean_tmp(s->models);
    idx_list idx = {0};
    idx_read(s, &idx);
    int reparsed = 0;
    DIR *d = opendir(s->corpus);
    struct dirent *de;
    while (d && (de = readdir(d))) {
        size_t n = strlen(de->d_name);
        if (de->d_name[0] == '.' || n < 6 || strcmp(de->d_name + n - 5, ".json"))
            continue;
        char id[SHG_ID_MAX], path[1400];
        if (n - 5 >= sizeof id)
            continue;
        snprintf(id, sizeof id, "%.*s", (int)(n - 5), de->d_name);
        if (!shg_store_valid_id(id))
            continue;
        snprintf(path, sizeof path, "%s/%s", s->corpus, de->d_name);
        char *data = NULL;
        size_t len = 0;
        shg_err e;
        shg_err_clear(&e);
        shg_status rst = shg_file_read(path, UPLOAD_CAP * 2, &data, &len, &e);
        uint64_t digest = rst ? 0 : shg_fnv1a64(SHG_FNV1A64_INIT, data, len);
        /* known to the index with the same bytes: no need to parse it again */
        const entry *known = idx_find(&idx, id);
        if (!rst && known && len == known->size && digest == known->digest &&
            (s->n == 0 || known->fps == s->e[0].fps)) {
            free(data);
            char *lj = strdup(known->labels_json);
            if (!add_entry(s, id, known->frames, known->fps, known->size, digest, lj)) {
                free(lj);
                closedir(d);
                idx_free(&idx);
                dir_close(&s->base);
                return shg_errf(err, SHG_ENOMEM, "out of memory indexing the corpus");
            }
            continue;
        }
        shg_recording *r = NULL;
        /* the same size, other bytes: changed in place (a recording is never
         * rewritten), so corrupt even if it still parses */
        int changed = !rst && known && len == known->size && digest != known->digest;
        if (!rst && !changed) {
            reparsed++;
            rst = shg_recording_parse(data, len, NULL, &r, &e);
        }
        free(data);
        if (rst || changed || (s->n > 0 && r->fps != s->e[0].fps)) {
            /* files are never partial: this one was stored by an older,
             * laxer version (an angle of 1e155, fps 1e-300), at another
             * rate, or changed since; it would poison every training, so it
             * is moved aside */
            shg_recording_free(r);
            char q[1400], qp[1700];
            snprintf(q, sizeof q, "%s/quarantine", s->dir);
            snprintf(qp, sizeof qp, "%s/%s", q, de->d_name);
            if (shg_mkdirs(q, NULL) == SHG_OK && rename(path, qp) == 0)
                s->quarantined++;
            continue;
        }
        int ok = add_entry(s, id, r->nframes, r->fps, len, digest, shg_store_labels_json(r));
        shg_recording_free(r);
        if (!ok) {
            closedir(d);
            idx_free(&idx);
            dir_close(&s->base);
            return shg_errf(err, SHG_ENOMEM, "out of memory indexing the corpus");
        }
    }
    if (d)
        closedir(d);
    if (s->n > 1)
        qsort(s->e, (size_t)s->n, sizeof *s->e, cmp_entry);
    s->reparsed = reparsed;
    if (reparsed || idx.n != s->n)
        index_write(s); /* under no lock: the store is not shared yet */
    idx_free(&idx);
    *out = &s->base;
    return SHG_OK;
}

static void dir_close(shg_store *b_)
{
    dir_store *s = (dir_store *)b_;
    if (!s)
        return;
    for (int i = 0; i < s->n; i++)
        free(s->e[i].labels_json);
    free(s->e);
    pthread_mutex_destroy(&s->mu);
    free(s);
}

static shg_status dir_add(shg_store *b_, const shg_recording *r, char id[SHG_ID_MAX], size_t *size,
                         shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    shg_status vst = shg_store_check_recording(r, err);
    if (vst)
        return vst;
    shg_dbuf b;
    shg_dbuf_init(&b, UPLOAD_CAP * 2);
    if (shg_recording_to_json(r, 6, &b)) {
        shg_dbuf_clear(&b);
        return shg_errf(err, SHG_ENOMEM, "out of memory storing the recording");
    }
    char path[1400];
    char *labels = shg_store_labels_json(r); /* outside the lock: other requests go on */
    pthread_mutex_lock(&s->mu);
    shg_status st = SHG_OK;
    if (s->n > 0 && r->fps != s->e[0].fps)
        st = shg_errf(err, SHG_EINVAL,
                      "the corpus is at %g fps and this recording at %g; a model is trained at "
                      "one frame rate: resample the recording to %g fps",
                      s->e[0].fps, r->fps, s->e[0].fps);
    for (int tries = 0; !st; tries++) {
        shg_store_new_id(id);
        snprintf(path, sizeof path, "%s/%s.json", s->corpus, id);
        if (access(path, F_OK) != 0)
            break;
        if (tries == 10) /* never overwrite a recording */
            st = shg_errf(err, SHG_EIO, "no free recording id after 10 tries");
    }
    if (!st)
        st = shg_file_write_atomic(path, b.data, b.len, err);
    if (!st) {
        if (add_entry(s, id, r->nframes, r->fps, b.len, shg_fnv1a64(SHG_FNV1A64_INIT, b.data, b.len),
                      labels)) {
            labels = NULL;
        } else {
            unlink(path);
            st = shg_errf(err, SHG_ENOMEM, "out of memory");
        }
    }
    free(labels);
    if (!st && s->n > 1)
        qsort(s->e, (size_t)s->n, sizeof *s->e, cmp_entry);
    if (!st)
        index_write(s);
    pthread_mutex_unlock(&s->mu);
    *size = b.len;
    shg_dbuf_clear(&b);
    return st;
}

static shg_status dir_list(shg_store *b_, shg_dbuf *out)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    shg_dbuf_printf(out, "{\"count\":%d,\"recordings\":[", s->n);
    for (int i = 0; i < s->n; i++)
        shg_dbuf_printf(out,
                        "%s{\"id\":\"%s\",\"frames\":%d,\"seconds\":%.3f,\"labels\":%s,\"size\":%zu}",
                        i ? "," : "", s->e[i].id, s->e[i].frames, s->e[i].seconds,
                        s->e[i].labels_json, s->e[i].size);
    pthread_mutex_unlock(&s->mu);
    return shg_dbuf_puts(out, "]}\n");
}

static int find(dir_store *s, const char *id)
{
    for (int i = 0; i < s->n; i++)
        if (!strcmp(s->e[i].id, id))
            return i;
    return -1;
}

static int dir_has(shg_store *b_, const char *id)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    int ok = shg_store_valid_id(id) && find(s, id) >= 0;
    pthread_mutex_unlock(&s->mu);
    return ok;
}

static int dir_count(shg_store *b_)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    int n = s->n;
    pthread_mutex_unlock(&s->mu);
    return n;
}

/* The file of recording id into path (1400 bytes), or SHG_ENOTFOUND. */
static shg_status recording_path(dir_store *s, const char *id, char *path, shg_err *err)
{
    if (!shg_store_valid_id(id))
        return shg_errf(err, SHG_ENOTFOUND, "no recording with that id");
    pthread_mutex_lock(&s->mu);
    int i = find(s, id);
    pthread_mutex_unlock(&s->mu);
    if (i < 0)
        return shg_errf(err, SHG_ENOTFOUND, "no recording '%s'", id);
    snprintf(path, 1400, "%s/%s.json", s->corpus, id);
    return SHG_OK;
}

static shg_status dir_get(shg_store *b_, const char *id, char **data, size_t *len, shg_err *err)
{
    *data = NULL;
    char path[1400];
    shg_status st = recording_path((dir_store *)b_, id, path, err);
    return st ? st : shg_file_read(path, UPLOAD_CAP * 2, data, len, err);
}

static shg_status dir_open_file(shg_store *b_, const char *id, int *fd, uint64_t *size,
                                shg_err *err)
{
    char path[1400];
    shg_status rs = recording_path((dir_store *)b_, id, path, err);
    if (rs)
        return rs;
    /* the file is replaced by rename and removed by unlink, never written
     * in place: the open file keeps the bytes it had */
    int f = open(path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (f < 0 || fstat(f, &st) != 0) {
        int e = errno;
        if (f >= 0)
            close(f);
        return shg_errf(err, e == ENOENT ? SHG_ENOTFOUND : SHG_EIO, "cannot open %s: %s", id,
                        strerror(e));
    }
    *fd = f;
    *size = (uint64_t)st.st_size;
    return SHG_OK;
}

static shg_status dir_delete(shg_store *b_, const char *id, shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    if (!shg_store_valid_id(id))
        return shg_errf(err, SHG_ENOTFOUND, "no recording with that id");
    char path[1400];
    snprintf(path, sizeof path, "%s/%s.json", s->corpus, id);
    pthread_mutex_lock(&s->mu);
    int i = find(s, id);
    shg_status st = SHG_OK;
    if (i < 0) {
        st = shg_errf(err, SHG_ENOTFOUND, "no recording '%s'", id);
    } else if (unlink(path) != 0) {
        st = shg_errf(err, SHG_EIO, "cannot delete %s: %s", id, strerror(errno));
    } else {
        int dfd = open(s->corpus, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (dfd >= 0) {
            fsync(dfd);
            close(dfd);
        }
        free(s->e[i].labels_json);
        if (i + 1 < s->n)
            memmove(&s->e[i], &s->e[i + 1], (size_t)(s->n - i - 1) * sizeof *s->e);
        s->n--;
        index_write(s);
    }
    pthread_mutex_unlock(&s->mu);
    return st;
}

static shg_status dir_load(shg_store *b_, const char *const *ids, int n, const atomic_int *cancel,
                          shg_recording ***recs, int *count, shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    *recs = NULL;
    *count = 0;
    pthread_mutex_lock(&s->mu);
    int total = n > 0 ? n : s->n;
    char (*list)[SHG_ID_MAX] = calloc((size_t)(total ? total : 1), SHG_ID_MAX);
    shg_status st = SHG_OK;
    if (!list)
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
    for (int i = 0; !st && i < total; i++) {
        const char *id = n > 0 ? ids[i] : s->e[i].id;
        if (!shg_store_valid_id(id) || find(s, id) < 0)
            st = shg_errf(err, SHG_ENOTFOUND, "no recording '%.40s' in the corpus", id);
        else
            snprintf(list[i], SHG_ID_MAX, "%s", id);
    }
    pthread_mutex_unlock(&s->mu);
    if (!st && total == 0)
        st = shg_errf(err, SHG_EINVAL, "the corpus is empty: upload recordings first");
    shg_recording **r = NULL;
    if (!st && !(r = calloc((size_t)total, sizeof *r)))
        st = shg_errf(err, SHG_ENOMEM, "out of memory");
    for (int i = 0; !st && i < total; i++) {
        if (cancel && atomic_load(cancel)) {
            st = shg_errf(err, SHG_ECANCELED, "training cancelled");
            break;
        }
        char path[1400];
        snprintf(path, sizeof path, "%s/%s.json", s->corpus, list[i]);
        st = shg_recording_load(path, NULL, &r[i], err);
    }
    free(list);
    if (st) {
        shg_store_free_recordings(r, total);
        return st;
    }
    *recs = r;
    *count = total;
    return SHG_OK;
}

static shg_status dir_save_model(shg_store *b_, const shg_model *m, char *path, size_t cap,
                                shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    snprintf(path, cap, "%s/%s.shg", s->models, shg_model_version(m));
    return shg_model_save(m, path, err);
}

static int read_pointer(dir_store *s, const char *name, char *path, size_t cap)
{
    char p[1200], *data = NULL;
    size_t len = 0;
    snprintf(p, sizeof p, "%s/%s", s->dir, name);
    shg_err e;
    if (shg_file_read(p, 4096, &data, &len, &e))
        return 0;
    while (len && (data[len - 1] == '\n' || data[len - 1] == ' '))
        data[--len] = '\0';
    int ok = len > 0 && !strchr(data, '/') && data[0] != '.';
    if (ok)
        snprintf(path, cap, "%s/%s", s->models, data);
    free(data);
    return ok;
}

static shg_status write_pointer(dir_store *s, const char *name, const char *file, shg_err *err)
{
    char p[1200], line[300];
    snprintf(p, sizeof p, "%s/%s", s->dir, name);
    int n = snprintf(line, sizeof line, "%s\n", file);
    return shg_file_write_atomic(p, line, (size_t)n, err);
}

static int dir_current(shg_store *b_, char *path, size_t cap)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    int ok = read_pointer(s, "current", path, cap);
    pthread_mutex_unlock(&s->mu);
    return ok;
}

static int dir_previous(shg_store *b_, char *path, size_t cap)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    int ok = read_pointer(s, "previous", path, cap);
    pthread_mutex_unlock(&s->mu);
    return ok;
}

static const char *base(const char *path)
{
    const char *b = strrchr(path, '/');
    return b ? b + 1 : path;
}

/* path current, the current one previous (s->mu held) */
static shg_status set_current_locked(dir_store *s, const char *path, shg_err *err)
{
    char cur[1400];
    shg_status st = SHG_OK;
    /* previous first: a crash between the two writes leaves current as it
     * was, with previous already pointing at it */
    if (read_pointer(s, "current", cur, sizeof cur) && strcmp(base(cur), base(path)))
        st = write_pointer(s, "previous", base(cur), err);
    if (!st)
        st = write_pointer(s, "current", base(path), err);
    return st;
}

static shg_status dir_set_current(shg_store *b_, const char *path, shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    shg_status st = set_current_locked(s, path, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

static shg_status dir_rollback(shg_store *b_, shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    char cur[1400], prev[1400];
    pthread_mutex_lock(&s->mu);
    shg_status st = SHG_OK;
    int hc = read_pointer(s, "current", cur, sizeof cur);
    if (!read_pointer(s, "previous", prev, sizeof prev))
        st = shg_errf(err, SHG_ENOTFOUND, "there is no previous model to roll back to");
    else {
        st = write_pointer(s, "current", base(prev), err);
        if (!st && hc)
            st = write_pointer(s, "previous", base(cur), err);
    }
    pthread_mutex_unlock(&s->mu);
    return st;
}

static int created_newest_first(const void *a, const void *b)
{
    const shg_store_model *x = a, *y = b;
    return (y->created > x->created) - (y->created < x->created);
}

/* models/VERSION.shg, each with its file's time and size, newest first
 * (s->mu held) */
static shg_status models_locked(dir_store *s, shg_store_model **list, int *n, shg_err *err)
{
    char cur[1400] = "", prev[1400] = "";
    *list = NULL;
    *n = 0;
    read_pointer(s, "current", cur, sizeof cur);
    read_pointer(s, "previous", prev, sizeof prev);
    DIR *d = opendir(s->models);
    shg_store_model *m = NULL;
    int cnt = 0, cap = 0;
    shg_status st = d ? SHG_OK : shg_errf(err, SHG_EIO, "cannot read %s", s->models);
    struct dirent *de;
    while (!st && (de = readdir(d))) {
        char v[17], path[1400];
        struct stat sb;
        if (!shg_store_version_of(de->d_name, v))
            continue;
        snprintf(path, sizeof path, "%s/%s", s->models, de->d_name);
        if (stat(path, &sb) || !S_ISREG(sb.st_mode))
            continue;
        if (cnt == cap) {
            int nc = cap ? 2 * cap : 16;
            shg_store_model *nm = realloc(m, (size_t)nc * sizeof *nm);
            if (!nm) {
                st = shg_errf(err, SHG_ENOMEM, "out of memory");
                break;
            }
            m = nm;
            cap = nc;
        }
        shg_store_model *e = &m[cnt++];
        memset(e, 0, sizeof *e);
        memcpy(e->version, v, sizeof e->version);
        e->created = (double)sb.st_mtim.tv_sec + sb.st_mtim.tv_nsec * 1e-9;
        e->size = (long long)sb.st_size;
        e->current = !strcmp(path, cur);
        e->previous = !strcmp(path, prev);
    }
    if (d)
        closedir(d);
    if (st) {
        free(m);
        return st;
    }
    if (cnt > 1)
        qsort(m, (size_t)cnt, sizeof *m, created_newest_first);
    *list = m;
    *n = cnt;
    return SHG_OK;
}

static shg_status dir_models(shg_store *b_, shg_store_model **list, int *n, shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    pthread_mutex_lock(&s->mu);
    shg_status st = models_locked(s, list, n, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

/* Beyond the `keep` newest, never the current or the previous one: under
 * the lock an activation also takes, so that nothing it makes current is
 * deleted. */
static int dir_prune(shg_store *b_, int keep)
{
    dir_store *s = (dir_store *)b_;
    shg_store_model *m = NULL;
    int n = 0, kept = 0, removed = 0;
    shg_err e;
    pthread_mutex_lock(&s->mu);
    if (models_locked(s, &m, &n, &e) == SHG_OK)
        for (int i = 0; i < n; i++) {
            if (m[i].current || m[i].previous || kept++ < keep)
                continue;
            char path[1400];
            snprintf(path, sizeof path, "%s/%s.shg", s->models, m[i].version);
            removed += unlink(path) == 0;
        }
    pthread_mutex_unlock(&s->mu);
    free(m);
    return removed;
}

static shg_status dir_model_file(shg_store *b_, const char *version, char *path, size_t cap,
                                 shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    if (!shg_store_valid_version(version))
        return shg_errf(err, SHG_ENOTFOUND, "no model '%.40s' in the store", version);
    snprintf(path, cap, "%s/%s.shg", s->models, version);
    if (access(path, R_OK))
        return shg_errf(err, SHG_ENOTFOUND, "no model %s in the store", version);
    return SHG_OK;
}

/* under the lock: no prune deletes the file between the check and the pointer */
static shg_status dir_activate(shg_store *b_, const char *version, shg_err *err)
{
    dir_store *s = (dir_store *)b_;
    char path[1400];
    pthread_mutex_lock(&s->mu);
    shg_status st = dir_model_file(b_, version, path, sizeof path, err);
    if (!st)
        st = set_current_locked(s, path, err);
    pthread_mutex_unlock(&s->mu);
    return st;
}

/* The same steps the daemon always took: the files first, then the
 * pointers (a crash in between leaves the old current in place). */
static shg_status dir_commit_model(shg_store *b_, const char *path, const shg_model *base,
                                   const char *job, const char *owner, shg_err *err)
{
    (void)job;
    (void)owner;
    shg_status st = SHG_OK;
    char cur[1400], opath[1400];
    if (base && !dir_current(b_, cur, sizeof cur)) {
        st = dir_save_model(b_, base, opath, sizeof opath, err);
        if (!st)
            st = dir_set_current(b_, opath, err);
    }
    if (!st)
        st = dir_set_current(b_, path, err);
    return st;
}

static const shg_store_ops dir_ops = {
    .kind = "directory",
    .shared = 0,
    .close = dir_close,
    .dir = dir_dir,
    .quarantined = dir_quarantined,
    .reparsed = dir_reparsed,
    .add = dir_add,
    .list = dir_list,
    .get = dir_get,
    .open_file = dir_open_file,
    .del = dir_delete,
    .load = dir_load,
    .has = dir_has,
    .count = dir_count,
    .save_model = dir_save_model,
    .set_current = dir_set_current,
    .current = dir_current,
    .previous = dir_previous,
    .prune = dir_prune,
    .rollback = dir_rollback,
    .commit_model = dir_commit_model,
    .models = dir_models,
    .model_file = dir_model_file,
    .activate = dir_activate,
};
