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
#include "dnaslam/solve.h"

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

// The kernels the persistent tracker times (dnaslam::kKernelCount; dnaslam_tracker.cpp checks it).
constexpr int kDnaTrackedKernels = 8;

// The device tracker's state (cuda/dnaslam_tracker.h), in device memory for a frame: the host fills
// it once at the start and reads it once at the end. The reductions write their totals here, the
// update kernel (DnaTrackStep) consumes them (and zeroes them for the next reduction) and sets the
// flags the later launches read first.
struct DnaTrackState {
  double pose[16];                        // reference -> current camera, row-major
  dnaslam::DnaWarp warp;                  // float(pose): what the next residuals read
  dnaslam::ScaleEstimate scale;           // the level's scale estimate (its `done`: this iteration's stopped)
  dnaslam::DnaWhitening sample;           // dnaslam::sampleWhitening(): the sample covariance's reduction
  double scaleTotals[4];                  // the last scale reduction's sums (0 once consumed)
  double normalTotals[DNA_NORMAL_TERMS];  // the last normal equations' sums (0 once consumed)
  double last[DNA_NORMAL_TERMS];          // the normal equations of the last iteration solved
  float convergence, nu, scaleTolerance;  // the TrackRules'
  int levelDone;                          // the level converged: its later launches return at once
  int iterations;                         // solved, over all levels
  int lastLevel;                          // of the last iteration solved (-1: none)
  int solvePath[2];                       // iterations solved by Cholesky, by the pseudo-inverse
  // The persistent tracker's phases (DnaTrackFrameArgs): nanoseconds and calls per kernel index.
  unsigned long long phaseNs[kDnaTrackedKernels];
  int phaseCalls[kDnaTrackedKernels];
};

// The persistent tracker (cuda.tracking=persistent): a frame's whole loop in one cooperative launch,
// its levels passed by value (at most kDnaMaxTrackLevels, as pyramid.levels allows).
constexpr int kDnaMaxTrackLevels = 8;
struct DnaTrackFrameLevel {
  ImageView<float4> residual;
  ImageView<float> jacobian, weight;
  DnaLevelViews reference, current;
  dnaslam::DnaCamera camera;
  int iterations;
};
struct DnaTrackFrameArgs {
  DnaTrackFrameLevel level[kDnaMaxTrackLevels];
  int levels;
  dnaslam::DnaUncertainty uncertainty;
  int scaleIterations;  // TrackRules'
  int reweighted;       // TrackRules::reweighted(): else the sample covariance every iteration
  unsigned blocks;      // the cooperative grid (trackFrameBlocks)
  double* partials;     // 2 * blocks * DNA_NORMAL_TERMS: the blocks' sums, in two halves taken in turn
};

// What the update kernel does (one thread, between two launches).
enum DnaTrackStep : int {
  kTrackSampleScale,  // after the sample covariance's reduction: startScale
  kTrackScaleStep,    // after a re-weighted scale reduction: scaleStep (nothing once scale.done)
  kTrackSolve,        // after the normal equations: solveAndUpdate, the warp, the convergence test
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

  // ---- the device tracker's launches: arguments from the state in device memory ----
  // Each returns at once (every block, after reading the flags) once state->levelDone is set, and
  // the re-weighted scale reductions (reweightStep 1) once state->scale.done is too.
  DnaLaunchResult (*trackResiduals)(rt::Stream, ImageView<float4> residual, ImageView<float> jacobian,
                                    const DnaLevelViews& reference, const DnaLevelViews& current,
                                    const dnaslam::DnaCamera& camera, const dnaslam::DnaUncertainty& uncertainty,
                                    const DnaTrackState* state);
  DnaLaunchResult (*trackWeights)(rt::Stream, ImageView<float> weight, ImageView<const float4> residual,
                                  const DnaTrackState* state);
  // The method's sums (shuffle or grid only; another gives cudaErrorInvalidValue) into
  // state->scaleTotals, under *whitening (a device address in the state).
  DnaLaunchResult (*trackScale)(rt::Stream, DnaReduction method, ImageView<const float4> residual,
                                const dnaslam::DnaWhitening* whitening, int reweightStep, DnaTrackState* state,
                                const DnaReduceScratch& scratch);
  // ... into state->normalTotals, under state->scale.result.
  DnaLaunchResult (*trackNormalEquations)(rt::Stream, DnaReduction method, ImageView<const float4> residual,
                                          ImageView<const float> jacobian, ImageView<const float> weight,
                                          DnaTrackState* state, const DnaReduceScratch& scratch);
  // One thread: `step` at pyramid level `level`; endsLevel (the level's last iteration, with
  // kTrackSolve) clears the flags for the next level.
  DnaLaunchResult (*trackUpdate)(rt::Stream, DnaTrackState* state, DnaTrackStep step, int level, int endsLevel);
  // The persistent tracker's grid for levels of at most `largestPixels` pixels: a block per
  // multiprocessor, or fewer for a small image; cudaErrorCooperativeLaunchTooLarge when the device
  // cannot launch it cooperatively.
  DnaLaunchResult (*trackFrameBlocks)(unsigned largestPixels, unsigned& blocks);
  // The frame's whole loop (TrackRules), from the state, in one cooperative launch of args.blocks.
  DnaLaunchResult (*trackFrame)(rt::Stream, const DnaTrackFrameArgs& args, DnaTrackState* state);
};

const DnaKernelTable& exactDnaSlamKernels();
const DnaKernelTable& fusedDnaSlamKernels();

}  // namespace slamperf::cuda
