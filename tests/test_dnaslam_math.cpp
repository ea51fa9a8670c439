// DNA-SLAM's per-pixel math (kernels/dnaslam/math.h) and host-side steps (dnaslam/solve.h):
// the residual's analytic 2x6 Jacobian against central finite differences of the residual itself
// over random poses and pixels; the normal equations' per-pixel terms against the textbook
// J^T W J with W = w S Sigma^-1 S, written out with Eigen; the whitening; the solve's sign and
// update convention; the Student-t scale estimate on samples of known covariance.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "dnaslam/math.h"
#include "dnaslam/pipeline.h"
#include "dnaslam/solve.h"
#include "testing/dnaslam_inputs.h"
#include "testing/fixtures.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the generators are the tests' vocabulary

// exp(delta) * t with delta = (v, w), as the solve applies it.
Eigen::Isometry3d exponentialTimes(const Eigen::Matrix<double, 6, 1>& delta, const Eigen::Isometry3d& t) {
  double pose[16];
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) pose[4 * r + c] = t.matrix()(r, c);
  double x[6];
  for (int i = 0; i < 6; ++i) x[i] = delta[i];
  kfusion::applyTwist(x, pose);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out.matrix()(r, c) = pose[4 * r + c];
  return out;
}

// Current images linear in the pixel coordinates: bilinear interpolation and the gradients
// kernel's differences are then exact, so the residual's derivative is exactly what the Jacobian
// claims (the chain through the projection, the warp and the depth term) and finite differences
// can check it.
struct LinearScene {
  uint2 size{96, 72};
  DnaCamera camera = cameraFor(size);
  RandomFrame reference, current;
};

LinearScene linearScene(Rng& rng) {
  LinearScene s;
  s.reference = randomFrame(rng, s.size);
  for (float& z : s.reference.depth) z = float(uniform(rng, 0.8, 2.0));  // every pixel has depth
  RandomFrame& c = s.current;
  c.size = s.size;
  c.intensity.resize(s.reference.count());
  c.depth.resize(s.reference.count());
  const double i0 = uniform(rng, 0.3, 0.6), ix = uniform(rng, -0.01, 0.01), iy = uniform(rng, -0.01, 0.01);
  const double z0 = uniform(rng, 1.2, 1.6), zx = uniform(rng, -0.004, 0.004), zy = uniform(rng, -0.004, 0.004);
  for (unsigned y = 0; y < s.size.y; ++y)
    for (unsigned x = 0; x < s.size.x; ++x) {
      const size_t i = x + size_t(s.size.x) * y;
      c.intensity[i] = float(i0 + ix * x + iy * y);
      c.depth[i] = float(z0 + zx * (x - s.size.x / 2.0) + zy * (y - s.size.y / 2.0));
    }
  c.computeGradients();
  return s;
}

float4 residualAt(const LinearScene& s, int x, int y, const Eigen::Isometry3d& t, DnaUncertainty u, DnaJacobian& J) {
  const RandomFrame &r = s.reference, &c = s.current;
  float entries[DNA_JACOBIAN_PLANES];
  const float4 residual =
      dna_residualPixel(r.intensity.data(), r.depth.data(), r.gradient.data(), c.intensity.data(), c.depth.data(),
                        c.gradient.data(), int(s.size.x), int(s.size.y), x, y, s.camera, toWarp(t), u, entries, 1);
  J = dna_loadJacobian(entries, 1);
  return residual;
}

TEST(DnaSlamMath, JacobianMatchesFiniteDifferencesOnRandomPosesAndPixels) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  const DnaUncertainty u{0.0005f, 0.001f, 0.0f, 1.0f, 0};
  int checked = 0;
  for (int scene = 0; scene < 10; ++scene) {
    const LinearScene s = linearScene(rng);
    for (int trial = 0; trial < 40; ++trial) {
      const Eigen::Isometry3d t = smallMotion(rng, 0.1, 0.05);
      const int x = int(uniform(rng, 0, s.size.x - 1)), y = int(uniform(rng, 0, s.size.y - 1));
      DnaJacobian J;
      const float4 r = residualAt(s, x, y, t, u, J);
      // A pixel whose warp lands within a finite-difference step of the image border is skipped.
      DnaJacobian unused;
      bool validAround = r.w > 0;
      const double h = 1e-3;
      double numeric[2][6];
      for (int k = 0; k < 6 && validAround; ++k) {
        Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
        delta[k] = h;
        const float4 plus = residualAt(s, x, y, exponentialTimes(delta, t), u, unused);
        const float4 minus = residualAt(s, x, y, exponentialTimes(-delta, t), u, unused);
        validAround = plus.w > 0 && minus.w > 0;
        numeric[0][k] = (double(plus.x) - minus.x) / (2 * h);
        numeric[1][k] = (double(plus.y) - minus.y) / (2 * h);
      }
      if (!validAround) continue;
      ++checked;
      for (int k = 0; k < 6; ++k) {
        // Float rounding of residuals near 1 over a 2e-3 step leaves about 1e-4.
        EXPECT_NEAR(J.i[k], numeric[0][k], 2e-3 * std::fmax(1.0, std::fabs(numeric[0][k])))
            << "photometric, column " << k << " at (" << x << ", " << y << ")";
        EXPECT_NEAR(J.z[k], numeric[1][k], 2e-3 * std::fmax(1.0, std::fabs(numeric[1][k])))
            << "geometric, column " << k << " at (" << x << ", " << y << ")";
      }
    }
  }
  EXPECT_GT(checked, 300) << "too few random pixels warped inside the image";
  reportSeedOnFailure(seed);
}

