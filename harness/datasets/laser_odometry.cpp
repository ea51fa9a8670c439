#include "datasets/laser_odometry.h"

#include <cmath>

#include "common/philox.h"

namespace slamperf {

double wrapAngle(double radians) {
  constexpr double kPi = 3.14159265358979323846;
  double a = std::remainder(radians, 2 * kPi);  // in [-pi, pi]
  return a <= -kPi ? a + 2 * kPi : a;
}

Pose2 compose(const Pose2& pose, const Pose2& delta) {
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  return {pose.x + c * delta.x - s * delta.y, pose.y + s * delta.x + c * delta.y, wrapAngle(pose.yaw + delta.yaw)};
}

Pose2 between(const Pose2& from, const Pose2& to) {
  const double c = std::cos(from.yaw), s = std::sin(from.yaw);
  const double dx = to.x - from.x, dy = to.y - from.y;
  return {c * dx + s * dy, -s * dx + c * dy, wrapAngle(to.yaw - from.yaw)};
}

double laserNoiseNormal(uint32_t seed, unsigned scan, unsigned component, unsigned stream) {
  using namespace random;
  const PhiloxKey key = philox_key(seed, kLaserDatasetKeyHigh);
  const unsigned c = 3 * component;
  return philox_normal12(philox4x32(philox_words(scan, c, 0, stream), key),
                         philox4x32(philox_words(scan, c + 1, 0, stream), key),
                         philox4x32(philox_words(scan, c + 2, 0, stream), key));
}

Pose2 noisyIncrement(const Pose2& increment, double fraction, uint32_t seed, unsigned scan) {
  const double d = std::hypot(increment.x, increment.y);
  const double sigmaXY = fraction * d, sigmaYaw = fraction * (std::fabs(increment.yaw) + d);
  return {increment.x + sigmaXY * laserNoiseNormal(seed, scan, 0, kLaserStreamOdometry),
          increment.y + sigmaXY * laserNoiseNormal(seed, scan, 1, kLaserStreamOdometry),
          increment.yaw + sigmaYaw * laserNoiseNormal(seed, scan, 2, kLaserStreamOdometry)};
}

Pose2 DriftingOdometry::next(const Pose2& reference) {
  if (scan_ == 0 || fraction_ == 0) {
    odometry_ = reference;
  } else {
    odometry_ = compose(odometry_, noisyIncrement(between(previousReference_, reference), fraction_, seed_, scan_));
  }
  previousReference_ = reference;
  ++scan_;
  return odometry_;
}

}  // namespace slamperf
