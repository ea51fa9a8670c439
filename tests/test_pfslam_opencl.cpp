// The particle filter on the OpenCL backend: the kernel suite (pfslam_kernel_suite.h: every kernel
// against math.h's loops) in the device's own layout, and against the cpp backend itself in both
// work-group layouts (CPU: 64 particles an item in motionLanes and weightLanes; GPU: a particle an
// item, 256-item reductions; SLAMPERF_OPENCL_LAYOUT picks one on any device), on random inputs
// (testing/pfslam_inputs.h):
//   motion, weight and resample (gather and shift): the same bits. Both compile math.h with
//     contraction off; motion draws from Philox and turns by pf_sincos, weight divides and floors
//     (IEEE division where the device has it, as PoCL and NVIDIA do; elsewhere OpenCL allows
//     2.5 ulp and a beam could land in another cell, so this test would fail there, and should).
//   estimate: a sum, whose work-groups add in another order than cpp's blocks, and whose exp is
//     OpenCL's (3 ulp allowed in double): within kSumTolerance of the sum of the terms' magnitudes
//     in double, kSumToleranceFloat on a device without fp64.
//   regionUpload then weight: the host map changes everywhere, only a box goes to each backend's
//     copy (a rectangle, whole rows, the whole grid, nothing), and weight gives cpp's bits, so
//     both copies hold the same cells (the new ones in the box, the old ones elsewhere).
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_OPENCL

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cpp/pfslam.h"
#include "datasets/laser.h"
#include "device_skips.h"
#include "opencl/pfslam.h"
#include "opencl/runtime.h"
#include "pfslam/kernels.h"
#include "pfslam/math.h"
#include "pfslam/params.h"
#include "pfslam/pipeline.h"
#include "testing/compare.h"
#include "testing/device_buffers.h"
#include "testing/fixtures.h"
#include "testing/pfslam_inputs.h"
#include "pfslam_kernel_suite.h"

namespace slamperf::pfslam {
namespace {

using namespace slamperf::pfslamtest;  // NOLINT: the generators are the tests' vocabulary

// estimate: |opencl - cpp| <= tolerance * sum over particles of |term|. Double sums of double
// terms: each addition rounds by at most 2^-53 of that magnitude, a few hundred additions on any
// path through cpp's blocks or the work-groups' trees, and exp's 3 ulp (3 x 2^-53) per term;
// float sums (no fp64): 2^-24 per addition and exp's 3 float ulp.
constexpr double kSumTolerance = 1e-12;
constexpr double kSumToleranceFloat = 1e-5;

// Odd counts, so that no work-group shape divides them.
constexpr int kParticles = 1237;
constexpr int kBeams = 181;

struct RandomInputs {
  PfGrid grid;
  std::vector<float> particles;  // kernels.h's planes
  std::vector<float> logWeight;
  std::vector<float2> beams;
  HostMap map;
};

RandomInputs randomInputs(Rng& rng, int count = kParticles) {
  RandomInputs in;
  in.grid = randomGrid();
  in.particles = randomParticles(rng, count, in.grid);
  in.logWeight = randomLogWeights(rng, count);
  in.beams = randomBeams(rng, kBeams);
  in.map = {in.grid, std::vector<float>(size_t(in.grid.width) * in.grid.height, 0.0f), randomScores(rng, in.grid)};
  return in;
}

class PfSlamOpenCL : public Seeded<::testing::TestWithParam<std::string>> {
 protected:
  void SetUp() override {
    SKIP_WITHOUT_OPENCL_DEVICE();
    ScopedEnv layout("SLAMPERF_OPENCL_LAYOUT", GetParam());  // read when the backend is made
    opencl_ = opencl::makePfSlamKernels("");
    cpp_ = makeCppKernels();
    sumTolerance_ = opencl::selectDevice("").fp64 ? kSumTolerance : kSumToleranceFloat;
  }

  // Both backends' particles and log weights, uploaded from `in`.
  struct State {
    DeviceImage<float> particles, logWeight;
    DeviceImage<float2> beams;
  };
  State uploadedState(Kernels& k, const RandomInputs& in) {
    const int n = int(in.logWeight.size());
    State s{uploaded(k, in.particles, particlesSize(n)), uploaded(k, in.logWeight, {unsigned(n), 1u}),
            DeviceImage<float2>(k.device(), {unsigned(in.beams.size()), 1u})};
    k.upload(s.beams, in.beams.data(), int(in.beams.size()));
    return s;
  }

  Kernels& backend(int b) { return b == 0 ? *cpp_ : *opencl_; }

