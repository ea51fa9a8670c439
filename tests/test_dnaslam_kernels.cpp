// DNA-SLAM's kernels on the CPU backends, on fresh random inputs: every per-pixel kernel equals a
// plain loop over its function in kernels/dnaslam/math.h bit for bit, the reductions equal a plain
// double sum of the per-pixel terms (to rounding: a backend may order its additions as it likes
// within a row), and openmp gives cpp's bits for every kernel whatever its threads and schedule
// (the rows' sums are added in row order).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cpp/dnaslam.h"
#include "dnaslam/kernels.h"
#include "dnaslam/math.h"
#include "dnaslam/pipeline.h"
#include "dnaslam_expect.h"
#include "testing/dnaslam_inputs.h"
#include "testing/device_buffers.h"
#include "testing/fixtures.h"
// The OpenMP backend's library passes -fopenmp on to what links it, so _OPENMP says it is built.
#ifdef _OPENMP
#include "openmp/dnaslam.h"
#endif

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the generators are the tests' vocabulary

std::vector<std::string> cpuBackends() {
  std::vector<std::string> names = {"cpp"};
#ifdef _OPENMP
  for (const char* name : {"openmp", "openmp-static-3", "openmp-dynamic-1"}) names.push_back(name);
#endif
  return names;
}

// "openmp-<schedule>-<threads>": other thread counts and schedules, which must not change a bit.
std::unique_ptr<Kernels> makeBackend(const std::string& name) {
  if (name == "cpp") return makeCppKernels();
#ifdef _OPENMP
  OpenMPOptions options;
  if (name == "openmp-static-3") options = {"static", 0, 3};
  if (name == "openmp-dynamic-1") options = {"dynamic", 1, 2};
  return makeOpenMPKernels(options);
#else
  ADD_FAILURE() << "no backend " << name;
  return nullptr;
#endif
}

template <class T, class Pixel>
std::vector<T> perPixel(uint2 size, Pixel&& pixel) {
  std::vector<T> out(size_t(size.x) * size.y);
  for (int y = 0; y < int(size.y); ++y)
    for (int x = 0; x < int(size.x); ++x) out[x + size.x * y] = pixel(x, y);
  return out;
}

// Odd sizes, so that no loop can assume whole vectors or blocks; above the CPU backends' threshold
// for running rows on threads (kParallelPixels).
constexpr uint2 kSize{171, 101};

// A frame pair and the residuals between them, as the kernels' inputs.
struct Inputs {
  RandomFrame reference, current;
  DnaCamera camera = cameraFor(kSize);
  DnaWarp warp;
  DnaUncertainty uncertainty{0.0005f, 0.001f, 0.0f, 1.0f, 1};
  std::vector<float4> residual;
  std::vector<float> jacobian;  // DNA_JACOBIAN_PLANES planes
  std::vector<float> weight;
  DnaWhitening whitening{};
};

Inputs randomInputs(Rng& rng, int dnaUncertainty = 1) {
  Inputs in;
  in.uncertainty.enabled = dnaUncertainty;
  in.reference = randomFrame(rng, kSize);
  in.current = randomFrame(rng, kSize);
  in.warp = toWarp(smallMotion(rng, 0.05, 0.03));
  const int w = int(kSize.x), h = int(kSize.y);
  in.jacobian.resize(DNA_JACOBIAN_PLANES * in.reference.count());
  in.residual = perPixel<float4>(kSize, [&](int x, int y) {
    return dna_residualPixel(in.reference.intensity.data(), in.reference.depth.data(), in.reference.gradient.data(),
                             in.current.intensity.data(), in.current.depth.data(), in.current.gradient.data(), w, h,
                             x, y, in.camera, in.warp, in.uncertainty, &in.jacobian[x + w * y], w * h);
  });
  in.whitening = whiteningOf({2e-3, 1e-4, 0.5}, 5);
  in.weight = perPixel<float>(kSize, [&](int x, int y) { return dna_weightPixel(in.residual[x + w * y], in.whitening); });
  return in;
}

class DnaSlamCpuKernels : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    kernels_ = makeBackend(GetParam());
    rng_.seed(seed_);
  }
  void TearDown() override { reportSeedOnFailure(seed_); }

  std::unique_ptr<Kernels> kernels_;
  uint64_t seed_ = testSeed();
  Rng rng_;
};

