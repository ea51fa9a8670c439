// The "laser" datasets (datasets/laser.h): the synthetic office (determinism, seeds, ray casting,
// noise statistics) and CARMEN logs (each line type, plain and gzip, and the shared corrected logs).
// Malformed CARMEN input is test_bad_input_datasets.cpp's.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/error.h"
#include "dataset_test_files.h"
#include "datasets/floor_plan.h"
#include "datasets/laser.h"
#include "datasets/laser_odometry.h"
#include "testing/data.h"

namespace slamperf {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<LaserFrame> readAll(LaserDataset& dataset) {
  std::vector<LaserFrame> frames;
  LaserFrame frame;
  while (dataset.next(frame)) frames.push_back(frame);
  return frames;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

double standardDeviation(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

// ---- planar poses ------------------------------------------------------------------------------

TEST(LaserPoses, IsometryRoundTripAndComposition) {
  const Pose2 pose{1.5, -2.25, 3.0};
  const Eigen::Isometry3d iso = toIsometry(pose);
  EXPECT_DOUBLE_EQ(iso.translation().z(), 0);
  EXPECT_NEAR((iso.linear() * Eigen::Vector3d::UnitX()).y(), std::sin(3.0), 1e-15);
  const Pose2 back = toPose2(iso);
  EXPECT_DOUBLE_EQ(back.x, 1.5);
  EXPECT_DOUBLE_EQ(back.y, -2.25);
  EXPECT_NEAR(back.yaw, 3.0, 1e-15);
  const Pose2 other{-0.5, 4, -2.5};
  const Pose2 again = compose(pose, between(pose, other));
  EXPECT_NEAR(again.x, other.x, 1e-14);
  EXPECT_NEAR(again.y, other.y, 1e-14);
  EXPECT_NEAR(again.yaw, other.yaw, 1e-14);
  // Crossing the yaw's seam: 3.0 to -2.5 is a turn of 2 pi - 5.5 left, not 5.5 right.
  EXPECT_NEAR(between(pose, other).yaw, 2 * kPi - 5.5, 1e-14);
  EXPECT_DOUBLE_EQ(wrapAngle(-kPi), kPi);
}

// ---- ray casting -------------------------------------------------------------------------------

TEST(FloorPlan, RaysMeetAKnownSegmentAndPillar) {
  FloorPlan plan;
  plan.walls.push_back({2, -1, 2, 1});  // x = 2, y in [-1, 1]
  EXPECT_DOUBLE_EQ(castRay(plan, 0, 0, 0, 30), 2);
  EXPECT_NEAR(castRay(plan, 0, 0, std::atan2(0.5, 2), 30), std::hypot(2, 0.5), 1e-12);
  EXPECT_DOUBLE_EQ(castRay(plan, 0, 0, kPi / 4, 30), 30) << "past the end point (2, 1): a miss";
  EXPECT_DOUBLE_EQ(castRay(plan, 0, 0, kPi, 30), 30) << "behind the origin";
  EXPECT_DOUBLE_EQ(castRay(plan, 0, 0, kPi / 2, 30), 30) << "parallel";
  EXPECT_DOUBLE_EQ(castRay(plan, 0, 0, 0, 1.5), 1.5) << "beyond the maximum range";
  plan.pillars.push_back({1, 0, 0.5});  // in front of the wall
  EXPECT_DOUBLE_EQ(castRay(plan, 0, 0, 0, 30), 0.5);
  EXPECT_NEAR(castRay(plan, 0, 0.4, 0, 30), 1 - std::sqrt(0.25 - 0.16), 1e-12);
  EXPECT_DOUBLE_EQ(castRay(plan, 1, 0, 0, 30), 0.5) << "from inside the pillar: its far side";
}

// ---- synthetic ---------------------------------------------------------------------------------

TEST(SyntheticLaser, GeometryPathAndGroundTruth) {
  auto dataset = openLaserDataset("synthetic:office,range_noise=0");
  const LaserGeometry& g = dataset->geometry();
  EXPECT_EQ(g.beams, 181u);
  EXPECT_DOUBLE_EQ(g.angleMin, -kPi / 2);
  EXPECT_DOUBLE_EQ(g.angleMin + 180 * g.angleStep, kPi / 2);
  EXPECT_DOUBLE_EQ(g.maxRange, 30);
  EXPECT_EQ(dataset->referenceKind(), "ground truth");
  ASSERT_EQ(dataset->frameCount(), std::optional<size_t>(650));
  ASSERT_EQ(dataset->groundTruth().size(), 650u);
  LaserFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  ASSERT_TRUE(frame.reference);
  EXPECT_DOUBLE_EQ(frame.reference->x, 10);
  EXPECT_DOUBLE_EQ(frame.reference->y, 4.5);
  EXPECT_DOUBLE_EQ(frame.reference->yaw, 0);
  // From (10, 4.5) facing east: the walls 1 m to the right and left, the outer wall 10 m ahead.
  ASSERT_EQ(frame.ranges.size(), 181u);
  EXPECT_NEAR(frame.ranges[0], 1.0, 1e-6);
  EXPECT_NEAR(frame.ranges[90], 10.0, 1e-6);
  EXPECT_NEAR(frame.ranges[180], 1.0, 1e-6);
  // 5 cm a scan at 10 Hz, and every beam hits (the floor is closed).
  std::vector<LaserFrame> frames = readAll(*dataset);
  frames.insert(frames.begin(), frame);
  for (size_t i = 1; i < frames.size(); ++i) {
    const Pose2 a = *frames[i - 1].reference, b = *frames[i].reference;
    ASSERT_NEAR(std::hypot(b.x - a.x, b.y - a.y), 0.05, 1e-3) << i;
    ASSERT_NEAR(frames[i].timestamp - frames[i - 1].timestamp, 0.1, 1e-12);
    for (float r : frames[i].ranges) ASSERT_TRUE(r > 0.2f && r < 25.0f) << i;
  }
  // The loop closes: 32.28 m on, at scan 646, the robot is back at the start.
  const Pose2 back = *frames[646].reference;
  EXPECT_NEAR(back.x, 10, 0.05);
  EXPECT_NEAR(back.y, 4.5, 1e-9);
  EXPECT_NEAR(toPose2(dataset->groundTruth()[300].pose).x, frames[300].reference->x, 1e-12);
}

TEST(SyntheticLaser, SameSeedSameScansOtherSeedOtherNoise) {
  const std::string spec = "synthetic:office,scans=20";
  const std::vector<LaserFrame> a = readAll(*openLaserDataset(spec)), b = readAll(*openLaserDataset(spec)),
                                c = readAll(*openLaserDataset(spec + ",seed=2"));
  ASSERT_EQ(a.size(), 20u);
  size_t rangesDiffering = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].ranges, b[i].ranges);
    EXPECT_EQ(a[i].odometry.x, b[i].odometry.x);
    EXPECT_EQ(a[i].odometry.yaw, b[i].odometry.yaw);
    EXPECT_EQ(a[i].reference->x, c[i].reference->x) << "the seed changes noise, not the path";
    for (size_t k = 0; k < a[i].ranges.size(); ++k) rangesDiffering += a[i].ranges[k] != c[i].ranges[k];
    if (i > 0) EXPECT_NE(a[i].odometry.x, c[i].odometry.x);
  }
  EXPECT_GT(rangesDiffering, 20u * 181 * 9 / 10);
}

