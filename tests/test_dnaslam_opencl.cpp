// DNA-SLAM on the OpenCL backend against the cpp reference, in both work-group layouts (CPU:
// rows of items; GPU: tiles, 256-item reductions; SLAMPERF_OPENCL_LAYOUT picks one on any device):
//   per-pixel kernels (preprocess, pyramid, gradients, residuals, weights): the same bits, on
//     random inputs and on a synthetic frame pair. Both compile math.h with contraction off, and
//     programs build with correctly rounded division and sqrt where the device has them (PoCL
//     does); on a device without them OpenCL allows 2.5 ulp for / and 3 for sqrt, and the
//     comparison falls back to kLooseRelative.
//   reductions (scale, normalEquations): the work-groups' sums added in another order than cpp's
//     rows, so within kSumTolerance of the sum of the terms' magnitudes (the bound on any
//     summation order's rounding) in double, kSumToleranceFloat where the device has no fp64;
//     the valid-pixel counts exactly.
//   the pipeline on synthetic:room: every frame's pose within kPoseTranslation / kPoseRotation.
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_OPENCL

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "cpp/dnaslam.h"
#include "datasets/dataset.h"
#include "dnaslam/kernels.h"
#include "dnaslam/math.h"
#include "dnaslam/params.h"
#include "dnaslam/pipeline.h"
#include "dnaslam_expect.h"
#include "testing/dnaslam_inputs.h"
#include "testing/device_buffers.h"
#include "testing/fixtures.h"
#include "opencl/dnaslam.h"
#include "opencl/runtime.h"
#include "device_skips.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the generators are the tests' vocabulary

// Per-pixel outputs on a device without IEEE division and sqrt: each float within this of cpp's.
constexpr double kLooseRelative = 1e-4;
// Reductions: |opencl - cpp| <= tolerance * sum over pixels of |term| (double sums of float
// terms: each addition's rounding is at most 2^-53 of that magnitude, and a few thousand of
// them stay far below 1e-12; float sums, 2^-24 each, over a tree of depth ~12 plus a few
// sequential adds per item).
constexpr double kSumTolerance = 1e-12;
constexpr double kSumToleranceFloat = 1e-5;
// The pipeline: per frame, metres and radians from cpp's pose.
constexpr double kPoseTranslation = 1e-5;
constexpr double kPoseRotation = 1e-5;


// Odd sizes, so that no work-group shape divides them.
constexpr uint2 kSize{83, 61};

class DnaSlamOpenCL : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (!testkit::haveOpenclDevice()) GTEST_SKIP() << "no OpenCL device: " << opencl::enumerate().problem;
    testkit::ScopedEnv layout("SLAMPERF_OPENCL_LAYOUT", GetParam());  // read when the backend is made
    opencl_ = opencl::makeDnaSlamKernels("");
    cpp_ = makeCppKernels();
    const opencl::DeviceEntry& device = opencl::selectDevice("");
    ieee_ = device.correctlyRoundedDivideSqrt;
    sumTolerance_ = device.fp64 ? kSumTolerance : kSumToleranceFloat;
    rng_.seed(seed_);
  }
  void TearDown() override { reportSeedOnFailure(seed_); }

  // The same bits (or, without IEEE divide/sqrt, each float within kLooseRelative).
  template <class T>
  ::testing::AssertionResult matches(const std::vector<T>& expected, const std::vector<T>& actual,
                                     unsigned width) const {
    if (ieee_ || expected.size() != actual.size()) return sameBits(expected, actual, width);
    static_assert(sizeof(T) % sizeof(float) == 0, "images of floats");
    const size_t n = expected.size() * sizeof(T) / sizeof(float);
    const float* e = reinterpret_cast<const float*>(expected.data());
    const float* a = reinterpret_cast<const float*>(actual.data());
    for (size_t i = 0; i < n; ++i)
      if (!(std::fabs(double(a[i]) - e[i]) <= kLooseRelative * std::fmax(std::fabs(double(e[i])), 1e-3)))
        return ::testing::AssertionFailure() << "float " << i << ": expected " << e[i] << ", got " << a[i];
    return ::testing::AssertionSuccess();
  }

  // Sums within sumTolerance_ of the terms' magnitudes; `exact` entries (pixel counts) equal.
  template <size_t N>
  void expectSums(const std::array<double, N>& expected, const std::array<double, N>& actual,
                  const std::array<double, N>& magnitude, const std::vector<size_t>& exact) const {
    double worst = 0;  // the largest deviation relative to its magnitude, reported for the record
    for (size_t k = 0; k < N; ++k) {
      if (std::find(exact.begin(), exact.end(), k) != exact.end()) {
        EXPECT_EQ(actual[k], expected[k]) << "sum " << k;
      } else {
        EXPECT_NEAR(actual[k], expected[k], sumTolerance_ * magnitude[k]) << "sum " << k;
        if (magnitude[k] > 0) worst = std::max(worst, std::fabs(actual[k] - expected[k]) / magnitude[k]);
      }
    }
    std::printf("[ RESULT   ] %zu sums: at most %.3g of their magnitude from cpp's\n", N, worst);
  }

  std::unique_ptr<Kernels> opencl_, cpp_;
  bool ieee_ = true;
  double sumTolerance_ = kSumTolerance;
  uint64_t seed_ = testSeed();
  Rng rng_;
};

