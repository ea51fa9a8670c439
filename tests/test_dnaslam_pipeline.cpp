// DNA-SLAM end to end on the CPU backends: the synthetic room without noise tracked to within
// 1 mm and 0.1 degree per frame; keyframe tracking; openmp's trajectory bit-identical to cpp's; the
// weighting schemes on the time-of-flight noise model; TUM fr1_rpy's drift (skipped without the
// shared data). The runs use the serial backend (the fastest on a loaded machine, and every CPU
// backend gives its bits) at 320x240, so that they take seconds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/dataset.h"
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
