// Comparisons of KinectFusion reductions the kernel tests share (GoogleTest assertions).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kfusion/kernels.h"
#include "testing/compare.h"

namespace slamperf::kfusiontest {

// The rows with |error| and |J|: their reduction is the `magnitudes` sameReduction takes.
inline std::vector<kfusion::TrackData> absoluteRows(std::vector<kfusion::TrackData> rows) {
  for (kfusion::TrackData& row : rows) {
    row.error = std::abs(row.error);
    for (float& j : row.J) j = std::abs(j);
  }
  return rows;
}

// Reductions: counts ([28..31]) exactly (whole numbers below 2^24 are exact in float whatever the
// summation order); sums within 1e-5 of max(|cpp|, 1), room for another summation order, plus 1e-6
// of the sum of the terms' magnitudes (`magnitudes`, the reduction of absoluteRows), since a float
// sum's rounding grows with its terms, not with a sum that cancels out.
inline ::testing::AssertionResult sameReduction(const kfusion::Reduction& reference, const kfusion::Reduction& actual,
                                                const std::string& backend, const kfusion::Reduction& magnitudes) {
  return testkit::withinTolerance(
      reference, actual,
      [&](size_t i) {
        const bool count = i >= 28;
        return count ? 0.0
                     : 1e-5 * std::max(std::abs(double(reference[i])), 1.0) + 1e-6 * std::abs(double(magnitudes[i]));
      },
      backend);
}

}  // namespace slamperf::kfusiontest
