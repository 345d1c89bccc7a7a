/* synth_posture.c - which fingers two labels share a posture for (synth.h:
 * the posture continuity of synthesis, and motion.c's measures). */
#include <string.h>

#include "question.h"
#include "shapes.h"
#include "synth.h"

int shg_synth_same_posture(const shg_model *m, int s, const char *a, const char *b)
{
    return shg_synth_same_posture_in(m, NULL, s, a, b);
}

int shg_synth_same_posture_in(const shg_model *m, const shg_shapes *extra, int s, const char *a,
                              const char *b)
{
    if (!strcmp(a, b))
        return 1;
    if (shg_model_shapes(m)) {
        /* the finger's own state */
        const shg_shape *x = shg_model_shape(m, extra, a), *y = shg_model_shape(m, extra, b);
        return x && y && x->code[s] == y->code[s];
    }
    const shg_qset *q = shg_model_qset(m, s);
    if (!q)
        return 0;
    char ca[SHG_CONTEXT_MAX], cb[SHG_CONTEXT_MAX];
    shg_context_make(a, a, a, ca);
    shg_context_make(b, b, b, cb);
    int any = 0;
    for (int i = 0; i < q->n; i++) {
        int ma = shg_question_match(&q->q[i], ca), mb = shg_question_match(&q->q[i], cb);
        if (ma != mb)
            return 0;
        any |= ma;
    }
    /* two labels no question names are not known to share anything */
    return any;
}