TEST(SyntheticLaser, RangeNoiseHasItsStatedDeviation) {
  const std::vector<LaserFrame> exact = readAll(*openLaserDataset("synthetic:office,scans=40,range_noise=0"));
  const std::vector<LaserFrame> noisy = readAll(*openLaserDataset("synthetic:office,scans=40,range_noise=0.02"));
  std::vector<double> errors;
  for (size_t i = 0; i < exact.size(); ++i) {
    for (size_t k = 0; k < 181; ++k) errors.push_back(double(noisy[i].ranges[k]) - exact[i].ranges[k]);
  }
  // 7240 draws: the mean's standard error is 0.02 / 85 = 0.00024 m.
  EXPECT_NEAR(mean(errors), 0, 0.001);
  EXPECT_NEAR(standardDeviation(errors), 0.02, 0.02 * 0.04);
}

TEST(SyntheticLaser, OdometryIsExactWithoutNoiseAndDriftsWithIt) {
  for (const LaserFrame& f : readAll(*openLaserDataset("synthetic:office,scans=100,odometry_noise=0"))) {
    EXPECT_EQ(f.odometry.x, f.reference->x);
    EXPECT_EQ(f.odometry.y, f.reference->y);
    EXPECT_EQ(f.odometry.yaw, f.reference->yaw);
  }
  const std::vector<LaserFrame> frames = readAll(*openLaserDataset("synthetic:office"));
  EXPECT_EQ(frames[0].odometry.x, frames[0].reference->x);
  // Drift grows along the loop (5% noise: decimetres after a 32 m loop), each step stays small.
  const auto drift = [&](size_t i) {
    return std::hypot(frames[i].odometry.x - frames[i].reference->x, frames[i].odometry.y - frames[i].reference->y);
  };
  EXPECT_GT(drift(649), 0.1);
  EXPECT_LT(drift(649), 5.0);
  for (size_t i = 1; i < frames.size(); ++i) {
    const Pose2 step = between(frames[i - 1].odometry, frames[i].odometry);
    ASSERT_NEAR(std::hypot(step.x, step.y), 0.05, 0.02) << i;
  }
}

