// The ICP's 6x6 solve and pose update as plain code, in double: the pipeline's host loop
// (kfusion::updatePose) and backends that run a frame's whole ICP themselves (FrameTracker in
// kernels.h; the cuda backend's device ICP) all use it. It computes what Eigen's formulation
// computes (tests/kfusion_reference_solve.h: solveTwist, se3Exp):
//
// solveTwist solves with an SVD, dropping singular values below 1e-6 of the largest. Here a
// Cholesky factorisation solves it when it can prove that nothing would be dropped (then both give
// A^-1 b up to rounding): lambda_max / lambda_min <= trace(A) * trace(A^-1) <= 1e6. Otherwise (an
// ill-conditioned or singular system, rare in tracking) a Jacobi eigendecomposition gives the same
// pseudo-inverse as the SVD (for a symmetric matrix the singular values are |eigenvalues|).
// tests/test_kfusion_solve.cpp holds the two together.
#pragma once

#include <cfloat>
#include <cmath>

#include "common/types.h"
#include "kfusion/kernels.h"

#ifdef __CUDACC__
#define SLAMPERF_UNROLL _Pragma("unroll")  // keeps the small matrices in registers
#else
#define SLAMPERF_UNROLL
#endif

namespace slamperf::kfusion {

constexpr double kSolveDropBelow = 1e-6;       // solveTwist's SVD threshold, relative to the largest
constexpr double kProvenCondition = 1e6;  // the Cholesky path's proof needs this bound

SLAMPERF_HD bool choleskySolve(const double (&A)[6][6], const double (&b)[6], double (&x)[6]) {
  // Multiplying by each pivot's reciprocal instead of dividing: 6 divisions instead of 36 on the
  // chain of dependent operations a device thread runs alone (a double division is some 20).
  double L[6][6] = {}, inverse[6];
SLAMPERF_UNROLL
  for (int j = 0; j < 6; ++j) {
    double d = A[j][j];
SLAMPERF_UNROLL
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0)) return false;
    L[j][j] = sqrt(d);
    inverse[j] = 1 / L[j][j];
SLAMPERF_UNROLL
    for (int i = j + 1; i < 6; ++i) {
      double s = A[i][j];
SLAMPERF_UNROLL
      for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
      L[i][j] = s * inverse[j];
    }
  }
  double Li[6][6] = {};  // L^-1, lower triangular
SLAMPERF_UNROLL
  for (int j = 0; j < 6; ++j) {
    Li[j][j] = inverse[j];
SLAMPERF_UNROLL
    for (int i = j + 1; i < 6; ++i) {
      double s = 0;
SLAMPERF_UNROLL
      for (int k = j; k < i; ++k) s -= L[i][k] * Li[k][j];
      Li[i][j] = s * inverse[i];
    }
  }
  // trace(A^-1) = |L^-1|_F^2, since A^-1 = L^-T L^-1.
  double trace = 0, traceInverse = 0;
SLAMPERF_UNROLL
  for (int i = 0; i < 6; ++i) {
    trace += A[i][i];
SLAMPERF_UNROLL
    for (int j = 0; j <= i; ++j) traceInverse += Li[i][j] * Li[i][j];
  }
  if (!(trace * traceInverse <= kProvenCondition)) return false;
  double y[6];
SLAMPERF_UNROLL
  for (int i = 0; i < 6; ++i) {
    double s = 0;
SLAMPERF_UNROLL
    for (int k = 0; k <= i; ++k) s += Li[i][k] * b[k];
    y[i] = s;
  }
SLAMPERF_UNROLL
  for (int i = 0; i < 6; ++i) {
    double s = 0;
SLAMPERF_UNROLL
    for (int k = i; k < 6; ++k) s += Li[k][i] * y[k];
    x[i] = s;
  }
  return true;
}

// x = sum over eigenpairs (lambda_i, v_i) with |lambda_i| >= 1e-6 max |lambda| of v_i (v_i . b) / lambda_i.
SLAMPERF_HD void pseudoInverseSolve(const double (&M)[6][6], const double (&b)[6], double (&x)[6]) {
  // A working copy: its rotations index it at run time, which would otherwise keep the caller's
  // matrix out of registers on the common (Cholesky) path too.
  double A[6][6];
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) A[i][j] = M[i][j];
  double V[6][6];
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) V[i][j] = i == j ? 1 : 0;
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = 0, diagonal = 0;
    for (int i = 0; i < 6; ++i) {
      diagonal += A[i][i] * A[i][i];
      for (int j = i + 1; j < 6; ++j) off += A[i][j] * A[i][j];
    }
    if (!(off > 1e-30 * diagonal)) break;
    for (int p = 0; p < 5; ++p)
      for (int q = p + 1; q < 6; ++q) {
        if (A[p][q] == 0) continue;
        // The rotation that zeroes A[p][q] (columns, then rows, then V's columns).
        const double theta = (A[q][q] - A[p][p]) / (2 * A[p][q]);
        const double t = fabs(theta) > 1e150
                             ? 0.5 / theta
                             : (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
        const double c = 1 / sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < 6; ++k) {
          const double kp = A[k][p], kq = A[k][q];
          A[k][p] = c * kp - s * kq;
          A[k][q] = s * kp + c * kq;
        }
        for (int k = 0; k < 6; ++k) {
          const double pk = A[p][k], qk = A[q][k];
          A[p][k] = c * pk - s * qk;
          A[q][k] = s * pk + c * qk;
        }
        for (int k = 0; k < 6; ++k) {
          const double kp = V[k][p], kq = V[k][q];
          V[k][p] = c * kp - s * kq;
          V[k][q] = s * kp + c * kq;
        }
      }
  }
  double largest = 0;
  for (int i = 0; i < 6; ++i) largest = fmax(largest, fabs(A[i][i]));
  const double threshold = fmax(kSolveDropBelow * largest, DBL_MIN);
  for (int i = 0; i < 6; ++i) x[i] = 0;
  for (int i = 0; i < 6; ++i) {
    if (!(fabs(A[i][i]) >= threshold)) continue;
    double projection = 0;
    for (int k = 0; k < 6; ++k) projection += V[k][i] * b[k];
    const double coefficient = projection / A[i][i];
    for (int k = 0; k < 6; ++k) x[k] += coefficient * V[k][i];
  }
}

