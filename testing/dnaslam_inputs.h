// DNA-SLAM's host-side inputs for tests and benchmarks: the set's parameters at their defaults, a
// Kinect-like camera at any size, seeded random frames (intensity, depth with holes and a depth
// edge, their gradients). Built on the set-agnostic generators (testing/random.h); like them,
// host-only, producing std::vectors that every backend takes through upload(). (The tests'
// comparisons are tests/dnaslam_expect.h, the benchmarks' device inputs
// testing/dnaslam_device_inputs.h.)
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "common/params.h"
#include "common/types.h"
#include "dnaslam/math.h"
#include "dnaslam/params.h"
#include "registry.h"
#include "testing/random.h"

namespace slamperf::dnaslamtest {

using namespace slamperf::testkit;  // NOLINT: the generators these inputs are made of
using dnaslam::DnaCamera;

// Every DNA-SLAM and backend parameter at its default.
inline ParamSet defaultParams() {
  std::vector<ParamSpec> specs = dnaslam::paramSpecs();
  for (const ParamSpec& s : backendParamSpecs("dnaslam")) specs.push_back(s);
  return ParamSet(specs);
}

// dna's depth uncertainty at the set's defaults, as the pipeline passes it to the residuals kernel.
inline dnaslam::DnaUncertainty defaultUncertainty() {
  const dnaslam::Params p = dnaslam::fromParams(defaultParams());
  return {p.sigma0, p.sigma1, p.sigma2, p.edge, p.weighting == dnaslam::Weighting::dna ? 1 : 0};
}

// A Kinect-like camera (fx = 525 at 640 pixels) for a w x h image, principal point at the centre.
inline DnaCamera cameraFor(uint2 size) {
  const float f = 525.0f * float(size.x) / 640.0f;
  return {f, f, (float(size.x) - 1) / 2, (float(size.y) - 1) / 2};
}

// One level of a frame as the kernels see it.
struct RandomFrame {
  uint2 size{0, 0};
  std::vector<float> intensity, depth;
  std::vector<float> gradient;  // DNA_GRADIENT_PLANES planes
  size_t count() const { return size_t(size.x) * size.y; }
  float depthBreakAt(size_t i) const { return gradient[2 * count() + i]; }
  void computeGradients() {
    gradient.resize(DNA_GRADIENT_PLANES * count());
    for (unsigned y = 0; y < size.y; ++y)
      for (unsigned x = 0; x < size.x; ++x)
        dnaslam::dna_storeGradient(
            gradient.data(), int(count()), int(x + size.x * y),
            dnaslam::dna_gradientPixel(intensity.data(), int(size.x), int(size.y), int(x), int(y)),
            dnaslam::dna_depthBreakPixel(depth.data(), int(size.x), int(size.y), int(x), int(y)));
  }
};

// Random smooth intensity with pixel noise; depth a slanted plane in [0.8, 2.5] m with a nearer
// box in front (a depth edge), holes (0) in about 5% of the pixels and some single flying pixels;
// gradients as the gradients kernel computes them.
inline RandomFrame randomFrame(Rng& rng, uint2 size) {
  RandomFrame f;
  f.size = size;
  f.intensity.resize(f.count());
  f.depth.resize(f.count());
  const double a = uniform(rng, 0.05, 0.2), b = uniform(rng, 0.05, 0.2), phase = uniform(rng, 0, 6.28);
  const double z0 = uniform(rng, 1.2, 1.8), zx = uniform(rng, -0.4, 0.4) / size.x, zy = uniform(rng, -0.4, 0.4) / size.y;
  const int bx0 = int(size.x / 4 + uniform(rng, 0, size.x / 4.0)), bx1 = bx0 + int(size.x / 4);
  const int by0 = int(size.y / 4 + uniform(rng, 0, size.y / 4.0)), by1 = by0 + int(size.y / 4);
  for (unsigned y = 0; y < size.y; ++y)
    for (unsigned x = 0; x < size.x; ++x) {
      const size_t i = x + size_t(size.x) * y;
      f.intensity[i] = float(0.5 + 0.3 * std::sin(a * x + phase) * std::cos(b * y) + uniform(rng, -0.02, 0.02));
      double z = z0 + zx * (x - size.x / 2.0) + zy * (y - size.y / 2.0);
      if (int(x) >= bx0 && int(x) < bx1 && int(y) >= by0 && int(y) < by1) z -= 0.4;
      if (uniform(rng, 0, 1) < 0.02) z += uniform(rng, -0.3, 0.3);  // flying pixels
      f.depth[i] = uniform(rng, 0, 1) < 0.05 ? 0.0f : float(z);
    }
  f.computeGradients();
  return f;
}

}  // namespace slamperf::dnaslamtest
