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
// A cell's score depends only on which cells are occupied, and only cells within maxDistance of a
// cell whose occupancy flipped can change their score, so the update recomputes the score map over
// the box of flipped cells grown by that much (the reach; 0 for count), and returns that box. The
// update's work follows the cells the beams touch, not the box they span: the counts live in a
// scratch kept with the map (all 0 between updates), and only the counted cells are applied and
// cleared again.
#pragma once

#include <cstddef>
#include <cstdint>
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
  std::shared_ptr<void> release;  // runs the backend's release when the last holder goes
  const void* pointer = nullptr;  // the memory held (score.data() when it was taken)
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
  // MapUpdate's counts (a cell of the traced box: free in the low 32 bits, occupied in the high),
  // kept from update to update so that none clears more than the cells it counted: all 0 between
  // updates, at least as long as the largest traced box so far.
  std::vector<uint64_t> updateCounts{};
  mutable HostPin scorePin{};  // last: released before `score` is freed
};

// A cycle's beams, as endpoints in the laser frame (m): those that hit something at their range
// (the ones the weight kernel scores), those without a hit at freeRange along their direction.
struct PfScan {
  std::vector<float2> hits, misses;
};

// The score of a cell with no occupied cell within reach (and of the outside of the grid): 0 for
// count, the likelihood at maxDistance for likelihood. A fresh map holds it everywhere.
float emptyScore(const PfMapModel& model);
// How far (cells) a change of occupancy changes scores: 0 for count, ceil(maxDistance / res).
int scoreReach(const PfMapModel& model, float resolution);

// A map of `grid` with every cell unknown (log odds 0, the empty score); grid.outside is set to
// the empty score.
HostMap makeHostMap(PfGrid grid, const PfMapModel& model);

// One cycle's update (the top of this file) as passes whose items are independent, so that a
// backend may spread each pass over threads (updateMapWith); every pass gives the same result in
// any order:
//   count  per beam: its cells (Bresenham), counted into the map's updateCounts (with atomic
//          increments where items run concurrently)
//   apply  per beam: its cells again; the first to find a cell's counts takes them (an exchange
//          with 0, atomic where concurrent), so each counted cell is applied once whichever beam
//          gets there first: its log odds, and whether it flipped (became occupied or stopped
//          being), kept as its row's first and last flipped column (a minimum and a maximum)
//   score  per row of the score box, over the columns within the reach of a flipped cell of the
//          rows within reach (only they can change): the score from occupancy or, for likelihood,
//          from the squared distance (cells^2) to the nearest occupied cell within the reach, the
//          minimum over the column's cells within reach of the row, then over the row's columns
//          within reach (exact: an occupied cell within the reach's distance lies in that square)
// The score box is the box of flipped cells grown by the reach; the distance box that grown by
// the reach again (a cell of the score box finds any occupied cell within reach inside it).
class MapUpdate {
 public:
  // concurrent: the passes' items may run at the same time (the counts are then atomic).
  MapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model, bool concurrent);

  int beams() const { return int(ends_.size()); }
  void countBeam(int beam);
  void applyBeam(int beam);
  // After the apply pass: the box of flipped cells grown by the reach (empty: no score changes).
  void finishApply();

  int scoreRows() const { return score_.y1 - score_.y0; }
  void scoreRow(int row);  // row of the score box

  const CellBox& scoreBox() const { return score_; }

 private:
  struct Beam {
    int x, y;  // the end cell (may lie outside the grid)
    bool hit;
  };
  struct Span {
    int x0, x1;  // columns [x0, x1); empty when x0 >= x1
  };
  // The cells of a beam inside the traced box, in order from the laser, as cell(x, y, slot).
  template <class Cell>
  void traceBeam(const Beam& end, Cell&& cell) const;

  HostMap& map_;
  PfMapModel model_;
  bool concurrent_;
  int laserX_, laserY_;
  int reach_ = 0;
  std::vector<Beam> ends_;
  CellBox traced_, score_, distance_;
  std::vector<Span> flips_;            // per traced row: its flipped cells' first and last column
  std::vector<Span> scoreSpans_;       // per score row: the columns whose score may change
  std::vector<float> scoreOfSquared_;  // the likelihood score of each squared distance up to the reach's
  float emptyScore_ = 0;               // and beyond it
};

// The update with each pass run by forEach(n, f), which calls f(0..n-1) in any order, concurrently
// if it likes (concurrent false: one after another, which saves the atomics); returns the box of
// score cells recomputed.
template <class ForEach>
CellBox updateMapWith(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model,
                      ForEach&& forEach, bool concurrent = true) {
  MapUpdate update(map, laser, scan, model, concurrent);
  forEach(update.beams(), [&](int b) { update.countBeam(b); });
  forEach(update.beams(), [&](int b) { update.applyBeam(b); });
  update.finishApply();
  if (update.scoreBox().empty()) return {};
  forEach(update.scoreRows(), [&](int r) { update.scoreRow(r); });
  return update.scoreBox();
}

// The serial update of a cycle (the top of this file): the log odds along every beam of `scan`
// from `laser`, then the score map over the changed cells grown by the model's reach; returns
// the box of score cells that changed.
CellBox updateMap(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model);

// The cells of the line from (x0, y0) to (x1, y1), both included, in order from the first
// (Bresenham's: one cell per step along the major axis).
template <class Cell>
void bresenham(int x0, int y0, int x1, int y1, Cell&& cell) {
  const int dx = x1 > x0 ? x1 - x0 : x0 - x1, dy = y1 > y0 ? y0 - y1 : y1 - y0;
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int error = dx + dy;
  for (;;) {
    cell(x0, y0);
    if (x0 == x1 && y0 == y1) return;
    const int e2 = 2 * error;
    if (e2 >= dy) error += dy, x0 += sx;
    if (e2 <= dx) error += dx, y0 += sy;
  }
}

}  // namespace slamperf::pfslam
