// KinectFusion kernels x backends x sizes, and whole frames through kfusion::Pipeline.
//
// Inputs are realistic: a plane + sphere scene (testing/scene.h) seen by a
// Kinect-like camera, with sensor noise; the TSDF volume has that scene integrated into it
// beforehand, so raycasts march the distances a real run marches. Inputs are built once per
// size and uploaded once per backend, outside the timed loops. Each iteration ends with
// device().synchronize() (a no-op on the CPU backends), so GPU backends are timed to completion
// with the same wall clock.
//
// Names: kfusion/<kernel>/<backend>/<compute size>[/vol<resolution>] and
// kfusion/pipeline/<backend>/<compute size>/vol<resolution> (whole frames from a 640x480 sequence);
// the label is the backend. Counters: pixels_per_second and ns_per_pixel (for integrate voxels of
// the whole volume, for raycasts rays), bytes_per_second (the bytes a kernel must read and write
// at least, once each), frames_per_second, seconds_per_frame and tracked_fraction for the pipeline.
// Times are wall clock (UseRealTime): the OpenMP backend's work is on several threads.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "bench/counters.h"
#include "kfusion/kernels.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "registry.h"
#include "testing/backends.h"
#include "testing/device_buffers.h"
#include "testing/kfusion_inputs.h"

