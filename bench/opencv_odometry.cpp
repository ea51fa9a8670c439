// slamperf_opencv_odometry: slamperf with one more kernel set, opencv_rgbd: OpenCV's RGB-D odometry
// (opencv_contrib's rgbd module: RgbdOdometry, RgbdICPOdometry, ICPOdometry) as a peer to compare
// slamperf's sets with. The harness runs it as any set (`slamperf_opencv_odometry run opencv_rgbd
// --dataset tum:<dir> --param method=rgbd-icp`), so its run folders are slamperf's and `report`
// and `eval` read them beside slamperf's runs.
//
// Each frame is two kernels, timed with the host clock: "convert" (depth in mm to OpenCV's float
// metres, no reading = NaN, as its rescaleDepth does; RGB to 8-bit grey) and "odometry" (one
// Odometry::compute call, frame 1 onwards). compute builds the new frame's pyramids and the
// reference frame's gradients or normals; a reference keeps the pyramids built when it was the new
// frame, so each call prepares about one frame, as a tracker running live would.
//
// The reference is the previous frame (frame to frame, OpenCV's own sample), or with
// reference=keyframe the last keyframe, replaced once the camera has moved keyframe.max_translation
// or keyframe.max_rotation from it, or when a frame fails to track. A failed frame keeps the pose
// before it (OpenCV's sample too) and is written with tracked = 0.
#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include "common/error.h"
#include "common/params.h"
#include "cpp/host_device.h"
#include "kernel_set.h"
#include "common/camera_param.h"
#include "program.h"
#include "report.h"
#include "rgbd_input.h"

