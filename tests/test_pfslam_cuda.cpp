// The particle filter on the CUDA backend: the kernel suite (pfslam_kernel_suite.h) for both
// cuda.map_read modes, and, beyond it, against math.h's per-particle functions looped on the host
// (what the cpp backend runs) and against the cpp backend itself, on seeded random inputs: motion,
// weight (both cuda.map_read modes) and resample give the same bits; estimate's double sums are
// within a stated tolerance, and the same bits on a rerun; regionUpload copies the box it is given
// (and all of a fresh copy), so that weight then scores the host map's cells; weight without a map
// on the device, or with a grid of another size, is an error; a host map freed and another made in
// its memory is copied from afresh; the pipeline on the synthetic office runs as on cpp. Without a CUDA device every
// test that needs one skips, saying why ("no CUDA device: ...").
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <iterator>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "cuda/kfusion.h"
#include "cuda/pfslam.h"
#include "datasets/laser.h"
#include "device_skips.h"
#include "pfslam/kernels.h"
#include "pfslam/map.h"
#include "pfslam/math.h"
#include "pfslam/params.h"
#include "pfslam/pipeline.h"
#include "pfslam_kernel_suite.h"
#include "registry.h"
#include "testing/compare.h"
#include "testing/device_buffers.h"
#include "testing/fixtures.h"
#include "testing/pfslam_inputs.h"

namespace slamperf::cuda {
// The map read by its name in gtest's messages (found by argument-dependent lookup).
void PrintTo(PfMapRead read, std::ostream* os) { *os << kPfMapReadNames[int(read)]; }
}  // namespace slamperf::cuda

