// The particle filter's kernels in CUDA: each __global__ finds its particle and calls
// kernels/pfslam/math.h's function for it, as the CPU loops do; nothing of the math is restated
// here but the read of a score cell through a texture. The estimate's sums go through
// cuda/reduce.cuh (each block in double, then the blocks in block order by the last to finish).
// Included by pfslam_kernels_exact.cu, which sets SLAMPERF_CUDA_VARIANT (the namespace) and
// SLAMPERF_CUDA_VARIANT_NAME, and is compiled with -fmad=false.
#include <cuda_runtime.h>

#include "cuda/launcher.cuh"
#include "cuda/pfslam_launch.h"
#include "cuda/reduce.cuh"
#include "pfslam/math.h"

namespace slamperf::cuda::SLAMPERF_CUDA_VARIANT {
namespace {

using namespace slamperf::pfslam;  // NOLINT: math.h's pf_ functions and structs

constexpr int kReduceWarps = kPfThreads / 32;

// ---- per-particle kernels -------------------------------------------------------------------------

__global__ void __launch_bounds__(kPfThreads)
    motionKernel(float* particles, int n, PfMotion m, PhiloxKey key, unsigned cycle) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= n) return;
  pf_storeParticle(particles, n, i, pf_moveParticle(pf_loadParticle(particles, n, i), m, key, unsigned(i), cycle));
}

// cuda.map_read=global: math.h's pf_scanScore as it is, the map read by plain loads.
__global__ void __launch_bounds__(kPfThreads)
    weightGlobalKernel(float* logWeight, const float* particles, int n, const float2* beams, int count, PfGrid g,
                       const float* map) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= n) return;
  logWeight[i] += pf_scanScore(pf_loadParticle(particles, n, i), beams, count, map, g);
}

// cuda.map_read=texture: pf_scanScore's loop, the same sum in the same order, but each cell read
// through the texture at its centre (point sampling: the cell's value exactly). The column and
// row come from the cell index, which pf_endpointCell gives (-1 outside the grid).
__global__ void __launch_bounds__(kPfThreads)
    weightTextureKernel(float* logWeight, const float* particles, int n, const float2* beams, int count, PfGrid g,
                        cudaTextureObject_t map) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= n) return;
  const PfPose p = pf_loadParticle(particles, n, i);
  const float2 cs = pf_sincos(p.yaw);
  const unsigned width = unsigned(g.width);
  float score = 0.0f;
  for (int b = 0; b < count; ++b) {
    const int cell = pf_endpointCell(g, p, cs, beams[b]);
    if (cell >= 0) {
      const unsigned row = unsigned(cell) / width, column = unsigned(cell) - row * width;
      score += tex2D<float>(map, float(column) + 0.5f, float(row) + 0.5f);
    } else {
      score += g.outside;
    }
  }
  logWeight[i] += score;
}

// The three planes of particle ancestors[i] into particle i of `out`; its log weight 0.
__global__ void __launch_bounds__(kPfThreads)
    gatherKernel(float* out, const float* in, const int* ancestors, float* logWeight, int n) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= n) return;
  pf_storeParticle(out, n, i, pf_loadParticle(in, n, ancestors[i]));
  logWeight[i] = 0.0f;
}

__global__ void __launch_bounds__(kPfThreads) shiftKernel(float* logWeight, int n, float shift) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i < n) logWeight[i] -= shift;
}

// ---- the estimate ----------------------------------------------------------------------------------

// A particle's terms of the estimate's sums, as the CPU backends take them (cpp/pfslam_host.h):
// in double (which OpenCL C need not have, hence not in math.h), w = exp(logWeight).
__device__ __forceinline__ void estimateTerms(PfPose p, float logWeight, double (&t)[kPfEstimateSums]) {
  const double w = exp(double(logWeight));
  const float2 cs = pf_sincos(p.yaw);
  t[0] = w, t[1] = w * double(p.x), t[2] = w * double(p.y), t[3] = w * double(cs.x), t[4] = w * double(cs.y);
}

