// The CUDA backend's own measurements (issue 4), timed with CUDA events (manual time):
//
//   cuda/copy                       the card's device-to-device copy bandwidth (bytes read + written),
//                                   the ceiling the volume kernels are compared against
//   cuda/frames/<data>/r<ratio>/<mode>/<kernels>
//                                   KinectFusion over a sequence at SLAMBench's settings (256^3,
//                                   integration every frame, rendering every 4th), one iteration =
//                                   the whole sequence; fps of the computation (preprocessing through
//                                   raycast, as `slamperf run` counts it) and of the host wall clock
//   cuda/acquire/<data>/chunks<n>   acquire alone over the sequence's frames (as the pipeline calls it,
//                                   host copy into pinned memory and DMA in n pieces): its event time
//                                   and the host wall time until the upload has landed
//   cuda/volume/<data>/r<ratio>/<variant>
//                                   integrate and raycast on the sequence's last frame and volume:
//                                   time, the bytes integrate moves, bandwidth against cuda/copy;
//                                   <variant> is exact or fma (the culled integrate, as <kernels>)
//                                   or sweep (`cuda.integrate=sweep`: every voxel, exact kernels)
//
// <mode> is where a frame's ICP runs (19 iterations with the default 10, 5, 4), the `cuda.icp`
// parameter: host (track, reduce, 32 floats to the host, solve there, every iteration), device
// (track; reduce + solve in the reduction's last block: no host round trip inside the frame),
// graph (device, captured once as a CUDA graph and replayed every frame), fused (one kernel per
// iteration: track, reduce and solve), fused_graph, persistent (the default: the frame's whole ICP
// in one cooperative kernel). Every mode runs kfusion::Pipeline.
// <kernels> is exact (-fmad=false, the default) or fma (nvcc's contraction).
// <data> is synthetic (synthetic:room, kinect noise, 2 m volume) or fr1_rpy (tum:$SLAMPERF_DATA/tum/
// fr1_rpy_250, 4.8 m volume, camera 517.3,516.5,318.6,255.3), first 100 frames.
//
// Counters are per frame unless named otherwise; `pose_gap_m` is the largest distance between a
// mode's camera positions and the host mode's on the same frames (the modes must track alike).
#include <benchmark/benchmark.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "cuda/kfusion.h"
#include "cuda/kfusion_kernels.h"
#include "cuda/runtime.h"
#include "datasets/dataset.h"
#include "kfusion/kernels.h"
#include "kfusion/math.h"
#include "kfusion/params.h"
#include "kfusion/pipeline.h"
#include "metrics.h"
#include "registry.h"
#include "testing/data.h"
#include "testing/kfusion_inputs.h"

