// KinectFusion end to end, for the tests: a dataset run frame by frame through kfusion::Pipeline
// on a backend, its trajectory and ground truth collected. The loop the pipeline and backend
// tests share; the harness's `slamperf run` is the full version (warm-up, reports, renders).
#pragma once

#include <chrono>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "common/device.h"
#include "common/params.h"
#include "datasets/dataset.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "registry.h"
#include "testing/kfusion_inputs.h"
#include "trajectory.h"

namespace slamperf::kfusiontest {

// Parameter settings, (key, value), applied over the defaults in order.
using Overrides = std::vector<std::pair<std::string, std::string>>;

struct SequenceResult {
  Trajectory estimate;     // the pipeline's pose after every frame
  Trajectory groundTruth;  // the ground truth of the frames that have one
  size_t frames = 0, tracked = 0;
  double msPerFrame = 0;  // host wall time per frame, the pipeline's construction left out
};

// Runs at most maxFrames frames of `dataset` (a dataset spec, e.g. "synthetic:room,frames=8")
// through the pipeline on `backend`. The kfusion and backend parameters start at their defaults,
// then take `overrides`; the camera is params' "camera", else the dataset's, else a Kinect's.
// The kernels are timed in `timing` mode and the times collected after every frame, as a run does.
inline SequenceResult runSequence(const std::string& backend, const std::string& dataset,
                                  const Overrides& overrides,
                                  size_t maxFrames = std::numeric_limits<size_t>::max(),
                                  TimingMode timing = TimingMode::events) {
  ParamSet params = defaultParams();
  for (const auto& [key, value] : overrides) params.set(key, value, "test");
  const auto data = openRgbdDataset(dataset);
  const auto kernels = makeKernels<kfusion::Kernels>("kfusion", backend, params);
  const auto timer = kernels->device().makeTimer(kfusion::kKernelCount, timing);
  const Intrinsics camera = data->intrinsics().value_or(Intrinsics{525, 525, 319.5f, 239.5f});
  kfusion::Pipeline pipeline(*kernels, kfusion::fromParams(params), data->depthSize(), camera, *timer);
  SequenceResult result;
  RgbdFrame frame;
  std::vector<double> ms;
  std::vector<int> calls;
  const auto start = std::chrono::steady_clock::now();
  while (result.frames < maxFrames && data->next(frame)) {
    const kfusion::FrameStatus status = pipeline.processFrame(frame.depthMm.data());
    timer->collect(ms, calls);  // releases the frame's profiling events
    result.tracked += status.tracked ? 1 : 0;
    result.estimate.push_back({frame.timestamp, pipeline.pose()});
    if (frame.hasGroundTruth) result.groundTruth.push_back({frame.timestamp, frame.groundTruth});
    ++result.frames;
  }
  if (result.frames > 0)
    result.msPerFrame =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() /
        double(result.frames);
  return result;
}

}  // namespace slamperf::kfusiontest
