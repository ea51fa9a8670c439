// DNA-SLAM end to end on the CPU backends: the synthetic room without noise tracked to within
// 1 mm and 0.1 degree per frame; keyframe tracking; openmp's trajectory bit-identical to cpp's; the
// weighting schemes on the time-of-flight noise model; TUM fr1_rpy's drift (skipped without the
// shared data). The runs use the serial backend (the fastest on a loaded machine, and every CPU
// backend gives its bits) at 320x240, so that they take seconds.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "datasets/dataset.h"
#include "dnaslam/kernels.h"
#include "dnaslam/pipeline.h"
#include "dnaslam_sequence.h"
#include "kernel_set.h"
#include "metrics.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the runner is the tests' vocabulary

// Exact depth and colour; every level iterated, the finest (320x240) too.
const char* kRoomExact = "synthetic:room,noise=none,frames=30,width=320,height=240";
const Overrides kEveryLevel = {{"iterations", "10"}};

void expectFrameMotionWithin(const SequenceRun& run, double metres, double degrees) {
  double worstTranslation = 0, worstAngle = 0;
  for (const auto& [translation, angle] : frameMotionErrors(run)) {
    worstTranslation = std::max(worstTranslation, translation);
    worstAngle = std::max(worstAngle, angle);
  }
  std::printf("[ dnaslam ] worst per-frame motion error %.3f mm, %.4f deg\n", 1000 * worstTranslation, worstAngle);
  EXPECT_LT(worstTranslation, metres);
  EXPECT_LT(worstAngle, degrees);
}

// With robust weights (tdist, dna): without them (none) the residuals of pixels that an edge hides
// in the other frame pull the estimate off by up to 0.17 degree.
TEST(DnaSlamPipeline, SyntheticRoomWithoutNoiseWithinOneMillimetreAndATenthOfADegreePerFrame) {
  for (const char* weighting : {"dna", "tdist"}) {
    SCOPED_TRACE(weighting);
    Overrides params = kEveryLevel;
    params.push_back({"weighting", weighting});
    const SequenceRun run = runSequence("cpp", kRoomExact, params);
    ASSERT_EQ(run.status.size(), 30u);
    EXPECT_EQ(run.tracked(), 30u);
    expectFrameMotionWithin(run, 1e-3, 0.1);
  }
}

TEST(DnaSlamPipeline, KeyframeTrackingOnTheSyntheticRoom) {
  Overrides params = kEveryLevel;
  params.push_back({"tracking", "keyframe"});
  const SequenceRun run = runSequence("cpp", kRoomExact, params);
  ASSERT_EQ(run.status.size(), 30u);
  EXPECT_EQ(run.tracked(), 30u);
  size_t keyframes = 0;
  for (const FrameStatus& s : run.status) keyframes += s.keyframe;
  // The camera moves up to ~6 mm a frame: a 5 cm keyframe threshold renews some frames, not all.
  EXPECT_GT(keyframes, 1u);
  EXPECT_LT(keyframes, 20u);
  expectFrameMotionWithin(run, 1e-3, 0.1);
}

TEST(DnaSlamPipeline, OpenMPTrajectoryIsCppBitForBit) {
  if (!haveOpenMP()) GTEST_SKIP() << "the OpenMP backend is not in this build";
  // Every level, so that the finest one's images (above the threads' threshold) run on threads.
  const char* spec = "synthetic:room,noise=tof,frames=6,width=320,height=240";
  const SequenceRun cpp = runSequence("cpp", spec, kEveryLevel);
  const SequenceRun openmp = runSequence("openmp", spec, kEveryLevel);
  ASSERT_EQ(cpp.estimate.size(), openmp.estimate.size());
  for (size_t i = 0; i < cpp.estimate.size(); ++i) {
    EXPECT_TRUE(cpp.estimate[i].pose.matrix() == openmp.estimate[i].pose.matrix()) << "frame " << i;
    EXPECT_EQ(cpp.status[i].iterations, openmp.status[i].iterations) << "frame " << i;
  }
}