TEST_P(DnaSlamCpuKernels, PreprocessIsIntensityAndDepthMetres) {
  std::vector<uint8_t> rgb(3 * size_t(kSize.x) * kSize.y);
  std::vector<uint16_t> mm(size_t(kSize.x) * kSize.y);
  for (uint8_t& c : rgb) c = uint8_t(uniform(rng_, 0, 256));
  for (uint16_t& d : mm) d = uint16_t(uniform(rng_, 0, 10000));  // some outside [0.3, 6] m, some 0
  mm[0] = 0;
  DeviceImage<float> intensity = poisoned<float>(*kernels_, kSize, kBackendPoison), depth = poisoned<float>(*kernels_, kSize, kBackendPoison);
  kernels_->preprocess(intensity, depth, uploaded(*kernels_, rgb, {3 * kSize.x, kSize.y}), uploaded(*kernels_, mm, kSize),
                       0.3f, 6.0f);
  const int w = int(kSize.x);
  EXPECT_TRUE(sameBits(perPixel<float>(kSize, [&](int x, int y) { return dna_intensity(rgb.data(), x + w * y); }),
                       intensity.download(), kSize.x));
  EXPECT_TRUE(sameBits(
      perPixel<float>(kSize, [&](int x, int y) { return dna_depthMetres(mm.data(), x + w * y, 0.3f, 6.0f); }),
      depth.download(), kSize.x));
}

TEST_P(DnaSlamCpuKernels, PyramidIsTheBlockMeans) {
  const uint2 fine{2 * kSize.x, 2 * kSize.y};
  const RandomFrame f = randomFrame(rng_, fine);
  DeviceImage<float> intensity = poisoned<float>(*kernels_, kSize, kBackendPoison), depth = poisoned<float>(*kernels_, kSize, kBackendPoison);
  kernels_->pyramid(intensity, depth, uploaded(*kernels_, f.intensity, fine), uploaded(*kernels_, f.depth, fine));
  EXPECT_TRUE(sameBits(
      perPixel<float>(kSize, [&](int x, int y) { return dna_downsampleIntensity(f.intensity.data(), int(fine.x), x, y); }),
      intensity.download(), kSize.x));
  EXPECT_TRUE(sameBits(
      perPixel<float>(kSize, [&](int x, int y) { return dna_downsampleDepth(f.depth.data(), int(fine.x), x, y); }),
      depth.download(), kSize.x));
}

TEST_P(DnaSlamCpuKernels, GradientsAreThePerPixelDifferences) {
  const RandomFrame f = randomFrame(rng_, kSize);  // its gradients by dna_gradientPixel
  DeviceImage<float> gradient = poisoned<float>(*kernels_, gradientSize(kSize), kBackendPoison);
  kernels_->gradients(gradient, uploaded(*kernels_, f.intensity, kSize), uploaded(*kernels_, f.depth, kSize));
  EXPECT_TRUE(sameBits(f.gradient, gradient.download(), kSize.x));
}

TEST_P(DnaSlamCpuKernels, ResidualsAreThePerPixelWarp) {
  for (int enabled : {1, 0}) {
    SCOPED_TRACE(enabled ? "dna uncertainty" : "no uncertainty");
    const Inputs in = randomInputs(rng_, enabled);
    Kernels& k = *kernels_;
    const DeviceImage<float> ri = uploaded(k, in.reference.intensity, kSize), rz = uploaded(k, in.reference.depth, kSize);
    const DeviceImage<float> rg = uploaded(k, in.reference.gradient, gradientSize(kSize));
    const DeviceImage<float> ci = uploaded(k, in.current.intensity, kSize), cz = uploaded(k, in.current.depth, kSize);
    const DeviceImage<float> cg = uploaded(k, in.current.gradient, gradientSize(kSize));
    DeviceImage<float4> residual = poisoned<float4>(k, kSize, kBackendPoison);
    DeviceImage<float> jacobian = poisoned<float>(k, jacobianSize(kSize), kBackendPoison);
    k.residuals(residual, jacobian, {ri, rz, rg}, {ci, cz, cg}, in.camera, in.warp, in.uncertainty);
    EXPECT_TRUE(sameBits(in.residual, residual.download(), kSize.x));
    EXPECT_TRUE(sameBits(in.jacobian, jacobian.download(), kSize.x));
    size_t valid = 0;
    for (const float4& r : in.residual) valid += r.w > 0;
    EXPECT_GT(valid, in.residual.size() / 2) << "the random warp should keep most pixels";
    EXPECT_LT(valid, in.residual.size()) << "holes and the border should drop some";
  }
}

TEST_P(DnaSlamCpuKernels, WeightsAreThePerPixelWeight) {
  for (float nu : {5.0f, 0.0f}) {
    Inputs in = randomInputs(rng_);
    in.whitening.nu = nu;
    DeviceImage<float> weight = poisoned<float>(*kernels_, kSize, kBackendPoison);
    kernels_->weights(weight, uploaded(*kernels_, in.residual, kSize), in.whitening);
    const int w = int(kSize.x);
    EXPECT_TRUE(sameBits(
        perPixel<float>(kSize, [&](int x, int y) { return dna_weightPixel(in.residual[x + w * y], in.whitening); }),
        weight.download(), kSize.x));
  }
}