TEST(LaserOdometry, IncrementNoiseIsUnbiasedAndProportionalToTheMotion) {
  const Pose2 forward{0.05, 0, 0}, turn{0, 0, 0.04};
  std::vector<double> ex, ey, eyaw, turnYaw;
  for (unsigned scan = 1; scan <= 20000; ++scan) {
    const Pose2 n = noisyIncrement(forward, 0.1, 7, scan);
    ex.push_back(n.x - forward.x);
    ey.push_back(n.y);
    eyaw.push_back(n.yaw);
    turnYaw.push_back(noisyIncrement(turn, 0.1, 7, scan).yaw - turn.yaw);
  }
  // sigma = 0.1 * 0.05 m = 5 mm for x and y, 0.1 * 0.05 rad for yaw; 0.1 * 0.04 rad turning.
  for (const std::vector<double>* e : {&ex, &ey, &eyaw}) {
    EXPECT_NEAR(mean(*e), 0, 4 * 0.005 / std::sqrt(20000.0));
    EXPECT_NEAR(standardDeviation(*e), 0.005, 0.005 * 0.03);
  }
  EXPECT_NEAR(standardDeviation(turnYaw), 0.004, 0.004 * 0.03);
  const Pose2 still = noisyIncrement({0, 0, 0}, 0.1, 7, 3);
  EXPECT_EQ(still.x, 0);
  EXPECT_EQ(still.yaw, 0);
}

// ---- carmen -------------------------------------------------------------------------------------

