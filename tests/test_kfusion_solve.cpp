// kfusion/solve.h, the 6x6 solve of the pipeline (updatePose) and of backends that run their own
// ICP (cuda's device ICP), against Eigen's formulation (kfusion_reference_solve.h: solveTwist's
// SVD, se3Exp): the same pose update on well-posed systems (Cholesky), on singular ones (the
// pseudo-inverse drops what the SVD drops), on nearly singular ones, and on an empty reduction.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "kfusion/pipeline.h"
#include "kfusion/solve.h"
#include "kfusion_reference_solve.h"
#include "testing/kfusion_inputs.h"

namespace slamperf::kfusion {
namespace {

using namespace slamperf::kfusiontest;  // NOLINT: the generators
using Twist = Eigen::Matrix<double, 6, 1>;

struct Update {
  Eigen::Isometry3d pose;
  double twistNorm;
  bool cholesky;
};

Update shared(const Reduction& r, const Eigen::Isometry3d& pose) {
  Update u{pose, 0, false};
  u.twistNorm = updatePose(r, u.pose, &u.cholesky);
  return u;
}

double largestDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  double d = 0;  // a loop: GCC 12 warns falsely inside Eigen's AVX-512 maxCoeff
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(a.matrix()(r, c) - b.matrix()(r, c)));
  return d;
}

TEST(KFusionSharedSolve, SharedSolveGivesTheEigenPoseUpdate) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  SCOPED_TRACE(fmt::format("seed {}", seed));
  for (int trial = 0; trial < 400; ++trial) {
    // Even trials: a well-posed system (the Cholesky path). Odd: a fronto-parallel plane (singular:
    // the pseudo-inverse path, as the SVD drops tx, ty and wz).
    const bool plane = trial % 2 == 1;
    const Reduction r = icpSystem(rng, plane);
    const Eigen::Isometry3d pose = Eigen::Translation3d(1, 1, 0.2) * Eigen::AngleAxisd(0.3, unitVector(rng));
    const Twist twist = solveTwist(r);
    const Update u = shared(r, pose);
    ASSERT_LT(largestDifference(u.pose, se3Exp(twist) * pose), 1e-9) << "trial " << trial;
    ASSERT_EQ(u.cholesky, !plane) << "trial " << trial;
    ASSERT_NEAR(u.twistNorm, twist.norm(), 1e-9 * (1 + twist.norm())) << "trial " << trial;
  }
}

// A system scaled along one direction until the SVD's 1e-6 threshold drops it: the Cholesky path
// must refuse it (its proof fails) and the pseudo-inverse must drop the same direction.
TEST(KFusionSharedSolve, NearlySingularSystemsDropWhatTheSvdDrops) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  SCOPED_TRACE(fmt::format("seed {}", seed));
  for (const double scale : {1e-2, 1e-4, 1e-7, 1e-9}) {
    Reduction r = icpSystem(rng, false);
    // Scale J's rotation about x (column 3) by `scale`: rows and columns of A, entry of b.
    int k = 7;
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j, ++k) r[k] = float(r[k] * (i == 3 ? scale : 1) * (j == 3 ? scale : 1));
    r[4] = float(r[4] * scale);
    const Eigen::Isometry3d pose(Eigen::Translation3d(0.5, -0.2, 1));
    const Update u = shared(r, pose);
    const Twist twist = solveTwist(r);
    EXPECT_LT(largestDifference(u.pose, se3Exp(twist) * pose), 1e-7 * (1 + twist.norm())) << "scale " << scale;
    if (scale <= 1e-4) {
      EXPECT_FALSE(u.cholesky) << "scale " << scale;
    }
  }
}

TEST(KFusionSharedSolve, EmptyReductionLeavesThePose) {
  const Eigen::Isometry3d pose(Eigen::Translation3d(1, 2, 3));
  const Update u = shared(Reduction{}, pose);
  EXPECT_EQ(largestDifference(u.pose, pose), 0.0);
  EXPECT_EQ(u.twistNorm, 0.0);
  EXPECT_FALSE(u.cholesky);
}

}  // namespace
}  // namespace slamperf::kfusion
