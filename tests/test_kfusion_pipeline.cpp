// KinectFusion end to end, on every available backend: the pipeline driven frame by frame over a
// dataset, its trajectory scored against ground truth, and each backend against the cpp reference.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kfusion_sequence.h"
#include "metrics.h"
#include "testing/backends.h"
#include "testing/data.h"
#include "testing/fixtures.h"

namespace slamperf {
namespace {

using kfusiontest::Overrides;
using kfusiontest::runSequence;
using kfusiontest::SequenceResult;
using testkit::BackendTest;

// Quarter-size frames and a 128^3 volume keep the 100-frame runs quick, also under the sanitizers.
const Overrides kSyntheticSettings = {{"volume.resolution", "128"}, {"integration_rate", "1"}};
const char* kSyntheticRoom = "synthetic:room,noise=kinect,frames=100,width=320,height=240";

const SequenceResult& cppSyntheticRun() {
  static const SequenceResult run = runSequence("cpp", kSyntheticRoom, kSyntheticSettings, 100);
  return run;
}

class KFusionEndToEnd : public BackendTest {
 protected:
  std::string kernelSet() const override { return "kfusion"; }
};

TEST_P(KFusionEndToEnd, SyntheticRoomTracksEveryFrameWithinTwoCentimetres) {
  const SequenceResult run =
      GetParam() == "cpp" ? cppSyntheticRun() : runSequence(GetParam(), kSyntheticRoom, kSyntheticSettings, 100);
  ASSERT_EQ(run.frames, 100u);
  EXPECT_EQ(run.tracked, 100u);
  const AteResult ate = absoluteTrajectoryError(run.groundTruth, run.estimate);
  EXPECT_EQ(ate.matched, 100u);
  EXPECT_LT(ate.translation.rmse, 0.02) << formatAte(ate);

  if (GetParam() == "cpp") return;

  // Every backend against the serial reference: the same trajectory, within 1 mm of ATE.
  const SequenceResult& cpp = cppSyntheticRun();
  const AteResult reference = absoluteTrajectoryError(cpp.groundTruth, cpp.estimate);
  EXPECT_NEAR(ate.translation.rmse, reference.translation.rmse, 1e-3);
  double largestGap = 0;
  for (size_t i = 0; i < run.estimate.size(); ++i)
    largestGap =
        std::max(largestGap, (run.estimate[i].pose.translation() - cpp.estimate[i].pose.translation()).norm());
  EXPECT_LT(largestGap, 1e-3) << "largest position difference to cpp (m)";
  // The CPU backends share their loops and sum reductions in a fixed order: identical bits.
  if (GetParam() == "openmp") {
    for (size_t i = 0; i < run.estimate.size(); ++i)
      ASSERT_TRUE(run.estimate[i].pose.matrix() == cpp.estimate[i].pose.matrix()) << "frame " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, KFusionEndToEnd, ::testing::ValuesIn(testkit::backendNames()),
                         testkit::backendName);

// Real data: the first 50 frames of TUM fr1_rpy at SLAMBench's benchmark settings. Measured on
// 2026-12-12: ATE rmse 5.4 cm, 40 of 50 frames tracked (the fast roll near frames 40-50 loses
// track; over all 250 frames the rmse is 3.7 cm). The bounds leave room for rounding only.
TEST(KFusionRealData, TumFr1RpyFirst50FramesWithinBound) {
  const std::string sequence = testkit::dataFolder() + "/tum/fr1_rpy_250";
  if (!std::filesystem::exists(sequence + "/depth.txt"))
    GTEST_SKIP() << "real data absent: " << sequence << " (set SLAMPERF_DATA to the shared data folder)";
  const std::string backend = testkit::unavailableReason("kfusion", "openmp") ? "cpp" : "openmp";
  const SequenceResult run = runSequence(backend, "tum:" + sequence,
                                         {{"compute_size_ratio", "2"},
                                          {"volume.size", "4.8"},
                                          {"integration_rate", "1"},
                                          {"camera", "517.3,516.5,318.6,255.3"}},
                                         50);
  ASSERT_EQ(run.frames, 50u);
  const AteResult ate = absoluteTrajectoryError(run.groundTruth, run.estimate);
  EXPECT_LT(ate.translation.rmse, 0.07) << formatAte(ate);
  EXPECT_GE(run.tracked, 38u);
}

}  // namespace
}  // namespace slamperf
