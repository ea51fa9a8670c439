// The particle filter's per-particle math, written once for every backend: C++ (cpp, openmp),
// CUDA and OpenCL C all compile this file (the dialect of common/portable.h: free functions
// prefixed pf_, structs of scalars). Each function computes one particle or one beam; backends
// only loop, launch and reduce. The host-only map update (Bresenham, log odds, the score map) is
// in map.h.
//
// Every backend computes the same bits: the arithmetic is IEEE operation by operation (no
// contraction; see portable.h), the random draws are Philox's (common/philox.h), and sine and
// cosine are this file's own polynomials (pf_sincos), because each platform's sinf rounds
// differently and a particle that moves by another ulp scores another cell sooner or later.
//
// The filter: particle i is a laser pose (x, y, yaw). Each cycle it moves by the odometry
// increment (dx, dy, dyaw), taken in the frame of the previous pose, plus independent noise:
//     dx~ = dx + sigmaXY n1,  dy~ = dy + sigmaXY n2,  dyaw~ = dyaw + sigmaYaw n3,
//     x' = x + cos(yaw) dx~ - sin(yaw) dy~,  y' = y + sin(yaw) dx~ + cos(yaw) dy~,
//     yaw' = wrap(yaw + dyaw~),
// n_k approximately standard normal (philox_normal12); the host sets sigmaXY and sigmaYaw from the
// increment (params.h: a fraction of the distance and the turn, plus a floor). Its log weight then
// grows by its scan score, the sum over the beams that hit something of the score map's value in
// the cell of the beam's endpoint under the particle's pose (beams ending outside the grid score
// the outside value of the grid, PfGrid::outside). The score map (map.h) holds, per cell, either
// the paper's count (a gain for an occupied cell, 0 otherwise: the score is the number of
// endpoints on occupied cells, times the gain) or a likelihood field's log likelihood.
#ifndef SLAMPERF_PFSLAM_MATH_H
#define SLAMPERF_PFSLAM_MATH_H

#if !defined(__OPENCL_C_VERSION__) && !defined(__OPENCL_VERSION__)
#include "common/philox.h"
#include "common/portable.h"
#endif

SLAMPERF_NAMESPACE_BEGIN(pfslam)

#if !defined(__OPENCL_C_VERSION__) && !defined(__OPENCL_VERSION__)
using random::PhiloxKey;
using random::PhiloxWords;
using random::philox4x32;
using random::philox_normal12;
using random::philox_uniform;
using random::philox_words;
#endif

// A planar pose: metres, metres, radians.
typedef struct PfPose {
  float x, y, yaw;
} PfPose;

// The grid: cell (cx, cy) covers [originX + cx res, originX + (cx + 1) res) in x, likewise in y;
// cells are stored row-major, cell index cx + width cy. `outside` is the score of a beam ending
// outside it.
typedef struct PfGrid {
  float originX, originY;  // m: the corner of cell (0, 0)
  float resolution;        // m per cell
  int width, height;       // cells
  float outside;
} PfGrid;

// One cycle's motion: the odometry increment in the previous pose's frame and its noise.
typedef struct PfMotion {
  float dx, dy, dyaw;       // m, m, rad
  float sigmaXY, sigmaYaw;  // m, rad
} PfMotion;

// What the Philox counter's last word says a draw is for.
#define PF_STREAM_MOTION 1u
#define PF_STREAM_RESAMPLE 2u

#define PF_PI 3.14159265358979f
#define PF_TWO_PI 6.28318530717959f

// cos(a) and sin(a), as (x, y), to within 3e-7 for |a| up to 2 pi (the filter's yaws are in
// [-pi, pi)): Cody-Waite reduction to [-pi/4, pi/4], then Taylor polynomials of degree 8 and 9,
// whose truncation error there is below 2e-9. Beyond 2 pi the rounding of q * pio2High grows the
// error (about 4e-7 at 4 pi, 1e-6 at 8 pi).
SLAMPERF_FN float2 pf_sincos(float a) {
  const float twoOverPi = 0.636619772367581f;
  const float pio2High = 1.57079637050628662f, pio2Low = -4.37113900018624283e-8f;
  const float q = floorf(a * twoOverPi + 0.5f);
  const float r = (a - q * pio2High) - q * pio2Low;
  const float r2 = r * r;
  const float s = r + r * r2 * (-1.0f / 6.0f + r2 * (1.0f / 120.0f + r2 * (-1.0f / 5040.0f + r2 * (1.0f / 362880.0f))));
  const float c =
      1.0f + r2 * (-0.5f + r2 * (1.0f / 24.0f + r2 * (-1.0f / 720.0f + r2 * (1.0f / 40320.0f))));
  const int quadrant = ((int)q) & 3;
  if (quadrant == 0) return make_float2(c, s);
  if (quadrant == 1) return make_float2(-s, c);
  if (quadrant == 2) return make_float2(-c, -s);
  return make_float2(s, -c);
}

