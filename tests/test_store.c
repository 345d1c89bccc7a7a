/* test_store.c - the store contract (daemon/store.h), one table of tests run
 * against both stores: the directory store in a temporary directory and the
 * PostgreSQL store on a PostgreSQL started here for the purpose (initdb as
 * an unprivileged user, unix socket only; tests/pg_util.shinc).  Then what
 * only a shared store does: jobs, leases, notifications, the schema's
 * version, an unreachable database.  Without PostgreSQL's binaries the
 * PostgreSQL half is skipped, with the reason. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "fileio.h"
#include "log.h"
#include "model.h"
#include "store.h"
#include "train_util.h"

static char tmp[256];
static char pgdir[300], pgconn[600];
static int have_pg = -1; /* unknown, 0 none (why in pg_why), 1 running */
static char pg_why[640];
static shg_model *models[3]; /* three different models, trained once */

static int sh(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int sh(const char *fmt, ...)
{
    char cmd[2000];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    return system(cmd);
}

static void pg_psql(const char *db, const char *sql)
{
    sh("psql -X -q -A -t -h %s/sock -U shigusa -d %s -c \"%s\" >/dev/null 2>&1", pgdir, db, sql);
}

static int pg_ensure(void)
{
    if (have_pg >= 0)
        return have_pg;
    have_pg = 0;
    snprintf(pgdir, sizeof pgdir, "%s/pg", tmp);
    char cmd[1200];
    snprintf(cmd, sizeof cmd,
             "sh -c '. tests/pg_util.shinc; pg_find || { echo \"NOPG $PG_WHY\"; exit 0; }; "
             "pg_start %s >%s.log 2>&1 || { echo FAILED; exit 0; }; echo \"$PGCONN\"'",
             pgdir, pgdir);
    FILE *p = popen(cmd, "r");
    char line[600] = "";
    if (p) {
        if (!fgets(line, sizeof line, p))
            line[0] = '\0';
        pclose(p);
    }
    line[strcspn(line, "\n")] = '\0';
    if (!strncmp(line, "NOPG ", 5)) {
        snprintf(pg_why, sizeof pg_why, "%s", line + 5);
    } else if (!line[0] || !strcmp(line, "FAILED")) {
        snprintf(pg_why, sizeof pg_why, "PostgreSQL did not start (its log is above)");
        sh("cat %s.log >&2", pgdir);
        have_pg = -2; /* a failure, not a skip */
    } else {
        snprintf(pgconn, sizeof pgconn, "%s", line);
        have_pg = 1;
    }
    return have_pg;
}

static void pg_shutdown(void)
{
    if (have_pg == 1)
        sh("sh -c '. tests/pg_util.shinc; pg_find; PGDIR=%s; pg_stop'", pgdir);
}

static int kind_pg; /* the store the contract runs on: 0 directory, 1 PostgreSQL */
static int instance;

/* A new, empty store of the kind under test; its cache/state in a new dir. */
static shg_store *fresh(char *dir, size_t cap)
{
    snprintf(dir, cap, "%s/s%d", tmp, instance++);
    shg_store *s = NULL;
    shg_err e;
    shg_err_clear(&e);
    if (kind_pg) {
        /* an empty database per store */
        char db[40];
        snprintf(db, sizeof db, "t%d", instance);
        char sql[80];
        snprintf(sql, sizeof sql, "CREATE DATABASE %s", db);
        pg_psql("postgres", sql);
        char conn[800];
        snprintf(conn, sizeof conn, "%s", pgconn);
        char *d = strstr(conn, "dbname=shigusa");
        if (d)
            snprintf(d, sizeof conn - (size_t)(d - conn), "dbname=%s user=shigusa", db);
        CHECK(shg_store_open(conn, NULL, dir, &s, &e) == SHG_OK, "open: %s", e.msg);
    } else {
        CHECK(shg_store_open("", NULL, dir, &s, &e) == SHG_OK, "open: %s", e.msg);
    }
    return s;
}

/* Reopen: the same database (PostgreSQL; a new, empty cache) or directory. */
static shg_store *reopen(shg_store *old, const char *dir, char *ndir, size_t cap)
{
    char conn[800] = "";
    int db = instance;
    shg_store_close(old);
    shg_store *s = NULL;
    shg_err e;
    shg_err_clear(&e);
    if (kind_pg) {
        snprintf(ndir, cap, "%s/s%d-again", tmp, instance);
        snprintf(conn, sizeof conn, "%s", pgconn);
        char *d = strstr(conn, "dbname=shigusa");
        if (d)
            snprintf(d, sizeof conn - (size_t)(d - conn), "dbname=t%d user=shigusa", db);
        CHECK(shg_store_open(conn, NULL, ndir, &s, &e) == SHG_OK, "reopen: %s", e.msg);
    } else {
        snprintf(ndir, cap, "%s", dir);
        CHECK(shg_store_open("", NULL, ndir, &s, &e) == SHG_OK, "reopen: %s", e.msg);
    }
    return s;
}

static int skip_kind(void)
{
    if (!kind_pg)
        return 0;
    int h = pg_ensure();
    if (h == 1)
        return 0;
    if (h == -2)
        CHECK(0, "%s", pg_why);
    else
        CHECK_SKIP("%s", pg_why);
    return 1;
}

static shg_recording *rec(uint64_t seed)
{
    return util_train_recording(seed, 5);
}

/* ---- the contract: every store ----------------------------------------- */

static void empty_store(void)
{
    if (skip_kind())
        return;
    char dir[300], path[1400];
    shg_store *s = fresh(dir, sizeof dir);
    if (!s)
        return;
    shg_err e;
    CHECK(shg_store_count(s) == 0, "count %d", shg_store_count(s));
    CHECK(shg_store_up(s), "up");
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    CHECK(shg_store_list(s, &b) == SHG_OK && !strcmp(b.data, "{\"count\":0,\"recordings\":[]}\n"),
          "list '%s'", b.data);
    shg_dbuf_clear(&b);
    CHECK(!shg_store_current(s, path, sizeof path), "no current");
    CHECK(!shg_store_previous(s, path, sizeof path), "no previous");
    char *data = NULL;
    size_t len = 0;
    CHECK(shg_store_get(s, "rec-0000000000000000", &data, &len, &e) == SHG_ENOTFOUND, "get");
    CHECK(shg_store_get(s, "../etc/passwd", &data, &len, &e) == SHG_ENOTFOUND, "bad id");
    CHECK(shg_store_delete(s, "rec-0000000000000000", &e) == SHG_ENOTFOUND, "delete");
    CHECK(!shg_store_has(s, "rec-0000000000000000"), "has");
    CHECK(shg_store_rollback(s, &e) == SHG_ENOTFOUND, "rollback without previous");
    shg_recording **r = NULL;
    int n = -1;
    CHECK(shg_store_load(s, NULL, 0, NULL, &r, &n, &e) == SHG_EINVAL, "load of an empty corpus");
    shg_store_close(s);
}

static void recordings(void)
{
    if (skip_kind())
        return;
    char dir[300], ndir[300];
    shg_store *s = fresh(dir, sizeof dir);
    if (!s)
        return;
    shg_err e;
    shg_err_clear(&e);
    shg_recording *a = rec(1), *b2 = rec(2);
    char ida[SHG_ID_MAX], idb[SHG_ID_MAX];
    size_t sa = 0, sb = 0;
    CHECK(shg_store_add(s, a, ida, &sa, &e) == SHG_OK, "add: %s", e.msg);
    CHECK(shg_store_add(s, b2, idb, &sb, &e) == SHG_OK, "add: %s", e.msg);
    CHECK(strcmp(ida, idb) && !strncmp(ida, "rec-", 4) && strlen(ida) == 20, "ids %s %s", ida,
          idb);
    CHECK(sa > 1000 && sb > 1000, "sizes %zu %zu", sa, sb);
    CHECK(shg_store_count(s) == 2 && shg_store_has(s, ida) && shg_store_has(s, idb), "count");
    /* another frame rate does not join the corpus */
    shg_recording *odd = rec(3);
    odd->fps = 60;
    char idc[SHG_ID_MAX];
    size_t sc;
    CHECK(shg_store_add(s, odd, idc, &sc, &e) == SHG_EINVAL && strstr(e.msg, "fps"), "fps: %s",
          e.msg);
    shg_recording_free(odd);
    CHECK(shg_store_count(s) == 2, "still 2");
    /* #31.4: whatever path a recording came by, a store validates it: a NaN
     * angle (what a rotation of 1e308 imported to) or one out of bounds is
     * not stored */
    static const double poison[] = {NAN, INFINITY, 1e155};
    for (int i = 0; i < 3; i++) {
        shg_recording *x = rec(4);
        x->frames[(size_t)(x->nframes / 2) * SHG_NCHAN + 7] = poison[i];
        shg_err_clear(&e);
        CHECK(shg_store_add(s, x, idc, &sc, &e) == SHG_EINVAL && strstr(e.msg, "not valid"),
              "angle %g: %s", poison[i], e.msg);
        shg_recording_free(x);
    }
    CHECK(shg_store_count(s) == 2, "still 2 after the poisoned ones");
    /* the listing: ids in byte order, the segment counts per label */
    shg_dbuf l;
    shg_dbuf_init(&l, 1 << 20);
    shg_store_list(s, &l);
    const char *first = strcmp(ida, idb) < 0 ? ida : idb, *second = first == ida ? idb : ida;
    char *p1 = strstr(l.data, first), *p2 = strstr(l.data, second);
    CHECK(p1 && p2 && p1 < p2 && strstr(l.data, "\"count\":2"), "list %s", l.data);
    char want[120];
    snprintf(want, sizeof want, "\"frames\":%d,", a->nframes);
    CHECK(strstr(l.data, want) != NULL, "frames of a in %s", l.data);
    shg_dbuf_clear(&l);
    /* the bytes come back and parse to the same recording */
    char *data = NULL;
    size_t len = 0;
    CHECK(shg_store_get(s, ida, &data, &len, &e) == SHG_OK && len == sa, "get %zu", len);
    shg_recording *back = NULL;
    CHECK(data && shg_recording_parse(data, len, NULL, &back, &e) == SHG_OK &&
              back->nframes == a->nframes && back->nseg == a->nseg,
          "parse back");
    if (back)
        CHECK_NEAR(back->frames[777], a->frames[777], 1e-6);
    shg_recording_free(back);
    /* as a file: the same bytes (the directory store), or "keeps no
     * files" (PostgreSQL: the daemon uses get) */
    int fd = -1;
    uint64_t fsize = 0;
    shg_status fst = shg_store_open_file(s, ida, &fd, &fsize, &e);
    if (!strcmp(shg_store_kind(s), "directory")) {
        char *fb = malloc(len + 1);
        ssize_t got = fst == SHG_OK && fb ? pread(fd, fb, len + 1, 0) : -1;
        CHECK(fst == SHG_OK && fsize == len && got == (ssize_t)len && !memcmp(fb, data, len),
              "open_file: the same %zu bytes from the file", len);
        free(fb);
        if (fd >= 0)
            close(fd);
        CHECK(shg_store_open_file(s, "rec-0000000000000000", &fd, &fsize, &e) == SHG_ENOTFOUND &&
                  shg_store_open_file(s, "../etc/passwd", &fd, &fsize, &e) == SHG_ENOTFOUND,
              "open_file: an unknown id, a bad one");
    } else {
        CHECK(fst == SHG_EINVAL && fd == -1, "open_file: the database keeps no files");
    }
    free(data);
    /* load: all, some, an unknown one */
    shg_recording **r = NULL;
    int n = 0;
    CHECK(shg_store_load(s, NULL, 0, NULL, &r, &n, &e) == SHG_OK && n == 2, "load all %d", n);
    for (int i = 0; i < n; i++)
        shg_recording_free(r[i]);
    free(r);
    const char *one[1] = {idb};
    CHECK(shg_store_load(s, one, 1, NULL, &r, &n, &e) == SHG_OK && n == 1 &&
              r[0]->nframes == b2->nframes,
          "load one");
    for (int i = 0; i < n; i++)
        shg_recording_free(r[i]);
    free(r);
    const char *bad[1] = {"rec-ffffffffffffffff"};
    CHECK(shg_store_load(s, bad, 1, NULL, &r, &n, &e) == SHG_ENOTFOUND, "load unknown");
    atomic_int cancel = 1;
    CHECK(shg_store_load(s, NULL, 0, &cancel, &r, &n, &e) == SHG_ECANCELED, "cancelled");
    /* delete, then the store survives a reopen with what is left */
    CHECK(shg_store_delete(s, ida, &e) == SHG_OK, "delete");
    CHECK(shg_store_delete(s, ida, &e) == SHG_ENOTFOUND, "delete twice");
    s = reopen(s, dir, ndir, sizeof ndir);
    CHECK(s && shg_store_count(s) == 1 && shg_store_has(s, idb) && !shg_store_has(s, ida),
          "after reopen");
    shg_store_close(s);
    shg_recording_free(a);
    shg_recording_free(b2);
}

static int train_models(void)
{
    if (models[0])
        return 1;
    for (int i = 0; i < 3; i++)
        models[i] = util_train_on(util_train_recording((uint64_t)i + 11, 12), NULL);
    return models[0] && models[1] && models[2];
}

static int has_version(const char *path, const shg_model *m)
{
    shg_model *l = NULL;
    shg_err e;
    int ok = shg_model_load(path, &l, &e) == SHG_OK &&
             !strcmp(shg_model_version(l), shg_model_version(m));
    shg_model_free(l);
    return ok;
}

static void model_pointers(void)
{
    if (skip_kind())
        return;
    if (!train_models()) {
        CHECK(0, "cannot train the test models");
        return;
    }
    char dir[300], ndir[300], path[1400], cur[1400], prev[1400];
    shg_store *s = fresh(dir, sizeof dir);
    if (!s)
        return;
    shg_err e;
    shg_err_clear(&e);
    /* the first commit keeps the model served until then as previous */
    CHECK(shg_store_save_model(s, models[1], path, sizeof path, &e) == SHG_OK, "save %s", e.msg);
    CHECK(shg_store_commit_model(s, path, models[0], NULL, NULL, &e) == SHG_OK, "commit %s",
          e.msg);
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[1]), "current 1");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[0]), "previous 0");
    char v[17];
    if (kind_pg)
        CHECK(shg_store_current_version(s, v) == 0 && !strcmp(v, shg_model_version(models[1])),
              "version %s", v);
    CHECK(shg_store_save_model(s, models[2], path, sizeof path, &e) == SHG_OK, "save");
    CHECK(shg_store_commit_model(s, path, models[0], NULL, NULL, &e) == SHG_OK, "commit 2");
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[2]), "current 2");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[1]), "previous 1");
    /* committing the current model again changes nothing */
    CHECK(shg_store_commit_model(s, path, NULL, NULL, NULL, &e) == SHG_OK, "recommit");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[1]),
          "previous still 1");
    /* rollback swaps the two, twice is the start again */
    CHECK(shg_store_rollback(s, &e) == SHG_OK, "rollback %s", e.msg);
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[1]), "rolled back");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[2]), "prev 2");
    CHECK(shg_store_rollback(s, &e) == SHG_OK, "rollback again");
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[2]), "forward");
    /* the list: the three, newest stored first, current and previous marked */
    shg_store_model *ml = NULL;
    int nm = 0;
    CHECK(shg_store_models(s, &ml, &nm, &e) == SHG_OK && nm == 3, "models: %d %s", nm, e.msg);
    int seen = 0, flags = 0;
    for (int i = 0; i < nm; i++)
        for (int k = 0; k < 3; k++)
            if (!strcmp(ml[i].version, shg_model_version(models[k]))) {
                seen |= 1 << k;
                flags |= (ml[i].current ? 1 : 0) << (2 * k) | (ml[i].previous ? 2 : 0) << (2 * k);
                CHECK(ml[i].size > 1000 && ml[i].created > 1e9, "size %lld created %.0f",
                      ml[i].size, ml[i].created);
            }
    CHECK(seen == 7 && flags == (2 << 2 | 1 << 4), "each once, 2 current, 1 previous: %d %d",
          seen, flags);
    for (int i = 1; i < nm; i++)
        CHECK(ml[i - 1].created >= ml[i].created, "newest first");
    free(ml);
    /* activate: model 0 current, 2 previous; an unknown version refused */
    CHECK(shg_store_activate(s, shg_model_version(models[0]), &e) == SHG_OK, "activate %s", e.msg);
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[0]), "activated 0");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[2]), "prev 2 now");
    CHECK(shg_store_activate(s, "0123456789abcdef", &e) == SHG_ENOTFOUND, "unknown version");
    CHECK(shg_store_activate(s, "../../etc/passwd", &e) == SHG_ENOTFOUND, "not a version");
    CHECK(shg_store_model_file(s, shg_model_version(models[1]), path, sizeof path, &e) == SHG_OK &&
              has_version(path, models[1]) && access(path, R_OK) == 0,
          "model 1's file: %s", path);
    CHECK(shg_store_activate(s, shg_model_version(models[2]), &e) == SHG_OK, "back to 2");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[0]), "prev 0");
    CHECK(shg_store_rollback(s, &e) == SHG_OK && shg_store_rollback(s, &e) == SHG_OK, "x2");
    /* 1 previous again, so that the prune below meets model 0 */
    CHECK(shg_store_activate(s, shg_model_version(models[1]), &e) == SHG_OK &&
              shg_store_activate(s, shg_model_version(models[2]), &e) == SHG_OK,
          "1 then 2");
    CHECK(shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[1]), "prev 1 again");
    /* prune: model 0 is neither current nor previous */
    CHECK(shg_store_prune(s, 5) == 0, "keep 5 deletes none");
    CHECK(shg_store_prune(s, 0) == 1, "keep 0 deletes model 0");
    char p0[1400];
    snprintf(p0, sizeof p0, "%s/models/%s.shg", dir, shg_model_version(models[0]));
    CHECK(access(p0, F_OK) != 0, "model 0's file is gone");
    /* a reopen (for PostgreSQL: a replica with an empty cache) serves the same */
    s = reopen(s, dir, ndir, sizeof ndir);
    CHECK(s && shg_store_current(s, cur, sizeof cur) && has_version(cur, models[2]),
          "current after reopen");
    CHECK(s && shg_store_previous(s, prev, sizeof prev) && has_version(prev, models[1]),
          "previous after reopen");
    shg_store_close(s);
}