namespace slamperf::pfslam {
namespace {

using namespace slamperf::pfslamtest;  // NOLINT: the generators are the tests' vocabulary
using cuda::PfMapRead;

const char* nameOf(PfMapRead r) { return cuda::kPfMapReadNames[int(r)]; }

std::unique_ptr<Kernels> cudaKernels(PfMapRead read = cuda::PfSlamOptions{}.mapRead) {
  return cuda::makePfSlamKernels(cuda::PfSlamOptions{"", read});
}

::testing::AssertionResult sameBits(const std::vector<float>& expected, const std::vector<float>& actual,
                                    const std::string& reference = "host") {
  return testkit::sameBits(expected, actual, 0, "cuda", false, 0, reference);
}

// ---- the kernel suite, for both reads of the score map ----------------------------------------------------

INSTANTIATE_TEST_SUITE_P(Cuda, PfSlamKernels,
                         ::testing::Values("cuda,cuda.map_read=texture", "cuda,cuda.map_read=global"), kernelSuiteName);

// ---- parameters (no device needed) -------------------------------------------------------------------

// The registry declares cuda.map_read without CUDA's headers, so it restates the choices: they must
// be the enum's, in order, with PfSlamOptions' default as the default.
TEST(PfSlamCudaParams, MapReadChoicesAreTheEnumsWithTheOptionsDefault) {
  const ParamSet params(backendParamSpecs("pfslam"));
  const auto spec = std::find_if(params.specs().begin(), params.specs().end(),
                                 [](const ParamSpec& s) { return s.name == "cuda.map_read"; });
  ASSERT_NE(spec, params.specs().end());
  EXPECT_EQ(spec->choices,
            std::vector<std::string>(std::begin(cuda::kPfMapReadNames), std::end(cuda::kPfMapReadNames)));
  EXPECT_EQ(params.choice("cuda.map_read"), nameOf(cuda::PfSlamOptions{}.mapRead));
}

// The kernels exist exact only: asking for FMA contraction is an error, before any device is looked for.
TEST(PfSlamCudaParams, FusedMultiplyAddIsRefused) {
  ParamSet params(backendParamSpecs("pfslam"));
  params.set("cuda.fmad", "true", "test");
  try {
    cuda::makePfSlamKernels(params);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cuda.fmad"), std::string::npos) << e.what();
  }
}

TEST(PfSlamCudaParams, WithoutADeviceTheRegistrySaysWhy) {
  const BackendStatus s = cuda::status();
  if (s.available) GTEST_SKIP() << "there is a CUDA device: " << s.detail;
  std::string why;
  EXPECT_FALSE(canRun("pfslam", "cuda", &why));
  EXPECT_NE(why.find("no CUDA device"), std::string::npos) << why;
}

// ---- inputs ----------------------------------------------------------------------------------------------

// A grid of w x h cells whose origin and resolution are not round.
PfGrid gridOf(Rng& rng, int w, int h) {
  return {float(uniform(rng, -6, -4)), float(uniform(rng, -5, -3)), float(uniform(rng, 0.04, 0.06)), w, h,
          float(uniform(rng, -3, -1))};
}

HostMap randomMap(Rng& rng, int w, int h) {
  HostMap map;
  map.grid = gridOf(rng, w, h);
  map.logOdds.assign(size_t(w) * size_t(h), 0.0f);
  map.score = randomScores(rng, map.grid);
  return map;
}

// randomParticles, with yaws at both ends of [-pi, pi) too.
std::vector<float> particlesOver(Rng& rng, const PfGrid& g, int n) {
  std::vector<float> p = randomParticles(rng, n, g);
  if (n > 2) p[2 * size_t(n)] = -PF_PI, p[2 * size_t(n) + 1] = 3.14159f;
  return p;
}

// ---- the reference: math.h's functions looped on the host, as the cpp backend loops them --------------

std::vector<float> referenceMotion(std::vector<float> p, const PfMotion& m, PhiloxKey key, unsigned cycle) {
  const int n = int(p.size() / 3);
  for (int i = 0; i < n; ++i)
    pf_storeParticle(p.data(), n, i, pf_moveParticle(pf_loadParticle(p.data(), n, i), m, key, unsigned(i), cycle));
  return p;
}

std::vector<float> referenceWeight(std::vector<float> logWeight, const std::vector<float>& p,
                                   const std::vector<float2>& beams, const std::vector<float>& score, const PfGrid& g) {
  const int n = int(logWeight.size());
  for (int i = 0; i < n; ++i)
    logWeight[size_t(i)] +=
        pf_scanScore(pf_loadParticle(p.data(), n, i), beams.data(), int(beams.size()), score.data(), g);
  return logWeight;
}

// The estimate's sums in long double, in order, and the sums of their terms' magnitudes.
struct ReferenceSums {
  std::array<double, 5> sums, magnitude;
};
ReferenceSums referenceEstimate(const std::vector<float>& p, const std::vector<float>& logWeight) {
  const int n = int(logWeight.size());
  long double s[5] = {}, m[5] = {};
  for (int i = 0; i < n; ++i) {
    const PfPose q = pf_loadParticle(p.data(), n, i);
    const double w = std::exp(double(logWeight[size_t(i)]));
    const float2 cs = pf_sincos(q.yaw);
    const double t[5] = {w, w * q.x, w * q.y, w * cs.x, w * cs.y};
    for (int k = 0; k < 5; ++k) s[k] += t[k], m[k] += std::fabs(t[k]);
  }
  ReferenceSums r;
  for (int k = 0; k < 5; ++k) r.sums[size_t(k)] = double(s[k]), r.magnitude[size_t(k)] = double(m[k]);
  return r;
}

// ---- the filter's buffers on a backend ----------------------------------------------------------------

struct Buffers {
  DeviceImage<float> particles, logWeight;
  DeviceImage<float2> beams;
};

Buffers upload(Kernels& k, const std::vector<float>& particles, const std::vector<float>& logWeight,
               const std::vector<float2>& beams) {
  const int n = int(logWeight.size());
  Buffers b;
  b.particles = testkit::uploaded(k, particles, particlesSize(n));
  b.logWeight = testkit::uploaded(k, logWeight, {unsigned(n), 1});
  b.beams = DeviceImage<float2>(k.device(), {unsigned(std::max<size_t>(beams.size(), 1)), 1});
  k.upload(b.beams, beams.data(), int(beams.size()));
  return b;
}

std::vector<float> downloadWeights(Kernels& k, const DeviceImage<float>& logWeight) {
  std::vector<float> w(logWeight.count());
  k.download(w.data(), logWeight);
  return w;
}

const CellBox wholeOf(const HostMap& map) { return {0, 0, map.grid.width, map.grid.height}; }

class PfSlamCuda : public testkit::SeededTest {};

// 1, 255, 4097: fewer than a block, one short of one, one past sixteen.
constexpr int kCounts[] = {1, 255, 4097};

// ---- motion, weight, resample: the reference's bits -------------------------------------------------------

TEST_F(PfSlamCuda, MotionGivesTheReferencesBits) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const PfGrid g = gridOf(rng_, 50, 40);
  for (const int n : kCounts) {
    SCOPED_TRACE(fmt::format("{} particles", n));
    std::vector<float> expected = particlesOver(rng_, g, n);
    Buffers b = upload(*k, expected, std::vector<float>(size_t(n), 0.0f), {});
    const PhiloxKey key{{unsigned(rng_()), unsigned(rng_())}};
    // Three cycles, one of them a turn of more than pi (the yaw wraps) and one with no noise.
    const PfMotion motions[] = {
        {0.1f, -0.02f, 0.05f, 0.02f, 0.01f}, {-0.3f, 0.2f, 3.5f, 0.05f, 0.3f}, {0.2f, 0, 0, 0, 0}};
    for (unsigned cycle = 0; cycle < 3; ++cycle) {
      k->motion(b.particles, motions[cycle], key, cycle + 7);
      expected = referenceMotion(expected, motions[cycle], key, cycle + 7);
      EXPECT_TRUE(sameBits(expected, b.particles.download())) << "cycle " << cycle;
    }
  }
}

class PfSlamCudaMapRead : public testkit::Seeded<::testing::TestWithParam<PfMapRead>> {};

// 180 beams (the issue's) and 1 and 0; a grid of 333 x 211 cells (no multiple of anything), with
// particles about it and beams that end outside.
TEST_P(PfSlamCudaMapRead, WeightGivesTheReferencesBits) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels(GetParam());
  const HostMap map = randomMap(rng_, 333, 211);
  k->regionUpload(map, wholeOf(map));
  for (const int n : kCounts)
    for (const int beams : {180, 1, 0}) {
      SCOPED_TRACE(fmt::format("{} particles, {} beams, map read {}", n, beams, nameOf(GetParam())));
      const std::vector<float> particles = particlesOver(rng_, map.grid, n), logWeight = randomLogWeights(rng_, n);
      const std::vector<float2> scan = randomBeams(rng_, beams);
      Buffers b = upload(*k, particles, logWeight, scan);
      k->weight(b.logWeight, b.particles, b.beams, beams, map.grid);
      const std::vector<float> expected = referenceWeight(logWeight, particles, scan, map.score, map.grid);
      EXPECT_TRUE(sameBits(expected, downloadWeights(*k, b.logWeight)));
      if (beams == 180 && n > 1) {
        EXPECT_NE(expected, logWeight) << "the scans should score something";
      }
    }
}

