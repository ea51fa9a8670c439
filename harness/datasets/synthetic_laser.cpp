// synthetic:<world>[,key=value...] of the "laser" kind: a built-in floor plan, a robot driving a
// closed loop through it, a simulated laser scanner with range noise, drifting odometry and exact
// ground truth. No files.
//
// ---- the world `office` (the only one; `synthetic` alone means it) ------------------------------
// A 20 x 15 m floor, x east and y north in metres, origin at the south-west corner, walls as line
// segments and pillars and tables as circles (floor_plan.h), every surface solid to the laser:
//   outer walls: the rectangle (0, 0)-(20, 15);
//   south rooms: y in [0, 3.5], four rooms split at x = 5, 10, 15, each with a 1 m door in the
//     wall y = 3.5 (x in [2, 3], [7, 8], [12, 13], [17.5, 18.5]); a column (2.5, 1.5) r 0.3, a
//     round table (12.5, 1.75) r 0.4, a desk (16, 1)-(18, 1.8);
//   north rooms: y in [11.5, 15], five rooms split at x = 4, 8, 12, 16, doors in y = 11.5 at x in
//     [1.5, 2.5], [5.5, 6.5], [9.5, 10.5], [13.5, 14.5], [17.5, 18.5]; a desk (5, 13.5)-(7, 14.3),
//     a round table (14, 13.2) r 0.35;
//   west room: x in [0, 3.5], y in [3.5, 11.5], door in x = 3.5 at y in [7, 8]; a column
//     (1.5, 5.5) r 0.3, a cabinet (0.5, 9)-(1.5, 10.5);
//   east lobby: x in [16.5, 20], y in [3.5, 11.5], open to the corridor, pillars (18.2, 5.5) and
//     (18.2, 9.5) r 0.3, a round table (18.6, 7.5) r 0.5;
//   central block: x in [5.5, 14.5], y in [5.5, 9.5], two rooms split at x = 10, doors in its
//     south wall at x in [7.5, 8.5] and [11.5, 12.5], north wall at x in [7, 8] and [12, 13],
//     east wall at y in [7, 8]; a column (7.75, 7.5) r 0.4, a table (12.25, 7.5) r 0.6;
//   the corridor (2 m wide) rings the central block; a cabinet (11, 11.1)-(12, 11.5) against its
//     north wall and a pillar (9.5, 3.75) r 0.2 against its south wall break its symmetry.
//
// Path: the corridor's centre line, the rectangle x in [4.5, 15.5], y in [4.5, 10.5] with its
// corners rounded to 1 m radius (straights and quarter circles: smooth heading, no stop), driven
// counter-clockwise at 0.5 m/s from (10, 4.5) heading east (yaw 0); one loop is 26 + 2 pi =
// 32.28 m, 64.57 s. Scan i is taken at t = i / 10 s, 5 cm of path apart; the default 650 scans
// drive one loop and 1.7 m more, so that the end revisits the start. More scans drive more loops.
// The laser sits at the robot's centre, facing its heading: 181 beams from -90 to +90 degrees,
// 1 degree apart, max range 30 m (the floor is closed, so every beam hits something within 25 m).
// Ground truth is the exact pose each scan is cast from.
//
// Noise (seeded; every draw is a philox_normal12 variate, datasets/laser_odometry.h):
//   range: each hit's range + range_noise * n (metres), n at Philox counter
//     (scan, 3 beam + j, 0, kLaserStreamRange); clamped to [0, max range]; no noise on a miss;
//   odometry: the model of datasets/laser_odometry.h with fraction odometry_noise.
// Options: scans (default 650, 1..10^6), seed (default 1, unsigned 32-bit), range_noise (default
// 0.01 m, 0..1), odometry_noise (default 0.05, 0..1).
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>

#include "common/error.h"
#include "datasets/floor_plan.h"
#include "datasets/laser.h"
#include "datasets/laser_odometry.h"

