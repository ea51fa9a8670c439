// The CUDA backend's own behaviour: its status and device selection, buffers, argument checks, the
// device reduction on large images, the FMA-contracted kernel variant, event and sync timing, the
// device ICP (solve on the GPU, CUDA graphs) against the pipeline's host loop, and KinectFusion end
// to end against the cpp backend. (Kernel-by-kernel equality with cpp is test_kfusion_kernels.cpp's
// KFusionBackendTest, which runs on every available backend.) Without a CUDA device every test
// that needs one skips, saying why ("no CUDA device: ...").
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cuda/icp.h"
#include "cuda/kfusion.h"
#include "datasets/dataset.h"
#include "kfusion/kernels.h"
#include "kfusion/math.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "kfusion_expect.h"
#include "kfusion_reference_solve.h"
#include "kfusion_sequence.h"
#include "metrics.h"
#include "device_skips.h"
#include "registry.h"
#include "testing/device_buffers.h"
#include "testing/kfusion_inputs.h"

namespace slamperf {
namespace {

using namespace slamperf::kfusiontest;  // NOLINT: the generators are this file's vocabulary
using kfusiontest::Overrides;
using kfusiontest::runSequence;
using kfusiontest::SequenceResult;
using kfusion::Kernels;
using kfusion::Reduction;
using kfusion::TrackData;

std::unique_ptr<Kernels> cudaKernels(bool fused = false, cuda::IcpMode icp = cuda::Options{}.icp) {
  return cuda::makeKFusionKernels({"", fused, icp});
}

double largestDifference(const std::array<double, 16>& a, const Eigen::Isometry3d& b) {
  double d = 0;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(a[4 * r + c] - b.matrix()(r, c)));
  return d;
}

// ---- devices ---------------------------------------------------------------------------------------

TEST(CudaDevices, StatusNamesTheDeviceOrSaysWhyThereIsNone) {
  const BackendStatus s = cuda::status();
  EXPECT_EQ(s.name, "cuda");
  std::printf("[ STATUS   ] cuda: %s: %s\n", s.available ? "available" : "unavailable", s.detail.c_str());
  if (s.available) {
    EXPECT_NE(s.detail.find("SMs"), std::string::npos) << s.detail;
    EXPECT_NE(s.detail.find("compute capability"), std::string::npos) << s.detail;
  } else {
    EXPECT_TRUE(s.detail.rfind("no CUDA device", 0) == 0 || s.detail.find("not usable") != std::string::npos)
        << s.detail;
  }
  // `slamperf list` shows the same.
  bool listed = false;
  for (const BackendStatus& b : listBackends())
    if (b.name == "cuda") {
      listed = true;
      EXPECT_EQ(b.available, s.available);
      EXPECT_EQ(b.detail, s.detail);
    }
  EXPECT_TRUE(listed);
}

TEST(CudaDevices, WithoutADeviceAskingForTheBackendSaysWhy) {
  const BackendStatus s = cuda::status();
  if (s.available) GTEST_SKIP() << "there is a CUDA device: " << s.detail;
  try {
    makeKernels<kfusion::Kernels>("kfusion", "cuda", defaultParams());
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no CUDA device"), std::string::npos) << e.what();
  }
}

TEST(CudaDevices, SelectsByIndexAndByNameSubstring) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto first = cudaKernels();
  const DeviceInfo info = first->device().info();
  EXPECT_EQ(info.backend, "cuda");
  std::printf("[ DEVICE   ] %s: %s\n", info.name.c_str(), info.description.c_str());
  EXPECT_EQ(cuda::makeKFusionKernels({"0", false})->device().info().name, info.name);
  // Any part of the name, in any case.
  std::string part = info.name.substr(info.name.size() / 3, std::max<size_t>(info.name.size() / 3, 1));
  for (char& c : part) c = char(std::tolower(static_cast<unsigned char>(c)));
  EXPECT_EQ(cuda::makeKFusionKernels({part, false})->device().info().name, info.name) << part;
  // The registry passes the `device` parameter through.
  ParamSet params = defaultParams();
  params.set("device", "0");
  EXPECT_EQ(makeKernels<kfusion::Kernels>("kfusion", "cuda", params)->device().info().name, info.name);
}

TEST(CudaDevices, NoMatchIsAnErrorListingTheDevicesFound) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const std::string name = cudaKernels()->device().info().name;
  for (const std::string& selector : {std::string("no-such-device-42"), std::string("97")}) {
    SCOPED_TRACE(selector);
    try {
      cuda::makeKFusionKernels({selector, false});
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("'device'"), std::string::npos) << message;
      EXPECT_NE(message.find(selector), std::string::npos) << message;
      EXPECT_NE(message.find("found:"), std::string::npos) << message;
      EXPECT_NE(message.find(name), std::string::npos) << message;
    }
  }
}

// ---- buffers and arguments ---------------------------------------------------------------------------

