/* synth_util.h - the tests' one way to synthesise a label text. */
#ifndef SHG_SYNTH_UTIL_H
#define SHG_SYNTH_UTIL_H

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

#endif
