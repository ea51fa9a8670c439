// The KinectFusion kernels: every kernel on every backend against the serial C++ reference
// (KFusionBackendTest, instantiated over the registry's backends), hand-worked values of the
// reference on tiny inputs (KFusionReference), and the host-side solve (KFusionSolve).
//
// Backends are driven only through the Kernels interface: inputs go in with upload(), outputs
// come back with download(). Output images are filled with a poison byte pattern before each
// kernel (a different one per backend, neither a value any kernel writes), so an element a
// kernel forgets to write shows up as poison and as a difference (testing/compare.h).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kfusion/kernels.h"
#include "kfusion/math.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "kfusion_expect.h"
#include "kfusion_fixture.h"
#include "kfusion_reference_solve.h"
#include "registry.h"

namespace slamperf::kfusion {
namespace {

// ================================================================================================
// Every kernel on backend X against cpp.
// ================================================================================================

class KFusionBackendTest : public Seeded<BackendTest> {
 protected:
  std::string kernelSet() const override { return "kfusion"; }
  void SetUp() override {
    BackendTest::SetUp();
    if (IsSkipped()) return;
    reference_ = makeKernels("cpp");
    backend_ = makeKernels(GetParam());
  }

  // Runs one kernel on both backends into poisoned output images of `size`; expects the same
  // bits and every element written. run(kernels, out) uploads its own inputs. Returns cpp's output.
  template <class T, class Run>
  std::vector<T> expectSameImage(uint2 size, Run&& run) {
    DeviceImage<T> referenceOut = poisoned<T>(*reference_, size, kReferencePoison);
    run(*reference_, referenceOut);
    DeviceImage<T> backendOut = poisoned<T>(*backend_, size, kBackendPoison);
    run(*backend_, backendOut);
    std::vector<T> expected = referenceOut.download();
    EXPECT_TRUE(sameBits(expected, backendOut.download(), size.x, GetParam(), true));
    return expected;
  }

  // Raycasts `voxels` on both backends; expects the same vertex and normal images, fully written.
  // Returns the fraction of pixels that hit a surface (to keep the comparison meaningful).
  double expectSameRaycast(const std::vector<short2>& voxels, const VolumeGeometry& g, uint2 size,
                           const Mat4& view, const RaycastParams& p) {
    std::vector<float3> vertex[2], normal[2];
    Kernels* kernels[2] = {reference_.get(), backend_.get()};
    const uint8_t poison[2] = {kReferencePoison, kBackendPoison};
    for (int i = 0; i < 2; ++i) {
      const DeviceVolume volume = uploadedVolume(*kernels[i], voxels, g);
      DeviceImage<float3> v = poisoned<float3>(*kernels[i], size, poison[i]);
      DeviceImage<float3> n = poisoned<float3>(*kernels[i], size, poison[i]);
      kernels[i]->raycast(v, n, volume, view, p);
      vertex[i] = v.download();
      normal[i] = n.download();
    }
    EXPECT_TRUE(sameBits(vertex[0], vertex[1], size.x, GetParam(), true)) << "raycast vertices";
    EXPECT_TRUE(sameBits(normal[0], normal[1], size.x, GetParam(), true)) << "raycast normals";
    const auto hits =
        std::count_if(normal[0].begin(), normal[0].end(), [](float3 n) { return n.x != kInvalidNormal; });
    return double(hits) / normal[0].size();
  }

