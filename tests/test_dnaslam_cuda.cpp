// DNA-SLAM on the CUDA backend against the serial cpp backend, on fresh random inputs: every
// per-pixel kernel gives cpp's bits (the exact build, -fmad=false), every reduction method
// (cuda.reduction) gives cpp's sums within a stated tolerance and the deterministic ones the same
// bits on every run, an image of another backend is an error, and the pipeline on the synthetic
// room tracks as cpp does. Without a CUDA device every test that needs one skips, saying why ("no
// CUDA device: ...").
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "common/checks.h"
#include "cpp/dnaslam.h"
#include "cuda/dnaslam.h"
#include "cuda/dnaslam_launch.h"
#include "cuda/dnaslam_tracker.h"
#include "cuda/kfusion.h"
#include "datasets/dataset.h"
#include "dnaslam/kernels.h"
#include "dnaslam/math.h"
#include "dnaslam/params.h"
#include "dnaslam/pipeline.h"
#include "dnaslam/solve.h"
#include "dnaslam_expect.h"
#include "testing/dnaslam_inputs.h"
#include "testing/fixtures.h"
#include "device_skips.h"
#include "registry.h"
#include "testing/device_buffers.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the generators are the tests' vocabulary
using cuda::DnaReduction;
using testkit::kBackendPoison;
using testkit::kReferencePoison;
using testkit::poisoned;
using testkit::uploaded;

std::unique_ptr<Kernels> cudaKernels(DnaReduction reduction = cuda::DnaSlamOptions{}.reduction, bool fused = false,
                                     cuda::DnaTracking tracking = cuda::DnaTracking::host) {
  return cuda::makeDnaSlamKernels({"", fused, reduction, tracking});
}

std::vector<DnaReduction> everyReduction() {
  std::vector<DnaReduction> all;
  for (size_t i = 0; i < std::size(cuda::kDnaReductionNames); ++i) all.push_back(DnaReduction(i));
  return all;
}

const char* nameOf(DnaReduction r) { return cuda::kDnaReductionNames[int(r)]; }

// ---- parameters (no device needed) -------------------------------------------------------------------

// The registry declares cuda.reduction without CUDA's headers, so it restates the methods' names:
// they must be the enum's, in order, with DnaSlamOptions' default as the default.
TEST(DnaSlamCudaParams, ReductionChoicesAreTheEnumsWithTheOptionsDefault) {
  const ParamSet params(backendParamSpecs("dnaslam"));
  const auto spec = std::find_if(params.specs().begin(), params.specs().end(),
                                 [](const ParamSpec& s) { return s.name == "cuda.reduction"; });
  ASSERT_NE(spec, params.specs().end());
  EXPECT_EQ(spec->choices,
            std::vector<std::string>(std::begin(cuda::kDnaReductionNames), std::end(cuda::kDnaReductionNames)));
  EXPECT_EQ(params.choice("cuda.reduction"), nameOf(cuda::DnaSlamOptions{}.reduction));
  EXPECT_EQ(params.choice("cuda.reduction"), "shuffle");
}

TEST(DnaSlamCudaParams, TrackingChoicesAreTheEnumsWithTheOptionsDefault) {
  const ParamSet params(backendParamSpecs("dnaslam"));
  const auto spec = std::find_if(params.specs().begin(), params.specs().end(),
                                 [](const ParamSpec& s) { return s.name == "cuda.tracking"; });
  ASSERT_NE(spec, params.specs().end());
  EXPECT_EQ(spec->choices,
            std::vector<std::string>(std::begin(cuda::kDnaTrackingNames), std::end(cuda::kDnaTrackingNames)));
  EXPECT_EQ(params.choice("cuda.tracking"), cuda::kDnaTrackingNames[int(cuda::DnaSlamOptions{}.tracking)]);
}

