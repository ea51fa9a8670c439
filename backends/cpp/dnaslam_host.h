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

 protected:
  void runPreprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                     const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth) override {
    float *out = hostData(intensity), *z = hostData(depth);
    const uint8_t* colour = hostData(rgb);
    const uint16_t* mm = hostData(depthMm);
    const int w = int(intensity.size().x);
    forRows(intensity.size(), [&](int y) {
      for (int i = w * y; i < w * (y + 1); ++i) {
        out[i] = dna_intensity(colour, i);
        z[i] = dna_depthMetres(mm, i, minDepth, maxDepth);
      }
    });
  }

  void runPyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut,
                  const DeviceImage<float>& intensityIn, const DeviceImage<float>& depthIn) override {
    float *intensity = hostData(intensityOut), *depth = hostData(depthOut);
    const float *intensityFine = hostData(intensityIn), *depthFine = hostData(depthIn);
    const int w = int(intensityOut.size().x), fineWidth = int(intensityIn.size().x);
    forRows(intensityOut.size(), [&](int y) {
      for (int x = 0; x < w; ++x) {
        intensity[x + w * y] = dna_downsampleIntensity(intensityFine, fineWidth, x, y);
        depth[x + w * y] = dna_downsampleDepth(depthFine, fineWidth, x, y);
      }
    });
  }

  // Interior pixels read their neighbours directly (contiguous loads, so the row vectorises); the
  // image's border pixels go through dna_gradientPixel's clamped reads. Both compute dna_gradientOf.
  void runGradients(DeviceImage<float>& gradient, const DeviceImage<float>& intensity,
                    const DeviceImage<float>& depth) override {
    float* out = hostData(gradient);
    const float *in = hostData(intensity), *z = hostData(depth);
    const int w = int(intensity.size().x), h = int(intensity.size().y), n = w * h;
    forRows(intensity.size(), [=](int y) {
      if (y == 0 || y == h - 1) {
        for (int x = 0; x < w; ++x)
          dna_storeGradient(out, n, x + w * y, dna_gradientPixel(in, w, h, x, y), dna_depthBreakPixel(z, w, h, x, y));
        return;
      }
      dna_storeGradient(out, n, w * y, dna_gradientPixel(in, w, h, 0, y), dna_depthBreakPixel(z, w, h, 0, y));
#pragma omp simd
      for (int i = w * y + 1; i < w * y + w - 1; ++i)
        dna_storeGradient(out, n, i,
                          dna_gradientOf(in[i], in[i - 1], in[i + 1], in[i - w], in[i + w], 1, 1, 1, 1),
                          dna_depthBreak(z[i], z[i - 1], z[i + 1], z[i - w], z[i + w], 1, 1, 1, 1));
      dna_storeGradient(out, n, w * y + w - 1, dna_gradientPixel(in, w, h, w - 1, y),
                        dna_depthBreakPixel(z, w, h, w - 1, y));
    });
  }

  void runResiduals(DeviceImage<float4>& residual, DeviceImage<float>& jacobian, const LevelImages& reference,
                    const LevelImages& current, const DnaCamera& camera, const DnaWarp& warp,
                    const DnaUncertainty& uncertainty) override {
    float4* out = hostData(residual);
    float* J = hostData(jacobian);
    const float *refIntensity = hostData(reference.intensity), *refDepth = hostData(reference.depth);
    const float *intensity = hostData(current.intensity), *depth = hostData(current.depth);
    const float *refGradient = hostData(reference.gradient), *gradient = hostData(current.gradient);
    const int w = int(residual.size().x), h = int(residual.size().y);
    forRows(residual.size(), [=, &camera, &warp, &uncertainty](int y) {
      // Local copies: GCC does not vectorise a loop that copies a struct argument from a closure.
      const DnaCamera k = camera;
      const DnaWarp T = warp;
      const DnaUncertainty u = uncertainty;
#pragma omp simd
      for (int x = 0; x < w; ++x) {
        const int i = x + w * y;
        out[i] = dna_residualPixel(refIntensity, refDepth, refGradient, intensity, depth, gradient, w, h, x, y, k, T,
                                   u, J + i, w * h);
      }
    });
  }

  void runWeights(DeviceImage<float>& weight, const DeviceImage<float4>& residual,
                  const DnaWhitening& whitening) override {
    float* out = hostData(weight);
    const float4* r = hostData(residual);
    const int w = int(weight.size().x);
    const DnaWhitening m = whitening;
    forRows(weight.size(), [&](int y) {
      for (int i = w * y; i < w * (y + 1); ++i) out[i] = dna_weightPixel(r[i], m);
    });
  }

  ScaleSums runScale(const DeviceImage<float4>& residual, const DnaWhitening& whitening) override {
    const float4* r = hostData(residual);
    const int w = int(residual.size().x), h = int(residual.size().y);
    const DnaWhitening m = whitening;
    scaleRows_.resize(size_t(h));
    ScaleSums* rows = scaleRows_.data();
    forRows(residual.size(), [=](int y) {
      rows[y] = sumRow<4>(w, [=](int x, float* __restrict terms, int stride) {
        const float4 t = dna_scaleTerms(r[x + w * y], m);
        terms[0] = t.x, terms[stride] = t.y, terms[2 * stride] = t.z, terms[3 * stride] = t.w;
      });
    });
    return inRowOrder(scaleRows_);
  }

  NormalEquations runNormalEquations(const DeviceImage<float4>& residual, const DeviceImage<float>& jacobian,
                                     const DeviceImage<float>& weight, const DnaWhitening& whitening) override {
    const float4* r = hostData(residual);
    const float* J = hostData(jacobian);
    const float* wt = hostData(weight);
    const int w = int(residual.size().x), h = int(residual.size().y);
    const DnaWhitening m = whitening;
    normalRows_.resize(size_t(h));
    NormalEquations* rows = normalRows_.data();
    forRows(residual.size(), [=](int y) {
      rows[y] = sumRow<DNA_NORMAL_TERMS>(w, [=](int x, float* __restrict terms, int stride) {
        const int i = x + w * y;
        dna_normalTerms(r[i], dna_loadJacobian(J + i, w * h), wt[i], m, terms, stride);
      });
    });
    return inRowOrder(normalRows_);
  }

 private:
  // Runs f(y) for every row of an image of `size`: through the Loop, or one after another for an
  // image of fewer than kParallelPixels pixels (the coarse pyramid levels), whose rows take less
  // time than threads take to start and meet. The results are the same either way.
  static constexpr unsigned kParallelPixels = 16384;
  template <class F>
  void forRows(uint2 size, F&& f) {
    if (size.x * size.y < kParallelPixels) {
      for (int y = 0; y < int(size.y); ++y) f(y);
    } else {
      loop_.forEach(int(size.y), f);
    }
  }

  // The sum over a w-pixel row of each of the N per-pixel terms that terms(x, out, stride) writes
  // (term k of pixel x in out[k * stride]): pixels in
  // blocks of kLanes, one block's terms computed in SIMD lanes, each lane summing its pixels in
  // double; the tail adds to lane 0; then the lanes in order. A fixed order for a given width, so
  // that the result does not depend on the thread that runs the row.
  static constexpr int kLanes = 16;
  template <int N, class Terms>
  static std::array<double, N> sumRow(int w, Terms&& terms) {
    double lanes[N][kLanes] = {};
    int x0 = 0;
    for (; x0 + kLanes <= w; x0 += kLanes) {
      float block[N][kLanes];
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) terms(x0 + l, &block[0][l], kLanes);
      for (int k = 0; k < N; ++k)
#pragma omp simd
        for (int l = 0; l < kLanes; ++l) lanes[k][l] += block[k][l];
    }
    for (int x = x0; x < w; ++x) {
      float t[N];
      terms(x, t, 1);
      for (int k = 0; k < N; ++k) lanes[k][0] += t[k];
    }
    std::array<double, N> sums{};
    for (int k = 0; k < N; ++k)
      for (int l = 0; l < kLanes; ++l) sums[size_t(k)] += lanes[k][l];
    return sums;
  }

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
