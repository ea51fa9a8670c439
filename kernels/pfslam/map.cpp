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

// Felzenszwalb and Huttenlocher's 1D squared distance transform ("Distance transforms of sampled
// functions", Theory of Computing 2012): d[q] = min over p of (q - p)^2 + f[p], the lower envelope
// of the parabolas rooted at each p, in O(n). In double: f holds integers up to kNoOccupied.
void distanceTransform1d(const float* f, int n, size_t stride, float* d) {
  thread_local std::vector<int> roots;
  thread_local std::vector<double> bounds, values;
  roots.resize(size_t(n));
  bounds.resize(size_t(n) + 1);
  values.resize(size_t(n));
  for (int q = 0; q < n; ++q) values[size_t(q)] = double(f[size_t(q) * stride]);
  int k = 0;
  roots[0] = 0;
  bounds[0] = -INFINITY;
  bounds[1] = INFINITY;
  auto intersection = [&](int q, int p) {
    return ((values[size_t(q)] + double(q) * q) - (values[size_t(p)] + double(p) * p)) / (2.0 * q - 2.0 * p);
  };
  for (int q = 1; q < n; ++q) {
    double s = intersection(q, roots[size_t(k)]);
    while (s <= bounds[size_t(k)]) {
      --k;
      s = intersection(q, roots[size_t(k)]);
    }
    ++k;
    roots[size_t(k)] = q;
    bounds[size_t(k)] = s;
    bounds[size_t(k) + 1] = INFINITY;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (bounds[size_t(k) + 1] < q) ++k;
    const int p = roots[size_t(k)];
    d[size_t(q) * stride] = float(std::min(double(q - p) * (q - p) + values[size_t(p)], double(kNoOccupied)));
  }
}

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

MapUpdate::MapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model)
    : map_(map), model_(model) {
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
  counts_.assign(2 * size_t(traced_.x1 - traced_.x0) * size_t(traced_.y1 - traced_.y0), 0u);
  rowFlips_.assign(size_t(tracedRows()), CellBox{INT_MAX, 0, INT_MIN, 0});
}

void MapUpdate::countBeam(int beam) {
  const Beam& end = ends_[size_t(beam)];
  const CellBox t = traced_;
  bool entered = false;
  bool done = false;
  // A line leaves the (convex) grid at most once: past that, nothing is left to count.
  bresenham(laserX_, laserY_, end.x, end.y, [&](int x, int y) {
    if (done) return;
    const bool inside = x >= t.x0 && x < t.x1 && y >= t.y0 && y < t.y1;
    if (!inside) {
      done = entered;
      return;
    }
    entered = true;
    const bool occupied = end.hit && x == end.x && y == end.y;
    __atomic_fetch_add(&counts_[size_t(countIndex(x, y) + (occupied ? 1 : 0))], 1u, __ATOMIC_RELAXED);
  });
}

void MapUpdate::applyRow(int row) {
  const int y = traced_.y0 + row;
  const int w = map_.grid.width;
  CellBox& flips = rowFlips_[size_t(row)];
  for (int x = traced_.x0; x < traced_.x1; ++x) {
    const unsigned* c = &counts_[size_t(countIndex(x, y))];
    if (c[0] == 0 && c[1] == 0) continue;
    float& l = map_.logOdds[size_t(x) + size_t(w) * size_t(y)];
    const float updated =
        std::min(std::max(l + float(c[1]) * model_.logOddsOccupied + float(c[0]) * model_.logOddsFree,
                          model_.logOddsMin),
                 model_.logOddsMax);
    if ((l > model_.occupiedThreshold) != (updated > model_.occupiedThreshold))
      flips.x0 = std::min(flips.x0, x), flips.x1 = std::max(flips.x1, x + 1);
    l = updated;
  }
}

void MapUpdate::finishApply() {
  CellBox f{INT_MAX, INT_MAX, INT_MIN, INT_MIN};
  for (int r = 0; r < tracedRows(); ++r) {
    const CellBox& row = rowFlips_[size_t(r)];
    if (row.x0 >= row.x1) continue;
    f = {std::min(f.x0, row.x0), std::min(f.y0, traced_.y0 + r), std::max(f.x1, row.x1),
         std::max(f.y1, traced_.y0 + r + 1)};
  }
  if (f.empty()) {
    flipped_ = score_ = distance_ = {};
    return;
  }
  flipped_ = f;
  const int reach = scoreReach(model_, map_.grid.resolution);
  score_ = grown(flipped_, reach, map_.grid);
  distance_ = grown(score_, reach, map_.grid);
  if (!likelihood()) return;
  squared_.resize(size_t(distance_.x1 - distance_.x0) * size_t(distance_.y1 - distance_.y0));
  scoreOfSquared_.resize(size_t(reach) * size_t(reach) + 1);
  for (size_t k = 0; k < scoreOfSquared_.size(); ++k)
    scoreOfSquared_[k] = float(likelihoodScore(model_, std::sqrt(double(k)) * double(map_.grid.resolution)));
}

void MapUpdate::distanceColumn(int column) {
  const int x = distance_.x0 + column, w = map_.grid.width;
  const size_t stride = size_t(distance_.x1 - distance_.x0);
  float* out = &squared_[size_t(column)];
  const int n = distance_.y1 - distance_.y0;
  for (int j = 0; j < n; ++j)
    out[size_t(j) * stride] =
        map_.logOdds[size_t(x) + size_t(w) * size_t(distance_.y0 + j)] > model_.occupiedThreshold ? 0.0f : kNoOccupied;
  distanceTransform1d(out, n, stride, out);
}

void MapUpdate::distanceRow(int row) {
  const size_t w = size_t(distance_.x1 - distance_.x0);
  float* line = &squared_[w * size_t(score_.y0 + row - distance_.y0)];
  distanceTransform1d(line, int(w), 1, line);
}

void MapUpdate::scoreRow(int row) {
  const int y = score_.y0 + row, w = map_.grid.width;
  const float empty = emptyScore(model_);
  for (int x = score_.x0; x < score_.x1; ++x) {
    const size_t i = size_t(x) + size_t(w) * size_t(y);
    if (!likelihood()) {
      map_.score[i] = map_.logOdds[i] > model_.occupiedThreshold ? model_.gain : 0.0f;
      continue;
    }
    const float d2 = squared_[size_t(x - distance_.x0) + size_t(distance_.x1 - distance_.x0) * size_t(y - distance_.y0)];
    map_.score[i] = d2 < float(scoreOfSquared_.size()) ? scoreOfSquared_[size_t(d2)] : empty;
  }
}

CellBox updateMap(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model) {
  return updateMapWith(map, laser, scan, model, [](int n, auto&& f) {
    for (int i = 0; i < n; ++i) f(i);
  });
}

}  // namespace slamperf::pfslam