// The weighting schemes on time-of-flight noise (axial noise growing with depth, flying pixels
// along every depth edge), 150 frames (5 s of drift pairs). Measured on 2026-12-21: none 0.031 m/s
// (60 frames), tdist 0.0098 m/s and 0.66 deg/s, dna 0.0039 m/s and 0.31 deg/s.
TEST(DnaSlamPipeline, WeightingOnTimeOfFlightNoise) {
  const char* spec = "synthetic:room,noise=tof,frames=150,width=320,height=240";
  const char* names[3] = {"none", "tdist", "dna"};
  double translation[3], rotation[3];
  for (int i = 0; i < 3; ++i) {
    const SequenceRun run = runSequence("cpp", spec, {{"weighting", names[i]}});
    EXPECT_EQ(run.tracked(), run.status.size()) << names[i];
    const RpeResult r = relativePoseError(run.groundTruth, run.estimate, 1.0);
    translation[i] = r.translation.rmse;
    rotation[i] = r.rotation.rmse;
    std::printf("[ dnaslam ] noise=tof, %s: RPE %.4f m/s, %.3f deg/s over %zu pairs; %.1f ms/frame\n", names[i],
                r.translation.rmse, r.rotation.rmse, r.pairs, run.msPerFrame);
  }
  EXPECT_LT(translation[2], 0.7 * translation[1]) << "dna against tdist";
  EXPECT_LT(rotation[2], 0.7 * rotation[1]) << "dna against tdist";
  EXPECT_LT(translation[1], 0.7 * translation[0]) << "tdist against none";
  EXPECT_LT(rotation[1], 0.7 * rotation[0]) << "tdist against none";
}

// ---- the tracking loop's rules and the Tracker hook ----------------------------------------------------

TEST(DnaSlamTrackRules, FromTheParameters) {
  const TrackRules none = trackRules(paramsWith({{"weighting", "none"}, {"tdist.nu", "7"}}));
  EXPECT_EQ(none.nu, 0.0f);  // no robust weights: the sample covariance every iteration
  EXPECT_FALSE(none.reweighted());
  EXPECT_TRUE(none.freshCovariance(0));
  EXPECT_TRUE(none.freshCovariance(3));
  EXPECT_EQ(none.uncertainty.enabled, 0);
  const TrackRules dna = trackRules(paramsWith({{"tdist.nu", "7"}, {"tdist.scale_iterations", "3"},
                                               {"tdist.scale_tolerance", "0.05"}, {"convergence", "1e-4"}}));
  EXPECT_EQ(dna.nu, 7.0f);
  EXPECT_TRUE(dna.reweighted());
  EXPECT_TRUE(dna.freshCovariance(0));
  EXPECT_FALSE(dna.freshCovariance(1));
  EXPECT_EQ(dna.scaleIterations, 3);
  EXPECT_EQ(dna.scaleTolerance, 0.05f);
  EXPECT_EQ(dna.convergence, 1e-4f);
  EXPECT_EQ(dna.uncertainty.enabled, 1);
  EXPECT_EQ(trackRules(paramsWith({{"weighting", "tdist"}})).uncertainty.enabled, 0);
}

// The host loop's scale reductions follow the rules: with weighting=none one (the sample
// covariance) per iteration; with one re-weighted step, two at a level's first iteration (3 levels
// iterate by default) and one at every other.
TEST(DnaSlamTrackRules, TheHostLoopsScaleReductions) {
  const char* spec = "synthetic:room,noise=kinect,frames=4,width=320,height=240";
  for (const char* weighting : {"none", "tdist"}) {
    SCOPED_TRACE(weighting);
    const SequenceRun run = runSequence("cpp", spec, {{"weighting", weighting}, {"tdist.scale_iterations", "1"}});
    long iterations = 0;
    for (const FrameStatus& s : run.status) iterations += s.iterations;
    const long frames = long(run.status.size()) - 1;
    EXPECT_EQ(run.kernelCalls[kSolve], iterations);
    EXPECT_EQ(run.kernelCalls[kNormalEquations], iterations);
    EXPECT_EQ(run.kernelCalls[kScale], std::string(weighting) == "none" ? iterations : iterations + 3 * frames);
  }
}

