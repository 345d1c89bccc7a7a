/* paths.c - the search list for shipped files (rules in paths.h). */
#include "paths.h"

#include "avatar.h"

#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef SHG_DATADIR
#define SHG_DATADIR "/usr/local/share/shigusa"
#endif

#define NDIRS 6

static pthread_once_t once = PTHREAD_ONCE_INIT;
static char exedir[PATH_MAX];
static char dirs[NDIRS][PATH_MAX];
static int ndirs;
static int build_tree;

static int readable(const char *p)
{
    return access(p, R_OK) == 0;
}

static void add(const char *d)
{
    if (!d || !*d || ndirs == NDIRS)
        return;
    for (int i = 0; i < ndirs; i++)
        if (!strcmp(dirs[i], d))
            return;
    snprintf(dirs[ndirs++], PATH_MAX, "%s", d);
}

/* A checkout at dir: its config/ holds the shipped shape table. */
static int checkout_config(const char *dir, char *out)
{
    char p[PATH_MAX + 64];
    snprintf(p, sizeof p, "%s/config/shapes.txt", dir);
    if (!readable(p))
        return 0;
    snprintf(p, sizeof p, "%s/config", dir);
    char *r = realpath(p, NULL);
    if (!r)
        return 0;
    snprintf(out, PATH_MAX, "%s", r);
    free(r);
    return 1;
}

static void init(void)
{
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        exe[n] = '\0';
        char *slash = strrchr(exe, '/');
        if (slash) {
            *slash = '\0';
            snprintf(exedir, sizeof exedir, "%s", exe[0] ? exe : "/");
        }
    }
    const char *env = getenv("SHIGUSA_DATADIR");
    if (env && *env)
        add(env);
    if (exedir[0]) {
        /* build/ or build/asan/ under a checkout */
        char up[PATH_MAX + 8], cfg[PATH_MAX];
        snprintf(up, sizeof up, "%s/..", exedir);
        int found = checkout_config(up, cfg);
        if (!found) {
            snprintf(up, sizeof up, "%s/../..", exedir);
            found = checkout_config(up, cfg);
        }
        if (found) {
            build_tree = 1;
            add(cfg);
            add(exedir);
        }
        /* EXEDIR/../share/shigusa, written without the ".." */
        char inst[PATH_MAX + 32];
        snprintf(inst, sizeof inst, "%s", exedir);
        char *slash = strrchr(inst, '/');
        if (slash)
            *slash = '\0';
        snprintf(inst + strlen(inst), sizeof inst - strlen(inst), "/share/shigusa");
        add(inst);
    }
    add(SHG_DATADIR);
}

