#include "datasets/floor_plan.h"

#include <algorithm>
#include <cmath>

namespace slamperf {

double castRay(const FloorPlan& plan, double x, double y, double angle, double maxRange) {
  const double dx = std::cos(angle), dy = std::sin(angle);
  double nearest = maxRange;
  for (const WallSegment& w : plan.walls) {
    // x + t d = p0 + u (p1 - p0): Cramer's rule on [d, p0 - p1] (t, u) = p0 - origin.
    const double ex = w.x1 - w.x0, ey = w.y1 - w.y0;
    const double det = ex * dy - ey * dx;  // 0: the ray is parallel to the wall
    if (det == 0) continue;
    const double ox = w.x0 - x, oy = w.y0 - y;
    const double t = (ex * oy - ey * ox) / det, u = (dx * oy - dy * ox) / det;
    if (t > 0 && t < nearest && u >= 0 && u <= 1) nearest = t;
  }
  for (const Pillar& p : plan.pillars) {
    // |origin + t d - centre|^2 = r^2 with |d| = 1: t^2 + 2 b t + c = 0.
    const double ox = x - p.x, oy = y - p.y;
    const double b = ox * dx + oy * dy, c = ox * ox + oy * oy - p.radius * p.radius;
    const double discriminant = b * b - c;
    if (discriminant < 0) continue;
    const double root = std::sqrt(discriminant);
    const double t = -b - root > 0 ? -b - root : -b + root;  // the entry, or the exit from inside
    if (t > 0 && t < nearest) nearest = t;
  }
  return nearest;
}

}  // namespace slamperf
