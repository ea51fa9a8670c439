// Seeded randomness for tests and benchmarks: the seed (SLAMPERF_TEST_SEED replays a failed run),
// the distributions the generators draw from, random poses near the identity, and random depth
// images with holes. Host-only; everything comes out as plain values and std::vectors.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "common/types.h"

namespace slamperf::testkit {

using Rng = std::mt19937_64;
// The pose and point types of the generators; tests that use this namespace use them too.
using Eigen::Isometry3d;
using Eigen::Vector3d;

// The seed of a randomised test: SLAMPERF_TEST_SEED when set (to replay a failure), else fresh.
inline uint64_t testSeed() {
  if (const char* fixed = std::getenv("SLAMPERF_TEST_SEED")) return std::strtoull(fixed, nullptr, 0);
  std::random_device device;
  return (uint64_t(device()) << 32) ^ device();
}

inline double uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
inline int uniformInt(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
inline bool chance(Rng& rng, double p) { return std::bernoulli_distribution(p)(rng); }
inline Vector3d unitVector(Rng& rng) {
  std::normal_distribution<double> n;
  Vector3d v(n(rng), n(rng), n(rng));
  return v.norm() > 1e-9 ? v.normalized() : Vector3d::UnitZ();
}

// A random rigid motion with rotation angle <= maxAngle (rad) and translation <= maxTranslation (m).
inline Isometry3d smallMotion(Rng& rng, double maxAngle, double maxTranslation) {
  Isometry3d m = Isometry3d::Identity();
  m.linear() = Eigen::AngleAxisd(uniform(rng, -maxAngle, maxAngle), unitVector(rng)).toRotationMatrix();
  m.translation() = unitVector(rng) * uniform(rng, 0, maxTranslation);
  return m;
}

// Independent depths (metres) uniform in [minDepth, maxDepth], with zeroFraction of them 0 (holes).
inline std::vector<float> randomDepth(Rng& rng, uint2 size, double minDepth = 0.3, double maxDepth = 5.0,
                                      double zeroFraction = 0.1) {
  std::vector<float> depth(size_t(size.x) * size.y);
  for (float& d : depth) d = chance(rng, zeroFraction) ? 0.0f : float(uniform(rng, minDepth, maxDepth));
  return depth;
}

// The same in millimetres, as a sensor delivers it.
inline std::vector<uint16_t> randomDepthMm(Rng& rng, uint2 size, int minMm = 300, int maxMm = 5000,
                                           double zeroFraction = 0.1) {
  std::vector<uint16_t> mm(size_t(size.x) * size.y);
  for (uint16_t& d : mm) d = chance(rng, zeroFraction) ? 0 : uint16_t(uniformInt(rng, minMm, maxMm));
  return mm;
}

}  // namespace slamperf::testkit
