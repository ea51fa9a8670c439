// DNA-SLAM as the harness runs it: its descriptor (kernels, stages, columns, parameters, an RGB-D
// stream) and its SetRun, which reads depth and colour frames and drives dnaslam::Pipeline.
#include <fmt/format.h>

#include "dnaslam/pipeline.h"
#include "registry.h"
#include "report.h"
#include "rgbd_input.h"
#include "sets/sets.h"

namespace slamperf {
namespace {

class DnaSlamRun : public SetRun {
 public:
  explicit DnaSlamRun(const SetRunContext& c)
      : params_(dnaslam::fromParams(c.params)), input_(c.dataset, params_.camera, c.report, c.console) {
    kernels_ = makeKernels<dnaslam::Kernels>("dnaslam", c.backend, c.params);
    c.report.device = kernels_->device().info();
    timer_ = kernels_->device().makeTimer(dnaslam::kKernelCount, c.timing);
    pipeline_ = std::make_unique<dnaslam::Pipeline>(*kernels_, params_, input_.size(), input_.camera(), *timer_);
  }

  std::optional<InputFrame> read() override {
    std::optional<InputFrame> frame = input_.read();
    if (frame && input_.frame().rgb.empty())
      throw Error(fmt::format("frame {} (t = {:.6f}): the dataset has no colour image, which dnaslam's "
                              "photometric residuals need",
                              input_.frame().index, input_.frame().timestamp));
    return frame;
  }

  FrameOutcome process() override {
    const RgbdFrame& frame = input_.frame();
    const dnaslam::FrameStatus status = pipeline_->processFrame(frame.depthMm.data(), frame.rgb.data());
    FrameOutcome outcome;
    outcome.pose = pipeline_->pose();
    outcome.tracked = status.tracked;
    outcome.trackingAttempted = frames_++ > 0;
    outcome.columns = {double(status.keyframe), double(status.iterations), double(status.residual),
                       double(status.validFraction)};
    return outcome;
  }

  KernelTimer& timer() override { return *timer_; }
  const Trajectory& groundTruth() const override { return input_.groundTruth(); }

 private:
  dnaslam::Params params_;
  RgbdInput input_;
  std::unique_ptr<dnaslam::Kernels> kernels_;
  std::unique_ptr<KernelTimer> timer_;
  std::unique_ptr<dnaslam::Pipeline> pipeline_;
  size_t frames_ = 0;
};

}  // namespace

KernelSetDescriptor dnaslamSet() {
  KernelSetDescriptor set;
  set.name = "dnaslam";
  set.description = "DNA-SLAM dense RGB-D odometry (DVO-style, noise-aware weighting)";
  set.layout = makeLayout("dnaslam", dnaslam::kKernels, dnaslam::kStages, {},
                          {{"keyframe", ColumnSpec::flag},
                           {"iterations", ColumnSpec::count},
                           {"residual", ColumnSpec::real},
                           {"valid_fraction", ColumnSpec::real}});
  set.params = dnaslam::paramSpecs;
  set.datasetKind = "rgbd";
  set.datasetDefaults = colourTrackingDatasetDefaults();  // undistort=yes, time=colour (rgbd_input.h)
  set.start = [](const SetRunContext& c) { return std::make_unique<DnaSlamRun>(c); };
  return set;
}

}  // namespace slamperf