TEST(CudaBuffers, RoundTripKeepsEveryByte) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  Rng rng(testSeed());
  for (size_t bytes : {size_t(0), size_t(1), size_t(4096), size_t(1000003)}) {
    SCOPED_TRACE(bytes);
    std::vector<unsigned char> data(bytes), back(bytes, 0);
    for (auto& b : data) b = static_cast<unsigned char>(uniformInt(rng, 0, 255));
    const std::unique_ptr<Buffer> buffer = k->device().allocate(bytes);
    EXPECT_EQ(buffer->bytes(), bytes);
    buffer->write(data.data());
    buffer->read(back.data());
    EXPECT_TRUE(data == back);
  }
}

TEST(CudaBuffers, ImagesOfAnotherBackendAreRefused) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const auto cpp = makeKernels<kfusion::Kernels>("kfusion", "cpp", defaultParams());
  const DeviceImage<float> hostImage(cpp->device(), {8, 8});
  DeviceImage<float3> out(k->device(), {8, 8});
  try {
    k->depth2vertex(out, hostImage, identity4());
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another backend"), std::string::npos) << e.what();
  }
}

TEST(CudaKernels, ArgumentsThatWouldReachOutsideAnImageAreErrors) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  DeviceImage<float> depth(k->device(), {16, 16}), small(k->device(), {8, 8}), large(k->device(), {32, 32});
  DeviceImage<uint16_t> raw(k->device(), {16, 16});
  auto expectError = [](const char* what, const std::function<void()>& call) {
    SCOPED_TRACE(what);
    try {
      call();
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expectError("bilateralFilter",
              [&] { k->bilateralFilter(depth, depth, kfusion::gaussianTaps(9, 4), 0.1f, 9); });
  expectError("bilateralFilter",
              [&] { k->bilateralFilter(depth, depth, kfusion::gaussianTaps(1, 4), 0.1f, 2); });
  expectError("mm2meters", [&] { k->mm2meters(large, raw, 1); });
  expectError("halfSample", [&] { k->halfSample(depth, small, 0.3f, 1); });
  DeviceImage<TrackData> rows(k->device(), {8, 8});
  expectError("reduce", [&] { k->reduce(rows, {16, 8}); });
  // What fits runs.
  k->mm2meters(small, raw, 2);
  k->halfSample(small, depth, 0.3f, 1);
  EXPECT_EQ(k->reduce(rows, {0, 0})[28], 0.0f);
}

// acquire uploads in cuda::Options::uploadChunks pieces: any count gives the frame byte for byte,
// also when the pieces do not divide the image; fewer than one is an error naming acquire.
TEST(CudaKernels, AcquireGivesTheFrameInAnyNumberOfChunks) {
  SKIP_WITHOUT_CUDA_DEVICE();
  Rng rng(testSeed());
  const uint2 size{641, 479};
  for (int chunks : {1, 2, 3, 4, 7}) {
    SCOPED_TRACE(fmt::format("{} chunks", chunks));
    cuda::Options options;
    options.uploadChunks = chunks;
    const auto k = cuda::makeKFusionKernels(options);
    DeviceImage<uint16_t> raw(k->device(), size);
    for (int frame = 0; frame < 3; ++frame) {  // the staging buffer is reused
      std::vector<uint16_t> depth(size_t(size.x) * size.y);
      for (uint16_t& d : depth) d = uint16_t(uniformInt(rng, 0, 65535));
      k->acquire(raw, depth.data());
      EXPECT_EQ(raw.download(), depth);
    }
  }
  cuda::Options none;
  none.uploadChunks = 0;
  try {
    cuda::makeKFusionKernels(none);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("acquire"), std::string::npos) << e.what();
  }
}

// ---- the reduction -----------------------------------------------------------------------------------

TEST(CudaKernels, ReductionIsTheSameEveryRunAndMatchesCppOnLargeImages) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const auto cpp = makeKernels<kfusion::Kernels>("kfusion", "cpp", defaultParams());
  const uint64_t seed = testSeed();
  Rng rng(seed);
  // 1.1 M rows: more than the 1024 blocks of 256 threads reach at 4 rows each, so threads loop.
  for (const uint2 size : {uint2{1000, 1100}, uint2{640, 480}, uint2{1, 1}, uint2{33, 7}}) {
    SCOPED_TRACE(fmt::format("{}x{}, seed {}", size.x, size.y, seed));
    const std::vector<TrackData> rows = randomTrackData(rng, size, 0.7);
    const DeviceImage<TrackData> image = uploaded(*k, rows, size);
    const Reduction a = k->reduce(image, size), b = k->reduce(image, size);
    EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof a), 0) << "the same bits on every run";
    // Tolerances grow with the terms' magnitudes: cpp sums 64-row chunks in float, and over 1.1 M
    // rows that rounding alone exceeds 1e-5 of a sum that cancels out.
    const DeviceImage<TrackData> cppRows = uploaded(*cpp, rows, size);
    const DeviceImage<TrackData> cppMagnitudes = uploaded(*cpp, absoluteRows(rows), size);
    EXPECT_TRUE(sameReduction(cpp->reduce(cppRows, size), a, "cuda", cpp->reduce(cppMagnitudes, size)));
    // A part of the image: the rows inside (x < 5, y < 3) only.
    if (size.x > 5 && size.y > 3) {
      EXPECT_TRUE(sameReduction(cpp->reduce(cppRows, {5, 3}), k->reduce(image, {5, 3}), "cuda (5x3 part)",
                                cpp->reduce(cppMagnitudes, {5, 3})));
    }
  }
}