// Each thread sums its grid stride of particles' terms in double (estimateTerms), the block
// folds them (warp shuffles, then the warps in order), the last block adds the blocks' sums in
// block order: the same bits on every run of a given n.
__global__ void __launch_bounds__(kPfThreads) estimateKernel(const float* particles, const float* logWeight, int n,
                                                             double* partials, unsigned* ticket, double* totals) {
  double sums[kPfEstimateSums];
#pragma unroll
  for (int k = 0; k < kPfEstimateSums; ++k) sums[k] = 0;
  accumulateGridStride(unsigned(n), sums, [&](double(&s)[kPfEstimateSums], unsigned i) {
    double t[kPfEstimateSums];
    estimateTerms(pf_loadParticle(particles, n, int(i)), logWeight[i], t);
#pragma unroll
    for (int k = 0; k < kPfEstimateSums; ++k) s[k] += t[k];
  });
  __shared__ double result[kPfEstimateSums];
  if (gridReduce<kReduceWarps>(sums, partials, ticket, result) && threadIdx.x < kPfEstimateSums)
    totals[threadIdx.x] = result[threadIdx.x];
}

unsigned reduceBlocks(int n) {
  const unsigned perBlock = kPfThreads * kPfParticlesPerThread;
  const unsigned blocks = (unsigned(n) + perBlock - 1) / perBlock;
  return blocks < 1 ? 1 : (blocks > unsigned(kPfMaxReduceBlocks) ? unsigned(kPfMaxReduceBlocks) : blocks);
}

// ---- launch functions ---------------------------------------------------------------------------------

PfLaunchResult probe() {
  cudaFuncAttributes attributes;
  return int(cudaFuncGetAttributes(&attributes, weightGlobalKernel));
}

PfLaunchResult launchMotion(rt::Stream s, float* particles, int n, const PfMotion& motion, const PhiloxKey& key,
                            unsigned cycle) {
  return launchOverCount(s, unsigned(n), kPfThreads, motionKernel, particles, n, motion, key, cycle);
}

PfLaunchResult launchWeight(rt::Stream s, float* logWeight, const float* particles, int n, const float2* beams,
                            int count, const PfGrid& grid, const PfMapSource& map, bool texture) {
  if (texture)
    return launchOverCount(s, unsigned(n), kPfThreads, weightTextureKernel, logWeight, particles, n, beams, count, grid,
                           cudaTextureObject_t(map.texture));
  return launchOverCount(s, unsigned(n), kPfThreads, weightGlobalKernel, logWeight, particles, n, beams, count, grid,
                         map.linear);
}

PfLaunchResult launchGather(rt::Stream s, float* out, const float* in, const int* ancestors, float* logWeight, int n) {
  return launchOverCount(s, unsigned(n), kPfThreads, gatherKernel, out, in, ancestors, logWeight, n);
}

PfLaunchResult launchShift(rt::Stream s, float* logWeight, int n, float shift) {
  return launchOverCount(s, unsigned(n), kPfThreads, shiftKernel, logWeight, n, shift);
}

PfLaunchResult launchEstimate(rt::Stream s, const float* particles, const float* logWeight, int n,
                              const PfReduceScratch& scratch, double* hostTotals) {
  const cudaStream_t st = stream(s);
  estimateKernel<<<reduceBlocks(n), kPfThreads, 0, st>>>(particles, logWeight, n, scratch.partials, scratch.ticket,
                                                         scratch.totals);
  if (const int e = launched()) return e;
  return int(cudaMemcpyAsync(hostTotals, scratch.totals, sizeof(double) * kPfEstimateSums, cudaMemcpyDeviceToHost, st));
}

}  // namespace

const PfKernelTable& pfslamTable() {
  static const PfKernelTable t = {
      SLAMPERF_CUDA_VARIANT_NAME, probe, launchMotion, launchWeight, launchGather, launchShift, launchEstimate,
  };
  return t;
}

}  // namespace slamperf::cuda::SLAMPERF_CUDA_VARIANT
