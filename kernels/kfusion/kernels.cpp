// The KinectFusion interface's argument checks, made here once for every backend, before the
// backend's run<Kernel>. The kernels index images without bounds checks, and the backends' kernels
// agree only where the images' sizes do: a kernel that maps pixels to pixels takes images of one
// size (the OpenCL kernels index its images with one width; with a smaller output the CPU, CUDA
// and OpenCL bilateral filters clamped to different edges), mm2meters and halfSample read inside
// their input, reduce sums rows inside its image.
#include "kfusion/kernels.h"

#include <cstdint>

#include "common/checks.h"

namespace slamperf::kfusion {
namespace {

const SetChecks<decltype(kKernels)> checks{"kfusion", kKernels};

// Whether an output of size `out` whose pixel (x, y) reads input pixel (x step, y step) reads
// inside an input of size `in`.
bool readsInside(uint2 out, uint64_t step, uint2 in) {
  return isEmpty(out) || ((out.x - 1) * step < in.x && (out.y - 1) * step < in.y);
}

}  // namespace

void Kernels::acquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) { runAcquire(out, hostDepthMm); }

void Kernels::mm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) {
  checks.require(ratio >= 1, kMm2meters, "ratio {} (must be at least 1)", ratio);
  checks.require(readsInside(out.size(), uint64_t(ratio), in.size()), kMm2meters,
          "output {} at ratio {} reads outside the input {}", sizeText(out.size()), ratio, sizeText(in.size()));
  runMm2meters(out, in, ratio);
}

void Kernels::bilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in,
                              const std::vector<float>& gaussian, float eDelta, int radius) {
  checks.require(radius >= 0 && radius <= kMaxBilateralRadius, kBilateralFilter, "radius {} (0 to {})", radius,
          kMaxBilateralRadius);
  checks.require(gaussian.size() == size_t(2 * radius + 1), kBilateralFilter, "{} taps for radius {} (need {})",
          gaussian.size(), radius, 2 * radius + 1);
  checks.requireSameSize(kBilateralFilter, "output", out.size(), "input", in.size());
  runBilateralFilter(out, in, gaussian, eDelta, radius);
}

void Kernels::halfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta, int radius) {
  // The neighbours of (2x, 2y) are clamped, (2x, 2y) itself is not.
  checks.require(readsInside(out.size(), 2, in.size()), kHalfSample, "output {} is more than half the input {}",
          sizeText(out.size()), sizeText(in.size()));
  runHalfSample(out, in, eDelta, radius);
}

void Kernels::depth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth, const Mat4& invK) {
  checks.requireSameSize(kDepth2vertex, "output", vertex.size(), "depth image", depth.size());
  runDepth2vertex(vertex, depth, invK);
}

void Kernels::vertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) {
  checks.requireSameSize(kVertex2normal, "output", normal.size(), "vertex image", vertex.size());
  runVertex2normal(normal, vertex);
}

void Kernels::track(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex,
                    const DeviceImage<float3>& inNormal, const DeviceImage<float3>& refVertex,
                    const DeviceImage<float3>& refNormal, const Mat4& Ttrack, const Mat4& view, float distThreshold,
                    float normalThreshold) {
  checks.requireSameSize(kTrack, "input vertices", inVertex.size(), "output", out.size());
  checks.requireSameSize(kTrack, "input normals", inNormal.size(), "output", out.size());
  // The reference may have any size (a pyramid level tracks against the full-size raycast).
  checks.requireSameSize(kTrack, "reference normals", refNormal.size(), "reference vertices", refVertex.size());
  runTrack(out, inVertex, inNormal, refVertex, refNormal, Ttrack, view, distThreshold, normalThreshold);
}

Reduction Kernels::reduce(const DeviceImage<TrackData>& in, uint2 size) {
  checks.require(fitsIn(size, in.size()), kReduce, "{} rows of the {} image", sizeText(size), sizeText(in.size()));
  return runReduce(in, size);
}

void Kernels::initVolume(DeviceVolume& volume) { runInitVolume(volume); }

void Kernels::integrate(DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack, const Mat4& K,
                        float mu, float maxWeight) {
  // A voxel projects into the depth image only where it lies inside: any sizes go together.
  runIntegrate(volume, depth, invTrack, K, mu, maxWeight);
}

void Kernels::raycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal, const DeviceVolume& volume,
                      const Mat4& view, const RaycastParams& params) {
  checks.requireSameSize(kRaycast, "normal image", normal.size(), "vertex image", vertex.size());
  runRaycast(vertex, normal, volume, view, params);
}

void Kernels::renderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane,
                          float farPlane) {
  checks.requireSameSize(kRenderDepth, "output", out.size(), "depth image", depth.size());
  runRenderDepth(out, depth, nearPlane, farPlane);
}

void Kernels::renderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data) {
  checks.requireSameSize(kRenderTrack, "output", out.size(), "track image", data.size());
  runRenderTrack(out, data);
}

void Kernels::renderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
                           const RaycastParams& params, float3 light, float3 ambient) {
  runRenderVolume(out, volume, view, params, light, ambient);
}

}  // namespace slamperf::kfusion
