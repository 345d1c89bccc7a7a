/*
 * rng.h - small deterministic random number generator (xoshiro256**,
 * seeded through splitmix64).  The same seed gives the same stream on every
 * platform, which is what makes the simulator's corpus reproducible to the
 * byte.  One generator per thread; no global state.
 */
#ifndef SHG_RNG_H
#define SHG_RNG_H

#include <stdint.h>

typedef struct {
    uint64_t s[4];
} shg_rng;

void shg_rng_seed(shg_rng *r, uint64_t seed);
uint64_t shg_rng_u64(shg_rng *r);
/* Uniform in [0, 1). */
double shg_rng_uniform(shg_rng *r);
/* Uniform integer in [0, n), n > 0. */
int shg_rng_int(shg_rng *r, int n);
/* Standard normal (Box-Muller, two uniforms per call, no cached state). */
double shg_rng_normal(shg_rng *r);

#endif