// A backend with its own Tracker: the cpp kernels, with a tracker that returns a set outcome.
class TrackerKernels final : public Kernels {
 public:
  struct SetTracker final : Tracker {
    TrackOutcome outcome;
    std::vector<int> iterations;  // of the levels seen last
    std::vector<unsigned> widths;
    int calls = 0;
    TrackOutcome track(const std::vector<TrackLevel>& levels, const std::array<double, 16>&, KernelTimer&) override {
      iterations.clear();
      widths.clear();
      for (const TrackLevel& level : levels) {
        iterations.push_back(level.iterations);
        widths.push_back(level.residual->size().x);
      }
      ++calls;
      return outcome;
    }
  };

  Device& device() override { return cpp_->device(); }
  std::unique_ptr<Tracker> makeTracker(const TrackRules& rules) override {
    rules_ = rules;
    auto t = std::make_unique<SetTracker>();
    tracker = t.get();
    return t;
  }
  SetTracker* tracker = nullptr;
  TrackRules rules_{};

 private:
  void runPreprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                     const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth) override {
    cpp_->preprocess(intensity, depth, rgb, depthMm, minDepth, maxDepth);
  }
  void runPyramid(DeviceImage<float>& io, DeviceImage<float>& dout, const DeviceImage<float>& ii,
                  const DeviceImage<float>& di) override {
    cpp_->pyramid(io, dout, ii, di);
  }
  void runGradients(DeviceImage<float>& g, const DeviceImage<float>& i, const DeviceImage<float>& d) override {
    cpp_->gradients(g, i, d);
  }
  void runResiduals(DeviceImage<float4>&, DeviceImage<float>&, const LevelImages&, const LevelImages&,
                    const DnaCamera&, const DnaWarp&, const DnaUncertainty&) override {
    ADD_FAILURE() << "the pipeline ran its host loop though the backend has a tracker";
  }
  void runWeights(DeviceImage<float>&, const DeviceImage<float4>&, const DnaWhitening&) override {
    ADD_FAILURE() << "the pipeline ran its host loop though the backend has a tracker";
  }
  ScaleSums runScale(const DeviceImage<float4>&, const DnaWhitening&) override {
    ADD_FAILURE() << "the pipeline ran its host loop though the backend has a tracker";
    return {};
  }
  NormalEquations runNormalEquations(const DeviceImage<float4>&, const DeviceImage<float>&, const DeviceImage<float>&,
                                     const DnaWhitening&) override {
    ADD_FAILURE() << "the pipeline ran its host loop though the backend has a tracker";
    return {};
  }
  std::unique_ptr<Kernels> cpp_ = makeCppKernels();
};