  std::unique_ptr<Kernels> reference_, backend_;
};

TEST_P(KFusionBackendTest, Acquire) {
  {
    SCOPED_TRACE("random depth");
    const uint2 size{160, 120};
    const std::vector<uint16_t> mm = randomDepthMm(rng_, size);
    const auto out = expectSameImage<uint16_t>(size, [&](Kernels& k, auto& o) { k.acquire(o, mm.data()); });
    EXPECT_EQ(out, mm);
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    const auto out = expectSameImage<uint16_t>(f.camera.size,
                                               [&](Kernels& k, auto& o) { k.acquire(o, f.depthMm.data()); });
    EXPECT_EQ(out, f.depthMm);
  }
}

TEST_P(KFusionBackendTest, Mm2meters) {
  struct Case {
    uint2 inSize;
    int ratio;
  };
  for (const Case& c : {Case{{160, 120}, 1}, Case{{160, 120}, 2}, Case{{150, 90}, 3}, Case{{160, 120}, 4}}) {
    SCOPED_TRACE(fmt::format("random depth {}x{}, ratio {}", c.inSize.x, c.inSize.y, c.ratio));
    const std::vector<uint16_t> mm = randomDepthMm(rng_, c.inSize);
    expectSameImage<float>({c.inSize.x / c.ratio, c.inSize.y / c.ratio}, [&](Kernels& k, auto& out) {
      k.mm2meters(out, uploaded(k, mm, c.inSize), c.ratio);
    });
  }
  const SyntheticFrame& f = syntheticFrame();
  for (int ratio : {1, 2}) {
    SCOPED_TRACE(fmt::format("synthetic frame, ratio {}", ratio));
    const auto out = expectSameImage<float>(
        {f.camera.size.x / ratio, f.camera.size.y / ratio},
        [&](Kernels& k, auto& o) { k.mm2meters(o, uploaded(k, f.depthMm, f.camera.size), ratio); });
    if (ratio == 1) {
      EXPECT_TRUE(sameBits(f.depth, out, f.camera.size.x, "cpp (frame)", false));
    }
  }
}

TEST_P(KFusionBackendTest, BilateralFilter) {
  auto compare = [&](const std::vector<float>& depth, uint2 size, int radius, float sigmaPixels,
                     float sigmaRange) {
    SCOPED_TRACE(fmt::format("radius {}, sigma {} px, {} m", radius, sigmaPixels, sigmaRange));
    const std::vector<float> gaussian = gaussianTaps(radius, sigmaPixels);
    return expectSameImage<float>(size, [&](Kernels& k, auto& out) {
      k.bilateralFilter(out, uploaded(k, depth, size), gaussian, sigmaRange, radius);
    });
  };
  {
    SCOPED_TRACE("random depth");
    const uint2 size{120, 90};
    compare(randomDepth(rng_, size), size, 2, 4.0f, 0.1f);
    const Camera camera = randomCamera(rng_, {160, 120});
    compare(randomSceneDepth(rng_, camera), camera.size, uniformInt(rng_, 0, 4), float(uniform(rng_, 0.5, 6)),
            float(uniform(rng_, 0.02, 0.3)));
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    const auto out = compare(f.depth, f.camera.size, 2, 4.0f, 0.1f);
    EXPECT_TRUE(sameBits(f.filtered, out, f.camera.size.x, "cpp (frame)", false));
  }
}

TEST_P(KFusionBackendTest, HalfSample) {
  auto compare = [&](const std::vector<float>& depth, uint2 size, float eDelta, int radius) {
    SCOPED_TRACE(fmt::format("{}x{}, eDelta {}, radius {}", size.x, size.y, eDelta, radius));
    return expectSameImage<float>({size.x / 2, size.y / 2}, [&](Kernels& k, auto& out) {
      k.halfSample(out, uploaded(k, depth, size), eDelta, radius);
    });
  };
  {
    SCOPED_TRACE("random depth");
    const uint2 size{160, 120};
    compare(randomDepth(rng_, size), size, 0.3f, 1);
    const Camera camera = randomCamera(rng_, size);
    const std::vector<float> scene = randomSceneDepth(rng_, camera);
    compare(scene, size, float(uniform(rng_, 0.05, 0.5)), 1);
    compare(scene, size, 0.3f, 2);
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    const auto out = compare(f.filtered, f.camera.size, 0.3f, 1);
    EXPECT_TRUE(sameBits(f.half, out, f.halfSize().x, "cpp (frame)", false));
  }
}

TEST_P(KFusionBackendTest, Depth2vertex) {
  auto compare = [&](const std::vector<float>& depth, const Camera& camera) {
    return expectSameImage<float3>(camera.size, [&](Kernels& k, auto& out) {
      k.depth2vertex(out, uploaded(k, depth, camera.size), inverseCameraMatrix(camera.k));
    });
  };
  {
    SCOPED_TRACE("random depth");
    const Camera camera = randomCamera(rng_, {160, 120});
    compare(randomDepth(rng_, camera.size), camera);
    compare(randomSceneDepth(rng_, camera), camera);
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    EXPECT_TRUE(sameBits(f.vertex, compare(f.filtered, f.camera), f.camera.size.x, "cpp (frame)", false));
    const Camera halfCamera{scaled(f.camera.k, 0.5f), f.halfSize()};
    compare(f.half, halfCamera);
  }
}

TEST_P(KFusionBackendTest, Vertex2normal) {
  auto compare = [&](const std::vector<float3>& vertex, uint2 size) {
    return expectSameImage<float3>(
        size, [&](Kernels& k, auto& out) { k.vertex2normal(out, uploaded(k, vertex, size)); });
  };
  {
    SCOPED_TRACE("random depth");
    const Camera camera = randomCamera(rng_, {160, 120});
    compare(verticesFromDepth(randomSceneDepth(rng_, camera), camera), camera.size);
    compare(verticesFromDepth(randomDepth(rng_, camera.size), camera), camera.size);
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    EXPECT_TRUE(sameBits(f.normal, compare(f.vertex, f.camera.size), f.camera.size.x, "cpp (frame)", false));
  }
}

TEST_P(KFusionBackendTest, Track) {
  auto compare = [&](const std::vector<float3>& inVertex, const std::vector<float3>& inNormal,
                     const std::vector<float3>& refVertex, const std::vector<float3>& refNormal, uint2 size,
                     const Mat4& Ttrack, const Mat4& view, float distThreshold, float normalThreshold) {
    SCOPED_TRACE(fmt::format("thresholds {} m, {}", distThreshold, normalThreshold));
    return expectSameImage<TrackData>(size, [&](Kernels& k, auto& out) {
      k.track(out, uploaded(k, inVertex, size), uploaded(k, inNormal, size), uploaded(k, refVertex, size),
              uploaded(k, refNormal, size), Ttrack, view, distThreshold, normalThreshold);
    });
  };
  {
    SCOPED_TRACE("random scene, moved camera");
    const Camera camera = randomCamera(rng_, {160, 120});
    const Isometry3d refPose = smallMotion(rng_, 0.5, 1.0);
    const Scene scene = randomScene(rng_, refPose, 0.4, 4.8);
    const Isometry3d inPose = refPose * smallMotion(rng_, 0.03, 0.03);
    std::vector<float> refDepth = renderDepth(scene, refPose, camera),
                       inDepth = renderDepth(scene, inPose, camera);
    // Light noise, as after the bilateral filter: raw Kinect noise would make most normals disagree.
    addSensorNoise(refDepth, rng_, 0.0005, 0.02);
    addSensorNoise(inDepth, rng_, 0.0005, 0.02);
    std::vector<float3> refVertex, refNormal;
    referenceFromDepth(refDepth, camera, refPose, refVertex, refNormal);
    const std::vector<float3> inVertex = verticesFromDepth(inDepth, camera);
    const std::vector<float3> inNormal = normalsFromVertices(inVertex, camera.size);
    const Mat4 Ttrack = toMat4(inPose * smallMotion(rng_, 0.01, 0.01));
    const Mat4 view = cameraMatrix(camera.k) * toMat4(refPose.inverse());
    const auto out = compare(inVertex, inNormal, refVertex, refNormal, camera.size, Ttrack, view, 0.1f, 0.8f);
    compare(inVertex, inNormal, refVertex, refNormal, camera.size, Ttrack, view,
            float(uniform(rng_, 0.005, 0.05)), float(uniform(rng_, 0.9, 0.999)));
    const auto inliers =
        std::count_if(out.begin(), out.end(), [](const TrackData& t) { return t.result == 1; });
    EXPECT_GT(inliers, long(out.size() / 4)) << "the random case should be mostly trackable";
  }
  {
    SCOPED_TRACE("random depth noise");
    const Camera camera = randomCamera(rng_, {120, 90});
    const std::vector<float3> inVertex = verticesFromDepth(randomDepth(rng_, camera.size), camera);
    std::vector<float3> refVertex, refNormal;
    referenceFromDepth(randomDepth(rng_, camera.size), camera, Isometry3d::Identity(), refVertex, refNormal);
    compare(inVertex, normalsFromVertices(inVertex, camera.size), refVertex, refNormal, camera.size,
            toMat4(smallMotion(rng_, 0.05, 0.05)), cameraMatrix(camera.k), 0.5f, 0.0f);
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    const auto out = compare(f.nextVertex, f.nextNormal, f.refVertex, f.refNormal, f.camera.size,
                             toMat4(f.pose), f.projectReference(), 0.1f, 0.8f);
    EXPECT_TRUE(sameBits(f.track, out, f.camera.size.x, "cpp (frame)", false));
  }
}

TEST_P(KFusionBackendTest, Reduce) {
  auto compare = [&](const std::vector<TrackData>& rows, uint2 size) {
    const Reduction expected = reference_->reduce(uploaded(*reference_, rows, size), size);
    const Reduction magnitudes = reference_->reduce(uploaded(*reference_, absoluteRows(rows), size), size);
    EXPECT_TRUE(sameReduction(expected, backend_->reduce(uploaded(*backend_, rows, size), size), GetParam(),
                              magnitudes));
    return expected;
  };
  {
    SCOPED_TRACE("random rows");
    const uint2 size{160, 120};
    const Reduction r = compare(randomTrackData(rng_, size), size);
    EXPECT_GT(r[28], 0.4f * size.x * size.y);
    compare(randomTrackData(rng_, {37, 23}, 0.9), {37, 23});  // sizes that are no multiple of a work group
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    compare(f.track, f.camera.size);
  }
}

TEST_P(KFusionBackendTest, InitVolumeAndIntegrate) {
  Kernels* kernels[2] = {reference_.get(), backend_.get()};
  {
    SCOPED_TRACE("random scene from three poses");
    // Non-cubic on purpose, so x/y/z mix-ups in indexing show.
    const VolumeGeometry g{{40, 32, 48}, {1.25f, 1.0f, 1.5f}};
    const Vector3d centre(0.625, 0.5, 0.75);
    const Camera camera = randomCamera(rng_, {120, 90});
    std::vector<Isometry3d> poses;
    for (int i = 0; i < 3; ++i) {
      const Vector3d eye = centre + Vector3d(uniform(rng_, -0.3, 0.3), uniform(rng_, -0.3, 0.3), -0.9);
      poses.push_back(lookAt(eye, centre + 0.2 * unitVector(rng_)));
    }
    const Scene scene = randomScene(rng_, poses[0], 0.5, 2.2);
    const float mu = float(uniform(rng_, 0.05, 0.15));
    const float maxWeight = 2;  // the third integration meets the cap

    DeviceVolume volume[2];
    for (int i = 0; i < 2; ++i) {
      volume[i] = DeviceVolume(kernels[i]->device(), g);
      fill(volume[i].buffer(), i == 0 ? kReferencePoison : kBackendPoison);
      kernels[i]->initVolume(volume[i]);
    }
    const std::vector<short2> empty = downloaded(volume[0]);
    EXPECT_TRUE(sameBits(empty, downloaded(volume[1]), g.resolution.x, GetParam(), true, g.resolution.y))
        << "initVolume";
    EXPECT_TRUE(std::all_of(empty.begin(), empty.end(), [](short2 v) { return v.x == 32766 && v.y == 0; }));

    for (int step = 0; step < 3; ++step) {
      SCOPED_TRACE(fmt::format("integration {}", step + 1));
      std::vector<float> depth = renderDepth(scene, poses[step], camera);
      addSensorNoise(depth, rng_, 0.002, 0.05);
      for (int i = 0; i < 2; ++i)
        kernels[i]->integrate(volume[i], uploaded(*kernels[i], depth, camera.size),
                              toMat4(poses[step].inverse()), cameraMatrix(camera.k), mu, maxWeight);
      const std::vector<short2> expected = downloaded(volume[0]);
      EXPECT_TRUE(
          sameBits(expected, downloaded(volume[1]), g.resolution.x, GetParam(), false, g.resolution.y));
      const auto updated = std::count_if(expected.begin(), expected.end(), [](short2 v) { return v.y > 0; });
      EXPECT_GT(updated, long(expected.size() / 10)) << "the integration should reach much of the volume";
    }
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    std::vector<short2> result[2];
    for (int i = 0; i < 2; ++i) {
      DeviceVolume volume(kernels[i]->device(), f.geometry);
      kernels[i]->initVolume(volume);
      const DeviceImage<float> depth = uploaded(*kernels[i], f.filtered, f.camera.size);
      for (int n = 0; n < 2; ++n)
        kernels[i]->integrate(volume, depth, toMat4(f.pose.inverse()), f.K(), f.kMu, 100);
      result[i] = downloaded(volume);
    }
    const unsigned width = f.geometry.resolution.x, height = f.geometry.resolution.y;
    EXPECT_TRUE(sameBits(result[0], result[1], width, GetParam(), false, height));
    EXPECT_TRUE(sameBits(f.volume, result[0], width, "cpp (frame)", false, height));
  }
}


TEST_P(KFusionBackendTest, Raycast) {
  {
    SCOPED_TRACE("random analytic volume");
    const RandomVolume v = randomVolume(rng_);
    const Camera camera = randomCamera(rng_, {160, 120});
    const Mat4 view = toMat4(v.pose) * inverseCameraMatrix(camera.k);
    const RaycastParams p = raycastParamsFor(v.geometry, v.mu, float(uniform(rng_, 0.1, 0.4)), 4.0f);
    EXPECT_GT(expectSameRaycast(v.voxels, v.geometry, camera.size, view, p), 0.2);
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    EXPECT_GT(expectSameRaycast(f.volume, f.geometry, f.camera.size, f.view(), f.raycastParams()), 0.5);
  }
}

TEST_P(KFusionBackendTest, RenderDepth) {
  {
    SCOPED_TRACE("random depth");
    const uint2 size{160, 120};
    const std::vector<float> depth = randomDepth(rng_, size, 0.05, 6.0);  // some below near, some beyond far
    const float nearPlane = float(uniform(rng_, 0.2, 1.0)), farPlane = float(uniform(rng_, 3, 5));
    expectSameImage<uchar4>(size, [&](Kernels& k, auto& out) {
      k.renderDepth(out, uploaded(k, depth, size), nearPlane, farPlane);
    });
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    expectSameImage<uchar4>(f.camera.size, [&](Kernels& k, auto& out) {
      k.renderDepth(out, uploaded(k, f.depth, f.camera.size), 0.4f, 4.0f);
    });
  }
}

TEST_P(KFusionBackendTest, RenderTrack) {
  {
    SCOPED_TRACE("random rows, every result code");
    const uint2 size{160, 120};
    const std::vector<TrackData> rows = randomTrackData(rng_, size, 0.3, true);
    expectSameImage<uchar4>(size,
                            [&](Kernels& k, auto& out) { k.renderTrack(out, uploaded(k, rows, size)); });
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    expectSameImage<uchar4>(f.camera.size, [&](Kernels& k, auto& out) {
      k.renderTrack(out, uploaded(k, f.track, f.camera.size));
    });
  }
}

TEST_P(KFusionBackendTest, RenderVolume) {
  auto compare = [&](const std::vector<short2>& voxels, const VolumeGeometry& g, uint2 size, const Mat4& view,
                     const RaycastParams& p, float3 light, float3 ambient) {
    return expectSameImage<uchar4>(size, [&](Kernels& k, auto& out) {
      k.renderVolume(out, uploadedVolume(k, voxels, g), view, p, light, ambient);
    });
  };
  {
    SCOPED_TRACE("random analytic volume");
    const RandomVolume v = randomVolume(rng_);
    const Camera camera = randomCamera(rng_, {160, 120});
    const Vector3d eye = v.pose.translation() + 0.5 * unitVector(rng_);
    const float3 light = make3(float(eye.x()), float(eye.y()), float(eye.z()));
    const float3 ambient =
        make3(float(uniform(rng_, 0, 0.3)), float(uniform(rng_, 0, 0.3)), float(uniform(rng_, 0, 0.3)));
    const auto out =
        compare(v.voxels, v.geometry, camera.size, toMat4(v.pose) * inverseCameraMatrix(camera.k),
                raycastParamsFor(v.geometry, v.mu, 0.2f, 4.0f), light, ambient);
    const auto lit = std::count_if(out.begin(), out.end(), [](uchar4 c) { return c.x || c.y || c.z; });
    EXPECT_GT(lit, long(out.size() / 5));
  }
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    const Vector3d eye = f.pose.translation();
    compare(f.volume, f.geometry, f.camera.size, f.view(), f.raycastParams(),
            make3(float(eye.x()), float(eye.y()), float(eye.z())), make3(0.1f));
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, KFusionBackendTest, ::testing::ValuesIn(backendNames("cpp")), backendName);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(KFusionBackendTest);

// ================================================================================================
// Hand-worked values of the reference backend on tiny inputs.
// ================================================================================================

class KFusionReference : public ::testing::Test {
 protected:
  std::unique_ptr<Kernels> k = makeKernels("cpp");
};

TEST_F(KFusionReference, Mm2metersOf4x4) {
  const uint2 size{4, 4};
  const std::vector<uint16_t> mm = {0,    300,   1000, 1234,  //
                                    5000, 65535, 1,    999,   //
                                    2500, 0,     4321, 800,   //
                                    7,    1500,  3000, 4000};
  const DeviceImage<uint16_t> in = uploaded(*k, mm, size);
  DeviceImage<float> full(k->device(), size), half(k->device(), {2, 2});
  k->mm2meters(full, in, 1);
  k->mm2meters(half, in, 2);
  const std::vector<float> f = full.download(), h = half.download();
  for (size_t i = 0; i < mm.size(); ++i) EXPECT_FLOAT_EQ(f[i], mm[i] / 1000.0) << "pixel " << i;
  // Ratio 2 takes the top-left sample of each 2x2 block (nearest, no averaging).
  EXPECT_FLOAT_EQ(h[0], 0.0f);
  EXPECT_FLOAT_EQ(h[1], 1.0f);
  EXPECT_FLOAT_EQ(h[2], 2.5f);
  EXPECT_FLOAT_EQ(h[3], 4.321f);
}

std::vector<float> bilateral(Kernels& k, const std::vector<float>& depth, uint2 size,
                             const std::vector<float>& taps, float eDelta) {
  DeviceImage<float> out(k.device(), size);
  k.bilateralFilter(out, uploaded(k, depth, size), taps, eDelta, int(taps.size() / 2));
  return out.download();
}

TEST_F(KFusionReference, BilateralKeepsConstantImage) {
  const uint2 size{8, 8};
  const std::vector<float> out =
      bilateral(*k, std::vector<float>(64, 1.5f), size, gaussianTaps(2, 4.0f), 0.1f);
  for (size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i], 1.5f, 1e-6) << "pixel " << i;
}

TEST_F(KFusionReference, BilateralKeepsStepEdgeSharp) {
  // A 0.5 m step is 5 range sigmas: the far side's range weight is exp(-12.5) = 3.7e-6, so no
  // pixel moves by more than ~0.5 m * 3.7e-6 = 2e-6 m; 1e-5 m leaves room for float rounding.
  const uint2 size{8, 8};
  std::vector<float> depth(64);
  for (unsigned y = 0; y < 8; ++y)
    for (unsigned x = 0; x < 8; ++x) depth[x + 8 * y] = x < 4 ? 1.0f : 1.5f;
  const std::vector<float> out = bilateral(*k, depth, size, gaussianTaps(2, 4.0f), 0.1f);
  for (size_t i = 0; i < out.size(); ++i)
    EXPECT_NEAR(out[i], depth[i], 1e-5) << "pixel (" << i % 8 << ", " << i / 8 << ")";
}

TEST_F(KFusionReference, BilateralNextToZeroUsesOnlyNonZeroNeighbours) {
  // Radius 1, spatial sigma 1 px: taps exp(-1/2), 1, exp(-1/2); range sigma 0.1 m.
  const double edge = std::exp(-0.5), sigmaRange = 0.1;
  const std::vector<float> taps = {float(edge), 1.0f, float(edge)};
  const uint2 size{5, 5};
  std::vector<float> depth(25, 1.0f);
  auto at = [&](int x, int y) -> float& { return depth[x + 5 * y]; };
  at(1, 1) = 1.05f;
  at(2, 1) = 1.02f;
  at(3, 2) = 0.0f;  // a hole right of the centre
  at(1, 0) = 1.03f;
  at(0, 1) = 0.0f;  // a hole below the corner
  const std::vector<float> out = bilateral(*k, depth, size, taps, float(sigmaRange));

  // Weighted mean over the 3x3 window (coordinates clamped at the border), skipping zeros.
  auto expected = [&](int cx, int cy) {
    const double centre = at(cx, cy);
    double sum = 0, weighted = 0;
    for (int j = -1; j <= 1; ++j)
      for (int i = -1; i <= 1; ++i) {
        const double s = at(std::clamp(cx + i, 0, 4), std::clamp(cy + j, 0, 4));
        if (s == 0) continue;
        const double w = (i == 0 ? 1 : edge) * (j == 0 ? 1 : edge) *
                         std::exp(-(s - centre) * (s - centre) / (2 * sigmaRange * sigmaRange));
        sum += w;
        weighted += w * s;
      }
    return weighted / sum;
  };
  // The centre (2, 2) by hand: neighbours 1.05 (diagonal, range weight exp(-0.05^2 / 0.02)),
  // 1.02 (above, exp(-0.02^2 / 0.02)), the hole (skipped) and six at 1.0 (with the centre).
  const double a = 1.05f, b = 1.02f;  // the samples as the image holds them
  const double e2 = edge * edge, wA = e2 * std::exp(-(a - 1) * (a - 1) / 0.02),
               wB = edge * std::exp(-(b - 1) * (b - 1) / 0.02);
  const double centreByHand =
      (wA * a + wB * b + 1.0 * (1 + edge + edge + e2 + e2 + e2)) / (wA + wB + 1 + edge + edge + e2 + e2 + e2);
  EXPECT_NEAR(expected(2, 2), centreByHand, 1e-12);
  EXPECT_NEAR(out[2 + 5 * 2], centreByHand, 1e-6);
  // The corner (0, 0): the clamped window counts (0, 0) four times, (1, 0) and (0, 1) twice.
  EXPECT_NEAR(out[0], expected(0, 0), 1e-6);
  EXPECT_NEAR(out[1 + 5 * 1], expected(1, 1), 1e-6);
  // A pixel without depth stays without depth.
  EXPECT_EQ(out[3 + 5 * 2], 0.0f);
  EXPECT_EQ(out[0 + 5 * 1], 0.0f);
}

TEST_F(KFusionReference, HalfSampleOf4x4) {
  // Each output pixel averages its 2x2 block's samples within eDelta of the block's top-left one.
  const uint2 size{4, 4};
  const std::vector<float> depth = {1.0f, 1.1f, 2.0f, 2.0f,  //
                                    2.0f, 1.2f, 2.0f, 2.0f,  //
                                    0.0f, 1.5f, 3.0f, 0.0f,  //
                                    0.0f, 1.5f, 3.1f, 3.05f};
  DeviceImage<float> out(k->device(), {2, 2});
  k->halfSample(out, uploaded(*k, depth, size), 0.3f, 1);
  const std::vector<float> h = out.download();
  EXPECT_NEAR(h[0], (1.0 + 1.1 + 1.2) / 3, 1e-6) << "2.0 is more than 0.3 from 1.0";
  EXPECT_NEAR(h[1], 2.0, 1e-6);
  EXPECT_EQ(h[2], 0.0f) << "a block whose first sample is missing stays missing";
  EXPECT_NEAR(h[3], (3.0 + 3.1 + 3.05) / 3, 1e-6) << "the missing sample is not averaged in";
}

TEST_F(KFusionReference, VerticesAndNormalsOfTiltedPlane) {
  // The plane m . p = D (m unit, pointing away from the camera): depth(x, y) = D / (m . ray).
  const Camera camera{{30, 30, 15.5f, 11.5f}, {32, 24}};
  const Vector3d m = Vector3d(0.3, -0.2, 1).normalized();
  const double D = 1.2;
  std::vector<float> depth(32 * 24);
  for (unsigned y = 0; y < 24; ++y)
    for (unsigned x = 0; x < 32; ++x)
      depth[x + 32 * y] = float(D / m.dot(Vector3d((x - 15.5) / 30, (y - 11.5) / 30, 1)));
  const unsigned holeX = 10, holeY = 8;
  depth[holeX + 32 * holeY] = 0;

  DeviceImage<float3> vertex(k->device(), camera.size), normal(k->device(), camera.size);
  k->depth2vertex(vertex, uploaded(*k, depth, camera.size), inverseCameraMatrix(camera.k));
  k->vertex2normal(normal, vertex);
  const std::vector<float3> v = vertex.download(), n = normal.download();
  for (unsigned y = 0; y < 24; ++y)
    for (unsigned x = 0; x < 32; ++x) {
      SCOPED_TRACE(fmt::format("pixel ({}, {})", x, y));
      const size_t i = x + 32 * y;
      const double d = depth[i];
      EXPECT_NEAR(v[i].x, (x - 15.5) / 30 * d, 1e-6);
      EXPECT_NEAR(v[i].y, (y - 11.5) / 30 * d, 1e-6);
      EXPECT_EQ(v[i].z, depth[i]);
      const bool besideHole = (x == holeX && (y + 1 == holeY || y == holeY + 1)) ||
                              (y == holeY && (x + 1 == holeX || x == holeX + 1));
      if (besideHole) {
        EXPECT_EQ(n[i].x, kInvalidNormal) << "a neighbour has no depth";
      } else {
        // Toward the camera: -m. Borders use one-sided differences, which lie on the plane too.
        // The hole itself gets its neighbours' normal: vertex2normal does not look at the centre
        // vertex (as SLAMBench).
        EXPECT_NEAR(n[i].x, -m.x(), 1e-5);
        EXPECT_NEAR(n[i].y, -m.y(), 1e-5);
        EXPECT_NEAR(n[i].z, -m.z(), 1e-5);
      }
    }
}

TEST_F(KFusionReference, TsdfUpdateOfOneVoxel) {
  // An 8^3, 1 m volume (voxels 0.125 m); the camera looks along +z from (0.4375, 0.4375, -0.25),
  // so voxel column (3, 3, k) lies on the optical axis at camera depth 0.3125 + 0.125 k.
  // Depth 0.75 m everywhere except columns 0-3, which have no reading. mu = 0.1 m.
  const VolumeGeometry g{{8, 8, 8}, {1, 1, 1}};
  const Camera camera{{16, 16, 7.5f, 7.5f}, {16, 16}};
  Isometry3d pose = Isometry3d::Identity();
  pose.translation() = Vector3d(0.4375, 0.4375, -0.25);
  const Mat4 invTrack = toMat4(pose.inverse()), K = cameraMatrix(camera.k);
  const float mu = 0.1f;
  auto depthImage = [&](float d) {
    std::vector<float> depth(16 * 16, d);
    for (unsigned y = 0; y < 16; ++y)
      for (unsigned x = 0; x < 4; ++x) depth[x + 16 * y] = 0;
    return uploaded(*k, depth, camera.size);
  };
  DeviceVolume volume(k->device(), g);
  k->initVolume(volume);
  auto voxel = [&](const std::vector<short2>& v, unsigned x, unsigned y, unsigned z) {
    return v[x + 8 * (y + 8 * z)];
  };
  // A running weighted average of sdf = min(1, ray distance / mu), stored as short(tsdf * 32766).
  auto fuse = [](short2 old, double sdf, double maxWeight) {
    const double tsdf = old.x / 32766.0, w = old.y;
    const double fused = std::clamp((w * tsdf + sdf) / (w + 1), -1.0, 1.0);
    return std::pair<double, int>(fused * 32766, int(std::min(w + 1, maxWeight)));
  };
  auto expectVoxel = [](short2 actual, std::pair<double, int> expected) {
    // The kernel truncates a float to short; float vs double rounding may move it by one count.
    EXPECT_NEAR(actual.x, std::trunc(expected.first), 1.0);
    EXPECT_EQ(actual.y, expected.second);
  };

  k->integrate(volume, depthImage(0.75f), invTrack, K, mu, 100);
  const std::vector<short2> once = downloaded(volume);
  // On the axis the ray distance is the z difference 0.75 - (0.3125 + 0.125 k).
  EXPECT_EQ(voxel(once, 3, 3, 0).x, 32766) << "0.4375 m in front: truncated to 1";
  EXPECT_EQ(voxel(once, 3, 3, 2).x, 32766) << "0.1875 m in front: truncated to 1";
  EXPECT_NEAR(voxel(once, 3, 3, 3).x, 20478, 1) << "0.0625 m in front: 0.625 * 32766 = 20478.75";
  EXPECT_EQ(voxel(once, 3, 3, 3).y, 1);
  EXPECT_NEAR(voxel(once, 3, 3, 4).x, -20478, 1) << "0.0625 m behind: -0.625";
  EXPECT_EQ(voxel(once, 3, 3, 4).y, 1);
  EXPECT_EQ(voxel(once, 3, 3, 5).x, 32766) << "0.1875 m behind, beyond -mu: untouched";
  EXPECT_EQ(voxel(once, 3, 3, 5).y, 0);
  // Off the axis the z difference is scaled to the ray: voxel (5, 3, 3) is at camera
  // (0.25, 0, 0.6875), so sdf = 0.0625 * sqrt(1 + (0.25 / 0.6875)^2) / mu = 0.66504.
  expectVoxel(voxel(once, 5, 3, 3), {0.0625 * std::sqrt(1 + std::pow(0.25 / 0.6875, 2)) / 0.1 * 32766, 1});
  EXPECT_NEAR(voxel(once, 5, 3, 3).x, 21790, 1);
  // Voxel (1, 3, 3) projects to column 2, which has no reading; (7, 3, 0) projects outside.
  EXPECT_EQ(voxel(once, 1, 3, 3).y, 0);
  EXPECT_EQ(voxel(once, 1, 3, 3).x, 32766);
  EXPECT_EQ(voxel(once, 7, 3, 0).y, 0);

  // A second frame at 0.7 m: voxel 3 averages 0.625 with 0.125; voxel 4 is now 0.1125 m behind,
  // beyond -mu, and keeps its first value.
  k->integrate(volume, depthImage(0.7f), invTrack, K, mu, 100);
  const std::vector<short2> twice = downloaded(volume);
  expectVoxel(voxel(twice, 3, 3, 3), fuse(voxel(once, 3, 3, 3), 0.125, 100));
  EXPECT_NEAR(voxel(twice, 3, 3, 3).x, 12286, 1) << "(0.62498 + 0.125) / 2 * 32766";
  EXPECT_EQ(voxel(twice, 3, 3, 3).y, 2);
  EXPECT_EQ(voxel(twice, 3, 3, 4).x, voxel(once, 3, 3, 4).x);
  EXPECT_EQ(voxel(twice, 3, 3, 4).y, 1);
  expectVoxel(voxel(twice, 3, 3, 2), fuse(voxel(once, 3, 3, 2), 1.0, 100));

  // A third frame with the weight capped at 2: the average weighs the old value 2:1, and the
  // stored weight stays 2.
  k->integrate(volume, depthImage(0.7f), invTrack, K, mu, 2);
  const std::vector<short2> thrice = downloaded(volume);
  expectVoxel(voxel(thrice, 3, 3, 3), fuse(voxel(twice, 3, 3, 3), 0.125, 2));
  EXPECT_EQ(voxel(thrice, 3, 3, 3).y, 2);
}

TEST_F(KFusionReference, RaycastHitsIntegratedPlane) {
  // A camera turned 0.2 rad about y sees a plane fronto-parallel to it at 0.5 m, through the
  // centre of a 64^3, 1 m volume. The centre pixel (32, 24) looks along the optical axis.
  const VolumeGeometry g{{64, 64, 64}, {1, 1, 1}};
  const Camera camera{{60, 60, 32, 24}, {64, 48}};
  const double angle = 0.2;
  Isometry3d pose = Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle, Vector3d::UnitY()).toRotationMatrix();
  pose.translation() = Vector3d(0.5, 0.5, 0.5) - pose.linear() * Vector3d(0, 0, 0.5);
  const float mu = 0.1f;
  DeviceVolume volume(k->device(), g);
  k->initVolume(volume);
  const DeviceImage<float> depth = uploaded(*k, std::vector<float>(64 * 48, 0.5f), camera.size);
  for (int i = 0; i < 3; ++i)
    k->integrate(volume, depth, toMat4(pose.inverse()), cameraMatrix(camera.k), mu, 100);

