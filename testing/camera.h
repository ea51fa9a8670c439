// Pinhole cameras and camera poses for synthetic inputs, and the vertex map of a depth image.
//
// Conventions are the kernels': camera x right, y down, z forward; pixel (x, y) looks along
// ((x - cx) / fx, (y - cy) / fy, 1); depth is z in metres (0: no reading); poses are camera to world.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "common/types.h"
#include "testing/random.h"

namespace slamperf::testkit {

struct Camera {
  Intrinsics k;
  uint2 size;
};

// A Kinect-like pinhole (fx = 525 at 640 pixels wide), principal point at the image centre.
inline Camera kinectCamera(uint2 size) {
  const float f = 525.0f * float(size.x) / 640.0f;
  return {{f, f, 0.5f * (size.x - 1), 0.5f * (size.y - 1)}, size};
}

inline Camera randomCamera(Rng& rng, uint2 size) {
  const float f = float(uniform(rng, 0.6, 1.1)) * float(size.x);
  return {{f, f * float(uniform(rng, 0.97, 1.03)), float(uniform(rng, 0.45, 0.55)) * size.x,
           float(uniform(rng, 0.45, 0.55)) * size.y},
          size};
}

// Camera-to-world pose at `eye` looking at `target`, with image y along world +y where possible.
inline Isometry3d lookAt(const Vector3d& eye, const Vector3d& target,
                                const Vector3d& down = Vector3d::UnitY()) {
  const Vector3d forward = (target - eye).normalized();
  Vector3d right = down.cross(forward);
  if (right.norm() < 1e-6) right = Vector3d::UnitX().cross(forward);
  right.normalize();
  Isometry3d pose = Isometry3d::Identity();
  pose.linear().col(0) = right;
  pose.linear().col(1) = forward.cross(right);
  pose.linear().col(2) = forward;
  pose.translation() = eye;
  return pose;
}

// Camera-frame vertices of a depth image (0 where there is no depth).
inline std::vector<float3> verticesFromDepth(const std::vector<float>& depth, const Camera& camera) {
  std::vector<float3> vertices(depth.size());
  for (unsigned y = 0; y < camera.size.y; ++y)
    for (unsigned x = 0; x < camera.size.x; ++x) {
      const size_t i = x + size_t(camera.size.x) * y;
      const double d = depth[i];
      vertices[i] = d > 0 ? make3(float((x - camera.k.cx) / camera.k.fx * d),
                                  float((y - camera.k.cy) / camera.k.fy * d), float(d))
                          : make3(0.0f);
    }
  return vertices;
}

}  // namespace slamperf::testkit
