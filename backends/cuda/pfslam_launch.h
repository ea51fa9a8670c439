// The boundary between the particle filter's host code (cuda/pfslam.cpp, g++) and its kernels
// (cuda/pfslam_kernels.cuh, nvcc), as cuda/dnaslam_launch.h is DNA-SLAM's: one launch function per
// kernel, taking the stream, device pointers, counts and math.h's plain structs (floats, ints and
// unsigned words only, laid out alike on both sides), returning the launch's cudaError_t as an int.
// Compiled once, exact (-fmad=false): motion and weight must give cpp's bits.
#pragma once

#include <cstddef>

#include "cuda/runtime.h"
#include "pfslam/kernels.h"
#include "pfslam/math.h"

namespace slamperf::cuda {

// Per-particle kernels: a thread per particle, in blocks of kPfThreads.
constexpr int kPfThreads = 256;
// The estimate's reduction: blocks of kPfThreads, each thread a grid stride of particles (about
// kPfParticlesPerThread of them), at most kPfMaxReduceBlocks blocks; each block's sums in double.
constexpr int kPfParticlesPerThread = 4;
constexpr int kPfMaxReduceBlocks = 1024;
constexpr int kPfEstimateSums = 5;  // pfslam::EstimateSums

// Scratch of the estimate, allocated once per Kernels.
struct PfReduceScratch {
  double* partials;  // kPfMaxReduceBlocks * kPfEstimateSums: the blocks' sums
  unsigned* ticket;  // 0 between launches (reduce.cuh's gridReduce)
  double* totals;    // kPfEstimateSums: the result on the device, before its copy to the host
};

// Where the weight kernel reads the score map (cuda.map_read): the linear copy by plain global
// loads, or the texture object over the cudaArray copy (rt::createPointTexture).
struct PfMapSource {
  const float* linear;  // W x H floats, row-major (global)
  rt::Texture texture;  // (texture)
};

// cudaError_t, as an int (0: success); rt::checkLaunch turns it into an Error naming the kernel.
using PfLaunchResult = int;

struct PfKernelTable {
  const char* variant;  // "exact (-fmad=false)"
  // cudaFuncGetAttributes of one kernel: fails when the build has no code this device can run.
  PfLaunchResult (*probe)();

  // particles: kernels.h's planes of n particles.
  PfLaunchResult (*motion)(rt::Stream, float* particles, int n, const pfslam::PfMotion& motion,
                           const pfslam::PhiloxKey& key, unsigned cycle);
  // logWeight[i] += particle i's scan score over `count` beams, reading the map from `map` by
  // global loads (texture false) or through its texture (texture true).
  PfLaunchResult (*weight)(rt::Stream, float* logWeight, const float* particles, int n, const float2* beams, int count,
                           const pfslam::PfGrid& grid, const PfMapSource& map, bool texture);
  // out's particle i = in's particle ancestors[i] (both of n), and every log weight 0.
  PfLaunchResult (*gather)(rt::Stream, float* out, const float* in, const int* ancestors, float* logWeight, int n);
  // Every log weight lowered by `shift`.
  PfLaunchResult (*shift)(rt::Stream, float* logWeight, int n, float shift);
  // The estimate's sums over n (> 0) particles: the kernel, then the one copy of the totals into
  // hostTotals (pinned), which hold them once the stream has been synchronised.
  PfLaunchResult (*estimate)(rt::Stream, const float* particles, const float* logWeight, int n,
                             const PfReduceScratch& scratch, double* hostTotals);
};

const PfKernelTable& exactPfSlamKernels();

}  // namespace slamperf::cuda