  DeviceImage<float3> vertex(k->device(), camera.size), normal(k->device(), camera.size);
  k->raycast(vertex, normal, volume, toMat4(pose) * inverseCameraMatrix(camera.k),
             raycastParamsFor(g, mu, 0.1f, 2.0f));
  const std::vector<float3> v = vertex.download(), n = normal.download();
  const Vector3d expectedNormal = pose.linear() * Vector3d(0, 0, -1);  // toward the camera, in world
  const double halfVoxel = 0.5 / 64;
  // The centre pixel, and every pixel of the central half of the image (away from the frustum's
  // edge, where unobserved voxels border the plane).
  for (unsigned y = 12; y < 36; ++y)
    for (unsigned x = 16; x < 48; ++x) {
      SCOPED_TRACE(fmt::format("pixel ({}, {})", x, y));
      const float3 hit = v[x + 64 * y], nn = n[x + 64 * y];
      ASSERT_NE(nn.x, kInvalidNormal) << "no hit";
      const Vector3d local = pose.inverse() * Vector3d(hit.x, hit.y, hit.z);
      EXPECT_NEAR(local.z(), 0.5, halfVoxel);
      // The ray through the pixel: the hit lies on it.
      EXPECT_NEAR(local.x() / local.z(), (int(x) - 32) / 60.0, 1e-4);
      EXPECT_NEAR(local.y() / local.z(), (int(y) - 24) / 60.0, 1e-4);
      // The TSDF's gradient across the plane, quantised to shorts: within 1e-3 per component.
      EXPECT_NEAR(nn.x, expectedNormal.x(), 1e-3);
      EXPECT_NEAR(nn.y, expectedNormal.y(), 1e-3);
      EXPECT_NEAR(nn.z, expectedNormal.z(), 1e-3);
    }
}