TEST(DnaSlamCudaParams, WithoutADeviceTheRegistrySaysWhy) {
  const BackendStatus s = cuda::status();
  if (s.available) GTEST_SKIP() << "there is a CUDA device: " << s.detail;
  std::string why;
  EXPECT_FALSE(canRun("dnaslam", "cuda", &why));
  EXPECT_NE(why.find("no CUDA device"), std::string::npos) << why;
}

// ---- inputs --------------------------------------------------------------------------------------------

// A frame pair, uploaded to one backend, and the kernels' outputs there (each poisoned first).
struct Outputs {
  DeviceImage<float> refIntensity, refDepth, intensity, depth, weight;
  DeviceImage<float> refGradient, gradient, jacobian;  // planes (math.h)
  DeviceImage<float4> residual;
};

// sigma2 above 0, so that the structured-light term is computed too.
constexpr DnaUncertainty kUncertainty{0.0005f, 0.001f, 0.002f, 1.0f, 1};

// One pixel's normal-equation terms from a downloaded Jacobian image of `pixels` pixels a plane.
void normalTermsAt(const std::vector<float4>& residual, const std::vector<float>& jacobian,
                   const std::vector<float>& weight, size_t i, const DnaWhitening& m, float (&terms)[DNA_NORMAL_TERMS]) {
  dna_normalTerms(residual[i], dna_loadJacobian(jacobian.data() + i, int(residual.size())), weight[i], m, terms, 1);
}

// gradients, residuals and weights of the frame pair on `k`; poison marks what the kernels must write.
Outputs runKernels(Kernels& k, const RandomFrame& reference, const RandomFrame& current, const DnaWarp& warp,
               const DnaUncertainty& uncertainty, const DnaWhitening& whitening, uint8_t poison) {
  const uint2 size = reference.size;
  Outputs r;
  r.refIntensity = uploaded(k, reference.intensity, size);
  r.refDepth = uploaded(k, reference.depth, size);
  r.intensity = uploaded(k, current.intensity, size);
  r.depth = uploaded(k, current.depth, size);
  r.refGradient = poisoned<float>(k, gradientSize(size), poison);
  r.gradient = poisoned<float>(k, gradientSize(size), poison);
  k.gradients(r.refGradient, r.refIntensity, r.refDepth);
  k.gradients(r.gradient, r.intensity, r.depth);
  r.residual = poisoned<float4>(k, size, poison);
  r.jacobian = poisoned<float>(k, jacobianSize(size), poison);
  k.residuals(r.residual, r.jacobian, {r.refIntensity, r.refDepth, r.refGradient}, {r.intensity, r.depth, r.gradient},
              cameraFor(size), warp, uncertainty);
  r.weight = poisoned<float>(k, size, poison);
  k.weights(r.weight, r.residual, whitening);
  return r;
}

const DnaWhitening kWhitening = whiteningOf({2e-3, 1e-4, 0.5}, 5);

class DnaSlamCuda : public ::testing::Test {
 protected:
  void SetUp() override { rng_.seed(seed_); }
  void TearDown() override { reportSeedOnFailure(seed_); }
  uint64_t seed_ = testSeed();
  Rng rng_;
};

// ---- per-pixel kernels: cpp's bits ---------------------------------------------------------------------

