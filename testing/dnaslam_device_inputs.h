// DNA-SLAM's inputs in a backend's memory, for the benchmarks: a host frame uploaded as one pyramid
// level, and one Gauss-Newton iteration's images made from two levels by the backend's own kernels,
// as the pipeline's first iteration at a level makes them; and the bytes each tracking kernel must
// move at least, for bytes_per_second.
#pragma once

#include <cstddef>

#include "common/device.h"
#include "common/types.h"
#include "dnaslam/kernels.h"
#include "dnaslam/math.h"
#include "dnaslam/params.h"
#include "dnaslam/solve.h"
#include "testing/device_buffers.h"
#include "testing/dnaslam_inputs.h"

namespace slamperf::dnaslamtest {

using dnaslam::DnaWarp;
using dnaslam::DnaWhitening;

// One pyramid level of a frame in a backend's memory.
struct DeviceLevel {
  DeviceImage<float> intensity, depth;
  DeviceImage<float> gradient;  // DNA_GRADIENT_PLANES planes
  dnaslam::LevelImages images() const { return {intensity, depth, gradient}; }
};

inline DeviceLevel uploadedLevel(SetKernels& kernels, const RandomFrame& frame) {
  return {uploaded(kernels, frame.intensity, frame.size), uploaded(kernels, frame.depth, frame.size),
          uploaded(kernels, frame.gradient, dnaslam::gradientSize(frame.size))};
}

// What the tracking kernels after residuals read: the residuals and Jacobians of the reference
// against the current level, the whitening of Sigma's first estimate (one unweighted scale step)
// and the robust weights under it.
struct IterationImages {
  DeviceImage<float4> residual;
  DeviceImage<float> jacobian;  // DNA_JACOBIAN_PLANES planes
  DeviceImage<float> weight;
  DnaWhitening whitening{};
  double validPixels = 0;  // with a residual
};

// At the set's defaults (dna weighting: its depth uncertainty and Student-t nu), by the kernels of
// `kernels`' backend; warp is reference -> current camera.
inline IterationImages iterationImages(dnaslam::Kernels& kernels, const dnaslam::LevelImages& reference,
                                       const dnaslam::LevelImages& current, const DnaCamera& camera,
                                       const DnaWarp& warp) {
  const float nu = dnaslam::fromParams(defaultParams()).nu;
  const uint2 size = reference.depth.size();
  Device& d = kernels.device();
  IterationImages in{DeviceImage<float4>(d, size), DeviceImage<float>(d, dnaslam::jacobianSize(size)),
                     DeviceImage<float>(d, size)};
  kernels.residuals(in.residual, in.jacobian, reference, current, camera, warp, defaultUncertainty());
  const dnaslam::ScaleSums sums = kernels.scale(in.residual, dnaslam::whiteningOf({1, 0, 1}, 0));
  in.validPixels = sums[3];
  in.whitening = dnaslam::whiteningOf(dnaslam::covarianceOf(sums), nu);
  kernels.weights(in.weight, in.residual, in.whitening);
  return in;
}

// Bytes per reference pixel that a kernel must read and write at least, each input and output once.
// residuals: the reference's intensity, depth and depth break, the current level's intensity,
// depth and gradient planes (a small warp samples each of its pixels about once), the residual and
// the Jacobian written. scale: the residual. normalEquations: the residual, Jacobian and weight
// (its 30 sums written back are per call, not per pixel).
constexpr size_t kResidualsBytesPerPixel = 3 * sizeof(float) + (2 + DNA_GRADIENT_PLANES) * sizeof(float) +
                                           sizeof(float4) + DNA_JACOBIAN_PLANES * sizeof(float);
constexpr size_t kScaleBytesPerPixel = sizeof(float4);
constexpr size_t kNormalEquationsBytesPerPixel =
    sizeof(float4) + DNA_JACOBIAN_PLANES * sizeof(float) + sizeof(float);

}  // namespace slamperf::dnaslamtest
