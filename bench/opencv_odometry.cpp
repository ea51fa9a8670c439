// slamperf_opencv_odometry: OpenCV's RGB-D odometry (opencv_contrib's rgbd module: RgbdOdometry,
// RgbdICPOdometry, ICPOdometry) over a slamperf dataset, as a peer to compare slamperf's kernel
// sets with. It opens datasets as slamperf does (tum:<dir>, synthetic:<scene>, raw:<file>) and
// writes a run folder of the same files, through the harness's own writers: frames.csv,
// trajectory.txt, groundtruth.txt (when the dataset has ground truth) and summary.json, so that
// `slamperf report` and `slamperf eval` read it beside slamperf's runs.
//
// Each frame is timed with the host's steady clock in two parts: "convert" (depth in mm to
// OpenCV's float metres, no reading = NaN, as its rescaleDepth does; RGB to 8-bit grey) and
// "odometry" (one Odometry::compute call, frame 1 onwards). compute builds the new frame's
// pyramids and the reference frame's gradients or normals; a reference keeps the pyramids built
// when it was the new frame, so each call prepares about one frame, as a tracker running live would.
//
// The reference is the previous frame (frame to frame, OpenCV's own sample), or with
// reference=keyframe the last keyframe, replaced once the camera has moved keyframe.max_translation
// or keyframe.max_rotation from it, or when a frame fails to track. A failed frame keeps the pose
// before it (OpenCV's sample too) and is written with tracked = 0.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include "common/error.h"
#include "common/params.h"
#include "config.h"
#include "datasets/dataset.h"
#include "interrupt.h"
#include "machine.h"
#include "profile.h"
#include "report.h"
#include "run_folder.h"
#include "trajectory.h"

namespace slamperf {
namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kProgram = "slamperf_opencv_odometry";

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// ---- parameters -----------------------------------------------------------------------------------

// A focal length of 0 or below makes OpenCV's projection meaningless without any error.
std::string positiveFocalLengths(const std::vector<double>& camera) {
  if (camera.size() == 4 && !(camera[0] > 0 && camera[1] > 0))
    return "the focal lengths fx and fy (the first two numbers) must be above 0";
  return "";
}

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
ParamSet odometryParams() {
  using T = ParamType;
  const cv::Ptr<cv::rgbd::RgbdICPOdometry> d = cv::rgbd::RgbdICPOdometry::create();
  const std::string iterations = commaList<int>(d->getIterationCounts());
  const std::string gradients = commaList<float>(d->getMinGradientMagnitudes());
  return ParamSet({
      {"method", T::choice, "rgbd", 0, 0,
       "rgbd: RgbdOdometry (photometric and depth), rgbd-icp: RgbdICPOdometry, icp: ICPOdometry (depth only)",
       {"rgbd", "rgbd-icp", "icp"}},
      {"reference", T::choice, "previous", 0, 0, "what a frame is tracked against: the previous frame or a keyframe",
       {"previous", "keyframe"}},
      {"keyframe.max_translation", T::real, "0.05", 0, 10,
       "reference=keyframe: a new keyframe once the camera is this far from the last (m)"},
      {"keyframe.max_rotation", T::real, "5", 0, 180,
       "reference=keyframe: ... or has turned this far from it (degrees)"},
      {"camera", T::reals, "", -100000, 100000, "fx,fy,cx,cy of the depth image; empty: from the dataset", {},
       {0, 4}, positiveFocalLengths},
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
      {"max_rotation", T::real, decimal(d->getMaxRotation()), 0, 180,
       "... or whose rotation is larger (degrees)"},
      {"threads", T::integer, "0", 0, 1024, "OpenCV's worker threads; 0: its default (one per core)"},
  });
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

// ---- the run --------------------------------------------------------------------------------------

struct Options {
  std::string dataset, out;
  std::vector<std::string> params;  // key=value, in order; --method and --camera among them
  std::optional<size_t> frames;
  size_t warmup = 0;
  bool force = false, quiet = false;
};

KernelSetLayout odometryLayout(const std::string& set) {
  KernelSetLayout layout;
  layout.set = set;
  layout.kernels = {"convert", "odometry"};
  layout.kernelStage = {0, 1};
  layout.stages = {"preprocessing", "tracking"};  // kfusion's names for the same work
  layout.inComputation = {true, true};
  return layout;
}
enum Kernel { kConvert = 0, kOdometry = 1 };

Eigen::Isometry3d toIsometry(const cv::Mat& rt) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = rt.at<double>(r, c);
  return Eigen::Isometry3d(m);
}

double rotationDegrees(const Eigen::Isometry3d& motion) {
  return Eigen::AngleAxisd(motion.rotation()).angle() * 180.0 / M_PI;
}

// Fewer tracked frames than this share of the frames after the first mark the trajectory as that
// of a lost camera (as slamperf run does).
constexpr double kMinTrackedShare = 0.5;
// Ground truth is written for the processed frames' time span, widened by the association window.
constexpr double kGroundTruthMargin = 0.02;

class OdometryRun {
 public:
  OdometryRun(const Options& options, ParamSet params, RunFolder& folder)
      : options_(options), params_(std::move(params)), folder_(folder) {
    const std::string method = params_.choice("method");
    report_.set = "opencv-" + method;
    report_.backend = "opencv";
    report_.outDir = folder_.dir();
    report_.machine = machineInfo();
    report_.build = buildInfo();
    report_.startedUtc = utcNow();
    report_.datasetSpec = options_.dataset;
    report_.frameLimit = options_.frames;
    report_.params = params_;
    report_.timing = TimingMode::events;  // the host clock, as slamperf's CPU backends
    report_.warmupFrames = options_.warmup;
    report_.layout = odometryLayout(report_.set);
  }

