// The particle filter's steps on the CUDA backend, each timed with the device's timer (CUDA events
// around the call, as the pipeline times them; manual time), at the sizes: 1,000, 10,000 and
// 100,000 particles, 180 beams.
//
//   cuda/pfslam/motion/<particles>
//   cuda/pfslam/upload/180                          the beams through pinned staging
//   cuda/pfslam/weight/<particles>/<map_read>       texture against global (cuda.map_read)
//   cuda/pfslam/download/<particles>                the log weights through pinned staging
//   cuda/pfslam/resample/<particles>/gather         ancestors up, gather, swap, log weights 0
//   cuda/pfslam/resample/<particles>/shift          no resampling: the log weights shifted
//   cuda/pfslam/estimate/<particles>                the sums in double, to the host
//   cuda/pfslam/regionUpload/<box>/<map_read>/<memory>  a 200x200-cell box against the whole map,
//                                                   from the host map page-locked (pinned: a run's)
//                                                   or pageable (the driver stages it)
//
// The map is the paper's size: 3000 x 3000 cells of 5 cm (150 m square, 36 MB of scores), a floor
// plan of 10 m rooms with 1 m doors, the count model (1 on a wall cell, else 0). The scan is 180
// beams over 360 degrees from inside a room, cast in that plan (every beam hits a wall); the
// particles are spread about that pose by 0.2 m and 0.1 rad, as after a cycle's motion, so that the
// weight kernel reads the map where a real filter does. Counters: particles_per_second and
// ns_per_particle; for the copies (upload, download, regionUpload) bytes_per_second and
// event_GB_per_s (the bytes over the summed event time); wall_us, the host's time for a call
// (the host's memcpy into the stages, the launch and, for download, estimate and regionUpload, the
// wait). A pinned host map is page-locked once (cudaHostRegister) before the timed calls, as a
// run's is. Only with a CUDA device.
#include <benchmark/benchmark.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench/counters.h"
#include "cuda/kfusion.h"
#include "cuda/pfslam.h"
#include "pfslam/kernels.h"
#include "pfslam/map.h"
#include "pfslam/math.h"

namespace slamperf::cuda {
namespace {

using Clock = std::chrono::steady_clock;
using namespace slamperf::pfslam;  // NOLINT: the set's kernels and types

constexpr int kBeams = 180;
constexpr int kMapCells = 3000;
constexpr float kResolution = 0.05f;
constexpr int kRoomCells = 200;          // 10 m
constexpr int kDoorCells = 20;           // 1 m, in the middle of every wall
const PfPose kRobot{-2.3f, 1.7f, 0.4f};  // inside the room around the map's centre

PfGrid benchGrid() {
  return {-0.5f * kMapCells * kResolution, -0.5f * kMapCells * kResolution, kResolution, kMapCells, kMapCells, 0.0f};
}

bool isWall(int x, int y) {
  const int rx = x % kRoomCells, ry = y % kRoomCells;
  const int half = kRoomCells / 2, door = kDoorCells / 2;
  const bool wallX = rx == 0 && std::abs(ry - half) >= door, wallY = ry == 0 && std::abs(rx - half) >= door;
  return wallX || wallY || x == kMapCells - 1 || y == kMapCells - 1;
}

// The floor plan's score map (count model, gain 1).
HostMap benchMap() {
  HostMap map;
  map.grid = benchGrid();
  const size_t cells = size_t(kMapCells) * kMapCells;
  map.logOdds.assign(cells, 0.0f);
  map.score.assign(cells, 0.0f);
  for (int y = 0; y < kMapCells; ++y)
    for (int x = 0; x < kMapCells; ++x)
      if (isWall(x, y))
        map.score[size_t(x) + size_t(kMapCells) * y] = 1.0f, map.logOdds[size_t(x) + size_t(kMapCells) * y] = 2.0f;
  return map;
}

// kBeams endpoints in the laser frame: each beam marched from kRobot in half-cell steps to its
// first wall cell (at most 40 m).
std::vector<float2> benchScan(const HostMap& map) {
  std::vector<float2> beams;
  for (int b = 0; b < kBeams; ++b) {
    const double angle = -M_PI + 2 * M_PI * b / kBeams;
    const double c = std::cos(kRobot.yaw + angle), s = std::sin(kRobot.yaw + angle);
    double range = 0.1;
    for (; range < 40; range += 0.5 * kResolution) {
      const int cell = pf_cellIndex(map.grid, float(kRobot.x + range * c), float(kRobot.y + range * s));
      if (cell < 0 || map.score[size_t(cell)] > 0) break;
    }
    beams.push_back({float(range * std::cos(angle)), float(range * std::sin(angle))});
  }
  return beams;
}

// n particles about kRobot (kernels.h's planes), log weights 0.
std::vector<float> benchParticles(int n) {
  std::mt19937 rng(12345);
  std::normal_distribution<float> xy(0, 0.2f), yaw(0, 0.1f);
  std::vector<float> p(3 * size_t(n));
  for (int i = 0; i < n; ++i) {
    p[size_t(i)] = kRobot.x + xy(rng);
    p[size_t(n) + size_t(i)] = kRobot.y + xy(rng);
    p[2 * size_t(n) + size_t(i)] = pf_wrapAngle(kRobot.yaw + yaw(rng));
  }
  return p;
}

// Systematic resampling's shape: sorted ancestors, some repeated, some left out.
std::vector<int> benchAncestors(int n) {
  std::mt19937 rng(54321);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> a(static_cast<size_t>(n));
  for (int& i : a) i = pick(rng);
  std::sort(a.begin(), a.end());
  return a;
}

const HostMap& sharedMap() {
  static const HostMap map = benchMap();
  return map;
}

// A backend with the bench's state on it: particles, log weights, the scan, the map's copy.
struct Filter {
  std::unique_ptr<Kernels> kernels;
  DeviceImage<float> particles, logWeight;
  DeviceImage<float2> beams;
  std::vector<float2> scan;
  HostMap map;  // a copy per filter: each holds its own page-locking (map.h's HostPin)
  std::unique_ptr<KernelTimer> timer;

