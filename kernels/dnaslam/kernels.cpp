// The DNA-SLAM interface's argument checks, made here once for every backend, before the backend's
// run<Kernel>. The kernels index images without bounds checks, and every image of a call with the
// width (and, in the plane images gradient and Jacobian, the plane stride) of one of them, so the
// sizes of a call's images must go together exactly; pyramid reads the 2x2 block under each output
// pixel, residuals' bilinear lookup a 2x2 block of the current frame.
#include "dnaslam/kernels.h"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <string_view>
#include <utility>

#include "common/checks.h"

namespace slamperf::dnaslam {
namespace {

const SetChecks<decltype(kKernels)> checks{"dnaslam", kKernels};

// The plane images (math.h): `name` holds the planes of the image `of` of `size`.
void requireGradient(Kernel kernel, std::string_view name, uint2 actual, std::string_view of, uint2 size) {
  checks.requireSize(kernel, name, actual, gradientSize(size),
              fmt::format("{} planes of {} {}", DNA_GRADIENT_PLANES, of, sizeText(size)));
}
void requireJacobian(Kernel kernel, std::string_view name, uint2 actual, std::string_view of, uint2 size) {
  checks.requireSize(kernel, name, actual, jacobianSize(size),
              fmt::format("{} planes of {} {}", DNA_JACOBIAN_PLANES, of, sizeText(size)));
}

}  // namespace

void Kernels::preprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                         const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth) {
  checks.requireImage(kPreprocess, "intensity", intensity);
  checks.requireImage(kPreprocess, "depth", depth);
  checks.requireImage(kPreprocess, "rgb", rgb);
  checks.requireImage(kPreprocess, "depthMm", depthMm);
  const uint2 size = intensity.size();
  checks.requireSameSize(kPreprocess, "depth", depth.size(), "intensity", size);
  checks.requireSameSize(kPreprocess, "depthMm", depthMm.size(), "intensity", size);
  checks.requireSize(kPreprocess, "rgb", rgb.size(), {3 * size.x, size.y},
              fmt::format("3 bytes a pixel of intensity {}", sizeText(size)));
  checks.require(std::isfinite(minDepth) && std::isfinite(maxDepth) && minDepth < maxDepth, kPreprocess,
          "minDepth {} and maxDepth {} (must be finite, minDepth below maxDepth)", minDepth, maxDepth);
  runPreprocess(intensity, depth, rgb, depthMm, minDepth, maxDepth);
}

void Kernels::pyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut,
                      const DeviceImage<float>& intensityIn, const DeviceImage<float>& depthIn) {
  checks.requireImage(kPyramid, "intensityOut", intensityOut);
  checks.requireImage(kPyramid, "depthOut", depthOut);
  checks.requireImage(kPyramid, "intensityIn", intensityIn);
  checks.requireImage(kPyramid, "depthIn", depthIn);
  const uint2 in = intensityIn.size();
  checks.requireSameSize(kPyramid, "depthIn", depthIn.size(), "intensityIn", in);
  checks.requireSameSize(kPyramid, "depthOut", depthOut.size(), "intensityOut", intensityOut.size());
  // The 2x2 blocks tile an even size; of an odd one they would leave the last row or column out.
  checks.require(in.x % 2 == 0 && in.y % 2 == 0, kPyramid, "intensityIn {} has an odd side (a level halves an even size)",
          sizeText(in));
  checks.requireSize(kPyramid, "intensityOut", intensityOut.size(), {in.x / 2, in.y / 2},
              fmt::format("half of intensityIn {}", sizeText(in)));
  runPyramid(intensityOut, depthOut, intensityIn, depthIn);
}

void Kernels::gradients(DeviceImage<float>& gradient, const DeviceImage<float>& intensity,
                        const DeviceImage<float>& depth) {
  checks.requireImage(kGradients, "gradient", gradient);
  checks.requireImage(kGradients, "intensity", intensity);
  checks.requireImage(kGradients, "depth", depth);
  checks.requireSameSize(kGradients, "depth", depth.size(), "intensity", intensity.size());
  requireGradient(kGradients, "gradient", gradient.size(), "intensity", intensity.size());
  runGradients(gradient, intensity, depth);
}

void Kernels::residuals(DeviceImage<float4>& residual, DeviceImage<float>& jacobian, const LevelImages& reference,
                        const LevelImages& current, const DnaCamera& camera, const DnaWarp& warp,
                        const DnaUncertainty& uncertainty) {
  checks.requireImage(kResiduals, "residual", residual);
  checks.requireImage(kResiduals, "jacobian", jacobian);
  const uint2 size = residual.size();
  // The bilinear lookup reads a 2x2 block (math.h's dna_residualPixel).
  checks.require(size.x >= 2 && size.y >= 2, kResiduals, "residual {} has no 2x2 block to look up", sizeText(size));
  requireJacobian(kResiduals, "jacobian", jacobian.size(), "residual", size);
  auto requireLevel = [&](const LevelImages& level, const std::string& name) {
    checks.requireImage(kResiduals, name + ".intensity", level.intensity);
    checks.requireImage(kResiduals, name + ".depth", level.depth);
    checks.requireImage(kResiduals, name + ".gradient", level.gradient);
    checks.requireSameSize(kResiduals, name + ".intensity", level.intensity.size(), "residual", size);
    checks.requireSameSize(kResiduals, name + ".depth", level.depth.size(), "residual", size);
    requireGradient(kResiduals, name + ".gradient", level.gradient.size(), "residual", size);
  };
  requireLevel(reference, "reference");
  requireLevel(current, "current");
  // The projection divides by them.
  checks.require(std::isfinite(camera.fx) && std::isfinite(camera.fy) && camera.fx > 0 && camera.fy > 0, kResiduals,
          "camera fx {} and fy {} (must be finite and above 0)", camera.fx, camera.fy);
  runResiduals(residual, jacobian, reference, current, camera, warp, uncertainty);
}

void Kernels::weights(DeviceImage<float>& weight, const DeviceImage<float4>& residual,
                      const DnaWhitening& whitening) {
  checks.requireImage(kWeights, "weight", weight);
  checks.requireImage(kWeights, "residual", residual);
  checks.requireSameSize(kWeights, "weight", weight.size(), "residual", residual.size());
  runWeights(weight, residual, whitening);
}

ScaleSums Kernels::scale(const DeviceImage<float4>& residual, const DnaWhitening& whitening) {
  checks.requireImage(kScale, "residual", residual);
  return runScale(residual, whitening);
}

NormalEquations Kernels::normalEquations(const DeviceImage<float4>& residual, const DeviceImage<float>& jacobian,
                                         const DeviceImage<float>& weight, const DnaWhitening& whitening) {
  checks.requireImage(kNormalEquations, "residual", residual);
  checks.requireImage(kNormalEquations, "jacobian", jacobian);
  checks.requireImage(kNormalEquations, "weight", weight);
  requireJacobian(kNormalEquations, "jacobian", jacobian.size(), "residual", residual.size());
  checks.requireSameSize(kNormalEquations, "weight", weight.size(), "residual", residual.size());
  return runNormalEquations(residual, jacobian, weight, whitening);
}

}  // namespace slamperf::dnaslam
