// KinectFusion as the harness runs it: its descriptor (kernels, stages, columns, parameters, an
// RGB-D stream) and its SetRun, which reads depth frames and drives kfusion::Pipeline.
#include "sets/sets.h"

#include <fmt/format.h>

#include "host_memory.h"
#include "kfusion/pipeline.h"
#include "memory_fit.h"
#include "registry.h"
#include "report.h"
#include "rgbd_input.h"

namespace slamperf {
namespace {

// The columns of frames.csv after the common ones, in FrameOutcome::columns' order.
enum Column { kIntegrated, kRendered, kIcpIterations, kResidual, kInlierFraction };

class KFusionRun : public SetRun {
 public:
  explicit KFusionRun(const SetRunContext& c)
      : params_(kfusion::fromParams(c.params)),
        trackingRate_(size_t(params_.trackingRate)),
        input_(c.dataset, params_.camera, c.report, c.console) {
    const MemoryUse use = memoryUse();
    if (!runsOnGpu(c.backend))  // a CPU backend's buffers are host memory (OpenCL on a CPU device too)
      if (const std::optional<HostMemory> host = availableHostMemory()) checkFitsHost(volumeSetting(c), use, *host);
    kernels_ = makeKernels<kfusion::Kernels>("kfusion", c.backend, c.params);
    c.report.device = kernels_->device().info();
    if (const std::optional<DeviceMemory> device = kernels_->device().memory())
      checkFitsDevice(volumeSetting(c), use, *device, c.report.device->name);
    timer_ = kernels_->device().makeTimer(kfusion::kKernelCount, c.timing);
    pipeline_ = std::make_unique<kfusion::Pipeline>(*kernels_, params_, input_.size(), input_.camera(), *timer_);
  }

  std::optional<InputFrame> read() override { return input_.read(); }

  FrameOutcome process() override {
    const kfusion::FrameStatus status = pipeline_->processFrame(input_.frame().depthMm.data());
    FrameOutcome outcome;
    outcome.pose = pipeline_->pose();
    outcome.tracked = status.tracked;
    outcome.trackingAttempted = frame_ > 0 && frame_ % trackingRate_ == 0;
    outcome.rendered = status.rendered;
    outcome.columns = {double(status.integrated), double(status.rendered), double(status.icpIterations),
                       double(status.residual), double(status.inlierFraction)};
    ++frame_;
    return outcome;
  }

  KernelTimer& timer() override { return *timer_; }
  const Trajectory& groundTruth() const override { return input_.groundTruth(); }

  std::vector<RenderImage> renders() const override {
    return {{"depth", &pipeline_->depthRender()},
            {"track", &pipeline_->trackRender()},
            {"volume", &pipeline_->volumeRender()}};
  }

 private:
  kfusion::MemoryNeeds needs() const { return kfusion::memoryNeeds(params_, input_.size()); }
  MemoryUse memoryUse() const { return {"TSDF volume", needs().volumeBytes, "images", needs().imageBytes}; }

  static bool runsOnGpu(const std::string& backend) {
    for (const auto& b : listBackends())
      if (b.name == backend) return b.gpu;
    return false;
  }

  static std::string volumeSetting(const SetRunContext& c) {
    const std::vector<int> resolution = c.params.integers("volume.resolution");
    const bool cube = resolution[0] == resolution[1] && resolution[1] == resolution[2];
    return "volume.resolution=" + (cube ? std::to_string(resolution[0]) : c.params.text("volume.resolution"));
  }

  kfusion::Params params_;
  size_t trackingRate_;
  RgbdInput input_;
  std::unique_ptr<kfusion::Kernels> kernels_;
  std::unique_ptr<KernelTimer> timer_;
  std::unique_ptr<kfusion::Pipeline> pipeline_;
  size_t frame_ = 0;
};

}  // namespace

KernelSetDescriptor kfusionSet() {
  KernelSetDescriptor set;
  set.name = "kfusion";
  set.description = "KinectFusion dense depth fusion (as SLAMBench's KFusion)";
  set.layout = makeLayout("kfusion", kfusion::kKernels, kfusion::kStages, {kfusion::kRendering},
                          {{"integrated", ColumnSpec::flag},
                           {"rendered", ColumnSpec::flag},
                           {"icp_iterations", ColumnSpec::count},
                           {"residual_m", ColumnSpec::real},
                           {"inlier_fraction", ColumnSpec::real}});
  set.params = kfusion::paramSpecs;
  set.datasetKind = "rgbd";
  // No dataset defaults: kfusion reads depth only, as recorded, so its figures stay comparable with
  // SLAMBench's, which ignores the lens distortion.
  set.start = [](const SetRunContext& c) { return std::make_unique<KFusionRun>(c); };
  return set;
}

}  // namespace slamperf