TEST_F(KFusionReference, RaycastFindsAnalyticSphere) {
  // A sphere's truncated distance written through upload, as fusion leaves it (unobserved,
  // tsdf 1, deeper than mu inside). Every ray that meets the sphere well inside its silhouette
  // must hit within half a voxel of the surface with the sphere's normal; rays that pass well
  // outside must hit nothing. Grazing rays test that the march's large steps skip no surface.
  const VolumeGeometry g{{48, 48, 48}, {1, 1, 1}};
  const double voxel = 1.0 / 48, mu = 0.1, radius = 0.25;
  const Vector3d centre(0.5, 0.5, 0.55);
  Scene scene;
  scene.spheres.push_back({centre, radius});
  const DeviceVolume volume = uploadedVolume(*k, analyticTsdf(scene, g, mu), g);
  const Camera camera{{60, 60, 31.5f, 23.5f}, {64, 48}};
  Isometry3d pose = Isometry3d::Identity();
  pose.translation() = Vector3d(0.5, 0.5, -0.3);  // outside the volume: rays enter through z = 0
  DeviceImage<float3> vertex(k->device(), camera.size), normal(k->device(), camera.size);
  k->raycast(vertex, normal, volume, toMat4(pose) * inverseCameraMatrix(camera.k),
             raycastParamsFor(g, float(mu), 0.1f, 3.0f));
  const std::vector<float3> v = vertex.download(), n = normal.download();
  int hits = 0;
  for (unsigned y = 0; y < camera.size.y; ++y)
    for (unsigned x = 0; x < camera.size.x; ++x) {
      SCOPED_TRACE(fmt::format("pixel ({}, {})", x, y));
      const Vector3d direction = Vector3d((x - 31.5) / 60, (y - 23.5) / 60, 1).normalized();
      const Vector3d toCentre = centre - pose.translation();
      const double missDistance = (toCentre - toCentre.dot(direction) * direction).norm();
      const size_t i = x + 64 * y;
      if (missDistance < radius - 2 * voxel) {
        ASSERT_NE(n[i].x, kInvalidNormal) << "no hit";
        ++hits;
        const Vector3d hit(v[i].x, v[i].y, v[i].z);
        // Measured: within 0.02 voxel of the surface, normals within 0.1 degree.
        EXPECT_NEAR((hit - centre).norm(), radius, 0.25 * voxel);
        EXPECT_LT(((hit - pose.translation()).normalized() - direction).norm(), 1e-4) << "off the ray";
        EXPECT_GT(Vector3d(n[i].x, n[i].y, n[i].z).dot((hit - centre).normalized()), 0.999);
      } else if (missDistance > radius + mu + 2 * voxel) {
        EXPECT_EQ(n[i].x, kInvalidNormal) << "a hit where there is no surface";
        EXPECT_EQ(v[i].x, 0.0f);
      }
    }
  EXPECT_GT(hits, 600);  // of about 720
}

