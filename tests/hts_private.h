/* hts_private.h - functions libHTSEngine 1.10 exports but declares only in
 * its private HTS_hidden.h (../shared/FIELD-NOTES.md): the parameter
 * stream set's getters (the public ones read the vocoder's stream set) and
 * the per-state GV switch. */
#ifndef SHG_HTS_PRIVATE_H
#define SHG_HTS_PRIVATE_H

#include <HTS_engine.h>

double HTS_PStreamSet_get_parameter(HTS_PStreamSet *pss, size_t stream_index, size_t frame_index,
                                    size_t vector_index);
size_t HTS_PStreamSet_get_total_frame(HTS_PStreamSet *pss);
size_t HTS_PStreamSet_get_vector_length(HTS_PStreamSet *pss, size_t stream_index);
void HTS_SStreamSet_set_gv_switch(HTS_SStreamSet *sss, size_t stream_index, size_t state_index,
                                  HTS_Boolean i);
size_t HTS_SStreamSet_get_total_state(HTS_SStreamSet *sss);

#endif
