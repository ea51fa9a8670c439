// The particle filter's argument checks, made here once for every backend, before the backend's
// run<Kernel>. The kernels index buffers without bounds checks: a call's buffers must hold its
// particle count's planes and its beam count, the ancestors must name particles, and the grid the
// weight kernel reads must be the one uploaded last.
#include "pfslam/kernels.h"

#include <fmt/format.h>

#include <cmath>
#include <string_view>
#include <utility>

#include "common/checks.h"

namespace slamperf::pfslam {
namespace {

const SetChecks<decltype(kKernels)> checks{"pfslam", kKernels};

// A particles buffer: its planes (kernels.h) of size().x particles. Returns the count.
int requireParticles(Kernel kernel, const DeviceImage<float>& particles) {
  checks.requireImage(kernel, "particles", particles);
  const uint2 size = particles.size();
  checks.requireSize(kernel, "particles", size, particlesSize(int(size.x)),
                        fmt::format("3 planes of {} particles", size.x));
  return int(size.x);
}

// A log-weight buffer of the particles' count.
void requireLogWeight(Kernel kernel, const DeviceImage<float>& logWeight, int particles) {
  checks.requireImage(kernel, "logWeight", logWeight);
  checks.requireSize(kernel, "logWeight", logWeight.size(), {unsigned(particles), 1u},
                        fmt::format("one a particle of {}", particles));
}

void requireBeamCount(Kernel kernel, const DeviceImage<float2>& beams, int count) {
  checks.requireImage(kernel, "beams", beams);
  checks.require(count >= 0 && size_t(count) <= beams.count(), kernel, "count {} is not in [0, {}] (the beams buffer's)",
          count, beams.count());
}

bool finite(float v) { return std::isfinite(v); }

void requireGrid(Kernel kernel, const PfGrid& g) {
  checks.require(g.width > 0 && g.height > 0, kernel, "grid {}x{} has no cells", g.width, g.height);
  checks.require(finite(g.resolution) && g.resolution > 0, kernel, "grid resolution {} (must be finite and above 0)",
          g.resolution);
  checks.require(finite(g.originX) && finite(g.originY) && finite(g.outside), kernel,
          "grid origin ({}, {}) and outside score {} (must be finite)", g.originX, g.originY, g.outside);
}

void requireMap(Kernel kernel, const HostMap& map) {
  requireGrid(kernel, map.grid);
  const size_t cells = size_t(map.grid.width) * size_t(map.grid.height);
  checks.require(map.logOdds.size() == cells && map.score.size() == cells, kernel,
          "map of {} log odds and {} scores for grid {}x{} (must be {} each)", map.logOdds.size(), map.score.size(),
          map.grid.width, map.grid.height, cells);
}

}  // namespace

void Kernels::motion(DeviceImage<float>& particles, const PfMotion& m, PhiloxKey key, unsigned cycle) {
  requireParticles(kMotion, particles);
  checks.require(finite(m.dx) && finite(m.dy) && finite(m.dyaw), kMotion, "increment ({}, {}, {}) (must be finite)", m.dx,
          m.dy, m.dyaw);
  checks.require(finite(m.sigmaXY) && finite(m.sigmaYaw) && m.sigmaXY >= 0 && m.sigmaYaw >= 0, kMotion,
          "noise sigmaXY {} and sigmaYaw {} (must be finite and at least 0)", m.sigmaXY, m.sigmaYaw);
  runMotion(particles, m, key, cycle);
}

void Kernels::upload(DeviceImage<float2>& beams, const float2* host, int count) {
  requireBeamCount(kUpload, beams, count);
  checks.require(host != nullptr || count == 0, kUpload, "no host beams for count {}", count);
  runUpload(beams, host, count);
}

void Kernels::weight(DeviceImage<float>& logWeight, const DeviceImage<float>& particles,
                     const DeviceImage<float2>& beams, int count, const PfGrid& grid) {
  const int n = requireParticles(kWeight, particles);
  requireLogWeight(kWeight, logWeight, n);
  requireBeamCount(kWeight, beams, count);
  requireGrid(kWeight, grid);
  checks.require(grid.width == uploadedWidth_ && grid.height == uploadedHeight_, kWeight,
          "grid {}x{} is not the score map uploaded ({}x{}; regionUpload the map first)", grid.width, grid.height,
          uploadedWidth_, uploadedHeight_);
  runWeight(logWeight, particles, beams, count, grid);
}

void Kernels::download(float* host, const DeviceImage<float>& logWeight) {
  checks.requireImage(kDownload, "logWeight", logWeight);
  checks.require(host != nullptr, kDownload, "no host buffer");
  runDownload(host, logWeight);
}

void Kernels::resample(DeviceImage<float>& particles, DeviceImage<float>& logWeight,
                       const std::vector<int>* ancestors, float shift) {
  const int n = requireParticles(kResample, particles);
  requireLogWeight(kResample, logWeight, n);
  if (ancestors) {
    checks.require(ancestors->size() == size_t(n), kResample, "{} ancestors for {} particles", ancestors->size(), n);
    for (size_t i = 0; i < ancestors->size(); ++i)
      checks.require((*ancestors)[i] >= 0 && (*ancestors)[i] < n, kResample, "ancestor {} of particle {} is not in [0, {})",
              (*ancestors)[i], i, n);
  } else {
    checks.require(finite(shift), kResample, "shift {} (must be finite)", shift);
  }
  runResample(particles, logWeight, ancestors, shift);
}

EstimateSums Kernels::estimate(const DeviceImage<float>& particles, const DeviceImage<float>& logWeight) {
  const int n = requireParticles(kEstimate, particles);
  requireLogWeight(kEstimate, logWeight, n);
  return runEstimate(particles, logWeight);
}

CellBox Kernels::mapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model) {
  requireMap(kMapUpdate, map);
  checks.require(finite(laser.x) && finite(laser.y) && finite(laser.yaw), kMapUpdate, "laser pose ({}, {}, {}) (must be finite)",
          laser.x, laser.y, laser.yaw);
  for (const std::vector<float2>* beams : {&scan.hits, &scan.misses})
    for (size_t i = 0; i < beams->size(); ++i)
      checks.require(finite((*beams)[i].x) && finite((*beams)[i].y), kMapUpdate, "{} {} ({}, {}) is not finite",
              beams == &scan.hits ? "hit" : "miss", i, (*beams)[i].x, (*beams)[i].y);
  checks.require(finite(model.logOddsOccupied) && finite(model.logOddsFree) && finite(model.occupiedThreshold) &&
              finite(model.logOddsMin) && finite(model.logOddsMax) && model.logOddsMin <= model.logOddsMax,
          kMapUpdate, "log odds occupied {}, free {}, threshold {}, range [{}, {}] (must be finite, min at most max)",
          model.logOddsOccupied, model.logOddsFree, model.occupiedThreshold, model.logOddsMin, model.logOddsMax);
  checks.require(finite(model.gain), kMapUpdate, "gain {} (must be finite)", model.gain);
  if (model.score == PfScoreModel::likelihood)
    checks.require(finite(model.sigma) && model.sigma > 0 && finite(model.zHit) && model.zHit >= 0 && finite(model.zRand) &&
                model.zRand > 0 && finite(model.maxDistance) && model.maxDistance >= 0,
            kMapUpdate,
            "likelihood sigma {}, zHit {}, zRand {}, maxDistance {} (sigma and zRand above 0, zHit and maxDistance "
            "at least 0, all finite)",
            model.sigma, model.zHit, model.zRand, model.maxDistance);
  return runMapUpdate(map, laser, scan, model);
}

CellBox Kernels::runMapUpdate(HostMap& map, const PfPose& laser, const PfScan& scan, const PfMapModel& model) {
  return updateMap(map, laser, scan, model);
}

void Kernels::regionUpload(const HostMap& map, const CellBox& box) {
  requireMap(kRegionUpload, map);
  const PfGrid& g = map.grid;
  checks.require(box.empty() || (box.x0 >= 0 && box.y0 >= 0 && box.x1 <= g.width && box.y1 <= g.height), kRegionUpload,
          "box [{}, {}) x [{}, {}) is not within grid {}x{}", box.x0, box.x1, box.y0, box.y1, g.width, g.height);
  if (g.width != uploadedWidth_ || g.height != uploadedHeight_) {
    runRegionUpload(map, CellBox{0, 0, g.width, g.height});
    uploadedWidth_ = g.width, uploadedHeight_ = g.height;
    return;
  }
  if (!box.empty()) runRegionUpload(map, box);
}

}  // namespace slamperf::pfslam
