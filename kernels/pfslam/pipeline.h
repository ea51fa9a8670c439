// The particle filter's pipeline: one cycle per scan (kernels.h's top comment), the host's share of
// it (the odometry increment and its noise, the beams used, normalisation, the effective sample
// size, systematic resampling's ancestors, the estimate from the backend's sums, the map) and
// every kernel call timed. It drives any backend through the Kernels interface and never loops
// over particles itself. Its input is its own (ScanInput, ScanGeometry): the harness fills them
// from a laser dataset.
#pragma once

#include <memory>
#include <vector>

#include "pfslam/kernels.h"
#include "pfslam/params.h"

namespace slamperf::pfslam {

// A planar pose in double: metres, metres, radians.
struct PlanarPose {
  double x = 0, y = 0, yaw = 0;
};

// The laser: beam i points at angleMin + i * angleStep (rad, counter-clockwise from the heading);
// a reading at or beyond maxRange is no hit.
struct ScanGeometry {
  int beams = 0;
  double angleMin = 0, angleStep = 0;
  double maxRange = 0;
};

// One scan: geometry.beams ranges (m) and the odometry pose of the laser when it was taken.
struct ScanInput {
  const float* ranges = nullptr;
  PlanarPose odometry;
};

struct CycleStatus {
  bool resampled = false;
  double ess = 0;  // effective sample size before resampling, as a fraction of the particles
  int hits = 0;    // beams used that hit something (the ones weighed)
  int misses = 0;  // beams used without a hit (mapped free only)
  long changedCells = 0;  // score cells recomputed (the changed box's area)
};

// The odometry increment from `previous` to `current` in the previous pose's frame, with the
// noise the parameters give it (params.h).
PfMotion motionOf(const PlanarPose& previous, const PlanarPose& current, const Params& params);
// The indices of `used` beams of a scan of `beams`, spread evenly (floor(k beams / used)); all of
// them when used is 0 or at least beams.
std::vector<int> usedBeams(int beams, int used);
// Systematic resampling: particle i's ancestor is the first j whose cumulative normalised weight
// reaches (u + i) / N, u in (0, 1). Weights need not be normalised (they are divided by their sum).
void systematicAncestors(const std::vector<double>& weights, double u, std::vector<int>& ancestors);
// The same with the weights' sum given (the sum the caller has already taken).
void systematicAncestors(const std::vector<double>& weights, double total, double u, std::vector<int>& ancestors);
// The uniform of cycle `cycle`'s resampling (Philox, counter (0, cycle, 0, PF_STREAM_RESAMPLE)).
double resampleUniform(PhiloxKey key, unsigned cycle);
// The pose of the estimate's sums (weighted mean, circular mean of yaw).
PlanarPose poseOf(const EstimateSums& sums);

class Pipeline {
 public:
  // Throws slamperf::Error naming the parameter when the parameters do not fit the laser.
  Pipeline(Kernels& kernels, const Params& params, const ScanGeometry& laser, KernelTimer& timer);

  // One cycle. The first scan's pose starts every particle and is the grid's centre.
  CycleStatus processScan(const ScanInput& scan);

  // The estimate of the last cycle (the laser's pose in the odometry's world frame).
  const PlanarPose& pose() const { return pose_; }
  const HostMap& map() const { return map_; }
  const Params& params() const { return params_; }
  unsigned cycles() const { return cycle_; }

 private:
  void start(const PlanarPose& first);
  // The used beams of a scan as endpoints (PfScan), in the laser's frame.
  void makeScan(const float* ranges);
  void resample(CycleStatus& status);

  Kernels& kernels_;
  Params params_;
  ScanGeometry laser_;
  KernelTimer& timer_;
  PhiloxKey key_;
  std::vector<int> used_;
  std::vector<float2> directions_;  // of the used beams: (cos, sin) of their angle
  float maxRange_;                  // m: the smaller of the laser's and range.max

  DeviceImage<float> particles_, logWeight_;
  DeviceImage<float2> beams_;
  HostMap map_;
  PfScan scan_;
  std::vector<float> hostLogWeight_;
  std::vector<double> weights_;
  std::vector<int> ancestors_;

  unsigned cycle_ = 0;
  PlanarPose previousOdometry_, pose_;
};

}  // namespace slamperf::pfslam
