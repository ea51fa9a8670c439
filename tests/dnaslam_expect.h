// Comparisons the DNA-SLAM kernel tests share (GoogleTest assertions).
#pragma once

#include <gtest/gtest.h>

#include <vector>

#include "testing/compare.h"

namespace slamperf::dnaslamtest {

// Bitwise equality of two outputs of `width`-pixel rows (no poisoned outputs), with testkit's
// message: the first differing pixels.
template <class T>
::testing::AssertionResult sameBits(const std::vector<T>& expected, const std::vector<T>& actual, unsigned width) {
  return testkit::sameBits(expected, actual, width, "backend", false);
}

}  // namespace slamperf::dnaslamtest
