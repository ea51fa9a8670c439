// The particle filter's kernels in OpenCL C: built after kernels/common/portable.h,
// kernels/common/philox.h, kernels/pfslam/math.h (embedded under those paths) and reduce.cl, whose
// pf_* functions move and score every particle. This file holds only what OpenCL adds: each
// kernel's index, loads and stores around one call of math.h, the resampling copies and the
// estimate's work-group sums.
//
// One work-item per particle over a 1D range rounded up to whole work-groups, so items past the
// last particle return at once. Particles are kernels.h's planes (x, y, yaw of `count` particles).
#pragma OPENCL FP_CONTRACT OFF

// Particle i after cycle `cycle`'s motion under seed `key` (pf_moveParticle), in place.
kernel void motion(global float* restrict particles, int count, PfMotion motion, PhiloxKey key, uint cycle) {
  const int i = get_global_id(0);
  if (i >= count) return;
  const PfPose moved = pf_moveParticle(pf_loadParticle(particles, count, i), motion, key, (uint)i, cycle);
  pf_storeParticle(particles, count, i, moved);
}

// logWeight[i] += particle i's scan score over `beamCount` beams in `map` (pf_scanScore).
kernel void weight(global float* restrict logWeight, global const float* restrict particles, int count,
                   global const float2* restrict beams, int beamCount, global const float* restrict map,
                   PfGrid grid) {
  const int i = get_global_id(0);
  if (i >= count) return;
  logWeight[i] += pf_scanScore(pf_loadParticle(particles, count, i), beams, beamCount, map, grid);
}

// ---- the CPU layout's motion and weight: particles in SIMD lanes ----
//
// PoCL vectorises a loop inside a work-item far better than its loop over a work-group's items
// (README.md), so on CPU devices a work-item takes PF_LANES neighbouring particles (the last item
// fewer) and loops over them; weight turns pf_scanScore's loop inside out, beams outer and the
// item's particles inner (the map lookups become gathers). Each particle still adds its beams'
// scores in beam order, and every value is the same math.h call's, so the bits are those of
// motion and weight above. Per-lane state is in arrays of scalars: PoCL keeps arrays of structs
// in memory.
#define PF_LANES 64

kernel void motionLanes(global float* restrict particles, int count, PfMotion motion, PhiloxKey key, uint cycle) {
  const int first = get_global_id(0) * PF_LANES;
  const int lanes = min(PF_LANES, count - first);
  if (lanes <= 0) return;
  float x[PF_LANES], y[PF_LANES], yaw[PF_LANES];
  for (int l = 0; l < lanes; ++l) {
    const PfPose p = pf_loadParticle(particles, count, first + l);
    x[l] = p.x, y[l] = p.y, yaw[l] = p.yaw;
  }
  for (int l = 0; l < lanes; ++l) {
    PfPose p;
    p.x = x[l], p.y = y[l], p.yaw = yaw[l];
    const PfPose q = pf_moveParticle(p, motion, key, (uint)(first + l), cycle);
    x[l] = q.x, y[l] = q.y, yaw[l] = q.yaw;
  }
  for (int l = 0; l < lanes; ++l) {
    PfPose q;
    q.x = x[l], q.y = y[l], q.yaw = yaw[l];
    pf_storeParticle(particles, count, first + l, q);
  }
}

kernel void weightLanes(global float* restrict logWeight, global const float* restrict particles, int count,
                        global const float2* restrict beams, int beamCount, global const float* restrict map,
                        PfGrid grid) {
  const int first = get_global_id(0) * PF_LANES;
  const int lanes = min(PF_LANES, count - first);
  if (lanes <= 0) return;
  float x[PF_LANES], y[PF_LANES], c[PF_LANES], s[PF_LANES], score[PF_LANES];
  for (int l = 0; l < lanes; ++l) {
    const PfPose p = pf_loadParticle(particles, count, first + l);
    const float2 cs = pf_sincos(p.yaw);
    x[l] = p.x, y[l] = p.y, c[l] = cs.x, s[l] = cs.y, score[l] = 0.0f;
  }
  for (int b = 0; b < beamCount; ++b) {
    const float2 e = beams[b];
    for (int l = 0; l < lanes; ++l) {
      PfPose p;
      p.x = x[l], p.y = y[l], p.yaw = 0.0f;  // yaw enters through (c, s) only
      const int cell = pf_endpointCell(grid, p, make_float2(c[l], s[l]), e);
      const float inside = map[max(cell, 0)];  // an unconditional lookup: a plain gather
      score[l] += cell >= 0 ? inside : grid.outside;
    }
  }
  for (int l = 0; l < lanes; ++l) logWeight[first + l] += score[l];
}

// ---- resampling ----

// Resampling's gather: particle i of `resampled` is particle ancestors[i] of `particles`, and its
// log weight 0. The host copies `resampled` over `particles` after it.
kernel void gather(global float* restrict resampled, global const float* restrict particles,
                   global const int* restrict ancestors, global float* restrict logWeight, int count) {
  const int i = get_global_id(0);
  if (i >= count) return;
  pf_storeParticle(resampled, count, i, pf_loadParticle(particles, count, ancestors[i]));
  logWeight[i] = 0.0f;
}

// Without resampling: every log weight lowered by `shift`.
kernel void shift(global float* restrict logWeight, int count, float shift) {
  const int i = get_global_id(0);
  if (i >= count) return;
  logWeight[i] = logWeight[i] - shift;
}

// ---- the estimate ----
//
// A 1D range of work-groups, each of a power of two items; item g of the range adds particles g,
// g + range, g + 2 range, ... (neighbouring items read neighbouring particles), then reduce.cl's
// groupSums writes the group's PF_ESTIMATE_TERMS sums (kernels.h EstimateSums: w, w x, w y,
// w cos yaw, w sin yaw with w = exp(logWeight)); the host adds the groups' partials in order.
// With fp64 the weight is the double exp of the float log weight and the products are double, as
// on the CPU backends; OpenCL allows its double exp 3 ulp, which the tolerance of
// tests/test_pfslam_opencl.cpp covers. Without fp64 everything is float (a looser tolerance).
#define PF_ESTIMATE_TERMS 5

kernel void estimate(global Sum* restrict partials, global const float* restrict particles,
                     global const float* restrict logWeight, int count, local Sum* scratch) {
  Sum sums[PF_ESTIMATE_TERMS] = {0, 0, 0, 0, 0};
  for (int i = get_global_id(0); i < count; i += get_global_size(0)) {
    const PfPose p = pf_loadParticle(particles, count, i);
    const float2 cs = pf_sincos(p.yaw);
    const Sum w = exp((Sum)logWeight[i]);
    sums[0] += w;
    sums[1] += w * (Sum)p.x;
    sums[2] += w * (Sum)p.y;
    sums[3] += w * (Sum)cs.x;
    sums[4] += w * (Sum)cs.y;
  }
  groupSums(sums, PF_ESTIMATE_TERMS, scratch, partials);
}
