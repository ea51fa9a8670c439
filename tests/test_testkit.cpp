// The shared test fixture (testing/) itself: its comparisons must fail where outputs differ and
// say where, its poisons must read as unwritten, its seed must replay, and its list of backends
// must skip a missing one with the registry's reason. A comparison that cannot fail would let
// every kernel test pass.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "registry.h"
#include "testing/backends.h"
#include "testing/compare.h"
#include "testing/device_buffers.h"
#include "testing/fixtures.h"
#include "testing/kfusion_inputs.h"
#include "testing/random.h"

namespace slamperf::testkit {
namespace {

std::string messageOf(const ::testing::AssertionResult& result) { return result.message(); }

TEST(TestKitCompare, SameBitsCountsTheDifferencesAndShowsTheFirstWhereTheyAre) {
  std::vector<float> reference(12, 1.0f), actual = reference;
  EXPECT_TRUE(sameBits(reference, actual, 4, "openmp", false));
  actual[9] = 2.0f;
  actual[11] = -1.0f;
  const ::testing::AssertionResult result = sameBits(reference, actual, 4, "openmp", false);
  ASSERT_FALSE(result);
  const std::string message = messageOf(result);
  EXPECT_NE(message.find("2 of 12 elements differ"), std::string::npos) << message;
  // Element 9 of a 4-wide image is (1, 2); the message lists it before element 11, (3, 2).
  const size_t first = message.find("(1, 2): cpp 1 [3f800000] | openmp 2 [40000000]");
  EXPECT_NE(first, std::string::npos) << message;
  EXPECT_LT(first, message.find("(3, 2)")) << message;
  EXPECT_EQ(message.find("unwritten"), std::string::npos) << "no poisons to count: " << message;
}

TEST(TestKitCompare, SameBitsTellsSignedZerosApartAndNamesVolumeElements) {
  const std::vector<float> reference = {0.0f, 0.0f}, actual = {0.0f, -0.0f};
  EXPECT_FALSE(sameBits(reference, actual, 1, "cuda", false)) << "-0 has other bits than +0";
  std::vector<short2> voxels(2 * 3 * 4, short2{1, 0}), other = voxels;
  other[1 + 2 * (2 + 3 * 3)] = short2{1, 1};  // (1, 2, 3) of a 2 x 3 x 4 volume
  const std::string message = messageOf(sameBits(voxels, other, 2, "cuda", false, 3));
  EXPECT_NE(message.find("(1, 2, 3): cpp (1, 0) | cuda (1, 1)"), std::string::npos) << message;
}

TEST(TestKitCompare, PoisonLeftInAnOutputCountsAsUnwritten) {
  const auto kernels = makeKernels<kfusion::Kernels>("kfusion", "cpp", kfusiontest::defaultParams());
  const uint2 size{5, 3};
  const std::vector<float> untouched = poisoned<float>(*kernels, size, kBackendPoison).download();
  ASSERT_EQ(untouched.size(), 15u);
  for (const float v : untouched) ASSERT_TRUE(isPoison(v, kBackendPoison));
  EXPECT_FALSE(isPoison(untouched[0], kReferencePoison));

  std::vector<float> reference(15, 0.5f), actual = reference;
  actual[7] = untouched[7];  // a pixel the backend did not write
  const std::string message = messageOf(sameBits(reference, actual, 5, "opencl", true));
  EXPECT_NE(message.find("1 of 15 elements differ; unwritten: 0 by cpp, 1 by opencl"), std::string::npos)
      << message;
  // The same element unwritten on both sides still differs: the two poisons are different bytes.
  std::vector<float> bothReference = reference;
  bothReference[7] = poisoned<float>(*kernels, size, kReferencePoison).download()[7];
  const std::string both = messageOf(sameBits(bothReference, actual, 5, "opencl", true));
  EXPECT_NE(both.find("1 of 15 elements differ; unwritten: 1 by cpp, 1 by opencl"), std::string::npos) << both;
}

TEST(TestKitCompare, UlpDistanceCountsTheFloatsBetween) {
  const float one = 1.0f, above = std::nextafter(one, 2.0f), below = std::nextafter(one, 0.0f);
  const float tiny = std::numeric_limits<float>::denorm_min(), nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(ulpDistance(one, one), 0u);
  EXPECT_EQ(ulpDistance(one, above), 1u);
  EXPECT_EQ(ulpDistance(above, below), 2u);
  EXPECT_EQ(ulpDistance(0.0f, -0.0f), 0u);
  EXPECT_EQ(ulpDistance(-tiny, tiny), 2u) << "across zero";
  EXPECT_EQ(ulpDistance(-one, -above), 1u);
  EXPECT_EQ(ulpDistance(one, nan), std::numeric_limits<uint64_t>::max());
  EXPECT_EQ(ulpDistance(nan, nan), 0u) << "the same bits";

  const std::array<float, 3> reference = {one, 2.0f, 3.0f}, actual = {above, 2.0f, std::nextafter(3.0f, 4.0f)};
  EXPECT_TRUE(withinUlps(reference, actual, 1, "cuda"));
  const std::array<float, 3> farther = {above, 2.0f, 3.0f + 4 * std::numeric_limits<float>::epsilon() * 2};
  const ::testing::AssertionResult result = withinUlps(reference, farther, 1, "cuda");
  ASSERT_FALSE(result);
  EXPECT_NE(messageOf(result).find("1 of 3 elements are more than 1 ulp apart"), std::string::npos)
      << messageOf(result);
  EXPECT_NE(messageOf(result).find("[2]: cpp 3 [40400000] | cuda"), std::string::npos) << messageOf(result);
}

TEST(TestKitCompare, ToleranceComparisonsFailBeyondTheirBoundAndOnNaN) {
  const std::vector<float> reference = {100.0f, 1.0f, 0.0f};
  EXPECT_TRUE(withinRelative(reference, std::vector<float>{100.05f, 1.0f, 1e-7f}, 1e-3, 1e-6, "openmp"));
  const ::testing::AssertionResult result =
      withinRelative(reference, std::vector<float>{100.05f, 1.01f, 0.0f}, 1e-3, 1e-6, "openmp");
  ASSERT_FALSE(result);
  EXPECT_NE(messageOf(result).find("1 of 3 elements differ by more than their tolerance"), std::string::npos)
      << messageOf(result);
  EXPECT_NE(messageOf(result).find("[1]: cpp 1 [3f800000] | openmp 1.00999999"), std::string::npos)
      << messageOf(result);
  const std::vector<float> nan = {100.0f, std::numeric_limits<float>::quiet_NaN(), 0.0f};
  EXPECT_FALSE(withinTolerance(reference, nan, [](size_t) { return 1e30; }, "openmp")) << "NaN is near nothing";
  EXPECT_TRUE(withinTolerance(reference, reference, [](size_t) { return 0.0; }, "openmp")) << "0: exact";
}

TEST(TestKitDeviceBuffers, UploadOfTheWrongSizeIsRefused) {
  const auto kernels = makeKernels<kfusion::Kernels>("kfusion", "cpp", kfusiontest::defaultParams());
  const std::vector<float> host(12, 1.0f);
  EXPECT_EQ(uploaded(*kernels, host, {4, 3}).download(), host);
  EXPECT_THROW(uploaded(*kernels, host, {4, 4}), std::invalid_argument);
}

TEST(TestKitRandom, TheSeedVariableReplaysARun) {
  const char* saved = std::getenv("SLAMPERF_TEST_SEED");
  const std::optional<std::string> previous = saved ? std::optional<std::string>(saved) : std::nullopt;
  ASSERT_EQ(setenv("SLAMPERF_TEST_SEED", "12345", 1), 0);
  const uint64_t seed = testSeed();
  Rng a(testSeed()), b(seed);
  if (previous)
    setenv("SLAMPERF_TEST_SEED", previous->c_str(), 1);
  else
    unsetenv("SLAMPERF_TEST_SEED");
  EXPECT_EQ(seed, 12345u);
  EXPECT_EQ(randomDepth(a, {8, 8}), randomDepth(b, {8, 8}));
}

TEST(TestKitBackends, EveryListedBackendIsTestedAndAMissingOneSaysWhy) {
  const std::vector<std::string> others = backendNames("cpp");
  size_t listed = 0;
  for (const BackendStatus& b : listBackends()) {
    ++listed;
    const std::optional<std::string> why = unavailableReason("kfusion", b.name);
    EXPECT_EQ(why.has_value(), !b.available) << b.name;
    if (why) EXPECT_NE(why->find(b.detail), std::string::npos) << *why;
    EXPECT_EQ(std::count(others.begin(), others.end(), b.name), b.name == "cpp" ? 0 : 1) << b.name;
  }
  EXPECT_EQ(others.size(), listed - 1);
  EXPECT_EQ(backendNames().size(), listed);
  EXPECT_NE(unavailableReason("kfusion", "no-such-backend")->find("unknown backend 'no-such-backend'"),
            std::string::npos);
  EXPECT_EQ(unavailableReason("no-such-set", "cpp"), "backend 'cpp' does not implement kernel set 'no-such-set'");
}

}  // namespace
}  // namespace slamperf::testkit
