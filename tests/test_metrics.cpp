// Trajectory I/O (TUM format) and accuracy metrics (ATE, RPE, association), checked against
// constructions whose answer is known exactly.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "common/error.h"
#include "metrics.h"
#include "trajectory.h"

namespace slamperf {
namespace {

// Fixed so failures reproduce; every randomised test prints the seed it used (SCOPED_TRACE).
constexpr uint64_t kSeed = 0x5a1d9e4f;
constexpr int kTrials = 5;
// A realistic epoch (TUM's timestamps are Unix times) so time arithmetic meets real rounding.
constexpr double kStartTime = 1305031229.528784;
constexpr double kRateHz = 30;

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Eigen::Isometry3d randomRigidMotion(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
  motion.linear() = q.normalized().toRotationMatrix();
  motion.translation() = Eigen::Vector3d(uniform(rng, -5, 5), uniform(rng, -5, 5), uniform(rng, -5, 5));
  return motion;
}

// A smooth camera path: position and rotation vector are sums of random sinusoids of time.
Trajectory randomSmoothTrajectory(std::mt19937_64& rng, size_t poses) {
  constexpr int kTerms = 3;
  Eigen::Vector3d amplitude[kTerms], phase[kTerms], rotAmplitude[kTerms], rotPhase[kTerms];
  double frequency[kTerms];
  for (int k = 0; k < kTerms; ++k) {
    for (int a = 0; a < 3; ++a) {
      amplitude[k][a] = uniform(rng, 0.2, 2.0);
      phase[k][a] = uniform(rng, 0, 2 * EIGEN_PI);
      rotAmplitude[k][a] = uniform(rng, 0.1, 0.6);
      rotPhase[k][a] = uniform(rng, 0, 2 * EIGEN_PI);
    }
    frequency[k] = uniform(rng, 0.05, 0.5);  // Hz
  }
  Trajectory trajectory(poses);
  for (size_t i = 0; i < poses; ++i) {
    const double tau = i / kRateHz;
    Eigen::Vector3d position = Eigen::Vector3d::Zero(), rotation = Eigen::Vector3d::Zero();
    for (int k = 0; k < kTerms; ++k) {
      for (int a = 0; a < 3; ++a) {
        position[a] += amplitude[k][a] * std::sin(2 * EIGEN_PI * frequency[k] * tau + phase[k][a]);
        rotation[a] += rotAmplitude[k][a] * std::sin(2 * EIGEN_PI * frequency[k] * tau + rotPhase[k][a]);
      }
    }
    trajectory[i].time = kStartTime + tau;
    trajectory[i].pose.linear() =
        Eigen::AngleAxisd(rotation.norm(), rotation.normalized()).toRotationMatrix();
    trajectory[i].pose.translation() = position;
  }
  return trajectory;
}

Trajectory transformed(const Eigen::Isometry3d& motion, Trajectory trajectory) {
  for (StampedPose& p : trajectory) p.pose = motion * p.pose;
  return trajectory;
}

// Drops a random fraction of poses (never the first), so that pose spacing is uneven.
Trajectory withRandomGaps(std::mt19937_64& rng, const Trajectory& trajectory, double dropFraction) {
  Trajectory kept{trajectory.front()};
  for (size_t i = 1; i < trajectory.size(); ++i) {
    if (uniform(rng, 0, 1) >= dropFraction) kept.push_back(trajectory[i]);
  }
  return kept;
}

double rotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(Eigen::Matrix3d(a.transpose() * b)).angle();
}

// ---- statistics ----

TEST(ErrorStats, HandWorkedEvenCount) {
  // Sorted 1 2 4 7: mean 3.5, median (2+4)/2 = 3, deviations -2.5 -1.5 0.5 3.5 -> variance 21/4,
  // mean square (1+4+16+49)/4 = 17.5.
  ErrorStats s = computeErrorStats({7, 1, 4, 2});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 3.5);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(5.25));
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(17.5));
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 7);
}

