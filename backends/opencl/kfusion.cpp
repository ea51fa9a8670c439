// The KinectFusion kernel set on OpenCL: each Kernels method sets its kernel's arguments and
// enqueues it; nothing here waits for the device except reduce(), whose 32 sums the host-side
// solve needs, and the blocking copies of acquire() and of Buffer::read/write.
#include "opencl/kfusion.h"

#include <algorithm>
#include <array>

#include <fmt/format.h>

#include "kfusion/math.h"
#include "opencl/runtime.h"

namespace slamperf::opencl {
namespace {

using kfusion::DeviceVolume;
using kfusion::RaycastParams;
using kfusion::Reduction;
using kfusion::TrackData;

static_assert(sizeof(TrackData) == 32, "kfusion.cl mirrors TrackData as {int; float; float[6]}");
static_assert(sizeof(Mat4) == sizeof(cl_float16), "a Mat4 argument is a float16");
static_assert(sizeof(float3) == 12, "kfusion.cl reads float3 images as packed float triples");

// Work-group shapes and kernel variants. A CPU runtime (PoCL) runs a work-group as a loop over its
// items and spreads groups over cores: rows of items, enough groups for every core; the kernels
// that matter vectorise a loop within each item (README.md says why). A GPU wants tiles of whole
// warps.
struct Shapes {
  std::array<size_t, 2> image;      // per-pixel kernels
  size_t pixelsPerItem;             // bilateralFilter's and track's pixels per work-item, along x...
  std::array<size_t, 2> strips;     // ... and their work-group shape
  std::array<size_t, 2> integrate;  // integrateRows (y, z) on CPUs, integrateColumns (x, y) on GPUs
  bool integrateByRows;
  // reduceRows (CPUs: a work-item per row, in groups of reduceRowsGroup; the host adds the rows'
  // sums) or reduce (GPUs: groups of reduceItems, a power of two, summing in local memory).
  bool reduceByRows;
  size_t reduceRowsGroup;
  size_t reduceItems;
  size_t reduceGroupsMax;
  // raycastLanes and renderVolumeLanes (CPUs: a work-item marches kRaySegment rays of a row in
  // SIMD lanes, in groups of shape raySegments) or raycast and renderVolume (GPUs: a work-item
  // per ray, in `image` groups).
  bool raycastByLanes;
  std::array<size_t, 2> raySegments;
};

Shapes shapesFor(const DeviceEntry& d) {
  const bool cpu = cpuLayout(d);
  if (cpu)
    return {{64, 1}, 16, {8, 8}, {8, 1}, true, true, 8, 64, std::max<size_t>(4 * d.computeUnits, 1), true, {1, 8}};
  return {{32, 8}, 1,     {32, 8}, {32, 8}, false, false, 1, 256, std::clamp<size_t>(2 * d.computeUnits, 1, 1024),
          false,   {1, 1}};
}

constexpr size_t kRaySegment = 128;  // raycastLanes' rays per work-item (kfusion.cl RAY_SEGMENT)

cl_uint u32(size_t v) { return cl_uint(v); }
cl_uint4 volumeSize(const DeviceVolume& v) {
  const uint3 r = v.geometry().resolution;
  return {{r.x, r.y, r.z, 0}};
}
cl_float4 volumeDim(const DeviceVolume& v) {
  const float3 d = v.geometry().dimension;
  return {{d.x, d.y, d.z, 0}};
}
cl_float4 march(const RaycastParams& p) { return {{p.nearPlane, p.farPlane, p.step, p.largeStep}}; }
cl_float4 float4Of(float3 v) { return {{v.x, v.y, v.z, 0}}; }

class OpenCLKFusion final : public kfusion::Kernels {
 public:
  explicit OpenCLKFusion(const DeviceEntry& entry)
      : device_(std::make_shared<Queue>(contextFor(entry))),
        shapes_(shapesFor(entry)),
        partials_(device_.sharedQueue(), entry.fp64) {
    std::string origin;
    const std::vector<SourceFile> sources = programSources({"common.cl", "kfusion.cl"}, origin);
    const std::string defines =
        fmt::format("-DPIXELS_PER_ITEM={} -DRAY_SEGMENT={} {}", shapes_.pixelsPerItem, kRaySegment, partials_.defines());
    const cl_program program = contextFor(entry)->program(sources, origin, defines);
    mm2meters_ = Kernel(program, "mm2meters");
    bilateralFilter_ = Kernel(program, "bilateralFilter");
    halfSample_ = Kernel(program, "halfSample");
    depth2vertex_ = Kernel(program, "depth2vertex");
    vertex2normal_ = Kernel(program, "vertex2normal");
    track_ = Kernel(program, "track");
    reduce_ = Kernel(program, shapes_.reduceByRows ? "reduceRows" : "reduce");
    integrate_ = Kernel(program, shapes_.integrateByRows ? "integrateRows" : "integrateColumns");
    deepestSample_ = Kernel(program, "deepestSample");
    raycast_ = Kernel(program, shapes_.raycastByLanes ? "raycastLanes" : "raycast");
    renderDepth_ = Kernel(program, "renderDepth");
    renderTrack_ = Kernel(program, "renderTrack");
    renderVolume_ = Kernel(program, shapes_.raycastByLanes ? "renderVolumeLanes" : "renderVolume");

    shapes_.reduceItems =
        reduce_.reductionGroupSize(entry, shapes_.reduceItems, kfusion::kReductionSize * partials_.sumBytes());
    if (!shapes_.reduceByRows) partials_.reserve(shapes_.reduceGroupsMax * kfusion::kReductionSize);
    deepestItems_ = deepestSample_.reductionGroupSize(entry, shapes_.reduceItems, sizeof(cl_uint));
    deepestBits_ = std::make_unique<DeviceBuffer>(device_.sharedQueue(), sizeof(cl_uint));
  }

