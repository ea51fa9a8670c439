// DNA-SLAM kernels x CPU-side backends (cpp, openmp, opencl: every available one but cuda, which
// bench_dnaslam_cuda.cpp measures by reduction method) x pyramid level sizes, the host's solve, and
// whole frames through dnaslam::Pipeline.
//
// Per-kernel inputs are a random frame (testing/dnaslam_inputs.h: smooth intensity, a slanted plane
// with a box in front, holes and flying pixels) as the reference, and a copy of it as the current
// frame, seen under a small warp (at most 1 cm and 0.01 rad): the residuals are small misalignments,
// as in a first iteration against a neighbouring frame, and about three quarters of the pixels have
// one (the residuals benchmark's valid_fraction says how many). They are built once per size and uploaded
// once per backend, outside the timed loops; the residuals, weights and whitening the reductions
// read are made by the backend's own kernels (testing/dnaslam_device_inputs.h). Each iteration ends
// with device().synchronize(), so an OpenCL device is timed to completion by the same wall clock.
// Sizes: 640x480 (level 0, untracked by default but preprocessed), 320x240 and 160x120 (levels 1
// and 2; the default tracks levels 1-3).
//
// Names: dnaslam/<kernel>/<backend>/<width>x<height> (pyramid: the finer level's size, its pixels
// the coarser level's), dnaslam/solve/host (the pipeline's solveAndUpdate, on the host whatever
// the backend) and dnaslam/frame/<backend>/640x480; the label is the backend. Counters:
// pixels_per_second and ns_per_pixel; bytes_per_second for residuals, scale and normalEquations
// (what they must read and write at least); ms_per_frame, iterations_per_frame (Gauss-Newton,
// over all levels) and tracked_fraction for frames. Times are wall clock (UseRealTime): openmp's
// work is on several threads.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bench/counters.h"
#include "datasets/dataset.h"
#include "dnaslam/kernels.h"
#include "dnaslam/params.h"
#include "dnaslam/pipeline.h"
#include "dnaslam/solve.h"
#include "registry.h"
#include "testing/backends.h"
#include "testing/device_buffers.h"
#include "testing/dnaslam_device_inputs.h"
#include "testing/dnaslam_inputs.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the inputs

constexpr uint2 kSizes[] = {{160, 120}, {320, 240}, {640, 480}};

// One Kernels per backend for the whole run, as the harness holds it.
Kernels& kernelsFor(const std::string& backend) {
  static std::map<std::string, std::unique_ptr<Kernels>> cache;
  auto& k = cache[backend];
  if (!k) k = makeKernels<Kernels>("dnaslam", backend, defaultParams());
  return *k;
}

// ---- host inputs, built once per size ----

struct HostFrame {
  RandomFrame frame;
  std::vector<uint8_t> rgb;       // the frame as the sensor gives it: grey as RGB ...
  std::vector<uint16_t> depthMm;  // ... and depth in mm
  DnaCamera camera;
  DnaWarp warp;  // reference -> current camera
  size_t pixels() const { return frame.count(); }
};

const HostFrame& hostFrame(uint2 size) {
  static std::map<std::pair<unsigned, unsigned>, std::unique_ptr<HostFrame>> cache;
  auto& f = cache[{size.x, size.y}];
  if (f) return *f;
  f = std::make_unique<HostFrame>();
  Rng rng(1);
  f->frame = randomFrame(rng, size);
  f->camera = cameraFor(size);
  f->warp = toWarp(smallMotion(rng, 0.01, 0.01));
  for (size_t i = 0; i < f->pixels(); ++i) {
    const uint8_t grey = uint8_t(std::clamp(std::lround(255 * f->frame.intensity[i]), 0l, 255l));
    f->rgb.insert(f->rgb.end(), {grey, grey, grey});
    f->depthMm.push_back(uint16_t(std::lround(1000 * f->frame.depth[i])));
  }
  return *f;
}

// ---- device inputs, uploaded once per backend and size ----

struct DeviceInputs {
  DeviceLevel reference, current;  // separate copies of the frame, as two frames are
  IterationImages iteration;
};

const DeviceInputs& deviceInputs(const std::string& backend, uint2 size) {
  static std::map<std::tuple<std::string, unsigned, unsigned>, std::unique_ptr<DeviceInputs>> cache;
  auto& in = cache[{backend, size.x, size.y}];
  if (in) return *in;
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  DeviceLevel reference = uploadedLevel(k, f.frame), current = uploadedLevel(k, f.frame);
  IterationImages iteration = iterationImages(k, reference.images(), current.images(), f.camera, f.warp);
  in = std::make_unique<DeviceInputs>(DeviceInputs{std::move(reference), std::move(current), std::move(iteration)});
  return *in;
}

