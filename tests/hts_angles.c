/* hts_angles.c - hts_engine_API 1.10 generating the 45 joint angles from an
 * exported voice and a label file, nothing of shigusa linked in:
 *
 *   hts-angles [--gv] VOICE LABFILE     CSV of the angles on standard output
 *
 * The voice comes from `shigusa export --htsvoice`, the label file from
 * `shigusa synth -f lab`; the result equals `shigusa synth --mode paper -f
 * csv` (tests/test_cli.sh, docs/htsvoice.md).  Durations come from the
 * voice (phoneme alignment off, speed 1); without --gv the voice's GV is
 * switched off for every state.  Only hts_engine_API's own API is used: the
 * parameters are read from the engine's parameter stream set, since the
 * public getters read the vocoder's, which needs speech streams. */
#include <HTS_engine.h>
#include "hts_private.h"
#include <stdio.h>
#include <string.h>


int main(int argc, char **argv)
{
    int gv = argc > 1 && !strcmp(argv[1], "--gv");
    if (argc != 3 + gv) {
        fprintf(stderr, "usage: hts-angles [--gv] VOICE LABFILE\n");
        return 2;
    }
    HTS_Engine e;
    HTS_Engine_initialize(&e);
    char *voices[1] = {argv[1 + gv]};
    if (HTS_Engine_load(&e, voices, 1) != TRUE) {
        fprintf(stderr, "hts-angles: hts_engine_API cannot load the voice %s\n", argv[1 + gv]);
        return 1;
    }
    if (HTS_Engine_generate_state_sequence_from_fn(&e, argv[2 + gv]) != TRUE) {
        fprintf(stderr, "hts-angles: hts_engine_API cannot read the labels %s\n", argv[2 + gv]);
        HTS_Engine_clear(&e);
        return 1;
    }
    size_t ns = HTS_Engine_get_nstream(&e), nq = HTS_SStreamSet_get_total_state(&e.sss);
    if (!gv)
        for (size_t s = 0; s < ns; s++)
            for (size_t q = 0; q < nq; q++)
                HTS_SStreamSet_set_gv_switch(&e.sss, s, q, FALSE);
    if (HTS_Engine_generate_parameter_sequence(&e) != TRUE) {
        fprintf(stderr, "hts-angles: parameter generation failed\n");
        HTS_Engine_refresh(&e);
        HTS_Engine_clear(&e);
        return 1;
    }
    size_t T = HTS_PStreamSet_get_total_frame(&e.pss);
    for (size_t t = 0; t < T; t++) {
        const char *sep = "";
        for (size_t s = 0; s < ns; s++)
            for (size_t c = 0; c < HTS_PStreamSet_get_vector_length(&e.pss, s); c++) {
                printf("%s%.6f", sep, HTS_PStreamSet_get_parameter(&e.pss, s, t, c));
                sep = ",";
            }
        printf("\n");
    }
    HTS_Engine_refresh(&e); /* frees the state and parameter sequences; clear does not */
    HTS_Engine_clear(&e);
    return 0;
}