namespace slamperf::kfusion {
namespace {

using namespace slamperf::kfusiontest;  // NOLINT: the scene generators

constexpr uint2 kInputSize = {640, 480};  // the sensor; compute sizes are this divided by 1 or 2
constexpr uint2 kComputeSizes[] = {{320, 240}, {640, 480}};
constexpr unsigned kVolumeResolutions[] = {128, 256};
constexpr double kVolumeSize = 2.0;  // metres, the default volume.size
constexpr float kMu = 0.1f, kNear = 0.4f, kFar = 4.0f;
constexpr double kPi = 3.14159265358979323846;

// One Kernels per backend for the whole run, as the harness holds it.
Kernels& kernelsFor(const std::string& backend) {
  static std::map<std::string, std::unique_ptr<Kernels>> cache;
  auto& k = cache[backend];
  if (!k) k = makeKernels<kfusion::Kernels>("kfusion", backend, defaultParams());
  return *k;
}

// The fastest available backend, for building inputs (integrating volumes) quickly.
Kernels& builder() { return kernelsFor(availableBackends("kfusion").front()); }

// ---- host inputs, built once per compute size ----

struct HostFrame {
  Camera camera;                             // at compute size
  Isometry3d pose, nextPose;                 // reference camera, and the camera of the frame tracked
  std::vector<uint16_t> inputMm;             // 640x480 sensor frame (mm)
  std::vector<float> depth;                  // compute size, metres, noisy
  std::vector<float3> vertex, normal;        // the tracked frame, camera frame
  std::vector<float3> refVertex, refNormal;  // reference surface seen from `pose`, world frame
  std::vector<TrackData> track;              // the tracked frame against the reference
  uint2 size() const { return camera.size; }
  size_t pixels() const { return size_t(camera.size.x) * camera.size.y; }
};

const HostFrame& hostFrame(uint2 size) {
  static std::map<std::pair<unsigned, unsigned>, std::unique_ptr<HostFrame>> cache;
  auto& f = cache[{size.x, size.y}];
  if (f) return *f;
  f = std::make_unique<HostFrame>();
  const Scene scene = planeSphereScene(kVolumeSize);
  Rng rng(1);
  f->camera = kinectCamera(size);
  f->pose = planeSphereCamera(kVolumeSize);
  f->nextPose = f->pose * smallMotion(rng, 0.01, 0.01);
  std::vector<float> input = renderDepth(scene, f->pose, kinectCamera(kInputSize));
  addSensorNoise(input, rng, 0.0015, 0.01);
  f->inputMm = toMillimetres(input);
  f->depth = renderDepth(scene, f->pose, f->camera);
  addSensorNoise(f->depth, rng, 0.0015, 0.01);
  std::vector<float> next = renderDepth(scene, f->nextPose, f->camera);
  addSensorNoise(next, rng, 0.0003, 0.01);  // as after the bilateral filter
  f->vertex = verticesFromDepth(next, f->camera);
  f->normal = normalsFromVertices(f->vertex, size);
  const std::vector<float3> refLocal = verticesFromDepth(renderDepth(scene, f->pose, f->camera), f->camera);
  f->refNormal = transformed(normalsFromVertices(refLocal, size), f->pose, true);
  f->refVertex = transformed(refLocal, f->pose, false);

  Kernels& k = builder();
  DeviceImage<TrackData> track(k.device(), size);
  k.track(track, uploaded(k, f->vertex, size), uploaded(k, f->normal, size), uploaded(k, f->refVertex, size),
          uploaded(k, f->refNormal, size), toMat4(f->pose), cameraMatrix(f->camera.k) * toMat4(f->pose.inverse()),
          0.1f, 0.8f);
  f->track = track.download();
  return *f;
}

// The scene integrated from a few poses near the reference camera, at 320x240.
const std::vector<short2>& sceneVolume(unsigned resolution) {
  static std::map<unsigned, std::vector<short2>> cache;
  auto& voxels = cache[resolution];
  if (!voxels.empty()) return voxels;
  Kernels& k = builder();
  const VolumeGeometry g{{resolution, resolution, resolution}, make3(float(kVolumeSize))};
  DeviceVolume volume(k.device(), g);
  k.initVolume(volume);
  const Scene scene = planeSphereScene(kVolumeSize);
  const Camera camera = kinectCamera({320, 240});
  DeviceImage<float> depth(k.device(), camera.size);
  Rng rng(2);
  for (int i = 0; i < 4; ++i) {
    const Isometry3d pose = planeSphereCamera(kVolumeSize) * smallMotion(rng, 0.03, 0.05);
    std::vector<float> d = renderDepth(scene, pose, camera);
    addSensorNoise(d, rng, 0.0015, 0.01);
    depth.upload(d.data());
    k.integrate(volume, depth, toMat4(pose.inverse()), cameraMatrix(camera.k), kMu, 100);
  }
  voxels.resize(DeviceVolume::voxels(g));
  volume.buffer().read(voxels.data());
  return voxels;
}

// ---- device inputs, uploaded once per backend and size ----

// The scene volume in a backend's memory (read-only benchmarks share it).
const DeviceVolume& deviceVolume(const std::string& backend, unsigned resolution) {
  static std::map<std::pair<std::string, unsigned>, std::unique_ptr<DeviceVolume>> cache;
  auto& v = cache[{backend, resolution}];
  if (!v) {
    const VolumeGeometry g{{resolution, resolution, resolution}, make3(float(kVolumeSize))};
    v = std::make_unique<DeviceVolume>(kernelsFor(backend).device(), g);
    v->buffer().write(sceneVolume(resolution).data());
  }
  return *v;
}

RaycastParams raycastParams(unsigned resolution) {
  return {kNear, kFar, float(kVolumeSize) / resolution, 0.75f * kMu, kMu};
}

// ---- one benchmark per kernel ----

void benchAcquire(benchmark::State& state, const std::string& backend) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(kInputSize);
  DeviceImage<uint16_t> raw(k.device(), kInputSize);
  bench::timeLoop(state, k.device(), [&] { k.acquire(raw, f.inputMm.data()); });
  bench::reportRates(state, backend, "pixel", f.inputMm.size(), 2.0 * f.inputMm.size() * sizeof(uint16_t));
}

void benchMm2meters(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<uint16_t> raw = uploaded(k, hostFrame(kInputSize).inputMm, kInputSize);
  DeviceImage<float> out(k.device(), size);
  const int ratio = int(kInputSize.x / size.x);
  bench::timeLoop(state, k.device(), [&] { k.mm2meters(out, raw, ratio); });
  bench::reportRates(state, backend, "pixel", f.pixels(), f.pixels() * (sizeof(uint16_t) + sizeof(float)));
}

void benchBilateralFilter(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<float> in = uploaded(k, f.depth, size);
  DeviceImage<float> out(k.device(), size);
  const std::vector<float> taps = gaussianTaps(2, 4.0f);
  bench::timeLoop(state, k.device(), [&] { k.bilateralFilter(out, in, taps, 0.1f, 2); });
  bench::reportRates(state, backend, "pixel", f.pixels(), 2.0 * f.pixels() * sizeof(float));
}

void benchHalfSample(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<float> in = uploaded(k, f.depth, size);
  DeviceImage<float> out(k.device(), {size.x / 2, size.y / 2});
  bench::timeLoop(state, k.device(), [&] { k.halfSample(out, in, 0.3f, 1); });
  bench::reportRates(state, backend, "pixel", f.pixels() / 4, 1.25 * f.pixels() * sizeof(float));
}

void benchDepth2vertex(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<float> in = uploaded(k, f.depth, size);
  DeviceImage<float3> out(k.device(), size);
  const Mat4 invK = inverseCameraMatrix(f.camera.k);
  bench::timeLoop(state, k.device(), [&] { k.depth2vertex(out, in, invK); });
  bench::reportRates(state, backend, "pixel", f.pixels(), f.pixels() * (sizeof(float) + sizeof(float3)));
}

void benchVertex2normal(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<float3> in = uploaded(k, f.vertex, size);
  DeviceImage<float3> out(k.device(), size);
  bench::timeLoop(state, k.device(), [&] { k.vertex2normal(out, in); });
  bench::reportRates(state, backend, "pixel", f.pixels(), 2.0 * f.pixels() * sizeof(float3));
}

void benchTrack(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<float3> vertex = uploaded(k, f.vertex, size), normal = uploaded(k, f.normal, size);
  const DeviceImage<float3> refVertex = uploaded(k, f.refVertex, size),
                            refNormal = uploaded(k, f.refNormal, size);
  DeviceImage<TrackData> out(k.device(), size);
  const Mat4 Ttrack = toMat4(f.pose), view = cameraMatrix(f.camera.k) * toMat4(f.pose.inverse());
  bench::timeLoop(state, k.device(),
                  [&] { k.track(out, vertex, normal, refVertex, refNormal, Ttrack, view, 0.1f, 0.8f); });
  bench::reportRates(state, backend, "pixel", f.pixels(), f.pixels() * (4 * sizeof(float3) + sizeof(TrackData)));
}

void benchReduce(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<TrackData> in = uploaded(k, f.track, size);
  bench::timeLoop(state, k.device(), [&] { benchmark::DoNotOptimize(k.reduce(in, size)); });
  bench::reportRates(state, backend, "pixel", f.pixels(), f.pixels() * sizeof(TrackData));
}

void benchIntegrate(benchmark::State& state, const std::string& backend, uint2 size, unsigned resolution) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const VolumeGeometry g{{resolution, resolution, resolution}, make3(float(kVolumeSize))};
  DeviceVolume volume(k.device(), g);  // its own copy: integrate changes it
  volume.buffer().write(sceneVolume(resolution).data());
  const DeviceImage<float> depth = uploaded(k, f.depth, size);
  const Mat4 invTrack = toMat4(f.pose.inverse()), K = cameraMatrix(f.camera.k);
  bench::timeLoop(state, k.device(), [&] { k.integrate(volume, depth, invTrack, K, kMu, 100); });
  const double voxels = double(DeviceVolume::voxels(g));
  bench::reportRates(state, backend, "voxel", voxels, 2.0 * voxels * sizeof(short2) + f.pixels() * sizeof(float));
}

