// What the KinectFusion kernel tests share on top of testing/ (poisoned outputs, bit comparisons,
// random and scene inputs): the set's buffers moved in and out of a backend, its TrackData in
// failure messages, and one realistic synthetic frame with every intermediate of the reference
// pipeline (tests/test_kfusion_kernels.cpp against other backends, tests/test_kfusion_cpu.cpp
// against the scalar functions of kfusion/math.h).
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "kfusion/kernels.h"
#include "kfusion/math.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "registry.h"
#include "testing/compare.h"
#include "testing/device_buffers.h"
#include "testing/fixtures.h"
#include "testing/kfusion_inputs.h"

namespace slamperf::kfusion {

using namespace slamperf::kfusiontest;  // NOLINT: the generators and comparisons are the tests' vocabulary

inline std::unique_ptr<Kernels> makeKernels(const std::string& backend) {
  return slamperf::makeKernels<Kernels>("kfusion", backend, defaultParams());
}

// ---- volumes in and out of a backend ----

inline DeviceVolume uploadedVolume(Kernels& kernels, const std::vector<short2>& voxels, VolumeGeometry geometry) {
  DeviceVolume volume(kernels.device(), geometry);
  volume.buffer().write(voxels.data());
  return volume;
}

inline std::vector<short2> downloaded(const DeviceVolume& volume) {
  std::vector<short2> voxels(DeviceVolume::voxels(volume.geometry()));
  volume.buffer().read(voxels.data());
  return voxels;
}

// An ICP row in failure messages (testing/compare.h's sameBits finds it by argument-dependent lookup).
inline std::string show(const TrackData& t) {
  return fmt::format("result {} error {} J ({} {} {} {} {} {})", t.result, testkit::show(t.error), t.J[0], t.J[1],
                     t.J[2], t.J[3], t.J[4], t.J[5]);
}

// ---- shared test data ----

// Vertices (world frame, 0 where missing) and normals (world, invalid where missing) of a depth
// image seen from `pose`: what a raycast of a perfect model would give as ICP reference.
inline void referenceFromDepth(const std::vector<float>& depth, const Camera& camera, const Isometry3d& pose,
                        std::vector<float3>& vertex, std::vector<float3>& normal) {
  const std::vector<float3> local = verticesFromDepth(depth, camera);
  normal = transformed(normalsFromVertices(local, camera.size), pose, true);
  vertex = transformed(local, pose, false);
  for (size_t i = 0; i < vertex.size(); ++i)
    if (normal[i].x == kInvalidNormal) vertex[i] = make3(0.0f);
}

inline RaycastParams raycastParamsFor(const VolumeGeometry& g, float mu, float nearPlane, float farPlane) {
  const float3 vs = voxelSize(g);
  return {nearPlane, farPlane, std::min(vs.x, std::min(vs.y, vs.z)), 0.75f * mu, mu};
}

// One realistic 320x240 frame of the plane + sphere scene and every intermediate of the
// reference pipeline run on it, computed once with the cpp backend. Each backend test feeds a
// kernel the reference's inputs, so one kernel's difference does not spread to the next.
struct SyntheticFrame {
  static constexpr double kVolumeSize = 2.0;
  static constexpr float kMu = 0.1f;
  Camera camera = kinectCamera({320, 240});
  VolumeGeometry geometry{{64, 64, 64}, {2, 2, 2}};
  Isometry3d pose, nextPose;  // this frame's camera (to world) and the next frame's
  std::vector<uint16_t> depthMm;
  std::vector<float> depth, filtered, half;
  std::vector<float3> vertex, normal;          // this frame, camera frame
  std::vector<float3> nextVertex, nextNormal;  // the next frame, camera frame: the ICP input
  std::vector<short2> volume;                  // this frame integrated twice
  std::vector<float3> refVertex, refNormal;    // raycast of the volume from `pose`
  std::vector<TrackData> track;                // the next frame against the raycast
  uint2 halfSize() const { return {camera.size.x / 2, camera.size.y / 2}; }
  Mat4 K() const { return cameraMatrix(camera.k); }
  Mat4 view() const { return toMat4(pose) * inverseCameraMatrix(camera.k); }
  Mat4 projectReference() const { return cameraMatrix(camera.k) * toMat4(pose.inverse()); }
  RaycastParams raycastParams() const { return raycastParamsFor(geometry, kMu, 0.4f, 4.0f); }
};

inline const SyntheticFrame& syntheticFrame() {
  static const SyntheticFrame frame = [] {
    SyntheticFrame f;
    const Scene scene = planeSphereScene(f.kVolumeSize);
    f.pose = planeSphereCamera(f.kVolumeSize);
    Rng rng(7);  // fixed: the frame is the same every run
    f.nextPose = f.pose * smallMotion(rng, 0.02, 0.02);
    std::vector<float> metres = renderDepth(scene, f.pose, f.camera);
    addSensorNoise(metres, rng, 0.001, 0.02);
    f.depthMm = toMillimetres(metres);
    std::vector<float> nextMetres = renderDepth(scene, f.nextPose, f.camera);
    addSensorNoise(nextMetres, rng, 0.001, 0.02);

    auto k = makeKernels("cpp");
    const uint2 size = f.camera.size;
    const std::vector<float> gaussian = gaussianTaps(2, 4.0f);
    DeviceImage<uint16_t> raw(k->device(), size);
    DeviceImage<float> depth(k->device(), size), filtered(k->device(), size), half(k->device(), f.halfSize());
    k->acquire(raw, f.depthMm.data());
    k->mm2meters(depth, raw, 1);
    k->bilateralFilter(filtered, depth, gaussian, 0.1f, 2);
    k->halfSample(half, filtered, 0.3f, 1);
    DeviceImage<float3> vertex(k->device(), size), normal(k->device(), size);
    k->depth2vertex(vertex, filtered, inverseCameraMatrix(f.camera.k));
    k->vertex2normal(normal, vertex);
    f.depth = depth.download();
    f.filtered = filtered.download();
    f.half = half.download();
    f.vertex = vertex.download();
    f.normal = normal.download();

    DeviceVolume volume(k->device(), f.geometry);
    k->initVolume(volume);
    const Mat4 invTrack = toMat4(f.pose.inverse());
    for (int i = 0; i < 2; ++i) k->integrate(volume, filtered, invTrack, f.K(), f.kMu, 100);
    f.volume = downloaded(volume);
    DeviceImage<float3> refVertex(k->device(), size), refNormal(k->device(), size);
    k->raycast(refVertex, refNormal, volume, f.view(), f.raycastParams());
    f.refVertex = refVertex.download();
    f.refNormal = refNormal.download();

    DeviceImage<float> nextDepth = uploaded(*k, nextMetres, size);
    k->bilateralFilter(filtered, nextDepth, gaussian, 0.1f, 2);
    k->depth2vertex(vertex, filtered, inverseCameraMatrix(f.camera.k));
    k->vertex2normal(normal, vertex);
    f.nextVertex = vertex.download();
    f.nextNormal = normal.download();
    DeviceImage<TrackData> track(k->device(), size);
    k->track(track, vertex, normal, refVertex, refNormal, toMat4(f.pose), f.projectReference(), 0.1f, 0.8f);
    f.track = track.download();
    return f;
  }();
  return frame;
}

// A random scene's analytic TSDF in a non-cubic volume, and a camera outside it looking in.
struct RandomVolume {
  VolumeGeometry geometry{{48, 40, 56}, {1.5f, 1.25f, 1.75f}};
  std::vector<short2> voxels;
  Isometry3d pose;
  float mu;
};

inline RandomVolume randomVolume(Rng& rng) {
  RandomVolume v;
  const Vector3d centre(0.75, 0.625, 0.875);
  const Vector3d eye = centre + Vector3d(uniform(rng, -0.3, 0.3), uniform(rng, -0.3, 0.3), -1.1);
  v.pose = lookAt(eye, centre + 0.15 * unitVector(rng));
  v.mu = float(uniform(rng, 0.06, 0.15));
  // Surfaces 0.8 to 1.9 m from the camera: inside the volume, which spans 1.1 to 2.85 m in z.
  v.voxels = analyticTsdf(randomScene(rng, v.pose, 0.5, 1.9), v.geometry, v.mu);
  return v;
}

}  // namespace slamperf::kfusion
