// Analytic scenes of planes and spheres, and the depth images a sensor would see of them: exact
// ray intersections, Kinect-like noise and dropouts, millimetre quantisation. Conventions as in
// testing/camera.h.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "testing/camera.h"
#include "testing/random.h"

namespace slamperf::testkit {

// The half-space behind a plane: points p with normal . p < offset are solid. normal is unit and
// points into free space.
struct Plane {
  Vector3d normal;
  double offset;
};
struct Sphere {
  Vector3d centre;
  double radius;
};

struct Scene {
  std::vector<Plane> planes;
  std::vector<Sphere> spheres;

  // Smallest t > 0 with origin + t * direction on a surface, or +inf.
  double intersect(const Vector3d& origin, const Vector3d& direction) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Plane& p : planes) {
      const double denominator = p.normal.dot(direction);
      if (std::abs(denominator) < 1e-12) continue;
      const double t = (p.offset - p.normal.dot(origin)) / denominator;
      if (t > 0) best = std::min(best, t);
    }
    for (const Sphere& s : spheres) {
      const Vector3d oc = origin - s.centre;
      const double a = direction.squaredNorm(), b = oc.dot(direction),
                   c = oc.squaredNorm() - s.radius * s.radius;
      const double discriminant = b * b - a * c;
      if (discriminant < 0) continue;
      const double root = std::sqrt(discriminant);
      const double t0 = (-b - root) / a, t1 = (-b + root) / a;
      if (t0 > 0)
        best = std::min(best, t0);
      else if (t1 > 0)
        best = std::min(best, t1);
    }
    return best;
  }

  // Signed distance, positive in free space: exact near a single surface, a bound elsewhere.
  double signedDistance(const Vector3d& point) const {
    double d = std::numeric_limits<double>::infinity();
    for (const Plane& p : planes) d = std::min(d, p.normal.dot(point) - p.offset);
    for (const Sphere& s : spheres) d = std::min(d, (point - s.centre).norm() - s.radius);
    return d;
  }
};

// The standard synthetic scene inside a cubic volume [0, size]^3, seen by a camera at
// (size / 2, size / 2, 0) looking along +z (the pipeline's default initial pose): a slightly
// tilted back wall and a sphere in front of it, left of centre.
inline Scene planeSphereScene(double size) {
  Scene scene;
  const Vector3d wallNormal = Vector3d(0.15, -0.1, -1).normalized();
  const Vector3d wallPoint(0.5 * size, 0.5 * size, 0.8 * size);
  scene.planes.push_back({wallNormal, wallNormal.dot(wallPoint)});
  scene.spheres.push_back({Vector3d(0.42 * size, 0.52 * size, 0.55 * size), 0.16 * size});
  return scene;
}

inline Isometry3d planeSphereCamera(double size) {
  Isometry3d pose = Isometry3d::Identity();
  pose.translation() = Vector3d(0.5 * size, 0.5 * size, 0);
  return pose;
}

// A back plane facing the camera and a few spheres between, all within [minDepth, maxDepth] of
// the camera at `pose` (camera to world).
inline Scene randomScene(Rng& rng, const Isometry3d& pose, double minDepth, double maxDepth) {
  Scene scene;
  const Vector3d forward = pose.linear().col(2);
  const double wallDepth = uniform(rng, 0.6, 0.95) * maxDepth;
  const Vector3d wallNormal = (-forward + 0.4 * unitVector(rng)).normalized();
  scene.planes.push_back({wallNormal, wallNormal.dot(pose * Vector3d(0, 0, wallDepth))});
  const int spheres = uniformInt(rng, 1, 3);
  for (int i = 0; i < spheres; ++i) {
    const double depth = uniform(rng, minDepth + 0.3, std::max(minDepth + 0.4, 0.8 * wallDepth));
    const Vector3d centre =
        pose * Vector3d(uniform(rng, -0.3, 0.3) * depth, uniform(rng, -0.25, 0.25) * depth, depth);
    scene.spheres.push_back({centre, uniform(rng, 0.08, 0.3) * depth});
  }
  return scene;
}

// Depth (z, metres) of the scene seen from `pose` (camera to world); 0 where nothing is hit or the
// depth lies outside [minDepth, maxDepth], as a depth sensor reports it.
inline std::vector<float> renderDepth(const Scene& scene, const Isometry3d& pose, const Camera& camera,
                                      double minDepth = 0.3, double maxDepth = 5.0) {
  std::vector<float> depth(size_t(camera.size.x) * camera.size.y);
  const Vector3d origin = pose.translation();
  for (unsigned y = 0; y < camera.size.y; ++y)
    for (unsigned x = 0; x < camera.size.x; ++x) {
      const Vector3d ray((x - camera.k.cx) / camera.k.fx, (y - camera.k.cy) / camera.k.fy, 1.0);
      const double z = scene.intersect(origin, pose.linear() * ray);  // ray has unit z: t is depth
      depth[x + size_t(camera.size.x) * y] = z >= minDepth && z <= maxDepth ? float(z) : 0.0f;
    }
  return depth;
}

// Kinect-like noise: Gaussian with sigma growing as depth^2, and dropouts (zeros).
inline void addSensorNoise(std::vector<float>& depth, Rng& rng, double sigmaAt1m, double dropoutFraction) {
  std::normal_distribution<double> noise;
  for (float& d : depth) {
    if (d <= 0) continue;
    if (chance(rng, dropoutFraction))
      d = 0;
    else
      d = float(std::max(0.0, d + sigmaAt1m * d * d * noise(rng)));
  }
}

inline std::vector<uint16_t> toMillimetres(const std::vector<float>& depthMetres) {
  std::vector<uint16_t> mm(depthMetres.size());
  for (size_t i = 0; i < mm.size(); ++i)
    mm[i] = uint16_t(std::clamp(std::lround(depthMetres[i] * 1000.0), 0L, 65535L));
  return mm;
}

// A smooth random surface with sensor noise: what a depth camera sees, at random.
inline std::vector<float> randomSceneDepth(Rng& rng, const Camera& camera, double dropoutFraction = 0.1) {
  const Isometry3d pose = Isometry3d::Identity();
  std::vector<float> depth = renderDepth(randomScene(rng, pose, 0.4, 4.8), pose, camera);
  addSensorNoise(depth, rng, 0.002, dropoutFraction);
  return depth;
}

}  // namespace slamperf::testkit