TEST(ErrorStats, HandWorkedOddCountAndSingleValue) {
  ErrorStats s = computeErrorStats({5, 1, 3});
  EXPECT_DOUBLE_EQ(s.median, 3);
  EXPECT_DOUBLE_EQ(s.mean, 3);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(8.0 / 3));  // population: (4 + 4 + 0) / 3
  ErrorStats one = computeErrorStats({2.5});
  EXPECT_DOUBLE_EQ(one.median, 2.5);
  EXPECT_DOUBLE_EQ(one.std, 0);
  EXPECT_DOUBLE_EQ(one.rmse, 2.5);
  EXPECT_THROW(computeErrorStats({}), Error);
}

TEST(ErrorStats, StdOfTightSpreadDoesNotCancel) {
  // Large mean, tiny spread: a one-pass sum-of-squares formula would lose it entirely.
  ErrorStats s = computeErrorStats({1e8 + 1, 1e8 - 1, 1e8 + 1, 1e8 - 1});
  EXPECT_NEAR(s.std, 1.0, 1e-6);
}

// ---- association ----

TEST(Associate, OffsetsWithinThresholdAssociateBeyondDoNot) {
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    Trajectory gt(50), near, far;
    for (size_t i = 0; i < gt.size(); ++i) gt[i].time = kStartTime + 0.1 * i;  // 10 Hz
    for (size_t i = 0; i < gt.size(); ++i) {
      const double sign = uniform(rng, 0, 1) < 0.5 ? -1 : 1;
      near.push_back({gt[i].time + sign * uniform(rng, 0, 0.0195), Eigen::Isometry3d::Identity()});
      far.push_back({gt[i].time + sign * uniform(rng, 0.0205, 0.05), Eigen::Isometry3d::Identity()});
    }
    const auto matches = associate(gt, near, 0.02);
    ASSERT_EQ(matches.size(), gt.size());
    for (size_t i = 0; i < matches.size(); ++i) {
      EXPECT_EQ(matches[i].first, i);
      EXPECT_EQ(matches[i].second, i);
    }
    EXPECT_TRUE(associate(gt, far, 0.02).empty());
    EXPECT_EQ(associate(gt, far, 0.06).size(), gt.size());  // a wider threshold does take them
  }
}

TEST(Associate, GreedyBySmallestDifferenceOneToOne) {
  auto at = [](std::vector<double> times) {
    Trajectory t;
    for (double time : times) t.push_back({time, Eigen::Isometry3d::Identity()});
    return t;
  };
  // Both estimates are nearest to gt 1 (0.009 and 0.008 away); greedy gives gt 1 to the closer
  // (est 1), and est 0 takes gt 0 (0.010 away), as associate.py does.
  auto matches = associate(at({0.0, 0.019}), at({0.010, 0.011}), 0.02);
  ASSERT_EQ(matches.size(), 2u);
  EXPECT_EQ(matches[0], std::make_pair(size_t(0), size_t(0)));
  EXPECT_EQ(matches[1], std::make_pair(size_t(1), size_t(1)));
  // Two estimates near one gt pose: only the closer one is paired.
  matches = associate(at({0.0, 1.0}), at({0.012, 0.005}), 0.02);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0], std::make_pair(size_t(0), size_t(1)));
  // Unsorted ground truth is found all the same; pairs come sorted by estimated time.
  matches = associate(at({3.0, 1.0, 2.0}), at({2.001, 0.999, 3.01}), 0.02);
  ASSERT_EQ(matches.size(), 3u);
  EXPECT_EQ(matches[0], std::make_pair(size_t(1), size_t(1)));
  EXPECT_EQ(matches[1], std::make_pair(size_t(2), size_t(0)));
  EXPECT_EQ(matches[2], std::make_pair(size_t(0), size_t(2)));
  EXPECT_THROW(associate(at({0}), at({0}), -1), Error);
}

// ---- absolute trajectory error ----

