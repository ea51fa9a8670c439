// The KinectFusion kernel set: what each kernel computes, as one interface every backend
// implements. Semantics follow SLAMBench's KFusion; the per-element math is in math.h.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "common/device.h"
#include "common/types.h"

namespace slamperf::kfusion {

enum Kernel : int {
  kAcquire,
  kMm2meters,
  kBilateralFilter,
  kHalfSample,
  kDepth2vertex,
  kVertex2normal,
  kTrack,
  kReduce,
  kSolve,
  kIntegrate,
  kRaycast,
  kRenderDepth,
  kRenderTrack,
  kRenderVolume,
  kKernelCount
};

// Pipeline stages, for stage totals in reports.
enum Stage : int { kPreprocessing, kTracking, kIntegration, kRaycasting, kRendering, kStageCount };

struct KernelInfo {
  const char* name;
  Stage stage;
};

inline constexpr std::array<KernelInfo, kKernelCount> kKernels = {{
    {"acquire", kPreprocessing},      {"mm2meters", kPreprocessing}, {"bilateralFilter", kPreprocessing},
    {"halfSample", kPreprocessing},   {"depth2vertex", kTracking},   {"vertex2normal", kTracking},
    {"track", kTracking},             {"reduce", kTracking},         {"solve", kTracking},
    {"integrate", kIntegration},      {"raycast", kRaycasting},      {"renderDepth", kRendering},
    {"renderTrack", kRendering},      {"renderVolume", kRendering},
}};
inline constexpr std::array<const char*, kStageCount> kStages = {
    {"preprocessing", "tracking", "integration", "raycasting", "rendering"}};

// One pixel's ICP result. result: 1 inlier; <= 0 rejected (see TrackResult).
struct TrackData {
  int result;
  float error;
  float J[6];
};

enum TrackResult : int {
  kTrackInlier = 1,
  kTrackNoInput = -1,       // no input vertex (no depth)
  kTrackOutside = -2,       // projects outside the reference image
  kTrackNoReference = -3,   // reference normal invalid
  kTrackTooFar = -4,        // point-to-point distance above the threshold
  kTrackBadNormal = -5,     // normals disagree (dot below the threshold)
};

// Reduction of one TrackData image: [0] sum e^2, [1..6] J^T e, [7..27] upper triangle of J^T J
// (row-major), [28] inliers, [29] too far, [30] bad normal, [31] other rejections.
constexpr int kReductionSize = 32;
using Reduction = std::array<float, kReductionSize>;

// The TSDF volume: per voxel (tsdf * 32766, weight) as short2; x fastest, then y, then z.
struct VolumeGeometry {
  uint3 resolution;
  float3 dimension;  // metres
};

class DeviceVolume {
 public:
  DeviceVolume() = default;
  DeviceVolume(Device& device, VolumeGeometry geometry)
      : buffer_(device.allocate(sizeof(short2) * voxels(geometry))), geometry_(geometry) {}
  static size_t voxels(VolumeGeometry g) { return size_t(g.resolution.x) * g.resolution.y * g.resolution.z; }
  const VolumeGeometry& geometry() const { return geometry_; }
  Buffer& buffer() const { return *buffer_; }

