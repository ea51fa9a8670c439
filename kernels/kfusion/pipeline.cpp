#include "kfusion/pipeline.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "kfusion/solve.h"

namespace slamperf::kfusion {

Mat4 toMat4(const Eigen::Matrix4d& m) {
  Mat4 r;
  for (int i = 0; i < 4; ++i) r.data[i] = {float(m(i, 0)), float(m(i, 1)), float(m(i, 2)), float(m(i, 3))};
  return r;
}
Mat4 toMat4(const Eigen::Isometry3d& pose) { return toMat4(pose.matrix()); }

std::array<double, 16> rowMajor(const Eigen::Isometry3d& pose) {
  std::array<double, 16> m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[4 * r + c] = pose.matrix()(r, c);
  return m;
}

Eigen::Isometry3d fromRowMajor(const std::array<double, 16>& m) {
  Eigen::Isometry3d pose;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) pose.matrix()(r, c) = m[4 * r + c];
  return pose;
}

double updatePose(const Reduction& reduction, Eigen::Isometry3d& pose, bool* cholesky) {
  const std::array<double, 16> m = rowMajor(pose);
  double raw[16];
  std::copy(m.begin(), m.end(), raw);
  bool solvedByCholesky = false;
  const double twistNorm = icpUpdate(reduction.data(), raw, solvedByCholesky);
  std::array<double, 16> updated;
  std::copy(raw, raw + 16, updated.begin());
  pose = fromRowMajor(updated);
  if (cholesky) *cholesky = solvedByCholesky;
  return twistNorm;
}

Pipeline::Pipeline(Kernels& kernels, const Params& params, uint2 inputSize, Intrinsics camera, KernelTimer& timer)
    : kernels_(kernels), params_(params), timer_(timer), inputSize_(inputSize) {
  const int ratio = params.computeSizeRatio;
  if (inputSize.x % ratio || inputSize.y % ratio)
    throw Error(fmt::format("parameter 'compute_size_ratio' = {}: does not divide the input size {}x{}", ratio,
                            inputSize.x, inputSize.y));
  computeSize_ = {inputSize.x / ratio, inputSize.y / ratio};
  const int levels = int(params.pyramidIterations.size());
  if (levels < 1) throw Error("parameter 'icp.iterations': at least one pyramid level is needed");
  if (computeSize_.x % (1u << (levels - 1)) || computeSize_.y % (1u << (levels - 1)))
    throw Error(fmt::format("parameter 'icp.iterations': {} levels do not fit the compute size {}x{}", levels,
                            computeSize_.x, computeSize_.y));
  if (!(params.nearPlane < params.farPlane))
    throw Error(fmt::format("parameters 'near_plane' = {} and 'far_plane' = {}: near must be below far",
                            params.nearPlane, params.farPlane));
  camera_ = scaled(params.camera ? *params.camera : camera, 1.0f / ratio);
  gaussian_ = gaussianTaps(params.bilateralRadius, params.bilateralSigmaPixels);

  Device& dev = kernels.device();
  rawDepth_ = DeviceImage<uint16_t>(dev, inputSize);
  depth_ = DeviceImage<float>(dev, computeSize_);
  for (int l = 0; l < levels; ++l) {
    const uint2 size = {computeSize_.x >> l, computeSize_.y >> l};
    scaledDepth_.emplace_back(dev, size);
    inputVertex_.emplace_back(dev, size);
    inputNormal_.emplace_back(dev, size);
    trackData_.emplace_back(dev, size);
  }
  refVertex_ = DeviceImage<float3>(dev, computeSize_);
  refNormal_ = DeviceImage<float3>(dev, computeSize_);
  volume_ = DeviceVolume(dev, {params.volumeResolution, params.volumeSize});
  kernels.initVolume(volume_);
  depthRender_ = DeviceImage<uchar4>(dev, computeSize_);
  trackRender_ = DeviceImage<uchar4>(dev, computeSize_);
  volumeRender_ = DeviceImage<uchar4>(dev, computeSize_);

  IcpProblem problem{{}, &refVertex_, &refNormal_, params.distThreshold, params.normalThreshold, params.icpThreshold};
  for (int l = 0; l < levels; ++l)
    problem.levels.push_back({&inputVertex_[l], &inputNormal_[l], &trackData_[l], params.pyramidIterations[l]});
  tracker_ = kernels.makeFrameTracker(problem);

  initialPose_ = Eigen::Isometry3d::Identity();
  initialPose_.translation() = Eigen::Vector3d(params.initialPositionFactor.x * params.volumeSize.x,
                                               params.initialPositionFactor.y * params.volumeSize.y,
                                               params.initialPositionFactor.z * params.volumeSize.z);
  pose_ = raycastPose_ = initialPose_;
}

RaycastParams Pipeline::raycastParams() const {
  const float3 size = params_.volumeSize;
  const uint3 res = params_.volumeResolution;
  const float step = fminf(fminf(size.x, size.y), size.z) / float(std::max(res.x, std::max(res.y, res.z)));
  return {params_.nearPlane, params_.farPlane, step, 0.75f * params_.mu, params_.mu};
}

