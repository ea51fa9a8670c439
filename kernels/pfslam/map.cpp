// The host map's update (map.h): counting, log odds, and the score map over the box that changed.
#include "pfslam/map.h"

#include <algorithm>
#include <climits>
#include <cmath>

namespace slamperf::pfslam {
namespace {

// Far beyond any grid, yet far from int's limits: a cell coordinate of a point off the grid.
constexpr float kFarCell = float(1 << 24);
// The squared distance of a cell with no occupied cell in its line (cells^2): above any real one.
constexpr float kNoOccupied = 1e20f;

int cellCoordinate(float world, float origin, float resolution) {
  const float c = floorf((world - origin) / resolution);
  return int(std::min(std::max(c, -kFarCell), kFarCell));
}

CellBox grown(const CellBox& box, int by, const PfGrid& g) {
  return {std::max(box.x0 - by, 0), std::max(box.y0 - by, 0), std::min(box.x1 + by, g.width),
          std::min(box.y1 + by, g.height)};
}

double likelihoodScore(const PfMapModel& m, double distance) {
  const double d = std::min(distance, double(m.maxDistance));
  return double(m.gain) *
         std::log(double(m.zHit) * std::exp(-d * d / (2.0 * double(m.sigma) * double(m.sigma))) + double(m.zRand));
}

// A count of updateCounts: a beam through a cell, a beam ending in it on a hit.
constexpr uint64_t kFreeCount = 1, kOccupiedCount = uint64_t(1) << 32;

}  // namespace

float emptyScore(const PfMapModel& model) {
  return model.score == PfScoreModel::count ? 0.0f : float(likelihoodScore(model, model.maxDistance));
}

int scoreReach(const PfMapModel& model, float resolution) {
  if (model.score == PfScoreModel::count) return 0;
  return int(std::ceil(double(model.maxDistance) / double(resolution)));
}

HostMap makeHostMap(PfGrid grid, const PfMapModel& model) {
  grid.outside = emptyScore(model);
  const size_t cells = size_t(grid.width) * size_t(grid.height);
  return {grid, std::vector<float>(cells, 0.0f), std::vector<float>(cells, grid.outside)};
}

MapUpdate::MapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model,
                     bool concurrent)
    : map_(map), model_(model), concurrent_(concurrent) {
  const PfGrid& g = map.grid;
  laserX_ = cellCoordinate(laser.x, g.originX, g.resolution);
  laserY_ = cellCoordinate(laser.y, g.originY, g.resolution);
  const float2 cs = pf_sincos(laser.yaw);
  auto add = [&](const std::vector<float2>& beams, bool hit) {
    for (const float2& b : beams) {
      // pf_endpointCell's world point, so that the map and the weight kernel agree on cells.
      const float x = laser.x + (cs.x * b.x - cs.y * b.y), y = laser.y + (cs.y * b.x + cs.x * b.y);
      ends_.push_back({cellCoordinate(x, g.originX, g.resolution), cellCoordinate(y, g.originY, g.resolution), hit});
    }
  };
  add(scan.hits, true);
  add(scan.misses, false);
  CellBox box{laserX_, laserY_, laserX_ + 1, laserY_ + 1};
  for (const Beam& e : ends_)
    box = {std::min(box.x0, e.x), std::min(box.y0, e.y), std::max(box.x1, e.x + 1), std::max(box.y1, e.y + 1)};
  traced_ = grown(box, 0, g);
  if (traced_.empty()) traced_ = {};
  const size_t slots = size_t(traced_.x1 - traced_.x0) * size_t(traced_.y1 - traced_.y0);
  if (map.updateCounts.size() < slots) map.updateCounts.resize(slots, 0);  // new slots are 0 too
  flips_.assign(size_t(traced_.y1 - traced_.y0), Span{INT_MAX, INT_MIN});
}

