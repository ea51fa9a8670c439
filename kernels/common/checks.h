// Argument checks of the kernel sets' interfaces: a set's public kernel calls make them before a
// backend runs anything, so every backend refuses the same call with the same message.
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "common/device.h"
#include "common/error.h"
#include "common/types.h"

namespace slamperf {

// Throws Error("<set> <kernel>: <message>") unless `condition`.
template <class... Args>
void requireArgument(bool condition, const char* set, const char* kernel, fmt::format_string<Args...> message,
                     Args&&... args) {
  if (!condition)
    throw Error(fmt::format("{} {}: {}", set, kernel, fmt::format(message, std::forward<Args>(args)...)));
}

inline bool isEmpty(uint2 size) { return size.x == 0 || size.y == 0; }

// Whether every pixel of an image of size `inner` is a pixel of one of size `outer`.
inline bool fitsIn(uint2 inner, uint2 outer) { return inner.x <= outer.x && inner.y <= outer.y; }

// "640x480", for messages.
inline std::string sizeText(uint2 size) { return fmt::format("{}x{}", size.x, size.y); }

inline bool sameSize(uint2 a, uint2 b) { return a.x == b.x && a.y == b.y; }

// An image a kernel reads or writes: allocated (not default-made or moved from) and with pixels.
template <class T>
void requireImage(const char* set, const char* kernel, std::string_view name, const DeviceImage<T>& image) {
  requireArgument(bool(image), set, kernel, "{} is not allocated", name);
  requireArgument(!isEmpty(image.size()), set, kernel, "{} {} is empty", name, sizeText(image.size()));
}

// The two images of a pixel-to-pixel kernel have one size: "<a> AxB and <b> CxD differ in size".
inline void requireSameSize(const char* set, const char* kernel, std::string_view a, uint2 aSize, std::string_view b,
                            uint2 bSize) {
  requireArgument(sameSize(aSize, bSize), set, kernel, "{} {} and {} {} differ in size", a, sizeText(aSize), b,
                  sizeText(bSize));
}

// An image whose size follows from another's (planes of it, half of it): "<name> AxB is not CxD
// (<reason>)", where `reason` says what `expected` is.
inline void requireSize(const char* set, const char* kernel, std::string_view name, uint2 actual, uint2 expected,
                        std::string_view reason) {
  requireArgument(sameSize(actual, expected), set, kernel, "{} {} is not {} ({})", name, sizeText(actual),
                  sizeText(expected), reason);
}

// The checks above with a kernel set's name and kernel table bound, so that a set's interface
// checks a call as `checks.require(condition, kKernel, "...")`; `Table` is the set's kKernels (its
// entries have a `name`).
template <class Table>
class SetChecks {
 public:
  constexpr SetChecks(const char* set, const Table& kernels) : set_(set), kernels_(kernels) {}
  template <class... Args>
  void require(bool condition, int kernel, fmt::format_string<Args...> message, Args&&... args) const {
    requireArgument(condition, set_, name(kernel), message, std::forward<Args>(args)...);
  }
  template <class T>
  void requireImage(int kernel, std::string_view what, const DeviceImage<T>& image) const {
    slamperf::requireImage(set_, name(kernel), what, image);
  }
  void requireSameSize(int kernel, std::string_view a, uint2 aSize, std::string_view b, uint2 bSize) const {
    slamperf::requireSameSize(set_, name(kernel), a, aSize, b, bSize);
  }
  void requireSize(int kernel, std::string_view what, uint2 actual, uint2 expected, std::string_view reason) const {
    slamperf::requireSize(set_, name(kernel), what, actual, expected, reason);
  }

 private:
  const char* name(int kernel) const { return kernels_[size_t(kernel)].name; }
  const char* set_;
  const Table& kernels_;
};

}  // namespace slamperf
