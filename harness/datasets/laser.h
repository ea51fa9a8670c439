// Laser datasets (the "laser" kind): a stream of 2D range scans, each with the odometry pose the
// robot reported when it took the scan, and an optional reference pose. pfslam reads these.
//
// Poses are planar: (x, y) in metres and yaw in radians, counter-clockwise, in the dataset's world
// frame. As a Trajectory (trajectory.h) a planar pose is the Isometry3d with translation
// (x, y, 0) and the rotation by yaw about z.
//
// Specs (each kind has its own schemes: `synthetic:` here names a 2D world, not an RGB-D scene):
//   carmen:<file>[,key=value...]     a CARMEN log, plain or gzip-compressed (.gz)
//   synthetic:<world>[,key=value...] a built-in floor plan with a simulated laser
// The options, the formats and the noise models are described where each is implemented
// (carmen.cpp, synthetic_laser.cpp) and in `slamperf list`.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "datasets/dataset.h"

namespace slamperf {

struct Pose2 {
  double x = 0, y = 0, yaw = 0;  // metres, metres, radians
};

// The laser's geometry, the same for every scan of a dataset: beam i points at
// angleMin + i * angleStep (radians, counter-clockwise from the laser's heading). Poses are the
// laser's (CARMEN's FLASER poses are; the synthetic world's laser sits at the robot's centre).
struct LaserGeometry {
  size_t beams = 0;
  double angleMin = 0, angleStep = 0;  // radians
  double maxRange = 0;                 // metres: a reading at or beyond it is no hit
};

struct LaserFrame {
  size_t index = 0;          // 0, 1, 2, ... in the order scans are delivered
  double timestamp = 0;      // seconds
  std::vector<float> ranges;  // metres, geometry().beams of them
  Pose2 odometry;            // the laser's odometry pose at the scan (noisy, drifting)
  std::optional<Pose2> reference;  // ground truth (synthetic) or the log's corrected pose
};

class LaserDataset : public Dataset {
 public:
  virtual const LaserGeometry& geometry() const = 0;
  // "ground truth" (synthetic: exact) or "reference" (carmen's corrected poses, from another
  // SLAM system: reports say so).
  virtual std::string referenceKind() const = 0;
  // Fills `frame` (reusing its buffers) with the next scan; false at the end. Throws Error (naming
  // the file and line where there is one) on bad data.
  virtual bool next(LaserFrame& frame) = 0;
};

// Opens a laser dataset from its spec; an unknown scheme, world or option is an Error listing the
// valid ones.
std::unique_ptr<LaserDataset> openLaserDataset(const std::string& spec);

// A planar pose as a Trajectory's pose, and back (the yaw of the rotation's projection on z).
Eigen::Isometry3d toIsometry(const Pose2& pose);
Pose2 toPose2(const Eigen::Isometry3d& pose);

// The concrete laser datasets, which openLaserDataset dispatches to; each takes the spec's part
// after the scheme's colon; and the option keys each takes.
std::unique_ptr<LaserDataset> openCarmenDataset(const std::string& fileAndOptions);
std::unique_ptr<LaserDataset> openSyntheticLaserDataset(const std::string& worldAndOptions);
std::vector<std::string> carmenOptionKeys();
std::vector<std::string> syntheticLaserOptionKeys();
// The names accepted after the laser kind's "synthetic:".
std::vector<std::string> syntheticLaserWorldNames();

}  // namespace slamperf