// regionUpload copies the box it is given and nothing else: cells changed on the host inside the box
// score their new values, cells changed outside it their old ones (the device's copy), until an
// upload of the whole map.
TEST_P(PfSlamCudaMapRead, RegionUploadCopiesItsBoxThenWeightReadsIt) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels(GetParam());
  HostMap map = randomMap(rng_, 160, 120);
  k->regionUpload(map, {10, 10, 20, 20});  // a fresh copy takes the whole map, whatever the box
  const int n = 4097;
  const std::vector<float> particles = particlesOver(rng_, map.grid, n), logWeight = randomLogWeights(rng_, n);
  const std::vector<float2> scan = randomBeams(rng_, 180);
  const auto scored = [&](const std::vector<float>& score) {
    return referenceWeight(logWeight, particles, scan, score, map.grid);
  };
  const auto weighed = [&] {
    Buffers b = upload(*k, particles, logWeight, scan);
    k->weight(b.logWeight, b.particles, b.beams, int(scan.size()), map.grid);
    return downloadWeights(*k, b.logWeight);
  };
  EXPECT_TRUE(sameBits(scored(map.score), weighed())) << "the fresh copy";

  const std::vector<float> before = map.score;
  const std::vector<float> changed = randomScores(rng_, map.grid);
  const CellBox box{uniformInt(rng_, 0, 40), uniformInt(rng_, 0, 30), uniformInt(rng_, 90, 160),
                    uniformInt(rng_, 60, 120)};
  SCOPED_TRACE(fmt::format("box [{}, {}) x [{}, {}), map read {}", box.x0, box.x1, box.y0, box.y1, nameOf(GetParam())));
  map.score = changed;  // every cell, inside the box and out (the same memory: the vector keeps its size)
  std::vector<float> device = before;  // what the device's copy should hold after the box's upload
  for (int y = box.y0; y < box.y1; ++y)
    for (int x = box.x0; x < box.x1; ++x)
      device[size_t(x) + size_t(map.grid.width) * y] = changed[size_t(x) + size_t(map.grid.width) * y];
  k->regionUpload(map, box);
  const std::vector<float> boxOnly = weighed();
  EXPECT_TRUE(sameBits(scored(device), boxOnly)) << "after the box";
  EXPECT_FALSE(sameBits(scored(changed), boxOnly)) << "the cells outside the box should still be the old ones";

  k->regionUpload(map, {5, 5, 5, 9});  // empty: nothing
  EXPECT_TRUE(sameBits(scored(device), weighed())) << "after an empty box";
  k->regionUpload(map, wholeOf(map));
  EXPECT_TRUE(sameBits(scored(changed), weighed())) << "after the whole map";
}