TEST_F(DnaSlamCuda, PreprocessAndPyramidGiveCppsBits) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto cuda = cudaKernels();
  const auto cpp = makeCppKernels();
  // 166x122: no multiple of a block, and the pyramid (which takes an even size) halves it to odd sides.
  for (const uint2 size : {uint2{166, 122}, uint2{640, 480}}) {
    SCOPED_TRACE(sizeText(size));
    std::vector<uint8_t> rgb(3 * size_t(size.x) * size.y);
    std::vector<uint16_t> mm(size_t(size.x) * size.y);
    for (uint8_t& c : rgb) c = uint8_t(uniform(rng_, 0, 256));
    for (uint16_t& d : mm) d = uint16_t(uniform(rng_, 0, 10000));  // some outside [0.3, 6] m
    mm[0] = 0;
    const uint2 half{size.x / 2, size.y / 2};
    std::vector<float> out[2][4];  // [backend][intensity, depth, coarser intensity, coarser depth]
    Kernels* both[2] = {cpp.get(), cuda.get()};
    for (int b = 0; b < 2; ++b) {
      Kernels& k = *both[b];
      const uint8_t poison = b ? kBackendPoison : kReferencePoison;
      DeviceImage<float> intensity = poisoned<float>(k, size, poison), depth = poisoned<float>(k, size, poison);
      k.preprocess(intensity, depth, uploaded(k, rgb, {3 * size.x, size.y}), uploaded(k, mm, size), 0.3f, 6.0f);
      DeviceImage<float> coarseI = poisoned<float>(k, half, poison), coarseZ = poisoned<float>(k, half, poison);
      k.pyramid(coarseI, coarseZ, intensity, depth);
      out[b][0] = intensity.download(), out[b][1] = depth.download();
      out[b][2] = coarseI.download(), out[b][3] = coarseZ.download();
    }
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(sameBits(out[0][i], out[1][i], i < 2 ? size.x : half.x)) << "image " << i;
  }
}

TEST_F(DnaSlamCuda, GradientsResidualsAndWeightsGiveCppsBits) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto cuda = cudaKernels();
  const auto cpp = makeCppKernels();
  for (const uint2 size : {uint2{83, 61}, uint2{640, 480}})
    for (int enabled : {1, 0})
      for (float nu : {5.0f, 0.0f}) {
        SCOPED_TRACE(fmt::format("{}, uncertainty {}, nu {}", sizeText(size), enabled, nu));
        const RandomFrame reference = randomFrame(rng_, size), current = randomFrame(rng_, size);
        const DnaWarp warp = toWarp(smallMotion(rng_, 0.05, 0.03));
        DnaUncertainty u = kUncertainty;
        u.enabled = enabled;
        DnaWhitening m = kWhitening;
        m.nu = nu;
        const Outputs a = runKernels(*cpp, reference, current, warp, u, m, kReferencePoison);
        const Outputs b = runKernels(*cuda, reference, current, warp, u, m, kBackendPoison);
        EXPECT_TRUE(sameBits(a.refGradient.download(), b.refGradient.download(), size.x));
        EXPECT_TRUE(sameBits(a.gradient.download(), b.gradient.download(), size.x));
        EXPECT_TRUE(sameBits(a.residual.download(), b.residual.download(), size.x));
        EXPECT_TRUE(sameBits(a.jacobian.download(), b.jacobian.download(), size.x));
        EXPECT_TRUE(sameBits(a.weight.download(), b.weight.download(), size.x));
      }
}

// ---- reductions: every method -----------------------------------------------------------------------
//
// Every method adds the same float terms (cpp's bits, above) in double, in its own order; a double
// sum of L terms in any order is within about L eps sum|t| of the exact one (eps = 1.1e-16). cpp
// adds rows in order (a row's 16 lanes, then the lanes, then the rows: at most w / 16 + 16 + h terms
// in a chain, 1.3e-13 of sum|t| at 1200x1000); the
// deterministic methods add short per-thread chains and then trees: together within 1e-12 of sum|t|.
// The atomic methods may chain every pixel (1.3e-10 of sum|t| at 1.2 M pixels): within 1e-9.
// Relative to sum|t|, not to the sum, because the normal equations' right-hand sides cancel.

double toleranceOf(DnaReduction r) { return cuda::isDeterministic(r) ? 1e-12 : 1e-9; }

template <size_t N>
void expectNear(const std::array<double, N>& expected, const std::array<double, N>& actual,
                const std::array<double, N>& magnitude, double tolerance) {
  for (size_t k = 0; k < N; ++k)
    EXPECT_NEAR(actual[k], expected[k], tolerance * magnitude[k]) << "sum " << k << " of " << N;
}

class DnaSlamCudaReduction : public ::testing::TestWithParam<DnaReduction> {
 protected:
  void SetUp() override { rng_.seed(seed_); }
  void TearDown() override { reportSeedOnFailure(seed_); }
  uint64_t seed_ = testSeed();
  Rng rng_;
};

