// Runs the DNA-SLAM pipeline over a dataset on one CPU backend, for the end-to-end tests: the
// estimated and ground-truth trajectories, every frame's status, per-frame motion errors and the
// host time per frame.
#pragma once

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <chrono>
#include <ctime>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "cpp/dnaslam.h"
#include "datasets/dataset.h"
#include "dnaslam/params.h"
#include "dnaslam/pipeline.h"
#include "trajectory.h"
#ifdef _OPENMP  // the OpenMP backend's library passes -fopenmp on to what links it
#include "openmp/dnaslam.h"
#endif

namespace slamperf::dnaslamtest {

using Overrides = std::vector<std::pair<std::string, std::string>>;

inline bool haveOpenMP() {
#ifdef _OPENMP
  return true;
#else
  return false;
#endif
}

inline std::unique_ptr<dnaslam::Kernels> makeCpuKernels(const std::string& backend) {
  if (backend == "cpp") return dnaslam::makeCppKernels();
#ifdef _OPENMP
  if (backend == "openmp") return dnaslam::makeOpenMPKernels(OpenMPOptions{"dynamic", 4, 0});
#endif
  throw Error("no CPU backend " + backend + " in this build");
}

inline dnaslam::Params paramsWith(const Overrides& overrides) {
  ParamSet set(dnaslam::paramSpecs());
  for (const auto& [key, value] : overrides) set.set(key, value, "test");
  return dnaslam::fromParams(set);
}

struct SequenceRun {
  Trajectory estimate, groundTruth;  // one pose per frame (ground truth where the dataset has it)
  std::vector<dnaslam::FrameStatus> status;
  double msPerFrame = 0;     // host wall time of processFrame, frame 0 excluded
  double cpuMsPerFrame = 0;  // the process's CPU time (all its threads) in processFrame, the same frames
  std::vector<double> kernelMs;  // per kernel, over frames 1..n-1
  std::vector<long> kernelCalls;
  size_t tracked() const {
    size_t n = 0;
    for (const auto& s : status) n += s.tracked;
    return n;
  }
};

// `edit`, when given, changes each frame before the pipeline sees it.
inline SequenceRun runSequence(const std::string& backend, const std::string& dataset, const Overrides& overrides,
                               size_t maxFrames = 0, const std::function<void(RgbdFrame&)>& edit = {}) {
  auto data = openRgbdDataset(dataset);
  if (!data->intrinsics()) throw Error(dataset + ": no intrinsics");
  std::unique_ptr<dnaslam::Kernels> kernels = makeCpuKernels(backend);
  std::unique_ptr<KernelTimer> timer = kernels->device().makeTimer(dnaslam::kKernelCount, TimingMode::events);
  dnaslam::Pipeline pipeline(*kernels, paramsWith(overrides), data->depthSize(), *data->intrinsics(), *timer);
  SequenceRun run;
  RgbdFrame frame;
  double seconds = 0, cpuSeconds = 0;
  while ((maxFrames == 0 || run.status.size() < maxFrames) && data->next(frame)) {
    if (edit) edit(frame);
    const auto start = std::chrono::steady_clock::now();
    const std::clock_t cpuStart = std::clock();
    run.status.push_back(pipeline.processFrame(frame.depthMm.data(), frame.rgb.data()));
    if (run.status.size() > 1) {
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      cpuSeconds += double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
    }
    std::vector<double> ms;
    std::vector<int> calls;
    timer->collect(ms, calls);
    run.kernelMs.resize(ms.size());
    run.kernelCalls.resize(ms.size());
    for (size_t k = 0; k < ms.size() && run.status.size() > 1; ++k) run.kernelMs[k] += ms[k], run.kernelCalls[k] += calls[k];
    run.estimate.push_back({frame.timestamp, pipeline.pose()});
    if (frame.hasGroundTruth) run.groundTruth.push_back({frame.timestamp, frame.groundTruth});
  }
  if (run.status.size() > 1) {
    run.msPerFrame = 1000 * seconds / double(run.status.size() - 1);
    run.cpuMsPerFrame = 1000 * cpuSeconds / double(run.status.size() - 1);
  }
  return run;
}

// The error of each frame's motion from the previous frame: E = (gt_{i-1}^-1 gt_i)^-1 (est_{i-1}^-1
// est_i), as (|translation of E| in m, angle of E in degrees), for frames 1..n-1 (needs ground truth
// for every frame).
inline std::vector<std::pair<double, double>> frameMotionErrors(const SequenceRun& run) {
  std::vector<std::pair<double, double>> errors;
  for (size_t i = 1; i < run.estimate.size() && i < run.groundTruth.size(); ++i) {
    const Eigen::Isometry3d gt = run.groundTruth[i - 1].pose.inverse() * run.groundTruth[i].pose;
    const Eigen::Isometry3d est = run.estimate[i - 1].pose.inverse() * run.estimate[i].pose;
    const Eigen::Isometry3d e = gt.inverse() * est;
    errors.push_back({e.translation().norm(), Eigen::AngleAxisd(e.rotation()).angle() * 180 / M_PI});
  }
  return errors;
}

}  // namespace slamperf::dnaslamtest
