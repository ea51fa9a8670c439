// The ICP's solve as Eigen formulates it: the reference that kfusion/solve.h (the solve every
// backend and the pipeline use) is tested against. solveTwist solves the 6x6 normal equations of a
// reduction by SVD, dropping singular values below 1e-6 of the largest (as SLAMBench's TooN
// backsub), and returns the twist (v, w), translation first; se3Exp is exp of a twist in SE(3).
#pragma once

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>

#include "kfusion/kernels.h"

namespace slamperf::kfusion {

inline Eigen::Matrix<double, 6, 1> solveTwist(const Reduction& r) {
  Eigen::Matrix<double, 6, 6> A;
  Eigen::Matrix<double, 6, 1> b;
  int k = 7;
  for (int i = 0; i < 6; ++i) {
    b(i) = r[1 + i];
    for (int j = i; j < 6; ++j) A(i, j) = A(j, i) = r[k++];
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  svd.setThreshold(1e-6);
  return svd.solve(b);
}

inline Eigen::Isometry3d se3Exp(const Eigen::Matrix<double, 6, 1>& twist) {
  const Eigen::Vector3d v = twist.head<3>(), w = twist.tail<3>();
  const double theta = w.norm();
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  // Series coefficients of the left Jacobian; Taylor forms for tiny angles avoid 0/0.
  double a, b;
  if (theta < 1e-8) {
    a = 0.5;
    b = 1.0 / 6.0;
  } else {
    a = (1 - std::cos(theta)) / (theta * theta);
    b = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = theta < 1e-12 ? Eigen::Matrix3d::Identity() + W
                             : Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
  T.translation() = (Eigen::Matrix3d::Identity() + a * W + b * W * W) * v;
  return T;
}

}  // namespace slamperf::kfusion