// The magnitudes that bound the reductions' rounding: sums of |term| over the pixels.
ScaleSums scaleMagnitude(const std::vector<float4>& residual, const DnaWhitening& m) {
  ScaleSums sums{};
  for (const float4& r : residual) {
    const float4 t = dna_scaleTerms(r, m);
    sums[0] += std::fabs(t.x), sums[1] += std::fabs(t.y), sums[2] += std::fabs(t.z), sums[3] += std::fabs(t.w);
  }
  return sums;
}

NormalEquations normalMagnitude(const std::vector<float4>& residual, const std::vector<float>& jacobian,
                                const std::vector<float>& weight, const DnaWhitening& m) {
  NormalEquations sums{};
  const int pixels = int(residual.size());
  for (size_t i = 0; i < residual.size(); ++i) {
    float terms[DNA_NORMAL_TERMS];
    dna_normalTerms(residual[i], dna_loadJacobian(&jacobian[i], pixels), weight[i], m, terms, 1);
    for (int k = 0; k < DNA_NORMAL_TERMS; ++k) sums[size_t(k)] += std::fabs(terms[k]);
  }
  return sums;
}

const std::vector<size_t> kScaleCounts = {3};
const std::vector<size_t> kNormalCounts = {DNA_NORMAL_VALID};

TEST_P(DnaSlamOpenCL, PreprocessGivesCppBits) {
  std::vector<uint8_t> rgb(3 * size_t(kSize.x) * kSize.y);
  std::vector<uint16_t> mm(size_t(kSize.x) * kSize.y);
  for (uint8_t& c : rgb) c = uint8_t(uniform(rng_, 0, 256));
  for (uint16_t& d : mm) d = uint16_t(uniform(rng_, 0, 10000));  // some outside [0.3, 6] m
  mm[0] = 0;
  std::vector<float> intensity[2], depth[2];
  Kernels* both[2] = {cpp_.get(), opencl_.get()};
  for (int b = 0; b < 2; ++b) {
    Kernels& k = *both[b];
    DeviceImage<float> i = poisoned<float>(k, kSize, kBackendPoison), z = poisoned<float>(k, kSize, kBackendPoison);
    k.preprocess(i, z, uploaded(k, rgb, {3 * kSize.x, kSize.y}), uploaded(k, mm, kSize), 0.3f, 6.0f);
    intensity[b] = i.download();
    depth[b] = z.download();
  }
  EXPECT_TRUE(matches(intensity[0], intensity[1], kSize.x));
  EXPECT_TRUE(matches(depth[0], depth[1], kSize.x));
}

TEST_P(DnaSlamOpenCL, PyramidGivesCppBits) {
  const uint2 fine{2 * kSize.x, 2 * kSize.y};
  const RandomFrame f = randomFrame(rng_, fine);
  std::vector<float> intensity[2], depth[2];
  Kernels* both[2] = {cpp_.get(), opencl_.get()};
  for (int b = 0; b < 2; ++b) {
    Kernels& k = *both[b];
    DeviceImage<float> i = poisoned<float>(k, kSize, kBackendPoison), z = poisoned<float>(k, kSize, kBackendPoison);
    k.pyramid(i, z, uploaded(k, f.intensity, fine), uploaded(k, f.depth, fine));
    intensity[b] = i.download();
    depth[b] = z.download();
  }
  EXPECT_TRUE(matches(intensity[0], intensity[1], kSize.x));
  EXPECT_TRUE(matches(depth[0], depth[1], kSize.x));
}