/* ---- only a shared store ------------------------------------------------- */

static shg_store *pg_fresh(char *dir, size_t cap)
{
    kind_pg = 1;
    if (skip_kind())
        return NULL;
    return fresh(dir, cap);
}

static void jobs_directory_refuses(void)
{
    kind_pg = 0;
    char dir[300];
    shg_store *s = fresh(dir, sizeof dir);
    shg_err e;
    char active[40];
    shg_store_job j;
    CHECK(!shg_store_shared(s) && !strcmp(shg_store_kind(s), "directory"), "kind");
    CHECK(shg_store_job_enqueue(s, "x", "{}", active, &e) == SHG_EINVAL, "enqueue");
    CHECK(shg_store_job_claim(s, "me", 5, &j, &e) == SHG_EINVAL, "claim");
    char what[64];
    CHECK(shg_store_wait(s, 1, what, sizeof what) == 0, "wait");
    shg_store_close(s);
}

static void jobs_one_at_a_time(void)
{
    char dir[300];
    shg_store *s = pg_fresh(dir, sizeof dir);
    if (!s)
        return;
    CHECK(shg_store_shared(s) && !strcmp(shg_store_kind(s), "postgresql"), "kind");
    shg_err e;
    shg_err_clear(&e);
    char active[40];
    shg_store_job j, k;
    CHECK(shg_store_job_claim(s, "r1", 30, &j, &e) == SHG_ENOTFOUND, "nothing to claim");
    CHECK(shg_store_job_enqueue(s, "job-a", "{\"mdl\":1}", active, &e) == SHG_OK, "enqueue %s",
          e.msg);
    CHECK(shg_store_job_enqueue(s, "job-b", "{}", active, &e) == SHG_ELIMIT &&
              !strcmp(active, "job-a"),
          "second while one is queued: active '%s'", active);
    CHECK(shg_store_job_claim(s, "r1", 30, &j, &e) == SHG_OK && !strcmp(j.id, "job-a") &&
              j.attempts == 1 && j.options && !strcmp(j.options, "{\"mdl\":1}"),
          "claim: %s", e.msg);
    CHECK(shg_store_job_claim(s, "r2", 30, &k, &e) == SHG_ENOTFOUND, "claimed once only");
    CHECK(shg_store_job_enqueue(s, "job-b", "{}", active, &e) == SHG_ELIMIT, "while it runs");
    /* the owner's heartbeat records progress; another replica's is refused */
    snprintf(j.stage, sizeof j.stage, "mono-bw");
    j.progress = 0.25;
    j.recordings = 7;
    j.ll_per_frame = -12.5;
    snprintf(j.owner, sizeof j.owner, "r1");
    CHECK(shg_store_job_heartbeat(s, &j, 30, &e) == SHG_OK, "heartbeat %s", e.msg);
    shg_store_job g;
    CHECK(shg_store_job_get(s, "job-a", &g, &e) == SHG_OK && !strcmp(g.state, "running") &&
              !strcmp(g.stage, "mono-bw") && g.recordings == 7 && fabs(g.progress - 0.25) < 1e-9 &&
              fabs(g.ll_per_frame + 12.5) < 1e-9 && !strcmp(g.owner, "r1") && g.started > 0,
          "get: %s %s", g.state, g.stage);
    shg_store_job_clear(&g);
    snprintf(j.owner, sizeof j.owner, "r2");
    CHECK(shg_store_job_heartbeat(s, &j, 30, &e) == SHG_ENOTFOUND, "not r2's");
    /* handed back (a shutdown): queued again, claimable by another */
    CHECK(shg_store_job_finish(s, "job-a", "r1", NULL, &e) == SHG_OK, "requeue");
    CHECK(shg_store_job_claim(s, "r2", 30, &k, &e) == SHG_OK && !strcmp(k.id, "job-a") &&
              k.attempts == 2,
          "claimed by r2");
    shg_store_job_clear(&k);
    /* failed: the next job may start */
    CHECK(shg_store_job_finish(s, "job-a", "r2", "it broke", &e) == SHG_OK, "fail");
    CHECK(shg_store_job_get(s, "job-a", &g, &e) == SHG_OK && !strcmp(g.state, "failed") &&
              !strcmp(g.error, "it broke") && g.finished > 0,
          "failed job");
    shg_store_job_clear(&g);
    CHECK(shg_store_job_enqueue(s, "job-b", "{}", active, &e) == SHG_OK, "next job");
    CHECK(shg_store_job_get(s, "job-x", &g, &e) == SHG_ENOTFOUND, "unknown job");
    shg_store_job_clear(&j);
    shg_store_close(s);
}