// ---- the FMA-contracted variant ---------------------------------------------------------------------

// nvcc's default contraction changes the last bits only: the variant the benchmarks also time must
// compute the same function.
TEST(CudaKernels, FusedVariantStaysCloseToTheExactOne) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto exact = cudaKernels(false), fused = cudaKernels(true);
  EXPECT_NE(exact->device().info().description, fused->device().info().description);
  Rng rng(testSeed());
  const Camera camera = kinectCamera({160, 120});
  const std::vector<float> depth = randomSceneDepth(rng, camera);
  Kernels* both[2] = {exact.get(), fused.get()};
  std::vector<float3> vertices[2], rayVertices[2];
  std::vector<short2> volumes[2];
  const kfusion::VolumeGeometry g{{128, 128, 128}, {4, 4, 4}};
  const Eigen::Isometry3d pose = planeSphereCamera(4);
  for (int i = 0; i < 2; ++i) {
    Kernels& k = *both[i];
    const DeviceImage<float> d = uploaded(k, depth, camera.size);
    DeviceImage<float3> v(k.device(), camera.size), n(k.device(), camera.size);
    k.depth2vertex(v, d, inverseCameraMatrix(camera.k));
    vertices[i] = v.download();
    kfusion::DeviceVolume volume(k.device(), g);
    k.initVolume(volume);
    k.integrate(volume, d, kfusion::toMat4(pose.inverse()), cameraMatrix(camera.k), 0.1f, 100);
    volumes[i].resize(kfusion::DeviceVolume::voxels(g));
    volume.buffer().read(volumes[i].data());
    k.raycast(v, n, volume, kfusion::toMat4(pose) * inverseCameraMatrix(camera.k),
              {0.4f, 4.0f, 4.0f / 128, 0.075f, 0.1f});
    rayVertices[i] = v.download();
  }
  for (size_t p = 0; p < vertices[0].size(); ++p) {
    const float3 a = vertices[0][p], b = vertices[1][p];
    ASSERT_NEAR(a.z, b.z, 1e-6f * std::abs(a.z) + 1e-7f) << "pixel " << p;
    ASSERT_NEAR(a.x, b.x, 1e-5f * std::abs(a.z) + 1e-7f) << "pixel " << p;
  }
  size_t voxelsApart = 0;
  for (size_t i = 0; i < volumes[0].size(); ++i)
    if (std::abs(volumes[0][i].x - volumes[1][i].x) > 2 || volumes[0][i].y != volumes[1][i].y) ++voxelsApart;
  EXPECT_LE(voxelsApart, volumes[0].size() / 1000) << "voxels whose tsdf differs by more than 2 / 32766";
  size_t raysApart = 0;
  for (size_t p = 0; p < rayVertices[0].size(); ++p) {
    const float3 a = rayVertices[0][p], b = rayVertices[1][p];
    if (std::abs(a.x - b.x) + std::abs(a.y - b.y) + std::abs(a.z - b.z) > 1e-3f) ++raysApart;
  }
  EXPECT_LE(raysApart, rayVertices[0].size() / 100) << "rays whose hits are more than 1 mm apart";
}

// ---- integrate's two formulations (cuda.integrate) --------------------------------------------------

// The registry declares the cuda parameters without CUDA's headers, so it restates the modes'
// names: they must be the enums' names, in order, with cuda::Options' defaults as the defaults.
template <size_t N>
void expectModeChoices(const ParamSet& params, const char* key, const char* const (&names)[N], int byDefault) {
  SCOPED_TRACE(key);
  const auto spec = std::find_if(params.specs().begin(), params.specs().end(),
                                 [&](const ParamSpec& s) { return s.name == key; });
  ASSERT_NE(spec, params.specs().end());
  EXPECT_EQ(spec->choices, std::vector<std::string>(std::begin(names), std::end(names)));
  EXPECT_EQ(params.choice(key), names[byDefault]);
}

TEST(CudaModes, TheParametersOfferTheEnumsModesWithTheOptionsDefaults) {
  const ParamSet params = defaultParams();
  expectModeChoices(params, "cuda.icp", cuda::kIcpModeNames, int(cuda::Options{}.icp));
  expectModeChoices(params, "cuda.integrate", cuda::kIntegrateModeNames, int(cuda::Options{}.integrate));
  EXPECT_EQ(params.choice("cuda.icp"), "persistent");
  EXPECT_EQ(params.choice("cuda.integrate"), "culled");
}

// Voxels of `a` and `b` that differ; the first one's index in `first`.
size_t voxelsApart(const std::vector<short2>& a, const std::vector<short2>& b, size_t& first) {
  size_t n = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].x != b[i].x || a[i].y != b[i].y) first = n++ == 0 ? i : first;
  return n;
}