TEST_F(KFusionReference, TrackOfIdenticalFramesIsAllInliers) {
  // The input frame as its own reference, from the identity pose: every pixel with depth and a
  // normal matches itself with error 0. Two kinds of pixel with a normal are rejected as
  // outside instead, as in SLAMBench: the last row and column (track rounds the projected
  // coordinate, u + 0.5, but accepts only u + 0.5 <= width - 1), and holes whose four neighbours
  // have depth (vertex2normal does not look at the centre, so the hole gets a normal; its vertex
  // (0, 0, 0) projects to 0 / 0).
  const Camera camera = kinectCamera({80, 60});
  const double size = SyntheticFrame::kVolumeSize;
  std::vector<float> depth = renderDepth(planeSphereScene(size), planeSphereCamera(size), camera);
  for (size_t i = 0; i < depth.size(); i += 37) depth[i] = 0;  // isolated holes
  const DeviceImage<float> d = uploaded(*k, depth, camera.size);
  DeviceImage<float3> vertex(k->device(), camera.size), normal(k->device(), camera.size);
  k->depth2vertex(vertex, d, inverseCameraMatrix(camera.k));
  k->vertex2normal(normal, vertex);
  DeviceImage<TrackData> out(k->device(), camera.size);
  k->track(out, vertex, normal, vertex, normal, identity4(), cameraMatrix(camera.k), 0.1f, 0.8f);
  const std::vector<TrackData> rows = out.download();
  const std::vector<float3> n = normal.download();

  double jtj[21] = {};
  int valid = 0, invalid = 0;
  for (unsigned y = 0; y < camera.size.y; ++y)
    for (unsigned x = 0; x < camera.size.x; ++x) {
      SCOPED_TRACE(fmt::format("pixel ({}, {})", x, y));
      const size_t i = x + size_t(camera.size.x) * y;
      const TrackData& t = rows[i];
      ++invalid;
      if (n[i].x == kInvalidNormal) {
        EXPECT_EQ(t.result, kTrackNoInput);
      } else if (depth[i] == 0 || x == camera.size.x - 1 || y == camera.size.y - 1) {
        EXPECT_EQ(t.result, kTrackOutside);
      } else {
        --invalid;
        ++valid;
        EXPECT_EQ(t.result, kTrackInlier);
        EXPECT_EQ(t.error, 0.0f);
        int entry = 0;
        for (int a = 0; a < 6; ++a)
          for (int b = a; b < 6; ++b) jtj[entry++] += double(t.J[a]) * t.J[b];
      }
    }
  ASSERT_GT(valid, 3000);
  const Reduction r = k->reduce(out, camera.size);
  EXPECT_EQ(r[28], float(valid));
  EXPECT_EQ(r[29], 0.0f);
  EXPECT_EQ(r[30], 0.0f);
  EXPECT_EQ(r[31], float(invalid));
  for (int i = 0; i < 7; ++i) EXPECT_EQ(r[i], 0.0f) << "entry " << i;
  for (int i = 0; i < 21; ++i)
    EXPECT_NEAR(r[7 + i], jtj[i], 1e-5 * std::max(std::abs(jtj[i]), 1.0)) << "entry " << 7 + i;
}

