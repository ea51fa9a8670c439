// The particle-filter laser SLAM kernel set (pfslam): a Rao-Blackwellised-style particle filter
// over the robot's planar pose with one shared occupancy grid, the steps of the CUDA
// particle-filter SLAM paper's cycle as kernels, one interface every backend implements. The
// per-particle and per-cell math is in math.h (with the formulas); the cycle is in pipeline.cpp.
//
// One cycle, for one scan (the step names are the timer's):
//   motion       each particle moves by the odometry increment plus seeded noise (Philox, keyed by
//                the seed, counted by particle and cycle: every backend draws the same numbers)
//   upload       the cycle's beams (endpoints in the laser frame) to the backend
//   weight       each particle's log weight grows by its scan score: the sum, over the beams, of the
//                score map's value at the beam's endpoint under the particle's pose
//   download     the log weights to the host
//   resample     on the host, from the downloaded log weights: normalised weights and the effective
//                sample size; below the threshold, systematic resampling picks the ancestors (one
//                Philox draw), and the backend gathers the particles and resets the log weights;
//                otherwise the backend shifts the log weights by their maximum
//   estimate     the weighted mean pose (the circular mean for yaw): sums on the backend
//   mapUpdate    on the host, on every backend (as in the paper): log-odds along each beam from the
//                estimate (Bresenham), then the score map over the changed box
//   regionUpload the score map's changed box (or, with map.upload=whole, all of it) to the backend's
//                copy, which the weight kernel reads
// Every step runs on every backend (on the CPU backends upload, download and regionUpload are
// copies within host memory), so that a cycle's steps compare across backends one for one.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "common/device.h"
#include "common/types.h"
#include "pfslam/map.h"
#include "pfslam/math.h"

namespace slamperf::pfslam {

enum Kernel : int {
  kMotion,
  kUpload,
  kWeight,
  kDownload,
  kResample,
  kEstimate,
  kMapUpdate,
  kRegionUpload,
  kKernelCount
};

enum Stage : int { kFilter, kMapping, kStageCount };

struct KernelInfo {
  const char* name;
  Stage stage;
};

inline constexpr std::array<KernelInfo, kKernelCount> kKernels = {{
    {"motion", kFilter},
    {"upload", kFilter},
    {"weight", kFilter},
    {"download", kFilter},
    {"resample", kFilter},
    {"estimate", kFilter},
    {"mapUpdate", kMapping},
    {"regionUpload", kMapping},
}};
inline constexpr std::array<const char*, kStageCount> kStages = {{"filter", "mapping"}};

// Buffer layouts (every buffer crosses host/device as it is):
//   particles: float, N x 3: the planes x, y (m, world frame) and yaw (rad, in [-pi, pi)) of N
//              particles (particle i's x at [i], y at [N + i], yaw at [2N + i])
//   logWeight: float, N x 1: each particle's log weight, up to a constant shared by all
//   beams:     float2, B x 1: the endpoint of each used beam that hit something, in the laser's
//              frame (m): range * (cos angle, sin angle)
//   scoreMap:  float, W x H cells (PfGrid): the score of a beam ending in each cell (math.h)
inline uint2 particlesSize(int count) { return {unsigned(count), 3u}; }

// The sums of the estimate, in double on every backend: sum w, sum w x, sum w y, sum w cos(yaw),
// sum w sin(yaw), with w = exp(logWeight) (log weights are at most 0 after resample).
using EstimateSums = std::array<double, 5>;

// The kernels. Particles, log weights, beams and the backend's copy of the score map live in the
// backend's memory; the host holds the map and the normalised weights. Each public call checks its
// arguments first (kernels.cpp: buffers not allocated or of the wrong size, counts out of range,
// non-finite parameters) and throws slamperf::Error naming the kernel, the same message on every
// backend; then it runs the backend's run<Kernel>.
class Kernels : public SetKernels {
 public:
  virtual ~Kernels() = default;
  Device& device() override = 0;

  // Every particle moves by `motion` (math.h's pf_moveParticle), cycle `cycle` of seed `key`.
  void motion(DeviceImage<float>& particles, const PfMotion& motion, PhiloxKey key, unsigned cycle);
  // The host's `count` beam endpoints into `beams` (of at least `count` entries).
  void upload(DeviceImage<float2>& beams, const float2* host, int count);
  // logWeight[i] += the scan score of particle i (pf_scanScore) over the first `count` beams,
  // reading the backend's copy of the score map (kept by regionUpload) of grid `grid`.
  void weight(DeviceImage<float>& logWeight, const DeviceImage<float>& particles, const DeviceImage<float2>& beams,
              int count, const PfGrid& grid);
  // The log weights into `host` (logWeight.count() floats).
  void download(float* host, const DeviceImage<float>& logWeight);
  // With `ancestors` (one index a particle, made by the host's systematic resampling): particle i
  // becomes the old particle ancestors[i] and every log weight 0. Without (null): every log
  // weight is lowered by `shift` (the maximum), so that the largest is 0.
  void resample(DeviceImage<float>& particles, DeviceImage<float>& logWeight, const std::vector<int>* ancestors,
                float shift);
  // The sums of the weighted mean pose.
  EstimateSums estimate(const DeviceImage<float>& particles, const DeviceImage<float>& logWeight);
  // The log odds along every beam of `scan` from `laser` (the estimate's laser pose), then the
  // score map over the cells changed; returns the box of changed score cells (map.h). On the host
  // for every backend; the CPU backends may run it in parallel.
  CellBox mapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model);
  // The score map's `box` (all of it when the box is the whole grid) to the backend's copy that
  // weight reads. A map of another size than the last one uploaded goes whole, whatever the box
  // (the backend's copy is made anew), so the first call makes the copy.
  void regionUpload(const HostMap& map, const CellBox& box);

 protected:
  virtual void runMotion(DeviceImage<float>& particles, const PfMotion& motion, PhiloxKey key, unsigned cycle) = 0;
  virtual void runUpload(DeviceImage<float2>& beams, const float2* host, int count) = 0;
  virtual void runWeight(DeviceImage<float>& logWeight, const DeviceImage<float>& particles,
                         const DeviceImage<float2>& beams, int count, const PfGrid& grid) = 0;
  virtual void runDownload(float* host, const DeviceImage<float>& logWeight) = 0;
  virtual void runResample(DeviceImage<float>& particles, DeviceImage<float>& logWeight,
                           const std::vector<int>* ancestors, float shift) = 0;
  virtual EstimateSums runEstimate(const DeviceImage<float>& particles, const DeviceImage<float>& logWeight) = 0;
  // The serial host update (map.cpp) unless a backend runs it otherwise.
  virtual CellBox runMapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model);
  // The box is within the map, and the backend's copy has the map's size (or is made anew when
  // the size differs from the last map's, with the box the whole grid).
  virtual void runRegionUpload(const HostMap& map, const CellBox& box) = 0;

 private:
  int uploadedWidth_ = 0, uploadedHeight_ = 0;  // the grid of the backend's copy (0: none yet)
};

}  // namespace slamperf::pfslam