TEST(AbsoluteTrajectoryError, RigidlyMovedCopyIsZero) {
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 100 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    Trajectory gt = randomSmoothTrajectory(rng, 300);
    const Eigen::Isometry3d motion = randomRigidMotion(rng);
    Trajectory est = transformed(motion, gt);
    for (StampedPose& p : est) p.time += uniform(rng, -0.015, 0.015);  // still associates
    AteResult ate = absoluteTrajectoryError(gt, est);
    EXPECT_EQ(ate.matched, gt.size());
    EXPECT_EQ(ate.translation.count, gt.size());
    EXPECT_LT(ate.translation.rmse, 1e-9);
    EXPECT_LT(ate.translation.max, 1e-9);
    // The alignment undoes the motion.
    EXPECT_TRUE((ate.alignment * motion).matrix().isIdentity(1e-9)) << (ate.alignment * motion).matrix();
  }
}

TEST(AbsoluteTrajectoryError, PlanarPathAlignsWithProperRotation) {
  // Coplanar points leave the cross-covariance rank 2, where U V^T alone may be a reflection.
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 200 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    Trajectory gt = randomSmoothTrajectory(rng, 200);
    for (StampedPose& p : gt) p.pose.translation().z() = 0;
    gt = transformed(randomRigidMotion(rng), gt);
    const Eigen::Isometry3d motion = randomRigidMotion(rng);
    AteResult ate = absoluteTrajectoryError(gt, transformed(motion, gt));
    EXPECT_LT(ate.translation.rmse, 1e-9);
    EXPECT_NEAR(ate.alignment.linear().determinant(), 1.0, 1e-9);
    EXPECT_TRUE((ate.alignment * motion).matrix().isIdentity(1e-9)) << (ate.alignment * motion).matrix();
  }
}

TEST(AbsoluteTrajectoryError, MirroredEstimateIsNotFittedByAReflection) {
  std::mt19937_64 rng(kSeed + 300);
  SCOPED_TRACE(fmt::format("seed {}", kSeed + 300));
  Trajectory gt = randomSmoothTrajectory(rng, 300);
  Trajectory est = gt;
  for (StampedPose& p : est) p.pose.translation().x() *= -1;  // a reflection would fit this exactly
  AteResult ate = absoluteTrajectoryError(gt, est);
  EXPECT_NEAR(ate.alignment.linear().determinant(), 1.0, 1e-9);
  EXPECT_GT(ate.translation.rmse, 0.05);
}

TEST(AbsoluteTrajectoryError, AlignmentMinimisesSquaredError) {
  // With noise no alignment is exact; any small change of the returned one must not do better.
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 400 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, 0.05);
    Trajectory gt = randomSmoothTrajectory(rng, 150);
    Trajectory est = transformed(randomRigidMotion(rng), gt);
    for (StampedPose& p : est) p.pose.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    AteResult ate = absoluteTrajectoryError(gt, est);
    auto sumSquares = [&](const Eigen::Isometry3d& alignment) {
      double sum = 0;
      for (size_t i = 0; i < gt.size(); ++i) {
        sum += (alignment * est[i].pose.translation() - gt[i].pose.translation()).squaredNorm();
      }
      return sum;
    };
    const double best = sumSquares(ate.alignment);
    EXPECT_NEAR(best / gt.size(), ate.translation.rmse * ate.translation.rmse, 1e-12);
    for (int k = 0; k < 100; ++k) {
      Eigen::Vector3d axis(noise(rng), noise(rng), noise(rng));
      Eigen::Isometry3d nudge = Eigen::Isometry3d::Identity();
      nudge.linear() = Eigen::AngleAxisd(1e-3, axis.normalized()).toRotationMatrix();
      nudge.translation() = Eigen::Vector3d(noise(rng), noise(rng), noise(rng)) * 1e-2;
      EXPECT_GE(sumSquares(nudge * ate.alignment), best);
    }
  }
}

