#include "pfslam/pipeline.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf::pfslam {

namespace {

double wrapAngle(double a) { return a - 2 * M_PI * std::floor((a + M_PI) / (2 * M_PI)); }

}  // namespace

PfMotion motionOf(const PlanarPose& previous, const PlanarPose& current, const Params& p) {
  const double c = std::cos(previous.yaw), s = std::sin(previous.yaw);
  const double ex = current.x - previous.x, ey = current.y - previous.y;
  const double dx = c * ex + s * ey, dy = -s * ex + c * ey, dyaw = wrapAngle(current.yaw - previous.yaw);
  const double distance = std::hypot(dx, dy);
  PfMotion m;
  m.dx = float(dx), m.dy = float(dy), m.dyaw = float(dyaw);
  m.sigmaXY = float(p.translationNoise * distance + p.translationFloor);
  m.sigmaYaw = float(p.rotationNoise * std::fabs(dyaw) + p.rotationPerMetre * distance + p.rotationFloor);
  return m;
}

std::vector<int> usedBeams(int beams, int used) {
  if (used <= 0 || used >= beams) used = beams;
  std::vector<int> indices(size_t(std::max(used, 0)));
  for (int k = 0; k < used; ++k) indices[size_t(k)] = int(int64_t(k) * beams / used);
  return indices;
}

void systematicAncestors(const std::vector<double>& weights, double u, std::vector<int>& ancestors) {
  double total = 0;
  for (double w : weights) total += w;
  systematicAncestors(weights, total, u, ancestors);
}

void systematicAncestors(const std::vector<double>& weights, double total, double u, std::vector<int>& ancestors) {
  const size_t n = weights.size();
  ancestors.resize(n);
  if (n == 0) return;
  // Positions (u + i) / N of the normalised weights are (u + i) total / N of the weights as they
  // are: no division a particle.
  const double step = total / double(n);
  const double* w = weights.data();
  double cumulative = w[0];
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    const double position = (u + double(i)) * step;
    while (cumulative < position && j + 1 < n) cumulative += w[++j];
    ancestors[i] = int(j);
  }
}

double resampleUniform(PhiloxKey key, unsigned cycle) {
  return double(philox_uniform(philox4x32(philox_words(0, cycle, 0, PF_STREAM_RESAMPLE), key).w[0]));
}

PlanarPose poseOf(const EstimateSums& s) {
  return {s[1] / s[0], s[2] / s[0], std::atan2(s[4], s[3])};
}

Pipeline::Pipeline(Kernels& kernels, const Params& params, const ScanGeometry& laser, KernelTimer& timer)
    : kernels_(kernels), params_(params), laser_(laser), timer_(timer), key_(random::philox_key(params.seed, 0)) {
  if (laser.beams <= 0) throw Error("pfslam: the laser has no beams");
  if (!(laser.maxRange > 0)) throw Error(fmt::format("pfslam: the laser's maximum range {} is not above 0", laser.maxRange));
  const int cells = int(std::lround(double(params.mapSize) / double(params.resolution)));
  if (cells < 1 || cells > 32768)
    throw Error(fmt::format("parameters 'map.size' = {} and 'map.resolution' = {}: {} cells a side (must be 1 to "
                            "32768)",
                            params.mapSize, params.resolution, cells));
  used_ = usedBeams(laser.beams, params.beams);
  for (int i : used_) {
    const double a = laser.angleMin + i * laser.angleStep;
    directions_.push_back({float(std::cos(a)), float(std::sin(a))});
  }
  maxRange_ = float(params.rangeMax > 0 ? std::min(double(params.rangeMax), laser.maxRange) : laser.maxRange);
  Device& dev = kernels.device();
  particles_ = DeviceImage<float>(dev, particlesSize(params.particles));
  logWeight_ = DeviceImage<float>(dev, {unsigned(params.particles), 1u});
  beams_ = DeviceImage<float2>(dev, {unsigned(used_.size()), 1u});
  PfGrid grid{0, 0, params.resolution, cells, cells, 0};
  map_ = makeHostMap(grid, params.model);
  hostLogWeight_.resize(size_t(params.particles));
}