namespace slamperf::cuda {
namespace {

using Clock = std::chrono::steady_clock;
using kfusion::Kernels;
using testkit::dataFolder;

constexpr size_t kFrames = 100;
constexpr size_t kWarmupFrames = 8;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double mean(const std::vector<double>& v) {
  return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

bool haveDevice() { return cuda::status().available; }

// ---- the card's copy bandwidth ---------------------------------------------------------------------

// Median of 20 copies of 1 GiB between two device buffers, timed with events; bytes read + written.
double measureCopyBandwidth() {
  static double bandwidth = 0;
  if (bandwidth > 0) return bandwidth;
  const auto kernels = makeKFusionKernels(Options{});
  const auto& context = dynamic_cast<CudaKFusionKernels&>(*kernels).context();
  const size_t bytes = size_t(1) << 30;
  DeviceMemory a(context, bytes, "copy benchmark"), b(context, bytes, "copy benchmark");
  rt::fillBytes(a.get(), 0x5a, bytes, context->stream(), "copy benchmark");  // not zeros: real data
  const rt::Event start = rt::createEvent(true, "copy benchmark"),
                  stop = rt::createEvent(true, "copy benchmark");
  std::vector<double> ms;
  for (int i = 0; i < 23; ++i) {
    rt::record(start, context->stream(), "copy benchmark");
    rt::copyOnDevice(i % 2 ? a.get() : b.get(), i % 2 ? b.get() : a.get(), bytes, context->stream(),
                     "copy benchmark");
    rt::record(stop, context->stream(), "copy benchmark");
    rt::waitFor(stop, "copy benchmark");
    if (i >= 3) ms.push_back(rt::elapsedMs(start, stop, "copy benchmark"));  // 3 warm-ups
  }
  rt::destroyEvent(start);
  rt::destroyEvent(stop);
  bandwidth = 2.0 * double(bytes) / (median(ms) * 1e-3);
  return bandwidth;
}

void benchCopy(benchmark::State& state) {
  double bandwidth = 0;
  for (auto _ : state) {
    bandwidth = measureCopyBandwidth();
    state.SetIterationTime(2.0 * double(size_t(1) << 30) / bandwidth);
  }
  state.counters["bytes_per_second"] = bandwidth;
  state.counters["GB_per_second"] = bandwidth * 1e-9;
}

// ---- sequences --------------------------------------------------------------------------------------

struct Sequence {
  std::string spec, name;
  bool tum = false;
  uint2 size{};
  Intrinsics camera{};
  std::vector<std::vector<uint16_t>> depth;
  std::vector<double> timestamps;
  Trajectory groundTruth;
};

// Read once, so that decoding PNGs stays out of every run.
const Sequence& sequence(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Sequence>> cache;
  auto& s = cache[name];
  if (s) return *s;
  s = std::make_unique<Sequence>();
  s->name = name;
  s->tum = name == "fr1_rpy";
  s->spec = s->tum ? "tum:" + dataFolder() + "/tum/fr1_rpy_250"
                   : fmt::format("synthetic:room,noise=kinect,frames={}", kFrames);
  const auto data = openRgbdDataset(s->spec);
  s->size = data->depthSize();
  s->camera = s->tum ? Intrinsics{517.3f, 516.5f, 318.6f, 255.3f} : *data->intrinsics();
  RgbdFrame frame;
  while (s->depth.size() < kFrames && data->next(frame)) {
    s->depth.push_back(frame.depthMm);
    s->timestamps.push_back(frame.timestamp);
    if (frame.hasGroundTruth) s->groundTruth.push_back({frame.timestamp, frame.groundTruth});
  }
  return *s;
}

ParamSet settings(const Sequence& s, int ratio) {
  ParamSet p = kfusiontest::defaultParams();
  p.set("compute_size_ratio", std::to_string(ratio));
  p.set("integration_rate", "1");
  p.set("rendering_rate", "4");
  if (s.tum) p.set("volume.size", "4.8");
  return p;
}

// ---- whole frames ------------------------------------------------------------------------------------

struct VolumeMeasure {
  double integrateMs = 0, raycastMs = 0;
  double integrateReadBytes = 0, integrateWrittenBytes = 0, depthBytes = 0, fullSweepBytes = 0;
};

struct FramesResult {
  std::vector<double> computationMs, wallMs, trackingMs;
  std::vector<Eigen::Vector3d> positions;
  Trajectory estimate;
  size_t tracked = 0;
  int icpIterations = 0;
  VolumeMeasure volume;
};

// Sums of the timer's kernels by stage, computation = all but rendering (as harness/profile.cpp).
void addFrameTimes(const std::vector<double>& ms, FramesResult& r) {
  double computation = 0, tracking = 0;
  for (int k = 0; k < kfusion::kKernelCount; ++k) {
    const kfusion::Stage stage = kfusion::kKernels[k].stage;
    if (stage != kfusion::kRendering) computation += ms[k];
    if (stage == kfusion::kTracking) tracking += ms[k];
  }
  r.computationMs.push_back(computation);
  r.trackingMs.push_back(tracking);
}

// ---- the upload -------------------------------------------------------------------------------------

// acquire of every frame in turn, five passes (the first a warm-up), each timed by the pipeline's
// event pair and by the host clock from the call until the stream is idle.
void benchAcquire(benchmark::State& state, const std::string& data, int chunks) {
  const Sequence& s = sequence(data);
  if (s.depth.empty()) {
    state.SkipWithError("no frames");
    return;
  }
  Options options;
  options.uploadChunks = chunks;
  const auto kernels = makeKFusionKernels(options);
  const auto& context = dynamic_cast<CudaKFusionKernels&>(*kernels).context();
  const auto timer = kernels->device().makeTimer(kfusion::kKernelCount, TimingMode::events);
  DeviceImage<uint16_t> raw(kernels->device(), s.size);
  std::vector<double> eventMs, wallMs, ms;
  std::vector<int> calls;
  for (auto _ : state) {
    for (int pass = 0; pass < 5; ++pass)
      for (const std::vector<uint16_t>& frame : s.depth) {
        const auto start = Clock::now();
        timer->begin(kfusion::kAcquire);
        kernels->acquire(raw, frame.data());
        timer->end(kfusion::kAcquire);
        context->synchronize("bench");
        const double wall = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
        timer->collect(ms, calls);
        if (pass == 0) continue;
        eventMs.push_back(ms[kfusion::kAcquire]);
        wallMs.push_back(wall);
      }
    state.SetIterationTime(std::accumulate(eventMs.begin(), eventMs.end(), 0.0) * 1e-3);
  }
  const double bytes = double(s.size.x) * s.size.y * sizeof(uint16_t);
  state.counters["acquire_ms"] = mean(eventMs);
  state.counters["acquire_median_ms"] = median(eventMs);
  state.counters["wall_ms"] = mean(wallMs);
  state.counters["wall_median_ms"] = median(wallMs);
  state.counters["GB_per_second"] = bytes / (median(eventMs) * 1e-3) * 1e-9;
}

// integrate and raycast on the last frame: the median of 20 runs each, integrate from the same
// volume every time (restored by a device copy between runs, not timed), and the bytes integrate
// moves: the voxels it reads (culled: each row's frustum part; sweep: every voxel), the voxels it
// changes written.
VolumeMeasure measureVolume(Kernels& kernels, kfusion::DeviceVolume& volume, const DeviceImage<float>& depth,
                            const Eigen::Isometry3d& pose, const Intrinsics& camera, const kfusion::Params& p,
                            IntegrateMode mode) {
  VolumeMeasure m;
  auto& cuda = dynamic_cast<CudaKFusionKernels&>(kernels);
  const auto& context = cuda.context();
  const kfusion::VolumeGeometry& g = volume.geometry();
  const size_t bytes = volume.buffer().bytes();
  kfusion::DeviceVolume saved(kernels.device(), g);
  rt::copyOnDevice(deviceAddress(saved.buffer()), deviceAddress(volume.buffer()), bytes, context->stream(),
                   "bench");
  const Mat4 invTrack = kfusion::toMat4(pose.inverse()), K = cameraMatrix(camera);
  const auto timer = kernels.device().makeTimer(kfusion::kKernelCount, TimingMode::events);
  std::vector<double> ms, integrate, raycast;
  std::vector<int> calls;
  DeviceImage<float3> vertex(kernels.device(), depth.size()), normal(kernels.device(), depth.size());
  const float step = std::min({g.dimension.x, g.dimension.y, g.dimension.z}) /
                     float(std::max({g.resolution.x, g.resolution.y, g.resolution.z}));
  const kfusion::RaycastParams rp{p.nearPlane, p.farPlane, step, 0.75f * p.mu, p.mu};
  const Mat4 view = kfusion::toMat4(pose) * inverseCameraMatrix(camera);
  for (int i = 0; i < 22; ++i) {
    rt::copyOnDevice(deviceAddress(volume.buffer()), deviceAddress(saved.buffer()), bytes, context->stream(),
                     "bench");
    timer->begin(kfusion::kIntegrate);
    kernels.integrate(volume, depth, invTrack, K, p.mu, p.maxWeight);
    timer->end(kfusion::kIntegrate);
    timer->begin(kfusion::kRaycast);
    kernels.raycast(vertex, normal, volume, view, rp);
    timer->end(kfusion::kRaycast);
    timer->collect(ms, calls);
    if (i >= 2) {  // 2 warm-ups
      integrate.push_back(ms[kfusion::kIntegrate]);
      raycast.push_back(ms[kfusion::kRaycast]);
    }
  }
  m.integrateMs = median(integrate);
  m.raycastMs = median(raycast);
  // Bytes: voxels as the kernel visits them (sweep: all; culled: rowInFrustum, up to the deepest
  // sample + mu), changed voxels from a before/after copy.
  std::vector<short2> before(kfusion::DeviceVolume::voxels(g)), after(before.size());
  double readVoxels = double(before.size());
  if (mode == IntegrateMode::culled) {
    const kfusion::VolumeView host{nullptr, g.resolution, g.dimension};
    float deepest = 0;
    for (const float d : depth.download()) deepest = std::max(deepest, d);
    readVoxels = 0;
    for (unsigned z = 0; z < g.resolution.z; ++z)
      for (unsigned y = 0; y < g.resolution.y; ++y) {
        int first, last;
        kfusion::rowInFrustum(kfusion::voxelRow(host, invTrack, y, z), K, depth.size(), int(g.resolution.x),
                              first, last, deepest + p.mu);
        readVoxels += last - first;
      }
  }
  saved.buffer().read(before.data());
  volume.buffer().read(after.data());  // the last timed integrate, from `saved`
  double changed = 0;
  for (size_t i = 0; i < before.size(); ++i)
    changed += (before[i].x != after[i].x || before[i].y != after[i].y);
  m.integrateReadBytes = readVoxels * sizeof(short2);
  m.integrateWrittenBytes = changed * sizeof(short2);
  m.depthBytes = double(depth.count()) * sizeof(float);
  m.fullSweepBytes = 2.0 * double(before.size()) * sizeof(short2);
  return m;
}

// kfusion::Pipeline over the sequence's first `frames` frames, with the backend's `options` (the
// ICP's mode, the kernels' arithmetic, integrate's formulation).
FramesResult runFrames(const Sequence& s, size_t frames, int ratio, const Options& options,
                       bool measureVolumeKernels) {
  frames = std::min(frames, s.depth.size());
  const ParamSet params = settings(s, ratio);
  const kfusion::Params p = kfusion::fromParams(params);
  const auto kernels = makeKFusionKernels(options);
  Kernels& k = *kernels;
  const auto timer = k.device().makeTimer(kfusion::kKernelCount, TimingMode::events);
  FramesResult r;
  std::vector<double> ms;
  std::vector<int> calls;
  kfusion::Pipeline pipeline(k, p, s.size, s.camera, *timer);
  for (size_t f = 0; f < frames; ++f) {
    const auto start = Clock::now();
    const kfusion::FrameStatus status = pipeline.processFrame(s.depth[f].data());
    timer->collect(ms, calls);
    r.wallMs.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    addFrameTimes(ms, r);
    r.tracked += status.tracked;
    r.icpIterations += status.icpIterations;
    r.positions.push_back(pipeline.pose().translation());
    r.estimate.push_back({s.timestamps[f], pipeline.pose()});
  }
  if (measureVolumeKernels) {
    // The pipeline's own images are private: rebuild the last frame's filtered depth.
    DeviceImage<uint16_t> raw(k.device(), s.size);
    const uint2 size{s.size.x / ratio, s.size.y / ratio};
    DeviceImage<float> depth(k.device(), size), filtered(k.device(), size);
    k.acquire(raw, s.depth[frames - 1].data());
    k.mm2meters(depth, raw, ratio);
    k.bilateralFilter(filtered, depth, kfusion::gaussianTaps(p.bilateralRadius, p.bilateralSigmaPixels),
                      p.bilateralSigmaRange, p.bilateralRadius);
    auto& volume = const_cast<kfusion::DeviceVolume&>(pipeline.volume());
    r.volume = measureVolume(k, volume, filtered, pipeline.pose(), scaled(s.camera, 1.0f / float(ratio)), p,
                             options.integrate);
  }
  return r;
}

// The pipeline's positions on a sequence, for the other modes to be compared with.
const std::vector<Eigen::Vector3d>& pipelinePositions(const Sequence& s, int ratio) {
  static std::map<std::pair<std::string, int>, std::vector<Eigen::Vector3d>> cache;
  auto& positions = cache[{s.name, ratio}];
  if (positions.empty())
    positions = runFrames(s, kFrames, ratio, Options{"", false, IcpMode::host}, false).positions;
  return positions;
}

void benchFrames(benchmark::State& state, const std::string& data, int ratio, IcpMode mode, bool fma) {
  const Sequence& s = sequence(data);
  if (s.depth.empty()) {
    state.SkipWithError("no frames");
    return;
  }
  const Options options{"", fma, mode};
  // Untimed first: the kernels load on their first launch (CUDA's lazy loading).
  runFrames(s, kWarmupFrames, ratio, options, false);
  FramesResult r;
  for (auto _ : state) {
    r = runFrames(s, kFrames, ratio, options, false);
    state.SetIterationTime(std::accumulate(r.computationMs.begin(), r.computationMs.end(), 0.0) * 1e-3);
  }
  const double computation = mean(r.computationMs), wall = mean(r.wallMs);
  state.SetLabel(fmt::format("{} frames, {} tracked", r.computationMs.size(), r.tracked));
  state.counters["fps_computation"] = 1000.0 / computation;
  state.counters["fps_wall"] = 1000.0 / wall;
  state.counters["computation_ms"] = computation;
  state.counters["computation_median_ms"] = median(r.computationMs);
  state.counters["tracking_ms"] = mean(r.trackingMs);
  state.counters["wall_ms"] = wall;
  state.counters["first_frame_wall_ms"] = r.wallMs.front();
  state.counters["tracked_fraction"] = double(r.tracked) / double(r.computationMs.size());
  state.counters["icp_iterations"] = double(r.icpIterations) / double(r.computationMs.size());
  if (!s.groundTruth.empty()) {
    try {
      state.counters["ate_rmse_m"] = absoluteTrajectoryError(s.groundTruth, r.estimate).translation.rmse;
    } catch (const Error&) {
    }
  }
  const std::vector<Eigen::Vector3d>& reference = pipelinePositions(s, ratio);
  double gap = 0;
  for (size_t i = 0; i < std::min(reference.size(), r.positions.size()); ++i)
    gap = std::max(gap, (reference[i] - r.positions[i]).norm());
  state.counters["pose_gap_m"] = gap;
}

void benchVolume(benchmark::State& state, const std::string& data, int ratio, const Options& options) {
  const Sequence& s = sequence(data);
  if (s.depth.empty()) {
    state.SkipWithError("no frames");
    return;
  }
  VolumeMeasure m;
  for (auto _ : state) {
    m = runFrames(s, kFrames, ratio, options, true).volume;
    state.SetIterationTime((m.integrateMs + m.raycastMs) * 1e-3);
  }
  const double copy = measureCopyBandwidth();
  const double moved = m.integrateReadBytes + m.integrateWrittenBytes + m.depthBytes;
  const double achieved = moved / (m.integrateMs * 1e-3);
  state.counters["integrate_ms"] = m.integrateMs;
  state.counters["raycast_ms"] = m.raycastMs;
  state.counters["integrate_read_MB"] = m.integrateReadBytes * 1e-6;
  state.counters["integrate_written_MB"] = m.integrateWrittenBytes * 1e-6;
  state.counters["integrate_moved_MB"] = moved * 1e-6;
  state.counters["integrate_GB_per_second"] = achieved * 1e-9;
  state.counters["integrate_of_copy_bandwidth"] = achieved / copy;
  // SLAMBench's integrate reads and writes every voxel: the same time over those bytes.
  state.counters["integrate_full_sweep_GB_per_second"] = m.fullSweepBytes / (m.integrateMs * 1e-3) * 1e-9;
  state.counters["copy_GB_per_second"] = copy * 1e-9;
}

void add(const std::string& name, std::function<void(benchmark::State&)> f) {
  benchmark::RegisterBenchmark(name.c_str(), std::move(f))
      ->Unit(benchmark::kMillisecond)
      ->UseManualTime()
      ->Iterations(1);
}

const bool registered = [] {
  if (!haveDevice()) return false;  // nothing to measure; bench_kfusion.cpp lists the CPU backends
  add("cuda/copy", benchCopy);
  std::vector<std::string> datasets = {"synthetic"};
  if (std::filesystem::exists(dataFolder() + "/tum/fr1_rpy_250/depth.txt")) datasets.push_back("fr1_rpy");
  for (const std::string& data : datasets)
    for (int chunks : {1, 2, 4, 8})
      add(fmt::format("cuda/acquire/{}/chunks{}", data, chunks),
          [=](benchmark::State& s) { benchAcquire(s, data, chunks); });
  for (const std::string& data : datasets)
    for (int ratio : {2, 1}) {
      // The culled integrate in both arithmetics, and the full sweep (exact).
      const std::pair<const char*, Options> volumeVariants[] = {
          {"exact", Options{"", false, IcpMode::host}},
          {"fma", Options{"", true, IcpMode::host}},
          {"sweep", Options{"", false, IcpMode::host, IntegrateMode::sweep}}};
      for (const auto& variant : volumeVariants) {
        const Options options = variant.second;
        add(fmt::format("cuda/volume/{}/r{}/{}", data, ratio, variant.first),
            [=](benchmark::State& s) { benchVolume(s, data, ratio, options); });
      }
      for (size_t mode = 0; mode < std::size(kIcpModeNames); ++mode)
        for (bool fma : {false, true})
          add(fmt::format("cuda/frames/{}/r{}/{}/{}", data, ratio, kIcpModeNames[mode], fma ? "fma" : "exact"),
              [=](benchmark::State& s) { benchFrames(s, data, ratio, IcpMode(mode), fma); });
    }
  return true;
}();

}  // namespace
}  // namespace slamperf::cuda

#endif  // SLAMPERF_HAVE_CUDA