// 1200x1000: more pixels than 1024 blocks of 256 threads take at 4 each, so threads loop; 1x1 and
// 33x7: fewer pixels than a block has threads.
TEST_P(DnaSlamCudaReduction, ScaleAndNormalEquationsMatchCpp) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const DnaReduction method = GetParam();
  const auto cuda = cudaKernels(method);
  const auto cpp = makeCppKernels();
  for (const uint2 size : {uint2{640, 480}, uint2{1200, 1000}, uint2{83, 61}, uint2{33, 7}, uint2{2, 2}}) {
    SCOPED_TRACE(fmt::format("{} at {}", nameOf(method), sizeText(size)));
    const RandomFrame reference = randomFrame(rng_, size), current = randomFrame(rng_, size);
    const DnaWarp warp = toWarp(smallMotion(rng_, 0.05, 0.03));
    const Outputs a = runKernels(*cpp, reference, current, warp, kUncertainty, kWhitening, kReferencePoison);
    const Outputs b = runKernels(*cuda, reference, current, warp, kUncertainty, kWhitening, kBackendPoison);
    // sum |t| of each value, from the terms of math.h.
    const std::vector<float4> residual = a.residual.download();
    const std::vector<float> jacobian = a.jacobian.download();
    const std::vector<float> weight = a.weight.download();
    for (const DnaWhitening& m : {kWhitening, whiteningOf({1, 0, 1}, 0)}) {
      ScaleSums scaleMagnitude{};
      for (const float4& r : residual) {
        const float4 t = dna_scaleTerms(r, m);
        scaleMagnitude[0] += std::fabs(t.x), scaleMagnitude[1] += std::fabs(t.y);
        scaleMagnitude[2] += std::fabs(t.z), scaleMagnitude[3] += std::fabs(t.w);
      }
      const ScaleSums first = cuda->scale(b.residual, m), second = cuda->scale(b.residual, m);
      expectNear(cpp->scale(a.residual, m), first, scaleMagnitude, toleranceOf(method));
      if (cuda::isDeterministic(method)) {
        EXPECT_EQ(std::memcmp(&first, &second, sizeof first), 0) << "scale, rerun";
      }
    }
    NormalEquations magnitude{};
    for (size_t i = 0; i < residual.size(); ++i) {
      float terms[DNA_NORMAL_TERMS];
      normalTermsAt(residual, jacobian, weight, i, kWhitening, terms);
      for (int k = 0; k < DNA_NORMAL_TERMS; ++k) magnitude[k] += std::fabs(terms[k]);
    }
    const NormalEquations first = cuda->normalEquations(b.residual, b.jacobian, b.weight, kWhitening);
    const NormalEquations second = cuda->normalEquations(b.residual, b.jacobian, b.weight, kWhitening);
    expectNear(cpp->normalEquations(a.residual, a.jacobian, a.weight, kWhitening), first, magnitude,
               toleranceOf(method));
    if (cuda::isDeterministic(method)) {
      EXPECT_EQ(std::memcmp(&first, &second, sizeof first), 0) << "normal equations, rerun";
    }
    if (size.x >= 33) {
      EXPECT_GT(first[DNA_NORMAL_VALID], 0) << "the random warp should keep some pixels";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, DnaSlamCudaReduction, ::testing::ValuesIn(everyReduction()),
                         [](const auto& info) { return std::string(nameOf(info.param)); });

// nvcc's contraction changes the terms' last bits only: the fused variant, which the run parameter
// cuda.fmad selects, must compute the same function. Its residuals' validity may flip only where a
// warped point lands within rounding of the image's edge or of a depth test (at most 1 in 10^4
// pixels), and its normal equations stay within 1e-3 of sum|t| (terms that moved by a few ulps,
// some 1e-6, and each flipped pixel's whole terms, about 1 / pixels of sum|t| each).
TEST_F(DnaSlamCuda, FusedVariantStaysCloseToTheExactOne) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto exact = cudaKernels(DnaReduction::grid, false), fused = cudaKernels(DnaReduction::grid, true);
  EXPECT_NE(exact->device().info().description, fused->device().info().description);
  const uint2 size{640, 480};
  const RandomFrame reference = randomFrame(rng_, size), current = randomFrame(rng_, size);
  const DnaWarp warp = toWarp(smallMotion(rng_, 0.05, 0.03));
  const Outputs a = runKernels(*exact, reference, current, warp, kUncertainty, kWhitening, kReferencePoison);
  const Outputs b = runKernels(*fused, reference, current, warp, kUncertainty, kWhitening, kBackendPoison);
  const std::vector<float4> ra = a.residual.download(), rb = b.residual.download();
  const std::vector<float> jacobian = a.jacobian.download();
  const std::vector<float> weight = a.weight.download();
  size_t flipped = 0;
  NormalEquations magnitude{};
  for (size_t i = 0; i < ra.size(); ++i) {
    flipped += ra[i].w != rb[i].w;
    float terms[DNA_NORMAL_TERMS];
    normalTermsAt(ra, jacobian, weight, i, kWhitening, terms);
    for (int k = 0; k < DNA_NORMAL_TERMS; ++k) magnitude[k] += std::fabs(terms[k]);
  }
  EXPECT_LE(flipped, ra.size() / 10000) << "pixels valid in one variant only";
  expectNear(exact->normalEquations(a.residual, a.jacobian, a.weight, kWhitening),
             fused->normalEquations(b.residual, b.jacobian, b.weight, kWhitening), magnitude, 1e-3);
}