  Filter(int n, PfMapRead read, bool pinned = true)
      : kernels(makePfSlamKernels(PfSlamOptions{"", read, pinned})), map(sharedMap()) {
    Device& d = kernels->device();
    particles = DeviceImage<float>(d, particlesSize(n));
    particles.upload(benchParticles(n).data());
    logWeight = DeviceImage<float>(d, {unsigned(n), 1});
    logWeight.upload(std::vector<float>(size_t(n), 0.0f).data());
    scan = benchScan(map);
    beams = DeviceImage<float2>(d, {unsigned(scan.size()), 1});
    kernels->upload(beams, scan.data(), int(scan.size()));
    kernels->regionUpload(map, {0, 0, map.grid.width, map.grid.height});
    d.synchronize();
    timer = d.makeTimer(kKernelCount, TimingMode::events);
  }
};

// Times `call` as `kernel` with the device's events; `bytes` per call, when copies, for the rates.
template <class F>
void timed(benchmark::State& state, Filter& f, Kernel kernel, int particles, double bytes, F&& call) {
  for (int i = 0; i < 3; ++i) call();  // warm-up: first launches, stages and copies allocated
  f.kernels->device().synchronize();
  std::vector<double> ms;
  std::vector<int> calls;
  double wallUs = 0, eventMs = 0;
  for (auto _ : state) {
    const Clock::time_point start = Clock::now();
    f.timer->begin(kernel);
    call();
    f.timer->end(kernel);
    wallUs += std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    f.timer->collect(ms, calls);
    eventMs += ms[kernel];
    state.SetIterationTime(ms[kernel] * 1e-3);
  }
  if (particles > 0) {
    bench::reportRates(state, "cuda", "particle", double(particles), bytes);
  } else {
    state.SetLabel("cuda");
    state.SetBytesProcessed(int64_t(bytes * double(state.iterations())));
  }
  state.counters["wall_us"] = wallUs / double(state.iterations());
  if (bytes > 0) state.counters["event_GB_per_s"] = bytes * double(state.iterations()) / (eventMs * 1e-3) * 1e-9;
}

void benchStep(benchmark::State& state, Kernel kernel, int n, PfMapRead read, bool gather) {
  Filter f(n, read);
  Kernels& k = *f.kernels;
  const PfMotion motion{0.05f, 0.01f, 0.02f, 0.01f, 0.005f};
  std::vector<float> host(static_cast<size_t>(n));
  const std::vector<int> ancestors = benchAncestors(n);
  unsigned cycle = 0;
  switch (kernel) {
    case kMotion:
      // Alternating forwards and back, so that the particles stay about kRobot.
      timed(state, f, kernel, n, 0, [&] {
        PfMotion m = motion;
        if (cycle % 2) m.dx = -m.dx, m.dy = -m.dy, m.dyaw = -m.dyaw;
        k.motion(f.particles, m, {{1u, 0u}}, cycle++);
      });
      break;
    case kUpload:
      timed(state, f, kernel, 0, sizeof(float2) * f.scan.size(),
            [&] { k.upload(f.beams, f.scan.data(), int(f.scan.size())); });
      break;
    case kWeight:
      timed(state, f, kernel, n, 0,
            [&] { k.weight(f.logWeight, f.particles, f.beams, int(f.scan.size()), f.map.grid); });
      break;
    case kDownload:
      timed(state, f, kernel, n, sizeof(float) * size_t(n), [&] { k.download(host.data(), f.logWeight); });
      break;
    case kResample:
      if (gather)
        timed(state, f, kernel, n, 0, [&] { k.resample(f.particles, f.logWeight, &ancestors, 0.0f); });
      else
        timed(state, f, kernel, n, 0, [&] { k.resample(f.particles, f.logWeight, nullptr, 0.0f); });
      break;
    case kEstimate:
      timed(state, f, kernel, n, 0, [&] { benchmark::DoNotOptimize(k.estimate(f.particles, f.logWeight)); });
      break;
    default:
      state.SkipWithError("not a step of this benchmark");
  }
}

// A changed box of `cells` x `cells` about the robot (as a cycle's mapUpdate returns), or the whole
// map (cells = 0: map.upload=whole).
void benchRegionUpload(benchmark::State& state, int cells, PfMapRead read, bool pinned) {
  Filter f(1000, read, pinned);
  const int cx = pf_cellIndex(f.map.grid, kRobot.x, kRobot.y) % kMapCells;
  const int cy = pf_cellIndex(f.map.grid, kRobot.x, kRobot.y) / kMapCells;
  const CellBox box = cells == 0
                          ? CellBox{0, 0, kMapCells, kMapCells}
                          : CellBox{cx - cells / 2, cy - cells / 2, cx + cells - cells / 2, cy + cells - cells / 2};
  const double bytes = sizeof(float) * double(box.x1 - box.x0) * double(box.y1 - box.y0);
  timed(state, f, kRegionUpload, 0, bytes, [&] { f.kernels->regionUpload(f.map, box); });
  state.counters["cells"] = double(box.x1 - box.x0) * double(box.y1 - box.y0);
}

const char* nameOf(PfMapRead read) { return kPfMapReadNames[int(read)]; }

const bool registered = [] {
  if (!status().available) return false;  // nothing to measure
  const auto add = [](const std::string& name, auto&& f) {
    benchmark::RegisterBenchmark(name.c_str(), f)->Unit(benchmark::kMicrosecond)->UseManualTime();
  };
  for (const int n : {1000, 10000, 100000}) {
    add(fmt::format("cuda/pfslam/motion/{}", n),
        [=](benchmark::State& s) { benchStep(s, kMotion, n, PfMapRead::texture, false); });
    for (const PfMapRead read : {PfMapRead::texture, PfMapRead::global})
      add(fmt::format("cuda/pfslam/weight/{}/{}", n, nameOf(read)),
          [=](benchmark::State& s) { benchStep(s, kWeight, n, read, false); });
    add(fmt::format("cuda/pfslam/download/{}", n),
        [=](benchmark::State& s) { benchStep(s, kDownload, n, PfMapRead::texture, false); });
    add(fmt::format("cuda/pfslam/resample/{}/gather", n),
        [=](benchmark::State& s) { benchStep(s, kResample, n, PfMapRead::texture, true); });
    add(fmt::format("cuda/pfslam/resample/{}/shift", n),
        [=](benchmark::State& s) { benchStep(s, kResample, n, PfMapRead::texture, false); });
    add(fmt::format("cuda/pfslam/estimate/{}", n),
        [=](benchmark::State& s) { benchStep(s, kEstimate, n, PfMapRead::texture, false); });
  }
  add(fmt::format("cuda/pfslam/upload/{}", kBeams),
      [](benchmark::State& s) { benchStep(s, kUpload, 1000, PfMapRead::texture, false); });
  for (const PfMapRead read : {PfMapRead::texture, PfMapRead::global})
    for (const bool pinned : {true, false}) {
      const char* memory = pinned ? "pinned" : "pageable";
      add(fmt::format("cuda/pfslam/regionUpload/200x200/{}/{}", nameOf(read), memory),
          [=](benchmark::State& s) { benchRegionUpload(s, 200, read, pinned); });
      add(fmt::format("cuda/pfslam/regionUpload/{}x{}/{}/{}", kMapCells, kMapCells, nameOf(read), memory),
          [=](benchmark::State& s) { benchRegionUpload(s, 0, read, pinned); });
    }
  return true;
}();

}  // namespace
}  // namespace slamperf::cuda

#endif  // SLAMPERF_HAVE_CUDA