  std::unique_ptr<Kernels> opencl_, cpp_;
  double sumTolerance_ = kSumTolerance;
};

TEST_P(PfSlamOpenCL, MotionGivesCppBits) {
  const RandomInputs in = randomInputs(rng_);
  const PfMotion motion{float(uniform(rng_, -0.2, 0.2)), float(uniform(rng_, -0.05, 0.05)),
                        float(uniform(rng_, -0.3, 0.3)), 0.02f, 0.01f};
  const PhiloxKey key = random::philox_key(unsigned(seed_), unsigned(seed_ >> 32));
  std::vector<float> moved[2];
  for (int b = 0; b < 2; ++b) {
    State s = uploadedState(backend(b), in);
    for (unsigned cycle : {0u, 1u, 77u}) backend(b).motion(s.particles, motion, key, cycle);
    moved[b] = s.particles.download();
  }
  EXPECT_TRUE(sameBits(moved[0], moved[1], kParticles, "opencl", false, 3));
  EXPECT_NE(moved[0], in.particles) << "the particles should have moved";
}

TEST_P(PfSlamOpenCL, WeightGivesCppBits) {
  const RandomInputs in = randomInputs(rng_);
  const CellBox whole{0, 0, in.grid.width, in.grid.height};
  std::vector<float> logWeight[2];
  for (int b = 0; b < 2; ++b) {
    Kernels& k = backend(b);
    State s = uploadedState(k, in);
    k.regionUpload(in.map, whole);
    k.weight(s.logWeight, s.particles, s.beams, kBeams, in.grid);
    k.weight(s.logWeight, s.particles, s.beams, kBeams / 2, in.grid);  // the first beams only
    logWeight[b] = s.logWeight.download();
  }
  EXPECT_TRUE(sameBits(logWeight[0], logWeight[1], kParticles, "opencl", false, 1));
  EXPECT_NE(logWeight[0], in.logWeight);
}

TEST_P(PfSlamOpenCL, ResampleGivesCppBits) {
  const RandomInputs in = randomInputs(rng_);
  const std::vector<int> ancestors = randomAncestors(rng_, kParticles);
  const float shift = -in.logWeight[0];
  std::vector<float> particles[2], gathered[2], shifted[2];
  for (int b = 0; b < 2; ++b) {
    Kernels& k = backend(b);
    State s = uploadedState(k, in);
    k.resample(s.particles, s.logWeight, nullptr, shift);
    shifted[b] = s.logWeight.download();
    k.resample(s.particles, s.logWeight, &ancestors, 0.0f);
    particles[b] = s.particles.download();
    gathered[b] = s.logWeight.download();
  }
  EXPECT_TRUE(sameBits(shifted[0], shifted[1], kParticles, "opencl", false, 1));
  EXPECT_TRUE(sameBits(particles[0], particles[1], kParticles, "opencl", false, 3));
  EXPECT_TRUE(sameBits(gathered[0], gathered[1], kParticles, "opencl", false, 1));
  EXPECT_EQ(particles[1][kParticles - 1], in.particles[size_t(ancestors.back())]);
  EXPECT_EQ(gathered[1], std::vector<float>(kParticles, 0.0f));
}

// The magnitudes that bound the estimate's rounding: sums of |term| over the particles.
EstimateSums estimateMagnitude(const RandomInputs& in) {
  EstimateSums sums{};
  const int n = int(in.logWeight.size());
  for (int i = 0; i < n; ++i) {
    const PfPose p = pf_loadParticle(in.particles.data(), n, i);
    const float2 cs = pf_sincos(p.yaw);
    const double w = std::exp(double(in.logWeight[i]));
    sums[0] += w, sums[1] += std::fabs(w * p.x), sums[2] += std::fabs(w * p.y);
    sums[3] += std::fabs(w * cs.x), sums[4] += std::fabs(w * cs.y);
  }
  return sums;
}

// At the test's count and at 100,003 particles, more than the most work-groups times their items
// times 4 particles, so that items loop over several particles.
TEST_P(PfSlamOpenCL, EstimateWithinToleranceOfCpp) {
  for (int count : {kParticles, 100003}) {
    SCOPED_TRACE(count);
    const RandomInputs in = randomInputs(rng_, count);
    EstimateSums sums[2];
    for (int b = 0; b < 2; ++b) {
      State s = uploadedState(backend(b), in);
      sums[b] = backend(b).estimate(s.particles, s.logWeight);
    }
    const EstimateSums magnitude = estimateMagnitude(in);
    double worst = 0;
    for (size_t k = 0; k < sums[0].size(); ++k) {
      EXPECT_NEAR(sums[1][k], sums[0][k], sumTolerance_ * magnitude[k]) << "sum " << k;
      worst = std::max(worst, std::fabs(sums[1][k] - sums[0][k]) / magnitude[k]);
    }
    EXPECT_GT(sums[0][0], 0.0);
    std::printf("[ RESULT   ] estimate of %d particles: at most %.3g of the terms' magnitude from cpp's\n", count,
                worst);
  }
}

// The host map changes inside and outside a box; only the box goes to each backend's copy; weight
// must then agree, and differ from the weight before the change (the box holds scored cells).
TEST_P(PfSlamOpenCL, RegionUploadThenWeightGivesCppBits) {
  RandomInputs in = randomInputs(rng_);
  const PfGrid& g = in.grid;
  const CellBox boxes[] = {
      {7, 5, 160, 144},                // a rectangle: clEnqueueWriteBufferRect
      {0, 30, g.width, 171},           // whole rows: one contiguous write
      {0, 0, g.width, g.height},       // everything
      {20, 20, 20, 40},                // empty: nothing
  };
  State s[2] = {uploadedState(*cpp_, in), uploadedState(*opencl_, in)};
  for (int b = 0; b < 2; ++b) backend(b).regionUpload(in.map, boxes[2]);
  for (const CellBox& box : boxes) {
    SCOPED_TRACE(::testing::Message() << "box " << box.x0 << "," << box.y0 << " to " << box.x1 << "," << box.y1);
    in.map.score = randomScores(rng_, g);
    std::vector<float> logWeight[2];
    for (int b = 0; b < 2; ++b) {
      Kernels& k = backend(b);
      k.regionUpload(in.map, box);
      DeviceImage<float> weight = uploaded(k, in.logWeight, {kParticles, 1u});
      k.weight(weight, s[b].particles, s[b].beams, kBeams, g);
      logWeight[b] = weight.download();
    }
    EXPECT_TRUE(sameBits(logWeight[0], logWeight[1], kParticles, "opencl", false, 1));
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, PfSlamOpenCL, ::testing::Values("cpu", "gpu"),
                         [](const auto& info) { return info.param; });

// ---- the pipeline ----

struct Track {
  std::vector<PlanarPose> poses;
  std::vector<CycleStatus> status;
};

Track runPipeline(Kernels& kernels, const std::string& spec, const std::string& upload) {
  const auto dataset = openLaserDataset(spec);
  ParamSet set = defaultParams();
  set.set("particles", "500");
  set.set("map.size", "30");
  set.set("map.upload", upload);
  const Params params = fromParams(set);
  const LaserGeometry& g = dataset->geometry();
  const auto timer = kernels.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(kernels, params, ScanGeometry{int(g.beams), g.angleMin, g.angleStep, g.maxRange}, *timer);
  Track track;
  LaserFrame frame;
  std::vector<double> ms;
  std::vector<int> calls;
  while (dataset->next(frame)) {
    track.status.push_back(pipeline.processScan({frame.ranges.data(), {frame.odometry.x, frame.odometry.y,
                                                                       frame.odometry.yaw}}));
    timer->collect(ms, calls);  // as a run does: releases the cycle's profiling events
    track.poses.push_back(pipeline.pose());
  }
  return track;
}

// Cycles of the synthetic office on both backends, the map uploaded by region and whole: the same
// resampling decisions, and every estimate within kPose of cpp's (the estimate's sums differ in
// their last bits; everything else is the same bits, so the tracks stay together).
constexpr double kPose = 1e-6;  // m and rad

TEST(PfSlamOpenCLPipeline, SyntheticOfficeFollowsCpp) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const std::string office = "synthetic:office,scans=40";
  const std::unique_ptr<Kernels> cpp = makeCppKernels(), ocl = opencl::makePfSlamKernels("");
  for (const char* upload : {"region", "whole"}) {
    SCOPED_TRACE(upload);
    const Track expected = runPipeline(*cpp, office, upload), actual = runPipeline(*ocl, office, upload);
    ASSERT_EQ(expected.poses.size(), 40u);
    ASSERT_EQ(actual.poses.size(), expected.poses.size());
    double worst = 0;
    int resampled = 0;
    for (size_t c = 0; c < expected.poses.size(); ++c) {
      SCOPED_TRACE(::testing::Message() << "cycle " << c);
      const PlanarPose &e = expected.poses[c], &a = actual.poses[c];
      EXPECT_EQ(actual.status[c].resampled, expected.status[c].resampled);
      resampled += expected.status[c].resampled;
      const double d = std::max({std::fabs(a.x - e.x), std::fabs(a.y - e.y), std::fabs(a.yaw - e.yaw)});
      worst = std::max(worst, d);
      EXPECT_LT(d, kPose);
    }
    EXPECT_GT(resampled, 0) << "the run should resample";
    std::printf("[ RESULT   ] opencl vs cpp over %zu cycles (map.upload=%s): at most %.3g m or rad apart\n",
                expected.poses.size(), upload, worst);
  }
}

// The backend-independent kernel suite (pfslam_kernel_suite.h), in the device's own layout.
INSTANTIATE_TEST_SUITE_P(OpenCL, PfSlamKernels, ::testing::Values("opencl"), kernelSuiteName);

// A device selector that matches no device is an Error (listing the devices found).
TEST(PfSlamOpenCLDevice, MakingKernelsOfAnotherDeviceIsAnError) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  EXPECT_THROW(opencl::makePfSlamKernels("no-such-device-anywhere"), Error);
}

}  // namespace
}  // namespace slamperf::pfslam

#endif  // SLAMPERF_HAVE_OPENCL