static void lease_expiry_and_commit(void)
{
    char dir[300], dir2[300], path[1400], cur[1400];
    shg_store *s = pg_fresh(dir, sizeof dir);
    if (!s)
        return;
    if (!train_models()) {
        CHECK(0, "models");
        shg_store_close(s);
        return;
    }
    /* a second replica on the same database, listening */
    shg_store *o = reopen(NULL, dir, dir2, sizeof dir2);
    if (!o) {
        shg_store_close(s);
        shg_store_close(o);
        return;
    }
    char what[128];
    while (shg_store_wait(o, 50, what, sizeof what) == 1 && strcmp(what, "listening"))
        ;
    shg_err e;
    shg_err_clear(&e);
    char active[40];
    shg_store_job j, k;
    CHECK(shg_store_job_enqueue(s, "job-l", "{}", active, &e) == SHG_OK, "enqueue");
    int got = shg_store_wait(o, 2000, what, sizeof what);
    CHECK(got == 1 && !strcmp(what, "job job-l"), "job notification: %d '%s'", got, what);
    CHECK(shg_store_job_claim(s, "dead", 1, &j, &e) == SHG_OK, "claim with a 1 s lease");
    shg_store_job_clear(&j);
    CHECK(shg_store_job_claim(o, "alive", 30, &k, &e) == SHG_ENOTFOUND, "held");
    usleep(1300 * 1000);
    CHECK(shg_store_job_claim(o, "alive", 30, &k, &e) == SHG_OK && !strcmp(k.id, "job-l") &&
              k.attempts == 2,
          "taken over after the lease: %s", e.msg);
    /* the first owner comes back: its commit changes nothing */
    CHECK(shg_store_save_model(s, models[1], path, sizeof path, &e) == SHG_OK, "save");
    CHECK(shg_store_commit_model(s, path, models[0], "job-l", "dead", &e) == SHG_ENOTFOUND,
          "a lost lease cannot commit: %s", e.msg);
    CHECK(!shg_store_current(s, cur, sizeof cur), "nothing current");
    /* the new owner's commit: model current, job succeeded, notification */
    CHECK(shg_store_save_model(o, models[2], path, sizeof path, &e) == SHG_OK, "save");
    CHECK(shg_store_commit_model(o, path, models[0], "job-l", "alive", &e) == SHG_OK, "commit %s",
          e.msg);
    got = shg_store_wait(o, 2000, what, sizeof what);
    char want[40];
    snprintf(want, sizeof want, "model %s", shg_model_version(models[2]));
    CHECK(got == 1 && !strcmp(what, want), "model notification: %d '%s'", got, what);
    shg_store_job g;
    CHECK(shg_store_job_get(s, "job-l", &g, &e) == SHG_OK && !strcmp(g.state, "succeeded") &&
              !strcmp(g.version, shg_model_version(models[2])) && g.progress == 1,
          "job %s %s", g.state, g.version);
    shg_store_job_clear(&g);
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[2]),
          "the other replica fetches it");
    CHECK(shg_store_previous(s, cur, sizeof cur) && has_version(cur, models[0]),
          "the served one is previous");
    /* a job whose every attempt died fails instead of looping */
    CHECK(shg_store_job_enqueue(s, "job-m", "{}", active, &e) == SHG_OK, "enqueue m");
    for (int i = 0; i < 3; i++) {
        CHECK(shg_store_job_claim(s, "dies", 1, &j, &e) == SHG_OK, "attempt %d", i + 1);
        shg_store_job_clear(&j);
        usleep(1100 * 1000);
    }
    CHECK(shg_store_job_claim(s, "dies", 1, &j, &e) == SHG_ENOTFOUND, "no fourth attempt");
    CHECK(shg_store_job_get(s, "job-m", &g, &e) == SHG_OK && !strcmp(g.state, "failed") &&
              strstr(g.error, "interrupted 3 times"),
          "job m: %s '%s'", g.state, g.error);
    shg_store_job_clear(&g);
    shg_store_job_clear(&k);
    shg_store_close(s);
    shg_store_close(o);
}

