// The one random generator of slamperf's draws: Philox4x32-10 (Salmon, Moraes, Dror, Shaw,
// "Parallel random numbers: as easy as 1, 2, 3", SC 2011), a counter-based generator. A draw is a
// pure function of (key, counter): the key is the run's seed, the counter names what is drawn
// (the particle, the cycle, the purpose), so every backend draws the same numbers for the same
// seed whatever order its threads run in, and nothing has to be stored between draws.
//
// Written in the portable dialect (common/portable.h) so that C++, CUDA and OpenCL C compile the
// same file. Integer arithmetic only, apart from the conversions to float, which are exact.
#ifndef SLAMPERF_COMMON_PHILOX_H
#define SLAMPERF_COMMON_PHILOX_H

#if !defined(__OPENCL_C_VERSION__) && !defined(__OPENCL_VERSION__)
#include "common/portable.h"
#endif

SLAMPERF_NAMESPACE_BEGIN(random)

// Four 32-bit words: a counter going in, four random words coming out.
typedef struct PhiloxWords {
  unsigned w[4];
} PhiloxWords;

// The generator's key: the seed's low and high 32 bits.
typedef struct PhiloxKey {
  unsigned k[2];
} PhiloxKey;

SLAMPERF_FN PhiloxWords philox_words(unsigned c0, unsigned c1, unsigned c2, unsigned c3) {
  PhiloxWords c;
  c.w[0] = c0, c.w[1] = c1, c.w[2] = c2, c.w[3] = c3;
  return c;
}

// The high and low halves of a 32 x 32-bit product.
SLAMPERF_FN unsigned philox_mulhi(unsigned a, unsigned b) {
#if defined(__OPENCL_C_VERSION__) || defined(__OPENCL_VERSION__)
  return mul_hi(a, b);
#elif defined(__CUDA_ARCH__)
  return __umulhi(a, b);
#else
  return (unsigned)(((unsigned long long)a * b) >> 32);
#endif
}

// Philox4x32 with 10 rounds, the published constants (Random123's defaults).
SLAMPERF_FN PhiloxWords philox4x32(PhiloxWords counter, PhiloxKey key) {
  const unsigned M0 = 0xD2511F53u, M1 = 0xCD9E8D57u;  // round multipliers
  const unsigned W0 = 0x9E3779B9u, W1 = 0xBB67AE85u;  // key schedule (the golden ratio, sqrt(3) - 1)
  unsigned k0 = key.k[0], k1 = key.k[1];
  PhiloxWords x = counter;
  SLAMPERF_UNROLL_LOOP
  for (int round = 0; round < 10; ++round) {
    const unsigned hi0 = philox_mulhi(M0, x.w[0]), lo0 = M0 * x.w[0];
    const unsigned hi1 = philox_mulhi(M1, x.w[2]), lo1 = M1 * x.w[2];
    PhiloxWords y;
    y.w[0] = hi1 ^ x.w[1] ^ k0;
    y.w[1] = lo1;
    y.w[2] = hi0 ^ x.w[3] ^ k1;
    y.w[3] = lo0;
    x = y;
    k0 += W0, k1 += W1;
  }
  return x;
}

// A uniform float in (0, 1) from a random word: its top 23 bits and half a step, so that 0 and 1
// never occur (a log or a division may take it) and the value, (2k + 1) / 2^24, is exact in float.
// (With 24 bits the half step is not representable near 1: the top word would round to 1.)
SLAMPERF_FN float philox_uniform(unsigned word) {
  return (float)(word >> 9) * (1.0f / 8388608.0f) + (0.5f / 8388608.0f);
}

// An approximately standard normal variate from 12 random words (the Irwin-Hall sum of 12
// uniforms, minus 6: mean 0, variance 1, bounded by +-6). Sums only, in a fixed order, so every
// backend gets the same bits without sharing a log or cosine implementation, which Box-Muller
// would need.
SLAMPERF_FN float philox_normal12(PhiloxWords a, PhiloxWords b, PhiloxWords c) {
  float s = 0.0f;
  SLAMPERF_UNROLL_LOOP
  for (int i = 0; i < 4; ++i) s += philox_uniform(a.w[i]);
  SLAMPERF_UNROLL_LOOP
  for (int i = 0; i < 4; ++i) s += philox_uniform(b.w[i]);
  SLAMPERF_UNROLL_LOOP
  for (int i = 0; i < 4; ++i) s += philox_uniform(c.w[i]);
  return s - 6.0f;
}

SLAMPERF_FN PhiloxKey philox_key(unsigned seedLow, unsigned seedHigh) {
  PhiloxKey k;
  k.k[0] = seedLow, k.k[1] = seedHigh;
  return k;
}

SLAMPERF_NAMESPACE_END

#endif  // SLAMPERF_COMMON_PHILOX_H
