// The DNA-SLAM pipeline: per frame, preprocessing (intensity, metric depth, a pyramid, gradients),
// then coarse-to-fine Gauss-Newton against the reference frame (the previous frame, or a keyframe):
// per iteration residuals, the scale estimate (a few reductions), weights, the normal equations
// (one reduction to the host) and the 6x6 solve on the host (TrackRules, kernels.h); or, where the
// backend has a Tracker (makeTracker), that whole loop in the backend, one round trip a frame. It
// drives any backend through the Kernels interface and never touches pixels itself.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "dnaslam/kernels.h"
#include "dnaslam/params.h"
#include "dnaslam/solve.h"

namespace slamperf::dnaslam {

struct FrameStatus {
  bool tracked = false;     // the pose was estimated (frame 0: the identity, by definition)
  bool keyframe = false;    // the frame became the reference for the next one
  int iterations = 0;       // Gauss-Newton iterations over all levels
  float residual = 0;       // RMS photometric residual r_I of the last iteration (intensity in [0, 1])
  float validFraction = 0;  // of that level's pixels with a residual in the last iteration
};

// The intrinsics of pyramid level l + 1 from level l's: a pixel of level l + 1 is the mean of a
// 2x2 block whose centre lies at 2 x + 0.5 in level l, so f halves and c' = (c - 0.5) / 2.
DnaCamera coarserCamera(const DnaCamera& camera);
// The warp of a rigid transform (reference -> current camera).
DnaWarp toWarp(const Eigen::Isometry3d& transform);
// The tracking loop's rules of these parameters (nu 0 for weighting=none).
TrackRules trackRules(const Params& params);

class Pipeline {
 public:
  // inputSize and camera describe the input images; camera is overridden by params.camera.
  // Throws slamperf::Error naming the parameter when the parameters do not fit the input.
  Pipeline(Kernels& kernels, const Params& params, uint2 inputSize, Intrinsics camera, KernelTimer& timer);

  // depthMm: millimetres; rgb: 8-bit RGB interleaved, the depth image's size. Frame 0's pose is the
  // identity.
  FrameStatus processFrame(const uint16_t* depthMm, const uint8_t* rgb);

  // Camera to world transform of the last frame (world = the first frame's camera).
  const Eigen::Isometry3d& pose() const { return pose_; }
  const Params& params() const { return params_; }
  uint2 inputSize() const { return size_; }
  int levels() const { return int(cameras_.size()); }
  const DnaCamera& camera(int level) const { return cameras_.at(size_t(level)); }

 private:
  struct Level {
    DeviceImage<float> intensity, depth;
    DeviceImage<float> gradient;
    LevelImages images() const { return {intensity, depth, gradient}; }
  };
  using Frame = std::vector<Level>;  // [0] is the finest

  void preprocess(Frame& frame, const uint16_t* depthMm, const uint8_t* rgb);
  // Estimates reference -> current from `initial`; fills the status' iteration count and last
  // residual. Returns whether enough pixels had residuals and the result is finite.
  // Runs on the backend's Tracker when it has one, else on the host (trackOnHost).
  bool track(Eigen::Isometry3d& transform, FrameStatus& status);
  // This frame pair's levels, as a Tracker takes them.
  std::vector<TrackLevel> trackLevels();
  // The loop of TrackRules with the scale estimate and the solve on the host.
  TrackOutcome trackOnHost(const std::array<double, 16>& pose);
  // The scale estimate of level l's current residuals at the level's iteration `iteration`,
  // continued in `estimate`; returns the whitening weights and normal equations take.
  DnaWhitening estimateScale(int level, int iteration, ScaleEstimate& estimate);

  Kernels& kernels_;
  Params params_;
  KernelTimer& timer_;
  uint2 size_;
  std::vector<DnaCamera> cameras_;  // per level
  TrackRules rules_;
  std::unique_ptr<Tracker> tracker_;  // the backend's own loop, if it has one

  DeviceImage<uint8_t> rgb_;
  DeviceImage<uint16_t> depthMm_;
  Frame frames_[2];  // the reference and the current frame, by turns
  int reference_ = 0;
  std::vector<DeviceImage<float4>> residual_;
  std::vector<DeviceImage<float>> jacobian_;
  std::vector<DeviceImage<float>> weight_;

  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();           // camera -> world, last frame
  Eigen::Isometry3d referencePose_ = Eigen::Isometry3d::Identity();  // camera -> world, reference
  Eigen::Isometry3d relative_ = Eigen::Isometry3d::Identity();  // reference -> last frame's camera
  bool haveReference_ = false;
};

}  // namespace slamperf::dnaslam