  Device& device() override { return device_; }

 private:
  void runAcquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) override { out.upload(hostDepthMm); }

  void runMm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) override {
    launchImage(mm2meters_, out.size(), out.buffer(), out.size().x, out.size().y, in.buffer(), in.size().x,
                u32(ratio));
  }

  void runBilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in, const std::vector<float>& gaussian,
                          float eDelta, int radius) override {
    if (!taps_ || taps_->bytes() != gaussian.size() * sizeof(float) || tapsHost_ != gaussian) {
      taps_ = std::make_unique<DeviceBuffer>(device_.sharedQueue(), gaussian.size() * sizeof(float));
      taps_->write(gaussian.data());
      tapsHost_ = gaussian;
    }
    launchStrips(bilateralFilter_, out.size(), out.buffer(), in.buffer(), out.size().x, out.size().y, taps_->get(),
                 eDelta, radius);
  }

  void runHalfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta, int radius) override {
    launchImage(halfSample_, out.size(), out.buffer(), out.size().x, out.size().y, in.buffer(), in.size().x,
                in.size().y, eDelta, radius);
  }

  void runDepth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth, const Mat4& invK) override {
    launchImage(depth2vertex_, vertex.size(), vertex.buffer(), depth.buffer(), vertex.size().x, vertex.size().y,
                invK);
  }

  void runVertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) override {
    launchImage(vertex2normal_, normal.size(), normal.buffer(), vertex.buffer(), vertex.size().x, vertex.size().y);
  }

  void runTrack(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex, const DeviceImage<float3>& inNormal,
                const DeviceImage<float3>& refVertex, const DeviceImage<float3>& refNormal, const Mat4& Ttrack,
                const Mat4& view, float distThreshold, float normalThreshold) override {
    launchStrips(track_, out.size(), out.buffer(), out.size().x, out.size().y, inVertex.buffer(), inNormal.buffer(),
                 inVertex.size().x, refVertex.buffer(), refNormal.buffer(), refVertex.size().x, refVertex.size().y,
                 Ttrack, view, distThreshold, normalThreshold);
  }

  // Partial sums on the device (in double where the device has it): per row (CPUs) or per
  // work-group (GPUs); one read of them; their sum in double here, in order.
  Reduction runReduce(const DeviceImage<TrackData>& in, uint2 size) override {
    Queue& queue = device_.queue();
    size_t groups;  // the number of partials
    if (shapes_.reduceByRows) {
      groups = size.y;
      partials_.reserve(groups * kfusion::kReductionSize);
      reduce_.enqueue<1>(queue, {size.y}, {shapes_.reduceRowsGroup}, partials_.get(), in.buffer(), size.x, size.y,
                         in.size().x);
    } else {
      const size_t count = size_t(size.x) * size.y, items = shapes_.reduceItems;
      groups = std::clamp<size_t>((count + 4 * items - 1) / (4 * items), 1, shapes_.reduceGroupsMax);
      reduce_.enqueue<1>(queue, {groups * items}, {items}, partials_.get(), in.buffer(), size.x, size.y, in.size().x,
                         Kernel::LocalBytes{items * kfusion::kReductionSize * partials_.sumBytes()});
    }
    const std::array<double, kfusion::kReductionSize> total = partials_.total<kfusion::kReductionSize>(groups);
    Reduction result;
    for (int i = 0; i < kfusion::kReductionSize; ++i) result[i] = float(total[i]);
    return result;
  }

  void runInitVolume(DeviceVolume& volume) override {
    const short2 empty = kfusion::emptyVoxel();
    Queue& queue = device_.queue();
    check(clEnqueueFillBuffer(queue.get(), memOf(volume.buffer()), &empty, sizeof empty, 0,
                              volume.buffer().bytes(), 0, nullptr, queue.event()),
          "clEnqueueFillBuffer (initVolume)");
    queue.enqueued();
  }

  // Rows (CPU devices) skip the voxels beyond the deepest sample + mu, as the CPU backends do,
  // so they need that sample first; the depth image stays on the device. Columns (GPUs) visit
  // every voxel.
  void runIntegrate(DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack, const Mat4& K,
                    float mu, float maxWeight) override {
    Queue& queue = device_.queue();
    const uint3 r = volume.geometry().resolution;
    if (shapes_.integrateByRows) {
      const cl_uint zero = 0;
      check(clEnqueueFillBuffer(queue.get(), deepestBits_->get(), &zero, sizeof zero, 0, sizeof zero, 0,
                                nullptr, queue.event()),
            "clEnqueueFillBuffer (integrate's deepest sample)");
      queue.enqueued();
      const size_t count = depth.count(), items = deepestItems_;
      const size_t groups =
          std::clamp<size_t>((count + 4 * items - 1) / (4 * items), 1, shapes_.reduceGroupsMax);
      deepestSample_.enqueue<1>(queue, {groups * items}, {items}, deepestBits_->get(), depth.buffer(), u32(count),
                                Kernel::LocalBytes{items * sizeof(cl_uint)});
      integrate_.enqueue<2>(queue, {r.y, r.z}, shapes_.integrate, volume.buffer(), volumeSize(volume),
                            volumeDim(volume), depth.buffer(), depth.size().x, depth.size().y, invTrack, K, mu,
                            maxWeight, deepestBits_->get());
    } else {
      integrate_.enqueue<2>(queue, {r.x, r.y}, shapes_.integrate, volume.buffer(), volumeSize(volume),
                            volumeDim(volume), depth.buffer(), depth.size().x, depth.size().y, invTrack, K, mu,
                            maxWeight);
    }
  }

  void runRaycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal, const DeviceVolume& volume,
                  const Mat4& view, const RaycastParams& params) override {
    launchRays(raycast_, vertex.size(), vertex.buffer(), normal.buffer(), vertex.size().x, vertex.size().y,
               volume.buffer(), volumeSize(volume), volumeDim(volume), view, march(params), params.mu);
  }

  void runRenderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane,
                      float farPlane) override {
    launchImage(renderDepth_, out.size(), out.buffer(), depth.buffer(), out.size().x, out.size().y, nearPlane,
                farPlane);
  }

  void runRenderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data) override {
    launchImage(renderTrack_, out.size(), out.buffer(), data.buffer(), out.size().x, out.size().y);
  }

  void runRenderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
                       const RaycastParams& params, float3 light, float3 ambient) override {
    launchRays(renderVolume_, out.size(), out.buffer(), out.size().x, out.size().y, volume.buffer(),
               volumeSize(volume), volumeDim(volume), view, march(params), params.mu, float4Of(light),
               float4Of(ambient));
  }

  // A work-item per pixel of an image of `size`, with these arguments.
  template <class... Args>
  void launchImage(Kernel& kernel, uint2 size, const Args&... args) {
    kernel.enqueue<2>(device_.queue(), {size.x, size.y}, shapes_.image, args...);
  }

  // For the ray-casting kernels: a ray per work-item, or kRaySegment of them (raycastByLanes).
  template <class... Args>
  void launchRays(Kernel& kernel, uint2 size, const Args&... args) {
    if (!shapes_.raycastByLanes) return launchImage(kernel, size, args...);
    kernel.enqueue<2>(device_.queue(), {(size.x + kRaySegment - 1) / kRaySegment, size.y}, shapes_.raySegments,
                      args...);
  }

  // For the kernels whose work-items take pixelsPerItem neighbouring pixels of a row.
  template <class... Args>
  void launchStrips(Kernel& kernel, uint2 size, const Args&... args) {
    kernel.enqueue<2>(device_.queue(), {(size.x + shapes_.pixelsPerItem - 1) / shapes_.pixelsPerItem, size.y},
                      shapes_.strips, args...);
  }

  OpenCLDevice device_;
  Shapes shapes_;
  Kernel mm2meters_, bilateralFilter_, halfSample_, depth2vertex_, vertex2normal_, track_, reduce_,
      integrate_, deepestSample_, raycast_, renderDepth_, renderTrack_, renderVolume_;
  std::unique_ptr<DeviceBuffer> taps_;  // the bilateral filter's Gaussian, uploaded when it changes
  std::vector<float> tapsHost_;
  PartialSums partials_;  // the reduction's per-row or per-group sums
  std::unique_ptr<DeviceBuffer> deepestBits_;  // integrateRows' deepest depth sample, as float bits
  size_t deepestItems_ = 1;                    // deepestSample's work-group size, a power of two
};

}  // namespace