void Pipeline::start(const PlanarPose& first) {
  // The grid centred on the first pose; every particle there with log weight 0.
  const double half = 0.5 * map_.grid.width * double(map_.grid.resolution);
  map_.grid.originX = float(first.x - half), map_.grid.originY = float(first.y - half);
  const size_t n = size_t(params_.particles);
  std::vector<float> planes(3 * n);
  std::fill(planes.begin(), planes.begin() + n, float(first.x));
  std::fill(planes.begin() + n, planes.begin() + 2 * n, float(first.y));
  std::fill(planes.begin() + 2 * n, planes.end(), float(wrapAngle(first.yaw)));
  particles_.upload(planes.data());
  const std::vector<float> zeros(n, 0.0f);
  logWeight_.upload(zeros.data());
  kernels_.regionUpload(map_, {0, 0, map_.grid.width, map_.grid.height});
  previousOdometry_ = first;
}

void Pipeline::makeScan(const float* ranges) {
  scan_.hits.clear();
  scan_.misses.clear();
  const float freeRange = std::min(params_.model.freeRange, maxRange_);
  for (size_t k = 0; k < used_.size(); ++k) {
    const float r = ranges[used_[k]];
    const float2 d = directions_[k];
    if (!std::isfinite(r) || r < params_.rangeMin) continue;
    if (r >= maxRange_) {
      if (freeRange > 0) scan_.misses.push_back({d.x * freeRange, d.y * freeRange});
    } else {
      scan_.hits.push_back({d.x * r, d.y * r});
    }
  }
}

void Pipeline::resample(CycleStatus& status) {
  const size_t n = hostLogWeight_.size();
  const float* logWeight = hostLogWeight_.data();
  float top = logWeight[0];
  for (size_t i = 1; i < n; ++i) top = std::max(top, logWeight[i]);
  weights_.resize(n);
  double* weights = weights_.data();
  // One pass: the weights relative to the largest, their sum and the sum of their squares; the
  // effective sample size is sum^2 / squares (normalisation cancels out of it).
  double sum = 0, squares = 0;
  for (size_t i = 0; i < n; ++i) {
    const double w = std::exp(double(logWeight[i]) - double(top));
    weights[i] = w;
    sum += w;
    squares += w * w;
  }
  status.ess = sum * sum / squares / double(n);
  status.resampled = status.ess < double(params_.resampleThreshold);
  if (status.resampled) {
    systematicAncestors(weights_, sum, resampleUniform(key_, cycle_), ancestors_);
    kernels_.resample(particles_, logWeight_, &ancestors_, 0.0f);
  } else {
    kernels_.resample(particles_, logWeight_, nullptr, top);
  }
}

CycleStatus Pipeline::processScan(const ScanInput& scan) {
  if (!scan.ranges) throw Error("pfslam: a scan without ranges");
  if (cycle_ == 0) start(scan.odometry);
  CycleStatus status;
  // The first cycle does not move (its increment is 0, without noise); it maps the first scan.
  const PfMotion motion = cycle_ == 0 ? PfMotion{0, 0, 0, 0, 0} : motionOf(previousOdometry_, scan.odometry, params_);
  previousOdometry_ = scan.odometry;
  timedCall(timer_, kMotion, [&] { kernels_.motion(particles_, motion, key_, cycle_); });
  timedCall(timer_, kUpload, [&] {
    makeScan(scan.ranges);
    kernels_.upload(beams_, scan_.hits.data(), int(scan_.hits.size()));
  });
  status.hits = int(scan_.hits.size());
  status.misses = int(scan_.misses.size());
  timedCall(timer_, kWeight,
            [&] { kernels_.weight(logWeight_, particles_, beams_, int(scan_.hits.size()), map_.grid); });
  timedCall(timer_, kDownload, [&] { kernels_.download(hostLogWeight_.data(), logWeight_); });
  timedCall(timer_, kResample, [&] { resample(status); });
  EstimateSums sums{};
  timedCall(timer_, kEstimate, [&] { sums = kernels_.estimate(particles_, logWeight_); });
  pose_ = poseOf(sums);
  const PfPose laser{float(pose_.x), float(pose_.y), float(pose_.yaw)};
  CellBox changed;
  timedCall(timer_, kMapUpdate, [&] { changed = kernels_.mapUpdate(map_, laser, scan_, params_.model); });
  const CellBox whole{0, 0, map_.grid.width, map_.grid.height};
  timedCall(timer_, kRegionUpload,
            [&] { kernels_.regionUpload(map_, params_.upload == MapUpload::whole ? whole : changed); });
  status.changedCells = changed.empty() ? 0 : long(changed.x1 - changed.x0) * (changed.y1 - changed.y0);
  ++cycle_;
  return status;
}

}  // namespace slamperf::pfslam