// Three FLASER scans of five readings among the messages a CARMEN log also holds.
std::vector<std::string> smallFlaserLog(bool withMaxRangeParam) {
  std::vector<std::string> lines = {"# message formats defined: PARAM SYNC ODOM FLASER RLASER",
                                    "PARAM robot_frontlaser_offset 0.0 nohost 0"};
  if (withMaxRangeParam) lines.push_back("PARAM robot_front_laser_max 40 nohost 0");
  const std::vector<std::string> more = {"ODOM 0 0 0 0 0 0 0.5 host 0.5",
                                         flaserLine({"1.5", "2", "2.25", "81.91", "3"}, 1, 2, 0.5, 1.0),
                                         "NEFF 30",
                                         "",
                                         flaserLine({"1.25", "2", "2.5", "81.91", "3.5"}, 1.5, 2.25, 0.75, 1.5),
                                         "ODOM 1.5 2.25 0.75 0 0 0 1.6 host 1.6",
                                         flaserLine({"1", "2", "2.75", "81.91", "4"}, 2, 2.75, -3.0, 2.0)};
  lines.insert(lines.end(), more.begin(), more.end());
  return lines;
}

void expectSmallFlaserLog(LaserDataset& dataset, double maxRange) {
  const LaserGeometry& g = dataset.geometry();
  EXPECT_EQ(g.beams, 5u);
  EXPECT_DOUBLE_EQ(g.angleMin, -kPi / 2);
  EXPECT_DOUBLE_EQ(g.angleStep, kPi / 4) << "five readings (odd) span 180 degrees";
  EXPECT_DOUBLE_EQ(g.maxRange, maxRange);
  EXPECT_EQ(dataset.referenceKind(), "reference");
  ASSERT_EQ(dataset.frameCount(), std::optional<size_t>(3));
  ASSERT_EQ(dataset.groundTruth().size(), 3u);
  EXPECT_DOUBLE_EQ(dataset.groundTruth()[2].time, 2.0);
  EXPECT_NEAR(toPose2(dataset.groundTruth()[2].pose).yaw, -3.0, 1e-15);
  const std::vector<LaserFrame> frames = readAll(dataset);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1].index, 1u);
  EXPECT_EQ(frames[1].ranges, (std::vector<float>{1.25f, 2, 2.5f, 81.91f, 3.5f}));
  EXPECT_DOUBLE_EQ(frames[1].timestamp, 1.5);
  EXPECT_DOUBLE_EQ(frames[1].reference->x, 1.5);
  EXPECT_DOUBLE_EQ(frames[1].reference->y, 2.25);
  EXPECT_DOUBLE_EQ(frames[1].reference->yaw, 0.75);
}

TEST(CarmenDataset, FlaserLogsReadTheSamePlainAndGzipWhateverTheName) {
  TempDir dir("carmen");
  writeLines(dir / "log.txt", smallFlaserLog(true));
  writeGzip(dir / "log.gz", readText(dir / "log.txt"));
  fs::copy_file(dir / "log.gz", dir / "compressed.log");  // gzip under a plain name
  for (const std::string& name : {"log.txt", "log.gz", "compressed.log"}) {
    SCOPED_TRACE(name);
    auto dataset = openLaserDataset("carmen:" + (dir / name));
    expectSmallFlaserLog(*dataset, 40);
    EXPECT_NE(dataset->description().find(name == "log.txt" ? "plain" : "gzip"), std::string::npos)
        << dataset->description();
  }
  writeLines(dir / "default.log", smallFlaserLog(false));
  expectSmallFlaserLog(*openLaserDataset("carmen:" + (dir / "default.log")), 50);
}

