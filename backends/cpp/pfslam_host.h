// The particle filter on the CPU: the loops over kernels/pfslam/math.h, written once for every CPU
// backend. `Loop` says how a loop's items (blocks of particles, the map update's beams and rows)
// run: one after another (cpp) or spread over threads (openmp).
//
// The estimate sums each block of kBlock particles in double, then the blocks in order, so the
// result does not depend on how blocks were spread over threads: cpp and openmp give the same bits.
// The weight kernel runs a block's particles in SIMD lanes (runWeight).
// The map update is map.h's passes (updateMapWith), each through the Loop.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <type_traits>
#include <vector>

#include "cpp/host_device.h"
#include "cpp/serial_loop.h"
#include "pfslam/kernels.h"
#include "pfslam/map.h"
#include "pfslam/math.h"

namespace slamperf::pfslam {

// Loop must provide `template <class F> void forEach(int n, F&& f)` calling f(0..n-1), in any order
// and concurrently if it likes.
template <class Loop>
class HostKernels : public Kernels {
 public:
  HostKernels(std::unique_ptr<Device> device, Loop loop) : device_(std::move(device)), loop_(loop) {}
  Device& device() override { return *device_; }

 protected:
  void runMotion(DeviceImage<float>& particles, const PfMotion& motion, PhiloxKey key, unsigned cycle) override {
    float* p = hostData(particles);
    const int n = int(particles.size().x);
    const PfMotion m = motion;
    forBlocks(n, kMotionNs, [=](int i) {
      pf_storeParticle(p, n, i, pf_moveParticle(pf_loadParticle(p, n, i), m, key, unsigned(i), cycle));
    });
  }

  void runUpload(DeviceImage<float2>& beams, const float2* host, int count) override {
    if (count > 0) std::memcpy(hostData(beams), host, sizeof(float2) * size_t(count));
  }

  // pf_scanScore with the loops turned inside out: beams outer, a block's particles inner, in SIMD
  // lanes (the map lookups become gathers); each particle still adds its beams' scores in beam
  // order, so the result is pf_scanScore's to the bit.
  void runWeight(DeviceImage<float>& logWeight, const DeviceImage<float>& particles, const DeviceImage<float2>& beams,
                 int count, const PfGrid& grid) override {
    float* w = hostData(logWeight);
    const float* p = hostData(particles);
    const float2* b = hostData(beams);
    // The copy's cell past the grid holds the grid's outside score, for endpoints off the grid.
    const int outside = grid.width * grid.height;
    map_[size_t(outside)] = grid.outside;
    const float* map = map_.data();
    const int n = int(particles.size().x);
    const PfGrid g = grid;
    forEachBlock(n, double(kLookupNs) * count, [=](int block) {
      // Local copies: GCC does not vectorise loops that read them from the closure.
      const float* __restrict lookup = map;
      const PfGrid grid = g;
      const int off = outside;
      const int first = block * kBlock, m = std::min(n, first + kBlock) - first;
      float x[kBlock], y[kBlock], c[kBlock], s[kBlock], score[kBlock];
#pragma omp simd
      for (int l = 0; l < m; ++l) {
        const PfPose q = pf_loadParticle(p, n, first + l);
        const float2 cs = pf_sincos(q.yaw);
        x[l] = q.x, y[l] = q.y, c[l] = cs.x, s[l] = cs.y, score[l] = 0.0f;
      }
      for (int j = 0; j < count; ++j) {
        const float2 e = b[j];
#pragma omp simd
        for (int l = 0; l < m; ++l) {
          const int cell = pf_cellIndex(grid, x[l] + (c[l] * e.x - s[l] * e.y), y[l] + (s[l] * e.x + c[l] * e.y));
          score[l] += lookup[cell < 0 ? off : cell];  // an unconditional lookup: a plain gather
        }
      }
      for (int l = 0; l < m; ++l) w[first + l] += score[l];
    });
  }

  void runDownload(float* host, const DeviceImage<float>& logWeight) override { logWeight.download(host); }