namespace slamperf {
namespace {

// ---- layout -----------------------------------------------------------------------------------------

enum Stage { kPreprocessing, kTracking, kStageCount };  // kfusion's names for the same work
enum Kernel { kConvert, kOdometry, kKernelCount };
struct KernelInfo {
  const char* name;
  Stage stage;
};
constexpr std::array<KernelInfo, kKernelCount> kKernels = {{{"convert", kPreprocessing}, {"odometry", kTracking}}};
constexpr std::array<const char*, kStageCount> kStages = {{"preprocessing", "tracking"}};
// frames.csv's one column after the common ones, `keyframe`: whether the frame became the reference
// that the next frames are tracked against (every frame with reference=previous).

// ---- parameters -------------------------------------------------------------------------------------

template <class T>
std::string commaList(const cv::Mat& values) {
  std::vector<std::string> items;
  for (int i = 0; i < int(values.total()); ++i) items.push_back(fmt::format("{}", values.at<T>(i)));
  return fmt::format("{}", fmt::join(items, ","));
}

// OpenCV keeps its float defaults in doubles (0.07f is 0.07000000029802322): as the float they were.
std::string decimal(double value) { return fmt::format("{}", float(value)); }

// The odometry parameters, with OpenCV's defaults read from a default-made RgbdICPOdometry (the
// three methods share them; the photometric ones only apply to rgbd and rgbd-icp).
std::vector<ParamSpec> odometryParams() {
  using T = ParamType;
  const cv::Ptr<cv::rgbd::RgbdICPOdometry> d = cv::rgbd::RgbdICPOdometry::create();
  const std::string iterations = commaList<int>(d->getIterationCounts());
  const std::string gradients = commaList<float>(d->getMinGradientMagnitudes());
  return {
      {"method", T::choice, "rgbd", 0, 0,
       "rgbd: RgbdOdometry (photometric and depth), rgbd-icp: RgbdICPOdometry, icp: ICPOdometry (depth only)",
       {"rgbd", "rgbd-icp", "icp"}},
      {"reference", T::choice, "previous", 0, 0, "what a frame is tracked against: the previous frame or a keyframe",
       {"previous", "keyframe"}},
      {"keyframe.max_translation", T::real, "0.05", 0, 10,
       "reference=keyframe: a new keyframe once the camera is this far from the last (m)"},
      {"keyframe.max_rotation", T::real, "5", 0, 180,
       "reference=keyframe: ... or has turned this far from it (degrees)"},
      cameraParamSpec(),
      {"min_depth", T::real, decimal(d->getMinDepth()), 0, 100, "depths at or below are ignored (m)"},
      {"max_depth", T::real, decimal(d->getMaxDepth()), 0, 100, "depths at or above are ignored (m)"},
      {"max_depth_diff", T::real, decimal(d->getMaxDepthDiff()), 0, 10,
       "correspondences whose depths differ more are rejected (m)"},
      {"iterations", T::integers, iterations, 0, 1000,
       "iterations per pyramid level, finest first (the count of levels is the list's length)"},
      {"min_gradient_magnitudes", T::reals, gradients, 0, 100000,
       "rgbd, rgbd-icp: per level, pixels of weaker intensity gradient are not used"},
      {"max_points_part", T::real, decimal(d->getMaxPointsPart()), 0.0001, 1,
       "the share of a level's pixels used at most"},
      {"max_translation", T::real, decimal(d->getMaxTranslation()), 0, 100,
       "a frame whose motion from its reference is larger fails to track (m)"},
      {"max_rotation", T::real, decimal(d->getMaxRotation()), 0, 180, "... or whose rotation is larger (degrees)"},
      {"threads", T::integer, "0", 0, 1024, "OpenCV's worker threads; 0: its default (one per core)"},
  };
}

// The parameters' combinations that OpenCV would reject with an assertion, as Errors naming them.
void checkCombinations(const ParamSet& params) {
  if (!(params.real("max_depth") > params.real("min_depth")))
    throw Error(fmt::format("parameters max_depth = {} and min_depth = {}: max_depth must be above min_depth",
                            params.text("max_depth"), params.text("min_depth")));
  const size_t levels = params.integers("iterations").size();
  if (params.choice("method") != "icp" && params.reals("min_gradient_magnitudes").size() != levels)
    throw Error(fmt::format(
        "parameter min_gradient_magnitudes = '{}': needs one value per pyramid level, as iterations = '{}' has",
        params.text("min_gradient_magnitudes"), params.text("iterations")));
}

// Odometry's common interface has no setters for the motion limits; each method has its own.
template <class Method>
cv::Ptr<cv::rgbd::Odometry> withMotionLimits(cv::Ptr<Method> odometry, const ParamSet& params) {
  odometry->setMaxTranslation(params.real("max_translation"));
  odometry->setMaxRotation(params.real("max_rotation"));
  return odometry;
}

cv::Ptr<cv::rgbd::Odometry> makeOdometry(const ParamSet& params, const Intrinsics& k) {
  const cv::Mat camera(cv::Matx33f(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1));
  const std::vector<int> iterations = params.integers("iterations");
  std::vector<float> gradients;
  for (double g : params.reals("min_gradient_magnitudes")) gradients.push_back(float(g));
  const float minDepth = float(params.real("min_depth")), maxDepth = float(params.real("max_depth"));
  const float maxDepthDiff = float(params.real("max_depth_diff")), pointsPart = float(params.real("max_points_part"));
  const std::string& method = params.choice("method");
  using namespace cv::rgbd;
  if (method == "rgbd")
    return withMotionLimits(
        RgbdOdometry::create(camera, minDepth, maxDepth, maxDepthDiff, iterations, gradients, pointsPart), params);
  if (method == "rgbd-icp")
    return withMotionLimits(
        RgbdICPOdometry::create(camera, minDepth, maxDepth, maxDepthDiff, pointsPart, iterations, gradients), params);
  return withMotionLimits(ICPOdometry::create(camera, minDepth, maxDepth, maxDepthDiff, pointsPart, iterations),
                          params);
}

// ---- the run ----------------------------------------------------------------------------------------

Eigen::Isometry3d toIsometry(const cv::Mat& rt) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = rt.at<double>(r, c);
  return Eigen::Isometry3d(m);
}

double rotationDegrees(const Eigen::Isometry3d& motion) {
  return Eigen::AngleAxisd(motion.rotation()).angle() * 180.0 / M_PI;
}

class OdometryRun : public SetRun {
 public:
  explicit OdometryRun(const SetRunContext& c)
      : method_(c.params.choice("method")),
        keyframes_(c.params.choice("reference") == "keyframe"),
        keyframeMaxTranslation_(c.params.real("keyframe.max_translation")),
        keyframeMaxRotation_(c.params.real("keyframe.max_rotation")),
        input_(c.dataset, cameraParam(c.params), c.report, c.console) {
    if (c.params.integer("threads") > 0) cv::setNumThreads(c.params.integer("threads"));
    odometry_ = makeOdometry(c.params, input_.camera());
    // A HostDevice for its host-clock timer, and to say in summary.json what ran the kernels.
    HostDevice device("opencv", fmt::format("OpenCV {} rgbd module, threads: {}", CV_VERSION, cv::getNumThreads()));
    c.report.device = device.info();
    timer_ = device.makeTimer(kKernelCount, c.timing);
  }

  std::optional<InputFrame> read() override { return input_.read(); }

  FrameOutcome process() override {
    timer_->begin(kConvert);
    cv::Ptr<cv::rgbd::OdometryFrame> current = convert(input_.frame());
    timer_->end(kConvert);
    FrameOutcome outcome;
    bool keyframe = true;
    if (!reference_) {
      outcome.tracked = true;  // the first frame defines the world frame
      makeReference(current);
    } else {
      outcome.trackingAttempted = true;
      timer_->begin(kOdometry);
      const std::optional<Eigen::Isometry3d> motion = compute(current);
      timer_->end(kOdometry);
      outcome.tracked = motion.has_value();
      keyframe = track(current, motion);
    }
    outcome.pose = pose_;
    outcome.columns = {double(keyframe)};
    return outcome;
  }

