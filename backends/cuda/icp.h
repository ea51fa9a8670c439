// The device ICP: KinectFusion's coarse-to-fine tracking loop with the 6x6 solve and the pose
// update on the GPU (kfusion::FrameTracker), so that a frame's tracking crosses to the host once
// instead of once per iteration (19 times with the default 10, 5, 4 iterations). The cuda backend
// hands one to kfusion::Pipeline unless `cuda.icp` is `host`.
//
// The loop is the pipeline's; the solve is kfusion/solve.h's (Cholesky when provably
// well-conditioned, else the SVD's pseudo-inverse), in double; the pose stays in double on the
// device. Iterations after a level converged are still launched (the host does not know) but
// return at once; they count as calls of their kernels.
//
// Modes: two kernels per iteration (track; reduce + solve) or one (track, reduce and solve fused),
// launched one by one on the stream or captured once in a CUDA graph and replayed each frame; or
// one kernel for the whole frame (persistent: a cooperative launch that loops over the levels and
// iterations itself, with a grid barrier per iteration, and stops a level when it converges).
//
// Timing (events mode): the tracker records its own events between its launches (in a graph they
// are event-record nodes) and adds the intervals to the timer: track, reduce (the solve runs in
// its last block) and solve (the state's copies to and from the device, once each a frame); a
// fused iteration, and the persistent kernel (one call), count as track. In sync mode it launches one by one between the timer's
// begin/end, which synchronise, whatever the mode asked.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "common/device.h"
#include "kfusion/kernels.h"

namespace slamperf::cuda {

enum class IcpLaunch {
  trackThenReduce,  // per iteration: track; reduce + solve
  fused,            // per iteration: one kernel (track, reduce and solve)
  persistent,       // per frame: one kernel
};

struct IcpOptions {
  IcpLaunch launch = IcpLaunch::trackThenReduce;
  bool graph = false;  // capture the frame's launches once, replay them every frame (not persistent)
};

struct IcpResult : kfusion::IcpOutcome {
  int choleskySolves = 0, pseudoInverseSolves = 0;
};

class DeviceIcp final : public kfusion::FrameTracker {
 public:
  // kernels must be the cuda backend's; the problem's images must outlive this object (a graph
  // holds their addresses).
  DeviceIcp(kfusion::Kernels& kernels, const kfusion::IcpProblem& problem, IcpOptions options);
  ~DeviceIcp() override;
  DeviceIcp(const DeviceIcp&) = delete;
  DeviceIcp& operator=(const DeviceIcp&) = delete;

  kfusion::IcpOutcome track(const std::array<double, 16>& pose, const Mat4& projectReference,
                            KernelTimer& timer) override {
    return run(pose, projectReference, &timer);
  }
  // The same, with the solve paths counted; without a timer nothing is timed.
  IcpResult run(const std::array<double, 16>& pose, const Mat4& projectReference, KernelTimer* timer = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One solve step on the device from a given reduction, for tests: the twist's pose update applied
// to `pose` (row-major), as an ICP iteration does it. Returns the updated pose; `converged` says
// whether |twist| < threshold, `cholesky` which path solved it.
std::array<double, 16> deviceSolveStep(kfusion::Kernels& kernels, const kfusion::Reduction& reduction,
                                       const std::array<double, 16>& pose, float threshold, bool& converged,
                                       bool& cholesky);

}  // namespace slamperf::cuda