// ---- one benchmark per kernel ----

void benchPreprocess(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceImage<uint8_t> rgb = uploaded(k, f.rgb, {3 * size.x, size.y});
  const DeviceImage<uint16_t> mm = uploaded(k, f.depthMm, size);
  DeviceImage<float> intensity(k.device(), size), depth(k.device(), size);
  bench::timeLoop(state, k.device(), [&] { k.preprocess(intensity, depth, rgb, mm, 0.1f, 8.0f); });
  bench::reportRates(state, backend, "pixel", f.pixels(), 0);
}

void benchPyramid(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const DeviceLevel& in = deviceInputs(backend, size).reference;
  const uint2 half{size.x / 2, size.y / 2};
  DeviceImage<float> intensity(k.device(), half), depth(k.device(), half);
  bench::timeLoop(state, k.device(), [&] { k.pyramid(intensity, depth, in.intensity, in.depth); });
  bench::reportRates(state, backend, "pixel", double(half.x) * half.y, 0);
}

void benchGradients(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const DeviceLevel& in = deviceInputs(backend, size).reference;
  DeviceImage<float> gradient(k.device(), gradientSize(size));
  bench::timeLoop(state, k.device(), [&] { k.gradients(gradient, in.intensity, in.depth); });
  bench::reportRates(state, backend, "pixel", hostFrame(size).pixels(), 0);
}

void benchResiduals(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const HostFrame& f = hostFrame(size);
  const DeviceInputs& in = deviceInputs(backend, size);
  const DnaUncertainty uncertainty = defaultUncertainty();
  DeviceImage<float4> residual(k.device(), size);
  DeviceImage<float> jacobian(k.device(), jacobianSize(size));
  bench::timeLoop(state, k.device(), [&] {
    k.residuals(residual, jacobian, in.reference.images(), in.current.images(), f.camera, f.warp, uncertainty);
  });
  bench::reportRates(state, backend, "pixel", f.pixels(), double(f.pixels() * kResidualsBytesPerPixel));
  state.counters["valid_fraction"] = in.iteration.validPixels / double(f.pixels());
}

void benchWeights(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const IterationImages& in = deviceInputs(backend, size).iteration;
  DeviceImage<float> weight(k.device(), size);
  bench::timeLoop(state, k.device(), [&] { k.weights(weight, in.residual, in.whitening); });
  bench::reportRates(state, backend, "pixel", hostFrame(size).pixels(), 0);
}

void benchScale(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const IterationImages& in = deviceInputs(backend, size).iteration;
  bench::timeLoop(state, k.device(), [&] { benchmark::DoNotOptimize(k.scale(in.residual, in.whitening)); });
  const size_t pixels = hostFrame(size).pixels();
  bench::reportRates(state, backend, "pixel", pixels, double(pixels * kScaleBytesPerPixel));
}

void benchNormalEquations(benchmark::State& state, const std::string& backend, uint2 size) {
  Kernels& k = kernelsFor(backend);
  const IterationImages& in = deviceInputs(backend, size).iteration;
  bench::timeLoop(state, k.device(), [&] {
    benchmark::DoNotOptimize(k.normalEquations(in.residual, in.jacobian, in.weight, in.whitening));
  });
  const size_t pixels = hostFrame(size).pixels();
  bench::reportRates(state, backend, "pixel", pixels,
                     double(pixels * kNormalEquationsBytesPerPixel + sizeof(NormalEquations)));
}