BackendStatus status() {
  const Enumeration& e = enumerate();
  if (e.devices.empty()) return {"opencl", false, e.problem};
  const DeviceEntry& d = selectDevice("");
  std::string detail = fmt::format("device {}: {}", d.index, d.summary());
  if (e.devices.size() > 1)
    detail += fmt::format("; {} devices in all, the device parameter picks one", e.devices.size());
  BackendStatus s{"opencl", true, detail};
  s.gpu = d.isGpu();  // so that PoCL alone does not make opencl the default backend
  return s;
}

std::vector<std::string> describeDevices() {
  const Enumeration& e = enumerate();
  if (e.devices.empty()) return {"opencl: " + e.problem};
  const int chosen = selectDevice("").index;
  std::vector<std::string> lines;
  cl_platform_id platform = nullptr;
  int platformIndex = -1;
  for (const DeviceEntry& d : e.devices) {
    if (d.platform != platform) {
      platform = d.platform;
      ++platformIndex;
      lines.push_back(fmt::format("opencl platform {}: {} ({}), {}", platformIndex, d.platformName,
                                  d.platformVersion, d.platformVendor));
    }
    lines.push_back(fmt::format(
        "  device {}: {} ({}): {} compute units, {:.1f} GiB global memory, {} KiB local, {}, "
        "driver {}, {}{}",
        d.index, d.name, d.typeName(), d.computeUnits, double(d.globalMemory) / double(1ull << 30),
        d.localMemory / 1024, d.openclC, d.driverVersion, d.divideSqrt(),
        d.index == chosen ? "  [default]" : ""));
  }
  for (const std::string& p : e.platformsWithoutDevices)
    lines.push_back("opencl platform without devices: " + p);
  return lines;
}

std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const std::string& device) {
  return std::make_unique<OpenCLKFusion>(selectDevice(device));
}

std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const ParamSet& params) {
  return makeKFusionKernels(params.has("device") ? params.choice("device") : std::string());
}

}  // namespace slamperf::opencl
