#include "dnaslam/pipeline.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf::dnaslam {

namespace {

std::array<double, 16> toRowMajor(const Eigen::Isometry3d& t) {
  std::array<double, 16> m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[size_t(4 * r + c)] = t.matrix()(r, c);
  return m;
}

Eigen::Isometry3d fromRowMajor(const std::array<double, 16>& m) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) t.matrix()(r, c) = m[size_t(4 * r + c)];
  return t;
}

bool isFinite(const Eigen::Isometry3d& t) { return t.matrix().allFinite(); }

double rotationDegrees(const Eigen::Isometry3d& t) {
  return Eigen::AngleAxisd(t.rotation()).angle() * 180.0 / M_PI;
}

}  // namespace

DnaCamera coarserCamera(const DnaCamera& c) {
  return {c.fx * 0.5f, c.fy * 0.5f, (c.cx - 0.5f) * 0.5f, (c.cy - 0.5f) * 0.5f};
}

DnaWarp toWarp(const Eigen::Isometry3d& transform) {
  const std::array<double, 16> m = toRowMajor(transform);
  double pose[16];
  std::copy(m.begin(), m.end(), pose);
  return warpOf(pose);
}

TrackRules trackRules(const Params& params) {
  const float nu = params.weighting == Weighting::none ? 0.0f : params.nu;
  const DnaUncertainty uncertainty{params.sigma0, params.sigma1, params.sigma2, params.edge,
                                   params.weighting == Weighting::dna ? 1 : 0};
  return {params.convergence, nu, params.scaleIterations, params.scaleTolerance, uncertainty};
}

Pipeline::Pipeline(Kernels& kernels, const Params& params, uint2 inputSize, Intrinsics camera, KernelTimer& timer)
    : kernels_(kernels), params_(params), timer_(timer), size_(inputSize) {
  const int levels = params.pyramidLevels;
  if (params.iterations.size() != 1 && params.iterations.size() != size_t(levels))
    throw Error(fmt::format("parameter 'iterations': {} numbers for {} pyramid levels (give one per level, or one "
                            "for all)",
                            params.iterations.size(), levels));
  // The coarsest level needs 2x2 pixels for a bilinear lookup; 8 keeps a few to track with.
  const unsigned block = 1u << (levels - 1);
  if (inputSize.x % block || inputSize.y % block || inputSize.x / block < 8 || inputSize.y / block < 8)
    throw Error(fmt::format("parameter 'pyramid.levels' = {}: the input size {}x{} must divide by {} into at "
                            "least 8x8 pixels",
                            levels, inputSize.x, inputSize.y, block));
  if (!(params.minDepth < params.maxDepth))
    throw Error(fmt::format("parameters 'depth.min' = {} and 'depth.max' = {}: min must be below max",
                            params.minDepth, params.maxDepth));
  const Intrinsics k = params.camera ? *params.camera : camera;
  cameras_.push_back({k.fx, k.fy, k.cx, k.cy});
  for (int l = 1; l < levels; ++l) cameras_.push_back(coarserCamera(cameras_.back()));
  rules_ = trackRules(params);

  Device& dev = kernels.device();
  rgb_ = DeviceImage<uint8_t>(dev, {3 * inputSize.x, inputSize.y});
  depthMm_ = DeviceImage<uint16_t>(dev, inputSize);
  for (int l = 0; l < levels; ++l) {
    const uint2 size = {inputSize.x >> l, inputSize.y >> l};
    for (Frame& frame : frames_)
      frame.push_back(
          {DeviceImage<float>(dev, size), DeviceImage<float>(dev, size), DeviceImage<float>(dev, gradientSize(size))});
    residual_.emplace_back(dev, size);
    jacobian_.emplace_back(dev, jacobianSize(size));
    weight_.emplace_back(dev, size);
  }
  tracker_ = kernels.makeTracker(rules_);
}

void Pipeline::preprocess(Frame& frame, const uint16_t* depthMm, const uint8_t* rgb) {
  timedCall(timer_, kPreprocess, [&] {
    rgb_.upload(rgb);
    depthMm_.upload(depthMm);
    kernels_.preprocess(frame[0].intensity, frame[0].depth, rgb_, depthMm_, params_.minDepth, params_.maxDepth);
  });
  for (size_t l = 1; l < frame.size(); ++l)
    timedCall(timer_, kPyramid, [&] {
      kernels_.pyramid(frame[l].intensity, frame[l].depth, frame[l - 1].intensity, frame[l - 1].depth);
    });
  for (Level& level : frame) timedCall(timer_, kGradients, [&] { kernels_.gradients(level.gradient, level.intensity, level.depth); });
}