TEST(DnaSlamMath, ResidualOfIdentityWarpIsTheImageDifference) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  const LinearScene s = linearScene(rng);
  const DnaUncertainty u{0.0005f, 0.001f, 0.002f, 1.0f, 1};
  for (int y = 1; y < int(s.size.y) - 1; y += 7)
    for (int x = 1; x < int(s.size.x) - 1; x += 5) {
      DnaJacobian J;
      const float4 r = residualAt(s, x, y, Eigen::Isometry3d::Identity(), u, J);
      const size_t i = x + size_t(s.size.x) * y;
      ASSERT_EQ(r.w, 1.0f);
      EXPECT_NEAR(r.x, s.current.intensity[i] - s.reference.intensity[i], 1e-6);
      EXPECT_NEAR(r.y, s.current.depth[i] - s.reference.depth[i], 1e-5);
      // s = 1 / sigma with sigma^2 = sd(z1)^2 + sd(z2)^2 + edge^2 (B1^2 + B2^2), edge 1.
      const double b1 = s.reference.depthBreakAt(i), b2 = s.current.depthBreakAt(i);
      auto sd = [&](double z) { return 0.0005 + 0.001 * z + 0.002 * z * z; };
      const double variance = sd(s.reference.depth[i]) * sd(s.reference.depth[i]) +
                              sd(s.current.depth[i]) * sd(s.current.depth[i]) + b1 * b1 + b2 * b2;
      EXPECT_NEAR(r.z, 1 / std::sqrt(variance), 1e-4 / std::sqrt(variance));
    }
  reportSeedOnFailure(seed);
}

// The depth break: 0 on planes however slanted (depth linear in the pixel), the jump next to a depth
// edge, the departure of a flying pixel; 0 without depth; one-sided pixels count nothing along
// that axis.
TEST(DnaSlamMath, DepthBreakFlagsEdgesAndFlyingPixelsNotSlantedPlanes) {
  EXPECT_NEAR(dna_depthBreak(2.0f, 1.9f, 2.1f, 1.7f, 2.3f, 1, 1, 1, 1), 0.0f, 1e-6);  // steep plane
  EXPECT_NEAR(dna_depthBreak(1.0f, 1.0f, 2.0f, 1.0f, 1.0f, 1, 1, 1, 1), 1.0f, 1e-6);  // edge on the right
  EXPECT_NEAR(dna_depthBreak(1.5f, 1.0f, 2.0f, 1.5f, 1.5f, 1, 1, 1, 1), 0.0f, 1e-6);  // ... but a ramp is a plane
  EXPECT_NEAR(dna_depthBreak(1.6f, 2.0f, 2.0f, 2.0f, 2.0f, 1, 1, 1, 1), 1.6f, 1e-6);  // a flying pixel
  EXPECT_EQ(dna_depthBreak(0.0f, 2.0f, 2.0f, 2.0f, 2.0f, 1, 1, 1, 1), 0.0f);           // no depth
  EXPECT_NEAR(dna_depthBreak(1.0f, 0.0f, 2.0f, 1.0f, 1.5f, 1, 1, 1, 1), 0.5f, 1e-6);  // x has a hole: y only
  EXPECT_NEAR(dna_depthBreak(1.0f, 1.0f, 2.0f, 1.0f, 1.0f, 0, 1, 1, 1), 0.0f, 1e-6);  // at the image border
}

