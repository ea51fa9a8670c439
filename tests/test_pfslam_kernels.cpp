// The particle filter's kernel suite (pfslam_kernel_suite.h), instantiated here for the CPU
// backends, openmp at other thread counts and schedules too (which must not change a bit).
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cpp/pfslam.h"
#include "pfslam/kernels.h"
#include "pfslam/map.h"
#include "pfslam/math.h"
#include "pfslam_kernel_suite.h"
#include "registry.h"
#include "testing/compare.h"
#include "testing/device_buffers.h"
#include "testing/pfslam_inputs.h"

namespace slamperf::pfslam {

using namespace slamperf::pfslamtest;  // NOLINT: the generators are the tests' vocabulary

std::string PfSlamKernels::backend() const { return GetParam().substr(0, GetParam().find(',')); }

void PfSlamKernels::SetUp() {
  if (const std::optional<std::string> why = unavailableReason(kernelSet(), backend())) GTEST_SKIP() << *why;
  ParamSet params(backendParamSpecs(kernelSet()));
  for (size_t start = GetParam().find(','); start != std::string::npos;) {
    const size_t end = GetParam().find(',', start + 1);
    const std::string item = GetParam().substr(start + 1, end - start - 1);
    params.set(item.substr(0, item.find('=')), item.substr(item.find('=') + 1), "the suite's parameter");
    start = end;
  }
  kernels_ = makeKernels<Kernels>(kernelSet(), backend(), params);
}

std::string kernelSuiteName(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = info.param;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

namespace {

// Odd counts, so that no loop can assume whole blocks or warps.
constexpr int kParticles = 1013;
constexpr int kBeams = 181;

DeviceImage<float> uploadedParticles(Kernels& k, const std::vector<float>& planes) {
  return uploaded(k, planes, particlesSize(int(planes.size() / 3)));
}
DeviceImage<float> uploadedRow(Kernels& k, const std::vector<float>& values) {
  return uploaded(k, values, {unsigned(values.size()), 1u});
}

TEST_P(PfSlamKernels, MotionMovesEveryParticle) {
  const PfGrid g = randomGrid();
  const std::vector<float> before = randomParticles(rng_, kParticles, g);
  const PfMotion m{float(uniform(rng_, -0.3, 0.3)), float(uniform(rng_, -0.1, 0.1)), float(uniform(rng_, -0.4, 0.4)),
                   0.02f, 0.01f};
  const PhiloxKey key = random::philox_key(unsigned(seed_), unsigned(seed_ >> 32));
  const unsigned cycle = unsigned(uniformInt(rng_, 0, 100000));
  std::vector<float> expected = before;
  for (int i = 0; i < kParticles; ++i)
    pf_storeParticle(expected.data(), kParticles, i,
                     pf_moveParticle(pf_loadParticle(before.data(), kParticles, i), m, key, unsigned(i), cycle));
  DeviceImage<float> particles = uploadedParticles(*kernels_, before);
  kernels_->motion(particles, m, key, cycle);
  EXPECT_TRUE(sameBits(expected, particles.download(), kParticles, GetParam(), false, 0, "math.h"));
}

TEST_P(PfSlamKernels, UploadCopiesTheBeams) {
  const std::vector<float2> host = randomBeams(rng_, kBeams);
  DeviceImage<float2> beams = poisoned<float2>(*kernels_, {kBeams + 19, 1}, kBackendPoison);
  kernels_->upload(beams, host.data(), kBeams);
  const std::vector<float2> out = beams.download();
  EXPECT_EQ(std::memcmp(out.data(), host.data(), sizeof(float2) * kBeams), 0);
  for (size_t i = kBeams; i < out.size(); ++i) EXPECT_TRUE(isPoison(out[i], kBackendPoison)) << "beam " << i;
}

TEST_P(PfSlamKernels, WeightAddsTheScanScore) {
  const PfGrid g = randomGrid(-1.7f);
  HostMap map{g, std::vector<float>(size_t(g.width) * g.height, 0.0f), randomScores(rng_, g)};
  const std::vector<float> particles = randomParticles(rng_, kParticles, g);
  const std::vector<float2> beams = randomBeams(rng_, kBeams);
  const std::vector<float> before = randomLogWeights(rng_, kParticles);
  const int count = kBeams - 3;  // the buffer holds more beams than the scan uses
  std::vector<float> expected = before;
  for (int i = 0; i < kParticles; ++i)
    expected[size_t(i)] += pf_scanScore(pf_loadParticle(particles.data(), kParticles, i), beams.data(), count,
                                        map.score.data(), g);
  Kernels& k = *kernels_;
  k.regionUpload(map, {0, 0, g.width, g.height});
  DeviceImage<float> logWeight = uploadedRow(k, before);
  k.weight(logWeight, uploadedParticles(k, particles), uploaded(k, beams, {kBeams, 1}), count, g);
  EXPECT_TRUE(sameBits(expected, logWeight.download(), 0, GetParam(), false, 0, "math.h"));
}

TEST_P(PfSlamKernels, DownloadCopiesTheLogWeights) {
  const std::vector<float> host = randomLogWeights(rng_, kParticles);
  std::vector<float> out(kParticles, -1.0f);
  kernels_->download(out.data(), uploadedRow(*kernels_, host));
  EXPECT_TRUE(sameBits(host, out, 0, GetParam(), false));
}

TEST_P(PfSlamKernels, ResampleGathersTheAncestorsOrShiftsTheLogWeights) {
  const std::vector<float> particles = randomParticles(rng_, kParticles, randomGrid());
  const std::vector<float> logWeights = randomLogWeights(rng_, kParticles);
  const std::vector<int> ancestors = randomAncestors(rng_, kParticles);
  Kernels& k = *kernels_;
  {
    DeviceImage<float> p = uploadedParticles(k, particles), w = uploadedRow(k, logWeights);
    k.resample(p, w, &ancestors, 0.0f);
    std::vector<float> expected(particles.size());
    for (int i = 0; i < kParticles; ++i)
      pf_storeParticle(expected.data(), kParticles, i, pf_loadParticle(particles.data(), kParticles, ancestors[size_t(i)]));
    EXPECT_TRUE(sameBits(expected, p.download(), kParticles, GetParam(), false, 0, "gathered"));
    EXPECT_TRUE(sameBits(std::vector<float>(kParticles, 0.0f), w.download(), 0, GetParam(), false, 0, "zeros"));
  }
  {
    DeviceImage<float> p = uploadedParticles(k, particles), w = uploadedRow(k, logWeights);
    const float shift = -3.25f;
    k.resample(p, w, nullptr, shift);
    std::vector<float> expected = logWeights;
    for (float& v : expected) v -= shift;
    EXPECT_TRUE(sameBits(particles, p.download(), kParticles, GetParam(), false, 0, "unchanged"));
    EXPECT_TRUE(sameBits(expected, w.download(), 0, GetParam(), false, 0, "shifted"));
  }
}

TEST_P(PfSlamKernels, EstimateSumsTheWeightedPoses) {
  const std::vector<float> particles = randomParticles(rng_, kParticles, randomGrid());
  std::vector<float> logWeights = randomLogWeights(rng_, kParticles);
  for (size_t i = 0; i < logWeights.size(); i += 7) logWeights[i] *= 0.01f;  // some weights near 1
  EstimateSums expected{}, magnitude{};
  for (int i = 0; i < kParticles; ++i) {
    const PfPose p = pf_loadParticle(particles.data(), kParticles, i);
    const float2 cs = pf_sincos(p.yaw);
    const double w = std::exp(double(logWeights[size_t(i)]));
    const double terms[5] = {w, w * p.x, w * p.y, w * cs.x, w * cs.y};
    for (size_t t = 0; t < 5; ++t) expected[t] += terms[t], magnitude[t] += std::fabs(terms[t]);
  }
  Kernels& k = *kernels_;
  const EstimateSums sums = k.estimate(uploadedParticles(k, particles), uploadedRow(k, logWeights));
  for (size_t t = 0; t < 5; ++t) EXPECT_NEAR(sums[t], expected[t], kSumTolerance * magnitude[t]) << "sum " << t;
  if (backend() == "cpp" || backend() == "openmp") {
    std::unique_ptr<Kernels> cpp = makeCppKernels();
    const EstimateSums reference = cpp->estimate(uploadedParticles(*cpp, particles), uploadedRow(*cpp, logWeights));
    EXPECT_TRUE(sameBits(std::vector<double>(reference.begin(), reference.end()),
                         std::vector<double>(sums.begin(), sums.end()), 0, GetParam(), false));
  }
}

// Particle i sits at the centre of cell i with a single beam of length 0, so its score is the
// backend's copy of cell i: the copy must hold the box's new scores and elsewhere the old ones.
TEST_P(PfSlamKernels, RegionUploadCopiesTheBox) {
  const PfGrid g{-1.0f, 2.0f, 0.25f, 37, 23, -1.0f};
  const int n = g.width * g.height;
  HostMap map{g, std::vector<float>(size_t(n), 0.0f), randomScores(rng_, g)};
  std::vector<float> particles(3 * size_t(n));
  for (int i = 0; i < n; ++i)
    pf_storeParticle(particles.data(), n, i,
                     {g.originX + (float(i % g.width) + 0.5f) * g.resolution,
                      g.originY + (float(i / g.width) + 0.5f) * g.resolution, 0.0f});
  Kernels& k = *kernels_;
  const DeviceImage<float> p = uploadedParticles(k, particles);
  const DeviceImage<float2> beam = uploaded(k, std::vector<float2>{{0.0f, 0.0f}}, {1, 1});
  k.regionUpload(map, {0, 0, g.width, g.height});
  const std::vector<float> old = map.score;
  const CellBox box{uniformInt(rng_, 0, 10), uniformInt(rng_, 0, 8), uniformInt(rng_, 20, g.width),
                    uniformInt(rng_, 12, g.height)};
  map.score = randomScores(rng_, g);
  k.regionUpload(map, box);
  k.regionUpload(map, {});  // an empty box changes nothing
  DeviceImage<float> w = uploadedRow(k, std::vector<float>(size_t(n), 0.0f));
  k.weight(w, p, beam, 1, g);
  std::vector<float> expected(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const int x = i % g.width, y = i / g.width;
    const bool inBox = x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1;
    expected[size_t(i)] = 0.0f + (inBox ? map.score : old)[size_t(i)];
  }
  EXPECT_TRUE(sameBits(expected, w.download(), unsigned(g.width), GetParam(), false, 0, "box of the new map"));
}

TEST_P(PfSlamKernels, MapUpdateIsTheSerialUpdate) {
  for (PfScoreModel score : {PfScoreModel::likelihood, PfScoreModel::count}) {
    PfMapModel m = defaultModel();
    m.score = score;
    const PfGrid g = randomGrid();
    HostMap expected = makeHostMap(g, m), actual = expected;
    for (int cycle = 0; cycle < 3; ++cycle) {
      const PfPose laser{float(uniform(rng_, -5, 6)), float(uniform(rng_, -4, 5)), float(uniform(rng_, -3, 3))};
      PfScan scan;
      scan.hits = randomBeams(rng_, kBeams);
      scan.misses = randomBeams(rng_, 20);
      const CellBox a = updateMap(expected, laser, scan, m);
      const CellBox b = kernels_->mapUpdate(actual, laser, scan, m);
      EXPECT_TRUE(a.x0 == b.x0 && a.y0 == b.y0 && a.x1 == b.x1 && a.y1 == b.y1);
      ASSERT_TRUE(sameBits(expected.logOdds, actual.logOdds, unsigned(g.width), GetParam(), false, 0, "updateMap"));
      ASSERT_TRUE(sameBits(expected.score, actual.score, unsigned(g.width), GetParam(), false, 0, "updateMap"));
    }
  }
}

std::vector<std::string> cpuBackends() {
  return {"cpp", "openmp", "openmp,openmp.threads=3,openmp.schedule=static,openmp.chunk=0",
          "openmp,openmp.schedule=dynamic,openmp.chunk=1"};
}

INSTANTIATE_TEST_SUITE_P(Cpu, PfSlamKernels, ::testing::ValuesIn(cpuBackends()), kernelSuiteName);

}  // namespace
}  // namespace slamperf::pfslam
