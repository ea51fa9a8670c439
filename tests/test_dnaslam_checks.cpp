// The DNA-SLAM interface's argument checks (dnaslam/kernels.cpp), on every backend: each kernel
// refuses an image that is not allocated or is empty, images whose sizes do not go together and
// parameters no kernel can use, with the same message on every backend and before it writes
// anything; a call that just fits still runs.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dnaslam/kernels.h"
#include "dnaslam/pipeline.h"
#include "registry.h"
#include "testing/checks_fixture.h"

namespace slamperf::dnaslam {
namespace {

constexpr uint2 kSize{16, 16};
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInfinity = std::numeric_limits<float>::infinity();
constexpr DnaCamera kCamera{10, 10, 7.5f, 7.5f};
constexpr DnaUncertainty kUncertainty{0.0005f, 0.001f, 0.002f, 1.0f, 1};
constexpr DnaWhitening kWhitening{1, 0, 1, 5};

class DnaSlamChecksTest : public testkit::ChecksTest<Kernels> {
 protected:
  std::string kernelSet() const override { return "dnaslam"; }
  // Inputs: zeros (intensity 0, no depth).
  template <class T>
  DeviceImage<T> zeros(uint2 size) {
    return filled<T>(size, 0);
  }
};

TEST_P(DnaSlamChecksTest, PreprocessTakesImagesOfOneSizeRgbOfThreeBytesAPixelAndADepthRange) {
  DeviceImage<float> intensity = filled<float>(kSize), depth = filled<float>(kSize), low = filled<float>({16, 8});
  const DeviceImage<uint8_t> rgb = zeros<uint8_t>({48, 16}), grey = zeros<uint8_t>(kSize);
  const DeviceImage<uint16_t> mm = zeros<uint16_t>(kSize), narrow = zeros<uint16_t>({8, 16});
  const DeviceImage<uint16_t> noColumns = zeros<uint16_t>({0, 16});
  DeviceImage<float> unallocated;
  expectRefused("dnaslam preprocess: intensity is not allocated", depth,
                [&] { kernels_->preprocess(unallocated, depth, rgb, mm, 0.1f, 8); });
  expectRefused("dnaslam preprocess: depthMm 0x16 is empty", intensity,
                [&] { kernels_->preprocess(intensity, depth, rgb, noColumns, 0.1f, 8); });
  expectRefused("dnaslam preprocess: depth 16x8 and intensity 16x16 differ in size", intensity,
                [&] { kernels_->preprocess(intensity, low, rgb, mm, 0.1f, 8); });
  expectRefused("dnaslam preprocess: depthMm 8x16 and intensity 16x16 differ in size", intensity,
                [&] { kernels_->preprocess(intensity, depth, rgb, narrow, 0.1f, 8); });
  expectRefused("dnaslam preprocess: rgb 16x16 is not 48x16 (3 bytes a pixel of intensity 16x16)", intensity,
                [&] { kernels_->preprocess(intensity, depth, grey, mm, 0.1f, 8); });
  struct DepthRange {
    float minDepth, maxDepth;
    const char* text;
  };
  for (const DepthRange& range : {DepthRange{8, 0.1f, "8 and maxDepth 0.1"}, DepthRange{1, 1, "1 and maxDepth 1"},
                                  DepthRange{kNaN, 8, "nan and maxDepth 8"},
                                  DepthRange{0.1f, kInfinity, "0.1 and maxDepth inf"}})
    expectRefused(
        fmt::format("dnaslam preprocess: minDepth {} (must be finite, minDepth below maxDepth)", range.text), intensity,
        [&] { kernels_->preprocess(intensity, depth, rgb, mm, range.minDepth, range.maxDepth); });
  expectRuns("images of one size", [&] { kernels_->preprocess(intensity, depth, rgb, mm, 0.1f, 8); });
}

TEST_P(DnaSlamChecksTest, PyramidHalvesAnEvenSizedLevel) {
  const DeviceImage<float> in = zeros<float>(kSize), low = zeros<float>({16, 8}), odd = zeros<float>({15, 15});
  const DeviceImage<float> noRows = zeros<float>({16, 0});
  DeviceImage<float> half = filled<float>({8, 8}), depthHalf = filled<float>({8, 8});
  DeviceImage<float> wide = filled<float>({9, 8}), quarter = filled<float>({4, 4}), seven = filled<float>({7, 7});
  DeviceImage<float> moved = filled<float>({8, 8});
  const DeviceImage<float> taken = std::move(moved);  // leaves `moved` with its size but no buffer
  expectRefused("dnaslam pyramid: depthOut is not allocated", half,
                [&] { kernels_->pyramid(half, moved, in, in); });
  expectRefused("dnaslam pyramid: intensityIn 16x0 is empty", half,
                [&] { kernels_->pyramid(half, depthHalf, noRows, in); });
  expectRefused("dnaslam pyramid: depthIn 16x8 and intensityIn 16x16 differ in size", half,
                [&] { kernels_->pyramid(half, depthHalf, in, low); });
  expectRefused("dnaslam pyramid: depthOut 4x4 and intensityOut 8x8 differ in size", half,
                [&] { kernels_->pyramid(half, quarter, in, in); });
  expectRefused("dnaslam pyramid: intensityIn 15x15 has an odd side (a level halves an even size)", seven,
                [&] { kernels_->pyramid(seven, seven, odd, odd); });
  expectRefused("dnaslam pyramid: intensityOut 9x8 is not 8x8 (half of intensityIn 16x16)", wide,
                [&] { kernels_->pyramid(wide, wide, in, in); });
  expectRefused("dnaslam pyramid: intensityOut 4x4 is not 8x8 (half of intensityIn 16x16)", quarter,
                [&] { kernels_->pyramid(quarter, quarter, in, in); });
  expectRuns("half of 16x16", [&] { kernels_->pyramid(half, depthHalf, in, in); });
  DeviceImage<float> one = filled<float>({1, 1});
  const DeviceImage<float> two = zeros<float>({2, 2});
  expectRuns("1x1 of 2x2", [&] { kernels_->pyramid(one, one, two, two); });
}

TEST_P(DnaSlamChecksTest, GradientsArePlanesOfAnIntensityAndDepthOfOneSize) {
  const DeviceImage<float> intensity = zeros<float>(kSize), small = zeros<float>({8, 8});
  const DeviceImage<float> unallocated;
  DeviceImage<float> gradient = filled<float>(gradientSize(kSize)), onePlane = filled<float>(kSize);
  expectRefused("dnaslam gradients: depth is not allocated", gradient,
                [&] { kernels_->gradients(gradient, intensity, unallocated); });
  expectRefused("dnaslam gradients: depth 8x8 and intensity 16x16 differ in size", gradient,
                [&] { kernels_->gradients(gradient, intensity, small); });
  expectRefused("dnaslam gradients: gradient 16x16 is not 16x48 (3 planes of intensity 16x16)", onePlane,
                [&] { kernels_->gradients(onePlane, intensity, intensity); });
  expectRuns("gradientSize planes", [&] { kernels_->gradients(gradient, intensity, intensity); });
}

TEST_P(DnaSlamChecksTest, ResidualsTakeLevelsOfTheResidualsSizeAndACamera) {
  const DeviceImage<float> a = zeros<float>(kSize), small = zeros<float>({8, 8}), unallocated;
  const DeviceImage<float> g = zeros<float>(gradientSize(kSize));
  DeviceImage<float4> residual = filled<float4>(kSize);
  DeviceImage<float> J = filled<float>(jacobianSize(kSize)), onePlanes = filled<float>(gradientSize(kSize));
  const DnaWarp warp = toWarp(Eigen::Isometry3d::Identity());
  auto call = [&](DeviceImage<float4>& r, DeviceImage<float>& jacobian, const LevelImages& reference,
                  const LevelImages& current, const DnaCamera& camera = kCamera) {
    return [&, camera] { kernels_->residuals(r, jacobian, reference, current, camera, warp, kUncertainty); };
  };
  const LevelImages level{a, a, g};
  expectRefused("dnaslam residuals: current.gradient is not allocated", residual,
                call(residual, J, level, {a, a, unallocated}));
  expectRefused("dnaslam residuals: reference.intensity 8x8 and residual 16x16 differ in size", residual,
                call(residual, J, {small, a, g}, level));
  expectRefused("dnaslam residuals: current.depth 8x8 and residual 16x16 differ in size", residual,
                call(residual, J, level, {a, small, g}));
  expectRefused("dnaslam residuals: reference.gradient 16x16 is not 16x48 (3 planes of residual 16x16)", residual,
                call(residual, J, {a, a, a}, level));
  expectRefused("dnaslam residuals: jacobian 16x48 is not 16x192 (12 planes of residual 16x16)", residual,
                call(residual, onePlanes, level, level));
  for (const uint2 size : {uint2{1, 1}, uint2{16, 1}}) {
    DeviceImage<float4> thin = filled<float4>(size);
    DeviceImage<float> thinJ = filled<float>(jacobianSize(size));
    const DeviceImage<float> i = zeros<float>(size), ig = zeros<float>(gradientSize(size));
    expectRefused(fmt::format("dnaslam residuals: residual {}x{} has no 2x2 block to look up", size.x, size.y), thin,
                  call(thin, thinJ, {i, i, ig}, {i, i, ig}));
  }
  for (const auto& [camera, text] : {std::pair<DnaCamera, const char*>{{0, 10, 7.5f, 7.5f}, "fx 0 and fy 10"},
                                     {{10, -10, 7.5f, 7.5f}, "fx 10 and fy -10"},
                                     {{kNaN, 10, 7.5f, 7.5f}, "fx nan and fy 10"},
                                     {{10, kInfinity, 7.5f, 7.5f}, "fx 10 and fy inf"}})
    expectRefused(fmt::format("dnaslam residuals: camera {} (must be finite and above 0)", text), residual,
                  call(residual, J, level, level, camera));
  expectRuns("levels of the residual's size", call(residual, J, level, level));
  DeviceImage<float4> tiny = filled<float4>({2, 2});
  DeviceImage<float> tinyJ = filled<float>(jacobianSize({2, 2}));
  const DeviceImage<float> t = zeros<float>({2, 2}), tg = zeros<float>(gradientSize({2, 2}));
  expectRuns("a 2x2 image", call(tiny, tinyJ, {t, t, tg}, {t, t, tg}));
}

TEST_P(DnaSlamChecksTest, WeightsTakeAResidualOfTheirSize) {
  const DeviceImage<float4> residual = zeros<float4>(kSize), unallocated;
  DeviceImage<float> weight = filled<float>(kSize), small = filled<float>({8, 8});
  expectRefused("dnaslam weights: residual is not allocated", weight,
                [&] { kernels_->weights(weight, unallocated, kWhitening); });
  expectRefused("dnaslam weights: weight 8x8 and residual 16x16 differ in size", small,
                [&] { kernels_->weights(small, residual, kWhitening); });
  expectRuns("one size", [&] { kernels_->weights(weight, residual, kWhitening); });
}

TEST_P(DnaSlamChecksTest, ScaleTakesANonEmptyResidual) {
  const DeviceImage<float4> residual = zeros<float4>(kSize), empty = zeros<float4>({0, 0}), unallocated;
  const DeviceImage<float> unchanged = filled<float>({1, 1});  // scale writes no image
  expectRefused("dnaslam scale: residual is not allocated", unchanged,
                [&] { kernels_->scale(unallocated, kWhitening); });
  expectRefused("dnaslam scale: residual 0x0 is empty", unchanged, [&] { kernels_->scale(empty, kWhitening); });
  expectRuns("a residual", [&] { kernels_->scale(residual, kWhitening); });
}

TEST_P(DnaSlamChecksTest, NormalEquationsTakeAJacobianAndWeightOfTheResidualsSize) {
  const DeviceImage<float4> residual = zeros<float4>(kSize), empty = zeros<float4>({0, 0});
  const DeviceImage<float> J = zeros<float>(jacobianSize(kSize)), weight = zeros<float>(kSize), unallocated;
  const DeviceImage<float> onePlanes = zeros<float>(gradientSize(kSize)), small = zeros<float>({8, 8});
  const DeviceImage<float> unchanged = filled<float>({1, 1});  // normalEquations writes no image
  expectRefused("dnaslam normalEquations: residual 0x0 is empty", unchanged,
                [&] { kernels_->normalEquations(empty, J, weight, kWhitening); });
  expectRefused("dnaslam normalEquations: weight is not allocated", unchanged,
                [&] { kernels_->normalEquations(residual, J, unallocated, kWhitening); });
  expectRefused("dnaslam normalEquations: jacobian 16x48 is not 16x192 (12 planes of residual 16x16)", unchanged,
                [&] { kernels_->normalEquations(residual, onePlanes, weight, kWhitening); });
  expectRefused("dnaslam normalEquations: weight 8x8 and residual 16x16 differ in size", unchanged,
                [&] { kernels_->normalEquations(residual, J, small, kWhitening); });
  expectRuns("jacobianSize planes and a weight of one size",
             [&] { kernels_->normalEquations(residual, J, weight, kWhitening); });
}

INSTANTIATE_TEST_SUITE_P(Backends, DnaSlamChecksTest, ::testing::ValuesIn(testkit::backendNames()),
                         testkit::backendName);

}  // namespace
}  // namespace slamperf::dnaslam
