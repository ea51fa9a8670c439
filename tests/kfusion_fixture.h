// What the KinectFusion kernel tests share: poisoned output images, bit-for-bit comparisons with
// readable failure messages, and one realistic synthetic frame with every intermediate of the
// reference pipeline (tests/test_kfusion_kernels.cpp against other backends,
// tests/test_kfusion_cpu.cpp against the scalar functions of kfusion/math.h).
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "kfusion/kernels.h"
#include "kfusion/math.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "kfusion_test_inputs.h"
#include "registry.h"

namespace slamperf::kfusion {

using namespace slamperf::testinputs;  // NOLINT: the generators are the tests' vocabulary

// Poison patterns: as float, 0xA5A5A5A5 is -2.9e-16 and 0x5A5A5A5A is 1.5e16; as uchar4 their
// alpha is never 255; as TrackData::result they are no result code. No kernel writes them.
constexpr uint8_t kReferencePoison = 0xA5;
constexpr uint8_t kBackendPoison = 0x5A;

inline ParamSet defaultParams() {
  std::vector<ParamSpec> specs = paramSpecs();
  for (const ParamSpec& s : backendParamSpecs("kfusion")) specs.push_back(s);
  return ParamSet(specs);
}

inline std::unique_ptr<Kernels> makeKernels(const std::string& backend) {
  return slamperf::makeKernels<Kernels>("kfusion", backend, defaultParams());
}

// ---- moving data in and out of a backend ----

template <class T>
inline DeviceImage<T> uploaded(Kernels& kernels, const std::vector<T>& host, uint2 size) {
  DeviceImage<T> image(kernels.device(), size);
  EXPECT_EQ(host.size(), image.count());
  image.upload(host.data());
  return image;
}

template <class T>
inline DeviceImage<T> poisoned(Kernels& kernels, uint2 size, uint8_t poison) {
  DeviceImage<T> image(kernels.device(), size);
  const std::vector<unsigned char> bytes(sizeof(T) * image.count(), poison);
  image.buffer().write(bytes.data());
  return image;
}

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

// ---- showing elements in failure messages ----

inline uint32_t bitsOf(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}
inline std::string show(float v) { return fmt::format("{:.9g} [{:08x}]", v, bitsOf(v)); }
inline std::string show(uint16_t v) { return std::to_string(v); }
inline std::string show(float3 v) { return fmt::format("({}, {}, {})", show(v.x), show(v.y), show(v.z)); }
inline std::string show(uchar4 v) { return fmt::format("rgba({}, {}, {}, {})", v.x, v.y, v.z, v.w); }
inline std::string show(short2 v) { return fmt::format("(tsdf {}, weight {})", v.x, v.y); }
inline std::string show(const TrackData& t) {
  return fmt::format("result {} error {} J ({} {} {} {} {} {})", t.result, show(t.error), t.J[0], t.J[1],
                     t.J[2], t.J[3], t.J[4], t.J[5]);
}

template <class T>
inline bool isPoison(const T& value, uint8_t poison) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(&value);
  return std::all_of(bytes, bytes + sizeof(T), [&](unsigned char b) { return b == poison; });
}

// Bitwise equality of two outputs; with poisons, also that neither side left an element unwritten.
// `width` (and for volumes `height`) turn indices into (x, y) or (x, y, z) in the message.
template <class T>
inline ::testing::AssertionResult sameBits(const std::vector<T>& reference, const std::vector<T>& actual,
                                    unsigned width, const std::string& backend, bool poisoned,
                                    unsigned height = 0) {
  auto where = [&](size_t i) {
    return height == 0 ? fmt::format("({}, {})", i % width, i / width)
                       : fmt::format("({}, {}, {})", i % width, i / width % height, i / width / height);
  };
  if (reference.size() != actual.size())
    return ::testing::AssertionFailure() << "sizes differ: " << reference.size() << " vs " << actual.size();
  size_t differing = 0, unwrittenReference = 0, unwrittenBackend = 0;
  std::string examples;
  for (size_t i = 0; i < reference.size(); ++i) {
    if (poisoned && isPoison(reference[i], kReferencePoison)) ++unwrittenReference;
    if (poisoned && isPoison(actual[i], kBackendPoison)) ++unwrittenBackend;
    if (std::memcmp(&reference[i], &actual[i], sizeof(T)) != 0 && differing++ < 6)
      examples +=
          fmt::format("\n  {}: cpp {} | {} {}", where(i), show(reference[i]), backend, show(actual[i]));
  }
  if (differing == 0 && unwrittenReference == 0 && unwrittenBackend == 0)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << differing << " of " << reference.size() << " elements differ; unwritten: " << unwrittenReference
         << " by cpp, " << unwrittenBackend << " by " << backend << examples;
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

// Prints the seed of a failed randomised test, so the run can be replayed.
inline void reportSeedOnFailure(uint64_t seed) {
  if (::testing::Test::HasFailure())
    std::printf("[  SEED    ] %llu (replay with SLAMPERF_TEST_SEED=%llu)\n", (unsigned long long)seed,
                (unsigned long long)seed);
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