TEST_P(DnaSlamOpenCL, GradientsGiveCppBits) {
  const RandomFrame f = randomFrame(rng_, kSize);  // with its gradients by dna_gradientPixel
  Kernels& k = *opencl_;
  DeviceImage<float> gradient = poisoned<float>(k, gradientSize(kSize), kBackendPoison);
  k.gradients(gradient, uploaded(k, f.intensity, kSize), uploaded(k, f.depth, kSize));
  EXPECT_TRUE(matches(f.gradient, gradient.download(), kSize.x));
}

// Every kernel in turn on the same random inputs: the per-pixel ones with cpp's bits, the
// reductions within the tolerance.
TEST_P(DnaSlamOpenCL, ResidualsWeightsAndReductionsMatchCpp) {
  for (int enabled : {1, 0}) {
    SCOPED_TRACE(enabled ? "dna uncertainty" : "no uncertainty");
    const RandomFrame reference = randomFrame(rng_, kSize), current = randomFrame(rng_, kSize);
    const DnaCamera camera = cameraFor(kSize);
    const DnaWarp warp = toWarp(smallMotion(rng_, 0.05, 0.03));
    const DnaUncertainty uncertainty{0.0005f, 0.001f, 0.002f, 1.0f, enabled};
    const DnaWhitening whitenings[2] = {whiteningOf({2e-3, 1e-4, 0.5}, 5), whiteningOf({1, 0, 1}, 0)};
    std::vector<float4> residual[2];
    std::vector<float> jacobian[2];
    std::vector<float> weight[2][2];
    ScaleSums scale[2][2];
    NormalEquations normal[2];
    Kernels* both[2] = {cpp_.get(), opencl_.get()};
    for (int b = 0; b < 2; ++b) {
      Kernels& k = *both[b];
      const DeviceImage<float> ri = uploaded(k, reference.intensity, kSize), rz = uploaded(k, reference.depth, kSize);
      const DeviceImage<float> rg = uploaded(k, reference.gradient, gradientSize(kSize));
      const DeviceImage<float> ci = uploaded(k, current.intensity, kSize), cz = uploaded(k, current.depth, kSize);
      const DeviceImage<float> cg = uploaded(k, current.gradient, gradientSize(kSize));
      DeviceImage<float4> r = poisoned<float4>(k, kSize, kBackendPoison);
      DeviceImage<float> J = poisoned<float>(k, jacobianSize(kSize), kBackendPoison);
      k.residuals(r, J, {ri, rz, rg}, {ci, cz, cg}, camera, warp, uncertainty);
      residual[b] = r.download();
      jacobian[b] = J.download();
      for (int m = 0; m < 2; ++m) {
        DeviceImage<float> w = poisoned<float>(k, kSize, kBackendPoison);
        k.weights(w, r, whitenings[m]);
        weight[b][m] = w.download();
        scale[b][m] = k.scale(r, whitenings[m]);
        if (m == 0) normal[b] = k.normalEquations(r, J, w, whitenings[m]);
      }
    }
    EXPECT_TRUE(matches(residual[0], residual[1], kSize.x));
    EXPECT_TRUE(matches(jacobian[0], jacobian[1], kSize.x));
    size_t valid = 0;
    for (const float4& r : residual[0]) valid += r.w > 0;
    EXPECT_GT(valid, residual[0].size() / 2) << "the random warp should keep most pixels";
    for (int m = 0; m < 2; ++m) {
      SCOPED_TRACE(m == 0 ? "Student-t" : "no robust weights");
      EXPECT_TRUE(matches(weight[0][m], weight[1][m], kSize.x));
      expectSums(scale[0][m], scale[1][m], scaleMagnitude(residual[0], whitenings[m]), kScaleCounts);
    }
    expectSums(normal[0], normal[1], normalMagnitude(residual[0], jacobian[0], weight[0][0], whitenings[0]),
               kNormalCounts);
    EXPECT_EQ(normal[1][DNA_NORMAL_VALID], double(valid));
  }
}

