// DNA-SLAM on the CPU: the loops over kernels/dnaslam/math.h, written once for every CPU backend.
// `Loop` says how a loop's outer iterations (image rows) run: one after another (cpp) or spread
// over threads (openmp). Everything else about the CPU backends is the same, so it lives here.
//
// Reductions (scale, normalEquations) sum each row in double, then the rows in row order, so the
// result does not depend on how rows were spread over threads: cpp and openmp give the same bits.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "cpp/host_device.h"
#include "dnaslam/kernels.h"
#include "dnaslam/math.h"

namespace slamperf::dnaslam {

// Loop must provide `template <class F> void forEach(int n, F&& f)` calling f(0..n-1), in any order
// and concurrently if it likes.
template <class Loop>
class HostKernels : public Kernels {
 public:
  HostKernels(std::unique_ptr<Device> device, Loop loop) : device_(std::move(device)), loop_(loop) {}
  Device& device() override { return *device_; }

  void preprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                  const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth) override {
    float *out = hostData(intensity), *z = hostData(depth);
    const uint8_t* colour = hostData(rgb);
    const uint16_t* mm = hostData(depthMm);
    const int w = int(intensity.size().x);
    loop_.forEach(int(intensity.size().y), [&](int y) {
      for (int i = w * y; i < w * (y + 1); ++i) {
        out[i] = dna_intensity(colour, i);
        z[i] = dna_depthMetres(mm, i, minDepth, maxDepth);
      }
    });
  }

  void pyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut, const DeviceImage<float>& intensityIn,
               const DeviceImage<float>& depthIn) override {
    float *intensity = hostData(intensityOut), *depth = hostData(depthOut);
    const float *intensityFine = hostData(intensityIn), *depthFine = hostData(depthIn);
    const int w = int(intensityOut.size().x), fineWidth = int(intensityIn.size().x);
    loop_.forEach(int(intensityOut.size().y), [&](int y) {
      for (int x = 0; x < w; ++x) {
        intensity[x + w * y] = dna_downsampleIntensity(intensityFine, fineWidth, x, y);
        depth[x + w * y] = dna_downsampleDepth(depthFine, fineWidth, x, y);
      }
    });
  }

  void gradients(DeviceImage<float4>& gradient, const DeviceImage<float>& intensity,
                 const DeviceImage<float>& depth) override {
    float4* out = hostData(gradient);
    const float *i = hostData(intensity), *z = hostData(depth);
    const int w = int(gradient.size().x), h = int(gradient.size().y);
    loop_.forEach(h, [&](int y) {
      for (int x = 0; x < w; ++x) out[x + w * y] = dna_gradientPixel(i, z, w, h, x, y);
    });
  }

  void residuals(DeviceImage<float4>& residual, DeviceImage<Jacobian>& jacobian, const LevelImages& reference,
                 const LevelImages& current, const DnaCamera& camera, const DnaWarp& warp,
                 const DnaUncertainty& uncertainty) override {
    float4* out = hostData(residual);
    Jacobian* J = hostData(jacobian);
    const float *refIntensity = hostData(reference.intensity), *refDepth = hostData(reference.depth);
    const float *intensity = hostData(current.intensity), *depth = hostData(current.depth);
    const float4 *refGradient = hostData(reference.gradient), *gradient = hostData(current.gradient);
    const int w = int(residual.size().x), h = int(residual.size().y);
    const DnaCamera k = camera;
    const DnaWarp T = warp;
    const DnaUncertainty u = uncertainty;
    loop_.forEach(h, [&](int y) {
      for (int x = 0; x < w; ++x) {
        const int i = x + w * y;
        out[i] = dna_residualPixel(refIntensity, refDepth, refGradient, intensity, depth, gradient, w, h, x, y, k, T,
                                   u, &J[i]);
      }
    });
  }

  void weights(DeviceImage<float>& weight, const DeviceImage<float4>& residual,
               const DnaWhitening& whitening) override {
    float* out = hostData(weight);
    const float4* r = hostData(residual);
    const int w = int(weight.size().x);
    const DnaWhitening m = whitening;
    loop_.forEach(int(weight.size().y), [&](int y) {
      for (int i = w * y; i < w * (y + 1); ++i) out[i] = dna_weightPixel(r[i], m);
    });
  }

  ScaleSums scale(const DeviceImage<float4>& residual, const DnaWhitening& whitening) override {
    const float4* r = hostData(residual);
    const int w = int(residual.size().x), h = int(residual.size().y);
    const DnaWhitening m = whitening;
    scaleRows_.resize(size_t(h));
    loop_.forEach(h, [&](int y) {
      ScaleSums sums{};
      for (int i = w * y; i < w * (y + 1); ++i) {
        const float4 t = dna_scaleTerms(r[i], m);
        sums[0] += t.x, sums[1] += t.y, sums[2] += t.z, sums[3] += t.w;
      }
      scaleRows_[size_t(y)] = sums;
    });
    return inRowOrder(scaleRows_);
  }

  NormalEquations normalEquations(const DeviceImage<float4>& residual, const DeviceImage<Jacobian>& jacobian,
                                  const DeviceImage<float>& weight, const DnaWhitening& whitening) override {
    const float4* r = hostData(residual);
    const Jacobian* J = hostData(jacobian);
    const float* wt = hostData(weight);
    const int w = int(residual.size().x), h = int(residual.size().y);
    const DnaWhitening m = whitening;
    normalRows_.resize(size_t(h));
    loop_.forEach(h, [&](int y) {
      NormalEquations sums{};
      for (int i = w * y; i < w * (y + 1); ++i) {
        float terms[DNA_NORMAL_TERMS];
        dna_normalTerms(r[i], J[i], wt[i], m, terms);
        for (int k = 0; k < DNA_NORMAL_TERMS; ++k) sums[size_t(k)] += terms[k];
      }
      normalRows_[size_t(y)] = sums;
    });
    return inRowOrder(normalRows_);
  }

 private:
  template <size_t N>
  static std::array<double, N> inRowOrder(const std::vector<std::array<double, N>>& rows) {
    std::array<double, N> total{};
    for (const auto& row : rows)
      for (size_t k = 0; k < N; ++k) total[k] += row[k];
    return total;
  }

  std::unique_ptr<Device> device_;
  Loop loop_;
  std::vector<ScaleSums> scaleRows_;
  std::vector<NormalEquations> normalRows_;
};

}  // namespace slamperf::dnaslam