// ---- this backend's own checks (the interface's are in test_dnaslam_checks.cpp) -------------------

TEST_F(DnaSlamCuda, ImagesOfAnotherBackendAreRefused) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const auto cpp = makeCppKernels();
  const DeviceImage<float> host(cpp->device(), {16, 16});
  DeviceImage<float> depth(k->device(), {16, 16}), gradient(k->device(), gradientSize({16, 16}));
  try {
    k->gradients(gradient, host, depth);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another backend"), std::string::npos) << e.what();
  }
}

// ---- the pipeline --------------------------------------------------------------------------------------

struct Track {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<bool> tracked;
};

// The pipeline at its default parameters over the first `frames` frames of `spec`.
Track track(Kernels& kernels, const std::string& spec) {
  const auto data = openRgbdDataset(spec);
  const ParamSet params(paramSpecs());
  const std::unique_ptr<KernelTimer> timer = kernels.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(kernels, fromParams(params), data->depthSize(), *data->intrinsics(), *timer);
  Track t;
  RgbdFrame frame;
  std::vector<double> ms;
  std::vector<int> calls;
  while (data->next(frame)) {
    const FrameStatus status = pipeline.processFrame(frame.depthMm.data(), frame.rgb.data());
    timer->collect(ms, calls);
    t.poses.push_back(pipeline.pose());
    t.tracked.push_back(status.tracked);
  }
  return t;
}

// Per-pixel bits agree and the sums within rounding, but a level's iterations stop where the update
// falls below `convergence` (1e-5), and one more or fewer iteration in one backend moves its pose by
// about that much; frame to frame, such steps add up. 5 frames: within 1e-4 m and 1e-4 rad of cpp.
TEST_F(DnaSlamCuda, SyntheticRoomTracksAsCppDoes) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const char* room = "synthetic:room,noise=kinect,frames=5";
  const auto cpp = makeCppKernels();
  const Track reference = track(*cpp, room);
  for (const DnaReduction method : {cuda::DnaSlamOptions{}.reduction, DnaReduction::grid}) {
    SCOPED_TRACE(nameOf(method));
    const auto cuda = cudaKernels(method);
    const Track t = track(*cuda, room);
    ASSERT_EQ(t.poses.size(), reference.poses.size());
    for (size_t f = 0; f < t.poses.size(); ++f) {
      SCOPED_TRACE(fmt::format("frame {}", f));
      EXPECT_TRUE(t.tracked[f]);
      EXPECT_EQ(t.tracked[f], reference.tracked[f]);
      EXPECT_LT((t.poses[f].translation() - reference.poses[f].translation()).norm(), 1e-4);
      EXPECT_LT(Eigen::AngleAxisd(t.poses[f].rotation().transpose() * reference.poses[f].rotation()).angle(), 1e-4);
    }
  }
}

