// The particle-filter SLAM kernel set on OpenCL. The program is kernels/common/portable.h,
// kernels/common/philox.h, kernels/pfslam/math.h, cl/reduce.cl and cl/pfslam.cl, so each particle
// is moved and scored by the same math.h functions as on the CPU backends; each method here sets
// its kernel's arguments and enqueues it, or enqueues a copy. What waits for the device: download
// and estimate (the host needs their results now), and the writes of upload, resample's ancestors
// and regionUpload, which are blocking because their host memory is the caller's to change once
// they return (a scan's beams, the ancestors, the host map that the next mapUpdate rewrites).
#include "opencl/pfslam.h"

#include <algorithm>
#include <array>
#include <string>
#include <tuple>
#include <vector>

#include "opencl/runtime.h"

namespace slamperf::opencl {
namespace {

using pfslam::CellBox;
using pfslam::EstimateSums;
using pfslam::HostMap;
using pfslam::PfGrid;
using pfslam::PfMotion;
using pfslam::PhiloxKey;

// Kernel arguments cross as they are: structs of 4-byte scalars, laid out alike by C++ and OpenCL C.
static_assert(sizeof(PfMotion) == 20 && sizeof(PfGrid) == 24 && sizeof(PhiloxKey) == 8,
              "pfslam.cl reads math.h's structs with the host's layout");
static_assert(sizeof(float2) == 8, "beams are float2, as cl_float2");

constexpr size_t kEstimateTerms = std::tuple_size_v<EstimateSums>;  // pfslam.cl PF_ESTIMATE_TERMS
static_assert(kEstimateTerms == 5);

// Work-group shapes and kernel variants. CPU runtimes (PoCL) vectorise a loop inside a work-item,
// not their loop over a group's items: there motion and weight take kLanes particles an item
// (motionLanes, weightLanes) in small groups, a few groups per core. GPUs take a particle an item
// in small groups, so that a thousand particles still reach a dozen multiprocessors (an item's
// scan score is a serial loop over the beams: the weight kernel is latency-bound).
struct Shapes {
  bool lanes;          // motionLanes and weightLanes, kLanes particles an item, in groups of lanesGroup
  size_t lanesGroup;
  size_t particles;    // the group size of the per-particle kernels
  size_t reduceItems;  // the estimate's group size, a power of two
  size_t reduceGroupsMax;
};

constexpr int kLanes = 64;  // pfslam.cl PF_LANES

Shapes shapesFor(const DeviceEntry& d) {
  if (cpuLayout(d)) return {true, 4, 64, 64, std::max<size_t>(4 * d.computeUnits, 1)};
  return {false, 1, 64, 256, std::clamp<size_t>(2 * d.computeUnits, 1, 1024)};
}

class OpenCLPfSlam final : public pfslam::Kernels {
 public:
  explicit OpenCLPfSlam(const DeviceEntry& entry)
      : device_(std::make_shared<Queue>(contextFor(entry))),
        shapes_(shapesFor(entry)),
        partials_(device_.sharedQueue(), entry.fp64) {
    std::string origin;
    const std::vector<SourceFile> sources =
        programSources({"common/portable.h", "common/philox.h", "pfslam/math.h", "reduce.cl", "pfslam.cl"}, origin);
    const cl_program program = contextFor(entry)->program(sources, origin, defines(entry));
    motion_ = Kernel(program, shapes_.lanes ? "motionLanes" : "motion");
    weight_ = Kernel(program, shapes_.lanes ? "weightLanes" : "weight");
    gather_ = Kernel(program, "gather");
    shift_ = Kernel(program, "shift");
    estimate_ = Kernel(program, "estimate");
    estimateItems_ = estimate_.reductionGroupSize(entry, shapes_.reduceItems, kEstimateTerms * partials_.sumBytes());
    partials_.reserve(shapes_.reduceGroupsMax * kEstimateTerms);
  }

  Device& device() override { return device_; }

 private:
  // The estimate's sum type, and on CPU devices floor by truncation (portable.h says why; the
  // same values, so still cpp's bits).
  std::string defines(const DeviceEntry& entry) const {
    std::string options = partials_.defines();
    if (entry.isCpu()) options += " -DSLAMPERF_FLOOR_BY_TRUNCATION=1";
    return options;
  }

  void runMotion(DeviceImage<float>& particles, const PfMotion& motion, PhiloxKey key, unsigned cycle) override {
    const int count = int(particles.size().x);
    launchLanes(motion_, count, particles.buffer(), count, motion, key, cl_uint(cycle));
  }

  void runUpload(DeviceImage<float2>& beams, const float2* host, int count) override {
    if (count == 0) return;
    Queue& queue = device_.queue();
    check(clEnqueueWriteBuffer(queue.get(), memOf(beams.buffer()), CL_TRUE, 0, size_t(count) * sizeof(float2), host,
                               0, nullptr, queue.event()),
          "clEnqueueWriteBuffer (pfslam upload)");
    queue.enqueued();
  }

  void runWeight(DeviceImage<float>& logWeight, const DeviceImage<float>& particles, const DeviceImage<float2>& beams,
                 int count, const PfGrid& grid) override {
    const int n = int(particles.size().x);
    launchLanes(weight_, n, logWeight.buffer(), particles.buffer(), n, beams.buffer(), count, map_->get(), grid);
  }