TEST(AbsoluteTrajectoryError, AlternatingOffsetAcrossThePlaneOfMotionGivesItsSize) {
  // A circle sampled over whole turns, each estimated position pushed +d or -d (alternately)
  // along the circle's normal. The offsets sum to zero and, weighted by position, cancel too
  // (sum (-1)^k e^{i theta_k} = 0), so no rigid motion can reduce them: every error is d.
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 500 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    const double d = uniform(rng, 0.01, 0.1), radius = uniform(rng, 0.5, 3);
    const size_t poses = 2 * static_cast<size_t>(uniform(rng, 50, 200));
    Trajectory circle(poses), shifted(poses);
    for (size_t k = 0; k < poses; ++k) {
      const double theta = 2 * EIGEN_PI * k / poses;
      circle[k].time = kStartTime + k / kRateHz;
      circle[k].pose.linear() = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      circle[k].pose.translation() = Eigen::Vector3d(radius * std::cos(theta), radius * std::sin(theta), 0);
      shifted[k] = circle[k];
      shifted[k].pose.translation().z() = k % 2 == 0 ? d : -d;
    }
    AteResult ate = absoluteTrajectoryError(transformed(randomRigidMotion(rng), circle),
                                            transformed(randomRigidMotion(rng), shifted));
    EXPECT_EQ(ate.matched, poses);
    EXPECT_NEAR(ate.translation.rmse, d, 1e-9);
    EXPECT_NEAR(ate.translation.mean, d, 1e-9);
    EXPECT_NEAR(ate.translation.median, d, 1e-9);
    EXPECT_NEAR(ate.translation.min, d, 1e-9);
    EXPECT_NEAR(ate.translation.max, d, 1e-9);
    EXPECT_LT(ate.translation.std, 1e-9);
  }
}

TEST(AbsoluteTrajectoryError, TooFewAssociatedPosesIsAnError) {
  std::mt19937_64 rng(kSeed + 600);
  SCOPED_TRACE(fmt::format("seed {}", kSeed + 600));
  Trajectory gt;  // 10 Hz
  for (const StampedPose& p : randomSmoothTrajectory(rng, 90)) {
    if (gt.empty() || p.time - gt.back().time > 0.099) gt.push_back(p);
  }
  Trajectory shifted = gt;
  for (StampedPose& p : shifted) p.time += 0.019;
  EXPECT_EQ(absoluteTrajectoryError(gt, shifted).matched, gt.size());
  for (StampedPose& p : shifted) p.time += 0.002;  // now 0.021 s from the nearest gt pose
  EXPECT_THROW(absoluteTrajectoryError(gt, shifted), Error);
  EXPECT_THROW(absoluteTrajectoryError(gt, Trajectory(gt.begin(), gt.begin() + 2)), Error);
  EXPECT_THROW(absoluteTrajectoryError(gt, Trajectory{}), Error);
}

// ---- relative pose error ----

TEST(RelativePoseError, RigidlyMovedCopyIsZero) {
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 700 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    const size_t poses = 300;
    Trajectory gt = randomSmoothTrajectory(rng, poses);
    RpeResult rpe = relativePoseError(gt, transformed(randomRigidMotion(rng), gt), 1.0);
    // At 30 Hz every pose but the last 30 has a partner exactly 1 s later.
    EXPECT_EQ(rpe.pairs, poses - 30);
    EXPECT_EQ(rpe.translation.count, rpe.pairs);
    EXPECT_DOUBLE_EQ(rpe.delta, 1.0);
    EXPECT_LT(rpe.translation.max, 1e-9);
    EXPECT_LT(rpe.rotation.max, 1e-9);
  }
}

TEST(RelativePoseError, PairsPosesExactlyDeltaApartDespiteRounding) {
  // A 10 Hz clock made by adding 0.1 per frame to a Unix time: pose k+10 is 1 s after pose k in
  // intent but up to ~1e-6 s short of it in floating point. Each pose must still pair with it.
  std::mt19937_64 rng(kSeed + 750);
  SCOPED_TRACE(fmt::format("seed {}", kSeed + 750));
  Trajectory gt = randomSmoothTrajectory(rng, 100);
  double time = kStartTime;
  for (StampedPose& p : gt) {
    p.time = time;
    time += 0.1;
  }
  ASSERT_LT(gt[10].time - gt[0].time, 1.0);  // the rounding this test is about
  Trajectory est = gt;
  for (StampedPose& p : est) p.pose.pretranslate(Eigen::Vector3d(0.2 * (p.time - kStartTime), 0, 0));
  RpeResult rpe = relativePoseError(gt, est, 1.0);
  EXPECT_EQ(rpe.pairs, gt.size() - 10);
  EXPECT_NEAR(rpe.translation.max, 0.2, 1e-9);
}