  // Runs to the end, the first error or an interrupt; the folder is complete either way, unless it
  // still holds a previous run (--force and a failure before this run was set up).
  void execute() {
    const Clock::time_point start = Clock::now();
    try {
      if (!folder_.holdsPreviousRun()) startWriting();
      setUp();
      stopIfInterrupted();
      if (!csv_) startWriting();
      processFrames();
      report_.status = "complete";
    } catch (const std::exception& e) {
      report_.status = "failed";
      report_.error = e.what();
      report_.elapsedS = msSince(start) / 1000;
      if (csv_) {
        try {
          finish();
        } catch (const std::exception& second) {  // the first error is the one to report
          std::fprintf(stderr, "%s: warning: could not write all results: %s\n", kProgram, second.what());
        }
      }
      throw;
    }
    report_.elapsedS = msSince(start) / 1000;
    finish();
  }

  const RunReport& report() const { return report_; }

 private:
  std::string path(const std::string& name) const { return folder_.path(name); }

  void startWriting() {
    folder_.removePreviousRun();
    csv_ = std::make_unique<FramesCsv>(path("frames.csv"), report_.layout);
  }

  void setUp() {
    dataset_ = openRgbdDataset(options_.dataset);
    report_.datasetDescription = dataset_->description();
    report_.datasetFrames = dataset_->frameCount();
    report_.inputSize = dataset_->depthSize();
    const std::vector<double> given = params_.reals("camera");
    std::optional<Intrinsics> camera = dataset_->intrinsics();
    report_.cameraSource = dataset_->intrinsicsSource();
    if (given.size() == 4) {
      camera = Intrinsics{float(given[0]), float(given[1]), float(given[2]), float(given[3])};
      report_.cameraSource = "parameter camera";
    }
    if (!camera)
      throw Error(fmt::format("dataset '{}' has no camera intrinsics: give --camera fx,fy,cx,cy", options_.dataset));
    report_.camera = camera;
    if (!options_.quiet)
      std::cout << fmt::format("camera: fx {} fy {} cx {} cy {} ({})\n", camera->fx, camera->fy, camera->cx,
                               camera->cy, report_.cameraSource)
                << std::flush;
    if (params_.integer("threads") > 0) cv::setNumThreads(params_.integer("threads"));
    usesColour_ = params_.choice("method") != "icp";
    odometry_ = makeOdometry(params_, *camera);
    report_.device = DeviceInfo{
        "opencv", report_.machine.cpu,
        fmt::format("OpenCV {} rgbd module, threads: {}", CV_VERSION, cv::getNumThreads())};
  }

