// The particle filter's host-side inputs for tests and benchmarks: the set's parameters at their
// defaults, seeded random particles, log weights, beams, score maps and ancestors. Built on the
// set-agnostic generators (testing/random.h); host-only, std::vectors every backend takes through
// upload().
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/params.h"
#include "common/types.h"
#include "pfslam/map.h"
#include "pfslam/math.h"
#include "pfslam/params.h"
#include "registry.h"
#include "testing/random.h"

namespace slamperf::pfslamtest {

using namespace slamperf::testkit;  // NOLINT: the generators these inputs are made of
using pfslam::PfGrid;

// Every particle-filter and backend parameter at its default.
inline ParamSet defaultParams() {
  std::vector<ParamSpec> specs = pfslam::paramSpecs();
  for (const ParamSpec& s : backendParamSpecs("pfslam")) specs.push_back(s);
  return ParamSet(specs);
}

// A grid of 0.05 m cells, 301 x 257 (odd sides), its corner at (-7, -6): about 15 x 13 m.
inline PfGrid randomGrid(float outside = -2.0f) { return {-7.0f, -6.0f, 0.05f, 301, 257, outside}; }

// n particles (kernels.h's planes) spread over the grid and a margin beyond it, yaw in [-pi, pi).
inline std::vector<float> randomParticles(Rng& rng, int n, const PfGrid& g) {
  std::vector<float> p(3 * size_t(n));
  const double w = g.width * double(g.resolution), h = g.height * double(g.resolution);
  for (int i = 0; i < n; ++i) {
    p[size_t(i)] = float(g.originX + uniform(rng, -0.1 * w, 1.1 * w));
    p[size_t(n + i)] = float(g.originY + uniform(rng, -0.1 * h, 1.1 * h));
    p[size_t(2 * n + i)] = float(uniform(rng, -M_PI, M_PI * 0.999999));
  }
  return p;
}

// Log weights in [-50, 0].
inline std::vector<float> randomLogWeights(Rng& rng, int n) {
  std::vector<float> w(static_cast<size_t>(n));
  for (float& v : w) v = float(uniform(rng, -50, 0));
  return w;
}

// Beam endpoints in the laser frame, ranges up to 8 m in every direction.
inline std::vector<float2> randomBeams(Rng& rng, int count) {
  std::vector<float2> b(static_cast<size_t>(count));
  for (float2& v : b) {
    const double a = uniform(rng, -M_PI, M_PI), r = uniform(rng, 0.1, 8.0);
    v = {float(r * std::cos(a)), float(r * std::sin(a))};
  }
  return b;
}

// A score map of the grid with values in [-2.3, 0] (a likelihood field's range).
inline std::vector<float> randomScores(Rng& rng, const PfGrid& g) {
  std::vector<float> s(size_t(g.width) * size_t(g.height));
  for (float& v : s) v = float(uniform(rng, -2.3, 0));
  return s;
}

// Ancestors as resampling makes them: sorted indices in [0, n), some repeated, some missing.
inline std::vector<int> randomAncestors(Rng& rng, int n) {
  std::vector<int> a(static_cast<size_t>(n));
  for (int& v : a) v = uniformInt(rng, 0, n - 1);
  std::sort(a.begin(), a.end());
  return a;
}

// The map model at the set's defaults.
inline pfslam::PfMapModel defaultModel() { return pfslam::fromParams(defaultParams()).model; }

}  // namespace slamperf::pfslamtest