TEST(CarmenDataset, RobotLaser1GivesItsOwnGeometryAndTheLasersPose) {
  TempDir dir("carmen");
  // Three readings, two remissions; the laser 0.1 m ahead of the robot.
  const auto line = [](double range, double x, double time) {
    return fmt::format(
        "ROBOTLASER1 0 -1.5 3 1.5 20 0.01 0 3 1 {} 3 2 0.5 0.5 {} 0 0.25 {} 0 0.25 0.3 0.1 0.5 0.2 0 "
        "{} host {}",
        range, x + 0.1, x, time, time);
  };
  writeLines(dir / "robot.log", {line(2, 0, 10), flaserLine({"1", "2", "3"}, 9, 9, 0, 10.5),
                                 "RAWLASER1 0 -1.5 3 1.5 20 0.01 0 3 1 2 3 0 10.6 host 10.6", line(2.5, 1, 11)});
  auto dataset = openLaserDataset("carmen:" + (dir / "robot.log"));
  EXPECT_EQ(dataset->geometry().beams, 3u);
  EXPECT_DOUBLE_EQ(dataset->geometry().angleMin, -1.5);
  EXPECT_DOUBLE_EQ(dataset->geometry().angleStep, 1.5);
  EXPECT_DOUBLE_EQ(dataset->geometry().maxRange, 20);
  const std::vector<LaserFrame> frames = readAll(*dataset);
  ASSERT_EQ(frames.size(), 2u) << "the FLASER line of the same laser is skipped";
  EXPECT_EQ(frames[1].ranges, (std::vector<float>{1, 2.5f, 3}));
  EXPECT_DOUBLE_EQ(frames[1].reference->x, 1.1);
  EXPECT_DOUBLE_EQ(frames[1].reference->yaw, 0.25);
  EXPECT_DOUBLE_EQ(frames[1].timestamp, 11);
}

TEST(CarmenDataset, OdometryIsTheReferenceWithSeededDrift) {
  TempDir dir("carmen");
  writeLines(dir / "log", smallFlaserLog(true));
  const std::string spec = "carmen:" + (dir / "log");
  for (const LaserFrame& f : readAll(*openLaserDataset(spec + ",odometry_noise=0"))) {
    EXPECT_EQ(f.odometry.x, f.reference->x);
    EXPECT_EQ(f.odometry.yaw, f.reference->yaw);
  }
  const std::vector<LaserFrame> a = readAll(*openLaserDataset(spec)), b = readAll(*openLaserDataset(spec)),
                                c = readAll(*openLaserDataset(spec + ",seed=9,odometry_noise=0.05"));
  EXPECT_EQ(a[0].odometry.x, a[0].reference->x);
  EXPECT_NE(a[2].odometry.x, a[2].reference->x);
  EXPECT_EQ(a[2].odometry.x, b[2].odometry.x);
  EXPECT_NE(a[2].odometry.x, c[2].odometry.x);
  // The increment's error is a few percent of the motion (0.5 m, 0.25 rad).
  const Pose2 truth = between(*a[0].reference, *a[1].reference), reported = between(a[0].odometry, a[1].odometry);
  EXPECT_NEAR(reported.x, truth.x, 0.05 * 0.56 * 6);
  EXPECT_NEAR(reported.yaw, truth.yaw, 0.05 * (0.25 + 0.56) * 6);
}

TEST(CarmenDataset, ScansStampedAtOrSlightlyBeforeTheirPredecessorFollowIt) {
  TempDir dir("carmen");
  writeLines(dir / "log", {flaserLine({"1", "2"}, 0, 0, 0, 100), flaserLine({"1", "2"}, 0, 0, 0, 99.2),
                           flaserLine({"1", "2"}, 0, 0, 0, 99.2), flaserLine({"1", "2"}, 0, 0, 0, 100.5)});
  auto dataset = openLaserDataset("carmen:" + (dir / "log"));
  const Trajectory& t = dataset->groundTruth();
  ASSERT_EQ(t.size(), 4u);
  EXPECT_DOUBLE_EQ(t[1].time, 100.001);
  EXPECT_DOUBLE_EQ(t[2].time, 100.002);
  EXPECT_DOUBLE_EQ(t[3].time, 100.5);
  EXPECT_NE(dataset->description().find("2 scans restamped"), std::string::npos) << dataset->description();
  EXPECT_DOUBLE_EQ(readAll(*dataset)[2].timestamp, 100.002);
}