TEST_F(KFusionReference, RenderColours) {
  const std::vector<float> depth = {0.0f, 0.5f, 4.0f, 1.0f, 2.0f, 3.0f, 1.5f, 2.5f};
  DeviceImage<uchar4> out(k->device(), {8, 1});
  k->renderDepth(out, uploaded(*k, depth, {8, 1}), 1.0f, 3.0f);
  const std::vector<uchar4> c = out.download();
  auto rgb = [](uchar4 v) { return std::vector<int>{v.x, v.y, v.z, v.w}; };
  EXPECT_EQ(rgb(c[0]), (std::vector<int>{0, 0, 0, 255})) << "no reading: black";
  EXPECT_EQ(rgb(c[1]), (std::vector<int>{255, 255, 255, 255})) << "nearer than near: white";
  EXPECT_EQ(rgb(c[2]), (std::vector<int>{255, 255, 255, 255})) << "beyond far: white";
  EXPECT_EQ(rgb(c[3]), (std::vector<int>{255, 0, 0, 255})) << "near: red";
  EXPECT_EQ(rgb(c[4]), (std::vector<int>{0, 255, 0, 255})) << "middle: green";
  EXPECT_EQ(rgb(c[5]), (std::vector<int>{0, 0, 255, 255})) << "far: blue";
  EXPECT_EQ(rgb(c[6]), (std::vector<int>{127, 127, 0, 255})) << "a quarter: half red, half green";
  EXPECT_EQ(rgb(c[7]), (std::vector<int>{0, 127, 127, 255}));

  std::vector<TrackData> rows(8);
  const int codes[8] = {1, -1, -2, -3, -4, -5, 0, 7};
  for (int i = 0; i < 8; ++i) rows[i].result = codes[i];
  k->renderTrack(out, uploaded(*k, rows, {8, 1}));
  const std::vector<uchar4> t = out.download();
  EXPECT_EQ(rgb(t[0]), (std::vector<int>{128, 128, 128, 255})) << "inlier: grey";
  EXPECT_EQ(rgb(t[1]), (std::vector<int>{0, 0, 0, 255})) << "no input: black";
  EXPECT_EQ(rgb(t[2]), (std::vector<int>{255, 0, 0, 255})) << "outside: red";
  EXPECT_EQ(rgb(t[3]), (std::vector<int>{0, 255, 0, 255})) << "no reference: green";
  EXPECT_EQ(rgb(t[4]), (std::vector<int>{0, 0, 255, 255})) << "too far: blue";
  EXPECT_EQ(rgb(t[5]), (std::vector<int>{255, 255, 0, 255})) << "bad normal: yellow";
  EXPECT_EQ(rgb(t[6]), (std::vector<int>{255, 255, 255, 255})) << "anything else: white";
  EXPECT_EQ(rgb(t[7]), (std::vector<int>{255, 255, 255, 255}));
}

