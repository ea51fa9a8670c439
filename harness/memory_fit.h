// Whether a run's buffers fit where they will live, checked before anything is allocated, so that
// a run too big for the machine fails naming the parameter that asks for the memory instead of
// dying in the allocation that finds none.
#pragma once

#include <string>

#include "common/device.h"
#include "host_memory.h"
#include "kfusion/params.h"

namespace slamperf {

// `setting` names what sizes the volume, e.g. "volume.resolution=1024". Each throws Error saying
// what is needed and what there is.
void checkFitsHost(const std::string& setting, const kfusion::MemoryNeeds& needs, const HostMemory& host);
// The volume is one buffer, so it must also fit the device's largest allocation.
void checkFitsDevice(const std::string& setting, const kfusion::MemoryNeeds& needs, const DeviceMemory& device,
                     const std::string& deviceName);

}  // namespace slamperf
