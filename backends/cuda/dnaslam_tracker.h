// The device tracker: DNA-SLAM's coarse-to-fine Gauss-Newton (dnaslam::Tracker) queued on the GPU
// for a whole frame, so that a frame's tracking crosses to the host once (the state in, the
// result out) instead of once per reduction (some 90 times a frame with the default parameters).
// The cuda backend hands one to dnaslam::Pipeline when `cuda.tracking` is `device` or
// `persistent` (the default).
//
// The loop is the pipeline's (dnaslam::TrackRules); the steps between kernels are dnaslam/solve.h's
// (startScale, scaleStep, solveAndUpdate, warpOf), run by one device thread (the update kernel) on
// the state in device memory (DnaTrackState), in double as on the host. The host cannot see when
// a level converges or a scale estimate stops, so it queues every level's iteration limit and every
// iteration's scale limit; the launches after a stop read the state's flags and return at once.
//
// In events mode the frame's queue is captured once into a CUDA graph per set of level images (the
// reference and current frames take turns, so two with frame-to-frame tracking) and replayed every
// frame: a replay's launches cost the GPU a fraction of a stream launch's and the host one call,
// where the frame queues some 430 launches.
//
// With `persistent` (cuda.tracking=persistent) the frame's loop is one cooperative launch instead
// (dnaslam_kernels.cuh's trackFrameKernel): no launch per step and no launch that does nothing, a
// grid barrier after each reduction's block sums. Its steps are phases of that launch, timed on
// the device's global timer by block 0 (each phase from the end of the one before to its own end,
// after its barrier), their calls the phases that ran; solve also counts the state's copies to and
// from the device, timed by events. In sync mode it runs the queued steps instead (a launch cannot
// synchronise the host between its phases).
//
// Timing (events mode, queued): events between the steps, their intervals added to the timer afterwards
// (no synchronisation but the frame's one): residuals, scale (a reduction with its update), weights,
// normalEquations, solve (the update after the normal equations; also the state's copies to and
// from the device, once each a frame). Launches that returned at once count as calls too, so a
// kernel's calls are the queued limits, and its time includes the launches that did nothing (a
// few microseconds each: what the host loop would not have launched). In sync mode each step runs
// between the timer's begin/end, which synchronise.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "cuda/device.h"
#include "cuda/dnaslam_launch.h"
#include "dnaslam/kernels.h"

namespace slamperf::cuda {

class DnaDeviceTracker final : public dnaslam::Tracker {
 public:
  // The kernels' context, table and reduction scratch (shared with their own reductions, on the
  // same stream); reduction shuffle or grid.
  DnaDeviceTracker(std::shared_ptr<const Context> context, const DnaKernelTable& table,
                   const DnaReduceScratch& scratch, DnaReduction reduction, const dnaslam::TrackRules& rules,
                   bool persistent = false);
  ~DnaDeviceTracker() override;
  DnaDeviceTracker(const DnaDeviceTracker&) = delete;
  DnaDeviceTracker& operator=(const DnaDeviceTracker&) = delete;

  dnaslam::TrackOutcome track(const std::vector<dnaslam::TrackLevel>& levels, const std::array<double, 16>& pose,
                              KernelTimer& timer) override;

  // The solve paths of the last frame's iterations.
  int choleskySolves() const { return choleskySolves_; }
  int pseudoInverseSolves() const { return pseudoInverseSolves_; }

 private:
  template <class Timed>
  void enqueue(const std::vector<dnaslam::TrackLevel>& levels, Timed&& timed);

  // A frame's queue captured as a graph, with an event after every step: interval i (marks[i] to
  // marks[i + 1]) times intervalKernel[i].
  struct CapturedFrame {
    std::vector<uint64_t> key;  // what the capture baked in: the levels' images and parameters
    rt::Graph graph = nullptr;
    rt::GraphExec exec = nullptr;
    std::vector<rt::Event> marks;
    std::vector<int> intervalKernel;
  };
  CapturedFrame& captured(const std::vector<dnaslam::TrackLevel>& levels);
  // The persistent launch: its phases' times into `timer`.
  void trackPersistent(const std::vector<dnaslam::TrackLevel>& levels, KernelTimer& timer);

  std::shared_ptr<const Context> context_;
  const DnaKernelTable& table_;
  DnaReduceScratch scratch_;
  DnaReduction reduction_;
  dnaslam::TrackRules rules_;
  DeviceMemory state_;
  PinnedMemory input_, output_;  // the state as sent at the start of a frame and as read at its end
  std::vector<CapturedFrame> frames_;
  bool persistent_;
  DeviceMemory framePartials_;  // the persistent launch's (DnaTrackFrameArgs::partials)
  rt::Event copyMarks_[4] = {};  // around the persistent launch: before and after each state copy
  int choleskySolves_ = 0, pseudoInverseSolves_ = 0;
};

// One update step on the device on `state` (copied there and back), for tests: as the device
// tracker runs it between two launches. kernels must be the cuda backend's.
void runTrackUpdate(dnaslam::Kernels& kernels, DnaTrackState& state, DnaTrackStep step, int level, bool endsLevel);

}  // namespace slamperf::cuda