static void tried(shg_err *err, const char *what)
{
    char list[1024];
    size_t k = 0;
    list[0] = '\0';
    for (int i = 0; i < ndirs && k < sizeof list; i++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", i ? ", " : "", dirs[i]);
    shg_errf(err, SHG_ENOTFOUND,
             "no %s in %s (set SHIGUSA_DATADIR, or install with 'make install')", what, list);
}

shg_status shg_paths_find(const char *rel, char *out, size_t cap, shg_err *err)
{
    pthread_once(&once, init);
    for (int i = 0; i < ndirs; i++) {
        int n = snprintf(out, cap, "%s/%s", dirs[i], rel);
        if (n > 0 && (size_t)n < cap && readable(out))
            return SHG_OK;
    }
    out[0] = '\0';
    tried(err, rel);
    return SHG_ENOTFOUND;
}

shg_status shg_paths_shapes(shg_shapes **out, shg_err *err)
{
    char path[PATH_MAX + 64];
    shg_err ignored;
    shg_err_clear(&ignored);
    if (shg_paths_find("shapes.txt", path, sizeof path, &ignored) == SHG_OK)
        return shg_shapes_load(path, out, err);
    return shg_shapes_builtin(out, err);
}

const char *shg_paths_exedir(void)
{
    pthread_once(&once, init);
    return exedir;
}

void shg_paths_state(const char *configured, char *out, size_t cap)
{
    pthread_once(&once, init);
    const char *sd = getenv("STATE_DIRECTORY"); /* may list several, ':'-separated */
    if (configured && *configured)
        snprintf(out, cap, "%s", configured);
    else if (sd && *sd)
        snprintf(out, cap, "%.*s", (int)strcspn(sd, ":"), sd);
    else if (build_tree)
        snprintf(out, cap, "%s/state", exedir);
    else
        snprintf(out, cap, "/var/lib/shigusa");
}

shg_status shg_paths_model(const char *configured, char *out, size_t cap, shg_err *err)
{
    if (configured && *configured) {
        snprintf(out, cap, "%s", configured);
        return SHG_OK;
    }
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_paths_find("default.shg", out, cap, &e);
    if (st)
        return shg_errf(err, st, "the 'model' key is empty, which means the shipped default "
                                 "model, but there is %s; set 'model' (-m FILE)", e.msg);
    return SHG_OK;
}

static shg_status windows_in(const char *dir, char *delta, char *accel, size_t cap)
{
    snprintf(delta, cap, "%s/windows/delta.win", dir);
    snprintf(accel, cap, "%s/windows/accel.win", dir);
    return readable(delta) && readable(accel) ? SHG_OK : SHG_ENOTFOUND;
}

shg_status shg_paths_training(const char *confdir, const char *qdir, char *qout, size_t qcap,
                              char *delta, char *accel, size_t wcap, shg_err *err)
{
    char data[PATH_MAX];
    qout[0] = '\0';
    data[0] = '\0';
    if (qdir && *qdir) {
        snprintf(qout, qcap, "%s", qdir);
        snprintf(data, sizeof data, "%s/..", qdir);
    } else if (confdir && *confdir) {
        snprintf(data, sizeof data, "%s", confdir);
    }
    if (data[0] && windows_in(data, delta, accel, wcap) == SHG_OK)
        return SHG_OK;
    /* the shipped windows (with question sets of one's own, or none) */
    shg_status st = shg_paths_find("windows/delta.win", delta, wcap, err);
    if (!st)
        st = shg_paths_find("windows/accel.win", accel, wcap, err);
    return st;
}

shg_rig_fault shg_paths_output_rig(const char *name, int vrma, const char *prefix,
                                   const void *skel, size_t len, int hand, int both, shg_rig *rig,
                                   shg_err *err)
{
    if (!name)
        (vrma ? shg_rig_vrm : shg_rig_default)(rig);
    else if (shg_paths_rig(name, rig, err))
        return SHG_RIG_BAD_NAME;
    if (vrma && !shg_rig_vrm_axes(rig)) {
        shg_errf(err, SHG_EINVAL,
                 "vrma is in VRM's T-pose axes (right fingers along -x, palms down): use the vrm "
                 "rig (the default for vrma) or a rig with its axes");
        return SHG_RIG_BAD_AXES;
    }
    if (prefix && prefix[0] && shg_rig_set_prefix(rig, prefix, err))
        return SHG_RIG_BAD_PREFIX;
    if (skel) { /* the avatar's own rest pose */
        shg_avatar a;
        shg_status st = shg_avatar_parse(skel, len, &a, err);
        if (!st)
            st = shg_rig_apply_avatar(rig, &a, both ? 3 : hand == SHG_HAND_LEFT ? 2 : 1, err);
        shg_avatar_free(&a);
        if (st)
            return SHG_RIG_BAD_SKELETON;
    }
    return SHG_RIG_OK;
}

shg_status shg_paths_rig(const char *name, shg_rig *rig, shg_err *err)
{
    char rel[128], path[4096];
    if (strchr(name, '/'))
        return shg_rig_load(name, rig, err);
    if (!shg_rig_name_valid(name))
        return shg_errf(err, SHG_EINVAL,
                        "rig '%.40s' is not a name of [a-z0-9_-] (shigusa, vrm, vrm0, mixamo, "
                        "unity, webxr) or a file path",
                        name);
    snprintf(rel, sizeof rel, "rigs/%s.rig", name);
    if (shg_paths_find(rel, path, sizeof path, err))
        return shg_errf(err, SHG_ENOTFOUND,
                        "no rig '%s' (shipped: shigusa, vrm, vrm0, mixamo, unity, webxr)", name);
    return shg_rig_load(path, rig, err);
}
