// The KinectFusion pipeline: preprocessing, coarse-to-fine ICP with the 6x6 solve on the host,
// pose acceptance, integration, raycast and rendering, at the configured rates. It drives any
// backend through the Kernels interface and never touches pixels itself. A backend that offers a
// FrameTracker runs the ICP loop itself (the same loop and the same solve, kfusion/solve.h).
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "kfusion/kernels.h"
#include "kfusion/params.h"

namespace slamperf::kfusion {

struct FrameStatus {
  bool tracked = false;     // the ICP pose was accepted (frame 0: the initial pose, by definition)
  bool integrated = false;  // fused into the volume
  bool rendered = false;    // the render images were updated
  int icpIterations = 0;    // over all levels
  float residual = 0;       // RMS point-to-plane error of the last ICP iteration (m)
  float inlierFraction = 0;
};

// One ICP iteration's update from its reduction, by kfusion/solve.h (the same code a backend's own
// ICP runs): pose = exp(twist) * pose with the twist solving the 6x6 normal equations. Returns
// |twist|; `cholesky`, if given, says which path solved it.
double updatePose(const Reduction& reduction, Eigen::Isometry3d& pose, bool* cholesky = nullptr);
Mat4 toMat4(const Eigen::Isometry3d& pose);
Mat4 toMat4(const Eigen::Matrix4d& m);
// A pose as the 16 row-major doubles a FrameTracker takes, and back.
std::array<double, 16> rowMajor(const Eigen::Isometry3d& pose);
Eigen::Isometry3d fromRowMajor(const std::array<double, 16>& m);

class Pipeline {
 public:
  // inputSize and camera describe the input depth images; camera is overridden by params.camera.
  // Throws slamperf::Error naming the parameter when the parameters do not fit the input.
  Pipeline(Kernels& kernels, const Params& params, uint2 inputSize, Intrinsics camera, KernelTimer& timer);

  FrameStatus processFrame(const uint16_t* depthMm);

  // Camera to volume (world) transform of the last frame.
  const Eigen::Isometry3d& pose() const { return pose_; }
  const Eigen::Isometry3d& initialPose() const { return initialPose_; }
  uint2 computeSize() const { return computeSize_; }
  const Params& params() const { return params_; }

  // Render images (computeSize, RGBA) from the last rendered frame.
  const DeviceImage<uchar4>& depthRender() const { return depthRender_; }
  const DeviceImage<uchar4>& trackRender() const { return trackRender_; }
  const DeviceImage<uchar4>& volumeRender() const { return volumeRender_; }
  const DeviceVolume& volume() const { return volume_; }

 private:
  void preprocess(const uint16_t* depthMm);
  bool track(FrameStatus& status);
  void integrate();
  void raycast();
  void render();
  RaycastParams raycastParams() const;

  Kernels& kernels_;
  Params params_;
  KernelTimer& timer_;
  uint2 inputSize_, computeSize_;
  Intrinsics camera_;  // at compute size
  std::vector<float> gaussian_;

  DeviceImage<uint16_t> rawDepth_;
  DeviceImage<float> depth_;
  std::vector<DeviceImage<float>> scaledDepth_;
  std::vector<DeviceImage<float3>> inputVertex_, inputNormal_;
  std::vector<DeviceImage<TrackData>> trackData_;
  DeviceImage<float3> refVertex_, refNormal_;
  DeviceVolume volume_;
  DeviceImage<uchar4> depthRender_, trackRender_, volumeRender_;
  std::unique_ptr<FrameTracker> tracker_;  // the backend's own ICP, if it has one

  Eigen::Isometry3d initialPose_, pose_, raycastPose_;
  bool haveReference_ = false;
  int frame_ = 0;
};

}  // namespace slamperf::kfusion
