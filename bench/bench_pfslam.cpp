// The particle filter's steps x backends (every available one) x particle counts (1,000, 10,000,
// 100,000), with 180 beams, and whole cycles through pfslam::Pipeline on the synthetic world.
//
// Per-step inputs (testing/pfslam_inputs.h) are random: particles spread over a 15 x 13 m grid,
// beams up to 8 m long in every direction, a random score map (the weight kernel's cost is its
// lookups, whatever the values), log weights in [-50, 0]. They are built once per count and
// uploaded once per backend, outside the timed loops. The map steps (mapUpdate, regionUpload) do
// not depend on the particles: they run on the default 80 m grid of 5 cm cells, with a scan of
// 180 random beams from a random pose near its centre (a different one each iteration, from a
// fixed list, so that the map keeps changing as a run's does). Each iteration ends with
// device().synchronize(), so a GPU backend is timed to completion by the same wall clock.
//
// Names: pfslam/<step>/<backend>/<particles> (upload and mapUpdate: /<beams>b; regionUpload-region
// and -whole: the changed box of an 8 m scan, or the whole map), pfslam/cycle/<backend>/<particles>;
// the label is the backend. Counters: particles_per_second and ns_per_particle (beams for upload,
// cells for regionUpload); ms_per_cycle and resampled_fraction for cycles. Times are wall clock
// (UseRealTime): openmp's work is on several threads.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bench/counters.h"
#include "datasets/laser.h"
#include "pfslam/kernels.h"
#include "pfslam/map.h"
#include "pfslam/params.h"
#include "pfslam/pipeline.h"
#include "registry.h"
#include "testing/backends.h"
#include "testing/device_buffers.h"
#include "testing/pfslam_inputs.h"

