// The CUDA implementation of kfusion::Kernels (host side, internal to the backend): launches the
// matching kernel of launch.h on the backend's stream for each call (whose arguments the interface
// has checked), and moves to the host only what the interface returns (the reduction). Buffers it
// needs itself (the reduction's scratch, the pinned staging of acquire) are allocated once, when
// it is made.
#pragma once

#include <memory>
#include <string>

#include "cuda/device.h"
#include "cuda/kfusion.h"
#include "cuda/launch.h"
#include "kfusion/kernels.h"

namespace slamperf::cuda {

class CudaKFusionKernels final : public kfusion::Kernels {
 public:
  // options.device and options.fusedMultiplyAdd have chosen `device` and `table`.
  CudaKFusionKernels(int device, const KernelTable& table, const Options& options);
  ~CudaKFusionKernels() override;

  Device& device() override { return *device_; }
  // A DeviceIcp (icp.h) in the configured mode; none for IcpMode::host.
  std::unique_ptr<kfusion::FrameTracker> makeFrameTracker(const kfusion::IcpProblem& problem) override;

  // For the device ICP (icp.h), which queues its kernels on the same stream with the same scratch.
  const KernelTable& table() const { return table_; }
  const std::shared_ptr<const Context>& context() const { return context_; }
  const ReduceScratch& scratch() const { return scratch_; }

 private:
  void runAcquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) override;
  void runMm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) override;
  void runBilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in, const std::vector<float>& gaussian,
                          float eDelta, int radius) override;
  void runHalfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta, int radius) override;
  void runDepth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth, const Mat4& invK) override;
  void runVertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) override;
  void runTrack(DeviceImage<kfusion::TrackData>& out, const DeviceImage<float3>& inVertex,
                const DeviceImage<float3>& inNormal, const DeviceImage<float3>& refVertex,
                const DeviceImage<float3>& refNormal, const Mat4& Ttrack, const Mat4& view, float distThreshold,
                float normalThreshold) override;
  kfusion::Reduction runReduce(const DeviceImage<kfusion::TrackData>& in, uint2 size) override;
  void runInitVolume(kfusion::DeviceVolume& volume) override;
  void runIntegrate(kfusion::DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack,
                    const Mat4& K, float mu, float maxWeight) override;
  void runRaycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal, const kfusion::DeviceVolume& volume,
                  const Mat4& view, const kfusion::RaycastParams& params) override;
  void runRenderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane,
                      float farPlane) override;
  void runRenderTrack(DeviceImage<uchar4>& out, const DeviceImage<kfusion::TrackData>& data) override;
  void runRenderVolume(DeviceImage<uchar4>& out, const kfusion::DeviceVolume& volume, const Mat4& view,
                       const kfusion::RaycastParams& params, float3 light, float3 ambient) override;

  std::shared_ptr<const Context> context_;
  const KernelTable& table_;
  Options options_;
  std::unique_ptr<CudaDevice> device_;
  DeviceMemory partials_, ticket_, result_, deepest_;
  ReduceScratch scratch_{};
  PinnedMemory resultHost_;
  PinnedMemory staging_;  // acquire's host copy, page-locked so the upload is one DMA
  rt::Event stagingFree_ = nullptr;
  bool stagingInUse_ = false;
};

// A view of a backend volume for the kernels (deviceView of images is in cuda/device.h).
kfusion::VolumeView deviceView(const kfusion::DeviceVolume& volume);

}  // namespace slamperf::cuda