template <class Cell>
void MapUpdate::traceBeam(const Beam& end, Cell&& cell) const {
  const CellBox t = traced_;
  const size_t width = size_t(t.x1 - t.x0);
  auto inside = [&t](int x, int y) { return x >= t.x0 && x < t.x1 && y >= t.y0 && y < t.y1; };
  auto slot = [&](int x, int y) { return size_t(x - t.x0) + width * size_t(y - t.y0); };
  if (inside(laserX_, laserY_) && inside(end.x, end.y)) {
    // The box holds both ends, so every cell between them (their Bresenham line stays in their box).
    bresenham(laserX_, laserY_, end.x, end.y, [&](int x, int y) { cell(x, y, slot(x, y)); });
    return;
  }
  bool entered = false;
  bool done = false;
  // A line leaves the (convex) box at most once: past that, nothing is left to count.
  bresenham(laserX_, laserY_, end.x, end.y, [&](int x, int y) {
    if (done) return;
    if (!inside(x, y)) {
      done = entered;
      return;
    }
    entered = true;
    cell(x, y, slot(x, y));
  });
}

void MapUpdate::countBeam(int beam) {
  const Beam& end = ends_[size_t(beam)];
  uint64_t* counts = map_.updateCounts.data();
  if (concurrent_) {
    traceBeam(end, [&](int, int, size_t slot) { __atomic_fetch_add(&counts[slot], kFreeCount, __ATOMIC_RELAXED); });
  } else {
    traceBeam(end, [&](int, int, size_t slot) { counts[slot] += kFreeCount; });
  }
  // The end cell of a hit is occupied instead of free (when it is on the grid).
  if (!end.hit || end.x < traced_.x0 || end.x >= traced_.x1 || end.y < traced_.y0 || end.y >= traced_.y1) return;
  uint64_t& c = counts[size_t(end.x - traced_.x0) + size_t(traced_.x1 - traced_.x0) * size_t(end.y - traced_.y0)];
  if (concurrent_)
    __atomic_fetch_add(&c, kOccupiedCount - kFreeCount, __ATOMIC_RELAXED);
  else
    c += kOccupiedCount - kFreeCount;
}