TEST(RelativePoseError, ConstantExtraVelocityGivesItsDrift) {
  // est_i = translate(v (t_i - t0) x) * gt_i, so E = gt_j^-1 translate(v dt x) gt_j: |trans E| = v dt.
  // Gaps make dt vary, so dividing by delta instead of the real dt would show.
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 800 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    const double velocity = uniform(rng, 0.01, 0.5);
    Trajectory gt = randomSmoothTrajectory(rng, 400);
    Trajectory est = withRandomGaps(rng, gt, 0.3);
    for (StampedPose& p : est) p.pose.pretranslate(Eigen::Vector3d(velocity * (p.time - kStartTime), 0, 0));
    RpeResult rpe = relativePoseError(gt, est, 1.0);
    EXPECT_GT(rpe.pairs, 100u);
    EXPECT_NEAR(rpe.translation.rmse, velocity, 1e-9);
    EXPECT_NEAR(rpe.translation.min, velocity, 1e-9);
    EXPECT_NEAR(rpe.translation.max, velocity, 1e-9);
    EXPECT_LT(rpe.rotation.max, 1e-9);
  }
}

TEST(RelativePoseError, ConstantExtraYawRateGivesItsDrift) {
  // est_i = rotZ(w (t_i - t0)) * gt_i: E = gt_j^-1 rotZ(w dt) gt_j, a rotation by exactly w dt.
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 900 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    const double degreesPerSecond = uniform(rng, 0.5, 20);
    Trajectory gt = randomSmoothTrajectory(rng, 400);
    Trajectory est = withRandomGaps(rng, gt, 0.3);
    for (StampedPose& p : est) {
      const double yaw = degreesPerSecond * (p.time - kStartTime) * EIGEN_PI / 180;
      p.pose.prerotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    }
    RpeResult rpe = relativePoseError(gt, est, 1.0);
    EXPECT_GT(rpe.pairs, 100u);
    EXPECT_NEAR(rpe.rotation.rmse, degreesPerSecond, 1e-7);
    EXPECT_NEAR(rpe.rotation.min, degreesPerSecond, 1e-7);
    EXPECT_NEAR(rpe.rotation.max, degreesPerSecond, 1e-7);
  }
}

TEST(RelativePoseError, DeltaLongerThanTheRunOrNotPositiveIsAnError) {
  std::mt19937_64 rng(kSeed + 1000);
  Trajectory gt = randomSmoothTrajectory(rng, 60);  // 2 s
  EXPECT_NO_THROW(relativePoseError(gt, gt, 1.5));
  EXPECT_THROW(relativePoseError(gt, gt, 2.5), Error);
  EXPECT_THROW(relativePoseError(gt, gt, 0), Error);
  EXPECT_THROW(relativePoseError(gt, gt, -1), Error);
  Trajectory offset = gt;
  for (StampedPose& p : offset) p.time += 100;
  EXPECT_THROW(relativePoseError(gt, offset, 1.0), Error);
}

// ---- reports ----

TEST(Format, AteAndRpeLinesNameStatisticAndUnit) {
  AteResult ate;
  ate.translation = computeErrorStats({0.03, 0.04});  // rmse sqrt(0.00125)
  ate.matched = 2;
  const std::string a = formatAte(ate);
  EXPECT_NE(a.find("compared_pose_pairs 2 pairs\n"), std::string::npos) << a;
  EXPECT_NE(a.find("absolute_translational_error.rmse 0.035355 m\n"), std::string::npos) << a;
  EXPECT_NE(a.find("absolute_translational_error.min 0.030000 m\n"), std::string::npos) << a;
  for (const char* stat : {"mean", "median", "std", "max"}) {
    EXPECT_NE(a.find(fmt::format("absolute_translational_error.{} ", stat)), std::string::npos) << a;
  }
  RpeResult rpe;
  rpe.translation = computeErrorStats({0.0123});
  rpe.rotation = computeErrorStats({0.45});
  rpe.pairs = 1;
  rpe.delta = 1;
  const std::string r = formatRpe(rpe);
  EXPECT_NE(r.find("translational_drift.rmse 0.012300 m/s\n"), std::string::npos) << r;
  EXPECT_NE(r.find("rotational_drift.median 0.450000 deg/s\n"), std::string::npos) << r;
  EXPECT_NE(r.find("compared_pose_pairs 1 pairs\n"), std::string::npos) << r;
}

