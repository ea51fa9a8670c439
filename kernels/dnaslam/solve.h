// DNA-SLAM's steps between kernels, in double: the covariance Sigma from the scale kernel's sums
// and the whitening M (Sigma^-1 = M M^T) the next kernels take, the scale estimate's steps, and the
// 6x6 solve of the normal equations with the SE(3) update. The solve and the exponential are
// KinectFusion's (kfusion/solve.h: Cholesky when the system is provably well conditioned, else an
// eigendecomposition's pseudo-inverse; pose = exp(twist) * pose with the twist translation first),
// which is exactly the update math.h's Jacobians are taken for.
//
// Plain code on plain arrays, host and device (SLAMPERF_HD): the pipeline's host loop and backends
// that run a frame's whole tracking themselves (Tracker in kernels.h; the cuda backend's device
// tracker) all use it. Only +, -, *, /, sqrt, fmin and fmax before the solve, so an uncontracted
// device build (-fmad=false) gives the host's bits; applyTwist's sin and cos may differ by an ulp.
#pragma once

#include <cmath>

#include "common/types.h"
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

// Sigma = sums / valid pixels (sums: a ScaleSums' 4 values), floored as above; the identity when no
// pixel is valid.
SLAMPERF_HD Covariance covarianceOf(const double* sums) {
  if (!(sums[3] > 0)) return {1, 0, 1};
  Covariance c{sums[0] / sums[3], sums[1] / sums[3], sums[2] / sums[3]};
  c.ii = fmax(c.ii, kMinVariance);
  c.zz = fmax(c.zz, kMinVariance);
  const double limit = kMaxCorrelation * sqrt(c.ii * c.zz);
  c.iz = fmin(fmax(c.iz, -limit), limit);
  return c;
}
inline Covariance covarianceOf(const ScaleSums& sums) { return covarianceOf(sums.data()); }

// The largest change between two covariances, relative to the scale of each entry
// (sqrt(Sigma_aa Sigma_bb)): the scale estimate's stopping test.
SLAMPERF_HD double relativeChange(const Covariance& a, const Covariance& b) {
  const double ii = fabs(a.ii - b.ii) / b.ii, zz = fabs(a.zz - b.zz) / b.zz;
  const double iz = fabs(a.iz - b.iz) / sqrt(b.ii * b.zz);
  return fmax(fmax(ii, zz), iz);
}

// M with Sigma^-1 = M M^T: m11 = sqrt(Sigma_zz / det), m21 = -Sigma_iz / (det m11),
// m22 = 1 / sqrt(Sigma_zz) (then m21^2 + m22^2 = Sigma_ii / det, Sigma^-1's last entry).
SLAMPERF_HD DnaWhitening whiteningOf(const Covariance& c, float nu) {
  const double det = c.ii * c.zz - c.iz * c.iz;
  const double m11 = sqrt(c.zz / det);
  return {float(m11), float(-c.iz / (det * m11)), float(1 / sqrt(c.zz)), nu};
}

// The whitening the sample covariance's scale reduction weighs by: w = 1 for every valid pixel.
SLAMPERF_HD DnaWhitening sampleWhitening() { return whiteningOf({1, 0, 1}, 0.0f); }

// A level's scale estimate between its reductions (TrackRules in kernels.h): Sigma, the whitening
// the next re-weighted scale reduction takes, the one weights and normal equations take, and
// whether this iteration's estimate has stopped.
struct ScaleEstimate {
  Covariance sigma;
  DnaWhitening next;
  DnaWhitening result;
  int done;
};

// From the sample covariance's sums (the scale reduction under sampleWhitening()). Without robust
// weights (nu <= 0) that is the estimate.
SLAMPERF_HD void startScale(ScaleEstimate& e, const double* sums, float nu) {
  e.sigma = covarianceOf(sums);
  e.result = e.next = whiteningOf(e.sigma, nu);
  e.done = nu > 0 ? 0 : 1;
}

// One re-weighted step from the sums of the scale reduction under e.next: done once Sigma changes
// by less than `tolerance`, relatively.
SLAMPERF_HD void scaleStep(ScaleEstimate& e, const double* sums, float nu, float tolerance) {
  const Covariance next = covarianceOf(sums);
  const double change = relativeChange(next, e.sigma);
  e.sigma = next;
  e.result = e.next = whiteningOf(e.sigma, nu);
  if (!(change >= tolerance)) e.done = 1;
}

// The warp of a pose (reference -> current camera, row-major 4x4), in float.
SLAMPERF_HD DnaWarp warpOf(const double (&pose)[16]) {
  DnaWarp w;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) w.r[3 * r + c] = float(pose[4 * r + c]);
    w.t[r] = float(pose[4 * r + 3]);
  }
  return w;
}

// Solves the normal equations (sums: DNA_NORMAL_TERMS values) for the update delta and applies it:
// pose = exp(delta) * pose (reference -> current camera, row-major 4x4). Returns |delta|;
// `cholesky` says which path solved.
SLAMPERF_HD double solveAndUpdate(const double* sums, double (&pose)[16], bool& cholesky) {
  double A[6][6], b[6], x[6];
  int k = 0;
  for (int i = 0; i < 6; ++i) {
    b[i] = -sums[DNA_NORMAL_RHS + i];
    for (int j = i; j < 6; ++j) A[i][j] = A[j][i] = sums[k++];
  }
  cholesky = kfusion::choleskySolve(A, b, x);
  if (!cholesky) kfusion::pseudoInverseSolve(A, b, x);
  kfusion::applyTwist(x, pose);
  return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
}
inline double solveAndUpdate(const NormalEquations& sums, double (&pose)[16], bool* cholesky = nullptr) {
  bool byCholesky = false;
  const double step = solveAndUpdate(sums.data(), pose, byCholesky);
  if (cholesky) *cholesky = byCholesky;
  return step;
}

}  // namespace slamperf::dnaslam
