// kernels/dnaslam/math.h is OpenCL C as well as C++: the OpenCL backend will prepend it (after
// common/portable.h) to its .cl sources instead of restating the math. This builds the two files
// with a few kernels that call its per-pixel functions, as an OpenCL program on the first device
// (PoCL on a CPU machine), runs them on random frames and compares every value with the C++
// functions': bit for bit where the device divides and takes square roots as IEEE does (PoCL does),
// else within a few ulp. Skips without an OpenCL device.
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_OPENCL

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dnaslam/math.h"
#include "dnaslam/pipeline.h"
#include "dnaslam/solve.h"
#include "dnaslam_test_inputs.h"
#include "opencl/runtime.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the generators are the tests' vocabulary

// Kernels that only loop: one work-item per pixel calling math.h, as the backend's will.
const char* kTestKernels = R"cl(
__kernel void preprocess(__global float* intensity, __global float* depth, __global const uchar* rgb,
                         __global const ushort* depthMm, int pixels) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  intensity[i] = dna_intensity(rgb, i);
  depth[i] = dna_depthMetres(depthMm, i, 0.3f, 6.0f);
}

__kernel void pyramid(__global float* intensity, __global float* depth, __global const float* intensityIn,
                      __global const float* depthIn, int width, int height, int inWidth) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  intensity[x + width * y] = dna_downsampleIntensity(intensityIn, inWidth, x, y);
  depth[x + width * y] = dna_downsampleDepth(depthIn, inWidth, x, y);
}

__kernel void gradients(__global float* out, __global const float* intensity, __global const float* depth,
                        int width, int height) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  dna_storeGradient(out, width * height, x + width * y, dna_gradientPixel(intensity, depth, width, height, x, y),
                    dna_depthBreakPixel(depth, width, height, x, y));
}

__kernel void residuals(__global float4* residual, __global float* jacobian, __global const float* refIntensity,
                        __global const float* refDepth, __global const float* refGradient,
                        __global const float* intensity, __global const float* depth, __global const float* gradient,
                        int width, int height, DnaCamera k, DnaWarp T, DnaUncertainty u) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int i = x + width * y;
  residual[i] = dna_residualPixel(refIntensity, refDepth, refGradient, intensity, depth, gradient, width, height,
                                  x, y, k, T, u, jacobian + i, width * height);
}

__kernel void terms(__global float* normal, __global float4* scale, __global float* weight,
                    __global const float4* residual, __global const float* jacobian, int pixels, DnaWhitening m) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const float4 r = residual[i];
  const float w = dna_weightPixel(r, m);
  weight[i] = w;
  scale[i] = dna_scaleTerms(r, m);
  float t[DNA_NORMAL_TERMS];
  dna_normalTerms(r, dna_loadJacobian(jacobian + i, pixels), w, m, t, 1);
  for (int n = 0; n < DNA_NORMAL_TERMS; ++n) normal[DNA_NORMAL_TERMS * i + n] = t[n];
}
)cl";

