// Planar pose arithmetic and the drifting odometry that both laser datasets derive from their
// reference poses (the synthetic world's exact ones, a corrected CARMEN log's corrected ones).
//
// Odometry noise model (a fraction f, the datasets' `odometry_noise` option): the motion from
// scan i - 1 to scan i, (dx, dy, dyaw) in the frame of scan i - 1's reference pose with
// d = hypot(dx, dy), is reported as
//   dx + f d n0,   dy + f d n1,   dyaw + f (|dyaw| + d * 1 rad/m) n2
// (noise proportional to the motion: a standing robot reports no motion; driving straight drifts
// its heading too, as wheel odometry does), and the odometry pose is the previous odometry pose
// composed with that increment, so errors accumulate. Scan 0's odometry pose is its reference
// pose; with f = 0 every odometry pose is its reference pose exactly.
// n0, n1, n2 are philox_normal12 variates (common/philox.h: sums of 12 uniforms, bounded by +-6)
// keyed by (seed, kLaserDatasetKeyHigh) at counters (i, 3 k + j, 0, kLaserStreamOdometry),
// j = 0, 1, 2, for n_k: a pure function of the seed and the scan, whatever is read before it.
#pragma once

#include <cstdint>

#include "datasets/laser.h"

namespace slamperf {

// The Philox key's high word for dataset noise, so that a dataset seeded like a run never draws
// the run's particle noise; and the counter's last word for each kind of draw.
inline constexpr unsigned kLaserDatasetKeyHigh = 0x4C415352u;  // "LASR"
inline constexpr unsigned kLaserStreamOdometry = 101u;
inline constexpr unsigned kLaserStreamRange = 102u;

// An angle in (-pi, pi].
double wrapAngle(double radians);
// `delta` applied in the frame of `pose`, and its inverse: compose(a, between(a, b)) == b.
Pose2 compose(const Pose2& pose, const Pose2& delta);
Pose2 between(const Pose2& from, const Pose2& to);

// A standard normal variate as the laser datasets draw them (see the top of this file).
double laserNoiseNormal(uint32_t seed, unsigned scan, unsigned component, unsigned stream);

// The increment (dx, dy, dyaw) perturbed as the model above says, for scan `scan`.
Pose2 noisyIncrement(const Pose2& increment, double fraction, uint32_t seed, unsigned scan);

// Feeds scans' reference poses in order; returns each scan's odometry pose.
class DriftingOdometry {
 public:
  DriftingOdometry(double fraction, uint32_t seed) : fraction_(fraction), seed_(seed) {}
  Pose2 next(const Pose2& reference);

 private:
  double fraction_;
  uint32_t seed_;
  unsigned scan_ = 0;
  Pose2 previousReference_, odometry_;
};

}  // namespace slamperf
