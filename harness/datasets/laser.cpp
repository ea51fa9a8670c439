// The "laser" kind's opener and the planar pose conversions (datasets/laser.h).
#include "datasets/laser.h"

#include <fmt/format.h>

#include <cmath>

#include "common/error.h"

namespace slamperf {

std::unique_ptr<LaserDataset> openLaserDataset(const std::string& spec) {
  const size_t colon = spec.find(':');
  const std::string scheme = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (scheme == "synthetic") return openSyntheticLaserDataset(rest);  // bare "synthetic" is the office
  const std::string valid = fmt::format("valid: carmen:<file>[,key=value...], synthetic:<{}>[,key=value...]",
                                        fmt::join(syntheticLaserWorldNames(), "|"));
  if (scheme == "carmen") {
    if (rest.empty()) throw Error(fmt::format("dataset '{}' names no file; {}", spec, valid));
    return openCarmenDataset(rest);
  }
  throw Error(fmt::format("unknown laser dataset '{}'; {}", spec, valid));
}

Eigen::Isometry3d toIsometry(const Pose2& pose) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::AngleAxisd(pose.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.translation() = Eigen::Vector3d(pose.x, pose.y, 0);
  return out;
}

Pose2 toPose2(const Eigen::Isometry3d& pose) {
  const Eigen::Matrix3d& r = pose.linear();
  return {pose.translation().x(), pose.translation().y(), std::atan2(r(1, 0), r(0, 0))};
}

}  // namespace slamperf