void benchRaycast(benchmark::State& state, const std::string& backend, uint2 size, unsigned resolution) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceVolume& volume = deviceVolume(backend, resolution);
  DeviceImage<float3> vertex(k.device(), size), normal(k.device(), size);
  const Mat4 view = toMat4(f.pose) * inverseCameraMatrix(f.camera.k);
  const RaycastParams p = raycastParams(resolution);
  bench::timeLoop(state, k.device(), [&] { k.raycast(vertex, normal, volume, view, p); });
  bench::reportRates(state, backend, "ray", f.pixels(), 0);
}

void benchRenderDepth(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<float> depth = uploaded(k, f.depth, size);
  DeviceImage<uchar4> out(k.device(), size);
  bench::timeLoop(state, k.device(), [&] { k.renderDepth(out, depth, kNear, kFar); });
  bench::reportRates(state, backend, "pixel", f.pixels(), f.pixels() * (sizeof(float) + sizeof(uchar4)));
}

void benchRenderTrack(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<TrackData> track = uploaded(k, f.track, size);
  DeviceImage<uchar4> out(k.device(), size);
  bench::timeLoop(state, k.device(), [&] { k.renderTrack(out, track); });
  bench::reportRates(state, backend, "pixel", f.pixels(), f.pixels() * (sizeof(TrackData) + sizeof(uchar4)));
}