namespace slamperf {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kScanRate = 10;  // Hz
constexpr double kSpeed = 0.5;    // m/s
constexpr size_t kMaxScans = 1000000;
constexpr const char* kWorlds[] = {"office"};
constexpr const char* kValidKeys = "scans, seed, range_noise, odometry_noise";  // syntheticLaserOptionKeys' too

// ---- the floor plan ----------------------------------------------------------------------------

// A wall along y = `y` from x = `from` to `to`, with doors (gaps) [a, b] in it, in increasing order.
void wallAlongX(FloorPlan& plan, double y, double from, double to, std::vector<std::pair<double, double>> doors) {
  double x = from;
  for (const auto& [a, b] : doors) {
    plan.walls.push_back({x, y, a, y});
    x = b;
  }
  plan.walls.push_back({x, y, to, y});
}

void wallAlongY(FloorPlan& plan, double x, double from, double to, std::vector<std::pair<double, double>> doors) {
  double y = from;
  for (const auto& [a, b] : doors) {
    plan.walls.push_back({x, y, x, a});
    y = b;
  }
  plan.walls.push_back({x, y, x, to});
}

// An axis-aligned box (a desk, a cabinet) from its opposite corners.
void box(FloorPlan& plan, double x0, double y0, double x1, double y1) {
  plan.walls.push_back({x0, y0, x1, y0});
  plan.walls.push_back({x1, y0, x1, y1});
  plan.walls.push_back({x1, y1, x0, y1});
  plan.walls.push_back({x0, y1, x0, y0});
}

FloorPlan officePlan() {
  FloorPlan plan;
  box(plan, 0, 0, 20, 15);  // outer walls
  // South rooms.
  wallAlongX(plan, 3.5, 0, 20, {{2, 3}, {7, 8}, {12, 13}, {17.5, 18.5}});
  for (double x : {5.0, 10.0, 15.0}) wallAlongY(plan, x, 0, 3.5, {});
  plan.pillars.push_back({2.5, 1.5, 0.3});
  plan.pillars.push_back({12.5, 1.75, 0.4});
  box(plan, 16, 1, 18, 1.8);
  // North rooms.
  wallAlongX(plan, 11.5, 0, 20, {{1.5, 2.5}, {5.5, 6.5}, {9.5, 10.5}, {13.5, 14.5}, {17.5, 18.5}});
  for (double x : {4.0, 8.0, 12.0, 16.0}) wallAlongY(plan, x, 11.5, 15, {});
  box(plan, 5, 13.5, 7, 14.3);
  plan.pillars.push_back({14, 13.2, 0.35});
  // West room.
  wallAlongY(plan, 3.5, 3.5, 11.5, {{7, 8}});
  plan.pillars.push_back({1.5, 5.5, 0.3});
  box(plan, 0.5, 9, 1.5, 10.5);
  // East lobby.
  plan.pillars.push_back({18.2, 5.5, 0.3});
  plan.pillars.push_back({18.2, 9.5, 0.3});
  plan.pillars.push_back({18.6, 7.5, 0.5});
  // Central block.
  wallAlongX(plan, 5.5, 5.5, 14.5, {{7.5, 8.5}, {11.5, 12.5}});
  wallAlongX(plan, 9.5, 5.5, 14.5, {{7, 8}, {12, 13}});
  wallAlongY(plan, 5.5, 5.5, 9.5, {});
  wallAlongY(plan, 14.5, 5.5, 9.5, {{7, 8}});
  wallAlongY(plan, 10, 5.5, 9.5, {});
  plan.pillars.push_back({7.75, 7.5, 0.4});
  plan.pillars.push_back({12.25, 7.5, 0.6});
  // The corridor's landmarks.
  box(plan, 11, 11.1, 12, 11.5);
  plan.pillars.push_back({9.5, 3.75, 0.2});
  return plan;
}

// ---- the path ----------------------------------------------------------------------------------

// A piece of the loop: a straight (curvature 0) or an arc of constant curvature (1/m, > 0 left).
struct PathPiece {
  Pose2 start;
  double length, curvature;
};

class LoopPath {
 public:
  LoopPath() {
    const double quarter = kPi / 2;  // a quarter circle of radius 1 m
    const std::pair<double, double> shape[] = {{4.5, 0},     {quarter, 1}, {4, 0},       {quarter, 1}, {9, 0},
                                               {quarter, 1}, {4, 0},       {quarter, 1}, {4.5, 0}};
    Pose2 at{10, 4.5, 0};
    for (const auto& [length, curvature] : shape) {
      pieces_.push_back({at, length, curvature});
      at = along(pieces_.back(), length);
      length_ += length;
    }
  }

  double length() const { return length_; }

  // The pose `s` metres along the loop (any s >= 0: the loop repeats).
  Pose2 pose(double s) const {
    s = std::fmod(s, length_);
    for (const PathPiece& piece : pieces_) {
      if (s <= piece.length) return along(piece, s);
      s -= piece.length;
    }
    return along(pieces_.back(), pieces_.back().length);  // rounding at the loop's end
  }

 private:
  static Pose2 along(const PathPiece& p, double s) {
    const double yaw = p.start.yaw + p.curvature * s;
    if (p.curvature == 0) return {p.start.x + s * std::cos(yaw), p.start.y + s * std::sin(yaw), wrapAngle(yaw)};
    const double r = 1 / p.curvature;
    return {p.start.x + r * (std::sin(yaw) - std::sin(p.start.yaw)),
            p.start.y - r * (std::cos(yaw) - std::cos(p.start.yaw)), wrapAngle(yaw)};
  }