static void schema_and_secrets(void)
{
    char dir[300];
    shg_store *s = pg_fresh(dir, sizeof dir);
    if (!s)
        return;
    shg_store_close(s);
    char conn[800];
    snprintf(conn, sizeof conn, "%s", pgconn);
    char *d = strstr(conn, "dbname=shigusa");
    if (!d)
        return;
    snprintf(d, sizeof conn - (size_t)(d - conn), "dbname=t%d user=shigusa", instance);
    char db[40];
    snprintf(db, sizeof db, "t%d", instance);
    /* migrated once: version 1, however often it opens */
    s = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_store_open(conn, NULL, dir, &s, &e) == SHG_OK, "reopen");
    shg_store_close(s);
    char out[300];
    snprintf(out, sizeof out, "%s/schema.txt", tmp);
    sh("psql -X -A -t -h %s/sock -U shigusa -d %s -c 'SELECT count(*), max(version) "
       "FROM shigusa_schema' >%s 2>&1",
       pgdir, db, out);
    char *txt = NULL;
    size_t len = 0;
    CHECK(shg_file_read(out, 1000, &txt, &len, &e) == SHG_OK && !strcmp(txt, "1|1\n"), "schema '%s'",
          txt ? txt : "");
    free(txt);
    /* a newer schema than this build knows is refused, by name */
    pg_psql(db, "INSERT INTO shigusa_schema VALUES (99)");
    CHECK(shg_store_open(conn, NULL, dir, &s, &e) == SHG_EINVAL && strstr(e.msg, "version 99"),
          "newer schema: %s", e.msg);
    /* passwords: never in the connection string; read from the file */
    char withpw[900];
    snprintf(withpw, sizeof withpw, "%s password=hunter2", conn);
    CHECK(shg_store_open(withpw, NULL, dir, &s, &e) == SHG_EINVAL &&
              strstr(e.msg, "store_password_file"),
          "password refused: %s", e.msg);
    CHECK(shg_store_open("postgresql://u:secret@localhost/db", NULL, dir, &s, &e) == SHG_EINVAL,
          "URI password refused");
    CHECK(shg_store_open("host=x port='", NULL, dir, &s, &e) == SHG_EINVAL &&
              strstr(e.msg, "connection string"),
          "unparsable: %s", e.msg);
    char pwf[300];
    snprintf(pwf, sizeof pwf, "%s/missing-password", tmp);
    CHECK(shg_store_open(conn, pwf, dir, &s, &e) != SHG_OK && strstr(e.msg, "store_password_file"),
          "missing password file: %s", e.msg);
}

