// The CUDA backend's KinectFusion kernels, host side: argument checks and launches (kernels.cuh
// holds the kernels). The checks reject only what would make a kernel read or write outside an
// image; the CPU loops have the same preconditions, unchecked.
#include "cuda/kfusion.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "cuda/icp.h"
#include "cuda/kfusion_kernels.h"

#ifndef SLAMPERF_CUDA_ARCHITECTURES
#define SLAMPERF_CUDA_ARCHITECTURES "unknown"
#endif

namespace slamperf::cuda {

using kfusion::DeviceVolume;
using kfusion::Reduction;
using kfusion::TrackData;

const char* compiledArchitectures() { return SLAMPERF_CUDA_ARCHITECTURES; }

kfusion::VolumeView deviceView(const DeviceVolume& volume) {
  const kfusion::VolumeGeometry& g = volume.geometry();
  return {static_cast<short2*>(deviceAddress(volume.buffer())), g.resolution, g.dimension};
}

namespace {

std::vector<std::string> kernelNames() {
  std::vector<std::string> names;
  for (const kfusion::KernelInfo& k : kfusion::kKernels) names.push_back(k.name);
  return names;
}

// An argument the kernel cannot run with, as an Error naming the kernel.
template <class... Args>
void require(bool condition, const char* kernel, fmt::format_string<Args...> message, Args&&... args) {
  if (!condition)
    throw Error(fmt::format("cuda {}: {}", kernel, fmt::format(message, std::forward<Args>(args)...)));
}

bool within(uint2 inner, uint2 outer) { return inner.x <= outer.x && inner.y <= outer.y; }

}  // namespace

CudaKFusionKernels::CudaKFusionKernels(int device, const KernelTable& table, const Options& options)
    : context_(std::make_shared<Context>(device)), table_(table), options_(options) {
  require(options.uploadChunks >= 1, "acquire", "{} upload chunks (must be at least 1)", options.uploadChunks);
  const rt::DeviceProperties& p = context_->properties();
  try {
    rt::checkLaunch(table.probe(),
                    fmt::format("loading the kernels on device {} ({})", device, describeDevice(p)));
  } catch (const Error& e) {
    throw Error(
        fmt::format("backend 'cuda': {}; this build is for sm_{}: reconfigure with "
                    "-DCMAKE_CUDA_ARCHITECTURES={}{}",
                    e.what(), compiledArchitectures(), p.major, p.minor));
  }
  device_ = std::make_unique<CudaDevice>(context_, kernelNames(), table.variant);
  partials_ = DeviceMemory(context_, sizeof(double) * kMaxReduceBlocks * kfusion::kReductionSize, "reduce");
  ticket_ = DeviceMemory(context_, sizeof(unsigned), "reduce");
  result_ = DeviceMemory(context_, sizeof(Reduction), "reduce");
  deepest_ = DeviceMemory(context_, sizeof(float), "integrate");
  resultHost_ = PinnedMemory(context_, sizeof(Reduction), "reduce");
  scratch_ = {partials_.as<double>(), ticket_.as<unsigned>(), result_.as<float>(), deepest_.as<float>()};
  rt::fillBytes(ticket_.get(), 0, sizeof(unsigned), context_->stream(), "reduce");
  stagingFree_ = rt::createEvent(false, "acquire");
  context_->synchronize("setting up the cuda backend");
}

CudaKFusionKernels::~CudaKFusionKernels() {
  if (rt::tryUseDevice(context_->device())) rt::destroyEvent(stagingFree_);
}

void CudaKFusionKernels::acquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) {
  const size_t bytes = out.buffer().bytes();
  if (bytes == 0) return;
  context_->makeCurrent();
  uint16_t* target = devicePointer(out);
  // The previous frame's upload may still be reading the staging buffer.
  if (stagingInUse_) rt::waitFor(stagingFree_, "acquire");
  if (staging_.bytes() < bytes) staging_ = PinnedMemory(context_, bytes, "acquire");
  // In chunks, so that each chunk's DMA overlaps the host's copy of the next (at 640x480 the two
  // took about as long as each other, one after the other: some 90 us on an H100 machine).
  const size_t chunks = size_t(options_.uploadChunks);
  const size_t chunk = (bytes + chunks - 1) / chunks;
  auto* staged = static_cast<unsigned char*>(staging_.get());
  const auto* source = reinterpret_cast<const unsigned char*>(hostDepthMm);
  for (size_t offset = 0; offset < bytes; offset += chunk) {
    const size_t n = std::min(chunk, bytes - offset);
    std::memcpy(staged + offset, source + offset, n);
    rt::copyToDevice(reinterpret_cast<unsigned char*>(target) + offset, staged + offset, n, context_->stream(),
                     "acquire");
  }
  rt::record(stagingFree_, context_->stream(), "acquire");
  stagingInUse_ = true;
}

