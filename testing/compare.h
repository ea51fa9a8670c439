// Comparisons of kernel outputs as GoogleTest assertions, with failure messages that say how many
// elements differ, where the first ones are and what both sides hold: bit equality (counting the
// poisons of testing/device_buffers.h as unwritten elements), and closeness within a tolerance or
// a number of ULPs for floats whose last bits may differ (another summation order, a contraction).
//
// Elements are printed by show(); a set adds overloads for its own types in their namespace, where
// argument-dependent lookup finds them.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "common/types.h"
#include "testing/device_buffers.h"

namespace slamperf::testkit {

inline uint32_t bitsOf(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}
inline std::string show(float v) { return fmt::format("{:.9g} [{:08x}]", v, bitsOf(v)); }
inline std::string show(uint16_t v) { return std::to_string(v); }
inline std::string show(float3 v) { return fmt::format("({}, {}, {})", show(v.x), show(v.y), show(v.z)); }
inline std::string show(uchar4 v) { return fmt::format("rgba({}, {}, {}, {})", v.x, v.y, v.z, v.w); }
inline std::string show(short2 v) { return fmt::format("({}, {})", v.x, v.y); }

// Where element i is: (x, y) in an image `width` wide, (x, y, z) in a volume of width x height
// slices, [i] in a plain buffer (width 0).
inline std::string elementAt(size_t i, unsigned width, unsigned height) {
  if (width == 0) return fmt::format("[{}]", i);
  if (height == 0) return fmt::format("({}, {})", i % width, i / width);
  return fmt::format("({}, {}, {})", i % width, i / width % height, i / width / height);
}

// How many floats lie from a to b: 0 for the same value (+0 and -0 too), 1 for neighbours; a NaN
// is as far as can be from anything but its own bits.
inline uint64_t ulpDistance(float a, float b) {
  if (bitsOf(a) == bitsOf(b)) return 0;
  if (std::isnan(a) || std::isnan(b)) return std::numeric_limits<uint64_t>::max();
  // Sign and magnitude onto one integer line: negative floats' bits grow with their magnitude.
  auto ordered = [](float f) {
    const int64_t magnitude = bitsOf(f) & 0x7fffffffu;
    return bitsOf(f) >> 31 ? -magnitude : magnitude;
  };
  const int64_t d = ordered(a) - ordered(b);
  return uint64_t(d < 0 ? -d : d);
}

// The same bits, element for element, in `reference` and `actual` (vectors or arrays of one
// type). With `poisoned`, also that neither side left an element holding its poison
// (kReferencePoison, kBackendPoison). `width` and `height` name elements as elementAt does.
template <class Elements>
::testing::AssertionResult sameBits(const Elements& reference, const Elements& actual, unsigned width,
                                    const std::string& backend, bool poisoned, unsigned height = 0,
                                    const std::string& referenceName = "cpp") {
  using T = typename Elements::value_type;
  if (reference.size() != actual.size())
    return ::testing::AssertionFailure() << "sizes differ: " << reference.size() << " vs " << actual.size();
  constexpr size_t kShown = 6;
  size_t differing = 0, unwrittenReference = 0, unwrittenBackend = 0;
  std::string examples;
  for (size_t i = 0; i < reference.size(); ++i) {
    if (poisoned && isPoison(reference[i], kReferencePoison)) ++unwrittenReference;
    if (poisoned && isPoison(actual[i], kBackendPoison)) ++unwrittenBackend;
    if (std::memcmp(&reference[i], &actual[i], sizeof(T)) != 0 && differing++ < kShown)
      examples += fmt::format("\n  {}: {} {} | {} {}", elementAt(i, width, height), referenceName,
                              show(reference[i]), backend, show(actual[i]));
  }
  if (differing == 0 && unwrittenReference == 0 && unwrittenBackend == 0) return ::testing::AssertionSuccess();
  auto failure = ::testing::AssertionFailure() << differing << " of " << reference.size() << " elements differ";
  if (poisoned)
    failure << "; unwritten: " << unwrittenReference << " by " << referenceName << ", " << unwrittenBackend
            << " by " << backend;
  return failure << examples;
}

// Each element that miss(i) says is too far (a non-empty description of how far) counted, the
// first ones listed with both sides' values: the failure of the closeness comparisons below.
template <class Floats, class Miss>
::testing::AssertionResult everyElementClose(const Floats& reference, const Floats& actual, const std::string& backend,
                                             const std::string& referenceName, const std::string& tooFar, Miss&& miss) {
  if (reference.size() != actual.size())
    return ::testing::AssertionFailure() << "sizes differ: " << reference.size() << " vs " << actual.size();
  constexpr size_t kShown = 12;
  size_t far = 0;
  std::string examples;
  for (size_t i = 0; i < reference.size(); ++i) {
    const std::string how = miss(i);
    if (!how.empty() && far++ < kShown)
      examples += fmt::format("\n  [{}]: {} {} | {} {} ({})", i, referenceName, show(reference[i]), backend,
                              show(actual[i]), how);
  }
  if (far == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << far << " of " << reference.size() << " elements " << tooFar << examples;
}

// Float elements close to the reference: |reference[i] - actual[i]| <= tolerance(i) (a callable
// of the index, giving a double), a NaN close to nothing.
template <class Floats, class Tolerance>
::testing::AssertionResult withinTolerance(const Floats& reference, const Floats& actual, Tolerance&& tolerance,
                                           const std::string& backend, const std::string& referenceName = "cpp") {
  return everyElementClose(reference, actual, backend, referenceName, "differ by more than their tolerance",
                           [&](size_t i) {
                             const double difference = std::abs(double(reference[i]) - double(actual[i]));
                             const double allowed = tolerance(i);
                             if (difference <= allowed) return std::string();
                             return fmt::format("difference {:.3g}, tolerance {:.3g}, {} ulp", difference, allowed,
                                                ulpDistance(reference[i], actual[i]));
                           });
}

// Within relative * |reference| + absolute of the reference, element for element.
template <class Floats>
::testing::AssertionResult withinRelative(const Floats& reference, const Floats& actual, double relative,
                                          double absolute, const std::string& backend,
                                          const std::string& referenceName = "cpp") {
  return withinTolerance(
      reference, actual, [&](size_t i) { return relative * std::abs(double(reference[i])) + absolute; }, backend,
      referenceName);
}

// At most maxUlps floats from the reference, element for element.
template <class Floats>
::testing::AssertionResult withinUlps(const Floats& reference, const Floats& actual, uint64_t maxUlps,
                                      const std::string& backend, const std::string& referenceName = "cpp") {
  return everyElementClose(reference, actual, backend, referenceName, fmt::format("are more than {} ulp apart", maxUlps),
                           [&](size_t i) {
                             const uint64_t ulps = ulpDistance(reference[i], actual[i]);
                             return ulps <= maxUlps ? std::string() : fmt::format("{} ulp", ulps);
                           });
}

}  // namespace slamperf::testkit