// Plain double sums of per-pixel terms, and of their magnitudes: a backend's sums must be within
// 1e-12 of the magnitudes (the terms are floats; a backend may order its additions as it likes).
template <size_t N>
struct PlainSums {
  std::array<double, N> sum{}, magnitude{};
  void add(const float* terms) {
    for (size_t k = 0; k < N; ++k) sum[k] += terms[k], magnitude[k] += std::fabs(terms[k]);
  }
  void expectNear(const std::array<double, N>& actual) const {
    for (size_t k = 0; k < N; ++k) EXPECT_NEAR(actual[k], sum[k], 1e-12 * magnitude[k]) << "sum " << k;
  }
};

TEST_P(DnaSlamCpuKernels, ScaleSumsThePerPixelTerms) {
  const Inputs in = randomInputs(rng_);
  for (const DnaWhitening& m : {in.whitening, whiteningOf({1, 0, 1}, 0)}) {
    PlainSums<4> expected;
    for (const float4& r : in.residual) {
      const float4 t = dna_scaleTerms(r, m);
      const float terms[4] = {t.x, t.y, t.z, t.w};
      expected.add(terms);
    }
    expected.expectNear(kernels_->scale(uploaded(*kernels_, in.residual, kSize), m));
  }
}

TEST_P(DnaSlamCpuKernels, NormalEquationsSumThePerPixelTerms) {
  const Inputs in = randomInputs(rng_);
  PlainSums<DNA_NORMAL_TERMS> expected;
  for (size_t i = 0; i < in.residual.size(); ++i) {
    float terms[DNA_NORMAL_TERMS];
    dna_normalTerms(in.residual[i], dna_loadJacobian(&in.jacobian[i], int(in.residual.size())), in.weight[i],
                    in.whitening, terms, 1);
    expected.add(terms);
  }
  Kernels& k = *kernels_;
  expected.expectNear(k.normalEquations(uploaded(k, in.residual, kSize), uploaded(k, in.jacobian, jacobianSize(kSize)),
                                        uploaded(k, in.weight, kSize), in.whitening));
}

// Every kernel's output, and the reductions' sums, on this backend and on cpp: the same bits.
TEST_P(DnaSlamCpuKernels, SameBitsAsCpp) {
  if (GetParam() == "cpp") GTEST_SKIP() << "cpp is the reference";
  std::unique_ptr<Kernels> cpp = makeCppKernels();
  const Inputs in = randomInputs(rng_);
  Kernels* both[2] = {cpp.get(), kernels_.get()};
  ScaleSums scale[2];
  NormalEquations normal[2];
  std::vector<float4> residual[2];
  std::vector<float> jacobian[2];
  for (int b = 0; b < 2; ++b) {
    Kernels& k = *both[b];
    const DeviceImage<float> ri = uploaded(k, in.reference.intensity, kSize), rz = uploaded(k, in.reference.depth, kSize);
    const DeviceImage<float> ci = uploaded(k, in.current.intensity, kSize), cz = uploaded(k, in.current.depth, kSize);
    DeviceImage<float> rg = poisoned<float>(k, gradientSize(kSize), kBackendPoison), cg = poisoned<float>(k, gradientSize(kSize), kBackendPoison);
    k.gradients(rg, ri, rz);
    k.gradients(cg, ci, cz);
    DeviceImage<float4> r = poisoned<float4>(k, kSize, kBackendPoison);
    DeviceImage<float> J = poisoned<float>(k, jacobianSize(kSize), kBackendPoison);
    k.residuals(r, J, {ri, rz, rg}, {ci, cz, cg}, in.camera, in.warp, in.uncertainty);
    DeviceImage<float> weight = poisoned<float>(k, kSize, kBackendPoison);
    k.weights(weight, r, in.whitening);
    scale[b] = k.scale(r, in.whitening);
    normal[b] = k.normalEquations(r, J, weight, in.whitening);
    residual[b] = r.download();
    jacobian[b] = J.download();
  }
  EXPECT_TRUE(sameBits(residual[0], residual[1], kSize.x));
  EXPECT_TRUE(sameBits(jacobian[0], jacobian[1], kSize.x));
  EXPECT_TRUE(sameBits(std::vector<double>(scale[0].begin(), scale[0].end()),
                       std::vector<double>(scale[1].begin(), scale[1].end()), 4));
  EXPECT_TRUE(sameBits(std::vector<double>(normal[0].begin(), normal[0].end()),
                       std::vector<double>(normal[1].begin(), normal[1].end()), DNA_NORMAL_TERMS));
}

INSTANTIATE_TEST_SUITE_P(Backends, DnaSlamCpuKernels, ::testing::ValuesIn(cpuBackends()), [](const auto& info) {
  std::string name = info.param;
  for (char& c : name)
    if (c == '-') c = '_';
  return name;
});

}  // namespace
}  // namespace slamperf::dnaslam
