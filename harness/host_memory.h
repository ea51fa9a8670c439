// How much host memory this process can still allocate, so that a run too big for the machine
// fails before allocating, naming what it needs, instead of dying in the middle of an allocation.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace slamperf {

struct HostMemory {
  uint64_t availableBytes = 0;
  std::string limitedBy;  // what sets the figure, e.g. "MemAvailable in /proc/meminfo"
};

// The smallest of the kernel's estimate of available memory (MemAvailable) and the room left
// under this process's address-space and data limits (RLIMIT_AS, RLIMIT_DATA) when they are set.
// Nothing when none of them can be read.
std::optional<HostMemory> availableHostMemory();

// "4.3 GB", "120 MB", "15 kB": decimal units, as `free -h --si` and disk vendors count.
std::string formatBytes(uint64_t bytes);

}  // namespace slamperf