namespace {

// a = min(a, v) and b = max(b, v), atomically where other threads may change them.
void lower(int& a, int v, bool atomic) {
  if (!atomic) {
    a = std::min(a, v);
    return;
  }
  int seen = __atomic_load_n(&a, __ATOMIC_RELAXED);
  while (v < seen && !__atomic_compare_exchange_n(&a, &seen, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
  }
}
void raise(int& b, int v, bool atomic) {
  if (!atomic) {
    b = std::max(b, v);
    return;
  }
  int seen = __atomic_load_n(&b, __ATOMIC_RELAXED);
  while (v > seen && !__atomic_compare_exchange_n(&b, &seen, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
  }
}

}  // namespace

void MapUpdate::applyBeam(int beam) {
  uint64_t* counts = map_.updateCounts.data();
  const size_t w = size_t(map_.grid.width);
  const PfMapModel& m = model_;
  traceBeam(ends_[size_t(beam)], [&](int x, int y, size_t slot) {
    uint64_t c;
    if (concurrent_) {
      c = __atomic_exchange_n(&counts[slot], uint64_t(0), __ATOMIC_RELAXED);
    } else {
      c = counts[slot];
      counts[slot] = 0;
    }
    if (c == 0) return;  // applied already, from another beam through the cell
    const float occupied = float(unsigned(c >> 32)), free = float(unsigned(c & 0xffffffffu));
    float& l = map_.logOdds[size_t(x) + w * size_t(y)];
    const float updated =
        std::min(std::max(l + occupied * m.logOddsOccupied + free * m.logOddsFree, m.logOddsMin), m.logOddsMax);
    if ((l > m.occupiedThreshold) != (updated > m.occupiedThreshold)) {
      Span& row = flips_[size_t(y - traced_.y0)];
      lower(row.x0, x, concurrent_);
      raise(row.x1, x + 1, concurrent_);
    }
    l = updated;
  });
}

void MapUpdate::finishApply() {
  CellBox f{INT_MAX, INT_MAX, INT_MIN, INT_MIN};
  for (size_t r = 0; r < flips_.size(); ++r) {
    const Span& row = flips_[r];
    if (row.x0 >= row.x1) continue;
    const int y = traced_.y0 + int(r);
    f = {std::min(f.x0, row.x0), std::min(f.y0, y), std::max(f.x1, row.x1), std::max(f.y1, y + 1)};
  }
  if (f.empty()) {
    score_ = distance_ = {};
    return;
  }
  reach_ = scoreReach(model_, map_.grid.resolution);
  score_ = grown(f, reach_, map_.grid);
  distance_ = grown(score_, reach_, map_.grid);
  // A score row's cells within reach of the flipped cells of the rows within reach.
  scoreSpans_.assign(size_t(scoreRows()), Span{INT_MAX, INT_MIN});
  for (int r = 0; r < scoreRows(); ++r) {
    Span& span = scoreSpans_[size_t(r)];
    const int y = score_.y0 + r;
    for (int fy = std::max(y - reach_, f.y0); fy < std::min(y + reach_ + 1, f.y1); ++fy) {
      const Span& row = flips_[size_t(fy - traced_.y0)];
      if (row.x0 < row.x1) span = {std::min(span.x0, row.x0 - reach_), std::max(span.x1, row.x1 + reach_)};
    }
    span = {std::max(span.x0, score_.x0), std::min(span.x1, score_.x1)};
  }
  if (model_.score != PfScoreModel::likelihood) return;
  emptyScore_ = emptyScore(model_);
  scoreOfSquared_.resize(size_t(reach_) * size_t(reach_) + 1);
  for (size_t k = 0; k < scoreOfSquared_.size(); ++k)
    scoreOfSquared_[k] = float(likelihoodScore(model_, std::sqrt(double(k)) * double(map_.grid.resolution)));
}

void MapUpdate::scoreRow(int row) {
  const Span span = scoreSpans_[size_t(row)];
  if (span.x0 >= span.x1) return;
  const int y = score_.y0 + row;
  const size_t w = size_t(map_.grid.width);
  const float* logOdds = map_.logOdds.data();
  const float threshold = model_.occupiedThreshold;
  float* score = &map_.score[w * size_t(y)];
  if (model_.score == PfScoreModel::count) {
    const float gain = model_.gain;
    for (int x = span.x0; x < span.x1; ++x) score[x] = logOdds[w * size_t(y) + size_t(x)] > threshold ? gain : 0.0f;
    return;
  }
  // The columns the span's cells look at, and the rows about this one (within the distance box).
  const int x0 = std::max(span.x0 - reach_, distance_.x0), x1 = std::min(span.x1 + reach_, distance_.x1);
  const int y0 = std::max(y - reach_, distance_.y0), y1 = std::min(y + reach_ + 1, distance_.y1);
  const int columns = x1 - x0, cells = span.x1 - span.x0, offset = span.x0 - x0;
  // Per thread, reused from row to row and cycle to cycle.
  thread_local std::vector<float> columnScratch, nearestScratch;
  columnScratch.resize(size_t(columns));
  nearestScratch.resize(size_t(cells));
  // Squared distances are small integers (at most 2 reach^2) or kNoOccupied: exact in float.
  float* __restrict column = columnScratch.data();
  float* __restrict nearest = nearestScratch.data();
  for (int c = 0; c < columns; ++c) column[c] = kNoOccupied;
  for (int v = y0; v < y1; ++v) {
    const float* __restrict l = logOdds + w * size_t(v) + size_t(x0);
    const float d2 = float((v - y) * (v - y));
    for (int c = 0; c < columns; ++c) column[c] = l[c] > threshold ? std::min(column[c], d2) : column[c];
  }
  for (int c = 0; c < cells; ++c) nearest[c] = kNoOccupied;
  // Span cell c is column c + offset; its neighbour dx columns away, c + offset + dx.
  for (int dx = -reach_; dx <= reach_; ++dx) {
    const int first = std::max(0, -(offset + dx)), last = std::min(cells, columns - (offset + dx));
    const float* __restrict from = column + offset + dx;
    const float d2 = float(dx * dx);
    for (int c = first; c < last; ++c) nearest[c] = std::min(nearest[c], d2 + from[c]);
  }
  const float tableEnd = float(scoreOfSquared_.size());
  for (int c = 0; c < cells; ++c)
    score[span.x0 + c] = nearest[c] < tableEnd ? scoreOfSquared_[size_t(int(nearest[c]))] : emptyScore_;
}

CellBox updateMap(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model) {
  return updateMapWith(
      map, laser, scan, model,
      [](int n, auto&& f) {
        for (int i = 0; i < n; ++i) f(i);
      },
      false);
}

}  // namespace slamperf::pfslam
