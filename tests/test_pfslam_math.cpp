// The particle filter's per-particle math (kernels/pfslam/math.h, common/philox.h) and the host's
// resampling (pfslam/pipeline.h): Philox against the published known answers, pf_sincos against
// the C library, the Irwin-Hall normal's moments, one particle's motion against the formulas in
// double, and systematic resampling's count and unbiasedness.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pfslam/math.h"
#include "pfslam/pipeline.h"

namespace slamperf::pfslam {
namespace {

TEST(PfSlamPhilox, MatchesTheKnownAnswers) {
  // Random123's kat_vectors for philox4x32-10.
  const PhiloxWords zero = philox4x32(philox_words(0, 0, 0, 0), random::philox_key(0, 0));
  EXPECT_EQ(zero.w[0], 0x6627e8d5u);
  EXPECT_EQ(zero.w[1], 0xe169c58du);
  EXPECT_EQ(zero.w[2], 0xbc57ac4cu);
  EXPECT_EQ(zero.w[3], 0x9b00dbd8u);
  const PhiloxWords pi = philox4x32(philox_words(0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u),
                                    random::philox_key(0xa4093822u, 0x299f31d0u));
  EXPECT_EQ(pi.w[0], 0xd16cfe09u);
  EXPECT_EQ(pi.w[1], 0x94fdccebu);
  EXPECT_EQ(pi.w[2], 0x5001e420u);
  EXPECT_EQ(pi.w[3], 0x24126ea1u);
}

TEST(PfSlamPhilox, UniformsAreInsideTheOpenInterval) {
  EXPECT_GT(philox_uniform(0u), 0.0f);
  EXPECT_LT(philox_uniform(0xffffffffu), 1.0f);
  EXPECT_EQ(philox_uniform(0xffffffffu), 1.0f - 1.0f / 16777216.0f);
  EXPECT_EQ(philox_uniform(0x80000000u), 0.5f + 0.5f / 8388608.0f);
}

// Over [-2 pi, 2 pi], which holds every yaw and yaw plus turn the filter takes.
TEST(PfSlamSinCos, IsWithin3e7OfTheCLibrary) {
  double worst = 0;
  for (int i = -400000; i <= 400000; ++i) {
    const float a = float(i / 400000.0 * 2 * M_PI);
    const float2 cs = pf_sincos(a);
    worst = std::max({worst, std::fabs(double(cs.x) - std::cos(double(a))), std::fabs(double(cs.y) - std::sin(double(a)))});
  }
  EXPECT_LT(worst, 3e-7);
}

TEST(PfSlamWrapAngle, LandsInMinusPiToPi) {
  for (float a : {0.0f, 3.0f, 3.2f, -3.2f, 7.0f, -20.0f, 100.0f}) {
    const float w = pf_wrapAngle(a);
    EXPECT_GE(w, -PF_PI);
    EXPECT_LT(w, PF_PI);
    EXPECT_NEAR(std::remainder(double(w) - double(a), 2 * M_PI), 0.0, 1e-5) << a;
  }
}

// 200,000 draws of a fixed key: mean 0 and variance 1 to within 5 standard errors (1/sqrt(n) for
// the mean; sqrt(2 - 0.1) / sqrt(n) for the variance, Irwin-Hall's kurtosis being 2.9), and
// bounded by 6.
TEST(PfSlamNormal12, HasMeanZeroAndUnitVariance) {
  const PhiloxKey key = random::philox_key(7, 0);
  const int n = 200000;
  double sum = 0, squares = 0, largest = 0;
  for (int i = 0; i < n; ++i) {
    const float v = philox_normal12(philox4x32(philox_words(unsigned(i), 0, 0, 9), key),
                                    philox4x32(philox_words(unsigned(i), 1, 0, 9), key),
                                    philox4x32(philox_words(unsigned(i), 2, 0, 9), key));
    sum += v, squares += double(v) * v, largest = std::max(largest, std::fabs(double(v)));
  }
  const double mean = sum / n, variance = squares / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(double(n)));
  EXPECT_NEAR(variance, 1.0, 5.0 * std::sqrt(1.9) / std::sqrt(double(n)));
  EXPECT_LE(largest, 6.0);
}

// pf_moveParticle against the top of math.h in double, with the same noise draws: the float
// result within 1e-5 m and rad (float rounding of values of a few metres).
TEST(PfSlamMotion, MovesAsTheFormulasSay) {
  const PhiloxKey key = random::philox_key(3, 0);
  const PfMotion m{0.3f, -0.05f, 0.2f, 0.02f, 0.01f};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> position(-20.0f, 20.0f), angle(-3.14f, 3.14f);
  for (unsigned i = 0; i < 1000; ++i) {
    const PfPose p{position(rng), position(rng), angle(rng)};
    const unsigned cycle = 17;
    double n[3];
    for (unsigned k = 0; k < 3; ++k)
      n[k] = philox_normal12(philox4x32(pf_motionCounter(i, cycle, 3 * k), key),
                             philox4x32(pf_motionCounter(i, cycle, 3 * k + 1), key),
                             philox4x32(pf_motionCounter(i, cycle, 3 * k + 2), key));
    const double dx = m.dx + m.sigmaXY * n[0], dy = m.dy + m.sigmaXY * n[1], dyaw = m.dyaw + m.sigmaYaw * n[2];
    const double c = std::cos(double(p.yaw)), s = std::sin(double(p.yaw));
    const double x = p.x + c * dx - s * dy, y = p.y + s * dx + c * dy;
    const double yaw = std::remainder(double(p.yaw) + dyaw, 2 * M_PI);
    const PfPose q = pf_moveParticle(p, m, key, i, cycle);
    EXPECT_NEAR(q.x, x, 1e-5);
    EXPECT_NEAR(q.y, y, 1e-5);
    EXPECT_NEAR(std::remainder(double(q.yaw) - yaw, 2 * M_PI), 0.0, 1e-5);
  }
}

// Systematic resampling keeps the count, and over many cycles' uniforms each particle's mean
// offspring count is N w_i. An offspring count is floor(N w_i) or ceil(N w_i), so its variance is
// at most 1/4 and the mean of M cycles has a standard error of at most 0.5 / sqrt(M); the bound
// is 5 of them.
TEST(PfSlamResample, KeepsTheCountAndIsUnbiased) {
  const int n = 64, cycles = 4000;
  std::mt19937 rng(11);
  std::exponential_distribution<double> spread(1.0);
  std::vector<double> weights(n);
  for (double& w : weights) w = spread(rng) * spread(rng);
  weights[5] = 0;  // a particle of weight 0 has no offspring
  const PhiloxKey key = random::philox_key(1, 0);
  std::vector<double> offspring(n, 0.0);
  std::vector<int> ancestors;
  for (int c = 0; c < cycles; ++c) {
    const double u = resampleUniform(key, unsigned(c));
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
    systematicAncestors(weights, u, ancestors);
    ASSERT_EQ(ancestors.size(), size_t(n));
    for (size_t i = 1; i < ancestors.size(); ++i) ASSERT_LE(ancestors[i - 1], ancestors[i]);
    for (int a : ancestors) {
      ASSERT_GE(a, 0);
      ASSERT_LT(a, n);
      offspring[size_t(a)] += 1;
    }
  }
  double sum = 0;
  for (double w : weights) sum += w;
  const double bound = 5 * 0.5 / std::sqrt(double(cycles));
  for (int i = 0; i < n; ++i) EXPECT_NEAR(offspring[size_t(i)] / cycles, n * weights[size_t(i)] / sum, bound) << i;
  EXPECT_EQ(offspring[5], 0.0);
}

TEST(PfSlamMotion, IncrementIsInThePreviousPosesFrame) {
  Params p{};
  p.translationNoise = 0.1f, p.translationFloor = 0.01f;
  p.rotationNoise = 0.2f, p.rotationPerMetre = 0.05f, p.rotationFloor = 0.001f;
  // Facing +y, moving 1 m along +y and turning left 0.5 rad: 1 m forward in the robot's frame.
  const PfMotion m = motionOf({2, 3, M_PI / 2}, {2, 4, M_PI / 2 + 0.5}, p);
  EXPECT_NEAR(m.dx, 1.0, 1e-6);
  EXPECT_NEAR(m.dy, 0.0, 1e-6);
  EXPECT_NEAR(m.dyaw, 0.5, 1e-6);
  EXPECT_NEAR(m.sigmaXY, 0.1 + 0.01, 1e-6);
  EXPECT_NEAR(m.sigmaYaw, 0.2 * 0.5 + 0.05 + 0.001, 1e-6);
  // A turn across +-pi is the short way round.
  EXPECT_NEAR(motionOf({0, 0, 3.1}, {0, 0, -3.1}, p).dyaw, 2 * M_PI - 6.2, 1e-6);
}

TEST(PfSlamBeams, AreSpreadEvenly) {
  EXPECT_EQ(usedBeams(361, 180).size(), 180u);
  EXPECT_EQ(usedBeams(181, 180).front(), 0);
  EXPECT_EQ(usedBeams(181, 180).back(), 179);
  EXPECT_EQ(usedBeams(4, 2), (std::vector<int>{0, 2}));
  EXPECT_EQ(usedBeams(5, 0), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(usedBeams(5, 9).size(), 5u);
}

}  // namespace
}  // namespace slamperf::pfslam
