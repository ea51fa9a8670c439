#include "metrics.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "common/error.h"

namespace slamperf {
namespace {

// Timestamps are Unix times (~1e9 s, one ulp 2.4e-7 s), and clocks made by adding 1/rate per frame
// drift further, so "t_j >= t_i + delta" would miss a pose exactly delta later by rounding. A
// margin of 0.1 ms absorbs that while staying far below any frame spacing (10 ms at 100 Hz).
constexpr double kTimeTolerance = 1e-4;

void appendStats(std::string& out, const char* prefix, const ErrorStats& stats, const char* unit) {
  const std::pair<const char*, double> rows[] = {{"rmse", stats.rmse}, {"mean", stats.mean},
                                                 {"median", stats.median}, {"std", stats.std},
                                                 {"min", stats.min},   {"max", stats.max}};
  for (const auto& [name, value] : rows) out += fmt::format("{}.{} {:.6f} {}\n", prefix, name, value, unit);
}

}  // namespace

ErrorStats computeErrorStats(std::vector<double> values) {
  if (values.empty()) throw Error("error statistics of an empty list");
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  double sum = 0, sumSquares = 0;
  for (double v : values) {
    sum += v;
    sumSquares += v * v;
  }
  ErrorStats stats;
  stats.count = n;
  stats.mean = sum / n;
  stats.rmse = std::sqrt(sumSquares / n);
  stats.median = n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  // Two-pass variance: sumSquares/n - mean^2 cancels badly when the spread is small.
  double squaredDeviations = 0;
  for (double v : values) squaredDeviations += (v - stats.mean) * (v - stats.mean);
  stats.std = std::sqrt(squaredDeviations / n);
  stats.min = values.front();
  stats.max = values.back();
  return stats;
}

std::vector<std::pair<size_t, size_t>> associate(const Trajectory& gt, const Trajectory& est,
                                                 double maxTimeDiff) {
  if (!(maxTimeDiff >= 0) || !std::isfinite(maxTimeDiff)) {
    throw Error(fmt::format("association: the maximum time difference must be >= 0 s, got {}", maxTimeDiff));
  }
  std::vector<size_t> gtByTime(gt.size());
  for (size_t i = 0; i < gt.size(); ++i) gtByTime[i] = i;
  std::stable_sort(gtByTime.begin(), gtByTime.end(),
                   [&](size_t a, size_t b) { return gt[a].time < gt[b].time; });

  // Every (gt, est) pair within maxTimeDiff, found through the sorted gt times so that long
  // ground truth (100 Hz motion capture) against long runs stays near-linear.
  struct Candidate {
    double diff;
    size_t gtIndex, estIndex;
  };
  std::vector<Candidate> candidates;
  for (size_t e = 0; e < est.size(); ++e) {
    const double t = est[e].time;
    auto first = std::lower_bound(gtByTime.begin(), gtByTime.end(), t - maxTimeDiff - kTimeTolerance,
                                  [&](size_t g, double value) { return gt[g].time < value; });
    for (auto it = first; it != gtByTime.end() && gt[*it].time <= t + maxTimeDiff + kTimeTolerance; ++it) {
      const double diff = std::abs(gt[*it].time - t);
      if (diff <= maxTimeDiff) candidates.push_back({diff, *it, e});
    }
  }
  // Smallest difference first; ties broken by gt time then est time, as associate.py's tuple sort.
  std::sort(candidates.begin(), candidates.end(), [&](const Candidate& a, const Candidate& b) {
    return std::make_tuple(a.diff, gt[a.gtIndex].time, est[a.estIndex].time, a.gtIndex, a.estIndex) <
           std::make_tuple(b.diff, gt[b.gtIndex].time, est[b.estIndex].time, b.gtIndex, b.estIndex);
  });
  std::vector<bool> gtUsed(gt.size(), false), estUsed(est.size(), false);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const Candidate& c : candidates) {
    if (gtUsed[c.gtIndex] || estUsed[c.estIndex]) continue;
    gtUsed[c.gtIndex] = estUsed[c.estIndex] = true;
    matches.emplace_back(c.gtIndex, c.estIndex);
  }
  std::sort(matches.begin(), matches.end(), [&](const auto& a, const auto& b) {
    return std::make_pair(est[a.second].time, a.second) < std::make_pair(est[b.second].time, b.second);
  });
  return matches;
}

namespace {

// The first `rows` coordinates of the point pairs as the columns of two matrices, after checking
// that the lists pair up and hold at least `least` pairs ("<what> alignment: ...").
void pairedColumns(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target, int rows,
                   size_t least, const char* what, Eigen::MatrixXd& s, Eigen::MatrixXd& t) {
  if (source.size() != target.size())
    throw Error(fmt::format("{} alignment: {} source points but {} target points", what, source.size(), target.size()));
  if (source.size() < least)
    throw Error(fmt::format("{} alignment needs at least {} point pairs, got {}", what, least, source.size()));
  s.resize(rows, Eigen::Index(source.size()));
  t.resize(rows, Eigen::Index(source.size()));
  for (size_t k = 0; k < source.size(); ++k) {
    s.col(Eigen::Index(k)) = source[k].head(rows);
    t.col(Eigen::Index(k)) = target[k].head(rows);
  }
}

}  // namespace