  std::vector<PathPiece> pieces_;
  double length_ = 0;
};

// ---- options -----------------------------------------------------------------------------------

struct Options {
  std::string world = "office";
  size_t scans = 650;
  uint32_t seed = 1;
  double rangeNoise = 0.01, odometryNoise = 0.05;
};

std::string worldList() { return fmt::format("{}", fmt::join(std::begin(kWorlds), std::end(kWorlds), ", ")); }

Options parseOptions(const std::string& spec) {
  Options options;
  std::string head;
  const std::vector<DatasetOption> parts = splitTrailingOptions(spec, head);
  if (!head.empty()) options.world = head;
  if (std::find(std::begin(kWorlds), std::end(kWorlds), options.world) == std::end(kWorlds)) {
    throw Error(fmt::format("synthetic: unknown laser world '{}'; valid worlds: {}", options.world, worldList()));
  }
  auto whole = [&](const DatasetOption& o, unsigned long long lo, unsigned long long hi) {
    unsigned long long v = 0;
    const char* end = o.value.data() + o.value.size();
    auto [ptr, ec] = std::from_chars(o.value.data(), end, v);
    if (o.value.empty() || ec != std::errc() || ptr != end || v < lo || v > hi) {
      throw Error(
          fmt::format("synthetic:{}: {} must be a whole number in [{}, {}], got '{}'", spec, o.key, lo, hi, o.value));
    }
    return v;
  };
  auto real = [&](const DatasetOption& o, double lo, double hi) {
    double v = 0;
    const char* end = o.value.data() + o.value.size();
    auto [ptr, ec] = std::from_chars(o.value.data(), end, v);
    if (o.value.empty() || ec != std::errc() || ptr != end || !(v >= lo && v <= hi)) {
      throw Error(fmt::format("synthetic:{}: {} must be a number in [{}, {}], got '{}'", spec, o.key, lo, hi, o.value));
    }
    return v;
  };
  for (const DatasetOption& o : parts) {
    if (o.key == "scans") {
      options.scans = whole(o, 1, kMaxScans);
    } else if (o.key == "seed") {
      options.seed = uint32_t(whole(o, 0, 4294967295ull));
    } else if (o.key == "range_noise") {
      options.rangeNoise = real(o, 0, 1);
    } else if (o.key == "odometry_noise") {
      options.odometryNoise = real(o, 0, 1);
    } else {
      throw Error(fmt::format("synthetic:{}: unknown option '{}'; valid keys: {}", spec, o.key, kValidKeys));
    }
  }
  return options;
}

// ---- the dataset -------------------------------------------------------------------------------

class SyntheticLaserDataset : public LaserDataset {
 public:
  explicit SyntheticLaserDataset(const Options& options)
      : options_(options), plan_(officePlan()), odometry_(options.odometryNoise, options.seed) {
    geometry_.beams = 181;
    geometry_.angleMin = -kPi / 2;
    geometry_.angleStep = kPi / 180;
    geometry_.maxRange = 30;
    truth_.reserve(options_.scans);
    for (size_t i = 0; i < options_.scans; ++i) truth_.push_back({timeOf(i), toIsometry(poseOf(i))});
  }

  std::string description() const override {
    return fmt::format(
        "synthetic:{} ({} scans at {:g} Hz, {} beams over 180 deg, max range {:g} m, {:.2f} m loop at {:g} m/s; "
        "range noise {:g} m, odometry noise {:g}, seed {})",
        options_.world, options_.scans, kScanRate, geometry_.beams, geometry_.maxRange, path_.length(), kSpeed,
        options_.rangeNoise, options_.odometryNoise, options_.seed);
  }
  std::optional<size_t> frameCount() const override { return options_.scans; }
  const Trajectory& groundTruth() const override { return truth_; }
  const LaserGeometry& geometry() const override { return geometry_; }
  std::string referenceKind() const override { return "ground truth"; }

  bool next(LaserFrame& frame) override {
    if (index_ >= options_.scans) return false;
    const Pose2 pose = poseOf(index_);
    frame.index = index_;
    frame.timestamp = timeOf(index_);
    frame.reference = pose;
    frame.odometry = odometry_.next(pose);
    frame.ranges.resize(geometry_.beams);
    for (size_t b = 0; b < geometry_.beams; ++b) {
      const double angle = pose.yaw + geometry_.angleMin + double(b) * geometry_.angleStep;
      double range = castRay(plan_, pose.x, pose.y, angle, geometry_.maxRange);
      if (range < geometry_.maxRange && options_.rangeNoise > 0) {
        range +=
            options_.rangeNoise * laserNoiseNormal(options_.seed, unsigned(index_), unsigned(b), kLaserStreamRange);
        range = std::clamp(range, 0.0, geometry_.maxRange);
      }
      frame.ranges[b] = float(range);
    }
    ++index_;
    return true;
  }

 private:
  static double timeOf(size_t i) { return double(i) / kScanRate; }
  Pose2 poseOf(size_t i) const { return path_.pose(kSpeed * timeOf(i)); }

  Options options_;
  FloorPlan plan_;
  LoopPath path_;
  LaserGeometry geometry_;
  Trajectory truth_;
  DriftingOdometry odometry_;
  size_t index_ = 0;
};

}  // namespace

std::vector<std::string> syntheticLaserWorldNames() { return {std::begin(kWorlds), std::end(kWorlds)}; }
std::vector<std::string> syntheticLaserOptionKeys() { return {"scans", "seed", "range_noise", "odometry_noise"}; }

std::unique_ptr<LaserDataset> openSyntheticLaserDataset(const std::string& worldAndOptions) {
  return std::make_unique<SyntheticLaserDataset>(parseOptions(worldAndOptions));
}

}  // namespace slamperf