TEST(DnaSlamMath, InvalidPixelsGiveZeros) {
  Rng rng(7);
  LinearScene s = linearScene(rng);
  const DnaUncertainty u{0.0005f, 0.001f, 0.0f, 1.0f, 1};
  DnaJacobian J;
  auto isZero = [](const float4& r, const DnaJacobian& j) {
    for (int k = 0; k < 6; ++k)
      if (j.i[k] != 0 || j.z[k] != 0) return false;
    return r.x == 0 && r.y == 0 && r.z == 0 && r.w == 0;
  };
  s.reference.depth[10 + s.size.x * 10] = 0;  // no reference depth
  EXPECT_TRUE(isZero(residualAt(s, 10, 10, Eigen::Isometry3d::Identity(), u, J), J));
  s.current.depth[21 + s.size.x * 20] = 0;  // a bilinear sample without depth
  EXPECT_TRUE(isZero(residualAt(s, 20, 20, Eigen::Isometry3d::Identity(), u, J), J));
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(5, 0, 0);  // projects outside the image
  EXPECT_TRUE(isZero(residualAt(s, 30, 30, far, u, J), J));
  Eigen::Isometry3d behind = Eigen::Isometry3d::Identity();
  behind.translation() = Eigen::Vector3d(0, 0, -3);  // behind the current camera
  EXPECT_TRUE(isZero(residualAt(s, 30, 30, behind, u, J), J));
}

TEST(DnaSlamMath, WhiteningFactorsTheInverseCovariance) {
  Rng rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const double sii = std::exp(uniform(rng, -12, 0)), szz = std::exp(uniform(rng, -12, 0));
    const Covariance c{sii, uniform(rng, -0.9, 0.9) * std::sqrt(sii * szz), szz};
    const DnaWhitening m = whiteningOf(c, 5);
    Eigen::Matrix2d M;
    M << m.m11, 0, m.m21, m.m22;
    Eigen::Matrix2d sigma;
    sigma << c.ii, c.iz, c.iz, c.zz;
    const Eigen::Matrix2d product = sigma * (M * M.transpose());
    EXPECT_TRUE(product.isApprox(Eigen::Matrix2d::Identity(), 1e-5)) << product;
    EXPECT_EQ(m.nu, 5.0f);
  }
}

// Each pixel's terms against J~^T W J~ etc. with W = w Sigma^-1, J~ = S J, r~ = S r, S = diag(1, s).
TEST(DnaSlamMath, NormalTermsAreTheWeightedNormalEquations) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  for (int trial = 0; trial < 200; ++trial) {
    DnaJacobian J;
    for (int k = 0; k < 6; ++k) J.i[k] = float(uniform(rng, -2, 2)), J.z[k] = float(uniform(rng, -2, 2));
    const float4 r = make_float4(float(uniform(rng, -0.2, 0.2)), float(uniform(rng, -0.05, 0.05)),
                                 float(uniform(rng, 1, 1000)), 1.0f);
    const double sii = uniform(rng, 1e-4, 1e-2), szz = uniform(rng, 0.1, 3);
    const Covariance c{sii, uniform(rng, -0.5, 0.5) * std::sqrt(sii * szz), szz};
    const DnaWhitening m = whiteningOf(c, 5);
    const float w = dna_weightPixel(r, m);

    Eigen::Matrix<double, 2, 6> Js;
    for (int k = 0; k < 6; ++k) Js(0, k) = J.i[k], Js(1, k) = double(r.z) * J.z[k];
    const Eigen::Vector2d rs(r.x, double(r.z) * r.y);
    Eigen::Matrix2d sigma;
    sigma << c.ii, c.iz, c.iz, c.zz;
    const Eigen::Matrix2d W = w * sigma.inverse();
    const Eigen::Matrix<double, 6, 6> A = Js.transpose() * W * Js;
    const Eigen::Matrix<double, 6, 1> b = Js.transpose() * W * rs;
    const double squaredNorm = rs.dot(sigma.inverse() * rs);
    EXPECT_NEAR(w, (5 + 2) / (5 + squaredNorm), 1e-5 * w);

    float terms[DNA_NORMAL_TERMS];
    dna_normalTerms(r, J, w, m, terms, 1);
    const double scaleA = A.cwiseAbs().maxCoeff(), scaleB = b.cwiseAbs().maxCoeff();
    int k = 0;
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j, ++k) EXPECT_NEAR(terms[k], A(i, j), 1e-5 * scaleA) << "A(" << i << ", " << j << ")";
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(terms[DNA_NORMAL_RHS + i], b[i], 1e-5 * scaleB) << "b(" << i << ")";
    EXPECT_NEAR(terms[DNA_NORMAL_ERROR], w * squaredNorm, 1e-5 * w * squaredNorm);
    EXPECT_EQ(terms[DNA_NORMAL_VALID], 1.0f);
    EXPECT_FLOAT_EQ(terms[DNA_NORMAL_PHOTOMETRIC], r.x * r.x);

    // An invalid pixel (all zeros, weight 0) adds nothing.
    dna_normalTerms(make_float4(0, 0, 0, 0), DnaJacobian{}, 0.0f, m, terms, 1);
    for (int n = 0; n < DNA_NORMAL_TERMS; ++n) ASSERT_EQ(terms[n], 0.0f) << n;
  }
  reportSeedOnFailure(seed);
}

