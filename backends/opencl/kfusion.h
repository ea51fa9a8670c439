// The OpenCL backend: what the registry and `slamperf list` call. Devices are found at run time
// over every platform the OpenCL loader offers; none is ever assumed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/params.h"
#include "kfusion/kernels.h"
#include "backend_status.h"

namespace slamperf::opencl {

// Available, with the device a run uses by default (gpu when that device is a GPU); or
// unavailable, with why (e.g. "no OpenCL platform found ...").
BackendStatus status();

// Every platform and device found, one line each (devices with their index, type, compute units,
// global and local memory, OpenCL C version; the default marked), or the one line saying why
// there are none. For `slamperf list`.
std::vector<std::string> describeDevices();

// The KinectFusion kernels on the device that params' "device" names: empty = the first GPU,
// else the first device; digits = its index in describeDevices(); else a case-insensitive part
// of the device, platform or vendor name (the first match). Throws slamperf::Error listing the
// devices found when none matches, and with the OpenCL build log when the kernels do not build.
std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const ParamSet& params);
std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const std::string& device);

}  // namespace slamperf::opencl