void benchRenderVolume(benchmark::State& state, const std::string& backend, uint2 size, unsigned resolution) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceVolume& volume = deviceVolume(backend, resolution);
  DeviceImage<uchar4> out(k.device(), size);
  const Mat4 view = toMat4(f.pose) * inverseCameraMatrix(f.camera.k);
  const Eigen::Vector3d eye = f.pose.translation();
  const float3 light = make3(float(eye.x()), float(eye.y()), float(eye.z()));
  const RaycastParams p = raycastParams(resolution);
  bench::timeLoop(state, k.device(), [&] { k.renderVolume(out, volume, view, p, light, make3(0.1f)); });
  bench::reportRates(state, backend, "ray", f.pixels(), 0);
}

// ---- whole frames ----

// A periodic camera path (so the sequence loops without a jump): 30 frames at 640x480 of the
// plane + sphere scene, the camera swaying by up to 5 cm and turning by up to ~4 degrees,
// starting at the pipeline's initial pose.
struct Sequence {
  static constexpr int kFrames = 30;
  Camera camera = kinectCamera(kInputSize);
  std::vector<std::vector<uint16_t>> frames;
};

const Sequence& sequence() {
  static const Sequence s = [] {
    Sequence seq;
    const Scene scene = planeSphereScene(kVolumeSize);
    const Eigen::Vector3d start = planeSphereCamera(kVolumeSize).translation();
    Rng rng(3);
    for (int i = 0; i < Sequence::kFrames; ++i) {
      const double phase = 2 * kPi * i / Sequence::kFrames;
      const Eigen::Vector3d eye = start + Eigen::Vector3d(0.05 * std::sin(phase), 0.03 * std::sin(2 * phase),
                                                          0.05 * (1 - std::cos(phase)));
      const Eigen::Vector3d target = start + Eigen::Vector3d(0.1 * std::sin(phase), 0, 1.5);
      std::vector<float> depth = renderDepth(scene, lookAt(eye, target), seq.camera);
      addSensorNoise(depth, rng, 0.0015, 0.01);
      seq.frames.push_back(toMillimetres(depth));
    }
    return seq;
  }();
  return s;
}

// One iteration is one period of the default rates (integrate every 2nd frame, render every
// 4th): 4 consecutive frames, so every iteration does the same mix of work.
constexpr int kFramesPerIteration = 4;

