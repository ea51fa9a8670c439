// KinectFusion's inputs for tests and benchmarks: its parameters at their defaults, normals as its
// kernels define them, ICP rows and reductions, TSDF volumes written from a scene's signed
// distance. Built on the set-agnostic generators (testing/random.h, camera.h, scene.h); like them,
// host-only, producing std::vectors that every backend takes through upload().
//
// Volumes span [0, dimension] with voxel (x, y, z) centred at ((x + 0.5) * voxel size, ...).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <utility>
#include <vector>

#include "common/image.h"
#include "common/params.h"
#include "common/types.h"
#include "kfusion/kernels.h"
#include "kfusion/math.h"
#include "kfusion/params.h"
#include "registry.h"
#include "testing/random.h"
#include "testing/scene.h"

namespace slamperf::kfusiontest {

using namespace slamperf::testkit;  // NOLINT: the generators these inputs are made of

// Every KinectFusion and backend parameter at its default.
inline ParamSet defaultParams() {
  std::vector<ParamSpec> specs = kfusion::paramSpecs();
  for (const ParamSpec& s : backendParamSpecs("kfusion")) specs.push_back(s);
  return ParamSet(specs);
}

// ---- normal maps ----

// Normals as the kernels define them (kfusion::vertex2normalPixel), computed on the host.
inline std::vector<float3> normalsFromVertices(const std::vector<float3>& vertices, uint2 size) {
  std::vector<float3> normals(vertices.size());
  const ImageView<const float3> in{vertices.data(), size};
  for (unsigned y = 0; y < size.y; ++y)
    for (unsigned x = 0; x < size.x; ++x)
      normals[x + size_t(size.x) * y] = kfusion::vertex2normalPixel(in, x, y);
  return normals;
}

// Points moved by `pose`, or with `directions` normals rotated by it (invalid ones kept invalid).
inline std::vector<float3> transformed(const std::vector<float3>& points, const Isometry3d& pose,
                                       bool directions) {
  std::vector<float3> out(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const float3 p = points[i];
    if (directions && p.x == kfusion::kInvalidNormal) {
      out[i] = p;
      continue;
    }
    const Vector3d q =
        directions ? Vector3d(pose.linear() * Vector3d(p.x, p.y, p.z)) : pose * Vector3d(p.x, p.y, p.z);
    out[i] = make3(float(q.x()), float(q.y()), float(q.z()));
  }
  return out;
}

// ---- ICP rows ----

// Random ICP rows: inlierFraction inliers with plausible J (n, p x n) and errors, the rest spread
// over the rejection codes. With unusedCodes, some rows carry results no kernel writes (0, 2, -9)
// to exercise renderers' default cases.
inline std::vector<kfusion::TrackData> randomTrackData(Rng& rng, uint2 size, double inlierFraction = 0.6,
                                                       bool unusedCodes = false) {
  using kfusion::TrackData;
  std::vector<TrackData> rows(size_t(size.x) * size.y);
  const int rejections[] = {kfusion::kTrackNoInput, kfusion::kTrackOutside, kfusion::kTrackNoReference,
                            kfusion::kTrackTooFar, kfusion::kTrackBadNormal};
  const int unused[] = {0, 2, -9};
  for (TrackData& row : rows) {
    row = TrackData{};
    if (chance(rng, inlierFraction)) {
      const Vector3d n = unitVector(rng);
      const Vector3d p(uniform(rng, -2, 2), uniform(rng, -1.5, 1.5), uniform(rng, 0.3, 5));
      const Vector3d r = p.cross(n);
      row.result = kfusion::kTrackInlier;
      row.error = float(uniform(rng, -0.05, 0.05));
      const double J[6] = {n.x(), n.y(), n.z(), r.x(), r.y(), r.z()};
      for (int i = 0; i < 6; ++i) row.J[i] = float(J[i]);
    } else if (unusedCodes && chance(rng, 0.2)) {
      row.result = unused[uniformInt(rng, 0, 2)];
    } else {
      row.result = rejections[uniformInt(rng, 0, 4)];
    }
  }
  return rows;
}

// The reduction of point-to-plane ICP rows (J, e), summed in double in the reduction's layout,
// then rounded to float as every backend's reduce returns it.
inline kfusion::Reduction reductionOf(const std::vector<std::pair<Eigen::Matrix<double, 6, 1>, double>>& rows) {
  double sums[kfusion::kReductionSize] = {};
  for (const auto& [J, e] : rows) {
    sums[0] += e * e;
    for (int i = 0; i < 6; ++i) sums[1 + i] += J(i) * e;
    int k = 7;
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) sums[k++] += J(i) * J(j);
    sums[28] += 1;
  }
  kfusion::Reduction r;
  for (int i = 0; i < kfusion::kReductionSize; ++i) r[i] = float(sums[i]);
  return r;
}

// 600 ICP rows of points seen from a camera: spread in depth with random normals (a well-posed
// system), or all on a fronto-parallel plane, which leaves tx, ty and wz unobserved (singular).
inline kfusion::Reduction icpSystem(Rng& rng, bool plane) {
  std::vector<std::pair<Eigen::Matrix<double, 6, 1>, double>> rows;
  for (int i = 0; i < 600; ++i) {
    const Vector3d p(uniform(rng, -1, 1), uniform(rng, -1, 1), plane ? 2.0 : uniform(rng, 0.5, 3));
    const Vector3d n = plane ? Vector3d(0, 0, 1) : unitVector(rng);
    Eigen::Matrix<double, 6, 1> J;
    J << n, p.cross(n);
    rows.push_back({J, uniform(rng, -0.01, 0.01)});
  }
  return reductionOf(rows);
}

// ---- TSDF volumes ----

inline float3 voxelSize(const kfusion::VolumeGeometry& g) {
  return make3(g.dimension.x / g.resolution.x, g.dimension.y / g.resolution.y,
               g.dimension.z / g.resolution.z);
}

// A fused-looking TSDF of the scene: within mu behind surfaces and everywhere in front, the
// truncated signed distance with weight `weight`; deeper inside, unobserved voxels (tsdf 1,
// weight 0) as integration leaves them.
inline std::vector<short2> analyticTsdf(const Scene& scene, const kfusion::VolumeGeometry& g, double mu,
                                        short weight = 10) {
  std::vector<short2> voxels(kfusion::DeviceVolume::voxels(g));
  const float3 vs = voxelSize(g);
  for (unsigned z = 0; z < g.resolution.z; ++z)
    for (unsigned y = 0; y < g.resolution.y; ++y)
      for (unsigned x = 0; x < g.resolution.x; ++x) {
        const Vector3d centre((x + 0.5) * vs.x, (y + 0.5) * vs.y, (z + 0.5) * vs.z);
        const double d = scene.signedDistance(centre);
        short2& v = voxels[x + size_t(g.resolution.x) * (y + size_t(g.resolution.y) * z)];
        if (d > -mu)
          v = {short(std::clamp(d / mu, -1.0, 1.0) * kfusion::kTsdfToShort), weight};
        else
          v = kfusion::emptyVoxel();
      }
  return voxels;
}

}  // namespace slamperf::kfusiontest