 private:
  std::unique_ptr<Buffer> buffer_;
  VolumeGeometry geometry_{};
};

struct RaycastParams {
  float nearPlane, farPlane;
  float step;       // fine step near the surface (one voxel)
  float largeStep;  // step through empty space (0.75 mu)
  float mu;         // truncation distance: a tsdf value f means the surface is >= ~f*mu away
};

// ---- a frame's whole ICP inside the backend (optional) ----

// One pyramid level: the frame's vertices and normals, the rows every iteration writes (level 0's
// are what renderTrack shows) and the level's iteration limit.
struct IcpLevel {
  const DeviceImage<float3>* vertex;
  const DeviceImage<float3>* normal;
  DeviceImage<TrackData>* track;
  int iterations;
};

struct IcpProblem {
  std::vector<IcpLevel> levels;  // [0] is the finest
  const DeviceImage<float3>* refVertex;
  const DeviceImage<float3>* refNormal;
  float distThreshold, normalThreshold;
  float icpThreshold;  // a level stops when |twist| falls below it
};

struct IcpOutcome {
  std::array<double, 16> pose{};  // camera -> world, row-major
  Reduction reduction{};          // of the last iteration that ran (for the pose acceptance)
  int iterations = 0;             // over all levels
};

// Runs the pipeline's coarse-to-fine loop (per level, up to its limit: track at the pose, reduce,
// solve, pose = exp(twist) * pose, stop when |twist| < threshold) with the solve in the backend
// (kfusion/solve.h), so that a frame's tracking crosses to the host once, not once per iteration.
class FrameTracker {
 public:
  virtual ~FrameTracker() = default;
  // From `pose` against the reference seen through projectReference (K * reference pose^-1);
  // waits for the result. Times its kernels into `timer` as the pipeline would.
  virtual IcpOutcome track(const std::array<double, 16>& pose, const Mat4& projectReference,
                           KernelTimer& timer) = 0;
};

// The bilateral filter's largest radius (its parameter's range; the CUDA kernel keeps the taps in
// shared memory).
constexpr int kMaxBilateralRadius = 8;

// The kernels. Images live in the backend's memory; only reduce() and the host-side solve
// cross to the host. Each public call checks its arguments first (kernels.cpp: sizes that would
// make a kernel reach outside an image, or on which backends would disagree) and throws
// slamperf::Error naming the kernel, the same message on every backend; then it runs the backend's
// run<Kernel> (non-virtual interface), which may rely on those checks.
class Kernels : public SetKernels {
 public:
  virtual ~Kernels() = default;
  Device& device() override = 0;

  // Copies one raw depth frame (mm) from the host into the backend.
  void acquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm);
  // Depth in metres at 1/ratio of the input size (nearest sample), 0 where there is no reading.
  void mm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio);
  // Edge-preserving filter: spatial Gaussian (precomputed, 2r+1 taps) times a range Gaussian.
  void bilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in, const std::vector<float>& gaussian,
                       float eDelta, int radius);
  // Half-size depth: mean of the 2x2 block's samples within eDelta of the block's first sample
  // (the pipeline passes 3 sigma_range, as SLAMBench).
  void halfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta, int radius);
  void depth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth, const Mat4& invK);
  void vertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex);
  void track(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex, const DeviceImage<float3>& inNormal,
             const DeviceImage<float3>& refVertex, const DeviceImage<float3>& refNormal, const Mat4& Ttrack,
             const Mat4& view, float distThreshold, float normalThreshold);
  // The rows (x, y) of `in` with x < size.x, y < size.y.
  Reduction reduce(const DeviceImage<TrackData>& in, uint2 size);
  void initVolume(DeviceVolume& volume);
  void integrate(DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack, const Mat4& K, float mu,
                 float maxWeight);
  void raycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal, const DeviceVolume& volume, const Mat4& view,
               const RaycastParams& params);
  void renderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane, float farPlane);
  void renderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data);
  void renderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
                    const RaycastParams& params, float3 light, float3 ambient);

  // A tracker for `problem` (its images must outlive it), or null: the pipeline then runs the
  // ICP loop itself, with the solve on the host.
  virtual std::unique_ptr<FrameTracker> makeFrameTracker(const IcpProblem& problem) {
    (void)problem;
    return nullptr;
  }

 protected:
  // The backend's kernels, called with arguments the public calls have checked.
  virtual void runAcquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) = 0;
  virtual void runMm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) = 0;
  virtual void runBilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in,
                                  const std::vector<float>& gaussian, float eDelta, int radius) = 0;
  virtual void runHalfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta, int radius) = 0;
  virtual void runDepth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth, const Mat4& invK) = 0;
  virtual void runVertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) = 0;
  virtual void runTrack(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex,
                        const DeviceImage<float3>& inNormal, const DeviceImage<float3>& refVertex,
                        const DeviceImage<float3>& refNormal, const Mat4& Ttrack, const Mat4& view,
                        float distThreshold, float normalThreshold) = 0;
  virtual Reduction runReduce(const DeviceImage<TrackData>& in, uint2 size) = 0;
  virtual void runInitVolume(DeviceVolume& volume) = 0;
  virtual void runIntegrate(DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack,
                            const Mat4& K, float mu, float maxWeight) = 0;
  virtual void runRaycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal, const DeviceVolume& volume,
                          const Mat4& view, const RaycastParams& params) = 0;
  virtual void runRenderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane,
                              float farPlane) = 0;
  virtual void runRenderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data) = 0;
  virtual void runRenderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
                               const RaycastParams& params, float3 light, float3 ambient) = 0;
};

}  // namespace slamperf::kfusion
