/*
 * rng.c: the engine's random-number generator, xoshiro256** seeded through splitmix64
 * (Blackman & Vigna). Own code rather than rand()/drand48() because the state must be small,
 * explicit and copyable so that a checkpoint can save it and a restart continues the exact same
 * stream; it is also fast and identical on every platform.
 */
#include "engine_int.h"

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

void gp__rng_seed(struct gp__rng *r, uint64_t seed)
{
    uint64_t x = seed;
    for (int k = 0; k < 4; k++) r->s[k] = splitmix64(&x);
}

static inline uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t gp__rng_next(struct gp__rng *r)
{
    uint64_t *s = r->s;
    const uint64_t result = rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double gp__rng_uniform(struct gp__rng *r)
{
    return (double)(gp__rng_next(r) >> 11) * 0x1.0p-53;
}