// The shared corrected logs (../shared/data/carmen): each opens; scans, beams and max range as the
// files hold them (counted with zcat | grep -c FLASER).
TEST(CarmenDataset, SharedCorrectedLogsOpen) {
  struct Expected {
    const char* name;
    size_t scans, beams;
    double maxRange;
  };
  const Expected logs[] = {{"intel-corrected.log.gz", 910, 180, 50},
                           {"aces-corrected.log.gz", 440, 180, 50},
                           {"csail-corrected.log.gz", 406, 361, 50},
                           {"freiburg-079-corrected.log.gz", 4791, 360, 80.99}};
  const std::string folder = testkit::dataFolder() + "/carmen";
  if (!fs::exists(folder + "/intel-corrected.log.gz")) {
    GTEST_SKIP() << "real data absent: " << folder << " (set SLAMPERF_DATA to the shared data folder)";
  }
  for (const Expected& e : logs) {
    SCOPED_TRACE(e.name);
    auto dataset = openLaserDataset("carmen:" + folder + "/" + e.name);
    EXPECT_EQ(dataset->frameCount(), std::optional<size_t>(e.scans));
    EXPECT_EQ(dataset->geometry().beams, e.beams);
    EXPECT_DOUBLE_EQ(dataset->geometry().maxRange, e.maxRange);
  }
  // Intel, read through: its first scan as the file has it, every scan delivered.
  auto intel = openLaserDataset("carmen:" + folder + "/intel-corrected.log.gz");
  LaserFrame frame;
  ASSERT_TRUE(intel->next(frame));
  EXPECT_FLOAT_EQ(frame.ranges[0], 1.09f);
  EXPECT_DOUBLE_EQ(frame.reference->x, 0.600266);
  EXPECT_DOUBLE_EQ(frame.reference->yaw, -0.354665);
  size_t scans = 1;
  double farthest = 0;
  while (intel->next(frame)) {
    ++scans;
    farthest = std::max(farthest, std::hypot(frame.reference->x, frame.reference->y));
  }
  EXPECT_EQ(scans, 910u);
  EXPECT_GT(farthest, 10.0) << "the Intel lab is about 30 m across";
}

TEST(LaserDatasets, SetDefaultsReachLaserSpecs) {
  const std::vector<DatasetOption> defaults = {{"odometry_noise", "0.1"}, {"undistort", "yes"}};
  EXPECT_EQ(withDefaultOptions("carmen:/d/a,b.log", defaults), "carmen:/d/a,b.log,odometry_noise=0.1");
  EXPECT_EQ(withDefaultOptions("carmen:/d/x.log,odometry_noise=0", defaults), "carmen:/d/x.log,odometry_noise=0");
  EXPECT_EQ(withDefaultOptions("synthetic:office", defaults), "synthetic:office,odometry_noise=0.1");
}

TEST(LaserDatasets, BadSpecsListTheValidOnes) {
  expectErrorContaining([] { openLaserDataset("synthetic:mall"); }, {"mall", "office"});
  expectErrorContaining([] { openLaserDataset("synthetic:office,frames=3"); }, {"frames", "scans, seed"});
  expectErrorContaining([] { openLaserDataset("synthetic:office,scans=0"); }, {"scans", "[1, 1000000]"});
  expectErrorContaining([] { openLaserDataset("synthetic:office,range_noise=-1"); }, {"range_noise"});
  expectErrorContaining([] { openLaserDataset("tum:/x"); }, {"tum:/x", "carmen:<file>", "synthetic:<office>"});
  expectErrorContaining([] { openLaserDataset("carmen:"); }, {"names no file"});
  expectErrorContaining([] { openLaserDataset("carmen:/x.log,seed=1,noise=2"); }, {"noise", "odometry_noise, seed"});
  expectErrorContaining([] { openLaserDataset("carmen:/x.log,odometry_noise=2"); }, {"odometry_noise", "[0, 1]"});
  EXPECT_EQ(openLaserDataset("synthetic")->frameCount(), std::optional<size_t>(650));
}

}  // namespace
}  // namespace slamperf