// The 6x6 solve and pose update, on the normal equations of the 320x240 inputs (made by the best
// backend): the same host code whichever backend made them.
void benchSolve(benchmark::State& state, const std::string& backend) {
  Kernels& k = kernelsFor(backend);
  const IterationImages& in = deviceInputs(backend, {320, 240}).iteration;
  const NormalEquations sums = k.normalEquations(in.residual, in.jacobian, in.weight, in.whitening);
  for (auto _ : state) {
    double pose[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // the identity, row-major
    benchmark::DoNotOptimize(solveAndUpdate(sums, pose));
    benchmark::DoNotOptimize(pose);
  }
  state.SetLabel("host");
}

// ---- whole frames ----

// The synthetic room with time-of-flight noise (DNA-SLAM's sensor), rendered once. Played forwards
// and back (0, 1, ..., n-1, n-2, ..., 1, 0, 1, ...), so that every step is one frame's motion and
// the loop has no jump.
struct Sequence {
  static constexpr int kFrames = 16;
  static constexpr uint2 kSize{640, 480};
  Intrinsics camera{};
  std::vector<RgbdFrame> frames;
  const RgbdFrame& at(long step) const {
    const long period = 2 * (kFrames - 1), i = step % period;
    return frames[size_t(i < kFrames ? i : period - i)];
  }
};

const Sequence& sequence() {
  static const Sequence s = [] {
    Sequence seq;
    const auto data = openRgbdDataset(fmt::format("synthetic:room,noise=tof,frames={},width={},height={}",
                                                  Sequence::kFrames, Sequence::kSize.x, Sequence::kSize.y));
    seq.camera = *data->intrinsics();
    for (RgbdFrame frame; data->next(frame);) seq.frames.push_back(frame);
    return seq;
  }();
  return s;
}

// One frame per iteration: preprocessing and tracking at the default parameters (frame-to-frame,
// dna weighting, levels 1-3).
void benchFrame(benchmark::State& state, const std::string& backend) {
  Kernels& k = kernelsFor(backend);
  const Sequence& seq = sequence();
  const std::unique_ptr<KernelTimer> timer = k.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(k, fromParams(defaultParams()), Sequence::kSize, seq.camera, *timer);
  long step = 0;
  pipeline.processFrame(seq.at(step).depthMm.data(), seq.at(step).rgb.data());  // the first reference
  ++step;
  long tracked = 0, iterations = 0;
  std::vector<double> ms;
  std::vector<int> calls;
  for (auto _ : state) {
    const RgbdFrame& frame = seq.at(step++);
    const FrameStatus status = pipeline.processFrame(frame.depthMm.data(), frame.rgb.data());
    k.device().synchronize();
    tracked += status.tracked;
    iterations += status.iterations;
    state.PauseTiming();
    timer->collect(ms, calls);  // the timer's per-frame sums, as the harness empties them
    state.ResumeTiming();
  }
  state.SetLabel(backend);
  const auto rate = benchmark::Counter::kIsIterationInvariantRate;
  state.counters["ms_per_frame"] = benchmark::Counter(1e-3, rate | benchmark::Counter::kInvert);
  const double frames = double(state.iterations());
  state.counters["iterations_per_frame"] = double(iterations) / frames;
  state.counters["tracked_fraction"] = double(tracked) / frames;
}

// ---- registration ----

std::string sizeName(uint2 s) { return fmt::format("{}x{}", s.x, s.y); }

template <class F>
benchmark::internal::Benchmark* add(const std::string& name, F&& f) {
  return benchmark::RegisterBenchmark(name.c_str(), std::forward<F>(f))->Unit(benchmark::kMicrosecond)->UseRealTime();
}

// Grouped by kernel and size, backends side by side.
const bool registered = [] {
  std::vector<std::string> backends = availableBackends("dnaslam");
  backends.erase(std::remove(backends.begin(), backends.end(), "cuda"), backends.end());
  if (backends.empty()) return false;

  using Image = void (*)(benchmark::State&, const std::string&, uint2);
  const std::pair<Kernel, Image> kernels[] = {
      {kPreprocess, benchPreprocess}, {kPyramid, benchPyramid},       {kGradients, benchGradients},
      {kResiduals, benchResiduals},   {kWeights, benchWeights},       {kScale, benchScale},
      {kNormalEquations, benchNormalEquations},
  };
  for (const auto& [kernel, fn] : kernels)
    for (uint2 size : kSizes)
      for (const std::string& b : backends)
        add(fmt::format("dnaslam/{}/{}/{}", kKernels[kernel].name, b, sizeName(size)),
            [b, size, fn = fn](benchmark::State& s) { fn(s, b, size); });

  add(fmt::format("dnaslam/{}/host", kKernels[kSolve].name),
      [b = backends.front()](benchmark::State& s) { benchSolve(s, b); })
      ->Unit(benchmark::kNanosecond);

  for (const std::string& b : backends)
    add(fmt::format("dnaslam/frame/{}/{}", b, sizeName(Sequence::kSize)),
        [b](benchmark::State& s) { benchFrame(s, b); })
        ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace slamperf::dnaslam