// The sweep visits every voxel, the culled kernel only those that can change: after each
// integration in turn, from the same `start`, both volumes must be cpp's bit for bit (the exact
// kernels). depths[i] is seen from poses[i] (camera to world).
void expectSweepMatchesCppAndCulled(const kfusion::VolumeGeometry& g, const std::vector<short2>& start,
                                    const Camera& camera, const std::vector<std::vector<float>>& depths,
                                    const std::vector<Eigen::Isometry3d>& poses, float mu, float maxWeight) {
  const auto cpp = makeKernels<kfusion::Kernels>("kfusion", "cpp", defaultParams()), culled = cudaKernels(),
             sweep = cuda::makeKFusionKernels({"", false, cuda::Options{}.icp, cuda::IntegrateMode::sweep});
  Kernels* kernels[3] = {cpp.get(), culled.get(), sweep.get()};
  const char* names[3] = {"cpp", "cuda culled", "cuda sweep"};
  kfusion::DeviceVolume volumes[3];
  for (int b = 0; b < 3; ++b) {
    volumes[b] = kfusion::DeviceVolume(kernels[b]->device(), g);
    volumes[b].buffer().write(start.data());
  }
  std::vector<short2> previous = start;
  for (size_t i = 0; i < depths.size(); ++i) {
    SCOPED_TRACE(fmt::format("integration {} of {}", i + 1, depths.size()));
    std::vector<short2> after[3];
    for (int b = 0; b < 3; ++b) {
      kernels[b]->integrate(volumes[b], uploaded(*kernels[b], depths[i], camera.size),
                            kfusion::toMat4(poses[i].inverse()), cameraMatrix(camera.k), mu, maxWeight);
      after[b].resize(start.size());
      volumes[b].buffer().read(after[b].data());
    }
    for (int b = 1; b < 3; ++b) {
      size_t first = 0;
      const size_t apart = voxelsApart(after[0], after[b], first);
      const short2 got = after[b][first], expected = after[0][first];
      EXPECT_EQ(apart, 0u) << names[b] << " vs cpp: the first of them, voxel " << first << ": (" << got.x << ", "
                           << got.y << ") for (" << expected.x << ", " << expected.y << ")";
    }
    size_t first = 0;
    EXPECT_GT(voxelsApart(previous, after[0], first), start.size() / 50) << "much of the volume should change";
    previous = std::move(after[0]);
  }
}

// A random scene, its analytic TSDF to start from, three views of it and one unstructured depth
// image (every voxel in the frustum may change). Sizes no multiple of a warp (x) or of a row group
// (y * z), so the sweep's partial warps and groups show.
TEST(CudaIntegrateMode, SweepGivesCppsVolumeOnRandomInputs) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const uint64_t seed = testSeed();
  Rng rng(seed);
  SCOPED_TRACE(fmt::format("seed {}", seed));
  const kfusion::VolumeGeometry g{{45, 33, 27}, {1.35f, 0.99f, 0.81f}};
  const Eigen::Vector3d centre(0.675, 0.495, 0.405);
  const Camera camera = randomCamera(rng, {120, 90});
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d eye = centre + Eigen::Vector3d(uniform(rng, -0.3, 0.3), uniform(rng, -0.3, 0.3), -0.9);
    poses.push_back(lookAt(eye, centre + 0.2 * unitVector(rng)));
  }
  const Scene scene = randomScene(rng, poses[0], 0.5, 2.0);
  const float mu = float(uniform(rng, 0.05, 0.15));
  std::vector<std::vector<float>> depths;
  for (int i = 0; i < 3; ++i) {
    depths.push_back(renderDepth(scene, poses[i], camera));
    addSensorNoise(depths.back(), rng, 0.002, 0.05);
  }
  depths.push_back(randomDepth(rng, camera.size, 0.3, 2.5));
  // The start's weights are 10: the third integration meets the cap.
  expectSweepMatchesCppAndCulled(g, analyticTsdf(scene, g, mu), camera, depths, poses, mu, 12);
}

// The plane and sphere at 320x240 in a 128^3 volume, from its analytic TSDF, four frames of a
// slowly moving camera.
TEST(CudaIntegrateMode, SweepGivesCppsVolumeOnTheSyntheticScene) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const uint64_t seed = testSeed();
  Rng rng(seed);
  SCOPED_TRACE(fmt::format("seed {}", seed));
  const double size = 2.0;
  const kfusion::VolumeGeometry g{{128, 128, 128}, {2, 2, 2}};
  const Scene scene = planeSphereScene(size);
  const Camera camera = kinectCamera({320, 240});
  std::vector<Eigen::Isometry3d> poses = {planeSphereCamera(size)};
  std::vector<std::vector<float>> depths;
  for (int i = 0; i < 4; ++i) {
    if (i > 0) poses.push_back(poses.back() * smallMotion(rng, 0.02, 0.02));
    depths.push_back(renderDepth(scene, poses.back(), camera));
    addSensorNoise(depths.back(), rng, 0.001, 0.02);
  }
  expectSweepMatchesCppAndCulled(g, analyticTsdf(scene, g, 0.1), camera, depths, poses, 0.1f, 100);
}

