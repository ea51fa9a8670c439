// KinectFusion's parameters: declared once (paramSpecs) and read into a plain struct (fromParams).
// Defaults are SLAMBench's KFusion defaults.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "common/params.h"
#include "common/types.h"

namespace slamperf::kfusion {

struct Params {
  int computeSizeRatio;             // the kernels see the input downsampled by this factor
  uint3 volumeResolution;           // voxels
  float3 volumeSize;                // metres
  float3 initialPositionFactor;     // initial camera position as a fraction of the volume size
  float mu;                         // TSDF truncation distance, metres
  float maxWeight;                  // TSDF weight cap
  float icpThreshold;               // stop a level's ICP when the update's norm is below this
  std::vector<int> pyramidIterations;  // ICP iterations per level, finest first
  float distThreshold, normalThreshold;  // ICP correspondence rejection
  float trackMaxResidual, trackMinInlierFraction;  // pose acceptance
  int trackingRate, integrationRate, renderingRate;  // in frames
  int bilateralRadius;
  float bilateralSigmaPixels, bilateralSigmaRange;
  float nearPlane, farPlane;
  std::optional<Intrinsics> camera;  // of the input image; overrides the dataset's when set
};

std::vector<ParamSpec> paramSpecs();
Params fromParams(const ParamSet& params);

// What a pipeline of these parameters allocates for input images of `inputSize`, so that a run can
// check it against the memory there is before allocating any of it.
struct MemoryNeeds {
  size_t volumeBytes = 0;  // the TSDF volume: one short2 per voxel
  size_t imageBytes = 0;   // input, pyramid, reference and render images
};
MemoryNeeds memoryNeeds(const Params& params, uint2 inputSize);

// The bilateral filter's spatial taps exp(-x^2 / (2 sigma^2)), x = -radius..radius. Taps below
// kMinGaussianTap (2^-30 of the centre's) are 0, so that no product of two taps and a range term
// is a denormal (see bilateralWeight).
constexpr float kMinGaussianTap = 0x1p-30f;
std::vector<float> gaussianTaps(int radius, float sigmaPixels);

}  // namespace slamperf::kfusion