void CudaKFusionKernels::mm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) {
  const uint2 o = out.size(), i = in.size();
  require(ratio >= 1, "mm2meters", "ratio {} (must be at least 1)", ratio);
  require(o.x == 0 || o.y == 0 || ((o.x - 1) * unsigned(ratio) < i.x && (o.y - 1) * unsigned(ratio) < i.y),
          "mm2meters", "output {}x{} at ratio {} reads outside the input {}x{}", o.x, o.y, ratio, i.x, i.y);
  context_->makeCurrent();
  rt::checkLaunch(table_.mm2meters(context_->stream(), deviceView(out), deviceView(in), ratio), "mm2meters");
}

void CudaKFusionKernels::bilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in,
                                         const std::vector<float>& gaussian, float eDelta, int radius) {
  require(radius >= 0 && 2 * radius + 1 <= kMaxBilateralTaps, "bilateralFilter", "radius {} (at most {})",
          radius, (kMaxBilateralTaps - 1) / 2);
  require(gaussian.size() == size_t(2 * radius + 1), "bilateralFilter", "{} taps for radius {} (need {})",
          gaussian.size(), radius, 2 * radius + 1);
  require(within(out.size(), in.size()), "bilateralFilter", "output larger than the input");
  BilateralTaps taps{};
  std::copy(gaussian.begin(), gaussian.end(), taps.tap);
  context_->makeCurrent();
  rt::checkLaunch(
      table_.bilateralFilter(context_->stream(), deviceView(out), deviceView(in), taps, eDelta, radius),
      "bilateralFilter");
}

void CudaKFusionKernels::halfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta,
                                    int radius) {
  // Pixel (x, y) reads (2x, 2y) unclamped.
  const uint2 o = out.size(), i = in.size();
  require(o.x == 0 || o.y == 0 || (2 * (o.x - 1) < i.x && 2 * (o.y - 1) < i.y), "halfSample",
          "output {}x{} is more than half the input {}x{}", o.x, o.y, i.x, i.y);
  context_->makeCurrent();
  rt::checkLaunch(table_.halfSample(context_->stream(), deviceView(out), deviceView(in), eDelta, radius),
                  "halfSample");
}

void CudaKFusionKernels::depth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth,
                                      const Mat4& invK) {
  require(within(vertex.size(), depth.size()), "depth2vertex", "output larger than the depth image");
  context_->makeCurrent();
  rt::checkLaunch(
      table_.depth2vertex(context_->stream(), deviceView(vertex), deviceView(depth), plainMatrix(invK)),
      "depth2vertex");
}

void CudaKFusionKernels::vertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) {
  require(within(normal.size(), vertex.size()), "vertex2normal", "output larger than the vertex image");
  context_->makeCurrent();
  rt::checkLaunch(table_.vertex2normal(context_->stream(), deviceView(normal), deviceView(vertex)),
                  "vertex2normal");
}

void CudaKFusionKernels::track(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex,
                               const DeviceImage<float3>& inNormal, const DeviceImage<float3>& refVertex,
                               const DeviceImage<float3>& refNormal, const Mat4& Ttrack, const Mat4& view,
                               float distThreshold, float normalThreshold) {
  require(within(out.size(), inVertex.size()) && within(out.size(), inNormal.size()), "track",
          "output larger than the input images");
  require(within(refVertex.size(), refNormal.size()), "track", "reference normals smaller than its vertices");
  context_->makeCurrent();
  rt::checkLaunch(table_.track(context_->stream(), deviceView(out), deviceView(inVertex),
                               deviceView(inNormal), deviceView(refVertex), deviceView(refNormal),
                               plainMatrix(Ttrack), plainMatrix(view), distThreshold, normalThreshold),
                  "track");
}

Reduction CudaKFusionKernels::reduce(const DeviceImage<TrackData>& in, uint2 size) {
  require(within(size, in.size()), "reduce", "{}x{} rows of a {}x{} image", size.x, size.y, in.size().x,
          in.size().y);
  Reduction result{};
  if (size.x == 0 || size.y == 0) return result;
  context_->makeCurrent();
  rt::checkLaunch(table_.reduce(context_->stream(), deviceView(in), size, scratch_), "reduce");
  // The only copy to the host in an ICP iteration: 32 floats.
  rt::copyToHost(resultHost_.get(), scratch_.result, sizeof(Reduction), context_->stream(), "reduce");
  context_->synchronize("reduce");
  std::memcpy(result.data(), resultHost_.get(), sizeof result);
  return result;
}