  void processFrames() {
    RgbdFrame frame;
    while (!options_.frames || report_.frames.size() < *options_.frames) {
      stopIfInterrupted();
      const Clock::time_point readStart = Clock::now();
      if (!dataset_->next(frame)) break;
      const double readMs = msSince(readStart);
      FrameRecord& record = processFrame(frame);
      record.readMs = readMs;
      csv_->append(record);
    }
  }

  // The frame as OpenCV's odometry takes it: depth in float metres (NaN where there is no reading)
  // and, for the photometric methods, 8-bit grey.
  cv::Ptr<cv::rgbd::OdometryFrame> convert(const RgbdFrame& frame) const {
    const uint2 size = report_.inputSize.value();
    if (frame.depthSize.x != size.x || frame.depthSize.y != size.y)
      throw Error(fmt::format("frame {} (t = {:.6f}): depth image is {}x{}, expected {}x{} as the dataset's first",
                              frame.index, frame.timestamp, frame.depthSize.x, frame.depthSize.y, size.x, size.y));
    const int rows = int(size.y), cols = int(size.x);
    const cv::Mat depthMm(rows, cols, CV_16UC1, const_cast<uint16_t*>(frame.depthMm.data()));
    cv::Mat depth, grey;
    cv::rgbd::rescaleDepth(depthMm, CV_32F, depth, 1000.0);
    if (usesColour_) {
      if (frame.rgb.empty())
        throw Error(fmt::format("frame {}: the dataset has no colour images, which method={} needs (icp does not)",
                                frame.index, params_.choice("method")));
      if (frame.rgbSize.x != size.x || frame.rgbSize.y != size.y)
        throw Error(fmt::format("frame {}: colour image is {}x{}, the depth image {}x{}; the methods using colour "
                                "need them registered and of one size",
                                frame.index, frame.rgbSize.x, frame.rgbSize.y, size.x, size.y));
      const cv::Mat rgb(rows, cols, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
      cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    }
    return cv::makePtr<cv::rgbd::OdometryFrame>(grey, depth);
  }

  FrameRecord& processFrame(const RgbdFrame& frame) {
    FrameRecord record;
    record.frame = report_.frames.size();
    record.timestamp = frame.timestamp;
    record.warmup = record.frame < options_.warmup;
    record.kernelMs.assign(report_.layout.kernels.size(), 0.0);
    record.kernelCalls.assign(report_.layout.kernels.size(), 0);
    const Clock::time_point start = Clock::now();
    cv::Ptr<cv::rgbd::OdometryFrame> current = convert(frame);
    record.kernelMs[kConvert] = msSince(start);
    record.kernelCalls[kConvert] = 1;
    if (!reference_) {
      record.tracked = true;  // the first frame defines the world frame
      makeReference(current, pose_);
    } else {
      const Clock::time_point odometryStart = Clock::now();
      cv::Mat rt;
      bool tracked = false;
      try {
        tracked = odometry_->compute(current, reference_, rt, cv::Mat(guess_));
      } catch (const cv::Exception& e) {
        throw Error(fmt::format("frame {} (t = {:.6f}): OpenCV odometry failed: {}", frame.index, frame.timestamp,
                                e.what()));
      }
      record.kernelMs[kOdometry] = msSince(odometryStart);
      record.kernelCalls[kOdometry] = 1;
      track(current, tracked ? std::optional<Eigen::Isometry3d>(toIsometry(rt)) : std::nullopt);
      record.tracked = tracked;
    }
    record.hostWallMs = msSince(start);
    record.pose = pose_;
    estimate_.push_back({frame.timestamp, pose_});
    if (frame.hasGroundTruth) frameGroundTruth_.push_back({frame.timestamp, frame.groundTruth});
    report_.frames.push_back(std::move(record));
    return report_.frames.back();
  }

  void makeReference(const cv::Ptr<cv::rgbd::OdometryFrame>& frame, const Eigen::Isometry3d& pose) {
    reference_ = frame;
    referencePose_ = pose;
    guess_ = cv::Matx44d::eye();
  }

  // `motion` maps the current camera's points into the reference camera's (OpenCV's Rt), or is
  // empty when the frame failed to track: the pose then stays where it was.
  void track(const cv::Ptr<cv::rgbd::OdometryFrame>& current, const std::optional<Eigen::Isometry3d>& motion) {
    if (motion) pose_ = referencePose_ * *motion;
    const bool keyframes = params_.choice("reference") == "keyframe";
    if (!keyframes || !motion || motion->translation().norm() > params_.real("keyframe.max_translation") ||
        rotationDegrees(*motion) > params_.real("keyframe.max_rotation")) {
      makeReference(current, pose_);
      return;
    }
    // Against a keyframe, the last motion from it is the best guess for the next frame's.
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) guess_(r, c) = (*motion)(r, c);
  }