// An angle in [-pi, pi).
SLAMPERF_FN float pf_wrapAngle(float a) { return a - PF_TWO_PI * floorf((a + PF_PI) / PF_TWO_PI); }

// The counter of draw `word` (0..8: three words of Philox output make a normal) of particle i in
// `cycle`.
SLAMPERF_FN PhiloxWords pf_motionCounter(unsigned particle, unsigned cycle, unsigned draw) {
  return philox_words(particle, cycle, draw, PF_STREAM_MOTION);
}

// Particle i after one cycle's motion (the formulas at the top).
SLAMPERF_FN PfPose pf_moveParticle(PfPose p, PfMotion m, PhiloxKey key, unsigned particle, unsigned cycle) {
  float n[3];
  SLAMPERF_UNROLL_LOOP
  for (int k = 0; k < 3; ++k) {
    const unsigned d = 3u * (unsigned)k;
    n[k] = philox_normal12(philox4x32(pf_motionCounter(particle, cycle, d), key),
                           philox4x32(pf_motionCounter(particle, cycle, d + 1u), key),
                           philox4x32(pf_motionCounter(particle, cycle, d + 2u), key));
  }
  const float dx = m.dx + m.sigmaXY * n[0], dy = m.dy + m.sigmaXY * n[1], dyaw = m.dyaw + m.sigmaYaw * n[2];
  const float2 cs = pf_sincos(p.yaw);
  PfPose q;
  q.x = p.x + (cs.x * dx - cs.y * dy);
  q.y = p.y + (cs.y * dx + cs.x * dy);
  q.yaw = pf_wrapAngle(p.yaw + dyaw);
  return q;
}

// The index of the cell holding world point (x, y), or -1 outside the grid. Without branches (and
// converting only in-range values to int), so that a CPU loop over particles runs in SIMD lanes.
SLAMPERF_FN int pf_cellIndex(PfGrid g, float x, float y) {
  const float fx = floorf((x - g.originX) / g.resolution), fy = floorf((y - g.originY) / g.resolution);
  const int inside = fx >= 0.0f && fy >= 0.0f && fx < (float)g.width && fy < (float)g.height;
  const int cx = (int)(inside ? fx : 0.0f), cy = (int)(inside ? fy : 0.0f);
  return inside ? cx + g.width * cy : -1;
}

// The cell index of beam endpoint b (laser frame) under pose p, whose (cos, sin) of yaw is cs.
SLAMPERF_FN int pf_endpointCell(PfGrid g, PfPose p, float2 cs, float2 b) {
  return pf_cellIndex(g, p.x + (cs.x * b.x - cs.y * b.y), p.y + (cs.y * b.x + cs.x * b.y));
}

// Particle p's scan score over `count` beams, reading the score map `map`, beams in order.
SLAMPERF_FN float pf_scanScore(PfPose p, SLAMPERF_GLOBAL const float2* beams, int count,
                               SLAMPERF_GLOBAL const float* map, PfGrid g) {
  const float2 cs = pf_sincos(p.yaw);
  float score = 0.0f;
  for (int b = 0; b < count; ++b) {
    const int cell = pf_endpointCell(g, p, cs, beams[b]);
    score += cell >= 0 ? map[cell] : g.outside;
  }
  return score;
}

// Particle i of a particles buffer of n (kernels.h's planes).
SLAMPERF_FN PfPose pf_loadParticle(SLAMPERF_GLOBAL const float* particles, int n, int i) {
  PfPose p;
  p.x = particles[i], p.y = particles[n + i], p.yaw = particles[2 * n + i];
  return p;
}
SLAMPERF_FN void pf_storeParticle(SLAMPERF_GLOBAL float* particles, int n, int i, PfPose p) {
  particles[i] = p.x, particles[n + i] = p.y, particles[2 * n + i] = p.yaw;
}

SLAMPERF_NAMESPACE_END

#endif  // SLAMPERF_PFSLAM_MATH_H
