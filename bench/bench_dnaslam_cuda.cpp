// DNA-SLAM's two reducing kernels on the CUDA backend, by reduction method (`cuda.reduction`, the
// DNA-SLAM acceleration paper's Table 1 comparison), timed with the device's timer (CUDA events
// around each call: the method's kernels and the one copy of the totals to the host; manual time):
//
//   cuda/dnaslam/<kernel>/<width>x<height>/<method>
//
// <kernel> is scale (4 sums; reads the residuals, 16 bytes a pixel) or normalEquations (30 sums;
// reads residuals, Jacobians and weights, 68 bytes a pixel); `bytes_read` is that per call and
// bytes_per_second that over the event time; `wall_us` is the host's time for a call. The inputs
// are real: the synthetic room's second frame against its first at that size (no motion, the
// pipeline's first iteration), through the CUDA kernels (exact). Only with a CUDA device.
#include <benchmark/benchmark.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <chrono>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "cuda/dnaslam.h"
#include "cuda/kfusion.h"
#include "datasets/dataset.h"
#include "dnaslam/kernels.h"
#include "dnaslam/pipeline.h"
#include "testing/dnaslam_device_inputs.h"

namespace slamperf::cuda {
namespace {

using Clock = std::chrono::steady_clock;
using namespace slamperf::dnaslam;      // NOLINT: the set's kernels and types
using namespace slamperf::dnaslamtest;  // NOLINT: the benchmarks' inputs

// The synthetic room's first two frames at `size`, preprocessed on `k`'s device, and the residuals,
// Jacobians and weights of the second against the first as the pipeline's first iteration at the
// finest level makes them (no motion: the identity warp).
IterationImages makeInputs(Kernels& k, uint2 size) {
  const auto data = openRgbdDataset(fmt::format("synthetic:room,noise=kinect,frames=2,width={},height={}", size.x, size.y));
  const Intrinsics c = *data->intrinsics();
  Device& d = k.device();
  DeviceImage<uint8_t> rgb(d, {3 * size.x, size.y});
  DeviceImage<uint16_t> mm(d, size);
  DeviceLevel level[2];
  RgbdFrame frame;
  for (DeviceLevel& l : level) {
    l = {DeviceImage<float>(d, size), DeviceImage<float>(d, size), DeviceImage<float>(d, gradientSize(size))};
    data->next(frame);
    rgb.upload(frame.rgb.data());
    mm.upload(frame.depthMm.data());
    k.preprocess(l.intensity, l.depth, rgb, mm, 0.1f, 8.0f);
    k.gradients(l.gradient, l.intensity, l.depth);
  }
  return iterationImages(k, level[0].images(), level[1].images(), {c.fx, c.fy, c.cx, c.cy},
                         toWarp(Eigen::Isometry3d::Identity()));
}

void benchReduction(benchmark::State& state, Kernel kernel, uint2 size, DnaReduction method) {
  const auto kernels = makeDnaSlamKernels({"", false, method});
  const IterationImages in = makeInputs(*kernels, size);
  const auto call = [&] {
    if (kernel == kScale)
      benchmark::DoNotOptimize(kernels->scale(in.residual, in.whitening));
    else
      benchmark::DoNotOptimize(kernels->normalEquations(in.residual, in.jacobian, in.weight, in.whitening));
  };
  for (int i = 0; i < 5; ++i) call();  // warm-up: first launches, thrust_by_key's expansion
  const std::unique_ptr<KernelTimer> timer = kernels->device().makeTimer(kKernelCount, TimingMode::events);
  std::vector<double> ms;
  std::vector<int> calls;
  double wallUs = 0;
  for (auto _ : state) {
    const Clock::time_point start = Clock::now();
    timer->begin(kernel);
    call();
    timer->end(kernel);
    wallUs += std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    timer->collect(ms, calls);
    state.SetIterationTime(ms[kernel] * 1e-3);
  }
  const double bytes =
      double(in.residual.count()) * double(kernel == kScale ? kScaleBytesPerPixel : kNormalEquationsBytesPerPixel);
  state.counters["bytes_read"] = bytes;
  state.counters["wall_us"] = wallUs / double(state.iterations());
  state.SetBytesProcessed(int64_t(bytes * double(state.iterations())));
}

const bool registered = [] {
  if (!status().available) return false;  // nothing to measure
  for (const Kernel kernel : {kScale, kNormalEquations})
    for (const uint2 size : {uint2{640, 480}, uint2{320, 240}})
      for (size_t m = 0; m < std::size(kDnaReductionNames); ++m) {
        const std::string name = fmt::format("cuda/dnaslam/{}/{}x{}/{}", kKernels[kernel].name, size.x, size.y,
                                             kDnaReductionNames[m]);
        benchmark::RegisterBenchmark(name.c_str(),
                                     [=](benchmark::State& s) { benchReduction(s, kernel, size, DnaReduction(m)); })
            ->Unit(benchmark::kMicrosecond)
            ->UseManualTime();
      }
  return true;
}();

}  // namespace
}  // namespace slamperf::cuda

#endif  // SLAMPERF_HAVE_CUDA