// A linear problem r = r0 + J delta with r0 = -J delta*: one solve from the identity must land on
// exp(delta*), which pins the sign of the right-hand side and the update's side and order.
TEST(DnaSlamMath, SolveUndoesAKnownTwist) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix<double, 6, 1> truth;
    for (int k = 0; k < 6; ++k) truth[k] = uniform(rng, -0.05, 0.05);
    const DnaWhitening m = whiteningOf({1e-3, 0, 1e-2}, 0);
    NormalEquations sums{};
    for (int pixel = 0; pixel < 500; ++pixel) {
      DnaJacobian J;
      for (int k = 0; k < 6; ++k) J.i[k] = float(uniform(rng, -1, 1)), J.z[k] = float(uniform(rng, -1, 1));
      double ri = 0, rz = 0;
      for (int k = 0; k < 6; ++k) ri -= J.i[k] * truth[k], rz -= J.z[k] * truth[k];
      float terms[DNA_NORMAL_TERMS];
      dna_normalTerms(make_float4(float(ri), float(rz), 1.0f, 1.0f), J, 1.0f, m, terms, 1);
      for (int n = 0; n < DNA_NORMAL_TERMS; ++n) sums[n] += terms[n];
    }
    double pose[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    const double step = solveAndUpdate(sums, pose);
    EXPECT_NEAR(step, truth.norm(), 1e-4);
    const Eigen::Isometry3d expected = exponentialTimes(truth, Eigen::Isometry3d::Identity());
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) EXPECT_NEAR(pose[4 * r + c], expected.matrix()(r, c), 1e-5);
  }
  reportSeedOnFailure(seed);
}

// Samples of a bivariate Student-t (nu = 5) with a known scale matrix: the fixed-point iteration on
// dna_scaleTerms finds that matrix, and with nu = 0 one pass gives the sample covariance.
TEST(DnaSlamMath, ScaleEstimateFindsTheStudentTScaleMatrix) {
  const uint64_t seed = testSeed();
  Rng rng(seed);
  const Covariance truth{4e-4, -3e-4, 9e-4};
  const Eigen::Matrix2d L = (Eigen::Matrix2d() << truth.ii, truth.iz, truth.iz, truth.zz).finished().llt().matrixL();
  std::normal_distribution<double> normal;
  std::chi_squared_distribution<double> chi2(5);
  std::vector<float4> residuals;
  for (int i = 0; i < 40000; ++i) {
    const Eigen::Vector2d z = L * Eigen::Vector2d(normal(rng), normal(rng)) * std::sqrt(5 / chi2(rng));
    residuals.push_back(make_float4(float(z[0]), float(z[1]), 1.0f, 1.0f));
  }
  residuals.push_back(make_float4(0, 0, 0, 0));  // invalid pixels count for nothing
  auto sums = [&](const DnaWhitening& m) {
    ScaleSums s{};
    for (const float4& r : residuals) {
      const float4 t = dna_scaleTerms(r, m);
      s[0] += t.x, s[1] += t.y, s[2] += t.z, s[3] += t.w;
    }
    return s;
  };
  const ScaleSums plain = sums(whiteningOf({1, 0, 1}, 0));
  EXPECT_EQ(plain[3], 40000);
  Covariance sigma = covarianceOf(plain);
  // The t-distribution's covariance is nu / (nu - 2) times its scale matrix.
  EXPECT_NEAR(sigma.ii, truth.ii * 5 / 3, 0.15 * truth.ii * 5 / 3);
  for (int i = 0; i < 50; ++i) sigma = covarianceOf(sums(whiteningOf(sigma, 5)));
  EXPECT_NEAR(sigma.ii, truth.ii, 0.05 * truth.ii);
  EXPECT_NEAR(sigma.zz, truth.zz, 0.05 * truth.zz);
  EXPECT_NEAR(sigma.iz, truth.iz, 0.05 * std::sqrt(truth.ii * truth.zz));
  reportSeedOnFailure(seed);
}

TEST(DnaSlamMath, CoarserCameraKeepsRaysThroughBlockCentres) {
  const DnaCamera fine{525, 520, 319.5f, 239.5f};
  const DnaCamera coarse = coarserCamera(fine);
  // Coarse pixel (x, y) is the mean of fine pixels 2x..2x+1, whose centre is at 2x + 0.5.
  for (float x : {0.0f, 10.0f, 159.0f}) {
    EXPECT_FLOAT_EQ((x - coarse.cx) / coarse.fx, (2 * x + 0.5f - fine.cx) / fine.fx);
    EXPECT_FLOAT_EQ((x - coarse.cy) / coarse.fy, (2 * x + 0.5f - fine.cy) / fine.fy);
  }
}

}  // namespace
}  // namespace slamperf::dnaslam