  const Trajectory& groundTruth() const {
    if (dataset_ && !dataset_->groundTruth().empty()) return dataset_->groundTruth();
    return frameGroundTruth_;
  }

  Trajectory groundTruthOfRun() const {
    Trajectory span;
    if (estimate_.empty()) return span;
    const auto earlier = [](const StampedPose& a, const StampedPose& b) { return a.time < b.time; };
    const auto [first, last] = std::minmax_element(estimate_.begin(), estimate_.end(), earlier);
    for (const StampedPose& pose : groundTruth())
      if (pose.time >= first->time - kGroundTruthMargin && pose.time <= last->time + kGroundTruthMargin)
        span.push_back(pose);
    return span;
  }

  void evaluate() {
    if (!dataset_) {
      report_.accuracy.ateUnavailable = report_.accuracy.rpeUnavailable =
          "not evaluated: the run stopped before its dataset and ground truth were read (see error)";
      return;
    }
    report_.accuracy = evaluateAccuracy(groundTruth(), estimate_);
    size_t tracked = 0;
    for (const FrameRecord& f : report_.frames) tracked += f.frame > 0 && f.tracked;
    const size_t attempted = report_.frames.empty() ? 0 : report_.frames.size() - 1;
    if (attempted == 0 || double(tracked) >= kMinTrackedShare * double(attempted)) return;
    report_.trackingFailed = true;
    report_.warnings.push_back(fmt::format(
        "tracking failed on most frames: {} of the {} frames after the first were tracked; the trajectory and "
        "its accuracy show a lost camera, not the method (check the camera and the depth range)",
        tracked, attempted));
  }

  // Every file is attempted, so that one that cannot be written costs only itself; the first error
  // is thrown after.
  void finish() {
    evaluate();
    std::optional<Error> firstError;
    const auto attempt = [&](const auto& write) {
      try {
        write();
      } catch (const Error& e) {
        if (!firstError) firstError = e;
      }
    };
    attempt([&] { writeTumTrajectory(path("trajectory.txt"), estimate_); });
    const Trajectory truth = groundTruthOfRun();
    if (!truth.empty()) attempt([&] { writeTumTrajectory(path("groundtruth.txt"), truth); });
    attempt([&] { writeSummary(path("summary.json"), report_); });
    if (firstError) throw *firstError;
  }