// Eigen's umeyama (Umeyama 1991: the SVD of the centred points' cross-covariance, with the sign of
// the smallest singular value's axis flipped where U V^T would be a reflection), without scale.
Eigen::Isometry3d rigidAlignment(const std::vector<Eigen::Vector3d>& source,
                                 const std::vector<Eigen::Vector3d>& target) {
  Eigen::MatrixXd s, t;
  pairedColumns(source, target, 3, 3, "rigid", s, t);
  Eigen::Isometry3d alignment;
  alignment.matrix() = Eigen::umeyama(s, t, false);
  return alignment;
}

// The same problem in x and y (umeyama over the points' first two coordinates); z moves by the
// mean difference.
Eigen::Isometry3d planarAlignment(const std::vector<Eigen::Vector3d>& source,
                                  const std::vector<Eigen::Vector3d>& target) {
  Eigen::MatrixXd s, t;
  pairedColumns(source, target, 2, 2, "planar", s, t);
  const Eigen::Matrix3d plane = Eigen::umeyama(s, t, false);
  double dz = 0;
  for (size_t k = 0; k < source.size(); ++k) dz += target[k].z() - source[k].z();
  Eigen::Isometry3d alignment = Eigen::Isometry3d::Identity();
  alignment.linear().topLeftCorner<2, 2>() = plane.topLeftCorner<2, 2>();
  alignment.translation() << plane(0, 2), plane(1, 2), dz / double(source.size());
  return alignment;
}

AteResult absoluteTrajectoryError(const Trajectory& gt, const Trajectory& est, double maxTimeDiff,
                                  TrajectoryAlignment alignment) {
  const auto matches = associate(gt, est, maxTimeDiff);
  if (matches.size() < 3) {
    throw Error(fmt::format(
        "absolute trajectory error: only {} of {} estimated poses have a ground-truth pose within {} s "
        "(at least 3 are needed); do the timestamps use the same clock?",
        matches.size(), est.size(), maxTimeDiff));
  }
  std::vector<Eigen::Vector3d> estPositions, gtPositions;
  estPositions.reserve(matches.size());
  gtPositions.reserve(matches.size());
  for (const auto& [g, e] : matches) {
    gtPositions.push_back(gt[g].pose.translation());
    estPositions.push_back(est[e].pose.translation());
  }
  AteResult result;
  result.alignment = alignment == TrajectoryAlignment::planar ? planarAlignment(estPositions, gtPositions)
                                                              : rigidAlignment(estPositions, gtPositions);
  std::vector<double> errors(matches.size());
  for (size_t k = 0; k < matches.size(); ++k) {
    errors[k] = (result.alignment * estPositions[k] - gtPositions[k]).norm();
  }
  result.translation = computeErrorStats(std::move(errors));
  result.matched = matches.size();
  return result;
}

RpeResult relativePoseError(const Trajectory& gt, const Trajectory& est, double delta, double maxTimeDiff) {
  if (!(delta > 0) || !std::isfinite(delta)) {
    throw Error(
        fmt::format("relative pose error: delta must be a positive number of seconds, got {}", delta));
  }
  const auto matches = associate(gt, est, maxTimeDiff);
  std::vector<double> times(matches.size());
  for (size_t k = 0; k < matches.size(); ++k) times[k] = est[matches[k].second].time;

  std::vector<double> translationRates, rotationRates;
  for (size_t i = 0; i < matches.size(); ++i) {
    auto j = std::lower_bound(times.begin() + i + 1, times.end(), times[i] + delta - kTimeTolerance);
    if (j == times.end()) continue;
    const double dt = *j - times[i];
    if (!(dt > 0)) continue;  // duplicate timestamps: no motion over time to speak of
    const auto& [gi, ei] = matches[i];
    const auto& [gj, ej] = matches[j - times.begin()];
    const Eigen::Isometry3d gtMotion = gt[gi].pose.inverse() * gt[gj].pose;
    const Eigen::Isometry3d estMotion = est[ei].pose.inverse() * est[ej].pose;
    const Eigen::Isometry3d error = gtMotion.inverse() * estMotion;
    // Through the quaternion, which stays accurate for small angles (acos of the trace does not).
    const double angle = Eigen::AngleAxisd(Eigen::Matrix3d(error.linear())).angle();
    translationRates.push_back(error.translation().norm() / dt);
    rotationRates.push_back(angle * 180.0 / EIGEN_PI / dt);
  }
  if (translationRates.empty()) {
    const double span = times.empty() ? 0 : times.back() - times.front();
    throw Error(fmt::format(
        "relative pose error: no pose pair {} s apart ({} of {} estimated poses associated with ground "
        "truth within {} s, spanning {:.3f} s)",
        delta, matches.size(), est.size(), maxTimeDiff, span));
  }
  RpeResult result;
  result.pairs = translationRates.size();
  result.delta = delta;
  result.translation = computeErrorStats(std::move(translationRates));
  result.rotation = computeErrorStats(std::move(rotationRates));
  return result;
}

std::string formatAte(const AteResult& result) {
  std::string out = fmt::format("compared_pose_pairs {} pairs\n", result.matched);
  appendStats(out, "absolute_translational_error", result.translation, "m");
  return out;
}

std::string formatRpe(const RpeResult& result) {
  std::string out = fmt::format("compared_pose_pairs {} pairs\n", result.pairs);
  out += fmt::format("rpe_delta {:.6f} s\n", result.delta);
  appendStats(out, "translational_drift", result.translation, "m/s");
  appendStats(out, "rotational_drift", result.rotation, "deg/s");
  return out;
}

}  // namespace slamperf
