#include "memory_fit.h"

#include <fmt/format.h>

namespace slamperf {

void checkFitsHost(const std::string& setting, const MemoryUse& use, const HostMemory& host) {
  if (use.largestBytes + use.restBytes <= host.availableBytes) return;
  throw Error(fmt::format("{} needs {} of host memory for the {} and {} for {}; {} are available ({})", setting,
                          formatBytes(use.largestBytes), use.largest, formatBytes(use.restBytes), use.rest,
                          formatBytes(host.availableBytes), host.limitedBy));
}

void checkFitsDevice(const std::string& setting, const MemoryUse& use, const DeviceMemory& device,
                     const std::string& deviceName) {
  if (use.largestBytes > device.largestBuffer)
    throw Error(fmt::format("{} needs one buffer of {} for the {}; the largest {} allocates is {} ({})", setting,
                            formatBytes(use.largestBytes), use.largest, deviceName,
                            formatBytes(device.largestBuffer), device.source));
  if (use.largestBytes + use.restBytes > device.availableBytes)
    throw Error(fmt::format("{} needs {} of device memory for the {} and {} for {}; {} has {} ({})", setting,
                            formatBytes(use.largestBytes), use.largest, formatBytes(use.restBytes), use.rest,
                            deviceName, formatBytes(device.availableBytes), device.source));
}

}  // namespace slamperf