void benchPipeline(benchmark::State& state, const std::string& backend, int ratio, unsigned resolution) {
  Kernels& k = kernelsFor(backend);
  const Sequence& seq = sequence();
  ParamSet params = defaultParams();
  params.set("compute_size_ratio", std::to_string(ratio));
  params.set("volume.resolution", std::to_string(resolution));
  params.set("volume.size", std::to_string(kVolumeSize));
  const std::unique_ptr<KernelTimer> timer = k.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(k, fromParams(params), kInputSize, seq.camera.k, *timer);
  int frame = 0;
  for (; frame < 4; ++frame) pipeline.processFrame(seq.frames[frame].data());  // bootstrap the map
  int tracked = 0;
  for (auto _ : state) {
    for (int i = 0; i < kFramesPerIteration; ++i)
      tracked += pipeline.processFrame(seq.frames[frame++ % Sequence::kFrames].data()).tracked ? 1 : 0;
    k.device().synchronize();
  }
  state.SetLabel(backend);
  const auto rate = benchmark::Counter::kIsIterationInvariantRate;
  state.counters["frames_per_second"] = benchmark::Counter(kFramesPerIteration, rate);
  state.counters["seconds_per_frame"] =
      benchmark::Counter(kFramesPerIteration, rate | benchmark::Counter::kInvert);
  state.counters["tracked_fraction"] =
      benchmark::Counter(double(tracked) / double(state.iterations() * kFramesPerIteration));
}

// ---- registration ----

std::string sizeName(uint2 s) { return fmt::format("{}x{}", s.x, s.y); }

template <class F>
void add(const std::string& name, F&& f) {
  benchmark::RegisterBenchmark(name.c_str(), std::forward<F>(f))
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
}

// Grouped by kernel and size, backends side by side.
const bool registered = [] {
  const std::vector<std::string> backends = availableBackends("kfusion");
  for (const std::string& b : backends)
    add(fmt::format("kfusion/acquire/{}/{}", b, sizeName(kInputSize)),
        [b](benchmark::State& s) { benchAcquire(s, b); });

  using Image = void (*)(benchmark::State&, const std::string&, uint2);
  const std::pair<const char*, Image> imageKernels[] = {
      {"mm2meters", benchMm2meters},
      {"bilateralFilter", benchBilateralFilter},
      {"halfSample", benchHalfSample},
      {"depth2vertex", benchDepth2vertex},
      {"vertex2normal", benchVertex2normal},
      {"track", benchTrack},
      {"reduce", benchReduce},
      {"renderDepth", benchRenderDepth},
      {"renderTrack", benchRenderTrack},
  };
  for (const auto& [name, fn] : imageKernels)
    for (uint2 size : kComputeSizes)
      for (const std::string& b : backends)
        add(fmt::format("kfusion/{}/{}/{}", name, b, sizeName(size)),
            [b, size, fn = fn](benchmark::State& s) { fn(s, b, size); });

  using Volume = void (*)(benchmark::State&, const std::string&, uint2, unsigned);
  const std::pair<const char*, Volume> volumeKernels[] = {
      {"integrate", benchIntegrate}, {"raycast", benchRaycast}, {"renderVolume", benchRenderVolume}};
  for (const auto& [name, fn] : volumeKernels)
    for (uint2 size : kComputeSizes)
      for (unsigned r : kVolumeResolutions)
        for (const std::string& b : backends)
          add(fmt::format("kfusion/{}/{}/{}/vol{}", name, b, sizeName(size), r),
              [b, size, r, fn = fn](benchmark::State& s) { fn(s, b, size, r); });

  // Whole frames: SLAMBench's default (640x480 in, computed at 320x240) at both volume sizes,
  // and full resolution.
  const std::tuple<int, unsigned> pipelines[] = {{2, 128}, {2, 256}, {1, 256}};
  for (const auto& [ratio, r] : pipelines)
    for (const std::string& b : backends)
      add(fmt::format("kfusion/pipeline/{}/{}/vol{}", b,
                      sizeName({kInputSize.x / ratio, kInputSize.y / ratio}), r),
          [b, ratio = ratio, r = r](benchmark::State& s) { benchPipeline(s, b, ratio, r); });
  return true;
}();

}  // namespace
}  // namespace slamperf::kfusion
