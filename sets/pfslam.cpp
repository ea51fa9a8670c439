// The particle filter as the harness runs it: its descriptor (steps, stages, columns, parameters,
// a laser dataset, planar alignment for the accuracy) and its SetRun, which reads scans and drives
// pfslam::Pipeline, and writes the map (map.png) with the run's results.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <ostream>

#include "datasets/laser.h"
#include "image_io.h"
#include "pfslam/pipeline.h"
#include "registry.h"
#include "report.h"
#include "sets/sets.h"

namespace slamperf {
namespace {

// Cells around the mapped ones kept in map.png.
constexpr int kMapMargin = 20;

class PfSlamRun : public SetRun {
 public:
  explicit PfSlamRun(const SetRunContext& c) : params_(pfslam::fromParams(c.params)) {
    dataset_ = openLaserDataset(c.dataset);
    c.report.datasetDescription = dataset_->description();
    c.report.datasetFrames = dataset_->frameCount();
    const LaserGeometry& g = dataset_->geometry();
    if (c.console)
      *c.console << fmt::format("laser: {} beams from {:.1f} deg, {:.3f} deg apart, max range {} m; accuracy "
                                "against the dataset's {}\n",
                                g.beams, g.angleMin * 180 / M_PI, g.angleStep * 180 / M_PI, g.maxRange,
                                dataset_->referenceKind());
    kernels_ = makeKernels<pfslam::Kernels>("pfslam", c.backend, c.params);
    c.report.device = kernels_->device().info();
    timer_ = kernels_->device().makeTimer(pfslam::kKernelCount, c.timing);
    pipeline_ = std::make_unique<pfslam::Pipeline>(
        *kernels_, params_, pfslam::ScanGeometry{int(g.beams), g.angleMin, g.angleStep, g.maxRange}, *timer_);
  }

  std::optional<InputFrame> read() override {
    if (!dataset_->next(frame_)) return std::nullopt;
    if (frame_.ranges.size() != dataset_->geometry().beams)
      throw Error(fmt::format("scan {} (t = {:.6f}): {} ranges, the laser has {} beams", frame_.index,
                              frame_.timestamp, frame_.ranges.size(), dataset_->geometry().beams));
    InputFrame input;
    input.timestamp = frame_.timestamp;
    if (frame_.reference) input.groundTruth = toIsometry(*frame_.reference);
    return input;
  }

  FrameOutcome process() override {
    const Pose2& odometry = frame_.odometry;
    const pfslam::CycleStatus status =
        pipeline_->processScan({frame_.ranges.data(), {odometry.x, odometry.y, odometry.yaw}});
    const pfslam::PlanarPose& pose = pipeline_->pose();
    FrameOutcome outcome;
    outcome.pose = toIsometry({pose.x, pose.y, pose.yaw});
    outcome.tracked = std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.yaw);
    outcome.trackingAttempted = scans_++ > 0;
    outcome.columns = {double(status.resampled), status.ess, double(status.hits), double(status.changedCells)};
    return outcome;
  }

  KernelTimer& timer() override { return *timer_; }
  const Trajectory& groundTruth() const override { return dataset_->groundTruth(); }

  // map.png: the occupancy probability of the mapped part of the grid (black occupied, white free,
  // grey unknown), north up, one pixel a cell.
  void writeResults(const std::string& dir) const override {
    if (pipeline_->cycles() == 0) return;
    const pfslam::HostMap& map = pipeline_->map();
    const int w = map.grid.width, h = map.grid.height;
    int x0 = w, y0 = h, x1 = 0, y1 = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (map.logOdds[size_t(x) + size_t(w) * size_t(y)] != 0.0f)
          x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x + 1), y1 = std::max(y1, y + 1);
    if (x0 >= x1) return;  // nothing mapped
    x0 = std::max(x0 - kMapMargin, 0), y0 = std::max(y0 - kMapMargin, 0);
    x1 = std::min(x1 + kMapMargin, w), y1 = std::min(y1 + kMapMargin, h);
    const int pw = x1 - x0, ph = y1 - y0;
    std::vector<uint8_t> pixels(size_t(pw) * size_t(ph));
    for (int row = 0; row < ph; ++row)
      for (int x = x0; x < x1; ++x) {
        const int y = y1 - 1 - row;  // north up
        const double l = map.logOdds[size_t(x) + size_t(w) * size_t(y)];
        const double free = 1.0 / (1.0 + std::exp(l));  // 1 - the occupancy probability
        pixels[size_t(x - x0) + size_t(pw) * size_t(row)] = uint8_t(std::lround(255 * free));
      }
    writePng(dir + "/map.png", pixels.data(), {unsigned(pw), unsigned(ph)}, 1);
  }

 private:
  pfslam::Params params_;
  std::unique_ptr<LaserDataset> dataset_;
  std::unique_ptr<pfslam::Kernels> kernels_;
  std::unique_ptr<KernelTimer> timer_;
  std::unique_ptr<pfslam::Pipeline> pipeline_;
  LaserFrame frame_;
  size_t scans_ = 0;
};

}  // namespace

KernelSetDescriptor pfslamSet() {
  KernelSetDescriptor set;
  set.name = "pfslam";
  set.description = "particle-filter SLAM on 2D laser scans with an occupancy grid";
  set.layout = makeLayout("pfslam", pfslam::kKernels, pfslam::kStages, {},
                          {{"resampled", ColumnSpec::flag},
                           {"ess_fraction", ColumnSpec::real},
                           {"hits", ColumnSpec::count},
                           {"changed_cells", ColumnSpec::count}});
  set.params = pfslam::paramSpecs;
  set.checkParams = pfslam::checkParams;
  set.datasetKind = "laser";
  set.defaultDataset = "synthetic:office";
  set.trajectoryAlignment = TrajectoryAlignment::planar;
  set.start = [](const SetRunContext& c) { return std::make_unique<PfSlamRun>(c); };
  return set;
}

}  // namespace slamperf