// An image larger than the reductions' groups times their items times 4 pixels (the most groups
// a device gets), so items loop over several pixels.
TEST_P(DnaSlamOpenCL, ReductionsOfLargeImages) {
  const uint2 large{640, 480};
  std::vector<float4> residual(size_t(large.x) * large.y);
  for (float4& r : residual) {
    const bool valid = uniform(rng_, 0, 1) < 0.8;
    r = valid ? float4{float(uniform(rng_, -0.2, 0.2)), float(uniform(rng_, -0.05, 0.05)),
                       float(uniform(rng_, 10, 500)), 1.0f}
              : float4{0, 0, 0, 0};
  }
  const DnaWhitening m = whiteningOf({2e-3, 1e-4, 0.5}, 5);
  const ScaleSums expected = cpp_->scale(uploaded(*cpp_, residual, large), m);
  const ScaleSums actual = opencl_->scale(uploaded(*opencl_, residual, large), m);
  expectSums(expected, actual, scaleMagnitude(residual, m), kScaleCounts);
  EXPECT_GT(expected[3], 0.7 * double(residual.size()));
}

// Two frames of the synthetic room through the chain the pipeline runs, on both backends.
TEST_P(DnaSlamOpenCL, SyntheticFramePairMatchesCpp) {
  const auto dataset = openRgbdDataset("synthetic:room,noise=tof,frames=2,width=320,height=240");
  RgbdFrame frames[2];
  ASSERT_TRUE(dataset->next(frames[0]));
  ASSERT_TRUE(dataset->next(frames[1]));
  const uint2 size = frames[0].depthSize, half{size.x / 2, size.y / 2};
  const Intrinsics in = *dataset->intrinsics();
  const DnaCamera camera{in.fx, in.fy, in.cx, in.cy};
  const DnaWarp warp = toWarp(frames[1].groundTruth.inverse() * frames[0].groundTruth);
  const DnaUncertainty uncertainty{0.0005f, 0.001f, 0.002f, 1.0f, 1};
  const DnaWhitening whitening = whiteningOf({2e-3, 1e-4, 0.5}, 5);

  struct Outputs {
    std::vector<std::vector<float>> images;  // both frames' intensity and depth at both levels
    std::vector<std::vector<float>> gradients;
    std::vector<float4> residual;
    std::vector<float> jacobian;
    std::vector<float> weight;
    ScaleSums scale;
    NormalEquations normal;
  } out[2];
  Kernels* both[2] = {cpp_.get(), opencl_.get()};
  for (int b = 0; b < 2; ++b) {
    Kernels& k = *both[b];
    struct Level {
      DeviceImage<float> intensity, depth;
      DeviceImage<float> gradient;
    };
    std::vector<std::vector<Level>> levels(2);
    for (int f = 0; f < 2; ++f) {
      const DeviceImage<uint8_t> rgb = uploaded(k, frames[f].rgb, {3 * size.x, size.y});
      const DeviceImage<uint16_t> mm = uploaded(k, frames[f].depthMm, size);
      levels[f].push_back({poisoned<float>(k, size, kBackendPoison), poisoned<float>(k, size, kBackendPoison), poisoned<float>(k, gradientSize(size), kBackendPoison)});
      levels[f].push_back({poisoned<float>(k, half, kBackendPoison), poisoned<float>(k, half, kBackendPoison), poisoned<float>(k, gradientSize(half), kBackendPoison)});
      k.preprocess(levels[f][0].intensity, levels[f][0].depth, rgb, mm, 0.3f, 6.0f);
      k.pyramid(levels[f][1].intensity, levels[f][1].depth, levels[f][0].intensity, levels[f][0].depth);
      for (Level& l : levels[f]) {
        k.gradients(l.gradient, l.intensity, l.depth);
        out[b].images.push_back(l.intensity.download());
        out[b].images.push_back(l.depth.download());
        out[b].gradients.push_back(l.gradient.download());
      }
    }
    const Level &ref = levels[0][0], &cur = levels[1][0];
    DeviceImage<float4> r = poisoned<float4>(k, size, kBackendPoison);
    DeviceImage<float> J = poisoned<float>(k, jacobianSize(size), kBackendPoison);
    k.residuals(r, J, {ref.intensity, ref.depth, ref.gradient}, {cur.intensity, cur.depth, cur.gradient}, camera,
                warp, uncertainty);
    DeviceImage<float> w = poisoned<float>(k, size, kBackendPoison);
    k.weights(w, r, whitening);
    out[b].scale = k.scale(r, whitening);
    out[b].normal = k.normalEquations(r, J, w, whitening);
    out[b].residual = r.download();
    out[b].jacobian = J.download();
    out[b].weight = w.download();
  }
  for (size_t i = 0; i < out[0].images.size(); ++i)
    EXPECT_TRUE(matches(out[0].images[i], out[1].images[i], out[0].images[i].size() == size.x * size.y ? size.x : half.x))
        << "frame " << i / 4 << (i % 2 ? " depth" : " intensity") << " level " << (i / 2) % 2;
  for (size_t i = 0; i < out[0].gradients.size(); ++i)
    EXPECT_TRUE(matches(out[0].gradients[i], out[1].gradients[i], i % 2 ? half.x : size.x)) << "gradient " << i;
  EXPECT_TRUE(matches(out[0].residual, out[1].residual, size.x));
  EXPECT_TRUE(matches(out[0].jacobian, out[1].jacobian, size.x));
  EXPECT_TRUE(matches(out[0].weight, out[1].weight, size.x));
  expectSums(out[0].scale, out[1].scale, scaleMagnitude(out[0].residual, whitening), kScaleCounts);
  expectSums(out[0].normal, out[1].normal,
             normalMagnitude(out[0].residual, out[0].jacobian, out[0].weight, whitening), kNormalCounts);
  EXPECT_GT(out[0].normal[DNA_NORMAL_VALID], 0.5 * size.x * size.y) << "a meaningful frame pair";
}