// ================================================================================================
// The host-side solve.
// ================================================================================================

using Twist = Eigen::Matrix<double, 6, 1>;

class KFusionSolve : public SeededTest {};

Twist randomTwist(Rng& rng, double scale) {
  Twist t;
  for (int i = 0; i < 6; ++i) t(i) = uniform(rng, -scale, scale);
  return t;
}

TEST_F(KFusionSolve, SolveTwistRecoversLinearTwist) {
  // Rows of point-to-plane ICP (J = (n, p x n)) whose errors are exactly J . twist.
  for (int trial = 0; trial < 5; ++trial) {
    const Twist truth = randomTwist(rng_, 0.02);
    std::vector<std::pair<Twist, double>> rows;
    for (int i = 0; i < 500; ++i) {
      const Vector3d n = unitVector(rng_),
                     p(uniform(rng_, -1, 1), uniform(rng_, -1, 1), uniform(rng_, 0.5, 3));
      Twist J;
      J << n, p.cross(n);
      rows.push_back({J, J.dot(truth)});
    }
    const Twist solved = solveTwist(reductionOf(rows));
    // The reduction is float (relative error 6e-8) and J^T J is well conditioned here.
    for (int i = 0; i < 6; ++i)
      EXPECT_NEAR(solved(i), truth(i), 1e-6) << "component " << i << ", trial " << trial;
  }
}