// More row groups (4096 x 1040 rows, 8 a group) than 65535 blocks of 8 warps, the limit of a
// grid's y and z (the sweep's grid is one-dimensional: its x has room). Rows of 1 voxel: a warp's
// lanes past x = 0 touch nothing. The camera looks along +x at the slab's far end (high z), the
// rows past block 65535.
TEST(CudaIntegrateMode, SweepCoversMoreRowGroupsThanAGridDimensionOf65535) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const uint64_t seed = testSeed();
  Rng rng(seed);
  SCOPED_TRACE(fmt::format("seed {}", seed));
  const kfusion::VolumeGeometry g{{1, 4096, 1040}, {0.001f, 4.096f, 1.04f}};
  const Camera camera = randomCamera(rng, {64, 48});
  std::vector<Eigen::Isometry3d> poses;
  std::vector<std::vector<float>> depths;
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d eye(-0.8, uniform(rng, 1.9, 2.2), uniform(rng, 0.85, 0.95));
    poses.push_back(lookAt(eye, Eigen::Vector3d(0.001, eye.y(), 1.0)));
    depths.push_back(randomDepth(rng, camera.size, 0.7, 1.2));
  }
  const std::vector<short2> empty(kfusion::DeviceVolume::voxels(g), kfusion::emptyVoxel());
  expectSweepMatchesCppAndCulled(g, empty, camera, depths, poses, 0.1f, 100);
}

// ---- timing ---------------------------------------------------------------------------------------------

void integrateThrice(Kernels& k, KernelTimer& timer) {
  const kfusion::VolumeGeometry g{{96, 96, 96}, {2, 2, 2}};
  kfusion::DeviceVolume volume(k.device(), g);
  k.initVolume(volume);
  const uint2 size{160, 120};
  const DeviceImage<float> depth = uploaded(k, std::vector<float>(size.x * size.y, 1.5f), size);
  const Intrinsics intrinsics{150, 150, 79.5f, 59.5f};
  Mat4 pose = identity4();
  pose.data[0].w = pose.data[1].w = 1.0f;
  for (int i = 0; i < 3; ++i) {
    timer.begin(kfusion::kIntegrate);
    k.integrate(volume, depth, inverseRigid(pose), cameraMatrix(intrinsics), 0.1f, 100);
    timer.end(kfusion::kIntegrate);
  }
  k.device().synchronize();  // as the pipeline's reduce does before its host solve
  timer.begin(kfusion::kSolve);
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  timer.end(kfusion::kSolve);
}

TEST(CudaTiming, EventAndSyncTimesCountEveryCall) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  for (TimingMode mode : {TimingMode::events, TimingMode::sync}) {
    SCOPED_TRACE(mode == TimingMode::sync ? "sync" : "events");
    const auto timer = k->device().makeTimer(kfusion::kKernelCount, mode);
    integrateThrice(*k, *timer);
    std::vector<double> ms;
    std::vector<int> calls;
    timer->collect(ms, calls);
    ASSERT_EQ(ms.size(), size_t(kfusion::kKernelCount));
    EXPECT_GT(ms[kfusion::kIntegrate], 0.0);
    EXPECT_EQ(calls[kfusion::kIntegrate], 3);
    EXPECT_GE(ms[kfusion::kSolve], 1.9) << "host work between two events on an idle stream";
    EXPECT_EQ(calls[kfusion::kSolve], 1);
    EXPECT_EQ(calls[kfusion::kRaycast], 0);
    timer->collect(ms, calls);  // starts over
    EXPECT_EQ(ms[kfusion::kIntegrate], 0.0);
    EXPECT_EQ(calls[kfusion::kIntegrate], 0);
  }
}

TEST(CudaTiming, CallerThatNeverCollectsDoesNotLoseCalls) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const auto timer = k->device().makeTimer(kfusion::kKernelCount, TimingMode::events);
  DeviceImage<uchar4> out(k->device(), {64, 64});
  const DeviceImage<float> depth = uploaded(*k, std::vector<float>(64 * 64, 1.0f), {64, 64});
  const int n = 5000;  // more pairs than the timer keeps before it drains them
  for (int i = 0; i < n; ++i) {
    timer->begin(kfusion::kRenderDepth);
    k->renderDepth(out, depth, 0.4f, 4.0f);
    timer->end(kfusion::kRenderDepth);
  }
  std::vector<double> ms;
  std::vector<int> calls;
  timer->collect(ms, calls);
  EXPECT_EQ(calls[kfusion::kRenderDepth], n);
  EXPECT_GT(ms[kfusion::kRenderDepth], 0.0);
}

// ---- the device solve and the device ICP --------------------------------------------------------------