void CudaKFusionKernels::initVolume(DeviceVolume& volume) {
  context_->makeCurrent();
  rt::checkLaunch(table_.initVolume(context_->stream(), deviceView(volume)), "initVolume");
}

void CudaKFusionKernels::integrate(DeviceVolume& volume, const DeviceImage<float>& depth,
                                   const Mat4& invTrack, const Mat4& K, float mu, float maxWeight) {
  require(DeviceVolume::voxels(volume.geometry()) <= 0xffffffffu, "integrate",
          "{} voxels (the kernel indexes voxels in 32 bits)", DeviceVolume::voxels(volume.geometry()));
  context_->makeCurrent();
  rt::checkLaunch(table_.integrate(context_->stream(), deviceView(volume), deviceView(depth), plainMatrix(invTrack),
                                   plainMatrix(K), mu, maxWeight, scratch_,
                                   options_.integrate == IntegrateMode::sweep),
                  "integrate");
}

void CudaKFusionKernels::raycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal,
                                 const DeviceVolume& volume, const Mat4& view,
                                 const kfusion::RaycastParams& params) {
  require(within(vertex.size(), normal.size()), "raycast", "normal image smaller than the vertex image");
  context_->makeCurrent();
  rt::checkLaunch(table_.raycast(context_->stream(), deviceView(vertex), deviceView(normal),
                                 deviceView(volume), plainMatrix(view), params),
                  "raycast");
}

void CudaKFusionKernels::renderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth,
                                     float nearPlane, float farPlane) {
  require(within(out.size(), depth.size()), "renderDepth", "output larger than the depth image");
  context_->makeCurrent();
  rt::checkLaunch(
      table_.renderDepth(context_->stream(), deviceView(out), deviceView(depth), nearPlane, farPlane),
      "renderDepth");
}

void CudaKFusionKernels::renderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data) {
  require(within(out.size(), data.size()), "renderTrack", "output larger than the track image");
  context_->makeCurrent();
  rt::checkLaunch(table_.renderTrack(context_->stream(), deviceView(out), deviceView(data)), "renderTrack");
}

void CudaKFusionKernels::renderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
                                      const kfusion::RaycastParams& params, float3 light, float3 ambient) {
  context_->makeCurrent();
  rt::checkLaunch(table_.renderVolume(context_->stream(), deviceView(out), deviceView(volume),
                                      plainMatrix(view), params, light, ambient),
                  "renderVolume");
}

std::unique_ptr<kfusion::FrameTracker> CudaKFusionKernels::makeFrameTracker(const kfusion::IcpProblem& problem) {
  const IcpMode icp = options_.icp;
  if (icp == IcpMode::host) return nullptr;
  const IcpLaunch launch = icp == IcpMode::persistent                         ? IcpLaunch::persistent
                           : icp == IcpMode::fused || icp == IcpMode::fusedGraph ? IcpLaunch::fused
                                                                                   : IcpLaunch::trackThenReduce;
  const bool graph = icp == IcpMode::graph || icp == IcpMode::fusedGraph;
  return std::make_unique<DeviceIcp>(*this, problem, IcpOptions{launch, graph});
}

// ---- making one ---------------------------------------------------------------------------------------

std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const Options& options) {
  const int device = selectDevice(options.device);
  return std::make_unique<CudaKFusionKernels>(device, options.fusedMultiplyAdd ? fusedKernels() : exactKernels(),
                                              options);
}

namespace {

// A choice parameter into its enum (the choices are `names`, in the enum's order), when the set
// declares it; ParamSet has already refused any other value.
template <class Mode, size_t N>
void readMode(const ParamSet& params, const char* key, const char* const (&names)[N], Mode& mode) {
  if (!params.has(key)) return;
  const std::string& chosen = params.choice(key);
  for (size_t i = 0; i < N; ++i)
    if (chosen == names[i]) mode = Mode(i);
}

}  // namespace

std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const ParamSet& params) {
  Options options;
  if (params.has("device")) options.device = params.text("device");
  if (params.has("cuda.fmad")) options.fusedMultiplyAdd = params.boolean("cuda.fmad");
  readMode(params, "cuda.icp", kIcpModeNames, options.icp);
  readMode(params, "cuda.integrate", kIntegrateModeNames, options.integrate);
  return makeKFusionKernels(options);
}

}  // namespace slamperf::cuda
