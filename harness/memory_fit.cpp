#include "memory_fit.h"

#include <fmt/format.h>

namespace slamperf {

void checkFitsHost(const std::string& setting, const kfusion::MemoryNeeds& needs, const HostMemory& host) {
  if (needs.volumeBytes + needs.imageBytes <= host.availableBytes) return;
  throw Error(fmt::format("{} needs {} of host memory for the TSDF volume and {} for images; {} are available ({})",
                          setting, formatBytes(needs.volumeBytes), formatBytes(needs.imageBytes),
                          formatBytes(host.availableBytes), host.limitedBy));
}

void checkFitsDevice(const std::string& setting, const kfusion::MemoryNeeds& needs, const DeviceMemory& device,
                     const std::string& deviceName) {
  if (needs.volumeBytes > device.largestBuffer)
    throw Error(fmt::format("{} needs one buffer of {} for the TSDF volume; the largest {} allocates is {} ({})",
                            setting, formatBytes(needs.volumeBytes), deviceName, formatBytes(device.largestBuffer),
                            device.source));
  if (needs.volumeBytes + needs.imageBytes > device.availableBytes)
    throw Error(fmt::format("{} needs {} of device memory for the TSDF volume and {} for images; {} has {} ({})",
                            setting, formatBytes(needs.volumeBytes), formatBytes(needs.imageBytes), deviceName,
                            formatBytes(device.availableBytes), device.source));
}

}  // namespace slamperf