TEST(CudaSolve, DeviceSolveStepMatchesTheHostSolve) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const uint64_t seed = testSeed();
  Rng rng(seed);
  SCOPED_TRACE(fmt::format("seed {}", seed));
  using Twist = Eigen::Matrix<double, 6, 1>;
  for (int trial = 0; trial < 8; ++trial) {
    // Even trials: a well-conditioned system (the Cholesky path). Odd: a fronto-parallel plane,
    // which leaves tx, ty and wz unobserved (the pseudo-inverse path, as the SVD drops them).
    const bool plane = trial % 2 == 1;
    const Reduction r = icpSystem(rng, plane);
    const Eigen::Isometry3d pose = Eigen::Translation3d(1, 1, 0.2) * Eigen::AngleAxisd(0.3, unitVector(rng));
    const Twist twist = kfusion::solveTwist(r);
    const Eigen::Isometry3d expected = kfusion::se3Exp(twist) * pose;
    bool converged = false, cholesky = false;
    const std::array<double, 16> got =
        cuda::deviceSolveStep(*k, r, kfusion::rowMajor(pose), 1e-5f, converged, cholesky);
    EXPECT_LT(largestDifference(got, expected), 1e-9) << "trial " << trial;
    EXPECT_EQ(cholesky, !plane) << "trial " << trial;
    EXPECT_EQ(converged, twist.norm() < 1e-5) << "trial " << trial;
  }
  // No inliers: a zero twist, the pose unchanged.
  bool converged = false, cholesky = true;
  const Eigen::Isometry3d pose(Eigen::Translation3d(1, 2, 3));
  const std::array<double, 16> got =
      cuda::deviceSolveStep(*k, Reduction{}, kfusion::rowMajor(pose), 1e-5f, converged, cholesky);
  EXPECT_EQ(largestDifference(got, pose), 0.0);
  EXPECT_TRUE(converged);
  EXPECT_FALSE(cholesky);
}

// Two consecutive frames of the synthetic room, prepared as the pipeline prepares them: the first
// integrated at the initial pose and raycast (the reference), the second's pyramid of vertices and
// normals (the input).
struct TrackingProblem {
  static constexpr int kLevels = 3;
  kfusion::Params params;
  uint2 size{};
  Intrinsics camera{};  // at compute size
  std::unique_ptr<Kernels> kernels;
  std::vector<DeviceImage<float3>> vertex, normal;
  std::vector<DeviceImage<TrackData>> track;
  DeviceImage<float3> refVertex, refNormal;
  Eigen::Isometry3d initialPose = Eigen::Isometry3d::Identity();

  explicit TrackingProblem(std::unique_ptr<Kernels> k) : kernels(std::move(k)) {
    ParamSet p = defaultParams();
    p.set("compute_size_ratio", "2");
    params = kfusion::fromParams(p);
    const auto data = openRgbdDataset("synthetic:room,noise=kinect,frames=4");
    size = {data->depthSize().x / 2, data->depthSize().y / 2};
    camera = scaled(*data->intrinsics(), 0.5f);
    Kernels& kk = *kernels;
    Device& dev = kk.device();
    DeviceImage<uint16_t> raw(dev, data->depthSize());
    DeviceImage<float> depth(dev, size);
    std::vector<DeviceImage<float>> scaledDepth;
    for (int l = 0; l < kLevels; ++l) {
      const uint2 s{size.x >> l, size.y >> l};
      scaledDepth.emplace_back(dev, s);
      vertex.emplace_back(dev, s);
      normal.emplace_back(dev, s);
      track.emplace_back(dev, s);
    }
    refVertex = DeviceImage<float3>(dev, size);
    refNormal = DeviceImage<float3>(dev, size);
    const std::vector<float> gaussian =
        kfusion::gaussianTaps(params.bilateralRadius, params.bilateralSigmaPixels);
    RgbdFrame frame;
    auto preprocess = [&] {
      kk.acquire(raw, frame.depthMm.data());
      kk.mm2meters(depth, raw, 2);
      kk.bilateralFilter(scaledDepth[0], depth, gaussian, params.bilateralSigmaRange, params.bilateralRadius);
      for (int l = 1; l < kLevels; ++l)
        kk.halfSample(scaledDepth[l], scaledDepth[l - 1], params.bilateralSigmaRange * 3, 1);
    };
    const float3 f = params.initialPositionFactor, v = params.volumeSize;
    initialPose.translation() = Eigen::Vector3d(f.x * v.x, f.y * v.y, f.z * v.z);
    kfusion::DeviceVolume volume(dev, {params.volumeResolution, params.volumeSize});
    kk.initVolume(volume);
    EXPECT_TRUE(data->next(frame));
    preprocess();
    kk.integrate(volume, scaledDepth[0], kfusion::toMat4(initialPose.inverse()), cameraMatrix(camera),
                 params.mu, params.maxWeight);
    const float step = params.volumeSize.x / float(params.volumeResolution.x);
    kk.raycast(refVertex, refNormal, volume, kfusion::toMat4(initialPose) * inverseCameraMatrix(camera),
               {params.nearPlane, params.farPlane, step, 0.75f * params.mu, params.mu});
    EXPECT_TRUE(data->next(frame));
    preprocess();
    for (int l = 0; l < kLevels; ++l) {
      kk.depth2vertex(vertex[l], scaledDepth[l], inverseCameraMatrix(scaled(camera, 1.0f / float(1 << l))));
      kk.vertex2normal(normal[l], vertex[l]);
    }
  }