// pose = exp(twist) * pose, twist = (v, w) translation first, pose row-major 4x4: se3Exp's formulas.
SLAMPERF_HD void applyTwist(const double (&x)[6], double (&pose)[16]) {
  const double v[3] = {x[0], x[1], x[2]}, w[3] = {x[3], x[4], x[5]};
  const double theta = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  const double W[3][3] = {{0, -w[2], w[1]}, {w[2], 0, -w[0]}, {-w[1], w[0], 0}};
  // sin and cos once: on the device this runs in one thread, between two kernels of the ICP.
  const double s = sin(theta), c = cos(theta);
  double a, b;
  if (theta < 1e-8) {
    a = 0.5;
    b = 1.0 / 6.0;
  } else {
    a = (1 - c) / (theta * theta);
    b = (theta - s) / (theta * theta * theta);
  }
  double R[3][3];
  if (theta < 1e-12) {
    SLAMPERF_UNROLL
    for (int i = 0; i < 3; ++i)
      SLAMPERF_UNROLL
      for (int j = 0; j < 3; ++j) R[i][j] = (i == j ? 1 : 0) + W[i][j];
  } else {  // Rodrigues: R = c I + s [axis]x + (1 - c) axis axis^T
    const double axis[3] = {w[0] / theta, w[1] / theta, w[2] / theta};
    SLAMPERF_UNROLL
    for (int i = 0; i < 3; ++i)
      SLAMPERF_UNROLL
      for (int j = 0; j < 3; ++j) R[i][j] = (1 - c) * axis[i] * axis[j] + (i == j ? c : 0);
    R[0][1] -= s * axis[2];
    R[1][0] += s * axis[2];
    R[0][2] += s * axis[1];
    R[2][0] -= s * axis[1];
    R[1][2] -= s * axis[0];
    R[2][1] += s * axis[0];
  }
  double t[3];
  SLAMPERF_UNROLL
  for (int i = 0; i < 3; ++i) {
    double Vi[3];  // row i of I + a W + b W^2
    SLAMPERF_UNROLL
    for (int j = 0; j < 3; ++j) {
      double w2 = 0;
      SLAMPERF_UNROLL
      for (int k = 0; k < 3; ++k) w2 += W[i][k] * W[k][j];
      Vi[j] = (i == j ? 1 : 0) + a * W[i][j] + b * w2;
    }
    t[i] = Vi[0] * v[0] + Vi[1] * v[1] + Vi[2] * v[2];
  }
  double updated[12];
  SLAMPERF_UNROLL
  for (int i = 0; i < 3; ++i)
    SLAMPERF_UNROLL
    for (int j = 0; j < 4; ++j)
      updated[4 * i + j] =
          R[i][0] * pose[j] + R[i][1] * pose[4 + j] + R[i][2] * pose[8 + j] + (j == 3 ? t[i] : 0);
  SLAMPERF_UNROLL
  for (int i = 0; i < 12; ++i) pose[i] = updated[i];
  pose[12] = pose[13] = pose[14] = 0;
  pose[15] = 1;
}

// One ICP iteration's update from its reduction: solves the normal equations, pose = exp(twist) *
// pose. Returns |twist| (the level stops below the ICP threshold); `cholesky` says which path solved.
SLAMPERF_HD double icpUpdate(const float* reduction, double (&pose)[16], bool& cholesky) {
  double A[6][6], b[6], x[6];
  int k = 7;
  SLAMPERF_UNROLL
  for (int i = 0; i < 6; ++i) {
    b[i] = reduction[1 + i];
    SLAMPERF_UNROLL
    for (int j = i; j < 6; ++j) A[i][j] = A[j][i] = reduction[k++];
  }
  cholesky = choleskySolve(A, b, x);
  if (!cholesky) pseudoInverseSolve(A, b, x);
  applyTwist(x, pose);
  return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
}

}  // namespace slamperf::kfusion