namespace slamperf::pfslam {
namespace {

using namespace slamperf::pfslamtest;  // NOLINT: the inputs

constexpr int kCounts[] = {1000, 10000, 100000};
constexpr int kBeams = 180;

// One Kernels per backend for the whole run, as the harness holds it.
Kernels& kernelsFor(const std::string& backend) {
  static std::map<std::string, std::unique_ptr<Kernels>> cache;
  auto& k = cache[backend];
  if (!k) k = makeKernels<Kernels>("pfslam", backend, defaultParams());
  return *k;
}

// ---- host inputs, built once per count ----

struct HostInputs {
  PfGrid grid = randomGrid();
  std::vector<float> particles, logWeight, scores;
  std::vector<float2> beams;
  std::vector<int> ancestors;
};

const HostInputs& hostInputs(int particles) {
  static std::map<int, std::unique_ptr<HostInputs>> cache;
  auto& in = cache[particles];
  if (in) return *in;
  in = std::make_unique<HostInputs>();
  Rng rng(1);
  in->particles = randomParticles(rng, particles, in->grid);
  in->logWeight = randomLogWeights(rng, particles);
  in->scores = randomScores(rng, in->grid);
  in->beams = randomBeams(rng, kBeams);
  in->ancestors = randomAncestors(rng, particles);
  return *in;
}

// ---- device inputs, uploaded once per backend and count ----

struct DeviceInputs {
  DeviceImage<float> particles, logWeight;
  DeviceImage<float2> beams;
};

DeviceInputs& deviceInputs(const std::string& backend, int particles) {
  static std::map<std::tuple<std::string, int>, std::unique_ptr<DeviceInputs>> cache;
  auto& in = cache[{backend, particles}];
  if (in) return *in;
  Kernels& k = kernelsFor(backend);
  const HostInputs& h = hostInputs(particles);
  in = std::make_unique<DeviceInputs>(DeviceInputs{uploaded(k, h.particles, particlesSize(particles)),
                                                   uploaded(k, h.logWeight, {unsigned(particles), 1u}),
                                                   uploaded(k, h.beams, {kBeams, 1u})});
  // The score map the weight kernel reads.
  HostMap map{h.grid, std::vector<float>(h.scores.size(), 0.0f), h.scores};
  k.regionUpload(map, {0, 0, h.grid.width, h.grid.height});
  return *in;
}

// ---- the particle steps ----

void benchMotion(benchmark::State& state, const std::string& backend, int n) {
  Kernels& k = kernelsFor(backend);
  DeviceInputs& in = deviceInputs(backend, n);
  const PfMotion m{0.1f, 0.01f, 0.05f, 0.01f, 0.005f};
  unsigned cycle = 0;
  bench::timeLoop(state, k.device(), [&] { k.motion(in.particles, m, random::philox_key(1, 0), cycle++); });
  bench::reportRates(state, backend, "particle", n, 0);
}

void benchWeight(benchmark::State& state, const std::string& backend, int n) {
  Kernels& k = kernelsFor(backend);
  DeviceInputs& in = deviceInputs(backend, n);
  const PfGrid g = hostInputs(n).grid;
  bench::timeLoop(state, k.device(), [&] { k.weight(in.logWeight, in.particles, in.beams, kBeams, g); });
  bench::reportRates(state, backend, "particle", n, 0);
  state.counters["beams"] = kBeams;
}

void benchDownload(benchmark::State& state, const std::string& backend, int n) {
  Kernels& k = kernelsFor(backend);
  DeviceInputs& in = deviceInputs(backend, n);
  std::vector<float> host(size_t(n), 0.0f);
  bench::timeLoop(state, k.device(), [&] { k.download(host.data(), in.logWeight); });
  bench::reportRates(state, backend, "particle", n, double(n) * sizeof(float));
}

// With the ancestors (gather) or without (shift), on copies so that the inputs stay as they are.
void benchResample(benchmark::State& state, const std::string& backend, int n, bool gather) {
  Kernels& k = kernelsFor(backend);
  const HostInputs& h = hostInputs(n);
  DeviceImage<float> particles = uploaded(k, h.particles, particlesSize(n));
  DeviceImage<float> logWeight = uploaded(k, h.logWeight, {unsigned(n), 1u});
  bench::timeLoop(state, k.device(), [&] { k.resample(particles, logWeight, gather ? &h.ancestors : nullptr, 0.0f); });
  bench::reportRates(state, backend, "particle", n, 0);
}

void benchEstimate(benchmark::State& state, const std::string& backend, int n) {
  Kernels& k = kernelsFor(backend);
  DeviceInputs& in = deviceInputs(backend, n);
  bench::timeLoop(state, k.device(), [&] { benchmark::DoNotOptimize(k.estimate(in.particles, in.logWeight)); });
  bench::reportRates(state, backend, "particle", n, 0);
}

// ---- the beam and map steps ----

void benchUpload(benchmark::State& state, const std::string& backend) {
  Kernels& k = kernelsFor(backend);
  const HostInputs& h = hostInputs(kCounts[0]);
  DeviceImage<float2> beams(k.device(), {kBeams, 1u});
  bench::timeLoop(state, k.device(), [&] { k.upload(beams, h.beams.data(), kBeams); });
  bench::reportRates(state, backend, "beam", kBeams, double(kBeams) * sizeof(float2));
}

// The default 80 m map and 16 scans from poses near its centre, played in turn.
struct MapInputs {
  Params params = fromParams(defaultParams());
  HostMap map;
  std::vector<PfPose> poses;
  std::vector<PfScan> scans;
};

MapInputs mapInputs() {
  MapInputs in;
  const Params& p = in.params;
  const int cells = int(p.mapSize / p.resolution);
  in.map = makeHostMap({-p.mapSize / 2, -p.mapSize / 2, p.resolution, cells, cells, 0}, p.model);
  Rng rng(2);
  for (int i = 0; i < 16; ++i) {
    in.poses.push_back({float(uniform(rng, -1, 1)), float(uniform(rng, -1, 1)), float(uniform(rng, -3, 3))});
    PfScan scan;
    scan.hits = randomBeams(rng, kBeams);
    in.scans.push_back(std::move(scan));
  }
  return in;
}

void benchMapUpdate(benchmark::State& state, const std::string& backend) {
  Kernels& k = kernelsFor(backend);
  MapInputs in = mapInputs();
  size_t i = 0;
  bench::timeLoop(state, k.device(), [&] {
    benchmark::DoNotOptimize(k.mapUpdate(in.map, in.poses[i % 16], in.scans[i % 16], in.params.model));
    ++i;
  });
  bench::reportRates(state, backend, "beam", kBeams, 0);
}

// The box a scan of 8 m beams changes (a 16 x 16 m square of the map, 320 x 320 cells), or with
// whole the whole map: map.upload's two choices.
void benchRegionUpload(benchmark::State& state, const std::string& backend, bool whole) {
  Kernels& k = kernelsFor(backend);
  const MapInputs in = mapInputs();
  const int w = in.map.grid.width, c = w / 2;
  const CellBox box = whole ? CellBox{0, 0, w, w} : CellBox{c - 160, c - 160, c + 160, c + 160};
  k.regionUpload(in.map, {0, 0, w, w});
  bench::timeLoop(state, k.device(), [&] { k.regionUpload(in.map, box); });
  const double cells = double(box.x1 - box.x0) * (box.y1 - box.y0);
  bench::reportRates(state, backend, "cell", cells, cells * sizeof(float));
}

// ---- whole cycles ----

// The synthetic office's scans (datasets/synthetic_laser.cpp: one loop and a bit, 650 scans), read
// once.
struct Scans {
  LaserGeometry geometry;
  std::vector<LaserFrame> frames;
};

const Scans& scans() {
  static const Scans s = [] {
    Scans out;
    const std::unique_ptr<LaserDataset> data = openLaserDataset("synthetic:office");
    out.geometry = data->geometry();
    for (LaserFrame frame; data->next(frame);) out.frames.push_back(frame);
    return out;
  }();
  return s;
}

// One cycle per iteration at the default parameters but the particle count, scans in order; at the
// end of the scans a fresh pipeline starts over (untimed), as a new run would.
void benchCycle(benchmark::State& state, const std::string& backend, int n) {
  Kernels& k = kernelsFor(backend);
  const Scans& s = scans();
  Params params = fromParams(defaultParams());
  params.particles = n;
  const std::unique_ptr<KernelTimer> timer = k.device().makeTimer(kKernelCount, TimingMode::events);
  const ScanGeometry laser{int(s.geometry.beams), s.geometry.angleMin, s.geometry.angleStep, s.geometry.maxRange};
  std::unique_ptr<Pipeline> pipeline;
  size_t next = s.frames.size();
  long resampled = 0;
  std::vector<double> ms;
  std::vector<int> calls;
  for (auto _ : state) {
    if (next == s.frames.size()) {
      state.PauseTiming();
      pipeline = std::make_unique<Pipeline>(k, params, laser, *timer);
      next = 0;
      state.ResumeTiming();
    }
    const LaserFrame& f = s.frames[next++];
    resampled += pipeline->processScan({f.ranges.data(), {f.odometry.x, f.odometry.y, f.odometry.yaw}}).resampled;
    k.device().synchronize();
    state.PauseTiming();
    timer->collect(ms, calls);  // the timer's per-cycle sums, as the harness empties them
    state.ResumeTiming();
  }
  state.SetLabel(backend);
  state.counters["ms_per_cycle"] =
      benchmark::Counter(1e-3, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["resampled_fraction"] = double(resampled) / double(state.iterations());
}

// ---- registration ----

template <class F>
benchmark::internal::Benchmark* add(const std::string& name, F&& f) {
  return benchmark::RegisterBenchmark(name.c_str(), std::forward<F>(f))->Unit(benchmark::kMicrosecond)->UseRealTime();
}

// Grouped by step and count, backends side by side.
const bool registered = [] {
  const std::vector<std::string> backends = availableBackends("pfslam");
  if (backends.empty()) return false;
  using Step = void (*)(benchmark::State&, const std::string&, int);
  const std::pair<std::string, Step> steps[] = {
      {kKernels[kMotion].name, benchMotion},
      {kKernels[kWeight].name, benchWeight},
      {kKernels[kDownload].name, benchDownload},
      {"resample-gather", [](benchmark::State& s, const std::string& b, int n) { benchResample(s, b, n, true); }},
      {"resample-shift", [](benchmark::State& s, const std::string& b, int n) { benchResample(s, b, n, false); }},
      {kKernels[kEstimate].name, benchEstimate},
  };
  for (const auto& [name, fn] : steps)
    for (int n : kCounts)
      for (const std::string& b : backends)
        add(fmt::format("pfslam/{}/{}/{}", name, b, n), [b, n, fn = fn](benchmark::State& s) { fn(s, b, n); });
  for (const std::string& b : backends) {
    add(fmt::format("pfslam/upload/{}/{}b", b, kBeams), [b](benchmark::State& s) { benchUpload(s, b); });
    add(fmt::format("pfslam/mapUpdate/{}/{}b", b, kBeams), [b](benchmark::State& s) { benchMapUpdate(s, b); });
    add(fmt::format("pfslam/regionUpload-region/{}", b), [b](benchmark::State& s) { benchRegionUpload(s, b, false); });
    add(fmt::format("pfslam/regionUpload-whole/{}", b), [b](benchmark::State& s) { benchRegionUpload(s, b, true); });
  }
  for (int n : kCounts)
    for (const std::string& b : backends)
      add(fmt::format("pfslam/cycle/{}/{}", b, n), [b, n](benchmark::State& s) { benchCycle(s, b, n); })
          ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace slamperf::pfslam