  const Options& options_;
  ParamSet params_;
  RunFolder& folder_;
  RunReport report_;
  std::unique_ptr<FramesCsv> csv_;
  std::unique_ptr<RgbdDataset> dataset_;
  cv::Ptr<cv::rgbd::Odometry> odometry_;
  bool usesColour_ = true;
  cv::Ptr<cv::rgbd::OdometryFrame> reference_;
  Eigen::Isometry3d referencePose_ = Eigen::Isometry3d::Identity(), pose_ = Eigen::Isometry3d::Identity();
  cv::Matx44d guess_ = cv::Matx44d::eye();  // the initial motion compute starts from
  Trajectory estimate_, frameGroundTruth_;
};

std::string parameterHelp(const ParamSet& params) {
  std::string text = "Parameters (--param key=value; defaults are OpenCV's):\n";
  for (const ParamSpec& spec : params.specs())
    text += fmt::format("  {} = {}  ({}) {}\n", spec.name, spec.defaultValue.empty() ? "''" : spec.defaultValue,
                        typeName(spec), spec.description);
  return text;
}

int runOdometryCommandLine(int argc, char** argv) {
  ParamSet params = odometryParams();
  CLI::App app{
      "OpenCV's RGB-D odometry over a slamperf dataset, writing a run folder that `slamperf report` and "
      "`slamperf eval` read.",
      kProgram};
  app.footer(parameterHelp(params));
  Options options;
  std::string method, reference, camera, frames, warmup;
  app.add_option("--dataset,-d", options.dataset, "synthetic:<scene>[,opts], tum:<dir> or raw:<file>")->required();
  app.add_option("--out,-o", options.out, "run folder")->required();
  app.add_option("--method,-m", method, "rgbd (default), rgbd-icp or icp (as --param method=...)");
  app.add_option("--reference", reference, "previous (default) or keyframe (as --param reference=...)");
  app.add_option("--camera", camera, "fx,fy,cx,cy, overriding the dataset's (as --param camera=...)");
  app.add_option("--param,-p", options.params, "key=value; repeatable (see below)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--frames,-n", frames, "frames to process, warm-up included (default: all)");
  app.add_option("--warmup,-w", warmup, "leading frames run and recorded, but kept out of the statistics");
  app.add_flag("--force", options.force, "replace a previous run in the --out folder");
  app.add_flag("--quiet,-q", options.quiet, "no table at the end");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "%s: error: %s (see '%s --help')\n", kProgram, e.what(), kProgram);
    return 2;
  }
  applyParams(params, [&] {
    std::vector<ParamAssignment> assignments;
    for (const std::string& p : options.params) assignments.push_back(parseParamArgument(p));
    // The named options are applied last, as the more specific way to say the same.
    if (app.count("--method")) assignments.push_back({"method", method, "--method"});
    if (app.count("--reference")) assignments.push_back({"reference", reference, "--reference"});
    if (app.count("--camera")) assignments.push_back({"camera", camera, "--camera"});
    return assignments;
  }());
  checkCombinations(params);
  if (app.count("--frames")) options.frames = parseCount(frames, "--frames", 1);
  if (app.count("--warmup")) options.warmup = parseCount(warmup, "--warmup", 0);

  RunFolder folder(options.out, options.force);
  OdometryRun run(options, std::move(params), folder);
  try {
    run.execute();
  } catch (...) {
    std::cout << (folder.holdsPreviousRun()
                      ? fmt::format("run folder: {} (unchanged: it still holds the previous run)\n", folder.dir())
                      : fmt::format("run folder (failed run): {}\n", folder.dir()))
              << std::flush;
    throw;
  }
  if (!options.quiet) printRunTable(std::cout, run.report());
  std::cout << fmt::format("run folder: {}\n", folder.dir()) << std::flush;
  for (const std::string& warning : run.report().warnings)
    std::fprintf(stderr, "%s: warning: %s\n", kProgram, warning.c_str());
  return 0;
}

}  // namespace
}  // namespace slamperf

// Errors become one line on stderr: exit 2 for bad input, 128 + the signal for an interrupt, 1 for
// an internal error (as slamperf).
int main(int argc, char** argv) {
  slamperf::installInterruptHandlers();
  try {
    const int status = slamperf::runOdometryCommandLine(argc, argv);
    slamperf::stopIfInterrupted();
    return status;
  } catch (const slamperf::Interrupted& e) {
    std::fprintf(stderr, "%s: %s\n", slamperf::kProgram, e.what());
    return 128 + e.signal();
  } catch (const slamperf::Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", slamperf::kProgram, e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: out of memory\n", slamperf::kProgram);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", slamperf::kProgram, e.what());
    return 1;
  }
  return 2;
}