TEST(DnaSlamTracker, ThePipelineTakesTheTrackersOutcome) {
  auto data = openRgbdDataset("synthetic:room,noise=none,frames=3,width=320,height=240");
  TrackerKernels kernels;
  const std::unique_ptr<KernelTimer> timer = kernels.device().makeTimer(kKernelCount, TimingMode::events);
  const Params params = paramsWith({{"weighting", "none"}});
  Pipeline pipeline(kernels, params, data->depthSize(), *data->intrinsics(), *timer);
  ASSERT_NE(kernels.tracker, nullptr);
  EXPECT_EQ(kernels.rules_.nu, 0.0f);
  EXPECT_EQ(kernels.rules_.scaleIterations, params.scaleIterations);

  // Reference -> current: 1 cm along x; the last iteration at level 1 (160x120) with half its pixels.
  TrackOutcome& outcome = kernels.tracker->outcome;
  outcome.pose = {1, 0, 0, 0.01, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  outcome.iterations = 7;
  outcome.lastLevel = 1;
  outcome.last[DNA_NORMAL_VALID] = 160 * 120 / 2;
  outcome.last[DNA_NORMAL_PHOTOMETRIC] = 0.04 * (160 * 120 / 2);
  RgbdFrame frame;
  ASSERT_TRUE(data->next(frame));
  pipeline.processFrame(frame.depthMm.data(), frame.rgb.data());
  EXPECT_EQ(kernels.tracker->calls, 0);  // the first frame defines the world
  ASSERT_TRUE(data->next(frame));
  const FrameStatus status = pipeline.processFrame(frame.depthMm.data(), frame.rgb.data());
  EXPECT_EQ(kernels.tracker->calls, 1);
  ASSERT_EQ(kernels.tracker->iterations.size(), size_t(pipeline.levels()));
  for (int l = 0; l < pipeline.levels(); ++l) {
    EXPECT_EQ(kernels.tracker->iterations[size_t(l)], iterationsAt(params, l));
    EXPECT_EQ(kernels.tracker->widths[size_t(l)], 320u >> l);
  }
  EXPECT_TRUE(status.tracked);
  EXPECT_EQ(status.iterations, 7);
  EXPECT_FLOAT_EQ(status.residual, 0.2f);
  EXPECT_FLOAT_EQ(status.validFraction, 0.5f);
  // The camera -> world pose is the inverse of reference -> current.
  EXPECT_NEAR(pipeline.pose().translation().x(), -0.01, 1e-12);

  // No iteration ran: not tracked.
  outcome.lastLevel = -1;
  outcome.iterations = 0;
  ASSERT_TRUE(data->next(frame));
  EXPECT_FALSE(pipeline.processFrame(frame.depthMm.data(), frame.rgb.data()).tracked);
}

std::string dataFolder() {
  if (const char* env = std::getenv("SLAMPERF_DATA"); env && *env) return env;
  return std::string(SLAMPERF_SOURCE_DIR) + "/../shared/data";
}

// TUM fr1_rpy (250 frames at 640x480, fast rotations) with dna and Kinect v1's depth noise, which
// grows with the square of depth (dna.sigma2), read as the dnaslam set reads it: with its dataset
// defaults undistort=yes (freiburg1's lens distortion corrected) and time=colour (poses stamped at
// the colour images' times, 7 ms and up to 14 ms before the depth ones: the photometric term drives
// the rotation). The targets are 0.035 m/s and 2.0 deg/s (OpenCV's RgbdOdometry on the same frames:
// 0.0424 m/s, 2.27 deg/s). Measured on 2026-12-21: 0.0318 m/s, 1.95 deg/s; undistort=no 0.0365 m/s,
// 1.96 deg/s; time=depth 0.0315 m/s, 2.28 deg/s; both off (as recorded) 0.0361 m/s, 2.31 deg/s.
TEST(DnaSlamRealData, TumFr1RpyDrift) {
  const std::string sequence = dataFolder() + "/tum/fr1_rpy_250";
  if (!std::filesystem::exists(sequence + "/rgb.txt"))  // the GPU machine's copy has depth only
    GTEST_SKIP() << "real data absent: " << sequence << "/rgb.txt (set SLAMPERF_DATA to the shared data folder)";
  const std::string spec = withDefaultOptions("tum:" + sequence, kernelSet("dnaslam").datasetDefaults);
  ASSERT_EQ(spec, "tum:" + sequence + ",undistort=yes,time=colour");
  const SequenceRun run = runSequence("cpp", spec, {{"weighting", "dna"}, {"dna.sigma2", "0.002"}});
  ASSERT_EQ(run.status.size(), 250u);
  EXPECT_EQ(run.tracked(), 250u);
  const RpeResult r = relativePoseError(run.groundTruth, run.estimate, 1.0);
  std::printf("[ dnaslam ] fr1_rpy_250, dna: RPE %.4f m/s, %.3f deg/s; %.1f ms/frame\n", r.translation.rmse,
              r.rotation.rmse, run.msPerFrame);
  EXPECT_LE(r.translation.rmse, 0.035);
  EXPECT_LE(r.rotation.rmse, 2.0);
}

}  // namespace
}  // namespace slamperf::dnaslam
