// GoogleTest fixtures: a randomised test with a replayable seed, and a test instantiated over
// backends that skips, saying why, on a backend this build or machine cannot run.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "testing/backends.h"
#include "testing/random.h"

namespace slamperf::testkit {

// Prints the seed of a failed randomised test, so that the run can be replayed.
inline void reportSeedOnFailure(uint64_t seed) {
  if (::testing::Test::HasFailure())
    std::printf("[  SEED    ] %llu (replay with SLAMPERF_TEST_SEED=%llu)\n", (unsigned long long)seed,
                (unsigned long long)seed);
}

// `Base` (::testing::Test or a TestWithParam) with seed_ from testSeed(), rng_ seeded with it,
// and the seed printed when the test fails.
template <class Base>
class Seeded : public Base {
 protected:
  void TearDown() override { reportSeedOnFailure(seed_); }
  const uint64_t seed_ = testSeed();
  Rng rng_{seed_};
};

using SeededTest = Seeded<::testing::Test>;

// A test of one kernel set per backend name (instantiate it over backendNames()); on a backend that
// cannot run the set here it skips with unavailableReason(). A fixture names its set, and one that
// overrides SetUp calls this one first and returns when IsSkipped(); a randomised one derives from
// Seeded<BackendTest>.
class BackendTest : public ::testing::TestWithParam<std::string> {
 protected:
  virtual std::string kernelSet() const = 0;
  void SetUp() override {
    if (const std::optional<std::string> why = unavailableReason(kernelSet(), GetParam())) GTEST_SKIP() << *why;
  }
};

// Names the instances of a BackendTest by their backend: Backends/<Suite>.<Test>/opencl.
inline std::string backendName(const ::testing::TestParamInfo<std::string>& info) { return info.param; }

}  // namespace slamperf::testkit