// ---- the device tracker (cuda.tracking=device) ---------------------------------------------------------

struct Statuses {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<FrameStatus> status;
  std::vector<std::vector<int>> calls;  // each frame's, by kernel
  std::vector<std::vector<double>> ms;
};

Statuses trackWith(Kernels& kernels, const std::string& spec, const ParamSet& params) {
  const auto data = openRgbdDataset(spec);
  const std::unique_ptr<KernelTimer> timer = kernels.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(kernels, fromParams(params), data->depthSize(), *data->intrinsics(), *timer);
  Statuses t;
  RgbdFrame frame;
  std::vector<double> ms;
  std::vector<int> calls;
  while (data->next(frame)) {
    t.status.push_back(pipeline.processFrame(frame.depthMm.data(), frame.rgb.data()));
    timer->collect(ms, calls);
    t.calls.push_back(calls);
    t.ms.push_back(ms);
    t.poses.push_back(pipeline.pose());
  }
  return t;
}

// The device tracker against the host loop on the same backend and reduction. grid gives both the
// same sums (the same kernels and launch shape) and the update the same bits up to applyTwist's sin
// and cos (an ulp apart on the device), so the two agree to rounding unless an update lands within
// rounding of `convergence`; shuffle's atomics add the blocks in any order, so the sums differ in
// their last bits, and a level may stop one iteration earlier or later in either, which moves its
// pose by about the convergence threshold (1e-5): as against cpp, 1e-4 m and 1e-4 rad over 5 frames,
// and the iteration counts within 1 a frame. The persistent tracker adds its blocks' sums in an
// order of its own (one block per multiprocessor), so it is held to shuffle's bounds against grid's
// host loop. Both weightings: none (the sample covariance every iteration) and dna (the re-weighted
// scale estimate).
TEST_F(DnaSlamCuda, DeviceTrackerTracksAsTheHostLoop) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const char* room = "synthetic:room,noise=kinect,frames=5";
  struct Mode {
    DnaReduction method;
    cuda::DnaTracking tracking;
  };
  for (const Mode mode : {Mode{DnaReduction::grid, cuda::DnaTracking::device},
                          Mode{DnaReduction::shuffle, cuda::DnaTracking::device},
                          Mode{DnaReduction::grid, cuda::DnaTracking::persistent}})
    for (const char* weighting : {"dna", "none"}) {
      SCOPED_TRACE(fmt::format("{}, cuda.tracking={}, weighting={}", nameOf(mode.method),
                               cuda::kDnaTrackingNames[int(mode.tracking)], weighting));
      ParamSet params(paramSpecs());
      params.set("weighting", weighting, "test");
      const auto host = cudaKernels(mode.method, false, cuda::DnaTracking::host);
      const auto device = cudaKernels(mode.method, false, mode.tracking);
      const Statuses reference = trackWith(*host, room, params);
      const Statuses t = trackWith(*device, room, params);
      ASSERT_EQ(t.poses.size(), reference.poses.size());
      for (size_t f = 0; f < t.poses.size(); ++f) {
        SCOPED_TRACE(fmt::format("frame {}", f));
        EXPECT_TRUE(t.status[f].tracked);
        EXPECT_EQ(t.status[f].tracked, reference.status[f].tracked);
        EXPECT_LE(std::abs(t.status[f].iterations - reference.status[f].iterations), 1);
        EXPECT_NEAR(t.status[f].residual, reference.status[f].residual, 1e-3 * reference.status[f].residual);
        EXPECT_NEAR(t.status[f].validFraction, reference.status[f].validFraction, 1e-3);
        EXPECT_LT((t.poses[f].translation() - reference.poses[f].translation()).norm(), 1e-4);
        EXPECT_LT(Eigen::AngleAxisd(t.poses[f].rotation().transpose() * reference.poses[f].rotation()).angle(), 1e-4);
        // The persistent launch's phases: a call for each iteration that ran, and time in each.
        if (mode.tracking == cuda::DnaTracking::persistent && f > 0) {
          for (const Kernel k : {kResiduals, kWeights, kNormalEquations}) {
            EXPECT_EQ(t.calls[f][k], t.status[f].iterations) << kKernels[k].name;
            EXPECT_GT(t.ms[f][k], 0.0) << kKernels[k].name;
          }
          EXPECT_GE(t.calls[f][kScale], t.status[f].iterations);
        }
      }
    }
}

