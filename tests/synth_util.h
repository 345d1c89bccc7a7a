/* synth_util.h - the tests' one way to synthesise a label text. */
#ifndef SHG_SYNTH_UTIL_H
#define SHG_SYNTH_UTIL_H

#include <stdio.h>
#include <stdlib.h>

#include "labels.h"
#include "synth.h"

/* Parse text and synthesise it with m: the result, or NULL with e set. */
static inline shg_synth_result *util_synth(const shg_model *m, shg_synth_ws *ws,
                                           const char *text, const shg_synth_opts *o, shg_err *e)
{
    shg_synth_label *l = NULL;
    int n = 0;
    shg_synth_result *r = NULL;
    shg_err_clear(e);
    if (shg_labels_parse(text, 1000, &l, &n, e) == SHG_OK)
        shg_synthesize(m, l, n, o, ws, &r, e);
    free(l);
    return r;
}

/* The shipped default model (SHG_BUILD/default.shg, build/ by default),
 * or NULL with a message naming prog. */
static inline shg_model *util_default_model(const char *prog)
{
    char path[4096];
    const char *b = getenv("SHG_BUILD");
    snprintf(path, sizeof path, "%s/default.shg", b ? b : "build");
    shg_model *m = NULL;
    shg_err e;
    if (shg_model_load(path, &m, &e)) {
        fprintf(stderr, "%s: %s: %s\n", prog, path, e.msg);
        return NULL;
    }
    return m;
}

#endif