/* The password comes from store_password_file: a role that must give one
 * (scram-sha-256 in pg_hba.conf) is reached with the right file and not
 * with a wrong one (the store then opens down, as with no database). */
static void password_file(void)
{
    kind_pg = 1;
    if (skip_kind())
        return;
    char dir[300], pwf[300], wrong[300];
    snprintf(dir, sizeof dir, "%s/pw", tmp);
    snprintf(pwf, sizeof pwf, "%s/pgpassword", tmp);
    snprintf(wrong, sizeof wrong, "%s/wrongpassword", tmp);
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_file_write_atomic(pwf, "Zq7-correct-horse\n", 18, &e) == SHG_OK, "write");
    CHECK(shg_file_write_atomic(wrong, "not-the-password\n", 17, &e) == SHG_OK, "write");
    pg_psql("postgres", "CREATE ROLE pwuser LOGIN PASSWORD 'Zq7-correct-horse'");
    pg_psql("postgres", "CREATE DATABASE pwdb OWNER pwuser");
    /* the first matching line wins: pwuser must authenticate */
    sh("sh -c 'f=%s/data/pg_hba.conf; { echo \"local all pwuser scram-sha-256\"; cat $f; } "
       ">%s/hba && cat %s/hba >$f' && sh -c '. tests/pg_util.shinc; pg_find; PGDIR=%s; "
       "pg_as $PGBIN/pg_ctl -D %s/data reload' >/dev/null 2>&1",
       pgdir, tmp, tmp, pgdir, pgdir);
    usleep(300 * 1000);
    char conn[800];
    snprintf(conn, sizeof conn, "host=%s/sock dbname=pwdb user=pwuser", pgdir);
    shg_store *s = NULL;
    CHECK(shg_store_open(conn, wrong, dir, &s, &e) == SHG_OK, "opens: %s", e.msg);
    CHECK(s && !shg_store_up(s) && shg_store_count(s) == -1, "a wrong password: down");
    shg_store_close(s);
    s = NULL;
    CHECK(shg_store_open(conn, NULL, dir, &s, &e) == SHG_OK, "opens without one");
    CHECK(s && !shg_store_up(s), "no password: down");
    shg_store_close(s);
    s = NULL;
    CHECK(shg_store_open(conn, pwf, dir, &s, &e) == SHG_OK, "open: %s", e.msg);
    CHECK(s && shg_store_up(s) && shg_store_count(s) == 0, "the right password: up, migrated");
    shg_store_close(s);
}

