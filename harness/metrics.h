// Trajectory accuracy as the TUM RGB-D benchmark measures it (Sturm et al., IROS 2012): absolute
// trajectory error after a rigid alignment, and relative pose error (drift) over a fixed time.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "trajectory.h"

namespace slamperf {

// Summary of a list of errors. std is the population standard deviation (numpy's std); the
// median of an even count is the mean of the two middle values.
struct ErrorStats {
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
  size_t count = 0;
};
// Throws slamperf::Error for an empty list.
ErrorStats computeErrorStats(std::vector<double> values);

// Pairs each estimated pose with the ground-truth pose nearest in time, at most maxTimeDiff
// apart, one to one: candidate pairs are taken greedily by smallest time difference, as TUM's
// associate.py does. Each pair is (index into gt, index into est); pairs are sorted by
// estimated time.
std::vector<std::pair<size_t, size_t>> associate(const Trajectory& gt, const Trajectory& est,
                                                 double maxTimeDiff);

// The rigid motion T (rotation and translation, no scale) minimising sum |target_k - T source_k|^2:
// Horn's closed-form absolute orientation, solved with the SVD of the cross-covariance (Umeyama
// 1991) and guarded against reflections so that T is always a proper rotation. Needs at least
// three points; throws slamperf::Error otherwise or when the sizes differ.
Eigen::Isometry3d rigidAlignment(const std::vector<Eigen::Vector3d>& source,
                                 const std::vector<Eigen::Vector3d>& target);

// The rotation about z and the translation in x and y (no scale) minimising
// sum |target_k - T source_k|^2 over the points' x and y (the closed form of the 2D problem); z is
// shifted by the mean difference. For planar trajectories: a 3D alignment of a path with little
// extent in one direction (a straight drive) can tilt it out of the plane. Needs at least two
// points; throws slamperf::Error otherwise or when the sizes differ.
Eigen::Isometry3d planarAlignment(const std::vector<Eigen::Vector3d>& source,
                                  const std::vector<Eigen::Vector3d>& target);

// How an estimate is aligned onto ground truth before its absolute error is measured.
enum class TrajectoryAlignment {
  rigid,   // rigidAlignment (Horn): any rotation and translation
  planar,  // planarAlignment: a rotation about z and a translation
};

struct AteResult {
  ErrorStats translation;  // metres
  Eigen::Isometry3d alignment = Eigen::Isometry3d::Identity();  // maps estimate onto ground truth
  size_t matched = 0;      // associated pose pairs
};
// Absolute trajectory error: associate, align the estimated positions onto the ground truth
// (rigidAlignment, or planarAlignment), then the distance of each aligned position to its
// ground-truth position. Throws slamperf::Error when fewer than 3 poses associate.
AteResult absoluteTrajectoryError(const Trajectory& gt, const Trajectory& est, double maxTimeDiff = 0.02,
                                  TrajectoryAlignment alignment = TrajectoryAlignment::rigid);

struct RpeResult {
  ErrorStats translation;  // m/s
  ErrorStats rotation;     // deg/s
  double delta = 0;        // seconds
  size_t pairs = 0;
};
// Relative pose error (drift) over a fixed delta in seconds, as TUM's evaluate_rpe.py with
// --fixed_delta: over the associated poses in time order, each pose i is paired with the first
// j whose estimated time is >= t_i + delta (less 0.1 ms for rounding; i is skipped if there is none);
// E = (gt_i^-1 gt_j)^-1 (est_i^-1 est_j), translational drift = |trans(E)| / (t_j - t_i),
// rotational drift = angle(E) in degrees / (t_j - t_i), times being the estimate's.
// Throws slamperf::Error when no pair exists or delta is not positive.
RpeResult relativePoseError(const Trajectory& gt, const Trajectory& est, double delta = 1.0,
                            double maxTimeDiff = 0.02);

// Lines as TUM's evaluate_ate.py --verbose prints them ("absolute_translational_error.rmse
// 0.012345 m", ... mean, median, std, min, max), after "compared_pose_pairs N pairs".
std::string formatAte(const AteResult& result);
// "compared_pose_pairs N pairs", "rpe_delta D s", then "translational_drift.<stat> X m/s" and
// "rotational_drift.<stat> X deg/s" for rmse, mean, median, std, min, max.
std::string formatRpe(const RpeResult& result);

}  // namespace slamperf
