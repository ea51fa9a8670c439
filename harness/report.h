// What a run reports: summary.json (structured, units in the field names), the console table at
// the end of a run, and `slamperf report`, which puts the summaries of several runs side by side.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/device.h"
#include "common/params.h"
#include "machine.h"
#include "metrics.h"
#include "profile.h"

namespace slamperf {

// Accuracy against ground truth; a metric that cannot be computed (no ground truth, too few
// poses, a run shorter than the RPE delta) says why instead of holding a number.
struct AccuracyReport {
  size_t groundTruthPoses = 0;
  TrajectoryAlignment alignment = TrajectoryAlignment::rigid;  // the ATE's
  std::optional<AteResult> ate;
  std::string ateUnavailable;
  std::optional<RpeResult> rpe;
  std::string rpeUnavailable;
};

AccuracyReport evaluateAccuracy(const Trajectory& groundTruth, const Trajectory& estimate,
                                TrajectoryAlignment alignment = TrajectoryAlignment::rigid);

// Everything a run folder's summary says, filled in as the run goes.
struct RunReport {
  std::string status = "failed";  // "complete" | "failed"
  std::string error;              // when failed
  std::string set, backend, outDir;
  std::optional<DeviceInfo> device;  // known once the backend is up
  MachineInfo machine;
  BuildInfo build;
  std::string startedUtc;
  double elapsedS = 0;
  std::vector<std::string> configs;
  std::string datasetSpec, datasetDescription;
  std::optional<size_t> datasetFrames, frameLimit;
  std::optional<uint2> inputSize;
  std::optional<Intrinsics> camera;
  std::string cameraSource;  // "dataset" or "parameter camera"
  std::optional<ParamSet> params;
  TimingMode timing = TimingMode::events;
  size_t warmupFrames = 0;  // as asked for
  KernelSetLayout layout;
  std::vector<FrameRecord> frames;
  AccuracyReport accuracy;
  // Results that exist but mislead: most frames not tracked means the trajectory (and so its ATE)
  // shows a lost camera, not the algorithm's accuracy.
  bool trackingFailed = false;
  std::vector<std::string> warnings;
};

nlohmann::ordered_json summaryJson(const RunReport& report);
// summary.json, atomically (written next to it, then renamed). Throws Error.
void writeSummary(const std::string& path, const RunReport& report);

// The end-of-run table: per kernel calls, mean/median/max ms per frame and share of the computation,
// stage totals, fps, frames tracked, ATE and RPE.
void printRunTable(std::ostream& out, const RunReport& report);

// `slamperf report DIR...`: per-kernel mean ms, computation, fps and ATE of each run side by side,
// with each run's ratio to the first. Throws Error for a folder without a readable summary.json.
void compareRuns(std::ostream& out, const std::vector<std::string>& runDirs);

}  // namespace slamperf