INSTANTIATE_TEST_SUITE_P(Layouts, DnaSlamOpenCL, ::testing::Values("cpu", "gpu"),
                         [](const auto& info) { return info.param; });

// ---- the pipeline ----

struct Track {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<FrameStatus> status;
};

Track runPipeline(Kernels& kernels, const std::string& spec) {
  const auto dataset = openRgbdDataset(spec);
  const Params params = fromParams(ParamSet(paramSpecs()));
  const auto timer = kernels.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(kernels, params, dataset->depthSize(), *dataset->intrinsics(), *timer);
  Track track;
  RgbdFrame frame;
  std::vector<double> ms;
  std::vector<int> calls;
  while (dataset->next(frame)) {
    track.status.push_back(pipeline.processFrame(frame.depthMm.data(), frame.rgb.data()));
    timer->collect(ms, calls);  // as a run does: releases the frame's profiling events
    track.poses.push_back(pipeline.pose());
  }
  return track;
}

TEST(DnaSlamOpenCLPipeline, SyntheticRoomFollowsCpp) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const std::string room = "synthetic:room,noise=tof,frames=6,width=320,height=240";
  const std::unique_ptr<Kernels> cpp = makeCppKernels(), ocl = opencl::makeDnaSlamKernels("");
  const Track expected = runPipeline(*cpp, room), actual = runPipeline(*ocl, room);
  ASSERT_EQ(expected.poses.size(), 6u);
  ASSERT_EQ(actual.poses.size(), expected.poses.size());
  double worstTranslation = 0, worstRotation = 0;
  for (size_t f = 0; f < expected.poses.size(); ++f) {
    SCOPED_TRACE(fmt::format("frame {}", f));
    EXPECT_TRUE(expected.status[f].tracked);
    EXPECT_EQ(actual.status[f].tracked, expected.status[f].tracked);
    EXPECT_EQ(actual.status[f].iterations, expected.status[f].iterations);
    const Eigen::Isometry3d difference = expected.poses[f].inverse() * actual.poses[f];
    const double translation = difference.translation().norm();
    const double rotation = Eigen::AngleAxisd(difference.rotation()).angle();
    worstTranslation = std::max(worstTranslation, translation);
    worstRotation = std::max(worstRotation, rotation);
    EXPECT_LT(translation, kPoseTranslation);
    EXPECT_LT(rotation, kPoseRotation);
  }
  std::printf("[ RESULT   ] opencl vs cpp over %zu frames: at most %.3g m, %.3g rad apart\n", expected.poses.size(),
              worstTranslation, worstRotation);
  EXPECT_GT(expected.poses.back().translation().norm(), 1e-3) << "the camera should have moved";
}

// A device selector that matches no device is an Error (listing the devices found).
TEST(DnaSlamOpenCLPipeline, MakingKernelsOfAnotherDeviceIsAnError) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  EXPECT_THROW(opencl::makeDnaSlamKernels("no-such-device-anywhere"), Error);
}

}  // namespace
}  // namespace slamperf::dnaslam

#endif  // SLAMPERF_HAVE_OPENCL
