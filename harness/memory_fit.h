// Whether a run's buffers fit where they will live, checked before anything is allocated, so that
// a run too big for the machine fails naming the parameter that asks for the memory instead of
// dying in the allocation that finds none.
#pragma once

#include <cstddef>
#include <string>

#include "common/device.h"
#include "host_memory.h"

namespace slamperf {

// What a set's pipeline allocates: its largest buffer (one allocation) and all the rest.
struct MemoryUse {
  std::string largest;  // "TSDF volume"
  size_t largestBytes = 0;
  std::string rest;  // "images"
  size_t restBytes = 0;
};

// `setting` names what sizes the largest buffer, e.g. "volume.resolution=1024". Each throws Error
// saying what is needed and what there is.
void checkFitsHost(const std::string& setting, const MemoryUse& use, const HostMemory& host);
// The largest buffer is one allocation, so it must also fit the device's largest.
void checkFitsDevice(const std::string& setting, const MemoryUse& use, const DeviceMemory& device,
                     const std::string& deviceName);

}  // namespace slamperf