// ---- TUM files ----

class TrajectoryFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           fmt::format("slamperf_test_metrics_{}_{}", getpid(), info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(TrajectoryFile, WriteThenReadRoundTrips) {
  for (int trial = 0; trial < kTrials; ++trial) {
    const uint64_t seed = kSeed + 1100 + trial;
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937_64 rng(seed);
    Trajectory written = transformed(randomRigidMotion(rng), randomSmoothTrajectory(rng, 200));
    for (StampedPose& p : written) p.time = std::round(p.time * 1e6) / 1e6;  // the format's resolution
    const std::string path = (dir_ / "trajectory.txt").string();
    write("trajectory.txt", "stale content that must be replaced\n");
    writeTumTrajectory(path, written);
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
    Trajectory read = readTumTrajectory(path);
    ASSERT_EQ(read.size(), written.size());
    for (size_t i = 0; i < read.size(); ++i) {
      EXPECT_NEAR(read[i].time, written[i].time, 1e-7) << "pose " << i;
      EXPECT_LT((read[i].pose.translation() - written[i].pose.translation()).norm(), 1e-7) << "pose " << i;
      EXPECT_LT(rotationAngleBetween(read[i].pose.linear(), written[i].pose.linear()), 1e-8) << "pose " << i;
    }
  }
}

TEST_F(TrajectoryFile, FormatsOnePoseAsTum) {
  StampedPose pose;
  pose.time = 1305031229.528784;
  pose.pose.linear() = Eigen::AngleAxisd(EIGEN_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.pose.translation() = Eigen::Vector3d(1.5, -0.25, 3);
  EXPECT_EQ(formatTumPose(pose), "1305031229.528784 1.5 -0.25 3 0 0 0.707106781 0.707106781");
  // q and -q are one rotation; the written one has qw >= 0.
  pose.pose.linear() = Eigen::AngleAxisd(1.5 * EIGEN_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_EQ(formatTumPose(pose), "1305031229.528784 1.5 -0.25 3 0 0 -0.707106781 0.707106781");
}

TEST_F(TrajectoryFile, ReadsCommentsBlankLinesCrlfAndRoundedQuaternions) {
  const std::string path = write("gt.txt",
                                 "# ground truth trajectory\r\n"
                                 "# timestamp tx ty tz qx qy qz qw\r\n"
                                 "\r\n"
                                 "   \t\r\n"
                                 "1305031225.9334 1.3357 0.6698 1.6180 0.6504 0.6012 -0.3056 -0.3496\r\n"
                                 "  +2.5\t-1e-3 2E1 0 0 0 0 1\r\n");
  Trajectory t = readTumTrajectory(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[0].time, 1305031225.9334);
  EXPECT_DOUBLE_EQ(t[0].pose.translation().y(), 0.6698);
  // 4-decimal quaternion: normalised, so the rotation is orthonormal.
  EXPECT_TRUE((t[0].pose.linear() * t[0].pose.linear().transpose()).isIdentity(1e-12));
  const Eigen::Quaterniond q(-0.3496, 0.6504, 0.6012, -0.3056);
  EXPECT_LT(rotationAngleBetween(t[0].pose.linear(), q.normalized().toRotationMatrix()), 1e-12);
  EXPECT_DOUBLE_EQ(t[1].time, 2.5);
  EXPECT_EQ(t[1].pose.translation(), Eigen::Vector3d(-1e-3, 20, 0));
  EXPECT_TRUE(readTumTrajectory(write("empty.txt", "# nothing yet\n")).empty());
}

TEST_F(TrajectoryFile, ReadsIclNuimFreiburgFrameNumbers) {
  // ICL-NUIM's *.gt.freiburg: the first column is a 1-based frame number.
  const std::string path = write("livingRoom0.gt.freiburg",
                                 "1 0 0 -2.25 0 0 0 1\n"
                                 "2 0.000790 0.020449 -2.24995 -0.000141 0.000986 0.000104 1\n");
  Trajectory t = readTumTrajectory(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].time, 1);
  EXPECT_EQ(t[1].time, 2);
  EXPECT_DOUBLE_EQ(t[1].pose.translation().z(), -2.24995);
}

TEST_F(TrajectoryFile, EveryMalformedLineNamesFileAndLine) {
  struct Case {
    const char* line;
    const char* expected;  // part of the message after "file:line: "
  };
  const Case cases[] = {
      {"1 2 3 4 5", "expected 8 numbers (timestamp tx ty tz qx qy qz qw), found 5"},
      {"1 2 3 4 0 0 0 1 9", "found 9"},
      {"1,2,3,4,0,0,0,1", "found 1"},
      {"1 2 abc 4 0 0 0 1", "ty 'abc' is not a number"},
      {"1 2 3x 4 0 0 0 1", "ty '3x' is not a number"},
      {"1 2 3 +-4 0 0 0 1", "tz '+-4' is not a number"},
      {"1 2 3 4 0 0 0 1 # trailing comment", "found 11"},
      {"1 nan 3 4 0 0 0 1", "tx 'nan' is not finite"},
      {"1 2 3 inf 0 0 0 1", "tz 'inf' is not finite"},
      {"1 2 3 1e999 0 0 0 1", "tz '1e999' is out of the range"},
      {"1 0 0 0 0 0 0 0", "quaternion (qx qy qz qw) is zero"},
      {"1 0 0 0 0 0 0 2", "quaternion (qx qy qz qw) has norm 2"},
      {"1 0 0 0 0.5 0.5 0.5 0.4", "has norm 0.9"},
  };
  int index = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.line);
    // Line 5 is the bad one, after a comment, a blank line and two good poses (CRLF for some).
    const std::string path = write(fmt::format("bad{}.txt", index++),
                                   fmt::format("# timestamp tx ty tz qx qy qz qw\n\n0 0 0 0 0 0 0 1\r\n"
                                               "0.5 0 0 0 0 0 0 1\n{}\n2 0 0 0 0 0 0 1\n",
                                               c.line));
    try {
      readTumTrajectory(path);
      ADD_FAILURE() << "no error for: " << c.line;
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path + ":5: ", 0), 0u) << message;
      EXPECT_NE(message.find(c.expected), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  }
}