TEST_F(DnaSlamCuda, DeviceTrackingTakesShuffleOrGrid) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const TrackRules rules = trackRules(fromParams(ParamSet(paramSpecs())));
  EXPECT_EQ(cudaKernels(DnaReduction::shuffle)->makeTracker(rules), nullptr);  // cuda.tracking=host
  EXPECT_NE(cudaKernels(DnaReduction::grid, false, cuda::DnaTracking::device)->makeTracker(rules), nullptr);
  // The persistent tracker sums by its own barriers, whatever the method.
  EXPECT_NE(cudaKernels(DnaReduction::cub, false, cuda::DnaTracking::persistent)->makeTracker(rules), nullptr);
  try {
    cudaKernels(DnaReduction::cub, false, cuda::DnaTracking::device)->makeTracker(rules);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cuda.tracking"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'cub'"), std::string::npos) << e.what();
  }
}

// The update kernel (exact build) computes solve.h's steps as the host does: the same inputs give
// the same bits, but for the pose after a solve, whose applyTwist calls sin and cos (the device's
// are within an ulp or two of glibc's): within 1e-12 there. Flags: a stopped level or scale
// estimate makes a step do nothing; the level's last solve clears them.
TEST_F(DnaSlamCuda, TrackUpdateIsSolveHsMathOnTheHost) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  using cuda::DnaTrackState;
  auto sameBits = [](const auto& a, const auto& b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  DnaTrackState s;
  std::memset(static_cast<void*>(&s), 0, sizeof s);
  const Eigen::Isometry3d start = smallMotion(rng_, 0.05, 0.03);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s.pose[4 * r + c] = start.matrix()(r, c);
  s.warp = warpOf(s.pose);
  s.sample = sampleWhitening();
  s.convergence = 1e-5f;
  s.nu = 5;
  s.scaleTolerance = 1e-2f;
  s.lastLevel = -1;

  // The sample covariance: sums of (r_I^2, r_I r~_Z, r~_Z^2) over n pixels.
  const double n = 10000;
  const double sample[4] = {n * uniform(rng_, 1e-4, 1e-2), n * uniform(rng_, -1e-4, 1e-4),
                            n * uniform(rng_, 0.2, 2), n};
  std::copy(sample, sample + 4, s.scaleTotals);
  ScaleEstimate expected{};
  startScale(expected, sample, s.nu);
  cuda::runTrackUpdate(*k, s, cuda::kTrackSampleScale, 2, false);
  EXPECT_TRUE(sameBits(s.scale.sigma, expected.sigma));
  EXPECT_TRUE(sameBits(s.scale.next, expected.next));
  EXPECT_TRUE(sameBits(s.scale.result, expected.result));
  EXPECT_EQ(s.scale.done, 0);
  EXPECT_EQ(s.scaleTotals[0], 0.0);  // consumed

  // A re-weighted step that changes Sigma by 30%, then one by 0.1%: it stops there.
  for (const double change : {1.3, 1.001}) {
    double sums[4];
    for (int i = 0; i < 3; ++i) sums[i] = change * n * (i == 0 ? expected.sigma.ii : i == 1 ? expected.sigma.iz : expected.sigma.zz);
    sums[3] = n;
    std::copy(sums, sums + 4, s.scaleTotals);
    scaleStep(expected, sums, s.nu, s.scaleTolerance);
    cuda::runTrackUpdate(*k, s, cuda::kTrackScaleStep, 2, false);
    EXPECT_TRUE(sameBits(s.scale.sigma, expected.sigma)) << change;
    EXPECT_TRUE(sameBits(s.scale.result, expected.result)) << change;
    EXPECT_EQ(s.scale.done, expected.done) << change;
  }
  EXPECT_EQ(s.scale.done, 1);
  // Stopped: another step leaves the estimate as it is.
  ScaleEstimate stopped;  // copied with its padding, for sameBits
  std::memcpy(static_cast<void*>(&stopped), &s.scale, sizeof stopped);
  s.scaleTotals[0] = s.scaleTotals[3] = 1;
  cuda::runTrackUpdate(*k, s, cuda::kTrackScaleStep, 2, false);
  EXPECT_TRUE(sameBits(s.scale, stopped));
  s.scaleTotals[0] = s.scaleTotals[3] = 0;

  // A solve from a well-conditioned system: A = J^T J + I, b small.
  Eigen::Matrix<double, 12, 6> J = Eigen::Matrix<double, 12, 6>::Random();
  const Eigen::Matrix<double, 6, 6> A = J.transpose() * J + Eigen::Matrix<double, 6, 6>::Identity();
  NormalEquations sums{};
  int m = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) sums[size_t(m++)] = A(i, j);
  for (int i = 0; i < 6; ++i) sums[size_t(DNA_NORMAL_RHS + i)] = uniform(rng_, -1e-3, 1e-3);
  sums[DNA_NORMAL_VALID] = n;
  std::copy(sums.begin(), sums.end(), s.normalTotals);
  double pose[16];
  std::copy(s.pose, s.pose + 16, pose);
  bool cholesky = false;
  const double step = solveAndUpdate(sums.data(), pose, cholesky);
  ASSERT_TRUE(cholesky);
  ASSERT_GT(step, 1e-5);
  cuda::runTrackUpdate(*k, s, cuda::kTrackSolve, 2, false);
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(s.pose[i], pose[i], 1e-12) << i;
  EXPECT_TRUE(sameBits(s.warp, warpOf(s.pose)));
  EXPECT_TRUE(std::equal(sums.begin(), sums.end(), s.last));
  EXPECT_EQ(s.normalTotals[0], 0.0);  // consumed
  EXPECT_EQ(s.iterations, 1);
  EXPECT_EQ(s.lastLevel, 2);
  EXPECT_EQ(s.solvePath[0], 1);
  EXPECT_EQ(s.levelDone, 0);  // the step is above convergence
  EXPECT_EQ(s.scale.done, 0);  // the next iteration's estimate starts

  // A zero right-hand side: a zero step, the level done; its later solves do nothing until the
  // level's last, which clears the flag for the next level.
  for (int i = 0; i < 6; ++i) sums[size_t(DNA_NORMAL_RHS + i)] = 0;
  std::copy(sums.begin(), sums.end(), s.normalTotals);
  cuda::runTrackUpdate(*k, s, cuda::kTrackSolve, 1, false);
  EXPECT_EQ(s.levelDone, 1);
  EXPECT_EQ(s.iterations, 2);
  DnaTrackState done;
  std::memcpy(static_cast<void*>(&done), &s, sizeof done);
  cuda::runTrackUpdate(*k, s, cuda::kTrackSampleScale, 1, false);
  cuda::runTrackUpdate(*k, s, cuda::kTrackSolve, 1, false);
  EXPECT_TRUE(sameBits(s, done));
  cuda::runTrackUpdate(*k, s, cuda::kTrackSolve, 1, true);
  EXPECT_EQ(s.levelDone, 0);
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(s.lastLevel, 1);
}

}  // namespace
}  // namespace slamperf::dnaslam

#endif  // SLAMPERF_HAVE_CUDA