void Pipeline::preprocess(const uint16_t* depthMm) {
  timedCall(timer_, kAcquire, [&] { kernels_.acquire(rawDepth_, depthMm); });
  timedCall(timer_, kMm2meters, [&] { kernels_.mm2meters(depth_, rawDepth_, params_.computeSizeRatio); });
  timedCall(timer_, kBilateralFilter, [&] {
    kernels_.bilateralFilter(scaledDepth_[0], depth_, gaussian_, params_.bilateralSigmaRange,
                             params_.bilateralRadius);
  });
  for (size_t l = 1; l < scaledDepth_.size(); ++l)
    timedCall(timer_, kHalfSample, [&] { kernels_.halfSample(scaledDepth_[l], scaledDepth_[l - 1], params_.bilateralSigmaRange * 3, 1); });
}

bool Pipeline::track(FrameStatus& status) {
  const int levels = int(scaledDepth_.size());
  for (int l = 0; l < levels; ++l) {
    const Intrinsics k = scaled(camera_, 1.0f / float(1 << l));
    timedCall(timer_, kDepth2vertex, [&] { kernels_.depth2vertex(inputVertex_[l], scaledDepth_[l], inverseCameraMatrix(k)); });
    timedCall(timer_, kVertex2normal, [&] { kernels_.vertex2normal(inputNormal_[l], inputVertex_[l]); });
  }
  const Eigen::Isometry3d previous = pose_;
  const Mat4 projectReference = cameraMatrix(camera_) * toMat4(raycastPose_.inverse());
  Reduction reduction{};
  if (tracker_) {
    const IcpOutcome outcome = tracker_->track(rowMajor(pose_), projectReference, timer_);
    pose_ = fromRowMajor(outcome.pose);
    reduction = outcome.reduction;
    status.icpIterations = outcome.iterations;
  } else {
    for (int l = levels - 1; l >= 0; --l) {
      for (int i = 0; i < params_.pyramidIterations[l]; ++i) {
        const Mat4 Ttrack = toMat4(pose_);
        timedCall(timer_, kTrack, [&] {
          kernels_.track(trackData_[l], inputVertex_[l], inputNormal_[l], refVertex_, refNormal_, Ttrack,
                         projectReference, params_.distThreshold, params_.normalThreshold);
        });
        timedCall(timer_, kReduce, [&] { reduction = kernels_.reduce(trackData_[l], trackData_[l].size()); });
        double twistNorm = 0;
        timedCall(timer_, kSolve, [&] { twistNorm = updatePose(reduction, pose_); });
        ++status.icpIterations;
        if (twistNorm < params_.icpThreshold) break;
      }
    }
  }
  // Acceptance uses the last reduction (the finest level's last iteration).
  const float inliers = reduction[28];
  status.residual = inliers > 0 ? std::sqrt(reduction[0] / inliers) : INFINITY;
  status.inlierFraction = inliers / float(computeSize_.x * computeSize_.y);
  if (!(status.residual < params_.trackMaxResidual) || status.inlierFraction < params_.trackMinInlierFraction) {
    pose_ = previous;
    return false;
  }
  return true;
}

void Pipeline::integrate() {
  const Mat4 invTrack = toMat4(pose_.inverse());
  timedCall(timer_, kIntegrate, [&] {
    kernels_.integrate(volume_, scaledDepth_[0], invTrack, cameraMatrix(camera_), params_.mu, params_.maxWeight);
  });
}

void Pipeline::raycast() {
  raycastPose_ = pose_;
  const Mat4 view = toMat4(pose_) * inverseCameraMatrix(camera_);
  timedCall(timer_, kRaycast, [&] { kernels_.raycast(refVertex_, refNormal_, volume_, view, raycastParams()); });
  haveReference_ = true;
}

void Pipeline::render() {
  timedCall(timer_, kRenderDepth, [&] { kernels_.renderDepth(depthRender_, depth_, params_.nearPlane, params_.farPlane); });
  timedCall(timer_, kRenderTrack, [&] { kernels_.renderTrack(trackRender_, trackData_[0]); });
  const Mat4 view = toMat4(pose_) * inverseCameraMatrix(camera_);
  const Eigen::Vector3d eye = pose_.translation();
  const float3 light = make3(float(eye.x()), float(eye.y()), float(eye.z()));
  timedCall(timer_, kRenderVolume, [&] {
    kernels_.renderVolume(volumeRender_, volume_, view, raycastParams(), light, make3(0.1f));
  });
}

FrameStatus Pipeline::processFrame(const uint16_t* depthMm) {
  FrameStatus status;
  preprocess(depthMm);
  if (!haveReference_) {
    status.tracked = true;  // the first frame defines the map: its pose is the initial pose
  } else if (frame_ % params_.trackingRate == 0) {
    status.tracked = track(status);
  }
  // SLAMBench integrates the first four frames whatever tracking said, to bootstrap the map.
  if ((status.tracked && frame_ % params_.integrationRate == 0) || frame_ <= 3) {
    integrate();
    status.integrated = true;
  }
  raycast();
  if (frame_ % params_.renderingRate == 0) {
    render();
    status.rendered = true;
  }
  ++frame_;
  return status;
}

}  // namespace slamperf::kfusion
