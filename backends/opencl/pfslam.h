// The particle-filter SLAM kernel set on the OpenCL backend (registered in backend.cpp).
#pragma once

#include <memory>
#include <string>

#include "common/params.h"
#include "pfslam/kernels.h"

namespace slamperf::opencl {

// The pfslam kernels on the device that params' "device" names (as makeKFusionKernels: empty =
// the first GPU, else the first device; digits = an index; else part of a name). Throws
// slamperf::Error listing the devices when none matches, and with the OpenCL build log when the
// program does not build.
std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const ParamSet& params);
std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const std::string& device);

}  // namespace slamperf::opencl