  void runResample(DeviceImage<float>& particles, DeviceImage<float>& logWeight, const std::vector<int>* ancestors,
                   float shift) override {
    float* p = hostData(particles);
    float* w = hostData(logWeight);
    const int n = int(particles.size().x);
    if (!ancestors) {
      forBlocks(n, kCopyNs, [=](int i) { w[i] -= shift; });
      return;
    }
    gathered_.resize(3 * size_t(n));
    float* out = gathered_.data();
    const int* from = ancestors->data();
    forBlocks(n, kCopyNs, [=](int i) {
      pf_storeParticle(out, n, i, pf_loadParticle(p, n, from[i]));
      w[i] = 0.0f;
    });
    std::memcpy(p, out, sizeof(float) * gathered_.size());
  }

  EstimateSums runEstimate(const DeviceImage<float>& particles, const DeviceImage<float>& logWeight) override {
    const float* p = hostData(particles);
    const float* lw = hostData(logWeight);
    const int n = int(particles.size().x);
    blockSums_.resize(size_t(blocks(n)));
    EstimateSums* sums = blockSums_.data();
    forEachBlock(n, kEstimateNs, [=](int block) {
      EstimateSums s{};
      for (int i = block * kBlock; i < std::min(n, (block + 1) * kBlock); ++i) {
        const PfPose q = pf_loadParticle(p, n, i);
        const float2 cs = pf_sincos(q.yaw);
        const double w = std::exp(double(lw[i]));
        s[0] += w, s[1] += w * q.x, s[2] += w * q.y, s[3] += w * cs.x, s[4] += w * cs.y;
      }
      sums[block] = s;
    });
    EstimateSums total{};
    for (const EstimateSums& s : blockSums_)
      for (size_t k = 0; k < total.size(); ++k) total[k] += s[k];
    return total;
  }

  CellBox runMapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model) override {
    return updateMapWith(
        map, laser, scan, model, [this](int n, auto&& f) { loop_.forEach(n, f); }, kConcurrentLoop);
  }

  void runRegionUpload(const HostMap& map, const CellBox& box) override {
    const size_t cells = map.score.size();
    if (map_.size() != cells + 1) map_.assign(cells + 1, 0.0f);  // + 1: the outside (runWeight)
    const size_t w = size_t(map.grid.width);
    for (int y = box.y0; y < box.y1; ++y)
      std::memcpy(&map_[size_t(box.x0) + w * size_t(y)], &map.score[size_t(box.x0) + w * size_t(y)],
                  sizeof(float) * size_t(box.x1 - box.x0));
  }

 private:
  // Particles in blocks of kBlock, one Loop item a block: a particle's work is too small for an
  // item of its own. A loop of less work than kParallelNs (estimated from each kernel's cost a
  // particle, ns on one core) runs its blocks one after another: threads would take longer to
  // start and meet. The results are the same either way.
  static constexpr int kBlock = 256;
  static constexpr double kParallelNs = 50e3;
  static constexpr double kMotionNs = 80, kLookupNs = 1, kCopyNs = 2, kEstimateNs = 40;
  // Only the serial loop runs the map update's items one after another (no atomics needed).
  static constexpr bool kConcurrentLoop = !std::is_same_v<Loop, SerialLoop>;
  static int blocks(int n) { return (n + kBlock - 1) / kBlock; }
  template <class F>
  void forEachBlock(int n, double nsPerParticle, F&& f) {
    if (double(n) * nsPerParticle < kParallelNs) {
      for (int block = 0; block < blocks(n); ++block) f(block);
    } else {
      loop_.forEach(blocks(n), f);
    }
  }
  template <class F>
  void forBlocks(int n, double nsPerParticle, F&& f) {
    forEachBlock(n, nsPerParticle, [&](int block) {
      const int end = std::min(n, (block + 1) * kBlock);
      for (int i = block * kBlock; i < end; ++i) f(i);
    });
  }

  std::unique_ptr<Device> device_;
  Loop loop_;
  std::vector<float> map_;       // the copy of the score map that weight reads (regionUpload's), + 1 cell
  std::vector<float> gathered_;  // resample's particles before they replace the old ones
  std::vector<EstimateSums> blockSums_;
};

}  // namespace slamperf::pfslam