TEST_F(KFusionSolve, SolveTwistRecoversSmallMotionToFirstOrder) {
  // The pipeline's convention: pose <- exp(twist) * pose. Points p move to exp(truth) p; rows
  // are what trackPixel computes: e = n . (ref - p), J = (n, p x n) with the reference normal n.
  const Twist truth = randomTwist(rng_, 0.01);
  const Isometry3d motion = se3Exp(truth);
  std::vector<std::pair<Twist, double>> rows;
  for (int i = 0; i < 500; ++i) {
    const Vector3d p(uniform(rng_, -1, 1), uniform(rng_, -1, 1), uniform(rng_, 0.5, 3));
    const Vector3d n = unitVector(rng_);
    Twist J;
    J << n, p.cross(n);
    rows.push_back({J, n.dot(motion * p - p)});
  }
  const Twist solved = solveTwist(reductionOf(rows));
  // Second-order terms: |w| |twist| |p| ~ 0.017 * 0.025 * 3 ~ 1e-3 at most.
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(solved(i), truth(i), 1e-3) << "component " << i;
  EXPECT_LT((solved - truth).norm(), 0.2 * truth.norm());
}

TEST_F(KFusionSolve, SolveTwistLeavesUnobservableDirectionsAtZero) {
  // A fronto-parallel plane (n = (0, 0, 1) everywhere) constrains only tz, wx and wy:
  // J = (0, 0, 1, y, -x, 0). The SVD drops the null space, so tx, ty and wz come out 0.
  Twist truth;
  truth << 0.01, 0.02, 0.03, 0.004, 0.005, 0.006;
  std::vector<std::pair<Twist, double>> rows;
  for (int i = 0; i < 400; ++i) {
    const Vector3d p(uniform(rng_, -1, 1), uniform(rng_, -1, 1), 2.0), n(0, 0, 1);
    Twist J;
    J << n, p.cross(n);
    rows.push_back({J, J.dot(truth)});
  }
  const Twist solved = solveTwist(reductionOf(rows));
  Twist expected;
  expected << 0, 0, 0.03, 0.004, 0.005, 0;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(solved(i), expected(i), 1e-6) << "component " << i;
}

TEST_F(KFusionSolve, EmptyReductionGivesZeroTwist) {
  const Twist solved = solveTwist(Reduction{});
  EXPECT_TRUE(solved.allFinite());
  EXPECT_EQ(solved.norm(), 0.0);
}

// exp of the 4x4 twist matrix [W v; 0 0] by its power series.
Eigen::Matrix4d seriesExp(const Twist& t) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  A.block<3, 3>(0, 0) << 0, -t(5), t(4), t(5), 0, -t(3), -t(4), t(3), 0;
  A.block<3, 1>(0, 3) = t.head<3>();
  Eigen::Matrix4d sum = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int k = 1; k < 60; ++k) {
    term = term * A / k;
    sum += term;
  }
  return sum;
}

TEST_F(KFusionSolve, Se3ExpOfPureRotationRotatesByNorm) {
  for (int trial = 0; trial < 5; ++trial) {
    const Vector3d w = unitVector(rng_) * uniform(rng_, 0.01, 3.0);
    Twist t;
    t << 0, 0, 0, w;
    const Isometry3d T = se3Exp(t);
    EXPECT_LT(T.translation().norm(), 1e-15);
    const Eigen::AngleAxisd aa(T.linear());
    EXPECT_NEAR(aa.angle(), w.norm(), 1e-12);
    EXPECT_LT((aa.axis() - w.normalized()).norm(), 1e-12);
    EXPECT_LT((T.linear() * w - w).norm(), 1e-12) << "the axis is fixed";
  }
}

TEST_F(KFusionSolve, Se3ExpOfPureTranslationTranslates) {
  Twist t;
  t << 0.3, -0.2, 1.5, 0, 0, 0;
  const Isometry3d T = se3Exp(t);
  EXPECT_TRUE(T.linear().isIdentity(0));
  EXPECT_LT((T.translation() - t.head<3>()).norm(), 1e-15);
}

TEST_F(KFusionSolve, Se3ExpMatchesMatrixExponential) {
  for (double scale : {2.0, 0.5, 1e-3, 1e-9, 1e-13}) {
    SCOPED_TRACE(fmt::format("twist scale {}", scale));
    const Twist t = randomTwist(rng_, scale);
    const Isometry3d T = se3Exp(t);
    EXPECT_LT((T.matrix() - seriesExp(t)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_TRUE((se3Exp(-t) * T).matrix().isIdentity(1e-12)) << "exp(-t) is the inverse";
  }
}

TEST_F(KFusionSolve, ToMat4KeepsRowMajorLayout) {
  const Isometry3d T = se3Exp(randomTwist(rng_, 0.5));
  const Mat4 m = toMat4(T);
  for (int r = 0; r < 4; ++r) {
    const float row[4] = {m.data[r].x, m.data[r].y, m.data[r].z, m.data[r].w};
    for (int c = 0; c < 4; ++c) EXPECT_FLOAT_EQ(row[c], float(T.matrix()(r, c)));
  }
  const float3 p = transformPoint(m, make3(0.3f, -0.4f, 1.2f));
  const Vector3d q = T * Vector3d(0.3, -0.4, 1.2);
  EXPECT_NEAR(p.x, q.x(), 1e-6);
  EXPECT_NEAR(p.y, q.y(), 1e-6);
  EXPECT_NEAR(p.z, q.z(), 1e-6);
}

}  // namespace
}  // namespace slamperf::kfusion
