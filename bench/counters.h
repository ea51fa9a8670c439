// What the per-kernel benchmarks of every set share: the timed loop (each iteration ends with the
// device's synchronize, a no-op on the CPU backends, so that GPU backends are timed to completion
// with the same wall clock) and the rate counters.
#pragma once

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <cstdint>
#include <string>

#include "common/device.h"

namespace slamperf::bench {

template <class F>
void timeLoop(benchmark::State& state, Device& device, F&& kernel) {
  for (auto _ : state) {
    kernel();
    device.synchronize();
  }
}

// Labels the run with the backend and counts <unit>s_per_second and ns_per_<unit> (`unit` is the
// element, singular: pixel, voxel or ray), and bytes_per_second when bytesPerIteration > 0.
inline void reportRates(benchmark::State& state, const std::string& backend, const char* unit,
                        double itemsPerIteration, double bytesPerIteration) {
  state.SetLabel(backend);
  const auto rate = benchmark::Counter::kIsIterationInvariantRate;
  state.counters[fmt::format("{}s_per_second", unit)] = benchmark::Counter(itemsPerIteration, rate);
  // Time per element, so that a kernel far off its neighbours (or off another backend) stands out.
  state.counters[fmt::format("ns_per_{}", unit)] =
      benchmark::Counter(itemsPerIteration * 1e-9, rate | benchmark::Counter::kInvert);
  if (bytesPerIteration > 0) state.SetBytesProcessed(int64_t(bytesPerIteration * double(state.iterations())));
}

}  // namespace slamperf::bench
