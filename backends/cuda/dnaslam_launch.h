// The boundary between the DNA-SLAM kernels' host code (cuda/dnaslam.cpp, g++) and the kernels
// (cuda/dnaslam_kernels.cuh, nvcc), as cuda/launch.h is KinectFusion's: one launch function per
// kernel, taking the stream, views, scalars and math.h's plain structs (floats and float arrays
// only, laid out alike on both sides), returning the launch's cudaError_t as an int. Compiled
// twice, exact (-fmad=false) and fused, each filling one DnaKernelTable.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image.h"
#include "common/types.h"
#include "cuda/dnaslam.h"
#include "cuda/runtime.h"
#include "dnaslam/math.h"

namespace slamperf::cuda {

// The reductions' launch shape: blocks of kDnaReduceThreads, each thread a grid stride of pixels,
// about kDnaPixelsPerThread of them, at most kDnaMaxReduceBlocks blocks.
constexpr int kDnaReduceThreads = 256;
constexpr int kDnaPixelsPerThread = 4;
constexpr int kDnaMaxReduceBlocks = 1024;
// thrust's temporary storage, handed out from one allocation (a larger request, which the image
// sizes here never make, gets its own cudaMalloc).
constexpr size_t kDnaThrustArenaBytes = size_t(16) << 20;

// Scratch of the reductions, allocated once per Kernels (the expansion grows with the image).
struct DnaReduceScratch {
  double* partials;   // kDnaMaxReduceBlocks * DNA_NORMAL_TERMS: the blocks' sums (grid, cub)
  unsigned* ticket;   // 0 between launches (grid)
  double* totals;     // DNA_NORMAL_TERMS: the result on the device, before its copy to the host
  void* cubTemp;      // cub::DeviceReduce's temporary storage, cubTempBytes of it
  size_t cubTempBytes;
  void* thrustArena;  // kDnaThrustArenaBytes
  float* expansion;   // thrust_by_key: values x pixels floats, expansionFloats of them
  size_t expansionFloats;
};

// One pyramid level's images, as the residuals kernel reads them.
struct DnaLevelViews {
  ImageView<const float> intensity, depth;
  ImageView<const float> gradient;  // DNA_GRADIENT_PLANES planes of intensity's size
};

// cudaError_t, as an int (0: success); rt::checkLaunch turns it into an Error naming the kernel.
using DnaLaunchResult = int;

struct DnaKernelTable {
  const char* variant;  // "exact (-fmad=false)" or "fused (FMA contraction)"
  // cudaFuncGetAttributes of one kernel: fails when the build has no code this device can run.
  DnaLaunchResult (*probe)();
  // The cub temporary storage DeviceReduce needs for kDnaMaxReduceBlocks partials of either count.
  DnaLaunchResult (*cubTempBytes)(size_t& bytes);

  // rgb: 3 bytes a pixel of intensity's size, depthMm: a value a pixel.
  DnaLaunchResult (*preprocess)(rt::Stream, ImageView<float> intensity, ImageView<float> depth, const uint8_t* rgb,
                                const uint16_t* depthMm, float minDepth, float maxDepth);
  DnaLaunchResult (*pyramid)(rt::Stream, ImageView<float> intensityOut, ImageView<float> depthOut,
                             ImageView<const float> intensityIn, ImageView<const float> depthIn);
  // gradient: DNA_GRADIENT_PLANES planes of intensity's size; jacobian: DNA_JACOBIAN_PLANES planes of
  // the residual's (kernels/dnaslam/math.h).
  DnaLaunchResult (*gradients)(rt::Stream, ImageView<float> gradient, ImageView<const float> intensity,
                               ImageView<const float> depth);
  DnaLaunchResult (*residuals)(rt::Stream, ImageView<float4> residual, ImageView<float> jacobian,
                               const DnaLevelViews& reference, const DnaLevelViews& current,
                               const dnaslam::DnaCamera& camera, const dnaslam::DnaWarp& warp,
                               const dnaslam::DnaUncertainty& uncertainty);
  DnaLaunchResult (*weights)(rt::Stream, ImageView<float> weight, ImageView<const float4> residual,
                             const dnaslam::DnaWhitening& whitening);
  // The reductions over every pixel of the (non-empty) images: they queue the method's kernels and
  // the one copy of the totals (4, DNA_NORMAL_TERMS doubles) into hostTotals (pinned), which hold
  // them once the stream has been synchronised. thrust's transform_reduce returns its totals to the
  // host itself (synchronously), and thrust::reduce_by_key reads its count of keys back too.
  DnaLaunchResult (*scale)(rt::Stream, DnaReduction method, ImageView<const float4> residual,
                           const dnaslam::DnaWhitening& whitening, const DnaReduceScratch& scratch,
                           double* hostTotals);
  DnaLaunchResult (*normalEquations)(rt::Stream, DnaReduction method, ImageView<const float4> residual,
                                     ImageView<const float> jacobian, ImageView<const float> weight,
                                     const dnaslam::DnaWhitening& whitening, const DnaReduceScratch& scratch,
                                     double* hostTotals);
};

const DnaKernelTable& exactDnaSlamKernels();
const DnaKernelTable& fusedDnaSlamKernels();

}  // namespace slamperf::cuda