static void unreachable_database(void)
{
    char dir[300], path[1400];
    shg_store *s = pg_fresh(dir, sizeof dir);
    if (!s)
        return;
    if (!train_models()) {
        shg_store_close(s);
        return;
    }
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_store_save_model(s, models[1], path, sizeof path, &e) == SHG_OK, "save");
    CHECK(shg_store_commit_model(s, path, NULL, NULL, NULL, &e) == SHG_OK, "commit");
    shg_store_close(s);
    /* the same replica (same cache) with the database gone: it opens,
     * says it is down, fails what needs the database, and still names
     * the last current model it had */
    char gone[800];
    snprintf(gone, sizeof gone, "host=%s/nowhere dbname=x user=shigusa", tmp);
    CHECK(shg_store_open(gone, NULL, dir, &s, &e) == SHG_OK, "opens without a database");
    if (!s)
        return;
    CHECK(!shg_store_up(s), "down");
    CHECK(shg_store_count(s) == -1, "count -1");
    shg_recording *r = rec(1);
    char id[SHG_ID_MAX];
    size_t size;
    CHECK(shg_store_add(s, r, id, &size, &e) == SHG_EIO && strstr(e.msg, "PostgreSQL"),
          "add: %s", e.msg);
    shg_recording_free(r);
    char cur[1400];
    CHECK(shg_store_current(s, cur, sizeof cur) && has_version(cur, models[1]),
          "the cached current model");
    char what[64];
    double t0 = shg_now();
    CHECK(shg_store_wait(s, 300, what, sizeof what) == -1, "wait says down");
    CHECK(shg_now() - t0 < 1.0, "and does not hang");
    shg_store_close(s);
}

