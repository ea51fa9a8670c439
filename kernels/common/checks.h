// Argument checks of the kernel sets' interfaces: a set's public kernel calls make them before a
// backend runs anything, so every backend refuses the same call with the same message.
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <utility>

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

}  // namespace slamperf
