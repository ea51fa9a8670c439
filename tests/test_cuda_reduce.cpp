// cuda/reduce.cuh at the value counts a second kernel set needs (27, 2 and 1 sums; a maximum) as
// well as KinectFusion's 32, on the device: the totals (exact for integer-valued terms, whatever the
// order), the same bits on every run, the ticket back at 0 for the next launch, no block writing
// past its partials. Without a CUDA device every test skips, saying why.
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_CUDA

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "cuda/kfusion.h"
#include "cuda_reduce_probe.h"
#include "device_skips.h"

namespace slamperf::cuda {
namespace {

constexpr int kValueCounts[] = {1, 2, 27, 32};
constexpr unsigned kBlockCounts[] = {1, 2, 7, 1024};

std::vector<double> hostTotals(int n, const std::vector<double>& values) {
  std::vector<double> totals(size_t(n), 0.0);
  for (size_t e = 0; e < values.size(); ++e) totals[e % size_t(n)] += values[e];
  return totals;
}

TEST(CudaReduce, IntegerTermsSumExactlyForEveryValueCountAndGrid) {
  SKIP_WITHOUT_CUDA_DEVICE();
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> term(-1000, 1000);
  for (int n : kValueCounts)
    for (unsigned elements : {1u, 37u, 1027u, 300000u})
      for (unsigned blocks : kBlockCounts) {
        SCOPED_TRACE(fmt::format("{} values, {} elements, {} blocks", n, elements, blocks));
        std::vector<double> values(size_t(elements) * n);
        for (double& v : values) v = term(rng);
        const reduceprobe::GridSum sum = reduceprobe::gridSum(n, values, blocks);
        EXPECT_EQ(sum.totals, hostTotals(n, values));
        EXPECT_EQ(sum.ticketAfter, 0u);
        EXPECT_TRUE(sum.partialsInside);
      }
}

TEST(CudaReduce, SumsAreTheSameBitsOnEveryRunAndCloseToTheHosts) {
  SKIP_WITHOUT_CUDA_DEVICE();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> mantissa(-1, 1);
  std::uniform_int_distribution<int> exponent(-20, 20);
  for (int n : kValueCounts) {
    SCOPED_TRACE(fmt::format("{} values", n));
    std::vector<double> values(size_t(100003) * n), magnitudes(values.size());
    for (size_t i = 0; i < values.size(); ++i) {
      values[i] = std::ldexp(mantissa(rng), exponent(rng));
      magnitudes[i] = std::abs(values[i]);
    }
    const reduceprobe::GridSum a = reduceprobe::gridSum(n, values, 1024), b = reduceprobe::gridSum(n, values, 1024);
    ASSERT_EQ(a.totals.size(), size_t(n));
    EXPECT_EQ(std::memcmp(a.totals.data(), b.totals.data(), sizeof(double) * n), 0);
    const std::vector<double> expected = hostTotals(n, values), scale = hostTotals(n, magnitudes);
    for (int i = 0; i < n; ++i) EXPECT_NEAR(a.totals[i], expected[i], 1e-11 * scale[i]) << "value " << i;
  }
}

TEST(CudaReduce, MaximumIgnoresNaNAndIsMinusInfinityWithoutSamples) {
  SKIP_WITHOUT_CUDA_DEVICE();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<float> sample(-5, 5);
  std::vector<float> values(300001);
  for (float& v : values) v = sample(rng);
  for (size_t i = 0; i < values.size(); i += 97) values[i] = nan;
  values[123457] = 7.25f;
  for (unsigned blocks : kBlockCounts) {
    SCOPED_TRACE(fmt::format("{} blocks", blocks));
    EXPECT_EQ(reduceprobe::gridMax(values, blocks), 7.25);
    EXPECT_EQ(reduceprobe::gridMax({-3.0f, nan, -2.5f}, blocks), -2.5);
    EXPECT_EQ(reduceprobe::gridMax({nan, nan}, blocks), -std::numeric_limits<double>::infinity());
    EXPECT_EQ(reduceprobe::gridMax({}, blocks), -std::numeric_limits<double>::infinity());
  }
}

}  // namespace
}  // namespace slamperf::cuda

#endif  // SLAMPERF_HAVE_CUDA
