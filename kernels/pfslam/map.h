// The occupancy grid on the host: log odds per cell, updated along each beam of a scan from the
// estimated laser pose, and the score map the weight kernel reads, derived from them. The update
// runs on the host on every backend, as in the CUDA particle-filter paper (the device backends
// then upload the changed box: regionUpload).
//
// A cycle's update (the same result whatever order beams are taken in, so a parallel update
// equals the serial one): every beam is traced from the laser's cell to its endpoint's cell
// (Bresenham); each cell counts the beams that pass through it (free) and that end in it on a hit
// (occupied); then every counted cell's log odds become
//     clamp(l + occupied * logOddsOccupied + free * logOddsFree, logOddsMin, logOddsMax).
// A beam without a hit (range at or beyond the laser's maximum) marks its cells free up to
// freeRange and ends nowhere. A cell is occupied when its log odds exceed occupiedThreshold.
//
// The score map (PfScoreModel):
//   count       gain where the cell is occupied, else 0: a scan's score is the number of
//               endpoints on occupied cells (the paper's), times the gain;
//   likelihood  gain * log(zHit exp(-d^2 / (2 sigma^2)) + zRand), d the distance (m) from the
//               cell's centre to the nearest occupied cell's centre, at most maxDistance (a
//               likelihood field, Thrun, Burgard, Fox, Probabilistic Robotics, 6.4).
// Only cells within maxDistance of a changed cell can change their score, so the update recomputes
// the score map over the changed box grown by that much, and returns that box.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "pfslam/math.h"

namespace slamperf::pfslam {

enum class PfScoreModel { count, likelihood };

struct PfMapModel {
  float logOddsOccupied, logOddsFree;  // added per beam ending in / passing through a cell
  float logOddsMin, logOddsMax;
  float occupiedThreshold;
  float freeRange;  // m: how far a beam without a hit marks cells free
  PfScoreModel score;
  float gain;
  float sigma, zHit, zRand, maxDistance;  // likelihood
};

// A box of cells, inclusive of x0, y0 and exclusive of x1, y1; empty when x0 >= x1 or y0 >= y1.
struct CellBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x0 >= x1 || y0 >= y1; }
};

// A device backend's hold on a host map's score memory: the CUDA backend page-locks it once
// (cudaHostRegister) so that regionUpload copies straight from it, and `release` undoes that. The
// hold goes with the map, before its memory is freed (a registration that outlived its memory
// would let a later allocation at the same address be copied from the old pages); a copy of the
// map starts without one (its memory is its own), a moved map keeps it.
struct HostPin {
  std::shared_ptr<void> release;     // runs the backend's release when the last holder goes
  const void* pointer = nullptr;     // the memory held (score.data() when it was taken)
  size_t bytes = 0;
  HostPin() = default;
  HostPin(const HostPin&) {}
  HostPin& operator=(const HostPin&) { return *this; }
  HostPin(HostPin&&) noexcept = default;  // the memory moves with the map's vector
  HostPin& operator=(HostPin&&) noexcept = default;
};

// The host's map: log odds per cell and the score map derived from them (above), W x H
// cells of PfGrid, row-major, cell (0, 0) at the grid's origin.
struct HostMap {
  PfGrid grid;
  std::vector<float> logOdds;
  std::vector<float> score;
  mutable HostPin scorePin;  // last: released before `score` is freed
};

// A cycle's beams, as endpoints in the laser frame (m): those that hit something at their range
// (the ones the weight kernel scores), those without a hit at freeRange along their direction.
struct PfScan {
  std::vector<float2> hits, misses;
};

// The serial update of a cycle (the top of this file): the log odds along every beam of `scan`
// from `laser`, then the score map over the changed cells grown by the model's reach; returns
// the box of score cells that changed.
CellBox updateMap(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model);

}  // namespace slamperf::pfslam