/* the contract, once per store */
#define BOTH(fn)                                                                                   \
    static void fn##_dir(void)                                                                     \
    {                                                                                              \
        kind_pg = 0;                                                                               \
        fn();                                                                                      \
    }                                                                                              \
    static void fn##_pg(void)                                                                      \
    {                                                                                              \
        kind_pg = 1;                                                                               \
        fn();                                                                                      \
    }
BOTH(empty_store)
BOTH(recordings)
BOTH(model_pointers)

static void setup(void)
{
    snprintf(tmp, sizeof tmp, "/tmp/shg-store-XXXXXX");
    if (!mkdtemp(tmp))
        exit(1);
    chmod(tmp, 0755);
}

int main(void)
{
    if (!check_find_tree()) /* before setup: SHG_BUILD as the tests see it */
        return 1;
    setup();
    static const check_test tests[] = {
        T(empty_store_dir),      T(empty_store_pg),    T(recordings_dir),
        T(recordings_pg),        T(model_pointers_dir), T(model_pointers_pg),
        T(jobs_directory_refuses), T(jobs_one_at_a_time), T(lease_expiry_and_commit),
        T(schema_and_secrets),   T(password_file),      T(unreachable_database),
    };
    int rc = check_run("store", tests, (int)(sizeof tests / sizeof tests[0]));
    pg_shutdown();
    for (int i = 0; i < 3; i++)
        shg_model_free(models[i]);
    sh("rm -rf %s", tmp);
    return rc;
}
