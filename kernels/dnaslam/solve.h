// DNA-SLAM's host-side steps between kernels, in double: the covariance Sigma from the scale
// kernel's sums and the whitening M (Sigma^-1 = M M^T) the next kernels take, and the 6x6 solve of
// the normal equations with the SE(3) update. The solve and the exponential are KinectFusion's
// (kfusion/solve.h: Cholesky when the system is provably well conditioned, else an
// eigendecomposition's pseudo-inverse; pose = exp(twist) * pose with the twist translation first),
// which is exactly the update math.h's Jacobians are taken for.
#pragma once

#include <cmath>

#include "dnaslam/kernels.h"
#include "kfusion/solve.h"

namespace slamperf::dnaslam {

// A symmetric 2x2 covariance of (r_I, r~_Z).
struct Covariance {
  double ii = 0, iz = 0, zz = 0;
};

// Below these a variance is rounding (1e-6 of an intensity step or a depth unit): a noise-free
// image can give exact zeros, whose inverse would be infinite.
constexpr double kMinVariance = 1e-12;
// |correlation| at most this, so that Sigma stays invertible.
constexpr double kMaxCorrelation = 0.999;

// Sigma = sums / valid pixels, floored as above; the identity when no pixel is valid.
inline Covariance covarianceOf(const ScaleSums& sums) {
  if (!(sums[3] > 0)) return {1, 0, 1};
  Covariance c{sums[0] / sums[3], sums[1] / sums[3], sums[2] / sums[3]};
  c.ii = std::fmax(c.ii, kMinVariance);
  c.zz = std::fmax(c.zz, kMinVariance);
  const double limit = kMaxCorrelation * std::sqrt(c.ii * c.zz);
  c.iz = std::fmin(std::fmax(c.iz, -limit), limit);
  return c;
}

// The largest change between two covariances, relative to the scale of each entry
// (sqrt(Sigma_aa Sigma_bb)): the scale estimate's stopping test.
inline double relativeChange(const Covariance& a, const Covariance& b) {
  const double ii = std::fabs(a.ii - b.ii) / b.ii, zz = std::fabs(a.zz - b.zz) / b.zz;
  const double iz = std::fabs(a.iz - b.iz) / std::sqrt(b.ii * b.zz);
  return std::fmax(std::fmax(ii, zz), iz);
}

// M with Sigma^-1 = M M^T: m11 = sqrt(Sigma_zz / det), m21 = -Sigma_iz / (det m11),
// m22 = 1 / sqrt(Sigma_zz) (then m21^2 + m22^2 = Sigma_ii / det, Sigma^-1's last entry).
inline DnaWhitening whiteningOf(const Covariance& c, float nu) {
  const double det = c.ii * c.zz - c.iz * c.iz;
  const double m11 = std::sqrt(c.zz / det);
  return {float(m11), float(-c.iz / (det * m11)), float(1 / std::sqrt(c.zz)), nu};
}

// Solves the normal equations for the update delta and applies it: pose = exp(delta) * pose
// (reference -> current camera, row-major 4x4). Returns |delta|; `cholesky` says which path solved.
inline double solveAndUpdate(const NormalEquations& sums, double (&pose)[16], bool* cholesky = nullptr) {
  double A[6][6], b[6], x[6];
  int k = 0;
  for (int i = 0; i < 6; ++i) {
    b[i] = -sums[DNA_NORMAL_RHS + i];
    for (int j = i; j < 6; ++j) A[i][j] = A[j][i] = sums[k++];
  }
  const bool byCholesky = kfusion::choleskySolve(A, b, x);
  if (!byCholesky) kfusion::pseudoInverseSolve(A, b, x);
  if (cholesky) *cholesky = byCholesky;
  kfusion::applyTwist(x, pose);
  return std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
}

}  // namespace slamperf::dnaslam