// The host map's memory is page-locked once and the hold goes with the map: a map freed and another
// allocated (likely at the same address) is copied from its own pages, and copies of a map hold their
// own. A map of another size gets a fresh device copy. And the same from pageable memory
// (PfSlamOptions::pinHostMap false: the driver stages the copies).
TEST_P(PfSlamCudaMapRead, EachHostMapIsCopiedFromItsOwnMemory) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const int n = 1000;
  const std::vector<float2> scan = randomBeams(rng_, 180);
  for (const bool pinned : {true, false}) {
    const auto k = cuda::makePfSlamKernels({"", GetParam(), pinned});
    for (const int w : {400, 400, 401}) {  // 400 x 300 x 4 bytes: large enough for its own mmap
      SCOPED_TRACE(fmt::format("a map {} cells wide, {}", w, pinned ? "page-locked" : "pageable"));
      HostMap map = randomMap(rng_, w, 300);
      map.grid = PfGrid{-8, -6, 0.05f, w, 300, -1};
      const HostMap copy = map;
      for (const HostMap* m : {static_cast<const HostMap*>(&map), &copy}) {
        k->regionUpload(*m, wholeOf(*m));
        const std::vector<float> particles = particlesOver(rng_, m->grid, n), logWeight = randomLogWeights(rng_, n);
        Buffers b = upload(*k, particles, logWeight, scan);
        k->weight(b.logWeight, b.particles, b.beams, int(scan.size()), m->grid);
        EXPECT_TRUE(
            sameBits(referenceWeight(logWeight, particles, scan, m->score, m->grid), downloadWeights(*k, b.logWeight)));
      }
    }
  }
}