  KernelTimer& timer() override { return *timer_; }
  const Trajectory& groundTruth() const override { return input_.groundTruth(); }

 private:
  // The frame as OpenCV's odometry takes it: depth in float metres (NaN where there is no reading)
  // and, for the photometric methods, 8-bit grey.
  cv::Ptr<cv::rgbd::OdometryFrame> convert(const RgbdFrame& frame) const {
    const uint2 size = input_.size();
    const int rows = int(size.y), cols = int(size.x);
    const cv::Mat depthMm(rows, cols, CV_16UC1, const_cast<uint16_t*>(frame.depthMm.data()));
    cv::Mat depth, grey;
    cv::rgbd::rescaleDepth(depthMm, CV_32F, depth, 1000.0);
    if (method_ != "icp") {
      if (frame.rgb.empty())
        throw Error(fmt::format("frame {}: the dataset has no colour images, which method={} needs (icp does not)",
                                frame.index, method_));
      if (frame.rgbSize.x != size.x || frame.rgbSize.y != size.y)
        throw Error(fmt::format("frame {}: colour image is {}x{}, the depth image {}x{}; the methods using colour "
                                "need them registered and of one size",
                                frame.index, frame.rgbSize.x, frame.rgbSize.y, size.x, size.y));
      const cv::Mat rgb(rows, cols, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
      cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    }
    return cv::makePtr<cv::rgbd::OdometryFrame>(grey, depth);
  }

  // The motion mapping the current camera's points into the reference camera's (OpenCV's Rt);
  // empty when the frame fails to track. compute adds the pyramids it builds to both frames.
  std::optional<Eigen::Isometry3d> compute(cv::Ptr<cv::rgbd::OdometryFrame>& current) {
    cv::Mat rt;
    try {
      if (!odometry_->compute(current, reference_, rt, cv::Mat(guess_))) return std::nullopt;
    } catch (const cv::Exception& e) {
      const RgbdFrame& frame = input_.frame();
      throw Error(
          fmt::format("frame {} (t = {:.6f}): OpenCV odometry failed: {}", frame.index, frame.timestamp, e.what()));
    }
    return toIsometry(rt);
  }

  void makeReference(const cv::Ptr<cv::rgbd::OdometryFrame>& frame) {
    reference_ = frame;
    referencePose_ = pose_;
    guess_ = cv::Matx44d::eye();
  }

  // Moves the pose by `motion` (it stays where it was when the frame failed to track); returns
  // whether the frame became the reference.
  bool track(const cv::Ptr<cv::rgbd::OdometryFrame>& current, const std::optional<Eigen::Isometry3d>& motion) {
    if (motion) pose_ = referencePose_ * *motion;
    if (!keyframes_ || !motion || motion->translation().norm() > keyframeMaxTranslation_ ||
        rotationDegrees(*motion) > keyframeMaxRotation_) {
      makeReference(current);
      return true;
    }
    // Against a keyframe, the last motion from it is the best guess for the next frame's.
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) guess_(r, c) = (*motion)(r, c);
    return false;
  }

  const std::string method_;
  const bool keyframes_;
  const double keyframeMaxTranslation_, keyframeMaxRotation_;
  RgbdInput input_;
  cv::Ptr<cv::rgbd::Odometry> odometry_;
  std::unique_ptr<KernelTimer> timer_;
  cv::Ptr<cv::rgbd::OdometryFrame> reference_;
  Eigen::Isometry3d referencePose_ = Eigen::Isometry3d::Identity(), pose_ = Eigen::Isometry3d::Identity();
  cv::Matx44d guess_ = cv::Matx44d::eye();  // the initial motion compute starts from
};

KernelSetDescriptor opencvRgbdSet() {
  KernelSetDescriptor set;
  set.name = "opencv_rgbd";
  set.description = "OpenCV's RGB-D odometry (rgbd module: RgbdOdometry, RgbdICPOdometry, ICPOdometry)";
  set.layout = makeLayout(set.name, kKernels, kStages, {}, {{"keyframe", ColumnSpec::flag}});
  set.params = odometryParams;
  set.checkParams = checkCombinations;
  set.datasetKind = "rgbd";
  set.datasetDefaults = colourTrackingDatasetDefaults();  // the frames dnaslam reads (rgbd_input.h)
  set.start = [](const SetRunContext& c) { return std::make_unique<OdometryRun>(c); };
  set.ownBackend = "opencv";
  return set;
}

}  // namespace
}  // namespace slamperf

int main(int argc, char** argv) {
  slamperf::addKernelSet(slamperf::opencvRgbdSet());
  return slamperf::runProgram(argc, argv, "slamperf_opencv_odometry");
}
