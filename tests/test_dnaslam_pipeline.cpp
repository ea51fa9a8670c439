// DNA-SLAM end to end on the CPU backends: the synthetic room without noise tracked to within
// 1 mm and 0.1 degree per frame; openmp's trajectory bit-identical to cpp's; the weighting schemes
// on the time-of-flight noise model; TUM fr1_rpy against the drift targets (skipped without the
// shared data).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "dnaslam_sequence.h"
#include "metrics.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the runner is the tests' vocabulary

std::string fastBackend() { return haveOpenMP() ? "openmp" : "cpp"; }

// Half-size frames keep the runs quick; the pyramid then starts at 320x240.
const char* kRoomExact = "synthetic:room,noise=none,frames=30,width=320,height=240";

TEST(DnaSlamPipeline, SyntheticRoomWithoutNoiseWithinOneMillimetreAndATenthOfADegreePerFrame) {
  for (const char* weighting : {"dna", "tdist", "none"}) {
    SCOPED_TRACE(weighting);
    const SequenceRun run = runSequence(fastBackend(), kRoomExact, {{"weighting", weighting}});
    ASSERT_EQ(run.status.size(), 30u);
    EXPECT_EQ(run.tracked(), 30u);
    double worstTranslation = 0, worstAngle = 0;
    for (const auto& [translation, angle] : frameMotionErrors(run)) {
      worstTranslation = std::max(worstTranslation, translation);
      worstAngle = std::max(worstAngle, angle);
    }
    std::printf("[ dnaslam ] %s, noise=none: worst per-frame motion error %.3f mm, %.4f deg; %.1f ms/frame\n",
                weighting, 1000 * worstTranslation, worstAngle, run.msPerFrame);
    EXPECT_LT(worstTranslation, 1e-3);
    EXPECT_LT(worstAngle, 0.1);
  }
}

TEST(DnaSlamPipeline, KeyframeTrackingOnTheSyntheticRoom) {
  const SequenceRun run = runSequence(fastBackend(), kRoomExact, {{"tracking", "keyframe"}});
  ASSERT_EQ(run.status.size(), 30u);
  EXPECT_EQ(run.tracked(), 30u);
  size_t keyframes = 0;
  for (const FrameStatus& s : run.status) keyframes += s.keyframe;
  // The camera moves up to ~6 mm a frame: a 5 cm keyframe threshold renews some, not all, frames.
  EXPECT_GT(keyframes, 1u);
  EXPECT_LT(keyframes, 20u);
  for (const auto& [translation, angle] : frameMotionErrors(run)) {
    EXPECT_LT(translation, 1e-3);
    EXPECT_LT(angle, 0.1);
  }
}

TEST(DnaSlamPipeline, OpenMPTrajectoryIsCppBitForBit) {
  if (!haveOpenMP()) GTEST_SKIP() << "the OpenMP backend is not in this build";
  const char* spec = "synthetic:room,noise=tof,frames=8,width=320,height=240";
  const SequenceRun cpp = runSequence("cpp", spec, {});
  const SequenceRun openmp = runSequence("openmp", spec, {});
  ASSERT_EQ(cpp.estimate.size(), openmp.estimate.size());
  for (size_t i = 0; i < cpp.estimate.size(); ++i) {
    EXPECT_TRUE(cpp.estimate[i].pose.matrix() == openmp.estimate[i].pose.matrix()) << "frame " << i;
    EXPECT_EQ(cpp.status[i].iterations, openmp.status[i].iterations) << "frame " << i;
  }
}

// The weighting schemes on time-of-flight noise (axial noise growing with depth, flying pixels
// at depth edges): dna should drift least, none most.
TEST(DnaSlamPipeline, WeightingOnTimeOfFlightNoise) {
  const char* spec = "synthetic:room,noise=tof,frames=60,width=320,height=240";
  double rpe[3];
  const char* names[3] = {"none", "tdist", "dna"};
  for (int i = 0; i < 3; ++i) {
    const SequenceRun run = runSequence(fastBackend(), spec, {{"weighting", names[i]}});
    EXPECT_EQ(run.tracked(), run.status.size()) << names[i];
    const RpeResult r = relativePoseError(run.groundTruth, run.estimate, 1.0);
    rpe[i] = r.translation.rmse;
    std::printf("[ dnaslam ] noise=tof, %s: RPE %.4f m/s, %.3f deg/s over %zu pairs; %.1f ms/frame\n", names[i],
                r.translation.rmse, r.rotation.rmse, r.pairs, run.msPerFrame);
  }
  EXPECT_LT(rpe[2], rpe[1]) << "dna against tdist";
  EXPECT_LT(rpe[1], rpe[0]) << "tdist against none";
}

std::string dataFolder() {
  if (const char* env = std::getenv("SLAMPERF_DATA"); env && *env) return env;
  return std::string(SLAMPERF_SOURCE_DIR) + "/../shared/data";
}

// TUM fr1_rpy (250 frames at 640x480, fast rotations): the drift targets with dna and tdist.
// OpenCV's RgbdOdometry gets 0.037 m/s and 2.73 deg/s on these frames.
TEST(DnaSlamRealData, TumFr1RpyDriftWithinTargets) {
  const std::string sequence = dataFolder() + "/tum/fr1_rpy_250";
  if (!std::filesystem::exists(sequence + "/depth.txt"))
    GTEST_SKIP() << "real data absent: " << sequence << " (set SLAMPERF_DATA to the shared data folder)";
  for (const char* weighting : {"dna", "tdist"}) {
    const SequenceRun run = runSequence(fastBackend(), "tum:" + sequence, {{"weighting", weighting}});
    ASSERT_EQ(run.status.size(), 250u);
    const RpeResult r = relativePoseError(run.groundTruth, run.estimate, 1.0);
    std::printf("[ dnaslam ] fr1_rpy_250, %s: RPE %.4f m/s, %.3f deg/s; %zu of 250 tracked; %.1f ms/frame (%s)\n",
                weighting, r.translation.rmse, r.rotation.rmse, run.tracked(), run.msPerFrame, fastBackend().c_str());
    EXPECT_LE(r.translation.rmse, 0.035) << weighting;
    EXPECT_LE(r.rotation.rmse, 2.0) << weighting;
  }
}

}  // namespace
}  // namespace slamperf::dnaslam