  Mat4 projectReference() const { return cameraMatrix(camera) * kfusion::toMat4(initialPose.inverse()); }

  // kfusion::Pipeline::track's loop, with the host solve.
  cuda::IcpResult hostLoop() {
    Eigen::Isometry3d pose = initialPose;
    cuda::IcpResult r;
    for (int l = kLevels - 1; l >= 0; --l)
      for (int i = 0; i < params.pyramidIterations[l]; ++i) {
        kernels->track(track[l], vertex[l], normal[l], refVertex, refNormal, kfusion::toMat4(pose),
                       projectReference(), params.distThreshold, params.normalThreshold);
        r.reduction = kernels->reduce(track[l], track[l].size());
        const Eigen::Matrix<double, 6, 1> twist = kfusion::solveTwist(r.reduction);
        pose = kfusion::se3Exp(twist) * pose;
        ++r.iterations;
        if (twist.norm() < params.icpThreshold) break;
      }
    r.pose = kfusion::rowMajor(pose);
    return r;
  }

  cuda::DeviceIcp deviceIcp(cuda::IcpOptions options) {
    kfusion::IcpProblem problem{{}, &refVertex, &refNormal, params.distThreshold, params.normalThreshold,
                                params.icpThreshold};
    for (int l = 0; l < kLevels; ++l)
      problem.levels.push_back({&vertex[l], &normal[l], &track[l], params.pyramidIterations[l]});
    return cuda::DeviceIcp(*kernels, problem, options);
  }
};

TEST(CudaIcp, DeviceLoopFindsThePoseTheHostLoopFinds) {
  SKIP_WITHOUT_CUDA_DEVICE();
  TrackingProblem problem(cudaKernels());
  const cuda::IcpResult host = problem.hostLoop();
  const std::vector<TrackData> hostRows = problem.track[0].download();
  const Eigen::Isometry3d hostPose = kfusion::fromRowMajor(host.pose);
  const double moved = (hostPose.translation() - problem.initialPose.translation()).norm();
  std::printf("[ ICP      ] host loop: %d iterations, moved %.4f m, inliers %.0f\n", host.iterations, moved,
              host.reduction[28]);
  EXPECT_GT(host.reduction[28], 0.3f * problem.size.x * problem.size.y) << "a trackable frame";
  const std::pair<cuda::IcpOptions, const char*> modes[] = {
      {{cuda::IcpLaunch::trackThenReduce, false}, "track; reduce+solve, stream"},
      {{cuda::IcpLaunch::trackThenReduce, true}, "track; reduce+solve, graph"},
      {{cuda::IcpLaunch::fused, false}, "fused track+reduce+solve, stream"},
      {{cuda::IcpLaunch::fused, true}, "fused track+reduce+solve, graph"},
      {{cuda::IcpLaunch::persistent, false}, "persistent"}};
  for (const auto& [options, name] : modes) {
    SCOPED_TRACE(name);
    cuda::DeviceIcp icp = problem.deviceIcp(options);
    std::array<double, 16> firstPose{};
    for (int run = 0; run < 2; ++run) {  // a graph's second launch replays the first's capture
      const cuda::IcpResult device = icp.run(kfusion::rowMajor(problem.initialPose), problem.projectReference());
      if (run == 0) firstPose = device.pose;
      EXPECT_EQ(device.pose, firstPose) << "every run adds in the same order";
      EXPECT_LT(largestDifference(device.pose, hostPose), 1e-5) << "run " << run;
      EXPECT_NEAR(device.iterations, host.iterations, 1) << "run " << run;
      EXPECT_EQ(device.choleskySolves + device.pseudoInverseSolves, device.iterations);
      EXPECT_NEAR(device.reduction[28], host.reduction[28], 0.001f * host.reduction[28] + 2) << "inliers";
      EXPECT_NEAR(device.reduction[0], host.reduction[0], 1e-3 * host.reduction[0] + 1e-9) << "sum of e^2";
    }
    // The rows of the finest level's last iteration stay for renderTrack.
    const std::vector<TrackData> rows = problem.track[0].download();
    size_t differentResults = 0;
    for (size_t p = 0; p < rows.size(); ++p)
      differentResults += rows[p].result != hostRows[p].result ? 1 : 0;
    EXPECT_LE(differentResults, rows.size() / 1000);
  }
}

// ---- KinectFusion end to end ---------------------------------------------------------------------------