TEST_F(TrajectoryFile, MissingOrUnreadableFileNamesThePath) {
  const std::string missing = (dir_ / "no_such_groundtruth.txt").string();
  for (const std::string& path : {missing, dir_.string()}) {
    try {
      readTumTrajectory(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path + ": "), std::string::npos) << e.what();
    }
  }
  // Writing into a folder that does not exist fails with the path too, leaving nothing behind.
  const std::string unwritable = (dir_ / "missing_folder" / "trajectory.txt").string();
  try {
    writeTumTrajectory(unwritable, Trajectory(1));
    ADD_FAILURE() << "no error writing " << unwritable;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(unwritable), std::string::npos) << e.what();
  }
}

// A straight drive in the plane with a little sideways wobble, turned 0.3 rad about z and moved:
// the planar alignment recovers the motion and never tilts the path out of the plane.
TEST(PlanarAlignment, RecoversARotationAboutZAndATranslation) {
  std::vector<Eigen::Vector3d> source, target;
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
  motion.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  motion.translation() = Eigen::Vector3d(1, 2, 0.5);
  for (int k = 0; k < 50; ++k) {
    source.emplace_back(0.1 * k, 0.001 * std::sin(k), 0);
    target.push_back(motion * source.back());
  }
  const Eigen::Isometry3d a = planarAlignment(source, target);
  EXPECT_TRUE(a.isApprox(motion, 1e-9)) << a.matrix();
  EXPECT_DOUBLE_EQ(a.linear()(2, 2), 1.0);
  EXPECT_THROW(planarAlignment({source[0]}, {target[0]}), Error);
  EXPECT_THROW(planarAlignment(source, {target[0], target[1]}), Error);
}

}  // namespace
}  // namespace slamperf