std::string sourceFile(const std::string& path) {
  std::ifstream in(std::string(SLAMPERF_SOURCE_DIR) + "/" + path, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << path;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Equal bits, or (without IEEE divide and sqrt) within 8 ulp-ish of the value's magnitude.
::testing::AssertionResult sameFloats(const std::vector<float>& expected, const std::vector<float>& actual,
                                      bool exact, const char* what) {
  size_t differing = 0;
  std::string examples;
  for (size_t i = 0; i < expected.size(); ++i) {
    const bool same = exact ? std::memcmp(&expected[i], &actual[i], sizeof(float)) == 0
                            : std::fabs(expected[i] - actual[i]) <= 1e-6f * std::fmax(1.0f, std::fabs(expected[i]));
    if (!same && ++differing <= 3)
      examples += fmt::format("\n  [{}]: C++ {}, OpenCL {}", i, show(expected[i]), show(actual[i]));
  }
  if (differing == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << ": " << differing << " of " << expected.size() << " differ"
                                       << examples;
}

template <class T>
std::vector<float> asFloats(const std::vector<T>& v) {
  std::vector<float> out(v.size() * sizeof(T) / sizeof(float));
  std::memcpy(out.data(), v.data(), out.size() * sizeof(float));
  return out;
}

TEST(DnaSlamOpenCL, MathCompilesAsOpenCLAndMatchesCpp) {
  if (opencl::enumerate().devices.empty()) GTEST_SKIP() << "no OpenCL device: " << opencl::enumerate().problem;
  const opencl::DeviceEntry& device = opencl::selectDevice("");
  const std::shared_ptr<opencl::Context> context = opencl::contextFor(device);
  const cl_program program = context->program({{"common/portable.h", sourceFile("kernels/common/portable.h")},
                                               {"dnaslam/math.h", sourceFile("kernels/dnaslam/math.h")},
                                               {"dnaslam_test.cl", kTestKernels}},
                                              "kernels/ and the test");
  auto queue = std::make_shared<opencl::Queue>(context);
  const bool exact = device.correctlyRoundedDivideSqrt;
  SCOPED_TRACE(device.summary());

  const uint64_t seed = testSeed();
  Rng rng(seed);
  const uint2 size{77, 53};
  const int w = int(size.x), h = int(size.y), n = w * h;
  const RandomFrame ref = randomFrame(rng, size), cur = randomFrame(rng, size);
  const DnaCamera camera = cameraFor(size);
  const DnaWarp warp = toWarp(randomMotion(rng, 0.05, 0.03));
  const DnaUncertainty uncertainty{0.0005f, 0.001f, 0.002f, 1.0f, 1};
  const DnaWhitening whitening = whiteningOf({2e-3, 1e-4, 0.5}, 5);

  auto buffer = [&](const auto& host) -> std::unique_ptr<Buffer> {
    auto b = std::make_unique<opencl::DeviceBuffer>(queue, host.size() * sizeof(host[0]));
    b->write(host.data());
    return b;
  };
  auto output = [&](size_t bytes) -> std::unique_ptr<Buffer> {
    return std::make_unique<opencl::DeviceBuffer>(queue, bytes);
  };
  const size_t local2[2] = {8, 8}, global2[2] = {size.x, size.y};
  const size_t local1[1] = {64}, global1[1] = {size_t(n)};

  // Preprocessing of random colour and depth (some of it out of range), and the next pyramid level.
  {
    std::vector<uint8_t> rgb(3 * size_t(n));
    std::vector<uint16_t> mm(n);
    for (uint8_t& c : rgb) c = uint8_t(uniform(rng, 0, 256));
    for (uint16_t& d : mm) d = uint16_t(uniform(rng, 0, 10000));
    auto rgbIn = buffer(rgb), mmIn = buffer(mm);
    auto outI = output(sizeof(float) * n), outZ = output(sizeof(float) * n);
    opencl::Kernel(program, "preprocess").args(*outI, *outZ, *rgbIn, *mmIn, n).launch(*queue, 1, global1, local1);
    std::vector<float> gotI(n), gotZ(n), wantI(n), wantZ(n);
    outI->read(gotI.data());
    outZ->read(gotZ.data());
    for (int i = 0; i < n; ++i) wantI[i] = dna_intensity(rgb.data(), i), wantZ[i] = dna_depthMetres(mm.data(), i, 0.3f, 6.0f);
    EXPECT_TRUE(sameFloats(wantI, gotI, exact, "preprocess intensity"));
    EXPECT_TRUE(sameFloats(wantZ, gotZ, exact, "preprocess depth"));

    const uint2 half{size.x / 2, size.y / 2};
    const size_t halfGlobal[2] = {half.x, half.y};
    auto fineI = buffer(cur.intensity), fineZ = buffer(cur.depth);
    opencl::Kernel(program, "pyramid")
        .args(*outI, *outZ, *fineI, *fineZ, int(half.x), int(half.y), w)
        .launch(*queue, 2, halfGlobal, local2);
    const size_t m = size_t(half.x) * half.y;
    std::vector<float> gotHalfI(m), gotHalfZ(m), wantHalfI(m), wantHalfZ(m);
    // The outputs were n floats: read them whole, compare the first m.
    std::vector<float> all(n);
    outI->read(all.data());
    std::copy(all.begin(), all.begin() + m, gotHalfI.begin());
    outZ->read(all.data());
    std::copy(all.begin(), all.begin() + m, gotHalfZ.begin());
    for (unsigned y = 0; y < half.y; ++y)
      for (unsigned x = 0; x < half.x; ++x) {
        wantHalfI[x + half.x * y] = dna_downsampleIntensity(cur.intensity.data(), w, int(x), int(y));
        wantHalfZ[x + half.x * y] = dna_downsampleDepth(cur.depth.data(), w, int(x), int(y));
      }
    EXPECT_TRUE(sameFloats(wantHalfI, gotHalfI, exact, "pyramid intensity"));
    EXPECT_TRUE(sameFloats(wantHalfZ, gotHalfZ, exact, "pyramid depth"));
  }

  // Gradients of the current frame.
  auto intensity = buffer(cur.intensity), depth = buffer(cur.depth);
  auto gradient = output(sizeof(float) * DNA_GRADIENT_PLANES * n);
  opencl::Kernel(program, "gradients").args(*gradient, *intensity, *depth, w, h).launch(*queue, 2, global2, local2);
  std::vector<float> gradients(DNA_GRADIENT_PLANES * n);
  gradient->read(gradients.data());
  EXPECT_TRUE(sameFloats(cur.gradient, gradients, exact, "gradients"));

  // Residuals and Jacobians against the reference frame.
  auto refIntensity = buffer(ref.intensity), refDepth = buffer(ref.depth), refGradient = buffer(ref.gradient);
  auto residual = output(sizeof(float4) * n);
  auto jacobian = output(sizeof(float) * DNA_JACOBIAN_PLANES * n);
  opencl::Kernel(program, "residuals")
      .args(*residual, *jacobian, *refIntensity, *refDepth, *refGradient, *intensity, *depth, *gradient, w, h, camera,
            warp, uncertainty)
      .launch(*queue, 2, global2, local2);
  std::vector<float4> residuals(n), expectedResiduals(n);
  std::vector<float> jacobians(DNA_JACOBIAN_PLANES * n), expectedJacobians(DNA_JACOBIAN_PLANES * n);
  residual->read(residuals.data());
  jacobian->read(jacobians.data());
  size_t valid = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int i = x + w * y;
      expectedResiduals[i] =
          dna_residualPixel(ref.intensity.data(), ref.depth.data(), ref.gradient.data(), cur.intensity.data(),
                            cur.depth.data(), cur.gradient.data(), w, h, x, y, camera, warp, uncertainty,
                            &expectedJacobians[i], n);
      valid += expectedResiduals[i].w > 0;
    }
  EXPECT_GT(valid, size_t(n) / 2);
  EXPECT_TRUE(sameFloats(asFloats(expectedResiduals), asFloats(residuals), exact, "residuals"));
  EXPECT_TRUE(sameFloats(expectedJacobians, jacobians, exact, "Jacobians"));

  // Each pixel's weight, scale terms and normal-equation terms, from the C++ residuals.
  auto cppResidual = buffer(expectedResiduals), cppJacobian = buffer(expectedJacobians);
  auto normal = output(sizeof(float) * DNA_NORMAL_TERMS * n), scale = output(sizeof(float4) * n);
  auto weight = output(sizeof(float) * n);
  opencl::Kernel(program, "terms")
      .args(*normal, *scale, *weight, *cppResidual, *cppJacobian, n, whitening)
      .launch(*queue, 1, global1, local1);
  std::vector<float> normals(DNA_NORMAL_TERMS * n), weights(n), expectedNormals(DNA_NORMAL_TERMS * n),
      expectedWeights(n);
  std::vector<float4> scales(n), expectedScales(n);
  normal->read(normals.data());
  scale->read(scales.data());
  weight->read(weights.data());
  for (int i = 0; i < n; ++i) {
    expectedWeights[i] = dna_weightPixel(expectedResiduals[i], whitening);
    expectedScales[i] = dna_scaleTerms(expectedResiduals[i], whitening);
    dna_normalTerms(expectedResiduals[i], dna_loadJacobian(&expectedJacobians[i], n), expectedWeights[i], whitening,
                    &expectedNormals[size_t(DNA_NORMAL_TERMS) * i], 1);
  }
  EXPECT_TRUE(sameFloats(expectedWeights, weights, exact, "weights"));
  EXPECT_TRUE(sameFloats(asFloats(expectedScales), asFloats(scales), exact, "scale terms"));
  EXPECT_TRUE(sameFloats(expectedNormals, normals, exact, "normal-equation terms"));
  reportSeedOnFailure(seed);
}

}  // namespace
}  // namespace slamperf::dnaslam

#endif  // SLAMPERF_HAVE_OPENCL
