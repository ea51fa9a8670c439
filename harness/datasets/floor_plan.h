// A 2D world of walls (line segments) and pillars (circles), and exact ray casting against it: the
// geometry of the synthetic laser datasets (synthetic_laser.cpp).
#pragma once

#include <vector>

namespace slamperf {

struct WallSegment {
  double x0, y0, x1, y1;  // metres
};

struct Pillar {
  double x, y, radius;  // metres
};

struct FloorPlan {
  std::vector<WallSegment> walls;
  std::vector<Pillar> pillars;
};

// The distance along the ray from (x, y) in direction `angle` (radians) to the first wall or
// pillar it meets, or `maxRange` when it meets none nearer. A ray starting inside a pillar meets
// its far side; one grazing a segment's end point meets it.
double castRay(const FloorPlan& plan, double x, double y, double angle, double maxRange);

}  // namespace slamperf