TEST_P(PfSlamCudaMapRead, WeightNeedsTheGridsMapOnTheDevice) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels(GetParam());
  const HostMap map = randomMap(rng_, 64, 48);
  const int n = 10;
  Buffers b = upload(*k, particlesOver(rng_, map.grid, n), randomLogWeights(rng_, n), randomBeams(rng_, 5));
  const auto expectError = [&](const PfGrid& g, const char* says) {
    try {
      k->weight(b.logWeight, b.particles, b.beams, 5, g);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("weight"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  expectError(map.grid, "regionUpload");
  k->regionUpload(map, wholeOf(map));
  PfGrid other = map.grid;
  other.width = 65;
  expectError(other, "64x48");
  k->weight(b.logWeight, b.particles, b.beams, 5, map.grid);  // the map's own grid
}

// ---- the pipeline ----------------------------------------------------------------------------------------

constexpr size_t kPipelineScans = 20;

struct PipelineRun {
  std::vector<PlanarPose> poses;
  std::vector<CycleStatus> status;
};

// The pipeline at the set's defaults (1000 particles, 180 beams, the likelihood field) but for
// `upload`, over the first scans of the synthetic office.
PipelineRun runPipeline(Kernels& kernels, const char* upload) {
  const auto data = openLaserDataset(fmt::format("synthetic:office,scans={}", kPipelineScans));
  ParamSet params(paramSpecs());
  params.set("map.upload", upload, "test");
  params.set("map.size", "40", "test");
  const LaserGeometry& g = data->geometry();
  const std::unique_ptr<KernelTimer> timer = kernels.device().makeTimer(kKernelCount, TimingMode::events);
  Pipeline pipeline(kernels, fromParams(params), {int(g.beams), g.angleMin, g.angleStep, g.maxRange}, *timer);
  PipelineRun run;
  LaserFrame frame;
  std::vector<double> ms;
  std::vector<int> calls;
  while (data->next(frame)) {
    run.status.push_back(
        pipeline.processScan({frame.ranges.data(), {frame.odometry.x, frame.odometry.y, frame.odometry.yaw}}));
    timer->collect(ms, calls);
    for (int k = 0; k < kKernelCount; ++k) {
      EXPECT_EQ(calls[size_t(k)], 1) << kKernels[size_t(k)].name << " timed once a cycle";
      EXPECT_GE(ms[size_t(k)], 0.0) << kKernels[size_t(k)].name;
    }
    run.poses.push_back(pipeline.pose());
  }
  return run;
}

// Every step but the estimate gives cpp's bits, and the estimate's sums differ in their last bits
// at most, which moves the double pose by about 1e-15 m; the map update takes the pose as float,
// which rounds both to the same float unless one lies within that of a rounding boundary (a chance
// of about 1e-8 a cycle). So the two runs are the same filter, and their poses agree to 1e-4 (a
// cycle whose float pose did differ would move later estimates by about a cell, 5 cm). A failure
// here that the kernel tests do not show is in the order of the steps' copies (a stage rewritten
// before its copy ran). Both map reads; region and whole uploads (map.upload), against one cpp run
// (whose copy of the map is the host's either way).
TEST_P(PfSlamCudaMapRead, SyntheticOfficeRunsAsOnCpp) {
  SKIP_WITHOUT_CUDA_DEVICE();
  static const PipelineRun reference = [] {
    const auto cpp = makeKernels<Kernels>("pfslam", "cpp", ParamSet(backendParamSpecs("pfslam")));
    return runPipeline(*cpp, "region");
  }();
  ASSERT_EQ(reference.poses.size(), kPipelineScans);
  EXPECT_TRUE(std::any_of(reference.status.begin(), reference.status.end(), [](const CycleStatus& s) {
    return s.resampled;
  })) << "no cycle resampled: the gather goes untested here";
  const auto cuda = cudaKernels(GetParam());
  for (const char* upload : {"region", "whole"}) {
    SCOPED_TRACE(fmt::format("map.upload={}, cuda.map_read={}", upload, nameOf(GetParam())));
    const PipelineRun run = runPipeline(*cuda, upload);
    ASSERT_EQ(run.poses.size(), reference.poses.size());
    for (size_t c = 0; c < run.poses.size(); ++c) {
      SCOPED_TRACE(fmt::format("cycle {}", c));
      EXPECT_NEAR(run.poses[c].x, reference.poses[c].x, 1e-4);
      EXPECT_NEAR(run.poses[c].y, reference.poses[c].y, 1e-4);
      EXPECT_NEAR(run.poses[c].yaw, reference.poses[c].yaw, 1e-4);
      EXPECT_EQ(run.status[c].resampled, reference.status[c].resampled);
      EXPECT_EQ(run.status[c].changedCells, reference.status[c].changedCells);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(MapRead, PfSlamCudaMapRead, ::testing::Values(PfMapRead::texture, PfMapRead::global),
                         [](const auto& info) { return std::string(nameOf(info.param)); });

// Resampling with ancestors gathers the particles (the buffer's memory swapped with the backend's
// scratch: repeated, it must keep giving the right particles) and zeroes the log weights; without,
// it lowers them by the shift.
TEST_F(PfSlamCuda, ResampleGathersOrShiftsAsTheReference) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const PfGrid g = gridOf(rng_, 50, 40);
  for (const int n : kCounts) {
    SCOPED_TRACE(fmt::format("{} particles", n));
    std::vector<float> particles = particlesOver(rng_, g, n), logWeight = randomLogWeights(rng_, n);
    Buffers b = upload(*k, particles, logWeight, {});
    for (int round = 0; round < 3; ++round) {
      const std::vector<int> ancestors = randomAncestors(rng_, n);
      k->resample(b.particles, b.logWeight, &ancestors, 0.0f);
      std::vector<float> gathered(particles.size());
      for (int i = 0; i < n; ++i)
        pf_storeParticle(gathered.data(), n, i, pf_loadParticle(particles.data(), n, ancestors[size_t(i)]));
      particles = gathered;
      EXPECT_TRUE(sameBits(particles, b.particles.download())) << "round " << round;
      EXPECT_TRUE(sameBits(std::vector<float>(size_t(n), 0.0f), downloadWeights(*k, b.logWeight))) << "round " << round;
    }
    logWeight = randomLogWeights(rng_, n);
    b.logWeight.upload(logWeight.data());
    const float shift = *std::max_element(logWeight.begin(), logWeight.end());
    k->resample(b.particles, b.logWeight, nullptr, shift);
    for (float& w : logWeight) w -= shift;
    EXPECT_TRUE(sameBits(logWeight, downloadWeights(*k, b.logWeight)));
    EXPECT_TRUE(sameBits(particles, b.particles.download())) << "a shift leaves the particles";
  }
}

// ---- estimate: within tolerance ---------------------------------------------------------------------------
//
// The device adds the same double terms (w = exp(logWeight), in double; cos and sin from pf_sincos)
// in its own order: per thread a grid stride, then trees (a warp's shuffles, the block's warps, the
// blocks in order). A double sum of L terms in any order lies within about L eps sum|t| of the exact
// one (eps = 1.1e-16); CUDA's exp is within 1 ulp of the correctly rounded one, as glibc's is. With
// at most 1e6 particles that is 1e-10 of sum|t| at worst: the stated tolerance is 1e-9 of sum|t|
// (relative to sum|t|, not to the sum, because the x, y, cos and sin sums may cancel). The same n
// gives the same launch shape and so the same bits on a rerun.
constexpr double kEstimateTolerance = 1e-9;

TEST_F(PfSlamCuda, EstimateIsWithinToleranceOfTheSumsAndRepeats) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const auto k = cudaKernels();
  const PfGrid g = gridOf(rng_, 50, 40);
  for (const int n : {1, 255, 4097, 1000000}) {
    SCOPED_TRACE(fmt::format("{} particles", n));
    const std::vector<float> particles = particlesOver(rng_, g, n), logWeight = randomLogWeights(rng_, n);
    Buffers b = upload(*k, particles, logWeight, {});
    const EstimateSums first = k->estimate(b.particles, b.logWeight), second = k->estimate(b.particles, b.logWeight);
    const ReferenceSums expected = referenceEstimate(particles, logWeight);
    for (size_t s = 0; s < first.size(); ++s)
      EXPECT_NEAR(first[s], expected.sums[s], kEstimateTolerance * expected.magnitude[s]) << "sum " << s;
    EXPECT_EQ(std::memcmp(first.data(), second.data(), sizeof first), 0) << "a rerun";
  }
}

// ---- against the cpp backend ---------------------------------------------------------------------------

// One cycle's steps on cpp and on cuda from the same inputs: motion, upload, weight, download,
// resample (both ways), estimate, after regionUpload of a box.
TEST_P(PfSlamCudaMapRead, OneCycleOfStepsGivesCppsResults) {
  SKIP_WITHOUT_CUDA_DEVICE();
  std::string why;
  if (!canRun("pfslam", "cpp", &why)) GTEST_SKIP() << why;
  ParamSet params(backendParamSpecs("pfslam"));
  const auto cpp = makeKernels<Kernels>("pfslam", "cpp", params);
  params.set("cuda.map_read", nameOf(GetParam()), "test");
  const auto cuda = makeKernels<Kernels>("pfslam", "cuda", params);
  HostMap map = randomMap(rng_, 257, 190);
  const int n = 10000;
  const std::vector<float> particles = particlesOver(rng_, map.grid, n), logWeight = randomLogWeights(rng_, n);
  const std::vector<float2> scan = randomBeams(rng_, 180);
  Buffers on[2];
  Kernels* k[2] = {cpp.get(), cuda.get()};
  for (int b = 0; b < 2; ++b) {
    k[b]->regionUpload(map, wholeOf(map));
    on[b] = upload(*k[b], particles, logWeight, scan);
  }
  const std::vector<float> changed = randomScores(rng_, map.grid);
  std::copy(changed.begin(), changed.end(), map.score.begin());
  const CellBox box{30, 40, 200, 150};
  const PhiloxKey key{{unsigned(rng_()), 0u}};
  std::vector<float> weights[2];
  EstimateSums sums[2];
  for (int b = 0; b < 2; ++b) {
    k[b]->regionUpload(map, box);
    k[b]->motion(on[b].particles, {0.1f, 0.02f, -0.04f, 0.03f, 0.02f}, key, 3);
    k[b]->weight(on[b].logWeight, on[b].particles, on[b].beams, int(scan.size()), map.grid);
    weights[b] = downloadWeights(*k[b], on[b].logWeight);
  }
  EXPECT_TRUE(sameBits(on[0].particles.download(), on[1].particles.download(), "cpp")) << "motion";
  EXPECT_TRUE(sameBits(weights[0], weights[1], "cpp")) << "weight";
  const float shift = *std::max_element(weights[0].begin(), weights[0].end());
  for (int b = 0; b < 2; ++b) {
    k[b]->resample(on[b].particles, on[b].logWeight, nullptr, shift);
    sums[b] = k[b]->estimate(on[b].particles, on[b].logWeight);
  }
  EXPECT_TRUE(sameBits(downloadWeights(*cpp, on[0].logWeight), downloadWeights(*cuda, on[1].logWeight), "cpp"))
      << "resample (shift)";
  const ReferenceSums magnitude = referenceEstimate(on[0].particles.download(), downloadWeights(*cpp, on[0].logWeight));
  for (size_t s = 0; s < sums[0].size(); ++s)
    EXPECT_NEAR(sums[1][s], sums[0][s], kEstimateTolerance * magnitude.magnitude[s]) << "estimate sum " << s;
  const std::vector<int> ancestors = randomAncestors(rng_, n);
  for (int b = 0; b < 2; ++b) k[b]->resample(on[b].particles, on[b].logWeight, &ancestors, 0.0f);
  EXPECT_TRUE(sameBits(on[0].particles.download(), on[1].particles.download(), "cpp")) << "resample (gather)";
  EXPECT_TRUE(sameBits(downloadWeights(*cpp, on[0].logWeight), downloadWeights(*cuda, on[1].logWeight), "cpp"));
}

}  // namespace
}  // namespace slamperf::pfslam

#endif  // SLAMPERF_HAVE_CUDA
