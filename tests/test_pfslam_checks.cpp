// The particle filter's argument checks (pfslam/kernels.cpp), on every backend: each kernel
// refuses buffers that are not allocated or do not go together, counts out of range, ancestors
// that name no particle, a grid that is not the one uploaded and parameters no kernel can use,
// with the same message on every backend and before it writes anything; a call that just fits
// still runs.
#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "pfslam/kernels.h"
#include "pfslam/map.h"
#include "pfslam/params.h"
#include "registry.h"
#include "testing/checks_fixture.h"
#include "testing/pfslam_inputs.h"

namespace slamperf::pfslam {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int kN = 8;
constexpr PfGrid kGrid{0, 0, 0.1f, 10, 12, 0};

class PfSlamChecksTest : public testkit::ChecksTest<Kernels> {
 protected:
  std::string kernelSet() const override { return "pfslam"; }
  HostMap map() const { return makeHostMap(kGrid, pfslamtest::defaultModel()); }
};

// The conditions across parameters, refused before a run starts (the descriptor's checkParams).
TEST(PfSlamParams, RefuseRangesAndThresholdsNoMapCouldUse) {
  auto errorOf = [](std::vector<std::pair<std::string, std::string>> settings) {
    ParamSet params(paramSpecs());
    for (const auto& [key, value] : settings) params.set(key, value);
    try {
      checkParams(params);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(errorOf({}), "");
  EXPECT_EQ(errorOf({{"range.min", "20"}, {"range.max", "0"}}), "");  // 0: the laser's own maximum
  EXPECT_EQ(errorOf({{"range.min", "20"}, {"range.max", "5"}}),
            "parameters 'range.max' = 5 and 'range.min' = 20: range.max (when not 0) must be above range.min, or "
            "no reading is kept");
  EXPECT_EQ(errorOf({{"map.occupied_threshold", "6"}}),
            "parameters 'map.occupied_threshold' = 6, 'map.log_odds_min' = -5 and 'map.log_odds_max' = 5: the "
            "threshold must lie between the two bounds, or the map's cells could never change between free and "
            "occupied");
}

TEST_P(PfSlamChecksTest, MotionTakesParticlePlanesAndFiniteNoise) {
  DeviceImage<float> particles = filled<float>(particlesSize(kN)), flat = filled<float>({kN, 2}), none;
  const PhiloxKey key = random::philox_key(1, 0);
  expectRefused("pfslam motion: particles is not allocated", particles,
                [&] { kernels_->motion(none, {0, 0, 0, 0, 0}, key, 0); });
  expectRefused("pfslam motion: particles 8x2 is not 8x3 (3 planes of 8 particles)", flat,
                [&] { kernels_->motion(flat, {0, 0, 0, 0, 0}, key, 0); });
  expectRefused("pfslam motion: increment (nan, 0, 0) (must be finite)", particles,
                [&] { kernels_->motion(particles, {kNaN, 0, 0, 0, 0}, key, 0); });
  expectRefused("pfslam motion: noise sigmaXY -1 and sigmaYaw 0 (must be finite and at least 0)", particles,
                [&] { kernels_->motion(particles, {0, 0, 0, -1, 0}, key, 0); });
  DeviceImage<float> zeros = filled<float>(particlesSize(kN), 0);
  expectRuns("particles at the origin", [&] { kernels_->motion(zeros, {0.1f, 0, 0, 0.01f, 0.01f}, key, 3); });
}

TEST_P(PfSlamChecksTest, UploadAndWeightTakeACountTheBeamsHold) {
  DeviceImage<float2> beams = filled<float2>({4, 1});
  const std::vector<float2> host(5, float2{0, 0});
  expectRefused("pfslam upload: count 5 is not in [0, 4] (the beams buffer's)", beams,
                [&] { kernels_->upload(beams, host.data(), 5); });
  expectRefused("pfslam upload: no host beams for count 2", beams, [&] { kernels_->upload(beams, nullptr, 2); });
  DeviceImage<float> logWeight = filled<float>({kN, 1}), shortWeight = filled<float>({kN - 1, 1});
  const DeviceImage<float> particles = filled<float>(particlesSize(kN), 0);
  expectRefused("pfslam weight: grid 10x12 is not the score map uploaded (0x0; regionUpload the map first)", logWeight,
                [&] { kernels_->weight(logWeight, particles, beams, 0, kGrid); });
  kernels_->regionUpload(map(), {});
  expectRefused("pfslam weight: logWeight 7x1 is not 8x1 (one a particle of 8)", shortWeight,
                [&] { kernels_->weight(shortWeight, particles, beams, 4, kGrid); });
  expectRefused("pfslam weight: count -1 is not in [0, 4] (the beams buffer's)", logWeight,
                [&] { kernels_->weight(logWeight, particles, beams, -1, kGrid); });
  PfGrid flatGrid = kGrid;
  flatGrid.resolution = 0;
  expectRefused("pfslam weight: grid resolution 0 (must be finite and above 0)", logWeight,
                [&] { kernels_->weight(logWeight, particles, beams, 4, flatGrid); });
  PfGrid other = kGrid;
  other.width = 11;
  expectRefused("pfslam weight: grid 11x12 is not the score map uploaded (10x12; regionUpload the map first)",
                logWeight, [&] { kernels_->weight(logWeight, particles, beams, 4, other); });
  DeviceImage<float2> zeroBeams = filled<float2>({4, 1}, 0);
  expectRuns("the uploaded grid", [&] { kernels_->weight(logWeight, particles, zeroBeams, 4, kGrid); });
}

TEST_P(PfSlamChecksTest, ResampleTakesAnAncestorAParticle) {
  DeviceImage<float> particles = filled<float>(particlesSize(kN)), logWeight = filled<float>({kN, 1});
  const std::vector<int> few(kN - 1, 0), outside{0, 1, 2, 3, 4, 5, 6, 8};
  expectRefused("pfslam resample: 7 ancestors for 8 particles", particles,
                [&] { kernels_->resample(particles, logWeight, &few, 0); });
  expectRefused("pfslam resample: ancestor 8 of particle 7 is not in [0, 8)", particles,
                [&] { kernels_->resample(particles, logWeight, &outside, 0); });
  expectRefused("pfslam resample: shift nan (must be finite)", logWeight,
                [&] { kernels_->resample(particles, logWeight, nullptr, kNaN); });
  const std::vector<int> all{7, 6, 5, 4, 3, 2, 1, 0};
  expectRuns("a permutation", [&] { kernels_->resample(particles, logWeight, &all, 0); });
}

TEST_P(PfSlamChecksTest, EstimateAndDownloadTakeAllocatedBuffers) {
  DeviceImage<float> particles = filled<float>(particlesSize(kN)), logWeight = filled<float>({kN + 1, 1}), none;
  expectRefused("pfslam estimate: logWeight 9x1 is not 8x1 (one a particle of 8)", particles,
                [&] { kernels_->estimate(particles, logWeight); });
  expectRefused("pfslam download: logWeight is not allocated", particles, [&] {
    float host[1];
    kernels_->download(host, none);
  });
  expectRefused("pfslam download: no host buffer", particles, [&] { kernels_->download(nullptr, logWeight); });
}

TEST_P(PfSlamChecksTest, MapCallsTakeAMapOfTheGridAndABoxWithinIt) {
  HostMap m = map(), cut = map();
  cut.score.pop_back();
  const DeviceImage<float> untouched = filled<float>({1, 1});
  expectRefused("pfslam mapUpdate: map of 120 log odds and 119 scores for grid 10x12 (must be 120 each)", untouched,
                [&] { kernels_->mapUpdate(cut, {0, 0, 0}, {}, pfslamtest::defaultModel()); });
  expectRefused("pfslam mapUpdate: laser pose (nan, 0, 0) (must be finite)", untouched,
                [&] { kernels_->mapUpdate(m, {kNaN, 0, 0}, {}, pfslamtest::defaultModel()); });
  PfScan bad;
  bad.misses.push_back({0, kNaN});
  expectRefused("pfslam mapUpdate: miss 0 (0, nan) is not finite", untouched,
                [&] { kernels_->mapUpdate(m, {0.5f, 0.5f, 0}, bad, pfslamtest::defaultModel()); });
  PfMapModel noSigma = pfslamtest::defaultModel();
  noSigma.sigma = 0;
  expectRefused("pfslam mapUpdate: likelihood sigma 0, zHit 0.9, zRand 0.1, maxDistance 0.5 (sigma and zRand above 0, "
                "zHit and maxDistance at least 0, all finite)",
                untouched, [&] { kernels_->mapUpdate(m, {0.5f, 0.5f, 0}, {}, noSigma); });
  expectRefused("pfslam regionUpload: box [0, 11) x [0, 1) is not within grid 10x12", untouched,
                [&] { kernels_->regionUpload(m, {0, 0, 11, 1}); });
  PfScan scan;
  scan.hits.push_back({0.3f, 0.1f});
  expectRuns("a beam inside the grid", [&] {
    const CellBox box = kernels_->mapUpdate(m, {0.5f, 0.5f, 0}, scan, pfslamtest::defaultModel());
    kernels_->regionUpload(m, box);
  });
}

INSTANTIATE_TEST_SUITE_P(Backends, PfSlamChecksTest, ::testing::ValuesIn(testkit::backendNames()),
                         testkit::backendName);

}  // namespace
}  // namespace slamperf::pfslam