  void runDownload(float* host, const DeviceImage<float>& logWeight) override { logWeight.download(host); }

  void runResample(DeviceImage<float>& particles, DeviceImage<float>& logWeight, const std::vector<int>* ancestors,
                   float shift) override {
    const int n = int(particles.size().x);
    if (!ancestors) {
      launchParticles(shift_, n, logWeight.buffer(), n, shift);
      return;
    }
    // The gather cannot work in place (particle i may be another's ancestor), so it writes a
    // second buffer, copied back over the particles on the device.
    if (!resampled_ || resampled_->bytes() != particles.buffer().bytes()) {
      resampled_ = std::make_unique<DeviceBuffer>(device_.sharedQueue(), particles.buffer().bytes());
      ancestors_ = std::make_unique<DeviceBuffer>(device_.sharedQueue(), size_t(n) * sizeof(int));
    }
    ancestors_->write(ancestors->data());
    launchParticles(gather_, n, resampled_->get(), particles.buffer(), ancestors_->get(), logWeight.buffer(), n);
    Queue& queue = device_.queue();
    check(clEnqueueCopyBuffer(queue.get(), resampled_->get(), memOf(particles.buffer()), 0, 0,
                              particles.buffer().bytes(), 0, nullptr, queue.event()),
          "clEnqueueCopyBuffer (pfslam resample)");
    queue.enqueued();
  }

  // Enough groups of estimateItems_ for about 4 particles a work-item, at most reduceGroupsMax;
  // the groups' partials added here in group order.
  EstimateSums runEstimate(const DeviceImage<float>& particles, const DeviceImage<float>& logWeight) override {
    const size_t n = particles.size().x, items = estimateItems_;
    const size_t groups = std::clamp<size_t>((n + 4 * items - 1) / (4 * items), 1, shapes_.reduceGroupsMax);
    estimate_.enqueue<1>(device_.queue(), {groups * items}, {items}, partials_.get(), particles.buffer(),
                         logWeight.buffer(), int(n), Kernel::LocalBytes{items * kEstimateTerms * partials_.sumBytes()});
    return partials_.total<kEstimateTerms>(groups);
  }

  // The device's copy is allocated at the grid's size at the first call (the interface's first call
  // is the whole grid: kernels.cpp); a box of whole rows is one contiguous write, a narrower one a
  // rectangle (clEnqueueWriteBufferRect, the box's rows at the grid's row pitch).
  void runRegionUpload(const HostMap& map, const CellBox& box) override {
    const PfGrid& grid = map.grid;
    const size_t rowBytes = size_t(grid.width) * sizeof(float), bytes = rowBytes * size_t(grid.height);
    if (!map_ || map_->bytes() != bytes) map_ = std::make_unique<DeviceBuffer>(device_.sharedQueue(), bytes);
    if (box.empty()) return;
    Queue& queue = device_.queue();
    if (box.x0 == 0 && box.x1 == grid.width) {
      const size_t offset = rowBytes * size_t(box.y0);
      check(clEnqueueWriteBuffer(queue.get(), map_->get(), CL_TRUE, offset, rowBytes * size_t(box.y1 - box.y0),
                                 map.score.data() + offset / sizeof(float), 0, nullptr, queue.event()),
            "clEnqueueWriteBuffer (pfslam regionUpload)");
    } else {
      const size_t origin[3] = {size_t(box.x0) * sizeof(float), size_t(box.y0), 0};
      const size_t region[3] = {size_t(box.x1 - box.x0) * sizeof(float), size_t(box.y1 - box.y0), 1};
      check(clEnqueueWriteBufferRect(queue.get(), map_->get(), CL_TRUE, origin, origin, region, rowBytes, 0,
                                     rowBytes, 0, map.score.data(), 0, nullptr, queue.event()),
            "clEnqueueWriteBufferRect (pfslam regionUpload)");
    }
    queue.enqueued();
  }

  // A work-item per particle of `count`.
  template <class... Args>
  void launchParticles(Kernel& kernel, int count, const Args&... args) {
    kernel.enqueue<1>(device_.queue(), {size_t(count)}, {shapes_.particles}, args...);
  }
  // motion's and weight's variant: a work-item per particle, or per kLanes of them.
  template <class... Args>
  void launchLanes(Kernel& kernel, int count, const Args&... args) {
    if (!shapes_.lanes) return launchParticles(kernel, count, args...);
    kernel.enqueue<1>(device_.queue(), {(size_t(count) + kLanes - 1) / kLanes}, {shapes_.lanesGroup}, args...);
  }

  OpenCLDevice device_;
  Shapes shapes_;
  PartialSums partials_;  // the estimate's per-group sums
  Kernel motion_, weight_, gather_, shift_, estimate_;
  size_t estimateItems_ = 1;
  std::unique_ptr<DeviceBuffer> map_;  // the copy of the host's score map that weight reads
  std::unique_ptr<DeviceBuffer> resampled_, ancestors_;  // resample's gather: its output, its indices
};

}  // namespace

std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const std::string& device) {
  return std::make_unique<OpenCLPfSlam>(selectDevice(device));
}

std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const ParamSet& params) {
  return makePfSlamKernels(params.has("device") ? params.choice("device") : std::string());
}

}  // namespace slamperf::opencl