DnaWhitening Pipeline::estimateScale(int l, int iteration, ScaleEstimate& estimate) {
  const DeviceImage<float4>& residual = residual_[size_t(l)];
  if (rules_.freshCovariance(iteration)) {
    ScaleSums sums{};
    timedCall(timer_, kScale, [&] { sums = kernels_.scale(residual, sampleWhitening()); });
    startScale(estimate, sums.data(), rules_.nu);
  }
  if (rules_.reweighted()) {
    estimate.done = 0;
    for (int i = 0; i < rules_.scaleIterations && !estimate.done; ++i) {
      ScaleSums sums{};
      timedCall(timer_, kScale, [&] { sums = kernels_.scale(residual, estimate.next); });
      scaleStep(estimate, sums.data(), rules_.nu, rules_.scaleTolerance);
    }
  }
  return estimate.result;
}

std::vector<TrackLevel> Pipeline::trackLevels() {
  const Frame& reference = frames_[reference_];
  const Frame& current = frames_[1 - reference_];
  std::vector<TrackLevel> levels;
  for (int l = 0; l < this->levels(); ++l)
    levels.push_back({reference[l].images(), current[l].images(), &residual_[l], &jacobian_[l], &weight_[l],
                      cameras_[l], iterationsAt(params_, l)});
  return levels;
}

TrackOutcome Pipeline::trackOnHost(const std::array<double, 16>& initial) {
  const std::vector<TrackLevel> levels = trackLevels();
  TrackOutcome out;
  double pose[16];
  std::copy(initial.begin(), initial.end(), pose);
  for (int l = int(levels.size()) - 1; l >= 0; --l) {
    const TrackLevel& level = levels[size_t(l)];
    ScaleEstimate estimate{};
    for (int i = 0; i < level.iterations; ++i) {
      const DnaWarp warp = warpOf(pose);
      timedCall(timer_, kResiduals, [&] {
        kernels_.residuals(*level.residual, *level.jacobian, level.reference, level.current, level.camera, warp,
                           rules_.uncertainty);
      });
      const DnaWhitening whitening = estimateScale(l, i, estimate);
      timedCall(timer_, kWeights, [&] { kernels_.weights(*level.weight, *level.residual, whitening); });
      timedCall(timer_, kNormalEquations, [&] {
        out.last = kernels_.normalEquations(*level.residual, *level.jacobian, *level.weight, whitening);
      });
      out.lastLevel = l;
      double step = 0;
      timedCall(timer_, kSolve, [&] { step = solveAndUpdate(out.last, pose); });
      ++out.iterations;
      if (step < rules_.convergence) break;
    }
  }
  std::copy(pose, pose + 16, out.pose.begin());
  return out;
}

bool Pipeline::track(Eigen::Isometry3d& transform, FrameStatus& status) {
  const std::array<double, 16> initial = toRowMajor(transform);
  const TrackOutcome out = tracker_ ? tracker_->track(trackLevels(), initial, timer_) : trackOnHost(initial);
  status.iterations += out.iterations;
  if (out.lastLevel < 0) return false;  // every level has 0 iterations: nothing was estimated
  const double valid = out.last[DNA_NORMAL_VALID];
  status.residual = valid > 0 ? float(std::sqrt(out.last[DNA_NORMAL_PHOTOMETRIC] / valid)) : INFINITY;
  status.validFraction = float(valid / double(residual_[size_t(out.lastLevel)].count()));
  transform = fromRowMajor(out.pose);
  return status.validFraction >= params_.minValidFraction && isFinite(transform);
}

FrameStatus Pipeline::processFrame(const uint16_t* depthMm, const uint8_t* rgb) {
  if (!rgb) throw Error("dnaslam needs colour images: the dataset has none");
  FrameStatus status;
  preprocess(frames_[haveReference_ ? 1 - reference_ : reference_], depthMm, rgb);
  if (!haveReference_) {
    haveReference_ = true;
    status.tracked = status.keyframe = true;  // the first frame defines the world
    status.validFraction = 1;
    return status;
  }
  // From the last frame's estimate against the reference: the identity when the reference is the
  // last frame (no motion), else the keyframe's estimate of the last frame.
  Eigen::Isometry3d transform = relative_;
  status.tracked = track(transform, status);
  // A lost frame keeps the last pose and becomes the reference, so that tracking can go on from it.
  if (status.tracked) {
    pose_ = referencePose_ * transform.inverse();
    relative_ = transform;
  }
  const bool renew = params_.tracking == Tracking::frame || !status.tracked ||
                     relative_.translation().norm() > params_.keyframeTranslation ||
                     rotationDegrees(relative_) > params_.keyframeRotationDeg;
  if (renew) {
    reference_ = 1 - reference_;
    referencePose_ = pose_;
    relative_ = Eigen::Isometry3d::Identity();
    status.keyframe = true;
  }
  return status;
}

}  // namespace slamperf::dnaslam
