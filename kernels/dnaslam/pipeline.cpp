#include "dnaslam/pipeline.h"

#include <cmath>

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf::dnaslam {

namespace {

void toRowMajor(const Eigen::Isometry3d& t, double (&m)[16]) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[4 * r + c] = t.matrix()(r, c);
}

Eigen::Isometry3d fromRowMajor(const double (&m)[16]) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) t.matrix()(r, c) = m[4 * r + c];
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
  DnaWarp w;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) w.r[3 * r + c] = float(transform.matrix()(r, c));
    w.t[r] = float(transform.matrix()(r, 3));
  }
  return w;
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
  uncertainty_ = {params.sigma0, params.sigma1, params.sigma2, params.edge, params.weighting == Weighting::dna ? 1 : 0};
  nu_ = params.weighting == Weighting::none ? 0.0f : params.nu;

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

DnaWhitening Pipeline::estimateScale(int l, Covariance& sigma, bool fresh) {
  const DeviceImage<float4>& residual = residual_[size_t(l)];
  if (fresh || nu_ <= 0) {
    ScaleSums sums{};
    timedCall(timer_, kScale, [&] { sums = kernels_.scale(residual, whiteningOf({1, 0, 1}, 0.0f)); });
    sigma = covarianceOf(sums);
    if (nu_ <= 0) return whiteningOf(sigma, 0.0f);
  }
  for (int i = 0; i < params_.scaleIterations; ++i) {
    ScaleSums sums{};
    timedCall(timer_, kScale, [&] { sums = kernels_.scale(residual, whiteningOf(sigma, nu_)); });
    const Covariance next = covarianceOf(sums);
    const double change = relativeChange(next, sigma);
    sigma = next;
    if (!(change >= params_.scaleTolerance)) break;
  }
  return whiteningOf(sigma, nu_);
}

bool Pipeline::track(Eigen::Isometry3d& transform, FrameStatus& status) {
  const Frame& reference = frames_[reference_];
  const Frame& current = frames_[1 - reference_];
  double pose[16];
  toRowMajor(transform, pose);
  NormalEquations last{};
  int lastLevel = -1;
  for (int l = levels() - 1; l >= 0; --l) {
    Covariance sigma;
    for (int i = 0; i < iterationsAt(params_, l); ++i) {
      const DnaWarp warp = toWarp(fromRowMajor(pose));
      timedCall(timer_, kResiduals, [&] {
        kernels_.residuals(residual_[l], jacobian_[l], reference[l].images(), current[l].images(), cameras_[l], warp,
                           uncertainty_);
      });
      const DnaWhitening whitening = estimateScale(l, sigma, i == 0);
      timedCall(timer_, kWeights, [&] { kernels_.weights(weight_[l], residual_[l], whitening); });
      timedCall(timer_, kNormalEquations,
            [&] { last = kernels_.normalEquations(residual_[l], jacobian_[l], weight_[l], whitening); });
      lastLevel = l;
      double step = 0;
      timedCall(timer_, kSolve, [&] { step = solveAndUpdate(last, pose); });
      ++status.iterations;
      if (step < params_.convergence) break;
    }
  }
  if (lastLevel < 0) return false;  // every level has 0 iterations: nothing was estimated
  const double valid = last[DNA_NORMAL_VALID];
  status.residual = valid > 0 ? float(std::sqrt(last[DNA_NORMAL_PHOTOMETRIC] / valid)) : INFINITY;
  status.validFraction = float(valid / double(residual_[lastLevel].count()));
  transform = fromRowMajor(pose);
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
