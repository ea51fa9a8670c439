// The particle filter end to end (pfslam::Pipeline over laser datasets): on the synthetic office
// (datasets/synthetic_laser.cpp: 5% odometry drift, 1 cm range noise) the trajectory is within
// 10 cm RMSE of ground truth after a planar alignment, and openmp's is cpp's to the bit, scan
// for scan; on the Intel lab's corrected CARMEN log (when ../shared/data has it) the error against
// the log's reference poses stays bounded. Parameters that cannot make a grid are refused.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "cpp/host_device.h"
#include "datasets/laser.h"
#include "metrics.h"
#include "pfslam/pipeline.h"
#include "registry.h"
#include "run.h"
#include "run_support.h"
#include "testing/data.h"
#include "testing/pfslam_inputs.h"

namespace slamperf::pfslam {
namespace {

struct RunResult {
  Trajectory estimate, truth;
  std::vector<PlanarPose> poses;
  int resampled = 0;
};

// The set's default parameters on `backend`, over at most `scans` scans of `spec`.
RunResult runPipeline(const std::string& backend, const std::string& spec, size_t scans = SIZE_MAX) {
  const ParamSet params = pfslamtest::defaultParams();
  std::unique_ptr<Kernels> kernels = makeKernels<Kernels>("pfslam", backend, params);
  const std::unique_ptr<LaserDataset> data = openLaserDataset(spec);
  const LaserGeometry& g = data->geometry();
  HostTimer timer(kKernelCount);
  Pipeline pipeline(*kernels, fromParams(params), {int(g.beams), g.angleMin, g.angleStep, g.maxRange}, timer);
  RunResult out;
  LaserFrame frame;
  for (size_t i = 0; i < scans && data->next(frame); ++i) {
    out.resampled += pipeline.processScan({frame.ranges.data(), {frame.odometry.x, frame.odometry.y, frame.odometry.yaw}})
                         .resampled;
    const PlanarPose& p = pipeline.pose();
    out.poses.push_back(p);
    out.estimate.push_back({frame.timestamp, toIsometry({p.x, p.y, p.yaw})});
    if (frame.reference) out.truth.push_back({frame.timestamp, toIsometry(*frame.reference)});
  }
  return out;
}

TEST(PfSlamPipeline, TracksTheSyntheticOfficeWithin10cm) {
  const RunResult run = runPipeline("cpp", "synthetic:office");
  ASSERT_EQ(run.estimate.size(), 650u);
  const AteResult ate = absoluteTrajectoryError(run.truth, run.estimate, 0.02, TrajectoryAlignment::planar);
  EXPECT_LT(ate.translation.rmse, 0.10);
  EXPECT_GT(run.resampled, 0);
  // The odometry alone drifts by more: the filter is what keeps the error down.
  const std::unique_ptr<LaserDataset> data = openLaserDataset("synthetic:office");
  Trajectory odometry;
  LaserFrame frame;
  while (data->next(frame)) odometry.push_back({frame.timestamp, toIsometry(frame.odometry)});
  EXPECT_GT(absoluteTrajectoryError(run.truth, odometry, 0.02, TrajectoryAlignment::planar).translation.rmse,
            2 * ate.translation.rmse);
}

TEST(PfSlamPipeline, OpenmpTracksAsCppToTheBit) {
  if (!canRun("pfslam", "openmp")) GTEST_SKIP() << "openmp is not built";
  const RunResult cpp = runPipeline("cpp", "synthetic:office", 30);
  const RunResult openmp = runPipeline("openmp", "synthetic:office", 30);
  ASSERT_EQ(cpp.poses.size(), openmp.poses.size());
  for (size_t i = 0; i < cpp.poses.size(); ++i)
    ASSERT_EQ(std::memcmp(&cpp.poses[i], &openmp.poses[i], sizeof(PlanarPose)), 0) << "scan " << i;
}

// Bound: the default seed's RMSE was 0.083 m (the filter against the log's corrected poses, which
// come from another SLAM system, over the whole log); 0.25 m leaves room for other seeds' spread
// (0.06 to 0.17 m over seeds 1 to 3 and gains 0.1 to 1) without passing a lost robot (odometry
// alone: 4.2 m).
TEST(PfSlamPipeline, TracksTheIntelLabWithinBounds) {
  const std::string log = testkit::dataFolder() + "/carmen/intel-corrected.log.gz";
  if (!std::filesystem::exists(log)) GTEST_SKIP() << log << " is not there (see ../shared/data/README.md)";
  const RunResult run = runPipeline("cpp", "carmen:" + log);
  const AteResult ate = absoluteTrajectoryError(run.truth, run.estimate, 0.02, TrajectoryAlignment::planar);
  RecordProperty("ate_rmse_m", std::to_string(ate.translation.rmse));
  EXPECT_LT(ate.translation.rmse, 0.25);
  EXPECT_LT(ate.translation.max, 0.75);
}

TEST(PfSlamPipeline, RefusesAGridOfNoCells) {
  ParamSet params = pfslamtest::defaultParams();
  params.set("map.size", "1");
  params.set("map.resolution", "5");
  std::unique_ptr<Kernels> kernels = makeKernels<Kernels>("pfslam", "cpp", params);
  HostTimer timer(kKernelCount);
  try {
    Pipeline(*kernels, fromParams(params), {181, -1.57, 0.0174, 30}, timer);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "parameters 'map.size' = 1 and 'map.resolution' = 5: 0 cells a side (must be 1 to 32768)");
  }
}

// A short run through the harness: the set's default dataset, its columns, a planar ATE and the
// map written with the results.
TEST(PfSlamRun, WritesTheMapAndAPlanarAccuracy) {
  RunOptions defaults;
  defaults.set = "pfslam";
  defaults.backend = "cpp";
  EXPECT_EQ(resolveRun(defaults).dataset, "synthetic:office");
  test::TempDir dir;
  RunOptions options = defaults;
  options.dataset = "synthetic:office,scans=30";
  options.params = {"particles=200"};
  options.out = dir / "run";
  options.quiet = true;
  std::ostringstream console;
  EXPECT_EQ(runBenchmark(options, console).framesProcessed, 30u);
  const std::string csv = test::readText(dir / "run/frames.csv");
  for (const char* column : {"motion_ms", "regionUpload_ms", "resampled", "ess_fraction", "hits", "changed_cells"})
    EXPECT_NE(csv.find(column), std::string::npos) << column;
  const nlohmann::json s = nlohmann::json::parse(test::readText(dir / "run/summary.json"));
  EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(s["accuracy"]["ate"]["alignment"], "planar");
  EXPECT_LT(s["accuracy"]["ate"]["rmse_m"].get<double>(), 0.05);
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "run/map.png"));
}

}  // namespace
}  // namespace slamperf::pfslam
