// The CPU backends' loops against the scalar functions of kfusion/math.h that they reorganise.
//
// cpp is the reference every other backend is compared with, and openmp runs the same loops
// (cpp/kfusion_host.h), so a SIMD or scheduling rewrite there would go unseen by the
// cross-backend tests. KFusionCpuLoops runs each rewritten kernel on both CPU backends and
// compares it, bit for bit, with a plain loop over the per-element function it replaces:
// bilateralPixel (the taps loop), accumulateTrack (reduceRow's lanes), trackPixel, tsdfUpdated
// over every voxel (integrate's frustum-clipped rows), raycastPixel and surfaceNormal (the ray
// lanes), renderVolumePixel.
//
// KFusionCpuDenormals runs every kernel of the serial backend with the x86 MXCSR's sticky
// "denormal operand" and "underflow" flags cleared before and read after: a kernel whose lanes
// touch a denormal, even in a lane whose result is discarded, raises them. Intel CPUs take a
// microcode assist (about 100 cycles) per such operation, AMD's do not, so this is what keeps a
// kernel that is fast on one vendor from being slow on the other.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <string>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <xmmintrin.h>
#define SLAMPERF_HAVE_MXCSR 1
#endif

#include "kfusion/math.h"
#include "kfusion_fixture.h"

namespace slamperf::kfusion {
namespace {

// ================================================================================================
// The rewritten loops against plain loops over math.h, on cpp and openmp.
// ================================================================================================

std::vector<std::string> cpuBackends() { return {"cpp", "openmp"}; }

class KFusionCpuLoops : public Seeded<BackendTest> {
 protected:
  std::string kernelSet() const override { return "kfusion"; }
  void SetUp() override {
    BackendTest::SetUp();
    if (IsSkipped()) return;
    kernels_ = makeKernels(GetParam());
  }

  // The scalar reference `pixel(x, y)` over a w x h image.
  template <class T, class Pixel>
  static std::vector<T> perPixel(uint2 size, Pixel&& pixel) {
    std::vector<T> out(size_t(size.x) * size.y);
    for (unsigned y = 0; y < size.y; ++y)
      for (unsigned x = 0; x < size.x; ++x) out[x + size.x * y] = pixel(x, y);
    return out;
  }

  template <class T>
  ::testing::AssertionResult sameAsScalar(const std::vector<T>& scalar, const DeviceImage<T>& actual) {
    return sameBits(scalar, actual.download(), actual.size().x, GetParam(), false, 0, "scalar");
  }

