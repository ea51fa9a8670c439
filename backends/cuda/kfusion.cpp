// The CUDA backend's KinectFusion kernels, host side: launches (kernels.cuh holds the kernels) of
// calls that kfusion::Kernels has checked, and the checks of this backend's own limits.
#include "cuda/kfusion.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "common/checks.h"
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

// A limit of this backend, as an Error naming the kernel.
template <class... Args>
void require(bool condition, const char* kernel, fmt::format_string<Args...> message, Args&&... args) {
  requireArgument(condition, "cuda", kernel, message, std::forward<Args>(args)...);
}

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
  device_ = std::make_unique<CudaDevice>(context_, kernelNames(kfusion::kKernels), table.variant);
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

void CudaKFusionKernels::runAcquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) {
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

void CudaKFusionKernels::runMm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) {
  context_->makeCurrent();
  rt::checkLaunch(table_.mm2meters(context_->stream(), deviceView(out), deviceView(in), ratio), "mm2meters");
}

void CudaKFusionKernels::runBilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in,
                                            const std::vector<float>& gaussian, float eDelta, int radius) {
  BilateralTaps taps{};
  std::copy(gaussian.begin(), gaussian.end(), taps.tap);
  context_->makeCurrent();
  rt::checkLaunch(
      table_.bilateralFilter(context_->stream(), deviceView(out), deviceView(in), taps, eDelta, radius),
      "bilateralFilter");
}

void CudaKFusionKernels::runHalfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta,
                                       int radius) {
  context_->makeCurrent();
  rt::checkLaunch(table_.halfSample(context_->stream(), deviceView(out), deviceView(in), eDelta, radius),
                  "halfSample");
}

void CudaKFusionKernels::runDepth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth,
                                         const Mat4& invK) {
  context_->makeCurrent();
  rt::checkLaunch(
      table_.depth2vertex(context_->stream(), deviceView(vertex), deviceView(depth), plainMatrix(invK)),
      "depth2vertex");
}

void CudaKFusionKernels::runVertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) {
  context_->makeCurrent();
  rt::checkLaunch(table_.vertex2normal(context_->stream(), deviceView(normal), deviceView(vertex)),
                  "vertex2normal");
}

void CudaKFusionKernels::runTrack(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex,
                                  const DeviceImage<float3>& inNormal, const DeviceImage<float3>& refVertex,
                                  const DeviceImage<float3>& refNormal, const Mat4& Ttrack, const Mat4& view,
                                  float distThreshold, float normalThreshold) {
  context_->makeCurrent();
  rt::checkLaunch(table_.track(context_->stream(), deviceView(out), deviceView(inVertex),
                               deviceView(inNormal), deviceView(refVertex), deviceView(refNormal),
                               plainMatrix(Ttrack), plainMatrix(view), distThreshold, normalThreshold),
                  "track");
}

Reduction CudaKFusionKernels::runReduce(const DeviceImage<TrackData>& in, uint2 size) {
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

void CudaKFusionKernels::runInitVolume(DeviceVolume& volume) {
  context_->makeCurrent();
  rt::checkLaunch(table_.initVolume(context_->stream(), deviceView(volume)), "initVolume");
}

void CudaKFusionKernels::runIntegrate(DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack,
                                      const Mat4& K, float mu, float maxWeight) {
  require(DeviceVolume::voxels(volume.geometry()) <= 0xffffffffu, "integrate",
          "{} voxels (the kernel indexes voxels in 32 bits)", DeviceVolume::voxels(volume.geometry()));
  context_->makeCurrent();
  rt::checkLaunch(table_.integrate(context_->stream(), deviceView(volume), deviceView(depth), plainMatrix(invTrack),
                                   plainMatrix(K), mu, maxWeight, scratch_,
                                   options_.integrate == IntegrateMode::sweep),
                  "integrate");
}

void CudaKFusionKernels::runRaycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal,
                                    const DeviceVolume& volume, const Mat4& view,
                                    const kfusion::RaycastParams& params) {
  context_->makeCurrent();
  rt::checkLaunch(table_.raycast(context_->stream(), deviceView(vertex), deviceView(normal),
                                 deviceView(volume), plainMatrix(view), params),
                  "raycast");
}

void CudaKFusionKernels::runRenderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane,
                                        float farPlane) {
  context_->makeCurrent();
  rt::checkLaunch(
      table_.renderDepth(context_->stream(), deviceView(out), deviceView(depth), nearPlane, farPlane),
      "renderDepth");
}

void CudaKFusionKernels::runRenderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data) {
  context_->makeCurrent();
  rt::checkLaunch(table_.renderTrack(context_->stream(), deviceView(out), deviceView(data)), "renderTrack");
}

void CudaKFusionKernels::runRenderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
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
