/*
 * paths.h - where the programs find the files shigusa ships: the question
 * sets, the windows and the default model.  One search list serves both
 * `shigusa` and `shigusad`, so a build tree and an installation
 * (`make install PREFIX=...`, any prefix, any DESTDIR moved into place)
 * behave the same.
 *
 * The list, first match wins (docs/daemon.md#where-shigusa-looks):
 *   1. $SHIGUSA_DATADIR, when set;
 *   2. from a build tree (the executable's directory, or its parent, is
 *      under a checkout holding config/questions/middle.hed): the
 *      checkout's config/ and the executable's own directory (where
 *      `make` writes default.shg);
 *   3. EXEDIR/../share/shigusa, the installed layout next to the binary
 *      (found through /proc/self/exe, so it follows the install, not the
 *      prefix the binary was compiled with);
 *   4. SHG_DATADIR, the compiled-in PREFIX/share/shigusa.
 *
 * Thread-safety: the list is computed once, on the first call, under a
 * pthread_once; every function is then safe from any thread.
 */
#ifndef SHG_PATHS_H
#define SHG_PATHS_H

#include <stddef.h>

#include "shapes.h"
#include "shg_status.h"

/* Find rel (e.g. "questions/middle.hed", "default.shg") in the search
 * list; writes the first existing path to out.  On failure err names every
 * place that was tried: "no questions/middle.hed in A, B, C". */
shg_status shg_paths_find(const char *rel, char *out, size_t cap, shg_err *err);

/* The shape table training uses (docs/hand-shapes.md): shapes.txt from the
 * search list (the checkout's config/shapes.txt, the installed one), else
 * the built-in copy compiled from it; *out is new.  An unreadable or bad
 * file is an error naming it, not a silent fallback. */
shg_status shg_paths_shapes(shg_shapes **out, shg_err *err);

/* The executable's directory ("" when /proc/self/exe is unreadable). */
const char *shg_paths_exedir(void);

/* The state directory of the 'state_dir' key: the configured one, or when
 * it is empty $STATE_DIRECTORY (systemd's StateDirectory=), else
 * EXEDIR/state in a build tree, else /var/lib/shigusa. */
void shg_paths_state(const char *configured, char *out, size_t cap);

/* The model file of the 'model' key: the configured one, or when it is
 * empty the shipped default.shg from the search list (SHG_ENOTFOUND, with
 * the places tried, when there is none). */
shg_status shg_paths_model(const char *configured, char *out, size_t cap, shg_err *err);

/* The files a training run reads, by one rule for the CLI and the daemon:
 * the question sets in qdir when given (else none: the questions come from
 * the shape table, shapes.h), the windows in the data directory
 * (qdir/../windows or confdir/windows) when it has them, else the shipped
 * ones.  Writes the question directory ("" without qdir) and the two window
 * files. */
shg_status shg_paths_training(const char *confdir, const char *qdir, char *qout, size_t qcap,
                              char *delta, char *accel, size_t wcap, shg_err *err);

/* The avatar rig NAME (a shipped config/rigs/NAME.rig: shigusa, vrm,
 * vrm0, mixamo, unity, webxr) or, when name holds a '/', that file.  A wrong name
 * lists the shipped ones. */
#include "rig.h"
shg_status shg_paths_rig(const char *name, shg_rig *rig, shg_err *err);

/* Which part of an output rig is at fault (shg_paths_output_rig). */
typedef enum {
    SHG_RIG_OK,
    SHG_RIG_BAD_NAME,     /* no such rig, or its file cannot be read */
    SHG_RIG_BAD_AXES,     /* vrma with a rig whose rest axes are not VRM's */
    SHG_RIG_BAD_PREFIX,   /* the bone prefix */
    SHG_RIG_BAD_SKELETON, /* the avatar's skeleton (avatar.h) */
} shg_rig_fault;

/* The rig an output is written for, as the command line and the daemon
 * both build it: NAME (NULL: shigusa's own, VRM's for vrma), then the
 * bone prefix (NULL or "": none), then the avatar's skeleton (skel, len
 * bytes of a .gltf, .glb or .vrm; NULL: none), which must have the right
 * hand, the left (hand) or both.  vrma needs VRM's rest axes. */
shg_rig_fault shg_paths_output_rig(const char *name, int vrma, const char *prefix,
                                   const void *skel, size_t len, int hand, int both, shg_rig *rig,
                                   shg_err *err);

#endif