  std::unique_ptr<Kernels> kernels_;
};

TEST_P(KFusionCpuLoops, BilateralFilterIsBilateralPixel) {
  auto compare = [&](const std::vector<float>& depth, uint2 size, int radius, float sigmaPixels, float sigmaRange) {
    SCOPED_TRACE(fmt::format("{}x{}, radius {}, sigma {} px, {} m", size.x, size.y, radius, sigmaPixels, sigmaRange));
    const std::vector<float> gaussian = gaussianTaps(radius, sigmaPixels);
    const ImageView<const float> in{depth.data(), size};
    const auto scalar = perPixel<float>(
        size, [&](unsigned x, unsigned y) { return bilateralPixel(in, int(x), int(y), gaussian.data(), sigmaRange, radius); });
    DeviceImage<float> out = poisoned<float>(*kernels_, size, kBackendPoison);
    kernels_->bilateralFilter(out, uploaded(*kernels_, depth, size), gaussian, sigmaRange, radius);
    EXPECT_TRUE(sameAsScalar(scalar, out));
  };
  const SyntheticFrame& f = syntheticFrame();
  compare(f.depth, f.camera.size, 2, 4.0f, 0.1f);
  // Rows narrower than the taps (no interior), and as wide as two radii.
  for (const uint2 size : {uint2{3, 5}, uint2{8, 6}, uint2{97, 41}})
    compare(randomDepth(rng_, size), size, 4, float(uniform(rng_, 0.5, 6)), float(uniform(rng_, 0.02, 0.3)));
  const Camera camera = randomCamera(rng_, {160, 120});
  compare(randomSceneDepth(rng_, camera), camera.size, uniformInt(rng_, 0, 5), float(uniform(rng_, 0.3, 6)),
          float(uniform(rng_, 0.01, 0.3)));
}

// reduceRow's promise: the bits of accumulateTrack<float> over 64-pixel chunks, the chunks added
// in double per row, the rows in row order.
Reduction chunkedAccumulateTrack(const std::vector<TrackData>& rows, uint2 size) {
  constexpr unsigned kChunk = 64;
  std::array<double, kReductionSize> total{};
  for (unsigned y = 0; y < size.y; ++y) {
    std::array<double, kReductionSize> row{};
    for (unsigned x0 = 0; x0 < size.x; x0 += kChunk) {
      float chunk[kReductionSize] = {};
      for (unsigned x = x0; x < std::min(size.x, x0 + kChunk); ++x) accumulateTrack(chunk, rows[x + size.x * y]);
      for (int i = 0; i < kReductionSize; ++i) row[i] += double(chunk[i]);
    }
    for (int i = 0; i < kReductionSize; ++i) total[i] += row[i];
  }
  Reduction r;
  for (int i = 0; i < kReductionSize; ++i) r[i] = float(total[i]);
  return r;
}

TEST_P(KFusionCpuLoops, ReduceIsChunkedAccumulateTrack) {
  auto compare = [&](const std::vector<TrackData>& rows, uint2 size) {
    SCOPED_TRACE(fmt::format("{}x{}", size.x, size.y));
    const Reduction scalar = chunkedAccumulateTrack(rows, size);
    const Reduction actual = kernels_->reduce(uploaded(*kernels_, rows, size), size);
    EXPECT_TRUE(sameBits(scalar, actual, 0, GetParam(), false, 0, "scalar"));
  };
  compare(syntheticFrame().track, syntheticFrame().camera.size);
  compare(randomTrackData(rng_, {160, 120}, 0.6, true), {160, 120});
  compare(randomTrackData(rng_, {37, 23}, 0.9), {37, 23});  // rows that are no multiple of a chunk
}

TEST_P(KFusionCpuLoops, TrackIsTrackPixel) {
  const SyntheticFrame& f = syntheticFrame();
  const uint2 size = f.camera.size;
  const ImageView<const float3> iv{f.nextVertex.data(), size}, in{f.nextNormal.data(), size},
      rv{f.refVertex.data(), size}, rn{f.refNormal.data(), size};
  const Mat4 Ttrack = toMat4(f.pose * smallMotion(rng_, 0.01, 0.01)), view = f.projectReference();
  const auto scalar = perPixel<TrackData>(
      size, [&](unsigned x, unsigned y) { return trackPixel(iv, in, rv, rn, x, y, Ttrack, view, 0.1f, 0.8f); });
  DeviceImage<TrackData> out = poisoned<TrackData>(*kernels_, size, kBackendPoison);
  kernels_->track(out, uploaded(*kernels_, f.nextVertex, size), uploaded(*kernels_, f.nextNormal, size),
                  uploaded(*kernels_, f.refVertex, size), uploaded(*kernels_, f.refNormal, size), Ttrack, view, 0.1f,
                  0.8f);
  EXPECT_TRUE(sameAsScalar(scalar, out));
}

// Every voxel through tsdfUpdated, with no clipping of rows: integrate's rowInFrustum and its
// deepest-sample bound must skip only voxels that tsdfUpdated leaves as they are.
TEST_P(KFusionCpuLoops, IntegrateIsTsdfUpdatedOfEveryVoxel) {
  const RandomVolume v = randomVolume(rng_);
  const Camera camera = randomCamera(rng_, {160, 120});
  std::vector<float> depth = randomSceneDepth(rng_, camera);
  const Mat4 invTrack = toMat4(v.pose.inverse());
  const Mat4 K = cameraMatrix(camera.k);
  const float maxWeight = 100;

  std::vector<short2> scalar = v.voxels;
  const VolumeView view{scalar.data(), v.geometry.resolution, v.geometry.dimension};
  const ImageView<const float> d{depth.data(), camera.size};
  for (unsigned z = 0; z < view.size.z; ++z)
    for (unsigned y = 0; y < view.size.y; ++y) {
      const VoxelRow row = voxelRow(view, invTrack, y, z);
      for (unsigned x = 0; x < view.size.x; ++x)
        view.at(x, y, z) = tsdfUpdated(view.at(x, y, z), row.base + row.xStep * float(x), d, K, v.mu, maxWeight);
    }

  DeviceVolume volume = uploadedVolume(*kernels_, v.voxels, v.geometry);
  kernels_->integrate(volume, uploaded(*kernels_, depth, camera.size), invTrack, K, v.mu, maxWeight);
  EXPECT_TRUE(sameBits(scalar, downloaded(volume), view.size.x, GetParam(), false, view.size.y, "scalar"));
  const auto updated = std::count_if(scalar.begin(), scalar.end(), [](short2 voxel) { return voxel.y > 0; });
  EXPECT_GT(updated, long(scalar.size() / 20)) << "the integration should reach much of the volume";
}

// The ray lanes against raycastPixel and surfaceNormal, and renderVolume against
// renderVolumePixel, on the synthetic frame's volume and on a random analytic one.
TEST_P(KFusionCpuLoops, RaycastAndRenderVolumeAreRaycastPixel) {
  auto compare = [&](const std::vector<short2>& voxels, const VolumeGeometry& g, uint2 size, const Mat4& view,
                     const RaycastParams& p) {
    std::vector<short2> copy = voxels;
    const VolumeView v{copy.data(), g.resolution, g.dimension};
    const auto scalarHit = perPixel<float4>(size, [&](unsigned x, unsigned y) { return raycastPixel(v, x, y, view, p); });
    std::vector<float3> scalarVertex(scalarHit.size()), scalarNormal(scalarHit.size());
    for (size_t i = 0; i < scalarHit.size(); ++i) {
      const bool hit = scalarHit[i].w > 0;
      scalarVertex[i] = hit ? xyz(scalarHit[i]) : make3(0.0f);
      scalarNormal[i] = hit ? surfaceNormal(v, xyz(scalarHit[i])) : make3(kInvalidNormal, 0, 0);
    }
    const float3 light = make3(1, 1, -1), ambient = make3(0.1f);
    const auto scalarRender = perPixel<uchar4>(
        size, [&](unsigned x, unsigned y) { return renderVolumePixel(v, x, y, view, p, light, ambient); });

    const DeviceVolume volume = uploadedVolume(*kernels_, voxels, g);
    DeviceImage<float3> vertex = poisoned<float3>(*kernels_, size, kBackendPoison);
    DeviceImage<float3> normal = poisoned<float3>(*kernels_, size, kBackendPoison);
    DeviceImage<uchar4> render = poisoned<uchar4>(*kernels_, size, kBackendPoison);
    kernels_->raycast(vertex, normal, volume, view, p);
    kernels_->renderVolume(render, volume, view, p, light, ambient);
    EXPECT_TRUE(sameAsScalar(scalarVertex, vertex)) << "vertices";
    EXPECT_TRUE(sameAsScalar(scalarNormal, normal)) << "normals";
    EXPECT_TRUE(sameAsScalar(scalarRender, render)) << "renderVolume";
    const auto hits = std::count_if(scalarHit.begin(), scalarHit.end(), [](float4 h) { return h.w > 0; });
    // Enough hits that the comparison covers the march's every phase (a random volume's
    // surfaces cover from about 15% of the image up).
    EXPECT_GT(hits, long(scalarHit.size() / 10)) << "many rays should hit a surface";
  };
  {
    SCOPED_TRACE("synthetic frame");
    const SyntheticFrame& f = syntheticFrame();
    compare(f.volume, f.geometry, f.camera.size, f.view(), f.raycastParams());
  }
  {
    SCOPED_TRACE("random analytic volume");
    const RandomVolume v = randomVolume(rng_);
    // Widths that are no multiple of the ray lanes, so that a row ends in a part-filled block.
    const Camera camera = randomCamera(rng_, {uint32_t(uniformInt(rng_, 33, 150)), 61});
    compare(v.voxels, v.geometry, camera.size, toMat4(v.pose) * inverseCameraMatrix(camera.k),
            raycastParamsFor(v.geometry, v.mu, float(uniform(rng_, 0.1, 0.4)), 4.0f));
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, KFusionCpuLoops, ::testing::ValuesIn(cpuBackends()), backendName);

// ================================================================================================
// No denormal operand or result in any lane of the serial backend's kernels.
// ================================================================================================

#ifdef SLAMPERF_HAVE_MXCSR
constexpr unsigned kMxcsrDenormalOperand = 1u << 1, kMxcsrUnderflow = 1u << 4, kMxcsrFlags = 0x3f;

// Runs `kernel` with the MXCSR's sticky exception flags cleared; says which of the two it raised.
template <class Kernel>
::testing::AssertionResult noDenormals(const char* name, Kernel&& kernel) {
  const unsigned saved = _mm_getcsr();
  _mm_setcsr(saved & ~kMxcsrFlags);
  kernel();
  const unsigned raised = _mm_getcsr() & (kMxcsrDenormalOperand | kMxcsrUnderflow);
  _mm_setcsr(saved);
  if (raised == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << name << " raised"
                                       << (raised & kMxcsrDenormalOperand ? " denormal-operand" : "")
                                       << (raised & kMxcsrUnderflow ? " underflow" : "");
}

class KFusionCpuDenormals : public SeededTest {
 protected:
  std::unique_ptr<Kernels> k_ = makeKernels("cpp");
};

TEST_F(KFusionCpuDenormals, NoKernelTouchesADenormalOnTheSyntheticFrame) {
  const SyntheticFrame& f = syntheticFrame();
  Kernels& k = *k_;
  const uint2 size = f.camera.size;
  DeviceImage<uint16_t> raw(k.device(), size);
  DeviceImage<float> depth(k.device(), size), filtered(k.device(), size), half(k.device(), f.halfSize());
  DeviceImage<float3> vertex(k.device(), size), normal(k.device(), size);
  DeviceImage<TrackData> track(k.device(), size);
  DeviceImage<uchar4> render(k.device(), size);
  DeviceVolume volume(k.device(), f.geometry);
  const DeviceImage<float3> nextVertex = uploaded(k, f.nextVertex, size), nextNormal = uploaded(k, f.nextNormal, size);
  const DeviceImage<float3> refVertex = uploaded(k, f.refVertex, size), refNormal = uploaded(k, f.refNormal, size);
  const std::vector<float> gaussian = gaussianTaps(2, 4.0f);
  k.acquire(raw, f.depthMm.data());

  EXPECT_TRUE(noDenormals("mm2meters", [&] { k.mm2meters(depth, raw, 1); }));
  EXPECT_TRUE(noDenormals("bilateralFilter", [&] { k.bilateralFilter(filtered, depth, gaussian, 0.1f, 2); }));
  EXPECT_TRUE(noDenormals("halfSample", [&] { k.halfSample(half, filtered, 0.3f, 1); }));
  EXPECT_TRUE(noDenormals("depth2vertex", [&] { k.depth2vertex(vertex, filtered, inverseCameraMatrix(f.camera.k)); }));
  EXPECT_TRUE(noDenormals("vertex2normal", [&] { k.vertex2normal(normal, vertex); }));
  EXPECT_TRUE(noDenormals("track", [&] {
    k.track(track, nextVertex, nextNormal, refVertex, refNormal, toMat4(f.pose), f.projectReference(), 0.1f, 0.8f);
  }));
  EXPECT_TRUE(noDenormals("reduce", [&] { k.reduce(track, size); }));
  EXPECT_TRUE(noDenormals("initVolume", [&] { k.initVolume(volume); }));
  EXPECT_TRUE(noDenormals("integrate", [&] {
    k.integrate(volume, filtered, toMat4(f.pose.inverse()), f.K(), f.kMu, 100);
    k.integrate(volume, filtered, toMat4(f.pose.inverse()), f.K(), f.kMu, 100);
  }));
  EXPECT_TRUE(noDenormals("raycast", [&] { k.raycast(vertex, normal, volume, f.view(), f.raycastParams()); }));
  EXPECT_TRUE(noDenormals("renderDepth", [&] { k.renderDepth(render, filtered, 0.4f, 4.0f); }));
  EXPECT_TRUE(noDenormals("renderTrack", [&] { k.renderTrack(render, track); }));
  EXPECT_TRUE(noDenormals("renderVolume", [&] {
    k.renderVolume(render, volume, f.view(), f.raycastParams(), make3(1, 1, -1), make3(0.1f));
  }));
}

// Random inputs reach the corners realistic ones may not: wide bilateral taps with small sigmas
// (spatial weights down to 2^-60), far depth beside dropouts, rejection codes of every kind,
// rays that start in, end in or miss the volume.
void expectNoDenormalsOnRandomInputs(Kernels& k, Rng& rng) {
  const Camera camera = randomCamera(rng, {uint32_t(uniformInt(rng, 40, 160)), 90});
  const uint2 size = camera.size;
  const DeviceImage<float> depth = uploaded(k, randomSceneDepth(rng, camera, 0.2), size);
  DeviceImage<float> filtered(k.device(), size);
  for (int radius : {1, 4, 8})
    for (float sigmaPixels : {0.3f, 1.0f, 6.0f}) {
      const std::vector<float> gaussian = gaussianTaps(radius, sigmaPixels);
      for (float sigmaRange : {0.01f, 0.1f, 1.0f})
        EXPECT_TRUE(noDenormals("bilateralFilter",
                                [&] { k.bilateralFilter(filtered, depth, gaussian, sigmaRange, radius); }))
            << fmt::format("radius {}, sigma {} px, {} m", radius, sigmaPixels, sigmaRange);
    }

  const DeviceImage<TrackData> track = uploaded(k, randomTrackData(rng, size, 0.5, true), size);
  EXPECT_TRUE(noDenormals("reduce", [&] { k.reduce(track, size); }));

  const RandomVolume v = randomVolume(rng);
  DeviceVolume volume = uploadedVolume(k, v.voxels, v.geometry);
  DeviceImage<float3> vertex(k.device(), size), normal(k.device(), size);
  DeviceImage<uchar4> render(k.device(), size);
  const Mat4 view = toMat4(v.pose) * inverseCameraMatrix(camera.k);
  const RaycastParams p = raycastParamsFor(v.geometry, v.mu, 0.1f, 4.0f);
  EXPECT_TRUE(noDenormals("integrate", [&] {
    k.integrate(volume, depth, toMat4(v.pose.inverse()), cameraMatrix(camera.k), v.mu, 100);
  }));
  EXPECT_TRUE(noDenormals("raycast", [&] { k.raycast(vertex, normal, volume, view, p); }));
  EXPECT_TRUE(noDenormals("renderVolume", [&] { k.renderVolume(render, volume, view, p, make3(0, 0, -1), make3(0.1f)); }));
}

TEST_F(KFusionCpuDenormals, NoKernelTouchesADenormalOnRandomInputs) { expectNoDenormalsOnRandomInputs(*k_, rng_); }

// The inputs of a seed that once failed, replayed every run: a 40-pixel-wide image whose blocks of
// rays end in lanes past the row's end while others still march. With AVX-512, the coarse march
// loaded a ray's state only where t < tFar (merge-masking), and its other lanes computed the
// sample point from leftover integer bits (math.h, RayMarch).
TEST_F(KFusionCpuDenormals, NoKernelTouchesADenormalOnARecordedFailure) {
  Rng rng(15626488509427114484ull);
  expectNoDenormalsOnRandomInputs(*k_, rng);
}
#else
TEST(KFusionCpuDenormals, NeedsX86) { GTEST_SKIP() << "the denormal checks read the x86 MXCSR"; }
#endif

}  // namespace
}  // namespace slamperf::kfusion