void expectSameTrajectory(const SequenceResult& cpp, const SequenceResult& cuda, double ateWithin,
                          double gapWithin) {
  ASSERT_EQ(cpp.frames, cuda.frames);
  const AteResult a = absoluteTrajectoryError(cpp.groundTruth, cpp.estimate),
                  b = absoluteTrajectoryError(cuda.groundTruth, cuda.estimate);
  double gap = 0;
  for (size_t i = 0; i < cpp.estimate.size(); ++i)
    gap = std::max(gap, (cpp.estimate[i].pose.translation() - cuda.estimate[i].pose.translation()).norm());
  std::printf("[ RESULT   ] cpp: %zu/%zu tracked, ATE rmse %.6f m, %.1f ms/frame\n", cpp.tracked, cpp.frames,
              a.translation.rmse, cpp.msPerFrame);
  std::printf(
      "[ RESULT   ] cuda: %zu/%zu tracked, ATE rmse %.6f m, %.2f ms/frame; largest position gap to cpp "
      "%.2e m\n",
      cuda.tracked, cuda.frames, b.translation.rmse, cuda.msPerFrame, gap);
  EXPECT_EQ(cpp.tracked, cpp.frames);
  EXPECT_EQ(cuda.tracked, cuda.frames);
  EXPECT_NEAR(b.translation.rmse, a.translation.rmse, ateWithin);
  EXPECT_LT(gap, gapWithin);
}

// SLAMBench's settings at half resolution (320x240, a 256^3 volume, integration every frame) on the
// default 2 m volume, which the synthetic room fits.
TEST(CudaPipeline, SyntheticRoomTracksEveryFrameWithAteWithin1mmOfCpp) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const Overrides set = {{"compute_size_ratio", "2"}, {"integration_rate", "1"}};
  const char* room = "synthetic:room,noise=kinect,frames=100";
  expectSameTrajectory(runSequence("cpp", room, set), runSequence("cuda", room, set), 1e-3, 1e-3);
}

// A few frames on a 128^3 volume, rendering every frame, in every ICP mode and both timing modes:
// quick enough for compute-sanitizer, which runs it and the kernel tests (scripts/gpu/run.sh).
TEST(CudaPipeline, ShortRunMatchesCppInEveryIcpAndTimingMode) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const Overrides set = {{"compute_size_ratio", "2"},
                         {"volume.resolution", "128"},
                         {"integration_rate", "1"},
                         {"rendering_rate", "1"}};
  const char* room = "synthetic:room,noise=kinect,frames=8";
  const SequenceResult reference = runSequence("cpp", room, set);
  for (const char* icp : cuda::kIcpModeNames) {
    SCOPED_TRACE(fmt::format("cuda.icp={}", icp));
    Overrides cudaSet = set;
    cudaSet.push_back({"cuda.icp", icp});
    for (const TimingMode timing : {TimingMode::events, TimingMode::sync})
      expectSameTrajectory(reference, runSequence("cuda", room, cudaSet, 8, timing), 1e-3, 1e-3);
  }
}

// Every ICP mode times its kernels into the pipeline's timer: a frame's 19 iterations (10, 5, 4),
// launched whether or not a level converged (persistent: one launch for them all), and the state's
// trips to and from the device.
TEST(CudaPipeline, DeviceIcpTimesEveryLaunch) {
  SKIP_WITHOUT_CUDA_DEVICE();
  ParamSet params = defaultParams();
  params.set("compute_size_ratio", "2");
  params.set("volume.resolution", "128");
  for (const bool sync : {false, true})
    for (size_t mode = 1; mode < std::size(cuda::kIcpModeNames); ++mode) {
      SCOPED_TRACE(fmt::format("cuda.icp={}, {}", cuda::kIcpModeNames[mode], sync ? "sync" : "events"));
      const auto data = openRgbdDataset("synthetic:room,noise=kinect,frames=3");
      const auto k = cudaKernels(false, cuda::IcpMode(mode));
      const auto timer = k->device().makeTimer(kfusion::kKernelCount, sync ? TimingMode::sync : TimingMode::events);
      kfusion::Pipeline pipeline(*k, kfusion::fromParams(params), data->depthSize(), *data->intrinsics(), *timer);
      RgbdFrame frame;
      std::vector<double> ms;
      std::vector<int> calls;
      for (int f = 0; f < 3 && data->next(frame); ++f) {
        const kfusion::FrameStatus status = pipeline.processFrame(frame.depthMm.data());
        timer->collect(ms, calls);
        if (f == 0) continue;  // the first frame is not tracked
        const auto icp = cuda::IcpMode(mode);
        const bool oneKernel = icp == cuda::IcpMode::fused || icp == cuda::IcpMode::fusedGraph;
        EXPECT_EQ(calls[kfusion::kTrack], icp == cuda::IcpMode::persistent ? 1 : 19);
        EXPECT_EQ(calls[kfusion::kReduce], oneKernel || icp == cuda::IcpMode::persistent ? 0 : 19);
        EXPECT_EQ(calls[kfusion::kSolve], 2);
        EXPECT_GT(ms[kfusion::kTrack], 0.0);
        EXPECT_GE(status.icpIterations, 3);
        EXPECT_LE(status.icpIterations, 19);
      }
    }
}

}  // namespace
}  // namespace slamperf

#endif  // SLAMPERF_HAVE_CUDA
